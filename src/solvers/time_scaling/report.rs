//! The report of `time_scaling`, from the typed results: `trajectory`, `rest`,
//! `dynamics`, `minimum_time`, `scaling` or `torques`, `line` and `axes`, the notes and
//! the plots.

use super::compute::line::{LineDynamics, LineTime};
use super::compute::motion::{Binding, Geometry, GridSample, Motion};
use super::compute::{AtRest, Bounded, Scaled, Scaling, Shaped, Solution, Torques};
use super::input::{Case, Input};
use crate::algorithms::dynamics;
use crate::algorithms::trajectory::{joint_units, Quantity, RateBounds, RestToRest, Shape};
use crate::model::RobotModel;
use crate::report::{Cell, Line, Report, Section, Series, Table, Value};
use nalgebra::DVector;

fn fmt_vec(v: &DVector<f64>) -> String {
    crate::report::format::vector(v.as_slice(), 4)
}

/// The unit of a joint-space quantity of `model` (one per joint for mixed chains).
fn unit_of(model: &RobotModel, of: Quantity) -> String {
    joint_units(model, of)
}

/// The report of `outcome`, computed for `input`.
pub fn build(input: &Input, outcome: &Solution) -> Report {
    match outcome {
        Solution::Rest(r) => rest(input, r),
        Solution::Shaped(s) => shaped(input, s),
        Solution::MinimumTime(lt) => minimum_time(input, lt),
    }
}

/// Start = goal: `trajectory` and `rest`.
fn rest(input: &Input, r: &AtRest) -> Report {
    let (model, q) = (&input.model, &input.q0);
    let tu = &unit_of(model, Quantity::Torque);
    let mut traj = Section::new("trajectory", "Trajectory");
    traj.push(
        "profile",
        "profile",
        Value::Text(input.profile.name().into()),
    );
    push_ends(&mut traj, model, q, q);
    let mut sec = Section::new("rest", "At rest at q = q(0) = q(T)");
    sec.push("M", "M(q)", Value::from(&r.m));
    sec.push("gravity", "g(q)", Value::from(&r.g)).unit(tu);
    sec.push("tau", "τ(t) = g(q) at every instant", Value::from(&r.g))
        .unit(tu);
    if let Some(u) = &input.torque {
        sec.push("bound", "τ_max", Value::Vector(u.clone()))
            .unit(tu);
    }
    sec.notes.push(
        "start = goal: nothing moves (q̇ = q̈ = 0), so τ = M(q) q̈ + c(q, q̇) + g(q) = g(q) at every instant, \
         whatever the duration; there is no minimum time to find"
            .into(),
    );
    let mut report = Report::default();
    report.sections.push(traj);
    report.sections.push(sec);
    report
}

/// A fixed shape: `trajectory`, `dynamics`, `minimum_time` under `[bounds]`, `scaling`
/// or `torques` under `[scaling]`, the plots and the note on the method.
fn shaped(input: &Input, s: &Shaped) -> Report {
    let (model, q0) = (&input.model, &input.q0);
    let motion = &s.motion;
    let u = input.torque.as_deref();
    let tu = &unit_of(model, Quantity::Torque);
    let mut report = Report::default();
    report.sections.push(path_section(input, motion));
    report
        .sections
        .push(dynamics_section(model, q0, s.g_max.clone(), u, tu));
    let mut series = Vec::new();
    if let (Some(bd), Some(u)) = (&s.bounded, u) {
        report
            .sections
            .push(minimum_time_section(motion, bd, u, tu));
        let t_min = bd.b.t_min();
        series = profile_series(motion, t_min, "", "at T_min");
        series.extend(torque_series(motion, t_min, Some(u), "tau", "at T_min"));
    }
    match &s.scaling {
        Some(Scaling::Scaled(sc)) => {
            report.sections.push(scaling_section(motion, sc, tu));
            series.extend(scaled_series(motion, sc));
        }
        Some(Scaling::Torques(tq)) => {
            let (sec, more) = torques_section(motion, tq, tu);
            report.sections.push(sec);
            series.extend(more);
        }
        None => {}
    }
    report.series = series;
    report.notes.push(method_note(input, motion));
    report
}

