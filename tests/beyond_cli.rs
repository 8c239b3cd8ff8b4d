//! Issue 18 through the command line: the `[define]` pieces for constrained motion
//! (`ddt`), visual servoing (`interaction`) and identification (`cond`), each against an
//! independent computation, and their bad-input messages (exit 2, the number, the fix).

use assert_cmd::Command;
use nalgebra::{DMatrix, DVector, Vector3};
use solve::problem::{self, Env};
use std::time::Duration;

mod common;

fn solve() -> Command {
    let mut c = common::solve();
    c.timeout(Duration::from_secs(60));
    c
}

/// The numbers of `define.<path>` (a matrix row by row).
fn item(doc: &serde_json::Value, path: &str) -> Vec<f64> {
    let v = &common::json_item(doc, path)["value"];
    let flat: Vec<serde_json::Value> = match v {
        serde_json::Value::Array(a) if a.iter().all(|x| x.is_array()) => a
            .iter()
            .flat_map(|r| r.as_array().unwrap().clone())
            .collect(),
        serde_json::Value::Array(a) => a.clone(),
        x => vec![x.clone()],
    };
    flat.iter().map(number).collect()
}

/// A number, or an exact rational `a/b` of an exact result.
fn number(x: &serde_json::Value) -> f64 {
    if let Some(v) = x.as_f64() {
        return v;
    }
    let t = x["infix"].as_str().expect("a number or an exact value");
    match t.split_once('/') {
        Some((a, b)) => a.parse::<f64>().unwrap() / b.parse::<f64>().unwrap(),
        None => t.parse().unwrap(),
    }
}

fn close(a: &[f64], b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: {a:?} vs {b:?}");
    for (x, y) in a.iter().zip(b) {
        assert!(
            (x - y).abs() <= tol,
            "{what}: {a:?} vs {b:?} (tolerance {tol})"
        );
    }
}

fn report(name: &str, text: &str) -> serde_json::Value {
    let f = common::scratch_file("beyond", name, text);
    common::json_report(f.to_str().unwrap())
}

const ROBOT3R: &str = r#"title = "3R arm with its tip on a vertical line"
solver = "evaluate"
[robot]
type = "planar"
gravity = [0, -9.81]
links = [
  { joint = "R", length = 1.0, mass = 2.0, com = 0.5, inertia = 0.2 },
  { joint = "R", length = 0.8, mass = 1.5, com = 0.4, inertia = 0.1 },
  { joint = "R", length = 0.5, mass = 1.0, com = 0.25, inertia = 0.05 },
]
[configuration]
q = [0.3, 0.6, -0.4]
qdot = [0.5, -0.2, 0.1]
"#;

