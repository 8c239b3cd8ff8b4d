//! The product form of an expression: the harmonics `cos(k·θ)`, `sin(k·θ)` of the
//! canonical ring ([`super::expr`]) rewritten as products of the course's trig factors
//! `c2`, `s2`, `c23 = cos(q2 + q3)`, `s23`, with like terms collected. The canonical
//! (harmonic) form stays the one the ring computes with; this is a second, exact and
//! deterministic way to print it (`M11` of a Puma is 64 harmonics such as
//! `sin(2 q2 + q3 - q4 - q5)`, a few products of `c2`, `s23`, `c4`, ... here).
//!
//! # The angle basis (chosen from the frequencies present)
//! Let J = (j_1 < … < j_r) be the joints that appear inside a harmonic of the expression.
//! J is cut into blocks of consecutive members of J (a joint absent from every
//! frequency, such as a prismatic one, does not separate its neighbours: `c124`). In a
//! block (j_a, …, j_b) the basis angles are the sums from the block's first joint,
//! φ_i = q_{j_a} + … + q_{j_i} (the angles a chain of parallel axes produces: q2, q2 + q3).
//! A frequency restricted to the block has the coordinates n_i = k_{j_i} − k_{j_{i+1}}
//! (n_b = k_{j_b}), so k·θ = Σ n_i φ_i over the blocks, exactly and uniquely.
//!
//! The blocks are chosen by the weight W = Σ_terms Σ_i |n_i| (the degree of the products
//! each term expands into): start from singletons; for each boundary between neighbours
//! of J, from the first to the last, join the two blocks it separates when that makes W
//! strictly smaller. (A planar 3R's M, in c2, c3 and c23, keeps singletons; the Puma's
//! joints 2 and 3 join into q2, q2 + q3.) The basis angles are independent (a unimodular
//! change of the joint angles), so the form below is a normal form of the expression.
//!
//! # The normal form
//! cos(n φ) = T_n(c_φ) and sin(n φ) = s_φ U_{n−1}(c_φ) (Chebyshev polynomials; sin is
//! odd in n), products over the basis angles by the addition formulas, then like terms
//! collected. Every s² is written 1 − c², so each sine factor has power 0 or 1: the
//! expression is a unique sum of `coefficient · monomial · Π c_i^{p_i} s_i^{e_i}`,
//! e_i ∈ {0, 1}. The harmonics of one monomial are converted one basis angle at a time
//! (`convert`): like terms of the later angles cancel before the next angle's Chebyshev
//! polynomials multiply them, so the work follows the size of the result (a 7R arm's
//! 35 000 harmonics in M and g convert in a fraction of a second, where expanding every
//! harmonic fully took tens of seconds). The map back ([`ProductForm::to_expr`])
//! multiplies the factors out in the ring and gives the identical canonical expression
//! (a property test checks it; floating-point coefficients come back up to their
//! rounding).

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};
use std::collections::{BTreeMap, HashMap};

use super::expr::{Expr, Freq, Harmonic, Key, Monomial, Var, VarKind};
use super::number::Number;
use crate::numerics::fxhash::{Fx, FxHasher};

/// A product of trig factors of the basis angles: sorted `(angle index, sin power, cos
/// power)` with sin power 0 or 1 and at least one power positive; empty for 1 (so that
/// `c_i` sorts before `c_i²` before `s_i`).
#[derive(Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Debug, Default)]
pub struct TrigMono(Vec<(u16, u32, u32)>);

impl TrigMono {
    /// The factors `(angle index, sin power, cos power)`.
    pub fn factors(&self) -> &[(u16, u32, u32)] {
        &self.0
    }

    /// `true` for the empty product 1.
    pub fn is_one(&self) -> bool {
        self.0.is_empty()
    }

    /// Product of factors of disjoint angles, `self`'s all before `o`'s.
    fn append(&self, o: &TrigMono) -> TrigMono {
        let mut v = Vec::with_capacity(self.0.len() + o.0.len());
        v.extend_from_slice(&self.0);
        v.extend_from_slice(&o.0);
        TrigMono(v)
    }
}

/// A polynomial in the trig factors with integer coefficients.
type TrigPoly = Vec<(TrigMono, BigInt)>;

/// An expression in product form: `Σ c · monomial · Π c_i^p s_i^e` over the basis
/// angles [`ProductForm::angles`]. Its terms have distinct keys and are stored in no
/// particular order (a printer sorts them in its display order): two product forms are
/// equal when they have the same angles and the same set of terms.
#[derive(Clone, Debug)]
pub struct ProductForm {
    angles: Vec<Freq>,
    terms: Terms,
}

impl PartialEq for ProductForm {
    fn eq(&self, o: &ProductForm) -> bool {
        fn sorted(p: &ProductForm) -> Vec<&((Monomial, TrigMono), Number)> {
            let mut t: Vec<_> = p.terms.iter().collect();
            t.sort_unstable_by(|a, b| a.0.cmp(&b.0));
            t
        }
        self.angles == o.angles && self.len() == o.len() && sorted(self) == sorted(o)
    }
}

impl ProductForm {
    /// The product form of `e` in the basis chosen from its frequencies (module docs).
    pub fn of(e: &Expr) -> ProductForm {
        let blocks = choose_blocks(e);
        ProductForm {
            angles: block_angles(&blocks),
            terms: in_basis(
                &e.terms().map(|((m, h), c)| (m, h, c)).collect::<Vec<_>>(),
                &blocks,
            )
            .0,
        }
    }

    /// The basis angles φ_i (each a sum of joint angles with unit coefficients).
    pub fn angles(&self) -> &[Freq] {
        &self.angles
    }

    /// The terms `(monomial, trig factors, coefficient)`, in storage order (no
    /// particular one).
    pub fn terms(&self) -> impl Iterator<Item = (&Monomial, &TrigMono, &Number)> {
        self.terms.iter().map(|((m, t), c)| (m, t, c))
    }

