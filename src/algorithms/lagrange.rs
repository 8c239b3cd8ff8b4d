//! The Lagrangian dynamic model of a serial chain, exactly, in the canonical ring of
//! [`crate::symbolic`], over the exact chain of [`crate::model::exact`] (built like
//! [`crate::model::build`] builds the numeric one, with every length, mass, centre of
//! mass and inertia an [`Expr`] and every constant angle exact):
//!
//! - body frames `X_i = X_{i−1} · pre_i · motion_i(q_i) · post_i`, centres of mass
//!   `p_ci = X_i · com_i`, `v_ci = ṗ_ci`, `ω_i = Σ_{j ≤ i, revolute} z_j q̇_j`;
//! - `T_i = ½ m_i v_ciᵀ v_ci + ½ ω_iᵀ R_i I_i R_iᵀ ω_i`, `U_i = −m_i gᵀ p_ci`, computed
//!   from the polynomial inertial data of [`SymBody`] (mass, first moment h_i = m_i c_i,
//!   inertia I_Oi about the frame origin) with the velocity v_oi of the frame origin:
//!   `T_i = ½ m_i v_oiᵀ v_oi + v_oiᵀ (ω_i × R_i h_i) + ½ ω_iᵀ R_i I_Oi R_iᵀ ω_i`,
//!   `U_i = −gᵀ (m_i p_oi + R_i h_i)`, so that a rational centre of mass or a payload
//!   keeps the model polynomial; T_i is computed as `½ Σ_j r_j S_jᵀ (L_i, K_i)`, the
//!   momentum `L_i = m_i v_oi + ω_i × h_i`, `K_i = I_Oi ω_i + h_i × v_oi` of body i
//!   carried inward one joint at a time and projected on each joint axis S_j (r_j its
//!   rate), which multiplies by one joint's cos/sin per step instead of squaring the
//!   velocities (the same function: the same exact model, [`Energies`]);
//! - `M_jk = ∂²T/∂q̇_j∂q̇_k`, Christoffel symbols
//!   `c_ijk = ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i)`, `S_ij = Σ_k c_ijk q̇_k`,
//!   `c = S q̇`, `g_i = ∂U/∂q_i`.
//!
//! See: Robotics 2 (De Luca), "Dynamic model of robots: Lagrangian approach".

#![allow(clippy::needless_range_loop)] // index loops read as the textbook sums

use crate::model::chain::{self, JointVariable};
use crate::model::exact::{dot, mat_vec, mat_vec_t, mul, zero3, SymBody, SymChain, SymFrame};
use crate::model::exact::{SymJoint, M3, V3};
use crate::model::JointKind;
use crate::symbolic::expr::Key;
use crate::symbolic::process;
use crate::symbolic::{Budget, Expr, Monomial, Number, SymbolicError, Var};

pub use crate::model::exact::BUDGET;

/// Kinematics of one link, in the base frame.
#[derive(Clone, Debug)]
pub struct LinkKinematics {
    /// Position of the centre of mass p_ci(q) = p_c / com_den [m].
    pub p_c: V3,
    /// Its velocity v_ci = ṗ_ci = v_c / com_den [m/s].
    pub v_c: V3,
    /// The denominator of the centre of mass (1 unless it is a rational function).
    pub com_den: Expr,
    /// Position p_oi(q) of the origin of body frame i [m].
    pub p_o: V3,
    /// Its velocity v_oi = ṗ_oi [m/s].
    pub v_o: V3,
    /// Angular velocity ω_i [rad/s].
    pub omega: V3,
    /// Orientation R_i of body frame i.
    pub r: M3,
}

impl LinkKinematics {
    /// The terms of its vectors and matrix (the size of the work that uses it).
    pub fn terms(&self) -> usize {
        let vectors = [&self.p_c, &self.v_c, &self.p_o, &self.v_o, &self.omega];
        vectors
            .into_iter()
            .flatten()
            .chain(self.r.iter().flatten())
            .map(Expr::len)
            .sum()
    }
}

/// The whole symbolic model.
#[derive(Clone, Debug)]
pub struct Model {
    pub n: usize,
    pub links: Vec<LinkKinematics>,
    /// T_i(q, q̇) [J].
    pub kinetic: Vec<Expr>,
    /// U_i(q) [J] (zero level at the base origin).
    pub potential: Vec<Expr>,
    /// M(q), symmetric.
    pub m: Vec<Vec<Expr>>,
    /// Christoffel symbols `christoffel[i][j][k] = c_ijk`.
    pub christoffel: Vec<Vec<Vec<Expr>>>,
    /// S(q, q̇) with c = S q̇ and Ṁ − 2S skew-symmetric.
    pub s: Vec<Vec<Expr>>,
    /// c(q, q̇) [N·m | N].
    pub c: Vec<Expr>,
    /// g(q) [N·m | N].
    pub g: Vec<Expr>,
    /// Ṁ − 2S skew-symmetric, decided from ∂M/∂q while they were at hand
    /// ([`skew_by_partials`]); None: [`Model::skew_symmetric`] decides it from Ṁ.
    skew: Option<bool>,
}

fn qd(i: usize) -> Var {
    Var::qd(i as u16 + 1)
}
fn q(i: usize) -> Var {
    Var::q(i as u16 + 1)
}