/// The note on how the shaped case was computed.
fn method_note(input: &Input, motion: &Motion) -> String {
    let scaling_bound = matches!(
        &input.case,
        Case::Shaped { scaling: Some(sc), .. } if sc.torque.is_some()
    );
    let space = if matches!(motion.sampler.geometry, Geometry::Joint { .. }) {
        "joint"
    } else {
        "cartesian"
    };
    format!(
        "τ(t) = (M(q) q″ + c(q, q′))/T² + g(q) along the {} {} path; {} on {} grid samples and refined by \
         golden-section search.",
        motion.sampler.shape.name(),
        space,
        if input.torque.is_some() || scaling_bound {
            "T_min = 1/√x_max with x_max = min over t, i of (±τ_max,i − g_i)/(M q″ + c)_i, found"
        } else {
            "the peaks of |τ_i| found"
        },
        motion.grid.len()
    )
}

/// `trajectory` of a fixed shape: the ends and Δq, or the Cartesian ends and length.
fn path_section(input: &Input, motion: &Motion) -> Section {
    let (model, q0, q1) = (&input.model, &input.q0, &input.q1);
    let mut traj = Section::new("trajectory", "Trajectory");
    traj.push(
        "profile",
        "profile",
        Value::Text(motion.sampler.shape.name().into()),
    );
    push_ends(&mut traj, model, q0, q1);
    match &motion.sampler.geometry {
        Geometry::Joint { dq, .. } => {
            traj.push("delta", "Δq = q(T) − q(0)", Value::from(dq))
                .unit(&unit_of(model, Quantity::Position));
        }
        Geometry::Cartesian { p0, p1, dp } => {
            traj.push("p_start", "p(0)", Value::from(p0)).unit("m");
            traj.push("p_goal", "p(T)", Value::from(p1)).unit("m");
            traj.push("length", "L = ‖p(T) − p(0)‖", Value::Scalar(dp.norm()))
                .unit("m");
        }
    }
    traj
}

/// `minimum_time`: T_min of the shape, where and by which joint the bound binds, the
/// textbook value with the bound at t = 0, the peaks and the torque table at T_min.
fn minimum_time_section(motion: &Motion, bd: &Bounded, u: &[f64], tu: &str) -> Section {
    let b = &bd.b;
    let t_min = b.t_min();
    let mut mt = Section::new("minimum_time", "Minimum time of the given shape");
    mt.push("T_min", "T_min", Value::Scalar(t_min)).unit("s");
    mt.push(
        "binding_time",
        "binding instant t*",
        Value::Scalar(b.sample.tau * t_min),
    )
    .unit("s");
    mt.push("binding_fraction", "t*/T_min", Value::Scalar(b.sample.tau));
    mt.push(
        "binding_joint",
        "binding joint",
        Value::Int(b.joint as i64 + 1),
    );
    let tau_star = b.sample.torque(b.joint, t_min);
    mt.push(
        "binding_side",
        "sign of τ at t*",
        Value::Text(if tau_star >= 0.0 { "+" } else { "-" }.into()),
    );
    if bd.h0.is_finite() {
        mt.push(
            "T_start",
            "T with the bound at t = 0: √(|a(0)| / (τ_max ∓ g(q(0))))",
            Value::Scalar(1.0 / bd.h0.sqrt()),
        )
        .unit("s");
    }
    mt.push(
        "binds_at_start",
        "the bound binds at t = 0",
        Value::Bool(bd.at_start),
    );
    mt.push(
        "peak_torque",
        "max |τ_i(t)| at T_min",
        Value::Vector(bd.peaks.clone()),
    )
    .unit(tu);
    let model = motion.sampler.model;
    mt.tables.push(torque_table(
        model,
        &bd.table,
        t_min,
        Some(u),
        "torque",
        "torques at T_min",
    ));
    mt.notes.push(binding_note(motion, bd));
    mt.notes.extend(active_note(b));
    mt
}

/// The intervals where the bound is active, when it is over whole intervals.
fn active_note(b: &Binding) -> Option<String> {
    let t_min = b.t_min();
    let spans: Vec<(f64, f64)> = b.active.iter().copied().filter(|(a, e)| e > a).collect();
    if spans.is_empty() {
        return None;
    }
    let list: Vec<String> = spans
        .iter()
        .map(|(a, e)| format!("[{:.4}, {:.4}] s", a * t_min, e * t_min))
        .collect();
    Some(format!(
        "the bound is active over whole intervals: {} (the reported instant is the first)",
        list.join(", ")
    ))
}

