//! The robot as an exact value: the serial chain of [`crate::model::RobotModel`] with
//! every length, mass, centre of mass and inertia an [`Expr`] (polynomials in the
//! problem's symbols) and every constant angle exact ([`Angle`]).
//!
//! Placement as in [`crate::model::build`], by the same code ([`super::chain`]): body
//! frame i is `X_i = X_{i−1} · pre_i · motion_i(q_i) · post_i`, the motion about or
//! along the unit `axis`. The builders ([`planar`], [`dh`]) and the products they use
//! charge their work to a [`Budget`], so a chain too large for the exact core ends in an
//! error naming the stage.
//!
//! The Lagrangian derivation over this chain is [`crate::algorithms::lagrange`]; the
//! reader of a `[robot]` section into it is `problem::robot::exact`.

#![allow(clippy::needless_range_loop)] // index loops read as the textbook sums

pub mod body;

pub use body::SymBody;

use super::chain::{self, ChainFrame, DhConvention, Placement};
use crate::model::JointKind;
use crate::symbolic::{Angle, Budget, Expr, SymbolicError};

/// The work allowance of the kinematic chain, the link data and the Lagrangian
/// derivation, in term products weighted by coefficient size ([`Expr::product_cost`]),
/// with the linear passes after it (∂M/∂q, Christoffel symbols, printing) charged at
/// their size. Measured (CPU of the whole process, issue 14): the shipped exercises use
/// at most 10 000 units; the Puma 560 with its data-sheet numbers 0.1 s, with 17-digit
/// decimals (floating point) 0.18 s, with its 60 inertial parameters symbolic 0.77 s. The
/// solvers' derivation gets three times this
/// ([`crate::algorithms::lagrange::DERIVATION_BUDGET`]): a 7R arm with full numeric
/// inertia tensors (35 000 terms in M and g) spends about 3 000 000.
pub const BUDGET: u64 = 2_000_000;

/// A 3-vector of expressions.
pub type V3 = [Expr; 3];
/// A 3×3 matrix of expressions, row-major.
pub type M3 = [[Expr; 3]; 3];

/// The zero vector.
pub(crate) fn zero3() -> V3 {
    [Expr::zero(), Expr::zero(), Expr::zero()]
}

/// The identity matrix.
pub(crate) fn eye3() -> M3 {
    let mut m: M3 = Default::default();
    for i in 0..3 {
        m[i][i] = Expr::one();
    }
    m
}

/// `x · y`, charged to the budget.
pub(crate) fn mul(x: &Expr, y: &Expr, budget: &Budget) -> Result<Expr, SymbolicError> {
    x.mul_within(y, budget)
}

/// `a b`, skipping zero entries.
pub(crate) fn mat_mul(a: &M3, b: &M3, budget: &Budget) -> Result<M3, SymbolicError> {
    let mut out: M3 = Default::default();
    for i in 0..3 {
        for j in 0..3 {
            let mut s = Expr::zero();
            for k in 0..3 {
                if !a[i][k].is_zero() && !b[k][j].is_zero() {
                    s += mul(&a[i][k], &b[k][j], budget)?;
                }
            }
            out[i][j] = s;
        }
    }
    Ok(out)
}

/// `a x`, or `aᵀ x` when `transposed`.
pub(crate) fn mat_vec_t(
    a: &M3,
    x: &V3,
    transposed: bool,
    budget: &Budget,
) -> Result<V3, SymbolicError> {
    let mut out = zero3();
    for i in 0..3 {
        for k in 0..3 {
            let aik = if transposed { &a[k][i] } else { &a[i][k] };
            if !aik.is_zero() && !x[k].is_zero() {
                out[i] += mul(aik, &x[k], budget)?;
            }
        }
    }
    Ok(out)
}

/// `a x`.
pub(crate) fn mat_vec(a: &M3, x: &V3, budget: &Budget) -> Result<V3, SymbolicError> {
    mat_vec_t(a, x, false, budget)
}

/// `aᵀ b`.
pub(crate) fn dot(a: &V3, b: &V3, budget: &Budget) -> Result<Expr, SymbolicError> {
    let mut s = Expr::zero();
    for i in 0..3 {
        if !a[i].is_zero() && !b[i].is_zero() {
            s += mul(&a[i], &b[i], budget)?;
        }
    }
    Ok(s)
}

/// A rigid transform with symbolic entries: `x ↦ r x + p`.
#[derive(Clone, Debug, PartialEq)]
pub struct SymFrame {
    pub r: M3,
    pub p: V3,
}

impl SymFrame {
    pub fn identity() -> Self {
        SymFrame {
            r: eye3(),
            p: zero3(),
        }
    }

    /// Pure translation by `p`.
    pub fn translation(p: V3) -> Self {
        SymFrame { r: eye3(), p }
    }

