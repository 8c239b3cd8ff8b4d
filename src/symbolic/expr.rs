//! The canonical ring of robot-dynamics expressions.
//!
//! Owns variables ([`Var`]), monomials, harmonics and [`Expr`], with the ring
//! operations, partial and time derivatives and the coefficient split.
//!
//! Every expression is one sparse sum
//! `Σ c · x1^e1 ⋯ xn^en · h`,  h ∈ {1, cos(k·θ), sin(k·θ)},
//! with c an exact [`Number`], x polynomial variables (parameters, q, q̇, q̈, free
//! variables such as `s`) and θ = (q1, q2, ...) the joint angles. The frequency k is an
//! integer vector whose first non-zero entry is positive (cos(−x) = cos x,
//! sin(−x) = −sin x). A joint variable qj is a polynomial variable where it appears
//! polynomially and an angle where it appears inside cos/sin: qj, cos(qj) and sin(qj)
//! are algebraically independent apart from cos² + sin² = 1, which product-to-sum
//! already applies, so the form stays unique. A declared symbol may be an angle too
//! (`cos(q2 + alpha)`, a gravity direction `g0*sin(alpha)`): the angles θ are the joint
//! angles followed by the angle symbols ([`Var::angle_index`], from
//! [`SYMBOL_ANGLE_BASE`] on), constant in time, with the same rules. Terms live in a
//! `BTreeMap`, so equality is structural.

use num_rational::BigRational;
use num_traits::One;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::sync::{OnceLock, RwLock};

use super::number::{rat, Number};
use super::{Budget, SymbolicError};

mod packed;

/// A variable: an interned id (copyable, cheap to compare).
///
/// Ids encode the kind in the top two bits: joint positions, velocities and
/// accelerations carry their 1-based index; parameters and free variables are
/// interned by name in a process-wide table.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Debug)]
pub struct Var(u32);

/// What a [`Var`] stands for (ordered for display: parameters, q, q̇, q̈, free).
///
/// Names are interned for the life of the process (`&'static str`), so reading a
/// variable's kind never allocates.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Debug)]
pub enum VarKind {
    /// A declared symbol (`a1`, `m3`, `g0`, `K_P1`): constant in time.
    Param(&'static str),
    /// Joint position q_i (1-based): an angle inside cos/sin, else polynomial.
    Q(u16),
    /// Joint velocity q̇_i.
    Qd(u16),
    /// Joint acceleration q̈_i.
    Qdd(u16),
    /// A free polynomial variable (e.g. Laplace `s`): constant in time.
    Free(&'static str),
}

const TAG_SHIFT: u32 = 30;
const TAG_Q: u32 = 0;
const TAG_QD: u32 = 1;
const TAG_QDD: u32 = 2;
const TAG_NAMED: u32 = 3;

/// The first angle index of a declared symbol used as an angle: indices below it are
/// joints (θ_j = q_j), index `SYMBOL_ANGLE_BASE + i` is the declared symbol with
/// interned id i (constant in time).
pub const SYMBOL_ANGLE_BASE: u16 = 0x8000;

/// `true` when the angle index `j` of a frequency is a declared symbol, not a joint.
pub fn is_symbol_angle(j: u16) -> bool {
    j >= SYMBOL_ANGLE_BASE
}

/// Named variables: `names[id]` and its inverse. Each distinct name is leaked once
/// (a handful of symbols per process), which makes [`Var::kind`] a copy.
#[derive(Default)]
struct Interner {
    names: Vec<VarKind>,
    params: HashMap<&'static str, u32>,
    frees: HashMap<&'static str, u32>,
}

fn interner() -> &'static RwLock<Interner> {
    static I: OnceLock<RwLock<Interner>> = OnceLock::new();
    I.get_or_init(Default::default)
}

impl Var {
    /// Joint position q_i (i ≥ 1).
    pub fn q(i: u16) -> Var {
        Var((TAG_Q << TAG_SHIFT) | i as u32)
    }
    /// Joint velocity q̇_i.
    pub fn qd(i: u16) -> Var {
        Var((TAG_QD << TAG_SHIFT) | i as u32)
    }
    /// Joint acceleration q̈_i.
    pub fn qdd(i: u16) -> Var {
        Var((TAG_QDD << TAG_SHIFT) | i as u32)
    }
    /// The declared symbol `name` (names of the form `q1`, `qd1`, `qdd1` are read
    /// back as joint variables by the converter, so avoid them for parameters).
    pub fn param(name: &str) -> Var {
        Var::named(name, false)
    }
    /// The free polynomial variable `name`.
    pub fn free(name: &str) -> Var {
        Var::named(name, true)
    }

    fn named(name: &str, free: bool) -> Var {
        fn map(i: &Interner, free: bool) -> &HashMap<&'static str, u32> {
            if free {
                &i.frees
            } else {
                &i.params
            }
        }
        if let Some(&id) = map(&interner().read().unwrap(), free).get(name) {
            return Var((TAG_NAMED << TAG_SHIFT) | id);
        }
        let mut w = interner().write().unwrap();
        if let Some(&id) = map(&w, free).get(name) {
            return Var((TAG_NAMED << TAG_SHIFT) | id);
        }
        let name: &'static str = Box::leak(name.to_string().into_boxed_str());
        let id = w.names.len() as u32;
        w.names.push(if free {
            VarKind::Free(name)
        } else {
            VarKind::Param(name)
        });
        if free {
            w.frees.insert(name, id);
        } else {
            w.params.insert(name, id);
        }
        Var((TAG_NAMED << TAG_SHIFT) | id)
    }

    /// The joint index when this is q_i (the angle θ_i inside harmonics).
    pub fn joint_q(self) -> Option<u16> {
        (self.0 >> TAG_SHIFT == TAG_Q).then_some(self.0 as u16)
    }

    /// The angle index of this variable inside cos/sin: `j` for q_j, and
    /// [`SYMBOL_ANGLE_BASE`] + its id for a declared symbol (None for q̇, q̈, free
    /// variables and the rare symbol interned past the index range).
    pub fn angle_index(self) -> Option<u16> {
        if let Some(j) = self.joint_q() {
            return Some(j);
        }
        let id = self.0 & ((1 << TAG_SHIFT) - 1);
        (self.is_param() && id < (u16::MAX - SYMBOL_ANGLE_BASE) as u32)
            .then(|| SYMBOL_ANGLE_BASE + id as u16)
    }

    /// The variable of the angle index `j` ([`Var::angle_index`]'s inverse): q_j for a
    /// joint, the declared symbol otherwise.
    pub fn of_angle(j: u16) -> Var {
        if is_symbol_angle(j) {
            Var((TAG_NAMED << TAG_SHIFT) | (j - SYMBOL_ANGLE_BASE) as u32)
        } else {
            Var::q(j)
        }
    }

    /// The joint index when this is q̇_i.
    pub fn joint_qd(self) -> Option<u16> {
        (self.0 >> TAG_SHIFT == TAG_QD).then_some(self.0 as u16)
    }

    /// `true` for q_i, q̇_i, q̈_i.
    pub fn is_joint(self) -> bool {
        self.0 >> TAG_SHIFT != TAG_NAMED
    }

