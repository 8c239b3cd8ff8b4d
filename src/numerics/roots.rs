//! Real roots of polynomials and of trigonometric polynomials in one variable: the
//! companion-matrix eigenvalues polished by Newton, and the tangent half-angle
//! substitution that turns Σ a_r cos rφ + b_r sin rφ into a polynomial.

use nalgebra::DMatrix;
use std::f64::consts::PI;

/// Real roots of Σ c_i x^i (eigenvalues of the companion matrix, Newton-polished).
pub fn real_poly_roots(c: &[f64]) -> Vec<f64> {
    let scale = c.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if scale == 0.0 {
        return Vec::new();
    }
    let mut c: Vec<f64> = c.to_vec();
    while c.len() > 1 && c.last().unwrap().abs() <= 1e-14 * scale {
        c.pop();
    }
    let deg = c.len() - 1;
    if deg == 0 {
        return Vec::new();
    }
    let lead = c[deg];
    let mut comp = DMatrix::<f64>::zeros(deg, deg);
    for i in 1..deg {
        comp[(i, i - 1)] = 1.0;
    }
    for i in 0..deg {
        comp[(i, deg - 1)] = -c[i] / lead;
    }
    let eig = comp.complex_eigenvalues();
    let eval = |x: f64| c.iter().rev().fold(0.0, |acc, ci| acc * x + ci);
    let deval = |x: f64| {
        c.iter()
            .enumerate()
            .skip(1)
            .rev()
            .fold(0.0, |acc, (i, ci)| acc * x + i as f64 * ci)
    };
    let mut out: Vec<f64> = Vec::new();
    for z in eig.iter() {
        if z.im.abs() > 1e-6 * (1.0 + z.re.abs()) {
            continue;
        }
        let mut x = z.re;
        for _ in 0..20 {
            let d = deval(x);
            if d == 0.0 {
                break;
            }
            let step = eval(x) / d;
            if !step.is_finite() {
                break;
            }
            x -= step;
            if step.abs() < 1e-16 * (1.0 + x.abs()) {
                break;
            }
        }
        let bound = c.iter().map(|ci| ci.abs()).sum::<f64>() * (1.0 + x.abs()).powi(deg as i32);
        if eval(x).abs() <= 1e-9 * bound
            && !out.iter().any(|y| (y - x).abs() < 1e-9 * (1.0 + x.abs()))
        {
            out.push(x);
        }
    }
    out.sort_by(|a, b| a.total_cmp(b));
    out
}

/// Roots in (−π, π] of p(φ) = Σ_r a_r cos rφ + b_r sin rφ, through t = tan(φ/2):
/// e^{iφ} = (1 + it)² / (1 + t²), so (1 + t²)^K p(φ) is a real polynomial in t of
/// degree ≤ 2K; φ = π (t = ∞) is tested directly.
pub fn trig_roots(a: &[f64], b: &[f64]) -> Vec<f64> {
    let scale: f64 = a.iter().chain(b).map(|x| x.abs()).sum();
    let mut out: Vec<f64> = Vec::new();
    let mut push = |x: f64| {
        let y = wrap(polish(a, b, x));
        let dist = |u: f64, v: f64| {
            let d = (u - v).rem_euclid(2.0 * PI);
            d.min(2.0 * PI - d)
        };
        if trig_value(a, b, y).abs() <= 1e-9 * scale && !out.iter().any(|z| dist(*z, y) < 1e-7) {
            out.push(y);
        }
    };
    for t in real_poly_roots(&half_angle_poly(a, b)) {
        push(2.0 * t.atan());
    }
    if trig_value(a, b, PI).abs() <= 1e-9 * scale {
        push(PI);
    }
    out.sort_by(|x, y| x.total_cmp(y));
    out
}

