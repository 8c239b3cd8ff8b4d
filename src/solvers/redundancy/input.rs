//! The input of `solver = "redundancy"`: the sections of the file read and checked
//! before anything is computed: the form of `[objective]`, the level, the coordinates,
//! the state, the schemes with their tasks, ids and weights, and the rule that every key
//! of the `schemes` form has an effect (a key that no listed scheme and no quantity of
//! the chosen level uses is refused, exit 2, naming the key and what would use it,
//! instead of being read, printed and ignored).

use super::failure::RedundancyError;
use super::jet;
use super::user::UserTerm;
use super::{Level, SPD_RATIO};
use crate::define::error::echo;
use crate::define::user::{JointSpace, UserFn, UserFnError};
use crate::error::InputError;
use crate::model::{ChainKind, JointKind, RobotModel};
use crate::numerics::spd;
use crate::problem::task::{BoundsSpec, GradientSpec, SchemeSpec, TaskSpec};
use crate::problem::{
    robot, Env, MatOrDiag, Name, NumOrVec, NumVec, ObjectiveSection, TaskSection,
};
use nalgebra::{DMatrix, DVector};
use std::collections::{BTreeSet, HashMap};
use toml::Spanned;

/// The state (q, q̇, q̈).
pub type State = (DVector<f64>, DVector<f64>, DVector<f64>);

/// The given null-space vector and null-space damping K_v.
pub type NullTerms = (Option<DVector<f64>>, Option<DMatrix<f64>>);

/// The two forms of `[objective]`, with the sections they read.
pub enum Form<'a> {
    /// `minimize = [...]`: the single task and the objectives.
    Minimize(&'a TaskSpec, &'a ObjectiveSection, &'a Spanned<Vec<Name>>),
    /// `schemes = [...]`: the tasks and the schemes.
    Schemes(
        &'a TaskSection,
        &'a ObjectiveSection,
        &'a Spanned<Vec<SchemeSpec>>,
    ),
}

/// The sections of the file and the form of `[objective]`, checked.
pub fn form<'a>(env: &Env<'a>) -> Result<Form<'a>, InputError> {
    let p = env.problem;
    p.reject_unused(&["robot", "configuration", "task", "objective"])?;
    let task = p.require(&p.doc.task, "task")?;
    if task.tasks.is_empty() {
        return Err(p.key_error(
            "task",
            "no task given (`task` is an empty list)",
            Some("add a [task] table, or [[task]] tables for several tasks"),
        ));
    }
    let obj = p.require(&p.doc.objective, "objective")?;
    match (&obj.minimize, &obj.schemes) {
        (Some(_), Some(s)) => Err(p.error(
            "objective.schemes",
            s.span(),
            "give either `minimize` (torque objectives) or `schemes`, not both",
            Some("split the file in two".into()),
        )),
        (Some(m), None) => {
            objectives_only(env, task, obj)?;
            Ok(Form::Minimize(&task.tasks[0], obj, m))
        }
        (None, Some(s)) => Ok(Form::Schemes(task, obj, s)),
        (None, None) => Err(p.key_error(
            "objective.schemes",
            "[objective] needs `schemes` (or `minimize` for the torque objectives)",
            Some("add e.g. schemes = [\"pseudoinverse\", \"damped\"]"),
        )),
    }
}

