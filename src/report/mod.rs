//! The `Report`: what a solver found, as plain data (sections of matrices, vectors,
//! scalars, expressions and tables, with parametric factors, units and notes). Solvers
//! build it; the renderers in this module's children print it; `check` compares it with
//! expected values. Nothing here computes robotics.

pub mod checks;
pub mod factor;
pub mod files;
pub mod finite;
pub mod format;
pub mod html;
pub mod json;
pub mod latex;
pub mod markdown;
pub mod mathml;
pub mod notation;
pub mod plot;
pub mod table;

pub use crate::symbolic::print::NotationSet;
pub use factor::Factor;
use schemars::JsonSchema;
use serde::Serialize;
use std::sync::atomic::{AtomicU8, Ordering};

/// A solver's whole answer for one problem file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Report {
    pub title: String,
    pub solver: String,
    /// The problem file.
    pub file: String,
    /// Free symbols the results are parametric in (e.g. `l`, `m`).
    pub symbols: Vec<String>,
    pub sections: Vec<Section>,
    /// Notes on assumptions and method, printed at the end.
    pub notes: Vec<String>,
    /// Time profiles for `--plot` (SVG) and `--csv`.
    pub series: Vec<Series>,
}

/// One plot: several lines over a common abscissa (usually time).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// File-name suffix: the plot is written as `<problem>_<id>.svg`.
    pub id: String,
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x: Vec<f64>,
    pub lines: Vec<Line>,
    /// Horizontal reference lines (bounds such as ±τ_max), drawn dashed.
    pub bounds: Vec<f64>,
}

/// One line of a [`Series`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Line {
    pub label: String,
    pub y: Vec<f64>,
}

/// A group of results, in the order of the official solution's steps.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Section {
    /// Stable identifier, the first part of every item path (`kinematics`, ...).
    pub id: String,
    pub title: String,
    pub items: Vec<Item>,
    pub tables: Vec<Table>,
    pub notes: Vec<String>,
}

/// One named result.
#[derive(Debug, Clone, PartialEq)]
pub struct Item {
    /// Key inside the section (`J`, `tau`); the item's path is `section.key`.
    pub key: String,
    /// How the course writes it (`J(q̄)`, `τ_A`).
    pub label: String,
    pub value: Value,
    /// Parametric factor multiplying the numbers (e.g. m·l²).
    pub factor: Factor,
    /// Unit of the numbers after the factor is applied, e.g. `N·m`.
    pub unit: Option<String>,
    /// The number of terms of each entry of an expression vector or matrix as printed
    /// (the size of a dynamic model), where the solver reports it.
    pub terms: Option<TermCounts>,
}

/// The number of terms of each printed entry, in the shape of the item's value.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum TermCounts {
    Vector(Vec<usize>),
    Matrix(Vec<Vec<usize>>),
}

/// An exact expression, printed three ways by the symbolic core.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
#[schemars(deny_unknown_fields)]
pub struct Expression {
    /// Course notation: `a1 + 2 m4 dc4 c24`.
    pub text: String,
    /// Plain infix that SymPy's `parse_expr` reads back: `a1 + 2*m4*dc4*cos(q2 + q4)`.
    pub infix: String,
    pub latex: String,
}

impl Expression {
    /// A polynomial expression of the symbolic core in the three notations (in the
    /// process's trig form, [`crate::symbolic::trig_form`]).
    pub fn of_expr(e: &crate::symbolic::Expr) -> Self {
        Expression::of_expr_counted(e).0
    }

    /// [`Expression::of_expr`] and the number of terms printed.
    pub fn of_expr_counted(e: &crate::symbolic::Expr) -> (Self, usize) {
        let n = crate::symbolic::to_notations(e);
        let terms = n.terms;
        (
            Expression {
                text: n.text,
                infix: n.infix,
                latex: n.latex,
            },
            terms,
        )
    }

    /// A rational function in the three notations (a polynomial prints as one).
    pub fn of_ratfun(r: &crate::symbolic::RatFun) -> Self {
        match r.as_expr() {
            Some(e) => Expression::of_expr(e),
            None => {
                let n = r.notations();
                Expression {
                    text: n.text,
                    infix: n.infix,
                    latex: n.latex,
                }
            }
        }
    }
}

/// The notations of the expressions this run prints, for the whole process ([`printed`]).
static PRINTED: AtomicU8 = AtomicU8::new(0b111);

