//! The motion of a fixed shape timed by T: the grid of normalized samples (q, q′, q″ and
//! the torque parts), its refinement by golden-section search, where the bound binds
//! (x_max = 1/T_min²), the torque peaks at a duration and the gravity check; and the
//! grids kept for a file's later runs of the same motion input ([`forget_motions`]).

use super::super::error::TimingError;
use super::task::TaskKinematics;
use crate::algorithms::dynamics::{self, Workspace};
use crate::algorithms::kinematics;
use crate::algorithms::trajectory::Shape;
use crate::model::{ChainKind, RobotModel};
use crate::numerics::fxhash::Fx;
use crate::numerics::interval;
use crate::numerics::optimize::golden;
use nalgebra::{DVector, Vector3};
use std::collections::HashMap;

/// Relative slack under which a bound counts as active (ties, constant-torque phases).
pub const ACTIVE: f64 = 1e-9;
/// Grid local minima refined at most, best first.
const MAX_CANDIDATES: usize = 6;

/// The motion's geometry: a straight line in joint space or of the end-effector position
/// (p(T) = p1 is the goal's position; dp = p1 − p0).
#[derive(Debug)]
pub enum Geometry {
    Joint {
        q0: DVector<f64>,
        dq: DVector<f64>,
    },
    Cartesian {
        p0: DVector<f64>,
        p1: DVector<f64>,
        dp: DVector<f64>,
    },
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
        // The common case first, over plain slices: every part finite.
        let finite = |v: &DVector<f64>| v.as_slice().iter().all(|x| x.is_finite());
        let parts = [&self.q, &self.qp, &self.qpp];
        let more = [&self.inertial, &self.velocity, &self.gravity];
        if parts.into_iter().chain(more).all(finite) {
            return None;
        }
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

/// Which parts of a sample an objective reads: all of them, or g(q) only (M q″ and
/// c(q, q′) are then left at zero and not computed).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Need {
    All,
    Gravity,
}

/// Evaluates the motion at any normalized instant.
pub struct Sampler<'m> {
    pub model: &'m RobotModel,
    /// p, J and J̇q̇ of a Cartesian path, one forward-kinematics pass per configuration.
    task: TaskKinematics<'m>,
    ws: Workspace,
    pub shape: Shape,
    pub geometry: Geometry,
    /// n zeros: the q̇ or q̈ of the RNEA passes that leave it out.
    zeros: Vec<f64>,
    /// The shortcuts of the passes M(q) q″ and g(q) ([`dynamics::inertial_at`],
    /// [`dynamics::gravity_at`]).
    inertial: Shortcut,
    gravity: Shortcut,
}

/// A pass's shortcut, tried until it has missed [`Shortcut::MISSES`] times (a part that
/// is identically zero, a joint off gravity, a coasting phase): it gives the general
/// pass's numbers or none, so whether it is tried changes no number, only the time.
#[derive(Debug, Clone, Copy, Default)]
struct Shortcut {
    misses: u32,
}

impl Shortcut {
    const MISSES: u32 = 8;

    /// Whether `fast` ran and gave the numbers (it runs while it has missed fewer than
    /// [`Shortcut::MISSES`] times); where not, the caller runs the general pass.
    fn served(&mut self, fast: impl FnOnce() -> bool) -> bool {
        if self.misses >= Self::MISSES {
            return false;
        }
        let hit = fast();
        self.misses += u32::from(!hit);
        hit
    }
}

impl GridSample {
    /// A sample of n joints with every part zero.
    fn zeros(n: usize) -> GridSample {
        let z = || DVector::zeros(n);
        GridSample {
            piece: 0,
            tau: 0.0,
            q: z(),
            qp: z(),
            qpp: z(),
            inertial: z(),
            velocity: z(),
            gravity: z(),
        }
    }
}

