//! Exact analysis of a closed loop: equilibrium, definiteness (Sylvester), the energy
//! Lyapunov function with V̇ verified, the characteristic polynomial, Routh conditions
//! under the declared signs, transfer functions and steady-state errors, and the
//! constant feedforward that puts the equilibrium on the target.

// Index loops mirror the matrix formulas (Σ_j a_ij x_j).
#![allow(clippy::needless_range_loop)]

use super::closed_loop::{ActuatorLaw, Loop, MechanicalSystem};
use crate::symbolic::expr::{Expr, Var};
use crate::symbolic::linalg::{
    coefficients, det_within, linear_form_within, solve, solve_general, solve_within, StageBudget,
};
use crate::symbolic::routh::{self, Event, Routh};
use crate::symbolic::sign::{Assumptions, Inequality, Sign, Verdict};
use crate::symbolic::{RatFun, SymbolicError};

/// The Laplace variable.
pub fn s_var() -> Var {
    Var::free("s")
}

fn rf(e: &Expr) -> RatFun {
    RatFun::from(e.clone())
}

fn zero() -> RatFun {
    RatFun::from(Expr::zero())
}

/// The equilibrium x̄ = (q̄, z̄) of P(0) x = (b, r_I), with det P(0).
pub struct Equilibrium {
    pub q: Vec<RatFun>,
    pub z: Vec<RatFun>,
    pub det: Expr,
}

/// det P(0) under a budget (zero: no unique equilibrium).
pub fn equilibrium_det(lp: &Loop) -> Result<Expr, SymbolicError> {
    det_within(
        &lp.matrix(&Expr::zero()),
        &mut StageBudget::stage("determinant det P(0) of the equilibrium"),
    )
}

/// The unique equilibrium; an error when det P(0) = 0 or the budget is exceeded.
pub fn equilibrium(lp: &Loop) -> Result<Equilibrium, SymbolicError> {
    let mut budget = StageBudget::stage("equilibrium (Cramer's rule)");
    let (x, d) = solve_within(&lp.matrix(&Expr::zero()), &lp.rhs(), &mut budget)?;
    Ok(Equilibrium {
        q: x[..lp.n].to_vec(),
        z: x[lp.n..].to_vec(),
        det: d,
    })
}

/// The rest states of a loop without integrators whose K̄ is singular (det K̄ = 0, a
/// free body or chain: the model-only question), generic in the symbols.
pub enum Rest {
    /// K̄ q = b is consistent: every q̄ = q_p + Σ c_i v_i (v_i spanning ker K̄).
    Continuum {
        particular: Vec<RatFun>,
        directions: Vec<Vec<RatFun>>,
    },
    /// No equilibrium; the steady motion q = q₀ + v̄ t with K̄ v̄ = 0, D̄ v̄ + K̄ q₀ = b
    /// (the springs' deflections are those of q₀).
    Drift {
        velocity: Vec<RatFun>,
        offset: Vec<RatFun>,
        directions: Vec<Vec<RatFun>>,
    },
    /// Neither: b has a part no damping balances (the bodies accelerate).
    Accelerates { directions: Vec<Vec<RatFun>> },
}