/// The `minimize` form takes one task and none of the keys of the `schemes` form.
fn objectives_only(
    env: &Env,
    task: &TaskSection,
    obj: &ObjectiveSection,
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
        ("task.h", t.h.is_some()),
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
fn weight_is_used(env: &Env, obj: &ObjectiveSection) -> Result<(), InputError> {
    let weighted = |m: &Name| m.get_ref().starts_with("weighted_");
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
/// Every scheme, with the title the report gives it.
pub const SCHEMES: &[(&str, &str)] = &[
    ("pseudoinverse", "pseudoinverse J#"),
    ("weighted", "weighted pseudoinverse J_W# (user W)"),
    ("inertia_weighted", "weighted pseudoinverse J_M# (W = M)"),
    (
        "absolute_weighted",
        "weighted pseudoinverse, W = TᵀT (absolute coordinates)",
    ),
    ("damped", "damped least squares"),
    ("null_space", "pseudoinverse with a null-space term"),
    (
        "task_scaling",
        "null-space term with the task scaled into the bounds",
    ),
    ("task_priority", "task priority (Siciliano–Slotine)"),
    ("task_priority_simplified", "task priority, simplified"),
    ("extended_jacobian", "extended Jacobian (task augmentation)"),
    ("reduced_gradient", "reduced gradient"),
    ("sns", "saturation in the null space (SNS)"),
];

pub fn hint_schemes() -> String {
    format!(
        "use one or more of: {}",
        SCHEMES.iter().map(|s| s.0).collect::<Vec<_>>().join(", ")
    )
}

/// `[objective] level`, default acceleration.
pub fn level(env: &Env, obj: &ObjectiveSection) -> Result<Level, InputError> {
    let Some(l) = &obj.level else {
        return Ok(Level::Acceleration);
    };
    match l.get_ref().as_str() {
        "velocity" => Ok(Level::Velocity),
        "acceleration" => Ok(Level::Acceleration),
        "jerk" => Ok(Level::Jerk),
        other => Err(env.problem.error(
            "objective.level",
            l.span(),
            format!("unknown level `{other}`"),
            Some("use \"velocity\", \"acceleration\" or \"jerk\"".into()),
        )),
    }
}

/// The number of joints: the robot's, else the configuration's, else the given J's.
pub fn joint_count(env: &Env, task: &TaskSection, model: Option<&RobotModel>) -> usize {
    let conf = &env.problem.doc.configuration;
    match (model, conf, task.tasks[0].jacobian.as_ref()) {
        (Some(m), _, _) => m.dof(),
        (None, Some(c), _) => c.q.get_ref().len(),
        (None, None, Some(j)) => match j {
            MatOrDiag::Full(rows, _) => rows.first().map_or(0, Vec::len),
            MatOrDiag::Diagonal(r, _) => r.len(),
            MatOrDiag::Scalar(_) => 1,
        },
        (None, None, None) => 0,
    }
}

/// The state (q, q̇, q̈) of `[configuration]` (zero without a robot and without it).
pub fn state(
    env: &Env,
    level: Level,
    model: Option<&RobotModel>,
    n: usize,
) -> Result<State, InputError> {
    let p = env.problem;
    let conf = &p.doc.configuration;
    let vec_or_zero = |v: &Option<NumVec>, key: &str| -> Result<DVector<f64>, InputError> {
        Ok(match v {
            Some(v) => DVector::from_vec(env.vec(v, key, Some(n))?),
            None => DVector::zeros(n),
        })
    };
    let Some(c) = conf else {
        if model.is_some() {
            return Err(p.require(conf, "configuration").unwrap_err());
        }
        return Ok((DVector::zeros(n), DVector::zeros(n), DVector::zeros(n)));
    };
    if let (Some(v), false) = (&c.qddot, level == Level::Jerk) {
        return Err(p.error(
            "configuration.qddot",
            v.span(),
            format!(
                "q̈ is the command or unused at the {} level; it cannot be given",
                level.name()
            ),
            Some("remove `qddot` (it is a state only at the jerk level)".into()),
        ));
    }
    if level == Level::Jerk && c.qddot.is_none() {
        return Err(p.key_error(
            "configuration.qddot",
            "the jerk level needs the current q̈",
            Some("add qddot = [...] to [configuration]"),
        ));
    }
    Ok((
        DVector::from_vec(env.vec(&c.q, "configuration.q", Some(n))?),
        vec_or_zero(&c.qdot, "configuration.qdot")?,
        vec_or_zero(&c.qddot, "configuration.qddot")?,
    ))
}

/// `[objective] coordinates`: whether q are absolute link angles.
pub fn coordinates(
    env: &Env,
    obj: &ObjectiveSection,
    model: Option<&RobotModel>,
) -> Result<bool, InputError> {
    let p = env.problem;
    let Some(c) = &obj.coordinates else {
        return Ok(false);
    };
    match c.get_ref().as_str() {
        "relative" => Ok(false),
        "absolute" => {
            let ok = model.is_some_and(|m| {
                m.chain == ChainKind::Planar
                    && m.joints.iter().all(|j| j.kind == JointKind::Revolute)
            });
            if !ok {
                return Err(p.error(
                    "objective.coordinates",
                    c.span(),
                    "absolute link angles need a planar chain of revolute joints",
                    Some("remove `coordinates`".into()),
                ));
            }
            Ok(true)
        }
        other => Err(p.error(
            "objective.coordinates",
            c.span(),
            format!("unknown coordinates `{other}`"),
            Some("use \"relative\" (DH/joint angles) or \"absolute\"".into()),
        )),
    }
}

/// `decomposition` belongs to the reduced gradient.
pub fn decomposition_is_used(
    env: &Env,
    obj: &ObjectiveSection,
    schemes: &Spanned<Vec<SchemeSpec>>,
) -> Result<(), InputError> {
    let Some(d) = &obj.decomposition else {
        return Ok(());
    };
    if schemes
        .get_ref()
        .iter()
        .any(|s| s.scheme == "reduced_gradient")
    {
        return Ok(());
    }
    Err(env.problem.error(
        "objective.decomposition",
        d.span(),
        "`decomposition` is used by the reduced_gradient scheme only",
        Some("add \"reduced_gradient\" to `schemes` or remove the key".into()),
    ))
}

/// The given null-space terms: the vector `null_space` and the damping K_v of −K_v q̇
/// (acceleration level).
pub fn null_space(
    env: &Env,
    obj: &ObjectiveSection,
    level: Level,
    n: usize,
) -> Result<NullTerms, InputError> {
    let v = match &obj.null_space {
        Some(v) => Some(DVector::from_vec(env.vec(
            v,
            "objective.null_space",
            Some(n),
        )?)),
        None => None,
    };
    let Some(kv) = &obj.null_space_damping else {
        return Ok((v, None));
    };
    if level != Level::Acceleration {
        return Err(env.problem.error(
            "objective.null_space_damping",
            kv.span(),
            "null-space damping −K_v q̇ is an acceleration-level term",
            Some("remove it or set level = \"acceleration\"".into()),
        ));
    }
    let k = env.square(kv, "objective.null_space_damping", n)?;
    Ok((v, Some(DMatrix::from_fn(n, n, |i, c| k[i][c]))))
}

/// The tasks a scheme uses (0-based), validated.
pub fn selection(
    env: &Env,
    nt: usize,
    spec: &SchemeSpec,
    key: &str,
    span: std::ops::Range<usize>,
) -> Result<Vec<usize>, InputError> {
    match &spec.tasks {
        None => Ok((0..nt).collect()),
        Some(list) => {
            let mut out = Vec::new();
            for t in list {
                if *t < 1 || *t as usize > nt || out.contains(&(*t as usize - 1)) {
                    return Err(env.problem.error(
                        &format!("{key}.tasks"),
                        span,
                        format!("task {t} does not exist or is listed twice"),
                        Some(format!("list distinct tasks from 1 to {nt}")),
                    ));
                }
                out.push(*t as usize - 1);
            }
            if out.is_empty() {
                return Err(env.problem.error(
                    &format!("{key}.tasks"),
                    span,
                    "no task listed",
                    None,
                ));
            }
            Ok(out)
        }
    }
}

/// The section id: the given one, or the scheme name (numbered when repeated).
pub fn scheme_id(
    env: &Env,
    spec: &SchemeSpec,
    name: &str,
    key: &str,
    span: std::ops::Range<usize>,
    ids: &mut Vec<String>,
) -> Result<String, InputError> {
    let mut id = spec.id.clone().unwrap_or_else(|| name.to_string());
    if ids.contains(&id) {
        if spec.id.is_some() {
            return Err(env.problem.error(
                &format!("{key}.id"),
                span,
                format!("id `{id}` is used twice"),
                None,
            ));
        }
        let mut k = 2;
        while ids.contains(&format!("{name}_{k}")) {
            k += 1;
        }
        id = format!("{name}_{k}");
    }
    ids.push(id.clone());
    Ok(id)
}

/// The W of a `weighted` scheme: its own, else `[objective] weight`.
pub fn scheme_weight<'a>(
    env: &Env,
    obj: &'a ObjectiveSection,
    spec: &'a SchemeSpec,
    name: &str,
    key: &str,
    span: std::ops::Range<usize>,
) -> Result<Option<(&'a MatOrDiag, String)>, InputError> {
    if spec.weight.is_some() && name != "weighted" {
        return Err(env.problem.error(
            &format!("{key}.weight"),
            span,
            format!("`weight` belongs to scheme `weighted`, not `{name}`"),
            Some("remove it, or use scheme = \"weighted\"".into()),
        ));
    }
    Ok(spec
        .weight
        .as_ref()
        .map(|w| (w, format!("{key}.weight")))
        .or_else(|| obj.weight.as_ref().map(|w| (w, "objective.weight".into()))))
}

/// The list of schemes is not empty.
pub fn schemes_listed(env: &Env, schemes: &Spanned<Vec<SchemeSpec>>) -> Result<(), InputError> {
    if schemes.get_ref().is_empty() {
        return Err(env.problem.error(
            "objective.schemes",
            schemes.span(),
            "no scheme given",
            Some(hint_schemes()),
        ));
    }
    Ok(())
}

/// The name and title of a listed scheme.
pub fn scheme_name(
    env: &Env,
    spec: &SchemeSpec,
    key: &str,
    span: std::ops::Range<usize>,
) -> Result<(&'static str, &'static str), InputError> {
    match SCHEMES.iter().find(|s| s.0 == spec.scheme) {
        Some(s) => Ok(*s),
        None => Err(env.problem.error(
            key,
            span,
            format!("unknown scheme `{}`", spec.scheme),
            Some(hint_schemes()),
        )),
    }
}

/// The robot of the `schemes` form: needed unless every task gives its Jacobian.
pub fn model(env: &Env, task: &TaskSection) -> Result<Option<RobotModel>, InputError> {
    let p = env.problem;
    let model = match &p.doc.robot {
        Some(r) => Some(robot::build(env, r)?),
        None => None,
    };
    let all_given = task
        .tasks
        .iter()
        .all(|t| TaskKind::of(t) == Some(TaskKind::Jacobian));
    if model.is_none() && !all_given {
        return Err(p.require(&p.doc.robot, "robot").unwrap_err());
    }
    Ok(model)
}

/// At least one joint to resolve.
pub fn has_joints(env: &Env, task: &TaskSection, n: usize) -> Result<(), InputError> {
    if n > 0 {
        return Ok(());
    }
    let key = if task.tasks.len() > 1 {
        "task[0].jacobian"
    } else {
        "task.jacobian"
    };
    Err(env.problem.key_error(
        key,
        "the Jacobian has no column: there is no joint to resolve",
        Some("give one column per joint, e.g. jacobian = [[1, 2, 3]]"),
    ))
}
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

/// The first given key of each family of bounds: velocity, acceleration, joint ranges
/// and the sampling time Tc, with their spans.
struct GivenBounds<'a> {
    vel: Option<(&'a str, std::ops::Range<usize>)>,
    acc: Option<(&'a str, std::ops::Range<usize>)>,
    range: Option<(&'a str, std::ops::Range<usize>)>,
    tc: Option<(&'a str, std::ops::Range<usize>)>,
}

fn given_bounds(b: &BoundsSpec) -> GivenBounds<'static> {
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
    GivenBounds {
        vel,
        acc,
        range,
        tc,
    }
}

/// Whether the objective's gradient is the built-in joint range (which feeds ranges).
fn feeds_joint_range(obj: &ObjectiveSection) -> bool {
    obj.gradient
        .as_ref()
        .and_then(|g| g.function.as_ref())
        .is_some_and(|f| {
            keyword(ObjectiveKind::ALL, f.get_ref()) == Some(ObjectiveKind::JointRange)
        })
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
    let refuse = |key, msg: &str, hint: &str| Err(bound_error(env, key, msg, hint));
    two_sided(env, b)?;
    let GivenBounds {
        vel,
        acc,
        range,
        tc,
    } = given_bounds(b);
    let joint_range = feeds_joint_range(obj);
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

/// The error of `[objective.bounds] key` (at `span`): `msg`, with the fix `hint`.
fn bound_error(
    env: &Env,
    (key, span): (&str, std::ops::Range<usize>),
    msg: &str,
    hint: &str,
) -> InputError {
    env.problem.error(
        &format!("objective.bounds.{key}"),
        span,
        msg,
        Some(hint.to_string()),
    )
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

/// `task.kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TaskKind {
    Position,
    Pose,
    Angle,
    Distance,
    Linear,
    Jacobian,
    Implicit,
}

impl TaskKind {
    /// The keywords of `task.kind`.
    pub const ALL: &'static [(&'static str, TaskKind)] = &[
        ("position", TaskKind::Position),
        ("pose", TaskKind::Pose),
        ("angle", TaskKind::Angle),
        ("distance", TaskKind::Distance),
        ("linear", TaskKind::Linear),
        ("jacobian", TaskKind::Jacobian),
        ("implicit", TaskKind::Implicit),
    ];

    /// The kind a `task.kind` names (`None`: unknown).
    pub fn of(spec: &TaskSpec) -> Option<TaskKind> {
        keyword(Self::ALL, spec.kind.get_ref())
    }
}

/// A task function of the joint variables.
#[derive(Debug, Clone)]
pub enum TaskFn {
    /// Coordinates `comps` of the base-frame position of a point of body `body`.
    Point {
        body: usize,
        offset: [f64; 3],
        comps: Vec<usize>,
    },
    /// Planar absolute angle of body `body`: Σ_{j ≤ body} (offset_j + q_j [revolute]).
    Angle { body: usize },
    /// Planar pose (x, y, φ) of the end effector.
    Pose,
    /// ρ = ‖p − c‖ of a point of body `body`.
    Distance {
        body: usize,
        offset: [f64; 3],
        center: [f64; 3],
    },
    /// r = C q.
    Linear(DMatrix<f64>),
    /// J given; its drift at the level given (or zero).
    Given(DMatrix<f64>, DVector<f64>),
    /// r = h(q) written by the user; `local` is its Taylor model at the state, set by
    /// [`super::tasks::build`].
    Implicit(Box<Implicit>),
}

/// A user-written task function and its second-order model at the state.
#[derive(Debug, Clone)]
pub struct Implicit {
    pub term: UserTerm,
    pub local: Option<crate::define::user::Taylor2>,
}

/// The keys of one task: `task.x`, or `task[k].x` when there are several.
struct Keys<'a> {
    env: &'a Env<'a>,
    spec: &'a TaskSpec,
    k: usize,
    several: bool,
}

impl Keys<'_> {
    fn key(&self, s: &str) -> String {
        if self.several {
            format!("task[{}].{s}", self.k)
        } else {
            format!("task.{s}")
        }
    }

    fn kind(&self) -> &str {
        self.spec.kind.get_ref().as_str()
    }

    /// Refuses a key that the task kind does not use.
    fn forbid(&self, present: bool, name: &str, why: &str) -> Result<(), InputError> {
        if present {
            return Err(self.env.problem.key_error(
                &self.key(name),
                format!("`{name}` is not used by a `{}` task", self.kind()),
                Some(why),
            ));
        }
        Ok(())
    }

    fn model<'m>(&self, model: Option<&'m RobotModel>) -> Result<&'m RobotModel, InputError> {
        model.ok_or_else(|| {
            self.env.problem.error(
                &self.key("kind"),
                self.spec.kind.span(),
                format!("a `{}` task needs a [robot] section", self.kind()),
                Some("add [robot], or give the Jacobian with kind = \"jacobian\"".into()),
            )
        })
    }

    fn planar_only(&self, m: &RobotModel) -> Result<(), InputError> {
        if m.chain != ChainKind::Planar {
            return Err(self.env.problem.error(
                &self.key("kind"),
                self.spec.kind.span(),
                format!("a `{}` task is defined for planar chains", self.kind()),
                Some("use kind = \"position\" for a DH robot".into()),
            ));
        }
        Ok(())
    }

    /// The body (0-based) of `link`, default the last.
    fn body(&self, m: &RobotModel) -> Result<usize, InputError> {
        let Some(l) = &self.spec.link else {
            return Ok(m.dof() - 1);
        };
        let v = *l.get_ref();
        if v < 1 || v as usize > m.dof() {
            return Err(self.env.problem.error(
                &self.key("link"),
                l.span(),
                format!("link {v} does not exist"),
                Some(format!("give a link from 1 to {}", m.dof())),
            ));
        }
        Ok(v as usize - 1)
    }

    /// A scalar-or-list value of the task's `m` coordinates.
    fn numbers(&self, v: &NumOrVec, name: &str, m: usize) -> Result<DVector<f64>, InputError> {
        Ok(DVector::from_vec(numbers(self.env, v, &self.key(name), m)?))
    }
}

