//! `solve grade PROBLEM... --answers DIR`: a gradebook of many students' answers.
//!
//! Each problem file is solved once; its `[expect]` block is the rubric (the items
//! asked, their `points`, `tolerance` and bands of `partial` credit, see
//! [`solve::check`]), and an answer is compared with the value the solver computes
//! (the very comparison of `--check --answers`). Students are the entries of DIR
//! ([`answers`]); they are graded in parallel (`--jobs`) and written one at a time in
//! the order of their names, each dropped once written, so memory does not grow with
//! their number. Whatever is wrong with one student's answers is reported on that
//! student's row and the others go on; a problem file that cannot be graded is
//! reported on standard error and left out.

mod answers;
mod book;
mod mark;
mod rubric;

use crate::cli::{GradeArgs, GradeFormat};
use crate::streams::{Stop, Streams};
use crate::{ordered, progress};

pub use book::schema;

/// Runs `solve grade`; returns the exit status (0 every answers file read, 1 some
/// answers file malformed, 2 a problem file left out or bad options).
pub fn run(args: &GradeArgs, streams: &mut Streams) -> Result<u8, Stop> {
    let jobs = crate::cli::jobs(args.jobs);
    let (exercises, errors) = rubric::load_all(&args.problems, jobs);
    for e in &errors {
        streams.err(&format!("error: {e}\n"))?;
    }
    let mut worst = if errors.is_empty() { 0 } else { 2 };
    for w in exercises.iter().flat_map(|e| &e.warnings) {
        streams.err(&format!("warning: {w}\n"))?;
    }
    if exercises.is_empty() {
        streams.err("error: no problem file can be graded: there is no gradebook\n")?;
        return Ok(2);
    }
    let students = match answers::students(&args.answers) {
        Ok(s) => s,
        Err(e) => {
            streams.err(&format!("error: {e}\n"))?;
            return Ok(2);
        }
    };
    match write_book(args, jobs, &exercises, &students, streams) {
        Ok(status) => worst = worst.max(status),
        Err(Stop::Closed) => return Ok(worst),
        Err(e) => return Err(e),
    }
    Ok(worst)
}

/// Grades every student (in parallel) and writes the gradebook in their order.
fn write_book(
    args: &GradeArgs,
    jobs: usize,
    exercises: &[rubric::Exercise],
    students: &[answers::Student],
    streams: &mut Streams,
) -> Result<u8, Stop> {
    let mut book = book::Writer::new(args.format, exercises);
    streams.out(&book.head())?;
    let bar = args.format != GradeFormat::Json && students.len() > 1;
    streams.progress = bar.then(|| progress::Bar::new(students.len() as u64, "students"));
    let mut worst = 0;
    let run = ordered::run(
        students.len(),
        jobs,
        |i| mark::student(&students[i], exercises),
        |_, graded| {
            worst = worst.max(graded.status());
            let text = book.student(&graded);
            streams.out(&text)?;
            streams.tick();
            Ok(())
        },
    );
    streams.finish_progress();
    run?;
    streams.out(&book.end())?;
    Ok(worst)
}
