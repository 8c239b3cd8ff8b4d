//! The function table and the shape rules of every operator and function, shared by the
//! static pass (with dimensions it may not know yet) and the evaluators (with the
//! dimensions of the values), so that both say the same thing about a bad size.

use super::error::{Dims, Fail};
use super::syntax::BinOp;

/// A function of the language.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Func {
    Sqrt,
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Atan2,
    Exp,
    Ln,
    Abs,
    Inv,
    Pinv,
    Dls,
    Det,
    Rank,
    Trace,
    Norm,
    Eig,
    Svd,
    Null,
    Minors,
    LeadingMinors,
    Eye,
    Zeros,
    Ones,
    Diag,
    Solve,
    SupNorm,
    Skew,
    Grad,
    Jacobian,
    Hessian,
    Subs,
    InverseDynamics,
    ForwardDynamics,
    Cond,
    Dt,
    Interaction,
    Min,
    Max,
    Sign,
    Step,
    NSolve,
    At,
    Grasp,
    InternalForces,
    LoadShare,
    Lp,
    Feasible,
    ArgMax,
    ArgMin,
}

/// Names, functions and accepted numbers of arguments (min, max).
pub const FUNCTIONS: &[(&str, Func, usize, usize)] = &[
    ("sqrt", Func::Sqrt, 1, 1),
    ("sin", Func::Sin, 1, 1),
    ("cos", Func::Cos, 1, 1),
    ("tan", Func::Tan, 1, 1),
    ("asin", Func::Asin, 1, 1),
    ("acos", Func::Acos, 1, 1),
    ("atan", Func::Atan, 1, 1),
    ("atan2", Func::Atan2, 2, 2),
    ("exp", Func::Exp, 1, 1),
    ("ln", Func::Ln, 1, 1),
    ("abs", Func::Abs, 1, 1),
    ("inv", Func::Inv, 1, 1),
    ("pinv", Func::Pinv, 1, 2),
    ("dls", Func::Dls, 2, 2),
    ("det", Func::Det, 1, 1),
    ("rank", Func::Rank, 1, 1),
    ("trace", Func::Trace, 1, 1),
    ("norm", Func::Norm, 1, 2),
    ("eig", Func::Eig, 1, 1),
    ("svd", Func::Svd, 1, 1),
    ("null", Func::Null, 1, 1),
    ("minors", Func::Minors, 2, 2),
    ("leading_minors", Func::LeadingMinors, 1, 1),
    ("eye", Func::Eye, 1, 1),
    ("zeros", Func::Zeros, 1, 2),
    ("ones", Func::Ones, 1, 2),
    ("diag", Func::Diag, 1, 1),
    ("solve", Func::Solve, 2, 2),
    ("sup_norm", Func::SupNorm, 1, 1),
    ("skew", Func::Skew, 1, 1),
    ("grad", Func::Grad, 1, 2),
    ("jacobian", Func::Jacobian, 1, 2),
    ("hessian", Func::Hessian, 1, 2),
    ("subs", Func::Subs, 3, 3),
    ("inverse_dynamics", Func::InverseDynamics, 1, 1),
    ("forward_dynamics", Func::ForwardDynamics, 1, 1),
    ("cond", Func::Cond, 1, 1),
    ("ddt", Func::Dt, 1, 1),
    ("interaction", Func::Interaction, 3, 4),
    ("min", Func::Min, 2, 2),
    ("max", Func::Max, 2, 2),
    ("sign", Func::Sign, 1, 1),
    ("step", Func::Step, 1, 1),
    ("nsolve", Func::NSolve, 3, 4),
    ("at", Func::At, 3, 3),
    ("grasp", Func::Grasp, 1, 2),
    ("internal_forces", Func::InternalForces, 1, 1),
    ("load_share", Func::LoadShare, 2, 3),
    ("lp", Func::Lp, 3, 3),
    ("feasible", Func::Feasible, 2, 2),
    ("argmax", Func::ArgMax, 4, 4),
    ("argmin", Func::ArgMin, 4, 4),
];

