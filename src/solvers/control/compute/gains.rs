//! Gain conditions: α ≥ sup_q ‖∂g/∂q‖ (exact where one entry of ∂g/∂q is non-zero, a
//! certified number by `define::bound::sup_norm` where every symbol has a value), the
//! sign conditions of each scheme, K_P,min > α, and the largest diagonal K_P under box
//! torque bounds at a given state.

use std::collections::HashMap;

use nalgebra::DMatrix;

use crate::define::ExactMatrix;
use crate::symbolic::{compile, Expr, Harmonic, RatFun, Var};

use super::{ControlError, Scheme, Setpoint, Terms};
use crate::solvers::control::input::ControlInput as Input;

/// The bound α of ‖∂g/∂q‖ over all q.
pub struct Alpha {
    /// Exact, when ∂g/∂q has one non-zero entry a·cos(k·q) or a·sin(k·q) (symbols > 0).
    pub exact: Option<Expr>,
    /// Σ_ij B_ij ≥ ‖B‖₂, exact, when every entry has such a bound B_ij (conservative).
    pub upper: Option<Expr>,
    /// The certified number and its method (every symbol with a value).
    pub number: Option<f64>,
    pub method: String,
    /// The joints (1-based) whose row or column of ∂g/∂q is not identically zero.
    pub joints: Vec<usize>,
}

/// A condition on the gains: its statement, and where the numbers decide it, the
/// deciding number and whether it holds.
pub struct Condition {
    pub key: &'static str,
    pub label: &'static str,
    pub text: String,
    pub value: Option<f64>,
    pub holds: Option<bool>,
}

/// The largest k_P,i of a diagonal K_P with |τ_i| ≤ T_i at the state of the file.
pub struct GainBounds {
    /// e = q_d − q at the state.
    pub error: Vec<f64>,
    /// τ_i without the K_P term (−K_D q̇ + g).
    pub rest: Vec<f64>,
    /// `None`: no bound (e_i = 0).
    pub kp_max: Vec<Option<f64>>,
}

/// Whether the scheme's conditions involve α.
pub fn needs_alpha(s: Scheme) -> bool {
    matches!(s, Scheme::PdGravityDesired | Scheme::IterativeLearning)
}

/// The number of an expression free of joint variables, when every symbol has a value.
pub fn number(e: &Expr, values: &HashMap<Var, f64>) -> Option<f64> {
    let vars: Vec<Var> = e.vars().into_iter().collect();
    if vars.iter().any(|v| !values.contains_key(v)) {
        return None;
    }
    let x: Vec<f64> = vars.iter().map(|v| values[v]).collect();
    let y = compile(e, &vars).ok()?.eval(&x);
    y.is_finite().then_some(y)
}

/// B_ij exactly: |a| for an entry a·h(k·q) with one harmonic h (a polynomial in the
/// symbols, all of one sign).
fn entry_bound(e: &Expr) -> Option<Expr> {
    let mut freq = None;
    let mut out = Expr::zero();
    let mut signs = (false, false);
    for ((m, h), c) in e.terms() {
        if m.factors().iter().any(|f| f.0.is_joint()) {
            return None;
        }
        let kind = (h.freq().cloned(), matches!(h, Harmonic::Sin(_)));
        if freq.get_or_insert(kind.clone()) != &kind {
            return None;
        }
        let neg = c.leading_sign() < 0;
        signs = (signs.0 || neg, signs.1 || !neg);
        out += Expr::term(c.clone(), m.clone(), Harmonic::One);
    }
    match signs {
        (true, true) => None,
        (true, false) => Some(-out),
        _ => Some(out),
    }
}

/// α for ∂g/∂q, exact where possible, else numeric, else explained.
pub fn alpha(dg: &[Vec<Expr>], values: &HashMap<Var, f64>) -> Result<Alpha, ControlError> {
    let n = dg.len();
    let nonzero: Vec<(usize, usize)> = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .filter(|&(i, j)| !dg[i][j].is_zero())
        .collect();
    let mut joints: Vec<usize> = nonzero.iter().flat_map(|&(i, j)| [i + 1, j + 1]).collect();
    joints.sort_unstable();
    joints.dedup();
    let bounds: Option<Vec<Expr>> = nonzero
        .iter()
        .map(|&(i, j)| entry_bound(&dg[i][j]))
        .collect();
    let exact = match (&bounds, nonzero.len()) {
        (_, 0) => Some(Expr::zero()),
        (Some(b), 1) => Some(b[0].clone()),
        _ => None,
    };
    let upper = bounds
        .filter(|b| b.len() > 1)
        .map(|b| b.iter().fold(Expr::zero(), |a, x| &a + x));
    let m = ExactMatrix::from_fn(n, n, |i, j| RatFun::from(dg[i][j].clone()));
    let (number, method) = match crate::define::bound::sup_norm(&m, &|v| values.get(&v).copied(), 0)
    {
        Ok((x, method)) => (Some(x), method),
        Err(f) => (None, f.message),
    };
    let exact_text = "exact: the only non-zero entry of ∂g/∂q is a·cos or a·sin of the joint angles, so sup ‖∂g/∂q‖ = |a| (symbols taken > 0)";
    let method = match (&exact, number) {
        (Some(_), Some(_)) => format!("{exact_text}; numerically, {method}"),
        (Some(_), None) => exact_text.to_string(),
        (None, _) => method,
    };
    let number = number.or_else(|| exact_number(&exact, values));
    Ok(Alpha {
        exact,
        upper,
        number,
        method,
        joints,
    })
}

