//! Numeric rigid-body dynamics of a [`RobotModel`]:
//!
//! `M(q) q̈ + c(q, q̇) + g(q) = τ`, with `c = C(q, q̇) q̇` (Christoffel symbols) and
//! `g = ∂U/∂q` (the torque that holds the robot still against gravity).
//!
//! Units: τ in N·m (revolute) or N (prismatic); M in kg·m², kg·m or kg; q̇ in rad/s or
//! m/s. Indices are 0-based: joint i moves body i. No motor inertia, no friction.
//!
//! The fast paths ([`rnea_in`], [`mass_matrix_in`]) run in body coordinates over a
//! preallocated [`Workspace`]; the Jacobian-based routines work in base coordinates from a
//! [`ChainState`] and serve as independent cross-checks.

mod planar;

use crate::algorithms::kinematics::{body_motions, jacobian_at, ChainState};
use crate::model::{skew, Body, JointKind, RobotModel};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use planar::{planar_constants, planar_mass_matrix_at, planar_pose, planar_rnea_at};
use std::fmt;

/// A dynamics computation that has no answer.
#[derive(Debug, Clone, PartialEq)]
pub enum DynamicsError {
    /// The Cholesky factorization of M(q) failed: some body lacks mass or inertia along a
    /// direction a joint moves it.
    MassMatrixNotPositiveDefinite,
}

impl fmt::Display for DynamicsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DynamicsError::MassMatrixNotPositiveDefinite => write!(
                f,
                "the mass matrix M(q) is not positive definite: give every moving body a \
                 positive mass and an inertia about each axis it rotates about"
            ),
        }
    }
}

impl std::error::Error for DynamicsError {}

/// Per-link scratch data, in the coordinates of body i (or i−1 where stated).
#[derive(Debug, Clone, Copy)]
struct Link {
    /// Joint axis in body-i coordinates, `post_iᵀ axis_i` (constant).
    z: Vector3<f64>,
    /// Body-i origin relative to the joint origin, body-i coordinates, `post_iᵀ p_post`
    /// (constant; the joint origin lies on the axis).
    r: Vector3<f64>,
    /// `R_i`: rotation from body-i to body-(i−1) coordinates.
    rot: Matrix3<f64>,
    /// `p_i`: origin of body i in body-(i−1) coordinates.
    pos: Vector3<f64>,
    /// Newton–Euler: force and moment about the body origin (body-i coordinates).
    f: Vector3<f64>,
    n: Vector3<f64>,
    /// CRBA: composite mass, first moment `h = m c` and rotational inertia about the body
    /// origin, body-i coordinates.
    mass: f64,
    h: Vector3<f64>,
    inertia: Matrix3<f64>,
    /// The body's own (mass, h, rotational inertia about the body origin): where the
    /// composite values start (constant).
    own: (f64, Vector3<f64>, Matrix3<f64>),
}

/// Preallocated scratch for [`rnea_in`] and [`mass_matrix_in`]; build once per model
/// (`Workspace::new(&model)`) and reuse: those calls then allocate nothing.
#[derive(Debug, Clone)]
pub struct Workspace {
    links: Vec<Link>,
    /// The q the transforms of `links` were last set for (bit for bit; empty: none), so
    /// that the parts M q̈, c and g at one q cost one set of transforms, not three.
    at: Vec<u64>,
    /// `q_i.sin_cos()` of each revolute joint at `at` ((0, 1) for prismatic joints).
    turns: Vec<(f64, f64)>,
    /// Whether the model's constant numbers the Newton–Euler passes read (axes, offsets,
    /// joint origins, masses, centres of mass, inertias) are all finite.
    finite: bool,
    /// Whether those constants lie in the x–y plane of their body frames
    /// ([`planar_constants`]): with a planar pose and gravity, [`rnea_at`] tries
    /// [`planar_rnea_at`].
    planar_model: bool,
    /// Whether the transforms at `at` are finite rotations about z with translations in
    /// the x–y plane ([`planar_pose`]); `None`: not yet looked at (it is, at the first
    /// [`rnea_at`] at this q that may use it).
    planar_pose: Option<bool>,
    /// How often [`planar_rnea_at`] gave τ and how often it declined (a τ_i exactly zero:
    /// c(q, q̇) of a joint the motion leaves still, say): it is tried while it declines
    /// rarely ([`Workspace::try_planar`]), so a caller whose τ always has a zero pays
    /// for a few tries only. Whether it is tried changes no number, only the time.
    planar_tally: (u32, u32),
    /// The same tally for [`planar_mass_matrix_at`] (which declines where an entry of M
    /// is exactly zero: a prismatic joint across a revolute one, say).
    planar_mass_tally: (u32, u32),
}

impl Workspace {
    /// Scratch sized for `model` (one entry per joint), with the constant joint data
    /// (axis `z = post_iᵀ axis_i`, offset `r = post_iᵀ p_post`) precomputed.
    pub fn new(model: &RobotModel) -> Self {
        let links: Vec<Link> = model
            .joints
            .iter()
            .zip(&model.bodies)
            .map(|(j, body)| Link {
                z: j.post.r.transpose() * j.axis,
                r: j.post.r.transpose() * j.post.p,
                rot: Matrix3::identity(),
                pos: Vector3::zeros(),
                f: Vector3::zeros(),
                n: Vector3::zeros(),
                mass: 0.0,
                h: Vector3::zeros(),
                inertia: Matrix3::zeros(),
                own: own_inertia(body),
            })
            .collect();
        let v = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        let finite = model.joints.iter().all(|j| v(&j.pre.p))
            && links.iter().all(|l: &Link| v(&l.z) && v(&l.r))
            && model.bodies.iter().all(|b| {
                b.mass.is_finite() && v(&b.com) && b.inertia.iter().all(|x| x.is_finite())
            });
        let planar_model = finite && planar_constants(model, &links);
        Workspace {
            turns: vec![(0.0, 1.0); links.len()],
            links,
            at: Vec::new(),
            finite,
            planar_model,
            planar_pose: Some(false),
            planar_tally: (0, 0),
            planar_mass_tally: (0, 0),
        }
    }

