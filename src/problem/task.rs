//! `[task]` / `[[task]]` and `[objective]`: what a redundant robot must do and how the
//! redundancy is resolved (used by `solver = "redundancy"`).
//!
//! `[task]` holds one task; `[[task]]` tables list several, highest priority first.
//! `[objective]` either lists acceleration-level objectives (`minimize`, the torque
//! comparison of 13 Feb 2023) or resolution schemes (`schemes`) at a `level`.

use super::value::{MatOrDiag, Name, Num, NumOrVec, NumVec};
use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;
use toml::Spanned;

/// `[task]` (one task) or `[[task]]` (several, highest priority first).
#[derive(Debug, Clone)]
pub struct TaskSection {
    pub tasks: Vec<TaskSpec>,
}

impl<'de> Deserialize<'de> for TaskSection {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = TaskSection;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a [task] table or [[task]] tables")
            }
            fn visit_map<A: MapAccess<'de>>(self, m: A) -> Result<TaskSection, A::Error> {
                let t = TaskSpec::deserialize(de::value::MapAccessDeserializer::new(m))?;
                Ok(TaskSection { tasks: vec![t] })
            }
            fn visit_seq<A: SeqAccess<'de>>(self, s: A) -> Result<TaskSection, A::Error> {
                let tasks = Vec::<TaskSpec>::deserialize(de::value::SeqAccessDeserializer::new(s))?;
                Ok(TaskSection { tasks })
            }
        }
        d.deserialize_any(V)
    }
}

/// One task r = f(q) and what it must do.
///
/// Kinds: `position` (planar x, y or spatial x, y, z of the end effector, or of a point
/// of `link`), `pose` (planar x, y, φ), `angle` (planar absolute angle of `link`),
/// `distance` (ρ = ‖p − center‖), `linear` (r = C q), `jacobian` (J given, no robot),
/// `implicit` (r = h(q) written by the user, J = ∂h/∂q derived).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    pub kind: Name,
    /// The link (1-based) that carries the point or whose angle is the task (default: last).
    pub link: Option<Spanned<i64>>,
    /// The point in the link frame [m]: planar `along` or `[along, across]`, spatial
    /// `[x, y, z]`; default the link's tip.
    pub offset: Option<NumOrVec>,
    /// Keep only these coordinates of a position task, e.g. `["y"]`.
    pub components: Option<super::NameList>,
    /// `distance`: the point ρ is measured from (default the base origin) [m].
    pub center: Option<NumVec>,
    /// `linear`: the row (or rows) C of r = C q.
    pub coefficients: Option<MatOrDiag>,
    /// `jacobian`: the m×n Jacobian itself.
    pub jacobian: Option<MatOrDiag>,
    /// `jacobian`: the drift term at the level (J̇q̇ or 2J̇q̈ + J̈q̇); zero when omitted.
    pub drift: Option<NumOrVec>,
    /// `implicit`: the task function h(q) (a column, `[define]` language); the task is
    /// h(q) = 0 unless `value` says otherwise.
    pub h: Option<Spanned<String>>,
    /// Desired value r_d (feedback on e = r_d − r with `kp`).
    pub value: Option<NumOrVec>,
    /// The task error e itself, instead of `value`.
    pub error: Option<NumOrVec>,
    /// Desired ṙ_d [m/s, rad/s].
    pub velocity: Option<NumOrVec>,
    /// Desired r̈_d [m/s², rad/s²].
    pub acceleration: Option<NumOrVec>,
    /// Desired r⃛_d [m/s³, rad/s³].
    pub jerk: Option<NumOrVec>,
    /// Gain on the error e (scalar, diagonal or matrix).
    pub kp: Option<MatOrDiag>,
    /// Gain on the velocity error ṙ_d − ṙ (acceleration and jerk levels).
    pub kd: Option<MatOrDiag>,
    /// Gain on the acceleration error r̈_d − r̈ (jerk level).
    pub ka: Option<MatOrDiag>,
}

