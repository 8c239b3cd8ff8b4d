//! `solver = "linear_system"`: a linear mechanical system (masses or inertias, springs,
//! dampers, constant forces, sensors) under per-actuator P/PD/PI/PID laws with
//! feedforward, or without any law (the model-only question), analysed exactly in the
//! file's symbols:
//! - the closed loop M̄ q̈ + D̄ q̇ + K̄ q = b (with integral action, the augmented
//!   state (q, z), ż = r − y) and its unique equilibrium, solved by Cramer's rule; with
//!   no law and det K̄ = 0, the continuum of equilibria or the steady drift;
//! - Sylvester definiteness of M̄, D̄, K̄ under the declared signs, the energy Lyapunov
//!   function V with V̇ = −q̇ᵀD̄q̇ verified symbolically, and the LaSalle conclusion;
//! - the characteristic polynomial det P(s), its Routh table (special cases included)
//!   and the stability conditions, each simplified under the declared signs and the
//!   conditions before it;
//! - for a single loop: P(s), C(s), W(s), W_e(s), step and ramp errors (final value);
//!   without a law, P(s) from a force on `[analysis] input`;
//! - the constant feedforward that puts the equilibrium on the target, re-checked, and
//!   the integral alternative with its conditions;
//! - at a numeric instance: eigenvalues, exact Routh sign changes, a verdict that tells
//!   asymptotic, marginal (simple eigenvalues on the imaginary axis) and unstable apart,
//!   and an RK4 step response that must converge to the computed equilibrium (`--plot`)
//!   or ends as diverged.
//!
//! Every symbolic stage that can grow runs under a budget
//! ([`crate::symbolic::linalg::StageBudget`]): the essential ones (declared values,
//! equilibrium, det P(s)) end in exit 2 naming the stage, the optional ones (Routh,
//! definiteness, transfer functions, feedforward) are skipped with a note. Nothing
//! non-finite reaches the report: an instance beyond the floating-point range is exit 2.
//!
//! See: Robotics 2, 13 Feb 2023, Ex. 3; 4 Feb 2021, Ex. 4; 28 Oct 2016, Ex. 2.

pub mod compute;
pub mod input;
mod instance;
pub mod nonlinear;
mod report;
mod sections;

use crate::error::unsolvable;
use crate::problem::Problem;
use crate::report::{Report, Value};
use crate::symbolic::sign::{number_sign, Assumptions, Sign};
use crate::symbolic::{Number, SymbolicError};
use compute::closed_loop::{ActuatorLaw, Instance, Loop, MechanicalSystem};
use compute::stages::LinearSystemError;
use input::Analysis;

/// What every pass reads: the model, the laws, the analysis options and the closed loop.
pub(crate) struct SystemCtx<'a> {
    pub asm: &'a Assumptions,
    pub free: &'a [String],
    pub plant: &'a MechanicalSystem,
    pub laws: &'a [ActuatorLaw],
    pub an: &'a Analysis,
    pub inst: &'a Instance,
    pub lp: &'a Loop,
}

