//! The minimal linear parametrization against the numeric rank of the stacked
//! regressor (issue 14, item 1).
//!
//! Random planar and DH robots (R and P joints, standard and modified DH, constant
//! angles with irrational cosines such as π/12, π/4 or 5π/6, decimal angles such as 0.3
//! or −1.7, every value a fresh symbol or a number): for M q̈, g and τ = M q̈ + c + g,
//! the number of coefficients of `parametrize` must equal the rank of the numeric
//! regressor W stacked over 50 random states. W has one column per monomial of the
//! dynamic parameters (masses, centres of mass, inertias) and is built directly from
//! the model, independently of the parametrization:
//! e_i = Σ_μ W_iμ(q, q̇, q̈, known) μ + rest_i, with the known symbols (lengths, offsets, gravity) at a random point. The
//! rank is the minimal number of coefficients over the reals (the entries of W are
//! distinct functions of the state), so equality is minimality and spanning. Y a + rest
//! must also equal the entries at the states (1e-9 relative).
//!
//! When some λ of a combination is a rational function of the known symbols, the
//! parametrization rewrites the chosen basis in reduced echelon form over Q(known)
//! (polynomial entries), so every parametrization here is minimal over R(known)
//! (`over_known`, asserted for every robot: the over-Q fallback, which keeps the known
//! symbols in Y, is never used). Before that step, 34 of 663 parametrizations of 221
//! such robots fell back, 8 of them 1 or 2 coefficients above the rank over R(known)
//! (`a_rational_multiplier_is_still_minimal_over_the_reals`); on the 201 robots here,
//! 24 need the reduced basis.

use nalgebra::DMatrix;
use solve::algorithms::lagrange::derive;
use solve::algorithms::parametrization::{self as linear, Parametrization, Split};
use solve::problem::parse_str;
use solve::problem::robot::exact::sym_chain;
use solve::symbolic::{compile, Budget, Expr, Harmonic, Monomial, Var};
use std::collections::BTreeMap;

mod dynamic_model_support;
use dynamic_model_support::Rng;

/// Random states per robot.
const STATES: usize = 50;

/// Singular values below this fraction of the largest (columns scaled to unit norm)
/// count as zero.
const RANK_TOL: f64 = 1e-9;

/// Relative tolerance of the check Y a + rest = entries at the states.
const FIT_TOL: f64 = 1e-9;

/// Constant angles: exact with rational, irrational (π/12, π/6, π/4, 5π/6) and
/// transcendental (decimals) cosines.
const ANGLES: &[&str] = &[
    "0",
    "\"pi/2\"",
    "\"-pi/2\"",
    "\"pi\"",
    "\"pi/12\"",
    "\"pi/6\"",
    "\"pi/4\"",
    "\"pi/3\"",
    "\"5*pi/6\"",
    "\"-5*pi/6\"",
    "0.3",
    "-1.7",
    "0.4",
];

/// A robot: its problem text, the values of its symbols and which symbols are known
/// (geometry and gravity: the solver's default).
struct Robot {
    text: String,
    values: BTreeMap<String, f64>,
    known: Vec<String>,
}

impl Robot {
    fn new() -> Self {
        Robot {
            text: String::new(),
            values: BTreeMap::new(),
            known: Vec::new(),
        }
    }

    /// A fresh symbol (with a random value) or a 3-decimal number, as TOML.
    fn value(&mut self, rng: &mut Rng, name: String, lo: f64, hi: f64, known: bool) -> String {
        let x = (rng.range(lo, hi) * 1000.0).round() / 1000.0;
        if rng.coin() {
            if known {
                self.known.push(name.clone());
            }
            self.values.insert(name.clone(), x);
            format!("\"{name}\"")
        } else {
            format!("{x}")
        }
    }

    fn symbols_table(&self) -> String {
        let mut s = String::from("[symbols]\n");
        for k in self.values.keys() {
            s.push_str(&format!("{k} = \"a parameter\"\n"));
        }
        s
    }
}

fn joint(rng: &mut Rng) -> &'static str {
    if rng.next() < 0.7 {
        "R"
    } else {
        "P"
    }
}

