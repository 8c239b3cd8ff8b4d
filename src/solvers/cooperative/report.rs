//! The report of `cooperative`: the sections `model`, `minimum_time` and `forces`, the
//! note on the path and the plots, from the [`Transport`] computed for the [`Team`].

use super::compute::{Loads, Phase, Transport, AXES};
use super::input::Team;
use crate::algorithms::trajectory::{RateBounds, RestToRest};
use crate::report::{Cell, Line, Report, Section, Series, Table, Value};

/// The report: the three sections, the plots and the note on the path.
pub fn build(team: &Team, out: &Transport) -> Report {
    let mut report = Report::default();
    report.sections.push(model_section(team, out));
    report
        .sections
        .push(time_section(team, &out.loads, &out.rates, &out.line));
    report
        .sections
        .push(forces_section(team, &out.phases, &out.forces));
    report.series = series(team, &out.line, &out.phases, &out.forces);
    report.notes.push(format!(
        "payload path p(s) = p_in + u s, u = ({:.4}, {:.4}); joint forces are piecewise constant, switching at the \
         instants of minimum_time.",
        team.u[0], team.u[1]
    ));
    report
}

/// `model`: the masses and bounds per axis, A and the internal forces (null space of A).
fn model_section(team: &Team, out: &Transport) -> Section {
    let (joints, loads) = (&team.joints, &out.loads);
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
    model.push("A", "A in A τ = M (p̈ − g)", Value::Matrix(out.a.clone()));
    let basis = out.null_space.clone();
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
fn forces_section(team: &Team, phases: &[Phase], forces: &[Vec<f64>]) -> Section {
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
    fs.tables.push(forces_table(team, phases, forces));
    fs.notes.extend(saturation_notes(team, forces));
    fs.notes.push(
        "each axis' load M_d (u_d s̈ − g_d) is shared by the weighted minimum-norm solution within the bounds; \
         adding any row of model.null_space changes no motion and only raises H (internal forces)"
            .into(),
    );
    fs
}

/// The table of `forces`: per joint its axis, moved mass, bound and each phase's force.
fn forces_table(team: &Team, phases: &[Phase], forces: &[Vec<f64>]) -> Table {
    let joints = &team.joints;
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
    table
}

/// Per world axis, the joints whose force reaches its bound in some phase.
fn saturation_notes(team: &Team, forces: &[Vec<f64>]) -> Vec<String> {
    let joints = &team.joints;
    let mut notes = Vec::new();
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
            notes.push(format!(
                "along {}: {} at the bound (no freedom left)",
                axis_name,
                sat.join(", ")
            ));
        }
    }
    notes
}

/// Series: the path profile and each robot's forces (piecewise constant per phase).
fn series(team: &Team, line: &RestToRest, phases: &[Phase], forces: &[Vec<f64>]) -> Vec<Series> {
    let total = line.total();
    let (xs, phase_of) = sample_times(line, phases.len());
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

/// 101 instants per phase of nonzero length, with the index of each one's phase in the
/// list of phases (`n_phases` of them: the coast is absent in bang-bang).
fn sample_times(line: &RestToRest, n_phases: usize) -> (Vec<f64>, Vec<usize>) {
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
            _ => Some(n_phases - 1),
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
    (xs, phase_of)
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
