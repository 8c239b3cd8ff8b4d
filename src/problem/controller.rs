//! `[controller]` and `[simulation]`: the control law with its gains and set-points, and
//! how the closed loop is integrated (horizon, tolerances, saturation, initial errors,
//! stop conditions). Read by `solver = "simulation"`.

use super::value::{MatOrDiag, Name, Num, NumOrVec, NumVec};
use serde::Deserialize;
use toml::Spanned;

/// `[controller]`: which law, its gains and targets. Which keys a law takes is listed
/// in the README; a key the law does not use is rejected.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSection {
    /// `pd_gravity`, `computed_torque`, `cartesian_computed_torque`, `null_space`,
    /// `joint_decomposition`.
    pub law: Name,
    /// Joint set-point q_d [rad | m] (joint laws).
    pub q_d: Option<NumVec>,
    /// End-effector set-point p_d [m] (task laws); default f(q) at `[configuration]`.
    pub p_d: Option<NumVec>,
    /// Proportional gain K_P: n×n (joint laws) or m×m (task laws) [1/s²]; a scalar,
    /// a diagonal or full rows.
    pub kp: Option<MatOrDiag>,
    /// Derivative gain K_D, shaped as `kp` [1/s].
    pub kd: Option<MatOrDiag>,
    /// Null-space damping K_v (n×n) [1/s] (`cartesian_computed_torque`, `null_space`).
    pub kv: Option<MatOrDiag>,
    /// The joint with its own target (1-based; `null_space`, `joint_decomposition`).
    pub joint: Option<Num>,
    /// That joint's target q_k,d [rad | m].
    pub target: Option<Num>,
    /// `joint_decomposition`: k_p,k [1/s²] and k_d,k [1/s] of the joint PD, eq. (14).
    pub kp_joint: Option<Num>,
    pub kd_joint: Option<Num>,
    /// `null_space`: the gain α [1/s²] of the null-space joint target, eq. (12).
    pub alpha: Option<Num>,
    /// The controller's model, when it differs from the plant's.
    pub model: Option<ControllerModel>,
}

/// `[controller.model]`: model mismatch.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerModel {
    /// Factor on every body's mass and inertia in the controller's model (a scalar, or one
    /// per link): 1.2 means the controller believes the links 20 % heavier.
    pub mass_scale: Option<NumOrVec>,
}

/// `[simulation]`: integration and stopping.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSection {
    /// Final time [s].
    pub horizon: Num,
    /// Relative local error tolerance of the integrator (default 1e-9).
    pub rtol: Option<Num>,
    /// Absolute local error tolerance (default 1e-12).
    pub atol: Option<Num>,
    /// Largest integrator step [s] (default horizon/500).
    pub max_step: Option<Num>,
    /// `--csv` and `--plot` write the integrator steps at least this far apart [s]
    /// (default horizon/500; 0 writes every step). The last step is always written.
    pub output_interval: Option<Num>,
    /// |τ_i| ≤ limit [N·m | N]: a scalar or one per joint.
    pub torque_limit: Option<NumOrVec>,
    /// Added to `[configuration]` q: the plant starts off the nominal configuration.
    pub q_error: Option<NumVec>,
    /// Added to `[configuration]` qdot.
    pub qdot_error: Option<NumVec>,
    /// Convergence tolerance on each target error and on ‖q̇‖ (default 1e-6).
    pub tolerance: Option<Num>,
    /// Stop as soon as every target is within `tolerance` (default false).
    pub stop_at_convergence: Option<Spanned<bool>>,
    /// Stop when |det J12| (decomposition) or σ_min(J) falls to this (default 1e-6).
    pub singular_threshold: Option<Num>,
}
