//! The compute pass of `solver = "simulation"`: the closed loop of the plant (with its
//! parameters, contact forces and faults) and the controller (a built-in scheme on the
//! nominal model with its mass mismatch, or a law written in the `[define]` language,
//! evaluated from its compiled form at every stage) integrated from the initial state.

pub use super::input::profile_at;
use super::input::{LawInput, SimulationInput, UserLaw};
use crate::algorithms::closed_loop::{
    simulate, FeedbackLaw, RobotPlant, Sample, SimError, Trajectory,
};
use crate::algorithms::control::{scaled_model, Controller};
use crate::algorithms::dynamics::Workspace;
use crate::define::stepwise::{StepError, StepEval};
use crate::model::RobotModel;

/// Why a run failed.
#[derive(Debug, Clone, PartialEq)]
pub enum RunError {
    Sim(SimError),
    /// A written law (or its reference) failed at a state the run could not avoid.
    Law(Box<StepError>),
}

/// Runs the simulation: the plant is `input.plant` (else `input.model`) with the
/// disturbances; the controller's model is `input.model` with its masses and inertias
/// × `input.scale`.
pub fn run(input: &SimulationInput) -> Result<Trajectory, RunError> {
    let model = &input.model;
    let ctrl_model = match &input.scale {
        Some(s) => scaled_model(model, s),
        None => model.clone(),
    };
    let mut plant = RobotPlant::new(input.plant.clone().unwrap_or_else(|| model.clone()));
    plant.disturbances = input.disturbances.clone();
    let (q0, qd0, opts) = (&input.q0, &input.qd0, &input.opts);
    match &input.law {
        LawInput::Builtin(law) => {
            let mut c = Controller::new(ctrl_model, law.clone());
            simulate(&mut plant, &mut c, q0, qd0, opts).map_err(RunError::Sim)
        }
        LawInput::User(law) => {
            let mut c = UserController::new(law, &ctrl_model);
            let out = simulate(&mut plant, &mut c, q0, qd0, opts);
            match (out, c.failure) {
                (Err(_), Some(f)) => Err(RunError::Law(Box::new(f))),
                (out, _) => out.map_err(RunError::Sim),
            }
        }
    }
}

/// A written law over the controller's model: its compiled program evaluated once per
/// state (built-ins and definitions memoized at that state).
pub struct UserController<'a> {
    law: &'a UserLaw,
    eval: StepEval<'a>,
    /// The law's states z at the current state (the layout of `law.states`).
    z: Vec<f64>,
    /// The first failure of the law, kept to explain a run that stops.
    pub failure: Option<StepError>,
    /// The state (t, q, q̇, z) the program was last moved to, bit for bit: an accepted
    /// step's record is taken at the integrator's last stage, and the values the
    /// program keeps for that state serve it again.
    at_state: StateKey,
}

/// A state (t, q, q̇, z) compared bit for bit.
#[derive(Debug, Clone, PartialEq)]
struct StateKey(Vec<u64>);

impl StateKey {
    /// Refills `self` with (t, q, q̇, z); whether it changed (the empty key matches no
    /// state).
    fn update(&mut self, t: f64, parts: [&[f64]; 3]) -> bool {
        let len = 1 + parts.iter().map(|p| p.len()).sum::<usize>();
        let bits = std::iter::once(t).chain(parts.into_iter().flatten().copied());
        let same = self.0.len() == len
            && self
                .0
                .iter()
                .zip(bits.clone())
                .all(|(a, b)| *a == b.to_bits());
        if !same {
            self.0.clear();
            self.0.extend(bits.map(f64::to_bits));
        }
        !same
    }
}

impl<'a> UserController<'a> {
    pub fn new(law: &'a UserLaw, model: &'a crate::model::RobotModel) -> Self {
        UserController {
            eval: law.program.evaluator(model),
            z: law.states.iter().flat_map(|s| s.initial.clone()).collect(),
            law,
            failure: None,
            at_state: StateKey(Vec::new()),
        }
    }

