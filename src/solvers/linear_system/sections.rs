//! The symbolic passes of `linear_system`, in the order of the report: equilibrium (or
//! the open-loop rest states), definiteness and Lyapunov, det P(s) and Routh, transfer
//! functions, the feedforward correction and the integral alternative.

use super::compute::analysis::{self, Equilibrium, Rest, RouthResult};
use super::compute::closed_loop::ActuatorLaw;
use super::compute::stages::{self, Corrected, Feedforward, IntegralLoop, RestState, Steady};
use super::report::{
    expr_value, law_text, push_conditions, ratfun_rows, ratfun_value, routh_section, vector,
};
use super::{analysis_error, SystemCtx};
use crate::report::{Report, Section, Value};
use crate::symbolic::expr::Expr;
use crate::symbolic::sign::Sign;
use crate::symbolic::RatFun;

/// `equilibrium`: q̄, det, outputs and errors; without a law and with det K̄ = 0, the
/// continuum of equilibria or the steady drift.
pub(crate) fn equilibrium(cx: &SystemCtx, report: &mut Report) -> anyhow::Result<RestState> {
    let rest = stages::rest_state(cx.plant, cx.laws, cx.lp, cx.asm).map_err(analysis_error)?;
    report.sections.push(match &rest {
        RestState::Open(r) => open_rest_section(cx, r),
        RestState::Unique {
            eq,
            on_target,
            steady,
        } => equilibrium_section(cx, eq, *on_target, steady),
    });
    Ok(rest)
}

/// The unique equilibrium (q̄, 0).
fn equilibrium_section(cx: &SystemCtx, eq: &Equilibrium, on_target: bool, st: &Steady) -> Section {
    let mut sec = Section::new("equilibrium", "Equilibrium (q̄, 0)");
    sec.push("q_bar", "q̄", vector(&eq.q));
    let det_label = if cx.lp.integrators.is_empty() {
        "det K̄"
    } else {
        "det P(0)"
    };
    sec.push("det", det_label, Value::Expr(expr_value(&eq.det)));
    sec.notes.push(match st.det_sign {
        Sign::Positive => "det > 0 under the declared signs: the equilibrium is unique".into(),
        Sign::Negative => {
            "det < 0 under the declared signs: unique, but K̄ is not positive definite".into()
        }
        _ => "unique wherever det ≠ 0".into(),
    });
    if !eq.z.is_empty() {
        sec.push("z_bar", "z̄ (integrator states)", vector(&eq.z));
    }
    if !cx.laws.is_empty() {
        sec.push("outputs", "measured outputs ȳ", vector(&st.outputs));
        sec.push("errors", "steady-state errors r − ȳ", vector(&st.errors));
        sec.push("equals_target", "ȳ = r (on target)", Value::Bool(on_target));
        sec.push("forces", "control forces ū", vector(&st.forces));
    }
    sec
}

/// The open-loop rest states of a system with det K̄ = 0 (no law).
fn open_rest_section(cx: &SystemCtx, rest: &Rest) -> Section {
    let mut sec = Section::new("equilibrium", "Equilibria of the free system (det K̄ = 0)");
    sec.push("det", "det K̄", Value::Expr(expr_value(&Expr::zero())));
    sec.push("unique", "unique equilibrium", Value::Bool(false));
    match rest {
        Rest::Continuum {
            particular,
            directions,
        } => {
            sec.push("q_particular", "q̄_p (one equilibrium)", vector(particular));
            sec.push("directions", "ker K̄ (rows v_i)", ratfun_rows(directions));
            sec.push(
                "conclusion",
                "conclusion",
                Value::Text(format!(
                    "a continuum of equilibria q̄ = q̄_p + Σ c_i v_i ({} free parameter{}): {}",
                    directions.len(),
                    if directions.len() == 1 { "" } else { "s" },
                    continuum_text(particular, directions)
                )),
            );
        }
        Rest::Drift {
            velocity, offset, ..
        } => {
            sec.push(
                "velocity",
                "steady velocity v̄ (q = q₀ + v̄ t)",
                vector(velocity),
            );
            sec.push("offset", "q₀ (one choice)", vector(offset));
            let names: Vec<&str> = cx.plant.springs.iter().map(|s| s.name.as_str()).collect();
            sec.push(
                "deflections",
                &format!("spring deflections x_a − x_b ({})", names.join(", ")),
                vector(&deflections(cx, offset)),
            );
            sec.push("conclusion", "conclusion", Value::Text(
                "no equilibrium: the constant forces drive a steady drift at v̄, K̄ v̄ = 0, D̄ v̄ + K̄ q₀ = b, with constant spring deflections".into(),
            ));
        }
        Rest::Accelerates { .. } => {
            sec.push("conclusion", "conclusion", Value::Text(
                "no equilibrium and no steady drift: the constant forces accelerate the system along ker K̄ (no damping balances them)".into(),
            ));
        }
    }
    sec.notes.push(
        "generic in the symbols: a pivot is any entry not identically zero; no control law, so the stability below is that of the free system".into(),
    );
    sec
}

