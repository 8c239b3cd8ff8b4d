//! From the project's one expression grammar ([`super::grammar::Ast`]) into the
//! canonical [`Expr`] (and [`RatFun`]).
//!
//! Owns the naming convention and the exactness rules:
//! - `q1`, `qd1`, `qdd1` are joint position/velocity/acceleration 1; names listed in
//!   [`Symbols::free`] are free polynomial variables; every other name is a parameter;
//! - decimal literals are read exactly from their text (`0.1` = 1/10);
//! - `sqrt` of a rational constant is exact (√(8/9) = 2√2/3);
//! - `cos`/`sin` arguments must be an integer combination of joint angles plus a
//!   constant; offsets that are multiples of π/12 are exact (cos(q1 + π/2) = −sin q1);
//!   any other constant (cos(0.3), asin(0.5), a bare π outside cos/sin) becomes the
//!   exact rational of its f64 value;
//! - division by a non-constant, sqrt of a symbol: an error ([`to_ratfun`] accepts
//!   division); cos of a parameter is an error unless [`Symbols::angle_symbols`] makes
//!   parameters angles.

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, ToPrimitive, Zero};
use std::collections::{BTreeMap, BTreeSet};

use super::expr::{Expr, Var};
use super::grammar::{echo, parse, Ast};
use super::number::{Angle, Number};
use super::ratfun::RatFun;
use super::SymbolicError;

/// How names are read.
#[derive(Clone, Debug, Default)]
pub struct Symbols {
    /// Names that are free polynomial variables (e.g. `s` of Laplace).
    pub free: BTreeSet<String>,
    /// When set, the only parameter names accepted (others are an error).
    pub params: Option<BTreeSet<String>>,
    /// When set, `revolute[i - 1]` tells whether joint i is revolute: joint indices
    /// beyond its length and cos/sin of a prismatic joint variable are errors.
    pub revolute: Option<Vec<bool>>,
    /// When true, a parameter may be an angle inside cos/sin (`cos(q2 + alpha)`, an
    /// angle symbol of the ring, see [`Var::angle_index`]); otherwise only joint angles
    /// may (the solvers' inputs, whose analyses sample joint angles).
    pub angle_symbols: bool,
}

impl Symbols {
    /// Reads `name` as a variable.
    pub fn var(&self, name: &str) -> Result<Var, SymbolicError> {
        let joint = |prefix: &str| -> Option<u16> {
            let digits = name.strip_prefix(prefix)?;
            if digits.is_empty()
                || digits.starts_with('0')
                || !digits.bytes().all(|b| b.is_ascii_digit())
            {
                return None;
            }
            digits.parse().ok()
        };
        let checked = |i: u16, v: Var| -> Result<Var, SymbolicError> {
            match &self.revolute {
                Some(r) if i as usize > r.len() => Err(SymbolicError::new(format!(
                    "`{name}`: the robot has {} joints",
                    r.len()
                ))),
                _ => Ok(v),
            }
        };
        if let Some(i) = joint("qdd") {
            return checked(i, Var::qdd(i));
        }
        if let Some(i) = joint("qd") {
            return checked(i, Var::qd(i));
        }
        if let Some(i) = joint("q") {
            return checked(i, Var::q(i));
        }
        if self.free.contains(name) {
            return Ok(Var::free(name));
        }
        match &self.params {
            Some(p) if !p.contains(name) => Err(SymbolicError::new(format!(
                "unknown symbol `{name}` (declared: {})",
                p.iter().cloned().collect::<Vec<_>>().join(", ")
            ))),
            _ => Ok(Var::param(name)),
        }
    }
}

/// Parses `text` with the project grammar and converts it ([`to_expr`]).
pub fn parse_expr(text: &str, symbols: &Symbols) -> Result<Expr, SymbolicError> {
    let ast = parse(text).map_err(|e| SymbolicError::new(format!("`{}`: {e}", echo(text))))?;
    to_expr(&ast, symbols)
}

