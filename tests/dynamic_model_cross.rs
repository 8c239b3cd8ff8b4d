//! The symbolic dynamic model against independent computations:
//! - random planar and DH robots (1 to 6 joints, R and P, symbols and numbers mixed):
//!   the symbolic M, c, g, evaluated at random points, equal the numeric Newton–Euler
//!   and composite-rigid-body results of `solve::algorithms::dynamics` (same `[robot]` section,
//!   built with `problem::robot::build` at the same symbol values) to 1e-12 relative;
//!   Ṁ − 2S is skew-symmetric exactly; the numeric equilibria make g vanish to 1e-12;
//! - the RRPR robot of 4 Feb 2021, Ex. 1: the symbolic entries equal the SymPy oracle
//!   exactly and, as printed in the JSON output, Pinocchio's values to 1e-9
//!   (`tests/fixtures/rrpr_cases.json`, copied from /work/shared/oracles).

use nalgebra::DVector;
use solve::algorithms::dynamics::{gravity, mass_matrix, velocity_terms};
use solve::algorithms::lagrange;
use solve::problem::robot::exact::sym_chain;
use solve::problem::{parse_str, robot, Env};
use solve::solvers::dynamic_model::equilibria::{self, Joints, Mode};
use solve::symbolic::{compile, parse_expr, Budget, Expr, Symbols, Var};
use std::collections::BTreeMap;

/// The solver's allowance for the derivation.
fn budget() -> Budget {
    Budget::new("Lagrangian derivation", lagrange::BUDGET)
}

/// Relative tolerance of the symbolic–numeric comparison.
const TOL: f64 = 1e-12;

mod dynamic_model_support;
use dynamic_model_support::Rng;

/// A value: a fresh symbol (declared, with a random value kept in `values`) or a number.
fn value(
    rng: &mut Rng,
    name: String,
    lo: f64,
    hi: f64,
    syms: &mut BTreeMap<String, f64>,
) -> String {
    let x = (rng.range(lo, hi) * 1000.0).round() / 1000.0;
    if rng.coin() {
        syms.insert(name.clone(), x);
        format!("\"{name}\"")
    } else {
        format!("{x}")
    }
}

const ANGLES: &[&str] = &[
    "0",
    "\"pi/2\"",
    "\"-pi/2\"",
    "\"pi/3\"",
    "\"pi/4\"",
    "\"pi\"",
];

fn random_planar(rng: &mut Rng, n: usize) -> (String, BTreeMap<String, f64>) {
    let mut syms = BTreeMap::new();
    let mut links = Vec::new();
    for i in 1..=n {
        let joint = if rng.next() < 0.7 { "R" } else { "P" };
        let length = value(rng, format!("l{i}"), 0.3, 1.5, &mut syms);
        let mass = value(rng, format!("m{i}"), 0.5, 5.0, &mut syms);
        let along = value(rng, format!("d{i}"), -0.5, 0.8, &mut syms);
        let across = value(rng, format!("e{i}"), -0.2, 0.2, &mut syms);
        let inertia = value(rng, format!("I{i}"), 0.01, 0.5, &mut syms);
        let angle = rng.pick(ANGLES);
        links.push(format!(
            "  {{ joint = \"{joint}\", length = {length}, angle = {angle}, mass = {mass}, com = [{along}, {across}], inertia = {inertia} }},"
        ));
    }
    let g = value(rng, "g0".into(), 5.0, 10.0, &mut syms);
    let text = format!(
        "solver = \"dynamic_model\"\n{}\n[robot]\ntype = \"planar\"\ngravity = [0, \"-1*{}\"]\nlinks = [\n{}\n]\n",
        symbols_table(&syms),
        g.trim_matches('"'),
        links.join("\n")
    );
    (text, syms)
}

