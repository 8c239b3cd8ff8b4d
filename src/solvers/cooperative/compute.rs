//! The computation of `cooperative`: the masses and bounds per world axis, the interval
//! of path accelerations, the bang-bang (bang-coast-bang) transfer, the joint forces of
//! minimum H in each phase and the internal forces (null space of A).

use super::input::Team;
use crate::algorithms::trajectory::{RateBounds, RestToRest};
use crate::numerics::boxqp::water_fill;
use crate::numerics::interval;
use std::fmt;

/// The world axes by index.
pub const AXES: [&str; 2] = ["x", "y"];

/// Per world axis d: M_d = m_p + Σ M_jk and U_d = Σ U_jk of the joints along d.
pub struct Loads {
    /// M_d [kg].
    pub m_axis: Vec<f64>,
    /// U_d [N].
    pub u_axis: Vec<f64>,
}

/// One phase of the transfer: its name (`accel`, `coast`, `decel`) and s̈ [m/s²].
pub type Phase = (&'static str, f64);

/// The minimum-time transfer and its forces.
pub struct Transport {
    pub loads: Loads,
    /// s̈ ∈ [lo, hi], with the axes that set each end.
    pub rates: RateBounds,
    pub line: RestToRest,
    pub phases: Vec<Phase>,
    /// The joint forces of each phase [N], in joint order.
    pub forces: Vec<Vec<f64>>,
    /// A in A τ = M (p̈ − g): one row per world axis.
    pub a: Vec<Vec<f64>>,
    /// The internal forces: rows Δτ with A Δτ = 0 (empty with one robot).
    pub null_space: Vec<Vec<f64>>,
}

/// What makes the transfer impossible, with the deciding numbers.
#[derive(Debug, Clone, PartialEq)]
pub enum TransportError {
    /// Sums or products along world `axis` overflow f64.
    Range { axis: usize },
    /// The joints along `axis` must supply `need` [N] but their bounds sum to `have`.
    CannotHoldWeight { axis: usize, need: f64, have: f64 },
    /// No mass moves along the path: M_d, u.
    Massless { m: [f64; 2], u: [f64; 2] },
    /// The transfer over `length` with s̈ ∈ [lo, hi] overflows f64.
    Overflow { length: f64, lo: f64, hi: f64 },
    /// The load `b` along `axis` at s̈ = `sdd` cannot be shared within Σ τ_max = `sum`.
    Unshared {
        axis: usize,
        b: f64,
        sdd: f64,
        sum: f64,
    },
}

impl fmt::Display for TransportError {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self {
            TransportError::Range { axis } => write!(
                f,
                "the masses, gravity or force bounds along world {} add up beyond the range of f64 \
                 numbers (about 1.8e308)",
                AXES[*axis]
            ),
            TransportError::CannotHoldWeight { axis, need, have } => write!(
                f,
                "the joints along world {} cannot move the load: they must supply {need:.4} N against gravity \
                 (and more to accelerate), but their bounds sum to {have:.4} N",
                AXES[*axis]
            ),
            TransportError::Massless { m, u } => write!(
                f,
                "nothing with mass moves along the path (M_x = {}, M_y = {} kg along u = ({:.4}, {:.4})): \
                 any duration, however short, is feasible",
                m[0], m[1], u[0], u[1]
            ),
            TransportError::Overflow { length, lo, hi } => write!(
                f,
                "the minimum-time motion over L = {length:e} m with s̈ ∈ [{lo:e}, {hi:e}] m/s² is beyond \
                 the range of f64 numbers"
            ),
            TransportError::Unshared { axis, b, sdd, sum } => write!(
                f,
                "the load {b:e} N along world {} at s̈ = {sdd:e} m/s² cannot be shared within \
                 the bounds (Σ τ_max = {sum:e} N)",
                AXES[*axis]
            ),
        }
    }
}

impl TransportError {
    /// The fix to suggest.
    pub fn hint(&self) -> String {
        match self {
            TransportError::Range { .. } => {
                "give the masses, gravity and force bounds physical magnitudes".into()
            }
            TransportError::CannotHoldWeight { axis, .. } => format!(
                "raise force_max of the joints along {}, or lighten the payload",
                AXES[*axis]
            ),
            TransportError::Massless { .. } => "give the payload or the links a mass".into(),
            TransportError::Overflow { .. } => {
                "give the masses, force bounds, path and speed bound physical magnitudes".into()
            }
            TransportError::Unshared { .. } => {
                "give the masses and force bounds physical magnitudes".into()
            }
        }
    }
}

