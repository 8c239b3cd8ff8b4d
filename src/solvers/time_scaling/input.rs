//! The input pass of `time_scaling`: the robot, `[trajectory]`, `[bounds]` and
//! `[scaling]` read once into an [`Input`]; every keyword, range, length and
//! cross-field rule (which keys each case refuses) is checked here, with the file, key
//! and span of the message.

use crate::algorithms::trajectory::Shape;
use crate::model::{ChainKind, RobotModel};
use crate::problem::limits::MAX_SAMPLES;
use crate::problem::read::positive_per_joint;
use crate::problem::timing::{BoundsSection, TrajectorySection};
use crate::problem::{robot, Env};
use nalgebra::DVector;

/// Default number of grid samples over [0, 1] before refinement.
pub const DEFAULT_SAMPLES: usize = 400;

/// What `[trajectory]` asks for: a fixed shape timed by T, or the minimum-time profile.
#[derive(Debug, Clone, Copy)]
pub enum Profile {
    Shape(Shape),
    MinimumTime,
}

impl Profile {
    /// The keyword of `trajectory.profile`.
    pub fn name(self) -> &'static str {
        match self {
            Profile::Shape(s) => s.name(),
            Profile::MinimumTime => "minimum_time",
        }
    }
}

/// `trajectory.space`: where the path is a straight line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Space {
    Joint,
    Cartesian,
}

impl Space {
    /// The keywords of `trajectory.space`.
    pub const ALL: &'static [(&'static str, Space)] =
        &[("joint", Space::Joint), ("cartesian", Space::Cartesian)];

    fn parse(text: &str) -> Option<Self> {
        Self::ALL.iter().find(|(k, _)| *k == text).map(|(_, v)| *v)
    }
}

/// `[scaling]`: the duration T [s] (> 0) and its own bound, if any.
#[derive(Debug)]
pub struct ScalingInput {
    pub duration: f64,
    pub torque: Option<Vec<f64>>,
}

/// The case the file asks for, with the inputs only that case uses.
#[derive(Debug)]
pub enum Case {
    /// Start = goal: the robot rests.
    Rest,
    /// A fixed shape along a joint-space or Cartesian line.
    Shaped {
        shape: Shape,
        space: Space,
        samples: usize,
        scaling: Option<ScalingInput>,
    },
    /// The rest-to-rest minimum time along the joint-space line, under `bounds.torque`
    /// and optionally `bounds.velocity`.
    MinimumTime {
        torque: Vec<f64>,
        velocity: Option<Vec<f64>>,
    },
}

/// The typed input of the solver (`Debug`: the key of [`super::compute::memo`]).
#[derive(Debug)]
pub struct Input {
    pub model: RobotModel,
    /// q(0), q(T) [rad | m].
    pub q0: DVector<f64>,
    pub q1: DVector<f64>,
    /// `bounds.torque`, one per joint (> 0).
    pub torque: Option<Vec<f64>>,
    pub profile: Profile,
    pub case: Case,
}

/// Reads and checks the whole input.
pub fn read(env: &Env) -> anyhow::Result<Input> {
    let p = env.problem;
    p.reject_unused(&["robot", "trajectory", "bounds", "scaling"])?;
    let model = robot::build(env, p.require(&p.doc.robot, "robot")?)?;
    let n = model.dof();
    let tr: &TrajectorySection = p.require(&p.doc.trajectory, "trajectory")?;
    let q0 = DVector::from_vec(env.vec(&tr.start, "trajectory.start", Some(n))?);
    let q1 = DVector::from_vec(env.vec(&tr.goal, "trajectory.goal", Some(n))?);
    let torque = match &p.doc.bounds {
        Some(b) => Some(positive_per_joint(env, &b.torque, "bounds.torque", n)?),
        None => None,
    };
    let profile = read_profile(env, tr)?;
    let case = if q0 == q1 {
        refuse_at_rest(env, tr)?;
        Case::Rest
    } else {
        match (profile, &p.doc.bounds, &torque) {
            (Profile::MinimumTime, Some(bounds), Some(u)) => {
                read_minimum_time(env, tr, bounds, u, n)?
            }
            (Profile::MinimumTime, _, _) => {
                return Err(p
                    .key_error(
                        "bounds",
                        "the minimum-time profile needs the torque bounds",
                        Some("add [bounds] torque = ... (one value, or one per joint)"),
                    )
                    .into())
            }
            (Profile::Shape(shape), _, _) => read_shaped(env, tr, &model, shape, &torque)?,
        }
    };
    Ok(Input {
        model,
        q0,
        q1,
        torque,
        profile,
        case,
    })
}

/// The keywords of `trajectory.profile` (`trapezoidal` takes its phase from
/// `accel_fraction`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ProfileKind {
    Cubic,
    Quintic,
    BangBang,
    Harmonic,
    Cycloidal,
    Trapezoidal,
    MinimumTime,
}

