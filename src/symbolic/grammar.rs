//! Expression strings of the problem files: `"pi/4"`, `"m*l^2/12"`, `"sqrt(2)/2"`.
//!
//! Owns the grammar, the parser into an [`Ast`], and its floating-point evaluation.
//! The exact symbolic core converts the same [`Ast`] into its own canonical form, so
//! there is one grammar for every consumer.
//!
//! Grammar (usual precedence, `^` right-associative and binding tighter than unary minus,
//! so `-x^2 = -(x^2)`):
//! ```text
//! expr   := term (('+' | '-') term)*
//! term   := unary (('*' | '/') unary)*
//! unary  := ('-' | '+') unary | power
//! power  := atom ('^' unary)?
//! atom   := number | name | name '(' expr (',' expr)* ')' | '(' expr ')'
//! ```
//! Names: `pi` (π), declared symbols, and the functions `sqrt sin cos tan asin acos atan
//! atan2 exp ln abs`.
//!
//! Every consumer of an [`Ast`] (evaluation, symbol collection, the symbolic conversion,
//! even dropping it) recurses over the tree, so the parser rejects trees deeper than
//! [`MAX_DEPTH`] (a sum of n terms is n deep) instead of overflowing the stack later.

use std::collections::BTreeSet;
use std::fmt;

/// A parsed expression.
#[derive(Debug, Clone, PartialEq)]
pub enum Ast {
    /// A literal number as written (kept as text too, so exact consumers can read
    /// `0.1` as 1/10 rather than its binary approximation).
    Num(f64, String),
    /// The constant π.
    Pi,
    /// A symbol name (a declared symbol, or a joint variable for symbolic consumers).
    Sym(String),
    Neg(Box<Ast>),
    Add(Box<Ast>, Box<Ast>),
    Sub(Box<Ast>, Box<Ast>),
    Mul(Box<Ast>, Box<Ast>),
    Div(Box<Ast>, Box<Ast>),
    Pow(Box<Ast>, Box<Ast>),
    /// A function call, e.g. `sqrt(2)`, `cos(q2 + q4)`, `atan2(y, x)`.
    Call(String, Vec<Ast>),
}

/// Functions the grammar knows, with their number of arguments.
pub const FUNCTIONS: &[(&str, usize)] = &[
    ("sqrt", 1),
    ("sin", 1),
    ("cos", 1),
    ("tan", 1),
    ("asin", 1),
    ("acos", 1),
    ("atan", 1),
    ("atan2", 2),
    ("exp", 1),
    ("ln", 1),
    ("abs", 1),
];

/// The deepest expression tree the parser builds: parentheses, signs, powers and
/// calls nest one level each, and a chain `a + b + c` is one level per operator. Course
/// expressions are a few levels deep, printed sums of the dynamic model under 100 (the
/// deepest of the shipped files' results). The symbolic conversion of a
/// tree this deep fits a debug test thread's 2 MiB stack (about 300 levels do).
pub const MAX_DEPTH: usize = 256;

/// The deepest nesting of parentheses, signs, exponents and calls (the parser recurses
/// on each, several frames a level).
pub const MAX_NESTING: usize = 200;

/// A parse error: what went wrong and the byte offset in the expression string.
#[derive(Debug, Clone, PartialEq)]
pub struct ParseError {
    pub message: String,
    pub offset: usize,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (at character {})", self.message, self.offset + 1)
    }
}

impl std::error::Error for ParseError {}

/// Longest expression text [characters]; the problem files' limit on every string
/// (`problem::limits`).
pub const MAX_TEXT_CHARS: usize = 10_000;

/// Parses an expression string into an [`Ast`]; texts longer than [`MAX_TEXT_CHARS`]
/// characters are refused unread.
pub fn parse(text: &str) -> Result<Ast, ParseError> {
    let max = MAX_TEXT_CHARS;
    if text.len() > max && text.chars().count() > max {
        return Err(ParseError {
            message: format!(
                "the expression has {} characters, more than the limit of {max}",
                text.chars().count()
            ),
            offset: 0,
        });
    }
    let tokens = lex(text)?;
    let mut p = Parser {
        tokens,
        pos: 0,
        nesting: 0,
    };
    let (ast, _) = p.expr()?;
    if p.pos < p.tokens.len() {
        let (tok, off) = &p.tokens[p.pos];
        return Err(ParseError {
            message: format!("unexpected `{}`", echo(&tok.to_string())),
            offset: *off,
        });
    }
    Ok(ast)
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Num(f64, String),
    Name(String),
    Op(char),
}

