//! The Newton–Euler pass of a planar chain: [`rnea_at`]'s operations with the terms that
//! are products with an exact zero left out, for a chain whose every constant and
//! transform lies in the x–y plane of its frames (joint axes along z for R, in the plane
//! for P; rotations about z; translations, centres of mass and gravity in the plane;
//! inertias without x–z or y–z products). There ω and ω̇ have only a z component, and
//! velocities, accelerations and forces only x and y: the pass keeps a scalar for each
//! angular quantity and two numbers for each linear one (a quarter of the arithmetic).
//!
//! Every kept operation is the general pass's, in its order (nalgebra's cross products
//! `a_y b_z − a_z b_y, …`, matrix–vector products column by column, dot products
//! `(a_x b_x + a_y b_y) + a_z b_z`). A left-out term is a product of finite numbers with
//! an exact zero (±0), and adding ±0 or multiplying by a zero changes a result only in
//! the sign of a zero (+, −, × only, no division) — provided the general pass's own
//! intermediate numbers are finite, for a zero times an overflowed ∞ is NaN there. So
//! the passes run only where every number they read (constants, transforms, q̇, q̈,
//! gravity) is at most [`MODERATE`] in size: then no sum of products along a chain of
//! any practical length comes near overflow. Where the numbers read are moderate
//! and the returned τ has no zero and no non-finite entry it is rnea_at's, bit for bit;
//! else the function returns false and the caller runs the general pass (the same rule
//! as the shortcuts [`super::inertial_at`] and [`super::gravity_at`]).

use super::{all_nonzero_finite, Link, Workspace};
use crate::model::{JointKind, RobotModel};
use nalgebra::{Matrix3, Vector3};

/// The largest magnitude of a number the planar passes read: products of up to five
/// such numbers summed over a chain stay far below f64's overflow (1.8e308), so every
/// intermediate number of the general passes is finite, as the module header needs.
/// Beyond it (a prismatic joint at q = 1e308, say) the general passes run.
const MODERATE: f64 = 1e40;

/// Whether |x| ≤ [`MODERATE`] (false for ∞ and NaN).
fn moderate(x: f64) -> bool {
    x.abs() <= MODERATE
}

/// Whether the model's constants lie in the plane (see the module header): revolute axes
/// `(0, 0, z)`, prismatic axes `(x, y, 0)`, joint origins, offsets and centres of mass
/// with z = 0, inertias with `I_xz = I_yz = 0`. The transforms are checked per q by
/// [`planar_pose`].
pub(super) fn planar_constants(model: &RobotModel, links: &[Link]) -> bool {
    let parts = model.joints.iter().zip(&model.bodies).zip(links);
    parts.into_iter().all(|((joint, body), link)| {
        let axis = match joint.kind {
            JointKind::Revolute => {
                link.z.x == 0.0 && link.z.y == 0.0 && link.r.z == 0.0 && joint.pre.p.z == 0.0
            }
            JointKind::Prismatic => link.z.z == 0.0,
        };
        let i = &body.inertia;
        let inertia = i[(0, 2)] == 0.0 && i[(1, 2)] == 0.0 && i[(2, 0)] == 0.0 && i[(2, 1)] == 0.0;
        let (mass, h, own) = &link.own;
        let read = [link.z, link.r, joint.pre.p, body.com, *h];
        let sizes = read
            .iter()
            .flat_map(|v| v.iter())
            .chain(i.iter())
            .chain(own.iter());
        let moderate = moderate(*mass) && moderate(body.mass) && sizes.copied().all(moderate);
        axis && inertia && body.com.z == 0.0 && moderate
    })
}

/// Whether a link's transform is a rotation about z (`R_xz = R_yz = R_zx = R_zy = 0`;
/// `R_zz` any) with a translation in the plane, every entry the planar passes read
/// moderate ([`MODERATE`]).
pub(super) fn planar_pose(link: &Link) -> bool {
    let (r, p) = (&link.rot, &link.pos);
    let pattern =
        r[(0, 2)] == 0.0 && r[(1, 2)] == 0.0 && r[(2, 0)] == 0.0 && r[(2, 1)] == 0.0 && p.z == 0.0;
    let read = [
        r[(0, 0)],
        r[(0, 1)],
        r[(1, 0)],
        r[(1, 1)],
        r[(2, 2)],
        p.x,
        p.y,
    ];
    pattern && read.into_iter().all(moderate)
}

/// The angular (z) and linear (x, y) state of the forward recursion at one body.
#[derive(Clone, Copy)]
struct Planar {
    /// ω_z, ω̇_z.
    w: f64,
    dw: f64,
    /// The acceleration of the body origin (x, y).
    a: [f64; 2],
}

