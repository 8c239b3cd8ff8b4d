//! `solver = "dynamic_model"` as it is used: the RRPR exercise in every format, and one
//! test per class of bad input (exit 2, file, key, position, hint).

use predicates::prelude::*;
use std::path::PathBuf;

mod common;
use common::solve;

fn scratch(name: &str, text: &str) -> PathBuf {
    common::scratch_file("dynamic_model_cli", name, text)
}

const EX1: &str = include_str!("../problems/feb2021_ex1.toml");

// See: Robotics 2, 4 Feb 2021, Ex. 1 (corrected model in seeds/README.md).
#[test]
fn rrpr_prints_the_model_parametrization_and_equilibria() {
    solve()
        .arg("problems/feb2021_ex1.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains("[3,3] = m3 + m4"))
        .stdout(predicate::str::contains("[2,3] = -dc4 m4 s4"))
        .stdout(predicate::str::contains("[4] = dc4 g0 m4 c124"))
        .stdout(predicate::str::contains("[3] = g0 (m3 + m4) s12"))
        .stdout(predicate::str::contains(
            "number of coefficients of M q̈ = 6",
        ))
        .stdout(predicate::str::contains("number of coefficients of g = 4"))
        .stdout(predicate::str::contains("number of coefficients of τ = 7"))
        .stdout(predicate::str::contains(
            "M q̈ = Y_M a_M verified exactly = yes",
        ))
        .stdout(predicate::str::contains(
            "Ṁ − 2S skew-symmetric (exact) = yes",
        ))
        .stdout(predicate::str::contains("number of equilibria = 8"))
        .stdout(predicate::str::contains("(dc3 m3)/(m3 + m4)"))
        .stdout(predicate::str::contains("q1 + q2"));
}

#[test]
fn check_accepts_the_official_basis_by_span() {
    solve()
        .args(["--check", "problems/feb2021_ex1.toml"])
        .assert()
        .success()
        .stdout(predicate::str::contains(
            "same span over Q(a1, g0) (dimension 6",
        ));
    // A basis with a different span fails.
    let wrong = EX1.replace("\"I4 + m4*dc4^2\",\n] }", "\"I4\",\n] }");
    assert_ne!(wrong, EX1);
    let p = scratch("wrong_basis.toml", &wrong);
    solve()
        .arg("--check")
        .arg(&p)
        .assert()
        .code(1)
        .stdout(predicate::str::contains("spans differ"));
}

/// `--check` builds the notations it needs whatever the format prints: the infix it
/// compares and the course text its table shows (a LaTeX or Markdown check table too).
#[test]
fn check_tables_show_the_computed_text_in_every_format() {
    for format in ["table", "markdown", "latex", "json", "html"] {
        solve()
            .args(["--check", "--format", format, "problems/feb2021_ex1.toml"])
            .assert()
            .success()
            .stdout(predicate::str::contains("dc4 g0 m4 c124"));
    }
}

#[test]
fn latex_and_json_carry_the_same_expressions() {
    solve()
        .args(["problems/feb2021_ex1.toml", "--format", "latex"])
        .assert()
        .success()
        .stdout(predicate::str::contains("c_{124}"))
        .stdout(predicate::str::contains("d_{c4}"))
        .stdout(predicate::str::contains("\\frac{\\pi}{2}"));
    let out = solve()
        .args(["problems/feb2021_ex1.toml", "--format", "json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let g = doc["sections"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["id"] == "gravity")
        .unwrap()["items"][0]["value"]
        .clone();
    assert_eq!(g[3]["text"], "dc4 g0 m4 c124");
    assert_eq!(g[3]["infix"], "dc4*g0*m4*cos(q1 + q2 + q4)");
    assert_eq!(g[3]["latex"], "d_{c4} g_{0} m_{4} c_{124}");
}

#[test]
fn numeric_variant_lists_eight_equilibria() {
    solve()
        .args(["--check", "problems/feb2021_ex1_numeric.toml"])
        .assert()
        .success();
    solve()
        .arg("problems/feb2021_ex1_numeric.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains("number of equilibria = 8"))
        .stdout(predicate::str::contains("4/35"));
}

#[test]
fn zero_gravity_is_reported_as_a_continuum() {
    let text = EX1.replace("gravity = [0, \"-g0\"]", "gravity = [0, 0]");
    let p = scratch("horizontal.toml", text.split("[expect").next().unwrap());
    solve()
        .arg(&p)
        .assert()
        .success()
        .stdout(predicate::str::contains("g(q) ≡ 0 = yes"))
        .stdout(predicate::str::contains(
            "every configuration is an equilibrium",
        ));
}

fn bad(name: &str, from: &str, to: &str) -> PathBuf {
    let base = EX1.split("\n# See:").next().unwrap();
    let text = base.replacen(from, to, 1);
    assert_ne!(text, base, "the replacement applies");
    scratch(name, &text)
}

#[test]
fn an_unknown_known_symbol_is_named() {
    let p = bad(
        "known.toml",
        "known = [\"a1\", \"g0\"]",
        "known = [\"a1\", \"g9\"]",
    );
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("`dynamic_model.known`"))
        .stderr(predicate::str::contains("`g9` is not a declared symbol"))
        .stderr(predicate::str::contains("hint:"));
}

#[test]
fn a_symbolic_angle_is_rejected_with_its_key() {
    let p = bad(
        "angle.toml",
        "{ joint = \"R\", length = 0, mass = \"m2\"",
        "{ joint = \"R\", length = 0, angle = \"a1\", mass = \"m2\"",
    );
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("robot.links[1].angle"))
        .stderr(predicate::str::contains("must be a constant angle"));
}

#[test]
fn limits_of_a_revolute_joint_are_rejected() {
    let p = bad(
        "limits.toml",
        "known = [\"a1\", \"g0\"]",
        "known = [\"a1\", \"g0\"]\nlimits = { q1 = [0, 1] }",
    );
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("dynamic_model.limits.q1"))
        .stderr(predicate::str::contains("revolute"));
}

#[test]
fn a_symbol_named_like_a_joint_variable_is_rejected() {
    let p = bad(
        "qname.toml",
        "a1 = \"length",
        "q1 = \"oops\"\na1 = \"length",
    );
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("`symbols.q1`"))
        .stderr(predicate::str::contains("joint variable"));
}