/// Converts an [`Ast`] into canonical form (rules in the module header).
pub fn to_expr(ast: &Ast, sy: &Symbols) -> Result<Expr, SymbolicError> {
    Ok(match ast {
        Ast::Num(_, text) => Expr::constant(Number::rational(decimal(text)?)),
        Ast::Pi => Expr::constant(Number::from_f64(std::f64::consts::PI)?),
        Ast::Sym(name) => Expr::var(sy.var(name)?),
        Ast::Neg(a) => -to_expr(a, sy)?,
        Ast::Add(a, b) => to_expr(a, sy)? + to_expr(b, sy)?,
        Ast::Sub(a, b) => to_expr(a, sy)? - to_expr(b, sy)?,
        Ast::Mul(a, b) => product_fits(to_expr(a, sy)?, to_expr(b, sy)?)?,
        Ast::Div(a, b) => {
            let den = to_expr(b, sy)?;
            let Some(c) = den.as_constant() else {
                return Err(SymbolicError::new(format!(
                    "division by the non-constant `{}` (use a rational function)",
                    super::print::to_infix(&den)
                )));
            };
            to_expr(a, sy)?.scale(&c.inv()?)
        }
        Ast::Pow(a, b) => {
            let base = to_expr(a, sy)?;
            match integer_exponent(b, sy)? {
                n if n >= 0 => {
                    expansion_fits(base.len(), n)?;
                    base.powi(n as u32)
                }
                n => match base.as_constant() {
                    Some(c) => Expr::constant(c.inv()?.powi(n.unsigned_abs() as u32)),
                    None => {
                        return Err(SymbolicError::new(
                            "negative power of a non-constant (use a rational function)",
                        ))
                    }
                },
            }
        }
        Ast::Call(f, args) => call(f, args, sy)?,
    })
}

/// Converts an [`Ast`] into a rational function: like [`to_expr`], plus division and
/// negative powers of non-constants.
/// Every intermediate result keeps at most [`MAX_EXPANSION_TERMS`] terms in its
/// numerator and denominator (a sum of fractions multiplies denominators).
pub fn to_ratfun(ast: &Ast, sy: &Symbols) -> Result<RatFun, SymbolicError> {
    let r = match ast {
        Ast::Neg(a) => -&to_ratfun(a, sy)?,
        Ast::Add(a, b) => &to_ratfun(a, sy)? + &to_ratfun(b, sy)?,
        Ast::Sub(a, b) => &to_ratfun(a, sy)? - &to_ratfun(b, sy)?,
        Ast::Mul(a, b) => &to_ratfun(a, sy)? * &to_ratfun(b, sy)?,
        Ast::Div(a, b) => to_ratfun(a, sy)?.div(&to_ratfun(b, sy)?)?,
        Ast::Pow(a, b) => {
            let base = to_ratfun(a, sy)?;
            let n = integer_exponent(b, sy)?;
            expansion_fits(base.num.len().max(base.den.len()), n)?;
            base.powi(n)?
        }
        _ => RatFun::from(to_expr(ast, sy)?),
    };
    let size = r.num.len().max(r.den.len());
    if size as u128 > MAX_EXPANSION_TERMS {
        return Err(too_many_terms(size as u128));
    }
    Ok(r)
}

/// A constant angle (`pi/4`, `-pi/2 + 0.1`): exact multiples of π plus a rational.
pub fn to_angle(ast: &Ast) -> Result<Angle, SymbolicError> {
    let lin = linear(ast, &Symbols::default())?;
    if !lin.joints.is_empty() {
        return Err(SymbolicError::new(
            "a constant angle cannot contain joint variables",
        ));
    }
    Ok(lin.offset)
}

/// The largest exponent of a sum (a monomial takes any exponent up to 1000).
pub const MAX_SUM_EXPONENT: i64 = 32;
/// The most terms the expansion of a power of a sum may have (bounded by the number of
/// monomials of degree n in k terms, C(n + k − 1, k − 1)).
pub const MAX_EXPANSION_TERMS: u128 = 1000;

/// Refuses powers of sums whose expansion would be huge: `(a + b)^1000` took minutes
/// (and everything downstream multiplies it further).
fn expansion_fits(terms: usize, n: i64) -> Result<(), SymbolicError> {
    if terms <= 1 {
        return Ok(());
    }
    let n = n.unsigned_abs() as u128;
    let k = terms as u128;
    // C(n + k − 1, n), saturating as soon as it passes the limit.
    let mut c: u128 = 1;
    for i in 1..=n.min(k - 1) {
        c = c * (n.max(k - 1) + i) / i;
        if c > MAX_EXPANSION_TERMS {
            break;
        }
    }
    if n as i64 > MAX_SUM_EXPONENT || c > MAX_EXPANSION_TERMS {
        return Err(SymbolicError::new(format!(
            "the power {n} of a sum of {terms} terms expands to too many terms (a sum takes \
             exponents up to {MAX_SUM_EXPONENT} and expansions up to {MAX_EXPANSION_TERMS} terms)"
        )));
    }
    Ok(())
}

