//! Property tests of the symbolic core: ring axioms (structural equality), agreement
//! with f64 evaluation (product-to-sum, derivatives, rational functions), the infix
//! round trip, and exact vs compiled evaluation.
//!
//! Tolerances: products and rational functions agree with f64 arithmetic to
//! 1e-12 relative to the absolute-value bound of the terms (Σ |c| Π |x|^e, at least 1);
//! central differences (h = 1e-5) to 1e-6 relative.

use proptest::prelude::*;

use super::convert::{parse_expr, Symbols};
use super::eval::compile;
use super::expr::{Expr, Freq, Harmonic, Monomial, Var};
use super::number::{Angle, Number};
use super::print::to_infix;
use super::ratfun::RatFun;

/// The inputs every random expression may use: parameters a, b; joint 1 (angle and
/// polynomial), joint 2 (angle), prismatic q3, velocities qd1, qd2.
fn inputs() -> Vec<Var> {
    vec![
        Var::param("a"),
        Var::param("b"),
        Var::q(1),
        Var::q(2),
        Var::q(3),
        Var::qd(1),
        Var::qd(2),
    ]
}

fn coef() -> impl Strategy<Value = Number> {
    (-4i64..=4, 1i64..=3, 0u8..4).prop_map(|(n, d, r)| {
        let q = Number::ratio(n, d);
        match r {
            0 => {
                &q * &Number::sqrt_rational(&num_rational::BigRational::from_integer(2.into()))
                    .unwrap()
            }
            1 => {
                &q * &Number::sqrt_rational(&num_rational::BigRational::from_integer(3.into()))
                    .unwrap()
            }
            _ => q,
        }
    })
}

fn term() -> impl Strategy<Value = Expr> {
    let vars = inputs();
    (
        coef(),
        prop::collection::vec((0usize..7, 1u32..=2), 0..3),
        0u8..3,
        prop::collection::vec((1u16..=2, -2i32..=2), 1..3),
    )
        .prop_map(move |(c, fs, kind, ks)| {
            let m = Monomial::from_factors(fs.into_iter().map(|(i, e)| (vars[i], e)));
            let h = match (kind, Freq::new(ks)) {
                (0, _) | (_, None) => Harmonic::One,
                (1, Some((k, _))) => Harmonic::Cos(k),
                (_, Some((k, _))) => Harmonic::Sin(k),
            };
            Expr::term(c, m, h)
        })
}

fn expr() -> impl Strategy<Value = Expr> {
    prop::collection::vec(term(), 0..5)
        .prop_map(|ts| ts.into_iter().fold(Expr::zero(), |acc, t| acc + t))
}

fn point() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(-1.5f64..1.5, 7)
}

fn ev(e: &Expr, x: &[f64]) -> f64 {
    compile(e, &inputs()).unwrap().eval(x)
}

