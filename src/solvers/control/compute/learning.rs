//! Iterative learning of gravity compensation: with u = β K_P (q_d − q) − K_D q̇ + u_{k−1},
//! iteration k settles at the q_k with β K_P (q_d − q_k) + u_{k−1} = g(q_k), and the
//! feedforward is updated to u_k = β K_P (q_d − q_k) + u_{k−1} = g(q_k).
//!
//! With δ_k = q_k − q_d: β K_P δ_k = g(q_{k−1}) − g(q_k), so
//! (β K_P,min − α) ‖δ_k‖ ≤ α ‖δ_{k−1}‖ and ‖δ_k‖ ≤ ρ ‖δ_{k−1}‖, ρ = α / (β K_P,min − α),
//! a contraction when β K_P,min > 2α; ‖δ_k‖ ≤ ρ^k ‖δ_0‖ ≤ tol after
//! N = ⌈ln(tol/‖δ_0‖)/ln ρ⌉ iterations. The actual q_k come from Newton's method on the
//! equilibrium equation (from q_{k−1}), within the file's iteration budget.

use nalgebra::{DMatrix, DVector};

use crate::numerics::newton;
use crate::symbolic::{compile_set, Expr, Var};

use super::gains::{numbers, Alpha};
use super::{ControlError, Learning, Setpoint, Terms};
use crate::solvers::control::input::ControlInput as Input;

/// The computed sequence.
pub struct LearningRun {
    /// ρ = α/(β K_P,min − α) (when β K_P,min > α).
    pub rho: Option<f64>,
    /// The guaranteed iteration count for the tolerance (when ρ < 1).
    pub guaranteed: Option<usize>,
    /// q_k, u_k, ‖q_k − q_d‖ and the bound ρ‖q_{k−1} − q_d‖ for k = 0, 1, ….
    pub steps: Vec<LearningStep>,
    /// The tolerance was reached within the budget.
    pub converged: Option<bool>,
}

pub struct LearningStep {
    pub q: Vec<f64>,
    pub u: Vec<f64>,
    pub error: f64,
    pub bound: Option<f64>,
}

/// The sequence of equilibria, numerically (every symbol needs a value).
pub fn run(
    input: &Input,
    t: &Terms,
    l: &Learning,
    alpha: Option<&Alpha>,
) -> Result<LearningRun, ControlError> {
    let n = t.g.len();
    let not_numeric = |s: &str| ControlError::NotNumeric {
        what: "the learning sequence".into(),
        symbol: s.into(),
    };
    let Setpoint::Given(qd) = &input.setpoint else {
        return Err(not_numeric("q_d"));
    };
    let qd = DVector::from_iterator(n, qd.iter().map(|a| a.to_f64()));
    let kp = numbers(&input.kp, &input.values).ok_or_else(|| not_numeric("kp"))? * l.beta;
    let kmin = kp.diagonal().iter().copied().fold(f64::INFINITY, f64::min);
    let rho = alpha
        .and_then(|a| a.number)
        .filter(|a| kmin > *a)
        .map(|a| a / (kmin - a));
    let steps = iterate(input, t, l, &kp, &qd, rho)?;
    let e0 = steps[0].error;
    let guaranteed = rho
        .filter(|r| *r < 1.0 && *r > 0.0)
        .zip(l.tolerance)
        .map(|(r, tol)| {
            if e0 <= tol {
                0
            } else {
                ((tol / e0).ln() / r.ln()).ceil() as usize
            }
        });
    let converged = l
        .tolerance
        .map(|tol| steps.last().is_some_and(|s| s.error <= tol));
    Ok(LearningRun {
        rho,
        guaranteed,
        steps,
        converged,
    })
}

/// The equilibria q_0, q_1, … of the iterations (β K_P in `kp`), until the tolerance or
/// the budget.
fn iterate(
    input: &Input,
    t: &Terms,
    l: &Learning,
    kp: &DMatrix<f64>,
    qd: &DVector<f64>,
    rho: Option<f64>,
) -> Result<Vec<LearningStep>, ControlError> {
    let (g, dg) = gravity(t, input, qd.len())?;
    let mut u = DVector::from_vec(l.u0.clone());
    let mut q = qd.clone();
    let mut steps: Vec<LearningStep> = Vec::new();
    for k in 0..=l.iterations {
        // The residual r(x) = β K_P (q_d − x) + u − g(x) is Newton's error of f = −r, whose
        // Jacobian is β K_P + ∂g/∂q.
        let f = |x: &DVector<f64>| kp * (qd - x) + &u - g(x);
        let jac = |x: &DVector<f64>| Some(kp + dg(x));
        q = newton::square(f, jac, &q, (1e-13, 1e-9), 100).ok_or_else(|| {
            ControlError::NoEquilibrium {
                iteration: k,
                residual: f(&q).norm(),
            }
        })?;
        u = kp * (qd - &q) + &u;
        let error = (&q - qd).norm();
        let bound = rho.zip(steps.last()).map(|(r, s)| r * s.error);
        steps.push(LearningStep {
            q: q.iter().copied().collect(),
            u: u.iter().copied().collect(),
            error,
            bound,
        });
        if l.tolerance.is_some_and(|tol| error <= tol) || error == 0.0 {
            break;
        }
    }
    Ok(steps)
}

type Vf = Box<dyn Fn(&DVector<f64>) -> DVector<f64>>;
type Mf = Box<dyn Fn(&DVector<f64>) -> DMatrix<f64>>;

/// g(q) and ∂g/∂q as numeric functions of q.
fn gravity(t: &Terms, input: &Input, n: usize) -> Result<(Vf, Mf), ControlError> {
    let q: Vec<Var> = (1..=n).map(|i| Var::q(i as u16)).collect();
    let mut vars = q.clone();
    let mut fixed = Vec::new();
    for e in t.g.iter().chain(t.dg.iter().flatten()) {
        for v in e.vars() {
            if v.joint_q().is_none() && !vars.contains(&v) {
                let x = input
                    .values
                    .get(&v)
                    .ok_or_else(|| ControlError::NotNumeric {
                        what: "the learning sequence".into(),
                        symbol: v.name(),
                    })?;
                vars.push(v);
                fixed.push(*x);
            }
        }
    }
    let g = compile_set(&t.g, &vars)?;
    let flat: Vec<Expr> = t.dg.iter().flatten().cloned().collect();
    let dg = compile_set(&flat, &vars)?;
    let args = move |x: &DVector<f64>, fixed: &[f64]| {
        x.iter()
            .copied()
            .chain(fixed.iter().copied())
            .collect::<Vec<f64>>()
    };
    let f2 = fixed.clone();
    Ok((
        Box::new(move |x| DVector::from_vec(g.eval(&args(x, &fixed)))),
        Box::new(move |x| DMatrix::from_row_slice(n, n, &dg.eval(&args(x, &f2)))),
    ))
}
