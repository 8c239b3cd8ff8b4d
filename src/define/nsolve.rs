//! `nsolve`: a nonlinear solve inside the `[define]` language (issue 18).
//!
//! - `nsolve(f, x, x0)`: a root of the square system f(x) = 0 by Newton's method from
//!   x0, damped by backtracking on ‖f‖ (x ← x + t Δx with J Δx = −f, t = 1, ½, ¼, …
//!   until ‖f‖ decreases by the factor 1 − 10⁻⁴ t);
//! - `nsolve(f, x, lo, hi)`: every root in the box lo ≤ x ≤ hi, from a grid of starts
//!   (the cell centres of p points per unknown, p^k ≤ [`MAX_STARTS`]), deduplicated, as
//!   the columns of a k × r matrix in lexicographic order, each root's ‖f‖ in the notes.
//!
//! f is a vector expression of the unknowns x: `q`, joint components (`[q1, q2]`),
//! declared symbols, or new names bound inside the call (`nsolve([x^2 + y^2 - 1; x - y],
//! [x, y], [1; 1])`). The Jacobian ∂f/∂x comes from the language's forward-mode jets
//! ([`super::jet`]), with the robot's built-ins evaluated from their exact forms at each
//! trial point ([`Trial`]). Numeric only: every other symbol needs a number. A root
//! differentiated by an outer `jacobian` follows the implicit function theorem,
//! ∂x/∂p = −(∂f/∂x)⁻¹ ∂f/∂p (first order).

use std::cell::RefCell;
use std::rc::Rc;

use nalgebra::{DMatrix, DVector};

use super::builtins::{Arg, Builtins, Signature, Tangent};
use super::error::{Dims, Fail, FailKind};
use super::jet::{JMat, Jet2};
use crate::symbolic::{compile_set, CompiledSet, Expr, Var, VarKind};

/// Newton steps from one start.
pub const MAX_ITER: usize = 60;
/// Halvings of a damped step before the start counts as stalled.
const MAX_HALVINGS: usize = 30;
/// Starts of the box search (p^k ≤ this, p ≤ [`MAX_POINTS`] per unknown).
pub const MAX_STARTS: usize = 256;
/// Grid points per unknown at most.
const MAX_POINTS: usize = 50;
/// Evaluations of f (with its Jacobian) in one box search.
pub const MAX_EVALS: usize = 20_000;
/// A root: ‖f‖ ≤ `FTOL` · max(1, ‖f(x0)‖).
pub const FTOL: f64 = 1e-10;
/// Singular Jacobian: σ_min ≤ `SING` · σ_max.
const SING: f64 = 1e-13;

/// The shape of `nsolve(f, x, x0)` (a k×1 root) or `nsolve(f, x, lo, hi)` (k × r, the
/// number r of roots known only after the search), checking f against the k unknowns
/// and the starts or bounds against k.
pub fn shape(f: Dims, k: usize, rest: &[Dims], pos: usize) -> Result<Dims, Fail> {
    if f.known().is_some() && entries(f) != Some(k) {
        return Err(Fail::shapes(
            pos,
            format!("nsolve(f, x, …): f is a {f} matrix but x names {k} unknown(s): f needs {k} equations (a {k}×1 column; the system must be square)"),
            &[f],
        ));
    }
    points_shape("nsolve", k, rest, pos)?;
    Ok(Dims {
        rows: Some(k),
        cols: (rest.len() == 1).then_some(1),
    })
}

/// The number of entries of a known vector shape (a row or a column).
fn entries(d: Dims) -> Option<usize> {
    d.known()
        .filter(|(r, c)| *r == 1 || *c == 1)
        .map(|(r, c)| r * c)
}

/// Requires each of `rest` (a start x0, or the bounds lo and hi) of `name(f, x, …)` to be
/// a vector of the k unknowns.
pub(super) fn points_shape(name: &str, k: usize, rest: &[Dims], pos: usize) -> Result<(), Fail> {
    let names = ["the start x0", "the lower bound lo", "the upper bound hi"];
    for (i, d) in rest.iter().enumerate() {
        let what = if rest.len() == 1 {
            names[0]
        } else {
            names[i + 1]
        };
        if d.known().is_some() && entries(*d) != Some(k) {
            return Err(Fail::shapes(
                pos,
                format!("{name}(): {what} is a {d} matrix but x names {k} unknown(s) (give a {k}×1 column)"),
                &[*d],
            ));
        }
    }
    Ok(())
}

/// Exact forms of a built-in compiled for one list of derivative variables: the value
/// then ∂/∂wrt[a], each rows × cols, row-major.
struct Compiled {
    set: CompiledSet,
    inputs: Vec<Var>,
    rows: usize,
    cols: usize,
}

/// What identifies a compiled built-in: the state, the name, its arguments (their
/// debug text, empty without arguments), the derivative variables and the order.
struct CacheKey {
    state: usize,
    name: String,
    args: String,
    wrt: Vec<Var>,
    order: usize,
}

/// The compiled exact forms of one evaluation of a program, shared by every [`Trial`]
/// of it (an `at` inside an `nsolve` builds a new trial at each sample): the exact form
/// of a built-in depends on the state's model, never on the trial point. A short list
/// (a few built-ins per program), searched without building a key.
#[derive(Default)]
pub(crate) struct CompileCache(
    RefCell<Vec<(CacheKey, Rc<Compiled>)>>,
    /// The jets of exact definitions by (entry, state): `Some` for a definition without
    /// variables (constant jets, the same at every trial point), `None` for one with.
    RefCell<Vec<ConstantJets>>,
);

/// (entry, state) and the constant jets of that exact definition (`None`: it has
/// variables).
type ConstantJets = ((usize, usize), Option<JMat>);