/// Sets the notations the run prints (`--format table` the text, `latex` the LaTeX,
/// JSON and HTML all three; `--check` adds the infix it compares and the text its
/// table shows), once before any solving. A report builder may then leave the other
/// notations of its large expressions empty (the dynamic model's printer does); every
/// notation is built unless set.
pub fn set_printed(set: NotationSet) {
    let bits = u8::from(set.text) | u8::from(set.infix) << 1 | u8::from(set.latex) << 2;
    PRINTED.store(bits, Ordering::Relaxed);
}

/// The notations the run prints ([`set_printed`]; all three unless set).
pub fn printed() -> NotationSet {
    let bits = PRINTED.load(Ordering::Relaxed);
    NotationSet {
        text: bits & 1 != 0,
        infix: bits & 2 != 0,
        latex: bits & 4 != 0,
    }
}

/// The value of an item.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Scalar(f64),
    Vector(Vec<f64>),
    /// Row-major.
    Matrix(Vec<Vec<f64>>),
    Int(i64),
    Bool(bool),
    Text(String),
    Expr(Expression),
    ExprVector(Vec<Expression>),
    ExprMatrix(Vec<Vec<Expression>>),
}

impl Value {
    /// The value's kind as JSON and `--check` name it.
    pub fn kind(&self) -> &'static str {
        match self {
            Value::Scalar(_) => "scalar",
            Value::Vector(_) => "vector",
            Value::Matrix(_) => "matrix",
            Value::Int(_) => "integer",
            Value::Bool(_) => "boolean",
            Value::Text(_) => "text",
            Value::Expr(_) => "expression",
            Value::ExprVector(_) => "expression_vector",
            Value::ExprMatrix(_) => "expression_matrix",
        }
    }

    /// All numbers of a numeric value, flattened row-major (empty otherwise).
    pub fn numbers(&self) -> Vec<f64> {
        match self {
            Value::Scalar(x) => vec![*x],
            Value::Vector(v) => v.clone(),
            Value::Matrix(m) => m.iter().flatten().copied().collect(),
            Value::Int(i) => vec![*i as f64],
            _ => Vec::new(),
        }
    }

    /// [`Value::numbers`] without a copy where the value holds them flat (a scalar, a
    /// vector); a matrix's rows are joined into a new vector.
    pub fn flat_numbers(&self) -> std::borrow::Cow<'_, [f64]> {
        use std::borrow::Cow;
        match self {
            Value::Scalar(x) => Cow::Borrowed(std::slice::from_ref(x)),
            Value::Vector(v) => Cow::Borrowed(v),
            Value::Matrix(m) => Cow::Owned(m.iter().flatten().copied().collect()),
            Value::Int(i) => Cow::Owned(vec![*i as f64]),
            _ => Cow::Borrowed(&[]),
        }
    }

    /// [`Value::flat_numbers`] with a matrix's rows (or an integer) written into `buf`,
    /// which a caller reading many values reuses, rather than into a new vector.
    pub fn flat_numbers_in<'a>(&'a self, buf: &'a mut Vec<f64>) -> &'a [f64] {
        match self {
            Value::Scalar(x) => std::slice::from_ref(x),
            Value::Vector(v) => v,
            Value::Matrix(m) => {
                buf.clear();
                buf.extend(m.iter().flatten().copied());
                buf
            }
            Value::Int(i) => {
                buf.clear();
                buf.push(*i as f64);
                buf
            }
            _ => &[],
        }
    }

    /// Rebuilds a numeric value of the same shape from flattened numbers.
    pub fn with_numbers(&self, xs: &[f64]) -> Value {
        match self {
            Value::Scalar(_) => Value::Scalar(xs[0]),
            Value::Vector(_) => Value::Vector(xs.to_vec()),
            Value::Matrix(m) => {
                let cols = m.first().map_or(0, Vec::len);
                Value::Matrix(xs.chunks(cols.max(1)).map(<[f64]>::to_vec).collect())
            }
            other => other.clone(),
        }
    }

    /// Whether the value carries floating-point numbers (and so may take a factor).
    pub fn is_numeric(&self) -> bool {
        matches!(self, Value::Scalar(_) | Value::Vector(_) | Value::Matrix(_))
    }
}

impl From<&nalgebra::DMatrix<f64>> for Value {
    /// A matrix value, row-major.
    fn from(m: &nalgebra::DMatrix<f64>) -> Value {
        Value::Matrix(
            (0..m.nrows())
                .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
                .collect(),
        )
    }
}

impl From<&nalgebra::DVector<f64>> for Value {
    fn from(v: &nalgebra::DVector<f64>) -> Value {
        Value::Vector(v.iter().copied().collect())
    }
}

/// A table of rows (comparisons, time series, iterations).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    pub id: String,
    pub title: String,
    pub columns: Vec<String>,
    pub rows: Vec<Vec<Cell>>,
}