fn exact_number(e: &Option<Expr>, values: &HashMap<Var, f64>) -> Option<f64> {
    number(e.as_ref()?, values)
}

/// The numeric matrix of exact entries, when every symbol has a value.
pub fn numbers(a: &[Vec<Expr>], values: &HashMap<Var, f64>) -> Option<DMatrix<f64>> {
    let n = a.len();
    let flat: Vec<f64> = a
        .iter()
        .flatten()
        .map(|x| number(x, values))
        .collect::<Option<_>>()?;
    Some(DMatrix::from_row_slice(
        n,
        a.first().map_or(0, Vec::len),
        &flat,
    ))
}

/// The smallest eigenvalue of the symmetric part of a numeric gain.
fn min_eig(a: &DMatrix<f64>) -> f64 {
    let s = (a + a.transpose()) * 0.5;
    s.symmetric_eigenvalues()
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
}

/// The conditions of the scheme on its gains.
pub fn conditions(input: &Input, alpha: Option<&Alpha>) -> Vec<Condition> {
    let kp = numbers(&input.kp, &input.values);
    let kd = numbers(&input.kd, &input.values);
    let friction = input.friction.is_some();
    let mut out = vec![Condition {
        key: "kp_positive",
        label: "K_P ≻ 0",
        text: "K_P symmetric positive definite".into(),
        value: kp.as_ref().map(min_eig),
        holds: kp.as_ref().map(|k| min_eig(k) > 0.0),
    }];
    let kd_text = if friction {
        "K_D ⪰ 0 suffices: the viscous friction F_v ≻ 0 of the robot dissipates (K_D + F_v ≻ 0)"
    } else {
        "K_D symmetric positive definite (the damping of the closed loop)"
    };
    let kd_ok = |k: &DMatrix<f64>| {
        if friction {
            min_eig(k) >= 0.0
        } else {
            min_eig(k) > 0.0
        }
    };
    out.push(Condition {
        key: "kd_positive",
        label: if friction { "K_D ⪰ 0" } else { "K_D ≻ 0" },
        text: kd_text.into(),
        value: kd.as_ref().map(min_eig),
        holds: kd.as_ref().map(kd_ok),
    });
    if let Some(a) = alpha {
        out.push(kp_alpha(input, a, kp.as_ref()));
    }
    out.extend(scheme_conditions(input));
    if let (Some(c), Some(a)) = (out.iter_mut().find(|c| c.key == "contraction"), alpha) {
        let beta = input.learning.as_ref().map_or(1.0, |l| l.beta);
        let kmin = kp
            .as_ref()
            .map(|k| beta * k.diagonal().iter().copied().fold(f64::INFINITY, f64::min));
        c.value = kmin;
        c.holds = kmin.zip(a.number).map(|(k, x)| k > 2.0 * x);
    }
    out
}

/// K_P,min > α, over the joints that ∂g/∂q involves when K_P is diagonal.
fn kp_alpha(input: &Input, a: &Alpha, kp: Option<&DMatrix<f64>>) -> Condition {
    let beta = input.learning.as_ref().map_or(1.0, |l| l.beta);
    let diag = super::matrix::is_diagonal(&input.kp);
    let n = input.kp.len();
    let sub: Vec<usize> = if diag {
        a.joints.clone()
    } else {
        (1..=n).collect()
    };
    let kmin = kp.map(|k| {
        if diag {
            sub.iter()
                .map(|&j| k[(j - 1, j - 1)])
                .fold(f64::INFINITY, f64::min)
        } else {
            min_eig(k)
        }
    });
    let alpha_text = match (&a.exact, a.number) {
        (Some(e), _) => crate::symbolic::to_notations(e).text,
        (None, Some(x)) => format!("{x:.6}"),
        (None, None) => "α".into(),
    };
    let which = if diag && sub.len() < n {
        let j: Vec<String> = sub.iter().map(|j| j.to_string()).collect();
        format!(
            " over the joints {} that ∂g/∂q involves (the others need only k_P,i > 0)",
            j.join(", ")
        )
    } else {
        String::new()
    };
    let lhs = if input.scheme == Scheme::IterativeLearning {
        "β K_P,min"
    } else {
        "K_P,min"
    };
    Condition {
        key: "kp_alpha",
        label: "K_P,min > α",
        text: format!("{lhs} > α = {alpha_text}{which}: q_d is the unique equilibrium, globally asymptotically stable"),
        value: kmin.map(|k| k * beta),
        holds: kmin.zip(a.number).map(|(k, x)| beta * k > x),
    }
}

