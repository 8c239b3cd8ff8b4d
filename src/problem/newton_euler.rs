//! `[newton_euler]`: the options of the Newton–Euler steps solver (solver
//! `newton_euler`): gravity in the recursion at the state, the course's calls
//! NE(q, q̇, q̈) that give M, c, g and T, and the end-effector wrench that initializes
//! the backward recursion.

use super::value::{Name, NameList, NumVec};
use serde::Deserialize;

/// `[newton_euler]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NewtonEulerSection {
    /// Gravity in the recursion at the `[configuration]` state: `true` (default, the
    /// robot's gravity) or `false` (the course's NE₀).
    pub gravity: Option<bool>,
    /// The calls of the course, any of `"M"` (column k = NE₀(q, 0, e_k)), `"c"`
    /// (NE₀(q, q̇, 0)), `"g"` (NE(q, 0, 0)) and `"T"` (½ q̇ᵀ NE₀(q, 0, q̇)).
    pub calls: Option<NameList>,
    /// Print the per-link quantities of the traced call (default true).
    pub steps: Option<bool>,
    /// The call whose steps are printed: `state` (default: NE(q, q̇, q̈) of
    /// `[configuration]`), `c` (NE₀(q, q̇, 0)), `g` (NE(q, 0, 0)) or `T` (NE₀(q, 0, q̇/2),
    /// with T = q̇ᵀ τ).
    pub trace: Option<Name>,
    /// f_{n+1}: the force the end effector exerts on the environment [N], 2 entries
    /// (planar) or 3 (DH), in `wrench_frame` (default zero).
    pub force: Option<NumVec>,
    /// μ_{n+1}: the moment the end effector exerts on the environment about its point
    /// [N·m], 1 entry (planar, about z) or 3 (DH), in `wrench_frame` (default zero).
    pub moment: Option<NumVec>,
    /// `last` (default: frame n, where the backward recursion starts) or `base`.
    pub wrench_frame: Option<Name>,
}
