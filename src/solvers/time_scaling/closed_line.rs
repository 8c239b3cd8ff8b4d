//! The closed-form minimum time of `profile = "minimum_time"` with symbolic data: the
//! rest-to-rest line under |τ_i| ≤ τ_max,i (and |q̇_i| ≤ V_i) with constant dynamics
//! τ = m ṗ̇ + c ṗ² + g along it.
//!
//! The path coordinate is p = L s: L = |Δq_j| in joint j's own units when only joint j
//! moves, else L = 1 (s ∈ [0, 1]); the direction δ = Δq/L. Then m_i = (M(q₀) δ)_i,
//! c_i = Σ_jk Γ_ijk(q₀) δ_j δ_k and g_i = g_i(q₀) exactly from the symbolic model. A joint
//! with m_i ≢ 0 bounds the acceleration and deceleration,
//!
//!   A_i = (τ_max,i − s_i g_i)/|m_i|,  D_i = (τ_max,i + s_i g_i)/|m_i|  (s_i = sign m_i),
//!
//! one with m_i ≡ 0, c_i ≢ 0 the speed, V_i² = (τ_max,i − σ_i g_i)/|c_i| (σ_i = sign c_i,
//! the centripetal force of an RP arm on a circle), and so does `bounds.velocity`,
//! V_j² = (V_j L/|Δq_j|)². With A = min A_i, D = min D_i, V = min V_i:
//!
//!   T* = L/V + V/(2A) + V/(2D)   (bang-coast-bang) when L ≥ V²/(2A) + V²/(2D),
//!   T* = √(2L(A + D)/(A D))      (bang-bang) otherwise,
//!
//! which for A = D (no gravity along the line) is the course's T* = L/V + V/A when
//! L ≥ V²/A, else 2√(L/A). The signs are read at the probe point, and the formula is
//! stated only after it matches the numeric T* at two points (relative 1e−9).

use super::closed::{self, exact, maximum_of, point_text, value, AGREEMENT, SECOND_POINT};
use super::compute::{self, Solution};
use super::input::{self, Profile};
use crate::algorithms::lagrange;
use crate::problem::robot::exact::sym_chain;
use crate::problem::robot::RobotSection;
use crate::problem::{Env, NumOrVec, Problem};
use crate::report::{Expression, Section, Value};
use crate::symbolic::{Budget, Expr, RatFun};
use std::collections::BTreeMap;

/// The bounds of the line in the path coordinate, exact.
struct LineBounds {
    /// L and, when one joint moves, its index.
    length: Expr,
    single: Option<usize>,
    /// (joint, A_i, D_i) per joint with m_i ≢ 0.
    accel: Vec<(usize, RatFun, RatFun)>,
    /// (what, V_i²) per speed bound: a joint's c_i ṗ² or a `bounds.velocity` entry.
    speed: Vec<(String, RatFun)>,
    /// Whether some g_i ≢ 0 among the accelerating joints (A_i ≠ D_i).
    gravity: bool,
}

/// The section `closed_form` of a `minimum_time` file with free symbols; `None` for
/// other profiles or where the numeric line has no solution at any probe point.
pub fn section(problem: &Problem) -> anyhow::Result<Option<Section>> {
    let Some(robot) = &problem.doc.robot else {
        return Ok(None);
    };
    let Some((env, numeric)) = closed::first_point_with(problem, &line_time) else {
        return Ok(None);
    };
    let mut s = Section::new("closed_form", "Closed-form minimum time (symbolic data)");
    let lb = match line_bounds(problem, robot, &env) {
        Ok(lb) => lb,
        Err(e) => {
            s.notes.push(format!("no closed form: {e}"));
            return Ok(Some(s));
        }
    };
    let second = Env::new(problem, &|n| env.values[n] * SECOND_POINT);
    let points = [Some((env, numeric)), second.ok().and_then(line_time)];
    let mut branches = Vec::new();
    for (env, t_num) in points.into_iter().flatten() {
        let at = point_text(problem, &env);
        let (t, coast) = match formula_value(&lb, &env.values) {
            Ok(x) => x,
            Err(e) => {
                s.notes.push(format!("no closed form: at {at}, {e}"));
                return Ok(Some(s));
            }
        };
        if (t - t_num).abs() > AGREEMENT * t_num {
            s.notes.push(format!(
                "no closed form: at {at} the formula gives {t:.6} s, the numeric T* = {t_num:.6} s"
            ));
            return Ok(Some(s));
        }
        branches.push(format!("{} at {at}", branch_name(&lb, coast)));
    }
    push_items(&mut s, &lb);
    s.push(
        "branch",
        "branch where checked",
        Value::Text(branches.join("; ")),
    );
    Ok(Some(s))
}