fn scheme_conditions(input: &Input) -> Vec<Condition> {
    let text = |key, label, text: &str| Condition {
        key,
        label,
        text: text.into(),
        value: None,
        holds: None,
    };
    match input.scheme {
        Scheme::FeedbackLinearization => vec![text("hurwitz", "s² + K_D s + K_P Hurwitz", "every joint's s² + k_D,i s + k_P,i has its roots in the left half-plane (k_P,i, k_D,i > 0); critically damped for k_D,i = 2 √k_P,i")],
        Scheme::CartesianFeedbackLinearization => vec![text("hurwitz", "s² + K_D s + K_P Hurwitz", "every task direction's s² + k_D,i s + k_P,i has its roots in the left half-plane (k_P,i, k_D,i > 0)"), text("nonsingular", "det J(q) ≠ 0", "J(q) invertible along the motion: the law is undefined where det J(q) = 0 (signal det_J)")],
        Scheme::AdaptiveSlotineLi => vec![text("gamma_positive", "Γ ≻ 0", "the adaptation gain Γ symmetric positive definite"), text("lambda_positive", "Λ ≻ 0", "Λ = K_D⁻¹ K_P (or the given Λ) positive definite")],
        Scheme::Passivity => vec![text("lambda_positive", "Λ ≻ 0", "Λ = K_D⁻¹ K_P (or the given Λ) positive definite")],
        Scheme::IterativeLearning => vec![text("contraction", "β K_P,min > 2α", "the learning map is a contraction: ‖q_k − q_d‖ ≤ ρ ‖q_{k−1} − q_d‖ with ρ = α/(β K_P,min − α) < 1")],
        _ => Vec::new(),
    }
}

/// The largest k_P,i with |k_P,i e_i + r_i| ≤ T_i (r = −K_D q̇ + g(·)) at the state.
pub fn largest(
    input: &Input,
    t: &Terms,
    (bound, q, qd): &(Vec<f64>, Vec<f64>, Vec<f64>),
) -> Result<GainBounds, ControlError> {
    let n = q.len();
    let Setpoint::Given(target) = &input.setpoint else {
        return Err(ControlError::NotNumeric {
            what: "the largest gains under torque bounds".into(),
            symbol: "q_d".into(),
        });
    };
    let mut values = input.values.clone();
    for j in 0..n {
        values.insert(Var::q(j as u16 + 1), q[j]);
        values.insert(Var::qd(j as u16 + 1), qd[j]);
    }
    let g = match input.scheme {
        Scheme::PdGravityDesired => super::laws::g_at(input, &t.g)?.unwrap_or_else(|| t.g.clone()),
        _ => t.g.clone(),
    };
    let kd = numbers(&input.kd, &values);
    let mut rest = Vec::with_capacity(n);
    for (i, gi) in g.iter().enumerate() {
        let missing = || ControlError::NotNumeric {
            what: "the largest gains under torque bounds".into(),
            symbol: gi
                .vars()
                .into_iter()
                .map(|v| v.name())
                .find(|s| !values.contains_key(&Var::param(s)))
                .unwrap_or_else(|| "kd".into()),
        };
        let g = number(gi, &values).ok_or_else(missing)?;
        let d: f64 = kd
            .as_ref()
            .ok_or_else(missing)?
            .row(i)
            .iter()
            .zip(qd)
            .map(|(a, b)| a * b)
            .sum();
        rest.push(g - d);
    }
    let error: Vec<f64> = (0..n).map(|i| target[i].to_f64() - q[i]).collect();
    let kp_max = (0..n)
        .map(|i| per_joint(error[i], rest[i], bound[i]))
        .collect();
    Ok(GainBounds {
        error,
        rest,
        kp_max,
    })
}

/// The largest k ≥ 0 with |k e + r| ≤ T (`None`: unbounded; 0 when even k = 0 violates).
fn per_joint(e: f64, r: f64, t: f64) -> Option<f64> {
    if e == 0.0 {
        return None;
    }
    let k = if e > 0.0 { (t - r) / e } else { (-t - r) / e };
    Some(k.max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bound_of_one_harmonic_entry_is_its_coefficient() {
        let a = Expr::param("m2") * Expr::param("g0");
        let e = &a * &Expr::cos(&[(2, 1)]);
        assert_eq!(entry_bound(&e), Some(a.clone()));
        assert_eq!(entry_bound(&-&e), Some(a));
        let mixed = &Expr::cos(&[(1, 1)]) + &Expr::sin(&[(1, 1)]);
        assert_eq!(entry_bound(&mixed), None);
    }

    #[test]
    fn the_largest_gain_meets_the_bound() {
        let k = per_joint(0.5, 2.0, 10.0).unwrap();
        assert!((k * 0.5 + 2.0 - 10.0).abs() < 1e-12);
        let k = per_joint(-0.5, 2.0, 10.0).unwrap();
        assert!((k * -0.5 + 2.0 + 10.0).abs() < 1e-12);
        assert_eq!(per_joint(0.0, 1.0, 2.0), None);
    }
}
