//! `solver = "dynamic_model"`: the exact symbolic dynamic model of a planar or DH
//! chain (kinetic and potential energy of each link, M(q), Christoffel symbols,
//! c(q, q̇) = S(q, q̇) q̇ with Ṁ − 2S skew-symmetric, g(q)), its minimal linear
//! parametrizations M q̈ = Y_M a_M, g = Y_g a_g, τ = Y a, and the open-loop equilibria
//! g(q) = 0, numeric or in closed form.
//!
//! The symbols of the problem file stay symbols (a declared value is used only where a
//! number is needed: the equilibria of a fully numeric model). Joint variables are
//! `q1..qn`, velocities `qd1..qdn`, accelerations `qdd1..qddn`.
//! See: Robotics 2, 4 Feb 2021, Ex. 1.

#![allow(clippy::needless_range_loop)] // index loops over 3×3 inertia entries

pub mod equilibria;
pub mod given;

use crate::algorithms::lagrange::{self, derive, Model};
use crate::algorithms::parametrization::{self, Parametrization};
use crate::error::InputError;
use crate::model::exact::{self, SymChain};
use crate::model::JointKind;
use crate::problem::robot::exact::{over_budget, sym_chain, Conv, MODEL_HINT};
use crate::problem::robot::RobotSection;
use crate::problem::{Bound, Env, Num, Problem};
use crate::report::{Cell, Expression, Report, Section, Table, Value};
use crate::symbolic::{to_expr, to_notations, Expr, RatFun};
use crate::symbolic::{Budget, Symbols, Var};
use equilibria::{JointValue, Method, Mode};
use num_traits::Zero;
use std::collections::{BTreeSet, HashMap};

/// The largest chain the solver accepts (expressions grow quickly with n).
pub const MAX_JOINTS: usize = 7;

/// An expression in the report's three notations.
pub fn expression(e: &Expr) -> Expression {
    let n = to_notations(e);
    Expression {
        text: n.text,
        infix: n.infix,
        latex: n.latex,
    }
}

fn ratfun_expression(r: &RatFun) -> Expression {
    Expression {
        text: r.to_text(),
        infix: r.to_infix(),
        latex: r.to_latex(),
    }
}

fn expr_vector(v: &[Expr]) -> Value {
    Value::ExprVector(v.iter().map(expression).collect())
}

/// A matrix of expressions; an entry equal to its transposed one (M, the Christoffel
/// matrices) reuses that entry's print.
fn expr_matrix(m: &[Vec<Expr>]) -> Value {
    let mut rows: Vec<Vec<Expression>> = Vec::with_capacity(m.len());
    for (i, r) in m.iter().enumerate() {
        let mut row = Vec::with_capacity(r.len());
        for (j, e) in r.iter().enumerate() {
            let mirror = (j < i && j < rows.len() && i < m[j].len() && m[j][i] == *e)
                .then(|| rows[j][i].clone());
            row.push(mirror.unwrap_or_else(|| expression(e)));
        }
        rows.push(row);
    }
    Value::ExprMatrix(rows)
}

/// Symbols of the geometric keys and gravity: the default known symbols.
fn geometric_symbols(r: &RobotSection) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut add = |n: &Option<Num>| {
        if let Some(ast) = n.as_ref().and_then(|n| n.ast().ok()) {
            out.extend(ast.symbols());
        }
    };
    for l in r.links.get_ref() {
        let l = l.get_ref();
        add(&l.length);
        add(&l.a);
        add(&l.d);
    }
    for n in r.gravity.get_ref() {
        add(&Some(n.clone()));
    }
    out
}

