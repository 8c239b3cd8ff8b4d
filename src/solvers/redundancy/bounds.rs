//! `[objective.bounds]`: the joint bounds turned into a box lower ≤ x ≤ upper on the
//! command x at the level. At the velocity level the ranges give (q_max − q)/Tc; at the
//! acceleration level the velocity limits give (q̇_max − q̇)/Tc and the ranges
//! 2(q_max − q − q̇ Tc)/Tc² (Tc the sampling time). The bounds come read and checked
//! from [`input::bounds`](super::input::bounds).

use super::context::Bounds;
use super::failure::RedundancyError;
use super::input::{BoundPair, BoundsInput};
use super::Level;
use nalgebra::DVector;

/// The joint bounds on the command at the level, at the state (q, q̇).
pub fn level_bounds(
    b: &BoundsInput,
    level: Level,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> Result<Bounds, RedundancyError> {
    let (mut lo, mut hi) = b.own.clone();
    if let (Some(tc), Some(range)) = (b.tc, &b.range) {
        apply_ranges(level, tc, range, q, qd, (&mut lo, &mut hi));
    }
    if level == Level::Acceleration {
        if let (Some(vel), Some(tc)) = (&b.vel, b.tc) {
            apply_velocity_limits(tc, vel, qd, (&mut lo, &mut hi));
        }
    }
    if let Some(joint) = (0..lo.len()).find(|i| lo[*i] > 0.0 || hi[*i] < 0.0) {
        return Err(RedundancyError::BoundsExcludeZero {
            joint,
            lower: lo[joint],
            upper: hi[joint],
        });
    }
    Ok(Bounds {
        lower: lo,
        upper: hi,
    })
}

/// The ranges reached within one sampling time.
fn apply_ranges(
    level: Level,
    tc: f64,
    (qlo, qhi): &BoundPair,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    (lo, hi): (&mut DVector<f64>, &mut DVector<f64>),
) {
    for i in 0..q.len() {
        let qi = q[i];
        match level {
            Level::Velocity => {
                lo[i] = lo[i].max((qlo[i] - qi) / tc);
                hi[i] = hi[i].min((qhi[i] - qi) / tc);
            }
            _ => {
                let w = qd[i] * tc;
                lo[i] = lo[i].max(2.0 * (qlo[i] - qi - w) / (tc * tc));
                hi[i] = hi[i].min(2.0 * (qhi[i] - qi - w) / (tc * tc));
            }
        }
    }
}

/// The velocity limits reached within one sampling time (acceleration level).
fn apply_velocity_limits(
    tc: f64,
    (vlo, vhi): &BoundPair,
    qd: &DVector<f64>,
    (lo, hi): (&mut DVector<f64>, &mut DVector<f64>),
) {
    for i in 0..qd.len() {
        let v = qd[i];
        lo[i] = lo[i].max((vlo[i] - v) / tc);
        hi[i] = hi[i].min((vhi[i] - v) / tc);
    }
}
