//! The command line: clap structs and nothing else.

use clap::{Parser, ValueEnum};
use std::path::PathBuf;

/// Solves Robotics 2 exercises from TOML problem files.
#[derive(Debug, Parser)]
#[command(name = "solve", version, about, long_about = None)]
pub struct Cli {
    /// Problem files (TOML). Each is solved, reported and written on its own, one after
    /// the other; a bad file (or any failure while solving it) is reported with its name
    /// without stopping the others.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,

    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,

    /// Digits after the decimal point in text output.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u8).range(0..=15))]
    pub digits: u8,

    /// Compare the results with each file's [expect] block (or with --answers); exit 1
    /// when any expectation fails.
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
}

/// How results are printed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Readable tables (default).
    Table,
    /// One JSON document (schema `solve-report/1`).
    Json,
    /// Markdown.
    Markdown,
    /// LaTeX display equations.
    Latex,
}