/// Exact values of the symbols that have one (values may use other symbols).
fn symbol_values(problem: &Problem) -> Result<HashMap<Var, Expr>, InputError> {
    let declared: BTreeSet<String> = problem.symbols.iter().map(|s| s.name.clone()).collect();
    let sy = Symbols {
        params: Some(declared),
        ..Default::default()
    };
    let mut raw: HashMap<Var, Expr> = HashMap::new();
    for s in &problem.symbols {
        if let Some(n) = &s.value {
            let key = format!("symbols.{}.value", s.name);
            let ast = n
                .ast()
                .map_err(|m| problem.error(&key, n.span.clone(), m, None))?;
            let e = to_expr(&ast, &sy).map_err(|m| {
                problem.error(
                    &key,
                    n.span.clone(),
                    format!("no exact value: {m}"),
                    Some("give the value as a number or an expression of numbers".into()),
                )
            })?;
            raw.insert(Var::param(&s.name), e);
        }
    }
    // Resolve values that use other symbols (Env::new already rejected cycles).
    let mut out = raw.clone();
    for _ in 0..raw.len() {
        let snapshot = out.clone();
        for e in out.values_mut() {
            for v in e.vars() {
                if let Some(by) = snapshot.get(&v) {
                    *e = e.subst(v, by).expect("parameters are polynomial");
                }
            }
        }
    }
    Ok(out)
}

/// Runs the solver.
pub fn solve(problem: &Problem) -> anyhow::Result<Report> {
    problem.reject_unused(&["robot", "dynamic_model"])?;
    let opts = problem.doc.dynamic_model.as_ref();
    if let Some(m) = opts.and_then(|o| o.inertia.as_ref()) {
        if problem.doc.robot.is_some() {
            return Err(problem
                .error(
                    "dynamic_model.inertia",
                    m.span(),
                    "a given inertia matrix and a [robot] exclude each other",
                    Some(
                        "remove `inertia` to derive M(q) from the robot, or remove [robot]".into(),
                    ),
                )
                .into());
        }
        return solve_given(problem, m);
    }
    let r = problem.require(&problem.doc.robot, "robot")?;
    for s in &problem.symbols {
        let as_joint = Symbols::default().var(&s.name).map(|v| v.is_joint());
        if as_joint == Ok(true) {
            return Err(problem
                .error(
                    &format!("symbols.{}", s.name),
                    0..0,
                    format!("`{}` is the name of a joint variable", s.name),
                    Some("q1.., qd1.., qdd1.. are the joint positions, velocities and accelerations; rename the symbol".into()),
                )
                .into());
        }
    }
    let n = r.links.get_ref().len();
    if n > MAX_JOINTS {
        return Err(problem
            .error(
                "robot.links",
                r.links.span(),
                format!("the symbolic model takes up to {MAX_JOINTS} joints, this robot has {n}"),
                Some("split the chain or use a numeric solver".into()),
            )
            .into());
    }
    let mut chain = sym_chain(problem, r)?;
    let absolute = read_coordinates(problem, opts, chain.planar)?;
    if absolute {
        exact::use_absolute_coordinates(&mut chain);
    }
    let friction = read_friction(problem, opts, n)?;
    let (model, floating) = derive(&mut chain).map_err(|e| over_budget(e, MODEL_HINT))?;
    let revolute: Vec<bool> = chain
        .joints
        .iter()
        .map(|j| j.kind == JointKind::Revolute)
        .collect();

    // Known and dynamic symbols.
    let declared: BTreeSet<String> = problem.symbols.iter().map(|s| s.name.clone()).collect();
    let known: BTreeSet<String> = match opts.and_then(|o| o.known.as_ref()) {
        Some(k) => {
            let mut out = BTreeSet::new();
            for name in k.get_ref() {
                if !declared.contains(name.get_ref()) {
                    return Err(problem
                        .error(
                            "dynamic_model.known",
                            name.span(),
                            format!("`{}` is not a declared symbol", name.get_ref()),
                            Some(format!(
                                "list symbols of [symbols] ({})",
                                declared.iter().cloned().collect::<Vec<_>>().join(", ")
                            )),
                        )
                        .into());
                }
                out.insert(name.get_ref().clone());
            }
            out
        }
        None => geometric_symbols(r),
    };
    let limits = read_limits(problem, opts, &revolute)?;

    let mut report = Report::default();
    report.sections.push(kinematics_section(&chain, &model));
    report.sections.push(energy_section(&model));
    let mut inertia = Section::new("inertia", "Inertia matrix");
    inertia.push("M", "M(q)", expr_matrix(&model.m));
    report.sections.push(inertia);
    report.sections.push(coriolis_section(
        &model,
        opts.and_then(|o| o.christoffel).unwrap_or(true),
    ));
    let mut grav = Section::new("gravity", "Gravity vector g(q) = (∂U/∂q)ᵀ");
    grav.push("g", "g(q)", expr_vector(&model.g));
    report.sections.push(grav);
    let mut tau = model.tau();
    if let Some(f) = &friction {
        let mut s = Section::new("friction", "Viscous friction F_v q̇");
        s.push("f", "F_v q̇", expr_vector(f));
        report.sections.push(s);
        for (t, f) in tau.iter_mut().zip(f) {
            *t += f;
        }
    }
    if absolute {
        report.sections.push(coordinates_section(&chain));
    }
    if let Some(f) = opts.and_then(|o| o.factorizations.as_ref()) {
        report
            .sections
            .push(given::factorizations_section(problem, &model, f)?);
    }

    if opts.and_then(|o| o.parametrization).unwrap_or(true) {
        report
            .sections
            .push(parametrization_section(&model, &tau, &known)?);
    }
    if opts.and_then(|o| o.equilibria).unwrap_or(true) {
        let values = symbol_values(problem)?;
        report
            .sections
            .push(equilibria_section(&model, &revolute, &limits, &values)?);
    }
    report.notes.extend(derivation_notes(floating, &revolute));
    Ok(report)
}

