//! The loop at the numeric instance: its state space, eigenvalues and verdict, the exact
//! Routh count, the values of the symbolic conditions, the feedforward and integral
//! variants, and the RK4 step response from rest compared with the equilibrium or the
//! drift.

use super::analysis::{self, Rest};
use super::closed_loop::{subst_ratfun, Instance, Loop};
use super::numeric::{self, EigenVerdict, ExactRouth, Response, Spectrum, StateSpace};
use super::stages::{Corrected, IntegralLoop, LinearSystemError, RestState};
use crate::symbolic::expr::Expr;
use crate::symbolic::sign::{number_sign, Inequality, Sign};
use crate::symbolic::RatFun;

/// Most fixed RK4 steps a step-response check may take.
const MAX_SIMULATION_STEPS: f64 = 2e6;

/// Most RK4 work, steps × (state dimension)², a step response may take (a few
/// seconds).
const MAX_SIMULATION_WORK: f64 = 2e8;

/// A state past this multiple of the equilibrium's size ends the response as diverged.
const DIVERGED: f64 = 1e6;

/// What the numbers say about one loop at the instance.
pub struct NumericLoop {
    /// q̄ (None: the free system has no unique equilibrium).
    pub q_bar: Option<Vec<f64>>,
    pub eigenvalues: Vec<(f64, f64)>,
    pub eig: EigenVerdict,
    pub routh: Option<ExactRouth>,
    /// The verdict and what decided it.
    pub verdict: (Spectrum, &'static str),
    /// Each condition's value (None beyond the floating-point range) and exact truth.
    pub conditions: Vec<(Option<f64>, bool)>,
    /// The symbolic Routh table had no zero row (its conditions are sufficient).
    pub sufficient: bool,
    pub ss: StateSpace,
}

/// The symbolic results a numeric loop is checked against.
pub struct Symbolic<'a> {
    pub coeffs: &'a [Expr],
    pub q_bar: Option<&'a [RatFun]>,
    pub conditions: &'a [Inequality],
    pub sufficient: bool,
}

pub fn numeric_loop(
    lp: &Loop,
    sy: &Symbolic,
    inst: &Instance,
) -> Result<Option<NumericLoop>, LinearSystemError> {
    let Some(ss) = numeric::state_space(lp, inst).map_err(LinearSystemError::Instance)? else {
        return Ok(None);
    };
    let mut q_bar = None;
    if let Some(q) = sy.q_bar {
        let mut v = Vec::new();
        for (i, r) in q.iter().enumerate() {
            match numeric::ratio(r, inst, &format!("q̄[{}]", i + 1))
                .map_err(LinearSystemError::Instance)?
            {
                Some(x) => v.push(x),
                None => return Ok(None),
            }
        }
        q_bar = Some(v);
    }
    let conditions = sy
        .conditions
        .iter()
        .map(|c| condition_at(&c.lhs(), inst))
        .collect();
    let eigenvalues = numeric::eigenvalues(&ss).map_err(LinearSystemError::Instance)?;
    let eig = numeric::classify(&ss, &eigenvalues);
    let routh = numeric::exact_routh(sy.coeffs, inst);
    let verdict = numeric::decide(&eig, routh.as_ref());
    Ok(Some(NumericLoop {
        q_bar,
        eigenvalues,
        eig,
        routh,
        verdict,
        conditions,
        sufficient: sy.sufficient,
        ss,
    }))
}

/// A condition's left-hand side at the instance: its value when finite, and whether it
/// is > 0 (exactly; false where it is undefined).
fn condition_at(lhs: &RatFun, inst: &Instance) -> (Option<f64>, bool) {
    let Some(r) = subst_ratfun(lhs, inst) else {
        return (None, false);
    };
    let (Some(n), Some(d)) = (r.num.as_constant(), r.den.as_constant()) else {
        return (None, false);
    };
    let v = n.to_f64() / d.to_f64();
    let positive = number_sign(&n).times(number_sign(&d)) == Sign::Positive;
    (v.is_finite().then_some(v), positive)
}

/// The feedforward's q̄ and the integral loop at the instance.
pub struct Variants {
    pub feedforward_q_bar: Option<Vec<f64>>,
    pub integral: Option<NumericLoop>,
}

/// The variants at the instance (each when its loop has numbers there).
pub fn variants(
    inst: &Instance,
    ffw: Option<&Corrected>,
    integral: Option<&IntegralLoop>,
) -> Result<Variants, LinearSystemError> {
    let mut out = Variants {
        feedforward_q_bar: None,
        integral: None,
    };
    if let Some(c) = ffw {
        if let Ok((_, c2)) = analysis::characteristic(&c.lp) {
            let sy2 = Symbolic {
                coeffs: &c2,
                q_bar: Some(&c.q_bar),
                conditions: &[],
                sufficient: true,
            };
            if let Some(n2) = numeric_loop(&c.lp, &sy2, inst)? {
                out.feedforward_q_bar = Some(n2.q_bar.unwrap_or_default());
            }
        }
    }
    if let Some(il) = integral {
        let sy3 = Symbolic {
            coeffs: &il.coeffs,
            q_bar: Some(&il.q_bar),
            conditions: &il.conditions,
            sufficient: il.sufficient,
        };
        out.integral = numeric_loop(&il.lp, &sy3, inst)?;
    }
    Ok(out)
}

