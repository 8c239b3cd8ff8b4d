//! The closed loop at a numeric instance: the state matrix and its eigenvalues, and the
//! step response by fixed-step RK4 (one step function, one driver).
//!
//! State x = (q, q̇, z): q̈ = M̄⁻¹(b + B K_I z − D̄ q̇ − K̄ q), ż = r_I − C_I q − C_vI q̇,
//! so ẋ = A x + c.

use super::model::{at, Instance, Loop};
use nalgebra::{DMatrix, DVector};

/// ẋ = A x + c at an instance.
pub struct StateSpace {
    pub a: DMatrix<f64>,
    pub c: DVector<f64>,
    pub n: usize,
}

/// Evaluates the loop; None when a symbol has no value or M̄ is singular there.
pub fn state_space(lp: &Loop, inst: &Instance) -> Option<StateSpace> {
    let n = lp.n;
    let ni = lp.integrators.len();
    let num = |m: &[Vec<crate::symbolic::Expr>]| -> Option<DMatrix<f64>> {
        let mut out = DMatrix::zeros(n, n);
        for i in 0..n {
            for j in 0..n {
                out[(i, j)] = at(&m[i][j], inst)?;
            }
        }
        Some(out)
    };
    let (m, d, k) = (num(&lp.m)?, num(&lp.d)?, num(&lp.k)?);
    let m_inv = m.try_inverse()?;
    let mut bvec = DVector::zeros(n);
    for i in 0..n {
        bvec[i] = at(&lp.b[i].num, inst)? / at(&lp.b[i].den, inst)?;
    }
    let size = 2 * n + ni;
    let mut a = DMatrix::zeros(size, size);
    let mut c = DVector::zeros(size);
    let mk = -(&m_inv * &k);
    let md = -(&m_inv * &d);
    let mb = &m_inv * &bvec;
    for i in 0..n {
        a[(i, n + i)] = 1.0;
        for j in 0..n {
            a[(n + i, j)] = mk[(i, j)];
            a[(n + i, n + j)] = md[(i, j)];
        }
        c[n + i] = mb[i];
    }
    for (l, it) in lp.integrators.iter().enumerate() {
        let ki = at(&it.ki, inst)?;
        for i in 0..n {
            a[(n + i, 2 * n + l)] = m_inv[(i, it.actuator)] * ki;
            a[(2 * n + l, i)] = -at(&it.c[i], inst)?;
            a[(2 * n + l, n + i)] = -at(&it.cv[i], inst)?;
        }
        c[2 * n + l] = at(&it.r.num, inst)? / at(&it.r.den, inst)?;
    }
    Some(StateSpace { a, c, n })
}

/// Eigenvalues (re, im), sorted by real part then imaginary part.
pub fn eigenvalues(ss: &StateSpace) -> Vec<(f64, f64)> {
    // The QR iteration does not terminate on non-finite entries: report NaN instead.
    // Scaling by the largest entry keeps huge (but finite) gains well conditioned.
    let scale = ss.a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if !scale.is_finite() {
        return vec![(f64::NAN, f64::NAN); ss.a.nrows()];
    }
    let scale = if scale > 0.0 { scale } else { 1.0 };
    let mut ev: Vec<(f64, f64)> = (&ss.a / scale)
        .complex_eigenvalues()
        .iter()
        .map(|z| (z.re * scale, z.im * scale))
        .collect();
    ev.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
    ev
}

/// One RK4 step of ẋ = A x + c.
pub fn rk4_step(ss: &StateSpace, x: &DVector<f64>, h: f64) -> DVector<f64> {
    let f = |x: &DVector<f64>| &ss.a * x + &ss.c;
    let k1 = f(x);
    let k2 = f(&(x + &k1 * (h / 2.0)));
    let k3 = f(&(x + &k2 * (h / 2.0)));
    let k4 = f(&(x + &k3 * h));
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

/// The response from rest at the origin over [0, duration]: times and states (at most
/// ~2000 stored samples).
pub fn simulate(ss: &StateSpace, duration: f64, h: f64) -> (Vec<f64>, Vec<DVector<f64>>) {
    let steps = (duration / h).ceil().max(1.0) as usize;
    let h = duration / steps as f64;
    let every = (steps / 2000).max(1);
    let mut x = DVector::zeros(ss.a.nrows());
    let (mut ts, mut xs) = (vec![0.0], vec![x.clone()]);
    for k in 1..=steps {
        x = rk4_step(ss, &x, h);
        if k % every == 0 || k == steps {
            ts.push(k as f64 * h);
            xs.push(x.clone());
        }
    }
    (ts, xs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_matches_the_exponential_of_a_damped_oscillator() {
        // q̈ + 2 q̇ + 5 q = 5: q(t) = 1 − e^{−t}(cos 2t + ½ sin 2t).
        let ss = StateSpace {
            a: DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -5.0, -2.0]),
            c: DVector::from_vec(vec![0.0, 5.0]),
            n: 1,
        };
        let (ts, xs) = simulate(&ss, 3.0, 1e-3);
        let t = *ts.last().unwrap();
        let exact = 1.0 - (-t).exp() * ((2.0 * t).cos() + 0.5 * (2.0 * t).sin());
        assert!((xs.last().unwrap()[0] - exact).abs() < 1e-9);
        let ev = eigenvalues(&ss);
        assert!((ev[0].0 + 1.0).abs() < 1e-12 && (ev[0].1 + 2.0).abs() < 1e-12);
    }
}