/// The rate and the angle of revolute joint i: q̇_i and q_i, or q̇_i − q̇_p and
/// q_i − q_p in absolute coordinates (`(joint, k)` pairs of the angle).
fn joint_rate(i: usize, j: &SymJoint) -> (Expr, Vec<(u16, i32)>) {
    let mut rate = Expr::var(qd(i));
    let mut angle = vec![(i as u16 + 1, 1)];
    if let Some(p) = j.relative_to {
        rate -= Expr::var(qd(p));
        angle.push((p as u16 + 1, -1));
    }
    (rate, angle)
}

/// The motion of joint i ([`chain::motion`]): the rotation by its angle (q_i, or
/// q_i − q_p in absolute coordinates) about its axis, or the slide q_i along it.
fn joint_motion(i: usize, j: &SymJoint) -> SymFrame {
    let value = match j.kind {
        JointKind::Revolute => {
            let (_, angle) = joint_rate(i, j);
            JointVariable::Turn {
                cos: Expr::cos(&angle),
                sin: Expr::sin(&angle),
            }
        }
        JointKind::Prismatic => JointVariable::Slide(Expr::var(q(i))),
    };
    chain::motion(&j.axis, value)
}

/// Forward kinematics of the centres of mass, their velocities and the angular
/// velocities.
pub fn kinematics(chain: &SymChain, budget: &Budget) -> Result<Vec<LinkKinematics>, SymbolicError> {
    let mut x = SymFrame::identity();
    let mut omega = zero3();
    let mut out = Vec::new();
    for (i, (j, b)) in chain.joints.iter().zip(&chain.bodies).enumerate() {
        let (at_joint, next) = chain::step(&x, &j.pre, &joint_motion(i, j), &j.post, budget)?;
        let z = mat_vec(&at_joint.r, &j.axis, budget)?;
        if j.kind == JointKind::Revolute {
            let (rate, _) = joint_rate(i, j);
            for k in 0..3 {
                if !z[k].is_zero() {
                    omega[k] += mul(&z[k], &rate, budget)?;
                }
            }
        }
        x = next;
        let dt = |p: &V3| [p[0].dt(), p[1].dt(), p[2].dt()];
        // p_c = p_o + R c with c = com / com_den: its numerator com_den p_o + R com.
        let mut p_c = mat_vec(&x.r, &b.com, budget)?;
        for k in 0..3 {
            p_c[k] += mul(&b.com_den, &x.p[k], budget)?;
        }
        out.push(LinkKinematics {
            v_c: dt(&p_c),
            p_c,
            com_den: b.com_den.clone(),
            v_o: dt(&x.p),
            p_o: x.p.clone(),
            omega: omega.clone(),
            r: x.r.clone(),
        });
    }
    Ok(out)
}

/// How [`lagrange_with`] computes the kinetic energies T_i: two routes to the same
/// functions, hence (exact data) the same canonical model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Energies {
    /// `T_i = ½ Σ_j r_j S_jᵀ h_i`, the momentum h_i carried inward one joint at a time
    /// ([`kinetic_energy_by_momentum`]): what [`lagrange`] uses.
    Momentum,
    /// `T_i = ½ m vᵀv + vᵀ(ω × h) + ½ ωᵀ I_O ω`, the products of the body-frame
    /// velocities ([`kinetic_energy`]): the reference of the tests.
    Squares,
}

/// Where the derivation's independent pieces run (the energies of each link, the rows
/// of M, the partials, the Christoffel symbols, S and c per row): the same operations
/// on the same operands either way, and every sum across pieces folded in the order of
/// the pieces, so the model is the same, bit for bit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Threads {
    /// Everything on the calling thread, in order.
    One,
    /// A section is split across the threads ([`process::split`]) when it is large
    /// enough ([`PARALLEL_TERMS`], [`PARALLEL_JOINTS`]): the solvers' choice.
    Auto,
    /// Every section split (the tests of the parallel route).
    All,
}

impl Threads {
    /// Whether a section of `size` (at least `min` to be worth it) runs in parallel.
    fn split(self, size: usize, min: usize) -> bool {
        match self {
            Threads::One => false,
            Threads::Auto => process::split(size, min),
            Threads::All => true,
        }
    }
}

/// Terms in a section's operands below which it stays on one thread: the shipped
/// models (planar 2R–4R, the DH 3R) stay sequential, so a batch of them costs no more
/// CPU per file; the 6R and 7R arms (thousands of terms per link) are split.
pub const PARALLEL_TERMS: usize = 2_000;

/// Joints from which the kinematics and the body-frame velocities (sequential
/// recursions, sizes not known before they run) are computed side by side.
pub const PARALLEL_JOINTS: usize = 5;

/// The Lagrangian model: energies, M, Christoffel symbols, S, c and g; an error when
/// the expansion exceeds `budget`.
pub fn lagrange(chain: &SymChain, budget: &Budget) -> Result<Model, SymbolicError> {
    lagrange_with(chain, budget, Energies::Momentum)
}

/// [`lagrange`] with the energies computed by `route`.
pub fn lagrange_with(
    chain: &SymChain,
    budget: &Budget,
    route: Energies,
) -> Result<Model, SymbolicError> {
    lagrange_on(chain, budget, route, Threads::Auto)
}

