//! Numeric kinematics of a [`RobotModel`]: forward kinematics, geometric Jacobians and
//! the velocity-product term J̇(q, q̇) q̇, all in the base frame.
//!
//! Indices are 0-based in code: joint `i` moves body `i`; "body 0" is the first moving
//! link (the lecture's link 1). Lengths in m, angles in rad, linear velocities in m/s,
//! angular velocities in rad/s, accelerations in m/s² and rad/s².

use crate::model::{ChainKind, Frame, JointKind, RobotModel};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Everything forward kinematics gives at one configuration q, in base coordinates,
/// computed once and shared by the Jacobian and dynamics routines.
///
/// For joint/body i (0-based), with `X_{-1}` the base frame:
/// - `frames[i] = X_i = X_{i−1} · pre_i · motion_i(q_i) · post_i` (body frame i);
/// - `axes[i] = z_i = R(X_{i−1} · pre_i) axis_i` (unit joint axis, fixed to body i−1);
/// - `origins[i] = o_i = p(X_{i−1} · pre_i)` (a point on joint axis i, fixed to body i−1);
/// - `coms[i] = p_ci = X_i · com_i` (centre of mass of body i);
/// - `tool = X_{n−1} · tool` (the end-effector frame; the base frame when n = 0).
#[derive(Debug, Clone, PartialEq)]
pub struct ChainState {
    pub frames: Vec<Frame>,
    pub axes: Vec<Vector3<f64>>,
    pub origins: Vec<Vector3<f64>>,
    pub coms: Vec<Vector3<f64>>,
    pub tool: Frame,
}

impl ChainState {
    /// Forward kinematics at `q` (length n).
    pub fn new(model: &RobotModel, q: &DVector<f64>) -> Self {
        let n = model.dof();
        let mut s = ChainState {
            frames: vec![Frame::identity(); n],
            axes: vec![Vector3::zeros(); n],
            origins: vec![Vector3::zeros(); n],
            coms: vec![Vector3::zeros(); n],
            tool: Frame::identity(),
        };
        s.update(model, q.as_slice());
        s
    }

    /// Recomputes the state at `q` in place (no allocation once sized for `model`).
    pub fn update(&mut self, model: &RobotModel, q: &[f64]) {
        self.update_turns(model, q, None);
    }

    /// [`ChainState::update`] with the revolute joints' `q_i.sin_cos()` given in
    /// `turns` (entry i for joint i; others unread) where the caller has them (the
    /// dynamics workspace at the same q): the same numbers without the sin/cos pass.
    pub fn update_turns(&mut self, model: &RobotModel, q: &[f64], turns: Option<&[(f64, f64)]>) {
        let n = model.dof();
        assert_eq!(
            q.len(),
            n,
            "q has {} entries, the robot {} joints",
            q.len(),
            n
        );
        self.frames.resize(n, Frame::identity());
        self.axes.resize(n, Vector3::zeros());
        self.origins.resize(n, Vector3::zeros());
        self.coms.resize(n, Vector3::zeros());
        let mut x = Frame::identity();
        for (i, (joint, body)) in model.joints.iter().zip(&model.bodies).enumerate() {
            let motion = match (turns, joint.kind) {
                (Some(t), JointKind::Revolute) => joint.turn(t[i]),
                _ => joint.motion(q[i]),
            };
            let j = x.compose(&joint.pre);
            let next = j.compose(&motion).compose(&joint.post);
            self.axes[i] = j.r * joint.axis;
            self.origins[i] = j.p;
            x = next;
            self.frames[i] = x;
            self.coms[i] = x.apply(&body.com);
        }
        self.tool = x.compose(&model.tool);
    }

    /// Number of joints n.
    pub fn dof(&self) -> usize {
        self.frames.len()
    }
}

/// Forward kinematics: the body frames `X_1 … X_n` in the base frame,
/// `X_i = X_{i−1} · pre_i · motion_i(q_i) · post_i`.
pub fn forward(model: &RobotModel, q: &DVector<f64>) -> Vec<Frame> {
    ChainState::new(model, q).frames
}

