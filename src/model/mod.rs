//! The robot as an immutable value: a serial chain of joints, each with a constant
//! placement from its parent body, a motion (rotation about or translation along a unit
//! axis), and the rigid body it carries.
//!
//! Planar chains and DH tables (standard and modified) both compile to this one
//! [`RobotModel`]; every kinematic and dynamic algorithm is a free function over
//! `&RobotModel` (see `kinematics` and `dynamics`).
//!
//! Frames: body frame i is placed by
//! `X_i = X_{i-1} · pre_i · motion_i(q_i) · post_i`, with `X_0` the base frame, and the
//! end effector at `X_n · tool`. The joint axis of joint i is `axis_i` expressed in the
//! frame `X_{i-1} · pre_i`.
//!
//! [`chain`] places and walks the joints once for numbers and exact expressions;
//! [`exact`] is the same chain with exact entries.

use nalgebra::{Matrix3, Vector3};

pub mod build;
pub mod chain;
pub mod exact;

use chain::{ChainFrame, JointVariable};

/// A rigid transform: rotation `r` and translation `p` (a point x maps to `r x + p`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub r: Matrix3<f64>,
    pub p: Vector3<f64>,
}

impl Frame {
    pub fn identity() -> Self {
        Frame {
            r: Matrix3::identity(),
            p: Vector3::zeros(),
        }
    }

    /// Pure translation.
    pub fn translation(p: Vector3<f64>) -> Self {
        Frame {
            r: Matrix3::identity(),
            p,
        }
    }

    /// Rotation by `angle` [rad] about the unit `axis` (Rodrigues' formula).
    pub fn rotation(axis: &Vector3<f64>, angle: f64) -> Self {
        Frame {
            r: rotation_matrix(axis, angle),
            p: Vector3::zeros(),
        }
    }

    /// Composition `self · other` (apply `other` first, in the frame of `self`).
    pub fn compose(&self, other: &Frame) -> Frame {
        Frame {
            r: self.r * other.r,
            p: self.r * other.p + self.p,
        }
    }

    /// Maps a point of this frame into the parent frame.
    pub fn apply(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.r * x + self.p
    }
}

/// `R = I + sin θ [a]× + (1 − cos θ) [a]×²` for a unit axis a.
pub fn rotation_matrix(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (c, s) = <Frame as ChainFrame>::cos_sin(&angle);
    <Frame as ChainFrame>::rotation(axis, c, s).r
}

/// The skew-symmetric matrix `[v]×` with `[v]× w = v × w`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Revolute (angle `q` [rad] about the axis) or prismatic (displacement `q` [m] along it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Prismatic,
}

impl JointKind {
    /// The course's letter: `R` or `P`.
    pub fn letter(self) -> char {
        match self {
            JointKind::Revolute => 'R',
            JointKind::Prismatic => 'P',
        }
    }
}

/// One joint of the chain and its placement.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub kind: JointKind,
    /// Constant transform from the parent body frame to the joint frame.
    pub pre: Frame,
    /// Unit axis of the motion, in the joint frame.
    pub axis: Vector3<f64>,
    /// Constant transform from the moved joint frame to the body frame.
    pub post: Frame,
}

impl Joint {
    /// The joint's motion transform for the joint variable `q` ([`chain::motion`]).
    pub fn motion(&self, q: f64) -> Frame {
        let value = match self.kind {
            JointKind::Revolute => {
                let (cos, sin) = <Frame as ChainFrame>::cos_sin(&q);
                JointVariable::Turn { cos, sin }
            }
            JointKind::Prismatic => JointVariable::Slide(q),
        };
        chain::motion(&self.axis, value)
    }

    /// [`Joint::motion`] of a revolute joint from the (sin q, cos q) of its angle q (the
    /// pair `q.sin_cos()`, which `motion` computes itself): the same frame.
    pub fn turn(&self, (sin, cos): (f64, f64)) -> Frame {
        chain::motion(&self.axis, JointVariable::Turn { cos, sin })
    }

    /// `pre · motion(q) · post`: the body frame in the parent body frame.
    pub fn transform(&self, q: f64) -> Frame {
        self.pre.compose(&self.motion(q)).compose(&self.post)
    }
}

/// The rigid body carried by a joint, in its body frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Mass [kg].
    pub mass: f64,
    /// Centre of mass in the body frame [m].
    pub com: Vector3<f64>,
    /// Inertia about the centre of mass, body-frame axes [kg·m²].
    pub inertia: Matrix3<f64>,
}

/// How the model was described, for solvers that need planar task coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChainKind {
    /// Motion in the base x–y plane; joint axes along z (R) or in the plane (P).
    Planar,
    /// Spatial chain from a DH table.
    Spatial,
}

/// The whole robot: joints and bodies in chain order, gravity, tool frame.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    pub joints: Vec<Joint>,
    pub bodies: Vec<Body>,
    /// Gravitational acceleration in the base frame [m/s²] (e.g. (0, −9.81, 0)).
    pub gravity: Vector3<f64>,
    /// End-effector frame in the last body frame.
    pub tool: Frame,
    pub chain: ChainKind,
}

impl RobotModel {
    /// Number of joints n.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The joint letters, e.g. `"RRPR"`.
    pub fn signature(&self) -> String {
        self.joints.iter().map(|j| j.kind.letter()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_about_z_by_quarter_turn() {
        let r = rotation_matrix(&Vector3::z(), std::f64::consts::FRAC_PI_2);
        let x = r * Vector3::x();
        assert!((x - Vector3::y()).norm() < 1e-15);
    }

    #[test]
    fn compose_applies_right_first() {
        let a = Frame::translation(Vector3::new(1.0, 0.0, 0.0));
        let b = Frame::rotation(&Vector3::z(), std::f64::consts::FRAC_PI_2);
        let ab = a.compose(&b);
        let y = ab.apply(&Vector3::x());
        assert!((y - Vector3::new(1.0, 1.0, 0.0)).norm() < 1e-15);
    }
}
