//! `solve`: wires the command line to the library and maps outcomes to exit codes
//! (0 solved and every check passed, 1 a check failed, 2 bad input or unsolvable).
//!
//! Files are handled one at a time: solved, checked, written (`--plot`, `--csv`),
//! rendered and printed before the next one is read, so that a batch never holds more
//! than one report. Whatever goes wrong with one file (bad input, an unsolvable
//! problem, a write error, a non-finite number, a panic) is reported with that file's
//! name and the others go on; the exit status is the worst one.

mod cli;
mod streams;

use clap::Parser;
use cli::{Cli, Format};
use serde_json::json;
use solve::check::{self, CheckRow};
use solve::error::InputError;
use solve::report::{self, files, json::Batch, RenderOptions, Report};
use std::cell::Cell;
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use streams::{Stop, Streams};

/// How one file ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// Solved (no `--check`).
    Solved,
    /// Every expectation passed.
    Passed,
    /// Some expectation failed.
    Failed,
    /// `--check --allow-no-expect` on a file without `[expect]`.
    Unchecked,
    /// Bad input, unsolvable, a write error or an internal error.
    Error,
}

impl Kind {
    fn status(self) -> u8 {
        match self {
            Kind::Failed => 1,
            Kind::Error => 2,
            Kind::Solved | Kind::Passed | Kind::Unchecked => 0,
        }
    }
}

/// What `--check` found for one file.
enum Checked {
    Rows(Vec<CheckRow>),
    /// The file has no `[expect]` block (allowed by `--allow-no-expect`).
    NoExpect,
}

/// The rendered result of one file.
enum Body {
    Text(String),
    Json(serde_json::Value),
}

/// Everything one file produced, ready to be written to the two streams.
struct FileOutput {
    kind: Kind,
    /// `wrote …` lines (standard error).
    messages: Vec<String>,
    error: Option<String>,
    body: Body,
}

/// The run's options and the state shared by its files.
struct Context<'a> {
    cli: &'a Cli,
    opts: RenderOptions,
    answers: Option<(String, toml::Table)>,
    guard: files::Guard,
    batch: Option<Batch>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    install_panic_hook();
    let mut streams = Streams::default();
    let status = match start(&cli, &mut streams) {
        Ok(status) => status,
        Err(Stop::Closed) => 0,
        Err(Stop::Failed) => 2,
    };
    ExitCode::from(if streams.stderr_failed {
        status.max(2)
    } else {
        status
    })
}

/// Checks the options, then runs every file.
fn start(cli: &Cli, streams: &mut Streams) -> Result<u8, Stop> {
    let answers = match cli.answers.as_deref().map(read_answers).transpose() {
        Ok(a) => a,
        Err(e) => {
            streams.err(&format!("error: {e}\n"))?;
            return Ok(2);
        }
    };
    if cli.csv.is_some() && cli.files.len() > 1 {
        streams.err("error: --csv writes one file: give a single problem file\n")?;
        return Ok(2);
    }
    let inputs: Vec<PathBuf> = cli.files.iter().chain(&cli.answers).cloned().collect();
    let mut ctx = Context {
        cli,
        opts: RenderOptions {
            digits: cli.digits as usize,
        },
        answers,
        guard: files::Guard::new(&inputs),
        batch: (cli.format == Format::Json && cli.files.len() > 1).then(Batch::default),
    };
    run_all(&mut ctx, streams)
}

/// Handles the files in order; returns the worst status. A closed output ends the run
/// with the worst status of the files handled so far.
fn run_all(ctx: &mut Context, streams: &mut Streams) -> Result<u8, Stop> {
    let mut worst = 0;
    let mut counts = [0usize; 5];
    for (i, file) in ctx.cli.files.iter().enumerate() {
        let out = process(ctx, file);
        worst = worst.max(out.kind.status());
        counts[out.kind as usize] += 1;
        match emit(ctx, streams, i, out) {
            Err(Stop::Closed) => return Ok(worst),
            other => other?,
        }
    }
    let end = match &ctx.batch {
        Some(b) => b.close().to_string(),
        None if ctx.cli.check && ctx.cli.files.len() > 1 => summary(&counts),
        None => String::new(),
    };
    match streams.out(&end) {
        Err(Stop::Closed) => Ok(worst),
        other => other.map(|()| worst),
    }
}

