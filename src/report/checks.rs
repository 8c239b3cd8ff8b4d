//! The rows of `--check` in every format: the terminal table (fitted to a width, `pass`
//! and `FAIL` coloured on a terminal), Markdown, and a [`Report`] of one table that the
//! LaTeX and HTML renderers print (JSON serializes the rows themselves, see
//! [`json::CheckDoc`](super::json::CheckDoc)). One row per expectation, the same columns
//! everywhere: result, expected, computed, difference, pass, note.

use super::{Cell, Report, Section, Table};
use comfy_table::{presets, Cell as GridCell, Color, ContentArrangement, Table as Grid};

/// The outcome of one expectation: the row `--check` prints (table, Markdown, LaTeX,
/// HTML, and `check.rows` of the JSON document, see `report::checks`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, schemars::JsonSchema)]
#[schemars(deny_unknown_fields)]
pub struct CheckRow {
    /// The report path `section.key` of the result.
    pub path: String,
    /// The expected value, as text.
    pub expected: String,
    /// The computed value, as text (with its factor).
    pub computed: String,
    /// Largest absolute difference, for numbers.
    pub difference: Option<f64>,
    pub pass: bool,
    /// Why it failed, or what was not compared.
    pub note: Option<String>,
}

/// The column titles, in order.
pub const COLUMNS: [&str; 6] = ["result", "expected", "computed", "difference", "", "note"];

/// How the terminal table is laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Style {
    /// Fit the table into this many columns (wrapping the long cells); `None`: no limit.
    pub width: Option<u16>,
    /// Colour `pass` green and `FAIL` red (ANSI escapes).
    pub colour: bool,
}

/// `N checks: P passed, F failed`.
pub fn summary(rows: &[CheckRow]) -> String {
    let failed = rows.iter().filter(|r| !r.pass).count();
    format!(
        "{} checks: {} passed, {failed} failed",
        rows.len(),
        rows.len() - failed
    )
}

/// The text cells of a row (the difference to one significant digit, `pass`/`FAIL`).
fn cells(row: &CheckRow) -> [String; 6] {
    [
        row.path.clone(),
        clip(&row.expected),
        clip(&row.computed),
        row.difference.map_or(String::new(), |d| format!("{d:.1e}")),
        verdict(row).to_string(),
        row.note.clone().unwrap_or_default(),
    ]
}

fn verdict(row: &CheckRow) -> &'static str {
    if row.pass {
        "pass"
    } else {
        "FAIL"
    }
}

/// The terminal table: `file: title`, the grid, and the summary line.
pub fn table(file: &str, title: &str, rows: &[CheckRow], style: Style) -> String {
    let mut t = Grid::new();
    t.load_preset(presets::UTF8_FULL_CONDENSED)
        .set_header(COLUMNS.to_vec());
    match style.width {
        Some(w) => {
            t.set_content_arrangement(ContentArrangement::Dynamic)
                .set_width(w);
        }
        None => {
            t.set_content_arrangement(ContentArrangement::Disabled);
        }
    }
    if style.colour {
        t.enforce_styling();
    } else {
        t.force_no_tty();
    }
    for row in rows {
        let [path, expected, computed, difference, verdict, note] = cells(row);
        let mut v = GridCell::new(verdict);
        if style.colour {
            v = v.fg(if row.pass { Color::Green } else { Color::Red });
        }
        t.add_row(vec![
            GridCell::new(path),
            GridCell::new(expected),
            GridCell::new(computed),
            GridCell::new(difference),
            v,
            GridCell::new(note),
        ]);
    }
    format!("{file}: {title}\n{t}\n{}\n", summary(rows))
}

/// A Markdown section: `### file: title`, a pipe table and the summary line.
pub fn markdown(file: &str, title: &str, rows: &[CheckRow]) -> String {
    let esc = |s: &str| s.replace('|', "\\|").replace(['\n', '\r'], " ");
    let mut out = format!("### `{}`: {}\n\n", esc(file), esc(title));
    out.push_str("| result | expected | computed | difference | | note |\n");
    out.push_str("|---|---|---|---:|---|---|\n");
    for row in rows {
        let c = cells(row).map(|c| esc(&c));
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} |\n",
            c[0], c[1], c[2], c[3], c[4], c[5]
        ));
    }
    out.push_str(&format!("\n{}\n", summary(rows)));
    out
}

/// The check as a report of one section holding one table (and the summary as its
/// note), for the document renderers (LaTeX, HTML); `r` gives the heading. `None`: the
/// file had no `[expect]` block (`--allow-no-expect`).
pub fn as_report(r: &Report, rows: Option<&[CheckRow]>) -> Report {
    let mut s = Section::new("check", "Check against the expected values");
    match rows {
        Some(rows) => {
            s.tables.push(Table {
                id: "check".into(),
                title: String::new(),
                columns: COLUMNS.iter().map(|c| c.to_string()).collect(),
                rows: rows
                    .iter()
                    .map(|row| cells(row).into_iter().map(Cell::Text).collect())
                    .collect(),
            });
            s.notes.push(summary(rows));
        }
        None => s
            .notes
            .push("not checked: the file has no [expect] block".into()),
    }
    Report {
        title: r.title.clone(),
        solver: r.solver.clone(),
        file: r.file.clone(),
        symbols: r.symbols.clone(),
        sections: vec![s],
        notes: Vec::new(),
        series: Vec::new(),
    }
}

/// A long cell of the check table cut to [`CELL_CHARS`] characters (the JSON rows keep
/// the whole text): a table of long vectors stays readable and quick to lay out.
fn clip(text: &str) -> String {
    let n = text.chars().count();
    if n <= CELL_CHARS {
        return text.to_string();
    }
    let head: String = text.chars().take(CELL_CHARS - 20).collect();
    format!("{head} … ({n} characters)")
}

/// Widest expected or computed cell of the `--check` table.
const CELL_CHARS: usize = 160;

#[cfg(test)]
mod tests {
    use super::*;

    fn rows() -> Vec<CheckRow> {
        vec![
            CheckRow {
                path: "torque.tau".into(),
                expected: "(1.0000, 2.0000)".into(),
                computed: "(1.0000, 2.0001)".into(),
                difference: Some(1e-4),
                pass: true,
                note: None,
            },
            CheckRow {
                path: "torque.long".into(),
                expected: "x ".repeat(200),
                computed: "y".into(),
                difference: None,
                pass: false,
                note: Some("a note with | a bar".into()),
            },
        ]
    }

    #[test]
    fn the_table_fits_the_width_and_colours_only_when_asked() {
        let plain = table("f", "t", &rows(), Style::default());
        assert!(!plain.contains('\u{1b}'));
        assert!(plain.contains("… (400 characters)"));
        let narrow = table(
            "f",
            "t",
            &rows(),
            Style {
                width: Some(60),
                colour: false,
            },
        );
        for line in narrow.lines().skip(1) {
            assert!(line.chars().count() <= 60, "{line}");
        }
        let coloured = table(
            "f",
            "t",
            &rows(),
            Style {
                width: None,
                colour: true,
            },
        );
        assert!(coloured.contains("\u{1b}["), "{coloured}");
        assert!(plain.ends_with("2 checks: 1 passed, 1 failed\n"));
    }

    #[test]
    fn markdown_escapes_bars() {
        let md = markdown("f", "t", &rows());
        assert!(md.contains("a note with \\| a bar"));
        assert_eq!(md.lines().filter(|l| l.starts_with("| `")).count(), 2);
    }
}