    /// `true` for a declared symbol (a parameter), without copying its name.
    pub fn is_param(self) -> bool {
        self.0 >> TAG_SHIFT == TAG_NAMED
            && matches!(
                interner().read().unwrap().names[(self.0 & ((1 << TAG_SHIFT) - 1)) as usize],
                VarKind::Param(_)
            )
    }

    /// What the variable stands for.
    pub fn kind(self) -> VarKind {
        let i = (self.0 & ((1 << TAG_SHIFT) - 1)) as u16;
        match self.0 >> TAG_SHIFT {
            TAG_Q => VarKind::Q(i),
            TAG_QD => VarKind::Qd(i),
            TAG_QDD => VarKind::Qdd(i),
            _ => interner().read().unwrap().names[(self.0 & ((1 << TAG_SHIFT) - 1)) as usize],
        }
    }

    /// The name in plain notation: `q1`, `qd1`, `qdd1`, or the symbol name.
    pub fn name(self) -> String {
        match self.kind() {
            VarKind::Q(i) => format!("q{i}"),
            VarKind::Qd(i) => format!("qd{i}"),
            VarKind::Qdd(i) => format!("qdd{i}"),
            VarKind::Param(s) | VarKind::Free(s) => s.to_string(),
        }
    }
}

/// A monomial `x1^e1 ⋯ xn^en`: sorted by variable, all powers ≥ 1.
#[derive(Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Debug, Default)]
pub struct Monomial(pub(crate) Vec<(Var, u32)>);

impl Monomial {
    /// The empty monomial 1.
    pub fn one() -> Self {
        Monomial(Vec::new())
    }

    /// The single variable `x`.
    pub fn var(v: Var) -> Self {
        Monomial(vec![(v, 1)])
    }

    /// Builds a monomial from factors in any order (repeated variables add powers).
    pub fn from_factors(factors: impl IntoIterator<Item = (Var, u32)>) -> Self {
        let mut m = Monomial::one();
        for (v, e) in factors {
            if e > 0 {
                m = m.mul(&Monomial(vec![(v, e)]));
            }
        }
        m
    }

    /// The factors `(x, e)`, sorted by variable.
    pub fn factors(&self) -> &[(Var, u32)] {
        &self.0
    }

    /// `true` for the monomial 1.
    pub fn is_one(&self) -> bool {
        self.0.is_empty()
    }

    /// The power of `v`.
    pub fn power(&self, v: Var) -> u32 {
        self.0
            .binary_search_by_key(&v, |f| f.0)
            .map(|i| self.0[i].1)
            .unwrap_or(0)
    }

    /// Total degree Σ e_i.
    pub fn degree(&self) -> u32 {
        self.0.iter().map(|f| f.1).sum()
    }

    /// Product: merge of the sorted factor lists.
    pub fn mul(&self, o: &Monomial) -> Monomial {
        if o.0.is_empty() {
            return self.clone();
        }
        if self.0.is_empty() {
            return o.clone();
        }
        let (a, b) = (&self.0, &o.0);
        let mut out = Vec::with_capacity(a.len() + b.len());
        let (mut i, mut j) = (0, 0);
        while i < a.len() && j < b.len() {
            match a[i].0.cmp(&b[j].0) {
                std::cmp::Ordering::Less => {
                    out.push(a[i]);
                    i += 1;
                }
                std::cmp::Ordering::Greater => {
                    out.push(b[j]);
                    j += 1;
                }
                std::cmp::Ordering::Equal => {
                    out.push((a[i].0, a[i].1 + b[j].1));
                    i += 1;
                    j += 1;
                }
            }
        }
        out.extend_from_slice(&a[i..]);
        out.extend_from_slice(&b[j..]);
        Monomial(out)
    }

    /// `self / o` when o divides self.
    pub fn div(&self, o: &Monomial) -> Option<Monomial> {
        let mut out = self.0.clone();
        for &(v, e) in &o.0 {
            let i = out.binary_search_by_key(&v, |f| f.0).ok()?;
            if out[i].1 < e {
                return None;
            }
            out[i].1 -= e;
        }
        out.retain(|f| f.1 > 0);
        Some(Monomial(out))
    }

    /// Greatest common divisor (minimum powers).
    pub fn gcd(&self, o: &Monomial) -> Monomial {
        Monomial(
            self.0
                .iter()
                .filter_map(|&(v, e)| {
                    let f = o.power(v);
                    (f > 0).then_some((v, e.min(f)))
                })
                .collect(),
        )
    }

    /// Splits into (factors with `pred`, the others).
    pub fn partition(&self, pred: impl Fn(Var) -> bool) -> (Monomial, Monomial) {
        let (a, b) = self.0.iter().partition(|f| pred(f.0));
        (Monomial(a), Monomial(b))
    }

    /// ∂/∂v: `(e, m / v)` when v appears with power e ≥ 1.
    fn diff(&self, v: Var) -> Option<(u32, Monomial)> {
        let i = self.0.binary_search_by_key(&v, |f| f.0).ok()?;
        let mut out = self.0.clone();
        let e = out[i].1;
        if e == 1 {
            out.remove(i);
        } else {
            out[i].1 -= 1;
        }
        Some((e, Monomial(out)))
    }
}

/// An integer frequency vector k over the angles: sorted `(angle index, k_j)` pairs,
/// k_j ≠ 0, first entry positive. An angle index is a joint (q_j) below
/// [`SYMBOL_ANGLE_BASE`], a declared symbol from it on ([`Var::of_angle`]).
#[derive(Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Debug)]
pub struct Freq(pub(crate) Vec<(u16, i32)>);

impl Freq {
    /// Builds k·θ from `(joint, k_j)` pairs in any order; returns the normalised
    /// frequency and the sign s with k·θ = s·(normalised) (None: k = 0).
    pub fn new(pairs: impl IntoIterator<Item = (u16, i32)>) -> Option<(Freq, i32)> {
        let mut map: BTreeMap<u16, i32> = BTreeMap::new();
        for (j, k) in pairs {
            *map.entry(j).or_default() += k;
        }
        Freq::normalise(map.into_iter().filter(|p| p.1 != 0).collect())
    }

    fn normalise(mut v: Vec<(u16, i32)>) -> Option<(Freq, i32)> {
        let first = v.first()?.1;
        if first < 0 {
            v.iter_mut().for_each(|p| p.1 = -p.1);
            Some((Freq(v), -1))
        } else {
            Some((Freq(v), 1))
        }
    }

    /// The pairs `(joint, k_j)`.
    pub fn pairs(&self) -> &[(u16, i32)] {
        &self.0
    }

    /// k_j.
    pub fn coeff(&self, j: u16) -> i32 {
        self.0
            .binary_search_by_key(&j, |p| p.0)
            .map(|i| self.0[i].1)
            .unwrap_or(0)
    }

