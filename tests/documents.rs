//! Issue 15, the documents as their readers use them: the LaTeX of every shipped problem
//! file compiles with `pdflatex`, and the HTML page of every solver kind loads in headless
//! Chromium without a console message, with a screenshot kept under the build folder
//! (`target/tmp/documents/html/<file>.png`).
//!
//! Both tools are optional on a developer's machine (the test says it skipped them);
//! `.ci/run` installs them and sets `SOLVE_REQUIRE_TOOLS=1`, under which a missing tool
//! fails the test instead.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Mutex;

mod common;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The folder the documents and screenshots are kept in.
fn out_dir(kind: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("documents")
        .join(kind);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The tool's path, or `None` (after saying so) when it is missing and not required.
fn tool(name: &str) -> Option<PathBuf> {
    let found = std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join(name))
            .find(|p| p.is_file())
    });
    if found.is_none() {
        assert!(
            std::env::var_os("SOLVE_REQUIRE_TOOLS").is_none(),
            "{name} is required (SOLVE_REQUIRE_TOOLS) but not installed"
        );
        eprintln!("skipped: {name} is not installed");
    }
    found
}

fn solve(args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_solve"))
        .current_dir(root())
        .args(args)
        .output()
        .unwrap();
    assert!(
        matches!(out.status.code(), Some(0 | 1)),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn shipped() -> Vec<String> {
    let mut files: Vec<String> = std::fs::read_dir(root().join("problems"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    files.sort();
    files
}

/// Compiles `stem.tex` in `dir`; the log's tail on failure.
fn pdflatex(pdflatex: &Path, dir: &Path, stem: &str) -> Result<(), String> {
    let out = Command::new(pdflatex)
        .current_dir(dir)
        .args([
            "-interaction=nonstopmode",
            "-halt-on-error",
            "-no-shell-escape",
        ])
        .arg(format!("{stem}.tex"))
        .output()
        .unwrap();
    if out.status.success() && dir.join(format!("{stem}.pdf")).is_file() {
        return Ok(());
    }
    let log = String::from_utf8_lossy(&out.stdout);
    let tail: Vec<&str> = log.lines().rev().take(25).collect();
    Err(format!(
        "{stem}.tex does not compile:\n{}",
        tail.into_iter().rev().collect::<Vec<_>>().join("\n")
    ))
}

#[test]
fn the_latex_of_every_shipped_file_compiles_with_pdflatex() {
    let Some(tex) = tool("pdflatex") else { return };
    let dir = out_dir("latex");
    let mut jobs: Vec<(String, Vec<String>)> = shipped()
        .into_iter()
        .map(|s| {
            let args = vec![
                format!("problems/{s}.toml"),
                "--format".into(),
                "latex".into(),
            ];
            (s, args)
        })
        .collect();
    // The check as a document, and several files in one document.
    jobs.push((
        "check_feb2023_ex1".into(),
        ["--check", "--format", "latex", "problems/feb2023_ex1.toml"]
            .map(String::from)
            .to_vec(),
    ));
    jobs.push((
        "batch".into(),
        [
            "--format",
            "latex",
            "problems/feb2023_ex2.toml",
            "problems/feb2021_ex4.toml",
        ]
        .map(String::from)
        .to_vec(),
    ));
    for (stem, args) in &jobs {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let text = solve(&args).stdout;
        assert!(text.is_ascii(), "{stem}: the LaTeX is ASCII only");
        let text = String::from_utf8(text).unwrap();
        assert!(
            text.starts_with('%') && text.ends_with("\\end{document}\n"),
            "{stem}"
        );
        std::fs::write(dir.join(format!("{stem}.tex")), text).unwrap();
    }
    // Two compilers at a time (the machine has two cores).
    let queue = Mutex::new(jobs.iter().map(|(s, _)| s.clone()).collect::<Vec<_>>());
    let failures = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| loop {
                let Some(stem) = queue.lock().unwrap().pop() else {
                    break;
                };
                if let Err(e) = pdflatex(&tex, &dir, &stem) {
                    failures.lock().unwrap().push(e);
                }
            });
        }
    });
    let failures = failures.into_inner().unwrap();
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn a_latex_fragment_compiles_inside_a_document_of_ones_own() {
    let Some(tex) = tool("pdflatex") else { return };
    let dir = out_dir("latex-fragment");
    let body = solve(&[
        "--format",
        "latex",
        "--latex-fragment",
        "problems/feb2021_ex1.toml",
    ]);
    let body = String::from_utf8(body.stdout).unwrap();
    assert!(!body.contains("\\documentclass") && !body.contains("\\end{document}"));
    let doc = format!(
        "\\documentclass{{article}}\n\\usepackage{{amsmath,amssymb,longtable}}\n\
         \\begin{{document}}\n{body}\\end{{document}}\n"
    );
    std::fs::write(dir.join("fragment.tex"), doc).unwrap();
    pdflatex(&tex, &dir, "fragment").unwrap();
}

/// One shipped file per solver kind (the first in name order), by its `solver` key.
fn one_file_per_solver() -> Vec<(String, String)> {
    let mut seen: Vec<(String, String)> = Vec::new();
    for stem in shipped() {
        let text = std::fs::read_to_string(root().join(format!("problems/{stem}.toml"))).unwrap();
        let t: toml::Table = text.parse().unwrap();
        let solver = t["solver"].as_str().unwrap().to_string();
        if !seen.iter().any(|(s, _)| *s == solver) {
            seen.push((solver, stem));
        }
    }
    seen
}

/// Loads `page` in headless Chromium, writes a screenshot to `png`, and returns the
/// console messages it logged.
fn chromium(chromium: &Path, page: &Path, png: &Path) -> Vec<String> {
    let _ = std::fs::remove_file(png);
    let profile = page.with_extension("profile");
    let out = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--disable-extensions",
            "--enable-logging=stderr",
            "--v=0",
            "--window-size=1100,1500",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", png.display()))
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&profile);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success() && png.is_file(),
        "chromium failed on {}: {err}",
        page.display()
    );
    err.lines()
        .filter(|l| l.contains(":CONSOLE"))
        .map(String::from)
        .collect()
}

