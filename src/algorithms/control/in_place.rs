//! The task laws of [`super`] over preallocated buffers: the position task refilled in
//! place and the accelerations of eqs. (12) and (19) by index loops, so that the
//! controller allocates nothing per integrator stage.
//!
//! Every product is nalgebra's small-matrix gemm in its order of operations (see
//! [`mul_into`]), every elementwise step the operator's, the inverse of J Jᵀ nalgebra's
//! own `try_inverse_mut` and the solve by J_r nalgebra's LU (statically sized): the same
//! numbers as [`super::cartesian_acceleration`] and [`super::decomposition_acceleration`]
//! on a task of [`super::position_task`] (the tests below compare the bits).

use super::TaskState;
use crate::algorithms::kinematics::{body_motions_into, BodyMotion, ChainState};
use crate::model::{JointKind, RobotModel};
use nalgebra::{DMatrix, DVector, DVectorViewMut, SMatrix, SVector};

/// `c = a b` with a (r×k) and b (k×(len c / r)) column-major: nalgebra's gemm for
/// matrices of at most 5 rows or columns on one side (the path `&A * &B` takes for
/// these laws, m ≤ 3): `c_ij = a_i0 b_0j`, then `c_ij = a_il b_lj + c_ij` for
/// l = 1, …, k−1 in order (its `1 · a_il` and `1 · c_ij` are exact).
pub(super) fn mul_into(a: &[f64], b: &[f64], r: usize, k: usize, c: &mut [f64]) {
    assert_eq!(a.len(), r * k, "mul_into: a is not r×k");
    let cols = c.len() / r.max(1);
    assert_eq!(b.len(), k * cols, "mul_into: b is not k×(len c / r)");
    assert_eq!(c.len(), r * cols, "mul_into: c is not r×cols");
    // The shapes of 2- and 3-coordinate tasks on up to 4 joints with constant sizes (the
    // loops unrolled, no bounds checks), others with the same loops at run-time sizes.
    match (r, k) {
        (2, 2) => mul_loops(a, b, 2, 2, cols, c),
        (2, 3) => mul_loops(a, b, 2, 3, cols, c),
        (2, 4) => mul_loops(a, b, 2, 4, cols, c),
        (3, 2) => mul_loops(a, b, 3, 2, cols, c),
        (3, 3) => mul_loops(a, b, 3, 3, cols, c),
        (3, 4) => mul_loops(a, b, 3, 4, cols, c),
        (4, 2) => mul_loops(a, b, 4, 2, cols, c),
        (4, 3) => mul_loops(a, b, 4, 3, cols, c),
        (4, 4) => mul_loops(a, b, 4, 4, cols, c),
        _ => mul_loops(a, b, r, k, cols, c),
    }
}

/// The loops of [`mul_into`] (inlined into each of its cases, so that constant r, k
/// unroll them). Index loops, not zips: the quick build leaves iterator adapters
/// uninlined.
#[inline(always)]
// `out = a b + out` as nalgebra writes it (rather than `+=`): the same operands in the
// same order, NaN payloads included.
#[allow(clippy::needless_range_loop, clippy::assign_op_pattern)]
fn mul_loops(a: &[f64], b: &[f64], r: usize, k: usize, cols: usize, c: &mut [f64]) {
    for j in 0..cols {
        let (out, bj) = (&mut c[j * r..(j + 1) * r], &b[j * k..(j + 1) * k]);
        if k == 0 {
            out.iter_mut().for_each(|x| *x = 0.0);
            continue;
        }
        let (a0, b0) = (&a[..r], bj[0]);
        for i in 0..r {
            out[i] = a0[i] * b0;
        }
        for l in 1..k {
            let (al, bl) = (&a[l * r..(l + 1) * r], bj[l]);
            for i in 0..r {
                out[i] = al[i] * bl + out[i];
            }
        }
    }
}

/// Buffers of the task laws for n joints and m task coordinates, sized on first use.
#[derive(Debug, Clone, Default)]
pub(super) struct Scratch {
    motions: Vec<BodyMotion>,
    zero: Vec<f64>,
    /// m-vectors: p_d − f, K_P (p_d − f), J q̇, K_D J q̇, the task-space term.
    e: Vec<f64>,
    kp_e: Vec<f64>,
    j_qd: Vec<f64>,
    kd_j_qd: Vec<f64>,
    b: Vec<f64>,
    /// Jᵀ and J# (n×m), (J Jᵀ)⁻¹ (m×m), I − J# J (n×n).
    jt: Vec<f64>,
    jjt: DMatrix<f64>,
    pinv: Vec<f64>,
    proj: Vec<f64>,
    /// n-vectors: the null-space term a0, J# b, (I − J# J) a0.
    a0: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
    /// J_r (m×(n−1)) and J_k.
    j_r: Vec<f64>,
    j_k: Vec<f64>,
    /// The acceleration a (n).
    pub a: Vec<f64>,
    /// The (n, m) the buffers are sized for.
    dims: (usize, usize),
}

