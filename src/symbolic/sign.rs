//! Signs of expressions under declared assumptions (symbols declared `positive`), and
//! inequalities `p > 0` simplified under them.
//!
//! The rule is deliberately simple and sound: a polynomial whose every term is a
//! positive (negative) constant times a monomial of positive symbols is positive
//! (negative); anything else is undecided. A condition `p > 0` is simplified by dropping
//! positive factors (a positive denominator, a monomial of positive symbols, the
//! positive coefficient of the part free of undecided symbols), so that
//! `k_s ((b_r + b_s)(1 + K_P) − m_r K_I) / (b_r + b_s) > 0` reads
//! `1 + K_P − m_r K_I/(b_r + b_s) > 0`.
//!
//! Conditions required together simplify each other: once `K_D > 0` is required,
//! `K_D` counts as positive in the next condition, and a polynomial already required
//! positive is divided out of the later ones ([`Assumptions::assume`]).

use std::collections::{BTreeMap, BTreeSet};

use super::expr::{Expr, Harmonic, Monomial, Var};
use super::number::Number;
use super::print::{to_infix, to_latex, to_text};
use super::ratfun::{exact_div, RatFun};

/// The sign of an expression, when it can be decided.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sign {
    Positive,
    Negative,
    Zero,
    Unknown,
}

impl Sign {
    /// The sign of a product.
    pub fn times(self, o: Sign) -> Sign {
        use Sign::*;
        match (self, o) {
            (Zero, _) | (_, Zero) => Zero,
            (Unknown, _) | (_, Unknown) => Unknown,
            (a, b) if a == b => Positive,
            _ => Negative,
        }
    }
}

/// The exact sign of a number (rationals exactly; surds through their value).
pub fn number_sign(n: &Number) -> Sign {
    if n.is_zero() {
        return Sign::Zero;
    }
    let s = match n.as_rational() {
        Some(_) => n.leading_sign() as f64,
        None => n.to_f64(),
    };
    if s > 0.0 {
        Sign::Positive
    } else {
        Sign::Negative
    }
}

/// Which symbols (and polynomials) are known to be positive.
#[derive(Clone, Debug, Default)]
pub struct Assumptions {
    pub positive: BTreeSet<Var>,
    /// Polynomials known to be positive (conditions already required): divided out of
    /// later conditions.
    pub factors: Vec<Expr>,
}

impl Assumptions {
    pub fn new(positive: impl IntoIterator<Item = Var>) -> Self {
        Assumptions {
            positive: positive.into_iter().collect(),
            factors: Vec::new(),
        }
    }

    /// Takes a required condition `i > 0` as known for the conditions after it: a lone
    /// symbol of odd power (times a positive constant) becomes a positive symbol, any
    /// other non-constant numerator a positive factor.
    pub fn assume(&mut self, i: &Inequality) {
        let lhs = i.lhs();
        let p = match self.sign(&lhs.den) {
            Sign::Positive => lhs.num,
            Sign::Negative => -&lhs.num,
            _ => return,
        };
        if p.is_constant() {
            return;
        }
        if let [((m, h), c)] = p.terms().collect::<Vec<_>>()[..] {
            if let ([(v, e)], Harmonic::One) = (m.factors(), h) {
                if e % 2 == 1 && number_sign(c) == Sign::Positive {
                    self.positive.insert(*v);
                    return;
                }
            }
        }
        if !self.factors.contains(&p) {
            self.factors.push(p);
        }
    }

    /// p with every known positive factor divided out (as often as it divides).
    fn without_known_factors(&self, mut p: Expr) -> Expr {
        for f in &self.factors {
            while let Some(q) = exact_div(&p, f) {
                p = q;
            }
        }
        p
    }

    fn monomial_positive(&self, m: &Monomial) -> bool {
        m.factors().iter().all(|(v, _)| self.positive.contains(v))
    }

    /// The sign of e: decided when every term has the same sign and only positive
    /// symbols.
    pub fn sign(&self, e: &Expr) -> Sign {
        if e.is_zero() {
            return Sign::Zero;
        }
        let mut out: Option<Sign> = None;
        for ((m, h), c) in e.terms() {
            if *h != Harmonic::One || !self.monomial_positive(m) {
                return Sign::Unknown;
            }
            let s = number_sign(c);
            match out {
                None => out = Some(s),
                Some(o) if o == s => {}
                Some(_) => return Sign::Unknown,
            }
        }
        out.unwrap_or(Sign::Zero)
    }

