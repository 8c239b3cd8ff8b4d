//! User-written functions of the joint variables: the objective `H = "..."` of
//! `[objective.gradient]` and the implicit task `kind = "implicit"`, `h = "..."`, both in
//! the `[define]` language over q1…qn and the declared symbols ([`crate::define::user`]).
//! Read and checked here (exit 2 naming the key); evaluated at the state by
//! [`UserTerm::at`]: H with ∇H, h with J = ∂h/∂q and the Hessians that give J̇q̇.

use std::collections::{BTreeSet, HashMap};

use toml::Spanned;

use crate::define::error::echo;
use crate::define::user::{JointSpace, Taylor2, UserFn, UserFnError};
use crate::error::{unsolvable, InputError};
use crate::model::{JointKind, RobotModel};
use crate::problem::{line_col, Env};

/// A user function with what it needs at the state: the joints' kinds, the symbols and
/// their numbers, and its TOML key for messages.
#[derive(Debug, Clone)]
pub struct UserTerm {
    pub fun: UserFn,
    pub text: String,
    /// The text as messages and labels show it (shortened when long).
    pub label: String,
    pub key: String,
    revolute: Vec<bool>,
    params: BTreeSet<String>,
    symbols: HashMap<String, f64>,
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

/// Reads `text` at `key` (its span in the file) as a function of the n joint
/// variables: a scalar (`rows = None`) or a column of any length (`Some(0)`).
pub fn read(
    env: &Env,
    key: &str,
    text: &Spanned<String>,
    model: Option<&RobotModel>,
    n: usize,
    rows: Option<usize>,
) -> Result<UserTerm, InputError> {
    let revolute: Vec<bool> = match model {
        Some(m) => m
            .joints
            .iter()
            .map(|j| j.kind == JointKind::Revolute)
            .collect(),
        None => vec![true; n],
    };
    let params: BTreeSet<String> = env.problem.symbols.iter().map(|s| s.name.clone()).collect();
    let symbols: HashMap<String, f64> = env.values.iter().map(|(k, v)| (k.clone(), *v)).collect();
    let space = JointSpace::at(&revolute, &params, &symbols, &vec![0.0; n]);
    let fun = UserFn::compile(text.get_ref(), &space, rows, rows.is_some())
        .map_err(|e| refusal(env, key, text, rows, &e))?;
    Ok(UserTerm {
        fun,
        text: text.get_ref().clone(),
        label: echo(text.get_ref()),
        key: key.to_string(),
        revolute,
        params,
        symbols,
    })
}

/// The compile error at its character in the file, with a hint on what is expected.
fn refusal(
    env: &Env,
    key: &str,
    text: &Spanned<String>,
    rows: Option<usize>,
    e: &UserFnError,
) -> InputError {
    let p = env.problem;
    let span = text.span();
    let body = span.start + 1;
    let literal = p.text.get(body..body + text.get_ref().len()) == Some(text.get_ref().as_str());
    let at = match e {
        UserFnError::Define(d) if literal => body + d.position,
        _ => span.start,
    };
    let hint = match (e, rows) {
        (UserFnError::Shape { .. }, None) => {
            "H is one number: e.g. \"sin(q2)^2 + sin(q3)^2\" (a vector's squared norm is x'*x)"
        }
        (UserFnError::Shape { .. }, Some(_)) => {
            "h is a column: e.g. \"[q1 + q2 - 1; cos(q3)]\" (rows separated by `;`)"
        }
        (UserFnError::Define(_), _) => {
            "write it in the [define] language over q1…qn and the declared symbols \
             (the robot's built-ins are not available here)"
        }
    };
    InputError {
        file: p.file.clone(),
        key: key.to_string(),
        position: (span.end > 0).then(|| line_col(&p.text, at)),
        message: e.to_string(),
        hint: Some(hint.into()),
    }
}
