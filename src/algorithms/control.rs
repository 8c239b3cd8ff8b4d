//! Torque control laws over a [`RobotModel`] (the controller's model, which may differ
//! from the plant's): joint PD with gravity compensation, and feedback linearization
//! `τ = M̂(q) a + ĉ(q, q̇) + ĝ(q)` (so that q̈ = a when M̂, ĉ, ĝ are exact) with
//! - a joint-space PD, `a = K_P (q_d − q) − K_D q̇`;
//! - a Cartesian PD on the end-effector position with null-space damping and, optionally,
//!   a null-space joint target, eq. (12) of the exam below:
//!   `a = J# (K_P (p_d − f(q)) − K_D J q̇ − J̇ q̇) + (I − J# J)(α (q_k,d − q_k) e_k − K_v q̇)`;
//! - the joint-space decomposition, eqs. (14)–(19): joint k by a PD,
//!   `a_k = k_p,k (q_k,d − q_k) − k_d,k q̇_k`, the other joints (square J_r) keeping the
//!   end effector at p_d, `a_r = J_r⁻¹ (K_P (p_d − f(q)) − K_D J q̇ − J̇ q̇ − J_k a_k)`.
//!
//! The velocity term is `−(K_D J + J̇) q̇` as in eq. (18); eqs. (19)–(20) print
//! `−(K_D J − J̇) q̇`, a typo (see ../shared/seeds/README.md): with it the end effector
//! drifts (a test below shows it).
//! See: Robotics 2, 4 Feb 2021, Ex. 3, eqs. (10)–(20).
//!
//! Tasks are end-effector positions: (x, y) for planar chains, (x, y, z) otherwise.

use crate::algorithms::dynamics::{self, Workspace};
use crate::algorithms::kinematics::{body_motions, jacobian_at, ChainState};
use crate::model::{ChainKind, RobotModel};
use nalgebra::{DMatrix, DVector};

mod in_place;

/// End-effector position task at one state: `p = f(q)` [m], `J = ∂f/∂q` (m×n) and the
/// drift `J̇(q, q̇) q̇` [m/s²], m = 2 (planar) or 3.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskState {
    pub p: DVector<f64>,
    pub j: DMatrix<f64>,
    pub jdot_qdot: DVector<f64>,
}

/// Task coordinates of the model: 2 for planar chains (x, y), 3 otherwise.
pub fn task_dim(model: &RobotModel) -> usize {
    match model.chain {
        ChainKind::Planar => 2,
        ChainKind::Spatial => 3,
    }
}

/// The position task at (q, q̇), from one forward-kinematics pass.
pub fn position_task(model: &RobotModel, q: &[f64], qd: &[f64]) -> TaskState {
    task_at(
        model,
        &ChainState::new(model, &DVector::from_column_slice(q)),
        qd,
    )
}

/// [`position_task`] from the forward kinematics `s` at q.
fn task_at(model: &RobotModel, s: &ChainState, qd: &[f64]) -> TaskState {
    let n = model.dof();
    let m = task_dim(model);
    let x = s.tool.p;
    let jac = jacobian_at(s, model, n - 1, &x);
    let zero = vec![0.0; n];
    let motion = body_motions(model, s, qd, &zero)[n - 1];
    let (_, acc) = motion.point(&s.frames[n - 1].p, &x);
    TaskState {
        p: DVector::from_fn(m, |i, _| x[i]),
        j: DMatrix::from_fn(m, n, |i, k| jac.linear[(i, k)]),
        jdot_qdot: DVector::from_fn(m, |i, _| acc[i]),
    }
}

