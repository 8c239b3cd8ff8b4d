//! Cross-checks of `cartesian_feedback_linearization` against independent numerics: the
//! exact law (τ = M a + c + g with a = adj(J)(…)/det J) at random states equals
//! M J⁻¹ (ẍ_d + K_D (ẋ_d − J q̇) + K_P (x_d − f(q)) − J̇ q̇) + c + g of the numeric
//! kinematics and dynamics (`algorithms::kinematics`, `algorithms::dynamics`), and the
//! closed loop integrated with `numerics::ode` follows ë + K_D ė + K_P e = 0 in
//! Cartesian space.

use nalgebra::DVector;
use solve::algorithms::{dynamics, kinematics};
use solve::numerics::ode::{Dopri5, Tolerances};
use solve::problem::{self, Env};
use solve::solvers::control::compute::{self, ControlOutcome as Outcome};
use solve::solvers::control::input;
use solve::symbolic::{compile_set, CompiledSet, Var};

const ROBOT: &str = r#"
solver = "control"
[robot]
type = "planar"
gravity = [0, -9.81]
links = [
  { joint = "R", length = 1, mass = 10, com = 0.5, inertia = 0.8 },
  { joint = "R", length = 0.8, mass = 6, com = 0.4, inertia = 0.3 },
]
"#;

fn setup(law: &str) -> (solve::model::RobotModel, Outcome) {
    let p = problem::parse_str("cfl.toml", &format!("{ROBOT}\n[law]\n{law}")).unwrap();
    let out = compute::run(&input::read(&p).unwrap()).unwrap();
    let env = Env::new(&p, &|_| 1.0).unwrap();
    let model = problem::robot::build(&env, p.doc.robot.as_ref().unwrap()).unwrap();
    (model, out)
}

/// q1, q̇1, q2, q̇2, then p_d, dp_d, ddp_d, a (two each).
fn vars() -> Vec<Var> {
    let mut v: Vec<Var> = (1..=2u16).flat_map(|i| [Var::q(i), Var::qd(i)]).collect();
    for name in ["p_d", "dp_d", "ddp_d", "a"] {
        v.extend((1..=2).map(|i| Var::free(&format!("{name}{i}"))));
    }
    v
}

/// The compiled τ, adj(J)(…) and det J of the law.
fn compiled(out: &Outcome) -> (CompiledSet, CompiledSet, CompiledSet) {
    let vs = vars();
    let sig = |k: &str| {
        let s = out.law.signals.iter().find(|s| s.key == k).unwrap();
        compile_set(&s.value, &vs).unwrap()
    };
    let tau = compile_set(&out.law.tau, &vs).unwrap();
    (tau, sig("adj_J_w"), sig("det_J"))
}

/// τ of the exact law at (q, q̇, x_d, ẋ_d, ẍ_d): a = adj(J)(…)/det J, then τ(q, q̇, a).
fn exact_tau(c: &(CompiledSet, CompiledSet, CompiledSet), x: &mut [f64]) -> Vec<f64> {
    let adj = c.1.eval(x);
    let det = c.2.eval(x)[0];
    x[10] = adj[0] / det;
    x[11] = adj[1] / det;
    c.0.eval(x)
}

/// The independent numeric law.
fn numeric_tau(
    m: &solve::model::RobotModel,
    x: &[f64],
    kp: [f64; 2],
    kd: [f64; 2],
) -> DVector<f64> {
    let q = DVector::from_vec(vec![x[0], x[2]]);
    let qd = DVector::from_vec(vec![x[1], x[3]]);
    let (j, jdq, _) = kinematics::task_terms(m, "position", &q, &qd).unwrap();
    let (px, py, _) = kinematics::planar_pose(m, &q);
    let dx = &j * &qd;
    let v = DVector::from_fn(2, |i, _| {
        let p = [px, py][i];
        x[8 + i] + kd[i] * (x[6 + i] - dx[i]) + kp[i] * (x[4 + i] - p) - jdq[i]
    });
    let a = j.lu().solve(&v).unwrap();
    dynamics::mass_matrix(m, &q) * a
        + dynamics::velocity_terms(m, &q, &qd)
        + dynamics::gravity(m, &q)
}

