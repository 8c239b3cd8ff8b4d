//! The exact symbolic core: one canonical representation for the formulas of robot
//! dynamics, `Σ c · monomial · (1 | cos(k·θ) | sin(k·θ))`, with exact coefficients in
//! Q(√2, √3, ...).
//!
//! - [`number`]: the coefficient field and exact constant angles;
//! - [`expr`]: variables and the canonical ring (arithmetic, ∂/∂x, d/dt, split);
//! - [`convert`]: from the project's one expression grammar ([`crate::problem::expr`]);
//! - [`print`](mod@print): course text notation, LaTeX and re-parseable infix;
//! - [`eval`]: exact substitution/evaluation and compiled fast f64 evaluation;
//! - [`ratfun`]: quotients of expressions;
//! - [`linalg`]: determinants and Cramer solves of small polynomial matrices;
//! - [`sign`]: signs under declared positive symbols, simplified inequalities;
//! - [`routh`]: Routh tables with symbolic entries and their special cases.
//!
//! See ARCHITECTURE.md, "The exact symbolic core".

use std::fmt;

pub mod convert;
pub mod eval;
pub mod expr;
pub mod linalg;
pub mod number;
pub mod print;
pub mod ratfun;
pub mod routh;
pub mod sign;

pub use convert::{parse_expr, to_angle, to_expr, to_ratfun, Symbols};
pub use eval::{compile, Compiled, CompiledRatFun};
pub use expr::{Expr, Freq, Harmonic, Monomial, Var, VarKind};
pub use number::{Angle, Number};
pub use print::{
    to_infix, to_latex, to_notations, to_notations_with, to_text, to_text_with, Notations,
    TextOptions,
};
pub use ratfun::RatFun;

/// A symbolic operation that has no exact result in this ring (division by a
/// non-constant, sqrt of a symbol, cos of a parameter, ...): the message says why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SymbolicError {
    pub message: String,
}

impl SymbolicError {
    pub fn new(message: impl Into<String>) -> Self {
        SymbolicError {
            message: message.into(),
        }
    }
}

impl fmt::Display for SymbolicError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for SymbolicError {}

#[cfg(test)]
mod proptests;
