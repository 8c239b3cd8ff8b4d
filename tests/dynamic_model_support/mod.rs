//! Helpers shared by the dynamic-model test files (`dynamic_model_cross.rs`,
//! `defects_dynamic_model.rs`): a small deterministic random generator.
#![allow(dead_code)] // each test file uses the helpers it needs

/// Xorshift64: reproducible random robots and states.
pub struct Rng(pub u64);

impl Rng {
    /// A number in [0, 1) with 6 decimals.
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 % 1_000_000) as f64 / 1e6
    }

    /// A number in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }

    pub fn coin(&mut self) -> bool {
        self.next() < 0.5
    }

    /// An index below n.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() * n as f64) as usize % n
    }

    pub fn pick<'a>(&mut self, xs: &[&'a str]) -> &'a str {
        xs[self.below(xs.len())]
    }
}
