//! `solver = "time_scaling"`: torques along a rest-to-rest trajectory, its minimum time
//! under per-joint bounds |τ_i| ≤ τ_max,i, and uniform time scaling.
//!
//! A shape σ(τ), τ = t/T, fixes the motion up to its duration (see [`crate::algorithms::trajectory`]):
//! with q′ = dq/dτ, q″ = d²q/dτ², the torque at duration T is
//!
//!   τ(t) = (M(q) q″ + c(q, q′)) / T² + g(q),
//!
//! so, with x = 1/T² and a_i = (M q″ + c)_i, each instant and joint gives the linear
//! constraint −τ_max,i ≤ a_i x + g_i ≤ τ_max,i, i.e. x ≤ (±τ_max,i − g_i)/a_i. The largest
//! feasible x is the minimum of these bounds over the motion: T_min = 1/√x_max, found on
//! a grid over each smooth piece of the shape and refined by golden-section search
//! around every near-minimal grid point, so the binding instant is exact, not a grid
//! value. Since the feasible x form the interval [0, x_max], a duration T is feasible iff
//! T ≥ T_min, and the minimum uniform scaling factor of T is k = T_min/T (k < 1: the
//! motion may be sped up). Gravity alone must be sustainable: |g_i(q)| < τ_max,i on the
//! whole path.
//!
//! `profile = "minimum_time"` instead solves the rest-to-rest minimum-time problem for
//! systems whose dynamics along the straight joint-space line are constant (Cartesian
//! robots, a prismatic axis under gravity, a link without gravity): τ = m s̈ + g with
//! constant m = M Δ and g, so the optimum is bang-bang in s (bang-coast-bang under
//! velocity bounds) with asymmetric switching under gravity; when M is diagonal the axes
//! also decouple and each may run its own minimum-time profile.
//! See: Robotics 2, 13 Feb 2023, Ex. 2, eqs. (10)–(14).

use crate::algorithms::dynamics::{self, Workspace};
use crate::algorithms::kinematics::{self, task_terms};
use crate::algorithms::trajectory::{joint_units, Quantity, RateBounds, RestToRest, Shape};
use crate::error::{ensure_finite, unsolvable};
use crate::model::{ChainKind, RobotModel};
use crate::numerics::newton;
use crate::numerics::optimize::golden;
use crate::problem::read::positive_per_joint;
use crate::problem::timing::{BoundsSection, ScalingSection, TrajectorySection};
use crate::problem::{robot, Env};
use crate::report::finite::first_non_finite;
use crate::report::{Cell, Line, Report, Section, Series, Table, Value};
use nalgebra::{DMatrix, DVector, Vector3};

/// Default number of grid samples over [0, 1] before refinement.
pub const DEFAULT_SAMPLES: usize = 400;
/// Relative slack under which a bound counts as active (ties, constant-torque phases).
const ACTIVE: f64 = 1e-9;
/// Grid local minima refined at most, best first.
const MAX_CANDIDATES: usize = 6;

/// The motion's geometry: a straight line in joint space or of the end-effector position.
enum Geometry {
    Joint { q0: DVector<f64>, dq: DVector<f64> },
    Cartesian { p0: DVector<f64>, dp: DVector<f64> },
}

/// One instant of the normalized motion (T = 1): q, q′, q″ and the torque parts.
#[derive(Debug, Clone)]
pub struct GridSample {
    pub piece: usize,
    pub tau: f64,
    pub q: DVector<f64>,
    pub qp: DVector<f64>,
    pub qpp: DVector<f64>,
    /// M(q) q″.
    pub inertial: DVector<f64>,
    /// c(q, q′).
    pub velocity: DVector<f64>,
    /// g(q).
    pub gravity: DVector<f64>,
}

impl GridSample {
    /// The first part of the sample that is not a finite number, by name.
    fn non_finite_part(&self) -> Option<&'static str> {
        [
            ("q", &self.q),
            ("q′ = dq/dτ", &self.qp),
            ("q″ = d²q/dτ²", &self.qpp),
            ("M(q) q″", &self.inertial),
            ("c(q, q′)", &self.velocity),
            ("g(q)", &self.gravity),
        ]
        .into_iter()
        .find(|(_, v)| v.iter().any(|x| !x.is_finite()))
        .map(|(name, _)| name)
    }

    /// a = M q″ + c(q, q′): the part that scales with 1/T².
    pub fn dynamic(&self, i: usize) -> f64 {
        self.inertial[i] + self.velocity[i]
    }

    /// The torque of joint i at duration T.
    pub fn torque(&self, i: usize, t_total: f64) -> f64 {
        self.dynamic(i) / (t_total * t_total) + self.gravity[i]
    }
}

/// Evaluates the motion at any normalized instant.
struct Sampler<'m> {
    model: &'m RobotModel,
    ws: Workspace,
    shape: Shape,
    geometry: Geometry,
}

impl Sampler<'_> {
    /// The sample at τ in `piece`; `guess` seeds the inverse kinematics of a Cartesian path.
    fn at(&mut self, piece: usize, tau: f64, guess: &DVector<f64>) -> Option<GridSample> {
        let n = self.model.dof();
        let tm = self.shape.eval_piece(piece, tau);
        let (q, qp, qpp) = match &self.geometry {
            Geometry::Joint { q0, dq } => (q0 + dq * tm.s, dq * tm.ds, dq * tm.dds),
            Geometry::Cartesian { p0, dp } => {
                let target = p0 + dp * tm.s;
                let q = inverse_position(self.model, &target, guess)?;
                let (j, _, _) = task_terms(self.model, "position", &q, &DVector::zeros(n))?;
                let lu = j.lu();
                let qp = lu.solve(&(dp * tm.ds))?;
                let (_, jdqd, _) = task_terms(self.model, "position", &q, &qp)?;
                let qpp = lu.solve(&(dp * tm.dds - jdqd))?;
                (q, qp, qpp)
            }
        };
        let z = vec![0.0; n];
        let zero_g = Vector3::zeros();
        let mut inertial = DVector::zeros(n);
        let mut velocity = DVector::zeros(n);
        let mut gravity = DVector::zeros(n);
        dynamics::rnea_in(
            self.model,
            &mut self.ws,
            q.as_slice(),
            &z,
            qpp.as_slice(),
            &zero_g,
            inertial.as_mut_slice(),
        );
        dynamics::rnea_in(
            self.model,
            &mut self.ws,
            q.as_slice(),
            qp.as_slice(),
            &z,
            &zero_g,
            velocity.as_mut_slice(),
        );
        dynamics::rnea_in(
            self.model,
            &mut self.ws,
            q.as_slice(),
            &z,
            &z,
            &self.model.gravity,
            gravity.as_mut_slice(),
        );
        Some(GridSample {
            piece,
            tau,
            q,
            qp,
            qpp,
            inertial,
            velocity,
            gravity,
        })
    }
}

/// The task position (x, y) of a planar chain or (x, y, z) of a spatial one.
fn task_position(model: &RobotModel, q: &DVector<f64>) -> DVector<f64> {
    let p = kinematics::end_effector(model, q).p;
    match model.chain {
        ChainKind::Planar => DVector::from_vec(vec![p.x, p.y]),
        ChainKind::Spatial => DVector::from_vec(vec![p.x, p.y, p.z]),
    }
}

/// Newton's method for f(q) = p from `guess` (square position Jacobian).
fn inverse_position(
    model: &RobotModel,
    target: &DVector<f64>,
    guess: &DVector<f64>,
) -> Option<DVector<f64>> {
    let n = model.dof();
    let scale = 1.0 + target.norm();
    newton::square(
        |q| target - task_position(model, q),
        |q| task_terms(model, "position", q, &DVector::zeros(n)).map(|t| t.0),
        guess,
        (1e-14 * scale, 1e-10 * scale),
        50,
    )
}

/// The largest x = 1/T² that keeps |a x + g| ≤ u (u > |g|); ∞ when a = 0.
fn x_bound(a: f64, g: f64, u: f64) -> f64 {
    if a > 0.0 {
        (u - g) / a
    } else if a < 0.0 {
        (-u - g) / a
    } else {
        f64::INFINITY
    }
}

/// min over joints of the x bound at a sample, with the joint that attains it.
fn h(s: &GridSample, u: &[f64]) -> (f64, usize) {
    (0..u.len())
        .map(|i| (x_bound(s.dynamic(i), s.gravity[i], u[i]), i))
        .fold((f64::INFINITY, 0), |m, c| if c.0 < m.0 { c } else { m })
}

/// Where the bound binds: x_max = 1/T_min², the instant, the joint, the sample there.
#[derive(Debug, Clone)]
pub struct Binding {
    pub x_max: f64,
    pub sample: GridSample,
    pub joint: usize,
    /// Grid intervals [τ_a, τ_b] where the bound is active within [`ACTIVE`].
    pub active: Vec<(f64, f64)>,
}

