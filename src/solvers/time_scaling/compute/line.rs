//! `profile = "minimum_time"` along the joint-space line q(s) = q₀ + Δq s when the
//! dynamics there are constant, τ = m s̈ + c ṡ² + g (m = M Δq, c = c(q, Δq), g = g(q)):
//! the interval of s̈, the bang-bang (bang-coast-bang) line and, with M diagonal and
//! c = 0, each axis in its own minimum time.
//!
//! A joint with m_i = 0 and c_i ≠ 0 (the centripetal force that keeps an RP arm's
//! prismatic joint on a circle, τ₂ = −m₂(R − d) q̇₁²) bounds the path speed instead:
//! |c_i ṡ² + g_i| ≤ u_i ⇔ ṡ² ≤ (u_i − sign(c_i) g_i)/|c_i|, a velocity bound like
//! `bounds.velocity`; the smallest of them makes the motion bang-coast-bang when the
//! bang-bang peak speed would exceed it. A joint with both m_i ≠ 0 and c_i ≠ 0 couples
//! s̈ and ṡ² (a phase-plane problem) and is refused.

use super::super::error::LineError;
use crate::algorithms::dynamics;
use crate::algorithms::trajectory::{RateBounds, RestToRest};
use crate::model::RobotModel;
use crate::numerics::interval;
use nalgebra::{DMatrix, DVector, Vector3};

/// The minimum-time motion along the line.
pub struct LineTime {
    /// Δq = q(T) − q(0).
    pub dq: DVector<f64>,
    pub ld: LineDynamics,
    /// s̈ ∈ [lo, hi] with the joints that set each end.
    pub rates: RateBounds,
    pub line: RestToRest,
    /// With M diagonal and constant: each moving joint alone.
    pub axes: Option<Vec<(usize, RestToRest)>>,
    /// The torque bound u [N·m | N].
    pub torque: Vec<f64>,
    /// The path-speed bound ṡ_max [1/s] set by a velocity-dependent term c_i ṡ², and
    /// the joint `i` of the smallest.
    pub speed: Option<(f64, usize)>,
}

/// The minimum time from q0 to q1 under |τ| ≤ u and, optionally, |q̇| ≤ v.
pub fn minimum_time(
    model: &RobotModel,
    q0: &DVector<f64>,
    q1: &DVector<f64>,
    u: &[f64],
    v: Option<&[f64]>,
) -> Result<LineTime, LineError> {
    let n = model.dof();
    let dq = q1 - q0;
    let ld = line_dynamics(model, q0, &dq)?;
    let rates = line_rates(&ld, u)?;
    let speed = speed_bound(&ld, u)?;
    let s_vmax = v
        .and_then(|v| {
            (0..n)
                .filter(|&i| dq[i] != 0.0)
                .map(|i| v[i] / dq[i].abs())
                .min_by(f64::total_cmp)
        })
        .into_iter()
        .chain(speed.map(|(w, _)| w))
        .min_by(f64::total_cmp);
    let line = RestToRest::new(1.0, rates.hi, -rates.lo, s_vmax).ok_or(LineError::LineRange {
        lo: rates.lo,
        hi: rates.hi,
    })?;
    let axes = if ld.diagonal && speed.is_none() {
        Some(axis_motions(&ld, &dq, u, v)?)
    } else {
        None
    };
    Ok(LineTime {
        dq,
        ld,
        rates,
        line,
        axes,
        torque: u.to_vec(),
        speed,
    })
}

/// ṡ_max = min_i √((u_i − sign(c_i) g_i)/|c_i|) over the joints whose torque along the
/// line is c_i ṡ² + g_i (m_i = 0, c_i ≠ 0; relative 1e−12 of the largest |m|, |c|).
fn speed_bound(ld: &LineDynamics, u: &[f64]) -> Result<Option<(f64, usize)>, LineError> {
    let scale = ld.m.amax().max(ld.c.amax());
    let mut best: Option<(f64, usize)> = None;
    for (i, ui) in u.iter().enumerate() {
        let (m, c, g) = (ld.m[i], ld.c[i], ld.g[i]);
        if c.abs() <= 1e-12 * scale {
            continue;
        }
        if m.abs() > 1e-12 * scale {
            return Err(LineError::CoupledVelocity { joint: i, m, c });
        }
        let w = ((ui - c.signum() * g) / c.abs()).sqrt();
        if best.is_none_or(|(b, _)| w < b) {
            best = Some((w, i));
        }
    }
    Ok(best)
}

/// Along q(s) = q₀ + Δ s: m = M(q) Δ, c = c(q, Δ) (the coefficient of ṡ²), g(q) and
/// M(q(0)), constant (checked), and whether M is diagonal and constant (the axes then
/// decouple).
pub struct LineDynamics {
    pub m: DVector<f64>,
    pub c: DVector<f64>,
    pub g: DVector<f64>,
    pub m_start: DMatrix<f64>,
    pub diagonal: bool,
}

