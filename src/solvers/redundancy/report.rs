//! The pieces of the report of the `schemes` form: matrices and vectors with rounding
//! dust printed as zero, one scheme's outcome (its command, items, notes, tables),
//! and the sections of the tasks, the null-space term, a scheme's command and the
//! comparison of the schemes.

use super::context::{command_unit, stacked, Ctx};
use super::tasks::Task;
use super::Level;
use crate::numerics::pinv::pinv;
use crate::numerics::svd::sigma_min;
use crate::report::{Cell, Item, Section, Table, Value};
use nalgebra::{DMatrix, DVector};

/// A matrix value, rounding dust printed as zero.
pub fn mat(m: &DMatrix<f64>) -> Value {
    Value::Matrix(
        (0..m.nrows())
            .map(|i| (0..m.ncols()).map(|j| clean(m[(i, j)])).collect())
            .collect(),
    )
}

/// A vector value, rounding dust printed as zero.
pub fn vecv(v: &DVector<f64>) -> Value {
    Value::Vector(v.iter().map(|x| clean(*x)).collect())
}

/// Rounding dust (|x| < 1e−13) printed as zero.
pub fn clean(x: f64) -> f64 {
    if x.abs() < 1e-13 {
        0.0
    } else {
        x
    }
}

/// An item of a scheme: key, label, value and unit.
pub type OutItem = (String, String, Value, Option<String>);

/// One scheme's outcome.
pub struct Outcome {
    pub x: DVector<f64>,
    pub items: Vec<OutItem>,
    pub notes: Vec<String>,
    pub tables: Vec<Table>,
}

impl Outcome {
    pub fn new(x: DVector<f64>) -> Self {
        Outcome {
            x,
            items: Vec::new(),
            notes: Vec::new(),
            tables: Vec::new(),
        }
    }
    pub fn item(&mut self, key: &str, label: &str, v: Value) {
        self.items.push((key.into(), label.into(), v, None));
    }
    /// An item over the joints `joints`, in the command's unit.
    pub fn joint_item(
        &mut self,
        ctx: &Ctx,
        joints: impl IntoIterator<Item = usize>,
        key: &str,
        label: &str,
        v: Value,
    ) {
        let unit = command_unit(ctx, joints);
        self.items.push((key.into(), label.into(), v, unit));
    }
}

/// Sets an item's unit, when there is one.
pub fn with_unit(item: &mut Item, unit: Option<String>) {
    item.unit = unit;
}

/// The section of the tasks: r, J, the drift terms, e, b and σ_min of each, then the
/// stack and its rank.
pub fn task_section(ctx: &Ctx) -> Section {
    let several = ctx.tasks.len() > 1;
    let mut tsec = Section::new("tasks", "Tasks");
    for (k, t) in ctx.tasks.iter().enumerate() {
        push_task(ctx, &mut tsec, k, t);
    }
    let all: Vec<usize> = (0..ctx.tasks.len()).collect();
    let (j_all, _) = stacked(ctx, &all);
    let rank_all = pinv(&j_all).1;
    if several {
        tsec.push("J", "J_E = [J1; J2; …]", mat(&j_all));
        tsec.push(
            "sigma_min",
            "σ_min(J_E)",
            Value::Scalar(clean(sigma_min(&j_all))),
        );
    }
    tsec.push(
        "rank",
        if several { "rank J_E" } else { "rank J" },
        Value::Int(rank_all as i64),
    );
    if rank_all < j_all.nrows() {
        tsec.notes.push(format!(
            "the (stacked) task Jacobian is singular: rank {rank_all} < {} rows",
            j_all.nrows()
        ));
    }
    tsec
}

/// The items of task k.
/// The task errors e = r_d − r, ė = ṙ_d − J q̇, ë = r̈_d − (J q̈ + J̇ q̇), those given.
fn push_errors(tsec: &mut Section, t: &Task, s: &str, lab: &str) {
    if let Some(e) = &t.error {
        tsec.push(&format!("e{s}"), &format!("e{lab} = r_d − r"), vecv(e));
    }
    if let Some(e) = &t.edot {
        tsec.push(
            &format!("edot{s}"),
            &format!("ė{lab} = ṙ_d − J{lab} q̇"),
            vecv(e),
        );
    }
    if let Some(e) = &t.eddot {
        tsec.push(
            &format!("eddot{s}"),
            &format!("ë{lab} = r̈_d − (J{lab} q̈ + J̇{lab} q̇)"),
            vecv(e),
        );
    }
}