/// `v` at length `len` (kept when it is; new entries 0).
fn sized(v: &mut Vec<f64>, len: usize) {
    v.resize(len, 0.0);
}

impl Scratch {
    /// Every buffer at its length for n joints and m task coordinates.
    fn size(&mut self, n: usize, m: usize) {
        if self.dims == (n, m) && self.jjt.shape() == (m, m) {
            return;
        }
        self.dims = (n, m);
        for (v, len) in [
            (&mut self.zero, n),
            (&mut self.e, m),
            (&mut self.kp_e, m),
            (&mut self.j_qd, m),
            (&mut self.kd_j_qd, m),
            (&mut self.b, m),
            (&mut self.jt, n * m),
            (&mut self.pinv, n * m),
            (&mut self.proj, n * n),
            (&mut self.a0, n),
            (&mut self.u, n),
            (&mut self.v, n),
            (&mut self.j_r, m * n.saturating_sub(1)),
            (&mut self.j_k, m),
            (&mut self.a, n),
        ] {
            sized(v, len);
        }
        if self.jjt.shape() != (m, m) {
            self.jjt = DMatrix::zeros(m, m);
        }
    }

    /// [`super::position_task`]'s numbers from the forward kinematics `s` at q, into
    /// `task` (m = `task.p.len()`, J reshaped to m×n if needed): p = tool point, J = the linear
    /// columns `z_k × (p − o_k)` (revolute) or `z_k` (prismatic), J̇ q̇ = the tool
    /// point's acceleration at q̈ = 0.
    pub fn fill_task(
        &mut self,
        model: &RobotModel,
        s: &ChainState,
        qd: &[f64],
        task: &mut TaskState,
    ) {
        let n = model.dof();
        let m = task.p.len();
        if task.j.shape() != (m, n) {
            task.j = DMatrix::zeros(m, n);
        }
        sized(&mut self.zero, n);
        let x = s.tool.p;
        for k in 0..n {
            let z = s.axes[k];
            let col = match model.joints[k].kind {
                JointKind::Revolute => z.cross(&(x - s.origins[k])),
                JointKind::Prismatic => z,
            };
            for i in 0..m {
                task.j[(i, k)] = col[i];
            }
        }
        body_motions_into(model, s, qd, &self.zero, &mut self.motions);
        let (_, acc) = self.motions[n - 1].point(&s.frames[n - 1].p, &x);
        for i in 0..m {
            task.p[i] = x[i];
            task.jdot_qdot[i] = acc[i];
        }
    }

    /// `b = K_P (p_d − f) − K_D J q̇ − s J̇ q̇` into `self.b` (s = `drift_sign`; the
    /// Cartesian law's `− J̇ q̇` when `None`).
    fn task_term(
        &mut self,
        task: &TaskState,
        qd: &[f64],
        p_d: &DVector<f64>,
        (kp, kd): (&DMatrix<f64>, &DMatrix<f64>),
        drift_sign: Option<f64>,
    ) {
        let (m, n) = task.j.shape();
        for ((e, d), p) in self.e.iter_mut().zip(p_d.iter()).zip(task.p.iter()) {
            *e = d - p;
        }
        mul_into(kp.as_slice(), &self.e, m, m, &mut self.kp_e);
        mul_into(task.j.as_slice(), qd, m, n, &mut self.j_qd);
        mul_into(kd.as_slice(), &self.j_qd, m, m, &mut self.kd_j_qd);
        for i in 0..m {
            let drift = match drift_sign {
                Some(s) => task.jdot_qdot[i] * s,
                None => task.jdot_qdot[i],
            };
            self.b[i] = self.kp_e[i] - self.kd_j_qd[i] - drift;
        }
    }

    /// [`super::cartesian_acceleration`] into `self.a`; false when J Jᵀ is singular.
    pub fn cartesian(
        &mut self,
        task: &TaskState,
        (q, qd): (&[f64], &[f64]),
        p_d: &DVector<f64>,
        (kp, kd, kv): (&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>),
        joint: Option<(usize, f64, f64)>,
    ) -> bool {
        let (m, n) = task.j.shape();
        self.size(n, m);
        let j = task.j.as_slice();
        for k in 0..n {
            for i in 0..m {
                self.jt[k + i * n] = j[i + k * m];
            }
        }
        mul_into(j, &self.jt, m, n, self.jjt.as_mut_slice());
        if !self.jjt.try_inverse_mut() {
            return false;
        }
        mul_into(&self.jt, self.jjt.as_slice(), n, m, &mut self.pinv);
        self.task_term(task, qd, p_d, (kp, kd), None);
        mul_into(kv.as_slice(), qd, n, n, &mut self.a0);
        self.a0.iter_mut().for_each(|x| *x = -*x);
        if let Some((k, target, alpha)) = joint {
            self.a0[k] += alpha * (target - q[k]);
        }
        mul_into(&self.pinv, j, n, m, &mut self.proj);
        for c in 0..n {
            for r in 0..n {
                let identity = f64::from(u8::from(r == c));
                self.proj[r + c * n] = identity - self.proj[r + c * n];
            }
        }
        mul_into(&self.pinv, &self.b, n, m, &mut self.u);
        mul_into(&self.proj, &self.a0, n, n, &mut self.v);
        for ((a, u), v) in self.a.iter_mut().zip(&self.u).zip(&self.v) {
            *a = u + v;
        }
        true
    }

