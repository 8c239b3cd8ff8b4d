//! The input pass of `solver = "newton_euler"`: the `[robot]` compiled into its numeric
//! model, the `[configuration]` state (q, q̇, q̈), and `[newton_euler]` read into a typed
//! [`NewtonEulerInput`] (gravity, the calls, the end-effector wrench), every key, length
//! and keyword checked here with the file, the key and a hint. The only file of the
//! solver that builds an [`InputError`].

use nalgebra::Vector3;

use crate::error::InputError;
use crate::model::exact::SymChain;
use crate::model::RobotModel;
use crate::problem::newton_euler::NewtonEulerSection;
use crate::problem::robot::RobotSection;
use crate::problem::{Env, Name, NumVec, Problem};

/// Where the moment μ_i of the wrench link i−1 exerts on link i is taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MomentPoint {
    /// O_{i−1}, on the joint axis z_{i−1} (standard DH: the course's form).
    PreviousOrigin,
    /// O_i, on the joint axis (modified DH, planar chains).
    OwnOrigin,
}

/// A call NE(q, q̇, q̈) of the course that gives one term of the model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NeCall {
    /// M(q): column k = NE₀(q, 0, e_k).
    Inertia,
    /// c(q, q̇) = NE₀(q, q̇, 0).
    Velocity,
    /// g(q) = NE(q, 0, 0).
    Gravity,
    /// T = ½ q̇ᵀ NE₀(q, 0, q̇).
    Kinetic,
}

impl NeCall {
    pub const ALL: &'static [(&'static str, NeCall)] = &[
        ("M", NeCall::Inertia),
        ("c", NeCall::Velocity),
        ("g", NeCall::Gravity),
        ("T", NeCall::Kinetic),
    ];
}

/// The call whose steps the report prints.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Traced {
    /// NE(q, q̇, q̈) of `[configuration]` (NE₀ with `gravity = false`), from the wrench.
    State,
    /// NE₀(q, q̇, 0) = c(q, q̇).
    Velocity,
    /// NE(q, 0, 0) = g(q).
    Gravity,
    /// NE₀(q, 0, q̇/2) = ½ M(q) q̇, and T = q̇ᵀ τ.
    Kinetic,
}

impl Traced {
    pub const ALL: &'static [(&'static str, Traced)] = &[
        ("state", Traced::State),
        ("c", Traced::Velocity),
        ("g", Traced::Gravity),
        ("T", Traced::Kinetic),
    ];
}

/// The frame the end-effector wrench is written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WrenchFrame {
    /// Frame n, where the backward recursion starts.
    Last,
    Base,
}

impl WrenchFrame {
    pub const ALL: &'static [(&'static str, WrenchFrame)] =
        &[("last", WrenchFrame::Last), ("base", WrenchFrame::Base)];
}

/// The wrench the end effector exerts on the environment, as given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GivenWrench {
    pub force: Vector3<f64>,
    /// About the end-effector point.
    pub moment: Vector3<f64>,
    pub frame: WrenchFrame,
}

/// The options of `[newton_euler]` that a numeric and an exact run share.
#[derive(Clone, Debug, PartialEq)]
pub struct NeOptions {
    /// The call whose steps are printed.
    pub traced: Traced,
    /// Gravity in the recursion at the state (false: NE₀).
    pub gravity: bool,
    /// Print the per-link quantities.
    pub steps: bool,
    pub calls: Vec<NeCall>,
}

/// Everything compute needs (a run at a state).
#[derive(Clone, Debug)]
pub struct NewtonEulerInput {
    pub model: RobotModel,
    /// Where μ_i is taken (standard DH: O_{i−1}; modified DH and planar: O_i).
    pub point: MomentPoint,
    pub planar: bool,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub qdd: Vec<f64>,
    pub options: NeOptions,
    pub wrench: Option<GivenWrench>,
}

/// An exact run (no `[configuration]`): the robot's exact chain.
#[derive(Clone, Debug)]
pub struct ExactNeInput {
    pub chain: SymChain,
    pub kinds: Vec<crate::model::JointKind>,
    pub point: MomentPoint,
    pub planar: bool,
    pub options: NeOptions,
}

