//! `solver = "dynamic_model"`: the exact symbolic dynamic model of a planar or DH
//! chain (kinetic and potential energy of each link, M(q), Christoffel symbols,
//! c(q, q̇) = S(q, q̇) q̇ with Ṁ − 2S skew-symmetric, g(q)), its minimal linear
//! parametrizations M q̈ = Y_M a_M, g = Y_g a_g, τ = Y a, and the open-loop equilibria
//! g(q) = 0, numeric or in closed form.
//!
//! The symbols of the problem file stay symbols (a declared value is used only where a
//! number is needed: the equilibria of a fully numeric model). Joint variables are
//! `q1..qn`, velocities `qd1..qdn`, accelerations `qdd1..qddn`.
//! See: Robotics 2, 4 Feb 2021, Ex. 1.
//!
//! Three passes: [`input`] (the typed, checked input: the exact chain or a given M),
//! [`compute`] (the model, τ, the parametrizations, the equilibria; [`equilibria`] and
//! [`given`] hold their algorithms), [`report`] (the sections).

pub mod compute;
pub mod equilibria;
pub mod given;
pub mod input;
pub mod report;

pub use report::expression;

use crate::problem::robot::exact::{over_budget, MODEL_HINT};
use crate::problem::Problem;
use crate::report::Report;
use crate::symbolic::process;
use compute::Failure;
use input::ModelInput;

/// The largest chain the solver accepts (expressions grow quickly with n).
pub const MAX_JOINTS: usize = 7;

/// Runs the solver.
pub fn solve(problem: &Problem) -> anyhow::Result<Report> {
    match input::read(problem)? {
        ModelInput::Robot(input) => {
            let out = compute::robot(&input).map_err(failure)?;
            let report = report::robot(&input, &out);
            leave(out);
            Ok(report)
        }
        ModelInput::Given(input) => {
            let out = compute::given(&input).map_err(failure)?;
            let report = report::given(&input, &out);
            leave(out);
            Ok(report)
        }
    }
}

/// Frees the results, except in a single file's run ([`process::single_run`]): the
/// process ends right after printing the report, and freeing the model's hundreds of
/// thousands of terms one by one would cost about as much as printing them. Never in
/// a batch: its memory stays flat.
fn leave(out: compute::Output) {
    if process::single_run() {
        std::mem::forget(out);
    }
}

/// The derivation over its allowance (exit 2, naming the stage, with what to change),
/// an interrupt in any stage, or data a later stage cannot compute with.
fn failure(f: Failure) -> anyhow::Error {
    match f {
        Failure::Model(e) => over_budget(e, MODEL_HINT),
        Failure::Parametrization(e) => over_budget(e, compute::PARAMETRIZATION_HINT),
        Failure::Equilibria(e) if e.over_budget => over_budget(e, compute::EQUILIBRIA_HINT),
        Failure::Equilibria(e) => over_budget(e, compute::EQUILIBRIA_DATA_HINT),
    }
}
