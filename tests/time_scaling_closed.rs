//! Issue 13 (time scaling): the parametric driver's monomial verdict checked far from
//! the base point, and the velocity-bounded rest-to-rest minimum time in closed form.

use serde_json::Value;
use solve::symbolic::grammar;

mod common;

const FIXTURES: &str = "tests/fixtures/time_scaling";

fn fixture(name: &str) -> String {
    format!("{FIXTURES}/{name}")
}

fn notes(doc: &Value) -> Vec<String> {
    doc["notes"]
        .as_array()
        .expect("notes is an array")
        .iter()
        .map(|n| n.as_str().expect("a note is a string").to_string())
        .collect()
}

/// The same file with the free symbol `name` given `value`.
fn valued(file: &str, name: &str, decl: &str, value: f64) -> String {
    let text = std::fs::read_to_string(file).unwrap();
    let with = text.replace(decl, &format!("{name} = {{ value = {value} }}"));
    assert_ne!(with, text, "{decl} not in {file}");
    let p = common::scratch_file("time_scaling", &format!("{name}_{value}.toml"), &with);
    p.to_str().unwrap().to_string()
}

/// Regression (item 3): the pendulum's T_min is √(6Iπ/U) near U = 100 (the bound binds
/// at t = 0) but not where it binds mid-swing (U near 15): the driver used to report
/// 5.3174/√U. Now T_min is not a monomial, and a note gives the factor's prediction and
/// the run's number at the far point; that number is the file's T_min at the U printed
/// (relative 1e-4: the note rounds U to six digits, and T_min is steep there).
#[test]
fn a_monomial_near_one_point_only_is_not_reported_as_a_monomial() {
    let file = fixture("pendulum_free_bound.toml");
    let doc = common::json_report(&file);
    let t = common::json_item(&doc, "minimum_time.T_min");
    assert_eq!(t["factor"]["monomial"], false, "{t}");
    let n = notes(&doc);
    let note = n
        .iter()
        .find(|x| x.starts_with("`minimum_time.T_min` is not a monomial"))
        .unwrap_or_else(|| panic!("{n:?}"));
    // "... predicts P at U = X, where the run gives Y"
    let num = |after: &str, until: &str| -> f64 {
        let rest = &note[note.find(after).unwrap() + after.len()..];
        rest[..rest.find(until).unwrap_or(rest.len())]
            .trim()
            .parse()
            .unwrap()
    };
    let (p, u, y) = (
        num("predicts ", " at"),
        num(" at U = ", ","),
        num("gives ", "\n"),
    );
    assert!(
        (p - (9.0 * std::f64::consts::PI / u).sqrt()).abs() <= 1e-5 * p,
        "{note}"
    );
    assert!(y > p * 1.01, "mid-swing binding makes T_min larger: {note}");
    let at = common::json_report(&valued(
        &file,
        "U",
        "U = { description = \"torque bound [N·m]\", positive = true }",
        u,
    ));
    let t_at = common::json_item(&at, "minimum_time.T_min")["value"]
        .as_f64()
        .unwrap();
    assert!((t_at - y).abs() <= 1e-4 * y, "{t_at} vs {note}");
    // the formula of the t = 0 bound is a monomial everywhere
    let t0 = common::json_item(&doc, "minimum_time.T_start");
    assert_eq!(t0["factor"]["text"], "1/U^(1/2)", "{t0}");
}

/// An RP arm on a horizontal plane moving q1 by α on the circle q2 = R (19.09.11-ex2)
/// with the given data: Ic1, Ic2, m2, d, R, τ1, τ2, α.
fn rp_circle(x: [f64; 8]) -> String {
    let [ic1, ic2, m2, d, r, t1, t2, alpha] = x;
    format!(
        "title = \"RP arm on a circle\"\nsolver = \"time_scaling\"\n\n[robot]\ntype = \
         \"planar\"\ngravity = [0, 0]\nlinks = [\n  {{ joint = \"R\", length = 0, mass = 1, \
         com = 0, inertia = {ic1} }},\n  {{ joint = \"P\", length = 0, mass = {m2}, com = \
         {}, inertia = {ic2} }},\n]\n\n[trajectory]\nstart = [0, {r}]\ngoal = [{alpha}, \
         {r}]\nprofile = \"minimum_time\"\n\n[bounds]\ntorque = [{t1}, {t2}]\n",
        -d
    )
}

/// The official answer of 19.09.11-ex2: I0 = Ic1 + Ic2 + m2 (R − d)², A = τ1/I0,
/// V = √(τ2/(m2 (R − d))); T* = α/V + V/A if α ≥ V²/A (bang-coast-bang), else 2√(α/A).
fn official(x: [f64; 8]) -> (f64, bool) {
    let [ic1, ic2, m2, d, r, t1, t2, alpha] = x;
    let a = t1 / (ic1 + ic2 + m2 * (r - d) * (r - d));
    let v = (t2 / (m2 * (r - d))).sqrt();
    match alpha >= v * v / a {
        true => (alpha / v + v / a, true),
        false => (2.0 * (alpha / a).sqrt(), false),
    }
}