fn push_task(ctx: &Ctx, tsec: &mut Section, k: usize, t: &Task) {
    let several = ctx.tasks.len() > 1;
    let sym = ctx.level.symbol();
    let (s, lab) = task_suffix(several, k);
    tsec.notes.push(format!(
        "task{}: {} ({})",
        if several {
            format!(" {}", k + 1)
        } else {
            String::new()
        },
        t.label,
        t.rows.join(", ")
    ));
    if let Some(r) = &t.value {
        tsec.push(&format!("r{s}"), &format!("r{lab}(q)"), vecv(r));
    }
    tsec.push(&format!("J{s}"), &format!("J{lab}(q)"), mat(&t.j));
    if let Some(h) = &t.jdot_qdot {
        tsec.push(&format!("Jdot_qdot{s}"), &format!("J̇{lab} q̇"), vecv(h));
    }
    if let Some(jd) = &t.jdot {
        tsec.push(&format!("Jdot{s}"), &format!("J̇{lab}(q, q̇)"), mat(jd));
    }
    if let Some(h) = &t.jddot_qdot {
        tsec.push(&format!("Jddot_qdot{s}"), &format!("J̈{lab} q̇"), vecv(h));
    }
    if ctx.level == Level::Jerk {
        tsec.push(
            &format!("drift{s}"),
            &format!("2J̇{lab}q̈ + J̈{lab}q̇"),
            vecv(&t.drift),
        );
    }
    push_errors(tsec, t, &s, &lab);
    tsec.push(
        &format!("b{s}"),
        &format!("b{lab} (J{lab} {sym} = b{lab})"),
        vecv(&t.b),
    );
    tsec.push(
        &format!("sigma_min{s}"),
        &format!("σ_min(J{lab})"),
        Value::Scalar(clean(sigma_min(&t.j))),
    );
}

/// H, ∇H, the step and x₀, when a null-space term is given.
pub fn null_space_section(ctx: &Ctx) -> Option<Section> {
    if ctx.x0.is_none() && ctx.gradient.is_none() {
        return None;
    }
    let mut s = Section::new("null_space_term", "Null-space term");
    if let Some(g) = &ctx.gradient {
        s.push("H", &format!("H(q) ({})", g.name), Value::Scalar(g.h));
        s.push("grad_H", "∇H(q)", vecv(&g.grad));
        s.push(
            "step",
            "signed step (x₀ = step · ∇H)",
            Value::Scalar(g.step),
        );
        s.notes.extend(g.method.map(String::from));
    }
    if let Some(x0) = &ctx.x0 {
        with_unit(
            s.push("x0", &format!("{}₀", ctx.level.symbol()), vecv(x0)),
            command_unit(ctx, 0..ctx.n),
        );
    }
    Some(s)
}

/// One row of the comparison: id, command, task errors, feasibility.
pub type Row = (String, DVector<f64>, Vec<f64>, Option<bool>);

/// The command, its norm, the realized tasks and their errors, T and ½‖x‖², and the
/// feasibility; returns the task errors and the feasibility for the comparison.
pub fn command_items(
    ctx: &Ctx,
    sec: &mut Section,
    x: &DVector<f64>,
    mass: Option<&DMatrix<f64>>,
) -> (Vec<f64>, Option<bool>) {
    let sym = ctx.level.symbol();
    with_unit(
        sec.push(ctx.level.command_key(), sym, vecv(x)),
        command_unit(ctx, 0..ctx.n),
    );
    sec.push("norm", &format!("‖{sym}‖"), Value::Scalar(x.norm()));
    let errs = task_error_items(ctx, sec, x);
    if let (Level::Velocity, Some(m)) = (ctx.level, mass) {
        sec.push(
            "kinetic_energy",
            "T = ½ q̇ᵀ M q̇",
            Value::Scalar(0.5 * x.dot(&(m * x))),
        )
        .unit("J");
    }
    sec.push(
        "half_norm_squared",
        &format!("½‖{sym}‖²"),
        Value::Scalar(0.5 * x.norm_squared()),
    );
    let feasible = ctx
        .bounds
        .as_ref()
        .map(|b| (0..ctx.n).all(|i| x[i] >= b.lower[i] - 1e-9 && x[i] <= b.upper[i] + 1e-9));
    if let Some(f) = feasible {
        sec.push("feasible", "within the bounds", Value::Bool(f));
    }
    (errs, feasible)
}

