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
//!
//! The matrices are read by [`super::input`]; the tests of a factorization are
//! `Model::factorizes` and `Model::skew_with` of [`crate::algorithms::lagrange`].

use crate::symbolic::linalg;
use crate::symbolic::sign::{Assumptions, Sign};
use crate::symbolic::Expr;
use std::collections::BTreeSet;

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
pub enum InertiaVerdict {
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
pub fn positive_definite(minors: &[Expr], positive: &Assumptions) -> Option<InertiaVerdict> {
    let non_positive = |e: &Expr| matches!(positive.sign(e), Sign::Negative | Sign::Zero);
    for (k, d) in minors.iter().enumerate() {
        if non_positive(d) {
            return Some(InertiaVerdict::FailsAt(format!("Δ{}", k + 1)));
        }
    }
    if minors.iter().all(|d| positive.sign(d) == Sign::Positive) {
        return Some(InertiaVerdict::Always);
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
                return Some(InertiaVerdict::FailsAt(format!(
                    "Δ{} at {}",
                    k + 1,
                    at.join(", ")
                )));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::{parse_expr, Symbols, Var};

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
            Some(InertiaVerdict::Always)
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
            Some(InertiaVerdict::FailsAt("Δ2".into()))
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
        assert_eq!(v, Some(InertiaVerdict::FailsAt("Δ2 at q2 = π/2".into())));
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
