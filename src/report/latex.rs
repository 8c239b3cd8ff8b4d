//! `--format latex`: a complete document that pdflatex compiles as it is (or, with
//! `--latex-fragment`, its body alone, which needs `amsmath`, `amssymb` and
//! `longtable`). Every section, item, table and note of the report is printed; the output
//! is pure ASCII: the course notation of labels becomes mathematics through
//! [`notation`](super::notation) (`q̈_D` is `\ddot{q}_{D}`, `J#` is `J^{\#}`), and any other
//! character outside ASCII in a text becomes its LaTeX command (`τ` is `$\tau$`, `—` is
//! `---`).
//!
//! Long results are set inline (`$\displaystyle …$` in a paragraph of its own), where TeX
//! may break a line at a top-level `+`, `-` or `=`; long lists of expressions are printed
//! one entry per line, as the table renderer does.

use super::format::{self, num};
use super::notation::{self, Accent, Atom};
use super::{Cell, Factor, Item, RenderOptions, Report, Section, Table, Value};

/// The preamble of a complete document: packages of Debian's `texlive-latex-base` only.
pub fn preamble(title: &str) -> String {
    format!(
        "% {}\n% Written by solve {}: `pdflatex` compiles this file as it is.\n\
         \\documentclass[a4paper,11pt]{{article}}\n\
         \\usepackage[margin=2cm]{{geometry}}\n\
         \\usepackage{{amsmath,amssymb}}\n\
         \\usepackage{{longtable}}\n\
         \\allowdisplaybreaks\n\
         \\setlength{{\\parindent}}{{0pt}}\n\
         \\setlength{{\\parskip}}{{0.4em}}\n\
         \\begin{{document}}\n",
        comment(title),
        env!("CARGO_PKG_VERSION")
    )
}

/// The end of a complete document.
pub const END: &str = "\\end{document}\n";

/// A line of text made safe inside a LaTeX comment (ASCII, no line break).
fn comment(t: &str) -> String {
    t.chars()
        .map(|c| {
            if c.is_ascii() && !c.is_control() {
                c
            } else {
                '?'
            }
        })
        .collect()
}

/// The body of one report: its heading, sections, tables and notes.
pub fn render(r: &Report, o: &RenderOptions) -> String {
    let mut out = format!("\\section*{{{}}}\n", text(&r.title));
    out.push_str(&format!(
        "solver \\texttt{{{}}}, file \\texttt{{{}}}",
        name(&r.solver),
        name(&r.file)
    ));
    if !r.symbols.is_empty() {
        let symbols: Vec<String> = r.symbols.iter().map(|s| name(s)).collect();
        out.push_str(&format!(", parametric in {}", symbols.join(", ")));
    }
    out.push_str("\n\n");
    for s in &r.sections {
        out.push_str(&section(s, o));
    }
    if !r.notes.is_empty() {
        out.push_str("\\subsection*{Notes}\n");
        out.push_str(&notes(&r.notes));
    }
    out
}

/// A file that could not be solved, as a section of the document.
pub fn error(file: &str, message: &str) -> String {
    let lines: Vec<String> = message.lines().map(name).collect();
    format!(
        "\\section*{{{}}}\ncould not be solved:\n\n\\texttt{{{}}}\n\n",
        name(file),
        lines.join("}\\\\\n\\texttt{")
    )
}

fn section(s: &Section, o: &RenderOptions) -> String {
    let mut out = format!("\\subsection*{{{}}}\n", text(&s.title));
    for i in &s.items {
        out.push_str(&item(i, o));
    }
    for t in &s.tables {
        out.push_str(&table(t, o));
    }
    if !s.notes.is_empty() {
        out.push_str(&notes(&s.notes));
    }
    out
}

fn notes(notes: &[String]) -> String {
    let mut out = String::from("\\begin{itemize}\n");
    for n in notes {
        out.push_str(&format!("\\item {}\n", text(n)));
    }
    out.push_str("\\end{itemize}\n");
    out
}

/// A formula longer than this is set inline, where lines may break.
const LONG: usize = 160;
/// An entry of a list of expressions longer than this puts the list one entry a line.
const LONG_ENTRY: usize = 60;

