//! Readers shared by the solvers' input passes: values of the file turned into numbers,
//! with the checks every solver makes the same way.

use super::value::NumOrVec;
use super::Env;
use crate::error::InputError;

/// A per-joint vector from one value (repeated) or a list of exactly `n`.
pub fn per_joint(env: &Env, v: &NumOrVec, key: &str, n: usize) -> Result<Vec<f64>, InputError> {
    match v {
        NumOrVec::One(x) => Ok(vec![env.num(x, key)?; n]),
        NumOrVec::Many(xs, span) => {
            if xs.len() != n {
                return Err(env.problem.error(
                    key,
                    span.clone(),
                    format!("has {} entries, expected {n}", xs.len()),
                    Some(format!(
                        "give one value for all, or {n} values (one per joint)"
                    )),
                ));
            }
            xs.iter()
                .enumerate()
                .map(|(i, x)| env.num(x, &format!("{key}[{i}]")))
                .collect()
        }
    }
}

/// Like [`per_joint`], and every entry must be > 0.
pub fn positive_per_joint(
    env: &Env,
    v: &NumOrVec,
    key: &str,
    n: usize,
) -> Result<Vec<f64>, InputError> {
    let out = per_joint(env, v, key, n)?;
    if let Some((i, x)) = out.iter().enumerate().find(|(_, x)| **x <= 0.0) {
        return Err(env.problem.error(
            key,
            v.span(),
            format!("entry {} is {x}: a bound must be > 0", i + 1),
            Some("give positive bounds".into()),
        ));
    }
    Ok(out)
}