/// What task `k` of the file asks: its function r = f(q) with its label and coordinate
/// names, the desired derivatives and the feedback gains at the level.
#[derive(Debug, Clone)]
pub struct TaskInput {
    pub f: TaskFn,
    /// How the report names it, e.g. `position of link 2`.
    pub label: String,
    /// Coordinate names, e.g. `x`, `y`.
    pub rows: Vec<String>,
    /// The desired derivative at the level (ṙ_d, r̈_d or r⃛_d).
    pub desired: DVector<f64>,
    /// ṙ_d below the level (acceleration and jerk levels), when given.
    pub velocity: Option<DVector<f64>>,
    /// r̈_d below the level (jerk level), when given.
    pub acceleration: Option<DVector<f64>>,
    pub target: TaskTarget,
    pub kp: Gain,
    pub kd: Gain,
    pub ka: Gain,
}

/// The task error as given: from the desired value r_d, or e itself.
#[derive(Debug, Clone)]
pub enum TaskTarget {
    None,
    /// r_d: e = r_d − r(q).
    Value(DVector<f64>),
    /// e = r_d − r itself.
    Error(DVector<f64>),
}

/// Reads and checks task `k` (0-based) of the file.
pub fn task(
    env: &Env,
    model: Option<&RobotModel>,
    n: usize,
    spec: &TaskSpec,
    (k, several): (usize, bool),
    level: Level,
) -> Result<TaskInput, InputError> {
    let ks = Keys {
        env,
        spec,
        k,
        several,
    };
    foreign_keys(&ks)?;
    let (f, label, rows) = function(&ks, model, n, level)?;
    let m = rows.len();
    level_keys(&ks, level)?;
    let desired = desired(&ks, level, m)?;
    let target = target(&ks, m)?;
    let (kp, kd, ka) = gains(&ks, level, m)?;
    let below = |v: &Option<NumOrVec>, name: &str, used: bool| match (v, used) {
        (Some(v), true) => ks.numbers(v, name, m).map(Some),
        _ => Ok(None),
    };
    let velocity = below(&spec.velocity, "velocity", level != Level::Velocity)?;
    let acceleration = below(&spec.acceleration, "acceleration", level == Level::Jerk)?;
    if kp.is_some() && matches!(target, TaskTarget::None) {
        return Err(env.problem.key_error(
            &ks.key("kp"),
            "`kp` needs the task error",
            Some("add `value` (the desired r_d) or `error` (e = r_d − r)"),
        ));
    }
    Ok(TaskInput {
        f,
        label,
        rows,
        desired,
        velocity,
        acceleration,
        target,
        kp,
        kd,
        ka,
    })
}

/// The keys that belong to other task kinds.
fn foreign_keys(ks: &Keys) -> Result<(), InputError> {
    let (spec, kind) = (ks.spec, TaskKind::of(ks.spec));
    let not = |k: TaskKind| kind != Some(k);
    ks.forbid(
        spec.center.is_some() && not(TaskKind::Distance),
        "center",
        "`center` belongs to kind = \"distance\"",
    )?;
    ks.forbid(
        spec.coefficients.is_some() && not(TaskKind::Linear),
        "coefficients",
        "`coefficients` belongs to kind = \"linear\"",
    )?;
    ks.forbid(
        (spec.jacobian.is_some() || spec.drift.is_some()) && not(TaskKind::Jacobian),
        if spec.jacobian.is_some() {
            "jacobian"
        } else {
            "drift"
        },
        "`jacobian` and `drift` belong to kind = \"jacobian\"",
    )?;
    ks.forbid(
        spec.h.is_some() && not(TaskKind::Implicit),
        "h",
        "`h` belongs to kind = \"implicit\"",
    )?;
    ks.forbid(
        spec.components.is_some() && not(TaskKind::Position),
        "components",
        "`components` selects coordinates of a position task",
    )
}

/// The task function, its label and its coordinate names.
fn function(
    ks: &Keys,
    model: Option<&RobotModel>,
    n: usize,
    level: Level,
) -> Result<(TaskFn, String, Vec<String>), InputError> {
    let spec = ks.spec;
    match TaskKind::of(spec) {
        Some(TaskKind::Position) => position(ks, ks.model(model)?),
        Some(TaskKind::Pose) => {
            let m = ks.model(model)?;
            ks.planar_only(m)?;
            let why = "a pose task is the end effector's";
            ks.forbid(spec.link.is_some(), "link", why)?;
            ks.forbid(spec.offset.is_some(), "offset", why)?;
            let rows = vec!["x".into(), "y".into(), "φ".into()];
            Ok((TaskFn::Pose, "end-effector pose".into(), rows))
        }
        Some(TaskKind::Angle) => {
            let m = ks.model(model)?;
            ks.planar_only(m)?;
            ks.forbid(
                spec.offset.is_some(),
                "offset",
                "an angle task has no point",
            )?;
            let body = ks.body(m)?;
            Ok((
                TaskFn::Angle { body },
                format!("absolute angle of link {}", body + 1),
                vec![format!("φ{}", body + 1)],
            ))
        }
        Some(TaskKind::Distance) => distance(ks, ks.model(model)?),
        Some(TaskKind::Linear) => linear(ks, n),
        Some(TaskKind::Jacobian) => given(ks, n),
        Some(TaskKind::Implicit) => implicit(ks, model, n, level),
        None => Err(ks.env.problem.error(
            &ks.key("kind"),
            spec.kind.span(),
            format!("unknown task kind `{}`", ks.kind()),
            Some("use one of: position, pose, angle, distance, linear, jacobian, implicit".into()),
        )),
    }
}

/// A point of a link (default the tip), all or some of its coordinates.
fn position(ks: &Keys, m: &RobotModel) -> Result<(TaskFn, String, Vec<String>), InputError> {
    let (spec, p) = (ks.spec, ks.env.problem);
    let body = ks.body(m)?;
    let offset = offset_point(ks.env, m, body, &spec.offset, &ks.key("offset"))?;
    let names: &[&str] = match m.chain {
        ChainKind::Planar => &["x", "y"],
        ChainKind::Spatial => &["x", "y", "z"],
    };
    let comps = match &spec.components {
        None => (0..names.len()).collect(),
        Some(c) => {
            if c.get_ref().is_empty() {
                return Err(p.error(
                    &ks.key("components"),
                    c.span(),
                    "no coordinate selected: the task would have no row",
                    Some(format!(
                        "list some of: {}, or remove the key",
                        names.join(", ")
                    )),
                ));
            }
            let mut out = Vec::new();
            for (i, n) in c.get_ref().iter().enumerate() {
                let Some(ix) = names.iter().position(|x| x == n.get_ref()) else {
                    return Err(p.error(
                        &format!("{}[{i}]", ks.key("components")),
                        n.span(),
                        format!("unknown coordinate `{}`", n.get_ref()),
                        Some(format!("use some of: {}", names.join(", "))),
                    ));
                };
                out.push(ix);
            }
            out
        }
    };
    let rows = comps
        .iter()
        .map(|c: &usize| names[*c].to_string())
        .collect();
    let what = if spec.link.is_none() && spec.offset.is_none() {
        "end-effector position".to_string()
    } else {
        format!("position of a point of link {}", body + 1)
    };
    let f = TaskFn::Point {
        body,
        offset,
        comps,
    };
    Ok((f, what, rows))
}

