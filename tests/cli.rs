//! The program as it is used: exit codes, messages for each class of bad input,
//! `--check` pass and fail, JSON output, batches.

use predicates::prelude::*;
use std::path::PathBuf;

mod common;
use common::solve;

fn scratch(name: &str, text: &str) -> PathBuf {
    common::scratch_file("cli", name, text)
}

const EX1: &str = include_str!("../problems/feb2023_ex1.toml");

#[test]
fn every_shipped_problem_passes_its_check() {
    let files: Vec<PathBuf> = std::fs::read_dir("problems")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    assert!(!files.is_empty());
    solve()
        .arg("--check")
        .args(&files)
        .assert()
        .success()
        .stdout(predicate::str::contains("FAIL").not());
}

#[test]
fn feb2023_ex1_prints_the_official_numbers_with_factors() {
    solve()
        .arg("problems/feb2023_ex1.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains("J(q) = l ·"))
        .stdout(predicate::str::contains("M(q) = m·l² ·"))
        .stdout(predicate::str::contains(
            "τ_A = m·l · (-0.1179, 0.6678, -0.2750)",
        ))
        .stdout(predicate::str::contains(
            "q̈_D = (1/l) · (-0.1937, 0.9008, -1.2205)",
        ))
        .stdout(predicate::str::contains("1.6667"));
}

#[test]
fn json_output_is_valid_and_complete() {
    let v = common::json_report("problems/feb2023_ex1.toml");
    assert_eq!(v["schema"], "solve-report/1");
    let find = |path: &str| common::json_item(&v, path);
    let tau_c = find("inertia_weighted_acceleration.tau");
    assert_eq!(tau_c["factor"]["exponents"]["m"], 1.0);
    assert_eq!(tau_c["factor"]["exponents"]["l"], 1.0);
    let x = tau_c["value"][0].as_f64().unwrap();
    assert!((x - 0.4950).abs() < 1e-4, "{x}");
    assert_eq!(find("dynamics.M")["factor"]["text"], "m·l²");
    assert_eq!(find("kinematics.J_pinv")["factor"]["infix"], "1/l");
}

#[test]
fn markdown_and_latex_render() {
    solve()
        .args(["problems/feb2023_ex1.toml", "--format", "markdown"])
        .assert()
        .success()
        .stdout(predicate::str::contains("## Kinematics"));
    solve()
        .args(["problems/feb2023_ex1.toml", "--format", "latex"])
        .assert()
        .success()
        .stdout(predicate::str::contains("\\begin{pmatrix}"));
}

#[test]
fn check_fails_with_exit_1_on_a_wrong_expectation() {
    let text = EX1.replace(
        "tau = { factor = \"m*l\", value = [-0.1179, 0.6678, -0.2750] }",
        "tau = { factor = \"m*l\", value = [-0.1179, 0.6678, -0.2760] }",
    );
    let p = scratch("wrong_expect.toml", &text);
    solve()
        .arg("--check")
        .arg(&p)
        .assert()
        .code(1)
        .stdout(predicate::str::contains("FAIL"))
        .stdout(predicate::str::contains("joint_acceleration.tau"));
}

#[test]
fn answers_file_is_graded() {
    let good = scratch(
        "answers_good.toml",
        "[joint_acceleration]\ntau = { factor = \"m*l\", value = [-0.1179, 0.6678, -0.2750] }\n",
    );
    solve()
        .args(["--check", "--answers"])
        .arg(&good)
        .arg("problems/feb2023_ex1.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains("1 checks: 1 passed"));
    let bad = scratch(
        "answers_bad.toml",
        "[torque]\ntau = { factor = \"m*l^2\", value = [-0.0339, 0.6748, -0.2680] }\n",
    );
    solve()
        .args(["--check", "--answers"])
        .arg(&bad)
        .arg("problems/feb2023_ex1.toml")
        .assert()
        .code(1)
        .stdout(predicate::str::contains("factor differs"));
}

/// Runs a broken variant of Ex. 1 and checks exit 2 and the message.
fn bad_input(name: &str, text: &str, needles: &[&str]) {
    let p = scratch(name, text);
    let mut a = solve().arg(&p).assert().code(2);
    for n in needles {
        a = a.stderr(predicate::str::contains(*n));
    }
}

#[test]
fn toml_syntax_error() {
    bad_input(
        "syntax.toml",
        &EX1.replace("kind = \"position\"", "kind = \"position"),
        &["syntax.toml:23:17:", "TOML syntax error"],
    );
}

#[test]
fn unknown_key() {
    bad_input(
        "unknown.toml",
        &EX1.replace(
            "acceleration = [1, 0]",
            "acceleration = [1, 0]\nacceleratoin = 3",
        ),
        &["unknown.toml:", "acceleratoin", "unknown field"],
    );
}

#[test]
fn undeclared_symbol() {
    bad_input(
        "undeclared.toml",
        &EX1.replacen("mass = \"m\"", "mass = \"mm\"", 1),
        &["robot.links[0].mass", "undeclared symbol `mm`", "[symbols]"],
    );
}

#[test]
fn wrong_length() {
    bad_input(
        "length.toml",
        &EX1.replace(
            "q = [\"pi/4\", \"-pi/2\", \"pi/2\"]",
            "q = [\"pi/4\", \"-pi/2\"]",
        ),
        &[
            "configuration.q",
            "has 2 entries, expected 3",
            "length.toml:",
        ],
    );
}

#[test]
fn negative_mass() {
    bad_input(
        "negative.toml",
        &EX1.replacen("mass = \"m\"", "mass = \"-m\"", 1),
        &["robot.links[0].mass", "mass must be ≥ 0"],
    );
}

#[test]
fn singular_jacobian_points_to_damping() {
    bad_input(
        "singular.toml",
        &EX1.replace("q = [\"pi/4\", \"-pi/2\", \"pi/2\"]", "q = [0, 0, 0]"),
        &["singular", "smallest singular value", "damping"],
    );
}

#[test]
fn damping_makes_the_singular_case_solvable() {
    let text = EX1
        .replace("q = [\"pi/4\", \"-pi/2\", \"pi/2\"]", "q = [0, 0, 0]")
        .replace("minimize = [", "damping = 0.1\nminimize = [");
    let p = scratch("damped.toml", &text);
    solve()
        .arg(&p)
        .assert()
        .success()
        .stdout(predicate::str::contains("damped"));
}

#[test]
fn a_bad_file_does_not_stop_the_batch() {
    let bad = scratch("batch_bad.toml", "solver = \"redundancy\"\n[robot\n");
    solve()
        .arg("--check")
        .arg(&bad)
        .arg("problems/feb2023_ex1.toml")
        .assert()
        .code(2)
        .stderr(predicate::str::contains("batch_bad.toml"))
        .stdout(predicate::str::contains("feb2023_ex1.toml"))
        .stdout(predicate::str::contains(
            "1 passed, 0 failed, 1 could not be solved",
        ));
}

#[test]
fn unknown_solver_lists_the_known_ones() {
    bad_input(
        "solver.toml",
        &EX1.replace("solver = \"redundancy\"", "solver = \"redundnacy\""),
        &["unknown solver `redundnacy`", "redundancy"],
    );
}

#[test]
fn missing_file_is_exit_2() {
    solve()
        .arg("does/not/exist.toml")
        .assert()
        .code(2)
        .stderr(predicate::str::contains("does/not/exist.toml"));
}

const DH_4R: &str = r#"solver = "redundancy"
[robot]
type = "dh"
gravity = [0, 0, -9.81]
links = [
  { joint = "R", a = 1, alpha = "pi/2", mass = 1, com = [-0.5, 0, 0], inertia = [0.1, 0.1, 0.1] },
  { joint = "R", a = 1, mass = 1, com = [-0.5, 0, 0], inertia = [0.1, 0.1, 0.1] },
  { joint = "R", a = 1, mass = 1, com = [-0.5, 0, 0], inertia = [0.1, 0.1, 0.1] },
  { joint = "R", a = 1, alpha = "pi/2", mass = 1, com = [-0.5, 0, 0], inertia = [0.1, 0.1, 0.1] },
]
[configuration]
q = [0.1, 0.5, -0.4, 0.3]
[task]
kind = "position"
acceleration = [1, 0, 0]
[objective]
minimize = ["joint_acceleration"]
"#;

#[test]
fn a_dh_table_solves() {
    let p = scratch("dh_ok.toml", DH_4R);
    solve()
        .arg(&p)
        .assert()
        .success()
        .stdout(predicate::str::contains("τ_A"));
}

#[test]
fn inertia_not_positive_semidefinite() {
    bad_input(
        "inertia.toml",
        &DH_4R.replacen(
            "inertia = [0.1, 0.1, 0.1]",
            "inertia = [[0.1, 0.3, 0], [0.3, 0.1, 0], [0, 0, 0.1]]",
            1,
        ),
        &[
            "robot.links[0].inertia",
            "not positive semi-definite",
            "inertia.toml:",
        ],
    );
}

#[test]
fn non_finite_value() {
    bad_input(
        "nonfinite.toml",
        &DH_4R.replacen("a = 1,", "a = \"1/0\",", 1),
        &["robot.links[0].a", "not a finite number"],
    );
}

#[test]
fn planar_key_in_a_dh_table() {
    bad_input(
        "dh_length.toml",
        &DH_4R.replacen("a = 1,", "length = 1,", 1),
        &["robot.links[0].length", "DH link has no `length`"],
    );
}
