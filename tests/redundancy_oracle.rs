//! The redundancy solver against independent computations:
//! - the DH oracle (Pinocchio, cross-checked with the Robotics Toolbox; copied from
//!   ../shared/oracles/dh_cases.json into tests/fixtures/): q̈ and τ of four objectives on
//!   spatial DH robots (standard and modified, R and P joints), three states each;
//! - the numeric variant of 13 Feb 2023 Ex. 1 (vertical plane, q̇ ≠ 0) against a
//!   planar-3R model written out by hand in this file (closed-form kinematics,
//!   Σ m Jᵀ J inertia, finite-difference Christoffel symbols, ∂U/∂q gravity).

use serde_json::Value as J;
use solve::report::{Report, Value};

fn run(text: &str) -> Report {
    let p = solve::problem::parse_str("generated.toml", text).expect("valid problem");
    solve::solvers::solve(&p).expect("solvable")
}

fn vector(r: &Report, path: &str) -> Vec<f64> {
    match &r.item(path).unwrap_or_else(|| panic!("{path}")).value {
        Value::Vector(v) => v.clone(),
        other => panic!("{path} is {other:?}"),
    }
}

fn floats(v: &J) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn list(v: &[f64]) -> String {
    let s: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", s.join(", "))
}

/// Tolerance for the oracle: |ours − ref| ≤ 1e-8 · max(1, |ref|) (the min-‖τ‖ solutions
/// reach accelerations of order 1e2, so the comparison is relative).
fn close(a: &[f64], b: &[f64], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}");
    for (x, y) in a.iter().zip(b) {
        assert!(
            (x - y).abs() <= 1e-8 * y.abs().max(1.0),
            "{what}: {a:?} vs {b:?}"
        );
    }
}

#[test]
fn dh_robots_match_the_oracle_for_four_objectives() {
    let d: J = serde_json::from_str(include_str!("fixtures/dh_cases.json")).unwrap();
    let mut checked = 0;
    for robot in d["robots"].as_array().unwrap() {
        if robot["task_rows"].as_array().unwrap().len() != 3 {
            continue; // planar DH robots use task rows x, y only
        }
        let mut links = String::new();
        for l in robot["links"].as_array().unwrap() {
            let rows: Vec<String> = l["inertia"]
                .as_array()
                .unwrap()
                .iter()
                .map(|r| list(&floats(r)))
                .collect();
            links.push_str(&format!(
                "  {{ joint = \"{}\", a = {:?}, alpha = {:?}, d = {:?}, theta = {:?}, mass = {:?}, com = {}, inertia = [{}] }},\n",
                l["type"].as_str().unwrap(),
                l["a"].as_f64().unwrap(),
                l["alpha"].as_f64().unwrap(),
                l["d"].as_f64().unwrap(),
                l["theta"].as_f64().unwrap(),
                l["mass"].as_f64().unwrap(),
                list(&floats(&l["com"])),
                rows.join(", ")
            ));
        }
        for case in robot["cases"].as_array().unwrap() {
            let red = &case["redundancy"];
            if red.is_null() {
                continue;
            }
            let text = format!(
                "solver = \"redundancy\"\n[robot]\ntype = \"dh\"\nconvention = \"{}\"\ngravity = {}\ntool = {}\nlinks = [\n{links}]\n\
                 [configuration]\nq = {}\nqdot = {}\n[task]\nkind = \"position\"\nacceleration = {}\n[objective]\n\
                 minimize = [\"joint_acceleration\", \"inertia_weighted_acceleration\", \"torque\", \"absolute_joint_acceleration\"]\n",
                robot["convention"].as_str().unwrap(),
                list(&floats(&robot["gravity"])),
                list(&floats(&robot["tool"])),
                list(&floats(&case["q"])),
                list(&floats(&case["qd"])),
                list(&floats(&red["pdd"])),
            );
            let r = run(&text);
            let name = robot["name"].as_str().unwrap();
            close(
                &vector(&r, "kinematics.b"),
                &floats(&red["b"]),
                &format!("{name} b"),
            );
            for (ours, theirs) in [
                ("joint_acceleration", "min_qdd_norm"),
                ("inertia_weighted_acceleration", "min_qdd_M_weighted"),
                ("torque", "min_tau_norm"),
                ("absolute_joint_acceleration", "min_T_qdd_norm"),
            ] {
                close(
                    &vector(&r, &format!("{ours}.qddot")),
                    &floats(&red[theirs]["qdd"]),
                    &format!("{name} {ours} q̈"),
                );
                close(
                    &vector(&r, &format!("{ours}.tau")),
                    &floats(&red[theirs]["tau"]),
                    &format!("{name} {ours} τ"),
                );
            }
            checked += 1;
        }
    }
    assert!(checked >= 20, "only {checked} oracle states checked");
}

// ---- An independent planar 3R model, written out by hand. ----

const L: f64 = 0.5; // link length [m]
const MASS: f64 = 5.0; // [kg]
const D: f64 = 0.25; // COM distance [m]
const IZ: f64 = 0.104; // barycentric inertia [kg m²]
const G0: f64 = 9.81;

fn angles(q: &[f64]) -> [f64; 3] {
    [q[0], q[0] + q[1], q[0] + q[1] + q[2]]
}

