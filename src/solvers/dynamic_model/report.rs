//! The report pass of `solver = "dynamic_model"`: the typed results of
//! [`super::compute`] as report sections (kinematics, energies, M, c and S, g, friction,
//! coordinates, factorizations, parametrizations, equilibria; for a given M(q) its
//! definiteness), with their labels and notes.

#![allow(clippy::needless_range_loop)] // index loops over T and its inverse

use super::compute::{Checked, Inertia, OpenLoopEquilibria, Output, Parametrizations, Stage};
use super::equilibria::{self, JointValue, Method};
use super::given::InertiaVerdict;
use super::input::{GivenInput, RobotInput};
use crate::algorithms::lagrange::Model;
use crate::algorithms::parametrization::Parametrization;
use crate::model::exact::{self, SymChain};
use crate::report::{Cell, Expression, Report, Section, Table, TermCounts, Value};
use crate::symbolic::print::{to_notations_only, NotationSet};
use crate::symbolic::product::ProductForms;
use crate::symbolic::{trig_form, Expr, RatFun, TextOptions, TrigForm};
use num_traits::Zero;
use std::collections::BTreeSet;

/// The report of a robot's model.
pub fn robot(input: &RobotInput, out: &Output) -> Report {
    let model = &out.model;
    let mut report = Report::default();
    let pr = &mut Printer::default();
    report
        .sections
        .push(kinematics_section(&input.chain, model, pr));
    report.sections.push(energy_section(model, pr));
    report
        .sections
        .push(inertia_section(model, "Inertia matrix", pr));
    report
        .sections
        .push(coriolis_section(model, input.options.christoffel, pr));
    let mut grav = Section::new("gravity", "Gravity vector g(q) = (∂U/∂q)ᵀ");
    push_counted_vector(&mut grav, "g", "g(q)", &model.g, pr);
    report.sections.push(grav);
    if let Some(f) = &input.friction {
        report.sections.push(friction_section(f, pr));
    }
    if input.absolute {
        report.sections.push(coordinates_section(&input.chain));
    }
    if let Some(f) = &out.factorizations {
        report.sections.push(factorizations_section(f, pr));
    }
    if let Some(p) = &out.parametrizations {
        report
            .sections
            .push(parametrization_or_note(p, &input.known, pr));
    }
    if let Some(e) = &out.equilibria {
        report.sections.push(match e {
            Ok(e) => equilibria_section(e, model.n),
            Err(why) => Section::not_computed("equilibria", EQUILIBRIA_TITLE, why),
        });
    }
    report
        .notes
        .extend(derivation_notes(out.floating, &input.revolute));
    report
}

/// The report of a given M(q).
pub fn given(input: &GivenInput, out: &Output) -> Report {
    let model = &out.model;
    let mut report = Report::default();
    let pr = &mut Printer::default();
    report
        .sections
        .push(inertia_section(model, "Inertia matrix (given)", pr));
    if let Some(d) = &out.definiteness {
        report.sections.push(definiteness_section(d, pr));
    }
    report
        .sections
        .push(coriolis_section(model, input.options.christoffel, pr));
    if let Some(f) = &out.factorizations {
        report.sections.push(factorizations_section(f, pr));
    }
    if let Some(f) = &input.friction {
        report.sections.push(friction_section(f, pr));
    }
    if let Some(p) = &out.parametrizations {
        report
            .sections
            .push(parametrization_or_note(p, &input.known, pr));
    }
    report.notes.push(
        "Given M(q): c_ijk = ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i), S_ij = Σ_k c_ijk q̇_k, \
         c = S q̇, exactly; no gravity (g = 0 in τ)."
            .into(),
    );
    report
}

fn inertia_section(model: &Model, title: &str, pr: &mut Printer) -> Section {
    let mut inertia = Section::new("inertia", title);
    push_counted_matrix(&mut inertia, "M", "M(q)", &model.m, pr);
    inertia
}

fn friction_section(f: &[Expr], pr: &mut Printer) -> Section {
    let mut s = Section::new("friction", "Viscous friction F_v q̇");
    s.push("f", "F_v q̇", expr_vector(f, pr));
    s
}

const PARAMETRIZATION_TITLE: &str = "Linear parametrization";
const EQUILIBRIA_TITLE: &str = "Open-loop equilibria g(q) = 0";

