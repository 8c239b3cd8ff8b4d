//! The generalized inverses of redundancy resolution, rank-aware (by SVD), so that
//! singular and algorithmically singular Jacobians give the minimum-norm least-squares
//! answer the course asks for instead of failing.

use nalgebra::{DMatrix, DVector};

/// Singular values at or below `RANK_TOLERANCE · max(1, σ_max)` count as zero: the
/// course's numbers are O(1), and a product like J₂P₁ that is zero in exact arithmetic
/// comes out near 1e−17 (see 21.04.14-ex2).
pub const RANK_TOLERANCE: f64 = 1e-10;

/// A one-sided Jacobi (Hestenes) SVD: rotations of the columns of A until they are
/// orthogonal, `A V = [σ_1 u_1 … σ_n u_n]`. Slower than bidiagonalization but accurate
/// for the rank-deficient products (J₂P₁) of task priority, where nalgebra's SVD was
/// found to lose 1e−4 of ‖A A# A − A‖ on a 2×4 rank-one matrix.
/// Returns (σ_j, u_j, v_j) for every column j, unsorted.
fn jacobi_svd(a: &DMatrix<f64>) -> Vec<(f64, DVector<f64>, DVector<f64>)> {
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

/// Moore–Penrose pseudoinverse J# (n×m) by SVD, and the rank of J.
pub fn pinv(j: &DMatrix<f64>) -> (DMatrix<f64>, usize) {
    let (m, n) = j.shape();
    if m == 0 || n == 0 {
        return (DMatrix::zeros(n, m), 0);
    }
    // Orthogonalize the shorter side: J# = ((Jᵀ)#)ᵀ.
    if n > m {
        let (p, r) = pinv(&j.transpose());
        return (p.transpose(), r);
    }
    let svd = jacobi_svd(j);
    let smax = svd.iter().map(|s| s.0).fold(0.0, f64::max);
    let eps = RANK_TOLERANCE * smax.max(1.0);
    let mut p = DMatrix::zeros(n, m);
    let mut rank = 0;
    for (sigma, u, v) in &svd {
        if *sigma > eps {
            rank += 1;
            p += v * u.transpose() / *sigma;
        }
    }
    (p, rank)
}

/// Singular values of J, largest first (min(m, n) of them).
pub fn singular_values(j: &DMatrix<f64>) -> Vec<f64> {
    let (m, n) = j.shape();
    if m == 0 || n == 0 {
        return Vec::new();
    }
    let a = if n > m { j.transpose() } else { j.clone() };
    let mut s: Vec<f64> = jacobi_svd(&a).into_iter().map(|x| x.0).collect();
    s.sort_by(|a, b| b.total_cmp(a));
    s.truncate(m.min(n));
    s
}

/// The smallest singular value σ_min(J) (0 for an empty matrix).
pub fn sigma_min(j: &DMatrix<f64>) -> f64 {
    singular_values(j).last().copied().unwrap_or(0.0)
}

/// `W^{-1/2}` of a symmetric positive definite W (eigen-decomposition).
pub fn inv_sqrt_spd(w: &DMatrix<f64>) -> DMatrix<f64> {
    let e = w.clone().symmetric_eigen();
    let d = DMatrix::from_diagonal(&e.eigenvalues.map(|l| 1.0 / l.sqrt()));
    &e.eigenvectors * d * e.eigenvectors.transpose()
}

/// Weighted pseudoinverse `J_W# = W^{-1/2} (J W^{-1/2})#`, equal to
/// `W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹` when J has full row rank and defined for any rank: the q̇ that
/// minimizes ½ q̇ᵀ W q̇ among the least-squares solutions of J q̇ = b.
/// See: Robotics 2, 11 Jun 2021, Ex. 1.
pub fn weighted_pinv(j: &DMatrix<f64>, w: &DMatrix<f64>) -> (DMatrix<f64>, usize) {
    let s = inv_sqrt_spd(w);
    let (p, rank) = pinv(&(j * &s));
    (&s * p, rank)
}

/// Damped least-squares inverse `J_DLS = Jᵀ(J Jᵀ + μ² I)⁻¹`.
pub fn damped(j: &DMatrix<f64>, mu: f64) -> Option<DMatrix<f64>> {
    let m = j.nrows();
    let a = j * j.transpose() + DMatrix::identity(m, m) * (mu * mu);
    Some(j.transpose() * a.try_inverse()?)
}

/// The task error damped least squares leaves, in closed form:
/// `e = b − J J_DLS b = μ² (J Jᵀ + μ² I)⁻¹ b`.
pub fn damped_error(j: &DMatrix<f64>, mu: f64, b: &DVector<f64>) -> Option<DVector<f64>> {
    let m = j.nrows();
    let a = j * j.transpose() + DMatrix::identity(m, m) * (mu * mu);
    Some(a.try_inverse()? * b * (mu * mu))
}

/// The smallest and largest eigenvalues of a symmetric W and the unit eigenvector of
/// the smallest; `None` for an empty or non-finite W.
pub fn eigen_range(w: &DMatrix<f64>) -> Option<(f64, f64, DVector<f64>)> {
    if w.is_empty() || w.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let e = w.clone().symmetric_eigen();
    let (k, lmin) = e
        .eigenvalues
        .iter()
        .copied()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let lmax = e
        .eigenvalues
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    Some((lmin, lmax, e.eigenvectors.column(k).clone_owned()))
}

/// Whether W is symmetric positive definite.
pub fn is_spd(w: &DMatrix<f64>) -> bool {
    let asym = (w - w.transpose()).abs().max();
    asym <= 1e-12 * w.abs().max().max(1.0) && w.clone().cholesky().is_some()
}

/// Rows stacked: `[A; B; ...]`.
pub fn stack_rows(blocks: &[&DMatrix<f64>], ncols: usize) -> DMatrix<f64> {
    let rows: usize = blocks.iter().map(|b| b.nrows()).sum();
    let mut out = DMatrix::zeros(rows, ncols);
    let mut r = 0;
    for b in blocks {
        out.view_mut((r, 0), (b.nrows(), ncols)).copy_from(b);
        r += b.nrows();
    }
    out
}

/// Vectors stacked.
pub fn stack_vecs(blocks: &[&DVector<f64>]) -> DVector<f64> {
    DVector::from_iterator(
        blocks.iter().map(|b| b.len()).sum(),
        blocks.iter().flat_map(|b| b.iter().copied()),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weighted_pinv_matches_the_closed_form_and_the_official_numbers() {
        // See: Robotics 2, 11 Jun 2021, Ex. 1 (J = [[1,2,3],[4,5,6]], W = diag(7,8,9)).
        let j = DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let w = DMatrix::from_diagonal(&DVector::from_vec(vec![7.0, 8.0, 9.0]));
        let (jw, rank) = weighted_pinv(&j, &w);
        assert_eq!(rank, 2);
        let wi = w.clone().try_inverse().unwrap();
        let closed = &wi * j.transpose() * (&j * &wi * j.transpose()).try_inverse().unwrap();
        assert!((&jw - &closed).abs().max() < 1e-12);
        let official = [[-0.9792, 0.4583], [-0.0417, 0.0833], [0.6875, -0.2083]];
        for (i, row) in official.iter().enumerate() {
            for (k, v) in row.iter().enumerate() {
                assert!((jw[(i, k)] - v).abs() < 1e-4);
            }
        }
        // The singular case of the same exercise.
        let js = DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 3.0, 4.0, 8.0, 12.0]);
        let (jw, rank) = weighted_pinv(&js, &w);
        assert_eq!(rank, 1);
        let official = [[0.0051, 0.0205], [0.0090, 0.0358], [0.0119, 0.0477]];
        for (i, row) in official.iter().enumerate() {
            for (k, v) in row.iter().enumerate() {
                assert!((jw[(i, k)] - v).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn pinv_of_a_rank_one_wide_product_satisfies_the_penrose_identities() {
        // J₂P₁ of 12 Jun 2023, Ex. 2 (tip first): rank one.
        let a = DMatrix::from_row_slice(
            2,
            4,
            &[
                0.2309401076758503,
                -0.19999999999999987,
                -0.057735026918962644,
                -0.057735026918962644,
                0.13333333333333303,
                -0.11547005383792563,
                -0.03333333333333323,
                -0.03333333333333323,
            ],
        );
        let (p, rank) = pinv(&a);
        assert_eq!(rank, 1);
        assert!((&a * &p * &a - &a).abs().max() < 1e-14);
        assert!((&p * &a * &p - &p).abs().max() < 1e-13);
        let ap = &a * &p;
        assert!((&ap - ap.transpose()).abs().max() < 1e-14);
        let pa = &p * &a;
        assert!((&pa - pa.transpose()).abs().max() < 1e-14);
    }

    #[test]
    fn damped_least_squares_tends_to_the_pseudoinverse_and_its_error_is_the_closed_form() {
        let j = DMatrix::from_row_slice(2, 3, &[-1.0, -1.0, -0.5, -0.366, -0.866, -0.866]);
        let b = DVector::from_vec(vec![2.0, 1.0]);
        let (p, _) = pinv(&j);
        let mut last = f64::INFINITY;
        for mu in [1e-1, 1e-2, 1e-3, 1e-4] {
            let d = damped(&j, mu).unwrap();
            let gap = (&d - &p).abs().max();
            assert!(gap < last, "‖J_DLS − J#‖ shrinks as μ → 0");
            last = gap;
            let e = &b - &j * (&d * &b);
            let closed = damped_error(&j, mu, &b).unwrap();
            assert!((e - closed).norm() < 1e-12);
        }
        assert!(last < 1e-6);
    }
}
