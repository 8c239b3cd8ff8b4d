//! The report pass of `solver = "simulation"`: the trajectory as sections (setup, final
//! state, convergence, task deviation and singularity margin, torques, integration) and
//! the time series for `--csv` and `--plot`.

use super::input::{LawInput, SimulationInput};
use crate::algorithms::closed_loop::Options;
use crate::algorithms::closed_loop::{Sample, Stop, Trajectory};
use crate::algorithms::control::{self, Target, TorqueLaw};
use crate::algorithms::trajectory::{joint_units, Quantity};
use crate::model::{JointKind, RobotModel};
use crate::report::{Cell, Line, Report, Section, Series, Table, Value};

/// The report of a finished run.
pub fn build(input: &SimulationInput, traj: &Trajectory) -> Report {
    report(Ctx {
        model: &input.model,
        law: &input.law,
        law_title: &input.law_title,
        input,
        opts: &input.opts,
        traj,
        scale: input.scale.as_deref(),
        output_interval: input.output_interval,
    })
}

struct Ctx<'a> {
    model: &'a RobotModel,
    law: &'a LawInput,
    law_title: &'a str,
    input: &'a SimulationInput,
    opts: &'a Options,
    traj: &'a Trajectory,
    scale: Option<&'a [f64]>,
    output_interval: f64,
}

fn norm(e: &[f64], idx: &[usize]) -> f64 {
    idx.iter().map(|&i| e[i] * e[i]).sum::<f64>().sqrt()
}

