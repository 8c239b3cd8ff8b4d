//! The exact coefficient field: rationals extended by square roots of square-free
//! integers, Q(√2, √3, √5, ...), and exact constant angles `p/q·π + r`.
//!
//! Owns [`Number`] (one canonical form per value: `Σ c_r √r` over distinct square-free
//! radicands r with non-zero rational c_r; (√2)² = 2, √2·√3 = √6), [`Angle`] and the
//! exact cosine table of multiples of π/12.
//!
//! A [`Number`] may also be a floating-point value ([`Number::float`]), for models whose
//! data are decimals or generic angles and whose exact fractions grow too long: any
//! operation with a float gives a float, and a sum whose magnitude is at most
//! [`FLOAT_ZERO`] times its largest operand is zero (the stated zero test).

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};
use std::collections::BTreeMap;
use std::fmt;

use super::SymbolicError;

/// An exact real number `Σ c_r √r`: rational coefficients c_r, square-free radicands r.
///
/// Plain rationals (the common case) are stored without the radical list.
#[derive(Clone, PartialEq, Eq, Hash, Debug)]
pub struct Number(Repr);

#[derive(Clone, PartialEq, Eq, Hash, Debug)]
enum Repr {
    /// A rational value.
    Rat(BigRational),
    /// At least one radicand ≠ 1; sorted by radicand, no zero coefficient.
    Surd(Vec<(u64, BigRational)>),
    /// A finite non-zero floating-point value.
    Float(Bits),
}

/// An f64 compared and hashed by its bits (finite and non-zero by construction).
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
struct Bits(u64);

impl Bits {
    fn get(self) -> f64 {
        f64::from_bits(self.0)
    }
}

/// The zero test of floating-point sums: `a + b` is zero when
/// `|a + b| ≤ FLOAT_ZERO · max(|a|, |b|)` (cancellation to within rounding).
pub const FLOAT_ZERO: f64 = 1e-12;

/// `a + b` in floating point with the zero test of [`FLOAT_ZERO`].
fn float_sum(a: f64, b: f64) -> Number {
    let s = a + b;
    if s.abs() <= FLOAT_ZERO * a.abs().max(b.abs()) {
        Number::zero()
    } else {
        Number::float(s)
    }
}

/// Builds a rational `n/d` (d ≠ 0).
pub fn rat(n: i64, d: i64) -> BigRational {
    assert!(d != 0, "denominator == 0");
    let (n, d) = if d < 0 {
        (-(n as i128), -(d as i128))
    } else {
        (n as i128, d as i128)
    };
    reduced(n, d)
}

impl Number {
    /// 0.
    pub fn zero() -> Self {
        Number(Repr::Rat(BigRational::zero()))
    }

    /// 1.
    pub fn one() -> Self {
        Number(Repr::Rat(BigRational::one()))
    }

    /// The integer `n`.
    pub fn int(n: i64) -> Self {
        Number(Repr::Rat(BigRational::from_integer(n.into())))
    }

    /// The rational `n/d` (d ≠ 0).
    pub fn ratio(n: i64, d: i64) -> Self {
        Number(Repr::Rat(rat(n, d)))
    }

    /// The rational `q`.
    pub fn rational(q: BigRational) -> Self {
        Number(Repr::Rat(q))
    }

    /// The floating-point value `x` (0 for 0; a non-finite x gives 0 too, never NaN in
    /// a model: callers check finiteness where data enter).
    pub fn float(x: f64) -> Self {
        if x == 0.0 || !x.is_finite() {
            Number::zero()
        } else {
            Number(Repr::Float(Bits(x.to_bits())))
        }
    }

    /// The same value in floating point (floats unchanged).
    pub fn to_float(&self) -> Self {
        match &self.0 {
            Repr::Float(_) => self.clone(),
            _ => Number::float(self.to_f64()),
        }
    }

    /// `true` for a floating-point value.
    pub fn is_float(&self) -> bool {
        matches!(self.0, Repr::Float(_))
    }

