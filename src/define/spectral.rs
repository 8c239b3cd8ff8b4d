//! Spectral functions of matrices of jets: eigenvalues, singular values, norms, rank,
//! null space and the SVD pseudoinverse.
//!
//! Derivatives of a simple eigenvalue λ_i of a symmetric A(x) = V Λ Vᵀ:
//!   ∂λ_i/∂x_a = v_iᵀ A_a v_i,
//!   ∂²λ_i/∂x_a∂x_b = v_iᵀ A_ab v_i + 2 Σ_{j≠i} (v_jᵀ A_a v_i)(v_jᵀ A_b v_i) / (λ_i − λ_j);
//! singular values are σ_i = √λ_i(A Aᵀ) (or of Aᵀ A), so they inherit these. A
//! repeated eigenvalue, a zero singular value or a rank change has no derivative: an
//! error when derivatives are asked for. ‖A‖₂ = σ_max needs only σ_max simple and
//! positive (A may be rank deficient).

use nalgebra::{DMatrix, DVector};

use super::error::{Dims, Fail};
use super::jet::{JMat, Jet2};
use super::nlinalg::singular_values;

const ITERATIONS: usize = 10_000;

/// Whether the values are symmetric (to 1e-12 relative).
pub fn is_symmetric(m: &DMatrix<f64>) -> bool {
    let scale = m.iter().fold(1.0f64, |s, x| s.max(x.abs()));
    m.nrows() == m.ncols() && (m - m.transpose()).iter().all(|x| x.abs() <= 1e-12 * scale)
}

/// The eigen-decomposition of symmetric values, eigenvalues ascending.
fn sym_eigen(m: &DMatrix<f64>, pos: usize) -> Result<(Vec<f64>, DMatrix<f64>), Fail> {
    let sym = (m + m.transpose()) * 0.5;
    let e = nalgebra::SymmetricEigen::try_new(sym, f64::EPSILON, ITERATIONS)
        .ok_or_else(|| Fail::new(pos, "eig(): the eigenvalue iteration did not converge"))?;
    let mut idx: Vec<usize> = (0..m.nrows()).collect();
    idx.sort_by(|&a, &b| e.eigenvalues[a].total_cmp(&e.eigenvalues[b]));
    let vals = idx.iter().map(|&i| e.eigenvalues[i]).collect();
    let vecs = DMatrix::from_fn(m.nrows(), m.nrows(), |r, c| e.eigenvectors[(r, idx[c])]);
    Ok((vals, vecs))
}

/// The eigenvalues of a symmetric matrix of jets, ascending, with derivatives.
pub fn sym_eigenvalues(a: &JMat, pos: usize) -> Result<Vec<Jet2>, Fail> {
    let (lam, v) = sym_eigen(&a.values(), pos)?;
    if a.is_constant() {
        return Ok(lam.into_iter().map(Jet2::c).collect());
    }
    (0..lam.len())
        .map(|i| eigenvalue_jet(a, &lam, &v, i, pos))
        .collect()
}

/// The largest eigenvalue of a symmetric matrix of jets: only it has to be simple.
pub fn sym_largest_eigenvalue(a: &JMat, pos: usize) -> Result<Jet2, Fail> {
    let (lam, v) = sym_eigen(&a.values(), pos)?;
    let Some(&top) = lam.last() else {
        return Ok(Jet2::c(0.0));
    };
    if a.is_constant() {
        return Ok(Jet2::c(top));
    }
    eigenvalue_jet(a, &lam, &v, lam.len() - 1, pos)
}

/// λ_i (simple) with its derivatives: the formulas of the module header over the
/// eigenvectors `v` (columns) of the values.
fn eigenvalue_jet(
    a: &JMat,
    lam: &[f64],
    v: &DMatrix<f64>,
    i: usize,
    pos: usize,
) -> Result<Jet2, Fail> {
    let (n, order) = a.order();
    let scale = lam.iter().fold(1.0f64, |s, x| s.max(x.abs()));
    if let Some(j) = (0..lam.len()).find(|&j| j != i && (lam[i] - lam[j]).abs() <= 1e-10 * scale) {
        return Err(Fail::new(
            pos,
            format!(
                "the eigenvalue {:.6} is repeated (λ{} = λ{}): it has no derivative here",
                lam[i],
                i + 1,
                j + 1
            ),
        ));
    }
    let vi = |i: usize| DVector::from_fn(v.nrows(), |r, _| v[(r, i)]);
    let firsts: Vec<DMatrix<f64>> = (0..n).map(|k| a.partial(k)).collect();
    let x = vi(i);
    // c[k][j] = v_jᵀ A_k v_i.
    let c: Vec<Vec<f64>> = firsts
        .iter()
        .map(|ak| (0..lam.len()).map(|j| vi(j).dot(&(ak * &x))).collect())
        .collect();
    let g: Vec<f64> = (0..n).map(|k| c[k][i]).collect();
    let h = if order < 2 {
        Vec::new()
    } else {
        let mut h = vec![0.0; n * n];
        for p in 0..n {
            for q in 0..n {
                let apq = a.partial2(p, q, n);
                let mut s = x.dot(&(&apq * &x));
                for j in (0..lam.len()).filter(|&j| j != i) {
                    s += 2.0 * c[p][j] * c[q][j] / (lam[i] - lam[j]);
                }
                h[p * n + q] = s;
            }
        }
        h
    };
    Ok(Jet2 { v: lam[i], g, h })
}

