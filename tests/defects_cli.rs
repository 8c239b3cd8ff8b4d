//! Regression tests of the command line's defects (issues 10 and 11): closed and full
//! streams, outputs that would overwrite inputs or each other or leave their folder,
//! failures that must stay with their file, lossless CSV, `--check` of regressors and
//! of vacuous or misspelt expectations, streamed batch output, and the guard that no
//! non-finite number reaches any output.

use assert_cmd::Command;
use predicates::prelude::*;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;

mod common;

/// The binary, with a time limit: a hang fails the test instead of stalling the suite.
fn solve() -> Command {
    let mut c = common::solve();
    c.timeout(Duration::from_secs(60));
    c
}

/// A fresh scratch folder for one test.
fn fresh(name: &str) -> PathBuf {
    let dir = common::scratch_dir("defects").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write(path: &Path, text: &str) -> PathBuf {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).unwrap();
    }
    std::fs::write(path, text).unwrap();
    path.to_path_buf()
}

const EX1: &str = include_str!("../problems/feb2023_ex1.toml");
const EX2: &str = include_str!("../problems/feb2023_ex2.toml");
const COOP: &str = include_str!("../problems/feb2021_ex2.toml");
const PR: &str = include_str!("../problems/oct2022_ex1_1.toml");

fn shipped() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir("problems")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

// ---------------------------------------------------------------- closed and full streams

