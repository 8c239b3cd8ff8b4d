//! A given inertia matrix M(q) instead of a robot (`[dynamic_model] inertia = [[...]]`):
//! the Christoffel terms it implies, and the tests of the exercises "can this be the
//! inertia matrix of a robot?" and "is this S a valid factorization?".
//!
//! - symmetry, exact;
//! - dependence on q1 (reported, not judged: in relative coordinates no inertia matrix
//!   depends on q1, in absolute ones only differences q_j − q_1 appear);
//! - Sylvester's leading principal minors Δ_k = det M[1..k, 1..k], exact; M(q) ≻ 0 for all
//!   q iff every Δ_k > 0 for all q. Decided only when every Δ_k is a positive combination of
//!   monomials of symbols declared `positive` (then true), or some Δ_k is identically zero
//!   or negative (then false); otherwise the minors are the conditions;
//! - a factorization S(q, q̇) is valid when S q̇ = c(q, q̇); it has the skew property when
//!   Ṁ − 2S is skew-symmetric (both exact).
//!
//! See: Robotics 2, Midterm 2018-19, Ex. 1 and 4; 17 Jun 2019, Ex. 2.

use super::{expr_matrix, expr_vector};
use crate::algorithms::lagrange::Model;
use crate::error::InputError;
use crate::problem::{Num, NumMat, Problem};
use crate::report::{Section, Value};
use crate::symbolic::linalg;
use crate::symbolic::sign::{Assumptions, Sign};
use crate::symbolic::{to_expr, Expr, Symbols, Var};
use std::collections::{BTreeMap, BTreeSet};
use toml::Spanned;

/// What a matrix of the section may contain.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Allowed {
    /// Positions q1..qn only (an inertia matrix).
    Positions,
    /// Positions and velocities qd1..qdn (a factorization S(q, q̇)).
    Velocities,
}

fn symbols(problem: &Problem) -> Symbols {
    let declared: BTreeSet<String> = problem.symbols.iter().map(|s| s.name.clone()).collect();
    Symbols {
        params: Some(declared),
        ..Default::default()
    }
}

fn read_entry(
    problem: &Problem,
    sy: &Symbols,
    x: &Num,
    key: &str,
    n: usize,
    allowed: Allowed,
) -> Result<Expr, InputError> {
    let ast = x
        .ast()
        .map_err(|m| problem.error(key, x.span.clone(), m, None))?;
    let e = to_expr(&ast, sy).map_err(|m| {
        problem.error(
            key,
            x.span.clone(),
            format!("`{x}` has no exact symbolic form: {m}"),
            Some(
                "write it with + - * / ^ of the symbols, q1..qn, and cos/sin of joint angles"
                    .into(),
            ),
        )
    })?;
    for v in e.vars() {
        let bad = if let Some(j) = v.joint_q() {
            j as usize > n
        } else if let Some(j) = v.joint_qd() {
            allowed == Allowed::Positions || j as usize > n
        } else {
            v.is_joint()
        };
        if bad {
            let what = match allowed {
                Allowed::Positions => format!("q1..q{n}"),
                Allowed::Velocities => format!("q1..q{n} and qd1..qd{n}"),
            };
            return Err(problem.error(
                key,
                x.span.clone(),
                format!("`{x}` uses `{}`", v.name()),
                Some(format!("this {n}×{n} matrix may use {what} only")),
            ));
        }
    }
    Ok(e)
}

