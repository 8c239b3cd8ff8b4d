//! `solver = "simulation"`: closed-loop simulation of a torque control law on a robot,
//! `M(q) q̈ + c(q, q̇) + g(q) = τ(q, q̇)`, integrated by Dormand–Prince 5(4).
//!
//! Reads `[robot]` (the plant), `[configuration]` (the nominal initial state, which also
//! fixes the default end-effector set-point p_d = f(q)), `[controller]` (the law, its
//! gains and targets, an optional model mismatch) and `[simulation]` (horizon,
//! tolerances, saturation, initial errors, stop conditions). Reports the final state,
//! the convergence of every target, the largest end-effector deviation, the singularity
//! margin along the motion, peak torques, and the time series for `--csv`/`--plot`.
//! See: Robotics 2, 4 Feb 2021, Ex. 3.

use crate::algorithms::closed_loop::{
    simulate, Options, RobotPlant, Sample, SimError, Stop, Trajectory,
};
use crate::algorithms::control::{
    self, position_task, scaled_model, Controller, Target, TorqueLaw,
};
use crate::algorithms::trajectory::{joint_units, Quantity};
use crate::error::{ensure_finite, unsolvable};
use crate::model::{JointKind, RobotModel};
use crate::numerics::ode::Tolerances;
use crate::problem::controller::{ControllerSection, SimulationSection};
use crate::problem::{robot, Env, MatOrDiag, Num, NumOrVec};
use crate::report::finite::first_non_finite;
use crate::report::{Cell, Line, Report, Section, Series, Table, Value};
use nalgebra::{DMatrix, DVector};

/// The laws, with the keys each one takes (besides `law` and `model`).
const LAWS: &[(&str, &str, &[&str])] = &[
    (
        "pd_gravity",
        "PD with gravity compensation: τ = K_P (q_d − q) − K_D q̇ + ĝ(q)",
        &["q_d", "kp", "kd"],
    ),
    (
        "computed_torque",
        "feedback linearization, joint PD: τ = M̂ (K_P (q_d − q) − K_D q̇) + ĉ + ĝ",
        &["q_d", "kp", "kd"],
    ),
    (
        "cartesian_computed_torque",
        "feedback linearization, Cartesian PD: a = J# (K_P e_p − K_D J q̇ − J̇q̇) − (I − J#J) K_v q̇",
        &["p_d", "kp", "kd", "kv"],
    ),
    (
        "null_space",
        "feedback linearization, eq. (12): a = J# (K_P e_p − K_D J q̇ − J̇q̇) + (I − J#J)(α e_k − K_v q̇)",
        &["p_d", "kp", "kd", "kv", "joint", "target", "alpha"],
    ),
    (
        "joint_decomposition",
        "feedback linearization, joint-space decomposition, eqs. (14)–(19)",
        &["p_d", "kp", "kd", "joint", "target", "kp_joint", "kd_joint"],
    ),
];

fn law_names() -> String {
    LAWS.iter().map(|l| l.0).collect::<Vec<_>>().join(", ")
}

/// The solver entry point.
pub fn solve(env: &Env) -> anyhow::Result<Report> {
    let p = env.problem;
    p.reject_unused(&["robot", "configuration", "controller", "simulation"])?;
    if let Some(s) = p.free_symbols().first() {
        return Err(p
            .key_error(
                &format!("symbols.{s}"),
                format!("a simulation needs numbers, but `{s}` has no value"),
                Some("give it one: name = { description = \"...\", value = 1 }"),
            )
            .into());
    }
    let model = robot::build(env, p.require(&p.doc.robot, "robot")?)?;
    let n = model.dof();
    let (q_nom, qd_nom) = read_configuration(env, n)?;
    let ctrl_sec = p.require(&p.doc.controller, "controller")?;
    let sim_sec = p.require(&p.doc.simulation, "simulation")?;
    let (law, law_title) = build_law(env, ctrl_sec, &model, &q_nom)?;
    let opts = build_options(env, sim_sec, n)?;
    let add = |base: &[f64], err: &Option<crate::problem::NumVec>, key: &str| match err {
        Some(v) => env
            .vec(v, key, Some(n))
            .map(|e| base.iter().zip(e).map(|(a, b)| a + b).collect::<Vec<_>>()),
        None => Ok(base.to_vec()),
    };
    let q0 = add(&q_nom, &sim_sec.q_error, "simulation.q_error")?;
    let qd0 = add(&qd_nom, &sim_sec.qdot_error, "simulation.qdot_error")?;
    let scale = read_mass_scale(env, ctrl_sec, &law, n)?;
    let ctrl_model = match &scale {
        Some(s) => scaled_model(&model, s),
        None => model.clone(),
    };
    let mut plant = RobotPlant::new(model.clone());
    let mut controller = Controller::new(ctrl_model, law.clone());
    let traj = simulate(&mut plant, &mut controller, &q0, &qd0, &opts).map_err(sim_error)?;
    let sim_interval = match &sim_sec.output_interval {
        Some(v) => nonneg(env, v, "simulation.output_interval")?,
        None => opts.horizon / 500.0,
    };
    let report = report(Ctx {
        model: &model,
        law: &law,
        law_title,
        opts: &opts,
        traj: &traj,
        scale: scale.as_deref(),
        output_interval: sim_interval,
    });
    ensure_finite(first_non_finite(&report))?;
    Ok(report)
}