/// The function called `name`.
pub fn lookup(name: &str) -> Option<(Func, usize, usize)> {
    FUNCTIONS
        .iter()
        .find(|f| f.0 == name)
        .map(|&(_, f, lo, hi)| (f, lo, hi))
}

impl Func {
    /// The name as written.
    pub fn name(self) -> &'static str {
        FUNCTIONS.iter().find(|f| f.1 == self).map_or("?", |f| f.0)
    }

    /// Elementwise scalar functions (of the scalar grammar).
    pub fn is_elementwise(self) -> bool {
        use Func::*;
        matches!(
            self,
            Sqrt | Sin
                | Cos
                | Tan
                | Asin
                | Acos
                | Atan
                | Atan2
                | Exp
                | Ln
                | Abs
                | Min
                | Max
                | Sign
                | Step
        )
    }

    /// Functions that only exist numerically (their exact attempt stops at once).
    pub fn numeric_only(self) -> bool {
        use Func::*;
        matches!(self, Pinv | Dls | Rank | Norm | Eig | Svd | SupNorm | Cond)
            || matches!(self, NSolve | At | Lp | Feasible | ArgMax | ArgMin)
    }
}

/// Whether two known dimensions disagree.
fn differ(a: Option<usize>, b: Option<usize>) -> bool {
    matches!((a, b), (Some(x), Some(y)) if x != y)
}

fn or(a: Option<usize>, b: Option<usize>) -> Option<usize> {
    a.or(b)
}

/// The shape of `a op b`.
pub fn binary(op: BinOp, a: Dims, b: Dims, pos: usize) -> Result<Dims, Fail> {
    match op {
        BinOp::Add | BinOp::Sub => sum_shape(op, a, b, pos),
        BinOp::Mul => product_shape(a, b, pos),
        BinOp::Div => {
            if b.known().is_some() && !b.is_scalar() {
                return Err(Fail::shapes(pos, format!("`/` divides by a {b} matrix: only division by a scalar is defined (use inv(B) or solve(B, x))"), &[a, b]));
            }
            Ok(a)
        }
        BinOp::Pow => power_shape(a, b, pos),
    }
}

/// A ± B: equal shapes.
fn sum_shape(op: BinOp, a: Dims, b: Dims, pos: usize) -> Result<Dims, Fail> {
    if differ(a.rows, b.rows) || differ(a.cols, b.cols) {
        let hint = if a.is_scalar() || b.is_scalar() {
            " (a scalar plus a matrix: multiply the scalar by eye(n) or ones(m, n))"
        } else {
            ""
        };
        let verb = if op == BinOp::Add { "add" } else { "subtract" };
        return Err(Fail::shapes(
            pos,
            format!(
                "`{}` cannot {verb} a {a} and a {b} matrix{hint}",
                op.symbol()
            ),
            &[a, b],
        ));
    }
    Ok(Dims {
        rows: or(a.rows, b.rows),
        cols: or(a.cols, b.cols),
    })
}

/// A B: a scalar times anything, else the inner sizes agree; the shape is rows(A) × cols(B).
fn product_shape(a: Dims, b: Dims, pos: usize) -> Result<Dims, Fail> {
    if a.is_scalar() {
        return Ok(b);
    }
    if b.is_scalar() {
        return Ok(a);
    }
    if differ(a.cols, b.rows) {
        return Err(Fail::shapes(
            pos,
            format!(
                "`*` multiplies a {a} by a {b} matrix: the inner sizes {} and {} differ",
                a.cols.unwrap_or(0),
                b.rows.unwrap_or(0)
            ),
            &[a, b],
        ));
    }
    match (a.known(), b.known()) {
        (Some(_), Some(_)) => Ok(Dims {
            rows: a.rows,
            cols: b.cols,
        }),
        _ => Ok(Dims::unknown()),
    }
}

