//! Written control laws (`controller.tau`) in closed loop, checked against closed forms and
//! independent computations: feedback linearization follows ë + K_D ė + K_P e = 0, the
//! written PD + g reproduces the built-in `pd_gravity`, a heavier plant leaves the steady
//! error the equilibrium equation predicts, a contact force settles where
//! K_P e + J_kᵀ F = 0; and each bad input exits 2 naming its key.

use nalgebra::{DMatrix, DVector, Vector3};
use predicates::prelude::*;
use solve::algorithms::closed_loop::Trajectory;
use solve::algorithms::dynamics;
use solve::algorithms::kinematics::jacobian_point;
use solve::problem::{parse_str, Env};
use solve::solvers::simulation::{compute, input};

mod common;
use common::solve;

const TRACKING: &str = include_str!("../problems/jul2020_ex5_tracking.toml");
const PD_GRAVITY: &str = include_str!("../problems/jul2020_ex5_pd_gravity.toml");
const MISMATCH: &str = include_str!("../problems/jul2020_ex5_tracking_mismatch.toml");
const CONTACT: &str = include_str!("../problems/jul2020_ex5_contact.toml");

/// Reads and runs a simulation file.
fn run(text: &str) -> (input::SimulationInput, Trajectory) {
    let p = parse_str("test.toml", text).expect("parses");
    let env = Env::new(&p, &|_| 1.0).expect("binds");
    let inp = input::read(&env).expect("a valid file");
    let traj = compute::run(&inp).expect("runs");
    (inp, traj)
}

/// e(t) of ë + k_d ė + k_p e = 0 from (e0, ė0) with real poles r1 ≤ r2 (repeated or not).
fn closed_form(kp: f64, kd: f64, e0: f64, de0: f64, t: f64) -> f64 {
    let disc = kd * kd - 4.0 * kp;
    assert!(disc >= 0.0, "real poles only");
    let (r1, r2) = ((-kd - disc.sqrt()) / 2.0, (-kd + disc.sqrt()) / 2.0);
    if disc == 0.0 {
        (e0 + (de0 - r1 * e0) * t) * (r1 * t).exp()
    } else {
        let c1 = (de0 - r2 * e0) / (r1 - r2);
        c1 * (r1 * t).exp() + (e0 - c1) * (r2 * t).exp()
    }
}

#[test]
fn feedback_linearization_follows_the_linear_error_dynamics_at_every_step() {
    // K_P = diag(25, 50), K_D = diag(10, 15): poles {−5, −5} and {−5, −10}; e(0) = (0.5,
    // −0.4), ė(0) = 0 (q_error = (−0.5, 0.4) off the reference). The plant and the law's
    // model are the same, so e(t) is the closed form to integration tolerance: at
    // rtol 1e-10, atol 1e-13 over 1 s the global error stays below 1e-8 rad.
    let (_, traj) = run(TRACKING);
    let (kp, kd, e0) = ([25.0, 50.0], [10.0, 15.0], [0.5, -0.4]);
    assert!(traj.samples.len() > 50);
    let mut worst = 0.0f64;
    for s in &traj.samples {
        for j in 0..2 {
            let want = closed_form(kp[j], kd[j], e0[j], 0.0, s.t);
            worst = worst.max((s.error[j] - want).abs());
        }
    }
    assert!(
        worst < 1e-8,
        "largest deviation from the closed form {worst:e}"
    );
    // Not vacuous: the errors did move.
    let last = traj.samples.last().unwrap();
    assert!((last.error[0] - e0[0]).abs() > 0.4);
}

#[test]
fn written_pd_gravity_reproduces_the_built_in_law() {
    // The same run with law = "pd_gravity": the written law τ = K_P (q_d − q) − K_D q̇ + g
    // evaluates to the same numbers (rounding aside), so both runs take the same steps and
    // agree to 1e-9 at every one.
    let builtin = PD_GRAVITY
        .replace(
            "tau = \"KP*(q_d - q) - KD*qdot + g\"",
            "law = \"pd_gravity\"\nq_d = [0.5, -0.4]\nkp = [25, 50]\nkd = [10, 15]",
        )
        .replace("[controller.constants]\nq_d = [0.5, -0.4]\nKP = \"diag([25, 50])\"\nKD = \"diag([10, 15])\"\n", "");
    assert!(builtin.contains("pd_gravity") && !builtin.contains("[controller.constants]"));
    let (_, a) = run(PD_GRAVITY);
    let (_, b) = run(&builtin);
    assert_eq!(a.samples.len(), b.samples.len());
    for (x, y) in a.samples.iter().zip(&b.samples) {
        assert!((x.t - y.t).abs() < 1e-9);
        for i in 0..2 {
            assert!(
                (x.q[i] - y.q[i]).abs() < 1e-9,
                "t = {}: {:?} {:?}",
                x.t,
                x.q,
                y.q
            );
            assert!((x.qd[i] - y.qd[i]).abs() < 1e-9);
            assert!((x.tau[i] - y.tau[i]).abs() < 1e-9);
        }
    }
}

