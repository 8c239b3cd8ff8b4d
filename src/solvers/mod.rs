//! The solvers, one module per exercise kind, and the driver that runs them.
//!
//! A numeric solver is a function of an [`Env`] (every symbol bound to a number) that
//! returns a [`Report`]; when the problem has free symbols, [`solve`] runs it at probe
//! values and derives each result's parametric factor (`m·l²`), verifying homogeneity
//! at an independent point. Symbolic solvers carry the symbols exactly themselves.

pub mod cooperative;
pub mod dynamic_model;
pub mod linear_system;
pub mod redundancy;
pub mod simulation;
pub mod time_scaling;

use crate::error::InputError;
use crate::problem::{Env, Problem};
use crate::report::{Factor, Report};
use std::collections::BTreeMap;

/// How a solver treats free symbols.
pub enum Mode {
    /// Evaluated numerically; factors derived by probing.
    Numeric(fn(&Env) -> anyhow::Result<Report>),
    /// Carries the symbols exactly.
    Symbolic(fn(&Problem) -> anyhow::Result<Report>),
}

/// A solver the `solver` key can name.
pub struct Solver {
    pub name: &'static str,
    pub summary: &'static str,
    pub mode: Mode,
}

/// Every solver, by name.
pub const SOLVERS: &[Solver] = &[
    Solver {
        name: "redundancy",
        summary: "redundancy resolution for a task of a redundant robot",
        mode: Mode::Numeric(redundancy::solve),
    },
    Solver {
        name: "simulation",
        summary: "closed-loop simulation of a torque control law",
        mode: Mode::Numeric(simulation::solve),
    },
    Solver {
        name: "time_scaling",
        summary:
            "torques along a trajectory, minimum time and uniform time scaling under torque bounds",
        mode: Mode::Numeric(time_scaling::solve),
    },
    Solver {
        name: "cooperative",
        summary:
            "minimum-time transport of a payload by Cartesian robots with minimum internal forces",
        mode: Mode::Numeric(cooperative::solve),
    },
    Solver {
        name: "dynamic_model",
        summary: "exact symbolic M(q), c(q, q̇), g(q), linear parametrization, equilibria",
        mode: Mode::Symbolic(dynamic_model::solve),
    },
    Solver {
        name: "linear_system",
        summary: "linear mechanical systems under feedback: equilibria, Lyapunov, Routh, transfer functions",
        mode: Mode::Symbolic(linear_system::solve),
    },
];

/// The probe value each free symbol takes, in turn, to reveal its exponent.
const PROBE: f64 = 1.37;

/// Runs the solver the problem names.
pub fn solve(problem: &Problem) -> anyhow::Result<Report> {
    let name = problem.solver();
    let Some(solver) = SOLVERS.iter().find(|s| s.name == name) else {
        let known: Vec<&str> = SOLVERS.iter().map(|s| s.name).collect();
        return Err(problem
            .error(
                "solver",
                problem.doc.solver.span(),
                format!("unknown solver `{name}`"),
                Some(format!("use one of: {}", known.join(", "))),
            )
            .into());
    };
    let mut report = match solver.mode {
        Mode::Symbolic(f) => f(problem)?,
        Mode::Numeric(f) => numeric(problem, f)?,
    };
    report.title = problem.title();
    report.solver = name.to_string();
    report.file = problem.file.clone();
    Ok(report)
}

fn numeric(problem: &Problem, f: fn(&Env) -> anyhow::Result<Report>) -> anyhow::Result<Report> {
    let free = problem.free_symbols();
    let base = f(&Env::new(problem, &|_| 1.0)?)?;
    if free.is_empty() {
        return Ok(base);
    }
    let mut probes = Vec::new();
    for s in &free {
        let env = Env::new(problem, &|n| if n == s { PROBE } else { 1.0 })?;
        probes.push(f(&env)?);
    }
    // An independent point where every symbol differs, to verify the monomials.
    let check_values: BTreeMap<String, f64> = free
        .iter()
        .enumerate()
        .map(|(i, s)| (s.clone(), 0.73 + 0.41 * i as f64))
        .collect();
    let check = f(&Env::new(problem, &|n| {
        check_values.get(n).copied().unwrap_or(1.0)
    })?)?;
    Ok(with_factors(base, &free, &probes, &check, &check_values))
}

/// Sets each numeric item's factor from the probe runs.
fn with_factors(
    mut base: Report,
    free: &[String],
    probes: &[Report],
    check: &Report,
    check_values: &BTreeMap<String, f64>,
) -> Report {
    base.symbols = free.to_vec();
    let paths: Vec<String> = base.items().map(|(p, _)| p).collect();
    for path in paths {
        let item = base.item(&path).expect("path from the report");
        if !item.value.is_numeric() {
            continue;
        }
        let xb = item.value.numbers();
        let mut halves = BTreeMap::new();
        let mut ok = true;
        for (s, probe) in free.iter().zip(probes) {
            let xs = probe.item(&path).map(|i| i.value.numbers());
            match xs.and_then(|xs| exponent(&xb, &xs)) {
                Some(e) => {
                    halves.insert(s.clone(), e);
                }
                None => ok = false,
            }
        }
        let factor = if ok {
            let scale: f64 = halves
                .iter()
                .map(|(s, e)| check_values[s].powf(*e as f64 / 2.0))
                .product();
            let xc = check.item(&path).map(|i| i.value.numbers());
            let max = xb.iter().fold(0.0f64, |m, x| m.max(x.abs())) * scale;
            let verified = xc.is_some_and(|xc| {
                xc.len() == xb.len()
                    && xb
                        .iter()
                        .zip(&xc)
                        .all(|(b, c)| (b * scale - c).abs() <= 1e-8 * max.max(1e-300))
            });
            if verified {
                Factor::from_halves(halves)
            } else {
                Factor::NotMonomial
            }
        } else {
            Factor::NotMonomial
        };
        set_factor(&mut base, &path, factor);
    }
    let at = format!(
        "numbers at {} = 1; each result above gives its factor",
        free.join(" = ")
    );
    for t in base.sections.iter_mut().flat_map(|s| s.tables.iter_mut()) {
        t.title = if t.title.is_empty() {
            format!("({at})")
        } else {
            format!("{} ({at})", t.title)
        };
    }
    if base
        .items()
        .any(|(_, i)| i.value.is_numeric() && !i.factor.is_one())
    {
        base.notes.push(format!(
            "Parametric factors derived by the program: results computed at {} = 1, each factor's \
             exponents read from runs with one symbol at {PROBE} and verified at an independent point.",
            free.join(" = ")
        ));
    }
    base
}

