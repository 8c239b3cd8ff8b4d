//! The Routh table of a polynomial a_n sⁿ + … + a_0 with rational-function
//! coefficients, including the two special cases handled the standard way:
//! - a zero first element in a row that is not all zero is replaced by ε (the free
//!   variable `eps`, ε → 0⁺), and the first column is read in the limit;
//! - a row of zeros (roots symmetric about the origin) is replaced by the coefficients
//!   of the derivative of the auxiliary polynomial built from the row above.
//!
//! Row i holds the power s^{n−i}; r_{i+1,j} = (r_{i,0} r_{i−1,j+1} − r_{i−1,0} r_{i,j+1}) / r_{i,0}.

use super::expr::{Expr, Var};
use super::linalg::{coefficients, StageBudget};
use super::ratfun::RatFun;
use super::SymbolicError;

/// Name of the ε of the zero-first-element case.
pub const EPSILON: &str = "eps";

/// Entries larger than this many terms (numerator plus denominator) stop the symbolic
/// table: the caller falls back to numbers.
pub const TERM_LIMIT: usize = 200;

/// A special case met while building the table.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// The row of s^power had a zero first element, replaced by ε.
    ZeroFirst { power: usize },
    /// The row of s^power was all zero; replaced by the derivative of the auxiliary
    /// polynomial A(s) whose coefficients (powers power+1, power−1, …) are given.
    ZeroRow {
        power: usize,
        auxiliary: Vec<RatFun>,
    },
}

/// A built Routh table.
#[derive(Clone, Debug)]
pub struct Routh {
    /// Degree n of the polynomial.
    pub degree: usize,
    /// Row i is the row of s^{n−i}, padded with zeros to a common width.
    pub rows: Vec<Vec<RatFun>>,
    pub events: Vec<Event>,
}

fn zero() -> RatFun {
    RatFun::from(Expr::zero())
}

/// The Routh table of Σ_k coeffs[k] s^k (coeffs indexed by power), under the default
/// budget of a stage (and [`TERM_LIMIT`] terms per entry).
pub fn table(coeffs: &[RatFun]) -> Result<Routh, SymbolicError> {
    table_within(coeffs, &mut StageBudget::stage("Routh table"))
}

/// [`table`] under a budget: every entry's products and division are charged.
pub fn table_within(coeffs: &[RatFun], budget: &mut StageBudget) -> Result<Routh, SymbolicError> {
    let n = coeffs
        .iter()
        .rposition(|c| !c.is_zero())
        .ok_or_else(|| SymbolicError::new("the polynomial is zero"))?;
    let width = n / 2 + 1;
    let row = |start: usize| -> Vec<RatFun> {
        (0..width)
            .map(|j| {
                start
                    .checked_sub(2 * j)
                    .map_or_else(zero, |k| coeffs[k].clone())
            })
            .collect()
    };
    let mut rows = vec![row(n)];
    let mut events = Vec::new();
    if n == 0 {
        return Ok(Routh {
            degree: 0,
            rows,
            events,
        });
    }
    rows.push(row(n - 1));
    let eps = RatFun::from(Expr::var(Var::free(EPSILON)));
    for i in 1..=n {
        let power = n - i;
        if rows[i].iter().all(RatFun::is_zero) {
            rows[i] = auxiliary_derivative(&rows[i - 1], power + 1);
            events.push(Event::ZeroRow {
                power,
                auxiliary: rows[i - 1].clone(),
            });
        }
        if rows[i][0].is_zero() {
            rows[i][0] = eps.clone();
            events.push(Event::ZeroFirst { power });
        }
        if i == n {
            break;
        }
        let next = next_row(&rows[i - 1], &rows[i], budget)?;
        rows.push(next);
    }
    Ok(Routh {
        degree: n,
        rows,
        events,
    })
}

/// The coefficients of A'(s) for the auxiliary polynomial A(s) = Σ_j a_j s^{p−2j} of
/// the row above a zero row: a_j (p − 2j).
fn auxiliary_derivative(above: &[RatFun], p: usize) -> Vec<RatFun> {
    above
        .iter()
        .enumerate()
        .map(|(j, a)| {
            let k = p as i64 - 2 * j as i64;
            if k > 0 {
                a.scale(&crate::symbolic::Number::int(k))
            } else {
                zero()
            }
        })
        .collect()
}

/// r_{i+1,j} = (r_{i,0} r_{i−1,j+1} − r_{i−1,0} r_{i,j+1}) / r_{i,0}, charged to the
/// budget, at most [`TERM_LIMIT`] terms per entry.
fn next_row(
    a: &[RatFun],
    b: &[RatFun],
    budget: &mut StageBudget,
) -> Result<Vec<RatFun>, SymbolicError> {
    let too_big = || {
        SymbolicError::new(format!(
            "the symbolic Routh table grows beyond {TERM_LIMIT} terms per entry"
        ))
    };
    let mut next = Vec::with_capacity(a.len());
    for j in 0..a.len() {
        let (a1, b1) = (
            a.get(j + 1).cloned().unwrap_or_else(zero),
            b.get(j + 1).cloned().unwrap_or_else(zero),
        );
        let t = &budget.mul_ratfun(&b[0], &a1)? - &budget.mul_ratfun(&a[0], &b1)?;
        if t.num.len() + t.den.len() > 4 * TERM_LIMIT {
            return Err(too_big());
        }
        let divisor = b[0].num.len() + b[0].den.len();
        budget.charge(((t.num.len() + t.den.len()) * divisor) as u64)?;
        let e = t.div(&b[0])?;
        if e.num.len() + e.den.len() > TERM_LIMIT {
            return Err(too_big());
        }
        next.push(e);
    }
    Ok(next)
}

