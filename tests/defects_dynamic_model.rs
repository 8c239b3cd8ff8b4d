//! Regression tests of the `dynamic_model` defects of issues 10 and 11 (hostile input,
//! constant angles with irrational cosines, lumped payloads, budgets). Each test failed
//! before its fix.
//!
//! The parametrization counts are checked against an independent computation: the
//! numeric rank of the stacked regressor of the numeric Newton–Euler model
//! (`solve::algorithms::dynamics`), τ(x_a; s_b) − τ(x_a; 0) over random states x_a (rows) and random
//! values s_b of the dynamic parameters (columns, 0 = every dynamic parameter zero):
//! τ = Σ_j φ_j(x) Σ_k C_jk μ_k(s) + rest(x), so this matrix is Φ C [μ(s_b)] and its rank
//! is rank C, the minimal number of coefficients.

use nalgebra::{DMatrix, DVector};
use predicates::prelude::*;
use solve::algorithms::dynamics::{gravity, mass_matrix, rnea};
use solve::problem::{parse_str, robot, Env};
use solve::report::{Report, Value};
use std::collections::BTreeMap;
use std::time::Duration;

mod common;

mod dynamic_model_support;
use dynamic_model_support::Rng;

/// Singular values below this fraction of the largest count as zero.
const RANK_TOL: f64 = 1e-9;

/// The report of a problem text (solved by the library, as the binary does).
fn report(text: &str) -> Report {
    let problem = parse_str("robot.toml", text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    solve::solvers::solve(&problem).unwrap_or_else(|e| panic!("{e:#}\n{text}"))
}

fn int_item(r: &Report, path: &str) -> usize {
    let (sec, key) = path.split_once('.').unwrap();
    let item = r
        .sections
        .iter()
        .find(|s| s.id == sec)
        .and_then(|s| s.items.iter().find(|i| i.key == key))
        .unwrap_or_else(|| panic!("no {path}"));
    match item.value {
        Value::Int(n) => n as usize,
        ref v => panic!("{path} = {v:?}"),
    }
}

/// Whether the parametrization kept the known symbols in Y (minimal over Q only).
fn over_q(r: &Report) -> bool {
    r.sections
        .iter()
        .filter(|s| s.id == "parametrization")
        .flat_map(|s| &s.notes)
        .any(|n| n.contains("minimal over the rationals"))
}

/// A robot: the problem text, its dynamic symbols and its known symbols with values.
struct Robot {
    text: String,
    dynamic: Vec<String>,
    known: BTreeMap<String, f64>,
}

/// The numeric ranks of the stacked regressors of M q̈, g and τ.
fn numeric_ranks(robot: &Robot, rng: &mut Rng, vary_known: bool) -> [usize; 3] {
    let problem = parse_str("robot.toml", &robot.text).unwrap();
    let r = problem.doc.robot.as_ref().unwrap();
    let states = 14;
    let samples = 24 * robot.dynamic.len().max(1) / 4 + 20;
    let dynamic: Vec<Vec<f64>> = (0..samples)
        .map(|_| robot.dynamic.iter().map(|_| rng.range(0.5, 1.5)).collect())
        .collect();
    let mut rows: [Vec<Vec<f64>>; 3] = Default::default();
    for _ in 0..states {
        let known: BTreeMap<String, f64> = robot
            .known
            .iter()
            .map(|(k, v)| (k.clone(), if vary_known { rng.range(0.5, 1.5) } else { *v }))
            .collect();
        let build = |s: Option<&[f64]>| {
            let value = |name: &str| match robot.dynamic.iter().position(|d| d == name) {
                Some(i) => s.map_or(0.0, |s| s[i]),
                None => known[name],
            };
            robot::build(&Env::new(&problem, &value).unwrap(), r).unwrap()
        };
        let zero = build(None);
        let n = zero.dof();
        let q = DVector::from_fn(n, |_, _| rng.range(-3.0, 3.0));
        let qd = DVector::from_fn(n, |_, _| rng.range(-2.0, 2.0));
        let qdd = DVector::from_fn(n, |_, _| rng.range(-2.0, 2.0));
        let terms = |m: &solve::model::RobotModel| {
            [
                mass_matrix(m, &q) * &qdd,
                gravity(m, &q),
                rnea(m, &q, &qd, &qdd),
            ]
        };
        let base = terms(&zero);
        let cols: Vec<[DVector<f64>; 3]> = dynamic
            .iter()
            .map(|s| {
                let t = terms(&build(Some(s)));
                [&t[0] - &base[0], &t[1] - &base[1], &t[2] - &base[2]]
            })
            .collect();
        for (w, rows) in rows.iter_mut().enumerate() {
            for i in 0..n {
                rows.push(cols.iter().map(|c| c[w][i]).collect());
            }
        }
    }
    rows.map(|m| rank(&m))
}

fn rank(rows: &[Vec<f64>]) -> usize {
    let a = DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j]);
    let sv = a.singular_values();
    let top = sv.max();
    if top == 0.0 {
        return 0;
    }
    sv.iter().filter(|s| **s > RANK_TOL * top).count()
}

