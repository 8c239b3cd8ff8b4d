//! Controller states (`[controller.states]`) and the regressor built-ins `Y`, `a_Y` of a
//! written law, checked against independent computations: Y a_Y = M q̈_r + S q̇_r + g of
//! the numeric model (CRBA, Christoffel S, Newton–Euler g) at random states on a planar
//! arm with an off-axis centre of mass and on a spatial DH arm; along the adaptive
//! Slotine–Li loop V = ½ sᵀM s + ½ ãᵀΓ⁻¹ã never increases and the tracking error
//! converges; with Γ = 0 and â(0) = a the loop is the passivity law written with M, S, g;
//! a state without a filter (ż = −k z + k q) follows its closed form; bad input exits 2
//! naming the key.

use nalgebra::DVector;
use predicates::prelude::*;
use solve::algorithms::closed_loop::Trajectory;
use solve::algorithms::dynamics;
use solve::problem::{parse_str, Env};
use solve::solvers::simulation::{compute, input};

mod common;
use common::solve;

const ADAPTIVE: &str = include_str!("../examples/simulation/adaptive_slotine_li.toml");

fn read(text: &str) -> input::SimulationInput {
    let p = parse_str("test.toml", text).expect("parses");
    let env = Env::new(&p, &|_| 1.0).expect("binds");
    input::read(&env).expect("a valid file")
}

fn run(text: &str) -> (input::SimulationInput, Trajectory) {
    let inp = read(text);
    let traj = compute::run(&inp).expect("runs");
    (inp, traj)
}

fn user(inp: &input::SimulationInput) -> &input::UserLaw {
    match &inp.law {
        input::LawInput::User(u) => u,
        input::LawInput::Builtin(_) => panic!("a written law"),
    }
}

/// A file whose law reads Y and a_Y on `robot` (n joints).
fn regressor_file(robot: &str, n: usize) -> String {
    let zeros = vec!["0"; n].join(", ");
    format!(
        r#"solver = "simulation"
{robot}
[configuration]
q = [{zeros}]

[controller]
tau = "Y*a_Y"

[controller.constants]
qdot_r = "qdot"
qddot_r = "qdot"

[simulation]
horizon = 0.01
"#
    )
}

/// Uniform numbers in [−2, 2) from a fixed LCG.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 4.0 - 2.0
    }
    fn vec(&mut self, n: usize) -> DVector<f64> {
        DVector::from_fn(n, |_, _| self.next())
    }
}

/// Y(q, q̇, v, w) a_Y against M w + S v + g at 50 random states (1e-10 relative to the
/// size of the terms).
fn check_regressor(robot: &str, n: usize, want_p: Option<usize>) {
    let inp = read(&regressor_file(robot, n));
    let r = user(&inp).program.regressor().expect("the law reads Y");
    if let Some(p) = want_p {
        assert_eq!(r.p, p, "minimal parametrization size");
    }
    let m = &inp.model;
    let a = DVector::from_column_slice(&r.a);
    let mut rng = Lcg(7);
    for _ in 0..50 {
        let (q, qd, v, w) = (rng.vec(n), rng.vec(n), rng.vec(n), rng.vec(n));
        let y = r.at(q.as_slice(), qd.as_slice(), v.as_slice(), w.as_slice());
        let got = &y * &a;
        let mq = dynamics::mass_matrix(m, &q) * &w;
        let sv = dynamics::coriolis_matrix(m, &q, &qd) * &v;
        let want = &mq + &sv + dynamics::gravity(m, &q);
        let scale = 1.0 + mq.norm() + sv.norm() + want.norm();
        assert!(
            (&got - &want).norm() < 1e-10 * scale,
            "Y a = {got} vs M w + S v + g = {want}"
        );
    }
}

#[test]
fn y_times_a_is_the_model_on_a_planar_arm_with_an_off_axis_com() {
    // m, h_x, h_y, I_zz per link, all non-zero: the general 3R has more coefficients
    // than the on-axis one.
    let robot = r#"[robot]
type = "planar"
gravity = [0, -9.81]
links = [
  { joint = "R", length = 1.2, mass = 2, com = [0.5, 0.1], inertia = 0.2 },
  { joint = "R", length = 0.9, mass = 1.5, com = [0.4, -0.05], inertia = 0.1 },
  { joint = "R", length = 0.5, mass = 0.7, com = [0.2, 0.03], inertia = 0.03 },
]"#;
    check_regressor(robot, 3, None);
}

