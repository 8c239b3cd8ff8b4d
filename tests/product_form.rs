//! The product form of printed trig terms (issue 14, item 2): on the dynamic models of
//! every shipped robot (the `dynamic_model` problem files and the Puma 560 fixture),
//! each entry of M, c and g in product form maps back through the ring to the identical
//! canonical expression, its infix parses back to it, and it agrees with the compiled
//! harmonic form at random states to 1e-12 relative to Σ|c|·Π|x|^e (at least 1). The
//! switch `--trig` and the reported term counts are tested through the binary.

use solve::algorithms::lagrange::derive;
use solve::problem::parse_str;
use solve::problem::robot::exact::sym_chain;
use solve::symbolic::product::ProductForms;
use solve::symbolic::{
    compile, parse_expr, to_notations_in, Expr, ProductForm, Symbols, TextOptions, TrigForm, Var,
};

mod common;

/// The shipped robots with an exact model: every `problems/*.toml` of `dynamic_model`
/// with a `[robot]`, and the Puma 560 with its data-sheet parameters.
fn robot_files() -> Vec<String> {
    let mut files: Vec<String> = std::fs::read_dir("problems")
        .unwrap()
        .map(|e| e.unwrap().path().display().to_string())
        .filter(|p| p.ends_with(".toml"))
        .filter(|p| {
            let t = std::fs::read_to_string(p).unwrap();
            t.contains("solver = \"dynamic_model\"") && t.contains("[robot]")
        })
        .collect();
    files.sort();
    assert!(files.len() >= 20, "{} robot files", files.len());
    files.push("tests/fixtures/dynamic_model/puma560_data_sheet.toml".into());
    files
}

/// A value in [−2.5, 2.5) per variable and state (a fixed hash, so failures reproduce).
fn value(v: Var, state: u64) -> f64 {
    let h = format!("{v:?}{state}")
        .bytes()
        .fold(0xcbf29ce484222325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x100000001b3)
        });
    (h % 1_000_003) as f64 / 1_000_003.0 * 5.0 - 2.5
}

fn check_entry(file: &str, what: &str, e: &Expr) {
    let p = ProductForm::of(e);
    assert_eq!(&p.to_expr(), e, "{file} {what}: the product form maps back");
    let n = to_notations_in(e, &TextOptions::default(), TrigForm::Product);
    let back = parse_expr(&n.infix, &Symbols::default()).unwrap();
    assert_eq!(&back, e, "{file} {what}: the infix {} parses back", n.infix);
    let vars: Vec<Var> = e.vars().into_iter().collect();
    let compiled = compile(e, &vars).unwrap();
    for state in 0..3 {
        let x: Vec<f64> = vars.iter().map(|&v| value(v, state)).collect();
        let bound = 1.0
            + e.terms()
                .map(|((m, _), c)| {
                    m.factors().iter().fold(c.to_f64().abs(), |a, &(v, k)| {
                        a * value(v, state).abs().powi(k as i32)
                    })
                })
                .sum::<f64>();
        let (h, q) = (compiled.eval(&x), p.eval_f64(|v| value(v, state)));
        assert!(
            (h - q).abs() <= 1e-12 * bound,
            "{file} {what} at state {state}: harmonic {h}, product {q}"
        );
    }
}

#[test]
fn product_form_of_every_shipped_model_is_exact() {
    for file in robot_files() {
        let text = std::fs::read_to_string(&file).unwrap();
        let problem = parse_str(&file, &text).unwrap();
        let mut chain = sym_chain(&problem, problem.doc.robot.as_ref().unwrap()).unwrap();
        let (model, _) = derive(&mut chain).unwrap();
        for (i, row) in model.m.iter().enumerate() {
            for (j, e) in row.iter().enumerate() {
                check_entry(&file, &format!("M{}{}", i + 1, j + 1), e);
            }
        }
        for (i, e) in model.c.iter().enumerate() {
            check_entry(&file, &format!("c{}", i + 1), e);
        }
        for (i, e) in model.g.iter().enumerate() {
            check_entry(&file, &format!("g{}", i + 1), e);
        }
    }
}