/// The parametrization section, or the note that the stage was not computed.
fn parametrization_or_note(
    p: &Stage<Parametrizations>,
    known: &BTreeSet<String>,
    pr: &mut Printer,
) -> Section {
    match p {
        Ok(p) => parametrization_section(p, known, pr),
        Err(why) => Section::not_computed("parametrization", PARAMETRIZATION_TITLE, why),
    }
}

/// M q̈ = Y_M a_M, g = Y_g a_g, τ = Y a and the notes on the basis.
fn parametrization_section(
    p: &Parametrizations,
    known: &BTreeSet<String>,
    pr: &mut Printer,
) -> Section {
    let mut s = Section::new("parametrization", PARAMETRIZATION_TITLE);
    let known_text = if known.is_empty() {
        "none".to_string()
    } else {
        known.iter().cloned().collect::<Vec<_>>().join(", ")
    };
    let mut over_q = false;
    for (suffix, label, what, p) in [
        ("M", "M(q) q̈ = Y_M(q, q̈) a_M", "M q̈", &p.m),
        ("g", "g(q) = Y_g(q) a_g", "g", &p.g),
        ("", "τ = Y(q, q̇, q̈) a", "τ", &p.tau),
    ] {
        push_parametrization(&mut s, p, suffix, label, what, pr);
        over_q |= !p.over_known;
    }
    s.notes.push(format!(
        "Known symbols (in Y): {known_text}; every other symbol is a dynamic parameter. \
         Each coefficient vector is a minimal basis: independent (checked exactly at a \
         rational point of the known symbols) and spanning (Y a equals the model exactly)."
    ));
    if over_q {
        s.notes.push(
            "Some coefficient of a known symbol is not a polynomial: there the known symbols \
             were kept in Y and the basis is minimal over the rationals."
                .into(),
        );
    }
    s
}

/// The open-loop equilibria g(q) = 0.
fn equilibria_section(eq: &OpenLoopEquilibria, n: usize) -> Section {
    let (e, numeric) = (&eq.solutions, eq.numeric);
    let mut s = Section::new("equilibria", EQUILIBRIA_TITLE);
    s.push("method", "method", Value::Text(method_text(&e.method)));
    s.push(
        "identically_zero",
        "g(q) ≡ 0",
        Value::Bool(e.identically_zero),
    );
    s.push(
        "continuum",
        "continuum of equilibria",
        Value::Bool(e.continuum),
    );
    if e.method != Method::NoClosedForm && !e.identically_zero {
        push_solutions(&mut s, e, n, numeric);
    }
    if !e.steps.is_empty() {
        s.tables.push(steps_table(&e.steps));
    }
    if let Some(r) = e.residual {
        s.push(
            "residual",
            "max |g_i(q_e)| / Σ|coefficients of g_i|",
            Value::Scalar(r),
        );
    }
    equilibria_notes(&mut s, e, numeric);
    s
}

/// For each named S: S q̇ = c and the skew property.
fn factorizations_section(checked: &[Checked], pr: &mut Printer) -> Section {
    let mut s = Section::new(
        "factorizations",
        "Given factorizations S(q, q̇): c = S q̇ and Ṁ − 2S skew-symmetric (exact)",
    );
    for c in checked {
        let name = &c.name;
        s.push(name, &format!("{name}(q, q̇)"), expr_matrix(&c.s, pr));
        s.push(
            &format!("{name}_factorizes"),
            &format!("{name} q̇ = c(q, q̇)"),
            Value::Bool(c.factorizes),
        );
        s.push(
            &format!("{name}_skew"),
            &format!("Ṁ − 2 {name} skew-symmetric"),
            Value::Bool(c.skew),
        );
    }
    s
}

/// Whether a given M can be an inertia matrix: Sylvester's minors and the verdict.
fn definiteness_section(d: &Inertia, pr: &mut Printer) -> Section {
    let mut s = Section::new(
        "definiteness",
        "Can M(q) be an inertia matrix? (symmetric, positive definite for all q)",
    );
    let depends = d.depends_on_q1;
    s.push("depends_on_q1", "M depends on q1", Value::Bool(depends));
    s.push(
        "minors",
        "leading principal minors Δ_k (Sylvester: M ≻ 0 iff every Δ_k > 0)",
        expr_vector(&d.minors, pr),
    );
    match d.verdict.clone() {
        Some(InertiaVerdict::Always) => {
            s.push(
                "positive_definite",
                "M(q) ≻ 0 for every q (every Δ_k > 0 under the declared signs)",
                Value::Bool(true),
            );
        }
        Some(InertiaVerdict::FailsAt(at)) => {
            s.push(
                "positive_definite",
                "M(q) ≻ 0 for every q",
                Value::Bool(false),
            );
            s.push(
                "counterexample",
                "a leading minor ≤ 0 (for every value of the parameters)",
                Value::Text(at),
            );
        }
        None => s.notes.push(
            "The signs of the minors are not decided by the declared signs: M(q) ≻ 0 for \
             all q iff Δ_k > 0 for all q, k = 1..n (the conditions on the parameters)."
                .into(),
        ),
    }
    if depends {
        s.notes.push(
            "In relative (DH) coordinates no inertia matrix depends on q1; in absolute link \
             angles only differences q_j − q_1 may appear."
                .into(),
        );
    }
    s
}

