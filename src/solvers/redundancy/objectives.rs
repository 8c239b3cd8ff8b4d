//! `[objective] minimize = [...]`: resolution of redundancy at the acceleration level
//! for a torque-controlled robot, as an instantaneous LQ problem, objectives compared by
//! the torques they need.
//!
//! With the task p̈ = J q̈ + J̇q̇ and the dynamics M q̈ + n = τ (n = c + g), every objective
//! is a weighted minimum-norm solution of J q̈ = b, b = p̈_d − J̇q̇:
//! - `joint_acceleration`: min ½‖q̈‖², q̈ = J# b;
//! - `absolute_joint_acceleration`: min ½‖T q̈‖², W = TᵀT (T lower-triangular ones);
//! - `inertia_weighted_acceleration`: min ½ q̈ᵀ M q̈, W = M;
//! - `weighted_acceleration`: min ½ q̈ᵀ W q̈ with a user W;
//! - `torque`: min ½‖τ‖², τ = (J M⁻¹)# (b + J M⁻¹ n);
//! - `weighted_torque`: min ½ τᵀ W τ.
//!
//! with J_W# = W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹ (damped: (J W⁻¹ Jᵀ + λ² I)⁻¹) and an optional null-space
//! acceleration q̈₀ added through (I − J_W# J).
//! See: Robotics 2, 13 Feb 2023, Ex. 1, eqs. (5)–(7).

use crate::dynamics;
use crate::error::unsolvable;
use crate::kinematics;
use crate::model::{ChainKind, RobotModel};
use crate::problem::task::TaskSpec;
use crate::problem::{robot, Env, ObjectiveSection};
use crate::report::{Cell, Report, Section, Table, Value};
use crate::solvers::key_error;
use nalgebra::{DMatrix, DVector};

/// Below this ratio σ_min/σ_max the Jacobian counts as singular and the solver asks for
/// damping instead of returning huge accelerations.
pub const SINGULAR_RATIO: f64 = 1e-6;