/// The notes on the derivation: the coefficient domain and the notation.
fn derivation_notes(floating: bool, revolute: &[bool]) -> Vec<String> {
    let mut notes = Vec::new();
    if floating {
        notes.push(FLOATING_NOTE.into());
    }
    notes.push(format!(
        "{} symbolic derivation (Lagrange): every entry is in canonical form (sums of \
         {} × monomial × cos/sin of joint-angle combinations); c124 = cos(q1 + q2 + q4), \
         s12 = sin(q1 + q2); qd_i = q̇_i, qdd_i = q̈_i. Joints: {}.",
        if floating { "Floating-point" } else { "Exact" },
        if floating { "number" } else { "rational" },
        revolute
            .iter()
            .map(|r| if *r { 'R' } else { 'P' })
            .collect::<String>()
    ));
    notes
}

/// The solver on a given inertia matrix: c, S, skew-symmetry, definiteness, given
/// factorizations, and the parametrization of M q̈ and τ = M q̈ + c (+ F_v q̇).
fn solve_given(problem: &Problem, m: &crate::problem::NumMat) -> anyhow::Result<Report> {
    let opts = problem.doc.dynamic_model.as_ref();
    // Keys that need a robot.
    for (key, set) in [
        ("coordinates", opts.is_some_and(|o| o.coordinates.is_some())),
        ("limits", opts.is_some_and(|o| o.limits.is_some())),
        (
            "equilibria",
            opts.is_some_and(|o| o.equilibria == Some(true)),
        ),
    ] {
        if set {
            return Err(problem
                .error(
                    &format!("dynamic_model.{key}"),
                    m.span(),
                    format!("`{key}` needs a [robot]: a given M(q) has no kinematics or gravity"),
                    Some(format!("remove `{key}`")),
                )
                .into());
        }
    }
    let mm = given::read_inertia(problem, m)?;
    let n = mm.len();
    let friction = read_friction(problem, opts, n)?;
    let model = lagrange::from_inertia(mm, vec![Expr::zero(); n]);
    let positive = crate::symbolic::sign::Assumptions::new(
        problem
            .symbols
            .iter()
            .filter(|s| s.positive)
            .map(|s| Var::param(&s.name)),
    );
    let mut report = Report::default();
    let mut inertia = Section::new("inertia", "Inertia matrix (given)");
    inertia.push("M", "M(q)", expr_matrix(&model.m));
    report.sections.push(inertia);
    report
        .sections
        .push(given::definiteness_section(&model.m, &positive));
    report.sections.push(coriolis_section(
        &model,
        opts.and_then(|o| o.christoffel).unwrap_or(true),
    ));
    if let Some(f) = opts.and_then(|o| o.factorizations.as_ref()) {
        report
            .sections
            .push(given::factorizations_section(problem, &model, f)?);
    }
    let mut tau = model.tau();
    if let Some(f) = &friction {
        let mut s = Section::new("friction", "Viscous friction F_v q̇");
        s.push("f", "F_v q̇", expr_vector(f));
        report.sections.push(s);
        for (t, f) in tau.iter_mut().zip(f) {
            *t += f;
        }
    }
    if opts.and_then(|o| o.parametrization).unwrap_or(true) {
        let declared: BTreeSet<String> = problem.symbols.iter().map(|s| s.name.clone()).collect();
        let mut known = BTreeSet::new();
        for name in opts
            .and_then(|o| o.known.as_ref())
            .map_or(&[][..], |k| k.get_ref())
        {
            if !declared.contains(name.get_ref()) {
                return Err(problem
                    .error(
                        "dynamic_model.known",
                        name.span(),
                        format!("`{}` is not a declared symbol", name.get_ref()),
                        Some("list symbols of [symbols]".into()),
                    )
                    .into());
            }
            known.insert(name.get_ref().clone());
        }
        report
            .sections
            .push(parametrization_section(&model, &tau, &known)?);
    }
    report.notes.push(
        "Given M(q): c_ijk = ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i), S_ij = Σ_k c_ijk q̇_k, \
         c = S q̇, exactly; no gravity (g = 0 in τ)."
            .into(),
    );
    Ok(report)
}

