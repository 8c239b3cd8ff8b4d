//! Regression tests of the `linear_system` defects of issues 10 and 11: each test failed
//! on the code before its fix (the fixtures under `tests/fixtures/linear_system/` say
//! what was printed then).

use predicates::prelude::*;
use serde_json::Value as Json;
use std::time::Duration;

mod common;
use common::{json_item, json_report, solve};

const FIXTURES: &str = "tests/fixtures/linear_system";

fn fixture(name: &str) -> String {
    format!("{FIXTURES}/{name}")
}

fn scratch(name: &str, text: &str) -> std::path::PathBuf {
    common::scratch_file("defects_linear_system", name, text)
}

fn text<'a>(v: &'a Json, path: &str) -> &'a str {
    json_item(v, path)["value"]
        .as_str()
        .unwrap_or_else(|| panic!("{path} is text"))
}

fn flag(v: &Json, path: &str) -> bool {
    json_item(v, path)["value"]
        .as_bool()
        .unwrap_or_else(|| panic!("{path} is a boolean"))
}

fn numbers(v: &Json, path: &str) -> Vec<f64> {
    json_item(v, path)["value"]
        .as_array()
        .unwrap_or_else(|| panic!("{path} is a vector"))
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

/// An expression item (its JSON `infix`) equals `expected` as a rational function of the
/// parameters.
fn same_ratfun(v: &Json, path: &str, index: usize, expected: &str) {
    let value = &json_item(v, path)["value"];
    let infix = value[index]["infix"].as_str().expect("an expression");
    let read = |s: &str| {
        let ast = solve::symbolic::grammar::parse(s).unwrap_or_else(|e| panic!("{s}: {e:?}"));
        solve::symbolic::to_ratfun(&ast, &solve::symbolic::Symbols::default()).unwrap()
    };
    assert!(
        read(infix).equals(&read(expected)),
        "{path}[{index}] = {infix}, expected {expected}"
    );
}

/// Every number of a JSON document is finite and no number is `null` (only the
/// metadata `factor` and `unit` may be null).
fn all_numbers_finite(v: &Json, at: &str) {
    match v {
        Json::Null => panic!("null at {at}"),
        Json::Number(n) => assert!(n.as_f64().is_some_and(f64::is_finite), "{n} at {at}"),
        Json::String(s) => assert!(!s.contains("NaN") && !s.contains("inf"), "{s} at {at}"),
        Json::Array(a) => a.iter().for_each(|x| all_numbers_finite(x, at)),
        Json::Object(o) => o
            .iter()
            .filter(|(k, x)| !(x.is_null() && (*k == "factor" || *k == "unit")))
            .for_each(|(k, x)| all_numbers_finite(x, &format!("{at}.{k}"))),
        Json::Bool(_) => {}
    }
}

/// Issue 10, item 1: poles on the imaginary axis are neither "asymptotically stable"
/// (round-off put max Re λ at −2.1e-16) nor do the conditions "hold" past a zero row.
#[test]
fn undamped_coupled_masses_are_marginally_stable() {
    let v = json_report(&fixture("two_masses_p_undamped.toml"));
    assert!(!flag(&v, "instance.stable"));
    assert!(!flag(&v, "instance.conditions_hold"));
    let verdict = text(&v, "instance.stability");
    assert!(verdict.starts_with("marginally stable"), "{verdict}");
    assert!(verdict.contains("exact Routh count"), "{verdict}");
    let eig = text(&v, "instance.eigenvalue_verdict");
    assert!(eig.starts_with("marginally stable"), "{eig}");
    // The table output names the eigenvalues on the axis.
    solve()
        .arg(fixture("two_masses_p_undamped.toml"))
        .assert()
        .success()
        .stdout(predicate::str::contains(
            "eigenvalues on the imaginary axis",
        ))
        .stdout(predicate::str::contains("necessary, not sufficient"));
}

/// Issue 10, item 1, the other answer on the axis: a free mass without damping has a
/// double eigenvalue 0 with one eigenvector (q = q₀ + v₀ t grows).
#[test]
fn a_jordan_block_on_the_axis_is_unstable() {
    let p = scratch(
        "free_mass.toml",
        "solver = \"linear_system\"\n[system]\nbodies = [{ name = \"x\", mass = 2 }]\n",
    );
    let v = json_report(p.to_str().unwrap());
    assert!(!flag(&v, "instance.stable"));
    let verdict = text(&v, "instance.stability");
    assert!(verdict.contains("Jordan block"), "{verdict}");
}

/// Issue 10, item 7: the second Routh condition is divided by K_D, whose sign the first
/// condition fixes.
#[test]
fn routh_conditions_are_simplified_by_the_ones_before() {
    let v = json_report(&fixture("pid_undamped.toml"));
    let conds: Vec<&str> = json_item(&v, "routh.conditions")["value"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["infix"].as_str().unwrap())
        .collect();
    assert_eq!(conds, ["K_D", "K_D*K_P - K_I*M", "K_I"]);
    assert!(flag(&v, "instance.conditions_hold"));
    assert!(flag(&v, "instance.stable"));
}

/// Issue 10, item 11: no [[control]]: the equilibria of the free chain (a continuum),
/// the steady drift under a constant force (28 Oct 2016, Ex. 2: ū/(3d), 2ū/(3k1),
/// ū/(3k2)), P(s) from the force on `input`, and the simulation against the drift.
#[test]
fn a_system_without_control_answers_the_model_questions() {
    let v = json_report(&fixture("chain_open.toml"));
    assert!(!flag(&v, "equilibrium.unique"));
    for i in 0..3 {
        same_ratfun(&v, "equilibrium.velocity", i, "u_bar/(3*d)");
    }
    same_ratfun(&v, "equilibrium.deflections", 0, "2*u_bar/(3*k1)");
    same_ratfun(&v, "equilibrium.deflections", 1, "u_bar/(3*k2)");
    assert!(json_item(&v, "transfer.P")["value"]["infix"].is_string());
    // ū/(3d) = 3/(3·0.5) = 2 m/s at the instance.
    assert_eq!(numbers(&v, "simulation.drift_velocity"), [2.0, 2.0, 2.0]);
    assert!(flag(&v, "simulation.converged"));
    // Without the force: q1 = q2 = q3, any common value.
    let text_file = std::fs::read_to_string(fixture("chain_open.toml")).unwrap();
    let p = scratch(
        "chain_free.toml",
        &text_file.replace("forces = [{ body = \"q1\", force = \"u_bar\" }]\n", ""),
    );
    solve()
        .arg(&p)
        .assert()
        .success()
        .stdout(predicate::str::contains("q1 = q2 = q3 (any common value)"));
}

/// Issue 11, item 6: a diverging step response ends as diverged, with its time, and
/// every printed number finite.
#[test]
fn a_diverging_simulation_is_reported_as_diverged() {
    let v = json_report(&fixture("diverging.toml"));
    assert!(flag(&v, "simulation.diverged"));
    assert!(!flag(&v, "simulation.converged"));
    let t = json_item(&v, "simulation.diverged_at")["value"]
        .as_f64()
        .unwrap();
    // m s² + s − 20 = 0: s = 4, |x| passes 1e6·1.5 near t = ln(2·1.5e6·4/5)/4 ≈ 3.3 s.
    assert!((2.5..4.5).contains(&t), "{t}");
    assert!(numbers(&v, "simulation.final")
        .iter()
        .all(|x| x.is_finite()));
    all_numbers_finite(&v, "report");
}

/// Issue 11, item 8: a negative mass is refused like a zero one, naming the key; so is
/// one that the instance makes negative.
#[test]
fn a_negative_mass_is_refused() {
    let p = scratch(
        "negative_mass.toml",
        "solver = \"linear_system\"\n[system]\nbodies = [{ name = \"x\", mass = -2 }]\nsprings = [{ between = [\"x\", \"ground\"], stiffness = 5 }]\n",
    );
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("`system.bodies[0].mass`"))
        .stderr(predicate::str::contains("negative"));
    let p = scratch(
        "negative_mass_instance.toml",
        "solver = \"linear_system\"\n[symbols]\nm = \"mass\"\n[system]\nbodies = [{ name = \"x\", mass = \"m\" }]\nsprings = [{ between = [\"x\", \"ground\"], stiffness = 5 }]\n[analysis]\ninstance = { m = -1 }\n",
    );
    solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("`system.bodies[0].mass`"))
        .stderr(predicate::str::contains("at the instance"));
}