fn random_planar(rng: &mut Rng, n: usize) -> Robot {
    let mut r = Robot::new();
    let mut links = Vec::new();
    for i in 1..=n {
        let joint = joint(rng);
        let length = r.value(rng, format!("l{i}"), 0.3, 1.5, true);
        let mass = r.value(rng, format!("m{i}"), 0.5, 5.0, false);
        let along = r.value(rng, format!("d{i}"), -0.5, 0.8, false);
        let across = r.value(rng, format!("e{i}"), -0.2, 0.2, false);
        let inertia = r.value(rng, format!("I{i}"), 0.01, 0.5, false);
        let angle = rng.pick(ANGLES);
        links.push(format!(
            "  {{ joint = \"{joint}\", length = {length}, angle = {angle}, mass = {mass}, com = [{along}, {across}], inertia = {inertia} }},"
        ));
    }
    let g = r.value(rng, "g0".into(), 5.0, 10.0, true);
    let gravity = if rng.coin() {
        format!("[0, \"-1*{}\"]", g.trim_matches('"'))
    } else {
        format!("[\"{}\", 0]", g.trim_matches('"'))
    };
    r.text = format!(
        "solver = \"dynamic_model\"\n{}\n[robot]\ntype = \"planar\"\ngravity = {gravity}\nlinks = [\n{}\n]\n",
        r.symbols_table(),
        links.join("\n")
    );
    r
}

/// The constant angles of DH arms: decimal (generic) angles only on arms of at most 2
/// joints, where their exact fractions stay small enough for the debug build of CI.
fn dh_angles(n: usize) -> &'static [&'static str] {
    if n <= 2 {
        ANGLES
    } else {
        &ANGLES[..ANGLES.len() - 3]
    }
}

fn dh_link(r: &mut Robot, rng: &mut Rng, i: usize, n: usize) -> String {
    let joint = joint(rng);
    let a = r.value(rng, format!("a{i}"), 0.0, 1.0, true);
    let d = r.value(rng, format!("d{i}"), -0.5, 0.5, true);
    let alpha = rng.pick(dh_angles(n));
    let theta = rng.pick(dh_angles(n));
    let mass = r.value(rng, format!("m{i}"), 0.5, 5.0, false);
    let axes = ["x", "y", "z"];
    let c: Vec<String> = (0..3)
        .map(|k| r.value(rng, format!("c{i}{}", axes[k]), -0.3, 0.3, false))
        .collect();
    let inertia: Vec<String> = (0..3)
        .map(|k| r.value(rng, format!("J{i}{}", axes[k]), 0.05, 0.5, false))
        .collect();
    format!(
        "  {{ joint = \"{joint}\", a = {a}, alpha = {alpha}, d = {d}, theta = {theta}, mass = {mass}, com = [{}], inertia = [{}] }},",
        c.join(", "),
        inertia.join(", ")
    )
}

fn random_dh(rng: &mut Rng, n: usize) -> Robot {
    let mut r = Robot::new();
    let links: Vec<String> = (1..=n).map(|i| dh_link(&mut r, rng, i, n)).collect();
    let convention = if rng.coin() { "standard" } else { "modified" };
    let gravity = match rng.below(3) {
        0 => "[0, 0, -9.81]".to_string(),
        1 => {
            r.values.insert("g0".into(), 9.81);
            r.known.push("g0".into());
            "[0, \"-g0\", 0]".to_string()
        }
        _ => "[1.2, -0.4, -9.7]".to_string(),
    };
    r.text = format!(
        "solver = \"dynamic_model\"\n{}\n[robot]\ntype = \"dh\"\nconvention = \"{convention}\"\ngravity = {gravity}\nlinks = [\n{}\n]\n",
        r.symbols_table(),
        links.join("\n")
    );
    r
}

/// The columns of the regressor of `entries` over the monomials μ of the dynamic
/// parameters: `entries_i = Σ_μ W_iμ μ + (terms free of them)`.
fn regressor(entries: &[Expr], is_dynamic: &dyn Fn(Var) -> bool) -> Vec<Vec<Expr>> {
    let mut cols: BTreeMap<Monomial, Vec<Expr>> = BTreeMap::new();
    for (i, e) in entries.iter().enumerate() {
        for (outer, inner) in e.split(is_dynamic) {
            for ((m, _), c) in inner.terms() {
                if m.is_one() {
                    continue;
                }
                let col = cols
                    .entry(m.clone())
                    .or_insert_with(|| vec![Expr::zero(); entries.len()]);
                col[i] += &outer * &Expr::term(c.clone(), Monomial::one(), Harmonic::One);
            }
        }
    }
    cols.into_values().collect()
}

/// Numeric rank of a matrix after scaling its columns to unit norm.
fn rank(mut w: DMatrix<f64>) -> usize {
    for mut col in w.column_iter_mut() {
        let n = col.norm();
        if n > 0.0 {
            col /= n;
        }
    }
    let sv = w.singular_values();
    let top = sv.max();
    sv.iter().filter(|s| **s > RANK_TOL * top).count()
}

