//! The report pass of `solver = "newton_euler"`: the section `newton_euler` (the call at
//! the state, τ, the end-effector wrench and Jᵀ F_e), the link data `data`, the steps
//! `forward` (ω_i, ω̇_i, a_i, a_ci for i = 1 … n) and `backward` (f_i, μ_i, τ_i for
//! i = n … 1), in frame i, and the calls `calls` (M, c, g, T).

use nalgebra::{DVector, Matrix3, Vector3};

use super::compute::{MomentPoint, NewtonEulerOutcome};
use super::input::{NewtonEulerInput, Traced};
use crate::model::JointKind;
use crate::report::{Report, Section, Value};

fn vector(v: &Vector3<f64>) -> Value {
    Value::Vector(v.iter().copied().collect())
}

fn matrix(m: &Matrix3<f64>) -> Value {
    Value::Matrix(
        (0..3)
            .map(|i| (0..3).map(|j| m[(i, j)]).collect())
            .collect(),
    )
}

/// The unit of a joint's generalized force.
fn force_unit(kind: JointKind) -> &'static str {
    match kind {
        JointKind::Revolute => "N·m",
        JointKind::Prismatic => "N",
    }
}

/// The unit of a model term when every joint is of one kind: (revolute, prismatic).
fn uniform_unit(input: &NewtonEulerInput, units: (&str, &str)) -> Option<String> {
    let kinds: Vec<JointKind> = input.model.joints.iter().map(|j| j.kind).collect();
    if kinds.iter().all(|k| *k == JointKind::Revolute) {
        Some(units.0.into())
    } else if kinds.iter().all(|k| *k == JointKind::Prismatic) {
        Some(units.1.into())
    } else {
        None
    }
}

/// The report.
pub fn build(input: &NewtonEulerInput, out: &NewtonEulerOutcome) -> Report {
    let mut sections = vec![main_section(input, out)];
    if input.steps {
        sections.push(data_section(input, out));
        sections.push(forward_section(out));
        sections.push(backward_section(input, out));
    }
    if let Some(s) = calls_section(input, out) {
        sections.push(s);
    }
    Report {
        sections,
        ..Default::default()
    }
}

/// Whether the traced call has gravity on.
fn traced_gravity(input: &NewtonEulerInput) -> bool {
    match input.traced {
        Traced::State => input.gravity,
        Traced::Gravity => true,
        Traced::Velocity | Traced::Kinetic => false,
    }
}

/// The traced call: (what it is, the label of its τ).
fn call_text(input: &NewtonEulerInput, out: &NewtonEulerOutcome) -> (String, &'static str) {
    let wrench = if out.wrench.is_some() {
        "backward recursion from the end-effector wrench (f_{n+1}, μ_{n+1})"
    } else {
        "backward recursion from f_{n+1} = μ_{n+1} = 0"
    };
    let (what, label) = match input.traced {
        Traced::State if input.gravity => ("NE at q, q̇, q̈ of [configuration]", "τ = NE(q, q̇, q̈)"),
        Traced::State => (
            "NE₀ (gravity off) at q, q̇, q̈ of [configuration]",
            "τ = NE₀(q, q̇, q̈)",
        ),
        Traced::Velocity => (
            "NE₀(q, q̇, 0): gravity off, q̈ = 0",
            "τ = NE₀(q, q̇, 0) = c(q, q̇)",
        ),
        Traced::Gravity => ("NE(q, 0, 0): q̇ = q̈ = 0", "τ = NE(q, 0, 0) = g(q)"),
        Traced::Kinetic => (
            "NE₀(q, 0, q̇/2): gravity off, velocity 0, acceleration q̇/2 of [configuration]",
            "τ = NE₀(q, 0, q̇/2) = ½ M(q) q̇",
        ),
    };
    (format!("{what}; {wrench}"), label)
}