/// ρ = ‖p − c‖ of a point of a link.
fn distance(ks: &Keys, m: &RobotModel) -> Result<(TaskFn, String, Vec<String>), InputError> {
    let body = ks.body(m)?;
    let offset = offset_point(ks.env, m, body, &ks.spec.offset, &ks.key("offset"))?;
    let mut center = [0.0; 3];
    if let Some(c) = &ks.spec.center {
        let dim = if m.chain == ChainKind::Planar { 2 } else { 3 };
        let v = ks.env.vec(c, &ks.key("center"), Some(dim))?;
        center[..dim].copy_from_slice(&v);
    }
    Ok((
        TaskFn::Distance {
            body,
            offset,
            center,
        },
        format!("distance ρ of link {}'s point from the centre", body + 1),
        vec!["ρ".into()],
    ))
}

/// r = C q.
fn linear(ks: &Keys, n: usize) -> Result<(TaskFn, String, Vec<String>), InputError> {
    let why = "a linear task combines joint variables";
    ks.forbid(ks.spec.link.is_some(), "link", why)?;
    ks.forbid(ks.spec.offset.is_some(), "offset", why)?;
    let Some(c) = &ks.spec.coefficients else {
        return Err(ks.env.problem.key_error(
            &ks.key("coefficients"),
            "a linear task needs its coefficients",
            Some("add e.g. coefficients = [1, 1, 0] (r = q1 + q2)"),
        ));
    };
    let c = rows_of(ks.env, c, &ks.key("coefficients"), n)?;
    let rows = (1..=c.nrows()).map(|i| format!("r{i}")).collect();
    let label = "linear combination of joint variables".into();
    Ok((TaskFn::Linear(c), label, rows))
}

/// J given (and its drift).
fn given(ks: &Keys, n: usize) -> Result<(TaskFn, String, Vec<String>), InputError> {
    let spec = ks.spec;
    ks.forbid(spec.link.is_some(), "link", "a given Jacobian has no link")?;
    ks.forbid(
        spec.offset.is_some(),
        "offset",
        "a given Jacobian has no point",
    )?;
    ks.forbid(
        spec.value.is_some(),
        "value",
        "a given Jacobian has no task function",
    )?;
    let Some(jm) = &spec.jacobian else {
        return Err(ks.env.problem.key_error(
            &ks.key("jacobian"),
            "a `jacobian` task needs the matrix",
            Some("add jacobian = [[...], [...]] (m rows of n entries)"),
        ));
    };
    let j = rows_of(ks.env, jm, &ks.key("jacobian"), n)?;
    let drift = match &spec.drift {
        Some(d) => ks.numbers(d, "drift", j.nrows())?,
        None => DVector::zeros(j.nrows()),
    };
    let rows = (1..=j.nrows()).map(|i| format!("r{i}")).collect();
    Ok((TaskFn::Given(j, drift), "given Jacobian".into(), rows))
}

/// r = h(q) written by the user (velocity and acceleration levels: J̇q̇ from the
/// Hessians of h).
fn implicit(
    ks: &Keys,
    model: Option<&RobotModel>,
    n: usize,
    level: Level,
) -> Result<(TaskFn, String, Vec<String>), InputError> {
    let why = "an implicit task is a function h(q) of the joint variables";
    ks.forbid(ks.spec.link.is_some(), "link", why)?;
    ks.forbid(ks.spec.offset.is_some(), "offset", why)?;
    let Some(h) = &ks.spec.h else {
        return Err(ks.env.problem.key_error(
            &ks.key("h"),
            "an `implicit` task needs its function h(q)",
            Some("add e.g. h = \"[q1 + q2 + q3 - 1]\" (the task is h(q) = 0)"),
        ));
    };
    if level == Level::Jerk {
        return Err(ks.env.problem.error(
            &ks.key("kind"),
            ks.spec.kind.span(),
            "an implicit task is available at the velocity and acceleration levels",
            Some(
                "the jerk-level drift needs third derivatives of h: use level = \"acceleration\""
                    .into(),
            ),
        ));
    }
    let term = user_term(ks.env, &ks.key("h"), h, model, n, Some(0))?;
    let rows = (1..=term.fun.rows).map(|i| format!("h{i}")).collect();
    let label = format!("implicit task h(q) = {}", term.label);
    let f = TaskFn::Implicit(Box::new(Implicit { term, local: None }));
    Ok((f, label, rows))
}

/// `velocity`, `acceleration`, `jerk`: none above the level.
fn level_keys(ks: &Keys, level: Level) -> Result<(), InputError> {
    let spec = ks.spec;
    let level_key = level.task_key();
    let others = [
        ("velocity", &spec.velocity),
        ("acceleration", &spec.acceleration),
        ("jerk", &spec.jerk),
    ];
    for (name, v) in others {
        let allowed = match level {
            Level::Velocity => name == "velocity",
            Level::Acceleration => name != "jerk",
            Level::Jerk => true,
        };
        if let (false, Some(v)) = (allowed, v) {
            return Err(ks.env.problem.error(
                &ks.key(name),
                v.span(),
                format!("`{name}` is not used at the {} level", level.name()),
                Some(format!(
                    "give `{level_key}` (the desired task {level_key}), or set [objective] level"
                )),
            ));
        }
    }
    Ok(())
}

/// The desired derivative at the level.
fn desired(ks: &Keys, level: Level, m: usize) -> Result<DVector<f64>, InputError> {
    let level_key = level.task_key();
    let level_value = match level {
        Level::Velocity => &ks.spec.velocity,
        Level::Acceleration => &ks.spec.acceleration,
        Level::Jerk => &ks.spec.jerk,
    };
    let Some(dv) = level_value else {
        return Err(ks.env.problem.key_error(
            &ks.key(level_key),
            format!(
                "at the {} level the task needs its desired {level_key}",
                level.name()
            ),
            Some(&format!(
                "add {level_key} = [...] ({m} entr{}), zero for a task held still",
                if m == 1 { "y" } else { "ies" }
            )),
        ));
    };
    ks.numbers(dv, level_key, m)
}

/// `value` (r_d, e = r_d − r) or `error` (e itself), not both.
fn target(ks: &Keys, m: usize) -> Result<TaskTarget, InputError> {
    let spec = ks.spec;
    match (&spec.error, &spec.value) {
        (Some(e), Some(_)) => Err(ks.env.problem.error(
            &ks.key("error"),
            e.span(),
            "give either `value` (r_d) or `error` (e = r_d − r), not both",
            None,
        )),
        (Some(e), None) => Ok(TaskTarget::Error(ks.numbers(e, "error", m)?)),
        (None, Some(v)) => Ok(TaskTarget::Value(ks.numbers(v, "value", m)?)),
        (None, None) => Ok(TaskTarget::None),
    }
}

/// The square matrices of one gain (scalar, diagonal or full).
pub type Gain = Option<DMatrix<f64>>;

/// K_P, K_D, K_A, each only where its level uses it.
fn gains(ks: &Keys, level: Level, m: usize) -> Result<(Gain, Gain, Gain), InputError> {
    let spec = ks.spec;
    let gain = |g: &Option<MatOrDiag>, name: &str| -> Result<Gain, InputError> {
        match g {
            None => Ok(None),
            Some(g) => {
                let s = ks.env.square(g, &ks.key(name), m)?;
                Ok(Some(DMatrix::from_fn(m, m, |i, c| s[i][c])))
            }
        }
    };
    let kp = gain(&spec.kp, "kp")?;
    let kd = gain(&spec.kd, "kd")?;
    let ka = gain(&spec.ka, "ka")?;
    if let (Some(_), Level::Velocity) = (&spec.kd, level) {
        return Err(ks.env.problem.key_error(
            &ks.key("kd"),
            "`kd` (velocity-error gain) is not used at the velocity level",
            Some("use `kp` for the gain on the task error"),
        ));
    }
    if spec.ka.is_some() && level != Level::Jerk {
        return Err(ks.env.problem.key_error(
            &ks.key("ka"),
            "`ka` (acceleration-error gain) is used at the jerk level only",
            None,
        ));
    }
    Ok((kp, kd, ka))
}

