//! Closed-loop simulation: the plant `M(q) q̈ + c(q, q̇) + g(q) = τ` under a
//! [`Controller`], integrated by [`Dopri5`] on the state y = (q, q̇). This module owns the
//! loop: the horizon, torque saturation, the stop conditions (time, convergence,
//! singularity of the law) and the history of accepted steps.

use crate::algorithms::control::{decomposition_det, Controller, TorqueLaw};
use crate::algorithms::dynamics::{self, Workspace};
use crate::model::RobotModel;
use crate::numerics::ode::{Dopri5, OdeError, Stats, Tolerances};
use crate::numerics::svd::sigma_min;
use nalgebra::{DMatrix, DVector};
use std::fmt;

/// The robot being controlled: forward dynamics `q̈ = M(q)⁻¹ (τ − c(q, q̇) − g(q))`.
#[derive(Debug, Clone)]
pub struct RobotPlant {
    pub model: RobotModel,
    ws: Workspace,
    mass: DMatrix<f64>,
    bias: Vec<f64>,
    zero: Vec<f64>,
}

impl RobotPlant {
    pub fn new(model: RobotModel) -> Self {
        let n = model.dof();
        RobotPlant {
            ws: Workspace::new(&model),
            mass: DMatrix::zeros(n, n),
            bias: vec![0.0; n],
            zero: vec![0.0; n],
            model,
        }
    }

    /// q̈ into `qdd` (CRBA for M, Newton–Euler with q̈ = 0 for c + g, Cholesky solve).
    /// Returns false if M(q) is not positive definite.
    pub fn acceleration(&mut self, q: &[f64], qd: &[f64], tau: &[f64], qdd: &mut [f64]) -> bool {
        dynamics::mass_matrix_in(&self.model, &mut self.ws, q, &mut self.mass);
        dynamics::rnea_in(
            &self.model,
            &mut self.ws,
            q,
            qd,
            &self.zero,
            &self.model.gravity,
            &mut self.bias,
        );
        let Some(chol) = self.mass.clone().cholesky() else {
            return false;
        };
        let rhs = DVector::from_iterator(tau.len(), tau.iter().zip(&self.bias).map(|(t, b)| t - b));
        let x = chol.solve(&rhs);
        qdd.copy_from_slice(x.as_slice());
        true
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
    /// [`TorqueLaw::errors`] at this state.
    pub error: Vec<f64>,
    /// End-effector position (task laws).
    pub p: Option<Vec<f64>>,
    /// `|det J_r|` (joint-space decomposition).
    pub det: Option<f64>,
    /// σ_min(J) (task laws).
    pub sigma: Option<f64>,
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

/// Evaluates the controller at y = (q, q̇) for the record.
fn sample(controller: &mut Controller, limit: Option<&[f64]>, t: f64, y: &[f64]) -> Sample {
    let n = y.len() / 2;
    let (q, qd) = y.split_at(n);
    let cmd = controller.command(q, qd);
    let (mut tau, task) = match cmd {
        Some(c) => (c.tau.iter().copied().collect::<Vec<_>>(), c.task),
        None => (vec![f64::NAN; n], controller.task(q, qd)),
    };
    let saturated = saturate(&mut tau, limit);
    let error = controller.law.errors(q, task.as_ref());
    let det = match &controller.law {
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
        saturated,
        error,
        p: task.as_ref().map(|t| t.p.iter().copied().collect()),
        det,
        sigma: task.as_ref().map(|t| sigma_min(&t.j)),
    }
}

fn converged(s: &Sample, law: &TorqueLaw, m: usize, tol: f64) -> bool {
    let n = s.q.len();
    law.targets(n, m).iter().all(|t| {
        t.indices
            .iter()
            .map(|&i| s.error[i] * s.error[i])
            .sum::<f64>()
            .sqrt()
            < tol
    }) && s.qd.iter().map(|v| v * v).sum::<f64>().sqrt() < tol
}

/// The right-hand side ẏ = (q̇, q̈) of the closed loop, with its scratch.
struct ClosedLoop<'a> {
    plant: &'a mut RobotPlant,
    controller: &'a mut Controller,
    limit: Option<&'a [f64]>,
    tau: Vec<f64>,
    mass_ok: bool,
}

impl ClosedLoop<'_> {
    fn rhs(&mut self, y: &[f64], dy: &mut [f64]) {
        let n = y.len() / 2;
        let (q, qd) = y.split_at(n);
        match self.controller.command(q, qd) {
            Some(c) => self.tau.copy_from_slice(c.tau.as_slice()),
            None => self.tau.iter_mut().for_each(|x| *x = f64::NAN),
        }
        saturate(&mut self.tau, self.limit);
        dy[..n].copy_from_slice(qd);
        if !self.plant.acceleration(q, qd, &self.tau, &mut dy[n..]) {
            self.mass_ok = false;
            dy.iter_mut().for_each(|x| *x = f64::NAN);
        }
    }
}

/// The law must be defined at the initial state, above the singularity threshold, with
/// a finite torque.
fn check_start(
    controller: &mut Controller,
    first: &Sample,
    y0: &[f64],
    opts: &Options,
) -> Result<(), SimError> {
    let (q, qd) = y0.split_at(y0.len() / 2);
    let defined = controller.command(q, qd).is_some();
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
    match first.tau.iter().position(|x| !x.is_finite()) {
        Some(joint) => Err(SimError::CommandNotFinite { joint }),
        None => Ok(()),
    }
}

/// Runs the closed loop from (q0, q̇0) until the horizon or a stop condition. Every
/// accepted step is recorded, with the torque and the monitors evaluated at it.
pub fn simulate(
    plant: &mut RobotPlant,
    controller: &mut Controller,
    q0: &[f64],
    qd0: &[f64],
    opts: &Options,
) -> Result<Trajectory, SimError> {
    let n = q0.len();
    let m = crate::algorithms::control::task_dim(&controller.model);
    let limit = opts.torque_limit.as_deref();
    let mut y0 = q0.to_vec();
    y0.extend_from_slice(qd0);
    let first = sample(controller, limit, 0.0, &y0);
    check_start(controller, &first, &y0, opts)?;
    let mut cl = ClosedLoop {
        plant,
        controller,
        limit,
        tau: vec![0.0; n],
        mass_ok: true,
    };
    let mut ode = Dopri5::new(
        &mut |_, y, dy| cl.rhs(y, dy),
        0.0,
        &y0,
        opts.tol,
        opts.max_step,
    )
    .map_err(SimError::Ode)?;
    let mut samples = vec![first];
    let mut stop = Stop::Horizon;
    while ode.t < opts.horizon {
        if let Err(e) = ode.step(&mut |_, y, dy| cl.rhs(y, dy), opts.horizon) {
            return Err(if cl.mass_ok {
                SimError::Ode(e)
            } else {
                SimError::MassMatrix
            });
        }
        let s = sample(cl.controller, limit, ode.t, &ode.y);
        let singular = s
            .singularity()
            .is_some_and(|v| v <= opts.singular_threshold);
        let done = opts.stop_at_convergence && converged(&s, &cl.controller.law, m, opts.tolerance);
        samples.push(s);
        if samples.len() > opts.max_steps && ode.t < opts.horizon {
            return Err(SimError::TooManySteps {
                t: ode.t,
                horizon: opts.horizon,
                steps: opts.max_steps,
            });
        }
        if singular {
            stop = Stop::Singularity;
            break;
        }
        if done {
            stop = Stop::Convergence;
            break;
        }
    }
    Ok(Trajectory {
        samples,
        stop,
        stats: ode.stats,
    })
}
