//! Symmetric positive definite matrices: the test, the eigenvalue range, W^{-1/2}.

use nalgebra::{DMatrix, DVector};

/// Whether W is symmetric positive definite.
pub fn is_spd(w: &DMatrix<f64>) -> bool {
    let asym = (w - w.transpose()).abs().max();
    asym <= 1e-12 * w.abs().max().max(1.0) && w.clone().cholesky().is_some()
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

/// `W^{-1/2}` of a symmetric positive definite W (eigen-decomposition).
pub fn inv_sqrt_spd(w: &DMatrix<f64>) -> DMatrix<f64> {
    let e = w.clone().symmetric_eigen();
    let d = DMatrix::from_diagonal(&e.eigenvalues.map(|l| 1.0 / l.sqrt()));
    &e.eigenvectors * d * e.eigenvectors.transpose()
}