/// A point of a link in its body frame: planar `along` or `[along, across]`, spatial
/// `[x, y, z]`; default the link's tip.
pub fn offset_point(
    env: &Env,
    m: &RobotModel,
    body: usize,
    o: &Option<NumOrVec>,
    key: &str,
) -> Result<[f64; 3], InputError> {
    let p = env.problem;
    match o {
        None => Ok(jet::link_tip(m, body)),
        Some(NumOrVec::One(x)) if m.chain == ChainKind::Planar => Ok([env.num(x, key)?, 0.0, 0.0]),
        Some(v) => {
            let dim = if m.chain == ChainKind::Planar { 2 } else { 3 };
            let xs = numbers(env, v, key, dim).map_err(|_| {
                p.error(
                    key,
                    v.span(),
                    format!("the point needs {dim} coordinates in the link frame"),
                    Some(if dim == 2 {
                        "give `along` or [along, across] [m]".into()
                    } else {
                        "give [x, y, z] [m] in the link's DH frame".into()
                    }),
                )
            })?;
            let mut out = [0.0; 3];
            out[..dim].copy_from_slice(&xs);
            Ok(out)
        }
    }
}

/// A matrix of rows with n columns: one row (a list), several rows, or (n = 1) a scalar.
fn rows_of(env: &Env, m: &MatOrDiag, key: &str, n: usize) -> Result<DMatrix<f64>, InputError> {
    let p = env.problem;
    let bad = |got: String| {
        p.error(
            key,
            m.span(),
            format!("{got}, but the robot has {n} joints"),
            Some(format!("give rows of {n} entries, one per joint")),
        )
    };
    match m {
        MatOrDiag::Scalar(x) if n == 1 => Ok(DMatrix::from_element(1, 1, env.num(x, key)?)),
        MatOrDiag::Scalar(_) => Err(bad("a single number".into())),
        MatOrDiag::Diagonal(row, _) => {
            if row.len() != n {
                return Err(bad(format!("the row has {} entries", row.len())));
            }
            let v: Result<Vec<f64>, _> = row
                .iter()
                .enumerate()
                .map(|(i, x)| env.num(x, &format!("{key}[{i}]")))
                .collect();
            Ok(DMatrix::from_row_slice(1, n, &v?))
        }
        MatOrDiag::Full(rows, _) => {
            if rows.is_empty() || rows.iter().any(|r| r.len() != n) {
                return Err(bad("a row does not have one entry per joint".into()));
            }
            let mut out = DMatrix::zeros(rows.len(), n);
            for (i, r) in rows.iter().enumerate() {
                for (c, x) in r.iter().enumerate() {
                    out[(i, c)] = env.num(x, &format!("{key}[{i}][{c}]"))?;
                }
            }
            Ok(out)
        }
    }
}

/// The objective H of `[objective.gradient]`, read and checked.
#[derive(Debug, Clone)]
pub enum GradientFn {
    /// The joint ranges [q_min, q_max] of `[objective.bounds]`.
    JointRange {
        lower: Vec<f64>,
        upper: Vec<f64>,
    },
    /// √det(J Jᵀ) of the task `task` (0-based).
    Manipulability {
        task: usize,
    },
    /// ‖p − c‖ − r of a point of body `body` (0-based).
    Obstacle {
        body: usize,
        offset: [f64; 3],
        center: Vec<f64>,
        radius: f64,
    },
    PotentialEnergy,
    /// H(q) written by the user (`H = "..."`).
    User(Box<UserTerm>),
}

impl GradientFn {
    pub fn name(&self) -> &str {
        let kind = match self {
            GradientFn::JointRange { .. } => ObjectiveKind::JointRange,
            GradientFn::Manipulability { .. } => ObjectiveKind::Manipulability,
            GradientFn::Obstacle { .. } => ObjectiveKind::Obstacle,
            GradientFn::PotentialEnergy => ObjectiveKind::PotentialEnergy,
            GradientFn::User(u) => return &u.label,
        };
        kind.name()
    }
}

/// H and the signed step (x₀ = step ∇H).
#[derive(Debug, Clone)]
pub struct GradientInput {
    pub function: GradientFn,
    pub step: f64,
}

/// The built-in objectives H of `[objective.gradient] function`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjectiveKind {
    JointRange,
    Manipulability,
    Obstacle,
    PotentialEnergy,
}

impl ObjectiveKind {
    /// The keywords of `objective.gradient.function`.
    pub const ALL: &'static [(&'static str, ObjectiveKind)] = &[
        ("manipulability", ObjectiveKind::Manipulability),
        ("joint_range", ObjectiveKind::JointRange),
        ("obstacle", ObjectiveKind::Obstacle),
        ("potential_energy", ObjectiveKind::PotentialEnergy),
    ];

    pub fn name(self) -> &'static str {
        keyword_name(Self::ALL, self)
    }
}

/// `objective.gradient.sense`: x₀ = +α∇H or −α∇H.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sense {
    Maximize,
    Minimize,
}

impl Sense {
    /// The keywords of `objective.gradient.sense` (with the short forms).
    pub const ALL: &'static [(&'static str, Sense)] = &[
        ("maximize", Sense::Maximize),
        ("minimize", Sense::Minimize),
        ("max", Sense::Maximize),
        ("min", Sense::Minimize),
    ];

    fn sign(self) -> f64 {
        match self {
            Sense::Maximize => 1.0,
            Sense::Minimize => -1.0,
        }
    }
}

/// The value of a keyword of the file.
fn keyword<K: Copy>(all: &[(&str, K)], text: &str) -> Option<K> {
    all.iter().find(|(k, _)| *k == text).map(|(_, v)| *v)
}

