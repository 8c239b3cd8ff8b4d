//! Rest-to-rest trajectories in normalized time, and the minimum-time rest-to-rest motion
//! of a double integrator under asymmetric acceleration bounds.
//!
//! A shape is a timing law σ(τ) on τ = t/T ∈ [0, 1] with σ(0) = 0, σ(1) = 1 and
//! σ'(0) = σ'(1) = 0, so that only the duration T scales it: a joint-space motion is
//! q(t) = q₀ + Δ σ(t/T), with q̇ = Δ σ'/T and q̈ = Δ σ''/T²; a Cartesian one moves the
//! path parameter s(t) = L σ(t/T) along p(s) = p₀ + s (p₁ − p₀)/L.
//!
//! Shapes with phases (bang-bang, bang-coast-bang) are split into pieces on which σ is a
//! polynomial; evaluating a piece at its ends gives the one-sided accelerations, so an
//! extremum at a switching instant is seen from both sides.
//! See: Robotics 2 lecture "Trajectory planning"; 13 Feb 2023, Ex. 2 (cubic).

use crate::model::{JointKind, RobotModel};

/// A joint-space quantity whose unit depends on the joint type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// q [rad | m].
    Position,
    /// q̇ [rad/s | m/s].
    Velocity,
    /// q̈ [rad/s² | m/s²].
    Acceleration,
    /// τ [N·m | N].
    Torque,
}

impl Quantity {
    /// The unit of this quantity at a joint of kind `kind`.
    pub fn unit(self, kind: JointKind) -> &'static str {
        let revolute = kind == JointKind::Revolute;
        match (self, revolute) {
            (Quantity::Position, true) => "rad",
            (Quantity::Position, false) => "m",
            (Quantity::Velocity, true) => "rad/s",
            (Quantity::Velocity, false) => "m/s",
            (Quantity::Acceleration, true) => "rad/s²",
            (Quantity::Acceleration, false) => "m/s²",
            (Quantity::Torque, true) => "N·m",
            (Quantity::Torque, false) => "N",
        }
    }
}

/// The unit of `of` for a vector over the joints of `model`: one unit when every joint
/// has the same kind, else one per joint in order (`m, rad`).
pub fn joint_units(model: &RobotModel, of: Quantity) -> String {
    let units: Vec<&str> = model.joints.iter().map(|j| of.unit(j.kind)).collect();
    match units.first() {
        Some(first) if units.iter().all(|u| u == first) => first.to_string(),
        _ => units.join(", "),
    }
}

/// A rest-to-rest timing law in normalized time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// σ = 3τ² − 2τ³ (zero boundary velocity).
    Cubic,
    /// σ = 10τ³ − 15τ⁴ + 6τ⁵ (zero boundary velocity and acceleration).
    Quintic,
    /// Constant acceleration +4 up to τ = ½, then −4: σ = 2τ² | 1 − 2(1 − τ)².
    BangBang,
    /// Bang-coast-bang (trapezoidal velocity): acceleration a = 1/(f(1 − f)) during the
    /// first fraction f ∈ (0, ½] of the motion, coast at σ' = 1/(1 − f), symmetric stop.
    Trapezoidal { fraction: f64 },
    /// σ = (1 − cos πτ)/2: q(t) = q₀ + (Δ/2)(1 − cos(πt/T)), zero boundary velocity,
    /// boundary accelerations ±π²/2.
    Harmonic,
    /// σ = τ − sin(2πτ)/(2π): zero boundary velocity and acceleration, peak σ'' = 2π at
    /// τ = ¼.
    Cycloidal,
}

/// σ and its first two derivatives with respect to τ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    pub s: f64,
    pub ds: f64,
    pub dds: f64,
}

