//! The run-time failures of `time_scaling`, each with the numbers that decide it, and
//! their messages and hints (exit 2).

use crate::report::format;
use nalgebra::DVector;
use std::fmt;

/// What makes a motion impossible to time, found while computing.
#[derive(Debug, Clone)]
pub enum TimingError {
    /// At rest at `q`, joint `joint` (0-based) needs |g| = `need` ≥ `bound`.
    GravityAtRest {
        joint: usize,
        q: DVector<f64>,
        need: f64,
        bound: f64,
    },
    /// Along the path, at t/T = `at` (q), joint `joint` needs |g| = `need` ≥ `key` = `bound`.
    GravityOnPath {
        joint: usize,
        at: f64,
        q: DVector<f64>,
        need: f64,
        key: &'static str,
        bound: f64,
    },
    /// x = 1/T² is infinite: no mass moves along the trajectory.
    NoDynamicTorque,
    /// T_min overflows: x = 1/T² = `x_max` at t/T = `at`.
    MinimumTimeRange { x_max: f64, at: f64 },
    /// The torque of joint `joint` at T = `t_total` overflows.
    TorqueRange { t_total: f64, joint: usize },
    /// The Cartesian path cannot be followed at t/T = `at` (last q).
    PathSingular { at: f64, last: DVector<f64> },
    /// The part `part` of the sample at t/T = `at` overflows (last finite q).
    PathNonFinite {
        part: &'static str,
        at: f64,
        last: DVector<f64>,
    },
    /// The Cartesian path ends at `end`, another inverse-kinematics solution than `goal`.
    OtherBranch {
        end: DVector<f64>,
        goal: DVector<f64>,
    },
    /// Along the minimum-time line.
    Line(LineError),
}

/// What makes the minimum-time line impossible, found while computing it.
#[derive(Debug, Clone)]
pub enum LineError {
    /// Along the line, joint `joint` needs |g| = `need` ≥ `bound`.
    GravityOnLine { joint: usize, need: f64, bound: f64 },
    /// M(q) Δq = 0 along the line.
    LineMassless,
    /// M Δq, c or g overflow at s (q).
    LineNonFinite { s: f64, q: DVector<f64> },
    /// The dynamics along the line differ by `dev` at `s`.
    NotConstant { s: f64, dev: f64 },
    /// Joint `joint` has both m = (M Δq)_i and c = c(q, Δq)_i nonzero along the line.
    CoupledVelocity { joint: usize, m: f64, c: f64 },
    /// The rest-to-rest line with s̈ ∈ [lo, hi] has no finite time.
    LineRange { lo: f64, hi: f64 },
    /// Joint `joint` alone has no finite minimum time (M_ii, accelerations).
    AxisRange {
        joint: usize,
        mi: f64,
        acc: f64,
        dec: f64,
    },
}

fn fmt_vec(v: &DVector<f64>) -> String {
    format::vector(v.as_slice(), 4)
}

impl fmt::Display for TimingError {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        use TimingError::*;
        match self {
            GravityAtRest { joint, q, need, bound } => write!(
                f,
                "the bound on joint {} cannot hold gravity: at q = {} the joint needs |g{}| = {:.4} \
                 to stand still, but bounds.torque = {}",
                joint + 1,
                fmt_vec(q),
                joint + 1,
                need,
                bound
            ),
            GravityOnPath { joint, at, q, need, key, bound } => write!(
                f,
                "the bound on joint {} cannot hold gravity: at t/T = {:.4} (q = {}) \
                 the joint needs |g{}| = {need:.4} to stand still, but {key} = {bound}",
                joint + 1,
                at,
                fmt_vec(q),
                joint + 1
            ),
            NoDynamicTorque => write!(
                f,
                "the trajectory needs no dynamic torque (no mass moves along it): every duration is feasible"
            ),
            MinimumTimeRange { x_max, at } => write!(
                f,
                "the minimum time is beyond the range of f64 numbers: x = 1/T² = {x_max:e} at t/T = {at:.4}"
            ),
            TorqueRange { t_total, joint } => write!(
                f,
                "at T = {t_total:e} s the torque of joint {} is beyond the range of f64 numbers",
                joint + 1
            ),
            PathSingular { at, last } => write!(
                f,
                "the Cartesian path cannot be followed at t/T = {at:.4}: the Jacobian is singular \
                 or the point is out of reach (last q = {})",
                fmt_vec(last)
            ),
            PathNonFinite { part, at, last } => write!(
                f,
                "{part} along the path is beyond the range of f64 numbers at t/T = {at:.4} \
                 (last finite q = {})",
                fmt_vec(last)
            ),
            OtherBranch { end, goal } => write!(
                f,
                "following the straight path from q(0) ends at q = {} (another inverse-kinematics \
                 solution than the goal {})",
                fmt_vec(end),
                fmt_vec(goal)
            ),
            Line(e) => e.fmt(f),
        }
    }
}

