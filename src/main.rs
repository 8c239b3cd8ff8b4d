//! `solve`: wires the command line to the library and maps outcomes to exit codes
//! (0 solved and every check passed, 1 a check failed, 2 bad input or unsolvable).
//!
//! Files are solved, checked and rendered in parallel (`--jobs N` threads, see
//! [`ordered`]) and written (`--plot`, `--csv`, the two streams) one at a time in the
//! order of the arguments, each file's output dropped once written, so that a batch
//! holds a few reports at most whatever its length. Whatever goes wrong with one file
//! (bad input, an unsolvable problem, a write error, a non-finite number, a panic) is
//! reported with that file's name and the others go on; the exit status is the worst
//! one.

mod cli;
mod commands;
mod file_list;
mod grade;
mod ordered;
mod progress;
mod streams;
mod templates;

use clap::Parser;
use cli::{Cli, Format};
use serde_json::json;
use solve::check::{self, CheckRow};
use solve::error::InputError;
use solve::report::{self, checks, files, json::Batch, RenderOptions, Report};
use std::borrow::Cow;
use std::cell::{Cell, RefCell};
use std::io::IsTerminal;
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use streams::{Stop, Streams};

/// The allocator: a report is built from many small short-lived allocations (exact
/// numbers, expression terms, strings), which mimalloc serves faster than the system's.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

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
    /// A part of a LaTeX or HTML document; `title` names the document when it is the
    /// first part.
    Document {
        title: String,
        text: String,
    },
}

/// Everything one file produced, ready to be written to the two streams.
struct FileOutput {
    kind: Kind,
    /// `wrote …` lines (standard error).
    messages: Vec<String>,
    error: Option<String>,
    body: Body,
    /// The files `--plot` and `--csv` write, rendered by the worker and written in the
    /// order of the arguments (so that which file wins a clash does not depend on
    /// timing).
    planned: Vec<files::OutputFile>,
}

/// The run's options, shared by the workers.
struct Context<'a> {
    cli: &'a Cli,
    opts: RenderOptions,
    answers: Option<(String, toml::Table)>,
    /// How the `--check` table is laid out on this output.
    style: checks::Style,
    /// Whether the run is a batch (several files, or a `--files-from` list).
    batch: bool,
}

/// A problem file of the batch: its path, or why a line of a `--files-from` list names
/// none.
type Name<'a> = Result<Cow<'a, Path>, String>;

/// What the writing of the outputs (in argument order, on one thread) keeps.
struct Emitter {
    guard: files::Guard,
    batch: Option<Batch>,
    /// A LaTeX or HTML document whose head has been written (its end is due).
    document_open: bool,
    worst: u8,
    counts: [usize; 5],
}

fn main() -> ExitCode {
    let args = std::env::args_os().collect();
    commit_later_arenas_eagerly();
    let cli = Cli::parse_from(cli::protect_files(args));
    release_freed_memory();
    install_panic_hook();
    interrupt_on_ctrl_c();
    solve::symbolic::set_progress_lines(std::io::stderr().is_terminal() && !cli.quiet);
    let mut streams = Streams::default();
    let run = match &cli.command {
        Some(command) => commands::run(command, &mut streams),
        None => start(&cli, &mut streams),
    };
    let status = match run {
        Ok(status) => status,
        Err(Stop::Closed) => 0,
        Err(Stop::Failed) => 2,
    };
    let status = if solve::symbolic::interrupt::requested() {
        solve::symbolic::interrupt::STATUS
    } else {
        status
    };
    ExitCode::from(if streams.stderr_failed {
        status.max(2)
    } else {
        status
    })
}