/// [`lagrange_with`] with its sections run as `threads` says (the same model).
pub fn lagrange_on(
    chain: &SymChain,
    budget: &Budget,
    route: Energies,
    threads: Threads,
) -> Result<Model, SymbolicError> {
    let n = chain.joints.len();
    let (links, kinetic, potential) = energies(chain, route, budget, threads)?;
    let t = kinetic.iter().fold(Expr::zero(), |acc, x| acc + x);
    let u = potential.iter().fold(Expr::zero(), |acc, x| acc + x);
    budget.at(format!("M(q) = ∂²T/∂q̇² and g(q) = ∂U/∂q ({n} rows)"));
    let (m, g) = process::join(
        threads.split(t.len(), PARALLEL_TERMS),
        || hessian(&t, n, budget, threads),
        || -> Result<Vec<Expr>, SymbolicError> {
            budget.spend(n as u64 * u.weight())?;
            Ok((0..n).map(|i| u.diff(q(i))).collect())
        },
    );
    let (m, g) = (m?, g?);
    drop((t, u));
    // What follows is linear in the size of M, n passes each (∂M/∂q, Christoffel
    // symbols, S, c, the exact skew check, the printing): charged here, once, at about
    // its cost (measured on a 7R with 35 000 terms in M and g: about the cost of the
    // products before it).
    let size: u64 = m.iter().flatten().chain(&g).map(Expr::weight).sum();
    budget.at(format!(
        "the Christoffel symbols of M(q) ({} terms in M and g)",
        m.iter().flatten().chain(&g).map(Expr::len).sum::<usize>()
    ));
    budget.spend(CHRISTOFFEL_PASSES * n as u64 * size)?;
    let mut model = from_inertia_on(m, g, threads);
    model.links = links;
    model.kinetic = kinetic;
    model.potential = potential;
    Ok(model)
}

/// The kinematics of the links and the energies T_i (by `route`) and U_i of every link:
/// the kinematics (then U_i) beside the body-frame velocities (then T_i), the links'
/// energies side by side.
#[allow(clippy::type_complexity)]
fn energies(
    chain: &SymChain,
    route: Energies,
    budget: &Budget,
    threads: Threads,
) -> Result<(Vec<LinkKinematics>, Vec<Expr>, Vec<Expr>), SymbolicError> {
    let n = chain.joints.len();
    budget.at(format!("the kinematics and the energies of the {n} links"));
    let (links, kinetic) = process::join(
        threads.split(n, PARALLEL_JOINTS),
        || -> Result<_, SymbolicError> {
            let links = kinematics(chain, budget)?;
            let size = links.iter().map(LinkKinematics::terms).sum();
            let potential = process::map(n, threads.split(size, PARALLEL_TERMS), |i| {
                potential_energy(&links[i], &chain.bodies[i], &chain.gravity, budget)
            })?;
            Ok((links, potential))
        },
        || -> Result<_, SymbolicError> {
            let velocities = body_velocities(chain, budget)?;
            let size = velocities
                .iter()
                .flat_map(|(w, v)| w.iter().chain(v))
                .map(Expr::len);
            process::map(n, threads.split(size.sum(), PARALLEL_TERMS), |i| {
                let t = match route {
                    Energies::Momentum => {
                        kinetic_energy_by_momentum(chain, i, &velocities[i], budget)
                    }
                    Energies::Squares => {
                        let (w, v) = &velocities[i];
                        kinetic_energy(w, v, &chain.bodies[i], budget)
                    }
                };
                budget.done(&format!("T of link {} of {n}", i + 1));
                t
            })
        },
    );
    let ((links, potential), kinetic) = (links?, kinetic?);
    Ok((links, kinetic, potential))
}

/// `M_jk = ∂²T/∂q̇_j∂q̇_k`, symmetric: the rows j side by side.
fn hessian(
    t: &Expr,
    n: usize,
    budget: &Budget,
    threads: Threads,
) -> Result<Vec<Vec<Expr>>, SymbolicError> {
    let rows = process::map(n, threads.split(t.len(), PARALLEL_TERMS), |i| {
        budget.spend(t.weight())?;
        let dti = t.diff(qd(i));
        let row = (i..n)
            .map(|j| {
                budget.spend(dti.weight())?;
                Ok(dti.diff(qd(j)))
            })
            .collect::<Result<Vec<_>, SymbolicError>>();
        budget.done(&format!("row {} of {n}", i + 1));
        row
    })?;
    let mut m = vec![vec![Expr::zero(); n]; n];
    for (i, row) in rows.into_iter().enumerate() {
        for (j, e) in (i..n).zip(row) {
            m[j][i] = e.clone();
            m[i][j] = e;
        }
    }
    Ok(m)
}

/// The passes over M and g per joint charged for the terms after M (∂M/∂q, Christoffel
/// symbols, S, c, the skew check, the printing).
const CHRISTOFFEL_PASSES: u64 = 8;

/// The allowance of [`derive`] (the solvers' derivation), in the units of [`BUDGET`]: a
/// 7R arm with full numeric inertia tensors (35 000 terms in M and g) spends about
/// 3 000 000 of it.
pub const DERIVATION_BUDGET: u64 = 3 * BUDGET;

/// Numeric data with coefficients of at most this many bits (integers, π/12 multiples,
/// fractions such as 3/4 or 0.25) are derived exactly with the whole allowance.
const SHORT_BITS: u64 = 20;

/// Longer data (decimals, generic angles) get this fraction of the allowance exactly,
/// then the derivation is redone in floating point.
const EXACT_FIRST: u64 = 8;

