//! The report pass of `solver = "residual"`: the section `residual` (the model terms of
//! the residuals, their laws and the filters they realize) and one section per contact
//! or fault (τ_ext, detection, isolation, the closed-form and simulated time response).

use nalgebra::DMatrix;

use super::compute::{CaseOut, Component, ResidualOutcome};
use super::input::{ResidualCase, ResidualInput, ResidualKind, Source};
use crate::algorithms::residual::Simulated;
use crate::define::{DefValue, Evaluation};
use crate::report::{Expression, Line, Report, Section, Series, Value};

const E_STEP: f64 = 0.632_120_558_828_557_7; // 1 − e^{−1}

fn numbers(m: &DMatrix<f64>) -> Value {
    match m.shape() {
        (1, 1) => Value::Scalar(m[(0, 0)]),
        (_, 1) => Value::Vector(m.iter().copied().collect()),
        _ => Value::from(m),
    }
}

/// An evaluation as a value: exact (a scalar, a column or rows), else its numbers.
fn value(e: &Evaluation) -> Value {
    let x = match &e.value {
        DefValue::Numeric(m)
        | DefValue::Exact {
            at_state: Some(m), ..
        } => return numbers(m),
        DefValue::Exact { value, .. } => value,
    };
    match (x.rows, x.cols) {
        (1, 1) => Value::Expr(Expression::of_ratfun(&x.entries[0])),
        (_, 1) => Value::ExprVector(x.entries.iter().map(Expression::of_ratfun).collect()),
        _ => Value::ExprMatrix(
            x.to_rows()
                .iter()
                .map(|r| r.iter().map(Expression::of_ratfun).collect())
                .collect(),
        ),
    }
}

/// The text of entry i (course notation), for the laws written out per component.
fn entry_text(e: &Evaluation, i: usize) -> Option<String> {
    let x = e.exact()?;
    let r = &x.entries[i];
    (!r.is_zero()).then(|| Expression::of_ratfun(r).text)
}

/// A value's text without the parentheses added for [define]; numbers shortest.
fn plain(text: &str) -> String {
    match text.parse::<f64>() {
        Ok(x) => crate::symbolic::grammar::short(x),
        Err(_) => text
            .strip_prefix('(')
            .and_then(|s| s.strip_suffix(')'))
            .unwrap_or(text)
            .to_string(),
    }
}

/// The report.
pub fn build(input: &ResidualInput, out: &ResidualOutcome) -> Report {
    let mut sections = vec![residual_section(input, out)];
    let mut series = Vec::new();
    for (case, c) in input.cases.iter().zip(&out.cases) {
        sections.push(case_section(input, case, c));
        if let Some(s) = &c.sim {
            series.push(response_series(input, case, c, s));
        }
    }
    for (e, est) in input.estimates.iter().zip(&out.estimates) {
        sections.push(estimate_section(input, e, est));
    }
    Report {
        sections,
        series,
        ..Default::default()
    }
}

fn gains_text(input: &ResidualInput) -> String {
    let ks: Vec<String> = input.gain.iter().map(|k| plain(&k.text)).collect();
    format!("K_I = diag({})", ks.join(", "))
}

