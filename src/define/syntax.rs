//! The matrix language's lexer and parser (its own grammar, not the scalar one: it has
//! transposes, matrix literals, strings and the state suffix).
//!
//! ```text
//! expr    := term (('+' | '-') term)*
//! term    := unary (('*' | '/') unary)*
//! unary   := ('-' | '+') unary | power
//! power   := postfix ('^' unary)?
//! postfix := atom "'"*
//! atom    := number | string | name ('@' name)? ('(' args ')')?
//!          | '(' expr ')' | '[' row (';' row)* ']'
//! row     := expr (',' expr)*          args := expr (',' expr)*
//! ```
//! `^` binds tighter than unary minus (`-x^2 = -(x^2)`) and is right-associative
//! through its unary exponent; `'` after a value is a transpose, elsewhere it opens a
//! string (`norm(A, 'fro')`). Trees deeper than [`MAX_DEPTH`] and texts over
//! [`MAX_CHARS`] characters are refused, like the scalar grammar's.

use super::error::Fail;

/// The deepest expression tree (a chain `a + b + c` is one level per operator).
pub const MAX_DEPTH: usize = 256;
/// The deepest nesting of parentheses, brackets, signs, exponents and calls.
pub const MAX_NESTING: usize = 64;
/// The longest definition string [characters].
pub const MAX_CHARS: usize = 10_000;

/// A binary operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
}

impl BinOp {
    pub fn symbol(self) -> char {
        match self {
            BinOp::Add => '+',
            BinOp::Sub => '-',
            BinOp::Mul => '*',
            BinOp::Div => '/',
            BinOp::Pow => '^',
        }
    }
}

/// A parsed expression node with the byte offset of its operator or first character.
#[derive(Clone, Debug, PartialEq)]
pub struct SyntaxTree {
    pub pos: usize,
    pub kind: AstKind,
}

/// What a node is.
#[derive(Clone, Debug, PartialEq)]
pub enum AstKind {
    /// A number as written (the text keeps `0.1` exact for the exact domain).
    Num(f64, String),
    /// A quoted string (`'fro'`).
    Str(String),
    /// A name, with its `@state` suffix.
    Name(String, Option<String>),
    /// `name(args)` (a function, a built-in with arguments, or an index), with the
    /// `@state` suffix of the name.
    Call(String, Option<String>, Vec<SyntaxTree>),
    Neg(Box<SyntaxTree>),
    Transpose(Box<SyntaxTree>),
    Bin(BinOp, Box<SyntaxTree>, Box<SyntaxTree>),
    /// `[a, b; c, d]`: rows of blocks.
    Matrix(Vec<Vec<SyntaxTree>>),
    /// An index range of `A(…)`: `:` (every index, `None`) or `i1:i2`.
    Slice(Option<(Box<SyntaxTree>, Box<SyntaxTree>)>),
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Num(f64, String),
    Name(String),
    Str(String),
    Sym(char),
}

fn describe(t: &Tok) -> String {
    match t {
        Tok::Num(_, s) => format!("the number `{s}`"),
        Tok::Name(s) => format!("the name `{s}`"),
        Tok::Str(s) => format!("the string '{s}'"),
        Tok::Sym(c) => format!("`{c}`"),
    }
}

/// Splits `text` into tokens with their byte offsets.
fn lex(text: &str) -> Result<Vec<(Tok, usize)>, Fail> {
    let bytes = text.as_bytes();
    let mut out: Vec<(Tok, usize)> = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        if c.is_ascii_whitespace() {
            i += 1;
        } else if c.is_ascii_digit()
            || (c == b'.' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit))
        {
            let (tok, next) = number(text, i)?;
            out.push((tok, i));
            i = next;
        } else if c.is_ascii_alphabetic() || c == b'_' {
            let start = i;
            while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                i += 1;
            }
            out.push((Tok::Name(text[start..i].to_string()), start));
        } else if c == b'\'' && !after_value(out.last().map(|t| &t.0)) {
            let end = text[i + 1..]
                .find('\'')
                .ok_or_else(|| Fail::new(i, "unterminated string (a ' without its closing ')"))?;
            out.push((Tok::Str(text[i + 1..i + 1 + end].to_string()), i));
            i += end + 2;
        } else if b"+-*/^'()[],;@:".contains(&c) {
            out.push((Tok::Sym(c as char), i));
            i += 1;
        } else {
            let ch = text[i..].chars().next().unwrap_or('?');
            return Err(Fail::new(i, format!("unexpected character `{ch}`")));
        }
    }
    Ok(out)
}