    /// The product form of `k e` from that of `e`: the same angles, each coefficient
    /// times k (the basis depends on the frequencies only).
    pub fn scaled(&self, k: &BigRational) -> ProductForm {
        ProductForm {
            angles: self.angles.clone(),
            terms: self
                .terms
                .iter()
                .map(|(key, c)| (key.clone(), c.scale(k)))
                .collect(),
        }
    }

    /// Number of terms.
    pub fn len(&self) -> usize {
        self.terms.len()
    }

    /// No terms (the expression 0).
    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }

    /// The expression back in the canonical ring: every factor `c_i = cos(φ_i)`,
    /// `s_i = sin(φ_i)` multiplied out (product-to-sum).
    pub fn to_expr(&self) -> Expr {
        let mut out = Expr::zero();
        for ((m, t), c) in &self.terms {
            let mut e = Expr::term(c.clone(), m.clone(), Harmonic::One);
            for &(i, s, p) in t.factors() {
                let pairs = self.angles[i as usize].pairs();
                e = &e * &Expr::cos(pairs).powi(p);
                e = &e * &Expr::sin(pairs).powi(s);
            }
            out += e;
        }
        out
    }

    /// The value at a point (`value(x)` of every variable; joint angles as q_j), in f64.
    pub fn eval_f64(&self, value: impl Fn(Var) -> f64) -> f64 {
        let phi: Vec<f64> = self
            .angles
            .iter()
            .map(|k| {
                k.pairs()
                    .iter()
                    .map(|&(j, c)| c as f64 * value(Var::q(j)))
                    .sum()
            })
            .collect();
        let mut sum = 0.0;
        for ((m, t), c) in &self.terms {
            let mut x = c.to_f64();
            for &(v, e) in m.factors() {
                x *= value(v).powi(e as i32);
            }
            for &(i, s, p) in t.factors() {
                let a = phi[i as usize];
                x *= a.cos().powi(p as i32) * a.sin().powi(s as i32);
            }
            sum += x;
        }
        sum
    }
}

/// Product forms of many expressions that share pieces, such as the entries of one
/// model's M, Christoffel symbols, S = Σ_k c_ijk q̇_k, c and τ = M q̈ + c + g: each
/// expression is cut by its velocity monomials, `e = Σ_v v · e_v` (v a product of q̇_j,
/// q̈_j; e_v free of them), and the product form of each piece e_v is converted once
/// and reused wherever the same piece, or an exact multiple of it, comes back
/// (c_ijk + c_ikj = 2 c_ijk in c). Reuse gives the identical result: the product form
/// of e is the sum of those of its pieces times their velocity monomials (the
/// conversion goes monomial by monomial); the conversion is linear, exactly so for
/// exact coefficients and for floats scaled by a power of two (the only factor taken
/// for floats); and a piece converted over basis angles that all belong to another
/// basis has the same coordinates, converted in the same order, there (the basis
/// angles are independent, so the coordinates are unique, and every basis lists its
/// angles in the order of [`Freq`]).
#[derive(Default)]
pub struct ProductForms {
    /// The pieces converted so far, by the hash of their keys (coefficients left out,
    /// so that a multiple of a piece finds it).
    pieces: HashMap<u64, Vec<Piece>>,
}

/// A converted piece: its terms, the block weights of its keys ([`Weights`]) and its
/// product forms over the bases met so far.
struct Piece {
    terms: Vec<(Key, Number)>,
    weights: Weights,
    forms: Vec<Converted>,
}

/// A piece's product form over the basis angles its harmonics' coordinates use (in
/// basis order; angle indices into `angles`).
struct Converted {
    angles: Vec<Freq>,
    terms: Vec<(Monomial, TrigMono, Number)>,
}

/// A piece as cut from an expression: `(monomial, harmonic, coefficient)` sorted by
/// monomial and harmonic.
type Cut<'a> = Vec<(Monomial, &'a Harmonic, &'a Number)>;

impl ProductForms {
    /// No piece converted yet.
    pub fn new() -> ProductForms {
        ProductForms::default()
    }

    /// The product form of `e`, identical to [`ProductForm::of`], from the pieces
    /// already converted where they fit. The blocks come from the weights of the
    /// pieces (a converted piece keeps those of its keys), not from a pass over `e`.
    pub fn of(&mut self, e: &Expr) -> ProductForm {
        let cuts = velocity_pieces(e);
        let mut looks: Vec<Lookup> = cuts.iter().map(|(_, cut)| self.lookup(cut)).collect();
        let fresh: Vec<Option<Weights>> = (cuts.iter().zip(&looks))
            .map(|((_, cut), l)| l.matches.is_empty().then(|| cut_weights(cut)))
            .collect();
        let blocks = {
            let parts: Vec<&Weights> = (looks.iter().zip(&fresh))
                .map(|(l, w)| w.as_ref().unwrap_or_else(|| self.weights(l)))
                .collect();
            Weights::sum(&parts).blocks()
        };
        let angles = block_angles(&blocks);
        let mut terms: Vec<((Monomial, TrigMono), Number)> = Vec::new();
        for (((v, cut), look), fresh) in cuts.iter().zip(&mut looks).zip(fresh) {
            let (found, ratio) = self.converted(cut, look, fresh, &blocks, &angles);
            let index: Vec<u16> = (found.angles.iter())
                .map(|a| angles.iter().position(|b| b == a).expect("a basis angle") as u16)
                .collect();
            for (m, t, c) in &found.terms {
                let t = TrigMono(
                    t.0.iter()
                        .map(|&(i, s, p)| (index[i as usize], s, p))
                        .collect(),
                );
                let c = ratio.as_ref().map_or_else(|| c.clone(), |r| r.times(c));
                terms.push(((m.mul(v), t), c));
            }
        }
        // Distinct keys: v differs between pieces, (m, t) within one.
        ProductForm { angles, terms }
    }