/// `a · b`, refused when the expansion would pass [`MAX_EXPANSION_TERMS`] terms: a
/// long chain `(a + b + c + d)*(a + b + c + d)*…` grows like a power.
/// Both factors already fit, so the product costs at most the limit squared.
fn product_fits(a: Expr, b: Expr) -> Result<Expr, SymbolicError> {
    let p = &a * &b;
    if p.len() as u128 > MAX_EXPANSION_TERMS {
        return Err(too_many_terms(p.len() as u128));
    }
    Ok(p)
}

fn too_many_terms(n: u128) -> SymbolicError {
    SymbolicError::new(format!(
        "the product expands to {n} terms or more (expressions expand to at most \
         {MAX_EXPANSION_TERMS} terms)"
    ))
}

fn integer_exponent(b: &Ast, sy: &Symbols) -> Result<i64, SymbolicError> {
    to_expr(b, sy)?
        .as_constant()
        .and_then(|c| c.as_rational().cloned())
        .filter(|q| q.is_integer())
        .and_then(|q| q.to_integer().to_i64())
        .filter(|n| n.abs() <= 1000)
        .ok_or_else(|| SymbolicError::new("exponents must be integer constants (|n| ≤ 1000)"))
}

fn call(f: &str, args: &[Ast], sy: &Symbols) -> Result<Expr, SymbolicError> {
    match f {
        "cos" | "sin" => {
            let lin = linear(&args[0], sy)?;
            harmonic(f == "cos", &lin)
        }
        "sqrt" => {
            let x = to_expr(&args[0], sy)?;
            match x.as_constant().as_ref().and_then(Number::as_rational) {
                Some(q) => Ok(Expr::constant(Number::sqrt_rational(q)?)),
                None if x.is_constant() => Err(SymbolicError::new(
                    "sqrt of an irrational constant has no exact form here",
                )),
                None => Err(SymbolicError::new(format!(
                    "sqrt of the non-constant `{}`",
                    super::print::to_infix(&x)
                ))),
            }
        }
        "tan" => {
            let lin = linear(&args[0], sy)?;
            if !lin.joints.is_empty() {
                return Err(SymbolicError::new("tan of a joint variable (use sin/cos)"));
            }
            Ok(Expr::constant(&lin.offset.sin() * &lin.offset.cos().inv()?))
        }
        _ => {
            let names = args.iter().flat_map(|a| a.symbols()).collect::<Vec<_>>();
            if !names.is_empty() {
                return Err(SymbolicError::new(format!(
                    "`{f}` of the symbol `{}` has no form in the symbolic ring",
                    names[0]
                )));
            }
            let x = Ast::Call(f.to_string(), args.to_vec())
                .eval(&|_| None)
                .map_err(SymbolicError::new)?;
            Ok(Expr::constant(Number::from_f64(x)?))
        }
    }
}

/// A linear angle `Σ c_j q_j + offset`.
struct Linear {
    joints: BTreeMap<u16, BigRational>,
    offset: Angle,
}

impl Linear {
    fn constant(offset: Angle) -> Self {
        Linear {
            joints: BTreeMap::new(),
            offset,
        }
    }

    fn as_rational(&self) -> Option<&BigRational> {
        (self.joints.is_empty() && self.offset.pi.is_zero()).then_some(&self.offset.rest)
    }

    fn scale(mut self, q: &BigRational) -> Self {
        self.joints.values_mut().for_each(|c| *c = &*c * q);
        self.joints.retain(|_, c| !c.is_zero());
        self.offset = Angle {
            pi: &self.offset.pi * q,
            rest: &self.offset.rest * q,
        };
        self
    }

    fn plus(mut self, o: Linear) -> Self {
        for (j, c) in o.joints {
            *self.joints.entry(j).or_insert_with(BigRational::zero) += c;
        }
        self.joints.retain(|_, c| !c.is_zero());
        self.offset = self.offset.plus(&o.offset);
        self
    }
}

fn nonlinear_angle() -> SymbolicError {
    SymbolicError::new(
        "cos/sin arguments must be integer combinations of joint angles plus a constant",
    )
}