fn residual_section(input: &ResidualInput, out: &ResidualOutcome) -> Section {
    let mut s = Section::new("residual", "Residual design");
    let kinds: Vec<&str> = input
        .kinds
        .iter()
        .map(|k| {
            ResidualKind::ALL
                .iter()
                .find(|(_, x)| x == k)
                .map_or("", |(n, _)| *n)
        })
        .collect();
    s.push("kind", "residual", Value::Text(kinds.join(", ")));
    s.push("gain", "gain", Value::Text(gains_text(input)));
    s.push("p", "p = M(q) q̇", value(&out.p));
    s.push("ST_qdot", "Sᵀ(q, q̇) q̇", value(&out.st_qdot));
    s.push("g", "g(q)", value(&out.g));
    s.push("beta", "β = g − Sᵀq̇", value(&out.beta));
    s.push(
        "law",
        "momentum residual",
        Value::Text("r = K_I (p(t) − ∫ (τ + Sᵀq̇ − g + r) ds − p(0)), p = M q̇".into()),
    );
    s.push(
        "filter",
        "its dynamics",
        Value::Text("ṙ = K_I (τ_ext − r): r_i → τ_ext,i with time constant 1/k_i".into()),
    );
    if out.p.is_exact() {
        for i in 0..input.n {
            let key = format!("law{}", i + 1);
            s.push(
                &key,
                &format!("component {}", i + 1),
                Value::Text(component_law(input, out, i)),
            );
        }
    }
    if let Some(e) = &out.energy {
        s.push("E", "E = T + U", value(e));
        let k = plain(&input.energy_gain.text);
        let law = format!(
            "r_E = k_E (E(t) − ∫ (q̇ᵀτ + r_E) ds − E(0)), k_E = {k}: ṙ_E = k_E (q̇ᵀτ_ext − r_E)"
        );
        s.push("energy_law", "energy residual", Value::Text(law));
    }
    s.notes.push(
        "∫ integrates from 0 to t; the robot's p(0) = M q̇ at t = 0 is zero when it starts at rest."
            .into(),
    );
    s.notes.push("S is the Christoffel factorization of c = S q̇ (Ṁ − 2S skew-symmetric), so ṗ = τ + τ_ext + Sᵀq̇ − g; the residual needs τ, q and q̇ only (no q̈).".into());
    s.notes.push(format!(
        "Detection tolerance: a component with |value| ≤ {} reads as zero.",
        crate::symbolic::grammar::short(input.tolerance)
    ));
    s
}

/// `r_i = k_i [p_i − ∫(τ_i − β_i + r_i) ds − p_i(0)]` with the exact p_i and β_i.
fn component_law(input: &ResidualInput, out: &ResidualOutcome, i: usize) -> String {
    let j = i + 1;
    let k = plain(&input.gain[i].text);
    let p = entry_text(&out.p, i).unwrap_or_else(|| "0".into());
    let integrand = match entry_text(&out.beta, i) {
        Some(b) => format!("τ{j} − ({b}) + r{j}"),
        None => format!("τ{j} + r{j}"),
    };
    format!("r{j} = {k} [{p} − ∫ ({integrand}) ds − p{j}(0)]")
}

fn case_title(case: &ResidualCase) -> String {
    match &case.source {
        Source::Contact { link, .. } => format!("{}: a contact force on link {link}", case.name),
        Source::Fault { joint, .. } => format!("{}: an actuator fault on joint {joint}", case.name),
    }
}

fn case_section(input: &ResidualInput, case: &ResidualCase, c: &CaseOut) -> Section {
    let mut s = Section::new(&case.name, &case_title(case));
    if let Some(f) = &c.force {
        s.push("F", "F (base frame)", value(f)).unit("N");
    }
    if let Some(j) = &c.jacobian {
        s.push("J", "J_k (contact point)", value(j));
    }
    let label = if c.force.is_some() {
        "τ_ext = J_kᵀ F"
    } else {
        "τ_ext (fault)"
    };
    s.push("tau_ext", label, value(&c.tau));
    s.push("rdot", "ṙ(t_c⁺) = K_I τ_ext", value(&c.rdot));
    verdict_items(&mut s, case, c);
    if let (Some(p), Some(d)) = (&c.power, c.verdict.energy) {
        s.push("power", "q̇ᵀτ_ext = v_cᵀF", value(p));
        s.push(
            "energy_detected",
            "energy residual detects",
            Value::Bool(d != Component::Zero),
        );
    }
    response_items(&mut s, input, case, c);
    if let Some(sim) = &c.sim {
        sim_items(&mut s, input, c, sim);
    }
    s
}

