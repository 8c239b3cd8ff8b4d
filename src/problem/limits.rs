//! The documented input limits (README, "Limits"): what one problem file may hold so that
//! a single run stays within about 200 MB of memory and a few seconds. Beyond a limit the
//! file is refused (exit 2) with the key and the limit named, before anything is solved.
//!
//! Peak memory measured with `/usr/bin/time -v` on the release build: TOML parsing costs
//! up to about 300 bytes per byte of file (512 KiB of nested inline tables `{a={b=[1]}}`
//! peaked at 157 MB, of inline tables `{a=1}` at 114 MB, of integer arrays at 52 MB), so
//! files are limited to 512 KiB; a 4 MB array peaked at 333 MB before these limits (40 MB
//! at 4.9 GB as filed), and both are now refused in 4 MB. A `time_scaling` grid of 50 000
//! samples peaks at 33 MB for one joint and 110 MB for 16 joints with `--plot` and JSON
//! output (1 000 000 samples of one joint peaked at 553 MB before).

use super::Problem;
use crate::error::InputError;

/// Largest problem file [bytes]: 512 KiB, about 140 times the largest shipped problem
/// file.
pub const MAX_FILE_BYTES: u64 = 1 << 19;

/// Most entries in any one TOML array (a list, a matrix row, the rows of a matrix, the
/// links of a robot, an `[expect]` array).
pub const MAX_ARRAY_LEN: usize = 1000;

/// Longest string [characters]: an expression, a name, a title or a description (the
/// grammar's limit on an expression, shared by every string).
pub use crate::symbolic::grammar::MAX_TEXT_CHARS;

/// Most symbols in `[symbols]`: a numeric solver runs once per free symbol to find the
/// parametric factors.
pub const MAX_SYMBOLS: usize = 100;

/// Most links of a `[robot]` (the course's arms have at most 7).
pub const MAX_LINKS: usize = 16;

/// Largest `trajectory.samples` (the time grid of `time_scaling`; default 400): with
/// [`MAX_LINKS`] joints the run stays near 50 MB, and a Cartesian path (an inverse
/// kinematics per sample) under two seconds.
pub const MAX_SAMPLES: i64 = 20_000;

/// Refuses a file larger than [`MAX_FILE_BYTES`]; `len` is its size in bytes.
pub fn check_size(file: &str, len: u64) -> Result<(), InputError> {
    if len <= MAX_FILE_BYTES {
        return Ok(());
    }
    Err(InputError {
        file: file.into(),
        key: String::new(),
        position: None,
        message: format!(
            "the file has {} bytes, more than the limit of {MAX_FILE_BYTES} bytes (512 KiB)",
            if len == MAX_FILE_BYTES + 1 {
                format!("at least {len}")
            } else {
                len.to_string()
            }
        ),
        hint: Some("a problem file holds one exercise; see \"Limits\" in the README".into()),
    })
}

/// Refuses an array longer than [`MAX_ARRAY_LEN`] or a string longer than
/// [`MAX_TEXT_CHARS`] anywhere in the parsed document, naming its key path.
pub fn check_document(file: &str, doc: &toml_edit::Table) -> Result<(), InputError> {
    // An explicit stack, depth first: the walk cannot overflow however deep the nesting.
    // The key path is kept as segments (`path[..depth]`) and written only for an error.
    let mut stack: Vec<(usize, Seg, Node)> = Vec::new();
    push_table(&mut stack, 0, doc.iter());
    let mut path: Vec<Seg> = Vec::new();
    while let Some((depth, seg, node)) = stack.pop() {
        path.truncate(depth);
        path.push(seg);
        let too_long = |message: String, hint: &str| InputError {
            file: file.into(),
            key: path_text(&path),
            position: None,
            message,
            hint: Some(format!("{hint}; see \"Limits\" in the README")),
        };
        let (len, text) = expand(&mut stack, depth, node);
        if len > MAX_ARRAY_LEN {
            return Err(too_long(
                format!("the array has {len} entries, more than the limit of {MAX_ARRAY_LEN}"),
                "give at most that many entries",
            ));
        }
        if let Some(s) = text.filter(|s| s.len() > MAX_TEXT_CHARS) {
            let n = s.chars().count();
            if n > MAX_TEXT_CHARS {
                return Err(too_long(
                    format!(
                        "the string has {n} characters, more than the limit of {MAX_TEXT_CHARS}"
                    ),
                    "shorten it (an expression can use declared symbols for its parts)",
                ));
            }
        }
    }
    Ok(())
}

