//! The robot's built-ins at one state for [`super::stepwise`]: each slot (`M`, `c`,
//! `g`, `J`, `Jdot`, `J_point(k, x)`, …) computed at most once per state, in f64, by
//! the numeric model (CRBA for M, Newton–Euler for c and g, forward kinematics for the
//! rest; J̇ from the body velocities, never by differences).

use nalgebra::{DMatrix, DVector, Vector3};

use super::robot::Fast;
use crate::algorithms::dynamics::{self, Workspace};
use crate::algorithms::kinematics::{body_motions, jacobian_at, ChainState};
use crate::model::{ChainKind, JointKind, RobotModel};
use crate::symbolic::CompiledSet;

/// A built-in with its constant arguments.
#[derive(Clone, Debug, PartialEq)]
pub enum BuiltinSlot {
    /// A built-in without arguments (`M`, `c`, `g`, `J`, `Jdot`, `p`, …).
    Named(String),
    /// `J_point(link, point)` (`jacobian`) or `p_point`: body `link` (0-based), the
    /// point in that body's frame [m].
    Point {
        jacobian: bool,
        link: usize,
        point: Vector3<f64>,
    },
}

impl BuiltinSlot {
    pub fn named(name: &str) -> BuiltinSlot {
        BuiltinSlot::Named(name.to_string())
    }

    /// `J_point`/`p_point` with the link (1-based, a whole number) and the point
    /// (planar: a distance along the link or a 2-vector; spatial: a 3-vector).
    pub fn point(
        name: &str,
        link: &DMatrix<f64>,
        p: &DMatrix<f64>,
        n: usize,
    ) -> Result<BuiltinSlot, String> {
        let k = link[0];
        if link.len() != 1 || k.fract() != 0.0 || k < 1.0 || k > n as f64 {
            return Err(format!("the link is a whole number from 1 to {n}"));
        }
        let v: Vec<f64> = p.iter().copied().collect();
        let point = match v.as_slice() {
            [x] => Vector3::new(*x, 0.0, 0.0),
            [x, y] => Vector3::new(*x, *y, 0.0),
            [x, y, z] => Vector3::new(*x, *y, *z),
            _ => return Err(format!("the point has 1 to 3 coordinates, not {}", v.len())),
        };
        Ok(BuiltinSlot::Point {
            jacobian: name == "J_point",
            link: k as usize - 1,
            point,
        })
    }
}

/// The Slotine–Li regressor Y(q, q̇, q̇_r, q̈_r) of a chain, compiled once, with the
/// parameter vector a of the controller's model: `Y a = M(q) q̈_r + S(q, q̇) q̇_r + g(q)`
/// (S the Christoffel factorization). Built from the minimal linear parametrization
/// (`algorithms::parametrization`) by `solvers::simulation::regressor`; the language
/// reads it as the built-ins `Y` (n×p, at the definitions `qdot_r`, `qddot_r`) and
/// `a_Y` (p×1).
#[derive(Clone, Debug)]
pub struct StepRegressor {
    /// Joints n and coefficients p.
    pub n: usize,
    pub p: usize,
    /// The n·p entries of Y, row-major, over the inputs (q, q̇, q̇_r, q̈_r, known
    /// symbols).
    y: CompiledSet,
    /// The values of the known symbols (the inputs after the 4n state entries).
    known: Vec<f64>,
    /// a of the controller's model [the units of each coefficient].
    pub a: Vec<f64>,
}

impl StepRegressor {
    /// Y compiled over (q, q̇, q̇_r, q̈_r, then the known symbols with values `known`).
    pub fn new(n: usize, p: usize, y: CompiledSet, known: Vec<f64>, a: Vec<f64>) -> Self {
        StepRegressor { n, p, y, known, a }
    }

    /// Y(q, q̇, v, w) (n×p).
    pub fn at(&self, q: &[f64], qd: &[f64], v: &[f64], w: &[f64]) -> DMatrix<f64> {
        let mut x = Vec::with_capacity(4 * self.n + self.known.len());
        for part in [q, qd, v, w, &self.known] {
            x.extend_from_slice(part);
        }
        DMatrix::from_row_slice(self.n, self.p, &self.y.eval(&x))
    }
}

