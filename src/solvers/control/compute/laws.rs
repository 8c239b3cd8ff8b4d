//! The law of each scheme in closed form, from the exact model terms.
//!
//! The reference signals stay symbols named as in the course: q_d, q̇_d, q̈_d (`q_d1`,
//! `dq_d1`, `ddq_d1`), e = q_d − q and ė (`e1`, `de1`), q̇_r = q̇_d + Λ e and
//! q̈_r = q̈_d + Λ ė (`dq_r1`, `ddq_r1`), the estimates â (`ah1`), p_d (`p_d1`), g(q_d)
//! (`g_d1`) where q_d is not given.

use crate::algorithms::lagrange;
use crate::model::JointKind;
use crate::symbolic::{Budget, Expr, SymbolicError, Var};

use super::matrix::{add, diag_solve, is_diagonal, mul_vec, sub, transpose};
use super::{signals, ControlError, Regressor, Scheme, Setpoint, Terms, BUDGET};
use crate::solvers::control::input::ControlInput as Input;

/// A named signal or term of the law: `key`, its label and its entries.
pub struct Signal {
    pub key: &'static str,
    pub label: String,
    /// The entries, row-major.
    pub value: Vec<Expr>,
    /// The number of columns of a matrix (`None`: a vector).
    pub cols: Option<usize>,
}

/// A law in closed form.
pub struct Law {
    /// The law in course notation.
    pub formula: String,
    /// τ, entry by entry, over the model terms and the reference signals.
    pub tau: Vec<Expr>,
    /// Definitions the law uses (q̇_r, q̈_r, g(q_d), p(q), J(q), …).
    pub signals: Vec<Signal>,
    /// The closed-loop (error) dynamics.
    pub closed_loop: String,
    /// Per joint s² + k_D,i s + k_P,i (decoupled linear error dynamics, diagonal gains).
    pub characteristic: Option<Vec<Expr>>,
    /// The Lyapunov function and its derivative.
    pub lyapunov: String,
    /// The model terms the law uses.
    pub needs_model: String,
    /// The measurements the law uses.
    pub needs_measurements: String,
    /// Y(q, q̇, q̇_r, q̈_r) a of the adaptive law.
    pub regressor: Option<Regressor>,
    /// Γ Yᵀ (q̇_r − q̇) (Yᵀ (q̇_r − q̇) when Γ is not given).
    pub update: Option<Vec<Expr>>,
}

/// The law of the input's scheme.
pub fn law(input: &Input, t: &Terms) -> Result<Law, ControlError> {
    match input.scheme {
        Scheme::PdGravity | Scheme::PdGravityDesired | Scheme::IterativeLearning => {
            regulation(input, t)
        }
        Scheme::FeedbackLinearization => feedback_linearization(input, t),
        Scheme::Passivity | Scheme::AdaptiveSlotineLi => slotine_li(input, t),
        Scheme::CartesianPdGravity => cartesian(input, t),
        Scheme::CartesianFeedbackLinearization => cartesian_linearization(input, t),
    }
}

fn qdot(n: usize) -> Vec<Expr> {
    (1..=n).map(|i| Expr::qd(i as u16)).collect()
}

fn q(n: usize) -> Vec<Expr> {
    (1..=n).map(|i| Expr::q(i as u16)).collect()
}

/// g(q_d) exactly, when q_d is given.
pub fn g_at(input: &Input, g: &[Expr]) -> Result<Option<Vec<Expr>>, SymbolicError> {
    let Setpoint::Given(qd) = &input.setpoint else {
        return Ok(None);
    };
    let mut out = g.to_vec();
    for (j, a) in qd.iter().enumerate() {
        let jj = j as u16 + 1;
        for e in out.iter_mut() {
            *e = match input.chain.joints[j].kind {
                JointKind::Revolute => e.subst_angle(jj, a),
                JointKind::Prismatic => e.subst(Var::q(jj), &Expr::constant(a.value()))?,
            };
        }
    }
    Ok(Some(out))
}