/// Compares the solver's counts p_M, p_g, p with the numeric ranks.
fn assert_minimal(robot: &Robot, rng: &mut Rng) {
    let r = report(&robot.text);
    let counts = [
        int_item(&r, "parametrization.p_M"),
        int_item(&r, "parametrization.p_g"),
        int_item(&r, "parametrization.p"),
    ];
    let ranks = numeric_ranks(robot, rng, over_q(&r));
    assert_eq!(
        counts, ranks,
        "counts (M q̈, g, τ) vs numeric ranks\n{}",
        robot.text
    );
}

/// Constant angles with irrational cosines, decimal angles and exact ones.
const ANGLES: &[&str] = &[
    "\"pi/12\"",
    "\"pi/6\"",
    "\"pi/4\"",
    "\"pi/3\"",
    "\"-5*pi/6\"",
    "0.3",
    "-1.7",
    "\"pi/2\"",
    "0",
];

/// A parameter: a fresh dynamic symbol, or a number.
fn param(rng: &mut Rng, name: String, dynamic: &mut Vec<String>, number: f64) -> String {
    if rng.next() < 0.75 {
        dynamic.push(name.clone());
        format!("\"{name}\"")
    } else {
        format!("{number}")
    }
}

/// A geometric value: a known symbol (with a value), or a number.
fn geometric(rng: &mut Rng, name: String, known: &mut BTreeMap<String, f64>) -> String {
    if rng.next() < 0.5 {
        known.insert(name.clone(), rng.range(0.5, 1.5));
        format!("\"{name}\"")
    } else {
        format!("{}", (rng.range(0.2, 1.2) * 10.0).round() / 10.0)
    }
}