/// λ and q̈ of M q̈ + n = τ + Aᵀλ with A q̈ + Ȧ q̇ = 0 (the tip on x = const), as [define]
/// lines with Ȧ = ddt(A), against a penalty computation (M + AᵀA/ε) q̈ = τ − n − Aᵀ(Ȧq̇)/ε
/// on the numeric model (its error is O(ε)).
#[test]
fn constrained_accelerations_match_a_penalty_computation() {
    let text = format!(
        "{ROBOT3R}[define]
A = \"jacobian([1, 0]*p)\"
Adot = \"ddt(A)\"
tau = \"[1; -2; 0.5]\"
n = \"c + g\"
lambda = \"-inv(A*inv(M)*A')*(A*inv(M)*(tau - n) + Adot*qdot)\"
qdd_c = \"inv(M)*(tau - n + A'*lambda)\"
residual = \"A*qdd_c + Adot*qdot\"
"
    );
    let doc = report("constrained.toml", &text);
    let f = common::scratch_file("beyond", "constrained_model.toml", &text);
    let p = problem::load(&f).unwrap();
    let env = Env::new(&p, &|_| 1.0).unwrap();
    let model = problem::robot::build(&env, p.doc.robot.as_ref().unwrap()).unwrap();
    let q = DVector::from_vec(vec![0.3, 0.6, -0.4]);
    let qd = DVector::from_vec(vec![0.5, -0.2, 0.1]);
    let m = solve::algorithms::dynamics::mass_matrix(&model, &q);
    let n = solve::algorithms::dynamics::rnea(&model, &q, &qd, &DVector::zeros(3));
    let a = solve::algorithms::kinematics::jacobian(&model, &q)
        .linear
        .rows(0, 1)
        .into_owned();
    let (jdqd, _) = solve::algorithms::kinematics::jdot_qdot(&model, &q, &qd);
    let tau = DVector::from_vec(vec![1.0, -2.0, 0.5]);
    // The KKT system [M, −Aᵀ; A, 0] (q̈, λ) = (τ − n, −Ȧq̇), solved by LU.
    let mut kkt = DMatrix::zeros(4, 4);
    kkt.view_mut((0, 0), (3, 3)).copy_from(&m);
    kkt.view_mut((0, 3), (3, 1)).copy_from(&(-a.transpose()));
    kkt.view_mut((3, 0), (1, 3)).copy_from(&a);
    let mut rhs = DVector::zeros(4);
    rhs.rows_mut(0, 3).copy_from(&(&tau - &n));
    rhs[3] = -jdqd[0];
    let x = kkt.lu().solve(&rhs).expect("regular");
    close(
        &item(&doc, "define.qdd_c"),
        &x.as_slice()[..3],
        1e-9,
        "q̈ vs KKT",
    );
    close(&item(&doc, "define.lambda"), &[x[3]], 1e-9, "λ vs KKT");
    // The penalty model (M + AᵀA/ε) q̈ = τ − n − Aᵀ(Ȧq̇)/ε, error O(ε): Richardson's
    // 2 q̈(ε/2) − q̈(ε) at ε = 1e-6 leaves O(ε²) plus rounding ~1e-16/ε.
    let penalty = |eps: f64| {
        let lhs = &m + a.transpose() * &a / eps;
        let rhs = &tau - &n - a.transpose() * (jdqd[0] / eps);
        lhs.lu().solve(&rhs).expect("regular")
    };
    let qdd = penalty(0.5e-6) * 2.0 - penalty(1e-6);
    close(
        &item(&doc, "define.qdd_c"),
        qdd.as_slice(),
        1e-6,
        "q̈ vs penalty",
    );
    close(&item(&doc, "define.residual"), &[0.0], 1e-10, "A q̈ + Ȧ q̇");
    // Ȧ q̇ from ddt(A) equals the first entry of the kinematics' J̇ q̇.
    let adot = item(&doc, "define.Adot");
    let adot_qd: f64 = adot.iter().zip(qd.iter()).map(|(x, y)| x * y).sum();
    close(&[adot_qd], &[jdqd[0]], 1e-10, "Ȧ q̇ = (J̇ q̇)_x");
}

/// ddt() exactly: dt(M) = Ṁ and dt(J) = J̇ as functions of q, q̇; dt(c) carries q̈.
#[test]
fn dt_is_the_total_time_derivative_exactly() {
    let text = r#"solver = "evaluate"
[symbols]
l = "length [m]"
m = "mass [kg]"
[robot]
type = "planar"
gravity = [0, 0]
links = [
  { joint = "R", length = "l", mass = "m", com = "l/2", inertia = "m*l^2/12" },
  { joint = "R", length = "l", mass = "m", com = "l/2", inertia = "m*l^2/12" },
]
[define]
dM = "ddt(M) - Mdot"
dJ = "ddt(J) - Jdot"
dT = "ddt(T) - qdot'*M*qddot - qdot'*Mdot*qdot/2"
[expect.define]
dM = [["0", "0"], ["0", "0"]]
dJ = [["0", "0"], ["0", "0"]]
dT = "0"
"#;
    let f = common::scratch_file("beyond", "dt_exact.toml", text);
    solve().arg("--check").arg(&f).assert().success();
}