impl Routh {
    /// The first column.
    pub fn first_column(&self) -> Vec<RatFun> {
        self.rows.iter().map(|r| r[0].clone()).collect()
    }

    /// The first column in the limit ε → 0⁺: each entry replaced by the ratio of the
    /// lowest-order coefficients in ε of its numerator and denominator (a positive
    /// power of ε does not change the sign).
    pub fn first_column_limit(&self) -> Vec<RatFun> {
        let e = Var::free(EPSILON);
        self.first_column()
            .into_iter()
            .map(|r| {
                if !r.num.vars().contains(&e) && !r.den.vars().contains(&e) {
                    return r;
                }
                let low = |x: &Expr| {
                    coefficients(x, e)
                        .into_iter()
                        .find(|c| !c.is_zero())
                        .unwrap_or_else(Expr::zero)
                };
                RatFun::new(low(&r.num), low(&r.den)).unwrap_or(r)
            })
            .collect()
    }
}

/// Sign changes along a sequence of decided, non-zero signs (+1/−1).
pub fn sign_changes(signs: &[i32]) -> usize {
    signs.windows(2).filter(|w| w[0] != w[1]).count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::convert::{parse_expr, Symbols};
    use crate::symbolic::sign::{number_sign, Sign};

    fn poly(c: &[i64]) -> Vec<RatFun> {
        c.iter().map(|&x| RatFun::from(Expr::int(x))).collect()
    }

    fn changes(r: &Routh) -> usize {
        let s: Vec<i32> = r
            .first_column_limit()
            .iter()
            .map(|x| {
                let v =
                    x.num.as_constant().unwrap().to_f64() / x.den.as_constant().unwrap().to_f64();
                if v > 0.0 {
                    1
                } else {
                    -1
                }
            })
            .collect();
        sign_changes(&s)
    }

    #[test]
    fn regular_table() {
        // (s + 1)(s + 2)(s + 3) = s³ + 6s² + 11s + 6: 0 changes.
        let r = table(&poly(&[6, 11, 6, 1])).unwrap();
        assert_eq!(changes(&r), 0);
        assert!(r.events.is_empty());
        // (s − 1)(s + 2)(s + 3) = s³ + 4s² + s − 6: 1 change.
        assert_eq!(changes(&table(&poly(&[-6, 1, 4, 1])).unwrap()), 1);
    }

    #[test]
    fn zero_first_element_uses_epsilon() {
        // s⁴ + s³ + 2s² + 2s + 3: two roots in the right half-plane.
        let r = table(&poly(&[3, 2, 2, 1, 1])).unwrap();
        assert_eq!(r.events, vec![Event::ZeroFirst { power: 2 }]);
        assert_eq!(changes(&r), 2);
    }

    #[test]
    fn zero_row_uses_the_auxiliary_polynomial() {
        // s⁵ + 2s⁴ + 2s³ + 4s² + s + 2 = (s + 2)(s² + 1)²: no RHP roots, roots on jω.
        let r = table(&poly(&[2, 1, 4, 2, 2, 1])).unwrap();
        assert!(matches!(r.events[0], Event::ZeroRow { power: 3, .. }));
        // s³ + s² + s + 1 = (s + 1)(s² + 1): the s¹ row vanishes.
        let r = table(&poly(&[1, 1, 1, 1])).unwrap();
        assert!(matches!(r.events[0], Event::ZeroRow { power: 1, .. }));
        assert_eq!(changes(&r), 0);
        // s⁴ − 1 = (s² + 1)(s − 1)(s + 1): zero row at s³, then a sign change.
        let r = table(&poly(&[-1, 0, 0, 0, 1])).unwrap();
        assert_eq!(changes(&r), 1);
    }

    #[test]
    fn symbolic_feb2021_table() {
        // See: Robotics 2, 4 Feb 2021, Ex. 4, Routh table of eq. (24).
        let sy = Symbols::default();
        let c: Vec<RatFun> = ["k_s*K_I", "k_s*(1 + K_P)", "b_r + b_s", "m_r"]
            .iter()
            .map(|s| RatFun::from(parse_expr(s, &sy).unwrap()))
            .collect();
        let r = table(&c).unwrap();
        let row1 = RatFun::new(
            parse_expr("k_s*(1 + K_P)*(b_r + b_s) - m_r*k_s*K_I", &sy).unwrap(),
            parse_expr("b_r + b_s", &sy).unwrap(),
        )
        .unwrap();
        assert!(r.rows[2][0].equals(&row1));
        assert!(r.rows[3][0].equals(&c[0]));
        assert_eq!(
            number_sign(&crate::symbolic::Number::int(-2)),
            Sign::Negative
        );
    }
}
