//! Issue 15, the outputs and the habits of the command line: the JSON document against
//! its committed schema (every shipped file, with and without `--check`), `--check` in
//! every format and fitted to the terminal, colour and `NO_COLOR`, standard input `-`,
//! `--quiet`, completions, the man page, `solve new` and `solve keys`, and the bad
//! input of these (unwritable targets, a full stdout, a stdin that is not TOML).

use assert_cmd::Command;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;

mod common;

fn solve() -> Command {
    let mut c = common::solve();
    c.current_dir(env!("CARGO_MANIFEST_DIR"))
        .timeout(Duration::from_secs(120))
        .env_remove("NO_COLOR")
        .env_remove("CLICOLOR_FORCE")
        .env_remove("COLUMNS");
    c
}

fn run(args: &[&str]) -> (i32, String, String) {
    let out = solve().args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn shipped() -> Vec<String> {
    let mut files: Vec<String> =
        std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("problems"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .map(|p| format!("problems/{}", p.file_name().unwrap().to_string_lossy()))
            .collect();
    files.sort();
    files
}

fn fresh(name: &str) -> PathBuf {
    let dir = common::scratch_dir("outputs").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

// ------------------------------------------------------------------ JSON and its schema

fn committed_schema() -> serde_json::Value {
    let text = include_str!("../docs/schema/solve-report-1.json");
    serde_json::from_str(text).expect("the committed schema is JSON")
}

#[test]
fn the_committed_schema_is_the_one_generated_from_the_types() {
    assert_eq!(
        committed_schema(),
        solve::report::json::schema(),
        "regenerate with `cargo run -- schema > docs/schema/solve-report-1.json`"
    );
    let (code, out, _) = run(&["schema"]);
    assert_eq!(code, 0);
    assert_eq!(
        serde_json::from_str::<serde_json::Value>(&out).unwrap(),
        committed_schema()
    );
}

fn validator() -> jsonschema::Validator {
    jsonschema::validator_for(&committed_schema()).expect("the schema is a valid JSON Schema")
}

fn assert_valid(v: &jsonschema::Validator, doc: &serde_json::Value, what: &str) {
    let errors: Vec<String> = v
        .iter_errors(doc)
        .take(5)
        .map(|e| format!("{} at {}", e, e.instance_path()))
        .collect();
    assert!(errors.is_empty(), "{what}: {errors:#?}");
}

#[test]
fn every_shipped_file_s_json_validates_against_the_schema() {
    let v = validator();
    let files = shipped();
    for check in [false, true] {
        let mut args: Vec<&str> = vec!["--format", "json"];
        if check {
            args.push("--check");
        }
        args.extend(files.iter().map(String::as_str));
        let (code, out, err) = run(&args);
        assert_eq!(code, 0, "{err}");
        let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(doc["schema"], "solve-batch/1");
        assert_eq!(doc["runs"].as_array().unwrap().len(), files.len());
        assert_valid(&v, &doc, if check { "batch --check" } else { "batch" });
        for run in doc["runs"].as_array().unwrap() {
            assert_eq!(run["schema"], "solve-report/1");
            assert_eq!(run.get("check").is_some(), check, "{}", run["file"]);
        }
    }
    // One file alone, and a file that fails, are documents of the schema too.
    let (_, out, _) = run(&["--format", "json", "problems/feb2023_ex1.toml"]);
    assert_valid(&v, &serde_json::from_str(&out).unwrap(), "one report");
    let (code, out, _) = run(&["--format", "json", "tests/does-not-exist.toml"]);
    assert_eq!(code, 2);
    assert_valid(
        &v,
        &serde_json::from_str(&out).unwrap(),
        "an error document",
    );
}

#[test]
fn the_schema_rejects_what_the_program_never_writes() {
    let v = validator();
    let (_, out, _) = run(&["--format", "json", "problems/feb2023_ex1.toml"]);
    let good: serde_json::Value = serde_json::from_str(&out).unwrap();
    let mut extra = good.clone();
    extra["surprise"] = serde_json::json!(1);
    let mut bad_kind = good.clone();
    bad_kind["sections"][0]["items"][0]["kind"] = serde_json::json!("tensor");
    let mut bad_tag = good.clone();
    bad_tag["schema"] = serde_json::json!("solve-report/2");
    let mut null_number = good;
    null_number["sections"][0]["items"][0]["value"] = serde_json::json!([[null]]);
    for (what, doc) in [
        ("an unknown key", extra),
        ("an unknown kind", bad_kind),
        ("another schema version", bad_tag),
        ("a null in place of a number", null_number),
    ] {
        assert!(!v.is_valid(&doc), "{what} passes the schema");
    }
}

#[test]
fn check_format_json_is_one_document_with_a_row_per_expectation() {
    let (code, out, err) = run(&["--check", "--format", "json", "problems/feb2023_ex1.toml"]);
    assert_eq!(code, 0, "{err}");
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["check"]["passed"], true);
    let rows = doc["check"]["rows"].as_array().unwrap();
    let (_, table, _) = run(&["--check", "problems/feb2023_ex1.toml"]);
    let summary = table.lines().last().unwrap().to_string();
    assert_eq!(
        summary,
        format!("{} checks: {} passed, 0 failed", rows.len(), rows.len())
    );
    assert!(rows.len() > 5);
    for r in rows {
        assert!(r["path"].as_str().unwrap().contains('.'));
        assert_eq!(r["pass"], true);
    }
}

// --------------------------------------------------------------- --check in every format

#[test]
fn check_markdown_is_a_pipe_table() {
    let (code, out, _) = run(&[
        "--check",
        "--format",
        "markdown",
        "problems/feb2023_ex1.toml",
    ]);
    assert_eq!(code, 0);
    assert!(
        out.starts_with("### `problems/feb2023_ex1.toml`: "),
        "{out}"
    );
    assert!(out.contains("| result | expected | computed | difference | | note |"));
    assert!(!out.contains('┌'), "no box drawing in Markdown");
}

#[test]
fn check_table_fits_the_terminal_width() {
    let file = "problems/feb2021_ex1.toml"; // long symbolic expressions
    let whole = solve().args(["--check", file]).output().unwrap();
    let whole = String::from_utf8(whole.stdout).unwrap();
    let widest = whole.lines().map(|l| l.chars().count()).max().unwrap();
    assert!(widest > 150, "the file has long rows ({widest})");
    for columns in [80, 120] {
        let out = solve()
            .args(["--check", file])
            .env("COLUMNS", columns.to_string())
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0));
        let text = String::from_utf8(out.stdout).unwrap();
        for line in text.lines().skip(1) {
            assert!(line.chars().count() <= columns, "{columns}: {line}");
        }
        assert!(text.contains("checks:"));
    }
}

