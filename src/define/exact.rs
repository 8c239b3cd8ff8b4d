//! The exact domain: matrices of rational functions of the symbolic core
//! ([`RatFun`] over [`Expr`]: polynomial × harmonic in q, q̇, q̈ and the parameters).
//!
//! Exact rules: `+ − *`, division by a scalar, integer powers, `'`, literals, indices,
//! sin/cos of Σ k_j q_j + α (exact cos α, sin α for multiples of π/12), sqrt and abs of
//! rational constants, det, trace, inv and solve (Cramer over rational functions),
//! minors, null (Gauss–Jordan over rational functions), eye, zeros, ones, diag, skew,
//! grad, jacobian, hessian and subs (the core's exact derivatives and substitutions),
//! and the built-ins a model gives exactly. Anything else is a [`FailKind::NotExact`]
//! failure, on which the evaluator falls back to numbers.

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{Signed, ToPrimitive, Zero};
use std::collections::BTreeMap;

use super::error::{Dims, Fail};
use crate::symbolic::linalg::StageBudget;
use crate::symbolic::{Angle, Expr, Number, RatFun, Var};

/// A matrix of rational functions, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct ExactMatrix {
    pub rows: usize,
    pub cols: usize,
    pub entries: Vec<RatFun>,
}

/// π in the exact domain: the reserved symbol `pi` of the ring (printed `pi`, `\pi`;
/// its number is π wherever the definition is evaluated at the state, see
/// [`super::builtins::number`]), folded into the exact angle inside cos/sin.
pub(crate) fn pi_var() -> Var {
    // Interned once: the interner only grows, so the id stays valid (and `number`
    // asks for it at every variable of a numeric evaluation).
    static PI: std::sync::OnceLock<Var> = std::sync::OnceLock::new();
    *PI.get_or_init(|| Var::param("pi"))
}

pub(crate) fn zero() -> RatFun {
    RatFun::from(Expr::zero())
}

pub(crate) fn constant(q: BigRational) -> RatFun {
    RatFun::from(Expr::constant(Number::rational(q)))
}

impl ExactMatrix {
    pub fn from_fn(rows: usize, cols: usize, mut f: impl FnMut(usize, usize) -> RatFun) -> Self {
        let mut entries = Vec::with_capacity(rows * cols);
        for i in 0..rows {
            for j in 0..cols {
                entries.push(f(i, j));
            }
        }
        ExactMatrix {
            rows,
            cols,
            entries,
        }
    }

    pub fn scalar(x: RatFun) -> Self {
        ExactMatrix {
            rows: 1,
            cols: 1,
            entries: vec![x],
        }
    }

    pub fn dims(&self) -> Dims {
        Dims::new(self.rows, self.cols)
    }

    pub fn at(&self, i: usize, j: usize) -> &RatFun {
        &self.entries[i * self.cols + j]
    }

    /// Rows of entries.
    pub fn to_rows(&self) -> Vec<Vec<RatFun>> {
        (0..self.rows)
            .map(|i| self.entries[i * self.cols..(i + 1) * self.cols].to_vec())
            .collect()
    }

    /// The entries when every denominator is 1 (rows of expressions).
    pub fn polynomial_rows(&self) -> Option<Vec<Vec<Expr>>> {
        self.to_rows()
            .into_iter()
            .map(|r| r.iter().map(|x| x.as_expr().cloned()).collect())
            .collect()
    }

    pub fn transpose(&self) -> Self {
        ExactMatrix::from_fn(self.cols, self.rows, |i, j| self.at(j, i).clone())
    }

    pub(crate) fn map(&self, f: impl FnMut(&RatFun) -> Result<RatFun, Fail>) -> Result<Self, Fail> {
        let entries = self.entries.iter().map(f).collect::<Result<_, _>>()?;
        Ok(ExactMatrix {
            rows: self.rows,
            cols: self.cols,
            entries,
        })
    }

    /// Every variable of every entry.
    pub fn vars(&self) -> std::collections::BTreeSet<Var> {
        self.entries
            .iter()
            .flat_map(|r| r.num.vars().into_iter().chain(r.den.vars()))
            .collect()
    }
}