fn random_robot(rng: &mut Rng, dh: bool, n: usize) -> Robot {
    let (mut dynamic, mut known) = (Vec::new(), BTreeMap::new());
    let mut links = Vec::new();
    for i in 1..=n {
        let joint = if rng.next() < 0.7 { "R" } else { "P" };
        let mass = param(rng, format!("m{i}"), &mut dynamic, 1.5);
        let angle = ANGLES[rng.below(ANGLES.len())];
        if dh {
            let a = geometric(rng, format!("a{i}"), &mut known);
            let theta = ANGLES[rng.below(ANGLES.len())];
            let com: Vec<String> = ["x", "y", "z"]
                .iter()
                .map(|c| param(rng, format!("r{c}{i}"), &mut dynamic, 0.2))
                .collect();
            let inertia: Vec<String> = ["x", "y", "z"]
                .iter()
                .map(|c| param(rng, format!("I{c}{i}"), &mut dynamic, 0.1))
                .collect();
            links.push(format!(
                "  {{ joint = \"{joint}\", a = {a}, alpha = {angle}, theta = {theta}, mass = {mass}, com = [{}], inertia = [{}] }},",
                com.join(", "),
                inertia.join(", ")
            ));
        } else {
            let length = geometric(rng, format!("l{i}"), &mut known);
            let along = param(rng, format!("d{i}"), &mut dynamic, 0.3);
            let across = param(rng, format!("e{i}"), &mut dynamic, 0.1);
            let inertia = param(rng, format!("I{i}"), &mut dynamic, 0.1);
            links.push(format!(
                "  {{ joint = \"{joint}\", length = {length}, angle = {angle}, mass = {mass}, com = [{along}, {across}], inertia = {inertia} }},"
            ));
        }
    }
    known.insert("g0".into(), 9.81);
    let gravity = match (dh, rng.below(2)) {
        (true, 0) => "[0, \"-g0\", 0]",
        (true, _) => "[\"g0\", 0, \"-g0\"]",
        (false, 0) => "[0, \"-g0\"]",
        (false, _) => "[\"g0\", 0]",
    };
    let mut symbols: Vec<&String> = dynamic.iter().chain(known.keys()).collect();
    symbols.sort();
    let text = format!(
        "solver = \"dynamic_model\"\n[symbols]\n{}[robot]\ntype = \"{}\"\ngravity = {gravity}\nlinks = [\n{}\n]\n[dynamic_model]\nknown = [{}]\nequilibria = false\nchristoffel = false\n",
        symbols
            .iter()
            .map(|s| format!("{s} = \"a parameter\"\n"))
            .collect::<String>(),
        if dh { "dh" } else { "planar" },
        links.join("\n"),
        known
            .keys()
            .map(|k| format!("\"{k}\""))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Robot {
        text,
        dynamic,
        known,
    }
}

/// Issue 10, item 13: constant angles with irrational cosines (π/12, π/6, π/4, π/3,
/// 5π/6) or plain numbers panicked ("over Q every λ is a rational") or gave more
/// coefficients than needed; the counts of M q̈, g and τ equal the numeric rank of the
/// stacked regressor.
#[test]
fn parametrization_counts_equal_the_numeric_rank_with_irrational_and_decimal_angles() {
    let mut rng = Rng(0x5851_f42d_4c95_7f2d);
    for k in 0..16 {
        let robot = random_robot(&mut rng, k % 2 == 0, 2 + k % 2);
        assert_minimal(&robot, &mut rng);
    }
}

/// Robots on which the parametrization panicked (issue 10, item 13).
#[test]
fn robots_that_panicked_are_parametrized_minimally() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for name in [
        "irrational_angles_dh_rpr",
        "irrational_angles_dh_rrp",
        "irrational_angles_planar_rpr",
        "decimal_angles_dh_rr",
    ] {
        let path = format!("tests/fixtures/dynamic_model/{name}.toml");
        let text = std::fs::read_to_string(&path).unwrap();
        let problem = parse_str(&path, &text).unwrap();
        let known: BTreeMap<String, f64> = ["a1", "a2", "a3", "d1", "d2", "d3", "l2", "l3", "g0"]
            .iter()
            .filter(|s| problem.symbols.iter().any(|d| d.name == **s))
            .map(|s| (s.to_string(), rng.range(0.5, 1.5)))
            .collect();
        let dynamic = problem
            .symbols
            .iter()
            .map(|s| s.name.clone())
            .filter(|s| !known.contains_key(s))
            .collect();
        let robot = Robot {
            text,
            dynamic,
            known,
        };
        assert_minimal(&robot, &mut rng);
    }
}

/// Issue 10, item 5: A cos φ + B sin φ with a constant ratio A/B (a prismatic joint at
/// π/4) is solved exactly instead of "no closed form".
#[test]
fn equilibria_of_a_joint_at_pi_over_4_are_exact() {
    common::solve()
        .arg("tests/fixtures/dynamic_model/rp_prismatic_at_pi_4.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains(
            "triangular elimination (complete)",
        ))
        .stdout(predicate::str::contains("number of equilibria = 2"))
        .stdout(predicate::str::contains("-pi/4, 3*pi/4"))
        .stdout(predicate::str::contains("no closed form").not());
}

/// A planar 3-link chain of three copies of `link` (symbols L, m, a, b, c, d, g0).
fn chain3(link: &str) -> String {
    format!(
        "solver = \"dynamic_model\"\n[symbols]\nL = \"length [m]\"\nm = \"mass [kg]\"\n\
         a = \"a\"\nb = \"b\"\nc = \"c\"\nd = \"d\"\ng0 = \"gravity [m/s^2]\"\n\
         [robot]\ntype = \"planar\"\ngravity = [0, \"-g0\"]\nlinks = [\n  {link},\n  {link},\n  {link},\n]\n"
    )
}

