//! Minimal linear parametrization of dynamic terms: `f(q, q̇, q̈) = Y(q, q̇, q̈) a`, with
//! `a` a basis of dynamic coefficients (polynomials in the dynamic parameters) and `Y`
//! free of them.
//!
//! Each entry f_i splits into Σ (function of q, q̇, q̈) × P(params); the P are vectors
//! over the monomials in the dynamic parameters with entries in Q[known] (known symbols
//! such as `a1`, `g0` may multiply a coefficient, as in the course's
//! `a_M1 = I1 + … + (m2 + m3 + m4) a1²`). A basis of their span over the field Q(known)
//! is chosen greedily among the P themselves (simplest first: one known factor before
//! mixed ones, fewer terms before more), with independence tested exactly at a rational
//! point of the known symbols; every P is then written as Σ λ_k a_k with λ_k ∈ Q[known]
//! (Cramer's rule on the few basis elements it involves), and `Y a = f` is verified
//! exactly. Independent at a point ⇒ independent over Q(known); spanning ⇒ verified;
//! so the number of coefficients is minimal. When a λ is not a polynomial, the known
//! symbols are moved into Y instead (minimal over Q) and the result says so.

#![allow(clippy::needless_range_loop)]

use crate::symbolic::ratfun::exact_div;
use crate::symbolic::{Expr, Monomial, Number, Var};
use std::collections::{BTreeMap, HashMap};

/// The result of [`parametrize`].
#[derive(Clone, Debug)]
pub struct Parametrization {
    /// The dynamic coefficients a_k.
    pub coefficients: Vec<Expr>,
    /// Y, one row per entry, one column per coefficient.
    pub y: Vec<Vec<Expr>>,
    /// The part without dynamic parameters (numeric masses, say): `f = Y a + rest`;
    /// zero in the course's exercises.
    pub rest: Vec<Expr>,
    /// `Y a + rest = f` holds exactly, entry by entry.
    pub verified: bool,
    /// The basis is minimal over Q(known symbols) (else over Q, known symbols in Y).
    pub over_known: bool,
}

/// Which parameters are dynamic.
pub struct Split<'a> {
    pub is_dynamic: &'a dyn Fn(Var) -> bool,
    /// The known symbols (take their exact test values from here).
    pub known: &'a [Var],
}

fn is_param(v: Var) -> bool {
    v.is_param()
}

/// A candidate: entry i, the q-part `outer`, the parameter polynomial `inner`.
struct Cand {
    entry: usize,
    outer: Expr,
    inner: Expr,
}

/// Splits `p` (a polynomial in parameters) into its normalized dynamic shape:
/// `p = λ · b` with λ a rational times a known monomial and b with positive display-first
/// coefficient; also whether b mixes several known monomials.
fn normalize(p: &Expr, split: &Split) -> (Expr, bool) {
    let content = p.monomial_content();
    let (known_part, _) = content.partition(|v| !(split.is_dynamic)(v));
    let b = p.div_monomial(&known_part).expect("content divides");
    // Rational content and sign from the first term in display order.
    let mut terms: Vec<_> = b.terms().collect();
    terms.sort_by_cached_key(|t| crate::symbolic::print::term_key(t.0));
    let lead = terms[0].1.clone();
    let b = b.scale(&lead.inv().expect("non-zero"));
    let groups = b
        .terms()
        .map(|((m, _), _)| m.partition(|v| !(split.is_dynamic)(v)).0)
        .collect::<std::collections::BTreeSet<Monomial>>();
    (b, groups.len() > 1)
}

/// The vector of `b` over dynamic monomials, with known symbols at the test point.
fn vector(b: &Expr, split: &Split, point: &HashMap<Var, Number>) -> BTreeMap<Monomial, Number> {
    let mut out: BTreeMap<Monomial, Number> = BTreeMap::new();
    for ((m, _), c) in b.terms() {
        let (known, dynamic) = m.partition(|v| !(split.is_dynamic)(v));
        let mut x = c.clone();
        for &(v, e) in known.factors() {
            x = &x * &point[&v].powi(e);
        }
        let slot = out.entry(dynamic).or_insert_with(Number::zero);
        *slot = &*slot + &x;
    }
    out.retain(|_, x| !x.is_zero());
    out
}