/// Σ |c| Π |x|^e: the scale of rounding errors in evaluating e.
fn bound(e: &Expr, x: &[f64]) -> f64 {
    let vars = inputs();
    e.terms()
        .map(|((m, _), c)| {
            let mut p = c
                .parts()
                .iter()
                .map(|(r, q)| {
                    use num_traits::ToPrimitive;
                    q.to_f64().unwrap().abs() * (*r as f64).sqrt()
                })
                .sum::<f64>();
            for &(v, k) in m.factors() {
                let i = vars.iter().position(|w| *w == v).unwrap();
                p *= x[i].abs().powi(k as i32);
            }
            p
        })
        .sum::<f64>()
        .max(1.0)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn ring_axioms(a in expr(), b in expr(), c in expr()) {
        prop_assert_eq!(&a + &b, &b + &a);
        prop_assert_eq!(&a * &b, &b * &a);
        prop_assert_eq!(&(&a + &b) + &c, &a + &(&b + &c));
        prop_assert_eq!(&(&a * &b) * &c, &a * &(&b * &c));
        prop_assert_eq!(&a * &(&b + &c), &(&a * &b) + &(&a * &c));
        prop_assert!((&a - &a).is_zero());
        prop_assert_eq!(&a * &Expr::one(), a.clone());
        prop_assert_eq!(a.powi(3), &(&a * &a) * &a);
    }

    #[test]
    fn products_agree_with_floating_point(a in expr(), b in expr(), x in point()) {
        let p = &a * &b;
        let tol = 1e-12 * bound(&a, &x) * bound(&b, &x);
        prop_assert!((ev(&p, &x) - ev(&a, &x) * ev(&b, &x)).abs() <= tol);
    }

    #[test]
    fn derivatives_agree_with_finite_differences(a in expr(), x in point(), i in 0usize..7) {
        let v = inputs()[i];
        let d = a.diff(v);
        let h = 1e-5;
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[i] += h;
        xm[i] -= h;
        let fd = (ev(&a, &xp) - ev(&a, &xm)) / (2.0 * h);
        let scale = bound(&a, &x.iter().map(|t| t.abs() + h).collect::<Vec<_>>()) * 50.0;
        prop_assert!((ev(&d, &x) - fd).abs() <= 1e-6 * scale, "{} vs {}", ev(&d, &x), fd);
    }

    #[test]
    fn product_and_chain_rules(a in expr(), b in expr(), i in 0usize..7) {
        let v = inputs()[i];
        prop_assert_eq!((&a * &b).diff(v), &(&a.diff(v) * &b) + &(&a * &b.diff(v)));
        prop_assert_eq!((&a * &b).dt(), &(&a.dt() * &b) + &(&a * &b.dt()));
        prop_assert_eq!((&a + &b).dt(), &a.dt() + &b.dt());
    }

    #[test]
    fn time_derivative_along_a_trajectory(a in expr(), x in point(), w in prop::collection::vec(-1.0f64..1.0, 2)) {
        // q(t) = q0 + qd0 t + w t²/2, qd(t) = qd0 + w t for joints 1, 2; q3 fixed.
        let at = |t: f64| {
            let mut y = x.clone();
            y[2] = x[2] + x[5] * t + 0.5 * w[0] * t * t;
            y[3] = x[3] + x[6] * t + 0.5 * w[1] * t * t;
            y[5] = x[5] + w[0] * t;
            y[6] = x[6] + w[1] * t;
            y
        };
        let a = a.subst(Var::q(3), &Expr::ratio(1, 2)).unwrap();
        let d = a.dt();
        let mut vars = inputs();
        vars.extend([Var::qdd(1), Var::qdd(2)]);
        let mut y = x.clone();
        y.extend(&w);
        let dv = compile(&d, &vars).unwrap().eval(&y);
        let h = 1e-5;
        let fd = (ev(&a, &at(h)) - ev(&a, &at(-h))) / (2.0 * h);
        let scale = bound(&a, &x.iter().map(|t| t.abs() + 1.0).collect::<Vec<_>>()) * 50.0;
        prop_assert!((dv - fd).abs() <= 1e-6 * scale, "{} vs {}", dv, fd);
    }

    #[test]
    fn infix_round_trip(a in expr()) {
        let text = to_infix(&a);
        let back = parse_expr(&text, &Symbols::default()).unwrap();
        prop_assert_eq!(back, a, "{}", text);
    }

    #[test]
    fn compiled_equals_exact(a in expr(), vals in prop::collection::vec((-6i64..=6, 1i64..=4), 7)) {
        let vars = inputs();
        let num = |i: usize| Number::ratio(vals[i].0, vals[i].1);
        // Angles: multiples of π/12 for the joints in harmonics.
        let angle = |j: u16| Some(Angle::pi_times(vals[j as usize + 1].0, 12));
        let poly = |v: Var| {
            if v.joint_q().is_some_and(|j| j <= 2) {
                return None; // q1, q2 take their angle value
            }
            vars.iter().position(|w| *w == v).map(num)
        };
        let exact = a.eval_exact(&poly, &angle).unwrap().to_f64();
        let x: Vec<f64> = (0..7)
            .map(|i| match i {
                2 => angle(1).unwrap().to_f64(),
                3 => angle(2).unwrap().to_f64(),
                _ => num(i).to_f64(),
            })
            .collect();
        prop_assert!((ev(&a, &x) - exact).abs() <= 1e-12 * bound(&a, &x));
    }

    #[test]
    fn rational_functions_agree_with_floating_point(
        a in expr(), b in expr(), c in expr(), d in expr(), x in point()
    ) {
        prop_assume!(!b.is_zero() && !d.is_zero());
        let r = RatFun::new(a.clone(), b.clone()).unwrap();
        let s = RatFun::new(c.clone(), d.clone()).unwrap();
        let (fa, fb, fc, fd) = (ev(&a, &x), ev(&b, &x), ev(&c, &x), ev(&d, &x));
        prop_assume!(fb.abs() > 0.1 && fd.abs() > 0.1);
        let vars = inputs();
        let f = |q: &RatFun| q.compile(&vars).unwrap().eval(&x);
        let scale = (bound(&a, &x) + bound(&c, &x)) * (bound(&b, &x) + bound(&d, &x)) * 100.0;
        let close = |u: f64, v: f64| (u - v).abs() <= 1e-10 * scale * (1.0 + v.abs());
        prop_assert!(close(f(&r), fa / fb));
        prop_assert!(close(f(&(&r + &s)), fa / fb + fc / fd));
        prop_assert!(close(f(&(&r - &s)), fa / fb - fc / fd));
        prop_assert!(close(f(&(&r * &s)), fa / fb * (fc / fd)));
        if fc.abs() > 0.1 && !c.is_zero() {
            prop_assert!(close(f(&r.div(&s).unwrap()), fa / fb / (fc / fd)));
        }
        prop_assert!((&(&r + &s) - &s).equals(&r));
    }

    #[test]
    fn numbers_invert(a in coef(), b in coef(), c in coef()) {
        let x = &(&a + &b) * &c + Number::ratio(1, 7);
        prop_assume!(!x.is_zero());
        prop_assert_eq!(&x * &x.inv().unwrap(), Number::one());
    }
}
