//! Small dense linear programs: the maximum of cᵀx over the polyhedron {x : A x ≤ b}
//! (x free), or whether that polyhedron is empty.
//!
//! Two-phase simplex on the standard form x = x⁺ − x⁻, A x⁺ − A x⁻ + s = b,
//! (x⁺, x⁻, s) ≥ 0, with an artificial variable on every row whose b_i < 0 (phase 1
//! minimises their sum: a positive minimum means no x satisfies A x ≤ b). Bland's rule
//! (the lowest index enters; ties in the ratio test leave by the lowest basic index)
//! cannot cycle, and a pivot budget bounds the work anyway. Every row of [A | b] is
//! divided by its largest magnitude first (the polyhedron is the same), so the
//! tolerances below are relative to each row's scale. The optimum found is a vertex
//! of the optimal face where the polyhedron has vertices. Every answer is checked
//! against A x ≤ b itself (within [`ACCURACY`] of each row's scale): a violated row is an
//! error, not a wrong point.

use nalgebra::{DMatrix, DVector};

/// At most this many constraints and variables.
pub const MAX_ROWS: usize = 1000;
pub const MAX_VARS: usize = 200;

/// A reduced cost or a scaled residual this small counts as 0.
const EPS: f64 = 1e-11;
/// The largest violation of a scaled row accepted at an answer.
pub const ACCURACY: f64 = 1e-7;
/// Phase 1 minima above this (the rows are scaled to magnitude 1) mean "infeasible".
const FEASIBILITY: f64 = 1e-9;

/// An optimum of [`maximize`].
#[derive(Clone, Debug, PartialEq)]
pub struct Optimum {
    pub x: DVector<f64>,
    /// cᵀx.
    pub value: f64,
    /// The rows of A x ≤ b that hold with equality at x (0-based, within the scaled
    /// tolerance).
    pub active: Vec<usize>,
    /// Simplex pivots over both phases.
    pub pivots: usize,
}

/// What a linear program has.
#[derive(Clone, Debug, PartialEq)]
pub enum LpOutcome {
    Optimal(Optimum),
    /// No x satisfies A x ≤ b.
    Infeasible,
    /// cᵀx grows without bound over the polyhedron.
    Unbounded,
}

/// Why a linear program could not be decided.
#[derive(Clone, Debug, PartialEq)]
pub enum LpError {
    /// More than [`MAX_ROWS`] constraints or [`MAX_VARS`] variables.
    TooLarge { rows: usize, vars: usize },
    /// The pivot budget ran out (degenerate or badly scaled data).
    Budget { pivots: usize },
    /// An entry is NaN or infinite.
    NonFinite,
    /// The answer violates row `row` (0-based) by `by` of the row's scale.
    Inaccurate { row: usize, by: f64 },
}

impl std::fmt::Display for LpError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LpError::TooLarge { rows, vars } => write!(
                f,
                "{rows} constraints and {vars} variables: at most {MAX_ROWS} constraints and {MAX_VARS} variables"
            ),
            LpError::Budget { pivots } => write!(
                f,
                "the simplex method stopped after {pivots} pivots without an answer (degenerate or badly scaled constraints)"
            ),
            LpError::NonFinite => write!(f, "an entry of c, A or b is not a finite number"),
            LpError::Inaccurate { row, by } => write!(
                f,
                "the simplex answer violates row {} of A x ≤ b by {by:.3e} of the row's scale (nearly degenerate or badly scaled constraints)",
                row + 1
            ),
        }
    }
}

/// The maximum of cᵀx subject to A x ≤ b (A m×k, b m, c k).
pub fn maximize(
    c: &DVector<f64>,
    a: &DMatrix<f64>,
    b: &DVector<f64>,
) -> Result<LpOutcome, LpError> {
    check(a, b)?;
    if c.iter().any(|x| !x.is_finite()) {
        return Err(LpError::NonFinite);
    }
    let Some(mut t) = Tableau::phase_one(a, b)? else {
        return Ok(LpOutcome::Infeasible);
    };
    let scale = c.amax();
    if scale > 0.0 {
        let k = a.ncols();
        let mut cost = vec![0.0; t.width];
        for j in 0..k {
            (cost[j], cost[k + j]) = (-c[j] / scale, c[j] / scale);
        }
        if !t.minimize(&cost, false)? {
            return Ok(LpOutcome::Unbounded);
        }
    }
    let x = checked(a, b, t.point(a.ncols()))?;
    Ok(LpOutcome::Optimal(Optimum {
        value: c.dot(&x),
        active: active_rows(a, b, &x),
        x,
        pivots: t.pivots,
    }))
}

