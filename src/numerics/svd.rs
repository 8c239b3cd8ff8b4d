//! Singular values by a one-sided Jacobi SVD, accurate on the rank-deficient products
//! of redundancy resolution (J₂P₁), and the smallest singular value σ_min that measures
//! the distance of a Jacobian from a singularity.

use nalgebra::{DMatrix, DVector};

/// A one-sided Jacobi (Hestenes) SVD: rotations of the columns of A until they are
/// orthogonal, `A V = [σ_1 u_1 … σ_n u_n]`. Slower than bidiagonalization but accurate
/// for the rank-deficient products (J₂P₁) of task priority, where nalgebra's SVD was
/// found to lose 1e−4 of ‖A A# A − A‖ on a 2×4 rank-one matrix.
/// Returns (σ_j, u_j, v_j) for every column j, unsorted.
pub(crate) fn jacobi(a: &DMatrix<f64>) -> Vec<(f64, DVector<f64>, DVector<f64>)> {
    let n = a.ncols();
    let mut g = a.clone();
    let mut v = DMatrix::<f64>::identity(n, n);
    for _sweep in 0..60 {
        let mut rotated = false;
        for p in 0..n {
            for q in p + 1..n {
                let alpha = g.column(p).norm_squared();
                let beta = g.column(q).norm_squared();
                let gamma = g.column(p).dot(&g.column(q));
                if gamma.abs() <= 1e-15 * (alpha * beta).sqrt() || gamma == 0.0 {
                    continue;
                }
                rotated = true;
                let zeta = (beta - alpha) / (2.0 * gamma);
                let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = c * t;
                for m in [&mut g, &mut v] {
                    let (cp, cq) = (m.column(p).clone_owned(), m.column(q).clone_owned());
                    m.set_column(p, &(&cp * c - &cq * s));
                    m.set_column(q, &(&cp * s + &cq * c));
                }
            }
        }
        if !rotated {
            break;
        }
    }
    (0..n)
        .map(|j| {
            let sigma = g.column(j).norm();
            let u = if sigma > 0.0 {
                g.column(j) / sigma
            } else {
                DVector::zeros(a.nrows())
            };
            (sigma, u, v.column(j).clone_owned())
        })
        .collect()
}

/// Singular values of J, largest first (min(m, n) of them).
pub fn singular_values(j: &DMatrix<f64>) -> Vec<f64> {
    let (m, n) = j.shape();
    if m == 0 || n == 0 {
        return Vec::new();
    }
    let a = if n > m { j.transpose() } else { j.clone() };
    let mut s: Vec<f64> = jacobi(&a).into_iter().map(|x| x.0).collect();
    s.sort_by(|a, b| b.total_cmp(a));
    s.truncate(m.min(n));
    s
}

/// The smallest singular value σ_min(J) (0 for an empty matrix).
pub fn sigma_min(j: &DMatrix<f64>) -> f64 {
    singular_values(j).last().copied().unwrap_or(0.0)
}

/// Smallest and largest singular values (∞ and 0 for an empty matrix), from the same
/// Jacobi SVD as [`sigma_min`].
pub fn singular_range(j: &DMatrix<f64>) -> (f64, f64) {
    let s = singular_values(j);
    (
        s.iter().copied().fold(f64::INFINITY, f64::min),
        s.iter().copied().fold(0.0, f64::max),
    )
}
