//! What the language needs from a robot model at a state: the [`Builtins`] trait.
//!
//! The language itself supplies `q`, `qdot`, `qddot`, `t`, their components (`q2`,
//! `qd2`, `qdd2`), `pi`, the functions, and `inverse_dynamics(x) = M x + c + g` and
//! `forward_dynamics(τ) = M⁻¹ (τ − c − g)` (so these two follow from `M`, `c`, `g`).
//! A model supplies its named quantities (`M`, `c`, `g`, `J`, `J_point`, ...) through
//! this trait: their shapes, their exact form when it has one (matrices of
//! [`Expr`] in q, q̇, q̈ and the parameters), and their numbers at the state with, on
//! request, first and second derivatives with respect to state variables (the forward
//! mode automatic differentiation of `grad`, `jacobian` and `hessian` of numeric-only
//! expressions starts from these).

use nalgebra::DMatrix;

use crate::symbolic::{Expr, RatFun, Var};

/// The shape and calling convention of one built-in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Signature {
    pub rows: usize,
    pub cols: usize,
    /// Number of arguments (`J_point(link, point)` takes 2; `M` takes 0).
    pub args: usize,
    /// Whether [`Builtins::exact`] gives this built-in.
    pub exact: bool,
}

/// One argument of a built-in (`link`, `point`): a value that does not depend on the
/// state, in both domains where it has them.
#[derive(Clone, Debug, PartialEq)]
pub struct Arg {
    /// The number(s) (`None` when a symbol in it has no value).
    pub numeric: Option<DMatrix<f64>>,
    /// The exact value, row-major (`None` when it has no exact form).
    pub exact: Option<Vec<Vec<RatFun>>>,
}

/// A built-in's numbers at the state and their derivatives with respect to the
/// variables `wrt` asked for.
#[derive(Clone, Debug, PartialEq)]
pub struct Tangent {
    pub value: DMatrix<f64>,
    /// `first[a]` = ∂value/∂wrt[a] (empty when the order asked is 0).
    pub first: Vec<DMatrix<f64>>,
    /// `second[a * wrt.len() + b]` = ∂²value/∂wrt[a]∂wrt[b] (empty when the order is
    /// below 2).
    pub second: Vec<DMatrix<f64>>,
}

impl Tangent {
    /// A value without derivatives (order 0).
    pub fn value(value: DMatrix<f64>) -> Self {
        Tangent {
            value,
            first: Vec::new(),
            second: Vec::new(),
        }
    }
}

/// The robot's quantities at one state, as the language sees them.
///
/// Variables are the symbolic core's [`Var`]: `Var::q(i)`, `Var::qd(i)`, `Var::qdd(i)`
/// (1-based), `Var::param(name)` for a declared symbol and `Var::free("t")` for time.
/// Errors are plain messages; the language adds the definition and the position.
pub trait Builtins {
    /// Number of joints n (the length of q, q̇, q̈).
    fn dof(&self) -> usize;

    /// Whether joint `i` (1-based) is revolute: only then may q_i appear inside
    /// cos/sin of an exact expression.
    fn is_revolute(&self, i: usize) -> bool {
        let _ = i;
        true
    }

    /// The built-in `name`, or `None` when the model has no such quantity.
    fn signature(&self, name: &str) -> Option<Signature>;

    /// Every built-in name (for the messages on unknown names).
    fn names(&self) -> Vec<String>;

    /// Whether `name` is a declared symbol (a parameter such as `m1`, `l`, `g0`).
    fn is_parameter(&self, name: &str) -> bool;

    /// The number of a state variable or parameter at this state (`None`: not given).
    fn value(&self, var: Var) -> Option<f64>;

    /// The exact form of a built-in whose [`Signature::exact`] is set: rows of
    /// expressions in q, q̇, q̈ and the parameters.
    fn exact(&self, name: &str, args: &[Arg]) -> Result<Vec<Vec<Expr>>, String>;

    /// The numbers of a built-in at this state, and for `order` ≥ 1 its derivatives
    /// with respect to `wrt` (order ≤ 2). A model that cannot differentiate a quantity
    /// with respect to some variable returns an error saying so.
    fn numeric(
        &self,
        name: &str,
        args: &[Arg],
        wrt: &[Var],
        order: usize,
    ) -> Result<Tangent, String>;
}

/// The number of a variable at the model's state: π for the reserved `pi` of the exact
/// domain, else [`Builtins::value`].
pub(crate) fn number(model: &dyn Builtins, v: Var) -> Option<f64> {
    if v == super::exact::pi_var() {
        return Some(std::f64::consts::PI);
    }
    model.value(v)
}
