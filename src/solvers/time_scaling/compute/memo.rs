//! The minimum times of this thread's recent runs, keyed by their whole input.
//!
//! The closed-form section ([`super::super::closed`]) looks for a point of the symbols
//! where the numeric T_min exists by running the solver at the same points (every symbol
//! at 1, each alone scaled by 10, …) that the parametric driver has just run, several of
//! them more than once. [`super::run`] is a function of its [`Input`] alone (no clock,
//! no randomness, no state), so a run whose input is, bit for bit, one already run has
//! the same T_min or the same failure: it is looked up here instead of solved again.
//! The key is the input's `Debug` text (f64 in its shortest round-trip form, so
//! `-0.0` and `0.0` differ and equal keys mean equal bits). At most [`MAX_ENTRIES`]
//! are kept, then the memo starts over, so memory stays flat over a batch; the solver
//! empties it at the start of each problem file ([`forget_all`]), so that no file of a
//! batch reuses the runs of an earlier one (a batch of copies costs what distinct files
//! cost).

use super::super::error::TimingError;
use super::super::input::Input;
use super::Solution;
use std::cell::RefCell;
use std::collections::HashMap;

/// Most runs remembered per thread (a few kilobytes each).
pub const MAX_ENTRIES: usize = 256;

thread_local! {
    /// The runs of the file this thread is solving.
    static MEMO: RefCell<HashMap<String, Option<f64>>> = RefCell::new(HashMap::new());
}

/// The key of a run: its whole input, exactly.
pub fn key(input: &Input) -> String {
    format!("{input:?}")
}

/// What the closed-form section reads of a run: the finite T_min of a bounded fixed
/// shape, `None` for any other outcome (a failure, no bound, another case).
pub fn t_min(solution: &Result<Solution<'_>, TimingError>) -> Option<f64> {
    match solution {
        Ok(Solution::Shaped(s)) => s.bounded.as_ref().map(|b| b.b.t_min()),
        _ => None,
    }
    .filter(|t| t.is_finite())
}

/// Remembers the outcome of the run of input `key`.
pub fn record(key: String, t: Option<f64>) {
    MEMO.with(|m| {
        let mut m = m.borrow_mut();
        if m.len() >= MAX_ENTRIES {
            m.clear();
        }
        m.insert(key, t);
    });
}

/// The remembered outcome of the run of input `key`, if it ran.
pub fn lookup(key: &str) -> Option<Option<f64>> {
    MEMO.with(|m| m.borrow().get(key).copied())
}

/// Forgets every run and every kept motion grid ([`super::motion::forget_motions`]) (at
/// the start and the end of a problem file).
pub fn forget_all() {
    MEMO.with(|m| m.borrow_mut().clear());
    super::motion::forget_motions();
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run is remembered until the memo is emptied (at the next file).
    #[test]
    fn the_memo_lasts_until_forgotten() {
        record("run".into(), Some(2.5));
        assert_eq!(lookup("run"), Some(Some(2.5)));
        assert_eq!(lookup("other"), None);
        forget_all();
        assert_eq!(lookup("run"), None, "a new file starts over");
    }
}