/// Issue 11, item 12: `L^1000` in a 3-link model took 26.5 s (the known symbols'
/// test values were raised to the power by repeated multiplication, term by term).
#[test]
fn huge_exponents_of_known_symbols_stay_fast() {
    let text = chain3(
        "{ joint = \"R\", length = \"L^1000\", mass = \"m\", com = \"L^1000/2\", inertia = \"m*L^1000\" }",
    );
    let p = common::scratch_file("defects_dynamic_model", "l1000.toml", &text);
    common::solve()
        .arg(&p)
        .timeout(Duration::from_secs(20))
        .assert()
        .success()
        .stdout(predicate::str::contains("number of coefficients of τ"));
}

/// Issue 11, item 12: a long product chain of sums was expanded without a cap.
#[test]
fn long_product_chains_are_refused_with_exit_2() {
    let chain = vec!["(a + b + c + d)"; 30].join("*");
    let text = chain3(&format!(
        "{{ joint = \"R\", length = \"L\", mass = \"{chain}\", com = \"L/2\" }}"
    ));
    let p = common::scratch_file("defects_dynamic_model", "chain.toml", &text);
    common::solve()
        .arg(&p)
        .timeout(Duration::from_secs(20))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("robot.links[0].mass"))
        .stderr(predicate::str::contains("expands to"));
}

/// Issue 10, item 14 / issue 11, item 12: link data of hundreds of terms make the
/// model grow past its budget: exit 2 naming the stage, with a hint, before the large
/// product is computed (it ran for minutes).
#[test]
fn a_model_past_its_budget_ends_in_exit_2_naming_the_stage() {
    // Long coefficients weigh more: the product m c² is charged before it is computed.
    let text = chain3(
        "{ joint = \"R\", length = \"L\", mass = \"(a + b + c + d + m)^6\", com = \"(a + b + c + d + L)^6 * 10^300\", inertia = \"m\" }",
    );
    let p = common::scratch_file("defects_dynamic_model", "budget.toml", &text);
    common::solve()
        .arg(&p)
        .timeout(Duration::from_secs(20))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("stage needs more than its budget"))
        .stderr(predicate::str::contains("hint: give some symbols numbers"));
    // The derivation itself spends from its own budget.
    use solve::algorithms::lagrange;
    use solve::problem::robot::exact::sym_chain;
    let text = std::fs::read_to_string("problems/feb2021_ex1.toml").unwrap();
    let problem = parse_str("feb2021_ex1.toml", &text).unwrap();
    let chain = sym_chain(&problem, problem.doc.robot.as_ref().unwrap()).unwrap();
    let small = solve::symbolic::Budget::new("Lagrangian derivation", 500);
    let e = lagrange::lagrange(&chain, &small).unwrap_err();
    assert!(e.message.contains("Lagrangian derivation stage"), "{e}");
}