impl CompileCache {
    fn find(
        &self,
        state: usize,
        name: &str,
        args: &str,
        wrt: &[Var],
        order: usize,
    ) -> Option<Rc<Compiled>> {
        let list = self.0.borrow();
        let hit = list.iter().find(|(k, _)| {
            k.state == state && k.order == order && k.name == name && k.wrt == wrt && k.args == args
        });
        hit.map(|(_, c)| c.clone())
    }
}

impl CompileCache {
    /// The jets of the exact definition (entry j, state s) when they do not depend on
    /// any variable, computed once by `jets` (the same numbers at every trial point);
    /// `None` when the definition has variables (its jets are computed at each point).
    pub(crate) fn constant_jets(
        &self,
        key: (usize, usize),
        has_vars: impl FnOnce() -> bool,
        jets: impl FnOnce() -> Result<JMat, Fail>,
    ) -> Result<Option<JMat>, Fail> {
        if let Some((_, m)) = self.1.borrow().iter().find(|(k, _)| *k == key) {
            return Ok(m.clone());
        }
        let m = if has_vars() { None } else { Some(jets()?) };
        self.1.borrow_mut().push((key, m.clone()));
        Ok(m)
    }
}

impl std::fmt::Debug for CompileCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "CompileCache({} entries)", self.0.borrow().len())
    }
}

/// The model at a trial point of the unknowns: their numbers replace the state's, and a
/// built-in that may depend on them (the unknowns include a joint variable or a
/// symbol) is evaluated from its exact form at the trial point.
pub(crate) struct Trial<'a> {
    inner: &'a dyn Builtins,
    unknowns: &'a [Var],
    x: RefCell<Vec<f64>>,
    moves_builtins: bool,
    state: usize,
    cache: &'a CompileCache,
}

impl<'a> Trial<'a> {
    fn new(call: &'a Call<'a>, unknowns: &'a [Var]) -> Self {
        let inner = call.model;
        let moves_builtins = unknowns
            .iter()
            .any(|v| !matches!(v.kind(), VarKind::Free(_)));
        Trial {
            inner,
            unknowns,
            x: RefCell::new(vec![0.0; unknowns.len()]),
            moves_builtins,
            state: call.state,
            cache: call.cache,
        }
    }

    fn compiled(
        &self,
        name: &str,
        args: &[Arg],
        wrt: &[Var],
        order: usize,
    ) -> Result<Rc<Compiled>, String> {
        let text = if args.is_empty() {
            String::new()
        } else {
            format!("{args:?}")
        };
        if let Some(c) = self.cache.find(self.state, name, &text, wrt, order) {
            return Ok(c);
        }
        let rows = self
            .inner
            .exact(name, args)
            .map_err(|m| format!("no exact form to evaluate away from the state ({m})"))?;
        let (r, c) = (rows.len(), rows.first().map_or(0, Vec::len));
        let flat: Vec<&Expr> = rows.iter().flatten().collect();
        let mut exprs: Vec<Expr> = flat.iter().map(|e| (*e).clone()).collect();
        if order >= 1 {
            for &a in wrt {
                exprs.extend(flat.iter().map(|e| e.diff(a)));
            }
        }
        let mut inputs: Vec<Var> = exprs.iter().flat_map(|e| e.vars()).collect();
        inputs.sort();
        inputs.dedup();
        let set = compile_set(&exprs, &inputs).map_err(|e| e.message)?;
        let out = Rc::new(Compiled {
            set,
            inputs,
            rows: r,
            cols: c,
        });
        let key = CacheKey {
            state: self.state,
            name: name.to_string(),
            args: text,
            wrt: wrt.to_vec(),
            order,
        };
        self.cache.0.borrow_mut().push((key, out.clone()));
        Ok(out)
    }
}

impl Builtins for Trial<'_> {
    fn dof(&self) -> usize {
        self.inner.dof()
    }
    fn is_revolute(&self, i: usize) -> bool {
        self.inner.is_revolute(i)
    }
    fn signature(&self, name: &str) -> Option<Signature> {
        self.inner.signature(name)
    }
    fn names(&self) -> Vec<String> {
        self.inner.names()
    }
    fn is_parameter(&self, name: &str) -> bool {
        self.inner.is_parameter(name)
    }
    fn value(&self, var: Var) -> Option<f64> {
        match self.unknowns.iter().position(|u| *u == var) {
            Some(i) => Some(self.x.borrow()[i]),
            None => self.inner.value(var),
        }
    }
    fn exact(&self, name: &str, args: &[Arg]) -> Result<Vec<Vec<Expr>>, String> {
        self.inner.exact(name, args)
    }
    fn numeric(
        &self,
        name: &str,
        args: &[Arg],
        wrt: &[Var],
        order: usize,
    ) -> Result<Tangent, String> {
        if !self.moves_builtins {
            return self.inner.numeric(name, args, wrt, order);
        }
        if order >= 2 {
            return Err("second derivatives away from the state are not computed (nsolve)".into());
        }
        let c = self.compiled(name, args, wrt, order)?;
        let mut xs = Vec::with_capacity(c.inputs.len());
        for v in &c.inputs {
            xs.push(
                self.value(*v)
                    .ok_or_else(|| format!("`{}` has no numeric value", v.name()))?,
            );
        }
        let out = c.set.eval(&xs);
        if out.iter().any(|x| !x.is_finite()) {
            return Err("a value that is not a finite number at the trial point".into());
        }
        let n = c.rows * c.cols;
        let block = |k: usize| DMatrix::from_row_slice(c.rows, c.cols, &out[k * n..(k + 1) * n]);
        let mut t = Tangent::value(block(0));
        if order >= 1 {
            t.first = (1..=wrt.len()).map(block).collect();
        }
        Ok(t)
    }
}

