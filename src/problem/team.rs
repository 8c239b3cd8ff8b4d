//! The section of the `cooperative` solver: `[team]`, Cartesian robots that carry one
//! payload.

use super::value::{Name, Num, NumOrVec, NumVec};
use serde::Deserialize;
use toml::Spanned;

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