#[test]
fn y_times_a_is_the_model_on_the_course_2r_with_its_four_coefficients() {
    // Numeric l1 and g0: the course's a5 = g0 m2 d2 is (g0/l1) a2, so 4 coefficients.
    check_regressor(
        r#"[robot]
type = "planar"
gravity = [0, -9.81]
links = [
  { joint = "R", length = 1, mass = 1, com = 0.5, inertia = "1/12" },
  { joint = "R", length = 1, mass = 1, com = 0.5, inertia = "1/12" },
]"#,
        2,
        Some(4),
    );
}

#[test]
fn y_times_a_is_the_model_on_a_spatial_dh_arm() {
    let robot = r#"[robot]
type = "dh"
gravity = [0, 0, -9.81]
links = [
  { joint = "R", a = 0, alpha = "pi/2", d = 0.5, mass = 8, com = [0, -0.2, 0], inertia = [0.3, 0.2, 0.3] },
  { joint = "R", a = 0.8, alpha = 0, mass = 5, com = [-0.4, 0, 0], inertia = [0.02, 0.3, 0.3] },
  { joint = "P", a = 0, alpha = 0, theta = "pi/2", mass = 3, com = [0, 0, -0.1], inertia = [0.01, 0.1, 0.1] },
]"#;
    check_regressor(robot, 3, None);
}

/// Λ of the example file (Γ = 2 I) and its reference q_d(t), q̇_d(t).
const LAMBDA: f64 = 5.0;

fn reference(t: f64) -> (DVector<f64>, DVector<f64>) {
    (
        DVector::from_vec(vec![0.3 * (2.0 * t).sin(), 0.5 - 0.2 * t.cos()]),
        DVector::from_vec(vec![0.6 * (2.0 * t).cos(), 0.2 * t.sin()]),
    )
}

#[test]
fn the_adaptive_law_never_increases_v_and_tracks_the_reference() {
    // V = ½ sᵀ M(q) s + ½ ãᵀ Γ⁻¹ ã with s = q̇_r − q̇, ã = â − a: V̇ = −sᵀ K_D s ≤ 0, so
    // along the accepted steps V may rise only by the integration error (1e-8 V(0)).
    let text = ADAPTIVE.replace("horizon = 10 ", "horizon = 3 ");
    let (inp, traj) = run(&text);
    let u = user(&inp);
    let a = DVector::from_column_slice(&u.program.regressor().unwrap().a);
    let gamma_inv = 0.5;
    let v = |s: &solve::algorithms::closed_loop::Sample| {
        let (qd, dqd) = reference(s.t);
        let q = DVector::from_column_slice(&s.q);
        let dq = DVector::from_column_slice(&s.qd);
        let sv = &dqd + (&qd - &q) * LAMBDA - &dq;
        let m = dynamics::mass_matrix(&inp.model, &q);
        let at = DVector::from_column_slice(&s.states) - &a;
        0.5 * (sv.transpose() * m * &sv)[0] + 0.5 * gamma_inv * at.norm_squared()
    };
    let v0 = v(&traj.samples[0]);
    assert!(v0 > 0.1, "V(0) = {v0}");
    let mut worst = f64::NEG_INFINITY;
    for w in traj.samples.windows(2) {
        worst = worst.max(v(&w[1]) - v(&w[0]));
    }
    assert!(worst <= 1e-8 * v0, "V rose by {worst:e} (V(0) = {v0})");
    let last = traj.samples.last().unwrap();
    assert!(v(last) < 0.5 * v0, "V decreased: {} of {v0}", v(last));
    let e: f64 = last.error.iter().map(|x| x * x).sum::<f64>().sqrt();
    let e0: f64 = traj.samples[0]
        .error
        .iter()
        .map(|x| x * x)
        .sum::<f64>()
        .sqrt();
    assert!(e < 1e-2 * e0, "‖e(3)‖ = {e:e} from ‖e(0)‖ = {e0}");
    // The estimate moved (not a vacuous Γ) and each rate is recorded.
    assert!((DVector::from_column_slice(&last.states) - &a * 0.5).norm() > 0.05);
    assert_eq!(last.state_rates.len(), 4);
}

