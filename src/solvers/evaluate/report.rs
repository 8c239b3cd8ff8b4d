//! Outcomes → report values (`define.<name>`, or `define.<state>.<name>` with named
//! states): exact values through the symbolic core's printers (course text, infix,
//! LaTeX), numeric values as scalars, vectors and matrices.

use nalgebra::DMatrix;

use crate::define::{DefValue, Evaluation, ExactMatrix};
use crate::report::{Expression, Section, Value};

fn empty(rows: usize, cols: usize) -> Value {
    Value::Text(format!(
        "the empty {rows}×{cols} matrix (e.g. a trivial null space {{0}})"
    ))
}

/// An exact matrix as a report value: an expression, a column of expressions, or rows.
pub fn exact_value(x: &ExactMatrix) -> Value {
    if x.rows * x.cols == 0 {
        return empty(x.rows, x.cols);
    }
    if x.rows * x.cols == 1 {
        return Value::Expr(Expression::of_ratfun(&x.entries[0]));
    }
    if x.cols == 1 {
        return Value::ExprVector(x.entries.iter().map(Expression::of_ratfun).collect());
    }
    Value::ExprMatrix(
        x.to_rows()
            .iter()
            .map(|r| r.iter().map(Expression::of_ratfun).collect())
            .collect(),
    )
}

/// Numbers as a report value: a scalar, a vector (a column), or a matrix.
pub fn numeric_value(m: &DMatrix<f64>) -> Value {
    let (r, c) = m.shape();
    if r * c == 0 {
        return empty(r, c);
    }
    if r * c == 1 {
        return Value::Scalar(m[(0, 0)]);
    }
    if c == 1 {
        return Value::Vector(m.iter().copied().collect());
    }
    Value::from(m)
}

/// The numbers of an outcome as a report value: a count (`rank`) as an integer.
pub fn numbers(o: &Evaluation, m: &DMatrix<f64>) -> Value {
    match m.as_slice() {
        [x] if o.count && x.fract() == 0.0 => Value::Int(*x as i64),
        _ => numeric_value(m),
    }
}

/// The report value of an outcome: exact when it is exact, else its numbers.
pub fn value(o: &Evaluation) -> Value {
    match &o.value {
        DefValue::Exact { value, .. } => exact_value(value),
        DefValue::Numeric(m) => numbers(o, m),
    }
}

/// The item key: `name`, or `state.name` with named states.
pub fn item_key(o: &Evaluation) -> String {
    match &o.state {
        Some(s) => format!("{s}.{}", o.name),
        None => o.name.clone(),
    }
}

/// The `define` section: one item per outcome; notes say which values are numeric and
/// why, and the methods of certified bounds.
pub fn section(outcomes: &[Evaluation]) -> Section {
    let mut s = Section::new("define", "Definitions");
    for o in outcomes {
        let key = item_key(o);
        s.push(&key, &key, value(o));
        if let Some(why) = &o.numeric_reason {
            s.notes.push(format!("{key}: numeric ({why})"));
        }
        for m in &o.methods {
            s.notes.push(format!("{key}: {m}"));
        }
    }
    s
}
