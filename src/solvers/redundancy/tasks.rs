//! The task kinds: each is a function r = f(q) evaluated over jets, which gives its
//! value r(q), Jacobian J = ∂f/∂q and drift terms (J̇q̇ at the acceleration level,
//! 2J̇q̈ + J̈q̇ at the jerk level) exactly from the robot model; and the right-hand side
//! b of J x = b at the chosen level, with the feedback of closed-loop control.

pub use super::input::TaskFn;
use super::input::{Implicit, TaskInput, TaskTarget};
use super::jet;
use super::Level;
use crate::define::user::Taylor2;
use crate::model::{JointKind, RobotModel};
use crate::numerics::jet::Jet;
use nalgebra::{DMatrix, DVector};

/// The kinematic context: the model (if any) and the joint coordinates' meaning.
pub struct Kin<'a> {
    pub model: Option<&'a RobotModel>,
    /// q are absolute link angles: q_rel,i = q_i − q_{i−1}.
    pub absolute: bool,
    pub n: usize,
}

impl Kin<'_> {
    /// Relative (model) joint jets from the user's coordinates.
    pub fn model_q(&self, q: &[Jet]) -> Vec<Jet> {
        if !self.absolute {
            return q.to_vec();
        }
        (0..q.len())
            .map(|i| if i == 0 { q[0] } else { q[i] - q[i - 1] })
            .collect()
    }

    /// Evaluates r along the jets q (user coordinates).
    pub fn eval(&self, f: &TaskFn, q: &[Jet]) -> Vec<Jet> {
        match f {
            TaskFn::Linear(c) => (0..c.nrows())
                .map(|i| (0..c.ncols()).fold(Jet::default(), |a, k| a + c[(i, k)] * q[k]))
                .collect(),
            TaskFn::Given(j, _) => (0..j.nrows())
                .map(|i| (0..j.ncols()).fold(Jet::default(), |a, k| a + j[(i, k)] * q[k]))
                .collect(),
            _ => {
                let model = self.model.expect("robot tasks have a model");
                let qm = self.model_q(q);
                match f {
                    TaskFn::Point {
                        body,
                        offset,
                        comps,
                    } => {
                        let p = jet::point(model, &qm, *body, offset);
                        comps.iter().map(|c| p[*c]).collect()
                    }
                    TaskFn::Angle { body } => vec![planar_angle(model, &qm, *body)],
                    TaskFn::Pose => {
                        let last = model.dof() - 1;
                        let p = jet::point(model, &qm, last, &jet::link_tip(model, last));
                        vec![p[0], p[1], planar_angle(model, &qm, last)]
                    }
                    TaskFn::Distance {
                        body,
                        offset,
                        center,
                    } => {
                        let p = jet::point(model, &qm, *body, offset);
                        let d2 = (0..3).fold(Jet::default(), |a, i| {
                            let d = p[i] - Jet::constant(center[i]);
                            a + d * d
                        });
                        vec![d2.sqrt()]
                    }
                    _ => unreachable!(),
                }
            }
        }
    }

    /// r(q).
    pub fn value(&self, f: &TaskFn, q: &[f64]) -> DVector<f64> {
        if let TaskFn::Implicit(u) = f {
            return local(u).value.clone();
        }
        let z = vec![0.0; q.len()];
        DVector::from_iterator(
            self.out_dim(f),
            self.eval(f, &jet::trajectory(q, &z, &z))
                .iter()
                .map(|x| x.value()),
        )
    }

    fn out_dim(&self, f: &TaskFn) -> usize {
        match f {
            TaskFn::Point { comps, .. } => comps.len(),
            TaskFn::Angle { .. } | TaskFn::Distance { .. } => 1,
            TaskFn::Pose => 3,
            TaskFn::Linear(c) => c.nrows(),
            TaskFn::Given(j, _) => j.nrows(),
            TaskFn::Implicit(u) => u.term.fun.rows,
        }
    }

    /// The k-th time derivative of r along q + u t + ½ w t².
    pub fn derivative(
        &self,
        f: &TaskFn,
        q: &[f64],
        u: &[f64],
        w: &[f64],
        k: usize,
    ) -> DVector<f64> {
        if let TaskFn::Implicit(user) = f {
            return local(user).along(u, w, k);
        }
        DVector::from_iterator(
            self.out_dim(f),
            self.eval(f, &jet::trajectory(q, u, w))
                .iter()
                .map(|x| x.derivative(k)),
        )
    }

    /// J(q) = ∂r/∂q, column i = ṙ along q + e_i t.
    pub fn jacobian(&self, f: &TaskFn, q: &[f64]) -> DMatrix<f64> {
        if let TaskFn::Given(j, _) = f {
            return j.clone();
        }
        let n = q.len();
        let z = vec![0.0; n];
        let mut j = DMatrix::zeros(self.out_dim(f), n);
        for i in 0..n {
            let mut e = z.clone();
            e[i] = 1.0;
            j.set_column(i, &self.derivative(f, q, &e, &z, 1));
        }
        j
    }

    /// J̇(q, u) v by polarization of h(u) = J̇(q,u)u (the Hessian of r is symmetric):
    /// `B(u, v) = [h(u + v) − h(u − v)] / 4`.
    pub fn jdot_times(&self, f: &TaskFn, q: &[f64], u: &[f64], v: &[f64]) -> DVector<f64> {
        let z = vec![0.0; q.len()];
        let plus: Vec<f64> = u.iter().zip(v).map(|(a, b)| a + b).collect();
        let minus: Vec<f64> = u.iter().zip(v).map(|(a, b)| a - b).collect();
        (self.derivative(f, q, &plus, &z, 2) - self.derivative(f, q, &minus, &z, 2)) / 4.0
    }
}