/// One random state: every symbol (known at `known_at`, dynamic at fresh values), q, q̇,
/// q̈, in the order of `vars`.
fn state(rng: &mut Rng, robot: &Robot, n: usize, known_at: &BTreeMap<String, f64>) -> Vec<f64> {
    let mut x: Vec<f64> = robot
        .values
        .keys()
        .map(|k| {
            known_at
                .get(k)
                .copied()
                .unwrap_or_else(|| rng.range(0.2, 2.0))
        })
        .collect();
    x.extend((0..3 * n).map(|_| rng.range(-2.0, 2.0)));
    x
}

/// Checks one parametrization: count = numeric rank of the stacked regressor, and
/// Y a + rest = entries at the states.
fn check(
    what: &str,
    entries: &[Expr],
    p: &Parametrization,
    robot: &Robot,
    n: usize,
    rng: &mut Rng,
) {
    let known: Vec<Var> = robot.known.iter().map(|k| Var::param(k)).collect();
    let is_dynamic = |v: Var| v.is_param() && !known.contains(&v);
    let mut vars: Vec<Var> = robot.values.keys().map(|k| Var::param(k)).collect();
    for f in [Var::q, Var::qd, Var::qdd] {
        vars.extend((1..=n as u16).map(f));
    }
    let comp = |e: &Expr| compile(e, &vars).expect("every variable listed");
    let cols: Vec<Vec<_>> = regressor(entries, &is_dynamic)
        .iter()
        .map(|c| c.iter().map(comp).collect())
        .collect();
    let ys: Vec<Vec<_>> = p.y.iter().map(|r| r.iter().map(comp).collect()).collect();
    let a: Vec<_> = p.coefficients.iter().map(comp).collect();
    let rest: Vec<_> = p.rest.iter().map(comp).collect();
    let e: Vec<_> = entries.iter().map(comp).collect();
    // Minimal over R(known): the known symbols at one random point. Minimal over Q
    // (the fallback that keeps the known symbols in Y): they vary with the state.
    let known_at: BTreeMap<String, f64> = if p.over_known {
        robot
            .known
            .iter()
            .map(|k| (k.clone(), rng.range(0.3, 1.7)))
            .collect()
    } else {
        BTreeMap::new()
    };
    let mut w = DMatrix::zeros(STATES * n, cols.len());
    for s in 0..STATES {
        let x = state(rng, robot, n, &known_at);
        for i in 0..n {
            for (k, col) in cols.iter().enumerate() {
                w[(s * n + i, k)] = col[i].eval(&x);
            }
            let fit: f64 = rest[i].eval(&x)
                + (0..a.len())
                    .map(|k| ys[i][k].eval(&x) * a[k].eval(&x))
                    .sum::<f64>();
            let want = e[i].eval(&x);
            let scale = 1.0 + want.abs();
            assert!(
                (fit - want).abs() <= FIT_TOL * scale,
                "{what}: Y a + rest = {fit}, entry {i} = {want}\n{}",
                robot.text
            );
        }
    }
    let r = if cols.is_empty() { 0 } else { rank(w) };
    assert_eq!(
        p.coefficients.len(),
        r,
        "{what}: {} coefficients, numeric rank {r}\n{}",
        p.coefficients.len(),
        robot.text
    );
}

/// Derives the model of `robot` and checks the parametrizations of M q̈, g and τ
/// (each minimal over R(known): the over-Q fallback is never needed); their counts.
fn check_robot(robot: &Robot, rng: &mut Rng) -> Vec<usize> {
    let problem =
        parse_str("random.toml", &robot.text).unwrap_or_else(|e| panic!("{e}\n{}", robot.text));
    let r = problem.doc.robot.as_ref().unwrap();
    let mut chain = sym_chain(&problem, r).unwrap_or_else(|e| panic!("{e}\n{}", robot.text));
    let (model, _floating) = derive(&mut chain).unwrap_or_else(|e| panic!("{e}\n{}", robot.text));
    let known: Vec<Var> = robot.known.iter().map(|k| Var::param(k)).collect();
    let is_dynamic = |v: Var| v.is_param() && !known.contains(&v);
    let split = Split {
        is_dynamic: &is_dynamic,
        known: &known,
    };
    let budget = Budget::new("linear parametrization", linear::BUDGET);
    let mut counts = Vec::new();
    for (what, entries) in [
        ("M q̈", model.m_qdd()),
        ("g", model.g.clone()),
        ("τ", model.tau()),
    ] {
        let p = linear::parametrize(&entries, &split, &budget)
            .unwrap_or_else(|e| panic!("{what}: {e}\n{}", robot.text));
        assert!(p.verified, "{what}: not verified\n{}", robot.text);
        assert!(p.over_known, "{what}: the over-Q fallback\n{}", robot.text);
        check(what, &entries, &p, robot, model.n, rng);
        counts.push(p.coefficients.len());
    }
    counts
}

