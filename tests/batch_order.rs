//! A file's report does not depend on the files solved before it in one process.
//!
//! Symbols are interned process-wide, so in a batch their ids follow the order in which
//! the earlier files named them; anything printed in id order would then differ between
//! `solve A B` and `solve B A`. The linear_system files (their numeric-instance values
//! listed the symbols by id until this test) are solved forward and reversed in one
//! process (`--jobs 1`) and each file's block of the table output must be identical.

mod common;
use common::solve;

/// The shipped files of one solver, sorted by name.
fn files_of(solver: &str) -> Vec<String> {
    let mut out: Vec<String> = std::fs::read_dir("problems")
        .expect("problems/ is readable")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .filter(|p| {
            let text = std::fs::read_to_string(p).unwrap_or_default();
            text.contains(&format!("solver = \"{solver}\""))
        })
        .map(|p| p.display().to_string())
        .collect();
    out.sort();
    out
}

/// Each file's block of a table batch: from its title line (the line before
/// `solver: … · file: PATH`) to the next file's title line.
fn blocks(output: &str) -> Vec<(String, String)> {
    let lines: Vec<&str> = output.lines().collect();
    let starts: Vec<(usize, String)> = lines
        .iter()
        .enumerate()
        .filter_map(|(i, l)| {
            let file = l.strip_prefix("solver: ")?.split(" · file: ").nth(1)?;
            let file = file.split(' ').next()?;
            Some((i.saturating_sub(1), file.to_string()))
        })
        .collect();
    let mut out = Vec::new();
    for (k, (start, file)) in starts.iter().enumerate() {
        let end = starts.get(k + 1).map_or(lines.len(), |s| s.0);
        out.push((
            file.clone(),
            lines[*start..end].join("\n").trim().to_string(),
        ));
    }
    out.sort();
    out
}

fn batch(files: &[String]) -> String {
    let out = solve()
        .args(["--jobs", "1"])
        .args(files)
        .output()
        .expect("solve runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("UTF-8 output")
}

#[test]
fn a_files_report_does_not_depend_on_the_files_before_it() {
    let files = files_of("linear_system");
    assert!(files.len() >= 8, "the linear_system files are found");
    let reversed: Vec<String> = files.iter().rev().cloned().collect();
    let forward = blocks(&batch(&files));
    let backward = blocks(&batch(&reversed));
    assert_eq!(forward.len(), files.len(), "one block per file");
    for ((f, a), (g, b)) in forward.iter().zip(&backward) {
        assert_eq!(f, g);
        assert_eq!(a, b, "{f}: its report differs with the batch order");
    }
}
