//! The symbolic core on its intended workload: M(q), c(q, q̇), g(q) of a planar nR
//! chain by the textbook Lagrangian derivation, all parameters symbolic.
//!
//! T = ½ Σ_i (m_i |v_ci|² + I_i ω_i²), U = Σ_i m_i g0 y_ci,
//! M_ij = ∂²T/∂q̇_i∂q̇_j, c_i = Σ_jk ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_j q̇_k,
//! g_i = ∂U/∂q_i.

#![allow(clippy::needless_range_loop)] // index loops read as the textbook sums

use solve::algorithms::lagrange::{
    lagrange_on, lagrange_with, Energies, LinkKinematics, Model, Threads,
};
use solve::model::exact::{use_absolute_coordinates, SymChain};
use solve::problem::parse_str;
use solve::problem::robot::exact::sym_chain;
use solve::symbolic::{parse_expr, to_text, Budget, Expr, Symbols, Var};
use std::time::Instant;

mod dynamic_model_support;
use dynamic_model_support::Rng;

struct Dynamics {
    m: Vec<Vec<Expr>>,
    c: Vec<Expr>,
    g: Vec<Expr>,
}

fn planar(n: u16) -> Dynamics {
    let p = |s: String| Expr::param(&s);
    let half = Expr::ratio(1, 2);
    let (mut t, mut u) = (Expr::zero(), Expr::zero());
    for i in 1..=n {
        // Position of the centre of mass of link i: Σ_{j<i} a_j (c_1..j, s_1..j) + dc_i (...)
        let (mut x, mut y) = (Expr::zero(), Expr::zero());
        for j in 1..=i {
            let len = if j < i {
                p(format!("a{j}"))
            } else {
                p(format!("dc{i}"))
            };
            let k: Vec<(u16, i32)> = (1..=j).map(|l| (l, 1)).collect();
            x += &len * &Expr::cos(&k);
            y += &len * &Expr::sin(&k);
        }
        let (vx, vy) = (x.dt(), y.dt());
        let w = (1..=i).fold(Expr::zero(), |acc, l| acc + Expr::qd(l));
        let mi = p(format!("m{i}"));
        t += &half * &(&mi * &(&(&vx * &vx) + &(&vy * &vy)));
        t += &half * &(&p(format!("I{i}")) * &(&w * &w));
        u += &(&mi * &p("g0".into())) * &y;
    }
    let n = n as usize;
    let mut m = vec![vec![Expr::zero(); n]; n];
    for i in 0..n {
        let dti = t.diff(Var::qd(i as u16 + 1));
        for j in i..n {
            m[i][j] = dti.diff(Var::qd(j as u16 + 1));
            m[j][i] = m[i][j].clone();
        }
    }
    // ∂M_ij/∂q_k, once each.
    let dm: Vec<Vec<Vec<Expr>>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| (0..n).map(|k| m[i][j].diff(Var::q(k as u16 + 1))).collect())
                .collect()
        })
        .collect();
    let mut c = vec![Expr::zero(); n];
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let gamma = &(&(&dm[i][j][k] + &dm[i][k][j]) - &dm[j][k][i]) * &half;
                c[i] += &(&gamma * &Expr::qd(j as u16 + 1)) * &Expr::qd(k as u16 + 1);
            }
        }
    }
    let g = (0..n).map(|i| u.diff(Var::q(i as u16 + 1))).collect();
    Dynamics { m, c, g }
}

fn ex(s: &str) -> Expr {
    parse_expr(s, &Symbols::default()).unwrap()
}

// See: the textbook planar 2R model (Robotics 2, dynamic model of the 2R arm).
#[test]
fn planar_2r_matches_the_textbook() {
    let d = planar(2);
    assert_eq!(
        d.m[0][0],
        ex("I1 + I2 + m1*dc1^2 + m2*(a1^2 + dc2^2 + 2*a1*dc2*cos(q2))")
    );
    assert_eq!(d.m[0][1], ex("I2 + m2*(dc2^2 + a1*dc2*cos(q2))"));
    assert_eq!(d.m[1][1], ex("I2 + m2*dc2^2"));
    assert_eq!(d.c[0], ex("-m2*a1*dc2*sin(q2)*(qd2^2 + 2*qd1*qd2)"));
    assert_eq!(d.c[1], ex("m2*a1*dc2*sin(q2)*qd1^2"));
    assert_eq!(
        d.g[0],
        ex("g0*(m1*dc1*cos(q1) + m2*(a1*cos(q1) + dc2*cos(q1 + q2)))")
    );
    assert_eq!(d.g[1], ex("g0*m2*dc2*cos(q1 + q2)"));
    assert_eq!(
        to_text(&d.m[0][0]),
        "I1 + I2 + a1^2 m2 + dc1^2 m1 + dc2^2 m2 + 2 a1 dc2 m2 c2"
    );
}

