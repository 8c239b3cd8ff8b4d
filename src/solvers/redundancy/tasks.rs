//! The task kinds: each is a function r = f(q) evaluated over jets, which gives its
//! value r(q), Jacobian J = ∂f/∂q and drift terms (J̇q̇ at the acceleration level,
//! 2J̇q̈ + J̈q̇ at the jerk level) exactly from the robot model; and the right-hand side
//! b of J x = b at the chosen level, with the feedback of closed-loop control.

use super::jet;
use super::{numbers, Level};
use crate::error::InputError;
use crate::model::{ChainKind, JointKind, RobotModel};
use crate::numerics::jet::Jet;
use crate::problem::task::TaskSpec;
use crate::problem::{Env, MatOrDiag, NumOrVec};
use nalgebra::{DMatrix, DVector};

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
}

/// The kinematic context: the model (if any) and the joint coordinates' meaning.
pub struct Kin<'a> {
    pub model: Option<&'a RobotModel>,
    /// q are absolute link angles: q_rel,i = q_i − q_{i−1}.
    pub absolute: bool,
    pub n: usize,
}

impl Kin<'_> {
    /// Relative (model) joint jets from the user's coordinates.
    pub fn model_q(&self, q: &[Jet]) -> Vec<Jet> {
        if !self.absolute {
            return q.to_vec();
        }
        (0..q.len())
            .map(|i| if i == 0 { q[0] } else { q[i] - q[i - 1] })
            .collect()
    }

    /// Evaluates r along the jets q (user coordinates).
    pub fn eval(&self, f: &TaskFn, q: &[Jet]) -> Vec<Jet> {
        match f {
            TaskFn::Linear(c) => (0..c.nrows())
                .map(|i| (0..c.ncols()).fold(Jet::default(), |a, k| a + c[(i, k)] * q[k]))
                .collect(),
            TaskFn::Given(j, _) => (0..j.nrows())
                .map(|i| (0..j.ncols()).fold(Jet::default(), |a, k| a + j[(i, k)] * q[k]))
                .collect(),
            _ => {
                let model = self.model.expect("robot tasks have a model");
                let qm = self.model_q(q);
                match f {
                    TaskFn::Point {
                        body,
                        offset,
                        comps,
                    } => {
                        let p = jet::point(model, &qm, *body, offset);
                        comps.iter().map(|c| p[*c]).collect()
                    }
                    TaskFn::Angle { body } => vec![planar_angle(model, &qm, *body)],
                    TaskFn::Pose => {
                        let last = model.dof() - 1;
                        let p = jet::point(model, &qm, last, &jet::link_tip(model, last));
                        vec![p[0], p[1], planar_angle(model, &qm, last)]
                    }
                    TaskFn::Distance {
                        body,
                        offset,
                        center,
                    } => {
                        let p = jet::point(model, &qm, *body, offset);
                        let d2 = (0..3).fold(Jet::default(), |a, i| {
                            let d = p[i] - Jet::constant(center[i]);
                            a + d * d
                        });
                        vec![d2.sqrt()]
                    }
                    _ => unreachable!(),
                }
            }
        }
    }

    /// r(q).
    pub fn value(&self, f: &TaskFn, q: &[f64]) -> DVector<f64> {
        let z = vec![0.0; q.len()];
        DVector::from_iterator(
            self.out_dim(f),
            self.eval(f, &jet::trajectory(q, &z, &z))
                .iter()
                .map(|x| x.value()),
        )
    }

    fn out_dim(&self, f: &TaskFn) -> usize {
        match f {
            TaskFn::Point { comps, .. } => comps.len(),
            TaskFn::Angle { .. } | TaskFn::Distance { .. } => 1,
            TaskFn::Pose => 3,
            TaskFn::Linear(c) => c.nrows(),
            TaskFn::Given(j, _) => j.nrows(),
        }
    }

    /// The k-th time derivative of r along q + u t + ½ w t².
    pub fn derivative(
        &self,
        f: &TaskFn,
        q: &[f64],
        u: &[f64],
        w: &[f64],
        k: usize,
    ) -> DVector<f64> {
        DVector::from_iterator(
            self.out_dim(f),
            self.eval(f, &jet::trajectory(q, u, w))
                .iter()
                .map(|x| x.derivative(k)),
        )
    }

    /// J(q) = ∂r/∂q, column i = ṙ along q + e_i t.
    pub fn jacobian(&self, f: &TaskFn, q: &[f64]) -> DMatrix<f64> {
        if let TaskFn::Given(j, _) = f {
            return j.clone();
        }
        let n = q.len();
        let z = vec![0.0; n];
        let mut j = DMatrix::zeros(self.out_dim(f), n);
        for i in 0..n {
            let mut e = z.clone();
            e[i] = 1.0;
            j.set_column(i, &self.derivative(f, q, &e, &z, 1));
        }
        j
    }

    /// J̇(q, u) v by polarization of h(u) = J̇(q,u)u (the Hessian of r is symmetric):
    /// `B(u, v) = [h(u + v) − h(u − v)] / 4`.
    pub fn jdot_times(&self, f: &TaskFn, q: &[f64], u: &[f64], v: &[f64]) -> DVector<f64> {
        let z = vec![0.0; q.len()];
        let plus: Vec<f64> = u.iter().zip(v).map(|(a, b)| a + b).collect();
        let minus: Vec<f64> = u.iter().zip(v).map(|(a, b)| a - b).collect();
        (self.derivative(f, q, &plus, &z, 2) - self.derivative(f, q, &minus, &z, 2)) / 4.0
    }
}

