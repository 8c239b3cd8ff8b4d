//! `solver = "control"` through the command line: every bad input exits 2 naming the key
//! (unknown scheme, missing gain, a gain of the wrong size or sign, a key the scheme does
//! not use, a missing [law]), and the shipped files pass `--check`.

use assert_cmd::Command;
use std::time::Duration;

mod common;

fn solve() -> Command {
    let mut c = common::solve();
    c.timeout(Duration::from_secs(60));
    c
}

const ROBOT: &str = r#"
solver = "control"

[robot]
type = "planar"
gravity = [0, -9.81]
links = [
  { joint = "R", length = 1, mass = 2, com = 0.5, inertia = 0.2 },
  { joint = "R", length = 1, mass = 1, com = 0.5, inertia = 0.1 },
]
"#;

/// Runs `ROBOT` + `law`; asserts exit 2 and that stderr holds every `want`.
fn bad(name: &str, law: &str, want: &[&str]) {
    let f = common::scratch_file("control", name, &format!("{ROBOT}\n{law}"));
    let out = solve().arg(&f).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{name}: {err}");
    for w in want {
        assert!(err.contains(w), "{name}: `{w}` not in {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn an_unknown_scheme_names_the_key_and_the_schemes() {
    bad(
        "unknown.toml",
        "[law]\nscheme = \"magic\"\nkp = 1\nkd = 1\n",
        &["law.scheme", "unknown scheme `magic`", "pd_gravity_desired"],
    );
}

#[test]
fn a_missing_gain_names_it() {
    bad(
        "no_kp.toml",
        "[law]\nscheme = \"pd_gravity\"\nkd = 1\n",
        &["law.kp", "needs the gain"],
    );
    bad(
        "no_kd.toml",
        "[law]\nscheme = \"pd_gravity\"\nkp = 1\n",
        &["law.kd", "needs the gain"],
    );
}

#[test]
fn a_gain_of_the_wrong_size_or_sign_names_it() {
    bad(
        "size.toml",
        "[law]\nscheme = \"pd_gravity\"\nkp = [1, 2, 3]\nkd = 1\n",
        &["law.kp", "3 entries"],
    );
    bad(
        "sign.toml",
        "[law]\nscheme = \"pd_gravity\"\nkp = [10, -2]\nkd = 1\n",
        &["law.kp[1]", "negative"],
    );
    bad(
        "zero.toml",
        "[law]\nscheme = \"feedback_linearization\"\nkp = 4\nkd = 0\n",
        &["law.kd", "zero"],
    );
    bad("cart.toml", "[law]\nscheme = \"cartesian_pd_gravity\"\nkp = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\nkd = 1\n", &["law.kp", "expected a scalar, 2"]);
}

#[test]
fn a_key_the_scheme_does_not_use_is_an_error() {
    bad(
        "unused.toml",
        "[law]\nscheme = \"feedback_linearization\"\nkp = 1\nkd = 1\nbeta = 2\n",
        &["law.beta", "does not use"],
    );
}

#[test]
fn learning_and_bounds_check_their_numbers() {
    let law = "[law]\nscheme = \"iterative_learning\"\nq_d = [0, 0]\nkp = 100\nkd = 10\n";
    bad(
        "beta.toml",
        &format!("{law}beta = -1\n"),
        &["law.beta", "> 0"],
    );
    bad(
        "iter.toml",
        &format!("{law}iterations = 0.5\n"),
        &["law.iterations", "whole number"],
    );
    bad(
        "qd.toml",
        "[law]\nscheme = \"pd_gravity_desired\"\nq_d = [\"q1\", 0]\nkp = 100\nkd = 10\n",
        &["law.q_d[0]", "constant"],
    );
    let tb = "[law]\nscheme = \"pd_gravity_desired\"\nq_d = [1, 0]\nkp = 100\nkd = 10\ntorque_bound = [10, 0]\n";
    bad("tb.toml", tb, &["law.torque_bound[1]", "not > 0"]);
}

#[test]
fn a_missing_law_section_is_an_error() {
    let f = common::scratch_file("control", "nolaw.toml", ROBOT);
    let out = solve().arg(&f).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("law"));
}

#[test]
fn the_largest_gains_meet_the_torque_bounds() {
    let law = "[configuration]\nq = [0.2, 0.1]\n\n[law]\nscheme = \"pd_gravity_desired\"\nq_d = [1, 0.5]\nkp = 100\nkd = 10\ntorque_bound = [80, 40]\n";
    let f = common::scratch_file("control", "tb_ok.toml", &format!("{ROBOT}\n{law}"));
    let doc = common::json_report(f.to_str().unwrap());
    let k1 = common::json_item(&doc, "torque_bounds.kp_max_1")["value"]
        .as_f64()
        .unwrap();
    let e1 = common::json_item(&doc, "torque_bounds.error")["value"][0]
        .as_f64()
        .unwrap();
    let r1 = common::json_item(&doc, "torque_bounds.rest")["value"][0]
        .as_f64()
        .unwrap();
    assert!((k1 * e1 + r1 - 80.0).abs() < 1e-9, "{k1} {e1} {r1}");
}

#[test]
fn every_example_of_docs_control_solves() {
    let text = include_str!("../docs/control.md");
    let mut count = 0;
    for (i, block) in text.split("```toml\n").skip(1).enumerate() {
        let body = block.split("```").next().expect("a closed code block");
        let name = format!("docs/control.md block {i}");
        let p = solve::problem::parse_str(&name, body).unwrap_or_else(|e| panic!("{name}: {e}"));
        let r = solve::solvers::solve(&p).unwrap_or_else(|e| panic!("{name}: {e:#}"));
        assert!(r.item("law.tau").is_some(), "{name}: no law.tau");
        count += 1;
    }
    assert!(count >= 7, "only {count} examples");
}

#[test]
fn the_learning_sequence_respects_its_contraction_bound() {
    let doc = common::json_report("bench/control_3r.toml");
    let holds = common::json_item(&doc, "gains.contraction_holds")["value"].as_bool();
    assert_eq!(holds, Some(true));
    let sec = doc["sections"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["id"] == "learning")
        .unwrap();
    let rows = sec["tables"][0]["rows"].as_array().unwrap();
    assert!(rows.len() >= 3, "{rows:?}");
    for r in &rows[1..] {
        let r = r.as_array().unwrap();
        let (err, bound) = (
            r[r.len() - 2].as_f64().unwrap(),
            r[r.len() - 1].as_f64().unwrap(),
        );
        assert!(
            err <= bound * (1.0 + 1e-9) + 1e-15,
            "‖q_k − q_d‖ = {err} above ρ‖q_(k−1) − q_d‖ = {bound}"
        );
    }
    let g = common::json_item(&doc, "learning.guaranteed")["value"]
        .as_i64()
        .unwrap();
    let done = common::json_item(&doc, "learning.iterations")["value"]
        .as_i64()
        .unwrap();
    assert!(done <= g, "{done} iterations, {g} guaranteed");
}

#[test]
fn an_unmet_gain_condition_is_reported_with_its_numbers() {
    // K_P = 10 < α (2R of ROBOT: α ≈ 2.5·9.81 ≈ 24.5): the condition fails, with both numbers.
    let law = "[law]\nscheme = \"pd_gravity_desired\"\nq_d = [\"pi/2\", 0]\nkp = 10\nkd = 5\n";
    let f = common::scratch_file("control", "weak.toml", &format!("{ROBOT}\n{law}"));
    let doc = common::json_report(f.to_str().unwrap());
    let holds = common::json_item(&doc, "gains.kp_alpha_holds")["value"].as_bool();
    let kmin = common::json_item(&doc, "gains.kp_alpha_value")["value"]
        .as_f64()
        .unwrap();
    let alpha = common::json_item(&doc, "gains.alpha")["value"]
        .as_f64()
        .unwrap();
    assert_eq!(holds, Some(false));
    assert_eq!(kmin, 10.0);
    assert!(alpha > kmin && alpha.is_finite(), "α = {alpha}");
    // g(q_d) at q_d = (π/2, 0) is exactly zero (cos π/2 = 0 in the exact core).
    let gd = &common::json_item(&doc, "law.g_d")["value"];
    assert!(gd.to_string().contains("\"0\""), "{gd}");
}

#[test]
fn cartesian_feedback_linearization_checks_its_gains_and_a_square_jacobian() {
    let s = "[law]\nscheme = \"cartesian_feedback_linearization\"\n";
    bad(
        "cfl_size.toml",
        &format!("{s}kp = [1, 2, 3]\nkd = 1\n"),
        &["law.kp", "3 entries", "expected a scalar, 2"],
    );
    bad(
        "cfl_kd_size.toml",
        &format!("{s}kp = 1\nkd = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n"),
        &["law.kd", "expected a scalar, 2"],
    );
    bad(
        "cfl_neg.toml",
        &format!("{s}kp = [4, -1]\nkd = 1\n"),
        &["law.kp[1]", "negative"],
    );
    bad(
        "cfl_zero.toml",
        &format!("{s}kp = 1\nkd = [0, 2]\n"),
        &["law.kd[0]", "zero"],
    );
    let redundant = format!(
        "{}\n  {{ joint = \"R\", length = 1, mass = 1, com = 0.5 }},\n]\n{s}kp = 1\nkd = 1\n",
        ROBOT.trim_end().trim_end_matches(']')
    );
    let f = common::scratch_file("control", "cfl_redundant.toml", &redundant);
    let out = solve().arg(&f).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    for w in ["law.scheme", "square Jacobian", "3 joints and the task 2"] {
        assert!(err.contains(w), "`{w}` not in {err}");
    }
}
