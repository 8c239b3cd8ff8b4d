//! The numeric passes of `linear_system`: the `instance` section (eigenvalues and their
//! verdict with a tolerance, the exact Routh count, the values of the symbolic
//! conditions) and the `simulation` section (RK4 step response, converged or diverged).

use super::compute::analysis::Rest;
use super::compute::instance::{
    numeric_loop, step, step_response, variants, NumericLoop, ResponseEnd, StepResponse, Symbolic,
};
use super::compute::numeric::{self, EigenVerdict, Spectrum};
use super::compute::stages::{Corrected, IntegralLoop, RestState};
use super::input;
use super::sections::RouthPass;
use super::{analysis_error, SystemCtx};
use crate::problem::Problem;
use crate::report::{Line, Report, Section, Series, Value};

/// `instance`: the numeric loop, the feedforward and integral variants.
pub(crate) fn section(
    cx: &SystemCtx,
    report: &mut Report,
    rest: &RestState,
    routh: &RouthPass,
    ffw: Option<&Corrected>,
    integral: Option<&IntegralLoop>,
) -> anyhow::Result<Option<NumericLoop>> {
    let inst = cx.inst;
    let no_conditions = Vec::new();
    let r = routh.result.as_ref();
    let sy = Symbolic {
        coeffs: &routh.coeffs,
        q_bar: rest.unique().map(|e| e.q.as_slice()),
        conditions: r.map_or(&no_conditions, |r| &r.conditions),
        sufficient: r.is_none_or(|r| !r.zero_row()),
    };
    let free_used = !cx.free.is_empty();
    let Some(nl) = numeric_loop(cx.lp, &sy, inst).map_err(analysis_error)? else {
        if free_used {
            report.notes.push(format!(
                "no numeric instance: give [analysis] instance = {{ {} }} for eigenvalues, Routh signs and simulation",
                cx.free.iter().map(|s| format!("{s} = ...")).collect::<Vec<_>>().join(", ")
            ));
        }
        return Ok(None);
    };
    let var = variants(inst, ffw, integral).map_err(analysis_error)?;
    let mut sec = Section::new("instance", "Numeric instance");
    if free_used {
        // In display order (kind, then name), not by interned id: a batch interns
        // symbols in the order of the files before this one.
        let mut named: Vec<_> = inst.iter().collect();
        named.sort_by_key(|(v, _)| v.kind());
        let values: Vec<String> = named
            .iter()
            .map(|(v, x)| format!("{} = {}", v.name(), x))
            .collect();
        sec.push("values", "values", Value::Text(values.join(", ")));
    }
    push_numeric(&mut sec, "", &nl);
    if let Some(q) = var.feedforward_q_bar {
        sec.push(
            "feedforward_q_bar",
            "q̄ with the feedforward",
            Value::Vector(q),
        );
    }
    if let Some(n3) = &var.integral {
        push_numeric(&mut sec, "integral_", n3);
    }
    report.sections.push(sec);
    Ok(Some(nl))
}

fn push_numeric(sec: &mut Section, prefix: &str, nl: &NumericLoop) {
    let k = |s: &str| format!("{prefix}{s}");
    let tag = if prefix.is_empty() {
        String::new()
    } else {
        format!("[{}] ", prefix.trim_end_matches('_'))
    };
    let l = |s: &str| format!("{tag}{s}");
    if let Some(q) = &nl.q_bar {
        sec.push(&k("q_bar"), &l("q̄"), Value::Vector(q.clone()));
    }
    sec.push(
        &k("eigenvalues"),
        &l("eigenvalues of the state matrix (re, im)"),
        Value::Matrix(nl.eigenvalues.iter().map(|e| vec![e.0, e.1]).collect()),
    );
    let max_re = nl
        .eigenvalues
        .iter()
        .map(|e| e.0)
        .fold(f64::NEG_INFINITY, f64::max);
    sec.push(&k("max_real_part"), &l("max Re λ"), Value::Scalar(max_re));
    push_eigen(sec, &l(""), &k("eigenvalue_verdict"), &tag, &nl.eig);
    let (spectrum, by) = nl.verdict;
    let stable = spectrum == Spectrum::Asymptotic;
    sec.push(
        &k("stable"),
        &l("asymptotically stable"),
        Value::Bool(stable),
    );
    sec.push(
        &k("stability"),
        &l("stability at the instance"),
        Value::Text(format!("{} — decided by the {by}", spectrum.text())),
    );
    if spectrum != nl.eig.spectrum {
        sec.notes.push(format!(
            "{tag}the eigenvalues alone read \"{}\" (max Re λ = {max_re:.3e}): a pole lies on or next to the imaginary axis, and the exact Routh count decides",
            nl.eig.spectrum.text()
        ));
    }
    push_routh(sec, &k, &l, nl);
    push_conditions_at(sec, &k, &l, &tag, nl, stable);
}

