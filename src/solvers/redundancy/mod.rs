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
pub mod failure;
pub mod gradient;
pub mod input;
pub mod jet;
pub mod objectives;
pub mod report;
pub mod resolve;
pub mod schemes;
pub mod sns;
pub mod tasks;
pub mod user;

use crate::error::unsolvable;
use crate::model::{JointKind, RobotModel};
use crate::problem::Env;
use crate::report::{Cell, Report, Value};

pub use input::numbers;
pub use objectives::SINGULAR_RATIO;

/// Below this ratio λ_min/λ_max an inertia or weight matrix counts as singular: far
/// below any real link (a payload of 1 g at 1 cm on a 10 kg·m² base is 1e−8), far above
/// rounding.
pub const SPD_RATIO: f64 = 1e-12;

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
    let report = match input::form(env)? {
        input::Form::Minimize(task, obj, minimize) => {
            objectives::solve(&input::minimize(env, task, obj, minimize)?)
        }
        input::Form::Schemes(task, obj, schemes) => schemes::solve(env, task, obj, schemes),
    }?;
    finite(report)
}

/// The first number of a numeric value that is not finite, in the order of
/// [`Value::numbers`].
fn first_bad(v: &Value) -> Option<f64> {
    let bad = |x: &&f64| !x.is_finite();
    match v {
        Value::Scalar(x) => Some(*x).filter(|x| !x.is_finite()),
        Value::Vector(xs) => xs.iter().find(bad).copied(),
        Value::Matrix(rows) => rows.iter().flatten().find(bad).copied(),
        // An integer (as f64) is always finite; other values hold no numbers.
        _ => None,
    }
}

/// The last guard: a number that overflowed or is undefined (NaN) never reaches the
/// output; the run ends in exit 2 naming the first result that is not finite.
fn finite(report: Report) -> anyhow::Result<Report> {
    let bad = |x: &f64| !x.is_finite();
    // The path and label are written only for the item that holds one (a run has many
    // items, and the parametric driver runs the solver several times per file).
    let item = || {
        report.sections.iter().find_map(|s| {
            s.items.iter().find_map(|i| {
                let x = first_bad(&i.value)?;
                Some((format!("`{}.{}` ({})", s.id, i.key, i.label), x))
            })
        })
    };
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
    let Some((what, x)) = item().or_else(cell) else {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::Section;

    /// The former search: every item's path and numbers built, the first non-finite one.
    fn old_first(report: &Report) -> Option<(String, f64)> {
        report.items().find_map(|(path, i)| {
            let x = *i.value.numbers().iter().find(|x| !x.is_finite())?;
            Some((format!("`{path}` ({})", i.label), x))
        })
    }

    #[test]
    fn the_first_non_finite_item_is_the_one_the_former_search_found() {
        let specials = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        let s = std::cell::Cell::new(0x853c_49e6_748f_ea9bu64);
        let rnd = || {
            let mut x = s.get();
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            s.set(x);
            x
        };
        let (mut hits, mut clean) = (0, 0);
        for _ in 0..500 {
            let mut report = Report::default();
            for si in 0..1 + rnd() % 3 {
                let mut sec = Section::new(&format!("s{}", si % 2), "S");
                for k in 0..rnd() % 4 {
                    let x = || match rnd() % 12 {
                        0 => specials[(rnd() % 3) as usize],
                        _ => (rnd() % 1000) as f64 / 7.0,
                    };
                    let value = match rnd() % 5 {
                        0 => Value::Scalar(x()),
                        1 => Value::Vector((0..rnd() % 4).map(|_| x()).collect()),
                        2 => Value::Matrix(
                            (0..1 + rnd() % 3)
                                .map(|_| (0..1 + rnd() % 3).map(|_| x()).collect())
                                .collect(),
                        ),
                        3 => Value::Int(rnd() as i64),
                        _ => Value::Text("t".into()),
                    };
                    sec.push(&format!("k{}", k % 3), &format!("label {k}"), value);
                }
                report.sections.push(sec);
            }
            let want = old_first(&report);
            let got = finite(report);
            match want {
                None => {
                    assert!(got.is_ok());
                    clean += 1;
                }
                Some((what, x)) => {
                    let e = got.expect_err("a non-finite item");
                    let msg = &e
                        .downcast_ref::<crate::error::Unsolvable>()
                        .expect("unsolvable")
                        .message;
                    assert!(
                        msg.starts_with(&format!("{what} is not a finite number")),
                        "{msg}"
                    );
                    assert_eq!(msg.contains("undefined"), x.is_nan(), "{msg}");
                    hits += 1;
                }
            }
        }
        assert!(
            hits > 100 && clean > 100,
            "{hits} hits, {clean} clean reports"
        );
    }
}