fn item(i: &Item, o: &RenderOptions) -> String {
    let lhs = label(&i.label);
    let unit = i
        .unit
        .as_ref()
        .map_or(String::new(), |u| format!("\\quad\\text{{[{}]}}", text(u)));
    let f = factor(&i.factor);
    match &i.value {
        Value::Vector(v) if v.len() > 12 => {
            let parts: Vec<String> = v.iter().map(|x| number(num(*x, o.digits))).collect();
            let rhs = format!("{f}({})^{{T}}", parts.join(",\\allowbreak "));
            display(&format!("{lhs} = {rhs}{unit}"), true)
        }
        Value::ExprVector(v) if v.len() > 12 || v.iter().any(|e| e.latex.len() > LONG_ENTRY) => {
            let list = v.iter().enumerate();
            entries(
                &lhs,
                list.map(|(k, e)| (format!("[{}]", k + 1), e.latex.as_str())),
            )
        }
        Value::ExprMatrix(m) if m.iter().any(|r| r.len() > 10 || r.iter().any(long)) => {
            let list = m.iter().enumerate().flat_map(|(a, r)| {
                let row = r.iter().enumerate();
                row.map(move |(b, e)| (format!("[{},{}]", a + 1, b + 1), e.latex.as_str()))
            });
            entries(&lhs, list)
        }
        v => display(&format!("{lhs} = {f}{}{unit}", value(v, o)), false),
    }
}

fn long(e: &super::Expression) -> bool {
    e.latex.len() > LONG_ENTRY
}

/// A list of expressions one entry a line: `J =`, then `[1] = …`, `[2] = …`.
fn entries<'a>(lhs: &str, list: impl Iterator<Item = (String, &'a str)>) -> String {
    let mut out = display(&format!("{lhs} ="), true);
    for (index, e) in list {
        out.push_str(&display(&format!("{index} = {e}"), true));
    }
    out
}

/// A display equation, or (`inline`, or beyond [`LONG`] characters) an inline one in a
/// paragraph of its own, where TeX may break lines at top-level operators.
fn display(formula: &str, inline: bool) -> String {
    if inline || formula.len() > LONG {
        format!("\\par\\noindent$\\displaystyle {formula}$\\par\n")
    } else {
        format!("\\[ {formula} \\]\n")
    }
}

/// The factor before the numbers: `m\,l^{2}\,`.
fn factor(f: &Factor) -> String {
    let t = f.latex();
    if t.is_empty() {
        t
    } else {
        format!("{t}\\,")
    }
}

/// A value in math mode.
fn value(v: &Value, o: &RenderOptions) -> String {
    let pmatrix = |rows: Vec<Vec<String>>| {
        let cols = rows.first().map_or(0, Vec::len);
        let body: Vec<String> = rows.iter().map(|r| r.join(" & ")).collect();
        if cols > 10 {
            format!(
                "\\left(\\begin{{array}}{{{}}} {} \\end{{array}}\\right)",
                "r".repeat(cols),
                body.join(" \\\\ ")
            )
        } else {
            format!(
                "\\begin{{pmatrix}} {} \\end{{pmatrix}}",
                body.join(" \\\\ ")
            )
        }
    };
    let n = |x: &f64| number(num(*x, o.digits));
    match v {
        Value::Scalar(x) => number(format::scalar(*x, o.digits)),
        Value::Vector(v) if v.is_empty() => "()".into(),
        Value::Vector(v) => pmatrix(v.iter().map(|x| vec![n(x)]).collect()),
        Value::Matrix(m) if m.is_empty() || m[0].is_empty() => "()".into(),
        Value::Matrix(m) => pmatrix(m.iter().map(|r| r.iter().map(n).collect()).collect()),
        Value::Expr(e) => e.latex.clone(),
        Value::ExprVector(v) if v.is_empty() => "()".into(),
        Value::ExprVector(v) => pmatrix(v.iter().map(|e| vec![e.latex.clone()]).collect()),
        Value::ExprMatrix(m) if m.is_empty() || m[0].is_empty() => "()".into(),
        Value::ExprMatrix(m) => pmatrix(
            m.iter()
                .map(|r| r.iter().map(|e| e.latex.clone()).collect())
                .collect(),
        ),
        Value::Int(k) => k.to_string(),
        Value::Bool(b) => format!("\\text{{{}}}", if *b { "yes" } else { "no" }),
        Value::Text(t) => format!("\\text{{{}}}", text(t)),
    }
}