impl Shape {
    /// The name the `profile` key uses.
    pub fn name(&self) -> &'static str {
        match self {
            Shape::Cubic => "cubic",
            Shape::Quintic => "quintic",
            Shape::BangBang => "bang_bang",
            Shape::Trapezoidal { .. } => "trapezoidal",
            Shape::Harmonic => "harmonic",
            Shape::Cycloidal => "cycloidal",
        }
    }

    /// The pieces [τ_a, τ_b] on which σ is one smooth formula (a polynomial, or the
    /// trigonometric law of `harmonic` and `cycloidal`), in order, covering [0, 1].
    pub fn pieces(&self) -> Vec<(f64, f64)> {
        match *self {
            Shape::Cubic | Shape::Quintic | Shape::Harmonic | Shape::Cycloidal => {
                vec![(0.0, 1.0)]
            }
            Shape::BangBang => vec![(0.0, 0.5), (0.5, 1.0)],
            Shape::Trapezoidal { fraction: f } if f >= 0.5 => vec![(0.0, 0.5), (0.5, 1.0)],
            Shape::Trapezoidal { fraction: f } => vec![(0.0, f), (f, 1.0 - f), (1.0 - f, 1.0)],
        }
    }

    /// σ(τ), σ'(τ), σ''(τ) with the formula of piece `piece` (so a piece's ends give
    /// one-sided values).
    pub fn eval_piece(&self, piece: usize, t: f64) -> Timing {
        match *self {
            Shape::Cubic => Timing {
                s: t * t * (3.0 - 2.0 * t),
                ds: 6.0 * t * (1.0 - t),
                dds: 6.0 - 12.0 * t,
            },
            Shape::Quintic => Timing {
                s: t * t * t * (10.0 + t * (-15.0 + 6.0 * t)),
                ds: 30.0 * t * t * (1.0 - t) * (1.0 - t),
                dds: 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t),
            },
            Shape::BangBang => trapezoid(0.5, piece, t),
            Shape::Trapezoidal { fraction } => trapezoid(fraction.min(0.5), piece, t),
            Shape::Harmonic => {
                let pi = std::f64::consts::PI;
                Timing {
                    s: 0.5 * (1.0 - (pi * t).cos()),
                    ds: 0.5 * pi * (pi * t).sin(),
                    dds: 0.5 * pi * pi * (pi * t).cos(),
                }
            }
            Shape::Cycloidal => {
                let w = 2.0 * std::f64::consts::PI;
                Timing {
                    s: t - (w * t).sin() / w,
                    ds: 1.0 - (w * t).cos(),
                    dds: w * (w * t).sin(),
                }
            }
        }
    }

    /// σ, σ', σ'' at τ (the later piece at a switching instant).
    pub fn eval(&self, t: f64) -> Timing {
        let pieces = self.pieces();
        let k = pieces
            .iter()
            .rposition(|(a, _)| t >= *a)
            .unwrap_or(0)
            .min(pieces.len() - 1);
        self.eval_piece(k, t)
    }
}

/// Bang-coast-bang with acceleration fraction f: pieces accelerate, coast, decelerate
/// (coast absent when f = ½).
fn trapezoid(f: f64, piece: usize, t: f64) -> Timing {
    let v = 1.0 / (1.0 - f);
    let a = v / f;
    let last = if f >= 0.5 { 1 } else { 2 };
    if piece == 0 {
        Timing {
            s: 0.5 * a * t * t,
            ds: a * t,
            dds: a,
        }
    } else if piece == last {
        let r = 1.0 - t;
        Timing {
            s: 1.0 - 0.5 * a * r * r,
            ds: a * r,
            dds: -a,
        }
    } else {
        Timing {
            s: 0.5 * a * f * f + v * (t - f),
            ds: v,
            dds: 0.0,
        }
    }
}

/// The feasible accelerations ẍ ∈ [lo, hi] of a double integrator under several linear
/// bounds, each written as an interval, with the index of the bound that sets each end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateBounds {
    pub hi: f64,
    pub lo: f64,
    /// The bound that sets `hi` (and `lo`).
    pub hi_by: usize,
    pub lo_by: usize,
}

impl RateBounds {
    /// No bound yet: (−∞, ∞).
    pub fn unbounded() -> Self {
        RateBounds {
            hi: f64::INFINITY,
            lo: f64::NEG_INFINITY,
            hi_by: 0,
            lo_by: 0,
        }
    }

