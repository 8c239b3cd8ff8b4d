//! The input pass of `solver = "simulation"`: `[robot]`, `[configuration]`,
//! `[controller]` and `[simulation]` read once into a [`SimulationInput`] (the plant's
//! model, the typed law, the initial state, the integration options and the
//! controller's model mismatch). Every check of the file lives here, with its key, span and hint.

use crate::algorithms::closed_loop::{Options, MAX_STEPS};
use crate::algorithms::control::{self, position_task, TorqueLaw};
use crate::error::InputError;
use crate::model::RobotModel;
use crate::numerics::ode::Tolerances;
use crate::problem::controller::{ControllerSection, SimulationSection};
use crate::problem::{robot, Env, MatOrDiag, Num, NumOrVec, NumVec, Problem};
use nalgebra::{DMatrix, DVector};

/// The control laws of `controller.law`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TorqueLawKind {
    PdGravity,
    ComputedTorque,
    CartesianComputedTorque,
    NullSpace,
    JointDecomposition,
}

/// One law: its keyword, its title in the report and the keys it takes (besides `law`
/// and `model`).
struct LawSpec {
    name: &'static str,
    kind: TorqueLawKind,
    title: &'static str,
    keys: &'static [&'static str],
}

/// The laws, in the order the hint lists them.
const LAWS: &[LawSpec] = &[
    LawSpec {
        name: "pd_gravity",
        kind: TorqueLawKind::PdGravity,
        title: "PD with gravity compensation: τ = K_P (q_d − q) − K_D q̇ + ĝ(q)",
        keys: &["q_d", "kp", "kd"],
    },
    LawSpec {
        name: "computed_torque",
        kind: TorqueLawKind::ComputedTorque,
        title: "feedback linearization, joint PD: τ = M̂ (K_P (q_d − q) − K_D q̇) + ĉ + ĝ",
        keys: &["q_d", "kp", "kd"],
    },
    LawSpec {
        name: "cartesian_computed_torque",
        kind: TorqueLawKind::CartesianComputedTorque,
        title: "feedback linearization, Cartesian PD: a = J# (K_P e_p − K_D J q̇ − J̇q̇) − (I − J#J) K_v q̇",
        keys: &["p_d", "kp", "kd", "kv"],
    },
    LawSpec {
        name: "null_space",
        kind: TorqueLawKind::NullSpace,
        title: "feedback linearization, eq. (12): a = J# (K_P e_p − K_D J q̇ − J̇q̇) + (I − J#J)(α e_k − K_v q̇)",
        keys: &["p_d", "kp", "kd", "kv", "joint", "target", "alpha"],
    },
    LawSpec {
        name: "joint_decomposition",
        kind: TorqueLawKind::JointDecomposition,
        title: "feedback linearization, joint-space decomposition, eqs. (14)–(19)",
        keys: &["p_d", "kp", "kd", "joint", "target", "kp_joint", "kd_joint"],
    },
];

/// The shortest horizon [s]: the integrator resolves steps down to 1e-14 × max(t, 1 s).
pub const MIN_HORIZON: f64 = 1e-9;

/// A simulation, read and checked.
#[derive(Debug, Clone)]
pub struct SimulationInput {
    /// The plant.
    pub model: RobotModel,
    /// The law with its gains and set-points (joints 0-based).
    pub law: TorqueLaw,
    /// The law's title in the report.
    pub law_title: &'static str,
    /// The initial state: `[configuration]` plus `simulation.q_error`, `qdot_error`.
    pub q0: Vec<f64>,
    pub qd0: Vec<f64>,
    pub opts: Options,
    /// `controller.model.mass_scale`, one factor ≥ 0 per link.
    pub scale: Option<Vec<f64>>,
    /// The spacing of the written samples [s].
    pub output_interval: f64,
}