/// `[objective]`: how the redundancy is resolved.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectiveSection {
    /// Acceleration-level objectives compared by torque: `joint_acceleration`,
    /// `absolute_joint_acceleration`, `inertia_weighted_acceleration`, `torque`,
    /// `weighted_acceleration`, `weighted_torque`.
    pub minimize: Option<Spanned<Vec<Name>>>,
    /// `velocity`, `acceleration` (default) or `jerk`: the command is q̇, q̈ or q⃛.
    pub level: Option<Name>,
    /// `relative` (default) or `absolute`: joint variables are absolute link angles
    /// (planar all-revolute chains).
    pub coordinates: Option<Name>,
    /// The schemes to run and compare: names, or `{ scheme = "...", tasks = [2, 1] }`.
    pub schemes: Option<Spanned<Vec<SchemeSpec>>>,
    /// The user matrix W (`weighted` schemes).
    pub weight: Option<MatOrDiag>,
    /// Damped least squares: μ ≥ 0 in Jᵀ(J Jᵀ + μ² I)⁻¹.
    pub damping: Option<Num>,
    /// A null-space command x₀ added as (I − J#J) x₀.
    pub null_space: Option<NumVec>,
    /// Null-space damping K_v: q̈₀ = −K_v q̇ (acceleration level).
    pub null_space_damping: Option<MatOrDiag>,
    /// x₀ = ±α ∇H for an objective H.
    pub gradient: Option<GradientSpec>,
    /// Reduced gradient: the m joints (1-based) whose columns form the invertible J_a.
    pub decomposition: Option<Spanned<Vec<i64>>>,
    /// Joint bounds for SNS and task scaling (and ranges for the joint-range H).
    pub bounds: Option<BoundsSpec>,
}

/// One scheme of `schemes`.
#[derive(Debug, Clone)]
pub struct SchemeSpec {
    pub scheme: String,
    /// The tasks it uses (1-based), in priority order; default all, as listed.
    pub tasks: Option<Vec<i64>>,
    /// Section id in the report (default the scheme name).
    pub id: Option<String>,
    /// `weighted` only: this scheme's W (n×n, a diagonal or a scalar), instead of
    /// `[objective] weight`, so that several weightings run side by side.
    pub weight: Option<MatOrDiag>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SchemeTable {
    scheme: String,
    tasks: Option<Vec<i64>>,
    id: Option<String>,
    weight: Option<MatOrDiag>,
}

impl<'de> Deserialize<'de> for SchemeSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = SchemeSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "a scheme name, or { scheme = \"...\", tasks = [...], id = \"...\", weight = ... }",
                )
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<SchemeSpec, E> {
                Ok(SchemeSpec {
                    scheme: v.into(),
                    tasks: None,
                    id: None,
                    weight: None,
                })
            }
            fn visit_map<A: MapAccess<'de>>(self, m: A) -> Result<SchemeSpec, A::Error> {
                let t = SchemeTable::deserialize(de::value::MapAccessDeserializer::new(m))?;
                Ok(SchemeSpec {
                    scheme: t.scheme,
                    tasks: t.tasks,
                    id: t.id,
                    weight: t.weight,
                })
            }
        }
        d.deserialize_any(V)
    }
}

/// `[objective.gradient]`: the objective H whose gradient drives the null space.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GradientSpec {
    /// `manipulability`, `joint_range`, `obstacle` or `potential_energy` (or `H`).
    pub function: Option<Name>,
    /// A user-written H(q) in the `[define]` language (instead of `function`), e.g.
    /// `"sin(q2)^2 + sin(q3)^2"`.
    #[serde(rename = "H")]
    pub h: Option<Spanned<String>>,
    /// `maximize` (x₀ = +α∇H) or `minimize` (x₀ = −α∇H); optional for
    /// `potential_energy`, which is minimized.
    pub sense: Option<Name>,
    /// Step α > 0 (default 1).
    pub step: Option<Num>,
    /// `obstacle`: the link carrying the robot point (1-based, default last).
    pub link: Option<Spanned<i64>>,
    /// `obstacle`: the point in that link's frame (default the link's tip).
    pub offset: Option<NumOrVec>,
    /// `obstacle`: the obstacle centre [m].
    pub obstacle: Option<NumVec>,
    /// `obstacle`: its radius [m] (H = ‖p − c‖ − r).
    pub radius: Option<Num>,
    /// `manipulability`: the task (1-based, default 1).
    pub task: Option<Spanned<i64>>,
}

/// `[objective.bounds]`: joint bounds. Symmetric (`qdot = V`: |q̇| ≤ V) or one-sided
/// pairs; `sampling_time` Tc turns velocity and range bounds into acceleration bounds.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundsSpec {
    pub q_min: Option<NumVec>,
    pub q_max: Option<NumVec>,
    pub qdot: Option<NumVec>,
    pub qdot_min: Option<NumVec>,
    pub qdot_max: Option<NumVec>,
    pub qddot: Option<NumVec>,
    pub qddot_min: Option<NumVec>,
    pub qddot_max: Option<NumVec>,
    /// Control period Tc [s].
    pub sampling_time: Option<Num>,
}
