//! `[objective] schemes = [...]`: the redundancy-resolution schemes of the course, run
//! side by side on the same tasks at one level (x = q̇, q̈ or q⃛, J x = b):
//!
//! | scheme | command |
//! |---|---|
//! | `pseudoinverse` | x = J# b (all listed tasks stacked) |
//! | `weighted`, `inertia_weighted`, `absolute_weighted` | x = J_W# b, W user, M(q) (minimum kinetic energy at the velocity level) or TᵀT |
//! | `damped` | x = Jᵀ(J Jᵀ + μ² I)⁻¹ b, error μ²(J Jᵀ + μ² I)⁻¹ b |
//! | `null_space` | x = J# b + (I − J#J) x₀, x₀ = ±α∇H, a given vector, −K_v q̇ |
//! | `task_scaling` | x = k J# b + (I − J#J) x₀, the largest k ≤ 1 within the bounds |
//! | `task_priority` | Siciliano–Slotine: x_k = x_{k−1} + (J_k P_{A,k−1})# (b_k − J_k x_{k−1}) |
//! | `task_priority_simplified` | x = Σ_k P_{A,k−1} J_k# b_k |
//! | `extended_jacobian` | x = J_E⁻¹ b_E (task augmentation, J_E square) |
//! | `reduced_gradient` | q̇_b = ±α (∇_b H − (J_a⁻¹J_b)ᵀ ∇_a H), q̇_a = J_a⁻¹(b − J_b q̇_b) |
//! | `sns` | saturation in the null space under the joint bounds of the level |

use super::linalg::{self, pinv, sigma_min, stack_rows, stack_vecs};
use super::sns;
use super::tasks::{self, Kin, Task, TaskFn};
use super::{Level, SINGULAR_RATIO};
use crate::dynamics;
use crate::error::{unsolvable, InputError};
use crate::model::{ChainKind, JointKind, RobotModel};
use crate::problem::task::{BoundsSpec, GradientSpec, SchemeSpec};
use crate::problem::{robot, Env, MatOrDiag, NumVec, ObjectiveSection, TaskSection};
use crate::report::{Cell, Report, Section, Table, Value};
use crate::solvers::key_error;
use nalgebra::{DMatrix, DVector};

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

fn hint_schemes() -> String {
    format!(
        "use one or more of: {}",
        SCHEMES.iter().map(|s| s.0).collect::<Vec<_>>().join(", ")
    )
}

fn mat(m: &DMatrix<f64>) -> Value {
    Value::Matrix(
        (0..m.nrows())
            .map(|i| (0..m.ncols()).map(|j| clean(m[(i, j)])).collect())
            .collect(),
    )
}

fn vecv(v: &DVector<f64>) -> Value {
    Value::Vector(v.iter().map(|x| clean(*x)).collect())
}

/// Rounding dust (|x| < 1e−13) printed as zero.
fn clean(x: f64) -> f64 {
    if x.abs() < 1e-13 {
        0.0
    } else {
        x
    }
}

/// A lower and an upper bound per joint.
type Pair = (DVector<f64>, DVector<f64>);

/// The joint bounds at the level.
struct Bounds {
    lower: DVector<f64>,
    upper: DVector<f64>,
}

/// Everything the schemes share.
struct Ctx<'a> {
    env: &'a Env<'a>,
    obj: &'a ObjectiveSection,
    level: Level,
    n: usize,
    q: DVector<f64>,
    qd: DVector<f64>,
    model: Option<RobotModel>,
    absolute: bool,
    tasks: Vec<Task>,
    /// The null-space command x₀ and the objective gradient, when given.
    x0: Option<DVector<f64>>,
    gradient: Option<Gradient>,
    bounds: Option<Bounds>,
}

/// H(q), ∇H and the signed step (x₀ = step ∇H).
struct Gradient {
    name: String,
    h: f64,
    grad: DVector<f64>,
    step: f64,
}

/// One scheme's outcome.
struct Outcome {
    x: DVector<f64>,
    items: Vec<(String, String, Value)>,
    notes: Vec<String>,
    tables: Vec<Table>,
}

impl Outcome {
    fn new(x: DVector<f64>) -> Self {
        Outcome {
            x,
            items: Vec::new(),
            notes: Vec::new(),
            tables: Vec::new(),
        }
    }
    fn item(&mut self, key: &str, label: &str, v: Value) {
        self.items.push((key.into(), label.into(), v));
    }
}