/// What an `nsolve`/`at` call needs from the numeric evaluator (which owns f): its
/// variables, the model at the state, the outer derivatives asked for, and f's jets over
/// given variables (order 1) with another model in place of the state's.
pub(crate) struct Call<'a> {
    pub unknowns: &'a [Var],
    pub model: &'a dyn Builtins,
    /// The state of `model` and the compiled built-ins of this evaluation.
    pub state: usize,
    pub cache: &'a CompileCache,
    /// The differentiation variables of the enclosing evaluation and their order.
    pub outer: &'a [Var],
    pub order: usize,
    #[allow(clippy::type_complexity)]
    pub f: &'a dyn Fn(&dyn Builtins, Vec<Var>) -> Result<JMat, Fail>,
    pub methods: &'a RefCell<Vec<String>>,
}

/// f and ∂f/∂x at one point.
struct Sample {
    f: DVector<f64>,
    jac: DMatrix<f64>,
}

/// Why a start gave no root.
enum Stop {
    /// A failure evaluating f (bad input, a domain error): always reported.
    Eval(Fail),
    Singular {
        x: DVector<f64>,
        iter: usize,
        smin: f64,
        smax: f64,
    },
    Stalled {
        x: DVector<f64>,
        iter: usize,
        residual: f64,
    },
    NoConvergence {
        x: DVector<f64>,
        residual: f64,
    },
    Budget,
}

/// A converged start.
#[derive(Clone, Debug)]
struct Root {
    x: DVector<f64>,
    residual: f64,
    iterations: usize,
}

/// One nsolve call: f, its unknowns, the context and the count of evaluations.
struct Problem<'c> {
    call: &'c Call<'c>,
    unknowns: &'c [Var],
    trial: Trial<'c>,
    evals: RefCell<usize>,
    budget: usize,
    pos: usize,
    /// The function called, for messages (`nsolve`, `argmax`, …).
    name: &'static str,
}

/// A point of a note, `(x1, x2, …)` with six decimals.
pub(super) fn fmt_point(x: &DVector<f64>) -> String {
    let v: Vec<String> = x.iter().map(|&y| fmt_number(y)).collect();
    format!("({})", v.join(", "))
}

/// A number of a note: six decimals, no negative zero.
pub(super) fn fmt_number(y: f64) -> String {
    let s = format!("{y:.6}");
    if s == "-0.000000" {
        "0.000000".to_string()
    } else {
        s
    }
}

impl<'c> Problem<'c> {
    /// A problem over the call's unknowns, no evaluation made yet.
    fn new(call: &'c Call<'c>, name: &'static str, budget: usize, pos: usize) -> Self {
        Problem {
            call,
            unknowns: call.unknowns,
            trial: Trial::new(call, call.unknowns),
            evals: RefCell::new(0),
            budget,
            pos,
            name,
        }
    }
}

impl Problem<'_> {
    /// f and its Jacobian at x (jets over the unknowns), or the failure there.
    fn sample(&self, x: &DVector<f64>) -> Result<Sample, Stop> {
        let v = self.jets(x)?;
        let k = self.unknowns.len();
        shape(Dims::new(v.rows, v.cols), k, &[], self.pos).map_err(Stop::Eval)?;
        let f = DVector::from_iterator(v.data.len(), v.data.iter().map(|j| j.v));
        let jac = DMatrix::from_fn(v.data.len(), k, |i, a| {
            v.data[i].g.get(a).copied().unwrap_or(0.0)
        });
        Ok(Sample { f, jac })
    }

    /// A scalar f and its gradient at x (the probe of [`ScalarProbe`]).
    fn scalar_sample(&self, x: &DVector<f64>) -> Result<(f64, DVector<f64>), Stop> {
        let v = self.jets(x)?;
        let [y] = v.data.as_slice() else {
            let m = format!("f must be a scalar, not a {}×{} matrix", v.rows, v.cols);
            return Err(Stop::Eval(Fail::new(self.pos, m)));
        };
        let k = self.unknowns.len();
        let g = DVector::from_fn(k, |a, _| y.g.get(a).copied().unwrap_or(0.0));
        Ok((y.v, g))
    }

    /// f at x with jets over the unknowns, counted against the budget.
    fn jets(&self, x: &DVector<f64>) -> Result<JMat, Stop> {
        {
            let mut e = self.evals.borrow_mut();
            if *e >= self.budget {
                return Err(Stop::Budget);
            }
            *e += 1;
        }
        jets_at(self.call, &self.trial, x, self.unknowns.to_vec())
            .map_err(|f| Stop::Eval(self.at_point(f, x)))
    }

    fn at_point(&self, f: Fail, x: &DVector<f64>) -> Fail {
        let message = match f.kind {
            FailKind::Missing => format!(
                "{}() is numeric: {} (give it a value, `value = …` in [symbols], or make it an unknown)",
                self.name, f.message
            ),
            _ => format!("{}(): at the trial point x = {}: {}", self.name, fmt_point(x), f.message),
        };
        Fail { message, ..f }
    }

    /// Damped Newton from x0.
    fn newton(&self, x0: &DVector<f64>) -> Result<Root, Stop> {
        let mut x = x0.clone();
        let mut s = self.sample(&x)?;
        let tol = FTOL * s.f.norm().max(1.0);
        for iter in 0..MAX_ITER {
            let r = s.f.norm();
            if r <= tol {
                return self.polish(x, s, iter);
            }
            let step = newton_step(&s).map_err(|(smin, smax)| Stop::Singular {
                x: x.clone(),
                iter,
                smin,
                smax,
            })?;
            let Some((xn, sn)) = self.damped(&x, &step, r)? else {
                return Err(Stop::Stalled {
                    x,
                    iter,
                    residual: r,
                });
            };
            (x, s) = (xn, sn);
        }
        let residual = s.f.norm();
        if residual <= tol {
            return self.polish(x, s, MAX_ITER);
        }
        Err(Stop::NoConvergence { x, residual })
    }

    /// A converged x, after one more full Newton step when it lowers ‖f‖ (one
    /// evaluation: the root to rounding).
    fn polish(&self, x: DVector<f64>, s: Sample, iter: usize) -> Result<Root, Stop> {
        let r = s.f.norm();
        if r > 0.0 {
            if let Ok(dx) = newton_step(&s) {
                let xn = &x + dx;
                match self.sample(&xn) {
                    Ok(sn) if sn.f.norm() < r => {
                        let residual = sn.f.norm();
                        return Ok(Root {
                            x: xn,
                            residual,
                            iterations: iter + 1,
                        });
                    }
                    Ok(_) | Err(Stop::Eval(_)) => {}
                    Err(stop) => return Err(stop),
                }
            }
        }
        Ok(Root {
            x,
            residual: r,
            iterations: iter,
        })
    }

    /// x + t Δx for the first t = 1, ½, … that decreases ‖f‖ enough; `None` when none
    /// does (a failed evaluation counts as no decrease).
    fn damped(
        &self,
        x: &DVector<f64>,
        dx: &DVector<f64>,
        r: f64,
    ) -> Result<Option<(DVector<f64>, Sample)>, Stop> {
        let mut t = 1.0;
        for _ in 0..MAX_HALVINGS {
            let xt = x + dx * t;
            match self.sample(&xt) {
                Ok(s) if s.f.norm() <= (1.0 - 1e-4 * t) * r => return Ok(Some((xt, s))),
                Ok(_) | Err(Stop::Eval(_)) => {}
                Err(stop) => return Err(stop),
            }
            t *= 0.5;
        }
        Ok(None)
    }
}