/// An expression in the report's three notations.
pub fn expression(e: &Expr) -> Expression {
    Expression::of_expr(e)
}

/// The printer of one report: the product forms of its entries share their pieces
/// (the Christoffel symbols in S, c and τ; M in M q̈ and τ), converted once
/// ([`ProductForms`]); the notations are those of [`Expression::of_expr`], built only
/// where the run prints them ([`crate::report::printed`]; the others empty).
struct Printer {
    forms: ProductForms,
    set: NotationSet,
}

impl Default for Printer {
    fn default() -> Printer {
        Printer {
            forms: ProductForms::default(),
            set: crate::report::printed(),
        }
    }
}

impl Printer {
    /// The expression `e` in the printed notations and the number of terms printed.
    fn counted(&mut self, e: &Expr) -> (Expression, usize) {
        let opts = TextOptions::default();
        let n = to_notations_only(e, &opts, trig_form(), self.set, &mut self.forms);
        let expression = Expression {
            text: n.text,
            infix: n.infix,
            latex: n.latex,
        };
        (expression, n.terms)
    }

    fn expression(&mut self, e: &Expr) -> Expression {
        self.counted(e).0
    }
}

fn ratfun_expression(r: &RatFun) -> Expression {
    Expression {
        text: r.to_text(),
        infix: r.to_infix(),
        latex: r.to_latex(),
    }
}

fn expr_vector(v: &[Expr], pr: &mut Printer) -> Value {
    Value::ExprVector(v.iter().map(|e| pr.expression(e)).collect())
}

/// A matrix of expressions; an entry equal to its transposed one (M, the Christoffel
/// matrices) reuses that entry's print.
fn expr_matrix(m: &[Vec<Expr>], pr: &mut Printer) -> Value {
    counted_matrix(m, pr).0
}

/// [`expr_matrix`] and the number of printed terms of each entry.
fn counted_matrix(m: &[Vec<Expr>], pr: &mut Printer) -> (Value, Vec<Vec<usize>>) {
    let mut rows: Vec<Vec<(Expression, usize)>> = Vec::with_capacity(m.len());
    for (i, r) in m.iter().enumerate() {
        let mut row = Vec::with_capacity(r.len());
        for (j, e) in r.iter().enumerate() {
            let mirror = (j < i && j < rows.len() && i < m[j].len() && m[j][i] == *e)
                .then(|| rows[j][i].clone());
            row.push(mirror.unwrap_or_else(|| pr.counted(e)));
        }
        rows.push(row);
    }
    let counts = rows
        .iter()
        .map(|r| r.iter().map(|x| x.1).collect())
        .collect();
    let value = rows
        .into_iter()
        .map(|r| r.into_iter().map(|x| x.0).collect())
        .collect();
    (Value::ExprMatrix(value), counts)
}

/// Pushes the matrix `m` with its printed terms per entry (JSON `terms`) and a note on
/// its size.
fn push_counted_matrix(s: &mut Section, key: &str, label: &str, m: &[Vec<Expr>], pr: &mut Printer) {
    let (value, counts) = counted_matrix(m, pr);
    let harmonic: Vec<Vec<usize>> = m
        .iter()
        .map(|r| r.iter().map(Expr::len).collect())
        .collect();
    s.notes.push(size_note(label, &counts, &harmonic, "; "));
    s.push(key, label, value).terms(TermCounts::Matrix(counts));
}

/// Pushes the vector `v` with its printed terms per entry (JSON `terms`) and a note on
/// its size.
fn push_counted_vector(s: &mut Section, key: &str, label: &str, v: &[Expr], pr: &mut Printer) {
    let (value, counts): (Vec<Expression>, Vec<usize>) = v.iter().map(|e| pr.counted(e)).unzip();
    let harmonic: Vec<usize> = v.iter().map(Expr::len).collect();
    s.notes.push(size_note(
        label,
        std::slice::from_ref(&counts),
        &[harmonic],
        ", ",
    ));
    s.push(key, label, Value::ExprVector(value))
        .terms(TermCounts::Vector(counts));
}

