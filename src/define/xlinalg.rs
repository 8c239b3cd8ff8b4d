//! Exact linear algebra over rational functions for the exact domain: determinants,
//! inverses and solves by cofactors (Cramer), minors, and null spaces by Gauss–Jordan
//! elimination (the core's `linalg`).
//!
//! A matrix of rational functions is first written as A = diag(1/D_i) P with P
//! polynomial: D_i is the product of the distinct denominators of row i and
//! P_ij = num_ij · D_i / den_ij. Then det A = det P / Π D_i and
//! A⁻¹ = adj(P) diag(D) / det P, so every determinant is fraction-free.

use super::error::Fail;
use super::exact::{add_into, mul, zero, ExactMatrix};
use crate::symbolic::linalg::{self, StageBudget};
use crate::symbolic::{Expr, RatFun};

/// The largest matrix inverted, solved or factored exactly.
pub const MAX_EXACT_SIZE: usize = 8;

fn sym(pos: usize) -> impl Fn(crate::symbolic::SymbolicError) -> Fail {
    move |e| Fail::new(pos, e.message)
}

/// `(P, D)` with A = diag(1/D) P, P polynomial.
fn fraction_free(a: &ExactMatrix) -> (Vec<Vec<Expr>>, Vec<Expr>) {
    let mut p = Vec::with_capacity(a.rows);
    let mut d = Vec::with_capacity(a.rows);
    for i in 0..a.rows {
        let mut dens: Vec<&Expr> = Vec::new();
        for j in 0..a.cols {
            let den = &a.at(i, j).den;
            if *den != Expr::one() && !dens.contains(&den) {
                dens.push(den);
            }
        }
        let row = (0..a.cols)
            .map(|j| {
                let x = a.at(i, j);
                dens.iter()
                    .filter(|&&dk| *dk != x.den)
                    .fold(x.num.clone(), |acc, dk| &acc * *dk)
            })
            .collect();
        p.push(row);
        d.push(dens.iter().fold(Expr::one(), |acc, dk| &acc * *dk));
    }
    (p, d)
}

fn check_size(a: &ExactMatrix, what: &str, pos: usize) -> Result<(), Fail> {
    if a.rows > MAX_EXACT_SIZE {
        return Err(Fail::not_exact(pos, format!("{what} of a {}×{} matrix is computed numerically (exactly up to {MAX_EXACT_SIZE}×{MAX_EXACT_SIZE})", a.rows, a.cols)));
    }
    Ok(())
}

/// det A.
pub fn det(b: &mut StageBudget, a: &ExactMatrix, pos: usize) -> Result<RatFun, Fail> {
    check_size(a, "det", pos)?;
    let (p, d) = fraction_free(a);
    let dp = linalg::det_within(&p, b).map_err(sym(pos))?;
    let dd = d.iter().fold(Expr::one(), |acc, x| &acc * x);
    RatFun::new(dp, dd).map_err(sym(pos))
}

/// A⁻¹ = adj(P) diag(D) / det P; an error when det A = 0 identically.
pub fn inv(b: &mut StageBudget, a: &ExactMatrix, pos: usize) -> Result<ExactMatrix, Fail> {
    check_size(a, "inv", pos)?;
    let (p, d) = fraction_free(a);
    let dp = linalg::det_within(&p, b).map_err(sym(pos))?;
    if dp.is_zero() {
        return Err(Fail::shapes(
            pos,
            format!(
                "inv() of a singular {}×{} matrix (its determinant is identically 0)",
                a.rows, a.cols
            ),
            &[a.dims()],
        ));
    }
    let den = RatFun::from(dp);
    let n = a.rows;
    let mut out = vec![zero(); n * n];
    for i in 0..n {
        for j in 0..n {
            let c = linalg::det_within(&linalg::minor(&p, j, i), b).map_err(sym(pos))?;
            let c = if (i + j) % 2 == 0 { c } else { -c };
            if c.is_zero() {
                continue;
            }
            let t = mul(b, &RatFun::from(c), &RatFun::from(d[j].clone()), pos)?;
            out[i * n + j] = t.div(&den).map_err(sym(pos))?;
        }
    }
    Ok(ExactMatrix {
        rows: n,
        cols: n,
        entries: out,
    })
}

/// The solution X of A X = B (Cramer's rule per column); an error when det A = 0.
pub fn solve(
    b: &mut StageBudget,
    a: &ExactMatrix,
    rhs: &ExactMatrix,
    pos: usize,
) -> Result<ExactMatrix, Fail> {
    check_size(a, "solve", pos)?;
    let (p, d) = fraction_free(a);
    let mut out = vec![zero(); a.rows * rhs.cols];
    for k in 0..rhs.cols {
        let col: Vec<RatFun> = (0..a.rows)
            .map(|i| mul(b, rhs.at(i, k), &RatFun::from(d[i].clone()), pos))
            .collect::<Result<_, _>>()?;
        let (x, _) = linalg::solve_within(&p, &col, b).map_err(|e| {
            if e.message.contains("singular") {
                Fail::shapes(pos, format!("solve(A, b) with a singular {}×{} matrix A (its determinant is identically 0)", a.rows, a.cols), &[a.dims(), rhs.dims()])
            } else {
                Fail::new(pos, e.message)
            }
        })?;
        for (i, xi) in x.into_iter().enumerate() {
            out[i * rhs.cols + k] = xi;
        }
    }
    Ok(ExactMatrix {
        rows: a.rows,
        cols: rhs.cols,
        entries: out,
    })
}

