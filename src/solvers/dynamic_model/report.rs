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
use crate::symbolic::process;
use crate::symbolic::product::ProductForms;
use crate::symbolic::{trig_form, Expr, RatFun, TextOptions, TrigForm};
use num_traits::Zero;
use rayon::prelude::*;
use std::collections::{BTreeSet, HashMap};

/// The report of a robot's model.
pub fn robot(input: &RobotInput, out: &Output) -> Report {
    robot_in(input, out, crate::report::printed(), PARALLEL_TERMS)
}

/// [`robot`] with the notations `set`, its entries printed ahead in parallel when they
/// hold at least `parallel_from` terms ([`Printer::prepare`]).
fn robot_in(input: &RobotInput, out: &Output, set: NotationSet, parallel_from: usize) -> Report {
    let model = &out.model;
    let mut report = Report::default();
    let pr = &mut Printer::new(set);
    // Ṁ − 2S skew is decided beside the printing.
    let skew = pr.prepare(plan(input, out), parallel_from, || model.skew_symmetric());
    report
        .sections
        .push(kinematics_section(&input.chain, model, pr));
    report.sections.push(energy_section(model, pr));
    report
        .sections
        .push(inertia_section(model, "Inertia matrix", pr));
    report
        .sections
        .push(coriolis_section(model, input.options.christoffel, skew, pr));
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
    debug_assert!(
        pr.ready.is_empty(),
        "an entry printed ahead is not in the report"
    );
    report
}

