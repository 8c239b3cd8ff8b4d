//! `solver = "redundancy"`: redundancy resolution for the tasks of a redundant robot,
//! every scheme of the course, at the velocity, acceleration or jerk level.
//!
//! Two forms of `[objective]`:
//! - `minimize = [...]`: the acceleration-level LQ objectives compared by the torques
//!   they need ([`objectives`]; 13 Feb 2023, Ex. 1);
//! - `schemes = [...]`: the command x = q̇, q̈ or q⃛ solving J x = b by the
//!   pseudoinverse, weighted and damped inverses, null-space terms, task priority, the
//!   extended Jacobian, the reduced gradient, SNS and task scaling ([`schemes`]), with a
//!   comparison table.
//!
//! Tasks are functions r = f(q) evaluated over jets ([`jet`], [`tasks`]), so J, J̇q̇ and
//! the jerk-level drift 2J̇q̈ + J̈q̇ come from the model exactly.

pub mod bounds;
pub mod context;
pub mod gradient;
pub mod jet;
pub mod keys;
pub mod objectives;
pub mod report;
pub mod resolve;
pub mod schemes;
pub mod sns;
pub mod tasks;

use crate::error::{unsolvable, InputError};
use crate::model::{JointKind, RobotModel};
use crate::problem::{Env, NumOrVec};
use crate::report::{Cell, Report};

pub use objectives::SINGULAR_RATIO;

/// The differential level of the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// x = q̇, J q̇ = ṙ.
    Velocity,
    /// x = q̈, J q̈ = r̈ − J̇q̇.
    Acceleration,
    /// x = q⃛, J q⃛ = r⃛ − 2J̇q̈ − J̈q̇.
    Jerk,
}

impl Level {
    pub fn name(self) -> &'static str {
        match self {
            Level::Velocity => "velocity",
            Level::Acceleration => "acceleration",
            Level::Jerk => "jerk",
        }
    }

    /// The task key holding the desired derivative at this level.
    pub fn task_key(self) -> &'static str {
        self.name()
    }

    /// The report key of the command.
    pub fn command_key(self) -> &'static str {
        match self {
            Level::Velocity => "qdot",
            Level::Acceleration => "qddot",
            Level::Jerk => "qdddot",
        }
    }

    /// The course's symbol of the command.
    pub fn symbol(self) -> &'static str {
        match self {
            Level::Velocity => "q̇",
            Level::Acceleration => "q̈",
            Level::Jerk => "q⃛",
        }
    }

    /// The unit of a joint's command: rad/s, rad/s², rad/s³ (revolute) or m/s, m/s²,
    /// m/s³ (prismatic).
    pub fn unit(self, kind: JointKind) -> &'static str {
        match (self, kind) {
            (Level::Velocity, JointKind::Revolute) => "rad/s",
            (Level::Acceleration, JointKind::Revolute) => "rad/s²",
            (Level::Jerk, JointKind::Revolute) => "rad/s³",
            (Level::Velocity, JointKind::Prismatic) => "m/s",
            (Level::Acceleration, JointKind::Prismatic) => "m/s²",
            (Level::Jerk, JointKind::Prismatic) => "m/s³",
        }
    }
}

/// The unit of a vector over the joints `joints` (0-based): one unit when they share
/// it, else one per joint ("m/s, m/s, rad/s"); `None` without a robot (the joint types
/// of a given Jacobian are unknown).
pub fn joint_units(
    model: Option<&RobotModel>,
    joints: impl IntoIterator<Item = usize>,
    unit: impl Fn(JointKind) -> &'static str,
) -> Option<String> {
    let model = model?;
    let units: Vec<&str> = joints
        .into_iter()
        .map(|i| unit(model.joints[i].kind))
        .collect();
    let first = *units.first()?;
    Some(if units.iter().all(|u| *u == first) {
        first.to_string()
    } else {
        units.join(", ")
    })
}

/// The solver entry point: dispatches on the form of `[objective]`.
pub fn solve(env: &Env) -> anyhow::Result<Report> {
    let p = env.problem;
    p.reject_unused(&["robot", "configuration", "task", "objective"])?;
    let task = p.require(&p.doc.task, "task")?;
    if task.tasks.is_empty() {
        return Err(p
            .key_error(
                "task",
                "no task given (`task` is an empty list)",
                Some("add a [task] table, or [[task]] tables for several tasks"),
            )
            .into());
    }
    let obj = p.require(&p.doc.objective, "objective")?;
    let report = match (&obj.minimize, &obj.schemes) {
        (Some(_), Some(s)) => Err(p
            .error(
                "objective.schemes",
                s.span(),
                "give either `minimize` (torque objectives) or `schemes`, not both",
                Some("split the file in two".into()),
            )
            .into()),
        (Some(m), None) => {
            objectives_only(env, task, obj)?;
            objectives::solve(env, &task.tasks[0], obj, m)
        }
        (None, Some(s)) => schemes::solve(env, task, obj, s),
        (None, None) => Err(p
            .key_error(
                "objective.schemes",
                "[objective] needs `schemes` (or `minimize` for the torque objectives)",
                Some("add e.g. schemes = [\"pseudoinverse\", \"damped\"]"),
            )
            .into()),
    }?;
    finite(report)
}

