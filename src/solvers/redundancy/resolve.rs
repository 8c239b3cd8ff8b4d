//! One function per scheme of `schemes = [...]`: each solves J x = b (the listed tasks
//! stacked) for the command x at the level and returns it with the matrices the course
//! shows on the way.

use super::context::{stacked, Bounds, Ctx};
use super::input::SchemeData;
use super::report::{clean, mat, vecv, Outcome};
use super::sns;
use super::SINGULAR_RATIO;
use crate::error::unsolvable;
use crate::numerics::pinv::{self, pinv};
use crate::numerics::svd::{self, sigma_min};
use crate::report::{Cell, Table, Value};
use nalgebra::{DMatrix, DVector};

/// What one scheme works on.
pub struct Args<'a> {
    pub ctx: &'a Ctx<'a>,
    pub name: &'a str,
    /// The tasks it uses (0-based), in priority order.
    pub sel: &'a [usize],
    /// The numbers of the file it uses (checked by [`input::scheme_data`]).
    pub data: SchemeData,
    /// The stacked J and b of the selection.
    pub j: DMatrix<f64>,
    pub b: DVector<f64>,
}

impl Args<'_> {
    fn ident(&self) -> DMatrix<f64> {
        DMatrix::identity(self.ctx.n, self.ctx.n)
    }
}

/// x = J# b.
pub fn pseudoinverse(a: &Args) -> Outcome {
    let (jp, rank) = pinv(&a.j);
    let mut out = Outcome::new(&jp * &a.b);
    out.item("J_pinv", "J#", mat(&jp));
    out.item(
        "sigma_min",
        "σ_min(J)",
        Value::Scalar(clean(sigma_min(&a.j))),
    );
    if rank < a.j.nrows() {
        out.notes.push(format!(
            "J has rank {rank} < {}: J# gives the minimum-norm least-squares solution",
            a.j.nrows()
        ));
    }
    out
}

/// The weight of a weighted scheme: the user W, M(q), or TᵀT.
fn weight_matrix(a: &Args, mass: Option<&DMatrix<f64>>) -> anyhow::Result<DMatrix<f64>> {
    let n = a.ctx.n;
    match a.name {
        "weighted" => Ok(a.data.weight.clone().expect("read by input::scheme_data")),
        "inertia_weighted" => {
            let m = mass.expect("checked by input::scheme_data");
            super::objectives::inertia_invertible(m)?;
            Ok(m.clone())
        }
        _ => {
            let t = DMatrix::from_fn(n, n, |i, k| if k <= i { 1.0 } else { 0.0 });
            Ok(t.transpose() * t)
        }
    }
}

/// x = J_W# b, J_W# = W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹.
pub fn weighted(a: &Args, mass: Option<&DMatrix<f64>>) -> anyhow::Result<Outcome> {
    let w = weight_matrix(a, mass)?;
    let (jw, _) = pinv::weighted(&a.j, &w);
    let mut out = Outcome::new(&jw * &a.b);
    out.item("W", "W", mat(&w));
    out.item("J_W_pinv", "J_W# = W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹", mat(&jw));
    if let Some(x0) = &a.ctx.x0 {
        // See: the course's weighted null-space term, x = J_W# b + (I − J_W# J) x₀.
        let proj = a.ident() - &jw * &a.j;
        let xt = &jw * &a.b;
        let xn = &proj * x0;
        out.x = &xt + &xn;
        out.item("P", "P_W = I − J_W# J", mat(&proj));
        out.joint_item(a.ctx, 0..a.ctx.n, "x_task", "J_W# b", vecv(&xt));
        out.joint_item(a.ctx, 0..a.ctx.n, "x_null", "(I − J_W# J) x₀", vecv(&xn));
        out.notes.push(
            "the null-space term x₀ is projected by the weighted projector I − J_W# J".into(),
        );
    }
    Ok(out)
}