/// `scaling` under the bound u: τ(0) and the peaks at T, feasibility, k = T_min/T, the
/// textbook k and the torque table at T.
fn scaling_section(motion: &Motion, sc: &Scaled, tu: &str) -> Section {
    let (t, u, k) = (sc.t, &sc.u, sc.k);
    let n = u.len();
    let mut sec = Section::new("scaling", "Uniform time scaling of a given motion time");
    sec.push("T", "T", Value::Scalar(t)).unit("s");
    sec.push("bound", "τ_max", Value::Vector(u.to_vec()))
        .unit(tu);
    let tau0: Vec<f64> = (0..n).map(|i| sc.s0.torque(i, t)).collect();
    sec.push("tau_start", "τ(0) at T", Value::Vector(tau0))
        .unit(tu);
    let peak_time = sc.worst.tau * t;
    sec.push(
        "peak_torque",
        "max |τ_i(t)| at T",
        Value::Vector(sc.peaks.clone()),
    )
    .unit(tu);
    sec.push(
        "peak_time",
        "instant of the largest |τ_i|/τ_max,i",
        Value::Scalar(peak_time),
    )
    .unit("s");
    let feasible = k <= 1.0 + 1e-12;
    sec.push("feasible", "T is feasible", Value::Bool(feasible));
    sec.push("k", "k = T_min/T", Value::Scalar(k));
    sec.push("T_scaled", "T_s = k T", Value::Scalar(k * t))
        .unit("s");
    let k_start = sc.h0.is_finite().then(|| 1.0 / sc.h0.sqrt() / t);
    if let Some(ks) = k_start {
        sec.push(
            "k_start",
            "k from the bound at t = 0 (textbook)",
            Value::Scalar(ks),
        );
    }
    let peak = (sc.peaks[sc.wj], u[sc.wj], sc.wj, peak_time);
    sec.notes
        .push(feasibility_note(t, k, peak, n, sc.b.sample.tau * k * t));
    if let Some(ks) = k_start {
        sec.notes.push(k_start_note(ks, k));
    }
    let model = motion.sampler.model;
    sec.tables.push(torque_table(
        model,
        &sc.table,
        t,
        Some(u),
        "torque_T",
        "torques at T",
    ));
    sec
}

/// The plots of `[scaling]`: the torques at T and at k T.
fn scaled_series(motion: &Motion, sc: &Scaled) -> Vec<Series> {
    let u = Some(sc.u.as_slice());
    let mut series = torque_series(motion, sc.t, u, "tau_T", "at T");
    series.extend(torque_series(
        motion,
        sc.k * sc.t,
        u,
        "tau_scaled",
        "after scaling, T_s = k T",
    ));
    series
}

/// `torques`: with no bound, the torques along the motion at the given duration T.
fn torques_section(motion: &Motion, tq: &Torques, tu: &str) -> (Section, Vec<Series>) {
    let Torques {
        t,
        s0,
        s1,
        peaks,
        table,
    } = tq;
    let t = *t;
    let n = motion.sampler.model.dof();
    let mut sec = Section::new("torques", "Torques along the motion at the given duration");
    sec.push("T", "T", Value::Scalar(t)).unit("s");
    let tau0: Vec<f64> = (0..n).map(|i| s0.torque(i, t)).collect();
    let tau1: Vec<f64> = (0..n).map(|i| s1.torque(i, t)).collect();
    sec.push("tau_start", "τ(0) at T", Value::Vector(tau0))
        .unit(tu);
    sec.push("tau_end", "τ(T) at T", Value::Vector(tau1))
        .unit(tu);
    sec.push(
        "peak_torque",
        "max |τ_i(t)| at T",
        Value::Vector(peaks.iter().map(|(x, _)| *x).collect()),
    )
    .unit(tu);
    sec.push(
        "peak_time",
        "instant of each joint's largest |τ_i|",
        Value::Vector(peaks.iter().map(|(_, s)| s.tau * t).collect()),
    )
    .unit("s");
    sec.notes.push(
        "no [bounds]: the torques at the given duration only (no minimum time, no scaling factor)"
            .into(),
    );
    let model = motion.sampler.model;
    sec.tables.push(torque_table(
        model,
        table,
        t,
        None,
        "torque_T",
        "torques at T",
    ));
    let mut series = profile_series(motion, t, "", "at T");
    series.extend(torque_series(motion, t, None, "tau_T", "at T"));
    (sec, series)
}

