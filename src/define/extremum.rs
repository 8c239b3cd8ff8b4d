//! `argmax(f, x, lo, hi)` and `argmin(f, x, lo, hi)`: the point of the box
//! lo ≤ x ≤ hi where a scalar f is largest (smallest), for the course's "the worst
//! configuration in the joint range" questions.
//!
//! A grid of p points per unknown, the bounds included (p^k ≤ [`MAX_GRID`],
//! p ≤ [`MAX_POINTS`]), then projected gradient ascent (on −f for argmin) from the
//! [`STARTS`] best grid points: in coordinates scaled to the unit box, x ← clamp(x + t
//! ∇f/‖∇f‖∞), t doubled after a step that increases f and halved after one that does
//! not, until t < [`MIN_STEP`] or the projected gradient is zero. ∇f comes from the
//! language's jets, with the robot's built-ins evaluated at every trial point as in
//! `nsolve` ([`super::nsolve::ScalarProbe`]). Numeric and not certified: a peak
//! narrower than the grid spacing can be missed (the notes give the grid).

use nalgebra::DVector;

use super::error::{Dims, Fail, FailKind};
use super::funcs::Func;
use super::jet::{JMat, Jet2};
use super::nsolve::{
    fmt_point, point, points_per_unknown, points_shape, Call, ProbeStop, ScalarProbe,
};

/// Grid points in all at most.
pub const MAX_GRID: usize = 2049;
/// Grid points per unknown at most.
const MAX_POINTS: usize = 2049;
/// Ascents from the best grid points.
const STARTS: usize = 4;
/// Steps of one ascent at most.
const MAX_STEPS: usize = 400;
/// The smallest step, in the unit box.
const MIN_STEP: f64 = 1e-12;
/// Evaluations of f in one search at most.
pub const MAX_EVALS: usize = MAX_GRID + STARTS * (MAX_STEPS + 1);

/// The shape of `argmax(f, x, lo, hi)` / `argmin`: f a scalar, lo and hi k-vectors for
/// the k unknowns of x; the point is k×1.
pub fn shape(func: Func, f: Dims, k: usize, rest: &[Dims], pos: usize) -> Result<Dims, Fail> {
    let name = if func == Func::ArgMax {
        "argmax"
    } else {
        "argmin"
    };
    if f.known().is_some() && !f.is_scalar() {
        return Err(Fail::shapes(
            pos,
            format!("{name}(f, x, lo, hi): f must be a scalar, not a {f} matrix"),
            &[f],
        ));
    }
    points_shape(name, k, rest, pos)?;
    Ok(Dims::new(k, 1))
}

/// `argmax` (`maximize`) or `argmin` of f over the box `rest` = [lo, hi]: the k×1 point.
pub(crate) fn search(call: &Call, rest: &[JMat], maximize: bool, pos: usize) -> Result<JMat, Fail> {
    let name = if maximize { "argmax" } else { "argmin" };
    if !call.outer.is_empty() {
        return Err(Fail::new(pos, format!("{name}() has no derivative here (the optimum can jump between points): use it outside grad, jacobian and hessian")));
    }
    let (lo, hi) = (point(&rest[0]), point(&rest[1]));
    let k = lo.len();
    super::nsolve::box_in_order(name, &lo, &hi, pos)?;
    let p = points_per_unknown(k, MAX_POINTS, MAX_GRID).ok_or_else(|| {
        Fail::new(pos, format!("{name}(f, x, lo, hi): a grid of 2 points per unknown has 2^{k} points, over the budget of {MAX_GRID}: fewer unknowns"))
    })?;
    let probe = ScalarProbe::new(call, name, MAX_EVALS, pos);
    let s = Search {
        probe: &probe,
        lo: &lo,
        hi: &hi,
        sign: if maximize { 1.0 } else { -1.0 },
        name,
        pos,
    };
    let starts = s.grid(p)?;
    let mut best: Option<(DVector<f64>, f64)> = None;
    for (u0, f0) in starts {
        let (u, f) = s.ascend(u0, f0)?;
        if best.as_ref().is_none_or(|b| f > b.1) {
            best = Some((u, f));
        }
    }
    let (u, f) = best.expect("the grid has a finite point");
    let x = s.at(&u);
    s.note(&x, f, p);
    Ok(JMat::from_fn(k, 1, |i, _| Jet2::c(x[i])))
}

