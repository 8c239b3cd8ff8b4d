//! User-written functions in `solver = "redundancy"`: the objective `H = "..."` of
//! `[objective.gradient]` and the implicit task `kind = "implicit"`, `h = "..."`. Each is
//! checked against the built-in it can reproduce (same q̇ / q̈ to 1e−12), and each bad
//! input exits 2 naming the key.

use predicates::prelude::*;
use serde_json::Value;

mod common;
use common::solve;

const ROBOT: &str = r#"solver = "redundancy"
[robot]
type = "planar"
gravity = [0, 0]
links = [{ joint = "R", length = 1 }, { joint = "R", length = 1 }, { joint = "R", length = 1 }]
"#;

/// The tip of the unit 3R arm, written out.
const TIP: &str = "[cos(q1) + cos(q1+q2) + cos(q1+q2+q3); sin(q1) + sin(q1+q2) + sin(q1+q2+q3)]";

fn run(name: &str, text: &str) -> Value {
    let path = common::scratch_file("redundancy_user", name, text);
    let out = solve()
        .arg(&path)
        .args(["--format", "json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{name}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn numbers(r: &Value, path: &str) -> Vec<f64> {
    let flat = |v: &Value| -> Vec<f64> {
        match v {
            Value::Number(x) => vec![x.as_f64().unwrap()],
            Value::Array(a) => a
                .iter()
                .flat_map(|x| match x {
                    Value::Array(r) => r.iter().map(|y| y.as_f64().unwrap()).collect(),
                    y => vec![y.as_f64().unwrap()],
                })
                .collect(),
            other => panic!("{path} is {other}"),
        }
    };
    flat(&common::json_item(r, path)["value"])
}

fn same(a: &[f64], b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}");
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= tol, "{what}: {a:?} vs {b:?}");
    }
}

/// 22.04.13-ex4 with H = joint_range and with the same H written out: the same ∇H and
/// q̇ to 1e−12 (the user H goes through automatic differentiation, the built-in through
/// its closed-form gradient).
#[test]
fn a_user_h_equal_to_joint_range_gives_the_same_qdot() {
    let base = format!(
        "{ROBOT}[configuration]\nq = [\"2*pi/5\", \"pi/2\", \"-pi/4\"]\n[task]\nkind = \"position\"\nvelocity = [-3, 0]\n\
         [objective]\nlevel = \"velocity\"\nschemes = [\"null_space\", \"reduced_gradient\"]\n\
         [objective.gradient]\nsense = \"minimize\"\nstep = 1\n"
    );
    let bounds = "[objective.bounds]\nq_min = [\"-pi/2\", 0, \"-pi/4\"]\nq_max = [\"pi/2\", \"2*pi/3\", \"pi/4\"]\n";
    let builtin = run(
        "jr_builtin.toml",
        &format!("{base}function = \"joint_range\"\n{bounds}"),
    );
    let h = "((q1/pi)^2 + ((q2 - pi/3)/(2*pi/3))^2 + (q3/(pi/2))^2)/6";
    let user = run("jr_user.toml", &format!("{base}H = \"{h}\"\n"));
    for key in [
        "null_space_term.H",
        "null_space_term.grad_H",
        "null_space.qdot",
        "reduced_gradient.qdot",
    ] {
        same(&numbers(&builtin, key), &numbers(&user, key), 1e-12, key);
    }
}

/// An implicit task equal to the tip position, at the acceleration level (its drift
/// J̇q̇ comes from the Hessians of h) and as the task of the manipulability gradient
/// (which uses J̇(q, e_k) e_i): the same q̈ as the position task to 1e−12.
#[test]
fn an_implicit_task_equal_to_the_position_task_gives_the_same_qddot() {
    let base = format!(
        "{ROBOT}[configuration]\nq = [0.3, 0.8, -0.4]\nqdot = [0.5, -0.7, 1.1]\n\
         [objective]\nlevel = \"acceleration\"\nschemes = [\"pseudoinverse\", \"null_space\", \"task_priority\"]\n\
         [objective.gradient]\nfunction = \"manipulability\"\nsense = \"maximize\"\nstep = 2\n\
         [[task]]\nkind = \"position\"\ncomponents = [\"y\"]\nacceleration = 0.4\n"
    );
    let task = "[[task]]\nacceleration = [1, -0.5]\nvalue = [1.5, 1.2]\nkp = 3\nvelocity = [0.1, 0.2]\nkd = 2\n";
    let position = run("pos.toml", &format!("{base}{task}kind = \"position\"\n"));
    let implicit = run(
        "imp.toml",
        &format!("{base}{task}kind = \"implicit\"\nh = \"{TIP}\"\n"),
    );
    for key in [
        "pseudoinverse.qddot",
        "null_space.qddot",
        "task_priority.qddot",
        "null_space_term.grad_H",
    ] {
        same(
            &numbers(&position, key),
            &numbers(&implicit, key),
            1e-12,
            key,
        );
    }
}

