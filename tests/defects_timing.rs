//! Regressions of the defects found in `time_scaling`, `cooperative` and `simulation`
//! (issue 10 items 2, 8, 9, 11, 13; issue 11 items 3 and 13). Each test failed before its
//! fix; the small problem files are under `tests/fixtures/timing/`.

use predicates::prelude::*;
use solve::report::{json, plot, table, RenderOptions, Report};
use std::path::PathBuf;

mod common;
use common::{json_item, json_report, solve};

const FIXTURES: &str = "tests/fixtures/timing";
const EX2_2021: &str = include_str!("../problems/feb2021_ex2.toml");

fn fixture(name: &str) -> String {
    format!("{FIXTURES}/{name}")
}

fn scratch(name: &str, text: &str) -> PathBuf {
    common::scratch_file("defects_timing", name, text)
}

/// A number in a rendered output that is not finite (`NaN`, `inf`, `∞`).
fn non_finite_word(text: &str) -> Option<&str> {
    text.split(|c: char| !c.is_alphanumeric())
        .find(|w| *w == "NaN" || *w == "inf")
        .or_else(|| text.contains('∞').then_some("∞"))
}

fn number(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("{v} is not a number"))
}

fn vector(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("{v} is not an array"))
        .iter()
        .map(number)
        .collect()
}

// ---- issue 10, item 8: mass_scale = 0 ------------------------------------------------

#[test]
fn mass_scale_zero_is_a_plain_pd_that_settles_where_kp_error_holds_gravity() {
    let doc = json_report(&fixture("pd_plain.toml"));
    // K_P (0 − q) = m g0 d cos q, K_P = 100, m g0 d = 4.905: Newton on the scalar root.
    let mut q = 0.0f64;
    for _ in 0..50 {
        q -= (100.0 * q + 4.905 * q.cos()) / (100.0 - 4.905 * q.sin());
    }
    let q_final = vector(&json_item(&doc, "final.q")["value"])[0];
    // Tolerance: the run lasts 10 s, 55 slowest time constants; rtol 1e-9.
    assert!((q_final - q).abs() < 1e-6, "{q_final} vs {q}");
    assert!(q < -0.04, "the steady-state error is visible: {q}");
    assert_eq!(number(&json_item(&doc, "setup.mass_scale")["value"]), 0.0);
}

#[test]
fn a_tiny_mass_scale_prints_in_scientific_notation_not_as_zero() {
    let text = std::fs::read_to_string(fixture("pd_plain.toml"))
        .unwrap()
        .replace("mass_scale = 0", "mass_scale = 1e-12");
    solve()
        .arg(scratch("tiny_scale.toml", &text))
        .assert()
        .success()
        .stdout(predicate::str::contains(
            "controller model: mass and inertia × = 1.00e-12",
        ))
        .stdout(predicate::str::contains("links × (1e-12)"));
}

#[test]
fn an_all_zero_model_under_computed_torque_is_refused_and_a_negative_factor_too() {
    let text = std::fs::read_to_string(fixture("pd_plain.toml"))
        .unwrap()
        .replace("pd_gravity", "computed_torque");
    solve()
        .arg(scratch("ct_zero.toml", &text))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("controller.model.mass_scale"))
        .stderr(predicate::str::contains("would command"));
    let text = text.replace("mass_scale = 0", "mass_scale = -0.5");
    solve()
        .arg(scratch("negative_scale.toml", &text))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("every entry must be ≥ 0"));
}

// ---- issue 10, item 9: no [bounds], start = goal ---------------------------------------

#[test]
fn without_bounds_the_torques_at_the_given_duration_are_reported() {
    let doc = json_report(&fixture("pendulum_no_bounds.toml"));
    // Cubic from rest: q̈(0) = 6Δ/T², q̈(T) = −6Δ/T²; τ = I q̈ + m g0 d sin q.
    let (i, mgd, t, d) = (1.5, 14.715f64, 2.0, 1.0);
    let tau0 = i * 6.0 * d / (t * t) + mgd * 0.3f64.sin();
    let tau1 = -i * 6.0 * d / (t * t) + mgd * 1.3f64.sin();
    let got0 = vector(&json_item(&doc, "torques.tau_start")["value"])[0];
    let got1 = vector(&json_item(&doc, "torques.tau_end")["value"])[0];
    assert!((got0 - tau0).abs() < 1e-12 && (got1 - tau1).abs() < 1e-12);
    let ids: Vec<&str> = doc["sections"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["id"].as_str().unwrap())
        .collect();
    assert_eq!(ids, ["trajectory", "dynamics", "torques"]);
}

