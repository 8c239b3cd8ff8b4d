//! Nonlinear springs: a spring given by its potential U(δ) or by its force on the first
//! body F(δ) = −U′(δ), δ = x₁ − x₂, written in the `[define]` language
//! ([`crate::define::user`]).
//!
//! - The symbolic analysis (equilibrium, Lyapunov, Routh, transfer functions) uses the
//!   spring linearized at δ = 0, stiffness U″(0) = −F′(0), exact in the symbols (read by
//!   the input pass, [`super::input`]).
//! - At the numeric instance, [`equilibria`] finds every equilibrium of the closed loop
//!   K̄₀ q + Σ_s e_s U′_s(e_sᵀ q) = b (K̄₀: the closed loop without the nonlinear springs;
//!   e_s = e_a − e_b) with each coordinate in the stated interval: Newton from a grid of
//!   starts (a budget of [`MAX_STARTS`] starts × [`NEWTON_STEPS`] steps), each root kept
//!   when its residual is ≤ [`RESIDUAL`] · scale and distinct from the others; and at
//!   each, the linearization K̄ = K̄₀ + Σ_s U″_s e_s e_sᵀ with the eigenvalues of the
//!   linearized state matrix and their verdict (today's instance analysis).

use std::collections::{BTreeSet, HashMap};

use nalgebra::{DMatrix, DVector};

use super::compute::closed_loop::{at, close, ActuatorLaw, Instance, MechanicalSystem};
use super::compute::numeric::{self, StateSpace};
use crate::define::user::{JointSpace, UserFn};
use crate::problem::Problem;
use crate::report::{Section, Value};
use crate::symbolic::{Expr, Var};

/// The deformation's name in a spring's law.
pub const DELTA: &str = "delta";
/// Most Newton starts in all.
pub const MAX_STARTS: usize = 4096;
/// Newton steps per start.
pub const NEWTON_STEPS: usize = 60;
/// A root's residual bound, relative to the scale of the forces.
pub const RESIDUAL: f64 = 1e-10;

/// A nonlinear spring between bodies `a` and `b` (None: the ground).
#[derive(Clone, Debug)]
pub struct NlSpring {
    pub name: String,
    pub a: usize,
    pub b: Option<usize>,
    /// U(δ) or F(δ).
    pub law: UserFn,
    /// The law is the force F = −U′ (else the potential U).
    pub is_force: bool,
}

impl NlSpring {
    /// U′(δ) and U″(δ) at the symbols' numbers.
    fn slope(&self, space: &JointSpace) -> Result<(f64, f64), String> {
        let t = self.law.at(space).map_err(|e| e.message)?;
        let sign = if self.is_force { -1.0 } else { 1.0 };
        let (u1, u2) = if self.is_force {
            (t.value[0], t.jacobian[(0, 0)])
        } else {
            (t.jacobian[(0, 0)], t.hessians[0][(0, 0)])
        };
        Ok((sign * u1, sign * u2))
    }
}

/// The declared symbols and δ.
pub(super) fn params(p: &Problem) -> BTreeSet<String> {
    let mut out: BTreeSet<String> = p.symbols.iter().map(|s| s.name.clone()).collect();
    out.insert(DELTA.to_string());
    out
}

/// Where to search, read from `[analysis] equilibria`.
#[derive(Clone, Debug)]
pub struct Search {
    pub lower: f64,
    pub upper: f64,
    /// Starts per coordinate.
    pub samples: usize,
}

/// One equilibrium at the instance, with its linearization.
pub struct ForcedEquilibrium {
    pub q: DVector<f64>,
    pub residual: f64,
    /// K̄ = K̄₀ + Σ U″ e eᵀ at q̄.
    pub k: DMatrix<f64>,
    pub eigenvalues: Vec<(f64, f64)>,
    pub verdict: &'static str,
}

/// The numbers the laws need: the declared values and the instance.
fn numbers(p: &Problem, inst: &Instance) -> Option<HashMap<String, f64>> {
    let of = |n: &str| inst.get(&Var::param(n)).map_or(f64::NAN, |x| x.to_f64());
    let env = crate::problem::Env::new(p, &of).ok()?;
    let out: HashMap<String, f64> = env.values.into_iter().collect();
    out.values().all(|x| x.is_finite()).then_some(out)
}

/// The closed loop without the nonlinear springs at the instance: M̄, D̄, K̄₀, b.
type Numeric = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DVector<f64>);