    /// The pieces converted so far that `cut` is a multiple of ([`ratio`]), in the
    /// order they were stored.
    fn lookup(&self, cut: &Cut) -> Lookup {
        let hash = shape_hash(cut);
        let bucket = self.pieces.get(&hash).map_or(&[][..], |p| &p[..]);
        let matches = (bucket.iter().enumerate())
            .filter_map(|(i, p)| ratio(cut, &p.terms).map(|r| (i, r)))
            .collect();
        Lookup {
            hash,
            stored: bucket.len(),
            matches,
        }
    }

    /// The weights of the keys of a looked-up piece (its first match).
    fn weights(&self, look: &Lookup) -> &Weights {
        &self.pieces[&look.hash][look.matches[0].0].weights
    }

    /// The product form of the piece `cut` over angles that all are in `angles`, and
    /// the factor (none for 1) that takes the converted piece to `cut`: the first match
    /// of `look` with such a form, else converted over `blocks` (and stored with the
    /// last match when that is `cut` itself, else as a new piece of weights `fresh`).
    fn converted(
        &mut self,
        cut: &Cut,
        look: &mut Lookup,
        fresh: Option<Weights>,
        blocks: &[Vec<u16>],
        angles: &[Freq],
    ) -> (&Converted, Option<Factor>) {
        if self.pieces.get(&look.hash).map_or(0, Vec::len) != look.stored {
            // A piece stored since the lookup (by an earlier piece of the same
            // expression) may be a match.
            *look = self.lookup(cut);
        }
        let fits = |c: &Converted| c.angles.iter().all(|a| angles.contains(a));
        let pieces = self.pieces.entry(look.hash).or_default();
        let fitting = (look.matches.iter()).find(|(i, _)| pieces[*i].forms.iter().any(fits));
        let (i, r) = match fitting {
            Some((i, r)) => (*i, r.clone()),
            None => {
                let refs: Vec<_> = cut.iter().map(|(m, h, c)| (m, *h, *c)).collect();
                let (terms, used) = in_basis(&refs, blocks);
                let form = converted(terms, &used, angles);
                match look.matches.last() {
                    Some((i, r)) if r.is_one() => {
                        pieces[*i].forms.push(form);
                        (*i, r.clone())
                    }
                    last => {
                        let weights = match (fresh, last) {
                            (Some(w), _) => w,
                            (None, Some((i, _))) => pieces[*i].weights.clone(),
                            (None, None) => cut_weights(cut),
                        };
                        let owned = cut
                            .iter()
                            .map(|(m, h, c)| ((m.clone(), (*h).clone()), (*c).clone()));
                        pieces.push(Piece {
                            terms: owned.collect(),
                            weights,
                            forms: vec![form],
                        });
                        (pieces.len() - 1, BigRational::one())
                    }
                }
            }
        };
        let found = pieces[i]
            .forms
            .iter()
            .rev()
            .find(|c| fits(c))
            .expect("converted");
        (found, (!r.is_one()).then(|| Factor::new(r)))
    }
}

/// The matches of a piece among those converted ([`ProductForms::lookup`]): its hash,
/// the number of pieces stored under it then, and the matches `(index, factor)`.
struct Lookup {
    hash: u64,
    stored: usize,
    matches: Vec<(usize, BigRational)>,
}

/// The block weights of a piece's keys.
fn cut_weights(cut: &Cut) -> Weights {
    Weights::of(cut.iter().filter_map(|x| x.1.freq()))
}

/// A rational factor that takes a converted piece to a multiple of it, with its f64
/// value for floating-point coefficients (computed once, not once per term).
struct Factor {
    q: BigRational,
    f: f64,
}

impl Factor {
    fn new(q: BigRational) -> Factor {
        let f = q.to_f64().unwrap_or(f64::NAN);
        Factor { q, f }
    }

    /// `c · q`, identical to [`Number::scale`] (which multiplies a float by the same
    /// f64 of q).
    fn times(&self, c: &Number) -> Number {
        if c.is_float() {
            Number::float(c.to_f64() * self.f)
        } else {
            c.scale(&self.q)
        }
    }
}

/// The hash of a piece's keys (monomials and harmonics, in order).
fn shape_hash(cut: &Cut) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = FxHasher::default();
    for (m, k, _) in cut {
        m.hash(&mut h);
        k.hash(&mut h);
    }
    cut.len().hash(&mut h);
    h.finish()
}

/// The factor r with `cut = r · piece` term by term when the keys agree and r is exact
/// for the conversion: any rational when every coefficient is exact, ±2^k (|k| ≤ 16)
/// when every coefficient is a float, 1 otherwise.
fn ratio(cut: &Cut, piece: &[(Key, Number)]) -> Option<BigRational> {
    if cut.len() != piece.len() {
        return None;
    }
    let (_, _, c0) = cut.first()?;
    let x0 = &piece[0].1;
    let r = if *c0 == x0 {
        BigRational::one()
    } else if let (Some(a), Some(b)) = (c0.as_rational(), x0.as_rational()) {
        a / b
    } else if c0.is_float() && x0.is_float() {
        let r = c0.to_f64() / x0.to_f64();
        let bits = r.abs().to_bits();
        let (exponent, mantissa) = (bits >> 52, bits & ((1 << 52) - 1));
        if mantissa != 0 || exponent.abs_diff(1023) > 16 {
            return None;
        }
        BigRational::from_float(r)?
    } else {
        return None;
    };
    // A float ratio is ±2^k by construction; exact coefficients take any rational.
    let exact = cut.iter().all(|t| !t.2.is_float());
    let floats = cut.iter().all(|t| t.2.is_float());
    if !(r.is_one() || exact || floats) {
        return None;
    }
    let one = r.is_one();
    let r = Factor::new(r);
    let same = cut.iter().zip(piece).all(|((m, h, c), ((pm, ph), x))| {
        m == pm && *h == ph && (if one { **c == *x } else { **c == r.times(x) })
    });
    same.then_some(r.q)
}

/// The converted form of `terms` over the angles `used` (indices into `angles`).
fn converted(terms: Terms, used: &[u16], angles: &[Freq]) -> Converted {
    let at = |i: u16| used.binary_search(&i).expect("a used angle") as u16;
    Converted {
        angles: used.iter().map(|&i| angles[i as usize].clone()).collect(),
        terms: terms
            .into_iter()
            .map(|((m, t), c)| {
                let t = TrigMono(t.0.iter().map(|&(i, s, p)| (at(i), s, p)).collect());
                (m, t, c)
            })
            .collect(),
    }
}