/// The rest states of K̄ q = b when det K̄ = 0 (see [`Rest`]).
pub fn rest(lp: &Loop) -> Result<Rest, SymbolicError> {
    let mut budget = StageBudget::stage("open-loop equilibria (elimination)");
    let k: Vec<Vec<RatFun>> = lp.k.iter().map(|r| r.iter().map(rf).collect()).collect();
    let zeros = vec![zero(); lp.n];
    let directions = match solve_general(&k, &zeros, &mut budget)? {
        Some((_, null)) => null,
        None => unreachable!("a homogeneous system is consistent"),
    };
    if let Some((particular, _)) = solve_general(&k, &lp.b, &mut budget)? {
        return Ok(Rest::Continuum {
            particular,
            directions,
        });
    }
    // [K̄  D̄ N] (q₀, c) = b, v̄ = N c.
    let d: Vec<Vec<RatFun>> = lp.d.iter().map(|r| r.iter().map(rf).collect()).collect();
    let mut wide = k.clone();
    for (i, row) in wide.iter_mut().enumerate() {
        for v in &directions {
            let mut dn = zero();
            for j in 0..lp.n {
                let t = budget.mul_ratfun(&d[i][j], &v[j])?;
                dn = budget.add_ratfun(&dn, &t)?;
            }
            row.push(dn);
        }
    }
    let Some((x, _)) = solve_general(&wide, &lp.b, &mut budget)? else {
        return Ok(Rest::Accelerates { directions });
    };
    let mut velocity = vec![zero(); lp.n];
    for (c, v) in x[lp.n..].iter().zip(&directions) {
        for j in 0..lp.n {
            velocity[j] = &velocity[j] + &(c * &v[j]);
        }
    }
    Ok(Rest::Drift {
        velocity,
        offset: x[..lp.n].to_vec(),
        directions,
    })
}

/// c·q at rest.
pub fn output(c: &[Expr], q: &[RatFun]) -> RatFun {
    c.iter()
        .zip(q)
        .fold(zero(), |acc, (ci, qi)| &acc + &(&rf(ci) * qi))
}

/// The control forces at the equilibrium: ū = K_P (r − ȳ) + K_I z̄ + Σ g ȳ_k + u_ffw.
pub fn forces(plant: &MechanicalSystem, laws: &[ActuatorLaw], eq: &Equilibrium) -> Vec<RatFun> {
    let mut zi = 0;
    laws.iter()
        .map(|l| {
            let y = output(&plant.sensors[l.sensor].c, &eq.q);
            let mut u = &(&rf(&l.kp) * &(&l.r - &y)) + &l.ff;
            if let Some(ki) = &l.ki {
                u = &u + &(&rf(ki) * &eq.z[zi]);
                zi += 1;
            }
            for (si, g) in &l.feedback {
                u = &u + &(&rf(g) * &output(&plant.sensors[*si].c, &eq.q));
            }
            u
        })
        .collect()
}

/// What Sylvester's criterion decides about a symmetric matrix.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Definiteness {
    PositiveDefinite,
    PositiveSemidefinite,
    NotPositiveSemidefinite,
    Undecided,
}

impl Definiteness {
    pub fn text(self) -> &'static str {
        match self {
            Definiteness::PositiveDefinite => "positive definite",
            Definiteness::PositiveSemidefinite => "positive semidefinite (singular)",
            Definiteness::NotPositiveSemidefinite => "not positive semidefinite",
            Definiteness::Undecided => "undecided under the declared signs",
        }
    }
}

/// Whether A = Aᵀ.
pub fn symmetric(a: &[Vec<Expr>]) -> bool {
    (0..a.len()).all(|i| (0..i).all(|j| a[i][j] == a[j][i]))
}

fn principal(a: &[Vec<Expr>], idx: &[usize]) -> Vec<Vec<Expr>> {
    idx.iter()
        .map(|&i| idx.iter().map(|&j| a[i][j].clone()).collect())
        .collect()
}

/// Sylvester's criterion on (A + Aᵀ)/2: positive definite iff every leading principal
/// minor is > 0; positive semidefinite iff every principal minor is ≥ 0. The 2ⁿ − 1
/// minors share one budget.
pub fn definiteness(a: &[Vec<Expr>], asm: &Assumptions) -> Result<Definiteness, SymbolicError> {
    let n = a.len();
    let half = crate::symbolic::Number::ratio(1, 2);
    let sym: Vec<Vec<Expr>> = (0..n)
        .map(|i| (0..n).map(|j| (&a[i][j] + &a[j][i]).scale(&half)).collect())
        .collect();
    let mut budget = StageBudget::stage("definiteness (principal minors)");
    let mut minor = |idx: &[usize]| -> Result<Sign, SymbolicError> {
        Ok(asm.sign(&det_within(&principal(&sym, idx), &mut budget)?))
    };
    let mut leading = Vec::new();
    for k in 1..=n {
        leading.push(minor(&(0..k).collect::<Vec<_>>())?);
    }
    if leading.iter().all(|s| *s == Sign::Positive) {
        return Ok(Definiteness::PositiveDefinite);
    }
    let mut all = Vec::new();
    for mask in 1u64..(1 << n) {
        let idx: Vec<usize> = (0..n).filter(|i| mask & (1 << i) != 0).collect();
        all.push(minor(&idx)?);
    }
    Ok(if all.contains(&Sign::Negative) {
        Definiteness::NotPositiveSemidefinite
    } else if all.iter().all(|s| matches!(s, Sign::Positive | Sign::Zero)) {
        Definiteness::PositiveSemidefinite
    } else {
        Definiteness::Undecided
    })
}