/// The polynomial in t = tan(φ/2) whose real roots are the zeros of
/// Σ a_r cos rφ + b_r sin rφ other than φ = π: (1 + t²)^k times the sum, with
/// cos rφ + i sin rφ = (1 + i t)^{2r} / (1 + t²)^r.
fn half_angle_poly(a: &[f64], b: &[f64]) -> Vec<f64> {
    let k = a.len() - 1;
    // Complex polynomials as (re, im) coefficient vectors.
    let mul = |p: &[(f64, f64)], q: &[(f64, f64)]| {
        let mut out = vec![(0.0, 0.0); p.len() + q.len() - 1];
        for (i, x) in p.iter().enumerate() {
            for (j, y) in q.iter().enumerate() {
                out[i + j].0 += x.0 * y.0 - x.1 * y.1;
                out[i + j].1 += x.0 * y.1 + x.1 * y.0;
            }
        }
        out
    };
    let one_it = [(1.0, 0.0), (0.0, 1.0)]; // 1 + i t
    let one_t2 = [(1.0, 0.0), (0.0, 0.0), (1.0, 0.0)]; // 1 + t²
    let mut poly = vec![0.0; 2 * k + 1];
    for r in 0..=k {
        let mut e = vec![(1.0, 0.0)];
        for _ in 0..2 * r {
            e = mul(&e, &one_it);
        }
        for _ in 0..(k - r) {
            e = mul(&e, &one_t2);
        }
        for (i, z) in e.iter().enumerate() {
            poly[i] += a[r] * z.0 + b[r] * z.1;
        }
    }
    poly
}

/// Σ a_r cos rφ + b_r sin rφ.
fn trig_value(a: &[f64], b: &[f64], phi: f64) -> f64 {
    (0..a.len())
        .map(|r| a[r] * (r as f64 * phi).cos() + b[r] * (r as f64 * phi).sin())
        .sum()
}

/// d/dφ of [`trig_value`].
fn trig_slope(a: &[f64], b: &[f64], phi: f64) -> f64 {
    (0..a.len())
        .map(|r| {
            let rf = r as f64;
            -a[r] * rf * (rf * phi).sin() + b[r] * rf * (rf * phi).cos()
        })
        .sum()
}

/// Newton steps on the trigonometric sum from `x` (at most 30, none longer than 0.5 rad).
fn polish(a: &[f64], b: &[f64], mut x: f64) -> f64 {
    for _ in 0..30 {
        let d = trig_slope(a, b, x);
        if d == 0.0 {
            break;
        }
        let step = trig_value(a, b, x) / d;
        if !step.is_finite() || step.abs() > 0.5 {
            break;
        }
        x -= step;
        if step.abs() < 1e-16 {
            break;
        }
    }
    x
}

/// The angle in (−π, π].
fn wrap(x: f64) -> f64 {
    let mut y = x.rem_euclid(2.0 * PI);
    if y > PI {
        y -= 2.0 * PI;
    }
    if y <= -PI + 1e-15 {
        y = PI;
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trig_and_polynomial_roots() {
        // cos φ − 1/2: ±π/3
        let r = trig_roots(&[-0.5, 1.0], &[0.0, 0.0]);
        assert_eq!(r.len(), 2);
        assert!((r[1] - PI / 3.0).abs() < 1e-14);
        // sin φ: 0 and π
        let r = trig_roots(&[0.0, 0.0], &[0.0, 1.0]);
        assert_eq!(r.len(), 2);
        assert!((r[1] - PI).abs() < 1e-15);
        // sin 2φ: 0, ±π/2, π
        assert_eq!(trig_roots(&[0.0, 0.0, 0.0], &[0.0, 0.0, 1.0]).len(), 4);
        // (x − 1)(x − 2)(x + 3) = x³ − 7x + 6
        let r = real_poly_roots(&[6.0, -7.0, 0.0, 1.0]);
        assert_eq!(r.len(), 3);
        assert!((r[0] + 3.0).abs() < 1e-12);
    }
}