    /// a ± b (sign = ±1), normalised.
    fn combine(&self, o: &Freq, sign: i32) -> Option<(Freq, i32)> {
        let (a, b) = (&self.0, &o.0);
        let mut out = Vec::with_capacity(a.len() + b.len());
        let (mut i, mut j) = (0, 0);
        while i < a.len() || j < b.len() {
            let take_a = j >= b.len() || (i < a.len() && a[i].0 < b[j].0);
            let take_b = i >= a.len() || (j < b.len() && b[j].0 < a[i].0);
            if take_a {
                out.push(a[i]);
                i += 1;
            } else if take_b {
                out.push((b[j].0, sign * b[j].1));
                j += 1;
            } else {
                let k = a[i].1 + sign * b[j].1;
                if k != 0 {
                    out.push((a[i].0, k));
                }
                i += 1;
                j += 1;
            }
        }
        Freq::normalise(out)
    }
}

/// The trigonometric factor of a term.
#[derive(Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Debug)]
pub enum Harmonic {
    One,
    Cos(Freq),
    Sin(Freq),
}

impl Harmonic {
    /// `cos(s·k·θ)` for a signed, normalised frequency: cos is even.
    fn cos_of(f: Option<(Freq, i32)>) -> (Harmonic, i32) {
        match f {
            None => (Harmonic::One, 1),
            Some((k, _)) => (Harmonic::Cos(k), 1),
        }
    }

    /// `sin(s·k·θ) = s sin(k·θ)`; sin 0 = 0 (sign 0).
    fn sin_of(f: Option<(Freq, i32)>) -> (Harmonic, i32) {
        match f {
            None => (Harmonic::One, 0),
            Some((k, s)) => (Harmonic::Sin(k), s),
        }
    }

    /// The frequency, if any.
    pub fn freq(&self) -> Option<&Freq> {
        match self {
            Harmonic::One => None,
            Harmonic::Cos(k) | Harmonic::Sin(k) => Some(k),
        }
    }

    /// Product to sum. Returns `(halved, [(h, sign)])`: the product equals
    /// `(½ if halved) · Σ sign·h`.
    ///   cos a cos b = ½[cos(a−b) + cos(a+b)],  sin a sin b = ½[cos(a−b) − cos(a+b)],
    ///   sin a cos b = ½[sin(a+b) + sin(a−b)],  cos a sin b = ½[sin(a+b) − sin(a−b)].
    fn mul(&self, o: &Harmonic) -> (bool, [(Harmonic, i32); 2]) {
        use Harmonic::*;
        match (self, o) {
            (One, h) | (h, One) => (false, [(h.clone(), 1), (One, 0)]),
            (Cos(a), Cos(b)) => {
                let (d, _) = Harmonic::cos_of(a.combine(b, -1));
                let (s, _) = Harmonic::cos_of(a.combine(b, 1));
                (true, [(d, 1), (s, 1)])
            }
            (Sin(a), Sin(b)) => {
                let (d, _) = Harmonic::cos_of(a.combine(b, -1));
                let (s, _) = Harmonic::cos_of(a.combine(b, 1));
                (true, [(d, 1), (s, -1)])
            }
            (Sin(a), Cos(b)) => {
                let (s, ss) = Harmonic::sin_of(a.combine(b, 1));
                let (d, sd) = Harmonic::sin_of(a.combine(b, -1));
                (true, [(s, ss), (d, sd)])
            }
            (Cos(a), Sin(b)) => {
                let (s, ss) = Harmonic::sin_of(a.combine(b, 1));
                let (d, sd) = Harmonic::sin_of(a.combine(b, -1));
                (true, [(s, ss), (d, -sd)])
            }
        }
    }
}

/// A term's key: monomial × harmonic.
pub type Key = (Monomial, Harmonic);

/// An expression in canonical form: `Σ coefficient × monomial × harmonic`.
#[derive(Clone, PartialEq, Eq, Hash, Debug, Default)]
pub struct Expr {
    pub(crate) terms: BTreeMap<Key, Number>,
}

impl Expr {
    /// 0.
    pub fn zero() -> Self {
        Expr::default()
    }

    /// 1.
    pub fn one() -> Self {
        Expr::constant(Number::one())
    }

    /// The integer `n`.
    pub fn int(n: i64) -> Self {
        Expr::constant(Number::int(n))
    }

    /// The rational `n/d`.
    pub fn ratio(n: i64, d: i64) -> Self {
        Expr::constant(Number::ratio(n, d))
    }

    /// A constant.
    pub fn constant(c: Number) -> Self {
        Expr::term(c, Monomial::one(), Harmonic::One)
    }

    /// The variable `v`.
    pub fn var(v: Var) -> Self {
        Expr::term(Number::one(), Monomial::var(v), Harmonic::One)
    }

    /// The parameter `name`.
    pub fn param(name: &str) -> Self {
        Expr::var(Var::param(name))
    }

    /// q_i.
    pub fn q(i: u16) -> Self {
        Expr::var(Var::q(i))
    }
    /// q̇_i.
    pub fn qd(i: u16) -> Self {
        Expr::var(Var::qd(i))
    }
    /// q̈_i.
    pub fn qdd(i: u16) -> Self {
        Expr::var(Var::qdd(i))
    }

    /// `cos(Σ k_j q_j)` for `(j, k_j)` pairs.
    pub fn cos(pairs: &[(u16, i32)]) -> Self {
        let (h, s) = Harmonic::cos_of(Freq::new(pairs.iter().copied()));
        Expr::term(Number::int(s as i64), Monomial::one(), h)
    }

    /// `sin(Σ k_j q_j)` for `(j, k_j)` pairs.
    pub fn sin(pairs: &[(u16, i32)]) -> Self {
        let (h, s) = Harmonic::sin_of(Freq::new(pairs.iter().copied()));
        Expr::term(Number::int(s as i64), Monomial::one(), h)
    }

    /// One term `c · m · h` (zero when c = 0).
    pub fn term(c: Number, m: Monomial, h: Harmonic) -> Self {
        let mut e = Expr::zero();
        e.add_term((m, h), c);
        e
    }

    /// The terms `((monomial, harmonic), coefficient)` in storage order.
    pub fn terms(&self) -> impl Iterator<Item = (&Key, &Number)> {
        self.terms.iter()
    }

    /// Number of terms.
    pub fn len(&self) -> usize {
        self.terms.len()
    }