    /// Whether every number the Newton–Euler passes read at the current transforms is
    /// finite (so that a product with a zero is a zero).
    fn transforms_finite(&self) -> bool {
        self.finite
            && self
                .links
                .iter()
                .all(|l| l.rot.iter().all(|x| x.is_finite()) && l.pos.iter().all(|x| x.is_finite()))
    }

    /// Relative transforms `(R_i, p_i) = pre_i · motion_i(q_i) · post_i` for all links:
    /// the one pass over q that [`rnea_at`] and [`mass_matrix_at`] read (so that M(q)
    /// and c + g at the same q share it). Nothing is recomputed when q is, bit for bit,
    /// the q of the last pass.
    pub fn set_transforms(&mut self, model: &RobotModel, q: &[f64]) {
        assert!(
            q.len() == model.dof() && self.links.len() == q.len(),
            "transforms: q and the workspace must have {} entries",
            model.dof()
        );
        if self.is_at(q) {
            return;
        }
        self.at.clear();
        self.at.extend(q.iter().map(|x| x.to_bits()));
        let parts = self.links.iter_mut().zip(&mut self.turns);
        for (((link, turn), joint), &qi) in parts.zip(&model.joints).zip(q) {
            let (rm, pm) = match joint.kind {
                JointKind::Revolute => {
                    *turn = qi.sin_cos();
                    let rm = rodrigues(&joint.axis, *turn);
                    (rm, rm * joint.post.p)
                }
                JointKind::Prismatic => (Matrix3::identity(), joint.post.p + joint.axis * qi),
            };
            link.rot = joint.pre.r * rm * joint.post.r;
            link.pos = joint.pre.r * pm + joint.pre.p;
        }
        self.planar_pose = match self.planar_model {
            true => None,
            false => Some(false),
        };
    }
}

impl Workspace {
    /// Takes the transforms of `other` when they were set at `q` (bit for bit), for a
    /// model whose joints are, bit for bit, those of `other`'s model (the caller's
    /// promise: [`same_joints`]): the numbers [`Workspace::set_transforms`] would compute
    /// here, without the pass. Returns false (nothing changed) when `other` is at
    /// another q.
    pub fn adopt_transforms(&mut self, other: &Workspace, q: &[f64]) -> bool {
        if self.links.len() != q.len() || !other.is_at(q) {
            return false;
        }
        for (mine, theirs) in self.links.iter_mut().zip(&other.links) {
            mine.rot = theirs.rot;
            mine.pos = theirs.pos;
        }
        self.turns.clone_from(&other.turns);
        self.at.clone_from(&other.at);
        self.planar_pose = match self.planar_model {
            true => other.planar_pose,
            false => Some(false),
        };
        true
    }

    /// `q_i.sin_cos()` of the revolute joints at `q` when the transforms were set at
    /// `q` (bit for bit), for [`ChainState::update_turns`]; None at another q.
    pub fn turns_at(&self, q: &[f64]) -> Option<&[(f64, f64)]> {
        self.is_at(q).then_some(self.turns.as_slice())
    }

    /// Whether [`rnea_at`] tries the planar pass: a planar chain in a planar pose, and
    /// the pass declined at most 8 times or at most once in 4 tries.
    fn try_planar(&mut self) -> bool {
        self.planar_allowed(self.planar_tally)
    }

    /// Whether a planar pass of tally `(hits, misses)` is tried: a planar chain in a
    /// planar pose, and the pass declined at most 8 times or at most once in 4 tries.
    fn planar_allowed(&mut self, (hits, misses): (u32, u32)) -> bool {
        if !(misses < 8 || misses <= hits / 3) {
            return false;
        }
        *self
            .planar_pose
            .get_or_insert_with(|| self.links.iter().all(planar_pose))
    }

    /// Whether the transforms were last set at `q`, bit for bit.
    fn is_at(&self, q: &[f64]) -> bool {
        self.at.len() == q.len() && self.at.iter().zip(q).all(|(b, x)| *b == x.to_bits())
    }
}

/// Whether the joints of `a` and `b` (kind, placements, axes) are equal bit for bit: then
/// [`Workspace::set_transforms`] gives both models the same transforms at every q.
pub fn same_joints(a: &RobotModel, b: &RobotModel) -> bool {
    let bits = |j: &crate::model::Joint| -> Vec<u64> {
        let frames = [&j.pre, &j.post];
        frames
            .iter()
            .flat_map(|f| f.r.iter().chain(f.p.iter()))
            .chain(j.axis.iter())
            .map(|x| x.to_bits())
            .collect()
    };
    a.joints.len() == b.joints.len()
        && a.joints
            .iter()
            .zip(&b.joints)
            .all(|(x, y)| x.kind == y.kind && bits(x) == bits(y))
}

/// `g(q)` into `tau` at the q of the last [`Workspace::set_transforms`]: by the shortcut
/// [`gravity_at`] where it is known to give [`rnea_at`]'s bits, else by [`rnea_at`] with
/// q̇ = q̈ = `zero` (n zeros): rnea_at's τ bit for bit either way.
pub fn gravity_or_rnea_at(
    model: &RobotModel,
    ws: &mut Workspace,
    zero: &[f64],
    gravity: &Vector3<f64>,
    tau: &mut [f64],
) {
    if !gravity_at(model, ws, gravity, tau) {
        rnea_at(model, ws, zero, zero, gravity, tau);
    }
}

/// A body's mass m, first moment `h = m c` and rotational inertia about the body origin
/// `Ī = I_c + m (|c|² 1 − c cᵀ)` (Steiner), body coordinates: the start of the
/// composite-rigid-body recursion.
fn own_inertia(body: &Body) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let c = body.com;
    let inertia =
        body.inertia + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * body.mass;
    (body.mass, c * body.mass, inertia)
}

/// Rodrigues' formula written out entry by entry, `R = c 1 + s [a]× + (1 − c) a aᵀ`
/// for the unit axis a and angle θ [rad] (`(s, c) = θ.sin_cos()`).
#[inline]
fn rodrigues(a: &Vector3<f64>, (s, c): (f64, f64)) -> Matrix3<f64> {
    let v = 1.0 - c;
    let (x, y, z) = (a.x, a.y, a.z);
    Matrix3::new(
        c + x * x * v,
        x * y * v - z * s,
        x * z * v + y * s,
        x * y * v + z * s,
        c + y * y * v,
        y * z * v - x * s,
        x * z * v - y * s,
        y * z * v + x * s,
        c + z * z * v,
    )
}