/// A control law with its gains and set-points. Joint indices are 0-based here.
#[derive(Debug, Clone, PartialEq)]
pub enum TorqueLaw {
    /// `τ = K_P (q_d − q) − K_D q̇ + ĝ(q)`.
    PdGravity {
        q_d: DVector<f64>,
        kp: DMatrix<f64>,
        kd: DMatrix<f64>,
    },
    /// Feedback linearization with a joint PD: `a = K_P (q_d − q) − K_D q̇`.
    ComputedTorque {
        q_d: DVector<f64>,
        kp: DMatrix<f64>,
        kd: DMatrix<f64>,
    },
    /// Feedback linearization with a Cartesian PD and null-space terms (eq. (12));
    /// `joint = Some((k, q_k,d, α))` adds the null-space joint target.
    Cartesian {
        p_d: DVector<f64>,
        kp: DMatrix<f64>,
        kd: DMatrix<f64>,
        kv: DMatrix<f64>,
        joint: Option<(usize, f64, f64)>,
    },
    /// Feedback linearization with the joint-space decomposition (eq. (19)).
    JointDecomposition {
        p_d: DVector<f64>,
        kp: DMatrix<f64>,
        kd: DMatrix<f64>,
        joint: usize,
        target: f64,
        kp_joint: f64,
        kd_joint: f64,
    },
}

impl TorqueLaw {
    /// Whether the law regulates the end-effector position.
    pub fn has_task(&self) -> bool {
        matches!(
            self,
            TorqueLaw::Cartesian { .. } | TorqueLaw::JointDecomposition { .. }
        )
    }

    /// The driven joint and its target, for the laws that have one.
    pub fn joint_target(&self) -> Option<(usize, f64)> {
        match self {
            TorqueLaw::Cartesian {
                joint: Some((k, t, _)),
                ..
            } => Some((*k, *t)),
            TorqueLaw::JointDecomposition { joint, target, .. } => Some((*joint, *target)),
            _ => None,
        }
    }

    /// The regulated errors at q (what should go to zero): `q_d − q` for the joint laws;
    /// `p_d − f(q)` followed by `q_k,d − q_k` (if any) for the task laws.
    pub fn errors(&self, q: &[f64], task: Option<&TaskState>) -> Vec<f64> {
        match self {
            TorqueLaw::PdGravity { q_d, .. } | TorqueLaw::ComputedTorque { q_d, .. } => {
                q_d.iter().zip(q).map(|(d, x)| d - x).collect()
            }
            TorqueLaw::Cartesian { p_d, .. } | TorqueLaw::JointDecomposition { p_d, .. } => {
                let task = task.expect("task laws evaluate the task");
                let mut e: Vec<f64> = (p_d - &task.p).iter().copied().collect();
                if let Some((k, t)) = self.joint_target() {
                    e.push(t - q[k]);
                }
                e
            }
        }
    }
}

/// A regulated quantity: its key (`q3`, `p`), and the indices of [`TorqueLaw::errors`] whose
/// Euclidean norm measures it.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    pub key: String,
    pub indices: Vec<usize>,
}

impl TorqueLaw {
    /// The regulated quantities of the law (for a model with n joints and m task
    /// coordinates): each joint `q1 … qn` for the joint laws; the end-effector position
    /// `p` and the driven joint `qk` for the task laws.
    pub fn targets(&self, n: usize, m: usize) -> Vec<Target> {
        if !self.has_task() {
            return (0..n)
                .map(|i| Target {
                    key: format!("q{}", i + 1),
                    indices: vec![i],
                })
                .collect();
        }
        let mut t = vec![Target {
            key: "p".into(),
            indices: (0..m).collect(),
        }];
        if let Some((k, _)) = self.joint_target() {
            t.push(Target {
                key: format!("q{}", k + 1),
                indices: vec![m],
            });
        }
        t
    }
}

/// `J_r`: the columns of J other than k (m×(n−1)), and `J_k`, column k.
pub fn split_columns(j: &DMatrix<f64>, k: usize) -> (DMatrix<f64>, DVector<f64>) {
    let keep: Vec<usize> = (0..j.ncols()).filter(|&c| c != k).collect();
    (j.select_columns(&keep), j.column(k).into_owned())
}

