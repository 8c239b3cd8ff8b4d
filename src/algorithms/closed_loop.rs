//! Closed-loop simulation: the plant `M(q) q̈ + c(q, q̇) + g(q) = τ` under a
//! [`Controller`] (or any [`FeedbackLaw`]), integrated by [`Dopri5`] on the state
//! y = (q, q̇, z), z the law's own states (an adaptive law's parameter estimate â with
//! its update ż; empty for a static law). This module owns the loop: the horizon,
//! torque saturation, the stop conditions (time, convergence, singularity of the law)
//! and the history of accepted steps.

use crate::algorithms::control::{decomposition_det, Controller, TorqueLaw};
use crate::algorithms::dynamics::{self, Workspace};
use crate::algorithms::kinematics::ChainState;
use crate::model::{JointKind, RobotModel};
use crate::numerics::ode::{Dopri5, OdeError, Stats, Tolerances};
use crate::numerics::svd::sigma_min;
use nalgebra::{DMatrix, DVector, DVectorViewMut, Vector3};
use std::fmt;

/// The robot being controlled: forward dynamics `q̈ = M(q)⁻¹ (τ + τ_ext − c(q, q̇) − g(q))`.
#[derive(Debug, Clone)]
pub struct RobotPlant {
    pub model: RobotModel,
    /// External torques acting from given times (a contact force, an actuator fault).
    pub disturbances: Vec<Disturbance>,
    /// How many of the disturbances' switching times the run has passed (set by the
    /// loop at each event, so that a step never straddles a switch).
    phase: usize,
    ws: Workspace,
    mass: DMatrix<f64>,
    bias: Vec<f64>,
    zero: Vec<f64>,
    ext: Vec<f64>,
    /// Forward kinematics at the last contact point's q (allocated on first use).
    chain: Option<ChainState>,
}

/// What acts on the plant besides the commanded torque.
#[derive(Debug, Clone, PartialEq)]
pub enum External {
    /// A force F [N] (base frame, m = 2 planar or 3 entries) at a point of body `link`
    /// (0-based) given in that body's frame [m]: τ_ext = J_k(q)ᵀ F.
    Force {
        link: usize,
        point: Vector3<f64>,
        force: Vec<f64>,
    },
    /// A torque added to the command on every joint [N·m | N] (an actuator fault).
    Torque(Vec<f64>),
}

/// One external action, on while `from ≤ t < until` [s].
#[derive(Debug, Clone, PartialEq)]
pub struct Disturbance {
    pub what: External,
    pub from: f64,
    pub until: f64,
}

impl RobotPlant {
    pub fn new(model: RobotModel) -> Self {
        let n = model.dof();
        RobotPlant {
            disturbances: Vec::new(),
            phase: 0,
            ws: Workspace::new(&model),
            mass: DMatrix::zeros(n, n),
            bias: vec![0.0; n],
            zero: vec![0.0; n],
            ext: vec![0.0; n],
            chain: None,
            model,
        }
    }

    /// The times at which a disturbance switches on or off, ascending, each once.
    pub fn events(&self) -> Vec<f64> {
        let mut t: Vec<f64> = self
            .disturbances
            .iter()
            .flat_map(|d| [d.from, d.until])
            .filter(|t| t.is_finite() && *t > 0.0)
            .collect();
        t.sort_by(f64::total_cmp);
        t.dedup();
        t
    }

