//! `time_scaling` with symbolic data: the closed-form section `closed_form` (T_i per
//! joint from the exact model at t = 0, T_min = max_i T_i), checked against the numeric
//! solver, and its absence where no closed form of that kind holds.

use serde_json::Value;
use solve::symbolic::grammar;

mod common;

fn section<'a>(r: &'a Value, id: &str) -> Option<&'a Value> {
    r["sections"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["id"] == id)
}

fn item<'a>(s: &'a Value, key: &str) -> Option<&'a Value> {
    s["items"]
        .as_array()
        .unwrap()
        .iter()
        .find(|i| i["key"] == key)
}

/// The closed form of 23.04.19-ex6 (every datum a symbol but Δq2), evaluated at the
/// numbers of `problems/apr2023_ex6.toml`, equals that file's numeric T_min to 1e−9
/// (relative): two independent computations (exact model and formula against the grid
/// and golden-section search of the numeric solver).
#[test]
fn the_closed_form_at_the_numbers_equals_the_numeric_minimum_time() {
    let (s, num) = assert_closed_equals_numeric(
        "problems/apr2023_ex6_symbolic.toml",
        "problems/apr2023_ex6.toml",
    );
    assert!(item(&s, "T_min").is_some());
    assert!(
        section(&num, "closed_form").is_none(),
        "numbers only: no closed form"
    );
}

/// The closed form of `sym` at the numbers of [`number_of`] equals the numeric T_min
/// of `num` to 1e−9 (relative); returns the closed-form section and the numeric report.
fn assert_closed_equals_numeric(sym: &str, num: &str) -> (Value, Value) {
    let sym = common::json_report(sym);
    let s = section(&sym, "closed_form").expect("a closed form").clone();
    let closed = max_root(item(&s, "T_joint_squared").expect("T_i²"), None);
    let num = common::json_report(num);
    let t_num = common::json_item(&num, "minimum_time.T_min")["value"]
        .as_f64()
        .unwrap();
    assert!(
        (closed - t_num).abs() <= 1e-9 * t_num,
        "closed form {closed} vs numeric {t_num}"
    );
    (s, num)
}

/// The numbers of `problems/apr2023_ex6.toml` for the symbols of its symbolic twin
/// (and T, when given).
fn number_of(name: &str, t: Option<f64>) -> Option<f64> {
    let values = [
        ("m1", 10.0),
        ("m2", 5.0),
        ("dc2", 0.5),
        ("Ic2", 0.5),
        ("g0", 9.81),
        ("D1", 0.5),
        ("U1", 300.0),
        ("U2", 60.0),
    ];
    match name {
        "T" => t,
        _ => values.iter().find(|(k, _)| *k == name).map(|(_, v)| *v),
    }
}

/// max_i √(x_i) of an expression vector at the numbers of [`number_of`].
fn max_root(v: &Value, t: Option<f64>) -> f64 {
    let look = |n: &str| number_of(n, t);
    v["value"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| {
            let ast = grammar::parse(x["infix"].as_str().unwrap()).unwrap();
            ast.eval(&look).unwrap().sqrt()
        })
        .fold(0.0, f64::max)
}

const PENDULUM: &str = r#"solver = "time_scaling"
[symbols]
U = { description = "torque bound [N·m]", positive = true }
[robot]
type = "planar"
gravity = [0, -9.81]
links = [{ joint = "R", length = 1, mass = 1, com = 1, inertia = 0 }]
[trajectory]
start = ["-pi/2"]
goal = ["pi/2"]
profile = "PROFILE"
[bounds]
torque = "U"
"#;

/// A pendulum swung up from hanging: where U barely holds gravity (U = 10 > 9.81) the
/// bound binds mid-motion, so T_min exceeds the t = 0 formula and no closed form is
/// stated (a note gives both numbers).
#[test]
fn no_closed_form_where_the_bound_binds_after_the_start() {
    let p = common::scratch_file(
        "timing_closed",
        "pendulum.toml",
        &PENDULUM.replace("PROFILE", "cubic"),
    );
    let r = common::json_report(p.to_str().unwrap());
    let s = section(&r, "closed_form").expect("the section with its note");
    assert!(item(s, "T_min").is_none());
    let notes = s["notes"].to_string();
    assert!(notes.contains("binds after t = 0"), "{notes}");
}

/// A quintic starts with q″(0) = 0: the t = 0 row gives no bound, so no section.
#[test]
fn no_closed_form_for_a_shape_at_rest_in_acceleration() {
    let p = common::scratch_file(
        "timing_closed",
        "quintic.toml",
        &PENDULUM.replace("PROFILE", "quintic"),
    );
    let r = common::json_report(p.to_str().unwrap());
    assert!(section(&r, "closed_form").is_none());
}

