//! The gradebook's rows and its three formats, written one student at a time: CSV (a
//! header, then a line per row), JSON (`solve-gradebook/1`, the bytes of the whole
//! document pretty-printed with sorted keys, as `--format json` prints reports) and
//! Markdown (a table per student).
//!
//! Each student has a row per item asked, a row per answer to something not asked
//! (`extra`, no points), one row per exercise whose answers cannot be read
//! (`malformed`, no points out of the exercise's), then a total row (CSV and Markdown;
//! `points` and `max_points` of the student object in JSON).

use super::mark::Graded;
use super::rubric::Exercise;
use crate::cli::GradeFormat;
use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::Serialize;
use std::borrow::Cow;

/// The `schema` value of a gradebook.
pub const GRADEBOOK_SCHEMA: &str = "solve-gradebook/1";

/// How an item was marked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Within the item's tolerance: full points.
    Pass,
    /// Outside the tolerance but within a band of partial credit: the band's points.
    Partial,
    /// Wrong: no points.
    Fail,
    /// Not answered (no answers file, or no such key in it): no points.
    Missing,
    /// The answers file of this exercise cannot be read: no points.
    Malformed,
    /// An answer to something not asked: not graded.
    Extra,
}

impl Status {
    fn name(self) -> &'static str {
        match self {
            Status::Pass => "pass",
            Status::Partial => "partial",
            Status::Fail => "fail",
            Status::Missing => "missing",
            Status::Malformed => "malformed",
            Status::Extra => "extra",
        }
    }
}

/// One row of a student's gradebook.
#[derive(Debug, Clone, Serialize, JsonSchema)]
#[schemars(deny_unknown_fields)]
pub struct Row {
    /// The computed value (the solver's), as text.
    pub expected: Option<String>,
    /// The student's answer, as text.
    pub given: Option<String>,
    /// Largest absolute difference, for numbers.
    pub difference: Option<f64>,
    /// The report path `section.key` (empty on a malformed row).
    pub item: String,
    /// The points of a full answer.
    pub max_points: f64,
    /// Why it failed, what was missing, what could not be read.
    pub note: Option<String>,
    /// Full points.
    pub pass: bool,
    pub points: f64,
    /// The problem file's name without `.toml`.
    pub problem: String,
    pub status: Status,
}

impl Row {
    pub fn new(problem: &str, item: &str, status: Status, points: f64, max: f64) -> Row {
        Row {
            expected: None,
            given: None,
            difference: None,
            item: item.into(),
            max_points: max,
            note: None,
            pass: status == Status::Pass,
            points,
            problem: problem.into(),
            status,
        }
    }

    pub fn values(
        mut self,
        expected: Option<String>,
        given: Option<String>,
        d: Option<f64>,
    ) -> Row {
        (self.expected, self.given, self.difference) = (expected, given, d);
        self
    }

    pub fn note(mut self, note: String) -> Row {
        self.note = Some(note);
        self
    }
}

/// One student's part of the JSON gradebook.
#[derive(Debug, Serialize, JsonSchema)]
#[schemars(deny_unknown_fields)]
pub struct StudentDoc<'a> {
    /// The total out of every exercise's points.
    pub max_points: f64,
    pub points: f64,
    pub rows: &'a [Row],
    /// The student's name (a folder or file name in the answers folder).
    pub student: &'a str,
}

/// One exercise of the gradebook.
#[derive(Debug, Serialize, JsonSchema)]
#[schemars(deny_unknown_fields)]
pub struct ProblemDoc<'a> {
    /// The problem file as given.
    pub file: &'a str,
    /// The items asked (the paths of its [expect] block).
    pub items: Vec<&'a str>,
    pub max_points: f64,
    /// The name answers go by: the file's name without `.toml`.
    pub problem: &'a str,
}

/// The tag of a gradebook.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct GradebookTag(&'static str);

impl JsonSchema for GradebookTag {
    fn schema_name() -> Cow<'static, str> {
        "GradebookTag".into()
    }
    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({ "const": GRADEBOOK_SCHEMA })
    }
}

/// The whole document (its schema; the output is written one student at a time).
#[derive(Debug, Serialize, JsonSchema)]
#[schemars(
    deny_unknown_fields,
    title = "solve-gradebook/1: the gradebook of `solve grade --format json`"
)]
pub struct Gradebook<'a> {
    pub problems: Vec<ProblemDoc<'a>>,
    pub schema: GradebookTag,
    /// One per student, in the order of their names.
    pub students: Vec<StudentDoc<'a>>,
}

