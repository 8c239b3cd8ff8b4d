//! The momentum and energy residuals of a robot hit by a step contact force or an
//! actuator fault, simulated: the robot's dynamics M q̈ + c + g = τ + τ_ext integrated
//! with the residuals' own integrals, as a monitor would compute them from τ, q, q̇ only,
//! beside the first-order filters they should realize.
//!
//! - Momentum: r = K_I (M(q) q̇ − p(0) − z), ż = τ + Sᵀ(q, q̇) q̇ − g(q) + r, with S the
//!   Christoffel factorization: ṙ = K_I (τ_ext − r).
//! - Energy: r_E = k_E (T + U − E(0) − z_E), ż_E = q̇ᵀτ + r_E: ṙ_E = k_E (q̇ᵀτ_ext − r_E).
//! - The references w, w_E integrate those filters from the actual τ_ext(t, q) along the
//!   motion; `filter_error` is max |r − w| (integration error only).
//!
//! The torque is τ = c + g − τ_ext (compensated: q̈ = 0, the state keeps its velocity)
//! or τ = g(q). A step at t_c: the integration restarts there (no stage straddles it).

use nalgebra::{DVector, Vector3};

use super::dynamics as dy;
use super::kinematics as ki;
use crate::model::RobotModel;
use crate::numerics::ode::{Dopri5, OdeError, Tolerances};

/// What acts on the robot from t_c on.
#[derive(Clone, Debug, PartialEq)]
pub enum SimSource {
    /// A force on body `body` (0-based) at `point` (body frame); `force` has 2 (planar)
    /// or 3 entries, in the base frame or (`in_link`) in the body frame.
    Contact {
        body: usize,
        point: [f64; 3],
        force: Vec<f64>,
        in_link: bool,
    },
    /// An extra generalized force on joint `joint` (0-based).
    Fault { joint: usize, torque: f64 },
}

/// The run's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct SimOptions {
    /// The diagonal of K_I [1/s].
    pub gains: Vec<f64>,
    /// k_E [1/s].
    pub energy_gain: f64,
    /// The instant of the step [s].
    pub t_contact: f64,
    pub horizon: f64,
    /// τ = c + g − τ_ext (else τ = g).
    pub compensated: bool,
    pub rtol: f64,
}

/// The simulated response.
#[derive(Clone, Debug, PartialEq)]
pub struct Simulated {
    /// Samples: t, r (n per sample), r_E.
    pub t: Vec<f64>,
    pub r: Vec<Vec<f64>>,
    pub r_energy: Vec<f64>,
    /// τ_ext at t_c (the state then).
    pub tau_at_contact: Vec<f64>,
    /// r_i at t_c + 1/k_i (each component at its own time constant; `None` beyond
    /// the horizon).
    pub r_at_time_constant: Vec<Option<f64>>,
    /// r and r_E at the horizon.
    pub r_final: Vec<f64>,
    pub r_energy_final: f64,
    /// max over the run of |r − w| and |r_E − w_E|.
    pub filter_error: f64,
    pub energy_filter_error: f64,
    pub horizon: f64,
    pub steps: usize,
}

/// Why the simulation stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum ResidualSimError {
    Ode(OdeError),
    /// M(q) lost positive definiteness.
    MassMatrix,
    /// More than [`MAX_STEPS`] accepted steps.
    TooManySteps {
        t: f64,
    },
}

impl std::fmt::Display for ResidualSimError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ResidualSimError::Ode(e) => write!(f, "{e}"),
            ResidualSimError::MassMatrix => write!(
                f,
                "the mass matrix M(q) is not positive definite along the motion"
            ),
            ResidualSimError::TooManySteps { t } => {
                write!(
                    f,
                    "the simulation took more than {MAX_STEPS} steps (stopped at t = {t:.6} s)"
                )
            }
        }
    }
}

/// The step budget of one simulation: the closed-loop simulator's
/// ([`crate::algorithms::closed_loop::MAX_STEPS`]); the shipped files need at most 93,
/// and 200 000 let a 10⁹ N contact force spin a 2R arm for 10 s of CPU (the fuzz).
pub const MAX_STEPS: usize = 50_000;
/// The most samples kept for plots and CSV (besides the instants of interest).
const MAX_SAMPLES: usize = 500;

