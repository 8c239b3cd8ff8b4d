//! The parametric-factor driver of the numeric solvers: a result parametric in free
//! symbols is computed at a base point and factored as Π sᵢ^(eᵢ/2) × numbers, each
//! exponent read from a run with one symbol scaled by [`PROBE`] and the monomial verified
//! at an independent point.
//!
//! The base point is every free symbol at 1 when the problem's own checks pass there.
//! When they fail (`inertia = "I - 10"`, a force bound `U` that cannot hold a weight `m g`
//! at U = m = 1), the driver looks for a point where they pass ([`candidates`]: each
//! symbol alone, then all together, scaled by 10, 100, 0.1, 0.01), within [`MAX_POINTS`]
//! points and [`SEARCH_BUDGET`]; a factored result's numbers are then the coefficients of
//! its factor, and the notes say at which point the other numbers are. When no point
//! passes, the error of the first point says that it arose at probe values and shows them.

use crate::error::{InputError, Unsolvable};
use crate::problem::{Env, Problem};
use crate::report::{Factor, Report};
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// The probe value each free symbol takes, in turn (relative to the base point), to
/// reveal its exponent.
pub const PROBE: f64 = 1.37;

/// Scales of the base point tried after every symbol at 1.
const SCALES: [f64; 4] = [10.0, 100.0, 0.1, 0.01];

/// Most base points tried.
pub const MAX_POINTS: usize = 40;

/// Time after the first run beyond which no further run starts: no further base point
/// is tried, and the factors of a point whose runs are not all done are not derived (its
/// results keep their numbers, marked as not monomials, and a note says why).
pub const SEARCH_BUDGET: Duration = Duration::from_secs(5);

/// A value for every free symbol.
type Point = BTreeMap<String, f64>;

/// A numeric solver.
pub type NumericSolver = fn(&Env) -> anyhow::Result<Report>;

/// A failed run and whether it used a probe value before failing.
type Failure = (anyhow::Error, bool);

/// Runs a numeric solver and, when the problem has free symbols, derives each result's
/// parametric factor.
pub fn numeric(problem: &Problem, f: NumericSolver) -> anyhow::Result<Report> {
    let free = problem.free_symbols();
    if free.is_empty() {
        return f(&Env::probing(problem, &|_| 1.0)?);
    }
    let mut deadline: Option<Instant> = None;
    let mut first_error: Option<anyhow::Error> = None;
    let mut fallback: Option<Runs> = None;
    let mut tried = 0;
    // Whether every failure so far had the same message (an error that does not
    // depend on the point is the file's, and is reported as it is).
    let mut same = true;
    for point in candidates(&free) {
        if tried >= MAX_POINTS || deadline.is_some_and(|d| Instant::now() > d) {
            break;
        }
        tried += 1;
        let result = run_at(problem, f, &point);
        let deadline = *deadline.get_or_insert_with(|| Instant::now() + SEARCH_BUDGET);
        match result {
            Ok(base) => {
                let runs = Runs::at(problem, f, &free, point, base, deadline);
                if runs.complete() {
                    return Ok(runs.report(&free, first_error.as_ref()));
                }
                fallback.get_or_insert(runs);
            }
            Err((e, touched)) if tried == 1 && !touched => return Err(e),
            Err((e, _)) => match &first_error {
                Some(first) => same &= format!("{first:#}") == format!("{e:#}"),
                None => first_error = Some(e),
            },
        }
    }
    if let Some(runs) = fallback {
        return Ok(runs.report(&free, first_error.as_ref()));
    }
    let e = first_error.expect("a point was tried and failed");
    if same && tried > 1 {
        return Err(e);
    }
    Err(at_probe_values(e, &free, tried))
}

