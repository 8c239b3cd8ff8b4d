//! `--files-from LIST`: the problem files of a batch named one per line in a file or
//! on standard input (`-`), read as the batch goes. Its output and exit status are
//! those of the same names on the command line; a line that names no readable file is
//! reported on its row and the batch goes on; blank lines and `#` comments are skipped.

mod common;
use common::{scratch_file, solve};
use std::process::Output;

const AREA: &str = "files_from";

/// Three light shipped files, in a fixed order.
const FILES: [&str; 3] = [
    "problems/feb2023_ex1.toml",
    "problems/sep2019_ex2.toml",
    "problems/apr2016_ex1.toml",
];

fn run(args: &[&str]) -> Output {
    solve().args(args).output().expect("solve runs")
}

/// `solve ARGS --files-from -` with `list` on standard input.
fn run_stdin(args: &[&str], list: &str) -> Output {
    solve()
        .args(args)
        .args(["--files-from", "-"])
        .write_stdin(list)
        .output()
        .expect("solve runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The command-line form and the list form of one batch give the same streams and status.
fn assert_same(on_line: &Output, listed: &Output) {
    assert_eq!(text(&listed.stdout), text(&on_line.stdout));
    assert_eq!(text(&listed.stderr), text(&on_line.stderr));
    assert_eq!(listed.status.code(), on_line.status.code());
}

#[test]
fn a_list_file_gives_the_output_of_the_names_on_the_command_line() {
    let list = scratch_file(AREA, "three.txt", &(FILES.join("\n") + "\n"));
    for format in ["table", "json", "markdown"] {
        let mut line = vec!["--check", "--jobs", "2", "--format", format];
        line.extend(FILES);
        let on_line = run(&line);
        assert_eq!(on_line.status.code(), Some(0), "{}", text(&on_line.stderr));
        let listed = run(&[
            "--check",
            "--jobs",
            "2",
            "--format",
            format,
            "--files-from",
            list.to_str().unwrap(),
        ]);
        assert_same(&on_line, &listed);
    }
}

#[test]
fn a_list_on_standard_input_is_read_the_same_way() {
    let mut line = vec!["--check"];
    line.extend(FILES);
    let on_line = run(&line);
    let listed = run_stdin(&["--check"], &FILES.join("\n"));
    assert_same(&on_line, &listed);
}

#[test]
fn blank_lines_comments_and_crlf_line_ends_are_skipped() {
    let list = format!(
        "# the light files\n\n{}\r\n   \n  # indented comment\n{}\n{}",
        FILES[0], FILES[1], FILES[2]
    );
    let mut line = vec!["--check"];
    line.extend(FILES);
    assert_same(&run(&line), &run_stdin(&["--check"], &list));
}

#[test]
fn a_missing_file_in_the_list_is_reported_on_its_row_and_the_batch_goes_on() {
    let missing = "problems/no_such_problem.toml";
    let names = [FILES[0], missing, FILES[1]];
    let mut line = vec!["--check"];
    line.extend(names);
    let on_line = run(&line);
    assert_eq!(on_line.status.code(), Some(2));
    let listed = run_stdin(&["--check"], &names.join("\n"));
    assert_same(&on_line, &listed);
    let out = text(&listed.stdout);
    assert!(
        out.contains("feb2023_ex1") && out.contains("sep2019_ex2"),
        "{out}"
    );
    assert!(
        out.contains("3 files: 2 passed, 0 failed, 1 could not be solved"),
        "{out}"
    );
    assert!(
        text(&listed.stderr).contains(missing),
        "{}",
        text(&listed.stderr)
    );
}

#[test]
fn a_failed_check_makes_the_status_1_as_in_a_batch_of_names() {
    let wrong = "[weights]\nW = [[3, 2, 1], [2, 2, 1], [1, 1, 2]]\n";
    let answers = scratch_file(AREA, "wrong.toml", wrong);
    let probe = run(&["--check", "--answers", answers.to_str().unwrap(), FILES[0]]);
    assert_eq!(probe.status.code(), Some(1), "{}", text(&probe.stderr));
    let list = scratch_file(AREA, "one.txt", &format!("{}\n{}\n", FILES[0], FILES[0]));
    let args = ["--check", "--answers", answers.to_str().unwrap()];
    let mut line = args.to_vec();
    line.extend([FILES[0], FILES[0]]);
    let mut listed = args.to_vec();
    listed.extend(["--files-from", list.to_str().unwrap()]);
    assert_same(&run(&line), &run(&listed));
}

#[test]
fn a_dash_in_the_list_is_an_error_of_its_row() {
    let out = run_stdin(&["--check"], &format!("{}\n-\n", FILES[0]));
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("<stdin>: line 2: `-` (standard input) cannot be listed"),
        "{err}"
    );
    assert!(
        text(&out.stdout).contains("2 files: 1 passed, 0 failed, 1 could not be solved"),
        "{}",
        text(&out.stdout)
    );
}

#[test]
fn an_empty_list_is_a_batch_of_no_files() {
    let out = run_stdin(&["--check"], "\n# nothing to do\n");
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout).contains("0 files: 0 passed, 0 failed, 0 could not be solved"),
        "{}",
        text(&out.stdout)
    );
    let out = run_stdin(&["--format", "json"], "");
    assert_eq!(out.status.code(), Some(0));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(doc["schema"], "solve-batch/1");
    assert_eq!(doc["runs"].as_array().map(Vec::len), Some(0));
}

#[test]
fn a_list_of_one_file_is_a_batch() {
    let out = run_stdin(&["--format", "json"], FILES[0]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(doc["schema"], "solve-batch/1");
    assert_eq!(doc["runs"].as_array().map(Vec::len), Some(1));
}

#[test]
fn a_missing_list_and_conflicting_options_are_bad_input() {
    let out = run(&["--check", "--files-from", "no/such/list.txt"]);
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("no/such/list.txt: --files-from: cannot read the list"),
        "{err}"
    );
    assert!(out.stdout.is_empty());
    let list = scratch_file(AREA, "conflict.txt", FILES[0]);
    let l = list.to_str().unwrap();
    let out = run(&["--files-from", l, FILES[1]]);
    assert_eq!(out.status.code(), Some(2), "names and a list together");
    let out = run(&["--files-from", l, "--plot", "out_dir_never_written"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("not --files-from"),
        "{}",
        text(&out.stderr)
    );
    assert!(!std::path::Path::new("out_dir_never_written").exists());
}
