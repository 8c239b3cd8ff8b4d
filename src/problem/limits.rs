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
pub fn check_document(file: &str, doc: &toml::Table) -> Result<(), InputError> {
    // An explicit stack: the walk cannot overflow however deep the nesting.
    let mut stack: Vec<(String, &toml::Value)> =
        doc.iter().map(|(k, v)| (k.clone(), v)).collect::<Vec<_>>();
    while let Some((key, v)) = stack.pop() {
        let too_long = |message: String, hint: &str| InputError {
            file: file.into(),
            key: key.clone(),
            position: None,
            message,
            hint: Some(format!("{hint}; see \"Limits\" in the README")),
        };
        match v {
            toml::Value::Array(a) => {
                if a.len() > MAX_ARRAY_LEN {
                    return Err(too_long(
                        format!(
                            "the array has {} entries, more than the limit of {MAX_ARRAY_LEN}",
                            a.len()
                        ),
                        "give at most that many entries",
                    ));
                }
                stack.extend(
                    a.iter()
                        .enumerate()
                        .map(|(i, x)| (format!("{key}[{i}]"), x)),
                );
            }
            toml::Value::Table(t) => {
                stack.extend(t.iter().map(|(k, x)| (format!("{key}.{k}"), x)));
            }
            toml::Value::String(s) if s.len() > MAX_TEXT_CHARS => {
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
            _ => {}
        }
    }
    Ok(())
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