/// Pushes the children of `node` (at `depth + 1`); returns its length as an array (0
/// otherwise) and its text as a string.
fn expand<'a>(
    stack: &mut Vec<(usize, Seg<'a>, Node<'a>)>,
    depth: usize,
    node: Node<'a>,
) -> (usize, Option<&'a str>) {
    match node {
        Node::Item(toml_edit::Item::Value(v)) | Node::Value(v) => match v {
            toml_edit::Value::Array(a) => {
                let items = a.iter().map(Node::Value).enumerate();
                stack.extend(items.map(|(i, x)| (depth + 1, Seg::Index(i), x)));
                (a.len(), None)
            }
            toml_edit::Value::InlineTable(t) => {
                let items = t
                    .iter()
                    .map(|(k, x)| (depth + 1, Seg::Key(k), Node::Value(x)));
                stack.extend(items);
                (0, None)
            }
            toml_edit::Value::String(s) => (0, Some(s.value().as_str())),
            _ => (0, None),
        },
        Node::Item(toml_edit::Item::Table(t)) | Node::Table(t) => {
            push_table(stack, depth + 1, t.iter());
            (0, None)
        }
        Node::Item(toml_edit::Item::ArrayOfTables(a)) => {
            let items = a.iter().map(Node::Table).enumerate();
            stack.extend(items.map(|(i, x)| (depth + 1, Seg::Index(i), x)));
            (a.len(), None)
        }
        Node::Item(toml_edit::Item::None) => (0, None),
    }
}

/// One step of a key path: a key of a table, or an index into an array.
#[derive(Clone, Copy)]
enum Seg<'a> {
    Key(&'a str),
    Index(usize),
}

/// A node of the parsed document: a table entry, or a value inside an array or an inline
/// table.
#[derive(Clone, Copy)]
enum Node<'a> {
    Item(&'a toml_edit::Item),
    Value(&'a toml_edit::Value),
    Table(&'a toml_edit::Table),
}

fn push_table<'a>(
    stack: &mut Vec<(usize, Seg<'a>, Node<'a>)>,
    depth: usize,
    entries: impl Iterator<Item = (&'a str, &'a toml_edit::Item)>,
) {
    stack.extend(entries.map(|(k, x)| (depth, Seg::Key(k), Node::Item(x))));
}

/// `a.b[2].c`, as messages name a key.
fn path_text(path: &[Seg]) -> String {
    let mut out = String::new();
    for (i, seg) in path.iter().enumerate() {
        match seg {
            Seg::Key(k) if i == 0 => out.push_str(k),
            Seg::Key(k) => {
                out.push('.');
                out.push_str(k);
            }
            Seg::Index(n) => out.push_str(&format!("[{n}]")),
        }
    }
    out
}

/// The limits on counts that the schema knows: symbols, links, samples.
pub fn check_counts(p: &Problem) -> Result<(), InputError> {
    if p.symbols.len() > MAX_SYMBOLS {
        return Err(p.error(
            "symbols",
            0..0,
            format!(
                "{} symbols, more than the limit of {MAX_SYMBOLS}",
                p.symbols.len()
            ),
            Some("give values to the symbols that are data; see \"Limits\" in the README".into()),
        ));
    }
    if let Some(r) = &p.doc.robot {
        let n = r.links.get_ref().len();
        if n > MAX_LINKS {
            return Err(p.error(
                "robot.links",
                r.links.span(),
                format!("{n} links, more than the limit of {MAX_LINKS}"),
                Some("see \"Limits\" in the README".into()),
            ));
        }
    }
    if let Some(s) = p.doc.trajectory.as_ref().and_then(|t| t.samples.as_ref()) {
        if *s.get_ref() > MAX_SAMPLES {
            return Err(p.error(
                "trajectory.samples",
                s.span(),
                format!(
                    "{} samples, more than the limit of {MAX_SAMPLES}",
                    s.get_ref()
                ),
                Some(format!(
                    "give at most {MAX_SAMPLES} (the grid is refined by golden-section search, \
                     so the default 400 is usually enough)"
                )),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key_of(text: &str) -> String {
        let doc = toml_edit::ImDocument::parse(text).unwrap();
        check_document("f.toml", doc.as_table()).unwrap_err().key
    }

    #[test]
    fn the_key_path_of_a_refused_value_is_written_as_messages_name_it() {
        let long = format!("\"{}\"", "x".repeat(MAX_TEXT_CHARS + 1));
        let many = vec!["1"; MAX_ARRAY_LEN + 1].join(", ");
        let t = format!("a = 1\n[[s]]\nb = 2\n[[s]]\nq = [[1, 2], [3, {{ c = {long} }}]]\n");
        assert_eq!(key_of(&t), "s[1].q[1][1].c");
        assert_eq!(key_of(&format!("[x.y]\nz = [{many}]\n")), "x.y.z");
        assert_eq!(
            key_of(&format!("p = {long}\n[t]\nu = {{ v = [{many}] }}\n")),
            "t.u.v"
        );
        let ok = format!(
            "a = [{}]\nb = \"{}\"\n",
            vec!["1"; MAX_ARRAY_LEN].join(","),
            "é".repeat(MAX_TEXT_CHARS)
        );
        let doc = toml_edit::ImDocument::parse(ok.as_str()).unwrap();
        assert!(check_document("f.toml", doc.as_table()).is_ok());
    }
}
