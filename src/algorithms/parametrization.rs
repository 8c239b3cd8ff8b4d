//! Minimal linear parametrization of dynamic terms: `f(q, q̇, q̈) = Y(q, q̇, q̈) a + rest`,
//! with `a` a basis of dynamic coefficients (polynomials in the dynamic parameters), `Y`
//! free of them and `rest` the part without any dynamic parameter (numeric masses).
//!
//! Each entry f_i splits into Σ (function of q, q̇, q̈) × P(params); the P are vectors
//! over the monomials in the dynamic parameters with entries in Q[known] (known symbols
//! such as `a1`, `g0` may multiply a coefficient, as in the course's
//! `a_M1 = I1 + … + (m2 + m3 + m4) a1²`), and their terms free of dynamic parameters go
//! to `rest`. A basis of the span of the P over the field K = Q(√2, √3, …)(known) is
//! chosen greedily among the P themselves (simplest first: one known factor before mixed
//! ones, fewer terms before more), by exact elimination over the numbers of the core
//! (rationals and the radicals of constant angles, a field inside the reals) with the
//! known symbols at a rational point; the elimination remembers how each row combines
//! the chosen P, so every P is written as Σ λ_k a_k: exactly when no known symbol is
//! involved, otherwise with the values at the point as a guess and, when the λ depend
//! on the known symbols, by Cramer's rule over Q[known] (fraction-free determinants).
//! `Y a + rest = f` is verified exactly. Independent at a point ⇒ independent over K;
//! spanning ⇒ verified; so the number of coefficients is the rank over the reals of
//! the stacked regressor, i.e. minimal. When a λ is not a polynomial (or the point was
//! special three times), the same span gets another basis: the chosen P in reduced
//! echelon form over Q(known) (Gauss–Jordan over [`RatFun`]); when every entry of it
//! is a polynomial, each P is Σ_k P[pivot_k] row_k with polynomial multipliers, and
//! the count is still the rank over R(known). Only when that fails too (a reduced row
//! that is not polynomial, or floating coefficients, whose zero tests the rational
//! elimination cannot make) are the known symbols moved into Y (minimal over the
//! numbers, where every λ is a number and the elimination always succeeds) and the
//! result says so.

#![allow(clippy::needless_range_loop)] // index loops over Y's rows and columns

use crate::symbolic::expr::Key;
use crate::symbolic::linalg::det;
use crate::symbolic::ratfun::{exact_div, RatFun};
use crate::symbolic::{Budget, Expr, Harmonic, Monomial, Number, SymbolicError, Var};
use std::borrow::Cow;
use std::cell::RefCell;
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// The work allowance of one parametrization (term products and elimination steps):
/// the shipped exercises use below 1 % of it.
pub const BUDGET: u64 = 20_000_000;

/// Cramer's rule over Q[known] is used for at most this many coupled coefficients
/// (beyond, the known symbols go into Y).
const MAX_CRAMER: usize = 8;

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

impl Split<'_> {
    fn dynamic(&self, v: Var) -> bool {
        (self.is_dynamic)(v)
    }

    fn has_dynamic(&self, m: &Monomial) -> bool {
        m.factors().iter().any(|f| self.dynamic(f.0))
    }
}

/// A candidate: entry i, the q-part `outer`, the dynamic part of its parameter
/// polynomial (`inner`, an index into [`Candidates::inners`]).
struct Cand {
    entry: usize,
    /// The key of the unit-coefficient term `outer` (kept as a key: one map per
    /// candidate is not allocated).
    outer: Key,
    inner: usize,
}

/// `outer · l` as terms (`outer` a unit term, `l` free of harmonics, as every
/// multiplier is): `(m_outer m, h_outer) c` per term `m c` of `l`, the terms and
/// coefficients of `Expr::term(1, outer) · l`, spending its [`Expr::product_cost`].
/// A multiplier with a harmonic takes the general product.
fn times_outer(
    outer: &Key,
    l: &Expr,
    budget: &Budget,
) -> Result<Vec<(Key, Number)>, SymbolicError> {
    if l.terms().any(|((_, h), _)| *h != Harmonic::One) {
        let o = Expr::term(Number::one(), outer.0.clone(), outer.1.clone());
        return Ok(o.mul_within(l, budget)?.terms.into_iter().collect());
    }
    let f = 1 + (Number::one().bits() + l.max_bits()) / 64;
    budget.spend((l.len() as u64).saturating_mul(f * f))?;
    Ok(l.terms()
        .map(|((m, _), c)| ((outer.0.mul(m), outer.1.clone()), c.clone()))
        .collect())
}

/// Splits `p` (a polynomial in parameters) into its normalized dynamic shape:
/// `p = λ · b` with λ a rational times a known monomial and b with positive display-first
/// coefficient; also whether b mixes several known monomials.
fn normalize(p: &Expr, split: &Split) -> (Expr, bool) {
    if only_dynamic(p, split) {
        // No known symbol: the known content is 1 and every term's known part is 1.
        return (p.scale(&lead_inverse(p)), false);
    }
    let content = p.monomial_content();
    let (known_part, _) = content.partition(|v| !split.dynamic(v));
    let b = p.div_monomial(&known_part).expect("content divides");
    let b = b.scale(&lead_inverse(&b));
    let groups = b
        .terms()
        .map(|((m, _), _)| m.partition(|v| !split.dynamic(v)).0)
        .collect::<BTreeSet<Monomial>>();
    (b, groups.len() > 1)
}

