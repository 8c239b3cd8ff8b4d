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
//! [`numeric`] through the parametric probes, or [`exact`] (no solver imports another or
//! the driver).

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

/// Whether the file gives a state: then [`numeric`] runs (through the parametric
/// driver), else [`exact`].
pub fn has_state(problem: &Problem) -> bool {
    problem.doc.configuration.is_some()
}

fn shape(input: &input::ResidualInput, problem: &Problem) -> ChainShape {
    let links = problem
        .doc
        .robot
        .as_ref()
        .map(|r| r.links.get_ref().clone())
        .unwrap_or_default();
    ChainShape {
        n: input.n,
        planar: input.planar,
        revolute: links
            .iter()
            .map(|l| l.get_ref().joint.get_ref() == "R")
            .collect(),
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
    let robot = Robot::new(
        Some(&lazy),
        Some(fast),
        params(problem),
        state.values.clone(),
        false,
    );
    finish(&input, &robot)
}

/// The `[robot]`'s exact chain for the [define] built-ins. The end-effector point is not
/// used (the residual reads points of links through `J_point` and `p_point`).
fn chain(problem: &Problem) -> anyhow::Result<Chain> {
    let robot = problem
        .doc
        .robot
        .as_ref()
        .expect("checked by the input pass");
    let sym = crate::problem::robot::exact::sym_chain(problem, robot)?;
    let zero = crate::symbolic::Expr::zero;
    Chain::new(&sym, [zero(), zero(), zero()]).map_err(|e| {
        unsolvable(
            format!("the robot's exact model: {}", e.message),
            Some("use fewer symbols or a smaller robot".into()),
        )
    })
}

/// Without a state: the exact chain, the symbols with values kept as numbers.
pub fn exact(problem: &Problem) -> anyhow::Result<Report> {
    let env = Env::new(problem, &|_| 1.0)?;
    let input = input::read(&env)?;
    let chain = chain(problem)?;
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
            compute::ResidualError::Simulation { .. } => {
                "shorten `residual.simulation.horizon` or loosen its `rtol`"
            }
            compute::ResidualError::Define { .. } => {
                "check the contact's point and force expressions"
            }
        };
        unsolvable(e.to_string(), Some(hint.into()))
    })?;
    let report = report::build(input, &out);
    ensure_finite(first_non_finite(&report))?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algorithms::dynamics as dy;
    use crate::symbolic::compile;

    /// A planar RPR arm in a vertical plane with numbers, no state: the terms are exact.
    const RPR: &str = r#"
solver = "residual"
[robot]
type = "planar"
gravity = [0, -9.81]
links = [
  { joint = "R", length = 0.5, mass = 2, com = 0.2, inertia = 0.05 },
  { joint = "P", angle = 0.3, length = 0, mass = 1.5, com = -0.1, inertia = 0.02 },
  { joint = "R", length = 0.4, mass = 1, com = [0.15, 0.02], inertia = 0.01 },
]
[residual]
gain = [2, 3, 4]
contacts = [{ link = 3, point = 0.3, force = [1.2, -0.7] }]
"#;

    fn eval_entry(e: &crate::define::Evaluation, i: usize, vars: &[Var], xs: &[f64]) -> f64 {
        let x = e.exact().expect("exact without a state");
        let expr = x.entries[i].as_expr().expect("a polynomial entry");
        compile(expr, vars).unwrap().eval(xs)
    }

    /// The exact p = M q̇, Sᵀq̇, g and τ_ext = J_kᵀF at 20 pseudo-random states equal the
    /// numeric model (CRBA, Christoffel matrix, Newton–Euler, point Jacobian) to 1e-10.
    #[test]
    fn exact_terms_equal_the_numeric_dynamics_at_random_states() {
        let problem = crate::problem::parse_str("rpr.toml", RPR).unwrap();
        let env = Env::new(&problem, &|_| 1.0).unwrap();
        let input = input::read(&env).unwrap();
        let lazy = LazyChain::ready(shape(&input, &problem), chain(&problem).unwrap());
        let robot = Robot::new(Some(&lazy), None, params(&problem), HashMap::new(), true);
        let out = compute::run(&input, &robot).unwrap();
        let model =
            crate::problem::robot::build(&env, problem.doc.robot.as_ref().unwrap()).unwrap();
        let vars: Vec<Var> = (1..=3).map(Var::q).chain((1..=3).map(Var::qd)).collect();
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed % 20_000) as f64 / 10_000.0 - 1.0
        };
        for _ in 0..20 {
            let xs: Vec<f64> = (0..6).map(|_| 2.0 * next()).collect();
            let q = DVector::from_column_slice(&xs[..3]);
            let qd = DVector::from_column_slice(&xs[3..]);
            let p = dy::mass_matrix(&model, &q) * &qd;
            let st = dy::coriolis_matrix(&model, &q, &qd).transpose() * &qd;
            let g = dy::gravity(&model, &q);
            let src = crate::algorithms::residual::SimSource::Contact {
                body: 2,
                point: [0.3, 0.0, 0.0],
                force: vec![1.2, -0.7],
                in_link: false,
            };
            let tau = crate::algorithms::residual::external(&model, &src, &q);
            for i in 0..3 {
                assert!(
                    (eval_entry(&out.p, i, &vars, &xs) - p[i]).abs() < 1e-10,
                    "p{i}"
                );
                assert!(
                    (eval_entry(&out.st_qdot, i, &vars, &xs) - st[i]).abs() < 1e-10,
                    "STq{i}"
                );
                assert!(
                    (eval_entry(&out.g, i, &vars, &xs) - g[i]).abs() < 1e-10,
                    "g{i}"
                );
                assert!(
                    (eval_entry(&out.beta, i, &vars, &xs) - (g[i] - st[i])).abs() < 1e-10,
                    "beta{i}"
                );
                let t = eval_entry(&out.cases[0].tau, i, &vars, &xs);
                assert!((t - tau[i]).abs() < 1e-10, "tau{i}");
            }
        }
    }
}