/// The jets of `f` over `vars` (order 1) with the unknowns of `trial` at x: every
/// definition f reads is evaluated again there.
fn jets_at(call: &Call, trial: &Trial, x: &DVector<f64>, vars: Vec<Var>) -> Result<JMat, Fail> {
    trial.x.borrow_mut().copy_from_slice(x.as_slice());
    (call.f)(trial, vars)
}

/// Δx with J Δx = −f, or (σ_min, σ_max) when J is singular. The SVD that decides
/// singularity (σ_min ≤ [`SING`] σ_max) runs only when the LU's inverse does not
/// already prove J far from singular ([`clearly_regular`]); Δx is the LU's solve either
/// way, so the step is the same to the bit.
fn newton_step(s: &Sample) -> Result<DVector<f64>, (f64, f64)> {
    let lu = s.jac.clone().lu();
    if clearly_regular(&s.jac, &lu) {
        if let Some(dx) = lu.solve(&(-&s.f)) {
            return Ok(dx);
        }
    }
    let sv = s.jac.clone().svd(false, false).singular_values;
    let (smax, smin) = (sv.max(), sv.min());
    if !smax.is_finite() || smax <= 0.0 || smin <= SING * smax {
        return Err((smin, smax));
    }
    lu.solve(&(-&s.f)).ok_or((smin, smax))
}

/// Whether the square matrix A is certainly not singular in the sense of [`SING`]:
/// finite, with an inverse X from its LU such that ‖I − X A‖_F ≤ ½. Then
/// ‖A v‖ ≥ ½/‖X‖₂ for every unit v, so σ_min ≥ ½/‖X‖_F, and σ_max ≤ ‖A‖_F: the ratio
/// σ_min/σ_max ≥ ½/(‖X‖_F ‖A‖_F) is required to exceed 10³ · [`SING`], a margin far
/// above the rounding of the SVD (a few ε σ_max) that would otherwise decide.
fn clearly_regular(a: &DMatrix<f64>, lu: &nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>) -> bool {
    let k = a.nrows();
    if k == 0 || a.ncols() != k || a.iter().any(|x| !x.is_finite()) {
        return false;
    }
    let Some(x) = lu.try_inverse() else {
        return false;
    };
    if x.iter().any(|v| !v.is_finite()) {
        return false;
    }
    let residual = (DMatrix::identity(k, k) - &x * a).norm();
    let (na, nx) = (a.norm(), x.norm());
    residual <= 0.5 && na > 0.0 && 0.5 / (nx * na) > 1e3 * SING
}

/// A matrix's entries as a vector of k numbers.
/// The values of a vector of jets.
pub(super) fn point(m: &JMat) -> DVector<f64> {
    DVector::from_iterator(m.data.len(), m.data.iter().map(|j| j.v))
}

/// `nsolve(f, x, x0)` (`rest` = [x0]) and `nsolve(f, x, lo, hi)` (`rest` = [lo, hi]).
pub(crate) fn solve(call: &Call, rest: &[JMat], pos: usize) -> Result<JMat, Fail> {
    let k = call.unknowns.len();
    let dims: Vec<Dims> = rest.iter().map(|m| Dims::new(m.rows, m.cols)).collect();
    shape(Dims::unknown(), k, &dims, pos)?;
    let budget = if rest.len() == 1 {
        MAX_ITER * (MAX_HALVINGS + 1) + 1
    } else {
        MAX_EVALS
    };
    let p = Problem::new(call, "nsolve", budget, pos);
    let roots = if rest.len() == 1 {
        vec![p.single(&point(&rest[0]), pos)?]
    } else {
        p.search(&point(&rest[0]), &point(&rest[1]), pos)?
    };
    p.result(&roots, pos)
}

