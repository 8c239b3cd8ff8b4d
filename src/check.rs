//! `--check`: compares a report with expected values (a problem file's `[expect]`
//! block, or a separate answers file), one row per expectation.
//!
//! An expectation is `path = value` or `path = { value = ..., factor = "m*l",
//! tolerance = 1e-3, note = "..." }`, where `path` is a report item's `section.key`
//! (nested TOML tables spell the same path: `[expect.kinematics] J = ...`). Numbers
//! match within an absolute tolerance (`tolerance`, default 1e-4, since official
//! solutions print four decimals); expressions match when they agree at random values of
//! their symbols (relative 1e-9); text matches ignoring case and surrounding space.
//!
//! A regressor `Y` (key `Y…` beside the coefficients `a…` of the same section, as the
//! `dynamic_model` parametrization reports `τ = Y a`) is only defined with its basis, so
//! it is checked together with the expected `a…`: Y_exp a_exp = Y a as functions of
//! every symbol, and span(a_exp) = span(a). A correct Y in the official basis passes
//! whatever basis the solver chose.
//!
//! For `solve grade`, an expectation table may also give the item's `points` (1 when
//! not given) and bands of partial credit, `partial = { tolerance = 1e-2, points = 1 }`
//! or a list of such tables: a numeric answer off by more than `tolerance` but within a
//! band's tolerance earns that band's points (the best band it falls in). `--check`
//! ignores both.
//!
//! Nothing vacuous passes: an `[expect]` with nothing to compare, an empty table, a
//! path that names no result, or a key of an expectation table that is not one, is bad
//! input.

use crate::error::InputError;
use crate::report::{format, Expression, Factor, Report, Value};
use crate::symbolic::grammar as expr;
use crate::symbolic::postfix::Postfix;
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
    /// `points`: what the item is worth in `solve grade` (default 1).
    pub points: Option<f64>,
    /// `partial`: bands of partial credit, by increasing tolerance.
    pub partial: Vec<Band>,
}

/// A band of partial credit: an answer within `tolerance` (absolute, like the item's)
/// earns `points` (fewer than the item's).
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    pub tolerance: f64,
    pub points: f64,
}

impl Expectation {
    /// The points of a full answer.
    pub fn max_points(&self) -> f64 {
        self.points.unwrap_or(1.0)
    }
}

pub use crate::report::checks::CheckRow;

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
    flatten(table, "", tolerance, (&mut out, &mut Vec::new()), &err)?;
    if out.is_empty() {
        return Err(InputError {
            hint: Some(
                "write at least one `section.key = value` (the paths `--format json` lists)".into(),
            ),
            ..err(
                "expect",
                "there is nothing to check: no expectation (an empty block, or only \
                 `tolerance`)"
                    .into(),
            )
        });
    }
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

/// The factors read so far from one `[expect]` block, by text: a block repeats a few
/// factors (`m*l`, `1/l`) over many results, each read once.
type Factors = Vec<(String, Factor)>;

/// Appends the expectations of table `t` (at `prefix`) to `out.0`; `out.1` holds the
/// factors read so far.
fn flatten(
    t: &toml::Table,
    prefix: &str,
    tolerance: f64,
    out: (&mut Vec<Expectation>, &mut Factors),
    err: &ErrFn,
) -> Result<(), InputError> {
    let (out, factors) = out;
    for (k, v) in t {
        if prefix.is_empty() && k == "tolerance" {
            continue;
        }
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            [prefix, ".", k].concat()
        };
        match v {
            toml::Value::Table(inner) if inner.contains_key("value") => {
                out.push(expectation_table(inner, &path, tolerance, factors, err)?)
            }
            toml::Value::Table(inner) if inner.is_empty() => {
                return Err(err(
                    &format!("expect.{path}"),
                    "an empty table: nothing to compare".into(),
                ))
            }
            toml::Value::Table(inner) => {
                flatten(inner, &path, tolerance, (&mut *out, &mut *factors), err)?
            }
            _ if ungradable_value(v).is_some() => {
                let what = ungradable_value(v).unwrap_or_default();
                return Err(err(&format!("expect.{path}"), what));
            }
            _ => out.push(Expectation {
                path,
                value: v.clone(),
                factor: None,
                tolerance,
                note: None,
                span: None,
                points: None,
                partial: Vec::new(),
            }),
        }
    }
    Ok(())
}

/// One expectation written as a table: `{ value, factor, tolerance, note, compare,
/// known }`.
fn expectation_table(
    inner: &toml::Table,
    path: &str,
    tolerance: f64,
    factors: &mut Factors,
    err: &ErrFn,
) -> Result<Expectation, InputError> {
    let key = |k: &str| format!("expect.{path}.{k}");
    if let Some(what) = ungradable_value(&inner["value"]) {
        return Err(err(&key("value"), what));
    }
    let mut e = Expectation {
        path: path.to_string(),
        value: inner["value"].clone(),
        factor: None,
        tolerance,
        note: None,
        span: None,
        points: None,
        partial: Vec::new(),
    };
    let (mut span, mut known) = (false, None);
    for (ik, iv) in inner {
        match (ik.as_str(), iv) {
            ("value", _) => {}
            ("compare", toml::Value::String(c)) if c == "span" => span = true,
            ("compare", _) => {
                let m = "`compare` takes \"span\" (a basis with the same span)";
                return Err(err(&key("compare"), m.into()));
            }
            ("known", v) => known = Some(symbol_names(v).map_err(|m| err(&key("known"), m))?),
            ("factor", toml::Value::String(s)) => {
                e.factor = Some(read_factor(s, factors).map_err(|m| err(&key("factor"), m))?)
            }
            ("tolerance", x) => {
                e.tolerance = as_tolerance(x).map_err(|m| err(&key("tolerance"), m))?
            }
            ("note", toml::Value::String(s)) => e.note = Some(s.clone()),
            ("points", x) => e.points = Some(as_points(x).map_err(|m| err(&key("points"), m))?),
            ("partial", x) => e.partial = bands(x).map_err(|m| err(&key("partial"), m))?,
            (other, _) => {
                return Err(err(
                    &key(other),
                    format!(
                        "unknown key `{other}` in an expectation (known: {})",
                        EXPECTATION_KEYS.join(", ")
                    ),
                ))
            }
        }
    }
    e.span = span_comparison(span, known).map_err(|m| err(&key("known"), m))?;
    check_bands(&e).map_err(|m| err(&key("partial"), m))?;
    Ok(e)
}

