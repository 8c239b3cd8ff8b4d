//! `--check`: compares a report with expected values (a problem file's `[expect]`
//! block, or a separate answers file), one row per expectation.
//!
//! An expectation is `path = value` or `path = { value = ..., factor = "m*l",
//! tolerance = 1e-3, note = "..." }`, where `path` is a report item's `section.key`
//! (nested TOML tables spell the same path: `[expect.kinematics] J = ...`). Numbers
//! match within an absolute tolerance (`tolerance`, default 1e-4, since official
//! solutions print four decimals); expressions match when they agree at random values of
//! their symbols (relative 1e-9); text matches ignoring case and surrounding space.

use crate::error::InputError;
use crate::problem::expr;
use crate::report::{format, Factor, Report, Value};
use std::collections::{BTreeMap, BTreeSet};

/// Default absolute tolerance for numbers.
pub const DEFAULT_TOLERANCE: f64 = 1e-4;
/// Relative tolerance for expression equality at random points.
pub const EXPRESSION_TOLERANCE: f64 = 1e-9;

/// One expected result.
#[derive(Debug, Clone, PartialEq)]
pub struct Expectation {
    pub path: String,
    pub value: toml::Value,
    pub factor: Option<Factor>,
    pub tolerance: f64,
    pub note: Option<String>,
    /// `compare = "span"`: an expected list of expressions matches any list with the
    /// same linear span (a basis of dynamic coefficients), over the field of the
    /// `known` symbols (held fixed while the others vary).
    pub span: Option<Vec<String>>,
}

/// The outcome of one expectation.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckRow {
    pub path: String,
    pub expected: String,
    pub computed: String,
    /// Largest absolute difference, for numbers.
    pub difference: Option<f64>,
    pub pass: bool,
    /// Why it failed, or what was not compared.
    pub note: Option<String>,
}

/// Reads an `[expect]` table (or an answers file's top level) into expectations.
pub fn expectations(table: &toml::Table, file: &str) -> Result<Vec<Expectation>, InputError> {
    let err = |key: &str, message: String| InputError {
        file: file.into(),
        key: key.into(),
        position: None,
        message,
        hint: Some("see the README, section `[expect]`".into()),
    };
    let mut tolerance = DEFAULT_TOLERANCE;
    if let Some(t) = table.get("tolerance") {
        tolerance = as_tolerance(t).map_err(|m| err("expect.tolerance", m))?;
    }
    let mut out = Vec::new();
    flatten(table, "", tolerance, &mut out, &err)?;
    Ok(out)
}

fn as_f64(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::String(s) => expr::parse(s).ok()?.eval(&|_| None).ok(),
        _ => None,
    }
}

/// A tolerance: a finite number ≥ 0.
fn as_tolerance(v: &toml::Value) -> Result<f64, String> {
    match as_f64(v) {
        Some(t) if t.is_finite() && t >= 0.0 => Ok(t),
        Some(t) => Err(format!(
            "must be a finite number ≥ 0 (an absolute difference), not {t}"
        )),
        None => Err("must be a number".into()),
    }
}

/// The largest |a − b| over the pairs; NaN when either side of a pair is NaN or the two
/// differ by an infinity (equal infinities agree), so that such a row never passes.
fn max_difference(expected: &[f64], computed: &[f64]) -> f64 {
    expected
        .iter()
        .zip(computed)
        .map(|(a, b)| if a == b { 0.0 } else { (a - b).abs() })
        .fold(0.0, |m: f64, d| {
            if m.is_nan() || d.is_nan() {
                f64::NAN
            } else {
                m.max(d)
            }
        })
}

type ErrFn<'a> = dyn Fn(&str, String) -> InputError + 'a;

