//! Errors of the `[define]` language: every one names the definition, the byte position
//! in its string and the shapes involved.

use std::fmt;

/// A matrix shape `rows × cols` as the static pass knows it: a dimension is `None` when
/// only evaluation can tell it (the columns of `null(A)`, the columns of `eig(A)`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dims {
    pub rows: Option<usize>,
    pub cols: Option<usize>,
}

impl Dims {
    /// A known `rows × cols`.
    pub fn new(rows: usize, cols: usize) -> Self {
        Dims {
            rows: Some(rows),
            cols: Some(cols),
        }
    }

    /// Nothing known.
    pub fn unknown() -> Self {
        Dims {
            rows: None,
            cols: None,
        }
    }

    /// 1×1.
    pub fn scalar() -> Self {
        Dims::new(1, 1)
    }

    /// Known to be 1×1.
    pub fn is_scalar(&self) -> bool {
        self.rows == Some(1) && self.cols == Some(1)
    }

    /// Known to be a column or a row (or a scalar).
    pub fn is_vector(&self) -> bool {
        self.rows == Some(1) || self.cols == Some(1)
    }

    /// Both dimensions known.
    pub fn known(&self) -> Option<(usize, usize)> {
        Some((self.rows?, self.cols?))
    }
}

impl fmt::Display for Dims {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let d = |x: Option<usize>| x.map_or("?".to_string(), |n| n.to_string());
        write!(f, "{}×{}", d(self.rows), d(self.cols))
    }
}

/// A failure inside one definition, before the definition is named: the byte offset of
/// the operation, what went wrong and the shapes involved.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Fail {
    pub pos: usize,
    pub message: String,
    pub shapes: Vec<Dims>,
    pub kind: FailKind,
}

/// What the evaluator does with a [`Fail`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum FailKind {
    /// Bad input or a run-time failure (singular, non-finite): reported.
    Error,
    /// An operation without an exact rule: the definition is evaluated numerically.
    NotExact,
    /// A value the state does not give (a symbol without a number): the numeric value
    /// of an exact definition is then absent.
    Missing,
}

impl Fail {
    pub fn new(pos: usize, message: impl Into<String>) -> Self {
        Fail {
            pos,
            message: message.into(),
            shapes: Vec::new(),
            kind: FailKind::Error,
        }
    }

    /// An error with the shapes it involves.
    pub fn shapes(pos: usize, message: impl Into<String>, shapes: &[Dims]) -> Self {
        Fail {
            shapes: shapes.to_vec(),
            ..Fail::new(pos, message)
        }
    }

    /// No exact rule: fall back to numbers.
    pub fn not_exact(pos: usize, message: impl Into<String>) -> Self {
        Fail {
            kind: FailKind::NotExact,
            ..Fail::new(pos, message)
        }
    }

    /// A value missing from the state.
    pub fn missing(pos: usize, message: impl Into<String>) -> Self {
        Fail {
            kind: FailKind::Missing,
            ..Fail::new(pos, message)
        }
    }
}

/// A bad or unsolvable definition: names the definition, the position in its string,
/// the state (when several are evaluated) and the shapes involved.
#[derive(Clone, Debug, PartialEq)]
pub struct DefineError {
    /// The definition's key as written (`tau`, `tau@t0`).
    pub definition: String,
    /// The state being evaluated, when the table has named states.
    pub state: Option<String>,
    /// Byte offset in the definition's string (0-based).
    pub position: usize,
    /// The definition's string.
    pub text: String,
    pub message: String,
    /// The shapes of the operands involved, in the order the message names them.
    pub shapes: Vec<Dims>,
}

impl DefineError {
    pub(crate) fn from_fail(definition: &str, text: &str, state: Option<&str>, f: Fail) -> Self {
        DefineError {
            definition: definition.to_string(),
            state: state.map(str::to_string),
            position: f.pos.min(text.len()),
            text: text.to_string(),
            message: f.message,
            shapes: f.shapes,
        }
    }

    /// The 1-based character column of [`DefineError::position`].
    pub fn column(&self) -> usize {
        let mut p = self.position.min(self.text.len());
        while !self.text.is_char_boundary(p) {
            p -= 1;
        }
        self.text[..p].chars().count() + 1
    }
}

/// Texts longer than this are shortened in messages.
const MAX_ECHO: usize = 60;

/// The text, or its first [`MAX_ECHO`] characters and its length.
pub(crate) fn echo(text: &str) -> String {
    let n = text.chars().count();
    if n <= MAX_ECHO {
        return text.to_string();
    }
    let head: String = text.chars().take(MAX_ECHO).collect();
    format!("{head}… ({n} characters)")
}

impl fmt::Display for DefineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "define.{}", self.definition)?;
        if let Some(s) = &self.state {
            write!(f, " (at state `{s}`)")?;
        }
        write!(
            f,
            ": {} (at character {} of `{}`)",
            self.message,
            self.column(),
            echo(&self.text)
        )
    }
}

impl std::error::Error for DefineError {}
