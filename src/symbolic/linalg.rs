//! Exact linear algebra over the canonical ring, for small matrices of polynomials:
//! determinants (fraction-free expansion by minors with memoization), linear solves by
//! Cramer's rule into rational functions, the null space of a matrix of rational
//! functions, and the coefficients of a polynomial in one variable (the Laplace `s` of a
//! characteristic polynomial).
//!
//! Every growing operation can run under a [`StageBudget`] (term products and terms per
//! expression) that ends in an error naming its stage instead of running for minutes.
//!
//! Matrices are `&[Vec<Expr>]`, square, row-major; sizes are those of exercises (≤ 8).

use std::collections::BTreeMap;

use super::expr::{Expr, Monomial, Var};
use super::ratfun::RatFun;
use super::SymbolicError;

/// The work allowed to one symbolic stage: `work` counts term products (the cost of
/// multiplying expressions of a and b terms is a·b), `terms` bounds every intermediate
/// expression. Exceeding either is an error that names the stage.
#[derive(Clone, Debug)]
pub struct StageBudget {
    /// What is being computed (`characteristic polynomial det P(s)`), for the message.
    pub stage: String,
    work: u64,
    max_work: u64,
    max_terms: usize,
}

/// The default work of one stage: about a second of term products.
pub const STAGE_WORK: u64 = 4_000_000;

/// The default largest expression of one stage [terms].
pub const STAGE_TERMS: usize = 200_000;

impl StageBudget {
    /// A budget of `max_work` term products and `max_terms` terms per expression.
    pub fn new(stage: impl Into<String>, max_work: u64, max_terms: usize) -> Self {
        StageBudget {
            stage: stage.into(),
            work: 0,
            max_work,
            max_terms,
        }
    }

    /// The default budget of one stage ([`STAGE_WORK`], [`STAGE_TERMS`]).
    pub fn stage(stage: impl Into<String>) -> Self {
        StageBudget::new(stage, STAGE_WORK, STAGE_TERMS)
    }

    /// No limit (for callers whose sizes are bounded by construction).
    pub fn unlimited() -> Self {
        StageBudget::new("unbounded", u64::MAX, usize::MAX)
    }

    /// Term products spent so far.
    pub fn spent(&self) -> u64 {
        self.work
    }

    /// Spends `products` term products; an error past the budget or after Ctrl-C.
    pub fn charge(&mut self, products: u64) -> Result<(), SymbolicError> {
        if crate::symbolic::interrupt::requested() {
            return Err(SymbolicError::new(format!(
                "interrupted (Ctrl-C) in the symbolic {} after {} term products",
                self.stage, self.work
            )));
        }
        self.work = self.work.saturating_add(products);
        if self.work > self.max_work {
            return Err(SymbolicError::new(format!(
                "the symbolic {} exceeds its budget of {} term products",
                self.stage, self.max_work
            )));
        }
        Ok(())
    }

    /// Checks the size of an intermediate expression.
    pub fn size(&self, e: &Expr) -> Result<(), SymbolicError> {
        if e.len() > self.max_terms {
            return Err(SymbolicError::new(format!(
                "the symbolic {} grows past {} terms in one expression",
                self.stage, self.max_terms
            )));
        }
        Ok(())
    }

    /// a · b, charged and size-checked: a·b term products, each weighted by
    /// (1 + w_a + w_b)² for coefficients of w 64-bit words beyond the first (big
    /// multinomial coefficients make every product dearer).
    pub fn mul(&mut self, a: &Expr, b: &Expr) -> Result<Expr, SymbolicError> {
        let weight = (1 + words(a) + words(b)).pow(2);
        let products = (a.len() as u64).saturating_mul(b.len() as u64);
        self.charge(products.saturating_mul(weight))?;
        let p = a * b;
        self.size(&p)?;
        Ok(p)
    }

    /// a · b of rational functions, charged by the products of their parts (weighted by
    /// coefficient length as in [`StageBudget::mul`]).
    pub fn mul_ratfun(&mut self, a: &RatFun, b: &RatFun) -> Result<RatFun, SymbolicError> {
        let (an, ad, bn, bd) = (a.num.len(), a.den.len(), b.num.len(), b.den.len());
        let products = ((an * bd + ad * bn) as u64 + (an * bn + ad * bd) as u64) * 2;
        self.charge(products.saturating_mul(ratfun_weight(a, b)))?;
        let p = a * b;
        self.size(&p.num)?;
        self.size(&p.den)?;
        Ok(p)
    }