fn random_dh(rng: &mut Rng, n: usize) -> (String, BTreeMap<String, f64>) {
    let mut syms = BTreeMap::new();
    let mut links = Vec::new();
    for i in 1..=n {
        let joint = if rng.next() < 0.7 { "R" } else { "P" };
        let a = value(rng, format!("a{i}"), 0.0, 1.0, &mut syms);
        let d = value(rng, format!("d{i}"), -0.5, 0.5, &mut syms);
        let alpha = rng.pick(ANGLES);
        let theta = rng.pick(ANGLES);
        let mass = value(rng, format!("m{i}"), 0.5, 5.0, &mut syms);
        let c: Vec<String> = (0..3)
            .map(|k| {
                value(
                    rng,
                    format!("c{i}{}", ["x", "y", "z"][k]),
                    -0.3,
                    0.3,
                    &mut syms,
                )
            })
            .collect();
        let inertia = if rng.coin() {
            let d: Vec<String> = (0..3)
                .map(|k| {
                    value(
                        rng,
                        format!("J{i}{}", ["x", "y", "z"][k]),
                        0.05,
                        0.5,
                        &mut syms,
                    )
                })
                .collect();
            format!("[{}]", d.join(", "))
        } else {
            // A full symmetric positive definite inertia with products of inertia.
            let (p, q, r) = (
                rng.range(-0.02, 0.02),
                rng.range(-0.02, 0.02),
                rng.range(-0.02, 0.02),
            );
            let (x, y, z) = (
                rng.range(0.2, 0.5),
                rng.range(0.2, 0.5),
                rng.range(0.2, 0.5),
            );
            let f = |v: f64| format!("{:.4}", v);
            format!(
                "[[{}, {}, {}], [{}, {}, {}], [{}, {}, {}]]",
                f(x),
                f(p),
                f(q),
                f(p),
                f(y),
                f(r),
                f(q),
                f(r),
                f(z)
            )
        };
        links.push(format!(
            "  {{ joint = \"{joint}\", a = {a}, alpha = {alpha}, d = {d}, theta = {theta}, mass = {mass}, com = [{}], inertia = {inertia} }},",
            c.join(", ")
        ));
    }
    let convention = if rng.coin() { "standard" } else { "modified" };
    let gravity = rng.pick(&["[0, 0, -9.81]", "[0, \"-g0\", 0]", "[1.2, -0.4, -9.7]"]);
    if gravity.contains("g0") {
        syms.insert("g0".into(), 9.81);
    }
    let text = format!(
        "solver = \"dynamic_model\"\n{}\n[robot]\ntype = \"dh\"\nconvention = \"{convention}\"\ngravity = {gravity}\nlinks = [\n{}\n]\n",
        symbols_table(&syms),
        links.join("\n")
    );
    (text, syms)
}

fn symbols_table(syms: &BTreeMap<String, f64>) -> String {
    let mut s = String::from("[symbols]\n");
    for k in syms.keys() {
        s.push_str(&format!("{k} = \"a parameter\"\n"));
    }
    s
}

fn close(what: &str, sym: &[f64], num: &[f64]) {
    let scale = num.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    for (k, (a, b)) in sym.iter().zip(num).enumerate() {
        assert!(
            (a - b).abs() <= TOL * scale,
            "{what}[{k}]: symbolic {a} vs numeric {b} (scale {scale})"
        );
    }
}

/// Compares the symbolic model with the numeric one at 3 random states.
fn cross_check(text: &str, syms: &BTreeMap<String, f64>, rng: &mut Rng) {
    let problem = parse_str("random.toml", text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    let r = problem.doc.robot.as_ref().unwrap();
    let chain = sym_chain(&problem, r).unwrap_or_else(|e| panic!("{e}\n{text}"));
    let model = lagrange::lagrange(&chain, &budget()).unwrap();
    assert!(model.skew_symmetric(), "Ṁ − 2S not skew\n{text}");
    let env = Env::new(&problem, &|s| syms[s]).unwrap();
    let numeric = robot::build(&env, r).unwrap();
    let n = model.n;
    let mut vars: Vec<Var> = syms.keys().map(|s| Var::param(s)).collect();
    let np = vars.len();
    vars.extend((1..=n as u16).map(Var::q));
    vars.extend((1..=n as u16).map(Var::qd));
    let comp = |e: &Expr| compile(e, &vars).expect("all variables listed");
    let m: Vec<Vec<_>> = model
        .m
        .iter()
        .map(|r| r.iter().map(comp).collect())
        .collect();
    let c: Vec<_> = model.c.iter().map(comp).collect();
    let g: Vec<_> = model.g.iter().map(comp).collect();
    for _ in 0..3 {
        let mut x: Vec<f64> = syms.values().copied().collect();
        let q: Vec<f64> = (0..n).map(|_| rng.range(-3.0, 3.0)).collect();
        let qd: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
        x.extend(&q);
        x.extend(&qd);
        let (qv, qdv) = (DVector::from_vec(q), DVector::from_vec(qd));
        let mn = mass_matrix(&numeric, &qv);
        let ms: Vec<f64> = (0..n * n).map(|k| m[k / n][k % n].eval(&x)).collect();
        let mnv: Vec<f64> = (0..n * n).map(|k| mn[(k / n, k % n)]).collect();
        close(&format!("M\n{text}"), &ms, &mnv);
        let cs: Vec<f64> = c.iter().map(|e| e.eval(&x)).collect();
        close(
            &format!("c\n{text}"),
            &cs,
            velocity_terms(&numeric, &qv, &qdv).as_slice(),
        );
        let gs: Vec<f64> = g.iter().map(|e| e.eval(&x)).collect();
        close(
            &format!("g\n{text}"),
            &gs,
            gravity(&numeric, &qv).as_slice(),
        );
    }
    assert_eq!(np, syms.len());
}

#[test]
fn random_planar_robots_match_the_numeric_dynamics() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for n in 1..=6 {
        for _ in 0..4 {
            let (text, syms) = random_planar(&mut rng, n);
            cross_check(&text, &syms, &mut rng);
        }
    }
}