/// The eigenvalue verdict with its tolerance, and which eigenvalues lie on the axis.
fn push_eigen(sec: &mut Section, label_tag: &str, key: &str, tag: &str, eig: &EigenVerdict) {
    sec.push(
        key,
        &format!("{label_tag}eigenvalues say"),
        Value::Text(format!(
            "{} (|Re λ| ≤ {:.1e} counts as on the imaginary axis)",
            eig.spectrum.text(),
            eig.tol
        )),
    );
    if !eig.on_axis.is_empty() {
        let list: Vec<String> = eig.on_axis.iter().map(|e| format!("{:.4}i", e.1)).collect();
        sec.notes.push(format!(
            "{tag}eigenvalues on the imaginary axis (|Re λ| ≤ {:.1e}): {}",
            eig.tol,
            list.join(", ")
        ));
    }
}

fn push_routh(
    sec: &mut Section,
    k: &dyn Fn(&str) -> String,
    l: &dyn Fn(&str) -> String,
    nl: &NumericLoop,
) {
    let Some(r) = &nl.routh else {
        return;
    };
    match &r.values {
        Some(v) => sec.push(
            &k("routh_first_column"),
            &l("Routh first column (exact, ε → 0⁺)"),
            Value::Vector(v.clone()),
        ),
        None => sec.push(
            &k("routh_first_column_signs"),
            &l("Routh first column signs (exact; values beyond the floating-point range)"),
            Value::Text(signs_text(&r.signs)),
        ),
    };
    sec.push(
        &k("sign_changes"),
        &l("sign changes (roots with Re > 0)"),
        Value::Int(r.changes as i64),
    );
}

fn signs_text(signs: &[i32]) -> String {
    let s: Vec<&str> = signs
        .iter()
        .map(|s| match s {
            1 => "+",
            -1 => "−",
            _ => "0",
        })
        .collect();
    format!("({})", s.join(", "))
}

fn push_conditions_at(
    sec: &mut Section,
    k: &dyn Fn(&str) -> String,
    l: &dyn Fn(&str) -> String,
    tag: &str,
    nl: &NumericLoop,
    stable: bool,
) {
    if nl.conditions.is_empty() {
        return;
    }
    let values: Option<Vec<f64>> = nl.conditions.iter().map(|c| c.0).collect();
    match values {
        Some(v) => sec.push(
            &k("conditions"),
            &l("stability conditions' left-hand sides"),
            Value::Vector(v),
        ),
        None => sec.push(
            &k("conditions_signs"),
            &l("stability conditions' signs (exact; values undefined or beyond the floating-point range)"),
            Value::Text(signs_text(
                &nl.conditions.iter().map(|c| if c.1 { 1 } else { -1 }).collect::<Vec<_>>(),
            )),
        ),
    };
    let each = nl.conditions.iter().all(|c| c.1);
    let hold = each && nl.sufficient;
    sec.push(
        &k("conditions_hold"),
        &l("all conditions hold"),
        Value::Bool(hold),
    );
    if each && !nl.sufficient {
        sec.notes.push(format!(
            "{tag}every listed condition is > 0, but the Routh table has a row of zeros: they are necessary, not sufficient, so conditions_hold = no"
        ));
    }
    if hold != stable {
        sec.notes
            .push("the symbolic conditions and the eigenvalues disagree at this instance".into());
    }
}