    /// [`super::decomposition_acceleration`] into `self.a`; false when J_r is singular
    /// or a_r not finite.
    pub fn decomposition(
        &mut self,
        task: &TaskState,
        (q, qd): (&[f64], &[f64]),
        p_d: &DVector<f64>,
        (kp, kd): (&DMatrix<f64>, &DMatrix<f64>),
        (k, target, kp_joint, kd_joint): (usize, f64, f64, f64),
        drift_sign: f64,
    ) -> bool {
        let (m, n) = task.j.shape();
        self.size(n, m);
        let a_k = kp_joint * (target - q[k]) - kd_joint * qd[k];
        let j = task.j.as_slice();
        for (r, c) in (0..n).filter(|&c| c != k).enumerate() {
            self.j_r[r * m..(r + 1) * m].copy_from_slice(&j[c * m..(c + 1) * m]);
        }
        self.j_k.copy_from_slice(&j[k * m..(k + 1) * m]);
        self.task_term(task, qd, p_d, (kp, kd), Some(drift_sign));
        for (b, jk) in self.b.iter_mut().zip(&self.j_k) {
            *b -= jk * a_k;
        }
        if !lu_solve(&self.j_r, m, &mut self.b) || self.b.iter().any(|x| !x.is_finite()) {
            return false;
        }
        let mut r = 0;
        for (i, a) in self.a.iter_mut().enumerate() {
            if i == k {
                *a = a_k;
            } else {
                *a = self.b[r];
                r += 1;
            }
        }
        true
    }
}

/// `x = A⁻¹ b` into `b` by nalgebra's LU with partial pivoting (A m×(len b), column-major):
/// statically sized for m = 2, 3 (the same generic code as the dynamic LU, so the same
/// operations), dynamic otherwise. False where `LU::solve` gives `None`.
fn lu_solve(a: &[f64], m: usize, b: &mut [f64]) -> bool {
    match m {
        2 => lu_solve_2(a, b),
        3 => lu_solve_3(a, b),
        _ => {
            let lu = DMatrix::from_column_slice(m, a.len() / m.max(1), a).lu();
            lu.solve_mut(&mut DVectorViewMut::from_slice(b, m))
        }
    }
}