/// `det J_r` of the joint-space decomposition (J12 of the exam when k is the third joint):
/// `det J12 = l1 (l2 sin q2 + l3 sin(q2 + q3))` for the planar 3R.
pub fn decomposition_det(j: &DMatrix<f64>, k: usize) -> f64 {
    split_columns(j, k).0.determinant()
}

/// The joint-space decomposition acceleration, eq. (19) with the velocity term of
/// eq. (18): `a_k = k_p,k (q_k,d − q_k) − k_d,k q̇_k`,
/// `a_r = J_r⁻¹ (K_P (p_d − f) − K_D J q̇ − J̇ q̇ − J_k a_k)`. `None` when J_r is singular.
/// `drift_sign = +1` is the correct law; −1 reproduces the misprint of eq. (19).
#[allow(clippy::too_many_arguments)]
pub fn decomposition_acceleration(
    task: &TaskState,
    q: &[f64],
    qd: &[f64],
    p_d: &DVector<f64>,
    kp: &DMatrix<f64>,
    kd: &DMatrix<f64>,
    (k, target, kp_joint, kd_joint): (usize, f64, f64, f64),
    drift_sign: f64,
) -> Option<DVector<f64>> {
    let n = q.len();
    let qd_v = DVector::from_column_slice(qd);
    let a_k = kp_joint * (target - q[k]) - kd_joint * qd[k];
    let (j_r, j_k) = split_columns(&task.j, k);
    let rhs =
        kp * (p_d - &task.p) - kd * (&task.j * &qd_v) - &task.jdot_qdot * drift_sign - j_k * a_k;
    let a_r = j_r.lu().solve(&rhs)?;
    if a_r.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let mut a = DVector::zeros(n);
    let mut r = 0;
    for i in 0..n {
        if i == k {
            a[i] = a_k;
        } else {
            a[i] = a_r[r];
            r += 1;
        }
    }
    Some(a)
}

/// The Cartesian acceleration with null-space terms, eq. (12):
/// `a = J# (K_P (p_d − f) − K_D J q̇ − J̇ q̇) + (I − J# J)(α (q_k,d − q_k) e_k − K_v q̇)`,
/// `J# = Jᵀ (J Jᵀ)⁻¹`. `None` when J Jᵀ is singular.
pub fn cartesian_acceleration(
    task: &TaskState,
    q: &[f64],
    qd: &[f64],
    p_d: &DVector<f64>,
    (kp, kd, kv): (&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>),
    joint: Option<(usize, f64, f64)>,
) -> Option<DVector<f64>> {
    let n = q.len();
    let qd_v = DVector::from_column_slice(qd);
    let j = &task.j;
    let jjt_inv = (j * j.transpose()).try_inverse()?;
    let j_pinv = j.transpose() * jjt_inv;
    let b = kp * (p_d - &task.p) - kd * (j * &qd_v) - &task.jdot_qdot;
    let mut a0 = -(kv * &qd_v);
    if let Some((k, target, alpha)) = joint {
        a0[k] += alpha * (target - q[k]);
    }
    let proj = DMatrix::identity(n, n) - &j_pinv * j;
    Some(&j_pinv * b + proj * a0)
}

/// What the controller commands at one state.
#[derive(Debug, Clone, PartialEq)]
pub struct Command {
    /// Joint torques before any saturation [N·m | N].
    pub tau: DVector<f64>,
    /// The task at this state (task laws only).
    pub task: Option<TaskState>,
}

/// A control law bound to the controller's model, with scratch for the dynamics and
/// the task laws.
#[derive(Debug, Clone)]
pub struct Controller {
    /// The model the controller believes in (M̂, ĉ, ĝ).
    pub model: RobotModel,
    pub law: TorqueLaw,
    ws: Workspace,
    bias: Vec<f64>,
    /// The forward kinematics of the last task evaluated, updated in place.
    chain: Option<ChainState>,
    /// The buffers of the task laws' accelerations.
    scratch: in_place::Scratch,
    /// The last command (refilled in place), whether the law was defined there, and the
    /// (q, q̇) it was computed at, bit for bit (empty: no command kept).
    last: Command,
    defined: bool,
    last_at: Vec<u64>,
}

