//! The printed forms of `linear_system` results: expressions, rational functions,
//! inequalities, control laws, and the sections of the model, the laws, the closed loop
//! and a Routh table.

use super::compute::analysis::RouthResult;
use super::compute::closed_loop::{ActuatorLaw, Loop, MechanicalSystem};
use crate::report::{Cell, Expression, Section, Table, Value};
use crate::symbolic::expr::Expr;
use crate::symbolic::routh::Event;
use crate::symbolic::sign::Inequality;
use crate::symbolic::{to_notations_with, to_text_with, RatFun, TextOptions};

pub fn text(e: &Expr) -> String {
    to_text_with(e, &TextOptions { unicode_dots: true })
}

/// The three printed forms of an exact expression.
pub fn expr_value(e: &Expr) -> Expression {
    let n = to_notations_with(e, &TextOptions { unicode_dots: true });
    Expression {
        text: n.text,
        infix: n.infix,
        latex: n.latex,
    }
}

/// The three printed forms of a rational function.
pub fn ratfun_value(r: &RatFun) -> Expression {
    if let Some(e) = r.as_expr() {
        return expr_value(e);
    }
    let wrap = |e: &Expr| {
        if e.len() > 1 {
            format!("({})", text(e))
        } else {
            text(e)
        }
    };
    // A denominator of several factors needs parentheses too: x/(k1 k2), not x/k1 k2.
    let den = match wrap(&r.den) {
        d if !d.starts_with('(') && d.contains([' ', '/']) => format!("({d})"),
        d => d,
    };
    let n = r.notations();
    Expression {
        text: format!("{}/{den}", wrap(&r.num)),
        infix: n.infix,
        latex: n.latex,
    }
}

fn inequality_value(i: &Inequality) -> Expression {
    Expression {
        text: format!("{} > 0", i.text()),
        infix: i.infix(),
        latex: format!("{} > 0", i.latex()),
    }
}

pub fn vector(v: &[RatFun]) -> Value {
    Value::ExprVector(v.iter().map(ratfun_value).collect())
}

pub fn matrix(m: &[Vec<Expr>]) -> Value {
    Value::ExprMatrix(
        m.iter()
            .map(|r| r.iter().map(expr_value).collect())
            .collect(),
    )
}

/// Rows of rational functions (one per direction of a null space).
pub fn ratfun_rows(m: &[Vec<RatFun>]) -> Value {
    Value::ExprMatrix(
        m.iter()
            .map(|r| r.iter().map(ratfun_value).collect())
            .collect(),
    )
}

/// Σ_j (M_ij q̈_j + D_ij q̇_j + K_ij q_j) for each row.
fn equations(m: &[Vec<Expr>], d: &[Vec<Expr>], k: &[Vec<Expr>]) -> Vec<RatFun> {
    let n = m.len();
    (0..n)
        .map(|i| {
            let mut e = Expr::zero();
            for j in 0..n {
                let v = j as u16 + 1;
                e += &(&m[i][j] * &Expr::qdd(v));
                e += &(&d[i][j] * &Expr::qd(v));
                e += &(&k[i][j] * &Expr::q(v));
            }
            RatFun::from(e)
        })
        .collect()
}

pub fn law_text(plant: &MechanicalSystem, l: &ActuatorLaw) -> String {
    let y = &plant.sensors[l.sensor].name;
    let mut s = format!(
        "{} = {} ({} − {y})",
        l.name,
        text_r(&RatFun::from(l.kp.clone())),
        text_r(&l.r)
    );
    if let Some(ki) = &l.ki {
        s.push_str(&format!(
            " + {} ∫({} − {y}) dt",
            text_r(&RatFun::from(ki.clone())),
            text_r(&l.r)
        ));
    }
    if let Some(kd) = &l.kd {
        s.push_str(&format!(" − {} d{y}/dt", text_r(&RatFun::from(kd.clone()))));
    }
    for (si, g) in &l.feedback {
        s.push_str(&format!(" + ({}) {}", text(g), plant.sensors[*si].name));
    }
    if !l.ff.is_zero() {
        s.push_str(&format!(" + {}", text_r(&l.ff)));
    }
    s
}

fn text_r(r: &RatFun) -> String {
    let t = ratfun_value(r).text;
    if r.as_expr().is_some_and(|e| e.len() > 1) {
        format!("({t})")
    } else {
        t
    }
}

/// Which bodies a law reads: local when only its actuator's.
fn law_bodies(plant: &MechanicalSystem, l: &ActuatorLaw) -> std::collections::BTreeSet<usize> {
    let mut b = plant.sensors[l.sensor].bodies.clone();
    for (si, _) in &l.feedback {
        b.extend(plant.sensors[*si].bodies.iter().copied());
    }
    b
}

/// `[system]` as M, D, K, f, the equations and the sensors.
pub fn model_section(plant: &MechanicalSystem) -> Section {
    let n = plant.names.len();
    let mut sec = Section::new("model", "Dynamic model M q̈ + D q̇ + K q = f + B u");
    let coordinates: Vec<String> = plant
        .names
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let unit = if plant.rotational[i] { "rad" } else { "m" };
            format!("q{} = {b} [{unit}]", i + 1)
        })
        .collect();
    sec.push(
        "coordinates",
        "coordinates",
        Value::Text(coordinates.join(", ")),
    );
    sec.push("M", "M", matrix(&plant.m));
    sec.push("D", "D", matrix(&plant.d));
    sec.push("K", "K", matrix(&plant.k));
    sec.push("f", "f (constant external forces)", vector(&plant.f));
    sec.push(
        "equations",
        "M q̈ + D q̇ + K q (left-hand sides)",
        vector(&equations(&plant.m, &plant.d, &plant.k)),
    );
    for s in &plant.sensors {
        let mut e = Expr::zero();
        for i in 0..n {
            e += &(&s.c[i] * &Expr::q(i as u16 + 1));
            e += &(&s.cv[i] * &Expr::qd(i as u16 + 1));
        }
        sec.notes
            .push(format!("sensor {} = {} = {}", s.name, s.what, text(&e)));
    }
    sec
}

