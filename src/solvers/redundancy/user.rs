//! User-written functions of the joint variables: the objective `H = "..."` of
//! `[objective.gradient]` and the implicit task `kind = "implicit"`, `h = "..."`, both in
//! the `[define]` language over q1…qn and the declared symbols ([`crate::define::user`]).
//! Read and checked by the input pass ([`super::input::user_term`], exit 2 naming the
//! key); evaluated at the state by [`UserTerm::at`]: H with ∇H, h with J = ∂h/∂q and
//! the Hessians that give J̇q̇.

use std::collections::{BTreeSet, HashMap};

use crate::define::user::{JointSpace, Taylor2, UserFn};
use crate::error::unsolvable;

/// A user function with what it needs at the state: the joints' kinds, the symbols and
/// their numbers, and its TOML key for messages.
#[derive(Debug, Clone)]
pub struct UserTerm {
    pub fun: UserFn,
    pub text: String,
    /// The text as messages and labels show it (shortened when long).
    pub label: String,
    pub key: String,
    pub revolute: Vec<bool>,
    pub params: BTreeSet<String>,
    pub symbols: HashMap<String, f64>,
}

impl UserTerm {
    /// The Taylor model at q (user coordinates); a failure at the state (a value that
    /// is not a finite number) is unsolvable, naming the key.
    pub fn at(&self, q: &[f64]) -> anyhow::Result<Taylor2> {
        let space = JointSpace::at(&self.revolute, &self.params, &self.symbols, q);
        self.fun.at(&space).map_err(|e| {
            unsolvable(
                format!(
                    "{}: {} (at character {} of `{}`) at q = {q:?}",
                    self.key,
                    e.message,
                    e.column(),
                    self.label
                ),
                Some("choose a state where the expression is defined".into()),
            )
        })
    }
}