/// x = Jᵀ(J Jᵀ + μ² I)⁻¹ b, with the error μ²(J Jᵀ + μ² I)⁻¹ b.
pub fn damped(a: &Args) -> anyhow::Result<Outcome> {
    let mu_v = a.data.damping;
    let singular = || {
        unsolvable(
            "J Jᵀ + μ² I is singular (μ = 0 at a singularity)",
            Some("choose μ > 0".into()),
        )
    };
    let jd = pinv::damped(&a.j, mu_v).ok_or_else(singular)?;
    let e = pinv::damped_error(&a.j, mu_v, &a.b).ok_or_else(singular)?;
    let mut out = Outcome::new(&jd * &a.b);
    out.item("J_DLS", "J_DLS = Jᵀ(J Jᵀ + μ² I)⁻¹", mat(&jd));
    out.item("error_closed_form", "μ²(J Jᵀ + μ² I)⁻¹ b", vecv(&e));
    Ok(out)
}

/// x = J# b + (I − J#J) x₀.
pub fn null_space(a: &Args) -> Outcome {
    let x0 = a.ctx.x0.clone().expect("checked by input::scheme_data");
    let (out, _, _) = projected(a, Some(&x0));
    out
}

/// J#, and with x₀ the projector and the two parts: (outcome, J# b, (I − J#J) x₀).
fn projected(a: &Args, x0: Option<&DVector<f64>>) -> (Outcome, DVector<f64>, DVector<f64>) {
    let (ctx, n) = (a.ctx, a.ctx.n);
    let (jp, _) = pinv(&a.j);
    let xr = &jp * &a.b;
    let mut out = Outcome::new(xr.clone());
    out.item("J_pinv", "J#", mat(&jp));
    let Some(x0) = x0 else {
        out.joint_item(ctx, 0..n, "x_task", "J# b", vecv(&xr));
        return (out, xr, DVector::zeros(n));
    };
    let proj = a.ident() - &jp * &a.j;
    let xn = &proj * x0;
    out.x = &xr + &xn;
    out.item("P", "P = I − J#J", mat(&proj));
    out.joint_item(ctx, 0..n, "x_task", "J# b", vecv(&xr));
    out.joint_item(ctx, 0..n, "x_null", "(I − J#J) x₀", vecv(&xn));
    (out, xr, xn)
}

/// x = k J# b + (I − J#J) x₀ (x₀ when given) with the largest k ≤ 1 inside the bounds;
/// reports k and the course's divisor s = 1/k (the task b/s).
pub fn task_scaling(a: &Args) -> anyhow::Result<Outcome> {
    let bd = need_bounds(a);
    let (mut out, xr, xn) = projected(a, a.ctx.x0.as_ref());
    let (k, critical) = sns::scaling_factor(&xr, &xn, &bd.lower, &bd.upper);
    let Some(k) = k else {
        return Err(unsolvable(
            format!(
                "the null-space term alone violates the bound of joint {}: no task scaling fits",
                critical.map_or(0, |c| c + 1)
            ),
            Some("reduce the gradient step or use the sns scheme".into()),
        ));
    };
    out.x = &xr * k + &xn;
    out.item("scale", "task scaling factor k", Value::Scalar(k));
    if k > 0.0 {
        out.item(
            "divisor",
            "task divisor s = 1/k (the task b/s)",
            Value::Scalar(1.0 / k),
        );
    } else {
        out.notes
            .push("k = 0: the task cannot move within the bounds (s = 1/k is unbounded)".into());
    }
    if let (Some(c), true) = (critical, k < 1.0) {
        out.notes
            .push(format!("joint {} limits the task scaling", c + 1));
    }
    Ok(out)
}

/// The bounds of a bounded scheme (checked by [`input::scheme_data`]).
fn need_bounds<'a>(a: &'a Args) -> &'a Bounds {
    a.ctx
        .bounds
        .as_ref()
        .expect("checked by input::scheme_data")
}