impl fmt::Display for Tok {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Tok::Num(_, s) | Tok::Name(s) => write!(f, "{s}"),
            Tok::Op(c) => write!(f, "{c}"),
        }
    }
}

/// The characters `start..end` of `text` (whose characters are `chars`; offsets count
/// characters) as a string: a copy of the slice where every character is one byte.
fn piece(text: &str, chars: &[char], start: usize, end: usize) -> String {
    if text.len() == chars.len() {
        text[start..end].to_string()
    } else {
        chars[start..end].iter().collect()
    }
}

fn lex(text: &str) -> Result<Vec<(Tok, usize)>, ParseError> {
    let bytes: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit() || c == '.' {
            let (tok, end) = lex_number(text, &bytes, i)?;
            out.push((tok, i));
            i = end;
        } else if c == 'π' {
            // Before the names: π is alphabetic, and the grammar reads it as `pi`.
            out.push((Tok::Name("pi".into()), i));
            i += 1;
        } else if c.is_alphabetic() || c == '_' {
            let start = i;
            while i < bytes.len() && (bytes[i].is_alphanumeric() || bytes[i] == '_') {
                i += 1;
            }
            out.push((Tok::Name(piece(text, &bytes, start, i)), start));
        } else if "+-*/^(),".contains(c) {
            out.push((Tok::Op(c), i));
            i += 1;
        } else if c == '·' || c == '×' {
            out.push((Tok::Op('*'), i));
            i += 1;
        } else if c == '−' {
            out.push((Tok::Op('-'), i));
            i += 1;
        } else {
            return Err(ParseError {
                message: format!("unexpected character `{c}`"),
                offset: i,
            });
        }
    }
    Ok(out)
}

/// The number literal starting at `start` (digits and points, an optional exponent) and
/// the index after it; a literal beyond ±1.8e308 is refused.
fn lex_number(text: &str, bytes: &[char], start: usize) -> Result<(Tok, usize), ParseError> {
    let mut i = start;
    while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == '.') {
        i += 1;
    }
    if i < bytes.len() && (bytes[i] == 'e' || bytes[i] == 'E') {
        let mut j = i + 1;
        if j < bytes.len() && (bytes[j] == '+' || bytes[j] == '-') {
            j += 1;
        }
        if j < bytes.len() && bytes[j].is_ascii_digit() {
            i = j;
            while i < bytes.len() && bytes[i].is_ascii_digit() {
                i += 1;
            }
        }
    }
    let s = piece(text, bytes, start, i);
    let v: f64 = s.parse().map_err(|_| ParseError {
        message: format!("`{}` is not a number", echo(&s)),
        offset: start,
    })?;
    if !v.is_finite() {
        return Err(ParseError {
            message: format!("`{}` is beyond the largest number ±1.8e308", echo(&s)),
            offset: start,
        });
    }
    Ok((Tok::Num(v, s), i))
}

struct Parser {
    tokens: Vec<(Tok, usize)>,
    pos: usize,
    /// Current recursion depth of the parser itself.
    nesting: usize,
}

/// A subtree and its depth.
type Node = (Ast, usize);

impl Parser {
    fn peek_op(&self) -> Option<char> {
        match self.tokens.get(self.pos) {
            Some((Tok::Op(c), _)) => Some(*c),
            _ => None,
        }
    }

    fn offset(&self) -> usize {
        self.tokens
            .get(self.pos)
            .map(|t| t.1)
            .or_else(|| self.tokens.last().map(|t| t.1 + 1))
            .unwrap_or(0)
    }

