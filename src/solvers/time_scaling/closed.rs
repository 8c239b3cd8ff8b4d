//! The closed-form parametric minimum time of a fixed shape, when the data are symbolic.
//!
//! At t = 0 a rest-to-rest shape has q′ = 0, so τ(0) = M(q₀) q″(0)/T² + g(q₀) with
//! q″(0) = σ″(0) Δq. The bound of joint i holds at t = 0 iff T ≥ T_i with
//!
//!   T_i² = s_i a_i / (τ_max,i − s_i g_i(q₀)),  a_i = σ″(0) (M(q₀) Δq)_i,  s_i = sign a_i,
//!
//! so T_min ≥ max_i T_i, with equality exactly when the bound binds at t = 0 (the course's
//! formula: 6|Δq| M/(U − g) for a cubic, 4 for bang-bang, π²/2 for the harmonic shape,
//! 1/(φ(1 − φ)) for bang-coast-bang with acceleration phase φT, so there
//! T_i² = |(M Δq)_i| / (φ(1 − φ)(τ_max,i − s_i g_i(q₀)))).
//! [`section`] derives M(q₀), g(q₀) and the T_i exactly from the robot's symbolic chain,
//! and states the formula only after checking it against the numeric T_min at two
//! points of the symbols (relative 1e−9): where the bound binds elsewhere there is no
//! closed form of this kind and a note says so. The sign s_i is read at the first point
//! (the formula holds where a_i keeps that sign).

use std::collections::{BTreeSet, HashMap};

use super::compute;
use super::input::{self, Case, Profile, Space};
use crate::algorithms::lagrange;
use crate::algorithms::trajectory::Shape;
use crate::problem::robot::exact::sym_chain;
use crate::problem::robot::RobotSection;
use crate::problem::{Env, Num, NumOrVec, Problem};
use crate::report::{Expression, Section, Value};
use crate::symbolic::{compile, to_angle, to_expr, Budget, Expr, Number, RatFun, Symbols, Var};

/// Relative agreement required between the formula and the numeric T_min.
pub const AGREEMENT: f64 = 1e-9;

/// The name under which π enters the exact Δq of a revolute joint.
const PI: &str = "pi";

/// The second check point: every symbol of the first times this factor.
pub(super) const SECOND_POINT: f64 = 1.29;

/// Scales of the symbols tried for a point where the problem's checks pass.
const SCALES: [f64; 5] = [1.0, 10.0, 100.0, 0.1, 0.01];

/// The section `closed_form`, when the problem has free symbols and a fixed shape with
/// σ″(0) ≠ 0 along a joint-space line; `None` otherwise.
pub fn section(problem: &Problem) -> anyhow::Result<Option<Section>> {
    let Some(robot) = &problem.doc.robot else {
        return Ok(None);
    };
    let Some((env, numeric)) = first_point(problem) else {
        return Ok(None);
    };
    let Some(accel) = start_acceleration(problem, &env)? else {
        return Ok(None);
    };
    let mut s = Section::new("closed_form", "Closed-form minimum time (symbolic data)");
    let ratios = match joint_ratios(problem, robot, &env, &accel) {
        Ok(r) => r,
        Err(e) => {
            s.notes.push(format!("no closed form: {e}"));
            return Ok(Some(s));
        }
    };
    let second = Env::new(problem, &|n| env.values[n] * SECOND_POINT);
    let points = [Some((env, numeric)), second.ok().and_then(|e| at(e))];
    for (env, t_num) in points.into_iter().flatten() {
        let t_formula = match formula_value(&ratios, &env.values) {
            Ok(t) => t,
            Err(e) => {
                let at = point_text(problem, &env);
                s.notes
                    .push(format!("no closed form of the t = 0 kind: at {at}, {e}"));
                return Ok(Some(s));
            }
        };
        if (t_formula - t_num).abs() > AGREEMENT * t_num {
            s.notes.push(format!(
                "no closed form of the t = 0 kind: at {} the numeric T_min = {t_num:.6} s \
                 exceeds max_i T_i = {t_formula:.6} s, so the bound binds after t = 0",
                point_text(problem, &env)
            ));
            return Ok(Some(s));
        }
    }
    push_items(&mut s, &ratios);
    if let Some(k2) = scaling_factor(problem, &ratios)? {
        let label = "k_i² = T_i²/T² ([scaling] duration T; k = max_i k_i)";
        s.push("k_joint_squared", label, Value::ExprVector(k2));
    }
    Ok(Some(s))
}

/// T_i² = R_i for the joints whose t = 0 row is not identically zero.
struct Ratio {
    joint: usize,
    r: RatFun,
}

/// The first point of the symbols (each symbol alone, then all together, at
/// [`SCALES`]) where the numeric solution exists and binds somewhere: its env and T_min.
fn first_point(problem: &Problem) -> Option<(Env<'_>, f64)> {
    first_point_with(problem, &at)
}

