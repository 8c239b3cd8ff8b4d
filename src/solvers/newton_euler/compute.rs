//! The compute pass of `solver = "newton_euler"`: the recursive Newton–Euler algorithm
//! written as the course writes it, every per-link quantity kept, in the coordinates of
//! frame i (moving frames):
//!
//! forward, i = 1 … n, from ω_0 = ω̇_0 = 0, a_0 = 0:
//! - ω_i = R_iᵀ (ω_{i−1} + q̇_i z_{i−1}) (R), R_iᵀ ω_{i−1} (P);
//! - ω̇_i = R_iᵀ (ω̇_{i−1} + q̈_i z_{i−1} + q̇_i ω_{i−1} × z_{i−1}) (R), R_iᵀ ω̇_{i−1} (P);
//! - a_i = R_iᵀ a_{i−1} + ω̇_i × r_{i−1,i} + ω_i × (ω_i × r_{i−1,i})
//!   (+ q̈_i z_i + 2 q̇_i ω_i × z_i for P), z_i = R_iᵀ z_{i−1};
//! - a_ci = a_i + ω̇_i × r_{i,ci} + ω_i × (ω_i × r_{i,ci});
//!
//! backward, i = n … 1, from the wrench (f_{n+1}, μ_{n+1}) the end effector exerts on the
//! environment (R_{n+1} = I):
//! - f_i = R_{i+1} f_{i+1} + m_i (a_ci − g_i), g_i = R_iᵀ g_{i−1} (gravity in frame i);
//! - μ_i = R_{i+1} μ_{i+1} + (R_{i+1} f_{i+1}) × r_{i,ci} − f_i × (r_{i−1,i} + r_{i,ci})
//!   + I_i ω̇_i + ω_i × (I_i ω_i);
//! - τ_i = μ_iᵀ z_i (R), f_iᵀ z_i (P).
//!
//! See: Robotics 2 (De Luca), "Dynamic model of robots: Newton–Euler approach"; Siciliano
//! et al., Robotics, §7.5. Those formulas are for standard DH frames, where the joint
//! axis z_{i−1} passes through O_{i−1} and μ_i is the moment about O_{i−1}. For
//! modified DH and planar frames (the axis of joint i passes through O_i) μ_i is the
//! moment about O_i: [`LinkData::s`] and [`child_arm`] carry the difference (Craig's
//! form, `n_i = N_i + R n_{i+1} + r_ci × F_i + p_{i+1} × R f_{i+1}`), and a revolute
//! joint's a_i is read at the joint's point on its axis.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::input::{GivenWrench, MomentPoint, NeCall, NewtonEulerInput, Traced, WrenchFrame};
use crate::algorithms::kinematics;
use crate::model::{JointKind, RobotModel};

/// The kinematic and inertial data of link i at q, in the course's symbols (frame i
/// coordinates unless said otherwise).
#[derive(Clone, Debug, PartialEq)]
pub struct LinkData {
    pub kind: JointKind,
    /// ^{i−1}R_i: frame i in frame i−1.
    pub rot: Matrix3<f64>,
    /// ^{i−1}p_i: the origin O_i in frame i−1 [m].
    pub pos: Vector3<f64>,
    /// The joint axis in frame i−1 (z_{i−1} for standard DH).
    pub axis_prev: Vector3<f64>,
    /// The joint axis in frame i, R_iᵀ axis_prev.
    pub axis: Vector3<f64>,
    /// A point of the joint axis, frame i−1 [m] (O_{i−1} for standard DH).
    pub joint_point: Vector3<f64>,
    /// r_{i−1,i} = R_iᵀ p_i: from O_{i−1} to O_i [m].
    pub r: Vector3<f64>,
    /// r_{i,ci}: from O_i to the centre of mass [m].
    pub rc: Vector3<f64>,
    /// From the moment point of μ_i to O_i [m]: r_{i−1,i} or 0.
    pub s: Vector3<f64>,
    pub mass: f64,
    /// I_i about the centre of mass, axes of frame i [kg·m²].
    pub inertia: Matrix3<f64>,
}

