//! Rational functions `num / den` of canonical expressions: 2×2 inverses, Routh tables
//! with symbolic gains, `q3 = m3 dc3 / (m3 + m4)`.
//!
//! Owns [`RatFun`] and its cheap normalisation: common monomial factors cancel, the
//! denominator's leading term (in display order) gets coefficient 1, and when one side
//! divides the other exactly the quotient replaces it (multivariate division of
//! polynomials, per harmonic of the numerator, by a harmonic-free side; by a side with
//! harmonics, a quotient without harmonics: `(k d)/d = k`, `x/x = 1`); sums over a
//! denominator that divides the other use it as the common denominator. No general
//! polynomial gcd: `(x² − 1)/(x − 1)` becomes `x + 1`, but `(x y − x)/(y² − 1)` keeps
//! its common factor `y − 1`.

use std::cmp::Ordering;
use std::collections::BTreeMap;

use super::expr::{Expr, Harmonic, Monomial, Var};
use super::number::Number;
use super::SymbolicError;

/// `num / den` with `den ≠ 0`.
#[derive(Clone, PartialEq, Eq, Debug)]
pub struct RatFun {
    pub num: Expr,
    pub den: Expr,
}

impl From<Expr> for RatFun {
    fn from(num: Expr) -> Self {
        RatFun {
            num,
            den: Expr::one(),
        }
    }
}

impl RatFun {
    /// `num / den`, normalised; an error when `den = 0`.
    pub fn new(num: Expr, den: Expr) -> Result<Self, SymbolicError> {
        if den.is_zero() {
            return Err(SymbolicError::new(
                "rational function with zero denominator",
            ));
        }
        Ok(normalise(num, den))
    }

    /// Equality as functions: a/b = c/d ⇔ a d = c b (the normal form is not unique
    /// without a polynomial gcd, so structural `==` may miss equal values).
    pub fn equals(&self, o: &RatFun) -> bool {
        &self.num * &o.den == &o.num * &self.den
    }

    /// `r = 0`.
    pub fn is_zero(&self) -> bool {
        self.num.is_zero()
    }

    /// The expression, when the denominator is 1.
    pub fn as_expr(&self) -> Option<&Expr> {
        (self.den == Expr::one()).then_some(&self.num)
    }

    /// `1 / r`.
    pub fn inv(&self) -> Result<RatFun, SymbolicError> {
        RatFun::new(self.den.clone(), self.num.clone())
    }

    /// `a / b`.
    pub fn div(&self, o: &RatFun) -> Result<RatFun, SymbolicError> {
        Ok(self * &o.inv()?)
    }

    /// `r^n` for any integer n (n < 0 needs r ≠ 0).
    pub fn powi(&self, n: i64) -> Result<RatFun, SymbolicError> {
        let p = n.unsigned_abs() as u32;
        let r = RatFun {
            num: self.num.powi(p),
            den: self.den.powi(p),
        };
        if n < 0 {
            r.inv()
        } else {
            Ok(normalise(r.num, r.den))
        }
    }

    /// ∂r/∂v = (∂n/∂v · d − n · ∂d/∂v) / d².
    pub fn diff(&self, v: Var) -> RatFun {
        let dd = self.den.diff(v);
        if dd.is_zero() {
            return normalise(self.num.diff(v), self.den.clone());
        }
        let num = &self.num.diff(v) * &self.den - &self.num * &dd;
        normalise(num, &self.den * &self.den)
    }

    /// `c · r`.
    pub fn scale(&self, c: &Number) -> RatFun {
        normalise(self.num.scale(c), self.den.clone())
    }
}

impl std::ops::Add for &RatFun {
    type Output = RatFun;
    /// a/b + c/d = (a d + c b) / (b d); when d | b: (a + c (b/d)) / b.
    fn add(self, o: &RatFun) -> RatFun {
        if self.den == o.den {
            return normalise(&self.num + &o.num, self.den.clone());
        }
        if let Some(q) = exact_div(&self.den, &o.den) {
            return normalise(&self.num + &(&o.num * &q), self.den.clone());
        }
        if let Some(q) = exact_div(&o.den, &self.den) {
            return normalise(&(&self.num * &q) + &o.num, o.den.clone());
        }
        normalise(
            &(&self.num * &o.den) + &(&o.num * &self.den),
            &self.den * &o.den,
        )
    }
}

impl RatFun {
    /// `self + o`, reusing `self`'s numerator when the denominators are equal (a sum
    /// accumulated term by term): the same merge of the terms as `&self + o`, so the
    /// same rational function.
    pub fn add_into(self, o: &RatFun) -> RatFun {
        if self.den == o.den {
            let RatFun { mut num, den } = self;
            num += &o.num;
            return normalise(num, den);
        }
        &self + o
    }
}

