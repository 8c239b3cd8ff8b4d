//! The exact Newton–Euler recursion of `solver = "newton_euler"` without a state: the
//! steps of [`super::compute`] over the robot's exact chain, every quantity an
//! expression in q, q̇, q̈ and the problem's symbols (canonical trigonometric
//! polynomials), charged to one [`Budget`].
//!
//! Same equations and frames as the numeric pass; the inertial terms use the body's
//! first moment h = m r_{i,ci} and its inertia I_Oi about O_i (polynomials even where the
//! centre of mass of a lumped body is a ratio), so that, with the moment about O_i of the
//! inertial and gravity forces N_Oi = I_Oi ω̇_i + ω_i × I_Oi ω_i + h × (a_i − g_i):
//! f_i = R_{i+1} f_{i+1} + m_i (a_i − g_i) + ω̇_i × h + ω_i × (ω_i × h) and
//! μ_i = N_Oi + R_{i+1} μ_{i+1} + d_{i+1} × R_{i+1} f_{i+1} + s_i × f_i, the numeric
//! pass's μ_i rearranged (d_{i+1}, s_i as there). a_ci is printed where the centre of
//! mass is a polynomial (c = com / com_den with a constant com_den).

use super::input::{MomentPoint, Traced};
use crate::model::chain::{self, JointVariable};
use crate::model::exact::{dot, mat_vec, mat_vec_t, mul, zero3, SymChain, SymFrame, M3, V3};
use crate::model::JointKind;
use crate::symbolic::{Budget, Expr, Number, SymbolicError, Var};

/// The work allowance of the exact recursion and its calls.
pub const BUDGET: u64 = 2_000_000;

/// The exact link data at symbolic q (frame i).
#[derive(Clone, Debug)]
pub struct ExactLink {
    pub kind: JointKind,
    pub rot: M3,
    pub pos: V3,
    pub axis_prev: V3,
    pub axis: V3,
    pub joint_point: V3,
    pub r: V3,
    /// r_{i,ci} where it is a polynomial.
    pub rc: Option<V3>,
    pub s: V3,
    pub mass: Expr,
    pub first: V3,
    pub inertia_o: M3,
}

/// The exact steps of one call (frame i), in link order.
#[derive(Clone, Debug)]
pub struct ExactSteps {
    pub gravity: Vec<V3>,
    pub omega: Vec<V3>,
    pub omega_dot: Vec<V3>,
    pub a: Vec<V3>,
    /// a_ci where r_{i,ci} is a polynomial.
    pub a_c: Vec<Option<V3>>,
    pub f: Vec<V3>,
    pub mu: Vec<V3>,
    pub tau: Vec<Expr>,
}

/// Everything the exact report shows.
#[derive(Clone, Debug)]
pub struct ExactOutcome {
    pub links: Vec<ExactLink>,
    pub main: ExactSteps,
    pub traced_kinetic: Option<Expr>,
    pub inertia: Option<Vec<Vec<Expr>>>,
    pub velocity: Option<Vec<Expr>>,
    pub gravity: Option<Vec<Expr>>,
    pub kinetic: Option<Expr>,
}

fn add(a: &V3, b: &V3) -> V3 {
    std::array::from_fn(|k| &a[k] + &b[k])
}

fn sub(a: &V3, b: &V3) -> V3 {
    std::array::from_fn(|k| &a[k] - &b[k])
}

fn times(a: &V3, x: &Expr, w: &Budget) -> Result<V3, SymbolicError> {
    let mut out = zero3();
    for k in 0..3 {
        if !a[k].is_zero() && !x.is_zero() {
            out[k] = mul(&a[k], x, w)?;
        }
    }
    Ok(out)
}

/// `a × b`.
fn cross(a: &V3, b: &V3, w: &Budget) -> Result<V3, SymbolicError> {
    let t = |i: usize, j: usize| -> Result<Expr, SymbolicError> {
        if a[i].is_zero() || b[j].is_zero() {
            return Ok(Expr::zero());
        }
        mul(&a[i], &b[j], w)
    };
    Ok([
        t(1, 2)? - t(2, 1)?,
        t(2, 0)? - t(0, 2)?,
        t(0, 1)? - t(1, 0)?,
    ])
}

