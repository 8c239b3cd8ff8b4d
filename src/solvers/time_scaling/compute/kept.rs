//! The samples a motion's refinements have evaluated, kept for the next refinement that
//! asks for the same instant.
//!
//! The refinements of one motion (each joint's gravity peak, the binding, each joint's
//! torque peak) run golden-section searches over the same grid intervals, and a search
//! that keeps moving the same way evaluates the same instants as the one before. A sample
//! is a function of (piece, τ) alone while the grid is fixed: on a joint-space line it
//! needs no seed, on a Cartesian path its inverse kinematics starts from the nearest grid
//! sample, itself a function of τ; the shortcuts of the Newton–Euler passes give the
//! general passes' numbers. So a kept sample is, bit for bit, what a fresh one would
//! be, in every part its [`Need`] computed; g(q) is computed for either need, so a
//! sample kept with all parts also serves an objective of g(q) alone.

use super::motion::{GridSample, Need};
use std::collections::HashMap;

/// A kept sample, with whether its parts are finite (the test of
/// [`GridSample::non_finite_part`] under its need and under g(q) alone).
struct Kept {
    sample: GridSample,
    need: Need,
    finite_all: bool,
    finite_gravity: bool,
}

/// The kept samples of one motion, by (piece, bits of τ); `None` where the path could
/// not be followed.
#[derive(Default)]
pub struct KeptSamples {
    by_instant: HashMap<(usize, u64), Option<Kept>>,
}

/// What a lookup found at an instant.
pub enum Found<'a> {
    /// The sample, finite in the parts `need` reads.
    Finite(&'a GridSample),
    /// No sample (the path cannot be followed there) or one not finite for `need`.
    Nothing,
    /// Not kept for `need`: to be computed.
    Missing,
}

impl KeptSamples {
    /// The kept sample at (piece, τ) for an objective that reads the parts of `need`.
    pub fn find(&self, piece: usize, tau: f64, need: Need) -> Found<'_> {
        match self.by_instant.get(&(piece, tau.to_bits())) {
            None => Found::Missing,
            Some(None) => Found::Nothing,
            Some(Some(k)) => match (need, k.need) {
                (Need::All, Need::Gravity) => Found::Missing,
                (Need::All, Need::All) if k.finite_all => Found::Finite(&k.sample),
                (Need::Gravity, _) if k.finite_gravity => Found::Finite(&k.sample),
                _ => Found::Nothing,
            },
        }
    }

    /// Keeps the sample computed at (piece, τ) for `need` (`None`: the path cannot be
    /// followed there).
    pub fn keep(&mut self, piece: usize, tau: f64, need: Need, sample: Option<GridSample>) {
        let kept = sample.map(|sample| {
            let finite = |v: &nalgebra::DVector<f64>| v.iter().all(|x| x.is_finite());
            let finite_gravity = [&sample.q, &sample.qp, &sample.qpp, &sample.gravity]
                .into_iter()
                .all(finite);
            let finite_all = finite_gravity && finite(&sample.inertial) && finite(&sample.velocity);
            Kept {
                sample,
                need,
                finite_all,
                finite_gravity,
            }
        });
        self.by_instant.insert((piece, tau.to_bits()), kept);
    }
}
