//! Products of expressions over inline term keys: the monomial's factors and the
//! harmonic's frequency held in fixed arrays ([`PackedKey`]), so that the term products
//! of [`Expr::mul_expr`] and [`Expr::square`] neither allocate per term nor chase
//! pointers while they are sorted; only the distinct keys of the result become
//! [`Key`]s.
//!
//! The result is the one [`Expr::from_terms`] builds from the same term products: the
//! packed keys compare exactly as the keys they stand for (the monomial's `(Var, power)`
//! pairs lexicographically, then One < Cos < Sin, then the frequency's `(angle, k)`
//! pairs), the products are generated in the same order with the same coefficient
//! operations, and ties keep that order (sort by key, then by position), so each key's
//! values are added in the same order: floating-point rounding and zero tests included.
//! A key too long for the arrays (more than [`PM`] factors or [`PF`] angles, a power or
//! a frequency entry out of range) makes the caller use the general path.

use super::{Expr, Freq, Harmonic, Key, Monomial, Var};
use crate::symbolic::number::{rat, Number};
use std::cmp::Ordering;

/// The most factors of a packed monomial.
const PM: usize = 8;
/// The most angles of a packed frequency.
const PF: usize = 8;
/// Products of fewer term pairs (and sums of fewer terms) take the general path: packing
/// costs more than it saves there.
const SMALL: usize = 48;

/// A term key in fixed arrays: `mono[..nm]` are the monomial's factors, `freq[..nf]`
/// the frequency's `(angle, k)` pairs, `tag` 0 for 1, 1 for cos, 2 for sin.
#[derive(Clone, Copy)]
struct PackedKey {
    mono: [(Var, u32); PM],
    freq: [(u16, i16); PF],
    nm: u8,
    nf: u8,
    tag: u8,
}

impl PackedKey {
    fn mono(&self) -> &[(Var, u32)] {
        &self.mono[..self.nm as usize]
    }

    /// The frequency's pairs (k_j as i16: the same order as the i32 they stand for).
    fn freq(&self) -> &[(u16, i16)] {
        &self.freq[..self.nf as usize]
    }

    /// The same order as [`Key`]'s derived one.
    fn cmp(&self, o: &PackedKey) -> Ordering {
        self.mono()
            .cmp(o.mono())
            .then(self.tag.cmp(&o.tag))
            .then_with(|| self.freq().cmp(o.freq()))
    }

    /// Packs a key (None when it does not fit).
    fn of(key: &Key) -> Option<PackedKey> {
        let (m, h) = key;
        let (tag, f): (u8, &[(u16, i32)]) = match h {
            Harmonic::One => (0, &[]),
            Harmonic::Cos(k) => (1, &k.0),
            Harmonic::Sin(k) => (2, &k.0),
        };
        if m.0.len() > PM || f.len() > PF {
            return None;
        }
        let mut p = PackedKey {
            mono: [(Var(0), 0); PM],
            freq: [(0, 0); PF],
            nm: m.0.len() as u8,
            nf: f.len() as u8,
            tag,
        };
        p.mono[..m.0.len()].copy_from_slice(&m.0);
        for (slot, &(j, k)) in p.freq.iter_mut().zip(f) {
            *slot = (j, i16::try_from(k).ok()?);
        }
        Some(p)
    }

    /// The key it stands for.
    fn key(&self) -> Key {
        let m = Monomial(self.mono().to_vec());
        let f = || Freq(self.freq().iter().map(|&(j, k)| (j, k as i32)).collect());
        let h = match self.tag {
            0 => Harmonic::One,
            1 => Harmonic::Cos(f()),
            _ => Harmonic::Sin(f()),
        };
        (m, h)
    }
}

/// The product of the monomials (as [`Monomial::mul`]); None past [`PM`] factors.
fn mono_mul(a: &[(Var, u32)], b: &[(Var, u32)], out: &mut PackedKey) -> Option<()> {
    let (mut i, mut j, mut n) = (0, 0, 0);
    while i < a.len() || j < b.len() {
        let f = match (a.get(i), b.get(j)) {
            (Some(x), Some(y)) if x.0 == y.0 => {
                i += 1;
                j += 1;
                (x.0, x.1.checked_add(y.1)?)
            }
            (Some(x), Some(y)) if x.0 < y.0 => {
                i += 1;
                *x
            }
            (Some(x), None) => {
                i += 1;
                *x
            }
            (_, Some(y)) => {
                j += 1;
                *y
            }
            (None, None) => unreachable!(),
        };
        *out.mono.get_mut(n)? = f;
        n += 1;
    }
    out.nm = n as u8;
    Some(())
}

