//! Exact linear algebra over the canonical ring, for small matrices of polynomials:
//! determinants (fraction-free Bareiss elimination, cofactor expansion as fallback),
//! linear solves by Cramer's rule into rational functions, and the coefficients of a
//! polynomial in one variable (the Laplace `s` of a characteristic polynomial).
//!
//! Matrices are `&[Vec<Expr>]`, square, row-major; sizes are those of exercises (≤ 8).

use super::expr::{Expr, Monomial, Var};
use super::ratfun::{exact_div, RatFun};
use super::SymbolicError;

/// det A by Bareiss' fraction-free elimination: with M₀ = 1 and pivot a_kk,
/// a_ij ← (a_ij a_kk − a_ik a_kj) / M_{k−1} (an exact division for polynomials);
/// det A = ± a_nn. Falls back to cofactor expansion if a division is not exact
/// (entries with harmonics).
pub fn det(a: &[Vec<Expr>]) -> Expr {
    let n = a.len();
    if n == 0 {
        return Expr::one();
    }
    let mut m: Vec<Vec<Expr>> = a.to_vec();
    let mut sign = false;
    let mut prev = Expr::one();
    for k in 0..n.saturating_sub(1) {
        if m[k][k].is_zero() {
            // Pivot: the row below with the fewest terms in column k.
            let Some(p) = (k + 1..n)
                .filter(|&i| !m[i][k].is_zero())
                .min_by_key(|&i| m[i][k].len())
            else {
                return Expr::zero();
            };
            m.swap(k, p);
            sign = !sign;
        }
        for i in k + 1..n {
            for j in k + 1..n {
                let t = &(&m[i][j] * &m[k][k]) - &(&m[i][k] * &m[k][j]);
                match exact_div(&t, &prev) {
                    Some(q) => m[i][j] = q,
                    None => return laplace(a),
                }
            }
            m[i][k] = Expr::zero();
        }
        prev = m[k][k].clone();
    }
    let d = m[n - 1][n - 1].clone();
    if sign {
        -d
    } else {
        d
    }
}

/// det A by cofactor expansion along the first row (exact for any entries).
pub fn laplace(a: &[Vec<Expr>]) -> Expr {
    let n = a.len();
    match n {
        0 => Expr::one(),
        1 => a[0][0].clone(),
        _ => {
            let mut out = Expr::zero();
            for j in 0..n {
                if a[0][j].is_zero() {
                    continue;
                }
                let t = &a[0][j] * &laplace(&minor(a, 0, j));
                if j % 2 == 0 {
                    out += &t;
                } else {
                    out -= &t;
                }
            }
            out
        }
    }
}

/// A without row i and column j.
pub fn minor(a: &[Vec<Expr>], i: usize, j: usize) -> Vec<Vec<Expr>> {
    a.iter()
        .enumerate()
        .filter(|(r, _)| *r != i)
        .map(|(_, row)| {
            row.iter()
                .enumerate()
                .filter(|(c, _)| *c != j)
                .map(|(_, x)| x.clone())
                .collect()
        })
        .collect()
}

/// The solution of A x = b by Cramer's rule, x_i = Σ_k b_k C_ki / det A (C the
/// cofactors), with det A; an error when det A = 0.
pub fn solve(a: &[Vec<Expr>], b: &[RatFun]) -> Result<(Vec<RatFun>, Expr), SymbolicError> {
    let n = a.len();
    let d = det(a);
    if d.is_zero() {
        return Err(SymbolicError::new("the matrix is singular (det = 0)"));
    }
    let mut x = Vec::with_capacity(n);
    for i in 0..n {
        let mut xi = RatFun::from(Expr::zero());
        for (k, bk) in b.iter().enumerate() {
            if bk.is_zero() {
                continue;
            }
            let c = det(&minor(a, k, i));
            let c = if (k + i) % 2 == 0 { c } else { -c };
            if !c.is_zero() {
                xi = &xi + &(bk * &RatFun::from(c));
            }
        }
        x.push(xi.div(&RatFun::from(d.clone()))?);
    }
    Ok((x, d))
}

/// Coefficients c_k of e = Σ_k c_k v^k (index k = power), each free of v.
pub fn coefficients(e: &Expr, v: Var) -> Vec<Expr> {
    let mut out: Vec<Expr> = Vec::new();
    for ((m, h), c) in e.terms() {
        let p = m.power(v) as usize;
        let (_, rest) = m.partition(|x| x == v);
        while out.len() <= p {
            out.push(Expr::zero());
        }
        out[p].add_term((rest, h.clone()), c.clone());
    }
    if out.is_empty() {
        out.push(Expr::zero());
    }
    out
}

/// Σ_k c_k v^k from coefficients (index = power).
pub fn from_coefficients(c: &[Expr], v: Var) -> Expr {
    let mut out = Expr::zero();
    for (k, ck) in c.iter().enumerate() {
        out += &ck.mul_monomial(&Monomial::from_factors([(v, k as u32)]));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::convert::{parse_expr, Symbols};

    fn ex(s: &str) -> Expr {
        parse_expr(s, &Symbols::default()).unwrap()
    }

    fn mat(rows: &[&[&str]]) -> Vec<Vec<Expr>> {
        rows.iter()
            .map(|r| r.iter().map(|s| ex(s)).collect())
            .collect()
    }

    #[test]
    fn bareiss_agrees_with_cofactors() {
        // See: Robotics 2, 13 Feb 2023, Ex. 3, det K̄ = K(K_P1 + K_P2) + K_P1 K_P2.
        let k = mat(&[&["K + K_P1", "-K"], &["-K", "K + K_P2"]]);
        assert_eq!(det(&k), ex("K*K_P1 + K*K_P2 + K_P1*K_P2"));
        let a = mat(&[
            &["0", "a", "b*c"],
            &["a + 1", "2", "c"],
            &["b", "c^2", "a*b - 1"],
        ]);
        assert_eq!(det(&a), laplace(&a));
        let z = mat(&[&["a", "b"], &["2*a", "2*b"]]);
        assert!(det(&z).is_zero());
    }

    #[test]
    fn cramer_solves_exactly() {
        let k = mat(&[&["K + K_P1", "-K"], &["-K", "K + K_P2"]]);
        let b = vec![RatFun::from(ex("K_P1*q1d")), RatFun::from(ex("K_P2*q2d"))];
        let (x, d) = solve(&k, &b).unwrap();
        // See: Robotics 2, 13 Feb 2023, Ex. 3, eq. (18).
        let q1 = RatFun::new(ex("K*(K_P1*q1d + K_P2*q2d) + K_P1*K_P2*q1d"), d.clone()).unwrap();
        assert!(x[0].equals(&q1));
        // K x = b back-substituted.
        for (i, row) in k.iter().enumerate() {
            let mut s = RatFun::from(Expr::zero());
            for (kij, xj) in row.iter().zip(&x) {
                s = &s + &(&RatFun::from(kij.clone()) * xj);
            }
            assert!(s.equals(&b[i]));
        }
        assert!(solve(&mat(&[&["1", "1"], &["1", "1"]]), &b).is_err());
    }

    #[test]
    fn coefficients_round_trip() {
        let s = Var::free("s");
        let sy = Symbols {
            free: ["s".to_string()].into(),
            ..Default::default()
        };
        let p = parse_expr("m*s^3 + (b1 + b2)*s^2 + k*K_I", &sy).unwrap();
        let c = coefficients(&p, s);
        assert_eq!(c.len(), 4);
        assert_eq!(c[2], ex("b1 + b2"));
        assert!(c[1].is_zero());
        assert_eq!(from_coefficients(&c, s), p);
    }
}
