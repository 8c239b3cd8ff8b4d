//! The exact symbolic core: one canonical representation for the formulas of robot
//! dynamics, `Σ c · monomial · (1 | cos(k·θ) | sin(k·θ))`, with exact coefficients in
//! Q(√2, √3, ...).
//!
//! - [`number`]: the coefficient field and exact constant angles;
//! - [`expr`]: variables and the canonical ring (arithmetic, ∂/∂x, d/dt, split);
//! - [`grammar`]: the one expression grammar of the problem files (`"m*l^2/12"`), its
//!   parser into an [`grammar::Ast`] and its floating-point evaluation;
//! - [`convert`]: from that grammar's [`grammar::Ast`] into the canonical ring;
//! - [`postfix`]: a grammar expression compiled for evaluation at many points;
//! - [`order`]: the display order of terms, shared by the printers and the quotients;
//! - [`print`](mod@print): course text notation, LaTeX and re-parseable infix;
//! - [`product`]: the product form of the harmonics (`c2 s23`), for printing;
//! - [`eval`]: exact substitution/evaluation and compiled fast f64 evaluation;
//! - [`ratfun`]: quotients of expressions;
//! - [`linalg`]: determinants and Cramer solves of small polynomial matrices;
//! - [`sign`]: signs under declared positive symbols, simplified inequalities;
//! - [`routh`]: Routh tables with symbolic entries and their special cases;
//! - [`Budget`]: the work allowance of a growing stage (expansion, elimination);
//! - [`process`]: the threads of the parallel sections (`--jobs`), the single-file run.
//!
//! See ARCHITECTURE.md, "The exact symbolic core".

use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

pub mod convert;
pub mod eval;
pub mod expr;
pub mod grammar;
pub mod interrupt;
pub mod linalg;
pub mod number;
pub mod order;
pub mod postfix;
pub mod print;
pub mod process;
pub mod product;
pub mod ratfun;
pub mod routh;
pub mod sign;

pub use convert::{parse_expr, to_angle, to_expr, to_ratfun, Symbols};
pub use eval::{compile, compile_set, Compiled, CompiledRatFun, CompiledSet};
pub use expr::{Expr, Freq, Harmonic, Monomial, Var, VarKind};
pub use number::{Angle, Number};
pub use print::{
    set_trig_form, to_infix, to_latex, to_notations, to_notations_in, to_notations_with, to_text,
    to_text_with, trig_form, Notations, TextOptions, TrigForm,
};
pub use product::ProductForm;
pub use ratfun::RatFun;

/// A symbolic operation that has no exact result in this ring (division by a
/// non-constant, sqrt of a symbol, cos of a parameter, ...): the message says why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SymbolicError {
    pub message: String,
    /// The error is a [`Budget`] used up (the expressions grew past the stage's
    /// allowance), not a property of the data.
    pub over_budget: bool,
}

impl SymbolicError {
    pub fn new(message: impl Into<String>) -> Self {
        SymbolicError {
            message: message.into(),
            over_budget: false,
        }
    }

    /// A stage over its allowance ([`Budget::spend`]).
    pub fn over_budget(message: impl Into<String>) -> Self {
        SymbolicError {
            over_budget: true,
            ..SymbolicError::new(message)
        }
    }
}

impl fmt::Display for SymbolicError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for SymbolicError {}

/// The work allowance of one symbolic stage, in term products (the cost unit of the
/// ring: one product of two terms, or one operation of an exact elimination). Every
/// stage that can grow spends from one, so that a hostile input ends in an error that
/// names the stage instead of running for minutes.
///
/// A budget is shared by the threads of a parallel section (it is `Sync`): whether the
/// stage runs out does not depend on the interleaving. Each piece spends the same
/// amounts whatever the order, so the running total crosses the limit in every
/// interleaving or in none (it crosses iff the whole stage needs more than the limit);
/// only the moment it is crossed, and the piece that sees it, differ. The message names
/// the place set by [`Budget::at`] before the section (the pieces do not set it), so its
/// text does not depend on the interleaving either.
#[derive(Debug)]
pub struct Budget {
    stage: &'static str,
    limit: u64,
    left: AtomicU64,
    /// How far the stage got ([`Budget::at`]), for the message when it runs out.
    place: Mutex<String>,
    start: Instant,
    /// Progress goes to stderr once the stage has run this long (None: never).
    progress_after: Option<Duration>,
}

