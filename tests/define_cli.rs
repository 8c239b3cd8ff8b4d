//! `[define]` through the command line: values against the numeric model and the
//! symbolic solver, `[define]` beside another solver and under `--check`, named states,
//! parametric factors, and the bad-input messages (exit 2, the definition, the place in
//! the file, the shapes; never NaN).

use assert_cmd::Command;
use nalgebra::DVector;
use solve::problem::{self, Env};
use std::time::Duration;

mod common;

fn solve() -> Command {
    let mut c = common::solve();
    c.timeout(Duration::from_secs(60));
    c
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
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

fn item(doc: &serde_json::Value, path: &str) -> Vec<f64> {
    numbers(&common::json_item(doc, path)["value"])
}

fn close(a: &[f64], b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: {a:?} vs {b:?}");
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= tol, "{what}: {a:?} vs {b:?}");
    }
}

const P3R: &str = "tests/fixtures/define/planar3r.toml";

#[test]
fn values_match_newton_euler_and_the_jacobian() {
    let doc = common::json_report(P3R);
    let p = problem::load(P3R.as_ref()).unwrap();
    let env = Env::new(&p, &|_| 1.0).unwrap();
    let model = problem::robot::build(&env, p.doc.robot.as_ref().unwrap()).unwrap();
    let q = DVector::from_vec(vec![0.3, 0.6, -0.4]);
    let qd = DVector::from_vec(vec![0.5, -0.2, 0.1]);
    let qdd = DVector::from_vec(vec![1.0, 0.5, -0.5]);
    let tau = solve::algorithms::dynamics::rnea(&model, &q, &qd, &qdd);
    close(
        &item(&doc, "define.tau"),
        tau.as_slice(),
        1e-10,
        "tau = RNEA",
    );
    let j = solve::algorithms::kinematics::jacobian(&model, &q)
        .linear
        .rows(0, 2)
        .into_owned();
    close(
        &item(&doc, "define.v"),
        (&j * &qd).as_slice(),
        1e-12,
        "v = J q̇",
    );
    // a = J q̈ + J̇ q̇ against the kinematics' J̇ q̇.
    let (jdqd, _) = solve::algorithms::kinematics::jdot_qdot(&model, &q, &qd);
    let a: Vec<f64> = (0..2).map(|i| (&j * &qdd)[i] + jdqd[i]).collect();
    close(&item(&doc, "define.a"), &a, 1e-10, "a = J q̈ + J̇ q̇");
    // Mp = (J M⁻¹ Jᵀ)⁻¹.
    let m = solve::algorithms::dynamics::mass_matrix(&model, &q);
    let mp = (&j * m.try_inverse().unwrap() * j.transpose())
        .try_inverse()
        .unwrap();
    close(
        &item(&doc, "define.Mp"),
        mp.transpose().as_slice(),
        1e-10,
        "Mp",
    );
    let e = solve::algorithms::dynamics::kinetic_energy(&model, &q, &qd)
        + solve::algorithms::dynamics::potential_energy(&model, &q);
    close(&item(&doc, "define.E"), &[e], 1e-10, "E = T + U");
}

#[test]
fn symbolic_definitions_agree_with_the_dynamic_model() {
    let doc = common::json_report("tests/fixtures/define/rrpr.toml");
    // Identities of the exact model: T = q̇ᵀ M q̇ / 2 and g = ∂U/∂q.
    assert_eq!(common::json_item(&doc, "define.K")["value"]["infix"], "0");
    let du = &common::json_item(&doc, "define.dU")["value"];
    assert!(
        du.as_array().unwrap().iter().all(|x| x["infix"] == "0"),
        "{du}"
    );
    assert_eq!(
        common::json_item(&doc, "define.m33")["value"]["infix"],
        "m3 + m4"
    );
    // M as the dynamic_model solver prints it for the same robot.
    let dm = common::json_report("problems/feb2021_ex1.toml");
    let a = &common::json_item(&doc, "define.Mx")["value"];
    let b = &common::json_item(&dm, "inertia.M")["value"];
    for i in 0..4 {
        for k in 0..4 {
            assert_eq!(a[i][k]["infix"], b[i][k]["infix"], "M[{i}][{k}]");
        }
    }
}