fn verdict_items(s: &mut Section, case: &ResidualCase, c: &CaseOut) {
    let v = &c.verdict;
    let nz: Vec<String> = v
        .components
        .iter()
        .enumerate()
        .filter(|(_, x)| **x != Component::Zero)
        .map(|(i, _)| (i + 1).to_string())
        .collect();
    s.push(
        "detected",
        "momentum residual detects",
        Value::Bool(v.last.is_some()),
    );
    let pattern = if nz.is_empty() {
        "none".into()
    } else {
        nz.join(", ")
    };
    s.push("nonzero", "non-zero components", Value::Text(pattern));
    s.push(
        "last",
        "last non-zero component",
        Value::Int(v.last.map_or(0, |j| j as i64)),
    );
    s.push("verdict", "verdict", Value::Text(verdict_text(case, c)));
    if v.components.contains(&Component::Expression) {
        s.notes.push("Exact components: non-zero means not identically zero; they vanish only for special values of the state or of the force.".into());
    }
}

fn verdict_text(case: &ResidualCase, c: &CaseOut) -> String {
    let v = &c.verdict;
    let (Some(j), Some(ok)) = (v.last, v.correct) else {
        return "not detected".into();
    };
    match (&case.source, ok) {
        (Source::Contact { link, .. }, true) => {
            format!("detected, isolated correctly on link {link}")
        }
        (Source::Contact { .. }, false) => format!("detected, wrongly isolated on link {j}"),
        (Source::Fault { joint, .. }, true) => format!("detected, isolated on joint {joint}"),
        (Source::Fault { .. }, false) => format!("detected, the pattern points at joint {j}"),
    }
}

/// r_i(t) = (1 − e^{−k_i (t − t_c)}) τ_ext,i: the text, and at a numeric state the
/// values at t_c + 1/k_i and at steady state.
fn response_items(s: &mut Section, input: &ResidualInput, case: &ResidualCase, c: &CaseOut) {
    let tc = crate::symbolic::grammar::short(case.time);
    let shift = if case.time == 0.0 {
        "t".to_string()
    } else {
        format!("(t − {tc})")
    };
    let parts: Vec<String> = (0..input.n)
        .map(|i| {
            if c.verdict.components[i] == Component::Zero {
                return format!("r{}(t) = 0", i + 1);
            }
            // At a state the numbers are the items' (with their factors), not the text's.
            let tau = match (&input.state, c.tau.exact()) {
                (None, Some(x)) => Expression::of_ratfun(&x.entries[i]).text,
                _ => format!("τ_ext,{}", i + 1),
            };
            format!(
                "r{}(t) = (1 − e^(−{} {shift})) ({tau})",
                i + 1,
                plain(&input.gain[i].text)
            )
        })
        .collect();
    s.push(
        "response",
        "step response (t ≥ t_c)",
        Value::Text(parts.join("; ")),
    );
    if let Some(m) = c.tau.numbers() {
        let tau: Vec<f64> = m.iter().copied().collect();
        s.push(
            "r_time_constant",
            "r(t_c + 1/k_i) = (1 − e⁻¹) τ_ext",
            Value::Vector(tau.iter().map(|x| E_STEP * x).collect()),
        );
    }
    s.push("r_final", "r(∞) = τ_ext", value(&c.tau));
}

fn sim_items(s: &mut Section, input: &ResidualInput, c: &CaseOut, sim: &Simulated) {
    let reached: Vec<f64> = sim
        .r_at_time_constant
        .iter()
        .map(|x| x.unwrap_or(0.0))
        .collect();
    if sim.r_at_time_constant.iter().all(Option::is_some) {
        s.push(
            "sim_r_time_constant",
            "simulated r(t_c + 1/k_i)",
            Value::Vector(reached.clone()),
        );
        let dev = reached
            .iter()
            .zip(&sim.tau_at_contact)
            .map(|(r, t)| (r - E_STEP * t).abs())
            .fold(0.0, f64::max);
        s.push(
            "sim_deviation",
            "max |r_sim − (1 − e⁻¹) τ_ext(t_c)| at 1/k_i",
            Value::Scalar(dev),
        );
    }
    s.push(
        "sim_r_final",
        "simulated r at the horizon",
        Value::Vector(sim.r_final.clone()),
    );
    s.push(
        "sim_filter_error",
        "max |r − filter of τ_ext(t)| along the run",
        Value::Scalar(sim.filter_error),
    );
    if c.power.is_some() {
        s.push(
            "sim_r_energy_final",
            "simulated r_E at the horizon",
            Value::Scalar(sim.r_energy_final),
        );
        s.push(
            "sim_energy_filter_error",
            "max |r_E − filter of q̇ᵀτ_ext(t)|",
            Value::Scalar(sim.energy_filter_error),
        );
    }
    s.push(
        "sim_steps",
        "integrator steps",
        Value::Int(sim.steps as i64),
    );
    let _ = input;
    s.notes.push(format!(
        "Simulated to t = {} s: the robot's dynamics with the force from t_c, the residual computed from τ, q, q̇ as a monitor would; the filter reference integrates ṙ = K_I (τ_ext(t) − r) along the same motion.",
        crate::symbolic::grammar::short(sim.horizon)
    ));
}