/// The report converts through one [`ProductForms`] (pieces of M, the Christoffel
/// symbols and g reused in S, c, M q̈ and τ): in the report's order, every entry's
/// product form equals the direct conversion, on every shipped model.
#[test]
fn shared_conversion_equals_the_direct_one_on_every_shipped_model() {
    for file in robot_files() {
        let text = std::fs::read_to_string(&file).unwrap();
        let problem = parse_str(&file, &text).unwrap();
        let mut chain = sym_chain(&problem, problem.doc.robot.as_ref().unwrap()).unwrap();
        let (model, _) = derive(&mut chain).unwrap();
        let mut entries: Vec<&Expr> = model.m.iter().flatten().collect();
        entries.extend(model.christoffel.iter().flatten().flatten());
        entries.extend(&model.c);
        entries.extend(model.s.iter().flatten());
        entries.extend(&model.g);
        let (m_qdd, tau) = (model.m_qdd(), model.tau());
        entries.extend(m_qdd.iter().chain(&tau));
        let mut forms = ProductForms::new();
        for (i, e) in entries.into_iter().enumerate() {
            assert_eq!(forms.of(e), ProductForm::of(e), "{file}: entry {i}");
        }
    }
}

fn stdout(args: &[&str]) -> String {
    let out = common::solve().args(args).output().unwrap();
    assert!(out.status.success(), "{args:?}");
    String::from_utf8(out.stdout).unwrap()
}

/// `--trig harmonic` prints today's harmonics, `--trig product` the products, and the
/// default the shorter of the two; `--check` passes in every form.
#[test]
fn the_trig_switch_selects_the_form() {
    let file = "problems/mar2017_ex1.toml";
    let m11 = |out: &str| {
        out.lines()
            .skip_while(|l| !l.starts_with("M(q) ="))
            .nth(1)
            .unwrap()
            .to_string()
    };
    let harmonic = m11(&stdout(&[file, "--trig", "harmonic"]));
    let product = m11(&stdout(&[file, "--trig", "product"]));
    let auto = m11(&stdout(&[file]));
    assert!(harmonic.contains("cos(2 q2 + q3)"), "{harmonic}");
    assert!(
        product.contains(" c2 c23") && product.contains("c23^2"),
        "{product}"
    );
    assert!(!product.contains("cos("), "{product}");
    assert_eq!(auto, product, "M11 is shorter in product form");
    for form in ["auto", "product", "harmonic"] {
        let out = common::solve()
            .args(["--check", file, "--trig", form])
            .output()
            .unwrap();
        assert!(out.status.success(), "--check with --trig {form}");
    }
}

/// The terms of each entry of M, c and g: a note in the text, a `terms` field in JSON
/// that counts the printed terms of each entry.
#[test]
fn the_size_of_each_entry_is_reported() {
    let file = "problems/mar2017_ex1.toml";
    let text = stdout(&[file, "--trig", "harmonic"]);
    assert!(
        text.contains("• Terms per entry of M(q): 29 3 2; 3 11 6; 2 6 4 (66 in all)."),
        "{text}"
    );
    let doc = common::json_report(file);
    let items = |section: &str| {
        doc["sections"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["id"] == section)
            .unwrap()["items"]
            .as_array()
            .unwrap()
            .clone()
    };
    let m = items("inertia")[0].clone();
    assert_eq!(m["key"], "M");
    assert_eq!(m["terms"][0][0], 18, "M11 prints 18 products");
    let g = items("gravity")[0].clone();
    assert_eq!(g["terms"], serde_json::json!([0, 0, 0]));
    let c = items("coriolis");
    let c = c.iter().find(|i| i["key"] == "c").unwrap();
    assert_eq!(c["terms"].as_array().unwrap().len(), 3);
}