/// `q1 = q2 = q3` style text of q̄_p + span(v_i) when q̄_p = 0 and one direction is
/// (1, …, 1); the vectors otherwise.
fn continuum_text(particular: &[RatFun], directions: &[Vec<RatFun>]) -> String {
    let one = RatFun::from(Expr::one());
    if particular.iter().all(RatFun::is_zero)
        && directions.len() == 1
        && directions[0].iter().all(|x| x.equals(&one))
    {
        let n = particular.len();
        let names: Vec<String> = (1..=n).map(|i| format!("q{i}")).collect();
        return format!("{} (any common value)", names.join(" = "));
    }
    let vec_text = |v: &[RatFun]| {
        let t: Vec<String> = v.iter().map(|x| ratfun_value(x).text).collect();
        format!("({})", t.join(", "))
    };
    let mut s = vec_text(particular);
    for (i, v) in directions.iter().enumerate() {
        s.push_str(&format!(" + c{} {}", i + 1, vec_text(v)));
    }
    s
}

/// x_a − x_b of every spring at q₀ (x_a for a spring to the ground).
fn deflections(cx: &SystemCtx, q0: &[RatFun]) -> Vec<RatFun> {
    cx.plant
        .springs
        .iter()
        .map(|s| match s.b {
            Some(b) => &q0[s.a] - &q0[b],
            None => q0[s.a].clone(),
        })
        .collect()
}

/// What the energy argument decided.
pub(crate) struct EnergyVerdict {
    pub decides: bool,
    pub verdict: String,
}

/// `definiteness` and `lyapunov` (loops without integrators).
pub(crate) fn energy(cx: &SystemCtx, report: &mut Report) -> EnergyVerdict {
    let mut out = EnergyVerdict {
        decides: false,
        verdict: String::new(),
    };
    let Some(en) = stages::energy(cx.plant, cx.laws, cx.lp, cx.asm) else {
        return out;
    };
    let mut sec = Section::new("definiteness", "Definiteness (Sylvester, declared signs)");
    let labels = [("M_bar", "M̄"), ("D_bar", "D̄"), ("K_bar", "K̄")];
    for ((key, label), m) in labels.iter().zip(&en.matrices) {
        if let Some(e) = &m.skipped {
            sec.notes.push(format!("{label}: {e}; read as undecided"));
        }
        let note = if m.symmetric {
            ""
        } else {
            " (of the symmetric part; the matrix is not symmetric)"
        };
        let text = format!("{}{note}", m.definiteness.text());
        sec.push(key, label, Value::Text(text));
    }
    report.sections.push(sec);
    if let Some(ly) = &en.lyapunov {
        out.decides = en.decides;
        report
            .sections
            .push(lyapunov_section(ly, en.decides, en.semi));
    }
    if out.decides {
        out.verdict = "globally asymptotically stable (Lyapunov/LaSalle)".into();
    }
    out
}

fn lyapunov_section(ly: &analysis::Lyapunov, decides: bool, semi: bool) -> Section {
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
    let conclusion = if decides {
        "M̄ > 0, K̄ > 0: V − V(q̄, 0) = ½ q̇ᵀM̄q̇ + ½ (q − q̄)ᵀK̄(q − q̄) is positive definite; V̇ = −q̇ᵀD̄q̇ ≤ 0 with D̄ > 0 vanishes only at q̇ = 0, where M̄ q̈ = K̄ (q̄ − q) ≠ 0 unless q = q̄; by LaSalle the equilibrium (q̄, 0) is globally asymptotically (exponentially, the system being linear) stable"
    } else if semi {
        "V > 0 and V̇ ≤ 0: stable; D̄ is only semidefinite, so LaSalle needs the invariant set in {D̄ q̇ = 0}: see the Routh analysis"
    } else {
        "the energy argument does not decide under the declared signs: see the Routh analysis"
    };
    sec.push("conclusion", "conclusion", Value::Text(conclusion.into()));
    sec
}

/// det P(s) and, when asked or needed, its Routh analysis.
pub(crate) struct RouthPass {
    pub coeffs: Vec<Expr>,
    pub result: Option<RouthResult>,
}

