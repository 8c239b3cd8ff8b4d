//! The `linear_system` solver as it is used: the two seed exercises in table, JSON and
//! LaTeX, `--plot`, and each class of bad input with its message and exit status 2.

use predicates::prelude::*;
use std::path::PathBuf;

mod common;
use common::solve;

fn scratch(name: &str, text: &str) -> PathBuf {
    common::scratch_file("linear_system_cli", name, text)
}

const FEB2023: &str = include_str!("../problems/feb2023_ex3.toml");

#[test]
fn feb2023_ex3_prints_equilibrium_lyapunov_and_the_corrected_controller() {
    // See: Robotics 2, 13 Feb 2023, Ex. 3, eqs. (18), (19), (23).
    solve()
        .arg("problems/feb2023_ex3.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains(
            "[1] = (K K_P1 q1d + K K_P2 q2d + K_P1 K_P2 q1d)/(K K_P1 + K K_P2 + K_P1 K_P2)",
        ))
        .stdout(predicate::str::contains(
            "det K̄ = K K_P1 + K K_P2 + K_P1 K_P2",
        ))
        .stdout(predicate::str::contains(
            "V̇ (along the closed loop) = -K_D1 q̇1^2 - K_D2 q̇2^2",
        ))
        .stdout(predicate::str::contains(
            "closed loop = globally asymptotically stable (Lyapunov/LaSalle)",
        ))
        .stdout(predicate::str::contains("[1] = K q1d - K q2d"))
        .stdout(predicate::str::contains(
            "q̄ with the feedforward (recomputed) =\n  [1] = q1d\n  [2] = q2d",
        ));
}

#[test]
fn feb2021_ex4_prints_the_routh_table_conditions_and_steady_state() {
    // See: Robotics 2, 4 Feb 2021, Ex. 4: K_I > 0, 1 + K_P − m_r K_I/(b_r + b_s) > 0.
    solve()
        .arg("problems/feb2021_ex4.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains("Routh table"))
        .stdout(predicate::str::contains("│ s^3 ┆"))
        .stdout(predicate::str::contains(
            "1 + K_P − K_I m_r/(b_r + b_s) > 0",
        ))
        .stdout(predicate::str::contains("K_I > 0"))
        .stdout(predicate::str::contains("q̄ =\n  [1] = F_d/k_s"))
        .stdout(predicate::str::contains("control forces ū =\n  [1] = F_d"));
}

#[test]
fn json_expressions_are_parseable_strings() {
    let v = common::json_report("problems/feb2021_ex4.toml");
    let find = |path: &str| common::json_item(&v, path);
    let conds = find("routh.conditions")["value"].as_array().unwrap();
    assert_eq!(conds.len(), 2);
    for c in conds {
        let infix = c["infix"].as_str().unwrap();
        solve::symbolic::grammar::parse(infix).unwrap_or_else(|e| panic!("{infix}: {e:?}"));
    }
    assert_eq!(conds[1]["infix"], "K_I");
    let q = &find("equilibrium.q_bar")["value"][0]["infix"];
    assert_eq!(q, "(F_d)/(k_s)");
    let w = find("transfer.W")["value"]["infix"].as_str().unwrap();
    solve::symbolic::grammar::parse(w).unwrap();
}

#[test]
fn latex_output_has_fractions() {
    solve()
        .args(["problems/feb2023_ex3.toml", "--format", "latex"])
        .assert()
        .success()
        .stdout(predicate::str::contains("\\frac{"))
        .stdout(predicate::str::contains("K_{P1}"));
}

#[test]
fn plot_writes_the_step_response() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("linear_system_plot");
    let _ = std::fs::remove_dir_all(&dir);
    solve()
        .arg("problems/feb2021_ex4.toml")
        .arg("--plot")
        .arg(&dir)
        .assert()
        .success();
    let svg = std::fs::read_to_string(dir.join("feb2021_ex4_step_response.svg")).unwrap();
    assert!(svg.starts_with("<svg") || svg.contains("<svg"));
}

#[test]
fn a_closed_loop_with_singular_stiffness_is_unsolvable() {
    // A velocity law adds no stiffness: K̄ = K stays singular under control. (Without
    // [[control]] the same system is the model-only question: see
    // defects_linear_system.rs.)
    let p = scratch(
        "singular.toml",
        r#"solver = "linear_system"
[system]
bodies = [{ name = "a", mass = 1 }, { name = "b", mass = 2 }]
springs = [{ between = ["a", "b"], stiffness = 10 }]
sensors = [{ name = "v", velocity = "a" }]
[[control]]
actuator = "a"
law = "P"
measurement = "v"
kp = 3
"#,
    );
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("det K̄ = 0"))
        .stderr(predicate::str::contains("hint:"));
}

#[test]
fn an_undefined_measurement_is_named_with_its_position() {
    let text = FEB2023.replacen("measurement = \"y2\"", "measurement = \"y3\"", 1);
    let p = scratch("undefined_measurement.toml", &text);
    let line = text.lines().position(|l| l.contains("\"y3\"")).unwrap() + 1;
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(format!(":{line}:")))
        .stderr(predicate::str::contains("`control[1].measurement`"))
        .stderr(predicate::str::contains("undefined measurement `y3`"))
        .stderr(predicate::str::contains("defined measurements: y1, y2"));
}

#[test]
fn a_sign_assumption_that_contradicts_a_value_is_rejected() {
    let text = FEB2023.replace(
        "K = { description = \"contact stiffness [N/m]\", positive = true }",
        "K = { description = \"contact stiffness [N/m]\", positive = true, value = -100 }",
    );
    let p = scratch("sign_value.toml", &text);
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("`symbols.K.value`"))
        .stderr(predicate::str::contains("declared positive"));
    let text = FEB2023.replace("K = 100,", "K = -100,");
    let p = scratch("sign_instance.toml", &text);
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("`analysis.instance.K`"))
        .stderr(predicate::str::contains("contradicts"));
}