#[test]
fn a_closed_pipe_ends_the_run_quietly_with_status_0() {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_solve"))
        .args(shipped())
        .args(["--format", "json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert_eq!(first, "{\n");
    // The reader is gone (like `| head -1`): the next write meets a closed pipe.
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0), "{err}");
    assert!(err.is_empty(), "a closed pipe ends quietly: {err}");
}

fn dev_full() -> Option<std::fs::File> {
    std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .ok()
}

#[test]
fn a_full_stdout_is_exit_2_with_the_reason() {
    let Some(full) = dev_full() else { return };
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_solve"))
        .arg("problems/feb2023_ex1.toml")
        .stdout(full)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("cannot write to standard output"), "{err}");
    assert!(err.contains("No space left"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_full_stderr_is_exit_2_without_a_panic() {
    let dir = fresh("full_stderr");
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_solve"))
            .args(args)
            .stdout(Stdio::null())
            .stderr(dev_full().unwrap())
            .status()
            .unwrap()
            .code()
    };
    if dev_full().is_none() {
        return;
    }
    // An error message, and `wrote …` lines, that cannot be written.
    assert_eq!(run(&["does/not/exist.toml"]), Some(2));
    let plots = dir.join("p").display().to_string();
    assert_eq!(
        run(&["problems/feb2023_ex2.toml", "--plot", &plots]),
        Some(2)
    );
    // Nothing to say on stderr: the results were written, exit 0.
    assert_eq!(run(&["problems/feb2023_ex1.toml"]), Some(0));
}

// ------------------------------------------------------------- outputs and their paths

#[test]
fn an_output_that_is_an_input_is_refused() {
    let dir = fresh("output_is_input");
    let p = write(&dir.join("ex2.toml"), EX2);
    let same = [
        p.display().to_string(),
        dir.join("sub/../ex2.toml").display().to_string(),
    ];
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    let mut targets = same.to_vec();
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(&p, dir.join("link.toml")).unwrap();
        std::fs::hard_link(&p, dir.join("hard.toml")).unwrap();
        targets.push(dir.join("link.toml").display().to_string());
        targets.push(dir.join("hard.toml").display().to_string());
    }
    for t in &targets {
        solve()
            .arg(&p)
            .args(["--csv", t])
            .assert()
            .code(2)
            .stderr(predicate::str::contains("it is the input file"));
        assert_eq!(std::fs::read_to_string(&p).unwrap(), EX2, "{t}");
    }
    // The answers file is an input too.
    let answers = write(&dir.join("answers.toml"), "[minimum_time]\nT_min = 1\n");
    solve()
        .arg(&p)
        .args(["--check", "--answers"])
        .arg(&answers)
        .arg("--csv")
        .arg(&answers)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("it is the input file"));
    assert_eq!(
        std::fs::read_to_string(&answers).unwrap(),
        "[minimum_time]\nT_min = 1\n"
    );
    // A further CSV table (one per time axis) that would land on the input.
    let q = write(&dir.join("run_tau_T.csv"), EX2);
    solve()
        .arg(&q)
        .arg("--csv")
        .arg(dir.join("run.csv"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("it is the input file"));
    assert_eq!(std::fs::read_to_string(&q).unwrap(), EX2);
    assert!(
        !dir.join("run.csv").exists(),
        "nothing is written when one output is refused"
    );
}

#[test]
fn replacing_an_existing_output_is_said() {
    let dir = fresh("second_run");
    let plots = dir.join("plots");
    let csv = dir.join("ex2.csv");
    let run = || {
        let out = solve()
            .arg("problems/feb2023_ex2.toml")
            .arg("--plot")
            .arg(&plots)
            .arg("--csv")
            .arg(&csv)
            .output()
            .unwrap();
        assert!(out.status.success());
        String::from_utf8(out.stderr).unwrap()
    };
    let first = run();
    assert!(
        first.contains(&format!("wrote {}\n", csv.display())),
        "{first}"
    );
    assert!(!first.contains("(replaced"), "{first}");
    let second = run();
    for line in second.lines() {
        assert!(line.ends_with("(replaced the existing file)"), "{second}");
    }
    assert_eq!(second.lines().count(), first.lines().count());
}

#[test]
fn two_inputs_with_the_same_stem_do_not_overwrite_each_other() {
    let dir = fresh("same_stem");
    let a = write(&dir.join("a/ex.toml"), EX2);
    // Another motion (a quarter turn, no [expect]): its plots differ from a's.
    let b_text = EX2.replacen("goal = [\"pi\"]", "goal = [\"pi/2\"]", 1);
    assert_ne!(b_text, EX2);
    let b = write(&dir.join("b/ex.toml"), &b_text);
    let plots = dir.join("plots");
    solve()
        .arg(&a)
        .arg(&b)
        .arg("--plot")
        .arg(&plots)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(format!("{}:", b.display())))
        .stderr(predicate::str::contains(format!(
            "written for {}",
            a.display()
        )));
    // The plots are the first file's, as a run on it alone writes them.
    let alone = dir.join("alone");
    solve().arg(&a).arg("--plot").arg(&alone).assert().success();
    let names = |d: &Path| {
        let mut v: Vec<_> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        v.sort();
        v
    };
    assert_eq!(names(&plots), names(&alone));
    for n in names(&alone) {
        assert_eq!(
            std::fs::read(plots.join(&n)).unwrap(),
            std::fs::read(alone.join(&n)).unwrap()
        );
    }
}

/// Every file under `root`, recursively.
fn tree(root: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p);
            }
        }
    }
    out
}

#[test]
fn robot_names_never_write_outside_the_plot_folder() {
    for (k, (a, b)) in [
        ("../../escaped", "B"),
        ("x/y", "B"),
        ("A", "A"),
        ("..", "B"),
    ]
    .into_iter()
    .enumerate()
    {
        let dir = fresh(&format!("names{k}"));
        let text = COOP
            .replace("{ name = \"A\"", &format!("{{ name = {a:?}"))
            .replace("{ name = \"B\"", &format!("{{ name = {b:?}"));
        let p = write(&dir.join("in/coop.toml"), &text);
        let plots = dir.join("in/plots/nested");
        let out = solve().arg(&p).arg("--plot").arg(&plots).output().unwrap();
        let code = out.status.code();
        assert!(matches!(code, Some(0 | 2)), "{a}: {out:?}");
        for f in tree(&dir) {
            assert!(
                f == p || f.parent() == Some(plots.as_path()),
                "{a}, {b}: wrote {} outside {}",
                f.display(),
                plots.display()
            );
        }
        if code == Some(0) {
            // Distinct names: as many plots as the report has.
            let n = String::from_utf8_lossy(&out.stderr)
                .matches("wrote ")
                .count();
            assert_eq!(tree(&plots).len(), n, "{a}, {b}");
        }
    }
}