/// g(q) of a model.
fn gravity(m: &solve::model::RobotModel, q: &[f64]) -> DVector<f64> {
    dynamics::gravity(m, &DVector::from_column_slice(q))
}

#[test]
fn a_heavier_plant_leaves_the_steady_error_of_the_equilibrium_equation() {
    // At rest after the quintic motion: g(q) = M̂(q) K_P e + ĝ(q) with e = q_d − q, i.e.
    // e = K_P⁻¹ M̂(q)⁻¹ (g − ĝ)(q). Solved here by fixed-point iteration from e = 0 (a
    // contraction: ‖∂/∂e‖ ≈ ‖K_P⁻¹ M̂⁻¹ ∂(g − ĝ)/∂q‖ < 0.1), independent of the integrator.
    let (inp, traj) = run(MISMATCH);
    let (nominal, plant) = (&inp.model, inp.plant.as_ref().expect("a plant"));
    let q_d = [0.5, -0.4];
    let kp = DMatrix::from_diagonal(&DVector::from_vec(vec![25.0, 50.0]));
    let mut e = DVector::zeros(2);
    for _ in 0..200 {
        let q: Vec<f64> = (0..2).map(|i| q_d[i] - e[i]).collect();
        let m = dynamics::mass_matrix(nominal, &DVector::from_column_slice(&q));
        let dg = gravity(plant, &q) - gravity(nominal, &q);
        e = kp.clone().try_inverse().unwrap() * m.try_inverse().unwrap() * dg;
    }
    let last = traj.samples.last().unwrap();
    assert!(e.norm() > 1e-2, "the mismatch gives a visible offset: {e}");
    for i in 0..2 {
        assert!(
            (last.error[i] - e[i]).abs() < 1e-6,
            "{:?} vs {e}",
            last.error
        );
    }
    assert!(last.qd.iter().all(|v| v.abs() < 1e-6));
}

#[test]
fn a_contact_force_settles_where_the_pd_balances_j_transpose_f() {
    // τ = K_P e − K_D q̇ + g and M q̈ + c + g = τ + J_2ᵀ F: at rest K_P e + J_2(q)ᵀ F = 0,
    // J_2 the Jacobian of the middle of link 2. Checked on the simulated final state.
    let (inp, traj) = run(CONTACT);
    let last = traj.samples.last().unwrap();
    let q = DVector::from_column_slice(&last.q);
    let j = jacobian_point(&inp.model, &q, 1, &Vector3::new(0.5, 0.0, 0.0));
    let f = DVector::from_vec(vec![0.0, -10.0]);
    let jt_f = j.linear.rows(0, 2).transpose() * f;
    let e = DVector::from_column_slice(&last.error);
    let kp_e = DVector::from_vec(vec![25.0 * e[0], 50.0 * e[1]]);
    assert!((kp_e + &jt_f).norm() < 1e-6);
    assert!(e.norm() > 1e-2, "the force moved the arm: {e}");
    assert!((DVector::from_column_slice(&last.tau_ext) - jt_f).norm() < 1e-12);
    // Before t = 1 s nothing acts: the arm rests at q_d.
    let before = traj.samples.iter().rfind(|s| s.t < 1.0).unwrap();
    assert!(
        before.tau_ext.iter().all(|x| *x == 0.0) && before.error.iter().all(|x| x.abs() < 1e-12)
    );
}

/// Runs a variant of the PD + g file and expects exit 2 with every fragment on stderr.
fn bad(name: &str, text: &str, fragments: &[&str]) {
    let path = common::scratch_file("simulation_law", name, text);
    let mut a = solve().arg(&path).assert().code(2);
    for f in fragments {
        a = a.stderr(predicate::str::contains(*f));
    }
}

fn pd_variant(from: &str, to: &str) -> String {
    let body = &PD_GRAVITY[..PD_GRAVITY.find("[expect]").unwrap()];
    assert!(body.contains(from), "{from}");
    body.replace(from, to)
}

const TAU: &str = "tau = \"KP*(q_d - q) - KD*qdot + g\"";