/// Coefficients of `b` over dynamic monomials, as polynomials in the known symbols.
fn poly_vector(b: &Expr, split: &Split) -> BTreeMap<Monomial, Expr> {
    let mut out: BTreeMap<Monomial, Expr> = BTreeMap::new();
    for ((m, h), c) in b.terms() {
        let (known, dynamic) = m.partition(|v| !(split.is_dynamic)(v));
        *out.entry(dynamic).or_default() += Expr::term(c.clone(), known, h.clone());
    }
    out
}

/// Incremental exact elimination over sparse vectors.
struct Echelon<K> {
    rows: Vec<(K, BTreeMap<K, Number>)>,
}

impl<K: Ord + Clone> Echelon<K> {
    fn new() -> Self {
        Echelon { rows: Vec::new() }
    }

    fn reduce(&self, v: &BTreeMap<K, Number>) -> BTreeMap<K, Number> {
        let mut v = v.clone();
        for (pivot, row) in &self.rows {
            if let Some(x) = v.get(pivot).cloned() {
                let f = &x * &row[pivot].inv().expect("pivot ≠ 0");
                for (k, r) in row {
                    let slot = v.entry(k.clone()).or_insert_with(Number::zero);
                    *slot = &*slot - &(&f * r);
                }
                v.retain(|_, x| !x.is_zero());
            }
        }
        v
    }

    /// Adds `v` when independent; returns whether it was.
    fn insert(&mut self, v: &BTreeMap<K, Number>) -> bool {
        let r = self.reduce(v);
        match r.keys().next().cloned() {
            Some(p) => {
                self.rows.push((p, r));
                true
            }
            None => false,
        }
    }
}

/// Determinant of a small matrix of polynomials (Laplace expansion along row 0).
fn det(a: &[Vec<Expr>]) -> Expr {
    let n = a.len();
    if n == 1 {
        return a[0][0].clone();
    }
    let mut out = Expr::zero();
    for j in 0..n {
        if a[0][j].is_zero() {
            continue;
        }
        let minor: Vec<Vec<Expr>> = a[1..]
            .iter()
            .map(|r| {
                r.iter()
                    .enumerate()
                    .filter(|(k, _)| *k != j)
                    .map(|(_, x)| x.clone())
                    .collect()
            })
            .collect();
        let t = &a[0][j] * &det(&minor);
        if j % 2 == 0 {
            out += t;
        } else {
            out -= t;
        }
    }
    out
}

