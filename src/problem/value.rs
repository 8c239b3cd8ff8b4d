//! Values as written in a problem file: a number or an expression string, with its
//! position in the file so that every later error can point at it.

use super::expr::{self, Ast};
use serde::de::{self, Deserializer, Visitor};
use serde::Deserialize;
use std::fmt;
use std::ops::Range;
use toml::Spanned;

/// A scalar of the problem file: `0.5`, `3`, `"pi/4"`, `"m*l^2/12"`.
#[derive(Debug, Clone, PartialEq)]
pub struct Num {
    /// The value as written.
    pub raw: Raw,
    /// Byte range in the file.
    pub span: Range<usize>,
}

/// A number literal or an expression string.
#[derive(Debug, Clone, PartialEq)]
pub enum Raw {
    Number(f64),
    Text(String),
}

impl Num {
    /// Parses the value into an expression tree; `Err` carries the parser's message.
    pub fn ast(&self) -> Result<Ast, String> {
        match &self.raw {
            Raw::Number(v) => Ok(Ast::Num(*v, format_literal(*v))),
            Raw::Text(s) => expr::parse(s).map_err(|e| format!("cannot read `{s}`: {e}")),
        }
    }

    /// A value written directly in code (no position in a file).
    pub fn literal(v: f64) -> Self {
        Num {
            raw: Raw::Number(v),
            span: 0..0,
        }
    }
}

/// Shortest text that reads back to the same f64, so exact consumers see `0.1`, not
/// 0.1000000000000000055….
fn format_literal(v: f64) -> String {
    format!("{v:?}")
}

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.raw {
            Raw::Number(v) => write!(f, "{v}"),
            Raw::Text(s) => write!(f, "\"{s}\""),
        }
    }
}

struct RawVisitor;

impl Visitor<'_> for RawVisitor {
    type Value = Raw;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number or an expression string such as \"pi/4\" or \"m*l^2/12\"")
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Raw, E> {
        Ok(Raw::Number(v as f64))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Raw, E> {
        Ok(Raw::Number(v as f64))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Raw, E> {
        Ok(Raw::Number(v))
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Raw, E> {
        Ok(Raw::Text(v.to_string()))
    }
}

impl<'de> Deserialize<'de> for Raw {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(RawVisitor)
    }
}

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = Spanned::<Raw>::deserialize(d)?;
        Ok(Num {
            span: s.span(),
            raw: s.into_inner(),
        })
    }
}

/// A list with its position: `[0, "pi/2", 1]`.
pub type NumVec = Spanned<Vec<Num>>;
/// A matrix as a list of rows, with its position.
pub type NumMat = Spanned<Vec<Vec<Num>>>;
/// A string with its position (solver names, kinds).
pub type Name = Spanned<String>;

/// A scalar or a list, for keys that take either (a 2-vector COM or a distance).
#[derive(Debug, Clone, PartialEq)]
pub enum NumOrVec {
    One(Num),
    Many(Vec<Num>, Range<usize>),
}

impl<'de> Deserialize<'de> for NumOrVec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        // Untagged enums buffer their input, which loses the inner spans (a `Num`
        // inside would fail to deserialize): entries take the span of the whole value.
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Either {
            One(Raw),
            Many(Vec<Raw>),
        }
        let s = Spanned::<Either>::deserialize(d)?;
        let span = s.span();
        let num = |raw| Num {
            raw,
            span: span.clone(),
        };
        Ok(match s.into_inner() {
            Either::One(raw) => NumOrVec::One(num(raw)),
            Either::Many(v) => NumOrVec::Many(v.into_iter().map(num).collect(), span.clone()),
        })
    }
}

impl NumOrVec {
    pub fn span(&self) -> Range<usize> {
        match self {
            NumOrVec::One(n) => n.span.clone(),
            NumOrVec::Many(_, s) => s.clone(),
        }
    }
}

/// A matrix given as a full list of rows, or by its diagonal only.
#[derive(Debug, Clone, PartialEq)]
pub enum MatOrDiag {
    Full(Vec<Vec<Num>>, Range<usize>),
    Diagonal(Vec<Num>, Range<usize>),
    Scalar(Num),
}

impl<'de> Deserialize<'de> for MatOrDiag {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        // As for `NumOrVec`: entries take the span of the whole value.
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Shape {
            Scalar(Raw),
            Diagonal(Vec<Raw>),
            Full(Vec<Vec<Raw>>),
        }
        let s = Spanned::<Shape>::deserialize(d)?;
        let span = s.span();
        let num = |raw| Num {
            raw,
            span: span.clone(),
        };
        Ok(match s.into_inner() {
            Shape::Scalar(raw) => MatOrDiag::Scalar(num(raw)),
            Shape::Diagonal(v) => {
                MatOrDiag::Diagonal(v.into_iter().map(num).collect(), span.clone())
            }
            Shape::Full(m) => MatOrDiag::Full(
                m.into_iter()
                    .map(|r| r.into_iter().map(num).collect())
                    .collect(),
                span.clone(),
            ),
        })
    }
}

impl MatOrDiag {
    pub fn span(&self) -> Range<usize> {
        match self {
            MatOrDiag::Full(_, s) | MatOrDiag::Diagonal(_, s) => s.clone(),
            MatOrDiag::Scalar(n) => n.span.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Deserialize)]
    struct Doc {
        v: NumOrVec,
        m: MatOrDiag,
        d: MatOrDiag,
    }

    #[test]
    fn lists_and_matrices_of_numbers_deserialize() {
        let doc: Doc = toml::from_str("v = [\"l/2\", 0]\nm = [[1, 2], [3, \"pi\"]]\nd = [1, 2]\n")
            .expect("lists of numbers and expressions are valid");
        assert!(matches!(&doc.v, NumOrVec::Many(xs, _) if xs.len() == 2));
        assert!(
            matches!(&doc.m, MatOrDiag::Full(rows, _) if rows.len() == 2 && rows[1].len() == 2)
        );
        assert!(matches!(&doc.d, MatOrDiag::Diagonal(xs, _) if xs.len() == 2));
    }
}