    /// τ_ext at q in the current phase (`t_switch` = the events, ascending).
    pub fn external(&mut self, q: &[f64], t_switch: &[f64]) -> &[f64] {
        self.ext.iter_mut().for_each(|x| *x = 0.0);
        // The phase's representative time: after the last switch passed.
        let t = match self.phase {
            0 => 0.0,
            k => t_switch[k - 1],
        };
        for d in &self.disturbances {
            if !(d.from <= t && t < d.until) {
                continue;
            }
            match &d.what {
                External::Torque(v) => self.ext.iter_mut().zip(v).for_each(|(e, x)| *e += x),
                External::Force { link, point, force } => {
                    // jacobian_point, over the plant's own forward-kinematics buffers.
                    let st = self.chain.get_or_insert_with(|| {
                        ChainState::new(&self.model, &DVector::from_column_slice(q))
                    });
                    st.update_turns(&self.model, q, self.ws.turns_at(q));
                    let x = st.frames[*link].apply(point);
                    for (i, e) in self.ext.iter_mut().enumerate() {
                        let col = linear_column(st, &self.model, *link, &x, i);
                        *e += (0..force.len()).map(|r| col[r] * force[r]).sum::<f64>();
                    }
                }
            }
        }
        &self.ext
    }

    /// The joint transforms at q: taken from `shared` when it holds them (see
    /// [`RobotPlant::acceleration_sharing`]), else computed (nothing done when the
    /// plant's workspace is at q already).
    fn set_transforms(&mut self, q: &[f64], shared: Option<&Workspace>) {
        if !shared.is_some_and(|w| self.ws.adopt_transforms(w, q)) {
            self.ws.set_transforms(&self.model, q);
        }
    }

    /// q̈ into `qdd` (CRBA for M, Newton–Euler with q̈ = 0 for c + g, both from one pass
    /// of the joint transforms at q; Cholesky solve in place). Allocates nothing.
    /// Returns false if M(q) is not positive definite.
    pub fn acceleration(&mut self, q: &[f64], qd: &[f64], tau: &[f64], qdd: &mut [f64]) -> bool {
        self.acceleration_sharing(q, qd, tau, qdd, None)
    }

    /// [`RobotPlant::acceleration`], the joint transforms at q taken from `shared` when
    /// it holds them (the workspace of a model whose joints are, bit for bit, the
    /// plant's: [`dynamics::same_joints`]); the same numbers.
    pub fn acceleration_sharing(
        &mut self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        qdd: &mut [f64],
        shared: Option<&Workspace>,
    ) -> bool {
        self.set_transforms(q, shared);
        dynamics::mass_matrix_at(&self.model, &mut self.ws, &mut self.mass);
        dynamics::rnea_at(
            &self.model,
            &mut self.ws,
            qd,
            &self.zero,
            &self.model.gravity,
            &mut self.bias,
        );
        // The factor overwrites M's storage, which the next call refills entirely.
        let n = tau.len();
        let mass = std::mem::replace(&mut self.mass, DMatrix::zeros(0, 0));
        let Some(chol) = mass.cholesky() else {
            self.mass = DMatrix::zeros(n, n);
            return false;
        };
        for ((x, t), b) in qdd.iter_mut().zip(tau).zip(&self.bias) {
            *x = t - b;
        }
        chol.solve_mut(&mut DVectorViewMut::from_slice(qdd, n));
        self.mass = chol.unpack_dirty();
        true
    }
}

/// Column `i` of the linear part of
/// [`jacobian_at`](crate::algorithms::kinematics::jacobian_at)`(st, model, body, x)`, the same
/// numbers without the matrices: revolute `z_i × (x − o_i)`, prismatic `z_i`, zero for
/// `i > body`.
fn linear_column(
    st: &ChainState,
    model: &RobotModel,
    body: usize,
    x: &Vector3<f64>,
    i: usize,
) -> Vector3<f64> {
    if i > body {
        return Vector3::zeros();
    }
    let z = st.axes[i];
    match model.joints[i].kind {
        JointKind::Revolute => z.cross(&(x - st.origins[i])),
        JointKind::Prismatic => z,
    }
}

/// How to run a simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Final time [s].
    pub horizon: f64,
    pub tol: Tolerances,
    /// Largest integrator step [s].
    pub max_step: f64,
    /// |τ_i| ≤ limit_i [N·m | N], applied to the command before the plant.
    pub torque_limit: Option<Vec<f64>>,
    /// A target counts as reached when its error norm is below this (and stays so).
    pub tolerance: f64,
    /// Stop once every target error and ‖q̇‖ are below `tolerance`.
    pub stop_at_convergence: bool,
    /// Stop when the law's singularity measure (|det J_r| or σ_min(J)) falls below this.
    pub singular_threshold: f64,
    /// Most accepted integrator steps ([`MAX_STEPS`] from problem files): a horizon
    /// that needs more is an error, not an endless run.
    pub max_steps: usize,
}