/// The model of a user-written task at the state (set by [`build`] before any use).
fn local(u: &Implicit) -> &Taylor2 {
    u.local
        .as_ref()
        .expect("evaluated at the state by tasks::build")
}

/// A user-written task evaluated at q (its Taylor model); the other kinds unchanged.
fn at_state(f: TaskFn, q: &[f64]) -> anyhow::Result<TaskFn> {
    match f {
        TaskFn::Implicit(mut u) => {
            u.local = Some(u.term.at(q)?);
            Ok(TaskFn::Implicit(u))
        }
        other => Ok(other),
    }
}

/// Absolute angle of a planar body, unwrapped: Σ_{j ≤ body} (offset_j + q_j [revolute]).
fn planar_angle(model: &RobotModel, q: &[Jet], body: usize) -> Jet {
    let mut a = Jet::default();
    for (i, joint) in model.joints.iter().enumerate().take(body + 1) {
        a = a + Jet::constant(joint.pre.r[(1, 0)].atan2(joint.pre.r[(0, 0)]));
        if joint.kind == JointKind::Revolute {
            a = a + joint.axis.z * q[i];
        }
    }
    a
}

/// A task evaluated at the current state.
#[derive(Debug, Clone)]
pub struct Task {
    /// How the report names it, e.g. `position of link 2`.
    pub label: String,
    /// Coordinate names, e.g. `x`, `y`.
    pub rows: Vec<String>,
    /// r(q), when the task is a function of q.
    pub value: Option<DVector<f64>>,
    pub j: DMatrix<f64>,
    /// J̇q̇ (acceleration and jerk levels).
    pub jdot_qdot: Option<DVector<f64>>,
    /// J̇ and J̈q̇ (jerk level).
    pub jdot: Option<DMatrix<f64>>,
    pub jddot_qdot: Option<DVector<f64>>,
    /// The drift at the level: 0, J̇q̇ or 2J̇q̈ + J̈q̇.
    pub drift: DVector<f64>,
    /// The desired derivative at the level (ṙ_d, r̈_d or r⃛_d).
    pub desired: DVector<f64>,
    /// The task error e = r_d − r, when given or computable.
    pub error: Option<DVector<f64>>,
    /// ė = ṙ_d − J q̇ (acceleration and jerk levels, with `velocity` or `kd`).
    pub edot: Option<DVector<f64>>,
    /// ë = r̈_d − (J q̈ + J̇q̇) (jerk level, with `acceleration` or `ka`).
    pub eddot: Option<DVector<f64>>,
    /// J x = b: the desired derivative plus feedback, minus the drift.
    pub b: DVector<f64>,
    /// The function, for gradients that need it.
    pub f: TaskFn,
}

/// The drift terms at the level.
struct Drift {
    drift: DVector<f64>,
    jdot_qdot: Option<DVector<f64>>,
    jdot: Option<DMatrix<f64>>,
    jddot_qdot: Option<DVector<f64>>,
}

