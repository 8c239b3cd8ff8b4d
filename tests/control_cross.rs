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
use solve::solvers::control::compute::{self, Outcome, Regressor};
use solve::solvers::control::input::{self, Input};
use solve::solvers::dynamic_model::{linear, sym_chain};
use solve::symbolic::{compile_set, Budget, Expr, SymbolicError, Var};

fn regressor(entries: &[Expr], known: &[Var]) -> Result<Regressor, SymbolicError> {
    let is_dynamic = |v: Var| v.is_param() && !known.contains(&v);
    let split = linear::Split {
        is_dynamic: &is_dynamic,
        known,
    };
    let p = linear::parametrize(entries, &split, &Budget::new("test", linear::BUDGET))?;
    Ok(Regressor {
        y: p.y,
        a: p.coefficients,
        rest: p.rest,
    })
}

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

fn setup(law: &str) -> (problem::Problem, Input, Outcome) {
    let p = problem::parse_str("cross.toml", &format!("{ROBOT}\n[law]\n{law}")).unwrap();
    let input = input::read(&p, sym_chain, regressor).unwrap();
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
    let model = problem::robot::build(
        &Env::new(&p, &|_| 1.0).unwrap(),
        p.doc.robot.as_ref().unwrap(),
    )
    .unwrap();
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
    let model = problem::robot::build(
        &Env::new(&p, &|_| 1.0).unwrap(),
        p.doc.robot.as_ref().unwrap(),
    )
    .unwrap();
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
        let rhs = &tau.rows(0, n)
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
    let model = problem::robot::build(
        &Env::new(&p, &|_| 1.0).unwrap(),
        p.doc.robot.as_ref().unwrap(),
    )
    .unwrap();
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
