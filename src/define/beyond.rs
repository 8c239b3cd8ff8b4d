//! Pieces of the `[define]` language for the course's structures beyond free rigid arms
//! (issue 18): the total time derivative `ddt(A)` along the state, the point-feature
//! interaction matrix `interaction(u, v, Z[, f])` of visual servoing, and the condition
//! number `cond(A)` of a stacked regressor for identification and calibration.
//!
//! `ddt` and `interaction` are rewrites into the language itself (jacobians and a matrix
//! literal), so they are exact where their arguments are and numeric otherwise, with
//! every shape rule and error of the operations they expand to. `cond` is numeric.

use super::error::{Dims, Fail};
use super::jet::JMat;
use super::syntax::{AstKind, BinOp, SyntaxTree};
use super::{nlinalg, spectral};

fn tree(pos: usize, kind: AstKind) -> SyntaxTree {
    SyntaxTree { pos, kind }
}

fn num(pos: usize, x: usize) -> SyntaxTree {
    tree(pos, AstKind::Num(x as f64, x.to_string()))
}

fn name(pos: usize, n: &str) -> SyntaxTree {
    tree(pos, AstKind::Name(n.to_string(), None))
}

pub(crate) fn bin(op: BinOp, a: SyntaxTree, b: SyntaxTree) -> SyntaxTree {
    let pos = a.pos;
    tree(pos, AstKind::Bin(op, Box::new(a), Box::new(b)))
}

fn neg(a: SyntaxTree) -> SyntaxTree {
    let pos = a.pos;
    tree(pos, AstKind::Neg(Box::new(a)))
}

fn transpose(a: SyntaxTree) -> SyntaxTree {
    let pos = a.pos;
    tree(pos, AstKind::Transpose(Box::new(a)))
}

pub(crate) fn call(pos: usize, f: &str, args: Vec<SyntaxTree>) -> SyntaxTree {
    tree(pos, AstKind::Call(f.to_string(), None, args))
}

/// `ddt(X)` for a column X: ∂X/∂q q̇ + ∂X/∂q̇ q̈ (the total time derivative along the
/// state, q̈ entering only where X depends on q̇).
fn dt_column(x: &SyntaxTree, pos: usize) -> SyntaxTree {
    let part = |wrt: &str, rate: &str| {
        bin(
            BinOp::Mul,
            call(pos, "jacobian", vec![x.clone(), name(pos, wrt)]),
            name(pos, rate),
        )
    };
    bin(BinOp::Add, part("q", "qdot"), part("qdot", "qddot"))
}

/// The rewrite of `ddt(X)` for an X of shape `dims`: a column directly, a row through its
/// transpose, a matrix column by column (X e_k side by side).
pub fn dt_tree(x: &SyntaxTree, dims: Dims, n: usize, pos: usize) -> Result<SyntaxTree, Fail> {
    if n == 0 {
        return Err(Fail::new(
            pos,
            "ddt(): the time derivative along the state needs a [robot] (its q, q̇, q̈)",
        ));
    }
    let Some((r, c)) = dims.known() else {
        return Err(Fail::new(
            pos,
            "ddt(): the shape of the argument is not known before evaluation (write it as a matrix of known size)",
        ));
    };
    if c == 1 {
        return Ok(dt_column(x, pos));
    }
    if r == 1 {
        return Ok(transpose(dt_column(&transpose(x.clone()), pos)));
    }
    let columns = (0..c)
        .map(|k| {
            let e: Vec<Vec<SyntaxTree>> = (0..c)
                .map(|i| vec![num(pos, usize::from(i == k))])
                .collect();
            dt_column(
                &bin(BinOp::Mul, x.clone(), tree(pos, AstKind::Matrix(e))),
                pos,
            )
        })
        .collect();
    Ok(tree(pos, AstKind::Matrix(vec![columns])))
}

/// The rewrite of `interaction(u, v, Z[, f])`: the 2×6 interaction matrix of a point
/// feature (u, v) [pixels or metric image units] of depth Z [m] for a camera of focal
/// length f (1 when omitted: normalized coordinates), mapping the camera twist
/// (v [m/s], ω [rad/s]) in the camera frame to (u̇, v̇):
/// [−f/Z, 0, u/Z, uv/f, −(f² + u²)/f, v; 0, −f/Z, v/Z, (f² + v²)/f, −uv/f, −u].
pub fn interaction_tree(args: &[SyntaxTree], pos: usize) -> SyntaxTree {
    let (u, v, z) = (&args[0], &args[1], &args[2]);
    let f = args.get(3).cloned().unwrap_or_else(|| num(pos, 1));
    let (mul, div, add) = (
        |a: &SyntaxTree, b: &SyntaxTree| bin(BinOp::Mul, a.clone(), b.clone()),
        |a: SyntaxTree, b: &SyntaxTree| bin(BinOp::Div, a, b.clone()),
        |a: SyntaxTree, b: SyntaxTree| bin(BinOp::Add, a, b),
    );
    let sq = |a: &SyntaxTree| bin(BinOp::Pow, a.clone(), num(pos, 2));
    let zero = || num(pos, 0);
    let row1 = vec![
        neg(div(f.clone(), z)),
        zero(),
        div(u.clone(), z),
        div(mul(u, v), &f),
        neg(div(add(sq(&f), sq(u)), &f)),
        v.clone(),
    ];
    let row2 = vec![
        zero(),
        neg(div(f.clone(), z)),
        div(v.clone(), z),
        div(add(sq(&f), sq(v)), &f),
        neg(div(mul(u, v), &f)),
        neg(u.clone()),
    ];
    tree(pos, AstKind::Matrix(vec![row1, row2]))
}

/// κ(A) = σ_max/σ_min over the min(m, n) singular values; a rank-deficient A is an
/// error naming σ_min and the rank (for a regressor: the parameters it cannot identify).
pub fn cond(a: &JMat, pos: usize) -> Result<JMat, Fail> {
    let values = a.values();
    let rank = spectral::rank(&values, pos)?;
    let full = a.rows.min(a.cols);
    if full == 0 {
        return Err(Fail::new(pos, "cond() of an empty matrix"));
    }
    if rank < full {
        let s = nlinalg::singular_values(&values)
            .ok_or_else(|| Fail::new(pos, "cond(): the SVD did not converge"))?;
        let (smax, smin) = (s[0], s[full - 1]);
        let fix = if a.rows >= a.cols {
            format!(
                "only {rank} of its {} columns are independent (null(A) names the dependent combinations): for a regressor, those parameters are not identifiable; add samples or configurations that excite them, or regroup the parameters",
                a.cols
            )
        } else {
            format!(
                "only {rank} of its {} rows are independent (null(A') names the dependent combinations): for a constraint matrix, drop the redundant constraints; for a stacked interaction matrix, choose features that are not redundant or degenerate",
                a.rows
            )
        };
        return Err(Fail::new(
            pos,
            format!(
                "cond(): the {}×{} matrix is rank deficient (rank {rank} < {full}, σ_min = {smin:.3e}, σ_max = {smax:.3e}): {fix}",
                a.rows, a.cols
            ),
        ));
    }
    let s = spectral::svd(a, pos)?;
    Ok(JMat::scalar(s.data[0].div(&s.data[full - 1])))
}
