//! The `[define]` language gaps of issue 13: angle symbols inside cos/sin, `pi` outside
//! cos/sin, points with symbols, index ranges, piecewise helpers, `christoffel(k)` and a
//! symbol named like a joint variable — each against an independent computation (closed
//! forms written here, Newton–Euler's c, central differences), and bad input (exit 2,
//! the definition, the position, the shapes).

use assert_cmd::Command;
use std::time::Duration;

mod common;

fn solve() -> Command {
    let mut c = common::solve();
    c.timeout(Duration::from_secs(60));
    c
}

fn numbers(doc: &serde_json::Value, path: &str) -> Vec<f64> {
    let v = &common::json_item(doc, path)["value"];
    let flat: Vec<serde_json::Value> = match v {
        serde_json::Value::Array(a) if a.iter().all(|x| x.is_array()) => a
            .iter()
            .flat_map(|r| r.as_array().unwrap().clone())
            .collect(),
        serde_json::Value::Array(a) => a.clone(),
        x => vec![x.clone()],
    };
    flat.iter().map(|x| x.as_f64().expect("a number")).collect()
}

fn infix(doc: &serde_json::Value, path: &str) -> String {
    common::json_item(doc, path)["value"]["infix"]
        .as_str()
        .expect("an exact scalar")
        .to_string()
}

fn close(a: &[f64], b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: {a:?} vs {b:?}");
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= tol, "{what}: {a:?} vs {b:?}");
    }
}

const EXACT: &str = "tests/fixtures/define/lang_inclined.toml";
const STATE: &str = "tests/fixtures/define/lang_inclined_state.toml";

/// The state of lang_inclined_state.toml.
const A: f64 = 0.7;
const G0: f64 = 9.81;
const AL: f64 = 0.4;
const Q: [f64; 2] = [0.3, -0.5];

fn h(q1: f64, q2: f64, al: f64) -> f64 {
    A * (q1 + al).cos() + A * (q1 + q2 + al).cos()
}

#[test]
fn angle_symbols_stay_exact_and_agree_with_the_numbers() {
    let doc = common::json_report(EXACT);
    assert_eq!(
        infix(&doc, "define.h"),
        "a*cos(q1 + q2 + alpha) + a*cos(q1 + alpha)"
    );
    assert_eq!(
        infix(&doc, "define.da"),
        "-a*sin(q1 + q2 + alpha) - a*sin(q1 + alpha)"
    );
    // subs(h, alpha, pi/6) folds into exact cos/sin of the joint angles.
    assert!(!infix(&doc, "define.h6").contains("alpha"));
    let num = common::json_report(STATE);
    close(&numbers(&num, "define.h"), &[h(Q[0], Q[1], AL)], 1e-12, "h");
    close(
        &numbers(&num, "define.gt"),
        &[G0 * AL.sin(), -G0 * AL.cos()],
        1e-12,
        "g0 (sin α, −cos α)",
    );
    let e = 1e-6;
    let fd = |f: &dyn Fn(f64) -> f64| (f(e) - f(-e)) / (2.0 * e);
    let want = [
        fd(&|d| h(Q[0] + d, Q[1], AL)),
        fd(&|d| h(Q[0], Q[1] + d, AL)),
    ];
    close(
        &numbers(&num, "define.dh"),
        &want,
        1e-8,
        "grad(h) vs differences",
    );
    let want = fd(&|d| h(Q[0], Q[1], AL + d));
    close(
        &numbers(&num, "define.da"),
        &[want],
        1e-8,
        "∂h/∂α vs differences",
    );
    let want = h(Q[0], Q[1], std::f64::consts::FRAC_PI_6);
    close(&numbers(&num, "define.h6"), &[want], 1e-12, "h at α = π/6");
}

#[test]
fn pi_outside_cos_sin_is_exact() {
    let doc = common::json_report(EXACT);
    assert_eq!(infix(&doc, "define.circ"), "2*a*pi");
    assert_eq!(infix(&doc, "define.cpi"), "0");
    let num = common::json_report(STATE);
    close(
        &numbers(&num, "define.circ"),
        &[2.0 * std::f64::consts::PI * A],
        1e-12,
        "2πa",
    );
    // The shipped exercise: Δu(2) = 50π (a3, a3 − 1).
    let doc = common::json_report("problems/sep2020_ex5.toml");
    let du = &common::json_item(&doc, "define.du")["value"];
    assert_eq!(du[0]["infix"], "50*a3*pi", "{du}");
    assert_eq!(du[1]["infix"], "50*a3*pi - 50*pi", "{du}");
}

#[test]
fn christoffel_matrices_give_the_velocity_terms() {
    // q̇ᵀ C_k q̇ against c from Newton–Euler at the state (independent of the exact model).
    let num = common::json_report(STATE);
    close(
        &numbers(&num, "define.cc"),
        &numbers(&num, "define.cvec"),
        1e-12,
        "q̇ᵀC_k q̇ = c_k",
    );
    let doc = common::json_report(EXACT);
    let c1 = &common::json_item(&doc, "define.C1")["value"];
    assert_eq!(c1[0][1]["infix"], "-1/2*a^2*m2*sin(q2)", "{c1}");
}