fn main_section(input: &NewtonEulerInput, out: &NewtonEulerOutcome) -> Section {
    let mut s = Section::new("newton_euler", "Newton–Euler recursion");
    let (what, label) = call_text(input, out);
    s.push("call", "call", Value::Text(what));
    let unit = uniform_unit(input, ("N·m", "N"));
    let item = s.push("tau", label, Value::from(&out.main.tau));
    item.unit = unit.clone();
    if let Some(t) = out.traced_kinetic {
        s.push("T", "T = q̇ᵀ NE₀(q, 0, q̇/2)", Value::Scalar(t))
            .unit("J");
    }
    if let (Some(w), Some(jt)) = (&out.wrench, &out.jt_wrench) {
        s.push("f_end", "f_{n+1} (frame n)", vector(&w.force))
            .unit("N");
        s.push("mu_end", "μ_{n+1} (frame n)", vector(&w.moment))
            .unit("N·m");
        let item = s.push("JtF", "Jᵀ F_e", Value::from(jt));
        item.unit = unit;
        s.notes.push(
            "Jᵀ F_e is computed apart, from the geometric Jacobian at the end-effector point and \
             F_e = (f_{n+1}, μ_{n+1}) in the base frame: a backward recursion started from the \
             wrench adds Jᵀ F_e to M q̈ + c + g."
                .into(),
        );
    }
    s.notes.push(frames_note(input));
    s
}

fn frames_note(input: &NewtonEulerInput) -> String {
    let point = match input.point {
        MomentPoint::PreviousOrigin => {
            "standard DH frames: joint i moves about/along z_{i−1}, μ_i is the moment about O_{i−1}"
        }
        MomentPoint::OwnOrigin if input.planar => {
            "planar frames: frame i at joint i with x along link i, μ_i is the moment about O_i"
        }
        MomentPoint::OwnOrigin => {
            "modified DH frames: joint i moves about/along z_i, μ_i is the moment about O_i"
        }
    };
    format!(
        "Every vector in the coordinates of frame i (moving frames); {point}. Forward from \
         ω_0 = ω̇_0 = 0, a_0 = 0; gravity enters as f_i = R_{{i+1}} f_{{i+1}} + m_i (a_ci − g_i)."
    )
}

fn data_section(input: &NewtonEulerInput, out: &NewtonEulerOutcome) -> Section {
    let mut s = Section::new("data", "Link data at q (frame i)");
    for (k, l) in out.links.iter().enumerate() {
        let i = k + 1;
        s.push(&format!("R{i}"), &format!("R_{i}"), matrix(&l.rot));
        s.push(&format!("r{i}"), &format!("r_{i}"), vector(&l.r))
            .unit("m");
        s.push(&format!("rc{i}"), &format!("r_c{i}"), vector(&l.rc))
            .unit("m");
        s.push(&format!("z{i}"), &format!("z_{i}"), vector(&l.axis));
        if traced_gravity(input) {
            s.push(
                &format!("g{i}"),
                &format!("g_{i}"),
                vector(&out.main.gravity[k]),
            )
            .unit("m/s²");
        }
    }
    s.notes.push(
        "R_i = ⁱ⁻¹R_i (frame i in frame i−1); r_i = r_{i−1,i} (from O_{i−1} to O_i), r_ci = \
         r_{i,ci} (from O_i to the centre of mass), z_i the joint axis and g_i = R_iᵀ g_{i−1} \
         the gravitational acceleration, all in frame i."
            .into(),
    );
    s
}