/// Memory beyond the allocator's first arena is committed whole when reserved, in
/// transparent huge pages where the system grants them. The first arena (64 MiB, the
/// `MI_DEFAULT_ARENA_RESERVE` of `.cargo/config.toml`), reserved by the first
/// allocation, stays committed page by page as used: a batch of any length fits in it
/// and keeps its small peak. A model that needs hundreds of MB (a 7R arm: about 375 MB)
/// then takes its memory in 2 MiB pages instead of 4 KiB faults: about 97 000 page
/// faults fewer, a fifth of its CPU.
fn commit_later_arenas_eagerly() {
    extern "C" {
        /// mimalloc's `void mi_option_set(mi_option_t option, long value)`.
        fn mi_option_set(option: i32, value: std::ffi::c_long);
    }
    /// `mi_option_arena_eager_commit` in mimalloc's `mi_option_t` (v2).
    const ARENA_EAGER_COMMIT: i32 = 4;
    // SAFETY: mimalloc, the global allocator (linked by the `mimalloc` crate), exports
    // `mi_option_set`; options may be set at any time and are read when an arena is
    // reserved.
    unsafe { mi_option_set(ARENA_EAGER_COMMIT, 1) }
}

/// Returns the memory freed so far to the system. The parse of the command line copies
/// every argument a few times (clap's raw and parsed values: about 350 bytes per name
/// beyond the name that stays) and frees the copies when it ends, but mimalloc keeps
/// the freed pages for the main thread, while a batch builds its reports on the worker
/// threads: 10 000 names on the command line would add about 3.5 MB to the batch's
/// peak.
fn release_freed_memory() {
    extern "C" {
        /// mimalloc's `void mi_collect(bool force)`.
        fn mi_collect(force: bool);
    }
    // SAFETY: mimalloc, the global allocator (linked by the `mimalloc` crate), exports
    // `mi_collect`; it only returns free pages, whatever the state of the heap.
    unsafe { mi_collect(true) }
}

/// How long a stage that does not check the interrupt flag may run on after Ctrl-C
/// before the process exits anyway.
const INTERRUPT_GRACE: std::time::Duration = std::time::Duration::from_secs(3);

/// Ctrl-C (SIGINT): a thread receives it and requests the stop ([`solve::symbolic::interrupt`]):
/// the symbolic stages end with an error naming the stage, a batch starts no further
/// file, and the run exits 130; a stage that does not check the flag is ended after
/// [`INTERRUPT_GRACE`].
#[cfg(unix)]
fn interrupt_on_ctrl_c() {
    use signal_hook::{consts::SIGINT, iterator::Signals};
    let Ok(mut signals) = Signals::new([SIGINT]) else {
        return; // no handler: Ctrl-C ends the process as by default
    };
    let _ = std::thread::Builder::new().spawn(move || {
        if signals.forever().next().is_some() {
            solve::symbolic::interrupt::request();
            std::thread::sleep(INTERRUPT_GRACE);
            eprintln!(
                "solve: interrupted (Ctrl-C): the running stage did not stop within {} s",
                INTERRUPT_GRACE.as_secs()
            );
            std::process::exit(solve::symbolic::interrupt::STATUS.into());
        }
    });
}

#[cfg(not(unix))]
fn interrupt_on_ctrl_c() {}

/// Checks the options, then runs every file.
fn start(cli: &Cli, streams: &mut Streams) -> Result<u8, Stop> {
    let answers = match cli.answers.as_deref().map(read_answers).transpose() {
        Ok(a) => a,
        Err(e) => {
            streams.err(&format!("error: {e}\n"))?;
            return Ok(2);
        }
    };
    if let Some(e) = option_error(cli) {
        streams.err(&format!("error: {e}\n"))?;
        return Ok(2);
    }
    solve::symbolic::set_trig_form(cli.trig.into());
    solve::report::set_printed(printed_notations(cli));
    // A file's parallel sections use --jobs threads; one file's results are left to exit.
    solve::symbolic::process::set_threads(cli::jobs(cli.jobs));
    solve::symbolic::process::set_single_run(cli.files_from.is_none() && cli.files.len() == 1);
    // Only a run that writes files needs its inputs resolved (a stat of every file).
    let writes = cli.plot.is_some() || cli.csv.is_some();
    let inputs: Vec<PathBuf> = cli
        .files
        .iter()
        .chain(&cli.answers)
        .filter(|p| writes && !is_stdin(p))
        .cloned()
        .collect();
    let ctx = Context {
        cli,
        opts: RenderOptions {
            digits: cli.digits as usize,
        },
        answers,
        style: checks::Style {
            width: streams::width(),
            colour: streams::colour(),
        },
        batch: cli.files_from.is_some() || cli.files.len() > 1,
    };
    let mut emitter = Emitter {
        guard: files::Guard::new(&inputs),
        batch: (cli.format == Format::Json && ctx.batch).then(Batch::default),
        document_open: false,
        worst: 0,
        counts: [0; 5],
    };
    run_all(&ctx, &mut emitter, streams)
}

