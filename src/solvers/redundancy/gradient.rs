//! `[objective.gradient]`: the objective H(q) whose gradient drives the null-space term
//! x₀ = ±α ∇H, in the user's joint coordinates: the joint-range distance from the
//! middle of the ranges, the manipulability √det(J Jᵀ), the distance of a robot point
//! from an obstacle, and the potential energy U(q) (∇U = g(q)).

use super::context::{model_q, t_inv, Ctx, Gradient};
use super::input::{self, TaskFn};
use super::tasks::{self, Kin};
use crate::algorithms::dynamics;
use crate::error::{unsolvable, InputError};
use crate::model::{ChainKind, RobotModel};
use crate::problem::task::GradientSpec;
use nalgebra::{DMatrix, DVector};

/// The objective H of `[objective.gradient]` and its gradient (user coordinates).
pub fn gradient(ctx: &Ctx, g: &GradientSpec) -> anyhow::Result<Gradient> {
    let p = ctx.env.problem;
    let name = g.function.get_ref().as_str();
    let step = step(ctx, g)?;
    let sign = sign(ctx, g)?;
    reject_unused(ctx, g, name)?;
    let (h, grad) = match name {
        "joint_range" => joint_range(ctx)?,
        "manipulability" => manipulability(ctx, g)?,
        "obstacle" => obstacle(ctx, g)?,
        "potential_energy" => potential_energy(ctx, g)?,
        other => {
            return Err(p
                .error(
                    "objective.gradient.function",
                    g.function.span(),
                    format!("unknown objective function `{other}`"),
                    Some(
                        "use manipulability, joint_range, obstacle or potential_energy, or \
                         give the vector x₀ = α∇H as [objective] null_space (every scheme \
                         with a null-space term, the reduced gradient too, takes it)"
                            .into(),
                    ),
                )
                .into())
        }
    };
    Ok(Gradient {
        name: name.into(),
        h,
        grad,
        step: sign * step,
    })
}

/// The step α > 0 (default 1).
fn step(ctx: &Ctx, g: &GradientSpec) -> anyhow::Result<f64> {
    let env = ctx.env;
    let Some(s) = &g.step else {
        return Ok(1.0);
    };
    let v = env.num(s, "objective.gradient.step")?;
    if v <= 0.0 {
        return Err(env
            .problem
            .error(
                "objective.gradient.step",
                s.span.clone(),
                "the step α must be > 0",
                Some("choose the direction with `sense`".into()),
            )
            .into());
    }
    Ok(v)
}

/// +1 to maximize H, −1 to minimize it; the potential energy is minimized unless told.
fn sign(ctx: &Ctx, g: &GradientSpec) -> anyhow::Result<f64> {
    let Some(sense) = &g.sense else {
        if g.function.get_ref() == "potential_energy" {
            return Ok(-1.0);
        }
        return Err(ctx
            .env
            .problem
            .key_error(
                "objective.gradient.sense",
                format!("H = {} needs `sense`", g.function.get_ref()),
                Some("add sense = \"maximize\" (x₀ = α∇H) or \"minimize\" (x₀ = −α∇H)"),
            )
            .into());
    };
    match sense.get_ref().as_str() {
        "maximize" => Ok(1.0),
        "minimize" => Ok(-1.0),
        other => Err(ctx
            .env
            .problem
            .error(
                "objective.gradient.sense",
                sense.span(),
                format!("unknown sense `{other}`"),
                Some("use \"maximize\" (x₀ = α∇H) or \"minimize\" (x₀ = −α∇H)".into()),
            )
            .into()),
    }
}

/// The keys of one objective given with another.
fn reject_unused(ctx: &Ctx, g: &GradientSpec, name: &str) -> Result<(), InputError> {
    let unused = |present: bool, key: &str| -> Result<(), InputError> {
        if present {
            return Err(ctx.env.problem.key_error(
                &format!("objective.gradient.{key}"),
                format!("`{key}` is not used by H = {name}"),
                None,
            ));
        }
        Ok(())
    };
    if name != "obstacle" {
        unused(g.obstacle.is_some(), "obstacle")?;
        unused(g.radius.is_some(), "radius")?;
        unused(g.link.is_some(), "link")?;
        unused(g.offset.is_some(), "offset")?;
    }
    if name != "manipulability" {
        unused(g.task.is_some(), "task")?;
    }
    Ok(())
}

fn need_model<'a>(ctx: &'a Ctx, g: &GradientSpec) -> Result<&'a RobotModel, InputError> {
    ctx.model.as_ref().ok_or_else(|| {
        ctx.env.problem.error(
            "objective.gradient.function",
            g.function.span(),
            format!("H = {} needs a [robot] section", g.function.get_ref()),
            None,
        )
    })
}

fn kin<'a>(ctx: &'a Ctx) -> Kin<'a> {
    Kin {
        model: ctx.model.as_ref(),
        absolute: ctx.absolute,
        n: ctx.n,
    }
}