/// The entry point of the `schemes` form.
pub fn solve(
    env: &Env,
    task: &TaskSection,
    obj: &ObjectiveSection,
    schemes: &toml::Spanned<Vec<SchemeSpec>>,
) -> anyhow::Result<Report> {
    let p = env.problem;
    let level = match &obj.level {
        None => Level::Acceleration,
        Some(l) => match l.get_ref().as_str() {
            "velocity" => Level::Velocity,
            "acceleration" => Level::Acceleration,
            "jerk" => Level::Jerk,
            other => {
                return Err(p
                    .error(
                        "objective.level",
                        l.span(),
                        format!("unknown level `{other}`"),
                        Some("use \"velocity\", \"acceleration\" or \"jerk\"".into()),
                    )
                    .into())
            }
        },
    };
    let model = match &p.doc.robot {
        Some(r) => Some(robot::build(env, r)?),
        None => None,
    };
    let all_given = task.tasks.iter().all(|t| t.kind.get_ref() == "jacobian");
    if model.is_none() && !all_given {
        return Err(p.require(&p.doc.robot, "robot").unwrap_err().into());
    }
    let conf = &p.doc.configuration;
    let n = match (&model, conf, task.tasks[0].jacobian.as_ref()) {
        (Some(m), _, _) => m.dof(),
        (None, Some(c), _) => c.q.get_ref().len(),
        (None, None, Some(j)) => match j {
            crate::problem::MatOrDiag::Full(rows, _) => rows.first().map_or(0, Vec::len),
            crate::problem::MatOrDiag::Diagonal(r, _) => r.len(),
            crate::problem::MatOrDiag::Scalar(_) => 1,
        },
        (None, None, None) => 0,
    };
    let vec_or_zero = |v: &Option<NumVec>, key: &str| -> Result<DVector<f64>, InputError> {
        Ok(match v {
            Some(v) => DVector::from_vec(env.vec(v, key, Some(n))?),
            None => DVector::zeros(n),
        })
    };
    let (q, qd, qdd) = match conf {
        Some(c) => {
            if let (Some(v), false) = (&c.qddot, level == Level::Jerk) {
                return Err(p
                    .error(
                        "configuration.qddot",
                        v.span(),
                        format!(
                            "q̈ is the command or unused at the {} level; it cannot be given",
                            level.name()
                        ),
                        Some("remove `qddot` (it is a state only at the jerk level)".into()),
                    )
                    .into());
            }
            (
                DVector::from_vec(env.vec(&c.q, "configuration.q", Some(n))?),
                vec_or_zero(&c.qdot, "configuration.qdot")?,
                vec_or_zero(&c.qddot, "configuration.qddot")?,
            )
        }
        None if model.is_some() => {
            return Err(p.require(conf, "configuration").unwrap_err().into());
        }
        None => (DVector::zeros(n), DVector::zeros(n), DVector::zeros(n)),
    };
    if level == Level::Jerk && conf.as_ref().is_some_and(|c| c.qddot.is_none()) {
        return Err(key_error(
            p,
            "configuration.qddot",
            "the jerk level needs the current q̈",
            Some("add qddot = [...] to [configuration]"),
        )
        .into());
    }
    let absolute = match &obj.coordinates {
        None => false,
        Some(c) => match c.get_ref().as_str() {
            "relative" => false,
            "absolute" => {
                let ok = model.as_ref().is_some_and(|m| {
                    m.chain == ChainKind::Planar
                        && m.joints.iter().all(|j| j.kind == JointKind::Revolute)
                });
                if !ok {
                    return Err(p
                        .error(
                            "objective.coordinates",
                            c.span(),
                            "absolute link angles need a planar chain of revolute joints",
                            Some("remove `coordinates`".into()),
                        )
                        .into());
                }
                true
            }
            other => {
                return Err(p
                    .error(
                        "objective.coordinates",
                        c.span(),
                        format!("unknown coordinates `{other}`"),
                        Some("use \"relative\" (DH/joint angles) or \"absolute\"".into()),
                    )
                    .into())
            }
        },
    };
    let kin = Kin {
        model: model.as_ref(),
        absolute,
        n,
    };
    let several = task.tasks.len() > 1;
    let mut built = Vec::new();
    for (k, spec) in task.tasks.iter().enumerate() {
        built.push(tasks::build(
            env,
            &kin,
            spec,
            k,
            several,
            level,
            q.as_slice(),
            qd.as_slice(),
            qdd.as_slice(),
        )?);
    }
    let mut ctx = Ctx {
        env,
        obj,
        level,
        n,
        q,
        qd,
        model,
        absolute,
        tasks: built,
        x0: None,
        gradient: None,
        bounds: None,
    };
    ctx.gradient = match &obj.gradient {
        Some(g) => Some(gradient(&ctx, g)?),
        None => None,
    };
    ctx.x0 = null_vector(&ctx)?;
    ctx.bounds = match &obj.bounds {
        Some(b) => bounds(&ctx, b)?,
        None => None,
    };
    if let Some(d) = &obj.decomposition {
        if !schemes
            .get_ref()
            .iter()
            .any(|s| s.scheme == "reduced_gradient")
        {
            return Err(p
                .error(
                    "objective.decomposition",
                    d.span(),
                    "`decomposition` is used by the reduced_gradient scheme only",
                    Some("add \"reduced_gradient\" to `schemes` or remove the key".into()),
                )
                .into());
        }
    }
    run(&ctx, schemes)
}

/// Mass matrix in the user's coordinates: M_abs = T⁻ᵀ M T⁻¹ for absolute angles.
fn mass_matrix(ctx: &Ctx) -> Option<DMatrix<f64>> {
    let m = ctx.model.as_ref()?;
    if m.bodies.iter().all(|b| b.mass == 0.0) {
        return None;
    }
    let qm = model_q(ctx, &ctx.q);
    let mm = dynamics::mass_matrix(m, &qm);
    Some(match t_inv(ctx) {
        Some(ti) => ti.transpose() * mm * &ti,
        None => mm,
    })
}

/// T⁻¹ (q_rel = T⁻¹ q_abs) for absolute coordinates.
fn t_inv(ctx: &Ctx) -> Option<DMatrix<f64>> {
    ctx.absolute.then(|| {
        DMatrix::from_fn(ctx.n, ctx.n, |i, k| {
            if i == k {
                1.0
            } else if k + 1 == i {
                -1.0
            } else {
                0.0
            }
        })
    })
}

fn model_q(ctx: &Ctx, q: &DVector<f64>) -> DVector<f64> {
    match t_inv(ctx) {
        Some(ti) => ti * q,
        None => q.clone(),
    }
}