/// The inverse of the coefficient of `b`'s first term in display order (its rational
/// content and sign).
fn lead_inverse(b: &Expr) -> Number {
    let first = b
        .terms()
        .min_by_key(|t| crate::symbolic::order::term_key(t.0));
    let lead = first.expect("a shape has terms").1;
    lead.inv().expect("a term's coefficient is non-zero")
}

/// Every variable of `p` is a dynamic parameter.
fn only_dynamic(p: &Expr, split: &Split) -> bool {
    p.terms()
        .all(|((m, _), _)| m.factors().iter().all(|f| split.dynamic(f.0)))
}

/// Exact test values of the known symbols, with their powers computed once.
struct Point {
    values: HashMap<Var, Number>,
    powers: RefCell<HashMap<(Var, u32), Number>>,
}

impl Point {
    /// Distinct rationals unlikely to be special.
    fn new(known: &[Var], seed: i64) -> Self {
        let values = known
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let k = i as i64 + seed;
                (*v, Number::ratio(37 + 17 * k, 11 + 3 * k))
            })
            .collect();
        Point {
            values,
            powers: RefCell::new(HashMap::new()),
        }
    }

    /// The value of a monomial in known symbols.
    fn monomial(&self, m: &Monomial) -> Number {
        let mut x = Number::one();
        for &(v, e) in m.factors() {
            let mut powers = self.powers.borrow_mut();
            let p = powers
                .entry((v, e))
                .or_insert_with(|| self.values[&v].powi(e));
            x = &x * p;
        }
        x
    }
}

/// The vector of `b` over dynamic monomials, with known symbols at the test point.
fn vector(b: &Expr, split: &Split, point: &Point) -> BTreeMap<Monomial, Number> {
    let mut out: BTreeMap<Monomial, Number> = BTreeMap::new();
    for ((m, _), c) in b.terms() {
        let (known, dynamic) = m.partition(|v| !split.dynamic(v));
        let x = c * &point.monomial(&known);
        let slot = out.entry(dynamic).or_insert_with(Number::zero);
        *slot = &*slot + &x;
    }
    out.retain(|_, x| !x.is_zero());
    out
}

/// The value of a polynomial in the known symbols at the point.
fn value(e: &Expr, point: &Point) -> Number {
    e.terms().fold(Number::zero(), |acc, ((m, _), c)| {
        &acc + &(c * &point.monomial(m))
    })
}

/// Coefficients of `b` over dynamic monomials, as polynomials in the known symbols.
fn poly_vector(b: &Expr, split: &Split) -> BTreeMap<Monomial, Expr> {
    let mut out: BTreeMap<Monomial, Expr> = BTreeMap::new();
    for ((m, h), c) in b.terms() {
        let (known, dynamic) = m.partition(|v| !split.dynamic(v));
        *out.entry(dynamic).or_default() += Expr::term(c.clone(), known, h.clone());
    }
    out
}

type Sparse<K> = BTreeMap<K, Number>;

/// One row of an [`Echelon`]: its pivot, its entries, and the combination of inserted
/// vectors (by id) it equals.
struct Row<K> {
    pivot: K,
    v: Sparse<K>,
    comb: Sparse<usize>,
}

/// Incremental exact elimination over sparse vectors that remembers, for each row, the
/// combination of inserted vectors it equals.
struct Echelon<K> {
    rows: Vec<Row<K>>,
}

/// `acc -= f · x` over sparse vectors.
fn sub_scaled<K: Ord + Clone>(acc: &mut Sparse<K>, f: &Number, x: &Sparse<K>) {
    for (k, r) in x {
        let slot = acc.entry(k.clone()).or_insert_with(Number::zero);
        *slot = &*slot - &(f * r);
    }
    acc.retain(|_, x| !x.is_zero());
}

impl<K: Ord + Clone> Echelon<K> {
    fn new() -> Self {
        Echelon { rows: Vec::new() }
    }

    /// `v = rem + Σ f_i row_i`: returns `rem` and `Σ f_i comb_i`.
    fn reduce(
        &self,
        v: &Sparse<K>,
        budget: &Budget,
    ) -> Result<(Sparse<K>, Sparse<usize>), SymbolicError> {
        let mut v = v.clone();
        let scale = magnitude(v.values());
        let mut comb = Sparse::new();
        for row in &self.rows {
            if let Some(x) = v.get(&row.pivot).cloned() {
                budget.spend((row.v.len() + row.comb.len()) as u64)?;
                let f = &x * &row.v[&row.pivot].inv().expect("a pivot is non-zero");
                sub_scaled(&mut v, &f, &row.v);
                sub_scaled(&mut comb, &-&f, &row.comb);
                v.retain(|_, x| !negligible(x, scale));
            }
        }
        Ok((v, comb))
    }

    /// Adds `v` (the inserted vector number `id`) when independent; returns whether it
    /// was.
    fn insert(&mut self, id: usize, v: &Sparse<K>, budget: &Budget) -> Result<bool, SymbolicError> {
        let (rem, comb) = self.reduce(v, budget)?;
        let Some(pivot) = rem.keys().next().cloned() else {
            return Ok(false);
        };
        // rem = v − Σ f_i row_i, so its combination is {id: 1} − Σ f_i comb_i.
        let mut own = Sparse::from([(id, Number::one())]);
        sub_scaled(&mut own, &Number::one(), &comb);
        self.rows.push(Row {
            pivot,
            v: rem,
            comb: own,
        });
        Ok(true)
    }
}

