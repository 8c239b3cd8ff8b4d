//! The progress bar of a long batch: on standard error, only when it is a terminal,
//! and only once the batch has run for a second (a short batch never shows one). It
//! counts the files (or students) written so far; every other write to the two
//! streams clears it first and draws it again after ([`Bar::suspend`]), so it never
//! mixes with the output. JSON runs never create one.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// How long a batch runs before its bar is shown.
const DELAY: Duration = Duration::from_secs(1);

/// A bar that shows itself after [`DELAY`] on a terminal.
#[derive(Debug)]
pub struct Bar {
    bar: ProgressBar,
    start: Instant,
    terminal: bool,
    shown: bool,
}

impl Bar {
    /// A hidden bar for `n` items, named `what` (`files`, `students`).
    pub fn new(n: u64, what: &str) -> Bar {
        Bar::of(Some(n), what)
    }

    /// A hidden counter of items whose number is not known beforehand (a streamed list).
    pub fn open_ended(what: &str) -> Bar {
        Bar::of(None, what)
    }

    fn of(n: Option<u64>, what: &str) -> Bar {
        let bar = ProgressBar::with_draw_target(n, ProgressDrawTarget::hidden());
        let template = match n {
            Some(_) => format!("{{bar:40}} {{pos}}/{{len}} {what} ({{elapsed}}, {{eta}} left)"),
            None => format!("{{pos}} {what} ({{elapsed}})"),
        };
        if let Ok(style) = ProgressStyle::with_template(&template) {
            bar.set_style(style);
        }
        Bar {
            bar,
            start: Instant::now(),
            terminal: std::io::stderr().is_terminal(),
            shown: false,
        }
    }

    /// One more item done; shows the bar once the batch has run long enough.
    pub fn tick(&mut self) {
        self.bar.inc(1);
        if !self.shown && self.terminal && self.start.elapsed() >= DELAY {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            self.shown = true;
        }
    }

    /// Runs `f` (a write to either stream) with the bar cleared from the terminal.
    pub fn suspend<R>(&self, f: impl FnOnce() -> R) -> R {
        if self.shown {
            self.bar.suspend(f)
        } else {
            f()
        }
    }

    /// Removes the bar from the terminal.
    pub fn finish(&self) {
        if self.shown {
            self.bar.finish_and_clear();
        }
    }
}
