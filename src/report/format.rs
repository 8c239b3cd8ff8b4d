//! Number formatting, in exactly one place: precision, negative zero, factors, units.
//! Every text renderer goes through these functions so that outputs stay byte-stable.

use super::{Cell, Factor, Item, Value};

/// Fixed-point with `digits` decimals; `-0.0000` prints as `0.0000`; a magnitude of
/// [`LARGE`] or more prints in scientific notation (`1.2346e20`, not 21 digits of which
/// only 16 mean anything); non-finite values print as `inf`, `-inf`, `NaN` (the report
/// guard keeps them from any output).
pub fn num(x: f64, digits: usize) -> String {
    let mut s = String::new();
    write_num(&mut s, x, digits);
    s
}

/// [`num`], appended to `out`.
fn write_num(out: &mut String, x: f64, digits: usize) {
    use std::fmt::Write as _;
    // Writing to a String cannot fail.
    if !x.is_finite() {
        let _ = write!(out, "{x}");
        return;
    }
    if x.abs() >= LARGE {
        let _ = write!(out, "{:.*e}", digits, x);
        return;
    }
    let start = out.len();
    let _ = write!(out, "{:.*}", digits, x);
    let s = &out[start..];
    if s.starts_with('-') && s[1..].bytes().all(|c| c == b'0' || c == b'.') {
        out.remove(start);
    }
}

/// From this magnitude on, numbers print in scientific notation (f64 holds about 16
/// significant digits).
pub const LARGE: f64 = 1e15;

/// A scalar result: as [`num`], except that a non-zero value too small for `digits`
/// decimals prints in scientific notation with 3 significant digits (`4.37e-12`), so that
/// a tolerance-sized result (a deviation, a residual) does not read as zero.
pub fn scalar(x: f64, digits: usize) -> String {
    if x != 0.0 && x.is_finite() && x.abs() < 0.5 * 10f64.powi(-(digits as i32)) {
        format!("{x:.2e}")
    } else {
        num(x, digits)
    }
}

/// `(a, b, c)`.
pub fn vector(v: &[f64], digits: usize) -> String {
    let mut out = String::with_capacity(v.len() * (digits + 5) + 2);
    out.push('(');
    write_list(&mut out, v, digits);
    out.push(')');
    out
}

/// `a, b, c` appended to `out`.
fn write_list(out: &mut String, v: &[f64], digits: usize) {
    for (i, x) in v.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        write_num(out, *x, digits);
    }
}

/// `[[a, b], [c, d]]` on one line.
pub fn matrix_inline(m: &[Vec<f64>], digits: usize) -> String {
    let n: usize = m.iter().map(Vec::len).sum();
    let mut out = String::with_capacity(n * (digits + 5) + 4 * m.len() + 2);
    out.push('[');
    for (i, r) in m.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        out.push('[');
        write_list(&mut out, r, digits);
        out.push(']');
    }
    out.push(']');
    out
}

/// The prefix a factor puts before numbers: `m·l² · `, `(1/l) · `, or nothing.
pub fn factor_prefix(f: &Factor) -> String {
    match f {
        Factor::NotMonomial => String::new(),
        _ if f.is_one() => String::new(),
        Factor::Monomial(_) => {
            let mut t = f.text();
            if t.contains('/') {
                ["(", &t, ") · "].concat()
            } else {
                t.push_str(" · ");
                t
            }
        }
    }
}

/// ` [N·m]` or nothing.
pub fn unit_suffix(item: &Item) -> String {
    item.unit
        .as_ref()
        .map_or(String::new(), |u| format!(" [{u}]"))
}

/// A value on one line (scalars, vectors, inline matrices, text).
pub fn value_inline(v: &Value, digits: usize) -> String {
    match v {
        Value::Scalar(x) => scalar(*x, digits),
        Value::Vector(x) => vector(x, digits),
        Value::Matrix(m) => matrix_inline(m, digits),
        Value::Int(i) => i.to_string(),
        Value::Bool(b) => if *b { "yes" } else { "no" }.to_string(),
        Value::Text(t) => t.clone(),
        Value::Expr(e) => e.text.clone(),
        Value::ExprVector(v) => format!(
            "({})",
            v.iter()
                .map(|e| e.text.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
        Value::ExprMatrix(m) => format!(
            "[{}]",
            m.iter()
                .map(|r| format!(
                    "[{}]",
                    r.iter()
                        .map(|e| e.text.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A table cell as text.
pub fn cell(c: &Cell, digits: usize) -> String {
    match c {
        Cell::Num(x) => num(*x, digits),
        Cell::Text(t) => t.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_zero_is_zero() {
        assert_eq!(num(-0.00001, 4), "0.0000");
        assert_eq!(num(-0.0, 2), "0.00");
        assert_eq!(num(-0.12346, 4), "-0.1235");
        assert_eq!(num(f64::INFINITY, 4), "inf");
        assert_eq!(vector(&[-0.0, 1.0, -1e-9], 2), "(0.00, 1.00, 0.00)");
        assert_eq!(
            matrix_inline(&[vec![1.0, -0.5], vec![], vec![2e16]], 1),
            "[[1.0, -0.5], [], [2.0e16]]"
        );
        assert_eq!(matrix_inline(&[], 1), "[]");
    }

    #[test]
    fn huge_numbers_are_scientific() {
        assert_eq!(num(1.5e300, 4), "1.5000e300");
        assert_eq!(num(-2e16, 2), "-2.00e16");
        assert_eq!(num(123456789.0, 1), "123456789.0");
    }

    #[test]
    fn tiny_scalars_are_scientific() {
        assert_eq!(scalar(4.4e-12, 4), "4.40e-12");
        assert_eq!(scalar(-3.0e-5, 4), "-3.00e-5");
        assert_eq!(scalar(0.0, 4), "0.0000");
        assert_eq!(scalar(0.00005, 4), "0.0001");
        assert_eq!(scalar(1.5, 4), "1.5000");
    }

    #[test]
    fn factor_prefixes() {
        assert_eq!(factor_prefix(&Factor::parse("m*l^2").unwrap()), "m·l² · ");
        assert_eq!(factor_prefix(&Factor::parse("1/l").unwrap()), "(1/l) · ");
        assert_eq!(factor_prefix(&Factor::one()), "");
    }
}