/// The forward quantities of link i, frame i.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForwardStep {
    /// ω_i [rad/s].
    pub omega: Vector3<f64>,
    /// ω̇_i [rad/s²].
    pub omega_dot: Vector3<f64>,
    /// a_i: acceleration of O_i [m/s²].
    pub a: Vector3<f64>,
    /// a_ci: acceleration of the centre of mass [m/s²].
    pub a_c: Vector3<f64>,
}

/// The backward quantities of link i, frame i.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BackwardStep {
    /// f_i: force of link i−1 on link i [N].
    pub f: Vector3<f64>,
    /// μ_i: moment of link i−1 on link i about the moment point [N·m].
    pub mu: Vector3<f64>,
    /// τ_i: the joint's generalized force [N·m | N].
    pub tau: f64,
}

/// The wrench (f_{n+1}, μ_{n+1}) the end effector exerts on the environment, frame n,
/// μ about `point` (the end-effector point, frame n).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EndWrench {
    pub force: Vector3<f64>,
    pub moment: Vector3<f64>,
    pub point: Vector3<f64>,
}

impl EndWrench {
    /// No wrench, at `point`.
    pub fn none(point: Vector3<f64>) -> Self {
        EndWrench {
            force: Vector3::zeros(),
            moment: Vector3::zeros(),
            point,
        }
    }
}

/// One call NE(q, q̇, q̈): every step and the result.
#[derive(Clone, Debug, PartialEq)]
pub struct Recursion {
    /// g_i: gravity in frame i, i = 1 … n [m/s²].
    pub gravity: Vec<Vector3<f64>>,
    pub forward: Vec<ForwardStep>,
    /// In link order (link 1 first), computed from link n down.
    pub backward: Vec<BackwardStep>,
    pub tau: DVector<f64>,
}

/// The link data at q (`q` has one entry per joint).
pub fn link_data(model: &RobotModel, point: MomentPoint, q: &[f64]) -> Vec<LinkData> {
    model
        .joints
        .iter()
        .zip(&model.bodies)
        .zip(q)
        .map(|((joint, body), &qi)| {
            let x = joint.transform(qi);
            let axis_prev = joint.pre.r * joint.axis;
            let r = x.r.transpose() * x.p;
            LinkData {
                kind: joint.kind,
                rot: x.r,
                pos: x.p,
                axis_prev,
                axis: x.r.transpose() * axis_prev,
                joint_point: joint.pre.p,
                r,
                rc: body.com,
                s: match point {
                    MomentPoint::PreviousOrigin => r,
                    MomentPoint::OwnOrigin => Vector3::zeros(),
                },
                mass: body.mass,
                inertia: body.inertia,
            }
        })
        .collect()
}

/// a + ω̇ × x + ω × (ω × x): the acceleration of the point x of a body whose reference
/// point accelerates by a.
fn point_acceleration(
    a: &Vector3<f64>,
    omega_dot: &Vector3<f64>,
    omega: &Vector3<f64>,
    x: &Vector3<f64>,
) -> Vector3<f64> {
    a + omega_dot.cross(x) + omega.cross(&omega.cross(x))
}

/// ω_i = R_iᵀ (ω_{i−1} + q̇_i z_{i−1}) (R), R_iᵀ ω_{i−1} (P).
fn angular_velocity(l: &LinkData, omega: &Vector3<f64>, qd: f64) -> Vector3<f64> {
    match l.kind {
        JointKind::Revolute => l.rot.transpose() * (omega + l.axis_prev * qd),
        JointKind::Prismatic => l.rot.transpose() * omega,
    }
}

/// ω̇_i = R_iᵀ (ω̇_{i−1} + q̈_i z_{i−1} + q̇_i ω_{i−1} × z_{i−1}) (R), R_iᵀ ω̇_{i−1} (P).
fn angular_acceleration(l: &LinkData, prev: &ForwardStep, qd: f64, qdd: f64) -> Vector3<f64> {
    let z = l.axis_prev;
    match l.kind {
        JointKind::Revolute => {
            l.rot.transpose() * (prev.omega_dot + z * qdd + prev.omega.cross(&z) * qd)
        }
        JointKind::Prismatic => l.rot.transpose() * prev.omega_dot,
    }
}

