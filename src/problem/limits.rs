//! The documented input limits (README, "Limits"): what one problem file may hold so that
//! a single run stays within about 200 MB of memory and a few seconds. Beyond a limit the
//! file is refused (exit 2) with the key and the limit named, before anything is solved.
//!
//! The figures, measured with `/usr/bin/time -v` on the release build: parsing costs
//! about 120 bytes of memory per byte of a TOML file made of short array entries (a 4 MB
//! array took 492 MB before these limits); a `time_scaling` grid costs about 0.7 kB per
//! sample for a 3-joint arm and grows linearly with the joints.

use super::Problem;
use crate::error::InputError;

/// Largest problem (or answers) file [bytes]: 1 MiB, about 300 times the largest shipped
/// problem file.
pub const MAX_FILE_BYTES: u64 = 1 << 20;

/// Most entries in any one TOML array (a list, a matrix row, the rows of a matrix, the
/// links of a robot, an `[expect]` array).
pub const MAX_ARRAY_LEN: usize = 1000;

/// Longest string [characters]: an expression, a name, a title or a description.
pub const MAX_TEXT_CHARS: usize = 10_000;

/// Most symbols in `[symbols]`: a numeric solver runs once per free symbol to find the
/// parametric factors.
pub const MAX_SYMBOLS: usize = 100;

/// Most links of a `[robot]` (the course's arms have at most 7).
pub const MAX_LINKS: usize = 16;

/// Largest `trajectory.samples` (the time grid of `time_scaling`; default 400): with
/// [`MAX_LINKS`] joints the grid stays under about 200 MB.
pub const MAX_SAMPLES: i64 = 50_000;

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
            "the file has {} bytes, more than the limit of {MAX_FILE_BYTES} bytes (1 MiB)",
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