/// a + ω̇ × x + ω × (ω × x).
fn point_acceleration(a: &V3, wd: &V3, om: &V3, x: &V3, w: &Budget) -> Result<V3, SymbolicError> {
    let inner = cross(om, x, w)?;
    Ok(add(&add(a, &cross(wd, x, w)?), &cross(om, &inner, w)?))
}

/// The motion of joint i: Rz-like rotation by q_i about its axis, or the slide q_i.
fn joint_motion(i: usize, kind: JointKind, axis: &V3) -> SymFrame {
    let j = i as u16 + 1;
    let value = match kind {
        JointKind::Revolute => JointVariable::Turn {
            cos: Expr::cos(&[(j, 1)]),
            sin: Expr::sin(&[(j, 1)]),
        },
        JointKind::Prismatic => JointVariable::Slide(Expr::var(Var::q(j))),
    };
    chain::motion(axis, value)
}

/// The exact link data of the chain (relative joint coordinates).
pub fn exact_links(
    chain: &SymChain,
    point: MomentPoint,
    w: &Budget,
) -> Result<Vec<ExactLink>, SymbolicError> {
    let mut out = Vec::with_capacity(chain.joints.len());
    for (i, (j, b)) in chain.joints.iter().zip(&chain.bodies).enumerate() {
        let x = j
            .pre
            .compose(&joint_motion(i, j.kind, &j.axis), w)?
            .compose(&j.post, w)?;
        let axis_prev = mat_vec(&j.pre.r, &j.axis, w)?;
        let r = mat_vec_t(&x.r, &x.p, true, w)?;
        let rc = b
            .com_den
            .as_constant()
            .and_then(|d| d.inv().ok())
            .map(|inv| b.com.each_ref().map(|c| c.scale(&inv)));
        out.push(ExactLink {
            kind: j.kind,
            axis: mat_vec_t(&x.r, &axis_prev, true, w)?,
            axis_prev,
            joint_point: j.pre.p.clone(),
            s: match point {
                MomentPoint::PreviousOrigin => r.clone(),
                MomentPoint::OwnOrigin => zero3(),
            },
            r,
            rc,
            rot: x.r,
            pos: x.p,
            mass: b.mass.clone(),
            first: b.first.clone(),
            inertia_o: b.inertia_o.clone(),
        });
    }
    Ok(out)
}

/// One forward step: (ω_i, ω̇_i, a_i) from those of link i−1.
fn forward_step(
    l: &ExactLink,
    prev: (&V3, &V3, &V3),
    qd: &Expr,
    qdd: &Expr,
    w: &Budget,
) -> Result<(V3, V3, V3), SymbolicError> {
    let (om_p, wd_p, a_p) = prev;
    let rt = |v: &V3| mat_vec_t(&l.rot, v, true, w);
    match l.kind {
        JointKind::Revolute => {
            let z = &l.axis_prev;
            let om = rt(&add(om_p, &times(z, qd, w)?))?;
            let wd_sum = add(
                &add(wd_p, &times(z, qdd, w)?),
                &times(&cross(om_p, z, w)?, qd, w)?,
            );
            let wd = rt(&wd_sum)?;
            let o = &l.joint_point;
            let a_o = rt(&point_acceleration(a_p, wd_p, om_p, o, w)?)?;
            let arm = sub(&l.r, &rt(o)?);
            let a = point_acceleration(&a_o, &wd, &om, &arm, w)?;
            Ok((om, wd, a))
        }
        JointKind::Prismatic => {
            let (om, wd) = (rt(om_p)?, rt(wd_p)?);
            let base = point_acceleration(&rt(a_p)?, &wd, &om, &l.r, w)?;
            let coriolis = times(&cross(&om, &l.axis, w)?, &(qd + qd), w)?;
            let a = add(&add(&base, &times(&l.axis, qdd, w)?), &coriolis);
            Ok((om, wd, a))
        }
    }
}