#[test]
fn define_beside_another_solver_and_under_check() {
    let doc = common::json_report("bench/define3r.toml");
    close(
        &item(&doc, "define.Jx"),
        &item(&doc, "tasks.J"),
        1e-12,
        "J of [define] = J of the task",
    );
    let text = std::fs::read_to_string("bench/define3r.toml").unwrap();
    let tau = item(&doc, "define.tau");
    let good = format!(
        "{text}\n[expect.define]\ntau = [{}, {}, {}]\n",
        tau[0], tau[1], tau[2]
    );
    let f = common::scratch_file("define", "check_ok.toml", &good);
    solve().args(["--check"]).arg(&f).assert().success();
    let bad = format!("{text}\n[expect.define]\ntau = [{}, 0, 0]\n", tau[0]);
    let f = common::scratch_file("define", "check_bad.toml", &bad);
    solve().args(["--check"]).arg(&f).assert().code(1);
}

#[test]
fn named_states_and_at_references() {
    let doc = common::json_report("tests/fixtures/define/states.toml");
    let (t1, t2) = (item(&doc, "define.s1.tau"), item(&doc, "define.s2.tau"));
    let d: Vec<f64> = t2.iter().zip(&t1).map(|(a, b)| a - b).collect();
    close(
        &item(&doc, "define.s2.d"),
        &d,
        1e-12,
        "d@s2 = tau@s2 - tau@s1",
    );
    close(&item(&doc, "define.s2.tt"), &[4.0], 0.0, "t at s2");
    let v = &doc["sections"][0]["items"];
    assert!(
        !v.as_array()
            .unwrap()
            .iter()
            .any(|i| i["path"] == "define.s1.d"),
        "d is only at s2"
    );
}

#[test]
fn free_symbols_give_parametric_factors() {
    let doc = common::json_report("tests/fixtures/define/parametric.toml");
    assert_eq!(
        common::json_item(&doc, "define.G")["factor"]["infix"],
        "m*l"
    );
    assert_eq!(
        common::json_item(&doc, "define.Mq")["factor"]["infix"],
        "m*l^2"
    );
}

const ROBOT: &str = r#"solver = "evaluate"
[robot]
type = "planar"
gravity = [0, -9.81]
links = [
  { joint = "R", length = 1.0, mass = 2.0, com = 0.5 },
  { joint = "R", length = 0.8, mass = 1.5, com = 0.4 },
]
[configuration]
q = [0, 0]
"#;

/// Runs the robot above with `define` appended; requires exit 2 and returns stderr.
fn fails(name: &str, define: &str) -> String {
    fails_text(name, &format!("{ROBOT}{define}"))
}

/// Runs the problem `text`; requires exit 2 and returns stderr.
fn fails_text(name: &str, text: &str) -> String {
    common::fails_with_2("define", &format!("{name}.toml"), text)
}

#[test]
fn a_joint_variable_without_a_robot_says_a_robot_is_missing() {
    // A symbol named like a joint variable in a file without [robot] (issue 13).
    let f = common::scratch_file(
        "define",
        "no_robot.toml",
        "solver = \"evaluate\"\n[symbols]\nq1 = \"an angle\"\n[define]\nx = \"sin(q1)^2\"\n",
    );
    let out = solve().arg(&f).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    // Refused on the [symbols] key, with the fix (issue 13).
    assert!(
        err.contains("symbols.q1")
            && err.contains("named like a joint variable and this file has no robot")
            && err.contains("rename the symbol"),
        "{err}"
    );
}

