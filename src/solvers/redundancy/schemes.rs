//! `[objective] schemes = [...]`: the redundancy-resolution schemes of the course, run
//! side by side on the same tasks at one level (x = q̇, q̈ or q⃛, J x = b):
//!
//! | scheme | command |
//! |---|---|
//! | `pseudoinverse` | x = J# b (all listed tasks stacked) |
//! | `weighted`, `inertia_weighted`, `absolute_weighted` | x = J_W# b, W user, M(q) (minimum kinetic energy at the velocity level) or TᵀT |
//! | `damped` | x = Jᵀ(J Jᵀ + μ² I)⁻¹ b, error μ²(J Jᵀ + μ² I)⁻¹ b |
//! | `null_space` | x = J# b + (I − J#J) x₀, x₀ = ±α∇H, a given vector, −K_v q̇ |
//! | `task_scaling` | x = k J# b + (I − J#J) x₀, the largest k ≤ 1 within the bounds |
//! | `task_priority` | Siciliano–Slotine: x_k = x_{k−1} + (J_k P_{A,k−1})# (b_k − J_k x_{k−1}) |
//! | `task_priority_simplified` | x = Σ_k P_{A,k−1} J_k# b_k |
//! | `extended_jacobian` | x = J_E⁻¹ b_E (task augmentation, J_E square) |
//! | `reduced_gradient` | q̇_b = ±α (∇_b H − (J_a⁻¹J_b)ᵀ ∇_a H), q̇_a = J_a⁻¹(b − J_b q̇_b) |
//! | `sns` | saturation in the null space under the joint bounds of the level |

use super::bounds;
use super::context::{command_unit, mass_matrix, stacked, Bounds, Ctx, Gradient};
use super::gradient;
use super::input;
use super::report::{
    clean, command_items, comparison, mat, null_space_section, task_section, vecv, with_unit,
    Outcome, Row,
};
use super::resolve::{self, Args};
use super::tasks::{self, Kin};
use super::Level;
use crate::problem::task::SchemeSpec;
use crate::problem::{Env, ObjectiveSection, TaskSection};
use crate::report::{Report, Section};
use nalgebra::{DMatrix, DVector};

/// The entry point of the `schemes` form.
pub fn solve(
    env: &Env,
    task: &TaskSection,
    obj: &ObjectiveSection,
    schemes: &toml::Spanned<Vec<SchemeSpec>>,
) -> anyhow::Result<Report> {
    let level = input::level(env, obj)?;
    input::check(env, level, obj, schemes.get_ref())?;
    let model = input::model(env, task)?;
    let n = input::joint_count(env, task, model.as_ref());
    let (q, qd, qdd) = input::state(env, level, model.as_ref(), n)?;
    input::has_joints(env, task, n)?;
    let absolute = input::coordinates(env, obj, model.as_ref())?;
    let kin = Kin {
        model: model.as_ref(),
        absolute,
        n,
    };
    let several = task.tasks.len() > 1;
    let mut built = Vec::new();
    for (k, spec) in task.tasks.iter().enumerate() {
        let inp = input::task(env, model.as_ref(), n, spec, (k, several), level)?;
        let state = (q.as_slice(), qd.as_slice(), qdd.as_slice());
        built.push(tasks::build(&kin, inp, level, state)?);
    }
    let mut ctx = Ctx {
        env,
        obj,
        level,
        n,
        q,
        qd,
        model,
        absolute,
        tasks: built,
        x0: None,
        gradient: None,
        bounds: None,
    };
    ctx.gradient = objective_gradient(&ctx)?;
    let (v, kv) = input::null_space(env, obj, level, ctx.n)?;
    ctx.x0 = null_vector(&ctx, v, kv);
    ctx.bounds = joint_bounds(&ctx)?;
    input::decomposition_is_used(env, obj, schemes)?;
    run(&ctx, schemes)
}

/// The gradient of the objective H(q) at q, when `[objective] gradient` is given.
fn objective_gradient(ctx: &Ctx) -> anyhow::Result<Option<Gradient>> {
    let Some(g) = &ctx.obj.gradient else {
        return Ok(None);
    };
    let sizes = (ctx.tasks.len(), ctx.n);
    let g = input::gradient(ctx.env, ctx.obj, g, ctx.model.as_ref(), sizes)?;
    Ok(Some(gradient::gradient(ctx, &g)?))
}

/// The joint bounds at the level (position, velocity or acceleration), when
/// `[objective] bounds` gives any.
fn joint_bounds(ctx: &Ctx) -> anyhow::Result<Option<Bounds>> {
    let (env, level) = (ctx.env, ctx.level);
    let Some(b) = &ctx.obj.bounds else {
        return Ok(None);
    };
    let Some(b) = input::bounds(env, b, level, (&ctx.q, &ctx.qd))? else {
        return Ok(None);
    };
    let b = bounds::level_bounds(&b, level, &ctx.q, &ctx.qd);
    Ok(Some(b.map_err(|e| input::failure(env, level, &e))?))
}