/// Writes `p = Σ λ_k basis_k` with λ ∈ Q[known], or None.
fn express(
    p: &Expr,
    basis: &[Expr],
    split: &Split,
    point: &HashMap<Var, Number>,
) -> Option<Vec<(usize, Expr)>> {
    // Shortcut: p is a multiple of one basis element.
    for (k, b) in basis.iter().enumerate() {
        if let Some(l) = exact_div(p, b) {
            if l.vars().iter().all(|v| !(split.is_dynamic)(*v)) && &l * b == *p {
                return Some(vec![(k, l)]);
            }
        }
    }
    // Basis elements sharing a dynamic monomial with p (closure under sharing).
    let pv = poly_vector(p, split);
    let bvs: Vec<BTreeMap<Monomial, Expr>> = basis.iter().map(|b| poly_vector(b, split)).collect();
    let mut keys: std::collections::BTreeSet<Monomial> = pv.keys().cloned().collect();
    let mut involved: Vec<usize> = Vec::new();
    loop {
        let before = involved.len();
        for (k, bv) in bvs.iter().enumerate() {
            if !involved.contains(&k) && bv.keys().any(|m| keys.contains(m)) {
                involved.push(k);
                keys.extend(bv.keys().cloned());
            }
        }
        if involved.len() == before {
            break;
        }
    }
    if involved.is_empty() || involved.len() > 8 {
        return None;
    }
    // Pick pivot rows (dynamic monomials) where the involved columns are independent
    // at the test point.
    let r = involved.len();
    let all_rows: Vec<Monomial> = keys.iter().cloned().collect();
    let at = |e: &Expr| -> Number {
        let mut x = Number::zero();
        for ((m, _), c) in e.terms() {
            let mut t = c.clone();
            for &(v, k) in m.factors() {
                t = &t * &point[&v].powi(k);
            }
            x = &x + &t;
        }
        x
    };
    // Columns as row-vectors over the involved basis: select rows greedily.
    let mut ech = Echelon::new();
    let mut rows = Vec::new();
    for m in &all_rows {
        let v: BTreeMap<usize, Number> = involved
            .iter()
            .enumerate()
            .filter_map(|(c, &k)| {
                let x = bvs[k].get(m).map(&at).unwrap_or_else(Number::zero);
                (!x.is_zero()).then_some((c, x))
            })
            .collect();
        if ech.insert(&v) {
            rows.push(m.clone());
            if rows.len() == r {
                break;
            }
        }
    }
    if rows.len() < r {
        return None;
    }
    let a: Vec<Vec<Expr>> = rows
        .iter()
        .map(|m| {
            involved
                .iter()
                .map(|&k| bvs[k].get(m).cloned().unwrap_or_default())
                .collect()
        })
        .collect();
    let rhs: Vec<Expr> = rows
        .iter()
        .map(|m| pv.get(m).cloned().unwrap_or_default())
        .collect();
    let d = det(&a);
    if d.is_zero() {
        return None;
    }
    let mut out = Vec::new();
    for c in 0..r {
        let mut ac = a.clone();
        for i in 0..r {
            ac[i][c] = rhs[i].clone();
        }
        let dc = det(&ac);
        if dc.is_zero() {
            continue;
        }
        let l = exact_div(&dc, &d)?;
        out.push((involved[c], l));
    }
    let total = out
        .iter()
        .fold(Expr::zero(), |acc, (k, l)| acc + l * &basis[*k]);
    (total == *p).then_some(out)
}

/// Test values of the known symbols: distinct rationals unlikely to be special.
fn test_point(known: &[Var], seed: i64) -> HashMap<Var, Number> {
    known
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let k = i as i64 + seed;
            (*v, Number::ratio(37 + 17 * k, 11 + 3 * k))
        })
        .collect()
}

/// The minimal linear parametrization of `entries` (see the module header).
pub fn parametrize(entries: &[Expr], split: &Split) -> Parametrization {
    for seed in 0..3 {
        if let Some(p) = attempt(entries, split, seed, true) {
            return p;
        }
    }
    attempt(entries, split, 0, false).expect("over Q every λ is a rational")
}

