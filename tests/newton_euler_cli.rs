//! `solver = "newton_euler"` cross-checked and used as it is: on random planar and DH
//! robots (standard and modified, R and P joints) at random states, τ of the printed
//! recursion equals `dynamics::rnea` and M q̈ + c + g of the model (CRBA, Christoffel-free
//! c, g), the calls M, c, g, T equal the model's M, c, g and ½ q̇ᵀ M q̇, the printed
//! forward steps equal the base-frame kinematics rotated into frame i, the printed forces
//! f_i equal Σ_{j ≥ i} m_j (a_cj − g) (+ the end-effector force), and a wrench adds Jᵀ F_e.
//! Tolerance: |ours − ref| ≤ 1e-12 · max(1, ‖ref‖∞) on every entry. Bad input exits 2
//! naming the key.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use predicates::prelude::*;
use solve::algorithms::dynamics;
use solve::algorithms::kinematics::{self, body_motions, ChainState};
use solve::model::RobotModel;
use solve::problem::{parse_str, Env};
use solve::report::Report;

mod common;
use common::solve;

const TOL: f64 = 1e-12;

/// xorshift64: reproducible pseudo-random numbers.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi].
    fn in_range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    fn joint(&mut self) -> &'static str {
        if self.next() < 0.3 {
            "P"
        } else {
            "R"
        }
    }
    fn list(&mut self, n: usize, lo: f64, hi: f64) -> String {
        let v: Vec<String> = (0..n)
            .map(|_| format!("{:?}", self.in_range(lo, hi)))
            .collect();
        format!("[{}]", v.join(", "))
    }
}

#[derive(Clone, Copy, Debug)]
enum Kind {
    Planar,
    Standard,
    Modified,
}

/// A barycentric inertia R diag(d) Rᵀ, d with the triangle inequality, as TOML rows.
fn inertia(rng: &mut Rng) -> String {
    let (a, b, c) = (
        rng.in_range(0.01, 0.3),
        rng.in_range(0.01, 0.3),
        rng.in_range(0.01, 0.3),
    );
    let d = Matrix3::from_diagonal(&Vector3::new(a + b, b + c, a + c));
    let axis = Vector3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5).normalize();
    let r = solve::model::rotation_matrix(&axis, rng.in_range(-3.0, 3.0));
    let i = r * d * r.transpose();
    let i = (i + i.transpose()) * 0.5;
    let rows: Vec<String> = (0..3)
        .map(|k| format!("[{:?}, {:?}, {:?}]", i[(k, 0)], i[(k, 1)], i[(k, 2)]))
        .collect();
    format!("[{}]", rows.join(", "))
}

fn link(rng: &mut Rng, kind: Kind) -> String {
    let joint = rng.joint();
    let mass = rng.in_range(0.5, 5.0);
    match kind {
        Kind::Planar => format!(
            "{{ joint = \"{joint}\", length = {:?}, angle = {:?}, mass = {mass:?}, com = {}, inertia = {:?} }}",
            rng.in_range(0.2, 1.5),
            rng.in_range(-1.5, 1.5),
            rng.list(2, -0.5, 0.5),
            rng.in_range(0.01, 0.5)
        ),
        Kind::Standard | Kind::Modified => format!(
            "{{ joint = \"{joint}\", a = {:?}, alpha = {:?}, d = {:?}, theta = {:?}, mass = {mass:?}, com = {}, inertia = {} }}",
            rng.in_range(-1.0, 1.0),
            rng.in_range(-3.0, 3.0),
            rng.in_range(-1.0, 1.0),
            rng.in_range(-3.0, 3.0),
            rng.list(3, -0.4, 0.4),
            inertia(rng)
        ),
    }
}