/// `coordinates`: true for absolute link angles (planar chains only).
fn read_coordinates(
    problem: &Problem,
    opts: Option<&crate::problem::DynamicModelSection>,
    planar: bool,
) -> Result<bool, InputError> {
    let Some(c) = opts.and_then(|o| o.coordinates.as_ref()) else {
        return Ok(false);
    };
    match c.get_ref().as_str() {
        "relative" => Ok(false),
        "absolute" if planar => Ok(true),
        "absolute" => Err(problem.error(
            "dynamic_model.coordinates",
            c.span(),
            "absolute link angles are defined for planar chains only",
            Some("use type = \"planar\" in [robot], or coordinates = \"relative\"".into()),
        )),
        other => Err(problem.error(
            "dynamic_model.coordinates",
            c.span(),
            format!("unknown coordinates `{other}`"),
            Some("use \"relative\" (joint angles) or \"absolute\" (link angles from x0)".into()),
        )),
    }
}

/// `friction`: F_v q̇ as exact expressions, one coefficient per joint.
fn read_friction(
    problem: &Problem,
    opts: Option<&crate::problem::DynamicModelSection>,
    n: usize,
) -> Result<Option<Vec<Expr>>, InputError> {
    let Some(f) = opts.and_then(|o| o.friction.as_ref()) else {
        return Ok(None);
    };
    let env = Env::new(problem, &|_| 1.0)?;
    env.vec(f, "dynamic_model.friction", Some(n))?;
    for (i, v) in f.get_ref().iter().enumerate() {
        // Decided under the declared signs for symbols, never at a probe number.
        let key = format!("dynamic_model.friction[{i}]");
        env.bounded(
            v,
            &key,
            "a viscous friction coefficient",
            Bound::NonNegative,
        )?;
    }
    let coeffs = Conv::new(problem).vec(f.get_ref(), "dynamic_model.friction")?;
    Ok(Some(
        coeffs
            .iter()
            .enumerate()
            .map(|(i, c)| c * &Expr::var(Var::qd(i as u16 + 1)))
            .collect(),
    ))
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

fn read_limits(
    problem: &Problem,
    opts: Option<&crate::problem::DynamicModelSection>,
    revolute: &[bool],
) -> Result<Vec<Option<(f64, f64)>>, InputError> {
    let mut out = vec![None; revolute.len()];
    let Some(l) = opts.and_then(|o| o.limits.as_ref()) else {
        return Ok(out);
    };
    let env = Env::new(problem, &|_| 1.0)?;
    for (name, v) in l.get_ref() {
        let key = format!("dynamic_model.limits.{name}");
        let j = Symbols::default()
            .var(name)
            .ok()
            .and_then(|v| v.joint_q())
            .map(|j| j as usize)
            .filter(|&j| j >= 1 && j <= revolute.len());
        let Some(j) = j else {
            return Err(problem.error(
                &key,
                l.span(),
                format!("`{name}` is not a joint variable of this robot"),
                Some(format!("use q1..q{}", revolute.len())),
            ));
        };
        if revolute[j - 1] {
            return Err(problem.error(
                &key,
                v.span(),
                format!("joint {j} is revolute: angles are reported in (−π, π]"),
                Some("give limits for prismatic joints only".into()),
            ));
        }
        let x = env.vec(v, &key, Some(2))?;
        if x[0] > x[1] {
            return Err(problem.error(
                &key,
                v.span(),
                format!("lower limit {} above upper limit {}", x[0], x[1]),
                Some("write [lower, upper]".into()),
            ));
        }
        out[j - 1] = Some((x[0], x[1]));
    }
    Ok(out)
}

/// The vector `v / den` (a rational centre of mass, or that of a link with a payload).
fn over(v: &[Expr], den: &Expr) -> Value {
    if den.as_constant().is_some_and(|c| c.is_one()) {
        return expr_vector(v);
    }
    Value::ExprVector(
        v.iter()
            .map(|x| match RatFun::new(x.clone(), den.clone()) {
                Ok(r) => match r.as_expr() {
                    Some(e) => expression(e),
                    None => ratfun_expression(&r),
                },
                Err(_) => expression(x),
            })
            .collect(),
    )
}

fn kinematics_section(chain: &SymChain, model: &Model) -> Section {
    let mut s = Section::new("kinematics", "Kinematics of the centres of mass");
    let dims = if chain.planar { 2 } else { 3 };
    for (i, l) in model.links.iter().enumerate() {
        let i = i + 1;
        s.push(
            &format!("p_c{i}"),
            &format!("p_c{i}(q)"),
            over(&l.p_c[..dims], &l.com_den),
        );
        s.push(
            &format!("v_c{i}"),
            &format!("v_c{i}(q, q̇)"),
            over(&l.v_c[..dims], &l.com_den),
        );
        if chain.planar {
            s.push(
                &format!("omega{i}"),
                &format!("ω_{i}"),
                Value::Expr(expression(&l.omega[2])),
            );
        } else {
            s.push(
                &format!("omega{i}"),
                &format!("ω_{i}"),
                expr_vector(&l.omega),
            );
        }
    }
    s
}

fn energy_section(model: &Model) -> Section {
    let mut s = Section::new("energy", "Kinetic and potential energy");
    for (i, t) in model.kinetic.iter().enumerate() {
        s.push(
            &format!("T{}", i + 1),
            &format!("T_{}", i + 1),
            Value::Expr(expression(t)),
        )
        .unit("J");
    }
    for (i, u) in model.potential.iter().enumerate() {
        s.push(
            &format!("U{}", i + 1),
            &format!("U_{}", i + 1),
            Value::Expr(expression(u)),
        )
        .unit("J");
    }
    let u = model.potential.iter().fold(Expr::zero(), |a, x| a + x);
    s.push("U", "U(q)", Value::Expr(expression(&u))).unit("J");
    s
}

fn coriolis_section(model: &Model, christoffel: bool) -> Section {
    let mut s = Section::new(
        "coriolis",
        "Coriolis and centrifugal terms c(q, q̇) = S(q, q̇) q̇",
    );
    if christoffel {
        for i in 0..model.n {
            s.push(
                &format!("C{}", i + 1),
                &format!("C_{}(q)  (c_{} = q̇ᵀ C_{} q̇)", i + 1, i + 1, i + 1),
                expr_matrix(model.christoffel_matrix(i)),
            );
        }
    }
    s.push("c", "c(q, q̇)", expr_vector(&model.c));
    s.push("S", "S(q, q̇)", expr_matrix(&model.s));
    s.push(
        "skew",
        "Ṁ − 2S skew-symmetric (exact)",
        Value::Bool(model.skew_symmetric()),
    );
    s
}

fn parametrization_section(
    model: &Model,
    tau: &[Expr],
    known: &BTreeSet<String>,
) -> anyhow::Result<Section> {
    let known_vars: Vec<Var> = known.iter().map(|k| Var::param(k)).collect();
    let mut s = Section::new("parametrization", "Linear parametrization");
    let known_text = if known.is_empty() {
        "none".to_string()
    } else {
        known.iter().cloned().collect::<Vec<_>>().join(", ")
    };
    let mut over_q = false;
    let budget = Budget::new("linear parametrization", parametrization::BUDGET);
    for (suffix, label, what, entries) in [
        ("M", "M(q) q̈ = Y_M(q, q̈) a_M", "M q̈", model.m_qdd()),
        ("g", "g(q) = Y_g(q) a_g", "g", model.g.clone()),
        ("", "τ = Y(q, q̇, q̈) a", "τ", tau.to_vec()),
    ] {
        let p = parametrization::parametrize_with_known(&entries, &known_vars, &budget)
            .map_err(|e| over_budget(e, PARAMETRIZATION_HINT))?;
        push_parametrization(&mut s, &p, suffix, label, what);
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
    Ok(s)
}

/// The items of one parametrization (`p_M`, `a_M`, `Y_M`, `rest_M`, `verified_M`; no
/// suffix for τ).
fn push_parametrization(
    s: &mut Section,
    p: &Parametrization,
    suffix: &str,
    label: &str,
    what: &str,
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
    s.push(&a, &a, expr_vector(&p.coefficients));
    s.push(&y, &format!("{y}  ({label})"), expr_matrix(&p.y));
    if p.rest.iter().any(|e| !e.is_zero()) {
        s.push(
            &key("rest"),
            &format!("part of {what} without dynamic parameters"),
            expr_vector(&p.rest),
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

/// What to change when the parametrization is too large.
const PARAMETRIZATION_HINT: &str = "give some symbols numbers (write the value in [robot]), \
     or set `parametrization = false` in [dynamic_model]";

/// The gravity vector the equilibria are solved on: with every symbol's declared value
/// substituted when all symbols of g have one (numeric mode), else g itself.
fn equilibria_input(model: &Model, values: &HashMap<Var, Expr>) -> (Vec<Expr>, bool) {
    let params: BTreeSet<Var> = model
        .g
        .iter()
        .flat_map(|e| e.vars())
        .filter(|v| !v.is_joint())
        .collect();
    if !params.iter().all(|v| values.contains_key(v)) {
        return (model.g.clone(), false);
    }
    let g = model
        .g
        .iter()
        .map(|e| {
            params.iter().fold(e.clone(), |acc, v| {
                acc.subst(*v, &values[v])
                    .expect("parameters are polynomial")
            })
        })
        .collect();
    (g, true)
}

/// What to change when the equilibria are too large to eliminate.
const EQUILIBRIA_HINT: &str = "give the symbols values of moderate size (rescale the \
     units), or set `equilibria = false` in [dynamic_model]";

fn equilibria_section(
    model: &Model,
    revolute: &[bool],
    limits: &[Option<(f64, f64)>],
    values: &HashMap<Var, Expr>,
) -> anyhow::Result<Section> {
    let mut s = Section::new("equilibria", "Open-loop equilibria g(q) = 0");
    let (g, numeric) = equilibria_input(model, values);
    let joints = equilibria::Joints { revolute, limits };
    let mode = if numeric { Mode::Numeric } else { Mode::Exact };
    let budget = Budget::new("equilibria elimination", equilibria::BUDGET);
    let e = equilibria::solve(&g, &joints, mode, &budget)
        .map_err(|e| over_budget(e, EQUILIBRIA_HINT))?;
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
        push_solutions(&mut s, &e, model.n, numeric);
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
    equilibria_notes(&mut s, &e, numeric);
    Ok(s)
}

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