impl Controller {
    pub fn new(model: RobotModel, law: TorqueLaw) -> Self {
        let (n, m) = (model.dof(), task_dim(&model));
        let task = law.has_task().then(|| empty_task(n, m));
        Controller {
            ws: Workspace::new(&model),
            bias: vec![0.0; n],
            chain: None,
            scratch: in_place::Scratch::default(),
            last: Command {
                tau: DVector::zeros(n),
                task,
            },
            defined: false,
            last_at: Vec::new(),
            model,
            law,
        }
    }

    /// The dynamics workspace, at the q of the last command that ran Newton–Euler.
    pub fn workspace(&self) -> &Workspace {
        &self.ws
    }

    /// The task at (q, q̇) if the law has one.
    pub fn task(&self, q: &[f64], qd: &[f64]) -> Option<TaskState> {
        self.law
            .has_task()
            .then(|| position_task(&self.model, q, qd))
    }

    /// [`Controller::command`], kept: a call at the (q, q̇) of the previous one (bit for
    /// bit; the integrator's last stage is the state its step records) returns the
    /// command computed there. The command is refilled in place (no allocation).
    pub fn command_at(&mut self, q: &[f64], qd: &[f64]) -> Option<&Command> {
        let bits = q.iter().chain(qd).map(|x| x.to_bits());
        let same = self.last_at.len() == q.len() + qd.len()
            && self.last_at.iter().copied().eq(bits.clone());
        if !same {
            self.defined = self.refill(q, qd);
            self.last_at.clear();
            self.last_at.extend(bits);
        }
        self.defined.then_some(&self.last)
    }

    /// The torque command at (q, q̇). `None` when the law is undefined there (a singular
    /// J_r or J Jᵀ).
    pub fn command(&mut self, q: &[f64], qd: &[f64]) -> Option<Command> {
        self.command_at(q, qd).cloned()
    }

    /// [`Controller::task`] into the kept command's task, over the controller's own
    /// forward-kinematics buffers (updated in place: the same numbers as a fresh pass).
    fn task_in_place(&mut self, q: &[f64], qd: &[f64]) {
        if !self.law.has_task() {
            self.last.task = None;
            return;
        }
        let (n, m) = (self.model.dof(), task_dim(&self.model));
        // Sized at construction; made here too should `law` have been changed since.
        let task = self.last.task.get_or_insert_with(|| empty_task(n, m));
        // The joint transforms first (command's Newton–Euler reads them at this q), so
        // that forward kinematics takes their sin/cos.
        self.ws.set_transforms(&self.model, q);
        let st = match &mut self.chain {
            Some(st) => {
                st.update_turns(&self.model, q, self.ws.turns_at(q));
                st
            }
            None => self
                .chain
                .insert(ChainState::new(&self.model, &DVector::from_column_slice(q))),
        };
        self.scratch.fill_task(&self.model, st, qd, task);
    }