impl Problem<'_> {
    /// The root from one start, or the error that says why there is none.
    fn single(&self, x0: &DVector<f64>, pos: usize) -> Result<Root, Fail> {
        let r = self.newton(x0).map_err(|s| self.stop_message(s, x0, pos))?;
        self.call.methods.borrow_mut().push(format!(
            "nsolve: damped Newton from x0 = {} converged in {} iterations ({} evaluations of f), ‖f‖ = {:.3e}",
            fmt_point(x0),
            r.iterations,
            self.evals.borrow(),
            r.residual
        ));
        Ok(r)
    }

    fn stop_message(&self, s: Stop, x0: &DVector<f64>, pos: usize) -> Fail {
        let msg = match s {
            Stop::Eval(f) => return f,
            Stop::Singular { x, iter, smin, smax } => format!(
                "nsolve(): the Jacobian ∂f/∂x is singular at x = {} (iteration {iter} from x0 = {}; σ_min = {smin:.3e}, σ_max = {smax:.3e}): start elsewhere, or check that the equations are independent",
                fmt_point(&x), fmt_point(x0)
            ),
            Stop::Stalled { x, iter, residual } => format!(
                "nsolve(): no convergence from x0 = {}: at iteration {iter}, x = {}, no damped step decreases ‖f‖ = {residual:.3e} (a local minimum of ‖f‖ that is not a root): start elsewhere, or search a box with nsolve(f, x, lo, hi)",
                fmt_point(x0), fmt_point(&x)
            ),
            Stop::NoConvergence { x, residual } => format!(
                "nsolve(): no convergence from x0 = {} in {MAX_ITER} iterations (x = {}, ‖f‖ = {residual:.3e}): start closer to the root",
                fmt_point(x0), fmt_point(&x)
            ),
            Stop::Budget => format!(
                "nsolve(): the budget of {} evaluations of f was exceeded from x0 = {}",
                self.budget, fmt_point(x0)
            ),
        };
        Fail::new(pos, msg)
    }
}

impl Problem<'_> {
    /// Every root in the box from the grid of starts.
    fn search(&self, lo: &DVector<f64>, hi: &DVector<f64>, pos: usize) -> Result<Vec<Root>, Fail> {
        let k = lo.len();
        box_in_order("nsolve", lo, hi, pos)?;
        let p = points_per_unknown(k, MAX_POINTS, MAX_STARTS).ok_or_else(|| {
            Fail::new(pos, format!("nsolve(f, x, lo, hi): a grid of 2 points per unknown has 2^{k} starts, over the budget of {MAX_STARTS} (stage: the grid of starts): give a start x0 instead, or fewer unknowns"))
        })?;
        let starts = p.pow(k as u32);
        let width = (hi - lo).amax();
        let (mut roots, mut failed): (Vec<Root>, usize) = (Vec::new(), 0);
        let mut first_error: Option<Fail> = None;
        for n in 0..starts {
            let x0 = grid_point(lo, hi, p, n);
            match self.newton(&x0) {
                Ok(r) if inside(&r.x, lo, hi, width) => add_root(&mut roots, r, width),
                Ok(_) => {}
                Err(Stop::Eval(f)) if f.kind != FailKind::Error => return Err(f),
                Err(Stop::Budget) => return Err(Fail::new(pos, format!(
                    "nsolve(f, x, lo, hi): the budget of {MAX_EVALS} evaluations of f was exceeded at start {} of {starts} (stage: Newton from the grid, {} roots so far): narrow the box, or give a start x0", n + 1, roots.len()))),
                Err(Stop::Eval(f)) => {
                    failed += 1;
                    first_error.get_or_insert(f);
                }
                Err(_) => failed += 1,
            }
        }
        if let (true, Some(f)) = (roots.is_empty() && failed == starts, first_error) {
            return Err(f);
        }
        if roots.is_empty() {
            return Err(Fail::new(pos, format!(
                "nsolve(f, x, lo, hi): no root in the box lo = {}, hi = {} from {starts} starts ({p} per unknown; {failed} stopped on a singular Jacobian, a stall or a domain error): widen the box or check f", fmt_point(lo), fmt_point(hi))));
        }
        roots.sort_by(|a, b| {
            a.x.iter()
                .zip(b.x.iter())
                .map(|(u, v)| u.total_cmp(v))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        let list: Vec<String> = roots
            .iter()
            .map(|r| format!("{} (‖f‖ = {:.3e})", fmt_point(&r.x), r.residual))
            .collect();
        self.call.methods.borrow_mut().push(format!(
            "nsolve: {} root(s) in the box from {starts} starts ({p} per unknown, {} evaluations of f, {failed} starts without a root): {}",
            roots.len(), self.evals.borrow(), list.join("; ")
        ));
        Ok(roots)
    }
}

/// Why a probe gave no value: the evaluation budget, or a failure of f at the point
/// (`Fail::kind` says whether it is a domain error there or an error of the file).
pub(super) enum ProbeStop {
    Budget,
    Eval(Fail),
}

/// A scalar f of the call's unknowns, evaluated with its gradient at trial points
/// within a budget of evaluations (the optimiser of [`super::extremum`]).
pub(super) struct ScalarProbe<'c>(Problem<'c>);

impl<'c> ScalarProbe<'c> {
    pub(super) fn new(call: &'c Call<'c>, name: &'static str, budget: usize, pos: usize) -> Self {
        ScalarProbe(Problem::new(call, name, budget, pos))
    }

    /// f(x) and ∇f(x).
    pub(super) fn at(&self, x: &DVector<f64>) -> Result<(f64, DVector<f64>), ProbeStop> {
        self.0.scalar_sample(x).map_err(|s| match s {
            Stop::Eval(f) => ProbeStop::Eval(f),
            _ => ProbeStop::Budget,
        })
    }