/// Run with `cargo test --release --test symbolic_lagrange -- --ignored --nocapture`.
#[test]
#[ignore]
fn planar_6r_timing() {
    for n in [3u16, 4, 5, 6] {
        let t0 = Instant::now();
        let d = planar(n);
        let dt = t0.elapsed();
        let terms: usize = d.m.iter().flatten().map(Expr::len).sum::<usize>()
            + d.c.iter().map(Expr::len).sum::<usize>()
            + d.g.iter().map(Expr::len).sum::<usize>();
        println!(
            "planar {n}R: M, c, g in {:.1} ms ({terms} terms)",
            dt.as_secs_f64() * 1e3
        );
    }
    let d3 = planar(3);
    println!("3R m11 = {}", to_text(&d3.m[0][0]));
    println!("3R c1 = {}", to_text(&d3.c[0]));
    println!("3R g2 = {}", solve::symbolic::to_latex(&d3.g[1]));
    // Stress: the square of the full 6R mass-matrix trace and its derivatives.
    let d = planar(6);
    let tr = (0..6).fold(Expr::zero(), |acc, i| acc + d.m[i][i].clone());
    let t0 = Instant::now();
    let sq = &tr * &tr;
    let dsq: usize = (1..=6).map(|j| sq.diff(Var::q(j)).len()).sum();
    println!(
        "trace(M) ({} terms) squared: {} terms, 6 partials ({dsq} terms) in {:.1} ms",
        tr.len(),
        sq.len(),
        t0.elapsed().as_secs_f64() * 1e3
    );
}

/// A random exact robot of `n` joints: planar (relative or absolute coordinates) or
/// DH (standard or modified), R and P joints, exact constant angles (some with
/// irrational cosines), lengths, masses, centres of mass and inertias as symbols or
/// small rationals, sometimes a payload. Returns the problem text and whether to use
/// absolute coordinates.
fn random_exact_robot(n: usize, rng: &mut Rng) -> (String, bool) {
    let planar = rng.coin();
    let mut symbols = Vec::new();
    let mut value = |rng: &mut Rng, name: String| -> String {
        if rng.coin() {
            symbols.push(format!("{name} = \"a parameter\""));
            format!("\"{name}\"")
        } else {
            format!("\"{}/{}\"", 1 + rng.below(9), 1 + rng.below(4))
        }
    };
    let angles = ["0", "pi/2", "-pi/2", "pi/3", "pi/4", "-5*pi/6"];
    let mut links = Vec::new();
    for i in 1..=n {
        let joint = if rng.below(3) == 0 { "P" } else { "R" };
        let mass = value(rng, format!("m{i}"));
        let place = if planar {
            let length = value(rng, format!("l{i}"));
            let com = format!(
                "[{}, {}]",
                value(rng, format!("rx{i}")),
                value(rng, format!("ry{i}"))
            );
            let inertia = value(rng, format!("I{i}"));
            format!(
                "length = {length}, angle = \"{}\", com = {com}, inertia = {inertia}",
                rng.pick(&angles)
            )
        } else {
            let (a, d) = (value(rng, format!("a{i}")), value(rng, format!("d{i}")));
            let com = format!(
                "[{}, {}, {}]",
                value(rng, format!("rx{i}")),
                value(rng, format!("ry{i}")),
                value(rng, format!("rz{i}"))
            );
            let inertia = format!(
                "[{}, {}, {}]",
                value(rng, format!("Ixx{i}")),
                value(rng, format!("Iyy{i}")),
                value(rng, format!("Izz{i}"))
            );
            format!(
                "a = {a}, d = {d}, alpha = \"{}\", theta = \"{}\", com = {com}, inertia = {inertia}",
                rng.pick(&angles),
                rng.pick(&angles)
            )
        };
        let payload = if rng.below(4) == 0 {
            let at = if planar {
                "[\"1/2\", 0]"
            } else {
                "[0, \"1/2\", 0]"
            };
            format!(
                ", payload = {{ mass = {}, at = {at} }}",
                value(rng, format!("mp{i}"))
            )
        } else {
            String::new()
        };
        links.push(format!(
            "  {{ joint = \"{joint}\", mass = {mass}, {place}{payload} }},"
        ));
    }
    let (kind, gravity) = if planar {
        ("type = \"planar\"", "[0, \"-g0\"]")
    } else if rng.coin() {
        (
            "type = \"dh\"\nconvention = \"modified\"",
            "[0, 0, \"-g0\"]",
        )
    } else {
        ("type = \"dh\"", "[\"g0\", 0, 0]")
    };
    symbols.push("g0 = \"a parameter\"".into());
    let text = format!(
        "solver = \"dynamic_model\"\n[symbols]\n{}\n[robot]\n{kind}\ngravity = {gravity}\n\
         links = [\n{}\n]\n",
        symbols.join("\n"),
        links.join("\n")
    );
    (text, planar && rng.coin())
}

