//! MathML (the presentation markup that browsers render natively) for the HTML report:
//! labels from their course notation ([`notation`](super::notation)), numbers, vectors
//! and matrices, factors, and expressions.
//!
//! An expression is converted from the LaTeX the symbolic core prints (the same factored
//! form the LaTeX report shows), which uses a small subset of LaTeX: `\frac`, `\dot`,
//! `\ddot`, `\left( … \right)`, scripts, Greek letters, `\cos`, `\sin`, `\mathit{…}`. An
//! expression whose LaTeX leaves that subset is converted from its `infix` instead
//! (parsed by the problem files' grammar), and failing that printed as text.

use super::notation::{self, Accent, Atom};
use super::{Expression, Factor};
use crate::symbolic::grammar::{self as expr, Ast};

/// Text made safe inside XML (elements and attribute values).
pub fn escape(t: &str) -> String {
    let mut out = String::with_capacity(t.len());
    for c in t.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            c if c.is_control() && c != '\n' && c != '\t' => {}
            c => out.push(c),
        }
    }
    out
}

fn mi(t: &str) -> String {
    format!("<mi>{}</mi>", escape(t))
}

fn mo(t: &str) -> String {
    format!("<mo>{}</mo>", escape(t))
}

fn mn(t: &str) -> String {
    format!("<mn>{}</mn>", escape(t))
}

fn row(parts: &[String]) -> String {
    format!("<mrow>{}</mrow>", parts.concat())
}

/// A label of the course notation.
pub fn label(l: &str) -> String {
    atoms(&notation::parse(l))
}

fn atoms(list: &[Atom]) -> String {
    let mut out: Vec<String> = Vec::new();
    for a in list {
        let el = match a {
            Atom::Words(w) => format!("<mtext>{}</mtext>", escape(w)),
            Atom::Ident { name, accents } => ident(name, accents),
            Atom::Number(n) => mn(n),
            Atom::Function(f) => format!("<mi mathvariant=\"normal\">{}</mi>", escape(f)),
            // A label's brackets keep their size: a bracket of a flat row may be
            // stretched by a script inside it, its partner not.
            Atom::Op(c) if "()[]|‖".contains(*c) => {
                format!("<mo stretchy=\"false\">{}</mo>", escape(&c.to_string()))
            }
            Atom::Op(c) => mo(&c.to_string()),
            Atom::Space => "<mspace width=\"0.25em\"/>".into(),
            Atom::Sub(s) | Atom::Sup(s) => {
                let tag = if matches!(a, Atom::Sub(_)) {
                    "msub"
                } else {
                    "msup"
                };
                let base = match out.pop() {
                    Some(b) if !b.starts_with("<mspace") => b,
                    other => {
                        out.extend(other);
                        "<mrow></mrow>".into()
                    }
                };
                format!("<{tag}>{base}{}</{tag}>", row(&[atoms(s)]))
            }
        };
        out.push(el);
    }
    out.concat()
}

fn accent_char(a: Accent) -> &'static str {
    match a {
        Accent::Dot => "\u{02D9}",
        Accent::Ddot => "\u{00A8}",
        Accent::Dddot => "\u{22EF}",
        Accent::Bar => "\u{00AF}",
        Accent::Tilde => "\u{02DC}",
        Accent::Hat => "\u{02C6}",
    }
}

fn ident(name: &str, accents: &[Accent]) -> String {
    let mut s = mi(name);
    for a in accents {
        s = format!(
            "<mover accent=\"true\">{s}<mo>{}</mo></mover>",
            accent_char(*a)
        );
    }
    s
}

/// A formatted number (`-0.5`, `1.2346e20`): a minus sign, and powers of ten as such.
pub fn number(s: &str) -> String {
    let (sign, rest) = match s.strip_prefix('-') {
        Some(r) => (mo("−"), r),
        None => (String::new(), s),
    };
    match rest.split_once('e') {
        Some((m, e)) if !e.is_empty() => {
            let e = e.replace('-', "−");
            format!(
                "{sign}{}<mo>×</mo><msup><mn>10</mn><mn>{}</mn></msup>",
                mn(m),
                escape(&e)
            )
        }
        _ => format!("{sign}{}", mn(rest)),
    }
}