    /// Fails when a tree of `depth` levels goes past [`MAX_DEPTH`], or the parser's own
    /// recursion past [`MAX_NESTING`].
    fn deep(&self, depth: usize) -> Result<(), ParseError> {
        let message = if self.nesting > MAX_NESTING {
            format!("parentheses, signs, powers and calls nest more than {MAX_NESTING} levels deep")
        } else if depth > MAX_DEPTH {
            format!("the expression chains more than {MAX_DEPTH} operations (tree levels deep)")
        } else {
            return Ok(());
        };
        Err(ParseError {
            message,
            offset: self.offset(),
        })
    }

    /// Runs `f` one recursion level deeper.
    fn nested<T>(
        &mut self,
        f: impl FnOnce(&mut Self) -> Result<T, ParseError>,
    ) -> Result<T, ParseError> {
        self.nesting += 1;
        self.deep(0)?;
        let r = f(self);
        self.nesting -= 1;
        r
    }

    fn expect_op(&mut self, c: char) -> Result<(), ParseError> {
        if self.peek_op() == Some(c) {
            self.pos += 1;
            Ok(())
        } else {
            Err(ParseError {
                message: format!("expected `{c}`"),
                offset: self.offset(),
            })
        }
    }

    fn expr(&mut self) -> Result<Node, ParseError> {
        let (mut lhs, mut depth) = self.term()?;
        while let Some(op @ ('+' | '-')) = self.peek_op() {
            self.pos += 1;
            let (rhs, d) = self.term()?;
            depth = depth.max(d) + 1;
            self.deep(depth)?;
            lhs = if op == '+' {
                Ast::Add(Box::new(lhs), Box::new(rhs))
            } else {
                Ast::Sub(Box::new(lhs), Box::new(rhs))
            };
        }
        Ok((lhs, depth))
    }

    fn term(&mut self) -> Result<Node, ParseError> {
        let (mut lhs, mut depth) = self.unary()?;
        while let Some(op @ ('*' | '/')) = self.peek_op() {
            self.pos += 1;
            let (rhs, d) = self.unary()?;
            depth = depth.max(d) + 1;
            self.deep(depth)?;
            lhs = if op == '*' {
                Ast::Mul(Box::new(lhs), Box::new(rhs))
            } else {
                Ast::Div(Box::new(lhs), Box::new(rhs))
            };
        }
        Ok((lhs, depth))
    }

    fn unary(&mut self) -> Result<Node, ParseError> {
        match self.peek_op() {
            Some('-') => {
                self.pos += 1;
                let (a, d) = self.nested(Self::unary)?;
                self.deep(d + 1)?;
                Ok((Ast::Neg(Box::new(a)), d + 1))
            }
            Some('+') => {
                self.pos += 1;
                self.nested(Self::unary)
            }
            _ => self.power(),
        }
    }

    fn power(&mut self) -> Result<Node, ParseError> {
        let (base, db) = self.atom()?;
        if self.peek_op() == Some('^') {
            self.pos += 1;
            let (exp, de) = self.nested(Self::unary)?;
            let depth = db.max(de) + 1;
            self.deep(depth)?;
            return Ok((Ast::Pow(Box::new(base), Box::new(exp)), depth));
        }
        Ok((base, db))
    }

    fn atom(&mut self) -> Result<Node, ParseError> {
        let off = self.offset();
        let Some((tok, _)) = self.tokens.get(self.pos).cloned() else {
            return Err(ParseError {
                message: "expression ends too early".into(),
                offset: off,
            });
        };
        self.pos += 1;
        match tok {
            Tok::Num(v, s) => Ok((Ast::Num(v, s), 1)),
            Tok::Op('(') => {
                let e = self.nested(Self::expr)?;
                self.expect_op(')')?;
                Ok(e)
            }
            Tok::Name(name) => {
                if self.peek_op() == Some('(') {
                    self.pos += 1;
                    self.call(name, off)
                } else if name == "pi" {
                    Ok((Ast::Pi, 1))
                } else {
                    Ok((Ast::Sym(name), 1))
                }
            }
            Tok::Op(c) => Err(ParseError {
                message: format!("unexpected `{c}`"),
                offset: off,
            }),
        }
    }