/// A formatted number in math mode: `1.2346e20` is `1.2346 \times 10^{20}`.
pub fn number(s: String) -> String {
    match s.split_once('e') {
        Some((m, e)) if !e.is_empty() => format!("{m} \\times 10^{{{e}}}"),
        _ => s,
    }
}

fn table(t: &Table, o: &RenderOptions) -> String {
    let cols = t
        .columns
        .len()
        .max(t.rows.iter().map(Vec::len).max().unwrap_or(0));
    if cols == 0 {
        return String::new();
    }
    let mut out = String::new();
    if !t.title.is_empty() {
        out.push_str(&format!("\\par\\noindent\\textit{{{}}}\n", text(&t.title)));
    }
    let small = if cols >= 8 { "\\footnotesize\n" } else { "" };
    out.push_str(&format!(
        "{{{small}\\begin{{longtable}}{{l{}}}\n\\hline\n",
        "r".repeat(cols - 1)
    ));
    let head: Vec<String> = t.columns.iter().map(|c| text(c)).collect();
    out.push_str(&format!("{} \\\\\n\\hline\n\\endhead\n", head.join(" & ")));
    for row in &t.rows {
        let cells: Vec<String> = row
            .iter()
            .map(|c| match c {
                Cell::Num(x) => format!("${}$", number(num(*x, o.digits))),
                Cell::Text(s) => text(s),
            })
            .collect();
        out.push_str(&format!("{} \\\\\n", cells.join(" & ")));
    }
    out.push_str("\\hline\n\\end{longtable}}\n");
    out
}

/// A label of the course notation in math mode.
pub fn label(l: &str) -> String {
    let atoms = notation::parse(l);
    if atoms.is_empty() {
        return "\\text{}".into();
    }
    atoms_math(&atoms, false)
}

fn atoms_math(atoms: &[Atom], script: bool) -> String {
    let mut out = String::new();
    for (k, a) in atoms.iter().enumerate() {
        let prev = k.checked_sub(1).map(|p| &atoms[p]);
        match a {
            Atom::Words(w) => out.push_str(&format!("\\text{{{}}}", text(w))),
            Atom::Ident { name, accents } => out.push_str(&ident(name, accents)),
            Atom::Number(n) => out.push_str(n),
            Atom::Function(f) if script => out.push_str(&format!("\\mathrm{{{f}}}")),
            Atom::Function(f) => out.push_str(&format!("\\operatorname{{{f}}}")),
            Atom::Op(c) => out.push_str(&math_op(*c)),
            Atom::Space => out.push_str(space(prev, atoms.get(k + 1))),
            Atom::Sub(s) | Atom::Sup(s) => {
                let mark = if matches!(a, Atom::Sub(_)) { '_' } else { '^' };
                // A script needs a base of its own (no `x_1_2`, nothing before it).
                let same = match prev {
                    None | Some(Atom::Space) => true,
                    Some(Atom::Sub(_)) => mark == '_',
                    Some(Atom::Sup(_)) => mark == '^',
                    _ => false,
                };
                if same {
                    out.push_str("{}");
                }
                out.push_str(&format!("{mark}{{{}}}", atoms_math(s, true)));
            }
        }
    }
    out
}

/// A space of the label: none beside an operator, a word space beside words, a thin
/// space between two variables.
fn space(prev: Option<&Atom>, next: Option<&Atom>) -> &'static str {
    let op = |a: Option<&Atom>| matches!(a, Some(Atom::Op(c)) if !"()[]".contains(*c));
    let words = |a: Option<&Atom>| matches!(a, Some(Atom::Words(_)));
    if next.is_none() {
        ""
    } else if words(prev) || words(next) {
        "\\ "
    } else if op(prev) || op(next) {
        ""
    } else {
        "\\,"
    }
}