fn loop_without(
    plant: &MechanicalSystem,
    laws: &[ActuatorLaw],
    springs: &[NlSpring],
    inst: &Instance,
) -> Option<Numeric> {
    let mut bare = plant.clone();
    for s in springs {
        if let Some(k) = plant.springs.iter().find(|x| x.name == s.name) {
            uncouple(&mut bare.k, s.a, s.b, &k.k);
        }
    }
    let lp = close(&bare, laws);
    let n = lp.n;
    let num = |m: &[Vec<Expr>]| -> Option<DMatrix<f64>> {
        let mut out = DMatrix::zeros(n, n);
        for i in 0..n {
            for j in 0..n {
                out[(i, j)] = at(&m[i][j], inst)?;
            }
        }
        Some(out)
    };
    let mut b = DVector::zeros(n);
    for i in 0..n {
        b[i] = numeric::ratio(&lp.b[i], inst, "b").ok()??;
    }
    Some((num(&lp.m)?, num(&lp.d)?, num(&lp.k)?, b))
}

/// Removes a spring's stiffness from K (the inverse of the plant's coupling).
fn uncouple(k: &mut [Vec<Expr>], a: usize, b: Option<usize>, st: &Expr) {
    k[a][a] -= st;
    if let Some(b) = b {
        k[b][b] -= st;
        k[a][b] += st;
        k[b][a] += st;
    }
}

/// e_s = e_a − e_b.
fn direction(s: &NlSpring, n: usize) -> DVector<f64> {
    let mut e = DVector::zeros(n);
    e[s.a] = 1.0;
    if let Some(b) = s.b {
        e[b] = -1.0;
    }
    e
}

/// The residual K̄₀ q + Σ e_s U′_s − b and its Jacobian K̄₀ + Σ U″_s e_s e_sᵀ at q.
struct Balance<'a> {
    k0: &'a DMatrix<f64>,
    b: &'a DVector<f64>,
    springs: &'a [NlSpring],
    params: &'a BTreeSet<String>,
    values: &'a HashMap<String, f64>,
}

impl Balance<'_> {
    fn at(&self, q: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>), String> {
        let n = q.len();
        let mut r = self.k0 * q - self.b;
        let mut j = self.k0.clone();
        let mut values = self.values.clone();
        for s in self.springs {
            let e = direction(s, n);
            values.insert(DELTA.to_string(), e.dot(q));
            let space = JointSpace::at(&[], self.params, &values, &[]);
            let (u1, u2) = s.slope(&space)?;
            r += &e * u1;
            j += &e * e.transpose() * u2;
        }
        Ok((r, j))
    }
}

/// The grid of starts: `samples` per coordinate over the interval, at most
/// [`MAX_STARTS`] in all (fewer per coordinate when n is large).
fn starts(n: usize, search: &Search) -> Vec<DVector<f64>> {
    let mut per = search.samples.max(2);
    while per.checked_pow(n as u32).is_none_or(|t| t > MAX_STARTS) && per > 2 {
        per -= 1;
    }
    let total = per.saturating_pow(n as u32).min(MAX_STARTS);
    let step = (search.upper - search.lower) / (per - 1) as f64;
    (0..total)
        .map(|mut k| {
            DVector::from_fn(n, |_, _| {
                let i = k % per;
                k /= per;
                search.lower + step * i as f64
            })
        })
        .collect()
}