impl Binding {
    pub fn t_min(&self) -> f64 {
        1.0 / self.x_max.sqrt()
    }
}

/// The grid, the sampler, and the answers computed from them.
struct Motion<'m> {
    sampler: Sampler<'m>,
    grid: Vec<GridSample>,
}

impl Motion<'_> {
    /// The sample at (piece, τ), seeded from the nearest grid sample; `None` where the
    /// path cannot be followed or the sample is not finite.
    fn at(&mut self, piece: usize, tau: f64) -> Option<GridSample> {
        let guess = match &self.sampler.geometry {
            Geometry::Joint { q0, .. } => q0.clone(),
            Geometry::Cartesian { .. } => self
                .grid
                .iter()
                .min_by(|a, b| (a.tau - tau).abs().total_cmp(&(b.tau - tau).abs()))
                .map(|s| s.q.clone())?,
        };
        self.sampler
            .at(piece, tau, &guess)
            .filter(|s| s.non_finite_part().is_none())
    }

    /// Refines the minimum of `f` around grid index k (within its piece).
    fn refine(&mut self, k: usize, f: &dyn Fn(&GridSample) -> f64) -> (f64, GridSample) {
        let piece = self.grid[k].piece;
        let lo = if k > 0 && self.grid[k - 1].piece == piece {
            self.grid[k - 1].tau
        } else {
            self.grid[k].tau
        };
        let hi = if k + 1 < self.grid.len() && self.grid[k + 1].piece == piece {
            self.grid[k + 1].tau
        } else {
            self.grid[k].tau
        };
        let mut eval = |t: f64| self.at(piece, t).map_or(f64::INFINITY, |s| f(&s));
        let (t, v) = golden(lo, hi, &mut eval);
        let s = self.at(piece, t).unwrap_or_else(|| self.grid[k].clone());
        let grid_v = f(&self.grid[k]);
        if grid_v <= v {
            (grid_v, self.grid[k].clone())
        } else {
            (v, s)
        }
    }

    /// The minimum of `f` over the motion: the grid's local minima (a plateau counts
    /// once, by its first point) within 5 % of the best grid value, at most
    /// [`MAX_CANDIDATES`] of them, each refined.
    fn minimize(&mut self, f: &dyn Fn(&GridSample) -> f64) -> (f64, GridSample) {
        let vals: Vec<f64> = self.grid.iter().map(f).collect();
        let best = vals.iter().copied().fold(f64::INFINITY, f64::min);
        if !best.is_finite() {
            return (best, self.grid[0].clone());
        }
        let margin = 0.05 * best.abs() + 1e-12;
        let same_piece = |a: usize, b: usize| self.grid[a].piece == self.grid[b].piece;
        let mut candidates: Vec<usize> = Vec::new();
        for k in 0..vals.len() {
            let plateau = k > 0 && same_piece(k - 1, k) && vals[k - 1] == vals[k];
            let left = k == 0 || !same_piece(k - 1, k) || vals[k - 1] > vals[k];
            let right = k + 1 == vals.len() || !same_piece(k + 1, k) || vals[k + 1] >= vals[k];
            if !plateau && left && right && vals[k] <= best + margin {
                candidates.push(k);
            }
        }
        candidates.sort_by(|a, b| vals[*a].total_cmp(&vals[*b]).then(a.cmp(b)));
        candidates.truncate(MAX_CANDIDATES);
        candidates.sort_unstable();
        let mut out: Option<(f64, GridSample)> = None;
        for k in candidates {
            let r = self.refine(k, f);
            // Ties (a bound active over an interval) keep the earliest instant.
            if out.as_ref().is_none_or(|o| r.0 < o.0 - 1e-12 * o.0.abs()) {
                out = Some(r);
            }
        }
        out.unwrap_or_else(|| {
            let k = vals.iter().position(|v| *v == best).unwrap_or(0);
            (best, self.grid[k].clone())
        })
    }

    /// max over the path of |g_i(q)| per joint, with the sample where it is reached.
    fn gravity_max(&mut self) -> Vec<(f64, GridSample)> {
        let n = self.sampler.model.dof();
        (0..n)
            .map(|i| {
                let (neg, s) = self.minimize(&|s: &GridSample| -s.gravity[i].abs());
                (-neg, s)
            })
            .collect()
    }

    /// Fails if gravity alone exceeds a bound somewhere on the path.
    fn check_gravity(&mut self, u: &[f64], key: &str) -> anyhow::Result<Vec<f64>> {
        let peaks = self.gravity_max();
        for (i, (ui, (need, s))) in u.iter().zip(&peaks).enumerate() {
            if need >= ui {
                return Err(unsolvable(
                    format!(
                        "the bound on joint {} cannot hold gravity: at t/T = {:.4} (q = {}) \
                         the joint needs |g{}| = {need:.4} to stand still, but {key} = {ui}",
                        i + 1,
                        s.tau,
                        fmt_vec(&s.q),
                        i + 1
                    ),
                    Some(format!(
                        "raise the bound of joint {} above {need:.4}, or change the path",
                        i + 1
                    )),
                ));
            }
        }
        Ok(peaks.into_iter().map(|(g, _)| g).collect())
    }

    /// The minimum time under the bounds `u` (gravity already checked).
    fn binding(&mut self, u: &[f64]) -> anyhow::Result<Binding> {
        let (x_max, sample) = self.minimize(&|s: &GridSample| h(s, u).0);
        if x_max == f64::INFINITY {
            return Err(unsolvable(
                "the trajectory needs no dynamic torque (no mass moves along it): every duration is feasible",
                Some("give the moving links a mass or an inertia".into()),
            ));
        }
        let t_min = 1.0 / x_max.sqrt();
        if !(x_max > 0.0 && t_min.is_finite() && t_min > 0.0) {
            return Err(unsolvable(
                format!(
                    "the minimum time is beyond the range of f64 numbers: x = 1/T² = {x_max:e} at t/T = {:.4}",
                    sample.tau
                ),
                Some("give the bounds, masses and path physical magnitudes".into()),
            ));
        }
        let joint = h(&sample, u).1;
        let mut active = Vec::new();
        let mut open: Option<(f64, f64)> = None;
        for s in &self.grid {
            if h(s, u).0 <= x_max * (1.0 + ACTIVE) {
                open = Some(open.map_or((s.tau, s.tau), |(a, _)| (a, s.tau)));
            } else if let Some(iv) = open.take() {
                active.push(iv);
            }
        }
        active.extend(open);
        Ok(Binding {
            x_max,
            sample,
            joint,
            active,
        })
    }

    /// The largest |τ_i| over the motion at duration T, per joint, with the sample where
    /// it is reached; exit 2 when a torque at T is beyond the range of f64.
    fn joint_peaks(&mut self, t_total: f64) -> anyhow::Result<Vec<(f64, GridSample)>> {
        let n = self.sampler.model.dof();
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let (neg, s) = self.minimize(&|s: &GridSample| -s.torque(i, t_total).abs());
            if !neg.is_finite() {
                return Err(unsolvable(
                    format!(
                        "at T = {t_total:e} s the torque of joint {} is beyond the range of f64 numbers",
                        i + 1
                    ),
                    Some("give a longer duration (the torques grow as 1/T²)".into()),
                ));
            }
            out.push((-neg, s));
        }
        Ok(out)
    }

    /// [`Motion::joint_peaks`] with the sample and joint of the largest ratio |τ_i|/u_i.
    fn peaks(&mut self, t_total: f64, u: &[f64]) -> anyhow::Result<(Vec<f64>, GridSample, usize)> {
        let mut worst: Option<(f64, GridSample, usize)> = None;
        let mut peaks = Vec::with_capacity(u.len());
        for (i, (peak, s)) in self.joint_peaks(t_total)?.into_iter().enumerate() {
            let ratio = peak / u[i];
            if worst.as_ref().is_none_or(|w| ratio > w.0) {
                worst = Some((ratio, s, i));
            }
            peaks.push(peak);
        }
        let (_, s, i) = worst.expect("n ≥ 1");
        Ok((peaks, s, i))
    }
}

fn fmt_vec(v: &DVector<f64>) -> String {
    crate::report::format::vector(v.as_slice(), 4)
}

/// The unit of a joint-space quantity of `model` (one per joint for mixed chains).
fn unit_of(model: &RobotModel, of: Quantity) -> String {
    joint_units(model, of)
}

/// What `[trajectory]` asks for: a fixed shape timed by T, or the minimum-time profile.
#[derive(Debug, Clone, Copy)]
enum Profile {
    Shape(Shape),
    MinimumTime,
}

