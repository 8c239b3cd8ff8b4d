//! The closed loop at a numeric instance: the state matrix, its eigenvalues and their
//! verdict, the exact Routh count at the instance, and the step response by fixed-step
//! RK4 ([`super::rk4`]) that stops when the state diverges.
//!
//! State x = (q, q̇, z): q̈ = M̄⁻¹(b + B K_I z − D̄ q̇ − K̄ q), ż = r_I − C_I q − C_vI q̇,
//! so ẋ = A x + c.
//!
//! Stability at the instance has four answers: asymptotically stable (every Re λ < 0),
//! marginally stable (no Re λ > 0, the eigenvalues on the imaginary axis semisimple:
//! bounded oscillation), unstable through a Jordan block on the axis (a repeated
//! eigenvalue with fewer eigenvectors: growth like t^k), and unstable (Re λ > 0). The
//! eigenvalues are read with a tolerance relative to the spectrum's scale; the exact
//! Routh count decides wherever it is exact (no ε row).

use super::analysis;
use super::closed_loop::{at, subst_all, Instance, Loop};
use crate::symbolic::routh::{sign_changes, Event};
use crate::symbolic::sign::{number_sign, Assumptions, Sign};
use crate::symbolic::Expr;
use nalgebra::{Complex, DMatrix, DVector, Schur, SVD};

pub use super::rk4::Response;
use super::rk4::{self, System};

/// ẋ = A x + c at an instance.
pub struct StateSpace {
    pub a: DMatrix<f64>,
    pub c: DVector<f64>,
    pub n: usize,
}

/// An entry of the loop at the instance as a finite number: `Ok(None)` when a symbol
/// has no value, an error naming the entry when it leaves the floating-point range.
fn finite(e: &Expr, inst: &Instance, what: &str) -> Result<Option<f64>, String> {
    match at(e, inst) {
        None => Ok(None),
        Some(x) if x.is_finite() => Ok(Some(x)),
        Some(_) => Err(format!(
            "{what} is beyond the floating-point range (|x| > 1.8e308) at the instance"
        )),
    }
}

fn numeric_matrix(
    m: &[Vec<Expr>],
    inst: &Instance,
    name: &str,
) -> Result<Option<DMatrix<f64>>, String> {
    let n = m.len();
    let mut out = DMatrix::zeros(n, n);
    for i in 0..n {
        for j in 0..n {
            match finite(&m[i][j], inst, &format!("{name}[{},{}]", i + 1, j + 1))? {
                Some(x) => out[(i, j)] = x,
                None => return Ok(None),
            }
        }
    }
    Ok(Some(out))
}

/// A rational function at the instance as a finite number, num/den divided exactly
/// (`Ok(None)`: a symbol has no value; an error naming `what` when it is not finite).
pub fn ratio(
    r: &crate::symbolic::RatFun,
    inst: &Instance,
    what: &str,
) -> Result<Option<f64>, String> {
    let exact = |e: &Expr| e.eval_exact(&|v| inst.get(&v).cloned(), &|_| None).ok();
    let (Some(n), Some(d)) = (exact(&r.num), exact(&r.den)) else {
        return Ok(None);
    };
    let x = d
        .inv()
        .map(|di| (&n * &di).to_f64())
        .map_err(|_| format!("{what} has a zero denominator at the instance"))?;
    if x.is_finite() {
        Ok(Some(x))
    } else {
        Err(format!(
            "{what} is beyond the floating-point range (|x| > 1.8e308) at the instance"
        ))
    }
}