/// Whether a `'` after this token is a transpose (it follows a value).
fn after_value(t: Option<&Tok>) -> bool {
    matches!(
        t,
        Some(Tok::Num(..) | Tok::Name(_) | Tok::Str(_) | Tok::Sym(')' | ']' | '\''))
    )
}

/// A number from byte `i`: digits, an optional fraction and an optional exponent.
fn number(text: &str, start: usize) -> Result<(Tok, usize), Fail> {
    let b = text.as_bytes();
    let digits = |mut i: usize| {
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        i
    };
    let mut i = digits(start);
    if i < b.len() && b[i] == b'.' {
        i = digits(i + 1);
    }
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        let mut j = i + 1;
        if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
            j += 1;
        }
        if j < b.len() && b[j].is_ascii_digit() {
            i = digits(j);
        }
    }
    let s = &text[start..i];
    let x: f64 = s
        .parse()
        .map_err(|_| Fail::new(start, format!("`{s}` is not a number")))?;
    if !x.is_finite() {
        return Err(Fail::new(start, format!("the number `{s}` is too large")));
    }
    Ok((Tok::Num(x, s.to_string()), i))
}

/// Parses one definition string.
pub fn parse(text: &str) -> Result<SyntaxTree, Fail> {
    let n = text.chars().count();
    if n > MAX_CHARS {
        return Err(Fail::new(
            0,
            format!("the definition has {n} characters, more than the limit of {MAX_CHARS}"),
        ));
    }
    let tokens = lex(text)?;
    if tokens.is_empty() {
        return Err(Fail::new(0, "the definition is empty"));
    }
    let mut p = Parser {
        tokens,
        pos: 0,
        nesting: 0,
        end: text.len(),
    };
    let (ast, _) = p.expr()?;
    if let Some((t, off)) = p.tokens.get(p.pos) {
        return Err(Fail::new(*off, format!("unexpected {}", describe(t))));
    }
    Ok(ast)
}

struct Parser {
    tokens: Vec<(Tok, usize)>,
    pos: usize,
    nesting: usize,
    end: usize,
}

type Parsed = Result<(SyntaxTree, usize), Fail>;

impl Parser {
    fn peek(&self) -> Option<&Tok> {
        self.tokens.get(self.pos).map(|t| &t.0)
    }

    fn offset(&self) -> usize {
        self.tokens.get(self.pos).map_or(self.end, |t| t.1)
    }

    fn is_sym(&self, c: char) -> bool {
        self.peek() == Some(&Tok::Sym(c))
    }

    fn expect(&mut self, c: char, what: &str) -> Result<(), Fail> {
        if self.is_sym(c) {
            self.pos += 1;
            return Ok(());
        }
        let found = self.peek().map_or("the end".to_string(), describe);
        Err(Fail::new(
            self.offset(),
            format!("expected `{c}` {what}, found {found}"),
        ))
    }

    /// Checks the depth of a new node and the parser's own recursion.
    fn node(&self, pos: usize, kind: AstKind, depth: usize) -> Parsed {
        if self.nesting > MAX_NESTING {
            return Err(Fail::new(pos, format!("parentheses, brackets, signs, powers and calls nest more than {MAX_NESTING} levels deep")));
        }
        if depth > MAX_DEPTH {
            return Err(Fail::new(
                pos,
                format!(
                    "the expression chains more than {MAX_DEPTH} operations (tree levels deep)"
                ),
            ));
        }
        Ok((SyntaxTree { pos, kind }, depth))
    }

    fn nested<T>(&mut self, f: impl FnOnce(&mut Self) -> Result<T, Fail>) -> Result<T, Fail> {
        self.nesting += 1;
        if self.nesting > MAX_NESTING {
            return Err(Fail::new(self.offset(), format!("parentheses, brackets, signs, powers and calls nest more than {MAX_NESTING} levels deep")));
        }
        let r = f(self);
        self.nesting -= 1;
        r
    }

    fn binary(&mut self, ops: &[(char, BinOp)], next: fn(&mut Self) -> Parsed) -> Parsed {
        let (mut lhs, mut d) = next(self)?;
        while let Some(&(_, op)) = ops.iter().find(|(c, _)| self.is_sym(*c)) {
            let at = self.offset();
            self.pos += 1;
            let (rhs, dr) = next(self)?;
            let depth = d.max(dr) + 1;
            (lhs, d) = self.node(at, AstKind::Bin(op, Box::new(lhs), Box::new(rhs)), depth)?;
        }
        Ok((lhs, d))
    }

    fn expr(&mut self) -> Parsed {
        self.binary(&[('+', BinOp::Add), ('-', BinOp::Sub)], Self::term)
    }