/// Jacobian (2×3) of the point at distance `d` along link `i` (0-based).
fn point_jacobian(q: &[f64], i: usize, d: f64) -> [[f64; 3]; 2] {
    let th = angles(q);
    let mut j = [[0.0; 3]; 2];
    // Column k: Σ_{m = k..=i} len_m (−sin θ_m, cos θ_m).
    for (k, _) in th.iter().enumerate().take(i + 1) {
        for (m, t) in th.iter().enumerate().take(i + 1).skip(k) {
            let len = if m == i { d } else { L };
            j[0][k] -= len * t.sin();
            j[1][k] += len * t.cos();
        }
    }
    j
}

fn inertia(q: &[f64]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        let j = point_jacobian(q, i, D);
        for a in 0..3 {
            for b in 0..3 {
                m[a][b] += MASS * (j[0][a] * j[0][b] + j[1][a] * j[1][b]);
                if a <= i && b <= i {
                    m[a][b] += IZ;
                }
            }
        }
    }
    m
}

fn potential(q: &[f64]) -> f64 {
    let th = angles(q);
    let mut u = 0.0;
    for i in 0..3 {
        let y: f64 = (0..i).map(|m| L * th[m].sin()).sum::<f64>() + D * th[i].sin();
        u += MASS * G0 * y;
    }
    u
}

/// n = c + g with c from Christoffel symbols of finite-difference ∂M/∂q and g = ∂U/∂q.
fn bias(q: &[f64], qd: &[f64]) -> [f64; 3] {
    let h = 1e-6;
    let mut dm = [[[0.0; 3]; 3]; 3]; // dm[k][i][j] = ∂M_ij/∂q_k
    let mut g = [0.0; 3];
    for k in 0..3 {
        let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
        qp[k] += h;
        qm[k] -= h;
        let (mp, mn) = (inertia(&qp), inertia(&qm));
        for i in 0..3 {
            for j in 0..3 {
                dm[k][i][j] = (mp[i][j] - mn[i][j]) / (2.0 * h);
            }
        }
        g[k] = (potential(&qp) - potential(&qm)) / (2.0 * h);
    }
    let mut n = g;
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                n[i] += 0.5 * (dm[k][i][j] + dm[j][i][k] - dm[i][j][k]) * qd[j] * qd[k];
            }
        }
    }
    n
}

#[test]
fn numeric_variant_of_feb2023_ex1_matches_a_hand_written_model() {
    use nalgebra::{DMatrix, DVector, Matrix3};
    let q = [
        std::f64::consts::FRAC_PI_4,
        -std::f64::consts::FRAC_PI_2,
        std::f64::consts::FRAC_PI_2,
    ];
    let qd = [0.3, -0.2, 0.5];
    let text = include_str!("../problems/feb2023_ex1.toml")
        .replace(
            "length = \"l\", mass = \"m\", com = \"l/2\", inertia = \"m*l^2/12\"",
            "length = 0.5, mass = 5, com = 0.25, inertia = 0.104",
        )
        .replace(
            "gravity = [0, 0]   # horizontal plane",
            "gravity = [0, -9.81]",
        )
        .replace("qdot = [0, 0, 0]", "qdot = [0.3, -0.2, 0.5]")
        .replace("l = \"link length [m]\"\nm = \"link mass [kg]\"\n", "");
    let r = run(&text);
    assert!(r.symbols.is_empty());

    let th = angles(&q);
    let thd = [qd[0], qd[0] + qd[1], qd[0] + qd[1] + qd[2]];
    let jee = point_jacobian(&q, 2, L);
    let j = DMatrix::from_fn(2, 3, |a, b| jee[a][b]);
    let jdqd = DVector::from_vec(vec![
        -(0..3)
            .map(|m| L * th[m].cos() * thd[m] * thd[m])
            .sum::<f64>(),
        -(0..3)
            .map(|m| L * th[m].sin() * thd[m] * thd[m])
            .sum::<f64>(),
    ]);
    let b = DVector::from_vec(vec![1.0, 0.0]) - jdqd;
    let m = inertia(&q);
    let mm = DMatrix::from_fn(3, 3, |a, c| m[a][c]);
    let m_inv = mm.clone().try_inverse().unwrap();
    let n = DVector::from_vec(bias(&q, &qd).to_vec());
    let pinv_w = |w_inv: &DMatrix<f64>, a: &DMatrix<f64>| {
        w_inv * a.transpose() * (a * w_inv * a.transpose()).try_inverse().unwrap()
    };
    let t = Matrix3::new(1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 1.0, 1.0, 1.0);
    let w_abs = DMatrix::from_fn(3, 3, |a, c| (t.transpose() * t)[(a, c)]);
    let id = DMatrix::identity(3, 3);
    let qdd_a = pinv_w(&id, &j) * &b;
    let qdd_b = pinv_w(&w_abs.clone().try_inverse().unwrap(), &j) * &b;
    let qdd_c = pinv_w(&m_inv, &j) * &b;
    let jm = &j * &m_inv;
    let tau_d = pinv_w(&id, &jm) * (&b + &jm * &n);
    let expected = [
        ("joint_acceleration", &mm * &qdd_a + &n),
        ("absolute_joint_acceleration", &mm * &qdd_b + &n),
        ("inertia_weighted_acceleration", &mm * &qdd_c + &n),
        ("torque", tau_d),
    ];
    // Finite-difference Christoffel symbols (h = 1e-6) bound the agreement: 1e-6 relative.
    for (name, tau) in expected {
        let ours = vector(&r, &format!("{name}.tau"));
        for (x, y) in ours.iter().zip(tau.iter()) {
            assert!(
                (x - y).abs() <= 1e-6 * y.abs().max(1.0),
                "{name}: {ours:?} vs {tau}"
            );
        }
    }
}