/// A random robot of n links with a random state, and `[newton_euler]` lines.
fn random_problem(rng: &mut Rng, kind: Kind, n: usize, section: &str) -> String {
    let links: Vec<String> = (0..n).map(|_| link(rng, kind)).collect();
    let head = match kind {
        Kind::Planar => format!("type = \"planar\"\ngravity = {}", rng.list(2, -10.0, 10.0)),
        Kind::Standard => format!(
            "type = \"dh\"\ngravity = {}\ntool = {}",
            rng.list(3, -10.0, 10.0),
            rng.list(3, -0.3, 0.3)
        ),
        Kind::Modified => format!(
            "type = \"dh\"\nconvention = \"modified\"\ngravity = {}\ntool = {}",
            rng.list(3, -10.0, 10.0),
            rng.list(3, -0.3, 0.3)
        ),
    };
    format!(
        "solver = \"newton_euler\"\n[robot]\n{head}\nlinks = [\n  {}\n]\n[configuration]\nq = {}\nqdot = {}\nqddot = {}\n[newton_euler]\n{section}\n",
        links.join(",\n  "),
        rng.list(n, -3.0, 3.0),
        rng.list(n, -2.0, 2.0),
        rng.list(n, -2.0, 2.0)
    )
}

/// The report, the model and the state of a problem text.
struct Solved {
    report: Report,
    model: RobotModel,
    q: DVector<f64>,
    qd: DVector<f64>,
    qdd: DVector<f64>,
}

fn solved(text: &str) -> Solved {
    let p = parse_str("random.toml", text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    let report = solve::solvers::solve(&p).unwrap_or_else(|e| panic!("{e:#}\n{text}"));
    let env = Env::new(&p, &|_| 1.0).unwrap();
    let model = solve::problem::robot::build(&env, p.doc.robot.as_ref().unwrap()).unwrap();
    let c = p.doc.configuration.as_ref().unwrap();
    let v = |x: &solve::problem::NumVec| DVector::from_vec(env.vec(x, "x", None).unwrap());
    Solved {
        report,
        q: v(&c.q),
        qd: v(c.qdot.as_ref().unwrap()),
        qdd: v(c.qddot.as_ref().unwrap()),
        model,
    }
}

fn numbers(r: &Report, path: &str) -> Vec<f64> {
    r.item(path)
        .unwrap_or_else(|| panic!("no item {path}"))
        .value
        .numbers()
}

fn close(what: &str, ours: &[f64], reference: &[f64]) {
    close_within(what, ours, reference, TOL);
}

/// |ours − ref| ≤ tol · max(1, ‖ref‖∞) entry by entry.
fn close_within(what: &str, ours: &[f64], reference: &[f64], tol: f64) {
    assert_eq!(ours.len(), reference.len(), "{what}: lengths");
    let scale = reference.iter().fold(1.0_f64, |m, x| m.max(x.abs()));
    for (k, (a, b)) in ours.iter().zip(reference).enumerate() {
        assert!(
            (a - b).abs() <= tol * scale,
            "{what}[{k}]: {a} vs {b} (difference {:e}, scale {scale})",
            (a - b).abs()
        );
    }
}

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|i| (0..m.ncols()).map(move |j| m[(i, j)]))
        .collect()
}

const KINDS: [Kind; 3] = [Kind::Planar, Kind::Standard, Kind::Modified];