/// Task `k` of the file evaluated at the state (q, q̇, q̈): r, J, the drift terms, the
/// errors and the right-hand side b = desired + feedback − drift of J x = b.
pub fn build(
    kin: &Kin,
    inp: TaskInput,
    level: Level,
    (q, qd, qdd): (&[f64], &[f64], &[f64]),
) -> anyhow::Result<Task> {
    let f = at_state(inp.f, q)?;
    let m = inp.rows.len();
    let j = kin.jacobian(&f, q);
    let value = match f {
        TaskFn::Given(..) => None,
        _ => Some(kin.value(&f, q)),
    };
    defined(kin, &f, q)?;
    let d = drift(kin, &f, level, m, q, qd, qdd);
    let error = match (inp.target, &value) {
        (TaskTarget::Error(e), _) => Some(e),
        (TaskTarget::Value(rd), Some(r)) => Some(rd - r),
        _ => None,
    };
    let zero = || DVector::zeros(m);
    let qd_v = DVector::from_column_slice(qd);
    let edot = (level != Level::Velocity && (inp.velocity.is_some() || inp.kd.is_some()))
        .then(|| inp.velocity.clone().unwrap_or_else(zero) - &j * &qd_v);
    let eddot =
        (level == Level::Jerk && (inp.acceleration.is_some() || inp.ka.is_some())).then(|| {
            let rdd =
                &j * DVector::from_column_slice(qdd) + d.jdot_qdot.clone().unwrap_or_else(zero);
            inp.acceleration.clone().unwrap_or_else(zero) - rdd
        });
    let mut b = &inp.desired - &d.drift;
    if let (Some(kp), Some(e)) = (&inp.kp, &error) {
        b += kp * e;
    }
    if let (Some(kd), Some(e)) = (&inp.kd, &edot) {
        b += kd * e;
    }
    if let (Some(ka), Some(e)) = (&inp.ka, &eddot) {
        b += ka * e;
    }
    Ok(Task {
        label: inp.label,
        rows: inp.rows,
        value,
        j,
        jdot_qdot: d.jdot_qdot,
        jdot: d.jdot,
        jddot_qdot: d.jddot_qdot,
        drift: d.drift,
        desired: inp.desired,
        error,
        edot,
        eddot,
        b,
        f,
    })
}

/// Whether ρ = ‖p − c‖ is at its centre up to rounding (relative to the sizes involved),
/// where it is not differentiable.
pub fn at_centre(rho: f64, scale: f64) -> bool {
    rho <= 1e-9 * scale || rho == 0.0
}