/// a_i = R_iᵀ a_{i−1} + ω̇_i × r_{i−1,i} + ω_i × (ω_i × r_{i−1,i}), plus
/// q̈_i z_i + 2 q̇_i ω_i × z_i for P. A revolute joint whose axis misses O_{i−1}
/// (modified DH, planar) reads a_{i−1} at its point o on the axis first:
/// R_iᵀ (a_{i−1} + ω̇_{i−1} × o + ω_{i−1} × (ω_{i−1} × o)), then the arm r_{i−1,i} − R_iᵀ o.
fn origin_acceleration(
    l: &LinkData,
    prev: &ForwardStep,
    cur: &ForwardStep,
    qd: f64,
    qdd: f64,
) -> Vector3<f64> {
    let rt = l.rot.transpose();
    match l.kind {
        JointKind::Revolute => {
            let o = l.joint_point;
            let a_o = point_acceleration(&prev.a, &prev.omega_dot, &prev.omega, &o);
            point_acceleration(&(rt * a_o), &cur.omega_dot, &cur.omega, &(l.r - rt * o))
        }
        JointKind::Prismatic => {
            let z = l.axis;
            point_acceleration(&(rt * prev.a), &cur.omega_dot, &cur.omega, &l.r)
                + z * qdd
                + cur.omega.cross(&z) * (2.0 * qd)
        }
    }
}

/// The forward recursion from the base at rest (ω_0 = ω̇_0 = 0, a_0 = 0).
pub fn forward(links: &[LinkData], qd: &[f64], qdd: &[f64]) -> Vec<ForwardStep> {
    let mut prev = ForwardStep {
        omega: Vector3::zeros(),
        omega_dot: Vector3::zeros(),
        a: Vector3::zeros(),
        a_c: Vector3::zeros(),
    };
    let mut out = Vec::with_capacity(links.len());
    for (i, l) in links.iter().enumerate() {
        let mut cur = ForwardStep {
            omega: angular_velocity(l, &prev.omega, qd[i]),
            omega_dot: angular_acceleration(l, &prev, qd[i], qdd[i]),
            ..prev
        };
        cur.a = origin_acceleration(l, &prev, &cur, qd[i], qdd[i]);
        cur.a_c = point_acceleration(&cur.a, &cur.omega_dot, &cur.omega, &l.rc);
        out.push(cur);
        prev = cur;
    }
    out
}

/// g_i = R_iᵀ g_{i−1}, g_0 the gravitational acceleration in the base frame.
pub fn gravity_in_frames(links: &[LinkData], g0: &Vector3<f64>) -> Vec<Vector3<f64>> {
    let mut g = *g0;
    links
        .iter()
        .map(|l| {
            g = l.rot.transpose() * g;
            g
        })
        .collect()
}

/// From O_i to the moment point of μ_{i+1}, frame i: p_{i+1} − R_{i+1} s_{i+1} (zero
/// for standard DH, p_{i+1} otherwise); for i = n, the end-effector point.
fn child_arm(links: &[LinkData], i: usize, wrench: &EndWrench) -> Vector3<f64> {
    match links.get(i + 1) {
        Some(c) => c.pos - c.rot * c.s,
        None => wrench.point,
    }
}

/// f_i = R_{i+1} f_{i+1} + m_i (a_ci − g_i).
fn link_force(
    l: &LinkData,
    step: &ForwardStep,
    g: &Vector3<f64>,
    f_child: &Vector3<f64>,
) -> Vector3<f64> {
    f_child + (step.a_c - g) * l.mass
}

/// μ_i = R_{i+1} μ_{i+1} + (R_{i+1} f_{i+1}) × r_{i,ci} − f_i × (s_i + r_{i,ci})
/// + I_i ω̇_i + ω_i × (I_i ω_i) − (R_{i+1} f_{i+1}) × d_{i+1} (d from [`child_arm`]).
fn link_moment(
    l: &LinkData,
    step: &ForwardStep,
    f: &Vector3<f64>,
    (f_child, mu_child, d): (&Vector3<f64>, &Vector3<f64>, &Vector3<f64>),
) -> Vector3<f64> {
    let euler = l.inertia * step.omega_dot + step.omega.cross(&(l.inertia * step.omega));
    mu_child + f_child.cross(&l.rc) - f.cross(&(l.s + l.rc)) + euler - f_child.cross(d)
}

/// τ_i = μ_iᵀ z_i (R), f_iᵀ z_i (P).
fn joint_force(l: &LinkData, f: &Vector3<f64>, mu: &Vector3<f64>) -> f64 {
    match l.kind {
        JointKind::Revolute => mu.dot(&l.axis),
        JointKind::Prismatic => f.dot(&l.axis),
    }
}