#[cfg(unix)]
#[test]
fn a_plot_name_is_never_written_through_a_symbolic_link() {
    let dir = fresh("symlink");
    let outside = write(&dir.join("outside.svg"), "keep");
    let plots = dir.join("plots");
    std::fs::create_dir_all(&plots).unwrap();
    std::os::unix::fs::symlink(&outside, plots.join("feb2023_ex2_q.svg")).unwrap();
    solve()
        .arg("problems/feb2023_ex2.toml")
        .arg("--plot")
        .arg(&plots)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "is a symbolic link (not followed)",
        ));
    assert_eq!(std::fs::read_to_string(&outside).unwrap(), "keep");
}

#[test]
fn a_write_error_stays_with_its_file_and_names_it() {
    let dir = fresh("write_error");
    let a = write(&dir.join("a.toml"), EX2);
    let b = write(&dir.join("b.toml"), EX2);
    let plots = dir.join("plots");
    // A folder where a's first plot goes: that write fails.
    std::fs::create_dir_all(plots.join("a_q.svg")).unwrap();
    solve()
        .arg(&a)
        .arg(&b)
        .arg("--plot")
        .arg(&plots)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(format!(
            "error: {}: cannot write {}",
            a.display(),
            plots.join("a_q.svg").display()
        )))
        .stderr(predicate::str::contains(format!(
            "wrote {}",
            plots.join("b_tau_scaled.svg").display()
        )))
        .stdout(predicate::str::contains("T_min"));
}

#[test]
fn a_panic_stays_with_its_file_and_the_batch_goes_on() {
    let dir = fresh("panic");
    let a = write(&dir.join("a.toml"), EX2);
    let bad = write(&dir.join("boom.toml"), EX1);
    let b = write(&dir.join("b.toml"), EX2);
    let plots = dir.join("plots");
    // Debug builds panic on the file named by SOLVE_TEST_PANIC, as a solver bug would.
    let out = solve()
        .env("SOLVE_TEST_PANIC", "boom.toml")
        .arg(&a)
        .arg(&bad)
        .arg(&b)
        .arg("--plot")
        .arg(&plots)
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains(&format!(
            "error: {}: internal error: solve panicked: injected panic",
            bad.display()
        )),
        "{stderr}"
    );
    assert!(stderr.contains("please report it"), "{stderr}");
    assert!(!stderr.contains("thread 'main'"), "{stderr}");
    assert_eq!(stdout.matches("T_min = 1.1890 [s]").count(), 2, "{stdout}");
    assert!(plots.join("a_tau.svg").exists() && plots.join("b_tau.svg").exists());
    // The same in one JSON batch document, the failed run with its status.
    let out = solve()
        .env("SOLVE_TEST_PANIC", "boom.toml")
        .arg(&a)
        .arg(&bad)
        .arg(&b)
        .args(["--format", "json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let status: Vec<_> = doc["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["status"].as_i64().unwrap())
        .collect();
    assert_eq!(status, [0, 2, 0]);
    assert!(doc["runs"][1]["error"]
        .as_str()
        .unwrap()
        .contains("internal error"));
}

// ------------------------------------------------------------------------ lossless CSV