/// `[configuration]`: the nominal q and q̇ (q̈ is refused: a simulation starts from a
/// state).
fn read_configuration(env: &Env, n: usize) -> anyhow::Result<(Vec<f64>, Vec<f64>)> {
    let p = env.problem;
    let conf = p.require(&p.doc.configuration, "configuration")?;
    let q_nom = env.vec(&conf.q, "configuration.q", Some(n))?;
    let qd_nom = match &conf.qdot {
        Some(v) => env.vec(v, "configuration.qdot", Some(n))?,
        None => vec![0.0; n],
    };
    if let Some(v) = &conf.qddot {
        return Err(p
            .error(
                "configuration.qddot",
                v.span(),
                "a simulation starts from positions and velocities only",
                Some("remove `qddot`".into()),
            )
            .into());
    }
    Ok((q_nom, qd_nom))
}

/// `controller.model.mass_scale`: factors ≥ 0 on the controller's masses and inertias.
/// 0 is a controller without that link's model (with `pd_gravity`, mass_scale = 0 is a
/// plain PD, ĝ = 0); every factor 0 under a feedback-linearizing law would command
/// τ ≡ 0, which is no control law, and is refused.
fn read_mass_scale(
    env: &Env,
    c: &ControllerSection,
    law: &TorqueLaw,
    n: usize,
) -> anyhow::Result<Option<Vec<f64>>> {
    let key = "controller.model.mass_scale";
    let Some(v) = c.model.as_ref().and_then(|m| m.mass_scale.as_ref()) else {
        return Ok(None);
    };
    let s = per_joint(env, v, key, n, Lower::NonNegative)?;
    if !matches!(law, TorqueLaw::PdGravity { .. }) && s.iter().all(|x| *x == 0.0) {
        return Err(env
            .problem
            .error(
                key,
                v.span(),
                format!(
                    "with every factor 0 the controller's model has no mass: law `{}` would command \
                     τ = M̂ a + ĉ + ĝ = 0",
                    c.law.get_ref()
                ),
                Some(
                    "give some link a factor > 0; for a plain PD without a gravity model use \
                     law = \"pd_gravity\" with mass_scale = 0"
                        .into(),
                ),
            )
            .into());
    }
    Ok(Some(s))
}

/// A failed run as exit 2, with what to change.
fn sim_error(e: SimError) -> anyhow::Error {
    let hint = match e {
        SimError::SingularAtStart { .. } => {
            "start from a configuration where the law is defined (for the decomposition, \
             the end effector not aligned with the first link), or lower \
             `simulation.singular_threshold`"
        }
        SimError::MassMatrix => "give every moving body a positive mass and inertia",
        SimError::TooManySteps { .. } => {
            "shorten `simulation.horizon` (or raise `simulation.max_step`)"
        }
        SimError::CommandNotFinite { .. } => {
            "give the gains, set-points and initial errors physical magnitudes"
        }
        SimError::Ode(_) => {
            "loosen `simulation.rtol`, add a `torque_limit`, or shorten the horizon"
        }
    };
    unsolvable(e.to_string(), Some(hint.into()))
}

fn num_positive(env: &Env, v: &Num, key: &str) -> anyhow::Result<f64> {
    let x = env.num(v, key)?;
    if x <= 0.0 {
        return Err(env
            .problem
            .error(key, v.span.clone(), format!("must be > 0, got {x}"), None)
            .into());
    }
    Ok(x)
}

fn nonneg(env: &Env, v: &Num, key: &str) -> anyhow::Result<f64> {
    let x = env.num(v, key)?;
    if x < 0.0 {
        return Err(env
            .problem
            .error(key, v.span.clone(), format!("must be ≥ 0, got {x}"), None)
            .into());
    }
    Ok(x)
}

/// The lower bound every entry of a per-joint key must respect.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Lower {
    /// > 0 (a torque limit).
    Positive,
    /// ≥ 0 (a mass factor).
    NonNegative,
}

/// A scalar (repeated n times) or one value per joint, each within `lower`.
fn per_joint(
    env: &Env,
    v: &NumOrVec,
    key: &str,
    n: usize,
    lower: Lower,
) -> anyhow::Result<Vec<f64>> {
    let xs = match v {
        NumOrVec::One(x) => vec![env.num(x, key)?; n],
        NumOrVec::Many(xs, span) => {
            if xs.len() != n {
                return Err(env
                    .problem
                    .error(
                        key,
                        span.clone(),
                        format!("has {} entries, expected {n}", xs.len()),
                        Some(format!("give a scalar or {n} values, one per joint")),
                    )
                    .into());
            }
            xs.iter()
                .enumerate()
                .map(|(i, x)| env.num(x, &format!("{key}[{i}]")))
                .collect::<Result<_, _>>()?
        }
    };
    let (bad, rule) = match lower {
        Lower::Positive => (xs.iter().position(|x| *x <= 0.0), "> 0"),
        Lower::NonNegative => (xs.iter().position(|x| *x < 0.0), "≥ 0"),
    };
    if let Some(i) = bad {
        return Err(env
            .problem
            .error(
                key,
                v.span(),
                format!(
                    "every entry must be {rule}, got {} (entry {})",
                    xs[i],
                    i + 1
                ),
                None,
            )
            .into());
    }
    Ok(xs)
}

