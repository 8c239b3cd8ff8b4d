//! `[dynamic_model]`: the options of the symbolic dynamic-model solver.

use super::value::{Name, NameList, NumMat, NumVec};
use serde::Deserialize;
use std::collections::BTreeMap;
use toml::Spanned;

/// `[dynamic_model]`: what the symbolic dynamic model reports and how.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicModelSection {
    /// Symbols taken as known in the linear parametrization (kinematic data such as
    /// `a1`, and `g0`); every other symbol is a dynamic parameter. Default: the symbols
    /// of the geometric keys (`length`, `a`, `d`, `tool`) and of `gravity`.
    pub known: Option<NameList>,
    /// Print the linear parametrizations M q̈ = Y_M a_M, g = Y_g a_g, τ = Y a (default
    /// true).
    pub parametrization: Option<bool>,
    /// Solve g(q) = 0 for the open-loop equilibria (default true).
    pub equilibria: Option<bool>,
    /// Limits of prismatic joint variables for the equilibria, e.g. `{ q3 = [0, 1.5] }`
    /// [m]; revolute angles are reported in (−π, π].
    pub limits: Option<Spanned<BTreeMap<String, NumVec>>>,
    /// Print the Christoffel matrices C_i(q) with c_i = q̇ᵀ C_i q̇ (default true).
    pub christoffel: Option<bool>,
    /// `relative` (default: DH-like joint variables) or `absolute` (planar chains: the
    /// variable of each revolute joint is the angle of its link from the base x axis).
    pub coordinates: Option<Name>,
    /// Viscous friction coefficient of each joint [N·m·s/rad | N·s/m]: τ gains the term
    /// F_v q̇, F_v = diag(friction), and the coefficients enter the parametrization of τ.
    pub friction: Option<NumVec>,
    /// A given inertia matrix M(q) (rows of expressions in q1..qn and the symbols),
    /// instead of a `[robot]`: c, S, the skew-symmetry and the definiteness tests.
    pub inertia: Option<NumMat>,
    /// Factorizations S(q, q̇) to test, by name: S q̇ = c and Ṁ − 2S skew-symmetric.
    pub factorizations: Option<Spanned<BTreeMap<String, NumMat>>>,
    /// The work allowance of the linear parametrizations (term products and elimination
    /// steps, default 20 000 000): past it the model is still reported and the section
    /// says the parametrizations were not computed.
    pub parametrization_budget: Option<Spanned<i64>>,
    /// The work allowance of the elimination of g(q) = 0 (default 2 000 000),
    /// with the same behaviour.
    pub equilibria_budget: Option<Spanned<i64>>,
}
