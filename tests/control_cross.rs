//! Cross-checks of the control solver against independent numerics: the exact
//! feedback-linearization law at random states equals M(q) v + c + g of the numeric
//! dynamics (`algorithms::dynamics`); α is never below a dense grid's maximum of
//! ‖∂g/∂q‖ (finite differences of the numeric g); the feedback-linearized closed loop,
//! integrated with `numerics::ode`, follows ë + K_D ė + K_P e = 0; the adaptive law keeps
//! V non-increasing along a simulation.

use nalgebra::{DMatrix, DVector};
use solve::algorithms::dynamics;
use solve::numerics::ode::{Dopri5, Tolerances};
use solve::problem::{self, Env};
use solve::solvers::control::compute::{self, ControlOutcome as Outcome};
use solve::solvers::control::input::{self, ControlInput as Input};
use solve::symbolic::{compile_set, Var};

const ROBOT: &str = r#"
solver = "control"
[robot]
type = "planar"
gravity = [0, -9.81]
links = [
  { joint = "R", length = 1, mass = 10, com = 0.5, inertia = 0.8 },
  { joint = "R", length = 0.8, mass = 6, com = 0.4, inertia = 0.3 },
  { joint = "R", length = 0.5, mass = 3, com = 0.25, inertia = 0.06 },
]
"#;

/// The numeric model of the file's robot (dynamics.rs takes it).
fn numeric_model(p: &problem::Problem) -> solve::model::RobotModel {
    let env = Env::new(p, &|_| 1.0).unwrap();
    problem::robot::build(&env, p.doc.robot.as_ref().unwrap()).unwrap()
}

fn setup(law: &str) -> (problem::Problem, Input, Outcome) {
    let p = problem::parse_str("cross.toml", &format!("{ROBOT}\n[law]\n{law}")).unwrap();
    let input = input::read(&p).unwrap();
    let out = compute::run(&input).unwrap();
    (p, input, out)
}

