//! The samples of one motion computed off its grid, by instant (piece, τ bits): the
//! golden-section searches of the objectives (|g_i|, the x bound, |τ_i| at a duration)
//! start on the same brackets and take the same steps while their comparisons agree,
//! so they come back to the instants an earlier search took; the sample there is read
//! here instead of computed again (three Newton–Euler passes, and on a Cartesian path
//! an inverse kinematics).
//!
//! A sample is a function of its instant alone once the grid is built: on a joint-space
//! line no seed enters, and on a Cartesian path the seed of the inverse kinematics is the
//! q of the grid sample nearest τ, which τ fixes. The passes are functions of (q, q′, q″)
//! alone (the sampler's shortcuts change which pass runs, never a number), and q, q′, q″
//! and g(q) are computed the same way whichever parts are asked for. So a sample read
//! here is, bit for bit, the one a fresh computation would give. The store lives in one
//! [`super::motion::Motion`], so in one solver run.

use super::motion::{GridSample, Need};
use nalgebra::DVector;
use std::collections::HashMap;

/// What is known at one instant.
#[derive(Debug, Clone, Copy)]
enum Slot {
    /// The finite sample at `index` of the store, with the parts `need` computed (all,
    /// or g(q) only with M q″ and c(q, q′) at zero).
    Stored { index: usize, need: Need },
    /// No finite sample with the parts `need` (the path cannot be followed there, or a
    /// part is not finite). With g(q) only, there is none with all the parts either.
    Missing { need: Need },
}

/// What [`Instants::find`] found at an instant for the parts asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Known {
    /// The sample, written into the one given (the parts not asked for at zero).
    Sample,
    /// The sample with g(q) only, written into the one given: M q″ and c(q, q′) are
    /// still to be computed.
    GravityOnly,
    /// No finite sample.
    Missing,
    /// Nothing known: the sample is to be computed.
    Unknown,
}

/// The samples by instant, their parts in one flat store.
#[derive(Debug, Default)]
pub struct Instants {
    slots: HashMap<(usize, u64), Slot>,
    /// 6 n numbers per stored sample: q, q′, q″, M q″, c(q, q′), g(q).
    parts: Vec<f64>,
}

/// The six parts of a sample, in the order of the store.
fn parts(s: &GridSample) -> [&DVector<f64>; 6] {
    [&s.q, &s.qp, &s.qpp, &s.inertial, &s.velocity, &s.gravity]
}

impl Instants {
    /// What is known at (piece, τ) for the parts `need` asks for; the stored sample, if
    /// any, is written into `s` (which has n joints).
    pub fn find(&self, piece: usize, tau: f64, need: Need, s: &mut GridSample) -> Known {
        match self.slots.get(&(piece, tau.to_bits())) {
            None => Known::Unknown,
            Some(Slot::Missing { need: have }) => {
                if *have == Need::Gravity || need == Need::All {
                    Known::Missing
                } else {
                    Known::Unknown
                }
            }
            Some(Slot::Stored { index, need: have }) => {
                self.load(*index, piece, tau, s);
                match (*have, need) {
                    (Need::All, Need::Gravity) => {
                        s.inertial.fill(0.0);
                        s.velocity.fill(0.0);
                        Known::Sample
                    }
                    (Need::Gravity, Need::All) => Known::GravityOnly,
                    _ => Known::Sample,
                }
            }
        }
    }

    /// Records the outcome at (piece, τ) with the parts `need`: the finite sample `s`, or
    /// none.
    pub fn keep(&mut self, piece: usize, tau: f64, need: Need, s: Option<&GridSample>) {
        let key = (piece, tau.to_bits());
        let Some(s) = s else {
            self.slots.insert(key, Slot::Missing { need });
            return;
        };
        let n = s.q.len();
        let index = match self.slots.get(&key) {
            Some(Slot::Stored { index, .. }) => *index,
            _ => {
                self.parts.resize(self.parts.len() + 6 * n, 0.0);
                self.parts.len() / (6 * n) - 1
            }
        };
        let at = &mut self.parts[6 * n * index..6 * n * (index + 1)];
        for (chunk, part) in at.chunks_exact_mut(n).zip(parts(s)) {
            chunk.copy_from_slice(part.as_slice());
        }
        self.slots.insert(key, Slot::Stored { index, need });
    }

    /// Writes stored sample `index` into `s`.
    fn load(&self, index: usize, piece: usize, tau: f64, s: &mut GridSample) {
        let n = s.q.len();
        let at = &self.parts[6 * n * index..6 * n * (index + 1)];
        (s.piece, s.tau) = (piece, tau);
        let mut chunks = at.chunks_exact(n);
        let targets = [
            &mut s.q,
            &mut s.qp,
            &mut s.qpp,
            &mut s.inertial,
            &mut s.velocity,
            &mut s.gravity,
        ];
        for v in targets {
            v.as_mut_slice()
                .copy_from_slice(chunks.next().expect("six parts"));
        }
    }
}
