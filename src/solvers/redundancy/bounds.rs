//! `[objective.bounds]`: the joint bounds turned into a box lower ≤ x ≤ upper on the
//! command x at the level. At the velocity level the ranges give (q_max − q)/Tc; at the
//! acceleration level the velocity limits give (q̇_max − q̇)/Tc and the ranges
//! 2(q_max − q − q̇ Tc)/Tc² (Tc the sampling time).

use super::context::{Bounds, Ctx};
use super::Level;
use crate::error::InputError;
use crate::problem::task::BoundsSpec;
use crate::problem::NumVec;
use nalgebra::DVector;

/// A lower and an upper bound per joint.
type Pair = (DVector<f64>, DVector<f64>);

/// The bounds the file gives, evaluated.
struct Given {
    range: Option<Pair>,
    vel: Option<Pair>,
    acc: Option<Pair>,
    tc: Option<f64>,
}

/// The joint bounds on the command at the level (`None`: no bound applies).
pub fn bounds(ctx: &Ctx, b: &BoundsSpec) -> Result<Option<Bounds>, InputError> {
    let given = given(ctx, b)?;
    let Some((mut lo, mut hi)) = level_box(ctx, &given) else {
        return Ok(None);
    };
    if let (Some(tc), Some(range)) = (given.tc, &given.range) {
        apply_ranges(ctx, tc, range, &mut lo, &mut hi)?;
    }
    if ctx.level == Level::Acceleration {
        if let (Some(vel), Some(tc)) = (&given.vel, given.tc) {
            apply_velocity_limits(ctx, tc, vel, &mut lo, &mut hi)?;
        }
    }
    zero_inside(ctx, &lo, &hi)?;
    Ok(Some(Bounds {
        lower: lo,
        upper: hi,
    }))
}

fn vector(ctx: &Ctx, x: &Option<NumVec>, key: &str) -> Result<Option<DVector<f64>>, InputError> {
    x.as_ref()
        .map(|x| {
            ctx.env
                .vec(x, &format!("objective.bounds.{key}"), Some(ctx.n))
                .map(DVector::from_vec)
        })
        .transpose()
}

/// Missing sides of a pair are unbounded.
fn sides(n: usize, l: Option<DVector<f64>>, h: Option<DVector<f64>>) -> Pair {
    (
        l.unwrap_or_else(|| DVector::from_element(n, f64::NEG_INFINITY)),
        h.unwrap_or_else(|| DVector::from_element(n, f64::INFINITY)),
    )
}

/// A symmetric bound `name` or the pair `name_min`/`name_max`.
fn pair(
    ctx: &Ctx,
    sym: &Option<NumVec>,
    lo: &Option<NumVec>,
    hi: &Option<NumVec>,
    name: &str,
) -> Result<Option<Pair>, InputError> {
    let p = ctx.env.problem;
    let s = vector(ctx, sym, name)?;
    let l = vector(ctx, lo, &format!("{name}_min"))?;
    let h = vector(ctx, hi, &format!("{name}_max"))?;
    if let Some(s) = &s {
        if l.is_some() || h.is_some() {
            return Err(p.key_error(
                &format!("objective.bounds.{name}"),
                format!("give `{name}` (symmetric) or `{name}_min`/`{name}_max`, not both"),
                None,
            ));
        }
        if s.iter().any(|x| *x < 0.0) {
            return Err(p.key_error(
                &format!("objective.bounds.{name}"),
                "a symmetric bound must be ≥ 0",
                None,
            ));
        }
        return Ok(Some((-s.clone(), s.clone())));
    }
    match (l, h) {
        (None, None) => Ok(None),
        (l, h) => Ok(Some(sides(ctx.n, l, h))),
    }
}

