//! `solver = "cooperative"`: Cartesian (PP) robots rigidly holding one payload that moves
//! rest to rest along a straight path p(s) = p₀ + u s, s ∈ [0, L], in minimum time under
//! bounds on every joint force, with the forces that minimize H = Σ w τ² at every instant.
//!
//! Each robot's joints point along world ±x and ±y (robot B's vertical axis may point
//! down, as in the exam). Joint k of robot j moves the mass M_jk (m₁ + m₂ for joint 1, m₂
//! for joint 2); with F_j the force robot j applies to the payload, joint (j, k) with axis
//! σ e_d obeys τ_jk = M_jk σ (p̈_d − g_d) + σ F_j,d, and the payload m_p (p̈ − g) = Σ F_j.
//! Summing over the joints along each world axis d eliminates the exchanged forces:
//!
//!   Σ_{(j,k) on d} σ_jk τ_jk = M_d (p̈_d − g_d),   M_d = m_p + Σ_{(j,k) on d} M_jk,
//!
//! i.e. A τ = M (u s̈ − g). The feasible s̈ form an interval [−a_dec, a_acc] (each axis d
//! with u_d ≠ 0 bounds it through |M_d (u_d s̈ − g_d)| ≤ U_d = Σ U_jk), so the minimum
//! time is bang-bang in s (bang-coast-bang under a speed bound); for a horizontal path
//! in a vertical plane T* = 2√(L m_tot/τ_max). At each instant the load of each axis is
//! then shared by the weighted minimum-norm solution that respects the bounds
//! (τ_jk = σ_jk clamp(λ/w_j, ±U_jk), λ by water-filling), which minimizes H among all
//! minimum-time solutions; the null space of A holds the internal forces.
//! See: Robotics 2, 4 Feb 2021, Ex. 2, eqs. (1)–(9).
//!
//! The passes, in order: `input.rs` reads and checks `[team]` once (the only place that
//! builds input errors), `compute.rs` finds the transfer and its forces and returns typed
//! failures, `report.rs` lays the results out, one function per section.

mod compute;
mod input;
mod report;

use crate::error::{ensure_finite, unsolvable};
use crate::problem::Env;
use crate::report::finite::first_non_finite;
use crate::report::Report;

pub use input::{valid_robot_name, NAME_MAX};

/// The solver entry point: `[team]` read, the transfer computed, the report built.
pub fn solve(env: &Env) -> anyhow::Result<Report> {
    let team = input::read(env)?;
    let out = compute::run(&team).map_err(|e| unsolvable(e.to_string(), Some(e.hint())))?;
    let report = report::build(&team, &out);
    ensure_finite(first_non_finite(&report))?;
    Ok(report)
}