    /// The command at (q, q̇) into `self.last`; false where the law is undefined.
    fn refill(&mut self, q: &[f64], qd: &[f64]) -> bool {
        self.task_in_place(q, qd);
        let task = self.last.task.as_ref();
        let sc = &mut self.scratch;
        let ok = match &self.law {
            TorqueLaw::PdGravity { q_d, kp, kd } => {
                let (qd_v, q_v) = (
                    DVector::from_column_slice(qd),
                    DVector::from_column_slice(q),
                );
                let g = gravity_in(&self.model, &mut self.ws, &mut self.bias, q);
                self.last.tau = kp * (q_d - &q_v) - kd * &qd_v + g;
                return true;
            }
            TorqueLaw::ComputedTorque { q_d, kp, kd } => {
                let (qd_v, q_v) = (
                    DVector::from_column_slice(qd),
                    DVector::from_column_slice(q),
                );
                let a = kp * (q_d - &q_v) - kd * &qd_v;
                sc.a.clear();
                sc.a.extend(a.iter());
                true
            }
            TorqueLaw::Cartesian {
                p_d,
                kp,
                kd,
                kv,
                joint,
            } => {
                let task = task.expect("task law");
                sc.cartesian(task, (q, qd), p_d, (kp, kd, kv), *joint)
            }
            TorqueLaw::JointDecomposition {
                p_d,
                kp,
                kd,
                joint,
                target,
                kp_joint,
                kd_joint,
            } => {
                let task = task.expect("task law");
                let gains = (*joint, *target, *kp_joint, *kd_joint);
                sc.decomposition(task, (q, qd), p_d, (kp, kd), gains, 1.0)
            }
        };
        if ok {
            // τ = M̂(q) a + ĉ(q, q̇) + ĝ(q), by Newton–Euler with q̈ = a.
            let tau = self.last.tau.as_mut_slice();
            let (model, ws) = (&self.model, &mut self.ws);
            dynamics::rnea_in(model, ws, q, qd, &sc.a, &model.gravity, tau);
        }
        ok
    }
}

/// A zero task for n joints and m task coordinates (buffers to refill).
fn empty_task(n: usize, m: usize) -> TaskState {
    TaskState {
        p: DVector::zeros(m),
        j: DMatrix::zeros(m, n),
        jdot_qdot: DVector::zeros(m),
    }
}

/// ĝ(q) = rnea(q, 0, 0) of the controller's model, through its workspace and buffer
/// (rnea's bits: [`dynamics::gravity_or_rnea_at`]).
fn gravity_in(model: &RobotModel, ws: &mut Workspace, bias: &mut [f64], q: &[f64]) -> DVector<f64> {
    let zero = vec![0.0; q.len()];
    ws.set_transforms(model, q);
    dynamics::gravity_or_rnea_at(model, ws, &zero, &model.gravity, bias);
    DVector::from_column_slice(bias)
}