/// The model and the slots' values at the current state.
pub struct StepModel<'a> {
    model: Option<&'a RobotModel>,
    slots: &'a [BuiltinSlot],
    /// The slots' values, kept from state to state (M, c and g are refilled in place).
    values: Vec<DMatrix<f64>>,
    /// Whether each slot's value is the one at this state.
    fresh: Vec<bool>,
    ws: Option<Workspace>,
    /// Forward kinematics at the current q, shared by `p`, `J`, `Jdot`, `J_point` and
    /// `p_point` (computed on the first of them at each state).
    chain: Option<ChainState>,
    chain_current: bool,
    /// Zeros and a result of length n (for c and g).
    zero: Vec<f64>,
    column: Vec<f64>,
}

impl<'a> StepModel<'a> {
    pub fn new(model: &'a RobotModel, slots: &'a [BuiltinSlot]) -> Self {
        let n = model.dof();
        StepModel {
            model: Some(model),
            slots,
            values: vec![DMatrix::zeros(0, 0); slots.len()],
            fresh: vec![false; slots.len()],
            ws: Some(Workspace::new(model)),
            chain: None,
            chain_current: false,
            zero: vec![0.0; n],
            column: vec![0.0; n],
        }
    }

    /// No model (for constants, which read no built-in).
    pub fn none() -> StepModel<'static> {
        StepModel {
            model: None,
            slots: &[],
            values: Vec::new(),
            fresh: Vec::new(),
            ws: None,
            chain: None,
            chain_current: false,
            zero: Vec::new(),
            column: Vec::new(),
        }
    }

    /// The model and its dynamics workspace (at the q of the last M, c, g or inverse
    /// dynamics computed), when there is a model.
    pub fn dynamics_workspace(&self) -> Option<(&RobotModel, &Workspace)> {
        self.model.zip(self.ws.as_ref())
    }

    /// Forgets the values of the previous state.
    pub fn clear(&mut self) {
        self.fresh.iter_mut().for_each(|v| *v = false);
        self.chain_current = false;
    }

    /// BuiltinSlot `i` at (q, q̇), computed on first use at this state.
    pub fn value(&mut self, i: usize, q: &[f64], qd: &[f64]) -> Result<&DMatrix<f64>, String> {
        if !self.fresh[i] {
            let slots = self.slots;
            let mut m = std::mem::replace(&mut self.values[i], DMatrix::zeros(0, 0));
            let done = self.compute_in_place(&slots[i], q, qd, &mut m);
            if !done {
                m = self.compute(&slots[i], q, qd)?;
            }
            let finite = m.iter().all(|x| x.is_finite());
            self.values[i] = m;
            if !finite {
                return Err("a value that is not a finite number".into());
            }
            self.fresh[i] = true;
        }
        Ok(&self.values[i])
    }

    /// M, c or g into the slot's own buffer `m` (already of their shape after the first
    /// state: no allocation), by the routines [`StepModel::compute`] runs; false for
    /// the other slots.
    fn compute_in_place(
        &mut self,
        s: &BuiltinSlot,
        q: &[f64],
        qd: &[f64],
        m: &mut DMatrix<f64>,
    ) -> bool {
        let (Some(model), BuiltinSlot::Named(name)) = (self.model, s) else {
            return false;
        };
        let n = model.dof();
        let ws = self.ws.as_mut().expect("a workspace with the model");
        match name.as_str() {
            "M" if m.shape() == (n, n) => dynamics::mass_matrix_in(model, ws, q, m),
            "c" | "g" if m.shape() == (n, 1) => {
                let zero = &self.zero;
                let v = m.as_mut_slice();
                if name == "g" {
                    ws.set_transforms(model, q);
                    dynamics::gravity_or_rnea_at(model, ws, zero, &model.gravity, v);
                } else {
                    dynamics::rnea_in(model, ws, q, qd, zero, &Vector3::zeros(), v);
                }
            }
            "p" | "J" | "Jdot" => return self.kinematics_in_place(model, name, q, qd, m),
            _ => return false,
        }
        true
    }

    /// `p`, `J` or `Jdot` into `m` when it has their shape (after the first state): the
    /// values [`StepModel::compute`] gives, copied from the same routines without the
    /// intermediate matrices.
    fn kinematics_in_place(
        &mut self,
        model: &RobotModel,
        name: &str,
        q: &[f64],
        qd: &[f64],
        m: &mut DMatrix<f64>,
    ) -> bool {
        let n = model.dof();
        let planar = model.chain == ChainKind::Planar;
        let rows = match name {
            "p" if planar => 2,
            "p" => 3,
            _ if planar => 2,
            _ => 6,
        };
        if m.shape() != (rows, if name == "p" { 1 } else { n }) {
            return false;
        }
        self.chain(model, q);
        let st = self.chain.as_ref().expect("just set");
        match name {
            "p" => m
                .iter_mut()
                .zip(st.tool.p.iter())
                .for_each(|(o, x)| *o = *x),
            "J" => {
                let j = jacobian_at(st, model, n - 1, &st.tool.p);
                m.rows_mut(0, rows.min(3))
                    .copy_from(&j.linear.rows(0, rows.min(3)));
                if rows == 6 {
                    m.rows_mut(3, 3).copy_from(&j.angular);
                }
            }
            _ => jacobian_dot_columns(model, st, qd, &self.zero, |i, lin, ang| {
                for r in 0..rows {
                    m[(r, i)] = if r < 3 { lin[r] } else { ang[r - 3] };
                }
            }),
        }
        true
    }

    /// `M(q) x + c(q, q̇) + g(q)` by one Newton–Euler pass with q̈ = x.
    pub fn inverse_dynamics(&mut self, q: &[f64], qd: &[f64], x: &[f64]) -> DMatrix<f64> {
        let mut tau = DMatrix::zeros(q.len(), 1);
        self.inverse_dynamics_into(q, qd, x, tau.as_mut_slice());
        tau
    }

    /// [`StepModel::inverse_dynamics`] into `tau` (length n), allocating nothing.
    pub fn inverse_dynamics_into(&mut self, q: &[f64], qd: &[f64], x: &[f64], tau: &mut [f64]) {
        let model = self.model.expect("a model for the state");
        let ws = self.ws.as_mut().expect("a workspace with the model");
        dynamics::rnea_in(model, ws, q, qd, x, &model.gravity, tau);
    }

    /// The forward kinematics at q, computed once per state.
    fn chain(&mut self, model: &RobotModel, q: &[f64]) -> &ChainState {
        match &mut self.chain {
            Some(st) if self.chain_current => {}
            Some(st) => {
                let turns = self.ws.as_ref().and_then(|w| w.turns_at(q));
                st.update_turns(model, q, turns);
            }
            None => self.chain = Some(ChainState::new(model, &DVector::from_column_slice(q))),
        }
        self.chain_current = true;
        self.chain.as_ref().expect("just set")
    }

    fn compute(&mut self, s: &BuiltinSlot, q: &[f64], qd: &[f64]) -> Result<DMatrix<f64>, String> {
        let model = self.model.expect("a model for state-dependent slots");
        let planar = model.chain == ChainKind::Planar;
        let k = if planar { 2 } else { 3 };
        let name = match s {
            BuiltinSlot::Named(name) => name.as_str(),
            BuiltinSlot::Point {
                jacobian,
                link,
                point,
            } => {
                let st = self.chain(model, q);
                let x = st.frames[*link].apply(point);
                return Ok(if *jacobian {
                    jacobian_at(st, model, *link, &x)
                        .linear
                        .rows(0, k)
                        .into_owned()
                } else {
                    DMatrix::from_fn(k, 1, |i, _| x[i])
                });
            }
        };
        let n = model.dof();
        match name {
            "M" => {
                let ws = self.ws.as_mut().expect("a workspace with the model");
                let mut m = DMatrix::zeros(n, n);
                dynamics::mass_matrix_in(model, ws, q, &mut m);
                Ok(m)
            }
            "c" | "g" => Ok(self.bias(model, name == "g", q, qd)),
            "p" => {
                let p = self.chain(model, q).tool.p;
                Ok(DMatrix::from_fn(k, 1, |i, _| p[i]))
            }
            "J" => {
                let st = self.chain(model, q);
                let j = jacobian_at(st, model, n - 1, &st.tool.p);
                Ok(if planar {
                    j.linear.rows(0, 2).into_owned()
                } else {
                    j.stacked()
                })
            }
            "Jdot" => Ok(jacobian_dot_at(model, self.chain(model, q), qd, planar)),
            _ => {
                let fast = Fast {
                    model,
                    q: DVector::from_column_slice(q),
                    qd: DVector::from_column_slice(qd),
                    qdd: DVector::zeros(n),
                };
                fast.value(name, &[], planar)?
                    .ok_or_else(|| format!("`{name}` has no numeric routine"))
            }
        }
    }

    /// `g(q)` (Newton–Euler at q̇ = q̈ = 0 with gravity) or `c(q, q̇)` (q̈ = 0, no
    /// gravity), n×1.
    fn bias(&mut self, model: &RobotModel, gravity: bool, q: &[f64], qd: &[f64]) -> DMatrix<f64> {
        let ws = self.ws.as_mut().expect("a workspace with the model");
        let (v, zero) = (&mut self.column, &self.zero);
        if gravity {
            ws.set_transforms(model, q);
            dynamics::gravity_or_rnea_at(model, ws, zero, &model.gravity, v);
        } else {
            dynamics::rnea_in(model, ws, q, qd, zero, &Vector3::zeros(), v);
        }
        DMatrix::from_column_slice(v.len(), 1, v)
    }
}