/// The notations of expressions the run prints: a table's text, LaTeX's LaTeX; JSON and
/// HTML (its MathML falls back on the infix and the text) all three; `--check` also the
/// infix, which it compares, and the text, which its table shows in every format.
fn printed_notations(cli: &Cli) -> report::NotationSet {
    let set = match cli.format {
        Format::Table | Format::Markdown => report::NotationSet::TEXT,
        Format::Latex => report::NotationSet::LATEX,
        Format::Json | Format::Html => report::NotationSet::ALL,
    };
    report::NotationSet {
        text: set.text || cli.check,
        infix: set.infix || cli.check,
        latex: set.latex,
    }
}

/// Options that cannot go together, or with these files.
fn option_error(cli: &Cli) -> Option<&'static str> {
    if cli.csv.is_some() && cli.files.len() > 1 {
        return Some("--csv writes one file: give a single problem file");
    }
    if cli.files_from.is_some() && (cli.csv.is_some() || cli.plot.is_some()) {
        return Some(
            "--plot and --csv take the problem files on the command line, not --files-from",
        );
    }
    if cli.files.iter().filter(|p| is_stdin(p)).count() > 1 {
        return Some("standard input (`-`) holds one problem file: give `-` once");
    }
    if cli.latex_fragment && cli.format != Format::Latex {
        return Some("--latex-fragment goes with --format latex");
    }
    None
}

/// `-`: the problem file is read from standard input.
fn is_stdin(p: &Path) -> bool {
    p.as_os_str() == "-"
}

/// The name standard input goes by in messages and reports.
const STDIN_NAME: &str = "<stdin>";

/// Handles the files of the command line or of the `--files-from` list (read as the
/// batch goes); returns the worst status.
fn run_all(ctx: &Context, em: &mut Emitter, streams: &mut Streams) -> Result<u8, Stop> {
    let Some(list) = &ctx.cli.files_from else {
        let files = &ctx.cli.files;
        let names = files.iter().map(|p| Ok(Cow::Borrowed(p.as_path())));
        return run_names(ctx, em, streams, names, Some(files.len()));
    };
    match file_list::FileList::open(list) {
        Ok(list) => run_names(ctx, em, streams, list.map(|e| e.map(Cow::Owned)), None),
        Err(e) => {
            streams.err(&format!("error: {e}\n"))?;
            Ok(2)
        }
    }
}

/// Handles the files (in parallel, written in order; `n` of them when known); returns
/// the worst status. A closed output ends the run with the worst status of the files
/// written so far.
/// What closes the output of a run: the batch document's end (or its empty form), the
/// end of a single document, or the `--check` summary of a text batch.
fn run_end(ctx: &Context, em: &Emitter) -> String {
    let none = em.counts.iter().sum::<usize>() == 0;
    match &em.batch {
        _ if ctx.cli.quiet => String::new(),
        Some(b) if none => b.empty().to_string(),
        Some(b) => b.close().to_string(),
        None if em.document_open => document_end(ctx.cli.format, ctx.cli.latex_fragment),
        None if ctx.cli.check && ctx.batch && is_text(ctx.cli.format) => summary(&em.counts),
        None => String::new(),
    }
}