/// `a ± b` (sign ±1), normalised as [`Freq::combine`]: the pairs into `out`, returning
/// (count, the sign s with a ± b = s · normalised); count 0 for the zero frequency.
fn freq_combine(
    a: &[(u16, i16)],
    b: &[(u16, i16)],
    sign: i16,
    out: &mut [(u16, i16); PF],
) -> Option<(u8, i32)> {
    let (mut i, mut j, mut n) = (0, 0, 0);
    while i < a.len() || j < b.len() {
        let take_a = j >= b.len() || (i < a.len() && a[i].0 < b[j].0);
        let take_b = i >= a.len() || (j < b.len() && b[j].0 < a[i].0);
        let p = if take_a {
            i += 1;
            a[i - 1]
        } else if take_b {
            j += 1;
            (b[j - 1].0, sign.checked_mul(b[j - 1].1)?)
        } else {
            let k = a[i].1.checked_add(sign.checked_mul(b[j].1)?)?;
            i += 1;
            j += 1;
            if k == 0 {
                continue;
            }
            (a[i - 1].0, k)
        };
        *out.get_mut(n)? = p;
        n += 1;
    }
    if n > 0 && out[0].1 < 0 {
        for p in &mut out[..n] {
            p.1 = p.1.checked_neg()?;
        }
        return Some((n as u8, -1));
    }
    Some((n as u8, 1))
}

/// One harmonic of a product: `(key, sign)`, as [`Harmonic::mul`] gives them.
type Half = (PackedKey, i32);

/// The product `t1 · t2` of two packed keys: `(halved, [(key, sign); 2])` as
/// [`Harmonic::mul`] (sign 0: no term), the monomial as [`Monomial::mul`].
fn key_mul(a: &PackedKey, b: &PackedKey) -> Option<(bool, [Half; 2])> {
    let mut base = *a;
    mono_mul(a.mono(), b.mono(), &mut base)?;
    if a.tag == 0 || b.tag == 0 {
        let h = if a.tag == 0 { b } else { a };
        base.tag = h.tag;
        base.nf = h.nf;
        base.freq = h.freq;
        return Some((false, [(base, 1), (base, 0)]));
    }
    let (mut d, mut s) = (base, base);
    let (nd, sd) = freq_combine(a.freq(), b.freq(), -1, &mut d.freq)?;
    let (ns, ss) = freq_combine(a.freq(), b.freq(), 1, &mut s.freq)?;
    d.nf = nd;
    s.nf = ns;
    // A zero frequency: cos 0 = 1, sin 0 = 0 (sign 0).
    let cos = |mut k: PackedKey| {
        k.tag = if k.nf == 0 { 0 } else { 1 };
        (k, 1)
    };
    let sin = |mut k: PackedKey, sign: i32| {
        k.tag = if k.nf == 0 { 0 } else { 2 };
        (k, if k.nf == 0 { 0 } else { sign })
    };
    let pair = match (a.tag, b.tag) {
        (1, 1) => [cos(d), cos(s)],
        (2, 2) => [cos(d), (cos(s).0, -1)],
        (2, 1) => [sin(s, ss), sin(d, sd)],
        _ => {
            let (k, sign) = sin(d, sd);
            [sin(s, ss), (k, -sign)]
        }
    };
    Some((true, pair))
}

/// The unsorted term products with their positions, and their coefficients.
struct Products {
    keys: Vec<(PackedKey, u32)>,
    values: Vec<Number>,
}

impl Products {
    fn with_capacity(n: usize) -> Self {
        Products {
            keys: Vec::with_capacity(n),
            values: Vec::with_capacity(n),
        }
    }

    fn push(&mut self, k: PackedKey, c: Number) {
        self.keys.push((k, self.values.len() as u32));
        self.values.push(c);
    }

    /// `(2 if doubled) · t1 · t2`, pushed as [`super::push_term_product`] pushes it.
    fn product(
        &mut self,
        (k1, c1): (&PackedKey, &Number),
        (k2, c2): (&PackedKey, &Number),
        doubled: bool,
    ) -> Option<()> {
        let (halved, [(ha, sa), (hb, sb)]) = key_mul(k1, k2)?;
        let c = c1 * c2;
        let c = match (halved, doubled) {
            (true, false) => c.scale(&rat(1, 2)),
            (false, true) => c.scale(&rat(2, 1)),
            _ => c,
        };
        if sb != 0 {
            self.push(hb, if sb > 0 { c.clone() } else { -&c });
        }
        if sa != 0 {
            self.push(ha, if sa > 0 { c } else { -c });
        }
        Some(())
    }