/// The model as the solvers derive it: exact where the data are exact or symbolic;
/// where every datum is a number, some of them decimals or generic angles whose exact
/// fractions grow past 1/[`EXACT_FIRST`] of [`BUDGET`], in floating point (the chain
/// is replaced by its floating version). Symbolic models stay exact: their linear
/// parametrization decides independence by exact elimination. Returns whether floats
/// were used; an error naming the stage and how far it got when the model exceeds
/// [`DERIVATION_BUDGET`].
pub fn derive(chain: &mut SymChain) -> Result<(Model, bool), SymbolicError> {
    let budget = Budget::new("Lagrangian derivation", DERIVATION_BUDGET).with_progress();
    if chain.max_bits() <= SHORT_BITS || chain.has_symbols() {
        return Ok((lagrange(chain, &budget)?, false));
    }
    let first = Budget::new("Lagrangian derivation", BUDGET / EXACT_FIRST);
    if let Ok(model) = lagrange(chain, &first) {
        return Ok((model, false));
    }
    budget.at("floating point: the exact fractions of the data grew too long");
    *chain = chain.to_float();
    Ok((lagrange(chain, &budget)?, true))
}

/// `U_i = −gᵀ (m_i p_oi + R_i h_i)` (the COM at p_oi + R_i h_i / m_i).
fn potential_energy(
    l: &LinkKinematics,
    b: &SymBody,
    gravity: &V3,
    budget: &Budget,
) -> Result<Expr, SymbolicError> {
    let mut moment = mat_vec(&l.r, &b.first, budget)?;
    for k in 0..3 {
        moment[k] += mul(&b.mass, &l.p_o[k], budget)?;
    }
    Ok(-dot(gravity, &moment, budget)?)
}

/// `a × b`.
fn cross(a: &V3, b: &V3, budget: &Budget) -> Result<V3, SymbolicError> {
    let term = |i: usize, j: usize| -> Result<Expr, SymbolicError> {
        if a[i].is_zero() || b[j].is_zero() {
            return Ok(Expr::zero());
        }
        mul(&a[i], &b[j], budget)
    };
    Ok([
        term(1, 2)? - term(2, 1)?,
        term(2, 0)? - term(0, 2)?,
        term(0, 1)? - term(1, 0)?,
    ])
}

fn add3(a: &V3, b: &V3) -> V3 {
    std::array::from_fn(|k| &a[k] + &b[k])
}

/// `a + b` for owned vectors: each sum adds the smaller into the larger (the same
/// sums as [`add3`]: addition of numbers commutes exactly), without copying either.
fn add3_owned(a: V3, b: V3) -> V3 {
    let [a0, a1, a2] = a;
    let [b0, b1, b2] = b;
    [a0 + b0, a1 + b1, a2 + b2]
}

/// The velocities in the axes of a frame `f = (R, p)` fixed in the current one:
/// `ω' = Rᵀ ω`, `v' = Rᵀ (v + ω × p)`.
fn through(f: &SymFrame, w: &V3, v: &V3, budget: &Budget) -> Result<(V3, V3), SymbolicError> {
    if *f == SymFrame::identity() {
        return Ok((w.clone(), v.clone()));
    }
    let v = add3(v, &cross(w, &f.p, budget)?);
    Ok((
        mat_vec_t(&f.r, w, true, budget)?,
        mat_vec_t(&f.r, &v, true, budget)?,
    ))
}

/// The angular velocity ω_i and the velocity v_oi of the origin of every body frame,
/// in that body's own axes (ω_i = R_iᵀ ω, v_oi = R_iᵀ ṗ_oi), by the outward recursion
/// over the frames of each joint: `pre` and `post` are fixed, a revolute joint turns
/// by Rz(q_i) with ω += z q̇_i, a prismatic one slides along its axis a by q_i with
/// v += ω × a q_i + a q̇_i. Only the relative angles appear, so the products stay far
/// smaller than R_iᵀ times the base-frame velocities (the same functions, hence the
/// same canonical forms).
fn body_velocities(chain: &SymChain, budget: &Budget) -> Result<Vec<(V3, V3)>, SymbolicError> {
    let (mut w, mut v) = (zero3(), zero3());
    let mut out = Vec::with_capacity(chain.joints.len());
    for (i, j) in chain.joints.iter().enumerate() {
        (w, v) = through(&j.pre, &w, &v, budget)?;
        match j.kind {
            JointKind::Revolute => {
                let (rate, _) = joint_rate(i, j);
                for k in 0..3 {
                    if !j.axis[k].is_zero() {
                        w[k] += mul(&j.axis[k], &rate, budget)?;
                    }
                }
                (w, v) = through(&joint_motion(i, j), &w, &v, budget)?;
            }
            JointKind::Prismatic => {
                let (qi, qdi) = (Expr::var(q(i)), Expr::var(qd(i)));
                let p: V3 = std::array::from_fn(|k| &j.axis[k] * &qi);
                let slide: V3 = std::array::from_fn(|k| &j.axis[k] * &qdi);
                v = add3(&add3(&v, &cross(&w, &p, budget)?), &slide);
            }
        }
        (w, v) = through(&j.post, &w, &v, budget)?;
        out.push((w.clone(), v.clone()));
    }
    Ok(out)
}