    /// Moves the program to (t, q, q̇, z), with the profile's values when it has one
    /// (nothing to do when it is there already).
    fn at(&mut self, t: f64, q: &[f64], qd: &[f64]) {
        if !self.at_state.update(t, [q, qd, &self.z]) {
            return;
        }
        self.eval.set_state(t, q, qd);
        if let Some(p) = &self.law.profile {
            for (i, v) in profile_at(p, t).into_iter().enumerate() {
                self.eval.set_input(i, &v);
            }
        }
        let mut at = 0;
        for s in &self.law.states {
            let k = s.initial.len();
            self.eval.set_input(s.input, &self.z[at..at + k]);
            at += k;
        }
    }

    /// Entry `i` at the current state as numbers, recording the first failure.
    fn value(&mut self, i: usize) -> Option<Vec<f64>> {
        match self.eval.get(i) {
            Ok(m) => Some(m.to_vec()),
            Err(e) => {
                self.failure.get_or_insert(e);
                None
            }
        }
    }

    /// Entry `i` at the current state copied into `out` (its length), recording the
    /// first failure; false where it fails.
    fn value_into(&mut self, i: usize, out: &mut [f64]) -> bool {
        match self.eval.get(i) {
            Ok(m) => {
                out.copy_from_slice(m);
                true
            }
            Err(e) => {
                self.failure.get_or_insert(e);
                false
            }
        }
    }

    /// `reference − actual` for the entry `i` (q_d or qdot_d), empty without it.
    fn tracking_error(&mut self, i: Option<usize>, x: &[f64]) -> Vec<f64> {
        let Some(v) = i.and_then(|i| self.value(i)) else {
            return Vec::new();
        };
        v.iter().zip(x).map(|(d, a)| d - a).collect()
    }
}

impl FeedbackLaw for UserController<'_> {
    fn torque(&mut self, t: f64, q: &[f64], qd: &[f64], tau: &mut [f64]) -> bool {
        self.at(t, q, qd);
        self.value_into(self.law.tau, tau)
    }

    fn observe(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Sample {
        self.at(t, q, qd);
        let tau = self
            .value(self.law.tau)
            .unwrap_or_else(|| vec![f64::NAN; q.len()]);
        Sample {
            t,
            q: q.to_vec(),
            qd: qd.to_vec(),
            tau,
            saturated: false,
            error: match self.law.error {
                Some(i) => self.value(i).unwrap_or_default(),
                None => self.tracking_error(self.law.q_d, q),
            },
            error_rate: match (self.law.error, self.law.error_rate) {
                (_, Some(i)) => self.value(i).unwrap_or_default(),
                (Some(_), None) => Vec::new(),
                (None, None) => self.tracking_error(self.law.qdot_d, qd),
            },
            tau_ext: Vec::new(),
            p: None,
            det: None,
            sigma: None,
            states: Vec::new(),
            state_rates: Vec::new(),
        }
    }

    fn initial_states(&self) -> Vec<f64> {
        self.law
            .states
            .iter()
            .flat_map(|s| s.initial.clone())
            .collect()
    }

    fn set_states(&mut self, z: &[f64]) {
        self.z.copy_from_slice(z);
    }

    fn dynamics_workspace(&self) -> Option<(&RobotModel, &Workspace)> {
        self.eval.dynamics_workspace()
    }

    /// Each state's rate at the current state, in the layout of z.
    fn state_rates(&mut self, dz: &mut [f64]) -> bool {
        let mut at = 0;
        for s in &self.law.states {
            let k = s.initial.len();
            if !self.value_into(s.rate, &mut dz[at..at + k]) {
                return false;
            }
            at += k;
        }
        true
    }

    /// ‖e‖ and ‖ė‖ (‖q̇‖ without a reference velocity) within `tol`.
    fn converged(&self, s: &Sample, tol: f64) -> bool {
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let rate = if s.error_rate.is_empty() {
            &s.qd
        } else {
            &s.error_rate
        };
        norm(&s.error) < tol && norm(rate) < tol
    }
}
