//! `[objective.gradient]`: the objective H(q) whose gradient drives the null-space term
//! x₀ = ±α ∇H, in the user's joint coordinates: the joint-range distance from the
//! middle of the ranges, the manipulability √det(J Jᵀ), the distance of a robot point
//! from an obstacle, and the potential energy U(q) (∇U = g(q)). The objective comes
//! read and checked from [`input::gradient`](super::input::gradient).

use super::context::{model_q, t_inv, Ctx, Gradient};
use super::input::{GradientFn, GradientInput, TaskFn};
use super::tasks::{self, Kin};
use crate::algorithms::dynamics;
use crate::error::unsolvable;
use crate::model::RobotModel;
use nalgebra::{DMatrix, DVector};

/// H(q), ∇H (user coordinates) and the signed step of the objective.
pub fn gradient(ctx: &Ctx, g: &GradientInput) -> anyhow::Result<Gradient> {
    let mut method = None;
    let (h, grad) = match &g.function {
        GradientFn::User(u) => {
            let t = u.at(ctx.q.as_slice())?;
            method = Some(if t.exact {
                "∇H of the user-written H: exact (symbolic derivative, then its value at q)"
            } else {
                "∇H of the user-written H: forward-mode automatic differentiation at q"
            });
            (t.value[0], t.jacobian.row(0).transpose())
        }
        GradientFn::JointRange { lower, upper } => joint_range(ctx, lower, upper),
        GradientFn::Manipulability { task } => manipulability(ctx, *task)?,
        GradientFn::Obstacle {
            body,
            offset,
            center,
            radius,
        } => obstacle(ctx, *body, offset, center, *radius)?,
        GradientFn::PotentialEnergy => potential_energy(ctx),
    };
    Ok(Gradient {
        name: g.function.name().into(),
        h,
        grad,
        step: g.step,
        method,
    })
}

fn kin<'a>(ctx: &'a Ctx) -> Kin<'a> {
    Kin {
        model: ctx.model.as_ref(),
        absolute: ctx.absolute,
        n: ctx.n,
    }
}

/// The robot of an objective that needs one (checked by the input pass).
fn model<'a>(ctx: &'a Ctx) -> &'a RobotModel {
    ctx.model.as_ref().expect("checked by input::gradient")
}

/// H = (1/2n) Σ ((q_i − q̄_i)/(q_max,i − q_min,i))², q̄ the middle of the range.
fn joint_range(ctx: &Ctx, lo: &[f64], hi: &[f64]) -> (f64, DVector<f64>) {
    let n = ctx.n;
    let mut h = 0.0;
    let mut grad = DVector::zeros(n);
    for i in 0..n {
        let range = hi[i] - lo[i];
        let mid = 0.5 * (lo[i] + hi[i]);
        let r = (ctx.q[i] - mid) / range;
        h += r * r / (2.0 * n as f64);
        grad[i] = (ctx.q[i] - mid) / (n as f64 * range * range);
    }
    (h, grad)
}

/// H = √det(J Jᵀ), ∂H/∂q_k = H tr((J Jᵀ)⁻¹ (∂J/∂q_k) Jᵀ), ∂J/∂q_k e_i = J̇(q, e_k) e_i.
fn manipulability(ctx: &Ctx, task: usize) -> anyhow::Result<(f64, DVector<f64>)> {
    let n = ctx.n;
    let f = &ctx.tasks[task].f;
    let kin = kin(ctx);
    let q = ctx.q.as_slice();
    let j = kin.jacobian(f, q);
    let jjt = &j * j.transpose();
    let det = jjt.determinant();
    let Some(inv) = jjt.clone().try_inverse().filter(|_| det > 0.0) else {
        return Err(unsolvable(
            "the manipulability gradient is undefined at a singularity (det J Jᵀ = 0)",
            None,
        ));
    };
    let h = det.sqrt();
    let mut grad = DVector::zeros(n);
    for kk in 0..n {
        let mut dj = DMatrix::zeros(j.nrows(), n);
        let mut ek = vec![0.0; n];
        ek[kk] = 1.0;
        for i in 0..n {
            let mut ei = vec![0.0; n];
            ei[i] = 1.0;
            dj.set_column(i, &kin.jdot_times(f, q, &ek, &ei));
        }
        grad[kk] = h * (&inv * &dj * j.transpose()).trace();
    }
    Ok((h, grad))
}

/// H = ‖p(q) − c‖ − r, ∇H = J_pᵀ (p − c)/‖p − c‖.
fn obstacle(
    ctx: &Ctx,
    body: usize,
    offset: &[f64; 3],
    center: &[f64],
    radius: f64,
) -> anyhow::Result<(f64, DVector<f64>)> {
    let m = model(ctx);
    let f = TaskFn::Point {
        body,
        offset: *offset,
        comps: (0..center.len()).collect(),
    };
    let kin = kin(ctx);
    let pm = kin.value(&f, ctx.q.as_slice());
    let jm = kin.jacobian(&f, ctx.q.as_slice());
    let c = DVector::from_column_slice(center);
    let d = &pm - &c;
    let dist = d.norm();
    let qm: Vec<f64> = model_q(ctx, &ctx.q).iter().copied().collect();
    let scale = pm.norm() + c.norm() + tasks::chain_size(m, &qm, body, offset);
    if tasks::at_centre(dist, scale) {
        return Err(unsolvable(
            format!(
                "the robot point is at the obstacle centre (distance {dist:.3e} m): the \
                 gradient of ‖p − c‖ is undefined there"
            ),
            Some("choose a configuration away from the obstacle centre".into()),
        ));
    }
    Ok((dist - radius, jm.transpose() * (d / dist)))
}

/// H = U(q), ∇U = g(q) (mapped by T⁻ᵀ for absolute coordinates).
fn potential_energy(ctx: &Ctx) -> (f64, DVector<f64>) {
    let m = model(ctx);
    let qm = model_q(ctx, &ctx.q);
    let u = dynamics::potential_energy(m, &qm);
    let g_rel = dynamics::gravity(m, &qm);
    let grad = match t_inv(ctx) {
        Some(ti) => ti.transpose() * g_rel,
        None => g_rel,
    };
    (u, grad)
}
