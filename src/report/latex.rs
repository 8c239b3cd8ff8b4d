//! `--format latex`: each result as a display equation; expressions use the LaTeX the
//! symbolic core prints, matrices use `pmatrix`.

use super::format::num;
use super::{Item, RenderOptions, Report, Value};

/// Renders the report as a LaTeX fragment (no preamble).
pub fn render(r: &Report, o: &RenderOptions) -> String {
    let mut out = format!("% {}\n% solver: {}, file: {}\n", r.title, r.solver, r.file);
    for s in &r.sections {
        out.push_str(&format!("\\paragraph{{{}}}\n", escape(&s.title)));
        for i in &s.items {
            out.push_str(&item(i, o));
        }
        for n in &s.notes {
            out.push_str(&format!("% {n}\n"));
        }
    }
    out
}

fn escape(t: &str) -> String {
    t.replace('_', "\\_")
        .replace('&', "\\&")
        .replace('%', "\\%")
}

fn label(l: &str) -> String {
    format!("\\mathrm{{{}}}", escape(l))
}

fn item(i: &Item, o: &RenderOptions) -> String {
    let f = i.factor.latex();
    let f = if f.is_empty() { f } else { format!("{f}\\,") };
    let body = match &i.value {
        Value::Scalar(x) => format!("{f}{}", super::format::scalar(*x, o.digits)),
        Value::Vector(v) => format!(
            "{f}\\begin{{pmatrix}} {} \\end{{pmatrix}}",
            v.iter()
                .map(|x| num(*x, o.digits))
                .collect::<Vec<_>>()
                .join(" \\\\ ")
        ),
        Value::Matrix(m) => format!(
            "{f}\\begin{{pmatrix}} {} \\end{{pmatrix}}",
            m.iter()
                .map(|r| r
                    .iter()
                    .map(|x| num(*x, o.digits))
                    .collect::<Vec<_>>()
                    .join(" & "))
                .collect::<Vec<_>>()
                .join(" \\\\ ")
        ),
        Value::Expr(e) => e.latex.clone(),
        Value::ExprVector(v) => format!(
            "\\begin{{pmatrix}} {} \\end{{pmatrix}}",
            v.iter()
                .map(|e| e.latex.as_str())
                .collect::<Vec<_>>()
                .join(" \\\\ ")
        ),
        Value::ExprMatrix(m) => format!(
            "\\begin{{pmatrix}} {} \\end{{pmatrix}}",
            m.iter()
                .map(|r| r
                    .iter()
                    .map(|e| e.latex.as_str())
                    .collect::<Vec<_>>()
                    .join(" & "))
                .collect::<Vec<_>>()
                .join(" \\\\ ")
        ),
        Value::Int(n) => n.to_string(),
        Value::Bool(b) => format!("\\text{{{}}}", if *b { "yes" } else { "no" }),
        Value::Text(t) => format!("\\text{{{}}}", escape(t)),
    };
    format!("\\[ {} = {} \\]\n", label(&i.label), body)
}
