//! `solver = "residual"`: collision detection and isolation by the momentum-based and
//! energy-based residuals, for a planar or DH robot with numbers or symbols.
//!
//! Reads `[robot]`, `[residual]` (kinds, gains, contacts, faults, simulation) and an
//! optional `[configuration]`. Without a state the residual's terms (M q̇, Sᵀq̇, g) and
//! each contact's τ_ext = J_kᵀF are exact, through the `[define]` language over the
//! robot's exact chain; at a state they are numbers (parametric in the free symbols),
//! and the time response to a step can be simulated. See: Robotics 2, 5 June 2020,
//! Ex. 6; 12 June 2024, Ex. 4; docs/residual.md.
//!
//! Three passes: [`input`] reads and checks the file, [`compute`] evaluates the terms
//! and the verdicts, [`report`] lays them out. The driver (`solvers/mod.rs`) runs
//! [`numeric`] through the parametric probes, or [`exact`] with the exact chain it injects
//! (no solver imports another or the driver).

pub mod compute;
pub mod input;
pub mod report;

use std::collections::{BTreeSet, HashMap};

use nalgebra::DVector;

use crate::define::robot::{Chain, ChainShape, Fast, LazyChain, Robot};
use crate::error::{ensure_finite, unsolvable};
use crate::problem::{Env, Problem};
use crate::report::finite::first_non_finite;
use crate::report::Report;
use crate::symbolic::Var;

/// The builder of the `[robot]`'s exact chain for `[define]` (with its end-effector point).
pub type ExactChainFn = fn(&Problem) -> anyhow::Result<Option<Chain>>;

/// Whether the file gives a state: then [`numeric`] runs (through the parametric
/// driver), else [`exact`].
pub fn has_state(problem: &Problem) -> bool {
    problem.doc.configuration.is_some()
}

fn shape(input: &input::ResidualInput, problem: &Problem) -> ChainShape {
    let links = problem.doc.robot.as_ref().map(|r| r.links.get_ref().clone()).unwrap_or_default();
    ChainShape {
        n: input.n,
        planar: input.planar,
        revolute: links.iter().map(|l| l.get_ref().joint.get_ref() == "R").collect(),
    }
}

fn params(problem: &Problem) -> BTreeSet<String> {
    problem.symbols.iter().map(|s| s.name.clone()).collect()
}

/// At the state: the numeric model's built-ins (no exact derivation).
pub fn numeric(env: &Env) -> anyhow::Result<Report> {
    let problem = env.problem;
    let input = input::read(env)?;
    let state = input.state.as_ref().expect("a [configuration]");
    let lazy = LazyChain::new(shape(&input, problem), || {
        Err("the residual evaluates the numeric model at the state".to_string())
    });
    let fast = Fast {
        model: &state.model,
        q: DVector::from_column_slice(&state.q),
        qd: DVector::from_column_slice(&state.qd),
        qdd: DVector::zeros(input.n),
    };
    let robot = Robot::new(Some(&lazy), Some(fast), params(problem), state.values.clone(), false);
    finish(&input, &robot)
}

/// Without a state: the exact chain, the symbols with values kept as numbers.
pub fn exact(problem: &Problem, chain: ExactChainFn) -> anyhow::Result<Report> {
    let env = Env::new(problem, &|_| 1.0)?;
    let input = input::read(&env)?;
    let chain = chain(problem)?.ok_or_else(|| unsolvable("no [robot]", None))?;
    let lazy = LazyChain::ready(shape(&input, problem), chain);
    let values: HashMap<Var, f64> = problem
        .symbols
        .iter()
        .filter(|s| s.value.as_ref().is_some_and(|n| !env.uses_probes(n)))
        .filter_map(|s| env.values.get(&s.name).map(|v| (Var::param(&s.name), *v)))
        .collect();
    let robot = Robot::new(Some(&lazy), None, params(problem), values, true);
    finish(&input, &robot)
}

fn finish(input: &input::ResidualInput, robot: &Robot) -> anyhow::Result<Report> {
    let out = compute::run(input, robot).map_err(|e| {
        let hint = match e {
            compute::ResidualError::Simulation { .. } => "shorten `residual.simulation.horizon` or loosen its `rtol`",
            compute::ResidualError::Define { .. } => "check the contact's point and force expressions",
        };
        unsolvable(e.to_string(), Some(hint.into()))
    })?;
    let report = report::build(input, &out);
    ensure_finite(first_non_finite(&report))?;
    Ok(report)
}