/// The branch that holds and its condition, as [`with_coast`] writes it.
fn branch_name(lb: &LineBounds, coast: bool) -> &'static str {
    match (coast, lb.speed.is_empty(), lb.gravity) {
        (false, true, _) => "bang-bang (no speed bound)",
        (true, _, false) => "bang-coast-bang (L ≥ V²/A)",
        (false, _, false) => "bang-bang (L < V²/A)",
        (true, _, true) => "bang-coast-bang (L ≥ V²/(2A) + V²/(2D))",
        (false, _, true) => "bang-bang (L < V²/(2A) + V²/(2D))",
    }
}

/// The env and the numeric T* of the line there.
fn line_time(env: Env<'_>) -> Option<(Env<'_>, f64)> {
    let input = input::read(&env).ok()?;
    if !matches!(input.profile, Profile::MinimumTime) {
        return None;
    }
    let t = match compute::run(&input).ok()? {
        Solution::MinimumTime(lt) => lt.line.total(),
        _ => return None,
    };
    t.is_finite().then_some((env, t))
}

/// L, δ and the exact per-joint bounds at q₀.
fn line_bounds(problem: &Problem, robot: &RobotSection, env: &Env) -> anyhow::Result<LineBounds> {
    let sym = sym_chain(problem, robot)?;
    let model = lagrange::lagrange(&sym, &Budget::new("Lagrangian", lagrange::BUDGET))?;
    let (start, span) = closed::start_and_span(problem, robot)?;
    let moving: Vec<usize> = (0..span.len()).filter(|&j| !span[j].is_zero()).collect();
    let (length, single, dir) = match moving.as_slice() {
        [j] => {
            let sign = if value(&span[*j], &env.values)? < 0.0 {
                -1
            } else {
                1
            };
            let mut dir = vec![Expr::zero(); span.len()];
            dir[*j] = Expr::int(sign);
            (&Expr::int(sign) * &span[*j], Some(*j), dir)
        }
        _ => (Expr::int(1), None, span.clone()),
    };
    let bounds = problem.doc.bounds.as_ref().expect("read by the input pass");
    let mut lb = LineBounds {
        length,
        single,
        accel: Vec::new(),
        speed: Vec::new(),
        gravity: false,
    };
    for i in 0..model.n {
        let (m, c) = line_terms(&model, i, &dir, &start)?;
        let g = closed::at_start(&model.g[i], &start)?;
        let tau = match &bounds.torque {
            NumOrVec::One(x) => exact(problem, x)?,
            NumOrVec::Many(xs, _) => exact(problem, &xs[i])?,
        };
        push_joint(&mut lb, env, i, (m, c, g), tau)?;
    }
    velocity_bounds(problem, &mut lb, &span)?;
    Ok(lb)
}

/// m_i = (M(q₀) δ)_i and c_i = Σ_jk Γ_ijk(q₀) δ_j δ_k.
fn line_terms(
    model: &lagrange::Model,
    i: usize,
    dir: &[Expr],
    start: &[closed::JointStart],
) -> anyhow::Result<(Expr, Expr)> {
    let mut m = Expr::zero();
    let mut c = Expr::zero();
    for (j, dj) in dir.iter().enumerate().filter(|(_, d)| !d.is_zero()) {
        m += &(&closed::at_start(&model.m[i][j], start)? * dj);
        for (k, dk) in dir.iter().enumerate().filter(|(_, d)| !d.is_zero()) {
            let ck = closed::at_start(&model.christoffel[i][j][k], start)?;
            c += &(&(&ck * dj) * dk);
        }
    }
    Ok((m, c))
}