impl std::ops::Sub for &RatFun {
    type Output = RatFun;
    fn sub(self, o: &RatFun) -> RatFun {
        self + &(-o)
    }
}

impl std::ops::Mul for &RatFun {
    type Output = RatFun;
    /// (a/b)(c/d) = (a c)/(b d), cancelling a with d and c with b first when one
    /// divides the other.
    fn mul(self, o: &RatFun) -> RatFun {
        if is_one(&self.den) && is_one(&o.den) {
            let scaled =
                constant_times(&self.num, &o.num).or_else(|| constant_times(&o.num, &self.num));
            return normalise(scaled.unwrap_or_else(|| &self.num * &o.num), Expr::one());
        }
        let cross = |n: &Expr, d: &Expr| {
            if is_one(d) {
                // n / 1 = n: the exact division would rebuild n term by term.
                (n.clone(), Expr::one())
            } else if let Some(q) = exact_div(n, d) {
                (q, Expr::one())
            } else if let Some(q) = exact_div(d, n) {
                (Expr::one(), q)
            } else {
                (n.clone(), d.clone())
            }
        };
        let (a, d) = cross(&self.num, &o.den);
        let (c, b) = cross(&o.num, &self.den);
        normalise(&a * &c, &b * &d)
    }
}

impl std::ops::Neg for &RatFun {
    type Output = RatFun;
    fn neg(self) -> RatFun {
        RatFun {
            num: -&self.num,
            den: self.den.clone(),
        }
    }
}

/// `c · e` for an exact non-zero constant c and an e without floating-point
/// coefficients, by scaling e's coefficients: the product `c · e` term by term (each
/// coefficient the exact product, no term cancels, no key changes), without sorting
/// the products again. `None` when c is not such a constant.
fn constant_times(c: &Expr, e: &Expr) -> Option<Expr> {
    if c.len() != 1 || !c.is_constant() {
        return None;
    }
    let k = c.as_constant()?;
    (!k.is_float() && !k.is_zero() && !e.has_float()).then(|| e.scale(&k))
}

/// `e = 1` without building a constant to compare with.
fn is_one(e: &Expr) -> bool {
    e.len() == 1 && e.is_constant() && e.terms().all(|(_, c)| c.is_one())
}

fn normalise(num: Expr, den: Expr) -> RatFun {
    if num.is_zero() {
        return RatFun::from(Expr::zero());
    }
    if is_one(&den) {
        // A polynomial: scaling by 1/1 would copy every term unchanged.
        return RatFun { num, den };
    }
    if let Some(c) = den.as_constant() {
        let inv = c.inv().expect("non-zero denominator");
        return RatFun::from(num.scale(&inv));
    }
    // Common monomial factor.
    let g = num.monomial_content().gcd(&den.monomial_content());
    let (mut num, mut den) = if g.is_one() {
        (num, den)
    } else {
        (
            num.div_monomial(&g).expect("g divides num"),
            den.div_monomial(&g).expect("g divides den"),
        )
    };
    // Exact division either way.
    if let Some(q) = exact_div(&num, &den) {
        return RatFun::from(q);
    }
    if let Some(q) = exact_div(&den, &num) {
        (num, den) = (Expr::one(), q);
        if let Some(c) = den.as_constant() {
            return RatFun::from(Expr::constant(c.inv().expect("non-zero")));
        }
    }
    // Leading denominator coefficient 1 (display order, so printing is stable).
    let lead = den
        .terms()
        .min_by(|a, b| display_cmp(a.0, b.0))
        .map(|(_, c)| c.clone())
        .expect("non-zero denominator");
    if !lead.is_one() {
        let inv = lead.inv().expect("non-zero coefficient");
        num = num.scale(&inv);
        den = den.scale(&inv);
    }
    RatFun { num, den }
}

fn display_cmp(a: &(Monomial, Harmonic), b: &(Monomial, Harmonic)) -> Ordering {
    super::order::term_order(a, b)
}

/// Lexicographic monomial order on exponent vectors (variables by id): a monomial
/// order, so leading terms multiply.
fn lex_cmp(a: &Monomial, b: &Monomial) -> Ordering {
    let (a, b) = (a.factors(), b.factors());
    let (mut i, mut j) = (0, 0);
    loop {
        match (a.get(i), b.get(j)) {
            (None, None) => return Ordering::Equal,
            (Some(_), None) => return Ordering::Greater,
            (None, Some(_)) => return Ordering::Less,
            (Some(&(va, ea)), Some(&(vb, eb))) => match va.cmp(&vb) {
                Ordering::Less => return Ordering::Greater,
                Ordering::Greater => return Ordering::Less,
                Ordering::Equal => match ea.cmp(&eb) {
                    Ordering::Equal => {
                        i += 1;
                        j += 1;
                    }
                    o => return o,
                },
            },
        }
    }
}