/// J̇(q, q̇) of the end effector, the shape of the built-in `J` (planar: the 2 position
/// rows; spatial: [J̇_v; J̇_ω], 6×n). Column i, with axis z_i at o_i carried by body
/// i − 1 (angular velocity ω_{i−1}, ż_i = ω_{i−1} × z_i): revolute
/// `d/dt (z_i × (p − o_i)) = ż_i × (p − o_i) + z_i × (ṗ − ȯ_i)`, `d/dt z_i = ż_i`;
/// prismatic `d/dt z_i = ż_i`, no angular part.
pub fn jacobian_dot(model: &RobotModel, q: &[f64], qd: &[f64], planar: bool) -> DMatrix<f64> {
    let st = ChainState::new(model, &DVector::from_column_slice(q));
    jacobian_dot_at(model, &st, qd, planar)
}

/// [`jacobian_dot`] from the forward kinematics `st` at q.
fn jacobian_dot_at(model: &RobotModel, st: &ChainState, qd: &[f64], planar: bool) -> DMatrix<f64> {
    let n = model.dof();
    let mut out = DMatrix::zeros(6, n);
    jacobian_dot_columns(model, st, qd, &vec![0.0; n], |i, lin, ang| {
        out.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
        out.fixed_view_mut::<3, 1>(3, i).copy_from(&ang);
    });
    if planar {
        out.rows(0, 2).into_owned()
    } else {
        out
    }
}

