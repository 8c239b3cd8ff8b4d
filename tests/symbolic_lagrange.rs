//! The symbolic core on its intended workload: M(q), c(q, q̇), g(q) of a planar nR
//! chain by the textbook Lagrangian derivation, all parameters symbolic.
//!
//! T = ½ Σ_i (m_i |v_ci|² + I_i ω_i²), U = Σ_i m_i g0 y_ci,
//! M_ij = ∂²T/∂q̇_i∂q̇_j, c_i = Σ_jk ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_j q̇_k,
//! g_i = ∂U/∂q_i.

#![allow(clippy::needless_range_loop)] // index loops read as the textbook sums

use solve::symbolic::{parse_expr, to_text, Expr, Symbols, Var};
use std::time::Instant;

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
