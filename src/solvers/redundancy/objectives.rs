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

use super::input::LqInput;
use super::SPD_RATIO;
use crate::algorithms::dynamics;
use crate::algorithms::kinematics::task_terms;
use crate::error::unsolvable;
use crate::model::{JointKind, RobotModel};
use crate::numerics::{pinv, spd, svd};
use crate::report::{Cell, Report, Section, Table, Value};
use nalgebra::{DMatrix, DVector};

/// Below this ratio σ_min/σ_max the Jacobian counts as singular and the solver asks for
/// damping instead of returning huge accelerations.
pub const SINGULAR_RATIO: f64 = 1e-6;

/// M(q) must be positive definite to weight with or to invert: λ_min(M) > SPD_RATIO
/// λ_max(M). Otherwise exit 2 with λ_min, λ_max, det M and the joints whose motion (the
/// eigenvector of λ_min) moves no mass.
pub fn inertia_invertible(m: &DMatrix<f64>) -> anyhow::Result<()> {
    let Some((lmin, lmax, v)) = spd::eigen_range(m) else {
        return Err(unsolvable(
            "an entry of the inertia matrix M(q) is not a finite number (overflow)",
            Some("check the magnitudes of the configuration and of the link data".into()),
        ));
    };
    if lmax > 0.0 && lmin > SPD_RATIO * lmax {
        return Ok(());
    }
    let top = v.amax();
    let joints: Vec<String> = (0..v.len())
        .filter(|i| v[*i].abs() > 0.1 * top)
        .map(|i| (i + 1).to_string())
        .collect();
    let which = if joints.len() == 1 {
        format!("joint {}", joints[0])
    } else {
        format!("joints {}", joints.join(", "))
    };
    Err(unsolvable(
        format!(
            "the inertia matrix M(q) is singular: λ_min(M) = {lmin:.3e}, λ_max(M) = {lmax:.3e} \
             (ratio below {SPD_RATIO:e}), det M = {:.3e}; a motion of {which} \
             (eigenvector {}) moves no mass",
            m.determinant(),
            crate::report::format::vector(v.as_slice(), 4)
        ),
        Some(format!(
            "give the link of {which} a mass off its joint axis or an inertia, or use a weight W of your own (`weighted`)"
        )),
    ))
}

/// The inputs of the `minimize` form, evaluated at the state.
struct Lq {
    n: usize,
    qd: DVector<f64>,
    kind: String,
    j: DMatrix<f64>,
    jdot_qd: DVector<f64>,
    rows: Vec<&'static str>,
    /// Damped least squares λ (0: none).
    lambda: f64,
    /// The null-space acceleration q̈₀ (given, minus K_v q̇).
    qdd0: DVector<f64>,
    user_w: Option<DMatrix<f64>>,
    mm: DMatrix<f64>,
    m_inv: DMatrix<f64>,
    /// n = c(q, q̇) + g(q).
    nvec: DVector<f64>,
    /// b = p̈_d − J̇q̇.
    b: DVector<f64>,
    s_min: f64,
    /// Units of torques and of joint accelerations, per joint type.
    torque_unit: String,
    acc_unit: String,
}

/// The `minimize` path, from its input read by [`input::minimize`](super::input::minimize).
pub fn solve(inp: &LqInput) -> anyhow::Result<Report> {
    let lq = inputs(inp)?;
    let kin = kinematics_section(&lq)?;
    let mut weights = Section::new("weights", "Weighting matrices");
    let mut sections = Vec::new();
    let mut summary: Vec<Effort> = Vec::new();
    for (idx, o) in inp.objectives.iter().enumerate() {
        let (sec, effort) = objective(&lq, idx, *o, &mut weights)?;
        sections.push(sec);
        summary.push(effort);
    }
    let mut report = Report::default();
    report.sections.push(kin);
    if !weights.items.is_empty() {
        report.sections.push(weights);
    }
    report.sections.push(dynamics_section(&lq));
    report.sections.extend(sections);
    report.sections.push(comparison(&lq, &summary));
    report.notes.push(format!(
        "task: {} ({}), b = p̈_d − J̇(q,q̇)q̇; torques τ = M(q) q̈ + c(q,q̇) + g(q).",
        lq.kind,
        lq.rows.join(", ")
    ));
    if lq.lambda > 0.0 {
        report.notes.push(format!("damped least squares with λ = {}: the task is realized only approximately (see task_error).", lq.lambda));
    }
    Ok(report)
}