#[test]
fn random_dh_robots_match_the_numeric_dynamics() {
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    for n in 1..=5 {
        for _ in 0..3 {
            let (text, syms) = random_dh(&mut rng, n);
            cross_check(&text, &syms, &mut rng);
        }
    }
}

/// Substitutes the symbol values into g and solves g(q) = 0 numerically.
#[test]
fn numeric_equilibria_make_g_vanish() {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    for n in 1..=4 {
        for _ in 0..4 {
            let (text, syms) = random_planar(&mut rng, n);
            let problem = parse_str("random.toml", &text).unwrap();
            let chain = sym_chain(&problem, problem.doc.robot.as_ref().unwrap()).unwrap();
            let model = lagrange::lagrange(&chain, &budget()).unwrap();
            let g: Vec<Expr> = model
                .g
                .iter()
                .map(|e| {
                    syms.iter().fold(e.clone(), |acc, (s, v)| {
                        let by = parse_expr(&format!("{v}"), &Symbols::default()).unwrap();
                        acc.subst(Var::param(s), &by).unwrap()
                    })
                })
                .collect();
            let revolute: Vec<bool> = chain
                .joints
                .iter()
                .map(|j| j.kind == solve::model::JointKind::Revolute)
                .collect();
            let limits: Vec<Option<(f64, f64)>> = revolute
                .iter()
                .map(|r| if *r { None } else { Some((-2.0, 2.0)) })
                .collect();
            let j = Joints {
                revolute: &revolute,
                limits: &limits,
            };
            let budget = Budget::new("equilibria", equilibria::BUDGET);
            let e = equilibria::solve(&g, &j, Mode::Numeric, &budget).unwrap();
            let res = e.residual.unwrap();
            assert!(res <= 1e-12, "residual {res} ({:?})\n{text}", e.method);
            // The dense multistart Newton, an independent method, finds the same
            // isolated equilibria.
            if !e.continuum {
                let (ms, _, singular) = equilibria::multistart(&g, &j);
                assert!(!singular);
                assert_eq!(
                    ms.len(),
                    e.solutions.len(),
                    "{:?} vs {ms:?}\n{text}",
                    e.solutions
                );
                for a in &e.solutions {
                    let found = ms.iter().any(|b| {
                        a.iter().zip(b).all(|(x, y)| {
                            let d = (x.to_f64() - y).abs();
                            d < 1e-8 || (d - 2.0 * std::f64::consts::PI).abs() < 1e-8
                        })
                    });
                    assert!(found, "{a:?} not among {ms:?}\n{text}");
                }
            }
        }
    }
}

