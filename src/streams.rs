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

use std::io::{self, Write};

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
}

impl Streams {
    /// Writes `text` to standard output and flushes it.
    pub fn out(&mut self, text: &str) -> Result<(), Stop> {
        let mut o = io::stdout().lock();
        match o.write_all(text.as_bytes()).and_then(|()| o.flush()) {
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
        match io::stderr().lock().write_all(text.as_bytes()) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Err(Stop::Closed),
            Err(_) => {
                self.stderr_failed = true;
                Ok(())
            }
        }
    }
}