/// Everything the objectives need, checked: J regular (or damped), M(q) invertible.
fn inputs(inp: &LqInput) -> anyhow::Result<Lq> {
    let (model, q, qd) = (&inp.model, &inp.q, &inp.qd);
    let n = model.dof();
    let (j, jdot_qd, rows) =
        task_terms(model, &inp.kind, q, qd).expect("the kind is checked by input::minimize");
    if j.iter().chain(jdot_qd.iter()).any(|x| !x.is_finite()) {
        return Err(unsolvable(
            "the task Jacobian or J̇q̇ is not a finite number (overflow)",
            Some("check the magnitudes of the configuration and of the link data".into()),
        ));
    }
    let mut qdd0 = DVector::zeros(n);
    if let Some(v) = &inp.null_space {
        qdd0 += v;
    }
    if let Some(kv) = &inp.null_space_damping {
        qdd0 -= kv * qd;
    }
    let lambda = inp.lambda;
    let (s_min, s_max) = svd::singular_range(&j);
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
    let mm = dynamics::mass_matrix(model, q);
    inertia_invertible(&mm)?;
    let Some(m_inv) = mm.clone().try_inverse() else {
        return Err(unsolvable("the inertia matrix M(q) has no inverse", None));
    };
    let nvec = dynamics::velocity_terms(model, q, qd) + dynamics::gravity(model, q);
    let (torque_unit, acc_unit) = units(model);
    Ok(Lq {
        n,
        kind: inp.kind.clone(),
        b: &inp.pdd - &jdot_qd,
        j,
        jdot_qd,
        rows,
        lambda,
        qdd0,
        user_w: inp.user_w.clone(),
        mm,
        m_inv,
        nvec,
        s_min,
        torque_unit,
        acc_unit,
        qd: qd.clone(),
    })
}

/// The units of torques and of joint accelerations, per joint type.
fn units(model: &RobotModel) -> (String, String) {
    let n = model.dof();
    let torque = super::joint_units(Some(model), 0..n, |k| match k {
        JointKind::Revolute => "N·m",
        JointKind::Prismatic => "N",
    });
    let acc = super::joint_units(Some(model), 0..n, |k| super::Level::Acceleration.unit(k));
    (torque.unwrap_or_default(), acc.unwrap_or_default())
}

/// J, J#, σ_min, J̇q̇ and b.
fn kinematics_section(lq: &Lq) -> anyhow::Result<Section> {
    let mut kin = Section::new("kinematics", "Kinematics");
    kin.push("J", "J(q)", Value::from(&lq.j));
    let ident = DMatrix::identity(lq.n, lq.n);
    let j_pinv = pinv::weighted_damped_closed_form(&lq.j, &ident, lq.lambda)
        .ok_or_else(|| unsolvable("J Jᵀ is singular", None))?;
    kin.push(
        "J_pinv",
        if lq.lambda > 0.0 {
            "J#_λ (damped)"
        } else {
            "J#"
        },
        Value::from(&j_pinv),
    );
    kin.push("sigma_min", "σ_min(J)", Value::Scalar(lq.s_min));
    if lq.qd.iter().any(|x| *x != 0.0) {
        kin.push("Jdot_qdot", "J̇(q,q̇) q̇", Value::from(&lq.jdot_qd));
    }
    let b_unit = if lq.rows.contains(&"φ") {
        "m/s², m/s², rad/s²"
    } else {
        "m/s²"
    };
    kin.push("b", "p̈_d − J̇q̇", Value::from(&lq.b)).unit(b_unit);
    Ok(kin)
}

/// M, M⁻¹ and n = c + g.
fn dynamics_section(lq: &Lq) -> Section {
    let mut dynsec = Section::new("dynamics", "Dynamics");
    dynsec.push("M", "M(q)", Value::from(&lq.mm));
    dynsec.push("M_inv", "M⁻¹(q)", Value::from(&lq.m_inv));
    if lq.nvec.iter().any(|x| x.abs() > 0.0) {
        dynsec
            .push("n", "n = c(q,q̇) + g(q)", Value::from(&lq.nvec))
            .unit(&lq.torque_unit);
    }
    dynsec
}

/// One objective's letter, name, torque and joint acceleration.
type Effort = (String, String, DVector<f64>, DVector<f64>);

/// Objective `idx` of `minimize`: its section and its effort.
fn objective(
    lq: &Lq,
    idx: usize,
    (name, title): (&str, &str),
    weights: &mut Section,
) -> anyhow::Result<(Section, Effort)> {
    let letter = char::from(b'A' + (idx as u8 % 26)).to_string();
    // Labels by concatenation (the formatting machinery costs more than the copies, and
    // every parametric run builds them again).
    let l = letter.as_str();
    let mut sec = Section::new(name, &[l, ": ", title].concat());
    let (tau, qdd) = match name {
        "torque" | "weighted_torque" => torque_objective(lq, name, &mut sec)?,
        _ => acceleration_objective(lq, name, &mut sec, weights)?,
    };
    // Relative task error, dimensionless: 0 when the task is realized exactly.
    let err = (&lq.j * &qdd - &lq.b).norm() / lq.b.norm().max(f64::MIN_POSITIVE);
    sec.push("tau", &["τ_", l].concat(), Value::from(&tau))
        .unit(&lq.torque_unit);
    sec.push("qddot", &["q̈_", l].concat(), Value::from(&qdd))
        .unit(&lq.acc_unit);
    sec.push(
        "tau_norm",
        &["‖τ_", l, "‖"].concat(),
        Value::Scalar(tau.norm()),
    );
    sec.push(
        "qddot_norm",
        &["‖q̈_", l, "‖"].concat(),
        Value::Scalar(qdd.norm()),
    );
    sec.push(
        "task_error",
        "‖J q̈ − b‖ / ‖b‖",
        Value::Scalar(if err < 1e-12 { 0.0 } else { err }),
    );
    Ok((sec, (letter, name.to_string(), tau, qdd)))
}