/// Absolute angle of a planar body, unwrapped: Σ_{j ≤ body} (offset_j + q_j [revolute]).
fn planar_angle(model: &RobotModel, q: &[Jet], body: usize) -> Jet {
    let mut a = Jet::default();
    for (i, joint) in model.joints.iter().enumerate().take(body + 1) {
        a = a + Jet::constant(joint.pre.r[(1, 0)].atan2(joint.pre.r[(0, 0)]));
        if joint.kind == JointKind::Revolute {
            a = a + joint.axis.z * q[i];
        }
    }
    a
}

/// A task evaluated at the current state.
#[derive(Debug, Clone)]
pub struct Task {
    /// How the report names it, e.g. `position of link 2`.
    pub label: String,
    /// Coordinate names, e.g. `x`, `y`.
    pub rows: Vec<String>,
    /// r(q), when the task is a function of q.
    pub value: Option<DVector<f64>>,
    pub j: DMatrix<f64>,
    /// J̇q̇ (acceleration and jerk levels).
    pub jdot_qdot: Option<DVector<f64>>,
    /// J̇ and J̈q̇ (jerk level).
    pub jdot: Option<DMatrix<f64>>,
    pub jddot_qdot: Option<DVector<f64>>,
    /// The drift at the level: 0, J̇q̇ or 2J̇q̈ + J̈q̇.
    pub drift: DVector<f64>,
    /// The desired derivative at the level (ṙ_d, r̈_d or r⃛_d).
    pub desired: DVector<f64>,
    /// The task error e = r_d − r, when given or computable.
    pub error: Option<DVector<f64>>,
    /// ė = ṙ_d − J q̇ (acceleration and jerk levels, with `velocity` or `kd`).
    pub edot: Option<DVector<f64>>,
    /// ë = r̈_d − (J q̈ + J̇q̇) (jerk level, with `acceleration` or `ka`).
    pub eddot: Option<DVector<f64>>,
    /// J x = b: the desired derivative plus feedback, minus the drift.
    pub b: DVector<f64>,
    /// The function, for gradients that need it.
    pub f: TaskFn,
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