/// Evaluates the loop: `Ok(None)` when a symbol has no value, an error when an entry is
/// not finite or M̄ is singular there.
pub fn state_space(lp: &Loop, inst: &Instance) -> Result<Option<StateSpace>, String> {
    let n = lp.n;
    let (Some(m), Some(d), Some(k)) = (
        numeric_matrix(&lp.m, inst, "M̄")?,
        numeric_matrix(&lp.d, inst, "D̄")?,
        numeric_matrix(&lp.k, inst, "K̄")?,
    ) else {
        return Ok(None);
    };
    let m_inv = m
        .clone()
        .try_inverse()
        .ok_or_else(|| "M̄ is singular at the instance (a body without mass)".to_string())?;
    let mut bvec = DVector::zeros(n);
    for i in 0..n {
        let Some(b) = ratio(&lp.b[i], inst, &format!("b[{}]", i + 1))? else {
            return Ok(None);
        };
        bvec[i] = b;
    }
    let size = 2 * n + lp.integrators.len();
    let mut a = DMatrix::zeros(size, size);
    let mut c = DVector::zeros(size);
    let (mk, md, mb) = (-(&m_inv * &k), -(&m_inv * &d), &m_inv * &bvec);
    for i in 0..n {
        a[(i, n + i)] = 1.0;
        for j in 0..n {
            a[(n + i, j)] = mk[(i, j)];
            a[(n + i, n + j)] = md[(i, j)];
        }
        c[n + i] = mb[i];
    }
    if !integrators(lp, inst, &m_inv, &mut a, &mut c)? {
        return Ok(None);
    }
    if let Some(k) = a.iter().position(|x| !x.is_finite()) {
        return Err(format!(
            "the state matrix entry A[{},{}] overflows at the instance (M̄⁻¹K̄ or M̄⁻¹D̄ beyond 1.8e308)",
            k % size + 1,
            k / size + 1
        ));
    }
    if c.iter().any(|x| !x.is_finite()) {
        return Err("the constant input M̄⁻¹ b overflows at the instance".into());
    }
    Ok(Some(StateSpace { a, c, n }))
}

/// The integrator rows and columns of A and c; false when a symbol has no value.
fn integrators(
    lp: &Loop,
    inst: &Instance,
    m_inv: &DMatrix<f64>,
    a: &mut DMatrix<f64>,
    c: &mut DVector<f64>,
) -> Result<bool, String> {
    let n = lp.n;
    for (l, it) in lp.integrators.iter().enumerate() {
        let Some(ki) = finite(&it.ki, inst, &format!("K_I of integrator {}", l + 1))? else {
            return Ok(false);
        };
        for i in 0..n {
            a[(n + i, 2 * n + l)] = m_inv[(i, it.actuator)] * ki;
            let (Some(ci), Some(cvi)) = (
                finite(&it.c[i], inst, "an integrator's sensor gain")?,
                finite(&it.cv[i], inst, "an integrator's sensor gain")?,
            ) else {
                return Ok(false);
            };
            a[(2 * n + l, i)] = -ci;
            a[(2 * n + l, n + i)] = -cvi;
        }
        let Some(r) = ratio(
            &it.r,
            inst,
            &format!("the reference of integrator {}", l + 1),
        )?
        else {
            return Ok(false);
        };
        c[2 * n + l] = r;
    }
    Ok(true)
}

/// Most QR sweeps per state dimension before the eigenvalues are declared unavailable.
const QR_SWEEPS: usize = 200;

/// Eigenvalues (re, im), sorted by real part then imaginary part; an error when the QR
/// iteration does not converge within [`QR_SWEEPS`] sweeps per dimension.
pub fn eigenvalues(ss: &StateSpace) -> Result<Vec<(f64, f64)>, String> {
    // Scaling by the largest entry keeps huge (but finite) gains well conditioned.
    let size = ss.a.nrows();
    let scale = ss.a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let scale = if scale > 0.0 { scale } else { 1.0 };
    let schur = Schur::try_new(&ss.a / scale, f64::EPSILON, QR_SWEEPS * size.max(1))
        .ok_or_else(|| {
            format!(
                "the eigenvalue (QR) iteration did not converge in {} sweeps (state matrix entries up to {scale:e})",
                QR_SWEEPS * size.max(1)
            )
        })?;
    let mut ev: Vec<(f64, f64)> = schur
        .complex_eigenvalues()
        .iter()
        .map(|z| (z.re * scale, z.im * scale))
        .collect();
    if ev.iter().any(|e| !(e.0.is_finite() && e.1.is_finite())) {
        return Err(format!(
            "the eigenvalues overflow the floating-point range (state matrix entries up to {scale:e})"
        ));
    }
    ev.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
    Ok(ev)
}

