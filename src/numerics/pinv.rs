//! The generalized inverses of redundancy resolution, rank-aware (by SVD), so that
//! singular and algorithmically singular Jacobians give the minimum-norm least-squares
//! answer the course asks for instead of failing; and the damped and weighted forms.

use super::spd::inv_sqrt_spd;
use super::svd::jacobi;
use nalgebra::{DMatrix, DVector};

/// Singular values at or below `RANK_TOLERANCE · max(1, σ_max)` count as zero: the
/// course's numbers are O(1), and a product like J₂P₁ that is zero in exact arithmetic
/// comes out near 1e−17 (see 21.04.14-ex2).
pub const RANK_TOLERANCE: f64 = 1e-10;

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
    let svd = jacobi(j);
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

/// Weighted pseudoinverse `J_W# = W^{-1/2} (J W^{-1/2})#`, equal to
/// `W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹` when J has full row rank and defined for any rank: the q̇ that
/// minimizes ½ q̇ᵀ W q̇ among the least-squares solutions of J q̇ = b.
/// See: Robotics 2, 11 Jun 2021, Ex. 1.
pub fn weighted(j: &DMatrix<f64>, w: &DMatrix<f64>) -> (DMatrix<f64>, usize) {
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

/// Weighted (and damped) pseudoinverse J_W# = W⁻¹Jᵀ(J W⁻¹ Jᵀ + λ² I)⁻¹.
pub fn weighted_damped_closed_form(
    j: &DMatrix<f64>,
    w_inv: &DMatrix<f64>,
    lambda: f64,
) -> Option<DMatrix<f64>> {
    let m = j.nrows();
    let a = j * w_inv * j.transpose() + DMatrix::identity(m, m) * (lambda * lambda);
    let inv = a.try_inverse()?;
    Some(w_inv * j.transpose() * inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weighted_pinv_matches_the_closed_form_and_the_official_numbers() {
        // See: Robotics 2, 11 Jun 2021, Ex. 1 (J = [[1,2,3],[4,5,6]], W = diag(7,8,9)).
        let j = DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let w = DMatrix::from_diagonal(&DVector::from_vec(vec![7.0, 8.0, 9.0]));
        let (jw, rank) = weighted(&j, &w);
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
        let (jw, rank) = weighted(&js, &w);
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