/// A copy of `model` whose body masses and inertias are scaled by `scale[i]` (centres of
/// mass unchanged): the controller's belief when the plant is heavier or lighter.
pub fn scaled_model(model: &RobotModel, scale: &[f64]) -> RobotModel {
    let mut m = model.clone();
    for (b, s) in m.bodies.iter_mut().zip(scale) {
        b.mass *= s;
        b.inertia *= *s;
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::build::{planar, PlanarLink};
    use crate::model::JointKind;
    use nalgebra::Vector2;
    use std::f64::consts::PI;

    fn three_r() -> RobotModel {
        let link = PlanarLink {
            kind: JointKind::Revolute,
            length: 1.0,
            angle: 0.0,
            mass: 1.0,
            com: Vector2::new(0.5, 0.0),
            inertia: 1.0 / 12.0,
        };
        planar(
            &[link.clone(), link.clone(), link],
            Vector2::new(0.0, -9.81),
        )
    }

    #[test]
    fn det_j12_matches_the_exam_formula() {
        // See: Robotics 2, 4 Feb 2021, Ex. 3: det J12 = l1 (l2 s2 + l3 s23).
        let m = three_r();
        for q in [[-PI / 9.0, 11.0 * PI / 18.0, -PI / 4.0], [0.3, -1.2, 2.0]] {
            let t = position_task(&m, &q, &[0.0; 3]);
            let det = decomposition_det(&t.j, 2);
            let expect = q[1].sin() + (q[1] + q[2]).sin();
            assert!((det - expect).abs() < 1e-14, "{det} {expect}");
        }
    }

    #[test]
    fn p_in_matches_the_corrected_official_value() {
        // See: Robotics 2, 4 Feb 2021, Ex. 3 (p_in, with the −l1 sin(π/9) correction of
        // ../shared/seeds/README.md), unit links.
        let m = three_r();
        let t = position_task(&m, &[-PI / 9.0, 11.0 * PI / 18.0, -PI / 4.0], &[0.0; 3]);
        let h = 2f64.sqrt() / 2.0;
        assert!((t.p[0] - ((PI / 9.0).cos() + h)).abs() < 1e-14);
        assert!((t.p[1] - (-(PI / 9.0).sin() + 1.0 + h)).abs() < 1e-14);
    }

    #[test]
    fn decomposition_realizes_the_task_acceleration() {
        // J a + J̇ q̇ must equal K_P e_p − K_D J q̇, and a_k the joint PD.
        let m = three_r();
        let (q, qd) = ([0.2, 1.1, -0.6], [0.3, -0.4, 0.5]);
        let t = position_task(&m, &q, &qd);
        let p_d = DVector::from_vec(vec![1.5, 1.2]);
        let kp = DMatrix::from_diagonal(&DVector::from_vec(vec![50.0, 60.0]));
        let kd = DMatrix::from_diagonal(&DVector::from_vec(vec![10.0, 12.0]));
        let a = decomposition_acceleration(&t, &q, &qd, &p_d, &kp, &kd, (2, -1.0, 9.0, 6.0), 1.0)
            .unwrap();
        let qd_v = DVector::from_column_slice(&qd);
        let pdd = &t.j * &a + &t.jdot_qdot;
        let want = &kp * (&p_d - &t.p) - &kd * (&t.j * &qd_v);
        assert!((pdd - want).norm() < 1e-12);
        assert!((a[2] - (9.0 * (-1.0 - q[2]) - 6.0 * qd[2])).abs() < 1e-15);
    }

    #[test]
    fn the_misprinted_sign_does_not_realize_the_task() {
        // With −(K_D J − J̇) q̇ (eqs. (19)–(20) as printed) p̈ is off by 2 J̇q̇.
        let m = three_r();
        let (q, qd) = ([0.2, 1.1, -0.6], [0.3, -0.4, 0.5]);
        let t = position_task(&m, &q, &qd);
        let p_d = t.p.clone();
        let z = DMatrix::zeros(2, 2);
        let a = decomposition_acceleration(&t, &q, &qd, &p_d, &z, &z, (2, q[2], 0.0, 0.0), -1.0)
            .unwrap();
        let pdd = &t.j * &a + &t.jdot_qdot;
        assert!((pdd - &t.jdot_qdot * 2.0).norm() < 1e-12);
        assert!(t.jdot_qdot.norm() > 0.1);
    }

    #[test]
    fn null_space_term_does_not_disturb_the_task() {
        let m = three_r();
        let (q, qd) = ([0.2, 1.1, -0.6], [0.3, -0.4, 0.5]);
        let t = position_task(&m, &q, &qd);
        let p_d = DVector::from_vec(vec![1.5, 1.2]);
        let kp = DMatrix::identity(2, 2) * 40.0;
        let kd = DMatrix::identity(2, 2) * 12.0;
        let kv = DMatrix::identity(3, 3) * 2.0;
        let with = cartesian_acceleration(&t, &q, &qd, &p_d, (&kp, &kd, &kv), Some((2, -1.5, 5.0)))
            .unwrap();
        let without = cartesian_acceleration(&t, &q, &qd, &p_d, (&kp, &kd, &kv), None).unwrap();
        assert!((&t.j * (with - without)).norm() < 1e-12);
    }

    #[test]
    fn sigma_min_of_a_stretched_arm_is_zero() {
        use crate::numerics::svd::sigma_min;
        let m = three_r();
        let t = position_task(&m, &[0.4, 0.0, 0.0], &[0.0; 3]);
        assert!(sigma_min(&t.j) < 1e-7);
        assert!(decomposition_det(&t.j, 2).abs() < 1e-15);
    }
}
