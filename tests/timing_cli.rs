//! The timing solvers as they are used: the seed exercises' printed answers, the note on
//! where the bound binds, `--plot`, and each class of bad input (exit 2, message, key).

use predicates::prelude::*;
use std::path::PathBuf;

mod common;
use common::solve;

fn scratch(name: &str, text: &str) -> PathBuf {
    common::scratch_file("timing_cli", name, text)
}

const EX2_2023: &str = include_str!("../problems/feb2023_ex2.toml");
const EX2_2021: &str = include_str!("../problems/feb2021_ex2.toml");

#[test]
fn feb2023_ex2_prints_t_min_k_and_where_the_bound_binds() {
    solve()
        .arg("problems/feb2023_ex2.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains("T_min = 1.1890 [s]"))
        .stdout(predicate::str::contains("k = T_min/T = 1.2533"))
        .stdout(predicate::str::contains("τ(0) at T = (28.2743)"))
        .stdout(predicate::str::contains("binds at t = 0"))
        .stdout(predicate::str::contains("torques at T_min"));
}

#[test]
fn a_bound_that_binds_elsewhere_is_named() {
    let p = scratch(
        "binds_elsewhere.toml",
        &EX2_2023.replace("torque = 20 ", "torque = 16 "),
    );
    solve()
        .arg(&p)
        .assert()
        .success()
        .stdout(predicate::str::contains("T_min = 1.4103 [s]"))
        .stdout(predicate::str::contains("binds at t* = 0.5722 s"))
        .stdout(predicate::str::contains("not at t = 0"));
}

#[test]
fn feb2021_ex2_prints_t_star_the_switch_and_the_forces() {
    solve()
        .arg("problems/feb2021_ex2.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains("T* = 0.6000 [s]"))
        .stdout(predicate::str::contains("switching instant = 0.3000 [s]"))
        .stdout(predicate::str::contains(
            "(100.0000, 39.2400, 100.0000, -39.2400)",
        ));
}

#[test]
fn plot_writes_svg_files_named_after_the_problem_inside_dir_only() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("timing_plots/nested");
    let _ = std::fs::remove_dir_all(&dir);
    solve()
        .arg("problems/feb2023_ex2.toml")
        .arg("--plot")
        .arg(&dir)
        .assert()
        .success();
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    for want in [
        "feb2023_ex2_q.svg",
        "feb2023_ex2_qdot.svg",
        "feb2023_ex2_qddot.svg",
        "feb2023_ex2_tau.svg",
        "feb2023_ex2_tau_T.svg",
        "feb2023_ex2_tau_scaled.svg",
    ] {
        assert!(
            names.iter().any(|n| n == want),
            "{want} missing in {names:?}"
        );
    }
    assert!(names
        .iter()
        .all(|n| n.starts_with("feb2023_ex2_") && n.ends_with(".svg")));
    let svg = std::fs::read_to_string(dir.join("feb2023_ex2_tau.svg")).unwrap();
    // Total, inertial and gravity parts, and the two bounds ±u_max.
    assert_eq!(svg.matches("<polyline").count(), 3);
    assert_eq!(svg.matches("stroke-dasharray").count(), 2);
    solve()
        .arg("problems/feb2021_ex2.toml")
        .arg("--plot")
        .arg(&dir)
        .assert()
        .success();
    assert!(dir.join("feb2021_ex2_forces_A.svg").exists());
    assert!(dir.join("feb2021_ex2_forces_B.svg").exists());
    assert!(dir.join("feb2021_ex2_path.svg").exists());
}

fn bad(name: &str, text: &str, needles: &[&str]) {
    let p = scratch(name, text);
    let mut a = solve().arg(&p).assert().code(2);
    for n in needles {
        a = a.stderr(predicate::str::contains(*n));
    }
}

#[test]
fn a_bound_below_gravity_names_the_joint_the_instant_and_the_torque() {
    bad(
        "below_gravity.toml",
        &EX2_2023.replace("torque = 20 ", "torque = 10 "),
        &[
            "joint 1",
            "t/T = 0.5000",
            "|g1| = 14.7150",
            "bounds.torque = 10",
            "hint",
        ],
    );
}

#[test]
fn zero_duration_is_rejected() {
    bad(
        "zero_duration.toml",
        &EX2_2023.replace("duration = 1 ", "duration = 0 "),
        &["scaling.duration", "must be > 0", "zero_duration.toml:"],
    );
}

#[test]
fn unknown_profile_is_rejected() {
    bad(
        "unknown_profile.toml",
        &EX2_2023.replace("profile = \"cubic\"", "profile = \"cubik\""),
        &["trajectory.profile", "unknown profile `cubik`", "quintic"],
    );
}

#[test]
fn trapezoidal_needs_its_fraction() {
    bad(
        "trapezoid.toml",
        &EX2_2023.replace("profile = \"cubic\"", "profile = \"trapezoidal\""),
        &["accel_fraction"],
    );
    bad(
        "trapezoid_range.toml",
        &EX2_2023.replace(
            "profile = \"cubic\"",
            "profile = \"trapezoidal\"\naccel_fraction = 0.7",
        ),
        &["trajectory.accel_fraction", "(0, 0.5]"],
    );
}

#[test]
fn minimum_time_refuses_coupled_dynamics() {
    bad(
        "coupled.toml",
        &EX2_2023
            .replace("profile = \"cubic\"", "profile = \"minimum_time\"")
            .replace("[scaling]\nduration = 1         # T [s]\ntorque = 18          # u_max [N·m] for this part\n", ""),
        &["not constant", "profile"],
    );
}

#[test]
fn cooperative_weight_beyond_the_bounds_is_exit_2() {
    bad(
        "too_heavy.toml",
        &EX2_2021.replace("payload_mass = 2", "payload_mass = 30"),
        &["along world y", "cannot move the load"],
    );
}

#[test]
fn cooperative_axes_are_checked() {
    bad(
        "axes.toml",
        &EX2_2021.replace("axes = [\"x\", \"-y\"]", "axes = [\"x\", \"z\"]"),
        &["team.robots[1].axes[1]", "unknown axis `z`"],
    );
    bad(
        "axes_same.toml",
        &EX2_2021.replace("axes = [\"x\", \"-y\"]", "axes = [\"x\", \"-x\"]"),
        &["same world axis"],
    );
}

#[test]
fn a_section_of_another_solver_is_rejected() {
    bad(
        "extra_section.toml",
        &format!("{EX2_2021}\n[bounds]\ntorque = 3\n"),
        &["does not use a [bounds] section"],
    );
}