/// The backward recursion from the end-effector wrench, in link order.
pub fn backward(
    links: &[LinkData],
    fwd: &[ForwardStep],
    gravity: &[Vector3<f64>],
    wrench: &EndWrench,
) -> Vec<BackwardStep> {
    let n = links.len();
    let mut out = vec![
        BackwardStep {
            f: Vector3::zeros(),
            mu: Vector3::zeros(),
            tau: 0.0
        };
        n
    ];
    let (mut f_next, mut mu_next) = (wrench.force, wrench.moment);
    for i in (0..n).rev() {
        let (f_child, mu_child) = match links.get(i + 1) {
            Some(c) => (c.rot * f_next, c.rot * mu_next),
            None => (f_next, mu_next),
        };
        let d = child_arm(links, i, wrench);
        let f = link_force(&links[i], &fwd[i], &gravity[i], &f_child);
        let mu = link_moment(&links[i], &fwd[i], &f, (&f_child, &mu_child, &d));
        out[i] = BackwardStep {
            f,
            mu,
            tau: joint_force(&links[i], &f, &mu),
        };
        (f_next, mu_next) = (f, mu);
    }
    out
}

/// One call NE(q, q̇, q̈) over the link data at q, with gravity `g0` (base frame; zero
/// for NE₀) and the end-effector wrench.
pub fn recursion(
    links: &[LinkData],
    qd: &[f64],
    qdd: &[f64],
    g0: &Vector3<f64>,
    wrench: &EndWrench,
) -> Recursion {
    let forward = forward(links, qd, qdd);
    let gravity = gravity_in_frames(links, g0);
    let backward = backward(links, &forward, &gravity, wrench);
    let tau = DVector::from_iterator(links.len(), backward.iter().map(|b| b.tau));
    Recursion {
        gravity,
        forward,
        backward,
        tau,
    }
}

/// τ of one call, no wrench.
fn tau_of(
    links: &[LinkData],
    qd: &[f64],
    qdd: &[f64],
    g0: &Vector3<f64>,
    point: Vector3<f64>,
) -> DVector<f64> {
    recursion(links, qd, qdd, g0, &EndWrench::none(point)).tau
}

/// M(q), column k = NE₀(q, 0, e_k).
pub fn inertia_by_calls(links: &[LinkData], point: Vector3<f64>) -> DMatrix<f64> {
    let n = links.len();
    let zero = vec![0.0; n];
    let mut m = DMatrix::zeros(n, n);
    for k in 0..n {
        let mut e = zero.clone();
        e[k] = 1.0;
        m.set_column(k, &tau_of(links, &zero, &e, &Vector3::zeros(), point));
    }
    m
}

/// c(q, q̇) = NE₀(q, q̇, 0).
pub fn velocity_terms_by_call(links: &[LinkData], qd: &[f64], point: Vector3<f64>) -> DVector<f64> {
    let zero = vec![0.0; links.len()];
    tau_of(links, qd, &zero, &Vector3::zeros(), point)
}

/// g(q) = NE(q, 0, 0) with the gravity g0.
pub fn gravity_by_call(links: &[LinkData], g0: &Vector3<f64>, point: Vector3<f64>) -> DVector<f64> {
    let zero = vec![0.0; links.len()];
    tau_of(links, &zero, &zero, g0, point)
}

/// T = ½ q̇ᵀ NE₀(q, 0, q̇) (= q̇ᵀ NE₀(q, 0, q̇/2) = ½ q̇ᵀ M q̇) [J].
pub fn kinetic_energy_by_call(links: &[LinkData], qd: &[f64], point: Vector3<f64>) -> f64 {
    let zero = vec![0.0; links.len()];
    let m_qd = tau_of(links, &zero, qd, &Vector3::zeros(), point);
    0.5 * DVector::from_column_slice(qd).dot(&m_qd)
}

/// ⁰R_n = ⁰R_1 ¹R_2 ⋯: frame n in the base frame.
pub fn base_rotation(links: &[LinkData]) -> Matrix3<f64> {
    links.iter().fold(Matrix3::identity(), |r, l| r * l.rot)
}

