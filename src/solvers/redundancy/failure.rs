//! The failures of the computation that the file decides but only a computation reveals,
//! as plain data carrying the deciding numbers; the input pass names their keys
//! ([`input::failure`](super::input::failure)).

/// A failure of the computation.
#[derive(Debug, Clone, PartialEq)]
pub enum RedundancyError {
    /// The box of bounds at the level excludes x = 0 at `joint` (0-based): the state
    /// already violates a bound.
    BoundsExcludeZero {
        joint: usize,
        lower: f64,
        upper: f64,
    },
}