fn given(ctx: &Ctx, b: &BoundsSpec) -> Result<Given, InputError> {
    let range = match (
        vector(ctx, &b.q_min, "q_min")?,
        vector(ctx, &b.q_max, "q_max")?,
    ) {
        (None, None) => None,
        (l, h) => Some(sides(ctx.n, l, h)),
    };
    let vel = pair(ctx, &b.qdot, &b.qdot_min, &b.qdot_max, "qdot")?;
    let acc = pair(ctx, &b.qddot, &b.qddot_min, &b.qddot_max, "qddot")?;
    let tc = match &b.sampling_time {
        Some(t) => {
            let x = ctx.env.num(t, "objective.bounds.sampling_time")?;
            if x <= 0.0 {
                return Err(ctx.env.problem.error(
                    "objective.bounds.sampling_time",
                    t.span.clone(),
                    "the sampling time must be > 0",
                    None,
                ));
            }
            Some(x)
        }
        None => None,
    };
    Ok(Given {
        range,
        vel,
        acc,
        tc,
    })
}

/// The bounds on the command itself at the level, before ranges and velocity limits.
fn level_box(ctx: &Ctx, g: &Given) -> Option<Pair> {
    let n = ctx.n;
    // Bounds that the sampling time turns into bounds at the level start from R^n.
    let converted = g.tc.is_some()
        && (g.range.is_some() || (ctx.level == Level::Acceleration && g.vel.is_some()));
    let own = match ctx.level {
        Level::Velocity => g.vel.clone(),
        Level::Acceleration => g.acc.clone(),
        Level::Jerk => return None,
    };
    own.or_else(|| converted.then(|| sides(n, None, None)))
}

fn violated(ctx: &Ctx, what: &str, i: usize, x: f64, lo: f64, hi: f64) -> InputError {
    ctx.env.problem.key_error(
        "objective.bounds",
        format!(
            "joint {}: the current {what} {x:.6} already violates its bound [{lo}, {hi}]",
            i + 1
        ),
        Some("the state must satisfy the bounds; check [configuration] and the bounds"),
    )
}

/// The ranges reached within one sampling time.
fn apply_ranges(
    ctx: &Ctx,
    tc: f64,
    (qlo, qhi): &Pair,
    lo: &mut DVector<f64>,
    hi: &mut DVector<f64>,
) -> Result<(), InputError> {
    for i in 0..ctx.n {
        let qi = ctx.q[i];
        if qi < qlo[i] - 1e-12 || qi > qhi[i] + 1e-12 {
            return Err(violated(ctx, "position", i, qi, qlo[i], qhi[i]));
        }
        match ctx.level {
            Level::Velocity => {
                lo[i] = lo[i].max((qlo[i] - qi) / tc);
                hi[i] = hi[i].min((qhi[i] - qi) / tc);
            }
            _ => {
                let w = ctx.qd[i] * tc;
                lo[i] = lo[i].max(2.0 * (qlo[i] - qi - w) / (tc * tc));
                hi[i] = hi[i].min(2.0 * (qhi[i] - qi - w) / (tc * tc));
            }
        }
    }
    Ok(())
}

/// The velocity limits reached within one sampling time (acceleration level).
fn apply_velocity_limits(
    ctx: &Ctx,
    tc: f64,
    (vlo, vhi): &Pair,
    lo: &mut DVector<f64>,
    hi: &mut DVector<f64>,
) -> Result<(), InputError> {
    for i in 0..ctx.n {
        let v = ctx.qd[i];
        if v < vlo[i] - 1e-12 || v > vhi[i] + 1e-12 {
            return Err(violated(ctx, "velocity", i, v, vlo[i], vhi[i]));
        }
        lo[i] = lo[i].max((vlo[i] - v) / tc);
        hi[i] = hi[i].min((vhi[i] - v) / tc);
    }
    Ok(())
}

/// A state inside its bounds leaves x = 0 feasible.
fn zero_inside(ctx: &Ctx, lo: &DVector<f64>, hi: &DVector<f64>) -> Result<(), InputError> {
    for i in 0..ctx.n {
        if lo[i] > 0.0 || hi[i] < 0.0 {
            return Err(ctx.env.problem.key_error(
                "objective.bounds",
                format!(
                    "joint {}: the bounds on {} at this state, [{:.6}, {:.6}], exclude zero: \
                     the state already violates a bound",
                    i + 1,
                    ctx.level.symbol(),
                    lo[i],
                    hi[i]
                ),
                Some("the state must satisfy the bounds; check [configuration] and the bounds"),
            ));
        }
    }
    Ok(())
}