impl Planar {
    /// `a + ω̇ × p + ω × (ω × p)` for p in the plane: the acceleration of the point p.
    fn point(&self, p: &Vector3<f64>) -> [f64; 2] {
        let (w, dw, a) = (self.w, self.dw, self.a);
        [
            (a[0] + -(dw * p.y)) + -(w * (w * p.x)),
            (a[1] + dw * p.x) + w * -(w * p.y),
        ]
    }
}

/// `Rᵀ v` for a rotation about z and v in the plane (the general product's column order).
fn rotate_back(r: &Matrix3<f64>, v: [f64; 2]) -> [f64; 2] {
    [
        r[(0, 0)] * v[0] + r[(1, 0)] * v[1],
        r[(0, 1)] * v[0] + r[(1, 1)] * v[1],
    ]
}

/// `R v` for a rotation about z and v in the plane.
fn rotate(r: &Matrix3<f64>, v: [f64; 2]) -> [f64; 2] {
    [
        r[(0, 0)] * v[0] + r[(0, 1)] * v[1],
        r[(1, 0)] * v[0] + r[(1, 1)] * v[1],
    ]
}

/// [`super::rnea_at`] of a planar chain in a planar pose with gravity in the plane (the
/// caller's checks): true and rnea_at's τ bit for bit, or false (τ unspecified).
pub(super) fn planar_rnea_at(
    model: &RobotModel,
    ws: &mut Workspace,
    qd: &[f64],
    qdd: &[f64],
    gravity: &Vector3<f64>,
    tau: &mut [f64],
) -> bool {
    let g = [gravity.x, gravity.y];
    if !qd.iter().chain(qdd).chain(&g).copied().all(moderate) {
        return false;
    }
    let mut s = Planar {
        w: 0.0,
        dw: 0.0,
        a: [-gravity.x, -gravity.y],
    };
    let parts = model
        .joints
        .iter()
        .zip(&model.bodies)
        .zip(qd.iter().zip(qdd));
    for (((joint, body), (&qd_i, &qdd_i)), link) in parts.zip(ws.links.iter_mut()) {
        let (r22, z) = (link.rot[(2, 2)], link.z);
        s = match joint.kind {
            JointKind::Revolute => {
                let a_o = s.point(&joint.pre.p);
                let w = r22 * s.w + z.z * qd_i;
                let dw = r22 * s.dw + z.z * qdd_i;
                let t = rotate_back(&link.rot, a_o);
                let r = link.r;
                let a = [
                    (t[0] + -(dw * r.y)) + -(w * (w * r.x)),
                    (t[1] + dw * r.x) + w * -(w * r.y),
                ];
                Planar { w, dw, a }
            }
            JointKind::Prismatic => {
                let a_p = s.point(&link.pos);
                let (w, dw) = (r22 * s.w, r22 * s.dw);
                let t = rotate_back(&link.rot, a_p);
                let cross = [-(w * (z.y * qd_i)) * 2.0, (w * (z.x * qd_i)) * 2.0];
                let a = [
                    (t[0] + cross[0]) + z.x * qdd_i,
                    (t[1] + cross[1]) + z.y * qdd_i,
                ];
                Planar { w, dw, a }
            }
        };
        let c = body.com;
        let a_c = s.point(&c);
        let f = [a_c[0] * body.mass, a_c[1] * body.mass];
        link.f = Vector3::new(f[0], f[1], 0.0);
        let n = body.inertia[(2, 2)] * s.dw + (c.x * f[1] - c.y * f[0]);
        link.n = Vector3::new(0.0, 0.0, n);
    }
    backward(model, ws, tau);
    all_nonzero_finite(tau)
}

/// The backward pass over the planar wrenches the forward pass left in `ws` (forces in
/// `f.x, f.y`, moments in `n.z`): [`super::backward`]'s operations without the zero terms.
fn backward(model: &RobotModel, ws: &Workspace, tau: &mut [f64]) {
    let n = model.dof();
    let (mut f, mut m) = ([0.0; 2], 0.0);
    for i in (0..n).rev() {
        let link = &ws.links[i];
        if i + 1 < n {
            let child = &ws.links[i + 1];
            let fc = rotate(&child.rot, f);
            let p = child.pos;
            m = (link.n.z + child.rot[(2, 2)] * m) + (p.x * fc[1] - p.y * fc[0]);
            f = [link.f.x + fc[0], link.f.y + fc[1]];
        } else {
            f = [link.f.x, link.f.y];
            m = link.n.z;
        }
        let z = link.z;
        tau[i] = match model.joints[i].kind {
            JointKind::Revolute => z.z * (m + (link.r.x * f[1] - link.r.y * f[0])),
            JointKind::Prismatic => z.x * f[0] + z.y * f[1],
        };
    }
}