#[test]
fn colour_only_when_forced_and_never_with_no_color() {
    let file = "problems/feb2023_ex1.toml";
    let plain = run(&["--check", file]).1;
    assert!(!plain.contains('\u{1b}'), "a pipe gets no colour");
    let forced = solve()
        .args(["--check", file])
        .env("CLICOLOR_FORCE", "1")
        .output()
        .unwrap();
    assert!(String::from_utf8(forced.stdout)
        .unwrap()
        .contains("\u{1b}["));
    let no_color = solve()
        .args(["--check", file])
        .env("CLICOLOR_FORCE", "1")
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    assert_eq!(String::from_utf8(no_color.stdout).unwrap(), plain);
}

// --------------------------------------------------------------------- stdin and --quiet

#[test]
fn a_dash_reads_the_problem_from_stdin() {
    let text = std::fs::read_to_string("problems/feb2023_ex1.toml").unwrap();
    let from_file = run(&["problems/feb2023_ex1.toml"]).1;
    let out = solve().arg("-").write_stdin(text.clone()).output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let from_stdin = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        from_stdin,
        from_file.replace("problems/feb2023_ex1.toml", "<stdin>")
    );
    let out = solve()
        .args(["--check", "--format", "json", "-"])
        .write_stdin(text)
        .output()
        .unwrap();
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["file"], "<stdin>");
    assert_eq!(doc["check"]["passed"], true);
}