fn ident(name: &str, accents: &[Accent]) -> String {
    let mut chars = name.chars();
    let mut s = match (chars.next(), chars.next()) {
        (Some(c), None) if c.is_ascii_alphabetic() => c.to_string(),
        (Some(c), None) => math_char(c).map_or_else(|| unknown(c), |m| format!("{{{m}}}")),
        _ => format!("\\mathrm{{{}}}", text(name)),
    };
    for a in accents {
        let cmd = match a {
            Accent::Dot => "dot",
            Accent::Ddot => "ddot",
            Accent::Dddot => "dddot",
            Accent::Bar => "bar",
            Accent::Tilde => "tilde",
            Accent::Hat => "hat",
        };
        s = format!("\\{cmd}{{{s}}}");
    }
    s
}

/// An operator or punctuation character in math mode.
fn math_op(c: char) -> String {
    if let Some(m) = math_char(c) {
        return format!("{{{m}}}");
    }
    match c {
        '#' | '%' | '&' | '$' | '{' | '}' | '_' => format!("\\{c}"),
        '\\' => "\\backslash ".into(),
        '~' => "\\sim ".into(),
        '^' => "\\wedge ".into(),
        '"' => "''".into(),
        c if c.is_ascii() && !c.is_control() => c.to_string(),
        c => unknown(c),
    }
}

/// What a character without a LaTeX form prints: its code point, in text.
fn unknown(c: char) -> String {
    format!("\\text{{(U+{:04X})}}", c as u32)
}

/// Greek letters and their math-mode commands.
const GREEK: &[(char, &str)] = &[
    ('α', "\\alpha"),
    ('β', "\\beta"),
    ('γ', "\\gamma"),
    ('δ', "\\delta"),
    ('ε', "\\varepsilon"),
    ('ζ', "\\zeta"),
    ('η', "\\eta"),
    ('θ', "\\theta"),
    ('ι', "\\iota"),
    ('κ', "\\kappa"),
    ('λ', "\\lambda"),
    ('μ', "\\mu"),
    ('ν', "\\nu"),
    ('ξ', "\\xi"),
    ('π', "\\pi"),
    ('ρ', "\\rho"),
    ('σ', "\\sigma"),
    ('τ', "\\tau"),
    ('υ', "\\upsilon"),
    ('φ', "\\varphi"),
    ('χ', "\\chi"),
    ('ψ', "\\psi"),
    ('ω', "\\omega"),
    ('Γ', "\\Gamma"),
    ('Δ', "\\Delta"),
    ('Θ', "\\Theta"),
    ('Λ', "\\Lambda"),
    ('Ξ', "\\Xi"),
    ('Π', "\\Pi"),
    ('Σ', "\\Sigma"),
    ('Φ', "\\Phi"),
    ('Ψ', "\\Psi"),
    ('Ω', "\\Omega"),
];
/// Other mathematical characters and their math-mode commands.
const SYMBOLS: &[(char, &str)] = &[
    ('−', "-"),
    ('‖', "\\|"),
    ('≤', "\\leq"),
    ('≥', "\\geq"),
    ('≠', "\\neq"),
    ('≡', "\\equiv"),
    ('≈', "\\approx"),
    ('≻', "\\succ"),
    ('≺', "\\prec"),
    ('⪰', "\\succeq"),
    ('→', "\\to"),
    ('←', "\\leftarrow"),
    ('⇒', "\\Rightarrow"),
    ('⇔', "\\Leftrightarrow"),
    ('∞', "\\infty"),
    ('∂', "\\partial"),
    ('∇', "\\nabla"),
    ('∫', "\\int"),
    ('∑', "\\sum"),
    ('∏', "\\prod"),
    ('√', "\\surd"),
    ('∓', "\\mp"),
    ('±', "\\pm"),
    ('·', "\\cdot"),
    ('×', "\\times"),
    ('÷', "\\div"),
    ('…', "\\dots"),
    ('⋯', "\\cdots"),
    ('½', "\\tfrac{1}{2}"),
    ('°', "^{\\circ}"),
    ('′', "\\prime"),
    ('″', "\\prime\\prime"),
    ('∈', "\\in"),
    ('∉', "\\notin"),
    ('⊂', "\\subset"),
    ('∩', "\\cap"),
    ('∪', "\\cup"),
    ('∀', "\\forall"),
    ('∃', "\\exists"),
    ('∅', "\\emptyset"),
    ('ℝ', "\\mathbb{R}"),
    ('⊥', "\\perp"),
    ('∠', "\\angle"),
    ('∝', "\\propto"),
    ('∼', "\\sim"),
    ('⟨', "\\langle"),
    ('⟩', "\\rangle"),
];
/// Characters outside ASCII with a math-mode command.
pub fn math_char(c: char) -> Option<&'static str> {
    GREEK
        .iter()
        .chain(SYMBOLS)
        .find(|(k, _)| *k == c)
        .map(|(_, m)| *m)
}