/// `Terms per entry of M(q) as printed: 3 2; 2 1 (harmonic form: 5 3; 3 1).` (rows
/// joined by `rows`; the harmonic form's counts only where they differ).
fn size_note(label: &str, printed: &[Vec<usize>], harmonic: &[Vec<usize>], rows: &str) -> String {
    let join = |m: &[Vec<usize>]| {
        m.iter()
            .map(|r| r.iter().map(usize::to_string).collect::<Vec<_>>().join(" "))
            .collect::<Vec<_>>()
            .join(rows)
    };
    let (p, h) = (join(printed), join(harmonic));
    let sum = |m: &[Vec<usize>]| m.iter().flatten().sum::<usize>();
    if p == h {
        format!("Terms per entry of {label}: {p} ({} in all).", sum(printed))
    } else {
        format!(
            "Terms per entry of {label} as printed: {p} ({} in all); in the harmonic form \
             (--trig harmonic): {h} ({} in all).",
            sum(printed),
            sum(harmonic)
        )
    }
}

/// The notes on the derivation: the coefficient domain and the notation.
fn derivation_notes(floating: bool, revolute: &[bool]) -> Vec<String> {
    let mut notes = Vec::new();
    if floating {
        notes.push(FLOATING_NOTE.into());
    }
    let form = match crate::symbolic::trig_form() {
        TrigForm::Harmonic => "sums of harmonics",
        TrigForm::Auto => {
            "sums of harmonics, or of products of their factors where that has fewer terms"
        }
        TrigForm::Product => "sums of products",
    };
    notes.push(format!(
        "{} symbolic derivation (Lagrange): every entry prints as {form} (--trig): {} × \
         monomial × cos/sin of sums of joint angles (c124 = cos(q1 + q2 + q4), \
         s12 = sin(q1 + q2)), products with every s² written 1 − c²; qd_i = q̇_i, \
         qdd_i = q̈_i. Joints: {}.",
        if floating { "Floating-point" } else { "Exact" },
        if floating { "number" } else { "rational" },
        revolute
            .iter()
            .map(|r| if *r { 'R' } else { 'P' })
            .collect::<String>()
    ));
    notes
}

/// q = T θ and the generalized forces u = T⁻ᵀ u_θ of the absolute coordinates.
fn coordinates_section(chain: &SymChain) -> Section {
    let t = exact::coordinate_map(chain);
    let n = t.len();
    // T is unit lower-triangular: its inverse by forward substitution, exactly.
    let mut inv = vec![vec![0i64; n]; n];
    for col in 0..n {
        for i in 0..n {
            let mut x = if i == col { 1 } else { 0 };
            for k in 0..i {
                x -= t[i][k] * inv[k][col];
            }
            inv[i][col] = x;
        }
    }
    let to_f = |m: &Vec<Vec<i64>>| -> Vec<Vec<f64>> {
        m.iter()
            .map(|r| r.iter().map(|&x| x as f64).collect())
            .collect()
    };
    let inv_t: Vec<Vec<i64>> = (0..n)
        .map(|i| (0..n).map(|j| inv[j][i]).collect())
        .collect();
    let mut s = Section::new(
        "coordinates",
        "Absolute link angles q = T θ (θ: joint angles)",
    );
    s.push("T", "T (q = T θ)", Value::Matrix(to_f(&t)));
    s.push(
        "T_inv_T",
        "T⁻ᵀ: generalized forces u = T⁻ᵀ u_θ of the motor torques u_θ",
        Value::Matrix(to_f(&inv_t)),
    );
    s.notes.push(
        "The motor torques that realize the generalized forces u are u_θ = Tᵀ u (equal power \
         q̇ᵀ u = θ̇ᵀ u_θ)."
            .into(),
    );
    s
}

/// The vector `v / den` (a rational centre of mass, or that of a link with a payload).
fn over(v: &[Expr], den: &Expr, pr: &mut Printer) -> Value {
    if den.as_constant().is_some_and(|c| c.is_one()) {
        return expr_vector(v, pr);
    }
    Value::ExprVector(
        v.iter()
            .map(|x| match RatFun::new(x.clone(), den.clone()) {
                Ok(r) => match r.as_expr() {
                    Some(e) => pr.expression(e),
                    None => ratfun_expression(&r),
                },
                Err(_) => pr.expression(x),
            })
            .collect(),
    )
}

