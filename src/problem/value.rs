//! Values as written in a problem file: a number or an expression string, with its
//! position in the file so that every later error can point at it.

use crate::symbolic::grammar::{self, Ast};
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
            Raw::Text(s) => {
                grammar::parse(s).map_err(|e| format!("cannot read `{}`: {e}", echo(s)))
            }
        }
    }

    /// The value as messages quote it inside backticks: the expression text (shortened
    /// by [`echo`]) or the number.
    pub fn echo(&self) -> String {
        match &self.raw {
            Raw::Number(v) => grammar::short(*v),
            Raw::Text(s) => echo(s),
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

pub use crate::symbolic::grammar::{echo, MAX_ECHO};

/// As messages quote the value (long expressions shortened by [`echo`]).
impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.raw {
            Raw::Number(v) => write!(f, "{v}"),
            Raw::Text(s) => write!(f, "\"{}\"", echo(s)),
        }
    }
}

/// A float literal of the file, refused when TOML's `nan` or `inf`: no computation may
/// start from a non-finite number.
fn finite<E: de::Error>(v: f64) -> Result<Raw, E> {
    if v.is_finite() {
        Ok(Raw::Number(v))
    } else {
        Err(E::custom(format!(
            "`{v}` is not a finite number: give a number (TOML's nan and inf are refused)"
        )))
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
        finite(v)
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

/// A list with its position: `[0, "pi/2", 1]`. A scalar where a list is expected is a
/// list of one entry (`peak_torque = 200.0` for a one-joint robot reads as `[200.0]`), so
/// a one-joint problem is written like any other; a length check then names the key.
#[derive(Debug, Clone, PartialEq)]
pub struct NumVec {
    items: Vec<Num>,
    span: Range<usize>,
}

impl NumVec {
    /// A list at `span` (a list written in code has the span `0..0`).
    pub fn new(items: Vec<Num>, span: Range<usize>) -> Self {
        NumVec { items, span }
    }
    /// The entries.
    pub fn get_ref(&self) -> &Vec<Num> {
        &self.items
    }
    /// The entries, mutably.
    pub fn get_mut(&mut self) -> &mut Vec<Num> {
        &mut self.items
    }
    /// The entries, by value.
    pub fn into_inner(self) -> Vec<Num> {
        self.items
    }
    /// Byte range of the list (or of the scalar) in the file.
    pub fn span(&self) -> Range<usize> {
        self.span.clone()
    }
}

impl<'de> Deserialize<'de> for NumVec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = Spanned::<Elem>::deserialize(d)?;
        let span = s.span();
        let items = match s.into_inner() {
            Elem::One(raw) => vec![Num {
                raw,
                span: span.clone(),
            }],
            Elem::Row(v) => v,
        };
        Ok(NumVec { items, span })
    }
}
/// A matrix as a list of rows, with its position.
pub type NumMat = Spanned<Vec<Vec<Num>>>;
/// A string with its position (solver names, kinds).
pub type Name = Spanned<String>;

/// A list of names with its position: `["x", "y"]`; a single name is a list of one
/// (`known = "a1"`).
#[derive(Debug, Clone, PartialEq)]
pub struct NameList {
    items: Vec<Name>,
    span: Range<usize>,
}

impl NameList {
    /// The names.
    pub fn get_ref(&self) -> &Vec<Name> {
        &self.items
    }
    /// Byte range of the list (or of the single name) in the file.
    pub fn span(&self) -> Range<usize> {
        self.span.clone()
    }
}

/// A name or a list of names, before positions are attached.
enum Names {
    One(String),
    Many(Vec<Name>),
}

struct NamesVisitor;

impl<'de> Visitor<'de> for NamesVisitor {
    type Value = Names;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a name or a list of names")
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Names, E> {
        Ok(Names::One(v.to_string()))
    }
    fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<Names, A::Error> {
        let mut out = Vec::new();
        while let Some(n) = seq.next_element::<Name>()? {
            out.push(n);
        }
        Ok(Names::Many(out))
    }
}

impl<'de> Deserialize<'de> for Names {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(NamesVisitor)
    }
}

impl<'de> Deserialize<'de> for NameList {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = Spanned::<Names>::deserialize(d)?;
        let span = s.span();
        let items = match s.into_inner() {
            Names::One(n) => vec![Spanned::new(span.clone(), n)],
            Names::Many(v) => v,
        };
        Ok(NameList { items, span })
    }
}

/// A scalar or a list, for keys that take either (a 2-vector COM or a distance).
#[derive(Debug, Clone, PartialEq)]
pub enum NumOrVec {
    One(Num),
    Many(Vec<Num>, Range<usize>),
}

/// One element of a list: a scalar or a row (a nested list).
enum Elem {
    One(Raw),
    Row(Vec<Num>),
}

struct ElemVisitor;