/// Rows of cells between parentheses (a column vector is one cell a row).
pub fn matrix(rows: &[Vec<String>]) -> String {
    let body: String = rows
        .iter()
        .map(|r| {
            let cells: String = r.iter().map(|c| format!("<mtd>{c}</mtd>")).collect();
            format!("<mtr>{cells}</mtr>")
        })
        .collect();
    format!("<mrow><mo>(</mo><mtable>{body}</mtable><mo>)</mo></mrow>")
}

/// The factor before the numbers (`m l²`), followed by a centred dot; empty for 1.
pub fn factor(f: &Factor) -> String {
    let Some(exponents) = f.exponents() else {
        return String::new();
    };
    let mut num = Vec::new();
    let mut den = Vec::new();
    for (name, e) in &exponents {
        let power = |e: f64| {
            if e == 1.0 {
                mi(name)
            } else {
                let shown = if e.fract() == 0.0 {
                    format!("{e:.0}")
                } else {
                    format!("{e}")
                };
                format!("<msup>{}{}</msup>", mi(name), mn(&shown))
            }
        };
        if *e > 0.0 {
            num.push(power(*e));
        } else if *e < 0.0 {
            den.push(power(-e));
        }
    }
    let body = match (num.is_empty(), den.is_empty()) {
        (true, true) => return String::new(),
        (false, true) => row(&num),
        (n, false) => {
            let top = if n { mn("1") } else { row(&num) };
            format!("<mfrac>{top}{}</mfrac>", row(&den))
        }
    };
    format!("{body}<mo>·</mo>")
}

/// An expression: from its LaTeX, else its infix, else its text.
pub fn expression(e: &Expression) -> String {
    latex(&e.latex)
        .or_else(|_| infix(&e.infix))
        .unwrap_or_else(|_| format!("<mtext>{}</mtext>", escape(&e.text)))
}

/// An infix expression (the problem files' grammar).
pub fn infix(text: &str) -> Result<String, String> {
    let ast = expr::parse(text).map_err(|e| e.to_string())?;
    Ok(ast_ml(&ast, 0))
}

/// Binding strength of an expression's top operator (higher binds tighter).
fn precedence(a: &Ast) -> u8 {
    match a {
        Ast::Add(..) | Ast::Sub(..) => 1,
        Ast::Mul(..) | Ast::Div(..) => 2,
        Ast::Neg(_) => 3,
        Ast::Pow(..) => 4,
        _ => 5,
    }
}

/// An [`Ast`] as MathML, in parentheses when its operator binds looser than `outer`.
fn ast_ml(a: &Ast, outer: u8) -> String {
    let body = match a {
        Ast::Num(_, text) => number(text),
        Ast::Pi => mi("π"),
        Ast::Sym(s) => symbol(s),
        Ast::Neg(x) => row(&[mo("−"), ast_ml(x, 3)]),
        Ast::Add(x, y) => row(&[ast_ml(x, 1), mo("+"), ast_ml(y, 2)]),
        Ast::Sub(x, y) => row(&[ast_ml(x, 1), mo("−"), ast_ml(y, 2)]),
        Ast::Mul(x, y) => {
            let times = if matches!(**y, Ast::Num(..)) {
                "·"
            } else {
                "\u{2062}"
            };
            row(&[ast_ml(x, 2), mo(times), ast_ml(y, 3)])
        }
        Ast::Div(x, y) => format!("<mfrac>{}{}</mfrac>", ast_ml(x, 0), ast_ml(y, 0)),
        Ast::Pow(x, y) => format!("<msup>{}{}</msup>", ast_ml(x, 5), ast_ml(y, 0)),
        Ast::Call(f, args) if f == "sqrt" => format!("<msqrt>{}</msqrt>", ast_ml(&args[0], 0)),
        Ast::Call(f, args) if f == "abs" => row(&[mo("|"), ast_ml(&args[0], 0), mo("|")]),
        Ast::Call(f, args) => {
            let list: Vec<String> = args.iter().map(|x| ast_ml(x, 0)).collect();
            let inner = list.join(&mo(","));
            row(&[mi(f), mo("\u{2061}"), mo("("), inner, mo(")")])
        }
    };
    if precedence(a) < outer {
        row(&[mo("("), body, mo(")")])
    } else {
        body
    }
}