/// The minimal linear parametrization of `entries` (see the module header); an error
/// when the work exceeds `budget`.
pub fn parametrize(
    entries: &[Expr],
    split: &Split,
    budget: &Budget,
) -> Result<Parametrization, SymbolicError> {
    if !entries.iter().any(|e| has_dynamic_term(e, split)) {
        return Ok(without_parameters(entries.to_vec()));
    }
    by_elimination(entries, split, budget)
}

/// [`parametrize`] by the candidates and the elimination (any entries).
fn by_elimination(
    entries: &[Expr],
    split: &Split,
    budget: &Budget,
) -> Result<Parametrization, SymbolicError> {
    let over_known = candidates(entries, split, true);
    for seed in 0..3 {
        if let Some(found) = attempt(entries, &over_known, split, seed, budget)? {
            return Ok(found.with(over_known.rest, true));
        }
    }
    if let Some(found) = attempt_reduced(entries, &over_known, split, budget)? {
        return Ok(found.with(over_known.rest, true));
    }
    let over_q = candidates(entries, split, false);
    let found = attempt(entries, &over_q, split, 0, budget)?.ok_or_else(|| {
        SymbolicError::new("the terms could not be written as Y a (the exact check failed)")
    })?;
    Ok(found.with(over_q.rest, false))
}

/// Some term of `e` has a dynamic parameter in its monomial (a term `rest` would not
/// take, [`dynamic_part`]).
fn has_dynamic_term(e: &Expr, split: &Split) -> bool {
    e.terms().any(|((m, _), _)| split.has_dynamic(m))
}

/// The parametrization of entries without any dynamic parameter (numeric data): no
/// coefficient, Y with no column, the entries themselves as `rest`, verified (what the
/// general route finds there: no candidate, an empty basis, `rest = f` term by term).
fn without_parameters(entries: Vec<Expr>) -> Parametrization {
    Parametrization {
        coefficients: Vec::new(),
        y: vec![Vec::new(); entries.len()],
        rest: entries,
        verified: true,
        over_known: true,
    }
}

/// A basis and its regressor, verified (`Y a + rest = f`).
struct Found {
    coefficients: Vec<Expr>,
    y: Vec<Vec<Expr>>,
}

impl Found {
    fn with(self, rest: Vec<Expr>, over_known: bool) -> Parametrization {
        Parametrization {
            coefficients: self.coefficients,
            y: self.y,
            rest,
            verified: true,
            over_known,
        }
    }
}

/// [`parametrize`] with the symbols `known` in Y and every other symbol a dynamic
/// parameter: the regressor Y(q, q̇, q̈) and the coefficients a of τ = Y a (the dynamic
/// model's parametrization, the adaptive laws' regressor).
pub fn parametrize_with_known(
    entries: &[Expr],
    known: &[Var],
    budget: &Budget,
) -> Result<Parametrization, SymbolicError> {
    with_known(known, |split| parametrize(entries, split, budget))
}

/// `f` of the split with the symbols `known` known and every other symbol dynamic.
fn with_known<T>(known: &[Var], f: impl FnOnce(&Split) -> T) -> T {
    let is_dynamic = |v: Var| v.is_param() && !known.contains(&v);
    f(&Split {
        is_dynamic: &is_dynamic,
        known,
    })
}

/// [`parametrize_with_known`] of entries it may keep: entries without any dynamic
/// parameter become `rest` as they are (no copy).
pub fn parametrize_owned_with_known(
    entries: Vec<Expr>,
    known: &[Var],
    budget: &Budget,
) -> Result<Parametrization, SymbolicError> {
    with_known(known, |split| {
        if !entries.iter().any(|e| has_dynamic_term(e, split)) {
            return Ok(without_parameters(entries));
        }
        parametrize(&entries, split, budget)
    })
}

/// The candidates of every entry, their distinct parameter polynomials (in order of
/// first appearance) and normalized shapes, and the parts free of dynamic parameters:
/// computed once for the attempts of one parametrization.
struct Candidates {
    cands: Vec<Cand>,
    inners: Vec<Expr>,
    /// The [`support`] of each of `inners`.
    supports: Vec<u64>,
    /// The distinct normalized shapes of `inners` in order of first appearance.
    shapes: Vec<Shape>,
    rest: Vec<Expr>,
    /// No entry has a floating coefficient: every identity is checked exactly.
    exact: bool,
}

/// A normalized parameter polynomial ([`normalize`]): whether it mixes several known
/// monomials, and its [`support`] (that of the inners it normalizes).
struct Shape {
    b: Expr,
    mixed: bool,
    support: u64,
}

/// A hash of the dynamic monomials of `p` (the set of the dynamic parts of its
/// monomials). For exact coefficients p = λ b with λ ≠ 0 free of dynamic parameters
/// implies the same set for p and b (the coefficient of a dynamic monomial in λ b is λ
/// times that of b, a product of non-zero polynomials over a field), so a basis element
/// of another support is no multiple of p.
fn support(p: &Expr, split: &Split) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    if only_dynamic(p, split) {
        // The monomials themselves, distinct and in order (p has no harmonic).
        h.write_usize(p.len());
        p.terms().for_each(|((m, _), _)| m.hash(&mut h));
        return h.finish();
    }
    let dynamic: BTreeSet<Monomial> = p
        .terms()
        .map(|((m, _), _)| m.partition(|v| split.dynamic(v)).0)
        .collect();
    h.write_usize(dynamic.len());
    dynamic.iter().for_each(|m| m.hash(&mut h));
    h.finish()
}