/// A point of {x : A x ≤ b}, or `None` when it is empty.
pub fn feasible_point(a: &DMatrix<f64>, b: &DVector<f64>) -> Result<Option<DVector<f64>>, LpError> {
    check(a, b)?;
    Tableau::phase_one(a, b)?
        .map(|t| checked(a, b, t.point(a.ncols())))
        .transpose()
}

/// x, when it satisfies A x ≤ b within [`ACCURACY`] of every row's scale.
fn checked(a: &DMatrix<f64>, b: &DVector<f64>, x: DVector<f64>) -> Result<DVector<f64>, LpError> {
    match violation(a, b, &x) {
        Some((row, by)) if by > ACCURACY => Err(LpError::Inaccurate { row, by }),
        _ => Ok(x),
    }
}

/// The most violated row of A x ≤ b at x and its violation relative to the row's scale.
fn violation(a: &DMatrix<f64>, b: &DVector<f64>, x: &DVector<f64>) -> Option<(usize, f64)> {
    (0..a.nrows())
        .filter_map(|i| {
            let s = row_scale(a, b, i);
            (s > 0.0).then(|| (i, ((a.row(i) * x)[0] - b[i]) / s))
        })
        .max_by(|p, q| p.1.total_cmp(&q.1))
}

fn check(a: &DMatrix<f64>, b: &DVector<f64>) -> Result<(), LpError> {
    assert_eq!(
        a.nrows(),
        b.len(),
        "A and b must have one row per constraint"
    );
    if a.nrows() > MAX_ROWS || a.ncols() > MAX_VARS {
        return Err(LpError::TooLarge {
            rows: a.nrows(),
            vars: a.ncols(),
        });
    }
    if a.iter().chain(b.iter()).any(|x| !x.is_finite()) {
        return Err(LpError::NonFinite);
    }
    Ok(())
}

/// The largest magnitude of row i of [A | b] (0 for a zero row).
fn row_scale(a: &DMatrix<f64>, b: &DVector<f64>, i: usize) -> f64 {
    a.row(i).amax().max(b[i].abs())
}

/// The rows where A_i x = b_i within the row's scale.
fn active_rows(a: &DMatrix<f64>, b: &DVector<f64>, x: &DVector<f64>) -> Vec<usize> {
    (0..a.nrows())
        .filter(|&i| {
            let s = row_scale(a, b, i);
            s > 0.0 && ((a.row(i) * x)[0] - b[i]).abs() <= 1e-9 * s
        })
        .collect()
}

/// A simplex tableau: `rows` constraint rows of `width` coefficients and the right-hand
/// side (row-major, `width + 1` per row), the basic variable of each row, and the
/// reduced costs of the objective being minimised.
struct Tableau {
    t: Vec<f64>,
    width: usize,
    basis: Vec<usize>,
    /// The first artificial column (artificial columns never enter in phase 2).
    artificial: usize,
    reduced: Vec<f64>,
    pivots: usize,
    budget: usize,
}

