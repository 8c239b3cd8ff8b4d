//! `solver = "cooperative"`: Cartesian (PP) robots rigidly holding one payload that moves
//! rest to rest along a straight path p(s) = p₀ + u s, s ∈ [0, L], in minimum time under
//! bounds on every joint force, with the forces that minimize H = Σ w τ² at every instant.
//!
//! Each robot's joints point along world ±x and ±y (robot B's vertical axis may point
//! down, as in the exam). Joint k of robot j moves the mass M_jk (m₁ + m₂ for joint 1, m₂
//! for joint 2); with F_j the force robot j applies to the payload, joint (j, k) with axis
//! σ e_d obeys τ_jk = M_jk σ (p̈_d − g_d) + σ F_j,d, and the payload m_p (p̈ − g) = Σ F_j.
//! Summing over the joints along each world axis d eliminates the exchanged forces:
//!
//!   Σ_{(j,k) on d} σ_jk τ_jk = M_d (p̈_d − g_d),   M_d = m_p + Σ_{(j,k) on d} M_jk,
//!
//! i.e. A τ = M (u s̈ − g). The feasible s̈ form an interval [−a_dec, a_acc] (each axis d
//! with u_d ≠ 0 bounds it through |M_d (u_d s̈ − g_d)| ≤ U_d = Σ U_jk), so the minimum
//! time is bang-bang in s (bang-coast-bang under a speed bound); for a horizontal path
//! in a vertical plane T* = 2√(L m_tot/τ_max). At each instant the load of each axis is
//! then shared by the weighted minimum-norm solution that respects the bounds
//! (τ_jk = σ_jk clamp(λ/w_j, ±U_jk), λ by water-filling), which minimizes H among all
//! minimum-time solutions; the null space of A holds the internal forces.
//! See: Robotics 2, 4 Feb 2021, Ex. 2, eqs. (1)–(9).

use crate::algorithms::trajectory::{RateBounds, RestToRest};
use crate::error::{ensure_finite, unsolvable};
use crate::numerics::boxqp::water_fill;
use crate::problem::read::positive_per_joint;
use crate::problem::team::{TeamRobot, TeamSection};
use crate::problem::{Env, Name, Num};
use crate::report::finite::first_non_finite;
use crate::report::{Cell, Line, Report, Section, Series, Table, Value};
use toml::Spanned;

/// One joint of the team.
#[derive(Debug, Clone)]
struct TeamJoint {
    /// `A1`, `B2`, ...
    name: String,
    robot: usize,
    /// World axis: 0 = x, 1 = y.
    axis: usize,
    /// +1 or −1: the joint's direction along the world axis.
    sign: f64,
    /// Mass the joint moves along its axis [kg].
    mass: f64,
    bound: f64,
    weight: f64,
}

fn axis_of(text: &str) -> Option<(usize, f64)> {
    match text {
        "x" | "+x" => Some((0, 1.0)),
        "-x" => Some((0, -1.0)),
        "y" | "+y" => Some((1, 1.0)),
        "-y" => Some((1, -1.0)),
        _ => None,
    }
}

const AXES: [&str; 2] = ["x", "y"];

/// The longest robot name: it becomes part of plot file names.
pub const NAME_MAX: usize = 32;

/// The team as read from `[team]`: gravity, the payload's path and every joint.
struct Team {
    g: Vec<f64>,
    mp: f64,
    /// ‖p_fin − p_in‖ [m] and the unit direction u of the path.
    length: f64,
    u: [f64; 2],
    v_max: Option<f64>,
    joints: Vec<TeamJoint>,
    /// m_p + every link mass [kg].
    mass_total: f64,
    names: Vec<String>,
}

impl Team {
    fn on(&self, d: usize) -> impl Iterator<Item = &TeamJoint> {
        self.joints.iter().filter(move |jt| jt.axis == d)
    }

    /// Indices of the joints along world axis d.
    fn indices(&self, d: usize) -> Vec<usize> {
        (0..self.joints.len())
            .filter(|&k| self.joints[k].axis == d)
            .collect()
    }
}