    /// Adds a note to the report.
    pub(super) fn note(&self, text: String) {
        self.0.call.methods.borrow_mut().push(text);
    }

    /// Evaluations so far.
    pub(super) fn evals(&self) -> usize {
        *self.0.evals.borrow()
    }
}

/// Requires lo < hi in every unknown of the box of `name(f, x, lo, hi)`.
pub(super) fn box_in_order(
    name: &str,
    lo: &DVector<f64>,
    hi: &DVector<f64>,
    pos: usize,
) -> Result<(), Fail> {
    match (0..lo.len()).find(|&i| lo[i] >= hi[i]) {
        Some(i) => Err(Fail::new(pos, format!("{name}(f, x, lo, hi): the box needs lo < hi in every unknown, but lo({}) = {} and hi({}) = {}", i + 1, lo[i], i + 1, hi[i]))),
        None => Ok(()),
    }
}

/// The largest p ≤ `per_unknown` with p^k ≤ `total` (grid points per unknown of a box
/// of k unknowns); `None` when even p = 2 is over.
pub(super) fn points_per_unknown(k: usize, per_unknown: usize, total: usize) -> Option<usize> {
    let mut p = 1usize;
    while p < per_unknown && (p + 1).checked_pow(k as u32).is_some_and(|s| s <= total) {
        p += 1;
    }
    (p >= 2).then_some(p)
}

/// The centre of cell `n` of the grid of p^k cells (the first unknown varies fastest).
fn grid_point(lo: &DVector<f64>, hi: &DVector<f64>, p: usize, n: usize) -> DVector<f64> {
    let mut rem = n;
    DVector::from_fn(lo.len(), |i, _| {
        let j = rem % p;
        rem /= p;
        lo[i] + (j as f64 + 0.5) / p as f64 * (hi[i] - lo[i])
    })
}

fn inside(x: &DVector<f64>, lo: &DVector<f64>, hi: &DVector<f64>, width: f64) -> bool {
    let slack = 1e-9 * width.max(1.0);
    (0..x.len()).all(|i| x[i] >= lo[i] - slack && x[i] <= hi[i] + slack)
}

/// Adds r unless a root within 10⁻⁷ · max(1, box width) is known (keeping the one with
/// the smaller ‖f‖).
fn add_root(roots: &mut Vec<Root>, r: Root, width: f64) {
    let same = 1e-7 * width.max(1.0);
    match roots.iter_mut().find(|o| (&o.x - &r.x).amax() <= same) {
        Some(o) if r.residual < o.residual => *o = r,
        Some(_) => {}
        None => roots.push(r),
    }
}

impl Problem<'_> {
    /// The roots as the columns of a k × r matrix; with derivatives asked by an outer
    /// jacobian, ∂x/∂p = −(∂f/∂x)⁻¹ ∂f/∂p at each root.
    fn result(&self, roots: &[Root], pos: usize) -> Result<JMat, Fail> {
        let k = self.unknowns.len();
        let mut out = JMat::from_fn(k, roots.len(), |i, j| Jet2::c(roots[j].x[i]));
        if self.call.outer.is_empty() {
            return Ok(out);
        }
        if self.call.order >= 2 {
            return Err(Fail::new(pos, "nsolve(): second derivatives of a root (a hessian through nsolve) are not computed; differentiate f instead"));
        }
        for (j, r) in roots.iter().enumerate() {
            let d = self.implicit(&r.x, pos)?;
            for i in 0..k {
                out.data[i * roots.len() + j].g = d.row(i).iter().copied().collect();
            }
        }
        Ok(out)
    }

    /// ∂x/∂p (k × the outer variables; zero for an outer variable that is an unknown).
    fn implicit(&self, x: &DVector<f64>, pos: usize) -> Result<DMatrix<f64>, Fail> {
        let outer = &self.call.outer;
        let params: Vec<Var> = outer
            .iter()
            .copied()
            .filter(|v| !self.unknowns.contains(v))
            .collect();
        let mut vars = self.unknowns.to_vec();
        vars.extend(&params);
        let v = jets_at(self.call, &self.trial, x, vars)?;
        let k = self.unknowns.len();
        let g = |i: usize, a: usize| v.data[i].g.get(a).copied().unwrap_or(0.0);
        let jx = DMatrix::from_fn(k, k, &g);
        let jp = DMatrix::from_fn(k, params.len(), |i, a| g(i, k + a));
        let dxdp = jx.lu().solve(&(-jp)).ok_or_else(|| Fail::new(pos, "nsolve(): the Jacobian ∂f/∂x is singular at the root, so the root has no derivative"))?;
        Ok(DMatrix::from_fn(k, outer.len(), |i, a| {
            params
                .iter()
                .position(|p| *p == outer[a])
                .map_or(0.0, |b| dxdp[(i, b)])
        }))
    }
}