/// One search: the probe, the box and the direction (sign · f is maximised).
struct Search<'a, 'c> {
    probe: &'a ScalarProbe<'c>,
    lo: &'a DVector<f64>,
    hi: &'a DVector<f64>,
    sign: f64,
    name: &'static str,
    pos: usize,
}

impl Search<'_, '_> {
    /// x at the unit-box point u.
    fn at(&self, u: &DVector<f64>) -> DVector<f64> {
        self.lo + (self.hi - self.lo).component_mul(u)
    }

    /// sign · f and its gradient in unit-box coordinates at u; `None` at a domain error.
    fn value(&self, u: &DVector<f64>) -> Result<Option<(f64, DVector<f64>)>, Fail> {
        match self.probe.at(&self.at(u)) {
            Ok((f, g)) if f.is_finite() => {
                let gu = g.component_mul(&(self.hi - self.lo)) * self.sign;
                Ok(gu
                    .iter()
                    .all(|x| x.is_finite())
                    .then_some((self.sign * f, gu)))
            }
            Ok(_) => Ok(None),
            Err(ProbeStop::Eval(f)) if f.kind == FailKind::Error => Ok(None),
            Err(ProbeStop::Eval(f)) => Err(f),
            Err(ProbeStop::Budget) => Err(Fail::new(
                self.pos,
                format!(
                    "{}(): the budget of {MAX_EVALS} evaluations of f was exceeded",
                    self.name
                ),
            )),
        }
    }

    /// The [`STARTS`] best points of the grid (unit box, sign · f); an error when f has
    /// no value at any of them.
    fn grid(&self, p: usize) -> Result<Vec<(DVector<f64>, f64)>, Fail> {
        let k = self.lo.len();
        let mut best: Vec<(DVector<f64>, f64)> = Vec::new();
        for n in 0..p.pow(k as u32) {
            let mut rem = n;
            let u = DVector::from_fn(k, |_, _| {
                let j = rem % p;
                rem /= p;
                j as f64 / (p - 1) as f64
            });
            if let Some((f, _)) = self.value(&u)? {
                best.push((u, f));
                best.sort_by(|a, b| b.1.total_cmp(&a.1));
                best.truncate(STARTS);
            }
        }
        if best.is_empty() {
            return Err(Fail::new(self.pos, format!("{}(f, x, lo, hi): f has no finite value at any of the {} grid points of the box", self.name, p.pow(k as u32))));
        }
        Ok(best)
    }

    /// Projected gradient ascent from u0 (where sign · f = f0).
    fn ascend(&self, u0: DVector<f64>, f0: f64) -> Result<(DVector<f64>, f64), Fail> {
        let (mut u, mut f) = (u0, f0);
        let Some((_, mut g)) = self.value(&u)? else {
            return Ok((u, f));
        };
        let mut t = 1.0 / 64.0;
        for _ in 0..MAX_STEPS {
            let scale = g.amax();
            if scale == 0.0 || t < MIN_STEP {
                break;
            }
            let next = (&u + &g * (t / scale)).map(|x| x.clamp(0.0, 1.0));
            if next == u {
                break; // the gradient points out of the box where u is at its bounds
            }
            match self.value(&next)? {
                Some((fn_, gn)) if fn_ > f => {
                    (u, f, g) = (next, fn_, gn);
                    t = (2.0 * t).min(1.0);
                }
                _ => t *= 0.5,
            }
        }
        Ok((u, f))
    }

    /// The note of the result: the optimum, the unknowns at a bound, the method.
    fn note(&self, x: &DVector<f64>, f: f64, p: usize) {
        let k = x.len();
        let at_bound: Vec<String> = (0..k)
            .filter(|&i| x[i] == self.lo[i] || x[i] == self.hi[i])
            .map(|i| (i + 1).to_string())
            .collect();
        let bound = match at_bound.is_empty() {
            true => "inside the box".to_string(),
            false => format!("at a bound in unknown(s) {}", at_bound.join(", ")),
        };
        let kind = if self.sign > 0.0 { "max" } else { "min" };
        self.probe.note(format!(
            "{}: {kind} f = {} at x = {} ({bound}), from a grid of {} points ({p} per unknown, the bounds included) and projected gradient steps from the {STARTS} best ({} evaluations of f); numerical, not certified: a peak narrower than the grid spacing can be missed",
            self.name,
            super::nsolve::fmt_number(self.sign * f),
            fmt_point(x),
            p.pow(k as u32),
            self.probe.evals()
        ));
    }
}