/// The interaction matrix against central differences of the pinhole projection
/// (u, v) = f (X, Y)/Z of a fixed point while the camera moves with the twist (V, Ω):
/// in the camera frame Ṗ = −V − Ω × P.
#[test]
fn interaction_matrix_matches_finite_differences_of_the_projection() {
    let (f, p) = (0.8, Vector3::new(0.3, -0.2, 1.7));
    let (u, v) = (f * p.x / p.z, f * p.y / p.z);
    let text = format!(
        "solver = \"evaluate\"\n[define]\nL = \"interaction({u:.17e}, {v:.17e}, {:.17e}, {f})\"\n",
        p.z
    );
    let doc = report("interaction.toml", &text);
    let l = item(&doc, "define.L");
    let project = |p: Vector3<f64>| (f * p.x / p.z, f * p.y / p.z);
    let h = 1e-6;
    for k in 0..6 {
        let mut tw = [0.0; 6];
        tw[k] = 1.0;
        let (vel, om) = (
            Vector3::new(tw[0], tw[1], tw[2]),
            Vector3::new(tw[3], tw[4], tw[5]),
        );
        let pdot = -vel - om.cross(&p);
        let (a, b) = (project(p + pdot * h), project(p - pdot * h));
        let fd = [(a.0 - b.0) / (2.0 * h), (a.1 - b.1) / (2.0 * h)];
        close(&[l[k], l[6 + k]], &fd, 1e-8, &format!("column {k}"));
    }
}

/// Tip positions of a 2R with lengths (1.05, 0.95), nominal (1, 1): the least-squares
/// calibration recovers Δl exactly from noise-free data, and within 4σ of the predicted
/// covariance σ²(ΦᵀΦ)⁻¹ from noisy data.
#[test]
fn calibration_recovers_the_lengths_exactly_and_within_the_covariance() {
    let qs: [[f64; 2]; 5] = [
        [0.2, 0.9],
        [1.1, -0.6],
        [-0.4, 1.8],
        [2.0, 0.3],
        [0.7, -1.4],
    ];
    let l = [1.05, 0.95];
    let sigma = 1e-3;
    let mut seed: u64 = 12345;
    let mut noise = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * 3f64.sqrt() * sigma
    };
    for noisy in [false, true] {
        let mut text = String::from(
            "solver = \"evaluate\"\n[robot]\ntype = \"planar\"\ngravity = [0, 0]\nlinks = [{ joint = \"R\", length = 1 }, { joint = \"R\", length = 1 }]\n",
        );
        let mut defs =
            String::from("[define]\nPhi = \"[cos(q1), cos(q1 + q2); sin(q1), sin(q1 + q2)]\"\n");
        let (mut rows, mut errs) = (Vec::new(), Vec::new());
        for (i, q) in qs.iter().enumerate() {
            let (c1, s1, c12, s12) = (
                q[0].cos(),
                q[0].sin(),
                (q[0] + q[1]).cos(),
                (q[0] + q[1]).sin(),
            );
            let (mut x, mut y) = (l[0] * c1 + l[1] * c12, l[0] * s1 + l[1] * s12);
            if noisy {
                x += noise();
                y += noise();
            }
            text += &format!("[[state]]\nname = \"s{i}\"\nq = [{}, {}]\n", q[0], q[1]);
            defs += &format!("\"dp@s{i}\" = \"[{x:.17e}; {y:.17e}] - p\"\n");
            rows.push(format!("Phi@s{i}"));
            errs.push(format!("dp@s{i}"));
        }
        defs += &format!(
            "\"dl@s0\" = \"pinv([{}])*[{}]\"\n\"cov@s0\" = \"{sigma}^2*inv([{r}]'*[{r}])\"\n\"kappa@s0\" = \"cond([{r}])\"\n",
            rows.join("; "),
            errs.join("; "),
            r = rows.join("; ")
        );
        let doc = report(&format!("calibration_{noisy}.toml"), &(text + &defs));
        let dl = item(&doc, "define.s0.dl");
        let truth = [0.05, -0.05];
        if !noisy {
            close(&dl, &truth, 1e-12, "noise-free Δl");
        } else {
            let cov = item(&doc, "define.s0.cov");
            for k in 0..2 {
                let bound = 4.0 * cov[3 * k].sqrt();
                assert!(
                    (dl[k] - truth[k]).abs() <= bound,
                    "Δl{k} = {} vs {} ± {bound}",
                    dl[k],
                    truth[k]
                );
            }
        }
        let kappa = item(&doc, "define.s0.kappa")[0];
        assert!(kappa > 1.0 && kappa < 10.0, "cond = {kappa}");
    }
}

