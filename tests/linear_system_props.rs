//! Cross-checks of the `linear_system` analysis against independent numerics: Routh
//! conditions against the roots of the characteristic polynomial at random values on
//! both sides of each boundary, exact equilibria against a numeric linear solve, and the
//! Lyapunov identity on systems other than the shipped ones.

use nalgebra::{DMatrix, DVector};
use solve::problem::parse_str;
use solve::solvers::linear_system::compute::{analysis, closed_loop as model, numeric};
use solve::solvers::linear_system::input;
use solve::symbolic::expr::{Expr, Var};
use solve::symbolic::sign::Assumptions;
use solve::symbolic::Number;

/// Deterministic uniform numbers in [lo, hi).
struct Rng(u64);
impl Rng {
    fn next(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        lo + (hi - lo) * ((self.0 % 1_000_000) as f64 / 1_000_000.0)
    }
}

/// Rational instance value with three decimals (exact in the symbolic core).
fn num(x: f64) -> Number {
    Number::ratio((x * 1000.0).round() as i64, 1000)
}

/// Largest real part of the roots of Σ c_k s^k (companion matrix eigenvalues).
fn max_real_root(c: &[f64]) -> f64 {
    let n = c.len() - 1;
    let mut a = DMatrix::zeros(n, n);
    for j in 0..n {
        a[(0, j)] = -c[n - 1 - j] / c[n];
    }
    for i in 1..n {
        a[(i, i - 1)] = 1.0;
    }
    a.complex_eigenvalues()
        .iter()
        .map(|z| z.re)
        .fold(f64::NEG_INFINITY, f64::max)
}

fn load(text: &str) -> (solve::problem::Problem, Vec<String>) {
    let p = parse_str("t.toml", text).unwrap();
    let free = p.free_symbols();
    (p, free)
}

const FEB2021: &str = include_str!("../problems/feb2021_ex4.toml");
const JUL2010: &str = include_str!("../problems/jul2010_ex1.toml");

fn build(
    p: &solve::problem::Problem,
) -> (
    model::MechanicalSystem,
    Vec<model::ActuatorLaw>,
    model::Loop,
    Assumptions,
) {
    let rd = input::Reader::new(p).unwrap();
    let plant = input::plant(&rd, p.doc.system.as_ref().unwrap()).unwrap();
    let laws = input::laws(&rd, &plant, p.doc.control.as_deref().unwrap()).unwrap();
    let lp = model::close(&plant, &laws);
    (plant, laws, lp, rd.assumptions.clone())
}

/// Conditions hold ⇔ every root has Re < 0, with K_I taken at (1 ± δ) times its
/// boundary (1 + K_P)(b_r + b_s)/m_r and just above/below 0.
#[test]
fn feb2021_routh_conditions_match_the_roots_on_both_sides_of_each_boundary() {
    let (p, _) = load(FEB2021);
    let (_, _, lp, asm) = build(&p);
    let (_, coeffs) = analysis::characteristic(&lp).unwrap();
    let r = analysis::routh_analysis(&coeffs, &asm).unwrap();
    assert_eq!(r.conditions.len(), 2);
    let mut rng = Rng(0x1234_5678_9abc_def1);
    for case in 0..64 {
        let (m_r, b_r, b_s, k_s) = (
            rng.next(0.5, 5.0),
            rng.next(0.1, 4.0),
            rng.next(0.1, 4.0),
            rng.next(10.0, 2000.0),
        );
        let k_p = rng.next(-0.5, 3.0);
        let boundary = (1.0 + k_p) * (b_r + b_s) / m_r;
        let k_i = match case % 4 {
            0 => boundary * 0.9,
            1 => boundary * 1.1,
            2 => -0.05 * boundary.abs(),
            _ => rng.next(0.0, 2.0) * boundary.abs(),
        };
        let mut inst = model::Instance::new();
        for (n, v) in [
            ("m_r", m_r),
            ("b_r", b_r),
            ("b_s", b_s),
            ("k_s", k_s),
            ("K_P", k_p),
            ("K_I", k_i),
            ("F_d", 1.0),
        ] {
            inst.insert(Var::param(n), num(v));
        }
        let hold = r.conditions.iter().all(|c| {
            let l = c.lhs();
            model::at(&l.num, &inst).unwrap() / model::at(&l.den, &inst).unwrap() > 0.0
        });
        let c: Vec<f64> = coeffs
            .iter()
            .map(|e| model::at(e, &inst).unwrap())
            .collect();
        let re = max_real_root(&c);
        assert!(re.abs() > 1e-9, "case {case}: a root on the axis");
        assert_eq!(
            hold,
            re < 0.0,
            "case {case}: K_P = {k_p}, K_I = {k_i}, max Re = {re}"
        );
    }
}

