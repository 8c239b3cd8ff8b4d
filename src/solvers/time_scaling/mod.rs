//! `solver = "time_scaling"`: torques along a rest-to-rest trajectory, its minimum time
//! under per-joint bounds |τ_i| ≤ τ_max,i, and uniform time scaling.
//!
//! A shape σ(τ), τ = t/T, fixes the motion up to its duration (see [`crate::algorithms::trajectory`]):
//! with q′ = dq/dτ, q″ = d²q/dτ², the torque at duration T is
//!
//!   τ(t) = (M(q) q″ + c(q, q′)) / T² + g(q),
//!
//! so, with x = 1/T² and a_i = (M q″ + c)_i, each instant and joint gives the linear
//! constraint −τ_max,i ≤ a_i x + g_i ≤ τ_max,i, i.e. x ≤ (±τ_max,i − g_i)/a_i. The largest
//! feasible x is the minimum of these bounds over the motion: T_min = 1/√x_max, found on
//! a grid over each smooth piece of the shape and refined by golden-section search
//! around every near-minimal grid point, so the binding instant is exact, not a grid
//! value. Since the feasible x form the interval [0, x_max], a duration T is feasible iff
//! T ≥ T_min, and the minimum uniform scaling factor of T is k = T_min/T (k < 1: the
//! motion may be sped up). Gravity alone must be sustainable: |g_i(q)| < τ_max,i on the
//! whole path.
//!
//! `profile = "minimum_time"` instead solves the rest-to-rest minimum-time problem for
//! systems whose dynamics along the straight joint-space line are constant (Cartesian
//! robots, a prismatic axis under gravity, a link without gravity): τ = m s̈ + g with
//! constant m = M Δ and g, so the optimum is bang-bang in s (bang-coast-bang under
//! velocity bounds) with asymmetric switching under gravity; when M is diagonal the axes
//! also decouple and each may run its own minimum-time profile.
//! See: Robotics 2, 13 Feb 2023, Ex. 2, eqs. (10)–(14).
//!
//! The passes, in order: `input.rs` reads and checks the file once (the only place that
//! builds input errors), `compute/` times the motion (`motion.rs` the fixed shapes,
//! `line.rs` the minimum-time line) and returns typed failures (`error.rs` words them),
//! `report.rs` lays the results out, one function per section.

pub mod closed;
mod closed_line;
mod compute;

/// Forgets the runs remembered for the closed-form search and the motions kept for
/// later runs ([`compute::memo`]): called at the start and the end of each problem
/// file, so that they serve the runs of one file only.
pub fn forget_runs() {
    compute::memo::forget_all();
}
mod error;
mod input;
mod report;

use crate::error::{ensure_finite, unsolvable};
use crate::problem::{Env, Problem};
use crate::report::finite::first_non_finite;
use crate::report::Report;

pub use input::DEFAULT_SAMPLES;

/// The solver entry point: the input read and checked, the case computed, the report
/// built.
pub fn solve(env: &Env) -> anyhow::Result<Report> {
    let input = input::read(env)?;
    let solution = compute::run(&input);
    if env.problem.symbols.iter().any(|s| s.value.is_none())
        && closed::may_ask(env.problem, &env.values)
    {
        // A parametric run at a point the closed-form section may ask for again.
        compute::memo::record(compute::memo::key(&input), compute::memo::t_min(&solution));
    }
    let solution = solution.map_err(|e| unsolvable(e.to_string(), e.hint()))?;
    let report = report::build(&input, &solution);
    ensure_finite(first_non_finite(&report))?;
    Ok(report)
}

/// The closed-form section of symbolic data ([`closed`] for fixed shapes,
/// [`closed_line`] for `minimum_time`), run once after the parametric driver.
pub fn closed_form(problem: &Problem) -> anyhow::Result<Option<crate::report::Section>> {
    if problem.free_symbols().is_empty() {
        return Ok(None);
    }
    match closed::section(problem)? {
        Some(s) => Ok(Some(s)),
        None => closed_line::section(problem),
    }
}