/// Joint i's bound: acceleration (m_i ≢ 0, then c_i ≡ 0 is required) or speed.
fn push_joint(
    lb: &mut LineBounds,
    env: &Env,
    i: usize,
    (m, c, g): (Expr, Expr, Expr),
    tau: Expr,
) -> anyhow::Result<()> {
    match (m.is_zero(), c.is_zero()) {
        (false, true) => {
            let (am, sg) = oriented(&m, &g, env)?;
            lb.gravity |= !g.is_zero();
            lb.accel.push((
                i,
                RatFun::new(&tau - &sg, am.clone())?,
                RatFun::new(&tau + &sg, am)?,
            ));
        }
        (true, false) => {
            let (ac, sg) = oriented(&c, &g, env)?;
            let what = format!("joint {} (c ṗ²)", i + 1);
            lb.speed.push((what, RatFun::new(&tau - &sg, ac)?));
        }
        (false, false) => anyhow::bail!(
            "joint {} has both m and c ṗ² along the line (a phase-plane problem)",
            i + 1
        ),
        (true, true) => {}
    }
    Ok(())
}

/// (|x|, s g) with s the sign of x at the probe point.
fn oriented(x: &Expr, g: &Expr, env: &Env) -> anyhow::Result<(Expr, Expr)> {
    Ok(match value(x, &env.values)? < 0.0 {
        true => (-x.clone(), -g.clone()),
        false => (x.clone(), g.clone()),
    })
}

/// `bounds.velocity`: V_j² L²/Δq_j² per moving joint.
fn velocity_bounds(problem: &Problem, lb: &mut LineBounds, span: &[Expr]) -> anyhow::Result<()> {
    let Some(v) = problem
        .doc
        .bounds
        .as_ref()
        .and_then(|b| b.velocity.as_ref())
    else {
        return Ok(());
    };
    for (j, dq) in span.iter().enumerate().filter(|(_, d)| !d.is_zero()) {
        let vj = match v {
            NumOrVec::One(x) => exact(problem, x)?,
            NumOrVec::Many(xs, _) => exact(problem, &xs[j])?,
        };
        let l2 = &lb.length * &lb.length;
        let r = RatFun::new(&(&vj * &vj) * &l2, dq * dq)?;
        lb.speed.push((format!("joint {} (|q̇| ≤ V)", j + 1), r));
    }
    Ok(())
}

/// T* and whether it coasts, at the symbols' values.
fn formula_value(lb: &LineBounds, values: &BTreeMap<String, f64>) -> anyhow::Result<(f64, bool)> {
    let at =
        |r: &RatFun| -> anyhow::Result<f64> { Ok(value(&r.num, values)? / value(&r.den, values)?) };
    let min = |xs: Vec<f64>| xs.into_iter().fold(f64::INFINITY, f64::min);
    let a = min(lb
        .accel
        .iter()
        .map(|x| at(&x.1))
        .collect::<anyhow::Result<_>>()?);
    let d = min(lb
        .accel
        .iter()
        .map(|x| at(&x.2))
        .collect::<anyhow::Result<_>>()?);
    let v2 = min(lb
        .speed
        .iter()
        .map(|x| at(&x.1))
        .collect::<anyhow::Result<_>>()?);
    let l = value(&lb.length, values)?;
    // V² is +∞ without a speed bound
    let finite = [a, d, l].iter().all(|x| x.is_finite() && *x > 0.0);
    if !finite || v2.is_nan() || v2 <= 0.0 {
        anyhow::bail!("A, D, V² or L is not a finite positive number (no finite minimum time)");
    }
    let v = v2.sqrt();
    let coast = v.is_finite() && l >= v2 / (2.0 * a) + v2 / (2.0 * d);
    Ok(match coast {
        true => (l / v + v / (2.0 * a) + v / (2.0 * d), true),
        false => ((2.0 * l * (a + d) / (a * d)).sqrt(), false),
    })
}

