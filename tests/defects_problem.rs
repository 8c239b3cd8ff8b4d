//! Regression tests of the problem layer and the parametric-factor driver, one per defect
//! item: validation at probe values the user never wrote (issue 10 item 4), a scalar for
//! a one-entry list (issue 10 item 11), non-finite values (issue 10 item 2), input limits
//! (issue 11 item 11) and the messages of malformed files (issue 11 item 13).

use assert_cmd::Command;
use predicates::prelude::*;
use std::path::PathBuf;
use std::time::Duration;

mod common;

/// The binary, with a time limit (a hang fails the test).
fn solve() -> Command {
    let mut c = common::solve();
    c.timeout(Duration::from_secs(60));
    c
}

fn fixture(name: &str) -> String {
    format!("tests/fixtures/problem/{name}")
}

fn scratch(name: &str, text: impl AsRef<[u8]>) -> PathBuf {
    let p = common::scratch_dir("defects_problem").join(name);
    std::fs::write(&p, text).expect("the scratch file can be written");
    p
}

/// Runs the binary on `path`, expecting exit 2; returns stderr.
fn refused(path: &PathBuf) -> String {
    let out = solve().arg(path).output().expect("the binary runs");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{}: {err}", path.display());
    err
}

fn number(v: &serde_json::Value) -> f64 {
    v.as_f64()
        .or_else(|| {
            v.as_array()
                .and_then(|a| a.first())
                .and_then(|x| x.as_f64())
        })
        .or_else(|| v[0][0].as_f64())
        .unwrap_or_else(|| panic!("not a number: {v}"))
}

/// A JSON report's notes, joined.
fn notes(doc: &serde_json::Value) -> String {
    doc["notes"]
        .as_array()
        .map(|n| {
            n.iter()
                .filter_map(|x| x.as_str())
                .collect::<Vec<_>>()
                .join("\n")
        })
        .unwrap_or_default()
}

// --- Issue 10 item 4: errors about numbers the user never wrote ----------------------

/// `inertia = "I - 10"` with I free: at the probe value I = 1 it is −9, a number the file
/// never wrote. The driver finds a point where the checks pass (I = 100) and the numbers
/// there are those of the problem with I = 100 written in the file.
#[test]
fn a_free_inertia_is_not_refused_at_a_probe_number() {
    let doc = common::json_report(&fixture("inertia_below_probe.toml"));
    let text = serde_json::to_string(&doc).unwrap();
    assert!(!text.contains("got -9"), "{text}");
    assert!(
        notes(&doc).contains("probe point I = 100"),
        "{}",
        notes(&doc)
    );
    // Bang-bang rest to rest over Δq = 1 under |τ| ≤ 10: T = √(4 Δq M / τ_max) with
    // M = I − 10 + m d² = 90 + 0.25 at I = 100 (tolerance 1e-9, relative).
    let t = number(&common::json_item(&doc, "minimum_time.T_min")["value"]);
    let expected = (4.0 * 90.25 / 10.0f64).sqrt();
    assert!(
        (t - expected).abs() <= 1e-9 * expected,
        "T_min = {t}, expected {expected}"
    );
}

