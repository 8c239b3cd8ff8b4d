//! `solve`: the Robotics 2 exercise solver, as a library.
//!
//! Data flows one way: TOML text → [`problem`] (typed, validated) → [`model`] (immutable
//! robot) and [`algorithms`] (the course's formulas over it) → [`solvers`] →
//! [`report::Report`] (plain data) → renderers.
//!
//! The layers, lowest first: [`error`], [`numerics`] and [`symbolic`] (the exact core);
//! [`model`]; [`algorithms`]; [`problem`] and [`report`]; [`solvers`]; [`check`]. An import
//! only points down this list (`tests/architecture.rs` checks it).
pub mod algorithms;
pub mod check;
pub mod define;
pub mod error;
pub mod model;
pub mod numerics;
pub mod problem;
pub mod report;
pub mod solvers;
pub mod symbolic;