/// `[[control]]`: each law, the bodies it reads, designed gains, `decentralized`.
pub fn control_section(plant: &MechanicalSystem, laws: &[ActuatorLaw]) -> Section {
    let mut sec = Section::new("control", "Control laws");
    let mut decentralized = true;
    for l in laws {
        let bodies = law_bodies(plant, l);
        let local = bodies.iter().all(|b| *b == l.actuator);
        decentralized &= local;
        let reads: Vec<&str> = bodies.iter().map(|b| plant.names[*b].as_str()).collect();
        let label = format!(
            "{} ({}) on {}",
            l.name,
            l.letters(),
            plant.names[l.actuator]
        );
        let locality = if local { "local" } else { "not local" };
        let what = format!(
            "{}; reads {} ({locality})",
            law_text(plant, l),
            reads.join(", ")
        );
        sec.push(&l.name, &label, Value::Text(what));
        if l.designed {
            sec.push(
                &format!("{}_kp", l.name),
                &format!("K_P of {} (from the poles)", l.name),
                Value::Expr(expr_value(&l.kp)),
            );
            if let Some(kd) = &l.kd {
                sec.push(
                    &format!("{}_kd", l.name),
                    &format!("K_D of {} (from the poles)", l.name),
                    Value::Expr(expr_value(kd)),
                );
            }
        }
    }
    if !laws.is_empty() {
        sec.push("decentralized", "decentralized", Value::Bool(decentralized));
    } else {
        sec.notes.push("no control law: the free system".into());
    }
    sec
}

/// The closed loop M̄, D̄, K̄, b and its integrators.
pub fn closed_loop_section(plant: &MechanicalSystem, lp: &Loop) -> Section {
    let mut sec = Section::new("closed_loop", "Closed loop M̄ q̈ + D̄ q̇ + K̄ q = b");
    sec.push("M_bar", "M̄", matrix(&lp.m));
    sec.push("D_bar", "D̄", matrix(&lp.d));
    sec.push("K_bar", "K̄", matrix(&lp.k));
    sec.push("b", "b", vector(&lp.b));
    for (l, it) in lp.integrators.iter().enumerate() {
        sec.notes.push(format!(
            "integral action: z{} with ż{} = {} − y, adds {} z{} to the force on {}",
            l + 1,
            l + 1,
            ratfun_value(&it.r).text,
            text(&it.ki),
            l + 1,
            plant.names[it.actuator]
        ));
    }
    sec
}

/// The Routh table, its first column, conditions, verdict and special cases.
pub fn routh_section(id: &str, title: &str, r: &RouthResult) -> Section {
    let mut sec = Section::new(id, title);
    let n = r.table.degree;
    let width = r.table.rows.first().map_or(1, Vec::len);
    let mut t = Table {
        id: "table".into(),
        title: "Routh table".into(),
        columns: std::iter::once("row".to_string())
            .chain((1..=width).map(|j| format!("col {j}")))
            .collect(),
        rows: Vec::new(),
    };
    for (i, row) in r.table.rows.iter().enumerate() {
        let mut cells = vec![Cell::Text(format!("s^{}", n - i))];
        cells.extend(row.iter().map(|x| Cell::Text(ratfun_value(x).text)));
        t.rows.push(cells);
    }
    sec.tables.push(t);
    sec.push(
        "first_column",
        "first column (ε → 0⁺)",
        vector(&r.first_column),
    );
    push_conditions(&mut sec, r);
    for e in &r.table.events {
        sec.notes.push(event_note(e));
    }
    sec
}

fn event_note(e: &Event) -> String {
    match e {
        Event::ZeroFirst { power } => format!(
            "zero first element in the row of s^{power}: replaced by ε (eps) → 0⁺, signs read in the limit"
        ),
        Event::ZeroRow { power, auxiliary } => format!(
            "row of s^{power} all zero: replaced by the derivative of the auxiliary polynomial with coefficients ({}) (powers s^{}, s^{}, …): roots symmetric about the origin",
            auxiliary.iter().map(|a| ratfun_value(a).text).collect::<Vec<_>>().join(", "),
            power + 1,
            (power + 1).saturating_sub(2),
        ),
    }
}

/// The Routh conditions (each > 0) and the verdict, as report items.
pub fn push_conditions(sec: &mut Section, r: &RouthResult) {
    sec.push(
        "conditions",
        "stability conditions (each > 0)",
        Value::ExprVector(r.conditions.iter().map(inequality_value).collect()),
    );
    sec.push(
        "verdict",
        "Routh criterion",
        Value::Text(r.stability.text().into()),
    );
    if r.zero_row() && !r.conditions.is_empty() {
        sec.notes.push(
            "a row of zeros: the conditions are necessary, not sufficient (the roots of the auxiliary polynomial lie on the imaginary axis or symmetric about the origin, never all in the open left half-plane)".into(),
        );
    }
}
