//! The error types that callers branch on: bad input (file, key, position, hint) and
//! problems that cannot be solved (singular, infeasible). Both map to exit status 2.

use std::fmt;

/// Bad input in a problem or answers file.
#[derive(Debug, Clone, PartialEq)]
pub struct InputError {
    /// The file, as given on the command line.
    pub file: String,
    /// The TOML key path, e.g. `robot.links[1].mass`.
    pub key: String,
    /// 1-based line and column where the TOML parser could tell.
    pub position: Option<(usize, usize)>,
    pub message: String,
    /// What would be valid, or how to fix it.
    pub hint: Option<String>,
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some((l, c)) = self.position {
            write!(f, ":{l}:{c}")?;
        }
        if self.key.is_empty() {
            write!(f, ": {}", self.message)?;
        } else {
            write!(f, ": `{}`: {}", self.key, self.message)?;
        }
        if let Some(h) = &self.hint {
            write!(f, "\n  hint: {h}")?;
        }
        Ok(())
    }
}

impl std::error::Error for InputError {}

/// A well-formed problem that has no solution as posed (a singular Jacobian, an
/// infeasible bound), with the number that shows it and what to change.
#[derive(Debug, Clone, PartialEq)]
pub struct Unsolvable {
    pub message: String,
    pub hint: Option<String>,
}

impl fmt::Display for Unsolvable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cannot solve: {}", self.message)?;
        if let Some(h) = &self.hint {
            write!(f, "\n  hint: {h}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Unsolvable {}

/// Shorthand for an [`Unsolvable`] error wrapped in `anyhow`.
pub fn unsolvable(message: impl Into<String>, hint: Option<String>) -> anyhow::Error {
    Unsolvable {
        message: message.into(),
        hint,
    }
    .into()
}

/// Exit 2 instead of a report that holds a non-finite number: `first` is the first such
/// result of the report (an item, a table cell, a plotted point or a number written in a
/// text; `report::finite::first_non_finite`), `None` when there is none. The last guard
/// of a numeric solver whose inputs are finite but whose arithmetic can still overflow
/// (1e308 masses, 1e-300 durations).
pub fn ensure_finite(first: Option<impl fmt::Display>) -> anyhow::Result<()> {
    match first {
        None => Ok(()),
        Some(what) => Err(unsolvable(
            format!(
                "the solver computed {what}: the inputs are beyond the range of f64 arithmetic"
            ),
            Some("give lengths, masses, gravity, bounds and durations physical magnitudes".into()),
        )),
    }
}