/// A deterministic stream of random data sets for [`rp_circle`]: Ic1, Ic2, m2, d, R,
/// τ1, τ2, α (R > d), drawn so that both branches occur.
fn random_circles(count: usize) -> Vec<[f64; 8]> {
    let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = |lo: f64, hi: f64| {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
    };
    (0..count)
        .map(|_| {
            let d = next(0.05, 0.3);
            [
                next(0.1, 1.0),
                next(0.05, 0.5),
                next(0.5, 5.0),
                d,
                d + next(0.1, 1.0),
                next(2.0, 20.0),
                next(1.0, 20.0),
                next(0.1, 3.0),
            ]
        })
        .collect()
}

/// The numeric T* of [`rp_circle`] at `x`, and whether it coasts.
fn numeric_circle(k: usize, x: [f64; 8]) -> (f64, bool) {
    let p = common::scratch_file(
        "time_scaling",
        &format!("rp_circle_{k}.toml"),
        &rp_circle(x),
    );
    let doc = common::json_report(p.to_str().unwrap());
    let t = common::json_item(&doc, "line.T")["value"].as_f64().unwrap();
    let coasts = doc["sections"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|s| s["items"].as_array().unwrap())
        .any(|i| i["path"] == "line.t_coast_end");
    (t, coasts)
}

/// The closed form of `problems/sep2019_ex2_symbolic.toml` (L, A, V² as expressions,
/// evaluated at random data with R = d + r) against the numeric T* of the same data
/// written as numbers, and against the official branch: relative 1e-9, both branches.
#[test]
fn the_symbolic_circle_closed_form_equals_the_numeric_minimum_time() {
    let doc = common::json_report("problems/sep2019_ex2_symbolic.toml");
    let eval = |path: &str, x: [f64; 8]| -> f64 {
        let item = common::json_item(&doc, path);
        let infix = match item["value"].as_array() {
            Some(v) => v[0]["infix"].as_str().unwrap().to_string(),
            None => item["value"]["infix"].as_str().unwrap().to_string(),
        };
        let [ic1, ic2, m2, d, r, t1, t2, alpha] = x;
        let look = |n: &str| match n {
            "Ic1" => Some(ic1),
            "Ic2" => Some(ic2),
            "m2" => Some(m2),
            "d" => Some(d),
            "r" => Some(r - d),
            "tau1" => Some(t1),
            "tau2" => Some(t2),
            "alpha" => Some(alpha),
            _ => None,
        };
        grammar::parse(&infix).unwrap().eval(&look).unwrap()
    };
    check_circles(8, 100, &|x| {
        let (l, a, v2) = (
            eval("closed_form.L", x),
            eval("closed_form.accel_max", x),
            eval("closed_form.speed_squared", x),
        );
        match l >= v2 / a {
            true => (l / v2.sqrt() + v2.sqrt() / a, true),
            false => (2.0 * (l / a).sqrt(), false),
        }
    });
}

/// At `count` random data sets (scratch files numbered from `first`): `expected(x)`
/// (T*, whether it coasts) equals the numeric T* to 1e-9 (relative) and its branch;
/// both branches occur.
fn check_circles(count: usize, first: usize, expected: &dyn Fn([f64; 8]) -> (f64, bool)) {
    let mut branches = [0, 0];
    for (k, x) in random_circles(count).into_iter().enumerate() {
        let (t, coast) = expected(x);
        branches[coast as usize] += 1;
        let (t_num, coasts) = numeric_circle(first + k, x);
        assert!(
            (t_num - t).abs() <= 1e-9 * t,
            "{x:?}: expected {t} vs numeric {t_num}"
        );
        assert_eq!(coasts, coast, "{x:?}: branch");
    }
    assert!(
        branches[0] > 0 && branches[1] > 0,
        "both branches: {branches:?}"
    );
}

/// The official answer of 19.09.11-ex2 against the numeric minimum time of the solver
/// (the centripetal term c ṡ² of joint 2 as a path-speed bound) at 12 random data sets,
/// both branches represented: relative 1e-9.
#[test]
fn the_velocity_bounded_circle_matches_the_official_closed_form() {
    check_circles(12, 0, &official);
}

/// A joint whose torque along the line has both m s̈ and c ṡ² is refused (exit 2) with
/// the joint and both coefficients named: the prismatic joint of an RP arm tilted by π/4
/// from link 1 while joint 1 turns (M21 = m2 sin(π/4)·0.5 and c2 both constant, nonzero).
#[test]
fn a_joint_with_both_inertia_and_velocity_terms_is_refused() {
    let text = rp_circle([0.5, 0.1, 2.0, 0.2, 0.7, 10.0, 8.0, 1.0]).replace(
        "{ joint = \"R\", length = 0,",
        "{ joint = \"R\", length = 0.5,",
    );
    let text = text.replace("{ joint = \"P\",", "{ joint = \"P\", angle = \"pi/4\",");
    let p = common::scratch_file("time_scaling", "rp_tilted.toml", &text);
    let out = common::solve().arg(&p).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("joint 2 needs both m s̈ and c ṡ²"), "{err}");
    assert!(err.contains("phase-plane"), "{err}");
}