fn run(ctx: &Ctx, schemes: &toml::Spanned<Vec<SchemeSpec>>) -> anyhow::Result<Report> {
    let list = schemes.get_ref();
    input::schemes_listed(ctx.env, schemes)?;
    let mut report = Report::default();
    report.sections.push(task_section(ctx));
    let mass = mass_matrix(ctx);
    if let Some(m) = &mass {
        let mut d = Section::new("dynamics", "Dynamics");
        d.push("M", "M(q)", mat(m));
        report.sections.push(d);
    }
    if let Some(s) = null_space_section(ctx) {
        report.sections.push(s);
    }
    if let Some(b) = &ctx.bounds {
        let sym = ctx.level.symbol();
        let mut s = Section::new("bounds", &format!("Bounds on {sym} at this state"));
        let unit = command_unit(ctx, 0..ctx.n);
        with_unit(
            s.push("lower", &format!("{sym}_min"), vecv(&b.lower)),
            unit.clone(),
        );
        with_unit(s.push("upper", &format!("{sym}_max"), vecv(&b.upper)), unit);
        report.sections.push(s);
    }
    let mut rows = Vec::new();
    let mut ids: Vec<String> = Vec::new();
    for (idx, spec) in list.iter().enumerate() {
        let (sec, row) = scheme_section(ctx, schemes, idx, spec, &mut ids, mass.as_ref())?;
        report.sections.push(sec);
        rows.push(row);
    }
    report.sections.push(comparison(ctx, &rows));
    report.notes.push(format!(
        "{} level: the command is {sym}; each task reads J {sym} = b with b the desired {} {}.",
        ctx.level.name(),
        ctx.level.name(),
        match ctx.level {
            Level::Velocity => "(plus K_P e)",
            Level::Acceleration => "minus J̇q̇ (plus K_D ė + K_P e)",
            Level::Jerk => "minus 2J̇q̈ + J̈q̇ (plus the feedback terms)",
        },
        sym = ctx.level.symbol(),
    ));
    if ctx.absolute {
        report
            .notes
            .push("joint variables are absolute link angles (q_i measured from x₀).".into());
    }
    Ok(report)
}

/// Scheme `idx`: its id, weight and tasks resolved, computed, and its section.
fn scheme_section(
    ctx: &Ctx,
    schemes: &toml::Spanned<Vec<SchemeSpec>>,
    idx: usize,
    spec: &SchemeSpec,
    ids: &mut Vec<String>,
    mass: Option<&DMatrix<f64>>,
) -> anyhow::Result<(Section, Row)> {
    let env = ctx.env;
    let key = format!("objective.schemes[{idx}]");
    let (name, title) = input::scheme_name(env, spec, &key, schemes.span())?;
    let sel = input::selection(env, ctx.tasks.len(), spec, &key, schemes.span())?;
    let id = input::scheme_id(env, spec, name, &key, schemes.span(), ids)?;
    let weight = input::scheme_weight(env, ctx.obj, spec, name, &key, schemes.span())?;
    let (j, b) = stacked(ctx, &sel);
    let shape = input::SchemeShape {
        name,
        key: &key,
        span: schemes.span(),
        level: ctx.level,
        m: j.nrows(),
        n: ctx.n,
        has_mass: mass.is_some(),
        has_x0: ctx.x0.is_some(),
        has_bounds: ctx.bounds.is_some(),
    };
    let data = input::scheme_data(env, ctx.obj, &shape, weight)?;
    let args = Args {
        ctx,
        name,
        sel: &sel,
        data,
        j,
        b,
    };
    let out = scheme(&args, mass)?;
    let several = ctx.tasks.len() > 1;
    let used: Vec<String> = sel.iter().map(|k| (k + 1).to_string()).collect();
    let mut sec = Section::new(
        &id,
        &format!(
            "{}: {title}{}",
            char::from(b'A' + (idx as u8 % 26)),
            if several {
                format!(" — tasks {}", used.join(", "))
            } else {
                String::new()
            }
        ),
    );
    for (k, l, v, u) in out.items {
        with_unit(sec.push(&k, &l, v), u);
    }
    let x = out.x.map(clean);
    let (errs, feasible) = command_items(ctx, &mut sec, &x, mass);
    sec.notes.extend(out.notes);
    sec.tables.extend(out.tables);
    Ok((sec, (id, x, errs, feasible)))
}

/// x₀ = step ∇H + null_space − K_v q̇, when any is given.
fn null_vector(
    ctx: &Ctx,
    v: Option<DVector<f64>>,
    kv: Option<DMatrix<f64>>,
) -> Option<DVector<f64>> {
    let mut x0: Option<DVector<f64>> = ctx.gradient.as_ref().map(|g| &g.grad * g.step);
    if let Some(v) = v {
        x0 = Some(x0.map_or(v.clone(), |x| x + v));
    }
    if let Some(k) = kv {
        let v = -(k * &ctx.qd);
        x0 = Some(x0.map_or(v.clone(), |x| x + v));
    }
    x0
}

/// Computes one scheme.
fn scheme(a: &Args, mass: Option<&DMatrix<f64>>) -> anyhow::Result<Outcome> {
    match a.name {
        "pseudoinverse" => Ok(resolve::pseudoinverse(a)),
        "weighted" | "inertia_weighted" | "absolute_weighted" => resolve::weighted(a, mass),
        "damped" => resolve::damped(a),
        "null_space" => Ok(resolve::null_space(a)),
        "task_scaling" => resolve::task_scaling(a),
        "task_priority" | "task_priority_simplified" => Ok(resolve::task_priority(a)),
        "extended_jacobian" => resolve::extended_jacobian(a),
        "reduced_gradient" => resolve::reduced_gradient(a),
        "sns" => Ok(resolve::sns(a)),
        _ => unreachable!("checked against SCHEMES"),
    }
}
