//! `[define]`: a small matrix language over the built-ins of a robot model at a state.
//!
//! An ordered table of named definitions (`tau = "M*qddot + c + g"`,
//! `Mp = "inv(J*inv(M)*J')"`, `dH = "grad(sin(q2)^2)"`) is parsed ([`syntax`]), checked
//! by a static pass ([`program`]: names, order, cycles, reserved names, shapes) and
//! evaluated ([`eval`]) in one of two domains:
//! - exact ([`exact`], [`xeval`], [`xlinalg`]): matrices of the symbolic core's
//!   rational functions, when everything a definition uses is exact and every
//!   operation has an exact rule;
//! - numeric ([`neval`], [`nlinalg`], [`spectral`]): numbers at the state carried as
//!   jets ([`jet`]), so that `grad`, `jacobian` and `hessian` of numeric-only
//!   expressions are forward-mode automatic derivatives.
//!
//! The robot enters only through the [`Builtins`] trait. Results are typed
//! [`Evaluation`]s; [`report`] turns them into report values. The language reference is
//! `docs/define.md`. See ARCHITECTURE.md, "Composition: [define]".

// A DefineError is built once per failed evaluation and carries its text for the message.
#![allow(clippy::result_large_err)]

pub(crate) mod beyond;
pub(crate) mod bound;
pub mod builtins;
pub mod error;
pub mod eval;
pub mod exact;
pub(crate) mod extremum;
pub(crate) mod funcs;
pub(crate) mod grasp;
pub(crate) mod jet;
pub(crate) mod linprog;
pub(crate) mod neval;
pub(crate) mod nlinalg;
pub(crate) mod nsolve;
pub mod program;
pub mod robot;
pub(crate) mod spectral;
pub mod step_model;
pub mod stepwise;
mod store;
pub(crate) mod syntax;
pub mod user;
pub(crate) mod xeval;
pub(crate) mod xlinalg;

pub use builtins::{Arg, Builtins, Signature, Tangent};
pub use error::{DefineError, Dims};
pub use eval::{DefValue, Evaluation};
pub use exact::ExactMatrix;
pub use program::{Definition, Program};

/// Parses, checks and evaluates `defs` at one state (no named states).
pub fn evaluate(defs: &[Definition], model: &dyn Builtins) -> Result<Vec<Evaluation>, DefineError> {
    Program::compile(defs, model, &[])?.evaluate(&[model])
}

#[cfg(test)]
mod tests;
