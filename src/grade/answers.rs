//! Where a student's answers are: the naming rule of `solve grade --answers DIR`.
//!
//! Every entry of DIR whose name does not start with `.` is a student:
//! - a folder `DIR/<student>/` holds one answers file per problem,
//!   `DIR/<student>/<problem>.toml` (its top level, or its `[expect]` table, holds the
//!   answers, as for `--check --answers`);
//! - a file `DIR/<student>.toml` holds a table `[<problem>]` of answers per problem.
//!
//! `<problem>` is the problem file's name without `.toml`. Other files (a README) are
//! not students. Students are graded in the order of their names.

use std::path::{Path, PathBuf};

/// One student and where their answers are.
#[derive(Debug)]
pub struct Student {
    pub name: String,
    folder: Option<PathBuf>,
    file: Option<PathBuf>,
}

/// The answers of one student to one problem.
pub enum Answers {
    /// The answers file (its name in messages) and its answers.
    Given(String, toml::Table),
    /// No answers: where they were looked for.
    Missing(String),
    /// The answers cannot be read: why.
    Malformed(String),
}

/// The students of DIR, by name.
pub fn students(dir: &Path) -> Result<Vec<Student>, String> {
    let shown = dir.display();
    let entries = std::fs::read_dir(dir)
        .map_err(|e| format!("{shown}: cannot read the answers folder: {e}"))?;
    let mut out: Vec<Student> = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| format!("{shown}: cannot read the answers folder: {e}"))?;
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        let (student, folder) = if path.is_dir() {
            (name, true)
        } else if let Some(stem) = name.strip_suffix(".toml") {
            (stem.to_string(), false)
        } else {
            continue;
        };
        if student.is_empty() || student.starts_with('.') {
            continue;
        }
        let i = match out.iter().position(|s| s.name == student) {
            Some(i) => i,
            None => {
                out.push(Student {
                    name: student,
                    folder: None,
                    file: None,
                });
                out.len() - 1
            }
        };
        *(if folder {
            &mut out[i].folder
        } else {
            &mut out[i].file
        }) = Some(path);
    }
    if out.is_empty() {
        return Err(format!(
            "{shown}: no students: expected a folder `<student>/` or a file \
             `<student>.toml` per student (see docs/grading.md)"
        ));
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(out)
}

/// A student's answers, opened once for all the problems.
pub enum Source<'a> {
    Folder(&'a Path),
    File(Result<(String, toml::Table), String>),
    /// Both `DIR/<student>/` and `DIR/<student>.toml`: which one holds the answers?
    Both(String),
}

impl Student {
    /// Reads the student's answers file (one-file layout) or notes the folder.
    pub fn open(&self) -> Source<'_> {
        match (&self.folder, &self.file) {
            (Some(d), Some(f)) => Source::Both(format!(
                "both {} and {} exist: keep one of the two layouts",
                d.display(),
                f.display()
            )),
            (Some(d), None) => Source::Folder(d),
            (None, Some(f)) => {
                #[cfg(debug_assertions)]
                crate::injected_panic(f);
                Source::File(crate::read_answers(f).map_err(|e| e.to_string()))
            }
            (None, None) => Source::Both("no answers".into()),
        }
    }
}

impl Source<'_> {
    /// The answers to problem `id`.
    pub fn answers(&self, id: &str) -> Answers {
        match self {
            Source::Both(why) => Answers::Malformed(why.clone()),
            Source::File(Err(e)) => Answers::Malformed(e.clone()),
            Source::File(Ok((file, table))) => match table.get(id) {
                None => Answers::Missing(format!("no table [{id}] in {file}")),
                Some(toml::Value::Table(t)) => Answers::Given(format!("{file} [{id}]"), t.clone()),
                Some(_) => Answers::Malformed(format!(
                    "{file}: key `{id}`: must be a table of answers ([{id}] then \
                     `section.key = value` lines)"
                )),
            },
            Source::Folder(dir) => {
                let path = dir.join(format!("{id}.toml"));
                if !path.exists() {
                    return Answers::Missing(format!("no file {}", path.display()));
                }
                match crate::read_answers(&path) {
                    Ok((file, table)) => Answers::Given(file, table),
                    Err(e) => Answers::Malformed(e.to_string()),
                }
            }
        }
    }
}