/// The batch summary line of `--check`.
fn summary(counts: &[usize; 5]) -> String {
    let n: usize = counts.iter().sum();
    let unchecked = match counts[Kind::Unchecked as usize] {
        0 => String::new(),
        k => format!(", {k} not checked (no [expect])"),
    };
    format!(
        "\n{n} files: {} passed, {} failed, {} could not be solved{unchecked}\n",
        counts[Kind::Passed as usize],
        counts[Kind::Failed as usize],
        counts[Kind::Error as usize],
    )
}

/// Writes one file's output to the two streams.
fn emit(ctx: &mut Context, streams: &mut Streams, i: usize, out: FileOutput) -> Result<(), Stop> {
    if ctx.batch.is_none() && ctx.cli.files.len() > 1 && i > 0 {
        streams.out("\n")?;
    }
    for m in &out.messages {
        streams.err(&format!("{m}\n"))?;
    }
    if let (Some(e), false) = (&out.error, ctx.batch.is_some()) {
        streams.err(&format!("error: {e}\n"))?;
    }
    match (out.body, &mut ctx.batch) {
        (Body::Text(t), _) => streams.out(&t),
        (Body::Json(mut doc), Some(batch)) => {
            doc["status"] = json!(out.kind.status());
            let open = if i == 0 { batch.open() } else { "" };
            streams.out(&format!("{open}{}", batch.run(&doc)))
        }
        (Body::Json(doc), None) => streams.out(&format!(
            "{}\n",
            serde_json::to_string_pretty(&doc).unwrap_or_default()
        )),
    }
}

thread_local! {
    /// Whether a panic now is caught by [`process`] (its message is then kept, not printed).
    static GUARDED: Cell<bool> = const { Cell::new(false) };
}

/// The message and place of the last caught panic.
static PANIC: Mutex<Option<String>> = Mutex::new(None);

/// Keeps the message of a panic inside [`process`] for its file's error; any other
/// panic is printed as usual.
fn install_panic_hook() {
    let default = panic::take_hook();
    panic::set_hook(Box::new(move |info| {
        if !GUARDED.with(Cell::get) {
            return default(info);
        }
        let payload = info.payload();
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "(no message)".into());
        let place = info
            .location()
            .map_or(String::new(), |l| format!(" at {}:{}", l.file(), l.line()));
        *PANIC.lock().unwrap_or_else(|e| e.into_inner()) = Some(format!("{message}{place}"));
    }));
}

/// Solves, checks, writes and renders one file; any failure, a panic included, becomes
/// that file's error.
fn process(ctx: &mut Context, file: &Path) -> FileOutput {
    let name = file.display().to_string();
    let mut messages = Vec::new();
    GUARDED.with(|g| g.set(true));
    let result = panic::catch_unwind(AssertUnwindSafe(|| solve_one(ctx, file, &mut messages)));
    GUARDED.with(|g| g.set(false));
    let error = match result {
        Ok(Ok((kind, body))) => {
            return FileOutput {
                kind,
                messages,
                error: None,
                body,
            }
        }
        Ok(Err(e)) => format!("{e:#}"),
        Err(_) => {
            let what = PANIC.lock().unwrap_or_else(|e| e.into_inner()).take();
            format!(
                "{name}: internal error: solve panicked: {}\n  hint: this is a bug in \
                 solve, not in the file; please report it with this problem file",
                what.unwrap_or_default()
            )
        }
    };
    let body = match ctx.cli.format {
        Format::Json => {
            Body::Json(json!({"schema": "solve-report/1", "file": name, "error": error}))
        }
        _ => Body::Text(String::new()),
    };
    FileOutput {
        kind: Kind::Error,
        messages,
        error: Some(error),
        body,
    }
}

