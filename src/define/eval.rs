//! The driver: evaluates a [`Program`] definition by definition (at every state it
//! applies to), exactly where every operation has an exact rule, numerically otherwise,
//! and hands back typed [`Evaluation`]s.

use std::rc::Rc;

use nalgebra::DMatrix;

use super::builtins::Builtins;
use super::error::{DefineError, Fail, FailKind};
use super::exact::ExactMatrix;
use super::funcs::Func;
use super::neval::NCtx;
use super::program::{Entry, Node, NodeKind, Program};
use super::store::{Slot, Store};
use super::xeval::XCtx;

/// The value of one definition at one state.
#[derive(Clone, Debug, PartialEq)]
pub enum DefValue {
    /// An exact matrix (a function of q, q̇, q̈, t and the symbols) and its numbers at
    /// the state when every variable in it has a value there.
    Exact {
        value: ExactMatrix,
        at_state: Option<DMatrix<f64>>,
    },
    /// Numbers at the state.
    Numeric(DMatrix<f64>),
}

/// One evaluated definition.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// The key as written (`tau`, `tau@t0`).
    pub key: String,
    /// The name without the state suffix.
    pub name: String,
    /// The state, when the problem names its states.
    pub state: Option<String>,
    pub rows: usize,
    pub cols: usize,
    pub value: DefValue,
    /// Why the value is numeric (the first operation without an exact rule).
    pub numeric_reason: Option<String>,
    /// The methods of the certified bounds it uses (`sup_norm`), as text.
    pub methods: Vec<String>,
    /// The value is a count (`rank(A)`): a whole number, reported as an integer.
    pub count: bool,
}

impl Evaluation {
    /// Whether the value is exact.
    pub fn is_exact(&self) -> bool {
        matches!(self.value, DefValue::Exact { .. })
    }

    /// The numbers at the state, when there are any.
    pub fn numbers(&self) -> Option<&DMatrix<f64>> {
        match &self.value {
            DefValue::Exact { at_state, .. } => at_state.as_ref(),
            DefValue::Numeric(m) => Some(m),
        }
    }

    /// The exact value, when there is one.
    pub fn exact(&self) -> Option<&ExactMatrix> {
        match &self.value {
            DefValue::Exact { value, .. } => Some(value),
            DefValue::Numeric(_) => None,
        }
    }
}

impl Program {
    /// Evaluates every definition. `models[s]` is the robot at state s (one model when
    /// the problem has no named states).
    pub fn evaluate(&self, models: &[&dyn Builtins]) -> Result<Vec<Evaluation>, DefineError> {
        let n_states = self.states.len().max(1);
        assert_eq!(models.len(), n_states, "one model per state");
        let mut store = Store::new(self.entries.len(), n_states);
        for (j, e) in self.entries.iter().enumerate() {
            for s in self.applies(e) {
                let state = (!self.states.is_empty()).then(|| self.states[s].as_str());
                let slot = self
                    .entry(j, s, models, &store)
                    .map_err(|f| DefineError::from_fail(&e.key, &e.text, state, f))?;
                store.set(j, s, slot);
            }
        }
        Ok(self.outcomes(&store))
    }

    fn entry(
        &self,
        j: usize,
        s: usize,
        models: &[&dyn Builtins],
        store: &Store,
    ) -> Result<Slot, Fail> {
        let e = &self.entries[j];
        let mut not_exact = None;
        let mut exact = None;
        if e.may_exact {
            let mut x = XCtx::new(models[s], store, s, &e.key);
            match x.eval(&e.node) {
                Ok(m) => exact = Some(m),
                Err(f) if f.kind == FailKind::NotExact => not_exact = Some(f),
                Err(f) => return Err(f),
            }
        }
        let reason = match &not_exact {
            Some(f) => Some(f.message.clone()),
            None if exact.is_none() => {
                Some(static_reason(&e.node, &self.entries, models[s], store))
            }
            None => None,
        };
        let ctx = NCtx::new(self, models, store, s, &e.key);
        let numeric = match &exact {
            Some(x) => at_state(&ctx, x, e)?,
            None => Ok(ctx
                .eval(&e.node)
                .map_err(|f| neither(f, not_exact))?
                .values()),
        };
        let methods = ctx.methods.into_inner();
        Ok(Slot {
            exact: exact.map(Rc::new),
            numeric,
            reason,
            methods,
        })
    }