/// One run at `point`.
fn run_at(problem: &Problem, f: NumericSolver, point: &Point) -> Result<Report, Failure> {
    let lookup = |n: &str| point.get(n).copied().unwrap_or(1.0);
    let env = Env::at_probe_point(problem, &lookup).map_err(|e| (e.error.into(), e.touched))?;
    f(&env).map_err(|e| (e, env.touched()))
}

/// The base points, in order: every symbol at 1; each symbol alone at each of
/// [`SCALES`]; every symbol together at each scale.
fn candidates(free: &[String]) -> impl Iterator<Item = Point> + '_ {
    let at = |scale: &dyn Fn(&str) -> f64| -> Point {
        free.iter().map(|s| (s.clone(), scale(s))).collect()
    };
    let ones = std::iter::once(at(&|_| 1.0));
    let single = free.iter().flat_map(move |s| {
        SCALES
            .iter()
            .map(move |k| at(&|n| if n == s { *k } else { 1.0 }))
    });
    let all = SCALES.iter().map(move |k| at(&|_| *k));
    let together = (free.len() > 1).then_some(all).into_iter().flatten();
    ones.chain(single).chain(together)
}

/// `m1 = m2 = 1, U = 100`: a point, equal values grouped in the order of the symbols.
fn point_text(free: &[String], point: &Point) -> String {
    let mut groups: Vec<(f64, Vec<&str>)> = Vec::new();
    for s in free {
        let v = point[s];
        match groups.iter_mut().find(|(x, _)| *x == v) {
            Some((_, names)) => names.push(s),
            None => groups.push((v, vec![s])),
        }
    }
    groups
        .iter()
        .map(|(v, names)| format!("{} = {v}", names.join(" = ")))
        .collect::<Vec<_>>()
        .join(", ")
}

fn is_ones(point: &Point) -> bool {
    point.values().all(|v| *v == 1.0)
}

/// The error of the first point, marked as arising at probe values (the file gives
/// the free symbols none), with what to do.
fn at_probe_values(mut e: anyhow::Error, free: &[String], tried: usize) -> anyhow::Error {
    let ones: Point = free.iter().map(|s| (s.clone(), 1.0)).collect();
    let prefix = format!(
        "at the probe values {} (the file gives {} no value)",
        point_text(free, &ones),
        free.join(", ")
    );
    let (them, values) = match free.len() {
        1 => ("its sign", "a value"),
        _ => ("their signs", "values"),
    };
    let extra = format!(
        "no probe point passed the problem's checks ({tried} tried, each free symbol between \
         0.01 and 100): give {} {values} in [symbols], or declare {them} (positive = true)",
        free.join(", ")
    );
    let join = |hint: &Option<String>| {
        Some(match hint {
            Some(h) => format!("{h}\n  hint: {extra}"),
            None => extra.clone(),
        })
    };
    if let Some(ie) = e.downcast_mut::<InputError>() {
        ie.message = format!("{prefix}: {}", ie.message);
        ie.hint = join(&ie.hint);
        return e;
    }
    if let Some(u) = e.downcast_mut::<Unsolvable>() {
        u.message = format!("{prefix}: {}", u.message);
        u.hint = join(&u.hint);
        return e;
    }
    e.context(format!("{prefix}; {extra}"))
}

/// The message of an error, for a note.
fn brief(e: &anyhow::Error) -> String {
    if let Some(ie) = e.downcast_ref::<InputError>() {
        format!("`{}`: {}", ie.key, ie.message)
    } else if let Some(u) = e.downcast_ref::<Unsolvable>() {
        u.message.clone()
    } else {
        e.to_string()
    }
}

/// The runs at one base point: the base, one per free symbol scaled by [`PROBE`], and
/// the check point (each symbol scaled by 0.73 + 0.41 i, i its index).
struct Runs {
    point: Point,
    base: Report,
    probes: Vec<Option<Report>>,
    /// The check point's scales (relative to the base) and the run there.
    ratios: Point,
    check: Option<Report>,
}