/// The items: `L`, `accel_max` (A_i), `decel_max` (D_i, under gravity), `speed_squared`
/// (V_i²) and `T_min` (both branches and the condition, as text).
fn push_items(s: &mut Section, lb: &LineBounds) {
    let unit = match lb.single {
        Some(j) => format!("p = q{} − q{}(0) in its own units", j + 1, j + 1),
        None => "p = s ∈ [0, 1]".into(),
    };
    s.push(
        "L",
        &format!("L ({unit})"),
        Value::Expr(Expression::of_expr(&lb.length)),
    );
    let exprs = |xs: Vec<&RatFun>| {
        xs.into_iter()
            .map(Expression::of_ratfun)
            .collect::<Vec<_>>()
    };
    let joints = |xs: &[(usize, RatFun, RatFun)]| {
        xs.iter()
            .map(|x| (x.0 + 1).to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let a = exprs(lb.accel.iter().map(|x| &x.1).collect());
    let d = exprs(lb.accel.iter().map(|x| &x.2).collect());
    let v = exprs(lb.speed.iter().map(|x| &x.1).collect());
    let label = format!(
        "A_i = (τ_max,i − s_i g_i)/|m_i|, joints {}",
        joints(&lb.accel)
    );
    s.push("accel_max", &label, Value::ExprVector(a.clone()));
    if lb.gravity {
        let label = format!(
            "D_i = (τ_max,i + s_i g_i)/|m_i|, joints {}",
            joints(&lb.accel)
        );
        s.push("decel_max", &label, Value::ExprVector(d.clone()));
    }
    let (at, dt) = (minimum_text(&a), minimum_text(&d));
    let t_min = match v.is_empty() {
        true => bang_only(lb, &at, &dt),
        false => {
            let names: Vec<&str> = lb.speed.iter().map(|x| x.0.as_str()).collect();
            let label = format!("V_i² (speed bounds: {})", names.join(", "));
            s.push("speed_squared", &label, Value::ExprVector(v.clone()));
            with_coast(lb, &at, &dt, &format!("√({})", minimum_text(&v)))
        }
    };
    s.push("T_min", "T* (branch and condition)", Value::Text(t_min));
}

/// min(…) of the entries' text, or the one entry.
fn minimum_text(xs: &[Expression]) -> String {
    maximum_of(xs, "min").text
}

/// T* without a speed bound: bang-bang.
fn bang_only(lb: &LineBounds, a: &str, d: &str) -> String {
    let l = Expression::of_expr(&lb.length).text;
    match lb.gravity {
        false => format!("A = {a}: T* = 2√(L/A) (bang-bang), L = {l}"),
        true => format!("A = {a}, D = {d}: T* = √(2L(A + D)/(A D)) (bang-bang), L = {l}"),
    }
}

/// T* with a speed bound V: the two branches and the condition.
fn with_coast(lb: &LineBounds, a: &str, d: &str, v: &str) -> String {
    let l = Expression::of_expr(&lb.length).text;
    match lb.gravity {
        false => format!(
            "A = {a}, V = {v}, L = {l}: T* = L/V + V/A if L ≥ V²/A (bang-coast-bang), else \
             T* = 2√(L/A) (bang-bang)"
        ),
        true => format!(
            "A = {a}, D = {d}, V = {v}, L = {l}: T* = L/V + V/(2A) + V/(2D) if L ≥ V²/(2A) + \
             V²/(2D) (bang-coast-bang), else T* = √(2L(A + D)/(A D)) (bang-bang)"
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounds(l: i64, a: i64, d: i64, v2: Option<i64>) -> LineBounds {
        let r = |x: i64| RatFun::from(Expr::int(x));
        LineBounds {
            length: Expr::int(l),
            single: Some(0),
            accel: vec![(0, r(a), r(d))],
            speed: v2.map(|v| ("v".to_string(), r(v))).into_iter().collect(),
            gravity: a != d,
        }
    }

    /// The course's branches (A = D): L = 3, A = 2, V² = 4: L ≥ V²/A = 2, so
    /// T* = L/V + V/A = 1.5 + 1 = 2.5; V² = 9: L < 4.5, T* = 2√(L/A) = √6. Under
    /// gravity (A = 1, D = 3, V² = 1): T* = L/V + V/(2A) + V/(2D) = 3 + 1/2 + 1/6.
    #[test]
    fn both_branches_of_the_minimum_time() {
        let values = BTreeMap::new();
        let (t, coast) = formula_value(&bounds(3, 2, 2, Some(4)), &values).unwrap();
        assert!(coast && (t - 2.5).abs() < 1e-15, "{t}");
        let (t, coast) = formula_value(&bounds(3, 2, 2, Some(9)), &values).unwrap();
        assert!(!coast && (t - 6f64.sqrt()).abs() < 1e-15, "{t}");
        let (t, coast) = formula_value(&bounds(3, 1, 3, Some(1)), &values).unwrap();
        assert!(coast && (t - (3.0 + 0.5 + 1.0 / 6.0)).abs() < 1e-15, "{t}");
        // no speed bound: bang-bang √(2L(A + D)/(A D))
        let (t, coast) = formula_value(&bounds(3, 1, 3, None), &values).unwrap();
        assert!(!coast && (t - 8f64.sqrt()).abs() < 1e-15, "{t}");
    }
}