/// A^k: a scalar exponent of a square matrix.
fn power_shape(a: Dims, b: Dims, pos: usize) -> Result<Dims, Fail> {
    if b.known().is_some() && !b.is_scalar() {
        return Err(Fail::shapes(
            pos,
            format!("`^` needs a scalar exponent, not a {b} matrix"),
            &[a, b],
        ));
    }
    if differ(a.rows, a.cols) {
        return Err(Fail::shapes(
            pos,
            format!("`^` raises a {a} matrix to a power: only square matrices have powers"),
            &[a],
        ));
    }
    Ok(a)
}

/// Requires a square matrix.
fn square(f: Func, a: Dims, pos: usize) -> Result<Option<usize>, Fail> {
    if differ(a.rows, a.cols) {
        return Err(Fail::shapes(
            pos,
            format!("{}() needs a square matrix, not a {a}", f.name()),
            &[a],
        ));
    }
    Ok(or(a.rows, a.cols))
}

/// Requires a 1×1 value.
fn scalar_arg(f: Func, what: &str, a: Dims, pos: usize) -> Result<(), Fail> {
    if a.known().is_some() && !a.is_scalar() {
        return Err(Fail::shapes(
            pos,
            format!("{}(): {what} must be a scalar, not a {a} matrix", f.name()),
            &[a],
        ));
    }
    Ok(())
}

fn binomial(n: usize, k: usize) -> usize {
    (0..k).fold(1usize, |acc, i| acc.saturating_mul(n - i) / (i + 1))
}

/// The shape of `f(args)`; `ints` holds the integer literal arguments where a function
/// takes sizes (eye, zeros, ones, minors), `wrt` the number of differentiation
/// variables (grad, jacobian, hessian).
pub fn call(
    f: Func,
    args: &[Dims],
    ints: &[Option<usize>],
    wrt: usize,
    pos: usize,
) -> Result<Dims, Fail> {
    use Func::*;
    let a = args[0];
    let d = |r: Option<usize>, c: Option<usize>| Dims { rows: r, cols: c };
    match f {
        _ if f.is_elementwise() => {
            let two = matches!(f, Atan2 | Min | Max);
            if two && (differ(a.rows, args[1].rows) || differ(a.cols, args[1].cols)) {
                return Err(Fail::shapes(
                    pos,
                    format!(
                        "{}() needs two arguments of one shape, not {a} and {}",
                        f.name(),
                        args[1]
                    ),
                    &[a, args[1]],
                ));
            }
            Ok(a)
        }
        Inv => square(f, a, pos).map(|n| d(n, n)),
        Det | Trace => square(f, a, pos).map(|_| Dims::scalar()),
        LeadingMinors => square(f, a, pos).map(|n| d(n, Some(1))),
        Eig => square(f, a, pos).map(|n| d(n, None)),
        Pinv => pinv(a, args.get(1), pos),
        Dls => scalar_arg(f, "the damping λ", args[1], pos).map(|_| d(a.cols, a.rows)),
        Rank | Norm | SupNorm | Cond => Ok(Dims::scalar()),
        Svd => Ok(d(a.rows.zip(a.cols).map(|(r, c)| r.min(c)), Some(1))),
        Null => Ok(d(a.cols, None)),
        Minors => minors(a, ints[1], pos),
        Eye => Ok(d(ints[0], ints[0])),
        Zeros | Ones => Ok(d(ints[0], ints.get(1).copied().flatten().or(ints[0]))),
        Diag => diag(a, pos),
        Solve => solve(a, args[1], pos),
        Lp | Feasible => linear_program(f, args, pos),
        Skew | Grad | Hessian | Jacobian | Subs => calculus(f, args, wrt, pos),
        InverseDynamics | ForwardDynamics => Ok(a),
        _ => Ok(a),
    }
}

