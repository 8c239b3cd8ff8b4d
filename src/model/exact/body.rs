//! The inertial data of one link as the Lagrangian uses them: mass m, first moment
//! h = m c and inertia about the body-frame origin I_O = I_c + m (|c|² 1 − c cᵀ), all
//! polynomials in the parameters.
//!
//! A centre of mass may be a rational function (`com = "(m*l/2 + mp*l)/(m + mp)"` with
//! `mass = "m + mp"`): only h and I_O enter the model, so it is accepted when they are
//! polynomials. Several bodies rigidly joined (a link and its payload) add their m, h
//! and I_O exactly: this is how `payload = { mass, inertia, at }` is lumped.
//!
//! See: Robotics 2 (De Luca), "Dynamic model of robots: Lagrangian approach"
//! (Steiner's theorem); the same quantities are the standard dynamic parameters of the
//! linear parametrization.

use super::{M3, V3};
use crate::symbolic::{Budget, Expr, RatFun, SymbolicError};

/// Inertial data of a rigid body in its body frame.
#[derive(Clone, Debug)]
pub struct SymBody {
    /// Mass m [kg].
    pub mass: Expr,
    /// First moment h = m c [kg·m].
    pub first: V3,
    /// Inertia about the body-frame origin, body axes [kg·m²].
    pub inertia_o: M3,
    /// The centre of mass shown in the report, c_k = com[k] / com_den [m] (the COM as
    /// given, or h/m of joined bodies).
    pub com: V3,
    pub com_den: Expr,
}

/// Which quantity of a body has no polynomial form.
#[derive(Clone, Debug, PartialEq)]
pub enum BodyError {
    /// The mass is a proper rational function.
    Mass(RatFun),
    /// A component of m c.
    FirstMoment(RatFun),
    /// An entry of I_c + m (|c|² 1 − c cᵀ).
    Inertia(RatFun),
    /// The products exceed the budget.
    Budget(SymbolicError),
}

/// `a · b`, charged to the budget at the size of numerators and denominators.
fn mul(a: &RatFun, b: &RatFun, budget: &Budget) -> Result<RatFun, BodyError> {
    let cost = a.num.product_cost(&b.num)
        + a.num.product_cost(&b.den)
        + a.den.product_cost(&b.num)
        + a.den.product_cost(&b.den);
    budget.spend(cost).map_err(BodyError::Budget)?;
    Ok(a * b)
}

fn polynomial(r: &RatFun) -> Option<Expr> {
    if let Some(e) = r.as_expr() {
        return Some(e.clone());
    }
    r.den
        .as_constant()
        .and_then(|c| c.inv().ok())
        .map(|c| r.num.scale(&c))
}

impl SymBody {
    /// A body with nothing in it.
    pub fn empty() -> Self {
        SymBody {
            mass: Expr::zero(),
            first: Default::default(),
            inertia_o: Default::default(),
            com: Default::default(),
            com_den: Expr::one(),
        }
    }

    /// From the mass, the centre of mass and the barycentric inertia (rational
    /// functions): h = m c, I_O = I_c + m (|c|² 1 − c cᵀ) (Steiner), which must be
    /// polynomials. `planar`: only I_O,zz is used (and computed). The products spend
    /// from `budget`.
    pub fn from_com(
        mass: &RatFun,
        com: &[RatFun; 3],
        inertia: &[[RatFun; 3]; 3],
        planar: bool,
        budget: &Budget,
    ) -> Result<SymBody, BodyError> {
        let m = polynomial(mass).ok_or_else(|| BodyError::Mass(mass.clone()))?;
        let mr = RatFun::from(m.clone());
        let mut first: V3 = Default::default();
        for k in 0..3 {
            let h = mul(&mr, &com[k], budget)?;
            first[k] = polynomial(&h).ok_or(BodyError::FirstMoment(h))?;
        }
        let mut c2 = RatFun::from(Expr::zero());
        for c in com {
            c2 = &c2 + &mul(c, c, budget)?;
        }
        let mut inertia_o: M3 = Default::default();
        let axes = if planar { 2..3 } else { 0..3 };
        for a in axes.clone() {
            for b in axes.clone() {
                let mut shift = -&mul(&com[a], &com[b], budget)?;
                if a == b {
                    shift = &shift + &c2;
                }
                let i = &inertia[a][b] + &mul(&mr, &shift, budget)?;
                inertia_o[a][b] = polynomial(&i).ok_or(BodyError::Inertia(i))?;
            }
        }
        let (shown, den) = common_denominator(com);
        Ok(SymBody {
            mass: m,
            first,
            inertia_o,
            com: shown,
            com_den: den,
        })
    }

