//! The report pass of `solver = "newton_euler"`: the section `newton_euler` (the traced
//! call, τ, the end-effector wrench and Jᵀ F_e), the link data `data`, the steps
//! `forward` (ω_i, ω̇_i, a_i, a_ci for i = 1 … n) and `backward` (f_i, μ_i, τ_i for
//! i = n … 1), in frame i, and the calls `calls` (M, c, g, T); numbers at a state
//! ([`build`]) or exact expressions ([`build_exact`]), laid out by one set of functions.

use nalgebra::{Matrix3, Vector3};

use super::compute::NewtonEulerOutcome;
use super::exact::ExactOutcome;
use super::input::{MomentPoint, NeOptions, Traced};
use crate::model::JointKind;
use crate::report::{Expression, Report, Section, Value};
use crate::symbolic::Expr;

/// What the layout depends on besides the values.
pub struct Layout<'a> {
    pub kinds: Vec<JointKind>,
    pub options: &'a NeOptions,
    pub planar: bool,
    pub point: MomentPoint,
    /// Whether a wrench started the backward recursion.
    pub wrench: bool,
}

/// The values of one link, as shown.
struct LinkShown {
    rot: Value,
    r: Value,
    rc: Option<Value>,
    z: Value,
    g: Value,
    omega: Value,
    omega_dot: Value,
    a: Value,
    a_c: Option<Value>,
    f: Value,
    mu: Value,
    tau: Value,
}

/// Every value the report shows, numbers or expressions.
struct Shown {
    tau: Value,
    traced_t: Option<Value>,
    /// f_{n+1}, μ_{n+1} (frame n) and Jᵀ F_e.
    wrench: Option<(Value, Value, Value)>,
    links: Vec<LinkShown>,
    m: Option<Value>,
    c: Option<Value>,
    g: Option<Value>,
    t: Option<Value>,
}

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

fn expr(e: &Expr) -> Value {
    Value::Expr(Expression::of_expr(e))
}

fn exprs(v: &[Expr]) -> Value {
    Value::ExprVector(v.iter().map(Expression::of_expr).collect())
}

fn expr_rows<R: AsRef<[Expr]>>(rows: &[R]) -> Value {
    Value::ExprMatrix(
        rows.iter()
            .map(|r| r.as_ref().iter().map(Expression::of_expr).collect())
            .collect(),
    )
}

/// The report of a numeric run.
pub fn build(layout: &Layout, out: &NewtonEulerOutcome) -> Report {
    let m = &out.main;
    let links = out
        .links
        .iter()
        .enumerate()
        .map(|(k, l)| LinkShown {
            rot: matrix(&l.rot),
            r: vector(&l.r),
            rc: Some(vector(&l.rc)),
            z: vector(&l.axis),
            g: vector(&m.gravity[k]),
            omega: vector(&m.forward[k].omega),
            omega_dot: vector(&m.forward[k].omega_dot),
            a: vector(&m.forward[k].a),
            a_c: Some(vector(&m.forward[k].a_c)),
            f: vector(&m.backward[k].f),
            mu: vector(&m.backward[k].mu),
            tau: Value::Scalar(m.backward[k].tau),
        })
        .collect();
    let wrench = match (&out.wrench, &out.jt_wrench) {
        (Some(w), Some(jt)) => Some((vector(&w.force), vector(&w.moment), Value::from(jt))),
        _ => None,
    };
    let shown = Shown {
        tau: Value::from(&m.tau),
        traced_t: out.traced_kinetic.map(Value::Scalar),
        wrench,
        links,
        m: out.inertia.as_ref().map(Value::from),
        c: out.velocity.as_ref().map(Value::from),
        g: out.gravity.as_ref().map(Value::from),
        t: out.kinetic.map(Value::Scalar),
    };
    lay_out(layout, &shown)
}

