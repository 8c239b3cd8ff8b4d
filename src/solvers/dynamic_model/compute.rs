//! The computation of `solver = "dynamic_model"`, one pass per equation, from the typed
//! input to typed results:
//!
//! - the Lagrangian model M(q), c(q, q̇) = S q̇, g(q) of the exact chain
//!   ([`lagrange::derive`]), or the terms a given M(q) implies ([`lagrange::from_inertia`]);
//! - the generalized forces τ = M(q) q̈ + c(q, q̇) + g(q) (+ F_v q̇);
//! - the minimal linear parametrizations M q̈ = Y_M a_M, g = Y_g a_g, τ = Y a;
//! - the open-loop equilibria g(q) = 0 (exact, or numeric with the symbols' values).
//!
//! The derivation past its allowance returns [`Failure`], naming the stage; a later
//! stage (parametrizations, equilibria) past its allowance keeps the model: its result
//! is the message ([`Stage`]), the report says the section was not computed. An
//! interrupt (Ctrl-C) ends the run in every stage.

use super::equilibria::{self, Equilibria, Joints, Mode};
use super::given::{leading_minors, positive_definite, InertiaVerdict};
use super::input::{Factorization, GivenInput, ModelOptions, RobotInput};
use crate::algorithms::lagrange::{self, Model};
use crate::algorithms::parametrization::{self, Parametrization};
use crate::symbolic::process;
use crate::symbolic::sign::Assumptions;
use crate::symbolic::{interrupt, Budget, Expr, SymbolicError, Var};
use std::collections::{BTreeSet, HashMap};

/// What ended the run: the derivation over its allowance, or an interrupt.
#[derive(Debug)]
pub enum Failure {
    /// The Lagrangian derivation.
    Model(SymbolicError),
    /// A linear parametrization (interrupted, or an error of the data).
    Parametrization(SymbolicError),
    /// The elimination of g(q) = 0 (interrupted, or an error of the data).
    Equilibria(SymbolicError),
}

/// The result of a stage after the derivation: `Err` holds the message of the allowance
/// that ended it (the stage named, how far it got, what to change).
pub type Stage<T> = Result<T, String>;

/// What to change when the parametrization is too large.
pub(super) const PARAMETRIZATION_HINT: &str =
    "raise `parametrization_budget` in [dynamic_model], give \
     some symbols numbers (write the value in [robot]), or set `parametrization = false`";

/// What to change when the equilibria are too large to eliminate.
pub(super) const EQUILIBRIA_HINT: &str = "raise `equilibria_budget` in [dynamic_model], give the \
     symbols values of moderate size (rescale the units), or set `equilibria = false`";

/// What to change when the data cannot be solved for equilibria (values outside double
/// precision).
pub(super) const EQUILIBRIA_DATA_HINT: &str = "give the symbols values of moderate size \
     (rescale the units), or set `equilibria = false` in [dynamic_model]";

/// A later stage's result kept as a [`Stage`] (the message with `hint`) when the stage
/// ran over its allowance; an interrupt, or an error of the data (e.g. values outside
/// double precision), ends the run as `wrap` of the error.
fn kept<T>(
    r: Result<T, SymbolicError>,
    hint: &str,
    wrap: fn(SymbolicError) -> Failure,
) -> Result<Stage<T>, Failure> {
    match r {
        Ok(x) => Ok(Ok(x)),
        Err(e) if interrupt::requested() || !e.over_budget => Err(wrap(e)),
        Err(e) => Ok(Err(format!("{}; {hint}", e.message))),
    }
}

/// The three parametrizations: M q̈ = Y_M a_M, g = Y_g a_g, τ = Y a.
pub struct Parametrizations {
    pub m: Parametrization,
    pub g: Parametrization,
    pub tau: Parametrization,
}

/// The equilibria and whether the symbols' values were substituted in g.
pub struct OpenLoopEquilibria {
    pub solutions: Equilibria,
    pub numeric: bool,
}