    /// The same body with floating-point coefficients.
    pub fn to_float(&self) -> SymBody {
        SymBody {
            mass: self.mass.to_float(),
            first: self.first.each_ref().map(Expr::to_float),
            inertia_o: self
                .inertia_o
                .each_ref()
                .map(|r| r.each_ref().map(Expr::to_float)),
            com: self.com.each_ref().map(Expr::to_float),
            com_den: self.com_den.to_float(),
        }
    }

    /// The expressions of the body (mass, first moment, inertia).
    pub fn exprs(&self) -> impl Iterator<Item = &Expr> {
        std::iter::once(&self.mass)
            .chain(&self.first)
            .chain(self.inertia_o.iter().flatten())
    }

    /// Two bodies rigidly joined in the same frame (a link and its payload): m, h and
    /// I_O add; the COM shown is h/m (the first body's COM when the sum has no mass).
    pub fn plus(&self, o: &SymBody) -> SymBody {
        let mass = &self.mass + &o.mass;
        let first: V3 = std::array::from_fn(|k| &self.first[k] + &o.first[k]);
        let inertia_o: M3 = std::array::from_fn(|a| {
            std::array::from_fn(|b| &self.inertia_o[a][b] + &o.inertia_o[a][b])
        });
        let (com, com_den) = if mass.is_zero() {
            (self.com.clone(), self.com_den.clone())
        } else {
            let c: [RatFun; 3] = std::array::from_fn(|k| {
                RatFun::new(first[k].clone(), mass.clone()).expect("the mass is non-zero")
            });
            common_denominator(&c)
        };
        SymBody {
            mass,
            first,
            inertia_o,
            com,
            com_den,
        }
    }
}

/// `c_k = n_k / d` with one denominator d (1 when every c_k is a polynomial).
fn common_denominator(c: &[RatFun; 3]) -> (V3, Expr) {
    if let (Some(x), Some(y), Some(z)) = (c[0].as_expr(), c[1].as_expr(), c[2].as_expr()) {
        return ([x.clone(), y.clone(), z.clone()], Expr::one());
    }
    let mut d = Expr::one();
    for r in c {
        if crate::symbolic::ratfun::exact_div(&d, &r.den).is_none() {
            d = &d * &r.den;
        }
    }
    let n = std::array::from_fn(|k| {
        let f = crate::symbolic::ratfun::exact_div(&d, &c[k].den).expect("d is a multiple");
        &c[k].num * &f
    });
    (n, d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::grammar::parse;
    use crate::symbolic::{to_ratfun, Symbols};

    fn rf(s: &str) -> RatFun {
        to_ratfun(&parse(s).unwrap(), &Symbols::default()).unwrap()
    }

    fn zero3() -> [[RatFun; 3]; 3] {
        std::array::from_fn(|_| std::array::from_fn(|_| rf("0")))
    }

    fn planar(mass: &str, com: &str, izz: &str) -> Result<SymBody, BodyError> {
        let mut i = zero3();
        i[2][2] = rf(izz);
        SymBody::from_com(
            &rf(mass),
            &[rf(com), rf("0"), rf("0")],
            &i,
            true,
            &Budget::new("test", 1_000_000),
        )
    }

    /// A link (m, COM at l/2, I = m l²/12) and a point payload mp at its tip, joined,
    /// equal the lumped body: m + mp, h = m l/2 + mp l, I_O = m l²/3 + mp l².
    #[test]
    fn a_payload_adds_mass_first_moment_and_origin_inertia() {
        let link = planar("m", "l/2", "m*l^2/12").unwrap();
        let tip = planar("mp", "l", "0").unwrap();
        let b = link.plus(&tip);
        assert_eq!(b.mass, rf("m + mp").num);
        assert_eq!(b.first[0], rf("m*l/2 + mp*l").num);
        assert_eq!(b.inertia_o[2][2], rf("m*l^2/3 + mp*l^2").num);
        // The COM shown is h/m.
        assert_eq!(b.com_den, rf("m + mp").num);
        // Given as one body with the rational COM, the first moment cancels; the
        // origin inertia would be rational unless the barycentric inertia cancels it.
        let lumped = planar("m + mp", "(m*l/2 + mp*l)/(m + mp)", "0");
        assert!(matches!(lumped, Err(BodyError::Inertia(_))));
        let by_origin = planar("m", "h/m", "J - h^2/m").unwrap();
        assert_eq!(by_origin.first[0], rf("h").num);
        assert_eq!(by_origin.inertia_o[2][2], rf("J").num);
    }
}
