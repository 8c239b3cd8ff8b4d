//! The compute pass of `solver = "linear_system"`: the closed loop of the exact model
//! ([`closed_loop`]), its exact analysis (equilibrium, definiteness, Lyapunov, Routh,
//! transfer functions, feedforward: [`analysis`]) and the checks at a numeric instance
//! ([`numeric`]). Plain functions of the model; they never see the file.

pub mod analysis;
pub mod closed_loop;
pub mod instance;
pub mod numeric;
mod rk4;
pub mod stages;