/// The energy Lyapunov function and its verified derivative.
pub struct Lyapunov {
    /// V = ½ q̇ᵀ M̄ q̇ + ½ Σ k (Δx)² + ½ Σ K_P (r − y)²/γ − qᵀ f_c (constant forces;
    /// collocated sensors y = γ q_a), or
    /// ½ q̇ᵀ M̄ q̇ + ½ qᵀ K̄ q − qᵀ b when the laws are not potential forces.
    pub v: RatFun,
    /// V̇ along the closed loop (q̈ = M̄⁻¹(b − D̄ q̇ − K̄ q)), computed.
    pub v_dot: RatFun,
    /// −q̇ᵀ D̄ q̇.
    pub expected: Expr,
    pub verified: bool,
    /// ∇_q V = K̄ q − b and ∂²V/∂q̇² = M̄: V − V(q̄, 0) = ½ q̇ᵀM̄q̇ + ½ (q − q̄)ᵀK̄(q − q̄).
    pub gradient_ok: bool,
    /// Whether V is written as physical energies.
    pub physical: bool,
}

fn half(r: &RatFun) -> RatFun {
    r.scale(&crate::symbolic::Number::ratio(1, 2))
}

/// xᵀ A x.
fn quad(a: &[Vec<Expr>], x: &[Expr]) -> Expr {
    let mut s = Expr::zero();
    for i in 0..x.len() {
        for j in 0..x.len() {
            s += &(&(&a[i][j] * &x[i]) * &x[j]);
        }
    }
    s
}

/// V, V̇ for a loop without integrators whose M̄ and K̄ are symmetric; `extra` are
/// constant forces added to b (a feedforward), whose potential −qᵀ u enters V.
pub fn lyapunov(plant: &MechanicalSystem, laws: &[ActuatorLaw], lp: &Loop) -> Option<Lyapunov> {
    if !lp.integrators.is_empty() || !symmetric(&lp.m) || !symmetric(&lp.k) {
        return None;
    }
    let n = lp.n;
    let q: Vec<Expr> = (1..=n as u16).map(Expr::q).collect();
    let qd: Vec<Expr> = (1..=n as u16).map(Expr::qd).collect();
    let kinetic = half(&rf(&quad(&lp.m, &qd)));
    // A law is a potential force when its sensor is collocated, y = γ q_a: then
    // U = K_P (r − y)² / (2γ) has ∂U/∂q_a = −K_P (r − y).
    let physical = laws.iter().all(|l| {
        let s = &plant.sensors[l.sensor];
        l.feedback.is_empty()
            && s.cv.iter().all(Expr::is_zero)
            && !s.c[l.actuator].is_zero()
            && (0..n).all(|j| j == l.actuator || s.c[j].is_zero())
    });
    let potential = if physical {
        physical_potential(plant, laws, &q)?
    } else {
        let mut v = half(&rf(&quad(&lp.k, &q)));
        for (i, b) in lp.b.iter().enumerate() {
            v = &v - &(b * &rf(&q[i]));
        }
        v
    };
    let v = &kinetic + &potential;
    let v_dot = v_dot(lp, &v, &q, &qd)?;
    let expected = -quad(&lp.d, &qd);
    let verified = v_dot.equals(&rf(&expected));
    let gradient_ok = gradient_ok(lp, &v, &q);
    Some(Lyapunov {
        v,
        v_dot,
        expected,
        verified,
        gradient_ok,
        physical,
    })
}

