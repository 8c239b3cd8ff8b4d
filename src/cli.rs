//! The command line: clap structs, and the one rule that keeps `solve FILE...` the main
//! form beside the subcommands ([`protect_files`]).

use clap::{Parser, Subcommand, ValueEnum};
use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// Solves Robotics 2 exercises from TOML problem files.
#[derive(Debug, Parser)]
#[command(
    name = "solve",
    version,
    about,
    long_about = None,
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true,
    after_help = "Exit status: 0 solved (and every check passed), 1 a check failed, 2 bad input \
                  or an unsolvable problem.\nA first argument that names both a subcommand and \
                  an existing file is the file."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,

    /// Problem files (TOML); `-` reads one from standard input. Each is solved and
    /// reported on its own (several at once, see --jobs), in the order given; a bad file
    /// (or any failure while solving it) is reported with its name without stopping the
    /// others.
    #[arg(required_unless_present = "files_from", value_name = "FILE")]
    pub files: Vec<PathBuf>,

    /// Read the problem files' names from LIST instead of the command line: one path per
    /// line (`-` reads the list from standard input); blank lines and lines starting
    /// with `#` are skipped. The list is read as the batch goes, so a batch of any
    /// length runs in constant memory. Always a batch, even of one file or none.
    #[arg(long, value_name = "LIST", conflicts_with = "files")]
    pub files_from: Option<PathBuf>,

    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,

    /// With --format latex: print the document's body only (it needs the packages
    /// amsmath, amssymb and longtable), to be included in a document of your own.
    #[arg(long)]
    pub latex_fragment: bool,

    /// How exact results print their trigonometric terms: `auto` the products of c2,
    /// s23 = sin(q2 + q3), ... where they have fewer terms than the harmonics
    /// (cos(2 q2 + q3)), `product` always the products, `harmonic` always the harmonics.
    #[arg(long, value_enum, default_value_t = Trig::Auto)]
    pub trig: Trig,

    /// Digits after the decimal point in text output.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u8).range(0..=15))]
    pub digits: u8,

    /// Compare the results with each file's [expect] block (or with --answers); exit 1
    /// when any expectation fails. Honours --format.
    #[arg(long)]
    pub check: bool,

    /// With --check: an answers file (same keys as [expect]) to grade instead of the
    /// problem's own [expect] block.
    #[arg(long, requires = "check", value_name = "ANSWERS.toml")]
    pub answers: Option<PathBuf>,

    /// With --check: a file without an [expect] block is solved and reported as not
    /// checked (exit 0) instead of being an error (exit 2).
    #[arg(long, requires = "check")]
    pub allow_no_expect: bool,

    /// Also write SVG plots of the time profiles into DIR (created if needed), one file
    /// per plot, named `<problem>_<plot>.svg`; a file of that name is replaced.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,

    /// Also write the time series as CSV to FILE (one problem file only): the series on
    /// the first time axis go to FILE, those on each other axis to
    /// `<FILE stem>_<plot>.<ext>` beside it; files of those names are replaced.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,

    /// Print nothing but errors: the exit status tells the outcome (files given to
    /// --plot and --csv are still written).
    #[arg(long, short)]
    pub quiet: bool,

    /// Files solved at once (threads); the output keeps the order of the arguments.
    /// Default: the number of cores.
    #[arg(long, short, value_name = "N", value_parser = jobs_value())]
    pub jobs: Option<usize>,
}

/// `--jobs N`: 1 to 1024 threads.
fn jobs_value() -> impl clap::builder::TypedValueParser<Value = usize> {
    use clap::builder::TypedValueParser;
    clap::value_parser!(u16).range(1..=1024).map(usize::from)
}

/// The threads of a batch: `--jobs N`, else the number of cores (1 when unknown).
pub fn jobs(given: Option<usize>) -> usize {
    given.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// How results are printed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Readable tables (default).
    Table,
    /// One JSON document (schema `solve-report/1`; `solve schema` prints it).
    Json,
    /// Markdown.
    Markdown,
    /// A LaTeX document that pdflatex compiles (see --latex-fragment).
    Latex,
    /// One self-contained HTML page: MathML, tables, inline SVG plots.
    Html,
}

/// `--trig`: the printed form of trigonometric terms (`solve::symbolic::TrigForm`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Trig {
    /// The product form where it has fewer terms (default).
    Auto,
    /// Products of c2, s23, ... (cosines and sines of sums of joint angles).
    Product,
    /// Harmonics cos(k·q), sin(k·q) (the canonical form).
    Harmonic,
}