#[test]
fn a_bad_written_law_names_its_key() {
    let cases: &[(&str, String, &[&str])] = &[
        (
            "unknown.toml",
            pd_variant(TAU, "tau = \"KP*(q_d - q) - KD*qdot + gg\""),
            &["controller.tau", "unknown name `gg`", "character"],
        ),
        (
            "parse.toml",
            pd_variant(TAU, "tau = \"KP*(q_d - q\""),
            &["controller.tau"],
        ),
        (
            "size.toml",
            pd_variant(TAU, "tau = \"KP\""),
            &["controller.tau", "2×2", "2 joints"],
        ),
        (
            "qddot.toml",
            pd_variant(TAU, "tau = \"M*qddot + g\""),
            &["controller.tau", "cannot read q̈"],
        ),
        (
            "eig.toml",
            pd_variant(TAU, "tau = \"eig(M) + g\""),
            &["controller.tau", "`eig` has no per-step numeric rule"],
        ),
        (
            "both.toml",
            pd_variant(TAU, "law = \"pd_gravity\"\ntau = \"g\""),
            &["controller.tau", "both `law` and `tau`"],
        ),
        (
            "builtin_key.toml",
            pd_variant(TAU, "tau = \"g\"\nkp = 1"),
            &[
                "controller.kp",
                "does not read `kp`",
                "[controller.constants]",
            ],
        ),
        (
            "no_law.toml",
            pd_variant(TAU, ""),
            &["controller.law", "needs a law"],
        ),
        (
            "constant_kind.toml",
            pd_variant("KP = \"diag([25, 50])\"", "KP = true"),
            &["controller.constants.KP", "a constant is a number"],
        ),
        (
            "constant_singular.toml",
            pd_variant("KP = \"diag([25, 50])\"", "KP = \"inv(zeros(2, 2))\""),
            &["controller.constants.KP", "singular"],
        ),
        (
            "constants_builtin.toml",
            pd_variant(TAU, "law = \"pd_gravity\""),
            &["controller.constants", "belongs to a written law"],
        ),
    ];
    for (name, text, fragments) in cases {
        bad(name, text, fragments);
    }
}

#[test]
fn a_bad_reference_plant_or_disturbance_names_its_key() {
    let tracking = &TRACKING[..TRACKING.find("[expect]").unwrap()];
    let tr = |from: &str, to: &str| {
        assert!(tracking.contains(from), "{from}");
        tracking.replace(from, to)
    };
    let cases: &[(&str, String, &[&str])] = &[
        ("start.toml", tr("q = [0, 0.3]", "q = [0.1, 0.3]"), &["controller.reference.q_d", "does not start at the initial state", "joint 1", "simulation.q_error"]),
        ("start_rate.toml", tr("qdot = [0.6, 0]", "qdot = [0, 0]"), &["controller.reference.qdot_d", "does not start"]),
        // A law that combines q_d with q fails at its `-` (naming `tau`); one that does
        // not read q_d still has its reference checked.
        ("ref_size_law.toml", tr("q_d = \"[0.3*sin(2*t); 0.5 - 0.2*cos(t)]\"", "q_d = \"[0.3*sin(2*t); 0.5; 0]\""), &["controller.tau", "cannot subtract a 3×1 and a 2×1"]),
        ("ref_size.toml", tr("q_d = \"[0.3*sin(2*t); 0.5 - 0.2*cos(t)]\"", "q_d = \"[0.3*sin(2*t); 0.5; 0]\"").replace("tau = \"M*(qddot_d + KD*(qdot_d - qdot) + KP*(q_d - q)) + c + g\"", "tau = \"g\""), &["controller.reference.q_d", "3×1", "2 joints"]),
        ("ref_both.toml", tr("[controller.reference]\n", "[controller.reference]\nprofile = \"quintic\"\n"), &["controller.reference.q_d", "either a `profile`"]),
        ("profile.toml", MISMATCH.replace("profile = \"quintic\"", "profile = \"septic\""), &["controller.reference.profile", "unknown profile"]),
        ("profile_duration.toml", MISMATCH.replace("duration = 2 ", "duration = -2 "), &["controller.reference.duration", "> 0"]),
        ("plant_links.toml", MISMATCH.replace("links = [{ mass = 1.2 }, { mass = 1.5 }]", "links = [{ mass = 1.2 }]"), &["simulation.plant.links", "has 1 tables, [robot] has 2 links"]),
        ("contact_link.toml", CONTACT.replace("link = 2", "link = 3"), &["simulation.contact.link", "from 1 to 2"]),
        ("contact_point.toml", CONTACT.replace("point = 0.5 ", "point = [0.5, 0, 0] "), &["simulation.contact.point", "not 3 numbers"]),
        ("contact_force.toml", CONTACT.replace("force = [0, -10]", "force = [0, -10, 0]"), &["simulation.contact.force"]),
        ("contact_until.toml", CONTACT.replace("from = 1 ", "from = 1\nuntil = 0.5 "), &["simulation.contact.until", "after `from`"]),
        ("fault_size.toml", CONTACT.replace("[simulation.contact]\nlink = 2\npoint = 0.5          # [m] along link 2\nforce = [0, -10]     # [N], base frame\n", "[simulation.fault]\ntau = [1, 2, 3]\n"), &["simulation.fault.tau"]),
    ];
    for (name, text, fragments) in cases {
        bad(name, text, fragments);
    }
}

#[test]
fn a_law_that_fails_during_the_run_says_when_and_where() {
    // inv([q1, 0; 0, 1]) is singular at q1 = 0, the initial state: exit 2 naming the key
    // and the time, never a NaN.
    let text = pd_variant(TAU, "tau = \"inv([q1, 0; 0, 1])*g\"");
    bad(
        "runtime.toml",
        &text,
        &["controller.tau at t = 0", "singular", "hint"],
    );
}
