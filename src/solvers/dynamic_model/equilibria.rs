//! Open-loop equilibria: every q with g(q) = 0.
//!
//! Triangular elimination first, the way the official solutions solve it: repeatedly
//! take an equation that depends on a single harmonic direction φ = k·θ of the revolute
//! angles (Σ_r A_r cos rφ + B_r sin rφ = 0) or linearly on one prismatic variable,
//! solve it, substitute (θ_j = φ − Σ_{i≠j} k_i θ_i, or q_p = value) and branch on every
//! value. With symbolic parameters a harmonic equation must be a single term
//! `A cos rφ = 0` or `B sin rφ = 0` (A, B ≠ 0 assumed and listed), and q_p = −A₀/A₁ a
//! rational function; with numbers, a trig polynomial is solved through t = tan(φ/2)
//! (eigenvalues of the companion matrix, then Newton polish), which cannot miss an
//! isolated root. When no equation qualifies, numeric problems fall back to a dense
//! multistart Newton with deduplication and say so; symbolic ones report that no
//! closed form was found. Joints left free at the end are continua of equilibria.

#![allow(clippy::needless_range_loop)]

use crate::numerics::roots::{real_poly_roots, trig_roots};
use crate::symbolic::{
    compile, compile_set, to_notations, Angle, Budget, CompiledSet, Expr, Harmonic, Number, RatFun,
    SymbolicError, Var,
};
use nalgebra::{DMatrix, DVector};
use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};
use std::collections::BTreeSet;
use std::f64::consts::PI;

/// Exact (symbolic parameters) or numeric (every parameter a number).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Exact,
    Numeric,
}

/// The value of one joint in an equilibrium.
#[derive(Clone, Debug, PartialEq)]
pub enum JointValue {
    /// A revolute angle in (−π, π] (exact when a multiple of π/12 or rational).
    Angle(Angle),
    /// A prismatic position, in closed form.
    Length(RatFun),
    /// A value found numerically.
    Float(f64),
    /// A closed form in the parameters that the ring cannot hold (atan2, acos).
    Formula(Formula),
    /// Arbitrary: a continuum of equilibria.
    Free,
}

/// A closed-form angle in the three notations of the report, e.g.
/// `atan2(-a, b) + pi/2`.
#[derive(Clone, Debug, PartialEq)]
pub struct Formula {
    pub text: String,
    pub infix: String,
    pub latex: String,
}

impl Formula {
    /// `f(x, y)` of two expressions.
    fn call2(f: &str, x: &Expr, y: &Expr) -> Formula {
        let (x, y) = (to_notations(x), to_notations(y));
        Formula {
            text: format!("{f}({}, {})", x.text, y.text),
            infix: format!("{f}({}, {})", x.infix, y.infix),
            latex: format!(
                "\\operatorname{{{f}}}\\left({}, {}\\right)",
                x.latex, y.latex
            ),
        }
    }

    /// `acos(x / sqrt(r2))`.
    fn acos_ratio(x: &Expr, r2: &Expr) -> Formula {
        let (x, r) = (to_notations(x), to_notations(r2));
        Formula {
            text: format!("acos(({}) / sqrt({}))", x.text, r.text),
            infix: format!("acos(({}) / sqrt({}))", x.infix, r.infix),
            latex: format!("\\arccos\\frac{{{}}}{{\\sqrt{{{}}}}}", x.latex, r.latex),
        }
    }

    /// `self ± o` (`op` is "+" or "-").
    fn plus(&self, o: &Formula, op: &str) -> Formula {
        Formula {
            text: format!("{} {op} {}", self.text, o.text),
            infix: format!("{} {op} {}", self.infix, o.infix),
            latex: format!("{} {op} {}", self.latex, o.latex),
        }
    }

    /// `−self`.
    fn neg(&self) -> Formula {
        Formula {
            text: format!("-({})", self.text),
            infix: format!("-({})", self.infix),
            latex: format!("-\\left({}\\right)", self.latex),
        }
    }

    /// `self + a` for a constant angle a.
    fn plus_angle(&self, a: &Angle) -> Formula {
        if a.pi.is_zero() && a.rest.is_zero() {
            return self.clone();
        }
        let text = Formula {
            text: angle_text(a),
            infix: angle_infix(a),
            latex: angle_latex(a),
        };
        self.plus(&text, "+")
    }
}

impl JointValue {
    /// The value in floating point (NaN when free).
    pub fn to_f64(&self) -> f64 {
        match self {
            JointValue::Angle(a) => a.to_f64(),
            JointValue::Length(r) => {
                let n = r.num.as_constant();
                let d = r.den.as_constant().and_then(|d| d.inv().ok());
                match (n, d) {
                    (Some(n), Some(d)) => (&n * &d).to_f64(),
                    _ => f64::NAN,
                }
            }
            JointValue::Float(x) => *x,
            JointValue::Formula(_) | JointValue::Free => f64::NAN,
        }
    }

    /// A finite number (not free, not a formula in the parameters).
    pub fn is_finite(&self) -> bool {
        self.to_f64().is_finite()
    }
}

/// How the equilibria were found.
#[derive(Clone, Debug, PartialEq)]
pub enum Method {
    /// Triangular elimination (complete for isolated solutions).
    Triangular,
    /// Multistart Newton from this many starts (may miss solutions).
    Multistart(usize),
    /// Symbolic parameters and no triangular form: nothing found in closed form.
    NoClosedForm,
}

/// One elimination step, for the report.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Step {
    /// Which equation (`g3`).
    pub equation: String,
    /// What it was solved for (`q1 + q2`, `q3`).
    pub unknown: String,
    /// The values (text).
    pub values: Vec<String>,
}

/// The equilibria of g(q) = 0.
#[derive(Clone, Debug)]
pub struct Equilibria {
    pub method: Method,
    pub solutions: Vec<Vec<JointValue>>,
    pub steps: Vec<Step>,
    /// Non-constant factors assumed non-zero (text).
    pub assumptions: Vec<String>,
    /// Conditions on the parameters for closed-form values to exist (text).
    pub conditions: Vec<String>,
    /// g(q) ≡ 0.
    pub identically_zero: bool,
    /// Some solution has a free joint (or, numerically, a singular Jacobian).
    pub continuum: bool,
    /// Largest |g_i(q_e)| over the solutions, relative to the scale of g (numeric).
    pub residual: Option<f64>,
}

/// Joint kinds and limits.
pub struct Joints<'a> {
    pub revolute: &'a [bool],
    /// Limits of the prismatic variables [m].
    pub limits: &'a [Option<(f64, f64)>],
}

#[derive(Clone, Debug)]
enum Assign {
    /// q_j = offset + Σ a_i q_i.
    Angle(Angle, Vec<(u16, i32)>),
    /// q_j = formula + Σ a_i q_i.
    Formula(Formula, Vec<(u16, i32)>),
    Length(RatFun),
}

#[derive(Clone)]
struct Branch {
    eqs: Vec<(usize, Expr)>,
    assign: Vec<Option<Assign>>,
}

struct Ctx<'a> {
    mode: Mode,
    budget: &'a Budget,
    joints: &'a Joints<'a>,
    scales: Vec<f64>,
    steps: Vec<Step>,
    assumptions: BTreeSet<String>,
    conditions: BTreeSet<String>,
    assumed: Vec<Expr>,
    solutions: Vec<Vec<Option<Assign>>>,
}

/// The work allowance of the elimination (term products of the substitutions, one
/// unit per term of every equation of every branch).
pub const BUDGET: u64 = 2_000_000;

