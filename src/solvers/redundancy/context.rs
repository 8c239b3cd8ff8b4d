//! What the schemes share: the level, the state, the model and its coordinates, the
//! evaluated tasks, the null-space term x₀ with its objective H, and the joint bounds at
//! the level; with the mass matrix and the coordinate map of absolute link angles.

use super::tasks::Task;
use super::Level;
use crate::algorithms::dynamics;
use crate::model::RobotModel;
use crate::numerics::blocks::{stack_rows, stack_vecs};
use crate::problem::{Env, ObjectiveSection};
use nalgebra::{DMatrix, DVector};

/// Everything the schemes share.
pub struct Ctx<'a> {
    pub env: &'a Env<'a>,
    pub obj: &'a ObjectiveSection,
    pub level: Level,
    pub n: usize,
    pub q: DVector<f64>,
    pub qd: DVector<f64>,
    pub model: Option<RobotModel>,
    pub absolute: bool,
    pub tasks: Vec<Task>,
    /// The null-space command x₀ and the objective gradient, when given.
    pub x0: Option<DVector<f64>>,
    pub gradient: Option<Gradient>,
    pub bounds: Option<Bounds>,
}

/// H(q), ∇H and the signed step (x₀ = step ∇H).
pub struct Gradient {
    pub name: String,
    pub h: f64,
    pub grad: DVector<f64>,
    pub step: f64,
    /// How ∇H was derived, for a user-written H.
    pub method: Option<&'static str>,
}

/// The joint bounds at the level.
pub struct Bounds {
    pub lower: DVector<f64>,
    pub upper: DVector<f64>,
}

/// The unit of the command over `joints` at the level (per joint type).
pub fn command_unit(ctx: &Ctx, joints: impl IntoIterator<Item = usize>) -> Option<String> {
    super::joint_units(ctx.model.as_ref(), joints, |k| ctx.level.unit(k))
}

/// Mass matrix in the user's coordinates: M_abs = T⁻ᵀ M T⁻¹ for absolute angles.
pub fn mass_matrix(ctx: &Ctx) -> Option<DMatrix<f64>> {
    let m = ctx.model.as_ref()?;
    if m.bodies.iter().all(|b| b.mass == 0.0) {
        return None;
    }
    let qm = model_q(ctx, &ctx.q);
    let mm = dynamics::mass_matrix(m, &qm);
    Some(match t_inv(ctx) {
        Some(ti) => ti.transpose() * mm * &ti,
        None => mm,
    })
}

/// T⁻¹ (q_rel = T⁻¹ q_abs) for absolute coordinates.
pub fn t_inv(ctx: &Ctx) -> Option<DMatrix<f64>> {
    ctx.absolute.then(|| {
        DMatrix::from_fn(ctx.n, ctx.n, |i, k| {
            if i == k {
                1.0
            } else if k + 1 == i {
                -1.0
            } else {
                0.0
            }
        })
    })
}

pub fn model_q(ctx: &Ctx, q: &DVector<f64>) -> DVector<f64> {
    match t_inv(ctx) {
        Some(ti) => ti * q,
        None => q.clone(),
    }
}

/// The stacked J and b of the tasks `sel` (0-based).
pub fn stacked(ctx: &Ctx, sel: &[usize]) -> (DMatrix<f64>, DVector<f64>) {
    let js: Vec<&DMatrix<f64>> = sel.iter().map(|k| &ctx.tasks[*k].j).collect();
    let bs: Vec<&DVector<f64>> = sel.iter().map(|k| &ctx.tasks[*k].b).collect();
    (stack_rows(&js, ctx.n), stack_vecs(&bs))
}