/// Task priority: x_1 = J_1# b_1, then Siciliano–Slotine x_k = x_{k−1} + (J_k P_{A,k−1})#
/// (b_k − J_k x_{k−1}), or the simplified x_k = x_{k−1} + P_{A,k−1} J_k# b_k.
pub fn task_priority(a: &Args) -> Outcome {
    let ctx = a.ctx;
    let full = a.name == "task_priority";
    let mut x = DVector::zeros(ctx.n);
    let mut pa = a.ident();
    let mut stack: Vec<usize> = Vec::new();
    let mut out = Outcome::new(DVector::zeros(ctx.n));
    for (pos, &k) in a.sel.iter().enumerate() {
        let t = &ctx.tasks[k];
        if pos > 0 {
            priority_level(&mut out, &stack, k, &t.j, &pa, full);
            priority_push(&mut x, &t.j, &t.b, &pa, full);
        } else {
            let (jp, _) = pinv(&t.j);
            x = &jp * &t.b;
            out.item(
                &format!("J{}_pinv", k + 1),
                &format!("J{}#", k + 1),
                mat(&jp),
            );
        }
        stack.push(k);
        let (ja, _) = stacked(ctx, &stack);
        pa = a.ident() - pinv(&ja).0 * &ja;
    }
    out.x = x;
    if !full {
        out.notes.push("simplified form: x = Σ_k P_{A,k−1} J_k# b_k (no compensation of the higher-priority motion)".into());
    }
    out
}

/// The matrices of task-priority level k after the tasks in `stack`, and the note of an
/// algorithmic singularity (J_k regular, J_k P_{A,k−1} rank-deficient).
fn priority_level(
    out: &mut Outcome,
    stack: &[usize],
    k: usize,
    j: &DMatrix<f64>,
    pa: &DMatrix<f64>,
    full: bool,
) {
    let lab = k + 1;
    let jp_ = j * pa;
    let smin_p = sigma_min(&jp_);
    let smin = sigma_min(j);
    let pk: String = stack.iter().map(|s| (s + 1).to_string()).collect();
    out.item(
        &format!("P_{pk}"),
        &format!("P_{pk} = I − J_{pk}#J_{pk}"),
        mat(pa),
    );
    out.item(
        &format!("J{lab}P_{pk}"),
        &format!("J{lab} P_{pk}"),
        mat(&jp_),
    );
    if full {
        out.item(
            &format!("J{lab}P_{pk}_pinv"),
            &format!("(J{lab} P_{pk})#"),
            mat(&pinv(&jp_).0),
        );
    }
    out.item(
        &format!("sigma_min_J{lab}P_{pk}"),
        &format!("σ_min(J{lab} P_{pk})"),
        Value::Scalar(clean(smin_p)),
    );
    let scale = 1e-6
        * svd::singular_values(j)
            .first()
            .copied()
            .unwrap_or(1.0)
            .max(1e-300);
    if smin > scale && smin_p <= 1e-6 * smin.max(1.0) {
        out.notes.push(format!(
            "algorithmic singularity: task {lab} is regular (σ_min = {smin:.4}) but J{lab}P_{pk} loses rank (σ_min = {smin_p:.2e}) — the tasks conflict"
        ));
    }
}

/// One task-priority step: Siciliano–Slotine x += (J P)# (b − J x), or the simplified
/// x += P J# b.
fn priority_push(
    x: &mut DVector<f64>,
    j: &DMatrix<f64>,
    b: &DVector<f64>,
    pa: &DMatrix<f64>,
    full: bool,
) {
    if full {
        let jp = j * pa;
        *x += pinv(&jp).0 * (b - j * &*x);
    } else {
        *x += pa * pinv(j).0 * b;
    }
}

/// x = J_E⁻¹ b_E for a square stack J_E; exit 2 at a singularity with det J_E and σ_min.
pub fn extended_jacobian(a: &Args) -> anyhow::Result<Outcome> {
    let j = &a.j;
    let sv = svd::singular_values(j);
    let smax = sv.first().copied().unwrap_or(0.0);
    let smin = sv.last().copied().unwrap_or(0.0);
    let det = j.determinant();
    let inv = j.clone().try_inverse();
    let Some(inv) = inv.filter(|_| smax > 0.0 && smin > SINGULAR_RATIO * smax) else {
        return Err(unsolvable(
            format!("the extended Jacobian is singular at q = {:?}: det J_E = {det:.3e}, σ_min = {smin:.3e}", a.ctx.q.as_slice()),
            Some("an (algorithmic) singularity of the augmented task: use `pseudoinverse`, `damped` or `task_priority`".into()),
        ));
    };
    let mut out = Outcome::new(&inv * &a.b);
    out.item("J_E", "J_E", mat(j));
    out.item("det", "det J_E", Value::Scalar(det));
    out.item("J_E_inv", "J_E⁻¹", mat(&inv));
    Ok(out)
}