fn err(
    p: &Problem,
    key: &str,
    span: std::ops::Range<usize>,
    msg: String,
    hint: &str,
) -> InputError {
    p.error(key, span, msg, Some(hint.to_string()))
}

/// A keyword of `all`, or an error that lists them.
fn keyword<K: Copy>(
    p: &Problem,
    all: &[(&str, K)],
    name: &Name,
    key: &str,
    what: &str,
) -> Result<K, InputError> {
    if let Some((_, k)) = all.iter().find(|(n, _)| n == name.get_ref()) {
        return Ok(*k);
    }
    let names: Vec<&str> = all.iter().map(|(n, _)| *n).collect();
    let msg = format!(
        "unknown {what} `{}`",
        crate::problem::value::echo(name.get_ref())
    );
    Err(err(
        p,
        key,
        name.span(),
        msg,
        &format!("use one of: {}", names.join(", ")),
    ))
}

const DEFAULT: NewtonEulerSection = NewtonEulerSection {
    gravity: None,
    calls: None,
    steps: None,
    trace: None,
    force: None,
    moment: None,
    wrench_frame: None,
};

/// The section (or its defaults) and the robot, the other sections refused.
fn sections(p: &Problem) -> Result<(&NewtonEulerSection, &RobotSection), InputError> {
    p.reject_unused(&["robot", "configuration", "newton_euler"])?;
    let robot = p.require(&p.doc.robot, "robot")?;
    Ok((p.doc.newton_euler.as_ref().unwrap_or(&DEFAULT), robot))
}

fn options(p: &Problem, sec: &NewtonEulerSection) -> Result<NeOptions, InputError> {
    Ok(NeOptions {
        traced: traced(p, sec)?,
        gravity: sec.gravity.unwrap_or(true),
        steps: sec.steps.unwrap_or(true),
        calls: calls(p, sec)?,
    })
}

/// Reads and checks a file with a `[configuration]`; `env` binds every symbol (its
/// value or a probe).
pub fn read(env: &Env) -> Result<NewtonEulerInput, InputError> {
    let p = env.problem;
    let (sec, robot) = sections(p)?;
    let model = crate::problem::robot::build(env, robot)?;
    let planar = robot.kind.get_ref() == "planar";
    let (q, qd, qdd) = state(env, model.dof())?;
    Ok(NewtonEulerInput {
        point: moment_point(robot),
        planar,
        q,
        qd,
        qdd,
        options: options(p, sec)?,
        wrench: wrench(env, sec, planar)?,
        model,
    })
}

/// Reads and checks a file without a `[configuration]`: the exact chain; an
/// end-effector wrench needs a state.
pub fn read_exact(p: &Problem) -> anyhow::Result<ExactNeInput> {
    let (sec, robot) = sections(p)?;
    if let Some((key, span)) = [("force", &sec.force), ("moment", &sec.moment)]
        .iter()
        .find_map(|(k, v)| v.as_ref().map(|v| (*k, v.span())))
    {
        let msg = "an end-effector wrench is applied at a numeric state only".to_string();
        let hint = "add [configuration] with q (and qdot, qddot), or remove the wrench";
        return Err(err(p, &format!("newton_euler.{key}"), span, msg, hint).into());
    }
    let options = options(p, sec)?;
    let chain = crate::problem::robot::exact::sym_chain(p, robot)?;
    let kinds = chain.joints.iter().map(|j| j.kind).collect();
    Ok(ExactNeInput {
        chain,
        kinds,
        point: moment_point(robot),
        planar: robot.kind.get_ref() == "planar",
        options,
    })
}

/// Standard DH frames take μ_i about O_{i−1}; modified DH and planar frames about O_i.
fn moment_point(robot: &RobotSection) -> MomentPoint {
    let modified = robot
        .convention
        .as_ref()
        .is_some_and(|c| c.get_ref() == "modified");
    if robot.kind.get_ref() == "planar" || modified {
        MomentPoint::OwnOrigin
    } else {
        MomentPoint::PreviousOrigin
    }
}

/// (q, q̇, q̈) [rad | m, /s, /s²].
type JointState = (Vec<f64>, Vec<f64>, Vec<f64>);