    /// The exact binary value of a finite f64 (`0.1_f64` is 3602879701896397/2^55).
    pub fn from_f64(x: f64) -> Result<Self, SymbolicError> {
        BigRational::from_float(x)
            .map(Number::rational)
            .ok_or_else(|| SymbolicError::new(format!("{x} is not a finite number")))
    }

    /// `√q` of a non-negative rational, exactly: √(n/d) = s√r / d with n·d = s²·r,
    /// r square-free (e.g. √(8/9) = 2√2/3).
    pub fn sqrt_rational(q: &BigRational) -> Result<Self, SymbolicError> {
        if q.is_negative() {
            return Err(SymbolicError::new(format!(
                "sqrt of the negative number {q} is not real"
            )));
        }
        if q.is_zero() {
            return Ok(Number::zero());
        }
        let nd = q.numer() * q.denom();
        let (s, r) = square_free_split(&nd).ok_or_else(|| {
            SymbolicError::new(format!(
                "sqrt({q}): the number is too large to factor into an exact radical"
            ))
        })?;
        let c = BigRational::new(s, q.denom().clone());
        Ok(Number::from_parts(vec![(r, c)]))
    }

    fn from_parts(mut parts: Vec<(u64, BigRational)>) -> Self {
        parts.retain(|(_, c)| !c.is_zero());
        match parts.len() {
            0 => Number::zero(),
            1 if parts[0].0 == 1 => Number(Repr::Rat(parts.pop().unwrap().1)),
            _ => Number(Repr::Surd(parts)),
        }
    }

    fn from_map(map: BTreeMap<u64, BigRational>) -> Self {
        Number::from_parts(map.into_iter().collect())
    }

    /// The parts `(radicand, coefficient)`, sorted by radicand (rational: `[(1, q)]`).
    /// A float gives its exact binary value.
    pub fn parts(&self) -> Vec<(u64, BigRational)> {
        match &self.0 {
            Repr::Rat(q) if q.is_zero() => vec![],
            Repr::Rat(q) => vec![(1, q.clone())],
            Repr::Surd(p) => p.clone(),
            Repr::Float(x) => vec![(1, BigRational::from_float(x.get()).expect("finite"))],
        }
    }

    /// Size in bits: numerators and denominators of every part (the cost of arithmetic
    /// grows with it).
    pub fn bits(&self) -> u64 {
        match &self.0 {
            Repr::Rat(q) => q.numer().bits() + q.denom().bits(),
            Repr::Surd(p) => p
                .iter()
                .map(|(r, c)| c.numer().bits() + c.denom().bits() + (64 - r.leading_zeros()) as u64)
                .sum(),
            Repr::Float(_) => 1,
        }
    }

    /// The value as a rational, when it is one (never for a float).
    pub fn as_rational(&self) -> Option<&BigRational> {
        match &self.0 {
            Repr::Rat(q) => Some(q),
            Repr::Surd(_) | Repr::Float(_) => None,
        }
    }

    /// `x = 0`.
    pub fn is_zero(&self) -> bool {
        matches!(&self.0, Repr::Rat(q) if q.is_zero())
    }

    /// `x = 1`.
    pub fn is_one(&self) -> bool {
        matches!(&self.0, Repr::Rat(q) if q.is_one())
    }

    /// The value in floating point: `Σ c_r · √r`.
    pub fn to_f64(&self) -> f64 {
        match &self.0 {
            Repr::Rat(q) => q.to_f64().unwrap_or(f64::NAN),
            Repr::Surd(p) => p
                .iter()
                .map(|(r, c)| c.to_f64().unwrap_or(f64::NAN) * (*r as f64).sqrt())
                .sum(),
            Repr::Float(x) => x.get(),
        }
    }