/// PD with gravity compensation at q (pd_gravity) or at q_d (pd_gravity_desired,
/// iterative_learning, whose u_{k−1} takes the place of g(q_d)).
fn regulation(input: &Input, t: &Terms) -> Result<Law, ControlError> {
    let n = t.g.len();
    let e = sub(&signals("q_d", n), &q(n));
    let pd = sub(&mul_vec(&input.kp, &e), &mul_vec(&input.kd, &qdot(n)));
    let mut sig = Vec::new();
    if let Some(gd) = g_at(input, &t.g)? {
        sig.push(signal("g_d", "g(q_d)", gd));
    }
    let law = match input.scheme {
        Scheme::PdGravity => Law {
            formula: "τ = K_P (q_d − q) − K_D q̇ + g(q)".into(),
            tau: add(&pd, &t.g),
            closed_loop: "M(q) q̈ + c(q, q̇) + K_D q̇ = K_P (q_d − q)".into(),
            lyapunov: "V = ½ q̇ᵀ M(q) q̇ + ½ eᵀ K_P e, V̇ = −q̇ᵀ (K_D + F_v) q̇ ≤ 0 (LaSalle: q → q_d)"
                .into(),
            needs_model: "g(q)".into(),
            ..base(pd.clone(), sig)
        },
        Scheme::PdGravityDesired => {
            let gd = match sig.first() {
                Some(s) => s.value.clone(),
                None => signals("g_d", n),
            };
            Law {
                formula: "τ = K_P (q_d − q) − K_D q̇ + g(q_d)".into(),
                tau: add(&pd, &gd),
                closed_loop: "M(q) q̈ + c(q, q̇) + g(q) + K_D q̇ = K_P (q_d − q) + g(q_d)".into(),
                lyapunov: "V = ½ q̇ᵀ M(q) q̇ + ½ eᵀ K_P e + U(q) − U(q_d) + eᵀ g(q_d), a positive definite function of (e, q̇) when K_P,min > α; V̇ = −q̇ᵀ (K_D + F_v) q̇ ≤ 0".into(),
                needs_model: "g(q_d), constant (and α, a bound of ‖∂g/∂q‖)".into(),
                ..base(pd.clone(), sig)
            }
        }
        _ => learning_law(input, pd, sig),
    };
    Ok(law)
}

fn learning_law(input: &Input, pd: Vec<Expr>, sig: Vec<Signal>) -> Law {
    let n = pd.len();
    let beta = input.learning.as_ref().map_or(1.0, |l| l.beta);
    let b = crate::symbolic::Number::from_f64(beta)
        .map(Expr::constant)
        .unwrap_or_else(|_| Expr::one());
    let e = sub(&signals("q_d", n), &q(n));
    let kp_e: Vec<Expr> = mul_vec(&input.kp, &e).iter().map(|x| x * &b).collect();
    let tau = add(
        &sub(&kp_e, &mul_vec(&input.kd, &qdot(n))),
        &signals("u_prev", n),
    );
    Law {
        formula: "u = β K_P (q_d − q) − K_D q̇ + u_{k−1}; at the end of iteration k: u_k = β K_P (q_d − q_k) + u_{k−1} (= g(q_k))".into(),
        tau,
        closed_loop: "at the equilibrium of iteration k: β K_P (q_d − q_k) + u_{k−1} = g(q_k)".into(),
        lyapunov: "each iteration: V = ½ q̇ᵀ M q̇ + ½ β eᵀ K_P e + U(q) − eᵀ u_{k−1}, a unique equilibrium when β K_P,min > α".into(),
        needs_model: "none in the law (u_{k−1} is learned); α for the conditions".into(),
        ..base(pd, sig)
    }
}

fn signal(key: &'static str, label: &str, value: Vec<Expr>) -> Signal {
    Signal {
        key,
        label: label.into(),
        value,
        cols: None,
    }
}

fn base(tau: Vec<Expr>, signals: Vec<Signal>) -> Law {
    Law {
        formula: String::new(),
        tau,
        signals,
        closed_loop: String::new(),
        characteristic: None,
        lyapunov: String::new(),
        needs_model: String::new(),
        needs_measurements: "q, q̇".into(),
        regressor: None,
        update: None,
    }
}

/// s² + k_D,i s + k_P,i per joint, when both gains are diagonal.
fn characteristic(kp: &[Vec<Expr>], kd: &[Vec<Expr>]) -> Option<Vec<Expr>> {
    if !is_diagonal(kp) || !is_diagonal(kd) {
        return None;
    }
    let s = Expr::var(Var::free("s"));
    Some(
        (0..kp.len())
            .map(|i| &(&(&s * &s) + &(&kd[i][i] * &s)) + &kp[i][i])
            .collect(),
    )
}