    /// No terms (same as [`Expr::is_zero`]).
    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }

    /// `e = 0`.
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty()
    }

    /// No variables and no harmonics.
    pub fn is_constant(&self) -> bool {
        self.terms
            .keys()
            .all(|(m, h)| m.is_one() && *h == Harmonic::One)
    }

    /// The value when constant.
    pub fn as_constant(&self) -> Option<Number> {
        match self.terms.len() {
            0 => Some(Number::zero()),
            1 if self.is_constant() => self.terms.values().next().cloned(),
            _ => None,
        }
    }

    /// Every variable that appears (joint angles inside harmonics as q_j).
    pub fn vars(&self) -> BTreeSet<Var> {
        let mut out = BTreeSet::new();
        for (m, h) in self.terms.keys() {
            out.extend(m.0.iter().map(|f| f.0));
            if let Some(k) = h.freq() {
                out.extend(k.0.iter().map(|p| Var::of_angle(p.0)));
            }
        }
        out
    }

    /// Adds `c · key` in place.
    pub(crate) fn add_term(&mut self, key: Key, c: Number) {
        if c.is_zero() {
            return;
        }
        use std::collections::btree_map::Entry;
        match self.terms.entry(key) {
            Entry::Vacant(v) => {
                v.insert(c);
            }
            Entry::Occupied(mut o) => {
                let s = o.get() + &c;
                if s.is_zero() {
                    o.remove();
                } else {
                    *o.get_mut() = s;
                }
            }
        }
    }

    /// The sum of `terms` (keys in any order, repeated keys added): a stable sort, then
    /// the values of each key added in their given order, exactly as [`Expr::add_term`]
    /// would add them one by one (the same result, floating-point rounding and zero
    /// tests included), and the map built from the sorted run in one pass.
    pub(crate) fn from_terms(terms: Vec<(Key, Number)>) -> Expr {
        if strictly_sorted(&terms) {
            // Distinct keys in order, none zero: the sum is the run itself.
            return Expr {
                terms: terms.into_iter().collect(),
            };
        }
        if let Some(order) = packed::stable_order(&terms) {
            let mut slots: Vec<Option<(Key, Number)>> = terms.into_iter().map(Some).collect();
            let sorted = order
                .into_iter()
                .map(|i| slots[i as usize].take().expect("once"));
            return Expr::from_sorted(sorted);
        }
        Expr::from_terms_by_keys(terms)
    }

    /// [`Expr::from_terms`] by a stable sort of the [`Key`]s themselves (any key).
    fn from_terms_by_keys(mut terms: Vec<(Key, Number)>) -> Expr {
        terms.sort_by(|a, b| a.0.cmp(&b.0));
        Expr::from_sorted(terms.into_iter())
    }

    /// [`Expr::from_terms`] of terms already in stable key order.
    fn from_sorted(terms: impl Iterator<Item = (Key, Number)>) -> Expr {
        Expr {
            terms: sum_runs(terms, |a, b| a == b).into_iter().collect(),
        }
    }

    /// `self += c · o`.
    pub fn add_scaled(&mut self, o: &Expr, c: &Number) {
        for (k, v) in &o.terms {
            self.add_term(k.clone(), v * c);
        }
    }

    /// `c · e`.
    pub fn scale(&self, c: &Number) -> Expr {
        if c.is_zero() {
            return Expr::zero();
        }
        // A copy of the map scaled in place: the keys stay in order.
        let mut out = self.clone();
        for v in out.terms.values_mut() {
            *v = &*v * c;
        }
        out
    }

    /// `e · m` for a monomial m.
    pub fn mul_monomial(&self, m: &Monomial) -> Expr {
        Expr {
            terms: self
                .terms
                .iter()
                .map(|((mm, h), v)| ((mm.mul(m), h.clone()), v.clone()))
                .collect(),
        }
    }

    /// `Σ_k e_k · v_k` for variables v_k: the same as adding the products one by one
    /// to 0, with one sort.
    pub fn sum_times_vars<'a>(parts: impl IntoIterator<Item = (&'a Expr, Var)>) -> Expr {
        let parts: Vec<(&Expr, Var)> = parts.into_iter().collect();
        let mut terms = Vec::with_capacity(parts.iter().map(|p| p.0.len()).sum());
        for (e, v) in parts {
            let x = Monomial::var(v);
            terms.extend(
                e.terms
                    .iter()
                    .map(|((m, h), c)| ((m.mul(&x), h.clone()), c.clone())),
            );
        }
        Expr::from_terms(terms)
    }

    /// `Σ parts`, equal to adding them one by one to 0 (each key's values added in the
    /// given order), with one sort.
    pub fn sum_of(parts: impl IntoIterator<Item = Expr>) -> Expr {
        Expr::from_terms(parts.into_iter().flat_map(|e| e.terms).collect())
    }

    /// `((a + b) − d) · c`, key by key with the very operations of the operators (the
    /// same sums and zero tests), in two merges and one map.
    pub fn sum_difference_scaled(a: &Expr, b: &Expr, d: &Expr, c: &Number) -> Expr {
        fn own(e: &Expr, negate: bool) -> Vec<(&Key, Number)> {
            let value = |v: &Number| if negate { -v } else { v.clone() };
            e.terms.iter().map(|(k, v)| (k, value(v))).collect()
        }
        let ab = merge_sums(own(a, false), own(b, false));
        let abd = merge_sums(ab, own(d, true));
        Expr {
            terms: abd.into_iter().map(|(k, v)| (k.clone(), &v * c)).collect(),
        }
    }

    /// Whether `a − b − c` is zero, as `r = a.clone(); r -= b; r -= c; r.is_zero()`
    /// decides it (each key's value `(a_k − b_k) − c_k` by the same operations and zero
    /// tests, a cancelled key started again from −c_k), in one pass over the three
    /// maps without building r: false at the first key that stays non-zero.
    pub fn difference_is_zero(a: &Expr, b: &Expr, c: &Expr) -> bool {
        let mut a = a.terms.iter().peekable();
        let (mut b, mut c) = (b.terms.iter().peekable(), c.terms.iter().peekable());
        loop {
            let firsts = [a.peek(), b.peek(), c.peek()];
            let Some(key) = firsts.into_iter().flatten().map(|t| t.0).min() else {
                return true;
            };
            let mut x: Option<Number> = a.next_if(|t| t.0 == key).map(|t| t.1.clone());
            for it in [&mut b, &mut c] {
                if let Some((_, v)) = it.next_if(|t| t.0 == key) {
                    let minus = -v;
                    x = match x {
                        Some(x) => Some(&x + &minus).filter(|s| !s.is_zero()),
                        None => Some(minus),
                    };
                }
            }
            if x.is_some() {
                return false;
            }
        }
    }

    /// Product, term by term, with product-to-sum on the harmonics (over inline keys,
    /// [`packed`], when they fit).
    pub fn mul_expr(&self, o: &Expr) -> Expr {
        if let Some(c) = o.as_single_constant() {
            return self.times_constant(c, false);
        }
        if let Some(c) = self.as_single_constant() {
            return o.times_constant(c, true);
        }
        packed::mul(self, o).unwrap_or_else(|| self.mul_general(o))
    }

    /// The coefficient when `self` is one constant term `c` (c ≠ 0).
    fn as_single_constant(&self) -> Option<&Number> {
        let mut it = self.terms.iter();
        match (it.next(), it.next()) {
            (Some(((m, Harmonic::One), c)), None) if m.is_one() => Some(c),
            _ => None,
        }
    }

    /// `self · c` (`c · self` when `left`) for a constant c: what [`Expr::mul_general`]
    /// computes (each key kept, its value `v · c` or `c · v`, a product that rounds to
    /// zero dropped), without sorting the keys again.
    fn times_constant(&self, c: &Number, left: bool) -> Expr {
        if c.is_one() {
            return self.clone();
        }
        let mut out = self.clone();
        let mut zeros = false;
        for v in out.terms.values_mut() {
            *v = if left { c * &*v } else { &*v * c };
            zeros |= v.is_zero();
        }
        if zeros {
            out.terms.retain(|_, v| !v.is_zero());
        }
        out
    }

    /// [`Expr::mul_expr`] over [`Key`]s (any key).
    fn mul_general(&self, o: &Expr) -> Expr {
        let mut out = Vec::with_capacity(2 * self.len() * o.len());
        for a in &self.terms {
            for b in &o.terms {
                push_term_product(&mut out, a, b, false);
            }
        }
        Expr::from_terms_by_keys(out)
    }

    /// The same expression with floating-point coefficients ([`Number::to_float`]).
    pub fn to_float(&self) -> Expr {
        Expr {
            terms: self
                .terms
                .iter()
                .map(|(k, c)| (k.clone(), c.to_float()))
                .collect(),
        }
    }

    /// Whether some coefficient is a floating-point value.
    pub fn has_float(&self) -> bool {
        self.terms.values().any(Number::is_float)
    }

    /// The size of the largest coefficient in bits.
    pub fn max_bits(&self) -> u64 {
        self.terms.values().map(Number::bits).max().unwrap_or(0)
    }

    /// The cost of a linear pass over this expression in budget units: its terms,
    /// weighted by the size of its largest coefficient (one unit per 64 bits).
    pub fn weight(&self) -> u64 {
        self.len() as u64 * (1 + self.max_bits() / 64)
    }

    /// The cost of `self · o` in budget units: the term products, each weighted by
    /// (1 + (b₁ + b₂)/64)² for coefficients of b₁ and b₂ bits (an exact product of long
    /// rationals costs about the square of their length, with its gcd).
    pub fn product_cost(&self, o: &Expr) -> u64 {
        let f = 1 + (self.max_bits() + o.max_bits()) / 64;
        (self.len() as u64)
            .saturating_mul(o.len() as u64)
            .saturating_mul(f * f)
    }

    /// `self · o`, spending [`Expr::product_cost`] from `budget` first.
    pub fn mul_within(&self, o: &Expr, budget: &Budget) -> Result<Expr, SymbolicError> {
        budget.spend(self.product_cost(o))?;
        Ok(self.mul_expr(o))
    }

    /// `e²`, spending about half the cost of `e · e` from `budget` first.
    pub fn square_within(&self, budget: &Budget) -> Result<Expr, SymbolicError> {
        budget.spend(self.product_cost(self) / 2 + self.len() as u64)?;
        Ok(self.square())
    }

    /// `e²` = Σ t_i² + 2 Σ_{i<j} t_i t_j: the same canonical result as `e · e` (the
    /// product of two terms does not depend on their order) with half the products.
    pub fn square(&self) -> Expr {
        packed::square(self).unwrap_or_else(|| self.square_general())
    }

    /// [`Expr::square`] over [`Key`]s (any key).
    fn square_general(&self) -> Expr {
        let terms: Vec<_> = self.terms.iter().collect();
        let mut out = Vec::with_capacity(self.len() * (self.len() + 1));
        for (i, &a) in terms.iter().enumerate() {
            push_term_product(&mut out, a, a, false);
            for &b in &terms[i + 1..] {
                push_term_product(&mut out, a, b, true);
            }
        }
        Expr::from_terms_by_keys(out)
    }

    /// `e^n`, by repeated squaring.
    pub fn powi(&self, mut n: u32) -> Expr {
        let mut base = self.clone();
        let mut out = Expr::one();
        while n > 0 {
            if n & 1 == 1 {
                out = out.mul_expr(&base);
            }
            n >>= 1;
            if n > 0 {
                base = base.mul_expr(&base);
            }
        }
        out
    }

    /// ∂e/∂v. For an angle v = θ_j (a joint q_j or an angle symbol) also through the
    /// harmonics: ∂cos(k·θ)/∂θ_j = −k_j sin(k·θ), ∂sin(k·θ)/∂θ_j = k_j cos(k·θ).
    pub fn diff(&self, v: Var) -> Expr {
        let mut out = Vec::new();
        let joint = v.angle_index();
        for ((m, h), c) in &self.terms {
            if let Some((e, dm)) = m.diff(v) {
                out.push(((dm, h.clone()), c.scale(&rat(e as i64, 1))));
            }
            if let (Some(j), Some(k)) = (joint, h.freq()) {
                let kj = k.coeff(j) as i64;
                if kj != 0 {
                    let (dh, s) = match h {
                        Harmonic::Cos(k) => (Harmonic::Sin(k.clone()), -kj),
                        Harmonic::Sin(k) => (Harmonic::Cos(k.clone()), kj),
                        Harmonic::One => unreachable!(),
                    };
                    out.push(((m.clone(), dh), c.scale(&rat(s, 1))));
                }
            }
        }
        Expr::from_terms(out)
    }

    /// Time derivative along a joint trajectory:
    /// de/dt = Σ_j (∂e/∂q_j) q̇_j + (∂e/∂q̇_j) q̈_j; parameters (angle symbols too) and
    /// free variables are constant.
    ///
    /// # Panics
    /// When `e` contains a joint acceleration (its derivative, the jerk, is not a
    /// variable of this ring).
    pub fn dt(&self) -> Expr {
        let jerk = self
            .terms
            .keys()
            .flat_map(|(m, _)| m.0.iter().map(|f| f.0))
            .filter(|v| v.is_joint() && v.joint_q().is_none() && v.joint_qd().is_none())
            .min();
        if let Some(v) = jerk {
            panic!("d/dt of an expression with {} (jerk)", v.name());
        }
        let times = |c: &Number, k: i64| match k {
            1 => c.clone(),
            -1 => -c,
            _ => c.scale(&rat(k, 1)),
        };
        // Term by term: ∂/∂q_j (powers and harmonics) · q̇_j and ∂/∂q̇_j · q̈_j.
        // The terms in the order add_term would take them, summed by from_terms.
        let mut out = Vec::with_capacity(2 * self.len());
        for ((m, h), c) in &self.terms {
            for &(v, _) in &m.0 {
                let w = match (v.joint_q(), v.joint_qd()) {
                    (Some(j), _) => Var::qd(j),
                    (_, Some(j)) => Var::qdd(j),
                    _ => continue,
                };
                let (e, dm) = m.diff(v).expect("v is a factor of m");
                out.push(((dm.mul(&Monomial::var(w)), h.clone()), times(c, e as i64)));
            }
            if let Some(k) = h.freq() {
                for &(j, kj) in k.pairs().iter().filter(|p| !is_symbol_angle(p.0)) {
                    let (dh, s) = match h {
                        Harmonic::Cos(k) => (Harmonic::Sin(k.clone()), -(kj as i64)),
                        Harmonic::Sin(k) => (Harmonic::Cos(k.clone()), kj as i64),
                        Harmonic::One => unreachable!(),
                    };
                    out.push(((m.mul(&Monomial::var(Var::qd(j))), dh), times(c, s)));
                }
            }
        }
        Expr::from_terms(out)
    }

    /// Collects coefficients: `e = Σ_i outer_i · inner_i`, where `inner_i` are
    /// polynomials in the variables with `is_inner` (coefficients included) and
    /// `outer_i` distinct unit-coefficient products of the other variables and a
    /// harmonic. Example: with dynamic parameters inner, `M q̈ = Σ outer_i(q, q̈) ·
    /// inner_i(params)`. Sorted by outer key.
    pub fn split(&self, is_inner: impl Fn(Var) -> bool) -> Vec<(Expr, Expr)> {
        self.split_keys(is_inner)
            .into_iter()
            .map(|((m, h), inner)| (Expr::term(Number::one(), m, h), inner))
            .collect()
    }

    /// [`Expr::split`] with the outer parts as keys (no one-term expression built per
    /// group): the same groups, sorted by outer key, and the same inner polynomials.
    pub fn split_keys(&self, is_inner: impl Fn(Var) -> bool) -> Vec<(Key, Expr)> {
        // Each term gives one (outer, inner) pair, a different one per term (m is the
        // product of its two parts): the groups add nothing, one sort builds them.
        let mut parts: Vec<(Key, Monomial, &Number)> = self
            .terms
            .iter()
            .map(|((m, h), c)| {
                let (inner, outer) = m.partition(&is_inner);
                ((outer, h.clone()), inner, c)
            })
            .collect();
        parts.sort_by(|a, b| a.0.cmp(&b.0));
        let mut out: Vec<(Key, Expr)> = Vec::new();
        let mut parts = parts.into_iter().peekable();
        while let Some((key, inner, c)) = parts.next() {
            let mut terms = vec![((inner, Harmonic::One), c.clone())];
            while let Some((_, inner, c)) = parts.next_if(|p| p.0 == key) {
                terms.push(((inner, Harmonic::One), c.clone()));
            }
            let inner = Expr {
                terms: terms.into_iter().collect(),
            };
            out.push((key, inner));
        }
        out
    }

    /// Content: the greatest common monomial factor of all terms (1 for 0).
    pub fn monomial_content(&self) -> Monomial {
        let mut it = self.terms.keys();
        let Some((first, _)) = it.next() else {
            return Monomial::one();
        };
        let mut g = first.clone();
        for (m, _) in it {
            if g.is_one() {
                break;
            }
            g = g.gcd(m);
        }
        g
    }

    /// `e / m` when the monomial m divides every term.
    pub fn div_monomial(&self, m: &Monomial) -> Option<Expr> {
        let mut terms = BTreeMap::new();
        for ((mm, h), c) in &self.terms {
            terms.insert((mm.div(m)?, h.clone()), c.clone());
        }
        Some(Expr { terms })
    }

    /// `true` when no term has a harmonic.
    pub fn is_polynomial(&self) -> bool {
        self.terms.keys().all(|(_, h)| *h == Harmonic::One)
    }

    /// `q · e` for a rational q.
    pub fn scale_rational(&self, q: &BigRational) -> Expr {
        if q.is_one() {
            return self.clone();
        }
        self.scale(&Number::rational(q.clone()))
    }
}

