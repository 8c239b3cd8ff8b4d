//! The computation of `time_scaling`, from the typed [`Input`] to typed results: the rest
//! case, a fixed shape (its grid, where the bound binds, the peaks, `[scaling]`) and the
//! minimum-time line.

pub mod line;
pub mod memo;
pub mod motion;
mod task;

use super::error::TimingError;
use super::input::{Case, Input, ScalingInput, Space};
use crate::algorithms::dynamics;
use motion::{h, task_position, Binding, Geometry, GridSample, Motion, ACTIVE};
use nalgebra::{DMatrix, DVector};

/// The results, one variant per case.
pub enum Solution<'m> {
    Rest(AtRest),
    Shaped(Box<Shaped<'m>>),
    MinimumTime(Box<line::LineTime>),
}

/// At rest at q: M(q) and τ = g(q).
pub struct AtRest {
    pub m: DMatrix<f64>,
    pub g: DVector<f64>,
}

/// A fixed shape: the motion and what was asked of it.
pub struct Shaped<'m> {
    pub motion: Motion<'m>,
    /// max |g_i| along the path.
    pub g_max: Vec<f64>,
    /// Under `[bounds]`: the minimum time.
    pub bounded: Option<Bounded>,
    /// `[scaling]`.
    pub scaling: Option<Scaling>,
}

/// The minimum time of the shape under `[bounds]`.
pub struct Bounded {
    pub b: Binding,
    /// The sample at t = 0 and its x bound (∞ when q″(0) = 0).
    pub s0: GridSample,
    pub h0: f64,
    /// Whether the bound binds at t = 0 (the textbook closed form).
    pub at_start: bool,
    /// max |τ_i| at T_min.
    pub peaks: Vec<f64>,
    /// The rows of the torque table.
    pub table: Vec<GridSample>,
}

/// `[scaling]` at the duration T.
pub enum Scaling {
    /// No bound at all: the torques at T.
    Torques(Box<Torques>),
    /// Under the bound u: feasibility and k = T_min/T.
    Scaled(Box<Scaled>),
}

/// With no bound: the torques at the duration T [s].
pub struct Torques {
    pub t: f64,
    /// The samples at t = 0 and t = T.
    pub s0: GridSample,
    pub s1: GridSample,
    /// Per joint max |τ_i| at T and the sample where it is reached.
    pub peaks: Vec<(f64, GridSample)>,
    pub table: Vec<GridSample>,
}

/// Uniform scaling of T under the bound u.
pub struct Scaled {
    pub t: f64,
    pub u: Vec<f64>,
    pub b: Binding,
    /// k = T_min/T.
    pub k: f64,
    pub s0: GridSample,
    pub h0: f64,
    pub peaks: Vec<f64>,
    /// The sample and joint of the largest |τ_i|/u_i at T.
    pub worst: GridSample,
    pub wj: usize,
    pub table: Vec<GridSample>,
}

/// Runs the case of `input`.
pub fn run(input: &Input) -> Result<Solution<'_>, TimingError> {
    let (model, q0, q1) = (&input.model, &input.q0, &input.q1);
    match &input.case {
        Case::Rest => rest(input).map(Solution::Rest),
        Case::MinimumTime { torque, velocity } => {
            line::minimum_time(model, q0, q1, torque, velocity.as_deref())
                .map_err(TimingError::Line)
                .map(|lt| Solution::MinimumTime(Box::new(lt)))
        }
        Case::Shaped {
            shape,
            space,
            samples,
            scaling,
        } => {
            let geometry = geometry(input, *space);
            let mut motion = Motion::new(model, *shape, geometry, *samples, q0, q1)?;
            let u = input.torque.as_deref();
            let (g_max, bounded) = match u {
                Some(u) => {
                    let g_max = motion.check_gravity(u, "bounds.torque")?;
                    (g_max, Some(bounded(&mut motion, u)?))
                }
                None => (
                    motion.gravity_max().into_iter().map(|(g, _)| g).collect(),
                    None,
                ),
            };
            let scaling = match scaling {
                Some(sc) => Some(scaling_at(&mut motion, sc, u)?),
                None => None,
            };
            Ok(Solution::Shaped(Box::new(Shaped {
                motion,
                g_max,
                bounded,
                scaling,
            })))
        }
    }
}

