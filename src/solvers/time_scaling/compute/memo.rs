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
//! are kept, then the memo starts over, so memory stays flat over a batch; it also starts
//! over with each problem file ([`crate::problem::files_read`]), so that no file of a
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
    /// The runs of the file this thread is solving, and that file's number.
    static MEMO: RefCell<(HashMap<String, Option<f64>>, u64)> = RefCell::new((HashMap::new(), 0));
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
    let file = crate::problem::files_read();
    MEMO.with(|m| {
        let (m, of) = &mut *m.borrow_mut();
        if *of != file || m.len() >= MAX_ENTRIES {
            m.clear();
            *of = file;
        }
        m.insert(key, t);
    });
}

/// The remembered outcome of the run of input `key`, if it ran.
pub fn lookup(key: &str) -> Option<Option<f64>> {
    let file = crate::problem::files_read();
    MEMO.with(|m| {
        let (m, of) = &*m.borrow();
        (*of == file).then(|| m.get(key).copied()).flatten()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run is remembered for the rest of its file and forgotten once the thread reads
    /// another problem file.
    #[test]
    fn the_memo_lasts_one_file() {
        let text = std::fs::read_to_string("problems/feb2023_ex1.toml").unwrap();
        crate::problem::parse_str("a.toml", &text).unwrap();
        record("run".into(), Some(2.5));
        assert_eq!(lookup("run"), Some(Some(2.5)));
        assert_eq!(lookup("other"), None);
        crate::problem::parse_str("b.toml", &text).unwrap();
        assert_eq!(lookup("run"), None, "a new file starts over");
    }
}