    fn term(&mut self) -> Parsed {
        self.binary(&[('*', BinOp::Mul), ('/', BinOp::Div)], Self::unary)
    }

    fn unary(&mut self) -> Parsed {
        let at = self.offset();
        if self.is_sym('-') || self.is_sym('+') {
            let neg = self.is_sym('-');
            self.pos += 1;
            let (a, d) = self.nested(Self::unary)?;
            return if neg {
                self.node(at, AstKind::Neg(Box::new(a)), d + 1)
            } else {
                Ok((a, d))
            };
        }
        self.power()
    }

    fn power(&mut self) -> Parsed {
        let (base, d) = self.postfix()?;
        if !self.is_sym('^') {
            return Ok((base, d));
        }
        let at = self.offset();
        self.pos += 1;
        let (exp, de) = self.nested(Self::unary)?;
        self.node(
            at,
            AstKind::Bin(BinOp::Pow, Box::new(base), Box::new(exp)),
            d.max(de) + 1,
        )
    }

    fn postfix(&mut self) -> Parsed {
        let (mut a, mut d) = self.atom()?;
        while self.is_sym('\'') {
            let at = self.offset();
            self.pos += 1;
            (a, d) = self.node(at, AstKind::Transpose(Box::new(a)), d + 1)?;
        }
        Ok((a, d))
    }

    fn atom(&mut self) -> Parsed {
        let at = self.offset();
        let Some(tok) = self.peek().cloned() else {
            return Err(Fail::new(
                at,
                "the expression ends where a value is expected",
            ));
        };
        self.pos += 1;
        match tok {
            Tok::Num(x, s) => self.node(at, AstKind::Num(x, s), 1),
            Tok::Str(s) => self.node(at, AstKind::Str(s), 1),
            Tok::Name(name) => self.named(at, name),
            Tok::Sym('(') => {
                let (a, d) = self.nested(Self::expr)?;
                self.expect(')', "to close the parenthesis")?;
                Ok((a, d))
            }
            Tok::Sym('[') => self.nested(|p| p.matrix(at)),
            t => Err(Fail::new(at, format!("unexpected {}", describe(&t)))),
        }
    }

    /// `name`, `name@state`, `name(args)`, `name@state(args)`.
    fn named(&mut self, at: usize, name: String) -> Parsed {
        let mut state = None;
        if self.is_sym('@') {
            self.pos += 1;
            match self.peek().cloned() {
                Some(Tok::Name(s)) => {
                    self.pos += 1;
                    state = Some(s);
                }
                _ => return Err(Fail::new(self.offset(), "expected a state name after `@`")),
            }
        }
        if !self.is_sym('(') {
            return self.node(at, AstKind::Name(name, state), 1);
        }
        self.pos += 1;
        let (args, d) = self.nested(|p| p.list(')', "to close the argument list"))?;
        self.node(at, AstKind::Call(name, state, args), d + 1)
    }

    /// One argument of `name(…)`: an expression, `:` or `i1:i2` (index ranges).
    fn argument(&mut self) -> Parsed {
        let at = self.offset();
        if self.is_sym(':') {
            self.pos += 1;
            return self.node(at, AstKind::Slice(None), 1);
        }
        let (a, d) = self.expr()?;
        if !self.is_sym(':') {
            return Ok((a, d));
        }
        self.pos += 1;
        let (b, db) = self.expr()?;
        let range = Some((Box::new(a), Box::new(b)));
        self.node(at, AstKind::Slice(range), d.max(db) + 1)
    }

    /// `expr (',' expr)*` up to the closing `close`, which it consumes.
    fn list(&mut self, close: char, what: &str) -> Result<(Vec<SyntaxTree>, usize), Fail> {
        let mut out = Vec::new();
        let mut depth = 0;
        loop {
            let (a, d) = if close == ')' {
                self.argument()?
            } else {
                self.expr()?
            };
            depth = depth.max(d);
            out.push(a);
            if self.is_sym(',') {
                self.pos += 1;
                continue;
            }
            self.expect(close, what)?;
            return Ok((out, depth));
        }
    }