/// The robot, the source and the residuals: the right-hand side.
struct Plant<'a> {
    model: &'a RobotModel,
    source: &'a SimSource,
    opts: &'a SimOptions,
    p0: DVector<f64>,
    e0: f64,
    on: bool,
    mass_ok: bool,
}

/// τ_ext(q) of the source (active or not).
pub fn external(model: &RobotModel, source: &SimSource, q: &DVector<f64>) -> DVector<f64> {
    let n = model.dof();
    match source {
        SimSource::Contact {
            body,
            point,
            force,
            in_link,
        } => {
            let x = Vector3::new(point[0], point[1], point[2]);
            let mut f = Vector3::zeros();
            for (i, v) in force.iter().enumerate().take(3) {
                f[i] = *v;
            }
            if *in_link {
                f = ki::forward(model, q)[*body].r * f;
            }
            ki::jacobian_point(model, q, *body, &x).linear.transpose() * f
        }
        SimSource::Fault { joint, torque } => {
            DVector::from_fn(n, |i, _| if i == *joint { *torque } else { 0.0 })
        }
    }
}

impl<'a> Plant<'a> {
    /// The plant at (q0, q̇0), the source off; p(0) and E(0) for the residuals.
    fn new(
        model: &'a RobotModel,
        source: &'a SimSource,
        opts: &'a SimOptions,
        q0: &[f64],
        qd0: &[f64],
    ) -> Self {
        let (q, qd) = (
            DVector::from_column_slice(q0),
            DVector::from_column_slice(qd0),
        );
        Plant {
            model,
            source,
            opts,
            p0: dy::mass_matrix(model, &q) * &qd,
            e0: dy::kinetic_energy(model, &q, &qd) + dy::potential_energy(model, &q),
            on: false,
            mass_ok: true,
        }
    }

    /// y = [q, q̇, z, w, z_E, w_E].
    fn rhs(&mut self, y: &[f64], dy_out: &mut [f64]) {
        let n = self.model.dof();
        let q = DVector::from_column_slice(&y[..n]);
        let qd = DVector::from_column_slice(&y[n..2 * n]);
        let ext = if self.on {
            external(self.model, self.source, &q)
        } else {
            DVector::zeros(n)
        };
        let g = dy::gravity(self.model, &q);
        let tau = if self.opts.compensated {
            dy::velocity_terms(self.model, &q, &qd) + &g - &ext
        } else {
            g.clone()
        };
        let qdd = match dy::forward_dynamics(self.model, &q, &qd, &(&tau + &ext)) {
            Ok(a) => a,
            Err(_) => {
                self.mass_ok = false;
                DVector::from_element(n, f64::NAN)
            }
        };
        let (r, re) = self.residuals(y, &q, &qd);
        let st_qd = dy::coriolis_matrix(self.model, &q, &qd).transpose() * &qd;
        let k = &self.opts.gains;
        for i in 0..n {
            dy_out[i] = qd[i];
            dy_out[n + i] = qdd[i];
            dy_out[2 * n + i] = tau[i] + st_qd[i] - g[i] + r[i];
            dy_out[3 * n + i] = k[i] * (ext[i] - y[3 * n + i]);
        }
        dy_out[4 * n] = qd.dot(&tau) + re;
        dy_out[4 * n + 1] = self.opts.energy_gain * (qd.dot(&ext) - y[4 * n + 1]);
    }

    /// r = K_I (M q̇ − p(0) − z), r_E = k_E (T + U − E(0) − z_E).
    fn residuals(&self, y: &[f64], q: &DVector<f64>, qd: &DVector<f64>) -> (Vec<f64>, f64) {
        let n = self.model.dof();
        let p = dy::mass_matrix(self.model, q) * qd;
        let r = (0..n)
            .map(|i| self.opts.gains[i] * (p[i] - self.p0[i] - y[2 * n + i]))
            .collect();
        let e = dy::kinetic_energy(self.model, q, qd) + dy::potential_energy(self.model, q);
        (r, self.opts.energy_gain * (e - self.e0 - y[4 * n]))
    }
}