/// The argument of cos/sin as Σ k_j θ_j + α; a symbol-free part that is not a plain
/// π-rational (π², asin(0.5), sqrt(2)) becomes the exact rational of its value.
fn linear(ast: &Ast, sy: &Symbols) -> Result<Linear, SymbolicError> {
    let result = match linear_terms(ast, sy) {
        Err(_) if ast.symbols().is_empty() => {
            let c = to_expr(ast, sy)?
                .as_constant()
                .ok_or_else(nonlinear_angle)?;
            let q = match c.as_rational() {
                Some(q) => q.clone(),
                None => BigRational::from_float(c.to_f64()).ok_or_else(nonlinear_angle)?,
            };
            Ok(Linear::constant(Angle::rational(q)))
        }
        r => r,
    }?;
    if !result.offset.to_f64().is_finite() {
        return Err(SymbolicError::new(
            "the constant angle is too large to turn into a rotation (|α| > 1e308 rad)",
        ));
    }
    Ok(result)
}

/// Sums, differences, rational multiples and quotients of angles.
fn linear_terms(ast: &Ast, sy: &Symbols) -> Result<Linear, SymbolicError> {
    match ast {
        Ast::Num(_, text) => Ok(Linear::constant(Angle::rational(decimal(text)?))),
        Ast::Pi => Ok(Linear::constant(Angle::pi_times(1, 1))),
        Ast::Sym(name) => linear_symbol(name, sy),
        Ast::Neg(a) => Ok(linear(a, sy)?.scale(&-BigRational::one())),
        Ast::Add(a, b) => Ok(linear(a, sy)?.plus(linear(b, sy)?)),
        Ast::Sub(a, b) => Ok(linear(a, sy)?.plus(linear(b, sy)?.scale(&-BigRational::one()))),
        Ast::Mul(a, b) => {
            let (la, lb) = (linear(a, sy)?, linear(b, sy)?);
            if let Some(q) = la.as_rational().cloned() {
                Ok(lb.scale(&q))
            } else if let Some(q) = lb.as_rational().cloned() {
                Ok(la.scale(&q))
            } else {
                Err(nonlinear_angle())
            }
        }
        Ast::Div(a, b) => match linear(b, sy)?.as_rational() {
            Some(q) if !q.is_zero() => Ok(linear(a, sy)?.scale(&q.recip())),
            _ => Err(nonlinear_angle()),
        },
        Ast::Pow(..) | Ast::Call(..) => Err(nonlinear_angle()),
    }
}

/// One angle: a revolute joint's θ_j, or a declared angle symbol where they are allowed.
fn linear_symbol(name: &str, sy: &Symbols) -> Result<Linear, SymbolicError> {
    let index = match sy.var(name)?.joint_q() {
        Some(j) => {
            if let Some(false) = sy.revolute.as_ref().map(|r| r[j as usize - 1]) {
                return Err(SymbolicError::new(format!(
                    "cos/sin of `{name}`: joint {j} is prismatic"
                )));
            }
            j
        }
        None if sy.angle_symbols => sy
            .var(name)?
            .angle_index()
            .ok_or_else(|| SymbolicError::new(format!("cos/sin of `{name}`: not an angle")))?,
        None => {
            return Err(SymbolicError::new(format!(
                "cos/sin of `{name}`: only joint angles may appear inside cos/sin"
            )))
        }
    };
    let mut l = Linear::constant(Angle::rational(BigRational::zero()));
    l.joints.insert(index, BigRational::one());
    Ok(l)
}

/// cos(k·θ + α) = cos(k·θ) cos α − sin(k·θ) sin α,
/// sin(k·θ + α) = sin(k·θ) cos α + cos(k·θ) sin α.
fn harmonic(is_cos: bool, lin: &Linear) -> Result<Expr, SymbolicError> {
    let mut pairs = Vec::new();
    for (j, c) in &lin.joints {
        let k = c
            .is_integer()
            .then(|| c.to_integer().to_i32())
            .flatten()
            .ok_or_else(|| {
                SymbolicError::new(format!(
                    "cos/sin of {c}·{}: angles need integer coefficients",
                    Var::of_angle(*j).name()
                ))
            })?;
        pairs.push((*j, k));
    }
    let (c, s) = (Expr::cos(&pairs), Expr::sin(&pairs));
    let a = &lin.offset;
    if a.pi.is_zero() && a.rest.is_zero() {
        return Ok(if is_cos { c } else { s });
    }
    let (ca, sa) = (a.cos(), a.sin());
    Ok(if is_cos {
        c.scale(&ca) - s.scale(&sa)
    } else {
        s.scale(&ca) + c.scale(&sa)
    })
}

