//! The control laws and their gain conditions from the exact model of the robot: plain
//! functions from the typed [`Input`](super::input::Input) to typed results.
//!
//! - [`Terms`]: M(q), c(q, q̇) = S(q, q̇) q̇, g(q), ∂g/∂q and g = Y_g(q) a_g of the
//!   Lagrangian (`algorithms::lagrange`), with the viscous friction F_v q̇ of the file.
//! - [`laws`]: the law of the scheme in closed form (course notation), with its reference
//!   signals, regressor, update law, closed-loop error dynamics and what it needs.
//! - [`gains`]: α ≥ sup ‖∂g/∂q‖ (exact where the bound is one entry), K_P,min > α and
//!   the sign conditions, the largest gains under box torque bounds.
//! - [`learning`]: the iterative learning of gravity: contraction, bound, iteration
//!   count and the actual sequence of equilibria.

pub mod gains;
pub mod laws;
pub mod learning;
pub mod matrix;

use std::fmt;

use crate::algorithms::{lagrange, parametrization};
use crate::symbolic::{Budget, Expr, SymbolicError, Var};

use super::input::ControlInput as Input;
pub use crate::solvers::control::input::{Learning, Scheme, Setpoint};
pub use gains::{Alpha, Condition, GainBounds};
pub use laws::Law;
pub use learning::LearningRun;

/// `f = Y a + rest`.
#[derive(Clone, Debug)]
pub struct Regressor {
    pub y: Vec<Vec<Expr>>,
    pub a: Vec<Expr>,
    /// The part without dynamic parameters (zero when every mass is a symbol).
    pub rest: Vec<Expr>,
}

/// The minimal `f = Y a + rest` of exact entries, the `known` symbols in Y and every
/// other declared symbol a dynamic parameter (`algorithms::parametrization`).
pub fn regressor(entries: &[Expr], known: &[Var]) -> Result<Regressor, SymbolicError> {
    let budget = Budget::new("regressor of the control law", parametrization::BUDGET);
    let p = parametrization::parametrize_with_known(entries, known, &budget)?;
    Ok(Regressor {
        y: p.y,
        a: p.coefficients,
        rest: p.rest,
    })
}

/// The model terms a law is written with.
pub struct Terms {
    pub m: Vec<Vec<Expr>>,
    pub s: Vec<Vec<Expr>>,
    pub c: Vec<Expr>,
    pub g: Vec<Expr>,
    /// ∂g/∂q.
    pub dg: Vec<Vec<Expr>>,
    /// F_v q̇ (zero without friction).
    pub friction: Vec<Expr>,
    /// g = Y_g(q) a_g (when g ≠ 0).
    pub g_regressor: Option<Regressor>,
}

/// Everything the solver reports.
pub struct ControlOutcome {
    pub terms: Terms,
    pub law: Law,
    pub alpha: Option<Alpha>,
    pub conditions: Vec<Condition>,
    pub learning: Option<LearningRun>,
    pub bounds: Option<GainBounds>,
}

/// A run-time failure with its deciding numbers.
#[derive(Debug)]
pub enum ControlError {
    /// The exact model or law exceeded its budget or has no exact form.
    Symbolic(SymbolicError),
    /// An iteration of the learning scheme found no equilibrium.
    NoEquilibrium { iteration: usize, residual: f64 },
    /// A number needed by a numeric step has no value.
    NotNumeric { what: String, symbol: String },
}

impl fmt::Display for ControlError {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self {
            ControlError::Symbolic(e) => write!(f, "{}", e.message),
            ControlError::NoEquilibrium {
                iteration,
                residual,
            } => write!(
                f,
                "iteration {iteration} of the learning scheme: Newton's method found no \
                 equilibrium (residual {residual:.3e})"
            ),
            ControlError::NotNumeric { what, symbol } => {
                write!(f, "{what} needs a number for the symbol `{symbol}`")
            }
        }
    }
}

impl ControlError {
    /// What to do about it.
    pub fn hint(&self) -> &'static str {
        match self {
            ControlError::Symbolic(_) => "use fewer symbols or a smaller robot",
            ControlError::NoEquilibrium { .. } => {
                "raise kp or beta (the contraction condition fails), or change u0"
            }
            ControlError::NotNumeric { .. } => "give the symbol a value in [symbols]",
        }
    }
}

impl From<SymbolicError> for ControlError {
    fn from(e: SymbolicError) -> Self {
        ControlError::Symbolic(e)
    }
}

/// The work allowance of the model and the law.
pub const BUDGET: u64 = 2_000_000;

/// The law, its conditions and, where asked, the learning sequence and gain limits.
pub fn run(input: &Input) -> Result<ControlOutcome, ControlError> {
    let terms = terms(input)?;
    let law = laws::law(input, &terms)?;
    let alpha = gains::needs_alpha(input.scheme)
        .then(|| gains::alpha(&terms.dg, &input.values))
        .transpose()?;
    let conditions = gains::conditions(input, alpha.as_ref());
    let learning = match &input.learning {
        Some(l) => Some(learning::run(input, &terms, l, alpha.as_ref())?),
        None => None,
    };
    let bounds = match &input.torque_bound {
        Some(b) => Some(gains::largest(input, &terms, b)?),
        None => None,
    };
    Ok(ControlOutcome {
        terms,
        law,
        alpha,
        conditions,
        learning,
        bounds,
    })
}

/// M, S, c, g, ∂g/∂q, F_v q̇ and g = Y_g a_g of the robot.
pub fn terms(input: &Input) -> Result<Terms, ControlError> {
    let budget = Budget::new("Lagrangian model of the control law", BUDGET);
    let model = lagrange::lagrange(&input.chain, &budget)?;
    let n = model.n;
    let dg = (0..n)
        .map(|i| (1..=n).map(|j| model.g[i].diff(Var::q(j as u16))).collect())
        .collect();
    let friction = match &input.friction {
        Some(f) => (0..n).map(|i| &f[i] * &Expr::qd(i as u16 + 1)).collect(),
        None => vec![Expr::zero(); n],
    };
    let g_regressor = if model.g.iter().all(Expr::is_zero) {
        None
    } else {
        Some(regressor(&model.g, &input.known)?)
    };
    Ok(Terms {
        m: model.m,
        s: model.s,
        c: model.c,
        g: model.g,
        dg,
        friction,
        g_regressor,
    })
}

/// The free variable `name` + index (a reference signal of the law: q_d1, dq_r2, …).
pub fn signal(name: &str, i: usize) -> Expr {
    Expr::var(Var::free(&format!("{name}{}", i + 1)))
}

/// The vector of the signal `name`.
pub fn signals(name: &str, n: usize) -> Vec<Expr> {
    (0..n).map(|i| signal(name, i)).collect()
}
