//! `--format html`: one self-contained page (no script, no network, no file beside it):
//! the report's sections with every result in MathML, its tables, its notes, and its
//! time profiles as inline SVG. The page is well-formed XML as well as HTML (every
//! element closed, every attribute quoted), so that it can be checked as such.
//!
//! Several problem files in one call make one page with one article per file.

use super::format::{self, num};
use super::mathml::{self, escape};
use super::{plot, Cell, Item, RenderOptions, Report, Section, Table, Value};

/// The head of the page and the opening of its body.
pub fn head(title: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html xmlns=\"http://www.w3.org/1999/xhtml\" lang=\"en\">\n<head>\n\
         <meta charset=\"utf-8\"/>\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"/>\n\
         <meta name=\"generator\" content=\"solve {}\"/>\n\
         <title>{}</title>\n<style>\n{STYLE}</style>\n</head>\n<body>\n<main>\n",
        env!("CARGO_PKG_VERSION"),
        escape(title)
    )
}

/// The end of the page.
pub const END: &str = "</main>\n</body>\n</html>\n";

const STYLE: &str = "body { font-family: system-ui, sans-serif; margin: 0; background: #f6f6f3; \
color: #1d1d1b; }
main { max-width: 64rem; margin: 0 auto; padding: 1rem 1.5rem 3rem; }
article { background: white; border: 1px solid #ddd; border-radius: 6px; padding: 0.5rem 1.5rem \
1.5rem; margin: 1rem 0; }
h1 { font-size: 1.5rem; margin-bottom: 0.2rem; }
h2 { font-size: 1.15rem; border-bottom: 1px solid #e4e4e0; padding-bottom: 0.2rem; \
margin-top: 1.6rem; }
.meta { color: #666; margin-top: 0; }
.item { margin: 0.45rem 0; padding: 0.1rem 0; overflow-x: auto; overflow-y: hidden; }
.item math { font-size: 1.1rem; }
.unit { color: #555; margin-left: 0.4rem; }
.entry { margin-left: 1.5rem; }
.text-value { margin-left: 0.3rem; }
table { border-collapse: collapse; margin: 0.6rem 0; font-variant-numeric: tabular-nums; }
th, td { border: 1px solid #d6d6d0; padding: 0.2rem 0.55rem; }
th { background: #efefea; }
td.num { text-align: right; }
caption { text-align: left; font-style: italic; padding-bottom: 0.2rem; }
.table-wrap { overflow-x: auto; }
ul.notes { color: #333; }
figure { margin: 1rem 0; }
figure svg { max-width: 100%; height: auto; }
.pass { color: #17702b; }
.fail { color: #b3261e; font-weight: bold; }
.error { border-color: #b3261e; }
.error pre { white-space: pre-wrap; }
";

/// One report as an article.
pub fn render(r: &Report, o: &RenderOptions) -> String {
    let mut out = format!(
        "<article>\n<h1>{}</h1>\n<p class=\"meta\">solver <code>{}</code> · file <code>{}</code>",
        escape(&r.title),
        escape(&r.solver),
        escape(&r.file)
    );
    if !r.symbols.is_empty() {
        out.push_str(&format!(
            " · parametric in {}",
            escape(&r.symbols.join(", "))
        ));
    }
    out.push_str("</p>\n");
    for s in &r.sections {
        out.push_str(&section(s, o));
    }
    if !r.series.is_empty() {
        out.push_str("<section>\n<h2>Time profiles</h2>\n");
        for s in &r.series {
            out.push_str(&format!("<figure>\n{}</figure>\n", plot::svg(s)));
        }
        out.push_str("</section>\n");
    }
    if !r.notes.is_empty() {
        out.push_str("<section>\n<h2>Notes</h2>\n");
        out.push_str(&notes(&r.notes));
        out.push_str("</section>\n");
    }
    out.push_str("</article>\n");
    out
}

/// A file that could not be solved, as an article of the page.
pub fn error(file: &str, message: &str) -> String {
    format!(
        "<article class=\"error\">\n<h1>{}</h1>\n<p>could not be solved:</p>\n<pre>{}</pre>\n\
         </article>\n",
        escape(file),
        escape(message)
    )
}

fn section(s: &Section, o: &RenderOptions) -> String {
    let mut out = format!(
        "<section id=\"{}\">\n<h2>{}</h2>\n",
        escape(&s.id),
        escape(&s.title)
    );
    for i in &s.items {
        out.push_str(&item(&s.id, i, o));
    }
    for t in &s.tables {
        out.push_str(&table(t, o));
    }
    if !s.notes.is_empty() {
        out.push_str(&notes(&s.notes));
    }
    out.push_str("</section>\n");
    out
}

fn notes(notes: &[String]) -> String {
    let items: String = notes
        .iter()
        .map(|n| format!("<li>{}</li>\n", escape(n)))
        .collect();
    format!("<ul class=\"notes\">\n{items}</ul>\n")
}

/// A list of expressions longer than this (or with an entry longer than
/// [`LONG_ENTRY`]) is printed one entry a line.
const LONG_LIST: usize = 12;
const LONG_ENTRY: usize = 80;

/// A formula in display style, set inline so that its unit follows it on the line.
fn math(body: &str) -> String {
    format!("<math displaystyle=\"true\">{body}</math>")
}

/// One result; `data-path` holds its report path (`section.key`).
fn item(section: &str, i: &Item, o: &RenderOptions) -> String {
    let lhs = mathml::label(&i.label);
    let unit = i.unit.as_ref().map_or(String::new(), |u| {
        format!(" <span class=\"unit\">[{}]</span>", escape(u))
    });
    let title = format!(" data-path=\"{}.{}\"", escape(section), escape(&i.key));
    let entries = |list: Vec<(String, String)>| {
        let mut out = format!(
            "<div class=\"item\"{title}>{}\n",
            math(&format!("{lhs}<mo>=</mo>"))
        );
        for (index, e) in list {
            out.push_str(&format!(
                "<div class=\"entry\">{}</div>\n",
                math(&format!("<mtext>{index}</mtext><mo>=</mo>{e}"))
            ));
        }
        out.push_str("</div>\n");
        out
    };
    let long = |e: &super::Expression| e.latex.len() > LONG_ENTRY;
    match &i.value {
        Value::ExprVector(v) if v.len() > LONG_LIST || v.iter().any(long) => entries(
            v.iter()
                .enumerate()
                .map(|(k, e)| (format!("[{}]", k + 1), mathml::expression(e)))
                .collect(),
        ),
        Value::ExprMatrix(m) if m.iter().flatten().any(long) => entries(
            m.iter()
                .enumerate()
                .flat_map(|(a, r)| {
                    r.iter().enumerate().map(move |(b, e)| {
                        (format!("[{},{}]", a + 1, b + 1), mathml::expression(e))
                    })
                })
                .collect(),
        ),
        Value::Text(t) => format!(
            "<div class=\"item\"{title}>{}<span class=\"text-value\">{}</span>{unit}</div>\n",
            math(&format!("{lhs}<mo>=</mo>")),
            escape(t)
        ),
        v => format!(
            "<div class=\"item\"{title}>{}{unit}</div>\n",
            math(&format!(
                "{lhs}<mo>=</mo>{}{}",
                mathml::factor(&i.factor),
                value(v, o)
            ))
        ),
    }
}

fn value(v: &Value, o: &RenderOptions) -> String {
    let n = |x: &f64| mathml::number(&num(*x, o.digits));
    match v {
        Value::Scalar(x) => mathml::number(&format::scalar(*x, o.digits)),
        Value::Vector(v) if v.len() > LONG_LIST => {
            let parts: Vec<String> = v.iter().map(n).collect();
            format!(
                "<msup><mrow><mo>(</mo>{}<mo>)</mo></mrow><mi>T</mi></msup>",
                parts.join("<mo>,</mo>")
            )
        }
        Value::Vector(v) => mathml::matrix(&v.iter().map(|x| vec![n(x)]).collect::<Vec<_>>()),
        Value::Matrix(m) => mathml::matrix(
            &m.iter()
                .map(|r| r.iter().map(n).collect())
                .collect::<Vec<_>>(),
        ),
        Value::Expr(e) => mathml::expression(e),
        Value::ExprVector(v) => mathml::matrix(
            &v.iter()
                .map(|e| vec![mathml::expression(e)])
                .collect::<Vec<_>>(),
        ),
        Value::ExprMatrix(m) => mathml::matrix(
            &m.iter()
                .map(|r| r.iter().map(mathml::expression).collect())
                .collect::<Vec<_>>(),
        ),
        Value::Int(k) => mathml::number(&k.to_string()),
        Value::Bool(b) => format!("<mtext>{}</mtext>", if *b { "yes" } else { "no" }),
        Value::Text(t) => format!("<mtext>{}</mtext>", escape(t)),
    }
}

fn table(t: &Table, o: &RenderOptions) -> String {
    let mut out = String::from("<div class=\"table-wrap\">\n<table>\n");
    if !t.title.is_empty() {
        out.push_str(&format!("<caption>{}</caption>\n", escape(&t.title)));
    }
    let head: String = t
        .columns
        .iter()
        .map(|c| format!("<th>{}</th>", escape(c)))
        .collect();
    out.push_str(&format!("<thead><tr>{head}</tr></thead>\n<tbody>\n"));
    for row in &t.rows {
        let cells: String = row
            .iter()
            .map(|c| match c {
                Cell::Num(x) => format!("<td class=\"num\">{}</td>", escape(&num(*x, o.digits))),
                Cell::Text(s) if s == "pass" => "<td class=\"pass\">pass</td>".into(),
                Cell::Text(s) if s == "FAIL" => "<td class=\"fail\">FAIL</td>".into(),
                Cell::Text(s) => format!("<td>{}</td>", escape(s)),
            })
            .collect();
        out.push_str(&format!("<tr>{cells}</tr>\n"));
    }
    out.push_str("</tbody>\n</table>\n</div>\n");
    out
}