/// The exact value of a decimal literal: `0.1` = 1/10, `1e-3` = 1/1000, `.5` = 1/2.
fn decimal(text: &str) -> Result<BigRational, SymbolicError> {
    // Negative TOML numbers reach here as literals with their sign (`-0.145`).
    if let Some(rest) = text.strip_prefix('-') {
        return decimal(rest).map(|q| -q);
    }
    let bad = || SymbolicError::new(format!("`{text}` is not a decimal number"));
    let (mant, exp) = match text.find(['e', 'E']) {
        Some(i) => (&text[..i], text[i + 1..].parse::<i32>().map_err(|_| bad())?),
        None => (text, 0),
    };
    let (int, frac) = mant.split_once('.').unwrap_or((mant, ""));
    let digits = format!("{int}{frac}");
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return Err(bad());
    }
    let n: BigInt = digits.parse().map_err(|_| bad())?;
    let e = exp - frac.len() as i32;
    if e.abs() > 4000 {
        return Err(bad());
    }
    let ten = BigInt::from(10);
    let p = num_traits::pow(ten, e.unsigned_abs() as usize);
    Ok(if e >= 0 {
        BigRational::from_integer(n * p)
    } else {
        BigRational::new(n, p)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::number::rat;

    fn ex(s: &str) -> Expr {
        parse_expr(s, &Symbols::default()).unwrap()
    }

    fn err(s: &str) -> String {
        parse_expr(s, &Symbols::default()).unwrap_err().message
    }

    #[test]
    fn huge_powers_of_sums_are_refused_not_expanded() {
        assert!(err("(a + b)^1000").contains("too many terms"));
        assert!(err("(a + b + c + d)^20").contains("too many terms"));
        let ast = super::super::grammar::parse("((a + b)/(c + d))^-500").unwrap();
        assert!(to_ratfun(&ast, &Symbols::default()).is_err());
        // A monomial takes large exponents; small powers of sums expand.
        assert_eq!(ex("a^1000").len(), 1);
        assert_eq!(ex("(a + b)^32").len(), 33);
        assert_eq!(ex("(a + b + c + d)^12").len(), 455);
    }

    /// Issue 11, item 12: a long chain of products of sums expanded without a cap.
    #[test]
    fn long_product_chains_are_refused_not_expanded() {
        let chain = vec!["(a + b + c + d)"; 40].join("*");
        assert!(err(&chain).contains("expands to"));
        let ast = super::super::grammar::parse(&chain).unwrap();
        assert!(to_ratfun(&ast, &Symbols::default()).is_err());
        assert_eq!(ex(&["(a + b + c + d)"; 12].join("*")).len(), 455);
        // Sums of fractions multiply their denominators.
        let sum = (1..=40)
            .map(|i| format!("1/(a{i} + b{i})"))
            .collect::<Vec<_>>()
            .join(" + ");
        let ast = super::super::grammar::parse(&sum).unwrap();
        assert!(to_ratfun(&ast, &Symbols::default())
            .unwrap_err()
            .message
            .contains("expands to"));
    }

    #[test]
    fn the_deepest_parsable_expression_converts() {
        use crate::symbolic::grammar::{parse, MAX_DEPTH};
        let chain = vec!["m"; MAX_DEPTH].join(" + ");
        assert_eq!(
            ex(&chain),
            Expr::param("m").scale_rational(&rat(MAX_DEPTH as i64, 1))
        );
        let ast = parse(&vec!["m"; MAX_DEPTH].join("*")).unwrap();
        assert_eq!(
            to_ratfun(&ast, &Symbols::default()).unwrap().to_text(),
            format!("m^{MAX_DEPTH}")
        );
    }

    #[test]
    fn decimals_are_exact() {
        assert_eq!(ex("0.1"), Expr::ratio(1, 10));
        assert_eq!(ex("1e-3"), Expr::ratio(1, 1000));
        assert_eq!(ex("2.5E+2"), Expr::int(250));
        assert_eq!(ex(".5"), Expr::ratio(1, 2));
        assert_eq!(ex("0.1 + 0.2"), ex("0.3"));
        let neg = Ast::Num(-0.145, "-0.145".into());
        assert_eq!(
            to_expr(&neg, &Symbols::default()).unwrap(),
            Expr::ratio(-29, 200)
        );
        assert_eq!(decimal("-100.0").unwrap(), rat(-100, 1));
    }

    #[test]
    fn constant_angles_are_exact() {
        assert_eq!(ex("cos(pi/4)^2"), Expr::ratio(1, 2));
        assert_eq!(ex("cos(pi/3)"), Expr::ratio(1, 2));
        assert_eq!(ex("sin(pi/2)"), Expr::one());
        assert_eq!(ex("cos(pi/12)"), ex("(sqrt(6) + sqrt(2))/4"));
        assert_eq!(ex("sqrt(8/9)"), ex("2*sqrt(2)/3"));
        assert_eq!(ex("tan(pi/3)"), ex("sqrt(3)"));
        // Other constants: a rational point of the unit circle.
        assert_eq!(ex("cos(0.3)^2 + sin(0.3)^2"), Expr::one());
        let c = ex("cos(0.3)").as_constant().unwrap().to_f64();
        assert!((c - 0.3f64.cos()).abs() < 1e-16);
        assert!(err("cos(q1 + 10^400)").contains("too large"));
        assert_eq!(
            to_angle(&parse("-pi/2 + 0.1").unwrap()).unwrap(),
            Angle {
                pi: rat(-1, 2),
                rest: rat(1, 10)
            }
        );
    }

    #[test]
    fn angle_offsets_expand() {
        assert_eq!(ex("cos(q1 + pi/2)"), -Expr::sin(&[(1, 1)]));
        assert_eq!(ex("sin(q1 - pi)"), -Expr::sin(&[(1, 1)]));
        assert_eq!(ex("cos(2*q1 - q3 + pi)"), -Expr::cos(&[(1, 2), (3, -1)]));
        assert_eq!(ex("cos(q1)^2 + sin(q1)^2"), Expr::one());
        assert_eq!(ex("sin(-(q2 + q1))"), -Expr::sin(&[(1, 1), (2, 1)]));
        assert_eq!(ex("cos(q2 + q4 - q4)"), Expr::cos(&[(2, 1)]));
    }

    #[test]
    fn names_map_to_variables() {
        assert_eq!(ex("qd2"), Expr::qd(2));
        assert_eq!(ex("qdd10"), Expr::qdd(10));
        assert_eq!(ex("q3^2").diff(Var::q(3)), &Expr::int(2) * &Expr::q(3));
        assert_eq!(ex("K_P1"), Expr::param("K_P1"));
        assert_eq!(ex("q0"), Expr::param("q0"));
        let sy = Symbols {
            free: ["s".to_string()].into(),
            params: Some(["m".to_string()].into()),
            revolute: Some(vec![true, false]),
            angle_symbols: false,
        };
        assert_eq!(
            parse_expr("m*s", &sy).unwrap(),
            &Expr::param("m") * &Expr::var(Var::free("s"))
        );
        assert!(parse_expr("m2", &sy)
            .unwrap_err()
            .message
            .contains("unknown symbol `m2`"));
        assert!(parse_expr("cos(q2)", &sy)
            .unwrap_err()
            .message
            .contains("prismatic"));
        assert!(parse_expr("q3", &sy)
            .unwrap_err()
            .message
            .contains("2 joints"));
    }

    #[test]
    fn inexact_operations_are_errors() {
        assert!(err("1/q1").contains("non-constant"));
        assert!(err("sqrt(m)").contains("non-constant"));
        assert!(err("cos(m)").contains("only joint angles"));
        assert!(err("cos(q1/2)").contains("integer coefficients"));
        assert!(err("cos(q1*q2)").contains("integer combinations"));
        assert!(err("exp(q1)").contains("`exp`"));
        assert!(err("q1^0.5").contains("exponents"));
        assert!(err("1/(q1 - q1)").contains("division by zero"));
    }

    #[test]
    fn rational_functions_accept_division() {
        let sy = Symbols::default();
        let r = to_ratfun(&parse("m3*dc3/(m3 + m4)").unwrap(), &sy).unwrap();
        assert_eq!(r.den, ex("m3 + m4"));
        let one = to_ratfun(&parse("(m3 + m4)/(2*m3 + 2*m4)").unwrap(), &sy).unwrap();
        assert_eq!(one, RatFun::from(Expr::ratio(1, 2)));
    }
}