impl Runs {
    /// The runs at `point` (none starts after `deadline`).
    fn at(
        problem: &Problem,
        f: NumericSolver,
        free: &[String],
        point: Point,
        base: Report,
        deadline: Instant,
    ) -> Self {
        let run = |p: &Point| {
            (Instant::now() <= deadline)
                .then(|| run_at(problem, f, p).ok())
                .flatten()
        };
        let probes = free
            .iter()
            .map(|s| {
                let mut p = point.clone();
                *p.get_mut(s).expect("a free symbol") *= PROBE;
                run(&p)
            })
            .collect();
        let ratios: Point = free
            .iter()
            .enumerate()
            .map(|(i, s)| (s.clone(), 0.73 + 0.41 * i as f64))
            .collect();
        let at_check: Point = point
            .iter()
            .map(|(s, v)| (s.clone(), v * ratios[s]))
            .collect();
        let check = run(&at_check);
        Runs {
            point,
            base,
            probes,
            ratios,
            check,
        }
    }

    fn complete(&self) -> bool {
        self.check.is_some() && self.probes.iter().all(Option::is_some)
    }

    /// The base report with each numeric item's factor, the titles and notes that say
    /// where the numbers are; `failed_at_ones` is the error at every symbol = 1 when the
    /// base point is another.
    fn report(self, free: &[String], failed_at_ones: Option<&anyhow::Error>) -> Report {
        let Runs {
            point,
            mut base,
            probes,
            ratios,
            check,
        } = self;
        base.symbols = free.to_vec();
        let paths: Vec<String> = base.items().map(|(p, _)| p).collect();
        for path in paths {
            factor_item(
                &mut base,
                &path,
                free,
                &probes,
                check.as_ref(),
                &ratios,
                &point,
            );
        }
        let complete = check.is_some() && probes.iter().all(Option::is_some);
        annotate(&mut base, free, &point, failed_at_ones);
        if !complete {
            base.notes.push(format!(
                "Parametric factors: some of the runs with one symbol scaled by {PROBE} (or at \
                 the check point) failed or were not started within the time budget of {} s, \
                 so the results marked as not monomials hold the numbers at {}.",
                SEARCH_BUDGET.as_secs(),
                point_text(free, &point)
            ));
        }
        base
    }
}

/// Sets one item's factor from the probe runs and, at a base point other than every
/// symbol at 1, turns its numbers into the coefficients of the factor.
fn factor_item(
    base: &mut Report,
    path: &str,
    free: &[String],
    probes: &[Option<Report>],
    check: Option<&Report>,
    ratios: &Point,
    point: &Point,
) {
    let item = base.item(path).expect("path from the report");
    if !item.value.is_numeric() {
        return;
    }
    let xb = item.value.numbers();
    let mut halves = BTreeMap::new();
    for (s, probe) in free.iter().zip(probes) {
        let xs = probe
            .as_ref()
            .and_then(|p| p.item(path))
            .map(|i| i.value.numbers());
        match xs.and_then(|xs| exponent(&xb, &xs)) {
            Some(e) => halves.insert(s.clone(), e),
            None => return set_factor(base, path, Factor::NotMonomial, None),
        };
    }
    let power = |at: &Point| -> f64 {
        halves
            .iter()
            .map(|(s, e)| at[s].powf(*e as f64 / 2.0))
            .product()
    };
    let scale = power(ratios);
    let xc = check.and_then(|c| c.item(path)).map(|i| i.value.numbers());
    let max = xb.iter().fold(0.0f64, |m, x| m.max(x.abs())) * scale;
    let verified = xc.is_some_and(|xc| {
        xc.len() == xb.len()
            && xb
                .iter()
                .zip(&xc)
                .all(|(b, c)| (b * scale - c).abs() <= 1e-8 * max.max(1e-300))
    });
    if !verified {
        return set_factor(base, path, Factor::NotMonomial, None);
    }
    let at_base = power(point);
    let coefficients = (!is_ones(point) && at_base.is_finite() && at_base > 0.0)
        .then(|| xb.iter().map(|x| x / at_base).collect::<Vec<f64>>());
    set_factor(base, path, Factor::from_halves(halves), coefficients);
}