#[test]
fn tau_equals_rnea_and_the_model_and_the_calls_equal_m_c_g_t() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for round in 0..30 {
        let kind = KINDS[round % 3];
        let n = 1 + round % 5;
        let text = random_problem(&mut rng, kind, n, "calls = [\"M\", \"c\", \"g\", \"T\"]");
        let s = solved(&text);
        let (m, q, qd, qdd) = (&s.model, &s.q, &s.qd, &s.qdd);
        let what = |x: &str| format!("{kind:?} n = {n} round {round}: {x}");
        let tau = numbers(&s.report, "newton_euler.tau");
        close(
            &what("τ vs rnea"),
            &tau,
            dynamics::rnea(m, q, qd, qdd).as_slice(),
        );
        let mm = dynamics::mass_matrix(m, q);
        let c = dynamics::velocity_terms(m, q, qd);
        let g = dynamics::gravity(m, q);
        let model_tau = &mm * qdd + &c + &g;
        close(&what("τ vs M q̈ + c + g"), &tau, model_tau.as_slice());
        close(
            &what("calls.M"),
            &numbers(&s.report, "calls.M"),
            &row_major(&mm),
        );
        let m_jac = dynamics::mass_matrix_from_jacobians(m, q);
        close(
            &what("calls.M vs Σ JᵀmJ"),
            &numbers(&s.report, "calls.M"),
            &row_major(&m_jac),
        );
        close(
            &what("calls.c"),
            &numbers(&s.report, "calls.c"),
            c.as_slice(),
        );
        let c_christoffel = dynamics::coriolis_matrix(m, q, qd) * qd;
        close(
            &what("calls.c vs C q̇"),
            &numbers(&s.report, "calls.c"),
            c_christoffel.as_slice(),
        );
        close(
            &what("calls.g"),
            &numbers(&s.report, "calls.g"),
            g.as_slice(),
        );
        let t = 0.5 * qd.dot(&(&mm * qd));
        close(&what("calls.T"), &numbers(&s.report, "calls.T"), &[t]);
        let t_bodies = dynamics::kinetic_energy(m, q, qd);
        close(
            &what("calls.T vs bodies"),
            &numbers(&s.report, "calls.T"),
            &[t_bodies],
        );
        let per_link: Vec<f64> = (1..=n)
            .map(|i| numbers(&s.report, &format!("backward.tau{i}"))[0])
            .collect();
        close(&what("τ_i"), &per_link, &tau);
    }
}

/// ⁰R_i of every frame.
fn base_rotations(model: &RobotModel, q: &DVector<f64>) -> Vec<Matrix3<f64>> {
    ChainState::new(model, q)
        .frames
        .iter()
        .map(|f| f.r)
        .collect()
}

fn vec3(r: &Report, path: &str) -> Vector3<f64> {
    Vector3::from_column_slice(&numbers(r, path))
}

/// The printed ω_i, ω̇_i, a_i, a_ci are the base-frame motion of body i (independent
/// propagation in base coordinates) in frame i; the printed f_i is
/// ⁰R_iᵀ Σ_{j ≥ i} m_j (a_cj − g0) plus the end-effector force.
#[test]
fn printed_steps_are_the_base_frame_motion_and_forces_in_frame_i() {
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    for round in 0..15 {
        let kind = KINDS[round % 3];
        let n = 1 + round % 4;
        let text = random_problem(&mut rng, kind, n, "force = FORCE");
        let f_end = if matches!(kind, Kind::Planar) {
            rng.list(2, -5.0, 5.0)
        } else {
            rng.list(3, -5.0, 5.0)
        };
        let text = text.replace("FORCE", &f_end);
        let s = solved(&text);
        let (m, q) = (&s.model, &s.q);
        let st = ChainState::new(m, q);
        let motions = body_motions(m, &st, s.qd.as_slice(), s.qdd.as_slice());
        let rot = base_rotations(m, q);
        let f_last = vec3(&s.report, "newton_euler.f_end");
        let mut f_base = rot[n - 1] * f_last;
        for i in (0..n).rev() {
            let rt = rot[i].transpose();
            let bm = &motions[i];
            let (_, a_c) = bm.point(&st.frames[i].p, &st.coms[i]);
            let k = i + 1;
            let what = |x: &str| format!("{kind:?} round {round} link {k}: {x}");
            close(
                &what("ω"),
                vec3(&s.report, &format!("forward.omega{k}")).as_slice(),
                (rt * bm.omega).as_slice(),
            );
            close(
                &what("ω̇"),
                vec3(&s.report, &format!("forward.omega_dot{k}")).as_slice(),
                (rt * bm.alpha).as_slice(),
            );
            close(
                &what("a"),
                vec3(&s.report, &format!("forward.a{k}")).as_slice(),
                (rt * bm.a).as_slice(),
            );
            close(
                &what("a_c"),
                vec3(&s.report, &format!("forward.a_c{k}")).as_slice(),
                (rt * a_c).as_slice(),
            );
            f_base += (a_c - m.gravity) * m.bodies[i].mass;
            close(
                &what("f"),
                vec3(&s.report, &format!("backward.f{k}")).as_slice(),
                (rt * f_base).as_slice(),
            );
        }
    }
}