/// Per world axis d: M_d = m_p + Σ M_jk and U_d = Σ U_jk of the joints along d.
struct Loads {
    m_axis: Vec<f64>,
    u_axis: Vec<f64>,
}

/// The solver entry point.
pub fn solve(env: &Env) -> anyhow::Result<Report> {
    let p = env.problem;
    p.reject_unused(&["team"])?;
    let team = read_team(env, p.require(&p.doc.team, "team")?)?;
    let loads = Loads {
        m_axis: (0..2)
            .map(|d| team.mp + team.on(d).map(|jt| jt.mass).sum::<f64>())
            .collect(),
        u_axis: (0..2)
            .map(|d| team.on(d).map(|jt| jt.bound).sum())
            .collect(),
    };
    let rates = path_rates(&team, &loads)?;
    let line = RestToRest::new(team.length, rates.hi, -rates.lo, team.v_max).ok_or_else(|| {
        unsolvable(
            format!(
                "the minimum-time motion over L = {:e} m with s̈ ∈ [{:e}, {:e}] m/s² is beyond \
                 the range of f64 numbers",
                team.length, rates.lo, rates.hi
            ),
            Some("give the masses, force bounds, path and speed bound physical magnitudes".into()),
        )
    })?;
    let phases: Vec<(&str, f64)> = if line.t_coast > 0.0 {
        vec![("accel", rates.hi), ("coast", 0.0), ("decel", rates.lo)]
    } else {
        vec![("accel", rates.hi), ("decel", rates.lo)]
    };
    let forces = phases
        .iter()
        .map(|(_, a)| forces_at(&team, &loads, *a))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut report = Report::default();
    report.sections.push(model_section(&team, &loads));
    report
        .sections
        .push(time_section(&team, &loads, &rates, &line));
    report
        .sections
        .push(forces_section(&team, &phases, &forces));
    report.series = series(&team, &line, &phases, &forces);
    report.notes.push(format!(
        "payload path p(s) = p_in + u s, u = ({:.4}, {:.4}); joint forces are piecewise constant, switching at the \
         instants of minimum_time.",
        team.u[0], team.u[1]
    ));
    ensure_finite(first_non_finite(&report))?;
    Ok(report)
}

/// `[team]`: gravity, the payload and its straight path, and each robot's joints.
fn read_team(env: &Env, team: &TeamSection) -> anyhow::Result<Team> {
    let p = env.problem;
    let g = env.vec(&team.gravity, "team.gravity", Some(2))?;
    let mp = nonnegative_mass(env, &team.payload_mass, "team.payload_mass")?;
    let p0 = env.vec(&team.start, "team.start", Some(2))?;
    let p1 = env.vec(&team.goal, "team.goal", Some(2))?;
    let d = [p1[0] - p0[0], p1[1] - p0[1]];
    let length = d[0].hypot(d[1]);
    if length == 0.0 {
        return Err(p
            .error(
                "team.goal",
                team.goal.span(),
                "the goal equals the start: there is no motion to time",
                Some("give a goal different from the start".into()),
            )
            .into());
    }
    if !length.is_finite() {
        return Err(p
            .error(
                "team.goal",
                team.goal.span(),
                "the path length ‖goal − start‖ is beyond the range of f64 numbers",
                Some("give the start and goal in metres, at physical magnitudes".into()),
            )
            .into());
    }
    let v_max = match &team.speed_max {
        Some(v) => Some(positive(env, v, "team.speed_max", "a speed bound")?),
        None => None,
    };
    let robots = team.robots.get_ref();
    if robots.is_empty() {
        return Err(p
            .error(
                "team.robots",
                team.robots.span(),
                "the team has no robots",
                Some("list one inline table per robot, e.g. { name = \"A\", axes = [\"x\", \"y\"], masses = [5, 3], force_max = 100 }".into()),
            )
            .into());
    }
    let mut out = Team {
        g,
        mp,
        length,
        u: [d[0] / length, d[1] / length],
        v_max,
        joints: Vec::new(),
        mass_total: mp,
        names: Vec::new(),
    };
    for (j, r) in robots.iter().enumerate() {
        read_robot(env, j, r.get_ref(), &mut out)?;
    }
    Ok(out)
}