    /// `self · o` (apply `o` first).
    pub fn compose(&self, o: &SymFrame, budget: &Budget) -> Result<SymFrame, SymbolicError> {
        Ok(SymFrame {
            r: mat_mul(&self.r, &o.r, budget)?,
            p: self.apply(&o.p, budget)?,
        })
    }

    /// Maps a point of this frame into the parent frame.
    pub fn apply(&self, x: &V3, budget: &Budget) -> Result<V3, SymbolicError> {
        let mut p = mat_vec(&self.r, x, budget)?;
        for i in 0..3 {
            p[i] += &self.p[i];
        }
        Ok(p)
    }
}

impl ChainFrame for SymFrame {
    type Scalar = Expr;
    type Vector = V3;
    type Angle = Angle;
    type Work = Budget;
    type Error = SymbolicError;

    fn identity() -> Self {
        SymFrame::identity()
    }
    fn zero() -> Expr {
        Expr::zero()
    }
    fn one() -> Expr {
        Expr::one()
    }
    fn vector(x: Expr, y: Expr, z: Expr) -> V3 {
        [x, y, z]
    }
    fn translation(p: V3) -> Self {
        SymFrame::translation(p)
    }
    fn scaled(axis: &V3, d: &Expr) -> V3 {
        std::array::from_fn(|k| &axis[k] * d)
    }
    fn rotation(axis: &V3, c: Expr, s: Expr) -> Self {
        // K = [a]×; R = I + K s + K² (1 − c), entry by entry, skipping zeros.
        let z = Expr::zero;
        let k = [
            [z(), -axis[2].clone(), axis[1].clone()],
            [axis[2].clone(), z(), -axis[0].clone()],
            [-axis[1].clone(), axis[0].clone(), z()],
        ];
        let one_minus_c = &Expr::one() - &c;
        let r = std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                let mut e = if i == j { Expr::one() } else { z() };
                if !k[i][j].is_zero() {
                    e += &k[i][j] * &s;
                }
                let kk = (0..3)
                    .filter(|&m| !k[i][m].is_zero() && !k[m][j].is_zero())
                    .fold(z(), |acc, m| acc + &k[i][m] * &k[m][j]);
                if !kk.is_zero() {
                    e += &kk * &one_minus_c;
                }
                e
            })
        });
        SymFrame {
            r,
            p: std::array::from_fn(|_| z()),
        }
    }
    fn cos_sin(a: &Angle) -> (Expr, Expr) {
        (Expr::constant(a.cos()), Expr::constant(a.sin()))
    }
    fn compose(&self, o: &Self, budget: &Budget) -> Result<Self, SymbolicError> {
        SymFrame::compose(self, o, budget)
    }
}

/// One joint: placement `pre`, motion about z (revolute) or along the constant unit
/// `axis` (prismatic), then `post`.
#[derive(Clone, Debug)]
pub struct SymJoint {
    pub kind: JointKind,
    pub pre: SymFrame,
    /// Unit axis in the joint frame (z for revolute joints).
    pub axis: V3,
    pub post: SymFrame,
    /// Revolute joints in absolute coordinates: the index of the previous revolute
    /// joint j, the joint then turns by `q_i − q_j` (q_i is the angle of body i from
    /// the base x axis); `None`: it turns by `q_i` (relative, DH-like coordinates).
    pub relative_to: Option<usize>,
}

/// A serial chain with symbolic parameters.
#[derive(Clone, Debug)]
pub struct SymChain {
    pub joints: Vec<SymJoint>,
    pub bodies: Vec<SymBody>,
    /// Gravitational acceleration in the base frame [m/s²].
    pub gravity: V3,
    /// Motion in the x–y plane with revolute axes along z (ω has only a z component).
    pub planar: bool,
}

impl SymFrame {
    /// The same frame with floating-point coefficients.
    pub fn to_float(&self) -> SymFrame {
        SymFrame {
            r: self
                .r
                .each_ref()
                .map(|row| row.each_ref().map(Expr::to_float)),
            p: self.p.each_ref().map(Expr::to_float),
        }
    }

    fn exprs(&self) -> impl Iterator<Item = &Expr> {
        self.r.iter().flatten().chain(&self.p)
    }
}

impl SymChain {
    /// The same chain with floating-point coefficients (see [`crate::symbolic::Number`]).
    pub fn to_float(&self) -> SymChain {
        SymChain {
            joints: self
                .joints
                .iter()
                .map(|j| SymJoint {
                    pre: j.pre.to_float(),
                    axis: j.axis.each_ref().map(Expr::to_float),
                    post: j.post.to_float(),
                    ..j.clone()
                })
                .collect(),
            bodies: self.bodies.iter().map(SymBody::to_float).collect(),
            gravity: self.gravity.each_ref().map(Expr::to_float),
            planar: self.planar,
        }
    }

