//! `sup_norm(A)`: a certified upper bound of ‖A(q)‖₂ over all q for an exact A whose
//! entries are trigonometric polynomials of the joint angles (the course's α in the
//! gravity bound ‖∂g/∂q‖ ≤ α).
//!
//! Entry by entry, A_ij(q) = a₀ + Σ_k (a_k cos(k·θ) + b_k sin(k·θ)) with the frequencies
//! k grouped, so |A_ij(q)| ≤ B_ij = |a₀| + Σ_k √(a_k² + b_k²) for every q. Since
//! |A(q)| ≤ B entrywise and the spectral norm is monotone on non-negative matrices,
//! ‖A(q)‖₂ ≤ ‖ |A(q)| ‖₂ ≤ ‖B‖₂ ≤ ‖B‖_F; the bound reported is ‖B‖₂.

use std::collections::BTreeMap;

use nalgebra::DMatrix;

use super::error::Fail;
use super::exact::ExactMatrix;
use super::nlinalg::singular_values;
use crate::symbolic::{Freq, Harmonic, Var, VarKind};

/// The bound and the text of its method.
pub fn sup_norm(
    a: &ExactMatrix,
    value: &dyn Fn(Var) -> Option<f64>,
    pos: usize,
) -> Result<(f64, String), Fail> {
    let mut b = DMatrix::zeros(a.rows, a.cols);
    for i in 0..a.rows {
        for j in 0..a.cols {
            b[(i, j)] = entry_bound(a, i, j, value, pos)?;
        }
    }
    let s = singular_values(&b)
        .ok_or_else(|| Fail::new(pos, "sup_norm(): the SVD did not converge"))?;
    let two = s.first().copied().unwrap_or(0.0);
    let fro = b.norm();
    if !two.is_finite() {
        return Err(Fail::new(
            pos,
            "sup_norm(): the bound is not a finite number",
        ));
    }
    let method = format!(
        "sup_q ‖A(q)‖₂ ≤ ‖B‖₂ = {two:.6} (B_ij = |a₀| + Σ_k √(a_k² + b_k²), the bound of entry \
         A_ij = a₀ + Σ_k (a_k cos k·q + b_k sin k·q) over all q; ‖B‖_F = {fro:.6})"
    );
    Ok((two, method))
}

/// B_ij for one entry.
fn entry_bound(
    a: &ExactMatrix,
    i: usize,
    j: usize,
    value: &dyn Fn(Var) -> Option<f64>,
    pos: usize,
) -> Result<f64, Fail> {
    let x = a.at(i, j);
    let Some(e) = x.as_expr() else {
        return Err(Fail::new(pos, format!("sup_norm(): entry ({}, {}) has the denominator {} depending on the state: no certified bound by this method", i + 1, j + 1, x.den)));
    };
    let mut groups: BTreeMap<Option<Freq>, (f64, f64)> = BTreeMap::new();
    for ((m, h), c) in e.terms() {
        let mut t = c.to_f64();
        for &(v, p) in m.factors() {
            let x = match v.kind() {
                VarKind::Param(name) => value(v).ok_or_else(|| Fail::new(pos, format!("sup_norm(): the symbol `{name}` has no value (the bound is a number)")))?,
                _ => return Err(Fail::new(pos, format!("sup_norm(): entry ({}, {}) grows with {} (a prismatic joint, a velocity or time): it has no bound over all q", i + 1, j + 1, v.name()))),
            };
            t *= x.powi(p as i32);
        }
        let g = groups.entry(h.freq().cloned()).or_insert((0.0, 0.0));
        match h {
            Harmonic::Sin(_) => g.1 += t,
            _ => g.0 += t,
        }
    }
    Ok(groups
        .iter()
        .map(|(k, (a, b))| if k.is_none() { a.abs() } else { a.hypot(*b) })
        .sum())
}