/// `at(f, x, v)`: f with the variables x at the numbers v (every definition f reads
/// evaluated again there), e.g. `at(p, q, qE)` the tip at a root. Under an outer
/// jacobian, the chain rule d f(v(p), p)/dp = ∂f/∂x ∂v/∂p + ∂f/∂p (first order).
pub(crate) fn at(call: &Call, v: &JMat, pos: usize) -> Result<JMat, Fail> {
    let xs = call.unknowns;
    let k = xs.len();
    if v.data.len() != k || (v.rows != 1 && v.cols != 1) {
        let d = Dims::new(v.rows, v.cols);
        return Err(Fail::shapes(
            pos,
            format!(
                "at(f, x, v): v is a {d} matrix but x names {k} variable(s) (give a {k}×1 column)"
            ),
            &[d],
        ));
    }
    if call.order >= 2 {
        return Err(Fail::new(
            pos,
            "at(): second derivatives through at() are not computed",
        ));
    }
    let outer = call.outer;
    let params: Vec<Var> = outer.iter().copied().filter(|w| !xs.contains(w)).collect();
    let mut vars = xs.to_vec();
    vars.extend(&params);
    let trial = Trial::new(call, xs);
    let e = jets_at(call, &trial, &point(v), vars).map_err(|f| {
        let message = format!(
            "at(): with {} = {}: {}",
            names(xs),
            fmt_point(&point(v)),
            f.message
        );
        Fail { message, ..f }
    })?;
    if outer.is_empty() {
        return Ok(e.map(|j| Jet2::c(j.v)));
    }
    Ok(e.map(|j| {
        let d = |a: usize| j.g.get(a).copied().unwrap_or(0.0);
        let g = (0..outer.len())
            .map(|a| {
                let through: f64 = (0..k)
                    .map(|i| d(i) * v.data[i].g.get(a).copied().unwrap_or(0.0))
                    .sum();
                let direct = params
                    .iter()
                    .position(|p| *p == outer[a])
                    .map_or(0.0, |b| d(k + b));
                through + direct
            })
            .collect();
        Jet2 {
            v: j.v,
            g,
            h: Vec::new(),
        }
    }))
}

fn names(xs: &[Var]) -> String {
    let n: Vec<String> = xs.iter().map(|v| v.name()).collect();
    format!("({})", n.join(", "))
}

#[cfg(test)]
pub(crate) mod tests {
    //! Against closed forms and an independent root finder: the roots satisfy f within
    //! 1e-10, the cubic's roots are the companion-matrix roots of
    //! [`crate::numerics::roots::real_poly_roots`], a polynomial system's four roots are
    //! all found, and the implicit derivative is 1/(2√p) for x² = p.
    use std::collections::HashMap;

    use super::super::builtins::{Arg, Builtins, Signature, Tangent};
    use super::super::{evaluate, DefineError, Definition, Evaluation};
    use crate::numerics::roots::real_poly_roots;
    use crate::symbolic::{Expr, Var};

    /// No robot; the symbols p = 2 and w (no value).
    struct Bare(HashMap<Var, f64>);

    impl Builtins for Bare {
        fn dof(&self) -> usize {
            0
        }
        fn signature(&self, _: &str) -> Option<Signature> {
            None
        }
        fn names(&self) -> Vec<String> {
            Vec::new()
        }
        fn is_parameter(&self, name: &str) -> bool {
            name == "p" || name == "w"
        }
        fn value(&self, var: Var) -> Option<f64> {
            self.0.get(&var).copied()
        }
        fn exact(&self, _: &str, _: &[Arg]) -> Result<Vec<Vec<Expr>>, String> {
            Err("no built-ins".into())
        }
        fn numeric(&self, _: &str, _: &[Arg], _: &[Var], _: usize) -> Result<Tangent, String> {
            Err("no built-ins".into())
        }
    }

    /// Evaluates `defs` without a robot, with the symbols p = 2 and w (no value).
    pub(crate) fn run(defs: &[(&str, &str)]) -> Result<Vec<Evaluation>, DefineError> {
        let model = Bare(HashMap::from([(Var::param("p"), 2.0)]));
        let defs: Vec<Definition> = defs.iter().map(|(k, t)| Definition::new(k, t)).collect();
        evaluate(&defs, &model)
    }

    fn numbers(e: &Evaluation) -> Vec<f64> {
        let m = e.numbers().expect("numbers");
        // Column by column (a root per column).
        m.iter().copied().collect()
    }

    fn circle_line(x: f64, y: f64) -> [f64; 2] {
        [x * x + y * y - 2.0, x - y]
    }

    #[test]
    fn newton_from_a_start_finds_the_root_of_a_circle_and_a_line() {
        let out = run(&[("r", "nsolve([x^2 + y^2 - 2; x - y], [x, y], [2; 0.5])")]).unwrap();
        let r = numbers(&out[0]);
        let f = circle_line(r[0], r[1]);
        assert!(f[0].abs() <= 1e-10 && f[1].abs() <= 1e-10, "{r:?}");
        assert!(
            (r[0] - 1.0).abs() <= 1e-12 && (r[1] - 1.0).abs() <= 1e-12,
            "{r:?}"
        );
        assert!(
            out[0].methods[0].contains("damped Newton"),
            "{:?}",
            out[0].methods
        );
    }