impl From<Trig> for solve::symbolic::TrigForm {
    fn from(t: Trig) -> Self {
        match t {
            Trig::Auto => Self::Auto,
            Trig::Product => Self::Product,
            Trig::Harmonic => Self::Harmonic,
        }
    }
}

/// What `solve` can do besides solving files.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print a commented template problem file for SOLVER (every key, its unit and
    /// default) that solves as printed: `solve new redundancy > mine.toml`.
    New {
        #[arg(value_enum)]
        solver: SolverName,
    },
    /// List the report paths that [expect] and --answers may use: those of a solver's
    /// template (`solve keys redundancy`), or of a problem file (`solve keys FILE`).
    Keys {
        /// A solver name, or a problem file.
        #[arg(value_name = "SOLVER|FILE")]
        target: PathBuf,
    },
    /// Print a completion script for a shell: `solve completions bash >
    /// /etc/bash_completion.d/solve`.
    Completions {
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// Print the man page (roff): `solve man | man -l -`.
    Man,
    /// Print the JSON Schema of `--format json` (solve-report/1, solve-batch/1), or of
    /// `solve grade --format json` (solve-gradebook/1).
    Schema {
        #[arg(value_enum, default_value_t = SchemaName::Report)]
        which: SchemaName,
    },
    /// Grade a folder of students' answers: a gradebook (CSV, JSON or Markdown).
    ///
    /// A row per student and item, and a total per student. Answers are
    /// `DIR/<student>/<problem>.toml` or `DIR/<student>.toml` with a table
    /// `[<problem>]`, where `<problem>` is the problem file's name without `.toml`;
    /// the items, points and tolerances are the problem's [expect] block.
    Grade(GradeArgs),
}

/// The schemas `solve schema` prints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SchemaName {
    /// `--format json` of problem files (solve-report/1, solve-batch/1).
    Report,
    /// `solve grade --format json` (solve-gradebook/1).
    Gradebook,
}

/// `solve grade`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Exit status: 0 every answers file was read, 1 some answers file is \
                  malformed (reported on its row), 2 a problem file cannot be graded or bad \
                  options. See docs/grading.md."
)]
pub struct GradeArgs {
    /// Problem files (TOML) whose [expect] blocks are the rubric.
    #[arg(required = true, value_name = "PROBLEM")]
    pub problems: Vec<PathBuf>,

    /// The folder of the students' answers.
    #[arg(long, value_name = "DIR")]
    pub answers: PathBuf,

    /// Output format of the gradebook.
    #[arg(long, value_enum, default_value_t = GradeFormat::Csv)]
    pub format: GradeFormat,

    /// Students graded at once (threads); the gradebook keeps the students' order.
    /// Default: the number of cores.
    #[arg(long, short, value_name = "N", value_parser = jobs_value())]
    pub jobs: Option<usize>,
}

/// How a gradebook is printed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum GradeFormat {
    /// Comma-separated values, a header line then one row per line (default).
    Csv,
    /// One JSON document (schema `solve-gradebook/1`; `solve schema gradebook`).
    Json,
    /// A Markdown report: a table per student.
    Markdown,
}

/// The solvers, by the name a problem file's `solver` key gives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SolverName {
    Redundancy,
    #[value(name = "dynamic_model")]
    DynamicModel,
    #[value(name = "time_scaling")]
    TimeScaling,
    Cooperative,
    #[value(name = "linear_system")]
    LinearSystem,
    Simulation,
    Evaluate,
    Control,
    #[value(name = "newton_euler")]
    NewtonEuler,
    Residual,
}

impl SolverName {
    /// The name as problem files spell it.
    pub fn name(self) -> String {
        self.to_possible_value()
            .map_or_else(String::new, |v| v.get_name().to_string())
    }

    /// The solver of that name.
    pub fn from_name(name: &str) -> Option<SolverName> {
        SolverName::from_str(name, false).ok()
    }
}

/// Names that clap reads as subcommands when they come first.
const SUBCOMMANDS: &[&str] = &[
    "new",
    "keys",
    "completions",
    "man",
    "schema",
    "grade",
    "help",
];

/// `solve FILE...` stays the main form: an argument that is the name of a subcommand
/// and of an existing file is the file (written `./NAME`, which clap cannot take for a
/// subcommand). Other arguments are left as they are.
pub fn protect_files(args: Vec<OsString>) -> Vec<OsString> {
    args.into_iter()
        .enumerate()
        .map(|(i, a)| {
            let clash = i > 0
                && a.to_str().is_some_and(|s| SUBCOMMANDS.contains(&s))
                && Path::new(&a).is_file();
            if clash {
                Path::new(".").join(&a).into_os_string()
            } else {
                a
            }
        })
        .collect()
}
