//! Every key of the `schemes` form has an effect: a key that no listed scheme and no
//! quantity of the chosen level uses is refused (exit 2, naming the key and what would
//! use it) instead of being read, printed and ignored.

use super::Level;
use crate::error::InputError;
use crate::problem::task::{BoundsSpec, SchemeSpec};
use crate::problem::{Env, NumVec, ObjectiveSection};

/// The schemes that add the null-space term x₀: projected by I − J#J, by the weighted
/// projector I − J_W# J, or reduced on the decomposition (reduced gradient).
pub const X0_SCHEMES: &[&str] = &[
    "null_space",
    "task_scaling",
    "weighted",
    "inertia_weighted",
    "absolute_weighted",
    "reduced_gradient",
];

/// Refuses the keys of `[objective]`, `[objective.bounds]` and `[configuration]` that
/// the listed schemes at this level would not use.
pub fn check(
    env: &Env,
    level: Level,
    obj: &ObjectiveSection,
    schemes: &[SchemeSpec],
) -> Result<(), InputError> {
    let p = env.problem;
    let listed = |names: &[&str]| schemes.iter().any(|s| names.contains(&s.scheme.as_str()));
    if let (Some(mu), false) = (&obj.damping, listed(&["damped"])) {
        return Err(p.error(
            "objective.damping",
            mu.span.clone(),
            "`damping` (μ) is used by the `damped` scheme only, and none is listed",
            Some("add \"damped\" to `schemes`, or remove the key".into()),
        ));
    }
    let shared_weight = schemes
        .iter()
        .any(|s| s.scheme == "weighted" && s.weight.is_none());
    if let (Some(w), false) = (&obj.weight, shared_weight) {
        return Err(p.error(
            "objective.weight",
            w.span(),
            "`weight` is used by `weighted` schemes without a weight of their own, and none is listed",
            Some("add \"weighted\" to `schemes`, or remove the key".into()),
        ));
    }
    if !listed(X0_SCHEMES) {
        null_space_terms(env, obj)?;
    }
    if let (Level::Velocity, Some(c)) = (level, &p.doc.configuration) {
        if let Some(v) = &c.qdot {
            return Err(p.error(
                "configuration.qdot",
                v.span(),
                "at the velocity level q̇ is the command: the current q̇ has no effect",
                Some("remove `qdot`, or set level = \"acceleration\"".into()),
            ));
        }
    }
    match &obj.bounds {
        Some(b) => bounds_used(env, level, obj, b),
        None => Ok(()),
    }
}

/// A null-space term given while no listed scheme adds one.
fn null_space_terms(env: &Env, obj: &ObjectiveSection) -> Result<(), InputError> {
    let p = env.problem;
    let what = format!(
        "a null-space term is added by the schemes {} only, and none is listed",
        X0_SCHEMES.join(", ")
    );
    let hint = Some("add e.g. \"null_space\" to `schemes`, or remove the key".to_string());
    if let Some(v) = &obj.null_space {
        return Err(p.error("objective.null_space", v.span(), what, hint));
    }
    if let Some(k) = &obj.null_space_damping {
        return Err(p.error("objective.null_space_damping", k.span(), what, hint));
    }
    if obj.gradient.is_some() {
        return Err(p.key_error("objective.gradient", what, hint.as_deref()));
    }
    Ok(())
}

/// The first of the keys that is given, with its span.
fn first<'a>(keys: &[(&'a str, &Option<NumVec>)]) -> Option<(&'a str, std::ops::Range<usize>)> {
    keys.iter()
        .find_map(|(k, v)| v.as_ref().map(|v| (*k, v.span())))
}

/// The bounds used at the level: the command's own bound; ranges and, at the
/// acceleration level, velocity limits through the sampling time; ranges for H =
/// joint_range. Every bound is two-sided.
fn bounds_used(
    env: &Env,
    level: Level,
    obj: &ObjectiveSection,
    b: &BoundsSpec,
) -> Result<(), InputError> {
    let p = env.problem;
    let refuse = |(key, span): (&str, std::ops::Range<usize>), msg: &str, hint: &str| {
        Err(p.error(
            &format!("objective.bounds.{key}"),
            span,
            msg,
            Some(hint.to_string()),
        ))
    };
    two_sided(env, b)?;
    let vel = first(&[
        ("qdot", &b.qdot),
        ("qdot_min", &b.qdot_min),
        ("qdot_max", &b.qdot_max),
    ]);
    let acc = first(&[
        ("qddot", &b.qddot),
        ("qddot_min", &b.qddot_min),
        ("qddot_max", &b.qddot_max),
    ]);
    let range = first(&[("q_min", &b.q_min), ("q_max", &b.q_max)]);
    let tc = b
        .sampling_time
        .as_ref()
        .map(|t| ("sampling_time", t.span.clone()));
    let joint_range = obj
        .gradient
        .as_ref()
        .is_some_and(|g| g.function.get_ref() == "joint_range");
    let sym = level.symbol();
    let unused_here = match level {
        Level::Velocity => acc.clone(),
        Level::Acceleration => None,
        Level::Jerk => vel.clone().or(acc.clone()).or(tc.clone()),
    };
    if let Some(k) = unused_here {
        return refuse(
            k,
            &format!("this bound is not used at the {} level (SNS and task scaling bound q̇ at the velocity level, q̈ at the acceleration level)", level.name()),
            "remove it, or set [objective] level to the level it bounds",
        );
    }
    if let (Some(k), None, false) = (range.clone(), &tc, joint_range) {
        return refuse(
            k,
            &format!(
                "the ranges bound {sym} only through `sampling_time` Tc (or feed H = joint_range)"
            ),
            "add sampling_time = Tc, or remove the ranges",
        );
    }
    if let (Level::Acceleration, Some(k), None) = (level, vel.clone(), &tc) {
        return refuse(
            k,
            "velocity limits bound q̈ only through `sampling_time` Tc: (q̇_max − q̇)/Tc",
            "add sampling_time = Tc, or remove the velocity limits",
        );
    }
    let converts = range.is_some() || (level == Level::Acceleration && vel.is_some());
    if let (Some(k), false) = (tc, converts) {
        return refuse(
            k,
            "`sampling_time` turns ranges (and, at the acceleration level, velocity limits) into bounds at the level, and none is given",
            "add q_min and q_max, or remove it",
        );
    }
    Ok(())
}

/// `x_min` without `x_max` (or the reverse) is refused: every bound is two-sided.
fn two_sided(env: &Env, b: &BoundsSpec) -> Result<(), InputError> {
    let pairs = [
        ("q_min", &b.q_min, "q_max", &b.q_max),
        ("qdot_min", &b.qdot_min, "qdot_max", &b.qdot_max),
        ("qddot_min", &b.qddot_min, "qddot_max", &b.qddot_max),
    ];
    for (lo, l, hi, h) in pairs {
        let missing = match (l, h) {
            (Some(v), None) => Some((lo, hi, v.span())),
            (None, Some(v)) => Some((hi, lo, v.span())),
            _ => None,
        };
        if let Some((given, other, span)) = missing {
            return Err(env.problem.error(
                &format!("objective.bounds.{given}"),
                span,
                format!("`{given}` needs `{other}`: a bound is two-sided"),
                Some(format!(
                    "add {other} = [...] (a large value leaves a side free)"
                )),
            ));
        }
    }
    Ok(())
}