/// The candidates of every entry and the parts free of dynamic parameters. Over Q
/// (`over_known` false) the known symbols go to the outer part.
///
/// A term belongs to `rest` exactly when its monomial has no dynamic parameter, so the
/// entry is first partitioned term by term ([`dynamic_part`]: for numeric data the whole
/// entry is `rest` and nothing is split); only the dynamic terms are grouped by their
/// outer part. The groups, their order and `rest` are those of splitting the whole
/// entry and then each inner part (a group with no dynamic term gives no candidate,
/// and `outer · free` is the free terms themselves: `outer` has coefficient 1 and the
/// harmonic of the group, `free` none).
fn candidates(entries: &[Expr], split: &Split, over_known: bool) -> Candidates {
    let inner_var = |v: Var| {
        if over_known {
            v.is_param()
        } else {
            split.dynamic(v)
        }
    };
    let mut cands = Vec::new();
    let mut ids: HashMap<ByKeys, usize> = HashMap::new();
    let mut rest = Vec::with_capacity(entries.len());
    for (i, e) in entries.iter().enumerate() {
        let (dynamic, free) = dynamic_part(e, split);
        rest.push(free);
        if dynamic.is_zero() {
            continue;
        }
        let mut parts = dynamic.split_keys(inner_var);
        // Constant functions of q first, then by degree, then display order: the
        // coefficients are numbered by first appearance, as the course numbers them.
        parts.sort_by_cached_key(|(key, _)| {
            let deg: u32 = key
                .0
                .factors()
                .iter()
                .filter(|f| f.0.joint_q().is_some())
                .map(|f| f.1)
                .sum();
            let rank = (key.1 != Harmonic::One, deg);
            (rank, crate::symbolic::order::term_key(key))
        });
        for (outer, inner) in parts {
            let next = ids.len();
            let inner = *ids.entry(ByKeys(inner)).or_insert(next);
            cands.push(Cand {
                entry: i,
                outer,
                inner,
            });
        }
    }
    let mut inners = vec![Expr::zero(); ids.len()];
    for (e, k) in ids {
        inners[k] = e.0;
    }
    let supports: Vec<u64> = inners.iter().map(|p| support(p, split)).collect();
    let shapes = distinct_shapes(&inners, &supports, split);
    Candidates {
        cands,
        inners,
        supports,
        shapes,
        rest,
        exact: !entries.iter().any(Expr::has_float),
    }
}

/// An expression as a hash key hashed by its term keys only (equality stays that of
/// the expressions): hashing the monomials is cheap, the big rationals are not, and
/// distinct parameter polynomials seldom share every monomial.
#[derive(PartialEq, Eq)]
struct ByKeys(Expr);

impl std::hash::Hash for ByKeys {
    fn hash<H: std::hash::Hasher>(&self, h: &mut H) {
        h.write_usize(self.0.len());
        for (k, _) in self.0.terms() {
            k.hash(h);
        }
    }
}

/// The distinct normalized shapes of `inners`, in order of first appearance (the order
/// of the candidates: `inners` are numbered by first appearance).
fn distinct_shapes(inners: &[Expr], supports: &[u64], split: &Split) -> Vec<Shape> {
    let mut seen: std::collections::HashSet<ByKeys> = Default::default();
    let mut shapes = Vec::new();
    for (inner, &support) in inners.iter().zip(supports) {
        let (b, mixed) = normalize(inner, split);
        if seen.insert(ByKeys(b.clone())) {
            shapes.push(Shape { b, mixed, support });
        }
    }
    shapes
}

/// `p = dynamic + free`: the terms with a dynamic parameter, and the others (the
/// coefficients unchanged).
fn dynamic_part<'e>(p: &'e Expr, split: &Split) -> (Cow<'e, Expr>, Expr) {
    let dynamic_terms = p.terms.keys().filter(|(m, _)| split.has_dynamic(m)).count();
    if dynamic_terms == 0 {
        return (Cow::Owned(Expr::zero()), p.clone()); // numeric data: the whole entry
    }
    if dynamic_terms == p.len() {
        return (Cow::Borrowed(p), Expr::zero()); // every term: no copy
    }
    let (dynamic, free): (Vec<_>, Vec<_>) = p
        .terms
        .iter()
        .map(|(k, c)| (k.clone(), c.clone()))
        .partition(|((m, _), _)| split.has_dynamic(m));
    (
        Cow::Owned(Expr {
            terms: dynamic.into_iter().collect(),
        }),
        Expr {
            terms: free.into_iter().collect(),
        },
    )
}

/// The chosen basis: the shapes in order of first appearance and the echelon form of
/// their vectors at the point (its combinations refer to positions in the basis).
struct Basis {
    shapes: Vec<Expr>,
    /// The [`support`] of each of `shapes`.
    supports: Vec<u64>,
    echelon: Echelon<Monomial>,
}

/// The basis among the distinct normalized `shapes` (in order of first appearance):
/// picked greedily in order of simplicity and then renumbered by first appearance.
fn choose_basis(
    shapes: &[Shape],
    split: &Split,
    point: &Point,
    budget: &Budget,
) -> Result<Basis, SymbolicError> {
    let mut order: Vec<usize> = (0..shapes.len()).collect();
    order.sort_by_key(|&k| (shapes[k].mixed, shapes[k].b.len(), k));
    let mut probe = Echelon::new();
    let mut chosen: Vec<(usize, Sparse<Monomial>)> = Vec::new();
    for k in order {
        let v = vector(&shapes[k].b, split, point);
        if probe.insert(k, &v, budget)? {
            chosen.push((k, v));
        }
    }
    chosen.sort_by_key(|c| c.0); // numbered by first appearance
    let mut echelon = Echelon::new();
    for (pos, (_, v)) in chosen.iter().enumerate() {
        echelon.insert(pos, v, budget)?;
    }
    let chosen: Vec<usize> = chosen.into_iter().map(|c| c.0).collect();
    Ok(Basis {
        shapes: chosen.iter().map(|&k| shapes[k].b.clone()).collect(),
        supports: chosen.iter().map(|&k| shapes[k].support).collect(),
        echelon,
    })
}