/// The work allowance of the multistart Newton, in evaluated terms (starts ×
/// iterations × terms of g and its Jacobian): the starts are thinned to fit.
pub const MULTISTART_WORK: u64 = 200_000_000;

/// Solves g(q) = 0 (module header). In [`Mode::Numeric`] `g` must have numeric
/// coefficients only. An error when the elimination exceeds `budget`.
pub fn solve(
    g: &[Expr],
    joints: &Joints,
    mode: Mode,
    budget: &Budget,
) -> Result<Equilibria, SymbolicError> {
    let n = g.len();
    if g.iter().all(Expr::is_zero) {
        let mut out = Equilibria::empty(Method::Triangular);
        out.solutions = vec![vec![JointValue::Free; n]];
        (out.identically_zero, out.continuum, out.residual) = (true, true, Some(0.0));
        return Ok(out);
    }
    let scaled;
    let g = if mode == Mode::Numeric {
        scaled = normalized(g)?;
        &scaled[..]
    } else {
        g
    };
    let scales: Vec<f64> = g
        .iter()
        .map(|e| e.terms().map(|(_, c)| c.to_f64().abs()).sum::<f64>())
        .collect();
    let mut ctx = Ctx {
        mode,
        budget,
        joints,
        scales,
        steps: Vec::new(),
        assumptions: BTreeSet::new(),
        conditions: BTreeSet::new(),
        assumed: Vec::new(),
        solutions: Vec::new(),
    };
    let start = Branch {
        eqs: g.iter().cloned().enumerate().collect(),
        assign: vec![None; n],
    };
    let mut out = match (branch(&mut ctx, start, 0)?, mode) {
        (true, _) => triangular(&ctx, joints, mode),
        (false, Mode::Exact) => Equilibria::empty(Method::NoClosedForm),
        (false, Mode::Numeric) => multistart_over_present_joints(g, joints),
    };
    if mode == Mode::Numeric {
        let r = residual(g, &out.solutions);
        if !r.is_finite() {
            return Err(out_of_range("the residual of g at an equilibrium"));
        }
        out.residual = Some(r);
    }
    Ok(out)
}

impl Equilibria {
    fn empty(method: Method) -> Self {
        Equilibria {
            method,
            solutions: Vec::new(),
            steps: Vec::new(),
            assumptions: Vec::new(),
            conditions: Vec::new(),
            identically_zero: false,
            continuum: false,
            residual: None,
        }
    }
}

/// The solutions of a completed elimination, with its steps and assumptions.
fn triangular(ctx: &Ctx, joints: &Joints, mode: Mode) -> Equilibria {
    let mut out = Equilibria::empty(Method::Triangular);
    out.steps = ctx.steps.clone();
    out.assumptions = ctx.assumptions.iter().cloned().collect();
    out.conditions = ctx.conditions.iter().cloned().collect();
    let mut sols: Vec<Vec<JointValue>> = ctx
        .solutions
        .iter()
        .filter_map(|a| resolve(a, joints, mode))
        .collect();
    dedupe(&mut sols);
    out.continuum = sols.iter().flatten().any(|v| *v == JointValue::Free);
    out.solutions = sols;
    out
}

/// max_i |g_i(q)| / scale_i over the solutions (those with a free joint that g
/// depends on are skipped).
fn residual(g: &[Expr], sols: &[Vec<JointValue>]) -> f64 {
    let n = g.len();
    let vars: Vec<Var> = (1..=n as u16).map(Var::q).collect();
    let compiled: Vec<_> = g
        .iter()
        .map(|e| compile(e, &vars).expect("q only"))
        .collect();
    let scales: Vec<f64> = g
        .iter()
        .map(|e| {
            e.terms()
                .map(|(_, c)| c.to_f64().abs())
                .sum::<f64>()
                .max(1e-300)
        })
        .collect();
    // A joint absent from g may take any value (0 here); other free joints skip the row.
    let used: BTreeSet<Var> = g.iter().flat_map(Expr::vars).collect();
    let value = |(j, v): (usize, &JointValue)| match v {
        JointValue::Free if !used.contains(&vars[j]) => 0.0,
        v => v.to_f64(),
    };
    let mut worst = 0.0f64;
    for s in sols {
        let x: Vec<f64> = s.iter().enumerate().map(value).collect();
        if x.iter().any(|v| v.is_nan()) {
            continue;
        }
        for (c, sc) in compiled.iter().zip(&scales) {
            worst = worst.max(c.eval(&x).abs() / sc);
        }
    }
    worst
}

fn dedupe(sols: &mut Vec<Vec<JointValue>>) {
    let mut out: Vec<Vec<JointValue>> = Vec::new();
    for s in sols.drain(..) {
        let same = |o: &Vec<JointValue>| {
            o.iter().zip(&s).all(|(a, b)| match (a, b) {
                (JointValue::Free, JointValue::Free) => true,
                (JointValue::Length(x), JointValue::Length(y)) => x.equals(y),
                (JointValue::Angle(x), JointValue::Angle(y))
                    if exact_angle(x) && exact_angle(y) =>
                {
                    x == y
                }
                _ => {
                    let (x, y) = (a.to_f64(), b.to_f64());
                    (x - y).abs() < 1e-9
                }
            })
        };
        if !out.iter().any(same) {
            out.push(s);
        }
    }
    out.sort_by(|a, b| {
        for (x, y) in a.iter().zip(b) {
            let (x, y) = (x.to_f64(), y.to_f64());
            match x.partial_cmp(&y) {
                Some(std::cmp::Ordering::Equal) | None => continue,
                Some(o) => return o,
            }
        }
        std::cmp::Ordering::Equal
    });
    *sols = out;
}

fn exact_angle(a: &Angle) -> bool {
    a.rest.is_zero()
}

/// Back-substitutes the assignments into joint values; None when out of limits.
fn resolve(assign: &[Option<Assign>], joints: &Joints, mode: Mode) -> Option<Vec<JointValue>> {
    let n = assign.len();
    let mut out: Vec<Option<JointValue>> = vec![None; n];
    fn angle_of(
        j: usize,
        assign: &[Option<Assign>],
        memo: &mut Vec<Option<JointValue>>,
    ) -> JointValue {
        if let Some(v) = &memo[j] {
            return v.clone();
        }
        let v = match &assign[j] {
            None => JointValue::Free,
            Some(Assign::Length(r)) => JointValue::Length(r.clone()),
            Some(Assign::Angle(off, rest)) => match sum_angles(rest, assign, memo) {
                Some(a) => JointValue::Angle(wrap(&a.plus(off))),
                None => JointValue::Free,
            },
            Some(Assign::Formula(f, rest)) => match sum_angles(rest, assign, memo) {
                Some(a) => JointValue::Formula(f.plus_angle(&wrap(&a))),
                None => JointValue::Free,
            },
        };
        memo[j] = Some(v.clone());
        v
    }
    /// Σ k_i θ_i over the resolved angles (None: one is free or not a constant).
    fn sum_angles(
        rest: &[(u16, i32)],
        assign: &[Option<Assign>],
        memo: &mut Vec<Option<JointValue>>,
    ) -> Option<Angle> {
        let mut a = Angle::pi_times(0, 1);
        for &(i, k) in rest {
            match angle_of(i as usize - 1, assign, memo) {
                JointValue::Angle(b) => a = a.plus(&b.times(k as i64)),
                _ => return None,
            }
        }
        Some(a)
    }
    for j in 0..n {
        angle_of(j, assign, &mut out);
    }
    let vals: Vec<JointValue> = out.into_iter().map(|v| v.expect("resolved")).collect();
    for (j, v) in vals.iter().enumerate() {
        if joints.revolute[j] {
            continue;
        }
        if let (Some((lo, hi)), JointValue::Length(_)) = (joints.limits[j], v) {
            let x = v.to_f64();
            if mode == Mode::Numeric && !(x >= lo - 1e-12 && x <= hi + 1e-12) {
                return None;
            }
        }
    }
    Some(vals)
}