fn run_names<'a>(
    ctx: &Context,
    em: &mut Emitter,
    streams: &mut Streams,
    names: impl Iterator<Item = Name<'a>> + Send,
    n: Option<usize>,
) -> Result<u8, Stop> {
    let bar = ctx.cli.format != Format::Json && !ctx.cli.quiet && ctx.batch;
    streams.progress = bar.then(|| match n {
        Some(n) => progress::Bar::new(n as u64, "files"),
        None => progress::Bar::open_ended("files"),
    });
    let run = ordered::run_stream(
        names,
        cli::jobs(ctx.cli.jobs),
        // After Ctrl-C no file is started (None) and none is reported.
        |_, name| {
            (!solve::symbolic::interrupt::requested()).then(|| match name {
                Ok(file) => process(ctx, file),
                Err(e) => failed(ctx, list_name(ctx), Vec::new(), e.clone()),
            })
        },
        |i, name, out| {
            let Some(out) = out else { return Ok(()) };
            let out = match &name {
                Ok(file) => write_planned(ctx, em, file, out),
                Err(_) => out,
            };
            em.worst = em.worst.max(out.kind.status());
            em.counts[out.kind as usize] += 1;
            emit(ctx, em, streams, i, out)?;
            streams.tick();
            Ok(())
        },
    );
    streams.finish_progress();
    match run {
        Err(Stop::Closed) => return Ok(em.worst),
        other => other?,
    }
    let end = run_end(ctx, em);
    if solve::symbolic::interrupt::requested() && ctx.batch {
        let done: usize = em.counts.iter().sum();
        let of = n.map(|n| format!(" of {n}")).unwrap_or_default();
        streams.err(&format!(
            "solve: interrupted (Ctrl-C): {done}{of} files reported, the others not started\n"
        ))?;
    }
    match streams.out(&end) {
        Err(Stop::Closed) => Ok(em.worst),
        other => other.map(|()| em.worst),
    }
}

/// The `--files-from` list, which names the error of a line that names no file.
fn list_name<'c>(ctx: &'c Context) -> &'c Path {
    ctx.cli.files_from.as_deref().unwrap_or(Path::new("-"))
}

/// Writes the files `--plot` and `--csv` planned for one problem file (in argument
/// order); a refused or failed write makes that file an error.
fn write_planned(ctx: &Context, em: &mut Emitter, file: &Path, mut out: FileOutput) -> FileOutput {
    if out.planned.is_empty() {
        return out;
    }
    let name = file.display().to_string();
    match em.guard.write(&out.planned, &name, &mut out.messages) {
        Ok(()) => out,
        Err(e) => failed(ctx, file, out.messages, e),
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

/// Whether a format is text for the terminal (not a JSON, LaTeX or HTML document).
fn is_text(f: Format) -> bool {
    matches!(f, Format::Table | Format::Markdown)
}

/// The head of a LaTeX or HTML document (none for a LaTeX fragment).
fn document_head(ctx: &Context, first: &str) -> String {
    let title = match &ctx.cli.files_from {
        Some(list) => format!("solve: the problem files of {}", list.display()),
        None if ctx.batch => format!("solve: {} problem files", ctx.cli.files.len()),
        None => first.to_string(),
    };
    match ctx.cli.format {
        Format::Latex if !ctx.cli.latex_fragment => report::latex::preamble(&title),
        Format::Html => report::html::head(&title),
        _ => String::new(),
    }
}

fn document_end(format: Format, fragment: bool) -> String {
    match format {
        Format::Latex if !fragment => report::latex::END.into(),
        Format::Html => report::html::END.into(),
        _ => String::new(),
    }
}

/// Writes one file's output to the two streams (nothing but errors under `--quiet`).
fn emit(
    ctx: &Context,
    em: &mut Emitter,
    streams: &mut Streams,
    i: usize,
    out: FileOutput,
) -> Result<(), Stop> {
    let quiet = ctx.cli.quiet;
    if !quiet && is_text(ctx.cli.format) && ctx.batch && i > 0 {
        streams.out("\n")?;
    }
    for m in out.messages.iter().filter(|_| !quiet) {
        streams.err(&format!("{m}\n"))?;
    }
    if let (Some(e), false) = (&out.error, em.batch.is_some()) {
        streams.err(&format!("error: {e}\n"))?;
    }
    if quiet {
        return Ok(());
    }
    match (out.body, &mut em.batch) {
        (Body::Text(t), _) if t.is_empty() => Ok(()),
        (Body::Document { title, text }, _) => {
            let head = if em.document_open {
                String::new()
            } else {
                document_head(ctx, &title)
            };
            em.document_open = true;
            streams.out(&format!("{head}{text}"))
        }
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
    /// The message and place of the last caught panic on this thread (each worker
    /// keeps its own, so that two panics at once do not swap messages).
    static PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
}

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
        PANIC.with(|p| *p.borrow_mut() = Some(format!("{message}{place}")));
    }));
}

