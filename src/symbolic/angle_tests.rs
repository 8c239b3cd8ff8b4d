//! Angle symbols in the canonical ring (issue 13): a declared symbol inside cos/sin
//! (`cos(q2 + alpha)`), checked against an independent f64 computation at random
//! points, derivatives against central finite differences, printing and read-back.

use crate::symbolic::convert::{parse_expr, Symbols};
use crate::symbolic::eval::compile;
use crate::symbolic::expr::{Expr, Var};
use crate::symbolic::number::{rat, Angle, Number};
use crate::symbolic::print::{to_infix, to_latex, to_text};

fn angles() -> Symbols {
    Symbols {
        angle_symbols: true,
        ..Default::default()
    }
}

fn ex(s: &str) -> Expr {
    parse_expr(s, &angles()).unwrap()
}

/// A small deterministic generator of points in [−3, 3).
fn points(n: usize) -> Vec<[f64; 5]> {
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64 * 6.0 - 3.0
    };
    (0..n).map(|_| std::array::from_fn(|_| next())).collect()
}

const TEXT: &str = "a*cos(q1 + alpha)*sin(2*q2 - alpha) + b*sin(beta)*cos(q1) \
                    + cos(alpha)^2*q2 + a*sin(q1 - 2*beta + alpha)^2";

/// The same formula in f64 at (a, b, alpha, beta, q1, q2).
fn by_hand(a: f64, b: f64, al: f64, be: f64, q1: f64, q2: f64) -> f64 {
    a * (q1 + al).cos() * (2.0 * q2 - al).sin()
        + b * be.sin() * q1.cos()
        + al.cos().powi(2) * q2
        + a * (q1 - 2.0 * be + al).sin().powi(2)
}

fn inputs() -> [Var; 6] {
    let p = Var::param;
    [p("a"), p("b"), p("alpha"), p("beta"), Var::q(1), Var::q(2)]
}

#[test]
fn exact_form_agrees_with_f64_at_random_points() {
    let e = ex(TEXT);
    let c = compile(&e, &inputs()).unwrap();
    for x in points(200) {
        let v = [x[0], 1.5, x[1], x[2], x[3], x[4]];
        let want = by_hand(v[0], v[1], v[2], v[3], v[4], v[5]);
        let got = c.eval(&v);
        assert!(
            (got - want).abs() <= 1e-12 * (1.0 + want.abs()),
            "{got} vs {want}"
        );
    }
}

#[test]
fn pythagoras_and_uniqueness_hold_for_angle_symbols() {
    assert_eq!(ex("cos(alpha)^2 + sin(alpha)^2"), Expr::one());
    assert_eq!(ex("cos(q1 + alpha)^2 + sin(q1 + alpha)^2"), Expr::one());
    assert_eq!(ex("sin(-alpha)"), -ex("sin(alpha)"));
    assert_eq!(ex("2*sin(alpha)*cos(alpha)"), ex("sin(2*alpha)"));
    // cos(q1 + alpha) = c1 cos α − s1 sin α, one form.
    assert_eq!(
        ex("cos(q1 + alpha)"),
        ex("cos(q1)*cos(alpha) - sin(q1)*sin(alpha)")
    );
}

#[test]
fn derivatives_agree_with_finite_differences() {
    let e = ex(TEXT);
    let vars = inputs();
    let f = compile(&e, &vars).unwrap();
    let h = 1e-6;
    for x in points(20) {
        let v = [x[0], -0.7, x[1], x[2], x[3], x[4]];
        for (i, &w) in vars.iter().enumerate() {
            let d = compile(&e.diff(w), &vars).unwrap().eval(&v);
            let (mut up, mut dn) = (v, v);
            up[i] += h;
            dn[i] -= h;
            let fd = (f.eval(&up) - f.eval(&dn)) / (2.0 * h);
            assert!(
                (d - fd).abs() <= 1e-6 * (1.0 + fd.abs()),
                "∂/∂{}: {d} vs {fd}",
                w.name()
            );
        }
    }
}

#[test]
fn angle_symbols_are_constant_in_time() {
    // d/dt cos(q1 + α) = −sin(q1 + α) q̇1.
    assert_eq!(
        ex("cos(q1 + alpha)").dt(),
        -(&ex("sin(q1 + alpha)") * &Expr::qd(1))
    );
    assert_eq!(ex("g0*sin(alpha)").dt(), Expr::zero());
}

#[test]
fn printing_names_the_symbol_and_reads_back() {
    let e = ex("g0*cos(q2 + alpha) - sin(2*alpha)");
    assert_eq!(to_text(&e), "g0 cos(q2 + alpha) - sin(2 alpha)");
    assert!(
        to_latex(&e).contains("\\cos(q_{2} + \\alpha)"),
        "{}",
        to_latex(&e)
    );
    assert_eq!(ex(&to_infix(&e)), e);
    // The joint-only compact form is unchanged.
    assert_eq!(to_text(&ex("cos(q1 + q2)")), "c12");
}

#[test]
fn substitution_and_exact_evaluation_of_an_angle_symbol() {
    let e = ex("g0*sin(q2 + alpha)*cos(alpha)");
    let j = Var::param("alpha").angle_index().unwrap();
    assert_eq!(Var::of_angle(j), Var::param("alpha"));
    let at = e.subst_angle(j, &Angle::pi_times(1, 6));
    assert_eq!(at, ex("g0*sin(q2 + pi/6)*cos(pi/6)"));
    assert!(e.subst(Var::param("alpha"), &Expr::int(0)).is_err());
    // alpha = 1/2 rad (its rational value), q2 = π/3, g0 = 2.
    let poly = |v: Var| match v.name().as_str() {
        "g0" => Some(Number::int(2)),
        "alpha" => Some(Number::rational(rat(1, 2))),
        _ => None,
    };
    let angle = |k: u16| (k == 2).then(|| Angle::pi_times(1, 3));
    let x = e.eval_exact(&poly, &angle).unwrap().to_f64();
    let want = 2.0 * (std::f64::consts::FRAC_PI_3 + 0.5).sin() * 0.5f64.cos();
    assert!((x - want).abs() < 1e-12, "{x} vs {want}");
}

#[test]
fn without_the_option_parameters_stay_out_of_cos_sin() {
    let e = parse_expr("cos(alpha)", &Symbols::default()).unwrap_err();
    assert!(e.message.contains("only joint angles"), "{}", e.message);
    assert!(parse_expr(
        "cos(s)",
        &Symbols {
            free: ["s".to_string()].into(),
            ..angles()
        }
    )
    .is_err());
}