/// `T_i = ½ m_i vᵀ v + vᵀ (ω × h_i) + ½ ωᵀ I_Oi ω` with ω, v the body-frame angular
/// velocity and origin velocity ([`body_velocities`]), h_i and I_Oi constant there;
/// equal to ½ m_i v_ciᵀ v_ci + ½ ω_iᵀ R_i I_ci R_iᵀ ω_i (Steiner).
fn kinetic_energy(w: &V3, v: &V3, b: &SymBody, budget: &Budget) -> Result<Expr, SymbolicError> {
    let half = Number::ratio(1, 2);
    let mut vv = Expr::zero();
    for x in v {
        vv += x.square_within(budget)?;
    }
    let trans = mul(&b.mass, &vv, budget)?.scale(&half);
    let coupling = dot(v, &cross(w, &b.first, budget)?, budget)?;
    let iw = mat_vec(&b.inertia_o, w, budget)?;
    let rot = dot(w, &iw, budget)?.scale(&half);
    Ok(trans + coupling + rot)
}

/// The spatial momentum of a body about its frame origin, in its frame's axes:
/// `L = ∂T/∂v = m v + ω × h`, `K = ∂T/∂ω = I_O ω + h × v` (so `T = ½ (vᵀL + ωᵀK)`).
fn momentum(w: &V3, v: &V3, b: &SymBody, budget: &Budget) -> Result<(V3, V3), SymbolicError> {
    let mut l = cross(w, &b.first, budget)?;
    for k in 0..3 {
        if !v[k].is_zero() && !b.mass.is_zero() {
            l[k] += mul(&b.mass, &v[k], budget)?;
        }
    }
    let k = add3_owned(
        mat_vec(&b.inertia_o, w, budget)?,
        cross(&b.first, v, budget)?,
    );
    Ok((l, k))
}

/// A momentum `(L, K)` in the axes of the frame `f = (R, p)` carried to its parent
/// frame: `L' = R L`, `K' = R K + p × L'`.
fn to_parent(f: &SymFrame, (l, k): (V3, V3), budget: &Budget) -> Result<(V3, V3), SymbolicError> {
    if *f == SymFrame::identity() {
        return Ok((l, k));
    }
    let l = mat_vec(&f.r, &l, budget)?;
    let k = add3_owned(mat_vec(&f.r, &k, budget)?, cross(&f.p, &l, budget)?);
    Ok((l, k))
}

/// `T_i = ½ Σ_j r_j ∂T_i/∂r_j` over the joint rates r_j (q̇_j, or q̇_j − q̇_p in
/// absolute coordinates), with `∂T_i/∂r_j = S_jᵀ (L, K)`: the momentum of body i
/// ([`momentum`]) carried inward one frame at a time (post, motion, pre of each joint:
/// one joint angle per step) and projected on joint j's axis (K for a revolute joint,
/// L for a prismatic one). Equal to [`kinetic_energy`] (the same function), without
/// the products of the velocities with themselves.
fn kinetic_energy_by_momentum(
    chain: &SymChain,
    i: usize,
    (w, v): &(V3, V3),
    budget: &Budget,
) -> Result<Expr, SymbolicError> {
    let mut h = momentum(w, v, &chain.bodies[i], budget)?;
    let mut parts = Vec::with_capacity(i + 1);
    for (l, j) in chain.joints[..=i].iter().enumerate().rev() {
        h = to_parent(&j.post, h, budget)?;
        let along = match j.kind {
            JointKind::Revolute => &h.1,
            JointKind::Prismatic => &h.0,
        };
        let p = dot(&j.axis, along, budget)?;
        let rate = match j.kind {
            JointKind::Revolute => joint_rate(l, j).0,
            JointKind::Prismatic => Expr::var(qd(l)),
        };
        parts.push(mul(&rate, &p, budget)?);
        if l > 0 {
            h = to_parent(&joint_motion(l, j), h, budget)?;
            h = to_parent(&j.pre, h, budget)?;
        }
    }
    Ok(Expr::sum_of(parts).scale(&Number::ratio(1, 2)))
}

/// The model terms that follow from a given inertia matrix M(q) (symmetric, n × n) and
/// gravity vector g(q): Christoffel symbols, S, c = S q̇. Links and energies are empty.
pub fn from_inertia(m: Vec<Vec<Expr>>, g: Vec<Expr>) -> Model {
    from_inertia_on(m, g, Threads::Auto)
}

/// [`from_inertia`] with its rows run as `threads` says (the same terms).
pub fn from_inertia_on(m: Vec<Vec<Expr>>, g: Vec<Expr>, threads: Threads) -> Model {
    let n = m.len();
    let par = threads.split(m.iter().flatten().map(Expr::len).sum(), PARALLEL_TERMS);
    let dm = partials(&m, par);
    let christoffel = christoffel_symbols(&dm, par);
    let skew = skew_by_partials(&m, &dm, &christoffel, par);
    drop(dm);
    let s: Vec<Vec<Expr>> = process::each(n, par, |i| {
        christoffel[i].iter().map(|cij| times_rates(cij)).collect()
    });
    let c = if rate_free(&christoffel) {
        process::each(n, par, |i| quadratic_form(&christoffel[i]))
    } else {
        process::each(n, par, |i| times_rates(&s[i]))
    };
    Model {
        n,
        links: Vec::new(),
        kinetic: Vec::new(),
        potential: Vec::new(),
        m,
        christoffel,
        s,
        c,
        g,
        skew,
    }
}

