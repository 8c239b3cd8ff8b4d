//! `--format json`: the report serialized (serde) through the document types below, with
//! full-precision numbers. The JSON Schema of `solve-report/1` and `solve-batch/1` is
//! generated from these same types ([`schema`], `solve schema`, committed as
//! `docs/schema/solve-report-1.json`), so the documentation cannot drift from the output.
//!
//! Object keys are printed in alphabetical order (documents go through
//! [`serde_json::Value`], whose maps are sorted): the bytes are those of the hand-built
//! documents of earlier versions. Expressions carry `{text, infix, latex}`; `infix` is
//! plain `+ - * / ^` syntax that SymPy's `parse_expr` reads back. A breaking change of
//! these types bumps the schema version.

use super::checks::CheckRow;
use super::{Cell, Expression, Factor, Item, Report, Section, Table, TermCounts, Value};
use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::{Serialize, Serializer};
use serde_json::{json, Value as J};
use std::borrow::Cow;
use std::collections::BTreeMap;

/// The `schema` value of a report document.
pub const REPORT_SCHEMA: &str = "solve-report/1";
/// The `schema` value of a batch document.
pub const BATCH_SCHEMA: &str = "solve-batch/1";

/// A constant string field (`"schema": "solve-report/1"`), a `const` in the schema.
#[derive(Debug, Clone, Copy)]
pub struct Tag(pub &'static str);

impl Serialize for Tag {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.0)
    }
}

/// The tag of a report (or error) document.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ReportTag(Tag);

impl JsonSchema for ReportTag {
    fn schema_name() -> Cow<'static, str> {
        "ReportTag".into()
    }
    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({ "const": REPORT_SCHEMA })
    }
}

/// The tag of a batch document.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct BatchTag(Tag);

impl JsonSchema for BatchTag {
    fn schema_name() -> Cow<'static, str> {
        "BatchTag".into()
    }
    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({ "const": BATCH_SCHEMA })
    }
}

/// One file's report (`solve-report/1`).
#[derive(Debug, Serialize, JsonSchema)]
#[schemars(
    deny_unknown_fields,
    title = "solve-report/1: one problem file's report"
)]
pub struct ReportDoc<'a> {
    /// With `--check`: the comparison with the expected values.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub check: Option<CheckDoc<'a>>,
    /// The problem file as given on the command line (`<stdin>` for `-`).
    pub file: &'a str,
    /// Notes on assumptions and method.
    pub notes: &'a [String],
    pub schema: ReportTag,
    pub sections: Vec<SectionDoc<'a>>,
    /// The solver that ran (`redundancy`, `dynamic_model`, ...).
    pub solver: &'a str,
    /// In a batch: the file's exit status (0 solved or passed, 1 a check failed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub status: Option<u8>,
    /// Free symbols the results are parametric in.
    pub symbols: &'a [String],
    pub title: &'a str,
}

/// A file that could not be solved (bad input, unsolvable, an internal error).
#[derive(Debug, Serialize, JsonSchema)]
#[schemars(deny_unknown_fields)]
pub struct ErrorDoc<'a> {
    /// The whole message, as printed on standard error.
    pub error: &'a str,
    pub file: &'a str,
    pub schema: ReportTag,
    /// In a batch: the file's exit status (2).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub status: Option<u8>,
}

/// One run of a batch: a report or an error.
#[derive(Debug, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum RunDoc<'a> {
    Report(ReportDoc<'a>),
    Error(ErrorDoc<'a>),
}

/// Several files in one call (`solve-batch/1`), written one run at a time.
#[derive(Debug, Serialize, JsonSchema)]
#[schemars(deny_unknown_fields, title = "solve-batch/1: several problem files")]
pub struct BatchDoc<'a> {
    /// One run per file, in the order of the arguments, each with its `status`.
    pub runs: Vec<RunDoc<'a>>,
    pub schema: BatchTag,
}