/// The reproducer of issue 14: a 2R DH arm with α₂ = −5π/6 and gravity along y
/// (the solver panicked with "over Q every λ is a rational").
#[test]
fn a_2r_arm_with_alpha_minus_5pi_6_is_parametrized_minimally() {
    let mut r = Robot::new();
    for (k, v) in [
        ("m1", 1.3),
        ("m2", 0.8),
        ("a1", 0.7),
        ("a2", 0.5),
        ("c2", 0.1),
        ("e2", -0.2),
        ("I2", 0.1),
        ("J2", 0.2),
        ("K2", 0.3),
        ("g0", 9.81),
    ] {
        r.values.insert(k.into(), v);
    }
    r.known = vec!["a1".into(), "a2".into(), "g0".into()];
    r.text = format!(
        "solver = \"dynamic_model\"\n{}\n[robot]\ntype = \"dh\"\ngravity = [0, \"-g0\", 0]\nlinks = [\n  {{ joint = \"R\", a = \"a1\", alpha = 0, mass = \"m1\", com = [0, 0, 0] }},\n  {{ joint = \"R\", a = \"a2\", alpha = \"-5*pi/6\", mass = \"m2\", com = [\"c2\", \"e2\", 0], inertia = [\"I2\", \"J2\", \"K2\"] }},\n]\n",
        r.symbols_table()
    );
    check_robot(&r, &mut Rng(0x1234_5678_9abc_def1));
}

/// 100 planar robots of 1 to 5 joints.
#[test]
fn random_planar_parametrizations_are_minimal() {
    let mut rng = Rng(0x51f1_5eed_0bad_cafe);
    for k in 0..100 {
        let n = 1 + k % 5;
        let robot = random_planar(&mut rng, n);
        check_robot(&robot, &mut rng);
    }
}

/// 100 DH robots of 1 to 4 joints (standard and modified).
#[test]
fn random_dh_parametrizations_are_minimal() {
    let mut rng = Rng(0x0dd_ba11_c0ff_ee00);
    for k in 0..100 {
        let n = 1 + k % 4;
        let robot = random_dh(&mut rng, n);
        check_robot(&robot, &mut rng);
    }
}

/// The gap of issue 14, item 3 (ignored until the reduced basis): a 2R modified-DH arm
/// with θ = 0.3 and symbolic a1, d2 whose M q̈ needs a λ rational in d2 with the greedy
/// basis; the over-Q fallback reported 7 coefficients (a1, d2 in Y) where 6 suffice
/// over R(a1, d2). Now minimal over R(known) for M q̈, g and τ (count = numeric rank).
#[test]
fn a_rational_multiplier_is_still_minimal_over_the_reals() {
    let text = "solver = \"dynamic_model\"\n[symbols]\nJ1y = \"p\"\nJ1z = \"p\"\na1 = \"p\"\nc1z = \"p\"\nc2x = \"p\"\nc2y = \"p\"\nd2 = \"p\"\ng0 = \"p\"\nm1 = \"p\"\nm2 = \"p\"\n[robot]\ntype = \"dh\"\nconvention = \"modified\"\ngravity = [0, \"-g0\", 0]\nlinks = [\n  { joint = \"R\", a = \"a1\", alpha = \"5*pi/6\", d = 0.112, theta = 0.3, mass = \"m1\", com = [0.201, -0.046, \"c1z\"], inertia = [0.138, \"J1y\", \"J1z\"] },\n  { joint = \"R\", a = 0.306, alpha = \"pi/3\", d = \"d2\", theta = 0.3, mass = \"m2\", com = [\"c2x\", \"c2y\", 0.246], inertia = [0.338, 0.056, 0.33] },\n]\n";
    let mut r = Robot::new();
    for k in [
        "J1y", "J1z", "a1", "c1z", "c2x", "c2y", "d2", "g0", "m1", "m2",
    ] {
        r.values.insert(k.into(), 0.7);
    }
    r.known = vec!["a1".into(), "d2".into(), "g0".into()];
    r.text = text.into();
    let counts = check_robot(&r, &mut Rng(0x2468_ace0_1357_9bdf));
    assert_eq!(counts[0], 6, "M q̈: {counts:?}");
}