#[test]
fn a_law_with_a_missing_gain_is_rejected() {
    let text = FEB2023.replacen("kd = \"K_D1\"\n", "", 1);
    let p = scratch("missing_gain.toml", &text);
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("a PD law needs `kd`"));
}

const DESIGN: &str = r#"solver = "linear_system"
[symbols]
m = { description = "mass", positive = true }
k = { description = "spring", positive = true }
d = { description = "damper", positive = true }
[system]
bodies = [{ name = "x", mass = "m" }, { name = "z", mass = 2 }]
springs = [{ between = ["x", "ground"], stiffness = "k" }, { between = ["z", "ground"], stiffness = 8 }]
dampers = [{ between = ["x", "ground"], damping = "d" }, { between = ["z", "ground"], damping = 1 }]
sensors = [{ name = "y", position = "x" }, { name = "v", velocity = "x" }, { name = "yz", position = "z" }]
[[control]]
name = "u"
actuator = "x"
law = "PD"
measurement = "y"
POLES
feedback = [{ measurement = "v", gain = "-0.5" }]
[analysis]
instance = { m = 3, k = 40, d = 2 }
"#;

fn json_items(text: &str, name: &str) -> serde_json::Value {
    let out = solve()
        .arg(scratch(name, text))
        .args(["--format", "json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn find<'a>(r: &'a serde_json::Value, path: &str) -> &'a serde_json::Value {
    r["sections"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|s| s["items"].as_array().unwrap())
        .find(|i| i["path"] == path)
        .unwrap_or_else(|| panic!("no {path}"))
}

/// Poles placed on a body with its own spring, damper and an extra velocity feedback:
/// the gains are exact in the symbols (K_P = m p1 p2 − k, K_D = −m (p1 + p2) − d − 0.5:
/// the feedback −0.5 ẋ already damps)
/// and, cross-check, the numeric eigenvalues of the closed loop contain the poles asked
/// for (the other body keeps its own 2 s² + s + 8, complex poles).
#[test]
fn placed_poles_give_exact_gains_and_the_eigenvalues() {
    let r = json_items(
        &DESIGN.replace("POLES", "poles = [-4, -6]"),
        "design_poles.toml",
    );
    assert_eq!(find(&r, "control.u_kp")["value"]["infix"], "-k + 24*m");
    assert_eq!(
        find(&r, "control.u_kd")["value"]["infix"],
        "-1/2 - d + 10*m"
    );
    let mut re: Vec<f64> = find(&r, "instance.eigenvalues")["value"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e[1].as_f64().unwrap().abs() < 1e-9)
        .map(|e| e[0].as_f64().unwrap())
        .collect();
    re.sort_by(|a, b| a.partial_cmp(b).unwrap());
    assert_eq!(re.len(), 2, "{re:?}");
    for (a, b) in re.iter().zip([-6.0, -4.0]) {
        assert!((a - b).abs() < 1e-9, "{re:?}");
    }
    // ω_n, ζ: m (s² + 2ζω_n s + ω_n²), here ω_n = 5, ζ = 0.6: poles −3 ± 4i.
    let r = json_items(
        &DESIGN.replace("POLES", "natural_frequency = 5\ndamping_ratio = 0.6"),
        "design_wn.toml",
    );
    let ev = find(&r, "instance.eigenvalues")["value"]
        .as_array()
        .unwrap()
        .clone();
    let placed = ev
        .iter()
        .map(|e| (e[0].as_f64().unwrap(), e[1].as_f64().unwrap()))
        .filter(|(re, im)| (re + 3.0).abs() < 1e-9 && (im.abs() - 4.0).abs() < 1e-9)
        .count();
    assert_eq!(placed, 2, "{ev:?}");
}

#[test]
fn pole_placement_errors_name_the_key() {
    let cases = [
        (
            "poles = [-4, -6]\nkp = 1",
            "`control[0].kp`",
            "both fix the gains",
        ),
        (
            "poles = [-1, -2, -3]",
            "`control[0].poles`",
            "places 2 poles, not 3",
        ),
        (
            "natural_frequency = 5",
            "`control[0].natural_frequency`",
            "needs damping_ratio",
        ),
        (
            "poles = [-1, -2]\nnatural_frequency = 5",
            "`control[0].poles`",
            "either poles or",
        ),
    ];
    for (i, (keys, key, msg)) in cases.iter().enumerate() {
        let p = scratch(
            &format!("design_err{i}.toml"),
            &DESIGN.replace("POLES", keys),
        );
        solve()
            .arg(&p)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(*key))
            .stderr(predicate::str::contains(*msg));
    }
    // A PI law, a velocity measurement, and a body coupled by a spring.
    let pi = DESIGN
        .replace("law = \"PD\"", "law = \"PI\"\nki = 1")
        .replace("POLES", "poles = [-1, -2]");
    let p = scratch("design_pi.toml", &pi);
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("for a PD law, not PI"));
    let vel = DESIGN
        .replace("measurement = \"y\"\nPOLES", "measurement = \"v\"\nPOLES")
        .replace("POLES", "poles = [-1, -2]");
    let p = scratch("design_velocity.toml", &vel);
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("position measurement of `x`"));
    let coupled = DESIGN
        .replace(
            "{ between = [\"x\", \"ground\"], stiffness = \"k\" }",
            "{ between = [\"x\", \"z\"], stiffness = \"k\" }",
        )
        .replace("POLES", "poles = [-1, -2]");
    let p = scratch("design_coupled.toml", &coupled);
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("coupled to other bodies in K"));
}