/// The tables' titles and the notes: where the numbers were computed.
fn annotate(
    base: &mut Report,
    free: &[String],
    point: &Point,
    failed_at_ones: Option<&anyhow::Error>,
) {
    let here = point_text(free, point);
    let at = format!("numbers at {here}; each result above gives its factor");
    for t in base.sections.iter_mut().flat_map(|s| s.tables.iter_mut()) {
        t.title = if t.title.is_empty() {
            format!("({at})")
        } else {
            format!("{} ({at})", t.title)
        };
    }
    if !base
        .items()
        .any(|(_, i)| i.value.is_numeric() && !i.factor.is_one())
    {
        return;
    }
    if is_ones(point) {
        base.notes.push(format!(
            "Parametric factors derived by the program: results computed at {here}, each \
             factor's exponents read from runs with one symbol at {PROBE} and verified at an \
             independent point."
        ));
        return;
    }
    let why = failed_at_ones.map_or_else(
        || "the runs around every symbol = 1 fail".to_string(),
        |e| {
            format!(
                "at every symbol = 1 the problem's checks fail ({})",
                brief(e)
            )
        },
    );
    base.notes.push(format!(
        "Parametric factors derived by the program: {why}, so the results were computed at \
         the probe point {here}; each factor's exponents read from runs with one symbol \
         scaled by {PROBE} there and verified at an independent point. The \
         numbers of a result with a factor are the coefficients of that factor; tables and \
         results that are not monomials hold the numbers at {here}."
    ));
}

/// The exponent (in halves) of a probe symbol: x_probe = PROBE^(e/2) x_base for every
/// entry, with zeros staying zero. `None` when the ratios disagree, a number is not
/// finite, or the exponent is beyond ±32 (no course result has such a power).
pub fn exponent(xb: &[f64], xs: &[f64]) -> Option<i32> {
    if xb.len() != xs.len() || xb.iter().chain(xs).any(|x| !x.is_finite()) {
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
        if (e2 - rounded).abs() > 1e-6 || rounded.abs() > 64.0 {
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

/// Sets an item's factor and, when given, its numbers.
fn set_factor(r: &mut Report, path: &str, f: Factor, numbers: Option<Vec<f64>>) {
    let (sec, key) = path.split_once('.').expect("paths are section.key");
    if let Some(i) = r
        .sections
        .iter_mut()
        .filter(|s| s.id == sec)
        .flat_map(|s| s.items.iter_mut())
        .find(|i| i.key == key)
    {
        i.factor = f;
        if let Some(xs) = numbers {
            i.value = i.value.with_numbers(&xs);
        }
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

    #[test]
    fn non_finite_or_huge_ratios_give_no_exponent() {
        assert_eq!(exponent(&[f64::NAN], &[1.0]), None);
        assert_eq!(exponent(&[1.0], &[f64::NAN]), None);
        assert_eq!(exponent(&[f64::INFINITY], &[f64::INFINITY]), None);
        assert_eq!(exponent(&[1.0, f64::NAN], &[PROBE, 1.0]), None);
        assert_eq!(exponent(&[1e-300], &[1e-300 * PROBE.powi(40)]), None);
    }

    #[test]
    fn points_are_listed_with_equal_values_grouped() {
        let free = vec!["U".to_string(), "m1".to_string(), "m2".to_string()];
        let pts: Vec<Point> = candidates(&free).collect();
        assert_eq!(pts.len(), 1 + 3 * SCALES.len() + SCALES.len());
        assert_eq!(point_text(&free, &pts[0]), "U = m1 = m2 = 1");
        assert_eq!(point_text(&free, &pts[2]), "U = 100, m1 = m2 = 1");
    }
}
