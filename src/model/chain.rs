//! The kinematic chain, written once over the frame algebra of its scalar: numbers
//! ([`Frame`], f64) and exact expressions ([`SymFrame`], [`Expr`] with exact constant
//! angles). The numeric model ([`crate::model::build`]), the exact chain
//! ([`crate::model::exact`]), the numeric forward kinematics and the exact Lagrangian's
//! kinematics all place and walk their joints with the functions here:
//!
//! - placement: planar joint i sits at `length_{i−1}` along the previous body's x axis,
//!   turned by `angle` (`pre = Tx(l_{i−1}) Rz(angle)`), revolute about z, prismatic
//!   along the turned x axis; a DH row is `A_i = Rz(θ) Tz(d) Tx(a) Rx(α)` (standard) or
//!   `Rx(α) Tx(a) Rz(θ) Tz(d)` (modified), split around the joint's motion along z;
//! - motion: `R = I + sin q [a]× + (1 − cos q) [a]×²` (Rodrigues) about the unit axis a,
//!   or the translation `a d`;
//! - the walk: `J_i = X_{i−1} · pre_i` (where joint i's axis and origin are read), then
//!   `X_i = J_i · motion_i · post_i`.
//!
//! For f64 every function performs the very operations, in the same order, as the
//! numeric code did before it was shared (bit-identical results); for expressions the
//! canonical form makes any order give the same result.

use super::{Frame, JointKind};
use nalgebra::{Matrix3, Vector3};
use std::convert::Infallible;

/// The algebra of rigid transforms over one scalar: what the chain is built and walked
/// with.
pub trait ChainFrame: Clone + Sized {
    /// f64 or the exact core's `Expr`.
    type Scalar: Clone;
    /// A 3-vector of scalars.
    type Vector: Clone;
    /// A constant angle: radians (f64) or an exact `symbolic::Angle`.
    type Angle;
    /// What a product is charged to: nothing (f64) or the exact core's `Budget`.
    type Work;
    /// Why a product can fail: never (f64) or the budget ran out.
    type Error;

    fn identity() -> Self;
    fn zero() -> Self::Scalar;
    fn one() -> Self::Scalar;
    fn vector(x: Self::Scalar, y: Self::Scalar, z: Self::Scalar) -> Self::Vector;
    /// Pure translation by `p`.
    fn translation(p: Self::Vector) -> Self;
    /// `a d` for the unit axis `a` and the displacement `d`.
    fn scaled(axis: &Self::Vector, d: &Self::Scalar) -> Self::Vector;
    /// Rotation about the unit `axis` with cosine `c` and sine `s` (Rodrigues).
    fn rotation(axis: &Self::Vector, c: Self::Scalar, s: Self::Scalar) -> Self;
    /// `(cos a, sin a)` of a constant angle.
    fn cos_sin(a: &Self::Angle) -> (Self::Scalar, Self::Scalar);
    /// `self · o` (apply `o` first).
    fn compose(&self, o: &Self, work: &Self::Work) -> Result<Self, Self::Error>;
}

impl ChainFrame for Frame {
    type Scalar = f64;
    type Vector = Vector3<f64>;
    type Angle = f64;
    type Work = ();
    type Error = Infallible;

    fn identity() -> Self {
        Frame::identity()
    }
    fn zero() -> f64 {
        0.0
    }
    fn one() -> f64 {
        1.0
    }
    fn vector(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }
    fn translation(p: Vector3<f64>) -> Self {
        Frame::translation(p)
    }
    fn scaled(axis: &Vector3<f64>, d: &f64) -> Vector3<f64> {
        axis * *d
    }
    fn rotation(axis: &Vector3<f64>, c: f64, s: f64) -> Self {
        let k = super::skew(axis);
        Frame {
            r: Matrix3::identity() + k * s + k * k * (1.0 - c),
            p: Vector3::zeros(),
        }
    }
    fn cos_sin(a: &f64) -> (f64, f64) {
        let (s, c) = a.sin_cos();
        (c, s)
    }
    fn compose(&self, o: &Self, _: &()) -> Result<Self, Infallible> {
        Ok(Frame::compose(self, o))
    }
}

/// DH convention of a table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DhConvention {
    /// `A_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)`; joint i about/along z_{i−1}.
    Standard,
    /// `A_i = Rx(α_{i−1}) Tx(a_{i−1}) Rz(θ_i) Tz(d_i)`; joint i about/along z_i.
    Modified,
}

/// Where a joint sits and how it moves: body frame `X_i = X_{i−1} · pre · motion · post`,
/// the motion along or about the unit `axis` of the joint frame.
#[derive(Clone, Debug)]
pub struct Placement<F: ChainFrame> {
    pub pre: F,
    pub axis: F::Vector,
    pub post: F,
}