/// NE(q, q̇, q̈) started from an end-effector wrench F_e adds Jᵀ F_e: with gravity off at
/// rest τ = Jᵀ F_e (24.04.24-ex3), and in motion τ = rnea + Jᵀ F_e; a base-frame wrench
/// gives the same τ as the same wrench written in frame n.
#[test]
fn an_end_effector_wrench_adds_j_transpose_f() {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    for round in 0..15 {
        let kind = KINDS[round % 3];
        let n = 1 + round % 5;
        let planar = matches!(kind, Kind::Planar);
        let (f, mu) = if planar {
            (rng.list(2, -5.0, 5.0), rng.list(1, -5.0, 5.0))
        } else {
            (rng.list(3, -5.0, 5.0), rng.list(3, -5.0, 5.0))
        };
        let section = format!("force = {f}\nmoment = {mu}");
        let text = random_problem(&mut rng, kind, n, &section);
        let s = solved(&text);
        let (m, q) = (&s.model, &s.q);
        let what = |x: &str| format!("{kind:?} n = {n} round {round}: {x}");
        // Jᵀ F_e from the Jacobian, independently of the report's.
        let r0n = base_rotations(m, q)[n - 1];
        let fl = vec3(&s.report, "newton_euler.f_end");
        let ml = vec3(&s.report, "newton_euler.mu_end");
        let j = kinematics::jacobian(m, q);
        let jtf = j.linear.transpose() * DVector::from_column_slice((r0n * fl).as_slice())
            + j.angular.transpose() * DVector::from_column_slice((r0n * ml).as_slice());
        close(
            &what("JtF"),
            &numbers(&s.report, "newton_euler.JtF"),
            jtf.as_slice(),
        );
        let expected = dynamics::rnea(m, q, &s.qd, &s.qdd) + &jtf;
        close(
            &what("τ = rnea + JᵀF"),
            &numbers(&s.report, "newton_euler.tau"),
            expected.as_slice(),
        );
        // At rest, gravity off: τ = Jᵀ F_e.
        let rest = text
            .replace("[newton_euler]\n", "[newton_euler]\ngravity = false\n")
            .replace(
                &format!("qdot = {}", list_of(&s.qd)),
                &format!("qdot = {}", zeros(n)),
            )
            .replace(
                &format!("qddot = {}", list_of(&s.qdd)),
                &format!("qddot = {}", zeros(n)),
            );
        let r = solved(&rest).report;
        close(
            &what("τ at rest = JᵀF"),
            &numbers(&r, "newton_euler.tau"),
            jtf.as_slice(),
        );
        // The same wrench written in the base frame.
        let fb = r0n * fl;
        let mb = r0n * ml;
        let base = if planar {
            format!("force = [{:?}, {:?}]\nmoment = [{:?}]", fb.x, fb.y, mb.z)
        } else {
            format!(
                "force = [{:?}, {:?}, {:?}]\nmoment = [{:?}, {:?}, {:?}]",
                fb.x, fb.y, fb.z, mb.x, mb.y, mb.z
            )
        };
        let based = text.replace(&section, &format!("{base}\nwrench_frame = \"base\""));
        let r = solved(&based).report;
        close(
            &what("base-frame wrench"),
            &numbers(&r, "newton_euler.tau"),
            expected.as_slice(),
        );
    }
}

fn list_of(v: &DVector<f64>) -> String {
    let s: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", s.join(", "))
}

fn zeros(n: usize) -> String {
    format!("[{}]", vec!["0"; n].join(", "))
}