/// The symbolic model carries I − 10 exactly: its sign is not decided by the declarations,
/// so it is not checked at I = 1.
#[test]
fn the_symbolic_model_does_not_check_a_free_inertia_at_one() {
    let out = solve()
        .arg(fixture("dm_inertia_below_probe.toml"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("[1,1] = -10 + I + m/4"), "{stdout}");
}

/// A PP Cartesian arm with free masses and a free force bound U: at U = m1 = m2 = 1 the
/// bound cannot hold the weight. The run succeeds at U = 100, m1 = m2 = 1 and says so.
#[test]
fn a_free_bound_that_cannot_hold_gravity_at_one_is_probed_elsewhere() {
    let doc = common::json_report(&fixture("pp_free_bound.toml"));
    let n = notes(&doc);
    assert!(
        n.contains("computed at the probe point U = 100, m1 = m2 = 1"),
        "{n}"
    );
    // Along the line s̈ ∈ [−59.81, 40.19] (joint 1 carries (m1 + m2) g = 19.62 N of weight
    // with U = 100): T = √(2 (a + d) / (a d)), tolerance 1e-9 relative.
    let (a, d): (f64, f64) = ((100.0 - 19.62) / 2.0, (100.0 + 19.62) / 2.0);
    let expected: f64 = (2.0 * (a + d) / (a * d)).sqrt();
    let t = number(&common::json_item(&doc, "line.T")["value"]);
    assert!(
        (t - expected).abs() <= 1e-9 * expected,
        "T = {t}, expected {expected}"
    );
}

/// At a base point other than every symbol = 1, a monomial result is printed as the
/// coefficient of its factor (M = m/3: coefficient 1/3 although the run was at m = 0.1),
/// and a result that is not a monomial holds the numbers at that point: the same as the
/// file with m = 0.1 and u = 1 written as values (tolerance 1e-12 relative).
#[test]
fn factors_at_another_base_point_are_coefficients() {
    let file = fixture("gravity_bound_free.toml");
    let doc = common::json_report(&file);
    assert!(
        notes(&doc).contains("probe point m = 0.1, u = 1"),
        "{}",
        notes(&doc)
    );
    let m = common::json_item(&doc, "dynamics.M_start");
    assert_eq!(m["factor"]["text"], "m");
    let coefficient = number(&m["value"]);
    assert!((coefficient - 1.0 / 3.0).abs() <= 1e-12, "{coefficient}");
    let text = std::fs::read_to_string(&file).unwrap();
    let valued = text
        .replace("m = \"link mass [kg]\"", "m = { value = 0.1 }")
        .replace("u = \"torque bound [N·m]\"", "u = { value = 1 }");
    let p = scratch("gravity_bound_valued.toml", valued);
    let at = common::json_report(p.to_str().unwrap());
    let (t, t0) = (
        number(&common::json_item(&doc, "minimum_time.T_min")["value"]),
        number(&common::json_item(&at, "minimum_time.T_min")["value"]),
    );
    assert!((t - t0).abs() <= 1e-12 * t0, "{t} vs {t0}");
}

/// A sign the declarations decide is checked symbolically, without a probe number.
#[test]
fn a_negative_inertia_for_every_admissible_value_is_refused_symbolically() {
    let text = std::fs::read_to_string(fixture("inertia_below_probe.toml"))
        .unwrap()
        .replace(
            "I = \"inertia [kg m^2]\"",
            "I = { description = \"inertia\", positive = true }",
        )
        .replace("\"I - 10\"", "\"-I\"");
    let err = refused(&scratch("negative_inertia.toml", text));
    assert!(err.contains("robot.links[0].inertia"), "{err}");
    assert!(err.contains("for every value of I"), "{err}");
    assert!(!err.contains("probe"), "{err}");
}

/// When no probe point passes, the error says that it arose at probe values, shows
/// them, and asks for values.
#[test]
fn an_error_at_every_probe_point_says_it_arose_at_probe_values() {
    let text = std::fs::read_to_string(fixture("inertia_below_probe.toml"))
        .unwrap()
        .replace("\"I - 10\"", "\"-I\"");
    let err = refused(&scratch("probe_error.toml", text));
    assert!(err.contains("at the probe values I = 1"), "{err}");
    assert!(err.contains("the file gives I no value"), "{err}");
    assert!(err.contains("give I a value in [symbols]"), "{err}");
}

// --- Issue 10 item 11: a scalar for a one-entry list ---------------------------------

/// problems/apr2020_ex9.toml with `start = 0`, `goal = "pi"` and the expected one-joint
/// peak torque written as scalars: the same results, and `--check` passes.
#[test]
fn scalars_stand_for_one_entry_lists() {
    solve()
        .args(["--check", &fixture("one_joint_scalars.toml")])
        .assert()
        .code(0)
        .stdout(predicate::str::contains("0 failed"));
    let a = common::json_report(&fixture("one_joint_scalars.toml"));
    let b = common::json_report("problems/apr2020_ex9.toml");
    assert_eq!(a["sections"], b["sections"]);
}

/// A list of names takes a single name too: `known = "g0"` as `known = ["g0"]`.
#[test]
fn a_name_stands_for_a_list_of_one() {
    let file = "problems/apr2022_ex6.toml";
    let text = std::fs::read_to_string(file).unwrap();
    let scalar = text.replacen("known = [\"g0\"]", "known = \"g0\"", 1);
    assert_ne!(scalar, text);
    let p = scratch("known_scalar.toml", scalar);
    let a = common::json_report(p.to_str().unwrap());
    let b = common::json_report(file);
    assert_eq!(a["sections"], b["sections"]);
}

// --- Issue 10 item 2: no NaN or infinity from the value layer ------------------------

/// Every intermediate of an expression must be finite: `1/(1/0)` was accepted as 0.
#[test]
fn non_finite_intermediates_are_refused_with_the_key() {
    let base = std::fs::read_to_string("problems/apr2020_ex9.toml").unwrap();
    for (i, (value, needle)) in [
        ("\"1/(1/0)\"", "division by zero"),
        ("\"sqrt(-1)\"", "square root of a negative number"),
        ("\"1e308*10\"", "overflow"),
        ("\"0*exp(1000)\"", "overflow"),
        ("nan", "not a finite number"),
        ("inf", "not a finite number"),
    ]
    .iter()
    .enumerate()
    {
        let text = base.replacen("mass = 3,", &format!("mass = {value},"), 1);
        assert_ne!(text, base);
        let name = format!("nonfinite{i}.toml");
        let err = refused(&scratch(&name, text));
        // TOML's nan and inf are refused as they are read: the message has the position.
        let place = if value.starts_with('"') {
            "robot.links[0].mass".to_string()
        } else {
            format!("{name}:14:")
        };
        assert!(err.contains(&place), "{value}: {err}");
        assert!(err.contains(needle), "{value}: {err}");
    }
}

// --- Issue 11 item 11: documented input limits ---------------------------------------

const EX1: &str = include_str!("../problems/feb2023_ex1.toml");

/// A 4 MB array took 492 MB of memory: beyond 512 KiB the file is refused unread.
#[test]
fn a_file_beyond_the_size_limit_is_refused() {
    let big = format!("{EX1}\n# {}\n", "x".repeat(1 << 19));
    let err = refused(&scratch("big.toml", big));
    assert!(err.contains("more than the limit of 524288 bytes"), "{err}");
}

#[test]
fn an_array_beyond_the_length_limit_is_refused_naming_its_key() {
    let long = vec!["1"; 1001].join(", ");
    let text = EX1.replacen("[expect]", &format!("[expect]\nnoise = [{long}]"), 1);
    let err = refused(&scratch("long_array.toml", text));
    assert!(err.contains("`expect.noise`"), "{err}");
    assert!(
        err.contains("1001 entries, more than the limit of 1000"),
        "{err}"
    );
}

#[test]
fn an_expression_beyond_the_length_limit_is_refused_and_not_echoed() {
    let long = vec!["x"; 10_001].join("+");
    let text = EX1.replacen("\"pi/4\"", &format!("\"{long}\""), 1);
    let err = refused(&scratch("long_expression.toml", text));
    assert!(err.contains("configuration.q[0]"), "{err}");
    assert!(err.contains("more than the limit of 10000"), "{err}");
    assert!(err.len() < 1000, "{} bytes: {err}", err.len());
}

/// `samples = 1000000` (the documented maximum) took 553 MB.
#[test]
fn samples_beyond_the_limit_are_refused_in_the_problem_layer() {
    let base = std::fs::read_to_string("problems/apr2020_ex9.toml").unwrap();
    let text = base.replacen(
        "profile = \"bang_bang\"",
        "profile = \"bang_bang\"\nsamples = 1000000",
        1,
    );
    let err = refused(&scratch("samples.toml", text));
    assert!(err.contains("trajectory.samples"), "{err}");
    assert!(err.contains("more than the limit of 20000"), "{err}");
    let ok = base.replacen(
        "profile = \"bang_bang\"",
        "profile = \"bang_bang\"\nsamples = 1000",
        1,
    );
    solve().arg(scratch("samples_ok.toml", ok)).assert().code(0);
}

#[test]
fn symbols_and_links_beyond_their_limits_are_refused() {
    // Ex. 1 declares 2 symbols.
    let symbols: String = (0..99).map(|i| format!("s{i} = \"a symbol\"\n")).collect();
    let text = EX1.replacen("[symbols]\n", &format!("[symbols]\n{symbols}"), 1);
    let err = refused(&scratch("symbols.toml", text));
    assert!(
        err.contains("101 symbols, more than the limit of 100"),
        "{err}"
    );
    let links = vec!["{ joint = \"R\", length = 1 }"; 17].join(",\n");
    let text = format!(
        "solver = \"dynamic_model\"\n[robot]\ntype = \"planar\"\ngravity = [0, 0]\nlinks = [{links}]\n"
    );
    let err = refused(&scratch("links.toml", text));
    assert!(err.contains("17 links, more than the limit of 16"), "{err}");
}

// --- Issue 11 item 13: messages of malformed files -----------------------------------

#[test]
fn a_control_character_in_a_comment_is_named() {
    let text = EX1.replacen("\n", "\n# a comment with \u{1} in it\n", 1);
    let err = refused(&scratch("control.toml", text));
    assert!(err.contains("control.toml:2:"), "{err}");
    assert!(err.contains("control character U+0001"), "{err}");
    assert!(!err.contains("TOML syntax error: \n"), "{err}");
}

#[test]
fn invalid_utf8_names_the_line() {
    let mut bytes = EX1.as_bytes().to_vec();
    let at = EX1.match_indices('\n').nth(2).unwrap().0 + 1;
    bytes.insert(at, 0xFF);
    let err = refused(&scratch("latin1.toml", bytes));
    assert!(err.contains("latin1.toml:4:1"), "{err}");
    assert!(err.contains("not UTF-8"), "{err}");
}

/// A long expression is quoted shortened in its error (200 kB were echoed whole).
#[test]
fn long_expressions_are_echoed_shortened() {
    let long = format!("{} + undeclared", vec!["1"; 200].join(" + "));
    let text = EX1.replacen("\"pi/4\"", &format!("\"{long}\""), 1);
    let err = refused(&scratch("echo.toml", text));
    assert!(err.contains("undeclared symbol `undeclared`"), "{err}");
    let shortened = format!("… ({} characters)", long.chars().count());
    assert!(err.contains(&shortened), "{err}");
    assert!(!err.contains(&long), "{err}");
}

/// `π` in an expression is `pi`, as docs/problem-files.md says (it was read as an
/// undeclared symbol named π): the file solves to the same report as with `pi`.
#[test]
fn pi_written_as_the_greek_letter_is_pi() {
    let text = std::fs::read_to_string("problems/feb2023_ex1.toml").unwrap();
    let greek = text.replace(
        r#"q = ["pi/4", "-pi/2", "pi/2"]"#,
        r#"q = ["π/4", "−π/2", "π/2"]"#,
    );
    assert_ne!(greek, text);
    let p = scratch("greek_pi.toml", &greek);
    let run = |path: &std::path::Path| {
        let out = solve()
            .args(["--format", "json"])
            .arg(path)
            .assert()
            .success();
        let mut doc: serde_json::Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
        doc["file"] = serde_json::Value::Null;
        doc
    };
    assert_eq!(
        run(&p),
        run(std::path::Path::new("problems/feb2023_ex1.toml"))
    );
}