    /// a + b of rational functions, charged by the cross products (weighted by coefficient
    /// length as in [`StageBudget::mul`]).
    pub fn add_ratfun(&mut self, a: &RatFun, b: &RatFun) -> Result<RatFun, SymbolicError> {
        let (an, ad, bn, bd) = (a.num.len(), a.den.len(), b.num.len(), b.den.len());
        let products = ((an * bd + ad * bn + ad * bd) as u64) * 2;
        self.charge(products.saturating_mul(ratfun_weight(a, b)))?;
        let p = a + b;
        self.size(&p.num)?;
        self.size(&p.den)?;
        Ok(p)
    }

    /// [`StageBudget::add_ratfun`] with `a` taken by value (its numerator reused when
    /// the denominators are equal): the same charge, sum and size checks.
    pub fn add_ratfun_into(&mut self, a: RatFun, b: &RatFun) -> Result<RatFun, SymbolicError> {
        let (an, ad, bn, bd) = (a.num.len(), a.den.len(), b.num.len(), b.den.len());
        let products = ((an * bd + ad * bn + ad * bd) as u64) * 2;
        self.charge(products.saturating_mul(ratfun_weight(&a, b)))?;
        let p = a.add_into(b);
        self.size(&p.num)?;
        self.size(&p.den)?;
        Ok(p)
    }

    /// e[v := by] for a polynomial `by`, every power and product charged (a declared
    /// value substituted into the model).
    pub fn subst(&mut self, e: &Expr, v: Var, by: &Expr) -> Result<Expr, SymbolicError> {
        let mut powers = vec![Expr::one()];
        let mut out = Expr::zero();
        for ((m, h), c) in e.terms() {
            let p = m.power(v) as usize;
            let (_, rest) = m.partition(|x| x == v);
            let t = Expr::term(c.clone(), rest, h.clone());
            while powers.len() <= p {
                let next = self.mul(powers.last().expect("1 is first"), by)?;
                powers.push(next);
            }
            out += &self.mul(&t, &powers[p])?;
            self.size(&out)?;
        }
        Ok(out)
    }
}

/// The largest coefficient of e in 64-bit words beyond the first (numerator plus
/// denominator; surds by their rational parts).
fn words(e: &Expr) -> u64 {
    e.terms()
        .map(|(_, c)| match c.as_rational() {
            Some(q) => q.numer().bits() + q.denom().bits(),
            None => c
                .parts()
                .iter()
                .map(|(_, q)| q.numer().bits() + q.denom().bits())
                .sum(),
        })
        .max()
        .unwrap_or(0)
        / 64
}

/// (1 + w_a + w_b)² for the longest coefficients of two rational functions, w in 64-bit
/// words beyond the first: the cost factor of one product of their terms.
fn ratfun_weight(a: &RatFun, b: &RatFun) -> u64 {
    let wa = words(&a.num).max(words(&a.den));
    let wb = words(&b.num).max(words(&b.den));
    (1 + wa + wb).saturating_pow(2)
}

/// det A by expansion along the rows with memoized minors (fraction-free, exact for any
/// entries, harmonics included): with D_S the determinant of rows 0..|S| and the columns
/// S, D_S = Σ_{j∈S} (−1)^{#{i∈S: i>j}} a_{|S|−1, j} D_{S∖j}, D_∅ = 1; det A = D_{all}.
/// Σ_k C(n,k)(n−k) = n 2^{n−1} products at most, fewer for sparse (banded) matrices.
pub fn det(a: &[Vec<Expr>]) -> Expr {
    det_within(a, &mut StageBudget::unlimited()).expect("an unlimited budget")
}

/// [`det`] under a budget.
pub fn det_within(a: &[Vec<Expr>], budget: &mut StageBudget) -> Result<Expr, SymbolicError> {
    let n = a.len();
    if n > 64 {
        return Err(SymbolicError::new(format!(
            "the symbolic {} has a {n}×{n} determinant (at most 64×64)",
            budget.stage
        )));
    }
    let mut minors: BTreeMap<u64, Expr> = BTreeMap::from([(0, Expr::one())]);
    for (k, row) in a.iter().enumerate() {
        let mut next: BTreeMap<u64, Expr> = BTreeMap::new();
        for (mask, d) in &minors {
            for (j, x) in row.iter().enumerate() {
                if mask & (1 << j) != 0 || x.is_zero() {
                    continue;
                }
                let t = budget.mul(x, d)?;
                let entry = next.entry(mask | (1 << j)).or_default();
                if (mask >> j).count_ones() % 2 == 0 {
                    *entry += &t;
                } else {
                    *entry -= &t;
                }
                budget.size(entry)?;
            }
        }
        next.retain(|_, d| !d.is_zero());
        if next.is_empty() || k + 1 == n {
            return Ok(next.into_values().next().unwrap_or_else(Expr::zero));
        }
        minors = next;
    }
    Ok(Expr::one())
}