/// Reads the file.
pub fn read(env: &Env) -> Result<SimulationInput, InputError> {
    let p = env.problem;
    p.reject_unused(&["robot", "configuration", "controller", "simulation"])?;
    if let Some(s) = p.free_symbols().first() {
        return Err(p.key_error(
            &format!("symbols.{s}"),
            format!("a simulation needs numbers, but `{s}` has no value"),
            Some("give it one: name = { description = \"...\", value = 1 }"),
        ));
    }
    let model = robot::build(env, p.require(&p.doc.robot, "robot")?)?;
    let n = model.dof();
    let (q_nom, qd_nom) = read_configuration(env, n)?;
    let ctrl = p.require(&p.doc.controller, "controller")?;
    let sim = p.require(&p.doc.simulation, "simulation")?;
    let spec = law_spec(p, ctrl)?;
    let law = build_law(&Law { env, c: ctrl, spec }, &model, &q_nom)?;
    let opts = build_options(env, sim, n)?;
    let q0 = offset(env, &q_nom, &sim.q_error, "simulation.q_error")?;
    let qd0 = offset(env, &qd_nom, &sim.qdot_error, "simulation.qdot_error")?;
    let scale = read_mass_scale(env, ctrl, &law, n)?;
    let output_interval = match &sim.output_interval {
        Some(v) => nonneg(env, v, "simulation.output_interval")?,
        None => opts.horizon / 500.0,
    };
    Ok(SimulationInput {
        model,
        law,
        law_title: spec.title,
        q0,
        qd0,
        opts,
        scale,
        output_interval,
    })
}

/// `base + error` (or `base` without the key).
fn offset(
    env: &Env,
    base: &[f64],
    err: &Option<NumVec>,
    key: &str,
) -> Result<Vec<f64>, InputError> {
    match err {
        Some(v) => env
            .vec(v, key, Some(base.len()))
            .map(|e| base.iter().zip(e).map(|(a, b)| a + b).collect()),
        None => Ok(base.to_vec()),
    }
}