/// The angle in (−π, π].
fn wrap(a: &Angle) -> Angle {
    if a.rest.is_zero() {
        // pi coefficient into (−1, 1].
        let two = BigRational::from_integer(BigInt::from(2));
        let mut p = a.pi.clone() % &two;
        if p > BigRational::one() {
            p -= &two;
        }
        if p <= -BigRational::one() {
            p += &two;
        }
        return Angle {
            pi: p,
            rest: BigRational::zero(),
        };
    }
    let x = a.to_f64();
    let mut y = x.rem_euclid(2.0 * PI);
    if y > PI {
        y -= 2.0 * PI;
    }
    float_angle(y)
}

fn float_angle(x: f64) -> Angle {
    Angle::rational(BigRational::from_float(x).unwrap_or_else(BigRational::zero))
}

fn unknown_joints(e: &Expr) -> BTreeSet<u16> {
    e.vars()
        .into_iter()
        .filter_map(|v| v.joint_q())
        .collect::<BTreeSet<_>>()
}

/// Drops coefficients below `1e-10 · scale` and rounds long ones to f64 (numeric mode);
/// an error when a coefficient has no finite f64 value (a substituted value so large
/// that the equations overflow).
fn clean(e: &Expr, scale: f64) -> Result<Expr, SymbolicError> {
    let small = |c: &Number| {
        c.parts()
            .iter()
            .all(|(_, q)| q.numer().bits() <= 64 && q.denom().bits() <= 64)
    };
    let mut out = Expr::zero();
    for ((m, h), c) in e.terms() {
        let x = c.to_f64();
        if !x.is_finite() {
            return Err(out_of_range(&format!(
                "a coefficient {c} after a substitution"
            )));
        }
        if x.abs() > 1e-10 * scale {
            // Short exact values stay exact (4/35, √2/2); long ones from inexact roots
            // are rounded so that coefficients do not grow.
            let c = if small(c) {
                c.clone()
            } else {
                Number::from_f64(x).expect("finite")
            };
            out += Expr::term(c, m.clone(), h.clone());
        }
    }
    Ok(out)
}

/// The most orders of magnitude the coefficients of one equation of g may span in
/// numeric mode (beyond, f64 cannot hold them together).
const MAX_DECADES: f64 = 150.0;

fn out_of_range(what: &str) -> SymbolicError {
    let what = if what.len() > 80 {
        "a coefficient"
    } else {
        what
    };
    SymbolicError::new(format!(
        "the numeric equilibria cannot be computed in double precision: {what} is \
         outside 1e±{MAX_DECADES} (the parameter values span too many orders of magnitude)"
    ))
}

/// Each g_i divided exactly by its largest coefficient (the zeros do not change), so
/// that every coefficient has an f64 value; an error when one equation's coefficients
/// span more than [`MAX_DECADES`] orders of magnitude.
fn normalized(g: &[Expr]) -> Result<Vec<Expr>, SymbolicError> {
    let mut out = Vec::with_capacity(g.len());
    for (i, e) in g.iter().enumerate() {
        let Some(big) = e
            .terms()
            .map(|(_, c)| c)
            .max_by(|a, b| a.log2_abs().total_cmp(&b.log2_abs()))
        else {
            out.push(Expr::zero());
            continue;
        };
        let top = big.log2_abs();
        let low = e.terms().map(|(_, c)| c.log2_abs()).fold(top, f64::min);
        if (top - low) * std::f64::consts::LOG10_2 > MAX_DECADES {
            return Err(out_of_range(&format!("a coefficient of g{}", i + 1)));
        }
        out.push(e.scale(&big.inv().expect("a coefficient is non-zero")));
    }
    Ok(out)
}

/// Explores one branch; false when stuck (no equation of a solvable kind).
fn branch(ctx: &mut Ctx, mut b: Branch, depth: usize) -> Result<bool, SymbolicError> {
    if depth > 64 {
        return Ok(false);
    }
    ctx.budget.at(format!(
        "depth {depth} of the elimination ({} equations left, {} solutions so far)",
        b.eqs.len(),
        ctx.solutions.len()
    ));
    ctx.budget
        .spend(1 + b.eqs.iter().map(|(_, e)| e.weight()).sum::<u64>())?;
    let Some(eqs) = live_equations(ctx, std::mem::take(&mut b.eqs))? else {
        return Ok(true); // a non-zero constant: no equilibrium on this branch
    };
    if eqs.is_empty() {
        ctx.solutions.push(b.assign.clone());
        return Ok(true);
    }
    let Some((pos, choice)) = simplest(ctx, &eqs) else {
        return Ok(false);
    };
    let mut eqs = eqs;
    let (label, _solved) = eqs.remove(pos);
    let label = format!("g{}", label + 1);
    b.eqs = eqs;
    match choice {
        Choice::Linear { joint, a0, a1 } => {
            let Some(value) = linear_value(ctx, a0, a1) else {
                return Ok(false);
            };
            ctx.add_step(Step {
                equation: label,
                unknown: format!("q{joint}"),
                values: vec![value.to_text()],
            });
            with_length(ctx, &b, joint, value, depth)
        }
        Choice::Roots { joint, roots } => {
            ctx.add_step(Step {
                equation: label,
                unknown: format!("q{joint}"),
                values: roots.iter().map(|x| format!("{x:.6}")).collect(),
            });
            let mut ok = true;
            for x in roots {
                let value = RatFun::from(Expr::constant(Number::from_f64(x).expect("finite")));
                ok &= with_length(ctx, &b, joint, value, depth)?;
            }
            Ok(ok)
        }
        Choice::Formula(f) => branch_formula(ctx, &b, f, label, depth),
        Choice::Harmonic(h) => branch_harmonic(ctx, &b, h, label, depth),
    }
}

/// The equations with an unknown (numeric mode: cleaned); None when one is a non-zero
/// constant (exact mode: assumed non-zero).
fn live_equations(
    ctx: &mut Ctx,
    eqs: Vec<(usize, Expr)>,
) -> Result<Option<Vec<(usize, Expr)>>, SymbolicError> {
    let mut out = Vec::new();
    for (i, e) in eqs {
        let e = if ctx.mode == Mode::Numeric {
            clean(&e, ctx.scales[i])?
        } else {
            e
        };
        if e.is_zero() {
            continue;
        }
        if unknown_joints(&e).is_empty() {
            if ctx.mode == Mode::Exact {
                ctx.assume(&e);
            }
            return Ok(None);
        }
        out.push((i, e));
    }
    Ok(Some(out))
}

/// The simplest solvable equation (lowest [`Choice::rank`]) and how to solve it.
fn simplest(ctx: &Ctx, eqs: &[(usize, Expr)]) -> Option<(usize, Choice)> {
    let mut best: Option<(usize, Choice)> = None;
    for (pos, (_, e)) in eqs.iter().enumerate() {
        let others: BTreeSet<u16> = eqs
            .iter()
            .enumerate()
            .filter(|(p, _)| *p != pos)
            .flat_map(|(_, (_, o))| unknown_joints(o))
            .collect();
        if let Some(c) = classify(e, ctx, &others) {
            if best.as_ref().is_none_or(|(_, o)| c.rank() < o.rank()) {
                best = Some((pos, c));
            }
        }
    }
    best
}