/// The JSON Schema (draft 2020-12) of `solve grade --format json`.
pub fn schema() -> serde_json::Value {
    schemars::schema_for!(Gradebook<'static>).to_value()
}

/// Writes a gradebook in one format, one student at a time.
pub struct Writer<'a> {
    format: GradeFormat,
    exercises: &'a [Exercise],
    students: usize,
}

impl<'a> Writer<'a> {
    pub fn new(format: GradeFormat, exercises: &'a [Exercise]) -> Writer<'a> {
        Writer {
            format,
            exercises,
            students: 0,
        }
    }

    /// The text before the first student.
    pub fn head(&self) -> String {
        match self.format {
            GradeFormat::Csv => format!("{}\n", CSV_COLUMNS.join(",")),
            GradeFormat::Json => {
                let problems = pretty(&self.problems()).replace('\n', "\n  ");
                // Concatenated, not formatted: the braces of the JSON stay plain text.
                ["{\n  \"problems\": ", &problems, ",\n  \"schema\": \""].concat()
                    + GRADEBOOK_SCHEMA
                    + "\",\n  \"students\": ["
            }
            GradeFormat::Markdown => markdown_head(&self.problems()),
        }
    }

    fn problems(&self) -> Vec<ProblemDoc<'a>> {
        self.exercises
            .iter()
            .map(|e| ProblemDoc {
                file: &e.file,
                items: e.items.iter().map(|i| i.path.as_str()).collect(),
                max_points: e.max_points(),
                problem: &e.id,
            })
            .collect()
    }

    /// One student's rows and total.
    pub fn student(&mut self, g: &Graded) -> String {
        let max: f64 = self.exercises.iter().map(Exercise::max_points).sum();
        let points: f64 = g.rows.iter().map(|r| r.points).sum();
        let first = self.students == 0;
        self.students += 1;
        match self.format {
            GradeFormat::Csv => csv_student(g, points, max),
            GradeFormat::Json => {
                let doc = StudentDoc {
                    max_points: max,
                    points: rounded(points),
                    rows: &g.rows,
                    student: &g.student,
                };
                let text = pretty(&doc).replace('\n', "\n    ");
                format!("{}\n    {text}", if first { "" } else { "," })
            }
            GradeFormat::Markdown => markdown_student(g, points, max),
        }
    }

    /// The text after the last student.
    pub fn end(&self) -> String {
        match self.format {
            GradeFormat::Json if self.students == 0 => "]\n}\n".into(),
            GradeFormat::Json => "\n  ]\n}\n".into(),
            _ => String::new(),
        }
    }
}

/// Pretty JSON with sorted keys (through [`serde_json::Value`]); never NaN (no
/// number in a row is computed from a non-finite one).
fn pretty(v: &impl Serialize) -> String {
    serde_json::to_value(v)
        .and_then(|v| serde_json::to_string_pretty(&v))
        .unwrap_or_default()
}

/// Sums of points without the noise of binary fractions (0.1 + 0.2).
fn rounded(x: f64) -> f64 {
    (x * 1e9).round() / 1e9
}

/// A number as short text: `2`, `0.5`, `1.25`.
fn num(x: f64) -> String {
    let s = format!("{:.6}", rounded(x));
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

/// A difference: three significant digits, `1.23e-5`.
fn difference(d: Option<f64>) -> String {
    d.map_or(String::new(), |d| format!("{d:.2e}"))
}

/// How many rows of each status, e.g. `3 pass, 1 missing`.
fn counts(g: &Graded) -> String {
    let all = [
        Status::Pass,
        Status::Partial,
        Status::Fail,
        Status::Missing,
        Status::Malformed,
        Status::Extra,
    ];
    all.iter()
        .map(|s| (s, g.rows.iter().filter(|r| r.status == *s).count()))
        .filter(|(_, n)| *n > 0)
        .map(|(s, n)| format!("{n} {}", s.name()))
        .collect::<Vec<_>>()
        .join(", ")
}

const CSV_COLUMNS: [&str; 11] = [
    "student",
    "problem",
    "item",
    "status",
    "pass",
    "points",
    "max_points",
    "expected",
    "given",
    "difference",
    "note",
];

/// A CSV field, quoted when it holds a comma, a quote or a line break (RFC 4180). A
/// field that a spreadsheet would run as a formula (it starts with `=`, `+`, `-`, `@`,
/// a tab or a carriage return and is not a number: a student's text answer
/// `=HYPERLINK(…)`) gets a leading `'`, as OWASP advises against CSV injection.
fn csv_field(s: &str) -> String {
    let formula = s.starts_with(['=', '+', '-', '@', '\t', '\r']) && s.parse::<f64>().is_err();
    let s = if formula {
        format!("'{s}")
    } else {
        s.to_string()
    };
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s
    }
}