/// The largest value of `f` over the samples, and when.
fn arg_max(traj: &Trajectory, f: impl Fn(&Sample) -> f64) -> (f64, f64) {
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
    fn new(model: &RobotModel, law: &LawInput) -> Self {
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
        let det = match law.builtin() {
            Some(TorqueLaw::JointDecomposition { joint, .. }) => {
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
        } else if let Some(k) = law.error_len() {
            vec![""; k]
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
    fn error_unit(&self, target: &Target) -> &'static str {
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
    if let Some(TorqueLaw::Cartesian { p_d, .. } | TorqueLaw::JointDecomposition { p_d, .. }) =
        c.law.builtin()
    {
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
    push_written_law(&mut setup, c);
    push_plant(&mut setup, c);
    push_disturbances(&mut setup, c, u);
    setup
}

/// A written law: how its reference is given, its states' z(0) and its regressor.
fn push_written_law(setup: &mut Section, c: &Ctx) {
    let LawInput::User(law) = c.law else {
        return;
    };
    if let Some(r) = &law.reference {
        setup.push("reference", "reference", Value::Text(r.clone()));
    }
    for s in &law.states {
        setup.push(
            &format!("{}_0", s.name),
            &format!("{}(0)", s.name),
            Value::Vector(s.initial.clone()),
        );
    }
    if let Some(a) = &law.regressor {
        let terms: Vec<String> = a
            .iter()
            .enumerate()
            .map(|(k, (e, _))| format!("a{} = {e}", k + 1))
            .collect();
        setup.push(
            "regressor",
            "Y(q, q̇, q̇_r, q̈_r) a = M q̈_r + S q̇_r + g",
            Value::Text(format!(
                "Y is {}×{}; {}",
                c.model.dof(),
                a.len(),
                terms.join(", ")
            )),
        );
        setup.push(
            "a_Y",
            "a_Y (the controller's model)",
            Value::Vector(a.iter().map(|x| x.1).collect()),
        );
        setup.notes.push("regressor: the minimal parametrization of M q̈_r + S q̇_r + g in the standard parameters of each link (m_i, h_i = m_i c_i, I_i about the link frame's origin); a_Y at the controller's model".into());
    }
    if !law.states.is_empty() {
        setup.notes.push(
            "controller states: integrated with the plant, y = (q, q̇, z), at the same tolerances"
                .into(),
        );
    }
    setup.notes.push(
        "written law: compiled once from [controller], evaluated at every integrator stage with the controller's model at the current (t, q, q̇)".into(),
    );
}

/// `[simulation.plant]`: the plant's masses beside the model's, and a note.
fn push_plant(setup: &mut Section, c: &Ctx) {
    let Some(plant) = &c.input.plant else {
        return;
    };
    let masses = |m: &RobotModel| m.bodies.iter().map(|b| b.mass).collect::<Vec<f64>>();
    setup
        .push(
            "plant_masses",
            "plant: link masses",
            Value::Vector(masses(plant)),
        )
        .unit("kg");
    setup
        .push(
            "model_masses",
            "controller model: link masses",
            Value::Vector(masses(c.model)),
        )
        .unit("kg");
    setup.notes.push(
        "model mismatch: the plant is [robot] with the keys of [simulation.plant]; the controller uses [robot]".into(),
    );
}

/// Contact forces and faults: what acts, and when.
fn push_disturbances(setup: &mut Section, c: &Ctx, u: &Units) {
    use crate::algorithms::closed_loop::External;
    for d in &c.input.disturbances {
        let (key, label, v, unit) = match &d.what {
            External::Force { link, force, .. } => (
                "contact_force",
                format!("contact force F on link {}", link + 1),
                force.clone(),
                "N",
            ),
            External::Torque(t) => (
                "fault_torque",
                "actuator fault torque".into(),
                t.clone(),
                u.tau.as_str(),
            ),
        };
        setup.push(key, &label, Value::Vector(v)).unit(unit);
        setup
            .push(&format!("{key}_from"), "from t", Value::Scalar(d.from))
            .unit("s");
        if d.until.is_finite() {
            setup
                .push(&format!("{key}_until"), "until t", Value::Scalar(d.until))
                .unit("s");
        }
    }
}

/// The controller model's mass factors: one scalar when uniform (so that 1e-12 prints as
/// 1.00e-12, not 0.0000), else one per link; the note gives every factor exactly.
fn push_mass_scale(setup: &mut Section, s: &[f64], law: &LawInput) {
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
    if matches!(law.builtin(), Some(TorqueLaw::PdGravity { .. })) && s.iter().all(|x| *x == 0.0) {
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
    for (name, at, k) in state_layout(c.law) {
        fin.push(
            name,
            &format!("{name}(t_final)"),
            Value::Vector(last.states[at..at + k].to_vec()),
        );
    }
    if !last.tau_ext.is_empty() {
        fin.push(
            "tau_ext",
            "τ_ext(t_final)",
            Value::Vector(last.tau_ext.clone()),
        )
        .unit(&u.tau);
    }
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
    for (name, at, k) in state_layout(c.law) {
        push_state_rate(&mut conv, &mut table, c, name, at..at + k);
    }
    let l2 = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut rates = vec![("qdot_norm", "‖q̇(t_final)‖", l2(&last.qd))];
    if !last.error_rate.is_empty() {
        rates.push(("qdot_error", "‖q̇_d − q̇‖ at t_final", l2(&last.error_rate)));
    }
    for (key, label, x) in rates {
        push_with(
            &mut conv,
            key,
            label,
            Value::Scalar(x),
            u.qd_norm.as_deref(),
        );
    }
    conv.push(
        "converged",
        &format!("every target within {tol:e}"),
        Value::Bool(all),
    );
    conv.tables.push(table);
    conv
}

/// One monitored quantity of the convergence table: its key and label, its value per
/// sample and its unit.
struct Monitored<'a> {
    key: String,
    value_key: String,
    label: String,
    unit: Option<&'a str>,
    f: &'a dyn Fn(&Sample) -> f64,
}

/// The quantity at t_final, the time after which it stays within the tolerance, and its
/// table row (initial, final, largest and when, that time); whether it settled.
fn push_monitored(conv: &mut Section, table: &mut Table, c: &Ctx, m: Monitored) -> bool {
    let samples = &c.traj.samples;
    let (first, last) = (&samples[0], samples.last().expect("recorded"));
    let f = m.f;
    let (peak, peak_t) = arg_max(c.traj, f);
    let within = match samples.iter().rposition(|s| f(s) >= c.opts.tolerance) {
        None => Some(0.0),
        Some(i) if i + 1 < samples.len() => Some(samples[i + 1].t),
        Some(_) => None,
    };
    let label = m.label;
    let at_end = format!("{label} at t_final");
    push_with(conv, &m.value_key, &at_end, Value::Scalar(f(last)), m.unit);
    let key = format!("{}_time", m.key);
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
        Cell::Num(f(first)),
        Cell::Num(f(last)),
        Cell::Num(peak),
        Cell::Num(peak_t),
        within.map_or(Cell::Text("not reached".into()), Cell::Num),
    ]);
    within.is_some()
}

/// One target's final error, the time it stays within the tolerance, and its table row;
/// whether it was reached.
fn push_target(conv: &mut Section, table: &mut Table, c: &Ctx, u: &Units, target: &Target) -> bool {
    let e = |s: &Sample| norm(&s.error, &target.indices);
    let label = match target.key.as_str() {
        "p" => "‖p_d − p‖".to_string(),
        k if k.starts_with('e') => format!("|{k}|"),
        k => format!("|{k},d − {k}|"),
    };
    let m = Monitored {
        key: target.key.clone(),
        value_key: format!("{}_error", target.key),
        label,
        unit: Some(u.error_unit(target)).filter(|x| !x.is_empty()),
        f: &e,
    };
    push_monitored(conv, table, c, m)
}

/// The law's states: (name, offset in z, length).
fn state_layout(law: &LawInput) -> Vec<(&str, usize, usize)> {
    let LawInput::User(u) = law else {
        return Vec::new();
    };
    let mut at = 0;
    u.states
        .iter()
        .map(|s| {
            let k = s.initial.len();
            at += k;
            (s.name.as_str(), at - k, k)
        })
        .collect()
}

/// One state's rate ‖ż‖: at t_final, and the time after which it stays within the
/// tolerance (the state settles), with its table row.
fn push_state_rate(
    conv: &mut Section,
    table: &mut Table,
    c: &Ctx,
    name: &str,
    idx: std::ops::Range<usize>,
) {
    let r = |s: &Sample| norm(&s.state_rates, &idx.clone().collect::<Vec<_>>());
    let m = Monitored {
        key: name.to_string(),
        value_key: format!("{name}_rate"),
        label: format!("‖d{name}/dt‖"),
        unit: None,
        f: &r,
    };
    push_monitored(conv, table, c, m);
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
/// The torque plot's bounds ±τ_max when every joint has the same limit (none else).
fn torque_bounds(c: &Ctx) -> Vec<f64> {
    match &c.opts.torque_limit {
        Some(l) if l.iter().all(|x| *x == l[0]) => vec![l[0], -l[0]],
        _ => vec![],
    }
}

fn series(c: &Ctx, u: &Units) -> Vec<Series> {
    let n = c.model.dof();
    let keep = every_interval(&c.traj.samples, c.output_interval);
    let x: Vec<f64> = keep.iter().map(|s| s.t).collect();
    let lines = |label: &dyn Fn(usize) -> String, k: usize, f: &dyn Fn(&Sample, usize) -> f64| {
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
    out.push(mk(
        "tau",
        "joint torques",
        format!("τ [{}]", u.tau),
        lines(&|i| format!("tau{}", i + 1), n, &|s, i| s.tau[i]),
        torque_bounds(c),
    ));
    out.extend(error_series(c, u, &keep));
    out.extend(tau_ext_series(u, &keep));
    for (name, at, k) in state_layout(c.law) {
        out.push(mk(
            name,
            &format!("controller state {name}"),
            name.to_string(),
            lines(&|i| format!("{name}{}", i + 1), k, &|s, i| s.states[at + i]),
            vec![],
        ));
    }
    out
}

/// The samples at least `interval` apart (from the first), and the last one.
fn every_interval(samples: &[Sample], interval: f64) -> Vec<&Sample> {
    let mut keep = Vec::new();
    let mut next = 0.0;
    for (i, s) in samples.iter().enumerate() {
        if s.t >= next || i + 1 == samples.len() {
            keep.push(s);
            next = s.t + interval * (1.0 - 1e-9);
        }
    }
    keep
}

/// τ_ext over time, when something acts on the plant.
fn tau_ext_series(u: &Units, keep: &[&Sample]) -> Option<Series> {
    let n = keep[0].tau_ext.len();
    (n > 0).then(|| Series {
        id: "tau_ext".into(),
        title: "external joint torques (contact J_kᵀF, fault)".into(),
        x_label: "t [s]".into(),
        y_label: format!("τ_ext [{}]", u.tau),
        x: keep.iter().map(|s| s.t).collect(),
        lines: (0..n)
            .map(|i| Line {
                label: format!("tau_ext{}", i + 1),
                y: keep.iter().map(|s| s.tau_ext[i]).collect(),
            })
            .collect(),
        bounds: Vec::new(),
    })
}

/// The regulated errors over time and, for the decomposition, |det J12|.
/// The names of the error components: the task's e_x, e_y, e_z (and the joint target's
/// e_qk), a law's own e1, e2, …, or the joints' e_q1, e_q2, ….
fn error_labels(c: &Ctx, n: usize) -> Vec<String> {
    if c.law.has_task() {
        let m = control::task_dim(c.model);
        let mut l: Vec<String> = ["e_x", "e_y", "e_z"][..m]
            .iter()
            .map(|s| s.to_string())
            .collect();
        if let Some((k, _)) = c.law.joint_target() {
            l.push(format!("e_q{}", k + 1));
        }
        l
    } else if let Some(k) = c.law.error_len() {
        (1..=k).map(|i| format!("e{i}")).collect()
    } else {
        (1..=n).map(|i| format!("e_q{i}")).collect()
    }
}

fn error_series(c: &Ctx, u: &Units, keep: &[&Sample]) -> Vec<Series> {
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
    let labels = error_labels(c, n);
    if keep[0].error.is_empty() {
        return out;
    }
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