    /// The sum, as [`Expr::from_terms`] adds it.
    fn sum(mut self) -> Expr {
        self.keys
            .sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(&b.1)));
        let values = &mut self.values;
        let sorted = self.keys.iter().map(|&(k, i)| {
            let c = std::mem::replace(&mut values[i as usize], Number::zero());
            (k, c)
        });
        let run = super::sum_runs(sorted, |a: &PackedKey, b| a.cmp(b).is_eq());
        Expr {
            terms: run.into_iter().map(|(k, c)| (k.key(), c)).collect(),
        }
    }
}

/// The packed terms of an expression, the most factors and angles of one, and the
/// distinct variables and angles of all (None when a key does not fit).
struct Packed<'a> {
    terms: Vec<(PackedKey, &'a Number)>,
    nm: usize,
    nf: usize,
    vars: Vec<Var>,
    angles: Vec<u16>,
}

fn pack(e: &Expr) -> Option<Packed<'_>> {
    let terms: Vec<_> = e
        .terms
        .iter()
        .map(|(k, c)| PackedKey::of(k).map(|p| (p, c)))
        .collect::<Option<_>>()?;
    let nm = terms.iter().map(|t| t.0.nm as usize).max().unwrap_or(0);
    let nf = terms.iter().map(|t| t.0.nf as usize).max().unwrap_or(0);
    let mut vars: Vec<Var> = terms
        .iter()
        .flat_map(|t| t.0.mono().iter().map(|f| f.0))
        .collect();
    let mut angles: Vec<u16> = terms
        .iter()
        .flat_map(|t| t.0.freq().iter().map(|p| p.0))
        .collect();
    vars.sort_unstable();
    vars.dedup();
    angles.sort_unstable();
    angles.dedup();
    Some(Packed {
        terms,
        nm,
        nf,
        vars,
        angles,
    })
}

/// The size of the union of two sorted, distinct lists.
fn union_len<T: Ord>(a: &[T], b: &[T]) -> usize {
    let common = a.iter().filter(|x| b.binary_search(x).is_ok()).count();
    a.len() + b.len() - common
}

/// Whether every product of terms of `a` and `b` fits (so that the packed path does not
/// give up half way): by the longest keys, or by the variables and angles of all.
fn fits(a: &Packed, b: &Packed) -> bool {
    let mono = a.nm + b.nm <= PM || union_len(&a.vars, &b.vars) <= PM;
    let freq = a.nf + b.nf <= PF || union_len(&a.angles, &b.angles) <= PF;
    mono && freq
}

/// `a · b` as [`Expr::mul_expr`] computes it (None: a key does not fit).
pub(super) fn mul(a: &Expr, b: &Expr) -> Option<Expr> {
    if a.len() * b.len() < SMALL {
        return None;
    }
    let (a, b) = (pack(a)?, pack(b)?);
    if !fits(&a, &b) {
        return None;
    }
    let (pa, pb) = (a.terms, b.terms);
    let mut out = Products::with_capacity(2 * pa.len() * pb.len());
    for (ka, ca) in &pa {
        for (kb, cb) in &pb {
            out.product((ka, ca), (kb, cb), false)?;
        }
    }
    Some(out.sum())
}

/// `e²` as [`Expr::square`] computes it (None: a key does not fit).
pub(super) fn square(e: &Expr) -> Option<Expr> {
    if e.len() * e.len() < SMALL {
        return None;
    }
    let e = pack(e)?;
    if !fits(&e, &e) {
        return None;
    }
    let p = e.terms;
    let mut out = Products::with_capacity(p.len() * (p.len() + 1));
    for (i, (ka, ca)) in p.iter().enumerate() {
        out.product((ka, ca), (ka, ca), false)?;
        for (kb, cb) in &p[i + 1..] {
            out.product((ka, ca), (kb, cb), true)?;
        }
    }
    Some(out.sum())
}

/// The stable key order of `terms` (their positions, sorted by key, ties in the given
/// order), by their packed keys; None when a key does not fit.
pub(super) fn stable_order(terms: &[(Key, Number)]) -> Option<Vec<u32>> {
    if terms.len() < SMALL {
        return None;
    }
    let mut keys: Vec<(PackedKey, u32)> = Vec::with_capacity(terms.len());
    for (i, (k, _)) in terms.iter().enumerate() {
        keys.push((PackedKey::of(k)?, i as u32));
    }
    keys.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(&b.1)));
    Some(keys.into_iter().map(|(_, i)| i).collect())
}