fn matrix(
    env: &Env,
    m: &MatOrDiag,
    key: &str,
    dim: usize,
    definite: bool,
) -> anyhow::Result<DMatrix<f64>> {
    let rows = env.square(m, key, dim)?;
    let k = DMatrix::from_fn(dim, dim, |i, j| rows[i][j]);
    let sym = (&k - k.transpose()).abs().max() <= 1e-12 * k.abs().max().max(1.0);
    let ok = sym
        && if definite {
            k.clone().cholesky().is_some()
        } else {
            k.clone()
                .symmetric_eigenvalues()
                .iter()
                .all(|e| *e >= -1e-12)
        };
    if !ok {
        return Err(env
            .problem
            .error(
                key,
                m.span(),
                format!(
                    "must be symmetric positive {}definite",
                    if definite { "" } else { "semi-" }
                ),
                Some(format!(
                    "give positive gains, e.g. a scalar or {dim} diagonal entries"
                )),
            )
            .into());
    }
    Ok(k)
}

/// Builds the law, rejecting keys it does not use and naming missing ones.
fn build_law(
    env: &Env,
    c: &ControllerSection,
    model: &RobotModel,
    q_nom: &[f64],
) -> anyhow::Result<(TorqueLaw, &'static str)> {
    let p = env.problem;
    let name = c.law.get_ref().as_str();
    let Some(&(_, title, keys)) = LAWS.iter().find(|l| l.0 == name) else {
        return Err(p
            .error(
                "controller.law",
                c.law.span(),
                format!("unknown control law `{name}`"),
                Some(format!("use one of: {}", law_names())),
            )
            .into());
    };
    let spans: [(&str, Option<std::ops::Range<usize>>); 10] = [
        ("q_d", c.q_d.as_ref().map(|v| v.span())),
        ("p_d", c.p_d.as_ref().map(|v| v.span())),
        ("kp", c.kp.as_ref().map(MatOrDiag::span)),
        ("kd", c.kd.as_ref().map(MatOrDiag::span)),
        ("kv", c.kv.as_ref().map(MatOrDiag::span)),
        ("joint", c.joint.as_ref().map(|v| v.span.clone())),
        ("target", c.target.as_ref().map(|v| v.span.clone())),
        ("kp_joint", c.kp_joint.as_ref().map(|v| v.span.clone())),
        ("kd_joint", c.kd_joint.as_ref().map(|v| v.span.clone())),
        ("alpha", c.alpha.as_ref().map(|v| v.span.clone())),
    ];
    for (k, span) in &spans {
        if let Some(span) = span {
            if !keys.contains(k) {
                return Err(p
                    .error(
                        &format!("controller.{k}"),
                        span.clone(),
                        format!("law `{name}` does not use `{k}`"),
                        Some(format!("remove it; `{name}` takes: {}", keys.join(", "))),
                    )
                    .into());
            }
        }
    }
    let n = model.dof();
    let m = control::task_dim(model);
    let missing = |k: &str, what: &str| -> anyhow::Error {
        p.key_error(
            &format!("controller.{k}"),
            format!("law `{name}` needs `{k}` ({what})"),
            Some(&format!(
                "add it to [controller]; `{name}` takes: {}",
                keys.join(", ")
            )),
        )
        .into()
    };
    let task_law = keys.contains(&"p_d");
    let dim = if task_law { m } else { n };
    let shape = if task_law {
        format!("{m}×{m}, on the end-effector position")
    } else {
        format!("{n}×{n}, on the joints")
    };
    let kp = matrix(
        env,
        c.kp.as_ref()
            .ok_or_else(|| missing("kp", &format!("K_P, {shape}")))?,
        "controller.kp",
        dim,
        true,
    )?;
    let kd = matrix(
        env,
        c.kd.as_ref()
            .ok_or_else(|| missing("kd", &format!("K_D, {shape}")))?,
        "controller.kd",
        dim,
        true,
    )?;
    if !task_law {
        let q_d = env.vec(
            c.q_d
                .as_ref()
                .ok_or_else(|| missing("q_d", "the joint set-point"))?,
            "controller.q_d",
            Some(n),
        )?;
        let q_d = DVector::from_vec(q_d);
        let law = if name == "pd_gravity" {
            TorqueLaw::PdGravity { q_d, kp, kd }
        } else {
            TorqueLaw::ComputedTorque { q_d, kp, kd }
        };
        return Ok((law, title));
    }
    let p_d = match &c.p_d {
        Some(v) => DVector::from_vec(env.vec(v, "controller.p_d", Some(m))?),
        None => position_task(model, q_nom, &vec![0.0; n]).p,
    };
    let joint = || -> anyhow::Result<(usize, f64)> {
        let j = c
            .joint
            .as_ref()
            .ok_or_else(|| missing("joint", "the joint with its own target, 1-based"))?;
        let x = env.num(j, "controller.joint")?;
        if x.fract() != 0.0 || !(1.0..=n as f64).contains(&x) {
            return Err(p
                .error(
                    "controller.joint",
                    j.span.clone(),
                    format!("must be a joint number from 1 to {n}, got {x}"),
                    None,
                )
                .into());
        }
        let t = c
            .target
            .as_ref()
            .ok_or_else(|| missing("target", "that joint's target"))?;
        Ok((x as usize - 1, env.num(t, "controller.target")?))
    };
    let law = match name {
        "cartesian_computed_torque" | "null_space" => {
            let kv = match &c.kv {
                Some(k) => matrix(env, k, "controller.kv", n, false)?,
                None if name == "null_space" => {
                    return Err(missing("kv", &format!("K_v, {n}×{n} null-space damping")))
                }
                None => DMatrix::zeros(n, n),
            };
            if m > n {
                return Err(p
                    .key_error(
                        "controller.law",
                        format!("the robot has {n} joints for {m} task coordinates"),
                        Some("a position task needs at least as many joints as coordinates"),
                    )
                    .into());
            }
            let joint = if name == "null_space" {
                let (k, t) = joint()?;
                let a = c
                    .alpha
                    .as_ref()
                    .ok_or_else(|| missing("alpha", "α > 0, eq. (12)"))?;
                Some((k, t, num_positive(env, a, "controller.alpha")?))
            } else {
                None
            };
            TorqueLaw::Cartesian {
                p_d,
                kp,
                kd,
                kv,
                joint,
            }
        }
        _ => {
            if n != m + 1 {
                return Err(p
                    .key_error(
                        "controller.law",
                        format!(
                        "the joint-space decomposition needs n = m + 1 joints (one driven joint, \
                         a square J_r), here n = {n} and m = {m}"
                    ),
                        Some("use `null_space` or `cartesian_computed_torque` instead"),
                    )
                    .into());
            }
            let (k, target) = joint()?;
            let kpj = c
                .kp_joint
                .as_ref()
                .ok_or_else(|| missing("kp_joint", "k_p of the joint PD, eq. (14)"))?;
            let kdj = c
                .kd_joint
                .as_ref()
                .ok_or_else(|| missing("kd_joint", "k_d of the joint PD, eq. (14)"))?;
            TorqueLaw::JointDecomposition {
                p_d,
                kp,
                kd,
                joint: k,
                target,
                kp_joint: num_positive(env, kpj, "controller.kp_joint")?,
                kd_joint: num_positive(env, kdj, "controller.kd_joint")?,
            }
        }
    };
    Ok((law, title))
}