/// `e = Σ_v v · e_v`: the velocity monomials v (products of q̇_j, q̈_j) and their
/// pieces e_v, in the order of v.
fn velocity_pieces(e: &Expr) -> Vec<(Monomial, Cut<'_>)> {
    let velocity = |v: Var| matches!(v.kind(), VarKind::Qd(_) | VarKind::Qdd(_));
    // Keyed by v's factors (the order of Monomial), looked up without a copy.
    let mut pieces: BTreeMap<Vec<(Var, u32)>, Cut> = BTreeMap::new();
    for ((m, h), c) in e.terms() {
        let (v, rest) = if m.factors().iter().all(|f| velocity(f.0)) {
            (None, Monomial::one())
        } else {
            let (v, rest) = m.partition(velocity);
            (Some(v), rest)
        };
        let factors = v.as_ref().unwrap_or(m).factors();
        let cut = match pieces.get_mut(factors) {
            Some(cut) => cut,
            None => pieces.entry(factors.to_vec()).or_default(),
        };
        cut.push((rest, h, c));
    }
    let mut out: Vec<(Monomial, Cut)> = (pieces.into_iter())
        .map(|(v, cut)| (Monomial(v), cut))
        .collect();
    for (_, cut) in &mut out {
        // The keys of one piece are distinct (v · rest is a key of e): an unstable sort
        // gives the one order.
        cut.sort_unstable_by(|a, b| (&a.0, a.1).cmp(&(&b.0, b.1)));
    }
    out
}

/// The terms of a product form over the basis angles of `blocks` (any basis whose
/// angles span the frequencies), from `(monomial, harmonic, coefficient)` sorted by
/// monomial then harmonic, and the indices of the angles that the coordinates of the
/// harmonics use (sorted).
fn in_basis(e: &[(&Monomial, &Harmonic, &Number)], blocks: &[Vec<u16>]) -> (Terms, Vec<u16>) {
    let mut terms = Terms::new();
    let mut coords: HashMap<&Freq, Vec<(u16, i64)>, Fx> = HashMap::default();
    for (_, h, _) in e {
        if let Some(k) = h.freq() {
            coords.entry(k).or_insert_with(|| coordinates(blocks, k));
        }
    }
    // The terms of one monomial are consecutive: their harmonics are converted
    // together, then stored once.
    let mut run: Option<&Monomial> = None;
    let mut items: Vec<Item> = Vec::new();
    for &(m, h, c) in e {
        if run != Some(m) {
            if let Some(prev) = run {
                store(&mut terms, prev, std::mem::take(&mut items));
            }
            run = Some(m);
        }
        items.push(match h {
            Harmonic::One => (&[][..], false, c.clone()),
            Harmonic::Cos(k) => (&coords[k][..], false, c.clone()),
            Harmonic::Sin(k) => (&coords[k][..], true, c.clone()),
        });
    }
    if let Some(prev) = run {
        store(&mut terms, prev, items);
    }
    let mut used: Vec<u16> = coords.values().flatten().map(|x| x.0).collect();
    used.sort_unstable();
    used.dedup();
    (terms, used)
}

/// Stores the trig parts of the harmonics `items` of the monomial `m` (dropping zero
/// sums).
fn store(terms: &mut Terms, m: &Monomial, items: Vec<Item>) {
    for (t, c) in convert(items) {
        if !c.is_zero() {
            terms.push(((m.clone(), t), c));
        }
    }
}

/// The terms of a product form: `(monomial, trig factors)` and the coefficient, with
/// distinct keys ([`in_basis`] stores them sorted: the monomials in the order of the
/// expression's keys, the trig factors of each in the order of [`convert`]).
type Terms = Vec<((Monomial, TrigMono), Number)>;

/// One harmonic of a monomial's group: its coordinates `(angle index, n_i)` over the
/// basis angles (sorted, from some angle on), sine (`true`) or cosine, and its
/// coefficient: `c · cos(Σ n_i φ_i)` or `c · sin(Σ n_i φ_i)`.
type Item<'a> = (&'a [(u16, i64)], bool, Number);

/// The normal form of a sum of harmonics `items`, one basis angle at a time: with φ the
/// first angle present and ρ the rest of a frequency,
///   cos(nφ + ρ) = cos(nφ) cos ρ − sin(nφ) sin ρ,  sin(nφ + ρ) = sin(nφ) cos ρ + cos(nφ) sin ρ,
/// so `Σ items = Σ_m T_m(c_φ) A_m + s_φ U_{m−1}(c_φ) B_m` with A_m, B_m sums of
/// harmonics of the later angles (gathered over n = ±m, like ones merged), converted
/// the same way. Like terms cancel at each angle before the next is expanded, so the
/// work follows the size of the result, not of the fully expanded harmonics.
fn convert(items: Vec<Item>) -> BTreeMap<TrigMono, Number> {
    let mut out: BTreeMap<TrigMono, Number> = BTreeMap::new();
    let Some(a) = items.iter().filter_map(|i| i.0.first()).map(|f| f.0).min() else {
        // Only constants: cos 0 = 1, sin 0 = 0.
        let mut sum = Number::zero();
        for (_, _, c) in items.iter().filter(|i| !i.1) {
            sum = &sum + c;
        }
        if !sum.is_zero() {
            out.insert(TrigMono::default(), sum);
        }
        return out;
    };
    for (m, (cos_part, sin_part, both_signs)) in split_first_angle(items, a) {
        let (tc, ts) = multiple_angle(a, m as i64);
        // Harmonics of one sign of n keep distinct rests: only ±m can repeat one.
        let merge = |part| if both_signs { merged(part) } else { part };
        add_products(&mut out, &tc, convert(merge(cos_part)));
        if m > 0 {
            add_products(&mut out, &ts, convert(merge(sin_part)));
        }
    }
    out.retain(|_, c| !c.is_zero());
    out
}