/// gravity = false is NE₀: τ = M q̈ + c.
#[test]
fn gravity_off_is_ne0() {
    let mut rng = Rng(0x0bad_cafe_f00d_1234);
    for (round, kind) in KINDS.iter().enumerate() {
        let text = random_problem(&mut rng, *kind, 3, "gravity = false");
        let s = solved(&text);
        let (m, q) = (&s.model, &s.q);
        let expected = dynamics::mass_matrix(m, q) * &s.qdd + dynamics::velocity_terms(m, q, &s.qd);
        close(
            &format!("{kind:?} {round}"),
            &numbers(&s.report, "newton_euler.tau"),
            expected.as_slice(),
        );
        assert!(
            s.report.item("data.g1").is_none(),
            "no gravity items with gravity off"
        );
    }
}

/// trace = "c", "g", "T" prints the course's calls: τ = c(q, q̇), g(q), ½ M q̇ (and
/// T = q̇ᵀ τ = ½ q̇ᵀ M q̇).
#[test]
fn traced_calls_are_c_g_and_half_m_qdot() {
    let mut rng = Rng(0x5151_7272_9393_abab);
    for (round, kind) in KINDS.iter().cycle().take(9).enumerate() {
        let n = 1 + round % 4;
        let text = random_problem(&mut rng, *kind, n, "trace = \"TRACE\"");
        let base = solved(&text.replace("TRACE", "state"));
        let (m, q, qd) = (&base.model, &base.q, &base.qd);
        let what = |x: &str| format!("{kind:?} n = {n} round {round}: {x}");
        let c = solved(&text.replace("TRACE", "c")).report;
        close(
            &what("c"),
            &numbers(&c, "newton_euler.tau"),
            dynamics::velocity_terms(m, q, qd).as_slice(),
        );
        let g = solved(&text.replace("TRACE", "g")).report;
        close(
            &what("g"),
            &numbers(&g, "newton_euler.tau"),
            dynamics::gravity(m, q).as_slice(),
        );
        let t = solved(&text.replace("TRACE", "T")).report;
        let half_m_qd = dynamics::mass_matrix(m, q) * qd * 0.5;
        close(
            &what("½ M q̇"),
            &numbers(&t, "newton_euler.tau"),
            half_m_qd.as_slice(),
        );
        close(
            &what("T"),
            &numbers(&t, "newton_euler.T"),
            &[qd.dot(&half_m_qd)],
        );
        assert!(
            c.item("data.g1").is_none() && g.item("data.g1").is_some(),
            "{}",
            what("g_i items")
        );
    }
}

// --- the command line ----------------------------------------------------------------

const RR: &str = r#"solver = "newton_euler"
[robot]
type = "planar"
gravity = [0, -9.81]
links = [
  { joint = "R", length = 1, mass = 2, com = 0.5, inertia = 0.2 },
  { joint = "R", length = 0.8, mass = 1, com = 0.4, inertia = 0.1 },
]
[configuration]
q = [0.3, 0.5]
qdot = [1, -0.5]
qddot = [0.2, 0.4]
[newton_euler]
calls = ["M", "g"]
"#;

fn scratch(name: &str, text: &str) -> std::path::PathBuf {
    common::scratch_file("newton_euler_cli", name, text)
}

fn fails_with(text: &str, name: &str, needles: &[&str]) {
    let p = scratch(name, text);
    let mut a = solve().arg(&p).assert().code(2);
    for n in needles {
        a = a.stderr(predicate::str::contains(*n));
    }
}