/// det A by cofactor expansion along the first row (exact for any entries; n! terms:
/// kept as the independent check of [`det`]).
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
    solve_within(a, b, &mut StageBudget::unlimited())
}

/// [`solve`] under a budget.
pub fn solve_within(
    a: &[Vec<Expr>],
    b: &[RatFun],
    budget: &mut StageBudget,
) -> Result<(Vec<RatFun>, Expr), SymbolicError> {
    let n = a.len();
    let d = det_within(a, budget)?;
    if d.is_zero() {
        return Err(SymbolicError::new("the matrix is singular (det = 0)"));
    }
    let den = RatFun::from(d.clone());
    let mut x = Vec::with_capacity(n);
    for i in 0..n {
        let mut xi = RatFun::from(Expr::zero());
        for (k, bk) in b.iter().enumerate() {
            if bk.is_zero() {
                continue;
            }
            let c = det_within(&minor(a, k, i), budget)?;
            let c = if (k + i) % 2 == 0 { c } else { -c };
            if !c.is_zero() {
                let t = budget.mul_ratfun(bk, &RatFun::from(c))?;
                xi = budget.add_ratfun(&xi, &t)?;
            }
        }
        budget.charge((xi.num.len() * d.len()) as u64)?;
        x.push(xi.div(&den)?);
    }
    Ok((x, d))
}

/// cᵀ A⁻¹ b = Σ_k b_k (Σ_i c_i C_ki) / det A: Cramer's rule for one linear form of the
/// solution, with a single division (a transfer function y(s)/u(s)); an error when
/// det A = 0. `c` may be shorter than A (missing entries are zero).
pub fn linear_form_within(
    a: &[Vec<Expr>],
    b: &[RatFun],
    c: &[Expr],
    budget: &mut StageBudget,
) -> Result<RatFun, SymbolicError> {
    let d = det_within(a, budget)?;
    if d.is_zero() {
        return Err(SymbolicError::new("the matrix is singular (det = 0)"));
    }
    let mut num = RatFun::from(Expr::zero());
    for (k, bk) in b.iter().enumerate().filter(|(_, bk)| !bk.is_zero()) {
        let mut p = Expr::zero();
        for (i, ci) in c.iter().enumerate().filter(|(_, ci)| !ci.is_zero()) {
            let cof = det_within(&minor(a, k, i), budget)?;
            let t = budget.mul(ci, &cof)?;
            if (k + i) % 2 == 0 {
                p += &t;
            } else {
                p -= &t;
            }
        }
        let t = budget.mul_ratfun(bk, &RatFun::from(p))?;
        num = budget.add_ratfun(&num, &t)?;
    }
    budget.charge((num.num.len() * d.len()) as u64)?;
    num.div(&RatFun::from(d))
}

/// The general solution of A x = b (A m×n) over rational functions by Gauss–Jordan
/// elimination, with the generic rank (a pivot is any entry not identically zero):
/// `None` when the system is inconsistent, else a particular solution (free unknowns
/// 0) and a basis of the null space of A.
#[allow(clippy::type_complexity)]
pub fn solve_general(
    a: &[Vec<RatFun>],
    b: &[RatFun],
    budget: &mut StageBudget,
) -> Result<Option<(Vec<RatFun>, Vec<Vec<RatFun>>)>, SymbolicError> {
    let (m, n) = (a.len(), a.first().map_or(0, Vec::len));
    let mut rows: Vec<Vec<RatFun>> = a
        .iter()
        .zip(b)
        .map(|(r, bi)| r.iter().chain([bi]).cloned().collect())
        .collect();
    let mut pivots = Vec::new();
    for col in 0..n {
        let r = pivots.len();
        let size = |x: &RatFun| x.num.len() + x.den.len();
        let Some(p) = (r..m)
            .filter(|&i| !rows[i][col].is_zero())
            .min_by_key(|&i| size(&rows[i][col]))
        else {
            continue;
        };
        rows.swap(r, p);
        eliminate(&mut rows, r, col, budget)?;
        pivots.push(col);
    }
    if rows[pivots.len()..].iter().any(|r| !r[n].is_zero()) {
        return Ok(None);
    }
    let zero = RatFun::from(Expr::zero());
    let mut x = vec![zero.clone(); n];
    for (k, &c) in pivots.iter().enumerate() {
        x[c] = rows[k][n].clone();
    }
    let mut null = Vec::new();
    for f in (0..n).filter(|c| !pivots.contains(c)) {
        let mut v = vec![zero.clone(); n];
        v[f] = RatFun::from(Expr::one());
        for (k, &c) in pivots.iter().enumerate() {
            v[c] = -&rows[k][f];
        }
        null.push(v);
    }
    Ok(Some((x, null)))
}

