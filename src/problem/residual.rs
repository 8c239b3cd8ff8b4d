//! `[residual]`: collision detection and isolation by the momentum and energy residuals
//! (solver `residual`): which residuals, their gains, the contacts and actuator faults
//! to assess, and the optional simulation of the residual's time response.

use super::value::{Name, NameList, Num, NumOrVec, NumVec};
use serde::Deserialize;

/// `[residual]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResidualSection {
    /// `momentum` (default), `energy`, or a list of both.
    pub kind: Option<NameList>,
    /// K_I of the momentum residual [1/s]: a scalar (K_I = k I) or one per joint, > 0.
    pub gain: Option<NumOrVec>,
    /// k_E of the energy residual [1/s], > 0 (default: the smallest entry of `gain`, else 1).
    pub energy_gain: Option<Num>,
    /// |component| ≤ tolerance reads as zero in the detection verdicts (default 1e-9).
    pub tolerance: Option<Num>,
    /// Contact forces on links.
    #[serde(default)]
    pub contacts: Vec<ContactDecl>,
    /// Actuator faults: an extra generalized force on a joint.
    #[serde(default)]
    pub faults: Vec<FaultDecl>,
    /// Contact forces (and points) to estimate from given residual values.
    #[serde(default)]
    pub estimates: Vec<EstimateDecl>,
    /// `[residual.simulation]`: simulate the time response of each case.
    pub simulation: Option<ResidualSimulation>,
}

/// `{ link, point, force, frame, time, name }`: a force F applied at a point of a link.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactDecl {
    /// The report section's name (default `contact1`, `contact2`, …).
    pub name: Option<Name>,
    /// The link hit (1-based).
    pub link: Num,
    /// The contact point in the link frame [m]: planar: a distance along the link or a
    /// 2-vector; DH: a 3-vector.
    pub point: NumOrVec,
    /// The contact force [N]: 2 entries (planar) or 3 (DH).
    pub force: NumVec,
    /// `base` (default): `force` in the base frame; `link`: in the frame of the link.
    pub frame: Option<Name>,
    /// The instant the force is applied as a step [s] (default 0).
    pub time: Option<Num>,
}

/// `{ joint, torque, time, name }`: an actuator fault, an extra force/torque on a joint.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultDecl {
    pub name: Option<Name>,
    /// The faulty joint (1-based).
    pub joint: Num,
    /// The fault's generalized force [N·m | N].
    pub torque: Num,
    /// The instant of the step [s] (default 0).
    pub time: Option<Num>,
}

/// `[residual.simulation]`: the robot, a law, the force from its instant, the residual.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResidualSimulation {
    /// Final time [s] (default: the case's instant + 5/k_min).
    pub horizon: Option<Num>,
    /// `compensated` (default: τ = c + g − τ_ext, so q̈ = 0) or `gravity` (τ = g(q)).
    pub law: Option<Name>,
    /// Start from rest at the state's q (default false: the state's q̇).
    pub from_rest: Option<bool>,
    /// Relative tolerance of the integrator (default 1e-10).
    pub rtol: Option<Num>,
}

/// `{ link, residual, point, name }`: the steady residual r = J_kᵀ F of a contact on a
/// link, from which F (and, without `point`, the point along the link) is estimated.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimateDecl {
    pub name: Option<Name>,
    /// The link in contact (1-based).
    pub link: Num,
    /// The residual values [N·m | N], one per joint.
    pub residual: NumVec,
    /// The contact point in the link frame; omitted: estimated on the link (planar).
    pub point: Option<NumOrVec>,
}