/// `characteristic`, `routh` and `stability`.
pub(crate) fn routh(
    cx: &SystemCtx,
    report: &mut Report,
    energy: EnergyVerdict,
) -> anyhow::Result<RouthPass> {
    let wanted = cx.an.routh.unwrap_or(!energy.decides);
    let ch = stages::characteristic(cx.lp, cx.asm, wanted).map_err(analysis_error)?;
    let mut sec = Section::new("characteristic", "Characteristic polynomial det P(s)");
    sec.push(
        "polynomial",
        "det P(s)",
        Value::Expr(expr_value(&ch.polynomial)),
    );
    sec.push("degree", "degree", Value::Int(ch.coeffs.len() as i64 - 1));
    report.sections.push(sec);
    let mut verdict = energy.verdict;
    let mut result = None;
    match ch.routh {
        Some(Ok(r)) => {
            if verdict.is_empty() {
                verdict = r.stability.text().to_string();
            }
            report
                .sections
                .push(routh_section("routh", "Routh criterion", &r));
            result = Some(r);
        }
        Some(Err(e)) => report
            .notes
            .push(format!("symbolic Routh table skipped: {e}")),
        None => {}
    }
    if !verdict.is_empty() {
        let mut sec = Section::new("stability", "Stability");
        let label = if cx.laws.is_empty() {
            "free system (no control law)"
        } else {
            "closed loop"
        };
        sec.push("verdict", label, Value::Text(verdict));
        report.sections.push(sec);
    }
    Ok(RouthPass {
        coeffs: ch.coeffs,
        result,
    })
}

/// `transfer`: the single loop's P, C, W, W_e and final-value errors, or without a
/// law P(s) from a force on `[analysis] input` to each sensor.
pub(crate) fn transfer(cx: &SystemCtx, report: &mut Report) -> anyhow::Result<()> {
    let laws = cx.laws;
    if laws.is_empty() {
        return open_transfer(cx, report);
    }
    if laws.len() > 1 || !cx.an.transfer.unwrap_or(true) {
        if laws.len() > 1 && cx.an.transfer == Some(true) {
            report
                .notes
                .push("transfer functions are computed for single-loop systems only".into());
        }
        return Ok(());
    }
    match stages::single_loop(cx.plant, &laws[0], cx.lp) {
        Ok(t) => report.sections.push(transfer_section(cx, &laws[0], &t)),
        Err(e) => report
            .notes
            .push(format!("transfer functions skipped: {e}")),
    }
    Ok(())
}

fn transfer_section(cx: &SystemCtx, law: &ActuatorLaw, t: &analysis::Transfer) -> Section {
    let mut sec = Section::new("transfer", "Transfer functions");
    let y = &cx.plant.sensors[law.sensor].name;
    let e = |r: &RatFun| Value::Expr(ratfun_value(r));
    sec.push("P", &format!("P(s) = {y}(s)/{}(s)", law.name), e(&t.plant));
    sec.push("C", "C(s)", e(&t.controller));
    sec.push("W", &format!("W(s) = {y}(s)/r(s)"), e(&t.closed));
    sec.push("W_e", "W_e(s) = e(s)/r(s) = 1 − W(s)", e(&t.error));
    match &t.step_error {
        Some(x) => sec.push("step_error", "e_∞ for a unit step (W_e(0))", e(x)),
        None => sec.push(
            "step_error",
            "e_∞ for a unit step",
            Value::Text("undefined (pole at s = 0)".into()),
        ),
    };
    match &t.ramp_error {
        Some(x) => sec.push("ramp_error", "e_∞ for a unit ramp (lim W_e(s)/s)", e(x)),
        None => sec.push(
            "ramp_error",
            "e_∞ for a unit ramp",
            Value::Text("unbounded (the error grows without limit)".into()),
        ),
    };
    sec.notes
        .push("final-value theorem: valid when the closed loop is asymptotically stable".into());
    sec
}

/// P(s) = y(s)/u(s) of the free system for a force u on the body `[analysis] input`.
fn open_transfer(cx: &SystemCtx, report: &mut Report) -> anyhow::Result<()> {
    let plant = cx.plant;
    let Some(a) = cx.an.input else {
        if !plant.sensors.is_empty() && cx.an.transfer != Some(false) {
            report.notes.push(
                "no control law: give [analysis] input = \"<body>\" (where a force u acts) for the transfer functions y(s)/u(s)".into(),
            );
        }
        return Ok(());
    };
    let tfs = stages::open_transfer(plant, a).map_err(analysis_error)?;
    let mut sec = Section::new("transfer", "Transfer functions of the free system");
    let sensors = &plant.sensors;
    for (sn, tf) in sensors.iter().zip(&tfs) {
        let key = if sensors.len() == 1 {
            "P".to_string()
        } else {
            format!("P_{}", sn.name)
        };
        let label = format!("P(s) = {}(s)/u(s), u on {}", sn.name, plant.names[a]);
        sec.push(&key, &label, Value::Expr(ratfun_value(tf)));
    }
    if sensors.is_empty() {
        sec.notes
            .push("no sensor: declare [system] sensors for the outputs y".into());
    }
    report.sections.push(sec);
    Ok(())
}