/// q_p = −a0/a1 (exact mode: a1 ≠ 0 assumed).
fn linear_value(ctx: &mut Ctx, a0: Expr, a1: Expr) -> Option<RatFun> {
    match ctx.mode {
        Mode::Exact => {
            ctx.assume(&a1);
            RatFun::new(-a0, a1).ok()
        }
        Mode::Numeric => {
            let (x0, x1) = (a0.as_constant()?, a1.as_constant()?);
            Some(RatFun::from(Expr::constant(-&(&x0 * &x1.inv().ok()?))))
        }
    }
}

/// Continues the branch with q_joint = value substituted.
fn with_length(
    ctx: &mut Ctx,
    b: &Branch,
    joint: u16,
    value: RatFun,
    depth: usize,
) -> Result<bool, SymbolicError> {
    let mut nb = b.clone();
    substitute_length(&mut nb, joint, &value, ctx.budget)?;
    nb.assign[joint as usize - 1] = Some(Assign::Length(value));
    branch(ctx, nb, depth + 1)
}

/// θ_j = s φ − s Σ_{i≠j} k_i θ_i for each closed-form φ (nothing to substitute: θ_j
/// appears in no other equation).
fn branch_formula(
    ctx: &mut Ctx,
    b: &Branch,
    choice: FormulaChoice,
    label: String,
    depth: usize,
) -> Result<bool, SymbolicError> {
    let FormulaChoice {
        k,
        joint,
        sign,
        values,
        nonzero,
        condition,
    } = choice;
    ctx.assume(&nonzero);
    ctx.conditions.extend(condition);
    ctx.add_step(Step {
        equation: label,
        unknown: combination_text(&k),
        values: values.iter().map(|f| f.text.clone()).collect(),
    });
    let rest = remaining(&k, joint, sign);
    let mut ok = true;
    for f in values {
        let f = if sign < 0 { f.neg() } else { f };
        let mut nb = b.clone();
        nb.assign[joint as usize - 1] = Some(Assign::Formula(f, rest.clone()));
        ok &= branch(ctx, nb, depth + 1)?;
    }
    Ok(ok)
}

/// θ_j = s φ − s Σ_{i≠j} k_i θ_i, as (i, −s k_i).
fn remaining(k: &[(u16, i32)], j: u16, s: i32) -> Vec<(u16, i32)> {
    k.iter()
        .filter(|p| p.0 != j)
        .map(|&(i, ki)| (i, -s * ki))
        .collect()
}

/// θ_j = s φ − s Σ_{i≠j} k_i θ_i with |k_j| = 1 (j the last such joint), substituted
/// for each value of φ.
fn branch_harmonic(
    ctx: &mut Ctx,
    b: &Branch,
    choice: HarmonicChoice,
    label: String,
    depth: usize,
) -> Result<bool, SymbolicError> {
    let HarmonicChoice {
        k,
        phis,
        coefficient,
    } = choice;
    if let Some(c) = &coefficient {
        ctx.assume(c);
    }
    let Some(&(j, s)) = k.iter().rev().find(|p| p.1.abs() == 1) else {
        return Ok(false);
    };
    let rest = remaining(&k, j, s);
    ctx.add_step(Step {
        equation: label,
        unknown: combination_text(&k),
        values: phis.iter().map(angle_text).collect(),
    });
    let mut ok = true;
    for phi in phis {
        let off = phi.times(s as i64);
        let mut nb = b.clone();
        for (_, e) in nb.eqs.iter_mut() {
            *e = subst_affine(e, j, &off, &rest, ctx.budget)?;
        }
        nb.assign[j as usize - 1] = Some(Assign::Angle(off, rest.clone()));
        ok &= branch(ctx, nb, depth + 1)?;
    }
    Ok(ok)
}

enum Choice {
    Linear { joint: u16, a0: Expr, a1: Expr },
    Roots { joint: u16, roots: Vec<f64> },
    Harmonic(HarmonicChoice),
    Formula(FormulaChoice),
}

/// The values of φ = k·θ.
struct HarmonicChoice {
    k: Vec<(u16, i32)>,
    phis: Vec<Angle>,
    /// The common factor of the coefficients, assumed non-zero (exact mode).
    coefficient: Option<Expr>,
}

/// φ = k·θ in closed form; solved for `joint` (k_joint = `sign` = ±1).
struct FormulaChoice {
    k: Vec<(u16, i32)>,
    joint: u16,
    sign: i32,
    values: Vec<Formula>,
    /// A² + B², assumed non-zero.
    nonzero: Expr,
    /// C² ≤ A² + B², when C ≠ 0.
    condition: Option<String>,
}

impl Ctx<'_> {
    fn add_step(&mut self, s: Step) {
        if !self.steps.contains(&s) {
            self.steps.push(s);
        }
    }

    /// Records `e ≠ 0` for a non-constant e as its factors: each symbol of its monomial
    /// content, and the rest divided by the factors already assumed, leading
    /// coefficient 1 (so that ±e and products of known factors appear once).
    fn assume(&mut self, e: &Expr) {
        if e.as_constant().is_some() {
            return;
        }
        let content = e.monomial_content();
        for &(v, _) in content.factors() {
            self.assumed.push(Expr::var(v));
        }
        let mut rest = e.div_monomial(&content).expect("content divides");
        for f in self.assumed.clone() {
            while f.as_constant().is_none() {
                match crate::symbolic::ratfun::exact_div(&rest, &f) {
                    Some(q) => rest = q,
                    None => break,
                }
            }
        }
        if rest.as_constant().is_none() {
            let mut terms: Vec<_> = rest.terms().collect();
            terms.sort_by_cached_key(|t| crate::symbolic::order::term_key(t.0));
            let lead = terms[0].1.clone();
            let rest = rest.scale(&lead.inv().expect("non-zero"));
            self.assumed.push(rest);
        }
        self.assumptions = self.assumed.iter().map(|x| format!("{x}")).collect();
    }
}

impl Choice {
    fn rank(&self) -> usize {
        match self {
            Choice::Linear { .. } => 0,
            Choice::Harmonic(h) => 1 + h.phis.len(),
            Choice::Formula(_) => 50,
            Choice::Roots { roots, .. } => 100 + roots.len(),
        }
    }
}

/// The solvable kind of one equation, if any; `others`: the joints of the other
/// equations (a value in closed form that cannot be substituted must not meet them).
fn classify(e: &Expr, ctx: &Ctx, others: &BTreeSet<u16>) -> Option<Choice> {
    let joints = unknown_joints(e);
    let has_harmonic = e.terms().any(|((_, h), _)| *h != Harmonic::One);
    // Polynomial unknowns (prismatic variables).
    let poly: BTreeSet<u16> = e
        .terms()
        .flat_map(|((m, _), _)| m.factors().iter().filter_map(|f| f.0.joint_q()))
        .collect();
    if !has_harmonic && joints.len() == 1 && poly.len() == 1 {
        let j = *joints.iter().next().unwrap();
        if ctx.joints.revolute[j as usize - 1] {
            return None;
        }
        let v = Var::q(j);
        let deg = e.terms().map(|((m, _), _)| m.power(v)).max().unwrap_or(0);
        if deg == 1 {
            let a1 = e.diff(v);
            let a0 = e - &(&a1 * &Expr::var(v));
            return Some(Choice::Linear { joint: j, a0, a1 });
        }
        if ctx.mode == Mode::Numeric {
            let mut coeffs = vec![0.0; deg as usize + 1];
            for ((m, _), c) in e.terms() {
                coeffs[m.power(v) as usize] += c.to_f64();
            }
            let limits = ctx.joints.limits[j as usize - 1];
            let roots = real_poly_roots(&coeffs)
                .into_iter()
                .filter(|x| limits.is_none_or(|(lo, hi)| *x >= lo - 1e-12 && *x <= hi + 1e-12))
                .collect();
            return Some(Choice::Roots { joint: j, roots });
        }
        return None;
    }
    if !poly.is_empty() || !has_harmonic {
        return None;
    }
    let (k, a, b) = harmonic_coefficients(e)?;
    harmonic_choice(k, &a, &b, ctx, others)
}