#[test]
fn with_no_adaptation_and_the_true_parameters_the_loop_is_the_passivity_law() {
    // Γ = 0, â(0) = a: τ = Y a + K_D s = M q̈_r + S q̇_r + g + K_D s, the passivity law
    // written with the model's built-ins. The augmented state changes the step sizes
    // (RMS error norm), so the runs agree at the horizon to integration tolerance.
    let adaptive = ADAPTIVE
        .replace("horizon = 10 ", "horizon = 2 ")
        .replace("rtol = 1e-9", "rtol = 1e-11\natol = 1e-13")
        .replace("\"2*eye(4)\"", "\"0*eye(4)\"")
        .replace("initial = \"0.5*a_Y\"", "initial = \"a_Y\"");
    let passivity = adaptive
        .replace(
            "tau = \"Y*ahat + KD*(qdot_r - qdot)\"",
            "tau = \"M*qddot_r + S*qdot_r + g + KD*(qdot_r - qdot)\"",
        )
        .replace(
            "[controller.states]\nahat = { initial = \"a_Y\", rate = \"Gamma*Y'*(qdot_r - qdot)\" }\n",
            "",
        );
    assert_ne!(adaptive, passivity);
    let (inp, ta) = run(&adaptive);
    let (_, tp) = run(&passivity);
    let a = &user(&inp).program.regressor().unwrap().a;
    let (la, lp) = (ta.samples.last().unwrap(), tp.samples.last().unwrap());
    assert_eq!(la.t, lp.t);
    assert_eq!(&la.states, a, "ż = 0 keeps â = a exactly");
    for (x, y) in la.q.iter().chain(&la.qd).zip(lp.q.iter().chain(&lp.qd)) {
        assert!((x - y).abs() < 1e-8, "{:?} vs {:?}", la.q, lp.q);
    }
    // The arm moved (the comparison is not of two rests).
    assert!((lp.q[0] - tp.samples[0].q[0]).abs() > 0.05);
}

const FILTER: &str = r#"solver = "simulation"
[robot]
type = "planar"
gravity = [0, 0]
links = [{ joint = "R", length = 1, mass = 1, com = 0.5, inertia = 0.1 }]

[configuration]
q = [0.5]

[controller]
tau = "-KP*(z - q) - KD*qdot"

[controller.constants]
KP = 4
KD = 3
k = 10

[controller.states]
z = { initial = 0, rate = "k*(q - z)" }

[simulation]
horizon = 1
rtol = 1e-11
atol = 1e-14
"#;

#[test]
fn a_first_order_state_follows_its_closed_form_while_the_arm_is_held() {
    // The torque pulls q towards the filtered z, z(0) = 0 ≠ q(0) = 0.5. The filter
    // ż = k (q − z) has z(t) = ∫ k e^{−k (t − s)} q(s) ds: propagated exactly over each
    // step with q linear in between (interpolation error O(h²) of the dense record), it
    // equals the integrated state.
    let (_, traj) = run(FILTER);
    let k = 10.0;
    let mut z = 0.0;
    let mut worst = 0.0f64;
    for w in traj.samples.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let h = b.t - a.t;
        // Exact for q linear over the step: z_b = z_a e^{−kh} + ∫ k e^{−k(h − s)} q(s) ds.
        let e = (-k * h).exp();
        let (qa, qb) = (a.q[0], b.q[0]);
        let i0 = 1.0 - e; // ∫ k e^{−k(h−s)} ds
        let i1 = h - (1.0 - e) / k; // ∫ k e^{−k(h−s)} s ds
        z = z * e + qa * i0 + (qb - qa) / h * i1;
        worst = worst.max((z - b.states[0]).abs());
    }
    assert!(worst < 1e-4, "z deviates from its filter by {worst:e}");
    let last = traj.samples.last().unwrap();
    assert!(last.states[0] > 0.1, "z moved: {}", last.states[0]);
    assert!((last.state_rates[0] - k * (last.q[0] - last.states[0])).abs() < 1e-12);
}

fn bad(text: &str, fragments: &[&str]) {
    let dir = common::scratch_dir("simulation_states");
    let path = dir.join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let mut a = solve().arg(&path).assert().code(2);
    for f in fragments {
        a = a.stderr(predicate::str::contains(*f));
    }
}