/// The work of [`process`], with errors as values.
fn solve_one(
    ctx: &mut Context,
    file: &Path,
    messages: &mut Vec<String>,
) -> anyhow::Result<(Kind, Body)> {
    #[cfg(debug_assertions)]
    injected_panic(file);
    let (report, checked) = run_file(file, ctx.cli, ctx.answers.as_ref())?;
    write_outputs(ctx, file, &report, messages)?;
    let kind = match &checked {
        None => Kind::Solved,
        Some(Checked::NoExpect) => Kind::Unchecked,
        Some(Checked::Rows(rows)) if rows.iter().all(|r| r.pass) => Kind::Passed,
        Some(Checked::Rows(_)) => Kind::Failed,
    };
    Ok((kind, render(ctx, file, &report, checked.as_ref())))
}

/// Fault injection for the tests of panic containment, in debug builds only (release
/// builds have no such hook): solving a file whose name is the value of
/// `SOLVE_TEST_PANIC` panics, as a solver bug would.
#[cfg(debug_assertions)]
fn injected_panic(file: &Path) {
    let target = std::env::var_os("SOLVE_TEST_PANIC");
    if target.is_some() && file.file_name() == target.as_deref() {
        panic!("injected panic (SOLVE_TEST_PANIC)");
    }
}

/// The report (or its check) in the run's format.
fn render(ctx: &Context, file: &Path, r: &Report, checked: Option<&Checked>) -> Body {
    let file = file.display().to_string();
    match (ctx.cli.format, checked) {
        (Format::Json, _) => {
            let mut v = report::json::to_json(r);
            match checked {
                Some(Checked::Rows(rows)) => v["check"] = check_json(rows),
                Some(Checked::NoExpect) => v["check"] = json!({"checked": false, "rows": []}),
                None => {}
            }
            Body::Json(v)
        }
        (_, Some(Checked::Rows(rows))) => Body::Text(check_table(&file, r, rows)),
        (_, Some(Checked::NoExpect)) => Body::Text(format!(
            "{file}: {}\nnot checked: the file has no [expect] block\n",
            r.title
        )),
        (Format::Markdown, None) => Body::Text(report::markdown::render(r, &ctx.opts)),
        (Format::Latex, None) => Body::Text(report::latex::render(r, &ctx.opts)),
        (_, None) => Body::Text(report::table::render(r, &ctx.opts)),
    }
}

/// Writes the files `--plot` and `--csv` ask for, and nothing else; `messages`
/// receives a `wrote …` line per file written.
fn write_outputs(
    ctx: &mut Context,
    file: &Path,
    r: &Report,
    messages: &mut Vec<String>,
) -> anyhow::Result<()> {
    if ctx.cli.plot.is_none() && ctx.cli.csv.is_none() {
        return Ok(());
    }
    if r.series.is_empty() {
        anyhow::bail!(
            "{}: solver `{}` produces no time profiles to plot or tabulate",
            file.display(),
            r.solver
        );
    }
    let stem = file
        .file_stem()
        .map_or("problem".into(), |s| s.to_string_lossy());
    let mut planned = Vec::new();
    if let Some(dir) = &ctx.cli.plot {
        planned.extend(files::plot_files(dir, &stem, &r.series));
    }
    if let Some(path) = &ctx.cli.csv {
        planned.extend(files::csv_files(path, &r.series));
    }
    ctx.guard
        .write(&planned, &file.display().to_string(), messages)
        .map_err(anyhow::Error::msg)
}

/// Reads an answers file: its top level (or its `[expect]` table) holds the answers.
fn read_answers(path: &Path) -> Result<(String, toml::Table), InputError> {
    let file = path.display().to_string();
    let text = solve::problem::read_text(path, &file)?;
    let mut t: toml::Table =
        toml::from_str(&text).map_err(|e| solve::problem::syntax_error(&file, &text, &e))?;
    if t.len() == 1 {
        if let Some(toml::Value::Table(inner)) = t.remove("expect") {
            return Ok((file, inner));
        }
    }
    Ok((file, t))
}