    /// A call `name(arg, …)` after its `(`: a known function with its number of
    /// arguments (`off`: where the name starts, for the messages).
    fn call(&mut self, name: String, off: usize) -> Result<Node, ParseError> {
        let Some(&(_, arity)) = FUNCTIONS.iter().find(|(f, _)| *f == name) else {
            return Err(ParseError {
                message: format!(
                    "unknown function `{}` (known: {})",
                    echo(&name),
                    FUNCTIONS.iter().map(|f| f.0).collect::<Vec<_>>().join(", ")
                ),
                offset: off,
            });
        };
        let (first, mut depth) = self.nested(Self::expr)?;
        let mut args = vec![first];
        while self.peek_op() == Some(',') {
            self.pos += 1;
            let (a, d) = self.nested(Self::expr)?;
            depth = depth.max(d);
            args.push(a);
        }
        depth += 1;
        self.deep(depth)?;
        self.expect_op(')')?;
        if args.len() != arity {
            return Err(ParseError {
                message: format!("`{name}` takes {arity} argument(s), got {}", args.len()),
                offset: off,
            });
        }
        Ok((Ast::Call(name, args), depth))
    }
}

impl Ast {
    /// The symbol names the expression uses, sorted.
    pub fn symbols(&self) -> BTreeSet<String> {
        let mut out = BTreeSet::new();
        self.collect(&mut out);
        out
    }

    fn collect(&self, out: &mut BTreeSet<String>) {
        match self {
            Ast::Num(..) | Ast::Pi => {}
            Ast::Sym(s) => {
                out.insert(s.clone());
            }
            Ast::Neg(a) => a.collect(out),
            Ast::Add(a, b) | Ast::Sub(a, b) | Ast::Mul(a, b) | Ast::Div(a, b) | Ast::Pow(a, b) => {
                a.collect(out);
                b.collect(out);
            }
            Ast::Call(_, args) => args.iter().for_each(|a| a.collect(out)),
        }
    }

    /// Evaluates in floating point; `lookup` gives each symbol's value (None: unknown).
    /// Every intermediate result must be a finite real number: a division by zero, the
    /// square root of a negative number, an overflow (`1e308*10`), ... is an `Err` naming
    /// the operation, never a NaN or an infinity passed on.
    pub fn eval(&self, lookup: &dyn Fn(&str) -> Option<f64>) -> Result<f64, String> {
        let v = match self {
            Ast::Num(v, _) => *v,
            Ast::Pi => std::f64::consts::PI,
            Ast::Sym(s) => lookup(s).ok_or_else(|| format!("symbol `{s}` has no value"))?,
            Ast::Neg(a) => -a.eval(lookup)?,
            Ast::Add(a, b) => a.eval(lookup)? + b.eval(lookup)?,
            Ast::Sub(a, b) => a.eval(lookup)? - b.eval(lookup)?,
            Ast::Mul(a, b) => a.eval(lookup)? * b.eval(lookup)?,
            Ast::Div(a, b) => {
                let (x, y) = (a.eval(lookup)?, b.eval(lookup)?);
                if y == 0.0 {
                    return Err(format!("division by zero ({} / 0)", short(x)));
                }
                x / y
            }
            Ast::Pow(a, b) => power(a.eval(lookup)?, b.eval(lookup)?)?,
            Ast::Call(f, args) => {
                let x = args[0].eval(lookup)?;
                let y = match args.get(1) {
                    Some(b) => Some(b.eval(lookup)?),
                    None => None,
                };
                call(f, x, y)?
            }
        };
        if v.is_finite() {
            Ok(v)
        } else {
            Err("a result beyond the largest number ±1.8e308 (an overflow)".into())
        }
    }
}

/// A number as a message quotes it: plain with up to 6 decimals between 1e-4 and 1e6,
/// else in scientific notation (Rust prints 1e308 with 309 digits).
pub fn short(x: f64) -> String {
    if x == 0.0 || (1e-4..1e6).contains(&x.abs()) {
        let s = format!("{x:.6}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{x:.3e}")
    }
}

