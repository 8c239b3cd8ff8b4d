//! Regression tests for the `redundancy` defects of issues 10 and 11: silent NaN and
//! overflow, keys printed and ignored, the task-scaling factor, hints that must be true,
//! panics on hostile shapes, the undefined distance task and the units of prismatic
//! joints. Each test failed before its fix. Problem files: `tests/fixtures/redundancy/`.

use predicates::prelude::*;
use serde_json::Value;
use std::process::Output;

mod common;
use common::{json_item, json_report, scratch_file, solve};

fn fixture(name: &str) -> String {
    format!("tests/fixtures/redundancy/{name}")
}

fn scratch(name: &str, text: &str) -> String {
    scratch_file("defects_redundancy", name, text)
        .to_string_lossy()
        .into_owned()
}

fn run(file: &str, args: &[&str]) -> Output {
    solve()
        .arg(file)
        .args(args)
        .output()
        .expect("the binary runs")
}

/// The numbers of a report item, flattened row-major.
fn nums(r: &Value, path: &str) -> Vec<f64> {
    fn flat(v: &Value, out: &mut Vec<f64>) {
        match v {
            Value::Array(a) => a.iter().for_each(|x| flat(x, out)),
            x => out.push(x.as_f64().unwrap_or_else(|| panic!("{x} is not a number"))),
        }
    }
    let mut out = Vec::new();
    flat(&json_item(r, path)["value"], &mut out);
    out
}

fn unit(r: &Value, path: &str) -> String {
    json_item(r, path)["unit"]
        .as_str()
        .unwrap_or("")
        .to_string()
}