/// The exact value of a decimal literal: `0.1` = 1/10, `1.5e-3` = 3/2000.
pub(crate) fn decimal(text: &str, pos: usize) -> Result<BigRational, Fail> {
    let bad = || Fail::new(pos, format!("`{text}` is not a decimal number"));
    let (mant, exp) = match text.find(['e', 'E']) {
        Some(i) => (&text[..i], text[i + 1..].parse::<i32>().map_err(|_| bad())?),
        None => (text, 0),
    };
    let (int, frac) = mant.split_once('.').unwrap_or((mant, ""));
    let digits = format!("{int}{frac}");
    let n: BigInt = digits.parse().map_err(|_| bad())?;
    let e = exp - frac.len() as i32;
    if e.abs() > 400 {
        return Err(Fail::not_exact(
            pos,
            format!("`{text}` has an exponent too large to keep exact"),
        ));
    }
    let p = num_traits::pow(BigInt::from(10), e.unsigned_abs() as usize);
    Ok(if e >= 0 {
        BigRational::from_integer(n * p)
    } else {
        BigRational::new(n, p)
    })
}

/// The rational value of a constant rational function.
pub(crate) fn rational(x: &RatFun) -> Option<BigRational> {
    x.as_expr()?.as_constant()?.as_rational().cloned()
}

/// An integer constant (|n| ≤ 1000).
pub(crate) fn small_integer(x: &RatFun) -> Option<i64> {
    rational(x)
        .filter(|q| q.is_integer())
        .and_then(|q| q.to_integer().to_i64())
        .filter(|n| n.abs() <= 1000)
}

/// a · b under the budget.
pub(crate) fn mul(b: &mut StageBudget, x: &RatFun, y: &RatFun, pos: usize) -> Result<RatFun, Fail> {
    if x.is_zero() || y.is_zero() {
        return Ok(zero());
    }
    b.mul_ratfun(x, y).map_err(|e| Fail::new(pos, e.message))
}

/// `a + b` under the budget with `a` taken by value (a running sum): what [`add`]
/// returns, without copying the sum at each term.
pub(crate) fn add_into(
    b: &mut StageBudget,
    x: RatFun,
    y: &RatFun,
    pos: usize,
) -> Result<RatFun, Fail> {
    if x.is_zero() {
        return Ok(y.clone());
    }
    if y.is_zero() {
        return Ok(x);
    }
    b.add_ratfun_into(x, y)
        .map_err(|e| Fail::new(pos, e.message))
}

/// The matrix product.
pub(crate) fn matmul(
    b: &mut StageBudget,
    x: &ExactMatrix,
    y: &ExactMatrix,
    pos: usize,
) -> Result<ExactMatrix, Fail> {
    let mut out = Vec::with_capacity(x.rows * y.cols);
    for i in 0..x.rows {
        for j in 0..y.cols {
            let mut s = zero();
            for k in 0..x.cols {
                let p = mul(b, x.at(i, k), y.at(k, j), pos)?;
                s = if s.is_zero() {
                    p
                } else {
                    add_into(b, s, &p, pos)?
                };
            }
            out.push(s);
        }
    }
    Ok(ExactMatrix {
        rows: x.rows,
        cols: y.cols,
        entries: out,
    })
}

/// `x^n` for an integer n ≥ 0, by repeated squaring under the budget.
pub(crate) fn powi(b: &mut StageBudget, x: &RatFun, n: u32, pos: usize) -> Result<RatFun, Fail> {
    let mut out = RatFun::from(Expr::one());
    let mut base = x.clone();
    let mut k = n;
    while k > 0 {
        if k & 1 == 1 {
            out = mul(b, &out, &base, pos)?;
        }
        k >>= 1;
        if k > 0 {
            base = mul(b, &base, &base, pos)?;
        }
    }
    Ok(out)
}

/// A linear angle `Σ c_j θ_j + α` over joint angles and angle symbols (keys are angle
/// indices, [`Var::angle_index`]).
#[derive(Clone, Debug)]
pub(crate) struct Linear {
    pub joints: BTreeMap<u16, BigRational>,
    pub offset: Angle,
}

impl Linear {
    pub fn constant(offset: Angle) -> Self {
        Linear {
            joints: BTreeMap::new(),
            offset,
        }
    }

    pub fn joint(j: u16) -> Self {
        let mut l = Linear::constant(Angle::rational(BigRational::zero()));
        l.joints.insert(j, BigRational::from_integer(1.into()));
        l
    }

    /// The rational value when there are no joints and no π.
    pub fn as_rational(&self) -> Option<&BigRational> {
        (self.joints.is_empty() && self.offset.pi.is_zero()).then_some(&self.offset.rest)
    }