/// The potential as physical energies: ½ Σ k (Δx)² + ½ Σ K_P (r − y)²/γ − qᵀ f_c (None
/// when a sensor gain γ does not divide).
fn physical_potential(
    plant: &MechanicalSystem,
    laws: &[ActuatorLaw],
    q: &[Expr],
) -> Option<RatFun> {
    let mut v = zero();
    for sp in &plant.springs {
        let dx = match sp.b {
            Some(b) => &q[sp.a] - &q[b],
            None => q[sp.a].clone(),
        };
        v = &v + &half(&rf(&(&sp.k * &(&dx * &dx))));
    }
    let mut consts: Vec<RatFun> = plant.f.clone();
    for l in laws {
        let y = output(
            &plant.sensors[l.sensor].c,
            &q.iter().map(rf).collect::<Vec<_>>(),
        );
        let e = &l.r - &y;
        let gamma = rf(&plant.sensors[l.sensor].c[l.actuator]);
        let u = (&rf(&l.kp) * &(&e * &e)).div(&gamma).ok()?;
        v = &v + &half(&u);
        consts[l.actuator] = &consts[l.actuator] + &l.ff;
    }
    for (i, f) in consts.iter().enumerate() {
        v = &v - &(f * &rf(&q[i]));
    }
    Some(v)
}

/// V̇ = ∇_q V · q̇ + ∇_q̇ V · q̈ along q̈ = M̄⁻¹ (b − D̄ q̇ − K̄ q).
fn v_dot(lp: &Loop, v: &RatFun, q: &[Expr], qd: &[Expr]) -> Option<RatFun> {
    let n = lp.n;
    let rhs: Vec<RatFun> = (0..n)
        .map(|i| {
            let mut e = Expr::zero();
            for j in 0..n {
                e -= &(&lp.d[i][j] * &qd[j]);
                e -= &(&lp.k[i][j] * &q[j]);
            }
            &lp.b[i] + &rf(&e)
        })
        .collect();
    let (qdd, _) = solve(&lp.m, &rhs).ok()?;
    let mut v_dot = zero();
    for i in 0..n {
        v_dot = &v_dot + &(&v.diff(Var::q(i as u16 + 1)) * &rf(&qd[i]));
        v_dot = &v_dot + &(&v.diff(Var::qd(i as u16 + 1)) * &qdd[i]);
    }
    Some(v_dot)
}

/// ∇_q V = K̄ q − b and ∂²V/∂q̇² = M̄.
fn gradient_ok(lp: &Loop, v: &RatFun, q: &[Expr]) -> bool {
    let n = lp.n;
    (0..n).all(|i| {
        let mut g = -&lp.b[i];
        for j in 0..n {
            g = &g + &rf(&(&lp.k[i][j] * &q[j]));
        }
        let hess_ok = (0..n).all(|j| {
            v.diff(Var::qd(i as u16 + 1))
                .diff(Var::qd(j as u16 + 1))
                .equals(&rf(&lp.m[i][j]))
        });
        hess_ok && v.diff(Var::q(i as u16 + 1)).equals(&g)
    })
}

/// The characteristic polynomial det P(s), as coefficients by power; an error when
/// the symbolic determinant exceeds its budget.
pub fn characteristic(lp: &Loop) -> Result<(Expr, Vec<Expr>), SymbolicError> {
    let s = s_var();
    let mut budget = StageBudget::stage("characteristic polynomial det P(s)");
    let p = det_within(&lp.matrix(&Expr::var(s)), &mut budget)?;
    let c = coefficients(&p, s);
    Ok((p, c))
}

/// The Routh analysis of a characteristic polynomial.
pub struct RouthResult {
    pub table: Routh,
    /// First column in the limit ε → 0⁺.
    pub first_column: Vec<RatFun>,
    /// Each first-column entry's condition (relative to the sign of a_n).
    pub verdicts: Vec<Verdict>,
    /// The distinct conditions.
    pub conditions: Vec<Inequality>,
    pub stability: Stability,
}