/// What the spectrum says about the stability of the equilibrium.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Spectrum {
    /// Every Re λ < 0.
    Asymptotic,
    /// No Re λ > 0; the eigenvalues on the imaginary axis are semisimple.
    Marginal,
    /// No Re λ > 0, but an eigenvalue on the axis has a Jordan block (growth like t^k).
    Defective,
    /// Some Re λ > 0.
    Unstable,
}

impl Spectrum {
    pub fn text(self) -> &'static str {
        match self {
            Spectrum::Asymptotic => "asymptotically stable (every Re λ < 0)",
            Spectrum::Marginal => {
                "marginally stable: simple eigenvalues on the imaginary axis (free motions stay bounded and do not converge)"
            }
            Spectrum::Defective => {
                "unstable: a repeated eigenvalue on the imaginary axis with a Jordan block (the response grows like t^k)"
            }
            Spectrum::Unstable => "unstable (eigenvalues with Re λ > 0)",
        }
    }
}

/// Relative tolerance on |Re λ| for "on the imaginary axis" (a Jordan block of size 2
/// splits a double eigenvalue by about √ε ≈ 1.5e-8 of the scale).
pub const AXIS_TOL: f64 = 1e-7;

/// The eigenvalue verdict, with the numbers it used.
pub struct EigenVerdict {
    pub spectrum: Spectrum,
    /// |Re λ| ≤ tol counts as on the axis: tol = AXIS_TOL · max(max |λ|, max |a_ij|).
    pub tol: f64,
    /// The eigenvalues on the axis.
    pub on_axis: Vec<(f64, f64)>,
}

/// Classifies the eigenvalues of A (see [`Spectrum`]).
pub fn classify(ss: &StateSpace, ev: &[(f64, f64)]) -> EigenVerdict {
    let scale = ev
        .iter()
        .map(|e| e.0.hypot(e.1))
        .chain(ss.a.iter().map(|x| x.abs()))
        .fold(f64::MIN_POSITIVE, f64::max);
    let tol = AXIS_TOL * scale;
    let on_axis: Vec<(f64, f64)> = ev.iter().copied().filter(|e| e.0.abs() <= tol).collect();
    let spectrum = if ev.iter().any(|e| e.0 > tol) {
        Spectrum::Unstable
    } else if on_axis.is_empty() {
        Spectrum::Asymptotic
    } else if semisimple(&ss.a, &on_axis, scale) {
        Spectrum::Marginal
    } else {
        Spectrum::Defective
    };
    EigenVerdict {
        spectrum,
        tol,
        on_axis,
    }
}

/// Whether every cluster of eigenvalues on the axis (equal imaginary parts within
/// 1e-4 of the scale) has as many eigenvectors as members: nullity of A − iω I, by
/// singular values below 1e-6 of the scale.
fn semisimple(a: &DMatrix<f64>, on_axis: &[(f64, f64)], scale: f64) -> bool {
    let mut ims: Vec<f64> = on_axis.iter().map(|e| e.1).collect();
    ims.sort_by(f64::total_cmp);
    let mut clusters: Vec<Vec<f64>> = Vec::new();
    for w in ims {
        match clusters.last_mut() {
            Some(c) if (w - c[c.len() - 1]).abs() <= 1e-4 * scale => c.push(w),
            _ => clusters.push(vec![w]),
        }
    }
    let size = a.nrows();
    clusters.iter().filter(|c| c.len() > 1).all(|c| {
        let w = c.iter().sum::<f64>() / c.len() as f64;
        let shifted = DMatrix::from_fn(size, size, |i, j| {
            Complex::new(a[(i, j)], if i == j { -w } else { 0.0 })
        });
        let Some(svd) = SVD::try_new(shifted, false, false, f64::EPSILON, 100 * size) else {
            return false;
        };
        let nullity = svd
            .singular_values
            .iter()
            .filter(|s| **s <= 1e-6 * scale)
            .count();
        nullity >= c.len()
    })
}