fn response_series(
    input: &ResidualInput,
    case: &ResidualCase,
    c: &CaseOut,
    sim: &Simulated,
) -> Series {
    let mut lines: Vec<Line> = (0..input.n)
        .map(|i| Line {
            label: format!("r{} (simulated)", i + 1),
            y: sim.r.iter().map(|r| r[i]).collect(),
        })
        .collect();
    for i in 0..input.n {
        let k = input.gain[i].value;
        let tau = sim.tau_at_contact[i];
        let y = sim
            .t
            .iter()
            .map(|t| {
                if *t < case.time {
                    0.0
                } else {
                    (1.0 - (-k * (t - case.time)).exp()) * tau
                }
            })
            .collect();
        lines.push(Line {
            label: format!("r{} closed form", i + 1),
            y,
        });
    }
    if c.power.is_some() {
        lines.push(Line {
            label: "r_E (simulated)".into(),
            y: sim.r_energy.clone(),
        });
    }
    Series {
        id: format!("{}_residual", case.name),
        title: format!("{}: the residual's step response", case.name),
        x_label: "t [s]".into(),
        y_label: "r [N·m | N]".into(),
        x: sim.t.clone(),
        lines,
        bounds: Vec::new(),
    }
}

fn estimate_section(
    input: &ResidualInput,
    e: &super::input::EstimateInput,
    est: &crate::algorithms::residual::Estimate,
) -> Section {
    let title = format!(
        "{}: the contact force on link {} from the residual",
        e.name, e.link
    );
    let mut s = Section::new(&e.name, &title);
    s.push("residual", "r (given)", Value::Vector(e.residual.clone()));
    if e.point.is_none() {
        s.push(
            "point",
            "contact point along the link",
            Value::Scalar(est.point[0]),
        )
        .unit("m");
        s.push(
            "point_unique",
            "the point is identifiable from r",
            Value::Bool(est.unique),
        );
        if !est.unique {
            s.notes.push("Other points of the link explain r as well (fewer equations than unknowns, or a force along the link): the point printed is one of them.".into());
        }
    }
    s.push(
        "F",
        "F̂ = (J_kᵀ)# r (base frame)",
        Value::Vector(est.force.clone()),
    )
    .unit("N");
    s.push(
        "F_link",
        "F̂ in the frame of the link",
        Value::Vector(est.force_link.clone()),
    )
    .unit("N");
    s.push(
        "norm_F",
        "‖F̂‖",
        Value::Scalar(est.force.iter().map(|x| x * x).sum::<f64>().sqrt()),
    )
    .unit("N");
    s.push("misfit", "‖J_kᵀ F̂ − r‖", Value::Scalar(est.misfit));
    s.push("rank", "rank J_k", Value::Int(est.rank as i64));
    let dim = if input.planar { 2 } else { 3 };
    if est.rank < dim {
        s.notes.push(format!("J_k has rank {} < {dim}: force components in N(J_kᵀ) are not observable; F̂ is the minimum-norm force that explains r.", est.rank));
    }
    if e.point.is_none() {
        s.notes.push("The point: the least misfit over a scan of the link (400 samples) polished by golden-section search.".into());
    }
    s
}
