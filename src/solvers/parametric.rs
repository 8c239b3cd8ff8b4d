//! The parametric-factor driver of the numeric solvers: a result parametric in free
//! symbols is computed at a base point and factored as Π sᵢ^(eᵢ/2) × numbers, each
//! exponent read from a run with one symbol scaled by [`PROBE`], and the monomial
//! verified at an independent point and far along each symbol's own scale ([`FAR`]).
//!
//! A result can be a monomial near one point only: a pendulum's T_min is √(6Iπ/U) while
//! its torque bound binds at t = 0, and larger where it binds mid-motion. So each factor
//! is checked, beside the nearby check point, at each symbol scaled by 10 and by 0.1 (or,
//! where the problem's checks fail there, at the farthest scale toward it that passes,
//! found by bisection in log scale, [`FAR_STEPS`] steps); where a run disagrees the result
//! is "not a monomial" and a note gives the predicted and the computed numbers.
//!
//! The base point is every free symbol at 1 when the problem's own checks pass there.
//! When they fail (`inertia = "I - 10"`, a force bound `U` that cannot hold a weight `m g`
//! at U = m = 1), the driver looks for a point where they pass ([`candidates`]: each
//! symbol alone, then all together, scaled by 10, 100, 0.1, 0.01), within [`MAX_POINTS`]
//! points and [`MAX_RUNS`] solver runs. The budget counts runs, not time, so the point
//! chosen and every verdict are the same on a fast and a loaded machine; [`HANG_GUARD`]
//! only stops a search whose runs are all slow, and says so. A factored result's
//! numbers are the coefficients of its factor, and the notes say at which point the other
//! numbers are. When no point passes, the error of the first point says that it arose at
//! probe values and shows them.

use crate::error::{InputError, Unsolvable};
use crate::problem::{Env, Problem};
use crate::report::{Factor, Report};
use std::cell::Cell;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// The probe value each free symbol takes, in turn (relative to the base point), to
/// reveal its exponent.
pub const PROBE: f64 = 1.37;

/// Scales of the base point tried after every symbol at 1.
const SCALES: [f64; 4] = [10.0, 100.0, 0.1, 0.01];

/// Most base points tried.
pub const MAX_POINTS: usize = 40;

/// Most solver runs in all (base points, probes, check and far runs): the deterministic
/// budget of the search. Past it no run starts; the factors of a point whose runs are not
/// all done are not derived (its results keep their numbers, marked as not monomials,
/// and a note says why).
pub const MAX_RUNS: usize = 400;

/// Wall-clock guard after the first run, only against a solver whose every run is slow
/// (ordinary files end far below it, so it never decides a verdict of theirs); past it
/// no run starts, as past [`MAX_RUNS`].
pub const HANG_GUARD: Duration = Duration::from_secs(60);

/// The scales of the far verification runs, each symbol alone, relative to the base.
pub const FAR: [f64; 2] = [10.0, 0.1];

/// Bisection steps (in log scale, toward the base) when a far run fails the problem's
/// checks.
pub const FAR_STEPS: usize = 5;