/// f_i and μ_i from the child's (f_c, μ_c, already in frame i) and the arm d_{i+1}.
fn backward_step(
    l: &ExactLink,
    fw: (&V3, &V3, &V3),
    g: &V3,
    child: (&V3, &V3, &V3),
    w: &Budget,
) -> Result<(V3, V3), SymbolicError> {
    let (om, wd, a) = fw;
    let (f_c, mu_c, d) = child;
    let a_g = sub(a, g);
    let h = &l.first;
    let inertial = add(
        &add(&times(&a_g, &l.mass, w)?, &cross(wd, h, w)?),
        &cross(om, &cross(om, h, w)?, w)?,
    );
    let f = add(f_c, &inertial);
    let i_om = mat_vec(&l.inertia_o, om, w)?;
    let n_o = add(
        &add(&mat_vec(&l.inertia_o, wd, w)?, &cross(om, &i_om, w)?),
        &cross(h, &a_g, w)?,
    );
    let mu = add(
        &add(&n_o, mu_c),
        &add(&cross(d, f_c, w)?, &cross(&l.s, &f, w)?),
    );
    Ok((f, mu))
}

/// One exact call NE(q, q̇, q̈) with gravity `g0` (base frame), no end-effector wrench.
pub fn exact_recursion(
    links: &[ExactLink],
    qd: &[Expr],
    qdd: &[Expr],
    g0: &V3,
    w: &Budget,
) -> Result<ExactSteps, SymbolicError> {
    let n = links.len();
    let (mut om, mut wd, mut a, mut g) = (zero3(), zero3(), zero3(), g0.clone());
    let mut st = ExactSteps {
        gravity: vec![],
        omega: vec![],
        omega_dot: vec![],
        a: vec![],
        a_c: vec![],
        f: vec![zero3(); n],
        mu: vec![zero3(); n],
        tau: vec![Expr::zero(); n],
    };
    for (i, l) in links.iter().enumerate() {
        (om, wd, a) = forward_step(l, (&om, &wd, &a), &qd[i], &qdd[i], w)?;
        g = mat_vec_t(&l.rot, &g, true, w)?;
        let a_c = match &l.rc {
            Some(rc) => Some(point_acceleration(&a, &wd, &om, rc, w)?),
            None => None,
        };
        st.gravity.push(g.clone());
        st.omega.push(om.clone());
        st.omega_dot.push(wd.clone());
        st.a.push(a.clone());
        st.a_c.push(a_c);
    }
    let (mut f_next, mut mu_next) = (zero3(), zero3());
    for i in (0..n).rev() {
        let (f_c, mu_c, d) = match links.get(i + 1) {
            Some(c) => (
                mat_vec(&c.rot, &f_next, w)?,
                mat_vec(&c.rot, &mu_next, w)?,
                sub(&c.pos, &mat_vec(&c.rot, &c.s, w)?),
            ),
            None => (zero3(), zero3(), zero3()),
        };
        let l = &links[i];
        let fw = (&st.omega[i], &st.omega_dot[i], &st.a[i]);
        let (f, mu) = backward_step(l, fw, &st.gravity[i], (&f_c, &mu_c, &d), w)?;
        st.tau[i] = match l.kind {
            JointKind::Revolute => dot(&mu, &l.axis, w)?,
            JointKind::Prismatic => dot(&f, &l.axis, w)?,
        };
        (st.f[i], st.mu[i]) = (f.clone(), mu.clone());
        (f_next, mu_next) = (f, mu);
    }
    Ok(st)
}

/// q̇ᵀ τ.
fn velocity_dot(qd: &[Expr], tau: &[Expr], w: &Budget) -> Result<Expr, SymbolicError> {
    let mut t = Expr::zero();
    for (v, x) in qd.iter().zip(tau) {
        if !x.is_zero() {
            t += mul(v, x, w)?;
        }
    }
    Ok(t)
}

