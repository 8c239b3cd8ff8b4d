//! `solver = "time_scaling"`: torques along a rest-to-rest trajectory, its minimum time
//! under per-joint bounds |τ_i| ≤ τ_max,i, and uniform time scaling.
//!
//! A shape σ(τ), τ = t/T, fixes the motion up to its duration (see [`crate::trajectory`]):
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

use crate::dynamics::{self, Workspace};
use crate::error::unsolvable;
use crate::kinematics;
use crate::model::{ChainKind, JointKind, RobotModel};
use crate::problem::timing::{
    positive_per_joint, BoundsSection, ScalingSection, TrajectorySection,
};
use crate::problem::{robot, Env};
use crate::report::{Cell, Line, Report, Section, Series, Table, Value};
use crate::solvers::redundancy::task_terms;
use crate::trajectory::{RestToRest, Shape};
use nalgebra::{DVector, Vector3};

/// Default number of grid samples over [0, 1] before refinement.
pub const DEFAULT_SAMPLES: usize = 400;
/// Relative slack under which a bound counts as active (ties, constant-torque phases).
const ACTIVE: f64 = 1e-9;
/// Golden-section iterations: brackets of width 1/samples shrink below 1e-13.
const GOLDEN_ITERATIONS: usize = 64;
/// Grid local minima refined at most, best first.
const MAX_CANDIDATES: usize = 6;

/// The motion's geometry: a straight line in joint space or of the end-effector position.
enum Geometry {
    Joint { q0: DVector<f64>, dq: DVector<f64> },
    Cartesian { p0: DVector<f64>, dp: DVector<f64> },
}