/// Per task the realized J x + drift and the error e = b − J x (with its norm when there
/// are several), then ‖e‖ of all tasks stacked; returns each task's ‖e‖.
fn task_error_items(ctx: &Ctx, sec: &mut Section, x: &DVector<f64>) -> Vec<f64> {
    let several = ctx.tasks.len() > 1;
    let sym = ctx.level.symbol();
    let mut errs = Vec::new();
    let mut stacked_err = Vec::new();
    for (k, t) in ctx.tasks.iter().enumerate() {
        let realized = &t.j * x + &t.drift;
        let e = (&t.b - &t.j * x).map(clean);
        let (s, lab) = task_suffix(several, k);
        sec.push(
            &format!("realized{s}"),
            &format!("J{lab} {sym} + drift (realized task)"),
            vecv(&realized),
        );
        sec.push(
            &format!("error{s}"),
            &format!("task error b{lab} − J{lab} {sym}"),
            vecv(&e),
        );
        if several {
            sec.push(
                &format!("error_norm{s}"),
                &format!("‖e{lab}‖"),
                Value::Scalar(e.norm()),
            );
        }
        errs.push(e.norm());
        stacked_err.extend(e.iter().copied());
    }
    let label = if several {
        "‖e‖ (all tasks)"
    } else {
        "‖e‖"
    };
    let total = DVector::from_vec(stacked_err).norm();
    sec.push("error_norm", label, Value::Scalar(total));
    errs
}

/// The comparison table of the schemes and the smallest command.
pub fn comparison(ctx: &Ctx, rows: &[Row]) -> Section {
    let several = ctx.tasks.len() > 1;
    let sym = ctx.level.symbol();
    let mut cmp = Section::new("comparison", "Comparison of the schemes");
    let mut table = Table {
        id: "schemes".into(),
        title: String::new(),
        columns: vec!["scheme".into()],
        rows: Vec::new(),
    };
    table
        .columns
        .extend((1..=ctx.n).map(|i| format!("{sym}{i}")));
    table.columns.push(format!("‖{sym}‖"));
    for k in 1..=ctx.tasks.len() {
        table.columns.push(if several {
            format!("‖e{k}‖")
        } else {
            "‖e‖".into()
        });
    }
    if ctx.bounds.is_some() {
        table.columns.push("feasible".into());
    }
    for (id, x, errs, feasible) in rows {
        let mut row = vec![Cell::Text(id.clone())];
        row.extend(x.iter().map(|v| Cell::Num(*v)));
        row.push(Cell::Num(x.norm()));
        row.extend(errs.iter().map(|e| Cell::Num(*e)));
        if let Some(f) = feasible {
            row.push(Cell::Text(if *f { "yes" } else { "no" }.into()));
        }
        table.rows.push(row);
    }
    cmp.tables.push(table);
    let best = rows
        .iter()
        .min_by(|a, b| a.1.norm().total_cmp(&b.1.norm()))
        .expect("at least one scheme");
    cmp.push(
        "smallest_norm",
        &format!("smallest ‖{sym}‖"),
        Value::Text(best.0.clone()),
    );
    let exact: Vec<&str> = rows
        .iter()
        .filter(|r| r.2.iter().all(|e| *e < 1e-9))
        .map(|r| r.0.as_str())
        .collect();
    cmp.notes.push(format!(
        "schemes that realize every task exactly: {}",
        if exact.is_empty() {
            "none".to_string()
        } else {
            exact.join(", ")
        }
    ));
    cmp
}

/// The key suffix (`_2`) and label (`2`) of task k when there are several tasks, else
/// empty strings.
fn task_suffix(several: bool, k: usize) -> (String, String) {
    if several {
        (format!("_{}", k + 1), format!("{}", k + 1))
    } else {
        (String::new(), String::new())
    }
}