/// `feedforward`: the constant u_ffw that puts every output on its reference, and the
/// corrected loop (for the numeric instance).
pub(crate) fn feedforward(
    cx: &SystemCtx,
    report: &mut Report,
    rest: &RestState,
) -> anyhow::Result<Option<Box<Corrected>>> {
    let (plant, laws, lp) = (cx.plant, cx.laws, cx.lp);
    let on_target = matches!(
        rest,
        RestState::Unique {
            on_target: true,
            ..
        }
    );
    let wanted = !on_target && lp.integrators.is_empty() && !laws.is_empty();
    if !wanted || !cx.an.feedforward.unwrap_or(true) {
        return Ok(None);
    }
    let mut sec = Section::new(
        "feedforward",
        "Feedforward correction: equilibrium on the target",
    );
    match stages::feedforward(plant, laws, lp).map_err(analysis_error)? {
        Feedforward::Skipped(e) => {
            report.notes.push(format!("feedforward skipped: {e}"));
            Ok(None)
        }
        Feedforward::Singular => {
            sec.notes.push(
                "no constant feedforward places every output on its reference (singular conditions)"
                    .into(),
            );
            report.sections.push(sec);
            Ok(None)
        }
        Feedforward::Found(c) => {
            push_corrected(cx, &mut sec, &c);
            report.sections.push(sec);
            Ok(Some(c))
        }
    }
}

/// The laws with u_ffw added, their recomputed equilibrium and energy, into `sec`.
fn push_corrected(cx: &SystemCtx, sec: &mut Section, c: &Corrected) {
    sec.push("F_ffw", "u_ffw", vector(&c.u));
    for l in &c.laws {
        sec.notes.push(law_text(cx.plant, l));
    }
    sec.push(
        "q_bar",
        "q̄ with the feedforward (recomputed)",
        vector(&c.q_bar),
    );
    sec.push("equals_target", "ȳ = r", Value::Bool(c.hit));
    if let Some(ly) = &c.lyapunov {
        sec.push("V", "V′ = V − qᵀ u_ffw", Value::Expr(ratfun_value(&ly.v)));
        sec.push("V_dot", "V̇′", Value::Expr(ratfun_value(&ly.v_dot)));
        let ok = ly.verified && ly.gradient_ok;
        sec.push("verified", "V̇′ = −q̇ᵀ D̄ q̇ (exact)", Value::Bool(ok));
    }
    sec.notes.push("the feedforward depends on the model (spring stiffnesses, forces); integral action removes the error without it".into());
}

/// `integral` and `integral_routh`: the laws with `[analysis] integral_gains`.
pub(crate) fn integral(
    cx: &SystemCtx,
    report: &mut Report,
) -> anyhow::Result<Option<IntegralLoop>> {
    let Some(gains) = &cx.an.integral_gains else {
        return Ok(None);
    };
    let plant = cx.plant;
    let it = stages::integral(plant, cx.laws, gains, cx.asm).map_err(analysis_error)?;
    let mut sec = Section::new("integral", "Integral action (alternative)");
    for l in &it.laws {
        sec.notes.push(law_text(plant, l));
    }
    let Some(il) = it.found else {
        sec.notes
            .push("the integral loop has no unique equilibrium".into());
        report.sections.push(sec);
        return Ok(None);
    };
    sec.push("q_bar", "q̄", vector(&il.q_bar));
    sec.push("equals_target", "ȳ = r", Value::Bool(il.hit));
    let poly = Value::Expr(expr_value(&il.polynomial));
    sec.push("polynomial", "det P(s)", poly);
    match &il.routh {
        Ok(r) => {
            push_conditions(&mut sec, r);
            let mut rs = routh_section("integral_routh", "Routh criterion, integral action", r);
            rs.items.retain(|i| i.key == "first_column");
            rs.notes
                .retain(|n| !n.starts_with("a row of zeros: the conditions"));
            report.sections.push(sec);
            sec = rs;
        }
        Err(e) => sec.notes.push(format!("symbolic Routh table skipped: {e}")),
    }
    report.sections.push(sec);
    Ok(Some(il))
}