/// The solver entry point.
pub fn solve(env: &Env) -> anyhow::Result<Report> {
    let p = env.problem;
    p.reject_unused(&["robot", "trajectory", "bounds", "scaling"])?;
    let model = robot::build(env, p.require(&p.doc.robot, "robot")?)?;
    let n = model.dof();
    let tr: &TrajectorySection = p.require(&p.doc.trajectory, "trajectory")?;
    let q0 = DVector::from_vec(env.vec(&tr.start, "trajectory.start", Some(n))?);
    let q1 = DVector::from_vec(env.vec(&tr.goal, "trajectory.goal", Some(n))?);
    let u = match &p.doc.bounds {
        Some(b) => Some(positive_per_joint(env, &b.torque, "bounds.torque", n)?),
        None => None,
    };
    let profile = read_profile(env, tr)?;
    let report = if q0 == q1 {
        rest(env, &model, tr, profile, &q0, u.as_deref())?
    } else {
        match (profile, &p.doc.bounds, &u) {
            (Profile::MinimumTime, Some(bounds), Some(u)) => {
                minimum_time(env, &model, tr, bounds, &q0, &q1, u)?
            }
            (Profile::MinimumTime, _, _) => {
                return Err(p
                    .key_error(
                        "bounds",
                        "the minimum-time profile needs the torque bounds",
                        Some("add [bounds] torque = ... (one value, or one per joint)"),
                    )
                    .into())
            }
            (Profile::Shape(shape), _, _) => {
                shaped(env, &model, tr, shape, &q0, &q1, u.as_deref())?
            }
        }
    };
    ensure_finite(first_non_finite(&report))?;
    Ok(report)
}

/// `trajectory.profile` and its `accel_fraction`.
fn read_profile(env: &Env, tr: &TrajectorySection) -> anyhow::Result<Profile> {
    let p = env.problem;
    let profile = tr.profile.get_ref().as_str();
    let fraction = match (&tr.accel_fraction, profile) {
        (Some(f), "trapezoidal") => {
            let v = env.num(f, "trajectory.accel_fraction")?;
            if !(v > 0.0 && v <= 0.5) {
                return Err(p
                    .error(
                        "trajectory.accel_fraction",
                        f.span.clone(),
                        format!("the acceleration fraction must be in (0, 0.5], got {v}"),
                        Some("0.5 gives bang-bang; e.g. 0.25 accelerates for T/4".into()),
                    )
                    .into());
            }
            Some(v)
        }
        (Some(f), _) => {
            return Err(p
                .error(
                    "trajectory.accel_fraction",
                    f.span.clone(),
                    format!("profile `{profile}` takes no acceleration fraction"),
                    Some("remove `accel_fraction`, or use profile = \"trapezoidal\"".into()),
                )
                .into())
        }
        (None, _) => None,
    };
    Ok(Profile::Shape(match profile {
        "cubic" => Shape::Cubic,
        "quintic" => Shape::Quintic,
        "bang_bang" => Shape::BangBang,
        "harmonic" => Shape::Harmonic,
        "cycloidal" => Shape::Cycloidal,
        "trapezoidal" => Shape::Trapezoidal {
            fraction: fraction.ok_or_else(|| {
                p.error(
                    "trajectory.profile",
                    tr.profile.span(),
                    "a trapezoidal profile needs its acceleration phase",
                    Some("add accel_fraction = 0.25 (a fraction of T in (0, 0.5])".into()),
                )
            })?,
        },
        "minimum_time" => return Ok(Profile::MinimumTime),
        other => {
            return Err(p
                .error(
                    "trajectory.profile",
                    tr.profile.span(),
                    format!("unknown profile `{other}`"),
                    Some(
                        "use cubic, quintic, harmonic, cycloidal, bang_bang, trapezoidal (with accel_fraction) or minimum_time"
                            .into(),
                    ),
                )
                .into())
        }
    }))
}

/// The most grid samples (20 000 keep a Cartesian path, an inverse kinematics per
/// sample, under two seconds and the grid under 20 MB): the problem layer's limit.
use crate::problem::limits::MAX_SAMPLES;

/// `trajectory.samples`, within [20, [`MAX_SAMPLES`]].
fn read_samples(env: &Env, tr: &TrajectorySection) -> anyhow::Result<usize> {
    match &tr.samples {
        None => Ok(DEFAULT_SAMPLES),
        Some(s) if (20..=MAX_SAMPLES).contains(s.get_ref()) => Ok(*s.get_ref() as usize),
        Some(s) => Err(env
            .problem
            .error(
                "trajectory.samples",
                s.span(),
                format!("{} samples: give between 20 and {MAX_SAMPLES}", s.get_ref()),
                None,
            )
            .into()),
    }
}

/// A key that the current case does not use, refused rather than ignored.
fn unused_key(
    env: &Env,
    key: &str,
    span: std::ops::Range<usize>,
    why: &str,
    fix: &str,
) -> anyhow::Error {
    env.problem.error(key, span, why, Some(fix.into())).into()
}

/// Start = goal: the robot rests at q, q̇ = q̈ = 0, so τ = g(q) at every instant and for
/// any duration; the bounds, when given, must hold it.
fn rest(
    env: &Env,
    model: &RobotModel,
    tr: &TrajectorySection,
    profile: Profile,
    q: &DVector<f64>,
    u: Option<&[f64]>,
) -> anyhow::Result<Report> {
    let p = env.problem;
    let why = "the goal equals the start: the robot rests, and τ = g(q) for any duration";
    if let Some(v) = p.doc.bounds.as_ref().and_then(|b| b.velocity.as_ref()) {
        return Err(unused_key(
            env,
            "bounds.velocity",
            v.span(),
            why,
            "remove `velocity`",
        ));
    }
    if let Some(s) = &tr.samples {
        return Err(unused_key(
            env,
            "trajectory.samples",
            s.span(),
            why,
            "remove `samples`",
        ));
    }
    if p.doc.scaling.is_some() {
        return Err(p.key_error("scaling", why, Some("remove [scaling]")).into());
    }
    let g = dynamics::gravity(model, q);
    let tu = &unit_of(model, Quantity::Torque);
    let mut traj = Section::new("trajectory", "Trajectory");
    let name = match profile {
        Profile::Shape(s) => s.name(),
        Profile::MinimumTime => "minimum_time",
    };
    traj.push("profile", "profile", Value::Text(name.into()));
    push_ends(&mut traj, model, q, q);
    let mut sec = Section::new("rest", "At rest at q = q(0) = q(T)");
    sec.push("M", "M(q)", Value::from(&dynamics::mass_matrix(model, q)));
    sec.push("gravity", "g(q)", Value::from(&g)).unit(tu);
    sec.push("tau", "τ(t) = g(q) at every instant", Value::from(&g))
        .unit(tu);
    if let Some(u) = u {
        if let Some(i) = (0..g.len()).find(|&i| g[i].abs() >= u[i]) {
            return Err(unsolvable(
                format!(
                    "the bound on joint {} cannot hold gravity: at q = {} the joint needs |g{}| = {:.4} \
                     to stand still, but bounds.torque = {}",
                    i + 1,
                    fmt_vec(q),
                    i + 1,
                    g[i].abs(),
                    u[i]
                ),
                Some(format!("raise the bound of joint {} above {:.4}", i + 1, g[i].abs())),
            ));
        }
        sec.push("bound", "τ_max", Value::Vector(u.to_vec()))
            .unit(tu);
    }
    sec.notes.push(
        "start = goal: nothing moves (q̇ = q̈ = 0), so τ = M(q) q̈ + c(q, q̇) + g(q) = g(q) at every instant, \
         whatever the duration; there is no minimum time to find"
            .into(),
    );
    let mut report = Report::default();
    report.sections.push(traj);
    report.sections.push(sec);
    Ok(report)
}

/// q(0), q(T) and, for a joint-space line, Δq, in the joints' units.
fn push_ends(traj: &mut Section, model: &RobotModel, q0: &DVector<f64>, q1: &DVector<f64>) {
    let qu = &unit_of(model, Quantity::Position);
    traj.push("q_start", "q(0)", Value::from(q0)).unit(qu);
    traj.push("q_goal", "q(T)", Value::from(q1)).unit(qu);
}