/// The samples and the running maxima.
#[derive(Default)]
struct Record {
    t: Vec<f64>,
    r: Vec<Vec<f64>>,
    re: Vec<f64>,
    filter_error: f64,
    energy_error: f64,
}

impl Record {
    fn push(&mut self, plant: &Plant, y: &[f64], t: f64, keep: bool) {
        let n = plant.model.dof();
        let q = DVector::from_column_slice(&y[..n]);
        let qd = DVector::from_column_slice(&y[n..2 * n]);
        let (r, re) = plant.residuals(y, &q, &qd);
        for i in 0..n {
            self.filter_error = self.filter_error.max((r[i] - y[3 * n + i]).abs());
        }
        self.energy_error = self.energy_error.max((re - y[4 * n + 1]).abs());
        if keep {
            self.t.push(t);
            self.r.push(r);
            self.re.push(re);
        }
    }
}

/// Simulates the residuals from (q0, q̇0) at t = 0 with the step at `opts.t_contact`.
pub fn simulate(
    model: &RobotModel,
    q0: &[f64],
    qd0: &[f64],
    source: &SimSource,
    opts: &SimOptions,
) -> Result<Simulated, ResidualSimError> {
    let n = model.dof();
    let mut plant = Plant::new(model, source, opts, q0, qd0);
    let mut y = vec![0.0; 4 * n + 2];
    y[..n].copy_from_slice(q0);
    y[n..2 * n].copy_from_slice(qd0);
    let mut rec = Record::default();
    rec.push(&plant, &y, 0.0, true);
    let mut steps = 0;
    let tc = opts.t_contact.min(opts.horizon);
    if tc > 0.0 {
        y = segment(&mut plant, &mut rec, y, (0.0, tc), &[], &mut steps)?.0;
    }
    let tau_at_contact = external(model, source, &DVector::from_column_slice(&y[..n]));
    plant.on = true;
    let marks: Vec<f64> = opts.gains.iter().map(|k| tc + 1.0 / k).collect();
    let (y, at_marks) = segment(
        &mut plant,
        &mut rec,
        y,
        (tc, opts.horizon),
        &marks,
        &mut steps,
    )?;
    let (qf, qdf) = (
        DVector::from_column_slice(&y[..n]),
        DVector::from_column_slice(&y[n..2 * n]),
    );
    let (r_final, re_final) = plant.residuals(&y, &qf, &qdf);
    let r_at_time_constant = (0..n)
        .map(|i| (marks[i] <= opts.horizon).then(|| at_marks[i][i]))
        .collect();
    Ok(Simulated {
        t: rec.t,
        r: rec.r,
        r_energy: rec.re,
        tau_at_contact: tau_at_contact.iter().copied().collect(),
        r_at_time_constant,
        r_final,
        r_energy_final: re_final,
        filter_error: rec.filter_error,
        energy_filter_error: rec.energy_error,
        horizon: opts.horizon,
        steps,
    })
}