fn flatten(
    t: &toml::Table,
    prefix: &str,
    tolerance: f64,
    out: &mut Vec<Expectation>,
    err: &ErrFn,
) -> Result<(), InputError> {
    for (k, v) in t {
        if prefix.is_empty() && k == "tolerance" {
            continue;
        }
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(inner) if inner.contains_key("value") => {
                let mut e = Expectation {
                    path: path.clone(),
                    value: inner["value"].clone(),
                    factor: None,
                    tolerance,
                    note: None,
                    span: None,
                };
                let mut span = false;
                let mut known = Vec::new();
                for (ik, iv) in inner {
                    match (ik.as_str(), iv) {
                        ("value", _) => {}
                        ("compare", toml::Value::String(c)) if c == "span" => span = true,
                        ("compare", _) => {
                            return Err(err(
                                &format!("expect.{path}.compare"),
                                "`compare` takes \"span\" (a basis with the same span)".into(),
                            ))
                        }
                        ("known", toml::Value::Array(a)) => {
                            for x in a {
                                match x {
                                    toml::Value::String(s) => known.push(s.clone()),
                                    _ => {
                                        return Err(err(
                                            &format!("expect.{path}.known"),
                                            "`known` lists symbol names as strings".into(),
                                        ))
                                    }
                                }
                            }
                        }
                        ("factor", toml::Value::String(s)) => {
                            e.factor = Some(
                                Factor::parse(s)
                                    .map_err(|m| err(&format!("expect.{path}.factor"), m))?,
                            )
                        }
                        ("tolerance", x) => {
                            e.tolerance = as_tolerance(x)
                                .map_err(|m| err(&format!("expect.{path}.tolerance"), m))?
                        }
                        ("note", toml::Value::String(s)) => e.note = Some(s.clone()),
                        (other, _) => {
                            return Err(err(
                                &format!("expect.{path}.{other}"),
                                format!(
                                    "unknown key `{other}` in an expectation (known: value, factor, tolerance, note, compare, known)"
                                ),
                            ))
                        }
                    }
                }
                if span {
                    e.span = Some(known);
                } else if !known.is_empty() {
                    return Err(err(
                        &format!("expect.{path}.known"),
                        "`known` goes with compare = \"span\"".into(),
                    ));
                }
                out.push(e);
            }
            toml::Value::Table(inner) => flatten(inner, &path, tolerance, out, err)?,
            _ => out.push(Expectation {
                path,
                value: v.clone(),
                factor: None,
                tolerance,
                note: None,
                span: None,
            }),
        }
    }
    Ok(())
}

/// Compares every expectation with the report.
pub fn check(report: &Report, exps: &[Expectation], digits: usize) -> Vec<CheckRow> {
    exps.iter().map(|e| check_one(report, e, digits)).collect()
}