/// The reduced gradient (velocity level): q̇_b = step (∇_b H − (J_a⁻¹J_b)ᵀ ∇_a H),
/// q̇_a = J_a⁻¹(b − J_b q̇_b). With `null_space` the vector x₀ = step ∇H itself is
/// reduced: q̇_b = x₀_b − (J_a⁻¹J_b)ᵀ x₀_a.
pub fn reduced_gradient(a: &Args) -> anyhow::Result<Outcome> {
    let ctx = a.ctx;
    let n = ctx.n;
    let (grad, step) = match (&ctx.gradient, &ctx.obj.null_space, &ctx.x0) {
        (Some(g), None, _) => (g.grad.clone(), g.step),
        (_, Some(_), Some(x0)) => (x0.clone(), 1.0),
        _ => unreachable!("checked by input::scheme_data"),
    };
    let m = a.j.nrows();
    let ja_cols = a
        .data
        .decomposition
        .clone()
        .unwrap_or_else(|| best_block(&a.j, m, n));
    let jb_cols: Vec<usize> = (0..n).filter(|i| !ja_cols.contains(i)).collect();
    let ja = DMatrix::from_fn(m, m, |r, c| a.j[(r, ja_cols[c])]);
    let jb = DMatrix::from_fn(m, n - m, |r, c| a.j[(r, jb_cols[c])]);
    let smax = svd::singular_values(&ja).first().copied().unwrap_or(0.0);
    let Some(ja_inv) = ja
        .clone()
        .try_inverse()
        .filter(|_| sigma_min(&ja) > SINGULAR_RATIO * smax)
    else {
        return Err(unsolvable(
            format!(
                "J_a (joints {:?}) is singular at this configuration: σ_min(J_a) = {:.3e}",
                ja_cols.iter().map(|i| i + 1).collect::<Vec<_>>(),
                sigma_min(&ja)
            ),
            Some("choose another `decomposition`".into()),
        ));
    };
    let f = &ja_inv * &jb;
    let ga = DVector::from_iterator(m, ja_cols.iter().map(|i| grad[*i]));
    let gb = DVector::from_iterator(n - m, jb_cols.iter().map(|i| grad[*i]));
    let rg = &gb - f.transpose() * &ga;
    let qb = &rg * step;
    let qa = &ja_inv * (&a.b - &jb * &qb);
    let mut x = DVector::zeros(n);
    for (c, i) in ja_cols.iter().enumerate() {
        x[*i] = qa[c];
    }
    for (c, i) in jb_cols.iter().enumerate() {
        x[*i] = qb[c];
    }
    let mut out = Outcome::new(x);
    let reduced = ctx.obj.null_space.is_none();
    reduced_items(
        a,
        &mut out,
        (&ja_cols, &jb_cols),
        (&ja, &jb, &f),
        (&rg, &qb, &qa),
        reduced,
    );
    Ok(out)
}

/// The items of the reduced gradient; `of_h`: reduced from ∇H (else from x₀).
fn reduced_items(
    a: &Args,
    out: &mut Outcome,
    (ja_cols, jb_cols): (&[usize], &[usize]),
    (ja, jb, f): (&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>),
    (rg, qb, qa): (&DVector<f64>, &DVector<f64>, &DVector<f64>),
    of_h: bool,
) {
    let names = |v: &[usize]| {
        v.iter()
            .map(|i| format!("q{}", i + 1))
            .collect::<Vec<_>>()
            .join(", ")
    };
    out.item(
        "decomposition",
        "q_a | q_b",
        Value::Text(format!("({}) | ({})", names(ja_cols), names(jb_cols))),
    );
    out.item("J_a", "J_a", mat(ja));
    out.item("J_b", "J_b", mat(jb));
    out.item("Ja_inv_Jb", "J_a⁻¹ J_b", mat(f));
    if of_h {
        out.item(
            "reduced_gradient",
            "∇_b H' = ∇_b H − (J_a⁻¹J_b)ᵀ ∇_a H",
            vecv(rg),
        );
        out.joint_item(
            a.ctx,
            jb_cols.iter().copied(),
            "qdot_b",
            "q̇_b = step · ∇_b H'",
            vecv(qb),
        );
    } else {
        out.joint_item(
            a.ctx,
            jb_cols.iter().copied(),
            "reduced_gradient",
            "x₀_b − (J_a⁻¹J_b)ᵀ x₀_a (x₀ = step ∇H)",
            vecv(rg),
        );
        out.joint_item(
            a.ctx,
            jb_cols.iter().copied(),
            "qdot_b",
            "q̇_b = x₀_b − (J_a⁻¹J_b)ᵀ x₀_a",
            vecv(qb),
        );
    }
    out.joint_item(
        a.ctx,
        ja_cols.iter().copied(),
        "qdot_a",
        "q̇_a = J_a⁻¹(b − J_b q̇_b)",
        vecv(qa),
    );
}

