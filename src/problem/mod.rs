//! The problem files: serde structs (one per section, unknown keys rejected), the
//! symbol table, and the evaluation environment that turns written values into numbers
//! with errors that name the file, the key and the position.
//!
//! A problem file is read once ([`load`], [`parse_str`]); solvers evaluate its values in
//! an [`Env`] that binds every declared symbol to a number (its declared value, or a
//! probe value when the solver derives parametric factors).

pub mod controller;
pub mod define;
pub mod dynamic_model;
mod env;
pub mod law;
pub mod limits;
pub mod newton_euler;
pub mod read;
pub mod residual;
pub mod robot;
pub mod sign;
pub mod state;
pub mod system;
pub mod task;
pub mod team;
pub mod timing;
pub mod value;

use crate::error::InputError;
use crate::symbolic::grammar;
pub use dynamic_model::DynamicModelSection;
pub use env::{Bound, Env};
use serde::Deserialize;
pub use state::ConfigurationSection;
use std::collections::BTreeMap;
use std::ops::Range;
pub use task::{ObjectiveSection, TaskSection};
pub use value::{MatOrDiag, Name, NameList, Num, NumMat, NumOrVec, NumVec, Raw};

/// Every section a problem file may hold. Solvers take the sections they need and
/// reject the ones they do not use.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProblemFile {
    /// One-line description printed as the report's heading.
    pub title: Option<String>,
    /// Which solver runs: `redundancy`, `dynamic_model`, `time_scaling`, ...
    pub solver: Name,
    /// Free text (where the exercise comes from, assumptions).
    pub description: Option<String>,
    /// Symbols the values may use: `l = "link length [m]"` or
    /// `l = { description = "link length [m]", value = 0.5 }`.
    #[serde(default)]
    pub symbols: BTreeMap<String, SymbolDecl>,
    pub robot: Option<robot::RobotSection>,
    pub configuration: Option<ConfigurationSection>,
    pub task: Option<TaskSection>,
    pub objective: Option<ObjectiveSection>,
    /// `[controller]`: a control law (solver `simulation`).
    pub controller: Option<controller::ControllerSection>,
    /// `[simulation]`: horizon, tolerances, stop conditions (solver `simulation`).
    pub simulation: Option<controller::SimulationSection>,
    pub trajectory: Option<timing::TrajectorySection>,
    pub bounds: Option<timing::BoundsSection>,
    pub scaling: Option<timing::ScalingSection>,
    pub team: Option<team::TeamSection>,
    /// `[dynamic_model]`: options of the symbolic dynamic-model solver.
    pub dynamic_model: Option<DynamicModelSection>,
    /// `[system]`: bodies, springs, dampers, forces and sensors of a linear mechanical
    /// system (`linear_system` solver).
    pub system: Option<system::SystemSection>,
    /// `[[control]]`: one control law per actuator (`linear_system` solver).
    pub control: Option<Vec<system::ControlDecl>>,
    /// `[analysis]`: numeric instance, alternatives and simulation (`linear_system`).
    pub analysis: Option<system::AnalysisSection>,
    /// `[residual]`: momentum/energy residuals, contacts and faults (solver `residual`).
    pub residual: Option<residual::ResidualSection>,
    /// `[newton_euler]`: calls, gravity and end-effector wrench (solver `newton_euler`).
    pub newton_euler: Option<newton_euler::NewtonEulerSection>,
    /// `[define]`: named expressions over the robot's quantities, reported as
    /// `define.<name>` (any solver; see docs/define.md).
    pub define: Option<toml::Spanned<define::DefineTable>>,
    /// `[[state]]`: named states at which `[define]` is evaluated.
    pub state: Option<Vec<define::StateDecl>>,
    /// `[law]`: a control law and its gain conditions (`control` solver).
    pub law: Option<law::LawSection>,
    /// Expected results, checked by `--check` (free-form: keys are report paths).
    pub expect: Option<toml::Table>,
}

/// A declared symbol.
#[derive(Debug, Clone)]
pub enum SymbolDecl {
    /// Only a description: the symbol stays free (results become parametric in it).
    Description(String),
    /// A description and, optionally, a numeric value and a sign (`positive = true`:
    /// the symbol is known to be > 0, which symbolic solvers use to decide signs).
    Full {
        description: Option<String>,
        value: Option<Num>,
        positive: Option<bool>,
    },
}