/// Reads an n × n matrix of expressions (n = its row count unless given).
pub fn read_matrix(
    problem: &Problem,
    m: &NumMat,
    key: &str,
    n: Option<usize>,
    allowed: Allowed,
) -> Result<Vec<Vec<Expr>>, InputError> {
    let rows = m.get_ref();
    let n = n.unwrap_or(rows.len());
    if n == 0 || n > super::MAX_JOINTS {
        return Err(problem.error(
            key,
            m.span(),
            format!("a {}×{} matrix", rows.len(), rows.len()),
            Some(format!("give 1 to {} rows", super::MAX_JOINTS)),
        ));
    }
    let sy = symbols(problem);
    let mut out = Vec::with_capacity(n);
    if rows.len() != n {
        return Err(problem.error(
            key,
            m.span(),
            format!("has {} rows, expected {n}", rows.len()),
            Some(format!("give an {n}×{n} matrix, one list per row")),
        ));
    }
    for (i, row) in rows.iter().enumerate() {
        if row.len() != n {
            return Err(problem.error(
                key,
                m.span(),
                format!("row {} has {} entries, expected {n}", i + 1, row.len()),
                Some(format!("give an {n}×{n} matrix, one list per row")),
            ));
        }
        let mut r = Vec::with_capacity(n);
        for (j, x) in row.iter().enumerate() {
            r.push(read_entry(
                problem,
                &sy,
                x,
                &format!("{key}[{i}][{j}]"),
                n,
                allowed,
            )?);
        }
        out.push(r);
    }
    Ok(out)
}

/// The given M(q), checked square and symmetric.
pub fn read_inertia(problem: &Problem, m: &NumMat) -> Result<Vec<Vec<Expr>>, InputError> {
    let key = "dynamic_model.inertia";
    let out = read_matrix(problem, m, key, None, Allowed::Positions)?;
    let n = out.len();
    for i in 0..n {
        for j in i + 1..n {
            if !(&out[i][j] - &out[j][i]).is_zero() {
                return Err(problem.error(
                    key,
                    m.span(),
                    format!("M is not symmetric: M[{i}][{j}] ≠ M[{j}][{i}]"),
                    Some(
                        "an inertia matrix is symmetric; give equal entries across the diagonal"
                            .into(),
                    ),
                ));
            }
        }
    }
    Ok(out)
}

/// Δ_k = det M[1..k, 1..k], k = 1..n.
pub fn leading_minors(m: &[Vec<Expr>]) -> Vec<Expr> {
    (1..=m.len())
        .map(|k| {
            let sub: Vec<Vec<Expr>> = m[..k].iter().map(|r| r[..k].to_vec()).collect();
            linalg::det(&sub)
        })
        .collect()
}

/// The verdict on M(q) ≻ 0 for every q, when the minors decide it.
#[derive(Clone, Debug, PartialEq)]
pub enum Definiteness {
    /// Every Δ_k is positive under the declared signs.
    Always,
    /// Δ_k ≤ 0 (identically, or under the declared signs) at the configuration given
    /// (text, e.g. "Δ2 at q2 = π/2"; "Δ2" alone when it holds for every q).
    FailsAt(String),
}

/// Joints that appear inside a harmonic and never polynomially (the angles that can be
/// sampled exactly).
fn sampled_angles(e: &Expr) -> Vec<u16> {
    let mut inside = BTreeSet::new();
    let mut poly = BTreeSet::new();
    for ((m, h), _) in e.terms() {
        if let Some(k) = h.freq() {
            inside.extend(k.pairs().iter().map(|p| p.0));
        }
        poly.extend(m.factors().iter().filter_map(|(v, _)| v.joint_q()));
    }
    inside.difference(&poly).copied().collect()
}