/// One robot of `team.robots`: its name, axes, masses, bounds and weight.
fn read_robot(env: &Env, j: usize, r: &TeamRobot, team: &mut Team) -> anyhow::Result<()> {
    let key = |k: &str| format!("team.robots[{j}].{k}");
    let name = robot_name(env, &r.name, &key("name"), &team.names)?;
    let [a1, a2] = robot_axes(env, &r.axes, &key("axes"))?;
    let m = env.vec(&r.masses, &key("masses"), Some(2))?;
    if let Some(k) = (0..2).find(|&k| m[k] < 0.0) {
        return Err(env
            .problem
            .error(
                &format!("{}[{k}]", key("masses")),
                r.masses.span(),
                format!("mass must be ≥ 0, got {}", m[k]),
                None,
            )
            .into());
    }
    let ub = positive_per_joint(env, &r.force_max, &key("force_max"), 2)?;
    let w = match &r.weight {
        Some(w) => positive(env, w, &key("weight"), "a weight")?,
        None => 1.0,
    };
    team.mass_total += m[0] + m[1];
    for (k, (axis, sign)) in [a1, a2].into_iter().enumerate() {
        team.joints.push(TeamJoint {
            name: format!("{name}{}", k + 1),
            robot: j,
            axis,
            sign,
            mass: if k == 0 { m[0] + m[1] } else { m[1] },
            bound: ub[k],
            weight: w,
        });
    }
    team.names.push(name);
    Ok(())
}

/// Whether `name` may name a robot: 1 to [`NAME_MAX`] ASCII letters, digits, `_`, `-`
/// and `.`, not starting with `.`. Such a name cannot leave the plot folder when it
/// becomes part of a file name (`<problem>_forces_<name>.svg`).
pub fn valid_robot_name(name: &str) -> bool {
    (1..=NAME_MAX).contains(&name.len())
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
}

/// A robot's name, checked by [`valid_robot_name`] and unique among `seen` (ignoring
/// case, as some file systems do).
fn robot_name(env: &Env, name: &Name, key: &str, seen: &[String]) -> anyhow::Result<String> {
    let p = env.problem;
    let text = name.get_ref();
    if !valid_robot_name(text) {
        return Err(p
            .error(
                key,
                name.span(),
                format!(
                    "{:?} is not a robot name: use 1 to {NAME_MAX} letters, digits, `_`, `-` \
                     or `.`, not starting with `.`",
                    truncated(text)
                ),
                Some("e.g. name = \"A\" (the name is part of the plot file names)".into()),
            )
            .into());
    }
    if let Some(other) = seen.iter().find(|s| s.eq_ignore_ascii_case(text)) {
        return Err(p
            .error(
                key,
                name.span(),
                format!(
                    "another robot is already named \"{other}\" (names are compared ignoring case)"
                ),
                Some(
                    "give every robot its own name: the names label the joints and the plot files"
                        .into(),
                ),
            )
            .into());
    }
    Ok(text.clone())
}

/// At most [`NAME_MAX`] characters of a refused name, for the message.
fn truncated(text: &str) -> String {
    let mut t: String = text.chars().take(NAME_MAX).collect();
    if t.len() < text.len() {
        t.push('…');
    }
    t
}

/// The two joints' world axes: one along x, one along y.
fn robot_axes(
    env: &Env,
    axes: &Spanned<Vec<Name>>,
    key: &str,
) -> anyhow::Result<[(usize, f64); 2]> {
    let p = env.problem;
    let list = axes.get_ref();
    if list.len() != 2 {
        return Err(p
            .error(
                key,
                axes.span(),
                format!("has {} entries: a Cartesian robot has 2 joints", list.len()),
                Some("write e.g. axes = [\"x\", \"y\"]".into()),
            )
            .into());
    }
    let mut out = [(0, 0.0); 2];
    for (k, a) in list.iter().enumerate() {
        out[k] = axis_of(a.get_ref()).ok_or_else(|| {
            p.error(
                &format!("{key}[{k}]"),
                a.span(),
                format!("unknown axis `{}`", a.get_ref()),
                Some("use \"x\", \"-x\", \"y\" or \"-y\" (world directions)".into()),
            )
        })?;
    }
    if out[0].0 == out[1].0 {
        return Err(p
            .error(
                key,
                axes.span(),
                "both joints move along the same world axis",
                Some("a Cartesian robot has one joint along x and one along y".into()),
            )
            .into());
    }
    Ok(out)
}