/// Why the simulation ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    Horizon,
    Convergence,
    Singularity,
}

impl Stop {
    pub fn name(self) -> &'static str {
        match self {
            Stop::Horizon => "horizon",
            Stop::Convergence => "convergence",
            Stop::Singularity => "singularity",
        }
    }
}

/// The state and everything monitored at one accepted step.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub t: f64,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    /// The torque applied to the plant (after saturation).
    pub tau: Vec<f64>,
    /// Whether some joint was saturated.
    pub saturated: bool,
    /// The law's regulated errors at this state ([`TorqueLaw::errors`]).
    pub error: Vec<f64>,
    /// Their rates, where the law tracks a trajectory (q̇_d − q̇); empty otherwise.
    pub error_rate: Vec<f64>,
    /// τ_ext acting on the plant (contact, fault); empty without disturbances.
    pub tau_ext: Vec<f64>,
    /// End-effector position (task laws).
    pub p: Option<Vec<f64>>,
    /// `|det J_r|` (joint-space decomposition).
    pub det: Option<f64>,
    /// σ_min(J) (task laws).
    pub sigma: Option<f64>,
    /// The law's own states z and their rates ż at this step (empty without states).
    pub states: Vec<f64>,
    pub state_rates: Vec<f64>,
}

impl Sample {
    /// The law's singularity measure: |det J_r| for the decomposition, σ_min(J) for the
    /// other task laws.
    pub fn singularity(&self) -> Option<f64> {
        self.det.or(self.sigma)
    }
}

/// A finished run.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// The initial state, then every accepted step.
    pub samples: Vec<Sample>,
    pub stop: Stop,
    pub stats: Stats,
}

/// A run that could not start or go on.
#[derive(Debug, Clone, PartialEq)]
pub enum SimError {
    /// The law is singular (or below the threshold) at the initial state.
    SingularAtStart {
        measure: &'static str,
        value: f64,
    },
    /// M(q) of the plant is not positive definite.
    MassMatrix,
    Ode(OdeError),
    /// The horizon needs more than `Options::max_steps` integrator steps.
    TooManySteps {
        t: f64,
        horizon: f64,
        steps: usize,
    },
    /// The law is defined at the initial state but its torque on `joint` (0-based) is
    /// beyond the range of f64.
    CommandNotFinite {
        joint: usize,
    },
    /// The rate of the law's state entry `index` (0-based) is not finite at the initial
    /// state.
    StateRateNotFinite {
        index: usize,
    },
}

/// The most accepted integrator steps a problem file's simulation takes (each is stored
/// as a sample; the shipped 10–20 s runs take under 1000): a horizon that needs more
/// (say 1e300 s, which ran for ever) is refused. 50 000 steps of the 3R arm take about
/// 2 s and 25 MB.
pub const MAX_STEPS: usize = 50_000;

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::SingularAtStart { measure, value } if value.is_finite() => write!(
                f,
                "the control law is singular at the initial state: {measure} = {value:.3e}"
            ),
            SimError::SingularAtStart { measure, .. } => write!(
                f,
                "the control law is undefined at the initial state: {measure} is beyond the \
                 range of f64 numbers"
            ),
            SimError::MassMatrix => write!(f, "the plant's M(q) is not positive definite"),
            SimError::Ode(e) => write!(f, "{e}"),
            SimError::TooManySteps { t, horizon, steps } => write!(
                f,
                "the simulation reached only t = {t:.6e} s of the horizon {horizon:e} s in \
                 {steps} integrator steps"
            ),
            SimError::CommandNotFinite { joint } => write!(
                f,
                "the commanded torque of joint {} at the initial state is beyond the range of f64 numbers",
                joint + 1
            ),
            SimError::StateRateNotFinite { index } => write!(
                f,
                "the rate of the controller state's entry {} at the initial state is not a finite number",
                index + 1
            ),
        }
    }
}