    /// Every expression of the chain's data: frames, bodies, gravity.
    fn data(&self) -> impl Iterator<Item = &Expr> {
        let frames = self
            .joints
            .iter()
            .flat_map(|j| j.pre.exprs().chain(j.post.exprs()));
        let bodies = self.bodies.iter().flat_map(SymBody::exprs);
        frames.chain(bodies).chain(&self.gravity)
    }

    /// Whether some datum holds a symbol (a parameter).
    pub fn has_symbols(&self) -> bool {
        self.data().any(|e| e.vars().iter().any(|v| v.is_param()))
    }

    /// The size in bits of the longest coefficient of the chain's data (a decimal such
    /// as 0.4318 = 2159/5000 has 25, the rational cosine of a generic angle about 54).
    pub fn max_bits(&self) -> u64 {
        self.data().map(Expr::max_bits).max().unwrap_or(0)
    }
}

/// One link of a planar chain (see [`crate::model::build::PlanarLink`]).
#[derive(Clone, Debug)]
pub struct PlanarSpec {
    pub kind: JointKind,
    pub length: Expr,
    pub angle: Angle,
    /// The link's body (with its payload), in the link frame.
    pub body: SymBody,
}

/// One DH row (see [`crate::model::build::DhLink`]).
#[derive(Clone, Debug)]
pub struct DhSpec {
    pub kind: JointKind,
    pub a: Expr,
    pub alpha: Angle,
    pub d: Expr,
    pub theta: Angle,
    /// The link's body (with its payload), in frame i.
    pub body: SymBody,
}

/// The planar chain, placed exactly as [`crate::model::build::planar`] places it:
/// joint i at distance `length_{i−1}` along the previous body's x axis, turned by
/// `angle`; revolute about z, prismatic along the turned x axis.
pub fn planar(
    links: &[PlanarSpec],
    gravity: [Expr; 2],
    budget: &Budget,
) -> Result<SymChain, SymbolicError> {
    let mut joints = Vec::new();
    let mut bodies = Vec::new();
    let mut prev = Expr::zero();
    for l in links {
        let p = chain::planar_placement::<SymFrame>(l.kind, prev, &l.angle, budget)?;
        joints.push(joint(l.kind, p));
        bodies.push(l.body.clone());
        prev = l.length.clone();
    }
    let [gx, gy] = gravity;
    Ok(SymChain {
        joints,
        bodies,
        gravity: [gx, gy, Expr::zero()],
        planar: true,
    })
}

/// The DH chain, as [`crate::model::build::dh`] builds it (standard:
/// `A_i = Rz(θ) Tz(d) Tx(a) Rx(α)`; modified: `A_i = Rx(α) Tx(a) Rz(θ) Tz(d)`).
pub fn dh(
    links: &[DhSpec],
    convention: DhConvention,
    gravity: V3,
    budget: &Budget,
) -> Result<SymChain, SymbolicError> {
    let mut joints = Vec::new();
    let mut bodies = Vec::new();
    for l in links {
        let (a, d) = ((l.a.clone(), &l.alpha), (l.d.clone(), &l.theta));
        let p = chain::dh_placement::<SymFrame>(convention, l.kind, a, d, budget)?;
        joints.push(joint(l.kind, p));
        bodies.push(l.body.clone());
    }
    Ok(SymChain {
        joints,
        bodies,
        gravity,
        planar: false,
    })
}

/// The exact joint of a placement (relative coordinates).
fn joint(kind: JointKind, p: Placement<SymFrame>) -> SymJoint {
    SymJoint {
        kind,
        pre: p.pre,
        axis: p.axis,
        post: p.post,
        relative_to: None,
    }
}

/// Switches a planar chain to absolute coordinates: the variable of every revolute
/// joint becomes the angle of its body from the base x axis (minus the constant
/// `angle` offsets), i.e. q = T θ with θ the relative angles and T lower-triangular
/// with ones over the revolute joints. Prismatic variables are unchanged.
///
/// See: Robotics 2, 11 Jul 2016, Ex. 1 (2R in absolute coordinates).
pub fn use_absolute_coordinates(chain: &mut SymChain) {
    let mut prev = None;
    for (i, j) in chain.joints.iter_mut().enumerate() {
        if j.kind == JointKind::Revolute {
            j.relative_to = prev;
            prev = Some(i);
        }
    }
}

/// The matrix T of q = T θ (rows: coordinates, columns: relative joint variables) of
/// the chain's coordinates; the identity for relative coordinates.
pub fn coordinate_map(chain: &SymChain) -> Vec<Vec<i64>> {
    let n = chain.joints.len();
    let mut t = vec![vec![0; n]; n];
    for i in 0..n {
        t[i][i] = 1;
        if let Some(p) = chain.joints[i].relative_to {
            // q_i = θ_i + q_p, and q_p is itself a combination of θ.
            let row_p = t[p].clone();
            for k in 0..n {
                t[i][k] += row_p[k];
            }
        }
    }
    t
}