/// The end-effector frame `X_n · tool` in the base frame (the base frame if n = 0).
pub fn end_effector(model: &RobotModel, q: &DVector<f64>) -> Frame {
    ChainState::new(model, q).tool
}

/// Angle [rad] of a rotation about z: `atan2(R_21, R_11)`.
fn planar_angle(r: &Matrix3<f64>) -> f64 {
    r[(1, 0)].atan2(r[(0, 0)])
}

/// Planar task pose `(x, y, φ)` of the end effector [m, m, rad] for a planar chain:
/// (x, y) is the tool point and `φ = Σ_i (θ_offset_i + q_i [i revolute])`, the angle of
/// the end-effector x axis from the base x axis, not wrapped to (−π, π] (so it is a
/// smooth function of q). Constant rotations of the model contribute their angle in
/// (−π, π].
pub fn planar_pose(model: &RobotModel, q: &DVector<f64>) -> (f64, f64, f64) {
    debug_assert!(
        matches!(model.chain, crate::model::ChainKind::Planar),
        "planar_pose on a spatial chain"
    );
    let ee = end_effector(model, q);
    let mut phi = planar_angle(&model.tool.r);
    for (joint, &qi) in model.joints.iter().zip(q.iter()) {
        phi += planar_angle(&joint.pre.r) + planar_angle(&joint.post.r);
        if joint.kind == JointKind::Revolute {
            phi += qi;
        }
    }
    (ee.p.x, ee.p.y, phi)
}

/// A geometric Jacobian split into its linear (3×n, [m/rad] or [1]) and angular
/// (3×n, [1] or [rad/m] = 0) parts, base coordinates: `v = J_v q̇`, `ω = J_ω q̇`.
#[derive(Debug, Clone, PartialEq)]
pub struct Jacobian {
    pub linear: DMatrix<f64>,
    pub angular: DMatrix<f64>,
}

impl Jacobian {
    /// The 6×n matrix `[J_v; J_ω]`.
    pub fn stacked(&self) -> DMatrix<f64> {
        let n = self.linear.ncols();
        let mut j = DMatrix::zeros(6, n);
        j.rows_mut(0, 3).copy_from(&self.linear);
        j.rows_mut(3, 3).copy_from(&self.angular);
        j
    }
}

/// Geometric Jacobian of the point x (base coordinates) carried by body `body`, from a
/// computed [`ChainState`]. Column j, for j ≤ body:
/// revolute `[z_j × (x − o_j); z_j]`, prismatic `[z_j; 0]`; columns j > body are zero.
pub fn jacobian_at(
    state: &ChainState,
    model: &RobotModel,
    body: usize,
    x: &Vector3<f64>,
) -> Jacobian {
    let n = state.dof();
    assert!(body < n, "body {body} out of range for {n} joints");
    let mut linear = DMatrix::zeros(3, n);
    let mut angular = DMatrix::zeros(3, n);
    for j in 0..=body {
        let z = state.axes[j];
        match model.joints[j].kind {
            JointKind::Revolute => {
                linear
                    .fixed_view_mut::<3, 1>(0, j)
                    .copy_from(&z.cross(&(x - state.origins[j])));
                angular.fixed_view_mut::<3, 1>(0, j).copy_from(&z);
            }
            JointKind::Prismatic => {
                linear.fixed_view_mut::<3, 1>(0, j).copy_from(&z);
            }
        }
    }
    Jacobian { linear, angular }
}

/// Geometric Jacobian (3×n linear, 3×n angular) of the point `point_in_body` [m], given
/// in the frame of body `body` (0-based), at configuration q:
/// `ẋ = J_v(q) q̇`, `ω_body = J_ω(q) q̇`, with x = X_body · point_in_body.
pub fn jacobian_point(
    model: &RobotModel,
    q: &DVector<f64>,
    body: usize,
    point_in_body: &Vector3<f64>,
) -> Jacobian {
    let s = ChainState::new(model, q);
    let x = s.frames[body].apply(point_in_body);
    jacobian_at(&s, model, body, &x)
}