/// The report of an exact run (no state).
pub fn build_exact(layout: &Layout, out: &ExactOutcome) -> Report {
    let m = &out.main;
    let links = out
        .links
        .iter()
        .enumerate()
        .map(|(k, l)| LinkShown {
            rot: expr_rows(&l.rot),
            r: exprs(&l.r),
            rc: l.rc.as_ref().map(|v| exprs(v)),
            z: exprs(&l.axis),
            g: exprs(&m.gravity[k]),
            omega: exprs(&m.omega[k]),
            omega_dot: exprs(&m.omega_dot[k]),
            a: exprs(&m.a[k]),
            a_c: m.a_c[k].as_ref().map(|v| exprs(v)),
            f: exprs(&m.f[k]),
            mu: exprs(&m.mu[k]),
            tau: expr(&m.tau[k]),
        })
        .collect();
    let shown = Shown {
        tau: exprs(&m.tau),
        traced_t: out.traced_kinetic.as_ref().map(expr),
        wrench: None,
        links,
        m: out.inertia.as_ref().map(|rows| expr_rows(rows)),
        c: out.velocity.as_ref().map(|v| exprs(v)),
        g: out.gravity.as_ref().map(|v| exprs(v)),
        t: out.kinetic.as_ref().map(expr),
    };
    let mut r = lay_out(layout, &shown);
    r.sections[0].notes.push(
        "Exact: no [configuration], every quantity a function of q, q̇, q̈ and the symbols \
         (c_i = cos q_i, s_i = sin q_i)."
            .into(),
    );
    r
}

/// The unit of a joint's generalized force.
fn force_unit(kind: JointKind) -> &'static str {
    match kind {
        JointKind::Revolute => "N·m",
        JointKind::Prismatic => "N",
    }
}

/// The unit of a model term when every joint is of one kind: (revolute, prismatic).
fn uniform_unit(layout: &Layout, units: (&str, &str)) -> Option<String> {
    let kinds = &layout.kinds;
    if kinds.iter().all(|k| *k == JointKind::Revolute) {
        Some(units.0.into())
    } else if kinds.iter().all(|k| *k == JointKind::Prismatic) {
        Some(units.1.into())
    } else {
        None
    }
}

fn lay_out(layout: &Layout, shown: &Shown) -> Report {
    let mut sections = vec![main_section(layout, shown)];
    if layout.options.steps {
        sections.push(data_section(layout, shown));
        sections.push(forward_section(shown));
        sections.push(backward_section(layout, shown));
    }
    if let Some(s) = calls_section(layout, shown) {
        sections.push(s);
    }
    Report {
        sections,
        ..Default::default()
    }
}

/// Whether the traced call has gravity on.
fn traced_gravity(o: &NeOptions) -> bool {
    match o.traced {
        Traced::State => o.gravity,
        Traced::Gravity => true,
        Traced::Velocity | Traced::Kinetic => false,
    }
}

/// The traced call: (what it is, the label of its τ).
fn call_text(layout: &Layout) -> (String, &'static str) {
    let o = layout.options;
    let wrench = if layout.wrench {
        "backward recursion from the end-effector wrench (f_{n+1}, μ_{n+1})"
    } else {
        "backward recursion from f_{n+1} = μ_{n+1} = 0"
    };
    let (what, label) = match o.traced {
        Traced::State if o.gravity => ("NE(q, q̇, q̈)", "τ = NE(q, q̇, q̈)"),
        Traced::State => ("NE₀(q, q̇, q̈): gravity off", "τ = NE₀(q, q̇, q̈)"),
        Traced::Velocity => (
            "NE₀(q, q̇, 0): gravity off, q̈ = 0",
            "τ = NE₀(q, q̇, 0) = c(q, q̇)",
        ),
        Traced::Gravity => ("NE(q, 0, 0): q̇ = q̈ = 0", "τ = NE(q, 0, 0) = g(q)"),
        Traced::Kinetic => (
            "NE₀(q, 0, q̇/2): gravity off, velocity 0, acceleration q̇/2",
            "τ = NE₀(q, 0, q̇/2) = ½ M(q) q̇",
        ),
    };
    (format!("{what}; {wrench}"), label)
}

fn main_section(layout: &Layout, shown: &Shown) -> Section {
    let mut s = Section::new("newton_euler", "Newton–Euler recursion");
    let (what, label) = call_text(layout);
    s.push("call", "call", Value::Text(what));
    let unit = uniform_unit(layout, ("N·m", "N"));
    s.push("tau", label, shown.tau.clone()).unit = unit.clone();
    if let Some(t) = &shown.traced_t {
        s.push("T", "T = q̇ᵀ NE₀(q, 0, q̇/2)", t.clone()).unit("J");
    }
    if let Some((f, mu, jt)) = &shown.wrench {
        s.push("f_end", "f_end (frame n)", f.clone()).unit("N");
        s.push("mu_end", "μ_end (frame n)", mu.clone()).unit("N·m");
        s.push("JtF", "Jᵀ F_e", jt.clone()).unit = unit;
        s.notes.push(
            "Jᵀ F_e is computed apart, from the geometric Jacobian at the end-effector point and \
             F_e = (f_{n+1}, μ_{n+1}) in the base frame: a backward recursion started from the \
             wrench adds Jᵀ F_e to M q̈ + c + g."
                .into(),
        );
    }
    s.notes.push(frames_note(layout));
    s
}

