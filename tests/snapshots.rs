//! Output is a contract: a snapshot of every shipped problem file in every output format
//! and under `--check` (stdout, stderr and exit status), committed under
//! `tests/snapshots/`. A change to a snapshot is a decision that its commit message names;
//! review one with `cargo insta review`, or accept all with `INSTA_UPDATE=always cargo test
//! --test snapshots` and read the diff.

mod common;

/// One run of the binary from the crate root, rendered as the text of a snapshot.
fn run(args: &[&str]) -> String {
    let out = common::solve()
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("the binary runs");
    format!(
        "exit: {}\n--- stdout\n{}--- stderr\n{}",
        out.status
            .code()
            .map_or("signal".to_string(), |c| c.to_string()),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

#[test]
fn every_shipped_file_in_every_format() {
    insta::glob!("../problems", "*.toml", |path| {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let file = format!("problems/{name}");
        for format in ["table", "json", "markdown", "latex"] {
            insta::assert_snapshot!(format, run(&[&file, "--format", format]));
        }
        insta::assert_snapshot!("check", run(&["--check", &file]));
    });
}