/// q, q̇ (zero when omitted) and q̈ (zero when omitted) of `[configuration]`.
fn state(env: &Env, n: usize) -> Result<JointState, InputError> {
    let p = env.problem;
    let c = p.doc.configuration.as_ref().ok_or_else(|| {
        p.key_error(
            "configuration",
            "solver `newton_euler` needs a [configuration] section (the state of the recursion)",
            Some("add [configuration] with q = [...] and, optionally, qdot and qddot"),
        )
    })?;
    let q = env.vec(&c.q, "configuration.q", Some(n))?;
    let opt = |v: &Option<NumVec>, key: &str| match v {
        Some(v) => env.vec(v, key, Some(n)),
        None => Ok(vec![0.0; n]),
    };
    let qd = opt(&c.qdot, "configuration.qdot")?;
    let qdd = opt(&c.qddot, "configuration.qddot")?;
    Ok((q, qd, qdd))
}

/// The traced call; `gravity` and the wrench belong to the call at the state only.
fn traced(p: &Problem, sec: &NewtonEulerSection) -> Result<Traced, InputError> {
    let Some(name) = &sec.trace else {
        return Ok(Traced::State);
    };
    let t = keyword(p, Traced::ALL, name, "newton_euler.trace", "traced call")?;
    let fixed = [
        ("gravity", sec.gravity.is_some()),
        ("force", sec.force.is_some()),
        ("moment", sec.moment.is_some()),
        ("wrench_frame", sec.wrench_frame.is_some()),
    ];
    if let Some((key, _)) = fixed
        .iter()
        .find(|(_, here)| *here)
        .filter(|_| t != Traced::State)
    {
        let msg = format!(
            "`{key}` sets the call at the state, but trace = \"{}\" prints a call of the course \
             whose gravity and wrench are fixed",
            name.get_ref()
        );
        let hint = format!("remove `{key}`, or remove trace (the call at the state)");
        return Err(err(
            p,
            &format!("newton_euler.{key}"),
            name.span(),
            msg,
            &hint,
        ));
    }
    Ok(t)
}

/// The calls, each once.
fn calls(p: &Problem, sec: &NewtonEulerSection) -> Result<Vec<NeCall>, InputError> {
    let Some(list) = &sec.calls else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for (i, name) in list.get_ref().iter().enumerate() {
        let key = format!("newton_euler.calls[{i}]");
        let call = keyword(p, NeCall::ALL, name, &key, "call")?;
        if out.contains(&call) {
            let msg = format!("the call `{}` is listed twice", name.get_ref());
            return Err(err(p, &key, name.span(), msg, "list each call once"));
        }
        out.push(call);
    }
    Ok(out)
}

/// The end-effector wrench: force 2 (planar) or 3 entries, moment 1 (planar, about z)
/// or 3; `wrench_frame` only with one of them.
fn wrench(
    env: &Env,
    sec: &NewtonEulerSection,
    planar: bool,
) -> Result<Option<GivenWrench>, InputError> {
    let p = env.problem;
    if sec.force.is_none() && sec.moment.is_none() {
        if let Some(f) = &sec.wrench_frame {
            let msg = "`wrench_frame` without an end-effector force or moment".to_string();
            let hint = "add force = [...] or moment = [...], or remove wrench_frame";
            return Err(err(p, "newton_euler.wrench_frame", f.span(), msg, hint));
        }
        return Ok(None);
    }
    let (nf, nm) = if planar { (2, 1) } else { (3, 3) };
    let read = |v: &Option<NumVec>, key: &str, len: usize| match v {
        Some(v) => env.vec(v, key, Some(len)),
        None => Ok(vec![0.0; len]),
    };
    let f = read(&sec.force, "newton_euler.force", nf)?;
    let m = read(&sec.moment, "newton_euler.moment", nm)?;
    let frame = match &sec.wrench_frame {
        Some(name) => keyword(
            p,
            WrenchFrame::ALL,
            name,
            "newton_euler.wrench_frame",
            "wrench frame",
        )?,
        None => WrenchFrame::Last,
    };
    let (force, moment) = if planar {
        (Vector3::new(f[0], f[1], 0.0), Vector3::new(0.0, 0.0, m[0]))
    } else {
        (
            Vector3::new(f[0], f[1], f[2]),
            Vector3::new(m[0], m[1], m[2]),
        )
    };
    Ok(Some(GivenWrench {
        force,
        moment,
        frame,
    }))
}