impl Tableau {
    /// The standard form of A x ≤ b after phase 1, or `None` when it is infeasible.
    fn phase_one(a: &DMatrix<f64>, b: &DVector<f64>) -> Result<Option<Tableau>, LpError> {
        let (m, k) = a.shape();
        let mut rows = Vec::with_capacity(m);
        for i in 0..m {
            let s = row_scale(a, b, i);
            if s == 0.0 {
                continue; // 0 ≤ 0
            }
            if a.row(i).amax() == 0.0 {
                if b[i] < 0.0 {
                    return Ok(None); // 0 ≤ b_i < 0
                }
                continue;
            }
            rows.push((i, s));
        }
        let negative = rows.iter().filter(|&&(i, s)| b[i] / s < 0.0).count();
        let (slack, artificial) = (2 * k, 2 * k + rows.len());
        let width = artificial + negative;
        let mut t = Tableau {
            t: vec![0.0; rows.len() * (width + 1)],
            width,
            basis: Vec::with_capacity(rows.len()),
            artificial,
            reduced: vec![0.0; width + 1],
            pivots: 0,
            budget: 50 * (rows.len() + width) + 100,
        };
        let mut next_artificial = artificial;
        for (r, &(i, s)) in rows.iter().enumerate() {
            let rhs = b[i] / s;
            let sign = if rhs < 0.0 { -1.0 } else { 1.0 };
            let row = t.row_mut(r);
            for j in 0..k {
                row[j] = sign * a[(i, j)] / s;
                row[k + j] = -row[j];
            }
            row[slack + r] = sign;
            row[width] = sign * rhs;
            if rhs < 0.0 {
                row[next_artificial] = 1.0;
                t.basis.push(next_artificial);
                next_artificial += 1;
            } else {
                t.basis.push(slack + r);
            }
        }
        let mut cost = vec![0.0; width];
        cost[artificial..].iter_mut().for_each(|c| *c = 1.0);
        t.minimize(&cost, true)?;
        if -t.reduced[width] > FEASIBILITY {
            return Ok(None);
        }
        t.drive_out_artificials();
        Ok(Some(t))
    }

    fn row_mut(&mut self, r: usize) -> &mut [f64] {
        let w = self.width + 1;
        &mut self.t[r * w..(r + 1) * w]
    }

    fn at(&self, r: usize, j: usize) -> f64 {
        self.t[r * (self.width + 1) + j]
    }

    /// Minimises costᵀz from the current basis (`artificials`: whether artificial
    /// columns may enter); `false` when the objective is unbounded below.
    fn minimize(&mut self, cost: &[f64], artificials: bool) -> Result<bool, LpError> {
        self.set_reduced(cost);
        let entering_end = if artificials {
            self.width
        } else {
            self.artificial
        };
        loop {
            let Some(j) = (0..entering_end).find(|&j| self.reduced[j] < -EPS) else {
                return Ok(true);
            };
            let Some(r) = self.leaving(j) else {
                return Ok(false);
            };
            if self.pivots >= self.budget {
                return Err(LpError::Budget {
                    pivots: self.pivots,
                });
            }
            self.pivot(r, j);
        }
    }

    /// Reduced costs d = cost − Σ_r cost[basis_r] row_r, and −(objective value) in the
    /// last entry.
    fn set_reduced(&mut self, cost: &[f64]) {
        let w = self.width;
        self.reduced[..w].copy_from_slice(cost);
        self.reduced[w] = 0.0;
        for r in 0..self.basis.len() {
            let cb = cost[self.basis[r]];
            if cb != 0.0 {
                for j in 0..=w {
                    self.reduced[j] -= cb * self.at(r, j);
                }
            }
        }
    }

    /// The ratio test for entering column j (ties by the lowest basic index).
    fn leaving(&self, j: usize) -> Option<usize> {
        let mut best: Option<(f64, usize)> = None;
        for r in 0..self.basis.len() {
            let p = self.at(r, j);
            if p <= EPS {
                continue;
            }
            let ratio = self.at(r, self.width) / p;
            let better = match best {
                None => true,
                Some((b, br)) => {
                    ratio < b - EPS * b.abs().max(1.0)
                        || (ratio <= b + EPS * b.abs().max(1.0) && self.basis[r] < self.basis[br])
                }
            };
            if better {
                best = Some((ratio, r));
            }
        }
        best.map(|(_, r)| r)
    }

    /// Makes column j basic in row r.
    fn pivot(&mut self, r: usize, j: usize) {
        let w = self.width + 1;
        let p = self.at(r, j);
        self.row_mut(r).iter_mut().for_each(|x| *x /= p);
        let pivot_row: Vec<f64> = self.row_mut(r).to_vec();
        for s in 0..self.basis.len() {
            let f = self.at(s, j);
            if s != r && f != 0.0 {
                let row = &mut self.t[s * w..(s + 1) * w];
                row.iter_mut()
                    .zip(&pivot_row)
                    .for_each(|(x, y)| *x -= f * y);
                row[j] = 0.0;
            }
        }
        let f = self.reduced[j];
        if f != 0.0 {
            let red = &mut self.reduced;
            red.iter_mut()
                .zip(&pivot_row)
                .for_each(|(x, y)| *x -= f * y);
            red[j] = 0.0;
        }
        self.basis[r] = j;
        self.pivots += 1;
    }

