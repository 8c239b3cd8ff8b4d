//! `solver = "newton_euler"`: the recursive Newton–Euler algorithm printed step by step
//! as the course writes it, for a planar or DH robot (standard or modified, R and P
//! joints) at the `[configuration]` state: per link i, in frame i, ω_i, ω̇_i, a_i and a_ci
//! forward, f_i, μ_i and τ_i backward; with gravity on or off (NE₀), from an
//! end-effector wrench, and the course's calls that give the model: the columns of M
//! (NE₀(q, 0, e_k)), c (NE₀(q, q̇, 0)), g (NE(q, 0, 0)) and T = ½ q̇ᵀ NE₀(q, 0, q̇).
//! See: Robotics 2, 15 April 2020, Question 10; 24 April 2024, Exercise 3;
//! docs/newton_euler.md.
//!
//! Three passes: [`input`] reads and checks the file, [`compute`] runs the recursion
//! (one function per equation), [`report`] lays the steps out. Numeric; free symbols go
//! through the driver's parametric probes.

pub mod compute;
pub mod input;
pub mod report;

use crate::error::ensure_finite;
use crate::problem::Env;
use crate::report::finite::first_non_finite;
use crate::report::Report;

/// Reads the file, runs the recursion and the calls, and reports every step.
pub fn solve(env: &Env) -> anyhow::Result<Report> {
    let input = input::read(env)?;
    let out = compute::run(&input);
    let report = report::build(&input, &out);
    ensure_finite(first_non_finite(&report))?;
    Ok(report)
}
