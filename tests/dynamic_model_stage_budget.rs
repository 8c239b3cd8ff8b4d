//! A stage after the derivation that exceeds its work allowance keeps the model (issue
//! 14, bad input): with `parametrization_budget` and `equilibria_budget` far too small
//! (tests/fixtures/dynamic_model/stage_budget.toml, the RRPR robot of 4 Feb 2021), M,
//! c, g are printed, the sections `parametrization` and `equilibria` hold one item
//! `error` = "not computed: <the budget message naming the stage and how far it got>"
//! in every format, and the exit status is 0; under `--check` an expectation of the
//! model passes and one of a section not computed fails with that message (exit 1).
//! A budget that is not a positive integer is bad input (exit 2, naming the key).

use predicates::prelude::*;

mod common;
use common::{json_item, json_report, scratch_file, solve};

const FILE: &str = "tests/fixtures/dynamic_model/stage_budget.toml";

/// The two budget messages, as the stages write them (the stage, the budget, how far
/// it got, what to change).
const PARAMETRIZATION: &str = "not computed: the linear parametrization stage needs more \
     than its budget of 1 term products (the expressions grow too large); it got to M q̈ = \
     Y_M a_M (1 of 3); raise `parametrization_budget`";
const EQUILIBRIA: &str = "not computed: the equilibria elimination stage needs more than \
     its budget of 1 term products (the expressions grow too large); it got to depth 0 of \
     the elimination (4 equations left, 0 solutions so far); raise `equilibria_budget`";

/// The fixture's text with `edit` applied, as a scratch file.
fn variant(name: &str, edit: impl Fn(String) -> String) -> String {
    let text = edit(std::fs::read_to_string(FILE).unwrap());
    let p = scratch_file("dynamic_model_stage_budget", name, &text);
    p.to_str().unwrap().to_string()
}

#[test]
fn the_table_prints_the_model_and_says_what_was_not_computed() {
    solve()
        .arg(FILE)
        .assert()
        .success()
        .stdout(predicate::str::contains("== Inertia matrix =="))
        .stdout(predicate::str::contains(
            "== Gravity vector g(q) = (∂U/∂q)ᵀ ==",
        ))
        .stdout(predicate::str::contains(
            "== Linear parametrization ==\nstatus = ",
        ))
        .stdout(predicate::str::contains(PARAMETRIZATION))
        .stdout(predicate::str::contains(
            "== Open-loop equilibria g(q) = 0 ==\nstatus = ",
        ))
        .stdout(predicate::str::contains(EQUILIBRIA))
        .stdout(predicate::str::contains("number of coefficients").not());
}

#[test]
fn json_has_the_model_and_an_error_field_per_section_not_computed() {
    let doc = json_report(FILE);
    let m = json_item(&doc, "inertia.M");
    assert_eq!(m["value"].as_array().unwrap().len(), 4);
    for (path, message) in [
        ("parametrization.error", PARAMETRIZATION),
        ("equilibria.error", EQUILIBRIA),
    ] {
        let v = json_item(&doc, path)["value"].as_str().unwrap().to_string();
        assert!(v.starts_with(message), "{path}: {v}");
    }
    let sections = doc["sections"].as_array().unwrap();
    let parametrization = sections
        .iter()
        .find(|s| s["id"] == "parametrization")
        .unwrap();
    assert_eq!(parametrization["items"].as_array().unwrap().len(), 1);
}

#[test]
fn markdown_and_latex_say_what_was_not_computed() {
    for format in ["markdown", "latex"] {
        let out = solve().args([FILE, "--format", format]).output().unwrap();
        assert!(out.status.success(), "{format}");
        let text = String::from_utf8(out.stdout).unwrap();
        for stage in [
            "not computed: the linear parametrization stage needs more than its budget of 1",
            "not computed: the equilibria elimination stage needs more than its budget of 1",
        ] {
            assert!(text.contains(stage), "{format}: {stage}");
        }
        assert!(text.contains("Inertia matrix"), "{format}");
    }
}

#[test]
fn a_check_of_the_model_passes() {
    solve()
        .args(["--check", FILE])
        .assert()
        .success()
        .stdout(predicate::str::contains("1 checks: 1 passed, 0 failed"));
}

#[test]
fn a_check_of_a_section_not_computed_fails_with_its_message() {
    let f = variant("expect.toml", |t| {
        t + "\n[expect.parametrization]\np_M = 6\n\n[expect.equilibria]\ncount = 8\n"
    });
    let out = solve()
        .args(["--check", &f, "--format", "json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = doc["check"]["rows"].as_array().unwrap();
    let row = |path: &str| rows.iter().find(|r| r["path"] == path).unwrap();
    assert_eq!(row("gravity.g")["pass"], true);
    for (path, message) in [
        ("parametrization.p_M", PARAMETRIZATION),
        ("equilibria.count", EQUILIBRIA),
    ] {
        assert_eq!(row(path)["pass"], false, "{path}");
        let note = row(path)["note"].as_str().unwrap();
        assert!(note.starts_with(message), "{path}: {note}");
    }
}

#[test]
fn the_default_budgets_compute_both_stages() {
    let f = variant("default.toml", |t| {
        t.replace("parametrization_budget = 1\n", "")
            .replace("equilibria_budget = 1\n", "")
            + "\n[expect.parametrization]\np_M = 6\np_g = 4\np = 7\n"
            + "\n[expect.equilibria]\ncount = 8\n"
    });
    solve()
        .args(["--check", &f])
        .assert()
        .success()
        .stdout(predicate::str::contains("5 checks: 5 passed, 0 failed"));
}

#[test]
fn a_budget_that_is_not_a_positive_integer_is_bad_input() {
    for (value, shown) in [("0", "got 0"), ("-5", "got -5")] {
        let f = variant(&format!("bad{value}.toml"), |t| {
            t.replace(
                "parametrization_budget = 1",
                &format!("parametrization_budget = {value}"),
            )
        });
        solve()
            .arg(&f)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(
                "dynamic_model.parametrization_budget",
            ))
            .stderr(predicate::str::contains(shown));
    }
    let f = variant("float.toml", |t| {
        t.replace("equilibria_budget = 1", "equilibria_budget = 1.5")
    });
    solve()
        .arg(&f)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("equilibria_budget"));
}

#[test]
fn a_given_inertia_matrix_has_no_equilibria_budget() {
    let f = scratch_file(
        "dynamic_model_stage_budget",
        "given.toml",
        "title = \"given M\"\nsolver = \"dynamic_model\"\n[symbols]\nm1 = \"mass\"\n\
         [dynamic_model]\ninertia = [[\"m1\", \"0\"], [\"0\", \"m1\"]]\n\
         parametrization_budget = 1\nequilibria_budget = 5\n",
    );
    solve()
        .arg(&f)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("dynamic_model.equilibria_budget"))
        .stderr(predicate::str::contains("needs a [robot]"));
}