/// `num / den` when it is exact: for a `den` without harmonics, num = Σ_h p_h · h and
/// den · q = num ⇔ each p_h is divisible, so divide per harmonic; for a `den` with
/// harmonics, only a quotient without harmonics ([`polynomial_quotient`]).
pub fn exact_div(num: &Expr, den: &Expr) -> Option<Expr> {
    if den.is_zero() {
        return None;
    }
    if !den.is_polynomial() {
        return polynomial_quotient(num, den);
    }
    if is_one(den) {
        // num / 1: the division below would rebuild num term by term.
        return Some(num.clone());
    }
    if !ends_divisible(num, den) {
        return None;
    }
    divide_per_harmonic(num, den)
}

/// `num / den` per harmonic of `num` (`den` a non-zero polynomial), None when inexact.
fn divide_per_harmonic(num: &Expr, den: &Expr) -> Option<Expr> {
    let mut by_h: BTreeMap<&Harmonic, Expr> = BTreeMap::new();
    for ((m, h), c) in num.terms() {
        by_h.entry(h)
            .or_default()
            .add_term((m.clone(), Harmonic::One), c.clone());
    }
    let mut out = Expr::zero();
    for (h, p) in by_h {
        let q = poly_div(&p, den)?;
        let hx = Expr::term(Number::one(), Monomial::one(), h.clone());
        out += &(&q * &hx);
    }
    Some(out)
}

/// `num / den` for a `den` with harmonics, when the quotient is a polynomial k (no
/// harmonics): with num = Σ_h p_h h and den = Σ_h d_h h, num = k den ⇔ p_h = k d_h for
/// every harmonic h, so k = p_h / d_h for the harmonic h of den's first term, and
/// k den = num is checked. Lex is a monomial order, so the first and last monomials
/// of p_h are multiples of those of d_h where k exists: that test, which reads the
/// terms without copying them, rejects most pairs. A quotient with harmonics of its
/// own is not found (`None`).
fn polynomial_quotient(num: &Expr, den: &Expr) -> Option<Expr> {
    let ((_, h), _) = den.terms().next()?;
    let ((nh, nl), (dh, dl)) = (lex_ends(num, h)?, lex_ends(den, h)?);
    nh.div(dh)?;
    nl.div(dl)?;
    let part = |e: &Expr| {
        let mut p = Expr::zero();
        for ((m, _), c) in e.terms().filter(|((_, g), _)| g == h) {
            p.add_term((m.clone(), Harmonic::One), c.clone());
        }
        p
    };
    let k = poly_div(&part(num), &part(den))?;
    (&k * den == *num).then_some(k)
}

/// The lexicographically first and last monomials of the terms of `e` with harmonic
/// `h` (`None` when there are none).
fn lex_ends<'e>(e: &'e Expr, h: &Harmonic) -> Option<(&'e Monomial, &'e Monomial)> {
    let mut ms = e.terms().filter(|((_, g), _)| g == h).map(|((m, _), _)| m);
    let first = ms.next()?;
    Some(ms.fold((first, first), |(hi, lo), m| {
        let hi = if lex_cmp(m, hi) == Ordering::Greater {
            m
        } else {
            hi
        };
        let lo = if lex_cmp(m, lo) == Ordering::Less {
            m
        } else {
            lo
        };
        (hi, lo)
    }))
}

/// Whether the lexicographically first and last monomials of every harmonic's part of
/// `num` are multiples of those of `den` (a non-zero polynomial). Lex is a monomial
/// order, so in a product den · q the first monomial is first(den) · first(q) and the
/// last last(den) · last(q): where this is false no part is a multiple of `den`, and
/// [`exact_div`] is `None` without rebuilding the parts and dividing them. Read off
/// the terms without copying them.
fn ends_divisible(num: &Expr, den: &Expr) -> bool {
    let lex = |a: &&Monomial, b: &&Monomial| lex_cmp(a, b);
    let monomials = || den.terms().map(|((m, _), _)| m);
    let (Some(first), Some(last)) = (monomials().max_by(lex), monomials().min_by(lex)) else {
        return false;
    };
    let mut ends: BTreeMap<&Harmonic, (&Monomial, &Monomial)> = BTreeMap::new();
    for ((m, h), _) in num.terms() {
        let (hi, lo) = ends.entry(h).or_insert((m, m));
        if lex_cmp(m, hi) == Ordering::Greater {
            *hi = m;
        }
        if lex_cmp(m, lo) == Ordering::Less {
            *lo = m;
        }
    }
    ends.values()
        .all(|(hi, lo)| hi.div(first).is_some() && lo.div(last).is_some())
}

