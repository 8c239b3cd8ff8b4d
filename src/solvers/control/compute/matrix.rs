//! Small exact matrix helpers over [`Expr`] (row-major `Vec<Vec<Expr>>`).

use crate::symbolic::Expr;

/// A x.
pub fn mul_vec(a: &[Vec<Expr>], x: &[Expr]) -> Vec<Expr> {
    a.iter()
        .map(|row| {
            row.iter()
                .zip(x)
                .fold(Expr::zero(), |acc, (aij, xj)| &acc + &(aij * xj))
        })
        .collect()
}

/// A B.
pub fn mul(a: &[Vec<Expr>], b: &[Vec<Expr>]) -> Vec<Vec<Expr>> {
    let bt = transpose(b);
    a.iter()
        .map(|row| bt.iter().map(|col| dot(row, col)).collect())
        .collect()
}

/// xᵀ y.
pub fn dot(x: &[Expr], y: &[Expr]) -> Expr {
    x.iter()
        .zip(y)
        .fold(Expr::zero(), |acc, (a, b)| &acc + &(a * b))
}

/// Aᵀ.
pub fn transpose(a: &[Vec<Expr>]) -> Vec<Vec<Expr>> {
    let cols = a.first().map_or(0, Vec::len);
    (0..cols)
        .map(|j| a.iter().map(|r| r[j].clone()).collect())
        .collect()
}

/// x + y.
pub fn add(x: &[Expr], y: &[Expr]) -> Vec<Expr> {
    x.iter().zip(y).map(|(a, b)| a + b).collect()
}

/// x − y.
pub fn sub(x: &[Expr], y: &[Expr]) -> Vec<Expr> {
    x.iter().zip(y).map(|(a, b)| a - b).collect()
}

/// −x.
pub fn neg(x: &[Expr]) -> Vec<Expr> {
    x.iter().map(|a| -a).collect()
}

/// Whether every entry off the diagonal is zero.
pub fn is_diagonal(a: &[Vec<Expr>]) -> bool {
    a.iter()
        .enumerate()
        .all(|(i, r)| r.iter().enumerate().all(|(j, x)| i == j || x.is_zero()))
}

/// A⁻¹ B for a diagonal A with constant non-zero entries (exact), else `None`.
pub fn diag_solve(a: &[Vec<Expr>], b: &[Vec<Expr>]) -> Option<Vec<Vec<Expr>>> {
    if !is_diagonal(a) {
        return None;
    }
    let inv: Vec<_> = (0..a.len())
        .map(|i| a[i][i].as_constant().and_then(|c| c.inv().ok()))
        .collect::<Option<_>>()?;
    Some(
        b.iter()
            .zip(&inv)
            .map(|(row, d)| row.iter().map(|x| x.scale(d)).collect())
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn products_and_the_diagonal_solve_are_exact() {
        let k = |x: i64| Expr::int(x);
        let a = vec![vec![k(2), k(0)], vec![k(0), k(4)]];
        let b = vec![vec![k(6), k(2)], vec![k(8), k(4)]];
        let s = diag_solve(&a, &b).unwrap();
        assert_eq!(s, vec![vec![k(3), k(1)], vec![k(2), k(1)]]);
        assert_eq!(mul(&a, &s), b);
        assert_eq!(mul_vec(&a, &[k(1), k(1)]), vec![k(2), k(4)]);
        assert!(diag_solve(&b, &a).is_none());
    }
}