/// `profile = "minimum_time"`: `trajectory`, `dynamics`, `line`, `axes` (M diagonal)
/// and the plots along the line.
fn minimum_time(input: &Input, lt: &LineTime) -> Report {
    let (model, q0, q1) = (&input.model, &input.q0, &input.q1);
    let (ld, dq) = (&lt.ld, &lt.dq);
    let tu = &unit_of(model, Quantity::Torque);
    let mut traj = Section::new("trajectory", "Trajectory");
    traj.push("profile", "profile", Value::Text("minimum_time".into()));
    push_ends(&mut traj, model, q0, q1);
    traj.push("delta", "Δq = q(T) − q(0)", Value::from(dq))
        .unit(&unit_of(model, Quantity::Position));
    let mut dynsec = Section::new("dynamics", "Dynamics along the line q = q(0) + Δq s");
    dynsec.push("M", "M(q)", Value::from(&ld.m_start));
    dynsec
        .push("m_line", "m = M(q) Δq", Value::from(&ld.m))
        .unit(tu);
    if lt.speed.is_some() {
        dynsec
            .push(
                "c_line",
                "c = c(q, Δq) (the coefficient of ṡ²)",
                Value::from(&ld.c),
            )
            .unit(tu);
    }
    dynsec.push("g", "g(q)", Value::from(&ld.g)).unit(tu);
    let mut report = Report::default();
    report.sections.push(traj);
    report.sections.push(dynsec);
    let mut ls = line_section(ld, &lt.rates, &lt.line, tu);
    if let Some(speed) = lt.speed {
        speed_items(&mut ls, ld, &lt.line, speed, tu);
    }
    report.sections.push(ls);
    if let Some(per_axis) = &lt.axes {
        report.sections.push(axes_section(lt, per_axis));
    }
    report.series = line_series(model, ld, &lt.rates, &lt.line, q0, dq, &lt.torque);
    report.notes.push(match lt.speed {
        None => "along q = q(0) + Δq s the dynamics are τ = (M Δq) s̈ + g with constant coefficients (checked at \
         several points), so the rest-to-rest minimum time is bang-bang in s (bang-coast-bang under velocity bounds)."
            .into(),
        Some(_) => "along q = q(0) + Δq s the dynamics are τ = (M Δq) s̈ + c(q, Δq) ṡ² + g with constant \
         coefficients (checked at several points); the joints with M Δq = 0 and c ≠ 0 bound the path speed, \
         so the rest-to-rest minimum time is bang-bang in s, bang-coast-bang where the bang-bang peak \
         speed would exceed that bound."
            .into(),
    });
    report
}

/// The path-speed bound of a velocity-dependent term: ṡ_max, its joint and the peak
/// torques with c ṡ² at the peak speed (|c_i ṡ² + g_i| is largest at ṡ = 0 or at the
/// peak, m_i s̈ + g_i where c_i = 0).
fn speed_items(
    ls: &mut Section,
    ld: &LineDynamics,
    line: &RestToRest,
    speed: (f64, usize),
    tu: &str,
) {
    let (v, joint) = speed;
    ls.push(
        "speed_max",
        "ṡ_max = min_i √((τ_max,i − sign(c_i) g_i)/|c_i|) (velocity-dependent term)",
        Value::Scalar(v),
    )
    .unit("1/s");
    ls.push(
        "speed_joint",
        "joint whose c_i ṡ² sets ṡ_max",
        Value::Int(joint as i64 + 1),
    );
    let w = line.v_peak * line.v_peak;
    let tiny = 1e-12 * ld.m.amax().max(ld.c.amax());
    let peak: Vec<f64> = (0..ld.m.len())
        .map(|i| match ld.c[i].abs() <= tiny {
            true => (ld.m[i] * line.accel + ld.g[i])
                .abs()
                .max((ld.g[i] - ld.m[i] * line.decel).abs()),
            false => (ld.c[i] * w + ld.g[i]).abs().max(ld.g[i].abs()),
        })
        .collect();
    ls.items.retain(|i| i.key != "peak_torque");
    let coast: Vec<f64> = (0..ld.m.len()).map(|i| ld.c[i] * w + ld.g[i]).collect();
    for item in ls.items.iter_mut() {
        match item.key.as_str() {
            "tau_accel" => item.label = "τ at the start (ṡ = 0, accelerating)".into(),
            "tau_decel" => item.label = "τ at the stop (ṡ = 0, decelerating)".into(),
            "tau_coast" => {
                item.label = "τ while coasting (c ṡ² + g at the peak speed)".into();
                item.value = Value::Vector(coast.clone());
            }
            _ => {}
        }
    }
    ls.push(
        "peak_torque",
        "max |τ_i| (with c ṡ² at the peak speed)",
        Value::Vector(peak),
    )
    .unit(tu);
}

/// q(0), q(T) and, for a joint-space line, Δq, in the joints' units.
fn push_ends(traj: &mut Section, model: &RobotModel, q0: &DVector<f64>, q1: &DVector<f64>) {
    let qu = &unit_of(model, Quantity::Position);
    traj.push("q_start", "q(0)", Value::from(q0)).unit(qu);
    traj.push("q_goal", "q(T)", Value::from(q1)).unit(qu);
}

