//! An adaptive, error-controlled integrator for ẏ = f(t, y): the explicit Runge–Kutta
//! pair of Dormand and Prince, order 5 with an embedded order-4 error estimate
//! ("DOPRI5", seven stages, first-same-as-last).
//!
//! [`Dopri5::step`] advances one accepted step (retrying rejected ones with a smaller h);
//! the caller owns the loop, the horizon, the stop conditions and the history.
//!
//! Step control as in Hairer, Nørsett, Wanner, *Solving ODEs I*, §II.4: the local error
//! estimate `err = ‖(y5 − y4)_i / (atol + rtol·max(|y_i|, |y_new,i|))‖_RMS` must be ≤ 1;
//! the next step is `h·min(5, max(0.2, 0.9·err^(−1/5)))` (no growth right after a
//! rejection). The initial step follows the same book's heuristic (§II.4, "starting step
//! size"). Coefficients: Dormand & Prince, J. Comp. Appl. Math. 6 (1980), Table 2.
//! We write our own (about 150 lines) rather than take a crate: the robot right-hand
//! side is a closure over preallocated buffers, and we need per-step access to the state
//! for monitoring and stop conditions, which this small loop gives directly.

use std::fmt;

/// Relative and absolute local error tolerances (per component, mixed test).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    pub rtol: f64,
    pub atol: f64,
}

/// Why the integration could not go on.
#[derive(Debug, Clone, PartialEq)]
pub enum OdeError {
    /// The step size fell below the resolution of t: the solution is (nearly) singular
    /// or the tolerance is too tight for f64.
    StepTooSmall { t: f64, h: f64 },
    /// f returned a non-finite value.
    NonFinite { t: f64 },
}

impl fmt::Display for OdeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OdeError::StepTooSmall { t, h } => write!(
                f,
                "the integrator step fell to h = {h:.3e} s at t = {t:.6} s (the motion is \
                 stiff or singular there, or the tolerance is too tight)"
            ),
            OdeError::NonFinite { t } => {
                write!(f, "the state became non-finite at t = {t:.6} s")
            }
        }
    }
}

impl std::error::Error for OdeError {}

/// Counters of an integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    pub accepted: usize,
    pub rejected: usize,
    /// Evaluations of f.
    pub evaluations: usize,
}

// Dormand–Prince 5(4) tableau.
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    // The 5th-order weights b (FSAL: stage 7 is f at the new point).
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// b − b̂ (5th-order minus 4th-order weights), for the error estimate.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// The integrator state: time, solution, its derivative (FSAL), the next step size,
/// and scratch for the stages. Allocates only in [`Dopri5::new`].
#[derive(Debug, Clone)]
pub struct Dopri5 {
    pub t: f64,
    pub y: Vec<f64>,
    /// f(t, y) at the current point.
    pub dy: Vec<f64>,
    /// The step size the next attempt starts from.
    pub h: f64,
    pub tol: Tolerances,
    /// Upper bound on the step (∞ when unbounded).
    pub max_step: f64,
    pub stats: Stats,
    k: [Vec<f64>; 7],
    y_stage: Vec<f64>,
    y_new: Vec<f64>,
}

impl Dopri5 {
    /// Starts at (t0, y0); evaluates f twice to choose the first step (≤ `max_step`).
    pub fn new<F>(
        f: &mut F,
        t0: f64,
        y0: &[f64],
        tol: Tolerances,
        max_step: f64,
    ) -> Result<Self, OdeError>
    where
        F: FnMut(f64, &[f64], &mut [f64]),
    {
        let n = y0.len();
        let mut s = Dopri5 {
            t: t0,
            y: y0.to_vec(),
            dy: vec![0.0; n],
            h: 0.0,
            tol,
            max_step,
            stats: Stats::default(),
            k: std::array::from_fn(|_| vec![0.0; n]),
            y_stage: vec![0.0; n],
            y_new: vec![0.0; n],
        };
        f(t0, &s.y, &mut s.dy);
        s.stats.evaluations += 1;
        if s.dy.iter().any(|x| !x.is_finite()) {
            return Err(OdeError::NonFinite { t: t0 });
        }
        s.h = s.initial_step(f).min(max_step);
        Ok(s)
    }

    fn scale(&self, a: f64, b: f64) -> f64 {
        self.tol.atol + self.tol.rtol * a.abs().max(b.abs())
    }