#[test]
fn the_report_prints_every_step_in_every_format() {
    let p = scratch("rr.toml", RR);
    solve()
        .arg(&p)
        .assert()
        .success()
        .stdout(predicate::str::contains(
            "== Forward recursion (i = 1 … n) ==",
        ))
        .stdout(predicate::str::contains("a_c2 = "))
        .stdout(predicate::str::contains("τ_1 = μ_1ᵀ z_1 = "))
        .stdout(predicate::str::contains(
            "M(q) = [NE₀(q, 0, e_1) … NE₀(q, 0, e_n)]",
        ));
    for format in ["json", "markdown", "latex", "html"] {
        solve()
            .arg(&p)
            .args(["--format", format])
            .assert()
            .success();
    }
    let keys = solve().args(["keys"]).arg(&p).assert().success();
    let out = String::from_utf8(keys.get_output().stdout.clone()).unwrap();
    for path in [
        "newton_euler.tau",
        "forward.omega_dot2",
        "backward.mu1",
        "calls.M",
        "calls.g",
    ] {
        assert!(out.contains(path), "{path} in\n{out}");
    }
}

#[test]
fn steps_false_prints_only_the_result_and_the_calls() {
    let text = RR.replace(
        "calls = [\"M\", \"g\"]",
        "calls = [\"M\", \"g\"]\nsteps = false",
    );
    let s = solved(&text);
    assert!(s.report.item("forward.omega1").is_none());
    assert!(s.report.item("calls.M").is_some());
    assert!(s.report.item("newton_euler.tau").is_some());
}

#[test]
fn bad_input_exits_2_naming_the_key() {
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "calls = [\"M\", \"g\"]",
            "calls = [\"M\", \"g\"]\nsteps = 1",
            &[":15:9:", "`newton_euler.steps`", "expected a boolean"],
        ),
        (
            "calls = [\"M\", \"g\"]",
            "calls = [\"M\", \"g\"]\ngravity = \"yes\"",
            &["`newton_euler.gravity`", "expected a boolean"],
        ),
        (
            "calls = [\"M\", \"g\"]",
            "calls = [\"M\", \"g\"]\ntrace = 1",
            &["`newton_euler.trace`"],
        ),
        (
            "calls = [\"M\", \"g\"]",
            "calls = [\"M\", \"g\"]\ngravty = false",
            &["gravty"],
        ),
        (
            "calls = [\"M\", \"g\"]",
            "calls = [\"M\", \"x\"]",
            &["newton_euler.calls[1]", "unknown call `x`", "M, c, g, T"],
        ),
        (
            "calls = [\"M\", \"g\"]",
            "calls = [\"M\", \"M\"]",
            &["newton_euler.calls[1]", "listed twice"],
        ),
        (
            "calls = [\"M\", \"g\"]",
            "force = [1, 2, 3]",
            &["newton_euler.force", "has 3 entries, expected 2"],
        ),
        (
            "calls = [\"M\", \"g\"]",
            "moment = [1, 2, 3]",
            &["newton_euler.moment", "expected 1"],
        ),
        (
            "calls = [\"M\", \"g\"]",
            "wrench_frame = \"base\"",
            &["newton_euler.wrench_frame", "without an end-effector force"],
        ),
        (
            "calls = [\"M\", \"g\"]",
            "force = [1, 2]\nwrench_frame = \"tool\"",
            &["newton_euler.wrench_frame", "unknown wrench frame `tool`"],
        ),
        (
            "qddot = [0.2, 0.4]",
            "qddot = [0.2]",
            &["configuration.qddot", "has 1 entries, expected 2"],
        ),
        (
            "q = [0.3, 0.5]",
            "q = [0.3, \"w\"]",
            &["configuration.q[1]", "undeclared symbol `w`"],
        ),
        (
            "[newton_euler]",
            "[dynamic_model]\n[newton_euler]",
            &["does not use a [dynamic_model] section"],
        ),
    ];
    for (k, (from, to, needles)) in cases.iter().enumerate() {
        assert!(RR.contains(from), "{from}");
        fails_with(&RR.replace(from, to), &format!("bad{k}.toml"), needles);
    }
}