fn build_options(env: &Env, s: &SimulationSection, n: usize) -> anyhow::Result<Options> {
    let p = env.problem;
    let (horizon, max_step) = horizon_and_step(env, s)?;
    let rtol = match &s.rtol {
        Some(v) => num_positive(env, v, "simulation.rtol")?,
        None => 1e-9,
    };
    if !(1e-14..1.0).contains(&rtol) {
        let span = s.rtol.as_ref().map_or(0..0, |v| v.span.clone());
        return Err(p
            .error(
                "simulation.rtol",
                span,
                format!("{rtol:e} is outside [1e-14, 1)"),
                Some("f64 cannot resolve tighter tolerances; 1e-9 is a good default".into()),
            )
            .into());
    }
    let atol = match &s.atol {
        Some(v) => num_positive(env, v, "simulation.atol")?,
        None => 1e-12,
    };
    let torque_limit = match &s.torque_limit {
        Some(v) => Some(per_joint(
            env,
            v,
            "simulation.torque_limit",
            n,
            Lower::Positive,
        )?),
        None => None,
    };
    let tolerance = match &s.tolerance {
        Some(v) => num_positive(env, v, "simulation.tolerance")?,
        None => 1e-6,
    };
    let singular_threshold = match &s.singular_threshold {
        Some(v) => nonneg(env, v, "simulation.singular_threshold")?,
        None => 1e-6,
    };
    Ok(Options {
        horizon,
        tol: Tolerances { rtol, atol },
        max_step,
        torque_limit,
        tolerance,
        stop_at_convergence: s.stop_at_convergence.as_ref().is_some_and(|b| *b.get_ref()),
        singular_threshold,
        max_steps: crate::algorithms::closed_loop::MAX_STEPS,
    })
}

/// The shortest horizon [s]: the integrator resolves steps down to 1e-14 × max(t, 1 s).
pub const MIN_HORIZON: f64 = 1e-9;