/// The greedy basis at the test point number `seed` and the regressor by
/// [`express`]; None when some λ is not a polynomial or the check fails.
fn attempt(
    entries: &[Expr],
    cands: &Candidates,
    split: &Split,
    seed: i64,
    budget: &Budget,
) -> Result<Option<Found>, SymbolicError> {
    let point = Point::new(split.known, seed);
    let basis = choose_basis(&cands.shapes, split, &point, budget)?;
    let mut y = Regressor::new(entries.len(), basis.shapes.len());
    // λ of each distinct inner, in order of first need (as the candidates come).
    let mut cache: Vec<Option<Vec<(usize, Expr)>>> = vec![None; cands.inners.len()];
    for c in &cands.cands {
        if cache[c.inner].is_none() {
            let support = cands.exact.then_some(cands.supports[c.inner]);
            match express(
                &cands.inners[c.inner],
                support,
                &basis,
                split,
                &point,
                budget,
            )? {
                Some(l) => cache[c.inner] = Some(l),
                None => return Ok(None),
            };
        }
        for (k, l) in cache[c.inner].as_ref().expect("just computed") {
            y.add(c.entry, *k, times_outer(&c.outer, l, budget)?);
        }
    }
    let y = y.finish();
    // Spanning: with exact coefficients every λ was checked exactly (Σ_k λ_k a_k equals
    // the inner of its candidates), the candidates partition the entry's dynamic terms
    // (entry = Σ outer · inner + rest), so Y a + rest = entry holds exactly and the sum
    // need not be formed again; with floating ones the whole sum is compared.
    if cands.exact {
        debug_assert!(spans_unbudgeted(entries, &cands.rest, &y, &basis.shapes));
    } else if !spans(entries, &cands.rest, &y, &basis.shapes, budget)? {
        return Ok(None);
    }
    // Independence is exact at the test point (the echelon form kept only independent
    // vectors); spanning is the verified identity.
    Ok(Some(Found {
        coefficients: basis.shapes,
        y,
    }))
}

/// Y being summed: the terms added to each entry, in order, collected at the end by
/// [`Expr::from_terms`] (the same sums, in the same order, as adding each product to
/// the entry in turn, without re-merging a growing entry for every candidate).
struct Regressor {
    terms: Vec<Vec<Vec<(Key, Number)>>>,
}

impl Regressor {
    fn new(rows: usize, cols: usize) -> Self {
        Regressor {
            terms: vec![vec![Vec::new(); cols]; rows],
        }
    }

    /// `Y[i][k] += x` (x's terms).
    fn add(&mut self, i: usize, k: usize, x: Vec<(Key, Number)>) {
        self.terms[i][k].extend(x);
    }

    fn finish(self) -> Vec<Vec<Expr>> {
        self.terms
            .into_iter()
            .map(|row| row.into_iter().map(Expr::from_terms).collect())
            .collect()
    }
}

/// Writes `p = Σ λ_k basis_k` with λ ∈ Q[known], or None (not in the span at the
/// point, or a λ that is not a polynomial). `support`: p's [`support`] when the
/// coefficients are exact (a basis element of another support is no multiple of p).
fn express(
    p: &Expr,
    support: Option<u64>,
    basis: &Basis,
    split: &Split,
    point: &Point,
    budget: &Budget,
) -> Result<Option<Vec<(usize, Expr)>>, SymbolicError> {
    // Shortcut: p is a multiple of one basis element.
    for (k, b) in basis.shapes.iter().enumerate() {
        if support.is_some_and(|s| s != basis.supports[k]) {
            continue;
        }
        if let Some(l) = exact_div(p, b) {
            if l.vars().iter().all(|v| !split.dynamic(*v)) && same(&l.mul_within(b, budget)?, p) {
                return Ok(Some(vec![(k, l)]));
            }
        }
    }
    let (rem, comb) = basis.echelon.reduce(&vector(p, split, point), budget)?;
    if !rem.is_empty() {
        return Ok(None);
    }
    // The values at the point, as constants: exact when no known symbol is involved.
    let guess: Vec<(usize, Expr)> = comb
        .iter()
        .map(|(k, x)| (*k, Expr::constant(x.clone())))
        .collect();
    if same(&combine(&guess, basis, budget)?, p) {
        return Ok(Some(guess));
    }
    let involved: Vec<usize> = comb.keys().copied().collect();
    cramer(p, &involved, basis, split, point, budget)
}

/// `Y a + rest = f`, entry by entry ([`same`]); an entry without any term of Y is
/// compared with its `rest` as it is (numeric data: `rest` is the whole entry).
fn spans(
    entries: &[Expr],
    rest: &[Expr],
    y: &[Vec<Expr>],
    coefficients: &[Expr],
    budget: &Budget,
) -> Result<bool, SymbolicError> {
    for (i, f) in entries.iter().enumerate() {
        if y[i].iter().all(Expr::is_zero) {
            if !same(&rest[i], f) {
                return Ok(false);
            }
            continue;
        }
        // rest + Σ_k Y_ik a_k, summed in this order by one collection.
        let mut terms: Vec<(Key, Number)> = rest[i]
            .terms()
            .map(|(k, c)| (k.clone(), c.clone()))
            .collect();
        for (yk, a) in y[i].iter().zip(coefficients) {
            terms.extend(yk.mul_within(a, budget)?.terms);
        }
        if !same(&Expr::from_terms(terms), f) {
            return Ok(false);
        }
    }
    Ok(true)
}