/// The groups of [`split_first_angle`]: A_m, B_m and whether both n = m and n = −m
/// occurred.
type Groups<'a> = BTreeMap<u64, (Vec<Item<'a>>, Vec<Item<'a>>, bool)>;

/// The harmonics grouped by m = |n| of the angle `a`: `(A_m, B_m)`, the factors of
/// cos(mφ) and of sin(mφ) (sin(−mφ) = −sin(mφ)), from distinct harmonics.
fn split_first_angle(items: Vec<Item>, a: u16) -> Groups {
    let mut groups: Groups = BTreeMap::new();
    let mut signs: BTreeMap<u64, i64> = BTreeMap::new();
    for (coords, sin, c) in items {
        let Some(&(_, n)) = coords.first().filter(|f| f.0 == a) else {
            groups.entry(0).or_default().0.push((coords, sin, c));
            continue;
        };
        let rest = &coords[1..];
        let seen = *signs.entry(n.unsigned_abs()).or_insert(n.signum());
        let g = groups.entry(n.unsigned_abs()).or_default();
        g.2 |= seen != n.signum();
        let signed = if n < 0 { -&c } else { c.clone() };
        if sin {
            g.0.push((rest, true, c));
            g.1.push((rest, false, signed));
        } else {
            g.0.push((rest, false, c));
            g.1.push((rest, true, -signed));
        }
    }
    groups
}

/// Like harmonics (same coordinates and kind) added, in a stable order.
fn merged(mut items: Vec<Item>) -> Vec<Item> {
    items.sort_by(|x, y| (x.0, x.1).cmp(&(y.0, y.1)));
    let mut out: Vec<Item> = Vec::with_capacity(items.len());
    for (coords, sin, c) in items {
        match out.last_mut() {
            Some(last) if last.0 == coords && last.1 == sin => last.2 = &last.2 + &c,
            _ => out.push((coords, sin, c)),
        }
    }
    out.retain(|i| !i.2.is_zero());
    out
}

/// `out += poly · rest` for a polynomial in the factors of one angle and the normal
/// form `rest` of the later angles (`rest` itself when `out` is empty and `poly` is 1:
/// the group m = 0 comes first).
fn add_products(
    out: &mut BTreeMap<TrigMono, Number>,
    poly: &TrigPoly,
    rest: BTreeMap<TrigMono, Number>,
) {
    if out.is_empty() && poly.len() == 1 && poly[0].0.is_one() && poly[0].1.is_one() {
        *out = rest;
        return;
    }
    for (t, n) in poly {
        let n = Multiplier::of(n);
        for (r, c) in &rest {
            let c = n.times(c);
            match out.entry(t.append(r)) {
                std::collections::btree_map::Entry::Vacant(v) => {
                    v.insert(c);
                }
                std::collections::btree_map::Entry::Occupied(mut o) => {
                    let s = o.get() + &c;
                    *o.get_mut() = s;
                }
            }
        }
    }
}

/// An integer factor of a Chebyshev polynomial, decided once per polynomial term.
enum Multiplier {
    One,
    MinusOne,
    Other(Factor),
}

impl Multiplier {
    fn of(n: &BigInt) -> Multiplier {
        if n.is_one() {
            Multiplier::One
        } else if n.is_negative() && n.magnitude().is_one() {
            Multiplier::MinusOne
        } else {
            Multiplier::Other(Factor::new(BigRational::from_integer(n.clone())))
        }
    }

    /// `c · n` (±1 without a multiplication), identical to `c.scale(n)`.
    fn times(&self, c: &Number) -> Number {
        match self {
            Multiplier::One => c.clone(),
            Multiplier::MinusOne => -c,
            Multiplier::Other(f) => f.times(c),
        }
    }
}

/// The joints inside the harmonics of `e`, sorted.
#[cfg(test)]
fn joints(e: &Expr) -> Vec<u16> {
    joints_of(e.terms().filter_map(|((_, h), _)| h.freq()))
}

/// The joints of the frequencies `freqs`, sorted.
fn joints_of<'f>(freqs: impl Iterator<Item = &'f Freq>) -> Vec<u16> {
    let mut joints: Vec<u16> = Vec::new();
    for k in freqs {
        for &(j, _) in k.pairs() {
            if let Err(i) = joints.binary_search(&j) {
                joints.insert(i, j);
            }
        }
    }
    joints
}

/// The blocks of the basis (module docs): consecutive runs of the joints present,
/// joined greedily at each boundary while the weight W strictly decreases. W is a sum
/// over the boundaries (the term of joint j_i is |k_{j_i} − k_{j_{i+1}}| when j_{i+1}
/// is in its block, |k_{j_i}| when not), so each boundary is decided on its own: joined
/// when Σ_terms |k_{j_i} − k_{j_{i+1}}| < Σ_terms |k_{j_i}|.
fn choose_blocks(e: &Expr) -> Vec<Vec<u16>> {
    Weights::of(e.terms().filter_map(|((_, h), _)| h.freq())).blocks()
}

/// The sums over a set of frequencies that decide the blocks ([`choose_blocks`]): the
/// joints present (sorted), `abs[b] = Σ |k_b|` for each (k_b the coefficient of the
/// b-th joint present) and `joined[b] = Σ |k_b − k_{b+1}|` for each boundary. They add
/// up over the pieces of an expression ([`Weights::sum`]), so a piece's are computed
/// once ([`ProductForms`]).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
struct Weights {
    joints: Vec<u16>,
    abs: Vec<u64>,
    joined: Vec<u64>,
}