    /// The sign of num/den.
    pub fn sign_ratfun(&self, r: &RatFun) -> Sign {
        self.sign(&r.num).times(self.sign(&r.den))
    }

    /// `r > 0`, decided or simplified.
    pub fn positive_condition(&self, r: &RatFun) -> Verdict {
        match self.sign_ratfun(r) {
            Sign::Positive => return Verdict::Holds,
            Sign::Negative | Sign::Zero => return Verdict::Fails,
            Sign::Unknown => {}
        }
        let p = match self.sign(&r.den) {
            Sign::Positive => r.num.clone(),
            Sign::Negative => -&r.num,
            _ => &r.num * &r.den,
        };
        let p = self.without_known_factors(p);
        match self.sign(&p) {
            Sign::Positive => return Verdict::Holds,
            Sign::Negative | Sign::Zero => return Verdict::Fails,
            Sign::Unknown => {}
        }
        // Drop a monomial of positive symbols.
        let (pos, _) = p
            .monomial_content()
            .partition(|v| self.positive.contains(&v));
        let p = p.div_monomial(&pos).unwrap_or(p);
        // Group by the monomial of undecided symbols.
        let mut groups: BTreeMap<Monomial, Expr> = BTreeMap::new();
        for ((m, h), c) in p.terms() {
            let (known, unknown) = m.partition(|v| self.positive.contains(&v));
            groups
                .entry(unknown)
                .or_default()
                .add_term((known, h.clone()), c.clone());
        }
        let divisor = match groups.get(&Monomial::one()) {
            Some(c0) if self.sign(c0) == Sign::Positive => c0.clone(),
            _ if groups.len() == 1 => {
                let c = groups.values().next().expect("one group").clone();
                match self.sign(&c) {
                    Sign::Positive => c,
                    Sign::Negative => -c,
                    _ => Expr::one(),
                }
            }
            _ => Expr::one(),
        };
        let mut terms: Vec<(Monomial, RatFun)> = groups
            .into_iter()
            .map(|(m, c)| {
                let t = RatFun::new(c.mul_monomial(&m), divisor.clone())
                    .expect("the divisor is non-zero");
                (m, t)
            })
            .collect();
        terms.sort_by(|a, b| {
            a.0.degree()
                .cmp(&b.0.degree())
                .then_with(|| names(&a.0).cmp(&names(&b.0)))
        });
        Verdict::Requires(Inequality {
            terms: terms.into_iter().map(|t| t.1).collect(),
        })
    }
}

fn names(m: &Monomial) -> Vec<(String, u32)> {
    let mut v: Vec<_> = m.factors().iter().map(|(x, e)| (x.name(), *e)).collect();
    v.sort();
    v
}

/// The outcome of a condition `r > 0`.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// True for every value allowed by the assumptions.
    Holds,
    /// False for every value allowed by the assumptions.
    Fails,
    /// True exactly when the inequality holds.
    Requires(Inequality),
}

/// `Σ terms > 0`, one term per monomial of undecided symbols.
#[derive(Clone, Debug, PartialEq)]
pub struct Inequality {
    pub terms: Vec<RatFun>,
}

impl Inequality {
    /// The left-hand side as one rational function.
    pub fn lhs(&self) -> RatFun {
        self.terms
            .iter()
            .fold(RatFun::from(Expr::zero()), |a, t| &a + t)
    }

    /// Course notation of the left-hand side: polynomial terms first, then fractions.
    pub fn text(&self) -> String {
        self.print(to_text, |n, d| format!("{n}/{d}"), "(", ")", " − ")
    }

    /// LaTeX of the left-hand side.
    pub fn latex(&self) -> String {
        self.print(
            to_latex,
            |n, d| format!("\\frac{{{n}}}{{{d}}}"),
            "",
            "",
            " - ",
        )
    }

    /// Plain infix of the left-hand side (parseable).
    pub fn infix(&self) -> String {
        self.print(to_infix, |n, d| format!("{n}/{d}"), "(", ")", " - ")
    }