#[test]
fn the_template_solves_as_printed_and_lists_its_keys() {
    let new = solve().args(["new", "newton_euler"]).assert().success();
    let template = String::from_utf8(new.get_output().stdout.clone()).unwrap();
    assert!(template.contains("solver = \"newton_euler\""));
    let commented = template
        .lines()
        .filter(|l| l.trim_start().starts_with('#'))
        .count();
    assert!(commented >= 10, "{commented} comment lines");
    solve()
        .arg("-")
        .write_stdin(template)
        .assert()
        .success()
        .stdout(predicate::str::contains("calls"));
    let keys = solve().args(["keys", "newton_euler"]).assert().success();
    let out = String::from_utf8(keys.get_output().stdout.clone()).unwrap();
    assert!(
        out.contains("calls.T") && out.contains("backward.tau2"),
        "{out}"
    );
}

// --- exact without a state ------------------------------------------------------------

/// A robot with short decimals and right angles, which the exact core keeps small.
fn exact_friendly_link(rng: &mut Rng, kind: Kind) -> String {
    let joint = rng.joint();
    let d2 = |rng: &mut Rng, lo: f64, hi: f64| format!("{:.2}", rng.in_range(lo, hi));
    let angles = ["0", "\"pi/2\"", "\"-pi/2\"", "\"pi\""];
    let angle = |rng: &mut Rng| angles[(rng.next() * 4.0) as usize % 4];
    match kind {
        Kind::Planar => format!(
            "{{ joint = \"{joint}\", length = {}, angle = {}, mass = {}, com = [{}, {}], inertia = {} }}",
            d2(rng, 0.2, 1.5), angle(rng), d2(rng, 0.5, 5.0), d2(rng, -0.5, 0.5), d2(rng, -0.5, 0.5), d2(rng, 0.01, 0.5)
        ),
        Kind::Standard | Kind::Modified => format!(
            "{{ joint = \"{joint}\", a = {}, alpha = {}, d = {}, theta = {}, mass = {}, com = [{}, {}, {}], inertia = [{}, {}, {}] }}",
            d2(rng, -1.0, 1.0), angle(rng), d2(rng, -1.0, 1.0), angle(rng), d2(rng, 0.5, 5.0),
            d2(rng, -0.4, 0.4), d2(rng, -0.4, 0.4), d2(rng, -0.4, 0.4),
            d2(rng, 0.2, 0.3), d2(rng, 0.2, 0.3), d2(rng, 0.2, 0.3)
        ),
    }
}