/// A harmonic direction k (pairs (joint, k_j)) and the coefficients A_r of cos rφ and
/// B_r of sin rφ.
type HarmonicForm = (Vec<(u16, i32)>, Vec<Expr>, Vec<Expr>);

/// An equation in one harmonic direction φ = k·θ (every frequency r·k, k primitive):
/// k and the coefficients A_r of cos rφ and B_r of sin rφ (r = 0..K).
fn harmonic_coefficients(e: &Expr) -> Option<HarmonicForm> {
    let freqs: Vec<Vec<(u16, i32)>> = e
        .terms()
        .filter_map(|((_, h), _)| h.freq().map(|f| f.pairs().to_vec()))
        .collect();
    let first = freqs.first()?;
    let g = first.iter().fold(0i64, |g, p| g.gcd(&(p.1 as i64))).max(1) as i32;
    let k: Vec<(u16, i32)> = first.iter().map(|&(j, c)| (j, c / g)).collect();
    let mut a: Vec<Expr> = Vec::new(); // A_r
    let mut bsin: Vec<Expr> = Vec::new(); // B_r
    for ((m, h), c) in e.terms() {
        let (r, is_cos) = match h {
            Harmonic::One => (0usize, true),
            Harmonic::Cos(f) | Harmonic::Sin(f) => {
                let p = f.pairs();
                if p.len() != k.len() || p[0].0 != k[0].0 || p[0].1 % k[0].1 != 0 {
                    return None;
                }
                let r = p[0].1 / k[0].1;
                if r <= 0 || p.iter().zip(&k).any(|(x, y)| x.0 != y.0 || x.1 != r * y.1) {
                    return None;
                }
                (r as usize, matches!(h, Harmonic::Cos(_)))
            }
        };
        let target = if is_cos { &mut a } else { &mut bsin };
        while target.len() <= r {
            target.push(Expr::zero());
        }
        target[r] += Expr::term(c.clone(), m.clone(), Harmonic::One);
    }
    let kmax = a.len().max(bsin.len()) - 1;
    a.resize(kmax + 1, Expr::zero());
    bsin.resize(kmax + 1, Expr::zero());
    Some((k, a, bsin))
}

/// The values of φ for Σ A_r cos rφ + B_r sin rφ = 0: numerically (numbers); exactly
/// for one term, for coefficients proportional to one symbolic factor (its numeric
/// trig polynomial's roots, exact at multiples of π/12) and in closed form for
/// C + A cos φ + B sin φ = 0 (R sin(φ + ψ), see [`formula_choice`]).
fn harmonic_choice(
    k: Vec<(u16, i32)>,
    a: &[Expr],
    b: &[Expr],
    ctx: &Ctx,
    others: &BTreeSet<u16>,
) -> Option<Choice> {
    let (phis, coefficient) = match ctx.mode {
        Mode::Numeric => {
            let af: Vec<f64> = a.iter().map(const_f64).collect();
            let bf: Vec<f64> = b.iter().map(const_f64).collect();
            let phis = trig_roots(&af, &bf)
                .into_iter()
                .map(|x| snap(x, a, b))
                .collect();
            (phis, None)
        }
        Mode::Exact => match exact_phis(a, b).or_else(|| proportional_phis(a, b)) {
            Some((phis, c)) => (phis, Some(c)),
            None => return formula_choice(k, a, b, others),
        },
    };
    Some(Choice::Harmonic(HarmonicChoice {
        k,
        phis,
        coefficient,
    }))
}

/// Coefficients F·(a_r, b_r) with one symbolic factor F and numbers a_r, b_r (the
/// √2/2 m2 g0 (c1 + s1) of a joint turned by π/4): F ≠ 0 is assumed and the numeric
/// trig polynomial is solved, its roots exact where they are multiples of π/12.
fn proportional_phis(a: &[Expr], b: &[Expr]) -> Option<(Vec<Angle>, Expr)> {
    let f = a.iter().chain(b).find(|x| !x.is_zero())?.clone();
    let ratio = |x: &Expr| -> Option<Expr> {
        if x.is_zero() {
            return Some(Expr::zero());
        }
        let q = crate::symbolic::ratfun::exact_div(x, &f)?;
        q.as_constant().map(Expr::constant)
    };
    let an: Vec<Expr> = a.iter().map(ratio).collect::<Option<_>>()?;
    let bn: Vec<Expr> = b.iter().map(ratio).collect::<Option<_>>()?;
    let af: Vec<f64> = an.iter().map(const_f64).collect();
    let bf: Vec<f64> = bn.iter().map(const_f64).collect();
    let phis = trig_roots(&af, &bf)
        .into_iter()
        .map(|x| snap(x, &an, &bn))
        .collect();
    Some((phis, f))
}

/// C + A cos φ + B sin φ = 0 with symbolic A, B, C (not proportional):
/// A cos φ + B sin φ = R cos(φ − atan2(B, A)), R = √(A² + B²), so
/// φ = atan2(B, A) ± acos(−C/R) where C² ≤ A² + B² (φ = atan2(−A, B), atan2(A, −B)
/// when C = 0). The values have no form in the ring, so the joint solved for must not
/// appear in the other equations.
fn formula_choice(
    k: Vec<(u16, i32)>,
    a: &[Expr],
    b: &[Expr],
    others: &BTreeSet<u16>,
) -> Option<Choice> {
    if a.len() != 2 {
        return None;
    }
    let &(j, s) = k
        .iter()
        .rev()
        .find(|p| p.1.abs() == 1 && !others.contains(&p.0))?;
    // A common monomial factor λ leaves the set of values unchanged (for λ < 0 both
    // atan2 values turn by π and acos(x) becomes π − acos(−x)): divide it out.
    let nonzero = &a[1].square() + &b[1].square();
    let content = [&a[0], &a[1], &b[1]]
        .iter()
        .filter(|x| !x.is_zero())
        .map(|x| x.monomial_content())
        .reduce(|g, m| g.gcd(&m))?;
    let div = |x: &Expr| x.div_monomial(&content).expect("the content divides");
    let (c, ca, sb) = (&div(&a[0]), &div(&a[1]), &div(&b[1]));
    let r2 = &ca.square() + &sb.square();
    let values = if c.is_zero() {
        vec![
            Formula::call2("atan2", &-ca, sb),
            Formula::call2("atan2", ca, &-sb),
        ]
    } else {
        let base = Formula::call2("atan2", sb, ca);
        let arc = Formula::acos_ratio(&-c, &r2);
        vec![base.plus(&arc, "+"), base.plus(&arc, "-")]
    };
    let condition = (!c.is_zero()).then(|| {
        format!(
            "{} ≤ {}",
            crate::symbolic::to_text(&c.square()),
            crate::symbolic::to_text(&r2)
        )
    });
    Some(Choice::Formula(FormulaChoice {
        k,
        joint: j,
        sign: s,
        values,
        nonzero,
        condition,
    }))
}

