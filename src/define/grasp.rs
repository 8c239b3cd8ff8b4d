//! The grasp structure of N contacts on one object (issue 18, cooperative manipulation):
//! `grasp(P)`, `grasp(P, 'rigid')`, and the two uses the course makes of it,
//! `internal_forces(G)` and `load_share(G, w[, W])`.
//!
//! With the contact points r_i (the columns of P, in the object frame relative to the
//! point where the object wrench w = (f; m) is taken) and the contact forces stacked as
//! f = (f_1; …; f_N), the net wrench is w = G f = Σ_i (f_i; r_i × f_i (+ μ_i)):
//! - spatial point contact: G_i = [I₃; [r_i]×] (6×3); rigid grip (f_i; μ_i): G_i =
//!   [I₃, 0; [r_i]×, I₃] (6×6);
//! - planar point contact (f_x, f_y): G_i = [1, 0; 0, 1; −r_y, r_x] (3×2); rigid grip
//!   (f_x, f_y, μ_z): G_i = [1, 0, 0; 0, 1, 0; −r_y, r_x, 1] (3×3).
//!
//! Internal forces are those with G f = 0, the null space of G (`null(G)`); the load
//! sharing of a wrench w is the distribution of least weighted effort fᵀ W f among all
//! f with G f = w, f = W⁻¹ Gᵀ (G W⁻¹ Gᵀ)⁻¹ w (`pinv(G, W)*w`; W = I: `pinv(G)*w`). G is
//! built as a matrix of the entries of P (exact where P is); the other two rewrite into
//! `null` and `pinv`.

use super::beyond::{bin, call};
use super::error::{Dims, Fail};
use super::syntax::{AstKind, BinOp, SyntaxTree};

/// One entry of G: a constant, or ± the entry (i, j) of P (0-based).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GraspEntry {
    Zero,
    One,
    P(usize, usize),
    MinusP(usize, usize),
}

/// The kind of contact named by the option of `grasp(P, kind)`.
pub fn rigid(option: Option<&SyntaxTree>) -> Result<bool, Fail> {
    match option.map(|a| (&a.kind, a.pos)) {
        None => Ok(false),
        Some((AstKind::Str(s), _)) if s == "point" => Ok(false),
        Some((AstKind::Str(s), _)) if s == "rigid" => Ok(true),
        Some((_, pos)) => Err(Fail::new(
            pos,
            "grasp(P, kind): kind is 'point' (forces only, the default) or 'rigid' (forces and moments)",
        )),
    }
}

/// The rows of G for the contacts at the columns of a P of shape `p` (2×N planar, 3×N
/// spatial), entry by entry.
pub fn layout(p: Dims, rigid: bool, pos: usize) -> Result<Vec<Vec<GraspEntry>>, Fail> {
    let Some((d, n)) = p.known().filter(|(d, _)| *d == 2 || *d == 3) else {
        return Err(Fail::shapes(
            pos,
            format!(
                "grasp(P): P holds the contact points as columns, 2×N (planar) or 3×N (spatial) of a known size, not {p}"
            ),
            &[p],
        ));
    };
    use GraspEntry::{MinusP as M, One, Zero, P};
    // The moment rows of one contact at r_j: [r]× (spatial) or [−r_y, r_x] (planar).
    let moment = |j: usize| -> Vec<Vec<GraspEntry>> {
        if d == 2 {
            vec![vec![M(1, j), P(0, j)]]
        } else {
            vec![
                vec![Zero, M(2, j), P(1, j)],
                vec![P(2, j), Zero, M(0, j)],
                vec![M(1, j), P(0, j), Zero],
            ]
        }
    };
    let m = if d == 2 { 1 } else { 3 };
    let per = if rigid { d + m } else { d };
    let mut rows: Vec<Vec<GraspEntry>> = vec![Vec::with_capacity(n * per); d + m];
    for j in 0..n {
        let mo = moment(j);
        for (i, row) in rows.iter_mut().enumerate() {
            // Force rows: [I, 0]; moment rows: [moment, I].
            row.extend((0..per).map(|c| match (i < d, c < d) {
                (true, true) | (false, false) if i == c => One,
                (false, true) => mo[i - d][c],
                _ => Zero,
            }));
        }
    }
    Ok(rows)
}

/// `internal_forces(G)` → `null(G)`; `load_share(G, w)` → `pinv(G)*w`;
/// `load_share(G, w, W)` → `pinv(G, W)*w`.
pub fn rewrite(f: &str, args: &[SyntaxTree], pos: usize) -> SyntaxTree {
    if f == "internal_forces" {
        return call(pos, "null", vec![args[0].clone()]);
    }
    let mut p = vec![args[0].clone()];
    p.extend(args.get(2).cloned());
    bin(BinOp::Mul, call(pos, "pinv", p), args[1].clone())
}

#[cfg(test)]
mod tests {
    //! G against its definition (the net wrench of given contact forces, summed by hand),
    //! internal forces of zero net wrench, and the load sharing against the closed form of
    //! min fᵀWf subject to G f = w (its KKT system solved by nalgebra).
    use nalgebra::{DMatrix, DVector, Vector3};

    use super::super::nsolve::tests::run;
    use super::super::Evaluation;

    fn matrix(e: &Evaluation) -> DMatrix<f64> {
        e.numbers().expect("numbers").clone()
    }

    const P3: [[f64; 3]; 3] = [[0.3, -0.1, 0.2], [-0.2, 0.25, 0.0], [0.05, 0.1, -0.3]];