/// Start = goal: τ = g(q), which the bounds, when given, must hold.
fn rest(input: &Input) -> Result<AtRest, TimingError> {
    let (model, q) = (&input.model, &input.q0);
    let g = dynamics::gravity(model, q);
    if let Some(u) = &input.torque {
        if let Some(i) = (0..g.len()).find(|&i| g[i].abs() >= u[i]) {
            return Err(TimingError::GravityAtRest {
                joint: i,
                q: q.clone(),
                need: g[i].abs(),
                bound: u[i],
            });
        }
    }
    Ok(AtRest {
        m: dynamics::mass_matrix(model, q),
        g,
    })
}

/// The straight line of `space` from q0 to q1.
fn geometry(input: &Input, space: Space) -> Geometry {
    let (model, q0, q1) = (&input.model, &input.q0, &input.q1);
    match space {
        Space::Joint => Geometry::Joint {
            q0: q0.clone(),
            dq: q1 - q0,
        },
        Space::Cartesian => {
            let p0 = task_position(model, q0);
            let p1 = task_position(model, q1);
            let dp = &p1 - &p0;
            Geometry::Cartesian { p0, p1, dp }
        }
    }
}

/// The minimum time under u (gravity checked), with the textbook value at t = 0.
fn bounded(motion: &mut Motion, u: &[f64]) -> Result<Bounded, TimingError> {
    let b = motion.binding(u)?;
    let s0 = motion.at(0, 0.0).expect("t = 0 is on the path");
    let h0 = h(&s0, u).0;
    let at_start = b.sample.tau <= 1e-9 || h0 <= b.x_max * (1.0 + ACTIVE);
    let (peaks, _, _) = motion.peaks(b.t_min(), u)?;
    let table = motion.table_samples(&[b.sample.tau]);
    Ok(Bounded {
        b,
        s0,
        h0,
        at_start,
        peaks,
        table,
    })
}

/// `[scaling]` under `scaling.torque`, else `[bounds].torque`; with no bound at all,
/// the torques at T.
fn scaling_at(
    motion: &mut Motion,
    sc: &ScalingInput,
    u_default: Option<&[f64]>,
) -> Result<Scaling, TimingError> {
    let t = sc.duration;
    let u = match (&sc.torque, u_default) {
        (Some(u), _) => u.clone(),
        (None, Some(u)) => u.to_vec(),
        (None, None) => return torques_at(motion, t),
    };
    motion.check_gravity(&u, "scaling.torque")?;
    let b = motion.binding(&u)?;
    let k = b.t_min() / t;
    let s0 = motion.at(0, 0.0).expect("t = 0 is on the path");
    let (peaks, worst, wj) = motion.peaks(t, &u)?;
    let h0 = h(&s0, &u).0;
    let table = motion.table_samples(&[worst.tau]);
    Ok(Scaling::Scaled(Box::new(Scaled {
        t,
        u,
        b,
        k,
        s0,
        h0,
        peaks,
        worst,
        wj,
        table,
    })))
}

/// With no bound: the torques at T, at both ends and at each joint's peak.
fn torques_at(motion: &mut Motion, t: f64) -> Result<Scaling, TimingError> {
    let s0 = motion.at(0, 0.0).expect("t = 0 is on the path");
    let last = motion.sampler.shape.pieces().len() - 1;
    let s1 = motion.at(last, 1.0).expect("t = T is on the path");
    let peaks = motion.joint_peaks(t)?;
    let instants: Vec<f64> = peaks.iter().map(|(_, s)| s.tau).collect();
    let table = motion.table_samples(&instants);
    Ok(Scaling::Torques(Box::new(Torques {
        t,
        s0,
        s1,
        peaks,
        table,
    })))
}