/// Solves, checks, writes and renders one file; any failure, a panic included, becomes
/// that file's error.
fn process(ctx: &Context, file: &Path) -> FileOutput {
    let error = match guarded(|| solve_one(ctx, file)) {
        Ok(Ok(out)) => return out,
        Ok(Err(e)) => format!("{e:#}"),
        Err(what) => panicked(&file.display().to_string(), &what, "this problem file"),
    };
    failed(ctx, file, Vec::new(), error)
}

/// Runs `f`, a panic inside it caught: `Err` holds the panic's message and place.
fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    GUARDED.with(|g| g.set(true));
    let result = panic::catch_unwind(AssertUnwindSafe(f));
    GUARDED.with(|g| g.set(false));
    result.map_err(|_| PANIC.with(|p| p.borrow_mut().take()).unwrap_or_default())
}

/// The error of a panic while handling `name` (`with` says what to report it with).
fn panicked(name: &str, what: &str, with: &str) -> String {
    format!(
        "{name}: internal error: solve panicked: {what}\n  hint: this is a bug in solve, not \
         in the file; please report it with {with}"
    )
}

/// The output of a file that failed with `error` (its body is the error's document in
/// a JSON, LaTeX or HTML batch, nothing otherwise).
fn failed(ctx: &Context, file: &Path, messages: Vec<String>, error: String) -> FileOutput {
    let name = file.display().to_string();
    let shown = if is_stdin(file) { STDIN_NAME } else { &name };
    let batch = ctx.batch;
    let body = match ctx.cli.format {
        Format::Json => Body::Json(report::json::to_value(&report::json::ErrorDoc::new(
            shown, &error,
        ))),
        Format::Html if batch => Body::Document {
            title: shown.to_string(),
            text: report::html::error(shown, &error),
        },
        Format::Latex if batch => Body::Document {
            title: shown.to_string(),
            text: report::latex::error(shown, &error),
        },
        _ => Body::Text(String::new()),
    };
    FileOutput {
        kind: Kind::Error,
        messages,
        error: Some(error),
        body,
        planned: Vec::new(),
    }
}

/// The work of [`process`], with errors as values.
fn solve_one(ctx: &Context, file: &Path) -> anyhow::Result<FileOutput> {
    #[cfg(debug_assertions)]
    injected_panic(file);
    let (report, checked) = run_file(file, ctx.cli, ctx.answers.as_ref())?;
    let planned = plan_outputs(ctx, file, &report)?;
    let kind = match &checked {
        None => Kind::Solved,
        Some(Checked::NoExpect) => Kind::Unchecked,
        Some(Checked::Rows(rows)) if rows.iter().all(|r| r.pass) => Kind::Passed,
        Some(Checked::Rows(_)) => Kind::Failed,
    };
    Ok(FileOutput {
        kind,
        messages: Vec::new(),
        error: None,
        body: render(ctx, file, &report, checked.as_ref()),
        planned,
    })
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
    let file = if is_stdin(file) {
        STDIN_NAME.to_string()
    } else {
        file.display().to_string()
    };
    let document = |r: &Report| Body::Document {
        title: r.title.clone(),
        text: match ctx.cli.format {
            Format::Html => report::html::render(r, &ctx.opts),
            _ => report::latex::render(r, &ctx.opts),
        },
    };
    let rows = match checked {
        Some(Checked::Rows(rows)) => Some(rows.as_slice()),
        _ => None,
    };
    match (ctx.cli.format, checked) {
        (Format::Json, _) => {
            let mut doc = report::json::ReportDoc::new(r);
            doc.check = checked.map(|_| report::json::CheckDoc::new(rows));
            Body::Json(report::json::to_value(&doc))
        }
        (Format::Latex | Format::Html, Some(_)) => document(&checks::as_report(r, rows)),
        (Format::Latex | Format::Html, None) => document(r),
        (Format::Markdown, Some(Checked::Rows(rows))) => {
            Body::Text(checks::markdown(&file, &r.title, rows))
        }
        (_, Some(Checked::Rows(rows))) => {
            Body::Text(checks::table(&file, &r.title, rows, ctx.style))
        }
        (_, Some(Checked::NoExpect)) => Body::Text(format!(
            "{file}: {}\nnot checked: the file has no [expect] block\n",
            r.title
        )),
        (Format::Markdown, None) => Body::Text(report::markdown::render(r, &ctx.opts)),
        (_, None) => Body::Text(report::table::render(r, &ctx.opts)),
    }
}

