//! Cross-checks of the timing solvers against closed forms and against an independent
//! evaluation of the torque (full Newton–Euler with gravity) on a dense time grid.

use nalgebra::DVector;
use solve::algorithms::dynamics::rnea;
use solve::algorithms::trajectory::Shape;
use solve::problem::{parse_str, robot, Env};
use solve::report::Report;

fn run(text: &str) -> Report {
    let p = parse_str("test.toml", text).expect("valid problem file");
    solve::solvers::solve(&p).unwrap_or_else(|e| panic!("{e:#}"))
}

fn num(r: &Report, path: &str) -> f64 {
    r.item(path)
        .unwrap_or_else(|| panic!("{path} missing"))
        .value
        .numbers()[0]
}

fn pendulum(gravity: f64, profile: &str, bound: f64) -> String {
    format!(
        r#"solver = "time_scaling"
[robot]
type = "planar"
gravity = [{gravity}, 0]
links = [{{ joint = "R", length = 1, mass = 3, com = 0.5, inertia = 0.75 }}]
[trajectory]
start = [0]
goal = ["pi"]
{profile}
[bounds]
torque = {bound}
"#
    )
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs()
}

#[test]
fn closed_forms_without_gravity() {
    // I = 1.5, Δ = π, u = 20: T = √(|Δ| I max|σ''| / u) for each shape.
    let (i, d, u): (f64, f64, f64) = (1.5, std::f64::consts::PI, 20.0);
    let cases = [
        ("profile = \"cubic\"", 6.0),
        ("profile = \"bang_bang\"", 4.0),
        // Quintic: max σ'' = 10/√3 at τ = ½ − √3/6, between grid points.
        ("profile = \"quintic\"", 10.0 / 3f64.sqrt()),
        (
            "profile = \"trapezoidal\"\naccel_fraction = 0.2",
            1.0 / (0.2 * 0.8),
        ),
    ];
    for (profile, peak) in cases {
        let r = run(&pendulum(0.0, profile, u));
        let t = num(&r, "minimum_time.T_min");
        let expected = (d * i * peak / u).sqrt();
        // Tolerance: golden-section refinement to 1e-13 in τ; the extremum is quadratic.
        assert!(close(t, expected, 1e-10), "{profile}: {t} vs {expected}");
    }
}

#[test]
fn cubic_pendulum_matches_the_official_closed_form_when_it_binds_at_start() {
    // See: Robotics 2, 13 Feb 2023, Ex. 2, eq. (13): T_min = √(6πI/u_max) = 1.1890 s.
    let r = run(&pendulum(9.81, "profile = \"cubic\"", 20.0));
    let t = num(&r, "minimum_time.T_min");
    assert!(close(
        t,
        (6.0 * std::f64::consts::PI * 1.5 / 20.0).sqrt(),
        1e-12
    ));
    assert_eq!(
        r.item("minimum_time.binds_at_start").unwrap().value,
        solve::report::Value::Bool(true)
    );
}

/// Dense check: at T_min the torque of every joint stays within its bound and touches
/// it at the reported instant. The torque here is full Newton–Euler with gravity on the
/// analytic trajectory, independent of the solver's split into parts.
fn dense_check(text: &str, shape: Shape) {
    let p = parse_str("test.toml", text).unwrap();
    let r = solve::solvers::solve(&p).unwrap();
    let env = Env::new(&p, &|_| 1.0).unwrap();
    let model = robot::build(&env, p.doc.robot.as_ref().unwrap()).unwrap();
    let tr = p.doc.trajectory.as_ref().unwrap();
    let n = model.dof();
    let q0 = DVector::from_vec(env.vec(&tr.start, "s", Some(n)).unwrap());
    let q1 = DVector::from_vec(env.vec(&tr.goal, "g", Some(n)).unwrap());
    let dq = &q1 - &q0;
    let u = r.item("dynamics.bound").unwrap().value.numbers();
    let t = num(&r, "minimum_time.T_min");
    let frac = num(&r, "minimum_time.binding_fraction");
    let joint = num(&r, "minimum_time.binding_joint") as usize - 1;
    let torque = |tau: f64| {
        let s = shape.eval(tau);
        rnea(
            &model,
            &(&q0 + &dq * s.s),
            &(&dq * (s.ds / t)),
            &(&dq * (s.dds / (t * t))),
        )
    };
    let mut worst = 0.0f64;
    for k in 0..=20_000 {
        let tau = torque(k as f64 / 20_000.0);
        for i in 0..n {
            worst = worst.max(tau[i].abs() / u[i]);
        }
    }
    // Tolerance 1e-9: T_min is exact up to the refinement's 1e-13 in τ.
    assert!(worst <= 1.0 + 1e-9, "the bound is exceeded: {worst}");
    let at = torque(frac)[joint].abs() / u[joint];
    assert!(
        at >= 1.0 - 1e-9,
        "the bound is not touched at the instant: {at}"
    );
}

