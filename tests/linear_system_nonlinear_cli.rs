//! `linear_system` with nonlinear springs (`potential = "..."` or `force = "..."`):
//! every forced equilibrium in the stated interval, verified by an independent residual,
//! the linearization at each, and each bad input exiting 2 naming the key.

use predicates::prelude::*;
use serde_json::Value;

mod common;
use common::solve;

const DUFFING: &str = "tests/fixtures/linear_system/duffing.toml";

fn numbers(v: &Value) -> Vec<f64> {
    match v {
        Value::Number(x) => vec![x.as_f64().unwrap()],
        Value::Array(a) => a.iter().flat_map(numbers).collect(),
        other => panic!("{other} is not numeric"),
    }
}

fn get(r: &Value, path: &str) -> Vec<f64> {
    numbers(&common::json_item(r, path)["value"])
}

fn text(r: &Value, path: &str) -> String {
    common::json_item(r, path)["value"]
        .as_str()
        .unwrap()
        .to_string()
}

/// m ẍ + b ẋ + k1 x + k3 x³ = F with k1 = −4, k3 = 1, F = 1: the three real roots of
/// x³ − 4x − 1, each with |k1 x + k3 x³ − F| ≤ 1e−9 recomputed here, K̄ = k1 + 3 k3 x²
/// to 1e−9, the outer two stable and the middle one unstable.
#[test]
fn the_double_well_has_three_equilibria_with_their_linearizations() {
    let r = common::json_report(DUFFING);
    assert_eq!(get(&r, "nonlinear_equilibria.count"), vec![3.0]);
    let mut xs = Vec::new();
    for k in 1..=3 {
        let x = get(&r, &format!("nonlinear_equilibria.q_bar_{k}"))[0];
        assert!(
            (-4.0 * x + x.powi(3) - 1.0).abs() <= 1e-9,
            "residual at {x}"
        );
        let kk = get(&r, &format!("nonlinear_equilibria.K_{k}"))[0];
        assert!((kk - (-4.0 + 3.0 * x * x)).abs() <= 1e-9, "K at {x}: {kk}");
        xs.push(x);
    }
    assert!(xs[0] < xs[1] && xs[1] < xs[2], "sorted: {xs:?}");
    assert!(text(&r, "nonlinear_equilibria.stability_1").starts_with("asymptotically stable"));
    assert!(text(&r, "nonlinear_equilibria.stability_2").starts_with("unstable"));
    assert!(text(&r, "nonlinear_equilibria.stability_3").starts_with("asymptotically stable"));
}

/// The same spring given by its force F(δ) = −k1 δ − k3 δ³ on the body: the same
/// equilibria to 1e−12.
#[test]
fn a_force_law_gives_the_same_equilibria_as_its_potential() {
    let text = std::fs::read_to_string(DUFFING).unwrap().replace(
        "potential = \"k1*delta^2/2 + k3*delta^4/4\"",
        "force = \"-k1*delta - k3*delta^3\"",
    );
    let p = common::scratch_file("linear_nonlinear", "force.toml", &text);
    let f = common::json_report(p.to_str().unwrap());
    let u = common::json_report(DUFFING);
    for k in 1..=3 {
        let path = format!("nonlinear_equilibria.q_bar_{k}");
        let (a, b) = (get(&f, &path)[0], get(&u, &path)[0]);
        assert!((a - b).abs() <= 1e-12, "{a} vs {b}");
    }
}

/// Two bodies, a linear spring to the ground and a hardening coupling spring, pulled by
/// a force on the second: the equilibrium found satisfies both balance equations to
/// 1e−9 (recomputed here), and only one exists (the energy is convex).
#[test]
fn a_two_body_chain_with_a_hardening_coupling() {
    let text = r#"solver = "linear_system"
[system]
bodies = [{ name = "x1", mass = 1 }, { name = "x2", mass = 2 }]
springs = [
  { between = ["x1", "ground"], stiffness = 3 },
  { between = ["x2", "x1"], potential = "delta^2 + delta^4" },
]
dampers = [{ between = ["x1", "ground"], damping = 1 }, { between = ["x2", "ground"], damping = 1 }]
forces = [{ body = "x2", force = 5 }]
[analysis]
equilibria = { interval = [-4, 4], samples = 40 }
"#;
    let p = common::scratch_file("linear_nonlinear", "chain.toml", text);
    let r = common::json_report(p.to_str().unwrap());
    assert_eq!(get(&r, "nonlinear_equilibria.count"), vec![1.0]);
    let q = get(&r, "nonlinear_equilibria.q_bar_1");
    let d = q[1] - q[0];
    let u1 = 2.0 * d + 4.0 * d.powi(3);
    assert!((3.0 * q[0] - u1).abs() <= 1e-9, "body 1: {q:?}");
    assert!((u1 - 5.0).abs() <= 1e-9, "body 2: {q:?}");
    assert!(text_of(&r).contains("asymptotically stable"));
}

fn text_of(r: &Value) -> String {
    common::json_item(r, "nonlinear_equilibria.stability_1")["value"].to_string()
}

fn fails_with(name: &str, text: &str, needles: &[&str]) {
    let p = common::scratch_file("linear_nonlinear", name, text);
    let mut a = solve().arg(p).assert().code(2);
    for n in needles {
        a = a.stderr(predicate::str::contains(*n));
    }
}

fn duffing_with(from: &str, to: &str) -> String {
    let t = std::fs::read_to_string(DUFFING).unwrap();
    assert!(t.contains(from), "{from}");
    t.replace(from, to)
}

#[test]
fn bad_spring_laws_exit_2_naming_the_key() {
    let law = "potential = \"k1*delta^2/2 + k3*delta^4/4\"";
    fails_with(
        "parse.toml",
        &duffing_with(law, "potential = \"k1*delta^2/2 +\""),
        &["system.springs[0].potential", "delta", "hint"],
    );
    fails_with(
        "name.toml",
        &duffing_with(law, "potential = \"k9*delta^2\""),
        &["system.springs[0].potential", "k9"],
    );
    fails_with(
        "shape.toml",
        &duffing_with(law, "potential = \"[delta; delta^2]\""),
        &["system.springs[0].potential", "2×1", "one number"],
    );
    fails_with(
        "both.toml",
        &duffing_with(law, &format!("{law}, stiffness = 3")),
        &[
            "system.springs[0]",
            "exactly one of `stiffness`, `potential` and `force`",
        ],
    );
    fails_with(
        "unused.toml",
        &duffing_with(law, "stiffness = \"k3\""),
        &["analysis.equilibria", "has none"],
    );
}

#[test]
fn a_nonlinear_spring_with_integral_action_is_refused() {
    let t = duffing_with(
        "forces = [{ body = \"x\", force = \"F\" }]",
        "forces = [{ body = \"x\", force = \"F\" }]\nsensors = [{ name = \"y\", position = \"x\" }]\n\
         [[control]]\nname = \"u\"\nactuator = \"x\"\nlaw = \"PI\"\nmeasurement = \"y\"\nkp = 1\nki = 1",
    );
    fails_with(
        "pi.toml",
        &t,
        &["system.springs[0]", "P and PD laws only", "hint"],
    );
}