/// Sound verdict: `Always` when every Δ_k is positive under the declared signs;
/// `FailsAt` when some Δ_k is ≤ 0 identically, or at some configuration with the
/// angles in {0, π/2, π, −π/2} (a counterexample: M(q) is not positive definite
/// there); `None` when neither is shown.
pub fn positive_definite(minors: &[Expr], positive: &Assumptions) -> Option<Definiteness> {
    let non_positive = |e: &Expr| matches!(positive.sign(e), Sign::Negative | Sign::Zero);
    for (k, d) in minors.iter().enumerate() {
        if non_positive(d) {
            return Some(Definiteness::FailsAt(format!("Δ{}", k + 1)));
        }
    }
    if minors.iter().all(|d| positive.sign(d) == Sign::Positive) {
        return Some(Definiteness::Always);
    }
    const SAMPLES: [(i64, i64, &str); 4] =
        [(0, 1, "0"), (1, 2, "π/2"), (1, 1, "π"), (-1, 2, "−π/2")];
    for (k, d) in minors.iter().enumerate() {
        let joints = sampled_angles(d);
        if joints.is_empty() || joints.len() > 4 {
            continue;
        }
        let total = SAMPLES.len().pow(joints.len() as u32);
        for code in 0..total {
            let mut e = d.clone();
            let mut at = Vec::new();
            let mut c = code;
            for &j in &joints {
                let (p, q, name) = SAMPLES[c % SAMPLES.len()];
                c /= SAMPLES.len();
                e = e.subst_angle(j, &crate::symbolic::Angle::pi_times(p, q));
                at.push(format!("q{j} = {name}"));
            }
            if e.vars().iter().any(|v| v.is_joint()) {
                continue;
            }
            if non_positive(&e) {
                return Some(Definiteness::FailsAt(format!(
                    "Δ{} at {}",
                    k + 1,
                    at.join(", ")
                )));
            }
        }
    }
    None
}