#[test]
fn csv_writes_every_series_one_table_per_time_axis() {
    let dir = fresh("csv");
    let csv = dir.join("ex2.csv");
    let out = solve()
        .arg("problems/feb2023_ex2.toml")
        .arg("--csv")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    let tables = [
        csv.clone(),
        dir.join("ex2_tau_T.csv"),
        dir.join("ex2_tau_scaled.csv"),
    ];
    let mut ids = Vec::new();
    for t in &tables {
        assert!(err.contains(&format!("wrote {}\n", t.display())), "{err}");
        let text = std::fs::read_to_string(t).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(header[0], "t [s]");
        for h in &header[1..] {
            ids.push(h.split('.').next().unwrap().to_string());
        }
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        assert!(rows.len() > 10 && rows.iter().all(|r| r.len() == header.len()));
    }
    ids.dedup();
    // The six plots of `--plot`, every one in some table.
    assert_eq!(ids, ["q", "qdot", "qddot", "tau", "tau_T", "tau_scaled"]);
    assert_eq!(err.lines().count(), 3, "{err}");
}

// ------------------------------------------------------------ --check: regressors, SVD

/// The official Y of 21 Oct 2022 Ex. 1.2 in the basis a' = (a1, 2 a2, a3 + a1):
/// Y' = [Y1 − Y3, Y2/2, Y3] with the official a = (m1 + m2, m2 dc2, Ic2 + m2 dc2²).
const Y_OTHER_BASIS: &str = r#"[parametrization]
a = { compare = "span", known = ["g0"], value = ["m1 + m2", "2*m2*dc2", "Ic2 + m2*dc2^2 + m1 + m2"] }
Y = [["qdd1 - g0", "(-qd2^2*cos(q2) - qdd2*sin(q2))/2", "0"],
     ["-qdd2", "(g0 - qdd1)*sin(q2)/2", "qdd2"]]
"#;

fn answers(dir: &Path, name: &str, text: &str) -> PathBuf {
    write(&dir.join(name), text)
}

/// `solve --check --answers ANSWERS PROBLEM`.
fn grade(answers: &Path, problem: &Path) -> assert_cmd::assert::Assert {
    solve()
        .args(["--check", "--answers"])
        .arg(answers)
        .arg(problem)
        .assert()
}

#[test]
fn a_regressor_in_another_basis_passes_with_its_basis() {
    let dir = fresh("regressor");
    let pr = write(&dir.join("pr.toml"), PR);
    let good = answers(&dir, "good.toml", Y_OTHER_BASIS);
    grade(&good, &pr)
        .success()
        .stdout(predicate::str::contains("2 checks: 2 passed"))
        .stdout(predicate::str::contains("Y a equal as functions"));
    // The official basis imposed literally, with the official Y.
    let official = answers(
        &dir,
        "official.toml",
        "[parametrization]\na = [\"m1 + m2\", \"m2*dc2\", \"Ic2 + m2*dc2^2\"]\n\
         Y = [[\"qdd1 - g0\", \"-qd2^2*cos(q2) - qdd2*sin(q2)\", \"0\"], \
         [\"0\", \"(g0 - qdd1)*sin(q2)\", \"qdd2\"]]\n",
    );
    grade(&official, &pr).success();
    // A wrong entry fails (exit 1) and says where.
    let wrong = answers(
        &dir,
        "wrong.toml",
        &Y_OTHER_BASIS.replace("\"-qdd2\"", "\"qdd2\""),
    );
    grade(&wrong, &pr).code(1).stdout(predicate::str::contains(
        "differs from the computed Y a in row 2",
    ));
    // Y without its basis is bad input.
    let alone = answers(
        &dir,
        "alone.toml",
        &Y_OTHER_BASIS.replace("a = { compare", "a_M = { compare"),
    );
    grade(&alone, &pr)
        .code(2)
        .stderr(predicate::str::contains("expect.parametrization.Y"))
        .stderr(predicate::str::contains(
            "`parametrization.a` is not expected",
        ));
}

