//! Marks one student: a row per item asked (pass, partial, fail or missing), a row per
//! answer to something not asked (extra, not graded), and one row for an answers file
//! that cannot be read (malformed, no points).
//!
//! An answer is compared with the computed value as `--check --answers` does, with
//! the rubric's tolerance (a student's own `tolerance`, `points` or `partial` is not
//! used). A numeric answer that fails is compared again with each band of `partial`
//! credit, from the narrowest: within a band (and right in every other respect, its
//! shape and factor) it earns that band's points.

use super::answers::{Answers, Student};
use super::book::{Row, Status};
use super::rubric::Exercise;
use solve::check::{self, CheckRow, Expectation};

/// A student's rows, in the order of the exercises.
pub struct Graded {
    pub student: String,
    pub rows: Vec<Row>,
}

impl Graded {
    /// 1 when an answers file is malformed, else 0.
    pub fn status(&self) -> u8 {
        u8::from(self.rows.iter().any(|r| r.status == Status::Malformed))
    }
}

/// Grades every exercise of one student; a panic becomes a malformed row.
pub fn student(s: &Student, exercises: &[Exercise]) -> Graded {
    let rows = crate::guarded(|| {
        let source = s.open();
        exercises
            .iter()
            .flat_map(|e| exercise(e, source.answers(&e.id)))
            .collect()
    });
    let rows = rows.unwrap_or_else(|what| {
        let name = format!("student {}", s.name);
        let note = crate::panicked(&name, &what, "these answers");
        vec![Row::new("", "", Status::Malformed, 0.0, 0.0).note(note)]
    });
    Graded {
        student: s.name.clone(),
        rows,
    }
}

/// The rows of one exercise.
fn exercise(ex: &Exercise, answers: Answers) -> Vec<Row> {
    let (file, table) = match answers {
        Answers::Given(file, table) => (file, table),
        Answers::Missing(why) => {
            return ex
                .items
                .iter()
                .map(|item| missing(ex, item).note(format!("no answer: {why}")))
                .collect()
        }
        Answers::Malformed(why) => return vec![malformed(ex, why)],
    };
    match check::expectations(&table, &file) {
        Ok(given) => graded(ex, &file, given),
        Err(e) => vec![malformed(ex, e.to_string())],
    }
}

fn malformed(ex: &Exercise, why: String) -> Row {
    Row::new(&ex.id, "", Status::Malformed, 0.0, ex.max_points()).note(why)
}

fn missing(ex: &Exercise, item: &Expectation) -> Row {
    Row::new(&ex.id, &item.path, Status::Missing, 0.0, item.max_points())
}

/// The rows of an answers file that could be read.
fn graded(ex: &Exercise, file: &str, given: Vec<Expectation>) -> Vec<Row> {
    let rubric = |path: &str| ex.items.iter().find(|i| i.path == path);
    let (asked, extra): (Vec<Expectation>, Vec<Expectation>) =
        given.into_iter().partition(|g| rubric(&g.path).is_some());
    let asked: Vec<Expectation> = asked
        .into_iter()
        .map(|mut g| {
            g.tolerance = rubric(&g.path).map_or(g.tolerance, |i| i.tolerance);
            g
        })
        .collect();
    if let Err(e) = check::validate(&ex.report, &asked, file) {
        return vec![malformed(ex, e.to_string())];
    }
    let checked = check::check(&ex.report, &asked, 6);
    let mut rows: Vec<Row> = ex
        .items
        .iter()
        .map(
            |item| match asked.iter().position(|g| g.path == item.path) {
                Some(k) => scored(ex, item, &asked[k], &checked[k]),
                None => missing(ex, item).note("no answer".into()),
            },
        )
        .collect();
    rows.extend(extra.iter().map(|g| {
        let what = match ex.report.item(&g.path) {
            Some(_) => "not asked: not graded",
            None => "not asked, and no result of this problem: not graded",
        };
        Row::new(&ex.id, &g.path, Status::Extra, 0.0, 0.0)
            .values(None, Some(short(&g.value)), None)
            .note(what.into())
    }));
    rows
}

/// An answer's row: full points when it passes, else the points of the narrowest band
/// of partial credit it passes in.
fn scored(ex: &Exercise, item: &Expectation, answer: &Expectation, row: &CheckRow) -> Row {
    let (status, points) = if row.pass {
        (Status::Pass, item.max_points())
    } else {
        band(ex, item, answer, row).map_or((Status::Fail, 0.0), |p| (Status::Partial, p))
    };
    let r = Row::new(&ex.id, &item.path, status, points, item.max_points()).values(
        Some(row.computed.clone()),
        Some(row.expected.clone()),
        row.difference,
    );
    match &row.note {
        Some(n) => r.note(n.clone()),
        None => r,
    }
}

/// The points of the narrowest band the answer passes in (numbers only).
fn band(ex: &Exercise, item: &Expectation, answer: &Expectation, row: &CheckRow) -> Option<f64> {
    let d = row.difference?;
    item.partial
        .iter()
        .filter(|b| d <= b.tolerance)
        .find(|b| {
            let wider = Expectation {
                tolerance: b.tolerance,
                ..answer.clone()
            };
            check::check(&ex.report, &[wider], 6)
                .first()
                .is_some_and(|r| r.pass)
        })
        .map(|b| b.points)
}

fn short(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}