/// The first point of the symbols, as [`first_point`], where `run` gives a time.
pub(super) fn first_point_with<'p>(
    problem: &'p Problem,
    run: &dyn Fn(Env<'p>) -> Option<(Env<'p>, f64)>,
) -> Option<(Env<'p>, f64)> {
    let free = problem.free_symbols();
    let mut points: Vec<HashMap<String, f64>> = Vec::new();
    for k in SCALES {
        for s in &free {
            let mut p: HashMap<String, f64> = free.iter().map(|n| (n.clone(), 1.0)).collect();
            p.insert(s.clone(), k);
            points.push(p);
        }
        points.push(free.iter().map(|n| (n.clone(), k)).collect());
    }
    points
        .into_iter()
        .find_map(|p| run(Env::new(problem, &|n| p.get(n).copied().unwrap_or(1.0)).ok()?))
}

/// Whether the search for a check point may run the solver at `values`: every free
/// symbol at a value of [`SCALES`] or such a value times [`SECOND_POINT`] (the points of
/// [`first_point_with`] and their second points). Only such runs are worth remembering
/// for it ([`compute::memo`]); whether a run is remembered changes no number.
pub(super) fn may_ask(problem: &Problem, values: &std::collections::BTreeMap<String, f64>) -> bool {
    let listed = |v: f64| SCALES.iter().any(|&k| v == k || v == k * SECOND_POINT);
    problem
        .symbols
        .iter()
        .filter(|s| s.value.is_none())
        .all(|s| values.get(&s.name).is_some_and(|&v| listed(v)))
}

/// The env and the numeric T_min there, when the shape is bounded and feasible (a
/// point already run, by the parametric driver or here, looked up in
/// [`compute::memo`]).
fn at(env: Env<'_>) -> Option<(Env<'_>, f64)> {
    let input = input::read(&env).ok()?;
    let key = compute::memo::key(&input);
    let t = match compute::memo::lookup(&key) {
        Some(t) => t,
        None => {
            let t = compute::memo::t_min(&compute::run(&input));
            compute::memo::record(key, t);
            t
        }
    };
    t.map(|t| (env, t))
}

/// σ″(0) of the shape, exactly, as numerator and denominator, for a fixed shape along
/// a joint-space line; bang-coast-bang with phase φ: σ″(0) = 1/(φ(1 − φ)).
fn start_acceleration(problem: &Problem, env: &Env) -> anyhow::Result<Option<(Expr, Expr)>> {
    let input = input::read(env)?;
    let (Profile::Shape(shape), Case::Shaped { space, .. }) = (input.profile, &input.case) else {
        return Ok(None);
    };
    if *space != Space::Joint {
        return Ok(None);
    }
    let one = Expr::int(1);
    Ok(match shape {
        Shape::Cubic => Some((Expr::int(6), one)),
        Shape::BangBang => Some((Expr::int(4), one)),
        Shape::Harmonic => Some((
            &Expr::param(PI) * &Expr::param(PI) * &Expr::ratio(1, 2),
            one,
        )),
        Shape::Trapezoidal { .. } => {
            let tr = problem.doc.trajectory.as_ref();
            let f = tr.and_then(|t| t.accel_fraction.as_ref());
            let f = exact(problem, f.expect("read by the input pass"))?;
            let den = &f * &(&one - &f);
            Some((one, den))
        }
        Shape::Quintic | Shape::Cycloidal => None,
    })
}

/// A number of the file, exactly, in the declared symbols.
pub(super) fn exact(problem: &Problem, n: &Num) -> anyhow::Result<Expr> {
    let sy = Symbols {
        params: Some(problem.symbols.iter().map(|s| s.name.clone()).collect()),
        ..Default::default()
    };
    let ast = n.ast().map_err(anyhow::Error::msg)?;
    Ok(to_expr(&ast, &sy)?)
}

/// q₀ substituted into an expression of the chain: revolute joints by their exact
/// angle, prismatic ones by their exact value.
pub(super) fn at_start(e: &Expr, start: &[JointStart]) -> anyhow::Result<Expr> {
    let mut out = e.clone();
    for (i, s) in start.iter().enumerate() {
        let j = i as u16 + 1;
        out = match s {
            JointStart::Angle(a) => out.subst_angle(j, a),
            JointStart::Value(v) => out.subst(Var::q(j), v)?,
        };
    }
    Ok(out)
}

pub(super) enum JointStart {
    Angle(crate::symbolic::Angle),
    Value(Expr),
}

