//! The closed-loop simulation checked against physics and closed forms: energy of the free
//! robot, linear error dynamics under exact feedback linearization, the self-motion of
//! 4 Feb 2021 Ex. 3 (q3 → −π/2 with the end effector at P_in), robustness to model
//! mismatch and initial errors, torque saturation.

use nalgebra::{DMatrix, DVector, Vector2};
use solve::algorithms::closed_loop::{simulate, Options, RobotPlant, Stop};
use solve::algorithms::control::{position_task, scaled_model, Controller, TorqueLaw};
use solve::algorithms::dynamics;
use solve::model::build::{planar, PlanarLink};
use solve::model::{JointKind, RobotModel};
use solve::numerics::ode::{Dopri5, Tolerances};
use std::f64::consts::PI;

/// Planar 3R with unit links, uniform rods of mass `m` (I = m l²/12), gravity g0 along −y.
fn three_r(m: f64, g0: f64) -> RobotModel {
    let link = PlanarLink {
        kind: JointKind::Revolute,
        length: 1.0,
        angle: 0.0,
        mass: m,
        com: Vector2::new(0.5, 0.0),
        inertia: m / 12.0,
    };
    planar(&[link.clone(), link.clone(), link], Vector2::new(0.0, -g0))
}

fn q_in() -> Vec<f64> {
    vec![-PI / 9.0, 11.0 * PI / 18.0, -PI / 4.0]
}

fn options(horizon: f64, rtol: f64) -> Options {
    Options {
        horizon,
        tol: Tolerances {
            rtol,
            atol: rtol * 1e-3,
        },
        max_step: 0.02,
        torque_limit: None,
        tolerance: 1e-6,
        stop_at_convergence: false,
        singular_threshold: 1e-6,
        max_steps: solve::algorithms::closed_loop::MAX_STEPS,
    }
}

fn diag(v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_column_slice(v))
}

fn decomposition(p_d: DVector<f64>) -> TorqueLaw {
    TorqueLaw::JointDecomposition {
        p_d,
        kp: diag(&[100.0, 100.0]),
        kd: diag(&[20.0, 20.0]),
        joint: 2,
        target: -PI / 2.0,
        kp_joint: 9.0,
        kd_joint: 6.0,
    }
}

/// Total energy T + U of the free robot along 10 s, relative to its scale.
fn energy_drift(g0: f64, rtol: f64) -> f64 {
    let model = three_r(1.0, g0);
    let mut plant = RobotPlant::new(model.clone());
    let tol = Tolerances {
        rtol,
        atol: rtol * 1e-3,
    };
    let mut f = |_: f64, y: &[f64], dy: &mut [f64]| {
        dy[..3].copy_from_slice(&y[3..]);
        assert!(plant.acceleration(&y[..3], &y[3..], &[0.0; 3], &mut dy[3..]));
    };
    let y0 = [0.3, -0.8, 1.1, 1.5, -2.0, 0.7];
    let energy = |y: &[f64]| {
        let q = DVector::from_column_slice(&y[..3]);
        let qd = DVector::from_column_slice(&y[3..]);
        dynamics::kinetic_energy(&model, &q, &qd) + dynamics::potential_energy(&model, &q)
    };
    let e0 = energy(&y0);
    // Scale: the kinetic energy plus the largest potential swing (3 links, 9 m·kg·g0).
    let scale = dynamics::kinetic_energy(
        &model,
        &DVector::from_column_slice(&y0[..3]),
        &DVector::from_column_slice(&y0[3..]),
    ) + 4.5 * g0;
    let mut s = Dopri5::new(&mut f, 0.0, &y0, tol, f64::INFINITY).unwrap();
    let mut worst = 0.0f64;
    while s.t < 10.0 {
        s.step(&mut f, 10.0).unwrap();
        worst = worst.max((energy(&s.y) - e0).abs() / scale);
    }
    worst
}

#[test]
fn free_robot_conserves_energy_without_gravity() {
    // τ = 0: T + U is constant. Over 10 s at rtol = 1e-10 the drift stays within 100·rtol.
    let d = energy_drift(0.0, 1e-10);
    assert!(d < 1e-8, "relative energy drift {d:e}");
}

#[test]
fn free_robot_conserves_energy_with_gravity() {
    let d = energy_drift(9.81, 1e-10);
    assert!(d < 1e-8, "relative energy drift {d:e}");
}

