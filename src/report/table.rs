//! The default renderer: a readable report on a terminal, following the steps of the
//! official solution; matrices and tables drawn with comfy-table.

use super::format::{self, cell, factor_prefix, unit_suffix, value_inline};
use super::{Factor, Item, RenderOptions, Report, Table, Value};
use comfy_table::{presets, CellAlignment, ContentArrangement, Table as Grid};

/// Renders the whole report as text.
pub fn render(r: &Report, o: &RenderOptions) -> String {
    let mut out = String::new();
    out.push_str(&r.title);
    out.push('\n');
    let mut meta = format!("solver: {} · file: {}", r.solver, r.file);
    if !r.symbols.is_empty() {
        meta.push_str(&format!(" · parametric in {}", r.symbols.join(", ")));
    }
    out.push_str(&meta);
    out.push('\n');
    for s in &r.sections {
        out.push_str(&format!("\n== {} ==\n", s.title));
        for item in &s.items {
            out.push_str(&render_item(item, o));
        }
        for t in &s.tables {
            out.push_str(&render_table(t, o));
        }
        for n in &s.notes {
            out.push_str(&format!("• {n}\n"));
        }
    }
    if !r.notes.is_empty() {
        out.push_str("\nNotes\n");
        for n in &r.notes {
            out.push_str(&format!("• {n}\n"));
        }
    }
    out
}

fn render_item(item: &Item, o: &RenderOptions) -> String {
    let prefix = factor_prefix(&item.factor);
    let unit = unit_suffix(item);
    let not_mono = if item.factor == Factor::NotMonomial {
        "  (not a monomial in the symbols: numbers at the point the notes give)"
    } else {
        ""
    };
    match &item.value {
        Value::Matrix(m) if !m.is_empty() => {
            let mut g = Grid::new();
            g.load_preset(presets::UTF8_BORDERS_ONLY);
            for row in m {
                g.add_row(row.iter().map(|x| format::num(*x, o.digits)));
            }
            for c in 0..m[0].len() {
                if let Some(col) = g.column_mut(c) {
                    col.set_cell_alignment(CellAlignment::Right);
                }
            }
            format!("{} = {prefix}{unit}{not_mono}\n{g}\n", item.label)
        }
        Value::ExprMatrix(m) => {
            let mut s = format!("{} =\n", item.label);
            for (i, row) in m.iter().enumerate() {
                for (j, e) in row.iter().enumerate() {
                    s.push_str(&format!("  [{},{}] = {}\n", i + 1, j + 1, e.text));
                }
            }
            s
        }
        Value::ExprVector(v) => {
            let mut s = format!("{} =\n", item.label);
            for (i, e) in v.iter().enumerate() {
                s.push_str(&format!("  [{}] = {}\n", i + 1, e.text));
            }
            s
        }
        v => format!(
            "{} = {prefix}{}{unit}{not_mono}\n",
            item.label,
            value_inline(v, o.digits)
        ),
    }
}

/// Renders one table with its title.
pub fn render_table(t: &Table, o: &RenderOptions) -> String {
    let mut g = Grid::new();
    g.load_preset(presets::UTF8_FULL_CONDENSED)
        .set_content_arrangement(ContentArrangement::Disabled)
        .set_header(t.columns.clone());
    for row in &t.rows {
        g.add_row(row.iter().map(|c| cell(c, o.digits)));
    }
    for (i, _) in t.columns.iter().enumerate().skip(1) {
        if let Some(col) = g.column_mut(i) {
            col.set_cell_alignment(CellAlignment::Right);
        }
    }
    if t.title.is_empty() {
        format!("{g}\n")
    } else {
        format!("{}\n{g}\n", t.title)
    }
}
