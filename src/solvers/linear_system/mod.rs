//! `solver = "linear_system"`: a linear mechanical system (masses or inertias, springs,
//! dampers, constant forces, sensors) under per-actuator P/PD/PI/PID laws with
//! feedforward, analysed exactly in the file's symbols:
//! - the closed loop M̄ q̈ + D̄ q̇ + K̄ q = b (with integral action, the augmented
//!   state (q, z), ż = r − y) and its unique equilibrium, solved by Cramer's rule;
//! - Sylvester definiteness of M̄, D̄, K̄ under the declared signs, the energy Lyapunov
//!   function V with V̇ = −q̇ᵀD̄q̇ verified symbolically, and the LaSalle conclusion;
//! - the characteristic polynomial det P(s), its Routh table (special cases included)
//!   and the stability conditions simplified under the declared signs;
//! - for a single loop: P(s), C(s), W(s), W_e(s), step and ramp errors (final value);
//! - the constant feedforward that puts the equilibrium on the target, re-checked, and
//!   the integral alternative with its conditions;
//! - at a numeric instance: eigenvalues, exact Routh sign changes, and an RK4 step
//!   response that must converge to the computed equilibrium (`--plot`).
//!
//! See: Robotics 2, 13 Feb 2023, Ex. 3; 4 Feb 2021, Ex. 4.

pub mod analysis;
pub mod model;
pub mod numeric;

use crate::error::{unsolvable, InputError};
use crate::problem::linear::AnalysisSection;
use crate::problem::{Env, Problem};
use crate::report::{Cell, Expression, Line, Report, Section, Series, Table, Value};
use crate::symbolic::expr::{Expr, Var};
use crate::symbolic::routh::Event;
use crate::symbolic::sign::{number_sign, Assumptions, Inequality, Sign};
use crate::symbolic::{to_expr, to_notations_with, to_text_with, RatFun, Symbols, TextOptions};
use analysis::{Definiteness, RouthResult};
use model::{at, Instance, Law, Loop, Plant, Reader};

/// Most fixed RK4 steps a step-response check may take (a few seconds of work).
const MAX_SIMULATION_STEPS: f64 = 2e6;

fn text(e: &Expr) -> String {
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
    Expression {
        text: format!("{}/{}", wrap(&r.num), wrap(&r.den)),
        infix: r.to_infix(),
        latex: r.to_latex(),
    }
}

fn inequality_value(i: &Inequality) -> Expression {
    Expression {
        text: format!("{} > 0", i.text()),
        infix: i.infix(),
        latex: format!("{} > 0", i.latex()),
    }
}

fn vector(v: &[RatFun]) -> Value {
    Value::ExprVector(v.iter().map(ratfun_value).collect())
}

