//! `[law]`: a control law of the course for `solver = "control"` (the scheme, its gains
//! as numbers or symbols, the set-point and the data of the gain conditions). Which keys
//! a scheme takes is checked by the solver (docs/control.md).

use super::value::{MatOrDiag, Name, NameList, Num, NumVec};
use serde::Deserialize;

/// `[law]`: which scheme, its gains and the data of its conditions.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LawSection {
    /// `pd_gravity`, `pd_gravity_desired`, `feedback_linearization`, `passivity`,
    /// `adaptive_slotine_li`, `cartesian_pd_gravity`, `cartesian_feedback_linearization`,
    /// `iterative_learning`.
    pub scheme: Name,
    /// Proportional gain K_P (n×n; a scalar, a diagonal or full rows) [N m/rad | N/m].
    pub kp: Option<MatOrDiag>,
    /// Derivative gain K_D, shaped as `kp` [N m s/rad | N s/m].
    pub kd: Option<MatOrDiag>,
    /// Λ of the reference velocity q̇_r = q̇_d + Λ e (default K_D⁻¹ K_P) [1/s].
    pub lambda: Option<MatOrDiag>,
    /// Γ of the update law dâ/dt = Γ Yᵀ (q̇_r − q̇) (adaptive_slotine_li; default γ I).
    pub gamma: Option<MatOrDiag>,
    /// The set-point q_d [rad | m] (regulation; constant angles for an exact g(q_d)).
    pub q_d: Option<NumVec>,
    /// The Cartesian set-point p_d [m] (cartesian_pd_gravity,
    /// cartesian_feedback_linearization).
    pub p_d: Option<NumVec>,
    /// Viscous friction coefficients F_v, one per joint (τ_f = F_v q̇).
    pub friction: Option<NumVec>,
    /// Symbols known to the controller (in Y, not in a); default: the geometric ones.
    pub known: Option<NameList>,
    /// Iterative learning: the factor β of u = β K_P (q_d − q) − K_D q̇ + u_{k−1} (> 0).
    pub beta: Option<Num>,
    /// Iterative learning: the tolerance on ‖q_k − q_d‖ [rad | m].
    pub tolerance: Option<Num>,
    /// Iterative learning: the first feedforward u_0 (default 0) [N m | N].
    pub u0: Option<NumVec>,
    /// Iterative learning: the largest number of iterations computed (default 50).
    pub iterations: Option<Num>,
    /// Box torque bounds |τ_i| ≤ T_i for the largest gains at `[configuration]` [N m | N].
    pub torque_bound: Option<NumVec>,
}