/// `lu_solve` on an M×M system, M = $m (nalgebra's LU needs the size as a type).
macro_rules! lu_solve_fixed {
    ($name:ident, $m:literal) => {
        fn $name(a: &[f64], b: &mut [f64]) -> bool {
            let lu = SMatrix::<f64, $m, $m>::from_column_slice(a).lu();
            let mut x = SVector::<f64, $m>::from_column_slice(b);
            let ok = lu.solve_mut(&mut x);
            b.copy_from_slice(x.as_slice());
            ok
        }
    };
}
lu_solve_fixed!(lu_solve_2, 2);
lu_solve_fixed!(lu_solve_3, 3);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algorithms::control::{
        cartesian_acceleration, decomposition_acceleration, position_task, task_dim, Controller,
        TorqueLaw,
    };
    use crate::algorithms::dynamics::tests::{random_robot, uniform};
    use crate::algorithms::dynamics::{self, Workspace};

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// [`mul_into`] gives `&A * &B`'s bits on 2 000 random shapes (r, k ≤ 5 and up to 5
    /// columns, a vector included) with entries of mixed signs and magnitudes.
    #[test]
    fn mul_into_is_nalgebras_product() {
        let mut next = uniform(0x51f1_5eed_0bad_cafe);
        for _ in 0..2000 {
            let dim = |next: &mut dyn FnMut() -> f64| 1 + (next() * 5.0) as usize;
            let (r, k, c) = (dim(&mut next), dim(&mut next), dim(&mut next));
            let mut x = || (next() - 0.5) * 10f64.powi((next() * 8.0) as i32 - 4);
            let a = DMatrix::from_fn(r, k, |_, _| x());
            let b = DMatrix::from_fn(k, c, |_, _| x());
            let mut out = vec![0.0; r * c];
            mul_into(a.as_slice(), b.as_slice(), r, k, &mut out);
            assert_eq!(bits(&out), bits((&a * &b).as_slice()));
        }
    }

    /// A random task law of its kind for the model.
    fn random_law(next: &mut dyn FnMut() -> f64, n: usize, m: usize, kind: usize) -> TorqueLaw {
        let mut gain = |dim: usize| {
            DMatrix::from_fn(dim, dim, |i, j| match i == j {
                true => 50.0 * next(),
                false => next() - 0.5,
            })
        };
        let (kp, kd, kv) = (gain(m), gain(m), gain(n));
        let p_d = DVector::from_fn(m, |_, _| 2.0 * next() - 1.0);
        let k = ((next() * n as f64) as usize).min(n - 1);
        let (target, alpha) = (2.0 * next() - 1.0, 10.0 * next());
        match kind {
            0 => TorqueLaw::Cartesian {
                p_d,
                kp,
                kd,
                kv,
                joint: None,
            },
            1 => TorqueLaw::Cartesian {
                p_d,
                kp,
                kd,
                kv,
                joint: Some((k, target, alpha)),
            },
            _ => TorqueLaw::JointDecomposition {
                p_d,
                kp,
                kd,
                joint: k,
                target,
                kp_joint: alpha,
                kd_joint: 5.0 * next(),
            },
        }
    }

    /// The allocating path: [`position_task`], the law's acceleration by nalgebra's
    /// operators, τ by Newton–Euler on a fresh workspace.
    fn reference(
        model: &RobotModel,
        law: &TorqueLaw,
        q: &[f64],
        qd: &[f64],
    ) -> Option<(Vec<f64>, TaskState)> {
        let task = position_task(model, q, qd);
        let a = match law {
            TorqueLaw::Cartesian {
                p_d,
                kp,
                kd,
                kv,
                joint,
            } => cartesian_acceleration(&task, q, qd, p_d, (kp, kd, kv), *joint)?,
            TorqueLaw::JointDecomposition {
                p_d,
                kp,
                kd,
                joint,
                target,
                kp_joint,
                kd_joint,
            } => {
                let gains = (*joint, *target, *kp_joint, *kd_joint);
                decomposition_acceleration(&task, q, qd, p_d, kp, kd, gains, 1.0)?
            }
            _ => unreachable!("task laws only"),
        };
        let mut tau = vec![0.0; q.len()];
        let mut ws = Workspace::new(model);
        dynamics::rnea_in(
            model,
            &mut ws,
            q,
            qd,
            a.as_slice(),
            &model.gravity,
            &mut tau,
        );
        Some((tau, task))
    }

    /// The controller's in-place command (τ and the task: p, J, J̇ q̇) has the bits of the
    /// allocating path on 1 000 random planar and DH robots under the Cartesian law with
    /// and without the null-space joint target and the joint decomposition (robots with
    /// n = m + 1), three states per controller so that the buffers are reused.
    #[test]
    fn in_place_laws_give_the_allocating_paths_bits() {
        let mut next = uniform(0x0dd_ba11_c0ff_ee42);
        let mut counts = [0usize; 3];
        let mut defined = 0;
        for case in 0..1000 {
            let kind = case % 3;
            // The decomposition needs a square J_r: n = m + 1 (planar 3, spatial 4).
            let model = loop {
                let model = random_robot(&mut next);
                if kind < 2 || model.dof() == task_dim(&model) + 1 {
                    break model;
                }
            };
            let (n, m) = (model.dof(), task_dim(&model));
            counts[kind] += 1;
            let law = random_law(&mut next, n, m, kind);
            let mut c = Controller::new(model.clone(), law.clone());
            for _ in 0..3 {
                let q: Vec<f64> = (0..n).map(|_| 6.0 * next() - 3.0).collect();
                let qd: Vec<f64> = (0..n).map(|_| 4.0 * next() - 2.0).collect();
                let want = reference(&model, &law, &q, &qd);
                let got = c.command_at(&q, &qd);
                assert_eq!(want.is_some(), got.is_some(), "case {case}");
                let (Some((tau, task)), Some(got)) = (want, got) else {
                    continue;
                };
                defined += 1;
                let t = got.task.as_ref().expect("task law");
                assert_eq!(bits(&tau), bits(got.tau.as_slice()), "case {case}");
                assert_eq!(bits(task.p.as_slice()), bits(t.p.as_slice()));
                assert_eq!(bits(task.j.as_slice()), bits(t.j.as_slice()));
                assert_eq!(
                    bits(task.jdot_qdot.as_slice()),
                    bits(t.jdot_qdot.as_slice())
                );
            }
        }
        assert!(counts.iter().all(|&k| k > 300), "{counts:?}");
        assert!(defined > 1500, "{defined} commands defined");
    }
}
