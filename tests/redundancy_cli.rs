//! `solver = "redundancy"`, schemes form, as it is used: properties of each scheme read
//! back from the JSON report of generated problem files, the archive answers the
//! official solutions get wrong, and each class of bad input (exit status 2).

use predicates::prelude::*;
use serde_json::Value;
use std::path::PathBuf;

mod common;
use common::solve;

fn scratch(name: &str, text: &str) -> PathBuf {
    common::scratch_file("redundancy", name, text)
}

fn report(path: &PathBuf) -> Value {
    let out = solve()
        .arg(path)
        .args(["--format", "json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn item(r: &Value, path: &str) -> Vec<f64> {
    let (sec, key) = path.split_once('.').unwrap();
    let s = r["sections"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["id"] == sec)
        .unwrap_or_else(|| panic!("no section {sec}"));
    let i = s["items"]
        .as_array()
        .unwrap()
        .iter()
        .find(|i| i["key"] == key)
        .unwrap_or_else(|| panic!("no item {path}"));
    match &i["value"] {
        Value::Number(x) => vec![x.as_f64().unwrap()],
        Value::Array(a) => a
            .iter()
            .flat_map(|x| match x {
                Value::Array(r) => r.iter().map(|y| y.as_f64().unwrap()).collect(),
                y => vec![y.as_f64().unwrap()],
            })
            .collect(),
        Value::Bool(b) => vec![if *b { 1.0 } else { 0.0 }],
        other => panic!("{path} is {other}"),
    }
}

/// A small deterministic generator (xorshift), so the cases are reproducible.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    fn row(&mut self, n: usize) -> String {
        let v: Vec<String> = (0..n).map(|_| format!("{:.6}", self.next())).collect();
        format!("[{}]", v.join(", "))
    }
}

/// Random redundant 3R planar configurations: every scheme's defining property.
#[test]
fn scheme_properties_on_random_3r_configurations() {
    let mut rng = Rng(0x9e3779b97f4a7c15);
    for case in 0..12 {
        let q: Vec<String> = (0..3).map(|_| format!("{:.6}", 2.5 * rng.next())).collect();
        let text = format!(
            r#"solver = "redundancy"
[robot]
type = "planar"
gravity = [0, -9.81]
links = [
  {{ joint = "R", length = 1, mass = 2, com = 0.5, inertia = 0.2 }},
  {{ joint = "R", length = 0.8, mass = 1.5, com = 0.4, inertia = 0.1 }},
  {{ joint = "R", length = 0.5, mass = 1, com = 0.25, inertia = 0.05 }},
]
[configuration]
q = [{q}]
[[task]]
kind = "position"
velocity = {v}
[[task]]
kind = "angle"
velocity = {w:.6}
[objective]
level = "velocity"
damping = 1e-7
schemes = [
  {{ scheme = "pseudoinverse", tasks = [1], id = "ps" }},
  {{ scheme = "damped", tasks = [1], id = "dls" }},
  {{ scheme = "null_space", tasks = [1], id = "ns" }},
  {{ scheme = "reduced_gradient", tasks = [1], id = "rg" }},
  {{ scheme = "task_priority", id = "tp" }},
  {{ scheme = "inertia_weighted", tasks = [1], id = "kin" }},
]
[objective.gradient]
function = "potential_energy"
sense = "minimize"
step = 0.3
"#,
            q = q.join(", "),
            v = rng.row(2),
            w = rng.next()
        );
        let r = report(&scratch(&format!("props_{case}.toml"), &text));
        let tol = 1e-9;
        // The first task is realized exactly by every exact scheme, and by the first
        // level of task priority.
        for s in ["ps", "ns", "rg", "tp", "kin"] {
            let e = item(&r, &format!("{s}.error_1"));
            assert!(
                e.iter().all(|x| x.abs() < tol),
                "case {case}, {s}: e1 = {e:?}"
            );
        }
        // The null-space term leaves the task unchanged.
        let (a, b) = (item(&r, "ps.realized_1"), item(&r, "ns.realized_1"));
        assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < tol));
        // The reduced-gradient command lies on the self-motion manifold of the task:
        // J x_RG = b (its e1 is zero above), so x_RG − J#b is a null-space motion.
        // Damped least squares with a tiny μ is the pseudoinverse.
        let (ps, dls) = (item(&r, "ps.qdot"), item(&r, "dls.qdot"));
        assert!(ps.iter().zip(&dls).all(|(x, y)| (x - y).abs() < 1e-6));
        // Minimum kinetic energy among the exact solutions: the task part J_M# b of the
        // inertia-weighted command (its null-space part is (I − J_M# J) x₀).
        let (m, xt) = (item(&r, "dynamics.M"), item(&r, "kin.x_task"));
        let tk: f64 = 0.5
            * (0..3)
                .map(|i| (0..3).map(|k| xt[i] * m[i * 3 + k] * xt[k]).sum::<f64>())
                .sum::<f64>();
        for s in ["ps", "ns", "rg", "tp"] {
            assert!(tk <= item(&r, &format!("{s}.kinetic_energy"))[0] + 1e-12);
        }
    }
}