/// m = M(q) Δ, c(q, Δ) and g(q) along the line, which must be constant (checked at six
/// points), and whether M(q) is diagonal and constant there.
fn line_dynamics(
    model: &RobotModel,
    q0: &DVector<f64>,
    dq: &DVector<f64>,
) -> Result<LineDynamics, LineError> {
    let n = model.dof();
    let zero = DVector::zeros(n);
    let zg = Vector3::zeros();
    let at = |s: f64| {
        let q = q0 + dq * s;
        let m = dynamics::rnea_with_gravity(model, &q, &zero, dq, &zg);
        let c = dynamics::rnea_with_gravity(model, &q, dq, &zero, &zg);
        let g = dynamics::gravity(model, &q);
        let mm = dynamics::mass_matrix(model, &q);
        (m, c, g, mm)
    };
    let (m, c, g, m_start) = at(0.0);
    let scale = m.amax().max(c.amax()).max(g.amax()).max(1e-300);
    let mut diagonal = true;
    for s in [0.0, 0.13, 0.37, 0.5, 0.71, 1.0] {
        let (ms, cs, gs, mm) = at(s);
        let parts = [&ms, &cs, &gs];
        if parts.iter().any(|v| v.iter().any(|x| !x.is_finite()))
            || !mm.iter().all(|x| x.is_finite())
        {
            return Err(LineError::LineNonFinite { s, q: q0 + dq * s });
        }
        let dev = (&ms - &m)
            .amax()
            .max((&cs - &c).amax())
            .max((&gs - &g).amax());
        if dev > 1e-9 * scale {
            return Err(LineError::NotConstant { s, dev });
        }
        let off = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .filter(|(i, j)| i != j)
            .map(|(i, j)| mm[(i, j)].abs())
            .fold(0.0, f64::max);
        if off > 1e-12 * mm.amax() || (&mm - &m_start).amax() > 1e-9 * mm.amax() {
            diagonal = false;
        }
    }
    Ok(LineDynamics {
        m,
        c,
        g,
        m_start,
        diagonal,
    })
}

/// τ_i = m_i s̈ + g_i with |τ_i| ≤ u_i ⇒ s̈ ∈ [lo_i, hi_i]; the intersection over the
/// joints. Gravity alone must be held.
fn line_rates(ld: &LineDynamics, u: &[f64]) -> Result<RateBounds, LineError> {
    let (m, g) = (&ld.m, &ld.g);
    let mut r = RateBounds::unbounded();
    for i in 0..u.len() {
        if g[i].abs() >= u[i] {
            return Err(LineError::GravityOnLine {
                joint: i,
                need: g[i].abs(),
                bound: u[i],
            });
        }
        if m[i] != 0.0 {
            let (a, b) = interval::affine(m[i], g[i], -u[i], u[i]);
            r.meet(a, b, i);
        }
    }
    if r.hi == f64::INFINITY {
        return Err(LineError::LineMassless);
    }
    Ok(r)
}

/// Each moving joint alone: M_ii q̈_i + g_i = τ_i, accelerating at (u_i ∓ g_i)/M_ii
/// towards the goal and braking at (u_i ± g_i)/M_ii.
fn axis_motions(
    ld: &LineDynamics,
    dq: &DVector<f64>,
    u: &[f64],
    v: Option<&[f64]>,
) -> Result<Vec<(usize, RestToRest)>, LineError> {
    let mut out = Vec::new();
    for i in (0..dq.len()).filter(|&i| dq[i] != 0.0) {
        let d = dq[i].signum();
        let mi = ld.m_start[(i, i)];
        let (acc, dec) = ((u[i] - d * ld.g[i]) / mi, (u[i] + d * ld.g[i]) / mi);
        let r = RestToRest::new(dq[i].abs(), acc, dec, v.map(|v| v[i])).ok_or(
            LineError::AxisRange {
                joint: i,
                mi,
                acc,
                dec,
            },
        )?;
        out.push((i, r));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dynamics(m: [f64; 2], c: [f64; 2], g: [f64; 2]) -> LineDynamics {
        LineDynamics {
            m: DVector::from_row_slice(&m),
            c: DVector::from_row_slice(&c),
            g: DVector::from_row_slice(&g),
            m_start: DMatrix::identity(2, 2),
            diagonal: false,
        }
    }

    /// RP arm on a circle: τ2 = c2 ṡ² with c2 = −m2(R − d)α² < 0 gives
    /// ṡ_max = √(τ_max,2/|c2|); a gravity term shifts it by the sign of c.
    #[test]
    fn a_velocity_term_alone_bounds_the_path_speed() {
        let ld = dynamics([1.7, 0.0], [0.0, -2.5], [0.0, 0.0]);
        let (v, joint) = speed_bound(&ld, &[10.0, 8.0]).unwrap().unwrap();
        assert_eq!(joint, 1);
        assert!((v - (8.0f64 / 2.5).sqrt()).abs() < 1e-15);
        // |c w + g| ≤ u with c < 0: w ≤ (u + g)/|c|
        let ld = dynamics([1.7, 0.0], [0.0, -2.5], [0.0, 1.0]);
        let (v, _) = speed_bound(&ld, &[10.0, 8.0]).unwrap().unwrap();
        assert!((v - (9.0f64 / 2.5).sqrt()).abs() < 1e-15);
        assert!(
            speed_bound(&dynamics([1.0, 2.0], [0.0, 0.0], [0.0, 0.0]), &[1.0, 1.0])
                .unwrap()
                .is_none()
        );
    }

    #[test]
    fn a_joint_with_both_terms_is_refused() {
        let ld = dynamics([1.7, 0.7], [0.0, -2.5], [0.0, 0.0]);
        assert!(matches!(
            speed_bound(&ld, &[10.0, 8.0]),
            Err(LineError::CoupledVelocity { joint: 1, .. })
        ));
    }
}