impl ProfileKind {
    const ALL: &'static [(&'static str, ProfileKind)] = &[
        ("cubic", ProfileKind::Cubic),
        ("quintic", ProfileKind::Quintic),
        ("bang_bang", ProfileKind::BangBang),
        ("harmonic", ProfileKind::Harmonic),
        ("cycloidal", ProfileKind::Cycloidal),
        ("trapezoidal", ProfileKind::Trapezoidal),
        ("minimum_time", ProfileKind::MinimumTime),
    ];

    fn parse(text: &str) -> Option<Self> {
        Self::ALL.iter().find(|(k, _)| *k == text).map(|(_, v)| *v)
    }
}

/// `trajectory.profile` and its `accel_fraction`.
fn read_profile(env: &Env, tr: &TrajectorySection) -> anyhow::Result<Profile> {
    let p = env.problem;
    let text = tr.profile.get_ref().as_str();
    let kind = ProfileKind::parse(text);
    let fraction = read_fraction(env, tr, kind)?;
    let profile_error = |why: String, fix: &str| -> anyhow::Error {
        p.error(
            "trajectory.profile",
            tr.profile.span(),
            why,
            Some(fix.into()),
        )
        .into()
    };
    let Some(kind) = kind else {
        return Err(profile_error(
            format!("unknown profile `{text}`"),
            "use cubic, quintic, harmonic, cycloidal, bang_bang, trapezoidal (with accel_fraction) or minimum_time",
        ));
    };
    Ok(Profile::Shape(match kind {
        ProfileKind::Cubic => Shape::Cubic,
        ProfileKind::Quintic => Shape::Quintic,
        ProfileKind::BangBang => Shape::BangBang,
        ProfileKind::Harmonic => Shape::Harmonic,
        ProfileKind::Cycloidal => Shape::Cycloidal,
        ProfileKind::Trapezoidal => Shape::Trapezoidal {
            fraction: fraction.ok_or_else(|| {
                profile_error(
                    "a trapezoidal profile needs its acceleration phase".into(),
                    "add accel_fraction = 0.25 (a fraction of T in (0, 0.5])",
                )
            })?,
        },
        ProfileKind::MinimumTime => return Ok(Profile::MinimumTime),
    }))
}

/// `trajectory.accel_fraction`: in (0, ½], and only with `trapezoidal`.
fn read_fraction(
    env: &Env,
    tr: &TrajectorySection,
    kind: Option<ProfileKind>,
) -> anyhow::Result<Option<f64>> {
    let p = env.problem;
    let Some(f) = &tr.accel_fraction else {
        return Ok(None);
    };
    if kind != Some(ProfileKind::Trapezoidal) {
        return Err(p
            .error(
                "trajectory.accel_fraction",
                f.span.clone(),
                format!(
                    "profile `{}` takes no acceleration fraction",
                    tr.profile.get_ref()
                ),
                Some("remove `accel_fraction`, or use profile = \"trapezoidal\"".into()),
            )
            .into());
    }
    let v = env.num(f, "trajectory.accel_fraction")?;
    if !(v > 0.0 && v <= 0.5) {
        return Err(p
            .error(
                "trajectory.accel_fraction",
                f.span.clone(),
                format!("the acceleration fraction must be in (0, 0.5], got {v}"),
                Some("0.5 gives bang-bang; e.g. 0.25 accelerates for T/4".into()),
            )
            .into());
    }
    Ok(Some(v))
}

/// `trajectory.samples`, within [20, [`MAX_SAMPLES`]].
fn read_samples(env: &Env, tr: &TrajectorySection) -> anyhow::Result<usize> {
    match &tr.samples {
        None => Ok(DEFAULT_SAMPLES),
        Some(s) if (20..=MAX_SAMPLES).contains(s.get_ref()) => Ok(*s.get_ref() as usize),
        Some(s) => Err(env
            .problem
            .error(
                "trajectory.samples",
                s.span(),
                format!("{} samples: give between 20 and {MAX_SAMPLES}", s.get_ref()),
                None,
            )
            .into()),
    }
}

/// A key that the current case does not use, refused rather than ignored.
fn unused_key(
    env: &Env,
    key: &str,
    span: std::ops::Range<usize>,
    why: &str,
    fix: &str,
) -> anyhow::Error {
    env.problem.error(key, span, why, Some(fix.into())).into()
}

/// Start = goal: the robot rests, and τ = g(q) for any duration, so the keys of a
/// motion are refused.
fn refuse_at_rest(env: &Env, tr: &TrajectorySection) -> anyhow::Result<()> {
    let p = env.problem;
    let why = "the goal equals the start: the robot rests, and τ = g(q) for any duration";
    if let Some(v) = p.doc.bounds.as_ref().and_then(|b| b.velocity.as_ref()) {
        return Err(unused_key(
            env,
            "bounds.velocity",
            v.span(),
            why,
            "remove `velocity`",
        ));
    }
    if let Some(s) = &tr.samples {
        return Err(unused_key(
            env,
            "trajectory.samples",
            s.span(),
            why,
            "remove `samples`",
        ));
    }
    if p.doc.scaling.is_some() {
        return Err(p.key_error("scaling", why, Some("remove [scaling]")).into());
    }
    Ok(())
}