#[test]
fn index_ranges_and_piecewise_helpers() {
    let num = common::json_report(STATE);
    close(
        &numbers(&num, "define.sel"),
        &[2.0, 3.0, 5.0, 6.0],
        0.0,
        "A(1:2, 2:3)",
    );
    close(
        &numbers(&num, "define.row"),
        &[4.0, 5.0, 6.0],
        0.0,
        "A(2, :)",
    );
    let mc = numbers(&num, "define.Mc");
    let mr = numbers(&num, "define.Mr");
    close(
        &[mc[1]],
        &[mr[1]],
        0.0,
        "M(:, 2)(2) = M(2, 1:2)(2) (symmetry)",
    );
    close(
        &numbers(&num, "define.lo"),
        &[-1.0],
        0.0,
        "min/max/sign/step",
    );
    let doc = common::json_report(EXACT);
    assert_eq!(infix(&doc, "define.lo"), "-1");
}

const ROBOT: &str = r#"solver = "evaluate"
[symbols]
d = "a distance [m]"
beta = "an angle [rad]"
[robot]
type = "planar"
gravity = [0, -9.81]
links = [
  { joint = "R", length = 1.0, mass = 2.0, com = 0.5 },
  { joint = "R", length = 0.8, mass = 1.5, com = 0.4 },
]
"#;

/// Runs the robot above with `tail` appended; requires exit 2 and returns stderr.
fn fails(name: &str, tail: &str) -> String {
    let f = common::scratch_file(
        "define_lang",
        &format!("{name}.toml"),
        &format!("{ROBOT}{tail}"),
    );
    let out = solve().arg(&f).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{name}: {err}");
    assert!(
        !err.contains("NaN") && !err.contains("panick"),
        "{name}: {err}"
    );
    err
}

#[test]
fn bad_input_names_the_definition_position_and_shapes() {
    let def = |body: &str| format!("[define]\nA = \"[1, 2, 3; 4, 5, 6]\"\n{body}\n");
    let e = fails("row_out", &def("x = \"A(3, :)\""));
    assert!(
        e.contains("`define.x`") && e.contains("first index 3 is outside 1:2") && e.contains("2×3"),
        "{e}"
    );
    let e = fails("col_range", &def("x = \"A(1, 2:4)\""));
    assert!(
        e.contains("second index 2:4 is outside 1:3") && e.contains("character 6"),
        "{e}"
    );
    let e = fails("vector_range", &def("x = \"A(1:2)\""));
    assert!(e.contains("needs a vector, not a 2×3"), "{e}");
    let e = fails("colon", &def("x = \"inv(1:2)\""));
    assert!(
        e.contains("`:` is only an index range") && e.contains("character 5"),
        "{e}"
    );
    let e = fails("minmax_shape", &def("x = \"min(A, [1, 2])\""));
    assert!(
        e.contains("min() needs two arguments of one shape") && e.contains("1×2"),
        "{e}"
    );
    // Piecewise of a symbol without a number: the reason, then the missing value.
    let e = fails("piecewise", &def("x = \"max(d, 1)\""));
    assert!(
        e.contains("max() of non-constant values is piecewise")
            && e.contains("`d` has no numeric value"),
        "{e}"
    );
    let e = fails("half_angle", &def("x = \"cos(beta/2)\""));
    assert!(
        e.contains("1/2·beta: angles need integer coefficients") && e.contains("`define.x`"),
        "{e}"
    );
    let e = fails("christoffel", &def("x = \"christoffel(3)\""));
    assert!(e.contains("whole number between 1 and 2"), "{e}");
}

#[test]
fn a_symbolic_point_evaluates() {
    let f = common::scratch_file(
        "define_lang",
        "point.toml",
        &format!("{ROBOT}[define]\ny = \"p_point(2, d)\"\n"),
    );
    let out = solve()
        .args([f.to_str().unwrap(), "--format", "json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let y = &common::json_item(&doc, "define.y")["value"];
    assert_eq!(y[0]["infix"], "cos(q1) + d*cos(q1 + q2)", "{y}");
    // At a state the point's symbol takes its probe value d = 1 (parametric numbers),
    // where it failed with "a value that is not a finite number".
    let text = format!("{ROBOT}[configuration]\nq = [0.1, 0.2]\n[define]\ny = \"p_point(2, d)\"\n");
    let f = common::scratch_file("define_lang", "point_state.toml", &text);
    let doc = common::json_report(f.to_str().unwrap());
    let want = [0.1f64.cos() + 0.3f64.cos(), 0.1f64.sin() + 0.3f64.sin()];
    close(&numbers(&doc, "define.y"), &want, 1e-12, "p_point at d = 1");
}

#[test]
fn a_symbol_named_like_a_joint_variable_is_refused_on_its_key() {
    let f = common::scratch_file(
        "define_lang",
        "qdot_symbol.toml",
        "solver = \"evaluate\"\n[symbols]\nqdot2 = \"a rate\"\n[define]\nx = \"2*qdot2\"\n",
    );
    let out = solve().arg(&f).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("symbols.qdot2") && err.contains("rename the symbol"),
        "{err}"
    );
    // With a robot the name would be read as the joint's variable: refused too.
    let text = ROBOT.replace("d = \"a distance [m]\"", "qd1 = \"a rate\"");
    let f = common::scratch_file(
        "define_lang",
        "qd_symbol.toml",
        &format!("{text}[define]\nx = \"M\"\n"),
    );
    let out = solve().arg(&f).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("symbols.qd1") && err.contains("joint variable of the robot"),
        "{err}"
    );
}