#[test]
fn without_bounds_or_a_duration_the_run_asks_for_one() {
    let text = std::fs::read_to_string(fixture("pendulum_no_bounds.toml"))
        .unwrap()
        .replace("[scaling]\nduration = 2\n", "");
    solve()
        .arg(scratch("no_duration.toml", &text))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("`scaling`"))
        .stderr(predicate::str::contains("need a duration"));
}

#[test]
fn start_equal_to_goal_gives_the_gravity_torques_of_the_rest_configuration() {
    let doc = json_report(&fixture("rest.toml"));
    let g = vector(&json_item(&doc, "rest.tau")["value"]);
    let want = [
        23.0 * 9.81,
        8.0 * 9.81 * 0.6 * (std::f64::consts::PI / 6.0).cos(),
    ];
    for (a, b) in g.iter().zip(want) {
        assert!((a - b).abs() < 1e-9, "{g:?} vs {want:?}");
    }
    assert_eq!(json_item(&doc, "rest.tau")["unit"], "N, N·m");
    // A bound that cannot hold the rest configuration is still exit 2.
    let text = std::fs::read_to_string(fixture("rest.toml"))
        .unwrap()
        .replace("torque = [300, 100]", "torque = [200, 100]");
    solve()
        .arg(scratch("rest_weak.toml", &text))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("cannot hold gravity"))
        .stderr(predicate::str::contains("|g1| = 225.6300"));
}

// ---- issue 10, item 11: a scalar for a one-joint vector --------------------------------

#[test]
fn a_scalar_expectation_matches_a_one_joint_vector() {
    let text = include_str!("../problems/apr2020_ex9.toml")
        .replace("peak_torque = [27.2814]", "peak_torque = 27.2814");
    assert!(text.contains("peak_torque = 27.2814"));
    solve()
        .arg("--check")
        .arg(scratch("scalar_peak.toml", &text))
        .assert()
        .success()
        .stdout(predicate::str::contains("8 checks: 8 passed"));
}

// ---- issue 10, item 13 and item 2: panics and non-finite numbers -----------------------

fn hostile(name: &str, text: &str, needle: &str) {
    let out = solve()
        .args(["--format", "json"])
        .arg(scratch(name, text))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
    assert!(stderr.contains(needle), "{name}: {stderr}");
    assert!(non_finite_word(&stderr).is_none(), "{name}: {stderr}");
}

#[test]
fn overflowing_inputs_of_the_minimum_time_line_are_exit_2_not_a_panic() {
    // Both panicked in RestToRest::at (f64::clamp on a NaN total).
    let ex1d = include_str!("../problems/jan2023_ex1d.toml");
    hostile(
        "ex1d_gravity.toml",
        &ex1d.replace("gravity = [0, 0]", "gravity = [1e308, 0]"),
        "beyond the range of f64",
    );
    let ex16 = include_str!("../problems/oct2022_ex1_6.toml");
    hostile(
        "ex16_start.toml",
        &ex16.replace("start = [0, \"pi/4\"]", "start = [1e308, \"pi/4\"]"),
        "beyond the range of f64",
    );
}

#[test]
fn a_massless_team_path_and_overflowing_team_data_are_exit_2() {
    let massless = EX2_2021
        .replace("payload_mass = 2", "payload_mass = 0")
        .replace("masses = [5, 3]", "masses = [0, 0]");
    hostile("massless.toml", &massless, "nothing with mass moves");
    hostile(
        "heavy_gravity.toml",
        &EX2_2021.replace("value = 9.81", "value = 1e308"),
        "beyond the range of f64",
    );
}

#[test]
fn a_duration_too_short_for_f64_is_exit_2_naming_the_duration() {
    let text = std::fs::read_to_string(fixture("pendulum_no_bounds.toml"))
        .unwrap()
        .replace("duration = 2", "duration = 1e-300");
    hostile("short.toml", &text, "give a longer duration");
    let ex2 =
        include_str!("../problems/feb2023_ex2.toml").replace("duration = 1 ", "duration = 1e-300 ");
    hostile("short_scaled.toml", &ex2, "give a longer duration");
}

#[test]
fn a_sub_nanosecond_horizon_is_refused_with_its_key() {
    let text = std::fs::read_to_string(fixture("pd_plain.toml"))
        .unwrap()
        .replace("horizon = 10", "horizon = 1e-300");
    solve()
        .arg(scratch("horizon.toml", &text))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("simulation.horizon"))
        .stderr(predicate::str::contains("time resolution"));
}

