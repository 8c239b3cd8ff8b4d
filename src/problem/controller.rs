//! `[controller]` and `[simulation]`: the control law with its gains and set-points, and
//! how the closed loop is integrated (horizon, tolerances, saturation, initial errors,
//! stop conditions). Read by `solver = "simulation"`.

use super::define::DefineTable;
use super::value::{MatOrDiag, Name, Num, NumOrVec, NumVec};
use serde::Deserialize;
use toml::Spanned;

/// `[controller]`: which law, its gains and targets. Which keys a law takes is listed
/// in the README; a key the law does not use is rejected.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSection {
    /// `pd_gravity`, `computed_torque`, `cartesian_computed_torque`, `null_space`,
    /// `joint_decomposition` (or `tau` instead).
    pub law: Option<Name>,
    /// A law written in the `[define]` language, evaluated at every integration step:
    /// `tau = "M*(qddot_d + KD*(qdot_d - qdot) + KP*(q_d - q)) + c + g"` [N·m | N].
    pub tau: Option<Spanned<String>>,
    /// Named constants of `tau` (gains, set-points), in order: numbers, arrays, rows of
    /// numbers, or constant expressions (`KP = "diag([100, 100, 100])"`).
    pub constants: Option<Spanned<DefineTable>>,
    /// The reference trajectory of `tau`: `q_d`, `qdot_d`, `qddot_d` of t.
    pub reference: Option<ReferenceSection>,
    /// The law's own states, integrated with the plant, in order: each
    /// `name = { initial = "...", rate = "..." }` (an expression of the language for
    /// z(0), evaluated at t = 0 at the initial state, and for ż; every state's name is
    /// readable in `tau`, the constants and every rate).
    pub states: Option<Spanned<DefineTable>>,
    /// The tracked error of `tau` (a k×1 expression, e.g. the Cartesian error in a path
    /// frame `R'*(p_d - p)`): the targets of the convergence table, instead of
    /// q_d − q.
    pub error: Option<Spanned<String>>,
    /// Its rate (k×1), for `stop_at_convergence` and the report.
    pub error_rate: Option<Spanned<String>>,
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

/// `[controller.reference]`: a trajectory q_d(t), q̇_d(t), q̈_d(t) for `tau`, as
/// `[define]`-language expressions of t, or a rest-to-rest `profile` from
/// `[configuration]` q to `q_final` in `duration` seconds (held after it).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSection {
    pub q_d: Option<Spanned<String>>,
    pub qdot_d: Option<Spanned<String>>,
    pub qddot_d: Option<Spanned<String>>,
    /// `cubic` or `quintic` (any rest-to-rest timing law of `time_scaling`).
    pub profile: Option<Name>,
    pub q_final: Option<NumVec>,
    /// [s].
    pub duration: Option<Num>,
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
    /// The plant's own parameters where they differ from `[robot]` (the controller's
    /// nominal model): a model mismatch.
    pub plant: Option<PlantSection>,
    /// A contact force on a link point, τ_ext = J_kᵀ F.
    pub contact: Option<ContactSection>,
    /// An actuator fault: a torque added to the command.
    pub fault: Option<FaultSection>,
}

/// `[simulation.plant]`: overrides of `[robot]` for the plant.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSection {
    /// Gravity [m/s²] as in `[robot]`.
    pub gravity: Option<NumVec>,
    /// One table per link of `[robot]`, in order, with the keys that differ (`{}` for
    /// none): `length`, `angle`, `a`, `alpha`, `d`, `theta`, `mass`, `com`, `inertia`.
    pub links: Option<toml::Spanned<Vec<toml::Spanned<PlantLink>>>>,
}

/// The keys of one link that the plant overrides.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantLink {
    pub length: Option<Num>,
    pub angle: Option<Num>,
    pub a: Option<Num>,
    pub alpha: Option<Num>,
    pub d: Option<Num>,
    pub theta: Option<Num>,
    pub mass: Option<Num>,
    pub com: Option<NumOrVec>,
    pub inertia: Option<MatOrDiag>,
}

/// `[simulation.contact]`: a force F [N] (base frame: 2 entries planar, 3 spatial) at a
/// point of link `link` (1-based; planar: distance along the link or a 2-vector in its
/// frame; DH: a 3-vector in frame i) [m], on while `from ≤ t < until` [s].
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSection {
    pub link: Num,
    pub point: NumOrVec,
    pub force: NumVec,
    pub from: Option<Num>,
    pub until: Option<Num>,
}

/// `[simulation.fault]`: a torque [N·m | N] per joint added to the command while
/// `from ≤ t < until` [s].
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSection {
    pub tau: NumVec,
    pub from: Option<Num>,
    pub until: Option<Num>,
}
