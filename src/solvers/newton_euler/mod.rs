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
//! (one function per equation; [`exact`] the same over the exact chain), [`report`] lays the
//! steps out. Numeric at a `[configuration]` (free symbols through the driver's
//! parametric probes), exact without one.

pub mod compute;
pub mod exact;
pub mod input;
pub mod report;

use crate::error::{ensure_finite, unsolvable};
use crate::problem::{Env, Problem};
use crate::report::finite::first_non_finite;
use crate::report::Report;

/// Whether the file gives a state: then [`numeric`] runs (through the parametric
/// driver), else [`exact`].
pub fn has_state(problem: &Problem) -> bool {
    problem.doc.configuration.is_some()
}

/// At the state: reads the file, runs the recursion and the calls, reports every step.
pub fn numeric(env: &Env) -> anyhow::Result<Report> {
    let input = input::read(env)?;
    let out = compute::run(&input);
    let layout = report::Layout {
        kinds: input.model.joints.iter().map(|j| j.kind).collect(),
        options: &input.options,
        planar: input.planar,
        point: input.point,
        wrench: out.wrench.is_some(),
    };
    let report = report::build(&layout, &out);
    ensure_finite(first_non_finite(&report))?;
    Ok(report)
}

/// Without a state: the recursion over the exact chain, in q, q̇, q̈ and the symbols.
pub fn exact(problem: &Problem) -> anyhow::Result<Report> {
    let input = input::read_exact(problem)?;
    let o = &input.options;
    let has = |c: input::NeCall| o.calls.contains(&c);
    let calls = (
        has(input::NeCall::Inertia),
        has(input::NeCall::Velocity),
        has(input::NeCall::Gravity),
        has(input::NeCall::Kinetic),
    );
    let out =
        exact::run_exact(&input.chain, input.point, o.traced, o.gravity, calls).map_err(|e| {
            unsolvable(
                format!("the exact Newton–Euler recursion: {e}"),
                Some("give [configuration] for a numeric run, or use fewer symbols".into()),
            )
        })?;
    let layout = report::Layout {
        kinds: input.kinds.clone(),
        options: o,
        planar: input.planar,
        point: input.point,
        wrench: false,
    };
    Ok(report::build_exact(&layout, &out))
}