/// Exact multivariate division of polynomials (None when den ∤ num).
fn poly_div(num: &Expr, den: &Expr) -> Option<Expr> {
    let lead = |e: &Expr| {
        e.terms()
            .max_by(|a, b| lex_cmp(&a.0 .0, &b.0 .0))
            .map(|(k, c)| (k.0.clone(), c.clone()))
    };
    let (ld_m, ld_c) = lead(den)?;
    let ld_inv = ld_c.inv().ok()?;
    let mut r = num.clone();
    let mut q = Expr::zero();
    for _ in 0..100_000 {
        let Some((m, c)) = lead(&r) else {
            return Some(q);
        };
        let t = Expr::term(&c * &ld_inv, m.div(&ld_m)?, Harmonic::One);
        r -= &(&t * den);
        q += &t;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::convert::{parse_expr, Symbols};

    fn ex(s: &str) -> Expr {
        parse_expr(s, &Symbols::default()).unwrap()
    }

    #[test]
    fn equal_parts_cancel_whatever_their_harmonics() {
        let x = ex("a + b*cos(2*q1) - q2*cos(2*q1)");
        assert_eq!(
            RatFun::new(x.clone(), x.clone()).unwrap(),
            RatFun::from(Expr::one())
        );
        let minus = RatFun::new(-&x, x.clone()).unwrap();
        assert_eq!(minus.as_expr(), Some(&Expr::constant(Number::int(-1))));
        // A quotient that is not ±1 keeps both parts (no polynomial gcd).
        let other = RatFun::new(ex("a"), x.clone()).unwrap();
        assert!(other.as_expr().is_none());
    }

    /// `(w1 d)/d = w1` for a denominator with harmonics (`vdot_closed` of 5 Feb 2013,
    /// Ex. 1: the closed loop's v̇ = w1): a polynomial quotient is found per harmonic
    /// and checked; a product with a harmonic factor is left as it is.
    #[test]
    fn a_polynomial_quotient_of_a_denominator_with_harmonics_cancels() {
        let d = ex("m2*q2^2 + (I1 + I2 + d^2*m2)*cos(q1)^2 - 2*d*m2*q2*cos(q1)^2");
        let k = ex("w1 + 3*q2 - w1^2/2");
        let r = RatFun::new(&k * &d, d.clone()).unwrap();
        assert_eq!(r.as_expr(), Some(&k));
        let r = RatFun::new(d.clone(), &k * &d).unwrap();
        assert_eq!(r, RatFun::new(Expr::one(), k.clone()).unwrap());
        // (k d + 1)/d and (cos q2 · d)/d have no polynomial quotient.
        let r = RatFun::new(&(&k * &d) + &Expr::one(), d.clone()).unwrap();
        assert!(r.as_expr().is_none());
        let r = RatFun::new(&ex("cos(q2)") * &d, d.clone()).unwrap();
        assert!(r.as_expr().is_none());
        assert!(exact_div(&(&k * &d), &Expr::zero()).is_none());
    }

    #[test]
    fn a_constant_factor_scales_as_the_full_product_does() {
        let polys = [
            "x^2*cos(q1) - 3/7*y + 1",
            "sin(q1 + q2)*x - cos(2*q1)",
            "5",
            "-x",
        ];
        for c in ["1", "-1", "2/3", "-7", "12345678901234567890123/3"] {
            for p in polys {
                let (a, b) = (RatFun::from(ex(c)), RatFun::from(ex(p)));
                let full = RatFun::from(ex(c).mul_expr(&ex(p)));
                for got in [&a * &b, &b * &a] {
                    assert_eq!(got, full, "{c} · {p}");
                    assert_eq!(format!("{got:?}"), format!("{full:?}"), "{c} · {p}");
                }
            }
        }
    }

    fn rf(n: &str, d: &str) -> RatFun {
        RatFun::new(ex(n), ex(d)).unwrap()
    }

    #[test]
    fn normalisation_cancels_what_is_cheap() {
        assert_eq!(rf("x^2 - 1", "x - 1"), RatFun::from(ex("x + 1")));
        assert_eq!(rf("x - 1", "x^2 - 1"), rf("1", "x + 1"));
        assert_eq!(rf("2*a*b", "4*a*c"), rf("b", "2*c"));
        assert_eq!(
            rf("a*cos(q1) + b*cos(q1)", "a + b"),
            RatFun::from(ex("cos(q1)"))
        );
        assert_eq!(rf("m3*dc3", "2*m3 + 2*m4").den, ex("m3 + m4"));
        assert!(RatFun::new(ex("1"), ex("0")).is_err());
    }

    #[test]
    fn the_end_monomial_test_only_skips_divisions_that_fail() {
        // Products of factors (exact quotients) and perturbed ones (inexact), divided
        // both ways by every factor: the screened division equals the full one.
        let factors = [
            "x - 1",
            "x*y + 2",
            "y^2 - x",
            "a + b",
            "3*a*x - 1/2",
            "x",
            "2",
        ];
        let mut cases = Vec::new();
        for f in factors {
            for g in factors {
                let p = ex(&format!("({f})*({g})"));
                cases.push(p.clone());
                cases.push(&p + &ex("y"));
                cases.push(p.mul_expr(&ex("cos(q1)")));
                cases.push(&p.mul_expr(&ex("sin(q1 + q2)")) + &ex(g).mul_expr(&ex("cos(q1)")));
            }
        }
        let (mut exact, mut screened) = (0, 0);
        for num in &cases {
            for d in factors.iter().map(|f| ex(f)).chain(cases.iter().cloned()) {
                if !d.is_polynomial() || d.is_zero() || is_one(&d) {
                    continue;
                }
                let full = divide_per_harmonic(num, &d);
                assert_eq!(exact_div(num, &d), full, "{num:?} / {d:?}");
                exact += usize::from(full.is_some());
                screened += usize::from(!ends_divisible(num, &d));
            }
        }
        assert!(exact > 100, "{exact} exact divisions");
        assert!(screened > 1000, "{screened} screened out");
    }

    #[test]
    fn field_operations() {
        let a = rf("x", "y + 1");
        let b = rf("y", "x - 2");
        let s = &a + &b;
        assert!((&s - &b).equals(&a));
        assert_eq!(&(&a + &a) - &a, a);
        assert_eq!((&a * &b).div(&b).unwrap(), a);
        assert_eq!(&a * &a.inv().unwrap(), RatFun::from(Expr::one()));
        assert_eq!(a.powi(-2).unwrap(), rf("(y + 1)^2", "x^2"));
        let d = a.diff(Var::param("y"));
        assert_eq!(d, rf("-x", "(y + 1)^2"));
    }

    /// Random polynomial texts over x, y, q1, q2 (exact and decimal coefficients).
    fn random_poly(seed: &mut u64) -> String {
        let mut next = |n: u64| {
            *seed ^= *seed << 13;
            *seed ^= *seed >> 7;
            *seed ^= *seed << 17;
            *seed % n
        };
        let coefs = [
            "1",
            "-2",
            "3/7",
            "-1/3",
            "0.25",
            "1.5e-3",
            "12345678901234567890",
        ];
        let factors = [
            "",
            "*x",
            "*y^2",
            "*x*y",
            "*cos(q1)",
            "*sin(q1 + q2)",
            "*x*cos(q2)",
        ];
        let terms: Vec<String> = (0..1 + next(5))
            .map(|_| {
                let c = coefs[next(coefs.len() as u64) as usize];
                format!("{c}{}", factors[next(factors.len() as u64) as usize])
            })
            .collect();
        terms.join(" + ")
    }

    #[test]
    fn a_sum_into_its_first_term_equals_the_sum_by_reference() {
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let dens = ["1", "x + 1", "2*y", "x*y - 3"];
        let mut same_den = 0;
        for k in 0..600 {
            let (da, db) = (dens[k % 4], dens[(k / 4) % 4]);
            let a = rf(&random_poly(&mut seed), da);
            let b = rf(&random_poly(&mut seed), db);
            same_den += usize::from(a.den == b.den);
            let old = &a + &b;
            let new = a.clone().add_into(&b);
            assert_eq!(format!("{new:?}"), format!("{old:?}"), "{a:?} + {b:?}");
            let mut budgets = [
                crate::symbolic::linalg::StageBudget::new("t", 1_000, 40),
                crate::symbolic::linalg::StageBudget::new("t", 1_000, 40),
            ];
            let old = budgets[0].add_ratfun(&a, &b).map_err(|e| e.message);
            let new = budgets[1].add_ratfun_into(a, &b).map_err(|e| e.message);
            assert_eq!(format!("{new:?}"), format!("{old:?}"));
            assert_eq!(budgets[0].spent(), budgets[1].spent());
        }
        assert!(same_den > 100, "{same_den} sums over one denominator");
    }
}
