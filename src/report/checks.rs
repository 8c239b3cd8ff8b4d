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
    let grid = match style {
        Style {
            width: None,
            colour: false,
        } => plain_grid(&rows.iter().map(cells).collect::<Vec<_>>()),
        _ => None,
    };
    let grid = grid.unwrap_or_else(|| comfy_grid(rows, style));
    format!("{file}: {title}\n{grid}\n{}\n", summary(rows))
}

/// The grid drawn by comfy-table (any width, colours).
fn comfy_grid(rows: &[CheckRow], style: Style) -> String {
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
    t.to_string()
}

/// The grid comfy-table draws with the preset `UTF8_FULL_CONDENSED`, no width limit and
/// no colours (every column as wide as its widest cell, one space either side), drawn
/// directly; `None` when a cell holds a character whose terminal width is not one
/// column (a line break, a combining mark, a wide character), left to comfy-table.
fn plain_grid(rows: &[[String; 6]]) -> Option<String> {
    let width = |s: &str| {
        // Printable ASCII (most cells) is one column a byte; anything else by character.
        if s.bytes().all(|b| (b' '..=b'~').contains(&b)) {
            return Some(s.len());
        }
        s.chars().all(one_column).then(|| s.chars().count())
    };
    let mut w = [0usize; 6];
    for (wi, c) in w.iter_mut().zip(COLUMNS) {
        *wi = width(c)?.max(1); // comfy-table: at least one column
    }
    for row in rows {
        for (wi, c) in w.iter_mut().zip(row) {
            *wi = (*wi).max(width(c)?);
        }
    }
    let cols: usize = w.iter().map(|x| x + 3).sum::<usize>() + 2;
    let mut out = String::with_capacity((rows.len() + 4) * cols * 3);
    rule(&mut out, &w, ['┌', '─', '┬', '┐']);
    grid_line(&mut out, &w, COLUMNS);
    rule(&mut out, &w, ['╞', '═', '╪', '╡']);
    for row in rows {
        grid_line(&mut out, &w, row.iter().map(String::as_str));
    }
    rule(&mut out, &w, ['└', '─', '┴', '┘']);
    out.pop(); // comfy-table's text ends without a line break
    Some(out)
}

/// Whether a character takes exactly one terminal column (conservatively: printable
/// Latin, Greek, punctuation, super- and subscripts, arrows and mathematical operators,
/// the characters the check table holds).
fn one_column(c: char) -> bool {
    matches!(c,
        ' '..='~'
        | '\u{a1}'..='\u{ac}'
        | '\u{ae}'..='\u{2ff}'
        | '\u{370}'..='\u{377}'
        | '\u{37a}'..='\u{37f}'
        | '\u{384}'..='\u{3ff}'
        | '\u{2010}'..='\u{2027}'
        | '\u{2030}'..='\u{205e}'
        | '\u{2070}'..='\u{209c}'
        | '\u{2190}'..='\u{21ff}'
        | '\u{2200}'..='\u{22ff}')
}

/// A horizontal rule: left corner, line, crossing, right corner.
fn rule(out: &mut String, w: &[usize; 6], [left, line, cross, right]: [char; 4]) {
    out.push(left);
    for (i, wi) in w.iter().enumerate() {
        if i > 0 {
            out.push(cross);
        }
        out.extend(std::iter::repeat_n(line, wi + 2));
    }
    out.push(right);
    out.push('\n');
}

/// One line of cells, each padded to its column's width.
fn grid_line<'a>(out: &mut String, w: &[usize; 6], cells: impl IntoIterator<Item = &'a str>) {
    out.push('│');
    for (i, (wi, c)) in w.iter().zip(cells).enumerate() {
        out.push_str(if i > 0 { "┆ " } else { " " });
        out.push_str(c);
        pad(out, wi - c.chars().count() + 1);
    }
    out.push_str("│\n");
}

/// `n` spaces.
fn pad(out: &mut String, n: usize) {
    const SPACES: &str = "                                                                ";
    let mut left = n;
    while left > 0 {
        let k = left.min(SPACES.len());
        out.push_str(&SPACES[..k]);
        left -= k;
    }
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
    fn the_plain_grid_is_the_one_comfy_table_draws() {
        let mut rows = rows();
        rows[1].expected = "m·l² · [1.0, 2] — ≥ × … α θ".into();
        rows.push(CheckRow {
            path: "x.y".into(),
            expected: "(1/(m·l²)) · [[0.6316, -0.6316]]".into(),
            computed: "τ₁ → q̈".into(),
            difference: Some(0.0),
            pass: true,
            note: Some("factor not checked; two lines\nhere".into()),
        });
        let plain = Style::default();
        for n in 0..=rows.len() {
            let cells: Vec<[String; 6]> = rows[..n].iter().map(cells).collect();
            let drawn = plain_grid(&cells);
            let expected = comfy_grid(&rows[..n], plain);
            match n {
                // A combining dot and a line break: left to comfy-table.
                3 => assert_eq!(drawn, None),
                _ => assert_eq!(drawn.as_deref(), Some(expected.as_str()), "{n} rows"),
            }
        }
    }

    #[test]
    fn ascii_controls_and_wide_padding_as_comfy_table_draws_them() {
        let mut rows = rows();
        // A 150-column cell pads the others past the 64 spaces of one `pad` step.
        rows[0].note = Some("n".repeat(150));
        let grid: Vec<[String; 6]> = rows.iter().map(cells).collect();
        let expected = comfy_grid(&rows, Style::default());
        assert_eq!(plain_grid(&grid).as_deref(), Some(expected.as_str()));
        for control in ['\t', '\u{7f}', '\u{1b}'] {
            let mut rows = rows.clone();
            rows[0].computed = format!("a{control}b");
            let grid: Vec<[String; 6]> = rows.iter().map(cells).collect();
            assert_eq!(plain_grid(&grid), None, "{control:?}");
        }
    }

    #[test]
    fn markdown_escapes_bars() {
        let md = markdown("f", "t", &rows());
        assert!(md.contains("a note with \\| a bar"));
        assert_eq!(md.lines().filter(|l| l.starts_with("| `")).count(), 2);
    }
}
