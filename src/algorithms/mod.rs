//! The course's formulas over a robot model, numeric or exact: they read a
//! [`crate::model::RobotModel`] (or the exact chain of [`crate::model::exact`]) and know
//! nothing about problem files or reports.
//!
//! - [`kinematics`]: forward kinematics, geometric Jacobians, J̇q̇, task Jacobians;
//! - [`dynamics`]: M(q), c(q, q̇), g(q), Newton–Euler inverse dynamics;
//! - [`lagrange`]: the Lagrangian model M, c, g of the exact chain;
//! - [`parametrization`]: the minimal linear parametrization τ = Y a of its terms;
//! - [`trajectory`]: rest-to-rest timing laws and the minimum-time double integrator;
//! - [`control`]: torque control laws (PD, feedback linearization, Cartesian, decomposition);
//! - [`closed_loop`]: the closed-loop simulation of a control law on the robot.

pub mod closed_loop;
pub mod control;
pub mod dynamics;
pub mod kinematics;
pub mod lagrange;
pub mod parametrization;
pub mod trajectory;