    /// Hairer's starting step: h0 = 0.01 ‖y0‖/‖f0‖, one Euler step, then
    /// h1 = (0.01 / max(‖f0‖, ‖f1 − f0‖/h0))^(1/5), h = min(100 h0, h1).
    fn initial_step<F: FnMut(f64, &[f64], &mut [f64])>(&mut self, f: &mut F) -> f64 {
        let n = self.y.len().max(1) as f64;
        let rms = |v: &mut dyn Iterator<Item = f64>| (v.map(|x| x * x).sum::<f64>() / n).sqrt();
        let d0 = rms(&mut (0..self.y.len()).map(|i| self.y[i] / self.scale(self.y[i], 0.0)));
        let d1 = rms(&mut (0..self.y.len()).map(|i| self.dy[i] / self.scale(self.y[i], 0.0)));
        let h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        for i in 0..self.y.len() {
            self.y_stage[i] = self.y[i] + h0 * self.dy[i];
        }
        let mut f1 = std::mem::take(&mut self.k[1]);
        f(self.t + h0, &self.y_stage, &mut f1);
        self.stats.evaluations += 1;
        let d2 =
            rms(&mut (0..self.y.len()).map(|i| (f1[i] - self.dy[i]) / self.scale(self.y[i], 0.0)))
                / h0;
        self.k[1] = f1;
        let h1 = if d1.max(d2) <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / d1.max(d2)).powf(0.2)
        };
        let h = (100.0 * h0).min(h1);
        if h.is_finite() && h > 0.0 {
            h
        } else {
            1e-6
        }
    }

    /// Advances one accepted step, never past `t_end` (the last step is shortened to land
    /// on it). Returns the step taken.
    pub fn step<F>(&mut self, f: &mut F, t_end: f64) -> Result<f64, OdeError>
    where
        F: FnMut(f64, &[f64], &mut [f64]),
    {
        let mut reject = false;
        loop {
            let mut h = self.h.min(self.max_step);
            let last = self.t + h >= t_end;
            if last {
                h = t_end - self.t;
            }
            if h <= 1e-14 * self.t.abs().max(1.0) {
                return Err(OdeError::StepTooSmall { t: self.t, h });
            }
            self.stages(f, h);
            let (err, finite) = self.error_norm(h);
            if !finite || !err.is_finite() {
                self.stats.rejected += 1;
                self.h = h * 0.2;
                if self.h <= 1e-14 * self.t.abs().max(1.0) {
                    return Err(OdeError::NonFinite { t: self.t });
                }
                reject = true;
                continue;
            }
            let fac = (0.9 * err.powf(-0.2)).clamp(0.2, 5.0);
            if err <= 1.0 {
                self.stats.accepted += 1;
                self.t = if last { t_end } else { self.t + h };
                std::mem::swap(&mut self.y, &mut self.y_new);
                self.dy.copy_from_slice(&self.k[6]);
                let fac = if reject { fac.min(1.0) } else { fac };
                // Keep the proposal from the full step, not a shortened last one.
                self.h = if last { self.h.max(h * fac) } else { h * fac };
                return Ok(h);
            }
            self.stats.rejected += 1;
            reject = true;
            self.h = h * fac.min(1.0);
        }
    }

    /// The Dormand–Prince stages k_s = f(t + c_s h, y + h Σ_j a_sj k_j), s = 2..7 (k_1
    /// is the last accepted derivative; stage 7 is at the 5th-order solution y_new).
    fn stages<F>(&mut self, f: &mut F, h: f64)
    where
        F: FnMut(f64, &[f64], &mut [f64]),
    {
        let n = self.y.len();
        self.k[0].copy_from_slice(&self.dy);
        for s in 1..7 {
            for i in 0..n {
                let mut acc = 0.0;
                for (j, a) in A[s].iter().enumerate().take(s) {
                    acc += a * self.k[j][i];
                }
                self.y_stage[i] = self.y[i] + h * acc;
            }
            if s == 6 {
                // Stage 7 is evaluated at the 5th-order solution itself.
                self.y_new.copy_from_slice(&self.y_stage);
            }
            f(self.t + C[s] * h, &self.y_stage, &mut self.k[s]);
            self.stats.evaluations += 1;
        }
    }

    /// The scaled RMS norm of the embedded error estimate h Σ_j e_j k_j, and whether the
    /// new solution and its derivative are finite.
    fn error_norm(&self, h: f64) -> (f64, bool) {
        let n = self.y.len();
        let mut err = 0.0;
        let mut finite = true;
        for i in 0..n {
            let mut e = 0.0;
            for (j, ej) in E.iter().enumerate() {
                e += ej * self.k[j][i];
            }
            let sc = self.scale(self.y[i], self.y_new[i]);
            let r = h * e / sc;
            err += r * r;
            finite &= self.y_new[i].is_finite() && self.k[6][i].is_finite();
        }
        ((err / n.max(1) as f64).sqrt(), finite)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Integrates to `t_end`, checking `exact` at every accepted step; returns the largest
    /// error relative to `scale` and the stats.
    fn run<F: FnMut(f64, &[f64], &mut [f64])>(
        mut f: F,
        y0: &[f64],
        t_end: f64,
        tol: Tolerances,
        exact: &dyn Fn(f64) -> Vec<f64>,
    ) -> (f64, Stats) {
        let mut s = Dopri5::new(&mut f, 0.0, y0, tol, f64::INFINITY).unwrap();
        let mut worst = 0.0f64;
        while s.t < t_end {
            s.step(&mut f, t_end).unwrap();
            let e = exact(s.t);
            for (a, b) in s.y.iter().zip(&e) {
                worst = worst.max((a - b).abs());
            }
        }
        assert_eq!(s.t, t_end);
        (worst, s.stats)
    }

    #[test]
    fn coefficients_are_consistent() {
        for (s, row) in A.iter().enumerate() {
            let sum: f64 = row.iter().sum();
            assert!((sum - C[s]).abs() < 1e-15, "row {s}");
        }
        // Both weight vectors sum to 1, so E sums to 0.
        assert!(E.iter().sum::<f64>().abs() < 1e-16);
        // Order conditions of the 5th-order weights: Σ b c^k = 1/(k+1), k = 0..4.
        for k in 0..5 {
            let s: f64 = (0..6).map(|j| A[6][j] * C[j].powi(k)).sum();
            assert!((s - 1.0 / (k as f64 + 1.0)).abs() < 1e-15, "k = {k}");
        }
    }

    #[test]
    fn exponential_decay_within_tolerance() {
        // ẏ = −k y, y = e^(−k t). With rtol = 1e-10 the global error stays within
        // 10·rtol of the (unit) initial value over 5 time constants.
        let k = 2.0;
        let tol = Tolerances {
            rtol: 1e-10,
            atol: 1e-14,
        };
        let (err, st) = run(
            |_, y, dy| dy[0] = -k * y[0],
            &[1.0],
            5.0 / k * 2.0,
            tol,
            &|t| vec![(-k * t).exp()],
        );
        assert!(err <= 10.0 * tol.rtol, "error {err:e}, {st:?}");
        assert!(st.accepted < 400, "{st:?}");
    }

    #[test]
    fn harmonic_oscillator_within_tolerance() {
        // ẍ = −ω² x, x(0) = 1, ẋ(0) = 0: x = cos ωt, ẋ = −ω sin ωt, for 10 periods.
        // Global error grows about linearly with the number of periods: bound 100·rtol·ω.
        let w = 3.0;
        let tol = Tolerances {
            rtol: 1e-9,
            atol: 1e-12,
        };
        let t_end = 10.0 * 2.0 * std::f64::consts::PI / w;
        let (err, st) = run(
            |_, y, dy| {
                dy[0] = y[1];
                dy[1] = -w * w * y[0];
            },
            &[1.0, 0.0],
            t_end,
            tol,
            &|t| vec![(w * t).cos(), -w * (w * t).sin()],
        );
        assert!(err <= 100.0 * tol.rtol * w, "error {err:e}, {st:?}");
    }

    #[test]
    fn tighter_tolerance_gives_smaller_error() {
        let f = |_: f64, y: &[f64], dy: &mut [f64]| {
            dy[0] = y[1];
            dy[1] = -y[0];
        };
        let exact = |t: f64| vec![t.cos(), -t.sin()];
        let tol = |r: f64| Tolerances { rtol: r, atol: r };
        let (e6, s6) = run(f, &[1.0, 0.0], 20.0, tol(1e-6), &exact);
        let (e10, s10) = run(f, &[1.0, 0.0], 20.0, tol(1e-10), &exact);
        assert!(e10 < e6 * 1e-2, "{e6:e} {e10:e}");
        // Fifth order: 10⁴ in tolerance costs about 10^(4/5) ≈ 6.3 times the steps.
        let ratio = s10.accepted as f64 / s6.accepted as f64;
        assert!((4.0..10.0).contains(&ratio), "{ratio}");
    }

    #[test]
    fn max_step_is_respected_and_last_step_lands_on_the_end() {
        let mut f = |_: f64, _: &[f64], dy: &mut [f64]| dy[0] = 1.0;
        let tol = Tolerances {
            rtol: 1e-6,
            atol: 1e-9,
        };
        let mut s = Dopri5::new(&mut f, 0.0, &[0.0], tol, 0.3).unwrap();
        while s.t < 1.0 {
            let h = s.step(&mut f, 1.0).unwrap();
            assert!(h <= 0.3 + 1e-15);
        }
        assert_eq!(s.t, 1.0);
        assert!((s.y[0] - 1.0).abs() < 1e-14);
    }

    #[test]
    fn blow_up_is_reported() {
        // ẏ = y², y(0) = 1: y = 1/(1 − t) blows up at t = 1; the step collapses there.
        let mut f = |_: f64, y: &[f64], dy: &mut [f64]| dy[0] = y[0] * y[0];
        let tol = Tolerances {
            rtol: 1e-8,
            atol: 1e-8,
        };
        let mut s = Dopri5::new(&mut f, 0.0, &[1.0], tol, f64::INFINITY).unwrap();
        let mut out = Ok(0.0);
        while s.t < 2.0 && out.is_ok() {
            out = s.step(&mut f, 2.0);
        }
        let e = out.unwrap_err();
        match e {
            OdeError::StepTooSmall { t, .. } | OdeError::NonFinite { t } => {
                assert!((t - 1.0).abs() < 1e-6, "{t}")
            }
        }
    }
}