/// The k-subsets of 0..n in lexicographic order.
pub fn subsets(n: usize, k: usize) -> Vec<Vec<usize>> {
    let mut out = Vec::new();
    let mut c: Vec<usize> = (0..k).collect();
    if k > n {
        return out;
    }
    loop {
        out.push(c.clone());
        let Some(i) = (0..k).rev().find(|&i| c[i] < n - k + i) else {
            return out;
        };
        c[i] += 1;
        for j in i + 1..k {
            c[j] = c[j - 1] + 1;
        }
    }
}

/// The submatrix on `rows` × `cols`.
pub fn sub(a: &ExactMatrix, rows: &[usize], cols: &[usize]) -> ExactMatrix {
    ExactMatrix::from_fn(rows.len(), cols.len(), |i, j| {
        a.at(rows[i], cols[j]).clone()
    })
}

/// Every k×k minor: row subsets in lexicographic order, and for each the column
/// subsets in lexicographic order.
pub fn minors(
    b: &mut StageBudget,
    a: &ExactMatrix,
    k: usize,
    pos: usize,
) -> Result<ExactMatrix, Fail> {
    let mut out = Vec::new();
    for r in subsets(a.rows, k) {
        for c in subsets(a.cols, k) {
            out.push(det(b, &sub(a, &r, &c), pos)?);
        }
    }
    Ok(ExactMatrix {
        rows: out.len(),
        cols: 1,
        entries: out,
    })
}

/// The leading principal minors det A[1..k, 1..k], k = 1..n.
pub fn leading_minors(
    b: &mut StageBudget,
    a: &ExactMatrix,
    pos: usize,
) -> Result<ExactMatrix, Fail> {
    let out = (1..=a.rows)
        .map(|k| {
            let idx: Vec<usize> = (0..k).collect();
            det(b, &sub(a, &idx, &idx), pos)
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(ExactMatrix {
        rows: a.rows,
        cols: 1,
        entries: out,
    })
}

/// A basis of the null space for generic values of the symbols (Gauss–Jordan over
/// rational functions, a pivot being any entry not identically zero), one column per
/// free unknown, each column scaled by its denominators so that its entries are
/// polynomials where the cancellation is exact.
pub fn null(b: &mut StageBudget, a: &ExactMatrix, pos: usize) -> Result<ExactMatrix, Fail> {
    if a.rows > 4 * MAX_EXACT_SIZE || a.cols > 4 * MAX_EXACT_SIZE {
        return Err(Fail::not_exact(
            pos,
            "null of a matrix this large is computed numerically",
        ));
    }
    let rows = a.to_rows();
    let zeros = vec![zero(); a.rows];
    let (_, basis) = linalg::solve_general(&rows, &zeros, b)
        .map_err(sym(pos))?
        .expect("a homogeneous system is consistent");
    let n = a.cols;
    let mut out = vec![zero(); n * basis.len()];
    for (k, v) in basis.iter().enumerate() {
        let v = clear_denominators(b, v, pos)?;
        for (i, x) in v.into_iter().enumerate() {
            out[i * basis.len() + k] = x;
        }
    }
    Ok(ExactMatrix {
        rows: n,
        cols: basis.len(),
        entries: out,
    })
}

/// v · Π (distinct denominators of v).
fn clear_denominators(b: &mut StageBudget, v: &[RatFun], pos: usize) -> Result<Vec<RatFun>, Fail> {
    let mut dens: Vec<&Expr> = Vec::new();
    for x in v {
        if x.den != Expr::one() && !dens.contains(&&x.den) {
            dens.push(&x.den);
        }
    }
    let scale = dens.iter().fold(Expr::one(), |acc, d| &acc * *d);
    let s = RatFun::from(scale);
    v.iter().map(|x| mul(b, x, &s, pos)).collect()
}

/// The generic rank: columns minus the dimension of the null space.
pub fn rank(b: &mut StageBudget, a: &ExactMatrix, pos: usize) -> Result<usize, Fail> {
    Ok(a.cols - null(b, a, pos)?.cols)
}

/// trace A.
pub fn trace(b: &mut StageBudget, a: &ExactMatrix, pos: usize) -> Result<RatFun, Fail> {
    (0..a.rows).try_fold(zero(), |s, i| add_into(b, s, a.at(i, i), pos))
}