/// The Routh table of the characteristic polynomial at the instance, exact.
pub struct ExactRouth {
    /// The first column (ε → 0⁺) in floating point; None when an entry leaves the range.
    pub values: Option<Vec<f64>>,
    /// Its exact signs (+1, −1, 0).
    pub signs: Vec<i32>,
    /// Sign changes = roots with Re > 0 (exact when `epsilon` is false).
    pub changes: usize,
    /// A zero row: roots symmetric about the origin (on the axis when `changes` = 0).
    pub zero_row: bool,
    /// A zero first element was replaced by ε: the count is not exact for roots on the axis.
    pub epsilon: bool,
}

/// Exact Routh at the instance (None when a coefficient keeps a symbol).
pub fn exact_routh(coeffs: &[Expr], inst: &Instance) -> Option<ExactRouth> {
    let c: Vec<Expr> = coeffs.iter().map(|e| subst_all(e, inst)).collect();
    if c.iter().any(|e| !e.is_constant()) {
        return None;
    }
    let r = analysis::routh_analysis(&c, &Assumptions::default()).ok()?;
    let mut signs = Vec::new();
    let mut values = Vec::new();
    for x in &r.first_column {
        let (n, d) = (x.num.as_constant()?, x.den.as_constant()?);
        signs.push(match number_sign(&n).times(number_sign(&d)) {
            Sign::Positive => 1,
            Sign::Negative => -1,
            _ => 0,
        });
        values.push(n.to_f64() / d.to_f64());
    }
    let nonzero: Vec<i32> = signs.iter().copied().filter(|s| *s != 0).collect();
    let has = |f: fn(&Event) -> bool| r.table.events.iter().any(f);
    Some(ExactRouth {
        values: values.iter().all(|v| v.is_finite()).then_some(values),
        changes: sign_changes(&nonzero),
        zero_row: has(|e| matches!(e, Event::ZeroRow { .. })),
        epsilon: has(|e| matches!(e, Event::ZeroFirst { .. })) || nonzero.len() < signs.len(),
        signs,
    })
}

/// The verdict at the instance and what decided it: the exact Routh count where it is
/// exact (no ε), the eigenvalues otherwise and for marginal against Jordan on the axis.
pub fn decide(eig: &EigenVerdict, routh: Option<&ExactRouth>) -> (Spectrum, &'static str) {
    match routh {
        Some(r) if !r.epsilon => {
            let s = if r.changes > 0 {
                Spectrum::Unstable
            } else if r.zero_row {
                match eig.spectrum {
                    Spectrum::Defective => Spectrum::Defective,
                    _ => Spectrum::Marginal,
                }
            } else {
                Spectrum::Asymptotic
            };
            let by = if r.zero_row && r.changes == 0 {
                "exact Routh count (zero row: roots on the imaginary axis); eigenvectors for their multiplicity"
            } else {
                "exact Routh count at the instance"
            };
            (s, by)
        }
        _ => (
            eig.spectrum,
            "eigenvalues (|Re λ| ≤ tolerance counts as on the axis)",
        ),
    }
}

/// The rest state x̄ = −A⁻¹ c (None when A is singular).
pub fn rest_state(ss: &StateSpace) -> Option<DVector<f64>> {
    let x = ss.a.clone().lu().solve(&(-&ss.c))?;
    x.iter().all(|v| v.is_finite()).then_some(x)
}

impl StateSpace {
    fn system(&self) -> System<'_> {
        System {
            a: &self.a,
            c: &self.c,
        }
    }
}