#[test]
fn a_span_comparison_with_non_finite_samples_fails_without_hanging() {
    let dir = fresh("span_nan");
    let pr = write(&dir.join("pr.toml"), PR);
    for (k, bad) in ["\"sqrt(-m1)\"", "\"1e308*m1*10\"", "\"1e200*m1\""]
        .iter()
        .enumerate()
    {
        let a = answers(
            &dir,
            &format!("a{k}.toml"),
            &format!(
                "[parametrization]\na = {{ compare = \"span\", known = [\"g0\"], value = \
                 [{bad}, \"m2*dc2\", \"Ic2 + m2*dc2^2\"] }}\n"
            ),
        );
        let out = solve()
            .args(["--check", "--answers"])
            .arg(&a)
            .arg(&pr)
            .timeout(Duration::from_secs(20))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{bad}: {out:?}");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            // The evaluator refuses sqrt of a negative number itself; the span check
            // catches what still overflows.
            text.contains("not a finite number")
                || text.contains("cannot evaluate")
                || text.contains("together 4"),
            "{bad}: {text}"
        );
    }
}

// --------------------------------------------------------- --check: nothing vacuous

fn expect_block(text: &str) -> String {
    let cut = EX1.find("\n[expect]").unwrap();
    format!("{}\n{text}", &EX1[..cut])
}

#[test]
fn a_check_with_nothing_to_compare_is_bad_input() {
    let dir = fresh("vacuous");
    for (k, block) in [
        "[expect]\n",
        "[expect]\ntolerance = 1e-3\n",
        "[expect]\n[expect.kinematics]\nJ = {}\n",
    ]
    .iter()
    .enumerate()
    {
        refused(&dir, &format!("v{k}.toml"), block, &["nothing to"]);
    }
    let empty = write(&dir.join("empty_answers.toml"), "");
    solve()
        .args(["--check", "--answers"])
        .arg(&empty)
        .arg("problems/feb2023_ex1.toml")
        .assert()
        .code(2)
        .stderr(predicate::str::contains("nothing to check"));
}

#[test]
fn check_without_an_expect_block_says_so_unless_allowed() {
    let dir = fresh("no_expect");
    let p = write(&dir.join("bare.toml"), &expect_block(""));
    solve()
        .arg("--check")
        .arg(&p)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("has no [expect] block"))
        .stderr(predicate::str::contains("--allow-no-expect"));
    solve()
        .args(["--check", "--allow-no-expect"])
        .arg(&p)
        .arg("problems/feb2023_ex1.toml")
        .assert()
        .success()
        .stdout(predicate::str::contains(
            "not checked: the file has no [expect] block",
        ))
        .stdout(predicate::str::contains(
            "1 passed, 0 failed, 0 could not be solved, 1 not checked",
        ));
}

/// `solve --check` on Feb 2023 Ex. 1 with `block` as its expectations: exit 2 with
/// every needle on stderr.
fn refused(dir: &Path, name: &str, block: &str, needles: &[&str]) {
    let p = write(&dir.join(name), &expect_block(block));
    let mut a = solve().arg("--check").arg(&p).assert().code(2);
    for n in needles {
        a = a.stderr(predicate::str::contains(*n));
    }
}

#[test]
fn a_misspelt_expectation_key_is_bad_input_with_the_fix() {
    let dir = fresh("misspelt");
    let cases: [(&str, &str, &[&str]); 3] = [
        (
            "[expect.kinematics]\nJ = { factor = \"l\", valu = [[1, 2, 3], [4, 5, 6]] }\n",
            "valu.toml",
            &[
                "expect.kinematics.J.factor",
                "the expectation of `kinematics.J` has no `value`",
            ],
        ),
        (
            "[expect.kinematics]\nJ = { valu = [[1, 2, 3], [4, 5, 6]] }\n",
            "valu2.toml",
            &[
                "`valu` is not a key of an expectation",
                "did you mean `value`?",
            ],
        ),
        (
            "[expect.kinematic]\nJ = 1\n",
            "path.toml",
            &[
                "no result `kinematic.J`",
                "nearest results are `kinematics.J`",
            ],
        ),
    ];
    for (block, name, needles) in cases {
        refused(&dir, name, block, needles);
    }
}