/// Integrates over `span`, landing exactly on every mark inside it; returns the state
/// at the end and r at each mark (the marks beyond the span: not reached).
fn segment(
    plant: &mut Plant,
    rec: &mut Record,
    mut y: Vec<f64>,
    span: (f64, f64),
    marks: &[f64],
    steps: &mut usize,
) -> Result<(Vec<f64>, Vec<Vec<f64>>), ResidualSimError> {
    let tol = Tolerances {
        rtol: plant.opts.rtol,
        atol: plant.opts.rtol * 1e-2,
    };
    let mut stops: Vec<f64> = marks.iter().map(|m| m.min(span.1)).collect();
    stops.push(span.1);
    let mut order: Vec<usize> = (0..stops.len()).collect();
    order.sort_by(|a, b| stops[*a].total_cmp(&stops[*b]));
    let mut at = vec![Vec::new(); stops.len()];
    let max_step = (span.1 - span.0) / 50.0;
    let mut ode = Dopri5::new(&mut |_, y, d| plant.rhs(y, d), span.0, &y, tol, max_step)
        .map_err(|e| fail(plant, e))?;
    let interval = (plant.opts.horizon / MAX_SAMPLES as f64).max(f64::MIN_POSITIVE);
    let mut last_kept = span.0;
    for &i in &order {
        while ode.t < stops[i] {
            ode.step(&mut |_, y, d| plant.rhs(y, d), stops[i])
                .map_err(|e| fail(plant, e))?;
            *steps += 1;
            if *steps > MAX_STEPS {
                return Err(ResidualSimError::TooManySteps { t: ode.t });
            }
            let keep = ode.t - last_kept >= interval || ode.t >= span.1;
            if keep {
                last_kept = ode.t;
            }
            rec.push(plant, &ode.y, ode.t, keep);
        }
        let n = plant.model.dof();
        let (q, qd) = (
            DVector::from_column_slice(&ode.y[..n]),
            DVector::from_column_slice(&ode.y[n..2 * n]),
        );
        at[i] = plant.residuals(&ode.y, &q, &qd).0;
    }
    y.copy_from_slice(&ode.y);
    at.pop();
    Ok((y, at))
}

fn fail(plant: &Plant, e: OdeError) -> ResidualSimError {
    if plant.mass_ok {
        ResidualSimError::Ode(e)
    } else {
        ResidualSimError::MassMatrix
    }
}

/// A contact force (and point) estimated from residual values r = J_kᵀ F.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// F̂ = (J_kᵀ)# r, base frame (the minimum-norm force: no component in N(J_kᵀ)).
    pub force: Vec<f64>,
    /// F̂ in the frame of the link hit.
    pub force_link: Vec<f64>,
    /// The point used (estimated or given), link frame.
    pub point: [f64; 3],
    /// ‖J_kᵀ F̂ − r‖: zero when a force at that point explains r.
    pub misfit: f64,
    /// rank of J_k: force directions beyond it are not observable.
    pub rank: usize,
    /// The point explains r better than every point farther than 1 % of the link away
    /// (else several points explain r: the point is not identifiable from r).
    pub unique: bool,
}

/// F̂ at a known point of body `body` (0-based): F̂ = (J_kᵀ)# r.
pub fn estimate_at(
    model: &RobotModel,
    q: &DVector<f64>,
    body: usize,
    point: [f64; 3],
    r: &DVector<f64>,
    dim: usize,
) -> Estimate {
    let x = Vector3::new(point[0], point[1], point[2]);
    let jt = ki::jacobian_point(model, q, body, &x)
        .linear
        .rows(0, dim)
        .transpose();
    let (pinv, rank) = crate::numerics::pinv::pinv(&jt);
    let f = &pinv * r;
    let misfit = (&jt * &f - r).norm();
    let rt = ki::forward(model, q)[body].r;
    let mut f3 = Vector3::zeros();
    for i in 0..dim {
        f3[i] = f[i];
    }
    let fl = rt.transpose() * f3;
    Estimate {
        force: f.iter().copied().collect(),
        force_link: fl.iter().take(dim).copied().collect(),
        point,
        misfit,
        rank,
        unique: true,
    }
}

/// Samples of the scan before the golden-section polish of the point.
const SCAN: usize = 400;

