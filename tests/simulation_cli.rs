//! `solver = "simulation"` as it is used: the report of 4 Feb 2021 Ex. 3, `--csv` and
//! `--plot`, model mismatch and saturation, stop conditions, and each class of bad input
//! (exit status 2 with the key and a hint).

use predicates::prelude::*;
use std::path::PathBuf;

mod common;
use common::solve;

fn scratch_dir() -> PathBuf {
    common::scratch_dir("simulation_cli")
}

fn scratch(name: &str, text: &str) -> PathBuf {
    common::scratch_file("simulation_cli", name, text)
}

const EX3: &str = include_str!("../problems/feb2021_ex3.toml");

/// The shipped file without its [expect] block, with `from` replaced by `to`.
fn variant(from: &str, to: &str) -> String {
    let body = &EX3[..EX3.find("[expect]").unwrap()];
    assert!(body.contains(from), "{from}");
    body.replace(from, to)
}

#[test]
fn report_shows_convergence_and_singularity_margin() {
    solve()
        .arg("problems/feb2021_ex3.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains("Convergence of the targets"))
        .stdout(predicate::str::contains("within tol at t [s]"))
        .stdout(predicate::str::contains("|q3,d − q3|"))
        .stdout(predicate::str::contains("min |det J12| = 1.1745"))
        .stdout(predicate::str::contains("singularity met = no"))
        .stdout(predicate::str::contains("stopped by = horizon"))
        .stdout(predicate::str::contains(
            "q(t_final) = (0.1109, 1.7654, -1.5708)",
        ));
}

#[test]
fn csv_and_plots_are_written() {
    let dir = scratch_dir();
    let csv = dir.join("ex3.csv");
    let plots = dir.join("plots");
    solve()
        .arg("problems/feb2021_ex3.toml")
        .arg("--csv")
        .arg(&csv)
        .arg("--plot")
        .arg(&plots)
        .assert()
        .success();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t [s],q.q1,q.q2,q.q3,qdot.qdot1,qdot.qdot2,qdot.qdot3,tau.tau1,tau.tau2,tau.tau3,\
         error.e_x,error.e_y,error.e_q3,singularity.|det J12|"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    // Integrator steps at least horizon/500 = 0.02 s apart (steps are at most 0.02 s
    // long, so at most 0.04 s apart), plus the last step.
    assert!(rows.len() > 250 && rows.len() <= 502, "{}", rows.len());
    for w in rows[..rows.len() - 1].windows(2) {
        let dt = w[1][0] - w[0][0];
        assert!((0.02 * (1.0 - 1e-9)..=0.04 + 1e-12).contains(&dt), "{dt}");
    }
    assert_eq!(rows[0][0], 0.0);
    let last = rows.last().unwrap();
    assert_eq!(last[0], 10.0);
    assert!((last[3] + std::f64::consts::FRAC_PI_2).abs() < 1e-6);
    for id in ["q", "qdot", "tau", "error", "singularity"] {
        let svg = std::fs::read_to_string(plots.join(format!("feb2021_ex3_{id}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("<polyline"), "{id}");
    }
}

#[test]
fn json_carries_the_monitors() {
    let v = common::json_report("problems/feb2021_ex3.toml");
    let find = |path: &str| common::json_item(&v, path)["value"].clone();
    assert!(find("task.max_deviation").as_f64().unwrap() < 1e-6);
    assert!(find("singularity.min_abs_det_J12").as_f64().unwrap() > 1.0);
    assert!(find("integration.steps").as_i64().unwrap() > 100);
}

#[test]
fn mismatch_and_saturation_are_reported() {
    let text = variant(
        "# p_d defaults to P_in = f(q_in)",
        "[controller.model]\nmass_scale = 1.2",
    )
    .replace(
        "tolerance = 1e-6",
        "tolerance = 1e-6\ntorque_limit = [30, 20, 10]",
    );
    let p = scratch("mismatch.toml", &text);
    solve()
        .arg(&p)
        .assert()
        .success()
        .stdout(predicate::str::contains("saturation reached = yes"))
        .stdout(predicate::str::contains(
            "τ_max = (30.0000, 20.0000, 10.0000)",
        ))
        .stdout(predicate::str::contains("model mismatch"))
        // ĝ ≠ g leaves a steady end-effector offset above the tolerance.
        .stdout(predicate::str::contains("every target within 1e-6 = no"));
}

#[test]
fn stop_at_convergence_ends_early() {
    let text = variant(
        "tolerance = 1e-6     # convergence tolerance",
        "tolerance = 1e-4\nstop_at_convergence = true",
    );
    let p = scratch("early.toml", &text);
    solve()
        .arg(&p)
        .assert()
        .success()
        .stdout(predicate::str::contains("stopped by = convergence"))
        .stdout(predicate::str::contains("t_final = 10.0000").not());
}

#[test]
fn pd_with_gravity_compensation_reaches_the_set_point() {
    let text = variant(
        "law = \"joint_decomposition\"\njoint = 3            # the joint with its own target\ntarget = \"-pi/2\"     # q_3,fin\nkp_joint = 9         # k_p,3, eq. (14)\nkd_joint = 6         # k_d,3\nkp = [100, 100]      # K_P on p_in - f(q), eq. (17)\nkd = [20, 20]        # K_D on -J(q) qdot",
        "law = \"pd_gravity\"\nq_d = [0, \"pi/2\", \"-pi/2\"]\nkp = [400, 300, 100]\nkd = [80, 60, 20]",
    );
    let p = scratch("pd.toml", &text);
    solve()
        .arg(&p)
        .assert()
        .success()
        .stdout(predicate::str::contains("every target within 1e-6 = yes"))
        .stdout(predicate::str::contains("Singularity margin").not());
}

fn fails_with(text: &str, name: &str, needles: &[&str]) {
    let p = scratch(name, text);
    let mut a = solve().arg(&p).assert().code(2);
    for n in needles {
        a = a.stderr(predicate::str::contains(*n));
    }
}

#[test]
fn singular_j12_at_the_start_is_exit_2() {
    fails_with(
        &variant(
            "q = [\"-pi/9\", \"11*pi/18\", \"-pi/4\"]",
            "q = [0.3, 0, 0]",
        ),
        "singular.toml",
        &["singular at the initial state", "|det J12|", "hint:"],
    );
}

#[test]
fn unknown_law_is_exit_2_with_the_known_ones() {
    fails_with(
        &variant("law = \"joint_decomposition\"", "law = \"sliding_mode\""),
        "unknown_law.toml",
        &[
            "`controller.law`",
            "unknown control law `sliding_mode`",
            "use one of: pd_gravity, computed_torque",
        ],
    );
}

#[test]
fn missing_gain_is_exit_2_naming_it() {
    fails_with(
        &variant("kd = [20, 20]        # K_D on -J(q) qdot\n", ""),
        "missing_kd.toml",
        &["`controller.kd`", "needs `kd`", "hint:"],
    );
    fails_with(
        &variant("kd_joint = 6         # k_d,3\n", ""),
        "missing_kdj.toml",
        &["`controller.kd_joint`", "needs `kd_joint`"],
    );
}

#[test]
fn key_the_law_does_not_use_is_exit_2() {
    fails_with(
        &variant("kp = [100, 100]", "alpha = 3\nkp = [100, 100]"),
        "unused_alpha.toml",
        &["`controller.alpha`", "does not use `alpha`", ":31:"],
    );
}

#[test]
fn bad_values_are_exit_2() {
    fails_with(
        &variant("kp = [100, 100]", "kp = [100, -1]"),
        "negative_gain.toml",
        &["`controller.kp`", "positive definite"],
    );
    fails_with(
        &variant("horizon = 10 ", "horizon = 0 "),
        "zero_horizon.toml",
        &["`simulation.horizon`", "must be > 0"],
    );
    fails_with(
        &variant("joint = 3 ", "joint = 4 "),
        "joint_range.toml",
        &["`controller.joint`", "from 1 to 3"],
    );
    fails_with(
        &variant("rtol = 1e-9", "rtol = 1e-9\nrtoll = 1"),
        "typo.toml",
        &["rtoll", "unknown field"],
    );
}