/// `x^y` over the reals: integer exponents by repeated multiplication, a negative base
/// only with an integer exponent, 0 only with a positive one.
pub(crate) fn power(x: f64, y: f64) -> Result<f64, String> {
    if x == 0.0 && y < 0.0 {
        return Err(format!("division by zero (0^{})", short(y)));
    }
    if x < 0.0 && y.fract() != 0.0 {
        return Err(format!(
            "({})^{} is not a real number (a negative base needs an integer exponent)",
            short(x),
            short(y)
        ));
    }
    Ok(if y.fract() == 0.0 && y.abs() < 64.0 {
        x.powi(y as i32)
    } else {
        x.powf(y)
    })
}

/// A function of the grammar at `x` (and `y`, the second argument of `atan2`), refused
/// outside its real domain.
pub(crate) fn call(f: &str, x: f64, y: Option<f64>) -> Result<f64, String> {
    let domain = |ok: bool, what: &str| {
        if ok {
            Ok(())
        } else {
            Err(format!("{f}({}) is not defined: {what}", short(x)))
        }
    };
    Ok(match f {
        "sqrt" => {
            domain(x >= 0.0, "the square root of a negative number")?;
            x.sqrt()
        }
        "ln" => {
            domain(x > 0.0, "the logarithm needs a positive argument")?;
            x.ln()
        }
        "asin" | "acos" => {
            domain(x.abs() <= 1.0, "the argument must lie in [-1, 1]")?;
            if f == "asin" {
                x.asin()
            } else {
                x.acos()
            }
        }
        "sin" => x.sin(),
        "cos" => x.cos(),
        "tan" => x.tan(),
        "atan" => x.atan(),
        "atan2" => x.atan2(y.ok_or("`atan2` takes 2 arguments")?),
        "exp" => x.exp(),
        "abs" => x.abs(),
        other => return Err(format!("unknown function `{other}`")),
    })
}

/// The longest echo of a written value in a message, in characters.
pub const MAX_ECHO: usize = 60;

