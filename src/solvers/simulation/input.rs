//! The input pass of `solver = "simulation"`: `[robot]`, `[configuration]`,
//! `[controller]` and `[simulation]` read once into a [`SimulationInput`] (the plant's
//! model, the typed law, the initial state, the integration options and the
//! controller's model mismatch). Every check of the file lives here, with its key, span and hint.

use crate::algorithms::closed_loop::{Disturbance, External, Options, MAX_STEPS};
use crate::algorithms::control::{self, position_task, Target, TorqueLaw};
use crate::algorithms::trajectory::Shape;
use crate::define::robot::ChainShape;
use crate::define::step_model::StepRegressor;
use crate::define::stepwise::StepProgram;
use crate::define::{DefineError, Definition};
use crate::error::InputError;
use crate::model::{ChainKind, JointKind, RobotModel};
use crate::numerics::ode::Tolerances;
use crate::problem::controller::{
    ContactSection, ControllerSection, FaultSection, PlantSection, ReferenceSection,
    SimulationSection,
};
use crate::problem::robot::RobotSection;
use crate::problem::{line_col, robot, Env, MatOrDiag, Num, NumOrVec, NumVec, Problem};
use nalgebra::{DMatrix, DVector, Vector3};
use std::ops::Range;
use toml::Spanned;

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

/// The law of a run: a built-in scheme, or one written in the `[define]` language.
#[derive(Debug, Clone)]
pub enum LawInput {
    Builtin(TorqueLaw),
    User(Box<UserLaw>),
}

/// `controller.tau`, compiled, with what the report and the monitors need.
#[derive(Debug, Clone)]
pub struct UserLaw {
    pub program: StepProgram,
    /// The entry of τ (n×1).
    pub tau: usize,
    /// The entries named `q_d` and `qdot_d` (n×1) when the program has them: the
    /// tracked errors e = q_d − q and ė = q̇_d − q̇.
    pub q_d: Option<usize>,
    /// `controller.error` and `error_rate` (k×1), when given: the tracked errors
    /// instead of q_d − q, q̇_d − q̇.
    pub error: Option<usize>,
    pub error_rate: Option<usize>,
    pub qdot_d: Option<usize>,
    /// A rest-to-rest profile that feeds the inputs q_d, qdot_d, qddot_d (entries 0–2).
    pub profile: Option<ReferenceProfile>,
    /// `tau` as written.
    pub text: String,
    /// How the reference is given (for the report).
    pub reference: Option<String>,
    /// `[controller.states]`, in order: the law's own states.
    pub states: Vec<ControllerState>,
    /// The regressor's coefficients a_k (in the standard parameters) with their values
    /// at the controller's model, when the law reads `Y` or `a_Y`.
    pub regressor: Option<Vec<(String, f64)>>,
    /// Each definition with its key in the file (for a failure during the run).
    pub keys: Vec<(String, String)>,
}

/// One entry of `[controller.states]`: its input (entry of the program), the entry of
/// its rate `<name>_dot`, its shape and z(0) (column-major).
#[derive(Debug, Clone)]
pub struct ControllerState {
    pub name: String,
    pub input: usize,
    pub rate: usize,
    pub dims: (usize, usize),
    pub initial: Vec<f64>,
}

impl UserLaw {
    /// The number of state entries (the length of z).
    pub fn state_len(&self) -> usize {
        self.states.iter().map(|s| s.initial.len()).sum()
    }
}

/// q_d(t) = q0 + (q1 − q0) σ(t/T), held at q1 after T.
#[derive(Debug, Clone)]
pub struct ReferenceProfile {
    pub shape: Shape,
    pub q0: Vec<f64>,
    pub q1: Vec<f64>,
    pub duration: f64,
}

/// q_d, q̇_d, q̈_d of a rest-to-rest profile at t: q0 + Δ σ(t/T), Δ σ'/T, Δ σ''/T²;
/// q1 at rest after T.
pub fn profile_at(p: &ReferenceProfile, t: f64) -> [Vec<f64>; 3] {
    let tau = (t / p.duration).clamp(0.0, 1.0);
    let s = p.shape.eval(tau);
    let moving = t < p.duration;
    let (ds, dds) = if moving {
        (s.ds / p.duration, s.dds / (p.duration * p.duration))
    } else {
        (0.0, 0.0)
    };
    let delta = p.q0.iter().zip(&p.q1).map(|(a, b)| b - a);
    let q =
        p.q0.iter()
            .zip(delta.clone())
            .map(|(a, d)| a + d * s.s)
            .collect();
    [
        q,
        delta.clone().map(|d| d * ds).collect(),
        delta.map(|d| d * dds).collect(),
    ]
}

/// The entries of the profile's inputs.
pub const PROFILE_INPUTS: [&str; 3] = ["q_d", "qdot_d", "qddot_d"];

impl LawInput {
    /// The built-in law, if it is one.
    pub fn builtin(&self) -> Option<&TorqueLaw> {
        match self {
            LawInput::Builtin(l) => Some(l),
            LawInput::User(_) => None,
        }
    }

    /// Whether the law regulates the end-effector position.
    pub fn has_task(&self) -> bool {
        self.builtin().is_some_and(TorqueLaw::has_task)
    }

    /// The driven joint and its target (built-in task laws).
    pub fn joint_target(&self) -> Option<(usize, f64)> {
        self.builtin().and_then(TorqueLaw::joint_target)
    }