/// A symbol of an expression: `q2` is q₂, `qd2` q̇₂, `qdd2` q̈₂, `theta` θ.
fn symbol(s: &str) -> String {
    let digits = s.trim_start_matches(|c: char| !c.is_ascii_digit());
    let letters = &s[..s.len() - digits.len()];
    let digits_only = digits.chars().all(|c| c.is_ascii_digit());
    let (base, accent) = match letters {
        "qd" if !digits.is_empty() => ("q", Some(Accent::Dot)),
        "qdd" if !digits.is_empty() => ("q", Some(Accent::Ddot)),
        l => (greek(l).unwrap_or(l), None),
    };
    let base = ident(base, accent.as_slice());
    if digits.is_empty() || !digits_only || letters.is_empty() {
        return if letters.is_empty() { mi(s) } else { base };
    }
    format!("<msub>{base}{}</msub>", mn(digits))
}

/// The Greek letter a symbol name spells.
fn greek(name: &str) -> Option<&'static str> {
    const NAMES: &[(&str, &str)] = &[
        ("alpha", "α"),
        ("beta", "β"),
        ("gamma", "γ"),
        ("delta", "δ"),
        ("epsilon", "ε"),
        ("zeta", "ζ"),
        ("eta", "η"),
        ("theta", "θ"),
        ("kappa", "κ"),
        ("lambda", "λ"),
        ("mu", "μ"),
        ("nu", "ν"),
        ("xi", "ξ"),
        ("rho", "ρ"),
        ("sigma", "σ"),
        ("tau", "τ"),
        ("phi", "φ"),
        ("chi", "χ"),
        ("psi", "ψ"),
        ("omega", "ω"),
        ("Delta", "Δ"),
        ("Gamma", "Γ"),
        ("Theta", "Θ"),
        ("Lambda", "Λ"),
        ("Sigma", "Σ"),
        ("Phi", "Φ"),
        ("Psi", "Ψ"),
        ("Omega", "Ω"),
    ];
    NAMES.iter().find(|(n, _)| *n == name).map(|(_, g)| *g)
}

/// A LaTeX formula of the symbolic core's subset as MathML; `Err` names what is
/// outside the subset.
pub fn latex(tex: &str) -> Result<String, String> {
    let chars: Vec<char> = tex.chars().collect();
    let mut p = Tex { chars, at: 0 };
    let nodes = p.sequence(None)?;
    Ok(nodes.concat())
}

/// A reader of the LaTeX subset.
struct Tex {
    chars: Vec<char>,
    at: usize,
}

impl Tex {
    fn peek(&self) -> Option<char> {
        self.chars.get(self.at).copied()
    }

    /// Elements up to `close` (or the end).
    fn sequence(&mut self, close: Option<char>) -> Result<Vec<String>, String> {
        let mut out: Vec<String> = Vec::new();
        loop {
            let Some(c) = self.peek() else {
                return match close {
                    None => Ok(out),
                    Some(c) => Err(format!("a `{c}` is missing")),
                };
            };
            self.at += 1;
            match c {
                c if Some(c) == close => return Ok(out),
                ' ' => {}
                '_' | '^' => {
                    let script = self.argument()?;
                    let base = out.pop().unwrap_or_else(|| "<mrow></mrow>".into());
                    out.push(attach(base, c, script));
                }
                '{' => out.push(row(&self.sequence(Some('}'))?)),
                '\\' => out.push(self.command()?),
                c if c.is_ascii_alphabetic() => out.push(mi(&c.to_string())),
                c if c.is_ascii_digit() || c == '.' => out.push(self.number(c)),
                '+' | '=' | '(' | ')' | '[' | ']' | ',' | '/' | '|' | '<' | '>' | ':' | '!' => {
                    out.push(mo(&c.to_string()))
                }
                '-' => out.push(mo("−")),
                other => return Err(format!("`{other}` is outside the subset")),
            }
        }
    }