/// Characters outside ASCII with a text-mode form.
fn text_char(c: char) -> Option<&'static str> {
    Some(match c {
        '—' => "---",
        '–' => "--",
        '•' => "\\textbullet{}",
        '“' => "``",
        '”' => "''",
        '‘' => "`",
        '’' => "'",
        '\u{a0}' => "~",
        _ => return None,
    })
}

/// An ASCII character in text mode.
fn text_ascii(c: char, out: &mut String) {
    match c {
        '\\' => out.push_str("\\textbackslash{}"),
        '{' | '}' | '$' | '&' | '%' | '#' | '_' => {
            out.push('\\');
            out.push(c);
        }
        '^' => out.push_str("\\^{}"),
        '~' => out.push_str("\\~{}"),
        '<' => out.push_str("\\textless{}"),
        '>' => out.push_str("\\textgreater{}"),
        '|' => out.push_str("\\textbar{}"),
        '"' => out.push_str("''"),
        '\n' | '\t' | '\r' => out.push(' '),
        c if c.is_control() => {}
        c => out.push(c),
    }
}

/// Plain text (a title, a note, a table cell) in text mode: LaTeX's special characters
/// escaped, mathematics (`τ`, `q̇`, `≤`, `ᵀ`) in `$…$`, a subscript after a letter or a
/// digit (`T_min`, `x_1`) set as one, everything ASCII.
pub fn text(t: &str) -> String {
    text_with(t, true)
}

/// A name (a file, a solver, a symbol) in text mode: as [`text`], with `_` kept as an
/// underscore.
pub fn name(t: &str) -> String {
    text_with(t, false)
}

fn text_with(t: &str, scripts: bool) -> String {
    let chars: Vec<char> = t.chars().collect();
    let mut out = String::new();
    let mut math = String::new();
    let flush = |out: &mut String, math: &mut String| {
        if !math.is_empty() {
            out.push('$');
            out.push_str(math.trim_end());
            out.push('$');
            math.clear();
        }
    };
    let mut i = 0;
    while i < chars.len() {
        let (m, next) = text_math(&chars, i);
        if let Some(m) = m {
            // Commands are closed by braces, so that letters may follow.
            math.push_str(&m);
            i = next;
            continue;
        }
        let c = chars[i];
        if scripts && c == '_' {
            if let Some((sub, next)) = text_subscript(&chars, i) {
                math.push_str(&sub);
                i = next;
                continue;
            }
        }
        flush(&mut out, &mut math);
        match text_char(c) {
            Some(s) => out.push_str(s),
            None if c.is_ascii() => text_ascii(c, &mut out),
            None => out.push_str(&format!("(U+{:04X})", c as u32)),
        }
        i += 1;
    }
    flush(&mut out, &mut math);
    out
}