fn kinematics_section(chain: &SymChain, model: &Model, pr: &mut Printer) -> Section {
    let mut s = Section::new("kinematics", "Kinematics of the centres of mass");
    let dims = if chain.planar { 2 } else { 3 };
    for (i, l) in model.links.iter().enumerate() {
        let i = i + 1;
        s.push(
            &format!("p_c{i}"),
            &format!("p_c{i}(q)"),
            over(&l.p_c[..dims], &l.com_den, pr),
        );
        s.push(
            &format!("v_c{i}"),
            &format!("v_c{i}(q, q̇)"),
            over(&l.v_c[..dims], &l.com_den, pr),
        );
        if chain.planar {
            s.push(
                &format!("omega{i}"),
                &format!("ω_{i}"),
                Value::Expr(pr.expression(&l.omega[2])),
            );
        } else {
            s.push(
                &format!("omega{i}"),
                &format!("ω_{i}"),
                expr_vector(&l.omega, pr),
            );
        }
    }
    s
}

fn energy_section(model: &Model, pr: &mut Printer) -> Section {
    let mut s = Section::new("energy", "Kinetic and potential energy");
    for (i, t) in model.kinetic.iter().enumerate() {
        s.push(
            &format!("T{}", i + 1),
            &format!("T_{}", i + 1),
            Value::Expr(pr.expression(t)),
        )
        .unit("J");
    }
    for (i, u) in model.potential.iter().enumerate() {
        s.push(
            &format!("U{}", i + 1),
            &format!("U_{}", i + 1),
            Value::Expr(pr.expression(u)),
        )
        .unit("J");
    }
    let u = model.potential.iter().fold(Expr::zero(), |a, x| a + x);
    s.push("U", "U(q)", Value::Expr(pr.expression(&u)))
        .unit("J");
    s
}

fn coriolis_section(model: &Model, christoffel: bool, pr: &mut Printer) -> Section {
    let mut s = Section::new(
        "coriolis",
        "Coriolis and centrifugal terms c(q, q̇) = S(q, q̇) q̇",
    );
    if christoffel {
        for i in 0..model.n {
            s.push(
                &format!("C{}", i + 1),
                &format!("C_{}(q)  (c_{} = q̇ᵀ C_{} q̇)", i + 1, i + 1, i + 1),
                expr_matrix(model.christoffel_matrix(i), pr),
            );
        }
    }
    push_counted_vector(&mut s, "c", "c(q, q̇)", &model.c, pr);
    s.push("S", "S(q, q̇)", expr_matrix(&model.s, pr));
    s.push(
        "skew",
        "Ṁ − 2S skew-symmetric (exact)",
        Value::Bool(model.skew_symmetric()),
    );
    s
}

/// The items of one parametrization (`p_M`, `a_M`, `Y_M`, `rest_M`, `verified_M`; no
/// suffix for τ).
fn push_parametrization(
    s: &mut Section,
    p: &Parametrization,
    suffix: &str,
    label: &str,
    what: &str,
    pr: &mut Printer,
) {
    let key = |name: &str| {
        if suffix.is_empty() {
            name.to_string()
        } else {
            format!("{name}_{suffix}")
        }
    };
    let (a, y) = (key("a"), key("Y"));
    s.push(
        &key("p"),
        &format!("number of coefficients of {what}"),
        Value::Int(p.coefficients.len() as i64),
    );
    s.push(&a, &a, expr_vector(&p.coefficients, pr));
    s.push(&y, &format!("{y}  ({label})"), expr_matrix(&p.y, pr));
    if p.rest.iter().any(|e| !e.is_zero()) {
        s.push(
            &key("rest"),
            &format!("part of {what} without dynamic parameters"),
            expr_vector(&p.rest, pr),
        );
    }
    s.push(
        &key("verified"),
        &format!("{what} = {y} {a} verified exactly"),
        Value::Bool(p.verified),
    );
}

/// The note of a model derived in floating point.
const FLOATING_NOTE: &str = "Coefficients in floating point (f64): the exact fractions of \
     the decimal data or generic angles grew too long, so every coefficient is a double and \
     a sum whose magnitude is at most 1e-12 of its largest operand counts as zero. Data \
     given as integers, fractions or multiples of pi/12 are derived exactly.";