/// A row-major matrix times a vector.
fn mat_vec(a: &[f64], x: &[f64]) -> Vec<f64> {
    a.chunks(x.len())
        .map(|row| row.iter().zip(x).map(|(p, q)| p * q).sum())
        .collect()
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

/// Exit 2, every needle in stderr, nothing non-finite anywhere.
fn fails(file: &str, needles: &[&str]) {
    let out = run(file, &[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{file}: {err}");
    for n in needles {
        assert!(err.contains(n), "{file}: `{n}` not in:\n{err}");
    }
    assert!(!err.contains("panicked"), "{file}: {err}");
    assert_no_non_finite(file, &String::from_utf8_lossy(&out.stdout));
}

/// No `NaN`, `inf` or `∞` token in a text output.
fn assert_no_non_finite(what: &str, text: &str) {
    for tok in text.split(|c: char| !c.is_alphanumeric() && c != '∞') {
        assert!(
            !matches!(tok, "NaN" | "nan" | "inf" | "Infinity") && !tok.contains('∞'),
            "{what}: non-finite number `{tok}` in\n{text}"
        );
    }
}

/// No `null` where a JSON report has a number (item values, table cells).
fn assert_no_null_number(what: &str, doc: &Value) {
    fn has_null(v: &Value) -> bool {
        match v {
            Value::Null => true,
            Value::Array(a) => a.iter().any(has_null),
            Value::Object(o) => o.values().any(has_null),
            _ => false,
        }
    }
    for s in doc["sections"].as_array().into_iter().flatten() {
        for i in s["items"].as_array().into_iter().flatten() {
            assert!(!has_null(&i["value"]), "{what}: {} is null", i["path"]);
        }
        for t in s["tables"].as_array().into_iter().flatten() {
            assert!(
                !has_null(&t["rows"]),
                "{what}: a cell of {} is null",
                t["id"]
            );
        }
    }
}

// ---------------------------------------------------------------------------------
// Issue 10, item 2: silent NaN.

/// M(q) is singular (joint 3 carries a point mass on its own axis): the `schemes` form
/// printed NaN and exited 0 while the `minimize` form stopped. Both stop now, with the
/// eigenvalue that shows it and the joint that moves no mass.
#[test]
fn a_singular_inertia_matrix_stops_both_forms_with_its_eigenvalue() {
    for f in [
        "inertia_singular_schemes.toml",
        "inertia_singular_minimize.toml",
    ] {
        fails(
            &fixture(f),
            &[
                "cannot solve",
                "M(q) is singular",
                "λ_min(M) = ",
                "joint 3",
                "hint",
            ],
        );
    }
}

/// Numbers that overflow (a prismatic joint at −1e308, a desired velocity of 1e308) end
/// in exit 2 naming the result, never NaN, infinity or JSON null.
#[test]
fn overflowing_results_are_exit_2_not_non_finite_output() {
    for f in ["overflow_prismatic.toml", "huge_velocity.toml"] {
        let file = fixture(f);
        fails(&file, &["cannot solve", "not a finite number", "hint"]);
        let out = run(&file, &["--format", "json"]);
        assert_eq!(out.status.code(), Some(2));
        assert_no_non_finite(&file, &String::from_utf8_lossy(&out.stdout));
    }
}

// ---------------------------------------------------------------------------------
// Issue 10, item 3: keys printed and ignored.

/// With `null_space = x₀` every weighted scheme gives x = J_W# b + (I − J_W# J) x₀: the
/// task is realized, the null-space part is W-orthogonal to J_W# b, and it is not zero.
#[test]
fn a_null_space_vector_is_projected_by_the_weighted_projector() {
    let r = json_report(&fixture("null_space_weighted.toml"));
    let (j, b) = (nums(&r, "tasks.J"), nums(&r, "tasks.b"));
    let x0 = nums(&r, "null_space_term.x0");
    for id in ["weighted", "inertia_weighted", "absolute_weighted"] {
        let jw = nums(&r, &format!("{id}.J_W_pinv"));
        let w = nums(&r, &format!("{id}.W"));
        let x = nums(&r, &format!("{id}.qdot"));
        let xt = mat_vec(&jw, &b);
        // P x₀ = x₀ − J_W# (J x₀)
        let jx0 = mat_vec(&j, &x0);
        let xn: Vec<f64> = x0
            .iter()
            .zip(mat_vec(&jw, &jx0))
            .map(|(a, c)| a - c)
            .collect();
        let want: Vec<f64> = xt.iter().zip(&xn).map(|(a, c)| a + c).collect();
        close(&x, &want, 1e-12, id);
        close(&nums(&r, &format!("{id}.x_null")), &xn, 1e-12, id);
        assert!(
            xn.iter().map(|v| v * v).sum::<f64>().sqrt() > 0.05,
            "{id}: {xn:?}"
        );
        close(&mat_vec(&j, &x), &b, 1e-12, id);
        let wxt = mat_vec(&w, &xt);
        let inner: f64 = xn.iter().zip(&wxt).map(|(p, q)| p * q).sum();
        assert!(inner.abs() < 1e-12, "{id}: (P x₀)ᵀ W J_W# b = {inner}");
    }
}

/// `[objective.gradient]` and null-space damping with `inertia_weighted` alone: x₀ =
/// step ∇H − K_v q̇ goes through I − J_M# J (it was printed under "Null-space term" and
/// the result was the same without it).
#[test]
fn an_objective_gradient_with_a_weighted_scheme_alone_is_used() {
    let r = json_report(&fixture("gradient_weighted.toml"));
    let (j, b) = (nums(&r, "tasks.J"), nums(&r, "tasks.b"));
    let grad = nums(&r, "null_space_term.grad_H");
    let step = nums(&r, "null_space_term.step")[0];
    assert_eq!(step, -0.5);
    let qd = [0.2, -0.1, 0.3];
    let x0: Vec<f64> = grad
        .iter()
        .zip(qd)
        .map(|(g, v)| step * g - 2.0 * v)
        .collect();
    close(&nums(&r, "null_space_term.x0"), &x0, 1e-12, "x0");
    let jw = nums(&r, "inertia_weighted.J_W_pinv");
    let jx0 = mat_vec(&j, &x0);
    let want: Vec<f64> = mat_vec(&jw, &b)
        .iter()
        .zip(x0.iter().zip(mat_vec(&jw, &jx0)))
        .map(|(t, (a, c))| t + a - c)
        .collect();
    let x = nums(&r, "inertia_weighted.qddot");
    close(&x, &want, 1e-12, "q̈");
    let plain = mat_vec(&jw, &b);
    let gap: f64 = x.iter().zip(&plain).map(|(a, c)| (a - c).abs()).sum();
    assert!(
        gap > 0.1,
        "the null-space term changes q̈: {x:?} vs {plain:?}"
    );
}

const ARM: &str = r#"solver = "redundancy"
[robot]
type = "planar"
gravity = [0, 0]
links = [{ joint = "R", length = 1 }, { joint = "R", length = 1 }, { joint = "R", length = 1 }]
"#;

/// Every key the redundancy solver reads has an effect, or the file is refused: exit 2
/// naming the key.
#[test]
fn keys_that_would_have_no_effect_are_refused() {
    let vel = "[configuration]\nq = [0.3, 0.8, -0.4]\n[task]\nkind = \"position\"\nvelocity = [1, 0]\n[objective]\nlevel = \"velocity\"\n";
    let acc = "[configuration]\nq = [0.3, 0.8, -0.4]\nqdot = [0.1, 0, 0]\n[task]\nkind = \"position\"\nacceleration = [1, 0]\n[objective]\n";
    let jerk = "[configuration]\nq = [0.3, 0.8, -0.4]\nqdot = [0.1, 0, 0]\nqddot = [0, 0, 0]\n[task]\nkind = \"position\"\njerk = [1, 0]\n[objective]\nlevel = \"jerk\"\n";
    let cases: &[(&str, String, &str)] = &[
        ("damping", format!("{vel}damping = 0.1\nschemes = [\"pseudoinverse\"]\n"), "objective.damping"),
        ("weight", format!("{vel}weight = [1, 2, 3]\nschemes = [\"pseudoinverse\"]\n"), "objective.weight"),
        (
            "weight_shadowed",
            format!("{vel}weight = [1, 2, 3]\nschemes = [{{ scheme = \"weighted\", weight = 2 }}]\n"),
            "objective.weight",
        ),
        ("null_space", format!("{vel}null_space = [1, 0, 0]\nschemes = [\"pseudoinverse\", \"damped\"]\ndamping = 0.1\n"), "objective.null_space"),
        (
            "gradient",
            format!("{vel}schemes = [\"task_priority\"]\n[objective.gradient]\nfunction = \"manipulability\"\nsense = \"maximize\"\n"),
            "objective.gradient",
        ),
        ("null_space_damping", format!("{acc}null_space_damping = 1\nschemes = [\"pseudoinverse\"]\n"), "objective.null_space_damping"),
        (
            "qdot_at_velocity_level",
            "[configuration]\nq = [0.3, 0.8, -0.4]\nqdot = [1, 0, 0]\n[task]\nkind = \"position\"\nvelocity = [1, 0]\n[objective]\nlevel = \"velocity\"\nschemes = [\"pseudoinverse\"]\n".into(),
            "configuration.qdot",
        ),
        ("qddot_bound_at_velocity", format!("{vel}schemes = [\"sns\"]\n[objective.bounds]\nqdot = [1, 1, 1]\nqddot = [5, 5, 5]\n"), "objective.bounds.qddot"),
        (
            "sampling_time_without_ranges",
            format!("{vel}schemes = [\"sns\"]\n[objective.bounds]\nqdot = [1, 1, 1]\nsampling_time = 0.1\n"),
            "objective.bounds.sampling_time",
        ),
        ("ranges_without_sampling_time", format!("{vel}schemes = [\"sns\"]\n[objective.bounds]\nqdot = [1, 1, 1]\nq_min = [-3, -3, -3]\nq_max = [3, 3, 3]\n"), "objective.bounds.q_min"),
        ("velocity_bound_without_sampling_time", format!("{acc}schemes = [\"sns\"]\n[objective.bounds]\nqdot = [1, 1, 1]\nqddot = [5, 5, 5]\n"), "objective.bounds.qdot"),
        ("bounds_at_jerk_level", format!("{jerk}schemes = [\"pseudoinverse\"]\n[objective.bounds]\nqdot = [1, 1, 1]\n"), "objective.bounds.qdot"),
        (
            "weight_in_minimize_form",
            "[configuration]\nq = [0.3, 0.8, -0.4]\n[task]\nkind = \"position\"\nacceleration = [1, 0]\n[objective]\nweight = 2\nminimize = [\"joint_acceleration\"]\n".into(),
            "objective.weight",
        ),
    ];
    for (name, body, key) in cases {
        let text = format!("{ARM}{body}");
        let text = text.replace(
            "links = [{ joint = \"R\", length = 1 }, { joint = \"R\", length = 1 }, { joint = \"R\", length = 1 }]",
            "links = [{ joint = \"R\", length = 1, mass = 1, com = 0.5, inertia = 0.1 }, { joint = \"R\", length = 1, mass = 1, com = 0.5, inertia = 0.1 }, { joint = \"R\", length = 1, mass = 1, com = 0.5, inertia = 0.1 }]",
        );
        fails(&scratch(&format!("unused_{name}.toml"), &text), &[key]);
    }
}

/// The lower-level desired values of a task (ṙ_d at the acceleration level, ṙ_d and r̈_d
/// at the jerk level) had no effect without `kd`/`ka`: they are now reported as the
/// tracking errors ė = ṙ_d − J q̇ and ë = r̈_d − (J q̈ + J̇ q̇).
#[test]
fn lower_level_desired_values_are_reported_as_tracking_errors() {
    // 17.06.06-ex1: the state matches the path, both errors vanish.
    let r = json_report("problems/jun2017_ex1.toml");
    close(&nums(&r, "tasks.edot"), &[0.0, 0.0], 1e-12, "ė");
    close(&nums(&r, "tasks.eddot"), &[0.0, 0.0], 1e-12, "ë");
    let text = format!(
        "{ARM}[configuration]\nq = [0.3, 0.8, -0.4]\nqdot = [0.5, -0.2, 0.1]\n[task]\nkind = \"position\"\n\
         velocity = [1, 0]\nacceleration = [0, 0]\n[objective]\nschemes = [\"pseudoinverse\"]\n"
    );
    let r = json_report(&scratch("edot.toml", &text));
    let j = nums(&r, "tasks.J");
    let rd = mat_vec(&j, &[0.5, -0.2, 0.1]);
    close(&nums(&r, "tasks.edot"), &[1.0 - rd[0], -rd[1]], 1e-12, "ė");
}

// ---------------------------------------------------------------------------------
// Issue 10, item 10: task scaling.

/// Task scaling of the plain pseudoinverse needs no null-space term; it reports the
/// multiplier k and the course's divisor s = 1/k. 22.04.13-ex4 without the gradient:
/// J#b = (2.1076, −1.9261, 0.8730), |q̇i| ≤ 2, so k = 2/2.1076.
#[test]
fn task_scaling_needs_no_null_space_term_and_reports_k_and_s() {
    let r = json_report(&fixture("task_scaling_plain.toml"));
    let xr = nums(&r, "pseudoinverse.qdot");
    let k = nums(&r, "task_scaling.scale")[0];
    let s = nums(&r, "task_scaling.divisor")[0];
    assert!((k - 2.0 / xr[0]).abs() < 1e-12, "k = {k}, J#b = {xr:?}");
    assert!((k - 0.94895).abs() < 1e-5, "k = {k}");
    assert!((s * k - 1.0).abs() < 1e-12, "s = {s}");
    let x = nums(&r, "task_scaling.qdot");
    close(
        &x,
        &xr.iter().map(|v| k * v).collect::<Vec<_>>(),
        1e-12,
        "q̇",
    );
    assert!((x[0] - 2.0).abs() < 1e-12);
    assert_eq!(json_item(&r, "task_scaling.feasible")["value"], true);
}

// ---------------------------------------------------------------------------------
// Issue 10, item 11: hints that are true, `sense` optional for potential_energy.

/// The hint of an unknown objective function offers `null_space`; the reduced gradient
/// takes that vector as x₀ = α∇H: q̇_b = x₀_b − (J_a⁻¹J_b)ᵀ x₀_a, q̇_a = J_a⁻¹(b − J_b q̇_b).
#[test]
fn the_unknown_function_hint_leads_to_a_working_file() {
    let text = format!(
        "{ARM}[configuration]\nq = [0.3, 0.8, -0.4]\n[task]\nkind = \"position\"\nvelocity = [1, 0]\n\
         [objective]\nlevel = \"velocity\"\nschemes = [\"reduced_gradient\"]\n\
         [objective.gradient]\nfunction = \"dexterity\"\nsense = \"maximize\"\n"
    );
    fails(
        &scratch("unknown_function.toml", &text),
        &["unknown objective function `dexterity`", "null_space"],
    );
    let r = json_report(&fixture("reduced_gradient_vector.toml"));
    let (j, b) = (nums(&r, "tasks.J"), nums(&r, "tasks.b"));
    let x0 = [0.4, -0.3, 0.6];
    // J_a = columns 1, 2; J_b = column 3; F = J_a⁻¹ J_b.
    let (a11, a12, a21, a22) = (j[0], j[1], j[3], j[4]);
    let det = a11 * a22 - a12 * a21;
    let f = [
        (a22 * j[2] - a12 * j[5]) / det,
        (-a21 * j[2] + a11 * j[5]) / det,
    ];
    let qb = x0[2] - (f[0] * x0[0] + f[1] * x0[1]);
    let x = nums(&r, "reduced_gradient.qdot");
    assert!((x[2] - qb).abs() < 1e-12, "{x:?} vs q̇_b = {qb}");
    close(&mat_vec(&j, &x), &b, 1e-12, "J q̇ = b");
}

/// `sense` is optional for the potential energy, which is minimized: x₀ = −α g(q).
#[test]
fn potential_energy_needs_no_sense() {
    let r = json_report(&fixture("potential_energy_no_sense.toml"));
    assert_eq!(nums(&r, "null_space_term.step"), vec![-0.5]);
    let g = nums(&r, "null_space_term.grad_H");
    close(
        &nums(&r, "null_space_term.x0"),
        &g.iter().map(|v| -0.5 * v).collect::<Vec<_>>(),
        1e-15,
        "x₀",
    );
    assert!(g.iter().any(|v| v.abs() > 1.0), "g(q) under gravity: {g:?}");
}

// ---------------------------------------------------------------------------------
// Issue 10, item 13: panics on hostile shapes.

#[test]
fn hostile_shapes_are_refused_not_panics() {
    fails(&fixture("empty_task_list.toml"), &["`task`", "no task"]);
    fails(
        &fixture("zero_row_task.toml"),
        &["task.components", "no coordinate"],
    );
    fails(&fixture("no_joints.toml"), &["task.jacobian", "no column"]);
}

/// A deterministic generator (xorshift), so the mutations are reproducible.
struct Rng(u64);
impl Rng {
    fn below(&mut self, n: usize) -> usize {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 % n as u64) as usize
    }
}

/// Mutates one line of a problem file: a number replaced by a hostile value, the line
/// deleted, or two lines swapped.
fn mutate(text: &str, rng: &mut Rng) -> String {
    const HOSTILE: &[&str] = &[
        "0", "-1", "1e308", "-1e308", "1e-300", "[]", "[0]", "\"1/0\"", "1e12", "-0.0",
    ];
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let i = rng.below(lines.len());
    match rng.below(6) {
        0 => {
            lines.remove(i);
        }
        1 => {
            let k = rng.below(lines.len());
            lines.swap(i, k);
        }
        _ => {
            let digits: Vec<usize> = lines[i]
                .char_indices()
                .filter(|(p, c)| {
                    c.is_ascii_digit()
                        && !lines[i][..*p].ends_with(|d: char| d.is_alphanumeric() || d == '.')
                })
                .map(|(p, _)| p)
                .collect();
            if !digits.is_empty() {
                let start = digits[rng.below(digits.len())];
                let rest = &lines[i][start..];
                let end = start
                    + rest
                        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
                        .unwrap_or(rest.len());
                let v = HOSTILE[rng.below(HOSTILE.len())];
                lines[i] = format!("{}{v}{}", &lines[i][..start], &lines[i][end..]);
            }
        }
    }
    lines.join("\n")
}

/// Mutated shipped redundancy files: every run ends in exit 0, 1 or 2 without a panic,
/// with no non-finite number in the text or JSON output and no JSON null for a number.
#[test]
fn mutated_shipped_files_never_panic_or_print_non_finite_numbers() {
    let mut files: Vec<_> = std::fs::read_dir("problems")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| std::fs::read_to_string(p).is_ok_and(|t| t.contains("solver = \"redundancy\"")))
        .collect();
    files.sort();
    assert!(files.len() >= 20);
    let mut rng = Rng(0x5eed_0fba_5e11);
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for k in 0..12 {
            let m = mutate(&text, &mut rng);
            let name = f.file_stem().unwrap().to_string_lossy();
            let path = scratch(&format!("mut_{name}_{k}.toml"), &m);
            for args in [&["--format", "json"][..], &[][..]] {
                let out = run(&path, args);
                let code = out.status.code();
                let err = String::from_utf8_lossy(&out.stderr);
                assert!(
                    matches!(code, Some(0..=2)) && !err.contains("panicked"),
                    "{path} ({code:?}): {err}\n{m}"
                );
                let stdout = String::from_utf8_lossy(&out.stdout);
                if code == Some(0) {
                    assert_no_non_finite(&path, &stdout);
                    if !args.is_empty() {
                        assert_no_null_number(&path, &serde_json::from_str(&stdout).unwrap());
                    }
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------
// Issue 11, item 7: the distance task at its centre.

#[test]
fn a_distance_task_at_its_centre_is_undefined() {
    fails(
        &fixture("distance_centre.toml"),
        &["cannot solve", "ρ = 0", "centre", "hint"],
    );
}

// ---------------------------------------------------------------------------------
// Issue 11, item 13: units per joint type.

const PPR: &str = r#"solver = "redundancy"
[robot]
type = "planar"
gravity = [0, 0]
links = [
  { joint = "P", mass = 2 },
  { joint = "P", angle = "pi/2", mass = 2 },
  { joint = "R", length = 0.5, angle = "-pi/2", mass = 1, com = 0.25, inertia = 0.02 },
]
[configuration]
q = [0, 0, 0.5]
qdot = [0.1, 0.2, 0.3]
"#;

#[test]
fn prismatic_joint_commands_are_in_metres() {
    let r = json_report("problems/apr2023_ex3.toml");
    assert_eq!(unit(&r, "inertia_weighted.qdot"), "m/s");
    let r = json_report("problems/apr2018_ex4.toml");
    assert_eq!(unit(&r, "pseudoinverse.qdot"), "m/s, m/s, rad/s");
    let acc = format!(
        "{PPR}[task]\nkind = \"position\"\nacceleration = [1, 0]\n[objective]\nnull_space = [1, 0, 0]\nschemes = [\"null_space\"]\n"
    );
    let r = json_report(&scratch("ppr_acc.toml", &acc));
    assert_eq!(unit(&r, "null_space.qddot"), "m/s², m/s², rad/s²");
    assert_eq!(unit(&r, "null_space_term.x0"), "m/s², m/s², rad/s²");
    let jerk = format!(
        "{PPR}qddot = [0, 0, 0]\n[task]\nkind = \"position\"\njerk = [1, 0]\n[objective]\nlevel = \"jerk\"\nschemes = [\"pseudoinverse\"]\n"
    );
    let r = json_report(&scratch("ppr_jerk.toml", &jerk));
    assert_eq!(unit(&r, "pseudoinverse.qdddot"), "m/s³, m/s³, rad/s³");
    let min = format!(
        "{PPR}[task]\nkind = \"position\"\nacceleration = [1, 0]\n[objective]\nminimize = [\"torque\"]\n"
    );
    let r = json_report(&scratch("ppr_min.toml", &min));
    assert_eq!(unit(&r, "torque.qddot"), "m/s², m/s², rad/s²");
    assert_eq!(unit(&r, "torque.tau"), "N, N, N·m");
    solve()
        .arg("problems/apr2023_ex3.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains("[m/s]"))
        .stdout(predicate::str::contains("rad/s").not());
}