/// The symbolic M, c, g at random states against the numeric model built from the same
/// `[robot]` with the symbol values (1e-12 relative).
fn symbolic_equals_numeric(text: &str, values: &BTreeMap<String, f64>, rng: &mut Rng) {
    use solve::algorithms::lagrange;
    use solve::problem::robot::exact::sym_chain;
    use solve::symbolic::{compile, Budget, Var};
    let problem = parse_str("payload.toml", text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    let r = problem.doc.robot.as_ref().unwrap();
    let chain = sym_chain(&problem, r).unwrap_or_else(|e| panic!("{e:#}\n{text}"));
    let budget = Budget::new("test", lagrange::BUDGET);
    let model = lagrange::lagrange(&chain, &budget).unwrap();
    let numeric = robot::build(&Env::new(&problem, &|s| values[s]).unwrap(), r).unwrap();
    let n = model.n;
    let mut vars: Vec<Var> = values.keys().map(|s| Var::param(s)).collect();
    vars.extend((1..=n as u16).map(Var::q));
    vars.extend((1..=n as u16).map(Var::qd));
    let eval = |e: &solve::symbolic::Expr, x: &[f64]| compile(e, &vars).unwrap().eval(x);
    for _ in 0..3 {
        let q = DVector::from_fn(n, |_, _| rng.range(-3.0, 3.0));
        let qd = DVector::from_fn(n, |_, _| rng.range(-2.0, 2.0));
        let x: Vec<f64> = values
            .values()
            .chain(q.iter())
            .chain(qd.iter())
            .copied()
            .collect();
        let m = mass_matrix(&numeric, &q);
        let c = solve::algorithms::dynamics::velocity_terms(&numeric, &q, &qd);
        let g = gravity(&numeric, &q);
        let scale = m.abs().max().max(g.abs().max()).max(1.0);
        let close = |what: &str, a: f64, b: f64| {
            assert!((a - b).abs() <= 1e-12 * scale, "{what}: {a} vs {b}\n{text}");
        };
        for i in 0..n {
            for j in 0..n {
                close("M", eval(&model.m[i][j], &x), m[(i, j)]);
            }
            close("c", eval(&model.c[i], &x), c[i]);
            close("g", eval(&model.g[i], &x), g[i]);
        }
    }
}

/// Issue 10, item 6: `payload = { mass, at, inertia }` lumps a point or rigid payload
/// exactly: the symbolic model (first moments and inertias about the frame origins
/// added) equals the numeric one (masses, COM and Steiner-shifted inertias lumped) on
/// planar and DH robots with symbolic and numeric payloads.
#[test]
fn payloads_are_lumped_exactly_numeric_and_symbolic() {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let values: BTreeMap<String, f64> = [
        ("l", 0.9),
        ("m", 2.5),
        ("mp", 1.3),
        ("Ip", 0.07),
        ("px", 0.2),
        ("py", -0.1),
        ("pz", 0.15),
        ("g0", 9.81),
    ]
    .iter()
    .map(|(k, v)| (k.to_string(), *v))
    .collect();
    let symbols: String = values
        .keys()
        .map(|k| format!("{k} = \"a parameter\"\n"))
        .collect();
    let planar = format!(
        "solver = \"dynamic_model\"\n[symbols]\n{symbols}[robot]\ntype = \"planar\"\ngravity = [0, \"-g0\"]\nlinks = [\n\
         {{ joint = \"R\", length = \"l\", mass = \"m\", com = \"l/2\", inertia = \"m*l^2/12\", payload = {{ mass = \"mp\", at = \"l\" }} }},\n\
         {{ joint = \"P\", length = 0.5, angle = \"pi/3\", mass = 1.5, com = [0.1, 0.05], inertia = 0.02, payload = {{ mass = \"mp\", at = [\"px\", \"py\"], inertia = \"Ip\" }} }},\n\
         {{ joint = \"R\", length = \"l\", mass = \"m\", com = [\"l/2\", 0], payload = {{ mass = 0.4, at = 0.3, inertia = 0.01 }} }},\n]\n"
    );
    symbolic_equals_numeric(&planar, &values, &mut rng);
    let dh = format!(
        "solver = \"dynamic_model\"\n[symbols]\n{symbols}[robot]\ntype = \"dh\"\ngravity = [0, \"-g0\", 0]\nlinks = [\n\
         {{ joint = \"R\", a = \"l\", alpha = \"pi/2\", mass = \"m\", com = [\"-l/2\", 0, 0], inertia = [0.1, 0.2, 0.3], payload = {{ mass = \"mp\", at = [\"px\", \"py\", \"pz\"], inertia = [\"Ip\", \"Ip\", 0.05] }} }},\n\
         {{ joint = \"R\", a = 0.7, alpha = \"-pi/6\", mass = 1.1, com = [0.1, 0.2, 0], inertia = [[0.3, 0.01, 0], [0.01, 0.2, 0], [0, 0, 0.1]], payload = {{ mass = 0.8, at = [0.7, 0, 0.1], inertia = [[0.02, 0.001, 0], [0.001, 0.03, 0], [0, 0, 0.01]] }} }},\n\
         {{ joint = \"P\", a = 0, alpha = 0, mass = \"m\", com = [0, 0, \"px\"], payload = {{ mass = \"mp\", at = [0, 0, \"l\"] }} }},\n]\n"
    );
    symbolic_equals_numeric(&dh, &values, &mut rng);
}

/// A pendulum with a point payload at its tip, by hand: M = I + m l²/4 + mp l² + Ip,
/// g = g0 (m l/2 + mp l) c1 (the payload is exactly a second body).
#[test]
fn a_pendulum_with_a_tip_payload_has_the_textbook_model() {
    let text = "solver = \"dynamic_model\"\n[symbols]\nl = \"length\"\nm = \"mass\"\nmp = \"payload\"\nIp = \"payload inertia\"\ng0 = \"g\"\n\
                [robot]\ntype = \"planar\"\ngravity = [0, \"-g0\"]\nlinks = [\n\
                { joint = \"R\", length = \"l\", mass = \"m\", com = \"l/2\", inertia = \"m*l^2/12\", payload = { mass = \"mp\", at = \"l\", inertia = \"Ip\" } },\n]\n";
    let p = common::scratch_file("defects_dynamic_model", "pendulum_payload.toml", text);
    let doc = common::json_report(p.to_str().unwrap());
    let m = &common::json_item(&doc, "inertia.M")["value"][0][0]["text"];
    assert_eq!(m, "Ip + l^2 m/3 + l^2 mp");
    let g = &common::json_item(&doc, "gravity.g")["value"][0]["text"];
    assert_eq!(g, "g0 l (m + 2 mp) c1/2");
}

/// Issue 10, item 6: a rational centre of mass is accepted when mass × com and the
/// inertia about the frame origin are polynomials (here the first moment h and the
/// origin inertia J are the parameters); otherwise the message names the quantity and
/// suggests the payload key (it suggested "write it with + - * / ^").
#[test]
fn rational_centres_of_mass_are_accepted_where_the_model_stays_polynomial() {
    let head = "solver = \"dynamic_model\"\n[symbols]\nl = \"length\"\nm = \"mass\"\nmp = \"payload\"\nh = \"first moment\"\nJ = \"inertia about the joint\"\ng0 = \"g\"\n\
                [robot]\ntype = \"planar\"\ngravity = [0, \"-g0\"]\n";
    let ok = format!(
        "{head}links = [{{ joint = \"R\", length = \"l\", mass = \"m\", com = \"h/m\", inertia = \"J - h^2/m\" }}]\n"
    );
    let p = common::scratch_file("defects_dynamic_model", "by_first_moment.toml", &ok);
    let doc = common::json_report(p.to_str().unwrap());
    assert_eq!(
        common::json_item(&doc, "inertia.M")["value"][0][0]["text"],
        "J"
    );
    assert_eq!(
        common::json_item(&doc, "gravity.g")["value"][0]["text"],
        "g0 h c1"
    );
    let lumped = format!(
        "{head}links = [{{ joint = \"R\", length = \"l\", mass = \"m + mp\", com = \"(m*l/2 + mp*l)/(m + mp)\" }}]\n"
    );
    let p = common::scratch_file("defects_dynamic_model", "lumped_com.toml", &lumped);
    common::solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("robot.links[0].inertia"))
        .stderr(predicate::str::contains(
            "inertia about the link frame's origin",
        ))
        .stderr(predicate::str::contains("payload = { mass"));
    let bad_moment = format!(
        "{head}links = [{{ joint = \"R\", length = \"l\", mass = \"m\", com = \"l/(m + mp)\" }}]\n"
    );
    let p = common::scratch_file("defects_dynamic_model", "bad_moment.toml", &bad_moment);
    common::solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("robot.links[0].com"))
        .stderr(predicate::str::contains("first moment"));
}

