//! The subcommands: `new`, `keys`, `completions`, `man`, `schema` and `grade` (in
//! [`crate::grade`]). Each prints to
//! standard output through [`Streams`] (a closed pipe ends it quietly) and returns the
//! exit status.

use crate::cli::{Cli, Command, SchemaName, SolverName};
use crate::streams::{Stop, Streams};
use crate::templates;
use clap::CommandFactory;
use std::path::Path;

/// Runs one subcommand.
pub fn run(command: &Command, streams: &mut Streams) -> Result<u8, Stop> {
    match command {
        Command::New { solver } => print(streams, templates::text(*solver)),
        Command::Keys { target } => keys(target, streams),
        Command::Completions { shell } => {
            let mut buf = Vec::new();
            clap_complete::generate(*shell, &mut Cli::command(), "solve", &mut buf);
            print(streams, &String::from_utf8_lossy(&buf))
        }
        Command::Man => {
            let mut buf = Vec::new();
            match clap_mangen::Man::new(Cli::command()).render(&mut buf) {
                Ok(()) => print(streams, &String::from_utf8_lossy(&buf)),
                Err(e) => fail(streams, &format!("cannot render the man page: {e}")),
            }
        }
        Command::Schema { which } => {
            let schema = match which {
                SchemaName::Report => solve::report::json::schema(),
                SchemaName::Gradebook => crate::grade::schema(),
            };
            let text = serde_json::to_string_pretty(&schema).unwrap_or_default();
            print(streams, &format!("{text}\n"))
        }
        Command::Grade(args) => crate::grade::run(args, streams),
    }
}

fn print(streams: &mut Streams, text: &str) -> Result<u8, Stop> {
    streams.out(text).map(|()| 0)
}

fn fail(streams: &mut Streams, message: &str) -> Result<u8, Stop> {
    streams.err(&format!("error: {message}\n")).map(|()| 2)
}

/// `solve keys SOLVER|FILE`: the report paths of the solver's template, or of the file
/// (an existing file wins over a solver of the same name).
fn keys(target: &Path, streams: &mut Streams) -> Result<u8, Stop> {
    let solver = target
        .to_str()
        .filter(|_| !target.exists())
        .and_then(SolverName::from_name);
    let problem = match solver {
        Some(s) => solve::problem::parse_str(&format!("template {}", s.name()), templates::text(s)),
        None => solve::problem::load(target),
    };
    let report = match problem
        .map_err(anyhow::Error::from)
        .and_then(|p| solve::solvers::solve(&p).map_err(|e| e.context(p.file.clone())))
    {
        Ok(r) => r,
        Err(e) => return fail(streams, &format!("{e:#}")),
    };
    print(streams, &keys_table(&report))
}

/// One line per result: path, kind, unit and label, in columns.
pub fn keys_table(r: &solve::report::Report) -> String {
    let rows: Vec<[String; 4]> = r
        .items()
        .map(|(path, item)| {
            [
                path,
                item.value.kind().replace('_', " "),
                item.unit.clone().unwrap_or_default(),
                item.label.clone(),
            ]
        })
        .collect();
    let head = ["path", "kind", "unit", "label"].map(String::from);
    let width = |k: usize| {
        std::iter::once(&head)
            .chain(&rows)
            .map(|r| r[k].chars().count())
            .max()
            .unwrap_or(0)
    };
    let (w0, w1, w2) = (width(0), width(1), width(2));
    let mut out = format!(
        "{}: {} results ([expect] and --answers take these paths)\n",
        r.file,
        rows.len()
    );
    for row in std::iter::once(&head).chain(&rows) {
        let pad = |s: &str, w: usize| format!("{s}{}", " ".repeat(w - s.chars().count()));
        let line = format!(
            "{}  {}  {}  {}",
            pad(&row[0], w0),
            pad(&row[1], w1),
            pad(&row[2], w2),
            row[3]
        );
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}