/// A fixed shape: the torques along it, its minimum time under `[bounds]`, and
/// `[scaling]` (a duration to check and scale, or at which to read the torques).
fn shaped(
    env: &Env,
    model: &RobotModel,
    tr: &TrajectorySection,
    shape: Shape,
    q0: &DVector<f64>,
    q1: &DVector<f64>,
    u: Option<&[f64]>,
) -> anyhow::Result<Report> {
    let p = env.problem;
    if let Some(v) = p.doc.bounds.as_ref().and_then(|b| b.velocity.as_ref()) {
        return Err(unused_key(
            env,
            "bounds.velocity",
            v.span(),
            "velocity bounds apply to profile = \"minimum_time\" only",
            "remove `velocity`: a fixed shape's velocity scales with 1/T",
        ));
    }
    if u.is_none() && p.doc.scaling.is_none() {
        return Err(p.key_error("scaling",
            "without [bounds] the torques need a duration: there is no minimum time to find",
            Some("add [scaling] duration = T (the torques at T), or [bounds] torque = ... (the minimum time)"),
        )
        .into());
    }
    let samples = read_samples(env, tr)?;
    let (traj, geometry) = path(env, model, tr, shape, q0, q1)?;
    let space = if matches!(geometry, Geometry::Joint { .. }) {
        "joint"
    } else {
        "cartesian"
    };
    let mut motion = Motion::new(model, shape, geometry, samples, q0, q1)?;
    let tu = &unit_of(model, Quantity::Torque);
    let mut report = Report::default();
    report.sections.push(traj);
    let mut series = Vec::new();
    if let Some(u) = u {
        series = bounded(&mut motion, &mut report, q0, u, tu)?;
    } else {
        let g_max = motion.gravity_max().into_iter().map(|(g, _)| g).collect();
        report
            .sections
            .push(dynamics_section(model, q0, g_max, None, tu));
    }
    if let Some(sc) = &p.doc.scaling {
        let (sec, more) = scaling(env, sc, &mut motion, u, tu)?;
        report.sections.push(sec);
        series.extend(more);
    }
    report.series = series;
    report.notes.push(format!(
        "τ(t) = (M(q) q″ + c(q, q′))/T² + g(q) along the {} {} path; {} on {} grid samples and refined by \
         golden-section search.",
        shape.name(),
        space,
        if u.is_some() || p.doc.scaling.as_ref().is_some_and(|s| s.torque.is_some()) {
            "T_min = 1/√x_max with x_max = min over t, i of (±τ_max,i − g_i)/(M q″ + c)_i, found"
        } else {
            "the peaks of |τ_i| found"
        },
        motion.grid.len()
    ));
    Ok(report)
}

/// Under `[bounds]`: the gravity check, `dynamics`, `minimum_time` and the plots at
/// T_min.
fn bounded(
    motion: &mut Motion,
    report: &mut Report,
    q0: &DVector<f64>,
    u: &[f64],
    tu: &str,
) -> anyhow::Result<Vec<Series>> {
    let g_max = motion.check_gravity(u, "bounds.torque")?;
    let model = motion.sampler.model;
    report
        .sections
        .push(dynamics_section(model, q0, g_max, Some(u), tu));
    let b = motion.binding(u)?;
    report
        .sections
        .push(minimum_time_section(motion, &b, u, tu)?);
    let mut series = profile_series(motion, b.t_min(), "", "at T_min");
    series.extend(torque_series(motion, b.t_min(), Some(u), "tau", "at T_min"));
    Ok(series)
}

/// `trajectory` section and the geometry of the path (`trajectory.space`).
fn path(
    env: &Env,
    model: &RobotModel,
    tr: &TrajectorySection,
    shape: Shape,
    q0: &DVector<f64>,
    q1: &DVector<f64>,
) -> anyhow::Result<(Section, Geometry)> {
    let p = env.problem;
    let n = model.dof();
    let space = tr.space.as_ref().map_or("joint", |s| s.get_ref().as_str());
    let span = tr.space.as_ref().map_or(0..0, |s| s.span());
    let mut traj = Section::new("trajectory", "Trajectory");
    traj.push("profile", "profile", Value::Text(shape.name().into()));
    push_ends(&mut traj, model, q0, q1);
    let geometry = match space {
        "joint" => {
            let dq = q1 - q0;
            traj.push("delta", "Δq = q(T) − q(0)", Value::from(&dq))
                .unit(&unit_of(model, Quantity::Position));
            Geometry::Joint { q0: q0.clone(), dq }
        }
        "cartesian" => {
            let dim = match model.chain {
                ChainKind::Planar => 2,
                ChainKind::Spatial => 3,
            };
            if n != dim {
                return Err(p
                    .error(
                        "trajectory.space",
                        span,
                        format!(
                            "a Cartesian path needs as many joints as position coordinates ({dim}); the robot has {n}"
                        ),
                        Some("use space = \"joint\", or a non-redundant robot".into()),
                    )
                    .into());
            }
            let p0 = task_position(model, q0);
            let p1 = task_position(model, q1);
            let dp = &p1 - &p0;
            traj.push("p_start", "p(0)", Value::from(&p0)).unit("m");
            traj.push("p_goal", "p(T)", Value::from(&p1)).unit("m");
            traj.push("length", "L = ‖p(T) − p(0)‖", Value::Scalar(dp.norm()))
                .unit("m");
            Geometry::Cartesian { p0, dp }
        }
        other => {
            return Err(p
                .error(
                    "trajectory.space",
                    span,
                    format!("unknown space `{other}`"),
                    Some("use \"joint\" or \"cartesian\"".into()),
                )
                .into());
        }
    };
    Ok((traj, geometry))
}

impl<'m> Motion<'m> {
    /// The grid: samples per piece in proportion to its length, both ends included; every
    /// sample finite, and a Cartesian path ending at the goal configuration.
    fn new(
        model: &'m RobotModel,
        shape: Shape,
        geometry: Geometry,
        samples: usize,
        q0: &DVector<f64>,
        q1: &DVector<f64>,
    ) -> anyhow::Result<Self> {
        let mut sampler = Sampler {
            model,
            ws: Workspace::new(model),
            shape,
            geometry,
        };
        let mut grid = Vec::new();
        let mut guess = q0.clone();
        for (k, (a, b)) in shape.pieces().into_iter().enumerate() {
            let m = ((samples as f64 * (b - a)).ceil() as usize).max(8);
            for j in 0..=m {
                let t = a + (b - a) * j as f64 / m as f64;
                let Some(s) = sampler.at(k, t, &guess) else {
                    return Err(unsolvable(
                        format!(
                            "the Cartesian path cannot be followed at t/T = {t:.4}: the Jacobian is singular \
                             or the point is out of reach (last q = {})",
                            fmt_vec(&guess)
                        ),
                        Some("choose start and goal so that the straight path avoids singularities".into()),
                    ));
                };
                if let Some(part) = s.non_finite_part() {
                    return Err(unsolvable(
                        format!(
                            "{part} along the path is beyond the range of f64 numbers at t/T = {t:.4} \
                             (last finite q = {})",
                            fmt_vec(&guess)
                        ),
                        Some("give the robot, the gravity and the path physical magnitudes".into()),
                    ));
                }
                guess = s.q.clone();
                grid.push(s);
            }
        }
        if matches!(sampler.geometry, Geometry::Cartesian { .. }) {
            let end = &grid.last().expect("grid").q;
            if (end - q1).norm() > 1e-6 * (1.0 + q1.norm()) {
                return Err(unsolvable(
                    format!(
                        "following the straight path from q(0) ends at q = {} (another inverse-kinematics \
                         solution than the goal {})",
                        fmt_vec(end),
                        fmt_vec(q1)
                    ),
                    Some("give the goal configuration reached continuously along the path".into()),
                ));
            }
        }
        Ok(Motion { sampler, grid })
    }
}

/// `dynamics`: M(q(0)), the largest |g_i| along the path and the bound.
fn dynamics_section(
    model: &RobotModel,
    q0: &DVector<f64>,
    g_max: Vec<f64>,
    u: Option<&[f64]>,
    tu: &str,
) -> Section {
    let mut dynsec = Section::new("dynamics", "Dynamics along the path");
    let m0 = dynamics::mass_matrix(model, q0);
    dynsec.push("M_start", "M(q(0))", Value::from(&m0));
    dynsec
        .push(
            "gravity_max",
            "max |g_i(q)| along the path",
            Value::Vector(g_max),
        )
        .unit(tu);
    if let Some(u) = u {
        dynsec
            .push("bound", "τ_max", Value::Vector(u.to_vec()))
            .unit(tu);
    }
    dynsec
}