/// A section of results.
#[derive(Debug, Serialize, JsonSchema)]
#[schemars(deny_unknown_fields)]
pub struct SectionDoc<'a> {
    /// Stable identifier, the first part of every item path.
    pub id: &'a str,
    pub items: Vec<ItemDoc<'a>>,
    pub notes: &'a [String],
    pub tables: Vec<TableDoc<'a>>,
    pub title: &'a str,
}

/// One named result.
#[derive(Debug, Serialize, JsonSchema)]
#[schemars(deny_unknown_fields)]
pub struct ItemDoc<'a> {
    /// The parametric factor of a numeric value (null for other kinds).
    pub factor: Option<FactorDoc>,
    pub key: &'a str,
    pub kind: Kind,
    /// How the course writes it (`J(q̄)`, `τ_A`).
    pub label: &'a str,
    /// `section.key`: the path `[expect]` and `--answers` use.
    pub path: String,
    /// The number of terms of each printed entry of an expression vector or matrix (in
    /// the value's shape), where the solver reports it (M, c, g of `dynamic_model`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub terms: Option<&'a TermCounts>,
    /// Unit of the numbers after the factor is applied, e.g. `N·m`.
    pub unit: Option<&'a str>,
    pub value: ValueDoc<'a>,
}

/// The kind of an item's value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    Scalar,
    Vector,
    Matrix,
    Integer,
    Boolean,
    Text,
    Expression,
    ExpressionVector,
    ExpressionMatrix,
}