/// `[configuration]`: the nominal q and q̇ (q̈ is refused: a simulation starts from a
/// state).
fn read_configuration(env: &Env, n: usize) -> Result<(Vec<f64>, Vec<f64>), InputError> {
    let p = env.problem;
    let conf = p.require(&p.doc.configuration, "configuration")?;
    let q_nom = env.vec(&conf.q, "configuration.q", Some(n))?;
    let qd_nom = match &conf.qdot {
        Some(v) => env.vec(v, "configuration.qdot", Some(n))?,
        None => vec![0.0; n],
    };
    if let Some(v) = &conf.qddot {
        return Err(p.error(
            "configuration.qddot",
            v.span(),
            "a simulation starts from positions and velocities only",
            Some("remove `qddot`".into()),
        ));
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
) -> Result<Option<Vec<f64>>, InputError> {
    let key = "controller.model.mass_scale";
    let Some(v) = c.model.as_ref().and_then(|m| m.mass_scale.as_ref()) else {
        return Ok(None);
    };
    let s = per_joint(env, v, key, n, Lower::NonNegative)?;
    if !matches!(law, TorqueLaw::PdGravity { .. }) && s.iter().all(|x| *x == 0.0) {
        return Err(env.problem.error(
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
        ));
    }
    Ok(Some(s))
}

fn num_positive(env: &Env, v: &Num, key: &str) -> Result<f64, InputError> {
    let x = env.num(v, key)?;
    if x <= 0.0 {
        return Err(env
            .problem
            .error(key, v.span.clone(), format!("must be > 0, got {x}"), None));
    }
    Ok(x)
}

fn nonneg(env: &Env, v: &Num, key: &str) -> Result<f64, InputError> {
    let x = env.num(v, key)?;
    if x < 0.0 {
        return Err(env
            .problem
            .error(key, v.span.clone(), format!("must be ≥ 0, got {x}"), None));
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
) -> Result<Vec<f64>, InputError> {
    let xs = match v {
        NumOrVec::One(x) => vec![env.num(x, key)?; n],
        NumOrVec::Many(xs, span) => {
            if xs.len() != n {
                return Err(env.problem.error(
                    key,
                    span.clone(),
                    format!("has {} entries, expected {n}", xs.len()),
                    Some(format!("give a scalar or {n} values, one per joint")),
                ));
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
        return Err(env.problem.error(
            key,
            v.span(),
            format!(
                "every entry must be {rule}, got {} (entry {})",
                xs[i],
                i + 1
            ),
            None,
        ));
    }
    Ok(xs)
}

/// A gain matrix, symmetric positive definite (or semi-definite when `definite` is
/// false).
fn matrix(
    env: &Env,
    m: &MatOrDiag,
    key: &str,
    dim: usize,
    definite: bool,
) -> Result<DMatrix<f64>, InputError> {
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
        return Err(env.problem.error(
            key,
            m.span(),
            format!(
                "must be symmetric positive {}definite",
                if definite { "" } else { "semi-" }
            ),
            Some(format!(
                "give positive gains, e.g. a scalar or {dim} diagonal entries"
            )),
        ));
    }
    Ok(k)
}

/// `controller.law` resolved to its entry of [`LAWS`].
fn law_spec(p: &Problem, c: &ControllerSection) -> Result<&'static LawSpec, InputError> {
    let name = c.law.get_ref().as_str();
    LAWS.iter().find(|l| l.name == name).ok_or_else(|| {
        let names: Vec<&str> = LAWS.iter().map(|l| l.name).collect();
        p.error(
            "controller.law",
            c.law.span(),
            format!("unknown control law `{name}`"),
            Some(format!("use one of: {}", names.join(", "))),
        )
    })
}

/// The `[controller]` section with its law: what the builders below read.
struct Law<'a> {
    env: &'a Env<'a>,
    c: &'a ControllerSection,
    spec: &'static LawSpec,
}

impl Law<'_> {
    /// A key the law needs but the file lacks.
    fn missing(&self, k: &str, what: &str) -> InputError {
        let (name, keys) = (self.spec.name, self.spec.keys.join(", "));
        self.env.problem.key_error(
            &format!("controller.{k}"),
            format!("law `{name}` needs `{k}` ({what})"),
            Some(&format!("add it to [controller]; `{name}` takes: {keys}")),
        )
    }

    /// A required number of `[controller]`.
    fn need<'v>(&self, v: &'v Option<Num>, k: &str, what: &str) -> Result<&'v Num, InputError> {
        v.as_ref().ok_or_else(|| self.missing(k, what))
    }

    /// Rejects the keys of `[controller]` the law does not take.
    fn reject_unused(&self) -> Result<(), InputError> {
        let c = self.c;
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
        let (name, keys) = (self.spec.name, self.spec.keys);
        for (k, span) in spans {
            match span {
                Some(span) if !keys.contains(&k) => {
                    return Err(self.env.problem.error(
                        &format!("controller.{k}"),
                        span,
                        format!("law `{name}` does not use `{k}`"),
                        Some(format!("remove it; `{name}` takes: {}", keys.join(", "))),
                    ))
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// K_P and K_D, `dim`×`dim` and positive definite.
    fn gains(&self, dim: usize, shape: &str) -> Result<(DMatrix<f64>, DMatrix<f64>), InputError> {
        let gain = |m: &Option<MatOrDiag>, k: &str, what: &str| -> Result<_, InputError> {
            let m = m
                .as_ref()
                .ok_or_else(|| self.missing(k, &format!("{what}, {shape}")))?;
            matrix(self.env, m, &format!("controller.{k}"), dim, true)
        };
        Ok((
            gain(&self.c.kp, "kp", "K_P")?,
            gain(&self.c.kd, "kd", "K_D")?,
        ))
    }

    /// `joint` (1-based in the file, 0-based here) and `target`.
    fn joint_target(&self, n: usize) -> Result<(usize, f64), InputError> {
        let j = self.need(
            &self.c.joint,
            "joint",
            "the joint with its own target, 1-based",
        )?;
        let x = self.env.num(j, "controller.joint")?;
        if x.fract() != 0.0 || !(1.0..=n as f64).contains(&x) {
            return Err(self.env.problem.error(
                "controller.joint",
                j.span.clone(),
                format!("must be a joint number from 1 to {n}, got {x}"),
                None,
            ));
        }
        let t = self.need(&self.c.target, "target", "that joint's target")?;
        Ok((x as usize - 1, self.env.num(t, "controller.target")?))
    }
}

/// Builds the law, rejecting keys it does not use and naming missing ones.
fn build_law(law: &Law, model: &RobotModel, q_nom: &[f64]) -> Result<TorqueLaw, InputError> {
    law.reject_unused()?;
    let (n, m) = (model.dof(), control::task_dim(model));
    let task = law.spec.keys.contains(&"p_d");
    let (kp, kd) = if task {
        law.gains(m, &format!("{m}×{m}, on the end-effector position"))?
    } else {
        law.gains(n, &format!("{n}×{n}, on the joints"))?
    };
    if !task {
        let q_d = law.c.q_d.as_ref();
        let q_d = q_d.ok_or_else(|| law.missing("q_d", "the joint set-point"))?;
        let q_d = DVector::from_vec(law.env.vec(q_d, "controller.q_d", Some(n))?);
        return Ok(match law.spec.kind {
            TorqueLawKind::PdGravity => TorqueLaw::PdGravity { q_d, kp, kd },
            _ => TorqueLaw::ComputedTorque { q_d, kp, kd },
        });
    }
    let p_d = match &law.c.p_d {
        Some(v) => DVector::from_vec(law.env.vec(v, "controller.p_d", Some(m))?),
        None => position_task(model, q_nom, &vec![0.0; n]).p,
    };
    match law.spec.kind {
        TorqueLawKind::JointDecomposition => decomposition(law, (n, m), p_d, kp, kd),
        _ => cartesian(law, (n, m), p_d, kp, kd),
    }
}

/// `cartesian_computed_torque` and `null_space`, eq. (12).
fn cartesian(
    law: &Law,
    (n, m): (usize, usize),
    p_d: DVector<f64>,
    kp: DMatrix<f64>,
    kd: DMatrix<f64>,
) -> Result<TorqueLaw, InputError> {
    let null_space = law.spec.kind == TorqueLawKind::NullSpace;
    let kv = match &law.c.kv {
        Some(k) => matrix(law.env, k, "controller.kv", n, false)?,
        None if null_space => {
            return Err(law.missing("kv", &format!("K_v, {n}×{n} null-space damping")))
        }
        None => DMatrix::zeros(n, n),
    };
    if m > n {
        return Err(law.env.problem.key_error(
            "controller.law",
            format!("the robot has {n} joints for {m} task coordinates"),
            Some("a position task needs at least as many joints as coordinates"),
        ));
    }
    let joint = if null_space {
        let (k, t) = law.joint_target(n)?;
        let a = law.need(&law.c.alpha, "alpha", "α > 0, eq. (12)")?;
        Some((k, t, num_positive(law.env, a, "controller.alpha")?))
    } else {
        None
    };
    Ok(TorqueLaw::Cartesian {
        p_d,
        kp,
        kd,
        kv,
        joint,
    })
}

/// `joint_decomposition`, eqs. (14)–(19).
fn decomposition(
    law: &Law,
    (n, m): (usize, usize),
    p_d: DVector<f64>,
    kp: DMatrix<f64>,
    kd: DMatrix<f64>,
) -> Result<TorqueLaw, InputError> {
    if n != m + 1 {
        return Err(law.env.problem.key_error(
            "controller.law",
            format!(
                "the joint-space decomposition needs n = m + 1 joints (one driven joint, \
                 a square J_r), here n = {n} and m = {m}"
            ),
            Some("use `null_space` or `cartesian_computed_torque` instead"),
        ));
    }
    let (joint, target) = law.joint_target(n)?;
    let c = law.c;
    let kpj = law.need(&c.kp_joint, "kp_joint", "k_p of the joint PD, eq. (14)")?;
    let kdj = law.need(&c.kd_joint, "kd_joint", "k_d of the joint PD, eq. (14)")?;
    Ok(TorqueLaw::JointDecomposition {
        p_d,
        kp,
        kd,
        joint,
        target,
        kp_joint: num_positive(law.env, kpj, "controller.kp_joint")?,
        kd_joint: num_positive(law.env, kdj, "controller.kd_joint")?,
    })
}

/// `[simulation]`: horizon, step, tolerances, saturation and stop conditions.
fn build_options(env: &Env, s: &SimulationSection, n: usize) -> Result<Options, InputError> {
    let (horizon, max_step) = horizon_and_step(env, s)?;
    let rtol = match &s.rtol {
        Some(v) => num_positive(env, v, "simulation.rtol")?,
        None => 1e-9,
    };
    if !(1e-14..1.0).contains(&rtol) {
        let span = s.rtol.as_ref().map_or(0..0, |v| v.span.clone());
        return Err(env.problem.error(
            "simulation.rtol",
            span,
            format!("{rtol:e} is outside [1e-14, 1)"),
            Some("f64 cannot resolve tighter tolerances; 1e-9 is a good default".into()),
        ));
    }
    let optional = |v: &Option<Num>, key: &str, default: f64, positive: bool| match v {
        Some(v) if positive => num_positive(env, v, key),
        Some(v) => nonneg(env, v, key),
        None => Ok(default),
    };
    let atol = optional(&s.atol, "simulation.atol", 1e-12, true)?;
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
    let tolerance = optional(&s.tolerance, "simulation.tolerance", 1e-6, true)?;
    let singular = optional(
        &s.singular_threshold,
        "simulation.singular_threshold",
        1e-6,
        false,
    )?;
    Ok(Options {
        horizon,
        tol: Tolerances { rtol, atol },
        max_step,
        torque_limit,
        tolerance,
        stop_at_convergence: s.stop_at_convergence.as_ref().is_some_and(|b| *b.get_ref()),
        singular_threshold: singular,
        max_steps: MAX_STEPS,
    })
}

/// `horizon` (≥ [`MIN_HORIZON`]) and `max_step` (default horizon/500; at least
/// 1e-12 × max(horizon, 1 s), above the integrator's time resolution).
fn horizon_and_step(env: &Env, s: &SimulationSection) -> Result<(f64, f64), InputError> {
    let p = env.problem;
    let horizon = num_positive(env, &s.horizon, "simulation.horizon")?;
    if horizon < MIN_HORIZON {
        return Err(p.error(
            "simulation.horizon",
            s.horizon.span.clone(),
            format!("{horizon:e} s is shorter than {MIN_HORIZON:e} s, below the integrator's time resolution"),
            Some("give the final time in seconds, e.g. horizon = 10".into()),
        ));
    }
    let Some(v) = &s.max_step else {
        return Ok((horizon, horizon / 500.0));
    };
    let max_step = num_positive(env, v, "simulation.max_step")?;
    let least = 1e-12 * horizon.max(1.0);
    if max_step < least {
        return Err(p.error(
            "simulation.max_step",
            v.span.clone(),
            format!(
                "{max_step:e} s is below the time resolution of a run to t = {horizon:e} s \
                 (at least {least:e} s)"
            ),
            Some("remove `max_step` (default horizon/500), or give a larger one".into()),
        ));
    }
    Ok((horizon, max_step))
}