fn load_oracle() -> serde_json::Value {
    let path = format!(
        "{}/tests/fixtures/rrpr_cases.json",
        env!("CARGO_MANIFEST_DIR")
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

// See: Robotics 2, 4 Feb 2021, Ex. 1; oracle derived with SymPy 1.14.
#[test]
fn rrpr_equals_the_sympy_oracle_exactly() {
    let text = std::fs::read_to_string("problems/feb2021_ex1.toml").unwrap();
    let problem = parse_str("feb2021_ex1.toml", &text).unwrap();
    let chain = sym_chain(&problem, problem.doc.robot.as_ref().unwrap()).unwrap();
    let model = lagrange::lagrange(&chain, &budget()).unwrap();
    let oracle = load_oracle();
    let sym = &oracle["symbolic"];
    let ex = |k: &str| {
        let s = sym[k].as_str().unwrap().replace("**", "^");
        parse_expr(&s, &Symbols::default()).unwrap()
    };
    for i in 0..4 {
        for j in i..4 {
            assert_eq!(
                model.m[i][j],
                ex(&format!("m{}{}", i + 1, j + 1)),
                "m{}{}",
                i + 1,
                j + 1
            );
        }
        assert_eq!(model.g[i], ex(&format!("g{}", i + 1)), "g{}", i + 1);
        assert_eq!(model.c[i], ex(&format!("c{}", i + 1)), "c{}", i + 1);
    }
}

/// The JSON infix strings of M, c, g, evaluated by the project's own expression
/// evaluator, against Pinocchio's numbers.
#[test]
fn rrpr_json_expressions_match_pinocchio() {
    let out = assert_cmd::Command::cargo_bin("solve")
        .unwrap()
        .args(["problems/feb2021_ex1.toml", "--format", "json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let item = |sec: &str, key: &str| -> serde_json::Value {
        doc["sections"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["id"] == sec)
            .and_then(|s| {
                s["items"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|i| i["key"] == key)
            })
            .map(|i| i["value"].clone())
            .unwrap_or_else(|| panic!("no {sec}.{key}"))
    };
    let m = item("inertia", "M");
    let c = item("coriolis", "c");
    let g = item("gravity", "g");
    let oracle = load_oracle();
    for case in oracle["cases"].as_array().unwrap() {
        let mut values: BTreeMap<String, f64> = case["params"]
            .as_object()
            .unwrap()
            .iter()
            .map(|(k, v)| (k.clone(), v.as_f64().unwrap()))
            .collect();
        for (key, name) in [("q", "q"), ("qd", "qd")] {
            for (i, v) in case[key].as_array().unwrap().iter().enumerate() {
                values.insert(format!("{name}{}", i + 1), v.as_f64().unwrap());
            }
        }
        let eval = |v: &serde_json::Value| -> f64 {
            let s = v["infix"].as_str().unwrap();
            solve::symbolic::grammar::parse(s)
                .unwrap()
                .eval(&|n| values.get(n).copied())
                .unwrap()
        };
        let near = |what: &str, a: f64, b: f64| {
            assert!(
                (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                "{what}: {a} vs {b}"
            );
        };
        for i in 0..4 {
            for j in 0..4 {
                near("M", eval(&m[i][j]), case["M"][i][j].as_f64().unwrap());
            }
            near("c", eval(&c[i]), case["c"][i].as_f64().unwrap());
            near("g", eval(&g[i]), case["g"][i].as_f64().unwrap());
        }
    }
}

/// In-process timings of the derivation, the whole solver and the rendering.
/// Run with `cargo test --release --test dynamic_model_cross -- --ignored --nocapture`.
#[test]
#[ignore]
fn timing() {
    use std::time::Instant;
    for file in [
        "problems/feb2021_ex1.toml",
        "bench/rrpr_model.toml",
        "bench/planar2r.toml",
        "bench/planar3r.toml",
        "bench/planar4r.toml",
        "bench/planar5r.toml",
        "bench/planar6r.toml",
        "bench/planar6r_full.toml",
    ] {
        let text = std::fs::read_to_string(file).unwrap();
        let problem = parse_str(file, &text).unwrap();
        let reps = 10;
        let t0 = Instant::now();
        for _ in 0..reps {
            let chain = sym_chain(&problem, problem.doc.robot.as_ref().unwrap()).unwrap();
            std::hint::black_box(lagrange::lagrange(&chain, &budget()).unwrap());
        }
        let t_model = t0.elapsed().as_secs_f64() / reps as f64;
        let chain = sym_chain(&problem, problem.doc.robot.as_ref().unwrap()).unwrap();
        let model = lagrange::lagrange(&chain, &budget()).unwrap();
        let ts = Instant::now();
        assert!(model.skew_symmetric());
        let t_skew = ts.elapsed().as_secs_f64();
        let tp = Instant::now();
        let mut all: Vec<&Expr> = model.m.iter().flatten().collect();
        all.extend(model.c.iter());
        all.extend(model.s.iter().flatten());
        all.extend(model.christoffel.iter().flatten().flatten());
        all.extend(model.kinetic.iter());
        let mut chars = 0;
        for e in &all {
            chars += solve::solvers::dynamic_model::expression(e).text.len();
        }
        let t_print = tp.elapsed().as_secs_f64();
        println!(
            "  skew check {:.2} ms; printing {} expressions ({chars} chars, 3 notations) {:.2} ms",
            t_skew * 1e3,
            all.len(),
            t_print * 1e3
        );
        let t1 = Instant::now();
        let mut report = None;
        for _ in 0..reps {
            report = Some(solve::solvers::solve(&problem).unwrap());
        }
        let t_solve = t1.elapsed().as_secs_f64() / reps as f64;
        let t2 = Instant::now();
        let r = report.unwrap();
        let opts = solve::report::RenderOptions::default();
        let mut bytes = 0;
        for _ in 0..reps {
            bytes = solve::report::table::render(&r, &opts).len();
        }
        let t_render = t2.elapsed().as_secs_f64() / reps as f64;
        println!(
            "{file}: M, c, g {:.2} ms; whole solver {:.2} ms; table rendering {:.2} ms ({bytes} bytes)",
            t_model * 1e3,
            t_solve * 1e3,
            t_render * 1e3
        );
    }
}