fn matrix(m: &[Vec<Expr>]) -> Value {
    Value::ExprMatrix(
        m.iter()
            .map(|r| r.iter().map(expr_value).collect())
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

/// Reads `[analysis] instance`: numbers for free symbols, checked against the declared
/// signs.
fn instance(rd: &Reader, a: &AnalysisSection) -> Result<Instance, InputError> {
    let p = rd.problem;
    let mut out = Instance::new();
    let Some(map) = &a.instance else {
        return Ok(out);
    };
    let consts = Symbols {
        params: Some(Default::default()),
        ..Default::default()
    };
    for (name, num) in map.get_ref() {
        let key = format!("analysis.instance.{name}");
        if !rd.free.contains(name) {
            return Err(p.error(
                &key,
                num.span.clone(),
                format!("`{name}` is not a free symbol"),
                Some(format!(
                    "the instance gives values to free symbols: {}",
                    rd.free.join(", ")
                )),
            ));
        }
        let ast = num
            .ast()
            .map_err(|m| p.error(&key, num.span.clone(), m, None))?;
        let value = to_expr(&ast, &consts)
            .ok()
            .and_then(|e| e.as_constant())
            .ok_or_else(|| {
                p.error(
                    &key,
                    num.span.clone(),
                    "an instance value must be a number",
                    None,
                )
            })?;
        let var = Var::param(name);
        if rd.assumptions.positive.contains(&var) && number_sign(&value) != Sign::Positive {
            return Err(p.error(
                &key,
                num.span.clone(),
                format!(
                    "`{name}` is declared positive but the instance gives it {}",
                    value.to_f64()
                ),
                Some("the sign assumption contradicts the value: change one of them".into()),
            ));
        }
        out.insert(var, value);
    }
    Ok(out)
}

fn law_text(plant: &Plant, l: &Law) -> String {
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
fn law_bodies(plant: &Plant, l: &Law) -> std::collections::BTreeSet<usize> {
    let mut b = plant.sensors[l.sensor].bodies.clone();
    for (si, _) in &l.feedback {
        b.extend(plant.sensors[*si].bodies.iter().copied());
    }
    b
}

fn routh_section(id: &str, title: &str, r: &RouthResult) -> Section {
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
        sec.notes.push(match e {
            Event::ZeroFirst { power } => format!(
                "zero first element in the row of s^{power}: replaced by ε (eps) → 0⁺, signs read in the limit"
            ),
            Event::ZeroRow { power, auxiliary } => format!(
                "row of s^{power} all zero: replaced by the derivative of the auxiliary polynomial with coefficients ({}) (powers s^{}, s^{}, …): roots symmetric about the origin",
                auxiliary.iter().map(|a| ratfun_value(a).text).collect::<Vec<_>>().join(", "),
                power + 1,
                (power + 1).saturating_sub(2),
            ),
        });
    }
    sec
}

/// Exact Routh at the instance: (first column values, sign changes, zero row met).
fn numeric_routh(coeffs: &[Expr], inst: &Instance) -> Option<(Vec<f64>, usize, bool)> {
    let c: Vec<Expr> = coeffs.iter().map(|e| model::subst_all(e, inst)).collect();
    if c.iter().any(|e| !e.is_constant()) {
        return None;
    }
    let r = analysis::routh_analysis(&c, &Assumptions::default()).ok()?;
    let vals: Vec<f64> = r
        .first_column
        .iter()
        .map(|x| {
            let n = x.num.as_constant().map_or(f64::NAN, |v| v.to_f64());
            let d = x.den.as_constant().map_or(f64::NAN, |v| v.to_f64());
            n / d
        })
        .collect();
    let signs: Vec<i32> = vals.iter().map(|v| if *v > 0.0 { 1 } else { -1 }).collect();
    let zero_row = r
        .table
        .events
        .iter()
        .any(|e| matches!(e, Event::ZeroRow { .. }));
    Some((vals, crate::symbolic::routh::sign_changes(&signs), zero_row))
}

/// What the numbers say about one loop at the instance.
struct NumericLoop {
    q_bar: Vec<f64>,
    eigenvalues: Vec<(f64, f64)>,
    routh: Option<(Vec<f64>, usize, bool)>,
    conditions: Vec<f64>,
    ss: numeric::StateSpace,
}

fn numeric_loop(
    lp: &Loop,
    coeffs: &[Expr],
    q_bar: &[RatFun],
    conditions: &[Inequality],
    inst: &Instance,
) -> Option<NumericLoop> {
    let ss = numeric::state_space(lp, inst)?;
    let q_bar = q_bar
        .iter()
        .map(|r| Some(at(&r.num, inst)? / at(&r.den, inst)?))
        .collect::<Option<Vec<f64>>>()?;
    let conditions = conditions
        .iter()
        .map(|c| {
            let l = c.lhs();
            Some(at(&l.num, inst)? / at(&l.den, inst)?)
        })
        .collect::<Option<Vec<f64>>>()?;
    Some(NumericLoop {
        q_bar,
        eigenvalues: numeric::eigenvalues(&ss),
        routh: numeric_routh(coeffs, inst),
        conditions,
        ss,
    })
}

/// The Routh conditions (each > 0) and the verdict, as report items.
fn push_conditions(sec: &mut Section, r: &RouthResult) {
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
}

fn push_numeric(sec: &mut Section, prefix: &str, nl: &NumericLoop) {
    let k = |s: &str| format!("{prefix}{s}");
    let tag = if prefix.is_empty() {
        String::new()
    } else {
        format!("[{}] ", prefix.trim_end_matches('_'))
    };
    let l = |s: &str| format!("{tag}{s}");
    sec.push(&k("q_bar"), &l("q̄"), Value::Vector(nl.q_bar.clone()));
    sec.push(
        &k("eigenvalues"),
        &l("eigenvalues of the state matrix (re, im)"),
        Value::Matrix(nl.eigenvalues.iter().map(|e| vec![e.0, e.1]).collect()),
    );
    let max_re = nl
        .eigenvalues
        .iter()
        .map(|e| e.0)
        // NaN (eigenvalues of a non-finite state matrix) propagates, so `stable` is false.
        .fold(f64::NEG_INFINITY, |m, x| {
            if x.is_nan() || m.is_nan() {
                f64::NAN
            } else {
                m.max(x)
            }
        });
    sec.push(&k("max_real_part"), &l("max Re λ"), Value::Scalar(max_re));
    let stable = max_re < 0.0;
    if max_re.is_nan() {
        sec.notes.push(format!(
            "{tag}the instance makes the state matrix non-finite: its eigenvalues are not available"
        ));
    }
    sec.push(
        &k("stable"),
        &l("asymptotically stable (eigenvalues)"),
        Value::Bool(stable),
    );
    if let Some((col, changes, zero_row)) = &nl.routh {
        sec.push(
            &k("routh_first_column"),
            &l("Routh first column (exact, ε → 0⁺)"),
            Value::Vector(col.clone()),
        );
        sec.push(
            &k("sign_changes"),
            &l("sign changes (roots with Re > 0)"),
            Value::Int(*changes as i64),
        );
        let routh_stable = *changes == 0 && !zero_row;
        if routh_stable != stable {
            sec.notes.push(format!(
                "the Routh count ({changes} sign changes{}) and the eigenvalues (max Re λ = {max_re:e}) disagree: a pole lies on or next to the imaginary axis",
                if *zero_row { ", zero row" } else { "" }
            ));
        }
    }
    if !nl.conditions.is_empty() {
        sec.push(
            &k("conditions"),
            &l("stability conditions' left-hand sides"),
            Value::Vector(nl.conditions.clone()),
        );
        let hold = nl.conditions.iter().all(|c| *c > 0.0);
        sec.push(
            &k("conditions_hold"),
            &l("all conditions hold"),
            Value::Bool(hold),
        );
        if hold != stable {
            sec.notes.push(
                "the symbolic conditions and the eigenvalues disagree at this instance".into(),
            );
        }
    }
}

/// The integral alternative, kept for the numeric instance.
struct IntegralLoop {
    lp: Loop,
    coeffs: Vec<Expr>,
    q_bar: Vec<RatFun>,
    conditions: Vec<Inequality>,
}

fn unsolvable_equilibrium(lp: &Loop) -> anyhow::Error {
    let what = if lp.integrators.is_empty() {
        "K̄"
    } else {
        "P(0) = [K̄ −B K_I; C 0]"
    };
    unsolvable(
        format!("det {what} = 0: the closed loop has no unique equilibrium"),
        Some(
            "tie every body to the ground through a spring or a proportional law (a free mass or a \
             chain without stiffness to ground has a continuum of equilibria), or measure distinct outputs"
                .into(),
        ),
    )
}

/// The solver entry point.
pub fn solve(p: &Problem) -> anyhow::Result<Report> {
    p.reject_unused(&["system", "control", "analysis"])?;
    // The declared values against the declared signs.
    Env::new(p, &|_| 1.0)?;
    let rd = Reader::new(p)?;
    let sys = p.require(&p.doc.system, "system")?;
    let plant = model::plant(&rd, sys)?;
    let laws = model::laws(&rd, &plant, p.doc.control.as_deref().unwrap_or(&[]))?;
    let an = p.doc.analysis.clone().unwrap_or_default();
    let inst = instance(&rd, &an)?;
    let asm = &rd.assumptions;
    let n = plant.names.len();
    let lp = model::close(&plant, &laws);
    let mut report = Report::default();

    // --- model ---
    let mut sec = Section::new("model", "Dynamic model M q̈ + D q̇ + K q = f + B u");
    sec.push(
        "coordinates",
        "coordinates",
        Value::Text(
            plant
                .names
                .iter()
                .enumerate()
                .map(|(i, b)| {
                    format!(
                        "q{} = {b} [{}]",
                        i + 1,
                        if plant.rotational[i] { "rad" } else { "m" }
                    )
                })
                .collect::<Vec<_>>()
                .join(", "),
        ),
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
        sec.notes.push(format!(
            "sensor {} = {} = {}",
            s.name,
            s.what,
            text(&{
                let mut e = Expr::zero();
                for i in 0..n {
                    e += &(&s.c[i] * &Expr::q(i as u16 + 1));
                    e += &(&s.cv[i] * &Expr::qd(i as u16 + 1));
                }
                e
            })
        ));
    }
    report.sections.push(sec);

    // --- control ---
    let mut sec = Section::new("control", "Control laws");
    let mut decentralized = true;
    for l in &laws {
        let bodies = law_bodies(&plant, l);
        let local = bodies.iter().all(|b| *b == l.actuator);
        decentralized &= local;
        let reads: Vec<&str> = bodies.iter().map(|b| plant.names[*b].as_str()).collect();
        sec.push(
            &l.name,
            &format!(
                "{} ({}) on {}",
                l.name,
                l.letters(),
                plant.names[l.actuator]
            ),
            Value::Text(format!(
                "{}; reads {} ({})",
                law_text(&plant, l),
                reads.join(", "),
                if local { "local" } else { "not local" }
            )),
        );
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
    report.sections.push(sec);

    // --- closed loop ---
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
    report.sections.push(sec);

    // --- equilibrium ---
    let eq = analysis::equilibrium(&lp).map_err(|_| unsolvable_equilibrium(&lp))?;
    let mut sec = Section::new("equilibrium", "Equilibrium (q̄, 0)");
    sec.push("q_bar", "q̄", vector(&eq.q));
    sec.push(
        "det",
        if lp.integrators.is_empty() {
            "det K̄"
        } else {
            "det P(0)"
        },
        Value::Expr(expr_value(&eq.det)),
    );
    match asm.sign(&eq.det) {
        Sign::Positive => sec
            .notes
            .push("det > 0 under the declared signs: the equilibrium is unique".into()),
        Sign::Negative => sec.notes.push(
            "det < 0 under the declared signs: unique, but K̄ is not positive definite".into(),
        ),
        _ => sec.notes.push("unique wherever det ≠ 0".into()),
    }
    if !eq.z.is_empty() {
        sec.push("z_bar", "z̄ (integrator states)", vector(&eq.z));
    }
    let outputs: Vec<RatFun> = laws
        .iter()
        .map(|l| analysis::output(&plant.sensors[l.sensor].c, &eq.q))
        .collect();
    let errors: Vec<RatFun> = laws.iter().zip(&outputs).map(|(l, y)| &l.r - y).collect();
    let on_target = errors.iter().all(RatFun::is_zero);
    let forces = analysis::forces(&plant, &laws, &eq);
    if !laws.is_empty() {
        sec.push("outputs", "measured outputs ȳ", vector(&outputs));
        sec.push("errors", "steady-state errors r − ȳ", vector(&errors));
        sec.push("equals_target", "ȳ = r (on target)", Value::Bool(on_target));
        sec.push("forces", "control forces ū", vector(&forces));
    }
    report.sections.push(sec);

    // --- definiteness and Lyapunov ---
    let (dm, dd, dk) = (
        analysis::definiteness(&lp.m, asm),
        analysis::definiteness(&lp.d, asm),
        analysis::definiteness(&lp.k, asm),
    );
    let mut energy_decides = false;
    let mut stability_text = String::new();
    if lp.integrators.is_empty() {
        let mut sec = Section::new("definiteness", "Definiteness (Sylvester, declared signs)");
        let sym_note = |a: &[Vec<Expr>]| {
            if analysis::symmetric(a) {
                ""
            } else {
                " (of the symmetric part; the matrix is not symmetric)"
            }
        };
        sec.push(
            "M_bar",
            "M̄",
            Value::Text(format!("{}{}", dm.text(), sym_note(&lp.m))),
        );
        sec.push(
            "D_bar",
            "D̄",
            Value::Text(format!("{}{}", dd.text(), sym_note(&lp.d))),
        );
        sec.push(
            "K_bar",
            "K̄",
            Value::Text(format!("{}{}", dk.text(), sym_note(&lp.k))),
        );
        report.sections.push(sec);
        if let Some(ly) = analysis::lyapunov(&plant, &laws, &lp) {
            let mut sec = Section::new("lyapunov", "Lyapunov/LaSalle");
            sec.push("V", "V", Value::Expr(ratfun_value(&ly.v)));
            sec.push(
                "V_dot",
                "V̇ (along the closed loop)",
                Value::Expr(ratfun_value(&ly.v_dot)),
            );
            sec.push(
                "V_dot_expected",
                "−q̇ᵀ D̄ q̇",
                Value::Expr(expr_value(&ly.expected)),
            );
            sec.push("verified", "V̇ = −q̇ᵀ D̄ q̇ (exact)", Value::Bool(ly.verified));
            sec.push(
                "minimum_at_equilibrium",
                "∇V = K̄ q − b, ∂²V/∂q̇² = M̄",
                Value::Bool(ly.gradient_ok),
            );
            sec.notes.push(if ly.physical {
                "V = kinetic energy + elastic energy of the springs + potential of the proportional laws (½ K_P (r − y)²/γ for y = γ q_a) − work potential of the constant forces".into()
            } else {
                "V = ½ q̇ᵀ M̄ q̇ + ½ qᵀ K̄ q − qᵀ b (the laws are not potential forces)".into()
            });
            let all_pd =
                dm == Definiteness::PositiveDefinite && dk == Definiteness::PositiveDefinite;
            let conclusion = if ly.verified
                && ly.gradient_ok
                && all_pd
                && dd == Definiteness::PositiveDefinite
            {
                energy_decides = true;
                "M̄ > 0, K̄ > 0: V − V(q̄, 0) = ½ q̇ᵀM̄q̇ + ½ (q − q̄)ᵀK̄(q − q̄) is positive definite; V̇ = −q̇ᵀD̄q̇ ≤ 0 with D̄ > 0 vanishes only at q̇ = 0, where M̄ q̈ = K̄ (q̄ − q) ≠ 0 unless q = q̄; by LaSalle the equilibrium (q̄, 0) is globally asymptotically (exponentially, the system being linear) stable"
            } else if ly.verified
                && ly.gradient_ok
                && all_pd
                && dd == Definiteness::PositiveSemidefinite
            {
                "V > 0 and V̇ ≤ 0: stable; D̄ is only semidefinite, so LaSalle needs the invariant set in {D̄ q̇ = 0}: see the Routh analysis"
            } else {
                "the energy argument does not decide under the declared signs: see the Routh analysis"
            };
            sec.push("conclusion", "conclusion", Value::Text(conclusion.into()));
            report.sections.push(sec);
        }
        if energy_decides {
            stability_text = "globally asymptotically stable (Lyapunov/LaSalle)".into();
        }
    }

    // --- characteristic polynomial and Routh ---
    let (chi, coeffs) = analysis::characteristic(&lp);
    let mut sec = Section::new("characteristic", "Characteristic polynomial det P(s)");
    sec.push("polynomial", "det P(s)", Value::Expr(expr_value(&chi)));
    sec.push("degree", "degree", Value::Int(coeffs.len() as i64 - 1));
    report.sections.push(sec);
    let want_routh = an.routh.unwrap_or(!energy_decides);
    let mut conditions = Vec::new();
    if want_routh {
        match analysis::routh_analysis(&coeffs, asm) {
            Ok(r) => {
                if stability_text.is_empty() {
                    stability_text = r.stability.text().to_string();
                }
                conditions = r.conditions.clone();
                report
                    .sections
                    .push(routh_section("routh", "Routh criterion", &r));
            }
            Err(e) => report
                .notes
                .push(format!("symbolic Routh table skipped: {e}")),
        }
    }
    if !stability_text.is_empty() {
        let mut sec = Section::new("stability", "Stability");
        sec.push("verdict", "closed loop", Value::Text(stability_text));
        report.sections.push(sec);
    }

    // --- transfer functions ---
    if laws.len() == 1 && an.transfer.unwrap_or(true) {
        match analysis::transfer(&plant, &laws[0], &lp) {
            Ok(t) => {
                let mut sec = Section::new("transfer", "Transfer functions");
                let y = &plant.sensors[laws[0].sensor].name;
                sec.push(
                    "P",
                    &format!("P(s) = {y}(s)/{}(s)", laws[0].name),
                    Value::Expr(ratfun_value(&t.plant)),
                );
                sec.push("C", "C(s)", Value::Expr(ratfun_value(&t.controller)));
                sec.push(
                    "W",
                    &format!("W(s) = {y}(s)/r(s)"),
                    Value::Expr(ratfun_value(&t.closed)),
                );
                sec.push(
                    "W_e",
                    "W_e(s) = e(s)/r(s) = 1 − W(s)",
                    Value::Expr(ratfun_value(&t.error)),
                );
                match &t.step_error {
                    Some(e) => sec.push(
                        "step_error",
                        "e_∞ for a unit step (W_e(0))",
                        Value::Expr(ratfun_value(e)),
                    ),
                    None => sec.push(
                        "step_error",
                        "e_∞ for a unit step",
                        Value::Text("undefined (pole at s = 0)".into()),
                    ),
                };
                match &t.ramp_error {
                    Some(e) => sec.push(
                        "ramp_error",
                        "e_∞ for a unit ramp (lim W_e(s)/s)",
                        Value::Expr(ratfun_value(e)),
                    ),
                    None => sec.push("ramp_error", "e_∞ for a unit ramp", Value::Text("∞".into())),
                };
                sec.notes.push(
                    "final-value theorem: valid when the closed loop is asymptotically stable"
                        .into(),
                );
                report.sections.push(sec);
            }
            Err(e) => report
                .notes
                .push(format!("transfer functions skipped: {e}")),
        }
    } else if laws.len() > 1 && an.transfer == Some(true) {
        report
            .notes
            .push("transfer functions are computed for single-loop systems only".into());
    }

    // --- feedforward ---
    let mut ffw_loop: Option<(Loop, Vec<RatFun>)> = None;
    if !on_target && lp.integrators.is_empty() && !laws.is_empty() && an.feedforward.unwrap_or(true)
    {
        let mut sec = Section::new(
            "feedforward",
            "Feedforward correction: equilibrium on the target",
        );
        match analysis::feedforward(&plant, &laws, &lp) {
            Some((_, u)) => {
                let corrected: Vec<Law> = laws
                    .iter()
                    .zip(&u)
                    .map(|(l, ui)| Law { ff: &l.ff + ui, ..l.clone() })
                    .collect();
                let lp2 = model::close(&plant, &corrected);
                let eq2 = analysis::equilibrium(&lp2).map_err(|_| unsolvable_equilibrium(&lp2))?;
                let hit = corrected.iter().all(|l| {
                    (&l.r - &analysis::output(&plant.sensors[l.sensor].c, &eq2.q)).is_zero()
                });
                sec.push("F_ffw", "u_ffw", vector(&u));
                for l in &corrected {
                    sec.notes.push(law_text(&plant, l));
                }
                sec.push("q_bar", "q̄ with the feedforward (recomputed)", vector(&eq2.q));
                sec.push("equals_target", "ȳ = r", Value::Bool(hit));
                if let Some(ly) = analysis::lyapunov(&plant, &corrected, &lp2) {
                    sec.push("V", "V′ = V − qᵀ u_ffw", Value::Expr(ratfun_value(&ly.v)));
                    sec.push("V_dot", "V̇′", Value::Expr(ratfun_value(&ly.v_dot)));
                    sec.push("verified", "V̇′ = −q̇ᵀ D̄ q̇ (exact)", Value::Bool(ly.verified && ly.gradient_ok));
                }
                sec.notes.push("the feedforward depends on the model (spring stiffnesses, forces); integral action removes the error without it".into());
                ffw_loop = Some((lp2, eq2.q));
            }
            None => sec.notes.push("no constant feedforward places every output on its reference (singular conditions)".into()),
        }
        report.sections.push(sec);
    }

    // --- integral alternative ---
    let mut int_loop: Option<IntegralLoop> = None;
    if let Some(gains) = &an.integral_gains {
        let g = gains.get_ref();
        if g.len() != laws.len() {
            return Err(p
                .error(
                    "analysis.integral_gains",
                    gains.span(),
                    format!(
                        "has {} entries, one per control law ({}) expected",
                        g.len(),
                        laws.len()
                    ),
                    None,
                )
                .into());
        }
        let mut with_i = Vec::new();
        for (i, (l, gi)) in laws.iter().zip(g).enumerate() {
            let ki = rd.expr(gi, &format!("analysis.integral_gains[{i}]"))?;
            with_i.push(Law {
                ki: Some(ki),
                ..l.clone()
            });
        }
        let lp3 = model::close(&plant, &with_i);
        let mut sec = Section::new("integral", "Integral action (alternative)");
        for l in &with_i {
            sec.notes.push(law_text(&plant, l));
        }
        match analysis::equilibrium(&lp3) {
            Ok(eq3) => {
                let hit = with_i.iter().all(|l| {
                    (&l.r - &analysis::output(&plant.sensors[l.sensor].c, &eq3.q)).is_zero()
                });
                sec.push("q_bar", "q̄", vector(&eq3.q));
                sec.push("equals_target", "ȳ = r", Value::Bool(hit));
                let (chi3, c3) = analysis::characteristic(&lp3);
                sec.push("polynomial", "det P(s)", Value::Expr(expr_value(&chi3)));
                let mut conds = Vec::new();
                match analysis::routh_analysis(&c3, asm) {
                    Ok(r) => {
                        push_conditions(&mut sec, &r);
                        conds = r.conditions.clone();
                        let mut rs =
                            routh_section("integral_routh", "Routh criterion, integral action", &r);
                        rs.items.retain(|i| i.key == "first_column");
                        report.sections.push(sec.clone());
                        sec = rs;
                    }
                    Err(e) => sec.notes.push(format!("symbolic Routh table skipped: {e}")),
                }
                report.sections.push(sec);
                int_loop = Some(IntegralLoop {
                    lp: lp3,
                    coeffs: c3,
                    q_bar: eq3.q,
                    conditions: conds,
                });
            }
            Err(_) => {
                sec.notes
                    .push("the integral loop has no unique equilibrium".into());
                report.sections.push(sec);
            }
        }
    }

    // --- numeric instance ---
    let free_used = !rd.free.is_empty();
    let nl = numeric_loop(&lp, &coeffs, &eq.q, &conditions, &inst);
    match &nl {
        Some(nl) => {
            let mut sec = Section::new("instance", "Numeric instance");
            if free_used {
                sec.push(
                    "values",
                    "values",
                    Value::Text(
                        inst.iter()
                            .map(|(v, x)| format!("{} = {}", v.name(), x))
                            .collect::<Vec<_>>()
                            .join(", "),
                    ),
                );
            }
            push_numeric(&mut sec, "", nl);
            if let Some((lp2, q2)) = &ffw_loop {
                if let Some(n2) = numeric_loop(lp2, &analysis::characteristic(lp2).1, q2, &[], &inst) {
                    sec.push("feedforward_q_bar", "q̄ with the feedforward", Value::Vector(n2.q_bar));
                }
            }
            if let Some(il) = &int_loop {
                if let Some(n3) = numeric_loop(&il.lp, &il.coeffs, &il.q_bar, &il.conditions, &inst) {
                    push_numeric(&mut sec, "integral_", &n3);
                }
            }
            report.sections.push(sec);
        }
        None if free_used => report.notes.push(format!(
            "no numeric instance: give [analysis] instance = {{ {} }} for eigenvalues, Routh signs and simulation",
            rd.free.iter().map(|s| format!("{s} = ...")).collect::<Vec<_>>().join(", ")
        )),
        None => {}
    }

    // --- simulation ---
    if let Some(simd) = &an.simulate {
        let env = Env::new(p, &|_| 1.0)?;
        let duration = env.num(&simd.duration, "analysis.simulate.duration")?;
        if duration <= 0.0 {
            return Err(p
                .error(
                    "analysis.simulate.duration",
                    simd.duration.span.clone(),
                    "must be > 0",
                    None,
                )
                .into());
        }
        let Some(nl) = &nl else {
            return Err(p
                .error(
                    "analysis.simulate",
                    simd.duration.span.clone(),
                    "the simulation needs numbers for every free symbol",
                    Some("give [analysis] instance = { ... } for every free symbol".into()),
                )
                .into());
        };
        let fastest = nl
            .eigenvalues
            .iter()
            .map(|e| e.0.hypot(e.1))
            .fold(1e-9, f64::max);
        let h = match &simd.step {
            Some(s) => {
                let h = env.num(s, "analysis.simulate.step")?;
                if h <= 0.0 {
                    return Err(p
                        .error(
                            "analysis.simulate.step",
                            s.span.clone(),
                            "must be > 0",
                            None,
                        )
                        .into());
                }
                h
            }
            None => (duration / 2000.0).min(0.05 / fastest),
        };
        let steps = duration / h;
        if !steps.is_finite() || steps > MAX_SIMULATION_STEPS {
            return Err(p
                .error(
                    "analysis.simulate.duration",
                    simd.duration.span.clone(),
                    format!(
                        "{duration:.3e} s at a step of {h:.3e} s is {steps:.3e} RK4 steps, more than \
                         the limit of {MAX_SIMULATION_STEPS:e} (the fastest mode has |λ| = {fastest:.3e} 1/s)"
                    ),
                    Some("shorten the duration, or give gains of a realistic size".into()),
                )
                .into());
        }
        let (ts, xs) = numeric::simulate(&nl.ss, duration, h);
        let last = xs.last().expect("at least the initial state");
        let final_q: Vec<f64> = (0..n).map(|i| last[i]).collect();
        let scale = nl.q_bar.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        let err = final_q
            .iter()
            .zip(&nl.q_bar)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let mut sec = Section::new("simulation", "Step response from rest (RK4)");
        sec.push(
            "final",
            &format!("q(T), T = {duration} s"),
            Value::Vector(final_q),
        );
        sec.push("equilibrium", "q̄", Value::Vector(nl.q_bar.clone()));
        sec.push("error", "max |q(T) − q̄|", Value::Scalar(err));
        let converged = err <= 1e-3 * scale;
        sec.push(
            "converged",
            "converged to q̄ (1e-3 relative)",
            Value::Bool(converged),
        );
        sec.notes.push(format!(
            "fixed step h = {h:.3e} s, {} samples stored",
            ts.len()
        ));
        report.sections.push(sec);
        report.series.push(Series {
            id: "step_response".into(),
            title: "Step response of the closed loop (dashed: equilibrium)".into(),
            x_label: "t [s]".into(),
            y_label: "q".into(),
            x: ts,
            lines: (0..n)
                .map(|i| Line {
                    label: plant.names[i].clone(),
                    y: xs.iter().map(|x| x[i]).collect(),
                })
                .collect(),
            bounds: nl.q_bar.clone(),
        });
    }
    report.symbols = rd.free.clone();
    report.notes.push(
        "exact symbolic results: q_i, q̇_i are the coordinates in the order of [system] bodies; symbols declared positive = true decide signs".into(),
    );
    Ok(report)
}