/// The transfer of `team`: loads, s̈ interval, the rest-to-rest line, the forces of each
/// phase and the model's A and null space.
pub fn run(team: &Team) -> Result<Transport, TransportError> {
    let loads = Loads {
        m_axis: (0..2)
            .map(|d| team.mp + team.on(d).map(|jt| jt.mass).sum::<f64>())
            .collect(),
        u_axis: (0..2)
            .map(|d| team.on(d).map(|jt| jt.bound).sum())
            .collect(),
    };
    let rates = path_rates(team, &loads)?;
    let line = RestToRest::new(team.length, rates.hi, -rates.lo, team.v_max).ok_or(
        TransportError::Overflow {
            length: team.length,
            lo: rates.lo,
            hi: rates.hi,
        },
    )?;
    let phases: Vec<Phase> = if line.t_coast > 0.0 {
        vec![("accel", rates.hi), ("coast", 0.0), ("decel", rates.lo)]
    } else {
        vec![("accel", rates.hi), ("decel", rates.lo)]
    };
    let forces = phases
        .iter()
        .map(|(_, a)| forces_at(team, &loads, *a))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Transport {
        loads,
        rates,
        line,
        phases,
        forces,
        a: a_matrix(team),
        null_space: null_space(team),
    })
}

/// The interval of path accelerations: each axis d with u_d ≠ 0 bounds s̈ through
/// |M_d (u_d s̈ − g_d)| ≤ U_d; an axis the path does not move must hold its weight.
fn path_rates(team: &Team, loads: &Loads) -> Result<RateBounds, TransportError> {
    let (m_axis, u_axis, g, u) = (&loads.m_axis, &loads.u_axis, &team.g, &team.u);
    let mut r = RateBounds::unbounded();
    for dd in 0..2 {
        let hold = m_axis[dd] * g[dd];
        if !hold.is_finite() || !m_axis[dd].is_finite() || !u_axis[dd].is_finite() {
            return Err(TransportError::Range { axis: dd });
        }
        if u[dd].abs() < 1e-15 || m_axis[dd] == 0.0 {
            if hold.abs() > u_axis[dd] {
                return Err(weight_error(dd, hold.abs(), u_axis[dd]));
            }
            continue;
        }
        let bound = u_axis[dd] / m_axis[dd];
        let (a, b) = interval::affine(u[dd], -g[dd], -bound, bound);
        r.meet(a, b, dd);
    }
    if r.hi == f64::INFINITY && r.lo == f64::NEG_INFINITY {
        return Err(TransportError::Massless {
            m: [m_axis[0], m_axis[1]],
            u: *u,
        });
    }
    if r.hi <= 0.0 || r.lo >= 0.0 {
        let dd = if r.hi <= 0.0 { r.hi_by } else { r.lo_by };
        return Err(weight_error(dd, (m_axis[dd] * g[dd]).abs(), u_axis[dd]));
    }
    Ok(r)
}

fn weight_error(axis: usize, need: f64, have: f64) -> TransportError {
    TransportError::CannotHoldWeight { axis, need, have }
}

/// The joint forces at path acceleration s̈: each axis' load M_d (u_d s̈ − g_d) shared by
/// the weighted minimum-norm solution within the bounds.
fn forces_at(team: &Team, loads: &Loads, sdd: f64) -> Result<Vec<f64>, TransportError> {
    let joints = &team.joints;
    let mut tau = vec![0.0; joints.len()];
    for dd in 0..AXES.len() {
        let idx = team.indices(dd);
        let b = loads.m_axis[dd] * (team.u[dd] * sdd - team.g[dd]);
        if !b.is_finite() {
            return Err(TransportError::Range { axis: dd });
        }
        let signs: Vec<f64> = idx.iter().map(|&k| joints[k].sign).collect();
        let bounds: Vec<f64> = idx.iter().map(|&k| joints[k].bound).collect();
        let weights: Vec<f64> = idx.iter().map(|&k| joints[k].weight).collect();
        let share = water_fill(b, &signs, &bounds, &weights).ok_or(TransportError::Unshared {
            axis: dd,
            b,
            sdd,
            sum: loads.u_axis[dd],
        })?;
        for (k, t) in idx.iter().zip(share) {
            tau[*k] = t;
        }
    }
    Ok(tau)
}

/// A in A τ = M (p̈ − g): row d holds the signs of the joints along world axis d.
fn a_matrix(team: &Team) -> Vec<Vec<f64>> {
    (0..2)
        .map(|dd| {
            team.joints
                .iter()
                .map(|jt| if jt.axis == dd { jt.sign } else { 0.0 })
                .collect()
        })
        .collect()
}

/// The internal forces: per axis, each joint after the first against the first, so
/// that A Δτ = 0 (the first entry made positive).
fn null_space(team: &Team) -> Vec<Vec<f64>> {
    let joints = &team.joints;
    let mut basis: Vec<Vec<f64>> = Vec::new();
    for dd in 0..2 {
        let idx = team.indices(dd);
        for &k in idx.iter().skip(1) {
            let (f, s) = (idx[0], joints[idx[0]].sign);
            let mut v = vec![0.0; joints.len()];
            v[f] = joints[k].sign;
            v[k] = -s;
            if v[f] < 0.0 {
                v.iter_mut().for_each(|x| *x = -*x);
            }
            basis.push(v);
        }
    }
    basis
}