/// The columns (i, linear part, angular part) of [`jacobian_dot`] given to `put`
/// (`zero`: n zeros, the q̈ of the body motions).
fn jacobian_dot_columns(
    model: &RobotModel,
    st: &ChainState,
    qd: &[f64],
    zero: &[f64],
    mut put: impl FnMut(usize, Vector3<f64>, Vector3<f64>),
) {
    let n = model.dof();
    let motion = body_motions(model, st, qd, zero);
    let p = st.tool.p;
    let (v_p, _) = motion[n - 1].point(&st.frames[n - 1].p, &p);
    for i in 0..n {
        let (omega, v_o) = match i {
            0 => (Vector3::zeros(), Vector3::zeros()),
            _ => {
                let m = &motion[i - 1];
                (m.omega, m.point(&st.frames[i - 1].p, &st.origins[i]).0)
            }
        };
        let z = st.axes[i];
        let z_dot = omega.cross(&z);
        let (lin, ang) = match model.joints[i].kind {
            JointKind::Revolute => (
                z_dot.cross(&(p - st.origins[i])) + z.cross(&(v_p - v_o)),
                z_dot,
            ),
            JointKind::Prismatic => (z_dot, Vector3::zeros()),
        };
        put(i, lin, ang);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algorithms::kinematics::{jacobian, jdot_qdot};
    use crate::model::build::{planar, PlanarLink};
    use nalgebra::Vector2;

    fn arm() -> RobotModel {
        let link = |kind, length| PlanarLink {
            kind,
            length,
            angle: 0.0,
            mass: 1.0,
            com: Vector2::new(0.5, 0.0),
            inertia: 0.1,
        };
        planar(
            &[
                link(JointKind::Revolute, 1.0),
                link(JointKind::Prismatic, 0.5),
                link(JointKind::Revolute, 0.8),
            ],
            Vector2::new(0.0, -9.81),
        )
    }

    fn spatial() -> RobotModel {
        use crate::model::build::{dh, DhConvention, DhLink};
        let link = |kind, a: f64, alpha: f64| DhLink {
            kind,
            a,
            alpha,
            d: 0.2,
            theta: 0.1,
            mass: 1.5,
            com: Vector3::new(-0.3, 0.05, 0.1),
            inertia: nalgebra::Matrix3::new(0.2, 0.01, 0.0, 0.01, 0.3, 0.02, 0.0, 0.02, 0.1),
        };
        dh(
            &[
                link(JointKind::Revolute, 0.0, 1.2),
                link(JointKind::Prismatic, 0.7, -0.4),
                link(JointKind::Revolute, 0.5, 0.0),
            ],
            DhConvention::Standard,
            Vector3::new(0.0, 0.0, -9.81),
            Vector3::new(0.1, 0.0, 0.05),
        )
    }

    #[test]
    fn built_ins_refilled_in_place_are_the_bits_of_a_fresh_computation() {
        // M, c, g, p, J and Jdot at a run of states: the slot refilled in its buffer
        // (every state after the first) against a fresh model's first computation, on a
        // planar arm with a prismatic joint and a spatial DH chain.
        let names = ["M", "c", "g", "p", "J", "Jdot"];
        let slots: Vec<BuiltinSlot> = names.iter().map(|s| BuiltinSlot::named(s)).collect();
        for m in [arm(), spatial()] {
            let mut kept = StepModel::new(&m, &slots);
            for k in 0..12 {
                let x = k as f64;
                let q = [0.3 * x - 1.0, (0.7 * x).sin(), 2.0 - 0.4 * x];
                let qd = [(1.3 * x).cos(), 0.2 * x - 1.1, -0.5];
                kept.clear();
                let mut fresh = StepModel::new(&m, &slots);
                for (i, name) in names.iter().enumerate() {
                    let a = kept.value(i, &q, &qd).unwrap().clone();
                    let b = fresh.value(i, &q, &qd).unwrap();
                    let bits = |v: &DMatrix<f64>| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(a.shape(), b.shape(), "{name}");
                    assert_eq!(bits(&a), bits(b), "{name} at state {k}");
                }
            }
        }
    }

    #[test]
    fn jdot_times_qdot_is_the_drift_and_matches_central_differences() {
        // Independent checks: J̇ q̇ = the acceleration of the tip at q̈ = 0 (Newton–Euler
        // kinematics), and J̇ ≈ (J(q + h q̇) − J(q − h q̇)) / 2h, error O(h²) ≈ 1e-8.
        let m = arm();
        let (q, qd) = ([0.3, 0.4, -1.1], [0.7, -0.5, 1.3]);
        let jd = jacobian_dot(&m, &q, &qd, true);
        let drift = jdot_qdot(
            &m,
            &DVector::from_row_slice(&q),
            &DVector::from_row_slice(&qd),
        )
        .0;
        let jq = &jd * DVector::from_row_slice(&qd);
        assert!((jq[0] - drift[0]).abs() < 1e-12 && (jq[1] - drift[1]).abs() < 1e-12);
        let h = 1e-5;
        let at = |s: f64| {
            let x: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + s * h * b).collect();
            jacobian(&m, &DVector::from_vec(x))
                .linear
                .rows(0, 2)
                .into_owned()
        };
        let fd = (at(1.0) - at(-1.0)) / (2.0 * h);
        assert!((&fd - &jd).abs().max() < 1e-8, "{fd} vs {jd}");
    }
}