    #[test]
    fn the_box_search_finds_every_root_of_a_cubic_as_the_companion_matrix_does() {
        let out = run(&[("r", "nsolve(z^3 - 2*z^2 - 5*z + 6 + 0.5*z, z, -4, 5)")]).unwrap();
        let got = numbers(&out[0]);
        let mut want = real_poly_roots(&[6.0, -4.5, -2.0, 1.0]);
        want.sort_by(f64::total_cmp);
        assert_eq!(got.len(), want.len(), "{got:?} vs {want:?}");
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() <= 1e-10, "{got:?} vs {want:?}");
        }
    }

    #[test]
    fn the_box_search_finds_all_four_roots_of_a_polynomial_system() {
        // x² = 1, y² = x + 3: (−1, ±√2), (1, ±2).
        let out = run(&[(
            "r",
            "nsolve([x^2 - 1; y^2 - x - 3], [x, y], [-3; -3], [3; 3])",
        )])
        .unwrap();
        let e = &out[0];
        assert_eq!((e.rows, e.cols), (2, 4), "{:?}", e.numbers());
        let m = e.numbers().unwrap();
        let s2 = 2f64.sqrt();
        let want = [(-1.0, -s2), (-1.0, s2), (1.0, -2.0), (1.0, 2.0)];
        for (j, (x, y)) in want.iter().enumerate() {
            assert!(
                (m[(0, j)] - x).abs() <= 1e-10 && (m[(1, j)] - y).abs() <= 1e-10,
                "{m}"
            );
            let f = [m[(0, j)].powi(2) - 1.0, m[(1, j)].powi(2) - m[(0, j)] - 3.0];
            assert!(f.iter().all(|r| r.abs() <= 1e-10), "{f:?}");
        }
        assert!(e.methods[0].contains("4 root(s)"), "{:?}", e.methods);
    }

    #[test]
    fn a_root_differentiated_by_an_outer_jacobian_follows_the_implicit_function() {
        let out = run(&[
            ("r", "nsolve(x^2 - p, x, 1)"),
            ("dr", "jacobian(nsolve(x^2 - p, x, 1), p)"),
        ])
        .unwrap();
        assert!((numbers(&out[0])[0] - 2f64.sqrt()).abs() <= 1e-12);
        let want = 1.0 / (2.0 * 2f64.sqrt());
        assert!(
            (numbers(&out[1])[0] - want).abs() <= 1e-12,
            "{:?}",
            numbers(&out[1])
        );
    }

    fn message(defs: &[(&str, &str)]) -> String {
        run(defs).expect_err("an error").to_string()
    }

    #[test]
    fn bad_input_names_the_definition_and_the_reason() {
        let m = message(&[("r", "nsolve([x; y; x], [x, y], [1; 1])")]);
        assert!(
            m.contains("define.r") && m.contains("3×1") && m.contains("2 unknown"),
            "{m}"
        );
        let m = message(&[("r", "nsolve([x; y], [x, y], [1; 1; 1])")]);
        assert!(m.contains("start x0 is a 3×1"), "{m}");
        let m = message(&[("s", "nsolve([x - y; 2*x - 2*y], [x, y], [1; 0])")]);
        assert!(
            m.contains("define.s") && m.contains("singular") && m.contains("σ_min"),
            "{m}"
        );
        let m = message(&[("r", "nsolve(x^2 + 1, x, 0.5)")]);
        assert!(m.contains("no convergence") && m.contains("1.000e0"), "{m}");
        let m = message(&[("r", "nsolve(x^2 + 1, x, -2, 2)")]);
        assert!(
            m.contains("no root in the box") && m.contains("50 starts"),
            "{m}"
        );
        let m = message(&[("r", "nsolve(x - w, x, 0)")]);
        assert!(
            m.contains("numeric") && m.contains("`w` has no numeric value"),
            "{m}"
        );
        let m = message(&[("r", "nsolve(x - 1, [x, x], 0)")]);
        assert!(m.contains("listed twice"), "{m}");
        let nine = "[a; b; c; d; e1; f; g1; h; i], [a, b, c, d, e1, f, g1, h, i]";
        let m = message(&[("r", &format!("nsolve({nine}, zeros(9, 1), ones(9, 1))"))]);
        assert!(m.contains("2^9 starts") && m.contains("256"), "{m}");
    }

    #[test]
    fn the_grid_has_at_most_the_stated_starts() {
        for k in 1..=8 {
            let p = super::points_per_unknown(k, super::MAX_POINTS, super::MAX_STARTS).unwrap();
            assert!(p.pow(k as u32) <= super::MAX_STARTS, "{k}: {p}");
            assert!(p == super::MAX_POINTS || (p + 1).pow(k as u32) > super::MAX_STARTS);
        }
        assert!(super::points_per_unknown(9, super::MAX_POINTS, super::MAX_STARTS).is_none());
    }

    /// The SVD's verdict on J: σ_min > SING σ_max (and σ_max finite, positive).
    fn svd_regular(a: &nalgebra::DMatrix<f64>) -> bool {
        let sv = a.clone().svd(false, false).singular_values;
        let (smax, smin) = (sv.max(), sv.min());
        smax.is_finite() && smax > 0.0 && smin > super::SING * smax
    }

    #[test]
    fn the_lu_certificate_never_overrules_the_svd() {
        // A = R(θ) diag(1, s) R(φ)ᵀ ⊕ (a 2×2 block) with σ_min/σ_max = s from 1 to
        // 1e-17: the certificate may only say "regular" where the SVD does, and it does
        // so for the well-conditioned ones (where the SVD is skipped).
        use nalgebra::{DMatrix, DVector};
        let rot = |t: f64| DMatrix::from_row_slice(2, 2, &[t.cos(), -t.sin(), t.sin(), t.cos()]);
        let mut certified = 0;
        for e in 0..=34 {
            let s = 10f64.powf(-(e as f64) / 2.0);
            for (t, p) in [(0.3, 1.1), (2.0, -0.7), (0.0, 0.0)] {
                let d = DMatrix::from_diagonal(&DVector::from_vec(vec![3.0, 3.0 * s]));
                let a = rot(t) * d * rot(p).transpose();
                let lu = a.clone().lu();
                let c = super::clearly_regular(&a, &lu);
                assert!(!c || svd_regular(&a), "s = {s:e}: certified but singular");
                certified += usize::from(c);
                if c {
                    let b = DVector::from_vec(vec![1.0, -2.0]);
                    let sample = super::Sample {
                        f: b.clone(),
                        jac: a.clone(),
                    };
                    let dx = super::newton_step(&sample).expect("regular");
                    assert_eq!(dx, a.clone().lu().solve(&(-&b)).unwrap());
                }
            }
        }
        assert!(certified >= 3 * 15, "{certified}");
        let sing = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        assert!(!super::clearly_regular(&sing, &sing.clone().lu()));
        let sample = super::Sample {
            f: DVector::from_vec(vec![1.0, 1.0]),
            jac: sing,
        };
        assert!(super::newton_step(&sample).is_err());
    }
}