/// Torque of joint i from the wrench (moment n about the body-i origin, force f) that
/// body i−1 exerts on body i, body-i coordinates: revolute `τ = zᵀ (n + r × f)` (moment
/// about the joint axis), prismatic `τ = zᵀ f`.
#[inline]
fn project(kind: JointKind, link: &Link, n: &Vector3<f64>, f: &Vector3<f64>) -> f64 {
    match kind {
        JointKind::Revolute => link.z.dot(&(n + link.r.cross(f))),
        JointKind::Prismatic => link.z.dot(f),
    }
}

/// Recursive Newton–Euler inverse dynamics into `tau` (length n), allocation-free:
/// `τ = M(q) q̈ + c(q, q̇) + g(q)` for the gravitational acceleration `gravity` [m/s²]
/// (base frame; pass zero to drop g).
///
/// Body coordinates, base "acceleration" `a_0 = −gravity`; forward, for body i with
/// `(R_i, p_i)` the placement in body i−1 and `ω, ω̇, a` of the parent expressed in it:
/// revolute `ω_i = R_iᵀω + q̇_i z`, `ω̇_i = R_iᵀω̇ + q̈_i z + R_iᵀω × q̇_i z`,
/// `a_i = R_iᵀ(a + ω̇ × p_o + ω × (ω × p_o)) + ω̇_i × r + ω_i × (ω_i × r)`;
/// prismatic `ω_i = R_iᵀω`, `ω̇_i = R_iᵀω̇`,
/// `a_i = R_iᵀ(a + ω̇ × p_i + ω × (ω × p_i)) + 2 ω_i × q̇_i z + q̈_i z`;
/// `F_i = m_i a_ci`, `N_i = I_i ω̇_i + ω_i × I_i ω_i`. Backward:
/// `f_i = F_i + R_{i+1} f_{i+1}`, `n_i = N_i + c_i × F_i + R_{i+1} n_{i+1} + p_{i+1} × R_{i+1} f_{i+1}`,
/// and `τ_i` the projection of (n_i, f_i) on the joint axis.
pub fn rnea_in(
    model: &RobotModel,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    gravity: &Vector3<f64>,
    tau: &mut [f64],
) {
    ws.set_transforms(model, q);
    rnea_at(model, ws, qd, qdd, gravity, tau);
}

/// [`rnea_in`] at the q of the last [`Workspace::set_transforms`] (the transform pass
/// not repeated): the same operations in the same order, so the same numbers. A planar
/// chain in a planar pose (and gravity in its plane) goes by [`planar_rnea_at`] where
/// that gives these numbers (every τ_i finite and not zero).
pub fn rnea_at(
    model: &RobotModel,
    ws: &mut Workspace,
    qd: &[f64],
    qdd: &[f64],
    gravity: &Vector3<f64>,
    tau: &mut [f64],
) {
    let n = model.dof();
    assert!(
        qd.len() == n && qdd.len() == n && tau.len() == n && ws.links.len() == n,
        "rnea: q̇, q̈, τ and the workspace must all have {n} entries"
    );
    if ws.try_planar() && gravity.z == 0.0 {
        let hit = planar_rnea_at(model, ws, qd, qdd, gravity, tau);
        count(&mut ws.planar_tally, hit);
        if hit {
            return;
        }
    }
    general_rnea_at(model, ws, qd, qdd, gravity, tau);
}

/// One more hit or miss of a planar pass.
fn count((hits, misses): &mut (u32, u32), hit: bool) {
    match hit {
        true => *hits = hits.saturating_add(1),
        false => *misses = misses.saturating_add(1),
    }
}

/// The general pass of [`rnea_at`] (3-vectors throughout).
fn general_rnea_at(
    model: &RobotModel,
    ws: &mut Workspace,
    qd: &[f64],
    qdd: &[f64],
    gravity: &Vector3<f64>,
    tau: &mut [f64],
) {
    let n = model.dof();
    let (mut w, mut dw, mut a) = (Vector3::zeros(), Vector3::zeros(), -gravity);
    for i in 0..n {
        let joint = &model.joints[i];
        let body = &model.bodies[i];
        let link = &mut ws.links[i];
        let rt = link.rot.transpose();
        let z = link.z;
        match joint.kind {
            JointKind::Revolute => {
                let po = joint.pre.p;
                let a_o = a + dw.cross(&po) + w.cross(&w.cross(&po));
                let w_in = rt * w;
                let wz = z * qd[i];
                w = w_in + wz;
                dw = rt * dw + z * qdd[i] + w_in.cross(&wz);
                let r = link.r;
                a = rt * a_o + dw.cross(&r) + w.cross(&w.cross(&r));
            }
            JointKind::Prismatic => {
                let p = link.pos;
                let a_p = a + dw.cross(&p) + w.cross(&w.cross(&p));
                w = rt * w;
                dw = rt * dw;
                a = rt * a_p + w.cross(&(z * qd[i])) * 2.0 + z * qdd[i];
            }
        }
        let c = body.com;
        let a_c = a + dw.cross(&c) + w.cross(&w.cross(&c));
        let f = a_c * body.mass;
        link.f = f;
        link.n = body.inertia * dw + w.cross(&(body.inertia * w)) + c.cross(&f);
    }
    backward(model, ws, tau);
}

/// The backward pass of Newton–Euler over the body wrenches `(F_i, N_i)` the forward pass
/// left in `ws`: `f_i = F_i + R_{i+1} f_{i+1}`,
/// `n_i = N_i + R_{i+1} n_{i+1} + p_{i+1} × R_{i+1} f_{i+1}`, `τ_i` their projection.
#[inline]
fn backward(model: &RobotModel, ws: &Workspace, tau: &mut [f64]) {
    let n = model.dof();
    let (mut f, mut m) = (Vector3::zeros(), Vector3::zeros());
    for i in (0..n).rev() {
        let link = &ws.links[i];
        if i + 1 < n {
            let child = &ws.links[i + 1];
            let fc = child.rot * f;
            m = link.n + child.rot * m + child.pos.cross(&fc);
            f = link.f + fc;
        } else {
            f = link.f;
            m = link.n;
        }
        tau[i] = project(model.joints[i].kind, link, &m, &f);
    }
}

