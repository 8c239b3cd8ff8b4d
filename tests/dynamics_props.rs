//! Property tests of the numeric kinematics and dynamics on random robots: planar chains
//! and DH tables (standard and modified), 1–7 joints, revolute and prismatic, random
//! masses, COMs, inertias, tools, gravity and states.
//!
//! Tolerances, each relative to `max(1, largest entry of the reference)`:
//! identities between exact computations 1e-10 (1e-8 for forward dynamics, which
//! solves with M); central finite differences (h = 1e-6) 1e-6.

use nalgebra::{DMatrix, DVector, Matrix3, Vector2, Vector3};
use proptest::prelude::*;
use solve::algorithms::dynamics::*;
use solve::algorithms::kinematics::{end_effector, jacobian, jdot_qdot, planar_pose, ChainState};
use solve::model::build::{dh, planar, DhConvention, DhLink, PlanarLink};
use solve::model::{ChainKind, JointKind, RobotModel};
use std::f64::consts::PI;

const EXACT: f64 = 1e-10;
const FD: f64 = 1e-6;
const H: f64 = 1e-6;

#[derive(Debug, Clone)]
struct Case {
    model: RobotModel,
    q: DVector<f64>,
    qd: DVector<f64>,
    qdd: DVector<f64>,
}

fn kind() -> impl Strategy<Value = JointKind> {
    prop_oneof![3 => Just(JointKind::Revolute), 1 => Just(JointKind::Prismatic)]
}

/// A symmetric positive definite inertia `A Aᵀ + 0.01 1` [kg·m²].
fn inertia() -> impl Strategy<Value = Matrix3<f64>> {
    prop::array::uniform9(-0.4..0.4f64).prop_map(|a| {
        let a = Matrix3::from_row_slice(&a);
        a * a.transpose() + Matrix3::identity() * 0.01
    })
}

fn vec3(r: f64) -> impl Strategy<Value = Vector3<f64>> {
    prop::array::uniform3(-r..r).prop_map(|a| Vector3::from_column_slice(&a))
}

fn dh_link() -> impl Strategy<Value = DhLink> {
    (
        kind(),
        (-1.0..1.0f64, -PI..PI, -1.0..1.0f64, -PI..PI),
        0.1..5.0f64,
        vec3(0.5),
        inertia(),
    )
        .prop_map(|(kind, (a, alpha, d, theta), mass, com, inertia)| DhLink {
            kind,
            a,
            alpha,
            d,
            theta,
            mass,
            com,
            inertia,
        })
}

fn planar_link() -> impl Strategy<Value = PlanarLink> {
    (
        kind(),
        0.0..1.5f64,
        -PI..PI,
        0.1..5.0f64,
        prop::array::uniform2(-0.5..0.5f64),
        0.01..1.0f64,
    )
        .prop_map(|(kind, length, angle, mass, c, inertia)| PlanarLink {
            kind,
            length,
            angle,
            mass,
            com: Vector2::new(c[0], c[1]),
            inertia,
        })
}

fn robot() -> impl Strategy<Value = RobotModel> {
    prop_oneof![
        (prop::collection::vec(planar_link(), 1..=7), 0.0..15.0f64)
            .prop_map(|(links, g0)| planar(&links, Vector2::new(0.0, -g0))),
        (
            prop::collection::vec(dh_link(), 1..=7),
            any::<bool>(),
            vec3(10.0),
            vec3(0.2)
        )
            .prop_map(|(links, modified, g, tool)| {
                let conv = if modified {
                    DhConvention::Modified
                } else {
                    DhConvention::Standard
                };
                dh(&links, conv, g, tool)
            }),
    ]
}

fn case() -> impl Strategy<Value = Case> {
    robot().prop_flat_map(|model| {
        let n = model.dof();
        let v = move |r: f64| prop::collection::vec(-r..r, n).prop_map(DVector::from_vec);
        (Just(model), v(PI), v(2.0), v(3.0)).prop_map(|(model, q, qd, qdd)| Case {
            model,
            q,
            qd,
            qdd,
        })
    })
}