    /// P3 as a literal: row i holds coordinate i of the three contacts.
    fn points() -> String {
        let row = |r: &[f64; 3]| r.map(|x| x.to_string()).join(", ");
        format!("[{}; {}; {}]", row(&P3[0]), row(&P3[1]), row(&P3[2]))
    }

    #[test]
    fn spatial_g_times_forces_is_the_sum_of_forces_and_moments() {
        let f = [[1.0, -2.0, 0.5], [0.3, 0.7, -1.1], [-0.4, 0.2, 2.0]];
        let mu = [[0.1, 0.0, -0.2], [0.0, 0.3, 0.1], [0.2, -0.1, 0.0]];
        let point_f: Vec<f64> = f.iter().flatten().copied().collect();
        let rigid_f: Vec<f64> = (0..3)
            .flat_map(|i| f[i].iter().chain(&mu[i]).copied())
            .collect();
        let out = run(&[
            ("G", &format!("grasp({})", points())),
            ("Gr", &format!("grasp({}, 'rigid')", points())),
        ])
        .unwrap();
        let (g, gr) = (matrix(&out[0]), matrix(&out[1]));
        assert_eq!((g.shape(), gr.shape()), ((6, 9), (6, 18)));
        let (mut fs, mut ms, mut mr) = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        for i in 0..3 {
            let r = Vector3::new(P3[0][i], P3[1][i], P3[2][i]);
            let fi = Vector3::from_row_slice(&f[i]);
            fs += fi;
            ms += r.cross(&fi);
            mr += r.cross(&fi) + Vector3::from_row_slice(&mu[i]);
        }
        let w = &g * DVector::from_vec(point_f);
        let wr = &gr * DVector::from_vec(rigid_f);
        for k in 0..3 {
            assert!(
                (w[k] - fs[k]).abs() <= 1e-14 && (w[k + 3] - ms[k]).abs() <= 1e-14,
                "{w}"
            );
            assert!(
                (wr[k] - fs[k]).abs() <= 1e-14 && (wr[k + 3] - mr[k]).abs() <= 1e-14,
                "{wr}"
            );
        }
    }

    #[test]
    fn internal_forces_have_zero_net_wrench_and_the_expected_dimension() {
        let out = run(&[
            ("G", &format!("grasp({})", points())),
            ("N", "internal_forces(G)"),
            ("GN", "G*internal_forces(G)"),
            ("Np", "internal_forces(grasp([0.5, -0.5; 0, 0]))"),
        ])
        .unwrap();
        // 3 point contacts in space: 9 − 6 = 3 internal forces; planar 2 contacts: 4 − 3 = 1.
        assert_eq!((out[1].cols, out[3].cols), (3, 1));
        assert!(matrix(&out[2]).amax() <= 1e-12, "{}", matrix(&out[2]));
        let squeeze = matrix(&out[3]);
        // The planar pair: equal and opposite forces along the line through the contacts.
        assert!(squeeze[(1, 0)].abs() <= 1e-12 && squeeze[(3, 0)].abs() <= 1e-12);
        assert!((squeeze[(0, 0)] + squeeze[(2, 0)]).abs() <= 1e-12 && squeeze[(0, 0)] != 0.0);
    }

    #[test]
    fn load_share_is_the_least_weighted_effort_distribution() {
        let w = [0.5, -1.0, 9.81, 0.1, 0.2, -0.05];
        let wdiag = [1.0, 2.0, 1.0, 3.0, 1.0, 0.5, 1.0, 1.0, 4.0];
        let list = |v: &[f64]| v.iter().map(f64::to_string).collect::<Vec<_>>().join("; ");
        let out = run(&[
            ("G", &format!("grasp({})", points())),
            (
                "f",
                &format!("load_share(G, [{}], diag([{}]))", list(&w), list(&wdiag)),
            ),
            ("f1", &format!("load_share(G, [{}])", list(&w))),
        ])
        .unwrap();
        let g = matrix(&out[0]);
        // KKT of min fᵀWf/2 s.t. G f = w: [W, Gᵀ; G, 0] (f, ν) = (0, w).
        for (k, weights) in [(1, wdiag.to_vec()), (2, vec![1.0; 9])] {
            let mut kkt = DMatrix::zeros(15, 15);
            for i in 0..9 {
                kkt[(i, i)] = weights[i];
            }
            kkt.view_mut((0, 9), (9, 6)).copy_from(&g.transpose());
            kkt.view_mut((9, 0), (6, 9)).copy_from(&g);
            let mut rhs = DVector::zeros(15);
            rhs.rows_mut(9, 6).copy_from_slice(&w);
            let x = kkt.lu().solve(&rhs).unwrap();
            let f = matrix(&out[k]);
            for i in 0..9 {
                assert!((f[(i, 0)] - x[i]).abs() <= 1e-10, "{k}: {f} vs {x}");
            }
        }
    }

    #[test]
    fn bad_points_and_kinds_are_errors_naming_the_fix() {
        let m = run(&[("G", "grasp([1, 2, 3, 4])")])
            .unwrap_err()
            .to_string();
        assert!(
            m.contains("2×N (planar) or 3×N (spatial)") && m.contains("1×4"),
            "{m}"
        );
        let m = run(&[("G", "grasp([1; 2], 'soft')")])
            .unwrap_err()
            .to_string();
        assert!(m.contains("'point'") && m.contains("'rigid'"), "{m}");
    }
}