/// The size of the chain up to a point of `body` [m]: Σ ‖link offsets‖ + |q| of the
/// prismatic joints + ‖offset‖, the scale rounding in the point's position is relative to.
pub fn chain_size(model: &RobotModel, q: &[f64], body: usize, offset: &[f64; 3]) -> f64 {
    let links: f64 = model
        .joints
        .iter()
        .zip(q)
        .take(body + 1)
        .map(|(j, qi)| {
            let slide = if j.kind == JointKind::Prismatic {
                qi.abs()
            } else {
                0.0
            };
            j.pre.p.norm() + j.post.p.norm() + slide
        })
        .sum();
    links + offset.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// A task must be differentiable at q: a distance task is not at its centre (ρ = 0).
fn defined(kin: &Kin, f: &TaskFn, q: &[f64]) -> anyhow::Result<()> {
    let TaskFn::Distance {
        body,
        offset,
        center,
    } = f
    else {
        return Ok(());
    };
    let Some(model) = kin.model else {
        return Ok(());
    };
    let z = vec![0.0; q.len()];
    let qm = kin.model_q(&jet::trajectory(q, &z, &z));
    let p: Vec<f64> = jet::point(model, &qm, *body, offset)
        .iter()
        .map(|x| x.value())
        .collect();
    let d = (0..3)
        .map(|i| (p[i] - center[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    let size = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let scale = size(&p) + size(center) + chain_size(model, &qm_values(&qm), *body, offset);
    if !at_centre(d, scale) {
        return Ok(());
    }
    Err(crate::error::unsolvable(
        format!(
            "the point of the distance task is at its centre (ρ = 0 up to rounding: ‖p − c‖ = \
             {d:.3e} m at q = {q:?}): ρ is not differentiable there, J = ∂ρ/∂q is undefined"
        ),
        Some("choose a configuration away from the centre, or use a position task".into()),
    ))
}

fn qm_values(q: &[Jet]) -> Vec<f64> {
    q.iter().map(|x| x.value()).collect()
}

/// J̇q̇ at the acceleration level; 2J̇q̈ + J̈q̇ (with J̇ and J̈q̇) at the jerk level; the
/// given drift of a `jacobian` task.
fn drift(
    kin: &Kin,
    f: &TaskFn,
    level: Level,
    m: usize,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> Drift {
    let zero = vec![0.0; q.len()];
    let given = match f {
        TaskFn::Given(_, d) => Some(d.clone()),
        _ => None,
    };
    let mut out = Drift {
        drift: DVector::zeros(m),
        jdot_qdot: None,
        jdot: None,
        jddot_qdot: None,
    };
    match (level, given) {
        (Level::Velocity, _) => {}
        (Level::Acceleration, g) => {
            let h = g.unwrap_or_else(|| kin.derivative(f, q, qd, &zero, 2));
            out.jdot_qdot = Some(h.clone());
            out.drift = h;
        }
        (Level::Jerk, Some(d)) => out.drift = d,
        (Level::Jerk, None) => {
            let total = kin.derivative(f, q, qd, qdd, 3);
            let mut jd = DMatrix::zeros(m, q.len());
            for i in 0..q.len() {
                let mut e = zero.clone();
                e[i] = 1.0;
                jd.set_column(i, &kin.jdot_times(f, q, qd, &e));
            }
            let qdd_v = DVector::from_column_slice(qdd);
            out.jddot_qdot = Some(&total - 2.0 * (&jd * &qdd_v));
            out.jdot_qdot = Some(kin.derivative(f, q, qd, &zero, 2));
            out.jdot = Some(jd);
            out.drift = total;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algorithms::kinematics;
    use crate::model::build::{dh, DhConvention, DhLink};
    use nalgebra::{Matrix3, Vector3};

    fn robot() -> RobotModel {
        let link = |kind, a: f64, alpha: f64, d: f64| DhLink {
            kind,
            a,
            alpha,
            d,
            theta: 0.0,
            mass: 1.0,
            com: Vector3::zeros(),
            inertia: Matrix3::identity(),
        };
        dh(
            &[
                link(JointKind::Revolute, 0.3, std::f64::consts::FRAC_PI_2, 0.4),
                link(JointKind::Revolute, 0.7, 0.0, 0.0),
                link(JointKind::Prismatic, 0.0, -std::f64::consts::FRAC_PI_2, 0.2),
                link(JointKind::Revolute, 0.5, 0.3, 0.1),
            ],
            DhConvention::Standard,
            Vector3::new(0.0, 0.0, -9.81),
            Vector3::new(0.1, 0.05, 0.2),
        )
    }

    /// The jets agree with the geometric Jacobian and the Newton–Euler-style J̇q̇ of
    /// `kinematics` (two independent computations), to 1e−12.
    #[test]
    fn jets_match_the_geometric_jacobian_and_jdot_qdot() {
        let m = robot();
        let kin = Kin {
            model: Some(&m),
            absolute: false,
            n: 4,
        };
        let last = m.dof() - 1;
        let f = TaskFn::Point {
            body: last,
            offset: [m.tool.p.x, m.tool.p.y, m.tool.p.z],
            comps: vec![0, 1, 2],
        };
        let q = [0.3, -0.7, 0.25, 1.1];
        let qd = [0.4, -1.2, 0.3, 0.9];
        let qv = DVector::from_column_slice(&q);
        let jg = kinematics::jacobian(&m, &qv);
        let j = kin.jacobian(&f, &q);
        for r in 0..3 {
            for c in 0..4 {
                assert!((j[(r, c)] - jg.linear[(r, c)]).abs() < 1e-12);
            }
        }
        let (a, _) = kinematics::jdot_qdot(&m, &qv, &DVector::from_column_slice(&qd));
        let h = kin.derivative(&f, &q, &qd, &[0.0; 4], 2);
        for r in 0..3 {
            assert!((h[r] - a[r]).abs() < 1e-12);
        }
        // The jerk drift against a central difference of p̈ = J q̈ + J̇q̇ along the motion.
        let qdd = [0.5, 0.2, -0.4, 0.7];
        let drift = kin.derivative(&f, &q, &qd, &qdd, 3);
        let dt = 1e-4;
        let pdd = |t: f64| {
            let qt: Vec<f64> = (0..4)
                .map(|i| q[i] + qd[i] * t + 0.5 * qdd[i] * t * t)
                .collect();
            let vt: Vec<f64> = (0..4).map(|i| qd[i] + qdd[i] * t).collect();
            kin.derivative(&f, &qt, &vt, &qdd, 2)
        };
        let fd = (pdd(dt) - pdd(-dt)) / (2.0 * dt);
        assert!((&fd - &drift).norm() < 1e-6, "{fd} vs {drift}");
    }
}