#[test]
fn a_stdin_that_is_not_toml_is_exit_2_naming_it() {
    for input in ["solver = [", "\u{0}\u{1}binary", ""] {
        let out = solve().arg("-").write_stdin(input).output().unwrap();
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(out.status.code(), Some(2), "{input:?}: {err}");
        assert!(err.contains("<stdin>"), "{err}");
        assert!(out.stdout.is_empty());
    }
    let (code, _, err) = run(&["-", "-"]);
    assert_eq!(code, 2);
    assert!(err.contains("give `-` once"), "{err}");
}

#[test]
fn quiet_prints_nothing_but_errors() {
    let (code, out, err) = run(&["--quiet", "--check", "problems/feb2023_ex1.toml"]);
    assert_eq!((code, out.as_str(), err.as_str()), (0, "", ""));
    // A failing check: exit 1, still silent.
    let dir = fresh("quiet");
    let wrong = dir.join("wrong.toml");
    let text = std::fs::read_to_string("problems/feb2023_ex2.toml").unwrap();
    let text = text.replace("T_min = 1.1890", "T_min = 2.1890");
    assert!(text.contains("T_min = 2.1890"));
    std::fs::write(&wrong, text).unwrap();
    let out = solve()
        .args(["-q", "--check"])
        .arg(&wrong)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(out.stdout.is_empty() && out.stderr.is_empty());
    // Errors are still printed; files named by --csv are still written.
    let (code, out, err) = run(&["--quiet", "tests/does-not-exist.toml"]);
    assert_eq!((code, out.as_str()), (2, ""));
    assert!(err.contains("does-not-exist.toml"));
    let csv = dir.join("q.csv");
    let out = solve()
        .args(["--quiet", "problems/feb2023_ex2.toml", "--csv"])
        .arg(&csv)
        .output()
        .unwrap();
    assert!(out.status.success() && out.stdout.is_empty() && out.stderr.is_empty());
    assert!(csv.exists());
}

// ----------------------------------------------------- bad targets and a full stdout

#[test]
fn unwritable_targets_are_exit_2_with_the_path_and_the_reason() {
    let dir = fresh("targets");
    let blocker = dir.join("a-file");
    std::fs::write(&blocker, "x").unwrap();
    let csv = blocker.join("run.csv");
    let plots = blocker.join("plots");
    for (flag, target) in [("--csv", &csv), ("--plot", &plots)] {
        let out = solve()
            .args(["problems/feb2023_ex2.toml", flag])
            .arg(target)
            .output()
            .unwrap();
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(out.status.code(), Some(2), "{flag}: {err}");
        assert!(
            err.contains(&blocker.display().to_string()),
            "{flag}: {err}"
        );
    }
    assert_eq!(std::fs::read_to_string(&blocker).unwrap(), "x");
}

#[test]
fn every_document_format_to_a_full_stdout_is_exit_2() {
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        return;
    };
    for format in ["latex", "html", "json"] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_solve"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(["problems/feb2023_ex2.toml", "--format", format])
            .stdout(full.try_clone().unwrap())
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{format}: {err}");
        assert!(err.contains("cannot write to standard output"), "{err}");
    }
}