/// The report of a given M(q).
pub fn given(input: &GivenInput, out: &Output) -> Report {
    let model = &out.model;
    let mut report = Report::default();
    let pr = &mut Printer::new(crate::report::printed());
    report
        .sections
        .push(inertia_section(model, "Inertia matrix (given)", pr));
    if let Some(d) = &out.definiteness {
        report.sections.push(definiteness_section(d, pr));
    }
    let skew = model.skew_symmetric();
    report
        .sections
        .push(coriolis_section(model, input.options.christoffel, skew, pr));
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
/// where the run prints them ([`crate::report::printed`]; the others empty). A large
/// report's entries are printed ahead, in parallel ([`Printer::prepare`]).
struct Printer {
    forms: ProductForms,
    set: NotationSet,
    /// The notations printed ahead, by the address of their expression (which the
    /// report borrows, unchanged, until it is built).
    ready: HashMap<usize, (Expression, usize)>,
}

/// The fewest terms (harmonic form, summed over the planned entries) for which a
/// report prints its entries in parallel: below it (every shipped problem file) one
/// thread prints them with one cache, so a batch's per-file work does not grow.
const PARALLEL_TERMS: usize = 100_000;

impl Printer {
    fn new(set: NotationSet) -> Printer {
        Printer {
            forms: ProductForms::default(),
            set,
            ready: HashMap::new(),
        }
    }

    /// Prints the entries of `groups` ahead when they hold at least `parallel_from`
    /// terms: one task per group (rayon, largest first), each with its own
    /// [`ProductForms`] (the entries of a group share their pieces), and `beside` as
    /// one more task; returns what `beside` returns (run alone otherwise). A cache
    /// returns what [`crate::symbolic::product::ProductForm::of`] returns, so each
    /// notation is the string the sequential printer builds.
    fn prepare<T: Send>(
        &mut self,
        mut groups: Vec<Vec<&Expr>>,
        parallel_from: usize,
        beside: impl FnOnce() -> T + Send,
    ) -> T {
        let size = |g: &Vec<&Expr>| g.iter().map(|e| e.len()).sum::<usize>();
        // One thread (`--jobs 1`, or a batch's pool of one) prints them in order.
        if !process::split(groups.iter().map(size).sum(), parallel_from) {
            return beside();
        }
        groups.sort_by_cached_key(|g| std::cmp::Reverse(size(g)));
        let set = self.set;
        let (t, printed) = rayon::join(beside, || {
            groups
                .par_iter()
                .with_max_len(1)
                .map(|g| {
                    let mut forms = ProductForms::default();
                    let at = |e: &Expr| e as *const Expr as usize;
                    (g.iter())
                        .map(|e| (at(e), counted_with(e, set, &mut forms)))
                        .collect::<Vec<_>>()
                })
                .collect::<Vec<_>>()
        });
        self.ready.extend(printed.into_iter().flatten());
        t
    }

    /// The expression `e` in the printed notations and the number of terms printed.
    fn counted(&mut self, e: &Expr) -> (Expression, usize) {
        match self.ready.remove(&(e as *const Expr as usize)) {
            Some(ready) => ready,
            None => counted_with(e, self.set, &mut self.forms),
        }
    }

    fn expression(&mut self, e: &Expr) -> Expression {
        self.counted(e).0
    }
}

/// `e` in the notations `set` (the product forms through `forms`) and the number of
/// terms printed.
fn counted_with(e: &Expr, set: NotationSet, forms: &mut ProductForms) -> (Expression, usize) {
    let n = to_notations_only(e, &TextOptions::default(), trig_form(), set, forms);
    let expression = Expression {
        text: n.text,
        infix: n.infix,
        latex: n.latex,
    };
    (expression, n.terms)
}

/// The entries of a robot's report in groups that share pieces: per link its
/// kinematics and energies; per row i of the model M_ij (j ≥ i), C_i, S_i·, c_i, g_i
/// and the entries i of the parametrizations (M q̈, g, τ and their Y). An entry left
/// out (a mirrored one, a quotient) prints in the report's order as before.
fn plan<'o>(input: &RobotInput, out: &'o Output) -> Vec<Vec<&'o Expr>> {
    let model = &out.model;
    let dims = if input.chain.planar { 2 } else { 3 };
    let mut groups: Vec<Vec<&Expr>> = Vec::new();
    for (i, l) in model.links.iter().enumerate() {
        let mut g: Vec<&Expr> = Vec::new();
        if l.com_den.as_constant().is_some_and(|c| c.is_one()) {
            g.extend(l.p_c[..dims].iter().chain(&l.v_c[..dims]));
        }
        g.extend(if input.chain.planar {
            &l.omega[2..3]
        } else {
            &l.omega[..]
        });
        g.extend(
            model
                .kinetic
                .get(i)
                .into_iter()
                .chain(model.potential.get(i)),
        );
        groups.push(g);
    }
    for i in 0..model.n {
        let mut g: Vec<&Expr> = Vec::new();
        g.extend(unmirrored(&model.m, i));
        g.extend(model.g.get(i));
        if input.options.christoffel {
            let ci = model.christoffel_matrix(i);
            g.extend((0..ci.len()).flat_map(|j| unmirrored(ci, j)));
        }
        g.extend(unmirrored(&model.s, i));
        g.extend(model.c.get(i));
        if let Some(Ok(p)) = &out.parametrizations {
            for p in [&p.m, &p.g, &p.tau] {
                g.extend(p.rest.get(i).into_iter().filter(|e| !e.is_zero()));
                g.extend(unmirrored(&p.y, i));
            }
        }
        groups.push(g);
    }
    groups
}

/// The entries of row i of `m` that [`counted_matrix`] prints (not those equal to
/// their transposed one, which reuse its print).
fn unmirrored(m: &[Vec<Expr>], i: usize) -> impl Iterator<Item = &Expr> {
    let row = m.get(i).map_or(&[][..], |r| &r[..]);
    row.iter()
        .enumerate()
        .filter(move |&(j, e)| !(j < i && i < m[j].len() && m[j][i] == *e))
        .map(|(_, e)| e)
}