/// `∂M_ij/∂q_k` for i ≤ j (`[i][j − i][k]`, M is symmetric), the pairs (i, j) side by
/// side when `par`.
fn partials(m: &[Vec<Expr>], par: bool) -> Vec<Vec<Vec<Expr>>> {
    let n = m.len();
    let pairs: Vec<(usize, usize)> = (0..n).flat_map(|i| (i..n).map(move |j| (i, j))).collect();
    let mut all = process::each(pairs.len(), par, |p| {
        let (i, j) = pairs[p];
        (0..n).map(|k| m[i][j].diff(q(k))).collect::<Vec<_>>()
    })
    .into_iter();
    (0..n).map(|i| all.by_ref().take(n - i).collect()).collect()
}

/// `c_ijk = ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i)` (`[i][j][k]`), once per
/// unordered pair (j, k), from the partials of [`partials`]; the rows i side by side
/// when `par`.
fn christoffel_symbols(dm: &[Vec<Vec<Expr>>], par: bool) -> Vec<Vec<Vec<Expr>>> {
    let n = dm.len();
    let d = |i: usize, j: usize, k: usize| &dm[i.min(j)][i.max(j) - i.min(j)][k];
    let half = Number::ratio(1, 2);
    let row = |i: usize| {
        let mut ci = vec![vec![Expr::zero(); n]; n];
        for j in 0..n {
            for k in j..n {
                let c = Expr::sum_difference_scaled(d(i, j, k), d(i, k, j), d(j, k, i), &half);
                ci[k][j] = c.clone();
                ci[j][k] = c;
            }
        }
        ci
    };
    process::each(n, par, row)
}

/// Ṁ − 2S skew-symmetric for the S of the Christoffel symbols, decided as
/// [`Model::skew_with`] decides it but from the partials `dm` ([`partials`]) instead of
/// Ṁ: None (undecided) unless M is symmetric and no monomial of M holds a joint
/// variable (q_j only inside harmonics, no q̇, as for revolute arms). Then a term
/// `c m h(k·θ)` of M_ij gives Ṁ_ij the terms `±k_j c m q̇_j h'` and ∂M_ij/∂q_j the
/// term `±k_j c m h'` (the same coefficient operation), distinct terms distinct keys;
/// S_ij = Σ_k c_ijk q̇_k with rate-free symbols keeps c_ijk's values at the keys times
/// q̇_k. So the value of `Ṁ_ij − S_ij − S_ji` at the key `(m q̇_k, h)` is computed by
/// the same operations as that of `∂M_ij/∂q_k − c_ijk − c_jik` at `(m, h)`: the test
/// key by key is the same, without forming Ṁ (or multiplying by the rates).
fn skew_by_partials(
    m: &[Vec<Expr>],
    dm: &[Vec<Vec<Expr>>],
    christoffel: &[Vec<Vec<Expr>>],
    par: bool,
) -> Option<bool> {
    let n = m.len();
    let no_joint_factor = m.iter().flatten().all(|e| {
        e.terms()
            .all(|((mono, _), _)| mono.factors().iter().all(|f| !f.0.is_joint()))
    });
    let symmetric = (0..n).all(|i| (i + 1..n).all(|j| m[i][j] == m[j][i]));
    if !(no_joint_factor && symmetric) {
        return None;
    }
    let row = |i: usize| {
        (i..n).all(|j| {
            (0..n).all(|k| {
                let (cijk, cjik) = (&christoffel[i][j][k], &christoffel[j][i][k]);
                Expr::difference_is_zero(&dm[i][j - i][k], cijk, cjik)
            })
        })
    };
    if !par {
        return Some((0..n).all(row));
    }
    Some(process::each(n, true, row).into_iter().all(|r| r))
}

/// `Σ_k x_k q̇_k` (S_ij = Σ_k c_ijk q̇_k, c_i = Σ_j S_ij q̇_j), the parts added in
/// the order of k.
fn times_rates(x: &[Expr]) -> Expr {
    Expr::sum_times_vars(x.iter().enumerate().map(|(k, e)| (e, qd(k))))
}

/// Whether no Christoffel symbol contains a joint rate (M = M(q), as derived): then the
/// terms of `c_ijk q̇_k q̇_j` of different pairs {j, k} never share a key.
fn rate_free(christoffel: &[Vec<Vec<Expr>>]) -> bool {
    christoffel.iter().flatten().flatten().all(|e| {
        e.terms()
            .all(|((m, _), _)| m.factors().iter().all(|f| f.0.joint_qd().is_none()))
    })
}

/// `c_i = q̇ᵀ C_i q̇ = Σ_j c_ijj q̇_j² + Σ_{j<k} (c_ijk + c_ikj) q̇_j q̇_k` for rate-free
/// symbols ([`rate_free`]): the model `times_rates(S_i)` gives, with half the term
/// products. There each key of S_ij is one of c_ijk's (k distinct), so the key of
/// `q̇_j q̇_k` (j < k) gets c_ijk (from S_ij) plus c_ikj = c_ijk (from S_ik), in that
/// order, here `v + v` with the same operands; the terms are generated in key order
/// where the symbols' monomials hold no variable before the rates (sorted in one pass).
fn quadratic_form(ci: &[Vec<Expr>]) -> Expr {
    let n = ci.len();
    let mut terms = Vec::with_capacity(ci.iter().flatten().map(Expr::len).sum());
    for j in 0..n {
        let push = |terms: &mut Vec<(Key, Number)>, k: usize, double: bool| {
            let rates = Monomial::from_factors([(qd(j), 1), (qd(k), 1)]);
            terms.extend(ci[j][k].terms().map(|((m, h), v)| {
                let v = if double { v + v } else { v.clone() };
                ((m.mul(&rates), h.clone()), v)
            }));
        };
        for k in j + 1..n {
            push(&mut terms, k, true);
        }
        push(&mut terms, j, false);
    }
    Expr::from_terms(terms)
}