impl RouthResult {
    /// A row of zeros was met: the conditions are necessary, not sufficient.
    pub fn zero_row(&self) -> bool {
        self.table
            .events
            .iter()
            .any(|e| matches!(e, Event::ZeroRow { .. }))
    }
}

/// The verdict of the Routh criterion.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Stability {
    Stable,
    Unstable,
    /// A row of zeros: roots symmetric about the origin; at best marginally stable.
    NotAsymptotic,
    Conditional,
}

impl Stability {
    pub fn text(&self) -> &'static str {
        match self {
            Stability::Stable => "asymptotically stable",
            Stability::Unstable => "unstable",
            Stability::NotAsymptotic => {
                "not asymptotically stable (roots symmetric about the origin)"
            }
            Stability::Conditional => "asymptotically stable iff the conditions hold",
        }
    }
}

/// The Routh table of Σ coeffs[k] s^k and its conditions, each simplified under the
/// declared signs and the conditions before it (a condition `K_D > 0` makes `K_D`
/// positive in the next ones, so `K_D² K_P − K_D K_I M > 0` reads `K_D K_P − K_I M > 0`).
pub fn routh_analysis(coeffs: &[Expr], asm: &Assumptions) -> Result<RouthResult, SymbolicError> {
    let c: Vec<RatFun> = coeffs.iter().map(rf).collect();
    let table = routh::table(&c)?;
    let first_column = table.first_column_limit();
    let lead = first_column[0].clone();
    let lead_positive = asm.sign_ratfun(&lead) == Sign::Positive;
    let mut known = asm.clone();
    let mut verdicts = Vec::new();
    let mut conditions: Vec<Inequality> = Vec::new();
    for f in &first_column[1..] {
        let r = if lead_positive {
            f.clone()
        } else {
            f.div(&lead)?
        };
        let v = known.positive_condition(&r);
        if let Verdict::Requires(i) = &v {
            if !conditions.iter().any(|c| c.lhs().equals(&i.lhs())) {
                known.assume(i);
                conditions.push(i.clone());
            }
        }
        verdicts.push(v);
    }
    let zero_row = table
        .events
        .iter()
        .any(|e| matches!(e, Event::ZeroRow { .. }));
    let stability = if verdicts.contains(&Verdict::Fails) {
        Stability::Unstable
    } else if zero_row {
        Stability::NotAsymptotic
    } else if conditions.is_empty() {
        Stability::Stable
    } else {
        Stability::Conditional
    };
    Ok(RouthResult {
        table,
        first_column,
        verdicts,
        conditions,
        stability,
    })
}

/// Transfer functions of a single loop.
pub struct Transfer {
    /// P(s) = y(s)/u(s) of the open-loop plant.
    pub plant: RatFun,
    /// C(s) = K_P + K_I/s + K_D s.
    pub controller: RatFun,
    /// W(s) = y(s)/r(s) of the closed loop.
    pub closed: RatFun,
    /// W_e(s) = e(s)/r(s) = 1 − W(s).
    pub error: RatFun,
    /// lim_{s→0} W_e(s) (step), and lim_{s→0} W_e(s)/s (ramp; None = ∞).
    pub step_error: Option<RatFun>,
    pub ramp_error: Option<RatFun>,
}

fn at_zero(e: &Expr) -> Expr {
    coefficients(e, s_var())[0].clone()
}

