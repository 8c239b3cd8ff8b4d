//! Truncated Taylor series in time ("jets"): order-3 arithmetic, so that a function
//! evaluated over jets gives its first three time derivatives exactly.
//!
//! A jet holds the Taylor coefficients `x(t) = c0 + c1 t + c2 t² + c3 t³`, so that
//! `ẋ = c1`, `ẍ = 2 c2`, `x⃛ = 6 c3` at t = 0.

use std::ops::{Add, Mul, Neg, Sub};

/// Order-3 Taylor coefficients of a scalar function of time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Jet(pub [f64; 4]);

impl Jet {
    pub fn constant(x: f64) -> Self {
        Jet([x, 0.0, 0.0, 0.0])
    }

    /// The value x(0).
    pub fn value(self) -> f64 {
        self.0[0]
    }

    /// The k-th time derivative at t = 0 (k ≤ 3): `k! c_k`.
    pub fn derivative(self, k: usize) -> f64 {
        [1.0, 1.0, 2.0, 6.0][k] * self.0[k]
    }

    /// `(sin x, cos x)`: with s' = c x', c' = −s x', `s_k = (1/k) Σ_j j x_j c_{k−j}`.
    pub fn sin_cos(self) -> (Jet, Jet) {
        let x = self.0;
        let (mut s, mut c) = ([0.0; 4], [0.0; 4]);
        (s[0], c[0]) = x[0].sin_cos();
        for k in 1..4 {
            let (mut sk, mut ck) = (0.0, 0.0);
            for j in 1..=k {
                sk += j as f64 * x[j] * c[k - j];
                ck -= j as f64 * x[j] * s[k - j];
            }
            s[k] = sk / k as f64;
            c[k] = ck / k as f64;
        }
        (Jet(s), Jet(c))
    }

    /// `√x` for x(0) > 0: `y_k = (x_k − Σ_{0<j<k} y_j y_{k−j}) / (2 y_0)`.
    pub fn sqrt(self) -> Jet {
        let x = self.0;
        let mut y = [0.0; 4];
        y[0] = x[0].sqrt();
        for k in 1..4 {
            let mut acc = x[k];
            for j in 1..k {
                acc -= y[j] * y[k - j];
            }
            y[k] = acc / (2.0 * y[0]);
        }
        Jet(y)
    }
}

impl Add for Jet {
    type Output = Jet;
    fn add(self, o: Jet) -> Jet {
        Jet(std::array::from_fn(|k| self.0[k] + o.0[k]))
    }
}

impl Sub for Jet {
    type Output = Jet;
    fn sub(self, o: Jet) -> Jet {
        Jet(std::array::from_fn(|k| self.0[k] - o.0[k]))
    }
}

impl Neg for Jet {
    type Output = Jet;
    fn neg(self) -> Jet {
        Jet(self.0.map(|x| -x))
    }
}

/// The Cauchy product, truncated at order 3.
impl Mul for Jet {
    type Output = Jet;
    fn mul(self, o: Jet) -> Jet {
        Jet(std::array::from_fn(|k| {
            (0..=k).map(|j| self.0[j] * o.0[k - j]).sum()
        }))
    }
}

impl Mul<Jet> for f64 {
    type Output = Jet;
    fn mul(self, o: Jet) -> Jet {
        Jet(o.0.map(|x| self * x))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sin_cos_match_the_derivatives_of_a_quadratic_angle() {
        // θ(t) = 0.3 + 2 t + 1.5 t²: d³ sin θ/dt³ at 0 = −cos θ θ̇³ − 3 sin θ θ̇ θ̈ + cos θ θ⃛.
        let th = Jet([0.3, 2.0, 1.5, 0.0]);
        let (s, c) = th.sin_cos();
        let (td, tdd) = (2.0, 3.0);
        let (s0, c0) = 0.3f64.sin_cos();
        assert!((s.derivative(1) - c0 * td).abs() < 1e-14);
        assert!((s.derivative(2) - (c0 * tdd - s0 * td * td)).abs() < 1e-14);
        assert!((s.derivative(3) - (-c0 * td.powi(3) - 3.0 * s0 * td * tdd)).abs() < 1e-13);
        assert!((c.derivative(1) + s0 * td).abs() < 1e-14);
    }

    #[test]
    fn sqrt_squares_back() {
        let x = Jet([2.0, 0.5, -0.3, 0.7]);
        let y = x.sqrt();
        let yy = y * y;
        for k in 0..4 {
            assert!((yy.0[k] - x.0[k]).abs() < 1e-14);
        }
    }
}