/// Every number of the problem part of `text` (before `[expect]`; not in comments, the
/// title or the description), with its byte range.
fn numbers_of(text: &str) -> Vec<std::ops::Range<usize>> {
    let body = &text[..text.find("\n[expect").unwrap_or(text.len())];
    let mut out = Vec::new();
    let b = body.as_bytes();
    let mut i = 0;
    while i < b.len() {
        let line_start = i == 0 || b[i - 1] == b'\n';
        let prose =
            line_start && (body[i..].starts_with("title") || body[i..].starts_with("description"));
        if prose && body[i..].starts_with("description = \"\"\"") {
            i += body[i + 18..]
                .find("\"\"\"")
                .map_or(b.len() - i, |e| e + 21);
            continue;
        }
        if b[i] == b'#' || prose {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
            continue;
        }
        let starts = b[i].is_ascii_digit()
            && (i == 0
                || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_' || b[i - 1] == b'.'));
        if starts {
            let s = i;
            while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.' || b[i] == b'e') {
                i += 1;
            }
            out.push(s..i);
        } else {
            i += 1;
        }
    }
    out
}

/// Solves `text` in process: never a panic; an error never shows a non-finite number; a
/// report renders (table, JSON, SVG; the series --csv writes) with finite numbers only
/// and no JSON `null`.
fn solves_cleanly(label: &str, text: &str) {
    let run = std::panic::catch_unwind(|| {
        let problem = solve::problem::parse_str("mutated.toml", text)?;
        solve::solvers::solve(&problem)
    });
    let result = run.unwrap_or_else(|_| panic!("{label}: panicked"));
    match result {
        Err(e) => {
            // The expression layer's own message quotes a non-finite value of an input
            // expression ("`1e308^2` evaluates to inf"): that one names the input.
            let msg = format!("{e:#}");
            let ours = ["inf", "-inf", "NaN"].iter().fold(msg.clone(), |m, w| {
                m.replace(&format!("evaluates to {w}"), "")
            });
            assert!(non_finite_word(&ours).is_none(), "{label}: {msg}");
        }
        Ok(report) => check_rendered(label, &report),
    }
}

fn check_rendered(label: &str, report: &Report) {
    let o = RenderOptions::default();
    let mut text = table::render(report, &o);
    for s in &report.series {
        // What --csv writes of each series, and its SVG.
        let points = s.x.iter().chain(s.lines.iter().flat_map(|l| &l.y));
        if let Some(x) = points.chain(&s.bounds).find(|x| !x.is_finite()) {
            panic!("{label}: {x} in the series `{}`", s.id);
        }
        text.push_str(&plot::svg(s));
    }
    if let Some(w) = non_finite_word(&text) {
        panic!("{label}: `{w}` in the output");
    }
    if let Some(path) = json_null(&json::to_json(report), "") {
        panic!("{label}: null at {path} in JSON");
    }
}

/// The path of a JSON `null` that stands for a number (an absent `factor` or `unit` is
/// `null` by the schema).
fn json_null(v: &serde_json::Value, path: &str) -> Option<String> {
    match v {
        serde_json::Value::Null => Some(path.to_string()),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, x)| json_null(x, &format!("{path}[{i}]"))),
        serde_json::Value::Object(o) => o
            .iter()
            .filter(|(k, _)| *k != "factor" && *k != "unit")
            .find_map(|(k, x)| json_null(x, &format!("{path}.{k}"))),
        _ => None,
    }
}

#[test]
fn every_number_of_the_timing_files_replaced_by_hostile_values_is_handled() {
    // A structure-aware sweep (as tests/mutate_problems.py does at random): each number
    // of each time_scaling/cooperative file's problem part, in turn, becomes 0, 1e308 or
    // 1e-300.
    let files = [
        include_str!("../problems/apr2020_ex9.toml"),
        include_str!("../problems/apr2021_ex3.toml"),
        include_str!("../problems/apr2023_ex6.toml"),
        include_str!("../problems/feb2023_ex2.toml"),
        include_str!("../problems/jan2022_ex3.toml"),
        include_str!("../problems/jan2023_ex1d.toml"),
        include_str!("../problems/jun2022_ex4.toml"),
        include_str!("../problems/oct2022_ex1_6.toml"),
        include_str!("../problems/sep2024_ex5.toml"),
        EX2_2021,
    ];
    let mut runs = 0;
    for (f, text) in files.iter().enumerate() {
        // The coarsest grid (20 samples) keeps the sweep fast in a debug build; the
        // arithmetic that overflows is the same at any grid size.
        let coarse = match text.find("profile = \"") {
            Some(i) if !text.contains("profile = \"minimum_time\"") => {
                format!("{}samples = 20\n{}", &text[..i], &text[i..])
            }
            _ => text.to_string(),
        };
        let text = &coarse;
        for span in numbers_of(text) {
            // The Cartesian file (an inverse kinematics per sample) takes the two
            // overflow values only, to keep the sweep under a minute in a debug build.
            let values: &[&str] = if text.contains("space = \"cartesian\"") {
                &["1e308", "1e-300"]
            } else {
                &["0", "1e308", "1e-300"]
            };
            for v in values {
                let mutated = format!("{}{v}{}", &text[..span.start], &text[span.end..]);
                solves_cleanly(&format!("file {f}, byte {}, {v}", span.start), &mutated);
                runs += 1;
            }
        }
    }
    assert!(runs > 300, "{runs} runs");
}

