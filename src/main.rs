//! `solve`: wires the command line to the library and maps outcomes to exit codes
//! (0 solved and every check passed, 1 a check failed, 2 bad input or unsolvable).

mod cli;

use clap::Parser;
use cli::{Cli, Format};
use serde_json::json;
use solve::check::{self, CheckRow};
use solve::error::InputError;
use solve::report::{self, RenderOptions, Report};
use std::path::Path;
use std::process::ExitCode;

/// What happened to one file.
enum Outcome {
    Solved(Box<Report>, Option<Vec<CheckRow>>),
    Failed(String),
}

impl Outcome {
    fn status(&self) -> u8 {
        match self {
            Outcome::Solved(_, Some(rows)) if rows.iter().any(|r| !r.pass) => 1,
            Outcome::Solved(..) => 0,
            Outcome::Failed(_) => 2,
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let opts = RenderOptions {
        digits: cli.digits as usize,
    };
    let answers = match &cli.answers {
        Some(path) => match read_answers(path) {
            Ok(a) => Some(a),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        },
        None => None,
    };
    if cli.csv.is_some() && cli.files.len() > 1 {
        eprintln!("error: --csv writes one file: give a single problem file");
        return ExitCode::from(2);
    }
    let mut outcomes = Vec::new();
    for file in &cli.files {
        let outcome = match run_file(file, cli.check, answers.as_ref())
            .and_then(|(r, rows)| write_outputs(&cli, file, &r).map(|()| (r, rows)))
        {
            Ok((r, rows)) => Outcome::Solved(Box::new(r), rows),
            Err(e) => Outcome::Failed(format!("{e:#}")),
        };
        outcomes.push((file.display().to_string(), outcome));
    }
    let status = outcomes.iter().map(|(_, o)| o.status()).max().unwrap_or(0);
    match cli.format {
        Format::Json => print_json(&outcomes),
        _ => print_text(&outcomes, cli.format, &opts, cli.check),
    }
    ExitCode::from(status)
}

/// Writes the files `--plot` and `--csv` ask for, and nothing else.
fn write_outputs(cli: &Cli, file: &Path, r: &Report) -> anyhow::Result<()> {
    use anyhow::Context;
    if cli.plot.is_none() && cli.csv.is_none() {
        return Ok(());
    }
    if r.series.is_empty() {
        anyhow::bail!(
            "{}: solver `{}` produces no time profiles to plot or tabulate",
            file.display(),
            r.solver
        );
    }
    if let Some(dir) = &cli.plot {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the plot folder {}", dir.display()))?;
        let stem = file
            .file_stem()
            .map_or("problem".into(), |s| s.to_string_lossy());
        for s in &r.series {
            let path = dir.join(format!("{stem}_{}.svg", s.id));
            std::fs::write(&path, report::plot::svg(s))
                .with_context(|| format!("cannot write {}", path.display()))?;
            eprintln!("wrote {}", path.display());
        }
    }
    if let Some(path) = &cli.csv {
        std::fs::write(path, report::plot::csv(&r.series))
            .with_context(|| format!("cannot write {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// Reads an answers file: its top level (or its `[expect]` table) holds the answers.
fn read_answers(path: &Path) -> Result<(String, toml::Table), InputError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| InputError {
        file: file.clone(),
        key: String::new(),
        position: None,
        message: format!("cannot read the answers file: {e}"),
        hint: None,
    })?;
    let mut t: toml::Table = toml::from_str(&text).map_err(|e| InputError {
        file: file.clone(),
        key: String::new(),
        position: e.span().map(|s| solve::problem::line_col(&text, s.start)),
        message: e.message().trim().to_string(),
        hint: None,
    })?;
    if t.len() == 1 {
        if let Some(toml::Value::Table(inner)) = t.remove("expect") {
            return Ok((file, inner));
        }
    }
    Ok((file, t))
}

fn run_file(
    path: &Path,
    check: bool,
    answers: Option<&(String, toml::Table)>,
) -> anyhow::Result<(Report, Option<Vec<CheckRow>>)> {
    let problem = solve::problem::load(path)?;
    // Expectations are read before solving so that a malformed [expect] is reported
    // as bad input even when the solver would fail.
    let exps = if check {
        let (file, table) = match answers {
            Some((f, t)) => (f.clone(), t.clone()),
            None => (
                problem.file.clone(),
                problem.doc.expect.clone().ok_or_else(|| InputError {
                    file: problem.file.clone(),
                    key: "expect".into(),
                    position: None,
                    message: "there is nothing to check: the file has no [expect] block".into(),
                    hint: Some(
                        "add an [expect] block, or grade an answers file with --answers".into(),
                    ),
                })?,
            ),
        };
        Some(check::expectations(&table, &file)?)
    } else {
        None
    };
    // Input errors name their file; an unsolvable problem (or any other failure) is
    // prefixed with it, so that a batch says which file could not be solved.
    let report = solve::solvers::solve(&problem).map_err(|e| {
        if e.downcast_ref::<InputError>().is_some() {
            e
        } else {
            e.context(problem.file.clone())
        }
    })?;
    let rows = exps.map(|e| check::check(&report, &e, 6));
    Ok((report, rows))
}

fn print_text(outcomes: &[(String, Outcome)], format: Format, opts: &RenderOptions, check: bool) {
    let many = outcomes.len() > 1;
    let (mut passed, mut failed, mut errors) = (0, 0, 0);
    for (i, (file, o)) in outcomes.iter().enumerate() {
        if many && i > 0 {
            println!();
        }
        match o {
            Outcome::Failed(msg) => {
                errors += 1;
                eprintln!("error: {msg}");
            }
            Outcome::Solved(r, Some(rows)) => {
                if rows.iter().all(|r| r.pass) {
                    passed += 1;
                } else {
                    failed += 1;
                }
                print!("{}", check_table(file, r, rows));
            }
            Outcome::Solved(r, None) => {
                let text = match format {
                    Format::Markdown => report::markdown::render(r, opts),
                    Format::Latex => report::latex::render(r, opts),
                    _ => report::table::render(r, opts),
                };
                print!("{text}");
            }
        }
    }
    if check && many {
        println!(
            "\n{} files: {passed} passed, {failed} failed, {errors} could not be solved",
            outcomes.len()
        );
    }
}

fn check_table(file: &str, r: &Report, rows: &[CheckRow]) -> String {
    use comfy_table::{presets, Table};
    let mut t = Table::new();
    t.load_preset(presets::UTF8_FULL_CONDENSED).set_header(vec![
        "result",
        "expected",
        "computed",
        "difference",
        "",
        "note",
    ]);
    for row in rows {
        t.add_row(vec![
            row.path.clone(),
            row.expected.clone(),
            row.computed.clone(),
            row.difference.map_or(String::new(), |d| format!("{d:.1e}")),
            if row.pass { "pass" } else { "FAIL" }.to_string(),
            row.note.clone().unwrap_or_default(),
        ]);
    }
    let n_fail = rows.iter().filter(|r| !r.pass).count();
    format!(
        "{file}: {}\n{t}\n{} checks: {} passed, {n_fail} failed\n",
        r.title,
        rows.len(),
        rows.len() - n_fail
    )
}

fn check_json(rows: &[CheckRow]) -> serde_json::Value {
    json!({
        "passed": rows.iter().all(|r| r.pass),
        "rows": rows.iter().map(|r| json!({
            "path": r.path, "expected": r.expected, "computed": r.computed,
            "difference": r.difference, "pass": r.pass, "note": r.note,
        })).collect::<Vec<_>>(),
    })
}

fn print_json(outcomes: &[(String, Outcome)]) {
    let doc = |file: &str, o: &Outcome| match o {
        Outcome::Solved(r, rows) => {
            let mut v = report::json::to_json(r);
            if let Some(rows) = rows {
                v["check"] = check_json(rows);
            }
            v
        }
        Outcome::Failed(msg) => json!({"schema": "solve-report/1", "file": file, "error": msg}),
    };
    let out = if outcomes.len() == 1 {
        let (file, o) = &outcomes[0];
        if let Outcome::Failed(msg) = o {
            eprintln!("error: {msg}");
        }
        doc(file, o)
    } else {
        json!({
            "schema": "solve-batch/1",
            "runs": outcomes.iter().map(|(f, o)| {
                let mut d = doc(f, o);
                d["status"] = json!(o.status());
                d
            }).collect::<Vec<_>>(),
        })
    };
    println!(
        "{}",
        serde_json::to_string_pretty(&out).expect("JSON values serialize")
    );
}