/// Bad payloads are refused with the key named.
#[test]
fn bad_payloads_are_refused_naming_the_key() {
    for (payload, key) in [
        ("{ mass = -1, at = 0.5 }", "robot.links[0].payload.mass"),
        ("{ mass = 1, at = [1, 2, 3] }", "robot.links[0].payload.at"),
        (
            "{ mass = 1, at = 0.5, inertia = [1, 2, 3] }",
            "robot.links[0].payload.inertia",
        ),
        ("{ mass = 1 }", "payload"),
        ("{ mass = 1, at = 0.5, colour = 2 }", "colour"),
    ] {
        let text = format!(
            "solver = \"dynamic_model\"\n[robot]\ntype = \"planar\"\ngravity = [0, -9.81]\nlinks = [{{ joint = \"R\", length = 1, mass = 1, com = 0.5, payload = {payload} }}]\n"
        );
        let p = common::scratch_file("defects_dynamic_model", "bad_payload.toml", &text);
        common::solve()
            .arg(&p)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(key));
    }
}

/// Every number of a JSON report is finite and no number is `null`.
fn assert_finite_json(v: &serde_json::Value, path: &str) {
    match v {
        serde_json::Value::Null => {
            assert!(
                path.ends_with("factor") || path.ends_with("unit"),
                "null at {path}"
            )
        }
        serde_json::Value::Number(n) => assert!(n.as_f64().is_some_and(f64::is_finite), "{path}"),
        serde_json::Value::String(s) => {
            for bad in ["NaN", "inf", "nan"] {
                let hit = s.split(|c: char| !c.is_alphanumeric()).any(|w| w == bad);
                assert!(!hit, "{bad} in {path}: {s}");
            }
        }
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, x)| assert_finite_json(x, &format!("{path}[{i}]"))),
        serde_json::Value::Object(o) => o
            .iter()
            .for_each(|(k, x)| assert_finite_json(x, &format!("{path}.{k}"))),
        serde_json::Value::Bool(_) => {}
    }
}