impl Sampler<'_> {
    /// The sample at τ in `piece`; `guess` seeds the inverse kinematics of a Cartesian path.
    fn at(&mut self, piece: usize, tau: f64, guess: Option<&DVector<f64>>) -> Option<GridSample> {
        let mut s = GridSample::zeros(self.model.dof());
        self.fill(piece, tau, guess, Need::All, &mut s)?;
        Some(s)
    }

    /// Writes the sample at τ in `piece` into `s` (its parts `need` asks for); `None`
    /// where the path cannot be followed.
    fn fill(
        &mut self,
        piece: usize,
        tau: f64,
        guess: Option<&DVector<f64>>,
        need: Need,
        s: &mut GridSample,
    ) -> Option<()> {
        let tm = self.shape.eval_piece(piece, tau);
        (s.piece, s.tau) = (piece, tau);
        match &self.geometry {
            Geometry::Joint { q0, dq } => {
                for i in 0..dq.len() {
                    s.q[i] = q0[i] + dq[i] * tm.s;
                    s.qp[i] = dq[i] * tm.ds;
                    s.qpp[i] = dq[i] * tm.dds;
                }
            }
            Geometry::Cartesian { p0, dp, .. } => {
                let target = p0 + dp * tm.s;
                let task = &self.task;
                let q = task.inverse_position(&target, guess?)?;
                let lu = task.jacobian(&q).lu();
                let qp = lu.solve(&(dp * tm.ds))?;
                let jdqd = task.drift(&q, &qp);
                s.qpp = lu.solve(&(dp * tm.dds - jdqd))?;
                (s.q, s.qp) = (q, qp);
            }
        }
        self.parts(need, s);
        Some(())
    }

    /// M(q) q″, c(q, q′) (when `need` is all) and g(q) of a sample whose q, q′, q″ are set:
    /// three Newton–Euler passes over one set of transforms, the first and the last by
    /// their shortcuts where those give the general pass's numbers.
    fn parts(&mut self, need: Need, s: &mut GridSample) {
        let (model, z, zero_g) = (self.model, &self.zeros, Vector3::zeros());
        let (qp, qpp) = (s.qp.as_slice(), s.qpp.as_slice());
        let ws = &mut self.ws;
        ws.set_transforms(model, s.q.as_slice());
        if need == Need::All {
            let tau = s.inertial.as_mut_slice();
            if !self
                .inertial
                .served(|| dynamics::inertial_at(model, ws, qpp, tau))
            {
                dynamics::rnea_at(model, ws, z, qpp, &zero_g, tau);
            }
            dynamics::rnea_at(model, ws, qp, z, &zero_g, s.velocity.as_mut_slice());
        } else {
            s.inertial.fill(0.0);
            s.velocity.fill(0.0);
        }
        let (g, tau) = (&model.gravity, s.gravity.as_mut_slice());
        if !self
            .gravity
            .served(|| dynamics::gravity_at(model, ws, g, tau))
        {
            dynamics::rnea_at(model, ws, z, z, g, tau);
        }
    }
}

/// The seed of the inverse kinematics at τ: the q of the nearest grid sample (a
/// Cartesian path only; `None` on a joint-space line, which needs none, or without a
/// grid).
fn nearest_q<'g>(
    geometry: &Geometry,
    grid: &'g [GridSample],
    tau: f64,
) -> Option<&'g DVector<f64>> {
    match geometry {
        Geometry::Joint { .. } => None,
        Geometry::Cartesian { .. } => grid
            .iter()
            .min_by(|a, b| (a.tau - tau).abs().total_cmp(&(b.tau - tau).abs()))
            .map(|s| &s.q),
    }
}

/// The task position (x, y) of a planar chain or (x, y, z) of a spatial one.
pub fn task_position(model: &RobotModel, q: &DVector<f64>) -> DVector<f64> {
    let p = kinematics::end_effector(model, q).p;
    match model.chain {
        ChainKind::Planar => DVector::from_vec(vec![p.x, p.y]),
        ChainKind::Spatial => DVector::from_vec(vec![p.x, p.y, p.z]),
    }
}

/// The largest x = 1/T² that keeps |a x + g| ≤ u (u > |g|); ∞ when a = 0.
fn x_bound(a: f64, g: f64, u: f64) -> f64 {
    if a == 0.0 || a.is_nan() {
        f64::INFINITY
    } else {
        interval::affine(a, g, -u, u).1
    }
}