/// [`Factor::parse`] of `text`, read once per block (`factors`).
fn read_factor(text: &str, factors: &mut Factors) -> Result<Factor, String> {
    if let Some((_, f)) = factors.iter().find(|(t, _)| t == text) {
        return Ok(f.clone());
    }
    let f = Factor::parse(text)?;
    factors.push((text.to_string(), f.clone()));
    Ok(f)
}

/// The `known` symbols of a `compare = "span"` expectation (`None`: compared by value);
/// `known` without `compare = "span"` is refused.
fn span_comparison(span: bool, known: Option<Vec<String>>) -> Result<Option<Vec<String>>, String> {
    match (span, known) {
        (true, known) => Ok(Some(known.unwrap_or_default())),
        (false, Some(k)) if !k.is_empty() => Err("`known` goes with compare = \"span\"".into()),
        (false, _) => Ok(None),
    }
}

/// Points: a finite number ≥ 0.
fn as_points(v: &toml::Value) -> Result<f64, String> {
    match v {
        toml::Value::Integer(_) | toml::Value::Float(_) => match as_f64(v) {
            Some(p) if p.is_finite() && p >= 0.0 => Ok(p),
            _ => Err("points must be a finite number ≥ 0".into()),
        },
        _ => Err("points must be a number".into()),
    }
}

/// `partial`: one band `{ tolerance, points }` or a list of them, sorted by tolerance.
fn bands(v: &toml::Value) -> Result<Vec<Band>, String> {
    let one = |b: &toml::Value| -> Result<Band, String> {
        let shape = || "a band is { tolerance = ..., points = ... }".to_string();
        let t = b.as_table().ok_or_else(shape)?;
        if t.len() != 2 {
            return Err(shape());
        }
        Ok(Band {
            tolerance: as_tolerance(t.get("tolerance").ok_or_else(shape)?)?,
            points: as_points(t.get("points").ok_or_else(shape)?)?,
        })
    };
    let mut out = match v {
        toml::Value::Array(a) if !a.is_empty() => a.iter().map(one).collect::<Result<_, _>>()?,
        toml::Value::Array(_) => return Err("an empty list of bands".into()),
        other => vec![one(other)?],
    };
    out.sort_by(|a: &Band, b: &Band| a.tolerance.total_cmp(&b.tolerance));
    Ok(out)
}

/// Each band is wider than the item's tolerance and worth less than the item, and a
/// wider band is worth less than a narrower one.
fn check_bands(e: &Expectation) -> Result<(), String> {
    let max = e.max_points();
    let mut last = (e.tolerance, max);
    for b in &e.partial {
        if b.tolerance <= last.0 || b.points >= last.1 {
            return Err(format!(
                "each band needs a tolerance above {} and fewer points than {} (bands                  widen as their points fall)",
                last.0, last.1
            ));
        }
        last = (b.tolerance, b.points);
    }
    Ok(())
}

/// An expected value that is not a finite number where it reads as one: a TOML `nan` or
/// `inf`, or a constant expression with no value (`"pi/0"`, `"1e999"`). Such a row could
/// never be graded, so it is bad input rather than a failure.
fn ungradable_value(v: &toml::Value) -> Option<String> {
    match v {
        toml::Value::Float(x) if !x.is_finite() => {
            Some("an expected value must be a finite number".into())
        }
        toml::Value::String(s) => {
            let Ok(e) = expr::parse(s) else {
                // A number literal beyond f64 ("1e999") reads as text otherwise.
                let beyond = s.trim().parse::<f64>().is_ok_and(|x| !x.is_finite());
                return beyond.then(|| {
                    format!(
                        "`{}` is beyond the largest number",
                        crate::problem::value::echo(s)
                    )
                });
            };
            if !e.symbols().is_empty() {
                return None;
            }
            match e.eval(&|_| None) {
                Ok(x) if x.is_finite() => None,
                Ok(_) => Some(format!(
                    "`{}` is not a finite number",
                    crate::problem::value::echo(s)
                )),
                Err(m) => Some(format!(
                    "`{}` has no value: {m}",
                    crate::problem::value::echo(s)
                )),
            }
        }
        toml::Value::Array(a) => {
            let lengths: Vec<usize> = a
                .iter()
                .filter_map(|r| r.as_array().map(Vec::len))
                .collect();
            if !lengths.is_empty()
                && (lengths.len() != a.len() || lengths.iter().any(|&n| n != lengths[0]))
            {
                return Some(
                    "a matrix needs rows of equal length (a ragged array cannot be compared)"
                        .into(),
                );
            }
            a.iter().find_map(ungradable_value)
        }
        _ => None,
    }
}

