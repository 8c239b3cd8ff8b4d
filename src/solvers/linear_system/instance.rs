//! The numeric passes of `linear_system`: the `instance` section (eigenvalues and their
//! verdict with a tolerance, the exact Routh count, the values of the symbolic
//! conditions) and the `simulation` section (RK4 step response, converged or diverged).

use super::compute::analysis::{self, Rest};
use super::compute::closed_loop::{subst_ratfun, Instance, Loop};
use super::compute::numeric::{self, EigenVerdict, ExactRouth, Spectrum, StateSpace};
use super::compute::stages::{Corrected, IntegralLoop, RestState};
use super::input::{self, Simulate};
use super::sections::RouthPass;
use super::{instance_error, Ctx};
use crate::problem::Problem;
use crate::report::{Line, Report, Section, Series, Value};
use crate::symbolic::expr::Expr;
use crate::symbolic::sign::{number_sign, Inequality, Sign};
use crate::symbolic::RatFun;

/// Most fixed RK4 steps a step-response check may take.
const MAX_SIMULATION_STEPS: f64 = 2e6;

/// Most RK4 work, steps × (state dimension)², a step response may take (a few
/// seconds).
const MAX_SIMULATION_WORK: f64 = 2e8;

/// A state past this multiple of the equilibrium's size ends the response as diverged.
const DIVERGED: f64 = 1e6;

/// What the numbers say about one loop at the instance.
pub(crate) struct NumericLoop {
    /// q̄ (None: the free system has no unique equilibrium).
    pub q_bar: Option<Vec<f64>>,
    pub eigenvalues: Vec<(f64, f64)>,
    pub eig: EigenVerdict,
    pub routh: Option<ExactRouth>,
    /// The verdict and what decided it.
    pub verdict: (Spectrum, &'static str),
    /// Each condition's value (None beyond the floating-point range) and exact truth.
    pub conditions: Vec<(Option<f64>, bool)>,
    /// The symbolic Routh table had no zero row (its conditions are sufficient).
    pub sufficient: bool,
    pub ss: StateSpace,
}

/// The symbolic results a numeric loop is checked against.
struct Symbolic<'a> {
    coeffs: &'a [Expr],
    q_bar: Option<&'a [RatFun]>,
    conditions: &'a [Inequality],
    sufficient: bool,
}

fn numeric_loop(lp: &Loop, sy: &Symbolic, inst: &Instance) -> anyhow::Result<Option<NumericLoop>> {
    let Some(ss) = numeric::state_space(lp, inst).map_err(instance_error)? else {
        return Ok(None);
    };
    let mut q_bar = None;
    if let Some(q) = sy.q_bar {
        let mut v = Vec::new();
        for (i, r) in q.iter().enumerate() {
            match numeric::ratio(r, inst, &format!("q̄[{}]", i + 1)).map_err(instance_error)? {
                Some(x) => v.push(x),
                None => return Ok(None),
            }
        }
        q_bar = Some(v);
    }
    let conditions = sy
        .conditions
        .iter()
        .map(|c| condition_at(&c.lhs(), inst))
        .collect();
    let eigenvalues = numeric::eigenvalues(&ss).map_err(instance_error)?;
    let eig = numeric::classify(&ss, &eigenvalues);
    let routh = numeric::exact_routh(sy.coeffs, inst);
    let verdict = numeric::decide(&eig, routh.as_ref());
    Ok(Some(NumericLoop {
        q_bar,
        eigenvalues,
        eig,
        routh,
        verdict,
        conditions,
        sufficient: sy.sufficient,
        ss,
    }))
}

/// A condition's left-hand side at the instance: its value when finite, and whether it
/// is > 0 (exactly; false where it is undefined).
fn condition_at(lhs: &RatFun, inst: &Instance) -> (Option<f64>, bool) {
    let Some(r) = subst_ratfun(lhs, inst) else {
        return (None, false);
    };
    let (Some(n), Some(d)) = (r.num.as_constant(), r.den.as_constant()) else {
        return (None, false);
    };
    let v = n.to_f64() / d.to_f64();
    let positive = number_sign(&n).times(number_sign(&d)) == Sign::Positive;
    (v.is_finite().then_some(v), positive)
}