#[test]
fn plots_of_data_near_the_f64_limits_finish_and_hold_finite_coordinates() {
    use solve::report::{Line, Series};
    let series = |y: Vec<f64>| Series {
        id: "q".into(),
        x: vec![0.0, 1.0, 2.0],
        lines: vec![Line {
            label: "q1".into(),
            y,
        }],
        ..Default::default()
    };
    // Constant data at 1e20: the tick step 2e-13 no longer moved t (an endless loop).
    let svg = plot::svg(&series(vec![1e20; 3]));
    assert!(svg.contains("<polyline"));
    // A range wider than f64::MAX: (y − y0)/(y1 − y0) was inf/inf = NaN.
    let svg = plot::svg(&series(vec![-1e308, 0.0, 1e308]));
    assert!(non_finite_word(&svg).is_none(), "{svg}");
}

// ---- issue 11, item 3: robot names reach plot file names --------------------------------

fn with_name_a(name: &str) -> String {
    EX2_2021.replace("name = \"A\"", &format!("name = {name:?}"))
}

#[test]
fn a_robot_name_that_would_leave_the_plot_folder_is_refused_and_nothing_is_written() {
    let root = common::scratch_dir("defects_timing/names");
    let plots = root.join("a/b/plots");
    let escaped = root.join("a/escaped.svg");
    let _ = std::fs::remove_file(&escaped);
    let p = scratch("escape.toml", &with_name_a("../../escaped"));
    solve()
        .arg(&p)
        .arg("--plot")
        .arg(&plots)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("team.robots[0].name"))
        .stderr(predicate::str::contains("is not a robot name"));
    assert!(!escaped.exists());
    assert!(!root.join("a/b/escape_forces_../../escaped.svg").exists());
}

#[test]
fn robot_names_are_checked_by_one_documented_rule() {
    for bad in ["", "a/b", ".hidden", "x y", "A\\B", &"n".repeat(33)] {
        solve()
            .arg(scratch("bad_name.toml", &with_name_a(bad)))
            .assert()
            .code(2)
            .stderr(predicate::str::contains("is not a robot name"));
    }
    solve()
        .arg(scratch("dup_name.toml", &with_name_a("b")))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("team.robots[1].name"))
        .stderr(predicate::str::contains("already named"));
    let dir = common::scratch_dir("defects_timing/good_names");
    solve()
        .arg(scratch("good_name.toml", &with_name_a("arm-1.v2_x")))
        .arg("--plot")
        .arg(&dir)
        .assert()
        .success();
    assert!(dir.join("good_name_forces_arm-1.v2_x.svg").exists());
    assert!(dir.join("good_name_forces_B.svg").exists());
}

// ---- issue 11, item 13: units per joint type --------------------------------------------

#[test]
fn prismatic_joints_print_in_metres_and_newtons_in_the_simulation() {
    let dir = common::scratch_dir("defects_timing/pr_plots");
    solve()
        .arg(fixture("pr_pd.toml"))
        .arg("--plot")
        .arg(&dir)
        .assert()
        .success()
        .stdout(predicate::str::contains(
            "q̇(0) = (0.0000, 0.0000) [m/s, rad/s]",
        ))
        .stdout(predicate::str::contains("[N, N·m]"))
        .stdout(
            predicate::str::contains("|q1,d − q1| at t_final").and(predicate::str::contains("[m]")),
        );
    let svg = std::fs::read_to_string(dir.join("pr_pd_qdot.svg")).unwrap();
    assert!(svg.contains("q̇ [m/s, rad/s]"), "{svg}");
}

#[test]
fn prismatic_joints_print_in_metres_and_newtons_in_time_scaling() {
    solve()
        .arg("problems/oct2022_ex1_6.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains("q(0) = (0.0000, 0.7854) [m, rad]"));
    solve()
        .arg("problems/apr2021_ex3.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains("q̇ [m/s, rad/s]"))
        .stdout(predicate::str::contains("τ [N, N·m]"));
}
