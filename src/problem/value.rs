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
        let s = Spanned::<AnyShape>::deserialize(d)?;
        let span = s.span();
        match s.into_inner() {
            AnyShape::Scalar(raw) => Ok(NumOrVec::One(Num { raw, span })),
            AnyShape::Seq(items) => Ok(NumOrVec::Many(scalars(items)?, span)),
        }
    }
}

/// A scalar, or a list of scalars or of lists, read with explicit visitors: serde's
/// untagged enums buffer their input and so lose the spans that [`Num`] needs.
enum AnyShape {
    Scalar(Raw),
    Seq(Vec<Spanned<ElemShape>>),
}

/// An element of a list: a scalar or a list of scalars.
enum ElemShape {
    Scalar(Raw),
    List(Vec<Num>),
}

struct AnyVisitor;

impl<'de> Visitor<'de> for AnyVisitor {
    type Value = AnyShape;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number, an expression string, or a list of them")
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<AnyShape, E> {
        RawVisitor.visit_i64(v).map(AnyShape::Scalar)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<AnyShape, E> {
        RawVisitor.visit_u64(v).map(AnyShape::Scalar)
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<AnyShape, E> {
        RawVisitor.visit_f64(v).map(AnyShape::Scalar)
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<AnyShape, E> {
        RawVisitor.visit_str(v).map(AnyShape::Scalar)
    }
    fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<AnyShape, A::Error> {
        let mut out = Vec::new();
        while let Some(e) = seq.next_element::<Spanned<ElemShape>>()? {
            out.push(e);
        }
        Ok(AnyShape::Seq(out))
    }
}

impl<'de> Deserialize<'de> for AnyShape {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(AnyVisitor)
    }
}

struct ElemVisitor;

impl<'de> Visitor<'de> for ElemVisitor {
    type Value = ElemShape;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number, an expression string, or a list of them")
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<ElemShape, E> {
        RawVisitor.visit_i64(v).map(ElemShape::Scalar)
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<ElemShape, E> {
        RawVisitor.visit_u64(v).map(ElemShape::Scalar)
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<ElemShape, E> {
        RawVisitor.visit_f64(v).map(ElemShape::Scalar)
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<ElemShape, E> {
        RawVisitor.visit_str(v).map(ElemShape::Scalar)
    }
    fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<ElemShape, A::Error> {
        let mut out = Vec::new();
        while let Some(e) = seq.next_element::<Num>()? {
            out.push(e);
        }
        Ok(ElemShape::List(out))
    }
}

impl<'de> Deserialize<'de> for ElemShape {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(ElemVisitor)
    }
}

/// The elements of a list that must hold scalars only.
fn scalars<E: de::Error>(items: Vec<Spanned<ElemShape>>) -> Result<Vec<Num>, E> {
    items
        .into_iter()
        .map(|e| {
            let span = e.span();
            match e.into_inner() {
                ElemShape::Scalar(raw) => Ok(Num { raw, span }),
                ElemShape::List(_) => Err(E::custom(
                    "expected a number or an expression, found a list",
                )),
            }
        })
        .collect()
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
        let s = Spanned::<AnyShape>::deserialize(d)?;
        let span = s.span();
        match s.into_inner() {
            AnyShape::Scalar(raw) => Ok(MatOrDiag::Scalar(Num { raw, span })),
            AnyShape::Seq(items)
                if items
                    .iter()
                    .all(|e| matches!(e.get_ref(), ElemShape::List(_)))
                    && !items.is_empty() =>
            {
                let rows = items
                    .into_iter()
                    .map(|e| match e.into_inner() {
                        ElemShape::List(r) => r,
                        ElemShape::Scalar(_) => unreachable!("checked above"),
                    })
                    .collect();
                Ok(MatOrDiag::Full(rows, span))
            }
            AnyShape::Seq(items) => Ok(MatOrDiag::Diagonal(scalars(items)?, span)),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Deserialize)]
    struct Doc {
        a: NumOrVec,
        b: NumOrVec,
        c: MatOrDiag,
        d: MatOrDiag,
        e: MatOrDiag,
    }

    #[test]
    fn lists_keep_their_spans() {
        let text = "a = 2\nb = [1, \"pi/2\"]\nc = 3\nd = [1, 2]\ne = [[1, 0], [0, \"x\"]]\n";
        let doc: Doc = toml::from_str(text).unwrap();
        assert!(matches!(doc.a, NumOrVec::One(_)));
        let NumOrVec::Many(b, _) = &doc.b else {
            panic!("b is a list")
        };
        assert_eq!(&text[b[1].span.clone()], "\"pi/2\"");
        assert!(matches!(doc.c, MatOrDiag::Scalar(_)));
        assert!(matches!(&doc.d, MatOrDiag::Diagonal(v, _) if v.len() == 2));
        assert!(matches!(&doc.e, MatOrDiag::Full(r, _) if r.len() == 2 && r[1].len() == 2));
    }
}