/// A chain of n masses, every mass, spring and damper symbolic, PD on the first.
fn chain(n: usize) -> String {
    let mut s = String::from("solver = \"linear_system\"\n[symbols]\n");
    for i in 1..=n {
        for x in ["m", "k", "d"] {
            s.push_str(&format!(
                "{x}{i} = {{ description = \"{x}\", positive = true }}\n"
            ));
        }
    }
    s.push_str("k_p = { description = \"gain\", positive = true }\n");
    s.push_str("k_d = { description = \"gain\", positive = true }\n[system]\nbodies = [");
    let bodies: Vec<String> = (1..=n)
        .map(|i| format!("{{ name = \"q{i}\", mass = \"m{i}\" }}"))
        .collect();
    s.push_str(&bodies.join(", "));
    s.push_str("]\nsprings = [");
    let mut springs: Vec<String> = (1..n)
        .map(|i| {
            format!(
                "{{ between = [\"q{i}\", \"q{}\"], stiffness = \"k{i}\" }}",
                i + 1
            )
        })
        .collect();
    springs.push(format!(
        "{{ between = [\"q{n}\", \"ground\"], stiffness = \"k{n}\" }}"
    ));
    s.push_str(&springs.join(", "));
    s.push_str("]\ndampers = [");
    let dampers: Vec<String> = (1..=n)
        .map(|i| format!("{{ between = [\"q{i}\", \"ground\"], damping = \"d{i}\" }}"))
        .collect();
    s.push_str(&dampers.join(", "));
    s.push_str("]\nsensors = [{ name = \"y1\", position = \"q1\" }]\n");
    s.push_str("[[control]]\nactuator = \"q1\"\nlaw = \"PD\"\nmeasurement = \"y1\"\nkp = \"k_p\"\nkd = \"k_d\"\n");
    s
}