    pub fn scale(mut self, q: &BigRational) -> Self {
        self.joints.values_mut().for_each(|c| *c = &*c * q);
        self.joints.retain(|_, c| !c.is_zero());
        self.offset = Angle {
            pi: &self.offset.pi * q,
            rest: &self.offset.rest * q,
        };
        self
    }

    pub fn plus(mut self, o: Linear) -> Self {
        for (j, c) in o.joints {
            *self.joints.entry(j).or_insert_with(BigRational::zero) += c;
        }
        self.joints.retain(|_, c| !c.is_zero());
        self.offset = self.offset.plus(&o.offset);
        self
    }

    /// The linear form of an exact value: a constant rational plus rational multiples
    /// of joint angles and declared symbols (no harmonics, no other variables).
    pub fn of(x: &RatFun, revolute: &dyn Fn(u16) -> bool, pos: usize) -> Result<Linear, Fail> {
        let not = || {
            Fail::not_exact(
                pos,
                "cos/sin of something other than Σ k_j q_j + constant has no exact form",
            )
        };
        let e = x.as_expr().ok_or_else(not)?;
        let mut out = Linear::constant(Angle::rational(BigRational::zero()));
        for ((m, h), c) in e.terms() {
            let c = c.as_rational().ok_or_else(not)?.clone();
            if *h != crate::symbolic::Harmonic::One {
                return Err(not());
            }
            match m.factors() {
                [] => out.offset.rest += c,
                [(v, 1)] if *v == pi_var() => out.offset.pi += c,
                [(v, 1)] => match (v.joint_q(), v.angle_index()) {
                    (Some(j), _) if revolute(j) => {
                        out.joints.insert(j, c);
                    }
                    (Some(j), _) => {
                        return Err(Fail::not_exact(
                            pos,
                            format!("cos/sin of q{j}: joint {j} is prismatic"),
                        ))
                    }
                    (None, Some(j)) => {
                        out.joints.insert(j, c);
                    }
                    (None, None) => return Err(not()),
                },
                _ => return Err(not()),
            }
        }
        Ok(out)
    }