impl<'de> Deserialize<'de> for SymbolDecl {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = SymbolDecl;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "a description string, or { description = \"...\", value = ..., positive = true }",
                )
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<SymbolDecl, E> {
                Ok(SymbolDecl::Description(v.to_string()))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut m: A,
            ) -> Result<SymbolDecl, A::Error> {
                let (mut description, mut value, mut positive) = (None, None, None);
                while let Some(k) = m.next_key::<String>()? {
                    match k.as_str() {
                        "description" => description = Some(m.next_value::<String>()?),
                        "value" => value = Some(m.next_value::<Num>()?),
                        "positive" => positive = Some(m.next_value::<bool>()?),
                        other => {
                            return Err(serde::de::Error::unknown_field(
                                other,
                                &["description", "value", "positive"],
                            ))
                        }
                    }
                }
                Ok(SymbolDecl::Full {
                    description,
                    value,
                    positive,
                })
            }
        }
        d.deserialize_any(V)
    }
}

impl SymbolDecl {
    pub fn value(&self) -> Option<&Num> {
        match self {
            SymbolDecl::Description(_) => None,
            SymbolDecl::Full { value, .. } => value.as_ref(),
        }
    }
    pub fn description(&self) -> Option<&str> {
        match self {
            SymbolDecl::Description(d) => Some(d),
            SymbolDecl::Full { description, .. } => description.as_deref(),
        }
    }
    /// Whether the symbol is declared positive.
    pub fn positive(&self) -> bool {
        matches!(
            self,
            SymbolDecl::Full {
                positive: Some(true),
                ..
            }
        )
    }
}

/// A declared symbol after validation.
#[derive(Debug, Clone, PartialEq)]
pub struct Symbol {
    pub name: String,
    pub description: Option<String>,
    /// The value the file gives it; `None` keeps it free.
    pub value: Option<Num>,
    /// Declared `positive = true`.
    pub positive: bool,
}

/// A read, syntactically valid problem file.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The file name as given by the user (used in every message).
    pub file: String,
    /// The file's text (to turn byte offsets into lines and columns).
    pub text: String,
    pub doc: ProblemFile,
    pub symbols: Vec<Symbol>,
}

/// Names that cannot be declared as symbols.
const RESERVED: &[&str] = &["pi", "e", "t", "s"];

thread_local! {
    /// How many problem files this thread has read ([`parse_str`]).
    static FILES_READ: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// The number of problem files read so far on this thread: the caches that serve the
/// many runs of one file (the parametric driver's points) start over when it changes,
/// so that no file of a batch reuses what an earlier one computed (a batch of copies
/// of one file costs what a batch of different files costs).
pub fn files_read() -> u64 {
    FILES_READ.with(std::cell::Cell::get)
}

/// Reads and parses a problem file (at most [`limits::MAX_FILE_BYTES`] of UTF-8 text).
pub fn load(path: &std::path::Path) -> Result<Problem, InputError> {
    let file = path.display().to_string();
    let text = read_text(path, &file)?;
    parse_str(&file, &text)
}

/// Reads a file as UTF-8 text, refusing it beyond [`limits::MAX_FILE_BYTES`] (without
/// reading more than that) and naming the line of the first byte that is not UTF-8.
pub fn read_text(path: &std::path::Path, file: &str) -> Result<String, InputError> {
    use std::io::Read;
    let cannot = |e: std::io::Error| InputError {
        file: file.into(),
        key: String::new(),
        position: None,
        message: format!("cannot read the file: {e}"),
        hint: (path.as_os_str() == "-")
            .then(|| "`-` is not read as standard input: give the path of a file".into()),
    };
    let f = std::fs::File::open(path).map_err(cannot)?;
    let mut known = 0;
    if let Ok(meta) = f.metadata() {
        limits::check_size(file, meta.len())?;
        known = meta.len();
    }
    // A stream (no size known beforehand) is read up to one byte past the limit. A file
    // of known size is read into room for it and one byte more: one read of the text and
    // one that finds its end (an empty buffer costs a probe read and regrowths).
    let mut bytes = Vec::with_capacity(known as usize + 1);
    f.take(limits::MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(cannot)?;
    limits::check_size(file, bytes.len() as u64)?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let valid = std::str::from_utf8(&bytes[..at]).unwrap_or_default();
        InputError {
            file: file.into(),
            key: String::new(),
            position: Some(line_col(valid, at)),
            message: format!(
                "the file is not UTF-8 text: byte 0x{:02X} starts no UTF-8 character",
                bytes[at]
            ),
            hint: Some("save the file as UTF-8 (every editor can)".into()),
        }
    })
}