/// Geometric Jacobian of the end effector (tool point `p_ee = o_n + R_n tool`):
/// `ṗ_ee = J_v q̇` (3×n), `ω_n = J_ω q̇` (3×n). Panics for n = 0.
pub fn jacobian(model: &RobotModel, q: &DVector<f64>) -> Jacobian {
    let s = ChainState::new(model, q);
    let n = s.dof();
    jacobian_at(&s, model, n - 1, &s.tool.p)
}

/// Velocity and acceleration of a body frame origin in base coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyMotion {
    /// Angular velocity ω [rad/s].
    pub omega: Vector3<f64>,
    /// Angular acceleration ω̇ [rad/s²].
    pub alpha: Vector3<f64>,
    /// Linear velocity of the body frame origin v [m/s].
    pub v: Vector3<f64>,
    /// Linear acceleration of the body frame origin a [m/s²].
    pub a: Vector3<f64>,
}

impl BodyMotion {
    /// Velocity `v + ω × r` and acceleration `a + ω̇ × r + ω × (ω × r)` of the body point x
    /// (base coordinates), r = x − p where p is the body frame origin.
    pub fn point(&self, origin: &Vector3<f64>, x: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let r = x - origin;
        let v = self.v + self.omega.cross(&r);
        let a = self.a + self.alpha.cross(&r) + self.omega.cross(&self.omega.cross(&r));
        (v, a)
    }
}

/// Forward velocity/acceleration propagation in base coordinates (fixed base, no gravity):
/// revolute i, with r_o = o_i − p_{i−1}, r = p_i − o_i:
///   `ω_i = ω_{i−1} + q̇_i z_i`, `ω̇_i = ω̇_{i−1} + q̈_i z_i + ω_{i−1} × q̇_i z_i`,
///   `a_o = a_{i−1} + ω̇_{i−1} × r_o + ω_{i−1} × (ω_{i−1} × r_o)`,
///   `a_i = a_o + ω̇_i × r + ω_i × (ω_i × r)` (v likewise);
/// prismatic i, with r = p_i − p_{i−1}:
///   `ω_i = ω_{i−1}`, `ω̇_i = ω̇_{i−1}`,
///   `a_i = a_{i−1} + ω̇_{i−1} × r + ω_{i−1} × (ω_{i−1} × r) + 2 ω_{i−1} × q̇_i z_i + q̈_i z_i`.
pub fn body_motions(
    model: &RobotModel,
    state: &ChainState,
    qd: &[f64],
    qdd: &[f64],
) -> Vec<BodyMotion> {
    let mut out = Vec::with_capacity(model.dof());
    body_motions_into(model, state, qd, qdd, &mut out);
    out
}

/// [`body_motions`] into `out` (cleared first): the same numbers, no allocation once
/// `out` has held n motions (the controller's task at every integrator stage).
pub fn body_motions_into(
    model: &RobotModel,
    state: &ChainState,
    qd: &[f64],
    qdd: &[f64],
    out: &mut Vec<BodyMotion>,
) {
    let n = model.dof();
    assert!(
        qd.len() == n && qdd.len() == n,
        "qd, qdd must have {n} entries"
    );
    out.clear();
    let mut prev = BodyMotion {
        omega: Vector3::zeros(),
        alpha: Vector3::zeros(),
        v: Vector3::zeros(),
        a: Vector3::zeros(),
    };
    let mut p_prev = Vector3::zeros();
    for i in 0..n {
        let z = state.axes[i];
        let p = state.frames[i].p;
        let next = match model.joints[i].kind {
            JointKind::Revolute => {
                let o = state.origins[i];
                let (v_o, a_o) = prev.point(&p_prev, &o);
                let omega = prev.omega + z * qd[i];
                let alpha = prev.alpha + z * qdd[i] + prev.omega.cross(&(z * qd[i]));
                let r = p - o;
                BodyMotion {
                    omega,
                    alpha,
                    v: v_o + omega.cross(&r),
                    a: a_o + alpha.cross(&r) + omega.cross(&omega.cross(&r)),
                }
            }
            JointKind::Prismatic => {
                let (v, a) = prev.point(&p_prev, &p);
                BodyMotion {
                    omega: prev.omega,
                    alpha: prev.alpha,
                    v: v + z * qd[i],
                    a: a + prev.omega.cross(&(z * qd[i])) * 2.0 + z * qdd[i],
                }
            }
        };
        out.push(next);
        prev = next;
        p_prev = p;
    }
}

