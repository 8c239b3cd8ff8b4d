//! Standard output and standard error, written without ever panicking (`println!`
//! panics when the stream is closed or full).
//!
//! - A closed stream (`solve … | head -1`: the reader went away, `EPIPE`) ends the run
//!   quietly: no message, no further file solved, and the exit status of the files
//!   handled so far.
//! - Any other failure of standard output (`> /dev/full`: no space left) ends the run
//!   with exit 2 and the reason on standard error.
//! - A failure of standard error (`2> /dev/full`) cannot be reported anywhere: the run
//!   goes on writing its results, and exits with status 2 at the end.
//!
//! A batch's progress bar (see [`crate::progress`]) is cleared before each write.

use std::io::{self, IsTerminal, Write};

/// Why the run must stop writing.
#[derive(Debug)]
pub enum Stop {
    /// The reader closed the pipe: end quietly.
    Closed,
    /// Standard output cannot be written (the reason has been reported on stderr).
    Failed,
}

/// The two output streams of the run.
#[derive(Debug, Default)]
pub struct Streams {
    /// Standard error failed once: exit 2 at the end, write nothing more to it.
    pub stderr_failed: bool,
    /// The bar of a batch (drawn on a terminal after a second).
    pub progress: Option<crate::progress::Bar>,
}

impl Streams {
    /// One more item of the batch written.
    pub fn tick(&mut self) {
        if let Some(bar) = &mut self.progress {
            bar.tick();
        }
    }

    /// Removes the bar (at the end of the batch).
    pub fn finish_progress(&mut self) {
        if let Some(bar) = self.progress.take() {
            bar.finish();
        }
    }

    /// Runs a write with the bar cleared.
    fn suspended<R>(&self, f: impl FnOnce() -> R) -> R {
        match &self.progress {
            Some(bar) => bar.suspend(f),
            None => f(),
        }
    }

    /// Writes `text` to standard output and flushes it.
    pub fn out(&mut self, text: &str) -> Result<(), Stop> {
        let written = self.suspended(|| {
            let mut o = io::stdout().lock();
            o.write_all(text.as_bytes()).and_then(|()| o.flush())
        });
        match written {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Err(Stop::Closed),
            Err(e) => {
                self.err(&format!("error: cannot write to standard output: {e}\n"))?;
                Err(Stop::Failed)
            }
        }
    }

    /// Writes `text` to standard error; a closed pipe stops the run, any other
    /// failure is remembered (exit 2) and further messages are dropped.
    pub fn err(&mut self, text: &str) -> Result<(), Stop> {
        if self.stderr_failed {
            return Ok(());
        }
        match self.suspended(|| io::stderr().lock().write_all(text.as_bytes())) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Err(Stop::Closed),
            Err(_) => {
                self.stderr_failed = true;
                Ok(())
            }
        }
    }
}

/// The width the `--check` table fits into: `COLUMNS` when set (a number ≥ 20), else the
/// terminal's when standard output is one, else none (a pipe or a file gets whole lines).
pub fn width() -> Option<u16> {
    let columns = std::env::var("COLUMNS").ok();
    if let Some(n) = columns.and_then(|c| c.trim().parse::<u16>().ok()) {
        return Some(n.max(20));
    }
    if io::stdout().is_terminal() {
        // comfy-table asks the terminal (crossterm) when the table has no width set.
        return comfy_table::Table::new().width();
    }
    None
}

/// Whether to colour the output: never with `NO_COLOR` (set and not empty), always with
/// `CLICOLOR_FORCE` (set, not empty and not `0`), else only on a terminal that is not
/// `TERM=dumb`.
pub fn colour() -> bool {
    let set = |name: &str| std::env::var_os(name).is_some_and(|v| !v.is_empty());
    if set("NO_COLOR") {
        return false;
    }
    if set("CLICOLOR_FORCE") && std::env::var_os("CLICOLOR_FORCE").is_some_and(|v| v != "0") {
        return true;
    }
    io::stdout().is_terminal() && std::env::var_os("TERM").is_none_or(|t| t != "dumb")
}

/// Reads a problem file from standard input, with the size limit and the UTF-8 messages
/// of a file; `name` names it in messages.
pub fn read_stdin(name: &str) -> Result<String, solve::error::InputError> {
    // `/dev/stdin` is standard input as a file (a pipe, a file or a terminal), so the
    // reading, its limit and its messages are those of any problem file.
    #[cfg(unix)]
    {
        solve::problem::read_text(std::path::Path::new("/dev/stdin"), name)
    }
    #[cfg(not(unix))]
    {
        use std::io::Read;
        let mut text = String::new();
        io::stdin()
            .take(solve::problem::limits::MAX_FILE_BYTES + 1)
            .read_to_string(&mut text)
            .map_err(|e| solve::error::InputError {
                file: name.into(),
                key: String::new(),
                position: None,
                message: format!("cannot read standard input: {e}"),
                hint: None,
            })?;
        Ok(text)
    }
}