    /// About log2 |x| (the largest part's), finite for any non-zero x however large or
    /// small: for comparing magnitudes beyond the f64 range; −∞ for 0.
    pub fn log2_abs(&self) -> f64 {
        if let Repr::Float(x) = &self.0 {
            return x.get().abs().log2();
        }
        let log2 = |n: &BigInt| -> f64 {
            let bits = n.bits();
            let shift = bits.saturating_sub(60);
            let top = (n.abs() >> shift).to_f64().unwrap_or(1.0);
            top.log2() + shift as f64
        };
        self.parts()
            .iter()
            .map(|(r, c)| log2(c.numer()) - log2(c.denom()) + 0.5 * (*r as f64).log2())
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Sign of the leading part (radicand order); for rationals the true sign.
    pub fn leading_sign(&self) -> i32 {
        match &self.0 {
            Repr::Rat(q) if q.is_zero() => 0,
            Repr::Rat(q) => {
                if q.is_negative() {
                    -1
                } else {
                    1
                }
            }
            Repr::Surd(p) => {
                if p[0].1.is_negative() {
                    -1
                } else {
                    1
                }
            }
            Repr::Float(x) => {
                if x.get() < 0.0 {
                    -1
                } else {
                    1
                }
            }
        }
    }

    /// `x · q` for a rational q.
    pub fn scale(&self, q: &BigRational) -> Number {
        match &self.0 {
            Repr::Rat(a) => Number(Repr::Rat(rat_mul(a, q))),
            Repr::Surd(p) => {
                Number::from_parts(p.iter().map(|(r, c)| (*r, rat_mul(c, q))).collect())
            }
            Repr::Float(x) => Number::float(x.get() * q.to_f64().unwrap_or(f64::NAN)),
        }
    }

    /// `x^n`, by repeated squaring.
    pub fn powi(&self, mut n: u32) -> Number {
        let mut base = self.clone();
        let mut out = Number::one();
        while n > 0 {
            if n & 1 == 1 {
                out = &out * &base;
            }
            n >>= 1;
            if n > 0 {
                base = &base * &base;
            }
        }
        out
    }

    /// `1/x`, by conjugates: with p the largest prime under a radical,
    /// x = a + b√p ⇒ 1/x = (a − b√p) / (a² − p b²), recursively.
    pub fn inv(&self) -> Result<Number, SymbolicError> {
        match &self.0 {
            Repr::Rat(q) if q.is_zero() => Err(SymbolicError::new("division by zero")),
            Repr::Rat(q) => Ok(Number(Repr::Rat(q.recip()))),
            Repr::Float(x) => Ok(Number::float(1.0 / x.get())),
            Repr::Surd(parts) => {
                let p = parts
                    .iter()
                    .filter_map(|(r, _)| largest_prime_factor(*r))
                    .max()
                    .expect("a surd has a radicand > 1");
                let (mut a, mut b) = (Vec::new(), Vec::new());
                for (r, c) in parts {
                    if r % p == 0 {
                        b.push((*r, c.clone()));
                    } else {
                        a.push((*r, c.clone()));
                    }
                }
                let a = Number::from_parts(a);
                let b = Number::from_parts(b);
                let conj = &a - &b;
                let norm = self * &conj; // = a² − p b², free of √p
                Ok(&conj * &norm.inv()?)
            }
        }
    }
}

/// n = s²·r with r square-free, for n > 0 (None when n is too large to factor).
fn square_free_split(n: &BigInt) -> Option<(BigInt, u64)> {
    let mut m = n.to_u128()?;
    let (mut s, mut r) = (1u128, 1u64);
    let mut p = 2u128;
    while p * p <= m && p < 1_000_000 {
        let mut e = 0;
        while m % p == 0 {
            m /= p;
            e += 1;
        }
        for _ in 0..e / 2 {
            s *= p;
        }
        if e % 2 == 1 {
            r = r.checked_mul(p as u64)?;
        }
        p += if p == 2 { 1 } else { 2 };
    }
    if m > 1 {
        let t = isqrt(m);
        if t * t == m {
            s *= t;
        } else if p * p > m {
            r = r.checked_mul(u64::try_from(m).ok()?)?; // m is prime
        } else {
            return None;
        }
    }
    Some((BigInt::from(s), r))
}

fn isqrt(m: u128) -> u128 {
    let mut t = (m as f64).sqrt() as u128;
    while t * t > m {
        t -= 1;
    }
    while (t + 1) * (t + 1) <= m {
        t += 1;
    }
    t
}

fn largest_prime_factor(mut r: u64) -> Option<u64> {
    if r < 2 {
        return None;
    }
    let mut best = 1;
    let mut p = 2;
    while p * p <= r {
        while r.is_multiple_of(p) {
            best = p;
            r /= p;
        }
        p += 1;
    }
    Some(if r > 1 { r } else { best })
}

// --- rational arithmetic with a machine-integer fast path ---
//
// Coefficients of robot models are almost always small (integers, halves): when both
// operands fit in i64 the result is computed in i128 and built already reduced, which
// skips the big-integer gcd and division of `BigRational`'s operators. The result is
// the same canonical `BigRational` (reduced, positive denominator, 0 = 0/1).

fn small(q: &BigRational) -> Option<(i64, i64)> {
    Some((q.numer().to_i64()?, q.denom().to_i64()?))
}

fn gcd_u128(mut a: u128, mut b: u128) -> u128 {
    if a == 0 {
        return b;
    }
    if b == 0 {
        return a;
    }
    let shift = (a | b).trailing_zeros();
    a >>= a.trailing_zeros();
    loop {
        b >>= b.trailing_zeros();
        if a > b {
            std::mem::swap(&mut a, &mut b);
        }
        b -= a;
        if b == 0 {
            return a << shift;
        }
    }
}

/// n/d (d > 0), reduced.
fn reduced(n: i128, d: i128) -> BigRational {
    if n == 0 {
        return BigRational::zero();
    }
    let g = gcd_u128(n.unsigned_abs(), d as u128) as i128;
    BigRational::new_raw(BigInt::from(n / g), BigInt::from(d / g))
}

fn rat_mul(a: &BigRational, b: &BigRational) -> BigRational {
    if b.is_one() {
        return a.clone();
    }
    if a.is_one() {
        return b.clone();
    }
    match (small(a), small(b)) {
        (Some((an, ad)), Some((bn, bd))) => {
            reduced(an as i128 * bn as i128, ad as i128 * bd as i128)
        }
        _ => a * b,
    }
}

fn rat_add(a: &BigRational, b: &BigRational) -> BigRational {
    match (small(a), small(b)) {
        (Some((an, ad)), Some((bn, bd))) if ad == bd => {
            reduced(an as i128 + bn as i128, ad as i128)
        }
        (Some((an, ad)), Some((bn, bd))) => reduced(
            an as i128 * bd as i128 + bn as i128 * ad as i128,
            ad as i128 * bd as i128,
        ),
        _ => a + b,
    }
}

impl std::ops::Add for &Number {
    type Output = Number;
    fn add(self, o: &Number) -> Number {
        match (&self.0, &o.0) {
            (Repr::Rat(a), Repr::Rat(b)) => return Number(Repr::Rat(rat_add(a, b))),
            (Repr::Float(_), _) | (_, Repr::Float(_)) => {
                return float_sum(self.to_f64(), o.to_f64())
            }
            _ => {}
        }
        let mut map: BTreeMap<u64, BigRational> = self.parts().into_iter().collect();
        for (r, c) in o.parts() {
            *map.entry(r).or_insert_with(BigRational::zero) += c;
        }
        Number::from_map(map)
    }
}

impl std::ops::Sub for &Number {
    type Output = Number;
    fn sub(self, o: &Number) -> Number {
        self + &(-o)
    }
}

impl std::ops::Neg for &Number {
    type Output = Number;
    fn neg(self) -> Number {
        match &self.0 {
            Repr::Rat(a) => Number(Repr::Rat(-a)),
            Repr::Surd(p) => Number(Repr::Surd(p.iter().map(|(r, c)| (*r, -c)).collect())),
            Repr::Float(x) => Number::float(-x.get()),
        }
    }
}

impl std::ops::Mul for &Number {
    type Output = Number;
    /// √a·√b = g √(a/g · b/g) with g = gcd(a, b).
    fn mul(self, o: &Number) -> Number {
        match (&self.0, &o.0) {
            (Repr::Rat(a), Repr::Rat(b)) => Number(Repr::Rat(rat_mul(a, b))),
            (Repr::Float(_), _) | (_, Repr::Float(_)) => Number::float(self.to_f64() * o.to_f64()),
            (Repr::Rat(a), _) => o.scale(a),
            (_, Repr::Rat(b)) => self.scale(b),
            (Repr::Surd(x), Repr::Surd(y)) => {
                let mut map = BTreeMap::new();
                for (r1, c1) in x {
                    for (r2, c2) in y {
                        let g = r1.gcd(r2);
                        let r = (r1 / g)
                            .checked_mul(r2 / g)
                            .expect("radicand overflow (product of radicands exceeds u64)");
                        let c = c1 * c2 * BigRational::from_integer(g.into());
                        *map.entry(r).or_insert_with(BigRational::zero) += c;
                    }
                }
                Number::from_map(map)
            }
        }
    }
}

macro_rules! forward_owned {
    ($($tr:ident $f:ident),*) => {$(
        impl std::ops::$tr for Number {
            type Output = Number;
            fn $f(self, o: Number) -> Number { std::ops::$tr::$f(&self, &o) }
        }
    )*};
}
forward_owned!(Add add, Sub sub, Mul mul);

impl std::ops::Neg for Number {
    type Output = Number;
    fn neg(self) -> Number {
        -&self
    }
}

impl fmt::Display for Number {
    /// Plain infix: `3/4`, `sqrt(2)/2`, `(sqrt(6)/4 + sqrt(2)/4)`, `0.4318`, `1.5e-7`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Repr::Float(x) = &self.0 {
            return f.write_str(&float_text(x.get()));
        }
        let parts = self.parts();
        if parts.is_empty() {
            return write!(f, "0");
        }
        let many = parts.len() > 1;
        if many {
            write!(f, "(")?;
        }
        for (i, (r, c)) in parts.iter().enumerate() {
            let (n, d) = (c.numer(), c.denom());
            if i > 0 {
                write!(f, "{}", if n.is_negative() { " - " } else { " + " })?;
            } else if n.is_negative() {
                write!(f, "-")?;
            }
            let n = n.abs();
            match (*r == 1, n.is_one()) {
                (true, _) => write!(f, "{n}")?,
                (false, true) => write!(f, "sqrt({r})")?,
                (false, false) => write!(f, "{n}*sqrt({r})")?,
            }
            if !d.is_one() {
                write!(f, "/{d}")?;
            }
        }
        if many {
            write!(f, ")")?;
        }
        Ok(())
    }
}