#[test]
fn bad_input_exits_2_naming_definition_position_and_shapes() {
    // Line 12 is the first definition (the robot above and `[define]` take 11 lines).
    let e = fails("unknown", "[define]\nx = \"M*qq\"\n");
    assert!(
        e.contains(":12:8:")
            && e.contains("`define.x`")
            && e.contains("unknown name `qq`")
            && e.contains("character 3"),
        "{e}"
    );
    let e = fails(
        "inv23",
        "[define]\nA = \"[1, 2, 3; 4, 5, 6]\"\nB = \"inv(A)\"\n",
    );
    assert!(
        e.contains("`define.B`") && e.contains("square") && e.contains("2×3"),
        "{e}"
    );
    let e = fails("mismatch", "[define]\ny = \"J*M*[1; 2; 3]\"\n");
    assert!(
        e.contains("`define.y`") && e.contains("2×2") && e.contains("3×1") && e.contains(":12:9:"),
        "{e}"
    );
    let e = fails("singular", "[define]\nz = \"inv(J)\"\n");
    assert!(e.contains("singular") && e.contains("σ_min"), "{e}");
    let e = fails("later", "[define]\na = \"b + 1\"\nb = \"2\"\n");
    assert!(
        e.contains("`define.a`") && e.contains("defined later"),
        "{e}"
    );
    let e = fails("cycle", "[define]\na = \"b\"\nb = \"a\"\n");
    assert!(e.contains("cycle"), "{e}");
    let e = fails("gradvec", "[define]\nd = \"grad(g)\"\n");
    assert!(e.contains("scalar") && e.contains("2×1"), "{e}");
    let e = fails("reuse", "[define]\nM = \"1\"\n");
    assert!(e.contains("reuses the name"), "{e}");
    let e = fails("number", "[define]\nx = 3\n");
    assert!(e.contains("expression in a string"), "{e}");
    let e = fails("nan", "[define]\nx = \"sqrt(q1 - 1)\"\n");
    assert!(e.contains("negative"), "{e}");
    let e = fails("zero", "[define]\nx = \"1/(q1 - q2)\"\n");
    assert!(
        e.contains("not defined there") && e.contains("q1 - q2"),
        "{e}"
    );
    let e = fails("state", "[[state]]\nname = \"s\"\nq = [0, 0]\n");
    assert!(e.contains("no [define]"), "{e}");
    let e = fails("atstate", "[define]\n\"x@s9\" = \"1\"\n");
    assert!(e.contains("no named states"), "{e}");
    // A symbol named like a built-in would be read as the built-in: refused.
    let text = ROBOT.replacen(
        "solver = \"evaluate\"\n",
        "solver = \"evaluate\"\n[symbols]\nM = \"a payload mass\"\n",
        1,
    );
    let f = common::scratch_file(
        "define",
        "symbol_m.toml",
        &format!("{text}[define]\nx = \"M\"\n"),
    );
    let out = solve().arg(&f).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("`symbols.M`") && err.contains("name of a built-in"),
        "{err}"
    );
}

// --- the robot's built-ins: numeric model against exact model ------------------------

use nalgebra::DMatrix;
use solve::define::robot::{Fast, LazyChain, Robot};
use solve::define::{Arg, Builtins};
use solve::solvers::evaluate::input;
use solve::symbolic::Var;
use std::collections::BTreeSet;

const PLANAR: &str = r#"
solver = "evaluate"
[robot]
type = "planar"
gravity = [0, -9.81]
links = [
  { joint = "R", length = 1.0, mass = 2.0, com = 0.5, inertia = 0.2 },
  { joint = "P", length = 0.3, mass = 1.5, com = [0.1, 0.05], inertia = 0.1, angle = "pi/3" },
  { joint = "R", length = 0.5, mass = 1.0, com = 0.25, inertia = 0.05 },
]
[configuration]
q = [0.3, 0.6, -0.4]
qdot = [0.5, -0.2, 0.1]
[define]
x = "1"
"#;

const SPATIAL: &str = r#"
solver = "evaluate"
[robot]
type = "dh"
gravity = [0, 0, -9.81]
tool = [0.1, 0, 0.05]
links = [
  { joint = "R", a = 0, alpha = "pi/2", d = 0.4, mass = 3, com = [0, -0.1, 0], inertia = [0.1, 0.2, 0.3] },
  { joint = "R", a = 0.7, alpha = 0, mass = 2, com = [-0.35, 0, 0], inertia = [0.05, 0.1, 0.1] },
  { joint = "P", a = 0, alpha = 0, mass = 1, com = [0, 0, -0.1] },
]
[configuration]
q = [0.4, -0.7, 0.2]
qdot = [0.3, 0.5, -0.2]
[define]
x = "1"
"#;