    fn model<'m>(&self, kin: &Kin<'m>) -> Result<&'m RobotModel, InputError> {
        kin.model.ok_or_else(|| {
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

/// The drift terms at the level.
struct Drift {
    drift: DVector<f64>,
    jdot_qdot: Option<DVector<f64>>,
    jdot: Option<DMatrix<f64>>,
    jddot_qdot: Option<DVector<f64>>,
}

/// Builds task `k` (0-based) of the file at the state (q, q̇, q̈).
#[allow(clippy::too_many_arguments)]
pub fn build(
    env: &Env,
    kin: &Kin,
    spec: &TaskSpec,
    k: usize,
    several: bool,
    level: Level,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> anyhow::Result<Task> {
    let ks = Keys {
        env,
        spec,
        k,
        several,
    };
    foreign_keys(&ks)?;
    let (f, label, rows) = function(&ks, kin)?;
    let m = rows.len();
    let j = kin.jacobian(&f, q);
    let value = match f {
        TaskFn::Given(..) => None,
        _ => Some(kin.value(&f, q)),
    };
    defined(kin, &f, q)?;
    let d = drift(kin, &f, level, m, q, qd, qdd);
    level_keys(&ks, level)?;
    let desired = desired(&ks, level, m)?;
    let error = task_error(&ks, m, value.as_ref())?;
    let (kp, kd, ka) = gains(&ks, level, m)?;
    let qd_v = DVector::from_column_slice(qd);
    let edot = (level != Level::Velocity && (spec.velocity.is_some() || kd.is_some()))
        .then(|| lower_desired(&ks, &spec.velocity, "velocity", m).map(|v| v - &j * &qd_v))
        .transpose()?;
    let eddot = (level == Level::Jerk && (spec.acceleration.is_some() || ka.is_some()))
        .then(|| {
            let rdd = &j * DVector::from_column_slice(qdd)
                + d.jdot_qdot.clone().unwrap_or_else(|| DVector::zeros(m));
            lower_desired(&ks, &spec.acceleration, "acceleration", m).map(|a| a - rdd)
        })
        .transpose()?;
    let mut b = &desired - &d.drift;
    if let Some(kp) = &kp {
        let Some(e) = &error else {
            return Err(env
                .problem
                .key_error(
                    &ks.key("kp"),
                    "`kp` needs the task error",
                    Some("add `value` (the desired r_d) or `error` (e = r_d − r)"),
                )
                .into());
        };
        b += kp * e;
    }
    if let (Some(kd), Some(e)) = (&kd, &edot) {
        b += kd * e;
    }
    if let (Some(ka), Some(e)) = (&ka, &eddot) {
        b += ka * e;
    }
    Ok(Task {
        label,
        rows,
        value,
        j,
        jdot_qdot: d.jdot_qdot,
        jdot: d.jdot,
        jddot_qdot: d.jddot_qdot,
        drift: d.drift,
        desired,
        error,
        edot,
        eddot,
        b,
        f,
    })
}

/// The keys that belong to other task kinds.
fn foreign_keys(ks: &Keys) -> Result<(), InputError> {
    let (spec, kind) = (ks.spec, ks.kind());
    ks.forbid(
        spec.center.is_some() && kind != "distance",
        "center",
        "`center` belongs to kind = \"distance\"",
    )?;
    ks.forbid(
        spec.coefficients.is_some() && kind != "linear",
        "coefficients",
        "`coefficients` belongs to kind = \"linear\"",
    )?;
    ks.forbid(
        (spec.jacobian.is_some() || spec.drift.is_some()) && kind != "jacobian",
        if spec.jacobian.is_some() {
            "jacobian"
        } else {
            "drift"
        },
        "`jacobian` and `drift` belong to kind = \"jacobian\"",
    )?;
    ks.forbid(
        spec.components.is_some() && kind != "position",
        "components",
        "`components` selects coordinates of a position task",
    )
}

/// The task function, its label and its coordinate names.
fn function(ks: &Keys, kin: &Kin) -> Result<(TaskFn, String, Vec<String>), InputError> {
    let spec = ks.spec;
    match ks.kind() {
        "position" => position(ks, ks.model(kin)?),
        "pose" => {
            let m = ks.model(kin)?;
            ks.planar_only(m)?;
            let why = "a pose task is the end effector's";
            ks.forbid(spec.link.is_some(), "link", why)?;
            ks.forbid(spec.offset.is_some(), "offset", why)?;
            let rows = vec!["x".into(), "y".into(), "φ".into()];
            Ok((TaskFn::Pose, "end-effector pose".into(), rows))
        }
        "angle" => {
            let m = ks.model(kin)?;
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
        "distance" => distance(ks, ks.model(kin)?),
        "linear" => linear(ks, kin.n),
        "jacobian" => given(ks, kin.n),
        other => Err(ks.env.problem.error(
            &ks.key("kind"),
            spec.kind.span(),
            format!("unknown task kind `{other}`"),
            Some("use one of: position, pose, angle, distance, linear, jacobian".into()),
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

/// Whether ρ = ‖p − c‖ is at its centre up to rounding (relative to the sizes involved),
/// where it is not differentiable.
pub fn at_centre(rho: f64, scale: f64) -> bool {
    rho <= 1e-9 * scale || rho == 0.0
}

/// The size of the chain up to a point of `body` [m]: Σ ‖link offsets‖ + |q| of the
/// prismatic joints + ‖offset‖, the scale rounding in the point's position is relative to.
pub fn chain_size(model: &RobotModel, q: &[f64], body: usize, offset: &[f64; 3]) -> f64 {
    let links: f64 = model
        .joints
        .iter()
        .zip(q)
        .take(body + 1)
        .map(|(j, qi)| {
            let slide = if j.kind == JointKind::Prismatic {
                qi.abs()
            } else {
                0.0
            };
            j.pre.p.norm() + j.post.p.norm() + slide
        })
        .sum();
    links + offset.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// A task must be differentiable at q: a distance task is not at its centre (ρ = 0).
fn defined(kin: &Kin, f: &TaskFn, q: &[f64]) -> anyhow::Result<()> {
    let TaskFn::Distance {
        body,
        offset,
        center,
    } = f
    else {
        return Ok(());
    };
    let Some(model) = kin.model else {
        return Ok(());
    };
    let z = vec![0.0; q.len()];
    let qm = kin.model_q(&jet::trajectory(q, &z, &z));
    let p: Vec<f64> = jet::point(model, &qm, *body, offset)
        .iter()
        .map(|x| x.value())
        .collect();
    let d = (0..3)
        .map(|i| (p[i] - center[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    let size = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let scale = size(&p) + size(center) + chain_size(model, &qm_values(&qm), *body, offset);
    if !at_centre(d, scale) {
        return Ok(());
    }
    Err(crate::error::unsolvable(
        format!(
            "the point of the distance task is at its centre (ρ = 0 up to rounding: ‖p − c‖ = \
             {d:.3e} m at q = {q:?}): ρ is not differentiable there, J = ∂ρ/∂q is undefined"
        ),
        Some("choose a configuration away from the centre, or use a position task".into()),
    ))
}

fn qm_values(q: &[Jet]) -> Vec<f64> {
    q.iter().map(|x| x.value()).collect()
}

/// J̇q̇ at the acceleration level; 2J̇q̈ + J̈q̇ (with J̇ and J̈q̇) at the jerk level; the
/// given drift of a `jacobian` task.
fn drift(
    kin: &Kin,
    f: &TaskFn,
    level: Level,
    m: usize,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> Drift {
    let zero = vec![0.0; q.len()];
    let given = match f {
        TaskFn::Given(_, d) => Some(d.clone()),
        _ => None,
    };
    let mut out = Drift {
        drift: DVector::zeros(m),
        jdot_qdot: None,
        jdot: None,
        jddot_qdot: None,
    };
    match (level, given) {
        (Level::Velocity, _) => {}
        (Level::Acceleration, g) => {
            let h = g.unwrap_or_else(|| kin.derivative(f, q, qd, &zero, 2));
            out.jdot_qdot = Some(h.clone());
            out.drift = h;
        }
        (Level::Jerk, Some(d)) => out.drift = d,
        (Level::Jerk, None) => {
            let total = kin.derivative(f, q, qd, qdd, 3);
            let mut jd = DMatrix::zeros(m, q.len());
            for i in 0..q.len() {
                let mut e = zero.clone();
                e[i] = 1.0;
                jd.set_column(i, &kin.jdot_times(f, q, qd, &e));
            }
            let qdd_v = DVector::from_column_slice(qdd);
            out.jddot_qdot = Some(&total - 2.0 * (&jd * &qdd_v));
            out.jdot_qdot = Some(kin.derivative(f, q, qd, &zero, 2));
            out.jdot = Some(jd);
            out.drift = total;
        }
    }
    out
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

/// A lower-level desired value (ṙ_d or r̈_d), zero when not given.
fn lower_desired(
    ks: &Keys,
    v: &Option<NumOrVec>,
    name: &str,
    m: usize,
) -> Result<DVector<f64>, InputError> {
    match v {
        Some(v) => ks.numbers(v, name, m),
        None => Ok(DVector::zeros(m)),
    }
}

/// e = r_d − r from `value`, or `error` itself.
fn task_error(
    ks: &Keys,
    m: usize,
    value: Option<&DVector<f64>>,
) -> Result<Option<DVector<f64>>, InputError> {
    let spec = ks.spec;
    match (&spec.error, &spec.value, value) {
        (Some(e), Some(_), _) => Err(ks.env.problem.error(
            &ks.key("error"),
            e.span(),
            "give either `value` (r_d) or `error` (e = r_d − r), not both",
            None,
        )),
        (Some(e), None, _) => Ok(Some(ks.numbers(e, "error", m)?)),
        (None, Some(v), Some(r)) => Ok(Some(ks.numbers(v, "value", m)? - r)),
        _ => Ok(None),
    }
}

/// The square matrices of one gain (scalar, diagonal or full).
type Gain = Option<DMatrix<f64>>;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algorithms::kinematics;
    use crate::model::build::{dh, DhConvention, DhLink};
    use nalgebra::{Matrix3, Vector3};

    fn robot() -> RobotModel {
        let link = |kind, a: f64, alpha: f64, d: f64| DhLink {
            kind,
            a,
            alpha,
            d,
            theta: 0.0,
            mass: 1.0,
            com: Vector3::zeros(),
            inertia: Matrix3::identity(),
        };
        dh(
            &[
                link(JointKind::Revolute, 0.3, std::f64::consts::FRAC_PI_2, 0.4),
                link(JointKind::Revolute, 0.7, 0.0, 0.0),
                link(JointKind::Prismatic, 0.0, -std::f64::consts::FRAC_PI_2, 0.2),
                link(JointKind::Revolute, 0.5, 0.3, 0.1),
            ],
            DhConvention::Standard,
            Vector3::new(0.0, 0.0, -9.81),
            Vector3::new(0.1, 0.05, 0.2),
        )
    }

    /// The jets agree with the geometric Jacobian and the Newton–Euler-style J̇q̇ of
    /// `kinematics` (two independent computations), to 1e−12.
    #[test]
    fn jets_match_the_geometric_jacobian_and_jdot_qdot() {
        let m = robot();
        let kin = Kin {
            model: Some(&m),
            absolute: false,
            n: 4,
        };
        let last = m.dof() - 1;
        let f = TaskFn::Point {
            body: last,
            offset: [m.tool.p.x, m.tool.p.y, m.tool.p.z],
            comps: vec![0, 1, 2],
        };
        let q = [0.3, -0.7, 0.25, 1.1];
        let qd = [0.4, -1.2, 0.3, 0.9];
        let qv = DVector::from_column_slice(&q);
        let jg = kinematics::jacobian(&m, &qv);
        let j = kin.jacobian(&f, &q);
        for r in 0..3 {
            for c in 0..4 {
                assert!((j[(r, c)] - jg.linear[(r, c)]).abs() < 1e-12);
            }
        }
        let (a, _) = kinematics::jdot_qdot(&m, &qv, &DVector::from_column_slice(&qd));
        let h = kin.derivative(&f, &q, &qd, &[0.0; 4], 2);
        for r in 0..3 {
            assert!((h[r] - a[r]).abs() < 1e-12);
        }
        // The jerk drift against a central difference of p̈ = J q̈ + J̇q̇ along the motion.
        let qdd = [0.5, 0.2, -0.4, 0.7];
        let drift = kin.derivative(&f, &q, &qd, &qdd, 3);
        let dt = 1e-4;
        let pdd = |t: f64| {
            let qt: Vec<f64> = (0..4)
                .map(|i| q[i] + qd[i] * t + 0.5 * qdd[i] * t * t)
                .collect();
            let vt: Vec<f64> = (0..4).map(|i| qd[i] + qdd[i] * t).collect();
            kin.derivative(&f, &qt, &vt, &qdd, 2)
        };
        let fd = (pdd(dt) - pdd(-dt)) / (2.0 * dt);
        assert!((&fd - &drift).norm() < 1e-6, "{fd} vs {drift}");
    }
}