/// Whether the keys of `terms` strictly increase and no value is zero (checked up to
/// the first key out of order, so an unsorted run costs a few comparisons).
fn strictly_sorted(terms: &[(Key, Number)]) -> bool {
    terms.windows(2).all(|w| w[0].0 < w[1].0) && terms.iter().all(|t| !t.1.is_zero())
}

/// The sum of terms in stable key order (`same` tells equal keys): each key's values
/// added in their order, zero values skipped, a key whose sum cancelled started again
/// from its next value and dropped when it ends at zero (as [`Expr::add_term`] adds
/// them one by one).
fn sum_runs<K>(
    terms: impl Iterator<Item = (K, Number)>,
    same: impl Fn(&K, &K) -> bool,
) -> Vec<(K, Number)> {
    let mut run: Vec<(K, Number)> = Vec::with_capacity(terms.size_hint().0);
    for (k, c) in terms {
        if c.is_zero() {
            continue;
        }
        match run.last_mut() {
            Some(last) if same(&last.0, &k) && last.1.is_zero() => last.1 = c,
            Some(last) if same(&last.0, &k) => last.1 = &last.1 + &c,
            _ => {
                if run.last().is_some_and(|l| l.1.is_zero()) {
                    run.pop();
                }
                run.push((k, c));
            }
        }
    }
    if run.last().is_some_and(|l| l.1.is_zero()) {
        run.pop();
    }
    run
}