/// Relative agreement of a monomial's prediction with a run (of the largest entry).
const AGREEMENT: f64 = 1e-8;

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
    let runner = Runner::new(problem, f);
    let mut first_error: Option<anyhow::Error> = None;
    let mut fallback: Option<Runs> = None;
    let mut tried = 0;
    // Whether every failure so far had the same message (an error that does not
    // depend on the point is the file's, and is reported as it is).
    let mut same = true;
    for point in candidates(&free) {
        if tried >= MAX_POINTS {
            break;
        }
        let Some(result) = runner.run(&point) else {
            break;
        };
        tried += 1;
        match result {
            Ok(base) => {
                let runs = Runs::at(&runner, &free, point, base);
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

/// The solver and the budget of its runs ([`MAX_RUNS`], [`HANG_GUARD`]).
struct Runner<'a> {
    problem: &'a Problem,
    f: NumericSolver,
    runs: Cell<usize>,
    deadline: Cell<Option<Instant>>,
}

impl<'a> Runner<'a> {
    fn new(problem: &'a Problem, f: NumericSolver) -> Self {
        Runner {
            problem,
            f,
            runs: Cell::new(0),
            deadline: Cell::new(None),
        }
    }

    /// One run at `point`; `None` when the budget is spent (no run started).
    fn run(&self, point: &Point) -> Option<Result<Report, Failure>> {
        let late = self.deadline.get().is_some_and(|d| Instant::now() > d);
        if self.runs.get() >= MAX_RUNS || late {
            return None;
        }
        self.runs.set(self.runs.get() + 1);
        let out = run_at(self.problem, self.f, point);
        if self.deadline.get().is_none() {
            self.deadline.set(Some(Instant::now() + HANG_GUARD));
        }
        Some(out)
    }

    /// A successful run at `point`, if one was started and succeeded.
    fn ok(&self, point: &Point) -> Option<Report> {
        self.run(point).and_then(Result::ok)
    }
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

/// The runs at one base point: the base, one per free symbol scaled by [`PROBE`], the
/// check point (each symbol scaled by 0.73 + 0.41 i, i its index) and, once those all
/// ran, the far runs along each symbol's scale ([`Far`]).
struct Runs {
    point: Point,
    base: Report,
    probes: Vec<Option<Report>>,
    /// The check point's scales (relative to the base) and the run there.
    ratios: Point,
    check: Option<Report>,
    far: Vec<Far>,
}

/// A far verification run: `symbol` alone scaled by `scale` relative to the base.
struct Far {
    symbol: String,
    scale: f64,
    report: Report,
}

impl Runs {
    /// The runs at `point` (none once the runner's budget is spent).
    fn at(runner: &Runner, free: &[String], point: Point, base: Report) -> Self {
        let scaled = |s: &str, k: f64| {
            let mut p = point.clone();
            *p.get_mut(s).expect("a free symbol") *= k;
            p
        };
        let probes: Vec<Option<Report>> =
            free.iter().map(|s| runner.ok(&scaled(s, PROBE))).collect();
        let ratios: Point = free
            .iter()
            .enumerate()
            .map(|(i, s)| (s.clone(), 0.73 + 0.41 * i as f64))
            .collect();
        let at_check: Point = point
            .iter()
            .map(|(s, v)| (s.clone(), v * ratios[s]))
            .collect();
        let check = probes
            .iter()
            .all(Option::is_some)
            .then(|| runner.ok(&at_check))
            .flatten();
        let far = match check {
            Some(_) => far_runs(runner, free, &scaled),
            None => Vec::new(),
        };
        Runs {
            point,
            base,
            probes,
            ratios,
            check,
            far,
        }
    }

    fn complete(&self) -> bool {
        self.check.is_some() && self.probes.iter().all(Option::is_some)
    }

    /// The base report with each numeric item's factor, the titles and notes that say
    /// where the numbers are; `failed_at_ones` is the error at every symbol = 1 when the
    /// base point is another.
    fn report(mut self, free: &[String], failed_at_ones: Option<&anyhow::Error>) -> Report {
        self.base.symbols = free.to_vec();
        let paths: Vec<String> = self.base.items().map(|(p, _)| p).collect();
        let mut buf = Vec::new();
        for path in paths {
            let factor = self.factor(&path, free, &mut buf);
            let (f, numbers) = match factor {
                Verdict::Monomial(f, numbers) => (f, numbers),
                Verdict::Not(note) => {
                    self.base.notes.extend(note);
                    (Factor::NotMonomial, None)
                }
                Verdict::Skip => continue,
            };
            set_factor(&mut self.base, &path, f, numbers);
        }
        let complete = self.complete();
        let Runs {
            point, mut base, ..
        } = self;
        annotate(&mut base, free, &point, failed_at_ones);
        if !complete {
            base.notes.push(format!(
                "Parametric factors: some of the runs with one symbol scaled by {PROBE} (or at \
                 the check point) failed or were not started within the budget of {MAX_RUNS} \
                 runs ({} s), so the results marked as not monomials hold the numbers at {}.",
                HANG_GUARD.as_secs(),
                point_text(free, &point)
            ));
        }
        base
    }
}

/// The far runs: each symbol alone at each of [`FAR`] (or the farthest scale toward it
/// where the problem's checks pass).
fn far_runs(runner: &Runner, free: &[String], scaled: &dyn Fn(&str, f64) -> Point) -> Vec<Far> {
    let mut out = Vec::new();
    for s in free {
        for k in FAR {
            if let Some((scale, report)) = farthest(runner, &|x| scaled(s, x), k) {
                out.push(Far {
                    symbol: s.clone(),
                    scale,
                    report,
                });
            }
        }
    }
    out
}

/// The run at scale `k` of one symbol or, when the problem's checks fail there, at the
/// farthest scale toward `k` that passes, bisected in log scale between the base (which
/// passes) and the failing scale in [`FAR_STEPS`] steps; `None` when none passes.
fn farthest(runner: &Runner, at: &dyn Fn(f64) -> Point, k: f64) -> Option<(f64, Report)> {
    let (mut pass, mut fail) = (0.0f64, k.ln());
    let mut x = fail;
    let mut best = None;
    for _ in 0..=FAR_STEPS {
        let Some(result) = runner.run(&at(x.exp())) else {
            break;
        };
        match result {
            Ok(r) if x == fail => return Some((x.exp(), r)),
            Ok(r) => {
                best = Some((x.exp(), r));
                pass = x;
            }
            Err(_) => fail = x,
        }
        x = (pass + fail) / 2.0;
    }
    best
}

/// What the runs say of one item.
enum Verdict {
    /// Its factor and, at a base point other than every symbol at 1, its coefficients.
    Monomial(Factor, Option<Vec<f64>>),
    /// Not a monomial; the note says where a far run disagrees, when one does.
    Not(Option<String>),
    /// Not numeric: no factor.
    Skip,
}

impl Runs {
    /// One item's verdict: exponents from the probe runs, verified at the check point
    /// and at every far run; at a base point other than every symbol at 1 its numbers
    /// become the coefficients of the factor. `buf` holds a run's numbers where they are
    /// not flat in its report (a matrix's rows), reused from item to item.
    fn factor(&self, path: &str, free: &[String], buf: &mut Vec<f64>) -> Verdict {
        let item = self.base.item(path).expect("path from the report");
        if !item.value.is_numeric() {
            return Verdict::Skip;
        }
        let xb = item.value.flat_numbers();
        let numbers = run_numbers;
        // The exponents by symbol, in the order of `free` (sorted, as a map's keys are).
        let mut halves: Vec<(&String, i32)> = Vec::with_capacity(free.len());
        for (s, probe) in free.iter().zip(&self.probes) {
            match numbers(probe.as_ref(), path, buf).and_then(|xs| exponent(&xb, xs)) {
                Some(e) => halves.push((s, e)),
                None => return Verdict::Not(None),
            };
        }
        let power = |at: &Point| -> f64 {
            halves
                .iter()
                .map(|(s, e)| at.get(*s).map_or(1.0, |x| x.powf(*e as f64 / 2.0)))
                .product()
        };
        // At a point where one symbol alone is scaled: the other factors are 1.0 (exact).
        let power_of = |symbol: &str, x: f64| -> f64 {
            halves
                .iter()
                .map(|(s, e)| {
                    if *s == symbol {
                        x.powf(*e as f64 / 2.0)
                    } else {
                        1.0
                    }
                })
                .product()
        };
        let at_check = numbers(self.check.as_ref(), path, buf);
        let agrees = at_check
            .and_then(|xc| worst(&xb, power(&self.ratios), xc))
            .is_some_and(|w| w.agrees);
        if !agrees {
            return Verdict::Not(None);
        }
        let factor = monomial(&halves);
        for far in &self.far {
            let scale = power_of(&far.symbol, far.scale);
            let at_far = numbers(Some(&far.report), path, buf);
            let Some(w) = at_far.and_then(|xc| worst(&xb, scale, xc)) else {
                return Verdict::Not(None);
            };
            if !w.agrees {
                return Verdict::Not(Some(self.disagreement(path, free, &factor, far, &w)));
            }
        }
        let at_base = power(&self.point);
        let coefficients = (!is_ones(&self.point) && at_base.is_finite() && at_base > 0.0)
            .then(|| xb.iter().map(|x| x / at_base).collect::<Vec<f64>>());
        Verdict::Monomial(factor, coefficients)
    }

    /// The note of an item whose factor, read near the base, a far run contradicts.
    fn disagreement(
        &self,
        path: &str,
        free: &[String],
        f: &Factor,
        far: &Far,
        w: &Worst,
    ) -> String {
        let value = self.point[&far.symbol] * far.scale;
        let entry = match w.len {
            1 => String::new(),
            _ => format!(" (entry {})", w.index + 1),
        };
        let others = if free.len() > 1 {
            ", the other symbols as there"
        } else {
            ""
        };
        format!(
            "`{path}` is not a monomial: the factor {} read around {} predicts {:.6}{entry} at \
             {} = {}{others}, where the run gives {:.6}",
            f.text(),
            point_text(free, &self.point),
            w.predicted,
            far.symbol,
            short(value),
            w.computed
        )
    }
}

/// A run's numbers of the item at `path` (written into `buf` when not flat).
fn run_numbers<'r>(r: Option<&'r Report>, path: &str, buf: &'r mut Vec<f64>) -> Option<&'r [f64]> {
    r.and_then(|r| r.item(path))
        .map(|i| i.value.flat_numbers_in(buf))
}

/// The factor of the non-zero exponents (what [`Factor::from_halves`] keeps), built in
/// one map: the symbols are distinct.
fn monomial(halves: &[(&String, i32)]) -> Factor {
    let mut m = BTreeMap::new();
    for (s, e) in halves.iter().filter(|(_, e)| *e != 0) {
        m.insert((*s).clone(), *e);
    }
    Factor::Monomial(m)
}

/// A probe value with at most six significant digits.
fn short(v: f64) -> String {
    let digits = (5.0 - v.abs().log10().floor()).clamp(0.0, 12.0) as usize;
    let s = format!("{v:.digits$}");
    match s.contains('.') {
        true => s.trim_end_matches('0').trim_end_matches('.').to_string(),
        false => s,
    }
}

/// The entry of a prediction `xb · scale` farthest from a run's numbers `xc`.
struct Worst {
    index: usize,
    len: usize,
    predicted: f64,
    computed: f64,
    /// Every entry within [`AGREEMENT`] of the largest predicted magnitude.
    agrees: bool,
}

/// [`Worst`] of `xb · scale` against `xc`; `None` when the lengths differ.
fn worst(xb: &[f64], scale: f64, xc: &[f64]) -> Option<Worst> {
    if xb.len() != xc.len() {
        return None;
    }
    let max = xb.iter().fold(0.0f64, |m, x| m.max(x.abs())) * scale;
    let (index, gap) = xb
        .iter()
        .zip(xc)
        .map(|(b, c)| (b * scale - c).abs())
        .enumerate()
        .fold((0, -1.0f64), |(i, g), (j, d)| {
            if d.is_nan() || d > g {
                (j, d)
            } else {
                (i, g)
            }
        });
    let agrees = gap.is_finite() && gap <= AGREEMENT * max.max(1e-300);
    Some(Worst {
        index,
        len: xb.len(),
        predicted: xb.get(index).map_or(0.0, |b| b * scale),
        computed: xc.get(index).copied().unwrap_or(0.0),
        agrees,
    })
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
             independent point and along each symbol's scale (× 10 and × 0.1, or as far \
             toward them as the problem's checks pass)."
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
         scaled by {PROBE} there and verified at an independent point and along each \
         symbol's scale (× 10 and × 0.1, or as far toward them as the problem's checks pass). The \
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
    fn the_worst_entry_of_a_prediction_decides_agreement() {
        let w = worst(&[1.0, -2.0, 0.0], 10.0, &[10.0, -20.0, 0.0]).unwrap();
        assert!(w.agrees);
        let w = worst(&[1.0, -2.0], 10.0, &[10.0, -21.0]).unwrap();
        assert!(!w.agrees);
        assert_eq!(
            (w.index, w.len, w.predicted, w.computed),
            (1, 2, -20.0, -21.0)
        );
        // within 1e-8 of the largest entry (2e-7 here): 1e-7 off agrees, 4e-7 does not
        assert!(
            worst(&[1.0, 2.0], 10.0, &[10.0, 20.0 + 1e-7])
                .unwrap()
                .agrees
        );
        assert!(
            !worst(&[1.0, 2.0], 10.0, &[10.0, 20.0 + 4e-7])
                .unwrap()
                .agrees
        );
        assert!(worst(&[1.0], 1.0, &[1.0, 2.0]).is_none());
    }

    #[test]
    fn probe_values_print_with_six_significant_digits() {
        assert_eq!(short(15.399263), "15.3993");
        assert_eq!(short(1000.0), "1000");
        assert_eq!(short(0.1), "0.1");
        assert_eq!(short(0.0123456789), "0.0123457");
        assert_eq!(short(0.0), "0");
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