    fn outcomes(&self, store: &Store) -> Vec<Evaluation> {
        let mut out = Vec::new();
        for (j, e) in self.entries.iter().enumerate() {
            for s in self.applies(e) {
                let Some(slot) = store.try_get(j, s) else {
                    continue;
                };
                let value = match (&slot.exact, &slot.numeric) {
                    (Some(x), n) => DefValue::Exact {
                        value: (**x).clone(),
                        at_state: n.as_ref().ok().cloned(),
                    },
                    (None, Ok(n)) => DefValue::Numeric(n.clone()),
                    (None, Err(_)) => unreachable!("numeric definitions fail instead"),
                };
                let (rows, cols) = match &value {
                    DefValue::Exact { value, .. } => (value.rows, value.cols),
                    DefValue::Numeric(m) => m.shape(),
                };
                out.push(Evaluation {
                    key: e.key.clone(),
                    name: e.name.clone(),
                    state: (!self.states.is_empty()).then(|| self.states[s].clone()),
                    rows,
                    cols,
                    numeric_reason: if slot.exact.is_some() {
                        None
                    } else {
                        slot.reason.clone()
                    },
                    methods: slot.methods.clone(),
                    count: is_count(&e.node),
                    value,
                });
            }
        }
        out
    }
}

/// A definition with neither form: the exact attempt failed on an operation without an
/// exact rule and the numbers lack a value. The error names the operation that is not
/// exact (that is what to change), then the missing value.
fn neither(numeric: Fail, not_exact: Option<Fail>) -> Fail {
    match not_exact {
        Some(x) if numeric.kind == FailKind::Missing => Fail::new(
            x.pos,
            format!(
                "no exact form: {}; numerically, {} (give it a value)",
                x.message, numeric.message
            ),
        ),
        _ => numeric,
    }
}

/// Whether a definition is a count: its outermost operation is `rank`.
fn is_count(node: &Node) -> bool {
    matches!(node.kind, NodeKind::Call(Func::Rank, _))
}

/// The numbers of an exact value at the state: absent when a symbol has no value, an
/// error when a denominator vanishes there.
fn at_state(ctx: &NCtx, x: &ExactMatrix, e: &Entry) -> Result<Result<DMatrix<f64>, Fail>, Fail> {
    let m = match ctx.exact_jets(x, e.node.pos) {
        Ok(m) => m,
        Err(f) if f.kind == FailKind::Missing => return Ok(Err(f)),
        Err(f) => return Err(f),
    };
    for (k, v) in m.data.iter().enumerate() {
        if !v.v.is_finite() {
            let r = &x.entries[k];
            let den = ctx
                .exact_jets(&ExactMatrix::scalar(r.den.clone().into()), e.node.pos)?
                .data[0]
                .v;
            let (i, jj) = (k / x.cols + 1, k % x.cols + 1);
            return Err(Fail::new(e.node.pos, format!("entry ({i}, {jj}) of the exact value has the denominator {} = {den:.3e} at the state: it is not defined there (singular)", r.den)));
        }
    }
    Ok(Ok(m.values()))
}

/// Why a definition the static pass sends to numbers has no exact form.
fn static_reason(n: &Node, entries: &[Entry], model: &dyn Builtins, store: &Store) -> String {
    let mut stack = vec![n];
    while let Some(x) = stack.pop() {
        match &x.kind {
            NodeKind::Call(f, args) => {
                if f.numeric_only() {
                    return format!("{}() is computed numerically", f.name());
                }
                stack.extend(args);
            }
            NodeKind::Builtin(name, args) => {
                if !model.signature(name).is_some_and(|s| s.exact) {
                    return format!("`{name}` has no exact form in this model");
                }
                stack.extend(args);
            }
            NodeKind::Def { name, targets, .. } => {
                if let Some(j) = targets
                    .iter()
                    .flatten()
                    .copied()
                    .find(|&j| !entries[j].may_exact)
                {
                    let why = store.first(j).map(Slot::why_numeric).unwrap_or_default();
                    return format!("`{name}` is numeric ({why})");
                }
            }
            NodeKind::Neg(a)
            | NodeKind::Transpose(a)
            | NodeKind::Index(a, _)
            | NodeKind::Diff(_, a, _) => stack.push(a),
            NodeKind::Bin(_, a, b) | NodeKind::Subs(a, _, b) => stack.extend([&**a, &**b]),
            NodeKind::Matrix(rows) => stack.extend(rows.iter().flatten()),
            _ => {}
        }
    }
    "it uses numeric-only operations".into()
}