/// `simulation`: the RK4 response from rest, converged to q̄ or diverged.
pub(crate) fn simulation(
    cx: &SystemCtx,
    report: &mut Report,
    p: &Problem,
    nl: Option<&NumericLoop>,
    rest: &RestState,
) -> anyhow::Result<()> {
    let Some(simd) = &cx.an.simulate else {
        return Ok(());
    };
    let duration = simd.duration;
    let Some(nl) = nl else {
        return Err(input::simulate_needs_numbers(p, simd));
    };
    let h = step(duration, simd.step, nl).map_err(|m| input::simulate_too_long(p, simd, m))?;
    let run = step_response(nl, rest, cx.inst, duration, h).map_err(analysis_error)?;
    let mut sec = Section::new("simulation", "Step response from rest (RK4)");
    push_response(&mut sec, rest, nl, &run, duration);
    report.sections.push(sec);
    let n = cx.plant.names.len();
    report.series.push(Series {
        id: "step_response".into(),
        title: "Step response of the closed loop (dashed: equilibrium)".into(),
        x_label: "t [s]".into(),
        y_label: "q".into(),
        lines: (0..n)
            .map(|i| Line {
                label: cx.plant.names[i].clone(),
                y: run.resp.x.iter().map(|x| x[i]).collect(),
            })
            .collect(),
        x: run.resp.t,
        bounds: nl.q_bar.clone().unwrap_or_default(),
    });
    Ok(())
}

/// The response's items: q at the end, the equilibrium or drift it is compared with,
/// and `converged` / `diverged`.
fn push_response(
    sec: &mut Section,
    rest: &RestState,
    nl: &NumericLoop,
    run: &StepResponse,
    duration: f64,
) {
    let resp = &run.resp;
    let t_end = *resp.t.last().expect("at least t = 0");
    let label = match resp.diverged {
        None => format!("q(T), T = {duration} s"),
        Some(_) => format!("q(t), t = {t_end:.4} s (the last state before the divergence)"),
    };
    sec.push("final", &label, Value::Vector(run.final_q.clone()));
    match &run.end {
        ResponseEnd::Equilibrium { q_bar, error } => {
            sec.push("equilibrium", "q̄", Value::Vector(q_bar.clone()));
            sec.push("error", "max |q(T) − q̄|", Value::Scalar(*error));
        }
        ResponseEnd::Velocity { qd, drift, error } => {
            sec.push("final_velocity", "q̇(T)", Value::Vector(qd.clone()));
            if let Some(v) = drift {
                sec.push(
                    "drift_velocity",
                    "v̄ (steady drift)",
                    Value::Vector(v.clone()),
                );
            }
            sec.push("velocity_error", "max |q̇(T) − v̄|", Value::Scalar(*error));
        }
    }
    let diverged = resp.diverged.is_some();
    let target = match (rest, &nl.q_bar) {
        (_, Some(_)) => "converged to q̄ (1e-3 relative)",
        (RestState::Open(Rest::Drift { .. }), None) => {
            "converged to the drift q̇ = v̄ (1e-3 relative)"
        }
        _ => "came to rest, q̇ → 0 (1e-3 relative)",
    };
    sec.push("converged", target, Value::Bool(run.converged && !diverged));
    sec.push("diverged", "diverged", Value::Bool(diverged));
    push_divergence(sec, nl, resp, run.h, run.limit);
    sec.notes.push(format!(
        "fixed step h = {:.3e} s, {} samples stored",
        run.h,
        resp.t.len()
    ));
}

/// The time and size of a divergence, and whether the integrator caused it.
fn push_divergence(
    sec: &mut Section,
    nl: &NumericLoop,
    resp: &numeric::Response,
    h: f64,
    limit: f64,
) {
    if let Some((t, norm)) = resp.diverged {
        sec.push("diverged_at", "diverged at t [s]", Value::Scalar(t));
        sec.notes.push(match norm {
            Some(x) => format!("the state reached max |x_i| = {x:.3e} > {limit:.3e} (10⁶ times the rest state) at t = {t:.4} s: the response diverges"),
            None => format!("the state stopped being a finite number at t = {t:.4} s: the response diverges"),
        });
        if nl.verdict.0 == Spectrum::Asymptotic {
            let fastest = nl
                .eigenvalues
                .iter()
                .map(|e| e.0.hypot(e.1))
                .fold(0.0, f64::max);
            sec.notes.push(format!(
                "the loop is asymptotically stable: the divergence is the integrator's (h |λ|max = {:.3}; RK4 needs about ≤ 2.8)",
                h * fastest
            ));
        }
    }
}