/// The user W of a weighted objective (checked by the input pass).
fn need_w(lq: &Lq) -> DMatrix<f64> {
    lq.user_w.clone().expect("checked by input::minimize")
}

/// q̈ = J_W# b + (I − J_W# J) q̈₀ for W = I, TᵀT, M or the user W; τ = M q̈ + n.
fn acceleration_objective(
    lq: &Lq,
    name: &str,
    sec: &mut Section,
    weights: &mut Section,
) -> anyhow::Result<(DVector<f64>, DVector<f64>)> {
    let n = lq.n;
    let ident = DMatrix::identity(n, n);
    let w_inv = match name {
        "joint_acceleration" => ident.clone(),
        "absolute_joint_acceleration" => {
            let t = DMatrix::from_fn(n, n, |i, k| if k <= i { 1.0 } else { 0.0 });
            let w = t.transpose() * &t;
            let w_inv = w
                .clone()
                .try_inverse()
                .ok_or_else(|| unsolvable("TᵀT has no inverse", None))?;
            if weights.items.is_empty() {
                weights.push("T", "T", Value::from(&t));
                weights.push("W", "W = TᵀT", Value::from(&w));
                weights.push("W_inv", "W⁻¹", Value::from(&w_inv));
            }
            w_inv
        }
        "inertia_weighted_acceleration" => lq.m_inv.clone(),
        _ => need_w(lq)
            .try_inverse()
            .ok_or_else(|| unsolvable("the weight matrix has no inverse", None))?,
    };
    let jw = pinv::weighted_damped_closed_form(&lq.j, &w_inv, lq.lambda)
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
    let proj = &ident - &jw * &lq.j;
    let qdd = &jw * &lq.b + proj * &lq.qdd0;
    Ok((&lq.mm * &qdd + &lq.nvec, qdd))
}

/// τ = (J M⁻¹)#_W (b + J M⁻¹ n) + (I − (J M⁻¹)#_W J M⁻¹) M q̈₀, q̈ = M⁻¹(τ − n).
fn torque_objective(
    lq: &Lq,
    name: &str,
    sec: &mut Section,
) -> anyhow::Result<(DVector<f64>, DVector<f64>)> {
    let n = lq.n;
    let ident = DMatrix::identity(n, n);
    let a = &lq.j * &lq.m_inv;
    let w_inv = if name == "torque" {
        ident.clone()
    } else {
        need_w(lq)
            .try_inverse()
            .ok_or_else(|| unsolvable("the weight matrix has no inverse", None))?
    };
    let a_pinv = pinv::weighted_damped_closed_form(&a, &w_inv, lq.lambda)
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
    let tau = &a_pinv * (&lq.b + &a * &lq.nvec) + proj * (&lq.mm * &lq.qdd0);
    let qdd = &lq.m_inv * (&tau - &lq.nvec);
    Ok((tau, qdd))
}

/// One row per objective: τ, ‖τ‖, q̈, ‖q̈‖.
fn effort_table(n: usize, summary: &[Effort]) -> Table {
    let mut table = Table {
        id: "efforts".into(),
        title: String::new(),
        columns: vec!["objective".into()],
        rows: Vec::new(),
    };
    table.columns.extend((1..=n).map(|i| format!("τ{i}")));
    table.columns.push("‖τ‖".into());
    table.columns.extend((1..=n).map(|i| format!("q̈{i}")));
    table.columns.push("‖q̈‖".into());
    for (letter, name, tau, qdd) in summary {
        let mut row = vec![Cell::Text(format!("{letter} {name}"))];
        row.extend(tau.iter().map(|x| Cell::Num(*x)));
        row.push(Cell::Num(tau.norm()));
        row.extend(qdd.iter().map(|x| Cell::Num(*x)));
        row.push(Cell::Num(qdd.norm()));
        table.rows.push(row);
    }
    table
}

/// The table of control efforts, the smallest ‖τ‖ and ‖q̈‖, the hardest-working joint.
fn comparison(lq: &Lq, summary: &[Effort]) -> Section {
    let n = lq.n;
    let mut cmp = Section::new("comparison", "Control efforts at the joint level");
    cmp.tables.push(effort_table(n, summary));
    let smallest = |f: fn(&Effort) -> f64| {
        summary
            .iter()
            .min_by(|a, b| f(a).total_cmp(&f(b)))
            .expect("at least one objective")
    };
    let best_tau = smallest(|e| e.2.norm());
    let best_qdd = smallest(|e| e.3.norm());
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
    for (letter, name, tau, _) in summary {
        let Some((k, v)) = tau
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        else {
            continue;
        };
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
    let m_task = lq.rows.len();
    if m_task >= n {
        cmp.notes.push(format!(
            "the robot is not redundant for this task ({n} joints, {m_task} task coordinates): all objectives coincide"
        ));
    }
    cmp
}