/// A mass [kg], ≥ 0.
fn nonnegative_mass(env: &Env, v: &Num, key: &str) -> anyhow::Result<f64> {
    let x = env.num(v, key)?;
    if x < 0.0 {
        return Err(env
            .problem
            .error(
                key,
                v.span.clone(),
                format!("mass must be ≥ 0, got {x}"),
                None,
            )
            .into());
    }
    Ok(x)
}

/// A value that must be > 0 (`what` names it in the message).
fn positive(env: &Env, v: &Num, key: &str, what: &str) -> anyhow::Result<f64> {
    let x = env.num(v, key)?;
    if x <= 0.0 {
        return Err(env
            .problem
            .error(
                key,
                v.span.clone(),
                format!("{what} must be > 0, got {x}"),
                None,
            )
            .into());
    }
    Ok(x)
}

/// The interval of path accelerations: each axis d with u_d ≠ 0 bounds s̈ through
/// |M_d (u_d s̈ − g_d)| ≤ U_d; an axis the path does not move must hold its weight.
fn path_rates(team: &Team, loads: &Loads) -> anyhow::Result<RateBounds> {
    let (m_axis, u_axis, g, u) = (&loads.m_axis, &loads.u_axis, &team.g, &team.u);
    let mut r = RateBounds::unbounded();
    for dd in 0..2 {
        let hold = m_axis[dd] * g[dd];
        if !hold.is_finite() || !m_axis[dd].is_finite() || !u_axis[dd].is_finite() {
            return Err(range_error(dd));
        }
        if u[dd].abs() < 1e-15 || m_axis[dd] == 0.0 {
            if hold.abs() > u_axis[dd] {
                return Err(weight_error(dd, hold.abs(), u_axis[dd]));
            }
            continue;
        }
        let a = (-u_axis[dd] / m_axis[dd] + g[dd]) / u[dd];
        let b = (u_axis[dd] / m_axis[dd] + g[dd]) / u[dd];
        r.meet(a, b, dd);
    }
    if r.hi == f64::INFINITY && r.lo == f64::NEG_INFINITY {
        return Err(unsolvable(
            format!(
                "nothing with mass moves along the path (M_x = {}, M_y = {} kg along u = ({:.4}, {:.4})): \
                 any duration, however short, is feasible",
                m_axis[0], m_axis[1], u[0], u[1]
            ),
            Some("give the payload or the links a mass".into()),
        ));
    }
    if r.hi <= 0.0 || r.lo >= 0.0 {
        let dd = if r.hi <= 0.0 { r.hi_by } else { r.lo_by };
        return Err(weight_error(dd, (m_axis[dd] * g[dd]).abs(), u_axis[dd]));
    }
    Ok(r)
}

/// The joint forces at path acceleration s̈: each axis' load M_d (u_d s̈ − g_d) shared by
/// the weighted minimum-norm solution within the bounds.
fn forces_at(team: &Team, loads: &Loads, sdd: f64) -> anyhow::Result<Vec<f64>> {
    let joints = &team.joints;
    let mut tau = vec![0.0; joints.len()];
    for (dd, axis) in AXES.iter().enumerate() {
        let idx = team.indices(dd);
        let b = loads.m_axis[dd] * (team.u[dd] * sdd - team.g[dd]);
        if !b.is_finite() {
            return Err(range_error(dd));
        }
        let signs: Vec<f64> = idx.iter().map(|&k| joints[k].sign).collect();
        let bounds: Vec<f64> = idx.iter().map(|&k| joints[k].bound).collect();
        let weights: Vec<f64> = idx.iter().map(|&k| joints[k].weight).collect();
        let share = water_fill(b, &signs, &bounds, &weights).ok_or_else(|| {
            unsolvable(
                format!(
                    "the load {b:e} N along world {} at s̈ = {sdd:e} m/s² cannot be shared within \
                     the bounds (Σ τ_max = {:e} N)",
                    axis, loads.u_axis[dd]
                ),
                Some("give the masses and force bounds physical magnitudes".into()),
            )
        })?;
        for (k, t) in idx.iter().zip(share) {
            tau[*k] = t;
        }
    }
    Ok(tau)
}

