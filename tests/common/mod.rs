//! Helpers shared by the CLI test files: the binary under test and scratch files.
#![allow(dead_code)] // each test file uses the helpers it needs

use assert_cmd::Command;
use std::path::PathBuf;

/// The `solve` binary of this build.
pub fn solve() -> Command {
    Command::cargo_bin("solve").expect("the binary is built")
}

/// A scratch folder `CARGO_TARGET_TMPDIR/<area>`, created if needed.
pub fn scratch_dir(area: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(area);
    std::fs::create_dir_all(&dir).expect("the scratch folder can be created");
    dir
}

/// Writes `text` to `<scratch_dir(area)>/<name>` and returns the path.
pub fn scratch_file(area: &str, name: &str, text: &str) -> PathBuf {
    let p = scratch_dir(area).join(name);
    std::fs::write(&p, text).expect("the scratch file can be written");
    p
}

/// Runs `solve FILE --format json`, requires success and returns the parsed document.
pub fn json_report(file: &str) -> serde_json::Value {
    let out = solve()
        .args([file, "--format", "json"])
        .output()
        .expect("the binary runs");
    assert!(
        out.status.success(),
        "{file}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("the output is JSON")
}

/// The JSON item at `section.key` of a report document.
pub fn json_item<'a>(v: &'a serde_json::Value, path: &str) -> &'a serde_json::Value {
    v["sections"]
        .as_array()
        .expect("sections is an array")
        .iter()
        .flat_map(|s| s["items"].as_array().expect("items is an array"))
        .find(|i| i["path"] == path)
        .unwrap_or_else(|| panic!("{path} missing"))
}

/// Writes `text` to the scratch file `<area>/<name>`, runs `solve` on it, requires exit
/// status 2 and a message free of NaN, infinities and panics, and returns stderr.
pub fn fails_with_2(area: &str, name: &str, text: &str) -> String {
    let f = scratch_file(area, name, text);
    let out = solve()
        .arg(&f)
        .timeout(std::time::Duration::from_secs(60))
        .output()
        .expect("the binary runs");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{name}: {err}");
    assert!(
        !err.contains("NaN") && !err.contains("inf ") && !err.contains("panick"),
        "{name}: {err}"
    );
    err
}

/// The numbers of the JSON item at `path` (a scalar, a vector or a matrix, flattened by
/// rows).
pub fn json_numbers(v: &serde_json::Value, path: &str) -> Vec<f64> {
    fn flat(x: &serde_json::Value, out: &mut Vec<f64>) {
        match x {
            serde_json::Value::Array(a) => a.iter().for_each(|y| flat(y, out)),
            y => out.push(y.as_f64().unwrap_or_else(|| panic!("not a number: {y}"))),
        }
    }
    let mut out = Vec::new();
    flat(&json_item(v, path)["value"], &mut out);
    out
}