/// One Gauss–Jordan step: row r scaled to a unit pivot in `col`, `col` cleared in the
/// other rows.
fn eliminate(
    rows: &mut [Vec<RatFun>],
    r: usize,
    col: usize,
    budget: &mut StageBudget,
) -> Result<(), SymbolicError> {
    let inv = rows[r][col].inv()?;
    for j in col..rows[r].len() {
        rows[r][j] = budget.mul_ratfun(&rows[r][j], &inv)?;
    }
    let pivot = rows[r].clone();
    for (i, row) in rows.iter_mut().enumerate() {
        if i == r || row[col].is_zero() {
            continue;
        }
        let f = row[col].clone();
        for j in col..row.len() {
            let t = budget.mul_ratfun(&f, &pivot[j])?;
            row[j] = budget.add_ratfun(&row[j], &-&t)?;
        }
    }
    Ok(())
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
    fn memoized_minors_agree_with_cofactors() {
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
    fn memoized_minors_agree_with_cofactors_on_harmonics_and_bands() {
        let a = mat(&[
            &["a + b", "c", "0", "1"],
            &["2", "a*b - 1", "c^2", "0"],
            &["0", "b", "a", "c - 2"],
            &["a", "0", "1", "b*c"],
        ]);
        assert_eq!(det(&a), laplace(&a));
        let c1 = Expr::cos(&[(1, 1)]);
        let s1 = Expr::sin(&[(1, 1)]);
        let r = vec![vec![c1.clone(), -&s1], vec![s1.clone(), c1.clone()]];
        assert_eq!(det(&r), laplace(&r));
        assert_eq!(det(&r), Expr::one());
    }

    #[test]
    fn a_budget_names_its_stage() {
        // A full 6×6 matrix of distinct symbols: 720 terms.
        let names: Vec<Vec<String>> = (0..6)
            .map(|i| (0..6).map(|j| format!("x{i}{j}")).collect())
            .collect();
        let a: Vec<Vec<Expr>> = names
            .iter()
            .map(|r| r.iter().map(|s| Expr::param(s)).collect())
            .collect();
        assert_eq!(det(&a).len(), 720);
        let mut b = StageBudget::new("test determinant", u64::MAX, 100);
        let e = det_within(&a, &mut b).unwrap_err();
        assert!(e.message.contains("test determinant"), "{e}");
        assert!(e.message.contains("100 terms"), "{e}");
        let mut b = StageBudget::new("test determinant", 50, usize::MAX);
        assert!(det_within(&a, &mut b)
            .unwrap_err()
            .message
            .contains("50 term products"));
    }

    #[test]
    fn general_solutions_of_singular_systems() {
        // A spring between two masses: K = k [1 −1; −1 1], ker K = span(1, 1).
        let k: Vec<Vec<RatFun>> = mat(&[&["k", "-k"], &["-k", "k"]])
            .into_iter()
            .map(|r| r.into_iter().map(RatFun::from).collect())
            .collect();
        let zero = RatFun::from(Expr::zero());
        let mut b = StageBudget::unlimited();
        let (x, null) = solve_general(&k, &[zero.clone(), zero.clone()], &mut b)
            .unwrap()
            .unwrap();
        assert!(x.iter().all(RatFun::is_zero));
        assert_eq!(null.len(), 1);
        assert!(null[0][0].equals(&null[0][1]));
        // K q = (F, 0) has no solution.
        let f = RatFun::from(ex("F"));
        assert!(solve_general(&k, &[f.clone(), zero.clone()], &mut b)
            .unwrap()
            .is_none());
        // K q = (F, −F): q = (F/k, 0) + c (1, 1).
        let (x, _) = solve_general(&k, &[f.clone(), -&f], &mut b)
            .unwrap()
            .unwrap();
        assert!(x[0].equals(&RatFun::new(ex("F"), ex("k")).unwrap()));
        assert!(x[1].is_zero());
    }

    #[test]
    fn a_linear_form_of_the_solution_is_cramer() {
        let k = mat(&[&["K + K_P1", "-K"], &["-K", "K + K_P2"]]);
        let b = vec![RatFun::from(ex("K_P1*q1d")), RatFun::from(ex("K_P2*q2d"))];
        let (x, _) = solve(&k, &b).unwrap();
        let c = [ex("2"), ex("-1")];
        let y = linear_form_within(&k, &b, &c, &mut StageBudget::unlimited()).unwrap();
        let direct = &x[0].scale(&crate::symbolic::Number::int(2)) - &x[1];
        assert!(y.equals(&direct));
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
