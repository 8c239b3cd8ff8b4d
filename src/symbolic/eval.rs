//! Exact substitution and evaluation, and compiled fast f64 evaluation.
//!
//! Owns `Expr::subst`, `Expr::subst_angle`, `Expr::eval_exact` and [`Compiled`]: an
//! expression flattened into index arrays, terms grouped by frequency so each distinct
//! `cos/sin(k·θ)` costs one `sin_cos` per evaluation.

use std::collections::{BTreeMap, HashMap};
use std::ops::Range;

use super::expr::{Expr, Freq, Harmonic, Monomial, Var};
use super::number::{Angle, Number};
use super::ratfun::RatFun;
use super::SymbolicError;

impl Expr {
    /// `e[v := by]` for a polynomial occurrence of v: Σ c · m/v^p · by^p.
    /// An error when v is an angle (q_j or an angle symbol) that also appears inside a
    /// harmonic (use [`Expr::subst_angle`]).
    pub fn subst(&self, v: Var, by: &Expr) -> Result<Expr, SymbolicError> {
        if let Some(j) = v.angle_index() {
            if self
                .terms()
                .any(|((_, h), _)| h.freq().is_some_and(|k| k.coeff(j) != 0))
            {
                return Err(SymbolicError::new(format!(
                    "{} appears inside cos/sin: substitute a constant angle instead",
                    v.name()
                )));
            }
        }
        let mut powers = vec![Expr::one()];
        let mut out = Expr::zero();
        for ((m, h), c) in self.terms() {
            let p = m.power(v) as usize;
            if p == 0 {
                out.add_term((m.clone(), h.clone()), c.clone());
                continue;
            }
            while powers.len() <= p {
                let next = powers.last().unwrap() * by;
                powers.push(next);
            }
            let (_, rest) = m.partition(|x| x == v);
            let t = Expr::term(c.clone(), rest, h.clone());
            out += &(&t * &powers[p]);
        }
        Ok(out)
    }

    /// `e[θ_j := α]` for a constant angle α, everywhere the angle of index j (q_j or an
    /// angle symbol, [`Var::of_angle`]) appears. Inside harmonics
    /// with k·θ = k'·θ' + k_j q_j:
    /// cos(k·θ) = cos(k'·θ') cos(k_j α) − sin(k'·θ') sin(k_j α),
    /// sin(k·θ) = sin(k'·θ') cos(k_j α) + cos(k'·θ') sin(k_j α),
    /// exact when k_j α is a multiple of π/12. A polynomial occurrence of q_j takes
    /// [`Angle::value`] (exact when α has no π part).
    pub fn subst_angle(&self, j: u16, alpha: &Angle) -> Expr {
        let v = Var::of_angle(j);
        let mut out = Expr::zero();
        let value = alpha.value();
        for ((m, h), c) in self.terms() {
            let p = m.power(v);
            let (m, c) = if p > 0 {
                (m.partition(|x| x == v).1, c * &value.powi(p))
            } else {
                (m.clone(), c.clone())
            };
            let kj = h.freq().map_or(0, |k| k.coeff(j));
            if kj == 0 {
                out.add_term((m, h.clone()), c);
                continue;
            }
            let k = h.freq().unwrap();
            let rest: Vec<_> = k.pairs().iter().copied().filter(|p| p.0 != j).collect();
            let beta = alpha.times(kj as i64);
            let (cb, sb) = (beta.cos(), beta.sin());
            let (cr, sr) = (Expr::cos(&rest), Expr::sin(&rest));
            let e = match h {
                Harmonic::Cos(_) => cr.scale(&cb) - sr.scale(&sb),
                Harmonic::Sin(_) => sr.scale(&cb) + cr.scale(&sb),
                Harmonic::One => unreachable!(),
            };
            out += &e.mul_monomial(&m).scale(&c);
        }
        out
    }