impl<'de> Visitor<'de> for ElemVisitor {
    type Value = Elem;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number, an expression string, or a list of them")
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Elem, E> {
        Ok(Elem::One(Raw::Number(v as f64)))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Elem, E> {
        Ok(Elem::One(Raw::Number(v as f64)))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Elem, E> {
        finite(v).map(Elem::One)
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Elem, E> {
        Ok(Elem::One(Raw::Text(v.to_string())))
    }
    fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<Elem, A::Error> {
        let mut out = Vec::new();
        while let Some(n) = seq.next_element::<Num>()? {
            out.push(n);
        }
        Ok(Elem::Row(out))
    }
}

impl<'de> Deserialize<'de> for Elem {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(ElemVisitor)
    }
}

impl<'de> Deserialize<'de> for NumOrVec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = Spanned::<Elem>::deserialize(d)?;
        let span = s.span();
        Ok(match s.into_inner() {
            Elem::One(raw) => NumOrVec::One(Num { raw, span }),
            Elem::Row(v) => NumOrVec::Many(v, span),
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

/// A matrix given as a full list of rows, or by its diagonal only, or as a scalar
/// (times the identity).
#[derive(Debug, Clone, PartialEq)]
pub enum MatOrDiag {
    Full(Vec<Vec<Num>>, Range<usize>),
    Diagonal(Vec<Num>, Range<usize>),
    Scalar(Num),
}

/// The shapes a matrix key accepts, before positions are attached.
enum Shape {
    Scalar(Raw),
    List(Vec<Elem>),
}

struct ShapeVisitor;

impl<'de> Visitor<'de> for ShapeVisitor {
    type Value = Shape;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a scalar, a list (the diagonal), or a list of rows")
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Shape, E> {
        Ok(Shape::Scalar(Raw::Number(v as f64)))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Shape, E> {
        Ok(Shape::Scalar(Raw::Number(v as f64)))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Shape, E> {
        finite(v).map(Shape::Scalar)
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Shape, E> {
        Ok(Shape::Scalar(Raw::Text(v.to_string())))
    }
    fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<Shape, A::Error> {
        let mut out = Vec::new();
        while let Some(e) = seq.next_element::<Elem>()? {
            out.push(e);
        }
        Ok(Shape::List(out))
    }
}

impl<'de> Deserialize<'de> for Shape {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(ShapeVisitor)
    }
}

impl<'de> Deserialize<'de> for MatOrDiag {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = Spanned::<Shape>::deserialize(d)?;
        let span = s.span();
        Ok(match s.into_inner() {
            Shape::Scalar(raw) => MatOrDiag::Scalar(Num { raw, span }),
            Shape::List(elems) => {
                if elems.iter().all(|e| matches!(e, Elem::One(_))) {
                    let nums = elems
                        .into_iter()
                        .map(|e| match e {
                            Elem::One(raw) => Num {
                                raw,
                                span: span.clone(),
                            },
                            Elem::Row(_) => unreachable!("all scalars"),
                        })
                        .collect();
                    MatOrDiag::Diagonal(nums, span)
                } else if elems.iter().all(|e| matches!(e, Elem::Row(_))) {
                    let rows = elems
                        .into_iter()
                        .map(|e| match e {
                            Elem::Row(r) => r,
                            Elem::One(_) => unreachable!("all rows"),
                        })
                        .collect();
                    MatOrDiag::Full(rows, span)
                } else {
                    return Err(de::Error::custom(
                        "a matrix is a list of numbers (its diagonal) or a list of rows, not a mix",
                    ));
                }
            }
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
    struct T {
        a: MatOrDiag,
        b: MatOrDiag,
        c: MatOrDiag,
        d: NumOrVec,
        e: NumOrVec,
    }

    #[derive(Deserialize)]
    struct L {
        a: NumVec,
        b: NumVec,
        c: NumVec,
    }

    #[test]
    fn a_scalar_is_a_list_of_one() {
        let t: L = toml::from_str("a = 200.0\nb = \"pi\"\nc = [1, \"x\"]\n").unwrap();
        assert_eq!(t.a.get_ref().len(), 1);
        assert_eq!(t.a.get_ref()[0].raw, Raw::Number(200.0));
        assert_eq!(t.a.get_ref()[0].span, t.a.span());
        assert_eq!(t.b.get_ref()[0].raw, Raw::Text("pi".into()));
        assert_eq!(t.c.get_ref().len(), 2);
        assert!(t.c.get_ref()[1].span.start > t.c.span().start);
        assert!(toml::from_str::<L>("a = nan\nb = 1\nc = 1\n").is_err());
        assert!(toml::from_str::<L>("a = [1, inf]\nb = 1\nc = 1\n").is_err());
    }

    #[derive(Deserialize)]
    struct N {
        a: NameList,
        b: NameList,
    }

    #[test]
    fn a_name_is_a_list_of_one() {
        let t: N = toml::from_str("a = \"a1\"\nb = [\"x\", \"y\"]\n").unwrap();
        assert_eq!(t.a.get_ref().len(), 1);
        assert_eq!(t.a.get_ref()[0].get_ref(), "a1");
        assert_eq!(t.a.get_ref()[0].span(), t.a.span());
        assert_eq!(t.b.get_ref()[1].get_ref(), "y");
    }

    #[test]
    fn long_texts_are_echoed_shortened() {
        assert_eq!(echo("m*l^2"), "m*l^2");
        let long = "x+".repeat(100);
        let e = echo(&long);
        assert!(
            e.starts_with(&long[..MAX_ECHO]) && e.ends_with("… (200 characters)"),
            "{e}"
        );
    }

    #[test]
    fn shapes_keep_positions() {
        let t: T = toml::from_str(
            "a = [[1, \"x\"], [3, 4]]\nb = [1, 2, 3]\nc = \"m*l^2\"\nd = [1, 2]\ne = 0.5\n",
        )
        .unwrap();
        match t.a {
            MatOrDiag::Full(r, _) => assert_eq!(r[0][1].raw, Raw::Text("x".into())),
            _ => panic!(),
        }
        assert!(matches!(t.b, MatOrDiag::Diagonal(ref v, _) if v.len() == 3));
        assert!(matches!(t.c, MatOrDiag::Scalar(_)));
        assert!(matches!(t.d, NumOrVec::Many(ref v, _) if v.len() == 2 && v[1].span.start > 0));
        assert!(matches!(t.e, NumOrVec::One(_)));
    }
}