fn fails(name: &str, text: &str) -> String {
    common::fails_with_2("beyond", name, text)
}

#[test]
fn rank_deficient_constraint_interaction_and_regressor_exit_2_with_the_number_and_the_fix() {
    let constraint = format!(
        "{ROBOT3R}[define]\nA = \"[jacobian([1, 0]*p); 2*jacobian([1, 0]*p)]\"\nk = \"cond(A)\"\n"
    );
    let cases: [(&str, &str, &[&str]); 4] = [
        // Two copies of one constraint (the tip on x = const, twice).
        (
            "constraint.toml",
            &constraint,
            &["`define.k`", "rank 1 < 2", "σ_min", "drop the redundant constraints"],
        ),
        // Two identical features: the stacked 4×6 interaction matrix has rank 2.
        (
            "features.toml",
            "solver = \"evaluate\"\n[define]\nL1 = \"interaction(0.1, 0.2, 1.5, 0.8)\"\nL = \"[L1; L1]\"\nk = \"cond(L)\"\n",
            &["rank 2 < 4", "σ_min", "choose features"],
        ),
        // One configuration of a 2R cannot separate l1 from l2 at q2 = 0: Φ = [1, 1; 0, 0].
        (
            "regressor.toml",
            "solver = \"evaluate\"\n[define]\nPhi = \"[cos(0), cos(0); sin(0), sin(0)]\"\nk = \"cond([Phi; 2*Phi])\"\n",
            &["rank 1 < 2", "σ_min = 0.000e0", "not identifiable", "add samples"],
        ),
        // ddt() needs the robot's state variables.
        (
            "dt_norobot.toml",
            "solver = \"evaluate\"\n[symbols]\nx = \"a symbol\"\n[define]\nd = \"ddt([x; 2*x])\"\n",
            &["`define.d`", "needs a [robot]"],
        ),
    ];
    for (name, text, needles) in cases {
        let e = fails(name, text);
        assert!(needles.iter().all(|n| e.contains(n)), "{name}: {e}");
    }
}

/// nsolve on the robot: the elastic-joint equilibrium g(q) + K (q − θ) = 0 of the 3R for
/// a given θ satisfies the equation with g from the numeric model (Newton–Euler at the
/// root, not the language) within 1e-9; the box search over [−π, π]³ finds that root
/// and no other (K ≫ ‖∂g/∂q‖); `at(g, q, root)` equals the numeric model's g there.
#[test]
fn elastic_joint_equilibrium_by_nsolve_satisfies_the_numeric_model() {
    let text = format!(
        "{ROBOT3R}[define]
theta = \"[0.4; -0.2; 0.3]\"
K = \"diag([400; 300; 200])\"
q_eq = \"nsolve(g + K*(q - theta), q, theta)\"
q_all = \"nsolve(g + K*(q - theta), q, -pi*ones(3, 1), pi*ones(3, 1))\"
g_eq = \"at(g, q, q_eq)\"
"
    );
    let doc = report("elastic.toml", &text);
    let f = common::scratch_file("beyond", "elastic_model.toml", &text);
    let p = problem::load(&f).unwrap();
    let env = Env::new(&p, &|_| 1.0).unwrap();
    let model = problem::robot::build(&env, p.doc.robot.as_ref().unwrap()).unwrap();
    let root = DVector::from_vec(item(&doc, "define.q_eq"));
    let g = solve::algorithms::dynamics::gravity(&model, &root);
    let theta = DVector::from_vec(vec![0.4, -0.2, 0.3]);
    let k = DVector::from_vec(vec![400.0, 300.0, 200.0]);
    let residual = &g + k.component_mul(&(&root - &theta));
    assert!(residual.amax() <= 1e-9, "{residual}");
    close(
        &item(&doc, "define.q_all"),
        root.as_slice(),
        1e-9,
        "the only root in the box",
    );
    close(
        &item(&doc, "define.g_eq"),
        g.as_slice(),
        1e-9,
        "at(g, q, root)",
    );
}

