//! The compute pass of `solver = "simulation"`: the closed loop of the plant and the
//! controller (with its model mismatch) integrated from the initial state.

use super::input::SimulationInput;
use crate::algorithms::closed_loop::{simulate, RobotPlant, SimError, Trajectory};
use crate::algorithms::control::{scaled_model, Controller};

/// Runs the simulation: the plant is `input.model`, the controller's model the same
/// with its masses and inertias × `input.scale`.
pub fn run(input: &SimulationInput) -> Result<Trajectory, SimError> {
    let model = &input.model;
    let ctrl_model = match &input.scale {
        Some(s) => scaled_model(model, s),
        None => model.clone(),
    };
    let mut plant = RobotPlant::new(model.clone());
    let mut controller = Controller::new(ctrl_model, input.law.clone());
    simulate(
        &mut plant,
        &mut controller,
        &input.q0,
        &input.qd0,
        &input.opts,
    )
}