/// `dynamics`: M(q(0)), the largest |g_i| along the path and the bound.
fn dynamics_section(
    model: &RobotModel,
    q0: &DVector<f64>,
    g_max: Vec<f64>,
    u: Option<&[f64]>,
    tu: &str,
) -> Section {
    let mut dynsec = Section::new("dynamics", "Dynamics along the path");
    let m0 = dynamics::mass_matrix(model, q0);
    dynsec.push("M_start", "M(q(0))", Value::from(&m0));
    dynsec
        .push(
            "gravity_max",
            "max |g_i(q)| along the path",
            Value::Vector(g_max),
        )
        .unit(tu);
    if let Some(u) = u {
        dynsec
            .push("bound", "τ_max", Value::Vector(u.to_vec()))
            .unit(tu);
    }
    dynsec
}

/// Where the bound binds: at t = 0 (the textbook closed form holds) or elsewhere.
fn binding_note(motion: &Motion, bd: &Bounded) -> String {
    let (b, s0, h0, at_start) = (&bd.b, &bd.s0, bd.h0, bd.at_start);
    let n = motion.sampler.model.dof();
    let shape = motion.sampler.shape;
    let t_min = b.t_min();
    let joint_name = if n == 1 {
        String::new()
    } else {
        format!(" of joint {}", b.joint + 1)
    };
    if at_start {
        return format!(
            "the bound{joint_name} binds at t = 0, where q′ = 0 and gravity {}: the textbook closed form \
             T_min = √(|M(q(0)) q″(0)| / (τ_max ∓ g(q(0)))) holds{}",
            if s0.gravity[b.joint].abs() < 1e-12 {
                "vanishes"
            } else {
                "is included"
            },
            if n == 1 && matches!(shape, Shape::Cubic) {
                " (for a cubic from rest, T_min = √(6|Δ| I/u_max))"
            } else {
                ""
            }
        );
    }
    let extra = if h0.is_finite() {
        format!(
            "; assuming the bound binds at t = 0 would give T = {:.4} s < T_min, an unfeasible time",
            1.0 / h0.sqrt()
        )
    } else {
        " (q″(0) = 0: the bound cannot bind at t = 0)".to_string()
    };
    format!(
        "the bound{joint_name} binds at t* = {:.4} s (t*/T = {:.4}, q = {}), not at t = 0{extra}",
        b.sample.tau * t_min,
        b.sample.tau,
        fmt_vec(&b.sample.q)
    )
}

/// Whether T is feasible, from the worst joint's peak (|τ|, τ_max, joint, instant), and
/// otherwise where the bound binds after scaling.
fn feasibility_note(t: f64, k: f64, peak: (f64, f64, usize, f64), n: usize, binds: f64) -> String {
    let (tau, u, wj, peak_time) = peak;
    let joint = if n == 1 {
        String::new()
    } else {
        format!(" (joint {})", wj + 1)
    };
    if k <= 1.0 + 1e-12 {
        format!(
            "T = {t} s is feasible: the largest |τ|/τ_max is {:.4}{joint} at t = {peak_time:.4} s; \
             the motion may be sped up uniformly by k = {k:.4} < 1",
            tau / u
        )
    } else {
        format!(
            "T = {t} s is unfeasible: |τ| reaches {tau:.4} > {u}{joint} at t = {peak_time:.4} s; the minimum \
             uniform scaling is k = {k:.4}, T_s = {:.4} s, where the bound binds at t = {binds:.4} s",
            k * t,
        )
    }
}

/// Whether the textbook factor (bound at t = 0) is the exact one.
fn k_start_note(ks: f64, k: f64) -> String {
    if (ks - k).abs() <= 1e-9 * k {
        "the largest violating torque occurs where gravity does not limit the scaling (t = 0), \
         so k from the bound at t = 0 is exact"
            .into()
    } else {
        format!(
            "k from the bound at t = 0 would be {ks:.4}, which {}: the exact factor is k = {k:.4}",
            if ks < k {
                "leaves the motion unfeasible"
            } else {
                "is more than needed"
            }
        )
    }
}