fn feedback_linearization(input: &Input, t: &Terms) -> Result<Law, ControlError> {
    let n = t.g.len();
    let (e, de) = (signals("e", n), signals("de", n));
    let v = add(
        &signals("ddq_d", n),
        &add(&mul_vec(&input.kd, &de), &mul_vec(&input.kp, &e)),
    );
    let tau = add(&add(&mul_vec(&t.m, &v), &t.c), &add(&t.g, &t.friction));
    Ok(Law {
        formula: "τ = M(q) (q̈_d + K_D ė + K_P e) + c(q, q̇) + g(q) (+ F_v q̇), e = q_d − q".into(),
        closed_loop: "ë + K_D ė + K_P e = 0 (linear and decoupled for diagonal gains)".into(),
        characteristic: characteristic(&input.kp, &input.kd),
        lyapunov: "exponential convergence of e when K_P, K_D ≻ 0 (each joint: s² + k_D,i s + k_P,i Hurwitz)".into(),
        needs_model: "M(q), c(q, q̇), g(q) (and F_v): the whole model".into(),
        needs_measurements: "q, q̇; q_d, q̇_d, q̈_d".into(),
        ..base(tau, Vec::new())
    })
}

/// Λ: given, or K_D⁻¹ K_P when that is exact (diagonal constant K_D).
fn lambda(input: &Input) -> Option<Vec<Vec<Expr>>> {
    match &input.lambda {
        Some(l) => Some(l.clone()),
        None => diag_solve(&input.kd, &input.kp),
    }
}

/// The Slotine–Li law, known model (passivity) or adaptive.
fn slotine_li(input: &Input, t: &Terms) -> Result<Law, ControlError> {
    let n = t.g.len();
    let (e, de) = (signals("e", n), signals("de", n));
    let (dqr, ddqr) = (signals("dq_r", n), signals("ddq_r", n));
    let fv: Vec<Expr> = match &input.friction {
        Some(f) => (0..n).map(|i| &f[i] * &dqr[i]).collect(),
        None => vec![Expr::zero(); n],
    };
    let model = add(
        &add(&mul_vec(&t.m, &ddqr), &mul_vec(&t.s, &dqr)),
        &add(&t.g, &fv),
    );
    let feedback = match &input.lambda {
        Some(l) => mul_vec(&input.kd, &add(&de, &mul_vec(l, &e))),
        None => add(&mul_vec(&input.kp, &e), &mul_vec(&input.kd, &de)),
    };
    let mut sig = Vec::new();
    if let Some(l) = lambda(input) {
        sig.push(signal(
            "dq_r",
            "q̇_r = q̇_d + Λ e",
            add(&signals("dq_d", n), &mul_vec(&l, &e)),
        ));
        sig.push(signal(
            "ddq_r",
            "q̈_r = q̈_d + Λ ė",
            add(&signals("ddq_d", n), &mul_vec(&l, &de)),
        ));
    }
    let fb_text = if input.lambda.is_some() {
        "K_D (ė + Λ e)"
    } else {
        "K_P e + K_D ė"
    };
    let lam_text = if input.lambda.is_some() {
        "Λ"
    } else {
        "Λ = K_D⁻¹ K_P"
    };
    let closed = format!(
        "M(q) ṡ + (S(q, q̇) + K_D) s = {}, s = q̇_r − q̇ = ė + Λ e",
        if input.scheme == Scheme::Passivity {
            "0".to_string()
        } else {
            "−Y ã, ã = â − a".to_string()
        }
    );
    let mut law = Law {
        closed_loop: closed,
        needs_measurements: "q, q̇; q_d, q̇_d, q̈_d".into(),
        ..base(add(&model, &feedback), sig)
    };
    if input.scheme == Scheme::Passivity {
        law.formula = format!("τ = M(q) q̈_r + S(q, q̇) q̇_r + g(q) (+ F_v q̇_r) + {fb_text}, q̇_r = q̇_d + Λ e, {lam_text}");
        law.lyapunov = "V = ½ sᵀ M(q) s + eᵀ K_P e (with Λ = K_D⁻¹ K_P), V̇ = −ėᵀ K_D ė − eᵀ Λᵀ K_D Λ e ≤ 0, using Ṁ − 2S skew-symmetric".into();
        law.needs_model = "M(q), S(q, q̇), g(q) (and F_v)".into();
        return Ok(law);
    }
    adaptive(input, law, &model, &feedback, fb_text, lam_text)
}