/// `model`: the masses and bounds per axis, A and the internal forces (null space of A).
fn model_section(team: &Team, loads: &Loads) -> Section {
    let joints = &team.joints;
    let nj = joints.len();
    let mut model = Section::new("model", "Dynamic model of the team and the payload");
    model
        .push(
            "mass_total",
            "m_tot = m_p + Σ link masses",
            Value::Scalar(team.mass_total),
        )
        .unit("kg");
    model
        .push(
            "M_axes",
            "(M_x, M_y): masses moved along each world axis",
            Value::Vector(loads.m_axis.clone()),
        )
        .unit("kg");
    model
        .push(
            "bound_axes",
            "(U_x, U_y) = Σ τ_max of the joints along each axis",
            Value::Vector(loads.u_axis.clone()),
        )
        .unit("N");
    model
        .push(
            "gravity_load",
            "−M g: force the joints along x, y supply at rest",
            Value::Vector((0..2).map(|dd| -loads.m_axis[dd] * team.g[dd]).collect()),
        )
        .unit("N");
    let a_rows: Vec<Vec<f64>> = (0..2)
        .map(|dd| {
            joints
                .iter()
                .map(|jt| if jt.axis == dd { jt.sign } else { 0.0 })
                .collect()
        })
        .collect();
    model.push("A", "A in A τ = M (p̈ − g)", Value::Matrix(a_rows));
    let mut basis: Vec<Vec<f64>> = Vec::new();
    for dd in 0..2 {
        let idx = team.indices(dd);
        for &k in idx.iter().skip(1) {
            let (f, s) = (idx[0], joints[idx[0]].sign);
            let mut v = vec![0.0; nj];
            v[f] = joints[k].sign;
            v[k] = -s;
            if v[f] < 0.0 {
                v.iter_mut().for_each(|x| *x = -*x);
            }
            basis.push(v);
        }
    }
    if !basis.is_empty() {
        model.push(
            "null_space",
            "internal forces: rows Δτ with A Δτ = 0",
            Value::Matrix(basis),
        );
    }
    let names: Vec<String> = joints.iter().map(|jt| jt.name.clone()).collect();
    model.notes.push(format!(
        "joint order: {}; each row of A sums the joint forces along world x and y with their signs",
        names.join(", ")
    ));
    model
}