/// `_min` after a variable (one letter, a Greek letter, an accented letter, a closing
/// bracket): `{}_{\mathrm{min}}` (one letter stays italic), and the index after it. An
/// identifier such as `null_space` keeps its underscore.
fn text_subscript(chars: &[char], i: usize) -> Option<(String, usize)> {
    let before = *chars.get(i.checked_sub(1)?)?;
    let variable = if before.is_ascii_alphabetic() {
        // One letter, not the end of a word.
        !i.checked_sub(2)
            .and_then(|k| chars.get(k))
            .is_some_and(|c| c.is_alphanumeric() || *c == '_')
    } else {
        ")]".contains(before)
            || notation::combining(before).is_some()
            || (before.is_alphabetic() && !before.is_ascii())
    };
    if !variable {
        return None;
    }
    let mut end = i + 1;
    while chars.get(end).is_some_and(char::is_ascii_alphanumeric) {
        end += 1;
    }
    let run: String = chars[i + 1..end].iter().collect();
    match run.len() {
        0 => None,
        1 => Some((format!("{{}}_{{{run}}}"), end)),
        _ => Some((format!("{{}}_{{\\mathrm{{{run}}}}}"), end)),
    }
}

/// The mathematics at `chars[i]`, if any (a letter with accents, a Greek letter, a
/// symbol, a run of superscripts or subscripts), and the index after it.
fn text_math(chars: &[char], i: usize) -> (Option<String>, usize) {
    let c = chars[i];
    let mut j = i + 1;
    let mut accents = Vec::new();
    while let Some(a) = chars.get(j).and_then(|c| notation::combining(*c)) {
        accents.push(a);
        j += 1;
    }
    if let Some((base, a)) = notation::precomposed(c) {
        accents.insert(0, a);
        return (Some(ident(&base.to_string(), &accents)), j);
    }
    if !accents.is_empty() {
        return (Some(ident(&c.to_string(), &accents)), j);
    }
    match c {
        // Primes on what comes before: `S′` is S', not S and a prime sign.
        '′' => return (Some("{}'".into()), i + 1),
        '″' => return (Some("{}''".into()), i + 1),
        _ => {}
    }
    if let Some(m) = math_char(c) {
        return (Some(format!("{{{m}}}")), i + 1);
    }
    for (mark, read) in [
        ('^', notation::superscript as fn(char) -> Option<char>),
        ('_', notation::subscript),
    ] {
        if read(c).is_some() {
            let mut run = String::new();
            let mut j = i;
            while let Some(s) = chars.get(j).and_then(|c| read(*c)) {
                run.push(s);
                j += 1;
            }
            return (Some(format!("{{}}{mark}{{{run}}}")), j);
        }
    }
    if notation::combining(c).is_some() {
        // A mark with nothing to sit on.
        return (Some(String::new()), i + 1);
    }
    (None, i + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_are_mathematics() {
        assert_eq!(label("q̈_D"), "\\ddot{q}_{D}");
        assert_eq!(label("τ_A"), "{\\tau}_{A}");
        assert_eq!(label("J#"), "J^{\\#}");
        assert_eq!(label("M⁻¹(q)"), "M^{-1}(q)");
        assert_eq!(label("T_min"), "T_{\\mathrm{min}}");
        assert_eq!(label("J12"), "J_{12}");
        assert_eq!(
            label("task error b − J q̇"),
            "\\text{task error}\\ b{-}J\\,\\dot{q}"
        );
        assert_eq!(label("‖q̈‖"), "{\\|}\\ddot{q}{\\|}");
    }

    #[test]
    fn text_is_ascii_and_escaped() {
        assert_eq!(text("a _b & 50% #1"), "a \\_b \\& 50\\% \\#1");
        assert_eq!(text("T_min, x_1"), "T${}_{\\mathrm{min}}$, x${}_{1}$");
        assert_eq!(text("null_space, J12_x"), "null\\_space, J12\\_x");
        assert_eq!(text("τ_max"), "${\\tau}{}_{\\mathrm{max}}$");
        assert_eq!(name("feb2023_ex1"), "feb2023\\_ex1");
        assert_eq!(text("τ = M q̈"), "${\\tau}$ = M $\\ddot{q}$");
        assert_eq!(text("q̇ᵀ — x"), "$\\dot{q}{}^{T}$ --- x");
        assert_eq!(text("☃"), "(U+2603)");
    }

    #[test]
    fn numbers_in_scientific_notation() {
        assert_eq!(number("1.2346e20".into()), "1.2346 \\times 10^{20}");
        assert_eq!(number("4.40e-12".into()), "4.40 \\times 10^{-12}");
        assert_eq!(number("-0.5".into()), "-0.5");
    }
}