/// A written text as messages quote it: whole when short, else its first
/// [`MAX_ECHO`] characters, an ellipsis and its length (a 200 kB expression is not
/// repeated in its own error).
pub fn echo(text: &str) -> String {
    let n = text.chars().count();
    if n <= MAX_ECHO {
        return text.to_string();
    }
    let head: String = text.chars().take(MAX_ECHO).collect();
    format!("{head}… ({n} characters)")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(s: &str) -> f64 {
        parse(s)
            .unwrap()
            .eval(&|n| match n {
                "l" => Some(2.0),
                "m" => Some(3.0),
                _ => None,
            })
            .unwrap()
    }

    #[test]
    fn precedence_and_constants() {
        assert!((ev("pi/4") - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
        assert!((ev("-pi/2") + std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!(ev("m*l^2/12"), 1.0);
        assert_eq!(ev("-l^2"), -4.0);
        assert_eq!(ev("2^3^2"), 512.0);
        assert_eq!(ev("l/2"), 1.0);
        assert!((ev("sqrt(2)/2") - 0.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(ev("1e-3 * 1000"), 1.0);
        assert_eq!(ev("atan2(1, 1) * 4 / pi"), 1.0);
    }

    /// Names and numbers read the same from a text with characters of more than one
    /// byte (π, ·, −) as from its ASCII spelling, and offsets still count characters.
    #[test]
    fn names_and_numbers_after_wide_characters() {
        assert_eq!(
            parse("π·l_1 − 2.5e-1*m2").unwrap(),
            parse("pi*l_1 - 2.5e-1*m2").unwrap()
        );
        let err = parse("π·l_1 + 1e999").unwrap_err();
        assert_eq!(err.offset, 8);
        assert!(err.message.contains("`1e999`"), "{}", err.message);
    }

    #[test]
    fn symbols_are_collected() {
        let s = parse("m*l^2/12 + cos(q2 + q4)").unwrap().symbols();
        assert_eq!(
            s.into_iter().collect::<Vec<_>>(),
            vec!["l", "m", "q2", "q4"]
        );
    }

    #[test]
    fn errors_point_at_the_problem() {
        assert_eq!(
            parse("1 +").unwrap_err().message,
            "expression ends too early"
        );
        assert!(parse("foo(1)")
            .unwrap_err()
            .message
            .contains("unknown function"));
        assert!(parse("(1").unwrap_err().message.contains("expected `)`"));
        assert_eq!(parse("2 $ 3").unwrap_err().offset, 2);
        assert!(parse("atan2(1)")
            .unwrap_err()
            .message
            .contains("2 argument"));
    }

    /// Depth of a tree, by an explicit stack (so the test itself cannot overflow).
    fn depth(a: &Ast) -> usize {
        let mut stack = vec![(a, 1)];
        let mut max = 0;
        while let Some((a, d)) = stack.pop() {
            max = max.max(d);
            match a {
                Ast::Neg(x) => stack.push((x, d + 1)),
                Ast::Add(x, y)
                | Ast::Sub(x, y)
                | Ast::Mul(x, y)
                | Ast::Div(x, y)
                | Ast::Pow(x, y) => {
                    stack.push((x, d + 1));
                    stack.push((y, d + 1));
                }
                Ast::Call(_, args) => args.iter().for_each(|x| stack.push((x, d + 1))),
                _ => {}
            }
        }
        max
    }

    #[test]
    fn long_texts_are_refused_unread() {
        let max = MAX_TEXT_CHARS;
        assert!(parse(&"x".repeat(max)).is_ok());
        let e = parse(&vec!["1"; max].join("+")).unwrap_err();
        assert!(
            e.message.contains("more than the limit of 10000"),
            "{}",
            e.message
        );
    }

    #[test]
    fn non_finite_steps_are_errors_naming_the_operation() {
        let err = |s: &str| parse(s).unwrap().eval(&|_| None).unwrap_err();
        assert!(err("1/0").contains("division by zero"));
        assert!(err("1/(1/0)").contains("division by zero"));
        assert!(err("sqrt(-1)").contains("square root of a negative"));
        assert!(err("ln(0)").contains("positive argument"));
        assert!(err("asin(2)").contains("[-1, 1]"));
        assert!(err("1e308*10").contains("overflow"));
        assert!(err("(1e308*10) - (1e308*10)").contains("overflow"));
        assert!(err("exp(1000)").contains("overflow"));
        assert!(err("(-8)^(1/3)").contains("not a real number"));
        assert!(err("0^-1").contains("division by zero"));
        assert!(parse("1e999")
            .unwrap_err()
            .message
            .contains("largest number"));
        assert_eq!(parse("2^0.5").unwrap().eval(&|_| None), Ok(2f64.sqrt()));
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_stack_overflow() {
        // Deep, but within the length limit (MAX_TEXT_CHARS).
        let n = 1_000;
        let deep = [
            format!("{}1{}", "(".repeat(n), ")".repeat(n)),
            format!("{}1", "-".repeat(n)),
            format!("{}1", "+".repeat(n)),
            format!("{}1", "2^".repeat(n)),
            format!("{}1{}", "sin(".repeat(n), ")".repeat(n)),
            vec!["1"; 2 * n].join(" + "),
            vec!["x"; 2 * n].join("*"),
        ];
        for text in &deep {
            let e = parse(text).unwrap_err();
            assert!(e.message.contains("levels deep"), "{}", e.message);
        }
        // Right at the limit the tree is built, and evaluation (recursive) copes with it.
        let chain = vec!["1"; MAX_DEPTH].join(" + ");
        let ast = parse(&chain).unwrap();
        assert_eq!(depth(&ast), MAX_DEPTH);
        assert_eq!(ast.eval(&|_| None).unwrap(), MAX_DEPTH as f64);
        let k = MAX_NESTING / 2 - 1;
        assert!(parse(&format!("{}1{}", "(-".repeat(k), ")".repeat(k))).is_ok());
        let k = MAX_NESTING + 1;
        assert!(parse(&format!("{}1{}", "(".repeat(k), ")".repeat(k))).is_err());
        assert!(parse(&vec!["1"; MAX_DEPTH + 1].join(" + ")).is_err());
    }
}