/// The key-by-key sum of two sorted runs of terms (`x_k + y_k`, dropped when zero), as
/// [`Expr::add_expr`] adds one map to another.
fn merge_sums<'a>(x: Vec<(&'a Key, Number)>, y: Vec<(&'a Key, Number)>) -> Vec<(&'a Key, Number)> {
    let mut out = Vec::with_capacity(x.len() + y.len());
    let (mut x, mut y) = (x.into_iter().peekable(), y.into_iter().peekable());
    loop {
        let order = match (x.peek(), y.peek()) {
            (None, None) => break,
            (Some(_), None) => std::cmp::Ordering::Less,
            (None, Some(_)) => std::cmp::Ordering::Greater,
            (Some(a), Some(b)) => a.0.cmp(b.0),
        };
        match order {
            std::cmp::Ordering::Less => out.extend(x.next()),
            std::cmp::Ordering::Greater => out.extend(y.next()),
            std::cmp::Ordering::Equal => {
                let (k, a) = x.next().expect("peeked");
                let (_, b) = y.next().expect("peeked");
                let sum = &a + &b;
                if !sum.is_zero() {
                    out.push((k, sum));
                }
            }
        }
    }
    out
}

/// `out += (2 if doubled) · t1 · t2` for terms t1, t2 (product-to-sum on the
/// harmonics), as unsorted terms for [`Expr::from_terms`].
fn push_term_product(
    out: &mut Vec<(Key, Number)>,
    (k1, c1): (&Key, &Number),
    (k2, c2): (&Key, &Number),
    doubled: bool,
) {
    let ((m1, h1), (m2, h2)) = (k1, k2);
    let m = m1.mul(m2);
    let c = c1 * c2;
    let (halved, hs) = h1.mul(h2);
    let c = match (halved, doubled) {
        (true, false) => c.scale(&rat(1, 2)),
        (false, true) => c.scale(&rat(2, 1)),
        _ => c,
    };
    let [(ha, sa), (hb, sb)] = hs;
    if sb != 0 {
        out.push(((m.clone(), hb), if sb > 0 { c.clone() } else { -&c }));
    }
    if sa != 0 {
        out.push(((m, ha), if sa > 0 { c } else { -c }));
    }
}

// --- std::ops for &Expr and Expr ---

