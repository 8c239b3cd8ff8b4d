//! `lp(c, A, b)` and `feasible(A, b)` of `[define]` through the command line: the
//! shipped 21.09.10-ex1 against an independent per-joint interval computation of the
//! largest λ, and the bad-input messages (exit 2, never NaN).

use assert_cmd::Command;
use std::time::Duration;

mod common;

const STOP: &str = "problems/sep2021_ex1.toml";

fn solve() -> Command {
    let mut c = common::solve();
    c.timeout(Duration::from_secs(60));
    c
}

/// {λ ≥ 0 : |a_i λ + b_i| ≤ U_i for every i} by intersecting one interval per joint
/// (a_i = 0: all λ or none), as (lower, upper); empty when lower > upper.
fn interval(a: &[f64], b: &[f64], u: &[f64]) -> (f64, f64) {
    let (mut lo, mut hi) = (0.0_f64, f64::INFINITY);
    for i in 0..a.len() {
        if a[i].abs() < 1e-12 {
            if b[i].abs() > u[i] {
                return (1.0, 0.0);
            }
            continue;
        }
        let (x, y) = ((-u[i] - b[i]) / a[i], (u[i] - b[i]) / a[i]);
        lo = lo.max(x.min(y));
        hi = hi.min(x.max(y));
    }
    (lo, hi)
}

#[test]
fn the_largest_stopping_rate_matches_the_interval_intersection() {
    let doc = common::json_report(STOP);
    for case in ["case1", "case2", "case3"] {
        let a = common::json_numbers(&doc, &format!("define.{case}.a"));
        let b = common::json_numbers(&doc, &format!("define.{case}.b"));
        let u = common::json_numbers(&doc, &format!("define.{case}.Umax"));
        let (lo, hi) = interval(&a, &b, &u);
        let ok = common::json_numbers(&doc, &format!("define.{case}.stoppable"))[0];
        assert_eq!(ok, if lo <= hi { 1.0 } else { 0.0 }, "{case}: [{lo}, {hi}]");
        if case == "case1" {
            let lambda = common::json_numbers(&doc, "define.case1.lambda")[0];
            // Tolerance: both are a few divisions of the same numbers.
            assert!((lambda - hi).abs() <= 1e-9 * hi, "{lambda} vs {hi}");
            let cmd = common::json_numbers(&doc, "define.case1.u");
            for i in 0..3 {
                assert!(cmd[i].abs() <= u[i] * (1.0 + 1e-12), "u = {cmd:?}");
            }
        }
    }
}

/// Runs `define` (a [define] table after the 3R robot at one state); requires exit 2
/// and returns stderr.
fn fails(name: &str, define: &str) -> String {
    let text = format!(
        "solver = \"evaluate\"\n[robot]\ntype = \"planar\"\ngravity = [0, 0]\nlinks = [{{ joint = \"R\", length = 1 }}, {{ joint = \"R\", length = 1 }}]\n[configuration]\nq = [0.3, 0.5]\n[define]\n{define}"
    );
    common::fails_with_2("lp", &format!("{name}.toml"), &text)
}

#[test]
fn infeasible_unbounded_misshapen_and_differentiated_programs_exit_2() {
    let e = fails("infeasible", "x = \"lp(1, [1; -1], [5.81; -10.89])\"\n");
    assert!(
        e.contains("`define.x`")
            && e.contains("no x satisfies the 2 constraints")
            && e.contains("feasible(A, b)"),
        "{e}"
    );
    let e = fails("unbounded", "x = \"lp(1, -1, 0)\"\n");
    assert!(e.contains("grows without bound"), "{e}");
    let e = fails("shape_b", "x = \"lp([1; 1], eye(2), [1; 2; 3])\"\n");
    assert!(
        e.contains("b must be a column with one entry per row of A") && e.contains("3×1"),
        "{e}"
    );
    let e = fails("shape_c", "x = \"lp([1; 1; 1], eye(2), [1; 2])\"\n");
    assert!(
        e.contains("c must be a vector with one entry per column of A"),
        "{e}"
    );
    let e = fails("shape_f", "x = \"feasible(eye(2), [1, 2])\"\n");
    assert!(e.contains("feasible(A, b): b must be a column"), "{e}");
    let e = fails("grad", "x = \"grad(lp(1, [1; -1], [q1; 0]))\"\n");
    assert!(e.contains("has no derivative here"), "{e}");
    let e = fails("huge", "x = \"lp(1, ones(1001, 1), ones(1001, 1))\"\n");
    assert!(e.contains("at most 1000 constraints"), "{e}");
}

#[test]
fn feasible_is_one_or_zero_and_the_note_names_the_active_rows() {
    let f = common::scratch_file(
        "lp",
        "plain.toml",
        "solver = \"evaluate\"\n[define]\nx = \"lp([3; 5], [1, 0; 0, 2; 3, 2; -1, 0; 0, -1], [4; 12; 18; 0; 0])\"\nyes = \"feasible([1; -1], [2; -1])\"\nno = \"feasible([1; -1], [1; -2])\"\n",
    );
    let out = solve().arg(&f).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}");
    assert!(text.contains("x = (2.0000, 6.0000)"), "{text}");
    assert!(
        text.contains("yes = 1.0000") && text.contains("no = 0.0000"),
        "{text}"
    );
    assert!(text.contains("row(s) 2, 3 of the 5 rows"), "{text}");
}