impl Model {
    /// Ṁ − 2S is skew-symmetric, checked exactly: N = Ṁ − 2S, N + Nᵀ = 0 (decided
    /// during the derivation where it could be, [`skew_by_partials`]; M and S as
    /// derived).
    pub fn skew_symmetric(&self) -> bool {
        self.skew.unwrap_or_else(|| self.skew_with(&self.s))
    }

    /// Ṁ − 2S is skew-symmetric for a given factorization S (n × n), checked exactly
    /// (the rows side by side for a large M).
    pub fn skew_with(&self, s: &[Vec<Expr>]) -> bool {
        let n = self.n;
        let two = Number::int(2);
        let m = &self.m;
        let row = |i: usize| {
            (i..n).all(|j| {
                if m[i][j] == m[j][i] {
                    // N_ij + N_ji = 2 (Ṁ_ij − S_ij − S_ji) for a symmetric M.
                    Expr::difference_is_zero(&m[i][j].dt(), &s[i][j], &s[j][i])
                } else {
                    let nij = &m[i][j].dt() - &s[i][j].scale(&two);
                    let nji = &m[j][i].dt() - &s[j][i].scale(&two);
                    (&nij + &nji).is_zero()
                }
            })
        };
        let size = m.iter().flatten().map(Expr::len).sum();
        if !process::split(size, PARALLEL_TERMS) {
            return (0..n).all(row);
        }
        process::each(n, true, row).into_iter().all(|r| r)
    }

    /// S q̇ = c(q, q̇) exactly: S is a factorization of the velocity terms.
    pub fn factorizes(&self, s: &[Vec<Expr>]) -> bool {
        (0..self.n).all(|i| {
            let sq = (0..self.n).fold(Expr::zero(), |acc, j| acc + &s[i][j] * &Expr::var(qd(j)));
            (&sq - &self.c[i]).is_zero()
        })
    }

    /// The Christoffel matrix C_i(q) with c_i = q̇ᵀ C_i q̇: `(C_i)_jk = c_ijk`.
    pub fn christoffel_matrix(&self, i: usize) -> &Vec<Vec<Expr>> {
        &self.christoffel[i]
    }

    /// M(q) q̈, entry by entry.
    pub fn m_qdd(&self) -> Vec<Expr> {
        // Adding the products M_ij q̈_j one by one to 0, in one sum.
        (0..self.n)
            .map(|i| {
                Expr::sum_times_vars((0..self.n).map(|j| (&self.m[i][j], Var::qdd(j as u16 + 1))))
            })
            .collect()
    }

    /// τ = M q̈ + c + g, entry by entry.
    pub fn tau(&self) -> Vec<Expr> {
        self.m_qdd()
            .into_iter()
            .enumerate()
            .map(|(i, a)| self.plus_c_g(i, a))
            .collect()
    }

    /// [`Model::tau`] from M q̈ already formed ([`Model::m_qdd`]): the same sums.
    pub fn tau_from(&self, m_qdd: &[Expr]) -> Vec<Expr> {
        (m_qdd.iter().enumerate())
            .map(|(i, a)| self.plus_c_g(i, a.clone()))
            .collect()
    }