/// The solver entry point.
pub fn solve(p: &Problem) -> anyhow::Result<Report> {
    let inp = input::read(p)?;
    let lp = compute::closed_loop::close(&inp.plant, &inp.laws);
    let cx = SystemCtx {
        asm: &inp.assumptions,
        free: &inp.free,
        plant: &inp.plant,
        laws: &inp.laws,
        an: &inp.analysis,
        inst: &inp.inst,
        lp: &lp,
    };
    let mut report = Report::default();
    report.sections.push(report::model_section(cx.plant));
    report
        .sections
        .push(report::control_section(cx.plant, cx.laws));
    report
        .sections
        .push(report::closed_loop_section(cx.plant, &lp));
    let rest = sections::equilibrium(&cx, &mut report)?;
    let energy = sections::energy(&cx, &mut report);
    let routh = sections::routh(&cx, &mut report, energy)?;
    sections::transfer(&cx, &mut report)?;
    let ffw = sections::feedforward(&cx, &mut report, &rest)?;
    let integral = sections::integral(&cx, &mut report)?;
    let nl = instance::section(
        &cx,
        &mut report,
        &rest,
        &routh,
        ffw.as_deref(),
        integral.as_ref(),
    )?;
    instance::simulation(&cx, &mut report, p, nl.as_ref(), &rest)?;
    if !inp.nonlinear.is_empty() {
        let found = nonlinear::equilibria(
            p,
            (&inp.plant, &inp.laws),
            &inp.nonlinear,
            &inp.inst,
            &inp.search,
        )
        .map_err(|e| unsolvable(format!("the nonlinear equilibria: {e}"), None))?;
        report
            .sections
            .push(nonlinear::section(found.as_deref(), &inp.search));
    }
    report.symbols = inp.free.clone();
    report.notes.push(
        "exact symbolic results: q_i, q̇_i are the coordinates in the order of [system] bodies; symbols declared positive = true decide signs".into(),
    );
    all_finite(&report)?;
    Ok(report)
}

/// A budget exceeded in an essential stage: exit 2, the stage named, numbers suggested.
pub(crate) fn stage_error(e: SymbolicError) -> anyhow::Error {
    unsolvable(
        e.message,
        Some(
            "give some symbols numbers ([symbols] x = { value = ... }): the stage then works with fewer free symbols"
                .into(),
        ),
    )
}

/// An instance whose numbers leave the floating-point range: exit 2 with the entry.
pub(crate) fn instance_error(message: String) -> anyhow::Error {
    unsolvable(
        message,
        Some("rescale the units, or give the instance values of a realistic size".into()),
    )
}

/// A number for a message: its value, or its size when beyond the f64 range.
pub(crate) fn number_text(x: &Number) -> String {
    let v = x.to_f64();
    if v.is_finite() {
        format!("{v}")
    } else if number_sign(x) == Sign::Negative {
        "a number below −1.8e308".into()
    } else {
        "a number above 1.8e308".into()
    }
}

/// The last guard: no item or series of the report holds a non-finite number.
fn all_finite(report: &Report) -> anyhow::Result<()> {
    for s in &report.sections {
        for i in &s.items {
            let numeric = matches!(
                i.value,
                Value::Scalar(_) | Value::Vector(_) | Value::Matrix(_)
            );
            if numeric && i.value.numbers().iter().any(|x| !x.is_finite()) {
                return Err(instance_error(format!(
                    "`{}.{}` is not a finite number at the instance (overflow or an undefined value)",
                    s.id, i.key
                )));
            }
        }
    }
    for s in &report.series {
        let finite =
            s.x.iter()
                .chain(s.lines.iter().flat_map(|l| &l.y))
                .chain(&s.bounds);
        if finite.copied().any(|x| !x.is_finite()) {
            return Err(instance_error(format!(
                "the series `{}` holds a value that is not a finite number (overflow)",
                s.id
            )));
        }
    }
    Ok(())
}

/// A failed analysis as exit 2, with what to change.
pub(crate) fn analysis_error(e: LinearSystemError) -> anyhow::Error {
    match e {
        LinearSystemError::Stage(e) => stage_error(e),
        LinearSystemError::SingularEquilibrium { integral } => singular_equilibrium(integral),
        LinearSystemError::Instance(m) => instance_error(m),
    }
}

fn singular_equilibrium(integral: bool) -> anyhow::Error {
    let what = if integral {
        "P(0) = [K̄ −B K_I; C 0]"
    } else {
        "K̄"
    };
    unsolvable(
        format!("det {what} = 0: the closed loop has no unique equilibrium"),
        Some(
            "tie every body to the ground through a spring or a proportional law (a free mass or a \
             chain without stiffness to ground has a continuum of equilibria), or measure distinct outputs; \
             without [[control]] the open-loop equilibria are reported"
                .into(),
        ),
    )
}