/// H = (1/2n) Σ ((q_i − q̄_i)/(q_max,i − q_min,i))², q̄ the middle of the range.
fn joint_range(ctx: &Ctx) -> anyhow::Result<(f64, DVector<f64>)> {
    let (env, p, n) = (ctx.env, ctx.env.problem, ctx.n);
    let b = ctx.obj.bounds.as_ref();
    let (Some(lo), Some(hi)) = (
        b.and_then(|b| b.q_min.as_ref()),
        b.and_then(|b| b.q_max.as_ref()),
    ) else {
        return Err(p
            .key_error(
                "objective.bounds.q_min",
                "H = joint_range needs the joint ranges",
                Some("add q_min = [...] and q_max = [...] to [objective.bounds]"),
            )
            .into());
    };
    let lo = env.vec(lo, "objective.bounds.q_min", Some(n))?;
    let hi = env.vec(hi, "objective.bounds.q_max", Some(n))?;
    let mut h = 0.0;
    let mut grad = DVector::zeros(n);
    for i in 0..n {
        let range = hi[i] - lo[i];
        if range <= 0.0 {
            return Err(p
                .key_error(
                    "objective.bounds.q_max",
                    format!("joint {}: q_max must exceed q_min", i + 1),
                    None,
                )
                .into());
        }
        let mid = 0.5 * (lo[i] + hi[i]);
        let r = (ctx.q[i] - mid) / range;
        h += r * r / (2.0 * n as f64);
        grad[i] = (ctx.q[i] - mid) / (n as f64 * range * range);
    }
    Ok((h, grad))
}

/// The task (0-based) whose manipulability is H.
fn manipulability_task(ctx: &Ctx, g: &GradientSpec) -> Result<usize, InputError> {
    let Some(t) = &g.task else {
        return Ok(0);
    };
    let v = *t.get_ref();
    if v < 1 || v as usize > ctx.tasks.len() {
        return Err(ctx.env.problem.error(
            "objective.gradient.task",
            t.span(),
            format!("task {v} does not exist"),
            Some(format!("give a task from 1 to {}", ctx.tasks.len())),
        ));
    }
    Ok(v as usize - 1)
}

/// H = √det(J Jᵀ), ∂H/∂q_k = H tr((J Jᵀ)⁻¹ (∂J/∂q_k) Jᵀ), ∂J/∂q_k e_i = J̇(q, e_k) e_i.
fn manipulability(ctx: &Ctx, g: &GradientSpec) -> anyhow::Result<(f64, DVector<f64>)> {
    need_model(ctx, g)?;
    let n = ctx.n;
    let f = &ctx.tasks[manipulability_task(ctx, g)?].f;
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

/// The body (0-based) carrying the robot point of the obstacle objective.
fn obstacle_body(ctx: &Ctx, g: &GradientSpec, m: &RobotModel) -> Result<usize, InputError> {
    let Some(l) = &g.link else {
        return Ok(m.dof() - 1);
    };
    let v = *l.get_ref();
    if v < 1 || v as usize > m.dof() {
        return Err(ctx.env.problem.error(
            "objective.gradient.link",
            l.span(),
            format!("link {v} does not exist"),
            Some(format!("give a link from 1 to {}", m.dof())),
        ));
    }
    Ok(v as usize - 1)
}

/// H = ‖p(q) − c‖ − r, ∇H = J_pᵀ (p − c)/‖p − c‖.
fn obstacle(ctx: &Ctx, g: &GradientSpec) -> anyhow::Result<(f64, DVector<f64>)> {
    let env = ctx.env;
    let m = need_model(ctx, g)?;
    let Some(c) = &g.obstacle else {
        return Err(env
            .problem
            .key_error(
                "objective.gradient.obstacle",
                "H = obstacle needs the obstacle centre",
                Some("add obstacle = [x, y] (planar) or [x, y, z]"),
            )
            .into());
    };
    let dim = if m.chain == ChainKind::Planar { 2 } else { 3 };
    let c = env.vec(c, "objective.gradient.obstacle", Some(dim))?;
    let body = obstacle_body(ctx, g, m)?;
    let offset = input::offset_point(env, m, body, &g.offset, "objective.gradient.offset")?;
    let f = TaskFn::Point {
        body,
        offset,
        comps: (0..dim).collect(),
    };
    let kin = kin(ctx);
    let pm = kin.value(&f, ctx.q.as_slice());
    let jm = kin.jacobian(&f, ctx.q.as_slice());
    let c = DVector::from_vec(c);
    let d = &pm - &c;
    let dist = d.norm();
    let qm: Vec<f64> = model_q(ctx, &ctx.q).iter().copied().collect();
    let scale = pm.norm() + c.norm() + tasks::chain_size(m, &qm, body, &offset);
    if tasks::at_centre(dist, scale) {
        return Err(unsolvable(
            format!(
                "the robot point is at the obstacle centre (distance {dist:.3e} m): the \
                 gradient of ‖p − c‖ is undefined there"
            ),
            Some("choose a configuration away from the obstacle centre".into()),
        ));
    }
    let r = match &g.radius {
        Some(r) => env.num(r, "objective.gradient.radius")?,
        None => 0.0,
    };
    Ok((dist - r, jm.transpose() * (d / dist)))
}

/// H = U(q), ∇U = g(q) (mapped by T⁻ᵀ for absolute coordinates).
fn potential_energy(ctx: &Ctx, g: &GradientSpec) -> anyhow::Result<(f64, DVector<f64>)> {
    let m = need_model(ctx, g)?;
    let qm = model_q(ctx, &ctx.q);
    let u = dynamics::potential_energy(m, &qm);
    let g_rel = dynamics::gravity(m, &qm);
    let grad = match t_inv(ctx) {
        Some(ti) => ti.transpose() * g_rel,
        None => g_rel,
    };
    Ok((u, grad))
}