/// Parses the text of a problem file; `file` names it in messages.
pub fn parse_str(file: &str, text: &str) -> Result<Problem, InputError> {
    FILES_READ.with(|n| n.set(n.get().wrapping_add(1)));
    limits::check_size(file, text.len() as u64)?;
    // Syntax first, so that a syntax error says so; then the limits and the schema. The
    // text is parsed once: the limits walk the parsed document, which is then
    // deserialized (what `toml::from_str` does after its own parse).
    let parsed = toml_edit::ImDocument::parse(text).map_err(|e| {
        let e = toml_edit::de::Error::from(e);
        syntax_message(file, text, e.message(), e.span())
    })?;
    limits::check_document(file, parsed.as_table())?;
    let doc = ProblemFile::deserialize(toml_edit::de::Deserializer::from(parsed))
        .map_err(|e| error_at(file, text, e.message(), e.span()))?;
    let mut symbols = Vec::new();
    for (name, decl) in &doc.symbols {
        let bad = name.is_empty()
            || !name.chars().next().is_some_and(|c| c.is_alphabetic())
            || !name.chars().all(|c| c.is_alphanumeric() || c == '_');
        if bad
            || RESERVED.contains(&name.as_str())
            || grammar::FUNCTIONS.iter().any(|f| f.0 == name)
        {
            return Err(InputError {
                file: file.into(),
                key: format!("symbols.{}", value::echo(name)),
                position: None,
                message: format!("`{}` cannot be a symbol name", value::echo(name)),
                hint: Some(
                    "use a letter followed by letters, digits or `_`, other than pi, e, t, s \
                     and the function names"
                        .into(),
                ),
            });
        }
        symbols.push(Symbol {
            name: name.clone(),
            description: decl.description().map(str::to_string),
            value: decl.value().cloned(),
            positive: decl.positive(),
        });
    }
    let problem = Problem {
        file: file.into(),
        text: text.into(),
        doc,
        symbols,
    };
    limits::check_counts(&problem)?;
    Ok(problem)
}

/// A TOML syntax error: the parser's message, or, at a control character (which the
/// parser reports with an empty or unrelated message, even in a comment), what the
/// character is.
pub fn syntax_error(file: &str, text: &str, e: &toml::de::Error) -> InputError {
    syntax_message(file, text, e.message(), e.span())
}

/// [`syntax_error`] from the parser's message and span.
fn syntax_message(file: &str, text: &str, message: &str, span: Option<Range<usize>>) -> InputError {
    let mut err = error_at(file, text, message, span.clone());
    let at = span
        .and_then(|s| text.get(s.start..))
        .and_then(|r| r.chars().next());
    let parser = err.message.replace('\n', "; ");
    let (message, hint) = match at {
        Some(c) if c.is_control() && c != '\n' && c != '\t' => (
            format!(
                "the control character U+{:04X} is not allowed in TOML, not even in a comment",
                c as u32
            ),
            format!(
                "remove it (editors may show it as a box{}); inside a string write it as \\u{:04X}",
                match c as u32 {
                    // Caret notation of the ASCII controls: ^A for U+0001, ^? for U+007F.
                    x @ 0..=0x7f => format!(" or ^{}", char::from((x as u8 + 64) % 128)),
                    _ => String::new(),
                },
                c as u32
            ),
        ),
        Some(c) if parser.is_empty() => (format!("unexpected character `{c}`"), String::new()),
        None if parser.is_empty() => ("unexpected end of the file".into(), String::new()),
        _ => (parser, String::new()),
    };
    err.message = format!("TOML syntax error: {message}");
    err.hint = Some(if hint.is_empty() {
        "check the TOML syntax at that line (quotes, brackets, commas)".into()
    } else {
        hint
    });
    err
}

/// Turns a TOML error (its message and span) into an [`InputError`] with the key it
/// names and its position.
fn error_at(file: &str, text: &str, message: &str, span: Option<Range<usize>>) -> InputError {
    let message = message.trim().to_string();
    let position = span.as_ref().map(|s| line_col(text, s.start));
    let key = match message.strip_prefix("unknown field `") {
        Some(r) => r.split('`').next().unwrap_or("").to_string(),
        None => span.map_or(String::new(), |s| key_at(text, s.start)),
    };
    let hint = if message.starts_with("unknown field") {
        Some("remove the key or correct its spelling (the README lists every key)".into())
    } else if message.starts_with("missing field") {
        Some("add the key (the README lists every key with an example)".into())
    } else {
        None
    };
    InputError {
        file: file.into(),
        key,
        position,
        message,
        hint,
    }
}