impl std::error::Error for SimError {}

/// Torque applied to the plant: the command clamped to ±limit.
fn saturate(tau: &mut [f64], limit: Option<&[f64]>) -> bool {
    let mut hit = false;
    if let Some(l) = limit {
        for (t, l) in tau.iter_mut().zip(l) {
            if t.abs() > *l {
                *t = t.signum() * l;
                hit = true;
            }
        }
    }
    hit
}

/// A control law as the closed loop sees it: the torque at a state, and what is
/// recorded at each accepted step.
pub trait FeedbackLaw {
    /// τ(t, q, q̇) into `tau` (before saturation); false where the law is undefined.
    fn torque(&mut self, t: f64, q: &[f64], qd: &[f64], tau: &mut [f64]) -> bool;
    /// The record of the state (its `tau` before saturation, NaN where undefined;
    /// `t_ext` left empty: the loop fills it).
    fn observe(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Sample;
    /// Whether every target is within `tol` at the sample (for `stop_at_convergence`).
    fn converged(&self, s: &Sample, tol: f64) -> bool;
    /// z(0), the law's own states (none by default).
    fn initial_states(&self) -> Vec<f64> {
        Vec::new()
    }
    /// Sets z before the next [`FeedbackLaw::torque`] or [`FeedbackLaw::observe`].
    fn set_states(&mut self, z: &[f64]) {
        let _ = z;
    }
    /// ż at the state of the last `torque` or `observe` into `dz`; false where
    /// undefined.
    fn state_rates(&mut self, dz: &mut [f64]) -> bool {
        let _ = dz;
        true
    }
    /// The law's model and its dynamics workspace (with the joint transforms of the
    /// last q it computed dynamics at), for the plant to take the transforms from
    /// when its joints are the same; none by default.
    fn dynamics_workspace(&self) -> Option<(&RobotModel, &Workspace)> {
        None
    }
}

impl FeedbackLaw for Controller {
    fn torque(&mut self, _t: f64, q: &[f64], qd: &[f64], tau: &mut [f64]) -> bool {
        match self.command_at(q, qd) {
            Some(c) => {
                tau.copy_from_slice(c.tau.as_slice());
                true
            }
            None => false,
        }
    }