/// 24.07.08-ex3 with numbers: the regulation equilibrium of the two masses by nsolve (the
/// unknowns bound inside the call) equals the linear solve of the statics (1e-12), and
/// q̄ = qd as the official solution says.
#[test]
fn two_mass_equilibrium_by_nsolve_matches_the_linear_statics() {
    let text = "solver = \"evaluate\"
[symbols]
M = { description = \"load mass\", value = 2 }
K = { description = \"stiffness\", value = 150 }
KP = { description = \"gain\", value = 40 }
g0 = { description = \"gravity\", value = 9.81 }
qd = { description = \"desired position\", value = 0.3 }
[define]
theta_d = \"qd - M*g0/K\"
linear = \"solve([K, -K; -K, K + KP], [M*g0; KP*theta_d - M*g0])\"
nonlinear = \"nsolve([K*(x - th) - M*g0; K*(th - x) + M*g0 - KP*(theta_d - th)], [x, th], [0; 0])\"
difference = \"nonlinear - linear\"
";
    let doc = report("two_mass.toml", text);
    close(
        &item(&doc, "define.difference"),
        &[0.0, 0.0],
        1e-12,
        "nsolve − solve",
    );
    close(
        &item(&doc, "define.nonlinear")[..1],
        &[0.3],
        1e-12,
        "q̄ = qd",
    );
}

#[test]
fn nsolve_bad_input_exits_2_naming_the_definition() {
    let cases: [(&str, &str, &[&str]); 4] = [
        (
            "ns_size.toml",
            "solver = \"evaluate\"\n[define]\nr = \"nsolve([x; y; x], [x, y], [1; 1])\"\n",
            &["`define.r`", "3×1", "2 unknown(s)", "square"],
        ),
        (
            "ns_singular.toml",
            "solver = \"evaluate\"\n[define]\nr = \"nsolve([x - y; 2*x - 2*y], [x, y], [1; 0])\"\n",
            &["`define.r`", "singular", "σ_min = 0.000e0", "start elsewhere"],
        ),
        (
            "ns_none.toml",
            "solver = \"evaluate\"\n[define]\nr = \"nsolve(x^2 + 1, x, 0.5)\"\n",
            &["`define.r`", "no convergence from x0 = (0.500000)", "‖f‖ = 1.000e0"],
        ),
        (
            "ns_budget.toml",
            "solver = \"evaluate\"\n[define]\nr = \"nsolve([a; b; c; d; e1; f; g1; h; i], [a, b, c, d, e1, f, g1, h, i], zeros(9, 1), ones(9, 1))\"\n",
            &["`define.r`", "2^9 starts", "budget of 256", "stage: the grid of starts"],
        ),
    ];
    for (name, text, want) in cases {
        let err = fails(name, text);
        for w in want {
            assert!(err.contains(w), "{name}: missing {w:?} in {err}");
        }
    }
}

/// The grasp worked example passes its hand-computed expectations (G, zero net wrench of
/// the internal forces, half the weight per grip).
#[test]
fn grasp_fixture_checks() {
    let out = solve()
        .args(["--check", "tests/fixtures/beyond/grasp.toml"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{text}");
    assert!(text.contains("4 checks: 4 passed, 0 failed"), "{text}");
}