/// The shape of `pinv(A)` or `pinv(A, W)` (W square, one row per column of A).
fn pinv(a: Dims, w: Option<&Dims>, pos: usize) -> Result<Dims, Fail> {
    if let Some(w) = w {
        let n = square(Func::Pinv, *w, pos)?;
        if differ(n, a.cols) {
            return Err(Fail::shapes(
                pos,
                format!(
                    "pinv(A, W): W must be {c}×{c} for a {a} matrix A, not {w}",
                    c = a.cols.unwrap_or(0)
                ),
                &[a, *w],
            ));
        }
    }
    Ok(Dims {
        rows: a.cols,
        cols: a.rows,
    })
}

/// The shapes of skew, grad, hessian, jacobian and subs.
fn calculus(f: Func, args: &[Dims], wrt: usize, pos: usize) -> Result<Dims, Fail> {
    use Func::*;
    let a = args[0];
    let d = |r: Option<usize>, c: Option<usize>| Dims { rows: r, cols: c };
    match f {
        Skew => {
            if a.known().is_some() && a.known() != Some((3, 1)) && a.known() != Some((1, 3)) {
                return Err(Fail::shapes(
                    pos,
                    format!("skew() needs a 3-vector, not a {a} matrix"),
                    &[a],
                ));
            }
            Ok(Dims::new(3, 3))
        }
        Grad | Hessian => {
            if a.known().is_some() && !a.is_scalar() {
                return Err(Fail::shapes(pos, format!("{}() needs a scalar function, not a {a} matrix (use jacobian() for vectors)", f.name()), &[a]));
            }
            Ok(if f == Grad {
                Dims::new(wrt, 1)
            } else {
                Dims::new(wrt, wrt)
            })
        }
        Jacobian => {
            if a.known().is_some() && !a.is_vector() {
                return Err(Fail::shapes(
                    pos,
                    format!("jacobian() needs a vector function, not a {a} matrix"),
                    &[a],
                ));
            }
            let m = if a.rows == Some(1) { a.cols } else { a.rows };
            Ok(d(m, Some(wrt)))
        }
        Subs => {
            scalar_arg(f, "the value", args[2], pos)?;
            Ok(a)
        }
        _ => Ok(a),
    }
}

fn minors(a: Dims, k: Option<usize>, pos: usize) -> Result<Dims, Fail> {
    let (Some(k), Some((r, c))) = (k, a.known()) else {
        return Ok(Dims {
            rows: None,
            cols: Some(1),
        });
    };
    if k == 0 || k > r.min(c) {
        return Err(Fail::shapes(
            pos,
            format!(
                "minors(A, {k}): k must be between 1 and {} for a {a} matrix",
                r.min(c)
            ),
            &[a],
        ));
    }
    let count = binomial(r, k).saturating_mul(binomial(c, k));
    if count > 100_000 {
        return Err(Fail::shapes(
            pos,
            format!("minors(A, {k}) of a {a} matrix has {count} minors (at most 100000)"),
            &[a],
        ));
    }
    Ok(Dims::new(count, 1))
}

fn diag(a: Dims, pos: usize) -> Result<Dims, Fail> {
    if a.rows == Some(1) || a.cols == Some(1) {
        let n = if a.rows == Some(1) { a.cols } else { a.rows };
        return Ok(Dims { rows: n, cols: n });
    }
    if differ(a.rows, a.cols) {
        return Err(Fail::shapes(pos, format!("diag() needs a vector (to build a diagonal matrix) or a square matrix (to read its diagonal), not a {a}"), &[a]));
    }
    Ok(Dims {
        rows: a.rows,
        cols: Some(1),
    })
}