/// The arguments every exact call takes: the link data, q̇ and q̇/2 as variables, the
/// base gravity.
struct CallArgs<'a> {
    links: &'a [ExactLink],
    qd: Vec<Expr>,
    half: Vec<Expr>,
    g0: &'a V3,
}

/// M(q), column k = NE₀(q, 0, e_k).
fn exact_inertia(a: &CallArgs, w: &Budget) -> Result<Vec<Vec<Expr>>, SymbolicError> {
    let n = a.links.len();
    let zero = vec![Expr::zero(); n];
    let mut cols = Vec::with_capacity(n);
    for k in 0..n {
        let mut e = zero.clone();
        e[k] = Expr::one();
        cols.push(exact_recursion(a.links, &zero, &e, &zero3(), w)?.tau);
    }
    Ok((0..n)
        .map(|i| (0..n).map(|k| cols[k][i].clone()).collect())
        .collect())
}

/// The traced call.
fn exact_traced(
    a: &CallArgs,
    traced: Traced,
    gravity: bool,
    w: &Budget,
) -> Result<ExactSteps, SymbolicError> {
    let n = a.links.len();
    let zero = vec![Expr::zero(); n];
    let qdd: Vec<Expr> = (1..=n as u16).map(|i| Expr::var(Var::qdd(i))).collect();
    let none = zero3();
    match traced {
        Traced::State if gravity => exact_recursion(a.links, &a.qd, &qdd, a.g0, w),
        Traced::State => exact_recursion(a.links, &a.qd, &qdd, &none, w),
        Traced::Velocity => exact_recursion(a.links, &a.qd, &zero, &none, w),
        Traced::Gravity => exact_recursion(a.links, &zero, &zero, a.g0, w),
        Traced::Kinetic => exact_recursion(a.links, &zero, &a.half, &none, w),
    }
}

/// The exact traced call and the listed calls `(M, c, g, T)`, as in the numeric pass.
pub fn run_exact(
    chain: &SymChain,
    point: MomentPoint,
    traced: Traced,
    gravity: bool,
    (want_m, want_c, want_g, want_t): (bool, bool, bool, bool),
) -> Result<ExactOutcome, SymbolicError> {
    let w = Budget::new("Newton–Euler recursion", BUDGET);
    let n = chain.joints.len();
    let links = exact_links(chain, point, &w)?;
    let qd: Vec<Expr> = (1..=n as u16).map(|i| Expr::var(Var::qd(i))).collect();
    let half_factor = Number::from_f64(0.5).expect("finite");
    let half = qd.iter().map(|v| v.scale(&half_factor)).collect();
    let a = CallArgs {
        links: &links,
        qd,
        half,
        g0: &chain.gravity,
    };
    let zero = vec![Expr::zero(); n];
    let main = exact_traced(&a, traced, gravity, &w)?;
    let traced_kinetic = match traced {
        Traced::Kinetic => Some(velocity_dot(&a.qd, &main.tau, &w)?),
        _ => None,
    };
    let none = zero3();
    let run = |want: bool,
               qd: &[Expr],
               qdd: &[Expr],
               g: &V3|
     -> Result<Option<Vec<Expr>>, SymbolicError> {
        Ok(if want {
            Some(exact_recursion(&links, qd, qdd, g, &w)?.tau)
        } else {
            None
        })
    };
    let velocity = run(want_c, &a.qd, &zero, &none)?;
    let gravity_call = run(want_g, &zero, &zero, a.g0)?;
    let kinetic = match run(want_t, &zero, &a.half, &none)? {
        Some(t) => Some(velocity_dot(&a.qd, &t, &w)?),
        None => None,
    };
    let inertia = if want_m {
        Some(exact_inertia(&a, &w)?)
    } else {
        None
    };
    Ok(ExactOutcome {
        links,
        main,
        traced_kinetic,
        inertia,
        velocity,
        gravity: gravity_call,
        kinetic,
    })
}