/// `minimum_time`: T_min of the shape, where and by which joint the bound binds, the
/// textbook value with the bound at t = 0, the peaks and the torque table at T_min.
fn minimum_time_section(
    motion: &mut Motion,
    b: &Binding,
    u: &[f64],
    tu: &str,
) -> anyhow::Result<Section> {
    let t_min = b.t_min();
    let mut mt = Section::new("minimum_time", "Minimum time of the given shape");
    mt.push("T_min", "T_min", Value::Scalar(t_min)).unit("s");
    mt.push(
        "binding_time",
        "binding instant t*",
        Value::Scalar(b.sample.tau * t_min),
    )
    .unit("s");
    mt.push("binding_fraction", "t*/T_min", Value::Scalar(b.sample.tau));
    mt.push(
        "binding_joint",
        "binding joint",
        Value::Int(b.joint as i64 + 1),
    );
    let tau_star = b.sample.torque(b.joint, t_min);
    mt.push(
        "binding_side",
        "sign of τ at t*",
        Value::Text(if tau_star >= 0.0 { "+" } else { "-" }.into()),
    );
    // The textbook assumption: the bound binds at t = 0.
    let s0 = motion.at(0, 0.0).expect("t = 0 is on the path");
    let h0 = h(&s0, u).0;
    let at_start = b.sample.tau <= 1e-9 || h0 <= b.x_max * (1.0 + ACTIVE);
    if h0.is_finite() {
        mt.push(
            "T_start",
            "T with the bound at t = 0: √(|a(0)| / (τ_max ∓ g(q(0))))",
            Value::Scalar(1.0 / h0.sqrt()),
        )
        .unit("s");
    }
    mt.push(
        "binds_at_start",
        "the bound binds at t = 0",
        Value::Bool(at_start),
    );
    let (peaks, _, _) = motion.peaks(t_min, u)?;
    mt.push("peak_torque", "max |τ_i(t)| at T_min", Value::Vector(peaks))
        .unit(tu);
    mt.tables.push(torque_table(
        motion,
        t_min,
        Some(u),
        &[b.sample.tau],
        "torque",
        "torques at T_min",
    ));
    mt.notes.push(binding_note(motion, b, &s0, h0, at_start));
    let spans: Vec<(f64, f64)> = b.active.iter().copied().filter(|(a, e)| e > a).collect();
    if !spans.is_empty() {
        let list: Vec<String> = spans
            .iter()
            .map(|(a, e)| format!("[{:.4}, {:.4}] s", a * t_min, e * t_min))
            .collect();
        mt.notes.push(format!(
            "the bound is active over whole intervals: {} (the reported instant is the first)",
            list.join(", ")
        ));
    }
    Ok(mt)
}

/// Where the bound binds: at t = 0 (the textbook closed form holds) or elsewhere.
fn binding_note(motion: &Motion, b: &Binding, s0: &GridSample, h0: f64, at_start: bool) -> String {
    let n = motion.sampler.model.dof();
    let shape = motion.sampler.shape;
    let t_min = b.t_min();
    let joint_name = if n == 1 {
        String::new()
    } else {
        format!(" of joint {}", b.joint + 1)
    };
    if at_start {
        return format!(
            "the bound{joint_name} binds at t = 0, where q′ = 0 and gravity {}: the textbook closed form \
             T_min = √(|M(q(0)) q″(0)| / (τ_max ∓ g(q(0)))) holds{}",
            if s0.gravity[b.joint].abs() < 1e-12 {
                "vanishes"
            } else {
                "is included"
            },
            if n == 1 && matches!(shape, Shape::Cubic) {
                " (for a cubic from rest, T_min = √(6|Δ| I/u_max))"
            } else {
                ""
            }
        );
    }
    let extra = if h0.is_finite() {
        format!(
            "; assuming the bound binds at t = 0 would give T = {:.4} s < T_min, an unfeasible time",
            1.0 / h0.sqrt()
        )
    } else {
        " (q″(0) = 0: the bound cannot bind at t = 0)".to_string()
    };
    format!(
        "the bound{joint_name} binds at t* = {:.4} s (t*/T = {:.4}, q = {}), not at t = 0{extra}",
        b.sample.tau * t_min,
        b.sample.tau,
        fmt_vec(&b.sample.q)
    )
}

/// `[scaling]`: the given duration T, its feasibility and the uniform scaling factor
/// under a bound (`scaling.torque`, else `[bounds].torque`); with no bound at all, the
/// torques at T (section `torques`).
fn scaling(
    env: &Env,
    sc: &ScalingSection,
    motion: &mut Motion,
    u_default: Option<&[f64]>,
    tu: &str,
) -> anyhow::Result<(Section, Vec<Series>)> {
    let p = env.problem;
    let n = motion.sampler.model.dof();
    let t = env.num(&sc.duration, "scaling.duration")?;
    if t <= 0.0 {
        return Err(p
            .error(
                "scaling.duration",
                sc.duration.span.clone(),
                format!("the motion time must be > 0, got {t}"),
                Some("give the duration T in seconds, e.g. duration = 1".into()),
            )
            .into());
    }
    let u = match &sc.torque {
        Some(v) => positive_per_joint(env, v, "scaling.torque", n)?,
        None => match u_default {
            Some(u) => u.to_vec(),
            None => return torques_at(motion, t, tu),
        },
    };
    scaling_section(motion, t, &u, tu)
}

/// `scaling` under the bound `u`: τ(0) and the peaks at T, feasibility, k = T_min/T, the
/// textbook k, the torque table at T and the plots at T and at k T.
fn scaling_section(
    motion: &mut Motion,
    t: f64,
    u: &[f64],
    tu: &str,
) -> anyhow::Result<(Section, Vec<Series>)> {
    let n = u.len();
    motion.check_gravity(u, "scaling.torque")?;
    let b = motion.binding(u)?;
    let k = b.t_min() / t;
    let mut sec = Section::new("scaling", "Uniform time scaling of a given motion time");
    sec.push("T", "T", Value::Scalar(t)).unit("s");
    sec.push("bound", "τ_max", Value::Vector(u.to_vec()))
        .unit(tu);
    let s0 = motion.at(0, 0.0).expect("t = 0 is on the path");
    let tau0: Vec<f64> = (0..n).map(|i| s0.torque(i, t)).collect();
    sec.push("tau_start", "τ(0) at T", Value::Vector(tau0))
        .unit(tu);
    let (peaks, worst, wj) = motion.peaks(t, u)?;
    let peak_time = worst.tau * t;
    sec.push(
        "peak_torque",
        "max |τ_i(t)| at T",
        Value::Vector(peaks.clone()),
    )
    .unit(tu);
    sec.push(
        "peak_time",
        "instant of the largest |τ_i|/τ_max,i",
        Value::Scalar(peak_time),
    )
    .unit("s");
    let feasible = k <= 1.0 + 1e-12;
    sec.push("feasible", "T is feasible", Value::Bool(feasible));
    sec.push("k", "k = T_min/T", Value::Scalar(k));
    sec.push("T_scaled", "T_s = k T", Value::Scalar(k * t))
        .unit("s");
    let h0 = h(&s0, u).0;
    let k_start = h0.is_finite().then(|| 1.0 / h0.sqrt() / t);
    if let Some(ks) = k_start {
        sec.push(
            "k_start",
            "k from the bound at t = 0 (textbook)",
            Value::Scalar(ks),
        );
    }
    let peak = (peaks[wj], u[wj], wj, peak_time);
    sec.notes
        .push(feasibility_note(t, k, peak, n, b.sample.tau * k * t));
    if let Some(ks) = k_start {
        sec.notes.push(k_start_note(ks, k));
    }
    sec.tables.push(torque_table(
        motion,
        t,
        Some(u),
        &[worst.tau],
        "torque_T",
        "torques at T",
    ));
    let mut series = torque_series(motion, t, Some(u), "tau_T", "at T");
    series.extend(torque_series(
        motion,
        k * t,
        Some(u),
        "tau_scaled",
        "after scaling, T_s = k T",
    ));
    Ok((sec, series))
}

/// Whether T is feasible, from the worst joint's peak (|τ|, τ_max, joint, instant), and
/// otherwise where the bound binds after scaling.
fn feasibility_note(t: f64, k: f64, peak: (f64, f64, usize, f64), n: usize, binds: f64) -> String {
    let (tau, u, wj, peak_time) = peak;
    let joint = if n == 1 {
        String::new()
    } else {
        format!(" (joint {})", wj + 1)
    };
    if k <= 1.0 + 1e-12 {
        format!(
            "T = {t} s is feasible: the largest |τ|/τ_max is {:.4}{joint} at t = {peak_time:.4} s; \
             the motion may be sped up uniformly by k = {k:.4} < 1",
            tau / u
        )
    } else {
        format!(
            "T = {t} s is unfeasible: |τ| reaches {tau:.4} > {u}{joint} at t = {peak_time:.4} s; the minimum \
             uniform scaling is k = {k:.4}, T_s = {:.4} s, where the bound binds at t = {binds:.4} s",
            k * t,
        )
    }
}