/// Every built-in from the numeric model (Newton–Euler, CRBA, kinematics) against
/// the exact model evaluated at the same state.
fn numeric_model_matches_exact(text: &str) {
    let problem = problem::parse_str("t.toml", text).unwrap();
    let env = Env::new(&problem, &|_| 1.0).unwrap();
    let model = crate::problem::robot::build(&env, problem.doc.robot.as_ref().unwrap()).unwrap();
    let chain = input::chain(&problem).unwrap().unwrap();
    let s = input::shape(&problem).unwrap();
    let lazy = LazyChain::ready(s.clone(), chain);
    let c = problem.doc.configuration.as_ref().unwrap();
    let v = input::state_values(
        &env,
        s.n,
        &c.q,
        c.qdot.as_ref(),
        None,
        None,
        "configuration",
    )
    .unwrap();
    let get = |f: fn(u16) -> Var| DVector::from_fn(s.n, |i, _| v[&f(i as u16 + 1)]);
    let fast = Fast {
        model: &model,
        q: get(Var::q),
        qd: get(Var::qd),
        qdd: get(Var::qdd),
    };
    let with = Robot::new(Some(&lazy), Some(fast), BTreeSet::new(), v.clone(), false);
    let without = Robot::new(Some(&lazy), None, BTreeSet::new(), v, false);
    let arg = |x: &[f64]| Arg {
        numeric: Some(DMatrix::from_column_slice(x.len(), 1, x)),
        exact: None,
    };
    let point = if s.planar {
        vec![0.2, -0.1]
    } else {
        vec![0.1, 0.2, -0.3]
    };
    for name in s.names() {
        let args = if name.ends_with("_point") {
            vec![arg(&[2.0]), arg(&point)]
        } else if name == "christoffel" {
            vec![arg(&[2.0])]
        } else {
            Vec::new()
        };
        let a = with.numeric(&name, &args, &[], 0).unwrap().value;
        let b = without.numeric(&name, &args, &[], 0).unwrap().value;
        assert_eq!(a.shape(), b.shape(), "{name}");
        let d = (&a - &b).abs().max();
        assert!(d < 1e-12, "{name}: numeric {a} vs exact {b}");
    }
}

#[test]
fn numeric_built_ins_match_the_exact_model_planar() {
    numeric_model_matches_exact(PLANAR);
}

#[test]
fn numeric_built_ins_match_the_exact_model_spatial() {
    numeric_model_matches_exact(SPATIAL);
}

/// Fuzz reproducer (seed 1): a link of length 1e-300 makes every exact coefficient
/// thousands of bits long; the rational-function stages of the exact evaluation ran for
/// minutes because their budget counted terms, not coefficient length. Now the budget
/// weighs each product by the coefficients' words and stops the stage (exit 2).
#[test]
fn long_exact_coefficients_exhaust_the_budget_instead_of_hanging() {
    let out = solve()
        .arg("tests/fixtures/define/long_coefficients.toml")
        .timeout(Duration::from_secs(60))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("exceeds its budget"), "{err}");
    assert!(err.contains("define.reduced_inertia"), "{err}");
}

// --- Issue 13, the language gaps: angle symbols inside cos/sin, `pi` outside cos/sin,
// points with symbols, index ranges, piecewise helpers, `christoffel(k)` and symbols
// named like joint variables, each against an independent computation (closed forms
// written here, Newton–Euler's c, central differences), and their bad input.

fn infix(doc: &serde_json::Value, path: &str) -> String {
    common::json_item(doc, path)["value"]["infix"]
        .as_str()
        .expect("an exact scalar")
        .to_string()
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
    close(&item(&num, "define.h"), &[h(Q[0], Q[1], AL)], 1e-12, "h");
    close(
        &item(&num, "define.gt"),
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
        &item(&num, "define.dh"),
        &want,
        1e-8,
        "grad(h) vs differences",
    );
    let want = fd(&|d| h(Q[0], Q[1], AL + d));
    close(
        &item(&num, "define.da"),
        &[want],
        1e-8,
        "∂h/∂α vs differences",
    );
    let want = h(Q[0], Q[1], std::f64::consts::FRAC_PI_6);
    close(&item(&num, "define.h6"), &[want], 1e-12, "h at α = π/6");
}