/// [`super::mass_matrix_at`] of a planar chain in a planar pose (the caller's checks):
/// true and the general pass's M bit for bit, or false (M unspecified). The composite
/// bodies keep their mass, first moment (x, y) and the z–z inertia about their origin
/// (the x–z and y–z inertias and h_z are exact zeros there, and no entry of M reads the
/// others); the column wrenches keep (f_x, f_y, n_z). Every kept operation is the general
/// pass's in its order, so where every entry of M is finite and not zero it is the
/// general M's (the module header's rule).
pub(super) fn planar_mass_matrix_at(
    model: &RobotModel,
    ws: &mut Workspace,
    m: &mut nalgebra::DMatrix<f64>,
) -> bool {
    let n = model.dof();
    for link in ws.links.iter_mut() {
        (link.mass, link.h, link.inertia) = link.own;
    }
    for i in (1..n).rev() {
        let (parents, rest) = ws.links.split_at_mut(i);
        composite(&rest[0], &mut parents[i - 1]);
    }
    for i in 0..n {
        let (mut f, mut nz) = column_wrench(model.joints[i].kind, &ws.links[i]);
        m[(i, i)] = project_planar(model.joints[i].kind, &ws.links[i], nz, f);
        for j in (0..i).rev() {
            let child = &ws.links[j + 1];
            let fr = rotate(&child.rot, f);
            let p = child.pos;
            nz = child.rot[(2, 2)] * nz + (p.x * fr[1] - p.y * fr[0]);
            f = fr;
            let mij = project_planar(model.joints[j].kind, &ws.links[j], nz, f);
            m[(i, j)] = mij;
            m[(j, i)] = mij;
        }
    }
    m.iter().all(|x| x.is_finite() && *x != 0.0)
}

/// The child's composite body added to its parent's: mass, `h += R h_c + p m_c` in
/// (x, y), and the z–z entry of `R Ī_c Rᵀ + (2 p·R h_c + m_c |p|²) 1` (the outer
/// products' z–z entries are the zero p_z's).
fn composite(child: &Link, parent: &mut Link) {
    let (r, p, mc) = (&child.rot, child.pos, child.mass);
    let rh = rotate(r, [child.h.x, child.h.y]);
    parent.mass += mc;
    parent.h.x += rh[0] + p.x * mc;
    parent.h.y += rh[1] + p.y * mc;
    let r22 = r[(2, 2)];
    let rir = (r22 * child.inertia[(2, 2)]) * r22;
    let dot = p.x * rh[0] + p.y * rh[1];
    let norm = p.x * p.x + p.y * p.y;
    parent.inertia[(2, 2)] += rir + (2.0 * dot + mc * norm);
}

/// The wrench `F = I^c S` of a joint's unit motion on its composite body, as (f_x, f_y)
/// and n_z: revolute `S = (z, z × r)`, prismatic `S = (0, z)`.
fn column_wrench(kind: JointKind, link: &Link) -> ([f64; 2], f64) {
    let (z, h, mass) = (link.z, link.h, link.mass);
    match kind {
        JointKind::Revolute => {
            let r = link.r;
            let v = [-(z.z * r.y), z.z * r.x];
            let hw = [h.y * z.z, -(h.x * z.z)];
            let f = [v[0] * mass - hw[0], v[1] * mass - hw[1]];
            let nz = link.inertia[(2, 2)] * z.z + (h.x * v[1] - h.y * v[0]);
            (f, nz)
        }
        JointKind::Prismatic => {
            let f = [z.x * mass, z.y * mass];
            (f, h.x * z.y - h.y * z.x)
        }
    }
}