/// The same on the 4th-order two-mass contact loop, whose condition is large: random
/// k_f across the unstable interval of the archive's counterexample.
#[test]
fn two_mass_routh_condition_matches_the_roots() {
    let (p, _) = load(JUL2010);
    let (_, _, lp, asm) = build(&p);
    let (_, coeffs) = analysis::characteristic(&lp).unwrap();
    let r = analysis::routh_analysis(&coeffs, &asm).unwrap();
    let mut rng = Rng(0x0bad_cafe_f00d_1234);
    let mut seen = [false, false];
    for case in 0..64 {
        let mut inst = model::Instance::new();
        let k_f = if case % 2 == 0 {
            rng.next(0.0, 80.0)
        } else {
            rng.next(0.0, 3.0)
        };
        for (n, v) in [
            ("m_r", rng.next(1.0, 8.0)),
            ("m_w", rng.next(0.5, 4.0)),
            ("b_r", rng.next(0.1, 2.0)),
            ("b_w", rng.next(0.05, 1.0)),
            ("b_s", rng.next(1.0, 10.0)),
            ("k_s", rng.next(200.0, 1500.0)),
            ("k_w", rng.next(200.0, 1000.0)),
            ("k_f", k_f),
            ("F_d", 1.0),
        ] {
            inst.insert(Var::param(n), num(v));
        }
        let hold = r.conditions.iter().all(|c| {
            let l = c.lhs();
            model::at(&l.num, &inst).unwrap() / model::at(&l.den, &inst).unwrap() > 0.0
        });
        let c: Vec<f64> = coeffs
            .iter()
            .map(|e| model::at(e, &inst).unwrap())
            .collect();
        let re = max_real_root(&c);
        if re.abs() < 1e-9 {
            continue;
        }
        seen[usize::from(re < 0.0)] = true;
        assert_eq!(hold, re < 0.0, "case {case}: max Re = {re}");
    }
    assert!(
        seen[0] && seen[1],
        "both stable and unstable instances were drawn"
    );
}