/// `horizon` (≥ [`MIN_HORIZON`]) and `max_step` (default horizon/500; at least
/// 1e-12 × max(horizon, 1 s), above the integrator's time resolution).
fn horizon_and_step(env: &Env, s: &SimulationSection) -> anyhow::Result<(f64, f64)> {
    let p = env.problem;
    let horizon = num_positive(env, &s.horizon, "simulation.horizon")?;
    if horizon < MIN_HORIZON {
        return Err(p
            .error(
                "simulation.horizon",
                s.horizon.span.clone(),
                format!("{horizon:e} s is shorter than {MIN_HORIZON:e} s, below the integrator's time resolution"),
                Some("give the final time in seconds, e.g. horizon = 10".into()),
            )
            .into());
    }
    let Some(v) = &s.max_step else {
        return Ok((horizon, horizon / 500.0));
    };
    let max_step = num_positive(env, v, "simulation.max_step")?;
    let least = 1e-12 * horizon.max(1.0);
    if max_step < least {
        return Err(p
            .error(
                "simulation.max_step",
                v.span.clone(),
                format!(
                    "{max_step:e} s is below the time resolution of a run to t = {horizon:e} s \
                     (at least {least:e} s)"
                ),
                Some("remove `max_step` (default horizon/500), or give a larger one".into()),
            )
            .into());
    }
    Ok((horizon, max_step))
}

struct Ctx<'a> {
    model: &'a RobotModel,
    law: &'a TorqueLaw,
    law_title: &'static str,
    opts: &'a Options,
    traj: &'a Trajectory,
    scale: Option<&'a [f64]>,
    output_interval: f64,
}

fn norm(e: &[f64], idx: &[usize]) -> f64 {
    idx.iter().map(|&i| e[i] * e[i]).sum::<f64>().sqrt()
}

/// The largest value of `f` over the samples, and when.
fn arg_max(
    traj: &Trajectory,
    f: impl Fn(&crate::algorithms::closed_loop::Sample) -> f64,
) -> (f64, f64) {
    traj.samples
        .iter()
        .map(|s| (f(s), s.t))
        .fold(
            (f64::NEG_INFINITY, 0.0),
            |a, b| if b.0 > a.0 { b } else { a },
        )
}

/// Units of the simulation's quantities for this robot and law.
struct Units {
    q: String,
    qd: String,
    tau: String,
    /// |det J_r| (decomposition): m per revolute column of J_r.
    det: Option<String>,
    /// σ_min(J): m when every joint is revolute, none when every joint is prismatic,
    /// no single unit otherwise.
    sigma: Option<String>,
    /// ‖q̇‖: a unit only when every joint has the same kind.
    qd_norm: Option<String>,
    /// The law's regulated errors, in order (task coordinates in m, then the joint).
    errors: Vec<&'static str>,
}

impl Units {
    fn new(model: &RobotModel, law: &TorqueLaw) -> Self {
        let kinds: Vec<JointKind> = model.joints.iter().map(|j| j.kind).collect();
        let same = kinds.iter().all(|k| *k == kinds[0]);
        let revolute = |idx: &mut dyn Iterator<Item = usize>| {
            idx.filter(|&i| kinds[i] == JointKind::Revolute).count()
        };
        let power = |r: usize| match r {
            0 => None,
            1 => Some("m".to_string()),
            2 => Some("m²".to_string()),
            3 => Some("m³".to_string()),
            r => Some(format!("m^{r}")),
        };
        let det = match law {
            TorqueLaw::JointDecomposition { joint, .. } => {
                power(revolute(&mut (0..kinds.len()).filter(|i| i != joint)))
            }
            _ => None,
        };
        let sigma = match revolute(&mut (0..kinds.len())) {
            r if r == kinds.len() => Some("m".to_string()),
            _ => None,
        };
        let errors = if law.has_task() {
            let mut e = vec!["m"; control::task_dim(model)];
            if let Some((k, _)) = law.joint_target() {
                e.push(Quantity::Position.unit(kinds[k]));
            }
            e
        } else {
            kinds.iter().map(|k| Quantity::Position.unit(*k)).collect()
        };
        Units {
            q: joint_units(model, Quantity::Position),
            qd: joint_units(model, Quantity::Velocity),
            tau: joint_units(model, Quantity::Torque),
            det,
            sigma,
            qd_norm: same.then(|| Quantity::Velocity.unit(kinds[0]).to_string()),
            errors,
        }
    }

    /// The unit of the error of `target` (its first index).
    fn error(&self, target: &Target) -> &'static str {
        self.errors[target.indices[0]]
    }
}

/// Pushes `value` with `unit` when there is one.
fn push_with(sec: &mut Section, key: &str, label: &str, value: Value, unit: Option<&str>) {
    let item = sec.push(key, label, value);
    if let Some(u) = unit {
        item.unit(u);
    }
}