/// One RK4 step of ẋ = A x + c.
pub fn rk4_step(ss: &StateSpace, x: &DVector<f64>, h: f64) -> DVector<f64> {
    rk4::rk4_step(ss.system(), x, h)
}

/// The response from rest at the origin over [0, duration] (at most ~2000 stored
/// samples); stops at the first state that is not finite or has |x|∞ > `limit`.
pub fn simulate(ss: &StateSpace, duration: f64, h: f64, limit: f64) -> Response {
    rk4::simulate(ss.system(), duration, h, limit)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ss(a: &[f64], c: &[f64]) -> StateSpace {
        let n = c.len();
        StateSpace {
            a: DMatrix::from_row_slice(n, n, a),
            c: DVector::from_vec(c.to_vec()),
            n: n / 2,
        }
    }

    #[test]
    fn rk4_matches_the_exponential_of_a_damped_oscillator() {
        // q̈ + 2 q̇ + 5 q = 5: q(t) = 1 − e^{−t}(cos 2t + ½ sin 2t).
        let s = ss(&[0.0, 1.0, -5.0, -2.0], &[0.0, 5.0]);
        let r = simulate(&s, 3.0, 1e-3, 1e6);
        assert!(r.diverged.is_none());
        let t = *r.t.last().unwrap();
        let exact = 1.0 - (-t).exp() * ((2.0 * t).cos() + 0.5 * (2.0 * t).sin());
        assert!((r.x.last().unwrap()[0] - exact).abs() < 1e-9);
        let ev = eigenvalues(&s).unwrap();
        assert!((ev[0].0 + 1.0).abs() < 1e-12 && (ev[0].1 + 2.0).abs() < 1e-12);
        assert_eq!(classify(&s, &ev).spectrum, Spectrum::Asymptotic);
    }

    #[test]
    fn the_axis_separates_marginal_from_jordan() {
        // q̈ + 4 q = 0: ±2i, simple.
        let osc = ss(&[0.0, 1.0, -4.0, 0.0], &[0.0, 0.0]);
        let ev = eigenvalues(&osc).unwrap();
        assert_eq!(classify(&osc, &ev).spectrum, Spectrum::Marginal);
        // q̈ = 0 (a free mass): 0 twice with one eigenvector.
        let free = ss(&[0.0, 1.0, 0.0, 0.0], &[0.0, 0.0]);
        let ev = eigenvalues(&free).unwrap();
        assert_eq!(classify(&free, &ev).spectrum, Spectrum::Defective);
        // Two uncoupled oscillators at the same frequency: ±i twice, semisimple.
        let a = [
            0.0, 0.0, 1.0, 0.0, //
            0.0, 0.0, 0.0, 1.0, //
            -1.0, 0.0, 0.0, 0.0, //
            0.0, -1.0, 0.0, 0.0,
        ];
        let two = ss(&a, &[0.0; 4]);
        let ev = eigenvalues(&two).unwrap();
        assert_eq!(classify(&two, &ev).spectrum, Spectrum::Marginal);
        // q̈ − q = 0: ±1.
        let saddle = ss(&[0.0, 1.0, 1.0, 0.0], &[0.0, 0.0]);
        let ev = eigenvalues(&saddle).unwrap();
        assert_eq!(classify(&saddle, &ev).spectrum, Spectrum::Unstable);
    }

    #[test]
    fn a_diverging_response_stops_with_its_time() {
        // q̈ − q = 1 from rest: q = cosh t − 1 passes 1e6 near t = ln(2e6) ≈ 14.5 s.
        let s = ss(&[0.0, 1.0, 1.0, 0.0], &[0.0, 1.0]);
        let r = simulate(&s, 100.0, 1e-3, 1e6);
        let (t, norm) = r.diverged.expect("diverges");
        assert!((t - (2e6f64).ln()).abs() < 0.01, "{t}");
        assert!(norm.unwrap() > 1e6);
        assert!(r.x.iter().all(|x| x.amax() <= 1e6));
    }
}