#[test]
fn the_html_page_of_every_solver_kind_loads_in_chromium_without_console_messages() {
    let Some(browser) = tool("chromium") else {
        return;
    };
    let dir = out_dir("html");
    // The detector sees console messages (else an empty list would prove nothing).
    let bad = dir.join("console-error.html");
    std::fs::write(
        &bad,
        "<!DOCTYPE html><html><body><script>console.error('boom')</script></body></html>",
    )
    .unwrap();
    let seen = chromium(&browser, &bad, &dir.join("console-error.png"));
    assert!(seen.iter().any(|l| l.contains("boom")), "{seen:?}");

    let kinds = one_file_per_solver();
    assert_eq!(kinds.len(), 10, "{kinds:?}");
    for (solver, stem) in kinds {
        let html = solve(&[&format!("problems/{stem}.toml"), "--format", "html"]).stdout;
        let html = String::from_utf8(html).unwrap();
        self_contained(&html, &stem);
        assert!(html.contains("<math"), "{stem}: MathML");
        let page = dir.join(format!("{stem}.html"));
        std::fs::write(&page, &html).unwrap();
        let png = dir.join(format!("{stem}.png"));
        let messages = chromium(&browser, &page, &png);
        assert!(messages.is_empty(), "{solver} ({stem}): {messages:#?}");
        assert!(
            std::fs::metadata(&png).unwrap().len() > 20_000,
            "{stem}: a blank screenshot?"
        );
    }
}

/// No script, no resource from elsewhere: every `src`/`href` is absent, the only URLs are
/// XML namespaces.
fn self_contained(html: &str, stem: &str) {
    assert!(!html.contains("<script"), "{stem}: no script");
    for attr in [" src=", " href=", "url(", "@import"] {
        assert!(!html.contains(attr), "{stem}: {attr} loads something");
    }
    for (i, _) in html.match_indices("http") {
        let before = &html[..i];
        assert!(
            before.ends_with("xmlns=\"") || before.ends_with("xmlns:xlink=\""),
            "{stem}: a URL at {i}"
        );
    }
}

#[test]
fn html_pages_hold_every_section_table_and_plot() {
    let r = common::json_report("problems/feb2023_ex2.toml");
    let html = String::from_utf8(solve(&["problems/feb2023_ex2.toml", "--format", "html"]).stdout)
        .unwrap();
    for s in r["sections"].as_array().unwrap() {
        assert!(html.contains(&format!("<section id=\"{}\">", s["id"].as_str().unwrap())));
        for i in s["items"].as_array().unwrap() {
            assert!(html.contains(&format!("data-path=\"{}\"", i["path"].as_str().unwrap())));
        }
        for t in s["tables"].as_array().unwrap() {
            assert!(html.contains(&format!("<caption>{}", t["title"].as_str().unwrap())));
        }
    }
    // The six plots of --plot, inline.
    assert_eq!(html.matches("<svg").count(), 6);
    assert!(html.starts_with("<!DOCTYPE html>") && html.ends_with("</html>\n"));
}