#[test]
fn pi_outside_cos_sin_is_exact() {
    let doc = common::json_report(EXACT);
    assert_eq!(infix(&doc, "define.circ"), "2*a*pi");
    assert_eq!(infix(&doc, "define.cpi"), "0");
    let num = common::json_report(STATE);
    close(
        &item(&num, "define.circ"),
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
        &item(&num, "define.cc"),
        &item(&num, "define.cvec"),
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
        &item(&num, "define.sel"),
        &[2.0, 3.0, 5.0, 6.0],
        0.0,
        "A(1:2, 2:3)",
    );
    close(&item(&num, "define.row"), &[4.0, 5.0, 6.0], 0.0, "A(2, :)");
    let mc = item(&num, "define.Mc");
    let mr = item(&num, "define.Mr");
    close(
        &[mc[1]],
        &[mr[1]],
        0.0,
        "M(:, 2)(2) = M(2, 1:2)(2) (symmetry)",
    );
    close(&item(&num, "define.lo"), &[-1.0], 0.0, "min/max/sign/step");
    let doc = common::json_report(EXACT);
    assert_eq!(infix(&doc, "define.lo"), "-1");
}

const LANG_ROBOT: &str = r#"solver = "evaluate"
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
fn fails_lang(name: &str, tail: &str) -> String {
    fails_text(name, &format!("{LANG_ROBOT}{tail}"))
}

#[test]
fn bad_input_names_the_definition_position_and_shapes() {
    // (case, definition, what the message must say)
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "row_out",
            "A(3, :)",
            &["`define.x`", "first index 3 is outside 1:2", "2×3"],
        ),
        (
            "col_range",
            "A(1, 2:4)",
            &["second index 2:4 is outside 1:3", "character 6"],
        ),
        ("vector_range", "A(1:2)", &["needs a vector, not a 2×3"]),
        (
            "colon",
            "inv(1:2)",
            &["`:` is only an index range", "character 5"],
        ),
        (
            "minmax_shape",
            "min(A, [1, 2])",
            &["min() needs two arguments of one shape", "1×2"],
        ),
        // Piecewise of a symbol without a number: the reason, then the missing value.
        (
            "piecewise",
            "max(d, 1)",
            &[
                "max() of non-constant values is piecewise",
                "`d` has no numeric value",
            ],
        ),
        (
            "half_angle",
            "cos(beta/2)",
            &["1/2·beta: angles need integer coefficients", "`define.x`"],
        ),
        (
            "christoffel",
            "christoffel(3)",
            &["whole number between 1 and 2"],
        ),
    ];
    for (name, text, needles) in cases {
        let tail = format!("[define]\nA = \"[1, 2, 3; 4, 5, 6]\"\nx = \"{text}\"\n");
        let e = fails_lang(name, &tail);
        assert!(needles.iter().all(|n| e.contains(n)), "{name}: {e}");
    }
}

#[test]
fn a_symbolic_point_evaluates() {
    let f = common::scratch_file(
        "define",
        "point.toml",
        &format!("{LANG_ROBOT}[define]\ny = \"p_point(2, d)\"\n"),
    );
    let doc = common::json_report(f.to_str().unwrap());
    let y = &common::json_item(&doc, "define.y")["value"];
    assert_eq!(y[0]["infix"], "cos(q1) + d*cos(q1 + q2)", "{y}");
    // At a state the point's symbol takes its probe value d = 1 (parametric numbers),
    // where it failed with "a value that is not a finite number".
    let text =
        format!("{LANG_ROBOT}[configuration]\nq = [0.1, 0.2]\n[define]\ny = \"p_point(2, d)\"\n");
    let f = common::scratch_file("define", "point_state.toml", &text);
    let doc = common::json_report(f.to_str().unwrap());
    let want = [0.1f64.cos() + 0.3f64.cos(), 0.1f64.sin() + 0.3f64.sin()];
    close(&item(&doc, "define.y"), &want, 1e-12, "p_point at d = 1");
}

#[test]
fn a_symbol_named_like_a_joint_variable_is_refused_on_its_key() {
    let err = fails_text(
        "qdot_symbol",
        "solver = \"evaluate\"\n[symbols]\nqdot2 = \"a rate\"\n[define]\nx = \"2*qdot2\"\n",
    );
    assert!(
        err.contains("symbols.qdot2") && err.contains("rename the symbol"),
        "{err}"
    );
    // With a robot the name would be read as the joint's variable: refused too.
    let text = LANG_ROBOT.replace("d = \"a distance [m]\"", "qd1 = \"a rate\"");
    let err = fails_text("qd_symbol", &format!("{text}[define]\nx = \"M\"\n"));
    assert!(
        err.contains("symbols.qd1") && err.contains("joint variable of the robot"),
        "{err}"
    );
}