/// A table cell: a number (JSON number) or a text (JSON string).
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum Cell {
    Num(f64),
    Text(String),
}

impl Report {
    /// Finds an item by its path `section.key`.
    pub fn item(&self, path: &str) -> Option<&Item> {
        let (sec, key) = path.split_once('.')?;
        self.sections
            .iter()
            .find(|s| s.id == sec)?
            .items
            .iter()
            .find(|i| i.key == key)
    }

    /// Every item with its path.
    pub fn items(&self) -> impl Iterator<Item = (String, &Item)> {
        self.sections.iter().flat_map(|s| {
            s.items
                .iter()
                .map(move |i| ([s.id.as_str(), ".", i.key.as_str()].concat(), i))
        })
    }
}

impl Section {
    pub fn new(id: &str, title: &str) -> Self {
        Section {
            id: id.into(),
            title: title.into(),
            ..Default::default()
        }
    }

    /// A section whose stage ended before its result (over its work allowance): one
    /// text item `error` = "not computed: `why`"; an `[expect]` of the section fails
    /// with that message.
    pub fn not_computed(id: &str, title: &str, why: &str) -> Self {
        let mut s = Section::new(id, title);
        s.push(
            "error",
            "status",
            Value::Text(format!("not computed: {why}")),
        );
        s
    }

    /// The message of a section made by [`Section::not_computed`].
    pub fn not_computed_message(&self) -> Option<&str> {
        match self.items.as_slice() {
            [Item {
                key,
                value: Value::Text(t),
                ..
            }] if key == "error" && t.starts_with("not computed: ") => Some(t),
            _ => None,
        }
    }

    /// Adds an item without factor or unit.
    pub fn push(&mut self, key: &str, label: &str, value: Value) -> &mut Item {
        self.items.push(Item {
            key: key.into(),
            label: label.into(),
            value,
            factor: Factor::one(),
            unit: None,
            terms: None,
        });
        self.items.last_mut().expect("just pushed")
    }
}

impl Item {
    pub fn unit(&mut self, u: &str) -> &mut Self {
        self.unit = Some(u.into());
        self
    }

    /// Records the number of terms of each printed entry.
    pub fn terms(&mut self, t: TermCounts) -> &mut Self {
        self.terms = Some(t);
        self
    }
}

/// Options shared by every renderer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RenderOptions {
    /// Digits after the decimal point in tables and text.
    pub digits: usize,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions { digits: 4 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// xorshift64: reproducible pseudo-random numbers for the tests.
    fn next(state: &std::cell::Cell<u64>) -> u64 {
        let mut x = state.get();
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        state.set(x);
        x
    }

    #[test]
    fn flat_numbers_are_the_numbers_of_every_kind_of_value() {
        let s = std::cell::Cell::new(0x9e37_79b9_7f4a_7c15u64);
        for _ in 0..200 {
            let x = || f64::from_bits(next(&s)); // any bits: NaN, inf, -0.0, ...
            let (r, c) = (1 + (next(&s) % 4) as usize, (next(&s) % 4) as usize);
            let values = [
                Value::Scalar(x()),
                Value::Vector((0..c).map(|_| x()).collect()),
                Value::Matrix((0..r).map(|_| (0..c).map(|_| x()).collect()).collect()),
                Value::Int(next(&s) as i64),
                Value::Bool(true),
                Value::Text("x".into()),
            ];
            for v in &values {
                let old: Vec<u64> = v.numbers().iter().map(|x| x.to_bits()).collect();
                let new: Vec<u64> = v.flat_numbers().iter().map(|x| x.to_bits()).collect();
                assert_eq!(old, new, "{v:?}");
                let mut buf = vec![x(); (next(&s) % 5) as usize]; // stale contents
                let into: Vec<u64> = v
                    .flat_numbers_in(&mut buf)
                    .iter()
                    .map(|x| x.to_bits())
                    .collect();
                assert_eq!(old, into, "{v:?}");
            }
        }
    }

    #[test]
    fn item_paths_are_section_dot_key() {
        let mut r = Report::default();
        let mut a = Section::new("kinematics", "K");
        a.push("J", "J", Value::Scalar(1.0));
        a.push("J_pinv", "J#", Value::Scalar(2.0));
        let mut b = Section::new("torque", "T");
        b.push("tau", "τ", Value::Scalar(3.0));
        r.sections = vec![a, b];
        let paths: Vec<String> = r.items().map(|(p, _)| p).collect();
        assert_eq!(paths, ["kinematics.J", "kinematics.J_pinv", "torque.tau"]);
    }
}
