//! Compiling robot descriptions (planar chains, DH tables) into a [`RobotModel`].
//!
//! The descriptions here are plain numbers, already validated by the problem layer; the
//! joints are placed by [`super::chain`], as the exact chain's are.

pub use super::chain::DhConvention;

use super::chain::{self, Placement};
use super::{Body, ChainKind, Frame, Joint, JointKind, RobotModel};
use nalgebra::{Matrix3, Vector2, Vector3};

/// One link of a planar chain.
///
/// Joint i sits at the end of link i−1 (at distance `length` of link i−1 along its x
/// axis). A revolute joint turns body i by `q_i + angle` about z; a prismatic joint
/// first turns the sliding direction by `angle` and then displaces body i by `q_i` along
/// it. Body frame i has its x axis along link i.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanarLink {
    pub kind: JointKind,
    /// Link length [m]: distance from joint i to joint i+1 along the body x axis.
    pub length: f64,
    /// Constant angle offset [rad].
    pub angle: f64,
    pub mass: f64,
    /// Centre of mass in the body frame [m]: (along the link, across it).
    pub com: Vector2<f64>,
    /// Barycentric inertia about the z axis [kg·m²].
    pub inertia: f64,
}

/// One row of a DH table. For a revolute joint θ_i = q_i + `theta`; for a prismatic one
/// d_i = q_i + `d`. In the modified convention `a`, `alpha` hold a_{i−1}, α_{i−1}.
#[derive(Debug, Clone, PartialEq)]
pub struct DhLink {
    pub kind: JointKind,
    pub a: f64,
    pub alpha: f64,
    pub d: f64,
    pub theta: f64,
    pub mass: f64,
    /// Centre of mass in frame i [m].
    pub com: Vector3<f64>,
    /// Inertia about the centre of mass, axes of frame i [kg·m²].
    pub inertia: Matrix3<f64>,
}

/// Two rigid bodies joined in one frame (a link and its payload): the total mass, the
/// joint COM c = (m_a c_a + m_b c_b)/(m_a + m_b) and the barycentric inertia about it,
/// I = Σ I_k + m_k (|d_k|² 1 − d_k d_kᵀ) with d_k = c_k − c (Steiner). Massless: the
/// first body's COM and the sum of the inertias.
pub fn lump(a: &Body, b: &Body) -> Body {
    let mass = a.mass + b.mass;
    if mass <= 0.0 {
        return Body {
            mass,
            com: a.com,
            inertia: a.inertia + b.inertia,
        };
    }
    let com = (a.com * a.mass + b.com * b.mass) / mass;
    let steiner = |body: &Body| {
        let d = body.com - com;
        (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * body.mass
    };
    Body {
        mass,
        com,
        inertia: a.inertia + b.inertia + steiner(a) + steiner(b),
    }
}

/// The numeric joint of a placement.
fn joint(kind: JointKind, p: Placement<Frame>) -> Joint {
    Joint {
        kind,
        pre: p.pre,
        axis: p.axis,
        post: p.post,
    }
}

/// Builds a planar chain; `gravity` is the 2-vector in the base x–y plane [m/s²].
pub fn planar(links: &[PlanarLink], gravity: Vector2<f64>) -> RobotModel {
    let mut joints = Vec::with_capacity(links.len());
    let mut bodies = Vec::with_capacity(links.len());
    let mut prev_length = 0.0;
    for link in links {
        let Ok(p) = chain::planar_placement::<Frame>(link.kind, prev_length, &link.angle, &());
        joints.push(joint(link.kind, p));
        bodies.push(Body {
            mass: link.mass,
            com: Vector3::new(link.com.x, link.com.y, 0.0),
            inertia: Matrix3::from_diagonal(&Vector3::new(0.0, 0.0, link.inertia)),
        });
        prev_length = link.length;
    }
    RobotModel {
        joints,
        bodies,
        gravity: Vector3::new(gravity.x, gravity.y, 0.0),
        tool: Frame::translation(Vector3::new(prev_length, 0.0, 0.0)),
        chain: ChainKind::Planar,
    }
}

/// Builds a spatial chain from a DH table; `tool` is the end-effector point in the last
/// frame [m], `gravity` the 3-vector in the base frame [m/s²].
pub fn dh(
    links: &[DhLink],
    convention: DhConvention,
    gravity: Vector3<f64>,
    tool: Vector3<f64>,
) -> RobotModel {
    let mut joints = Vec::with_capacity(links.len());
    let mut bodies = Vec::with_capacity(links.len());
    for l in links {
        let Ok(p) =
            chain::dh_placement::<Frame>(convention, l.kind, (l.a, &l.alpha), (l.d, &l.theta), &());
        joints.push(joint(l.kind, p));
        bodies.push(Body {
            mass: l.mass,
            com: l.com,
            inertia: l.inertia,
        });
    }
    RobotModel {
        joints,
        bodies,
        gravity,
        tool: Frame::translation(tool),
        chain: ChainKind::Spatial,
    }
}