    /// The exact value with every variable given: `poly(x)` for polynomial variables
    /// (for q_j, falling back to `angle(j)`), `angle(j)` for the joint angles inside
    /// harmonics (for an angle symbol, falling back to its rational `poly` value). Exact as long as each harmonic's combined angle is a multiple of π/12
    /// (otherwise its cos/sin is the rational of the f64 value, see [`Angle::cos`]).
    pub fn eval_exact(
        &self,
        poly: &dyn Fn(Var) -> Option<Number>,
        angle: &dyn Fn(u16) -> Option<Angle>,
    ) -> Result<Number, SymbolicError> {
        let missing = |v: Var| SymbolicError::new(format!("no value for `{}`", v.name()));
        let mut cache: HashMap<Var, Number> = HashMap::new();
        let mut value = |v: Var| -> Result<Number, SymbolicError> {
            if let Some(x) = cache.get(&v) {
                return Ok(x.clone());
            }
            let x = poly(v)
                .or_else(|| v.joint_q().and_then(angle).map(|a| a.value()))
                .ok_or_else(|| missing(v))?;
            cache.insert(v, x.clone());
            Ok(x)
        };
        let mut total = Number::zero();
        for ((m, h), c) in self.terms() {
            let mut t = c.clone();
            for &(v, e) in m.factors() {
                t = &t * &value(v)?.powi(e);
            }
            if let Some(k) = h.freq() {
                let mut a = Angle::pi_times(0, 1);
                for &(j, kj) in k.pairs() {
                    let aj = angle(j)
                        .or_else(|| symbol_angle(poly, j))
                        .ok_or_else(|| missing(Var::of_angle(j)))?;
                    a = a.plus(&aj.times(kj as i64));
                }
                let hv = if matches!(h, Harmonic::Cos(_)) {
                    a.cos()
                } else {
                    a.sin()
                };
                t = &t * &hv;
            }
            total = &total + &t;
        }
        Ok(total)
    }
}

/// The value of the angle symbol of index j as an [`Angle`] (rational when exact, the
/// rational of its f64 value otherwise); None for a joint or a symbol without value.
fn symbol_angle(poly: &dyn Fn(Var) -> Option<Number>, j: u16) -> Option<Angle> {
    if !super::expr::is_symbol_angle(j) {
        return None;
    }
    let x = poly(Var::of_angle(j))?;
    let q = match x.as_rational() {
        Some(q) => q.clone(),
        None => num_rational::BigRational::from_float(x.to_f64())?,
    };
    Some(Angle::rational(q))
}

/// An expression compiled for fast f64 evaluation at `x[i]` = value of `vars[i]`.
#[derive(Clone, Debug)]
pub struct Compiled {
    n_inputs: usize,
    groups: Vec<Group>,
    terms: Vec<Term>,
    factors: Vec<(u32, i32)>,
    angles: Vec<(u32, f64)>,
}

#[derive(Clone, Debug)]
struct Group {
    /// θ = Σ k x[i] over `angles[angle]` (empty: the constant harmonic).
    angle: Range<usize>,
    terms: Range<usize>,
}

#[derive(Clone, Debug)]
struct Term {
    coef: f64,
    /// 0: 1, 1: cos θ, 2: sin θ.
    kind: u8,
    factors: Range<usize>,
}

/// The position of each input variable.
fn input_index(vars: &[Var]) -> HashMap<Var, u32> {
    vars.iter()
        .enumerate()
        .map(|(i, v)| (*v, i as u32))
        .collect()
}

/// The position of `v` among the inputs, or an error naming it.
fn input(index: &HashMap<Var, u32>, v: Var) -> Result<u32, SymbolicError> {
    index.get(&v).copied().ok_or_else(|| {
        SymbolicError::new(format!("compile: `{}` is not among the inputs", v.name()))
    })
}

/// The terms `(monomial, 0: 1 | 1: cos | 2: sin, coefficient)` of `e` grouped by
/// frequency, in frequency order.
type ByFreq<'e> = BTreeMap<Option<&'e Freq>, Vec<(&'e Monomial, u8, &'e Number)>>;