fn attempt(
    entries: &[Expr],
    split: &Split,
    seed: i64,
    over_known: bool,
) -> Option<Parametrization> {
    let point = test_point(split.known, seed);
    // Over Q: known symbols go to the outer part.
    let inner_var = |v: Var| {
        if over_known {
            is_param(v)
        } else {
            (split.is_dynamic)(v)
        }
    };
    let mut cands = Vec::new();
    for (i, e) in entries.iter().enumerate() {
        let mut parts = e.split(inner_var);
        // Constant functions of q first, then by degree, then display order: the
        // coefficients are numbered by first appearance, as the course numbers them.
        let key = |o: &Expr| o.terms().next().map(|(k, _)| k.clone()).expect("one term");
        let rank = |o: &Expr| {
            let (m, h) = key(o);
            let deg: u32 = m
                .factors()
                .iter()
                .filter(|f| f.0.joint_q().is_some())
                .map(|f| f.1)
                .sum();
            (h != crate::symbolic::Harmonic::One, deg)
        };
        parts.sort_by(|a, b| {
            rank(&a.0)
                .cmp(&rank(&b.0))
                .then_with(|| crate::symbolic::print::term_order(&key(&a.0), &key(&b.0)))
        });
        for (outer, inner) in parts {
            cands.push(Cand {
                entry: i,
                outer,
                inner,
            });
        }
    }
    // Distinct normalized shapes, in order of first appearance.
    let mut shapes: Vec<(Expr, bool)> = Vec::new();
    let mut index: HashMap<Expr, usize> = HashMap::new();
    for c in &cands {
        if c.inner.vars().iter().all(|v| !(split.is_dynamic)(*v)) {
            continue; // no dynamic parameter: stays in Y
        }
        let (b, mixed) = normalize(&c.inner, split);
        if !index.contains_key(&b) {
            index.insert(b.clone(), shapes.len());
            shapes.push((b, mixed));
        }
    }
    let mut order: Vec<usize> = (0..shapes.len()).collect();
    order.sort_by_key(|&k| (shapes[k].1, shapes[k].0.len(), k));
    let mut ech = Echelon::new();
    let mut chosen: Vec<usize> = Vec::new();
    for k in order {
        if ech.insert(&vector(&shapes[k].0, split, &point)) {
            chosen.push(k);
        }
    }
    chosen.sort(); // numbered by first appearance
    let basis: Vec<Expr> = chosen.iter().map(|&k| shapes[k].0.clone()).collect();
    let n = entries.len();
    let p = basis.len();
    let mut y = vec![vec![Expr::zero(); p]; n];
    let mut rest = vec![Expr::zero(); n];
    let mut cache: HashMap<Expr, Vec<(usize, Expr)>> = HashMap::new();
    for c in &cands {
        if c.inner.vars().iter().all(|v| !(split.is_dynamic)(*v)) {
            rest[c.entry] += &c.outer * &c.inner;
            continue;
        }
        let lambdas = match cache.get(&c.inner) {
            Some(l) => l.clone(),
            None => {
                let l = express(&c.inner, &basis, split, &point)?;
                cache.insert(c.inner.clone(), l.clone());
                l
            }
        };
        for (k, l) in lambdas {
            y[c.entry][k] += &c.outer * &l;
        }
    }
    let verified = (0..n).all(|i| {
        let total = (0..p).fold(rest[i].clone(), |acc, k| acc + &y[i][k] * &basis[k]);
        total == entries[i]
    });
    if !verified {
        return None;
    }
    // Independence is exact at the test point (the echelon form kept only independent
    // vectors); spanning is the verified identity.
    Some(Parametrization {
        coefficients: basis,
        y,
        rest,
        verified,
        over_known,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::{parse_expr, Symbols};

    fn ex(s: &str) -> Expr {
        parse_expr(s, &Symbols::default()).unwrap()
    }

    #[test]
    fn a_mixed_coefficient_absorbs_known_symbols() {
        let known = [Var::param("a1"), Var::param("g0")];
        let dynamic = |v: Var| is_param(v) && !known.contains(&v);
        let split = Split {
            is_dynamic: &dynamic,
            known: &known,
        };
        // g of the RRPR robot (4 Feb 2021, Ex. 1, corrected model).
        let g = [
            ex("(m1*dc1 + (m2 + m3 + m4)*a1)*g0*cos(q1) + ((m3 + m4)*q3 - m3*dc3)*g0*cos(q1 + q2) + m4*dc4*g0*cos(q1 + q2 + q4)"),
            ex("((m3 + m4)*q3 - m3*dc3)*g0*cos(q1 + q2) + m4*dc4*g0*cos(q1 + q2 + q4)"),
            ex("(m3 + m4)*g0*sin(q1 + q2)"),
            ex("m4*dc4*g0*cos(q1 + q2 + q4)"),
        ];
        let p = parametrize(&g, &split);
        assert!(p.verified && p.over_known);
        assert_eq!(p.coefficients.len(), 4);
        assert!(p.coefficients.contains(&ex("m1*dc1 + (m2 + m3 + m4)*a1")));
        assert!(p.coefficients.contains(&ex("m3*dc3")));
    }

    #[test]
    fn combinations_are_solved_with_known_coefficients() {
        let known = [Var::param("a")];
        let dynamic = |v: Var| is_param(v) && !known.contains(&v);
        let split = Split {
            is_dynamic: &dynamic,
            known: &known,
        };
        // x + a y is spanned by x and y: 2 coefficients, λ = a.
        let f = [ex("x*q1 + y*q2"), ex("(x + a*y)*q1^2")];
        let p = parametrize(&f, &split);
        assert!(p.verified);
        assert_eq!(p.coefficients.len(), 2);
    }
}