    fn observe(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Sample {
        let n = q.len();
        let (tau, task) = match self.command_at(q, qd) {
            Some(c) => (c.tau.iter().copied().collect::<Vec<_>>(), c.task.clone()),
            None => (vec![f64::NAN; n], self.task(q, qd)),
        };
        let error = self.law.errors(q, task.as_ref());
        let det = match &self.law {
            TorqueLaw::JointDecomposition { joint, .. } => {
                task.as_ref().map(|t| decomposition_det(&t.j, *joint).abs())
            }
            _ => None,
        };
        Sample {
            t,
            q: q.to_vec(),
            qd: qd.to_vec(),
            tau,
            saturated: false,
            error,
            error_rate: Vec::new(),
            tau_ext: Vec::new(),
            p: task.as_ref().map(|t| t.p.iter().copied().collect()),
            det,
            sigma: task.as_ref().map(|t| sigma_min(&t.j)),
            states: Vec::new(),
            state_rates: Vec::new(),
        }
    }

    fn dynamics_workspace(&self) -> Option<(&RobotModel, &Workspace)> {
        Some((&self.model, self.workspace()))
    }

    fn converged(&self, s: &Sample, tol: f64) -> bool {
        let m = crate::algorithms::control::task_dim(&self.model);
        let n = s.q.len();
        self.law.targets(n, m).iter().all(|t| {
            t.indices
                .iter()
                .map(|&i| s.error[i] * s.error[i])
                .sum::<f64>()
                .sqrt()
                < tol
        }) && s.qd.iter().map(|v| v * v).sum::<f64>().sqrt() < tol
    }
}

/// The right-hand side ẏ = (q̇, q̈, ż) of the closed loop, with its scratch.
struct ClosedLoop<'a, L> {
    /// Joints n: y = (q, q̇, z) with q and q̇ of length n.
    n: usize,
    plant: &'a mut RobotPlant,
    controller: &'a mut L,
    limit: Option<&'a [f64]>,
    /// The plant's switching times.
    events: Vec<f64>,
    tau: Vec<f64>,
    mass_ok: bool,
    /// Whether the law's model has the plant's joints bit for bit (so the plant takes
    /// the law's joint transforms at the same q).
    share: bool,
}

impl<L: FeedbackLaw> ClosedLoop<'_, L> {
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        let n = self.n;
        let (q, qd, z) = (&y[..n], &y[n..2 * n], &y[2 * n..]);
        self.controller.set_states(z);
        if !self.controller.torque(t, q, qd, &mut self.tau) {
            self.tau.iter_mut().for_each(|x| *x = f64::NAN);
        }
        if !z.is_empty() && !self.controller.state_rates(&mut dy[2 * n..]) {
            dy[2 * n..].iter_mut().for_each(|x| *x = f64::NAN);
        }
        saturate(&mut self.tau, self.limit);
        let shared = match self.share {
            true => self.controller.dynamics_workspace().map(|(_, w)| w),
            false => None,
        };
        if !self.plant.disturbances.is_empty() {
            // The transforms first: the contact's kinematics takes their sin/cos.
            self.plant.set_transforms(q, shared);
            let ext = self.plant.external(q, &self.events);
            self.tau.iter_mut().zip(ext).for_each(|(a, e)| *a += e);
        }
        dy[..n].copy_from_slice(qd);
        let qdd = &mut dy[n..2 * n];
        if !self
            .plant
            .acceleration_sharing(q, qd, &self.tau, qdd, shared)
        {
            self.mass_ok = false;
            dy.iter_mut().for_each(|x| *x = f64::NAN);
        }
    }

    /// The record of an accepted step: the law's, with the saturation, τ_ext and the
    /// law's states with their rates.
    fn sample(&mut self, t: f64, y: &[f64]) -> Sample {
        let n = self.n;
        let (q, qd, z) = (&y[..n], &y[n..2 * n], &y[2 * n..]);
        self.controller.set_states(z);
        let mut s = self.controller.observe(t, q, qd);
        if !z.is_empty() {
            s.states = z.to_vec();
            s.state_rates = vec![0.0; z.len()];
            if !self.controller.state_rates(&mut s.state_rates) {
                s.state_rates.iter_mut().for_each(|x| *x = f64::NAN);
            }
        }
        s.saturated = saturate(&mut s.tau, self.limit);
        if !self.plant.disturbances.is_empty() {
            s.tau_ext = self.plant.external(q, &self.events).to_vec();
        }
        s
    }
}

/// The law must be defined at the initial state, above the singularity threshold, with
/// a finite torque.
fn check_start<L: FeedbackLaw>(
    controller: &mut L,
    first: &Sample,
    y0: &[f64],
    opts: &Options,
) -> Result<(), SimError> {
    let n = first.q.len();
    let (q, qd) = (&y0[..n], &y0[n..2 * n]);
    let mut tau = vec![0.0; n];
    controller.set_states(&y0[2 * n..]);
    let defined = controller.torque(0.0, q, qd, &mut tau);
    if let Some(v) = first.singularity() {
        if v <= opts.singular_threshold || !defined {
            return Err(SimError::SingularAtStart {
                measure: if first.det.is_some() {
                    "|det J12|"
                } else {
                    "σ_min(J)"
                },
                value: v,
            });
        }
    }
    if let Some(joint) = first.tau.iter().position(|x| !x.is_finite()) {
        return Err(SimError::CommandNotFinite { joint });
    }
    match first.state_rates.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(SimError::StateRateNotFinite { index }),
        None => Ok(()),
    }
}