fn report(c: Ctx) -> Report {
    let u = Units::new(c.model, c.law);
    let mut r = Report::default();
    r.sections.push(setup_section(&c, &u));
    r.sections.push(final_section(&c, &u));
    r.sections.push(convergence_section(&c, &u));
    if c.law.has_task() {
        r.sections.extend(task_sections(&c, &u));
    }
    r.sections.push(torques_section(&c, &u));
    r.sections.push(integration_section(&c));
    r.series = series(&c, &u);
    let last = c
        .traj
        .samples
        .last()
        .expect("the initial sample is recorded");
    let tol = c.opts.tolerance;
    r.notes.push(format!(
        "plant: M(q) q̈ + c(q,q̇) + g(q) = τ, integrated from t = 0 to {} s; monitors evaluated at every accepted step.",
        last.t
    ));
    if c.law.has_task() {
        r.notes.push("end-effector PD term −(K_D J + J̇) q̇ as in eq. (18); eqs. (19)–(20) of the official text print −(K_D J − J̇) q̇, a typo.".into());
    }
    match c.traj.stop {
        Stop::Singularity => r.notes.push(format!(
            "stopped at t = {} s: the singularity measure fell below {:e}",
            last.t, c.opts.singular_threshold
        )),
        Stop::Convergence => r.notes.push(format!(
            "stopped at t = {} s: every target within {tol:e}",
            last.t
        )),
        Stop::Horizon => {}
    }
    r
}

/// `setup`: the law, the initial state, the set-point and the controller's model.
fn setup_section(c: &Ctx, u: &Units) -> Section {
    let first = &c.traj.samples[0];
    let mut setup = Section::new("setup", "Control law and initial state");
    setup.push("law", "law", Value::Text(c.law_title.into()));
    setup
        .push("q0", "q(0)", Value::Vector(first.q.clone()))
        .unit(&u.q);
    setup
        .push("qdot0", "q̇(0)", Value::Vector(first.qd.clone()))
        .unit(&u.qd);
    if let TorqueLaw::Cartesian { p_d, .. } | TorqueLaw::JointDecomposition { p_d, .. } = c.law {
        setup
            .push(
                "p_d",
                "p_d (P_in)",
                Value::Vector(p_d.iter().copied().collect()),
            )
            .unit("m");
        if let Some(p0) = &first.p {
            setup
                .push("p0", "p(0) = f(q(0))", Value::Vector(p0.clone()))
                .unit("m");
        }
    }
    if let Some((k, t)) = c.law.joint_target() {
        let unit = Quantity::Position.unit(c.model.joints[k].kind);
        setup
            .push("joint_target", &format!("q{},d", k + 1), Value::Scalar(t))
            .unit(unit);
    }
    if let Some(d) = first.det {
        let label = "|det J12(q(0))|";
        push_with(
            &mut setup,
            "abs_det_J12",
            label,
            Value::Scalar(d),
            u.det.as_deref(),
        );
    }
    if let Some(s) = first.sigma {
        let label = "σ_min(J(q(0)))";
        push_with(
            &mut setup,
            "sigma_min_J",
            label,
            Value::Scalar(s),
            u.sigma.as_deref(),
        );
    }
    if let Some(s) = c.scale {
        push_mass_scale(&mut setup, s, c.law);
    }
    setup
}

/// The controller model's mass factors: one scalar when uniform (so that 1e-12 prints as
/// 1.00e-12, not 0.0000), else one per link; the note gives every factor exactly.
fn push_mass_scale(setup: &mut Section, s: &[f64], law: &TorqueLaw) {
    let label = "controller model: mass and inertia ×";
    let uniform = s.iter().all(|x| *x == s[0]);
    let value = if uniform {
        Value::Scalar(s[0])
    } else {
        Value::Vector(s.to_vec())
    };
    setup.push("mass_scale", label, value);
    let factors: Vec<String> = s.iter().map(|x| format!("{x:?}")).collect();
    setup.notes.push(format!(
        "model mismatch: the controller's M̂, ĉ, ĝ use the masses and inertias of the links × ({})",
        factors.join(", ")
    ));
    if matches!(law, TorqueLaw::PdGravity { .. }) && s.iter().all(|x| *x == 0.0) {
        setup.notes.push(
            "mass_scale = 0: no gravity model, ĝ = 0: a plain PD, τ = K_P (q_d − q) − K_D q̇".into(),
        );
    }
}

/// `final`: the state and torque where the run stopped.
fn final_section(c: &Ctx, u: &Units) -> Section {
    let last = c
        .traj
        .samples
        .last()
        .expect("the initial sample is recorded");
    let mut fin = Section::new("final", "Final state");
    fin.push("t", "t_final", Value::Scalar(last.t)).unit("s");
    fin.push("stop", "stopped by", Value::Text(c.traj.stop.name().into()));
    fin.push("q", "q(t_final)", Value::Vector(last.q.clone()))
        .unit(&u.q);
    fin.push("qdot", "q̇(t_final)", Value::Vector(last.qd.clone()))
        .unit(&u.qd);
    if let Some(p) = &last.p {
        fin.push("p", "p(t_final)", Value::Vector(p.clone()))
            .unit("m");
    }
    fin.push("tau", "τ(t_final)", Value::Vector(last.tau.clone()))
        .unit(&u.tau);
    fin
}