fn by_frequency(e: &Expr) -> ByFreq<'_> {
    let mut by_freq: ByFreq = BTreeMap::new();
    for ((m, h), c) in e.terms() {
        let kind = match h {
            Harmonic::One => 0,
            Harmonic::Cos(_) => 1,
            Harmonic::Sin(_) => 2,
        };
        by_freq.entry(h.freq()).or_default().push((m, kind, c));
    }
    by_freq
}

/// Compiles `e` for evaluation with inputs ordered as `vars`; every variable of `e`
/// (angles inside harmonics as [`Var::of_angle`]: q_j or the angle symbol) must be listed.
pub fn compile(e: &Expr, vars: &[Var]) -> Result<Compiled, SymbolicError> {
    let index = input_index(vars);
    let idx = |v: Var| input(&index, v);
    let by_freq = by_frequency(e);
    let mut out = Compiled {
        n_inputs: vars.len(),
        groups: Vec::new(),
        terms: Vec::new(),
        factors: Vec::new(),
        angles: Vec::new(),
    };
    for (k, terms) in by_freq {
        let a0 = out.angles.len();
        if let Some(k) = k {
            for &(j, kj) in k.pairs() {
                out.angles.push((idx(Var::of_angle(j))?, kj as f64));
            }
        }
        let t0 = out.terms.len();
        for (m, kind, c) in terms {
            let f0 = out.factors.len();
            for &(v, p) in m.factors() {
                out.factors.push((idx(v)?, p as i32));
            }
            out.terms.push(Term {
                coef: c.to_f64(),
                kind,
                factors: f0..out.factors.len(),
            });
        }
        out.groups.push(Group {
            angle: a0..out.angles.len(),
            terms: t0..out.terms.len(),
        });
    }
    Ok(out)
}

impl Compiled {
    /// Σ c · Π x_i^e_i · (1 | cos θ | sin θ).
    ///
    /// # Panics
    /// When `x` is shorter than the input list.
    pub fn eval(&self, x: &[f64]) -> f64 {
        assert!(x.len() >= self.n_inputs, "Compiled::eval: too few inputs");
        let mut total = 0.0;
        for g in &self.groups {
            let theta: f64 = self.angles[g.angle.clone()]
                .iter()
                .map(|&(i, k)| k * x[i as usize])
                .sum();
            let (s, c) = if g.angle.is_empty() {
                (0.0, 1.0)
            } else {
                theta.sin_cos()
            };
            for t in &self.terms[g.terms.clone()] {
                let mut p = t.coef;
                for &(i, e) in &self.factors[t.factors.clone()] {
                    p *= x[i as usize].powi(e);
                }
                total += match t.kind {
                    0 => p,
                    1 => p * c,
                    _ => p * s,
                };
            }
        }
        total
    }
}

/// Several expressions compiled together for fast f64 evaluation: every distinct
/// frequency k·θ of all of them gets one `sin_cos` per evaluation (g(q) and its
/// Jacobian share most of theirs), then each output sums its terms.
///
/// Flattened: the harmonic values of a point are one array `[1, cos θ_0, sin θ_0,
/// cos θ_1, …]` ([`CompiledSet::harmonics`]), and each term is its coefficient, the
/// slot of its harmonic in that array and its factors, so an output is one loop
/// `Σ_t c_t Π x_i^e_i · h[slot_t]` over its terms in the order of [`Compiled::eval`]
/// (the same products and sums, bit for bit: `p · 1 = p`).
#[derive(Clone, Debug)]
pub struct CompiledSet {
    n_inputs: usize,
    /// θ_f = Σ k x[i] over `angles[freqs[f]]`.
    freqs: Vec<Range<usize>>,
    angles: Vec<(u32, f64)>,
    /// Output o sums the terms `ends[o]..ends[o + 1]` (`ends[0] = 0`).
    ends: Vec<usize>,
    coefs: Vec<f64>,
    /// The slot of each term's harmonic: 0 for 1, 1 + 2f for cos θ_f, 2 + 2f for sin θ_f.
    slots: Vec<u32>,
    /// Term t's factors are `factors[factor_ends[t]..factor_ends[t + 1]]` (empty
    /// `factors`: no term has any, and `factor_ends` is not kept).
    factor_ends: Vec<u32>,
    factors: Vec<(u32, i32)>,
}