fn const_f64(x: &Expr) -> f64 {
    x.as_constant().map_or(f64::NAN, |c| c.to_f64())
}

/// A single term `A cos rφ` or `B sin rφ`: its zeros in (−π, π].
fn exact_phis(a: &[Expr], b: &[Expr]) -> Option<(Vec<Angle>, Expr)> {
    let nz: Vec<(usize, bool)> = a
        .iter()
        .enumerate()
        .filter(|x| !x.1.is_zero())
        .map(|(r, _)| (r, true))
        .chain(
            b.iter()
                .enumerate()
                .filter(|x| !x.1.is_zero())
                .map(|(r, _)| (r, false)),
        )
        .collect();
    if nz.len() != 1 || nz[0].0 == 0 {
        return None;
    }
    let (r, is_cos) = nz[0];
    let coefficient = if is_cos { a[r].clone() } else { b[r].clone() };
    let r = r as i64;
    // cos rφ = 0: rφ = π/2 + mπ; sin rφ = 0: rφ = mπ; m over two periods of r.
    let mut out: Vec<Angle> = (0..2 * r)
        .map(|m| {
            let num = if is_cos { 1 + 2 * m } else { 2 * m };
            wrap(&Angle::pi_times(num, 2 * r))
        })
        .collect();
    out.sort_by(|x, y| x.to_f64().total_cmp(&y.to_f64()));
    out.dedup();
    Some((out, coefficient))
}

/// A numeric root φ as an exact multiple of π/12 when the equation vanishes exactly
/// there.
fn snap(x: f64, a: &[Expr], b: &[Expr]) -> Angle {
    let n = (x * 12.0 / PI).round();
    if (x - n * PI / 12.0).abs() < 1e-8 {
        let ang = wrap(&Angle::pi_times(n as i64, 12));
        let mut v = Number::zero();
        for r in 0..a.len() {
            let ar = ang.times(r as i64);
            if let Some(c) = a[r].as_constant() {
                v = &v + &(&c * &ar.cos());
            }
            if let Some(c) = b[r].as_constant() {
                v = &v + &(&c * &ar.sin());
            }
        }
        if v.is_zero() {
            return ang;
        }
    }
    float_angle(x)
}

/// e[θ_j := off + Σ rest_i θ_i].
fn subst_affine(
    e: &Expr,
    j: u16,
    off: &Angle,
    rest: &[(u16, i32)],
    budget: &Budget,
) -> Result<Expr, SymbolicError> {
    let mut out = Expr::zero();
    for ((m, h), c) in e.terms() {
        let kj = h.freq().map_or(0, |f| f.coeff(j));
        if kj == 0 {
            out += Expr::term(c.clone(), m.clone(), h.clone());
            continue;
        }
        let mut pairs: Vec<(u16, i32)> = h
            .freq()
            .unwrap()
            .pairs()
            .iter()
            .copied()
            .filter(|p| p.0 != j)
            .collect();
        pairs.extend(rest.iter().map(|&(i, a)| (i, a * kj)));
        let beta = off.times(kj as i64);
        let (cb, sb) = (Expr::constant(beta.cos()), Expr::constant(beta.sin()));
        let (cx, sx) = (Expr::cos(&pairs), Expr::sin(&pairs));
        let hx = match h {
            Harmonic::Cos(_) => &cx * &cb - &sx * &sb,
            Harmonic::Sin(_) => &sx * &cb + &cx * &sb,
            Harmonic::One => unreachable!(),
        };
        out += hx.mul_within(&Expr::term(c.clone(), m.clone(), Harmonic::One), budget)?;
    }
    Ok(out)
}

/// Substitutes q_j = N/D in every equation, clearing the denominator (D ≠ 0).
fn substitute_length(
    b: &mut Branch,
    j: u16,
    value: &RatFun,
    budget: &Budget,
) -> Result<(), SymbolicError> {
    let v = Var::q(j);
    for (_, e) in b.eqs.iter_mut() {
        let d = e.terms().map(|((m, _), _)| m.power(v)).max().unwrap_or(0);
        if d == 0 {
            continue;
        }
        let mut out = Expr::zero();
        let powers = |x: &Expr| -> Result<Vec<Expr>, SymbolicError> {
            let mut p = vec![Expr::one()];
            for _ in 0..d {
                let next = p[p.len() - 1].mul_within(x, budget)?;
                p.push(next);
            }
            Ok(p)
        };
        let (nums, dens) = (powers(&value.num)?, powers(&value.den)?);
        for ((m, h), c) in e.terms() {
            let p = m.power(v);
            let (_, others) = m.partition(|x| x == v);
            let t = Expr::term(c.clone(), others, h.clone());
            let t = t.mul_within(&nums[p as usize], budget)?;
            out += t.mul_within(&dens[(d - p) as usize], budget)?;
        }
        *e = out;
    }
    Ok(())
}

fn combination_text(k: &[(u16, i32)]) -> String {
    let mut s = String::new();
    for (i, &(j, c)) in k.iter().enumerate() {
        if i > 0 {
            s.push_str(if c < 0 { " - " } else { " + " });
        } else if c < 0 {
            s.push('-');
        }
        if c.abs() != 1 {
            s.push_str(&format!("{} ", c.abs()));
        }
        s.push_str(&format!("q{j}"));
    }
    s
}

/// `pi/2`, `-pi/2`, `0`, `pi`, `5*pi/12`, or the decimal value of an inexact angle.
pub fn angle_text(a: &Angle) -> String {
    angle_infix(a)
}

/// Plain infix of an angle (re-parseable).
pub fn angle_infix(a: &Angle) -> String {
    if a.pi.denom().to_i64().is_none() && !a.pi.is_integer() {
        return format!("{}", a.to_f64());
    }
    pi_multiple(a, "pi", "*", &|num, d| format!("{num}/{d}"))
        .unwrap_or_else(|| format!("{}", a.to_f64()))
}

/// LaTeX of an angle.
pub fn angle_latex(a: &Angle) -> String {
    pi_multiple(a, "\\pi", "", &|num, d| format!("\\frac{{{num}}}{{{d}}}"))
        .unwrap_or_else(|| format!("{:.6}", a.to_f64()))
}

/// `±(n·π)/d` written with the given π symbol, product sign and fraction; `None` when the
/// angle is not an exact rational multiple of π.
fn pi_multiple(
    a: &Angle,
    pi: &str,
    times: &str,
    frac: &dyn Fn(&str, &num_bigint::BigInt) -> String,
) -> Option<String> {
    if !a.rest.is_zero() {
        return None;
    }
    let (n, d) = (a.pi.numer().clone(), a.pi.denom().clone());
    if n.is_zero() {
        return Some("0".into());
    }
    let sign = if n.is_negative() { "-" } else { "" };
    let n = n.abs();
    let num = if n.is_one() {
        pi.to_string()
    } else {
        format!("{n}{times}{pi}")
    };
    Some(if d.is_one() {
        format!("{sign}{num}")
    } else {
        format!("{sign}{}", frac(&num, &d))
    })
}