/// [`spans`] without an allowance (the debug check of the exact case).
fn spans_unbudgeted(
    entries: &[Expr],
    rest: &[Expr],
    y: &[Vec<Expr>],
    coefficients: &[Expr],
) -> bool {
    let unlimited = Budget::new("check", u64::MAX);
    spans(entries, rest, y, coefficients, &unlimited).unwrap_or(false)
}

/// `a = b`: exactly for exact coefficients; for floating ones, every coefficient of
/// a − b [negligible](negligible) against the largest of a and b.
fn same(a: &Expr, b: &Expr) -> bool {
    if a == b {
        return true;
    }
    let scale = magnitude(a.terms().chain(b.terms()).map(|(_, c)| c));
    (a - b).terms().all(|(_, c)| negligible(c, scale))
}

/// Relative zero test of the elimination over floating-point coefficients: rounding
/// accumulates along a chain of eliminations, well above the 1e-12 of one sum.
const FLOAT_TOL: f64 = 1e-9;

/// The largest |x| (f64).
fn magnitude<'a>(xs: impl Iterator<Item = &'a Number>) -> f64 {
    xs.map(|x| x.to_f64().abs()).fold(0.0, f64::max)
}

/// A floating-point value at most [`FLOAT_TOL`] × `scale` (exact values never are).
fn negligible(x: &Number, scale: f64) -> bool {
    x.is_zero() || (x.is_float() && x.to_f64().abs() <= FLOAT_TOL * scale)
}

/// `Σ λ_k basis_k`.
fn combine(l: &[(usize, Expr)], basis: &Basis, budget: &Budget) -> Result<Expr, SymbolicError> {
    let mut total = Expr::zero();
    for (k, x) in l {
        total += x.mul_within(&basis.shapes[*k], budget)?;
    }
    Ok(total)
}

/// Up to `bvs.len()` dynamic monomials (rows) on which the columns `bvs` are
/// independent at the point.
fn pivot_rows(
    bvs: &[BTreeMap<Monomial, Expr>],
    point: &Point,
    budget: &Budget,
) -> Result<Vec<Monomial>, SymbolicError> {
    let keys: BTreeSet<&Monomial> = bvs.iter().flat_map(|b| b.keys()).collect();
    let mut ech = Echelon::new();
    let mut rows = Vec::new();
    for m in keys {
        let v: Sparse<usize> = bvs
            .iter()
            .enumerate()
            .filter_map(|(c, b)| {
                let x = value(b.get(m)?, point);
                (!x.is_zero()).then_some((c, x))
            })
            .collect();
        if ech.insert(rows.len(), &v, budget)? {
            rows.push(m.clone());
            if rows.len() == bvs.len() {
                break;
            }
        }
    }
    Ok(rows)
}

/// λ over Q[known] for the `involved` basis elements by Cramer's rule on rows (dynamic
/// monomials) where they are independent at the point: λ_k = det A_k / det A, which
/// must divide exactly.
fn cramer(
    p: &Expr,
    involved: &[usize],
    basis: &Basis,
    split: &Split,
    point: &Point,
    budget: &Budget,
) -> Result<Option<Vec<(usize, Expr)>>, SymbolicError> {
    let r = involved.len();
    if r > MAX_CRAMER {
        return Ok(None);
    }
    let pv = poly_vector(p, split);
    let bvs: Vec<BTreeMap<Monomial, Expr>> = involved
        .iter()
        .map(|&k| poly_vector(&basis.shapes[k], split))
        .collect();
    let rows = pivot_rows(&bvs, point, budget)?;
    if rows.len() < r {
        return Ok(None);
    }
    let entry = |b: &BTreeMap<Monomial, Expr>, m: &Monomial| b.get(m).cloned().unwrap_or_default();
    let a: Vec<Vec<Expr>> = rows
        .iter()
        .map(|m| bvs.iter().map(|b| entry(b, m)).collect())
        .collect();
    budget
        .spend((r * r * r) as u64 * a.iter().flatten().map(Expr::len).max().unwrap_or(1) as u64)?;
    let d = det(&a);
    let mut out = Vec::new();
    for c in 0..r {
        let mut ac = a.clone();
        for (i, m) in rows.iter().enumerate() {
            ac[i][c] = entry(&pv, m);
        }
        let dc = det(&ac);
        if !dc.is_zero() {
            let Some(l) = exact_div(&dc, &d) else {
                return Ok(None);
            };
            out.push((involved[c], l));
        }
    }
    Ok(same(&combine(&out, basis, budget)?, p).then_some(out))
}

/// A vector over the dynamic monomials with entries in Q[known].
type PolyVec = BTreeMap<Monomial, Expr>;

/// The basis rows in reduced echelon form over Q(known), every entry a polynomial in
/// the known symbols: row k is 1 at its pivot monomial and 0 at the other pivots.
struct Reduced {
    pivots: Vec<Monomial>,
    rows: Vec<PolyVec>,
}

type RatVec = BTreeMap<Monomial, RatFun>;

