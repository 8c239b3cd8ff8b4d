//! `solve`: the Robotics 2 exercise solver, as a library.
//!
//! Data flows one way: TOML text → [`problem`] (typed, validated) → [`model`] (immutable
//! robot) → [`solvers`] → [`report::Report`] (plain data) → renderers.
pub mod algorithms;
pub mod check;
pub mod error;
pub mod model;
pub mod numerics;
pub mod problem;
pub mod report;
pub mod solvers;
pub mod symbolic;
