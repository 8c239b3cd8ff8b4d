//! The report of `solver = "control"`: the model terms, the law, the gain conditions and,
//! where asked, the learning sequence and the gains under torque bounds (one `fn` per
//! section). Reference signals print in course notation (q̇_r, q̈_d, â, ė).

use crate::report::{Cell, Expression, Section, Table, Value};
use crate::symbolic::print::TextOptions;
use crate::symbolic::{to_notations_with, Expr};

use super::compute::gains::{Alpha, Condition, GainBounds};
use super::compute::laws::Law;
use super::compute::{ControlOutcome, LearningRun, Terms};

/// The signal names of compute: (plain name, text, LaTeX of `\\mathit{base}_{sub`, its course form).
const NAMES: &[(&str, &str, &str, &str)] = &[
    ("ddq_r", "q̈_r", "\\mathit{ddq}_{r", "\\ddot q_{r"),
    ("ddq_d", "q̈_d", "\\mathit{ddq}_{d", "\\ddot q_{d"),
    ("dq_r", "q̇_r", "\\mathit{dq}_{r", "\\dot q_{r"),
    ("dq_d", "q̇_d", "\\mathit{dq}_{d", "\\dot q_{d"),
    ("de", "ė", "\\mathit{de}_{", "\\dot e_{"),
    ("ah", "â", "\\mathit{ah}_{", "\\hat a_{"),
];

/// Replaces `from` where it starts a name and an index digit follows.
fn replace_names(s: &str, from: &str, to: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(i) = rest.find(from) {
        let before = rest[..i].chars().last().or_else(|| out.chars().last());
        let starts = !before.is_some_and(|c| c.is_alphanumeric() || c == '_');
        let digit = rest[i + from.len()..]
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_digit());
        out.push_str(&rest[..i]);
        out.push_str(if starts && digit { to } else { from });
        rest = &rest[i + from.len()..];
    }
    out.push_str(rest);
    out
}

/// Course notation for the signal names (the infix keeps the plain names).
fn rename(mut x: Expression) -> Expression {
    for (plain, text, lfrom, lto) in NAMES {
        x.text = replace_names(&x.text, plain, text);
        x.latex = x.latex.replace(lfrom, lto);
    }
    x
}

fn expression(e: &Expr) -> Expression {
    let n = to_notations_with(e, &TextOptions { unicode_dots: true });
    rename(Expression {
        text: n.text,
        infix: n.infix,
        latex: n.latex,
    })
}

fn vector(v: &[Expr]) -> Value {
    Value::ExprVector(v.iter().map(expression).collect())
}

fn matrix(m: &[Vec<Expr>]) -> Value {
    Value::ExprMatrix(
        m.iter()
            .map(|r| r.iter().map(expression).collect())
            .collect(),
    )
}

/// Every section.
pub fn build(out: &ControlOutcome) -> Vec<Section> {
    let mut s = vec![model(&out.terms), law(&out.law)];
    s.push(gains(out.alpha.as_ref(), &out.conditions));
    if let Some(l) = &out.learning {
        s.push(learning(l));
    }
    if let Some(b) = &out.bounds {
        s.push(bounds(b));
    }
    s
}

fn model(t: &Terms) -> Section {
    let mut s = Section::new("model", "Model terms");
    s.push("M", "M(q)", matrix(&t.m));
    s.push(
        "S",
        "S(q, q̇) (c = S q̇, Ṁ − 2S skew-symmetric)",
        matrix(&t.s),
    );
    s.push("c", "c(q, q̇)", vector(&t.c));
    s.push("g", "g(q)", vector(&t.g));
    s.push("dg", "∂g/∂q", matrix(&t.dg));
    if t.friction.iter().any(|x| !x.is_zero()) {
        s.push("friction", "F_v q̇", vector(&t.friction));
    }
    if let Some(r) = &t.g_regressor {
        s.push("Y_g", "g(q) = Y_g(q) a_g", matrix(&r.y));
        s.push("a_g", "a_g", vector(&r.a));
    }
    s
}

fn law(l: &Law) -> Section {
    let mut s = Section::new("law", "Control law");
    s.push("formula", "law", Value::Text(l.formula.clone()));
    s.push("tau", "τ", vector(&l.tau));
    for sig in &l.signals {
        let v = match sig.cols {
            Some(c) => matrix(
                &sig.value
                    .chunks(c)
                    .map(<[Expr]>::to_vec)
                    .collect::<Vec<_>>(),
            ),
            None => vector(&sig.value),
        };
        s.push(sig.key, &sig.label, v);
    }
    if let Some(r) = &l.regressor {
        s.push("Y", "Y(q, q̇, q̇_r, q̈_r)", matrix(&r.y));
        s.push("a", "a (dynamic coefficients)", vector(&r.a));
        if r.rest.iter().any(|x| !x.is_zero()) {
            s.push(
                "rest",
                "known part (M q̈_r + S q̇_r + g − Y a)",
                vector(&r.rest),
            );
        }
    }
    if let Some(u) = &l.update {
        s.push("update", "dâ/dt = Γ Yᵀ (q̇_r − q̇)", vector(u));
    }
    s.push(
        "closed_loop",
        "closed loop",
        Value::Text(l.closed_loop.clone()),
    );
    if let Some(c) = &l.characteristic {
        s.push(
            "characteristic",
            "per joint s² + k_D,i s + k_P,i",
            vector(c),
        );
    }
    s.push("lyapunov", "stability", Value::Text(l.lyapunov.clone()));
    s.push(
        "needs_model",
        "model terms used",
        Value::Text(l.needs_model.clone()),
    );
    s.push(
        "needs_measurements",
        "measurements",
        Value::Text(l.needs_measurements.clone()),
    );
    s
}

