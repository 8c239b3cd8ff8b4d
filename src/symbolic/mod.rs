//! The exact symbolic core: one canonical representation for the formulas of robot
//! dynamics, `Σ c · monomial · (1 | cos(k·θ) | sin(k·θ))`, with exact coefficients in
//! Q(√2, √3, ...).
//!
//! - [`number`]: the coefficient field and exact constant angles;
//! - [`expr`]: variables and the canonical ring (arithmetic, ∂/∂x, d/dt, split);
//! - [`grammar`]: the one expression grammar of the problem files (`"m*l^2/12"`), its
//!   parser into an [`grammar::Ast`] and its floating-point evaluation;
//! - [`convert`]: from that grammar's [`grammar::Ast`] into the canonical ring;
//! - [`order`]: the display order of terms, shared by the printers and the quotients;
//! - [`print`](mod@print): course text notation, LaTeX and re-parseable infix;
//! - [`product`]: the product form of the harmonics (`c2 s23`), for printing;
//! - [`eval`]: exact substitution/evaluation and compiled fast f64 evaluation;
//! - [`ratfun`]: quotients of expressions;
//! - [`linalg`]: determinants and Cramer solves of small polynomial matrices;
//! - [`sign`]: signs under declared positive symbols, simplified inequalities;
//! - [`routh`]: Routh tables with symbolic entries and their special cases;
//! - [`Budget`]: the work allowance of a growing stage (expansion, elimination).
//!
//! See ARCHITECTURE.md, "The exact symbolic core".

use std::cell::{Cell, RefCell};
use std::fmt;
use std::time::{Duration, Instant};

pub mod convert;
pub mod eval;
pub mod expr;
pub mod grammar;
pub mod interrupt;
pub mod linalg;
pub mod number;
pub mod order;
pub mod print;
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
#[derive(Debug)]
pub struct Budget {
    stage: &'static str,
    limit: u64,
    left: Cell<u64>,
    /// How far the stage got ([`Budget::at`]), for the message when it runs out.
    place: RefCell<String>,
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
            left: Cell::new(limit),
            place: RefCell::new(String::new()),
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
        let shown = PROGRESS_LINES.load(std::sync::atomic::Ordering::Relaxed);
        if let Some(after) = self.progress_after.filter(|_| shown) {
            let t = self.start.elapsed();
            if t >= after {
                eprintln!(
                    "solve: {}: {place} ({:.1} s, {:.0} % of the budget)",
                    self.stage,
                    t.as_secs_f64(),
                    100.0 * self.spent() as f64 / self.limit.max(1) as f64
                );
            }
        }
        *self.place.borrow_mut() = place;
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
        match self.left.get().checked_sub(n) {
            Some(rest) => {
                self.left.set(rest);
                Ok(())
            }
            None => {
                self.left.set(0);
                let place = self.place.borrow();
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
        let place = self.place.borrow();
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
        self.limit - self.left.get()
    }
}

#[cfg(test)]
mod proptests;
