//! Hostile input at the command line: every case must end with a message naming the
//! file and the key, exit 2 (bad input) or 1 (a failed check), never a panic (101), an
//! abort (stack overflow) or a hang.

use assert_cmd::Command;
use predicates::prelude::*;
use std::path::PathBuf;
use std::time::Duration;

mod common;

/// The binary, with a time limit: a hang fails the test instead of stalling the suite.
fn solve() -> Command {
    let mut c = common::solve();
    c.timeout(Duration::from_secs(60));
    c
}

fn scratch(name: &str, text: &str) -> PathBuf {
    common::scratch_file("robustness", name, text)
}

const EX1: &str = include_str!("../problems/feb2023_ex1.toml");

/// Runs a variant of Feb 2023 Ex. 1, expecting exit 2 and every needle in stderr.
fn bad_input(name: &str, text: &str, needles: &[&str]) {
    let p = scratch(name, text);
    let mut a = solve().arg(&p).assert().code(2);
    for n in needles {
        a = a.stderr(predicate::str::contains(*n));
    }
}

const Q: &str = "q = [\"pi/4\", \"-pi/2\", \"pi/2\"]";

#[test]
fn deeply_nested_expressions_are_bad_input_not_a_stack_overflow() {
    // Deep, but shorter than the length limit of an expression (10 000 characters).
    let n = 1_000;
    for (i, deep) in [
        format!("{}pi{}", "(".repeat(n), ")".repeat(n)),
        format!("{}pi", "-".repeat(n)),
        vec!["0"; 2 * n].join(" + "),
    ]
    .iter()
    .enumerate()
    {
        bad_input(
            &format!("deep{i}.toml"),
            &EX1.replace(Q, &format!("q = [\"{deep}\", \"-pi/2\", \"pi/2\"]")),
            &[
                "deep0.toml".replace('0', &i.to_string()).as_str(),
                "configuration.q[0]",
                "levels deep",
            ],
        );
    }
}

#[test]
fn a_negative_tolerance_is_bad_input() {
    let text = EX1.replacen(
        "[expect]\ntolerance = 1e-4",
        "[expect]\ntolerance = -1e-4",
        1,
    );
    assert!(text.contains("tolerance = -1e-4"));
    let p = scratch("negative_tolerance.toml", &text);
    solve()
        .arg("--check")
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("negative_tolerance.toml"))
        .stderr(predicate::str::contains("expect.tolerance"))
        .stderr(predicate::str::contains("≥ 0"));
}

#[test]
fn answers_on_unknown_paths_are_bad_input_with_the_nearest_results() {
    let answers = scratch(
        "answers_unknown.toml",
        "[kinematics]\nJJ = 1\n[nosuchsection]\nx = 2\n",
    );
    solve()
        .args(["--check", "--answers"])
        .arg(&answers)
        .arg("problems/feb2023_ex1.toml")
        .assert()
        .code(2)
        .stderr(predicate::str::contains("answers_unknown.toml"))
        .stderr(predicate::str::contains("expect.kinematics.JJ"))
        .stderr(predicate::str::contains("no result `kinematics.JJ`"))
        .stderr(predicate::str::contains("`kinematics.J`"));
}

#[test]
fn an_unsolvable_problem_names_its_file() {
    let p = scratch(
        "zero_links.toml",
        &EX1.replace("length = \"l\"", "length = 0"),
    );
    solve()
        .arg(&p)
        .arg("problems/feb2023_ex1.toml")
        .assert()
        .code(2)
        .stderr(predicate::str::contains(format!(
            "error: {}: cannot solve: the task Jacobian is singular",
            p.display()
        )));
}

#[test]
fn a_huge_power_of_a_sum_is_refused_not_expanded() {
    let text = include_str!("../problems/jul2017_ex1.toml")
        .replace("com = [\"r2 - a2\"", "com = [\"(r2 - a2)^1000\"");
    let p = scratch("huge_power.toml", &text);
    solve()
        .arg(&p)
        .timeout(Duration::from_secs(20))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("robot.links[1].com[0]"))
        .stderr(predicate::str::contains("too many terms"));
}