    fn print(
        &self,
        f: fn(&Expr) -> String,
        frac: fn(String, String) -> String,
        p0: &str,
        p1: &str,
        minus: &str,
    ) -> String {
        let mut poly = Expr::zero();
        let mut fracs = Vec::new();
        for t in &self.terms {
            match t.as_expr() {
                Some(e) => poly += e,
                None => fracs.push(t),
            }
        }
        let mut out = if poly.is_zero() {
            String::new()
        } else {
            f(&poly)
        };
        let wrap = |e: &Expr| {
            if e.len() > 1 {
                format!("{p0}{}{p1}", f(e))
            } else {
                f(e)
            }
        };
        for t in fracs {
            let neg = t
                .num
                .terms()
                .next()
                .is_some_and(|(_, c)| number_sign(c) == Sign::Negative)
                && t.num.terms().all(|(_, c)| number_sign(c) == Sign::Negative);
            let num = if neg { -&t.num } else { t.num.clone() };
            let body = frac(wrap(&num), wrap(&t.den));
            out = match (out.is_empty(), neg) {
                (true, false) => body,
                (true, true) => format!("-{body}"),
                (false, false) => format!("{out} + {body}"),
                (false, true) => format!("{out}{minus}{body}"),
            };
        }
        if out.is_empty() {
            out.push('0');
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::convert::{parse_expr, Symbols};

    fn ex(s: &str) -> Expr {
        parse_expr(s, &Symbols::default()).unwrap()
    }

    fn pos(names: &[&str]) -> Assumptions {
        Assumptions::new(names.iter().map(|n| Var::param(n)))
    }

    #[test]
    fn signs_of_positive_polynomials() {
        let a = pos(&["m", "k", "b"]);
        assert_eq!(a.sign(&ex("m*k + 2*b^2")), Sign::Positive);
        assert_eq!(a.sign(&ex("-m - k")), Sign::Negative);
        assert_eq!(a.sign(&ex("m - k")), Sign::Unknown);
        assert_eq!(a.sign(&ex("m*x")), Sign::Unknown);
        assert_eq!(a.sign(&ex("0")), Sign::Zero);
        assert_eq!(a.sign(&ex("-1/2")), Sign::Negative);
    }

    #[test]
    fn routh_condition_of_feb2021_simplifies() {
        // See: Robotics 2, 4 Feb 2021, Ex. 4: (1 + K_P) − m_r K_I/(b_r + b_s) > 0.
        let a = pos(&["m_r", "b_r", "b_s", "k_s"]);
        let r = RatFun::new(
            ex("k_s*(1 + K_P)*(b_r + b_s) - m_r*k_s*K_I"),
            ex("b_r + b_s"),
        )
        .unwrap();
        let Verdict::Requires(ineq) = a.positive_condition(&r) else {
            panic!("a condition")
        };
        assert_eq!(ineq.text(), "1 + K_P − K_I m_r/(b_r + b_s)");
        assert_eq!(ineq.infix(), "1 + K_P - K_I*m_r/(b_r + b_s)");
        let expected = RatFun::new(ex("(1 + K_P)*(b_r + b_s) - m_r*K_I"), ex("b_r + b_s")).unwrap();
        assert!(ineq.lhs().equals(&expected));
        let Verdict::Requires(ki) = a.positive_condition(&RatFun::from(ex("k_s*K_I"))) else {
            panic!("a condition")
        };
        assert_eq!(ki.text(), "K_I");
        assert_eq!(
            a.positive_condition(&RatFun::from(ex("b_r + b_s"))),
            Verdict::Holds
        );
        assert_eq!(
            a.positive_condition(&RatFun::from(ex("-k_s"))),
            Verdict::Fails
        );
    }

    #[test]
    fn a_required_condition_simplifies_the_next() {
        // K_D > 0 required: (K_D K_P − K_I M)/K_D > 0 reads K_D K_P − K_I M > 0, not
        // K_D² K_P − K_D K_I M > 0.
        let mut a = pos(&["M"]);
        let r = RatFun::new(ex("K_D*K_P - K_I*M"), ex("K_D")).unwrap();
        let Verdict::Requires(before) = a.positive_condition(&r) else {
            panic!("a condition")
        };
        assert_eq!(before.infix(), "-K_D*K_I*M + K_D^2*K_P");
        let Verdict::Requires(kd) = a.positive_condition(&RatFun::from(ex("K_D"))) else {
            panic!("a condition")
        };
        a.assume(&kd);
        let Verdict::Requires(after) = a.positive_condition(&r) else {
            panic!("a condition")
        };
        assert_eq!(after.infix(), "K_D*K_P - K_I*M");
        // A required polynomial divides out of a later condition, and repeats hold.
        let mut b = pos(&[]);
        let Verdict::Requires(p) = b.positive_condition(&RatFun::from(ex("x + y"))) else {
            panic!("a condition")
        };
        b.assume(&p);
        assert_eq!(
            b.positive_condition(&RatFun::from(ex("x + y"))),
            Verdict::Holds
        );
        assert_eq!(
            b.positive_condition(&RatFun::from(ex("-(x + y)*(x + y)"))),
            Verdict::Fails
        );
    }
}