#[test]
fn an_unknown_key_in_the_section_is_rejected() {
    let p = bad("key.toml", "known = [", "knwon = [");
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("knwon"));
}

#[test]
fn friction_of_the_wrong_length_is_rejected() {
    let p = bad(
        "friction.toml",
        "known = [\"a1\", \"g0\"]",
        "known = [\"a1\", \"g0\"]\nfriction = [1, 2]",
    );
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("dynamic_model.friction"))
        .stderr(predicate::str::contains("hint:"));
}

#[test]
fn negative_friction_is_rejected() {
    let p = bad(
        "friction_neg.toml",
        "known = [\"a1\", \"g0\"]",
        "known = [\"a1\", \"g0\"]\nfriction = [0, -1, 0, 0]",
    );
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("dynamic_model.friction[1]"))
        .stderr(predicate::str::contains("≥ 0"));
}

#[test]
fn unknown_coordinates_are_rejected() {
    let p = bad(
        "coords.toml",
        "known = [\"a1\", \"g0\"]",
        "known = [\"a1\", \"g0\"]\ncoordinates = \"polar\"",
    );
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("dynamic_model.coordinates"))
        .stderr(predicate::str::contains("`polar`"));
}

// See: Robotics 2, 6 Jun 2016, Ex. 1 (a spatial robot has no absolute link angles).
#[test]
fn absolute_coordinates_of_a_dh_robot_are_rejected() {
    let text = include_str!("../problems/jun2016_ex1.toml")
        .split("\n# See:")
        .next()
        .unwrap()
        .replacen(
            "known = [\"g0\"]",
            "known = [\"g0\"]\ncoordinates = \"absolute\"",
            1,
        );
    let p = scratch("coords_dh.toml", &text);
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("dynamic_model.coordinates"))
        .stderr(predicate::str::contains("planar chains only"));
}