/// The (first) keyword of a value.
fn keyword_name<K: Copy + PartialEq>(all: &[(&'static str, K)], v: K) -> &'static str {
    all.iter().find(|(_, x)| *x == v).map_or("", |(k, _)| k)
}

/// `[objective.gradient]`: the function H with its data, and the signed step.
pub fn gradient(
    env: &Env,
    obj: &ObjectiveSection,
    g: &GradientSpec,
    model: Option<&RobotModel>,
    (ntasks, n): (usize, usize),
) -> Result<GradientInput, InputError> {
    let kind = objective_kind(env, g)?;
    let name = kind.map_or("H", ObjectiveKind::name);
    let step = gradient_step(env, g)?;
    let sign = gradient_sign(env, g, kind)?;
    gradient_unused(env, g, name)?;
    let function = match (kind, &g.h) {
        (None, Some(h)) => {
            let u = user_term(env, "objective.gradient.H", h, model, n, None)?;
            GradientFn::User(Box::new(u))
        }
        (Some(ObjectiveKind::JointRange), _) => joint_ranges(env, obj, n)?,
        (Some(ObjectiveKind::Manipulability), _) => {
            need_model(env, g, model)?;
            GradientFn::Manipulability {
                task: manipulability_task(env, g, ntasks)?,
            }
        }
        (Some(ObjectiveKind::Obstacle), _) => obstacle(env, g, need_model(env, g, model)?)?,
        (Some(ObjectiveKind::PotentialEnergy), _) => {
            need_model(env, g, model)?;
            GradientFn::PotentialEnergy
        }
        (None, None) => unreachable!("objective_kind needs function or H"),
    };
    Ok(GradientInput {
        function,
        step: sign * step,
    })
}

/// The built-in objective (`None`: the user-written `H`): exactly one of `function`
/// and `H`, and `function` a known name.
fn objective_kind(env: &Env, g: &GradientSpec) -> Result<Option<ObjectiveKind>, InputError> {
    match (&g.function, &g.h) {
        (Some(f), None) => match keyword(ObjectiveKind::ALL, f.get_ref()) {
            Some(k) => Ok(Some(k)),
            None => Err(env.problem.error(
                "objective.gradient.function",
                f.span(),
                format!("unknown objective function `{}`", f.get_ref()),
                Some(
                    "use manipulability, joint_range, obstacle or potential_energy, or \
                     write H = \"...\" (a function of q1…qn), or give the vector \
                     x₀ = α∇H as [objective] null_space (every scheme with a null-space \
                     term, the reduced gradient too, takes it)"
                        .into(),
                ),
            )),
        },
        (None, Some(_)) => Ok(None),
        (Some(f), Some(_)) => Err(env.problem.error(
            "objective.gradient.function",
            f.span(),
            "`function` and `H` both name the objective",
            Some("keep one: a built-in `function`, or your own H = \"...\"".into()),
        )),
        (None, None) => Err(env.problem.key_error(
            "objective.gradient.function",
            "[objective.gradient] needs the objective H",
            Some(
                "add function = \"manipulability\" (or joint_range, obstacle, \
                 potential_energy), or write H = \"sin(q2)^2 + sin(q3)^2\"",
            ),
        )),
    }
}

/// The step α > 0 (default 1).
fn gradient_step(env: &Env, g: &GradientSpec) -> Result<f64, InputError> {
    let Some(s) = &g.step else {
        return Ok(1.0);
    };
    let v = env.num(s, "objective.gradient.step")?;
    if v <= 0.0 {
        return Err(env.problem.error(
            "objective.gradient.step",
            s.span.clone(),
            "the step α must be > 0",
            Some("choose the direction with `sense`".into()),
        ));
    }
    Ok(v)
}

/// +1 to maximize H, −1 to minimize it; the potential energy is minimized unless told.
fn gradient_sign(
    env: &Env,
    g: &GradientSpec,
    kind: Option<ObjectiveKind>,
) -> Result<f64, InputError> {
    let Some(sense) = &g.sense else {
        if kind == Some(ObjectiveKind::PotentialEnergy) {
            return Ok(-1.0);
        }
        let what = kind.map_or("the user-written H", ObjectiveKind::name);
        return Err(env.problem.key_error(
            "objective.gradient.sense",
            format!("H = {what} needs `sense`"),
            Some("add sense = \"maximize\" (x₀ = α∇H) or \"minimize\" (x₀ = −α∇H)"),
        ));
    };
    match keyword(Sense::ALL, sense.get_ref()) {
        Some(s) => Ok(s.sign()),
        None => Err(env.problem.error(
            "objective.gradient.sense",
            sense.span(),
            format!("unknown sense `{}`", sense.get_ref()),
            Some("use \"maximize\" (x₀ = α∇H) or \"minimize\" (x₀ = −α∇H)".into()),
        )),
    }
}

/// The keys of one objective given with another.
fn gradient_unused(env: &Env, g: &GradientSpec, name: &str) -> Result<(), InputError> {
    let shown = if name == "H" {
        "the user-written H"
    } else {
        name
    };
    let unused = |present: bool, key: &str| -> Result<(), InputError> {
        if present {
            return Err(env.problem.key_error(
                &format!("objective.gradient.{key}"),
                format!("`{key}` is not used by H = {shown}"),
                None,
            ));
        }
        Ok(())
    };
    if name != "obstacle" {
        unused(g.obstacle.is_some(), "obstacle")?;
        unused(g.radius.is_some(), "radius")?;
        unused(g.link.is_some(), "link")?;
        unused(g.offset.is_some(), "offset")?;
    }
    if name != "manipulability" {
        unused(g.task.is_some(), "task")?;
    }
    Ok(())
}

fn need_model<'a>(
    env: &Env,
    g: &GradientSpec,
    model: Option<&'a RobotModel>,
) -> Result<&'a RobotModel, InputError> {
    model.ok_or_else(|| {
        env.problem.error(
            "objective.gradient.function",
            g.function.as_ref().map_or(0..0, |f| f.span()),
            format!(
                "H = {} needs a [robot] section",
                g.function.as_ref().map_or("", |f| f.get_ref())
            ),
            None,
        )
    })
}

/// The joint ranges of H = joint_range, each q_max > q_min.
fn joint_ranges(env: &Env, obj: &ObjectiveSection, n: usize) -> Result<GradientFn, InputError> {
    let p = env.problem;
    let b = obj.bounds.as_ref();
    let (Some(lo), Some(hi)) = (
        b.and_then(|b| b.q_min.as_ref()),
        b.and_then(|b| b.q_max.as_ref()),
    ) else {
        return Err(p.key_error(
            "objective.bounds.q_min",
            "H = joint_range needs the joint ranges",
            Some("add q_min = [...] and q_max = [...] to [objective.bounds]"),
        ));
    };
    let lower = env.vec(lo, "objective.bounds.q_min", Some(n))?;
    let upper = env.vec(hi, "objective.bounds.q_max", Some(n))?;
    if let Some(i) = (0..n).find(|i| upper[*i] - lower[*i] <= 0.0) {
        return Err(p.key_error(
            "objective.bounds.q_max",
            format!("joint {}: q_max must exceed q_min", i + 1),
            None,
        ));
    }
    Ok(GradientFn::JointRange { lower, upper })
}

/// The task (0-based) whose manipulability is H.
fn manipulability_task(env: &Env, g: &GradientSpec, ntasks: usize) -> Result<usize, InputError> {
    let Some(t) = &g.task else {
        return Ok(0);
    };
    let v = *t.get_ref();
    if v < 1 || v as usize > ntasks {
        return Err(env.problem.error(
            "objective.gradient.task",
            t.span(),
            format!("task {v} does not exist"),
            Some(format!("give a task from 1 to {ntasks}")),
        ));
    }
    Ok(v as usize - 1)
}

/// H = obstacle: the robot point (link, offset), the centre and the radius.
fn obstacle(env: &Env, g: &GradientSpec, m: &RobotModel) -> Result<GradientFn, InputError> {
    let Some(c) = &g.obstacle else {
        return Err(env.problem.key_error(
            "objective.gradient.obstacle",
            "H = obstacle needs the obstacle centre",
            Some("add obstacle = [x, y] (planar) or [x, y, z]"),
        ));
    };
    let dim = if m.chain == ChainKind::Planar { 2 } else { 3 };
    let center = env.vec(c, "objective.gradient.obstacle", Some(dim))?;
    let body = match &g.link {
        None => m.dof() - 1,
        Some(l) => {
            let v = *l.get_ref();
            if v < 1 || v as usize > m.dof() {
                return Err(env.problem.error(
                    "objective.gradient.link",
                    l.span(),
                    format!("link {v} does not exist"),
                    Some(format!("give a link from 1 to {}", m.dof())),
                ));
            }
            v as usize - 1
        }
    };
    let offset = offset_point(env, m, body, &g.offset, "objective.gradient.offset")?;
    let radius = match &g.radius {
        Some(r) => env.num(r, "objective.gradient.radius")?,
        None => 0.0,
    };
    Ok(GradientFn::Obstacle {
        body,
        offset,
        center,
        radius,
    })
}

/// A lower and an upper bound per joint.
pub type BoundPair = (DVector<f64>, DVector<f64>);

/// The bounds of `[objective.bounds]` that apply at the level, evaluated: the command's
/// own box (R^n when only converted bounds are given), the ranges, the velocity limits
/// and the sampling time Tc.
#[derive(Debug, Clone)]
pub struct BoundsInput {
    pub own: BoundPair,
    pub range: Option<BoundPair>,
    pub vel: Option<BoundPair>,
    pub tc: Option<f64>,
}

/// `[objective.bounds]` at the level (`None`: no bound applies), with the state (q, q̇)
/// inside the ranges and velocity limits that are used.
pub fn bounds(
    env: &Env,
    b: &BoundsSpec,
    level: Level,
    (q, qd): (&DVector<f64>, &DVector<f64>),
) -> Result<Option<BoundsInput>, InputError> {
    let n = q.len();
    let range = match (
        bound_vector(env, &b.q_min, "q_min", n)?,
        bound_vector(env, &b.q_max, "q_max", n)?,
    ) {
        (None, None) => None,
        (l, h) => Some(sides(n, l, h)),
    };
    let vel = bound_pair(env, (&b.qdot, &b.qdot_min, &b.qdot_max), "qdot", n)?;
    let acc = bound_pair(env, (&b.qddot, &b.qddot_min, &b.qddot_max), "qddot", n)?;
    let tc = sampling_time(env, b)?;
    // Bounds that the sampling time turns into bounds at the level start from R^n.
    let converted =
        tc.is_some() && (range.is_some() || (level == Level::Acceleration && vel.is_some()));
    let own = match level {
        Level::Velocity => vel.clone(),
        Level::Acceleration => acc,
        Level::Jerk => return Ok(None),
    };
    let Some(own) = own.or_else(|| converted.then(|| sides(n, None, None))) else {
        return Ok(None);
    };
    if let (Some(_), Some(r)) = (tc, &range) {
        inside(env, "position", q, r)?;
    }
    if let (Level::Acceleration, Some(v), Some(_)) = (level, &vel, tc) {
        inside(env, "velocity", qd, v)?;
    }
    Ok(Some(BoundsInput {
        own,
        range,
        vel,
        tc,
    }))
}

fn bound_vector(
    env: &Env,
    x: &Option<NumVec>,
    key: &str,
    n: usize,
) -> Result<Option<DVector<f64>>, InputError> {
    x.as_ref()
        .map(|x| {
            env.vec(x, &format!("objective.bounds.{key}"), Some(n))
                .map(DVector::from_vec)
        })
        .transpose()
}

/// Missing sides of a pair are unbounded.
fn sides(n: usize, l: Option<DVector<f64>>, h: Option<DVector<f64>>) -> BoundPair {
    (
        l.unwrap_or_else(|| DVector::from_element(n, f64::NEG_INFINITY)),
        h.unwrap_or_else(|| DVector::from_element(n, f64::INFINITY)),
    )
}

/// A symmetric bound `name` or the pair `name_min`/`name_max`.
fn bound_pair(
    env: &Env,
    (sym, lo, hi): (&Option<NumVec>, &Option<NumVec>, &Option<NumVec>),
    name: &str,
    n: usize,
) -> Result<Option<BoundPair>, InputError> {
    let p = env.problem;
    let s = bound_vector(env, sym, name, n)?;
    let l = bound_vector(env, lo, &format!("{name}_min"), n)?;
    let h = bound_vector(env, hi, &format!("{name}_max"), n)?;
    if let Some(s) = &s {
        if l.is_some() || h.is_some() {
            return Err(p.key_error(
                &format!("objective.bounds.{name}"),
                format!("give `{name}` (symmetric) or `{name}_min`/`{name}_max`, not both"),
                None,
            ));
        }
        if s.iter().any(|x| *x < 0.0) {
            return Err(p.key_error(
                &format!("objective.bounds.{name}"),
                "a symmetric bound must be ≥ 0",
                None,
            ));
        }
        return Ok(Some((-s.clone(), s.clone())));
    }
    match (l, h) {
        (None, None) => Ok(None),
        (l, h) => Ok(Some(sides(n, l, h))),
    }
}

/// The sampling time Tc > 0, when given.
fn sampling_time(env: &Env, b: &BoundsSpec) -> Result<Option<f64>, InputError> {
    let Some(t) = &b.sampling_time else {
        return Ok(None);
    };
    let x = env.num(t, "objective.bounds.sampling_time")?;
    if x <= 0.0 {
        return Err(env.problem.error(
            "objective.bounds.sampling_time",
            t.span.clone(),
            "the sampling time must be > 0",
            None,
        ));
    }
    Ok(Some(x))
}

const STATE_HINT: &str = "the state must satisfy the bounds; check [configuration] and the bounds";

/// The current position or velocity x lies within the bounds it is converted from.
fn inside(env: &Env, what: &str, x: &DVector<f64>, (lo, hi): &BoundPair) -> Result<(), InputError> {
    let Some(i) = (0..x.len()).find(|i| x[*i] < lo[*i] - 1e-12 || x[*i] > hi[*i] + 1e-12) else {
        return Ok(());
    };
    Err(env.problem.key_error(
        "objective.bounds",
        format!(
            "joint {}: the current {what} {:.6} already violates its bound [{}, {}]",
            i + 1,
            x[i],
            lo[i],
            hi[i]
        ),
        Some(STATE_HINT),
    ))
}

/// The input error of a failure that the file decides: its key, message and hint.
pub fn failure(env: &Env, level: Level, e: &RedundancyError) -> InputError {
    match e {
        RedundancyError::BoundsExcludeZero {
            joint,
            lower,
            upper,
        } => env.problem.key_error(
            "objective.bounds",
            format!(
                "joint {}: the bounds on {} at this state, [{lower:.6}, {upper:.6}], exclude \
                 zero: the state already violates a bound",
                joint + 1,
                level.symbol(),
            ),
            Some(STATE_HINT),
        ),
    }
}

/// What the state and the file tell about one scheme before it runs: its name and
/// entry, the level, the rows m of its stacked tasks and the joints n, and whether
/// the robot has masses, a null-space term x₀ is given and bounds apply.
pub struct SchemeShape<'a> {
    pub name: &'a str,
    pub key: &'a str,
    pub span: std::ops::Range<usize>,
    pub level: Level,
    pub m: usize,
    pub n: usize,
    pub has_mass: bool,
    pub has_x0: bool,
    pub has_bounds: bool,
}