    fn number(&mut self, first: char) -> String {
        let mut s = String::from(first);
        while let Some(c) = self.peek().filter(|c| c.is_ascii_digit() || *c == '.') {
            s.push(c);
            self.at += 1;
        }
        mn(&s)
    }

    /// The argument of a command or a script: a group or one character.
    fn argument(&mut self) -> Result<String, String> {
        while self.peek() == Some(' ') {
            self.at += 1;
        }
        match self.peek() {
            Some('{') => {
                self.at += 1;
                Ok(row(&self.sequence(Some('}'))?))
            }
            Some('\\') => {
                self.at += 1;
                self.command()
            }
            Some(c) => {
                self.at += 1;
                Ok(if c.is_ascii_digit() {
                    mn(&c.to_string())
                } else {
                    mi(&c.to_string())
                })
            }
            None => Err("an argument is missing".into()),
        }
    }

    /// The letters of a group `{name}` as plain text.
    fn name(&mut self) -> Result<String, String> {
        if self.peek() != Some('{') {
            return Err("a name in braces is missing".into());
        }
        self.at += 1;
        let start = self.at;
        while self.peek().is_some_and(|c| c.is_ascii_alphanumeric()) {
            self.at += 1;
        }
        let name: String = self.chars[start..self.at].iter().collect();
        if self.peek() != Some('}') {
            return Err("a name holds only letters and digits".into());
        }
        self.at += 1;
        Ok(name)
    }

    /// `\,` and the other one-character commands: a space or the character itself.
    fn escaped(&mut self) -> Result<String, String> {
        let c = self.peek().ok_or("a lone backslash")?;
        self.at += 1;
        match c {
            ',' | ';' | ' ' | '!' => Ok("<mspace width=\"0.2em\"/>".into()),
            '{' | '}' | '|' | '#' | '%' | '&' => Ok(mo(&c.to_string())),
            other => Err(format!("`\\{other}` is outside the subset")),
        }
    }

    fn command(&mut self) -> Result<String, String> {
        let start = self.at;
        while self.peek().is_some_and(|c| c.is_ascii_alphabetic()) {
            self.at += 1;
        }
        let name: String = self.chars[start..self.at].iter().collect();
        if name.is_empty() {
            return self.escaped();
        }
        let accent = match name.as_str() {
            "dot" => Some(Accent::Dot),
            "ddot" => Some(Accent::Ddot),
            "dddot" => Some(Accent::Dddot),
            "bar" | "overline" => Some(Accent::Bar),
            "tilde" => Some(Accent::Tilde),
            "hat" => Some(Accent::Hat),
            _ => None,
        };
        if let Some(a) = accent {
            let arg = self.argument()?;
            return Ok(format!(
                "<mover accent=\"true\">{arg}<mo>{}</mo></mover>",
                accent_char(a)
            ));
        }
        match name.as_str() {
            "frac" | "tfrac" | "dfrac" => {
                let (a, b) = (self.argument()?, self.argument()?);
                Ok(format!("<mfrac>{a}{b}</mfrac>"))
            }
            "sqrt" => Ok(format!("<msqrt>{}</msqrt>", self.argument()?)),
            "left" | "right" => {
                let c = self.peek().ok_or("a delimiter is missing")?;
                self.at += 1;
                Ok(match c {
                    '.' => String::new(),
                    c => mo(&c.to_string()),
                })
            }
            "mathit" | "mathrm" | "operatorname" | "text" => {
                let n = self.name()?;
                Ok(if name == "mathit" {
                    format!("<mi style=\"font-style: italic\">{}</mi>", escape(&n))
                } else {
                    format!("<mi mathvariant=\"normal\">{}</mi>", escape(&n))
                })
            }
            "cos" | "sin" | "tan" | "exp" | "ln" | "log" | "det" | "max" | "min" | "arctan"
            | "arcsin" | "arccos" => Ok(format!(
                "<mi mathvariant=\"normal\">{name}</mi><mo>\u{2061}</mo>"
            )),
            "quad" | "qquad" => Ok("<mspace width=\"1em\"/>".into()),
            n => named_symbol(n)
                .map(|s| s.to_string())
                .ok_or_else(|| format!("`\\{n}` is outside the subset")),
        }
    }
}