/// The objectives this solver knows, with the letters the course uses.
const OBJECTIVES: &[(&str, &str)] = &[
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

/// The task Jacobian and drift J̇q̇ for the task kind: `position` (x, y for planar
/// chains; x, y, z otherwise) or `pose` (planar x, y and the orientation angle φ).
pub fn task_terms(
    model: &RobotModel,
    kind: &str,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> Option<(DMatrix<f64>, DVector<f64>, Vec<&'static str>)> {
    let jac = kinematics::jacobian(model, q);
    let (jv, jw) = (&jac.linear, &jac.angular);
    let (av, aw) = kinematics::jdot_qdot(model, q, qd);
    let n = model.dof();
    match (model.chain, kind) {
        (ChainKind::Planar, "position") => Some((
            DMatrix::from_fn(2, n, |i, j| jv[(i, j)]),
            DVector::from_vec(vec![av[0], av[1]]),
            vec!["x", "y"],
        )),
        (ChainKind::Planar, "pose") => Some((
            DMatrix::from_fn(3, n, |i, j| if i < 2 { jv[(i, j)] } else { jw[(2, j)] }),
            DVector::from_vec(vec![av[0], av[1], aw[2]]),
            vec!["x", "y", "φ"],
        )),
        (ChainKind::Spatial, "position") => Some((
            DMatrix::from_fn(3, n, |i, j| jv[(i, j)]),
            DVector::from_vec(vec![av[0], av[1], av[2]]),
            vec!["x", "y", "z"],
        )),
        _ => None,
    }
}

/// Weighted (and damped) pseudoinverse J_W# = W⁻¹Jᵀ(J W⁻¹ Jᵀ + λ² I)⁻¹.
pub fn weighted_pinv(j: &DMatrix<f64>, w_inv: &DMatrix<f64>, lambda: f64) -> Option<DMatrix<f64>> {
    let m = j.nrows();
    let a = j * w_inv * j.transpose() + DMatrix::identity(m, m) * (lambda * lambda);
    let inv = a.try_inverse()?;
    Some(w_inv * j.transpose() * inv)
}

/// Smallest and largest singular values.
pub fn singular_range(j: &DMatrix<f64>) -> (f64, f64) {
    let s = j.clone().svd(false, false).singular_values;
    let k = j.nrows().min(j.ncols());
    let s: Vec<f64> = s.iter().take(k).copied().collect();
    (
        s.iter().copied().fold(f64::INFINITY, f64::min),
        s.iter().copied().fold(0.0, f64::max),
    )
}

/// The `minimize` path: `task` is the single task, `minimize` the objectives.
pub fn solve(
    env: &Env,
    task: &TaskSpec,
    obj: &ObjectiveSection,
    minimize: &toml::Spanned<Vec<crate::problem::Name>>,
) -> anyhow::Result<Report> {
    let p = env.problem;
    let model = robot::build(env, p.require(&p.doc.robot, "robot")?)?;
    let n = model.dof();
    let conf = p.require(&p.doc.configuration, "configuration")?;
    let q = DVector::from_vec(env.vec(&conf.q, "configuration.q", Some(n))?);
    let qd = match &conf.qdot {
        Some(v) => DVector::from_vec(env.vec(v, "configuration.qdot", Some(n))?),
        None => DVector::zeros(n),
    };
    if let Some(v) = &conf.qddot {
        return Err(p
            .error(
                "configuration.qddot",
                v.span(),
                "the redundancy solver computes q̈; it cannot be given",
                Some("remove `qddot`".into()),
            )
            .into());
    }
    let kind = task.kind.get_ref().as_str();
    let Some((j, jdot_qd, rows)) = task_terms(&model, kind, &q, &qd) else {
        let valid = match model.chain {
            ChainKind::Planar => "\"position\" (x, y) or \"pose\" (x, y, φ)",
            ChainKind::Spatial => "\"position\" (x, y, z)",
        };
        return Err(p
            .error(
                "task.kind",
                task.kind.span(),
                format!("unknown task kind `{kind}` for this robot"),
                Some(format!("use {valid}")),
            )
            .into());
    };
    let m_task = rows.len();
    if let Some(v) = &task.velocity {
        return Err(p
            .error(
                "task.velocity",
                v.span(),
                "this solver works at the acceleration level",
                Some("give `acceleration` (the desired p̈)".into()),
            )
            .into());
    }
    let Some(acc) = &task.acceleration else {
        return Err(key_error(
            p,
            "task.acceleration",
            "the task needs the desired acceleration",
            Some("add e.g. acceleration = [1, 0] (one entry per task coordinate)"),
        )
        .into());
    };
    let pdd = DVector::from_vec(super::numbers(env, acc, "task.acceleration", m_task)?);
    let lambda = match &obj.damping {
        Some(d) => {
            let v = env.num(d, "objective.damping")?;
            if v < 0.0 {
                return Err(p
                    .error(
                        "objective.damping",
                        d.span.clone(),
                        "damping must be ≥ 0",
                        None,
                    )
                    .into());
            }
            v
        }
        None => 0.0,
    };
    let mut qdd0 = DVector::zeros(n);
    if let Some(v) = &obj.null_space {
        qdd0 += DVector::from_vec(env.vec(v, "objective.null_space", Some(n))?);
    }
    if let Some(kv) = &obj.null_space_damping {
        let kv = env.square(kv, "objective.null_space_damping", n)?;
        let kv = DMatrix::from_fn(n, n, |i, k| kv[i][k]);
        qdd0 -= kv * &qd;
    }
    let user_w = match &obj.weight {
        Some(w) => {
            let w = env.square(w, "objective.weight", n)?;
            let w = DMatrix::from_fn(n, n, |i, k| w[i][k]);
            if !is_spd(&w) {
                return Err(key_error(
                    p,
                    "objective.weight",
                    "the weight matrix must be symmetric positive definite",
                    None,
                )
                .into());
            }
            Some(w)
        }
        None => None,
    };

    let (s_min, s_max) = singular_range(&j);
    if lambda == 0.0 && (s_max == 0.0 || s_min <= SINGULAR_RATIO * s_max) {
        return Err(unsolvable(
            format!(
                "the task Jacobian is singular at q = {:?}: smallest singular value {s_min:.3e} \
                 (largest {s_max:.3e}, threshold ratio {SINGULAR_RATIO:e})",
                q.as_slice()
            ),
            Some(
                "set `damping = λ` in [objective] for damped least squares, e.g. damping = 0.1"
                    .into(),
            ),
        ));
    }

    let mm = dynamics::mass_matrix(&model, &q);
    let Some(m_inv) = mm.clone().try_inverse() else {
        return Err(unsolvable(
            "the inertia matrix M(q) is singular",
            Some("give every body mass or inertia".into()),
        ));
    };
    let nvec = dynamics::velocity_terms(&model, &q, &qd) + dynamics::gravity(&model, &q);
    let b = &pdd - &jdot_qd;

    let mut kin = Section::new("kinematics", "Kinematics");
    kin.push("J", "J(q)", Value::from(&j));
    let ident = DMatrix::identity(n, n);
    let j_pinv =
        weighted_pinv(&j, &ident, lambda).ok_or_else(|| unsolvable("J Jᵀ is singular", None))?;
    kin.push(
        "J_pinv",
        if lambda > 0.0 { "J#_λ (damped)" } else { "J#" },
        Value::from(&j_pinv),
    );
    kin.push("sigma_min", "σ_min(J)", Value::Scalar(s_min));
    if qd.iter().any(|x| *x != 0.0) {
        kin.push("Jdot_qdot", "J̇(q,q̇) q̇", Value::from(&jdot_qd));
    }
    kin.push("b", "p̈_d − J̇q̇", Value::from(&b)).unit("m/s²");

    if minimize.get_ref().is_empty() {
        return Err(p
            .error(
                "objective.minimize",
                minimize.span(),
                "no objective given",
                Some(hint_objectives()),
            )
            .into());
    }
    let mut weights = Section::new("weights", "Weighting matrices");
    let mut dynsec = Section::new("dynamics", "Dynamics");
    dynsec.push("M", "M(q)", Value::from(&mm));
    dynsec.push("M_inv", "M⁻¹(q)", Value::from(&m_inv));
    if nvec.iter().any(|x| x.abs() > 0.0) {
        dynsec
            .push("n", "n = c(q,q̇) + g(q)", Value::from(&nvec))
            .unit("N·m");
    }

    let mut sections = Vec::new();
    let mut summary: Vec<(String, String, DVector<f64>, DVector<f64>)> = Vec::new();
    for (idx, name_spanned) in minimize.get_ref().iter().enumerate() {
        let name = name_spanned.get_ref().as_str();
        let key = format!("objective.minimize[{idx}]");
        let letter = char::from(b'A' + (idx as u8 % 26)).to_string();
        let Some((_, title)) = OBJECTIVES.iter().find(|(n, _)| *n == name) else {
            return Err(p
                .error(
                    &key,
                    name_spanned.span(),
                    format!("unknown objective `{name}`"),
                    Some(hint_objectives()),
                )
                .into());
        };
        let mut sec = Section::new(name, &format!("{letter}: {title}"));
        let need_w = |what: &str| -> anyhow::Result<DMatrix<f64>> {
            user_w.clone().ok_or_else(|| {
                key_error(
                    p,
                    "objective.weight",
                    format!("objective `{what}` needs a weight matrix"),
                    Some("add weight = [[...], ...] (n×n), a diagonal, or a scalar"),
                )
                .into()
            })
        };
        let (tau, qdd) = match name {
            "joint_acceleration"
            | "absolute_joint_acceleration"
            | "inertia_weighted_acceleration"
            | "weighted_acceleration" => {
                let w_inv = match name {
                    "joint_acceleration" => ident.clone(),
                    "absolute_joint_acceleration" => {
                        let t = DMatrix::from_fn(n, n, |i, k| if k <= i { 1.0 } else { 0.0 });
                        let w = t.transpose() * &t;
                        let w_inv = w.clone().try_inverse().expect("TᵀT is invertible");
                        if weights.items.is_empty() {
                            weights.push("T", "T", Value::from(&t));
                            weights.push("W", "W = TᵀT", Value::from(&w));
                            weights.push("W_inv", "W⁻¹", Value::from(&w_inv));
                        }
                        w_inv
                    }
                    "inertia_weighted_acceleration" => m_inv.clone(),
                    _ => need_w(name)?
                        .try_inverse()
                        .expect("SPD matrices are invertible"),
                };
                let jw = weighted_pinv(&j, &w_inv, lambda)
                    .ok_or_else(|| unsolvable("J W⁻¹ Jᵀ is singular", None))?;
                match name {
                    "joint_acceleration" => {}
                    "inertia_weighted_acceleration" => {
                        sec.push("J_M_pinv", "J_M# = M⁻¹Jᵀ(J M⁻¹ Jᵀ)⁻¹", Value::from(&jw));
                    }
                    _ => {
                        sec.push("J_W_pinv", "J_W# = W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹", Value::from(&jw));
                    }
                }
                let proj = &ident - &jw * &j;
                let qdd = &jw * &b + proj * &qdd0;
                (&mm * &qdd + &nvec, qdd)
            }
            "torque" | "weighted_torque" => {
                let a = &j * &m_inv;
                let w_inv = if name == "torque" {
                    ident.clone()
                } else {
                    need_w(name)?
                        .try_inverse()
                        .expect("SPD matrices are invertible")
                };
                let a_pinv = weighted_pinv(&a, &w_inv, lambda)
                    .ok_or_else(|| unsolvable("J M⁻¹ W⁻¹ M⁻¹ Jᵀ is singular", None))?;
                sec.push(
                    "JMinv_pinv",
                    if name == "torque" {
                        "(J M⁻¹)#"
                    } else {
                        "(J M⁻¹)_W#"
                    },
                    Value::from(&a_pinv),
                );
                let proj = &ident - &a_pinv * &a;
                let tau = &a_pinv * (&b + &a * &nvec) + proj * (&mm * &qdd0);
                let qdd = &m_inv * (&tau - &nvec);
                (tau, qdd)
            }
            _ => unreachable!("checked against OBJECTIVES"),
        };
        // Relative task error, dimensionless: 0 when the task is realized exactly.
        let err = (&j * &qdd - &b).norm() / b.norm().max(f64::MIN_POSITIVE);
        sec.push("tau", &format!("τ_{letter}"), Value::from(&tau))
            .unit("N·m");
        sec.push("qddot", &format!("q̈_{letter}"), Value::from(&qdd))
            .unit("rad/s²");
        sec.push(
            "tau_norm",
            &format!("‖τ_{letter}‖"),
            Value::Scalar(tau.norm()),
        );
        sec.push(
            "qddot_norm",
            &format!("‖q̈_{letter}‖"),
            Value::Scalar(qdd.norm()),
        );
        sec.push(
            "task_error",
            "‖J q̈ − b‖ / ‖b‖",
            Value::Scalar(if err < 1e-12 { 0.0 } else { err }),
        );
        summary.push((letter, name.to_string(), tau, qdd));
        sections.push(sec);
    }

    let mut cmp = Section::new("comparison", "Control efforts at the joint level");
    let mut table = Table {
        id: "efforts".into(),
        title: String::new(),
        columns: vec!["objective".into()],
        rows: Vec::new(),
    };
    for i in 1..=n {
        table.columns.push(format!("τ{i}"));
    }
    table.columns.push("‖τ‖".into());
    for i in 1..=n {
        table.columns.push(format!("q̈{i}"));
    }
    table.columns.push("‖q̈‖".into());
    for (letter, name, tau, qdd) in &summary {
        let mut row = vec![Cell::Text(format!("{letter} {name}"))];
        row.extend(tau.iter().map(|x| Cell::Num(*x)));
        row.push(Cell::Num(tau.norm()));
        row.extend(qdd.iter().map(|x| Cell::Num(*x)));
        row.push(Cell::Num(qdd.norm()));
        table.rows.push(row);
    }
    cmp.tables.push(table);
    let best_tau = summary
        .iter()
        .min_by(|a, b| a.2.norm().total_cmp(&b.2.norm()))
        .expect("at least one objective");
    let best_qdd = summary
        .iter()
        .min_by(|a, b| a.3.norm().total_cmp(&b.3.norm()))
        .expect("at least one objective");
    cmp.push(
        "smallest_torque_norm",
        "smallest ‖τ‖",
        Value::Text(best_tau.1.clone()),
    );
    cmp.push(
        "smallest_acceleration_norm",
        "smallest ‖q̈‖",
        Value::Text(best_qdd.1.clone()),
    );
    for (letter, name, tau, _) in &summary {
        let (k, v) = tau
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .expect("n ≥ 1");
        cmp.notes.push(format!(
            "{letter} ({name}): joint {} works hardest (|τ{}| is the largest entry, sign {})",
            k + 1,
            k + 1,
            if *v >= 0.0 { "+" } else { "−" }
        ));
    }
    cmp.notes.push(format!(
        "smallest torque norm: {} ({}); smallest joint-acceleration norm: {} ({})",
        best_tau.0, best_tau.1, best_qdd.0, best_qdd.1
    ));
    if m_task >= n {
        cmp.notes.push(format!(
            "the robot is not redundant for this task ({n} joints, {m_task} task coordinates): all objectives coincide"
        ));
    }

    let mut report = Report::default();
    report.sections.push(kin);
    if !weights.items.is_empty() {
        report.sections.push(weights);
    }
    report.sections.push(dynsec);
    report.sections.extend(sections);
    report.sections.push(cmp);
    report.notes.push(format!(
        "task: {kind} ({}), b = p̈_d − J̇(q,q̇)q̇; torques τ = M(q) q̈ + c(q,q̇) + g(q).",
        rows.join(", ")
    ));
    if lambda > 0.0 {
        report.notes.push(format!("damped least squares with λ = {lambda}: the task is realized only approximately (see task_error)."));
    }
    Ok(report)
}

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

fn is_spd(w: &DMatrix<f64>) -> bool {
    let asym = (w - w.transpose()).abs().max();
    asym <= 1e-12 * w.abs().max().max(1.0) && w.clone().cholesky().is_some()
}