/// The objective H of `[objective.gradient]` and its gradient (user coordinates).
fn gradient(ctx: &Ctx, g: &GradientSpec) -> anyhow::Result<Gradient> {
    let env = ctx.env;
    let p = env.problem;
    let n = ctx.n;
    let name = g.function.get_ref().as_str();
    let step = match &g.step {
        Some(s) => {
            let v = env.num(s, "objective.gradient.step")?;
            if v <= 0.0 {
                return Err(p
                    .error(
                        "objective.gradient.step",
                        s.span.clone(),
                        "the step α must be > 0",
                        Some("choose the direction with `sense`".into()),
                    )
                    .into());
            }
            v
        }
        None => 1.0,
    };
    let sign = match g.sense.get_ref().as_str() {
        "maximize" => 1.0,
        "minimize" => -1.0,
        other => {
            return Err(p
                .error(
                    "objective.gradient.sense",
                    g.sense.span(),
                    format!("unknown sense `{other}`"),
                    Some("use \"maximize\" (x₀ = α∇H) or \"minimize\" (x₀ = −α∇H)".into()),
                )
                .into())
        }
    };
    let unused = |present: bool, key: &str| -> Result<(), InputError> {
        if present {
            return Err(key_error(
                p,
                &format!("objective.gradient.{key}"),
                format!("`{key}` is not used by H = {name}"),
                None,
            ));
        }
        Ok(())
    };
    let need_model = || -> Result<&RobotModel, InputError> {
        ctx.model.as_ref().ok_or_else(|| {
            p.error(
                "objective.gradient.function",
                g.function.span(),
                format!("H = {name} needs a [robot] section"),
                None,
            )
        })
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
    let (h, grad) = match name {
        "joint_range" => {
            let b = ctx.obj.bounds.as_ref();
            let (Some(lo), Some(hi)) = (
                b.and_then(|b| b.q_min.as_ref()),
                b.and_then(|b| b.q_max.as_ref()),
            ) else {
                return Err(key_error(
                    p,
                    "objective.bounds.q_min",
                    "H = joint_range needs the joint ranges",
                    Some("add q_min = [...] and q_max = [...] to [objective.bounds]"),
                )
                .into());
            };
            let lo = env.vec(lo, "objective.bounds.q_min", Some(n))?;
            let hi = env.vec(hi, "objective.bounds.q_max", Some(n))?;
            let mut h = 0.0;
            let mut grad = DVector::zeros(n);
            for i in 0..n {
                let range = hi[i] - lo[i];
                if range <= 0.0 {
                    return Err(key_error(
                        p,
                        "objective.bounds.q_max",
                        format!("joint {}: q_max must exceed q_min", i + 1),
                        None,
                    )
                    .into());
                }
                let mid = 0.5 * (lo[i] + hi[i]);
                let r = (ctx.q[i] - mid) / range;
                h += r * r / (2.0 * n as f64);
                grad[i] = (ctx.q[i] - mid) / (n as f64 * range * range);
            }
            (h, grad)
        }
        "manipulability" => {
            need_model()?;
            let k = match &g.task {
                None => 0,
                Some(t) => {
                    let v = *t.get_ref();
                    if v < 1 || v as usize > ctx.tasks.len() {
                        return Err(p
                            .error(
                                "objective.gradient.task",
                                t.span(),
                                format!("task {v} does not exist"),
                                Some(format!("give a task from 1 to {}", ctx.tasks.len())),
                            )
                            .into());
                    }
                    v as usize - 1
                }
            };
            let f = &ctx.tasks[k].f;
            let kin = Kin {
                model: ctx.model.as_ref(),
                absolute: ctx.absolute,
                n,
            };
            let q = ctx.q.as_slice();
            let j = kin.jacobian(f, q);
            let jjt = &j * j.transpose();
            let det = jjt.determinant();
            let Some(inv) = jjt.clone().try_inverse().filter(|_| det > 0.0) else {
                return Err(unsolvable(
                    "the manipulability gradient is undefined at a singularity (det J Jᵀ = 0)",
                    None,
                ));
            };
            let h = det.sqrt();
            // ∂H/∂q_k = H tr((J Jᵀ)⁻¹ (∂J/∂q_k) Jᵀ), ∂J/∂q_k e_i = J̇(q, e_k) e_i.
            let mut grad = DVector::zeros(n);
            for kk in 0..n {
                let mut dj = DMatrix::zeros(j.nrows(), n);
                let mut ek = vec![0.0; n];
                ek[kk] = 1.0;
                for i in 0..n {
                    let mut ei = vec![0.0; n];
                    ei[i] = 1.0;
                    dj.set_column(i, &kin.jdot_times(f, q, &ek, &ei));
                }
                grad[kk] = h * (&inv * &dj * j.transpose()).trace();
            }
            (h, grad)
        }
        "obstacle" => {
            let m = need_model()?;
            let Some(c) = &g.obstacle else {
                return Err(key_error(
                    p,
                    "objective.gradient.obstacle",
                    "H = obstacle needs the obstacle centre",
                    Some("add obstacle = [x, y] (planar) or [x, y, z]"),
                )
                .into());
            };
            let dim = if m.chain == ChainKind::Planar { 2 } else { 3 };
            let c = env.vec(c, "objective.gradient.obstacle", Some(dim))?;
            let body = match &g.link {
                None => m.dof() - 1,
                Some(l) => {
                    let v = *l.get_ref();
                    if v < 1 || v as usize > m.dof() {
                        return Err(p
                            .error(
                                "objective.gradient.link",
                                l.span(),
                                format!("link {v} does not exist"),
                                Some(format!("give a link from 1 to {}", m.dof())),
                            )
                            .into());
                    }
                    v as usize - 1
                }
            };
            let offset = tasks::offset_point(env, m, body, &g.offset, "objective.gradient.offset")?;
            let comps: Vec<usize> = (0..dim).collect();
            let f = TaskFn::Point {
                body,
                offset,
                comps,
            };
            let kin = Kin {
                model: ctx.model.as_ref(),
                absolute: ctx.absolute,
                n,
            };
            let pm = kin.value(&f, ctx.q.as_slice());
            let jm = kin.jacobian(&f, ctx.q.as_slice());
            let d = pm - DVector::from_vec(c);
            let dist = d.norm();
            if dist == 0.0 {
                return Err(unsolvable(
                    "the robot point is at the obstacle centre",
                    None,
                ));
            }
            let r = match &g.radius {
                Some(r) => env.num(r, "objective.gradient.radius")?,
                None => 0.0,
            };
            (dist - r, jm.transpose() * (d / dist))
        }
        "potential_energy" => {
            let m = need_model()?;
            let qm = model_q(ctx, &ctx.q);
            let u = dynamics::potential_energy(m, &qm);
            let g_rel = dynamics::gravity(m, &qm);
            let grad = match t_inv(ctx) {
                Some(ti) => ti.transpose() * g_rel,
                None => g_rel,
            };
            (u, grad)
        }
        other => {
            return Err(p
                .error(
                    "objective.gradient.function",
                    g.function.span(),
                    format!("unknown objective function `{other}`"),
                    Some(
                        "use manipulability, joint_range, obstacle or potential_energy \
                     (or give a vector as [objective] null_space)"
                            .into(),
                    ),
                )
                .into())
        }
    };
    Ok(Gradient {
        name: name.into(),
        h,
        grad,
        step: sign * step,
    })
}

/// x₀ = step ∇H + null_space − K_v q̇ (acceleration level), when any is given.
fn null_vector(ctx: &Ctx) -> Result<Option<DVector<f64>>, InputError> {
    let env = ctx.env;
    let n = ctx.n;
    let mut x0: Option<DVector<f64>> = ctx.gradient.as_ref().map(|g| &g.grad * g.step);
    if let Some(v) = &ctx.obj.null_space {
        let v = DVector::from_vec(env.vec(v, "objective.null_space", Some(n))?);
        x0 = Some(x0.map_or(v.clone(), |x| x + v));
    }
    if let Some(kv) = &ctx.obj.null_space_damping {
        if ctx.level != Level::Acceleration {
            return Err(env.problem.error(
                "objective.null_space_damping",
                kv.span(),
                "null-space damping −K_v q̇ is an acceleration-level term",
                Some("remove it or set level = \"acceleration\"".into()),
            ));
        }
        let k = env.square(kv, "objective.null_space_damping", n)?;
        let k = DMatrix::from_fn(n, n, |i, c| k[i][c]);
        let v = -(k * &ctx.qd);
        x0 = Some(x0.map_or(v.clone(), |x| x + v));
    }
    Ok(x0)
}

/// The joint bounds on the command at the level.
fn bounds(ctx: &Ctx, b: &BoundsSpec) -> Result<Option<Bounds>, InputError> {
    let env = ctx.env;
    let p = env.problem;
    let n = ctx.n;
    let v = |x: &Option<NumVec>, key: &str| -> Result<Option<DVector<f64>>, InputError> {
        x.as_ref()
            .map(|x| {
                env.vec(x, &format!("objective.bounds.{key}"), Some(n))
                    .map(DVector::from_vec)
            })
            .transpose()
    };
    let pair = |sym: &Option<NumVec>,
                lo: &Option<NumVec>,
                hi: &Option<NumVec>,
                name: &str|
     -> Result<Option<Pair>, InputError> {
        let s = v(sym, name)?;
        let l = v(lo, &format!("{name}_min"))?;
        let h = v(hi, &format!("{name}_max"))?;
        if let Some(s) = &s {
            if l.is_some() || h.is_some() {
                return Err(key_error(
                    p,
                    &format!("objective.bounds.{name}"),
                    format!("give `{name}` (symmetric) or `{name}_min`/`{name}_max`, not both"),
                    None,
                ));
            }
            if s.iter().any(|x| *x < 0.0) {
                return Err(key_error(
                    p,
                    &format!("objective.bounds.{name}"),
                    "a symmetric bound must be ≥ 0",
                    None,
                ));
            }
            return Ok(Some((-s.clone(), s.clone())));
        }
        match (l, h) {
            (None, None) => Ok(None),
            (l, h) => Ok(Some((
                l.unwrap_or_else(|| DVector::from_element(n, f64::NEG_INFINITY)),
                h.unwrap_or_else(|| DVector::from_element(n, f64::INFINITY)),
            ))),
        }
    };
    let range = match (v(&b.q_min, "q_min")?, v(&b.q_max, "q_max")?) {
        (None, None) => None,
        (l, h) => Some((
            l.unwrap_or_else(|| DVector::from_element(n, f64::NEG_INFINITY)),
            h.unwrap_or_else(|| DVector::from_element(n, f64::INFINITY)),
        )),
    };
    let vel = pair(&b.qdot, &b.qdot_min, &b.qdot_max, "qdot")?;
    let acc = pair(&b.qddot, &b.qddot_min, &b.qddot_max, "qddot")?;
    let tc = match &b.sampling_time {
        Some(t) => {
            let x = env.num(t, "objective.bounds.sampling_time")?;
            if x <= 0.0 {
                return Err(p.error(
                    "objective.bounds.sampling_time",
                    t.span.clone(),
                    "the sampling time must be > 0",
                    None,
                ));
            }
            Some(x)
        }
        None => None,
    };
    let violated = |what: &str, i: usize, x: f64, lo: f64, hi: f64| -> InputError {
        key_error(
            p,
            "objective.bounds",
            format!(
                "joint {}: the current {what} {x:.6} already violates its bound [{lo}, {hi}]",
                i + 1
            ),
            Some("the state must satisfy the bounds; check [configuration] and the bounds"),
        )
    };
    let (mut lo, mut hi) = match ctx.level {
        Level::Velocity => match vel.clone() {
            Some(v) => v,
            None => return Ok(None),
        },
        Level::Acceleration => match (&acc, &vel, tc) {
            (Some(a), _, _) => a.clone(),
            (None, Some(_), Some(_)) => (
                DVector::from_element(n, f64::NEG_INFINITY),
                DVector::from_element(n, f64::INFINITY),
            ),
            _ => return Ok(None),
        },
        Level::Jerk => return Ok(None),
    };
    if let (Some(tc), Some((qlo, qhi))) = (tc, &range) {
        for i in 0..n {
            let qi = ctx.q[i];
            if qi < qlo[i] - 1e-12 || qi > qhi[i] + 1e-12 {
                return Err(violated("position", i, qi, qlo[i], qhi[i]));
            }
            match ctx.level {
                Level::Velocity => {
                    lo[i] = lo[i].max((qlo[i] - qi) / tc);
                    hi[i] = hi[i].min((qhi[i] - qi) / tc);
                }
                _ => {
                    let w = ctx.qd[i] * tc;
                    lo[i] = lo[i].max(2.0 * (qlo[i] - qi - w) / (tc * tc));
                    hi[i] = hi[i].min(2.0 * (qhi[i] - qi - w) / (tc * tc));
                }
            }
        }
    }
    if ctx.level == Level::Acceleration {
        if let (Some((vlo, vhi)), Some(tc)) = (&vel, tc) {
            for i in 0..n {
                let v = ctx.qd[i];
                if v < vlo[i] - 1e-12 || v > vhi[i] + 1e-12 {
                    return Err(violated("velocity", i, v, vlo[i], vhi[i]));
                }
                lo[i] = lo[i].max((vlo[i] - v) / tc);
                hi[i] = hi[i].min((vhi[i] - v) / tc);
            }
        }
    }
    for i in 0..n {
        if lo[i] > 0.0 || hi[i] < 0.0 {
            return Err(key_error(
                p,
                "objective.bounds",
                format!(
                    "joint {}: the bounds on {} at this state, [{:.6}, {:.6}], exclude zero: \
                     the state already violates a bound",
                    i + 1,
                    ctx.level.symbol(),
                    lo[i],
                    hi[i]
                ),
                Some("the state must satisfy the bounds; check [configuration] and the bounds"),
            ));
        }
    }
    Ok(Some(Bounds {
        lower: lo,
        upper: hi,
    }))
}

/// The tasks a scheme uses (0-based), validated.
fn selection(
    ctx: &Ctx,
    spec: &SchemeSpec,
    key: &str,
    span: std::ops::Range<usize>,
) -> Result<Vec<usize>, InputError> {
    let nt = ctx.tasks.len();
    match &spec.tasks {
        None => Ok((0..nt).collect()),
        Some(list) => {
            let mut out = Vec::new();
            for t in list {
                if *t < 1 || *t as usize > nt || out.contains(&(*t as usize - 1)) {
                    return Err(ctx.env.problem.error(
                        &format!("{key}.tasks"),
                        span,
                        format!("task {t} does not exist or is listed twice"),
                        Some(format!("list distinct tasks from 1 to {nt}")),
                    ));
                }
                out.push(*t as usize - 1);
            }
            if out.is_empty() {
                return Err(ctx.env.problem.error(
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

fn stacked(ctx: &Ctx, sel: &[usize]) -> (DMatrix<f64>, DVector<f64>) {
    let js: Vec<&DMatrix<f64>> = sel.iter().map(|k| &ctx.tasks[*k].j).collect();
    let bs: Vec<&DVector<f64>> = sel.iter().map(|k| &ctx.tasks[*k].b).collect();
    (stack_rows(&js, ctx.n), stack_vecs(&bs))
}

fn run(ctx: &Ctx, schemes: &toml::Spanned<Vec<SchemeSpec>>) -> anyhow::Result<Report> {
    let p = ctx.env.problem;
    let list = schemes.get_ref();
    if list.is_empty() {
        return Err(p
            .error(
                "objective.schemes",
                schemes.span(),
                "no scheme given",
                Some(hint_schemes()),
            )
            .into());
    }
    let n = ctx.n;
    let sym = ctx.level.symbol();
    let several = ctx.tasks.len() > 1;
    let mut report = Report::default();

    // The tasks.
    let mut tsec = Section::new("tasks", "Tasks");
    for (k, t) in ctx.tasks.iter().enumerate() {
        let (s, lab) = task_suffix(several, k);
        tsec.notes.push(format!(
            "task{}: {} ({})",
            if several {
                format!(" {}", k + 1)
            } else {
                String::new()
            },
            t.label,
            t.rows.join(", ")
        ));
        if let Some(r) = &t.value {
            tsec.push(&format!("r{s}"), &format!("r{lab}(q)"), vecv(r));
        }
        tsec.push(&format!("J{s}"), &format!("J{lab}(q)"), mat(&t.j));
        if let Some(h) = &t.jdot_qdot {
            tsec.push(&format!("Jdot_qdot{s}"), &format!("J̇{lab} q̇"), vecv(h));
        }
        if let Some(jd) = &t.jdot {
            tsec.push(&format!("Jdot{s}"), &format!("J̇{lab}(q, q̇)"), mat(jd));
        }
        if let Some(h) = &t.jddot_qdot {
            tsec.push(&format!("Jddot_qdot{s}"), &format!("J̈{lab} q̇"), vecv(h));
        }
        if ctx.level == Level::Jerk {
            tsec.push(
                &format!("drift{s}"),
                &format!("2J̇{lab}q̈ + J̈{lab}q̇"),
                vecv(&t.drift),
            );
        }
        if let Some(e) = &t.error {
            tsec.push(&format!("e{s}"), &format!("e{lab} = r_d − r"), vecv(e));
        }
        tsec.push(
            &format!("b{s}"),
            &format!("b{lab} (J{lab} {sym} = b{lab})"),
            vecv(&t.b),
        );
        tsec.push(
            &format!("sigma_min{s}"),
            &format!("σ_min(J{lab})"),
            Value::Scalar(clean(sigma_min(&t.j))),
        );
    }
    let all: Vec<usize> = (0..ctx.tasks.len()).collect();
    let (j_all, _) = stacked(ctx, &all);
    let rank_all = pinv(&j_all).1;
    if several {
        tsec.push("J", "J_E = [J1; J2; …]", mat(&j_all));
        tsec.push(
            "sigma_min",
            "σ_min(J_E)",
            Value::Scalar(clean(sigma_min(&j_all))),
        );
    }
    tsec.push(
        "rank",
        if several { "rank J_E" } else { "rank J" },
        Value::Int(rank_all as i64),
    );
    if rank_all < j_all.nrows() {
        tsec.notes.push(format!(
            "the (stacked) task Jacobian is singular: rank {rank_all} < {} rows",
            j_all.nrows()
        ));
    }
    report.sections.push(tsec);

    let mass = mass_matrix(ctx);
    if let Some(m) = &mass {
        let mut d = Section::new("dynamics", "Dynamics");
        d.push("M", "M(q)", mat(m));
        report.sections.push(d);
    }
    if ctx.x0.is_some() || ctx.gradient.is_some() {
        let mut s = Section::new("null_space_term", "Null-space term");
        if let Some(g) = &ctx.gradient {
            s.push("H", &format!("H(q) ({})", g.name), Value::Scalar(g.h));
            s.push("grad_H", "∇H(q)", vecv(&g.grad));
            s.push(
                "step",
                "signed step (x₀ = step · ∇H)",
                Value::Scalar(g.step),
            );
        }
        if let Some(x0) = &ctx.x0 {
            s.push("x0", &format!("{sym}₀"), vecv(x0));
        }
        report.sections.push(s);
    }
    if let Some(b) = &ctx.bounds {
        let mut s = Section::new("bounds", &format!("Bounds on {sym} at this state"));
        s.push("lower", &format!("{sym}_min"), vecv(&b.lower));
        s.push("upper", &format!("{sym}_max"), vecv(&b.upper));
        report.sections.push(s);
    }

    let mut rows = Vec::new();
    let mut ids: Vec<String> = Vec::new();
    for (idx, spec) in list.iter().enumerate() {
        let key = format!("objective.schemes[{idx}]");
        let Some((name, title)) = SCHEMES.iter().find(|s| s.0 == spec.scheme) else {
            return Err(p
                .error(
                    &key,
                    schemes.span(),
                    format!("unknown scheme `{}`", spec.scheme),
                    Some(hint_schemes()),
                )
                .into());
        };
        let sel = selection(ctx, spec, &key, schemes.span())?;
        let mut id = spec.id.clone().unwrap_or_else(|| name.to_string());
        if ids.contains(&id) {
            if spec.id.is_some() {
                return Err(p
                    .error(
                        &format!("{key}.id"),
                        schemes.span(),
                        format!("id `{id}` is used twice"),
                        None,
                    )
                    .into());
            }
            let mut k = 2;
            while ids.contains(&format!("{name}_{k}")) {
                k += 1;
            }
            id = format!("{name}_{k}");
        }
        ids.push(id.clone());
        if spec.weight.is_some() && *name != "weighted" {
            return Err(p
                .error(
                    &format!("{key}.weight"),
                    schemes.span(),
                    format!("`weight` belongs to scheme `weighted`, not `{name}`"),
                    Some("remove it, or use scheme = \"weighted\"".into()),
                )
                .into());
        }
        let weight = spec
            .weight
            .as_ref()
            .map(|w| (w, format!("{key}.weight")))
            .or_else(|| {
                ctx.obj
                    .weight
                    .as_ref()
                    .map(|w| (w, "objective.weight".into()))
            });
        let out = scheme(ctx, name, &sel, &key, schemes.span(), mass.as_ref(), weight)?;
        let used: Vec<String> = sel.iter().map(|k| (k + 1).to_string()).collect();
        let mut sec = Section::new(
            &id,
            &format!(
                "{}: {title}{}",
                char::from(b'A' + (idx as u8 % 26)),
                if several {
                    format!(" — tasks {}", used.join(", "))
                } else {
                    String::new()
                }
            ),
        );
        for (k, l, v) in out.items {
            sec.push(&k, &l, v);
        }
        let x = out.x.map(clean);
        sec.push(ctx.level.command_key(), sym, vecv(&x))
            .unit(ctx.level.unit());
        sec.push("norm", &format!("‖{sym}‖"), Value::Scalar(x.norm()));
        let mut errs = Vec::new();
        let mut stacked_err = Vec::new();
        for (k, t) in ctx.tasks.iter().enumerate() {
            let realized = &t.j * &x + &t.drift;
            let e = (&t.b - &t.j * &x).map(clean);
            let (s, lab) = task_suffix(several, k);
            sec.push(
                &format!("realized{s}"),
                &format!("J{lab} {sym} + drift (realized task)"),
                vecv(&realized),
            );
            sec.push(
                &format!("error{s}"),
                &format!("task error b{lab} − J{lab} {sym}"),
                vecv(&e),
            );
            if several {
                sec.push(
                    &format!("error_norm{s}"),
                    &format!("‖e{lab}‖"),
                    Value::Scalar(e.norm()),
                );
            }
            errs.push(e.norm());
            stacked_err.extend(e.iter().copied());
        }
        let total = DVector::from_vec(stacked_err).norm();
        sec.push(
            "error_norm",
            if several {
                "‖e‖ (all tasks)"
            } else {
                "‖e‖"
            },
            Value::Scalar(total),
        );
        if let (Level::Velocity, Some(m)) = (ctx.level, &mass) {
            sec.push(
                "kinetic_energy",
                "T = ½ q̇ᵀ M q̇",
                Value::Scalar(0.5 * x.dot(&(m * &x))),
            )
            .unit("J");
        }
        sec.push(
            "half_norm_squared",
            &format!("½‖{sym}‖²"),
            Value::Scalar(0.5 * x.norm_squared()),
        );
        let feasible = ctx
            .bounds
            .as_ref()
            .map(|b| (0..n).all(|i| x[i] >= b.lower[i] - 1e-9 && x[i] <= b.upper[i] + 1e-9));
        if let Some(f) = feasible {
            sec.push("feasible", "within the bounds", Value::Bool(f));
        }
        sec.notes.extend(out.notes);
        sec.tables.extend(out.tables);
        report.sections.push(sec);
        rows.push((id, x, errs, feasible));
    }

    // The comparison.
    let mut cmp = Section::new("comparison", "Comparison of the schemes");
    let mut table = Table {
        id: "schemes".into(),
        title: String::new(),
        columns: vec!["scheme".into()],
        rows: Vec::new(),
    };
    table.columns.extend((1..=n).map(|i| format!("{sym}{i}")));
    table.columns.push(format!("‖{sym}‖"));
    for k in 1..=ctx.tasks.len() {
        table.columns.push(if several {
            format!("‖e{k}‖")
        } else {
            "‖e‖".into()
        });
    }
    let with_bounds = ctx.bounds.is_some();
    if with_bounds {
        table.columns.push("feasible".into());
    }
    for (id, x, errs, feasible) in &rows {
        let mut row = vec![Cell::Text(id.clone())];
        row.extend(x.iter().map(|v| Cell::Num(*v)));
        row.push(Cell::Num(x.norm()));
        row.extend(errs.iter().map(|e| Cell::Num(*e)));
        if let Some(f) = feasible {
            row.push(Cell::Text(if *f { "yes" } else { "no" }.into()));
        }
        table.rows.push(row);
    }
    cmp.tables.push(table);
    let best = rows
        .iter()
        .min_by(|a, b| a.1.norm().total_cmp(&b.1.norm()))
        .expect("at least one scheme");
    cmp.push(
        "smallest_norm",
        &format!("smallest ‖{sym}‖"),
        Value::Text(best.0.clone()),
    );
    let exact: Vec<&str> = rows
        .iter()
        .filter(|r| r.2.iter().all(|e| *e < 1e-9))
        .map(|r| r.0.as_str())
        .collect();
    cmp.notes.push(format!(
        "schemes that realize every task exactly: {}",
        if exact.is_empty() {
            "none".to_string()
        } else {
            exact.join(", ")
        }
    ));
    report.sections.push(cmp);
    report.notes.push(format!(
        "{} level: the command is {sym}; each task reads J {sym} = b with b the desired {} {}.",
        ctx.level.name(),
        ctx.level.name(),
        match ctx.level {
            Level::Velocity => "(plus K_P e)",
            Level::Acceleration => "minus J̇q̇ (plus K_D ė + K_P e)",
            Level::Jerk => "minus 2J̇q̈ + J̈q̇ (plus the feedback terms)",
        }
    ));
    if ctx.absolute {
        report
            .notes
            .push("joint variables are absolute link angles (q_i measured from x₀).".into());
    }
    Ok(report)
}

/// Computes one scheme.
fn scheme(
    ctx: &Ctx,
    name: &str,
    sel: &[usize],
    key: &str,
    span: std::ops::Range<usize>,
    mass: Option<&DMatrix<f64>>,
    weight: Option<(&MatOrDiag, String)>,
) -> anyhow::Result<Outcome> {
    let env = ctx.env;
    let p = env.problem;
    let n = ctx.n;
    let ident = DMatrix::<f64>::identity(n, n);
    let (j, b) = stacked(ctx, sel);
    let need_x0 = || -> anyhow::Result<DVector<f64>> {
        ctx.x0.clone().ok_or_else(|| {
            p.error(
                key,
                span.clone(),
                format!("scheme `{name}` needs a null-space term"),
                Some(
                    "add [objective.gradient] (function, sense, step), null_space = [...] or \
                     null_space_damping"
                        .into(),
                ),
            )
            .into()
        })
    };
    let need_bounds = || -> anyhow::Result<&Bounds> {
        ctx.bounds.as_ref().ok_or_else(|| {
            p.error(
                key,
                span.clone(),
                format!(
                    "scheme `{name}` needs bounds on {} at the {} level",
                    ctx.level.symbol(),
                    ctx.level.name()
                ),
                Some(match ctx.level {
                    Level::Velocity => "add [objective.bounds] qdot = [...]".into(),
                    Level::Acceleration => {
                        "add [objective.bounds] qddot = [...] (or qdot with sampling_time)".into()
                    }
                    Level::Jerk => "SNS runs at the velocity and acceleration levels".into(),
                }),
            )
            .into()
        })
    };
    let mut out;
    match name {
        "pseudoinverse" => {
            let (jp, rank) = pinv(&j);
            out = Outcome::new(&jp * &b);
            out.item("J_pinv", "J#", mat(&jp));
            out.item("sigma_min", "σ_min(J)", Value::Scalar(clean(sigma_min(&j))));
            if rank < j.nrows() {
                out.notes.push(format!(
                    "J has rank {rank} < {}: J# gives the minimum-norm least-squares solution",
                    j.nrows()
                ));
            }
        }
        "weighted" | "inertia_weighted" | "absolute_weighted" => {
            let w = match name {
                "weighted" => {
                    let Some((wspec, wkey)) = weight else {
                        return Err(p
                            .error(key, span.clone(), "scheme `weighted` needs a weight matrix", Some("add weight = [[...]] (n×n), a diagonal, or a scalar to [objective] or to the scheme's table".into()))
                            .into());
                    };
                    let w = env.square(wspec, &wkey, n)?;
                    let w = DMatrix::from_fn(n, n, |i, k| w[i][k]);
                    if !linalg::is_spd(&w) {
                        return Err(p
                            .error(
                                &wkey,
                                wspec.span(),
                                "the weight matrix must be symmetric positive definite",
                                None,
                            )
                            .into());
                    }
                    w
                }
                "inertia_weighted" => match mass {
                    Some(m) => m.clone(),
                    None => {
                        return Err(p
                            .error(
                                key,
                                span.clone(),
                                "scheme `inertia_weighted` needs the robot's masses (W = M(q))",
                                Some("give the links' mass and inertia in [robot]".into()),
                            )
                            .into())
                    }
                },
                _ => {
                    let t = DMatrix::from_fn(n, n, |i, k| if k <= i { 1.0 } else { 0.0 });
                    t.transpose() * t
                }
            };
            let (jw, _) = linalg::weighted_pinv(&j, &w);
            out = Outcome::new(&jw * &b);
            out.item("W", "W", mat(&w));
            out.item("J_W_pinv", "J_W# = W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹", mat(&jw));
        }
        "damped" => {
            let Some(mu) = &ctx.obj.damping else {
                return Err(p
                    .error(
                        key,
                        span.clone(),
                        "scheme `damped` needs the damping μ",
                        Some("add damping = 0.1 (μ, so μ² multiplies I) to [objective]".into()),
                    )
                    .into());
            };
            let mu_v = env.num(mu, "objective.damping")?;
            if mu_v < 0.0 {
                return Err(p
                    .error(
                        "objective.damping",
                        mu.span.clone(),
                        "damping must be ≥ 0",
                        None,
                    )
                    .into());
            }
            let jd = linalg::damped(&j, mu_v).ok_or_else(|| {
                unsolvable(
                    "J Jᵀ + μ² I is singular (μ = 0 at a singularity)",
                    Some("choose μ > 0".into()),
                )
            })?;
            let e = linalg::damped_error(&j, mu_v, &b).expect("invertible as above");
            out = Outcome::new(&jd * &b);
            out.item("J_DLS", "J_DLS = Jᵀ(J Jᵀ + μ² I)⁻¹", mat(&jd));
            out.item("error_closed_form", "μ²(J Jᵀ + μ² I)⁻¹ b", vecv(&e));
        }
        "null_space" | "task_scaling" => {
            let x0 = need_x0()?;
            let (jp, _) = pinv(&j);
            let proj = &ident - &jp * &j;
            let xr = &jp * &b;
            let xn = &proj * &x0;
            out = Outcome::new(&xr + &xn);
            out.item("J_pinv", "J#", mat(&jp));
            out.item("P", "P = I − J#J", mat(&proj));
            out.item("x_task", "J# b", vecv(&xr));
            out.item("x_null", "(I − J#J) x₀", vecv(&xn));
            if name == "task_scaling" {
                let bd = need_bounds()?;
                let (k, critical) = sns::scaling_factor(&xr, &xn, &bd.lower, &bd.upper);
                let Some(k) = k else {
                    return Err(unsolvable(
                        format!("the null-space term alone violates the bound of joint {}: no task scaling fits", critical.map_or(0, |c| c + 1)),
                        Some("reduce the gradient step or use the sns scheme".into()),
                    ));
                };
                out.x = &xr * k + &xn;
                out.item("scale", "task scaling factor k", Value::Scalar(k));
                if let (Some(c), true) = (critical, k < 1.0) {
                    out.notes
                        .push(format!("joint {} limits the task scaling", c + 1));
                }
            }
        }
        "task_priority" | "task_priority_simplified" => {
            let mut x = DVector::zeros(n);
            let mut pa = ident.clone();
            let mut stack: Vec<usize> = Vec::new();
            let mut items: Vec<(String, String, Value)> = Vec::new();
            let mut notes: Vec<String> = Vec::new();
            for (pos, &k) in sel.iter().enumerate() {
                let t = &ctx.tasks[k];
                let lab = k + 1;
                if pos > 0 {
                    let jp_ = &t.j * &pa;
                    let smin_p = sigma_min(&jp_);
                    let smin = sigma_min(&t.j);
                    out_push(&mut x, &t.j, &t.b, &pa, name == "task_priority");
                    let prev: Vec<String> = stack.iter().map(|s| (s + 1).to_string()).collect();
                    let pk = prev.join("");
                    {
                        let it = &mut items;
                        it.push((
                            format!("P_{pk}"),
                            format!("P_{pk} = I − J_{pk}#J_{pk}"),
                            mat(&pa),
                        ));
                        it.push((format!("J{lab}P_{pk}"), format!("J{lab} P_{pk}"), mat(&jp_)));
                        if name == "task_priority" {
                            it.push((
                                format!("J{lab}P_{pk}_pinv"),
                                format!("(J{lab} P_{pk})#"),
                                mat(&pinv(&jp_).0),
                            ));
                        }
                        it.push((
                            format!("sigma_min_J{lab}P_{pk}"),
                            format!("σ_min(J{lab} P_{pk})"),
                            Value::Scalar(clean(smin_p)),
                        ));
                    }
                    let scale = 1e-6
                        * linalg::singular_values(&t.j)
                            .first()
                            .copied()
                            .unwrap_or(1.0)
                            .max(1e-300);
                    let alg = smin > scale && smin_p <= 1e-6 * smin.max(1.0);
                    if alg {
                        notes.push(format!(
                            "algorithmic singularity: task {lab} is regular (σ_min = {smin:.4}) but J{lab}P_{pk} loses rank (σ_min = {smin_p:.2e}) — the tasks conflict"
                        ));
                    }
                } else {
                    let (jp, _) = pinv(&t.j);
                    x = &jp * &t.b;
                    items.push((format!("J{lab}_pinv"), format!("J{lab}#"), mat(&jp)));
                }
                stack.push(k);
                let (ja, _) = stacked(ctx, &stack);
                pa = &ident - pinv(&ja).0 * &ja;
            }
            out = Outcome::new(x);
            out.items = items;
            out.notes = notes;
            if name == "task_priority_simplified" {
                out.notes.push("simplified form: x = Σ_k P_{A,k−1} J_k# b_k (no compensation of the higher-priority motion)".into());
            }
        }
        "extended_jacobian" => {
            if j.nrows() != n {
                return Err(p
                    .error(
                        key,
                        span.clone(),
                        format!(
                            "the extended Jacobian needs {n} task rows in all, the tasks give {}",
                            j.nrows()
                        ),
                        Some(
                            "add or remove tasks so that J_E is square, or use `pseudoinverse`"
                                .into(),
                        ),
                    )
                    .into());
            }
            let sv = linalg::singular_values(&j);
            let (smax, smin) = (sv[0], *sv.last().expect("n ≥ 1"));
            let det = j.determinant();
            if smax == 0.0 || smin <= SINGULAR_RATIO * smax {
                return Err(unsolvable(
                    format!("the extended Jacobian is singular at q = {:?}: det J_E = {det:.3e}, σ_min = {smin:.3e}", ctx.q.as_slice()),
                    Some("an (algorithmic) singularity of the augmented task: use `pseudoinverse`, `damped` or `task_priority`".into()),
                ));
            }
            let inv = j.clone().try_inverse().expect("non-singular");
            out = Outcome::new(&inv * &b);
            out.item("J_E", "J_E", mat(&j));
            out.item("det", "det J_E", Value::Scalar(det));
            out.item("J_E_inv", "J_E⁻¹", mat(&inv));
        }
        "reduced_gradient" => {
            if ctx.level != Level::Velocity {
                return Err(p
                    .error(
                        key,
                        span.clone(),
                        "the reduced gradient is a velocity-level scheme",
                        Some("set level = \"velocity\"".into()),
                    )
                    .into());
            }
            let Some(g) = &ctx.gradient else {
                return Err(p
                    .error(
                        key,
                        span.clone(),
                        "scheme `reduced_gradient` needs an objective H",
                        Some("add [objective.gradient] with function, sense and step".into()),
                    )
                    .into());
            };
            let m = j.nrows();
            if m >= n {
                return Err(p
                    .error(
                        key,
                        span.clone(),
                        "the robot is not redundant for these tasks",
                        None,
                    )
                    .into());
            }
            let a = decomposition(ctx, &j, m)?;
            let bj: Vec<usize> = (0..n).filter(|i| !a.contains(i)).collect();
            let ja = DMatrix::from_fn(m, m, |r, c| j[(r, a[c])]);
            let jb = DMatrix::from_fn(m, n - m, |r, c| j[(r, bj[c])]);
            let Some(ja_inv) = ja
                .clone()
                .try_inverse()
                .filter(|_| sigma_min(&ja) > SINGULAR_RATIO * linalg::singular_values(&ja)[0])
            else {
                return Err(unsolvable(
                    format!(
                        "J_a (joints {:?}) is singular at this configuration",
                        a.iter().map(|i| i + 1).collect::<Vec<_>>()
                    ),
                    Some("choose another `decomposition`".into()),
                ));
            };
            let f = &ja_inv * &jb;
            let ga = DVector::from_iterator(m, a.iter().map(|i| g.grad[*i]));
            let gb = DVector::from_iterator(n - m, bj.iter().map(|i| g.grad[*i]));
            let rg = &gb - f.transpose() * &ga;
            let qb = &rg * g.step;
            let qa = &ja_inv * (&b - &jb * &qb);
            let mut x = DVector::zeros(n);
            for (c, i) in a.iter().enumerate() {
                x[*i] = qa[c];
            }
            for (c, i) in bj.iter().enumerate() {
                x[*i] = qb[c];
            }
            out = Outcome::new(x);
            let names = |v: &[usize]| {
                v.iter()
                    .map(|i| format!("q{}", i + 1))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            out.item(
                "decomposition",
                "q_a | q_b",
                Value::Text(format!("({}) | ({})", names(&a), names(&bj))),
            );
            out.item("J_a", "J_a", mat(&ja));
            out.item("J_b", "J_b", mat(&jb));
            out.item("Ja_inv_Jb", "J_a⁻¹ J_b", mat(&f));
            out.item(
                "reduced_gradient",
                "∇_b H' = ∇_b H − (J_a⁻¹J_b)ᵀ ∇_a H",
                vecv(&rg),
            );
            out.item("qdot_b", "q̇_b = step · ∇_b H'", vecv(&qb));
            out.item("qdot_a", "q̇_a = J_a⁻¹(b − J_b q̇_b)", vecv(&qa));
        }
        "sns" => {
            if ctx.level == Level::Jerk {
                return Err(p
                    .error(
                        key,
                        span.clone(),
                        "SNS runs at the velocity and acceleration levels",
                        None,
                    )
                    .into());
            }
            let bd = need_bounds()?;
            let r = sns::sns(&j, &b, &bd.lower, &bd.upper);
            out = Outcome::new(r.x.clone());
            out.item("scale", "task scaling factor s", Value::Scalar(r.scale));
            out.item(
                "saturated",
                "saturated joints",
                Value::Text(if r.saturated.is_empty() {
                    "none".into()
                } else {
                    r.saturated
                        .iter()
                        .map(|(i, v)| format!("q{} = {:.4}", i + 1, v))
                        .collect::<Vec<_>>()
                        .join(", ")
                }),
            );
            out.item(
                "iterations",
                "SNS iterations",
                Value::Int(r.steps.len() as i64),
            );
            let sym = ctx.level.symbol();
            let mut t = Table {
                id: "sns_iterations".into(),
                title: "SNS iterations".into(),
                columns: vec!["iteration".into()],
                rows: Vec::new(),
            };
            t.columns.extend((1..=n).map(|i| format!("{sym}{i}")));
            t.columns
                .extend(["violated".into(), "saturated".into(), "scale".into()]);
            for (k, s) in r.steps.iter().enumerate() {
                let mut row = vec![Cell::Text((k + 1).to_string())];
                row.extend(s.x.iter().map(|v| Cell::Num(clean(*v))));
                row.push(Cell::Text(if s.violated.is_empty() {
                    "—".into()
                } else {
                    s.violated
                        .iter()
                        .map(|i| (i + 1).to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                }));
                row.push(Cell::Text(match s.saturated {
                    Some((i, v)) => {
                        format!("{sym}{} = {}", i + 1, crate::report::format::num(v, 4))
                    }
                    None => "—".into(),
                }));
                row.push(Cell::Num(s.scale));
                t.rows.push(row);
            }
            out.tables.push(t);
            if r.scale < 1.0 {
                out.notes.push(format!(
                    "the task is infeasible within the bounds: it is scaled by s = {:.4}",
                    r.scale
                ));
            }
        }
        _ => unreachable!("checked against SCHEMES"),
    }
    Ok(out)
}

/// One task-priority step: Siciliano–Slotine x += (J P)# (b − J x), or the simplified
/// x += P J# b.
fn out_push(
    x: &mut DVector<f64>,
    j: &DMatrix<f64>,
    b: &DVector<f64>,
    pa: &DMatrix<f64>,
    full: bool,
) {
    if full {
        let jp = j * pa;
        *x += pinv(&jp).0 * (b - j * &*x);
    } else {
        *x += pa * pinv(j).0 * b;
    }
}

/// The joints of J_a (0-based): the given `decomposition`, or the m columns with the
/// best-conditioned square block.
fn decomposition(ctx: &Ctx, j: &DMatrix<f64>, m: usize) -> Result<Vec<usize>, InputError> {
    let p = ctx.env.problem;
    let n = ctx.n;
    if let Some(d) = &ctx.obj.decomposition {
        let v = d.get_ref();
        let mut out = Vec::new();
        for x in v {
            if *x < 1 || *x as usize > n || out.contains(&(*x as usize - 1)) {
                return Err(p.error(
                    "objective.decomposition",
                    d.span(),
                    format!("joint {x} does not exist or is listed twice"),
                    Some(format!("list {m} distinct joints from 1 to {n}")),
                ));
            }
            out.push(*x as usize - 1);
        }
        if out.len() != m {
            return Err(p.error(
                "objective.decomposition",
                d.span(),
                format!("lists {} joints, the task has {m} rows", out.len()),
                Some(format!("list the {m} joints of the invertible block J_a")),
            ));
        }
        return Ok(out);
    }
    let mut best: Option<(f64, Vec<usize>)> = None;
    let mut comb: Vec<usize> = (0..m).collect();
    loop {
        let ja = DMatrix::from_fn(m, m, |r, c| j[(r, comb[c])]);
        let s = linalg::singular_values(&ja);
        let cond = s.last().copied().unwrap_or(0.0) / s[0].max(1e-300);
        if best.as_ref().is_none_or(|b| cond > b.0 + 1e-12) {
            best = Some((cond, comb.clone()));
        }
        // Next combination in lexicographic order.
        let mut i = m;
        while i > 0 && comb[i - 1] == n - m + i - 1 {
            i -= 1;
        }
        if i == 0 {
            break;
        }
        comb[i - 1] += 1;
        for k in i..m {
            comb[k] = comb[k - 1] + 1;
        }
    }
    Ok(best.expect("at least one combination").1)
}

/// The key suffix (`_2`) and label (`2`) of task k when there are several tasks, else
/// empty strings.
fn task_suffix(several: bool, k: usize) -> (String, String) {
    if several {
        (format!("_{}", k + 1), format!("{}", k + 1))
    } else {
        (String::new(), String::new())
    }
}