/// Compiles every expression of `es` with inputs ordered as `vars` (see [`compile`]).
pub fn compile_set(es: &[Expr], vars: &[Var]) -> Result<CompiledSet, SymbolicError> {
    let index = input_index(vars);
    let idx = |v: Var| input(&index, v);
    let mut out = CompiledSet {
        n_inputs: vars.len(),
        freqs: Vec::new(),
        angles: Vec::new(),
        ends: vec![0],
        coefs: Vec::new(),
        slots: Vec::new(),
        factor_ends: vec![0],
        factors: Vec::new(),
    };
    let mut slots: HashMap<&Freq, usize> = HashMap::new();
    for e in es {
        for (k, terms) in by_frequency(e) {
            let f = match k {
                None => None,
                Some(k) => Some(match slots.get(k) {
                    Some(&f) => f,
                    None => {
                        let a0 = out.angles.len();
                        for &(j, kj) in k.pairs() {
                            out.angles.push((idx(Var::of_angle(j))?, kj as f64));
                        }
                        out.freqs.push(a0..out.angles.len());
                        slots.insert(k, out.freqs.len() - 1);
                        out.freqs.len() - 1
                    }
                }),
            };
            for (m, kind, c) in terms {
                for &(v, p) in m.factors() {
                    out.factors.push((idx(v)?, p as i32));
                }
                out.factor_ends.push(out.factors.len() as u32);
                out.coefs.push(c.to_f64());
                out.slots.push(f.map_or(0, |f| 2 * f as u32 + kind as u32));
            }
        }
        out.ends.push(out.coefs.len());
    }
    if out.factors.is_empty() {
        out.factor_ends = Vec::new();
    }
    Ok(out)
}

impl CompiledSet {
    /// The number of outputs.
    pub fn len(&self) -> usize {
        self.ends.len() - 1
    }

    /// No outputs.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every output at `x`, in the order compiled.
    ///
    /// # Panics
    /// When `x` is shorter than the input list.
    pub fn eval(&self, x: &[f64]) -> Vec<f64> {
        let mut h = Vec::new();
        self.harmonics(x, &mut h);
        let mut out = Vec::with_capacity(self.len());
        self.eval_outputs(x, &h, 0..self.len(), &mut out);
        out
    }

    /// The harmonic values at `x` into `h`: `[1, cos θ_0, sin θ_0, cos θ_1, …]`, one
    /// `sin_cos` per distinct frequency.
    ///
    /// # Panics
    /// When `x` is shorter than the input list.
    pub fn harmonics(&self, x: &[f64], h: &mut Vec<f64>) {
        assert!(
            x.len() >= self.n_inputs,
            "CompiledSet::eval: too few inputs"
        );
        h.clear();
        h.push(1.0);
        for r in &self.freqs {
            let theta: f64 = self.angles[r.clone()]
                .iter()
                .map(|&(i, k)| k * x[i as usize])
                .sum();
            let (s, c) = theta.sin_cos();
            h.push(c);
            h.push(s);
        }
    }

    /// The outputs `which` at `x` appended to `out`, with `h` the harmonic values at
    /// `x` ([`CompiledSet::harmonics`]): each the sum of its terms in order.
    ///
    /// # Panics
    /// When `x` is shorter than the input list or `h` is not of this set.
    pub fn eval_outputs(&self, x: &[f64], h: &[f64], which: Range<usize>, out: &mut Vec<f64>) {
        assert!(x.len() >= self.n_inputs && h.len() == 1 + 2 * self.freqs.len());
        for o in which {
            let ts = self.ends[o]..self.ends[o + 1];
            let mut total = 0.0;
            if self.factors.is_empty() {
                for (c, s) in self.coefs[ts.clone()].iter().zip(&self.slots[ts]) {
                    total += c * h[*s as usize];
                }
            } else {
                for t in ts {
                    let mut p = self.coefs[t];
                    let fs = self.factor_ends[t] as usize..self.factor_ends[t + 1] as usize;
                    for &(i, e) in &self.factors[fs] {
                        p *= x[i as usize].powi(e);
                    }
                    total += p * h[self.slots[t] as usize];
                }
            }
            out.push(total);
        }
    }
}

