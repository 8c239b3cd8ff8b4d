//! The files `--plot DIR` and `--csv FILE` write, and the guard every write goes
//! through. Names built from the problem file's stem and the report's series ids are
//! made safe (any character other than a letter, a digit, `_`, `-`, `+` or `.` becomes
//! `_`, so a name can never leave DIR), and a whole file's outputs are planned and
//! checked before any is written: no output may be one of the run's inputs (compared
//! by resolved path and, on Unix, by device and inode), no two outputs of one run may
//! share a path, and a name the program built is never written through a symbolic
//! link. An existing file of the planned name is replaced, and the `wrote …` line says
//! so.

use super::{plot, Series};
use std::collections::HashMap;
use std::path::{Component, Path, PathBuf};

/// One file to write: where, what, and whether the user named the path itself.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputFile {
    pub path: PathBuf,
    pub contents: String,
    /// `--csv FILE` names its path; plot names and further CSV tables are built.
    pub named: bool,
}

/// A name made safe as one path component (never empty, never `.` or `..`).
pub fn safe_name(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || "_-+.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let s = s.trim_start_matches('.');
    if s.is_empty() {
        "_".into()
    } else {
        s.into()
    }
}

/// `DIR/<stem>_<id>.svg` for every series.
pub fn plot_files(dir: &Path, stem: &str, series: &[Series]) -> Vec<OutputFile> {
    series
        .iter()
        .map(|s| OutputFile {
            path: dir.join(format!("{}_{}.svg", safe_name(stem), safe_name(&s.id))),
            contents: plot::svg(s),
            named: false,
        })
        .collect()
}

/// One CSV table per abscissa: FILE holds the series on the first abscissa; each
/// other abscissa goes to `<FILE stem>_<id of its first series>.<FILE extension>` beside
/// FILE. A report whose series share one abscissa writes FILE only.
pub fn csv_files(file: &Path, series: &[Series]) -> Vec<OutputFile> {
    let stem = file
        .file_stem()
        .map_or("series".into(), |s| s.to_string_lossy());
    let ext = file
        .extension()
        .map_or(String::new(), |e| format!(".{}", e.to_string_lossy()));
    let dir = file.parent().unwrap_or(Path::new(""));
    plot::by_abscissa(series)
        .iter()
        .enumerate()
        .map(|(k, group)| OutputFile {
            path: if k == 0 {
                file.to_path_buf()
            } else {
                dir.join(format!(
                    "{}_{}{ext}",
                    safe_name(&stem),
                    safe_name(&group[0].id)
                ))
            },
            contents: plot::csv(group),
            named: k == 0,
        })
        .collect()
}

/// A path with its existing part resolved (symbolic links, `..`), made absolute.
fn resolve(path: &Path) -> PathBuf {
    if let Ok(p) = path.canonicalize() {
        return p;
    }
    match (path.parent(), path.file_name()) {
        (Some(parent), Some(name)) => {
            let parent = if parent.as_os_str().is_empty() {
                Path::new(".")
            } else {
                parent
            };
            resolve(parent).join(name)
        }
        _ => std::env::current_dir().map_or(path.to_path_buf(), |d| d.join(path)),
    }
}