/// Eigenvalues: a sorted column for symmetric values; otherwise (constant matrices
/// only) an n×2 matrix of real and imaginary parts sorted by real then imaginary part.
pub fn eig(a: &JMat, pos: usize) -> Result<JMat, Fail> {
    let m = a.values();
    if is_symmetric(&m) {
        let l = sym_eigenvalues(a, pos)?;
        return Ok(JMat {
            rows: l.len(),
            cols: 1,
            data: l,
        });
    }
    if !a.is_constant() {
        return Err(Fail::shapes(pos, "eig() of a non-symmetric matrix has no derivatives here (only symmetric matrices are differentiated)", &[Dims::new(a.rows, a.cols)]));
    }
    let schur = nalgebra::Schur::try_new(m, f64::EPSILON, ITERATIONS)
        .ok_or_else(|| Fail::new(pos, "eig(): the Schur iteration did not converge"))?;
    let mut z: Vec<(f64, f64)> = schur
        .complex_eigenvalues()
        .iter()
        .map(|c| (c.re, c.im))
        .collect();
    z.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
    Ok(JMat::from_fn(z.len(), 2, |i, j| {
        Jet2::c(if j == 0 { z[i].0 } else { z[i].1 })
    }))
}

/// Singular values, descending, with derivatives through √λ(A Aᵀ).
pub fn svd(a: &JMat, pos: usize) -> Result<JMat, Fail> {
    let data = if a.is_constant() {
        let s = singular_values(&a.values())
            .ok_or_else(|| Fail::new(pos, "svd(): the SVD did not converge"))?;
        s.into_iter().map(Jet2::c).collect()
    } else {
        let g = if a.rows <= a.cols {
            a.matmul(&a.transpose())
        } else {
            a.transpose().matmul(a)
        };
        let mut l = sym_eigenvalues(&g, pos)?;
        l.reverse();
        let scale = l.first().map_or(0.0, |x| x.v.abs());
        if let Some(z) = l
            .iter()
            .find(|x| x.v <= 1e-14 * scale.max(f64::MIN_POSITIVE))
        {
            return Err(Fail::new(
                pos,
                format!(
                    "a zero singular value (σ² = {:.3e}) has no derivative here",
                    z.v
                ),
            ));
        }
        l.iter().map(Jet2::sqrt).collect()
    };
    let data: Vec<Jet2> = data;
    Ok(JMat {
        rows: data.len(),
        cols: 1,
        data,
    })
}

/// ‖A‖₂ (the largest singular value; the Euclidean norm of a vector) or ‖A‖_F.
pub fn norm(a: &JMat, fro: bool, pos: usize) -> Result<Jet2, Fail> {
    if fro || a.rows == 1 || a.cols == 1 {
        let s = a.data.iter().fold(Jet2::c(0.0), |s, x| s.add(&x.mul(x)));
        if s.v == 0.0 && !s.is_constant() {
            return Err(Fail::new(pos, "norm() of a zero vector has no derivative"));
        }
        return Ok(if s.v == 0.0 { Jet2::c(0.0) } else { s.sqrt() });
    }
    if a.is_constant() {
        let s = svd(a, pos)?;
        return Ok(s.data.into_iter().next().unwrap_or_else(|| Jet2::c(0.0)));
    }
    // σ_max = √λ_max(A Aᵀ) (or of Aᵀ A): smaller singular values may be 0.
    let g = if a.rows <= a.cols {
        a.matmul(&a.transpose())
    } else {
        a.transpose().matmul(a)
    };
    let top = sym_largest_eigenvalue(&g, pos)?;
    if top.v <= 0.0 {
        return Err(Fail::new(pos, "norm() of a zero matrix has no derivative"));
    }
    Ok(top.sqrt())
}

/// The numerical rank: singular values above max(m, n)·ε·σ_max.
pub fn rank(m: &DMatrix<f64>, pos: usize) -> Result<usize, Fail> {
    let s = singular_values(m).ok_or_else(|| Fail::new(pos, "rank(): the SVD did not converge"))?;
    let tol = m.nrows().max(m.ncols()) as f64 * f64::EPSILON * s.first().copied().unwrap_or(0.0);
    Ok(s.iter().filter(|&&x| x > tol).count())
}