/// `profile = "minimum_time"`: the shape keys refused, `bounds.velocity` read.
fn read_minimum_time(
    env: &Env,
    tr: &TrajectorySection,
    bounds: &BoundsSection,
    u: &[f64],
    n: usize,
) -> anyhow::Result<Case> {
    refuse_shape_keys(env, tr)?;
    let velocity = match &bounds.velocity {
        Some(v) => Some(positive_per_joint(env, v, "bounds.velocity", n)?),
        None => None,
    };
    Ok(Case::MinimumTime {
        torque: u.to_vec(),
        velocity,
    })
}

/// A fixed shape: no velocity bound, a bound or a duration, the samples, the space and
/// `[scaling]`.
fn read_shaped(
    env: &Env,
    tr: &TrajectorySection,
    model: &RobotModel,
    shape: Shape,
    u: &Option<Vec<f64>>,
) -> anyhow::Result<Case> {
    let p = env.problem;
    if let Some(v) = p.doc.bounds.as_ref().and_then(|b| b.velocity.as_ref()) {
        return Err(unused_key(
            env,
            "bounds.velocity",
            v.span(),
            "velocity bounds apply to profile = \"minimum_time\" only",
            "remove `velocity`: a fixed shape's velocity scales with 1/T",
        ));
    }
    if u.is_none() && p.doc.scaling.is_none() {
        return Err(p.key_error("scaling",
            "without [bounds] the torques need a duration: there is no minimum time to find",
            Some("add [scaling] duration = T (the torques at T), or [bounds] torque = ... (the minimum time)"),
        )
        .into());
    }
    let samples = read_samples(env, tr)?;
    let space = read_space(env, tr, model)?;
    let scaling = match &p.doc.scaling {
        Some(_) => Some(read_scaling(env, model.dof())?),
        None => None,
    };
    Ok(Case::Shaped {
        shape,
        space,
        samples,
        scaling,
    })
}

/// `trajectory.space` (default `joint`); a Cartesian path needs as many joints as
/// position coordinates.
fn read_space(env: &Env, tr: &TrajectorySection, model: &RobotModel) -> anyhow::Result<Space> {
    let p = env.problem;
    let n = model.dof();
    let text = tr.space.as_ref().map_or("joint", |s| s.get_ref().as_str());
    let span = tr.space.as_ref().map_or(0..0, |s| s.span());
    let Some(space) = Space::parse(text) else {
        return Err(p
            .error(
                "trajectory.space",
                span,
                format!("unknown space `{text}`"),
                Some("use \"joint\" or \"cartesian\"".into()),
            )
            .into());
    };
    let dim = match model.chain {
        ChainKind::Planar => 2,
        ChainKind::Spatial => 3,
    };
    if space == Space::Cartesian && n != dim {
        return Err(p
            .error(
                "trajectory.space",
                span,
                format!(
                    "a Cartesian path needs as many joints as position coordinates ({dim}); the robot has {n}"
                ),
                Some("use space = \"joint\", or a non-redundant robot".into()),
            )
            .into());
    }
    Ok(space)
}

/// `[scaling]`: the duration T > 0 and `scaling.torque`, one per joint.
fn read_scaling(env: &Env, n: usize) -> anyhow::Result<ScalingInput> {
    let p = env.problem;
    let sc = p.require(&p.doc.scaling, "scaling")?;
    let t = env.num(&sc.duration, "scaling.duration")?;
    if t <= 0.0 {
        return Err(p
            .error(
                "scaling.duration",
                sc.duration.span.clone(),
                format!("the motion time must be > 0, got {t}"),
                Some("give the duration T in seconds, e.g. duration = 1".into()),
            )
            .into());
    }
    let torque = match &sc.torque {
        Some(v) => Some(positive_per_joint(env, v, "scaling.torque", n)?),
        None => None,
    };
    Ok(ScalingInput {
        duration: t,
        torque,
    })
}

/// The keys of a fixed shape that the minimum-time profile refuses (it has no grid,
/// no shape to scale, and moves on a joint-space line).
fn refuse_shape_keys(env: &Env, tr: &TrajectorySection) -> anyhow::Result<()> {
    let p = env.problem;
    if let Some(s) = &tr.space {
        if Space::parse(s.get_ref()) != Some(Space::Joint) {
            return Err(unused_key(
                env,
                "trajectory.space",
                s.span(),
                "the minimum-time profile moves on a straight joint-space line",
                "remove `space`, or use a fixed profile (cubic, ...) on a Cartesian path",
            ));
        }
    }
    if let Some(s) = &tr.samples {
        return Err(unused_key(
            env,
            "trajectory.samples",
            s.span(),
            "the minimum-time profile is computed in closed form, without a grid",
            "remove `samples`",
        ));
    }
    if p.doc.scaling.is_some() {
        return Err(p
            .key_error(
                "scaling",
                "the minimum-time profile has no fixed shape to scale",
                Some("remove [scaling], or use a fixed profile (cubic, bang_bang, ...)"),
            )
            .into());
    }
    Ok(())
}