/// Reads the problem file, refusing `-` with a hint (standard input is not read yet).
fn load(path: &Path) -> Result<solve::problem::Problem, InputError> {
    if path.as_os_str() == "-" {
        return Err(InputError {
            file: "-".into(),
            key: String::new(),
            position: None,
            message: "reading a problem from standard input (`-`) is not supported yet".into(),
            hint: Some("give the problem file's path (a file named `-` is `./-`)".into()),
        });
    }
    solve::problem::load(path)
}

/// The expectations `--check` compares with, read before solving so that a malformed
/// `[expect]` is reported as bad input even when the solver would fail.
fn expectations(
    problem: &solve::problem::Problem,
    cli: &Cli,
    answers: Option<&(String, toml::Table)>,
) -> Result<Option<(String, Vec<check::Expectation>)>, InputError> {
    let (file, table) = match (answers, &problem.doc.expect) {
        (Some((f, t)), _) => (f.clone(), t.clone()),
        (None, Some(t)) => (problem.file.clone(), t.clone()),
        (None, None) if cli.allow_no_expect => return Ok(None),
        (None, None) => {
            return Err(InputError {
                file: problem.file.clone(),
                key: "expect".into(),
                position: None,
                message: "there is nothing to check: the file has no [expect] block".into(),
                hint: Some(
                    "add an [expect] block, grade an answers file with --answers, or pass \
                     --allow-no-expect to solve such files unchecked"
                        .into(),
                ),
            })
        }
    };
    let exps = check::expectations(&table, &file)?;
    Ok(Some((file, exps)))
}

fn run_file(
    path: &Path,
    cli: &Cli,
    answers: Option<&(String, toml::Table)>,
) -> anyhow::Result<(Report, Option<Checked>)> {
    let problem = load(path)?;
    let exps = if cli.check {
        Some(expectations(&problem, cli, answers)?)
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
    if let Some(bad) = report::finite::first_non_finite(&report) {
        anyhow::bail!(
            "{}: internal error: the solver computed {bad}; nothing \
             is printed for this file rather than a wrong number\n  hint: inputs of extreme \
             magnitude (near 1e308 or 1e-308) overflow f64 arithmetic: give physical \
             values; if the values are physical, this is a bug in solve: please report it \
             with this problem file",
            problem.file
        );
    }
    let checked = match exps {
        None => None,
        Some(None) => Some(Checked::NoExpect),
        Some(Some((file, exps))) => {
            check::validate(&report, &exps, &file)?;
            Some(Checked::Rows(check::check(&report, &exps, 6)))
        }
    };
    Ok((report, checked))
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
            clip(&row.expected),
            clip(&row.computed),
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

/// A long cell of the check table cut to [`CELL_CHARS`] characters (the JSON rows keep
/// the whole text): a table of long vectors stays readable and quick to lay out.
fn clip(text: &str) -> String {
    let n = text.chars().count();
    if n <= CELL_CHARS {
        return text.to_string();
    }
    let head: String = text.chars().take(CELL_CHARS - 20).collect();
    format!("{head} … ({n} characters)")
}

/// Widest expected or computed cell of the `--check` table.
const CELL_CHARS: usize = 160;

fn check_json(rows: &[CheckRow]) -> serde_json::Value {
    json!({
        "passed": rows.iter().all(|r| r.pass),
        "rows": rows.iter().map(|r| json!({
            "path": r.path, "expected": r.expected, "computed": r.computed,
            "difference": r.difference, "pass": r.pass, "note": r.note,
        })).collect::<Vec<_>>(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_inside_process_is_caught_with_its_message() {
        install_panic_hook();
        GUARDED.with(|g| g.set(true));
        let r = panic::catch_unwind(|| panic!("boom {}", 42));
        GUARDED.with(|g| g.set(false));
        assert!(r.is_err());
        let what = PANIC.lock().unwrap().take().unwrap();
        assert!(what.starts_with("boom 42 at src/main.rs:"), "{what}");
    }
}