/// The next pivot among the unpivoted rows: a number if there is one, else the entry
/// with the fewest terms (so the reduced rows stay polynomial when they can).
fn choose_pivot(rows: &[RatVec], done: &[bool]) -> Option<(usize, Monomial)> {
    let entries = rows.iter().enumerate().filter(|(i, _)| !done[*i]);
    entries
        .flat_map(|(i, row)| row.iter().map(move |(m, x)| (i, m, x)))
        .min_by_key(|(i, _, x)| {
            let number = x.as_expr().is_some_and(Expr::is_constant);
            (!number, x.num.len() + x.den.len(), *i)
        })
        .map(|(i, m, _)| (i, m.clone()))
}

/// `row −= x · pivot_row` over Q(known).
fn eliminate(
    row: &mut RatVec,
    x: &RatFun,
    pivot_row: &RatVec,
    budget: &Budget,
) -> Result<(), SymbolicError> {
    for (k, e) in pivot_row {
        budget.spend(((x.num.len() + x.den.len()) * (e.num.len() + e.den.len())) as u64 + 1)?;
        let slot = row
            .entry(k.clone())
            .or_insert_with(|| RatFun::from(Expr::zero()));
        *slot = &*slot - &(x * e);
    }
    row.retain(|_, e| !e.is_zero());
    Ok(())
}

/// Gauss–Jordan elimination of `rows` (independent over Q(known), exact coefficients)
/// over the rational functions of the known symbols; Some when every entry of the
/// reduced rows is a polynomial. Then any polynomial v in their span is
/// Σ_k v[pivot_k] row_k with polynomial multipliers.
fn reduce_over_known(
    rows: Vec<PolyVec>,
    budget: &Budget,
) -> Result<Option<Reduced>, SymbolicError> {
    let to_rat = |r: PolyVec| r.into_iter().map(|(m, e)| (m, RatFun::from(e))).collect();
    let mut rows: Vec<RatVec> = rows.into_iter().map(to_rat).collect();
    let n = rows.len();
    let (mut done, mut pivots) = (vec![false; n], vec![Monomial::one(); n]);
    for _ in 0..n {
        let Some((i, m)) = choose_pivot(&rows, &done) else {
            return Ok(None);
        };
        let inv = rows[i][&m].inv()?;
        let pivot_row: RatVec = rows[i].iter().map(|(k, x)| (k.clone(), x * &inv)).collect();
        for (j, row) in rows.iter_mut().enumerate() {
            if let Some(x) = row.get(&m).filter(|_| j != i).cloned() {
                eliminate(row, &x, &pivot_row, budget)?;
            }
        }
        (rows[i], done[i], pivots[i]) = (pivot_row, true, m);
    }
    let polynomial = |r: RatVec| -> Option<PolyVec> {
        r.into_iter()
            .map(|(m, x)| Some((m, x.as_expr()?.clone())))
            .collect()
    };
    let rows: Option<Vec<PolyVec>> = rows.into_iter().map(polynomial).collect();
    Ok(rows.map(|rows| Reduced { pivots, rows }))
}