/// min over joints of the x bound at a sample, with the joint that attains it.
pub fn h(s: &GridSample, u: &[f64]) -> (f64, usize) {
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
pub struct Motion<'m> {
    pub sampler: Sampler<'m>,
    pub grid: Vec<GridSample>,
    /// The sample a refinement evaluates its objective on, reused from one step to the
    /// next.
    scratch: GridSample,
    /// The off-grid samples of a joint-space line already computed.
    memo: Memo,
    /// The key of the motion's input ([`Motion::new`]): where the grid goes when the
    /// motion is dropped ([`keep`]).
    key: Option<String>,
}

/// About how many bytes a grid holds: each sample's six vectors of n numbers (a heap
/// block of at least 16 bytes each) beside the sample itself.
fn grid_bytes(grid: &[GridSample]) -> usize {
    let n = grid.first().map_or(0, |s| s.q.len());
    (std::mem::size_of::<GridSample>() + 6 * (8 * n).max(16)) * grid.len()
}

/// Most bytes of kept grids per thread (1 MiB: a 2R arm's grid of 401 samples is about
/// 100 kB; a batch runs one thread per job, so the bound is per job): past it the
/// oldest grids are forgotten, and a grid larger than it is not kept.
const MAX_KEPT_BYTES: usize = 1 << 20;

thread_local! {
    /// The grids of the motions this thread built for the file it is solving, by their
    /// input's key, oldest first.
    static KEPT: std::cell::RefCell<Vec<(String, Vec<GridSample>)>> = const {
        std::cell::RefCell::new(Vec::new())
    };
}

/// The key of a motion's input: all of it, exactly (f64 in their shortest round-trip
/// form, so equal keys mean equal bits). [`Motion::new`] is a function of these alone
/// (no clock, no randomness, no state; the shortcuts' tallies change times, not
/// numbers), so two motions of one key have the same grid, bit for bit.
fn key(
    model: &RobotModel,
    shape: &Shape,
    geometry: &Geometry,
    samples: usize,
    q0: &DVector<f64>,
    q1: &DVector<f64>,
) -> String {
    format!("{model:?}|{shape:?}|{geometry:?}|{samples}|{q0:?}|{q1:?}")
}

/// Keeps the grid of a dropped motion of input `key` for a later motion of the same
/// input in this file (the parametric driver's runs at probe points that leave the
/// robot and the path as they were and change a bound only, the closed-form search's
/// runs at the driver's points), within [`MAX_KEPT_BYTES`]. The off-grid samples of
/// the refinements are not kept: they depend on the bound, and holding them would
/// take several times the memory for about 1 % of a batch.
fn keep(key: String, grid: Vec<GridSample>) {
    let size = grid_bytes(&grid);
    if size > MAX_KEPT_BYTES {
        return;
    }
    KEPT.with(|k| {
        let mut kept = k.borrow_mut();
        let mut total: usize = kept.iter().map(|(_, g)| grid_bytes(g)).sum::<usize>() + size;
        while total > MAX_KEPT_BYTES {
            let (_, oldest) = kept.remove(0);
            total -= grid_bytes(&oldest);
        }
        kept.push((key, grid));
    });
}

/// The kept grid of input `key`, taken out (a motion gives it back when dropped).
fn take_kept(key: &str) -> Option<Vec<GridSample>> {
    KEPT.with(|k| {
        let mut kept = k.borrow_mut();
        let at = kept.iter().position(|(k, _)| k == key)?;
        Some(kept.remove(at).1)
    })
}

/// Forgets every kept grid (at the start of a problem file, so that no file of a batch
/// reuses the grids of an earlier one — a batch of copies costs what distinct files
/// cost — and at its end, so that their memory is given back).
pub fn forget_motions() {
    KEPT.with(|k| k.borrow_mut().clear());
}

impl Drop for Motion<'_> {
    fn drop(&mut self) {
        if let Some(key) = self.key.take() {
            keep(key, std::mem::take(&mut self.grid));
        }
    }
}

/// The off-grid samples of a joint-space line, by (piece, τ bit for bit): there a sample
/// depends on (piece, τ) alone (no inverse kinematics, no seed), so the refinements of
/// the several objectives (g per joint, the bound, the peaks per joint), whose golden
/// sections often probe the same instants, read a sample computed once instead of
/// running the passes again. The parts are kept in one flat buffer (6n numbers a
/// sample, in the order of [`Memo::parts`]); at most [`Memo::MAX`] samples are kept
/// (then no more are added), so the memo's size is bounded whatever the grid.
#[derive(Default)]
struct Memo {
    /// (piece, τ bits) → (index of the sample, the parts it holds).
    index: HashMap<(usize, u64), (usize, Need), Fx>,
    numbers: Vec<f64>,
}