/// A rational function compiled for fast f64 evaluation.
#[derive(Clone, Debug)]
pub struct CompiledRatFun {
    num: Compiled,
    den: Compiled,
}

impl RatFun {
    /// Compiles `num/den` with inputs ordered as `vars` (see [`compile`]).
    pub fn compile(&self, vars: &[Var]) -> Result<CompiledRatFun, SymbolicError> {
        Ok(CompiledRatFun {
            num: compile(&self.num, vars)?,
            den: compile(&self.den, vars)?,
        })
    }
}

impl CompiledRatFun {
    /// num(x) / den(x).
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.num.eval(x) / self.den.eval(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::convert::{parse_expr, Symbols};
    use crate::symbolic::number::rat;

    fn ex(s: &str) -> Expr {
        parse_expr(s, &Symbols::default()).unwrap()
    }

    #[test]
    fn substitution_of_polynomial_variables() {
        let e = ex("m*q3^2 + q3*cos(q1)");
        let r = e.subst(Var::q(3), &ex("a + 1")).unwrap();
        assert_eq!(r, ex("m*(a + 1)^2 + (a + 1)*cos(q1)"));
        assert!(e.subst(Var::q(1), &ex("2")).is_err());
    }

    #[test]
    fn substitution_of_angles_is_exact_when_special() {
        let e = ex("cos(q1 + q2) + q1*sin(2*q1)");
        let r = e.subst_angle(1, &Angle::pi_times(1, 4));
        // cos(q2 + π/4) = (√2/2)(cos q2 − sin q2); sin(π/2) = 1; q1 → f64 of π/4
        let want = &ex("sqrt(2)/2*(cos(q2) - sin(q2))")
            + &Expr::constant(Number::from_f64(std::f64::consts::FRAC_PI_4).unwrap());
        assert_eq!(r, want);
        let r = ex("q1*cos(q1)").subst_angle(1, &Angle::rational(rat(0, 1)));
        assert_eq!(r, Expr::zero());
    }

    #[test]
    fn exact_and_compiled_evaluation_agree() {
        let e = ex("a*q3^2*cos(q1 - q2) + sqrt(2)*qd1*sin(q2) - 1/3");
        let poly = |v: Var| match v.name().as_str() {
            "a" => Some(Number::ratio(3, 2)),
            "q3" => Some(Number::ratio(1, 5)),
            "qd1" => Some(Number::int(2)),
            _ => None,
        };
        let angle = |j: u16| match j {
            1 => Some(Angle::pi_times(1, 3)),
            2 => Some(Angle::pi_times(1, 6)),
            _ => None,
        };
        // 3/2 · 1/25 · cos(π/6) + √2 · 2 · 1/2 − 1/3
        let exact = e.eval_exact(&poly, &angle).unwrap();
        assert_eq!(
            exact,
            ex("3/50*sqrt(3)/2 + sqrt(2) - 1/3").as_constant().unwrap()
        );
        let vars = [Var::param("a"), Var::q(3), Var::qd(1), Var::q(1), Var::q(2)];
        let c = compile(&e, &vars).unwrap();
        let x = [
            1.5,
            0.2,
            2.0,
            std::f64::consts::FRAC_PI_3,
            std::f64::consts::FRAC_PI_6,
        ];
        assert!((c.eval(&x) - exact.to_f64()).abs() < 1e-14);
        assert!(compile(&e, &vars[..2]).is_err());
        assert!(e
            .eval_exact(&|_| None, &angle)
            .unwrap_err()
            .message
            .contains("no value"));
    }

    /// A pseudo-random expression in q1..q3, qd1 and a: sums of rational or decimal
    /// coefficients × powers × cos/sin of integer combinations of the angles.
    fn random_expr(seed: &mut u64) -> Expr {
        let mut next = |m: u64| {
            *seed ^= *seed << 13;
            *seed ^= *seed >> 7;
            *seed ^= *seed << 17;
            *seed % m
        };
        let mut terms = Vec::new();
        for _ in 0..1 + next(12) {
            let mut t = match next(3) {
                0 => format!("{}/{}", next(19) as i64 - 9, 1 + next(7)),
                1 => format!("{}.{:03}", next(5), next(1000)),
                _ => "-1.25e-3".to_string(),
            };
            for v in ["q1", "q3", "qd1", "a"] {
                if next(4) == 0 {
                    t += &format!("*{v}^{}", 1 + next(3));
                }
            }
            let angle: Vec<String> = (1..=3)
                .map(|j| format!("{}*q{j}", next(5) as i64 - 2))
                .collect();
            match next(3) {
                0 => {}
                1 => t += &format!("*cos({})", angle.join(" + ")),
                _ => t += &format!("*sin({})", angle.join(" + ")),
            }
            terms.push(t);
        }
        ex(&terms.join(" + "))
    }

    /// Σ c Π x^e cos/sin(k·x) term by term from the expression itself, and Σ |term|.
    fn direct(e: &Expr, vars: &[Var], x: &[f64]) -> (f64, f64) {
        let at = |v: Var| x[vars.iter().position(|w| *w == v).unwrap()];
        let (mut total, mut size) = (0.0, 0.0);
        for ((m, h), c) in e.terms() {
            let mut t = c.to_f64();
            for &(v, p) in m.factors() {
                t *= at(v).powi(p as i32);
            }
            if let Some(k) = h.freq() {
                let theta: f64 = k
                    .pairs()
                    .iter()
                    .map(|&(j, kj)| kj as f64 * at(Var::of_angle(j)))
                    .sum();
                t *= if matches!(h, Harmonic::Cos(_)) {
                    theta.cos()
                } else {
                    theta.sin()
                };
            }
            total += t;
            size += t.abs();
        }
        (total, size.max(1e-300))
    }

    /// Each output of a compiled set equals the expression compiled alone, bit for bit
    /// (the same products and sums in the same order), on random expressions and points;
    /// a subset of outputs from shared harmonics equals the same outputs of `eval`.
    #[test]
    fn compiled_sets_evaluate_as_each_expression_alone_bit_for_bit() {
        let vars = [Var::q(1), Var::q(2), Var::q(3), Var::qd(1), Var::param("a")];
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        for case in 0..200 {
            let es: Vec<Expr> = (0..1 + case % 5).map(|_| random_expr(&mut seed)).collect();
            let set = compile_set(&es, &vars).unwrap();
            assert_eq!(set.len(), es.len());
            for p in 0..5 {
                let x: Vec<f64> = (0..5)
                    .map(|i| 0.37 * (case * 5 + p + i) as f64 - 3.1)
                    .collect();
                let all = set.eval(&x);
                for (e, y) in es.iter().zip(&all) {
                    let alone = compile(e, &vars).unwrap().eval(&x);
                    assert_eq!(y.to_bits(), alone.to_bits(), "{e} at {x:?}");
                    let (want, size) = direct(e, &vars, &x);
                    assert!((want - y).abs() <= 1e-12 * size, "{e}: {y} vs {want}");
                }
                let mut h = Vec::new();
                set.harmonics(&x, &mut h);
                let mut tail = Vec::new();
                set.eval_outputs(&x, &h, es.len() / 2..es.len(), &mut tail);
                let bits = |v: &[f64]| v.iter().map(|y| y.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&tail), bits(&all[es.len() / 2..]));
            }
        }
    }
}