/// The shortest text that reads back as `x`: plain between 1e-4 and 1e15, else with an
/// exponent (`1.5e-7`).
pub fn float_text(x: f64) -> String {
    let a = x.abs();
    if a != 0.0 && !(1e-4..1e15).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A constant angle `pi·π + rest` \[rad\] with rational `pi` and `rest`.
#[derive(Clone, PartialEq, Eq, Debug)]
pub struct Angle {
    /// Coefficient of π.
    pub pi: BigRational,
    /// Rational remainder \[rad\].
    pub rest: BigRational,
}

impl Angle {
    /// The angle `p/q · π`.
    pub fn pi_times(p: i64, q: i64) -> Self {
        Angle {
            pi: rat(p, q),
            rest: BigRational::zero(),
        }
    }

    /// A rational angle \[rad\] (no π part).
    pub fn rational(rest: BigRational) -> Self {
        Angle {
            pi: BigRational::zero(),
            rest,
        }
    }

    /// The value in floating point.
    pub fn to_f64(&self) -> f64 {
        self.pi.to_f64().unwrap_or(f64::NAN) * std::f64::consts::PI
            + self.rest.to_f64().unwrap_or(f64::NAN)
    }

    /// The angle as a number: exact when there is no π part, otherwise the exact
    /// rational of its f64 value (π is transcendental).
    pub fn value(&self) -> Number {
        if self.pi.is_zero() {
            Number::rational(self.rest.clone())
        } else {
            Number::from_f64(self.to_f64()).unwrap_or_else(|_| Number::zero())
        }
    }

    /// `k · α`.
    pub fn times(&self, k: i64) -> Angle {
        let k = BigRational::from_integer(k.into());
        Angle {
            pi: &self.pi * &k,
            rest: &self.rest * &k,
        }
    }

    /// `α + β`.
    pub fn plus(&self, o: &Angle) -> Angle {
        Angle {
            pi: &self.pi + &o.pi,
            rest: &self.rest + &o.rest,
        }
    }

    /// The multiple of π/12 when the angle is exactly n·π/12.
    fn twelfths(&self) -> Option<i64> {
        if !self.rest.is_zero() {
            return None;
        }
        let n = &self.pi * BigRational::from_integer(12.into());
        if !n.is_integer() {
            return None;
        }
        n.to_integer().mod_floor(&BigInt::from(24)).to_i64()
    }

    /// `cos α`: exact for multiples of π/12 (cos(π/12) = (√6 + √2)/4, cos(π/4) = √2/2,
    /// ...); otherwise the cosine of the rational point on the unit circle nearest to
    /// α ([`Angle::circle_point`]), so that cos² + sin² = 1 holds exactly.
    pub fn cos(&self) -> Number {
        match self.twelfths() {
            Some(n) => cos_twelfths(n),
            None => self.circle_point().0,
        }
    }

    /// `sin α = cos(π/2 − α)`, exact under the same conditions as [`Angle::cos`].
    pub fn sin(&self) -> Number {
        match self.twelfths() {
            Some(n) => cos_twelfths(6 - n),
            None => self.circle_point().1,
        }
    }

    /// `(cos α, sin α)` of an angle that is not a multiple of π/12: the rational point
    /// `((1 − t²)/(1 + t²), 2t/(1 + t²))` of the unit circle with t the simplest
    /// rational within double precision of tan(α/2). Its angle is α to about 1e-16
    /// (the precision of the f64 value, π being transcendental), and the rotation is
    /// exactly orthogonal: products of such rotations keep cos² + sin² = 1, so the
    /// model keeps the structure (and the number of dynamic coefficients) of the exact
    /// angle. A non-finite value gives (1, 0) (the converter refuses such angles).
    pub fn circle_point(&self) -> (Number, Number) {
        let t = (self.to_f64() / 2.0).tan();
        let Some(t) = simplest_within(t, 2f64.powi(-53)) else {
            return (Number::one(), Number::zero());
        };
        let one = BigRational::one();
        let t2 = &t * &t;
        let den = &one + &t2;
        let c = (&one - &t2) / &den;
        let s = (&t + &t) / &den;
        (Number::rational(c), Number::rational(s))
    }
}

/// The rational with the smallest denominator within `rel·|x|` of the finite x (a
/// convergent of its continued fraction); None when x is not finite.
fn simplest_within(x: f64, rel: f64) -> Option<BigRational> {
    let exact = BigRational::from_float(x)?;
    if exact.is_integer() {
        return Some(exact);
    }
    let tol = BigRational::from_float(x.abs() * rel)?;
    // Convergents h/k of the continued fraction [a0; a1, a2, ...] of x.
    let (mut h0, mut h1) = (BigInt::zero(), BigInt::one());
    let (mut k0, mut k1) = (BigInt::one(), BigInt::zero());
    let mut rest = exact.clone();
    loop {
        let a = rest.floor().to_integer();
        let h = &a * &h1 + &h0;
        let k = &a * &k1 + &k0;
        let approx = BigRational::new(h.clone(), k.clone());
        let frac = &rest - BigRational::from_integer(a);
        if (&approx - &exact).abs() <= tol || frac.is_zero() {
            return Some(approx);
        }
        (h0, h1, k0, k1) = (h1, h, k1, k);
        rest = frac.recip();
    }
}

/// cos(n π/12), exactly, for any integer n.
fn cos_twelfths(n: i64) -> Number {
    let n = n.rem_euclid(24);
    let n = if n > 12 { 24 - n } else { n }; // cos(2π − x) = cos x
    if n > 6 {
        return -cos_twelfths(12 - n); // cos(π − x) = −cos x
    }
    let half = rat(1, 2);
    let quarter = rat(1, 4);
    match n {
        0 => Number::one(),
        1 => Number::from_parts(vec![(2, quarter.clone()), (6, quarter)]),
        2 => Number::from_parts(vec![(3, half)]),
        3 => Number::from_parts(vec![(2, half)]),
        4 => Number::rational(half),
        5 => Number::from_parts(vec![(2, -quarter.clone()), (6, quarter)]),
        _ => Number::zero(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sqrt(n: i64, d: i64) -> Number {
        Number::sqrt_rational(&rat(n, d)).unwrap()
    }

    #[test]
    fn radicals_are_canonical() {
        assert_eq!(&sqrt(2, 1) * &sqrt(2, 1), Number::int(2));
        assert_eq!(&sqrt(2, 1) * &sqrt(3, 1), sqrt(6, 1));
        assert_eq!(sqrt(8, 9), (&Number::ratio(2, 3) * &sqrt(2, 1)));
        assert_eq!(sqrt(1, 4), Number::ratio(1, 2));
        assert_eq!(sqrt(12, 1).to_string(), "2*sqrt(3)");
        assert!(Number::sqrt_rational(&rat(-1, 1)).is_err());
    }

    #[test]
    fn magnitudes_beyond_the_f64_range() {
        let big = Number::rational(BigRational::from_integer(BigInt::from(10).pow(400)));
        assert!((big.log2_abs() - 400.0 * 10f64.log2()).abs() < 1e-9);
        assert!((big.inv().unwrap().log2_abs() + 400.0 * 10f64.log2()).abs() < 1e-9);
        assert!((Number::ratio(3, 4).log2_abs() - 0.75f64.log2()).abs() < 1e-12);
        assert_eq!(Number::zero().log2_abs(), f64::NEG_INFINITY);
    }

    #[test]
    fn inverse_by_conjugates() {
        let x = &(&Number::one() + &sqrt(2, 1)) + &sqrt(3, 1);
        let y = x.inv().unwrap();
        assert_eq!(&x * &y, Number::one());
        assert!(Number::zero().inv().is_err());
    }

    /// Other angles are rational points of the unit circle: cos² + sin² = 1 exactly,
    /// within 1e-15 of the f64 cosine and sine, with small denominators.
    #[test]
    fn other_angles_lie_exactly_on_the_unit_circle() {
        for a in [
            Angle::rational(rat(3, 10)),
            Angle::rational(rat(-17, 10)),
            Angle::pi_times(1, 5),
            Angle::rational(rat(1, 1_000_000_000)),
            Angle::rational(rat(31416, 10000)),
        ] {
            let (c, s) = a.circle_point();
            assert_eq!(&(&c * &c) + &(&s * &s), Number::one(), "{a:?}");
            let x = a.to_f64();
            assert!((c.to_f64() - x.cos()).abs() < 1e-15, "{a:?}");
            assert!((s.to_f64() - x.sin()).abs() < 1e-15, "{a:?}");
            let bits = c.as_rational().unwrap().denom().bits();
            assert!(bits <= 128, "{a:?}: {bits} bits");
        }
    }

    #[test]
    fn exact_cosines_of_twelfths() {
        let pi4 = Angle::pi_times(1, 4);
        assert_eq!(&pi4.cos() * &pi4.cos(), Number::ratio(1, 2));
        assert_eq!(Angle::pi_times(1, 3).cos(), Number::ratio(1, 2));
        assert_eq!(Angle::pi_times(1, 2).sin(), Number::one());
        assert_eq!(Angle::pi_times(1, 2).cos(), Number::zero());
        assert_eq!(Angle::pi_times(-1, 6).sin(), Number::ratio(-1, 2));
        assert_eq!(
            Angle::pi_times(1, 12).cos().to_string(),
            "(sqrt(2)/4 + sqrt(6)/4)"
        );
        for n in -30..30 {
            let a = Angle::pi_times(n, 12);
            assert!((a.cos().to_f64() - a.to_f64().cos()).abs() < 1e-15, "{n}");
            assert!((a.sin().to_f64() - a.to_f64().sin()).abs() < 1e-15, "{n}");
        }
    }
}