#[test]
fn the_bound_is_touched_at_the_instant_and_never_exceeded_pendulum() {
    // u_max = 16: the bound binds mid-motion (t/T ≈ 0.4057), not at t = 0.
    let text = pendulum(9.81, "profile = \"cubic\"", 16.0);
    let r = run(&text);
    assert!(num(&r, "minimum_time.binding_fraction") > 0.3);
    dense_check(&text, Shape::Cubic);
}

#[test]
fn the_bound_is_touched_at_the_instant_and_never_exceeded_puma() {
    let text = include_str!("../bench/puma560_quintic.toml");
    dense_check(text, Shape::Quintic);
}

#[test]
fn binding_elsewhere_matches_a_brute_force_scan() {
    // Independent: x(τ) = (u − g(τ))/a(τ) for the cubic pendulum, scanned on 10⁶ points.
    let r = run(&pendulum(9.81, "profile = \"cubic\"", 16.0));
    let pi = std::f64::consts::PI;
    let mut best = f64::INFINITY;
    for k in 0..500_000 {
        let t = k as f64 / 1_000_000.0;
        let a = 1.5 * pi * (6.0 - 12.0 * t);
        let g = 14.715 * (pi * (3.0 * t * t - 2.0 * t * t * t)).sin();
        best = best.min((16.0 - g) / a);
    }
    // Tolerance: the scan's step 1e-6 at a quadratic minimum changes x by O(1e-12).
    assert!(close(
        num(&r, "minimum_time.T_min"),
        1.0 / best.sqrt(),
        1e-9
    ));
}

#[test]
fn scaling_factor_is_t_min_over_t() {
    let text = format!(
        "{}[scaling]\nduration = 0.8\n",
        pendulum(9.81, "profile = \"cubic\"", 16.0)
    );
    let r = run(&text);
    let k = num(&r, "scaling.k");
    assert!(close(k, num(&r, "minimum_time.T_min") / 0.8, 1e-12));
    // A feasible duration gives k < 1.
    let r = run(&text.replace("duration = 0.8", "duration = 3"));
    assert!(num(&r, "scaling.k") < 1.0);
}

#[test]
fn cartesian_path_of_a_cartesian_robot_equals_the_joint_line() {
    let robot = r#"solver = "time_scaling"
[robot]
type = "planar"
gravity = [0, -9.81]
links = [
  { joint = "P", angle = 0, mass = 4 },
  { joint = "P", angle = "pi/2", mass = 2 },
]
[bounds]
torque = [30, 40]
[trajectory]
start = [0, 0]
goal = [1, 0.5]
profile = "quintic"
"#;
    let joint = num(&run(robot), "minimum_time.T_min");
    let cart = num(
        &run(&robot.replace("profile =", "space = \"cartesian\"\nprofile =")),
        "minimum_time.T_min",
    );
    assert!(close(joint, cart, 1e-10), "{joint} vs {cart}");
}