/// The device and inode of an existing file (hard links share them).
#[cfg(unix)]
fn identity(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn identity(_path: &Path) -> Option<(u64, u64)> {
    None
}

/// An input of the run: its path as given, resolved, and its file identity.
struct Input {
    given: String,
    resolved: PathBuf,
    id: Option<(u64, u64)>,
}

/// Every write of one run goes through here.
pub struct Guard {
    inputs: Vec<Input>,
    /// Resolved path → the problem file whose output it is.
    written: HashMap<PathBuf, String>,
}

impl Guard {
    /// A guard for a run reading `inputs` (problem files and the answers file).
    pub fn new(inputs: &[PathBuf]) -> Guard {
        let inputs = inputs
            .iter()
            .map(|p| Input {
                given: p.display().to_string(),
                resolved: resolve(p),
                id: identity(p),
            })
            .collect();
        Guard {
            inputs,
            written: HashMap::new(),
        }
    }

    /// Checks one problem file's outputs; returns their resolved paths.
    fn plan(&self, files: &[OutputFile]) -> Result<Vec<PathBuf>, String> {
        let mut seen: HashMap<PathBuf, &Path> = HashMap::new();
        let mut out = Vec::new();
        for f in files {
            let r = resolve(&f.path);
            let shown = f.path.display();
            let id = identity(&f.path);
            if let Some(i) = self
                .inputs
                .iter()
                .find(|i| i.resolved == r || (id.is_some() && i.id == id))
            {
                return Err(format!(
                    "refusing to write {shown}: it is the input file {}",
                    i.given
                ));
            }
            if let Some(first) = seen.insert(r.clone(), &f.path) {
                return Err(format!(
                    "two outputs of this file would both be written to {shown} (also {}): \
                     rename the plots or the CSV file",
                    first.display()
                ));
            }
            if let Some(other) = self.written.get(&r) {
                return Err(format!(
                    "refusing to replace {shown}, written for {other} earlier in this run: \
                     give the two problem files different names, or solve them in \
                     separate runs with different output paths"
                ));
            }
            let plain = f.path.file_name().and_then(|n| n.to_str());
            if !f.named && plain.is_none_or(|n| safe_name(n) != n) {
                return Err(format!("refusing to write {shown}: not a plain file name"));
            }
            if !f.named && is_symlink(&f.path) {
                return Err(format!(
                    "refusing to write {shown}: it is a symbolic link (not followed)"
                ));
            }
            out.push(r);
        }
        Ok(out)
    }

    /// Writes one problem file's outputs, all or (when a check fails) none, pushing a
    /// `wrote …` line per file written onto `lines`; errors name the problem file
    /// `owner`.
    pub fn write(
        &mut self,
        files: &[OutputFile],
        owner: &str,
        lines: &mut Vec<String>,
    ) -> Result<(), String> {
        let resolved = self.plan(files).map_err(|e| format!("{owner}: {e}"))?;
        for (f, r) in files.iter().zip(resolved) {
            if let Some(dir) = f.path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|e| {
                    format!("{owner}: cannot create the folder {}: {e}", dir.display())
                })?;
            }
            let existed = f.path.exists();
            std::fs::write(&f.path, &f.contents)
                .map_err(|e| format!("{owner}: cannot write {}: {e}", f.path.display()))?;
            self.written.insert(r, owner.to_string());
            lines.push(if existed {
                format!("wrote {} (replaced the existing file)", f.path.display())
            } else {
                format!("wrote {}", f.path.display())
            });
        }
        Ok(())
    }
}

fn is_symlink(p: &Path) -> bool {
    std::fs::symlink_metadata(p).is_ok_and(|m| m.file_type().is_symlink())
}

/// Whether `path` is `dir` joined with one plain file name (nothing can climb out).
pub fn is_inside(dir: &Path, path: &Path) -> bool {
    path.parent() == Some(dir)
        && matches!(path.components().next_back(), Some(Component::Normal(_)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unsafe_names_become_one_plain_component() {
        assert_eq!(safe_name("forces_A"), "forces_A");
        assert_eq!(safe_name("τ_1-x+y.z"), "τ_1-x+y.z");
        assert_eq!(safe_name("../../escaped"), "_.._escaped");
        assert_eq!(safe_name(".."), "_");
        assert_eq!(safe_name(""), "_");
        assert_eq!(safe_name("a/b\\c\0d\ne"), "a_b_c_d_e");
        let dir = Path::new("out");
        for id in ["../../escaped", "/abs", "..", "a/../../b", "C:\\x"] {
            let s = Series {
                id: id.into(),
                ..Default::default()
            };
            for f in plot_files(dir, "../ex", &[s]) {
                assert!(is_inside(dir, &f.path), "{id}: {}", f.path.display());
            }
        }
    }

    #[test]
    fn csv_names_follow_the_given_file() {
        let s = |id: &str, x: Vec<f64>| Series {
            id: id.into(),
            x,
            ..Default::default()
        };
        let all = [
            s("q", vec![0.0, 1.0]),
            s("tau", vec![0.0, 1.0]),
            s("tau_T", vec![0.0, 2.0]),
            s("../x", vec![0.0, 3.0]),
        ];
        let files = csv_files(Path::new("d/run.csv"), &all);
        let names: Vec<String> = files.iter().map(|f| f.path.display().to_string()).collect();
        assert_eq!(names, ["d/run.csv", "d/run_tau_T.csv", "d/run__x.csv"]);
        assert!(files[0].named && !files[1].named);
    }
}
