//! The threads of a large model's derivation (issue 14): the sections of the
//! derivation and the solver's pipeline run on `--jobs` threads (the default: the
//! cores), `--jobs 1` on the calling thread alone; the output is the same, byte for
//! byte, in a single run and in a batch.
#![cfg(target_os = "linux")]

use std::io::Read;
use std::process::{Command, Stdio};
use std::time::Duration;

/// A planar 6R with symbolic parameters: thousands of terms in M, so the derivation's
/// sections are split.
const LARGE: &str = "bench/planar6r.toml";
/// A shipped model (a few terms per entry): stays on one thread.
const SMALL: &str = "problems/feb2021_ex1.toml";

/// Runs `solve args`; its standard output and the most threads it had at once (read
/// from /proc every 2 ms while it runs; the pool's threads live until the exit).
fn run_counting_threads(args: &[&str]) -> (String, usize) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_solve"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        stdout.read_to_string(&mut s).unwrap();
        s
    });
    let tasks = format!("/proc/{}/task", child.id());
    let mut most = 0;
    while child.try_wait().unwrap().is_none() {
        if let Ok(dir) = std::fs::read_dir(&tasks) {
            most = most.max(dir.count());
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(child.wait().unwrap().success(), "solve {args:?}");
    (reader.join().unwrap(), most)
}

/// `--jobs 1` derives the planar 6R on the main thread (beside it only the Ctrl-C
/// thread); `--jobs 2` adds a pool of two; the reports are identical.
#[test]
fn jobs_1_runs_the_derivation_on_one_thread_with_the_same_report() {
    let (one, one_threads) = run_counting_threads(&["--jobs", "1", LARGE]);
    let (two, two_threads) = run_counting_threads(&["--jobs", "2", LARGE]);
    assert!(one_threads <= 2, "{one_threads} threads with --jobs 1");
    assert!(
        two_threads >= one_threads + 2,
        "{two_threads} threads with --jobs 2"
    );
    assert!(one.contains("M(q)"), "{one}");
    assert!(
        one == two,
        "the reports differ between --jobs 1 and --jobs 2"
    );
}

/// A batch of a large and a small model: the same output with one and two jobs (the
/// large model's sections split inside the batch's pool), JSON included.
#[test]
fn a_batch_gives_the_same_output_on_one_and_two_jobs() {
    for format in ["table", "json", "latex"] {
        let args = |jobs| ["--jobs", jobs, "--format", format, LARGE, SMALL, LARGE];
        let (one, _) = run_counting_threads(&args("1"));
        let (two, _) = run_counting_threads(&args("2"));
        assert!(one.len() > 10_000, "{format}: {} bytes", one.len());
        assert!(
            one == two,
            "{format}: the batch output differs between 1 and 2 jobs"
        );
    }
}