/// The starts of the multistart: the full grid (8 angles per revolute joint, 6 values
/// per prismatic one over its limits or [−3, 3]) when it has at most `cap` points,
/// else `cap` pseudo-random points in the same box.
fn start_points(joints: &Joints, cap: usize) -> Vec<Vec<f64>> {
    let n = joints.revolute.len();
    let per = |j: usize| -> Vec<f64> {
        if joints.revolute[j] {
            (0..8).map(|i| -PI + (i as f64 + 0.5) * PI / 4.0).collect()
        } else {
            let (lo, hi) = joints.limits[j].unwrap_or((-3.0, 3.0));
            (0..6)
                .map(|i| lo + (hi - lo) * (i as f64 + 0.5) / 6.0)
                .collect()
        }
    };
    let grids: Vec<Vec<f64>> = (0..n).map(per).collect();
    let total: usize = grids.iter().map(Vec::len).product();
    let mut starts: Vec<Vec<f64>> = Vec::new();
    if total <= cap {
        for mut idx in 0..total {
            let mut x = vec![0.0; n];
            for j in 0..n {
                x[j] = grids[j][idx % grids[j].len()];
                idx /= grids[j].len();
            }
            starts.push(x);
        }
        return starts;
    }
    let mut s = 0x2545_f491_4f6c_dd1du64;
    for _ in 0..cap {
        let x = (0..n)
            .map(|j| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                let u = (s % 1_000_000) as f64 / 1e6;
                let gr = &grids[j];
                let (lo, hi) = (gr[0], gr[gr.len() - 1]);
                lo + (hi - lo) * u
            })
            .collect();
        starts.push(x);
    }
    starts
}

/// The multistart over the joints that appear in g only: a joint absent from every
/// g_i (the base axis and the flange of an arm with vertical gravity) is free in every
/// equilibrium, a continuum reported once instead of sampled by thousands of starts.
fn multistart_over_present_joints(g: &[Expr], joints: &Joints) -> Equilibria {
    let n = g.len();
    let used: BTreeSet<Var> = g.iter().flat_map(Expr::vars).collect();
    let present: Vec<u16> = (1..=n as u16)
        .filter(|j| used.contains(&Var::q(*j)))
        .collect();
    let revolute: Vec<bool> = present
        .iter()
        .map(|&j| joints.revolute[j as usize - 1])
        .collect();
    let limits: Vec<_> = present
        .iter()
        .map(|&j| joints.limits[j as usize - 1])
        .collect();
    let sub = Joints {
        revolute: &revolute,
        limits: &limits,
    };
    let (sols, starts, singular) = multistart_in(g, &sub, &present);
    let mut out = Equilibria::empty(Method::Multistart(starts));
    out.continuum = singular || present.len() < n;
    out.solutions = sols
        .into_iter()
        .map(|x| {
            let mut row = vec![JointValue::Free; n];
            for (k, &j) in present.iter().enumerate() {
                row[j as usize - 1] = JointValue::Float(x[k]);
            }
            row
        })
        .collect();
    out
}

/// Dense multistart Newton (Levenberg–Marquardt steps) on g(q) = 0, with dedupe.
/// Returns the solutions, the number of starts, and whether a solution is singular.
pub fn multistart(g: &[Expr], joints: &Joints) -> (Vec<Vec<f64>>, usize, bool) {
    let all: Vec<u16> = (1..=g.len() as u16).collect();
    multistart_in(g, joints, &all)
}

/// [`multistart`] over the joints `present` (1-based; `joints` describes them in that
/// order, and g depends on no other joint): the solutions list their values only.
fn multistart_in(g: &[Expr], joints: &Joints, present: &[u16]) -> (Vec<Vec<f64>>, usize, bool) {
    let n = present.len();
    let vars: Vec<Var> = present.iter().map(|&j| Var::q(j)).collect();
    let mut with_jacobian = g.to_vec();
    for e in g {
        with_jacobian.extend(vars.iter().map(|v| e.diff(*v)));
    }
    let sys = Newton {
        fj: compile_set(&with_jacobian, &vars).expect("q only"),
        m: g.len(),
        n,
        scale: g
            .iter()
            .flat_map(|e| e.terms().map(|(_, c)| c.to_f64().abs()))
            .sum::<f64>()
            .max(1e-300),
    };
    // Each start costs up to 60 iterations of g (twice) and its Jacobian.
    let per_start = 60
        * (2 * g.iter().map(Expr::len).sum::<usize>()
            + g.iter().map(|e| e.len() * n).sum::<usize>())
        .max(1);
    let cap = 20_000usize.min((MULTISTART_WORK as usize / per_start).max(1));
    let starts = start_points(joints, cap);
    let mut sols: Vec<Vec<f64>> = Vec::new();
    let mut singular = false;
    for x0 in &starts {
        let Some(y) = sys.solve(x0).and_then(|x| wrapped_inside(x, joints)) else {
            continue;
        };
        let close = |o: &Vec<f64>| {
            o.iter().zip(&y).enumerate().all(|(j, (a, b))| {
                let d = (a - b).abs();
                if joints.revolute[j] {
                    d.min(2.0 * PI - d) < 1e-6
                } else {
                    d < 1e-6 * (1.0 + a.abs())
                }
            })
        };
        if !sols.iter().any(close) {
            let sv = sys.eval(&y).1.singular_values();
            if sv.min() <= 1e-9 * sv.max().max(1e-300) {
                singular = true;
            }
            sols.push(y);
        }
    }
    sols.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    (sols, starts.len(), singular)
}

/// g(q) = 0 as m equations in n unknowns, compiled once: g and its Jacobian in one
/// set (outputs 0..m, then row by row), one `sin_cos` per distinct harmonic and point,
/// shared by g at a trial point and, once the step is taken, the Jacobian there.
struct Newton {
    fj: CompiledSet,
    m: usize,
    n: usize,
    scale: f64,
}

/// g at a point and the harmonic values it used ([`CompiledSet::harmonics`]).
struct AtPoint {
    g: DVector<f64>,
    h: Vec<f64>,
}

impl Newton {
    /// g(x), keeping the harmonics for [`Newton::jacobian`] at the same x.
    fn residual(&self, x: &[f64]) -> AtPoint {
        let mut h = Vec::new();
        self.fj.harmonics(x, &mut h);
        let mut g = Vec::with_capacity(self.m);
        self.fj.eval_outputs(x, &h, 0..self.m, &mut g);
        AtPoint {
            g: DVector::from_vec(g),
            h,
        }
    }

    /// The Jacobian at x from the harmonics of [`Newton::residual`] at x.
    fn jacobian(&self, x: &[f64], at: &AtPoint) -> DMatrix<f64> {
        let (m, n) = (self.m, self.n);
        let mut all = Vec::with_capacity(m * n);
        self.fj.eval_outputs(x, &at.h, m..m + m * n, &mut all);
        DMatrix::from_fn(m, n, |i, k| all[i * n + k])
    }

    /// g(x) and its Jacobian.
    fn eval(&self, x: &[f64]) -> (DVector<f64>, DMatrix<f64>) {
        let at = self.residual(x);
        let jx = self.jacobian(x, &at);
        (at.g, jx)
    }

    /// Levenberg–Marquardt from `x0` (60 steps at most): the root, if it converged.
    /// g and the Jacobian at the current x are kept across a rejected step (x stays),
    /// and g at an accepted trial point is g at the new x: the same values the steps
    /// would recompute, bit for bit (one compiled set, the same sums).
    fn solve(&self, x0: &[f64]) -> Option<DVector<f64>> {
        let n = self.n;
        let mut x = DVector::from_column_slice(x0);
        let mut at = self.residual(x.as_slice());
        let mut jx: Option<DMatrix<f64>> = None;
        let mut mu = 1e-6;
        for _ in 0..60 {
            let fx = &at.g;
            if fx.norm() <= 1e-14 * self.scale {
                break;
            }
            let j = jx.get_or_insert_with(|| self.jacobian(x.as_slice(), &at));
            let a = j.transpose() * &*j + DMatrix::identity(n, n) * mu;
            let Some(dx) = a.lu().solve(&(j.transpose() * fx)) else {
                break;
            };
            let xn = &x - dx;
            let trial = self.residual(xn.as_slice());
            if trial.g.norm() < fx.norm() {
                (x, at, jx) = (xn, trial, None);
                mu = (mu * 0.3).max(1e-15);
            } else {
                mu *= 10.0;
            }
        }
        (at.g.norm() <= 1e-12 * self.scale).then_some(x)
    }
}