    fn matrix(&mut self, at: usize) -> Parsed {
        if self.is_sym(']') {
            return Err(Fail::new(at, "an empty matrix `[]` has no value"));
        }
        let mut rows = Vec::new();
        let mut depth = 0;
        loop {
            let mut row = Vec::new();
            loop {
                let (a, d) = self.expr()?;
                depth = depth.max(d);
                row.push(a);
                if !self.is_sym(',') {
                    break;
                }
                self.pos += 1;
            }
            rows.push(row);
            if self.is_sym(';') {
                self.pos += 1;
                continue;
            }
            self.expect(
                ']',
                "to close the matrix (entries are separated by `,`, rows by `;`)",
            )?;
            return self.node(at, AstKind::Matrix(rows), depth + 1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn show(a: &SyntaxTree) -> String {
        match &a.kind {
            AstKind::Num(_, s) => s.clone(),
            AstKind::Str(s) => format!("'{s}'"),
            AstKind::Name(n, None) => n.clone(),
            AstKind::Name(n, Some(s)) => format!("{n}@{s}"),
            AstKind::Call(n, _, args) => {
                format!(
                    "{n}({})",
                    args.iter().map(show).collect::<Vec<_>>().join(", ")
                )
            }
            AstKind::Neg(x) => format!("(-{})", show(x)),
            AstKind::Transpose(x) => format!("{}'", show(x)),
            AstKind::Bin(op, l, r) => format!("({} {} {})", show(l), op.symbol(), show(r)),
            AstKind::Matrix(rows) => format!(
                "[{}]",
                rows.iter()
                    .map(|r| r.iter().map(show).collect::<Vec<_>>().join(", "))
                    .collect::<Vec<_>>()
                    .join("; ")
            ),
            AstKind::Slice(None) => ":".into(),
            AstKind::Slice(Some((a, b))) => format!("{}:{}", show(a), show(b)),
        }
    }

    #[test]
    fn index_ranges_parse_only_as_arguments() {
        assert_eq!(p("A(:, 2)"), "A(:, 2)");
        assert_eq!(p("A(1:2, j)"), "A(1:2, j)");
        assert_eq!(p("v(2:n + 1)'"), "v(2:(n + 1))'");
        assert!(parse("[1:2]").is_err());
        assert!(parse("1:2").is_err());
    }

    fn p(s: &str) -> String {
        show(&parse(s).unwrap())
    }

    #[test]
    fn precedence_transpose_and_strings() {
        assert_eq!(p("a + b*c^2"), "(a + (b * (c ^ 2)))");
        assert_eq!(p("-x^2"), "(-(x ^ 2))");
        assert_eq!(p("2^-1"), "(2 ^ (-1))");
        assert_eq!(p("J*inv(M)*J'"), "((J * inv(M)) * J')");
        assert_eq!(p("(A*B)''"), "(A * B)''");
        assert_eq!(p("norm(A, 'fro')"), "norm(A, 'fro')");
        assert_eq!(p("[A, b; c', d]"), "[A, b; c', d]");
        assert_eq!(p("tau@t0 + 1.5e-3"), "(tau@t0 + 1.5e-3)");
        assert_eq!(p("x@s(2)"), "x(2)");
        assert_eq!(p("a - b - c"), "((a - b) - c)");
        assert_eq!(p(".5*q'"), "(.5 * q')");
    }

    #[test]
    fn positions_point_at_operators() {
        let a = parse("J*M").unwrap();
        assert_eq!(a.pos, 1);
        let e = parse("inv(A").unwrap_err();
        assert_eq!(e.pos, 5);
        assert!(e.message.contains("expected `)`"), "{}", e.message);
        let e = parse("a + # b").unwrap_err();
        assert_eq!((e.pos, e.message.as_str()), (4, "unexpected character `#`"));
        assert!(parse("[1, 2; 3")
            .unwrap_err()
            .message
            .contains("close the matrix"));
        assert!(parse("'abc").unwrap_err().message.contains("unterminated"));
        assert!(parse("a b").unwrap_err().message.contains("the name `b`"));
        assert!(parse("").is_err());
        assert!(parse("[]").is_err());
    }

    #[test]
    fn limits_refuse_deep_and_long_texts() {
        let chain = vec!["1"; MAX_DEPTH].join(" + ");
        assert!(parse(&chain).is_ok());
        let chain = vec!["1"; MAX_DEPTH + 2].join(" + ");
        assert!(parse(&chain).unwrap_err().message.contains("more than 256"));
        let nest = format!(
            "{}1{}",
            "(".repeat(MAX_NESTING + 5),
            ")".repeat(MAX_NESTING + 5)
        );
        assert!(parse(&nest).unwrap_err().message.contains("nest more than"));
        let negs = format!("{}1", "-".repeat(MAX_NESTING + 5));
        assert!(parse(&negs).is_err());
        let long = "1+".repeat(MAX_CHARS / 2 + 1) + "1";
        assert!(parse(&long).unwrap_err().message.contains("limit of 10000"));
    }
}