fn method_text(m: &Method) -> String {
    match m {
        Method::Triangular => "triangular elimination (complete)".to_string(),
        Method::Multistart(k) => format!(
            "multistart Newton from {k} starts (no triangular form; isolated solutions may be missed)"
        ),
        Method::NoClosedForm => {
            "no closed form: the equations do not triangularize with symbolic parameters \
             (give the symbols values for a numeric solution)"
                .to_string()
        }
    }
}

/// `count`, `q_e` and the table of the solutions.
fn push_solutions(s: &mut Section, e: &equilibria::Equilibria, n: usize, numeric: bool) {
    s.push(
        "count",
        "number of equilibria",
        Value::Int(e.solutions.len() as i64),
    );
    let has_free = e.solutions.iter().flatten().any(|v| *v == JointValue::Free);
    let exact_rows = e.solutions.iter().flatten().all(JointValue::is_finite);
    if numeric && !has_free && exact_rows {
        s.push(
            "q_e",
            "q_e (one row per equilibrium)",
            Value::Matrix(
                e.solutions
                    .iter()
                    .map(|r| r.iter().map(JointValue::to_f64).collect())
                    .collect(),
            ),
        );
    } else if !has_free {
        s.push(
            "q_e",
            "q_e (one row per equilibrium)",
            Value::ExprMatrix(
                e.solutions
                    .iter()
                    .map(|r| r.iter().map(joint_expression).collect())
                    .collect(),
            ),
        );
    }
    let mut t = Table {
        id: "solutions".into(),
        title: "Equilibria".into(),
        columns: std::iter::once("#".to_string())
            .chain((1..=n).map(|j| format!("q{j}")))
            .collect(),
        rows: Vec::new(),
    };
    for (k, r) in e.solutions.iter().enumerate() {
        let mut row = vec![Cell::Text((k + 1).to_string())];
        row.extend(r.iter().map(|v| joint_cell(v, numeric)));
        t.rows.push(row);
    }
    s.tables.push(t);
}

fn joint_cell(v: &JointValue, numeric: bool) -> Cell {
    match v {
        JointValue::Float(x) => Cell::Num(*x),
        JointValue::Angle(a) if !a.rest.is_zero() => Cell::Num(a.to_f64()),
        JointValue::Length(_) if numeric && v.is_finite() => Cell::Num(v.to_f64()),
        JointValue::Free => Cell::Text("any".into()),
        other => Cell::Text(joint_expression(other).text),
    }
}

fn steps_table(steps: &[equilibria::Step]) -> Table {
    let mut t = Table {
        id: "steps".into(),
        title: "Triangular elimination (each step after substituting the previous ones)".into(),
        columns: vec!["equation".into(), "solved for".into(), "values".into()],
        rows: Vec::new(),
    };
    for st in steps {
        t.rows.push(vec![
            Cell::Text(st.equation.clone()),
            Cell::Text(st.unknown.clone()),
            Cell::Text(st.values.join(", ")),
        ]);
    }
    t
}

fn equilibria_notes(s: &mut Section, e: &equilibria::Equilibria, numeric: bool) {
    if numeric {
        s.notes
            .push("Numeric parameters: the declared symbol values are substituted in g(q).".into());
    }
    if !e.assumptions.is_empty() {
        s.notes
            .push(format!("Assumed non-zero: {}.", e.assumptions.join("; ")));
    }
    if !e.conditions.is_empty() {
        s.notes.push(format!(
            "These equilibria exist where {}.",
            e.conditions.join(" and ")
        ));
    }
    if e.identically_zero {
        s.notes
            .push("g(q) ≡ 0: every configuration is an equilibrium.".into());
    } else if e.continuum {
        s.notes.push("Some equilibria are not isolated (a joint is free, or the Jacobian of g is singular there).".into());
    }
}

fn joint_expression(v: &JointValue) -> Expression {
    match v {
        JointValue::Angle(a) => Expression {
            text: equilibria::angle_text(a),
            infix: equilibria::angle_infix(a),
            latex: equilibria::angle_latex(a),
        },
        JointValue::Length(r) => ratfun_expression(r),
        JointValue::Float(x) => Expression {
            text: format!("{x}"),
            infix: format!("{x:?}"),
            latex: format!("{x}"),
        },
        JointValue::Formula(f) => Expression {
            text: f.text.clone(),
            infix: f.infix.clone(),
            latex: f.latex.clone(),
        },
        JointValue::Free => Expression {
            text: "any".into(),
            infix: "any".into(),
            latex: "\\text{any}".into(),
        },
    }
}