/// The dotted key whose value starts at byte `offset` (`newton_euler.gravity` for
/// `gravity = "yes"` under `[newton_euler]`): the key before the last `=` of its line
/// and the last table header above; empty inside an inline table or array, or when the
/// value is not on its key's line.
fn key_at(text: &str, offset: usize) -> String {
    let Some(before) = text.get(..offset) else {
        return String::new();
    };
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    let Some(eq) = before[start..].rfind('=') else {
        return String::new();
    };
    let key = before[start..start + eq].trim();
    let bare = |c: char| c.is_alphanumeric() || "_-.".contains(c);
    if key.is_empty() || !key.chars().all(bare) {
        return String::new();
    }
    let header = before[..start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim());
    match header {
        Some(table) if !table.is_empty() => format!("{table}.{key}"),
        _ => key.to_string(),
    }
}

/// 1-based line and column of a byte offset.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

impl Problem {
    /// The symbols without a value: results become parametric in them.
    pub fn free_symbols(&self) -> Vec<String> {
        self.symbols
            .iter()
            .filter(|s| s.value.is_none())
            .map(|s| s.name.clone())
            .collect()
    }

    /// The solver name.
    pub fn solver(&self) -> &str {
        self.doc.solver.get_ref()
    }

    /// The report heading.
    pub fn title(&self) -> String {
        self.doc.title.clone().unwrap_or_else(|| self.file.clone())
    }

    /// An input error at `span` for `key`.
    pub fn error(
        &self,
        key: &str,
        span: Range<usize>,
        message: impl Into<String>,
        hint: Option<String>,
    ) -> InputError {
        let position = (span.end > 0).then(|| line_col(&self.text, span.start));
        InputError {
            file: self.file.clone(),
            key: key.into(),
            position,
            message: message.into(),
            hint,
        }
    }

    /// An input error for a key without a known position.
    pub fn key_error(
        &self,
        key: &str,
        message: impl Into<String>,
        hint: Option<&str>,
    ) -> InputError {
        InputError {
            file: self.file.clone(),
            key: key.into(),
            position: None,
            message: message.into(),
            hint: hint.map(str::to_string),
        }
    }

    /// Requires an optional section, or fails with a message naming it.
    pub fn require<'a, T>(&self, section: &'a Option<T>, name: &str) -> Result<&'a T, InputError> {
        section.as_ref().ok_or_else(|| InputError {
            file: self.file.clone(),
            key: name.into(),
            position: None,
            message: format!(
                "solver `{}` needs a [{name}] section",
                self.doc.solver.get_ref()
            ),
            hint: Some("see the README for an example problem file of this solver".into()),
        })
    }

    /// Fails if a section the solver does not use is present (so nothing is silently
    /// ignored).
    pub fn reject_unused(&self, used: &[&str]) -> Result<(), InputError> {
        let d = &self.doc;
        let present = [
            ("robot", d.robot.is_some()),
            ("configuration", d.configuration.is_some()),
            ("task", d.task.is_some()),
            ("objective", d.objective.is_some()),
            ("controller", d.controller.is_some()),
            ("simulation", d.simulation.is_some()),
            ("trajectory", d.trajectory.is_some()),
            ("bounds", d.bounds.is_some()),
            ("scaling", d.scaling.is_some()),
            ("team", d.team.is_some()),
            ("dynamic_model", d.dynamic_model.is_some()),
            ("system", d.system.is_some()),
            ("control", d.control.is_some()),
            ("analysis", d.analysis.is_some()),
            ("residual", d.residual.is_some()),
            ("law", d.law.is_some()),
            ("newton_euler", d.newton_euler.is_some()),
        ];
        for (name, here) in present {
            if here && !used.contains(&name) {
                return Err(InputError {
                    file: self.file.clone(),
                    key: name.into(),
                    position: None,
                    message: format!(
                        "solver `{}` does not use a [{name}] section",
                        d.solver.get_ref()
                    ),
                    hint: Some(format!("remove [{name}] or choose another solver")),
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_are_one_based() {
        assert_eq!(line_col("ab\ncd", 0), (1, 1));
        assert_eq!(line_col("ab\ncd", 4), (2, 2));
    }

    #[test]
    fn unknown_top_level_key_is_named() {
        let e = parse_str("x.toml", "solver = \"redundancy\"\nsolvr = 1\n").unwrap_err();
        assert_eq!(e.key, "solvr");
        assert_eq!(e.position, Some((2, 1)));
    }
}