/// An item's value: numbers, arrays of numbers (rows of a matrix), an integer, a
/// boolean, a text, or expressions.
#[derive(Debug, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum ValueDoc<'a> {
    Scalar(f64),
    Vector(&'a [f64]),
    Matrix(&'a [Vec<f64>]),
    Integer(i64),
    Boolean(bool),
    Text(&'a str),
    Expression(&'a Expression),
    ExpressionVector(&'a [Expression]),
    ExpressionMatrix(&'a [Vec<Expression>]),
}

/// A parametric factor: a monomial in the free symbols, or the statement that the
/// result is not one (all fields null, `monomial` false).
#[derive(Debug, Serialize, JsonSchema)]
#[schemars(deny_unknown_fields)]
pub struct FactorDoc {
    /// Symbol → exponent (`m·l²` is `{m: 1, l: 2}`; `{}` is the factor 1).
    pub exponents: Option<BTreeMap<String, f64>>,
    /// Infix that the expression grammar reads back: `m*l^2`.
    pub infix: Option<String>,
    pub monomial: bool,
    /// Course notation: `m·l²`.
    pub text: Option<String>,
}

/// A table of rows.
#[derive(Debug, Serialize, JsonSchema)]
#[schemars(deny_unknown_fields)]
pub struct TableDoc<'a> {
    pub columns: &'a [String],
    pub id: &'a str,
    pub rows: &'a [Vec<Cell>],
    pub title: &'a str,
}

/// What `--check` found: a row per expectation, or (`--allow-no-expect` on a file
/// without `[expect]`) `{checked: false, rows: []}`.
#[derive(Debug, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum CheckDoc<'a> {
    Checked {
        /// Every row passed.
        passed: bool,
        rows: &'a [CheckRow],
    },
    NotChecked {
        /// Always false: there was nothing to check.
        checked: bool,
        rows: [CheckRow; 0],
    },
}

impl<'a> ReportDoc<'a> {
    /// The document of a report, without `check` and `status`.
    pub fn new(r: &'a Report) -> Self {
        ReportDoc {
            check: None,
            file: &r.file,
            notes: &r.notes,
            schema: ReportTag(Tag(REPORT_SCHEMA)),
            sections: r.sections.iter().map(SectionDoc::new).collect(),
            solver: &r.solver,
            status: None,
            symbols: &r.symbols,
            title: &r.title,
        }
    }
}

impl<'a> ErrorDoc<'a> {
    pub fn new(file: &'a str, error: &'a str) -> Self {
        ErrorDoc {
            error,
            file,
            schema: ReportTag(Tag(REPORT_SCHEMA)),
            status: None,
        }
    }
}

impl<'a> SectionDoc<'a> {
    fn new(s: &'a Section) -> Self {
        SectionDoc {
            id: &s.id,
            items: s.items.iter().map(|i| ItemDoc::new(&s.id, i)).collect(),
            notes: &s.notes,
            tables: s.tables.iter().map(TableDoc::new).collect(),
            title: &s.title,
        }
    }
}

impl<'a> ItemDoc<'a> {
    fn new(section: &str, i: &'a Item) -> Self {
        ItemDoc {
            factor: i.value.is_numeric().then(|| FactorDoc::new(&i.factor)),
            key: &i.key,
            kind: Kind::of(&i.value),
            label: &i.label,
            path: format!("{section}.{}", i.key),
            terms: i.terms.as_ref(),
            unit: i.unit.as_deref(),
            value: ValueDoc::new(&i.value),
        }
    }
}

impl Kind {
    /// The kind of a value (its name is [`Value::kind`]).
    pub fn of(v: &Value) -> Kind {
        match v {
            Value::Scalar(_) => Kind::Scalar,
            Value::Vector(_) => Kind::Vector,
            Value::Matrix(_) => Kind::Matrix,
            Value::Int(_) => Kind::Integer,
            Value::Bool(_) => Kind::Boolean,
            Value::Text(_) => Kind::Text,
            Value::Expr(_) => Kind::Expression,
            Value::ExprVector(_) => Kind::ExpressionVector,
            Value::ExprMatrix(_) => Kind::ExpressionMatrix,
        }
    }
}

impl<'a> ValueDoc<'a> {
    pub fn new(v: &'a Value) -> Self {
        match v {
            Value::Scalar(x) => ValueDoc::Scalar(*x),
            Value::Vector(x) => ValueDoc::Vector(x),
            Value::Matrix(m) => ValueDoc::Matrix(m),
            Value::Int(i) => ValueDoc::Integer(*i),
            Value::Bool(b) => ValueDoc::Boolean(*b),
            Value::Text(t) => ValueDoc::Text(t),
            Value::Expr(e) => ValueDoc::Expression(e),
            Value::ExprVector(v) => ValueDoc::ExpressionVector(v),
            Value::ExprMatrix(m) => ValueDoc::ExpressionMatrix(m),
        }
    }
}

impl FactorDoc {
    fn new(f: &Factor) -> Self {
        match f.exponents() {
            None => FactorDoc {
                exponents: None,
                infix: None,
                monomial: false,
                text: None,
            },
            Some(e) => FactorDoc {
                exponents: Some(e),
                infix: Some(f.infix()),
                monomial: true,
                text: Some(f.text()),
            },
        }
    }
}

impl<'a> TableDoc<'a> {
    fn new(t: &'a Table) -> Self {
        TableDoc {
            columns: &t.columns,
            id: &t.id,
            rows: &t.rows,
            title: &t.title,
        }
    }
}

impl<'a> CheckDoc<'a> {
    /// The check of `rows` (`None`: the file had nothing to check).
    pub fn new(rows: Option<&'a [CheckRow]>) -> Self {
        match rows {
            Some(rows) => CheckDoc::Checked {
                passed: rows.iter().all(|r| r.pass),
                rows,
            },
            None => CheckDoc::NotChecked {
                checked: false,
                rows: [],
            },
        }
    }
}

/// Any document as a JSON value (keys sorted). Serializing these types cannot fail
/// (string keys, no maps of other keys); a failure would print an internal error.
pub fn to_value<T: Serialize>(doc: &T) -> J {
    serde_json::to_value(doc)
        .unwrap_or_else(|e| json!({ "error": format!("internal: cannot serialize: {e}") }))
}

/// The report as a JSON value.
pub fn to_json(r: &Report) -> J {
    to_value(&ReportDoc::new(r))
}

/// A value as JSON: numbers, arrays, strings, or expression objects.
pub fn value(v: &Value) -> J {
    to_value(&ValueDoc::new(v))
}

/// The JSON Schema (draft 2020-12) of every document `--format json` prints: a
/// `solve-report/1` report or error, or a `solve-batch/1` batch.
pub fn schema() -> J {
    /// The root: one of the three documents.
    #[derive(JsonSchema)]
    #[serde(untagged)]
    #[allow(dead_code)] // only its schema is used
    enum Document<'a> {
        Report(ReportDoc<'a>),
        Error(ErrorDoc<'a>),
        Batch(BatchDoc<'a>),
    }
    let mut s = schemars::schema_for!(Document<'static>);
    s.insert(
        "title".into(),
        json!("solve --format json: solve-report/1 and solve-batch/1"),
    );
    s.to_value()
}

/// A `solve-batch/1` document `{runs: [...], schema}` written one run at a time, so
/// that a batch never holds more than one report: the text is byte-identical to
/// pretty-printing the whole document at once (keys sorted, two-space indent).
#[derive(Debug, Default)]
pub struct Batch {
    runs: usize,
}

impl Batch {
    /// The text before the first run.
    pub fn open(&self) -> &'static str {
        "{\n  \"runs\": [\n"
    }

    /// One run's document, indented into the `runs` array.
    pub fn run(&mut self, doc: &J) -> String {
        let text = serde_json::to_string_pretty(doc).unwrap_or_else(|e| {
            serde_json::to_string_pretty(&json!({ "error": format!("internal: {e}") }))
                .unwrap_or_default()
        });
        let mut out = String::from(if self.runs == 0 { "" } else { ",\n" });
        self.runs += 1;
        let indented: Vec<String> = text.lines().map(|l| format!("    {l}")).collect();
        out.push_str(&indented.join("\n"));
        out
    }

    /// The whole document of a batch without runs (an empty `--files-from` list).
    pub fn empty(&self) -> &'static str {
        "{\n  \"runs\": [],\n  \"schema\": \"solve-batch/1\"\n}\n"
    }

    /// The text after the last run (a batch has at least one).
    pub fn close(&self) -> &'static str {
        "\n  ],\n  \"schema\": \"solve-batch/1\"\n}\n"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_streamed_batch_equals_the_whole_document() {
        let runs = vec![
            json!({"schema": "solve-report/1", "file": "a", "sections": [], "x": [1.5, [2]]}),
            json!({"file": "b", "error": "line 1\nline 2", "status": 2}),
        ];
        let whole = serde_json::to_string_pretty(&json!({
            "schema": "solve-batch/1",
            "runs": runs,
        }))
        .unwrap()
            + "\n";
        let mut b = Batch::default();
        let mut text = b.open().to_string();
        for r in &runs {
            text.push_str(&b.run(r));
        }
        text.push_str(b.close());
        assert_eq!(text, whole);
    }

    #[test]
    fn kinds_are_named_as_values_name_them() {
        let e = Expression {
            text: "x".into(),
            infix: "x".into(),
            latex: "x".into(),
        };
        for v in [
            Value::Scalar(1.0),
            Value::Vector(vec![]),
            Value::Matrix(vec![]),
            Value::Int(1),
            Value::Bool(true),
            Value::Text(String::new()),
            Value::Expr(e.clone()),
            Value::ExprVector(vec![e.clone()]),
            Value::ExprMatrix(vec![vec![e]]),
        ] {
            assert_eq!(to_value(&Kind::of(&v)), json!(v.kind()));
        }
    }

    #[test]
    fn the_factor_of_a_non_monomial_is_all_null() {
        let f = to_value(&FactorDoc::new(&Factor::NotMonomial));
        assert_eq!(
            f,
            json!({"text": null, "infix": null, "exponents": null, "monomial": false})
        );
    }
}