/// Long stages report their progress on stderr after this time.
pub const PROGRESS_AFTER: Duration = Duration::from_secs(1);

static PROGRESS_LINES: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether [`Budget::with_progress`] stages print their progress lines: the binary
/// turns them on when standard error is a terminal and `--quiet` is not given (as the
/// batch's bar); off by default, so tests and library callers stay silent.
pub fn set_progress_lines(on: bool) {
    PROGRESS_LINES.store(on, std::sync::atomic::Ordering::Relaxed);
}

impl Budget {
    /// An allowance of `limit` units for the stage named `stage` (e.g. "Lagrangian").
    pub fn new(stage: &'static str, limit: u64) -> Self {
        Budget {
            stage,
            limit,
            left: AtomicU64::new(limit),
            place: Mutex::new(String::new()),
            start: Instant::now(),
            progress_after: None,
        }
    }

    /// The same allowance, with progress lines on stderr (`solve: <stage>: <place>`)
    /// once the stage has run for [`PROGRESS_AFTER`] (the command-line solvers; tests
    /// and library callers stay silent).
    pub fn with_progress(mut self) -> Self {
        self.progress_after = Some(PROGRESS_AFTER);
        self
    }

    /// Records how far the stage got (`"kinetic energy of link 5 of 7"`): named by the
    /// message when the allowance runs out, and printed on stderr in a long stage.
    pub fn at(&self, place: impl Into<String>) {
        let place = place.into();
        self.progress(&place);
        *self.place() = place;
    }

    /// A progress line for a piece of a parallel section (`"link 5 of 7 done"`), after
    /// the section's place, without changing the place the message names.
    pub fn done(&self, piece: &str) {
        if self.showing() {
            let line = format!("{}: {piece}", self.place());
            self.progress(&line);
        }
    }

    /// Whether this stage prints progress lines now.
    fn showing(&self) -> bool {
        PROGRESS_LINES.load(Ordering::Relaxed)
            && self
                .progress_after
                .is_some_and(|after| self.start.elapsed() >= after)
    }

    /// The progress line `solve: <stage>: <what>` on stderr, once the stage has run for
    /// its delay (when progress lines are on).
    fn progress(&self, what: &str) {
        if self.showing() {
            eprintln!(
                "solve: {}: {what} ({:.1} s, {:.0} % of the budget)",
                self.stage,
                self.start.elapsed().as_secs_f64(),
                100.0 * self.spent() as f64 / self.limit.max(1) as f64
            );
        }
    }

    /// The place, locked (a piece that panicked while holding it left a string).
    fn place(&self) -> MutexGuard<'_, String> {
        self.place.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The stage's name.
    pub fn stage(&self) -> &'static str {
        self.stage
    }

    /// Spends `n` units; an error naming the stage once the allowance is used up, or
    /// once an interrupt ([`crate::symbolic::interrupt`]) was requested.
    pub fn spend(&self, n: u64) -> Result<(), SymbolicError> {
        if crate::symbolic::interrupt::requested() {
            return Err(self.interrupted());
        }
        let left = self
            .left
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |left| {
                left.checked_sub(n)
            });
        match left {
            Ok(_) => Ok(()),
            Err(_) => {
                self.left.store(0, Ordering::Relaxed);
                let place = self.place();
                let got = if place.is_empty() {
                    String::new()
                } else {
                    format!("; it got to {place}")
                };
                Err(SymbolicError::over_budget(format!(
                    "the {} stage needs more than its budget of {} term products (the \
                     expressions grow too large){got}",
                    self.stage, self.limit
                )))
            }
        }
    }

    /// The error of an interrupted stage: its name, how far it got, the time and the
    /// share of the budget spent.
    fn interrupted(&self) -> SymbolicError {
        let place = self.place();
        let got = if place.is_empty() {
            String::new()
        } else {
            format!(" at {place}")
        };
        SymbolicError::new(format!(
            "interrupted (Ctrl-C) in the {} stage{got}, after {:.1} s and {:.0} % of its \
             budget",
            self.stage,
            self.start.elapsed().as_secs_f64(),
            100.0 * self.spent() as f64 / self.limit.max(1) as f64
        ))
    }

    /// Units spent so far.
    pub fn spent(&self) -> u64 {
        self.limit - self.left.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod proptests;