/// The numbers of the file a scheme uses: W (`weighted`), μ (`damped`) and the joints
/// of J_a (`reduced_gradient`, when listed).
#[derive(Debug, Clone, Default)]
pub struct SchemeData {
    pub weight: Option<DMatrix<f64>>,
    pub damping: f64,
    pub decomposition: Option<Vec<usize>>,
}

/// Checks that a scheme has what it needs and reads its numbers.
pub fn scheme_data(
    env: &Env,
    obj: &ObjectiveSection,
    s: &SchemeShape,
    weight: Option<(&MatOrDiag, String)>,
) -> Result<SchemeData, InputError> {
    let refuse = |message: String, hint: Option<&str>| {
        Err(env
            .problem
            .error(s.key, s.span.clone(), message, hint.map(str::to_string)))
    };
    let mut data = SchemeData::default();
    match s.name {
        "weighted" => data.weight = Some(user_weight(env, s, weight)?),
        "inertia_weighted" if !s.has_mass => {
            return refuse(
                "scheme `inertia_weighted` needs the robot's masses (W = M(q))".into(),
                Some("give the links' mass and inertia in [robot]"),
            )
        }
        "damped" => data.damping = scheme_damping(env, obj, s)?,
        "null_space" if !s.has_x0 => {
            return refuse(
                format!("scheme `{}` needs a null-space term", s.name),
                Some(
                    "add [objective.gradient] (function, sense, step), null_space = [...] or \
                     null_space_damping",
                ),
            )
        }
        "extended_jacobian" if s.m != s.n => {
            return refuse(
                format!(
                    "the extended Jacobian needs {} task rows in all, the tasks give {}",
                    s.n, s.m
                ),
                Some("add or remove tasks so that J_E is square, or use `pseudoinverse`"),
            )
        }
        "reduced_gradient" => data.decomposition = reduced_gradient(env, obj, s)?,
        "sns" if s.level == Level::Jerk => {
            return refuse(
                "SNS runs at the velocity and acceleration levels".into(),
                None,
            )
        }
        _ => {}
    }
    needs_bounds(env, s)?;
    Ok(data)
}

/// `task_scaling` and `sns` need bounds at the level.
fn needs_bounds(env: &Env, s: &SchemeShape) -> Result<(), InputError> {
    if !matches!(s.name, "task_scaling" | "sns") || s.has_bounds {
        return Ok(());
    }
    let hint = match s.level {
        Level::Velocity => "add [objective.bounds] qdot = [...]",
        Level::Acceleration => "add [objective.bounds] qddot = [...] (or qdot with sampling_time)",
        Level::Jerk => "SNS runs at the velocity and acceleration levels",
    };
    Err(env.problem.error(
        s.key,
        s.span.clone(),
        format!(
            "scheme `{}` needs bounds on {} at the {} level",
            s.name,
            s.level.symbol(),
            s.level.name()
        ),
        Some(hint.into()),
    ))
}

/// The user W of a `weighted` scheme: n×n, symmetric positive definite.
fn user_weight(
    env: &Env,
    s: &SchemeShape,
    weight: Option<(&MatOrDiag, String)>,
) -> Result<DMatrix<f64>, InputError> {
    let n = s.n;
    let Some((wspec, wkey)) = weight else {
        return Err(env.problem.error(
            s.key,
            s.span.clone(),
            "scheme `weighted` needs a weight matrix",
            Some("add weight = [[...]] (n×n), a diagonal, or a scalar to [objective] or to the scheme's table".into()),
        ));
    };
    let w = env.square(wspec, &wkey, n)?;
    let w = DMatrix::from_fn(n, n, |i, k| w[i][k]);
    let ratio = spd::eigen_range(&w).map_or(0.0, |(lo, hi, _)| lo / hi);
    if !spd::is_spd(&w) || ratio <= SPD_RATIO {
        return Err(env.problem.error(
            &wkey,
            wspec.span(),
            format!("the weight matrix must be symmetric positive definite, with λ_min/λ_max above {SPD_RATIO:e}"),
            None,
        ));
    }
    Ok(w)
}

/// μ ≥ 0 of a `damped` scheme.
fn scheme_damping(env: &Env, obj: &ObjectiveSection, s: &SchemeShape) -> Result<f64, InputError> {
    damping(env, obj)?.ok_or_else(|| {
        env.problem.error(
            s.key,
            s.span.clone(),
            "scheme `damped` needs the damping μ",
            Some("add damping = 0.1 (μ, so μ² multiplies I) to [objective]".into()),
        )
    })
}

/// `[objective] damping` (μ or λ ≥ 0), when given.
fn damping(env: &Env, obj: &ObjectiveSection) -> Result<Option<f64>, InputError> {
    let Some(d) = &obj.damping else {
        return Ok(None);
    };
    let v = env.num(d, "objective.damping")?;
    if v < 0.0 {
        return Err(env.problem.error(
            "objective.damping",
            d.span.clone(),
            "damping must be ≥ 0",
            None,
        ));
    }
    Ok(Some(v))
}

/// The reduced gradient: the velocity level, an objective H or x₀, m < n, and the
/// listed joints of J_a (0-based), when `decomposition` is given.
fn reduced_gradient(
    env: &Env,
    obj: &ObjectiveSection,
    s: &SchemeShape,
) -> Result<Option<Vec<usize>>, InputError> {
    let refuse = |message: &str, hint: Option<&str>| {
        Err(env
            .problem
            .error(s.key, s.span.clone(), message, hint.map(str::to_string)))
    };
    if s.level != Level::Velocity {
        return refuse(
            "the reduced gradient is a velocity-level scheme",
            Some("set level = \"velocity\""),
        );
    }
    if obj.gradient.is_none() && obj.null_space.is_none() {
        return refuse(
            "scheme `reduced_gradient` needs an objective H, or the vector x₀ = α∇H",
            Some("add [objective.gradient] with function, sense and step, or null_space = [...]"),
        );
    }
    if s.m >= s.n {
        return refuse("the robot is not redundant for these tasks", None);
    }
    let Some(d) = &obj.decomposition else {
        return Ok(None);
    };
    let (m, n) = (s.m, s.n);
    let mut out = Vec::new();
    for x in d.get_ref() {
        if *x < 1 || *x as usize > n || out.contains(&(*x as usize - 1)) {
            return Err(env.problem.error(
                "objective.decomposition",
                d.span(),
                format!("joint {x} does not exist or is listed twice"),
                Some(format!("list {m} distinct joints from 1 to {n}")),
            ));
        }
        out.push(*x as usize - 1);
    }
    if out.len() != m {
        return Err(env.problem.error(
            "objective.decomposition",
            d.span(),
            format!("lists {} joints, the task has {m} rows", out.len()),
            Some(format!("list the {m} joints of the invertible block J_a")),
        ));
    }
    Ok(Some(out))
}