/// Jᵀ F_e: the joint forces that balance the wrench the end effector exerts, from the
/// geometric Jacobian at the end-effector point, F_e = (⁰R_n f, ⁰R_n μ) in the base frame.
pub fn jacobian_transpose_wrench(
    model: &RobotModel,
    q: &[f64],
    links: &[LinkData],
    wrench: &EndWrench,
) -> DVector<f64> {
    let r0n = base_rotation(links);
    let j = kinematics::jacobian(model, &DVector::from_column_slice(q));
    j.linear.transpose() * DVector::from_column_slice((r0n * wrench.force).as_slice())
        + j.angular.transpose() * DVector::from_column_slice((r0n * wrench.moment).as_slice())
}

/// Everything the report shows.
#[derive(Clone, Debug, PartialEq)]
pub struct NewtonEulerOutcome {
    pub links: Vec<LinkData>,
    /// The traced call: NE(q, q̇, q̈) at the state (NE₀ with gravity off), or a call of
    /// the course.
    pub main: Recursion,
    /// T = q̇ᵀ NE₀(q, 0, q̇/2) when that call is traced [J].
    pub traced_kinetic: Option<f64>,
    /// The end-effector wrench in frame n, when one is given.
    pub wrench: Option<EndWrench>,
    /// Jᵀ F_e of that wrench.
    pub jt_wrench: Option<DVector<f64>>,
    pub inertia: Option<DMatrix<f64>>,
    pub velocity: Option<DVector<f64>>,
    pub gravity: Option<DVector<f64>>,
    pub kinetic: Option<f64>,
}

/// The wrench in frame n: as given, or ⁰R_nᵀ times the base-frame vectors.
fn wrench_in_last(links: &[LinkData], w: &GivenWrench, point: Vector3<f64>) -> EndWrench {
    let r = match w.frame {
        WrenchFrame::Last => Matrix3::identity(),
        WrenchFrame::Base => base_rotation(links).transpose(),
    };
    EndWrench {
        force: r * w.force,
        moment: r * w.moment,
        point,
    }
}

/// The arguments (q̇, q̈, g0) of the traced call.
fn traced_arguments(input: &NewtonEulerInput) -> (Vec<f64>, Vec<f64>, Vector3<f64>) {
    let zero = vec![0.0; input.q.len()];
    let g = input.model.gravity;
    match input.options.traced {
        Traced::State if input.options.gravity => (input.qd.clone(), input.qdd.clone(), g),
        Traced::State => (input.qd.clone(), input.qdd.clone(), Vector3::zeros()),
        Traced::Velocity => (input.qd.clone(), zero, Vector3::zeros()),
        Traced::Gravity => (zero.clone(), zero, g),
        Traced::Kinetic => (
            zero,
            input.qd.iter().map(|v| v / 2.0).collect(),
            Vector3::zeros(),
        ),
    }
}

/// The traced call and the calls the input lists.
pub fn run(input: &NewtonEulerInput) -> NewtonEulerOutcome {
    let links = link_data(&input.model, input.point, &input.q);
    let point = input.model.tool.p;
    let (qd, qdd, g0) = traced_arguments(input);
    let wrench = input.wrench.map(|w| wrench_in_last(&links, &w, point));
    let main = recursion(
        &links,
        &qd,
        &qdd,
        &g0,
        &wrench.unwrap_or(EndWrench::none(point)),
    );
    let traced_kinetic = (input.options.traced == Traced::Kinetic)
        .then(|| DVector::from_column_slice(&input.qd).dot(&main.tau));
    let jt_wrench = wrench.map(|w| jacobian_transpose_wrench(&input.model, &input.q, &links, &w));
    let has = |c: NeCall| input.options.calls.contains(&c);
    NewtonEulerOutcome {
        inertia: has(NeCall::Inertia).then(|| inertia_by_calls(&links, point)),
        velocity: has(NeCall::Velocity).then(|| velocity_terms_by_call(&links, &input.qd, point)),
        gravity: has(NeCall::Gravity).then(|| gravity_by_call(&links, &input.model.gravity, point)),
        kinetic: has(NeCall::Kinetic).then(|| kinetic_energy_by_call(&links, &input.qd, point)),
        links,
        main,
        traced_kinetic,
        wrench,
        jt_wrench,
    }
}
