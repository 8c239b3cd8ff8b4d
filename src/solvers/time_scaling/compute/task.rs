//! The task position p(q), its Jacobian J(q) and drift J̇(q, q̇) q̇ of a Cartesian path,
//! from one forward-kinematics pass per configuration.
//!
//! [`kinematics::task_terms`] runs the forward kinematics twice (once for J, once for
//! J̇q̇) and [`kinematics::end_effector`] once more, so a sample of a Cartesian path (the
//! inverse kinematics by Newton, then J and J̇q̇ at the solution) ran it 3k + 5 times for k
//! Newton steps. Here the [`ChainState`] of the last configuration is kept and reused
//! while q is the same bit for bit; p, J and J̇q̇ are then read from it by the same
//! functions `task_terms` and `end_effector` use ([`kinematics::jacobian_at`],
//! [`kinematics::body_motions`], [`BodyMotion::point`]), so they are the same numbers:
//! a chain state depends on q alone (every entry is rewritten by an update).

use std::cell::RefCell;

use crate::algorithms::kinematics::{self, ChainState};
use crate::model::{ChainKind, RobotModel};
use crate::numerics::newton;
use nalgebra::{DMatrix, DVector};

/// The chain state of the last configuration asked for, with that q's bits.
pub struct TaskKinematics<'m> {
    model: &'m RobotModel,
    last: RefCell<Option<(Vec<u64>, ChainState)>>,
}

impl<'m> TaskKinematics<'m> {
    pub fn new(model: &'m RobotModel) -> Self {
        TaskKinematics {
            model,
            last: RefCell::new(None),
        }
    }

    /// Runs `f` on the chain state at q (the kept one when q is the same bit for bit).
    fn with_state<T>(&self, q: &DVector<f64>, f: impl FnOnce(&ChainState) -> T) -> T {
        let bits: Vec<u64> = q.iter().map(|x| x.to_bits()).collect();
        let mut last = self.last.borrow_mut();
        match &mut *last {
            Some((at, _)) if *at == bits => {}
            Some((at, s)) => {
                s.update(self.model, q.as_slice());
                *at = bits;
            }
            slot @ None => *slot = Some((bits, ChainState::new(self.model, q))),
        }
        f(&last.as_ref().expect("just set").1)
    }

    /// The task rows of a base-frame vector: (x, y) of a planar chain, (x, y, z) of a
    /// spatial one.
    fn rows(&self) -> usize {
        match self.model.chain {
            ChainKind::Planar => 2,
            ChainKind::Spatial => 3,
        }
    }

    /// The task position of the end effector [m] ([`super::motion::task_position`]).
    pub fn position(&self, q: &DVector<f64>) -> DVector<f64> {
        let p = self.with_state(q, |s| s.tool.p);
        DVector::from_fn(self.rows(), |i, _| p[i])
    }

    /// The position Jacobian (`task_terms(model, "position", q, _).0`).
    pub fn jacobian(&self, q: &DVector<f64>) -> DMatrix<f64> {
        let n = self.model.dof();
        let jv = self.with_state(q, |s| {
            kinematics::jacobian_at(s, self.model, n - 1, &s.tool.p).linear
        });
        DMatrix::from_fn(self.rows(), n, |i, j| jv[(i, j)])
    }

    /// The drift J̇(q, q̇) q̇ of the position (`task_terms(model, "position", q, q̇).1`):
    /// the tool point's acceleration at q̈ = 0.
    pub fn drift(&self, q: &DVector<f64>, qd: &DVector<f64>) -> DVector<f64> {
        let n = self.model.dof();
        let zero = vec![0.0; n];
        let av = self.with_state(q, |s| {
            let m = kinematics::body_motions(self.model, s, qd.as_slice(), &zero)[n - 1];
            let x = s.frames[n - 1].apply(&self.model.tool.p);
            m.point(&s.frames[n - 1].p, &x).1
        });
        DVector::from_fn(self.rows(), |i, _| av[i])
    }