/// The parametrization over R(known) when some λ of the chosen basis is a rational
/// function of the known symbols: the same span (rank over Q(known) from the greedy
/// basis), its basis replaced by the reduced echelon rows over Q[known]
/// ([`reduce_over_known`]), so every λ_k is the polynomial v[pivot_k]. None when a
/// reduced row is not polynomial or the exact check fails.
fn attempt_reduced(
    entries: &[Expr],
    cands: &Candidates,
    split: &Split,
    budget: &Budget,
) -> Result<Option<Found>, SymbolicError> {
    let point = Point::new(split.known, 0);
    let basis = choose_basis(&cands.shapes, split, &point, budget)?;
    let vecs: Vec<PolyVec> = basis.shapes.iter().map(|b| poly_vector(b, split)).collect();
    if vecs.iter().flat_map(|v| v.values()).any(Expr::has_float) {
        return Ok(None); // floating zero tests: the greedy basis or the fallback over Q
    }
    let Some(reduced) = reduce_over_known(vecs, budget)? else {
        return Ok(None);
    };
    let coefficients: Vec<Expr> = reduced
        .rows
        .iter()
        .map(|row| {
            row.iter()
                .fold(Expr::zero(), |acc, (m, e)| acc + e.mul_monomial(m))
        })
        .collect();
    let mut y = Regressor::new(entries.len(), coefficients.len());
    let pvs: Vec<PolyVec> = cands.inners.iter().map(|e| poly_vector(e, split)).collect();
    for c in &cands.cands {
        for (k, m) in reduced.pivots.iter().enumerate() {
            if let Some(l) = pvs[c.inner].get(m) {
                y.add(c.entry, k, times_outer(&c.outer, l, budget)?);
            }
        }
    }
    let y = y.finish();
    if !spans(entries, &cands.rest, &y, &coefficients, budget)? {
        return Ok(None);
    }
    Ok(Some(Found { coefficients, y }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::{parse_expr, Symbols};

    fn ex(s: &str) -> Expr {
        parse_expr(s, &Symbols::default()).unwrap()
    }

    fn run(f: &[Expr], known: &[Var]) -> Parametrization {
        let dynamic = |v: Var| v.is_param() && !known.contains(&v);
        let split = Split {
            is_dynamic: &dynamic,
            known,
        };
        parametrize(f, &split, &Budget::new("test", BUDGET)).unwrap()
    }

    #[test]
    fn a_mixed_coefficient_absorbs_known_symbols() {
        let known = [Var::param("a1"), Var::param("g0")];
        // g of the RRPR robot (4 Feb 2021, Ex. 1, corrected model).
        let g = [
            ex("(m1*dc1 + (m2 + m3 + m4)*a1)*g0*cos(q1) + ((m3 + m4)*q3 - m3*dc3)*g0*cos(q1 + q2) + m4*dc4*g0*cos(q1 + q2 + q4)"),
            ex("((m3 + m4)*q3 - m3*dc3)*g0*cos(q1 + q2) + m4*dc4*g0*cos(q1 + q2 + q4)"),
            ex("(m3 + m4)*g0*sin(q1 + q2)"),
            ex("m4*dc4*g0*cos(q1 + q2 + q4)"),
        ];
        let p = run(&g, &known);
        assert!(p.verified && p.over_known);
        assert_eq!(p.coefficients.len(), 4);
        assert!(p.coefficients.contains(&ex("m1*dc1 + (m2 + m3 + m4)*a1")));
        assert!(p.coefficients.contains(&ex("m3*dc3")));
    }

    #[test]
    fn combinations_are_solved_with_known_coefficients() {
        // x + a y is spanned by x and y: 2 coefficients, λ = a.
        let f = [ex("x*q1 + y*q2"), ex("(x + a*y)*q1^2")];
        let p = run(&f, &[Var::param("a")]);
        assert!(p.verified && p.over_known);
        assert_eq!(p.coefficients.len(), 2);
    }

    /// Radicals couple many coefficients (the old Cramer step gave up past 8 and the
    /// solver panicked with "over Q every λ is a rational"): the elimination writes
    /// every combination, whatever its size.
    #[test]
    fn radical_combinations_of_many_coefficients_are_written_exactly() {
        let names: Vec<String> = (1..=12).map(|i| format!("x{i}")).collect();
        let mut f: Vec<Expr> = names
            .iter()
            .enumerate()
            .map(|(i, x)| ex(&format!("{x}*q1^{}", i + 1)))
            .collect();
        let all = names
            .iter()
            .enumerate()
            .map(|(i, x)| format!("sqrt({})*{x}", i + 2))
            .collect::<Vec<_>>()
            .join(" + ");
        f.push(ex(&format!("({all})*qd1")));
        let p = run(&f, &[]);
        assert!(p.verified);
        assert_eq!(p.coefficients.len(), 12);
    }

    /// x + a y and a x + y with x chosen first: a x + y = (a − 1/a) x + (x + a y)/a
    /// is rational in a, so the basis becomes its reduced form {x, y} over Q(a): two
    /// coefficients over R(a), not the fallback over Q.
    #[test]
    fn a_rational_multiplier_gets_the_reduced_basis() {
        let f = [ex("x*q1"), ex("(x + a*y)*q2"), ex("(a*x + y)*q1^2")];
        let p = run(&f, &[Var::param("a")]);
        assert!(p.verified && p.over_known);
        assert_eq!(p.coefficients, vec![ex("x"), ex("y")]);
    }

    /// A parametrization past its budget is an error naming the stage, not a hang.
    #[test]
    fn the_budget_ends_the_elimination_with_the_stage_named() {
        let f = [ex("(x + y)*q1 + (x - y)*q2 + (x + 2*y)*q1^2")];
        let dynamic = |v: Var| v.is_param();
        let split = Split {
            is_dynamic: &dynamic,
            known: &[],
        };
        let e = parametrize(&f, &split, &Budget::new("linear parametrization", 3)).unwrap_err();
        assert!(e.message.contains("linear parametrization stage"), "{e}");
    }

    /// Entries without dynamic parameters (numeric data, exact or floating, known
    /// symbols) get what the elimination gives them, without it; one dynamic term
    /// anywhere takes the elimination.
    #[test]
    fn numeric_entries_skip_the_elimination_with_its_result() {
        let known = [Var::param("a")];
        let float = ex("0.3*qdd1*cos(q1) + 1.7*qd2^2").to_float();
        let cases = [
            vec![
                ex("qdd1*cos(q2) + 3/7*qd1*qd2"),
                float.clone(),
                Expr::zero(),
            ],
            vec![ex("a*qdd1*sin(q1 + q2)"), ex("2*a^2")],
            vec![float, ex("m*qd1")],
        ];
        for (i, entries) in cases.iter().enumerate() {
            let unlimited = Budget::new("test", BUDGET);
            let fast = parametrize_with_known(entries, &known, &unlimited).unwrap();
            let owned = parametrize_owned_with_known(entries.clone(), &known, &unlimited);
            let general = with_known(&known, |split| {
                assert_eq!(has_dynamic_term(&entries[1], split), i == 2);
                by_elimination(entries, split, &unlimited)
            });
            for p in [owned.unwrap(), general.unwrap()] {
                assert_eq!(p.coefficients, fast.coefficients, "case {i}");
                assert_eq!((&p.y, &p.rest), (&fast.y, &fast.rest), "case {i}");
                assert_eq!((p.verified, p.over_known), (fast.verified, fast.over_known));
            }
            assert_eq!(fast.coefficients.is_empty(), i < 2, "case {i}");
        }
    }

    /// Parts free of dynamic parameters go to `rest`: (1 + m) q1 + m q2 needs one
    /// coefficient, not two.
    #[test]
    fn numeric_parts_are_not_coefficients() {
        let p = run(&[ex("(1 + m)*q1 + m*q2")], &[]);
        assert_eq!(p.coefficients, vec![ex("m")]);
        assert_eq!(p.rest, vec![ex("q1")]);
    }
}
