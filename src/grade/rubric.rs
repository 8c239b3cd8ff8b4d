//! The exercises of a grading: each problem file solved once, with its `[expect]` block
//! read as the rubric.

use solve::check::{self, Expectation};
use solve::report::Report;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One problem of the gradebook.
pub struct Exercise {
    /// The problem file's name without `.toml`: the name answers go by.
    pub id: String,
    /// The problem file as given.
    pub file: String,
    pub report: Report,
    /// The items asked, in the order of the `[expect]` block.
    pub items: Vec<Expectation>,
    /// Items on which the solver disagrees with the `[expect]` value (they are graded
    /// against the computed value, which the warning says).
    pub warnings: Vec<String>,
}

impl Exercise {
    /// The points of the whole exercise.
    pub fn max_points(&self) -> f64 {
        self.items.iter().map(Expectation::max_points).sum()
    }
}

/// The exercises (in `jobs` threads, in the order given) and the errors of the problem
/// files that cannot be graded; two files of one name are an error for the second.
pub fn load_all(problems: &[PathBuf], jobs: usize) -> (Vec<Exercise>, Vec<String>) {
    let mut exercises: Vec<Exercise> = Vec::new();
    let mut errors = Vec::new();
    let mut seen: BTreeMap<String, String> = BTreeMap::new();
    let _ = crate::ordered::run(
        problems.len(),
        jobs,
        |i| {
            crate::guarded(|| load(&problems[i])).unwrap_or_else(|what| {
                let name = problems[i].display().to_string();
                Err(crate::panicked(&name, &what, "this problem file"))
            })
        },
        |_, loaded: Result<Exercise, String>| -> Result<(), ()> {
            match loaded {
                Ok(e) if seen.contains_key(&e.id) => errors.push(format!(
                    "{}: another problem file, {}, has the name `{}`: answers could not tell \
                     them apart (rename one)",
                    e.file, seen[&e.id], e.id
                )),
                Ok(e) => {
                    seen.insert(e.id.clone(), e.file.clone());
                    exercises.push(e);
                }
                Err(e) => errors.push(e),
            }
            Ok(())
        },
    );
    (exercises, errors)
}

/// Loads, reads the rubric of, and solves one problem file.
fn load(path: &Path) -> Result<Exercise, String> {
    #[cfg(debug_assertions)]
    crate::injected_panic(path);
    let problem = solve::problem::load(path).map_err(|e| e.to_string())?;
    let Some(table) = &problem.doc.expect else {
        return Err(format!(
            "{}: no [expect] block: `solve grade` takes the items to grade, their points \
             and tolerances from it\n  hint: add an [expect] block (see docs/grading.md)",
            problem.file
        ));
    };
    let items = check::expectations(table, &problem.file).map_err(|e| e.to_string())?;
    let report = crate::solve_checked(&problem).map_err(|e| format!("{e:#}"))?;
    check::validate(&report, &items, &problem.file).map_err(|e| e.to_string())?;
    let warnings = check::check(&report, &items, 6)
        .into_iter()
        .filter(|r| !r.pass)
        .map(|r| {
            format!(
                "{}: the solver computes {} = {}, the [expect] block says {}: answers are \
                 graded against the computed value",
                problem.file, r.path, r.computed, r.expected
            )
        })
        .collect();
    let id = path.file_stem().map_or_else(
        || problem.file.clone(),
        |s| s.to_string_lossy().into_owned(),
    );
    Ok(Exercise {
        id,
        file: problem.file.clone(),
        report,
        items,
        warnings,
    })
}
