//! `solver = "control"`: the control laws of the course for the file's robot (planar or
//! DH, numbers or symbols), in closed form from the exact model, with their gain
//! conditions: PD with gravity compensation at q or at q_d (α ≥ sup ‖∂g/∂q‖,
//! K_P,min > α), joint-space feedback linearization, the Slotine–Li passivity-based law
//! and its adaptive version (regressor Y(q, q̇, q̇_r, q̈_r), parameter vector a, update
//! law), Cartesian PD with gravity compensation, Cartesian feedback linearization
//! (square J, J⁻¹ = adj(J)/det J), and the iterative learning of gravity
//! (contraction, bound, iteration count and the actual sequence of equilibria).
//! See docs/control.md.
//!
//! input.rs → compute/ → report.rs; the exact chain is `problem::robot::exact`, the
//! regressor `algorithms::parametrization`.

pub mod compute;
pub mod input;
pub mod report;

use crate::problem::Problem;
use crate::report::Report;
pub use compute::Regressor;

/// Reads the file, computes the law and its conditions, and reports them.
pub fn solve(problem: &Problem) -> anyhow::Result<Report> {
    let input = input::read(problem)?;
    let out = compute::run(&input).map_err(|e| {
        crate::error::unsolvable(format!("control law: {e}"), Some(e.hint().into()))
    })?;
    Ok(Report {
        sections: report::build(&out),
        ..Default::default()
    })
}