/// Whether the textbook factor (bound at t = 0) is the exact one.
fn k_start_note(ks: f64, k: f64) -> String {
    if (ks - k).abs() <= 1e-9 * k {
        "the largest violating torque occurs where gravity does not limit the scaling (t = 0), \
         so k from the bound at t = 0 is exact"
            .into()
    } else {
        format!(
            "k from the bound at t = 0 would be {ks:.4}, which {}: the exact factor is k = {k:.4}",
            if ks < k {
                "leaves the motion unfeasible"
            } else {
                "is more than needed"
            }
        )
    }
}

/// `torques`: with no bound, the torques along the motion at the given duration T.
fn torques_at(motion: &mut Motion, t: f64, tu: &str) -> anyhow::Result<(Section, Vec<Series>)> {
    let n = motion.sampler.model.dof();
    let mut sec = Section::new("torques", "Torques along the motion at the given duration");
    sec.push("T", "T", Value::Scalar(t)).unit("s");
    let s0 = motion.at(0, 0.0).expect("t = 0 is on the path");
    let last = motion.sampler.shape.pieces().len() - 1;
    let s1 = motion.at(last, 1.0).expect("t = T is on the path");
    let tau0: Vec<f64> = (0..n).map(|i| s0.torque(i, t)).collect();
    let tau1: Vec<f64> = (0..n).map(|i| s1.torque(i, t)).collect();
    sec.push("tau_start", "τ(0) at T", Value::Vector(tau0))
        .unit(tu);
    sec.push("tau_end", "τ(T) at T", Value::Vector(tau1))
        .unit(tu);
    let peaks = motion.joint_peaks(t)?;
    let instants: Vec<f64> = peaks.iter().map(|(_, s)| s.tau).collect();
    sec.push(
        "peak_torque",
        "max |τ_i(t)| at T",
        Value::Vector(peaks.iter().map(|(x, _)| *x).collect()),
    )
    .unit(tu);
    sec.push(
        "peak_time",
        "instant of each joint's largest |τ_i|",
        Value::Vector(peaks.iter().map(|(_, s)| s.tau * t).collect()),
    )
    .unit("s");
    sec.notes.push(
        "no [bounds]: the torques at the given duration only (no minimum time, no scaling factor)"
            .into(),
    );
    sec.tables.push(torque_table(
        motion,
        t,
        None,
        &instants,
        "torque_T",
        "torques at T",
    ));
    let mut series = profile_series(motion, t, "", "at T");
    series.extend(torque_series(motion, t, None, "tau_T", "at T"));
    Ok((sec, series))
}

/// Rows at t/T = 0, 0.1, …, 1 and at the `extra` instants: q, q̇, q̈ and the torque
/// parts at T (and |τ|/τ_max under a bound).
fn torque_table(
    motion: &mut Motion,
    t_total: f64,
    u: Option<&[f64]>,
    extra: &[f64],
    id: &str,
    title: &str,
) -> Table {
    let model = motion.sampler.model;
    let n = model.dof();
    let mut taus: Vec<f64> = (0..=10).map(|k| k as f64 / 10.0).collect();
    for e in extra {
        if taus.iter().all(|t| (t - e).abs() > 1e-9) {
            taus.push(*e);
        }
    }
    taus.sort_by(f64::total_cmp);
    let pieces = motion.sampler.shape.pieces();
    let mut columns = vec!["t [s]".to_string()];
    if n > 1 {
        columns.push("joint".into());
    }
    let with = |c: &str, q: Quantity| format!("{c} [{}]", unit_of(model, q));
    columns.extend([
        with("q", Quantity::Position),
        with("q̇", Quantity::Velocity),
        with("q̈", Quantity::Acceleration),
        "M q̈".into(),
        "c(q, q̇)".into(),
        "g(q)".into(),
        with("τ", Quantity::Torque),
    ]);
    if u.is_some() {
        columns.push("|τ|/τ_max".into());
    }
    let mut rows = Vec::new();
    for tau in taus {
        let piece = pieces.iter().rposition(|(a, _)| tau >= *a).unwrap_or(0);
        let Some(s) = motion.at(piece, tau) else {
            continue;
        };
        let t2 = t_total * t_total;
        for i in 0..n {
            let mut row = vec![Cell::Num(tau * t_total)];
            if n > 1 {
                row.push(Cell::Text(format!("{}", i + 1)));
            }
            let tq = s.torque(i, t_total);
            row.extend([
                Cell::Num(s.q[i]),
                Cell::Num(s.qp[i] / t_total),
                Cell::Num(s.qpp[i] / t2),
                Cell::Num(s.inertial[i] / t2),
                Cell::Num(s.velocity[i] / t2),
                Cell::Num(s.gravity[i]),
                Cell::Num(tq),
            ]);
            if let Some(u) = u {
                row.push(Cell::Num(tq.abs() / u[i]));
            }
            rows.push(row);
        }
    }
    Table {
        id: id.into(),
        title: format!("{title} = {} s", crate::report::format::num(t_total, 4)),
        columns,
        rows,
    }
}

/// q, q̇, q̈ over time at duration T (one plot each, a line per joint).
fn profile_series(motion: &Motion, t_total: f64, suffix: &str, when: &str) -> Vec<Series> {
    let x: Vec<f64> = motion.grid.iter().map(|s| s.tau * t_total).collect();
    let t2 = t_total * t_total;
    let grid = &motion.grid;
    let title = |what: &str| {
        format!(
            "{what} {when} = {} s",
            crate::report::format::num(t_total, 4)
        )
    };
    joint_profiles(motion.sampler.model, x, suffix, &title, &|k, i, order| {
        let s = &grid[k];
        match order {
            0 => s.q[i],
            1 => s.qp[i] / t_total,
            _ => s.qpp[i] / t2,
        }
    })
}

/// The plots `q`, `qdot`, `qddot` (+ `suffix`) over `x`, a line per joint, in the joints'
/// units; `f(k, i, order)` is the order-th derivative of q_i at sample k.
fn joint_profiles(
    model: &RobotModel,
    x: Vec<f64>,
    suffix: &str,
    title: &dyn Fn(&str) -> String,
    f: &dyn Fn(usize, usize, usize) -> f64,
) -> Vec<Series> {
    let kinds = [
        ("q", "position", "q", Quantity::Position),
        ("qdot", "velocity", "q̇", Quantity::Velocity),
        ("qddot", "acceleration", "q̈", Quantity::Acceleration),
    ];
    kinds
        .iter()
        .enumerate()
        .map(|(order, (id, what, sym, of))| Series {
            id: format!("{id}{suffix}"),
            title: title(what),
            x_label: "t [s]".into(),
            y_label: format!("{sym} [{}]", unit_of(model, *of)),
            lines: (0..model.dof())
                .map(|i| Line {
                    label: format!("{sym}{}", i + 1),
                    y: (0..x.len()).map(|k| f(k, i, order)).collect(),
                })
                .collect(),
            x: x.clone(),
            bounds: Vec::new(),
        })
        .collect()
}

/// One plot per joint: τ with its inertial, velocity and gravity parts, and ±τ_max.
fn torque_series(
    motion: &Motion,
    t_total: f64,
    u: Option<&[f64]>,
    id: &str,
    when: &str,
) -> Vec<Series> {
    let x: Vec<f64> = motion.grid.iter().map(|s| s.tau * t_total).collect();
    let model = motion.sampler.model;
    let n = model.dof();
    let t2 = t_total * t_total;
    (0..n)
        .map(|i| {
            let line = |label: &str, f: &dyn Fn(&GridSample) -> f64| Line {
                label: label.into(),
                y: motion.grid.iter().map(f).collect(),
            };
            let mut lines = vec![line("τ (total)", &|s| s.torque(i, t_total))];
            lines.push(line("M q̈ (inertial)", &|s| s.inertial[i] / t2));
            if motion.grid.iter().any(|s| s.velocity[i].abs() > 1e-12) {
                lines.push(line("c (velocity)", &|s| s.velocity[i] / t2));
            }
            lines.push(line("g (gravity)", &|s| s.gravity[i]));
            Series {
                id: if n == 1 {
                    id.to_string()
                } else {
                    format!("{id}_{}", i + 1)
                },
                title: format!(
                    "torque{} {when} = {t_total:.4} s",
                    if n == 1 {
                        String::new()
                    } else {
                        format!(" of joint {}", i + 1)
                    }
                ),
                x_label: "t [s]".into(),
                y_label: format!("τ [{}]", Quantity::Torque.unit(model.joints[i].kind)),
                x: x.clone(),
                lines,
                bounds: u.map_or_else(Vec::new, |u| vec![u[i], -u[i]]),
            }
        })
        .collect()
}

