//! Newton's method for square nonlinear systems.

use nalgebra::{DMatrix, DVector};

/// Newton's method for f(x) = target with a square Jacobian J(x), from `x0`:
/// `x ← x + J(x)⁻¹ e(x)` with the error `e = target − f(x)`, at most `max_iter` steps.
/// Returns x as soon as ‖e(x)‖ ≤ `tol`; after the last step, x when ‖e(x)‖ ≤ `accept`.
/// `None` when the Jacobian is missing or singular on the way, or x does not converge.
pub fn square(
    error: impl Fn(&DVector<f64>) -> DVector<f64>,
    jacobian: impl Fn(&DVector<f64>) -> Option<DMatrix<f64>>,
    x0: &DVector<f64>,
    (tol, accept): (f64, f64),
    max_iter: usize,
) -> Option<DVector<f64>> {
    let mut x = x0.clone();
    for _ in 0..max_iter {
        let e = error(&x);
        if e.norm() <= tol {
            return Some(x);
        }
        x += jacobian(&x)?.lu().solve(&e)?;
    }
    (error(&x).norm() <= accept).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_circle_and_a_line() {
        // x² + y² = 2, x − y = 0: (1, 1) from (2, 0.5).
        let f = |x: &DVector<f64>| DVector::from_vec(vec![x[0] * x[0] + x[1] * x[1], x[0] - x[1]]);
        let target = DVector::from_vec(vec![2.0, 0.0]);
        let jac = |x: &DVector<f64>| {
            Some(DMatrix::from_row_slice(
                2,
                2,
                &[2.0 * x[0], 2.0 * x[1], 1.0, -1.0],
            ))
        };
        let x0 = DVector::from_vec(vec![2.0, 0.5]);
        let x = square(|x| &target - f(x), jac, &x0, (1e-14, 1e-10), 50).unwrap();
        assert!((x[0] - 1.0).abs() < 1e-14 && (x[1] - 1.0).abs() < 1e-14);
    }

    #[test]
    fn a_singular_jacobian_gives_none() {
        let x0 = DVector::from_vec(vec![0.0]);
        let r = square(
            |x| DVector::from_vec(vec![1.0 - x[0] * x[0]]),
            |x| Some(DMatrix::from_element(1, 1, 2.0 * x[0])),
            &x0,
            (1e-14, 1e-10),
            50,
        );
        assert!(r.is_none());
    }
}
