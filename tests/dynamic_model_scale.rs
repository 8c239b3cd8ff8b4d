//! The dynamic model at spatial scale (issue 14): 6R and 7R arms with data-sheet
//! parameters, their equilibria, and the messages of models too large to derive.

use nalgebra::DVector;
use solve::algorithms::dynamics::{gravity, mass_matrix, velocity_terms};
use solve::algorithms::lagrange;
use solve::algorithms::lagrange::derive;
use solve::problem::robot::exact::sym_chain;
use solve::problem::{parse_str, robot, Env};
use solve::report::{Cell, Report, Value};
use solve::symbolic::{compile_set, Budget, Expr, Var};
use std::collections::BTreeMap;

mod dynamic_model_support;
use dynamic_model_support::Rng;

/// The report of a problem file (solved by the library, as the binary does).
fn report_of(path: &str) -> Report {
    let text = std::fs::read_to_string(path).unwrap();
    let problem = parse_str(path, &text).unwrap_or_else(|e| panic!("{e}"));
    solve::solvers::solve(&problem).unwrap_or_else(|e| panic!("{e:#}"))
}

fn item<'a>(r: &'a Report, section: &str, key: &str) -> &'a Value {
    r.sections
        .iter()
        .find(|s| s.id == section)
        .and_then(|s| s.items.iter().find(|i| i.key == key))
        .map(|i| &i.value)
        .unwrap_or_else(|| panic!("no {section}.{key}"))
}

/// Regression: g of the Puma 560 does not depend on q1 and q6, and the multistart
/// sampled those two free angles with 14 880 "equilibria" (1.7 s, 15 000 lines). The
/// joints absent from g are now free in every equilibrium, reported once.
#[test]
fn joints_absent_from_g_are_free_not_sampled() {
    let r = report_of("tests/fixtures/dynamic_model/puma560_data_sheet.toml");
    let Value::Int(count) = *item(&r, "equilibria", "count") else {
        panic!("count is not an integer");
    };
    assert!((1..=64).contains(&count), "{count} equilibria");
    assert_eq!(item(&r, "equilibria", "continuum"), &Value::Bool(true));
    let table = r
        .sections
        .iter()
        .find(|s| s.id == "equilibria")
        .and_then(|s| s.tables.iter().find(|t| t.id == "solutions"))
        .expect("a table of solutions");
    for row in &table.rows {
        assert_eq!(row[1], Cell::Text("any".into()), "q1 is free: {row:?}");
        assert_eq!(row[6], Cell::Text("any".into()), "q6 is free: {row:?}");
        for cell in &row[2..6] {
            assert!(matches!(cell, Cell::Num(x) if x.is_finite()), "{row:?}");
        }
    }
    let Value::Scalar(res) = *item(&r, "equilibria", "residual") else {
        panic!("no residual");
    };
    assert!(res < 1e-12, "residual {res}");
}

/// Relative tolerance of the symbolic–numeric comparison.
const TOL: f64 = 1e-12;

/// M, c and g of `path` (derived as the solver does) against the numeric Newton–Euler
/// and composite-rigid-body model of the same `[robot]` at 5 random states, with the
/// symbols at `values`; returns whether the derivation went floating.
fn agrees_with_the_numeric_model(path: &str, values: &BTreeMap<String, f64>) -> bool {
    let text = std::fs::read_to_string(path).unwrap();
    text_agrees_with_the_numeric_model(path, &text, values)
}

/// [`agrees_with_the_numeric_model`] for a problem file's text.
fn text_agrees_with_the_numeric_model(
    path: &str,
    text: &str,
    values: &BTreeMap<String, f64>,
) -> bool {
    let problem = parse_str(path, text).unwrap();
    let r = problem.doc.robot.as_ref().unwrap();
    let mut chain = sym_chain(&problem, r).unwrap();
    let (model, floating) = derive(&mut chain).unwrap();
    let env = Env::new(&problem, &|s| values[s]).unwrap();
    let numeric = robot::build(&env, r).unwrap();
    let n = model.n;
    let mut vars: Vec<Var> = values.keys().map(|s| Var::param(s)).collect();
    vars.extend((1..=n as u16).map(Var::q));
    vars.extend((1..=n as u16).map(Var::qd));
    let set = |es: &[Expr]| compile_set(es, &vars).unwrap();
    let (m, c, g) = (set(&model.m.concat()), set(&model.c), set(&model.g));
    let mut rng = Rng(0x5eed_0014_0000_0001);
    for _ in 0..5 {
        let q: Vec<f64> = (0..n).map(|_| rng.range(-3.0, 3.0)).collect();
        let qd: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
        let x: Vec<f64> = values.values().chain(&q).chain(&qd).copied().collect();
        let (qv, qdv) = (DVector::from_vec(q), DVector::from_vec(qd));
        let mn = mass_matrix(&numeric, &qv);
        let mn: Vec<f64> = (0..n * n).map(|k| mn[(k / n, k % n)]).collect();
        close("M", &m.eval(&x), &mn);
        close(
            "c",
            &c.eval(&x),
            velocity_terms(&numeric, &qv, &qdv).as_slice(),
        );
        close("g", &g.eval(&x), gravity(&numeric, &qv).as_slice());
    }
    floating
}

fn close(what: &str, sym: &[f64], num: &[f64]) {
    let scale = num.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    for (k, (a, b)) in sym.iter().zip(num).enumerate() {
        assert!((a - b).abs() <= TOL * scale, "{what}[{k}]: {a} vs {b}");
    }
}

