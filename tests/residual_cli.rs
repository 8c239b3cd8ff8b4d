//! `solver = "residual"` as it is used: the report of 5 June 2020 Ex. 6 (verdicts, the
//! simulated response, `--csv`), and each class of bad input (exit status 2 naming the
//! key, with a hint).

use predicates::prelude::*;
use std::path::PathBuf;

mod common;
use common::solve;

fn scratch(name: &str, text: &str) -> PathBuf {
    common::scratch_file("residual_cli", name, text)
}

const EX6: &str = include_str!("../problems/jun2020_ex6_residual.toml");

/// The shipped file without its [expect] block, with `from` replaced by `to`.
fn variant(from: &str, to: &str) -> String {
    let body = &EX6[..EX6.find("[expect]").unwrap()];
    assert!(body.contains(from), "{from}");
    body.replace(from, to)
}

fn fails_with(text: &str, name: &str, needles: &[&str]) {
    let p = scratch(name, text);
    let mut a = solve().arg(&p).assert().code(2);
    for n in needles {
        a = a.stderr(predicate::str::contains(*n));
    }
}

#[test]
fn report_shows_verdicts_and_the_simulated_response() {
    solve()
        .arg("problems/jun2020_ex6_residual.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains(
            "verdict = detected, wrongly isolated on link 1",
        ))
        .stdout(predicate::str::contains("verdict = not detected"))
        .stdout(predicate::str::contains(
            "verdict = detected, isolated correctly on link 2",
        ))
        .stdout(predicate::str::contains("simulated r(t_c + 1/k_i)"));
}

#[test]
fn csv_of_the_response_is_written() {
    let dir = common::scratch_dir("residual_cli");
    let csv = dir.join("ex6.csv");
    solve()
        .arg("problems/jun2020_ex6_residual.toml")
        .arg("--csv")
        .arg(&csv)
        .assert()
        .success();
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(
        text.contains("r1 (simulated)"),
        "{}",
        &text[..text.len().min(400)]
    );
}

#[test]
fn a_gain_that_is_not_positive_is_refused() {
    let t = variant("gain = 10", "gain = 0");
    fails_with(&t, "k0.toml", &["residual.gain", "> 0"]);
    let t = variant("gain = 10", "gain = [10, -1]");
    fails_with(&t, "kneg.toml", &["residual.gain[1]", "> 0"]);
}

#[test]
fn a_missing_gain_is_named() {
    let t = variant("gain = 10\n", "");
    fails_with(&t, "nogain.toml", &["residual.gain", "K_I"]);
}

#[test]
fn an_unknown_kind_is_refused_with_the_kinds() {
    let t = variant(
        r#"kind = ["energy", "momentum"]"#,
        r#"kind = ["energy", "velocity"]"#,
    );
    fails_with(
        &t,
        "kind.toml",
        &[
            "residual.kind[1]",
            "unknown residual kind `velocity`",
            "momentum, energy",
        ],
    );
}

#[test]
fn a_contact_on_a_link_that_does_not_exist_is_refused() {
    let t = variant(r#"name = "Fc2", link = 1"#, r#"name = "Fc2", link = 3"#);
    fails_with(
        &t,
        "link.toml",
        &["residual.contacts[1].link", "does not exist", "from 1 to 2"],
    );
}

#[test]
fn a_point_outside_the_link_is_refused() {
    let t = variant("link = 2, point = 0.5,", "link = 2, point = 1.5,");
    fails_with(
        &t,
        "point.toml",
        &["residual.contacts[2].point", "outside link 2", "0 ≤ x ≤ 1"],
    );
}

#[test]
fn a_force_of_the_wrong_size_and_an_unknown_frame_are_refused() {
    let t = variant("force = [-1, 0] }", "force = [-1, 0, 0] }");
    fails_with(
        &t,
        "force.toml",
        &["residual.contacts[0].force", "expected 2"],
    );
    let t = variant("force = [-1, 0] }", r#"force = [-1, 0], frame = "tool" }"#);
    fails_with(
        &t,
        "frame.toml",
        &[
            "residual.contacts[0].frame",
            "unknown frame `tool`",
            "base, link",
        ],
    );
}

#[test]
fn a_fault_on_a_joint_that_does_not_exist_is_refused() {
    let t = variant(
        "contacts = [",
        "faults = [{ joint = 0, torque = 1 }]\ncontacts = [",
    );
    fails_with(
        &t,
        "fault.toml",
        &["residual.faults[0].joint", "does not exist"],
    );
}

#[test]
fn a_simulation_without_a_state_and_names_that_clash_are_refused() {
    let t = variant(
        "[configuration]\nq = [\"pi/2\", \"-pi/2\"]\nqdot = [0, \"pi/4\"]\n",
        "",
    );
    fails_with(
        &t,
        "nostate.toml",
        &["residual.simulation", "numeric state"],
    );
    let t = variant(r#"name = "Fc2""#, r#"name = "Fc1""#);
    fails_with(&t, "twice.toml", &["two cases are named `Fc1`"]);
    let t = variant(r#"name = "Fc2""#, r#"name = "residual""#);
    fails_with(
        &t,
        "reserved.toml",
        &["residual.contacts[1].name", "`residual`"],
    );
}

#[test]
fn nothing_to_assess_is_refused() {
    let body = &EX6[..EX6.find("contacts = [").unwrap()];
    fails_with(body, "empty.toml", &["residual.contacts", "no contact"]);
}
