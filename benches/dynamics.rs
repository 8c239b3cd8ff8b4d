//! Timing of inverse dynamics (RNEA) and the mass matrix (CRBA) for the Puma 560 (6R,
//! standard DH, from tests/fixtures/dh_cases.json, see /work/shared/oracles/README.md)
//! and a planar 3R arm, with the allocation-free workspace API and the simple one.
//!
//! Run: `cargo bench --bench dynamics -- --warm-up-time 1 --measurement-time 3`

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::{DMatrix, DVector, Matrix3, Vector2, Vector3};
use serde_json::Value;
use solve::algorithms::dynamics::{mass_matrix, mass_matrix_in, rnea, rnea_in, Workspace};
use solve::model::build::{dh, planar, DhConvention, DhLink, PlanarLink};
use solve::model::{JointKind, RobotModel};

fn nums(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn puma560() -> RobotModel {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/dh_cases.json");
    let oracle: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let spec = &oracle["puma560"]["spec"];
    let links: Vec<DhLink> = spec["links"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| {
            let rows: Vec<f64> = l["inertia"]
                .as_array()
                .unwrap()
                .iter()
                .flat_map(nums)
                .collect();
            DhLink {
                kind: JointKind::Revolute,
                a: l["a"].as_f64().unwrap(),
                alpha: l["alpha"].as_f64().unwrap(),
                d: l["d"].as_f64().unwrap(),
                theta: l["theta"].as_f64().unwrap(),
                mass: l["mass"].as_f64().unwrap(),
                com: Vector3::from_column_slice(&nums(&l["com"])),
                inertia: Matrix3::from_row_slice(&rows),
            }
        })
        .collect();
    dh(
        &links,
        DhConvention::Standard,
        Vector3::from_column_slice(&nums(&spec["gravity"])),
        Vector3::zeros(),
    )
}

fn planar_3r() -> RobotModel {
    let link = |l: f64, m: f64| PlanarLink {
        kind: JointKind::Revolute,
        length: l,
        angle: 0.0,
        mass: m,
        com: Vector2::new(l / 2.0, 0.0),
        inertia: m * l * l / 12.0,
    };
    planar(
        &[link(1.0, 3.0), link(0.8, 2.0), link(0.5, 1.0)],
        Vector2::new(0.0, -9.81),
    )
}

fn bench_robot(c: &mut Criterion, name: &str, model: &RobotModel) {
    let n = model.dof();
    let q = DVector::from_fn(n, |i, _| 0.3 + 0.2 * i as f64);
    let qd = DVector::from_fn(n, |i, _| -0.5 + 0.3 * i as f64);
    let qdd = DVector::from_fn(n, |i, _| 1.0 - 0.4 * i as f64);
    let mut ws = Workspace::new(model);
    let mut tau = vec![0.0; n];
    let mut m = DMatrix::zeros(n, n);
    c.bench_function(&format!("{name}/rnea_in"), |b| {
        b.iter(|| {
            rnea_in(
                model,
                &mut ws,
                black_box(q.as_slice()),
                black_box(qd.as_slice()),
                black_box(qdd.as_slice()),
                &model.gravity,
                &mut tau,
            );
            black_box(&tau);
        })
    });
    c.bench_function(&format!("{name}/rnea"), |b| {
        b.iter(|| rnea(model, black_box(&q), black_box(&qd), black_box(&qdd)))
    });
    c.bench_function(&format!("{name}/mass_matrix_in"), |b| {
        b.iter(|| {
            mass_matrix_in(model, &mut ws, black_box(q.as_slice()), &mut m);
            black_box(&m);
        })
    });
    c.bench_function(&format!("{name}/mass_matrix"), |b| {
        b.iter(|| mass_matrix(model, black_box(&q)))
    });
}

fn dynamics(c: &mut Criterion) {
    bench_robot(c, "puma560", &puma560());
    bench_robot(c, "planar_3r", &planar_3r());
}

criterion_group!(benches, dynamics);
criterion_main!(benches);