/// The m columns of J (0-based) whose square block has the largest σ_min/σ_max.
fn best_block(j: &DMatrix<f64>, m: usize, n: usize) -> Vec<usize> {
    let mut best: Option<(f64, Vec<usize>)> = None;
    let mut comb: Vec<usize> = (0..m).collect();
    loop {
        let ja = DMatrix::from_fn(m, m, |r, c| j[(r, comb[c])]);
        let s = svd::singular_values(&ja);
        let cond = s.last().copied().unwrap_or(0.0) / s.first().copied().unwrap_or(0.0).max(1e-300);
        if best.as_ref().is_none_or(|b| cond > b.0 + 1e-12) {
            best = Some((cond, comb.clone()));
        }
        // Next combination in lexicographic order.
        let mut i = m;
        while i > 0 && comb[i - 1] == n - m + i - 1 {
            i -= 1;
        }
        if i == 0 {
            break;
        }
        comb[i - 1] += 1;
        for k in i..m {
            comb[k] = comb[k - 1] + 1;
        }
    }
    best.expect("at least one combination").1
}

/// Saturation in the null space under the bounds of the level, with its iterations.
pub fn sns(a: &Args) -> Outcome {
    let ctx = a.ctx;
    let bd = need_bounds(a);
    let r = sns::sns(&a.j, &a.b, &bd.lower, &bd.upper);
    let mut out = Outcome::new(r.x.clone());
    out.item("scale", "task scaling factor s", Value::Scalar(r.scale));
    out.item(
        "saturated",
        "saturated joints",
        Value::Text(if r.saturated.is_empty() {
            "none".into()
        } else {
            r.saturated
                .iter()
                .map(|(i, v)| format!("q{} = {:.4}", i + 1, v))
                .collect::<Vec<_>>()
                .join(", ")
        }),
    );
    out.item(
        "iterations",
        "SNS iterations",
        Value::Int(r.steps.len() as i64),
    );
    out.tables.push(sns_table(ctx, &r));
    if r.scale < 1.0 {
        out.notes.push(format!(
            "the task is infeasible within the bounds: it is scaled by s = {:.4}",
            r.scale
        ));
    }
    out
}

/// The table of SNS iterations: the command, the violated and the saturated joints.
fn sns_table(ctx: &Ctx, r: &sns::Sns) -> Table {
    let sym = ctx.level.symbol();
    let mut t = Table {
        id: "sns_iterations".into(),
        title: "SNS iterations".into(),
        columns: vec!["iteration".into()],
        rows: Vec::new(),
    };
    t.columns.extend((1..=ctx.n).map(|i| format!("{sym}{i}")));
    t.columns
        .extend(["violated".into(), "saturated".into(), "scale".into()]);
    for (k, s) in r.steps.iter().enumerate() {
        let mut row = vec![Cell::Text((k + 1).to_string())];
        row.extend(s.x.iter().map(|v| Cell::Num(clean(*v))));
        row.push(Cell::Text(if s.violated.is_empty() {
            "—".into()
        } else {
            s.violated
                .iter()
                .map(|i| (i + 1).to_string())
                .collect::<Vec<_>>()
                .join(", ")
        }));
        row.push(Cell::Text(match s.saturated {
            Some((i, v)) => {
                format!("{sym}{} = {}", i + 1, crate::report::format::num(v, 4))
            }
            None => "—".into(),
        }));
        row.push(Cell::Num(s.scale));
        t.rows.push(row);
    }
    t
}