/// The last guard: a number that overflowed or is undefined (NaN) never reaches the
/// output; the run ends in exit 2 naming the first result that is not finite.
fn finite(report: Report) -> anyhow::Result<Report> {
    let bad = |x: &f64| !x.is_finite();
    let item = report.items().find_map(|(path, i)| {
        let x = *i.value.numbers().iter().find(|x| bad(x))?;
        Some((format!("`{path}` ({})", i.label), x))
    });
    let cell = || {
        report.sections.iter().find_map(|s| {
            s.tables.iter().find_map(|t| {
                t.rows.iter().flatten().find_map(|c| match c {
                    Cell::Num(x) if bad(x) => {
                        Some((format!("a cell of the table `{}.{}`", s.id, t.id), *x))
                    }
                    _ => None,
                })
            })
        })
    };
    let Some((what, x)) = item.or_else(cell) else {
        return Ok(report);
    };
    Err(unsolvable(
        format!(
            "{what} is not a finite number ({}): the numbers of the file are out of the \
             range of floating point for this computation",
            if x.is_nan() {
                "undefined: a 0/0, or overflows that cancel"
            } else {
                "it overflows the largest float, 1.8e308"
            }
        ),
        Some("check the magnitudes of the inputs (lengths, configuration, desired values, weights, gains) or rescale them, e.g. other units".into()),
    ))
}

/// The `minimize` form takes one task and none of the keys of the `schemes` form.
fn objectives_only(
    env: &Env,
    task: &crate::problem::TaskSection,
    obj: &crate::problem::ObjectiveSection,
) -> Result<(), InputError> {
    let p = env.problem;
    if task.tasks.len() != 1 {
        return Err(p.key_error(
            "task",
            "`minimize` resolves one task",
            Some("give one [task], or use `schemes` for several tasks"),
        ));
    }
    let t = &task.tasks[0];
    let extra = [
        ("objective.coordinates", obj.coordinates.is_some()),
        ("objective.gradient", obj.gradient.is_some()),
        ("objective.decomposition", obj.decomposition.is_some()),
        ("objective.bounds", obj.bounds.is_some()),
        ("task.link", t.link.is_some()),
        ("task.offset", t.offset.is_some()),
        ("task.components", t.components.is_some()),
        ("task.center", t.center.is_some()),
        ("task.coefficients", t.coefficients.is_some()),
        ("task.jacobian", t.jacobian.is_some()),
        ("task.drift", t.drift.is_some()),
        ("task.value", t.value.is_some()),
        ("task.error", t.error.is_some()),
        ("task.jerk", t.jerk.is_some()),
        ("task.kp", t.kp.is_some()),
        ("task.kd", t.kd.is_some()),
        ("task.ka", t.ka.is_some()),
    ];
    if let Some((k, _)) = extra.iter().find(|(_, here)| *here) {
        return Err(p.key_error(
            k,
            "this key belongs to the `schemes` form of [objective]",
            Some("replace `minimize` by `schemes = [...]`, or remove the key"),
        ));
    }
    weight_is_used(env, obj)?;
    if let Some(l) = &obj.level {
        if l.get_ref() != "acceleration" {
            return Err(p.error(
                "objective.level",
                l.span(),
                "`minimize` works at the acceleration level",
                Some("remove `level`, or use `schemes` at another level".into()),
            ));
        }
    }
    Ok(())
}

/// `weight` belongs to the weighted objectives of `minimize`.
fn weight_is_used(env: &Env, obj: &crate::problem::ObjectiveSection) -> Result<(), InputError> {
    let weighted = |m: &crate::problem::Name| m.get_ref().starts_with("weighted_");
    match (&obj.weight, &obj.minimize) {
        (Some(w), Some(m)) if !m.get_ref().iter().any(weighted) => Err(env.problem.error(
            "objective.weight",
            w.span(),
            "`weight` is used by the objectives weighted_acceleration and weighted_torque \
             only; none is listed",
            Some("add one of them to `minimize`, or remove the key".into()),
        )),
        _ => Ok(()),
    }
}

/// Evaluates a scalar-or-list value of exactly `len` entries (a scalar counts as one).
pub fn numbers(env: &Env, v: &NumOrVec, key: &str, len: usize) -> Result<Vec<f64>, InputError> {
    let xs: Vec<f64> = match v {
        NumOrVec::One(x) => vec![env.num(x, key)?],
        NumOrVec::Many(xs, _) => xs
            .iter()
            .enumerate()
            .map(|(i, x)| env.num(x, &format!("{key}[{i}]")))
            .collect::<Result<_, _>>()?,
    };
    if xs.len() != len {
        return Err(env.problem.error(
            key,
            v.span(),
            format!(
                "has {} entr{}, but the task has {len} coordinate{}",
                xs.len(),
                if xs.len() == 1 { "y" } else { "ies" },
                if len == 1 { "" } else { "s" }
            ),
            Some(format!(
                "give {len} value{}",
                if len == 1 { "" } else { "s" }
            )),
        ));
    }
    Ok(xs)
}
