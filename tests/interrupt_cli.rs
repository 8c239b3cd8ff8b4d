//! Ctrl-C (SIGINT) ends a long derivation (issue 14, bad input): `solve` on a 7R arm
//! with every parameter but the twists symbolic (a derivation of many seconds in the
//! debug build) gets SIGINT after about a second and must exit 130 within a few
//! seconds, naming the stage and how far it got; no progress lines into a pipe. In a
//! batch the files finished before are reported, no further file is started, and a
//! JSON batch stays one valid document.
#![cfg(unix)]

use std::io::Read;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const LONG: &str = "tests/fixtures/interrupt/symbolic7r.toml";
/// A shipped file that solves in milliseconds.
const QUICK: &str = "problems/apr2016_ex1.toml";

/// Time from the start to SIGINT (the signal thread is up long before).
const BEFORE: Duration = Duration::from_millis(1000);
/// The most the run may take after SIGINT (the derivation alone runs for > 10 s).
const AFTER: Duration = Duration::from_secs(5);

/// Starts `solve args`, sends SIGINT after [`BEFORE`], and returns the exit code, the
/// two streams and the time from the signal to the exit.
fn interrupted(args: &[&str]) -> (Option<i32>, String, String, Duration) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_solve"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Read both streams while the child runs (a full pipe would block it).
    let out = reader(child.stdout.take().unwrap());
    let err = reader(child.stderr.take().unwrap());
    std::thread::sleep(BEFORE);
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let sent = Instant::now();
    let status = wait(&mut child, sent);
    let took = sent.elapsed();
    (status, out.join().unwrap(), err.join().unwrap(), took)
}

/// A thread that reads all of a stream of the child.
fn reader(mut r: impl Read + Send + 'static) -> std::thread::JoinHandle<String> {
    std::thread::spawn(move || {
        let mut s = String::new();
        r.read_to_string(&mut s).unwrap();
        s
    })
}

/// Waits for the child at most 4 × [`AFTER`] (then kills it: the test fails on time).
fn wait(child: &mut Child, sent: Instant) -> Option<i32> {
    while sent.elapsed() < 4 * AFTER {
        if let Some(s) = child.try_wait().unwrap() {
            return s.code();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap().code()
}

#[test]
fn ctrl_c_ends_a_long_derivation_with_its_stage_and_exit_130() {
    let (code, out, err, took) = interrupted(&[LONG]);
    assert_eq!(code, Some(130), "stderr: {err}");
    assert!(took <= AFTER, "took {took:?} after SIGINT");
    assert!(
        err.contains(
            "interrupted (Ctrl-C) in the Lagrangian derivation stage at the kinematics and \
             the energies of the 7 links, after "
        ),
        "{err}"
    );
    assert!(
        !err.contains("hint:"),
        "nothing to change in the file: {err}"
    );
    assert!(
        !err.contains("% of the budget)"),
        "progress into a pipe: {err}"
    );
    assert!(out.is_empty(), "{out}");
}

#[test]
fn ctrl_c_in_a_batch_reports_the_finished_files_and_starts_no_other() {
    let (code, out, err, took) = interrupted(&["--jobs", "1", QUICK, LONG, QUICK]);
    assert_eq!(code, Some(130), "stderr: {err}");
    assert!(took <= AFTER, "took {took:?} after SIGINT");
    assert!(err.contains("Lagrangian derivation stage"), "{err}");
    assert!(
        err.contains("solve: interrupted (Ctrl-C): 2 of 3 files reported, the others not started"),
        "{err}"
    );
    assert!(
        out.contains("apr2016_ex1"),
        "the first file is reported: {out}"
    );
}

#[test]
fn an_interrupted_json_batch_is_one_valid_document() {
    let (code, out, err, _) = interrupted(&["--jobs", "1", "--format", "json", QUICK, LONG, QUICK]);
    assert_eq!(code, Some(130), "stderr: {err}");
    let doc: serde_json::Value =
        serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}\n{out}"));
    let runs = doc["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2, "{out}");
    assert!(
        runs[1].to_string().contains("interrupted (Ctrl-C)"),
        "{}",
        runs[1]
    );
}