/// q̄ from Cramer's rule against nalgebra's LU solve of K̄ q = b at random values.
#[test]
fn exact_equilibrium_matches_a_numeric_solve() {
    let text = r#"
solver = "linear_system"
[symbols]
m1 = "m1"
m2 = "m2"
m3 = "m3"
k1 = "k1"
k2 = "k2"
k3 = "k3"
kp1 = "kp1"
kp3 = "kp3"
r1 = "r1"
r3 = "r3"
g = "g"
[system]
bodies = [{ name = "a", mass = "m1" }, { name = "b", mass = "m2" }, { name = "c", mass = "m3" }]
springs = [
  { between = ["a", "b"], stiffness = "k1" },
  { between = ["b", "c"], stiffness = "k2" },
  { between = ["c", "ground"], stiffness = "k3" },
]
dampers = [{ between = ["a", "ground"], damping = "m1" }]
forces = [{ body = "b", force = "-m2*g" }]
sensors = [{ name = "ya", position = "a" }, { name = "yc", position = "c" }]
[[control]]
actuator = "a"
law = "P"
measurement = "ya"
reference = "r1"
kp = "kp1"
[[control]]
actuator = "c"
law = "P"
measurement = "yc"
reference = "r3"
kp = "kp3"
"#;
    let (p, free) = load(text);
    let (_, _, lp, _) = build(&p);
    let eq = analysis::equilibrium(&lp).unwrap();
    let mut rng = Rng(42);
    for _ in 0..64 {
        let inst: model::Instance = free
            .iter()
            .map(|n| (Var::param(n), num(rng.next(0.2, 5.0))))
            .collect();
        let k = DMatrix::from_fn(3, 3, |i, j| model::at(&lp.k[i][j], &inst).unwrap());
        let b = DVector::from_fn(3, |i, _| {
            model::at(&lp.b[i].num, &inst).unwrap() / model::at(&lp.b[i].den, &inst).unwrap()
        });
        let x = k.lu().solve(&b).unwrap();
        for i in 0..3 {
            let q =
                model::at(&eq.q[i].num, &inst).unwrap() / model::at(&eq.q[i].den, &inst).unwrap();
            assert!(
                (q - x[i]).abs() <= 1e-9 * (1.0 + x[i].abs()),
                "{q} vs {}",
                x[i]
            );
        }
    }
}

/// V̇ = −q̇ᵀ D̄ q̇ exactly for the three-mass chain under P control (16.10.28-ex2), and the
/// RK4 response converges to the exact equilibrium q1 = q2 = q3 = q_d.
#[test]
fn lyapunov_identity_and_simulation_on_a_three_mass_chain() {
    let text = r#"
solver = "linear_system"
[symbols]
m1 = { description = "m1", positive = true }
m2 = { description = "m2", positive = true }
m3 = { description = "m3", positive = true }
k1 = { description = "k1", positive = true }
k2 = { description = "k2", positive = true }
d = { description = "friction", positive = true }
k_p = { description = "gain", positive = true }
q_d = "target"
[system]
bodies = [{ name = "q1", mass = "m1" }, { name = "q2", mass = "m2" }, { name = "q3", mass = "m3" }]
springs = [{ between = ["q1", "q2"], stiffness = "k1" }, { between = ["q2", "q3"], stiffness = "k2" }]
dampers = [
  { between = ["q1", "ground"], damping = "d" },
  { between = ["q2", "ground"], damping = "d" },
  { between = ["q3", "ground"], damping = "d" },
]
sensors = [{ name = "y1", position = "q1" }]
[[control]]
actuator = "q1"
law = "P"
measurement = "y1"
reference = "q_d"
kp = "k_p"
"#;
    let (p, free) = load(text);
    let (plant, laws, lp, asm) = build(&p);
    // See: 16.10.28-ex2, the equilibrium q1 = q2 = q3 = q_d and V̇ = −d‖q̇‖².
    let eq = analysis::equilibrium(&lp).unwrap();
    let qd = solve::symbolic::RatFun::from(Expr::param("q_d"));
    assert!(eq.q.iter().all(|q| q.equals(&qd)));
    let ly = analysis::lyapunov(&plant, &laws, &lp).unwrap();
    assert!(ly.verified && ly.gradient_ok && ly.physical);
    assert_eq!(
        analysis::definiteness(&lp.k, &asm).unwrap(),
        analysis::Definiteness::PositiveDefinite
    );
    let inst: model::Instance = free
        .iter()
        .map(|n| (Var::param(n), num(if n == "q_d" { 0.7 } else { 2.0 })))
        .collect();
    let ss = numeric::state_space(&lp, &inst).unwrap().unwrap();
    let r = numeric::simulate(&ss, 60.0, 5e-3, 1e6);
    assert!(r.diverged.is_none());
    let last = r.x.last().unwrap();
    for i in 0..3 {
        assert!((last[i] - 0.7).abs() < 1e-6, "q{} = {}", i + 1, last[i]);
    }
}