/// `minimum_time`: the bang-bang (bang-coast-bang) transfer along the path.
fn time_section(team: &Team, loads: &Loads, rates: &RateBounds, line: &RestToRest) -> Section {
    let (m_axis, u_axis, u) = (&loads.m_axis, &loads.u_axis, &team.u);
    let mut mt = Section::new("minimum_time", "Minimum-time transfer along the path");
    mt.push("L", "L = ‖p_fin − p_in‖", Value::Scalar(team.length))
        .unit("m");
    mt.push("accel_max", "s̈_max", Value::Scalar(rates.hi))
        .unit("m/s²");
    mt.push("decel_max", "|s̈_min|", Value::Scalar(-rates.lo))
        .unit("m/s²");
    mt.push("T_star", "T*", Value::Scalar(line.total()))
        .unit("s");
    mt.push("t_switch", "switching instant", Value::Scalar(line.t_accel))
        .unit("s");
    if line.t_coast > 0.0 {
        mt.push(
            "t_coast_end",
            "end of the coast",
            Value::Scalar(line.switches().1),
        )
        .unit("s");
    }
    mt.push("v_peak", "peak speed ṡ", Value::Scalar(line.v_peak))
        .unit("m/s");
    let along_one_axis = u[0].abs() < 1e-15 || u[1].abs() < 1e-15;
    let dd = if u[0].abs() >= u[1].abs() { 0 } else { 1 };
    if along_one_axis && team.g[dd] == 0.0 && line.t_coast == 0.0 {
        mt.push(
            "T_closed_form",
            "2√(L m/τ_max) (path along one axis, no gravity along it)",
            Value::Scalar(2.0 * (team.length * m_axis[dd] / u_axis[dd]).sqrt()),
        )
        .unit("s");
        let m_tot = team.mass_total;
        mt.notes.push(format!(
            "the path runs along world {}: m_path = {:.4} kg (here {}) and τ_max = {:.4} N, so T* = 2√(L m/τ_max)",
            AXES[dd],
            m_axis[dd],
            if (m_axis[dd] - m_tot).abs() < 1e-12 * m_tot { "= m_tot" } else { "≠ m_tot: the axis carries only part of the links" },
            u_axis[dd]
        ));
    }
    mt.notes.push(format!(
        "{}: acceleration limited by the joints along {}, deceleration by those along {}",
        if line.t_coast > 0.0 {
            "bang-coast-bang"
        } else {
            "bang-bang"
        },
        AXES[rates.hi_by],
        AXES[rates.lo_by]
    ));
    mt
}

/// `forces`: the joint forces of each phase, H, and which joints saturate.
fn forces_section(team: &Team, phases: &[(&str, f64)], forces: &[Vec<f64>]) -> Section {
    let joints = &team.joints;
    let mut fs = Section::new(
        "forces",
        "Joint forces of minimum H = Σ w τ² among the minimum-time solutions",
    );
    for ((phase, sdd), tau) in phases.iter().zip(forces) {
        fs.push(
            &format!("tau_{phase}"),
            &format!("τ while {} (s̈ = {sdd:.4})", phase_word(phase)),
            Value::Vector(tau.clone()),
        )
        .unit("N");
        fs.push(
            &format!("H_{phase}"),
            &format!("H while {}", phase_word(phase)),
            Value::Scalar(tau.iter().map(|t| t * t).sum()),
        )
        .unit("N²");
    }
    let mut table = Table {
        id: "forces".into(),
        title: String::new(),
        columns: vec![
            "joint".into(),
            "axis".into(),
            "moves [kg]".into(),
            "τ_max".into(),
        ],
        rows: Vec::new(),
    };
    for (phase, _) in phases {
        table.columns.push(format!("τ ({})", phase_word(phase)));
    }
    for (k, jt) in joints.iter().enumerate() {
        let mut row = vec![
            Cell::Text(jt.name.clone()),
            Cell::Text(format!(
                "{}{}",
                if jt.sign < 0.0 { "−" } else { "+" },
                AXES[jt.axis]
            )),
            Cell::Num(jt.mass),
            Cell::Num(jt.bound),
        ];
        row.extend(forces.iter().map(|f| Cell::Num(f[k])));
        table.rows.push(row);
    }
    fs.tables.push(table);
    for (dd, axis_name) in AXES.iter().enumerate() {
        let sat: Vec<&str> = joints
            .iter()
            .enumerate()
            .filter(|(k, jt)| {
                jt.axis == dd
                    && forces
                        .iter()
                        .any(|f| (f[*k].abs() - jt.bound).abs() <= 1e-9 * jt.bound)
            })
            .map(|(_, jt)| jt.name.as_str())
            .collect();
        if !sat.is_empty() {
            fs.notes.push(format!(
                "along {}: {} at the bound (no freedom left)",
                axis_name,
                sat.join(", ")
            ));
        }
    }
    fs.notes.push(
        "each axis' load M_d (u_d s̈ − g_d) is shared by the weighted minimum-norm solution within the bounds; \
         adding any row of model.null_space changes no motion and only raises H (internal forces)"
            .into(),
    );
    fs
}