/// The exponent (in halves) of a probe symbol: x_probe = PROBE^(e/2) x_base for every
/// entry, with zeros staying zero.
fn exponent(xb: &[f64], xs: &[f64]) -> Option<i32> {
    if xb.len() != xs.len() {
        return None;
    }
    let mb = xb.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let ms = xs.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if mb == 0.0 && ms == 0.0 {
        return Some(0);
    }
    let mut found: Option<i32> = None;
    for (b, s) in xb.iter().zip(xs) {
        if b.abs() <= 1e-10 * mb {
            if s.abs() > 1e-8 * ms {
                return None;
            }
            continue;
        }
        let r = s / b;
        if r <= 0.0 {
            return None;
        }
        let e2 = 2.0 * r.ln() / PROBE.ln();
        let rounded = e2.round();
        if (e2 - rounded).abs() > 1e-6 {
            return None;
        }
        match found {
            None => found = Some(rounded as i32),
            Some(f) if f == rounded as i32 => {}
            Some(_) => return None,
        }
    }
    found.or(Some(0))
}

fn set_factor(r: &mut Report, path: &str, f: Factor) {
    let (sec, key) = path.split_once('.').expect("paths are section.key");
    if let Some(i) = r
        .sections
        .iter_mut()
        .filter(|s| s.id == sec)
        .flat_map(|s| s.items.iter_mut())
        .find(|i| i.key == key)
    {
        i.factor = f;
    }
}

/// Helper for solvers: exit 2 instead of a report that holds a non-finite number (an
/// item, a table cell, a plotted point or a number written in a text), naming the first
/// such result. The last guard of a numeric solver whose inputs are finite but whose
/// arithmetic can still overflow (1e308 masses, 1e-300 durations).
pub fn ensure_finite(report: &Report) -> anyhow::Result<()> {
    match first_non_finite(report) {
        None => Ok(()),
        Some(what) => Err(crate::error::unsolvable(
            format!(
                "{what} is not a finite number: the inputs are beyond the range of f64 arithmetic"
            ),
            Some("give lengths, masses, gravity, bounds and durations physical magnitudes".into()),
        )),
    }
}

/// The first result of `report` that is NaN or infinite, described for a message.
fn first_non_finite(report: &Report) -> Option<String> {
    let bad_text = |t: &str| {
        t.contains('∞')
            || t.split(|c: char| !c.is_alphanumeric())
                .any(|w| w == "NaN" || w == "inf")
    };
    for s in &report.sections {
        for i in &s.items {
            if i.value.numbers().iter().any(|x| !x.is_finite()) || bad_text(&i.label) {
                return Some(format!("the result `{}.{}` ({})", s.id, i.key, i.label));
            }
        }
        for t in &s.tables {
            let cell_bad = |c: &crate::report::Cell| match c {
                crate::report::Cell::Num(x) => !x.is_finite(),
                crate::report::Cell::Text(t) => bad_text(t),
            };
            if t.rows.iter().flatten().any(cell_bad) || bad_text(&t.title) {
                return Some(format!("an entry of the table `{}.{}`", s.id, t.id));
            }
        }
        if s.notes.iter().any(|n| bad_text(n)) {
            return Some(format!("a number in the notes of `{}`", s.id));
        }
    }
    for se in &report.series {
        let pts = se.x.iter().chain(se.lines.iter().flat_map(|l| &l.y));
        if pts.chain(&se.bounds).any(|x| !x.is_finite()) || bad_text(&se.title) {
            return Some(format!("a point of the plot `{}`", se.id));
        }
    }
    report
        .notes
        .iter()
        .any(|n| bad_text(n))
        .then(|| "a number in the notes".to_string())
}

/// Helper for solvers: an input error for a key without a known position.
pub fn key_error(
    problem: &Problem,
    key: &str,
    message: impl Into<String>,
    hint: Option<&str>,
) -> InputError {
    InputError {
        file: problem.file.clone(),
        key: key.into(),
        position: None,
        message: message.into(),
        hint: hint.map(str::to_string),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponents_from_probes() {
        let p2 = PROBE * PROBE;
        assert_eq!(exponent(&[1.0, -2.0, 0.0], &[p2, -2.0 * p2, 0.0]), Some(4));
        assert_eq!(exponent(&[1.0, 2.0], &[1.0 / PROBE, 2.0 / PROBE]), Some(-2));
        assert_eq!(exponent(&[1.0], &[PROBE.sqrt()]), Some(1));
        assert_eq!(exponent(&[1.0, 1.0], &[PROBE, p2]), None);
        assert_eq!(exponent(&[1.0], &[-PROBE]), None);
        assert_eq!(exponent(&[0.0], &[0.0]), Some(0));
    }
}