/// Every equilibrium in the box, sorted, with its linearization and verdict; `None`
/// when a symbol has no number at the instance.
pub fn equilibria(
    p: &Problem,
    (plant, laws): (&MechanicalSystem, &[ActuatorLaw]),
    springs: &[NlSpring],
    inst: &Instance,
    search: &Search,
) -> Result<Option<Vec<ForcedEquilibrium>>, String> {
    let (Some(values), Some((m, d, k0, b))) =
        (numbers(p, inst), loop_without(plant, laws, springs, inst))
    else {
        return Ok(None);
    };
    let params = params(p);
    let bal = Balance {
        k0: &k0,
        b: &b,
        springs,
        params: &params,
        values: &values,
    };
    let scale = 1.0 + b.amax() + k0.amax() * search.lower.abs().max(search.upper.abs());
    let mut roots: Vec<DVector<f64>> = Vec::new();
    for x0 in starts(plant.names.len(), search) {
        let err = |x: &DVector<f64>| bal.at(x).map_or_else(|_| x * f64::NAN, |(r, _)| -r);
        let jac = |x: &DVector<f64>| bal.at(x).ok().map(|(_, j)| j);
        let tol = RESIDUAL * scale;
        let Some(x) = crate::numerics::newton::square(err, jac, &x0, (tol, tol), NEWTON_STEPS)
        else {
            continue;
        };
        let inside = x
            .iter()
            .all(|v| *v >= search.lower - 1e-9 && *v <= search.upper + 1e-9);
        let fresh = roots
            .iter()
            .all(|r| (r - &x).amax() > 1e-7 * (1.0 + x.amax()));
        if inside && fresh {
            roots.push(x);
        }
    }
    roots.sort_by(|a, b| {
        a.iter()
            .partial_cmp(b.iter())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut out = Vec::new();
    for q in roots {
        let (r, k) = bal.at(&q)?;
        let (eigenvalues, verdict) = linearized(&m, &d, &k)?;
        out.push(ForcedEquilibrium {
            residual: r.amax(),
            q,
            k,
            eigenvalues,
            verdict,
        });
    }
    Ok(Some(out))
}

/// Eigenvalues (re, im) and the verdict of the spectrum.
type Spectrum = (Vec<(f64, f64)>, &'static str);

/// The eigenvalues of ẋ = A x for M̄ δq̈ + D̄ δq̇ + K̄ δq = 0, and their verdict.
fn linearized(m: &DMatrix<f64>, d: &DMatrix<f64>, k: &DMatrix<f64>) -> Result<Spectrum, String> {
    let n = m.nrows();
    let mi = m
        .clone()
        .try_inverse()
        .ok_or("M̄ is singular at the instance")?;
    let (mk, md) = (-(&mi * k), -(&mi * d));
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    for i in 0..n {
        a[(i, n + i)] = 1.0;
        for j in 0..n {
            a[(n + i, j)] = mk[(i, j)];
            a[(n + i, n + j)] = md[(i, j)];
        }
    }
    let ss = StateSpace {
        a,
        c: DVector::zeros(2 * n),
        n,
    };
    let ev = numeric::eigenvalues(&ss)?;
    let verdict = numeric::classify(&ss, &ev).spectrum.text();
    Ok((ev, verdict))
}

/// The section `nonlinear_equilibria`.
pub fn section(found: Option<&[ForcedEquilibrium]>, search: &Search) -> Section {
    let mut s = Section::new(
        "nonlinear_equilibria",
        "Equilibria with the nonlinear springs",
    );
    let Some(found) = found else {
        s.notes.push(
            "the equilibria need numbers for every symbol: give them in [analysis] instance".into(),
        );
        return s;
    };
    s.push(
        "count",
        "number of equilibria in the box",
        Value::Int(found.len() as i64),
    );
    for (i, e) in found.iter().enumerate() {
        let k = i + 1;
        let rows = |m: &DMatrix<f64>| {
            (0..m.nrows())
                .map(|r| m.row(r).iter().copied().collect())
                .collect()
        };
        s.push(
            &format!("q_bar_{k}"),
            &format!("q̄ ({k})"),
            Value::Vector(e.q.iter().copied().collect()),
        );
        s.push(
            &format!("residual_{k}"),
            &format!("max |K̄₀ q̄ + Σ e U′ − b| ({k})"),
            Value::Scalar(e.residual),
        );
        s.push(
            &format!("K_{k}"),
            &format!("K̄ linearized at q̄ ({k})"),
            Value::Matrix(rows(&e.k)),
        );
        let ev: Vec<Vec<f64>> = e
            .eigenvalues
            .iter()
            .map(|(re, im)| vec![*re, *im])
            .collect();
        s.push(
            &format!("eigenvalues_{k}"),
            &format!("eigenvalues (re, im) of the linearization ({k})"),
            Value::Matrix(ev),
        );
        s.push(
            &format!("stability_{k}"),
            &format!("stability of the linearization ({k})"),
            Value::Text(e.verdict.into()),
        );
    }
    s.notes.push(format!(
        "every equilibrium with each coordinate in [{}, {}]: Newton from {} starts per coordinate (at most {MAX_STARTS} in all, {NEWTON_STEPS} steps each), a root kept when its residual is ≤ {RESIDUAL:e} relative to the forces; the symbolic sections use each nonlinear spring linearized at δ = 0",
        search.lower, search.upper, search.samples
    ));
    s
}