/// q₀ and Δq exactly: an angle and π·k + r for revolute joints, expressions for
/// prismatic ones.
pub(super) fn start_and_span(
    problem: &Problem,
    robot: &RobotSection,
) -> anyhow::Result<(Vec<JointStart>, Vec<Expr>)> {
    let tr = problem
        .doc
        .trajectory
        .as_ref()
        .expect("read by the input pass");
    let (a, b) = (tr.start.get_ref(), tr.goal.get_ref());
    let mut start = Vec::new();
    let mut span = Vec::new();
    for (i, l) in robot.links.get_ref().iter().enumerate() {
        if l.get_ref().joint.get_ref() == "R" {
            let x = angle(&a[i])?;
            span.push(match angle(&b[i]) {
                Ok(y) => angle_expr(&y.pi - &x.pi, &y.rest - &x.rest),
                // a goal angle written with symbols (`alpha`): Δq = goal − q₀ exactly
                Err(e) => match exact(problem, &b[i]) {
                    Ok(y) => &y - &angle_expr(x.pi.clone(), x.rest.clone()),
                    Err(_) => return Err(e),
                },
            });
            start.push(JointStart::Angle(x));
        } else {
            let (x, y) = (exact(problem, &a[i])?, exact(problem, &b[i])?);
            span.push(&y - &x);
            start.push(JointStart::Value(x));
        }
    }
    Ok((start, span))
}

/// An exact angle π·k + r, π the parameter [`PI`].
fn angle_expr(k: num_rational::BigRational, r: num_rational::BigRational) -> Expr {
    let pi = Expr::constant(Number::rational(k));
    let rest = Expr::constant(Number::rational(r));
    &(&pi * &Expr::param(PI)) + &rest
}

fn angle(n: &Num) -> anyhow::Result<crate::symbolic::Angle> {
    let ast = n.ast().map_err(anyhow::Error::msg)?;
    to_angle(&ast).map_err(|e| anyhow::anyhow!("a start or goal angle: {}", e.message))
}

/// R_i = s_i a_i / (τ_max,i − s_i g_i(q₀)) per joint with a_i ≢ 0, σ″(0) = `accel.0 /
/// accel.1`.
fn joint_ratios(
    problem: &Problem,
    robot: &RobotSection,
    env: &Env,
    accel: &(Expr, Expr),
) -> anyhow::Result<Vec<Ratio>> {
    let sym = sym_chain(problem, robot)?;
    let model = lagrange::lagrange(&sym, &Budget::new("Lagrangian", lagrange::BUDGET))?;
    let (start, span) = start_and_span(problem, robot)?;
    let bounds = problem.doc.bounds.as_ref().expect("a bounded shape");
    let mut out = Vec::new();
    for i in 0..model.n {
        let mut a = Expr::zero();
        for (mij, dq) in model.m[i].iter().zip(&span) {
            a += &(&at_start(mij, &start)? * dq);
        }
        let a = &a * &accel.0;
        if a.is_zero() {
            continue;
        }
        let g = at_start(&model.g[i], &start)?;
        let tau = match &bounds.torque {
            NumOrVec::One(x) => exact(problem, x)?,
            NumOrVec::Many(xs, _) => exact(problem, &xs[i])?,
        };
        let (a, g) = if value(&a, &env.values)? < 0.0 {
            (-a, -g)
        } else {
            (a, g)
        };
        out.push(Ratio {
            joint: i,
            r: RatFun::new(a, &accel.1 * &(&tau - &g))?,
        });
    }
    Ok(out)
}

/// The number of an exact expression at the symbols' values (π for [`PI`]).
pub(super) fn value(
    e: &Expr,
    values: &std::collections::BTreeMap<String, f64>,
) -> anyhow::Result<f64> {
    let vars: Vec<Var> = e.vars().into_iter().collect();
    let mut xs = Vec::with_capacity(vars.len());
    for v in &vars {
        let name = v.name();
        xs.push(match values.get(&name) {
            Some(x) => *x,
            None if name == PI => std::f64::consts::PI,
            None => anyhow::bail!("`{name}` has no value"),
        });
    }
    Ok(compile(e, &vars)?.eval(&xs))
}

/// max_i √R_i at the symbols' values.
fn formula_value(
    ratios: &[Ratio],
    values: &std::collections::BTreeMap<String, f64>,
) -> anyhow::Result<f64> {
    let mut t: f64 = 0.0;
    for r in ratios {
        let t2 = value(&r.r.num, values)? / value(&r.r.den, values)?;
        if !t2.is_finite() {
            anyhow::bail!("T_{}² is not a finite number", r.joint + 1);
        }
        if t2 <= 0.0 {
            anyhow::bail!("T_{}² = {t2:.6} is not positive", r.joint + 1);
        }
        t = t.max(t2.sqrt());
    }
    Ok(t)
}

pub(super) fn point_text(problem: &Problem, env: &Env) -> String {
    let free: BTreeSet<String> = problem.free_symbols().into_iter().collect();
    let parts: Vec<String> = free
        .iter()
        .map(|s| format!("{s} = {}", env.values[s]))
        .collect();
    parts.join(", ")
}

