//! `solver = "simulation"`: closed-loop simulation of a torque control law on a robot,
//! `M(q) q̈ + c(q, q̇) + g(q) = τ(q, q̇)`, integrated by Dormand–Prince 5(4).
//!
//! Reads `[robot]` (the plant), `[configuration]` (the nominal initial state, which also
//! fixes the default end-effector set-point p_d = f(q)), `[controller]` (the law, its
//! gains and targets, an optional model mismatch) and `[simulation]` (horizon,
//! tolerances, saturation, initial errors, stop conditions). Reports the final state,
//! the convergence of every target, the largest end-effector deviation, the singularity
//! margin along the motion, peak torques, and the time series for `--csv`/`--plot`.
//! See: Robotics 2, 4 Feb 2021, Ex. 3.
//!
//! Three passes: [`input`] reads and checks the file, [`compute`] runs the closed loop,
//! [`report`] lays out the trajectory.

pub mod compute;
pub mod input;
pub mod regressor;
pub mod report;

use crate::algorithms::closed_loop::SimError;
use crate::error::{ensure_finite, unsolvable};
use crate::problem::Env;
use crate::report::finite::first_non_finite;
use crate::report::Report;
use compute::RunError;

/// The solver entry point.
pub fn solve(env: &Env) -> anyhow::Result<Report> {
    let input = input::read(env)?;
    let keys = match &input.law {
        input::LawInput::User(u) => u.keys.clone(),
        input::LawInput::Builtin(_) => Vec::new(),
    };
    let traj = compute::run(&input).map_err(|e| sim_error(e, &keys))?;
    let report = report::build(&input, &traj);
    ensure_finite(first_non_finite(&report))?;
    Ok(report)
}

/// A failed run as exit 2, with what to change (`keys`: each definition of a written
/// law with its key in the file).
fn sim_error(e: RunError, keys: &[(String, String)]) -> anyhow::Error {
    let e = match e {
        RunError::Sim(e) => e,
        RunError::Law(f) => {
            let key = keys
                .iter()
                .find(|(d, _)| *d == f.error.definition)
                .map_or_else(
                    || format!("controller.constants.{}", f.error.definition),
                    |(_, k)| k.clone(),
                );
            return unsolvable(
                format!(
                    "{key} at t = {:.6e} s: {} (at character {} of `{}`)",
                    f.t,
                    f.error.message,
                    f.error.column(),
                    f.error.text
                ),
                Some(
                    "the written law must be defined along the motion: change the gains or the \
                     reference, or guard the operation (e.g. dls instead of pinv near a singularity)"
                        .into(),
                ),
            );
        }
    };
    let hint = match e {
        SimError::SingularAtStart { .. } => {
            "start from a configuration where the law is defined (for the decomposition, \
             the end effector not aligned with the first link), or lower \
             `simulation.singular_threshold`"
        }
        SimError::MassMatrix => "give every moving body a positive mass and inertia",
        SimError::TooManySteps { .. } => {
            "shorten `simulation.horizon` (or raise `simulation.max_step`)"
        }
        SimError::StateRateNotFinite { .. } => {
            "give the rates of [controller.states] finite values at the initial state"
        }
        SimError::CommandNotFinite { .. } => {
            "give the gains, set-points and initial errors physical magnitudes"
        }
        SimError::Ode(_) => {
            "loosen `simulation.rtol`, add a `torque_limit`, or shorten the horizon"
        }
    };
    unsolvable(e.to_string(), Some(hint.into()))
}