    /// Intersects with the interval between `a` and `b` (either order), set by bound `by`.
    pub fn meet(&mut self, a: f64, b: f64, by: usize) {
        let (l, h) = if a <= b { (a, b) } else { (b, a) };
        if h < self.hi {
            self.hi = h;
            self.hi_by = by;
        }
        if l > self.lo {
            self.lo = l;
            self.lo_by = by;
        }
    }
}

/// The minimum-time rest-to-rest motion of ẍ = u over a distance D > 0 with
/// −a_dec ≤ ẍ ≤ a_acc (a_acc, a_dec > 0) and optionally |ẋ| ≤ v_max: bang-bang, or
/// bang-coast-bang when the bang-bang peak speed would exceed v_max.
///
/// Bang-bang: a_acc t₁ = a_dec t₂ and D = ½ a_acc t₁² + ½ a_dec t₂², so
/// T = √(2D (a_acc + a_dec)/(a_acc a_dec)) and t₁ = √(2D a_dec/(a_acc (a_acc + a_dec)));
/// with a_acc = a_dec = A this is T = 2√(D/A). Bang-coast-bang: t₁ = V/a_acc,
/// t₂ = V/a_dec, coast (D − V²/(2a_acc) − V²/(2a_dec))/V.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestToRest {
    pub distance: f64,
    pub accel: f64,
    pub decel: f64,
    /// Duration of the acceleration phase t₁ [s].
    pub t_accel: f64,
    /// Duration of the coast phase (0 for bang-bang) [s].
    pub t_coast: f64,
    /// Duration of the deceleration phase t₂ [s].
    pub t_decel: f64,
    /// Peak speed [unit/s].
    pub v_peak: f64,
}

impl RestToRest {
    /// The minimum-time motion; `None` unless D ≥ 0, both accelerations > 0 and
    /// v_max (when given) > 0, all finite, and every phase duration and the peak speed
    /// come out finite (no overflow or underflow to a zero rate in f64).
    pub fn new(distance: f64, accel: f64, decel: f64, v_max: Option<f64>) -> Option<Self> {
        let positive = |x: f64| x > 0.0 && x.is_finite();
        if !(distance >= 0.0 && distance.is_finite() && positive(accel) && positive(decel))
            || v_max.is_some_and(|v| !positive(v))
        {
            return None;
        }
        let r = Self::phases(distance, accel, decel, v_max);
        let finite = [r.t_accel, r.t_coast, r.t_decel, r.v_peak, r.total()]
            .iter()
            .all(|x| x.is_finite() && *x >= 0.0);
        // A positive distance in zero time means a rate underflowed.
        (finite && (distance == 0.0 || r.total() > 0.0)).then_some(r)
    }

    /// Bang-bang, or bang-coast-bang when the bang-bang peak speed exceeds v_max.
    fn phases(distance: f64, accel: f64, decel: f64, v_max: Option<f64>) -> Self {
        // t₁ = √(2D a_dec/(a_acc (a_acc + a_dec))); the factored form when a product
        // would overflow.
        let (num, den) = (2.0 * distance * decel, accel * (accel + decel));
        let t1 = if num.is_finite() && den.is_finite() {
            (num / den).sqrt()
        } else {
            (2.0 * distance / accel).sqrt() * (1.0 / (1.0 + accel / decel)).sqrt()
        };
        let v = accel * t1;
        match v_max {
            Some(vm) if v > vm => RestToRest {
                distance,
                accel,
                decel,
                t_accel: vm / accel,
                t_coast: ((distance - vm * vm / (2.0 * accel) - vm * vm / (2.0 * decel)) / vm)
                    .max(0.0),
                t_decel: vm / decel,
                v_peak: vm,
            },
            _ => RestToRest {
                distance,
                accel,
                decel,
                t_accel: t1,
                t_coast: 0.0,
                t_decel: v / decel,
                v_peak: v,
            },
        }
    }

    /// Total time T = t₁ + t_coast + t₂ [s].
    pub fn total(&self) -> f64 {
        self.t_accel + self.t_coast + self.t_decel
    }