fn csv_student(g: &Graded, points: f64, max: f64) -> String {
    let mut out = String::new();
    let mut line = |fields: [String; 11]| {
        let cells: Vec<String> = fields.iter().map(|f| csv_field(f)).collect();
        out.push_str(&cells.join(","));
        out.push('\n');
    };
    for r in &g.rows {
        line([
            g.student.clone(),
            r.problem.clone(),
            r.item.clone(),
            r.status.name().into(),
            r.pass.to_string(),
            num(r.points),
            num(r.max_points),
            r.expected.clone().unwrap_or_default(),
            r.given.clone().unwrap_or_default(),
            difference(r.difference),
            one_line(r.note.as_deref().unwrap_or("")),
        ]);
    }
    let total = ["", "total", "", ""].map(String::from);
    let [problem, item, status, pass] = total;
    line([
        g.student.clone(),
        problem,
        item,
        status,
        pass,
        num(points),
        num(max),
        String::new(),
        String::new(),
        String::new(),
        counts(g),
    ]);
    out
}

/// A message on one line: its lines (an error and its hint) joined by `; `.
fn one_line(s: &str) -> String {
    s.lines().map(str::trim).collect::<Vec<_>>().join("; ")
}

/// A Markdown table cell on one line, `|` escaped.
fn md(s: &str) -> String {
    one_line(s).replace('|', "\\|")
}

fn markdown_head(problems: &[ProblemDoc]) -> String {
    let mut out = String::from(
        "# Gradebook\n\n| problem | file | items | points |\n| --- | --- | --- | --- |\n",
    );
    for p in problems {
        out.push_str(&format!(
            "| {} | {} | {} | {} |\n",
            md(p.problem),
            md(p.file),
            p.items.len(),
            num(p.max_points)
        ));
    }
    out
}

fn markdown_student(g: &Graded, points: f64, max: f64) -> String {
    let mut out = format!(
        "\n## {}: {} / {} points\n\n{}\n\n| problem | item | status | points | expected | \
         given | difference | note |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n",
        md(&g.student),
        num(points),
        num(max),
        counts(g)
    );
    for r in &g.rows {
        out.push_str(&format!(
            "| {} | {} | {} | {} / {} | {} | {} | {} | {} |\n",
            md(&r.problem),
            md(&r.item),
            r.status.name(),
            num(r.points),
            num(r.max_points),
            md(r.expected.as_deref().unwrap_or("")),
            md(r.given.as_deref().unwrap_or("")),
            difference(r.difference),
            md(r.note.as_deref().unwrap_or("")),
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_fields_are_quoted_and_never_run_as_formulas() {
        assert_eq!(csv_field("plain"), "plain");
        assert_eq!(csv_field("[1, 2]"), "\"[1, 2]\"");
        assert_eq!(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(csv_field("-2.5"), "-2.5");
        assert_eq!(csv_field("=1+1"), "'=1+1");
        assert_eq!(csv_field("@SUM(A1)"), "'@SUM(A1)");
        assert_eq!(csv_field("-cmd|x"), "'-cmd|x");
        assert_eq!(
            csv_field("=HYPERLINK(\"x\", 1)"),
            "\"'=HYPERLINK(\"\"x\"\", 1)\""
        );
    }

    #[test]
    fn numbers_print_short() {
        assert_eq!(num(2.0), "2");
        assert_eq!(num(0.1 + 0.2), "0.3");
        assert_eq!(num(1.25), "1.25");
        assert_eq!(num(-0.0), "0");
        assert_eq!(difference(Some(4.2134e-3)), "4.21e-3");
    }
}
