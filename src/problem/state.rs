//! `[configuration]`: the state of the robot (q, q̇, q̈) at which a solver evaluates.

use super::value::NumVec;
use serde::Deserialize;

/// `[configuration]`: the robot state.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfigurationSection {
    /// Joint positions q [rad | m], one per joint.
    pub q: NumVec,
    /// Joint velocities q̇ [rad/s | m/s]; zero when omitted.
    pub qdot: Option<NumVec>,
    /// Joint accelerations q̈ (for solvers that take them).
    pub qddot: Option<NumVec>,
}