    /// The switching instants: end of acceleration, and start of deceleration [s].
    pub fn switches(&self) -> (f64, f64) {
        (self.t_accel, self.t_accel + self.t_coast)
    }

    /// Which phase t lies in: 0 accelerate, 1 coast, 2 decelerate.
    pub fn phase(&self, t: f64) -> usize {
        let (a, b) = self.switches();
        if t < a {
            0
        } else if t < b {
            1
        } else {
            2
        }
    }

    /// Position, velocity and acceleration at t ∈ [0, T].
    pub fn at(&self, t: f64) -> Timing {
        let (t1, _) = self.switches();
        let total = self.total();
        // max/min, not clamp: clamp panics on a NaN bound.
        let t = t.max(0.0).min(total);
        match self.phase(t) {
            0 => Timing {
                s: 0.5 * self.accel * t * t,
                ds: self.accel * t,
                dds: self.accel,
            },
            1 => Timing {
                s: 0.5 * self.accel * t1 * t1 + self.v_peak * (t - t1),
                ds: self.v_peak,
                dds: 0.0,
            },
            _ => {
                let r = total - t;
                Timing {
                    s: self.distance - 0.5 * self.decel * r * r,
                    ds: self.decel * r,
                    dds: -self.decel,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SHAPES: [Shape; 7] = [
        Shape::Cubic,
        Shape::Quintic,
        Shape::BangBang,
        Shape::Trapezoidal { fraction: 0.25 },
        Shape::Trapezoidal { fraction: 0.5 },
        Shape::Harmonic,
        Shape::Cycloidal,
    ];

    #[test]
    fn shapes_are_rest_to_rest_and_continuous() {
        for sh in SHAPES {
            let a = sh.eval(0.0);
            let b = sh.eval(1.0);
            assert!(a.s.abs() < 1e-15 && a.ds.abs() < 1e-15, "{sh:?}");
            assert!((b.s - 1.0).abs() < 1e-15 && b.ds.abs() < 1e-15, "{sh:?}");
            // σ and σ' continuous across pieces.
            let p = sh.pieces();
            for (k, piece) in p.iter().enumerate().skip(1) {
                let l = sh.eval_piece(k - 1, piece.0);
                let r = sh.eval_piece(k, piece.0);
                assert!(
                    (l.s - r.s).abs() < 1e-14 && (l.ds - r.ds).abs() < 1e-13,
                    "{sh:?}"
                );
            }
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let h = 1e-6;
        for sh in SHAPES {
            for &t in &[0.1, 0.3, 0.55, 0.8, 0.95] {
                let (m, c, p) = (sh.eval(t - h), sh.eval(t), sh.eval(t + h));
                // Tolerances: central differences, O(h²) truncation and O(ε/h) rounding.
                assert!(((p.s - m.s) / (2.0 * h) - c.ds).abs() < 1e-7, "{sh:?} {t}");
                assert!(
                    ((p.ds - m.ds) / (2.0 * h) - c.dds).abs() < 1e-6,
                    "{sh:?} {t}"
                );
            }
        }
    }

    #[test]
    fn cubic_acceleration_at_start_is_six() {
        // See: Robotics 2, 13 Feb 2023, Ex. 2: θ̈_d(0) = 6π/T² for Δ = π.
        assert_eq!(Shape::Cubic.eval(0.0).dds, 6.0);
        assert_eq!(Shape::BangBang.eval(0.0).dds, 4.0);
    }

    #[test]
    fn trigonometric_shapes_have_their_boundary_accelerations() {
        use std::f64::consts::PI;
        // Harmonic: q̈(0) = (Δ/2)(π/T)², so σ''(0) = π²/2 and σ''(1) = −π²/2.
        // See: Robotics 2, 19 Sep 2024, Ex. 5: τ1(0) = (a1 + m2 k²) b π²/T², Δ = 2b.
        assert!((Shape::Harmonic.eval(0.0).dds - PI * PI / 2.0).abs() < 1e-15);
        assert!((Shape::Harmonic.eval(1.0).dds + PI * PI / 2.0).abs() < 1e-14);
        assert!((Shape::Harmonic.eval(0.5).ds - PI / 2.0).abs() < 1e-15);
        // Cycloidal: zero boundary acceleration, peak 2π at τ = ¼, peak speed 2 at ½.
        let c = Shape::Cycloidal;
        assert!(c.eval(0.0).dds.abs() < 1e-15 && c.eval(1.0).dds.abs() < 1e-14);
        assert!((c.eval(0.25).dds - 2.0 * PI).abs() < 1e-14);
        assert!((c.eval(0.5).ds - 2.0).abs() < 1e-15);
    }

    #[test]
    fn bang_bang_matches_the_double_integrator_formula() {
        // Symmetric: T = 2√(D/A).
        let r = RestToRest::new(2.0, 3.0, 3.0, None).unwrap();
        assert!((r.total() - 2.0 * (2.0f64 / 3.0).sqrt()).abs() < 1e-14);
        // Asymmetric: the position reaches D with zero speed at T.
        let r = RestToRest::new(1.0, 10.19, 29.81, None).unwrap();
        let end = r.at(r.total());
        assert!((end.s - 1.0).abs() < 1e-12 && end.ds == 0.0);
        let l = r.at(r.t_accel - 1e-12);
        let rr = r.at(r.t_accel + 1e-12);
        assert!((l.ds - rr.ds).abs() < 1e-9);
        // See: Robotics 2, 21 Oct 2022, Ex. 1.6: T = 0.5132 s, switch at 0.3825 s.
        assert!((r.total() - 0.5132).abs() < 1e-4);
        assert!((r.t_accel - 0.3825).abs() < 1e-4);
    }

    #[test]
    fn velocity_bound_gives_a_coast() {
        let r = RestToRest::new(1.0, 4.0, 4.0, Some(1.0)).unwrap();
        assert!((r.t_accel - 0.25).abs() < 1e-15);
        assert!((r.t_coast - 0.75).abs() < 1e-15);
        assert!((r.total() - 1.25).abs() < 1e-15);
        let mid = r.at(0.6);
        assert_eq!(mid.ds, 1.0);
        assert!(RestToRest::new(1.0, 0.0, 1.0, None).is_none());
    }

    #[test]
    fn rate_bounds_intersect_and_remember_the_binding_bound() {
        let mut r = RateBounds::unbounded();
        r.meet(-3.0, 5.0, 0);
        r.meet(4.0, -1.0, 1); // either order
        r.meet(-10.0, 10.0, 2);
        assert_eq!((r.lo, r.hi, r.lo_by, r.hi_by), (-1.0, 4.0, 1, 1));
        r.meet(-2.0, 3.5, 3);
        assert_eq!((r.lo, r.hi, r.lo_by, r.hi_by), (-1.0, 3.5, 1, 3));
    }

    #[test]
    fn rates_beyond_f64_are_refused_not_panicked_on() {
        // Regression (issue 10, item 13): an infinite rate gave a NaN total and
        // `at` panicked in f64::clamp.
        let inf = f64::INFINITY;
        for (d, a, b, v) in [
            (1.0, inf, 1.0, None),
            (1.0, 1.0, inf, None),
            (inf, 1.0, 1.0, None),
            (f64::NAN, 1.0, 1.0, None),
            (1.0, f64::NAN, 1.0, None),
            (1.0, 1.0, 1.0, Some(inf)),
            (1.0, 1.0, 1.0, Some(f64::NAN)),
            // Finite data whose phases overflow: t_coast = D/v_max = 1e308/1e-300.
            (1e308, 1.0, 1.0, Some(1e-300)),
        ] {
            assert!(RestToRest::new(d, a, b, v).is_none(), "{d} {a} {b} {v:?}");
        }
        // Large but representable rates: the factored formula keeps t₁ exact.
        let r = RestToRest::new(1.0, 1e200, 1e200, None).unwrap();
        assert!((r.total() - 2e-100).abs() < 1e-114, "{}", r.total());
        let end = r.at(r.total());
        assert!((end.s - 1.0).abs() < 1e-12);
    }
}
