//! The problem files: serde structs, expression values, validation.
pub mod expr;