#[test]
fn cartesian_path_of_a_2r_arm_runs() {
    let r = run(r#"solver = "time_scaling"
[robot]
type = "planar"
gravity = [0, -9.81]
links = [
  { joint = "R", length = 1, mass = 2, com = 0.5, inertia = 0.1667 },
  { joint = "R", length = 1, mass = 2, com = 0.5, inertia = 0.1667 },
]
[trajectory]
space = "cartesian"
start = ["pi/6", "pi/2"]
goal = ["pi/3", "pi/4"]
profile = "cubic"
[bounds]
torque = 60
"#);
    assert!(num(&r, "minimum_time.T_min") > 0.0);
    assert!(num(&r, "trajectory.length") > 0.0);
}

#[test]
fn bang_bang_with_gravity_matches_the_double_integrator() {
    // A vertical prismatic axis (up), m = 2 kg, |τ| ≤ 50 N, rise D = 0.7 m.
    let r = run(r#"solver = "time_scaling"
[robot]
type = "planar"
gravity = [0, -9.81]
links = [{ joint = "P", angle = "pi/2", mass = 2 }]
[trajectory]
start = [0]
goal = [0.7]
profile = "minimum_time"
[bounds]
torque = 50
"#);
    let (acc, dec): (f64, f64) = ((50.0 - 2.0 * 9.81) / 2.0, (50.0 + 2.0 * 9.81) / 2.0);
    // Normalized s ∈ [0, 1]: rates divided by D.
    let d: f64 = 0.7;
    let t = (2.0 * d * (acc + dec) / (acc * dec)).sqrt();
    let t1 = (2.0 * d * dec / (acc * (acc + dec))).sqrt();
    assert!(close(num(&r, "line.T"), t, 1e-12));
    assert!(close(num(&r, "line.t_switch"), t1, 1e-12));
    assert!(close(num(&r, "axes.T_star"), t, 1e-12));
}

#[test]
fn decoupled_axes_of_a_cartesian_robot() {
    let r = run(r#"solver = "time_scaling"
[robot]
type = "planar"
gravity = [0, -9.81]
links = [
  { joint = "P", angle = 0, mass = 4 },
  { joint = "P", angle = "pi/2", mass = 2 },
]
[trajectory]
start = [0, 0]
goal = [1, 0.5]
profile = "minimum_time"
[bounds]
torque = [30, 40]
velocity = [10, 1]
"#);
    // x: m = 6, no gravity, bang-bang: T = 2√(1·6/30).
    let tx = 2.0 * (6.0f64 / 30.0).sqrt();
    // y: m = 2, up against gravity, v ≤ 1: bang-coast-bang.
    let (acc, dec) = ((40.0 - 2.0 * 9.81) / 2.0, (40.0 + 2.0 * 9.81) / 2.0);
    let ty = 0.5 + 1.0 / (2.0 * acc) + 1.0 / (2.0 * dec);
    let times = r.item("axes.T").unwrap().value.numbers();
    assert!(
        close(times[0], tx, 1e-12) && close(times[1], ty, 1e-12),
        "{times:?}"
    );
    assert!(close(num(&r, "axes.T_star"), tx.max(ty), 1e-12));
    assert_eq!(
        r.item("axes.straight").unwrap().value,
        solve::report::Value::Bool(false)
    );
    // The straight line is slower than the decoupled optimum.
    assert!(num(&r, "line.T") >= num(&r, "axes.T_star") - 1e-12);
}

fn team(gravity: &str, mp: f64, ma: [f64; 2], mb: [f64; 2], ua: f64, ub: f64, l: f64) -> String {
    format!(
        r#"solver = "cooperative"
[team]
gravity = {gravity}
payload_mass = {mp}
start = [0, 0]
goal = [{l}, 0]
robots = [
  {{ name = "A", axes = ["x", "y"], masses = [{}, {}], force_max = {ua} }},
  {{ name = "B", axes = ["x", "-y"], masses = [{}, {}], force_max = {ub} }},
]
"#,
        ma[0], ma[1], mb[0], mb[1]
    )
}

#[test]
fn cooperative_minimum_time_matches_the_official_closed_form() {
    // See: Robotics 2, 4 Feb 2021, Ex. 2: T* = 2√(L m_tot/τ_max), τ_A2 = −τ_B2 = ½(m_p + m_A2 + m_B2) g0.
    for (mp, ma, mb, ua, ub, l) in [
        (2.0, [5.0, 3.0], [5.0, 3.0], 100.0, 100.0, 1.0),
        (1.3, [4.2, 2.1], [6.0, 1.7], 80.0, 120.0, 2.5),
        (0.0, [1.0, 1.0], [2.0, 0.5], 30.0, 30.0, 0.4),
    ] {
        let r = run(&team("[0, -9.81]", mp, ma, mb, ua, ub, l));
        let m_tot = mp + ma[0] + ma[1] + mb[0] + mb[1];
        let t = 2.0 * (l * m_tot / (ua + ub)).sqrt();
        assert!(close(num(&r, "minimum_time.T_star"), t, 1e-12));
        let acc = r.item("forces.tau_accel").unwrap().value.numbers();
        let half = 0.5 * (mp + ma[1] + mb[1]) * 9.81;
        assert!(close(acc[0], ua, 1e-12) && close(acc[2], ub, 1e-12));
        assert!(close(acc[1], half, 1e-12) && close(acc[3], -half, 1e-12));
    }
}

#[test]
fn cooperative_in_a_horizontal_plane_needs_no_vertical_force() {
    let r = run(&team(
        "[0, 0]",
        2.0,
        [5.0, 3.0],
        [5.0, 3.0],
        100.0,
        100.0,
        1.0,
    ));
    let acc = r.item("forces.tau_accel").unwrap().value.numbers();
    assert_eq!((acc[1], acc[3]), (0.0, 0.0));
}

#[test]
fn cooperative_weight_beyond_one_robot_moves_to_the_other() {
    // B's vertical joint saturates at 30 N: A carries the rest of the 78.48 N.
    let r = run(&team(
        "[0, -9.81]",
        2.0,
        [5.0, 3.0],
        [5.0, 3.0],
        100.0,
        30.0,
        1.0,
    ));
    let acc = r.item("forces.tau_accel").unwrap().value.numbers();
    assert!(close(acc[3], -30.0, 1e-12));
    assert!(close(acc[1], 8.0 * 9.81 - 30.0, 1e-12));
}