/// A [`random_exact_robot`] as an exact chain (in absolute coordinates when it says
/// so): its text, whether absolute, the chain.
fn random_exact_chain(n: usize, rng: &mut Rng) -> (String, bool, SymChain) {
    let (text, abs) = random_exact_robot(n, rng);
    let problem = parse_str("random.toml", &text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    let mut chain = sym_chain(&problem, problem.doc.robot.as_ref().unwrap())
        .unwrap_or_else(|e| panic!("{e}\n{text}"));
    if abs {
        use_absolute_coordinates(&mut chain);
    }
    (text, abs, chain)
}

/// The energies carried by the momentum (what the solvers use) give exactly the model
/// of the products of the velocities: T_i, U_i, M, c and g equal as expressions, on
/// random exact robots of 2 to 5 joints (R and P, planar in relative and absolute
/// coordinates, standard and modified DH, symbolic and rational data, payloads).
#[test]
fn the_energies_by_momentum_give_the_same_exact_model() {
    let mut rng = Rng(0x5eed_0014_de01_0001);
    let (mut absolute, mut prismatic) = (0, 0);
    for round in 0..24 {
        let n = 2 + round % 4;
        let (text, abs, chain) = random_exact_chain(n, &mut rng);
        absolute += abs as usize;
        prismatic += text.contains("\"P\"") as usize;
        let budget = || Budget::new("test", 50_000_000);
        let new = lagrange_with(&chain, &budget(), Energies::Momentum).unwrap();
        let old = lagrange_with(&chain, &budget(), Energies::Squares).unwrap();
        assert_eq!(new.kinetic, old.kinetic, "T, round {round}:\n{text}");
        assert_eq!(new.potential, old.potential, "U, round {round}:\n{text}");
        assert_eq!(new.m, old.m, "M, round {round}:\n{text}");
        assert_eq!(new.c, old.c, "c, round {round}:\n{text}");
        assert_eq!(new.g, old.g, "g, round {round}:\n{text}");
        assert!(
            new.m[n - 1][n - 1] != Expr::zero(),
            "round {round}: a model"
        );
    }
    assert!(
        absolute >= 3 && prismatic >= 8,
        "{absolute} absolute, {prismatic} with P"
    );
}

/// c computed from the Christoffel symbols as `Σ_j c_ijj q̇_j² + Σ_{j<k} 2 c_ijk q̇_j q̇_k`
/// (what the derivation does) equals `Σ_j S_ij q̇_j`
/// (the textbook route c = S q̇, in one sum), exactly and with floating-point data bit for bit,
/// on random robots of 2 to 5 joints (R and P, planar and DH, symbolic and rational
/// data, the same robots in floating point).
#[test]
fn c_from_the_christoffel_symbols_equals_s_times_the_rates() {
    let mut rng = Rng(0x5eed_0014_de0d_0002);
    for round in 0..24 {
        let n = 2 + round % 4;
        let (text, _, chain) = random_exact_chain(n, &mut rng);
        let float = chain.to_float();
        for chain in [chain, float] {
            let budget = Budget::new("test", 50_000_000);
            let model = lagrange_with(&chain, &budget, Energies::Momentum).unwrap();
            for i in 0..n {
                let rates = (0..n).map(|j| (&model.s[i][j], Var::qd(j as u16 + 1)));
                let by_s = Expr::sum_times_vars(rates);
                assert_eq!(model.c[i], by_s, "c[{i}], round {round}:\n{text}");
            }
            assert!(model.skew_symmetric(), "round {round}");
        }
    }
}

// --- the parallel route (issue 14) ----------------------------------------------------

/// `f` on a pool of two threads (whatever the machine), so that the parallel sections
/// really run side by side.
fn on_two_threads<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    pool.install(f)
}