/// One instant of the normalized motion (T = 1): q, q′, q″ and the torque parts.
#[derive(Debug, Clone)]
pub struct Sample {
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

impl Sample {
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
    fn at(&mut self, piece: usize, tau: f64, guess: &DVector<f64>) -> Option<Sample> {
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
        Some(Sample {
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
    let mut q = guess.clone();
    let scale = 1.0 + target.norm();
    for _ in 0..50 {
        let e = target - task_position(model, &q);
        if e.norm() <= 1e-14 * scale {
            return Some(q);
        }
        let (j, _, _) = task_terms(model, "position", &q, &DVector::zeros(n))?;
        q += j.lu().solve(&e)?;
    }
    let e = target - task_position(model, &q);
    (e.norm() <= 1e-10 * scale).then_some(q)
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
fn h(s: &Sample, u: &[f64]) -> (f64, usize) {
    (0..u.len())
        .map(|i| (x_bound(s.dynamic(i), s.gravity[i], u[i]), i))
        .fold((f64::INFINITY, 0), |m, c| if c.0 < m.0 { c } else { m })
}

/// Golden-section search for the minimum of `f` on [a, b] (ends included).
fn golden(a: f64, b: f64, f: &mut dyn FnMut(f64) -> f64) -> (f64, f64) {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let (mut lo, mut hi) = (a, b);
    let mut x1 = hi - r * (hi - lo);
    let mut x2 = lo + r * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..GOLDEN_ITERATIONS {
        if hi - lo <= 1e-13 {
            break;
        }
        if f1 <= f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - r * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + r * (hi - lo);
            f2 = f(x2);
        }
    }
    let mut best = if f1 <= f2 { (x1, f1) } else { (x2, f2) };
    for e in [a, b] {
        let fe = f(e);
        if fe < best.1 {
            best = (e, fe);
        }
    }
    best
}

/// Where the bound binds: x_max = 1/T_min², the instant, the joint, the sample there.
#[derive(Debug, Clone)]
pub struct Binding {
    pub x_max: f64,
    pub sample: Sample,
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
    grid: Vec<Sample>,
}

impl Motion<'_> {
    /// The sample at (piece, τ), seeded from the nearest grid sample.
    fn at(&mut self, piece: usize, tau: f64) -> Option<Sample> {
        if let Geometry::Joint { q0, .. } = &self.sampler.geometry {
            let q0 = q0.clone();
            return self.sampler.at(piece, tau, &q0);
        }
        let guess = self
            .grid
            .iter()
            .min_by(|a, b| (a.tau - tau).abs().total_cmp(&(b.tau - tau).abs()))
            .map(|s| s.q.clone())
            .expect("the grid is not empty");
        self.sampler.at(piece, tau, &guess)
    }

    /// Refines the minimum of `f` around grid index k (within its piece).
    fn refine(&mut self, k: usize, f: &dyn Fn(&Sample) -> f64) -> (f64, Sample) {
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
    fn minimize(&mut self, f: &dyn Fn(&Sample) -> f64) -> (f64, Sample) {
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
        let mut out: Option<(f64, Sample)> = None;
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

    /// Fails if gravity alone exceeds a bound somewhere on the path.
    fn check_gravity(&mut self, u: &[f64], key: &str) -> anyhow::Result<Vec<f64>> {
        let mut g_max = Vec::new();
        for (i, ui) in u.iter().enumerate() {
            let (neg, s) = self.minimize(&|s: &Sample| -s.gravity[i].abs());
            let need = -neg;
            g_max.push(need);
            if need >= *ui {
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
        Ok(g_max)
    }

    /// The minimum time under the bounds `u` (gravity already checked).
    fn binding(&mut self, u: &[f64]) -> anyhow::Result<Binding> {
        let (x_max, sample) = self.minimize(&|s: &Sample| h(s, u).0);
        if !x_max.is_finite() {
            return Err(unsolvable(
                "the trajectory needs no dynamic torque (a zero displacement?): every duration is feasible",
                Some("give a goal different from the start".into()),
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

    /// The largest |τ_i| over the motion at duration T, per joint, with the sample of
    /// the largest ratio |τ_i|/u_i.
    fn peaks(&mut self, t_total: f64, u: &[f64]) -> (Vec<f64>, Sample, usize) {
        let n = u.len();
        let mut peaks = Vec::with_capacity(n);
        let mut worst: Option<(f64, Sample, usize)> = None;
        for (i, ui) in u.iter().enumerate() {
            let (neg, s) = self.minimize(&|s: &Sample| -s.torque(i, t_total).abs());
            peaks.push(-neg);
            let ratio = -neg / ui;
            if worst.as_ref().is_none_or(|w| ratio > w.0) {
                worst = Some((ratio, s, i));
            }
        }
        let (_, s, i) = worst.expect("n ≥ 1");
        (peaks, s, i)
    }
}

fn fmt_vec(v: &DVector<f64>) -> String {
    crate::report::format::vector(v.as_slice(), 4)
}

/// Torque unit: N·m (revolute), N (prismatic), or one per joint for mixed chains.
fn unit(model: &RobotModel) -> String {
    let units: Vec<&str> = model
        .joints
        .iter()
        .map(|j| match j.kind {
            JointKind::Revolute => "N·m",
            JointKind::Prismatic => "N",
        })
        .collect();
    if units.iter().all(|u| *u == units[0]) {
        units[0].to_string()
    } else {
        units.join(", ")
    }
}

/// The solver entry point.
pub fn solve(env: &Env) -> anyhow::Result<Report> {
    let p = env.problem;
    p.reject_unused(&["robot", "trajectory", "bounds", "scaling"])?;
    let model = robot::build(env, p.require(&p.doc.robot, "robot")?)?;
    let n = model.dof();
    let tr: &TrajectorySection = p.require(&p.doc.trajectory, "trajectory")?;
    let bounds: &BoundsSection = p.require(&p.doc.bounds, "bounds")?;
    let q0 = DVector::from_vec(env.vec(&tr.start, "trajectory.start", Some(n))?);
    let q1 = DVector::from_vec(env.vec(&tr.goal, "trajectory.goal", Some(n))?);
    let u = positive_per_joint(env, &bounds.torque, "bounds.torque", n)?;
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
    let shape = match profile {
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
        "minimum_time" => return minimum_time(env, &model, tr, bounds, &q0, &q1, &u),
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
    };
    if let Some(v) = &bounds.velocity {
        return Err(p
            .error(
                "bounds.velocity",
                v.span(),
                "velocity bounds apply to profile = \"minimum_time\" only",
                Some("remove `velocity`: a fixed shape's velocity scales with 1/T".into()),
            )
            .into());
    }
    let samples = match &tr.samples {
        None => DEFAULT_SAMPLES,
        Some(s) if *s.get_ref() >= 20 && *s.get_ref() <= 1_000_000 => *s.get_ref() as usize,
        Some(s) => {
            return Err(p
                .error(
                    "trajectory.samples",
                    s.span(),
                    format!("{} samples: give between 20 and 1000000", s.get_ref()),
                    None,
                )
                .into())
        }
    };
    let space = tr.space.as_ref().map_or("joint", |s| s.get_ref().as_str());
    let mut traj = Section::new("trajectory", "Trajectory");
    traj.push("profile", "profile", Value::Text(shape.name().into()));
    traj.push("q_start", "q(0)", Value::from(&q0));
    traj.push("q_goal", "q(T)", Value::from(&q1));
    let geometry = match space {
        "joint" => {
            let dq = &q1 - &q0;
            traj.push("delta", "Δq = q(T) − q(0)", Value::from(&dq));
            Geometry::Joint { q0: q0.clone(), dq }
        }
        "cartesian" => {
            let dim = match model.chain {
                ChainKind::Planar => 2,
                ChainKind::Spatial => 3,
            };
            if n != dim {
                let span = tr.space.as_ref().map_or(0..0, |s| s.span());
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
            let p0 = task_position(&model, &q0);
            let p1 = task_position(&model, &q1);
            let dp = &p1 - &p0;
            traj.push("p_start", "p(0)", Value::from(&p0)).unit("m");
            traj.push("p_goal", "p(T)", Value::from(&p1)).unit("m");
            traj.push("length", "L = ‖p(T) − p(0)‖", Value::Scalar(dp.norm()))
                .unit("m");
            Geometry::Cartesian { p0, dp }
        }
        other => {
            let span = tr.space.as_ref().map_or(0..0, |s| s.span());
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
    let mut sampler = Sampler {
        model: &model,
        ws: Workspace::new(&model),
        shape,
        geometry,
    };
    // The grid: samples per piece in proportion to its length, both ends included.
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
            guess = s.q.clone();
            grid.push(s);
        }
    }
    if matches!(sampler.geometry, Geometry::Cartesian { .. }) {
        let end = &grid.last().expect("grid").q;
        if (end - &q1).norm() > 1e-6 * (1.0 + q1.norm()) {
            return Err(unsolvable(
                format!(
                    "following the straight path from q(0) ends at q = {} (another inverse-kinematics \
                     solution than the goal {})",
                    fmt_vec(end),
                    fmt_vec(&q1)
                ),
                Some("give the goal configuration reached continuously along the path".into()),
            ));
        }
    }
    let mut motion = Motion { sampler, grid };
    let g_max = motion.check_gravity(&u, "bounds.torque")?;
    let b = motion.binding(&u)?;
    let t_min = b.t_min();
    let tu = &unit(&model);

    let mut dynsec = Section::new("dynamics", "Dynamics along the path");
    let m0 = dynamics::mass_matrix(&model, &q0);
    dynsec.push("M_start", "M(q(0))", Value::from(&m0));
    dynsec
        .push(
            "gravity_max",
            "max |g_i(q)| along the path",
            Value::Vector(g_max),
        )
        .unit(tu);
    dynsec
        .push("bound", "τ_max", Value::Vector(u.clone()))
        .unit(tu);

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
    let h0 = h(&s0, &u).0;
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
    let (peaks, _, _) = motion.peaks(t_min, &u);
    mt.push("peak_torque", "max |τ_i(t)| at T_min", Value::Vector(peaks))
        .unit(tu);
    mt.tables.push(torque_table(
        &mut motion,
        t_min,
        &u,
        b.sample.tau,
        "torque",
        "torques at T_min",
    ));
    let joint_name = |i: usize| {
        if n == 1 {
            String::new()
        } else {
            format!(" of joint {}", i + 1)
        }
    };
    if at_start {
        mt.notes.push(format!(
            "the bound{} binds at t = 0, where q′ = 0 and gravity {}: the textbook closed form \
             T_min = √(|M(q(0)) q″(0)| / (τ_max ∓ g(q(0)))) holds{}",
            joint_name(b.joint),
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
        ));
    } else {
        let extra = if h0.is_finite() {
            format!(
                "; assuming the bound binds at t = 0 would give T = {:.4} s < T_min, an unfeasible time",
                1.0 / h0.sqrt()
            )
        } else {
            " (q″(0) = 0: the bound cannot bind at t = 0)".to_string()
        };
        mt.notes.push(format!(
            "the bound{} binds at t* = {:.4} s (t*/T = {:.4}, q = {}), not at t = 0{extra}",
            joint_name(b.joint),
            b.sample.tau * t_min,
            b.sample.tau,
            fmt_vec(&b.sample.q)
        ));
    }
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

    let mut report = Report::default();
    report.sections.push(traj);
    report.sections.push(dynsec);
    report.sections.push(mt);
    let mut series = profile_series(&motion, t_min, "", "at T_min");
    series.extend(torque_series(&motion, t_min, &u, "tau", "at T_min"));

    if let Some(sc) = &p.doc.scaling {
        let (sec, more) = scaling(env, sc, &mut motion, &u, tu)?;
        report.sections.push(sec);
        series.extend(more);
    }
    report.series = series;
    report.notes.push(format!(
        "τ(t) = (M(q) q″ + c(q, q′))/T² + g(q) along the {} {} path; T_min = 1/√x_max with x_max = min over t, i of \
         (±τ_max,i − g_i)/(M q″ + c)_i, found on {} grid samples and refined by golden-section search.",
        shape.name(),
        space,
        motion.grid.len()
    ));
    Ok(report)
}

/// `[scaling]`: the given duration T, its feasibility, and the uniform scaling factor.
fn scaling(
    env: &Env,
    sc: &ScalingSection,
    motion: &mut Motion,
    u_default: &[f64],
    tu: &str,
) -> anyhow::Result<(Section, Vec<Series>)> {
    let p = env.problem;
    let n = u_default.len();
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
        None => u_default.to_vec(),
    };
    motion.check_gravity(&u, "scaling.torque")?;
    let b = motion.binding(&u)?;
    let k = b.t_min() / t;
    let mut sec = Section::new("scaling", "Uniform time scaling of a given motion time");
    sec.push("T", "T", Value::Scalar(t)).unit("s");
    sec.push("bound", "τ_max", Value::Vector(u.clone()))
        .unit(tu);
    let s0 = motion.at(0, 0.0).expect("t = 0 is on the path");
    let tau0: Vec<f64> = (0..n).map(|i| s0.torque(i, t)).collect();
    sec.push("tau_start", "τ(0) at T", Value::Vector(tau0))
        .unit(tu);
    let (peaks, worst, wj) = motion.peaks(t, &u);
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
    let h0 = h(&s0, &u).0;
    let k_start = h0.is_finite().then(|| 1.0 / h0.sqrt() / t);
    if let Some(ks) = k_start {
        sec.push(
            "k_start",
            "k from the bound at t = 0 (textbook)",
            Value::Scalar(ks),
        );
    }
    let joint = if n == 1 {
        String::new()
    } else {
        format!(" (joint {})", wj + 1)
    };
    sec.notes.push(if feasible {
        format!(
            "T = {t} s is feasible: the largest |τ|/τ_max is {:.4}{joint} at t = {peak_time:.4} s; \
             the motion may be sped up uniformly by k = {k:.4} < 1",
            peaks[wj] / u[wj]
        )
    } else {
        format!(
            "T = {t} s is unfeasible: |τ| reaches {:.4} > {}{joint} at t = {peak_time:.4} s; the minimum \
             uniform scaling is k = {k:.4}, T_s = {:.4} s, where the bound binds at t = {:.4} s",
            peaks[wj],
            u[wj],
            k * t,
            b.sample.tau * k * t
        )
    });
    if let Some(ks) = k_start {
        if (ks - k).abs() <= 1e-9 * k {
            sec.notes.push(
                "the largest violating torque occurs where gravity does not limit the scaling (t = 0), \
                 so k from the bound at t = 0 is exact"
                    .into(),
            );
        } else {
            sec.notes.push(format!(
                "k from the bound at t = 0 would be {ks:.4}, which {}: the exact factor is k = {k:.4}",
                if ks < k { "leaves the motion unfeasible" } else { "is more than needed" }
            ));
        }
    }
    sec.tables.push(torque_table(
        motion,
        t,
        &u,
        worst.tau,
        "torque_T",
        "torques at T",
    ));
    let mut series = torque_series(motion, t, &u, "tau_T", "at T");
    series.extend(torque_series(
        motion,
        k * t,
        &u,
        "tau_scaled",
        "after scaling, T_s = k T",
    ));
    Ok((sec, series))
}

/// Rows at t/T = 0, 0.1, …, 1 and at `extra`: q, q̇, q̈ and the torque parts at T.
fn torque_table(
    motion: &mut Motion,
    t_total: f64,
    u: &[f64],
    extra: f64,
    id: &str,
    title: &str,
) -> Table {
    let n = u.len();
    let mut taus: Vec<f64> = (0..=10).map(|k| k as f64 / 10.0).collect();
    if taus.iter().all(|t| (t - extra).abs() > 1e-9) {
        taus.push(extra);
        taus.sort_by(f64::total_cmp);
    }
    let pieces = motion.sampler.shape.pieces();
    let mut columns = vec!["t [s]".to_string()];
    if n > 1 {
        columns.push("joint".into());
    }
    for c in ["q", "q̇", "q̈", "M q̈", "c(q, q̇)", "g(q)", "τ", "|τ|/τ_max"] {
        columns.push(c.into());
    }
    let mut rows = Vec::new();
    for tau in taus {
        let piece = pieces.iter().rposition(|(a, _)| tau >= *a).unwrap_or(0);
        let Some(s) = motion.at(piece, tau) else {
            continue;
        };
        let t2 = t_total * t_total;
        for (i, ui) in u.iter().enumerate() {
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
                Cell::Num(tq.abs() / ui),
            ]);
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
    let n = motion.sampler.model.dof();
    let make =
        |id: &str, title: &str, y_label: &str, f: &dyn Fn(&Sample, usize) -> f64, sym: &str| {
            Series {
                id: format!("{id}{suffix}"),
                title: format!(
                    "{title} {when} = {} s",
                    crate::report::format::num(t_total, 4)
                ),
                x_label: "t [s]".into(),
                y_label: y_label.into(),
                x: x.clone(),
                lines: (0..n)
                    .map(|i| Line {
                        label: format!("{sym}{}", i + 1),
                        y: motion.grid.iter().map(|s| f(s, i)).collect(),
                    })
                    .collect(),
                bounds: Vec::new(),
            }
        };
    let t2 = t_total * t_total;
    vec![
        make("q", "position", "q", &|s, i| s.q[i], "q"),
        make("qdot", "velocity", "q̇", &|s, i| s.qp[i] / t_total, "q̇"),
        make("qddot", "acceleration", "q̈", &|s, i| s.qpp[i] / t2, "q̈"),
    ]
}

/// One plot per joint: τ with its inertial, velocity and gravity parts, and ±τ_max.
fn torque_series(motion: &Motion, t_total: f64, u: &[f64], id: &str, when: &str) -> Vec<Series> {
    let x: Vec<f64> = motion.grid.iter().map(|s| s.tau * t_total).collect();
    let n = u.len();
    let t2 = t_total * t_total;
    (0..n)
        .map(|i| {
            let line = |label: &str, f: &dyn Fn(&Sample) -> f64| Line {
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
                y_label: "τ".into(),
                x: x.clone(),
                lines,
                bounds: vec![u[i], -u[i]],
            }
        })
        .collect()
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
    let p = env.problem;
    let n = model.dof();
    if let Some(s) = &tr.space {
        if s.get_ref() != "joint" {
            return Err(p
                .error(
                    "trajectory.space",
                    s.span(),
                    "the minimum-time profile moves on a straight joint-space line",
                    Some(
                        "remove `space`, or use a fixed profile (cubic, ...) on a Cartesian path"
                            .into(),
                    ),
                )
                .into());
        }
    }
    if let Some(s) = &tr.samples {
        return Err(p
            .error(
                "trajectory.samples",
                s.span(),
                "the minimum-time profile is computed in closed form, without a grid",
                Some("remove `samples`".into()),
            )
            .into());
    }
    if p.doc.scaling.is_some() {
        return Err(crate::solvers::key_error(
            p,
            "scaling",
            "the minimum-time profile has no fixed shape to scale",
            Some("remove [scaling], or use a fixed profile (cubic, bang_bang, ...)"),
        )
        .into());
    }
    let v = match &bounds.velocity {
        Some(v) => Some(positive_per_joint(env, v, "bounds.velocity", n)?),
        None => None,
    };
    let dq = q1 - q0;
    if dq.norm() == 0.0 {
        return Err(p
            .error(
                "trajectory.goal",
                tr.goal.span(),
                "the goal equals the start: there is no motion to time",
                None,
            )
            .into());
    }
    // m = M(q) Δ, c(q, Δ) and g(q) along the line must be constant.
    let zero = DVector::zeros(n);
    let zg = Vector3::zeros();
    let at = |s: f64| {
        let q = q0 + &dq * s;
        let m = dynamics::rnea_with_gravity(model, &q, &zero, &dq, &zg);
        let c = dynamics::rnea_with_gravity(model, &q, &dq, &zero, &zg);
        let g = dynamics::gravity(model, &q);
        let mm = dynamics::mass_matrix(model, &q);
        (m, c, g, mm)
    };
    let (m, _, g, m_start) = at(0.0);
    let scale = m.amax().max(g.amax()).max(1e-300);
    let mut diagonal = true;
    for s in [0.0, 0.13, 0.37, 0.5, 0.71, 1.0] {
        let (ms, cs, gs, mm) = at(s);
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
    let tu = &unit(model);
    // Line: τ_i = m_i s̈ + g_i, |τ_i| ≤ u_i ⇒ s̈ ∈ [lo_i, hi_i].
    let (mut hi, mut lo) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut hi_j, mut lo_j) = (0, 0);
    for i in 0..n {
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
            let (l, h) = if m[i] > 0.0 { (a, b) } else { (b, a) };
            if h < hi {
                hi = h;
                hi_j = i;
            }
            if l > lo {
                lo = l;
                lo_j = i;
            }
        }
    }
    let s_vmax = v.as_ref().and_then(|v| {
        (0..n)
            .filter(|&i| dq[i] != 0.0)
            .map(|i| v[i] / dq[i].abs())
            .min_by(f64::total_cmp)
    });
    let line = RestToRest::new(1.0, hi, -lo, s_vmax).ok_or_else(|| {
        unsolvable(
            "the bounds leave no acceleration or deceleration along the line",
            Some("raise the torque bounds".into()),
        )
    })?;
    let mut traj = Section::new("trajectory", "Trajectory");
    traj.push("profile", "profile", Value::Text("minimum_time".into()));
    traj.push("q_start", "q(0)", Value::from(q0));
    traj.push("q_goal", "q(T)", Value::from(q1));
    traj.push("delta", "Δq = q(T) − q(0)", Value::from(&dq));
    let mut dynsec = Section::new("dynamics", "Dynamics along the line q = q(0) + Δq s");
    dynsec.push("M", "M(q)", Value::from(&m_start));
    dynsec
        .push("m_line", "m = M(q) Δq", Value::from(&m))
        .unit(tu);
    dynsec.push("g", "g(q)", Value::from(&g)).unit(tu);
    let mut ls = Section::new("line", "Minimum time along the straight line");
    ls.push("accel_max", "s̈_max (acceleration)", Value::Scalar(hi))
        .unit("1/s²");
    ls.push("decel_max", "|s̈_min| (deceleration)", Value::Scalar(-lo))
        .unit("1/s²");
    ls.push(
        "accel_joint",
        "joint that limits the acceleration",
        Value::Int(hi_j as i64 + 1),
    );
    ls.push(
        "decel_joint",
        "joint that limits the deceleration",
        Value::Int(lo_j as i64 + 1),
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
    let tau_acc = &m * hi + &g;
    let tau_dec = &m * lo + &g;
    ls.push("tau_accel", "τ while accelerating", Value::from(&tau_acc))
        .unit(tu);
    if line.t_coast > 0.0 {
        ls.push("tau_coast", "τ while coasting", Value::from(&g))
            .unit(tu);
    }
    ls.push("tau_decel", "τ while decelerating", Value::from(&tau_dec))
        .unit(tu);
    let peak: Vec<f64> = (0..n)
        .map(|i| tau_acc[i].abs().max(tau_dec[i].abs()))
        .collect();
    ls.push("peak_torque", "max |τ_i|", Value::Vector(peak))
        .unit(tu);
    ls.notes.push(format!(
        "{}: accelerate at s̈ = {hi:.4} until t_s = {:.4} s{}, then decelerate at {:.4}; \
         gravity makes the switching asymmetric when the two rates differ",
        if line.t_coast > 0.0 {
            "bang-coast-bang"
        } else {
            "bang-bang"
        },
        line.t_accel,
        if line.t_coast > 0.0 {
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
    let mut report = Report::default();
    report.sections.push(traj);
    report.sections.push(dynsec);
    report.sections.push(ls);

    // Decoupled axes: each joint alone, m_i q̈_i + g_i = τ_i.
    let mut per_axis: Vec<(usize, RestToRest)> = Vec::new();
    if diagonal {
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
        for i in 0..n {
            if dq[i] == 0.0 {
                continue;
            }
            let d = dq[i].signum();
            let mi = m_start[(i, i)];
            let (acc, dec) = ((u[i] - d * g[i]) / mi, (u[i] + d * g[i]) / mi);
            let vi = v.as_ref().map(|v| v[i]);
            let r = RestToRest::new(dq[i].abs(), acc, dec, vi).ok_or_else(|| {
                unsolvable(
                    format!("joint {} cannot accelerate under its bound", i + 1),
                    None,
                )
            })?;
            times[i] = r.total();
            switches[i] = r.t_accel;
            table.rows.push(vec![
                Cell::Text(format!("{}", i + 1)),
                Cell::Num(dq[i]),
                Cell::Num(mi),
                Cell::Num(g[i]),
                Cell::Num(acc),
                Cell::Num(dec),
                Cell::Num(r.t_accel),
                Cell::Num(r.total()),
            ]);
            per_axis.push((i, r));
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
        report.sections.push(sec);
    }

    // Series along the straight line solution.
    let total = line.total();
    let mut xs: Vec<f64> = (0..=400).map(|k| total * k as f64 / 400.0).collect();
    let (a, b) = line.switches();
    xs.extend([a, b]);
    xs.sort_by(f64::total_cmp);
    let st: Vec<_> = xs.iter().map(|t| line.at(*t)).collect();
    let mk = |id: &str, title: &str, f: &dyn Fn(usize, usize) -> f64, sym: &str| Series {
        id: id.into(),
        title: format!(
            "{title}, straight line, T* = {} s",
            crate::report::format::num(total, 4)
        ),
        x_label: "t [s]".into(),
        y_label: sym.into(),
        x: xs.clone(),
        lines: (0..n)
            .map(|i| Line {
                label: format!("{sym}{}", i + 1),
                y: (0..xs.len()).map(|k| f(k, i)).collect(),
            })
            .collect(),
        bounds: Vec::new(),
    };
    let mut series = vec![
        mk("q", "position", &|k, i| q0[i] + dq[i] * st[k].s, "q"),
        mk("qdot", "velocity", &|k, i| dq[i] * st[k].ds, "q̇"),
        mk("qddot", "acceleration", &|k, i| dq[i] * st[k].dds, "q̈"),
    ];
    for i in 0..n {
        // The torque is piecewise constant: evaluate each sample in its phase.
        let y: Vec<f64> = xs
            .iter()
            .map(|t| {
                let sdd = match line.phase(*t) {
                    0 => hi,
                    1 => 0.0,
                    _ => lo,
                };
                m[i] * sdd + g[i]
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
            y_label: "τ".into(),
            x: xs.clone(),
            lines: vec![
                Line {
                    label: "τ (total)".into(),
                    y,
                },
                Line {
                    label: "g (gravity)".into(),
                    y: vec![g[i]; xs.len()],
                },
            ],
            bounds: vec![u[i], -u[i]],
        });
    }
    report.series = series;
    report.notes.push(
        "along q = q(0) + Δq s the dynamics are τ = (M Δq) s̈ + g with constant coefficients (checked at \
         several points), so the rest-to-rest minimum time is bang-bang in s (bang-coast-bang under velocity bounds)."
            .into(),
    );
    Ok(report)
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

    #[test]
    fn golden_finds_an_interior_minimum_and_an_end() {
        let (x, v) = golden(0.0, 1.0, &mut |x| (x - 0.3) * (x - 0.3));
        assert!((x - 0.3).abs() < 1e-7 && v < 1e-14);
        let (x, _) = golden(0.0, 1.0, &mut |x| x);
        assert_eq!(x, 0.0);
    }
}