/// Without `[configuration]` every printed quantity is exact; evaluated at random
/// states it equals the numeric run there (1e-9 relative: the exact polynomials are
/// evaluated in floating point).
#[test]
fn exact_steps_equal_the_numeric_steps_at_random_states() {
    use solve::symbolic::{compile, Var};
    let mut rng = Rng(0x7777_1234_abcd_0001);
    for round in 0..6 {
        let kind = KINDS[round % 3];
        let n = 1 + round % 3;
        let links: Vec<String> = (0..n)
            .map(|_| exact_friendly_link(&mut rng, kind))
            .collect();
        let head = match kind {
            Kind::Planar => "type = \"planar\"\ngravity = [0, -9.81]".to_string(),
            Kind::Standard => "type = \"dh\"\ngravity = [0, 0, -9.81]".to_string(),
            Kind::Modified => {
                "type = \"dh\"\nconvention = \"modified\"\ngravity = [0, 0, -9.81]".to_string()
            }
        };
        let text = format!(
            "solver = \"newton_euler\"\n[robot]\n{head}\nlinks = [\n  {}\n]\n[newton_euler]\ncalls = [\"M\", \"c\", \"g\", \"T\"]\n",
            links.join(",\n  ")
        );
        let p = parse_str("exact.toml", &text).unwrap();
        let input = solve::solvers::newton_euler::input::read_exact(&p).unwrap();
        let o = &input.options;
        let out = solve::solvers::newton_euler::exact::run_exact(
            &input.chain,
            input.point,
            o.traced,
            o.gravity,
            (true, true, true, true),
        )
        .unwrap_or_else(|e| panic!("{e}\n{text}"));
        let vars: Vec<Var> = (1..=n as u16)
            .flat_map(|i| [Var::q(i), Var::qd(i), Var::qdd(i)])
            .collect();
        for _ in 0..4 {
            let xs: Vec<f64> = (0..3 * n).map(|_| rng.in_range(-2.0, 2.0)).collect();
            let pick = |k: usize| -> Vec<String> {
                (0..n).map(|i| format!("{:?}", xs[3 * i + k])).collect()
            };
            let state = format!(
                "[configuration]\nq = [{}]\nqdot = [{}]\nqddot = [{}]\n",
                pick(0).join(", "),
                pick(1).join(", "),
                pick(2).join(", ")
            );
            let numeric =
                solved(&text.replace("[newton_euler]", &format!("{state}[newton_euler]"))).report;
            let ev = |e: &solve::symbolic::Expr| compile(e, &vars).unwrap().eval(&xs);
            let evs = |v: &[solve::symbolic::Expr]| v.iter().map(ev).collect::<Vec<f64>>();
            let what = |x: &str| format!("{kind:?} n = {n} round {round}: {x}\n{text}");
            let m = &out.main;
            close_to(
                &what("tau"),
                &evs(&m.tau),
                &numbers(&numeric, "newton_euler.tau"),
            );
            for i in 0..n {
                let k = i + 1;
                close_to(
                    &what("omega"),
                    &evs(&m.omega[i]),
                    &numbers(&numeric, &format!("forward.omega{k}")),
                );
                close_to(
                    &what("omega_dot"),
                    &evs(&m.omega_dot[i]),
                    &numbers(&numeric, &format!("forward.omega_dot{k}")),
                );
                close_to(
                    &what("a"),
                    &evs(&m.a[i]),
                    &numbers(&numeric, &format!("forward.a{k}")),
                );
                close_to(
                    &what("a_c"),
                    &evs(m.a_c[i].as_ref().unwrap()),
                    &numbers(&numeric, &format!("forward.a_c{k}")),
                );
                close_to(
                    &what("f"),
                    &evs(&m.f[i]),
                    &numbers(&numeric, &format!("backward.f{k}")),
                );
                close_to(
                    &what("mu"),
                    &evs(&m.mu[i]),
                    &numbers(&numeric, &format!("backward.mu{k}")),
                );
            }
            let mm: Vec<f64> = out
                .inertia
                .as_ref()
                .unwrap()
                .iter()
                .flatten()
                .map(ev)
                .collect();
            close_to(&what("M"), &mm, &numbers(&numeric, "calls.M"));
            close_to(
                &what("c"),
                &evs(out.velocity.as_ref().unwrap()),
                &numbers(&numeric, "calls.c"),
            );
            close_to(
                &what("g"),
                &evs(out.gravity.as_ref().unwrap()),
                &numbers(&numeric, "calls.g"),
            );
            close_to(
                &what("T"),
                &[ev(out.kinetic.as_ref().unwrap())],
                &numbers(&numeric, "calls.T"),
            );
        }
    }
}

fn close_to(what: &str, ours: &[f64], reference: &[f64]) {
    close_within(what, ours, reference, 1e-9);
}

#[test]
fn an_exact_run_prints_expressions_and_refuses_a_wrench() {
    let body = &RR[..RR.find("[configuration]").unwrap()];
    let text = format!("{body}[newton_euler]\ncalls = [\"M\"]\n");
    let s = parse_str("rr.toml", &text).unwrap();
    let r = solve::solvers::solve(&s).unwrap();
    assert_eq!(
        r.item("forward.omega2").unwrap().value.kind(),
        "expression_vector"
    );
    assert_eq!(r.item("calls.M").unwrap().value.kind(), "expression_matrix");
    fails_with(
        &format!("{body}[newton_euler]\nforce = [1, 0]\n"),
        "exact_wrench.toml",
        &["newton_euler.force", "numeric state only"],
    );
}