/// Rows at the table's samples (t/T = 0, 0.1, …, 1 and the instants of interest): q, q̇,
/// q̈ and the torque parts at T (and |τ|/τ_max under a bound).
fn torque_table(
    model: &RobotModel,
    samples: &[GridSample],
    t_total: f64,
    u: Option<&[f64]>,
    id: &str,
    title: &str,
) -> Table {
    let n = model.dof();
    let mut columns = vec!["t [s]".to_string()];
    if n > 1 {
        columns.push("joint".into());
    }
    let with = |c: &str, q: Quantity| format!("{c} [{}]", unit_of(model, q));
    columns.extend([
        with("q", Quantity::Position),
        with("q̇", Quantity::Velocity),
        with("q̈", Quantity::Acceleration),
        "M q̈".into(),
        "c(q, q̇)".into(),
        "g(q)".into(),
        with("τ", Quantity::Torque),
    ]);
    if u.is_some() {
        columns.push("|τ|/τ_max".into());
    }
    let mut rows = Vec::new();
    for s in samples {
        let tau = s.tau;
        let t2 = t_total * t_total;
        for i in 0..n {
            let mut row = vec![Cell::Num(tau * t_total)];
            if n > 1 {
                row.push(Cell::Text(format!("{}", i + 1)));
            }
            let tq = s.torque(i, t_total);
            row.extend([
                Cell::Num(s.q[i]),
                Cell::Num(s.qp[i] / t_total),
                Cell::Num(s.qpp[i] / t2),
                Cell::Num(s.inertial[i] / t2),
                Cell::Num(s.velocity[i] / t2),
                Cell::Num(s.gravity[i]),
                Cell::Num(tq),
            ]);
            if let Some(u) = u {
                row.push(Cell::Num(tq.abs() / u[i]));
            }
            rows.push(row);
        }
    }
    Table {
        id: id.into(),
        title: format!("{title} = {} s", crate::report::format::num(t_total, 4)),
        columns,
        rows,
    }
}

/// q, q̇, q̈ over time at duration T (one plot each, a line per joint).
fn profile_series(motion: &Motion, t_total: f64, suffix: &str, when: &str) -> Vec<Series> {
    let x: Vec<f64> = motion.grid.iter().map(|s| s.tau * t_total).collect();
    let t2 = t_total * t_total;
    let grid = &motion.grid;
    let title = |what: &str| {
        format!(
            "{what} {when} = {} s",
            crate::report::format::num(t_total, 4)
        )
    };
    joint_profiles(motion.sampler.model, x, suffix, &title, &|k, i, order| {
        let s = &grid[k];
        match order {
            0 => s.q[i],
            1 => s.qp[i] / t_total,
            _ => s.qpp[i] / t2,
        }
    })
}

/// The plots `q`, `qdot`, `qddot` (+ `suffix`) over `x`, a line per joint, in the joints'
/// units; `f(k, i, order)` is the order-th derivative of q_i at sample k.
fn joint_profiles(
    model: &RobotModel,
    x: Vec<f64>,
    suffix: &str,
    title: &dyn Fn(&str) -> String,
    f: &dyn Fn(usize, usize, usize) -> f64,
) -> Vec<Series> {
    let kinds = [
        ("q", "position", "q", Quantity::Position),
        ("qdot", "velocity", "q̇", Quantity::Velocity),
        ("qddot", "acceleration", "q̈", Quantity::Acceleration),
    ];
    kinds
        .iter()
        .enumerate()
        .map(|(order, (id, what, sym, of))| Series {
            id: format!("{id}{suffix}"),
            title: title(what),
            x_label: "t [s]".into(),
            y_label: format!("{sym} [{}]", unit_of(model, *of)),
            lines: (0..model.dof())
                .map(|i| Line {
                    label: format!("{sym}{}", i + 1),
                    y: (0..x.len()).map(|k| f(k, i, order)).collect(),
                })
                .collect(),
            x: x.clone(),
            bounds: Vec::new(),
        })
        .collect()
}

/// One plot per joint: τ with its inertial, velocity and gravity parts, and ±τ_max.
fn torque_series(
    motion: &Motion,
    t_total: f64,
    u: Option<&[f64]>,
    id: &str,
    when: &str,
) -> Vec<Series> {
    let x: Vec<f64> = motion.grid.iter().map(|s| s.tau * t_total).collect();
    let model = motion.sampler.model;
    let n = model.dof();
    let t2 = t_total * t_total;
    (0..n)
        .map(|i| {
            let line = |label: &str, f: &dyn Fn(&GridSample) -> f64| Line {
                label: label.into(),
                y: motion.grid.iter().map(f).collect(),
            };
            let mut lines = vec![line("τ (total)", &|s| s.torque(i, t_total))];
            lines.push(line("M q̈ (inertial)", &|s| s.inertial[i] / t2));
            if motion.grid.iter().any(|s| s.velocity[i].abs() > 1e-12) {
                lines.push(line("c (velocity)", &|s| s.velocity[i] / t2));
            }
            lines.push(line("g (gravity)", &|s| s.gravity[i]));
            Series {
                id: if n == 1 {
                    id.to_string()
                } else {
                    format!("{id}_{}", i + 1)
                },
                title: format!(
                    "torque{} {when} = {t_total:.4} s",
                    if n == 1 {
                        String::new()
                    } else {
                        format!(" of joint {}", i + 1)
                    }
                ),
                x_label: "t [s]".into(),
                y_label: format!("τ [{}]", Quantity::Torque.unit(model.joints[i].kind)),
                x: x.clone(),
                lines,
                bounds: u.map_or_else(Vec::new, |u| vec![u[i], -u[i]]),
            }
        })
        .collect()
}