#[test]
fn bad_states_and_regressor_uses_name_their_key() {
    let state = "z = { initial = 0, rate = \"k*(q - z)\" }";
    for (from, to, fragments) in [
        (
            state,
            "z = { initial = 0 }",
            vec!["controller.states.z.rate", "needs its `rate`"],
        ),
        (
            state,
            "z = { rate = \"q\" }",
            vec!["controller.states.z.initial"],
        ),
        (
            state,
            "z = 3",
            vec!["controller.states.z", "a state is a table"],
        ),
        (
            state,
            "z = { initial = 0, rate = \"k*(q - z)\", gain = 2 }",
            vec!["controller.states.z.gain", "not `gain`"],
        ),
        (
            state,
            "z = { initial = 0, rate = \"[q; q]\" }",
            vec!["controller.states.z.rate", "the rate is 2×1", "is 1×1"],
        ),
        (
            state,
            "z = { initial = \"w\", rate = \"q\" }",
            vec!["controller.states.z.initial", "w"],
        ),
        (
            state,
            "tau_ext = { initial = 0, rate = \"q\" }",
            vec!["controller.states.tau_ext", "a name of the report"],
        ),
        (
            "tau = \"-KP*(z - q) - KD*qdot\"",
            "tau = \"Y*a_Y\"",
            vec!["controller", "qdot_r"],
        ),
    ] {
        let text = FILTER.replace(from, to);
        assert_ne!(text, FILTER, "{to}");
        bad(&text, &fragments);
    }
    // q̇_r reading Y (which is evaluated at q̇_r) is refused before the run.
    let cyc = FILTER
        .replace("tau = \"-KP*(z - q) - KD*qdot\"", "tau = \"Y*a_Y\"")
        .replace(
            "k = 10\n",
            "k = 10\nqdot_r = \"Y*a_Y\"\nqddot_r = \"qdot\"\n",
        );
    bad(
        &cyc,
        &["controller.constants.qdot_r", "reads the regressor Y"],
    );
    // A state on a built-in law is refused.
    let builtin = FILTER
        .replace(
            "tau = \"-KP*(z - q) - KD*qdot\"",
            "law = \"pd_gravity\"\nq_d = [0]\nkp = 1\nkd = 1",
        )
        .replace("[controller.constants]\nKP = 4\nKD = 3\nk = 10\n", "");
    bad(&builtin, &["controller.states", "written law"]);
}

#[test]
fn states_are_in_the_report_the_plot_and_the_csv() {
    let dir = common::scratch_dir("simulation_states");
    let path = dir.join("filter.toml");
    std::fs::write(&path, FILTER).unwrap();
    let csv = dir.join("filter.csv");
    let out = solve()
        .arg(&path)
        .arg("--format")
        .arg("json")
        .arg("--csv")
        .arg(&csv)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let text = json.to_string();
    for key in ["\"z_0\"", "\"z_rate\"", "\"z_time\""] {
        assert!(text.contains(key), "{key} in the report");
    }
    let csv = std::fs::read_to_string(&csv).unwrap();
    assert!(
        csv.contains("z1"),
        "the CSV has the state: {}",
        &csv[..200.min(csv.len())]
    );
}

const CIRCLE: &str = include_str!("../problems/jun2021_ex5.toml");

#[test]
fn the_path_frame_errors_follow_the_designed_critically_damped_transients() {
    // 21.06.11-ex5: ε = Rᵀ(p_d − p) in the rotating tangent/normal frame obeys
    // ε̈ + 2ζω_i ε̇ + ω_i² ε = 0 exactly (ω_t = 2, ω_n = 10, ζ = 1), so
    // ε_i(t) = (ε_i(0) + (ε̇_i(0) + ω_i ε_i(0)) t) e^{−ω_i t} at every step, to
    // integration tolerance (rtol 1e-10).
    let (_, traj) = run(CIRCLE);
    let first = &traj.samples[0];
    assert_eq!(first.error.len(), 2);
    assert_eq!(first.error_rate.len(), 2);
    let w = [2.0, 10.0];
    let mut worst = 0.0f64;
    for s in &traj.samples {
        for (i, wi) in w.iter().enumerate() {
            let (e0, de0) = (first.error[i], first.error_rate[i]);
            let want = (e0 + (de0 + wi * e0) * s.t) * (-wi * s.t).exp();
            worst = worst.max((s.error[i] - want).abs());
        }
    }
    assert!(worst < 1e-8, "largest deviation {worst:e}");
    // Not vacuous: both channels start off (7 cm off the circle, at rest).
    assert!(first.error[0].abs() > 0.01 && first.error[1].abs() > 0.01);
}

#[test]
fn a_tracked_error_of_the_wrong_shape_names_its_key() {
    bad(
        &CIRCLE.replace("error = \"eps\"", "error = \"Rp\""),
        &["controller.error", "2×2", "column"],
    );
    bad(
        &CIRCLE.replace("error_rate = \"epsdot\"", "error_rate = \"[epsdot; 0]\""),
        &["controller.error_rate", "3×1"],
    );
    bad(
        &CIRCLE.replace("error = \"eps\"", ""),
        &["controller.error_rate", "not given"],
    );
}