/// With `[scaling] duration = "T"`, k = max_i √(k_i²), k_i² = T_i²/T², in closed form: at the numbers of
/// 23.04.19-ex6 and T = 0.4 s it equals the numeric scaling factor of the same file
/// with T = 0.4 (relative 1e−9).
#[test]
fn the_closed_form_scaling_factor_equals_the_numeric_one() {
    assert_scaling_agrees(
        "problems/apr2023_ex6_symbolic.toml",
        "problems/apr2023_ex6.toml",
        "scaled",
    );
}

/// The closed-form k of `sym` at T = 0.4 s equals the numeric k of `num` with
/// duration 0.4 (relative 1e−9).
fn assert_scaling_agrees(sym: &str, num: &str, tag: &str) {
    let text = std::fs::read_to_string(sym).unwrap();
    let text = text
        .replace("[expect]", "[scaling]\nduration = \"T\"\n[expect]")
        .replace(
            "[symbols]",
            "[symbols]\nT = { description = \"motion time [s]\", positive = true }",
        );
    let p = common::scratch_file("timing_closed", &format!("{tag}.toml"), &text);
    let r = common::json_report(p.to_str().unwrap());
    let k = item(section(&r, "closed_form").unwrap(), "k_joint_squared").expect("k_i²");
    let closed = max_root(k, Some(0.4));
    let num_text = std::fs::read_to_string(num)
        .unwrap()
        .replace("[expect]", "[scaling]\nduration = 0.4\n[expect]");
    let p = common::scratch_file("timing_closed", &format!("{tag}_num.toml"), &num_text);
    let num = common::json_report(p.to_str().unwrap());
    let k_num = common::json_item(&num, "scaling.k")["value"]
        .as_f64()
        .unwrap();
    assert!(
        (closed - k_num).abs() <= 1e-9 * k_num,
        "closed {closed} vs numeric {k_num}"
    );
}

const TRAPEZOID_SYM: &str = "tests/fixtures/timing/trapezoid_pr_symbolic.toml";
const TRAPEZOID_NUM: &str = "tests/fixtures/timing/trapezoid_pr.toml";

/// Bang-coast-bang with phase φ = 1/4 (σ″(0) = 1/(φ(1 − φ)) = 16/3): the closed form of
/// the symbolic fixture at the numbers of its numeric twin equals the numeric T_min
/// (grid and golden-section search) to 1e−9 relative, and its joint-1 T² is
/// |Δq1| M1/(φ(1 − φ)(U1 − g1)) evaluated independently here.
#[test]
fn the_bang_coast_bang_closed_form_equals_the_numeric_minimum_time() {
    let (s, _) = assert_closed_equals_numeric(TRAPEZOID_SYM, TRAPEZOID_NUM);
    let squares = item(&s, "T_joint_squared").expect("T_i²");
    let phi: f64 = 0.25;
    let by_hand = 0.5 * 15.0 / (phi * (1.0 - phi) * (300.0 - 15.0 * 9.81));
    let first = grammar::parse(squares["value"][0]["infix"].as_str().unwrap()).unwrap();
    let first = first.eval(&|n| number_of(n, None)).unwrap();
    assert!(
        (first - by_hand).abs() <= 1e-12 * by_hand,
        "{first} vs {by_hand}"
    );
}

/// The uniform scaling factor k of the bang-coast-bang fixture, closed form against
/// numeric at T = 0.4 s (relative 1e−9).
#[test]
fn the_bang_coast_bang_scaling_factor_equals_the_numeric_one() {
    assert_scaling_agrees(TRAPEZOID_SYM, TRAPEZOID_NUM, "trapezoid_scaled");
}

/// The pendulum swung up on a bang-coast-bang profile with U = 10: gravity grows along
/// the acceleration phase, the bound binds after t = 0, so the section holds the note
/// and no formula.
#[test]
fn no_bang_coast_bang_closed_form_where_the_bound_binds_after_the_start() {
    let text = PENDULUM.replace(
        "profile = \"PROFILE\"",
        "profile = \"trapezoidal\"\naccel_fraction = 0.25",
    );
    let p = common::scratch_file("timing_closed", "pendulum_trapezoid.toml", &text);
    let r = common::json_report(p.to_str().unwrap());
    let s = section(&r, "closed_form").expect("the section with its note");
    assert!(item(s, "T_min").is_none());
    assert!(item(s, "T_joint_squared").is_none());
    let notes = s["notes"].to_string();
    assert!(notes.contains("binds after t = 0"), "{notes}");
}
