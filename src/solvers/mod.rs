//! The solvers, one module per exercise kind, and the driver that runs them.
//!
//! A numeric solver is a function of an [`Env`] (every symbol bound to a number) that
//! returns a [`Report`]; when the problem has free symbols, [`solve`] runs it at probe
//! values and derives each result's parametric factor (`m·l²`), verifying homogeneity
//! at an independent point ([`parametric`]). Symbolic solvers carry the symbols exactly
//! themselves.

pub mod control;
pub mod cooperative;
pub mod dynamic_model;
pub mod evaluate;
pub mod linear_system;
pub mod newton_euler;
pub mod parametric;
pub mod redundancy;
pub mod residual;
pub mod simulation;
pub mod time_scaling;

use crate::problem::Problem;
use crate::report::Report;

/// How a solver treats free symbols.
pub enum SolverMode {
    /// Evaluated numerically; factors derived by probing ([`parametric::numeric`]).
    Numeric(parametric::NumericSolver),
    /// Carries the symbols exactly.
    Symbolic(fn(&Problem) -> anyhow::Result<Report>),
}

/// A solver the `solver` key can name.
pub struct Solver {
    pub name: &'static str,
    pub summary: &'static str,
    pub mode: SolverMode,
}

/// Every solver, by name.
pub const SOLVERS: &[Solver] = &[
    Solver {
        name: "redundancy",
        summary: "redundancy resolution for a task of a redundant robot",
        mode: SolverMode::Numeric(redundancy::solve),
    },
    Solver {
        name: "simulation",
        summary: "closed-loop simulation of a torque control law",
        mode: SolverMode::Numeric(simulation::solve),
    },
    Solver {
        name: "time_scaling",
        summary:
            "torques along a trajectory, minimum time and uniform time scaling under torque bounds",
        mode: SolverMode::Symbolic(time_scaling_all),
    },
    Solver {
        name: "cooperative",
        summary:
            "minimum-time transport of a payload by Cartesian robots with minimum internal forces",
        mode: SolverMode::Numeric(cooperative::solve),
    },
    Solver {
        name: "dynamic_model",
        summary: "exact symbolic M(q), c(q, q̇), g(q), linear parametrization, equilibria",
        mode: SolverMode::Symbolic(dynamic_model::solve),
    },
    Solver {
        name: "linear_system",
        summary: "linear mechanical systems under feedback: equilibria, Lyapunov, Routh, transfer functions",
        mode: SolverMode::Symbolic(linear_system::solve),
    },
    Solver {
        name: "residual",
        summary: "collision detection and isolation by momentum and energy residuals, and their step response",
        mode: SolverMode::Symbolic(residual_solve),
    },
    Solver {
        name: "control",
        summary: "control laws in closed form (PD + gravity, feedback linearization, Slotine–Li, adaptive, Cartesian, iterative learning) and their gain conditions",
        mode: SolverMode::Symbolic(control::solve),
    },
    Solver {
        name: "evaluate",
        summary: "only the [define] table: quantities of the robot at a state, exact or numeric",
        mode: SolverMode::Symbolic(evaluate_only),
    },
    Solver {
        name: "newton_euler",
        summary: "the Newton–Euler recursion step by step (ω, ω̇, a, a_c forward; f, μ, τ backward) and the calls that give M, c, g, T",
        mode: SolverMode::Symbolic(newton_euler_solve),
    },
];

/// Runs the solver the problem names.
pub fn solve(problem: &Problem) -> anyhow::Result<Report> {
    let name = problem.solver();
    let Some(solver) = SOLVERS.iter().find(|s| s.name == name) else {
        let known: Vec<&str> = SOLVERS.iter().map(|s| s.name).collect();
        return Err(problem
            .error(
                "solver",
                problem.doc.solver.span(),
                format!("unknown solver `{name}`"),
                Some(format!("use one of: {}", known.join(", "))),
            )
            .into());
    };
    evaluate::check_sections(problem)?;
    let mut report = match solver.mode {
        SolverMode::Symbolic(f) => f(problem)?,
        SolverMode::Numeric(f) => parametric::numeric(problem, f)?,
    };
    if problem.doc.define.is_some() && name != "evaluate" {
        let d = define_report(problem)?;
        report.sections.extend(d.sections);
    }
    report.title = problem.title();
    report.solver = name.to_string();
    report.file = problem.file.clone();
    Ok(report)
}

/// The `define` section of any problem: numeric at its state(s) (through the parametric
/// probes), exact without one.
fn define_report(problem: &Problem) -> anyhow::Result<Report> {
    if evaluate::has_state(problem) {
        parametric::numeric(problem, evaluate::numeric)
    } else {
        evaluate::exact(problem)
    }
}

/// `solver = "residual"`: numeric at a state (with factors by probing), else exact.
fn residual_solve(problem: &Problem) -> anyhow::Result<Report> {
    if residual::has_state(problem) {
        parametric::numeric(problem, residual::numeric)
    } else {
        residual::exact(problem)
    }
}

/// `solver = "time_scaling"`: numeric through the parametric driver, then the closed
/// forms of symbolic data. The runs and motions remembered for the file are forgotten
/// before (no file reuses another's) and after (their memory is given back).
fn time_scaling_all(problem: &Problem) -> anyhow::Result<Report> {
    time_scaling::forget_runs();
    let report = parametric::numeric(problem, time_scaling::solve).and_then(|mut report| {
        report.sections.extend(time_scaling::closed_form(problem)?);
        Ok(report)
    });
    time_scaling::forget_runs();
    report
}

/// `solver = "evaluate"`: only the definitions.
fn evaluate_only(problem: &Problem) -> anyhow::Result<Report> {
    evaluate::check_solver(problem)?;
    define_report(problem)
}

/// `solver = "newton_euler"`: numeric at a state (with factors by probing), else exact.
fn newton_euler_solve(problem: &Problem) -> anyhow::Result<Report> {
    if newton_euler::has_state(problem) {
        parametric::numeric(problem, newton_euler::numeric)
    } else {
        newton_euler::exact(problem)
    }
}