/// Revolute angles wrapped into (−π, π]; None when a prismatic value is outside its
/// limits.
fn wrapped_inside(x: DVector<f64>, joints: &Joints) -> Option<Vec<f64>> {
    let mut y: Vec<f64> = x.iter().copied().collect();
    for j in 0..y.len() {
        if joints.revolute[j] {
            let mut a = y[j].rem_euclid(2.0 * PI);
            if a > PI {
                a -= 2.0 * PI;
            }
            y[j] = a;
        } else if let Some((lo, hi)) = joints.limits[j] {
            if y[j] < lo - 1e-12 || y[j] > hi + 1e-12 {
                return None;
            }
        }
    }
    Some(y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::{parse_expr, Symbols};

    fn ex(s: &str) -> Expr {
        parse_expr(s, &Symbols::default()).unwrap()
    }

    fn budget() -> Budget {
        Budget::new("test", BUDGET)
    }

    fn exact(g: &[Expr], revolute: &[bool]) -> Equilibria {
        let lim = vec![None; revolute.len()];
        let j = Joints {
            revolute,
            limits: &lim,
        };
        solve(g, &j, Mode::Exact, &budget()).unwrap()
    }

    /// Issue 10, item 5: an RP arm whose prismatic joint is at π/4 to link 1 has
    /// g2 = (√2/2) m2 g0 (c1 + s1): the coefficients are proportional, the angle is
    /// exact (q1 = −π/4, 3π/4), and q2 follows from g1.
    #[test]
    fn proportional_cos_and_sin_give_exact_angles() {
        let g = [
            ex("g0*(d1*m1 + l1*m2)*cos(q1) + sqrt(2)/2*g0*m2*q2*(cos(q1) - sin(q1))"),
            ex("sqrt(2)/2*g0*m2*(cos(q1) + sin(q1))"),
        ];
        let e = exact(&g, &[true, false]);
        assert_eq!(e.method, Method::Triangular);
        assert_eq!(e.solutions.len(), 2, "{:?}", e.solutions);
        let want = RatFun::new(ex("-sqrt(2)*(d1*m1 + l1*m2)"), ex("2*m2")).unwrap();
        for (s, q1) in e.solutions.iter().zip([-PI / 4.0, 3.0 * PI / 4.0]) {
            assert_eq!(s[0], JointValue::Angle(float_free(q1)), "{s:?}");
            assert!(
                matches!(&s[1], JointValue::Length(r) if r.equals(&want)),
                "{s:?}"
            );
        }
    }

    /// The exact multiple of π/12 nearest to x.
    fn float_free(x: f64) -> Angle {
        Angle::pi_times((x * 12.0 / PI).round() as i64, 12)
    }

    /// C + A cos φ + B sin φ = 0 with unrelated symbolic A, B, C: φ = atan2(B, A) ±
    /// acos(−C/√(A² + B²)) where C² ≤ A² + B²; with C = 0, atan2(−A, B), atan2(A, −B).
    #[test]
    fn a_cos_plus_b_sin_is_solved_in_closed_form() {
        let e = exact(&[ex("c + a*cos(q1) + b*sin(q1)")], &[true]);
        assert_eq!(e.method, Method::Triangular);
        let texts: Vec<String> = e
            .solutions
            .iter()
            .map(|s| match &s[0] {
                JointValue::Formula(f) => f.infix.clone(),
                v => panic!("{v:?}"),
            })
            .collect();
        assert_eq!(texts.len(), 2);
        assert_eq!(e.conditions, vec!["c^2 ≤ a^2 + b^2".to_string()]);
        // Both values are zeros of the equation at a sample point (a, b, c) = (2, 3, 1).
        for t in &texts {
            let value = |name: &str| match name {
                "a" => Some(2.0),
                "b" => Some(3.0),
                "c" => Some(1.0),
                _ => None,
            };
            let phi = crate::symbolic::grammar::parse(t)
                .unwrap()
                .eval(&value)
                .unwrap();
            let r = 1.0 + 2.0 * phi.cos() + 3.0 * phi.sin();
            assert!(r.abs() < 1e-12, "{t}: {r}");
        }
        let g = [Expr::zero(), ex("a*cos(q1 + q2) + b*sin(q1 + q2)")];
        let e = exact(&g, &[true, true]);
        assert_eq!(e.method, Method::Triangular);
        assert!(e.continuum, "q1 stays free");
        assert_eq!(e.steps[0].unknown, "q1 + q2");
        assert_eq!(e.steps[0].values, ["atan2(-a, b)", "atan2(a, -b)"]);
    }

    /// An elimination past its budget is an error naming the stage.
    #[test]
    fn the_budget_ends_the_elimination_with_the_stage_named() {
        let rev = [true, true, false, true];
        let lim = [None; 4];
        let j = Joints {
            revolute: &rev,
            limits: &lim,
        };
        let small = Budget::new("equilibria elimination", 50);
        let e = solve(&rrpr_g(), &j, Mode::Exact, &small).unwrap_err();
        assert!(e.message.contains("equilibria elimination stage"), "{e}");
    }

    fn rrpr_g() -> Vec<Expr> {
        // See: Robotics 2, 4 Feb 2021, Ex. 1 (corrected model, seeds/README.md).
        vec![
            ex("(m1*dc1 + (m2 + m3 + m4)*a1)*g0*cos(q1) + ((m3 + m4)*q3 - m3*dc3)*g0*cos(q1 + q2) + m4*dc4*g0*cos(q1 + q2 + q4)"),
            ex("((m3 + m4)*q3 - m3*dc3)*g0*cos(q1 + q2) + m4*dc4*g0*cos(q1 + q2 + q4)"),
            ex("(m3 + m4)*g0*sin(q1 + q2)"),
            ex("m4*dc4*g0*cos(q1 + q2 + q4)"),
        ]
    }

    #[test]
    fn rrpr_has_eight_closed_form_equilibria() {
        let rev = [true, true, false, true];
        let lim = [None; 4];
        let j = Joints {
            revolute: &rev,
            limits: &lim,
        };
        let e = solve(&rrpr_g(), &j, Mode::Exact, &budget()).unwrap();
        assert_eq!(e.method, Method::Triangular);
        assert_eq!(e.solutions.len(), 8, "{:?}", e.solutions);
        let q3 = RatFun::new(ex("m3*dc3"), ex("m3 + m4")).unwrap();
        for s in &e.solutions {
            assert!(matches!(&s[2], JointValue::Length(r) if r.equals(&q3)));
            for k in [0, 1, 3] {
                let x = s[k].to_f64().abs();
                assert!((x - PI / 2.0).abs() < 1e-15, "{s:?}");
            }
        }
    }

    #[test]
    fn zero_gravity_is_a_continuum() {
        let rev = [true, true];
        let lim = [None; 2];
        let j = Joints {
            revolute: &rev,
            limits: &lim,
        };
        let e = solve(&[Expr::zero(), Expr::zero()], &j, Mode::Numeric, &budget()).unwrap();
        assert!(e.identically_zero && e.continuum);
    }
}
