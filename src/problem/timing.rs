//! The sections of the timing solvers: `[trajectory]`, `[bounds]` and `[scaling]`
//! (`time_scaling`), and `[team]` (`cooperative`).

use super::value::{Name, Num, NumOrVec, NumVec};
use super::Env;
use crate::error::InputError;
use serde::Deserialize;
use toml::Spanned;

/// `[trajectory]`: a rest-to-rest motion.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectorySection {
    /// `joint` (default: a straight line in joint space) or `cartesian` (a straight line
    /// of the end-effector position between the positions at `start` and `goal`).
    pub space: Option<Name>,
    /// Start configuration q(0) [rad | m], one per joint.
    pub start: NumVec,
    /// Goal configuration q(T) [rad | m], one per joint.
    pub goal: NumVec,
    /// `cubic`, `quintic`, `bang_bang`, `trapezoidal` or `minimum_time`.
    pub profile: Name,
    /// `trapezoidal`: the acceleration phase as a fraction of T, in (0, ½].
    pub accel_fraction: Option<Num>,
    /// Samples of the normalized time grid before refinement (default 400, ≥ 20).
    pub samples: Option<Spanned<i64>>,
}

/// `[bounds]`: actuator limits.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundsSection {
    /// |τ_i| ≤ τ_max,i [N·m | N]: one value for every joint, or one per joint.
    pub torque: NumOrVec,
    /// |q̇_i| ≤ v_max,i [rad/s | m/s] (`minimum_time` only): one value or one per joint.
    pub velocity: Option<NumOrVec>,
}

/// `[scaling]`: a given motion time to check and, if needed, scale uniformly.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScalingSection {
    /// The motion time T [s], > 0.
    pub duration: Num,
    /// The torque bound for this part (default: `[bounds].torque`).
    pub torque: Option<NumOrVec>,
}

/// `[team]`: Cartesian robots holding one payload along a straight path.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamSection {
    /// Gravity in the plane of motion [m/s²] (`[0, 0]` for a horizontal plane).
    pub gravity: NumVec,
    /// Payload mass m_p [kg].
    pub payload_mass: Num,
    /// Start and goal of the payload, world x–y [m].
    pub start: NumVec,
    pub goal: NumVec,
    /// Optional bound on the payload speed along the path [m/s].
    pub speed_max: Option<Num>,
    pub robots: Spanned<Vec<Spanned<TeamRobot>>>,
}

/// One Cartesian (PP) robot of the team.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamRobot {
    /// A short name (`A`, `B`).
    pub name: Name,
    /// World directions of joints 1 and 2: `x`, `-x`, `y`, `-y` (one along x, one along y).
    pub axes: Spanned<Vec<Name>>,
    /// Masses [kg] of link 1 (moved by joint 1 only) and link 2 (moved by both).
    pub masses: NumVec,
    /// |τ_i| ≤ force_max [N]: one value for both joints, or one per joint.
    pub force_max: NumOrVec,
    /// Weight w of this robot's forces in min Σ w τ² (default 1).
    pub weight: Option<Num>,
}

/// A per-joint vector from one value (repeated) or a list of exactly `n`.
pub fn per_joint(env: &Env, v: &NumOrVec, key: &str, n: usize) -> Result<Vec<f64>, InputError> {
    match v {
        NumOrVec::One(x) => Ok(vec![env.num(x, key)?; n]),
        NumOrVec::Many(xs, span) => {
            if xs.len() != n {
                return Err(env.problem.error(
                    key,
                    span.clone(),
                    format!("has {} entries, expected {n}", xs.len()),
                    Some(format!(
                        "give one value for all, or {n} values (one per joint)"
                    )),
                ));
            }
            xs.iter()
                .enumerate()
                .map(|(i, x)| env.num(x, &format!("{key}[{i}]")))
                .collect()
        }
    }
}

/// Like [`per_joint`], and every entry must be > 0.
pub fn positive_per_joint(
    env: &Env,
    v: &NumOrVec,
    key: &str,
    n: usize,
) -> Result<Vec<f64>, InputError> {
    let out = per_joint(env, v, key, n)?;
    if let Some((i, x)) = out.iter().enumerate().find(|(_, x)| **x <= 0.0) {
        return Err(env.problem.error(
            key,
            v.span(),
            format!("entry {} is {x}: a bound must be > 0", i + 1),
            Some("give positive bounds".into()),
        ));
    }
    Ok(out)
}