/// Series: the path profile and each robot's forces (piecewise constant per phase).
fn series(
    team: &Team,
    line: &RestToRest,
    phases: &[(&str, f64)],
    forces: &[Vec<f64>],
) -> Vec<Series> {
    let total = line.total();
    let mut xs = Vec::new();
    let mut phase_of = Vec::new();
    let (t1, t2) = line.switches();
    let bounds_t = [(0.0, t1), (t1, t2), (t2, total)];
    let phase_index = |k: usize| -> Option<usize> {
        // Map RestToRest phases (0, 1, 2) to our phase list.
        match k {
            0 => Some(0),
            1 => (line.t_coast > 0.0).then_some(1),
            _ => Some(phases.len() - 1),
        }
    };
    for (k, (a, b)) in bounds_t.iter().enumerate() {
        let Some(pi) = phase_index(k) else { continue };
        if b <= a {
            continue;
        }
        for i in 0..=100 {
            xs.push(a + (b - a) * i as f64 / 100.0);
            phase_of.push(pi);
        }
    }
    let st: Vec<_> = xs
        .iter()
        .zip(&phase_of)
        .map(|(t, pi)| {
            let mut s = line.at(*t);
            s.dds = phases[*pi].1;
            s
        })
        .collect();
    let mut series = vec![Series {
        id: "path".into(),
        title: format!("path parameter, T* = {total:.4} s"),
        x_label: "t [s]".into(),
        y_label: "s, ṡ, s̈".into(),
        x: xs.clone(),
        lines: vec![
            Line {
                label: "s [m]".into(),
                y: st.iter().map(|s| s.s).collect(),
            },
            Line {
                label: "ṡ [m/s]".into(),
                y: st.iter().map(|s| s.ds).collect(),
            },
            Line {
                label: "s̈ [m/s²]".into(),
                y: st.iter().map(|s| s.dds).collect(),
            },
        ],
        bounds: Vec::new(),
    }];
    series.extend(robot_series(team, &xs, &phase_of, forces));
    series
}

/// One plot per robot: its joint forces, piecewise constant per phase, with ±τ_max.
fn robot_series(team: &Team, xs: &[f64], phase_of: &[usize], forces: &[Vec<f64>]) -> Vec<Series> {
    let joints = &team.joints;
    let mut series = Vec::new();
    for (j, name) in team.names.iter().enumerate() {
        let ks: Vec<usize> = (0..joints.len())
            .filter(|&k| joints[k].robot == j)
            .collect();
        let mut bounds: Vec<f64> = ks
            .iter()
            .flat_map(|&k| [joints[k].bound, -joints[k].bound])
            .collect();
        bounds.sort_by(f64::total_cmp);
        bounds.dedup();
        series.push(Series {
            id: format!("forces_{name}"),
            title: format!("joint forces of robot {name}"),
            x_label: "t [s]".into(),
            y_label: "τ [N]".into(),
            x: xs.to_vec(),
            lines: ks
                .iter()
                .map(|&k| Line {
                    label: format!("τ_{}", joints[k].name),
                    y: phase_of.iter().map(|&pi| forces[pi][k]).collect(),
                })
                .collect(),
            bounds,
        });
    }
    series
}

fn phase_word(phase: &str) -> &'static str {
    match phase {
        "accel" => "accelerating",
        "coast" => "coasting",
        _ => "decelerating",
    }
}

/// Sums or products of the inputs along world `axis` overflow f64.
fn range_error(axis: usize) -> anyhow::Error {
    unsolvable(
        format!(
            "the masses, gravity or force bounds along world {} add up beyond the range of f64 \
             numbers (about 1.8e308)",
            AXES[axis]
        ),
        Some("give the masses, gravity and force bounds physical magnitudes".into()),
    )
}

fn weight_error(axis: usize, need: f64, have: f64) -> anyhow::Error {
    unsolvable(
        format!(
            "the joints along world {} cannot move the load: they must supply {need:.4} N against gravity \
             (and more to accelerate), but their bounds sum to {have:.4} N",
            AXES[axis]
        ),
        Some(format!("raise force_max of the joints along {}, or lighten the payload", AXES[axis])),
    )
}