/// Along q(s) = q₀ + Δ s: m = M(q) Δ, g(q) and M(q(0)), constant (checked), and whether
/// M is diagonal and constant (the axes then decouple).
struct LineDynamics {
    m: DVector<f64>,
    g: DVector<f64>,
    m_start: DMatrix<f64>,
    diagonal: bool,
}

/// `profile = "minimum_time"`: rest-to-rest minimum time when the dynamics along the
/// joint-space line q(s) = q₀ + Δ s are constant: τ = m s̈ + g.
fn minimum_time(
    env: &Env,
    model: &RobotModel,
    tr: &TrajectorySection,
    bounds: &BoundsSection,
    q0: &DVector<f64>,
    q1: &DVector<f64>,
    u: &[f64],
) -> anyhow::Result<Report> {
    let n = model.dof();
    refuse_shape_keys(env, tr)?;
    let v = match &bounds.velocity {
        Some(v) => Some(positive_per_joint(env, v, "bounds.velocity", n)?),
        None => None,
    };
    let dq = q1 - q0;
    let ld = line_dynamics(model, q0, &dq)?;
    let rates = line_rates(&ld, u)?;
    let s_vmax = v.as_ref().and_then(|v| {
        (0..n)
            .filter(|&i| dq[i] != 0.0)
            .map(|i| v[i] / dq[i].abs())
            .min_by(f64::total_cmp)
    });
    let line = RestToRest::new(1.0, rates.hi, -rates.lo, s_vmax).ok_or_else(|| {
        unsolvable(
            format!(
                "the bounds leave no finite acceleration or deceleration along the line \
                 (s̈ ∈ [{:e}, {:e}] 1/s²)",
                rates.lo, rates.hi
            ),
            Some("give the torque bounds, masses and displacement physical magnitudes".into()),
        )
    })?;
    let tu = &unit_of(model, Quantity::Torque);
    let mut traj = Section::new("trajectory", "Trajectory");
    traj.push("profile", "profile", Value::Text("minimum_time".into()));
    push_ends(&mut traj, model, q0, q1);
    traj.push("delta", "Δq = q(T) − q(0)", Value::from(&dq))
        .unit(&unit_of(model, Quantity::Position));
    let mut dynsec = Section::new("dynamics", "Dynamics along the line q = q(0) + Δq s");
    dynsec.push("M", "M(q)", Value::from(&ld.m_start));
    dynsec
        .push("m_line", "m = M(q) Δq", Value::from(&ld.m))
        .unit(tu);
    dynsec.push("g", "g(q)", Value::from(&ld.g)).unit(tu);
    let mut report = Report::default();
    report.sections.push(traj);
    report.sections.push(dynsec);
    report.sections.push(line_section(&ld, &rates, &line, tu));
    if ld.diagonal {
        report
            .sections
            .push(axes_section(&ld, &dq, u, v.as_deref(), &line)?);
    }
    report.series = line_series(model, &ld, &rates, &line, q0, &dq, u);
    report.notes.push(
        "along q = q(0) + Δq s the dynamics are τ = (M Δq) s̈ + g with constant coefficients (checked at \
         several points), so the rest-to-rest minimum time is bang-bang in s (bang-coast-bang under velocity bounds)."
            .into(),
    );
    Ok(report)
}

/// The keys of a fixed shape that the minimum-time profile refuses (it has no grid,
/// no shape to scale, and moves on a joint-space line).
fn refuse_shape_keys(env: &Env, tr: &TrajectorySection) -> anyhow::Result<()> {
    let p = env.problem;
    if let Some(s) = &tr.space {
        if s.get_ref() != "joint" {
            return Err(unused_key(
                env,
                "trajectory.space",
                s.span(),
                "the minimum-time profile moves on a straight joint-space line",
                "remove `space`, or use a fixed profile (cubic, ...) on a Cartesian path",
            ));
        }
    }
    if let Some(s) = &tr.samples {
        return Err(unused_key(
            env,
            "trajectory.samples",
            s.span(),
            "the minimum-time profile is computed in closed form, without a grid",
            "remove `samples`",
        ));
    }
    if p.doc.scaling.is_some() {
        return Err(p
            .key_error(
                "scaling",
                "the minimum-time profile has no fixed shape to scale",
                Some("remove [scaling], or use a fixed profile (cubic, bang_bang, ...)"),
            )
            .into());
    }
    Ok(())
}

/// m = M(q) Δ, c(q, Δ) and g(q) along the line, which must be constant (checked at six
/// points), and whether M(q) is diagonal and constant there.
fn line_dynamics(
    model: &RobotModel,
    q0: &DVector<f64>,
    dq: &DVector<f64>,
) -> anyhow::Result<LineDynamics> {
    let n = model.dof();
    let zero = DVector::zeros(n);
    let zg = Vector3::zeros();
    let at = |s: f64| {
        let q = q0 + dq * s;
        let m = dynamics::rnea_with_gravity(model, &q, &zero, dq, &zg);
        let c = dynamics::rnea_with_gravity(model, &q, dq, &zero, &zg);
        let g = dynamics::gravity(model, &q);
        let mm = dynamics::mass_matrix(model, &q);
        (m, c, g, mm)
    };
    let (m, _, g, m_start) = at(0.0);
    let scale = m.amax().max(g.amax()).max(1e-300);
    let mut diagonal = true;
    for s in [0.0, 0.13, 0.37, 0.5, 0.71, 1.0] {
        let (ms, cs, gs, mm) = at(s);
        let parts = [&ms, &cs, &gs];
        if parts.iter().any(|v| v.iter().any(|x| !x.is_finite()))
            || !mm.iter().all(|x| x.is_finite())
        {
            return Err(unsolvable(
                format!(
                    "M(q)Δq, c(q, Δq) or g(q) along the line is beyond the range of f64 numbers at s = {s} \
                     (q = {})",
                    fmt_vec(&(q0 + dq * s))
                ),
                Some("give the robot, the gravity and the displacement physical magnitudes".into()),
            ));
        }
        let dev = (&ms - &m).amax().max(cs.amax()).max((&gs - &g).amax());
        if dev > 1e-9 * scale {
            return Err(unsolvable(
                format!(
                    "the dynamics along the joint-space line are not constant (at s = {s}: M(q)Δ, \
                     c(q, Δ) or g(q) differ by {dev:.3e}): bang-bang in s is not the minimum time here"
                ),
                Some(
                    "use a fixed shape (profile = \"cubic\", \"bang_bang\", ...) whose minimum time this solver finds exactly"
                        .into(),
                ),
            ));
        }
        let off = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .filter(|(i, j)| i != j)
            .map(|(i, j)| mm[(i, j)].abs())
            .fold(0.0, f64::max);
        if off > 1e-12 * mm.amax() || (&mm - &m_start).amax() > 1e-9 * mm.amax() {
            diagonal = false;
        }
    }
    Ok(LineDynamics {
        m,
        g,
        m_start,
        diagonal,
    })
}

/// τ_i = m_i s̈ + g_i with |τ_i| ≤ u_i ⇒ s̈ ∈ [lo_i, hi_i]; the intersection over the
/// joints. Gravity alone must be held.
fn line_rates(ld: &LineDynamics, u: &[f64]) -> anyhow::Result<RateBounds> {
    let (m, g) = (&ld.m, &ld.g);
    let mut r = RateBounds::unbounded();
    for i in 0..u.len() {
        if g[i].abs() >= u[i] {
            return Err(unsolvable(
                format!(
                    "the bound on joint {} cannot hold gravity: the joint needs |g{}| = {:.4} to stand \
                     still, but bounds.torque = {}",
                    i + 1,
                    i + 1,
                    g[i].abs(),
                    u[i]
                ),
                Some(format!("raise the bound of joint {} above {:.4}", i + 1, g[i].abs())),
            ));
        }
        if m[i] != 0.0 {
            let (a, b) = ((-u[i] - g[i]) / m[i], (u[i] - g[i]) / m[i]);
            r.meet(a, b, i);
        }
    }
    if r.hi == f64::INFINITY {
        return Err(unsolvable(
            "no joint needs a torque to accelerate along the line (M(q) Δq = 0): any duration, however \
             short, is feasible",
            Some("give the moving links a mass or an inertia".into()),
        ));
    }
    Ok(r)
}