/// Whether every entry of τ is finite and not zero: where [`inertial_at`] and
/// [`gravity_at`] are known to equal [`rnea_at`] bit for bit.
fn all_nonzero_finite(tau: &[f64]) -> bool {
    tau.iter().all(|t| t.is_finite() && *t != 0.0)
}

/// `M(q) q̈` at the q of the last [`Workspace::set_transforms`]: [`rnea_at`] with q̇ = 0
/// and no gravity, the terms of ω (identically zero) left out. Every other operation is
/// rnea_at's, in its order; a left-out term is a product with a zero of finite factors
/// (±0), and adding ±0 or multiplying by a zero changes a result only in the sign of a
/// zero (+, −, × only, no division). So where the numbers read are finite and the
/// returned τ has no zero and no non-finite entry it is rnea_at's, bit for bit, and the
/// function returns true; else it returns false and `tau` is unspecified (the caller
/// runs [`rnea_at`]).
pub fn inertial_at(model: &RobotModel, ws: &mut Workspace, qdd: &[f64], tau: &mut [f64]) -> bool {
    let n = model.dof();
    assert!(
        qdd.len() == n && tau.len() == n && ws.links.len() == n,
        "rnea: q̈, τ and the workspace must all have {n} entries"
    );
    if !ws.transforms_finite() {
        return false;
    }
    let (mut dw, mut a) = (Vector3::zeros(), Vector3::zeros());
    let parts = model.joints.iter().zip(&model.bodies).zip(qdd);
    for (((joint, body), &qdd_i), link) in parts.zip(ws.links.iter_mut()) {
        let rt = link.rot.transpose();
        let z = link.z;
        match joint.kind {
            JointKind::Revolute => {
                let a_o = a + dw.cross(&joint.pre.p);
                dw = rt * dw + z * qdd_i;
                a = rt * a_o + dw.cross(&link.r);
            }
            JointKind::Prismatic => {
                let a_p = a + dw.cross(&link.pos);
                dw = rt * dw;
                a = rt * a_p + z * qdd_i;
            }
        }
        let c = body.com;
        let f = (a + dw.cross(&c)) * body.mass;
        link.f = f;
        link.n = body.inertia * dw + c.cross(&f);
    }
    backward(model, ws, tau);
    all_nonzero_finite(tau)
}

/// `g(q)` for the gravitational acceleration `gravity` [m/s², base frame] at the q of the
/// last [`Workspace::set_transforms`]: [`rnea_at`] with q̇ = q̈ = 0, the terms of ω and ω̇
/// (identically zero) left out; true, and rnea_at's τ bit for bit, under the terms of
/// [`inertial_at`].
pub fn gravity_at(
    model: &RobotModel,
    ws: &mut Workspace,
    gravity: &Vector3<f64>,
    tau: &mut [f64],
) -> bool {
    let n = model.dof();
    assert!(
        tau.len() == n && ws.links.len() == n,
        "rnea: τ and the workspace must have {n} entries"
    );
    if !ws.transforms_finite() {
        return false;
    }
    let mut a = -gravity;
    for (body, link) in model.bodies.iter().zip(ws.links.iter_mut()) {
        a = link.rot.transpose() * a;
        let f = a * body.mass;
        link.f = f;
        link.n = body.com.cross(&f);
    }
    backward(model, ws, tau);
    all_nonzero_finite(tau)
}

/// Inverse dynamics `τ = M(q) q̈ + c(q, q̇) + g(q)` (n-vector) with the model's gravity,
/// by recursive Newton–Euler ([`rnea_in`]).
pub fn rnea(
    model: &RobotModel,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    qdd: &DVector<f64>,
) -> DVector<f64> {
    rnea_with_gravity(model, q, qd, qdd, &model.gravity)
}

/// Inverse dynamics `τ = M q̈ + c + g` with gravity replaced by `gravity` [m/s², base
/// frame]; `Vector3::zeros()` gives `M q̈ + c`.
pub fn rnea_with_gravity(
    model: &RobotModel,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    qdd: &DVector<f64>,
    gravity: &Vector3<f64>,
) -> DVector<f64> {
    let mut ws = Workspace::new(model);
    let mut tau = DVector::zeros(model.dof());
    rnea_in(
        model,
        &mut ws,
        q.as_slice(),
        qd.as_slice(),
        qdd.as_slice(),
        gravity,
        tau.as_mut_slice(),
    );
    tau
}

/// Gravity torque `g(q) = ∂U/∂q = τ(q, 0, 0)` (n-vector).
pub fn gravity(model: &RobotModel, q: &DVector<f64>) -> DVector<f64> {
    let z = DVector::zeros(model.dof());
    rnea(model, q, &z, &z)
}

/// Velocity terms `c(q, q̇) = C(q, q̇) q̇ = τ(q, q̇, 0) − g(q)` (n-vector), computed as
/// Newton–Euler without gravity.
pub fn velocity_terms(model: &RobotModel, q: &DVector<f64>, qd: &DVector<f64>) -> DVector<f64> {
    let z = DVector::zeros(model.dof());
    rnea_with_gravity(model, q, qd, &z, &Vector3::zeros())
}

/// Composite-rigid-body algorithm into `m` (n×n), allocation-free.
///
/// Composite inertias `I^c_i = I_i + X_{i+1}* I^c_{i+1}` (spatial inertia as mass m,
/// first moment h = m c and rotational inertia Ī about the body origin; moving to the
/// parent with `(R, p)`: `h' = R h + m p`,
/// `Ī' = R Ī Rᵀ + 2 (p·Rh) 1 − Rh pᵀ − p (Rh)ᵀ + m (|p|² 1 − p pᵀ)`); then for each joint
/// i the wrench `F = I^c_i S_i` (`f = m v − h × ω`, `n = Ī ω + h × v`, with
/// `S = (z, z × r)` revolute or `(0, z)` prismatic) is carried down the chain and
/// `M_ji = M_ij = S_jᵀ F` for j ≤ i.
pub fn mass_matrix_in(model: &RobotModel, ws: &mut Workspace, q: &[f64], m: &mut DMatrix<f64>) {
    ws.set_transforms(model, q);
    mass_matrix_at(model, ws, m);
}