// See: Robotics 2, 5 Feb 2018, Ex. 2: F q̇ enters τ and its coefficients the basis (p = 7).
#[test]
fn friction_enters_tau_and_its_parametrization() {
    solve()
        .arg("problems/feb2018_ex2.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains("F_v q̇ ="))
        .stdout(predicate::str::contains("[3] = f3 qd3"))
        .stdout(predicate::str::contains("number of coefficients of τ = 7"))
        .stdout(predicate::str::contains(
            "number of coefficients of M q̈ = 4",
        ));
}

// See: Robotics 2, 11 Jul 2016, Ex. 1 (2R in absolute coordinates).
#[test]
fn absolute_coordinates_report_the_torque_map() {
    solve()
        .arg("problems/jul2016_ex1.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains("T (q = T θ)"))
        .stdout(predicate::str::contains("cos(q1 - q2)"))
        .stdout(predicate::str::contains("u_θ = Tᵀ u"));
}

const GIVEN: &str = include_str!("../problems/apr2019_ex4.toml");

fn bad_given(name: &str, from: &str, to: &str) -> PathBuf {
    let base = GIVEN.split("\n# See:").next().unwrap();
    let text = base.replacen(from, to, 1);
    assert_ne!(text, base, "the replacement applies");
    scratch(name, &text)
}

// See: Robotics 2, Midterm 2018-19, Ex. 4 (a given M and two factorizations).
#[test]
fn a_given_inertia_matrix_tells_the_factorizations_apart() {
    solve()
        .arg("problems/apr2019_ex4.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains("S1 q̇ = c(q, q̇) = yes"))
        .stdout(predicate::str::contains("Ṁ − 2 S1 skew-symmetric = yes"))
        .stdout(predicate::str::contains("Ṁ − 2 S2 skew-symmetric = no"))
        .stdout(predicate::str::contains("leading principal minors"));
}

#[test]
fn a_non_symmetric_inertia_matrix_is_rejected() {
    let p = bad_given(
        "nonsym.toml",
        "[\"a2*sin(q2)\", \"a3\"]]",
        "[\"a2*cos(q2)\", \"a3\"]]",
    );
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("dynamic_model.inertia"))
        .stderr(predicate::str::contains("not symmetric"));
}

#[test]
fn a_velocity_inside_the_inertia_matrix_is_rejected() {
    let p = bad_given("qd.toml", "[[\"a1\", ", "[[\"a1*qd1\", ");
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("dynamic_model.inertia[0][0]"))
        .stderr(predicate::str::contains("`qd1`"));
}

#[test]
fn a_factorization_of_the_wrong_size_is_rejected() {
    let p = bad_given(
        "fsize.toml",
        "S1 = [[\"0\", \"a2*cos(q2)*qd2\"], [\"0\", \"0\"]]",
        "S1 = [[\"0\"]]",
    );
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("dynamic_model.factorizations.S1"))
        .stderr(predicate::str::contains("expected 2"));
}

#[test]
fn a_given_inertia_matrix_and_a_robot_exclude_each_other() {
    let text = format!(
        "{}\n[robot]\ntype = \"planar\"\ngravity = [0, 0]\nlinks = [{{ joint = \"R\", length = 1 }}, {{ joint = \"R\", length = 1 }}]\n",
        GIVEN.split("\n# See:").next().unwrap()
    );
    let p = scratch("both.toml", &text);
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("exclude each other"));
}

#[test]
fn equilibria_of_a_given_inertia_matrix_are_rejected() {
    let p = bad_given(
        "equil.toml",
        "parametrization = false",
        "parametrization = false\nequilibria = true",
    );
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("dynamic_model.equilibria"))
        .stderr(predicate::str::contains("needs a [robot]"));
}
