//! The course's formulas over a robot model, numeric or exact: they read a
//! [`crate::model::RobotModel`] (or the symbolic chain) and know nothing about problem
//! files or reports.
//!
//! - [`kinematics`]: forward kinematics, geometric Jacobians, J̇q̇, task Jacobians;
//! - [`dynamics`]: M(q), c(q, q̇), g(q), Newton–Euler inverse dynamics;
//! - [`lagrange`]: the exact chain and its Lagrangian model M, c, g;
//! - [`trajectory`]: rest-to-rest timing laws and the minimum-time double integrator;
//! - [`control`]: torque control laws (PD, feedback linearization, Cartesian, decomposition);
//! - [`closed_loop`]: the closed-loop simulation of a control law on the robot;
//! - [`residual`]: the momentum and energy residuals of a simulated contact or fault.

pub mod closed_loop;
pub mod control;
pub mod dynamics;
pub mod kinematics;
pub mod lagrange;
pub mod residual;
pub mod trajectory;
