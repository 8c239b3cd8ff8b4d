//! `--files-from LIST`: the problem files of a batch named in a file (or on standard
//! input, `-`), one path per line, read as the batch goes (a few lines ahead of the
//! output, see [`crate::ordered`]), so that a batch of any length runs in constant
//! memory and is not limited by the size of a command line.
//!
//! A line is a path as it is (no quoting, spaces kept); a trailing `\r` (a list
//! written on Windows) is dropped. Blank lines and lines whose first non-blank
//! character is `#` are skipped. A line that cannot name a problem file (`-`, or a
//! line longer than [`MAX_LINE`]) becomes that entry's error, reported on its row;
//! a list that cannot be read further ends the batch with an error row.

use std::fs::File;
use std::io::{self, BufRead, BufReader, Read};
use std::path::PathBuf;

/// The longest line taken as a path [bytes] (paths are at most a few KiB): the budget
/// of one line, so that a list without line breaks cannot grow the memory.
pub const MAX_LINE: usize = 64 * 1024;

/// A listed entry: the path, or why the line names no problem file.
pub type Entry = Result<PathBuf, String>;

/// The entries of a list, read one line at a time.
pub struct FileList {
    /// The list's name in messages (`<stdin>` for `-`).
    name: String,
    reader: Box<dyn BufRead + Send>,
    line: usize,
    done: bool,
}

impl FileList {
    /// Opens the list `path` (`-`: standard input); the error names it.
    pub fn open(path: &std::path::Path) -> Result<FileList, String> {
        let (name, reader): (String, Box<dyn BufRead + Send>) = if path.as_os_str() == "-" {
            ("<stdin>".into(), Box::new(BufReader::new(io::stdin())))
        } else {
            let name = path.display().to_string();
            match File::open(path) {
                Ok(f) if f.metadata().is_ok_and(|m| m.is_dir()) => {
                    return Err(format!(
                        "{name}: --files-from: a folder, not a list of files"
                    ))
                }
                Ok(f) => (name, Box::new(BufReader::new(f))),
                Err(e) => return Err(format!("{name}: --files-from: cannot read the list: {e}")),
            }
        };
        Ok(FileList {
            name,
            reader,
            line: 0,
            done: false,
        })
    }

    /// The next line (without its line break), `None` at the end.
    fn next_line(&mut self) -> Option<Result<Vec<u8>, String>> {
        let mut buf = Vec::new();
        let limit = MAX_LINE as u64 + 1;
        match (&mut self.reader).take(limit).read_until(b'\n', &mut buf) {
            Ok(0) => None,
            Ok(_) => {
                self.line += 1;
                if buf.last() == Some(&b'\n') {
                    buf.pop();
                } else if buf.len() > MAX_LINE {
                    return Some(Err(format!(
                        "{}: line {}: longer than {MAX_LINE} bytes: not a path",
                        self.name, self.line
                    )));
                }
                if buf.last() == Some(&b'\r') {
                    buf.pop();
                }
                Some(Ok(buf))
            }
            Err(e) => Some(Err(format!(
                "{}: cannot read the list after line {}: {e}",
                self.name, self.line
            ))),
        }
    }

    /// The path a line names, or why it names none.
    fn entry(&self, bytes: Vec<u8>) -> Entry {
        if bytes == b"-" {
            return Err(format!(
                "{}: line {}: `-` (standard input) cannot be listed: name the file",
                self.name, self.line
            ));
        }
        path_of(bytes).map_err(|()| {
            format!(
                "{}: line {}: not a path in UTF-8 (this system takes only those)",
                self.name, self.line
            )
        })
    }
}

impl Iterator for FileList {
    type Item = Entry;

    fn next(&mut self) -> Option<Entry> {
        while !self.done {
            match self.next_line()? {
                Err(e) => {
                    // A list that cannot be read further ends here, with its error.
                    self.done = true;
                    return Some(Err(e));
                }
                Ok(bytes) if skipped(&bytes) => continue,
                Ok(bytes) => return Some(self.entry(bytes)),
            }
        }
        None
    }
}

/// A blank line, or a comment (`#` first after any blanks).
fn skipped(line: &[u8]) -> bool {
    match line.iter().find(|b| !b.is_ascii_whitespace()) {
        None => true,
        Some(b) => *b == b'#',
    }
}

#[cfg(unix)]
fn path_of(bytes: Vec<u8>) -> Result<PathBuf, ()> {
    use std::os::unix::ffi::OsStringExt;
    Ok(PathBuf::from(std::ffi::OsString::from_vec(bytes)))
}

#[cfg(not(unix))]
fn path_of(bytes: Vec<u8>) -> Result<PathBuf, ()> {
    String::from_utf8(bytes).map(PathBuf::from).map_err(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn list(text: &[u8]) -> Vec<Entry> {
        FileList {
            name: "L".into(),
            reader: Box::new(io::Cursor::new(text.to_vec())),
            line: 0,
            done: false,
        }
        .collect()
    }

    #[test]
    fn lines_are_paths_and_blanks_and_comments_are_skipped() {
        let got = list(b"a.toml\n\n  # a comment\nb c.toml\r\n  \nd.toml");
        let want: Vec<Entry> = ["a.toml", "b c.toml", "d.toml"]
            .iter()
            .map(|p| Ok(PathBuf::from(p)))
            .collect();
        assert_eq!(got, want);
    }

    #[test]
    fn a_dash_and_an_overlong_line_are_errors_of_their_rows() {
        let got = list(b"-\na.toml\n");
        assert_eq!(got.len(), 2);
        assert!(
            got[0].as_ref().unwrap_err().contains("L: line 1: `-`"),
            "{got:?}"
        );
        assert_eq!(got[1], Ok(PathBuf::from("a.toml")));
        let mut long = vec![b'x'; MAX_LINE + 10];
        long.extend_from_slice(b"\na.toml\n");
        let got = list(&long);
        assert_eq!(got.len(), 1, "the list ends at a line past the budget");
        assert!(
            got[0].as_ref().unwrap_err().contains("longer than"),
            "{got:?}"
        );
    }

    #[test]
    fn an_empty_list_has_no_entries() {
        assert!(list(b"").is_empty());
        assert!(list(b"\n# only a comment\n").is_empty());
    }
}
