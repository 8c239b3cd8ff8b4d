//! Forward kinematics over jets ([`Jet`], truncated Taylor series in time), so that
//! every task function r(q) of the redundancy solver gives its value, Jacobian and drift
//! terms exactly, without a hand-written derivative per task.
//!
//! Evaluating r along `q(t) = q + u t + ½ w t²` gives `ṙ = J u`, `r̈ = J w + J̇(q,u) u`
//! and `r⃛ = 2 J̇ w + J̈ u` (with q⃛ = 0), the terms of p⃛ = J q⃛ + 2J̇q̈ + J̈q̇.

use crate::model::{Frame, JointKind, RobotModel};
use crate::numerics::jet::Jet;

/// A 3-vector of jets.
pub type JVec = [Jet; 3];

/// A rigid transform with jet entries: `x ↦ r x + p`.
#[derive(Debug, Clone, Copy)]
struct JFrame {
    r: [[Jet; 3]; 3],
    p: JVec,
}

impl JFrame {
    fn constant(f: &Frame) -> Self {
        JFrame {
            r: std::array::from_fn(|i| std::array::from_fn(|j| Jet::constant(f.r[(i, j)]))),
            p: std::array::from_fn(|i| Jet::constant(f.p[i])),
        }
    }

    #[allow(clippy::needless_range_loop)]
    fn compose(&self, o: &JFrame) -> JFrame {
        let mut r = [[Jet::default(); 3]; 3];
        let mut p = self.p;
        for i in 0..3 {
            for j in 0..3 {
                for k in 0..3 {
                    r[i][j] = r[i][j] + self.r[i][k] * o.r[k][j];
                }
                p[i] = p[i] + self.r[i][j] * o.p[j];
            }
        }
        JFrame { r, p }
    }

    fn apply(&self, x: &[f64; 3]) -> JVec {
        std::array::from_fn(|i| (0..3).fold(self.p[i], |acc, j| acc + x[j] * self.r[i][j]))
    }
}

/// The motion of a joint for a jet joint variable: rotation about the unit axis a,
/// `R = I + s [a]× + (1 − c) [a]×²` (revolute), or translation `a q` (prismatic).
fn motion(kind: JointKind, axis: &[f64; 3], q: Jet) -> JFrame {
    let mut f = JFrame::constant(&Frame::identity());
    match kind {
        JointKind::Revolute => {
            let (s, c) = q.sin_cos();
            let a = axis;
            let k = [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]];
            let one_c = Jet::constant(1.0) - c;
            for i in 0..3 {
                for j in 0..3 {
                    let k2: f64 = (0..3).map(|m| k[i][m] * k[m][j]).sum();
                    f.r[i][j] = f.r[i][j] + k[i][j] * s + k2 * one_c;
                }
            }
        }
        JointKind::Prismatic => {
            f.p = std::array::from_fn(|i| axis[i] * q);
        }
    }
    f
}

/// Base-frame position of the point `point` [m] given in the frame of body `body`
/// (0-based), along the joint trajectory given by the jets `q`.
pub fn point(model: &RobotModel, q: &[Jet], body: usize, point: &[f64; 3]) -> JVec {
    let mut x = JFrame::constant(&Frame::identity());
    for (i, joint) in model.joints.iter().enumerate().take(body + 1) {
        let axis = [joint.axis.x, joint.axis.y, joint.axis.z];
        x = x
            .compose(&JFrame::constant(&joint.pre))
            .compose(&motion(joint.kind, &axis, q[i]))
            .compose(&JFrame::constant(&joint.post));
    }
    x.apply(point)
}

/// The default point of link `body`: its tip (the next joint's origin, or the tool for
/// the last link), in the body frame [m].
pub fn link_tip(model: &RobotModel, body: usize) -> [f64; 3] {
    let p = match model.joints.get(body + 1) {
        Some(next) => next.pre.p,
        None => model.tool.p,
    };
    [p.x, p.y, p.z]
}

/// Jets of the joint trajectory `q + u t + ½ w t²`.
pub fn trajectory(q: &[f64], u: &[f64], w: &[f64]) -> Vec<Jet> {
    (0..q.len())
        .map(|i| Jet([q[i], u[i], 0.5 * w[i], 0.0]))
        .collect()
}