/// SNS on random given Jacobians: within every bound, and J q̇ = s ẋ.
#[test]
fn sns_respects_every_bound_and_realizes_the_scaled_task() {
    let mut rng = Rng(0x2545f4914f6cdd1d);
    for case in 0..16 {
        let j = format!("[{}, {}]", rng.row(4), rng.row(4));
        let v = rng.row(2).replace(['[', ']'], "");
        let scale = 1.0 + 4.0 * (case as f64);
        let bounds: Vec<String> = (0..4)
            .map(|_| format!("{:.4}", 0.3 + 0.7 * rng.next().abs()))
            .collect();
        let text = format!(
            r#"solver = "redundancy"
[task]
kind = "jacobian"
jacobian = {j}
velocity = [{v}]
[objective]
level = "velocity"
schemes = ["sns"]
[objective.bounds]
qdot = [{b}]
"#,
            b = bounds.join(", ")
        );
        let text = text.replace(
            &format!("velocity = [{v}]"),
            &format!(
                "velocity = [{}]",
                v.split(", ")
                    .map(|x| format!("{:.6}", x.parse::<f64>().unwrap() * scale))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        );
        let r = report(&scratch(&format!("sns_{case}.toml"), &text));
        let x = item(&r, "sns.qdot");
        let b: Vec<f64> = bounds.iter().map(|s| s.parse().unwrap()).collect();
        for (xi, bi) in x.iter().zip(&b) {
            assert!(xi.abs() <= bi + 1e-9, "case {case}: {x:?} vs {b:?}");
        }
        let s = item(&r, "sns.scale")[0];
        let realized = item(&r, "sns.realized");
        let desired = item(&r, "tasks.b");
        for (a, d) in realized.iter().zip(&desired) {
            assert!(
                (a - s * d).abs() < 1e-8,
                "case {case}: {realized:?} vs {s} {desired:?}"
            );
        }
        assert!(item(&r, "sns.feasible")[0] == 1.0);
    }
}

/// 21.07.12-ex1, example 1: the official solution declares u0 = −J#h feasible, but
/// |u0,3| = 36.19 > 10π; SNS gives the feasible (37.6713, −8.0625, −31.4159).
/// See: ../shared/cases, 21.07.12-ex1 ("recomputed ✘ for example 1").
#[test]
fn jul2021_example_1_needs_sns() {
    let text = std::fs::read_to_string("problems/jul2021_ex1.toml")
        .unwrap()
        .replace(
            "qdot = [\"pi\", \"pi\", \"-pi/4\"]",
            "qdot = [\"pi\", \"pi\", 0]",
        );
    let text = &text[..text.find("[expect]").unwrap()];
    let r = report(&scratch("jul2021_ex1_example1.toml", text));
    let u0 = item(&r, "pseudoinverse.qddot");
    for (a, b) in u0.iter().zip([32.8987, -3.2899, -36.1885]) {
        assert!((a - b).abs() < 1e-4);
    }
    assert_eq!(item(&r, "pseudoinverse.feasible")[0], 0.0);
    let u = item(&r, "sns.qddot");
    for (a, b) in u.iter().zip([37.6713, -8.0625, -31.4159]) {
        assert!((a - b).abs() < 1e-4, "{u:?}");
    }
}

#[test]
fn the_comparison_table_prints_for_several_schemes() {
    solve()
        .arg("problems/apr2021_ex2.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains("Comparison of the schemes"))
        .stdout(predicate::str::contains("‖e1‖"))
        .stdout(predicate::str::contains("algorithmic singularity"));
    solve()
        .arg("problems/mar2017_ex3.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains("SNS iterations"))
        .stdout(predicate::str::contains("q̇3 = 1.0000"));
}

const BASE: &str = r#"solver = "redundancy"
[robot]
type = "planar"
gravity = [0, 0]
links = [{ joint = "R", length = 1 }, { joint = "R", length = 1 }, { joint = "R", length = 1 }]
[configuration]
q = [0.3, 0.8, -0.4]
"#;

fn fails_with(name: &str, text: &str, needles: &[&str]) {
    let mut a = solve().arg(scratch(name, text)).assert().code(2);
    for n in needles {
        a = a.stderr(predicate::str::contains(*n));
    }
}

#[test]
fn a_bound_already_violated_is_rejected() {
    fails_with(
        "violated.toml",
        &format!(
            "{BASE}qdot = [0.5, 0, 0]\n[task]\nkind = \"position\"\nacceleration = [0, 0]\n[objective]\nschemes = [\"sns\"]\n\
             [objective.bounds]\nqdot = [0.2, 1, 1]\nqddot = [5, 5, 5]\nsampling_time = 0.1\n"
        ),
        &["objective.bounds", "joint 1", "already violates", "hint"],
    );
}

#[test]
fn a_task_dimension_mismatch_names_the_key_and_line() {
    fails_with(
        "mismatch.toml",
        &format!(
            "{BASE}[task]\nkind = \"position\"\nvelocity = [1, 0, 0]\n[objective]\nlevel = \"velocity\"\nschemes = [\"pseudoinverse\"]\n"
        ),
        &["mismatch.toml:10:12", "task.velocity", "has 3 entries, but the task has 2"],
    );
}

#[test]
fn an_unknown_gradient_is_rejected() {
    fails_with(
        "gradient.toml",
        &format!(
            "{BASE}[task]\nkind = \"position\"\nvelocity = [1, 0]\n[objective]\nlevel = \"velocity\"\nschemes = [\"null_space\"]\n\
             [objective.gradient]\nfunction = \"dexterity\"\nsense = \"maximize\"\n"
        ),
        &["objective.gradient.function", "unknown objective function `dexterity`", "joint_range"],
    );
}

#[test]
fn a_singular_extended_jacobian_is_unsolvable() {
    // Link 2 and the tip of a 3R with q2 = 0 … the angle of link 1 and the tip position
    // at the stretched configuration: det J_E = 0.
    let text = r#"solver = "redundancy"
[robot]
type = "planar"
gravity = [0, 0]
links = [{ joint = "R", length = 1 }, { joint = "R", length = 1 }, { joint = "R", length = 1 }]
[configuration]
q = [0, 0, 0]
[[task]]
kind = "position"
velocity = [0, 1]
[[task]]
kind = "angle"
link = 1
velocity = 0
[objective]
level = "velocity"
schemes = ["extended_jacobian"]
"#;
    fails_with(
        "singular_ext.toml",
        text,
        &[
            "cannot solve",
            "extended Jacobian is singular",
            "det J_E",
            "hint",
        ],
    );
}

#[test]
fn unknown_schemes_levels_and_task_kinds_are_rejected() {
    fails_with(
        "scheme.toml",
        &format!("{BASE}[task]\nkind = \"position\"\nvelocity = [1, 0]\n[objective]\nlevel = \"velocity\"\nschemes = [\"magic\"]\n"),
        &["objective.schemes[0]", "unknown scheme `magic`", "task_priority"],
    );
    fails_with(
        "level.toml",
        &format!("{BASE}[task]\nkind = \"position\"\nvelocity = [1, 0]\n[objective]\nlevel = \"snap\"\nschemes = [\"sns\"]\n"),
        &["objective.level", "unknown level `snap`"],
    );
    fails_with(
        "kind.toml",
        &format!("{BASE}[task]\nkind = \"orientation\"\nvelocity = [1, 0]\n[objective]\nlevel = \"velocity\"\nschemes = [\"sns\"]\n"),
        &["task.kind", "unknown task kind `orientation`", "distance"],
    );
    fails_with(
        "wrong_level_key.toml",
        &format!("{BASE}[task]\nkind = \"position\"\nacceleration = [1, 0]\n[objective]\nlevel = \"velocity\"\nschemes = [\"pseudoinverse\"]\n"),
        &["task.acceleration", "not used at the velocity level"],
    );
    fails_with(
        "no_bounds.toml",
        &format!("{BASE}[task]\nkind = \"position\"\nvelocity = [1, 0]\n[objective]\nlevel = \"velocity\"\nschemes = [\"sns\"]\n"),
        &["needs bounds", "qdot"],
    );
}

/// A `weight` in a scheme's own table is the same W as `[objective] weight`, and
/// several weightings run side by side, each J_W# a right inverse that minimizes
/// q̇ᵀWq̇: J J_W# = I and J_W# = W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹ (checked by W J_W# ∈ range Jᵀ).
#[test]
fn per_scheme_weights_match_the_objective_weight() {
    let task = "[task]\nkind = \"position\"\nvelocity = [0.3, -0.7]\n";
    let shared = scratch(
        "weight_shared.toml",
        &format!(
            "{BASE}{task}[objective]\nlevel = \"velocity\"\nweight = [1, 4, 9]\nschemes = [\"weighted\"]\n"
        ),
    );
    let own = scratch(
        "weight_own.toml",
        &format!(
            "{BASE}{task}[objective]\nlevel = \"velocity\"\nweight = [1, 4, 9]\nschemes = [\n  \
             {{ scheme = \"weighted\", weight = [1, 4, 9], id = \"a\" }},\n  \
             {{ scheme = \"weighted\", weight = [[2, 0.5, 0], [0.5, 1, 0], [0, 0, 3]], id = \"b\" }},\n  \
             {{ scheme = \"weighted\", id = \"c\" }},\n]\n"
        ),
    );
    let r0 = report(&shared);
    let r = report(&own);
    let x0 = item(&r0, "weighted.qdot");
    for id in ["a", "c"] {
        for (a, b) in item(&r, &format!("{id}.qdot")).iter().zip(&x0) {
            assert!((a - b).abs() < 1e-12, "{id}");
        }
    }
    let j = item(&r, "tasks.J");
    let w = [[2.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 3.0]];
    let jw = item(&r, "b.J_W_pinv"); // 3×2, row-major
    for i in 0..2 {
        for k in 0..2 {
            let s: f64 = (0..3).map(|l| j[i * 3 + l] * jw[l * 2 + k]).sum();
            assert!((s - if i == k { 1.0 } else { 0.0 }).abs() < 1e-12);
        }
    }
    // W J_W# = Jᵀ (J W⁻¹ Jᵀ)⁻¹: each column of W J_W# is a combination of J's rows.
    for k in 0..2 {
        let c: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|l| w[i][l] * jw[l * 2 + k]).sum())
            .collect();
        // residual of c against span{J row 1, J row 2}: the triple product vanishes
        let (r1, r2) = (&j[0..3], &j[3..6]);
        let det = c[0] * (r1[1] * r2[2] - r1[2] * r2[1]) - c[1] * (r1[0] * r2[2] - r1[2] * r2[0])
            + c[2] * (r1[0] * r2[1] - r1[1] * r2[0]);
        assert!(det.abs() < 1e-12, "{det}");
    }
}

#[test]
fn a_weight_on_another_scheme_or_not_positive_definite_is_rejected() {
    let task = "[task]\nkind = \"position\"\nvelocity = [0.3, -0.7]\n";
    fails_with(
        "weight_misplaced.toml",
        &format!(
            "{BASE}{task}[objective]\nlevel = \"velocity\"\nschemes = [{{ scheme = \"pseudoinverse\", weight = 2 }}]\n"
        ),
        &["objective.schemes[0].weight", "belongs to scheme `weighted`"],
    );
    fails_with(
        "weight_indefinite.toml",
        &format!(
            "{BASE}{task}[objective]\nlevel = \"velocity\"\nschemes = [{{ scheme = \"weighted\", weight = [1, -1, 1] }}]\n"
        ),
        &["weight_indefinite.toml:13:", "objective.schemes[0].weight", "symmetric positive definite"],
    );
}