fn solve(a: Dims, b: Dims, pos: usize) -> Result<Dims, Fail> {
    let n = square(Func::Solve, a, pos)?;
    if differ(n, b.rows) {
        return Err(Fail::shapes(
            pos,
            format!(
                "solve(A, b): A is {a} but b is {b} (b needs {} rows)",
                n.unwrap_or(0)
            ),
            &[a, b],
        ));
    }
    Ok(Dims {
        rows: n,
        cols: b.cols,
    })
}

/// The shapes of `lp(c, A, b)` (c a k-vector, A m×k, b m×1; the maximiser k×1) and
/// `feasible(A, b)` (1×1).
fn linear_program(f: Func, args: &[Dims], pos: usize) -> Result<Dims, Fail> {
    let (c, rest) = match f {
        Func::Lp => (Some(args[0]), &args[1..]),
        _ => (None, args),
    };
    let (a, b) = (rest[0], rest[1]);
    let name = if f == Func::Lp {
        "lp(c, A, b)"
    } else {
        "feasible(A, b)"
    };
    if differ(b.cols, Some(1)) || differ(a.rows, b.rows) {
        return Err(Fail::shapes(
            pos,
            format!("{name}: b must be a column with one entry per row of A, not {b} for a {a} matrix A"),
            &[a, b],
        ));
    }
    let Some(c) = c else {
        return Ok(Dims::scalar());
    };
    let k = if c.rows == Some(1) { c.cols } else { c.rows };
    if (c.known().is_some() && !c.is_vector()) || differ(k, a.cols) {
        return Err(Fail::shapes(
            pos,
            format!("{name}: c must be a vector with one entry per column of A, not {c} for a {a} matrix A"),
            &[c, a],
        ));
    }
    Ok(Dims {
        rows: a.cols.or(k),
        cols: Some(1),
    })
}

/// The shape of a matrix literal from the shapes of its blocks, row by row.
pub fn literal(rows: &[Vec<(Dims, usize)>], pos: usize) -> Result<Dims, Fail> {
    let mut total_rows = Some(0usize);
    let mut width: Option<usize> = None;
    let mut first = true;
    for row in rows {
        let h = row[0].0.rows;
        let mut w = Some(0usize);
        for &(b, p) in row {
            if differ(h, b.rows) {
                return Err(Fail::shapes(p, format!("the blocks of one row of a matrix literal need equal heights: {} next to {b}", row[0].0), &[row[0].0, b]));
            }
            w = w.zip(b.cols).map(|(x, y)| x + y);
        }
        if !first && differ(width, w) {
            return Err(Fail::shapes(
                row[0].1,
                format!(
                    "the rows of a matrix literal need equal widths: {} and {}",
                    width.unwrap_or(0),
                    w.unwrap_or(0)
                ),
                &[
                    Dims {
                        rows: h,
                        cols: width,
                    },
                    Dims { rows: h, cols: w },
                ],
            ));
        }
        width = if first { w } else { width.or(w) };
        first = false;
        total_rows = total_rows.zip(h).map(|(x, y)| x + y);
    }
    let _ = pos;
    Ok(Dims {
        rows: total_rows,
        cols: width,
    })
}

/// Checks an index `A(i, j)` / `v(i)` (1-based) against the shape.
pub fn index(a: Dims, idx: &[usize], pos: usize) -> Result<Dims, Fail> {
    let bad = |msg: String| Err(Fail::shapes(pos, msg, &[a]));
    match (idx, a.known()) {
        ([i, j], Some((r, c))) if *i == 0 || *j == 0 || *i > r || *j > c => bad(format!(
            "the index ({i}, {j}) is outside the {a} matrix (indices start at 1)"
        )),
        ([i], Some((r, c))) if r != 1 && c != 1 => bad(format!(
            "a single index ({i}) needs a vector, not a {a} matrix (write A(i, j))"
        )),
        ([i], Some((r, c))) if *i == 0 || *i > r * c => bad(format!(
            "the index {i} is outside the {a} vector (indices start at 1)"
        )),
        _ => Ok(Dims::scalar()),
    }
}