    /// After phase 1, pivots every artificial still basic (at 0) out on a structural
    /// column; a row with none is redundant and keeps its artificial at 0 (no later
    /// pivot changes that row).
    fn drive_out_artificials(&mut self) {
        for r in 0..self.basis.len() {
            if self.basis[r] < self.artificial {
                continue;
            }
            let j = (0..self.artificial).find(|&j| self.at(r, j).abs() > 1e-9);
            if let Some(j) = j {
                self.pivot(r, j);
            }
        }
    }

    /// x = x⁺ − x⁻ at the current basis.
    fn point(&self, k: usize) -> DVector<f64> {
        let mut z = vec![0.0; 2 * k];
        for (r, &j) in self.basis.iter().enumerate() {
            if j < 2 * k {
                z[j] = self.at(r, self.width);
            }
        }
        DVector::from_fn(k, |j, _| z[j] - z[k + j])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lp(c: &[f64], a: &[&[f64]], b: &[f64]) -> LpOutcome {
        let k = c.len();
        let am = DMatrix::from_fn(a.len(), k, |i, j| a[i][j]);
        maximize(
            &DVector::from_column_slice(c),
            &am,
            &DVector::from_column_slice(b),
        )
        .unwrap()
    }

    fn optimum(o: LpOutcome) -> Optimum {
        match o {
            LpOutcome::Optimal(x) => x,
            o => panic!("expected an optimum, got {o:?}"),
        }
    }

    #[test]
    fn a_textbook_program_reaches_its_vertex() {
        // max 3x + 5y: x ≤ 4, 2y ≤ 12, 3x + 2y ≤ 18, x, y ≥ 0 → (2, 6), 36.
        let o = optimum(lp(
            &[3.0, 5.0],
            &[
                &[1.0, 0.0],
                &[0.0, 2.0],
                &[3.0, 2.0],
                &[-1.0, 0.0],
                &[0.0, -1.0],
            ],
            &[4.0, 12.0, 18.0, 0.0, 0.0],
        ));
        assert!(
            (o.x[0] - 2.0).abs() < 1e-12 && (o.x[1] - 6.0).abs() < 1e-12,
            "{o:?}"
        );
        assert!((o.value - 36.0).abs() < 1e-12);
        assert_eq!(o.active, vec![1, 2]);
    }

    #[test]
    fn free_variables_take_negative_values() {
        // max −x: x ≥ −3 (−x ≤ 3), x ≤ 5 → x = −3.
        let o = optimum(lp(&[-1.0], &[&[-1.0], &[1.0]], &[3.0, 5.0]));
        assert!((o.x[0] + 3.0).abs() < 1e-12, "{o:?}");
    }

    #[test]
    fn lower_bounds_on_the_variable_need_phase_one() {
        // max x: x ≥ 2 (−x ≤ −2), x ≤ 7, and x ≥ 1 → 7.
        let o = optimum(lp(&[1.0], &[&[-1.0], &[1.0], &[-1.0]], &[-2.0, 7.0, -1.0]));
        assert!((o.x[0] - 7.0).abs() < 1e-12, "{o:?}");
        // max −x on the same set → 2.
        let o = optimum(lp(&[-1.0], &[&[-1.0], &[1.0], &[-1.0]], &[-2.0, 7.0, -1.0]));
        assert!((o.x[0] - 2.0).abs() < 1e-12, "{o:?}");
    }

    #[test]
    fn contradictory_bounds_are_infeasible_and_open_sets_unbounded() {
        // x ≥ 10.89 and x ≤ 5.81.
        assert_eq!(
            lp(&[1.0], &[&[-1.0], &[1.0]], &[-10.89, 5.81]),
            LpOutcome::Infeasible
        );
        // 0·x ≤ −1.
        assert_eq!(lp(&[1.0], &[&[0.0]], &[-1.0]), LpOutcome::Infeasible);
        // max x with only x ≥ 0.
        assert_eq!(lp(&[1.0], &[&[-1.0]], &[0.0]), LpOutcome::Unbounded);
        let a = DMatrix::from_row_slice(2, 1, &[-1.0, 1.0]);
        let b = DVector::from_column_slice(&[-10.89, 5.81]);
        assert_eq!(feasible_point(&a, &b).unwrap(), None);
        let b = DVector::from_column_slice(&[-1.0, 5.81]);
        let x = feasible_point(&a, &b).unwrap().expect("feasible");
        assert!(x[0] >= 1.0 - 1e-12 && x[0] <= 5.81 + 1e-12, "{x}");
    }

    #[test]
    fn degenerate_and_redundant_rows_terminate() {
        // A vertex where three constraints meet, one of them twice.
        let o = optimum(lp(
            &[1.0, 1.0],
            &[
                &[1.0, 0.0],
                &[0.0, 1.0],
                &[1.0, 1.0],
                &[1.0, 1.0],
                &[2.0, 2.0],
            ],
            &[1.0, 1.0, 2.0, 2.0, 4.0],
        ));
        assert!((o.value - 2.0).abs() < 1e-12, "{o:?}");
        // An equality written as two inequalities, the second with b < 0.
        let o = optimum(lp(
            &[1.0, 0.0],
            &[&[1.0, 1.0], &[-1.0, -1.0], &[1.0, 0.0]],
            &[-1.0, 1.0, 3.0],
        ));
        assert!(
            (o.x[0] - 3.0).abs() < 1e-12 && (o.x[1] + 4.0).abs() < 1e-12,
            "{o:?}"
        );
    }

    #[test]
    fn an_answer_outside_a_row_is_refused() {
        let a = DMatrix::from_row_slice(2, 1, &[1.0, -1.0]);
        let b = DVector::from_column_slice(&[2.0, 0.0]);
        let inside = DVector::from_column_slice(&[1.0]);
        assert_eq!(checked(&a, &b, inside.clone()), Ok(inside));
        // x = 2.5 breaks x ≤ 2 by 0.5 of that row's scale 2: 0.25.
        let outside = DVector::from_column_slice(&[2.5]);
        assert_eq!(
            checked(&a, &b, outside),
            Err(LpError::Inaccurate { row: 0, by: 0.25 })
        );
    }

    #[test]
    fn random_programs_match_vertex_enumeration() {
        // Small boxes cut by random planes: the optimum is the best feasible vertex.
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for _ in 0..200 {
            let (m, k) = (6, 2);
            let mut a = DMatrix::from_fn(m, k, |_, _| rnd());
            let mut b = DVector::from_fn(m, |_, _| rnd() + 0.5);
            a = a.insert_rows(m, 4, 0.0);
            b = b.insert_rows(m, 4, 3.0);
            for (r, (i, s)) in [(0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0)]
                .iter()
                .enumerate()
            {
                a[(m + r, *i)] = *s;
            }
            let c = DVector::from_fn(k, |_, _| rnd());
            let best = vertices(&a, &b)
                .into_iter()
                .map(|v| c.dot(&v))
                .fold(None, |acc: Option<f64>, x| {
                    Some(acc.map_or(x, |y| y.max(x)))
                });
            match (maximize(&c, &a, &b).unwrap(), best) {
                (LpOutcome::Optimal(o), Some(v)) => {
                    assert!((o.value - v).abs() < 1e-9, "{} vs {v}", o.value)
                }
                (LpOutcome::Infeasible, None) => {}
                (o, v) => panic!("{o:?} vs {v:?}"),
            }
        }
    }

    /// Every feasible vertex of {x : A x ≤ b} in the plane.
    fn vertices(a: &DMatrix<f64>, b: &DVector<f64>) -> Vec<DVector<f64>> {
        let mut out = Vec::new();
        for i in 0..a.nrows() {
            for j in i + 1..a.nrows() {
                let m = nalgebra::Matrix2::new(a[(i, 0)], a[(i, 1)], a[(j, 0)], a[(j, 1)]);
                if let Some(inv) = m.try_inverse() {
                    let v = inv * nalgebra::Vector2::new(b[i], b[j]);
                    let v = DVector::from_column_slice(v.as_slice());
                    if (a * &v - b).iter().all(|r| *r <= 1e-9) {
                        out.push(v);
                    }
                }
            }
        }
        out
    }
}