/// F̂ and the point (x, 0, 0) of body `body` with 0 ≤ x ≤ `length` that explains r best
/// (least misfit): a scan of the segment, then a golden-section polish around the best
/// sample.
pub fn estimate_point(
    model: &RobotModel,
    q: &DVector<f64>,
    body: usize,
    length: f64,
    r: &DVector<f64>,
    dim: usize,
) -> Estimate {
    let misfit = |x: f64| estimate_at(model, q, body, [x, 0.0, 0.0], r, dim).misfit;
    let h = length / SCAN as f64;
    let scan: Vec<(f64, f64)> = (0..=SCAN)
        .map(|i| (i as f64 * h, misfit(i as f64 * h)))
        .collect();
    let best = scan
        .iter()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(0.0, |(x, _)| *x);
    let (lo, hi) = ((best - h).max(0.0), (best + h).min(length));
    let (x, _) = crate::numerics::optimize::golden(lo, hi, &mut |x| misfit(x));
    let x = if misfit(best) < misfit(x) { best } else { x };
    let mut e = estimate_at(model, q, body, [x, 0.0, 0.0], r, dim);
    let tie = IDENTIFIABLE * r.norm().max(1.0);
    e.unique = scan
        .iter()
        .all(|(y, m)| (y - x).abs() <= 0.01 * length || *m > e.misfit + tie);
    e
}