/// [`super::project`] of a planar wrench: revolute `z_z (n_z + r × f)`, prismatic
/// `z_x f_x + z_y f_y`.
fn project_planar(kind: JointKind, link: &Link, nz: f64, f: [f64; 2]) -> f64 {
    let z = link.z;
    match kind {
        JointKind::Revolute => z.z * (nz + (link.r.x * f[1] - link.r.y * f[0])),
        JointKind::Prismatic => z.x * f[0] + z.y * f[1],
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{random_robot, uniform};
    use super::super::{general_rnea_at, rnea_at, Workspace};
    use super::planar_rnea_at;
    use crate::model::RobotModel;
    use nalgebra::{Matrix3, Vector3};

    /// A state entry: zero one time in eight, else uniform in (−scale, scale).
    fn entry(next: &mut dyn FnMut() -> f64, scale: f64) -> f64 {
        if next() < 0.125 {
            0.0
        } else {
            scale * (2.0 * next() - 1.0)
        }
    }

    /// A random DH chain of 1–6 joints in the x–y plane (α = 0, d = 0, centres of mass
    /// with z = 0, gravity in the plane; R joints, and P joints, whose z axis takes the
    /// chain out of the plane): its body frames sit at the far end of each link, so the
    /// offsets r of the joint origins are not zero, unlike a planar chain's.
    fn planar_dh(next: &mut dyn FnMut() -> f64) -> RobotModel {
        use crate::model::build::{dh, DhConvention, DhLink};
        use crate::model::JointKind;
        let n = 1 + (next() * 6.0) as usize;
        let links: Vec<DhLink> = (0..n)
            .map(|_| DhLink {
                kind: match next() < 0.1 {
                    true => JointKind::Prismatic,
                    false => JointKind::Revolute,
                },
                a: entry(next, 1.5),
                alpha: 0.0,
                d: 0.0,
                theta: entry(next, 3.0),
                mass: entry(next, 5.0).abs(),
                com: Vector3::new(entry(next, 1.0), entry(next, 1.0), 0.0),
                inertia: Matrix3::from_diagonal(&Vector3::new(
                    next(),
                    next(),
                    entry(next, 1.0).abs(),
                )),
            })
            .collect();
        let conv = [DhConvention::Standard, DhConvention::Modified][n % 2];
        let g = Vector3::new(entry(next, 10.0), entry(next, 10.0), 0.0);
        dh(&links, conv, g, Vector3::zeros())
    }

    /// A planar DH chain (three times in ten) or a planar or spatial random robot, its
    /// body origins moved off the joint origins (offsets r ≠ 0, which no builder makes)
    /// three times in ten.
    fn mixed_robot(next: &mut dyn FnMut() -> f64) -> RobotModel {
        let mut model = match next() < 0.3 {
            true => planar_dh(next),
            false => random_robot(next),
        };
        if next() < 0.3 {
            for j in &mut model.joints {
                j.post.p = Vector3::new(entry(next, 1.0), entry(next, 1.0), 0.0);
            }
        }
        model
    }

    /// On 4 000 random robots and states (planar chains, DH chains in the plane and
    /// spatial ones, R and P, exact
    /// zeros in the data and the state, gravity or none): wherever the planar pass claims
    /// τ it is the general pass's bit for bit, and wherever it declines the general τ has
    /// a zero; rnea_at always gives the general pass's bits.
    #[test]
    fn the_planar_pass_gives_the_general_pass_bit_for_bit() {
        let mut next = uniform(0x2545_f491_4f6c_dd1d);
        let (mut hits, mut declined, mut spatial) = (0, 0, 0);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for _ in 0..4000 {
            let model = mixed_robot(&mut next);
            let n = model.dof();
            let mut ws = Workspace::new(&model);
            let q: Vec<f64> = (0..n).map(|_| 6.0 * next() - 3.0).collect();
            let qd: Vec<f64> = (0..n).map(|_| entry(&mut next, 3.0)).collect();
            let qdd: Vec<f64> = (0..n).map(|_| entry(&mut next, 5.0)).collect();
            let g = match next() < 0.25 {
                true => Vector3::zeros(),
                false => model.gravity,
            };
            ws.set_transforms(&model, &q);
            let (mut fast, mut general, mut public) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            general_rnea_at(&model, &mut ws, &qd, &qdd, &g, &mut general);
            rnea_at(&model, &mut ws, &qd, &qdd, &g, &mut public);
            assert_eq!(bits(&public), bits(&general));
            if !(ws.try_planar() && g.z == 0.0) {
                spatial += 1;
                continue;
            }
            if planar_rnea_at(&model, &mut ws, &qd, &qdd, &g, &mut fast) {
                assert_eq!(
                    bits(&fast),
                    bits(&general),
                    "{model:?} at {q:?}, {qd:?}, {qdd:?}"
                );
                hits += 1;
            } else {
                assert!(general.contains(&0.0), "declined {general:?}");
                declined += 1;
            }
        }
        // Not vacuous: most planar states take the pass, zeros decline it, and spatial
        // chains are never offered it.
        assert!(
            hits > 1000 && declined > 50 && spatial > 1000,
            "{hits} {declined} {spatial}"
        );
    }

    /// On 4 000 random robots (planar chains, DH chains in the plane, spatial ones, body
    /// origins off the joint axes among them) at random q with exact zeros: wherever the
    /// planar CRBA claims M it is the general pass's bit for bit, wherever it declines
    /// the general M has a zero, and mass_matrix_at always gives the general bits.
    #[test]
    fn the_planar_mass_matrix_is_the_general_one_bit_for_bit() {
        use super::super::{general_mass_matrix_at, mass_matrix_at};
        use super::planar_mass_matrix_at;
        use nalgebra::DMatrix;
        let mut next = uniform(0x9e37_79b9_7f4a_7c15);
        let (mut hits, mut declined, mut spatial) = (0, 0, 0);
        let bits = |m: &DMatrix<f64>| m.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for _ in 0..4000 {
            let model = mixed_robot(&mut next);
            let n = model.dof();
            let mut ws = Workspace::new(&model);
            let q: Vec<f64> = (0..n).map(|_| entry(&mut next, 3.0)).collect();
            ws.set_transforms(&model, &q);
            let (mut fast, mut general, mut public) = (
                DMatrix::zeros(n, n),
                DMatrix::zeros(n, n),
                DMatrix::zeros(n, n),
            );
            general_mass_matrix_at(&model, &mut ws, &mut general);
            mass_matrix_at(&model, &mut ws, &mut public);
            assert_eq!(bits(&public), bits(&general));
            if !ws.try_planar() {
                spatial += 1;
                continue;
            }
            if planar_mass_matrix_at(&model, &mut ws, &mut fast) {
                assert_eq!(bits(&fast), bits(&general), "{model:?} at {q:?}");
                hits += 1;
            } else {
                assert!(
                    general.iter().any(|x| *x == 0.0 || !x.is_finite()),
                    "declined {general}"
                );
                declined += 1;
            }
        }
        assert!(
            hits > 1000 && declined > 20 && spatial > 1000,
            "{hits} {declined} {spatial}"
        );
    }

    /// Where the general passes overflow (a prismatic joint at q = −1e308: their
    /// products of a zero with an overflowed ∞ give NaN), the planar passes are not
    /// taken, so M and τ stay the general passes' bits.
    #[test]
    fn overflowing_numbers_keep_the_general_passes() {
        use super::super::{general_mass_matrix_at, mass_matrix_at};
        use crate::model::build::{planar, PlanarLink};
        use crate::model::JointKind;
        use nalgebra::{DMatrix, Vector2};
        let link = |angle: f64| PlanarLink {
            kind: JointKind::Prismatic,
            length: 0.0,
            angle,
            mass: 1.0,
            com: Vector2::zeros(),
            inertia: 0.0,
        };
        let h = std::f64::consts::FRAC_PI_2;
        let model = planar(&[link(0.0), link(h), link(-h), link(h)], Vector2::zeros());
        let q = [0.0, -1e308, 0.0, 0.0];
        let mut ws = Workspace::new(&model);
        ws.set_transforms(&model, &q);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let (mut fast, mut general) = (DMatrix::zeros(4, 4), DMatrix::zeros(4, 4));
        mass_matrix_at(&model, &mut ws, &mut fast);
        general_mass_matrix_at(&model, &mut ws, &mut general);
        assert_eq!(bits(fast.as_slice()), bits(general.as_slice()));
        assert!(general.iter().any(|x| !x.is_finite()), "the case overflows");
        let qd = [1.0, 2.0, 3.0, 4.0];
        let (mut t1, mut t2) = ([0.0; 4], [0.0; 4]);
        rnea_at(&model, &mut ws, &qd, &qd, &model.gravity, &mut t1);
        general_rnea_at(&model, &mut ws, &qd, &qd, &model.gravity, &mut t2);
        assert_eq!(bits(&t1), bits(&t2));
    }

    /// Transforms adopted from a planar workspace keep the planar pass (and its bits).
    #[test]
    fn adopted_transforms_keep_the_planar_pass() {
        let mut next = uniform(7);
        let mut adopted = 0;
        for _ in 0..400 {
            let model = random_robot(&mut next);
            let n = model.dof();
            let (mut a, mut b) = (Workspace::new(&model), Workspace::new(&model));
            let q: Vec<f64> = (0..n).map(|_| 6.0 * next() - 3.0).collect();
            a.set_transforms(&model, &q);
            assert!(b.adopt_transforms(&a, &q));
            assert_eq!(a.try_planar(), b.try_planar());
            adopted += usize::from(b.try_planar());
        }
        assert!(adopted > 100, "{adopted}");
    }
}