/// Runs the closed loop from (q0, q̇0) and the law's z(0) until the horizon or a stop
/// condition. Every accepted step is recorded, with the torque and the monitors
/// evaluated at it. The
/// integrator lands on every switching time of the plant's disturbances and restarts
/// its derivative there, so that no step straddles a jump of τ_ext.
pub fn simulate<L: FeedbackLaw>(
    plant: &mut RobotPlant,
    controller: &mut L,
    q0: &[f64],
    qd0: &[f64],
    opts: &Options,
) -> Result<Trajectory, SimError> {
    let n = q0.len();
    let mut y0 = q0.to_vec();
    y0.extend_from_slice(qd0);
    y0.extend(controller.initial_states());
    plant.phase = 0;
    let events = plant.events();
    let share = controller
        .dynamics_workspace()
        .is_some_and(|(m, _)| dynamics::same_joints(m, &plant.model));
    let mut cl = ClosedLoop {
        n,
        plant,
        controller,
        limit: opts.torque_limit.as_deref(),
        events,
        tau: vec![0.0; n],
        mass_ok: true,
        share,
    };
    let first = cl.sample(0.0, &y0);
    check_start(cl.controller, &first, &y0, opts)?;
    let mut ode = Dopri5::new(
        &mut |t, y, dy| cl.rhs(t, y, dy),
        0.0,
        &y0,
        opts.tol,
        opts.max_step,
    )
    .map_err(SimError::Ode)?;
    let mut samples = Vec::with_capacity(history_capacity(opts));
    samples.push(first);
    let stop = run_steps(&mut cl, &mut ode, &mut samples, opts)?;
    Ok(Trajectory {
        samples,
        stop,
        stats: ode.stats,
    })
}

/// Samples to reserve for a run: steps are at most `max_step` long, so the run to the
/// horizon takes at least horizon / max_step of them (within the step budget), plus
/// the initial state; at most 4096 (about 1 MB) for a run that stops early at
/// convergence.
fn history_capacity(opts: &Options) -> usize {
    const RESERVED: usize = 4096;
    let least = (opts.horizon / opts.max_step).ceil();
    match least.is_finite() && least > 0.0 {
        true => (least as usize).min(opts.max_steps).min(RESERVED) + 1,
        false => 1,
    }
}