/// The results of one run.
pub struct Output {
    pub model: Model,
    /// The model's coefficients are floating point (long decimal data).
    pub floating: bool,
    /// τ = M q̈ + c + g (+ F_v q̇).
    pub tau: Vec<Expr>,
    /// The given factorizations, checked.
    pub factorizations: Option<Vec<Checked>>,
    /// A given M(q): can it be an inertia matrix?
    pub definiteness: Option<Inertia>,
    pub parametrizations: Option<Stage<Parametrizations>>,
    pub equilibria: Option<Stage<OpenLoopEquilibria>>,
}

/// A given factorization S(q, q̇), checked: S q̇ = c and Ṁ − 2S skew-symmetric.
pub struct Checked {
    pub name: String,
    pub s: Vec<Vec<Expr>>,
    pub factorizes: bool,
    pub skew: bool,
}

/// Sylvester's test of a given M(q).
pub struct Inertia {
    /// M depends on q1 (never so in relative coordinates).
    pub depends_on_q1: bool,
    /// The leading principal minors Δ_k = det M[1..k, 1..k].
    pub minors: Vec<Expr>,
    /// M(q) ≻ 0 for all q, when the minors decide it.
    pub verdict: Option<InertiaVerdict>,
}

/// The model of a robot, its parametrizations and its equilibria (the two side by
/// side for a large model: separate budgets, so the same results and messages).
pub fn robot(input: &RobotInput) -> Result<Output, Failure> {
    let mut chain = input.chain.clone();
    let (model, floating) = lagrange::derive(&mut chain).map_err(Failure::Model)?;
    let m_qdd = model.m_qdd();
    let tau = generalized_forces(&model, &m_qdd, input.friction.as_deref());
    let size = model
        .m
        .iter()
        .flatten()
        .chain(&model.g)
        .map(Expr::len)
        .sum();
    let (parametrizations, equilibria) = process::join(
        process::split(size, lagrange::PARALLEL_TERMS),
        || {
            let p = input.options.parametrization;
            p.then(|| parametrize(&model, m_qdd, &tau, &input.known, &input.options))
        },
        || {
            let joints = Joints {
                revolute: &input.revolute,
                limits: &input.limits,
            };
            let e = input.options.equilibria;
            e.then(|| equilibria(&model, &joints, &input.values, &input.options))
        },
    );
    // A failure of the parametrizations ends the run before the equilibria's.
    let parametrizations = parametrizations
        .map(|p| kept(p, PARAMETRIZATION_HINT, Failure::Parametrization))
        .transpose()?;
    let equilibria = equilibria
        .map(|e| kept(e, EQUILIBRIA_HINT, Failure::Equilibria))
        .transpose()?;
    Ok(Output {
        factorizations: check_factorizations(&model, input.factorizations.as_deref()),
        model,
        floating,
        tau,
        definiteness: None,
        parametrizations,
        equilibria,
    })
}

/// The terms of a given M(q) (g = 0) and their parametrizations.
pub fn given(input: &GivenInput) -> Result<Output, Failure> {
    let n = input.m.len();
    let model = lagrange::from_inertia(input.m.clone(), vec![Expr::zero(); n]);
    let m_qdd = model.m_qdd();
    let tau = generalized_forces(&model, &m_qdd, input.friction.as_deref());
    let parametrizations = if input.options.parametrization {
        let p = parametrize(&model, m_qdd, &tau, &input.known, &input.options);
        Some(kept(p, PARAMETRIZATION_HINT, Failure::Parametrization)?)
    } else {
        None
    };
    Ok(Output {
        factorizations: check_factorizations(&model, input.factorizations.as_deref()),
        definiteness: Some(sylvester(&model.m, &input.positive)),
        model,
        floating: false,
        tau,
        parametrizations,
        equilibria: None,
    })
}

