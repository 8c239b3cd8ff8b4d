//! `--format markdown`: headings, inline math-free values and pipe tables.

use super::format::{cell, factor_prefix, num, unit_suffix, value_inline};
use super::{RenderOptions, Report, Value};

/// Renders the report as Markdown.
pub fn render(r: &Report, o: &RenderOptions) -> String {
    let mut out = format!("# {}\n\n", r.title);
    out.push_str(&format!("solver `{}` · file `{}`", r.solver, r.file));
    if !r.symbols.is_empty() {
        out.push_str(&format!(" · parametric in {}", r.symbols.join(", ")));
    }
    out.push_str("\n\n");
    for s in &r.sections {
        out.push_str(&format!("## {}\n\n", s.title));
        for i in &s.items {
            let prefix = factor_prefix(&i.factor);
            match &i.value {
                Value::Matrix(m) if !m.is_empty() => {
                    out.push_str(&format!("**{}** = {prefix}{}\n\n", i.label, unit_suffix(i)));
                    out.push_str(&format!(
                        "|{}\n|{}\n",
                        " |".repeat(m[0].len()),
                        "---:|".repeat(m[0].len())
                    ));
                    for row in m {
                        let cells: Vec<String> = row.iter().map(|x| num(*x, o.digits)).collect();
                        out.push_str(&format!("| {} |\n", cells.join(" | ")));
                    }
                    out.push('\n');
                }
                v => out.push_str(&format!(
                    "- **{}** = {prefix}`{}`{}\n",
                    i.label,
                    value_inline(v, o.digits),
                    unit_suffix(i)
                )),
            }
        }
        if !s.items.is_empty() {
            out.push('\n');
        }
        for t in &s.tables {
            if !t.title.is_empty() {
                out.push_str(&format!("{}\n\n", t.title));
            }
            out.push_str(&format!("| {} |\n", t.columns.join(" | ")));
            out.push_str(&format!("|{}\n", "---|".repeat(t.columns.len())));
            for row in &t.rows {
                let cells: Vec<String> = row.iter().map(|c| cell(c, o.digits)).collect();
                out.push_str(&format!("| {} |\n", cells.join(" | ")));
            }
            out.push('\n');
        }
        for n in &s.notes {
            out.push_str(&format!("> {n}\n"));
        }
        if !s.notes.is_empty() {
            out.push('\n');
        }
    }
    for n in &r.notes {
        out.push_str(&format!("- {n}\n"));
    }
    out
}