impl Memo {
    const MAX: usize = 4096;

    /// The parts of a sample in the memo's order.
    fn parts(s: &mut GridSample) -> [&mut DVector<f64>; 6] {
        let GridSample {
            q,
            qp,
            qpp,
            inertial,
            velocity,
            gravity,
            ..
        } = s;
        [q, qp, qpp, inertial, velocity, gravity]
    }

    /// Writes the sample at (piece, τ) into `s` when one with the parts `need` asks for
    /// is kept (true), else leaves `s` as it was (false).
    fn get(&self, piece: usize, tau: f64, need: Need, s: &mut GridSample) -> bool {
        let Some(&(k, held)) = self.index.get(&(piece, tau.to_bits())) else {
            return false;
        };
        if need == Need::All && held == Need::Gravity {
            return false;
        }
        let n = s.q.len();
        let kept = &self.numbers[6 * n * k..6 * n * (k + 1)];
        for (part, from) in Memo::parts(s).into_iter().zip(kept.chunks_exact(n)) {
            part.as_mut_slice().copy_from_slice(from);
        }
        (s.piece, s.tau) = (piece, tau);
        if need == Need::Gravity {
            s.inertial.fill(0.0);
            s.velocity.fill(0.0);
        }
        true
    }

    /// Keeps `s` (filled for `need`), replacing a sample at the same instant with fewer
    /// parts; nothing once [`Memo::MAX`] samples are kept.
    fn put(&mut self, s: &mut GridSample, need: Need) {
        let n = s.q.len();
        let key = (s.piece, s.tau.to_bits());
        let k = match self.index.get(&key) {
            Some(&(k, _)) => k,
            None if self.index.len() < Self::MAX => {
                let k = self.index.len();
                self.numbers.resize(6 * n * (k + 1), 0.0);
                k
            }
            None => return,
        };
        self.index.insert(key, (k, need));
        let slot = &mut self.numbers[6 * n * k..6 * n * (k + 1)];
        for (part, to) in Memo::parts(s).into_iter().zip(slot.chunks_exact_mut(n)) {
            to.copy_from_slice(part.as_slice());
        }
    }
}

