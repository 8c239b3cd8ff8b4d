//! The linear programs of `[define]`: `lp(c, A, b)`, the x that maximises cᵀx subject
//! to A x ≤ b (x free), and `feasible(A, b)`, 1 where some x satisfies A x ≤ b and 0
//! where none does. Both are numeric ([`crate::numerics::lp`]: two-phase simplex);
//! the course's "largest λ ≥ 0 such that the command stays within its bounds" is
//! `lp(1, [a; -a; -1], [U - b; U + b; 0])` for the command a λ + b and |u| ≤ U.

use std::cell::RefCell;

use nalgebra::DVector;

use super::error::Fail;
use super::jet::{JMat, Jet2};
use crate::numerics::lp::{self, LpOutcome};

/// `lp(c, A, b)`: the maximiser, a k×1 column; an infeasible or unbounded program is an
/// error that says which. The report notes the optimum and the active rows.
pub fn lp(vals: &[JMat], pos: usize, methods: &RefCell<Vec<String>>) -> Result<JMat, Fail> {
    constant("lp(c, A, b)", vals, pos)?;
    let (c, a, b) = (vals[0].values(), vals[1].values(), vals[2].values());
    let c = DVector::from_iterator(c.len(), c.iter().copied());
    let b = DVector::from_column_slice(b.as_slice());
    let o = match lp::maximize(&c, &a, &b).map_err(|e| Fail::new(pos, format!("lp(c, A, b): {e}")))? {
        LpOutcome::Optimal(o) => o,
        LpOutcome::Infeasible => {
            return Err(Fail::new(
                pos,
                format!(
                    "lp(c, A, b): no x satisfies the {} constraints A x ≤ b, so there is no maximum (feasible(A, b) tests this and is 0 here)",
                    a.nrows()
                ),
            ))
        }
        LpOutcome::Unbounded => {
            return Err(Fail::new(
                pos,
                "lp(c, A, b): cᵀx grows without bound on A x ≤ b (add the bounds that limit x in the direction c)",
            ))
        }
    };
    let rows: Vec<String> = o.active.iter().map(|i| (i + 1).to_string()).collect();
    methods.borrow_mut().push(format!(
        "lp(c, A, b) by the simplex method ({} pivot{}): the maximum cᵀx = {} is reached where row(s) {} of the {} rows of A x ≤ b hold with equality",
        o.pivots,
        if o.pivots == 1 { "" } else { "s" },
        super::nsolve::fmt_number(o.value),
        if rows.is_empty() { "none".to_string() } else { rows.join(", ") },
        a.nrows()
    ));
    Ok(JMat::from_fn(o.x.len(), 1, |i, _| Jet2::c(o.x[i])))
}

/// `feasible(A, b)`: 1 or 0.
pub fn feasible(vals: &[JMat], pos: usize) -> Result<JMat, Fail> {
    constant("feasible(A, b)", vals, pos)?;
    let (a, b) = (vals[0].values(), vals[1].values());
    let b = DVector::from_column_slice(b.as_slice());
    let x =
        lp::feasible_point(&a, &b).map_err(|e| Fail::new(pos, format!("feasible(A, b): {e}")))?;
    Ok(JMat::scalar(Jet2::c(if x.is_some() { 1.0 } else { 0.0 })))
}

/// Refuses arguments with derivatives: the answer of a linear program jumps from vertex
/// to vertex.
fn constant(what: &str, vals: &[JMat], pos: usize) -> Result<(), Fail> {
    if vals.iter().all(JMat::is_constant) {
        return Ok(());
    }
    Err(Fail::new(
        pos,
        format!("{what} has no derivative here (its answer jumps between vertices of the polyhedron): use it outside grad, jacobian and hessian"),
    ))
}