    /// The length of `controller.error`, when a written law gives it.
    pub fn error_len(&self) -> Option<usize> {
        match self {
            LawInput::User(u) => u.error.map(|i| u.program.dims(i).0),
            LawInput::Builtin(_) => None,
        }
    }

    /// The regulated quantities (a user law: each joint when it has `q_d`; the entries
    /// of `controller.error` when given).
    pub fn targets(&self, n: usize, m: usize) -> Vec<Target> {
        match self {
            LawInput::Builtin(l) => l.targets(n, m),
            LawInput::User(u) if u.error.is_some() => {
                let k = u.program.dims(u.error.expect("given")).0;
                (0..k)
                    .map(|i| Target {
                        key: format!("e{}", i + 1),
                        indices: vec![i],
                    })
                    .collect()
            }
            LawInput::User(u) if u.q_d.is_some() => (0..n)
                .map(|i| Target {
                    key: format!("q{}", i + 1),
                    indices: vec![i],
                })
                .collect(),
            LawInput::User(_) => Vec::new(),
        }
    }
}

/// A simulation, read and checked.
#[derive(Debug, Clone)]
pub struct SimulationInput {
    /// The nominal model (`[robot]`): the controller's, and the plant's unless
    /// `plant` is given.
    pub model: RobotModel,
    /// The plant, when `[simulation.plant]` makes it differ from `[robot]`.
    pub plant: Option<RobotModel>,
    /// Contact forces and faults acting on the plant.
    pub disturbances: Vec<Disturbance>,
    /// The law with its gains and set-points (joints 0-based).
    pub law: LawInput,
    /// The law's title in the report.
    pub law_title: String,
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
    let q0 = offset(env, &q_nom, &sim.q_error, "simulation.q_error")?;
    let qd0 = offset(env, &qd_nom, &sim.qdot_error, "simulation.qdot_error")?;
    let start = Start {
        nominal: (&q_nom, &qd_nom),
        actual: (&q0, &qd0),
    };
    let (law, law_title) = read_law(env, ctrl, &model, &start)?;
    let opts = build_options(env, sim, n)?;
    let scale = read_mass_scale(env, ctrl, &law, n)?;
    let output_interval = match &sim.output_interval {
        Some(v) => nonneg(env, v, "simulation.output_interval")?,
        None => opts.horizon / 500.0,
    };
    let robot = p.doc.robot.as_ref().expect("required above");
    let plant = match &sim.plant {
        Some(ps) => Some(read_plant(env, robot, ps)?),
        None => None,
    };
    let disturbances = read_disturbances(env, sim, &model)?;
    Ok(SimulationInput {
        model,
        plant,
        disturbances,
        law,
        law_title,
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
    law: &LawInput,
    n: usize,
) -> Result<Option<Vec<f64>>, InputError> {
    let key = "controller.model.mass_scale";
    let Some(v) = c.model.as_ref().and_then(|m| m.mass_scale.as_ref()) else {
        return Ok(None);
    };
    let s = per_joint(env, v, key, n, Lower::NonNegative)?;
    let builtin = law.builtin();
    let name = c.law.as_ref().map_or("tau", |l| l.get_ref().as_str());
    if !matches!(builtin, Some(TorqueLaw::PdGravity { .. }))
        && builtin.is_some()
        && s.iter().all(|x| *x == 0.0)
    {
        return Err(env.problem.error(
            key,
            v.span(),
            format!(
                "with every factor 0 the controller's model has no mass: law `{name}` would command \
                 τ = M̂ a + ĉ + ĝ = 0"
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
fn law_spec(p: &Problem, law: &Spanned<String>) -> Result<&'static LawSpec, InputError> {
    let name = law.get_ref().as_str();
    LAWS.iter().find(|l| l.name == name).ok_or_else(|| {
        let names: Vec<&str> = LAWS.iter().map(|l| l.name).collect();
        p.error(
            "controller.law",
            law.span(),
            format!("unknown control law `{name}`"),
            Some(format!(
                "use one of: {}, or write the law as tau = \"...\"",
                names.join(", ")
            )),
        )
    })
}

/// The initial state: `[configuration]` (the reference starts there) and with the
/// initial errors (where z(0) is evaluated).
pub struct Start<'a> {
    nominal: (&'a [f64], &'a [f64]),
    actual: (&'a [f64], &'a [f64]),
}

/// `controller.law` (a built-in scheme) or `controller.tau` (a written law): exactly
/// one of them.
fn read_law(
    env: &Env,
    c: &ControllerSection,
    model: &RobotModel,
    start: &Start,
) -> Result<(LawInput, String), InputError> {
    let nominal = start.nominal;
    let p = env.problem;
    match (&c.law, &c.tau) {
        (Some(law), None) => {
            if let Some(k) = user_keys(c) {
                return Err(p.key_error(
                    &format!("controller.{k}"),
                    format!("`{k}` belongs to a written law `tau`, not to law = \"{}\"", law.get_ref()),
                    Some("remove it, or replace `law` by tau = \"...\""),
                ));
            }
            let spec = law_spec(p, law)?;
            let l = build_law(&Law { env, c, spec }, model, nominal.0)?;
            Ok((LawInput::Builtin(l), spec.title.to_string()))
        }
        (None, Some(tau)) => {
            let u = user_law(env, c, tau, model, start)?;
            let title = format!("written law: τ = {}", tau.get_ref());
            Ok((LawInput::User(Box::new(u)), title))
        }
        (Some(law), Some(_)) => Err(p.error(
            "controller.tau",
            law.span(),
            "[controller] has both `law` and `tau`",
            Some("keep one: a built-in scheme (`law`) or a written law (`tau`)".into()),
        )),
        (None, None) => Err(p.key_error(
            "controller.law",
            "[controller] needs a law",
            Some("give law = \"pd_gravity\" (or another scheme), or write it: tau = \"KP*(q_d - q) - KD*qdot + g\""),
        )),
    }
}

/// The first key of a written law present in `[controller]`.
fn user_keys(c: &ControllerSection) -> Option<&'static str> {
    if c.constants.is_some() {
        Some("constants")
    } else if c.reference.is_some() {
        Some("reference")
    } else if c.states.is_some() {
        Some("states")
    } else if c.error.is_some() {
        Some("error")
    } else {
        None
    }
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

/// Where each definition of a written law comes from: its key in the file and the
/// span of its value.
struct Origins {
    keys: Vec<(String, String, Range<usize>)>,
}

impl Origins {
    /// The definition `name`'s key and span.
    fn of(&self, name: &str) -> (&str, Range<usize>) {
        self.keys
            .iter()
            .find(|(n, ..)| n == name)
            .map_or(("controller.tau", 0..0), |(_, k, s)| {
                (k.as_str(), s.clone())
            })
    }

    /// A definition's error at its place in the file (the character of the string when
    /// it is written without escapes).
    fn error(&self, p: &Problem, e: &DefineError, hint: Option<String>) -> InputError {
        let (key, span) = self.of(&e.definition);
        let body = span.start + 1;
        let literal = p.text.get(body..body + e.text.len()) == Some(e.text.as_str());
        let at = if literal {
            body + e.position
        } else {
            span.start
        };
        InputError {
            file: p.file.clone(),
            key: key.to_string(),
            position: (span.end > 0).then(|| line_col(&p.text, at)),
            message: format!(
                "{} (at character {} of `{}`)",
                e.message,
                e.column(),
                e.text
            ),
            hint,
        }
    }
}

/// The keys of the built-in laws, refused beside `tau`.
fn reject_builtin_keys(env: &Env, c: &ControllerSection) -> Result<(), InputError> {
    let given = [
        ("q_d", c.q_d.is_some()),
        ("p_d", c.p_d.is_some()),
        ("kp", c.kp.is_some()),
        ("kd", c.kd.is_some()),
        ("kv", c.kv.is_some()),
        ("joint", c.joint.is_some()),
        ("target", c.target.is_some()),
        ("kp_joint", c.kp_joint.is_some()),
        ("kd_joint", c.kd_joint.is_some()),
        ("alpha", c.alpha.is_some()),
    ];
    match given.iter().find(|(_, g)| *g) {
        Some((k, _)) => Err(env.problem.key_error(
            &format!("controller.{k}"),
            format!("a written law `tau` does not read `{k}`"),
            Some(
                "name it in [controller.constants] (e.g. KP = \"diag([100, 100])\") and use the name in `tau`",
            ),
        )),
        None => Ok(()),
    }
}

/// `controller.tau` with its constants, reference and states, checked and compiled
/// once (twice with states: first for z(0), whose shapes the second needs).
fn user_law(
    env: &Env,
    c: &ControllerSection,
    tau: &Spanned<String>,
    model: &RobotModel,
    start: &Start,
) -> Result<UserLaw, InputError> {
    reject_builtin_keys(env, c)?;
    let p = env.problem;
    let n = model.dof();
    let (mut defs, mut origins, profile) = law_definitions(env, c, tau, start)?;
    let specs = read_states(p, c)?;
    let inputs: Vec<(&str, usize, usize)> = match profile {
        Some(_) => PROFILE_INPUTS.iter().map(|k| (*k, n, 1)).collect(),
        None => Vec::new(),
    };
    let controller = controller_model(env, c, model)?;
    let regressor = law_regressor(env, &controller, &defs, &specs)?;
    let ctx = Compile {
        env,
        model,
        controller,
        regressor: regressor.as_ref().map(|r| r.step.clone()),
    };
    let initial = state_initials(&ctx, &defs, &specs, &inputs, &origins, &profile, start)?;
    let inputs = state_rates(&specs, &initial, inputs, &mut defs, &mut origins);
    let program = ctx.compile(&defs, &inputs, &origins)?;
    check_sizes(p, &program, n, &origins)?;
    let states = check_states(p, &program, &specs, &initial, &origins)?;
    let (error, error_rate) = check_error(p, c, &program, &origins)?;
    let sized = |name: &str| program.index(name).filter(|&i| program.dims(i) == (n, 1));
    let tau_i = program.index("tau").expect("compiled");
    let law = UserLaw {
        tau: tau_i,
        q_d: sized("q_d"),
        qdot_d: sized("qdot_d"),
        error,
        error_rate,
        profile,
        text: tau.get_ref().clone(),
        reference: c.reference.as_ref().map(reference_text),
        states,
        regressor: regressor.map(|r| {
            r.coefficients
                .iter()
                .map(|e| e.to_string())
                .zip(r.step.a.iter().copied())
                .collect()
        }),
        keys: origins
            .keys
            .iter()
            .map(|(d, k, _)| (d.clone(), k.clone()))
            .collect(),
        program,
    };
    check_reference_start(env, &law, model, start.nominal, &origins)?;
    Ok(law)
}

/// Each state z as an input of its z(0) shape, and its rate ż = `z_dot` as a definition
/// keyed `controller.states.<z>.rate`.
fn state_rates<'a>(
    specs: &'a [StateSpec],
    initial: &[DMatrix<f64>],
    mut inputs: Vec<(&'a str, usize, usize)>,
    defs: &mut Vec<Definition>,
    origins: &mut Origins,
) -> Vec<(&'a str, usize, usize)> {
    for (s, z0) in specs.iter().zip(initial) {
        inputs.push((s.name.as_str(), z0.nrows(), z0.ncols()));
        let rate = format!("{}_dot", s.name);
        defs.push(Definition::new(&rate, &s.rate.0));
        let key = format!("controller.states.{}.rate", s.name);
        origins.keys.push((rate, key, s.rate.1.clone()));
    }
    inputs
}

/// The definitions of a written law in evaluation order (constants, the reference, the
/// constants that read it, `tau`, `error`, `error_rate`) with their keys, and the
/// reference's profile.
fn law_definitions(
    env: &Env,
    c: &ControllerSection,
    tau: &Spanned<String>,
    start: &Start,
) -> Result<(Vec<Definition>, Origins, Option<ReferenceProfile>), InputError> {
    let mut origins = Origins { keys: Vec::new() };
    let mut defs = Vec::new();
    read_constants(env.problem, c, &mut defs, &mut origins)?;
    let n_constants = defs.len();
    let profile = match &c.reference {
        Some(r) => read_reference(env, r, start.nominal.0, &mut defs, &mut origins)?,
        None => None,
    };
    let mut defs = reference_before_signals(defs, n_constants);
    let written = [
        ("tau", Some(tau)),
        ("error", c.error.as_ref()),
        ("error_rate", c.error_rate.as_ref()),
    ];
    for (name, v) in written {
        if let Some(v) = v {
            defs.push(Definition::new(name, v.get_ref()));
            let key = format!("controller.{name}");
            origins.keys.push((name.into(), key, v.span()));
        }
    }
    Ok((defs, origins, profile))
}

/// The constants that read the reference (signals such as q̇_r = q̇_d + Λ e), and those
/// that read them, moved after the reference's definitions; the others stay before it
/// (a reference may read them).
fn reference_before_signals(defs: Vec<Definition>, n_constants: usize) -> Vec<Definition> {
    let (constants, reference) = defs.split_at(n_constants);
    let mut late: Vec<&str> = Vec::new();
    let mut early = Vec::new();
    let mut after = Vec::new();
    for d in constants {
        let late_now = reference
            .iter()
            .map(|r| r.key.as_str())
            .chain(late.iter().copied())
            .any(|w| mentions(&d.text, w));
        if late_now {
            late.push(&d.key);
            after.push(d.clone());
        } else {
            early.push(d.clone());
        }
    }
    early.extend_from_slice(reference);
    early.extend(after);
    early
}

/// What every compilation of a written law shares.
struct Compile<'a> {
    env: &'a Env<'a>,
    model: &'a RobotModel,
    /// The controller's model: `model` × `controller.model.mass_scale`.
    controller: RobotModel,
    regressor: Option<StepRegressor>,
}

impl Compile<'_> {
    fn compile(
        &self,
        defs: &[Definition],
        inputs: &[(&str, usize, usize)],
        origins: &Origins,
    ) -> Result<StepProgram, InputError> {
        let shape = chain_shape(self.model);
        StepProgram::compile_with(
            defs,
            inputs,
            &shape,
            &self.env.values,
            self.regressor.clone(),
        )
        .map_err(|e| origins.error(self.env.problem, &e, None))
    }
}

/// One entry of `[controller.states]` as written: the expressions with their spans.
struct StateSpec {
    name: String,
    initial: (String, Range<usize>),
    rate: (String, Range<usize>),
}

/// Names of the report's items and series that a state (reported under its name) may
/// not take.
const REPORTED: &[&str] = &[
    "t",
    "stop",
    "q",
    "qdot",
    "p",
    "tau",
    "tau_ext",
    "error",
    "singularity",
    "converged",
    "qdot_norm",
    "qdot_error",
];

/// `[controller.states]`: `name = { initial = ..., rate = "..." }` each.
fn read_states(p: &Problem, c: &ControllerSection) -> Result<Vec<StateSpec>, InputError> {
    let Some(t) = &c.states else {
        return Ok(Vec::new());
    };
    t.get_ref()
        .entries
        .iter()
        .map(|(k, v)| read_state(p, k, v))
        .collect()
}

/// One entry of `[controller.states]`: a table with `initial` and `rate`.
fn read_state(
    p: &Problem,
    k: &Spanned<String>,
    v: &Spanned<toml::Value>,
) -> Result<StateSpec, InputError> {
    let name = k.get_ref().clone();
    let key = format!("controller.states.{name}");
    let example = Some(format!(
        "e.g. {name} = {{ initial = \"zeros(2, 1)\", rate = \"-{name} + q\" }}"
    ));
    let fail = |key: &str, m: String| p.error(key, v.span(), m, example.clone());
    if REPORTED.contains(&name.as_str()) {
        return Err(p.error(
            &key,
            k.span(),
            format!("`{name}` is a name of the report (a state is reported as final.{name})"),
            Some(format!("rename the state, e.g. `{name}_hat`")),
        ));
    }
    let Some(table) = v.get_ref().as_table() else {
        return Err(fail(
            &key,
            "a state is a table { initial = ..., rate = \"...\" }".into(),
        ));
    };
    if let Some(other) = table.keys().find(|k| *k != "initial" && *k != "rate") {
        let m = format!("a state has the keys `initial` and `rate`, not `{other}`");
        return Err(fail(&format!("{key}.{other}"), m));
    }
    let text = |field: &str, want: &str| {
        let fkey = format!("{key}.{field}");
        let value = table.get(field).ok_or_else(|| {
            fail(
                &fkey,
                format!("the state `{name}` needs its `{field}` ({want})"),
            )
        })?;
        let text = match field {
            "rate" => value.as_str().map(String::from),
            _ => constant_text(value),
        };
        text.map(|t| (t, v.span()))
            .ok_or_else(|| fail(&fkey, format!("`{field}` is {want}")))
    };
    Ok(StateSpec {
        initial: text("initial", "a number, an array or an expression string")?,
        rate: text("rate", "an expression string")?,
        name,
    })
}

/// z(0) of each state: its `initial` as a definition named after the state (so that
/// later initials, the constants and the law may read it), evaluated at t = 0 at the
/// initial state (with the initial errors).
fn state_initials(
    ctx: &Compile,
    defs: &[Definition],
    specs: &[StateSpec],
    inputs: &[(&str, usize, usize)],
    origins: &Origins,
    profile: &Option<ReferenceProfile>,
    start: &Start,
) -> Result<Vec<DMatrix<f64>>, InputError> {
    if specs.is_empty() {
        return Ok(Vec::new());
    }
    let mut origins = Origins {
        keys: origins.keys.clone(),
    };
    let mut all: Vec<Definition> = Vec::new();
    for s in specs {
        all.push(Definition::new(&s.name, &s.initial.0));
        let key = format!("controller.states.{}.initial", s.name);
        origins
            .keys
            .push((s.name.clone(), key, s.initial.1.clone()));
    }
    all.extend_from_slice(defs);
    let program = ctx.compile(&all, inputs, &origins)?;
    let mut ev = program.evaluator(&ctx.controller);
    let (q0, qd0) = start.actual;
    ev.set_state(0.0, q0, qd0);
    if let Some(p) = profile {
        for (i, v) in profile_at(p, 0.0).into_iter().enumerate() {
            ev.set_input(i, &v);
        }
    }
    specs
        .iter()
        .map(|s| {
            let i = program.index(&s.name).expect("compiled");
            ev.get_matrix(i)
                .map_err(|e| origins.error(ctx.env.problem, &e.error, None))
        })
        .collect()
}

/// Each rate has its state's shape; the states with their entries.
fn check_states(
    p: &Problem,
    program: &StepProgram,
    specs: &[StateSpec],
    initial: &[DMatrix<f64>],
    origins: &Origins,
) -> Result<Vec<ControllerState>, InputError> {
    let mut out = Vec::new();
    for (s, z0) in specs.iter().zip(initial) {
        let rate = program.index(&format!("{}_dot", s.name)).expect("compiled");
        let dims = z0.shape();
        if program.dims(rate) != dims {
            let (r, c) = program.dims(rate);
            let (key, span) = origins.of(&format!("{}_dot", s.name));
            return Err(p.error(
                key,
                span,
                format!(
                    "the rate is {r}×{c}, but the state `{}` is {}×{} (its initial value)",
                    s.name, dims.0, dims.1
                ),
                Some("give the rate the shape of the state".into()),
            ));
        }
        out.push(ControllerState {
            name: s.name.clone(),
            input: program.index(&s.name).expect("an input"),
            rate,
            dims,
            initial: z0.iter().copied().collect(),
        });
    }
    Ok(out)
}

/// `controller.error` is a column, and `error_rate` has its shape; their entries.
fn check_error(
    p: &Problem,
    c: &ControllerSection,
    program: &StepProgram,
    origins: &Origins,
) -> Result<(Option<usize>, Option<usize>), InputError> {
    let error = program.index("error").filter(|_| c.error.is_some());
    let rate = program
        .index("error_rate")
        .filter(|_| c.error_rate.is_some());
    if rate.is_some() && error.is_none() {
        return Err(p.key_error(
            "controller.error_rate",
            "`error_rate` is the rate of `error`, which is not given",
            Some("add error = \"...\" (k×1), or remove error_rate"),
        ));
    }
    let Some(e) = error else {
        return Ok((None, None));
    };
    let (k, cols) = program.dims(e);
    if cols != 1 {
        let (key, span) = origins.of("error");
        return Err(p.error(
            key,
            span,
            format!("the tracked error is {k}×{cols}: it is a column"),
            None,
        ));
    }
    if let Some(r) = rate.filter(|&r| program.dims(r) != (k, 1)) {
        let (key, span) = origins.of("error_rate");
        let (a, b) = program.dims(r);
        return Err(p.error(
            key,
            span,
            format!("the error rate is {a}×{b}, the error {k}×1"),
            None,
        ));
    }
    Ok((error, rate))
}

/// Whether an expression names `word` (as a whole identifier).
fn mentions(text: &str, word: &str) -> bool {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .any(|w| w == word)
}

/// The regressor, when some definition reads `Y` or `a_Y`: over the exact `[robot]`,
/// with a at the controller's model (`controller.model.mass_scale` applied).
fn law_regressor(
    env: &Env,
    controller: &RobotModel,
    defs: &[Definition],
    specs: &[StateSpec],
) -> Result<Option<super::regressor::Built>, InputError> {
    let texts = defs.iter().map(|d| d.text.as_str()).chain(
        specs
            .iter()
            .flat_map(|s| [s.initial.0.as_str(), s.rate.0.as_str()]),
    );
    if !texts
        .into_iter()
        .any(|t| mentions(t, "Y") || mentions(t, "a_Y"))
    {
        return Ok(None);
    }
    let p = env.problem;
    let robot = p.doc.robot.as_ref().expect("read before the law");
    let chain = crate::problem::robot::exact::sym_chain(p, robot).map_err(|e| {
        p.key_error(
            "robot",
            format!("the regressor Y needs the exact model: {e:#}"),
            None,
        )
    })?;
    super::regressor::build(&chain, controller, &env.values)
        .map(Some)
        .map_err(|m| {
            p.key_error(
                "controller.tau",
                format!("the regressor Y: {m}"),
                Some("use M, S (or C), g instead of Y on this robot"),
            )
        })
}

/// The controller's model: `[robot]` with `controller.model.mass_scale` applied.
fn controller_model(
    env: &Env,
    c: &ControllerSection,
    model: &RobotModel,
) -> Result<RobotModel, InputError> {
    Ok(match c.model.as_ref().and_then(|m| m.mass_scale.as_ref()) {
        Some(v) => {
            let key = "controller.model.mass_scale";
            let s = per_joint(env, v, key, model.dof(), Lower::NonNegative)?;
            control::scaled_model(model, &s)
        }
        None => model.clone(),
    })
}

/// τ is n×1, and so are q_d, qdot_d, qddot_d where the law defines them.
fn check_sizes(
    p: &Problem,
    program: &StepProgram,
    n: usize,
    origins: &Origins,
) -> Result<(), InputError> {
    let sized = |name: &str| program.index(name).filter(|&i| program.dims(i) == (n, 1));
    let tau_i = program.index("tau").expect("compiled");
    if program.dims(tau_i) != (n, 1) {
        let (r, k) = program.dims(tau_i);
        return Err(p.error(
            "controller.tau",
            origins.of("tau").1,
            format!("the law gives a {r}×{k} value, but the robot has {n} joints: τ is {n}×1"),
            Some("write τ as a column of n torques, e.g. M*a + c + g with a an n×1 vector".into()),
        ));
    }
    for name in ["q_d", "qdot_d", "qddot_d"] {
        if let Some(i) = program.index(name).filter(|_| sized(name).is_none()) {
            let (key, span) = origins.of(name);
            let (r, k) = program.dims(i);
            return Err(p.error(
                key,
                span,
                format!("`{name}` is {r}×{k}, the robot has {n} joints: it is {n}×1"),
                Some(format!(
                    "give {n} entries, one per joint, as a column [a; b; …]"
                )),
            ));
        }
    }
    Ok(())
}

/// The chain as the language's static pass sees it.
fn chain_shape(model: &RobotModel) -> ChainShape {
    ChainShape {
        n: model.dof(),
        planar: model.chain == ChainKind::Planar,
        revolute: model
            .joints
            .iter()
            .map(|j| j.kind == JointKind::Revolute)
            .collect(),
    }
}

/// `[controller.constants]`: each a number, an array (a column), rows of numbers, or a
/// constant expression, as a definition.
fn read_constants(
    p: &Problem,
    c: &ControllerSection,
    defs: &mut Vec<Definition>,
    origins: &mut Origins,
) -> Result<(), InputError> {
    let Some(t) = &c.constants else {
        return Ok(());
    };
    for (k, v) in &t.get_ref().entries {
        let key = format!("controller.constants.{}", k.get_ref());
        let text = constant_text(v.get_ref()).ok_or_else(|| {
            p.error(
                &key,
                v.span(),
                "a constant is a number, an array of numbers, rows of numbers or an expression string",
                Some(format!("e.g. {} = [100, 100, 100] or {} = \"diag([100, 100, 100])\"", k.get_ref(), k.get_ref())),
            )
        })?;
        defs.push(Definition::new(k.get_ref(), &text));
        origins.keys.push((k.get_ref().clone(), key, v.span()));
    }
    Ok(())
}

/// A TOML constant as an expression of the language: `[a; b]` for an array, `[a, b;
/// c, d]` for rows.
fn constant_text(v: &toml::Value) -> Option<String> {
    let num = |v: &toml::Value| match v {
        toml::Value::Integer(i) => Some(i.to_string()),
        toml::Value::Float(x) if x.is_finite() => Some(format!("{x:?}")),
        toml::Value::String(s) => Some(format!("({s})")),
        _ => None,
    };
    match v {
        toml::Value::String(s) => Some(s.clone()),
        toml::Value::Array(rows) if rows.iter().all(|r| r.is_array()) && !rows.is_empty() => {
            let rows: Option<Vec<String>> = rows
                .iter()
                .map(|r| {
                    let r = r.as_array()?;
                    let xs: Option<Vec<String>> = r.iter().map(num).collect();
                    xs.filter(|x| !x.is_empty()).map(|x| x.join(", "))
                })
                .collect();
            rows.map(|r| format!("[{}]", r.join("; ")))
        }
        toml::Value::Array(xs) if !xs.is_empty() => {
            let xs: Option<Vec<String>> = xs.iter().map(num).collect();
            xs.map(|x| format!("[{}]", x.join("; ")))
        }
        other => num(other),
    }
}

/// `[controller.reference]`: the expressions q_d, qdot_d, qddot_d as definitions, or a
/// rest-to-rest profile from the nominal q (its values are inputs).
fn read_reference(
    env: &Env,
    r: &ReferenceSection,
    q_nom: &[f64],
    defs: &mut Vec<Definition>,
    origins: &mut Origins,
) -> Result<Option<ReferenceProfile>, InputError> {
    let p = env.problem;
    let exprs = [
        ("q_d", &r.q_d),
        ("qdot_d", &r.qdot_d),
        ("qddot_d", &r.qddot_d),
    ];
    if let Some(profile) = &r.profile {
        if let Some((k, _)) = exprs.iter().find(|(_, v)| v.is_some()) {
            return Err(p.key_error(
                &format!("controller.reference.{k}"),
                "a reference is either a `profile` or the expressions q_d, qdot_d, qddot_d",
                Some("remove one of them"),
            ));
        }
        return read_profile(env, r, profile, q_nom).map(Some);
    }
    if r.q_d.is_none() {
        return Err(p.key_error(
            "controller.reference.q_d",
            "[controller.reference] needs q_d (an expression of t) or a `profile`",
            Some("e.g. q_d = \"[0.5*sin(t); 0; 0]\", qdot_d = \"[0.5*cos(t); 0; 0]\""),
        ));
    }
    for (name, v) in exprs {
        if let Some(v) = v {
            defs.push(Definition::new(name, v.get_ref()));
            let key = format!("controller.reference.{name}");
            origins.keys.push((name.to_string(), key, v.span()));
        }
    }
    Ok(None)
}

/// `profile`, `q_final`, `duration`: a rest-to-rest motion from `[configuration]` q.
fn read_profile(
    env: &Env,
    r: &ReferenceSection,
    profile: &Spanned<String>,
    q_nom: &[f64],
) -> Result<ReferenceProfile, InputError> {
    let p = env.problem;
    let shape = match profile.get_ref().as_str() {
        "cubic" => Shape::Cubic,
        "quintic" => Shape::Quintic,
        "harmonic" => Shape::Harmonic,
        "cycloidal" => Shape::Cycloidal,
        other => {
            return Err(p.error(
                "controller.reference.profile",
                profile.span(),
                format!("unknown profile `{other}`"),
                Some("use one of: cubic, quintic, harmonic, cycloidal".into()),
            ))
        }
    };
    let key = "controller.reference.q_final";
    let q1 = r.q_final.as_ref().ok_or_else(|| {
        p.key_error(
            key,
            "a profile needs its final configuration",
            Some("add q_final = [..], one entry per joint"),
        )
    })?;
    let q1 = env.vec(q1, key, Some(q_nom.len()))?;
    let d = r.duration.as_ref().ok_or_else(|| {
        p.key_error(
            "controller.reference.duration",
            "a profile needs its duration [s]",
            Some("add duration = 2"),
        )
    })?;
    let duration = num_positive(env, d, "controller.reference.duration")?;
    Ok(ReferenceProfile {
        shape,
        q0: q_nom.to_vec(),
        q1,
        duration,
    })
}

/// How the reference is given, for the report.
fn reference_text(r: &ReferenceSection) -> String {
    match (&r.profile, &r.q_d) {
        (Some(s), _) => format!("{} rest-to-rest profile from q(0) to q_final", s.get_ref()),
        (None, Some(q)) => format!("q_d(t) = {}", q.get_ref()),
        _ => String::new(),
    }
}

/// A trajectory given as expressions must start at `[configuration]` (q_d(0) = q,
/// q̇_d(0) = q̇): the initial error of a run is `simulation.q_error`, not a reference
/// that starts elsewhere.
fn check_reference_start(
    env: &Env,
    law: &UserLaw,
    model: &RobotModel,
    (q_nom, qd_nom): (&[f64], &[f64]),
    origins: &Origins,
) -> Result<(), InputError> {
    if law.profile.is_some() || law.reference.is_none() {
        return Ok(());
    }
    let p = env.problem;
    let mut ev = law.program.evaluator(model);
    ev.set_state(0.0, q_nom, qd_nom);
    for (entry, name, want, conf) in [
        (law.q_d, "q_d", q_nom, "q"),
        (law.qdot_d, "qdot_d", qd_nom, "qdot"),
    ] {
        let Some(i) = entry else { continue };
        let v = ev.get(i).map_err(|e| origins.error(p, &e.error, None))?;
        let off = v
            .iter()
            .zip(want)
            .position(|(a, b)| (a - b).abs() > 1e-9 * (1.0 + b.abs()));
        if let Some(j) = off {
            let (key, span) = origins.of(name);
            let got: Vec<String> = v.iter().map(|x| format!("{x}")).collect();
            return Err(p.error(
                key,
                span,
                format!(
                    "the reference does not start at the initial state: {name}(0) = [{}], [configuration] {conf} = {:?} (joint {} differs)",
                    got.join(", "),
                    want,
                    j + 1
                ),
                Some(format!("start the trajectory at [configuration] {conf}; an initial error goes in simulation.{conf}_error")),
            ));
        }
    }
    Ok(())
}

/// `[simulation.plant]`: `[robot]` with the overridden keys, built as the plant.
fn read_plant(
    env: &Env,
    robot: &RobotSection,
    ps: &PlantSection,
) -> Result<RobotModel, InputError> {
    let mut r = robot.clone();
    if let Some(g) = &ps.gravity {
        r.gravity = g.clone();
    }
    if let Some(links) = &ps.links {
        let (have, want) = (links.get_ref().len(), r.links.get_ref().len());
        if have != want {
            return Err(env.problem.error(
                "simulation.plant.links",
                links.span(),
                format!("has {have} tables, [robot] has {want} links"),
                Some("give one table per link, {} for a link the plant shares with [robot]".into()),
            ));
        }
        for (spec, o) in r.links.get_mut().iter_mut().zip(links.get_ref()) {
            let (s, o) = (spec.get_mut(), o.get_ref());
            let set = |d: &mut Option<Num>, v: &Option<Num>| {
                if v.is_some() {
                    d.clone_from(v);
                }
            };
            set(&mut s.length, &o.length);
            set(&mut s.angle, &o.angle);
            set(&mut s.a, &o.a);
            set(&mut s.alpha, &o.alpha);
            set(&mut s.d, &o.d);
            set(&mut s.theta, &o.theta);
            set(&mut s.mass, &o.mass);
            if o.com.is_some() {
                s.com.clone_from(&o.com);
            }
            if o.inertia.is_some() {
                s.inertia.clone_from(&o.inertia);
            }
        }
    }
    robot::build(env, &r)
}

/// `[simulation.contact]` and `[simulation.fault]`.
fn read_disturbances(
    env: &Env,
    s: &SimulationSection,
    model: &RobotModel,
) -> Result<Vec<Disturbance>, InputError> {
    let mut out = Vec::new();
    if let Some(c) = &s.contact {
        out.push(read_contact(env, c, model)?);
    }
    if let Some(f) = &s.fault {
        out.push(read_fault(env, f, model.dof())?);
    }
    Ok(out)
}

/// `from` (≥ 0, default 0) and `until` (> from, default ∞) of a disturbance.
fn window(
    env: &Env,
    from: &Option<Num>,
    until: &Option<Num>,
    key: &str,
) -> Result<(f64, f64), InputError> {
    let t0 = match from {
        Some(v) => nonneg(env, v, &format!("{key}.from"))?,
        None => 0.0,
    };
    let t1 = match until {
        Some(v) => {
            let t1 = env.num(v, &format!("{key}.until"))?;
            if t1 <= t0 {
                return Err(env.problem.error(
                    &format!("{key}.until"),
                    v.span.clone(),
                    format!("must be after `from` = {t0} s, got {t1}"),
                    Some("remove `until` for a disturbance that stays on".into()),
                ));
            }
            t1
        }
        None => f64::INFINITY,
    };
    Ok((t0, t1))
}

fn read_contact(
    env: &Env,
    c: &ContactSection,
    model: &RobotModel,
) -> Result<Disturbance, InputError> {
    let p = env.problem;
    let (n, planar) = (model.dof(), model.chain == ChainKind::Planar);
    let k = env.num(&c.link, "simulation.contact.link")?;
    if k.fract() != 0.0 || !(1.0..=n as f64).contains(&k) {
        return Err(p.error(
            "simulation.contact.link",
            c.link.span.clone(),
            format!("must be a link number from 1 to {n}, got {k}"),
            None,
        ));
    }
    let key = "simulation.contact.point";
    let xs = match &c.point {
        NumOrVec::One(x) => vec![env.num(x, key)?],
        NumOrVec::Many(xs, _) => xs
            .iter()
            .enumerate()
            .map(|(i, x)| env.num(x, &format!("{key}[{i}]")))
            .collect::<Result<_, _>>()?,
    };
    let point = match (xs.as_slice(), planar) {
        ([x], true) => Vector3::new(*x, 0.0, 0.0),
        ([x, y], true) => Vector3::new(*x, *y, 0.0),
        ([x, y, z], false) => Vector3::new(*x, *y, *z),
        _ => {
            let want = if planar {
                "a distance along the link or a 2-vector in its frame"
            } else {
                "a 3-vector in the link's DH frame"
            };
            return Err(p.error(
                key,
                c.point.span(),
                format!("the point is {want}, not {} numbers", xs.len()),
                None,
            ));
        }
    };
    let m = if planar { 2 } else { 3 };
    let force = env.vec(&c.force, "simulation.contact.force", Some(m))?;
    let (from, until) = window(env, &c.from, &c.until, "simulation.contact")?;
    Ok(Disturbance {
        what: External::Force {
            link: k as usize - 1,
            point,
            force,
        },
        from,
        until,
    })
}

fn read_fault(env: &Env, f: &FaultSection, n: usize) -> Result<Disturbance, InputError> {
    let tau = env.vec(&f.tau, "simulation.fault.tau", Some(n))?;
    let (from, until) = window(env, &f.from, &f.until, "simulation.fault")?;
    Ok(Disturbance {
        what: External::Torque(tau),
        from,
        until,
    })
}