fn gains(alpha: Option<&Alpha>, conditions: &[Condition]) -> Section {
    let mut s = Section::new("gains", "Gain conditions");
    if let Some(a) = alpha {
        if let Some(e) = &a.exact {
            s.push("alpha", "α = sup ‖∂g/∂q‖", Value::Expr(expression(e)));
        } else if let Some(x) = a.number {
            s.push("alpha", "α ≥ sup ‖∂g/∂q‖", Value::Scalar(x));
        }
        if let (Some(x), Some(_)) = (a.number, &a.exact) {
            s.push("alpha_value", "α", Value::Scalar(x));
        }
        if let Some(u) = &a.upper {
            s.push(
                "alpha_upper",
                "α ≤ Σ B_ij (conservative)",
                Value::Expr(expression(u)),
            );
        }
        let j: Vec<String> = a.joints.iter().map(|j| j.to_string()).collect();
        s.push("alpha_joints", "joints in ∂g/∂q", Value::Text(j.join(", ")));
        s.notes.push(format!("α: {}", a.method));
    }
    for c in conditions {
        s.push(c.key, c.label, Value::Text(c.text.clone()));
        if let Some(v) = c.value {
            s.push(
                &format!("{}_value", c.key),
                &format!("{} (deciding number)", c.label),
                Value::Scalar(v),
            );
        }
        if let Some(h) = c.holds {
            s.push(
                &format!("{}_holds", c.key),
                &format!("{} holds", c.label),
                Value::Bool(h),
            );
        }
    }
    s
}

fn learning(l: &LearningRun) -> Section {
    let mut s = Section::new("learning", "Iterative learning of gravity");
    if let Some(r) = l.rho {
        s.push("rho", "ρ = α/(β K_P,min − α)", Value::Scalar(r));
    }
    if let Some(n) = l.guaranteed {
        s.push(
            "guaranteed",
            "iterations guaranteed by ρ",
            Value::Int(n as i64),
        );
    }
    s.push(
        "iterations",
        "iterations computed",
        Value::Int(l.steps.len() as i64 - 1),
    );
    if let Some(last) = l.steps.last() {
        s.push("q_final", "q_k (last)", Value::Vector(last.q.clone()));
        s.push(
            "u_final",
            "u_k (last) = g(q_k)",
            Value::Vector(last.u.clone()),
        );
        s.push(
            "error_final",
            "‖q_k − q_d‖ (last)",
            Value::Scalar(last.error),
        );
    }
    if let Some(c) = l.converged {
        s.push("converged", "tolerance reached", Value::Bool(c));
    }
    let rows = l.steps.iter().enumerate().map(|(k, st)| {
        let mut row = vec![Cell::Text(k.to_string())];
        row.extend(st.q.iter().map(|x| Cell::Num(*x)));
        row.push(Cell::Num(st.error));
        row.push(st.bound.map_or(Cell::Text("–".into()), Cell::Num));
        row
    });
    let n = l.steps.first().map_or(0, |s| s.q.len());
    let mut columns = vec!["k".to_string()];
    columns.extend((1..=n).map(|i| format!("q{i}")));
    columns.extend(["‖q_k − q_d‖".to_string(), "ρ ‖q_{k−1} − q_d‖".to_string()]);
    s.tables.push(Table {
        id: "iterations".into(),
        title: "Equilibria of the iterations".into(),
        columns,
        rows: rows.collect(),
    });
    s
}

fn bounds(b: &GainBounds) -> Section {
    let mut s = Section::new("torque_bounds", "Largest gains under torque bounds");
    s.push("error", "e = q_d − q", Value::Vector(b.error.clone()));
    s.push("rest", "τ without K_P e", Value::Vector(b.rest.clone()));
    for (i, k) in b.kp_max.iter().enumerate() {
        let v = k.map_or(Value::Text("unbounded (e_i = 0)".into()), Value::Scalar);
        s.push(
            &format!("kp_max_{}", i + 1),
            &format!("largest k_P,{}", i + 1),
            v,
        );
    }
    s.notes.push("For a diagonal K_P: the largest k_P,i ≥ 0 with |k_P,i e_i + r_i| ≤ T_i, r = −K_D q̇ + g at the state of [configuration] (0 when the bound fails even without K_P).".into());
    s
}