/// max |a − b| ≤ tol · max(1, max |b|).
fn close(what: &str, a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64) -> Result<(), TestCaseError> {
    let scale = b.amax().max(1.0);
    let err = (a - b).amax();
    prop_assert!(
        err <= tol * scale,
        "{what}: max error {err:e} > {tol:e} · {scale:e}\nours {a}\nreference {b}"
    );
    Ok(())
}

fn col(v: &DVector<f64>) -> DMatrix<f64> {
    DMatrix::from_column_slice(v.len(), 1, v.as_slice())
}

fn col3(v: &Vector3<f64>) -> DMatrix<f64> {
    DMatrix::from_column_slice(3, 1, v.as_slice())
}

fn shifted(q: &DVector<f64>, dir: &DVector<f64>, h: f64) -> DVector<f64> {
    q + dir * h
}

fn unit(n: usize, k: usize) -> DVector<f64> {
    let mut e = DVector::zeros(n);
    e[k] = 1.0;
    e
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn crba_equals_jacobian_sum(c in case()) {
        let m = mass_matrix(&c.model, &c.q);
        close("M", &m, &mass_matrix_from_jacobians(&c.model, &c.q), EXACT)?;
    }

    #[test]
    fn mass_matrix_is_symmetric_positive_definite(c in case()) {
        let m = mass_matrix(&c.model, &c.q);
        close("M − Mᵀ", &m, &m.transpose(), 0.0)?;
        prop_assert!(m.clone().cholesky().is_some(), "M not positive definite: {m}");
    }

    #[test]
    fn mass_matrix_derivatives_match_finite_differences(c in case()) {
        let n = c.model.dof();
        let dm = mass_matrix_derivatives(&c.model, &c.q);
        for (k, dmk) in dm.iter().enumerate() {
            let e = unit(n, k);
            let fd = (mass_matrix(&c.model, &shifted(&c.q, &e, H))
                - mass_matrix(&c.model, &shifted(&c.q, &e, -H)))
                / (2.0 * H);
            close(&format!("∂M/∂q{k}"), dmk, &fd, FD)?;
        }
    }

    #[test]
    fn mdot_minus_2c_is_skew_and_c_equals_cqd(c in case()) {
        let mdot = mass_matrix_dot(&c.model, &c.q, &c.qd);
        let cm = coriolis_matrix(&c.model, &c.q, &c.qd);
        let s = &mdot - &cm * 2.0;
        close("Ṁ − 2C + (Ṁ − 2C)ᵀ", &(&s + s.transpose()), &DMatrix::zeros(s.nrows(), s.ncols()), EXACT * mdot.amax().max(1.0))?;
        close("C q̇", &col(&(&cm * &c.qd)), &col(&velocity_terms(&c.model, &c.q, &c.qd)), EXACT)?;
    }

    #[test]
    fn rnea_splits_into_m_c_g(c in case()) {
        let tau = rnea(&c.model, &c.q, &c.qd, &c.qdd);
        let split = mass_matrix(&c.model, &c.q) * &c.qdd
            + velocity_terms(&c.model, &c.q, &c.qd)
            + gravity(&c.model, &c.q);
        close("τ = M q̈ + c + g", &col(&tau), &col(&split), EXACT)?;
    }

    #[test]
    fn jacobian_matches_finite_differences(c in case()) {
        let n = c.model.dof();
        let j = jacobian(&c.model, &c.q);
        let ee = end_effector(&c.model, &c.q);
        for k in 0..n {
            let e = unit(n, k);
            let (xp, xm) = (end_effector(&c.model, &shifted(&c.q, &e, H)), end_effector(&c.model, &shifted(&c.q, &e, -H)));
            let dp = (xp.p - xm.p) / (2.0 * H);
            close(&format!("J_v column {k}"), &j.linear.columns(k, 1).into_owned(), &col3(&dp), FD)?;
            // ω̂ = Ṙ Rᵀ
            let w = (xp.r - xm.r) / (2.0 * H) * ee.r.transpose();
            let w = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
            close(&format!("J_ω column {k}"), &j.angular.columns(k, 1).into_owned(), &col3(&w), FD)?;
        }
        if c.model.chain == ChainKind::Planar {
            for k in 0..n {
                let e = unit(n, k);
                let dphi = (planar_pose(&c.model, &shifted(&c.q, &e, H)).2
                    - planar_pose(&c.model, &shifted(&c.q, &e, -H)).2) / (2.0 * H);
                prop_assert!((dphi - j.angular[(2, k)]).abs() < FD, "∂φ/∂q{k}");
            }
        }
    }

    #[test]
    fn jdot_qdot_matches_finite_differences(c in case()) {
        // d/dt (J q̇) along q(t) = q + t q̇ with q̇ constant.
        let (jp, jm) = (jacobian(&c.model, &shifted(&c.q, &c.qd, H)), jacobian(&c.model, &shifted(&c.q, &c.qd, -H)));
        let (lin, ang) = jdot_qdot(&c.model, &c.q, &c.qd);
        let fd_lin = (jp.linear - jm.linear) * &c.qd / (2.0 * H);
        let fd_ang = (jp.angular - jm.angular) * &c.qd / (2.0 * H);
        close("J̇_v q̇", &col3(&lin), &col(&fd_lin), FD)?;
        close("J̇_ω q̇", &col3(&ang), &col(&fd_ang), FD)?;
    }

    #[test]
    fn forward_dynamics_inverts_rnea(c in case()) {
        let tau = rnea(&c.model, &c.q, &c.qd, &c.qdd);
        let qdd = forward_dynamics(&c.model, &c.q, &c.qd, &tau).unwrap();
        close("q̈", &col(&qdd), &col(&c.qdd), 1e-8)?;
    }

    #[test]
    fn energy_balance(c in case()) {
        let tau = rnea(&c.model, &c.q, &c.qd, &c.qdd);
        let m = mass_matrix(&c.model, &c.q);
        let mdot = mass_matrix_dot(&c.model, &c.q, &c.qd);
        let power = c.qd.dot(&(&tau - gravity(&c.model, &c.q)));
        // dT/dt = q̇ᵀ M q̈ + ½ q̇ᵀ Ṁ q̇ = q̇ᵀ (τ − g)
        let dt = c.qd.dot(&(&m * &c.qdd)) + 0.5 * c.qd.dot(&(&mdot * &c.qd));
        let scale = power.abs().max(1.0);
        prop_assert!((dt - power).abs() <= EXACT * scale, "q̇ᵀMq̈ + ½q̇ᵀṀq̇ = {dt}, q̇ᵀ(τ − g) = {power}");
        // the same from the body velocities, by central differences along the motion
        let t = |h: f64| kinetic_energy(&c.model, &shifted(&c.q, &c.qd, h), &shifted(&c.qd, &c.qdd, h));
        let dt_fd = (t(H) - t(-H)) / (2.0 * H);
        prop_assert!((dt_fd - power).abs() <= FD * scale, "dT/dt by differences {dt_fd}, power {power}");
        // T = ½ q̇ᵀ M q̇
        let t0 = kinetic_energy(&c.model, &c.q, &c.qd);
        prop_assert!((t0 - 0.5 * c.qd.dot(&(&m * &c.qd))).abs() <= EXACT * t0.max(1.0));
    }

    #[test]
    fn gravity_is_the_gradient_of_potential_energy(c in case()) {
        let n = c.model.dof();
        let g = gravity(&c.model, &c.q);
        let fd = DVector::from_fn(n, |k, _| {
            let e = unit(n, k);
            (potential_energy(&c.model, &shifted(&c.q, &e, H)) - potential_energy(&c.model, &shifted(&c.q, &e, -H))) / (2.0 * H)
        });
        close("g = ∂U/∂q", &col(&g), &col(&fd), FD)?;
    }

    #[test]
    fn chain_state_agrees_with_forward(c in case()) {
        let s = ChainState::new(&c.model, &c.q);
        prop_assert_eq!(s.frames, solve::algorithms::kinematics::forward(&c.model, &c.q));
    }
}