#[test]
fn a_horizon_beyond_the_step_budget_is_an_error_not_an_endless_run() {
    // Before the budget, a horizon of 1e300 s integrated for ever.
    let model = three_r(1.0, 9.81);
    let law = TorqueLaw::ComputedTorque {
        q_d: DVector::from_vec(vec![0.5, -0.3, 1.0]),
        kp: DMatrix::identity(3, 3) * 16.0,
        kd: DMatrix::identity(3, 3) * 4.0,
    };
    let mut plant = RobotPlant::new(model.clone());
    let mut ctrl = Controller::new(model, law);
    let mut opts = options(1e300, 1e-9);
    opts.max_steps = 300;
    let e = simulate(&mut plant, &mut ctrl, &[0.0, 0.4, -0.2], &[0.0; 3], &opts).unwrap_err();
    assert!(
        matches!(
            e,
            solve::algorithms::closed_loop::SimError::TooManySteps { steps: 300, .. }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("300 integrator steps"), "{e}");
    // The same budget suffices for a short horizon.
    let mut plant = RobotPlant::new(three_r(1.0, 9.81));
    opts.horizon = 0.5;
    assert!(simulate(&mut plant, &mut ctrl, &[0.0, 0.4, -0.2], &[0.0; 3], &opts).is_ok());
}

#[test]
fn exact_feedback_linearization_gives_the_linear_error_dynamics() {
    // Computed torque with K_P = ω² I, K_D = 2ζω I on an exact model: each joint error
    // obeys ë + 2ζω ė + ω² e = 0, e(0) = e0, ė(0) = 0, so (ζ < 1, ω_d = ω√(1−ζ²))
    // e(t) = e0 e^(−ζωt) (cos ω_d t + ζω/ω_d sin ω_d t). Bound: 1e-7 at rtol = 1e-10.
    let model = three_r(1.0, 9.81);
    let (w, z) = (4.0, 0.5);
    let q_d = DVector::from_vec(vec![0.5, -0.3, 1.0]);
    let law = TorqueLaw::ComputedTorque {
        q_d: q_d.clone(),
        kp: DMatrix::identity(3, 3) * (w * w),
        kd: DMatrix::identity(3, 3) * (2.0 * z * w),
    };
    let mut plant = RobotPlant::new(model.clone());
    let mut ctrl = Controller::new(model, law);
    let q0 = [0.0, 0.4, -0.2];
    let traj = simulate(&mut plant, &mut ctrl, &q0, &[0.0; 3], &options(5.0, 1e-10)).unwrap();
    let wd = w * (1.0 - z * z).sqrt();
    let mut worst = 0.0f64;
    for s in &traj.samples {
        for i in 0..3 {
            let e0 = q_d[i] - q0[i];
            let e = e0 * (-z * w * s.t).exp() * ((wd * s.t).cos() + z * w / wd * (wd * s.t).sin());
            worst = worst.max((s.error[i] - e).abs());
        }
    }
    assert!(
        worst < 1e-7,
        "largest deviation from the closed form {worst:e}"
    );
    assert_eq!(traj.stop, Stop::Horizon);
}

#[test]
fn self_motion_reaches_q3_and_keeps_the_end_effector() {
    // See: Robotics 2, 4 Feb 2021, Ex. 3: q3 → −π/2, p = P_in throughout, J12 regular.
    let model = three_r(1.0, 9.81);
    let p_in = position_task(&model, &q_in(), &[0.0; 3]).p;
    let mut plant = RobotPlant::new(model.clone());
    let mut ctrl = Controller::new(model, decomposition(p_in.clone()));
    let traj = simulate(
        &mut plant,
        &mut ctrl,
        &q_in(),
        &[0.0; 3],
        &options(10.0, 1e-9),
    )
    .unwrap();
    let last = traj.samples.last().unwrap();
    assert_eq!(last.t, 10.0);
    assert!((last.q[2] + PI / 2.0).abs() < 1e-6, "q3 = {}", last.q[2]);
    let dev = traj
        .samples
        .iter()
        .map(|s| s.error[0].hypot(s.error[1]))
        .fold(0.0, f64::max);
    assert!(dev < 1e-6, "largest ‖p − P_in‖ = {dev:e}");
    let min_det = traj
        .samples
        .iter()
        .map(|s| s.det.unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(min_det > 0.5, "min |det J12| = {min_det}");
    // q3 stays in [−π/2, −π/4] (critically damped: no overshoot).
    assert!(traj
        .samples
        .iter()
        .all(|s| s.q[2] >= -PI / 2.0 - 1e-9 && s.q[2] <= -PI / 4.0 + 1e-12));
}

#[test]
fn initial_end_effector_error_is_rejected() {
    // Start 5 cm away from P_in (an error in q) and moving: K_P, K_D pull it back.
    let model = three_r(1.0, 9.81);
    let p_in = position_task(&model, &q_in(), &[0.0; 3]).p;
    let q0: Vec<f64> = q_in()
        .iter()
        .zip([0.03, -0.02, 0.0])
        .map(|(a, b)| a + b)
        .collect();
    let mut plant = RobotPlant::new(model.clone());
    let mut ctrl = Controller::new(model, decomposition(p_in));
    let traj = simulate(
        &mut plant,
        &mut ctrl,
        &q0,
        &[0.1, 0.0, 0.0],
        &options(10.0, 1e-9),
    )
    .unwrap();
    let first = &traj.samples[0];
    let last = traj.samples.last().unwrap();
    assert!(first.error[0].hypot(first.error[1]) > 1e-2);
    assert!(last.error[0].hypot(last.error[1]) < 1e-6);
    assert!(last.error[2].abs() < 1e-6);
}

#[test]
fn model_mismatch_leaves_a_bounded_offset_and_saturation_is_applied() {
    // The controller believes the links 20 % heavier: under gravity the equilibrium moves
    // (ĝ ≠ g), so the errors settle near, not at, zero; with a limit, |τ| never exceeds it.
    let model = three_r(1.0, 9.81);
    let p_in = position_task(&model, &q_in(), &[0.0; 3]).p;
    let mut plant = RobotPlant::new(model.clone());
    let mut ctrl = Controller::new(scaled_model(&model, &[1.2; 3]), decomposition(p_in));
    let mut opts = options(10.0, 1e-8);
    opts.torque_limit = Some(vec![40.0, 25.0, 10.0]);
    let traj = simulate(&mut plant, &mut ctrl, &q_in(), &[0.0; 3], &opts).unwrap();
    let last = traj.samples.last().unwrap();
    let ep = last.error[0].hypot(last.error[1]);
    assert!(ep > 1e-4 && ep < 0.05, "offset {ep}");
    for s in &traj.samples {
        for (t, l) in s.tau.iter().zip([40.0, 25.0, 10.0]) {
            assert!(t.abs() <= l);
        }
    }
}

#[test]
fn singular_start_is_an_error() {
    // Stretched arm, q2 = q3 = 0: det J12 = 0.
    let model = three_r(1.0, 0.0);
    let q = [0.3, 0.0, 0.0];
    let p = position_task(&model, &q, &[0.0; 3]).p;
    let mut plant = RobotPlant::new(model.clone());
    let mut ctrl = Controller::new(model, decomposition(p));
    let e = simulate(&mut plant, &mut ctrl, &q, &[0.0; 3], &options(1.0, 1e-8)).unwrap_err();
    assert!(e.to_string().contains("det J12"), "{e}");
}

#[test]
fn exact_cartesian_feedback_linearization_gives_the_linear_task_dynamics() {
    // Cartesian computed torque, K_P = ω² I, K_D = 2ω I, exact model, q̇(0) = 0: each
    // end-effector error obeys ë + 2ω ė + ω² e = 0, e(t) = e0 (1 + ωt) e^(−ωt) (critically
    // damped), whatever the null-space damping does. Bound: 1e-7 at rtol = 1e-10.
    let model = three_r(1.0, 9.81);
    let w = 5.0;
    let p_d = DVector::from_vec(vec![1.5, 1.2]);
    let law = TorqueLaw::Cartesian {
        p_d: p_d.clone(),
        kp: DMatrix::identity(2, 2) * (w * w),
        kd: DMatrix::identity(2, 2) * (2.0 * w),
        kv: DMatrix::identity(3, 3) * 3.0,
        joint: None,
    };
    let mut plant = RobotPlant::new(model.clone());
    let mut ctrl = Controller::new(model.clone(), law);
    let q0 = q_in();
    let e0 = &p_d - position_task(&model, &q0, &[0.0; 3]).p;
    let traj = simulate(&mut plant, &mut ctrl, &q0, &[0.0; 3], &options(4.0, 1e-10)).unwrap();
    let mut worst = 0.0f64;
    for s in &traj.samples {
        let shape = (1.0 + w * s.t) * (-w * s.t).exp();
        for i in 0..2 {
            worst = worst.max((s.error[i] - e0[i] * shape).abs());
        }
    }
    assert!(e0.norm() > 0.05);
    assert!(
        worst < 1e-7,
        "largest deviation from the closed form {worst:e}"
    );
}

#[test]
fn a_singularity_met_during_the_motion_stops_the_run() {
    // |det J12| falls from 1.85 to 1.17 along the exam's motion: with a threshold of 1.5 the
    // run stops when the margin first reaches it.
    let model = three_r(1.0, 9.81);
    let p_in = position_task(&model, &q_in(), &[0.0; 3]).p;
    let mut plant = RobotPlant::new(model.clone());
    let mut ctrl = Controller::new(model, decomposition(p_in));
    let mut opts = options(10.0, 1e-9);
    opts.singular_threshold = 1.5;
    let traj = simulate(&mut plant, &mut ctrl, &q_in(), &[0.0; 3], &opts).unwrap();
    assert_eq!(traj.stop, Stop::Singularity);
    let n = traj.samples.len();
    assert!(traj.samples[n - 1].det.unwrap() <= 1.5);
    assert!(traj.samples[n - 2].det.unwrap() > 1.5);
    assert!(traj.samples[n - 1].t < 10.0);
}
