//! Numeric kinematics and dynamics against reference values from independent tools.
//!
//! See: /work/shared/oracles/README.md. `tests/fixtures/dh_cases.json` and
//! `tests/fixtures/rrpr_cases.json` are verbatim copies of the shared oracle files,
//! computed with Pinocchio 4.1 (cross-checked with the Robotics Toolbox for Python 1.5 and
//! a complex-step Lagrangian, agreement ≈ 1e-13) and, for the RRPR robot of the 4 Feb 2021
//! exam (Ex. 1), SymPy 1.14 + Pinocchio.
//!
//! Tolerance: every entry must satisfy |ours − ref| ≤ 1e-10 · max(1, |ref|)
//! (absolute below 1, relative above).

use nalgebra::{DMatrix, DVector, Matrix3, Vector2, Vector3};
use serde_json::Value;
use solve::algorithms::dynamics::{gravity, mass_matrix, rnea, velocity_terms};
use solve::algorithms::kinematics::{end_effector, jacobian, jdot_qdot};
use solve::model::build::{dh, planar, DhConvention, DhLink, PlanarLink};
use solve::model::{JointKind, RobotModel};

const TOL: f64 = 1e-10;

fn load(name: &str) -> Value {
    let path = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&path).expect("fixture")).expect("json")
}