/// `line`: the bang-bang (bang-coast-bang) motion along the straight line.
fn line_section(ld: &LineDynamics, r: &RateBounds, line: &RestToRest, tu: &str) -> Section {
    let (hi, lo) = (r.hi, r.lo);
    let mut ls = Section::new("line", "Minimum time along the straight line");
    ls.push("accel_max", "s̈_max (acceleration)", Value::Scalar(hi))
        .unit("1/s²");
    ls.push("decel_max", "|s̈_min| (deceleration)", Value::Scalar(-lo))
        .unit("1/s²");
    ls.push(
        "accel_joint",
        "joint that limits the acceleration",
        Value::Int(r.hi_by as i64 + 1),
    );
    ls.push(
        "decel_joint",
        "joint that limits the deceleration",
        Value::Int(r.lo_by as i64 + 1),
    );
    ls.push("T", "T*", Value::Scalar(line.total())).unit("s");
    ls.push(
        "t_switch",
        "switching instant t_s",
        Value::Scalar(line.t_accel),
    )
    .unit("s");
    if line.t_coast > 0.0 {
        ls.push(
            "t_coast_end",
            "end of the coast",
            Value::Scalar(line.switches().1),
        )
        .unit("s");
    }
    let tau_acc = &ld.m * hi + &ld.g;
    let tau_dec = &ld.m * lo + &ld.g;
    ls.push("tau_accel", "τ while accelerating", Value::from(&tau_acc))
        .unit(tu);
    if line.t_coast > 0.0 {
        ls.push("tau_coast", "τ while coasting", Value::from(&ld.g))
            .unit(tu);
    }
    ls.push("tau_decel", "τ while decelerating", Value::from(&tau_dec))
        .unit(tu);
    let peak: Vec<f64> = (0..ld.m.len())
        .map(|i| tau_acc[i].abs().max(tau_dec[i].abs()))
        .collect();
    ls.push("peak_torque", "max |τ_i|", Value::Vector(peak))
        .unit(tu);
    let coast = line.t_coast > 0.0;
    ls.notes.push(format!(
        "{}: accelerate at s̈ = {hi:.4} until t_s = {:.4} s{}, then decelerate at {:.4}; \
         gravity makes the switching asymmetric when the two rates differ",
        if coast {
            "bang-coast-bang"
        } else {
            "bang-bang"
        },
        line.t_accel,
        if coast {
            format!(
                ", coast at ṡ = {:.4} until {:.4} s",
                line.v_peak,
                line.switches().1
            )
        } else {
            String::new()
        },
        -lo
    ));
    ls
}

/// `axes`: with M diagonal and constant, each joint alone, m_i q̈_i + g_i = τ_i, in its
/// own minimum time.
fn axes_section(
    ld: &LineDynamics,
    dq: &DVector<f64>,
    u: &[f64],
    v: Option<&[f64]>,
    line: &RestToRest,
) -> anyhow::Result<Section> {
    let n = dq.len();
    let mut sec = Section::new("axes", "Decoupled axes: each joint in its own minimum time");
    let mut table = Table {
        id: "axes".into(),
        title: String::new(),
        columns: [
            "joint",
            "Δq",
            "M_ii",
            "g_i",
            "accel",
            "decel",
            "t_switch [s]",
            "T_i [s]",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let mut times = vec![0.0; n];
    let mut switches = vec![0.0; n];
    let per_axis = axis_motions(ld, dq, u, v)?;
    for (i, r) in &per_axis {
        let i = *i;
        times[i] = r.total();
        switches[i] = r.t_accel;
        table.rows.push(vec![
            Cell::Text(format!("{}", i + 1)),
            Cell::Num(dq[i]),
            Cell::Num(ld.m_start[(i, i)]),
            Cell::Num(ld.g[i]),
            Cell::Num(r.accel),
            Cell::Num(r.decel),
            Cell::Num(r.t_accel),
            Cell::Num(r.total()),
        ]);
    }
    let (slow, t_star) = per_axis
        .iter()
        .map(|(i, r)| (*i, r.total()))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .expect("some joint moves");
    let first = &per_axis[0].1;
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (a.abs() + b.abs()).max(1e-300);
    let straight = per_axis.iter().all(|(_, r)| {
        same(r.total(), first.total())
            && same(r.t_accel, first.t_accel)
            && same(r.t_coast, first.t_coast)
    });
    sec.push("T", "T_i per joint", Value::Vector(times))
        .unit("s");
    sec.push("t_switch", "switching instants", Value::Vector(switches))
        .unit("s");
    sec.push("T_star", "T* = max_i T_i", Value::Scalar(t_star))
        .unit("s");
    sec.push(
        "slowest_joint",
        "joint that sets T*",
        Value::Int(slow as i64 + 1),
    );
    sec.push(
        "straight",
        "the decoupled path is straight",
        Value::Bool(straight),
    );
    sec.tables.push(table);
    sec.notes.push(if straight {
        "every moving joint runs the same normalized profile: the joint-space path is straight".into()
    } else {
        format!(
            "the joints finish at different times or switch at different fractions: the path is not \
             straight; keeping it straight takes T = {:.4} s (section `line`)",
            line.total()
        )
    });
    Ok(sec)
}

/// Each moving joint alone: M_ii q̈_i + g_i = τ_i, accelerating at (u_i ∓ g_i)/M_ii
/// towards the goal and braking at (u_i ± g_i)/M_ii.
fn axis_motions(
    ld: &LineDynamics,
    dq: &DVector<f64>,
    u: &[f64],
    v: Option<&[f64]>,
) -> anyhow::Result<Vec<(usize, RestToRest)>> {
    let mut out = Vec::new();
    for i in (0..dq.len()).filter(|&i| dq[i] != 0.0) {
        let d = dq[i].signum();
        let mi = ld.m_start[(i, i)];
        let (acc, dec) = ((u[i] - d * ld.g[i]) / mi, (u[i] + d * ld.g[i]) / mi);
        let r = RestToRest::new(dq[i].abs(), acc, dec, v.map(|v| v[i])).ok_or_else(|| {
            unsolvable(
                format!(
                    "joint {} has no finite minimum time under its bound (M_ii = {mi:e}, \
                     accelerations {acc:e} and {dec:e})",
                    i + 1
                ),
                None,
            )
        })?;
        out.push((i, r));
    }
    Ok(out)
}

/// Series along the straight-line solution: q, q̇, q̈ and each joint's torque.
fn line_series(
    model: &RobotModel,
    ld: &LineDynamics,
    r: &RateBounds,
    line: &RestToRest,
    q0: &DVector<f64>,
    dq: &DVector<f64>,
    u: &[f64],
) -> Vec<Series> {
    let total = line.total();
    let mut xs: Vec<f64> = (0..=400).map(|k| total * k as f64 / 400.0).collect();
    let (a, b) = line.switches();
    xs.extend([a, b]);
    xs.sort_by(f64::total_cmp);
    let st: Vec<_> = xs.iter().map(|t| line.at(*t)).collect();
    let title = |what: &str| {
        format!(
            "{what}, straight line, T* = {} s",
            crate::report::format::num(total, 4)
        )
    };
    let mut series = joint_profiles(model, xs.clone(), "", &title, &|k, i, order| match order {
        0 => q0[i] + dq[i] * st[k].s,
        1 => dq[i] * st[k].ds,
        _ => dq[i] * st[k].dds,
    });
    series.extend(line_torque_series(model, ld, r, line, &xs, u));
    series
}

/// One plot per joint: τ = m_i s̈ + g_i, piecewise constant, with g_i and ±τ_max.
fn line_torque_series(
    model: &RobotModel,
    ld: &LineDynamics,
    r: &RateBounds,
    line: &RestToRest,
    xs: &[f64],
    u: &[f64],
) -> Vec<Series> {
    let n = model.dof();
    let total = line.total();
    let mut series = Vec::new();
    for (i, ui) in u.iter().enumerate() {
        // The torque is piecewise constant: evaluate each sample in its phase.
        let y: Vec<f64> = xs
            .iter()
            .map(|t| {
                let sdd = match line.phase(*t) {
                    0 => r.hi,
                    1 => 0.0,
                    _ => r.lo,
                };
                ld.m[i] * sdd + ld.g[i]
            })
            .collect();
        series.push(Series {
            id: if n == 1 {
                "tau".into()
            } else {
                format!("tau_{}", i + 1)
            },
            title: format!(
                "torque of joint {}, straight line, T* = {total:.4} s",
                i + 1
            ),
            x_label: "t [s]".into(),
            y_label: format!("τ [{}]", Quantity::Torque.unit(model.joints[i].kind)),
            x: xs.to_vec(),
            lines: vec![
                Line {
                    label: "τ (total)".into(),
                    y,
                },
                Line {
                    label: "g (gravity)".into(),
                    y: vec![ld.g[i]; xs.len()],
                },
            ],
            bounds: vec![*ui, -*ui],
        });
    }
    series
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn x_bound_picks_the_side_of_the_bound() {
        assert_eq!(x_bound(2.0, 1.0, 5.0), 2.0);
        assert_eq!(x_bound(-2.0, 1.0, 5.0), 3.0);
        assert_eq!(x_bound(0.0, 1.0, 5.0), f64::INFINITY);
    }
}