impl Weights {
    /// The weights of the frequencies `freqs` (a frequency once per term).
    fn of<'f>(freqs: impl Iterator<Item = &'f Freq>) -> Weights {
        let freqs: Vec<&Freq> = freqs.collect();
        let joints = joints_of(freqs.iter().copied());
        let n = joints.len();
        let (mut abs, mut joined) = (vec![0u64; n], vec![0u64; n.saturating_sub(1)]);
        for f in freqs {
            boundary_weights(&joints, f, &mut abs, &mut joined);
        }
        Weights {
            joints,
            abs,
            joined,
        }
    }

    /// The weights of the union of the terms of `parts` (pieces with distinct terms):
    /// over the union of their joints, a part without one of the two joints of a
    /// boundary has coefficient 0 there, so it adds its Σ |k| of the other joint.
    fn sum(parts: &[&Weights]) -> Weights {
        let mut joints: Vec<u16> = parts
            .iter()
            .flat_map(|w| w.joints.iter().copied())
            .collect();
        joints.sort_unstable();
        joints.dedup();
        let n = joints.len();
        let (mut abs, mut joined) = (vec![0u64; n], vec![0u64; n.saturating_sub(1)]);
        let mut pos: Vec<usize> = Vec::new();
        for w in parts {
            pos.clear();
            pos.extend(
                w.joints
                    .iter()
                    .map(|j| joints.binary_search(j).expect("a joint")),
            );
            for (a, &p) in pos.iter().enumerate() {
                abs[p] += w.abs[a];
                // The boundary before p, when the part's previous joint is not at p − 1.
                if p > 0 && !(a > 0 && pos[a - 1] + 1 == p) {
                    joined[p - 1] += w.abs[a];
                }
                if p + 1 < n {
                    joined[p] += match pos.get(a + 1) {
                        Some(&next) if next == p + 1 => w.joined[a],
                        _ => w.abs[a],
                    };
                }
            }
        }
        Weights {
            joints,
            abs,
            joined,
        }
    }

    /// The blocks: a boundary joined when that makes W strictly smaller.
    fn blocks(&self) -> Vec<Vec<u16>> {
        let mut blocks: Vec<Vec<u16>> = Vec::new();
        for (i, &j) in self.joints.iter().enumerate() {
            match blocks.last_mut() {
                Some(block) if self.joined[i - 1] < self.abs[i - 1] => block.push(j),
                _ => blocks.push(vec![j]),
            }
        }
        blocks
    }
}

/// Adds one frequency's terms to the weights: `abs[b] += |k_b|`,
/// `joined[b] += |k_b − k_{b+1}|` (k_b the coefficient of the b-th joint present),
/// from its non-zero coefficients only (the same integer sums as over every b).
fn boundary_weights(joints: &[u16], f: &Freq, abs: &mut [u64], joined: &mut [u64]) {
    let boundaries = joined.len();
    let mut prev: Option<(usize, i64)> = None;
    for &(j, c) in f.pairs() {
        let b = joints.binary_search(&j).expect("a joint present");
        let c = c as i64;
        match prev {
            Some((pb, pc)) if pb + 1 == b => joined[pb] += (pc - c).unsigned_abs(),
            _ => {
                // k_{b−1} = 0 and, when there is one, k_{pb+1} = 0.
                if let Some((pb, pc)) = prev {
                    joined[pb] += pc.unsigned_abs();
                }
                if b > 0 {
                    joined[b - 1] += c.unsigned_abs();
                }
            }
        }
        abs[b] += c.unsigned_abs();
        prev = Some((b, c));
    }
    if let Some((pb, pc)) = prev.filter(|p| p.0 < boundaries) {
        joined[pb] += pc.unsigned_abs();
    }
}

/// φ_i of every block, in block order.
fn block_angles(blocks: &[Vec<u16>]) -> Vec<Freq> {
    let mut out = Vec::new();
    for b in blocks {
        for i in 0..b.len() {
            let (k, _) = Freq::new(b[..=i].iter().map(|&j| (j, 1))).expect("a non-empty run");
            out.push(k);
        }
    }
    out
}

/// The non-zero coordinates `(angle index, n_i)` of k·θ = Σ n_i φ_i.
fn coordinates(blocks: &[Vec<u16>], k: &Freq) -> Vec<(u16, i64)> {
    let mut out = Vec::new();
    let mut index = 0u16;
    for b in blocks {
        for (i, &j) in b.iter().enumerate() {
            let next = b.get(i + 1).map_or(0, |&j2| k.coeff(j2));
            let n = k.coeff(j) as i64 - next as i64;
            if n != 0 {
                out.push((index, n));
            }
            index += 1;
        }
    }
    out
}