/// S q̇ = c(q, q̇) and Ṁ − 2S skew-symmetric, for each given S.
fn check_factorizations(model: &Model, given: Option<&[Factorization]>) -> Option<Vec<Checked>> {
    let checked = given?
        .iter()
        .map(|(name, s)| Checked {
            name: name.clone(),
            factorizes: model.factorizes(s),
            skew: model.skew_with(s),
            s: s.clone(),
        })
        .collect();
    Some(checked)
}

/// M(q) ≻ 0 for all q iff every Δ_k(q) > 0 (Sylvester), decided where the declared
/// signs or a sampled configuration decide it.
fn sylvester(m: &[Vec<Expr>], positive: &Assumptions) -> Inertia {
    let q1 = Var::q(1);
    let minors = leading_minors(m);
    Inertia {
        depends_on_q1: m.iter().flatten().any(|e| e.vars().contains(&q1)),
        verdict: positive_definite(&minors, positive),
        minors,
    }
}

/// τ = M(q) q̈ + c(q, q̇) + g(q) (M q̈ given), plus the viscous friction F_v q̇ when
/// given.
fn generalized_forces(model: &Model, m_qdd: &[Expr], friction: Option<&[Expr]>) -> Vec<Expr> {
    let mut tau = model.tau_from(m_qdd);
    if let Some(f) = friction {
        for (t, f) in tau.iter_mut().zip(f) {
            *t += f;
        }
    }
    tau
}

/// M q̈ = Y_M a_M (`m_qdd`, kept as `rest` when numeric), g = Y_g a_g and τ = Y a,
/// with the `known` symbols in Y (one allowance for the three,
/// `parametrization_budget`).
fn parametrize(
    model: &Model,
    m_qdd: Vec<Expr>,
    tau: &[Expr],
    known: &BTreeSet<String>,
    options: &ModelOptions,
) -> Result<Parametrizations, SymbolicError> {
    let known: Vec<Var> = known.iter().map(|k| Var::param(k)).collect();
    let budget = Budget::new("linear parametrization", options.parametrization_budget);
    let one = |what: &str, entries: &[Expr]| {
        budget.at(what);
        parametrization::parametrize_with_known(entries, &known, &budget)
    };
    budget.at("M q̈ = Y_M a_M (1 of 3)");
    let m = parametrization::parametrize_owned_with_known(m_qdd, &known, &budget)?;
    Ok(Parametrizations {
        m,
        g: one("g = Y_g a_g (2 of 3)", &model.g)?,
        tau: one("τ = Y a (3 of 3)", tau)?,
    })
}

/// g(q) = 0: exactly, or numerically when every symbol of g has a value (within
/// `equilibria_budget`).
fn equilibria(
    model: &Model,
    joints: &Joints,
    values: &HashMap<Var, Expr>,
    options: &ModelOptions,
) -> Result<OpenLoopEquilibria, SymbolicError> {
    let (g, numeric) = gravity_at_values(model, values);
    let mode = if numeric { Mode::Numeric } else { Mode::Exact };
    let budget = Budget::new("equilibria elimination", options.equilibria_budget);
    let solutions = equilibria::solve(&g, joints, mode, &budget)?;
    Ok(OpenLoopEquilibria { solutions, numeric })
}

/// The gravity vector the equilibria are solved on: with every symbol's declared value
/// substituted when all symbols of g have one (numeric mode), else g itself.
fn gravity_at_values(model: &Model, values: &HashMap<Var, Expr>) -> (Vec<Expr>, bool) {
    let params: BTreeSet<Var> = model
        .g
        .iter()
        .flat_map(|e| e.vars())
        .filter(|v| !v.is_joint())
        .collect();
    if !params.iter().all(|v| values.contains_key(v)) {
        return (model.g.clone(), false);
    }
    let g = model
        .g
        .iter()
        .map(|e| {
            params.iter().fold(e.clone(), |acc, v| {
                acc.subst(*v, &values[v])
                    .expect("parameters are polynomial")
            })
        })
        .collect();
    (g, true)
}