impl Expr {
    /// `self += o` (`self −= o` when `negate`): term by term into the map when `o` is
    /// small, else one merge of the two sorted maps (each common key's value is
    /// `self`'s plus `o`'s, as [`Expr::add_term`] adds it).
    fn add_expr(&mut self, o: &Expr, negate: bool) {
        let value = |v: &Number| if negate { -v } else { v.clone() };
        if o.terms.len() * 16 < self.terms.len() {
            for (k, v) in &o.terms {
                self.add_term(k.clone(), value(v));
            }
            return;
        }
        let mut mine = std::mem::take(&mut self.terms).into_iter().peekable();
        let mut theirs = o.terms.iter().peekable();
        let mut out: Vec<(Key, Number)> = Vec::with_capacity(mine.len() + theirs.len());
        loop {
            let order = match (mine.peek(), theirs.peek()) {
                (None, None) => break,
                (Some(_), None) => std::cmp::Ordering::Less,
                (None, Some(_)) => std::cmp::Ordering::Greater,
                (Some(a), Some(b)) => a.0.cmp(b.0),
            };
            match order {
                std::cmp::Ordering::Less => out.extend(mine.next()),
                std::cmp::Ordering::Greater => {
                    let (k, v) = theirs.next().expect("peeked");
                    out.push((k.clone(), value(v)));
                }
                std::cmp::Ordering::Equal => {
                    let (k, a) = mine.next().expect("peeked");
                    let (_, b) = theirs.next().expect("peeked");
                    let sum = &a + &value(b);
                    if !sum.is_zero() {
                        out.push((k, sum));
                    }
                }
            }
        }
        self.terms = out.into_iter().collect();
    }
}

impl std::ops::AddAssign<&Expr> for Expr {
    fn add_assign(&mut self, o: &Expr) {
        self.add_expr(o, false);
    }
}

impl std::ops::SubAssign<&Expr> for Expr {
    fn sub_assign(&mut self, o: &Expr) {
        self.add_expr(o, true);
    }
}

impl std::ops::Add for &Expr {
    type Output = Expr;
    fn add(self, o: &Expr) -> Expr {
        let mut out = self.clone();
        out += o;
        out
    }
}

impl std::ops::Sub for &Expr {
    type Output = Expr;
    fn sub(self, o: &Expr) -> Expr {
        let mut out = self.clone();
        out -= o;
        out
    }
}

impl std::ops::Mul for &Expr {
    type Output = Expr;
    fn mul(self, o: &Expr) -> Expr {
        self.mul_expr(o)
    }
}

impl std::ops::Neg for &Expr {
    type Output = Expr;
    fn neg(self) -> Expr {
        -self.clone()
    }
}

impl std::ops::Neg for Expr {
    type Output = Expr;
    fn neg(mut self) -> Expr {
        for v in self.terms.values_mut() {
            *v = -&*v;
        }
        self
    }
}

impl std::ops::AddAssign for Expr {
    fn add_assign(&mut self, o: Expr) {
        if self.terms.len() < o.terms.len() {
            let mine = std::mem::replace(self, o);
            *self += &mine;
        } else {
            *self += &o;
        }
    }
}

impl std::ops::SubAssign for Expr {
    fn sub_assign(&mut self, o: Expr) {
        *self -= &o;
    }
}

impl std::ops::MulAssign<&Expr> for Expr {
    fn mul_assign(&mut self, o: &Expr) {
        *self = self.mul_expr(o);
    }
}

macro_rules! owned_binops {
    ($($tr:ident $f:ident),*) => {$(
        impl std::ops::$tr<Expr> for Expr {
            type Output = Expr;
            fn $f(self, o: Expr) -> Expr { std::ops::$tr::$f(&self, &o) }
        }
        impl std::ops::$tr<&Expr> for Expr {
            type Output = Expr;
            fn $f(self, o: &Expr) -> Expr { std::ops::$tr::$f(&self, o) }
        }
        impl std::ops::$tr<Expr> for &Expr {
            type Output = Expr;
            fn $f(self, o: Expr) -> Expr { std::ops::$tr::$f(self, &o) }
        }
    )*};
}
owned_binops!(Mul mul);

// Sums with an owned left operand add into it instead of cloning it.
impl std::ops::Add<Expr> for Expr {
    type Output = Expr;
    fn add(mut self, o: Expr) -> Expr {
        self += o;
        self
    }
}
impl std::ops::Add<&Expr> for Expr {
    type Output = Expr;
    fn add(mut self, o: &Expr) -> Expr {
        self += o;
        self
    }
}
impl std::ops::Add<Expr> for &Expr {
    type Output = Expr;
    fn add(self, o: Expr) -> Expr {
        o + self
    }
}
impl std::ops::Sub<Expr> for Expr {
    type Output = Expr;
    fn sub(mut self, o: Expr) -> Expr {
        self -= &o;
        self
    }
}
impl std::ops::Sub<&Expr> for Expr {
    type Output = Expr;
    fn sub(mut self, o: &Expr) -> Expr {
        self -= o;
        self
    }
}
impl std::ops::Sub<Expr> for &Expr {
    type Output = Expr;
    fn sub(self, o: Expr) -> Expr {
        -o + self
    }
}

impl std::ops::Mul<&Number> for &Expr {
    type Output = Expr;
    fn mul(self, c: &Number) -> Expr {
        self.scale(c)
    }
}

impl From<Number> for Expr {
    fn from(c: Number) -> Self {
        Expr::constant(c)
    }
}

impl From<Var> for Expr {
    fn from(v: Var) -> Self {
        Expr::var(v)
    }
}