fn nums(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn vec3(v: &Value) -> Vector3<f64> {
    Vector3::from_column_slice(&nums(v))
}

fn dvec(v: &Value) -> DVector<f64> {
    DVector::from_vec(nums(v))
}

fn mat(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = v.as_array().unwrap().iter().map(nums).collect();
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

fn assert_close(what: &str, ours: &[f64], reference: &[f64]) {
    assert_eq!(ours.len(), reference.len(), "{what}: length");
    for (k, (a, b)) in ours.iter().zip(reference).enumerate() {
        assert!(
            (a - b).abs() <= TOL * b.abs().max(1.0),
            "{what}[{k}]: ours {a:e}, reference {b:e}, diff {:e}",
            (a - b).abs()
        );
    }
}

fn assert_mat(what: &str, ours: &DMatrix<f64>, reference: &DMatrix<f64>) {
    assert_eq!(ours.shape(), reference.shape(), "{what}: shape");
    assert_close(what, ours.as_slice(), reference.as_slice());
}

/// Builds a robot exactly as the oracle's `conventions` entry reads a spec.
fn dh_robot(spec: &Value) -> RobotModel {
    let convention = match spec["convention"].as_str().unwrap() {
        "standard" => DhConvention::Standard,
        "modified" => DhConvention::Modified,
        other => panic!("unknown convention {other}"),
    };
    let links: Vec<DhLink> = spec["links"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| {
            let inertia = mat(&l["inertia"]);
            DhLink {
                kind: match l["type"].as_str().unwrap() {
                    "R" => JointKind::Revolute,
                    "P" => JointKind::Prismatic,
                    other => panic!("unknown joint type {other}"),
                },
                a: l["a"].as_f64().unwrap(),
                alpha: l["alpha"].as_f64().unwrap(),
                d: l["d"].as_f64().unwrap(),
                theta: l["theta"].as_f64().unwrap(),
                mass: l["mass"].as_f64().unwrap(),
                com: vec3(&l["com"]),
                inertia: Matrix3::from_fn(|i, j| inertia[(i, j)]),
            }
        })
        .collect();
    dh(
        &links,
        convention,
        vec3(&spec["gravity"]),
        vec3(&spec["tool"]),
    )
}

#[test]
fn dh_robots_match_pinocchio() {
    let oracle = load("dh_cases.json");
    let robots = oracle["robots"].as_array().unwrap();
    assert_eq!(robots.len(), 12);
    let mut checked = 0;
    for spec in robots {
        let name = spec["name"].as_str().unwrap();
        let model = dh_robot(spec);
        assert_eq!(model.dof() as u64, spec["n"].as_u64().unwrap());
        for (k, case) in spec["cases"].as_array().unwrap().iter().enumerate() {
            let at = |what: &str| format!("{name} case {k}: {what}");
            let (q, qd, qdd) = (dvec(&case["q"]), dvec(&case["qd"]), dvec(&case["qdd"]));
            assert_mat(&at("M"), &mass_matrix(&model, &q), &mat(&case["M"]));
            assert_close(
                &at("c"),
                velocity_terms(&model, &q, &qd).as_slice(),
                &nums(&case["c"]),
            );
            assert_close(&at("g"), gravity(&model, &q).as_slice(), &nums(&case["g"]));
            assert_close(
                &at("tau"),
                rnea(&model, &q, &qd, &qdd).as_slice(),
                &nums(&case["tau"]),
            );
            assert_mat(&at("J"), &jacobian(&model, &q).linear, &mat(&case["J"]));
            let (jdqd, _) = jdot_qdot(&model, &q, &qd);
            assert_close(&at("Jdot_qd"), jdqd.as_slice(), &nums(&case["Jdot_qd"]));
            assert_close(
                &at("p_ee"),
                end_effector(&model, &q).p.as_slice(),
                &nums(&case["p_ee"]),
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 36);
}

#[test]
fn puma560_matches_pinocchio() {
    let oracle = load("dh_cases.json");
    let puma = &oracle["puma560"];
    let model = dh_robot(&puma["spec"]);
    for (name, config) in puma["configs"].as_object().unwrap() {
        let q = dvec(&config["q"]);
        assert_mat(
            &format!("puma {name}: M"),
            &mass_matrix(&model, &q),
            &mat(&config["M"]),
        );
        assert_close(
            &format!("puma {name}: g"),
            gravity(&model, &q).as_slice(),
            &nums(&config["g"]),
        );
        assert_close(
            &format!("puma {name}: p_ee"),
            end_effector(&model, &q).p.as_slice(),
            &nums(&config["p_ee"]),
        );
    }
}

/// The RRPR robot of the 4 Feb 2021 exam, Ex. 1, as a planar chain.
/// See: /work/shared/seeds/README.md (geometry) and rrpr_cases.json `robot`.
fn rrpr(p: &Value) -> RobotModel {
    let f = |k: &str| p[k].as_f64().unwrap();
    let link = |kind, length, mass, com: (f64, f64), inertia| PlanarLink {
        kind,
        length,
        angle: 0.0,
        mass,
        com: Vector2::new(com.0, com.1),
        inertia,
    };
    use JointKind::{Prismatic as P, Revolute as R};
    planar(
        &[
            // link 1: length a1, COM at dc1 along it
            link(R, f("a1"), f("m1"), (f("dc1"), 0.0), f("I1")),
            // link 2: zero length, COM on the joint-2 axis
            link(R, 0.0, f("m2"), (0.0, 0.0), f("I2")),
            // link 3: slides along the link-2 direction; body origin at q3 (joint 4),
            // COM at q3 − dc3
            link(P, 0.0, f("m3"), (-f("dc3"), 0.0), f("I3")),
            // link 4: COM at dc4 along it
            link(R, 0.0, f("m4"), (f("dc4"), 0.0), f("I4")),
        ],
        Vector2::new(0.0, -f("g0")),
    )
}

#[test]
fn rrpr_matches_sympy_and_pinocchio() {
    let oracle = load("rrpr_cases.json");
    let cases = oracle["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 5);
    for (k, case) in cases.iter().enumerate() {
        let model = rrpr(&case["params"]);
        let (q, qd) = (dvec(&case["q"]), dvec(&case["qd"]));
        assert_mat(
            &format!("rrpr {k}: M"),
            &mass_matrix(&model, &q),
            &mat(&case["M"]),
        );
        assert_close(
            &format!("rrpr {k}: g"),
            gravity(&model, &q).as_slice(),
            &nums(&case["g"]),
        );
        assert_close(
            &format!("rrpr {k}: c"),
            velocity_terms(&model, &q, &qd).as_slice(),
            &nums(&case["c"]),
        );
    }
}