    /// Newton's method for p(q) = target from `guess` (square position Jacobian).
    pub fn inverse_position(
        &self,
        target: &DVector<f64>,
        guess: &DVector<f64>,
    ) -> Option<DVector<f64>> {
        let scale = 1.0 + target.norm();
        newton::square(
            |q| target - self.position(q),
            |q| Some(self.jacobian(q)),
            guess,
            (1e-14 * scale, 1e-10 * scale),
            50,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algorithms::kinematics::task_terms;
    use crate::model::build::{dh, planar, DhConvention, DhLink, PlanarLink};
    use crate::model::JointKind;
    use crate::solvers::time_scaling::compute::motion::task_position;
    use nalgebra::{Matrix3, Vector2, Vector3};

    /// A uniform number in [0, 1) (xorshift64*).
    fn uniform(seed: &mut u64) -> f64 {
        *seed ^= *seed >> 12;
        *seed ^= *seed << 25;
        *seed ^= *seed >> 27;
        (seed.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A planar or DH robot of 1–4 joints, R or P, with a tool offset on DH chains.
    fn robot(seed: &mut u64) -> RobotModel {
        let mut u = || uniform(seed);
        let n = 1 + (u() * 4.0) as usize;
        let kinds: Vec<JointKind> = (0..n)
            .map(|_| match u() < 0.3 {
                true => JointKind::Prismatic,
                false => JointKind::Revolute,
            })
            .collect();
        if u() < 0.5 {
            let links: Vec<PlanarLink> = kinds
                .iter()
                .map(|&kind| PlanarLink {
                    kind,
                    length: 2.0 * u() - 0.5,
                    angle: 6.0 * u() - 3.0,
                    mass: u(),
                    com: Vector2::new(u(), u()),
                    inertia: u(),
                })
                .collect();
            return planar(&links, Vector2::new(0.0, -9.81));
        }
        let links: Vec<DhLink> = kinds
            .iter()
            .map(|&kind| DhLink {
                kind,
                a: 2.0 * u() - 1.0,
                alpha: 6.0 * u() - 3.0,
                d: 2.0 * u() - 1.0,
                theta: 6.0 * u() - 3.0,
                mass: u(),
                com: Vector3::new(u(), u(), u()),
                inertia: Matrix3::identity(),
            })
            .collect();
        let tool = Vector3::new(u(), u() - 0.5, u());
        let conv = [DhConvention::Standard, DhConvention::Modified][n % 2];
        dh(&links, conv, Vector3::new(0.0, 0.0, -9.81), tool)
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// The route before: `task_terms` for J and J̇q̇, `task_position` in Newton's method.
    fn old_inverse(
        model: &RobotModel,
        target: &DVector<f64>,
        guess: &DVector<f64>,
    ) -> Option<DVector<f64>> {
        let n = model.dof();
        let scale = 1.0 + target.norm();
        newton::square(
            |q| target - task_position(model, q),
            |q| task_terms(model, "position", q, &DVector::zeros(n)).map(|t| t.0),
            guess,
            (1e-14 * scale, 1e-10 * scale),
            50,
        )
    }

    /// p, J, J̇q̇ and the inverse kinematics from the kept chain state are the old
    /// route's numbers bit for bit, on 2 000 random robots, configurations and
    /// velocities (each asked in an order that reuses and refreshes the state).
    #[test]
    fn one_chain_state_per_configuration_gives_task_terms_bit_for_bit() {
        let mut seed = 0x9E37_79B9_7F4A_7C15u64;
        let (mut solved, mut failed) = (0, 0);
        for _ in 0..2000 {
            let model = robot(&mut seed);
            let n = model.dof();
            let task = TaskKinematics::new(&model);
            let vec = |s: &mut u64| DVector::from_fn(n, |_, _| 4.0 * uniform(s) - 2.0);
            let (q, qd, q2) = (vec(&mut seed), vec(&mut seed), vec(&mut seed));
            for q in [&q, &q2, &q] {
                let (j, jd, _) = task_terms(&model, "position", q, &qd).expect("position");
                assert_eq!(bits(task.jacobian(q).as_slice()), bits(j.as_slice()));
                assert_eq!(bits(task.drift(q, &qd).as_slice()), bits(jd.as_slice()));
                let p = task_position(&model, q);
                assert_eq!(bits(task.position(q).as_slice()), bits(p.as_slice()));
            }
            if task.position(&q).len() != n {
                continue;
            }
            let target = task_position(&model, &q2);
            let new = task.inverse_position(&target, &q);
            let old = old_inverse(&model, &target, &q);
            assert_eq!(
                new.as_ref().map(|x| bits(x.as_slice())),
                old.as_ref().map(|x| bits(x.as_slice()))
            );
            if new.is_some() {
                solved += 1
            } else {
                failed += 1
            }
        }
        assert!(
            solved > 100 && failed > 10,
            "{solved} solved, {failed} failed"
        );
    }
}