/// The step loop of [`simulate`]: one accepted step per sample, to the horizon, the
/// step budget or a stop condition.
fn run_steps<L: FeedbackLaw>(
    cl: &mut ClosedLoop<'_, L>,
    ode: &mut Dopri5,
    samples: &mut Vec<Sample>,
    opts: &Options,
) -> Result<Stop, SimError> {
    while ode.t < opts.horizon {
        let phase = cl.plant.phase;
        let t_end = cl
            .events
            .get(phase)
            .map_or(opts.horizon, |e| e.min(opts.horizon));
        if let Err(e) = ode.step(&mut |t, y, dy| cl.rhs(t, y, dy), t_end) {
            return Err(if cl.mass_ok {
                SimError::Ode(e)
            } else {
                SimError::MassMatrix
            });
        }
        if ode.t == t_end && phase < cl.events.len() && t_end < opts.horizon {
            // A switch: the derivative after it (FSAL holds the one before).
            cl.plant.phase += 1;
            let (t, y) = (ode.t, ode.y.clone());
            cl.rhs(t, &y, &mut ode.dy);
            ode.stats.evaluations += 1;
        }
        let s = cl.sample(ode.t, &ode.y);
        let singular = s
            .singularity()
            .is_some_and(|v| v <= opts.singular_threshold);
        let done = opts.stop_at_convergence && cl.controller.converged(&s, opts.tolerance);
        samples.push(s);
        if samples.len() > opts.max_steps && ode.t < opts.horizon {
            return Err(SimError::TooManySteps {
                t: ode.t,
                horizon: opts.horizon,
                steps: opts.max_steps,
            });
        }
        if singular {
            return Ok(Stop::Singularity);
        }
        if done {
            return Ok(Stop::Convergence);
        }
    }
    Ok(Stop::Horizon)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algorithms::dynamics::tests::{random_robot, uniform};
    use crate::algorithms::kinematics::jacobian_at;

    /// A law that keeps its workspace to itself: the plant sets its own transforms.
    struct Private(Controller);

    impl FeedbackLaw for Private {
        fn torque(&mut self, t: f64, q: &[f64], qd: &[f64], tau: &mut [f64]) -> bool {
            self.0.torque(t, q, qd, tau)
        }
        fn observe(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Sample {
            self.0.observe(t, q, qd)
        }
        fn converged(&self, s: &Sample, tol: f64) -> bool {
            self.0.converged(s, tol)
        }
    }

    /// The plant on the law's transforms runs the trajectory of the plant on its own,
    /// bit for bit (every sample's Debug text, which prints every f64 exactly), under
    /// computed torque and PD + gravity on 20 random robots with a heavier plant.
    #[test]
    fn shared_transforms_leave_the_trajectory_unchanged() {
        let mut next = uniform(0x1234_5678_9abc_def1);
        let opts = Options {
            horizon: 0.5,
            tol: Tolerances {
                rtol: 1e-8,
                atol: 1e-11,
            },
            max_step: 0.02,
            torque_limit: None,
            tolerance: 1e-6,
            stop_at_convergence: false,
            singular_threshold: 1e-6,
            max_steps: 5000,
        };
        let mut shared = 0;
        for k in 0..20 {
            let model = random_robot(&mut next);
            let n = model.dof();
            let q0: Vec<f64> = (0..n).map(|_| 2.0 * next() - 1.0).collect();
            let q_d = DVector::from_fn(n, |_, _| 2.0 * next() - 1.0);
            let (kp, kd) = (
                DMatrix::identity(n, n) * 25.0,
                DMatrix::identity(n, n) * 10.0,
            );
            let law = match k % 2 {
                0 => TorqueLaw::ComputedTorque { q_d, kp, kd },
                _ => TorqueLaw::PdGravity { q_d, kp, kd },
            };
            let scale = vec![1.2; n];
            let heavy = crate::algorithms::control::scaled_model(&model, &scale);
            let run = |private: bool| {
                let mut plant = RobotPlant::new(heavy.clone());
                let c = Controller::new(model.clone(), law.clone());
                let qd0 = vec![0.0; n];
                let out = match private {
                    true => simulate(&mut plant, &mut Private(c), &q0, &qd0, &opts),
                    false => simulate(&mut plant, &mut { c }, &q0, &qd0, &opts),
                };
                format!("{out:?}")
            };
            let (a, b) = (run(false), run(true));
            assert_eq!(a, b, "robot {k}");
            shared += usize::from(a.contains("samples"));
        }
        assert!(shared > 10, "{shared} runs went through");
    }

    /// [`linear_column`] is the linear part of jacobian_at, bit for bit, on 1 000 random
    /// planar and DH robots, states, bodies and points.
    #[test]
    fn linear_columns_are_the_jacobians_bits() {
        let mut next = uniform(0x9e37_79b9_7f4a_7c15);
        for _ in 0..1000 {
            let model = random_robot(&mut next);
            let n = model.dof();
            let q: Vec<f64> = (0..n).map(|_| 6.0 * next() - 3.0).collect();
            let st = ChainState::new(&model, &DVector::from_vec(q));
            let body = ((next() * n as f64) as usize).min(n - 1);
            let point = Vector3::new(next() - 0.5, next() - 0.5, next() - 0.5);
            let x = st.frames[body].apply(&point);
            let j = jacobian_at(&st, &model, body, &x);
            for i in 0..n {
                let col = linear_column(&st, &model, body, &x, i);
                for r in 0..3 {
                    assert_eq!(col[r].to_bits(), j.linear[(r, i)].to_bits());
                }
            }
        }
    }
}