/// Attaches a script to a base: `_` below, `^` above, both when the base already has
/// the other one.
fn attach(base: String, mark: char, script: String) -> String {
    if mark == '^' {
        if let Some(inner) = base
            .strip_prefix("<msub>")
            .and_then(|b| b.strip_suffix("</msub>"))
        {
            return format!("<msubsup>{inner}{script}</msubsup>");
        }
        return format!("<msup>{base}{script}</msup>");
    }
    format!("<msub>{base}{script}</msub>")
}

/// Greek letters and symbols by their LaTeX names.
fn named_symbol(name: &str) -> Option<String> {
    let greek = [
        "alpha", "beta", "gamma", "delta", "zeta", "eta", "theta", "kappa", "lambda", "mu", "nu",
        "xi", "rho", "sigma", "tau", "phi", "chi", "psi", "omega", "Delta", "Gamma", "Theta",
        "Lambda", "Sigma", "Phi", "Psi", "Omega",
    ];
    if let Some(g) = greek
        .iter()
        .find(|g| **g == name)
        .and_then(|g| self::greek(g))
    {
        return Some(mi(g));
    }
    let op = match name {
        "pi" => return Some(mi("π")),
        "varepsilon" | "epsilon" => return Some(mi("ε")),
        "varphi" => return Some(mi("φ")),
        "infty" => return Some(mi("∞")),
        "cdot" => "·",
        "times" => "×",
        "pm" => "±",
        "mp" => "∓",
        "leq" | "le" => "≤",
        "geq" | "ge" => "≥",
        "neq" | "ne" => "≠",
        "equiv" => "≡",
        "to" => "→",
        "partial" => "∂",
        "dots" | "ldots" => "…",
        _ => return None,
    };
    Some(mo(op))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_latex_subset_converts() {
        assert_eq!(
            latex("\\frac{1}{2} m_{3} \\dot q_{1}^{2}").unwrap(),
            "<mfrac><mrow><mn>1</mn></mrow><mrow><mn>2</mn></mrow></mfrac><msub><mi>m</mi>\
             <mrow><mn>3</mn></mrow></msub><msubsup><mover accent=\"true\"><mi>q</mi>\
             <mo>\u{02D9}</mo></mover><mrow><mn>1</mn></mrow><mrow><mn>2</mn></mrow></msubsup>"
        );
        assert!(latex("\\left(a + b\\right)").is_ok());
        assert!(latex("\\unknown{x}").is_err());
        assert!(latex("{a").is_err());
    }

    #[test]
    fn labels_and_symbols() {
        assert_eq!(
            label("J#"),
            "<msup><mi>J</mi><mrow><mo>#</mo></mrow></msup>"
        );
        assert!(symbol("qd2").contains("<mover"));
        assert_eq!(symbol("theta"), "<mi>θ</mi>");
        assert_eq!(
            number("-1.5e-3"),
            "<mo>−</mo><mn>1.5</mn><mo>×</mo><msup><mn>10</mn><mn>−3</mn></msup>"
        );
        assert!(infix("sqrt(2)*cos(q1 + q2)^2").unwrap().contains("<msqrt>"));
    }
}