/// `problems/<name>.toml` with every symbol given the value `value`, [expect] dropped.
fn with_values(name: &str, value: &str) -> String {
    let text = std::fs::read_to_string(format!("problems/{name}.toml")).unwrap();
    let text = text.split("\n[expect").next().unwrap();
    let mut section = "";
    let mut out = String::new();
    for line in text.lines() {
        if line.starts_with('[') {
            section = line;
        }
        let name = line.split(" = ").next().unwrap_or("");
        let symbol = section == "[symbols]"
            && !name.is_empty()
            && name.chars().all(|c| c.is_alphanumeric() || c == '_')
            && line.contains(" = ");
        if symbol {
            out.push_str(&format!(
                "{name} = {{ description = \"d\", value = {value} }}\n"
            ));
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

/// Issue 10, item 2: with every parameter at 1e308 the numeric equilibria overflowed,
/// every coefficient of g was dropped as small against an infinite scale, and the
/// report said "every configuration is an equilibrium" (exit 0). Now: exit 2 naming the
/// cause; parameters of uniform but extreme size (1e-300 everywhere in a 4R arm whose
/// g is homogeneous) still solve, and no output holds a non-finite number or a null.
#[test]
fn extreme_parameter_values_never_give_wrong_or_non_finite_equilibria() {
    let p = common::scratch_file(
        "defects_dynamic_model",
        "huge_values.toml",
        &with_values("feb2021_ex1_numeric", "1e308"),
    );
    common::solve()
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "cannot be computed in double precision",
        ))
        .stderr(predicate::str::contains("rescale the units"));
    for (name, value) in [
        ("apr2016_ex2", "1e-300"),
        ("feb2021_ex1_numeric", "100000"),
        ("jun2017_ex3", "1e-300"),
        ("sep2016_ex1", "-1"),
        ("mar2018_ex1", "0"),
    ] {
        let p = common::scratch_file(
            "defects_dynamic_model",
            &format!("{name}_{value}.toml"),
            &with_values(name, value),
        );
        let out = common::solve()
            .args([p.to_str().unwrap(), "--format", "json"])
            .output()
            .unwrap();
        assert!(out.status.code().is_some_and(|c| c <= 2), "{name} {value}");
        let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_finite_json(&doc, name);
        if out.status.success() {
            let text = String::from_utf8_lossy(&out.stdout).to_string();
            assert!(!text.contains("every configuration is an equilibrium") || value == "0");
        }
    }
}

/// Issue 10 item 4: friction with free symbols is decided under the declared signs, never
/// at the probe value 1 (`f - 2` was refused as "got -1", a number the user never wrote).
#[test]
fn friction_with_symbols_is_checked_under_the_declared_signs() {
    let file = |friction: &str| {
        format!(
            "solver = \"dynamic_model\"\n[symbols]\nm = \"mass\"\nf = \"friction\"\n\
             [robot]\ntype = \"planar\"\ngravity = [0, -9.81]\n\
             links = [{{ joint = \"R\", length = 1, mass = \"m\", com = 0.5 }}]\n\
             [dynamic_model]\nfriction = [\"{friction}\"]\n"
        )
    };
    let dir = common::scratch_dir("defects_dm_friction");
    let ok = dir.join("ok.toml");
    std::fs::write(&ok, file("f - 2")).unwrap();
    common::solve().arg(&ok).assert().code(0);
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, file("-f^2 - 1")).unwrap();
    common::solve()
        .arg(&bad)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("dynamic_model.friction[0]"))
        .stderr(predicate::str::contains("for every value of f"));
}