impl fmt::Display for LineError {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        use LineError::*;
        match self {
            GravityOnLine { joint, need, bound } => write!(
                f,
                "the bound on joint {} cannot hold gravity: the joint needs |g{}| = {:.4} to stand \
                 still, but bounds.torque = {}",
                joint + 1,
                joint + 1,
                need,
                bound
            ),
            LineMassless => write!(
                f,
                "no joint needs a torque to accelerate along the line (M(q) Δq = 0): any duration, however \
                 short, is feasible"
            ),
            LineNonFinite { s, q } => write!(
                f,
                "M(q)Δq, c(q, Δq) or g(q) along the line is beyond the range of f64 numbers at s = {s} \
                 (q = {})",
                fmt_vec(q)
            ),
            NotConstant { s, dev } => write!(
                f,
                "the dynamics along the joint-space line are not constant (at s = {s}: M(q)Δ, \
                 c(q, Δ) or g(q) differ by {dev:.3e}): bang-bang in s is not the minimum time here"
            ),
            CoupledVelocity { joint, m, c } => write!(
                f,
                "along the line joint {} needs both m s̈ and c ṡ² (m = (M Δq)_{} = {m:.4}, c = \
                 c(q, Δq)_{} = {c:.4}): its bound couples s̈ and ṡ², a phase-plane problem this \
                 solver does not solve",
                joint + 1,
                joint + 1,
                joint + 1
            ),
            LineRange { lo, hi } => write!(
                f,
                "the bounds leave no finite acceleration or deceleration along the line \
                 (s̈ ∈ [{lo:e}, {hi:e}] 1/s²)"
            ),
            AxisRange { joint, mi, acc, dec } => write!(
                f,
                "joint {} has no finite minimum time under its bound (M_ii = {mi:e}, \
                 accelerations {acc:e} and {dec:e})",
                joint + 1
            ),
        }
    }
}

impl TimingError {
    /// The fix to suggest, if any.
    pub fn hint(&self) -> Option<String> {
        use TimingError::*;
        Some(match self {
            GravityAtRest { joint, need, .. } => {
                format!("raise the bound of joint {} above {:.4}", joint + 1, need)
            }
            GravityOnPath { joint, need, .. } => format!(
                "raise the bound of joint {} above {need:.4}, or change the path",
                joint + 1
            ),
            NoDynamicTorque => "give the moving links a mass or an inertia".into(),
            MinimumTimeRange { .. } => {
                "give the bounds, masses and path physical magnitudes".into()
            }
            TorqueRange { .. } => "give a longer duration (the torques grow as 1/T²)".into(),
            PathSingular { .. } => {
                "choose start and goal so that the straight path avoids singularities".into()
            }
            PathNonFinite { .. } => {
                "give the robot, the gravity and the path physical magnitudes".into()
            }
            OtherBranch { .. } => {
                "give the goal configuration reached continuously along the path".into()
            }
            Line(e) => return e.hint(),
        })
    }
}

impl LineError {
    /// The fix to suggest, if any.
    pub fn hint(&self) -> Option<String> {
        use LineError::*;
        Some(match self {
            GravityOnLine { joint, need, .. } => {
                format!("raise the bound of joint {} above {:.4}", joint + 1, need)
            }
            LineMassless => "give the moving links a mass or an inertia".into(),
            LineNonFinite { .. } => {
                "give the robot, the gravity and the displacement physical magnitudes".into()
            }
            NotConstant { .. } => {
                "use a fixed shape (profile = \"cubic\", \"bang_bang\", ...) whose minimum time this solver finds exactly"
                    .into()
            }
            CoupledVelocity { .. } => {
                "use a fixed shape (profile = \"cubic\", \"trapezoidal\", ...) whose minimum time this solver finds exactly"
                    .into()
            }
            LineRange { .. } => {
                "give the torque bounds, masses and displacement physical magnitudes".into()
            }
            AxisRange { .. } => return None,
        })
    }
}