/// [`mass_matrix_in`] at the q of the last [`Workspace::set_transforms`] (the
/// transform pass not repeated): the same operations, so the same numbers. A planar
/// chain in a planar pose goes by [`planar_mass_matrix_at`] where that gives these
/// numbers (every entry of M finite and not zero).
pub fn mass_matrix_at(model: &RobotModel, ws: &mut Workspace, m: &mut DMatrix<f64>) {
    let n = model.dof();
    assert!(
        m.nrows() == n && m.ncols() == n && ws.links.len() == n,
        "mass_matrix: M and the workspace must have {n} entries"
    );
    if ws.planar_allowed(ws.planar_mass_tally) {
        let hit = planar_mass_matrix_at(model, ws, m);
        count(&mut ws.planar_mass_tally, hit);
        if hit {
            return;
        }
    }
    general_mass_matrix_at(model, ws, m);
}

/// The general pass of [`mass_matrix_at`] (3-vectors and 3×3 matrices throughout).
fn general_mass_matrix_at(model: &RobotModel, ws: &mut Workspace, m: &mut DMatrix<f64>) {
    let n = model.dof();
    for link in ws.links.iter_mut() {
        (link.mass, link.h, link.inertia) = link.own;
    }
    for i in (1..n).rev() {
        let (parents, rest) = ws.links.split_at_mut(i);
        let child = &rest[0];
        let parent = &mut parents[i - 1];
        let (r, p, mc) = (child.rot, child.pos, child.mass);
        let rh = r * child.h;
        parent.mass += mc;
        parent.h += rh + p * mc;
        parent.inertia += r * child.inertia * r.transpose()
            + Matrix3::identity() * (2.0 * p.dot(&rh) + mc * p.norm_squared())
            - rh * p.transpose()
            - p * rh.transpose()
            - p * p.transpose() * mc;
    }
    for i in 0..n {
        let link = &ws.links[i];
        let (omega, v) = match model.joints[i].kind {
            JointKind::Revolute => (link.z, link.z.cross(&link.r)),
            JointKind::Prismatic => (Vector3::zeros(), link.z),
        };
        let mut f = v * link.mass - link.h.cross(&omega);
        let mut nm = link.inertia * omega + link.h.cross(&v);
        m[(i, i)] = project(model.joints[i].kind, link, &nm, &f);
        for j in (0..i).rev() {
            let child = &ws.links[j + 1];
            let fr = child.rot * f;
            nm = child.rot * nm + child.pos.cross(&fr);
            f = fr;
            let mij = project(model.joints[j].kind, &ws.links[j], &nm, &f);
            m[(i, j)] = mij;
            m[(j, i)] = mij;
        }
    }
}

/// Inertia matrix M(q) (n×n, symmetric positive definite) by the composite-rigid-body
/// algorithm ([`mass_matrix_in`]).
pub fn mass_matrix(model: &RobotModel, q: &DVector<f64>) -> DMatrix<f64> {
    let n = model.dof();
    let mut ws = Workspace::new(model);
    let mut m = DMatrix::zeros(n, n);
    mass_matrix_in(model, &mut ws, q.as_slice(), &mut m);
    m
}

/// Inertia of body i about its COM in base axes, `R_i I_i R_iᵀ` [kg·m²].
fn world_inertia(state: &ChainState, model: &RobotModel, i: usize) -> Matrix3<f64> {
    let r = state.frames[i].r;
    r * model.bodies[i].inertia * r.transpose()
}

/// Inertia matrix as the sum over bodies of the textbook kinetic-energy form,
/// `M(q) = Σ_i m_i J_viᵀ J_vi + J_ωiᵀ R_i I_i R_iᵀ J_ωi`, with `J_vi`, `J_ωi` the 3×n
/// Jacobians of the COM of body i (base coordinates). An independent cross-check of
/// [`mass_matrix`].
pub fn mass_matrix_from_jacobians(model: &RobotModel, q: &DVector<f64>) -> DMatrix<f64> {
    let s = ChainState::new(model, q);
    let n = model.dof();
    let mut m = DMatrix::zeros(n, n);
    for i in 0..n {
        let j = jacobian_at(&s, model, i, &s.coms[i]);
        let iw = DMatrix::from_iterator(3, 3, world_inertia(&s, model, i).iter().copied());
        m += j.linear.transpose() * &j.linear * model.bodies[i].mass
            + j.angular.transpose() * iw * &j.angular;
    }
    m
}

/// Exact partial derivatives `∂M/∂q_k` (n matrices of n×n), from the derivatives of the
/// COM Jacobian columns in `M = Σ_i m_i J_viᵀ J_vi + J_ωiᵀ I_wi J_ωi`:
/// moving q_k moves bodies ≥ k, so (z_j, o_j fixed to body j−1 move iff j > k; the COM
/// x_i moves iff i ≥ k) revolute k: vectors `∂v = z_k × v`, points `∂x = z_k × (x − o_k)`,
/// `∂I_wi = [z_k]× I_wi − I_wi [z_k]×`; prismatic k: points `∂x = z_k`, vectors fixed.
/// Column j of J_vi is `z_j × (x_i − o_j)` (revolute) or `z_j` (prismatic).
pub fn mass_matrix_derivatives(model: &RobotModel, q: &DVector<f64>) -> Vec<DMatrix<f64>> {
    let s = ChainState::new(model, q);
    let n = model.dof();
    let mut dm = vec![DMatrix::zeros(n, n); n];
    let to_d = |m: &Matrix3<f64>| DMatrix::from_iterator(3, 3, m.iter().copied());
    for i in 0..n {
        let x = s.coms[i];
        let jac = jacobian_at(&s, model, i, &x);
        let iw = world_inertia(&s, model, i);
        let iw_d = to_d(&iw);
        let mass = model.bodies[i].mass;
        for (k, dmk) in dm.iter_mut().enumerate() {
            let zk = s.axes[k];
            let ok = s.origins[k];
            let rev_k = model.joints[k].kind == JointKind::Revolute;
            // Derivative of a point fixed to a body ≥ k.
            let dpoint = |p: &Vector3<f64>| if rev_k { zk.cross(&(p - ok)) } else { zk };
            let dx = if i >= k { dpoint(&x) } else { Vector3::zeros() };
            let mut djv = DMatrix::zeros(3, n);
            let mut djw = DMatrix::zeros(3, n);
            for j in 0..=i {
                let zj = s.axes[j];
                let moved = j > k;
                let dz = if moved && rev_k {
                    zk.cross(&zj)
                } else {
                    Vector3::zeros()
                };
                match model.joints[j].kind {
                    JointKind::Revolute => {
                        let oj = s.origins[j];
                        let doj = if moved { dpoint(&oj) } else { Vector3::zeros() };
                        let dv = dz.cross(&(x - oj)) + zj.cross(&(dx - doj));
                        djv.fixed_view_mut::<3, 1>(0, j).copy_from(&dv);
                        djw.fixed_view_mut::<3, 1>(0, j).copy_from(&dz);
                    }
                    JointKind::Prismatic => {
                        djv.fixed_view_mut::<3, 1>(0, j).copy_from(&dz);
                    }
                }
            }
            let cross = djv.transpose() * &jac.linear * mass;
            let rot_part = djw.transpose() * &iw_d * &jac.angular;
            *dmk += &cross + cross.transpose() + &rot_part + rot_part.transpose();
            if i >= k && rev_k {
                let sk = skew(&zk);
                let diw = to_d(&(sk * iw - iw * sk));
                *dmk += jac.angular.transpose() * diw * &jac.angular;
            }
        }
    }
    dm
}