/// Deterministic pseudo-random numbers in [−1, 1].
fn rng(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

#[test]
fn the_exact_cartesian_linearization_equals_the_numeric_law() {
    let (model, out) =
        setup("scheme = \"cartesian_feedback_linearization\"\nkp = [25, 16]\nkd = [10, 8]\n");
    let c = compiled(&out);
    let (mut seed, mut checked) = (11, 0);
    while checked < 50 {
        let mut x: Vec<f64> = (0..12).map(|_| 2.0 * rng(&mut seed)).collect();
        if x[2].sin().abs() < 0.2 {
            continue; // near det J = l1 l2 sin q2 = 0 the comparison is ill-conditioned
        }
        let want = numeric_tau(&model, &x, [25.0, 16.0], [10.0, 8.0]);
        let got = exact_tau(&c, &mut x);
        for i in 0..2 {
            // both sides are the same closed form in floating point: 1e-9 relative
            assert!(
                (got[i] - want[i]).abs() <= 1e-9 * (1.0 + want[i].abs()),
                "{got:?} vs {want}"
            );
        }
        checked += 1;
    }
}

/// x_d(t) = (1.2 + 0.2 sin t, 0.5 + 0.2 cos t) and its first two derivatives.
fn reference(t: f64) -> [[f64; 2]; 3] {
    let (s, c) = t.sin_cos();
    [
        [1.2 + 0.2 * s, 0.5 + 0.2 * c],
        [0.2 * c, -0.2 * s],
        [-0.2 * s, -0.2 * c],
    ]
}

#[test]
fn the_cartesian_linearized_loop_follows_the_cartesian_error_dynamics() {
    let (model, out) = setup("scheme = \"cartesian_feedback_linearization\"\nkp = 4\nkd = 4\n");
    let c = compiled(&out);
    let q0 = [0.1, 1.3];
    let (px, py, _) = kinematics::planar_pose(&model, &DVector::from_column_slice(&q0));
    let r0 = reference(0.0);
    // s² + 4s + 4 per direction: e(t) = (e0 + (ė0 + 2 e0) t) e^{−2t}, at rest at t = 0.
    let (e0, de0) = ([r0[0][0] - px, r0[0][1] - py], r0[1]);
    let mut f = |t: f64, y: &[f64], dy: &mut [f64]| {
        let r = reference(t);
        let mut x = vec![y[0], y[2], y[1], y[3]];
        x.extend([
            r[0][0], r[0][1], r[1][0], r[1][1], r[2][0], r[2][1], 0.0, 0.0,
        ]);
        let tau = DVector::from_vec(exact_tau(&c, &mut x));
        let (q, qd) = (
            DVector::from_column_slice(&y[..2]),
            DVector::from_column_slice(&y[2..]),
        );
        let rhs = tau - dynamics::velocity_terms(&model, &q, &qd) - dynamics::gravity(&model, &q);
        let qdd = dynamics::mass_matrix(&model, &q).lu().solve(&rhs).unwrap();
        dy[..2].copy_from_slice(qd.as_slice());
        dy[2..].copy_from_slice(qdd.as_slice());
    };
    let tol = Tolerances {
        rtol: 1e-10,
        atol: 1e-12,
    };
    let mut s = Dopri5::new(&mut f, 0.0, &[q0[0], q0[1], 0.0, 0.0], tol, 0.01).unwrap();
    let mut worst: f64 = 0.0;
    while s.t < 5.0 {
        s.step(&mut f, 5.0).unwrap();
        let (px, py, _) = kinematics::planar_pose(&model, &DVector::from_column_slice(&s.y[..2]));
        let r = reference(s.t);
        for (i, p) in [px, py].into_iter().enumerate() {
            let want = (e0[i] + (de0[i] + 2.0 * e0[i]) * s.t) * (-2.0 * s.t).exp();
            worst = worst.max((r[0][i] - p - want).abs());
        }
    }
    // integration tolerance (rtol 1e-10, atol 1e-12) over 5 s: 1e-7
    assert!(
        worst < 1e-7,
        "the Cartesian error leaves ë + 4ė + 4e = 0 by {worst}"
    );
    assert!(
        e0[0].abs() + e0[1].abs() > 0.1,
        "the test starts with a real error"
    );
}