/// The files `--plot` and `--csv` ask for, and nothing else (written by
/// [`write_planned`]).
fn plan_outputs(ctx: &Context, file: &Path, r: &Report) -> anyhow::Result<Vec<files::OutputFile>> {
    if ctx.cli.plot.is_none() && ctx.cli.csv.is_none() {
        return Ok(Vec::new());
    }
    if r.series.is_empty() {
        anyhow::bail!(
            "{}: solver `{}` produces no time profiles to plot or tabulate",
            file.display(),
            r.solver
        );
    }
    let stem = match file.file_stem() {
        _ if is_stdin(file) => "stdin".into(),
        Some(s) => s.to_string_lossy(),
        None => "problem".into(),
    };
    let mut planned = Vec::new();
    if let Some(dir) = &ctx.cli.plot {
        planned.extend(files::plot_files(dir, &stem, &r.series));
    }
    if let Some(path) = &ctx.cli.csv {
        planned.extend(files::csv_files(path, &r.series));
    }
    Ok(planned)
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

/// Reads the problem file; `-` reads it from standard input (with the limits and
/// messages of a file, named `<stdin>`).
fn load(path: &Path) -> Result<solve::problem::Problem, InputError> {
    if !is_stdin(path) {
        return solve::problem::load(path);
    }
    let text = streams::read_stdin(STDIN_NAME)?;
    solve::problem::parse_str(STDIN_NAME, &text)
}

/// The expectations `--check` compares with, read before solving so that a malformed
/// `[expect]` is reported as bad input even when the solver would fail.
fn expectations(
    problem: &solve::problem::Problem,
    cli: &Cli,
    answers: Option<&(String, toml::Table)>,
) -> Result<Option<(String, Vec<check::Expectation>)>, InputError> {
    let (file, table) = match (answers, &problem.doc.expect) {
        (Some((f, t)), _) => (f, t),
        (None, Some(t)) => (&problem.file, t),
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
    let exps = check::expectations(table, file)?;
    Ok(Some((file.clone(), exps)))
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
    let report = solve_checked(&problem)?;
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

/// Solves a problem; refuses a report with a number that is not finite.
fn solve_checked(problem: &solve::problem::Problem) -> anyhow::Result<Report> {
    // Input errors name their file; an unsolvable problem (or any other failure) is
    // prefixed with it, so that a batch says which file could not be solved.
    let report = solve::solvers::solve(problem).map_err(|e| {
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
    Ok(report)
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
        let what = PANIC.with(|p| p.borrow_mut().take()).unwrap();
        assert!(what.starts_with("boom 42 at src/main.rs:"), "{what}");
    }

    /// The resident memory of this process [bytes] (Linux).
    #[cfg(target_os = "linux")]
    fn resident() -> usize {
        let statm = std::fs::read_to_string("/proc/self/statm").unwrap();
        let pages: usize = statm.split_whitespace().nth(1).unwrap().parse().unwrap();
        pages * 4096
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn freed_small_blocks_are_returned_to_the_system() {
        // 400 000 names' worth of small blocks (as clap's copies of the arguments),
        // touched, then freed on this thread: the pages stay resident until collected.
        let blocks: Vec<Vec<u8>> = (0..400_000).map(|i| vec![i as u8; 56]).collect();
        let full = resident();
        drop(blocks);
        release_freed_memory();
        let after = resident();
        assert!(
            after + 16_000_000 < full,
            "{full} bytes resident with the blocks, {after} after"
        );
    }
}