/// `line`: the bang-bang (bang-coast-bang) motion along the straight line.
fn line_section(ld: &LineDynamics, r: &RateBounds, line: &RestToRest, tu: &str) -> Section {
    let (hi, lo) = (r.hi, r.lo);
    let mut ls = Section::new("line", "Minimum time along the straight line");
    ls.push("accel_max", "s̈_max (acceleration)", Value::Scalar(hi))
        .unit("1/s²");
    ls.push("decel_max", "|s̈_min| (deceleration)", Value::Scalar(-lo))
        .unit("1/s²");
    ls.push(
        "accel_joint",
        "joint that limits the acceleration",
        Value::Int(r.hi_by as i64 + 1),
    );
    ls.push(
        "decel_joint",
        "joint that limits the deceleration",
        Value::Int(r.lo_by as i64 + 1),
    );
    ls.push("T", "T*", Value::Scalar(line.total())).unit("s");
    ls.push(
        "t_switch",
        "switching instant t_s",
        Value::Scalar(line.t_accel),
    )
    .unit("s");
    if line.t_coast > 0.0 {
        ls.push(
            "t_coast_end",
            "end of the coast",
            Value::Scalar(line.switches().1),
        )
        .unit("s");
    }
    let tau_acc = &ld.m * hi + &ld.g;
    let tau_dec = &ld.m * lo + &ld.g;
    ls.push("tau_accel", "τ while accelerating", Value::from(&tau_acc))
        .unit(tu);
    if line.t_coast > 0.0 {
        ls.push("tau_coast", "τ while coasting", Value::from(&ld.g))
            .unit(tu);
    }
    ls.push("tau_decel", "τ while decelerating", Value::from(&tau_dec))
        .unit(tu);
    let peak: Vec<f64> = (0..ld.m.len())
        .map(|i| tau_acc[i].abs().max(tau_dec[i].abs()))
        .collect();
    ls.push("peak_torque", "max |τ_i|", Value::Vector(peak))
        .unit(tu);
    ls.notes.push(line_note(line, hi, lo));
    ls
}

/// How the line runs: bang-bang or bang-coast-bang, with the switching instants.
fn line_note(line: &RestToRest, hi: f64, lo: f64) -> String {
    let coast = line.t_coast > 0.0;
    format!(
        "{}: accelerate at s̈ = {hi:.4} until t_s = {:.4} s{}, then decelerate at {:.4}; \
         gravity makes the switching asymmetric when the two rates differ",
        if coast {
            "bang-coast-bang"
        } else {
            "bang-bang"
        },
        line.t_accel,
        if coast {
            format!(
                ", coast at ṡ = {:.4} until {:.4} s",
                line.v_peak,
                line.switches().1
            )
        } else {
            String::new()
        },
        -lo
    )
}

/// `axes`: with M diagonal and constant, each joint alone, m_i q̈_i + g_i = τ_i, in its
/// own minimum time.
fn axes_section(lt: &LineTime, per_axis: &[(usize, RestToRest)]) -> Section {
    let (dq, line) = (&lt.dq, &lt.line);
    let n = dq.len();
    let mut sec = Section::new("axes", "Decoupled axes: each joint in its own minimum time");
    let mut times = vec![0.0; n];
    let mut switches = vec![0.0; n];
    for (i, r) in per_axis {
        times[*i] = r.total();
        switches[*i] = r.t_accel;
    }
    let (slow, t_star) = per_axis
        .iter()
        .map(|(i, r)| (*i, r.total()))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .expect("some joint moves");
    let first = &per_axis[0].1;
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (a.abs() + b.abs()).max(1e-300);
    let straight = per_axis.iter().all(|(_, r)| {
        same(r.total(), first.total())
            && same(r.t_accel, first.t_accel)
            && same(r.t_coast, first.t_coast)
    });
    sec.push("T", "T_i per joint", Value::Vector(times))
        .unit("s");
    sec.push("t_switch", "switching instants", Value::Vector(switches))
        .unit("s");
    sec.push("T_star", "T* = max_i T_i", Value::Scalar(t_star))
        .unit("s");
    sec.push(
        "slowest_joint",
        "joint that sets T*",
        Value::Int(slow as i64 + 1),
    );
    sec.push(
        "straight",
        "the decoupled path is straight",
        Value::Bool(straight),
    );
    sec.tables.push(axes_table(lt, per_axis));
    sec.notes.push(if straight {
        "every moving joint runs the same normalized profile: the joint-space path is straight".into()
    } else {
        format!(
            "the joints finish at different times or switch at different fractions: the path is not \
             straight; keeping it straight takes T = {:.4} s (section `line`)",
            line.total()
        )
    });
    sec
}

