//! The sections of the `time_scaling` solver: `[trajectory]`, `[bounds]` and
//! `[scaling]`.

use super::value::{Name, Num, NumOrVec, NumVec};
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
