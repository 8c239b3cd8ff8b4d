//! Box-constrained least squares in closed form: the weighted minimum-norm split of one
//! load among bounded shares (water filling).

/// min Σ w_k τ_k² subject to Σ σ_k τ_k = b and |τ_k| ≤ U_k: τ_k = σ_k clamp(λ/w_k, ±U_k),
/// with λ found by saturating, one at a time, the entries that exceed their bound.
/// `None` when |b| > Σ U_k or b is not finite.
pub fn water_fill(b: f64, signs: &[f64], bounds: &[f64], weights: &[f64]) -> Option<Vec<f64>> {
    let n = signs.len();
    if !b.is_finite() || b.abs() > bounds.iter().sum::<f64>() * (1.0 + 1e-12) {
        return None;
    }
    let mut saturated: Vec<Option<f64>> = vec![None; n];
    loop {
        let fixed: f64 = saturated.iter().flatten().sum();
        let inv_w: f64 = (0..n)
            .filter(|&k| saturated[k].is_none())
            .map(|k| 1.0 / weights[k])
            .sum();
        let lambda = if inv_w > 0.0 {
            (b - fixed) / inv_w
        } else {
            0.0
        };
        let mut changed = false;
        for k in 0..n {
            if saturated[k].is_none() && (lambda / weights[k]).abs() > bounds[k] {
                saturated[k] = Some(bounds[k] * lambda.signum());
                changed = true;
            }
        }
        if !changed {
            // y_k = σ_k τ_k is the share of the axis load; τ_k = σ_k y_k.
            return Some(
                (0..n)
                    .map(|k| signs[k] * saturated[k].unwrap_or(lambda / weights[k]))
                    .collect(),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unsaturated_load_is_shared_by_the_weights() {
        // See: Robotics 2, 4 Feb 2021, Ex. 2, eq. (9): τ_A2 = −τ_B2 = G/2.
        let t = water_fill(78.48, &[1.0, -1.0], &[100.0, 100.0], &[1.0, 1.0]).unwrap();
        assert!((t[0] - 39.24).abs() < 1e-12 && (t[1] + 39.24).abs() < 1e-12);
        let t = water_fill(3.0, &[1.0, 1.0], &[10.0, 10.0], &[1.0, 2.0]).unwrap();
        assert!((t[0] - 2.0).abs() < 1e-12 && (t[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_saturated_share_moves_to_the_others() {
        let t = water_fill(10.0, &[1.0, 1.0], &[3.0, 10.0], &[1.0, 1.0]).unwrap();
        assert_eq!(t, vec![3.0, 7.0]);
        assert!(water_fill(14.0, &[1.0, 1.0], &[3.0, 10.0], &[1.0, 1.0]).is_none());
    }

    #[test]
    fn water_fill_is_the_constrained_minimum() {
        // Against a brute-force scan of the one-dimensional feasible segment.
        let (b, u, w) = (7.0, [2.0, 6.0], [1.0, 3.0]);
        let t = water_fill(b, &[1.0, -1.0], &u, &w).unwrap();
        let cost = |x: f64, y: f64| w[0] * x * x + w[1] * y * y;
        let mut best = f64::INFINITY;
        for i in 0..=200_000 {
            let x = -u[0] + 2.0 * u[0] * i as f64 / 200_000.0;
            let y = x - b; // x − y = b
            if y.abs() <= u[1] {
                best = best.min(cost(x, y));
            }
        }
        // Tolerance: the scan's step 2e-5 changes the cost by O(1e-4).
        assert!((cost(t[0], t[1]) - best).abs() < 1e-3);
        assert!((t[0] - t[1] - b).abs() < 1e-12);
    }
}