fn unit_x<F: ChainFrame>() -> F::Vector {
    F::vector(F::one(), F::zero(), F::zero())
}

fn unit_z<F: ChainFrame>() -> F::Vector {
    F::vector(F::zero(), F::zero(), F::one())
}

/// `Rz(a)`.
fn rz<F: ChainFrame>(a: &F::Angle) -> F {
    let (c, s) = F::cos_sin(a);
    F::rotation(&unit_z::<F>(), c, s)
}

/// `Rx(a)`.
fn rx<F: ChainFrame>(a: &F::Angle) -> F {
    let (c, s) = F::cos_sin(a);
    F::rotation(&unit_x::<F>(), c, s)
}

/// `Tx(a)`.
fn tx<F: ChainFrame>(a: F::Scalar) -> F {
    F::translation(F::vector(a, F::zero(), F::zero()))
}

/// `Tz(d)`.
fn tz<F: ChainFrame>(d: F::Scalar) -> F {
    F::translation(F::vector(F::zero(), F::zero(), d))
}

/// A planar joint at distance `prev_length` (the previous link's length) along the
/// previous body's x axis, turned by `angle`: `pre = Tx(l_{i−1}) Rz(angle)`; revolute
/// about z, prismatic along the turned x axis; `post` the identity.
pub fn planar_placement<F: ChainFrame>(
    kind: JointKind,
    prev_length: F::Scalar,
    angle: &F::Angle,
    work: &F::Work,
) -> Result<Placement<F>, F::Error> {
    let pre = tx::<F>(prev_length).compose(&rz::<F>(angle), work)?;
    let axis = match kind {
        JointKind::Revolute => unit_z::<F>(),
        JointKind::Prismatic => unit_x::<F>(),
    };
    Ok(Placement {
        pre,
        axis,
        post: F::identity(),
    })
}

/// One DH row split around the joint's motion along z (θ_i = q_i + `theta` for a
/// revolute joint, d_i = q_i + `d` for a prismatic one): standard
/// `A_i = Rz(θ) Tz(d) Tx(a) Rx(α)`, modified `A_i = Rx(α) Tx(a) Rz(θ) Tz(d)`.
pub fn dh_placement<F: ChainFrame>(
    convention: DhConvention,
    kind: JointKind,
    (a, alpha): (F::Scalar, &F::Angle),
    (d, theta): (F::Scalar, &F::Angle),
    w: &F::Work,
) -> Result<Placement<F>, F::Error> {
    let (rz, rx, tz, tx) = (rz::<F>(theta), rx::<F>(alpha), tz::<F>(d), tx::<F>(a));
    let (pre, post) = match (convention, kind) {
        (DhConvention::Standard, JointKind::Revolute) => (rz, tz.compose(&tx, w)?.compose(&rx, w)?),
        (DhConvention::Standard, JointKind::Prismatic) => {
            (rz.compose(&tz, w)?, tx.compose(&rx, w)?)
        }
        (DhConvention::Modified, JointKind::Revolute) => (rx.compose(&tx, w)?.compose(&rz, w)?, tz),
        (DhConvention::Modified, JointKind::Prismatic) => (
            rx.compose(&tx, w)?.compose(&rz, w)?.compose(&tz, w)?,
            F::identity(),
        ),
    };
    Ok(Placement {
        pre,
        axis: unit_z::<F>(),
        post,
    })
}

/// The joint variable of one evaluation: the cosine and sine of a revolute joint's
/// rotation, or a prismatic joint's displacement.
pub enum JointVariable<S> {
    Turn { cos: S, sin: S },
    Slide(S),
}

/// The joint's motion transform: the rotation about `axis`, or the translation along it.
pub fn motion<F: ChainFrame>(axis: &F::Vector, value: JointVariable<F::Scalar>) -> F {
    match value {
        JointVariable::Turn { cos, sin } => F::rotation(axis, cos, sin),
        JointVariable::Slide(d) => F::translation(F::scaled(axis, &d)),
    }
}

/// One step of the walk along the chain from `X_{i−1}` (`x`): `J_i = X_{i−1} · pre`, the
/// frame where joint i's axis and origin are read, and `X_i = J_i · motion · post`.
pub fn step<F: ChainFrame>(
    x: &F,
    pre: &F,
    motion: &F,
    post: &F,
    work: &F::Work,
) -> Result<(F, F), F::Error> {
    let j = x.compose(pre, work)?;
    let next = j.compose(motion, work)?.compose(post, work)?;
    Ok((j, next))
}