/// Christoffel symbols of the first kind, indexed `[i][j][k]`:
/// `Γ_ijk = ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i)`, so that
/// `c_i = Σ_jk Γ_ijk q̇_j q̇_k`.
pub fn christoffel(model: &RobotModel, q: &DVector<f64>) -> Vec<Vec<Vec<f64>>> {
    let dm = mass_matrix_derivatives(model, q);
    let n = model.dof();
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    (0..n)
                        .map(|k| 0.5 * (dm[k][(i, j)] + dm[j][(i, k)] - dm[i][(j, k)]))
                        .collect()
                })
                .collect()
        })
        .collect()
}

/// Coriolis/centrifugal matrix `C_ij(q, q̇) = Σ_k Γ_ijk q̇_k` (n×n): `c = C q̇` and
/// `Ṁ − 2C` is skew-symmetric.
pub fn coriolis_matrix(model: &RobotModel, q: &DVector<f64>, qd: &DVector<f64>) -> DMatrix<f64> {
    let g = christoffel(model, q);
    let n = model.dof();
    DMatrix::from_fn(n, n, |i, j| (0..n).map(|k| g[i][j][k] * qd[k]).sum())
}

/// Time derivative of the inertia matrix along the motion, `Ṁ = Σ_k (∂M/∂q_k) q̇_k` (n×n).
pub fn mass_matrix_dot(model: &RobotModel, q: &DVector<f64>, qd: &DVector<f64>) -> DMatrix<f64> {
    let n = model.dof();
    mass_matrix_derivatives(model, q)
        .iter()
        .zip(qd.iter())
        .fold(DMatrix::zeros(n, n), |acc, (d, &v)| acc + d * v)
}

/// Forward dynamics: solves `M(q) q̈ = τ − c(q, q̇) − g(q)` for q̈ by Cholesky.
pub fn forward_dynamics(
    model: &RobotModel,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    tau: &DVector<f64>,
) -> Result<DVector<f64>, DynamicsError> {
    let bias = rnea(model, q, qd, &DVector::zeros(model.dof()));
    let chol = mass_matrix(model, q)
        .cholesky()
        .ok_or(DynamicsError::MassMatrixNotPositiveDefinite)?;
    Ok(chol.solve(&(tau - bias)))
}

/// Kinetic energy [J] from the body velocities,
/// `T = Σ_i ½ m_i |v_ci|² + ½ ω_iᵀ R_i I_i R_iᵀ ω_i` (equal to `½ q̇ᵀ M(q) q̇`).
pub fn kinetic_energy(model: &RobotModel, q: &DVector<f64>, qd: &DVector<f64>) -> f64 {
    let s = ChainState::new(model, q);
    let zero = vec![0.0; model.dof()];
    body_motions(model, &s, qd.as_slice(), &zero)
        .iter()
        .enumerate()
        .map(|(i, bm)| {
            let (vc, _) = bm.point(&s.frames[i].p, &s.coms[i]);
            let w = bm.omega;
            0.5 * model.bodies[i].mass * vc.norm_squared()
                + 0.5 * w.dot(&(world_inertia(&s, model, i) * w))
        })
        .sum()
}

