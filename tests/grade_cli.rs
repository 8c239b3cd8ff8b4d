//! `solve grade`: the shipped example gives the committed gradebook in every format,
//! each kind of bad answers file is reported on its own row without stopping the
//! others, partial credit follows the bands, bad rubrics and options are exit 2, and
//! the parallel batches (`--jobs`) print what one job prints.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::Stdio;

mod common;

const EXAMPLE: [&str; 5] = [
    "grade",
    "problems/jul2024_ex2.toml",
    "problems/jun2021_ex1.toml",
    "--answers",
    "examples/grading/answers",
];

fn run(args: &[&str]) -> (i32, String, String) {
    let out = common::solve().args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn fresh(name: &str) -> PathBuf {
    let dir = common::scratch_dir("grade").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write(path: &Path, text: &[u8]) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}

/// The CSV rows as field lists (no field of these tests holds a quoted comma).
fn rows(csv: &str) -> Vec<Vec<String>> {
    csv.lines().skip(1).map(split_csv).collect::<Vec<_>>()
}

/// Splits a CSV line (RFC 4180 quoting).
fn split_csv(line: &str) -> Vec<String> {
    let (mut out, mut cur, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// The row of `student` and `item` (columns: student, problem, item, status, pass,
/// points, max_points, expected, given, difference, note).
fn row<'a>(rows: &'a [Vec<String>], student: &str, item: &str) -> &'a [String] {
    rows.iter()
        .find(|r| r[0] == student && r[2] == item)
        .unwrap_or_else(|| panic!("no row {student} {item} in {rows:?}"))
}

// ------------------------------------------------------------------ the shipped example

#[test]
fn the_example_gives_the_committed_gradebook() {
    let (code, out, err) = run(&EXAMPLE);
    assert_eq!(code, 1, "carla's answers file is malformed: {err}");
    assert_eq!(out, include_str!("../examples/grading/gradebook.csv"));
    assert!(err.is_empty(), "{err}");
    let mut md = EXAMPLE.to_vec();
    md.extend(["--format", "markdown"]);
    let (code, out, _) = run(&md);
    assert_eq!(code, 1);
    assert_eq!(out, include_str!("../examples/grading/gradebook.md"));
}

#[test]
fn the_example_marks_each_student_as_described() {
    let (_, out, _) = run(&EXAMPLE);
    let r = rows(&out);
    assert_eq!(row(&r, "ada", "total")[5..7], ["6", "6"]);
    // Bruno: 2.41 for 2.414214 is off by 4.2e-3, inside the 1e-2 band (1 of 2 points);
    // a wrong sign in J_W# is off by 8.3e-2, outside every band.
    let q = row(&r, "bruno", "null_space.qddot");
    assert_eq!(q[3..7], ["partial", "false", "1", "2"]);
    assert_eq!(
        row(&r, "bruno", "weighted.J_W_pinv")[3..7],
        ["fail", "false", "0", "3"]
    );
    assert_eq!(row(&r, "bruno", "total")[5..7], ["2", "6"]);
    // Carla: a malformed file is one row worth none of the exercise's 3 points, and the
    // missing file is counted item by item.
    let bad = r
        .iter()
        .find(|x| x[0] == "carla" && x[3] == "malformed")
        .unwrap();
    assert_eq!(bad[1], "jul2024_ex2");
    assert!(
        bad[10].contains("carla/jul2024_ex2.toml:4:1: TOML syntax error"),
        "{bad:?}"
    );
    assert_eq!(row(&r, "carla", "weighted.J_W_pinv")[3], "missing");
    assert_eq!(row(&r, "carla", "total")[10], "1 missing, 1 malformed");
}

fn committed_schema() -> serde_json::Value {
    serde_json::from_str(include_str!("../docs/schema/solve-gradebook-1.json")).unwrap()
}

#[test]
fn the_json_gradebook_validates_against_the_committed_schema() {
    let (code, out, _) = run(&["schema", "gradebook"]);
    assert_eq!(code, 0);
    assert_eq!(
        serde_json::from_str::<serde_json::Value>(&out).unwrap(),
        committed_schema(),
        "regenerate with `cargo run -- schema gradebook > docs/schema/solve-gradebook-1.json`"
    );
    let mut json = EXAMPLE.to_vec();
    json.extend(["--format", "json"]);
    let (code, out, _) = run(&json);
    assert_eq!(code, 1);
    let doc: serde_json::Value = serde_json::from_str(&out).unwrap();
    let v = jsonschema::validator_for(&committed_schema()).unwrap();
    let errors: Vec<String> = v.iter_errors(&doc).map(|e| e.to_string()).collect();
    assert!(errors.is_empty(), "{errors:#?}");
    // Streamed, yet the bytes of the whole document pretty-printed (sorted keys).
    assert_eq!(
        out,
        format!("{}\n", serde_json::to_string_pretty(&doc).unwrap())
    );
    assert_eq!(doc["students"][1]["points"], 2.0);
    assert_eq!(doc["students"][1]["max_points"], 6.0);
}

// ------------------------------------------------------------ bad answers, one by one

/// Grades `jul2024_ex2` for a right student `ada` and one `bad` student whose files
/// `files` are written under DIR; returns the CSV rows and the exit status.
fn grade_with(name: &str, files: &[(&str, &[u8])]) -> (i32, Vec<Vec<String>>, String) {
    let dir = fresh(name);
    write(
        &dir.join("ada/jul2024_ex2.toml"),
        b"null_space.qddot = [-2, 2.4142]\nnull_space.realized = [1]\n",
    );
    for (path, text) in files {
        write(&dir.join(path), text);
    }
    let answers = dir.display().to_string();
    let (code, out, err) = run(&["grade", "problems/jul2024_ex2.toml", "--answers", &answers]);
    (code, rows(&out), err)
}

/// Files to write: (path under the answers folder, contents).
type Files<'a> = Vec<(&'a str, &'a [u8])>;

#[test]
fn each_kind_of_malformed_answers_file_is_reported_on_its_row() {
    let big = vec![b'#'; 600 * 1024];
    let cases: Vec<(&str, Files, &str)> = vec![
        (
            "syntax",
            vec![("bad/jul2024_ex2.toml", b"qddot = [1,\n")],
            "TOML syntax error",
        ),
        (
            "utf8",
            vec![("bad/jul2024_ex2.toml", b"x = \"\xff\xfe\"\n")],
            "UTF-8",
        ),
        (
            "too_big",
            vec![("bad/jul2024_ex2.toml", &big)],
            "more than the limit",
        ),
        (
            "empty",
            vec![("bad/jul2024_ex2.toml", b"")],
            "nothing to check",
        ),
        (
            "nan",
            vec![("bad/jul2024_ex2.toml", b"null_space.qddot = [nan, 1]\n")],
            "finite",
        ),
        (
            "ragged",
            vec![(
                "bad/jul2024_ex2.toml",
                b"null_space.qddot = [[1, 2], [3]]\n",
            )],
            "rows of equal length",
        ),
        (
            "bad_key",
            vec![(
                "bad/jul2024_ex2.toml",
                b"null_space.qddot = { value = [1, 2], fact = 1 }\n",
            )],
            "unknown key `fact`",
        ),
        (
            "not_a_table",
            vec![("bad.toml", b"jul2024_ex2 = 3\n")],
            "must be a table of answers",
        ),
        (
            "both_layouts",
            vec![
                (
                    "bad.toml",
                    b"[jul2024_ex2]\n\"null_space.realized\" = [1]\n",
                ),
                ("bad/jul2024_ex2.toml", b"null_space.realized = [1]\n"),
            ],
            "keep one of the two layouts",
        ),
        (
            "one_file_syntax",
            vec![("bad.toml", b"[jul2024_ex2\n")],
            "TOML syntax error",
        ),
    ];
    for (name, files, needle) in cases {
        let (code, rows, err) = grade_with(name, &files);
        assert_eq!(code, 1, "{name}: {err}");
        let bad: Vec<&Vec<String>> = rows.iter().filter(|r| r[0] == "bad").collect();
        assert_eq!(
            bad.len(),
            2,
            "{name}: a malformed row and the total: {rows:?}"
        );
        assert_eq!(bad[0][3], "malformed", "{name}");
        assert_eq!(bad[0][5..7], ["0", "3"], "{name}");
        assert!(bad[0][10].contains(needle), "{name}: {:?}", bad[0][10]);
        // The right student is graded as if the bad one were not there.
        assert_eq!(row(&rows, "ada", "total")[5..7], ["3", "3"], "{name}");
    }
}

#[cfg(unix)]
#[test]
fn an_unreadable_answers_file_is_reported_on_its_row() {
    let dir = fresh("unreadable");
    write(
        &dir.join("ada/jul2024_ex2.toml"),
        b"null_space.realized = [1]\n",
    );
    // A folder where the answers file should be cannot be read as one.
    std::fs::create_dir_all(dir.join("bad/jul2024_ex2.toml")).unwrap();
    let answers = dir.display().to_string();
    let (code, out, _) = run(&["grade", "problems/jul2024_ex2.toml", "--answers", &answers]);
    assert_eq!(code, 1);
    let r = rows(&out);
    let bad = r.iter().find(|x| x[0] == "bad").unwrap();
    assert_eq!(bad[3], "malformed");
    assert!(bad[10].contains("bad/jul2024_ex2.toml"), "{bad:?}");
    assert_eq!(row(&r, "ada", "null_space.realized")[3], "pass");
}

#[test]
fn wrong_missing_and_extra_answers_are_marked_not_malformed() {
    let (code, rows, err) = grade_with(
        "wrong",
        &[(
            "eve/jul2024_ex2.toml",
            b"null_space.qddot = \"fast\"\nnull_space.qdot = [1, 2]\nnull_space.realised = [1]\n",
        )],
    );
    assert_eq!(code, 0, "wrong answers are not bad input: {err}");
    let q = row(&rows, "eve", "null_space.qddot");
    assert_eq!(q[3..6], ["fail", "false", "0"]);
    assert!(q[10].contains("expected a number"), "{q:?}");
    assert_eq!(
        row(&rows, "eve", "null_space.realized")[3..7],
        ["missing", "false", "0", "1"]
    );
    let extra = row(&rows, "eve", "null_space.realised");
    assert_eq!(extra[3..7], ["extra", "false", "0", "0"]);
    assert!(extra[10].contains("no result"), "{extra:?}");
    assert_eq!(row(&rows, "eve", "total")[5..7], ["0", "3"]);
}

#[test]
fn partial_credit_follows_the_bands_and_a_wrong_factor_earns_none() {
    let dir = fresh("partial");
    let shipped = include_str!("../problems/jul2024_ex2.toml");
    let head = &shipped[..shipped.find("[expect]").unwrap()];
    let rubric = "[expect.null_space]\nqddot = { value = [-2, 2.4142], points = 4, partial = \
                  [{ tolerance = 0.5, points = 1 }, { tolerance = 0.1, points = 2 }] }\n";
    write(&dir.join("p.toml"), format!("{head}{rubric}").as_bytes());
    // The computed q̈ is (−2, 2.414214).
    let answers = [
        ("exact", "[-2, 2.4142]", "pass", "4"),
        ("narrow", "[-2, 2.464]", "partial", "2"),
        ("wide", "[-2, 2.714]", "partial", "1"),
        ("off", "[-2, 3]", "fail", "0"),
        ("shape", "[-2, 2.4142, 0]", "fail", "0"),
        (
            "factor",
            "{ value = [-2, 2.464], factor = \"m\" }",
            "fail",
            "0",
        ),
    ];
    for (who, value, _, _) in answers {
        let path = format!("answers/{who}/p.toml");
        write(
            &dir.join(path),
            format!("null_space.qddot = {value}\n").as_bytes(),
        );
    }
    let (code, out, err) = run(&[
        "grade",
        &dir.join("p.toml").display().to_string(),
        "--answers",
        &dir.join("answers").display().to_string(),
    ]);
    assert_eq!(code, 0, "{err}{out}");
    let r = rows(&out);
    for (who, _, status, points) in answers {
        let x = row(&r, who, "null_space.qddot");
        assert_eq!(x[3], status, "{who}: {x:?}");
        assert_eq!(x[5], points, "{who}: {x:?}");
    }
}

// ------------------------------------------------------------- bad rubrics and options

#[test]
fn a_problem_that_cannot_be_graded_is_left_out_with_exit_2() {
    let dir = fresh("rubric");
    let shipped = include_str!("../problems/jul2024_ex2.toml");
    let head = &shipped[..shipped.find("[expect]").unwrap()];
    let p = |name: &str, expect: &str| {
        let path = dir.join(name);
        write(&path, format!("{head}{expect}").as_bytes());
        path.display().to_string()
    };
    let none = p("none.toml", "");
    let wide = p(
        "band.toml",
        "[expect.null_space]\nrealized = { value = [1], partial = { tolerance = 1e-5, points = \
         0.5 } }\n",
    );
    let rich = p(
        "rich.toml",
        "[expect.null_space]\nrealized = { value = [1], points = 1, partial = { tolerance = 1, \
         points = 2 } }\n",
    );
    let good = p("good.toml", "[expect.null_space]\nrealized = [1]\n");
    write(
        &dir.join("answers/ada/good.toml"),
        b"null_space.realized = [1]\n",
    );
    let answers = dir.join("answers").display().to_string();
    let (code, out, err) = run(&["grade", &none, &wide, &rich, &good, "--answers", &answers]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("none.toml: no [expect] block"), "{err}");
    assert!(
        err.contains("band.toml") && err.contains("tolerance above 0.0001"),
        "{err}"
    );
    assert!(
        err.contains("rich.toml") && err.contains("fewer points than 1"),
        "{err}"
    );
    // The problem that can be graded still is.
    let r = rows(&out);
    assert_eq!(row(&r, "ada", "null_space.realized")[3], "pass");
    assert_eq!(r.len(), 2, "{r:?}");
}

#[test]
fn bad_options_and_folders_are_exit_2() {
    let dir = fresh("options");
    let missing = dir.join("nobody").display().to_string();
    let (code, out, err) = run(&["grade", "problems/jul2024_ex2.toml", "--answers", &missing]);
    assert_eq!((code, out.as_str()), (2, ""));
    assert!(err.contains("cannot read the answers folder"), "{err}");
    std::fs::write(dir.join("README.md"), "not a student").unwrap();
    let here = dir.display().to_string();
    let (code, _, err) = run(&["grade", "problems/jul2024_ex2.toml", "--answers", &here]);
    assert_eq!(code, 2);
    assert!(err.contains("no students"), "{err}");
    let twin = dir.join("twin/jul2024_ex2.toml");
    write(&twin, include_bytes!("../problems/jul2024_ex2.toml"));
    let twin = twin.display().to_string();
    write(&dir.join("ada.toml"), b"");
    let (code, _, err) = run(&[
        "grade",
        "problems/jul2024_ex2.toml",
        &twin,
        "--answers",
        &here,
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("has the name `jul2024_ex2`"), "{err}");
    let (code, _, err) = run(&[
        "grade",
        "problems/jul2024_ex2.toml",
        "--answers",
        &here,
        "-j",
        "0",
    ]);
    assert_eq!(code, 2, "{err}");
}

/// Debug builds panic on a file named by SOLVE_TEST_PANIC, as a solver bug would.
#[cfg(debug_assertions)]
#[test]
fn a_panic_stays_with_its_problem_or_its_student() {
    let dir = fresh("panic");
    let boom = dir.join("boom.toml");
    write(&boom, include_bytes!("../problems/jun2021_ex1.toml"));
    write(
        &dir.join("answers/ada/jul2024_ex2.toml"),
        b"null_space.realized = [1]\n",
    );
    write(
        &dir.join("answers/zoe.toml"),
        b"[jul2024_ex2]\n\"null_space.realized\" = [1]\n",
    );
    let grade = |target: &str| {
        let out = common::solve()
            .args(["grade", "problems/jul2024_ex2.toml"])
            .arg(&boom)
            .arg("--answers")
            .arg(dir.join("answers"))
            .env("SOLVE_TEST_PANIC", target)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        (out.status.code(), rows(&text), err)
    };
    // A problem file that panics is left out; the other is graded.
    let (code, r, err) = grade("boom.toml");
    assert_eq!(code, Some(2));
    assert!(
        err.contains("boom.toml: internal error: solve panicked"),
        "{err}"
    );
    assert_eq!(row(&r, "ada", "null_space.realized")[3], "pass");
    assert_eq!(row(&r, "zoe", "null_space.realized")[3], "pass");
    // A student whose answers panic gets a malformed row; the others are graded.
    let (code, r, _) = grade("zoe.toml");
    assert_eq!(code, Some(1));
    let zoe = r.iter().find(|x| x[0] == "zoe").unwrap();
    assert_eq!(zoe[3], "malformed");
    assert!(
        zoe[10].contains("student zoe: internal error: solve panicked"),
        "{zoe:?}"
    );
    assert_eq!(row(&r, "ada", "null_space.realized")[3], "pass");
}

// ---------------------------------------------------------- parallel and streamed runs

#[test]
fn many_students_in_parallel_give_the_gradebook_of_one_job() {
    let dir = fresh("many");
    for k in 0..60 {
        let q = format!("{:.4}", 2.4142 + (k % 7) as f64 * 2e-3);
        let text = format!("[jul2024_ex2]\n\"null_space.qddot\" = [-2, {q}]\n");
        write(&dir.join(format!("s{k:03}.toml")), text.as_bytes());
    }
    let answers = dir.display().to_string();
    let args = |jobs: &'static str| {
        let mut a = vec![
            "grade",
            "problems/jul2024_ex2.toml",
            "problems/jun2021_ex1.toml",
        ];
        a.extend(["--answers", answers.as_str(), "--jobs", jobs]);
        a.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let one = common::solve().args(args("1")).output().unwrap();
    let four = common::solve().args(args("4")).output().unwrap();
    assert_eq!(one.status.code(), Some(0));
    assert_eq!(
        String::from_utf8_lossy(&one.stdout),
        String::from_utf8_lossy(&four.stdout)
    );
    assert!(four.stderr.is_empty(), "no progress bar off a terminal");
    let students: Vec<String> = rows(&String::from_utf8_lossy(&four.stdout))
        .into_iter()
        .filter(|r| r[2] == "total")
        .map(|r| r[0].clone())
        .collect();
    let sorted: Vec<String> = (0..60).map(|k| format!("s{k:03}")).collect();
    assert_eq!(students, sorted, "students in the order of their names");
}

#[test]
fn batches_print_the_same_with_any_number_of_jobs() {
    let mut files: Vec<String> = std::fs::read_dir("problems")
        .unwrap()
        .map(|e| e.unwrap().path().display().to_string())
        .filter(|p| p.ends_with(".toml"))
        .collect();
    files.sort();
    files.truncate(24);
    // A file that fails and one whose check fails keep their places too.
    let dir = fresh("jobs");
    let bad = dir.join("bad.toml");
    write(&bad, b"solver = \"redundancy\"\n");
    files.insert(7, bad.display().to_string());
    let shipped = include_str!("../problems/jul2024_ex2.toml");
    let wrong = dir.join("wrong.toml");
    write(
        &wrong,
        shipped
            .replace("realized = [1]", "realized = [2]")
            .as_bytes(),
    );
    files.insert(20, wrong.display().to_string());
    let mut outs = Vec::new();
    for jobs in ["1", "3"] {
        for (mode, format) in [
            ("--check", "table"),
            ("--check", "json"),
            ("--digits=4", "json"),
        ] {
            let out = common::solve()
                .arg(mode)
                .args(&files)
                .args(["--format", format, "--jobs", jobs])
                .output()
                .unwrap();
            assert_eq!(out.status.code(), Some(2), "{mode} {format}");
            outs.push(((mode, format), out.stdout, out.stderr));
        }
    }
    for (key, out, err) in &outs[3..] {
        let first = outs.iter().find(|(k, _, _)| k == key).unwrap();
        assert!(*out == first.1, "--jobs changes the output of {key:?}");
        assert!(*err == first.2, "--jobs changes the errors of {key:?}");
    }
}

#[test]
fn a_closed_pipe_ends_grading_quietly() {
    let dir = fresh("pipe");
    for k in 0..400 {
        write(
            &dir.join(format!("s{k:03}.toml")),
            b"[jul2024_ex2]\n\"null_space.realized\" = [1]\n",
        );
    }
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_solve"))
        .args(["grade", "problems/jul2024_ex2.toml", "--answers"])
        .arg(&dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(first.starts_with("student,problem,item"), "{first}");
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0), "{err}");
    assert!(err.is_empty(), "{err}");
}

/// The progress bar is drawn on a terminal only (here a pseudo-terminal made by
/// `script`), never in JSON output, never off a terminal.
#[cfg(unix)]
#[test]
fn the_progress_bar_is_for_terminals_only() {
    let has_script = std::process::Command::new("script")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_script {
        return;
    }
    // More than a second of work before the bar may show (two heavy shipped files,
    // about 4 s in a debug build), then light files whose ticks draw it: a few
    // seconds in all instead of hundreds of light files.
    let mut files = vec![
        "problems/apr2023_ex6_symbolic.toml",
        "problems/sep2024_ex5_symbolic.toml",
    ];
    files.extend(["problems/feb2023_ex1.toml"; 40]);
    let list = files.join(" ");
    let bin = env!("CARGO_BIN_EXE_solve");
    let on_tty = |format: &str| {
        let cmd = format!("{bin} --check --jobs 1 --format {format} {list} > /dev/null");
        let out = std::process::Command::new("script")
            .args(["-qec", &cmd, "/dev/null"])
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let table = on_tty("table");
    assert!(
        table.contains(" files ("),
        "a bar on the terminal: {table:?}"
    );
    let json = on_tty("json");
    assert!(!json.contains(" files ("), "never with JSON: {json:?}");
}