/// σ descending, U, V.
type Svd = (Vec<f64>, DMatrix<f64>, DMatrix<f64>);

/// The full SVD of values: (σ descending, V with all n columns). A wide matrix is
/// padded with zero rows so that V is complete.
fn full_svd(m: &DMatrix<f64>, pos: usize) -> Result<Svd, Fail> {
    let (r, c) = m.shape();
    let padded = if r < c {
        m.clone().resize_vertically(c, 0.0)
    } else {
        m.clone()
    };
    let svd = nalgebra::SVD::try_new(padded, true, true, f64::EPSILON, ITERATIONS)
        .ok_or_else(|| Fail::new(pos, "the SVD did not converge"))?;
    let (u, vt) = (svd.u.expect("asked for U"), svd.v_t.expect("asked for V"));
    let mut idx: Vec<usize> = (0..svd.singular_values.len()).collect();
    idx.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
    let s = idx.iter().map(|&i| svd.singular_values[i]).collect();
    let v = DMatrix::from_fn(c, idx.len(), |i, k| vt[(idx[k], i)]);
    let u = DMatrix::from_fn(u.nrows(), idx.len(), |i, k| u[(i, idx[k])]);
    Ok((s, u.rows(0, r).into_owned(), v))
}

/// An orthonormal basis of the null space (columns; each with its largest entry
/// positive). Constant matrices only: the basis is not unique, so it has no derivative.
pub fn null(a: &JMat, pos: usize) -> Result<JMat, Fail> {
    if !a.is_constant() {
        return Err(Fail::new(
            pos,
            "null() has no derivative (its basis is not unique)",
        ));
    }
    let m = a.values();
    let r = rank(&m, pos)?;
    let (_, _, v) = full_svd(&m, pos)?;
    let k = a.cols - r;
    let mut out = JMat::zeros(a.cols, k);
    for j in 0..k {
        let col = v.column(r + j);
        let big = col
            .iter()
            .copied()
            .fold(0.0f64, |b, x| if x.abs() > b.abs() { x } else { b });
        let s = if big < 0.0 { -1.0 } else { 1.0 };
        for i in 0..a.cols {
            out.data[i * k + j] = Jet2::c(s * col[i]);
        }
    }
    Ok(out)
}

/// The Moore–Penrose pseudoinverse of values by the SVD, singular values below the rank
/// tolerance dropped.
pub fn pinv_svd(a: &JMat, pos: usize) -> Result<JMat, Fail> {
    let m = a.values();
    let (s, u, v) = full_svd(&m, pos)?;
    let tol = m.nrows().max(m.ncols()) as f64 * f64::EPSILON * s.first().copied().unwrap_or(0.0);
    let mut p = DMatrix::zeros(m.ncols(), m.nrows());
    for (k, &sk) in s
        .iter()
        .enumerate()
        .filter(|(k, &sk)| sk > tol && *k < u.ncols())
    {
        p += v.column(k) * u.column(k).transpose() / sk;
    }
    Ok(JMat::from_values(&p))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A(x) = [[3x, 0], [0, 0]] (rank 1) at x = 2, one variable of order 2.
    fn rank_one() -> JMat {
        let x = Jet2::var(2.0, 0, 1, 2);
        let z = Jet2::c(0.0);
        JMat {
            rows: 2,
            cols: 2,
            data: vec![x.scale(3.0), z.clone(), z.clone(), z],
        }
    }

    #[test]
    fn the_norm_of_a_rank_deficient_matrix_has_the_derivative_of_its_largest_singular_value() {
        let n = norm(&rank_one(), false, 0).expect("σ_max = 6 is simple");
        // ‖A‖₂ = 3x: value 6, derivative 3, second derivative 0 (tolerance: rounding).
        assert!(
            (n.v - 6.0).abs() < 1e-12 && (n.g[0] - 3.0).abs() < 1e-12,
            "{n:?}"
        );
        assert!(n.h[0].abs() < 1e-9, "{n:?}");
        // Every singular value, the zero one included, has no derivative.
        assert!(svd(&rank_one(), 0).is_err());
    }

    #[test]
    fn a_repeated_largest_singular_value_still_has_no_derivative() {
        let x = Jet2::var(2.0, 0, 1, 1);
        let a = JMat {
            rows: 2,
            cols: 2,
            data: vec![x.clone(), Jet2::c(0.0), Jet2::c(0.0), x],
        };
        let e = norm(&a, false, 0).expect_err("σ1 = σ2 = 2");
        assert!(e.message.contains("repeated"), "{}", e.message);
    }
}