fn fails_with(name: &str, text: &str, needles: &[&str]) {
    let path = common::scratch_file("redundancy_user", name, text);
    let mut a = solve().arg(path).assert().code(2);
    for n in needles {
        a = a.stderr(predicate::str::contains(*n));
    }
}

fn with_h(h: &str) -> String {
    format!(
        "{ROBOT}[configuration]\nq = [0.3, 0.8, -0.4]\n[task]\nkind = \"position\"\nvelocity = [1, 0]\n\
         [objective]\nlevel = \"velocity\"\nschemes = [\"null_space\"]\n[objective.gradient]\nH = \"{h}\"\nsense = \"max\"\n"
    )
}

fn with_task(h: &str, level: &str) -> String {
    format!(
        "{ROBOT}[configuration]\nq = [0.3, 0.8, -0.4]\n[task]\nkind = \"implicit\"\nh = \"{h}\"\n\
         [objective]\nlevel = \"{level}\"\nschemes = [\"pseudoinverse\"]\n"
    )
}

#[test]
fn a_user_h_that_does_not_parse_is_rejected() {
    fails_with(
        "h_parse.toml",
        &with_h("sin(q2)^2 +"),
        &[
            "objective.gradient.H",
            "h_parse.toml:15:17",
            "character 12",
            "hint",
        ],
    );
}

#[test]
fn a_user_h_with_an_unknown_name_is_rejected() {
    fails_with(
        "h_name.toml",
        &with_h("sin(q7)^2 + M"),
        &["objective.gradient.H", "q7", "q1…qn"],
    );
}

#[test]
fn a_user_h_that_is_not_scalar_is_rejected() {
    fails_with(
        "h_shape.toml",
        &with_h("[q1; q2]"),
        &["objective.gradient.H", "2×1", "1×1", "H is one number"],
    );
}

#[test]
fn function_and_h_together_are_rejected() {
    let text = with_h("q1^2").replace("sense = ", "function = \"joint_range\"\nsense = ");
    fails_with(
        "h_both.toml",
        &text,
        &["objective.gradient.function", "`function` and `H` both"],
    );
}

#[test]
fn an_implicit_task_that_is_not_a_column_is_rejected() {
    fails_with(
        "task_shape.toml",
        &with_task("[q1, q2]", "velocity"),
        &["task.h", "1×2", "h is a column"],
    );
}

#[test]
fn an_implicit_task_with_a_value_of_another_size_is_rejected() {
    let text = with_task("[q1 + q2; q3]", "velocity").replace(
        "[objective]",
        "velocity = [0, 0]\nvalue = [1, 2, 3]\n[objective]",
    );
    fails_with(
        "task_value.toml",
        &text,
        &["task.value", "the task has 2 coordinates"],
    );
}

#[test]
fn an_implicit_task_without_h_or_at_the_jerk_level_is_rejected() {
    let text = with_task("q1", "velocity").replace("h = \"q1\"\n", "");
    fails_with("task_noh.toml", &text, &["task.h", "needs its function"]);
    fails_with(
        "task_jerk.toml",
        &with_task("q1 + q2", "jerk")
            .replace("q = [", "qdot = [0, 0, 0]\nqddot = [0, 0, 0]\nq = ["),
        &["task.kind", "velocity and acceleration levels"],
    );
    let text = with_task("q1", "velocity").replace("kind = \"implicit\"", "kind = \"position\"");
    fails_with(
        "task_foreign.toml",
        &text,
        &[
            "task.h",
            "not used by a `position` task",
            "kind = \"implicit\"",
        ],
    );
}