fn short(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn check_one(report: &Report, e: &Expectation, digits: usize) -> CheckRow {
    let mut row = CheckRow {
        path: e.path.clone(),
        expected: short(&e.value),
        computed: String::new(),
        difference: None,
        pass: false,
        note: None,
    };
    let Some(item) = report.item(&e.path) else {
        row.computed = "—".into();
        let known: Vec<String> = report.items().map(|(p, _)| p).collect();
        row.note = Some(format!(
            "no result `{}` (results: {})",
            e.path,
            known.join(", ")
        ));
        return row;
    };
    if let Some(f) = &e.factor {
        row.expected = format!("{}{}", format::factor_prefix(f), row.expected);
    }
    row.computed = format!(
        "{}{}",
        format::factor_prefix(&item.factor),
        format::value_inline(&item.value, digits.max(6))
    );
    let mut notes = Vec::new();
    let factor_ok = match &e.factor {
        Some(f) if *f != item.factor => {
            notes.push(format!(
                "factor differs: expected {}, computed {}",
                f.text(),
                item.factor.text()
            ));
            false
        }
        None if item.value.is_numeric() && !item.factor.is_one() => {
            notes.push("factor not checked".into());
            true
        }
        _ => true,
    };
    let value_ok = match &item.value {
        v if v.is_numeric() || matches!(v, Value::Int(_)) => match numbers(&e.value) {
            Some((shape, xs)) => {
                let cs = v.numbers();
                // A scalar stands for a one-entry vector (a one-joint robot's τ_max).
                let one = |s: &[usize]| if s == [1] { vec![] } else { s.to_vec() };
                if one(&shape) != one(&shape_of(v)) {
                    notes.push(format!(
                        "shape differs: expected {}, computed {}",
                        shape_text(&shape),
                        shape_text(&shape_of(v))
                    ));
                    false
                } else {
                    let d = max_difference(&xs, &cs);
                    if d.is_nan() || d.is_infinite() {
                        notes.push("a value is not a finite number".into());
                    }
                    row.difference = Some(d);
                    d <= e.tolerance
                }
            }
            None => {
                notes.push("expected a number or an array of numbers".into());
                false
            }
        },
        Value::Bool(b) => match &e.value {
            toml::Value::Boolean(x) => x == b,
            _ => {
                notes.push("expected true or false".into());
                false
            }
        },
        Value::Text(t) => match &e.value {
            toml::Value::String(s) => s.trim().eq_ignore_ascii_case(t.trim()),
            _ => {
                notes.push("expected a string".into());
                false
            }
        },
        Value::Expr(x) => expr_equal(&e.value, &x.infix, &mut notes),
        Value::ExprVector(v) if e.span.is_some() => {
            let known = e.span.as_deref().unwrap_or_default();
            let computed: Vec<&str> = v.iter().map(|x| x.infix.as_str()).collect();
            span_equal(&e.value, &computed, known, &mut notes)
        }
        Value::ExprVector(v) => match &e.value {
            toml::Value::Array(a) if a.len() == v.len() => a
                .iter()
                .zip(v)
                .all(|(ev, x)| expr_equal(ev, &x.infix, &mut notes)),
            _ => {
                notes.push(format!("expected an array of {} expressions", v.len()));
                false
            }
        },
        Value::ExprMatrix(m) => {
            let flat: Vec<&str> = m.iter().flatten().map(|x| x.infix.as_str()).collect();
            match &e.value {
                toml::Value::Array(rows)
                    if rows.len() == m.len()
                        && rows
                            .iter()
                            .zip(m)
                            .all(|(r, mr)| r.as_array().is_some_and(|r| r.len() == mr.len())) =>
                {
                    let exp: Vec<&toml::Value> = rows
                        .iter()
                        .flat_map(|r| r.as_array().expect("checked above"))
                        .collect();
                    exp.iter()
                        .zip(flat)
                        .all(|(ev, x)| expr_equal(ev, x, &mut notes))
                }
                _ => {
                    notes.push("expected a matrix of expressions of the same shape".into());
                    false
                }
            }
        }
        _ => false,
    };
    row.pass = factor_ok && value_ok;
    if let Some(n) = &e.note {
        notes.push(n.clone());
    }
    if !notes.is_empty() {
        row.note = Some(notes.join("; "));
    }
    row
}

fn shape_of(v: &Value) -> Vec<usize> {
    match v {
        Value::Scalar(_) | Value::Int(_) => vec![],
        Value::Vector(x) => vec![x.len()],
        Value::Matrix(m) => vec![m.len(), m.first().map_or(0, Vec::len)],
        _ => vec![0],
    }
}

fn shape_text(s: &[usize]) -> String {
    match s.len() {
        0 => "a scalar".into(),
        1 => format!("a {}-vector", s[0]),
        _ => format!("a {}×{} matrix", s[0], s[1]),
    }
}

/// Flattens an expected numeric value into (shape, numbers); strings are evaluated as
/// constant expressions (`"sqrt(2)/2"`).
fn numbers(v: &toml::Value) -> Option<(Vec<usize>, Vec<f64>)> {
    match v {
        toml::Value::Array(a) => {
            if a.iter().all(|x| x.is_array()) && !a.is_empty() {
                let rows: Vec<(Vec<usize>, Vec<f64>)> =
                    a.iter().map(numbers).collect::<Option<_>>()?;
                let cols = rows[0].0.clone();
                if cols.len() != 1 || rows.iter().any(|r| r.0 != cols) {
                    return None;
                }
                Some((
                    vec![a.len(), cols[0]],
                    rows.into_iter().flat_map(|r| r.1).collect(),
                ))
            } else {
                let xs: Vec<f64> = a.iter().map(as_f64).collect::<Option<_>>()?;
                Some((vec![xs.len()], xs))
            }
        }
        other => as_f64(other).map(|x| (vec![], vec![x])),
    }
}

/// Two lists of expressions span the same space: at random values of the other
/// symbols (rows) with the `known` symbols held at a random value, rank(A) = rank(B) =
/// rank([A B]) (numerical rank, relative 1e-9), for two values of the known symbols.
fn span_equal(
    expected: &toml::Value,
    computed: &[&str],
    known: &[String],
    notes: &mut Vec<String>,
) -> bool {
    let Some(exp) = expected.as_array() else {
        notes.push("expected an array of expressions".into());
        return false;
    };
    let mut texts: Vec<String> = Vec::new();
    for x in exp {
        match x {
            toml::Value::String(s) => texts.push(s.clone()),
            toml::Value::Integer(i) => texts.push(i.to_string()),
            _ => {
                notes.push("expected an array of expression strings".into());
                return false;
            }
        }
    }
    let mut asts = Vec::new();
    for t in texts
        .iter()
        .map(String::as_str)
        .chain(computed.iter().copied())
    {
        match expr::parse(t) {
            Ok(a) => asts.push(a),
            Err(err) => {
                notes.push(format!("cannot read `{t}`: {err}"));
                return false;
            }
        }
    }
    let names: BTreeSet<String> = asts.iter().flat_map(|a| a.symbols()).collect();
    let (pa, pb) = (texts.len(), computed.len());
    let rows = 3 * (pa + pb) + 8;
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        0.5 + (seed % 100_000) as f64 / 100_000.0
    };
    let rank = |m: &nalgebra::DMatrix<f64>| {
        if m.ncols() == 0 {
            return 0;
        }
        let sv = m.clone().svd(false, false).singular_values;
        let max = sv.max();
        sv.iter().filter(|s| **s > 1e-9 * max.max(1e-300)).count()
    };
    let mut dims = (0, 0);
    for _ in 0..2 {
        let fixed: BTreeMap<&str, f64> = known.iter().map(|k| (k.as_str(), next())).collect();
        let mut a = nalgebra::DMatrix::<f64>::zeros(rows, pa + pb);
        for r in 0..rows {
            let values: BTreeMap<&str, f64> = names
                .iter()
                .map(|n| {
                    (
                        n.as_str(),
                        fixed.get(n.as_str()).copied().unwrap_or_else(&mut next),
                    )
                })
                .collect();
            for (c, ast) in asts.iter().enumerate() {
                match ast.eval(&|s| values.get(s).copied()) {
                    Ok(x) => a[(r, c)] = x,
                    Err(err) => {
                        notes.push(format!("cannot evaluate: {err}"));
                        return false;
                    }
                }
            }
        }
        let ra = rank(&a.columns(0, pa).into_owned());
        let rb = rank(&a.columns(pa, pb).into_owned());
        let rab = rank(&a);
        dims = (ra, rb);
        if !(ra == rab && rb == rab) {
            notes.push(format!(
                "spans differ: expected dimension {ra}, computed {rb}, together {rab}"
            ));
            return false;
        }
    }
    let over = if known.is_empty() {
        String::new()
    } else {
        format!(" over Q({})", known.join(", "))
    };
    notes.push(format!(
        "compared as bases: same span{over} (dimension {}; {} expected, {} computed coefficients)",
        dims.0, pa, pb
    ));
    true
}