/// The benchmark arms of issue 14 agree with the numeric model to 1e-12: the Puma 560
/// with its data sheet (exact), with 17-digit decimals (floating point) and with its 60
/// inertial parameters symbolic (at random values).
#[test]
fn the_benchmark_arms_agree_with_the_numeric_model() {
    let none = BTreeMap::new();
    assert!(!agrees_with_the_numeric_model(
        "bench/puma560_model.toml",
        &none
    ));
    assert!(agrees_with_the_numeric_model(
        "bench/puma560_17digits.toml",
        &none
    ));
    let text = std::fs::read_to_string("bench/puma560_symbolic.toml").unwrap();
    let problem = parse_str("puma", &text).unwrap();
    let mut rng = Rng(0x0bad_5eed_0014_0002);
    let values: BTreeMap<String, f64> = problem
        .symbols
        .iter()
        .map(|s| {
            let x = match s.name.as_bytes()[0] {
                b'm' => rng.range(0.5, 20.0),
                b'c' => rng.range(-0.3, 0.3),
                _ if s.name.as_bytes()[1] == s.name.as_bytes()[2] => rng.range(0.3, 0.5), // Ixx
                _ => rng.range(-0.01, 0.01),
            };
            (s.name.clone(), x)
        })
        .collect();
    agrees_with_the_numeric_model("bench/puma560_symbolic.toml", &values);
}

/// Regression (issue 14, bad input): a derivation past its budget said only which stage
/// ran out; the message now also says how far it got.
#[test]
fn the_budget_message_says_how_far_the_derivation_got() {
    let text = std::fs::read_to_string("bench/planar6r.toml").unwrap();
    let problem = parse_str("planar6r.toml", &text).unwrap();
    let chain = sym_chain(&problem, problem.doc.robot.as_ref().unwrap()).unwrap();
    let budget = Budget::new("Lagrangian derivation", 20_000);
    let e = lagrange::lagrange(&chain, &budget).unwrap_err();
    assert!(e.message.contains("Lagrangian derivation stage"), "{e}");
    assert!(e.message.contains("; it got to "), "{e}");
    assert!(
        e.message.contains("the Christoffel symbols of M(q) ("),
        "{e}"
    );
}

/// Issue 14: the 7R modified-DH arm with full numeric inertia tensors (6-digit data,
/// floating point) is derived within the solvers' allowance and agrees with the numeric
/// model to 1e-12. Release builds only: the debug build derives it in about 20 s.
#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "about 20 s in a debug build; run with --release"
)]
fn the_franka_7r_is_derived_and_agrees_with_the_numeric_model() {
    let none = BTreeMap::new();
    assert!(agrees_with_the_numeric_model(
        "bench/franka7r_model.toml",
        &none
    ));
}

/// A random standard-DH arm of `n` revolute joints: twists from the course's set and
/// generic decimals, lengths, masses, centres of mass and full inertia tensors as
/// 6-digit decimals (the data of a data sheet).
fn random_dh_arm(n: usize, rng: &mut Rng) -> String {
    let mut links = Vec::new();
    for _ in 0..n {
        let alpha = match rng.below(4) {
            0 => "0".to_string(),
            1 => "pi/2".to_string(),
            2 => "-pi/2".to_string(),
            _ => format!("{:.6}", rng.range(-3.0, 3.0)),
        };
        let (ixx, iyy, izz) = (
            rng.range(0.01, 0.1),
            rng.range(0.01, 0.1),
            rng.range(0.01, 0.1),
        );
        let (ixy, ixz, iyz) = (
            rng.range(-0.003, 0.003),
            rng.range(-0.003, 0.003),
            rng.range(-0.003, 0.003),
        );
        links.push(format!(
            "  {{ joint = \"R\", a = {:.6}, alpha = \"{alpha}\", d = {:.6}, mass = {:.6}, \
             com = [{:.6}, {:.6}, {:.6}], inertia = [[{ixx:.6}, {ixy:.6}, {ixz:.6}], \
             [{ixy:.6}, {iyy:.6}, {iyz:.6}], [{ixz:.6}, {iyz:.6}, {izz:.6}]] }},",
            rng.range(-0.5, 0.5),
            rng.range(-0.4, 0.4),
            rng.range(0.5, 5.0),
            rng.range(-0.1, 0.1),
            rng.range(-0.1, 0.1),
            rng.range(-0.1, 0.1),
        ));
    }
    format!(
        "title = \"random DH arm\"\nsolver = \"dynamic_model\"\n[robot]\ntype = \"dh\"\n\
         gravity = [0, 0, -9.81]\nlinks = [\n{}\n]\n",
        links.join("\n")
    )
}

/// Issue 14: random 5R and 6R DH arms (generic decimals, full inertia tensors) are
/// derived within the allowance and agree with the numeric model to 1e-12; in a release
/// build also two 7R arms.
#[test]
fn random_dh_arms_agree_with_the_numeric_model() {
    let mut rng = Rng(0x5eed_0014_0007_0001);
    let sizes: &[usize] = if cfg!(debug_assertions) {
        &[5]
    } else {
        &[5, 6, 6, 7, 7]
    };
    for &n in sizes {
        let text = random_dh_arm(n, &mut rng);
        text_agrees_with_the_numeric_model(&format!("random {n}R"), &text, &BTreeMap::new());
    }
}
