//! `profile = "minimum_time"` along the joint-space line q(s) = q₀ + Δq s when the
//! dynamics there are constant, τ = m s̈ + g: the interval of s̈, the bang-bang
//! (bang-coast-bang) line and, with M diagonal, each axis in its own minimum time.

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
    let s_vmax = v.and_then(|v| {
        (0..n)
            .filter(|&i| dq[i] != 0.0)
            .map(|i| v[i] / dq[i].abs())
            .min_by(f64::total_cmp)
    });
    let line = RestToRest::new(1.0, rates.hi, -rates.lo, s_vmax).ok_or(LineError::LineRange {
        lo: rates.lo,
        hi: rates.hi,
    })?;
    let axes = if ld.diagonal {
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
    })
}

/// Along q(s) = q₀ + Δ s: m = M(q) Δ, g(q) and M(q(0)), constant (checked), and whether
/// M is diagonal and constant (the axes then decouple).
pub struct LineDynamics {
    pub m: DVector<f64>,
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
    let (m, _, g, m_start) = at(0.0);
    let scale = m.amax().max(g.amax()).max(1e-300);
    let mut diagonal = true;
    for s in [0.0, 0.13, 0.37, 0.5, 0.71, 1.0] {
        let (ms, cs, gs, mm) = at(s);
        let parts = [&ms, &cs, &gs];
        if parts.iter().any(|v| v.iter().any(|x| !x.is_finite()))
            || !mm.iter().all(|x| x.is_finite())
        {
            return Err(LineError::LineNonFinite { s, q: q0 + dq * s });
        }
        let dev = (&ms - &m).amax().max(cs.amax()).max((&gs - &g).amax());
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
