//! `solve new <solver>`: one commented template problem file per solver
//! (`templates/<solver>.toml`): the keys of the solver with their units and defaults,
//! the optional ones commented out, and values that solve as printed (tested in
//! `tests/outputs_cli.rs`: every template solves, through `solve -` too).

use crate::cli::SolverName;

/// The template of a solver.
pub fn text(solver: SolverName) -> &'static str {
    match solver {
        SolverName::Redundancy => include_str!("../templates/redundancy.toml"),
        SolverName::DynamicModel => include_str!("../templates/dynamic_model.toml"),
        SolverName::TimeScaling => include_str!("../templates/time_scaling.toml"),
        SolverName::Cooperative => include_str!("../templates/cooperative.toml"),
        SolverName::LinearSystem => include_str!("../templates/linear_system.toml"),
        SolverName::Simulation => include_str!("../templates/simulation.toml"),
        SolverName::Evaluate => include_str!("../templates/evaluate.toml"),
        SolverName::Control => include_str!("../templates/control.toml"),
        SolverName::NewtonEuler => include_str!("../templates/newton_euler.toml"),
        SolverName::Residual => include_str!("../templates/residual.toml"),
    }
}