impl Motion<'_> {
    /// The sample at (piece, τ), seeded from the nearest grid sample; `None` where the
    /// path cannot be followed or the sample is not finite.
    pub fn at(&mut self, piece: usize, tau: f64) -> Option<GridSample> {
        let guess = nearest_q(&self.sampler.geometry, &self.grid, tau);
        let mut s = GridSample::zeros(self.sampler.model.dof());
        let joint_line = self.joint_line();
        if !(joint_line && self.memo.get(piece, tau, Need::All, &mut s)) {
            self.sampler.fill(piece, tau, guess, Need::All, &mut s)?;
            if joint_line {
                self.memo.put(&mut s, Need::All);
            }
        }
        Some(s).filter(|s| s.non_finite_part().is_none())
    }

    /// Whether the motion is a joint-space line (its samples depend on (piece, τ) alone).
    fn joint_line(&self) -> bool {
        matches!(self.sampler.geometry, Geometry::Joint { .. })
    }

    /// `f` at (piece, τ), from the parts it needs of the sample there (∞ where
    /// [`Motion::at`] has no sample), without keeping the sample.
    fn value_at(
        &mut self,
        piece: usize,
        tau: f64,
        need: Need,
        f: &dyn Fn(&GridSample) -> f64,
    ) -> f64 {
        let joint_line = self.joint_line();
        let guess = nearest_q(&self.sampler.geometry, &self.grid, tau);
        let s = &mut self.scratch;
        let filled = if joint_line && self.memo.get(piece, tau, need, s) {
            Some(())
        } else {
            let filled = self.sampler.fill(piece, tau, guess, need, s);
            if joint_line && filled.is_some() {
                self.memo.put(s, need);
            }
            filled
        };
        match filled {
            Some(()) if s.non_finite_part().is_none() => f(s),
            _ => f64::INFINITY,
        }
    }

    /// Refines the minimum of `f` around grid index k (within its piece).
    fn refine(
        &mut self,
        k: usize,
        need: Need,
        f: &dyn Fn(&GridSample) -> f64,
    ) -> (f64, GridSample) {
        let piece = self.grid[k].piece;
        let lo = if k > 0 && self.grid[k - 1].piece == piece {
            k - 1
        } else {
            k
        };
        let hi = if k + 1 < self.grid.len() && self.grid[k + 1].piece == piece {
            k + 1
        } else {
            k
        };
        let (t_lo, t_hi) = (self.grid[lo].tau, self.grid[hi].tau);
        let mut eval = |t: f64| match self.grid_twin(piece, t, [lo, hi]) {
            Some(j) => f(&self.grid[j]),
            None => self.value_at(piece, t, need, f),
        };
        let (t, v) = golden(t_lo, t_hi, &mut eval);
        let grid_v = f(&self.grid[k]);
        if grid_v <= v {
            return (grid_v, self.grid[k].clone());
        }
        let s = match self.grid_twin(piece, t, [lo, hi]) {
            Some(j) => self.grid[j].clone(),
            None => self.at(piece, t).unwrap_or_else(|| self.grid[k].clone()),
        };
        (v, s)
    }

    /// The grid sample among `candidates` that a fresh sample at (piece, τ) would
    /// repeat bit for bit: on a joint-space line a sample depends on (piece, τ) alone
    /// (no inverse kinematics, no seed), and the grid's samples are finite, so `f` of it
    /// is what [`Motion::value_at`] would give. `None` on a Cartesian path (its samples
    /// depend on the seed) or at another instant.
    fn grid_twin(&self, piece: usize, tau: f64, candidates: [usize; 2]) -> Option<usize> {
        if !matches!(self.sampler.geometry, Geometry::Joint { .. }) {
            return None;
        }
        candidates.into_iter().find(|&j| {
            let g = &self.grid[j];
            g.piece == piece && g.tau.to_bits() == tau.to_bits()
        })
    }

    /// The minimum of `f` over the motion: the grid's local minima (a plateau counts
    /// once, by its first point) within 5 % of the best grid value, at most
    /// [`MAX_CANDIDATES`] of them, each refined.
    fn minimize(&mut self, need: Need, f: &dyn Fn(&GridSample) -> f64) -> (f64, GridSample) {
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
            let r = self.refine(k, need, f);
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
    pub fn gravity_max(&mut self) -> Vec<(f64, GridSample)> {
        let n = self.sampler.model.dof();
        (0..n)
            .map(|i| {
                let (neg, s) = self.minimize(Need::Gravity, &|s: &GridSample| -s.gravity[i].abs());
                (-neg, s)
            })
            .collect()
    }

    /// Fails if gravity alone exceeds a bound (named `key`) somewhere on the path.
    pub fn check_gravity(&mut self, u: &[f64], key: &'static str) -> Result<Vec<f64>, TimingError> {
        let peaks = self.gravity_max();
        for (i, (ui, (need, s))) in u.iter().zip(&peaks).enumerate() {
            if need >= ui {
                return Err(TimingError::GravityOnPath {
                    joint: i,
                    at: s.tau,
                    q: s.q.clone(),
                    need: *need,
                    key,
                    bound: *ui,
                });
            }
        }
        Ok(peaks.into_iter().map(|(g, _)| g).collect())
    }

    /// The minimum time under the bounds `u` (gravity already checked).
    pub fn binding(&mut self, u: &[f64]) -> Result<Binding, TimingError> {
        let (x_max, sample) = self.minimize(Need::All, &|s: &GridSample| h(s, u).0);
        if x_max == f64::INFINITY {
            return Err(TimingError::NoDynamicTorque);
        }
        let t_min = 1.0 / x_max.sqrt();
        if !(x_max > 0.0 && t_min.is_finite() && t_min > 0.0) {
            return Err(TimingError::MinimumTimeRange {
                x_max,
                at: sample.tau,
            });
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
    pub fn joint_peaks(&mut self, t_total: f64) -> Result<Vec<(f64, GridSample)>, TimingError> {
        let n = self.sampler.model.dof();
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let (neg, s) = self.minimize(Need::All, &|s: &GridSample| -s.torque(i, t_total).abs());
            if !neg.is_finite() {
                return Err(TimingError::TorqueRange { t_total, joint: i });
            }
            out.push((-neg, s));
        }
        Ok(out)
    }

    /// [`Motion::joint_peaks`] with the sample and joint of the largest ratio |τ_i|/u_i.
    pub fn peaks(
        &mut self,
        t_total: f64,
        u: &[f64],
    ) -> Result<(Vec<f64>, GridSample, usize), TimingError> {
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

impl<'m> Motion<'m> {
    /// The grid: samples per piece in proportion to its length, both ends included; every
    /// sample finite, and a Cartesian path ending at the goal configuration.
    pub fn new(
        model: &'m RobotModel,
        shape: Shape,
        geometry: Geometry,
        samples: usize,
        q0: &DVector<f64>,
        q1: &DVector<f64>,
    ) -> Result<Self, TimingError> {
        let mut sampler = Sampler {
            model,
            task: TaskKinematics::new(model),
            ws: Workspace::new(model),
            shape,
            geometry,
            zeros: vec![0.0; model.dof()],
            inertial: Shortcut::default(),
            gravity: Shortcut::default(),
        };
        let key = key(model, &shape, &sampler.geometry, samples, q0, q1);
        let scratch = GridSample::zeros(model.dof());
        let grid = match take_kept(&key) {
            Some(grid) => grid,
            None => Self::grid(&mut sampler, samples, q0, q1)?,
        };
        Ok(Motion {
            sampler,
            grid,
            scratch,
            memo: Memo::default(),
            key: Some(key),
        })
    }

    /// The grid of [`Motion::new`]; the errors of a path that cannot be followed.
    fn grid(
        sampler: &mut Sampler<'m>,
        samples: usize,
        q0: &DVector<f64>,
        q1: &DVector<f64>,
    ) -> Result<Vec<GridSample>, TimingError> {
        let per_piece = |(a, b): (f64, f64)| ((samples as f64 * (b - a)).ceil() as usize).max(8);
        let pieces = sampler.shape.pieces();
        let mut grid = Vec::with_capacity(pieces.iter().map(|p| per_piece(*p) + 1).sum());
        for (k, (a, b)) in pieces.into_iter().enumerate() {
            let m = per_piece((a, b));
            for j in 0..=m {
                let t = a + (b - a) * j as f64 / m as f64;
                // The seed: the q of the last sample (q0 before the first).
                let guess = grid.last().map_or(q0, |s: &GridSample| &s.q);
                let Some(s) = sampler.at(k, t, Some(guess)) else {
                    let last = guess.clone();
                    return Err(TimingError::PathSingular { at: t, last });
                };
                if let Some(part) = s.non_finite_part() {
                    let last = guess.clone();
                    return Err(TimingError::PathNonFinite { part, at: t, last });
                }
                grid.push(s);
            }
        }
        if matches!(sampler.geometry, Geometry::Cartesian { .. }) {
            let end = &grid.last().expect("grid").q;
            if (end - q1).norm() > 1e-6 * (1.0 + q1.norm()) {
                return Err(TimingError::OtherBranch {
                    end: end.clone(),
                    goal: q1.clone(),
                });
            }
        }
        Ok(grid)
    }

    /// The samples at t/T = 0, 0.1, …, 1 and at the `extra` instants, in order (an
    /// instant where the path cannot be followed is left out).
    pub fn table_samples(&mut self, extra: &[f64]) -> Vec<GridSample> {
        let mut taus: Vec<f64> = (0..=10).map(|k| k as f64 / 10.0).collect();
        for e in extra {
            if taus.iter().all(|t| (t - e).abs() > 1e-9) {
                taus.push(*e);
            }
        }
        taus.sort_by(f64::total_cmp);
        let pieces = self.sampler.shape.pieces();
        taus.into_iter()
            .filter_map(|tau| {
                let piece = pieces.iter().rposition(|(a, _)| tau >= *a).unwrap_or(0);
                self.at(piece, tau)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What [`Motion::refine`] relies on to reuse grid samples: on a joint-space line a
    /// fresh sample at a grid instant is the grid's sample, bit for bit, in every part
    /// an objective may read.
    #[test]
    fn a_grid_instant_resamples_to_the_grid_sample_bit_for_bit() {
        use crate::solvers::time_scaling::input::{self, Case};
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/apr2023_ex6.toml");
        let problem = crate::problem::load(std::path::Path::new(path)).expect("shipped");
        let env = crate::problem::Env::new(&problem, &|_| 1.0).expect("numbers");
        let inp = input::read(&env).expect("input");
        let Case::Shaped { shape, samples, .. } = inp.case else {
            panic!("a fixed shape");
        };
        let (q0, dq) = (inp.q0.clone(), &inp.q1 - &inp.q0);
        let geometry = Geometry::Joint { q0, dq };
        let mut m =
            Motion::new(&inp.model, shape, geometry, samples, &inp.q0, &inp.q1).expect("a motion");
        let all = |s: &GridSample| s.torque(0, 0.7) * 3.0 + s.torque(1, 0.7);
        let gravity = |s: &GridSample| s.gravity[0] * 3.0 - s.gravity[1];
        for k in [0, 1, m.grid.len() / 2, m.grid.len() - 1] {
            let (piece, tau) = (m.grid[k].piece, m.grid[k].tau);
            let fresh = m.at(piece, tau).expect("on the path");
            assert_eq!(format!("{fresh:?}"), format!("{:?}", m.grid[k]), "k = {k}");
            let g = &m.grid[k];
            let (want_all, want_g) = (all(g).to_bits(), gravity(g).to_bits());
            assert_eq!(m.value_at(piece, tau, Need::All, &all).to_bits(), want_all);
            assert_eq!(
                m.value_at(piece, tau, Need::Gravity, &gravity).to_bits(),
                want_g
            );
        }
    }

    /// The motion of the shipped `apr2023_ex6` (a PR arm, a joint-space cubic).
    fn shipped_motion(inp: &crate::solvers::time_scaling::input::Input) -> Motion<'_> {
        use crate::solvers::time_scaling::input::Case;
        let Case::Shaped { shape, samples, .. } = inp.case else {
            panic!("a fixed shape");
        };
        let (q0, dq) = (inp.q0.clone(), &inp.q1 - &inp.q0);
        let geometry = Geometry::Joint { q0, dq };
        Motion::new(&inp.model, shape, geometry, samples, &inp.q0, &inp.q1).expect("a motion")
    }

    fn shipped_input() -> crate::solvers::time_scaling::input::Input {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/apr2023_ex6.toml");
        let problem = crate::problem::load(std::path::Path::new(path)).expect("shipped");
        let env = crate::problem::Env::new(&problem, &|_| 1.0).expect("numbers");
        crate::solvers::time_scaling::input::read(&env).expect("input")
    }

    /// The memo of off-grid samples changes no number: over 600 requests at 150 instants
    /// (each asked several times, for g alone or for every part, in a scrambled order),
    /// `value_at` and `at` give what a fresh sample gives, bit for bit.
    #[test]
    fn memoized_samples_equal_fresh_ones_bit_for_bit() {
        let inp = shipped_input();
        let mut m = shipped_motion(&inp);
        let all = |s: &GridSample| s.torque(0, 0.7) * 3.0 + s.torque(1, 0.7);
        let gravity = |s: &GridSample| s.gravity[0] * 3.0 - s.gravity[1];
        let mut x = 12345u64;
        for r in 0..600 {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let tau = ((x >> 33) % 150) as f64 / 149.0 * 0.999 + 0.0004;
            let mut fresh = GridSample::zeros(2);
            let need = if x.is_multiple_of(3) {
                Need::Gravity
            } else {
                Need::All
            };
            m.sampler
                .fill(0, tau, None, need, &mut fresh)
                .expect("on the path");
            let (f, got) = match need {
                Need::All => (all(&fresh), m.value_at(0, tau, need, &all)),
                Need::Gravity => (gravity(&fresh), m.value_at(0, tau, need, &gravity)),
            };
            assert_eq!(got.to_bits(), f.to_bits(), "request {r} at {tau}");
            if x.is_multiple_of(7) {
                m.sampler
                    .fill(0, tau, None, Need::All, &mut fresh)
                    .expect("on the path");
                let at = m.at(0, tau).expect("finite");
                assert_eq!(
                    format!("{at:?}"),
                    format!("{fresh:?}"),
                    "request {r} at {tau}"
                );
            }
        }
        assert!(m.memo.index.len() <= 150);
    }

    /// The memo keeps at most [`Memo::MAX`] samples, and past that the samples are still
    /// right.
    #[test]
    fn the_memo_is_bounded() {
        let inp = shipped_input();
        let mut m = shipped_motion(&inp);
        let all = |s: &GridSample| s.torque(0, 0.7) + s.torque(1, 0.7);
        for k in 0..Memo::MAX + 100 {
            let tau = (k as f64 + 0.5) / (Memo::MAX + 100) as f64;
            let v = m.value_at(0, tau, Need::All, &all);
            if k >= Memo::MAX {
                let mut fresh = GridSample::zeros(2);
                m.sampler
                    .fill(0, tau, None, Need::All, &mut fresh)
                    .expect("on the path");
                assert_eq!(v.to_bits(), all(&fresh).to_bits());
            }
        }
        assert_eq!(m.memo.index.len(), Memo::MAX);
        assert_eq!(m.memo.numbers.len(), 6 * 2 * Memo::MAX);
    }

    /// A motion of an input already built in this file takes the kept grid, which is
    /// the fresh motion's bit for bit (and its samples give the same values); another
    /// input (a mass changed in its last bit) builds its own.
    #[test]
    fn a_kept_motion_is_the_fresh_one_bit_for_bit() {
        forget_motions();
        let kept = || KEPT.with(|k| k.borrow().len());
        let mut inp = shipped_input();
        let all = |s: &GridSample| s.torque(0, 0.7) * 3.0 + s.torque(1, 0.7);
        let taus = [0.013, 0.25, 0.5004, 0.77];
        let mut first = shipped_motion(&inp);
        let values: Vec<u64> = taus
            .iter()
            .map(|&t| first.value_at(0, t, Need::All, &all).to_bits())
            .collect();
        let grid = format!("{:?}", first.grid);
        drop(first);
        assert_eq!(kept(), 1, "the grid kept on drop");
        let mut again = shipped_motion(&inp);
        assert_eq!(kept(), 0, "the kept grid taken");
        assert_eq!(format!("{:?}", again.grid), grid);
        for (&t, v) in taus.iter().zip(&values) {
            assert_eq!(again.value_at(0, t, Need::All, &all).to_bits(), *v);
        }
        drop(again);
        forget_motions();
        assert_eq!(kept(), 0, "forgotten at a new file");
        let fresh = shipped_motion(&inp);
        assert_eq!(format!("{:?}", fresh.grid), grid);
        drop(fresh);
        let m = &mut inp.model.bodies[1].mass;
        *m = f64::from_bits(m.to_bits() + 1);
        let other = shipped_motion(&inp);
        assert_eq!(kept(), 1, "another input builds its own");
        assert_ne!(format!("{:?}", other.grid), grid);
        drop(other);
        forget_motions();
    }

    /// The kept grids of a thread hold at most [`MAX_KEPT_BYTES`] bytes: the oldest go
    /// first, and one larger than the bound is not kept.
    #[test]
    fn kept_motions_stay_within_their_bound() {
        forget_motions();
        let grid = |k: usize| vec![GridSample::zeros(2); k];
        let one = grid_bytes(&grid(1));
        let each = MAX_KEPT_BYTES / (one * 3);
        for i in 0..10 {
            keep(format!("motion {i}"), grid(each));
            let total: usize = KEPT.with(|k| k.borrow().iter().map(|(_, g)| grid_bytes(g)).sum());
            assert!(total <= MAX_KEPT_BYTES, "after {i}: {total}");
        }
        assert!(take_kept("motion 0").is_none(), "the oldest went first");
        assert!(take_kept("motion 9").is_some(), "the newest is kept");
        keep("huge".into(), grid(MAX_KEPT_BYTES / one + 1));
        assert!(take_kept("huge").is_none());
        forget_motions();
        assert!(take_kept("motion 8").is_none(), "forgotten");
    }

    #[test]
    fn x_bound_picks_the_side_of_the_bound() {
        assert_eq!(x_bound(2.0, 1.0, 5.0), 2.0);
        assert_eq!(x_bound(-2.0, 1.0, 5.0), 3.0);
        assert_eq!(x_bound(0.0, 1.0, 5.0), f64::INFINITY);
    }
}