/// Potential energy [J] of gravity, `U(q) = −Σ_i m_i gᵀ p_ci` (zero at the base origin;
/// g the model's gravitational acceleration), so that `g(q) = ∂U/∂q`.
pub fn potential_energy(model: &RobotModel, q: &DVector<f64>) -> f64 {
    let s = ChainState::new(model, q);
    s.coms
        .iter()
        .zip(&model.bodies)
        .map(|(p, b)| -b.mass * model.gravity.dot(p))
        .sum()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::model::build::{planar, PlanarLink};
    use nalgebra::Vector2;

    /// A uniform rod pendulum: M = I + m dc², g = m g0 dc cos q.
    #[test]
    fn pendulum_matches_closed_form() {
        let (m, l, dc, izz, g0) = (2.0, 1.2, 0.5, 0.3, 9.81);
        let model = planar(
            &[PlanarLink {
                kind: JointKind::Revolute,
                length: l,
                angle: 0.0,
                mass: m,
                com: Vector2::new(dc, 0.0),
                inertia: izz,
            }],
            Vector2::new(0.0, -g0),
        );
        let q = DVector::from_vec(vec![0.4]);
        let mm = mass_matrix(&model, &q);
        assert!((mm[(0, 0)] - (izz + m * dc * dc)).abs() < 1e-14);
        let g = gravity(&model, &q);
        assert!((g[0] - m * g0 * dc * q[0].cos()).abs() < 1e-13);
        let tau = rnea(
            &model,
            &q,
            &DVector::from_vec(vec![3.0]),
            &DVector::from_vec(vec![1.5]),
        );
        assert!((tau[0] - (mm[(0, 0)] * 1.5 + g[0])).abs() < 1e-13);
        let u = potential_energy(&model, &q);
        assert!((u - m * g0 * dc * q[0].sin()).abs() < 1e-13);
    }

    /// A body on a horizontal prismatic joint needs no gravity force; on a vertical one,
    /// the holding force is m g0 (positive, upward).
    #[test]
    fn prismatic_holding_force() {
        let link = |angle: f64| PlanarLink {
            kind: JointKind::Prismatic,
            length: 0.0,
            angle,
            mass: 3.0,
            com: Vector2::new(0.1, 0.0),
            inertia: 0.2,
        };
        let g0 = 9.81;
        let q = DVector::from_vec(vec![0.7]);
        let horizontal = planar(&[link(0.0)], Vector2::new(0.0, -g0));
        assert!(gravity(&horizontal, &q)[0].abs() < 1e-14);
        let vertical = planar(&[link(std::f64::consts::FRAC_PI_2)], Vector2::new(0.0, -g0));
        assert!((gravity(&vertical, &q)[0] - 3.0 * g0).abs() < 1e-13);
        let m = mass_matrix(&vertical, &q);
        assert!((m[(0, 0)] - 3.0).abs() < 1e-14);
    }

    #[test]
    fn massless_robot_is_rejected_by_forward_dynamics() {
        let model = planar(
            &[PlanarLink {
                kind: JointKind::Revolute,
                length: 1.0,
                angle: 0.0,
                mass: 0.0,
                com: Vector2::zeros(),
                inertia: 0.0,
            }],
            Vector2::new(0.0, -9.81),
        );
        let z = DVector::zeros(1);
        assert_eq!(
            forward_dynamics(&model, &z, &z, &z),
            Err(DynamicsError::MassMatrixNotPositiveDefinite)
        );
    }

    #[test]
    fn rodrigues_matches_the_model_rotation() {
        let a = Vector3::new(0.3, -0.5, 0.8).normalize();
        let r = rodrigues(&a, 1.234f64.sin_cos());
        assert!((r - crate::model::rotation_matrix(&a, 1.234)).amax() < 1e-15);
    }

    #[test]
    fn workspace_reuse_gives_identical_results() {
        let link = |kind, l: f64| PlanarLink {
            kind,
            length: l,
            angle: 0.2,
            mass: 1.5,
            com: Vector2::new(l / 2.0, 0.05),
            inertia: 0.1,
        };
        let model = planar(
            &[
                link(JointKind::Revolute, 1.0),
                link(JointKind::Prismatic, 0.5),
                link(JointKind::Revolute, 0.3),
            ],
            Vector2::new(0.0, -9.81),
        );
        let mut ws = Workspace::new(&model);
        let mut tau = [0.0; 3];
        let mut mm = DMatrix::zeros(3, 3);
        for q in [[0.1, 0.2, 0.3], [-1.0, 0.7, 2.0]] {
            let qv = DVector::from_column_slice(&q);
            let qd = DVector::from_vec(vec![0.5, -0.3, 1.1]);
            let qdd = DVector::from_vec(vec![-0.2, 0.9, 0.4]);
            rnea_in(
                &model,
                &mut ws,
                &q,
                qd.as_slice(),
                qdd.as_slice(),
                &model.gravity,
                &mut tau,
            );
            assert_eq!(tau.as_slice(), rnea(&model, &qv, &qd, &qdd).as_slice());
            mass_matrix_in(&model, &mut ws, &q, &mut mm);
            assert_eq!(mm, mass_matrix(&model, &qv));
        }
    }
    /// A number in (−scale, scale), exactly zero one time in five, from `next`.
    fn sometimes_zero(next: &mut dyn FnMut() -> f64, scale: f64) -> f64 {
        match (next() * 5.0) as u32 {
            0 => 0.0,
            _ => scale * (2.0 * next() - 1.0),
        }
    }

    /// A random robot of 1–6 joints (planar or DH, R or P, some data exactly zero so
    /// that parts vanish) from the generator `next` (uniform in [0, 1)).
    pub(crate) fn random_robot(next: &mut dyn FnMut() -> f64) -> RobotModel {
        use crate::model::build::{dh, DhConvention, DhLink};
        let n = 1 + (next() * 6.0) as usize;
        let kind = |u: f64| match u < 0.3 {
            true => JointKind::Prismatic,
            false => JointKind::Revolute,
        };
        let gz = sometimes_zero(next, 10.0);
        let g = [0.0, -9.81];
        if next() < 0.5 {
            let links: Vec<PlanarLink> = (0..n)
                .map(|_| PlanarLink {
                    kind: kind(next()),
                    length: sometimes_zero(next, 2.0),
                    angle: sometimes_zero(next, 3.0),
                    mass: sometimes_zero(next, 5.0).abs(),
                    com: Vector2::new(sometimes_zero(next, 1.0), sometimes_zero(next, 1.0)),
                    inertia: sometimes_zero(next, 1.0).abs(),
                })
                .collect();
            return planar(&links, Vector2::new(gz, g[n % 2]));
        }
        let links: Vec<DhLink> = (0..n)
            .map(|_| {
                let mut v = || sometimes_zero(next, 1.0);
                let com = Vector3::new(v(), v(), v());
                let d = Vector3::new(v().abs(), v().abs(), v().abs());
                DhLink {
                    kind: kind(next()),
                    a: sometimes_zero(next, 1.0),
                    alpha: [0.0, std::f64::consts::FRAC_PI_2, 3.0 * next()]
                        [(next() * 3.0) as usize],
                    d: sometimes_zero(next, 1.0),
                    theta: sometimes_zero(next, 3.0),
                    mass: sometimes_zero(next, 5.0).abs(),
                    com,
                    inertia: Matrix3::from_diagonal(&d),
                }
            })
            .collect();
        let conv = [DhConvention::Standard, DhConvention::Modified][n % 2];
        dh(
            &links,
            conv,
            Vector3::new(0.0, gz, g[n % 2]),
            Vector3::zeros(),
        )
    }

    /// Shortcut `k`'s verdict: where it claims τ, rnea_at's bits; where it declines, a
    /// zero entry of rnea_at's τ (the random data are finite).
    fn tally(
        k: usize,
        hit: bool,
        fast: &[f64],
        general: &[f64],
        hits: &mut [u32; 2],
        declined: &mut [u32; 2],
    ) {
        if hit {
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(fast), bits(general), "shortcut {k}");
            hits[k] += 1;
        } else {
            assert!(general.contains(&0.0), "shortcut {k} declined {general:?}");
            declined[k] += 1;
        }
    }

    /// The shortcuts give rnea_at's τ bit for bit wherever they claim to (and decline
    /// where a part has a zero), on 3 000 random robots and states; q̈ with exact zeros
    /// and zero gravity among them.
    #[test]
    fn the_shortcuts_give_the_general_pass_bit_for_bit() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut hits, mut declined) = ([0u32; 2], [0u32; 2]);
        for _ in 0..3000 {
            let model = random_robot(&mut next);
            let n = model.dof();
            let mut ws = Workspace::new(&model);
            let zero = vec![0.0; n];
            let q: Vec<f64> = (0..n).map(|_| 6.0 * next() - 3.0).collect();
            let qdd: Vec<f64> = (0..n)
                .map(|_| {
                    if next() < 0.1 {
                        0.0
                    } else {
                        4.0 * next() - 2.0
                    }
                })
                .collect();
            ws.set_transforms(&model, &q);
            let (mut fast, mut general) = (vec![0.0; n], vec![0.0; n]);
            rnea_at(
                &model,
                &mut ws,
                &zero,
                &qdd,
                &Vector3::zeros(),
                &mut general,
            );
            let hit = inertial_at(&model, &mut ws, &qdd, &mut fast);
            tally(0, hit, &fast, &general, &mut hits, &mut declined);
            let g = model.gravity;
            rnea_at(&model, &mut ws, &zero, &zero, &g, &mut general);
            let hit = gravity_at(&model, &mut ws, &g, &mut fast);
            tally(1, hit, &fast, &general, &mut hits, &mut declined);
        }
        // Not vacuous: most states take the shortcut, and zero parts decline it.
        assert!(hits.iter().all(|h| *h > 1000), "{hits:?}");
        assert!(declined.iter().all(|d| *d > 100), "{declined:?}");
    }

    /// xorshift64: uniform numbers in [0, 1) from a fixed seed.
    pub(crate) fn uniform(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed;
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Transforms adopted from the workspace of a model with the same joints (masses
    /// scaled) give M and τ bit for bit as the model's own pass; another q is declined;
    /// [`gravity_or_rnea_at`] is rnea_at's g; forward kinematics from the adopted
    /// sin/cos is a fresh pass's (Debug text: every f64 exactly); on 1 000 random
    /// robots and states.
    #[test]
    fn adopted_transforms_give_the_own_pass_bit_for_bit() {
        let mut next = uniform(0x2545_f491_4f6c_dd1d);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for _ in 0..1000 {
            let model = random_robot(&mut next);
            let n = model.dof();
            let scale: Vec<f64> = (0..n).map(|_| 0.5 + next()).collect();
            let other = crate::algorithms::control::scaled_model(&model, &scale);
            assert!(same_joints(&model, &other));
            let q: Vec<f64> = (0..n).map(|_| 6.0 * next() - 3.0).collect();
            let qd: Vec<f64> = (0..n).map(|_| 4.0 * next() - 2.0).collect();
            let (mut theirs, mut own, mut mine) = (
                Workspace::new(&other),
                Workspace::new(&model),
                Workspace::new(&model),
            );
            theirs.set_transforms(&other, &q);
            let moved: Vec<f64> = q.iter().map(|x| x + 1.0).collect();
            assert!(!mine.adopt_transforms(&theirs, &moved));
            assert!(mine.adopt_transforms(&theirs, &q));
            own.set_transforms(&model, &q);
            let (mut a, mut b) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
            mass_matrix_at(&model, &mut mine, &mut a);
            mass_matrix_at(&model, &mut own, &mut b);
            assert_eq!(bits(a.as_slice()), bits(b.as_slice()));
            let (mut ta, mut tb, zero) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let g = model.gravity;
            rnea_at(&model, &mut mine, &qd, &zero, &g, &mut ta);
            rnea_at(&model, &mut own, &qd, &zero, &g, &mut tb);
            assert_eq!(bits(&ta), bits(&tb));
            gravity_or_rnea_at(&model, &mut mine, &zero, &g, &mut ta);
            rnea_at(&model, &mut own, &zero, &zero, &g, &mut tb);
            assert_eq!(bits(&ta), bits(&tb));
            let fresh = ChainState::new(&model, &DVector::from_vec(q.clone()));
            let mut kept = ChainState::new(&model, &DVector::from_vec(moved));
            kept.update_turns(&model, &q, mine.turns_at(&q));
            assert_eq!(format!("{kept:?}"), format!("{fresh:?}"));
        }
    }

    /// Joints that differ in one placement number, or only in the sign of a zero, are
    /// not the same joints.
    #[test]
    fn same_joints_compares_bits() {
        let link = |length| PlanarLink {
            kind: JointKind::Revolute,
            length,
            angle: 0.0,
            mass: 1.0,
            com: Vector2::new(0.5, 0.0),
            inertia: 0.1,
        };
        let g = Vector2::new(0.0, -9.81);
        let a = planar(&[link(1.0), link(0.0)], g);
        assert!(same_joints(&a, &a.clone()));
        assert!(!same_joints(&a, &planar(&[link(0.5), link(0.0)], g)));
        assert!(!same_joints(&a, &planar(&[link(1.0)], g)));
        let mut b = a.clone();
        b.joints[0].axis.x = -b.joints[0].axis.x;
        assert_eq!(a.joints[0].axis.x, 0.0);
        assert!(!same_joints(&a, &b));
    }

    /// A shortcut declines transforms that are not finite (a product with a zero is then
    /// not a zero).
    #[test]
    fn the_shortcuts_decline_non_finite_transforms() {
        let model = planar(
            &[PlanarLink {
                kind: JointKind::Revolute,
                length: 1.0,
                angle: 0.0,
                mass: 1.0,
                com: Vector2::new(0.5, 0.0),
                inertia: 0.1,
            }],
            Vector2::new(0.0, -9.81),
        );
        let mut ws = Workspace::new(&model);
        ws.set_transforms(&model, &[f64::INFINITY]);
        let mut tau = [0.0];
        assert!(!inertial_at(&model, &mut ws, &[1.0], &mut tau));
        assert!(!gravity_at(&model, &mut ws, &model.gravity, &mut tau));
    }
}