/// `T_joint` (√R_i per joint) and `T_min` (their maximum), in three notations.
fn push_items(s: &mut Section, ratios: &[Ratio]) {
    let roots: Vec<Expression> = ratios
        .iter()
        .map(|r| {
            let n = r.r.notations();
            Expression {
                text: format!("√({})", n.text),
                infix: format!("sqrt({})", n.infix),
                latex: format!("\\sqrt{{{}}}", n.latex),
            }
        })
        .collect();
    let joints: Vec<String> = ratios.iter().map(|r| (r.joint + 1).to_string()).collect();
    let t_min = maximum(&roots);
    let squares = ratios.iter().map(|r| Expression::of_ratfun(&r.r)).collect();
    s.push(
        "T_joint_squared",
        &format!("T_i² at t = 0, joints {}", joints.join(", ")),
        Value::ExprVector(squares),
    );
    s.push("T_min", "T_min = max_i T_i", Value::Text(t_min.text));
    s.notes.push(format!(
        "T_i² = s_i σ″(0) (M(q₀) Δq)_i / (τ_max,i − s_i g_i(q₀)), exact from the symbolic model: \
         max_i T_i is always a lower bound of T_min, and equals it where the bound binds at \
         t = 0, as it does at the two points of the symbols where it was checked against the \
         numeric T_min (relative {AGREEMENT:e})"
    ));
}

/// k = T_min/T for `[scaling] duration` T under the same bounds (no own `torque`).
fn scaling_factor(problem: &Problem, ratios: &[Ratio]) -> anyhow::Result<Option<Vec<Expression>>> {
    let Some(sc) = problem
        .doc
        .scaling
        .as_ref()
        .filter(|sc| sc.torque.is_none())
    else {
        return Ok(None);
    };
    let d = exact(problem, &sc.duration)?;
    let d2 = RatFun::from(&d * &d);
    let mut out = Vec::new();
    for r in ratios {
        let k2 = r.r.div(&d2)?;
        out.push(Expression::of_ratfun(&k2));
    }
    Ok(Some(out))
}

/// max(a, b, …) in text and LaTeX; in infix (SymPy-readable and for `--check`) as
/// nested (a + b + abs(a − b))/2.
fn maximum(xs: &[Expression]) -> Expression {
    maximum_of(xs, "max")
}

/// `name` = "max" or "min" of the entries (infix (a + b ± abs(a − b))/2).
pub(super) fn maximum_of(xs: &[Expression], name: &str) -> Expression {
    let sign = if name == "min" { "-" } else { "+" };
    if xs.len() == 1 {
        return xs[0].clone();
    }
    let join =
        |f: fn(&Expression) -> &str, sep: &str| xs.iter().map(f).collect::<Vec<_>>().join(sep);
    let mut infix = xs[0].infix.clone();
    for x in &xs[1..] {
        infix = format!(
            "(({infix}) + ({b}) {sign} abs(({infix}) - ({b})))/2",
            b = x.infix
        );
    }
    Expression {
        text: format!("{name}({})", join(|e| &e.text, ", ")),
        infix,
        latex: format!("\\{name}\\left({}\\right)", join(|e| &e.latex, ", ")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_maximum_reads_back_as_the_larger_value() {
        let e = |s: &str| Expression {
            text: s.into(),
            infix: s.into(),
            latex: s.into(),
        };
        let m = maximum(&[e("2"), e("sqrt(10)"), e("3")]);
        let ast = crate::symbolic::grammar::parse(&m.infix).unwrap();
        let v = ast.eval(&|_| None).unwrap();
        assert!((v - 10f64.sqrt()).abs() < 1e-15);
        assert_eq!(m.text, "max(2, sqrt(10), 3)");
    }

    /// Every point the search may ask for, first or second, is one the solver
    /// remembers; the parametric driver's probe point is not.
    #[test]
    fn the_points_of_the_search_are_remembered() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/problems/apr2023_ex6_symbolic.toml"
        );
        let problem = crate::problem::load(std::path::Path::new(path)).expect("shipped");
        let asked = std::cell::Cell::new(0);
        let none = first_point_with(&problem, &|env| {
            assert!(may_ask(&problem, &env.values), "{:?}", env.values);
            let second = Env::new(&problem, &|n| env.values[n] * SECOND_POINT).expect("env");
            assert!(may_ask(&problem, &second.values), "{:?}", second.values);
            asked.set(asked.get() + 1);
            None
        });
        assert!(none.is_none());
        assert_eq!(asked.get(), 5 * (problem.free_symbols().len() + 1));
        let probe = Env::new(&problem, &|_| crate::solvers::parametric::PROBE).expect("env");
        assert!(!may_ask(&problem, &probe.values));
    }
}