#[test]
fn a_closed_pipe_ends_every_format_quietly() {
    for format in ["table", "latex", "html", "markdown"] {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_solve"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(["--format", format])
            .args(shipped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take()); // `| head -0`
        let out = child.wait_with_output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{format}");
        assert!(
            out.stderr.is_empty(),
            "{format}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

// ------------------------------------------------------ completions, man, new, keys

#[test]
fn completions_for_three_shells_and_a_man_page() {
    for (shell, marker) in [
        ("bash", "complete -F"),
        ("zsh", "#compdef solve"),
        ("fish", "complete -c solve"),
    ] {
        let (code, out, _) = run(&["completions", shell]);
        assert_eq!(code, 0, "{shell}");
        assert!(
            out.contains(marker),
            "{shell}: {}",
            &out[..out.len().min(200)]
        );
        assert!(
            out.contains("latex-fragment") && out.contains("quiet"),
            "{shell}"
        );
    }
    let (code, out, _) = run(&["man"]);
    assert_eq!(code, 0);
    assert!(
        out.starts_with(".ie") || out.contains(".TH solve"),
        "{}",
        &out[..200]
    );
    assert!(out.contains("completions") && out.contains("\\-\\-quiet"));
}

const SOLVERS: [&str; 7] = [
    "redundancy",
    "dynamic_model",
    "time_scaling",
    "cooperative",
    "linear_system",
    "simulation",
    "evaluate",
];

#[test]
fn every_template_solves_as_printed() {
    for s in SOLVERS {
        let (code, template, err) = run(&["new", s]);
        assert_eq!(code, 0, "{s}: {err}");
        assert!(template.contains(&format!("solver = \"{s}\"")));
        let commented = template
            .lines()
            .filter(|l| l.trim_start().starts_with('#'))
            .count();
        assert!(
            commented >= 10,
            "{s}: a commented template ({commented} comment lines)"
        );
        let out = solve().arg("-").write_stdin(template).output().unwrap();
        assert_eq!(
            out.status.code(),
            Some(0),
            "{s}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(!out.stdout.is_empty());
    }
    let (code, _, err) = run(&["new", "kinematics"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("redundancy"),
        "the error lists the solvers: {err}"
    );
}

#[test]
fn keys_lists_the_paths_expect_accepts() {
    for s in SOLVERS {
        let (code, out, err) = run(&["keys", s]);
        assert_eq!(code, 0, "{s}: {err}");
        assert!(out.lines().count() > 3, "{s}: {out}");
    }
    // Every path of a shipped file's [expect] is among its keys, and a listed path is
    // accepted by [expect].
    let (_, out, _) = run(&["keys", "problems/feb2023_ex1.toml"]);
    let paths: Vec<&str> = out
        .lines()
        .skip(2)
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    let problem = std::fs::read_to_string("problems/feb2023_ex1.toml").unwrap();
    let t: toml::Table = problem.parse().unwrap();
    let expect = t["expect"].as_table().unwrap();
    let mut n = 0;
    for (section, keys) in expect.iter().filter(|(_, v)| v.is_table()) {
        for key in keys.as_table().unwrap().keys() {
            assert!(
                paths.contains(&format!("{section}.{key}").as_str()),
                "{section}.{key}"
            );
            n += 1;
        }
    }
    assert!(n > 3);
    let dir = fresh("keys");
    let answers = dir.join("answers.toml");
    let last = paths.last().unwrap().split_once('.').unwrap();
    std::fs::write(&answers, format!("[{}]\n{} = 0\n", last.0, last.1)).unwrap();
    let out = solve()
        .args(["--check", "problems/feb2023_ex1.toml", "--answers"])
        .arg(&answers)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("names no result"), "{err}");
    assert_ne!(out.status.code(), Some(2), "{err}");
}

#[test]
fn a_file_named_like_a_subcommand_is_a_file() {
    let dir = fresh("clash");
    std::fs::write(
        dir.join("new"),
        include_str!("../problems/feb2023_ex1.toml"),
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_solve"))
        .current_dir(&dir)
        .args(["new"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("3R planar robot"),
        "the report of the file"
    );
}