/// Issue 11, item 12: the 6-mass chain of bench/ answers in seconds (a fraction-free
/// determinant by memoized minors; before: 13.8 s in release, minutes in a debug build).
#[test]
fn a_six_mass_chain_is_fast() {
    let out = solve()
        .args(["bench/chain6_linear.toml", "--format", "json"])
        .timeout(Duration::from_secs(60))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Json = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json_item(&v, "characteristic.degree")["value"], 12);
    assert!(flag(&v, "instance.stable"));
}

/// Issues 10 (item 14) and 11 (item 12): a symbolic stage that grows past its budget
/// ends in exit 2 naming the stage and suggesting numbers, instead of running for
/// minutes: det P(s) of a 10-mass chain, a pole placement derived from sep2021_ex3 with
/// expanded powers (94 s before), and a declared value expanded into the model.
#[test]
fn a_growing_symbolic_stage_ends_in_exit_2_naming_it() {
    let p = scratch("chain10.toml", &chain(10));
    solve()
        .arg(&p)
        .timeout(Duration::from_secs(60))
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "characteristic polynomial det P(s)",
        ))
        .stderr(predicate::str::contains("give some symbols numbers"));
    let sep = include_str!("../problems/sep2021_ex3.toml").replace(
        "poles = [\"-lambda\", \"-lambda\"]",
        "poles = [\"-(lambda + m1 + m2 + 1)^12\", \"-(lambda + m2 + m1)^12\"]",
    );
    let p = scratch("sep2021_powers.toml", &sep);
    solve()
        .arg(&p)
        .timeout(Duration::from_secs(60))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("budget"))
        .stderr(predicate::str::contains("hint:"));
    let p = scratch(
        "expanded_value.toml",
        "solver = \"linear_system\"\n[symbols]\nx = \"x\"\ny = \"y\"\nz = \"z\"\na = { description = \"a\", value = \"x + y + z + 1\" }\nm = { description = \"m\", value = \"a^60\" }\n[system]\nbodies = [{ name = \"q\", mass = \"m\" }]\nsprings = [{ between = [\"q\", \"ground\"], stiffness = 1 }]\n",
    );
    solve()
        .arg(&p)
        .timeout(Duration::from_secs(60))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("`symbols.m.value`"))
        .stderr(predicate::str::contains(
            "substitution of the declared values",
        ));
}

/// Issue 10, item 2: hostile instances never print NaN, infinity or null: an overflowing
/// state matrix is exit 2 with the entry; an instance whose numerator and denominator
/// overflow separately still gives the finite q̄; the unit-ramp error is words.
#[test]
fn hostile_instances_give_finite_answers_or_exit_2() {
    let feb = include_str!("../problems/feb2023_ex3.toml");
    let body = feb.split("[expect").next().unwrap();
    let overflow = body
        .replace("m1 = 2,", "m1 = 1e-300,")
        .replace("K = 100,", "K = 1e308,");
    solve()
        .arg(scratch("overflow.toml", &overflow))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("state matrix entry A["))
        .stderr(predicate::str::contains("NaN").not())
        .stderr(predicate::str::contains("inf").not());
    // K = 1e300: q̄ = (K (K_P1 q1d + K_P2 q2d) + …)/(K (K_P1 + K_P2) + …) is finite.
    let huge = body
        .replace("K = 100,", "K = 1e300,")
        .replace("simulate = { duration = 20 }", "");
    let p = scratch("huge_spring.toml", &huge);
    let v = json_report(p.to_str().unwrap());
    all_numbers_finite(&v, "report");
    let q = numbers(&v, "instance.q_bar");
    // K → ∞ glues the masses: q̄ → (K_P1 q1d + K_P2 q2d)/(K_P1 + K_P2) = 55/130.
    assert!((q[0] - 55.0 / 130.0).abs() < 1e-9 && (q[1] - 55.0 / 130.0).abs() < 1e-9);
    // jun2018_ex3 with k_s = 1e308 printed NaN eigenvalues.
    let jun = include_str!("../problems/jun2018_ex3.toml").replace("k_s = 1000,", "k_s = 1e308,");
    let out = solve()
        .args([
            scratch("jun2018_huge.toml", &jun).to_str().unwrap(),
            "--format",
            "json",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(matches!(out.status.code(), Some(0..=2)), "{stderr}");
    assert!(
        !stdout.contains("NaN") && !stderr.contains("NaN"),
        "{stdout}{stderr}"
    );
    if out.status.success() {
        all_numbers_finite(&serde_json::from_str(&stdout).unwrap(), "report");
    }
    solve()
        .arg("problems/jun2018_ex3.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains("e_∞ for a unit ramp = unbounded"));
}