/// The definiteness section of a given M.
pub fn definiteness_section(m: &[Vec<Expr>], positive: &Assumptions) -> Section {
    let mut s = Section::new(
        "definiteness",
        "Can M(q) be an inertia matrix? (symmetric, positive definite for all q)",
    );
    let q1 = Var::q(1);
    let depends = m.iter().flatten().any(|e| e.vars().contains(&q1));
    s.push("depends_on_q1", "M depends on q1", Value::Bool(depends));
    let minors = leading_minors(m);
    s.push(
        "minors",
        "leading principal minors Δ_k (Sylvester: M ≻ 0 iff every Δ_k > 0)",
        expr_vector(&minors),
    );
    match positive_definite(&minors, positive) {
        Some(Definiteness::Always) => {
            s.push(
                "positive_definite",
                "M(q) ≻ 0 for every q (every Δ_k > 0 under the declared signs)",
                Value::Bool(true),
            );
        }
        Some(Definiteness::FailsAt(at)) => {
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

/// The factorization section: for each named S, S q̇ = c and the skew property.
pub fn factorizations_section(
    problem: &Problem,
    model: &Model,
    f: &Spanned<BTreeMap<String, NumMat>>,
) -> Result<Section, InputError> {
    let mut s = Section::new(
        "factorizations",
        "Given factorizations S(q, q̇): c = S q̇ and Ṁ − 2S skew-symmetric (exact)",
    );
    for (name, m) in f.get_ref() {
        let key = format!("dynamic_model.factorizations.{name}");
        let valid_name =
            !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !valid_name {
            return Err(problem.error(
                &key,
                f.span(),
                format!("`{name}` is not a usable name"),
                Some("use letters, digits and _ (e.g. S1)".into()),
            ));
        }
        let sm = read_matrix(problem, m, &key, Some(model.n), Allowed::Velocities)?;
        s.push(name, &format!("{name}(q, q̇)"), expr_matrix(&sm));
        s.push(
            &format!("{name}_factorizes"),
            &format!("{name} q̇ = c(q, q̇)"),
            Value::Bool(model.factorizes(&sm)),
        );
        s.push(
            &format!("{name}_skew"),
            &format!("Ṁ − 2 {name} skew-symmetric"),
            Value::Bool(model.skew_with(&sm)),
        );
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::parse_expr;

    fn ex(s: &str) -> Expr {
        parse_expr(s, &Symbols::default()).expect("parses")
    }

    fn mat(rows: &[&[&str]]) -> Vec<Vec<Expr>> {
        rows.iter()
            .map(|r| r.iter().map(|x| ex(x)).collect())
            .collect()
    }

    // See: Robotics 2, Midterm 2018-19, Ex. 1: MC = [[a1 + 2a2c2, a1 + a2c2], [·, a1]] has
    // det = −a2² c2², never positive.
    #[test]
    fn sylvester_minors_are_exact() {
        let m = mat(&[
            &["a1 + 2*a2*cos(q2)", "a1 + a2*cos(q2)"],
            &["a1 + a2*cos(q2)", "a1"],
        ]);
        let d = leading_minors(&m);
        assert_eq!(d[0], ex("a1 + 2*a2*cos(q2)"));
        assert_eq!(d[1], ex("-a2^2*cos(q2)^2"));
    }

    // See: Robotics 2, Midterm 2018-19, Ex. 1: MD = [[m1 + m2, −m2/2], [·, m2]] (2P arm, the
    // second axis twisted by 120°) is an inertia matrix for positive masses.
    #[test]
    fn positive_masses_decide_definiteness() {
        let m = mat(&[&["m1 + m2", "-m2/2"], &["-m2/2", "m2"]]);
        let pos = Assumptions::new([Var::param("m1"), Var::param("m2")]);
        assert_eq!(
            positive_definite(&leading_minors(&m), &pos),
            Some(Definiteness::Always)
        );
        // Without declared signs nothing is decided.
        assert_eq!(
            positive_definite(&leading_minors(&m), &Assumptions::default()),
            None
        );
        // A zero minor decides "no".
        let singular = mat(&[&["m1", "m1"], &["m1", "m1"]]);
        assert_eq!(
            positive_definite(&leading_minors(&singular), &pos),
            Some(Definiteness::FailsAt("Δ2".into()))
        );
    }

    // See: Robotics 2, Midterm 2018-19, Ex. 1: det MC = −a2² c2² vanishes at q2 = π/2.
    #[test]
    fn a_sampled_configuration_is_a_counterexample() {
        let m = mat(&[
            &["a1 + 2*a2*cos(q2)", "a1 + a2*cos(q2)"],
            &["a1 + a2*cos(q2)", "a1"],
        ]);
        let v = positive_definite(&leading_minors(&m), &Assumptions::default());
        assert_eq!(v, Some(Definiteness::FailsAt("Δ2 at q2 = π/2".into())));
        // det = a1 a2 − a3² cos²(q2 − q1) can be positive: nothing is shown.
        let mb = mat(&[&["a1", "a3*cos(q2 - q1)"], &["a3*cos(q2 - q1)", "a2"]]);
        assert_eq!(
            positive_definite(&leading_minors(&mb), &Assumptions::default()),
            None
        );
    }

    // See: Robotics 2, Midterm 2018-19, Ex. 4: M = [[a1, a2 s2], [·, a3]], c = (a2 c2 q̇2², 0);
    // S1 = [[0, a2 c2 q̇2], [0, 0]] has the skew property, S2 = S1 + [[q̇2, −q̇1], [0, 0]]
    // factorizes c without it.
    #[test]
    fn factorizations_are_told_apart() {
        let m = mat(&[&["a1", "a2*sin(q2)"], &["a2*sin(q2)", "a3"]]);
        let model = crate::algorithms::lagrange::from_inertia(m, vec![Expr::zero(), Expr::zero()]);
        assert_eq!(model.c[0], ex("a2*cos(q2)*qd2^2"));
        assert!(model.c[1].is_zero());
        let s1 = mat(&[&["0", "a2*cos(q2)*qd2"], &["0", "0"]]);
        let s2 = mat(&[&["qd2", "a2*cos(q2)*qd2 - qd1"], &["0", "0"]]);
        assert!(model.factorizes(&s1) && model.skew_with(&s1));
        assert!(model.factorizes(&s2) && !model.skew_with(&s2));
        assert!(model.skew_symmetric());
        let wrong = mat(&[&["0", "0"], &["0", "0"]]);
        assert!(!model.factorizes(&wrong));
    }
}