/// `instance`: the numeric loop, the feedforward and integral variants.
pub(crate) fn section(
    cx: &Ctx,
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
    let Some(nl) = numeric_loop(cx.lp, &sy, inst)? else {
        if free_used {
            report.notes.push(format!(
                "no numeric instance: give [analysis] instance = {{ {} }} for eigenvalues, Routh signs and simulation",
                cx.free.iter().map(|s| format!("{s} = ...")).collect::<Vec<_>>().join(", ")
            ));
        }
        return Ok(None);
    };
    let mut sec = Section::new("instance", "Numeric instance");
    if free_used {
        let values: Vec<String> = inst
            .iter()
            .map(|(v, x)| format!("{} = {}", v.name(), x))
            .collect();
        sec.push("values", "values", Value::Text(values.join(", ")));
    }
    push_numeric(&mut sec, "", &nl);
    push_variants(&mut sec, inst, ffw, integral)?;
    report.sections.push(sec);
    Ok(Some(nl))
}

/// The feedforward's q̄ and the integral loop's numbers at the instance.
fn push_variants(
    sec: &mut Section,
    inst: &Instance,
    ffw: Option<&Corrected>,
    integral: Option<&IntegralLoop>,
) -> anyhow::Result<()> {
    if let Some(c) = ffw {
        let (lp2, q2) = (&c.lp, &c.q_bar);
        if let Ok((_, c2)) = analysis::characteristic(lp2) {
            let sy2 = Symbolic {
                coeffs: &c2,
                q_bar: Some(q2),
                conditions: &[],
                sufficient: true,
            };
            if let Some(n2) = numeric_loop(lp2, &sy2, inst)? {
                let q = n2.q_bar.unwrap_or_default();
                sec.push(
                    "feedforward_q_bar",
                    "q̄ with the feedforward",
                    Value::Vector(q),
                );
            }
        }
    }
    if let Some(il) = integral {
        let sy3 = Symbolic {
            coeffs: &il.coeffs,
            q_bar: Some(&il.q_bar),
            conditions: &il.conditions,
            sufficient: il.sufficient,
        };
        if let Some(n3) = numeric_loop(&il.lp, &sy3, inst)? {
            push_numeric(sec, "integral_", &n3);
        }
    }
    Ok(())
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
    cx: &Ctx,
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
    let h = step(simd, nl).map_err(|m| input::simulate_too_long(p, simd, m))?;
    let limit = match numeric::rest_state(&nl.ss) {
        Some(x) if rest.unique().is_some() => DIVERGED * x.amax().max(f64::MIN_POSITIVE),
        _ => 1e150,
    };
    let resp = numeric::simulate(&nl.ss, duration, h, limit);
    let mut sec = Section::new("simulation", "Step response from rest (RK4)");
    let run = Run { duration, h, limit };
    push_response(&mut sec, cx, rest, nl, &resp, &run)?;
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
                y: resp.x.iter().map(|x| x[i]).collect(),
            })
            .collect(),
        x: resp.t,
        bounds: nl.q_bar.clone().unwrap_or_default(),
    });
    Ok(())
}

/// The RK4 step: given, or min(T/2000, 0.05/|λ|max); refused beyond the work limits
/// (the message).
fn step(simd: &Simulate, nl: &NumericLoop) -> Result<f64, String> {
    let duration = simd.duration;
    let fastest = nl
        .eigenvalues
        .iter()
        .map(|e| e.0.hypot(e.1))
        .fold(1e-9, f64::max);
    let h = simd
        .step
        .unwrap_or_else(|| (duration / 2000.0).min(0.05 / fastest));
    let steps = duration / h;
    let size = nl.ss.a.nrows() as f64;
    if !steps.is_finite()
        || steps > MAX_SIMULATION_STEPS
        || steps * size * size > MAX_SIMULATION_WORK
    {
        let limit = MAX_SIMULATION_STEPS.min(MAX_SIMULATION_WORK / (size * size));
        return Err(format!(
            "{duration:.3e} s at a step of {h:.3e} s is more than the limit of {limit:.3e} RK4 steps for a state of dimension {size} (the fastest mode has |λ| = {fastest:.3e} 1/s)"
        ));
    }
    Ok(h)
}