/// `convergence`: per target, its final error and the time after which it stays
/// within the tolerance; the table of initial, final and largest errors.
fn convergence_section(c: &Ctx, u: &Units) -> Section {
    let n = c.model.dof();
    let m = control::task_dim(c.model);
    let last = c.traj.samples.last().expect("recorded");
    let tol = c.opts.tolerance;
    let mut conv = Section::new("convergence", "Convergence of the targets");
    let mut table = Table {
        id: "targets".into(),
        title: format!("time to within {tol:e} (after which the error stays below it)"),
        columns: [
            "quantity",
            "initial error",
            "final error",
            "largest error",
            "at t [s]",
            "within tol at t [s]",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let mut all = true;
    for target in c.law.targets(n, m) {
        all &= push_target(&mut conv, &mut table, c, u, &target);
    }
    let qd_norm = last.qd.iter().map(|v| v * v).sum::<f64>().sqrt();
    let label = "‖q̇(t_final)‖";
    push_with(
        &mut conv,
        "qdot_norm",
        label,
        Value::Scalar(qd_norm),
        u.qd_norm.as_deref(),
    );
    conv.push(
        "converged",
        &format!("every target within {tol:e}"),
        Value::Bool(all),
    );
    conv.tables.push(table);
    conv
}

/// One target's final error, the time it stays within the tolerance, and its table row;
/// whether it was reached.
fn push_target(conv: &mut Section, table: &mut Table, c: &Ctx, u: &Units, target: &Target) -> bool {
    let samples = &c.traj.samples;
    let (first, last) = (&samples[0], samples.last().expect("recorded"));
    let tol = c.opts.tolerance;
    let e = |s: &crate::algorithms::closed_loop::Sample| norm(&s.error, &target.indices);
    let (peak, peak_t) = arg_max(c.traj, e);
    let last_out = samples.iter().rposition(|s| e(s) >= tol);
    let within = match last_out {
        None => Some(0.0),
        Some(i) if i + 1 < samples.len() => Some(samples[i + 1].t),
        Some(_) => None,
    };
    let label = if target.key == "p" {
        "‖p_d − p‖".to_string()
    } else {
        format!("|{0},d − {0}|", target.key)
    };
    conv.push(
        &format!("{}_error", target.key),
        &format!("{label} at t_final"),
        Value::Scalar(e(last)),
    )
    .unit(u.error(target));
    let key = format!("{}_time", target.key);
    match within {
        Some(t) => conv
            .push(&key, &format!("{label} < tol from t"), Value::Scalar(t))
            .unit("s"),
        None => conv.push(
            &key,
            &format!("{label} < tol"),
            Value::Text("not reached".into()),
        ),
    };
    table.rows.push(vec![
        Cell::Text(label),
        Cell::Num(e(first)),
        Cell::Num(e(last)),
        Cell::Num(peak),
        Cell::Num(peak_t),
        within.map_or(Cell::Text("not reached".into()), Cell::Num),
    ]);
    within.is_some()
}

/// `task` (the largest end-effector deviation) and `singularity` (the margin along the
/// motion), for the task laws.
fn task_sections(c: &Ctx, u: &Units) -> [Section; 2] {
    let m = control::task_dim(c.model);
    let mut task = Section::new("task", "End-effector deviation from p_d");
    let (dev, dev_t) = arg_max(c.traj, |s| norm(&s.error, &(0..m).collect::<Vec<_>>()));
    task.push("max_deviation", "max ‖p − p_d‖", Value::Scalar(dev))
        .unit("m");
    task.push("max_deviation_time", "at t", Value::Scalar(dev_t))
        .unit("s");
    let mut sing = Section::new("singularity", "Singularity margin along the motion");
    let mut push_min =
        |key: &str, label: &str, f: &dyn Fn(&Sample) -> Option<f64>, unit: Option<&str>| {
            let (neg, t) = arg_max(c.traj, |s| -f(s).unwrap_or(f64::INFINITY));
            push_with(&mut sing, key, label, Value::Scalar(-neg), unit);
            sing.push(&format!("{key}_time"), "at t", Value::Scalar(t))
                .unit("s");
        };
    if c.traj.samples[0].det.is_some() {
        push_min(
            "min_abs_det_J12",
            "min |det J12|",
            &|s| s.det,
            u.det.as_deref(),
        );
    }
    push_min(
        "min_sigma_J",
        "min σ_min(J)",
        &|s| s.sigma,
        u.sigma.as_deref(),
    );
    sing.push(
        "threshold",
        "stop threshold",
        Value::Scalar(c.opts.singular_threshold),
    );
    sing.push(
        "met",
        "singularity met",
        Value::Bool(c.traj.stop == Stop::Singularity),
    );
    [task, sing]
}

/// `torques`: the peak |τ_i| and when, the limit and whether it was reached.
fn torques_section(c: &Ctx, u: &Units) -> Section {
    let n = c.model.dof();
    let samples = &c.traj.samples;
    let mut torq = Section::new("torques", "Torques");
    let mut peak = vec![0.0; n];
    let mut peak_t = vec![0.0; n];
    for s in samples {
        for i in 0..n {
            if s.tau[i].abs() > peak[i] {
                peak[i] = s.tau[i].abs();
                peak_t[i] = s.t;
            }
        }
    }
    torq.push("peak", "max |τ_i|", Value::Vector(peak))
        .unit(&u.tau);
    torq.push("peak_time", "at t", Value::Vector(peak_t))
        .unit("s");
    if let Some(l) = &c.opts.torque_limit {
        torq.push("limit", "τ_max", Value::Vector(l.clone()))
            .unit(&u.tau);
        torq.push(
            "saturated",
            "saturation reached",
            Value::Bool(samples.iter().any(|s| s.saturated)),
        );
    }
    torq
}

/// `integration`: the integrator's tolerances and counters.
fn integration_section(c: &Ctx) -> Section {
    let st = c.traj.stats;
    let mut integ = Section::new("integration", "Integration (Dormand–Prince 5(4))");
    integ.push("rtol", "relative tolerance", Value::Scalar(c.opts.tol.rtol));
    integ.push("atol", "absolute tolerance", Value::Scalar(c.opts.tol.atol));
    integ.push("steps", "accepted steps", Value::Int(st.accepted as i64));
    integ.push("rejected", "rejected steps", Value::Int(st.rejected as i64));
    integ.push(
        "evaluations",
        "evaluations of the dynamics",
        Value::Int(st.evaluations as i64),
    );
    integ
}

/// The time series for `--plot` and `--csv`, sampled every `output_interval` seconds
/// (plus the last step).
fn series(c: &Ctx, u: &Units) -> Vec<Series> {
    let n = c.model.dof();
    let samples = &c.traj.samples;
    let mut keep = Vec::new();
    let mut next = 0.0;
    for (i, s) in samples.iter().enumerate() {
        if s.t >= next || i + 1 == samples.len() {
            keep.push(s);
            next = s.t + c.output_interval * (1.0 - 1e-9);
        }
    }
    let x: Vec<f64> = keep.iter().map(|s| s.t).collect();
    let lines =
        |label: &dyn Fn(usize) -> String,
         k: usize,
         f: &dyn Fn(&crate::algorithms::closed_loop::Sample, usize) -> f64| {
            (0..k)
                .map(|i| Line {
                    label: label(i),
                    y: keep.iter().map(|s| f(s, i)).collect(),
                })
                .collect::<Vec<_>>()
        };
    let mk = |id: &str, title: &str, y_label: String, lines: Vec<Line>, bounds: Vec<f64>| Series {
        id: id.into(),
        title: title.into(),
        x_label: "t [s]".into(),
        y_label,
        x: x.clone(),
        lines,
        bounds,
    };
    let mut out = vec![
        mk(
            "q",
            "joint positions",
            format!("q [{}]", u.q),
            lines(&|i| format!("q{}", i + 1), n, &|s, i| s.q[i]),
            vec![],
        ),
        mk(
            "qdot",
            "joint velocities",
            format!("q̇ [{}]", u.qd),
            lines(&|i| format!("qdot{}", i + 1), n, &|s, i| s.qd[i]),
            vec![],
        ),
    ];
    let bounds = match &c.opts.torque_limit {
        Some(l) if l.iter().all(|x| *x == l[0]) => vec![l[0], -l[0]],
        _ => vec![],
    };
    out.push(mk(
        "tau",
        "joint torques",
        format!("τ [{}]", u.tau),
        lines(&|i| format!("tau{}", i + 1), n, &|s, i| s.tau[i]),
        bounds,
    ));
    out.extend(error_series(c, u, &keep));
    out
}

/// The regulated errors over time and, for the decomposition, |det J12|.
fn error_series(
    c: &Ctx,
    u: &Units,
    keep: &[&crate::algorithms::closed_loop::Sample],
) -> Vec<Series> {
    let n = c.model.dof();
    let x: Vec<f64> = keep.iter().map(|s| s.t).collect();
    let mk = |id: &str, title: &str, y_label: String, lines: Vec<Line>| Series {
        id: id.into(),
        title: title.into(),
        x_label: "t [s]".into(),
        y_label,
        x: x.clone(),
        lines,
        bounds: Vec::new(),
    };
    let mut out = Vec::new();
    let m = control::task_dim(c.model);
    let labels: Vec<String> = if c.law.has_task() {
        let mut l: Vec<String> = ["e_x", "e_y", "e_z"][..m]
            .iter()
            .map(|s| s.to_string())
            .collect();
        if let Some((k, _)) = c.law.joint_target() {
            l.push(format!("e_q{}", k + 1));
        }
        l
    } else {
        (1..=n).map(|i| format!("e_q{i}")).collect()
    };
    let mut error_units = u.errors.clone();
    error_units.dedup();
    let lines = labels
        .iter()
        .enumerate()
        .map(|(i, l)| Line {
            label: l.clone(),
            y: keep.iter().map(|s| s.error[i]).collect(),
        })
        .collect();
    out.push(mk(
        "error",
        "task error (target − actual)",
        format!("error [{}]", error_units.join(", ")),
        lines,
    ));
    if c.traj.samples[0].det.is_some() {
        out.push(mk(
            "singularity",
            "singularity margin",
            u.det
                .as_ref()
                .map_or("|det J12|".into(), |d| format!("|det J12| [{d}]")),
            vec![Line {
                label: "|det J12|".into(),
                y: keep.iter().filter_map(|s| s.det).collect(),
            }],
        ));
    }
    out
}