/// cos(n φ_i) = T_|n|(c_i), sin(n φ_i) = sign(n) s_i U_{|n|−1}(c_i).
fn multiple_angle(i: u16, n: i64) -> (TrigPoly, TrigPoly) {
    let m = n.unsigned_abs() as usize;
    if m == 0 {
        return (vec![(TrigMono::default(), BigInt::one())], Vec::new());
    }
    // Chebyshev recurrences: P_{k+1} = 2x P_k − P_{k−1}; T_0 = 1, T_1 = x; U_0 = 1, U_1 = 2x.
    let step = |a: &[BigInt], b: &[BigInt]| -> Vec<BigInt> {
        let mut out = vec![BigInt::zero(); a.len() + 1];
        for (p, x) in a.iter().enumerate() {
            out[p + 1] += x * 2;
        }
        for (p, x) in b.iter().enumerate() {
            out[p] -= x;
        }
        out
    };
    let (mut t0, mut t1) = (vec![BigInt::one()], vec![BigInt::zero(), BigInt::one()]);
    let (mut u0, mut u1) = (vec![BigInt::one()], vec![BigInt::zero(), BigInt::from(2)]);
    for _ in 1..m {
        (t0, t1) = (t1.clone(), step(&t1, &t0));
        (u0, u1) = (u1.clone(), step(&u1, &u0));
    }
    let t = if m == 0 { t0 } else { t1 };
    let sign = if n < 0 { -BigInt::one() } else { BigInt::one() };
    let poly = |coefs: &[BigInt], s: u32, sign: &BigInt| -> TrigPoly {
        coefs
            .iter()
            .enumerate()
            .filter(|(_, x)| !x.is_zero())
            .map(|(p, x)| {
                let mono = if p == 0 && s == 0 {
                    TrigMono::default()
                } else {
                    TrigMono(vec![(i, s, p as u32)])
                };
                (mono, x * sign)
            })
            .collect()
    };
    (poly(&t, 0, &BigInt::one()), poly(&u0, 1, &sign))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::convert::{parse_expr, Symbols};
    use crate::symbolic::eval::compile;
    use crate::symbolic::print::{to_notations_in, TextOptions, TrigForm};
    use proptest::prelude::*;

    fn ex(s: &str) -> Expr {
        parse_expr(s, &Symbols::default()).unwrap()
    }

    #[test]
    fn multiple_angles_are_chebyshev() {
        // cos 3φ = 4c³ − 3c, sin 3φ = s (4c² − 1), sin(−2φ) = −2 s c.
        let (c, s) = multiple_angle(0, 3);
        assert_eq!(c.len(), 2);
        assert!(c.contains(&(TrigMono(vec![(0, 0, 3)]), BigInt::from(4))));
        assert!(s.contains(&(TrigMono(vec![(0, 1, 0)]), BigInt::from(-1))));
        let (_, s) = multiple_angle(0, -2);
        assert_eq!(s, vec![(TrigMono(vec![(0, 1, 1)]), BigInt::from(-2))]);
    }

    /// A random expression over parameters a, b, the velocity qd1, joints 1–4 as
    /// angles (frequencies −2..2) and q3 also polynomially, with rational and √2
    /// coefficients.
    fn random_expr() -> impl Strategy<Value = Expr> {
        let vars = [Var::param("a"), Var::param("b"), Var::qd(1), Var::q(3)];
        let term = (
            (-5i64..=5, 1i64..=4, any::<bool>()),
            prop::collection::vec((0usize..4, 1u32..=2), 0..3),
            0u8..3,
            prop::collection::vec(-2i32..=2, 4),
        )
            .prop_map(move |((n, d, root), fs, kind, ks)| {
                let mut c = Number::ratio(n, d);
                if root {
                    c = &c * &Number::sqrt_rational(&BigRational::from_integer(2.into())).unwrap();
                }
                let m = Monomial::from_factors(fs.into_iter().map(|(i, e)| (vars[i], e)));
                let t = Expr::term(c, m, Harmonic::One);
                // k_j on joints 1–4 (zeros dropped by the ring).
                let k: Vec<(u16, i32)> = (1..=4).zip(ks).collect();
                match kind {
                    0 => t,
                    1 => &t * &Expr::cos(&k),
                    _ => &t * &Expr::sin(&k),
                }
            });
        prop::collection::vec(term, 0..12)
            .prop_map(|ts| ts.into_iter().fold(Expr::zero(), |a, t| a + t))
    }

    fn values(v: Var) -> f64 {
        // A fixed irrational-looking point per variable (joint angles spread on the circle).
        let h = format!("{v:?}")
            .bytes()
            .fold(7u64, |h, b| h.wrapping_mul(31).wrapping_add(b as u64));
        ((h % 10_007) as f64 / 10_007.0) * 5.0 - 2.5
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// The product form maps back to the identical canonical expression, is in normal
        /// form (sine powers ≤ 1), agrees with the compiled harmonic form to 1e-12
        /// relative to Σ|terms|, and its infix parses back to the expression.
        #[test]
        fn product_form_round_trips(e in random_expr()) {
            let p = ProductForm::of(&e);
            prop_assert_eq!(p.to_expr(), e.clone());
            prop_assert!(p.terms().all(|(_, t, _)| t.factors().iter().all(|f| f.1 <= 1)));
            let vars: Vec<Var> = e.vars().into_iter().collect();
            let x: Vec<f64> = vars.iter().map(|&v| values(v)).collect();
            let h = compile(&e, &vars).unwrap().eval(&x);
            let bound: f64 = 1.0 + e.terms().map(|((m, _), c)| {
                m.factors().iter().fold(c.to_f64().abs(), |a, &(v, k)| a * values(v).abs().powi(k as i32))
            }).sum::<f64>();
            prop_assert!((p.eval_f64(values) - h).abs() <= 1e-12 * bound);
            let n = to_notations_in(&e, &TextOptions::default(), TrigForm::Product);
            // The parser reads at most MAX_TEXT_CHARS (as a problem file's entry): a
            // longer product form (a few harmonics of high order in four angles can
            // give one) is checked by the round trip above only.
            if n.infix.chars().count() <= crate::symbolic::grammar::MAX_TEXT_CHARS {
                prop_assert_eq!(parse_expr(&n.infix, &Symbols::default()).unwrap(), e.clone());
            }
            prop_assert_eq!(n.terms, p.len());
        }
    }

    /// Sums of pieces times velocity monomials (S_ij = Σ_k c_ijk q̇_k, c_i with 2 c_ijk,
    /// τ = M q̈ + c + g), exact and in floating point.
    fn assembled(xs: &[Expr]) -> Vec<Expr> {
        let v = |i: u16| Expr::qd(i + 2);
        let s = xs
            .iter()
            .zip(0..)
            .fold(Expr::zero(), |a, (x, k)| a + x * &v(k));
        let two = Number::int(2);
        let mut c = &(&xs[0] * &v(0)) * &v(0);
        c += &(&(&xs[1].scale(&two) * &v(0)) * &v(1));
        c += &(&(&xs[2] * &v(1)) * &v(1));
        let tau = &(&(&xs[0] * &Expr::qdd(1)) + &c) + &xs[2];
        let mut out = vec![
            s,
            c,
            tau,
            xs[1].scale(&two),
            xs[0].scale(&Number::ratio(1, 2)),
        ];
        out.extend(out.clone().iter().map(Expr::to_float));
        out
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(100))]

        /// Product forms assembled from converted pieces equal the direct conversion,
        /// whatever was converted before (pieces first, or the sums first).
        #[test]
        fn shared_pieces_give_the_direct_product_form(
            xs in prop::collection::vec(random_expr(), 3),
            pieces_first in any::<bool>(),
        ) {
            let mut forms = ProductForms::new();
            let sums = assembled(&xs);
            let mut all: Vec<&Expr> = xs.iter().chain(&sums).collect();
            if !pieces_first {
                all.reverse();
            }
            for e in all {
                prop_assert_eq!(forms.of(e), ProductForm::of(e));
            }
        }
    }

    /// The greedy joining as first written: whole weights W compared at each boundary.
    fn blocks_by_whole_weights(e: &Expr) -> Vec<Vec<u16>> {
        let weight = |blocks: &[Vec<u16>]| -> u64 {
            (e.terms().filter_map(|((_, h), _)| h.freq()))
                .map(|k| {
                    coordinates(blocks, k)
                        .iter()
                        .map(|x| x.1.unsigned_abs())
                        .sum::<u64>()
                })
                .sum()
        };
        let mut blocks: Vec<Vec<u16>> = joints(e).iter().map(|&j| vec![j]).collect();
        let mut i = 0;
        while i + 1 < blocks.len() {
            let mut joined = blocks.clone();
            let next = joined.remove(i + 1);
            joined[i].extend(next);
            if weight(&joined) < weight(&blocks) {
                blocks = joined;
            } else {
                i += 1;
            }
        }
        blocks
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// Deciding each boundary on its own chooses the blocks of the whole-weight greedy.
        #[test]
        fn boundaries_decide_as_the_whole_weight(e in random_expr(), f in random_expr()) {
            let e = &(&e * &f) + &e;
            prop_assert_eq!(choose_blocks(&e), blocks_by_whole_weights(&e));
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(100))]

        /// The notations built on demand (a subset, through a shared cache) are the
        /// strings of the eager three, the others empty, in every trig form, exact and
        /// in floating point.
        #[test]
        fn notations_on_demand_equal_the_eager_ones(
            xs in prop::collection::vec(random_expr(), 3),
        ) {
            use crate::symbolic::print::{to_notations_only, NotationSet};
            let sets = [
                NotationSet::TEXT,
                NotationSet::LATEX,
                NotationSet::ALL,
                NotationSet { text: false, infix: true, latex: false },
            ];
            let opts = TextOptions::default();
            let mut all: Vec<Expr> = xs.clone();
            all.extend(assembled(&xs));
            for form in [TrigForm::Auto, TrigForm::Product, TrigForm::Harmonic] {
                for set in sets {
                    let mut forms = ProductForms::new();
                    for e in &all {
                        let eager = to_notations_in(e, &opts, form);
                        let only = to_notations_only(e, &opts, form, set, &mut forms);
                        let pick = |on: bool, s: &str| if on { s.to_string() } else { String::new() };
                        prop_assert_eq!(&only.text, &pick(set.text, &eager.text));
                        prop_assert_eq!(&only.infix, &pick(set.infix, &eager.infix));
                        prop_assert_eq!(&only.latex, &pick(set.latex, &eager.latex));
                        prop_assert_eq!(only.terms, eager.terms);
                    }
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// The weights summed over an expression's velocity pieces are those of the
        /// whole expression (so are its blocks).
        #[test]
        fn piece_weights_sum_to_the_whole(xs in prop::collection::vec(random_expr(), 3)) {
            for e in xs.iter().chain(&assembled(&xs)) {
                let cuts = velocity_pieces(e);
                let parts: Vec<Weights> = cuts.iter().map(|(_, c)| cut_weights(c)).collect();
                let sum = Weights::sum(&parts.iter().collect::<Vec<_>>());
                let whole = Weights::of(e.terms().filter_map(|((_, h), _)| h.freq()));
                prop_assert_eq!(&sum, &whole);
                prop_assert_eq!(sum.blocks(), blocks_by_whole_weights(e));
            }
        }
    }

    #[test]
    fn a_piece_is_reused_only_where_its_angles_are_basis_angles() {
        // x alone converts over q2, q2 + q3; in y over q2, q3 it converts again.
        let x = ex("a*cos(q2)*cos(q2 + q3) + b*cos(q2 + q3)^2");
        let y = &(&x * &Expr::qd(1)) + &ex("qd2*(cos(q3)^7 + cos(q2)^7)");
        let angles = |e: &Expr| -> Vec<Vec<(u16, i32)>> {
            let p = ProductForm::of(e);
            p.angles().iter().map(|k| k.pairs().to_vec()).collect()
        };
        assert_eq!(angles(&x), vec![vec![(2, 1)], vec![(2, 1), (3, 1)]]);
        assert_eq!(angles(&y), vec![vec![(2, 1)], vec![(3, 1)]]);
        let mut forms = ProductForms::new();
        for e in [&x, &y, &y, &x] {
            assert_eq!(forms.of(e), ProductForm::of(e));
        }
        let pieces: Vec<&Piece> = forms.pieces.values().flatten().collect();
        assert_eq!(pieces.len(), 2, "x and the piece of q̇2 in y");
        assert!(
            pieces.iter().any(|p| p.forms.len() == 2),
            "x over both bases"
        );
    }

    #[test]
    fn parallel_joints_join_into_one_block() {
        // Products of c2, c23 give 2 q2 + q3, q3, 2 q2 + 2 q3: the basis q2, q2 + q3.
        let e = ex("a*cos(q2)*cos(q2 + q3) + b*cos(q2 + q3)^2 + cos(q2)^2");
        let p = ProductForm::of(&e);
        let names: Vec<_> = p.angles().iter().map(|k| k.pairs().to_vec()).collect();
        assert_eq!(names, vec![vec![(2, 1)], vec![(2, 1), (3, 1)]]);
        assert_eq!(p.len(), 3);
        assert_eq!(p.to_expr(), e);
        // A planar 3R's M: c2, c3, c23 keep the singletons q2, q3.
        let m = ex("a + b*cos(q2) + c*cos(q3) + d*cos(q2 + q3)");
        let p = ProductForm::of(&m);
        assert_eq!(p.angles().len(), 2);
        assert_eq!(p.len(), 5);
        assert_eq!(p.to_expr(), m);
    }
}