/// The integration's settings: T [s], h [s], the divergence threshold on |x|∞.
struct Run {
    duration: f64,
    h: f64,
    limit: f64,
}

/// The response's items: q at the end, the equilibrium or drift it is compared with,
/// and `converged` / `diverged`.
fn push_response(
    sec: &mut Section,
    cx: &Ctx,
    rest: &RestState,
    nl: &NumericLoop,
    resp: &numeric::Response,
    run: &Run,
) -> anyhow::Result<()> {
    let Run { duration, h, limit } = *run;
    let n = cx.plant.names.len();
    let last = resp.x.last().expect("at least the initial state");
    let t_end = *resp.t.last().expect("at least t = 0");
    let final_q: Vec<f64> = (0..n).map(|i| last[i]).collect();
    let label = match resp.diverged {
        None => format!("q(T), T = {duration} s"),
        Some(_) => format!("q(t), t = {t_end:.4} s (the last state before the divergence)"),
    };
    sec.push("final", &label, Value::Vector(final_q.clone()));
    let converged = match &nl.q_bar {
        Some(q_bar) => {
            let scale = q_bar.iter().fold(1.0f64, |m, x| m.max(x.abs()));
            let err = final_q
                .iter()
                .zip(q_bar)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            sec.push("equilibrium", "q̄", Value::Vector(q_bar.clone()));
            sec.push("error", "max |q(T) − q̄|", Value::Scalar(err));
            err <= 1e-3 * scale
        }
        None => open_response(sec, cx, rest, last)?,
    };
    let diverged = resp.diverged.is_some();
    let target = match (rest, &nl.q_bar) {
        (_, Some(_)) => "converged to q̄ (1e-3 relative)",
        (RestState::Open(Rest::Drift { .. }), None) => {
            "converged to the drift q̇ = v̄ (1e-3 relative)"
        }
        _ => "came to rest, q̇ → 0 (1e-3 relative)",
    };
    sec.push("converged", target, Value::Bool(converged && !diverged));
    sec.push("diverged", "diverged", Value::Bool(diverged));
    push_divergence(sec, nl, resp, h, limit);
    sec.notes.push(format!(
        "fixed step h = {h:.3e} s, {} samples stored",
        resp.t.len()
    ));
    Ok(())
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

/// The free system with no unique equilibrium: q̇ at the end against the steady drift
/// (or rest for a continuum of equilibria).
fn open_response(
    sec: &mut Section,
    cx: &Ctx,
    rest: &RestState,
    last: &nalgebra::DVector<f64>,
) -> anyhow::Result<bool> {
    let n = cx.plant.names.len();
    let qd: Vec<f64> = (0..n).map(|i| last[n + i]).collect();
    sec.push("final_velocity", "q̇(T)", Value::Vector(qd.clone()));
    let target = match rest {
        RestState::Open(Rest::Drift { velocity, .. }) => {
            let mut v = Vec::new();
            for (i, r) in velocity.iter().enumerate() {
                let what = format!("v̄[{}]", i + 1);
                let x = numeric::ratio(r, cx.inst, &what).map_err(instance_error)?;
                v.push(x.unwrap_or(0.0));
            }
            sec.push(
                "drift_velocity",
                "v̄ (steady drift)",
                Value::Vector(v.clone()),
            );
            v
        }
        _ => vec![0.0; n],
    };
    let scale = target.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    let err = qd
        .iter()
        .zip(&target)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    sec.push("velocity_error", "max |q̇(T) − v̄|", Value::Scalar(err));
    Ok(err <= 1e-3 * scale)
}