fn ratfun_expression(r: &RatFun) -> Expression {
    Expression::of_ratfun(r)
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

/// The Coriolis section; `skew`: whether Ṁ − 2S is skew-symmetric.
fn coriolis_section(model: &Model, christoffel: bool, skew: bool, pr: &mut Printer) -> Section {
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
    s.push("skew", "Ṁ − 2S skew-symmetric (exact)", Value::Bool(skew));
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

#[cfg(test)]
mod tests {
    use super::super::{compute, input};
    use super::*;

    /// The robot report of the problem `text`, printed ahead in parallel (every entry)
    /// and in order on one thread; `None` for a given M or a file that does not solve.
    fn both(file: &str, text: &str) -> Option<(Report, Report)> {
        let problem = crate::problem::parse_str(file, text).ok()?;
        let input::ModelInput::Robot(input) = input::read(&problem).ok()? else {
            return None;
        };
        let out = compute::robot(&input).ok()?;
        let all = NotationSet::ALL;
        Some((
            robot_in(&input, &out, all, 0),
            robot_in(&input, &out, all, usize::MAX),
        ))
    }

    /// A small deterministic generator (64-bit LCG, high bits).
    struct Lcg(u64);

    impl Lcg {
        fn below(&mut self, n: u64) -> u64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 33) % n
        }

        /// A decimal with three digits in [lo, lo + span).
        fn decimal(&mut self, lo: f64, span: f64) -> String {
            format!("{}", lo + (self.below(1000) as f64) * span / 1000.0)
        }
    }

    /// A random numeric DH arm of `n` joints (R or P, exact constant angles, 3-digit
    /// decimals, sometimes a symbolic mass), as a problem file.
    fn random_dh(rng: &mut Lcg, n: usize) -> String {
        const ANGLES: [&str; 5] = ["0", "\"pi/2\"", "\"-pi/2\"", "\"pi/3\"", "\"pi\""];
        let mut links = Vec::new();
        for i in 1..=n {
            let joint = if rng.below(4) == 0 { "P" } else { "R" };
            let alpha = ANGLES[rng.below(5) as usize];
            let (a, d) = (rng.decimal(0.0, 0.5), rng.decimal(-0.3, 0.6));
            let mass = match rng.below(3) {
                0 => format!("\"m{i}\""),
                _ => rng.decimal(0.5, 4.0),
            };
            let com: Vec<String> = (0..3).map(|_| rng.decimal(-0.1, 0.2)).collect();
            let inertia: Vec<String> = (0..3).map(|_| rng.decimal(0.01, 0.1)).collect();
            links.push(format!(
                "{{ joint = \"{joint}\", a = {a}, alpha = {alpha}, d = {d}, mass = {mass}, \
                 com = [{}], inertia = [{}] }}",
                com.join(", "),
                inertia.join(", ")
            ));
        }
        let convention = ["standard", "modified"][rng.below(2) as usize];
        let symbols: String = (1..=n).map(|i| format!("m{i} = \"a mass\"\n")).collect();
        format!(
            "solver = \"dynamic_model\"\n[symbols]\n{symbols}[robot]\ntype = \"dh\"\n\
             convention = \"{convention}\"\ngravity = [0, 0, -9.81]\nlinks = [\n{}\n]\n",
            links.join(",\n")
        )
    }

    #[test]
    fn parallel_reports_equal_the_sequential_ones_on_random_arms() {
        let mut rng = Lcg(14);
        let mut solved = 0;
        for k in 0..16 {
            let text = random_dh(&mut rng, 2 + k % 3);
            if let Some((parallel, sequential)) = both("random.toml", &text) {
                assert!(parallel == sequential, "parallel print differs:\n{text}");
                solved += 1;
            }
        }
        assert!(solved >= 12, "only {solved} of 16 random arms solved");
    }

    #[test]
    fn parallel_reports_equal_the_sequential_ones_on_the_shipped_files() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/problems");
        let mut robots = 0;
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            let text = std::fs::read_to_string(&path).unwrap();
            if !text.contains("solver = \"dynamic_model\"") {
                continue;
            }
            let name = path.display().to_string();
            if let Some((parallel, sequential)) = both(&name, &text) {
                assert!(parallel == sequential, "parallel print differs: {name}");
                robots += 1;
            }
        }
        assert!(robots >= 20, "only {robots} shipped robots");
    }
}