/// `J̇(q, q̇) q̇` for the point `point_in_body` [m] of body `body`: the (linear [m/s²],
/// angular [rad/s²]) acceleration of that point and body when q̈ = 0, computed exactly by
/// [`body_motions`] (so `ẍ = J_v q̈ + J̇_v q̇`, `ω̇ = J_ω q̈ + J̇_ω q̇`).
pub fn jdot_qdot_point(
    model: &RobotModel,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    body: usize,
    point_in_body: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let s = ChainState::new(model, q);
    let zero = vec![0.0; model.dof()];
    let m = body_motions(model, &s, qd.as_slice(), &zero)[body];
    let x = s.frames[body].apply(point_in_body);
    let (_, a) = m.point(&s.frames[body].p, &x);
    (a, m.alpha)
}

/// `J̇(q, q̇) q̇` of the end effector (tool point): (linear [m/s²], angular [rad/s²]).
pub fn jdot_qdot(
    model: &RobotModel,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let n = model.dof();
    jdot_qdot_point(model, q, qd, n - 1, &model.tool.p)
}

/// The task Jacobian and drift J̇q̇ for the task kind: `position` (x, y for planar
/// chains; x, y, z otherwise) or `pose` (planar x, y and the orientation angle φ).
pub fn task_terms(
    model: &RobotModel,
    kind: &str,
    q: &DVector<f64>,
    qd: &DVector<f64>,
) -> Option<(DMatrix<f64>, DVector<f64>, Vec<&'static str>)> {
    let jac = jacobian(model, q);
    let (jv, jw) = (&jac.linear, &jac.angular);
    let (av, aw) = jdot_qdot(model, q, qd);
    let n = model.dof();
    match (model.chain, kind) {
        (ChainKind::Planar, "position") => Some((
            DMatrix::from_fn(2, n, |i, j| jv[(i, j)]),
            DVector::from_vec(vec![av[0], av[1]]),
            vec!["x", "y"],
        )),
        (ChainKind::Planar, "pose") => Some((
            DMatrix::from_fn(3, n, |i, j| if i < 2 { jv[(i, j)] } else { jw[(2, j)] }),
            DVector::from_vec(vec![av[0], av[1], aw[2]]),
            vec!["x", "y", "φ"],
        )),
        (ChainKind::Spatial, "position") => Some((
            DMatrix::from_fn(3, n, |i, j| jv[(i, j)]),
            DVector::from_vec(vec![av[0], av[1], av[2]]),
            vec!["x", "y", "z"],
        )),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::build::{planar, PlanarLink};
    use crate::model::chain;
    use nalgebra::{Vector2, Vector3};

    fn two_r(l1: f64, l2: f64) -> RobotModel {
        let link = |l| PlanarLink {
            kind: JointKind::Revolute,
            length: l,
            angle: 0.0,
            mass: 1.0,
            com: Vector2::new(l / 2.0, 0.0),
            inertia: 0.1,
        };
        planar(&[link(l1), link(l2)], Vector2::new(0.0, -9.81))
    }

    #[test]
    fn planar_2r_pose_and_jacobian_match_the_textbook() {
        let (l1, l2) = (1.0, 0.7);
        let m = two_r(l1, l2);
        let q = DVector::from_vec(vec![0.3, -1.1]);
        let (x, y, phi) = planar_pose(&m, &q);
        let (c1, s1) = (q[0].cos(), q[0].sin());
        let (c12, s12) = ((q[0] + q[1]).cos(), (q[0] + q[1]).sin());
        assert!((x - (l1 * c1 + l2 * c12)).abs() < 1e-15);
        assert!((y - (l1 * s1 + l2 * s12)).abs() < 1e-15);
        assert!((phi - (q[0] + q[1])).abs() < 1e-15);
        let j = jacobian(&m, &q);
        let expect = DMatrix::from_row_slice(
            3,
            2,
            &[
                -l1 * s1 - l2 * s12,
                -l2 * s12,
                l1 * c1 + l2 * c12,
                l2 * c12,
                0.0,
                0.0,
            ],
        );
        assert!((j.linear - expect).norm() < 1e-15);
        assert_eq!(
            j.angular.row(2).iter().copied().collect::<Vec<_>>(),
            vec![1.0, 1.0]
        );
    }

    #[test]
    fn planar_2r_jdot_qdot_matches_the_textbook() {
        // ẍ with q̈ = 0: −l1 c1 q̇1² − l2 c12 (q̇1+q̇2)², likewise for y with sines.
        let (l1, l2) = (1.0, 0.7);
        let m = two_r(l1, l2);
        let q = DVector::from_vec(vec![0.3, -1.1]);
        let qd = DVector::from_vec(vec![0.8, 1.9]);
        let (lin, ang) = jdot_qdot(&m, &q, &qd);
        let w12 = qd[0] + qd[1];
        let ex = -l1 * q[0].cos() * qd[0].powi(2) - l2 * (q[0] + q[1]).cos() * w12 * w12;
        let ey = -l1 * q[0].sin() * qd[0].powi(2) - l2 * (q[0] + q[1]).sin() * w12 * w12;
        assert!((lin - Vector3::new(ex, ey, 0.0)).norm() < 1e-14);
        assert!(ang.norm() < 1e-15);
    }

    /// The walk along the chain as [`chain::step`] takes it, every product computed.
    fn stepped_frames(model: &RobotModel, q: &[f64]) -> Vec<Frame> {
        let mut x = Frame::identity();
        let mut out = Vec::new();
        for (joint, &qi) in model.joints.iter().zip(q) {
            let motion = joint.motion(qi);
            let Ok((j, next)) = chain::step(&x, &joint.pre, &motion, &joint.post, &());
            out.extend([j, next]);
            x = next;
        }
        out.push(x.compose(&model.tool));
        out
    }

    /// [`ChainState::update`] gives [`chain::step`]'s frames, axes and origins bit for
    /// bit on 3 000 random planar and DH robots, at random q with entries exactly 0, −0,
    /// ±π/2 and ±π among them.
    #[test]
    fn chain_state_frames_are_the_stepped_frames_bits() {
        use crate::algorithms::dynamics::tests::{random_robot, uniform};
        use std::f64::consts::{FRAC_PI_2, PI};
        let mut next = uniform(0x0123_4567_89ab_cdef);
        let bits =
            |f: &Frame| -> Vec<u64> { f.r.iter().chain(f.p.iter()).map(|x| x.to_bits()).collect() };
        let special = [0.0, -0.0, FRAC_PI_2, -FRAC_PI_2, PI, -PI];
        for _ in 0..3000 {
            let model = random_robot(&mut next);
            let n = model.dof();
            let q: Vec<f64> = (0..n)
                .map(|_| match next() < 0.4 {
                    true => special[((next() * 6.0) as usize).min(5)],
                    false => 8.0 * next() - 4.0,
                })
                .collect();
            let s = ChainState::new(&model, &DVector::from_vec(q.clone()));
            let old = stepped_frames(&model, &q);
            for (i, joint) in model.joints.iter().enumerate() {
                let (j, x) = (&old[2 * i], &old[2 * i + 1]);
                assert_eq!(bits(&s.frames[i]), bits(x), "frame {i} at {q:?}");
                let axis = j.r * joint.axis;
                assert_eq!(s.axes[i].map(f64::to_bits), axis.map(f64::to_bits));
                assert_eq!(s.origins[i].map(f64::to_bits), j.p.map(f64::to_bits));
            }
            assert_eq!(bits(&s.tool), bits(&old[2 * n]));
        }
    }

    #[test]
    fn update_in_place_equals_fresh_state() {
        let m = two_r(1.0, 0.5);
        let q1 = DVector::from_vec(vec![0.1, 0.2]);
        let q2 = DVector::from_vec(vec![-0.7, 2.2]);
        let mut s = ChainState::new(&m, &q1);
        s.update(&m, q2.as_slice());
        assert_eq!(s, ChainState::new(&m, &q2));
    }
}