/// The objectives of `minimize`, with the letters the course uses.
pub const OBJECTIVES: &[(&str, &str)] = &[
    ("joint_acceleration", "min ½‖q̈‖²"),
    (
        "absolute_joint_acceleration",
        "min ½‖T q̈‖² (absolute joint accelerations)",
    ),
    ("inertia_weighted_acceleration", "min ½ q̈ᵀ M q̈"),
    ("torque", "min ½‖τ‖²"),
    ("weighted_acceleration", "min ½ q̈ᵀ W q̈ (user W)"),
    ("weighted_torque", "min ½ τᵀ W τ (user W)"),
];

fn hint_objectives() -> String {
    format!(
        "use one or more of: {}",
        OBJECTIVES
            .iter()
            .map(|o| o.0)
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// The `minimize` form, read and checked: the robot, the state (q, q̇), the task kind
/// and its desired p̈, the damping λ ≥ 0, the null-space terms, the user W and the
/// objectives (name, title).
pub struct LqInput {
    pub model: RobotModel,
    pub q: DVector<f64>,
    pub qd: DVector<f64>,
    /// `position` or `pose`.
    pub kind: String,
    pub pdd: DVector<f64>,
    pub lambda: f64,
    pub null_space: Option<DVector<f64>>,
    pub null_space_damping: Option<DMatrix<f64>>,
    pub user_w: Option<DMatrix<f64>>,
    pub objectives: Vec<(&'static str, &'static str)>,
}

/// Reads the `minimize` form.
pub fn minimize(
    env: &Env,
    task: &TaskSpec,
    obj: &ObjectiveSection,
    minimize: &Spanned<Vec<Name>>,
) -> Result<LqInput, InputError> {
    let p = env.problem;
    let model = robot::build(env, p.require(&p.doc.robot, "robot")?)?;
    let n = model.dof();
    let (q, qd) = lq_state(env, n)?;
    let rows = lq_rows(env, task, &model)?;
    let pdd = lq_desired(env, task, rows)?;
    let lambda = damping(env, obj)?.unwrap_or(0.0);
    let null_space = match &obj.null_space {
        Some(v) => Some(DVector::from_vec(env.vec(
            v,
            "objective.null_space",
            Some(n),
        )?)),
        None => None,
    };
    let null_space_damping = match &obj.null_space_damping {
        Some(kv) => {
            let kv = env.square(kv, "objective.null_space_damping", n)?;
            Some(DMatrix::from_fn(n, n, |i, k| kv[i][k]))
        }
        None => None,
    };
    let user_w = lq_weight(env, obj, n)?;
    let objectives = lq_objectives(env, minimize, user_w.is_some())?;
    Ok(LqInput {
        model,
        q,
        qd,
        kind: task.kind.get_ref().clone(),
        pdd,
        lambda,
        null_space,
        null_space_damping,
        user_w,
        objectives,
    })
}

/// q and q̇ of `[configuration]`; q̈ is computed, not given.
fn lq_state(env: &Env, n: usize) -> Result<(DVector<f64>, DVector<f64>), InputError> {
    let p = env.problem;
    let conf = p.require(&p.doc.configuration, "configuration")?;
    let q = DVector::from_vec(env.vec(&conf.q, "configuration.q", Some(n))?);
    let qd = match &conf.qdot {
        Some(v) => DVector::from_vec(env.vec(v, "configuration.qdot", Some(n))?),
        None => DVector::zeros(n),
    };
    if let Some(v) = &conf.qddot {
        return Err(p.error(
            "configuration.qddot",
            v.span(),
            "the redundancy solver computes q̈; it cannot be given",
            Some("remove `qddot`".into()),
        ));
    }
    Ok((q, qd))
}

/// The rows of the task: planar `position` (x, y) or `pose` (x, y, φ), spatial
/// `position` (x, y, z).
fn lq_rows(env: &Env, task: &TaskSpec, model: &RobotModel) -> Result<usize, InputError> {
    let kind = task.kind.get_ref().as_str();
    match (model.chain, TaskKind::of(task)) {
        (ChainKind::Planar, Some(TaskKind::Position)) => Ok(2),
        (ChainKind::Planar, Some(TaskKind::Pose))
        | (ChainKind::Spatial, Some(TaskKind::Position)) => Ok(3),
        _ => {
            let valid = match model.chain {
                ChainKind::Planar => "\"position\" (x, y) or \"pose\" (x, y, φ)",
                ChainKind::Spatial => "\"position\" (x, y, z)",
            };
            Err(env.problem.error(
                "task.kind",
                task.kind.span(),
                format!("unknown task kind `{kind}` for this robot"),
                Some(format!("use {valid}")),
            ))
        }
    }
}

/// The desired p̈ of the task.
fn lq_desired(env: &Env, task: &TaskSpec, m_task: usize) -> Result<DVector<f64>, InputError> {
    let p = env.problem;
    if let Some(v) = &task.velocity {
        return Err(p.error(
            "task.velocity",
            v.span(),
            "this solver works at the acceleration level",
            Some("give `acceleration` (the desired p̈)".into()),
        ));
    }
    let Some(acc) = &task.acceleration else {
        return Err(p.key_error(
            "task.acceleration",
            "the task needs the desired acceleration",
            Some("add e.g. acceleration = [1, 0] (one entry per task coordinate)"),
        ));
    };
    Ok(DVector::from_vec(numbers(
        env,
        acc,
        "task.acceleration",
        m_task,
    )?))
}

/// The user W (symmetric positive definite), when given.
fn lq_weight(
    env: &Env,
    obj: &ObjectiveSection,
    n: usize,
) -> Result<Option<DMatrix<f64>>, InputError> {
    let Some(w) = &obj.weight else {
        return Ok(None);
    };
    let w = env.square(w, "objective.weight", n)?;
    let w = DMatrix::from_fn(n, n, |i, k| w[i][k]);
    if !spd::is_spd(&w) {
        return Err(env.problem.key_error(
            "objective.weight",
            "the weight matrix must be symmetric positive definite",
            None,
        ));
    }
    Ok(Some(w))
}

/// The listed objectives (name, title); the weighted ones need W.
fn lq_objectives(
    env: &Env,
    minimize: &Spanned<Vec<Name>>,
    has_w: bool,
) -> Result<Vec<(&'static str, &'static str)>, InputError> {
    let p = env.problem;
    if minimize.get_ref().is_empty() {
        return Err(p.error(
            "objective.minimize",
            minimize.span(),
            "no objective given",
            Some(hint_objectives()),
        ));
    }
    let mut out = Vec::new();
    for (idx, name) in minimize.get_ref().iter().enumerate() {
        let Some(o) = OBJECTIVES.iter().find(|(n, _)| n == name.get_ref()) else {
            return Err(p.error(
                &format!("objective.minimize[{idx}]"),
                name.span(),
                format!("unknown objective `{}`", name.get_ref()),
                Some(hint_objectives()),
            ));
        };
        if o.0.starts_with("weighted_") && !has_w {
            return Err(p.key_error(
                "objective.weight",
                format!("objective `{}` needs a weight matrix", o.0),
                Some("add weight = [[...], ...] (n×n), a diagonal, or a scalar"),
            ));
        }
        out.push(*o);
    }
    Ok(out)
}

/// Reads `text` at `key` (its span in the file) as a function of the n joint
/// variables: a scalar (`rows = None`) or a column of any length (`Some(0)`).
pub fn user_term(
    env: &Env,
    key: &str,
    text: &Spanned<String>,
    model: Option<&RobotModel>,
    n: usize,
    rows: Option<usize>,
) -> Result<UserTerm, InputError> {
    let revolute: Vec<bool> = match model {
        Some(m) => m
            .joints
            .iter()
            .map(|j| j.kind == JointKind::Revolute)
            .collect(),
        None => vec![true; n],
    };
    let params: BTreeSet<String> = env.problem.symbols.iter().map(|s| s.name.clone()).collect();
    let symbols: HashMap<String, f64> = env.values.iter().map(|(k, v)| (k.clone(), *v)).collect();
    let space = JointSpace::at(&revolute, &params, &symbols, &vec![0.0; n]);
    let fun = UserFn::compile(text.get_ref(), &space, rows, rows.is_some())
        .map_err(|e| user_refusal(env, key, text, rows, &e))?;
    Ok(UserTerm {
        fun,
        text: text.get_ref().clone(),
        label: echo(text.get_ref()),
        key: key.to_string(),
        revolute,
        params,
        symbols,
    })
}

/// The compile error at its character in the file, with a hint on what is expected.
fn user_refusal(
    env: &Env,
    key: &str,
    text: &Spanned<String>,
    rows: Option<usize>,
    e: &UserFnError,
) -> InputError {
    let p = env.problem;
    let at = e.offset_in(&p.text, text.span(), text.get_ref());
    let hint = match (e, rows) {
        (UserFnError::Shape { .. }, None) => {
            "H is one number: e.g. \"sin(q2)^2 + sin(q3)^2\" (a vector's squared norm is x'*x)"
        }
        (UserFnError::Shape { .. }, Some(_)) => {
            "h is a column: e.g. \"[q1 + q2 - 1; cos(q3)]\" (rows separated by `;`)"
        }
        (UserFnError::Define(_), _) => {
            "write it in the [define] language over q1…qn and the declared symbols \
             (the robot's built-ins are not available here)"
        }
    };
    p.error(key, at..at + 1, e.to_string(), Some(hint.into()))
}