    /// `(M q̈)_i + c_i + g_i`, added in this order.
    fn plus_c_g(&self, i: usize, m_qdd: Expr) -> Expr {
        m_qdd + &self.c[i] + &self.g[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::exact::{coordinate_map, planar, use_absolute_coordinates, PlanarSpec};
    use crate::symbolic::{compile, Angle, RatFun};

    fn num(p: i64, q: i64) -> Expr {
        Expr::constant(Number::ratio(p, q))
    }

    /// R, P, R, R planar chain with numeric data (the P joint turned by π/2).
    fn chain() -> SymChain {
        chain_with(JointKind::Prismatic)
    }

    /// [`chain`] with its second joint of kind `second`.
    fn chain_with(second: JointKind) -> SymChain {
        let link = |kind, length: Expr, angle: Angle, k: i64| {
            let r = |p: i64, q: i64| RatFun::from(num(p, q));
            let mut inertia: [[RatFun; 3]; 3] =
                std::array::from_fn(|_| std::array::from_fn(|_| r(0, 1)));
            inertia[2][2] = r(k + 1, 10);
            let com = [r(k + 2, 7), r(1, 5 + k), r(0, 1)];
            PlanarSpec {
                kind,
                length,
                angle,
                body: SymBody::from_com(&r(k + 1, 1), &com, &inertia, true, &budget()).unwrap(),
            }
        };
        planar(
            &[
                link(JointKind::Revolute, num(13, 10), Angle::pi_times(0, 1), 0),
                link(second, num(1, 2), Angle::pi_times(1, 2), 1),
                link(JointKind::Revolute, num(9, 10), Angle::pi_times(0, 1), 2),
                link(JointKind::Revolute, Expr::zero(), Angle::pi_times(0, 1), 3),
            ],
            [Expr::zero(), num(-981, 100)],
            &budget(),
        )
        .unwrap()
    }

    fn budget() -> Budget {
        Budget::new("test", BUDGET)
    }

    fn eval(e: &Expr, x: &[f64]) -> f64 {
        let vars: Vec<Var> = (1..=4u16).flat_map(|i| [Var::q(i), Var::qd(i)]).collect();
        let mut inputs = vec![0.0; 8];
        for i in 0..4 {
            inputs[2 * i] = x[i];
            inputs[2 * i + 1] = x[4 + i];
        }
        compile(e, &vars)
            .expect("all variables listed")
            .eval(&inputs)
    }

    /// The skew test from the partials decides as the one from Ṁ (exact and floating
    /// data, a perturbed Christoffel symbol that makes S not skew, one thread or the
    /// rows side by side), and leaves an M with a joint variable in a monomial (the
    /// prismatic joint of [`chain`]) to it.
    #[test]
    fn the_skew_test_from_the_partials_agrees_with_the_one_from_m_dot() {
        for float in [false, true] {
            let mut rev = chain_with(JointKind::Revolute);
            if float {
                rev = rev.to_float();
            }
            let model = lagrange(&rev, &budget()).unwrap();
            assert_eq!(model.m[0][0].has_float(), float);
            let dm = partials(&model.m, false);
            for par in [false, true] {
                let by_partials = skew_by_partials(&model.m, &dm, &model.christoffel, par);
                assert_eq!(by_partials, Some(model.skew_with(&model.s)));
            }
            assert_eq!(model.skew, Some(true));
            let mut ch = model.christoffel.clone();
            ch[1][2][0] += &Expr::constant(if float {
                Number::float(1e-3)
            } else {
                Number::ratio(1, 1000)
            });
            let s: Vec<Vec<Expr>> = (ch.iter())
                .map(|ci| ci.iter().map(|cij| times_rates(cij)).collect())
                .collect();
            assert!(!model.skew_with(&s));
            assert_eq!(skew_by_partials(&model.m, &dm, &ch, true), Some(false));
        }
        let model = lagrange(&chain(), &budget()).unwrap();
        assert_eq!(model.skew, None);
        assert!(model.skew_symmetric());
    }

    #[test]
    fn coordinate_map_sums_the_revolute_angles_only() {
        let mut c = chain();
        assert_eq!(
            coordinate_map(&c),
            vec![
                vec![1, 0, 0, 0],
                vec![0, 1, 0, 0],
                vec![0, 0, 1, 0],
                vec![0, 0, 0, 1]
            ]
        );
        use_absolute_coordinates(&mut c);
        assert_eq!(
            coordinate_map(&c),
            vec![
                vec![1, 0, 0, 0],
                vec![0, 1, 0, 0],
                vec![1, 0, 1, 0],
                vec![1, 0, 1, 1]
            ]
        );
    }

    /// M_abs(q) = T⁻ᵀ M_rel(θ) T⁻¹, c_abs = T⁻ᵀ c_rel, g_abs = T⁻ᵀ g_rel at q = T θ,
    /// q̇ = T θ̇ (T constant), checked numerically to 1e-12 (relative to the entries,
    /// which are O(10)).
    #[test]
    fn absolute_coordinates_transform_the_model_congruently() {
        let rel = lagrange(&chain(), &budget()).unwrap();
        let mut c = chain();
        use_absolute_coordinates(&mut c);
        let abs = lagrange(&c, &budget()).unwrap();
        let t: Vec<Vec<f64>> = coordinate_map(&c)
            .iter()
            .map(|r| r.iter().map(|&x| x as f64).collect())
            .collect();
        let theta = [0.3, 0.7, -1.1, 0.4];
        let theta_d = [0.5, -0.2, 0.9, -1.3];
        let mul = |v: &[f64; 4]| -> Vec<f64> {
            (0..4)
                .map(|i| (0..4).map(|k| t[i][k] * v[k]).sum())
                .collect()
        };
        let (q, qd) = (mul(&theta), mul(&theta_d));
        let x_abs: Vec<f64> = q.iter().chain(&qd).copied().collect();
        let x_rel: Vec<f64> = theta.iter().chain(&theta_d).copied().collect();
        // Tᵀ M_abs T = M_rel, Tᵀ c_abs = c_rel, Tᵀ g_abs = g_rel.
        for i in 0..4 {
            for j in 0..4 {
                let mut lhs = 0.0;
                for a in 0..4 {
                    for b in 0..4 {
                        lhs += t[a][i] * eval(&abs.m[a][b], &x_abs) * t[b][j];
                    }
                }
                let rhs = eval(&rel.m[i][j], &x_rel);
                assert!((lhs - rhs).abs() < 1e-12, "M[{i}][{j}]: {lhs} vs {rhs}");
            }
            let lc: f64 = (0..4).map(|a| t[a][i] * eval(&abs.c[a], &x_abs)).sum();
            let lg: f64 = (0..4).map(|a| t[a][i] * eval(&abs.g[a], &x_abs)).sum();
            assert!((lc - eval(&rel.c[i], &x_rel)).abs() < 1e-12, "c[{i}]");
            assert!((lg - eval(&rel.g[i], &x_rel)).abs() < 1e-12, "g[{i}]");
        }
        assert!(abs.skew_symmetric());
    }
}
