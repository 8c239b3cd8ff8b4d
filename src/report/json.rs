//! `--format json`: one JSON document per report, with full-precision numbers.
//!
//! Schema `solve-report/1` (stable; documented in the README):
//! `{schema, file, title, solver, symbols, sections: [{id, title, items: [{path, key,
//! label, kind, value, factor: {text, infix, exponents} | null, unit}], tables: [{id,
//! title, columns, rows}], notes}], notes}`. Expressions carry `{text, infix, latex}`;
//! `infix` is plain `+ - * / ^` syntax that SymPy's `parse_expr` reads back.

use super::{Cell, Expression, Factor, Report, Value};
use serde_json::{json, Map, Value as J};

/// The report as a JSON value.
pub fn to_json(r: &Report) -> J {
    let sections: Vec<J> = r
        .sections
        .iter()
        .map(|s| {
            let items: Vec<J> = s
                .items
                .iter()
                .map(|i| {
                    json!({
                        "path": format!("{}.{}", s.id, i.key),
                        "key": i.key,
                        "label": i.label,
                        "kind": i.value.kind(),
                        "value": value(&i.value),
                        "factor": factor(&i.factor, i.value.is_numeric()),
                        "unit": i.unit,
                    })
                })
                .collect();
            let tables: Vec<J> = s
                .tables
                .iter()
                .map(|t| {
                    json!({
                        "id": t.id,
                        "title": t.title,
                        "columns": t.columns,
                        "rows": t.rows.iter().map(|row| row.iter().map(cell).collect::<Vec<_>>()).collect::<Vec<_>>(),
                    })
                })
                .collect();
            json!({"id": s.id, "title": s.title, "items": items, "tables": tables, "notes": s.notes})
        })
        .collect();
    json!({
        "schema": "solve-report/1",
        "file": r.file,
        "title": r.title,
        "solver": r.solver,
        "symbols": r.symbols,
        "sections": sections,
        "notes": r.notes,
    })
}

fn num(x: f64) -> J {
    serde_json::Number::from_f64(x).map_or(J::Null, J::Number)
}

fn expr(e: &Expression) -> J {
    json!({"text": e.text, "infix": e.infix, "latex": e.latex})
}

/// A value as JSON: numbers, arrays, strings, or expression objects.
pub fn value(v: &Value) -> J {
    match v {
        Value::Scalar(x) => num(*x),
        Value::Vector(xs) => J::Array(xs.iter().map(|x| num(*x)).collect()),
        Value::Matrix(m) => J::Array(
            m.iter()
                .map(|r| J::Array(r.iter().map(|x| num(*x)).collect()))
                .collect(),
        ),
        Value::Int(i) => json!(i),
        Value::Bool(b) => json!(b),
        Value::Text(t) => json!(t),
        Value::Expr(e) => expr(e),
        Value::ExprVector(v) => J::Array(v.iter().map(expr).collect()),
        Value::ExprMatrix(m) => J::Array(
            m.iter()
                .map(|r| J::Array(r.iter().map(expr).collect()))
                .collect(),
        ),
    }
}

fn factor(f: &Factor, numeric: bool) -> J {
    if !numeric {
        return J::Null;
    }
    match f.exponents() {
        None => json!({"text": null, "infix": null, "exponents": null, "monomial": false}),
        Some(e) => {
            let mut m = Map::new();
            for (k, v) in e {
                m.insert(k, num(v));
            }
            json!({"text": f.text(), "infix": f.infix(), "exponents": m, "monomial": true})
        }
    }
}

fn cell(c: &Cell) -> J {
    match c {
        Cell::Num(x) => num(*x),
        Cell::Text(t) => json!(t),
    }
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
}