/// Deterministic pseudo-random numbers in [−1, 1].
fn rng(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

fn vars(names: &[&str], n: usize) -> Vec<Var> {
    let mut v: Vec<Var> = (1..=n as u16)
        .flat_map(|i| [Var::q(i), Var::qd(i)])
        .collect();
    for name in names {
        v.extend((1..=n).map(|i| Var::free(&format!("{name}{i}"))));
    }
    v
}

#[test]
fn the_exact_feedback_linearization_equals_the_numeric_law() {
    let (p, _, out) =
        setup("scheme = \"feedback_linearization\"\nkp = [25, 16, 9]\nkd = [10, 8, 6]\n");
    let model = numeric_model(&p);
    let vs = vars(&["e", "de", "ddq_d"], 3);
    let law = compile_set(&out.law.tau, &vs).unwrap();
    let mut seed = 7;
    for _ in 0..50 {
        let x: Vec<f64> = (0..vs.len()).map(|_| 2.0 * rng(&mut seed)).collect();
        let q = DVector::from_fn(3, |i, _| x[2 * i]);
        let qd = DVector::from_fn(3, |i, _| x[2 * i + 1]);
        let e = DVector::from_fn(3, |i, _| x[6 + i]);
        let de = DVector::from_fn(3, |i, _| x[9 + i]);
        let a = DVector::from_fn(3, |i, _| x[12 + i]);
        let kp = DVector::from_vec(vec![25.0, 16.0, 9.0]);
        let kd = DVector::from_vec(vec![10.0, 8.0, 6.0]);
        let v = a + kd.component_mul(&de) + kp.component_mul(&e);
        let want = dynamics::mass_matrix(&model, &q) * v
            + dynamics::velocity_terms(&model, &q, &qd)
            + dynamics::gravity(&model, &q);
        let got = law.eval(&x);
        for i in 0..3 {
            assert!(
                (got[i] - want[i]).abs() <= 1e-9 * (1.0 + want[i].abs()),
                "{got:?} vs {want}"
            );
        }
    }
}

#[test]
fn alpha_is_never_below_a_dense_grid_maximum() {
    let (p, _, out) =
        setup("scheme = \"pd_gravity_desired\"\nq_d = [0, 0, 0]\nkp = 300\nkd = 30\n");
    let alpha = out.alpha.unwrap().number.unwrap();
    let model = numeric_model(&p);
    let (k, h) = (20, 1e-6);
    let mut max: f64 = 0.0;
    for idx in 0..k * k * k {
        let q = DVector::from_vec(vec![
            (idx % k) as f64,
            ((idx / k) % k) as f64,
            (idx / (k * k)) as f64,
        ]) * (2.0 * std::f64::consts::PI / k as f64);
        let mut dg = DMatrix::zeros(3, 3);
        for j in 0..3 {
            let mut dq = DVector::zeros(3);
            dq[j] = h;
            dg.set_column(
                j,
                &((dynamics::gravity(&model, &(&q + &dq))
                    - dynamics::gravity(&model, &(&q - &dq)))
                    / (2.0 * h)),
            );
        }
        max = max.max(dg.singular_values().max());
    }
    assert!(alpha >= max - 1e-6, "α = {alpha} < grid max {max}");
    assert!(
        alpha <= 1.5 * max,
        "α = {alpha} far above the grid max {max} (the bound is loose)"
    );
}

/// Integrates the robot under a law τ(t, q, q̇) with the numeric dynamics.
fn integrate(
    model: &solve::model::RobotModel,
    y0: &[f64],
    t_end: f64,
    law: &dyn Fn(f64, &[f64]) -> DVector<f64>,
    mut each: impl FnMut(f64, &[f64]),
) {
    let n = model.dof();
    let mut f = |t: f64, y: &[f64], dy: &mut [f64]| {
        let q = DVector::from_column_slice(&y[..n]);
        let qd = DVector::from_column_slice(&y[n..2 * n]);
        let tau = law(t, y);
        let rhs = tau.rows(0, n)
            - dynamics::velocity_terms(model, &q, &qd)
            - dynamics::gravity(model, &q);
        let qdd = dynamics::mass_matrix(model, &q).lu().solve(&rhs).unwrap();
        dy[..n].copy_from_slice(qd.as_slice());
        dy[n..2 * n].copy_from_slice(qdd.as_slice());
        dy[2 * n..].copy_from_slice(&tau.as_slice()[n..]);
    };
    let tol = Tolerances {
        rtol: 1e-10,
        atol: 1e-12,
    };
    let mut s = Dopri5::new(&mut f, 0.0, y0, tol, 0.01).unwrap();
    while s.t < t_end {
        s.step(&mut f, t_end).unwrap();
        each(s.t, &s.y);
    }
}

#[test]
fn the_feedback_linearized_loop_follows_the_linear_error_dynamics() {
    let (p, _, out) = setup("scheme = \"feedback_linearization\"\nkp = 4\nkd = 4\n");
    let model = numeric_model(&p);
    let vs = vars(&["e", "de", "ddq_d"], 3);
    let law = compile_set(&out.law.tau, &vs).unwrap();
    // q_d(t) = (sin t, cos t, 0.5 sin 2t); start at rest at 0: e(0) = (0, 1, 0), ė(0) = (1, 0, 1).
    let qd = |t: f64| {
        [
            (t.sin(), t.cos(), -t.sin()),
            (t.cos(), -t.sin(), -t.cos()),
            (
                0.5 * (2.0 * t).sin(),
                (2.0 * t).cos(),
                -2.0 * (2.0 * t).sin(),
            ),
        ]
    };
    let tau = |t: f64, y: &[f64]| {
        let r = qd(t);
        let mut x = Vec::new();
        (0..3).for_each(|i| x.extend([y[i], y[3 + i]]));
        x.extend((0..3).map(|i| r[i].0 - y[i]));
        x.extend((0..3).map(|i| r[i].1 - y[3 + i]));
        x.extend((0..3).map(|i| r[i].2));
        DVector::from_vec(law.eval(&x))
    };
    // s² + 4s + 4: e(t) = (e0 + (ė0 + 2 e0) t) e^{−2t}.
    let (e0, de0) = ([0.0, 1.0, 0.0], [1.0, 0.0, 1.0]);
    let mut worst: f64 = 0.0;
    integrate(&model, &[0.0; 6], 5.0, &tau, |t, y| {
        let r = qd(t);
        for i in 0..3 {
            let want = (e0[i] + (de0[i] + 2.0 * e0[i]) * t) * (-2.0 * t).exp();
            worst = worst.max((r[i].0 - y[i] - want).abs());
        }
    });
    assert!(
        worst < 1e-7,
        "the error leaves the linear dynamics by {worst}"
    );
}

#[test]
fn the_adaptive_law_keeps_v_non_increasing() {
    let text = r#"
solver = "control"
[symbols]
m1 = { description = "mass 1", value = 2 }
m2 = { description = "mass 2", value = 1.5 }
I1 = { description = "inertia 1", value = 0.2 }
I2 = { description = "inertia 2", value = 0.1 }
[robot]
type = "planar"
gravity = [0, -9.81]
links = [
  { joint = "R", length = 1, mass = "m1", com = 0.5, inertia = "I1" },
  { joint = "R", length = 0.8, mass = "m2", com = 0.4, inertia = "I2" },
]
[law]
scheme = "adaptive_slotine_li"
kp = 20
kd = 10
"#;
    let p = problem::parse_str("adaptive.toml", text).unwrap();
    let input = input::read(&p).unwrap();
    let out = compute::run(&input).unwrap();
    let model = numeric_model(&p);
    let r = out.law.regressor.as_ref().unwrap();
    let na = r.a.len();
    let params: Vec<Var> = ["m1", "m2", "I1", "I2"]
        .iter()
        .map(|s| Var::param(s))
        .collect();
    let a_true = compile_set(&r.a, &params)
        .unwrap()
        .eval(&[2.0, 1.5, 0.2, 0.1]);
    let mut vs = vars(&["e", "de", "dq_r", "ddq_r"], 2);
    vs.extend((1..=na).map(|i| Var::free(&format!("ah{i}"))));
    let law = compile_set(&out.law.tau, &vs).unwrap();
    let update = compile_set(out.law.update.as_ref().unwrap(), &vs).unwrap();
    let (kp, kd, gamma) = (20.0, 10.0, 2.0);
    let lam = kp / kd;
    let qd = |t: f64| {
        [
            (t.sin(), t.cos(), -t.sin()),
            (
                (2.0 * t).cos(),
                -2.0 * (2.0 * t).sin(),
                -4.0 * (2.0 * t).cos(),
            ),
        ]
    };
    // y = (q, q̇, â): the signals at (t, y), then τ and dâ/dt.
    let point = |t: f64, y: &[f64]| {
        let r = qd(t);
        let mut x = Vec::new();
        (0..2).for_each(|i| x.extend([y[i], y[2 + i]]));
        let e: Vec<f64> = (0..2).map(|i| r[i].0 - y[i]).collect();
        let de: Vec<f64> = (0..2).map(|i| r[i].1 - y[2 + i]).collect();
        x.extend(&e);
        x.extend(&de);
        x.extend((0..2).map(|i| r[i].1 + lam * e[i]));
        x.extend((0..2).map(|i| r[i].2 + lam * de[i]));
        x.extend(&y[4..]);
        (x, e, de)
    };
    let tau = |t: f64, y: &[f64]| {
        let (x, _, _) = point(t, y);
        let mut v = law.eval(&x);
        v.extend(update.eval(&x).iter().map(|u| gamma * u));
        DVector::from_vec(v)
    };
    let lyapunov = |t: f64, y: &[f64]| {
        let (_, e, de) = point(t, y);
        let s = DVector::from_fn(2, |i, _| de[i] + lam * e[i]);
        let m = dynamics::mass_matrix(&model, &DVector::from_column_slice(&y[..2]));
        let at: f64 = (0..na).map(|k| (y[4 + k] - a_true[k]).powi(2)).sum();
        0.5 * (s.transpose() * m * &s)[0] + kp * (e[0] * e[0] + e[1] * e[1]) + 0.5 * at / gamma
    };
    let mut y0 = vec![0.0; 4];
    y0.extend(a_true.iter().map(|a| 0.5 * a));
    let (mut last, first) = (lyapunov(0.0, &y0), lyapunov(0.0, &y0));
    let mut worst: f64 = 0.0;
    integrate(&model, &y0, 5.0, &tau, |t, y| {
        let v = lyapunov(t, y);
        worst = worst.max(v - last);
        last = v;
    });
    assert!(worst <= 1e-8 * first, "V grew by {worst} (V(0) = {first})");
    assert!(
        last < 0.5 * first,
        "V decreased from {first} only to {last}"
    );
}