fn frames_note(layout: &Layout) -> String {
    let point = match layout.point {
        MomentPoint::PreviousOrigin => {
            "standard DH frames: joint i moves about/along z_{i−1}, μ_i is the moment about O_{i−1}"
        }
        MomentPoint::OwnOrigin if layout.planar => {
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

fn data_section(layout: &Layout, shown: &Shown) -> Section {
    let mut s = Section::new("data", "Link data at q (frame i)");
    for (k, l) in shown.links.iter().enumerate() {
        let i = k + 1;
        s.push(&format!("R{i}"), &format!("R_{i}"), l.rot.clone());
        s.push(&format!("r{i}"), &format!("r_{i}"), l.r.clone())
            .unit("m");
        if let Some(rc) = &l.rc {
            s.push(&format!("rc{i}"), &format!("r_c{i}"), rc.clone())
                .unit("m");
        }
        s.push(&format!("z{i}"), &format!("z_{i}"), l.z.clone());
        if traced_gravity(layout.options) {
            s.push(&format!("g{i}"), &format!("g_{i}"), l.g.clone())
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

fn forward_section(shown: &Shown) -> Section {
    let mut s = Section::new("forward", "Forward recursion (i = 1 … n)");
    for (k, l) in shown.links.iter().enumerate() {
        let i = k + 1;
        s.push(&format!("omega{i}"), &format!("ω_{i}"), l.omega.clone())
            .unit("rad/s");
        s.push(
            &format!("omega_dot{i}"),
            &format!("ω̇_{i}"),
            l.omega_dot.clone(),
        )
        .unit("rad/s²");
        s.push(&format!("a{i}"), &format!("a_{i}"), l.a.clone())
            .unit("m/s²");
        if let Some(a_c) = &l.a_c {
            s.push(&format!("a_c{i}"), &format!("a_c{i}"), a_c.clone())
                .unit("m/s²");
        }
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

fn backward_section(layout: &Layout, shown: &Shown) -> Section {
    let mut s = Section::new("backward", "Backward recursion (i = n … 1)");
    for (k, l) in shown.links.iter().enumerate().rev() {
        let i = k + 1;
        let kind = layout.kinds[k];
        s.push(&format!("f{i}"), &format!("f_{i}"), l.f.clone())
            .unit("N");
        s.push(&format!("mu{i}"), &format!("μ_{i}"), l.mu.clone())
            .unit("N·m");
        let label = match kind {
            JointKind::Revolute => format!("τ_{i} = μ_{i}ᵀ z_{i}"),
            JointKind::Prismatic => format!("τ_{i} = f_{i}ᵀ z_{i}"),
        };
        s.push(&format!("tau{i}"), &label, l.tau.clone())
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

fn calls_section(layout: &Layout, shown: &Shown) -> Option<Section> {
    if layout.options.calls.is_empty() {
        return None;
    }
    let mut s = Section::new("calls", "The model from Newton–Euler calls");
    if let Some(m) = &shown.m {
        let item = s.push("M", "M(q) = [NE₀(q, 0, e_1) … NE₀(q, 0, e_n)]", m.clone());
        item.unit = uniform_unit(layout, ("kg·m²", "kg"));
    }
    for (key, label, v) in [
        ("c", "c(q, q̇) = NE₀(q, q̇, 0)", &shown.c),
        ("g", "g(q) = NE(q, 0, 0)", &shown.g),
    ] {
        if let Some(v) = v {
            s.push(key, label, v.clone()).unit = uniform_unit(layout, ("N·m", "N"));
        }
    }
    if let Some(t) = &shown.t {
        s.push("T", "T = ½ q̇ᵀ NE₀(q, 0, q̇) = q̇ᵀ NE₀(q, 0, q̇/2)", t.clone())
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