/// The RK4 step: given, or min(T/2000, 0.05/|λ|max); refused beyond the work limits
/// (the message).
pub fn step(duration: f64, step: Option<f64>, nl: &NumericLoop) -> Result<f64, String> {
    let fastest = nl
        .eigenvalues
        .iter()
        .map(|e| e.0.hypot(e.1))
        .fold(1e-9, f64::max);
    let h = step.unwrap_or_else(|| (duration / 2000.0).min(0.05 / fastest));
    let steps = duration / h;
    let size = nl.ss.a.nrows() as f64;
    if !steps.is_finite()
        || steps > MAX_SIMULATION_STEPS
        || steps * size * size > MAX_SIMULATION_WORK
    {
        let limit = MAX_SIMULATION_STEPS.min(MAX_SIMULATION_WORK / (size * size));
        return Err(format!(
            "{duration:.3e} s at a step of {h:.3e} s is more than the limit of {limit:.3e} RK4 steps for a state of dimension {size} (the fastest mode has |λ| = {fastest:.3e} 1/s)"
        ));
    }
    Ok(h)
}

/// The step response from rest and how it ended.
pub struct StepResponse {
    /// The step [s] and the divergence threshold on |x|∞.
    pub h: f64,
    pub limit: f64,
    pub resp: Response,
    /// q at the end.
    pub final_q: Vec<f64>,
    pub end: ResponseEnd,
    /// Within 1e-3 (relative) of the equilibrium or the drift.
    pub converged: bool,
}

/// What the end of the response is compared with.
pub enum ResponseEnd {
    /// max |q(T) − q̄|.
    Equilibrium { q_bar: Vec<f64>, error: f64 },
    /// The free system: q̇(T), the drift v̄ (if any), max |q̇(T) − v̄|.
    Velocity {
        qd: Vec<f64>,
        drift: Option<Vec<f64>>,
        error: f64,
    },
}

/// The RK4 response from rest at step `h`, over `duration`.
pub fn step_response(
    nl: &NumericLoop,
    rest: &RestState,
    inst: &Instance,
    duration: f64,
    h: f64,
) -> Result<StepResponse, LinearSystemError> {
    let limit = match numeric::rest_state(&nl.ss) {
        Some(x) if rest.unique().is_some() => DIVERGED * x.amax().max(f64::MIN_POSITIVE),
        _ => 1e150,
    };
    let resp = numeric::simulate(&nl.ss, duration, h, limit);
    let n = nl.ss.n;
    let last = resp.x.last().expect("at least the initial state").clone();
    let final_q: Vec<f64> = (0..n).map(|i| last[i]).collect();
    let (end, converged) = match &nl.q_bar {
        Some(q_bar) => {
            let scale = q_bar.iter().fold(1.0f64, |m, x| m.max(x.abs()));
            let error = max_diff(&final_q, q_bar);
            let q_bar = q_bar.clone();
            (
                ResponseEnd::Equilibrium { q_bar, error },
                error <= 1e-3 * scale,
            )
        }
        None => open_end(rest, inst, &last, n)?,
    };
    Ok(StepResponse {
        h,
        limit,
        resp,
        final_q,
        end,
        converged,
    })
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

/// The free system with no unique equilibrium: q̇ at the end against the steady drift
/// (or rest for a continuum of equilibria).
fn open_end(
    rest: &RestState,
    inst: &Instance,
    last: &nalgebra::DVector<f64>,
    n: usize,
) -> Result<(ResponseEnd, bool), LinearSystemError> {
    let qd: Vec<f64> = (0..n).map(|i| last[n + i]).collect();
    let drift = match rest {
        RestState::Open(Rest::Drift { velocity, .. }) => {
            let mut v = Vec::new();
            for (i, r) in velocity.iter().enumerate() {
                let what = format!("v̄[{}]", i + 1);
                let x = numeric::ratio(r, inst, &what).map_err(LinearSystemError::Instance)?;
                v.push(x.unwrap_or(0.0));
            }
            Some(v)
        }
        _ => None,
    };
    let target = drift.clone().unwrap_or_else(|| vec![0.0; n]);
    let scale = target.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    let error = max_diff(&qd, &target);
    let converged = error <= 1e-3 * scale;
    Ok((ResponseEnd::Velocity { qd, drift, error }, converged))
}