/// A misfit within this (relative to ‖r‖) of the least one makes another point as good.
const IDENTIFIABLE: f64 = 1e-6;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::build::{planar, PlanarLink};
    use crate::model::JointKind;
    use nalgebra::Vector2;

    /// A 3R arm (uniform links of 0.4 m, 2.5 kg) in a vertical plane.
    fn arm() -> RobotModel {
        let link = PlanarLink {
            kind: JointKind::Revolute,
            length: 0.4,
            angle: 0.0,
            mass: 2.5,
            com: Vector2::new(0.2, 0.0),
            inertia: 2.5 * 0.16 / 12.0,
        };
        planar(
            &[link.clone(), link.clone(), link],
            Vector2::new(0.0, -9.81),
        )
    }

    fn contact() -> SimSource {
        SimSource::Contact {
            body: 1,
            point: [0.3, 0.0, 0.0],
            force: vec![-4.0, 7.0],
            in_link: false,
        }
    }

    fn options(compensated: bool) -> SimOptions {
        SimOptions {
            gains: vec![5.0, 10.0, 20.0],
            energy_gain: 8.0,
            t_contact: 0.1,
            horizon: 1.2,
            compensated,
            rtol: 1e-10,
        }
    }

    /// At rest under τ = c + g − τ_ext the arm stays still, τ_ext is constant, and each
    /// residual component is (1 − e^{−k_i (t − t_c)}) τ_ext,i: at t_c + 1/k_i it is
    /// (1 − e⁻¹) τ_ext,i to 1e-7 (integration tolerance 1e-10), and τ_ext,3 = 0 (contact
    /// on link 2) keeps r3 at zero.
    #[test]
    fn residual_at_rest_reaches_one_minus_one_over_e_at_the_time_constant() {
        let m = arm();
        let q = [0.4, -0.7, 0.9];
        let s = simulate(&m, &q, &[0.0; 3], &contact(), &options(true)).unwrap();
        let tau = external(&m, &contact(), &DVector::from_column_slice(&q));
        assert!(
            tau[0].abs() > 0.5 && tau[1].abs() > 0.5 && tau[2] == 0.0,
            "{tau}"
        );
        for i in 0..3 {
            let r = s.r_at_time_constant[i].unwrap();
            assert!(
                (r - (1.0 - (-1f64).exp()) * tau[i]).abs() < 1e-7,
                "{i}: {r} vs {}",
                tau[i]
            );
            let k = options(true).gains[i];
            let closed = (1.0 - (-k * (1.2 - 0.1)).exp()) * tau[i];
            assert!((s.r_final[i] - closed).abs() < 1e-7, "{i}");
        }
        assert!(s.filter_error < 1e-8, "{}", s.filter_error);
        // At rest the contact does no work: the energy residual stays at zero.
        assert!(s.r_energy_final.abs() < 1e-8, "{}", s.r_energy_final);
    }

    /// Under τ = g the arm moves: τ_ext(t) changes, and the residuals still realize the
    /// filters ṙ = K_I (τ_ext − r), ṙ_E = k_E (q̇ᵀτ_ext − r_E) along the motion to 1e-7.
    #[test]
    fn moving_residuals_realize_their_filters() {
        let m = arm();
        let s = simulate(
            &m,
            &[0.4, -0.7, 0.9],
            &[0.3, 0.5, -0.2],
            &contact(),
            &options(false),
        )
        .unwrap();
        assert!(s.filter_error < 1e-7, "{}", s.filter_error);
        assert!(s.energy_filter_error < 1e-7, "{}", s.energy_filter_error);
        assert!(
            s.r_energy.iter().any(|x| x.abs() > 1e-2),
            "the contact works on the arm"
        );
        // Before the step the residual stays at zero.
        let before = s.t.iter().zip(&s.r).filter(|(t, _)| **t <= 0.1);
        for (_, r) in before {
            assert!(r.iter().all(|x| x.abs() < 1e-8), "{r:?}");
        }
    }

    /// A fault on joint 2 shows on r2 only, converging to its torque.
    #[test]
    fn a_fault_shows_on_its_joint_only() {
        let m = arm();
        let fault = SimSource::Fault {
            joint: 1,
            torque: 2.0,
        };
        let mut o = options(true);
        o.horizon = 3.0;
        let s = simulate(&m, &[0.1, 0.2, 0.3], &[0.0; 3], &fault, &o).unwrap();
        assert!(s.r_final[0].abs() < 1e-8 && s.r_final[2].abs() < 1e-8);
        assert!((s.r_final[1] - 2.0 * (1.0 - (-10.0f64 * 2.9).exp())).abs() < 1e-7);
    }

    /// τ_ext = J_kᵀ F against the central-difference Jacobian of the contact point's
    /// position (h = 1e-6: agreement to 1e-7), also with the force in the link frame.
    #[test]
    fn contact_torque_is_the_transposed_jacobian_of_the_point_by_finite_differences() {
        let m = arm();
        let q = DVector::from_column_slice(&[0.3, 1.1, -0.4]);
        let x = Vector3::new(0.25, 0.05, 0.0);
        let pos = |q: &DVector<f64>| ki::forward(&m, q)[2].apply(&x);
        let h = 1e-6;
        let mut j = nalgebra::DMatrix::zeros(3, 3);
        for c in 0..3 {
            let mut a = q.clone();
            let mut b = q.clone();
            a[c] += h;
            b[c] -= h;
            j.set_column(c, &((pos(&a) - pos(&b)) / (2.0 * h)));
        }
        for in_link in [false, true] {
            let src = SimSource::Contact {
                body: 2,
                point: [0.25, 0.05, 0.0],
                force: vec![1.5, -2.0],
                in_link,
            };
            let mut f = Vector3::new(1.5, -2.0, 0.0);
            if in_link {
                f = ki::forward(&m, &q)[2].r * f;
            }
            let fd = j.transpose() * f;
            let tau = external(&m, &src, &q);
            assert!((tau - fd).norm() < 1e-7, "{in_link}");
        }
    }

    /// The force and the point along link 2 are recovered from r = J_kᵀ F.
    #[test]
    fn force_and_point_are_recovered_from_the_residual() {
        let m = arm();
        let q = DVector::from_column_slice(&[0.3, 1.1, -0.4]);
        let src = SimSource::Contact {
            body: 2,
            point: [0.137, 0.0, 0.0],
            force: vec![3.0, -1.0],
            in_link: false,
        };
        let r = external(&m, &src, &q);
        let e = estimate_point(&m, &q, 2, 0.4, &r, 2);
        assert!((e.point[0] - 0.137).abs() < 1e-7, "{:?}", e.point);
        assert!(
            (e.force[0] - 3.0).abs() < 1e-6 && (e.force[1] + 1.0).abs() < 1e-6,
            "{:?}",
            e.force
        );
        assert!(e.misfit < 1e-9 && e.rank == 2 && e.unique);
        // On link 2 of the 3R, J_2ᵀ is square: every point explains r (two equations for
        // a force and a point), so the point is not identifiable.
        let src = SimSource::Contact {
            body: 1,
            point: [0.137, 0.0, 0.0],
            force: vec![3.0, -1.0],
            in_link: false,
        };
        let r = external(&m, &src, &q);
        assert!(!estimate_point(&m, &q, 1, 0.4, &r, 2).unique);
    }
}