/// Expression equality at random points: both sides evaluated with the same random
/// values (in [0.6, 1.6]) for every symbol either uses, five times.
fn expr_equal(expected: &toml::Value, computed_infix: &str, notes: &mut Vec<String>) -> bool {
    let exp_text = match expected {
        toml::Value::String(s) => s.clone(),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Float(x) => format!("{x:?}"),
        _ => {
            notes.push("expected an expression string".into());
            return false;
        }
    };
    let (a, b) = match (expr::parse(&exp_text), expr::parse(computed_infix)) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) => {
            notes.push(format!("cannot read the expected `{exp_text}`: {e}"));
            return false;
        }
        (_, Err(e)) => {
            notes.push(format!(
                "internal: cannot read the computed expression: {e}"
            ));
            return false;
        }
    };
    let names: BTreeSet<String> = a.symbols().union(&b.symbols()).cloned().collect();
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    for _ in 0..5 {
        let values: BTreeMap<&str, f64> = names
            .iter()
            .map(|n| {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                (n.as_str(), 0.6 + (seed % 10_000) as f64 / 10_000.0)
            })
            .collect();
        let look = |s: &str| values.get(s).copied();
        match (a.eval(&look), b.eval(&look)) {
            (Ok(x), Ok(y)) if !x.is_finite() || !y.is_finite() => {
                notes.push(format!(
                    "`{exp_text}` = {x} and `{computed_infix}` = {y} at a sample point: \
                     not finite numbers"
                ));
                return false;
            }
            (Ok(x), Ok(y)) => {
                if (x - y).abs() > EXPRESSION_TOLERANCE * (1.0 + x.abs().max(y.abs())) {
                    notes.push(format!("`{exp_text}` differs from `{computed_infix}`"));
                    return false;
                }
            }
            _ => {
                notes.push(format!("cannot evaluate `{exp_text}`"));
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::Section;

    fn report() -> Report {
        let mut s = Section::new("kin", "Kinematics");
        s.push(
            "J",
            "J",
            Value::Matrix(vec![vec![1.0, 2.0], vec![3.0, 4.0]]),
        )
        .factor = Factor::parse("l").unwrap();
        s.push("ok", "ok", Value::Bool(true));
        s.push(
            "e",
            "e",
            Value::Expr(crate::report::Expression {
                text: "c1".into(),
                infix: "cos(q1)^2".into(),
                latex: String::new(),
            }),
        );
        Report {
            sections: vec![s],
            ..Default::default()
        }
    }

    fn run(toml_text: &str) -> Vec<CheckRow> {
        let t: toml::Table = toml::from_str(toml_text).unwrap();
        check(&report(), &expectations(&t, "x").unwrap(), 4)
    }

    #[test]
    fn numbers_factors_and_tolerance() {
        let rows = run("[kin]\nJ = { factor = \"l\", value = [[1.00004, 2], [3, 4]] }\n");
        assert!(rows[0].pass, "{rows:?}");
        let rows = run("[kin]\nJ = { factor = \"m\", value = [[1, 2], [3, 4]] }\n");
        assert!(!rows[0].pass);
        let rows = run("tolerance = 1e-6\n[kin]\nJ = [[1.00004, 2], [3, 4]]\n");
        assert!(!rows[0].pass);
        let rows = run("kin.J = [1, 2, 3, 4]\n");
        assert!(!rows[0].pass);
        assert!(rows[0].note.as_ref().unwrap().contains("shape"));
    }

    #[test]
    fn non_finite_values_never_pass() {
        let mut r = report();
        r.sections[0].push("nan", "nan", Value::Scalar(f64::NAN));
        r.sections[0].push("v", "v", Value::Vector(vec![1.0, f64::NAN]));
        r.sections[0].push("inf", "inf", Value::Scalar(f64::INFINITY));
        r.sections[0].push(
            "x",
            "x",
            Value::Expr(crate::report::Expression {
                text: String::new(),
                infix: "sqrt(-1 - q1^2)".into(),
                latex: String::new(),
            }),
        );
        let t: toml::Table = toml::from_str(
            "kin.nan = 0\nkin.v = [1, 0]\nkin.inf = 1e300\nkin.x = \"sqrt(-1 - q1^2)\"\n\
             kin.ok2 = { value = nan }\nkin.inf2 = inf\n",
        )
        .unwrap();
        r.sections[0].push("ok2", "ok2", Value::Scalar(1.0));
        r.sections[0].push("inf2", "inf2", Value::Scalar(f64::INFINITY));
        let rows = check(&r, &expectations(&t, "x").unwrap(), 4);
        for row in &rows[..5] {
            assert!(!row.pass, "{row:?}");
        }
        // Equal infinities agree (a bound reported as unbounded).
        assert!(rows[5].pass, "{:?}", rows[5]);
    }

    #[test]
    fn negative_or_non_finite_tolerances_are_rejected() {
        for text in [
            "tolerance = -1e-4\nkin.ok = true\n",
            "tolerance = nan\nkin.ok = true\n",
            "kin.J = { value = [[1, 2], [3, 4]], tolerance = -1 }\n",
        ] {
            let t: toml::Table = toml::from_str(text).unwrap();
            let e = expectations(&t, "x").unwrap_err();
            assert!(e.key.ends_with("tolerance"), "{e}");
            assert!(e.message.contains("≥ 0"), "{e}");
        }
    }

    #[test]
    fn booleans_expressions_and_missing() {
        let rows = run("kin.ok = true\nkin.e = \"1 - sin(q1)^2\"\nkin.nothing = 1\n");
        assert!(rows[0].pass && rows[1].pass);
        assert!(!rows[2].pass);
        let rows = run("kin.e = \"sin(q1)^2\"\n");
        assert!(!rows[0].pass);
    }
}