fn adaptive(
    input: &Input,
    mut law: Law,
    model: &[Expr],
    feedback: &[Expr],
    fb: &str,
    lam: &str,
) -> Result<Law, ControlError> {
    let n = model.len();
    let r = super::regressor(model, &input.known)?;
    let ah = signals("ah", r.a.len());
    law.tau = add(&add(&mul_vec(&r.y, &ah), &r.rest), feedback);
    let s = sub(&signals("dq_r", n), &qdot(n));
    let yt_s = mul_vec(&transpose(&r.y), &s);
    law.update = Some(match &input.gamma {
        Some(g) if g.len() == r.a.len() => mul_vec(g, &yt_s),
        _ => yt_s,
    });
    law.formula = format!("τ = Y(q, q̇, q̇_r, q̈_r) â + {fb}, dâ/dt = Γ Yᵀ(q, q̇, q̇_r, q̈_r) (q̇_r − q̇), q̇_r = q̇_d + Λ e, {lam}, Γ ≻ 0");
    law.lyapunov = "V = ½ sᵀ M(q) s + eᵀ K_P e + ½ ãᵀ Γ⁻¹ ã, V̇ = −ėᵀ K_D ė − eᵀ Λᵀ K_D Λ e ≤ 0 (s = q̇_r − q̇; Barbalat: e → 0, â bounded)".into();
    law.needs_model =
        "the structure Y(q, q̇, q̇_r, q̈_r) of M q̈_r + S q̇_r + g (+ F_v q̇_r); not the parameters a"
            .into();
    law.regressor = Some(r);
    Ok(law)
}

/// The end-effector position p = f(q) and its Jacobian J = ∂f/∂q.
pub fn kinematics(input: &Input) -> Result<(Vec<Expr>, Vec<Vec<Expr>>), SymbolicError> {
    let budget = Budget::new("kinematics of the control law", BUDGET);
    let links = lagrange::kinematics(&input.chain, &budget)?;
    let n = links.len();
    let last = links
        .last()
        .ok_or_else(|| SymbolicError::new("the robot has no joint"))?;
    let mut p = last.p_o.to_vec();
    for (i, pi) in p.iter_mut().enumerate() {
        for k in 0..3 {
            *pi += &last.r[i][k] * &input.tool[k];
        }
    }
    p.truncate(if input.chain.planar { 2 } else { 3 });
    let j = p
        .iter()
        .map(|x| (1..=n).map(|k| x.diff(Var::q(k as u16))).collect())
        .collect();
    Ok((p, j))
}

fn cartesian(input: &Input, t: &Terms) -> Result<Law, ControlError> {
    let n = t.g.len();
    let (p, j) = kinematics(input)?;
    let pd = input.p_d.clone().unwrap_or_else(|| signals("p_d", p.len()));
    let ep = sub(&pd, &p);
    let jt = transpose(&j);
    let tau = add(
        &sub(
            &mul_vec(&jt, &mul_vec(&input.kp, &ep)),
            &mul_vec(&input.kd, &qdot(n)),
        ),
        &t.g,
    );
    let det = singular(&j);
    let sig = vec![
        signal(
            "det_jjt",
            "det(J Jᵀ) (the unwanted equilibria lie where it vanishes)",
            vec![det],
        ),
        signal("p", "p = f(q)", p),
        signal("e_p", "e_p = p_d − f(q)", ep),
        Signal {
            cols: Some(n),
            ..signal("J", "J(q) = ∂f/∂q", j.into_iter().flatten().collect())
        },
    ];
    Ok(Law {
        formula: "τ = Jᵀ(q) K_P (p_d − f(q)) − K_D q̇ + g(q)".into(),
        closed_loop: "M(q) q̈ + c(q, q̇) + K_D q̇ = Jᵀ(q) K_P (p_d − f(q))".into(),
        lyapunov: "V = ½ q̇ᵀ M q̇ + ½ e_pᵀ K_P e_p, V̇ = −q̇ᵀ K_D q̇ ≤ 0; the equilibria are the q with Jᵀ(q) K_P (p_d − f(q)) = 0: p = p_d, or J singular with K_P e_p ∈ N(Jᵀ)".into(),
        needs_model: "g(q), f(q), J(q)".into(),
        ..base(tau, sig)
    })
}

/// The unwanted equilibria of the Cartesian law lie where det(J Jᵀ) = 0.
pub fn singular(j: &[Vec<Expr>]) -> Expr {
    let jjt = super::matrix::mul(j, &transpose(j));
    crate::symbolic::linalg::det(&jjt)
}