/// Every part of two models equal as expressions (floating coefficients bit for bit:
/// `Number` compares the doubles, all finite and non-zero).
fn assert_same_model(a: &Model, b: &Model, what: &str) {
    assert_eq!(a.kinetic, b.kinetic, "T, {what}");
    assert_eq!(a.potential, b.potential, "U, {what}");
    assert_eq!(a.m, b.m, "M, {what}");
    assert_eq!(a.christoffel, b.christoffel, "Christoffel symbols, {what}");
    assert_eq!(a.s, b.s, "S, {what}");
    assert_eq!(a.c, b.c, "c, {what}");
    assert_eq!(a.g, b.g, "g, {what}");
    for (k, (la, lb)) in a.links.iter().zip(&b.links).enumerate() {
        let parts = |l: &LinkKinematics| {
            (
                l.p_c.clone(),
                l.v_c.clone(),
                l.p_o.clone(),
                l.omega.clone(),
                l.r.clone(),
            )
        };
        assert!(parts(la) == parts(lb), "link {k}, {what}");
    }
}

/// The derivation with its sections split across two threads gives the model of the
/// sequential route, Expr-equal (bit for bit in floating point), with the same spend of
/// the budget: random exact robots of 2 to 6 joints (R and P, planar and DH, symbolic
/// and rational data, payloads) and the same robots in floating point, by both energy
/// routes.
#[test]
fn the_parallel_route_gives_the_sequential_model() {
    let mut rng = Rng(0x5eed_0014_0a4a_0003);
    for round in 0..24 {
        let n = 2 + round % 5;
        let (text, _, chain) = random_exact_chain(n, &mut rng);
        let float = chain.to_float();
        for (chain, kind) in [(chain, "exact"), (float, "floating")] {
            let route = if round % 3 == 0 {
                Energies::Squares
            } else {
                Energies::Momentum
            };
            let (b1, b2) = (
                Budget::new("test", 50_000_000),
                Budget::new("test", 50_000_000),
            );
            let one = lagrange_on(&chain, &b1, route, Threads::One).unwrap();
            let all = on_two_threads(|| lagrange_on(&chain, &b2, route, Threads::All)).unwrap();
            let what = format!("{kind}, round {round}:\n{text}");
            assert_same_model(&one, &all, &what);
            assert_eq!(b1.spent(), b2.spent(), "spend, {what}");
            assert!(one.skew_symmetric(), "{what}");
        }
    }
}

/// The 6R Puma 560 with its data-sheet parameters (floating, thousands of terms per
/// entry): the parallel route's model equals the sequential one.
#[test]
fn the_parallel_route_gives_the_sequential_puma_560() {
    let text =
        std::fs::read_to_string("tests/fixtures/dynamic_model/puma560_data_sheet.toml").unwrap();
    let problem = parse_str("puma560.toml", &text).unwrap();
    let chain = sym_chain(&problem, problem.doc.robot.as_ref().unwrap())
        .unwrap()
        .to_float();
    let budget = || Budget::new("test", 50_000_000);
    let one = lagrange_on(&chain, &budget(), Energies::Momentum, Threads::One).unwrap();
    let all = on_two_threads(|| lagrange_on(&chain, &budget(), Energies::Momentum, Threads::All))
        .unwrap();
    assert!(
        one.m[0][0].len() > 50,
        "a large model: {} terms",
        one.m[0][0].len()
    );
    assert_same_model(&one, &all, "Puma 560");
}

/// Whether a derivation runs out of its budget does not depend on the threads: on
/// robots whose whole derivation spends S units, limits from S/20 to S − 1 fail on
/// both routes with the same message (the place is set before each parallel section),
/// and the limit S passes on both.
#[test]
fn the_budget_decides_alike_on_one_thread_and_on_two() {
    let mut rng = Rng(0x5eed_0014_b0d6_0004);
    for round in 0..6 {
        let (text, _, chain) = random_exact_chain(4 + round % 3, &mut rng);
        let total = Budget::new("test", u64::MAX);
        lagrange_on(&chain, &total, Energies::Momentum, Threads::One).unwrap();
        let s = total.spent();
        for limit in [s / 20, s / 5, s / 2, s - s / 10, s - 1, s] {
            let run = |threads| {
                let budget = Budget::new("Lagrangian derivation", limit);
                let r = lagrange_on(&chain, &budget, Energies::Momentum, threads);
                r.map(|_| ()).map_err(|e| (e.message, e.over_budget))
            };
            let one = run(Threads::One);
            let all = on_two_threads(|| run(Threads::All));
            assert_eq!(one, all, "limit {limit} of {s}, round {round}:\n{text}");
            assert_eq!(
                one.is_ok(),
                limit >= s,
                "limit {limit} of {s}, round {round}"
            );
        }
    }
}
