//! Issue 15, the documentation stays true: every `console` block of the README's tour is
//! run and its output compared byte for byte, and every link of README.md and docs/*.md
//! resolves inside the repository (files, and `#anchors` to headings of the target).

use std::path::{Component, Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The blocks ```` ```console ```` of a Markdown text: (command line, expected output).
fn console_blocks(text: &str) -> Vec<(String, String)> {
    text.split("```console\n")
        .skip(1)
        .map(|b| {
            let body = b.split("```").next().expect("a closed block");
            let (first, output) = body.split_once('\n').unwrap_or((body, ""));
            let command = first.strip_prefix("$ ").expect("a block starts with `$ `");
            (command.to_string(), output.to_string())
        })
        .collect()
}

/// Runs `solve ARGS [| head -n N | sed -n 'A,Bp']` without a shell: the arguments are
/// split on spaces, the filter is applied here.
fn run_tour(command: &str) -> String {
    let mut parts = command.split(" | ");
    let solve: Vec<&str> = parts.next().unwrap().split_whitespace().collect();
    assert_eq!(solve[0], "solve", "{command}");
    let out = Command::new(env!("CARGO_BIN_EXE_solve"))
        .current_dir(root())
        .args(&solve[1..])
        .env_remove("COLUMNS")
        .env_remove("CLICOLOR_FORCE")
        .output()
        .unwrap();
    assert!(out.status.code().is_some_and(|c| c <= 1), "{command}");
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let kept: Vec<&str> = match parts.next() {
        None => lines,
        Some(f) if f.starts_with("head -n ") => {
            let n: usize = f["head -n ".len()..].parse().unwrap();
            lines.into_iter().take(n).collect()
        }
        Some(f) if f.starts_with("sed -n '") => {
            let range = f.trim_start_matches("sed -n '").trim_end_matches("p'");
            let (a, b) = range.split_once(',').unwrap();
            let (a, b): (usize, usize) = (a.parse().unwrap(), b.parse().unwrap());
            lines.into_iter().skip(a - 1).take(b + 1 - a).collect()
        }
        Some(f) => panic!("unknown filter `{f}` in `{command}`"),
    };
    kept.iter().map(|l| format!("{l}\n")).collect()
}

#[test]
fn the_readme_tour_shows_real_output() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let blocks = console_blocks(&readme);
    assert!(blocks.len() >= 3, "the tour has three samples");
    let mut solvers = Vec::new();
    for (command, expected) in &blocks {
        let got = run_tour(command);
        assert_eq!(
            got, *expected,
            "README sample `{command}` is out of date; its output now is:\n{got}"
        );
        let file = command
            .split_whitespace()
            .find(|a| a.ends_with(".toml"))
            .unwrap();
        let text = std::fs::read_to_string(root().join(file)).unwrap();
        let t: toml::Table = text.parse().unwrap();
        solvers.push(t["solver"].as_str().unwrap().to_string());
    }
    solvers.sort();
    solvers.dedup();
    assert!(solvers.len() >= 3, "three solvers: {solvers:?}");
}

/// GitHub's anchor of a heading: lower case, spaces to `-`, other punctuation dropped.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

fn anchors(text: &str) -> Vec<String> {
    let mut fenced = false;
    let mut out = Vec::new();
    for line in text.lines() {
        if line.starts_with("```") {
            fenced = !fenced;
        } else if !fenced && line.starts_with('#') {
            out.push(slug(line.trim_start_matches('#')));
        }
    }
    out
}

/// The targets of `[text](target)` and `![alt](target)` outside code.
fn links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        // Inline code is not a link.
        let prose: String = line.split('`').step_by(2).collect::<Vec<_>>().join(" ");
        for (i, _) in prose.match_indices("](") {
            let rest = &prose[i + 2..];
            if let Some(end) = rest.find(')') {
                out.push(rest[..end].to_string());
            }
        }
    }
    out
}

/// Whether `path` (relative to `dir`) stays inside the repository.
fn inside(dir: &Path, target: &str) -> Option<PathBuf> {
    let mut p = dir.strip_prefix(root()).ok()?.to_path_buf();
    for c in Path::new(target).components() {
        match c {
            Component::Normal(n) => p.push(n),
            Component::CurDir => {}
            Component::ParentDir => {
                if !p.pop() {
                    return None;
                }
            }
            _ => return None,
        }
    }
    Some(root().join(p))
}

#[test]
fn every_link_of_the_docs_resolves_inside_the_repository() {
    let mut pages = vec![root().join("README.md")];
    for e in std::fs::read_dir(root().join("docs")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "md") {
            pages.push(p);
        }
    }
    let mut n = 0;
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap();
        for link in links(&text) {
            n += 1;
            let where_ = format!("{}: ({link})", page.display());
            assert!(
                !link.contains("://") && !link.starts_with("mailto:"),
                "{where_}: an outside link"
            );
            let (file, anchor) = link.split_once('#').unwrap_or((&link, ""));
            let target = if file.is_empty() {
                page.clone()
            } else {
                inside(page.parent().unwrap(), file)
                    .unwrap_or_else(|| panic!("{where_} leaves the repository"))
            };
            assert!(target.exists(), "{where_}: no such file");
            if !anchor.is_empty() {
                let t = std::fs::read_to_string(&target).unwrap();
                assert!(
                    anchors(&t).contains(&anchor.to_string()),
                    "{where_}: no such heading"
                );
            }
        }
    }
    assert!(n >= 5, "only {n} links checked");
    // The checker itself: an outside link, a missing file and a wrong anchor are caught.
    assert_eq!(
        links("see [x](../../etc/passwd) and `[y](z)`"),
        ["../../etc/passwd"]
    );
    assert!(inside(root(), "../../etc/passwd").is_none());
    assert_eq!(
        slug(" `redundancy` — acceleration-level, LQ"),
        "redundancy--acceleration-level-lq"
    );
}