fn forward_section(out: &NewtonEulerOutcome) -> Section {
    let mut s = Section::new("forward", "Forward recursion (i = 1 … n)");
    for (k, f) in out.main.forward.iter().enumerate() {
        let i = k + 1;
        s.push(&format!("omega{i}"), &format!("ω_{i}"), vector(&f.omega))
            .unit("rad/s");
        s.push(
            &format!("omega_dot{i}"),
            &format!("ω̇_{i}"),
            vector(&f.omega_dot),
        )
        .unit("rad/s²");
        s.push(&format!("a{i}"), &format!("a_{i}"), vector(&f.a))
            .unit("m/s²");
        s.push(&format!("a_c{i}"), &format!("a_c{i}"), vector(&f.a_c))
            .unit("m/s²");
    }
    s.notes.push(
        "ω_i = R_iᵀ(ω_{i−1} + q̇_i z_{i−1}) and ω̇_i = R_iᵀ(ω̇_{i−1} + q̈_i z_{i−1} + q̇_i ω_{i−1} × \
         z_{i−1}) (R; R_iᵀ ω_{i−1}, R_iᵀ ω̇_{i−1} for P); a_i = R_iᵀ a_{i−1} + ω̇_i × r_i + ω_i × \
         (ω_i × r_i) (+ q̈_i z_i + 2 q̇_i ω_i × z_i for P); a_ci = a_i + ω̇_i × r_ci + ω_i × \
         (ω_i × r_ci)."
            .into(),
    );
    s
}

fn backward_section(input: &NewtonEulerInput, out: &NewtonEulerOutcome) -> Section {
    let mut s = Section::new("backward", "Backward recursion (i = n … 1)");
    for (k, b) in out.main.backward.iter().enumerate().rev() {
        let i = k + 1;
        let kind = input.model.joints[k].kind;
        s.push(&format!("f{i}"), &format!("f_{i}"), vector(&b.f))
            .unit("N");
        s.push(&format!("mu{i}"), &format!("μ_{i}"), vector(&b.mu))
            .unit("N·m");
        let label = match kind {
            JointKind::Revolute => format!("τ_{i} = μ_{i}ᵀ z_{i}"),
            JointKind::Prismatic => format!("τ_{i} = f_{i}ᵀ z_{i}"),
        };
        s.push(&format!("tau{i}"), &label, Value::Scalar(b.tau))
            .unit(force_unit(kind));
    }
    s.notes.push(
        "f_i = R_{i+1} f_{i+1} + m_i (a_ci − g_i); μ_i = R_{i+1} μ_{i+1} + (R_{i+1} f_{i+1}) × r_ci \
         − f_i × (r_i + r_ci) + I_i ω̇_i + ω_i × (I_i ω_i) (moments about O_{i−1}; about O_i for \
         modified DH and planar frames, with the child's arm p_{i+1}); R_{n+1} = I."
            .into(),
    );
    s
}

fn calls_section(input: &NewtonEulerInput, out: &NewtonEulerOutcome) -> Option<Section> {
    if input.calls.is_empty() {
        return None;
    }
    let mut s = Section::new("calls", "The model from Newton–Euler calls");
    if let Some(m) = &out.inertia {
        let item = s.push(
            "M",
            "M(q) = [NE₀(q, 0, e_1) … NE₀(q, 0, e_n)]",
            Value::from(m),
        );
        item.unit = uniform_unit(input, ("kg·m²", "kg"));
    }
    let mut push_vec = |key: &str, label: &str, v: &Option<DVector<f64>>| {
        if let Some(v) = v {
            let item = s.push(key, label, Value::from(v));
            item.unit = uniform_unit(input, ("N·m", "N"));
        }
    };
    push_vec("c", "c(q, q̇) = NE₀(q, q̇, 0)", &out.velocity);
    push_vec("g", "g(q) = NE(q, 0, 0)", &out.gravity);
    if let Some(t) = out.kinetic {
        s.push(
            "T",
            "T = ½ q̇ᵀ NE₀(q, 0, q̇) = q̇ᵀ NE₀(q, 0, q̇/2)",
            Value::Scalar(t),
        )
        .unit("J");
    }
    s.notes.push(
        "NE₀ is the recursion with gravity off; no end-effector wrench in these calls. One call \
         per column of M (q̇ = 0, q̈ = e_k), one for c (q̈ = 0), one for g (q̇ = q̈ = 0, gravity on), \
         one for T (q̇ = 0, q̈ = q̇ of the state)."
            .into(),
    );
    Some(s)
}