/// `known = [...]`: symbol names as strings.
fn symbol_names(v: &toml::Value) -> Result<Vec<String>, String> {
    let bad = || "`known` lists symbol names as strings".to_string();
    v.as_array()
        .ok_or_else(bad)?
        .iter()
        .map(|x| x.as_str().map(str::to_string).ok_or_else(bad))
        .collect()
}

/// The keys an expectation table may hold.
const EXPECTATION_KEYS: &[&str] = &[
    "value",
    "factor",
    "tolerance",
    "note",
    "compare",
    "known",
    "points",
    "partial",
];

/// Refuses expectations that cannot be compared with this report (bad input): a path
/// that names no result (the hint lists the nearest paths), a key of an expectation
/// table that is not one (`valu`), `compare = "span"` on a result that is not a list of
/// expressions, and a regressor `Y…` without the expected basis `a…` it goes with.
pub fn validate(report: &Report, exps: &[Expectation], file: &str) -> Result<(), InputError> {
    let err = |path: &str, message: String, hint: String| InputError {
        file: file.into(),
        key: format!("expect.{path}"),
        position: None,
        message,
        hint: Some(hint),
    };
    for e in exps {
        let Some(item) = report.item(&e.path) else {
            if not_computed(report, &e.path).is_some() {
                continue; // the check fails with the section's message
            }
            return Err(unknown_path(report, &e.path, &err));
        };
        if e.span.is_some() && !matches!(item.value, Value::ExprVector(_)) {
            return Err(err(
                &e.path,
                format!(
                    "compare = \"span\" compares lists of expressions; `{}` is a {}",
                    e.path,
                    item.value.kind().replace('_', " ")
                ),
                "remove `compare` (and `known`)".into(),
            ));
        }
        if let Some(a) = basis_path(report, &e.path) {
            if !exps.iter().any(|x| x.path == a) {
                return Err(err(
                    &e.path,
                    format!(
                        "a regressor is only defined with its coefficients: `{a}` is not expected"
                    ),
                    format!(
                        "add `{a}` (your basis, with compare = \"span\" if it may differ from \
                         the solver's): `{}` is checked as {} {a} with it",
                        e.path, e.path
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The message of the section a path names when its stage was not computed
/// ([`crate::report::Section::not_computed`]).
fn not_computed<'r>(report: &'r Report, path: &str) -> Option<&'r str> {
    let (sec, _) = path.split_once('.')?;
    report
        .sections
        .iter()
        .find(|s| s.id == sec)?
        .not_computed_message()
}

/// The error for an expectation path that names no result.
fn unknown_path(
    report: &Report,
    path: &str,
    err: &dyn Fn(&str, String, String) -> InputError,
) -> InputError {
    if let Some((item, key)) = path.rsplit_once('.') {
        if report.item(item).is_some() && EXPECTATION_KEYS.contains(&key) {
            return err(
                path,
                format!("the expectation of `{item}` has no `value`"),
                format!("write `{item} = {{ value = ..., {key} = ... }}` (is `value` misspelt?)"),
            );
        }
        if report.item(item).is_some() {
            let near = nearest(key, EXPECTATION_KEYS.iter().map(|k| k.to_string()), 1);
            return err(
                path,
                format!("`{key}` is not a key of an expectation (of `{item}`)"),
                format!(
                    "an expectation table takes {}; did you mean `{}`?",
                    EXPECTATION_KEYS.join(", "),
                    near.join("")
                ),
            );
        }
    }
    let near = nearest(path, report.items().map(|(p, _)| p), 3);
    err(
        path,
        format!("no result `{path}` in this report"),
        if near.is_empty() {
            "this report has no results to check".into()
        } else {
            format!(
                "the nearest results are {} (`--format json` lists every path)",
                near.iter()
                    .map(|p| format!("`{p}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        },
    )
}

/// The `k` candidates nearest to `word` by edit distance (ties in candidate order).
fn nearest(word: &str, candidates: impl Iterator<Item = String>, k: usize) -> Vec<String> {
    let mut scored: Vec<(usize, String)> =
        candidates.map(|c| (edit_distance(word, &c), c)).collect();
    scored.sort_by_key(|(d, _)| *d);
    scored.into_iter().take(k).map(|(_, c)| c).collect()
}

/// Levenshtein distance over characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diag = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let next = (diag + usize::from(ca != *cb))
                .min(row[j] + 1)
                .min(row[j + 1] + 1);
            diag = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

/// For a regressor item `section.Y<suffix>` (an expression matrix beside an expression
/// vector `section.a<suffix>`), the path of its coefficients.
fn basis_path(report: &Report, path: &str) -> Option<String> {
    let (sec, key) = path.split_once('.')?;
    let suffix = key.strip_prefix('Y')?;
    let a = format!("{sec}.a{suffix}");
    match (&report.item(path)?.value, &report.item(&a)?.value) {
        (Value::ExprMatrix(_), Value::ExprVector(_)) => Some(a),
        _ => None,
    }
}

/// Compares every expectation with the report (after [`validate`]).
pub fn check(report: &Report, exps: &[Expectation], digits: usize) -> Vec<CheckRow> {
    exps.iter()
        .map(|e| {
            let basis = basis_path(report, &e.path)
                .and_then(|a| exps.iter().find(|x| x.path == a).map(|x| (a, x)));
            check_one(report, e, basis, digits)
        })
        .collect()
}

/// The expected value as the check table prints it: a string as written, anything else
/// as TOML writes it.
fn short(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => {
            let mut out = String::new();
            match write_plain(other, &mut out) {
                Some(()) => out,
                None => other.to_string(),
            }
        }
    }
}

/// TOML's text of a value made of finite numbers, booleans and arrays of them (what
/// `toml::Value`'s `Display` writes, without building its document); `None` for any
/// other value.
fn write_plain(v: &toml::Value, out: &mut String) -> Option<()> {
    use std::fmt::Write as _;
    match v {
        toml::Value::Integer(i) => write!(out, "{i}").ok(),
        toml::Value::Float(x) if x.is_finite() => {
            // toml_write: `-0.0`/`0.0` for zeros, `.0` after an integral value.
            match (*x == 0.0, x % 1.0 == 0.0) {
                (true, _) if x.is_sign_negative() => out.push_str("-0.0"),
                (true, _) => out.push_str("0.0"),
                (false, true) => write!(out, "{x}.0").ok()?,
                (false, false) => write!(out, "{x}").ok()?,
            }
            Some(())
        }
        toml::Value::Boolean(b) => write!(out, "{b}").ok(),
        toml::Value::Array(a) => {
            out.push('[');
            for (i, x) in a.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                write_plain(x, out)?;
            }
            out.push(']');
            Some(())
        }
        _ => None,
    }
}

/// The failing row of an expectation whose path names no result: the message of its
/// section when that was not computed, else the list of the results.
fn missing(report: &Report, mut row: CheckRow) -> CheckRow {
    row.computed = "—".into();
    row.note = Some(match not_computed(report, &row.path) {
        Some(why) => why.to_string(),
        None => {
            let known: Vec<String> = report.items().map(|(p, _)| p).collect();
            format!("no result `{}` (results: {})", row.path, known.join(", "))
        }
    });
    row
}

fn check_one(
    report: &Report,
    e: &Expectation,
    basis: Option<(String, &Expectation)>,
    digits: usize,
) -> CheckRow {
    let mut row = CheckRow {
        path: e.path.clone(),
        expected: short(&e.value),
        computed: String::new(),
        difference: None,
        pass: false,
        note: None,
    };
    let Some(item) = report.item(&e.path) else {
        return missing(report, row);
    };
    if let Some(f) = &e.factor {
        row.expected.insert_str(0, &format::factor_prefix(f));
    }
    row.computed = format::factor_prefix(&item.factor);
    row.computed
        .push_str(&format::value_inline(&item.value, digits.max(6)));
    let mut notes = Vec::new();
    let factor_ok = factor_matches(e, item, &mut notes);
    let value_ok = match &item.value {
        v if v.is_numeric() || matches!(v, Value::Int(_)) => {
            numbers_match(e, v, &mut row.difference, &mut notes)
        }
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
        v => expressions_match(report, e, v, basis, &mut notes),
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

/// The factor: equal when one is expected; a numeric result's factor not expected is
/// noted (and passes).
fn factor_matches(e: &Expectation, item: &crate::report::Item, notes: &mut Vec<String>) -> bool {
    match &e.factor {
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
    }
}

/// Numbers: the same shape, and max |expected − computed| ≤ the tolerance (a finite
/// difference is recorded in `difference`).
fn numbers_match(
    e: &Expectation,
    v: &Value,
    difference: &mut Option<f64>,
    notes: &mut Vec<String>,
) -> bool {
    let Some((shape, xs)) = numbers(&e.value) else {
        notes.push("expected a number or an array of numbers".into());
        return false;
    };
    // A scalar stands for a vector of one entry (a one-joint robot).
    let one = shape.is_empty() && shape_of(v) == [1];
    if shape != shape_of(v) && !one {
        notes.push(format!(
            "shape differs: expected {}, computed {}",
            shape_text(&shape),
            shape_text(&shape_of(v))
        ));
        return false;
    }
    let d = max_difference(&xs, &v.flat_numbers());
    if d.is_finite() {
        *difference = Some(d);
    } else {
        notes.push("a value is not a finite number".into());
    }
    d <= e.tolerance
}

/// Expressions, lists and matrices of them: equal at random points, a list compared
/// as a basis with `compare = "span"`, a regressor with its basis.
fn expressions_match(
    report: &Report,
    e: &Expectation,
    v: &Value,
    basis: Option<(String, &Expectation)>,
    notes: &mut Vec<String>,
) -> bool {
    match v {
        Value::Expr(x) => expr_equal(&e.value, &x.infix, e.tolerance, notes),
        Value::ExprVector(v) if e.span.is_some() => {
            let known = e.span.as_deref().unwrap_or_default();
            let computed: Vec<&str> = v.iter().map(|x| x.infix.as_str()).collect();
            span_equal(&e.value, &computed, known, notes)
        }
        Value::ExprVector(v) => match &e.value {
            toml::Value::Array(a) if a.len() == v.len() => a
                .iter()
                .zip(v)
                .all(|(ev, x)| expr_equal(ev, &x.infix, e.tolerance, notes)),
            _ => {
                notes.push(format!("expected an array of {} expressions", v.len()));
                false
            }
        },
        Value::ExprMatrix(m) => match basis {
            Some((a_path, a)) => match report.item(&a_path).map(|i| &i.value) {
                Some(Value::ExprVector(computed_a)) => {
                    regressor_equal(&e.value, a, m, computed_a, notes)
                }
                _ => false,
            },
            None => expr_matrix_equal(&e.value, m, e.tolerance, notes),
        },
        _ => false,
    }
}

/// A matrix of expressions, entry by entry.
fn expr_matrix_equal(
    expected: &toml::Value,
    m: &[Vec<Expression>],
    tolerance: f64,
    notes: &mut Vec<String>,
) -> bool {
    let flat: Vec<&str> = m.iter().flatten().map(|x| x.infix.as_str()).collect();
    match expected {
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
                .all(|(ev, x)| expr_equal(ev, x, tolerance, notes))
        }
        _ => {
            notes.push("expected a matrix of expressions of the same shape".into());
            false
        }
    }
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

/// Pseudo-random sample values (xorshift64), reproducible from the seed.
struct Sampler(u64);

impl Sampler {
    /// A value in [lo, lo + 1).
    fn next(&mut self, lo: f64, steps: u64) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        lo + (self.0 % steps) as f64 / steps as f64
    }
}

/// The text of an expected expression: a string, or a number as TOML writes it.
fn expected_text(expected: &toml::Value) -> Option<String> {
    match expected {
        toml::Value::String(s) => Some(s.clone()),
        toml::Value::Integer(i) => Some(i.to_string()),
        toml::Value::Float(x) => Some(format!("{x:?}")),
        _ => None,
    }
}

/// An expected number and a computed exact number (their values, then their texts):
/// equal within the absolute `tolerance`.
fn numbers_equal(
    values: (Result<f64, String>, Result<f64, String>),
    (exp_text, computed_infix): (&str, &str),
    tolerance: f64,
    notes: &mut Vec<String>,
) -> bool {
    match values {
        (Ok(x), Ok(y)) if (x - y).abs() <= tolerance => true,
        (Ok(_), Ok(y)) if y.is_finite() => {
            notes.push(format!(
                "`{exp_text}` differs from `{computed_infix}` = {y} by more than {tolerance:e}"
            ));
            false
        }
        _ => {
            notes.push(format!("`{computed_infix}` is not a finite number"));
            false
        }
    }
}

/// Five random points (every symbol in [0.6, 1.6)) at which expressions are compared,
/// each the values of `names` in their (sorted) order.
fn random_points(names: &BTreeSet<String>) -> Vec<Vec<f64>> {
    let mut rng = Sampler(0x9e37_79b9_7f4a_7c15);
    (0..5)
        .map(|_| names.iter().map(|_| rng.next(0.6, 10_000)).collect())
        .collect()
}

/// Expressions evaluated at sample points of the symbols `names`: each compiled once
/// against them ([`Postfix`]: the tree evaluator's bits without a lookup by name at
/// every leaf), the tree evaluator asked only where the compiled form has no value,
/// for its message.
struct AtPoints<'a> {
    names: Vec<&'a str>,
    stack: Vec<f64>,
}

impl<'a> AtPoints<'a> {
    fn new(names: &'a BTreeSet<String>) -> Self {
        AtPoints {
            names: names.iter().map(String::as_str).collect(),
            stack: Vec::new(),
        }
    }

    fn compile(&self, ast: &expr::Ast) -> Option<Postfix> {
        Postfix::compile(ast, &self.names)
    }

    /// `ast` (compiled as `fast`) at the point `values`: [`expr::Ast::eval`]'s value or
    /// error.
    fn eval(
        &mut self,
        ast: &expr::Ast,
        fast: &Option<Postfix>,
        values: &[f64],
    ) -> Result<f64, String> {
        if let Some(v) = fast.as_ref().and_then(|p| p.eval(values, &mut self.stack)) {
            return Ok(v);
        }
        let names = &self.names;
        ast.eval(&|s| names.iter().position(|n| *n == s).map(|i| values[i]))
    }
}

/// The expression texts of an expected list (strings or integers), or a note.
fn expression_texts(v: &toml::Value) -> Result<Vec<String>, String> {
    let Some(a) = v.as_array() else {
        return Err("expected an array of expressions".into());
    };
    a.iter()
        .map(|x| match x {
            toml::Value::String(s) => Ok(s.clone()),
            toml::Value::Integer(i) => Ok(i.to_string()),
            _ => Err("expected an array of expression strings".into()),
        })
        .collect()
}

/// Parses expression texts, or says which one cannot be read.
fn parse_all<'a>(texts: impl Iterator<Item = &'a str>) -> Result<Vec<expr::Ast>, String> {
    texts
        .map(|t| expr::parse(t).map_err(|err| format!("cannot read `{t}`: {err}")))
        .collect()
}

/// Numerical rank (relative 1e-9) of a matrix of samples, or why it has none: a
/// non-finite sample, or singular values that do not converge. Columns are scaled to a
/// largest entry of 1 first (the rank is unchanged and the SVD cannot overflow).
fn rank(m: &nalgebra::DMatrix<f64>) -> Result<usize, String> {
    if m.ncols() == 0 || m.nrows() == 0 {
        return Ok(0);
    }
    if m.iter().any(|x| !x.is_finite()) {
        return Err("a coefficient is not a finite number at a sample point".into());
    }
    let mut m = m.clone();
    for mut c in m.column_iter_mut() {
        let s = c.amax();
        if s > 0.0 {
            c /= s;
        }
    }
    let sv = nalgebra::SVD::try_new_unordered(m, false, false, 5.0 * f64::EPSILON, 10_000)
        .map(|svd| svd.singular_values)
        .filter(|sv| sv.iter().all(|x| x.is_finite()))
        .ok_or("the rank of the sampled coefficients cannot be computed (no convergence)")?;
    let max = sv.max();
    Ok(sv.iter().filter(|s| **s > 1e-9 * max.max(1e-300)).count())
}

/// The expressions' values at `rows` random points (the `known` symbols held at one
/// random value), one column per expression.
fn samples(
    asts: &[expr::Ast],
    known: &[String],
    rows: usize,
    rng: &mut Sampler,
) -> Result<nalgebra::DMatrix<f64>, String> {
    let names: BTreeSet<String> = asts.iter().flat_map(|a| a.symbols()).collect();
    let fixed: BTreeMap<&str, f64> = known
        .iter()
        .map(|k| (k.as_str(), rng.next(0.5, 100_000)))
        .collect();
    let mut at = AtPoints::new(&names);
    let fast: Vec<Option<Postfix>> = asts.iter().map(|a| at.compile(a)).collect();
    let mut a = nalgebra::DMatrix::<f64>::zeros(rows, asts.len());
    for r in 0..rows {
        let values: Vec<f64> = names
            .iter()
            .map(|n| {
                let v = fixed.get(n.as_str()).copied();
                v.unwrap_or_else(|| rng.next(0.5, 100_000))
            })
            .collect();
        for (c, (ast, fast)) in asts.iter().zip(&fast).enumerate() {
            a[(r, c)] = at
                .eval(ast, fast, &values)
                .map_err(|err| format!("cannot evaluate: {err}"))?;
        }
    }
    Ok(a)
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
    match span_dimension(expected, computed, known) {
        Ok((dim, pa, pb)) => {
            let over = if known.is_empty() {
                String::new()
            } else {
                format!(" over Q({})", known.join(", "))
            };
            notes.push(format!(
                "compared as bases: same span{over} (dimension {dim}; {pa} expected, {pb} \
                 computed coefficients)"
            ));
            true
        }
        Err(note) => {
            notes.push(note);
            false
        }
    }
}

/// The common dimension of the two spans and the two list lengths, or why they differ.
fn span_dimension(
    expected: &toml::Value,
    computed: &[&str],
    known: &[String],
) -> Result<(usize, usize, usize), String> {
    let texts = expression_texts(expected)?;
    let asts = parse_all(
        texts
            .iter()
            .map(String::as_str)
            .chain(computed.iter().copied()),
    )?;
    let (pa, pb) = (texts.len(), computed.len());
    let rows = 3 * (pa + pb) + 8;
    let mut rng = Sampler(0x2545_f491_4f6c_dd1d);
    let mut dim = 0;
    for _ in 0..2 {
        let a = samples(&asts, known, rows, &mut rng)?;
        let ra = rank(&a.columns(0, pa).into_owned())?;
        let rb = rank(&a.columns(pa, pb).into_owned())?;
        let rab = rank(&a)?;
        if !(ra == rab && rb == rab) {
            return Err(format!(
                "spans differ: expected dimension {ra}, computed {rb}, together {rab}"
            ));
        }
        dim = ra;
    }
    Ok((dim, pa, pb))
}

/// A regressor checked with its basis: the expected Y (rows × the expected basis'
/// length) times the expected a equals the computed Y a entry by entry, at five random
/// points of every symbol (relative 1e-9 of Σ|Y_ij a_j|), and the two bases have the
/// same span (over the expected a's `known` symbols).
fn regressor_equal(
    expected: &toml::Value,
    basis: &Expectation,
    y: &[Vec<Expression>],
    a: &[Expression],
    notes: &mut Vec<String>,
) -> bool {
    let computed_a: Vec<&str> = a.iter().map(|x| x.infix.as_str()).collect();
    let known = basis.span.clone().unwrap_or_default();
    let result = span_dimension(&basis.value, &computed_a, &known).and_then(|_| {
        let exp_a = expression_texts(&basis.value)?;
        let exp_y = expected_matrix(expected, y.len(), exp_a.len())?;
        let left = products(&exp_y, &exp_a)?;
        let right = products(
            &y.iter()
                .map(|r| r.iter().map(|x| x.infix.clone()).collect())
                .collect::<Vec<_>>(),
            &computed_a.iter().map(|x| x.to_string()).collect::<Vec<_>>(),
        )?;
        same_functions(&left, &right, &basis.path)
    });
    match result {
        Ok(()) => {
            notes.push(format!(
                "checked with the expected basis `{}`: Y a equal as functions, same span",
                basis.path
            ));
            true
        }
        Err(note) => {
            notes.push(note);
            false
        }
    }
}

/// An expected matrix of expression texts with `rows` rows of `cols` entries.
fn expected_matrix(v: &toml::Value, rows: usize, cols: usize) -> Result<Vec<Vec<String>>, String> {
    let shape =
        || format!("expected a {rows}×{cols} matrix of expressions (one column per coefficient)");
    let m: Vec<Vec<String>> = v
        .as_array()
        .ok_or_else(shape)?
        .iter()
        .map(|r| expression_texts(r).map_err(|_| shape()))
        .collect::<Result<_, _>>()?;
    if m.len() != rows || m.iter().any(|r| r.len() != cols) {
        return Err(shape());
    }
    Ok(m)
}

/// The entries Σ_j Y_ij a_j of a product, each as the list of its terms (parsed).
fn products(y: &[Vec<String>], a: &[String]) -> Result<Vec<Vec<(expr::Ast, expr::Ast)>>, String> {
    let a = parse_all(a.iter().map(String::as_str))?;
    y.iter()
        .map(|row| {
            let row = parse_all(row.iter().map(String::as_str))?;
            Ok(row.into_iter().zip(a.iter().cloned()).collect())
        })
        .collect()
}

/// The compiled forms of each term's two factors, row by row.
fn compiled_terms(
    at: &AtPoints,
    rows: &[Vec<(expr::Ast, expr::Ast)>],
) -> Vec<Vec<(Option<Postfix>, Option<Postfix>)>> {
    rows.iter()
        .map(|row| {
            row.iter()
                .map(|(y, a)| (at.compile(y), at.compile(a)))
                .collect()
        })
        .collect()
}

/// Σ y a over the terms of a row at the point `values`, and Σ |y a|.
fn term_sum(
    at: &mut AtPoints,
    terms: &[(expr::Ast, expr::Ast)],
    fast: &[(Option<Postfix>, Option<Postfix>)],
    values: &[f64],
) -> Result<(f64, f64), String> {
    let mut value = |ast, fast, values| {
        at.eval(ast, fast, values)
            .map_err(|e| format!("cannot evaluate: {e}"))
    };
    terms
        .iter()
        .zip(fast)
        .try_fold((0.0, 0.0), |(s, m), ((y, a), (fy, fa))| {
            let t = value(y, fy, values)? * value(a, fa, values)?;
            Ok((s + t, m + t.abs()))
        })
}

/// Two lists of sums of products agree entry by entry at five random points.
fn same_functions(
    left: &[Vec<(expr::Ast, expr::Ast)>],
    right: &[Vec<(expr::Ast, expr::Ast)>],
    basis: &str,
) -> Result<(), String> {
    let names: BTreeSet<String> = left
        .iter()
        .chain(right)
        .flatten()
        .flat_map(|(y, a)| y.symbols().into_iter().chain(a.symbols()))
        .collect();
    let mut at = AtPoints::new(&names);
    let (fl, fr) = (compiled_terms(&at, left), compiled_terms(&at, right));
    for values in random_points(&names) {
        for (i, (l, r)) in left.iter().zip(right).enumerate() {
            let (x, sx) = term_sum(&mut at, &l[..], &fl[i], &values)?;
            let (y, sy) = term_sum(&mut at, &r[..], &fr[i], &values)?;
            if !(x.is_finite() && y.is_finite()) {
                return Err(format!(
                    "row {} of Y {basis} is not a finite number at a sample point",
                    i + 1
                ));
            }
            if (x - y).abs() > EXPRESSION_TOLERANCE * (1.0 + sx.max(sy)) {
                return Err(format!(
                    "Y {basis} differs from the computed Y a in row {} ({x} vs {y} at a sample point)",
                    i + 1
                ));
            }
        }
    }
    Ok(())
}

/// Expression equality at random points: both sides evaluated with the same random
/// values (in [0.6, 1.6]) for every symbol either uses, five times. An exact number (no
/// symbols on either side) expected as a TOML number is a number: equal within the
/// absolute `tolerance`, like every other number (`-(30 - sqrt(1203))/120` passes
/// `0.039` at 5e-4).
fn expr_equal(
    expected: &toml::Value,
    computed_infix: &str,
    tolerance: f64,
    notes: &mut Vec<String>,
) -> bool {
    let Some(exp_text) = expected_text(expected) else {
        notes.push("expected an expression string".into());
        return false;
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
    let mut at = AtPoints::new(&names);
    let (fa, fb) = (at.compile(&a), at.compile(&b));
    let number = matches!(expected, toml::Value::Integer(_) | toml::Value::Float(_));
    if number && names.is_empty() {
        let values = (at.eval(&a, &fa, &[]), at.eval(&b, &fb, &[]));
        return numbers_equal(values, (&exp_text, computed_infix), tolerance, notes);
    }
    for values in random_points(&names) {
        match (at.eval(&a, &fa, &values), at.eval(&b, &fb, &values)) {
            (Ok(x), Ok(y)) if !x.is_finite() || !y.is_finite() => {
                let which = if x.is_finite() {
                    computed_infix
                } else {
                    exp_text.as_str()
                };
                notes.push(format!(
                    "`{which}` is not a finite number at a sample point (beyond the range of \
                     f64 arithmetic)"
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

    #[test]
    fn an_exact_number_expected_as_a_number_is_compared_within_the_tolerance() {
        let mut notes = Vec::new();
        let x = "-(30 - sqrt(1203))/120"; // 0.0390357…
        assert!(expr_equal(&toml::Value::Float(0.039), x, 5e-4, &mut notes));
        assert!(!expr_equal(&toml::Value::Float(0.039), x, 1e-6, &mut notes));
        assert!(notes[0].contains("by more than 1e-6"), "{notes:?}");
        // As a string it is an expression: equal only to rounding.
        assert!(!expr_equal(
            &toml::Value::String("0.039".into()),
            x,
            5e-4,
            &mut notes
        ));
        // With a symbol, a number is compared at random points, whatever the tolerance.
        assert!(!expr_equal(
            &toml::Value::Float(1.0),
            "1 + 1e-6*m",
            1e-3,
            &mut notes
        ));
        assert!(!expr_equal(
            &toml::Value::Float(f64::NAN),
            "1",
            1e9,
            &mut notes
        ));
    }

    #[test]
    fn plain_values_are_written_as_toml_writes_them() {
        let t: toml::Table = toml::from_str(
            "a = [[-0.7071, 0, -0.7071], [2.1213, 1.4142, 0.7071]]\nb = 1e-4\nc = -0.0\n\
             d = 3.0\ne = [1e300, -2.5e-12, 12345678901234567890.0, true, []]\nf = 0\n\
             g = [[], [[1]], 0.1]\nh = 1.5e17\ni = -7\nj = false\n",
        )
        .unwrap();
        for (k, v) in &t {
            let mut out = String::new();
            assert_eq!(write_plain(v, &mut out), Some(()), "{k}");
            assert_eq!(out, v.to_string(), "{k}");
        }
        let s: toml::Table = toml::from_str("a = [\"x\", 1]\nb = { c = 1 }\nc = nan\n").unwrap();
        for (k, v) in &s {
            assert_eq!(write_plain(v, &mut String::new()), None, "{k}");
        }
    }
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
            "kin.nan = 0\nkin.v = [1, 0]\nkin.inf = 1e300\nkin.x = \"sqrt(-1 - q1^2)\"\n",
        )
        .unwrap();
        let rows = check(&r, &expectations(&t, "x").unwrap(), 4);
        for row in &rows {
            assert!(!row.pass, "{row:?}");
        }
        // An expected value that is not a finite number is bad input, not a failure.
        for text in [
            "kin.ok2 = { value = nan }\n",
            "kin.inf2 = inf\n",
            "kin.v = [1, -inf]\n",
            "kin.p = \"pi/0\"\n",
            "kin.p = \"1e999\"\n",
            "kin.J = [[1, 2], [3]]\n",
            "kin.J = [[1, 2], 3]\n",
        ] {
            let t: toml::Table = toml::from_str(text).unwrap();
            let e = expectations(&t, "x").unwrap_err();
            assert!(e.key.starts_with("expect.kin."), "{text}: {e}");
        }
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
    fn the_rank_never_panics_or_hangs() {
        use nalgebra::DMatrix;
        let m = |v: &[f64]| DMatrix::from_row_slice(v.len() / 2, 2, v);
        assert_eq!(rank(&m(&[1.0, 2.0, 2.0, 4.0, 3.0, 6.0])), Ok(1));
        assert_eq!(rank(&m(&[1e300, 1.0, 2e300, 3.0])), Ok(2));
        assert_eq!(rank(&m(&[0.0, 0.0, 0.0, 0.0])), Ok(0));
        assert_eq!(rank(&DMatrix::<f64>::zeros(3, 0)), Ok(0));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let e = rank(&m(&[1.0, bad, 2.0, 3.0])).unwrap_err();
            assert!(e.contains("not a finite number"), "{e}");
        }
    }

    #[test]
    fn points_and_bands_of_partial_credit_are_read_and_checked() {
        let read = |text: &str| {
            let t: toml::Table = toml::from_str(text).unwrap();
            expectations(&t, "x")
        };
        let e = read(
            "kin.J = { value = 1, points = 3, partial = [{ tolerance = 0.1, points = 1 }, \
             { tolerance = 1e-2, points = 2 }] }\n",
        )
        .unwrap();
        assert_eq!(e[0].max_points(), 3.0);
        // Sorted from the narrowest band.
        let tolerances: Vec<f64> = e[0].partial.iter().map(|b| b.tolerance).collect();
        assert_eq!(tolerances, [1e-2, 0.1]);
        assert_eq!(read("kin.ok = true\n").unwrap()[0].max_points(), 1.0);
        for (text, needle) in [
            ("kin.J = { value = 1, points = -1 }\n", "≥ 0"),
            (
                "kin.J = { value = 1, points = \"2\" }\n",
                "must be a number",
            ),
            (
                "kin.J = { value = 1, partial = { tolerance = 1e-5, points = 0.5 } }\n",
                "above",
            ),
            (
                "kin.J = { value = 1, partial = { tolerance = 1, points = 1 } }\n",
                "fewer points",
            ),
            (
                "kin.J = { value = 1, partial = { tolerance = 1 } }\n",
                "a band is",
            ),
            ("kin.J = { value = 1, partial = [] }\n", "empty list"),
            (
                "kin.J = { value = 1, points = 3, partial = [{ tolerance = 0.1, points = 2 }, \
                 { tolerance = 1e-2, points = 1 }] }\n",
                "fewer points",
            ),
        ] {
            let e = read(text).unwrap_err();
            assert!(e.key.starts_with("expect.kin.J."), "{text}: {e}");
            assert!(e.message.contains(needle), "{text}: {e}");
        }
    }

    #[test]
    fn nothing_vacuous_is_accepted() {
        for text in ["", "tolerance = 1e-3\n", "[kin]\nJ = {}\n", "[kin]\n"] {
            let t: toml::Table = toml::from_str(text).unwrap();
            let e = expectations(&t, "x").unwrap_err();
            assert!(e.message.contains("nothing to"), "{text:?}: {e}");
        }
    }

    #[test]
    fn paths_and_keys_are_validated_against_the_report() {
        let refuse = |text: &str| {
            let t: toml::Table = toml::from_str(text).unwrap();
            validate(&report(), &expectations(&t, "x").unwrap(), "x").unwrap_err()
        };
        let e = refuse("kin.JJ = 1\n");
        assert_eq!(e.key, "expect.kin.JJ");
        assert!(e.hint.unwrap().contains("`kin.J`"));
        let e = refuse("kin.J = { valu = 1 }\n");
        assert!(e.message.contains("`valu` is not a key"), "{e}");
        assert!(e.hint.unwrap().contains("did you mean `value`?"));
        let e = refuse("kin.J = { factor = \"l\", note = \"n\" }\n");
        assert!(e.message.contains("has no `value`"), "{e}");
        let e = refuse("kin.J = { compare = \"span\", value = [1] }\n");
        assert!(e.message.contains("lists of expressions"), "{e}");
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "ab"), 2);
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