/// The table of `axes`: per moving joint Δq, M_ii, g_i, its rates and times.
fn axes_table(lt: &LineTime, per_axis: &[(usize, RestToRest)]) -> Table {
    let (ld, dq) = (&lt.ld, &lt.dq);
    let mut table = Table {
        id: "axes".into(),
        title: String::new(),
        columns: [
            "joint",
            "Δq",
            "M_ii",
            "g_i",
            "accel",
            "decel",
            "t_switch [s]",
            "T_i [s]",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    for (i, r) in per_axis {
        let i = *i;
        table.rows.push(vec![
            Cell::Text(format!("{}", i + 1)),
            Cell::Num(dq[i]),
            Cell::Num(ld.m_start[(i, i)]),
            Cell::Num(ld.g[i]),
            Cell::Num(r.accel),
            Cell::Num(r.decel),
            Cell::Num(r.t_accel),
            Cell::Num(r.total()),
        ]);
    }
    table
}

/// Series along the straight-line solution: q, q̇, q̈ and each joint's torque.
fn line_series(
    model: &RobotModel,
    ld: &LineDynamics,
    r: &RateBounds,
    line: &RestToRest,
    q0: &DVector<f64>,
    dq: &DVector<f64>,
    u: &[f64],
) -> Vec<Series> {
    let total = line.total();
    let mut xs: Vec<f64> = (0..=400).map(|k| total * k as f64 / 400.0).collect();
    let (a, b) = line.switches();
    xs.extend([a, b]);
    xs.sort_by(f64::total_cmp);
    let st: Vec<_> = xs.iter().map(|t| line.at(*t)).collect();
    let title = |what: &str| {
        format!(
            "{what}, straight line, T* = {} s",
            crate::report::format::num(total, 4)
        )
    };
    let mut series = joint_profiles(model, xs.clone(), "", &title, &|k, i, order| match order {
        0 => q0[i] + dq[i] * st[k].s,
        1 => dq[i] * st[k].ds,
        _ => dq[i] * st[k].dds,
    });
    series.extend(line_torque_series(model, ld, r, line, &xs, u));
    series
}

/// One plot per joint: τ = m_i s̈ + c_i ṡ² + g_i (piecewise constant where c_i = 0),
/// with g_i and ±τ_max.
fn line_torque_series(
    model: &RobotModel,
    ld: &LineDynamics,
    r: &RateBounds,
    line: &RestToRest,
    xs: &[f64],
    u: &[f64],
) -> Vec<Series> {
    let n = model.dof();
    let total = line.total();
    let mut series = Vec::new();
    for (i, ui) in u.iter().enumerate() {
        // The torque is piecewise constant: evaluate each sample in its phase.
        let y: Vec<f64> = xs
            .iter()
            .map(|t| {
                let sdd = match line.phase(*t) {
                    0 => r.hi,
                    1 => 0.0,
                    _ => r.lo,
                };
                let ds = line.at(*t).ds;
                ld.m[i] * sdd + ld.c[i] * ds * ds + ld.g[i]
            })
            .collect();
        series.push(Series {
            id: if n == 1 {
                "tau".into()
            } else {
                format!("tau_{}", i + 1)
            },
            title: format!(
                "torque of joint {}, straight line, T* = {total:.4} s",
                i + 1
            ),
            x_label: "t [s]".into(),
            y_label: format!("τ [{}]", Quantity::Torque.unit(model.joints[i].kind)),
            x: xs.to_vec(),
            lines: vec![
                Line {
                    label: "τ (total)".into(),
                    y,
                },
                Line {
                    label: "g (gravity)".into(),
                    y: vec![ld.g[i]; xs.len()],
                },
            ],
            bounds: vec![*ui, -*ui],
        });
    }
    series
}