    /// cos(k·θ + α) = cos(k·θ) cos α − sin(k·θ) sin α, sin(k·θ + α) = sin(k·θ) cos α
    /// + cos(k·θ) sin α (integer k).
    pub fn harmonic(&self, is_cos: bool, pos: usize) -> Result<Expr, Fail> {
        let mut pairs = Vec::new();
        for (j, c) in &self.joints {
            let k = c
                .is_integer()
                .then(|| c.to_integer().to_i32())
                .flatten()
                .ok_or_else(|| {
                    Fail::not_exact(
                        pos,
                        format!(
                            "cos/sin of {c}·{}: angles need integer coefficients to stay exact",
                            Var::of_angle(*j).name()
                        ),
                    )
                })?;
            pairs.push((*j, k));
        }
        if self.offset.to_f64().abs() > 1e15 {
            return Err(Fail::new(
                pos,
                "the constant angle is too large to turn into a rotation",
            ));
        }
        let (c, s) = (Expr::cos(&pairs), Expr::sin(&pairs));
        let a = &self.offset;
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
}

/// sqrt of a non-negative rational constant, exactly.
pub(crate) fn sqrt(x: &RatFun, pos: usize) -> Result<RatFun, Fail> {
    let Some(q) = rational(x) else {
        return Err(Fail::not_exact(
            pos,
            "sqrt of a non-rational or non-constant value has no exact form",
        ));
    };
    if q.is_negative() {
        return Err(Fail::new(pos, format!("sqrt of the negative number {q}")));
    }
    Number::sqrt_rational(&q)
        .map(|n| RatFun::from(Expr::constant(n)))
        .map_err(|e| Fail::not_exact(pos, e.message))
}

/// abs of a rational constant.
pub(crate) fn abs(x: &RatFun, pos: usize) -> Result<RatFun, Fail> {
    rational(x)
        .map(|q| constant(q.abs()))
        .ok_or_else(|| Fail::not_exact(pos, "abs of a non-constant value has no exact form"))
}

/// sign(x) (−1, 0, 1) or step(x) (1 for x ≥ 0, else 0) of a rational constant; of
/// anything else, no exact form (the numbers at the state take over).
pub(crate) fn jump(is_sign: bool, x: &RatFun, pos: usize) -> Result<RatFun, Fail> {
    let name = if is_sign { "sign" } else { "step" };
    let q = rational(x).ok_or_else(|| {
        Fail::not_exact(
            pos,
            format!("{name}() of a non-constant value is piecewise: it has no exact form"),
        )
    })?;
    let y = match (is_sign, q.is_negative(), q.is_zero()) {
        (true, _, true) => 0,
        (true, true, _) => -1,
        (_, false, _) => 1,
        (false, true, _) => 0,
    };
    Ok(constant(BigRational::from_integer(y.into())))
}

/// min(a, b) or max(a, b) entry by entry, for rational constants.
pub(crate) fn min_max(
    is_min: bool,
    a: &ExactMatrix,
    b: &ExactMatrix,
    pos: usize,
) -> Result<ExactMatrix, Fail> {
    let name = if is_min { "min" } else { "max" };
    let mut out = a.clone();
    for (k, e) in out.entries.iter_mut().enumerate() {
        let (Some(x), Some(y)) = (rational(e), rational(&b.entries[k])) else {
            return Err(Fail::not_exact(
                pos,
                format!("{name}() of non-constant values is piecewise: it has no exact form"),
            ));
        };
        *e = constant(if (x <= y) == is_min { x } else { y });
    }
    Ok(out)
}

/// `e[v := r]` for a rational function r: Σ_k c_k r^k with c_k the coefficients of v^k.
fn subst_expr(
    b: &mut StageBudget,
    e: &Expr,
    v: Var,
    r: &RatFun,
    pos: usize,
) -> Result<RatFun, Fail> {
    let cs = crate::symbolic::linalg::coefficients(e, v);
    let mut out = zero();
    let mut power = RatFun::from(Expr::one());
    for (k, c) in cs.iter().enumerate() {
        if k > 0 {
            power = mul(b, &power, r, pos)?;
        }
        if !c.is_zero() {
            let t = mul(b, &RatFun::from(c.clone()), &power, pos)?;
            out = add_into(b, out, &t, pos)?;
        }
    }
    Ok(out)
}

/// Whether `v` is an angle (a joint or an angle symbol) inside a cos/sin of `e`.
fn in_harmonic_of(e: &Expr, v: Var) -> bool {
    v.angle_index().is_some_and(|j| {
        e.terms()
            .any(|((_, h), _)| h.freq().is_some_and(|k| k.coeff(j) != 0))
    })
}

/// `x[v := value]`: a constant angle for a joint angle inside cos/sin, any rational
/// function for a polynomial occurrence.
pub(crate) fn subs(
    b: &mut StageBudget,
    x: &RatFun,
    v: Var,
    value: Option<&RatFun>,
    angle: Option<&Angle>,
    pos: usize,
) -> Result<RatFun, Fail> {
    let uses = |e: &Expr| e.vars().contains(&v) || in_harmonic_of(e, v);
    if !uses(&x.num) && !uses(&x.den) {
        return Ok(x.clone());
    }
    let no_value = || {
        Fail::not_exact(
            pos,
            format!(
                "subs(f, {}, …): the value has no exact form outside cos/sin",
                v.name()
            ),
        )
    };
    let in_harmonic = |e: &Expr| in_harmonic_of(e, v);
    let (num, den) = if in_harmonic(&x.num) || in_harmonic(&x.den) {
        let (Some(j), Some(a)) = (v.angle_index(), angle) else {
            return Err(Fail::new(pos, format!("subs(f, {}, …) replaces an angle inside cos/sin: the value must be a constant angle (a number or a multiple of pi)", v.name())));
        };
        // θ_j also outside cos/sin (q_j sin q_j): replaced by its exact value first
        // (π stays the exact `pi`), then the harmonics take the constant angle.
        let poly = |e: &Expr| e.terms().any(|((m, _), _)| m.power(v) > 0);
        let x = if poly(&x.num) || poly(&x.den) {
            let value = value.ok_or_else(no_value)?;
            let n = subst_expr(b, &x.num, v, value, pos)?;
            let d = subst_expr(b, &x.den, v, value, pos)?;
            n.div(&d).map_err(|e| Fail::new(pos, e.message))?
        } else {
            x.clone()
        };
        let (num, den) = (x.num.subst_angle(j, a), x.den.subst_angle(j, a));
        (RatFun::from(num), RatFun::from(den))
    } else {
        let value = value.ok_or_else(no_value)?;
        (
            subst_expr(b, &x.num, v, value, pos)?,
            subst_expr(b, &x.den, v, value, pos)?,
        )
    };
    if den.is_zero() {
        return Err(Fail::new(
            pos,
            format!("subs(f, {}, …) makes a denominator zero", v.name()),
        ));
    }
    num.div(&den).map_err(|e| Fail::new(pos, e.message))
}