impl From<i64> for Expr {
    fn from(n: i64) -> Self {
        Expr::int(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pythagoras_reduces_to_one() {
        let c = Expr::cos(&[(1, 1)]);
        let s = Expr::sin(&[(1, 1)]);
        assert_eq!(&(&c * &c) + &(&s * &s), Expr::one());
        let c12 = Expr::cos(&[(1, 1), (2, 1)]);
        let s12 = Expr::sin(&[(1, 1), (2, 1)]);
        assert_eq!(&c12.powi(2) + &s12.powi(2), Expr::one());
    }

    #[test]
    fn harmonics_are_normalised() {
        assert_eq!(Expr::sin(&[(1, -1)]), -Expr::sin(&[(1, 1)]));
        assert_eq!(Expr::cos(&[(2, -1), (1, 1)]), Expr::cos(&[(1, -1), (2, 1)]));
        assert_eq!(Expr::sin(&[(1, 0)]), Expr::zero());
        assert_eq!(Expr::cos(&[]), Expr::one());
        // 2 sin q cos q = sin 2q
        let s = Expr::sin(&[(1, 1)]);
        let c = Expr::cos(&[(1, 1)]);
        assert_eq!(&(&s * &c) * &Expr::int(2), Expr::sin(&[(1, 2)]));
    }

    #[test]
    fn derivatives_through_polynomials_and_harmonics() {
        let q1 = Expr::q(1);
        let e = &(&q1 * &q1) * &Expr::cos(&[(1, 2), (2, 1)]);
        let d = e.diff(Var::q(1));
        let want = &(&Expr::int(2) * &q1) * &Expr::cos(&[(1, 2), (2, 1)])
            - &(&Expr::int(2) * &(&q1 * &q1)) * &Expr::sin(&[(1, 2), (2, 1)]);
        assert_eq!(d, want);
        // d/dt cos q1 = −sin q1 q̇1 ; d/dt q̇1² = 2 q̇1 q̈1
        assert_eq!(
            Expr::cos(&[(1, 1)]).dt(),
            -(&Expr::sin(&[(1, 1)]) * &Expr::qd(1))
        );
        assert_eq!(
            Expr::qd(1).powi(2).dt(),
            &(&Expr::int(2) * &Expr::qd(1)) * &Expr::qdd(1)
        );
    }

    #[test]
    fn square_and_dt_agree_with_their_definitions() {
        let (a, m) = (Expr::param("a"), Expr::param("m"));
        let e = &(&(&a * &Expr::cos(&[(1, 1), (2, 1)])) * &Expr::qd(1))
            + &(&(&m * &Expr::q(3).powi(2)) * &Expr::sin(&[(2, 1), (3, -2)]))
            + &(&Expr::qd(2) * &Expr::ratio(3, 2))
            + &Expr::sin(&[(1, 1)]);
        assert_eq!(e.square(), &e * &e);
        let by_vars = e.vars().into_iter().fold(Expr::zero(), |acc, v| {
            let w = match (v.joint_q(), v.joint_qd()) {
                (Some(j), _) => Var::qd(j),
                (_, Some(j)) => Var::qdd(j),
                _ => return acc,
            };
            &acc + &(&e.diff(v) * &Expr::var(w))
        });
        assert_eq!(e.dt(), by_vars);
    }

    /// A random expression: terms with up to 3 of q̇1..q̇3, a, b as factors and a
    /// harmonic over up to 4 angles, coefficients small rationals or floats.
    fn random_expr(seed: &mut u64, terms: usize, float: bool) -> Expr {
        let mut next = |n: u64| {
            *seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (*seed >> 33) % n
        };
        let vars = [
            Var::qd(1),
            Var::qd(2),
            Var::qd(3),
            Var::param("a"),
            Var::param("b"),
        ];
        let mut e = Expr::zero();
        for _ in 0..terms {
            let m = Monomial::from_factors((0..next(4)).map(|_| (vars[next(5) as usize], 1)));
            let pairs: Vec<(u16, i32)> = (1..=4)
                .map(|j| (j, next(5) as i32 - 2))
                .filter(|p| p.1 != 0)
                .collect();
            let h = match (Freq::new(pairs), next(3)) {
                (None, _) | (_, 0) => Harmonic::One,
                (Some((k, _)), 1) => Harmonic::Cos(k),
                (Some((k, _)), _) => Harmonic::Sin(k),
            };
            let c = if float {
                Number::float((next(2001) as f64 - 1000.0) / 7.0)
            } else {
                Number::ratio(next(21) as i64 - 10, 1 + next(5) as i64)
            };
            e.add_term((m, h), c);
        }
        e
    }

    /// The products over inline keys equal the general ones exactly (floating-point
    /// coefficients bit for bit), on random expressions with cancelling terms.
    #[test]
    fn packed_products_equal_the_general_ones() {
        let mut seed = 7;
        let mut packed_rounds = 0;
        for round in 0..60 {
            let float = round % 2 == 0;
            let a = random_expr(&mut seed, 8 + round % 23, float);
            let b = random_expr(&mut seed, 8 + round % 17, round % 3 == 0);
            if let Some(packed) = packed::mul(&a, &b) {
                assert_eq!(packed, a.mul_general(&b), "round {round}");
                assert_eq!(
                    packed::square(&a).unwrap(),
                    a.square_general(),
                    "round {round}"
                );
                packed_rounds += 1;
            }
        }
        assert!(packed_rounds >= 50, "{packed_rounds} rounds packed");
        // Sums of unsorted terms with repeated and cancelling keys.
        for round in 0..30 {
            let a = random_expr(&mut seed, 13 + round, round % 2 == 0);
            let b = random_expr(&mut seed, 13 + round, round % 3 == 0);
            let mut terms: Vec<(Key, Number)> = Vec::new();
            for (x, y) in a.terms().zip(b.terms()).chain(b.terms().zip(a.terms())) {
                terms.push((x.0.clone(), x.1.clone()));
                terms.push((y.0.clone(), -y.1));
            }
            assert_eq!(
                Expr::from_terms(terms.clone()),
                Expr::from_terms_by_keys(terms),
                "round {round}"
            );
        }
        // A key past the inline arrays takes the general path.
        let long = Expr::cos(&(1..=9).map(|j| (j, 1)).collect::<Vec<_>>());
        assert!(packed::mul(&long, &long).is_none());
        assert_eq!(long.square(), long.mul_general(&long));
    }

    /// A product with one constant term keeps the keys and multiplies the values in
    /// the order of the general product (floats bit for bit, a product that underflows
    /// dropped), on either side.
    #[test]
    fn products_by_a_constant_equal_the_general_ones() {
        let mut seed = 11;
        let constants = [
            Number::one(),
            -Number::one(),
            Number::ratio(3, 7),
            Number::float(0.3),
            Number::float(-1.5e-200),
        ];
        for round in 0..20 {
            let a = random_expr(&mut seed, 5 + round * 3, round % 2 == 0);
            for c in &constants {
                let k = Expr::constant(c.clone());
                assert_eq!(a.mul_expr(&k), a.mul_general(&k), "round {round}, {c:?}");
                assert_eq!(k.mul_expr(&a), k.mul_general(&a), "round {round}, {c:?}");
            }
            let tiny = random_expr(&mut seed, 1, true).scale(&Number::float(1e-200));
            if tiny.as_single_constant().is_some() {
                assert_eq!(a.mul_expr(&tiny), a.mul_general(&tiny), "round {round}");
            }
        }
    }

    /// The one-pass test of `a − b − c = 0` decides as the subtractions do, on random
    /// expressions (exact and floating) and on differences that do cancel.
    #[test]
    fn the_difference_test_agrees_with_the_subtractions() {
        let mut seed = 23;
        let (mut zero, mut other) = (0, 0);
        for round in 0..80 {
            let float = round % 2 == 0;
            let b = random_expr(&mut seed, 3 + round % 11, float);
            let c = random_expr(&mut seed, 2 + round % 7, round % 3 == 0);
            let a = match round % 4 {
                0 => random_expr(&mut seed, 5, float),
                1 => &c + &b,
                2 => &(&b + &c) + &random_expr(&mut seed, 1, float),
                _ => &b + &c,
            };
            let mut r = a.clone();
            r -= &b;
            r -= &c;
            assert_eq!(
                Expr::difference_is_zero(&a, &b, &c),
                r.is_zero(),
                "round {round}"
            );
            if r.is_zero() {
                zero += 1;
            } else {
                other += 1;
            }
        }
        assert!(zero >= 20 && other >= 20, "{zero} zero, {other} not");
    }

    #[test]
    fn split_collects_parameter_polynomials() {
        let (m3, m4, a1) = (Expr::param("m3"), Expr::param("m4"), Expr::param("a1"));
        let q3 = Expr::q(3);
        let c2 = Expr::cos(&[(2, 1)]);
        let e = &(&(&m3 + &m4) * &q3.powi(2)) + &(&(&a1 * &m3) * &c2);
        let parts = e.split(|v| matches!(v.kind(), VarKind::Param(_)));
        assert_eq!(parts.len(), 2);
        let total = parts
            .iter()
            .fold(Expr::zero(), |acc, (o, i)| &acc + &(o * i));
        assert_eq!(total, e);
        assert!(parts
            .iter()
            .any(|(o, i)| *o == q3.powi(2) && *i == &m3 + &m4));
    }
}

#[cfg(test)]
#[path = "angle_tests.rs"]
mod angle_tests;