// ------------------------------------------------------------------ streamed batches

#[cfg(unix)]
#[test]
fn batch_output_is_streamed_file_by_file() {
    let dir = fresh("stream");
    let fifo = dir.join("later.toml");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success());
    if !made {
        return;
    }
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_solve"))
        .arg("problems/feb2023_ex1.toml")
        .arg(&fifo)
        .args(["--format", "json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let reader = std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            if tx.send(line.unwrap()).is_err() {
                break;
            }
        }
    });
    // The second file cannot be read yet (nobody writes the FIFO): the first file's
    // document must already be out.
    let mut seen = Vec::new();
    let streamed = loop {
        match rx.recv_timeout(Duration::from_secs(30)) {
            Ok(line) => {
                let done = line.contains("\"status\": 0");
                seen.push(line);
                if done {
                    break true;
                }
            }
            Err(_) => break false,
        }
    };
    std::fs::OpenOptions::new()
        .write(true)
        .open(&fifo)
        .unwrap()
        .write_all(EX1.as_bytes())
        .unwrap();
    assert!(
        streamed,
        "nothing printed before the second file was read: {seen:?}"
    );
    assert!(seen
        .iter()
        .any(|l| l.contains("\"file\": \"problems/feb2023_ex1.toml\"")));
    reader.join().unwrap();
    seen.extend(rx.try_iter());
    assert!(child.wait().unwrap().success());
    let doc: serde_json::Value = serde_json::from_str(&seen.join("\n")).unwrap();
    assert_eq!(doc["schema"], "solve-batch/1");
    assert_eq!(doc["runs"].as_array().unwrap().len(), 2);
}

// ------------------------------------------------------------ no non-finite number out

#[test]
fn a_non_finite_result_is_an_error_in_every_format_never_printed() {
    let dir = fresh("non_finite");
    // 29 Apr 2019 Ex. 5 with massless, inertia-free links: M(q) is singular and the
    // inertia-weighted pseudoinverse is not defined.
    let text = include_str!("../problems/apr2019_ex5.toml")
        .replace(
            "mass = 10, com = 0.5, inertia = \"10/12\"",
            "mass = 0, com = 0, inertia = 0",
        )
        .replace(
            "mass = 5, com = 0.5, inertia = \"5/12\"",
            "mass = 5, com = 0, inertia = 0",
        );
    let p = write(&dir.join("singular_m.toml"), &text);
    for format in ["table", "json", "markdown", "latex"] {
        let out = solve().arg(&p).args(["--format", format]).output().unwrap();
        let all = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(out.status.code(), Some(2), "{format}: {all}");
        assert!(all.contains("singular_m.toml"), "{all}");
        let words: Vec<&str> = all.split(|c: char| !c.is_alphanumeric()).collect();
        for word in ["NaN", "inf", "null"] {
            assert!(!words.contains(&word), "{format}: `{word}` in {all}");
        }
    }
}

/// Issue 11 items 11 and 13: an answers file is read like a problem file: its size is
/// limited and a byte that is not UTF-8 is named by line.
#[test]
fn an_answers_file_has_the_limits_and_messages_of_a_problem_file() {
    let dir = fresh("answers_limits");
    let big = answers(&dir, "big.toml", &format!("# {}\n", "x".repeat(600 * 1024)));
    grade(&big, Path::new("problems/feb2023_ex1.toml"))
        .code(2)
        .stderr(predicates::str::contains("limit"));
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, b"[kin]\nJ = 1\n# \xff\n").unwrap();
    grade(&bad, Path::new("problems/feb2023_ex1.toml"))
        .code(2)
        .stderr(predicates::str::contains(":3:"));
}