/// ẋ = J q̇ and J̇ q̇ = Σ_k ∂(J q̇)/∂q_k q̇_k (exact).
fn task_velocity(j: &[Vec<Expr>]) -> (Vec<Expr>, Vec<Expr>) {
    let n = j.first().map_or(0, Vec::len);
    let dx = mul_vec(j, &qdot(n));
    let jdot_qd = dx
        .iter()
        .map(|x| {
            (1..=n).fold(Expr::zero(), |acc, k| {
                &acc + &(&x.diff(Var::q(k as u16)) * &Expr::qd(k as u16))
            })
        })
        .collect();
    (dx, jdot_qd)
}

/// adj(J), the transposed cofactors (J⁻¹ = adj(J) / det J for a square J).
fn adjugate(j: &[Vec<Expr>]) -> Vec<Vec<Expr>> {
    let n = j.len();
    if n == 1 {
        return vec![vec![Expr::one()]];
    }
    (0..n)
        .map(|r| {
            (0..n)
                .map(|c| {
                    let d = crate::symbolic::linalg::det(&crate::symbolic::linalg::minor(j, c, r));
                    if (r + c) % 2 == 0 {
                        d
                    } else {
                        -&d
                    }
                })
                .collect()
        })
        .collect()
}

/// τ = M(q) a + c(q, q̇) + g(q), a = J⁻¹ (ẍ_d + K_D (ẋ_d − J q̇) + K_P (x_d − f(q)) − J̇ q̇)
/// = adj(J) (…) / det J; x_d given: regulation (ẋ_d = ẍ_d = 0).
fn cartesian_linearization(input: &Input, t: &Terms) -> Result<Law, ControlError> {
    let n = t.g.len();
    let (p, j) = kinematics(input)?;
    let m = p.len();
    let (dx, jdot_qd) = task_velocity(&j);
    let (pd, dpd, ddpd) = match &input.p_d {
        Some(v) => (v.clone(), vec![Expr::zero(); m], vec![Expr::zero(); m]),
        None => (signals("p_d", m), signals("dp_d", m), signals("ddp_d", m)),
    };
    let v = add(
        &ddpd,
        &add(
            &mul_vec(&input.kd, &sub(&dpd, &dx)),
            &mul_vec(&input.kp, &sub(&pd, &p)),
        ),
    );
    let w = sub(&v, &jdot_qd);
    let det = crate::symbolic::linalg::det(&j);
    let adj_w = mul_vec(&adjugate(&j), &w);
    let tau = add(
        &add(&mul_vec(&t.m, &signals("a", n)), &t.c),
        &add(&t.g, &t.friction),
    );
    let sig = vec![
        signal("adj_J_w", "adj(J) (ẍ_d + K_D (ẋ_d − J q̇) + K_P (x_d − f(q)) − J̇ q̇), the numerators of a = J⁻¹ (…) = adj(J) (…) / det J in τ", adj_w),
        signal("det_J", "det J(q) (the law is singular where it vanishes)", vec![det]),
        signal("p", "x = f(q)", p),
        signal("dJ_dq", "J̇(q, q̇) q̇", jdot_qd),
        Signal {
            cols: Some(n),
            ..signal("J", "J(q) = ∂f/∂q", j.into_iter().flatten().collect())
        },
    ];
    Ok(Law {
        formula: "τ = M(q) J⁻¹(q) (ẍ_d + K_D (ẋ_d − ẋ) + K_P (x_d − x) − J̇(q) q̇) + c(q, q̇) + g(q) (+ F_v q̇), x = f(q), ẋ = J(q) q̇".into(),
        closed_loop: "ë + K_D ė + K_P e = 0, e = x_d − x (Cartesian space; linear and decoupled for diagonal gains), where det J(q) ≠ 0".into(),
        characteristic: characteristic(&input.kp, &input.kd),
        lyapunov: "exponential convergence of e when K_P, K_D ≻ 0 (each task direction: s² + k_D,i s + k_P,i Hurwitz), as long as q stays away from det J(q) = 0".into(),
        needs_model: "M(q), c(q, q̇), g(q) (and F_v); f(q), J(q), J̇(q, q̇): the whole model and a square J".into(),
        needs_measurements: "q, q̇; x_d, ẋ_d, ẍ_d".into(),
        ..base(tau, sig)
    })
}