/// P(s), C(s), W(s), W_e(s) and the final-value errors of the one law.
pub fn transfer(
    plant: &MechanicalSystem,
    law: &ActuatorLaw,
    lp: &Loop,
) -> Result<Transfer, SymbolicError> {
    let s = Expr::var(s_var());
    let n = plant.names.len();
    let sensor = &plant.sensors[law.sensor];
    let ys: Vec<Expr> = (0..n)
        .map(|i| &sensor.c[i] + &(&sensor.cv[i] * &s))
        .collect();
    let plant_tf = plant_transfer(plant, law, &ys, &s)?;
    let mut controller = rf(&law.kp);
    if let Some(ki) = &law.ki {
        controller = &controller + &RatFun::new(ki.clone(), s.clone())?;
    }
    if let Some(kd) = &law.kd {
        controller = &controller + &rf(&(kd * &s));
    }
    // ∂(rhs)/∂r: K_P on the actuator's row, 1 on the integrator's row.
    let mut g = vec![zero(); lp.size()];
    g[law.actuator] = rf(&law.kp);
    if law.ki.is_some() {
        g[n] = RatFun::from(Expr::one());
    }
    let mut budget = StageBudget::stage("transfer function W(s)");
    let closed = linear_form_within(&lp.matrix(&s), &g, &ys, &mut budget)?;
    // W_e = 1 − N/d = (d − N)/d, built at once (one normalisation).
    let error = RatFun::new(&closed.den - &closed.num, closed.den.clone())?;
    let (step_error, ramp_error) = final_value_errors(&error);
    Ok(Transfer {
        plant: plant_tf,
        controller,
        closed,
        error,
        step_error,
        ramp_error,
    })
}

/// P(s) = y(s)/u(s) of the open plant: (M s² + D s + K) q = e_a u, y = (C + C_v s) q.
fn plant_transfer(
    plant: &MechanicalSystem,
    law: &ActuatorLaw,
    ys: &[Expr],
    s: &Expr,
) -> Result<RatFun, SymbolicError> {
    let n = plant.names.len();
    let open: Vec<Vec<Expr>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| &(&(&plant.m[i][j] * &(s * s)) + &(&plant.d[i][j] * s)) + &plant.k[i][j])
                .collect()
        })
        .collect();
    let mut ea = vec![zero(); n];
    ea[law.actuator] = RatFun::from(Expr::one());
    let mut budget = StageBudget::stage("transfer function P(s)");
    linear_form_within(&open, &ea, ys, &mut budget)
}

/// The final-value errors of W_e = N_e/d_e: the step error N_e(0)/d_e(0) and, where
/// that is zero, the ramp error N_e′(0)/d_e(0) (`None` where a value is undefined).
fn final_value_errors(error: &RatFun) -> (Option<RatFun>, Option<RatFun>) {
    let (n0, d0) = (at_zero(&error.num), at_zero(&error.den));
    let step_error = RatFun::new(n0.clone(), d0.clone()).ok();
    let ramp_error = if n0.is_zero() {
        let n1 = coefficients(&error.num, s_var())
            .get(1)
            .cloned()
            .unwrap_or_else(Expr::zero);
        RatFun::new(n1, d0).ok()
    } else {
        None
    };
    (step_error, ramp_error)
}

/// The constant feedforward u_ffw (one per law) with C q̄ = r at the equilibrium:
/// [K̄ −B; C 0] (q̄, u_ffw) = (b, r). `Ok(None)` when that system is singular.
#[allow(clippy::type_complexity)]
pub fn feedforward(
    plant: &MechanicalSystem,
    laws: &[ActuatorLaw],
    lp: &Loop,
) -> Result<Option<(Vec<RatFun>, Vec<RatFun>)>, SymbolicError> {
    let (n, m) = (lp.n, laws.len());
    let mut a = vec![vec![Expr::zero(); n + m]; n + m];
    for i in 0..n {
        a[i][..n].clone_from_slice(&lp.k[i]);
    }
    for (j, l) in laws.iter().enumerate() {
        a[l.actuator][n + j] = -Expr::one();
        a[n + j][..n].clone_from_slice(&plant.sensors[l.sensor].c);
    }
    let mut rhs = lp.b.clone();
    rhs.extend(laws.iter().map(|l| l.r.clone()));
    let mut budget = StageBudget::stage("feedforward (Cramer's rule)");
    if det_within(&a, &mut budget)?.is_zero() {
        return Ok(None);
    }
    let (x, _) = solve_within(&a, &rhs, &mut budget)?;
    Ok(Some((x[..n].to_vec(), x[n..].to_vec())))
}
