//! What evaluation has found so far: one slot per (definition, state).

use std::rc::Rc;

use nalgebra::DMatrix;

use super::error::Fail;
use super::exact::ExactMatrix;

/// The result of one definition at one state.
#[derive(Clone, Debug)]
pub(crate) struct Slot {
    /// The exact value (a function of the state variables and symbols).
    pub exact: Option<Rc<ExactMatrix>>,
    /// The numbers at the state, or why there are none (a `Missing` failure: a symbol
    /// without a value).
    pub numeric: Result<DMatrix<f64>, Fail>,
    /// Why the definition is numeric (the operation without an exact rule).
    pub reason: Option<String>,
    /// The methods of its certified bounds (`sup_norm`).
    pub methods: Vec<String>,
}

impl Slot {
    /// Why the value is numeric, for messages.
    pub fn why_numeric(&self) -> String {
        self.reason
            .clone()
            .unwrap_or_else(|| "it uses numeric-only operations".into())
    }
}

/// Slots indexed by entry and state.
#[derive(Debug, Default)]
pub(crate) struct Store {
    slots: Vec<Vec<Option<Slot>>>,
    /// The built-ins compiled for `nsolve`/`at` trial points, shared by their calls.
    pub compiled: super::nsolve::CompileCache,
}

impl Store {
    pub fn new(entries: usize, states: usize) -> Self {
        Store {
            slots: vec![vec![None; states]; entries],
            compiled: Default::default(),
        }
    }

    /// The slot of entry `j` at state `s`, which the static pass guarantees is filled.
    pub fn get(&self, j: usize, s: usize) -> &Slot {
        self.slots[j][s]
            .as_ref()
            .expect("definitions are evaluated in order")
    }

    pub fn try_get(&self, j: usize, s: usize) -> Option<&Slot> {
        self.slots[j][s].as_ref()
    }

    /// The first filled slot of entry `j` (any state).
    pub fn first(&self, j: usize) -> Option<&Slot> {
        self.slots[j].iter().flatten().next()
    }

    pub fn set(&mut self, j: usize, s: usize, slot: Slot) {
        self.slots[j][s] = Some(slot);
    }
}
