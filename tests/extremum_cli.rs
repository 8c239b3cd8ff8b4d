//! `argmax(f, x, lo, hi)` and `argmin` of `[define]` through the command line: the
//! shipped 17.09.21-ex1 against the official closed-form maximiser and an independent
//! grid of h(q2), a two-unknown box, points without a value, and the bad-input messages.

mod common;

const RP: &str = "problems/sep2017_ex1.toml";

/// The first number of the item at `path`.
fn value(doc: &serde_json::Value, path: &str) -> f64 {
    common::json_numbers(doc, path)[0]
}

/// h(q2) = ((q2 + L2/2)/(I1 + m2 (L2²/12 + q2²)))² with m2 = 1, L2 = 0.5 (the official).
fn h(i1: f64, q2: f64) -> f64 {
    ((q2 + 0.25) / (i1 + 0.25 / 12.0 + q2 * q2)).powi(2)
}

#[test]
fn the_worst_q2_matches_the_closed_form_and_an_independent_grid() {
    let doc = common::json_report(RP);
    let i2 = 0.25 / 12.0;
    // I1 = 0.01 I2: the interior maximiser −L2/2 + √(L2²/4 + I1/m2 + L2²/12).
    let q = value(&doc, "define.q2_max_001");
    let formula = -0.25 + (0.0625 + 0.01 * i2 + 0.25 / 12.0_f64).sqrt();
    // Tolerance: the ascent stops where f no longer changes in f64 (δq ≈ √ε).
    assert!((q - formula).abs() < 1e-7, "{q} vs {formula}");
    // No point of a fine grid of the range does better (relative 1e-12).
    let best = (0..=20_000)
        .map(|i| h(0.01 * i2, -0.5 + i as f64 / 20_000.0))
        .fold(f64::MIN, f64::max);
    assert!(
        h(0.01 * i2, q) >= best * (1.0 - 1e-12),
        "{} < {best}",
        h(0.01 * i2, q)
    );
    // I1 = 50 I2: the formula's point is outside the range, the maximum is at L2.
    assert_eq!(value(&doc, "define.q2_max_50"), 0.5);
    // The minimum ‖p̈‖² is at q2 = −dc2, where the τ part vanishes.
    assert!((value(&doc, "define.q2_min") + 0.25).abs() < 1e-9);
}

fn evaluate(name: &str, define: &str) -> (String, String) {
    let text = format!("solver = \"evaluate\"\n[define]\n{define}");
    let f = common::scratch_file("extremum", &format!("{name}.toml"), &text);
    let out = common::solve().arg(&f).output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{name}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    (
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[test]
fn two_unknowns_corners_and_points_without_a_value() {
    let (text, _) = evaluate(
        "box2",
        "hi = \"argmax(-(x - 0.3)^2 - 2*(y + 0.2)^2, [x, y], [-1; -1], [1; 1])\"\nlo = \"argmin(-(x - 0.3)^2 - 2*(y + 0.2)^2, [x, y], [-1; -1], [1; 1])\"\n",
    );
    assert!(text.contains("hi = (0.3000, -0.2000)"), "{text}");
    assert!(text.contains("lo = (-1.0000, 1.0000)"), "{text}");
    assert!(text.contains("at a bound in unknown(s) 1, 2"), "{text}");
    // sqrt(x) has no value for x < 0: those grid points are skipped.
    let (text, _) = evaluate("sqrt", "m = \"argmax(sqrt(x), x, -1, 1)\"\n");
    assert!(text.contains("m = 1.0000"), "{text}");
}

fn fails(name: &str, define: &str) -> String {
    common::fails_with_2(
        "extremum",
        &format!("{name}.toml"),
        &format!("solver = \"evaluate\"\n[symbols]\nk = \"a symbol without a value\"\n[define]\n{define}"),
    )
}

#[test]
fn bad_boxes_shapes_symbols_and_derivatives_exit_2() {
    let e = fails("order", "m = \"argmax(x^2, x, 1, -1)\"\n");
    assert!(e.contains("the box needs lo < hi"), "{e}");
    let e = fails("vector", "m = \"argmax([x; x], x, -1, 1)\"\n");
    assert!(e.contains("f must be a scalar"), "{e}");
    let e = fails("bounds", "m = \"argmin(x^2 + y^2, [x, y], -1, 1)\"\n");
    assert!(
        e.contains("the lower bound lo is a 1×1 matrix but x names 2 unknown(s)"),
        "{e}"
    );
    let e = fails("symbol", "m = \"argmax(k*x - x^2, x, -1, 1)\"\n");
    assert!(
        e.contains("argmax() is numeric") && e.contains("`k`"),
        "{e}"
    );
    let e = fails("nowhere", "m = \"argmax(sqrt(x), x, -2, -1)\"\n");
    assert!(
        e.contains("no finite value at any of the 2049 grid points"),
        "{e}"
    );
    let e = fails("grad", "m = \"grad(argmax(k*x - x^2, x, -1, 1), k)\"\n");
    assert!(e.contains("argmax() has no derivative here"), "{e}");
}

#[test]
fn the_largest_gravity_gradient_of_the_rp_arm_is_k_at_the_longest_reach() {
    // ‖∂g/∂q‖ over q1 ∈ [−π, π], q2 ∈ [d, L] peaks at K_L = (m1 d + m2 L) g0 where
    // s1 = 0 (∂g/∂q = diag(±K_L, 0) there, rank 1), at the spot-check values.
    let doc = common::json_report("problems/jun2020_ex3.toml");
    let k_l = (2.0 * 0.4 + 1.5 * 1.2) * 9.81;
    let alpha = value(&doc, "define.alpha_min");
    assert!((alpha - k_l).abs() < 1e-9 * k_l, "{alpha} vs {k_l}");
}
