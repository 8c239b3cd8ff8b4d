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
        // Not `#[serde(untagged)]`: its buffering drops the spans that `Num` needs.
        let s = Spanned::<Shape>::deserialize(d)?;
        let span = s.span();
        let num = |raw| Num {
            raw,
            span: span.clone(),
        };
        match s.into_inner() {
            Shape::One(raw) => Ok(NumOrVec::One(num(raw))),
            Shape::List(items) => {
                let mut v = Vec::new();
                for it in items {
                    match it {
                        Shape::One(raw) => v.push(num(raw)),
                        Shape::List(_) => {
                            return Err(de::Error::custom("expected a number or a list of numbers"))
                        }
                    }
                }
                Ok(NumOrVec::Many(v, span.clone()))
            }
        }
    }
}

/// A scalar or a (nested) list, read without buffering; entries take the span of the
/// whole value.
enum Shape {
    One(Raw),
    List(Vec<Shape>),
}

impl<'de> Deserialize<'de> for Shape {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Shape;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number, an expression string, or a list of them")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Shape, E> {
                Ok(Shape::One(Raw::Number(v as f64)))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Shape, E> {
                Ok(Shape::One(Raw::Number(v as f64)))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Shape, E> {
                Ok(Shape::One(Raw::Number(v)))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Shape, E> {
                Ok(Shape::One(Raw::Text(v.to_string())))
            }
            fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<Shape, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<Shape>()? {
                    v.push(x);
                }
                Ok(Shape::List(v))
            }
        }
        d.deserialize_any(V)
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
        let s = Spanned::<Shape>::deserialize(d)?;
        let span = s.span();
        let num = |raw| Num {
            raw,
            span: span.clone(),
        };
        let bad = || de::Error::custom("expected a number, a list of numbers, or a list of rows");
        match s.into_inner() {
            Shape::One(raw) => Ok(MatOrDiag::Scalar(num(raw))),
            Shape::List(items) if items.iter().all(|x| matches!(x, Shape::One(_))) => {
                let v = items
                    .into_iter()
                    .map(|x| match x {
                        Shape::One(raw) => num(raw),
                        Shape::List(_) => unreachable!("checked above"),
                    })
                    .collect();
                Ok(MatOrDiag::Diagonal(v, span.clone()))
            }
            Shape::List(rows) => {
                let mut m = Vec::new();
                for r in rows {
                    let Shape::List(r) = r else { return Err(bad()) };
                    let mut row = Vec::new();
                    for x in r {
                        let Shape::One(raw) = x else {
                            return Err(bad());
                        };
                        row.push(num(raw));
                    }
                    m.push(row);
                }
                Ok(MatOrDiag::Full(m, span.clone()))
            }
        }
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
