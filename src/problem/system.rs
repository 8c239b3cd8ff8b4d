//! The sections of a `linear_system` problem file: `[system]` (bodies, springs,
//! dampers, external forces, sensors), `[[control]]` (one law per actuator) and
//! `[analysis]` (a numeric instance, alternatives, simulation). Plain serde structs;
//! the solver validates names and values.

use super::value::{Name, Num};
use serde::Deserialize;
use std::collections::BTreeMap;
use toml::Spanned;

/// `[system]`: a linear mechanical system M q̈ + D q̇ + K q = f + B u.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemSection {
    /// One entry per coordinate (a mass on a line or a rotational inertia).
    pub bodies: Spanned<Vec<BodyDecl>>,
    #[serde(default)]
    pub springs: Vec<SpringDecl>,
    #[serde(default)]
    pub dampers: Vec<DamperDecl>,
    /// Constant external forces (gravity, disturbances) [N | N·m].
    #[serde(default)]
    pub forces: Vec<ForceDecl>,
    #[serde(default)]
    pub sensors: Vec<SensorDecl>,
}

/// A body: `{ name = "q1", mass = "m1" }` or `{ name = "theta", inertia = "J" }`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyDecl {
    /// The coordinate's name (position [m] or angle [rad]), zero at rest with every
    /// spring undeformed.
    pub name: Name,
    /// Mass [kg] (translational body).
    pub mass: Option<Num>,
    /// Inertia [kg·m²] (rotational body).
    pub inertia: Option<Num>,
}

/// A spring `{ name = "K", between = ["q1", "q2"], stiffness = "K" }`; `"ground"` as
/// the second name ties it to the ground. Its force on the first body is −k (x₁ − x₂).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpringDecl {
    /// Name for sensors (`spring_force = "..."`); defaults to `spring1`, `spring2`, ...
    pub name: Option<Name>,
    pub between: Spanned<Vec<String>>,
    /// Stiffness [N/m | N·m/rad] of a linear spring.
    pub stiffness: Option<Num>,
    /// A nonlinear conservative spring: its potential U(δ) [J] of the deformation
    /// δ = x₁ − x₂, written in the `[define]` language (`"k1*delta^2/2 + k3*delta^4/4"`).
    pub potential: Option<Spanned<String>>,
    /// A nonlinear spring given by its force on the first body F(δ) [N | N·m]
    /// (`"-k1*delta - k3*delta^3"`), instead of `potential`.
    pub force: Option<Spanned<String>>,
}

/// A viscous damper `{ between = ["xr", "ground"], damping = "b_r" }` [N·s/m].
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DamperDecl {
    pub between: Spanned<Vec<String>>,
    pub damping: Num,
}

/// A constant external force on a body.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceDecl {
    pub body: Name,
    pub force: Num,
}

/// A sensor: exactly one of `position`, `velocity` (a body's name) or `spring_force`
/// (a spring's name, measuring k (x₁ − x₂)), optionally scaled by `gain`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorDecl {
    /// The measurement's name, used by the control laws.
    pub name: Name,
    pub position: Option<Name>,
    pub velocity: Option<Name>,
    pub spring_force: Option<Name>,
    pub gain: Option<Num>,
}

/// `[[control]]`: the force of one actuator,
/// u = K_P (r − y) + K_I ∫(r − y) dt − K_D ẏ + Σ g_k y_k + u_ffw.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlDecl {
    /// The law's name (`F1`); defaults to `u1`, `u2`, ...
    pub name: Option<Name>,
    /// The body the force acts on.
    pub actuator: Name,
    /// `P`, `PD`, `PI` or `PID`: which of `kp`, `ki`, `kd` are given.
    pub law: Name,
    /// The sensor whose error r − y the law uses.
    pub measurement: Name,
    /// The constant reference r (default 0).
    pub reference: Option<Num>,
    pub kp: Option<Num>,
    pub ki: Option<Num>,
    pub kd: Option<Num>,
    /// `PD` only, instead of `kp` and `kd`: the two real closed-loop poles of the body
    /// the law drives, `[p1, p2]`; the gains solve m s² + (d + k_d) s + (k + k_p) =
    /// m (s − p1)(s − p2).
    pub poles: Option<super::NumVec>,
    /// `PD` only, with `damping_ratio`, instead of `kp` and `kd`: the body's loop becomes
    /// m (s² + 2ζω_n s + ω_n²) [rad/s].
    pub natural_frequency: Option<Num>,
    /// ζ of `natural_frequency` [-].
    pub damping_ratio: Option<Num>,
    /// A constant feedforward u_ffw.
    pub feedforward: Option<Num>,
    /// Extra static feedback Σ g_k y_k: `[{ measurement = "y2", gain = "-K" }]`.
    #[serde(default)]
    pub feedback: Vec<FeedbackDecl>,
}

/// One extra feedback term `gain · measurement`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeedbackDecl {
    pub measurement: Name,
    pub gain: Num,
}

/// `[analysis]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnalysisSection {
    /// Values of the free symbols for the numeric checks (eigenvalues, Routh signs,
    /// simulation); the symbolic results stay symbolic.
    pub instance: Option<Spanned<BTreeMap<String, Num>>>,
    /// Compute the constant feedforward that puts the equilibrium on the target
    /// (default true when the equilibrium misses it).
    pub feedforward: Option<bool>,
    /// The integral alternative: one integral gain per control law, in order.
    pub integral_gains: Option<super::NumVec>,
    /// Build the Routh table of the closed loop: default when the loop has integral
    /// action or the energy argument does not decide.
    pub routh: Option<bool>,
    /// Transfer functions (single-loop systems; default true there).
    pub transfer: Option<bool>,
    /// Without `[[control]]`: the body a force u acts on, for the transfer functions
    /// y(s)/u(s) of the free system to each sensor.
    pub input: Option<Name>,
    /// Step response from rest at the origin, with the numeric instance.
    pub simulate: Option<SimulateDecl>,
    /// With nonlinear springs: where to look for the equilibria, at the instance.
    pub equilibria: Option<EquilibriaDecl>,
}

/// `equilibria = { interval = [-3, 3], samples = 200 }`: every equilibrium with each
/// coordinate in the interval (default [−10, 10]), searched from `samples` starts per
/// coordinate (default 200 for one body; at most 4096 starts in all).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EquilibriaDecl {
    pub interval: Option<super::NumVec>,
    pub samples: Option<Spanned<i64>>,
}

/// `simulate = { duration = 10, step = 0.001 }` [s].
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulateDecl {
    pub duration: Num,
    pub step: Option<Num>,
}
