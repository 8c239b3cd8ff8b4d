//! Numeric linear algebra over matrices of jets (so every result carries its
//! derivatives): Gauss–Jordan inverse and solve with partial pivoting, determinants by
//! LU, pseudoinverses by their full-rank formulas, damped least squares, minors.
//! Singular matrices are errors carrying the smallest singular value.

use nalgebra::DMatrix;

use super::error::{Dims, Fail};
use super::jet::{JMat, Jet2};
use super::xlinalg::subsets;

/// Relative threshold below which a matrix counts as singular: σ_min ≤ n·ε·σ_max.
pub fn singular_tol(n: usize) -> f64 {
    n.max(1) as f64 * f64::EPSILON
}

/// Singular values of a matrix of numbers, descending (None if the SVD fails to
/// converge in its iteration budget).
pub fn singular_values(m: &DMatrix<f64>) -> Option<Vec<f64>> {
    if m.nrows() == 0 || m.ncols() == 0 {
        return Some(Vec::new());
    }
    let svd = nalgebra::SVD::try_new(m.clone(), false, false, f64::EPSILON, 10_000)?;
    let mut s: Vec<f64> = svd.singular_values.iter().copied().collect();
    s.sort_by(|a, b| b.total_cmp(a));
    Some(s)
}

/// Fails when the square matrix is singular, naming σ_min and σ_max. A matrix that
/// [`certainly_regular`] proves far from singular passes without its SVD (the SVD
/// would pass it too); the others are decided by the SVD.
pub fn check_regular(what: &str, a: &JMat, pos: usize) -> Result<(), Fail> {
    let values = a.values();
    if certainly_regular(&values) {
        return Ok(());
    }
    check_regular_by_svd(what, &values, pos)
}

/// [`check_regular`] by the SVD of the values: singular when σ_max = 0 or
/// σ_min ≤ n ε σ_max.
fn check_regular_by_svd(what: &str, values: &DMatrix<f64>, pos: usize) -> Result<(), Fail> {
    let a = values;
    let s = singular_values(a)
        .ok_or_else(|| Fail::new(pos, format!("{what}: the SVD did not converge")))?;
    let (max, min) = (
        s.first().copied().unwrap_or(0.0),
        s.last().copied().unwrap_or(0.0),
    );
    if max == 0.0 || min <= singular_tol(a.nrows()) * max {
        let d = Dims::new(a.nrows(), a.ncols());
        return Err(Fail::shapes(pos, format!("{what} of a singular {d} matrix: smallest singular value σ_min = {min:.3e} (σ_max = {max:.3e})"), &[d]));
    }
    Ok(())
}

/// Whether the square matrix A (values) is proven regular in [`check_regular`]'s sense
/// (σ_min > n ε σ_max) without an SVD: X ≈ A⁻¹ by Gauss–Jordan on [A | I]
/// ([`gauss_jordan_rows`]), then [`regular_by_inverse`]. False (the SVD decides) for
/// an empty or larger than 1000 × 1000 matrix and where the bound does not hold.
pub fn certainly_regular(a: &DMatrix<f64>) -> bool {
    let n = a.nrows();
    if n == 0 || n != a.ncols() || n > 1000 {
        return false;
    }
    let width = 2 * n;
    let mut tab = vec![0.0; n * width];
    for i in 0..n {
        for j in 0..n {
            tab[i * width + j] = a[(i, j)];
        }
        tab[i * width + n + i] = 1.0;
    }
    gauss_jordan_rows(&mut tab, n, width, &mut vec![0.0; width]);
    regular_by_inverse(a.as_slice(), n, |i, j| tab[i * width + n + j])
}

/// Gauss–Jordan elimination with partial pivoting of a row-major tableau of `n` rows
/// of `width` (the first n columns A, then the right-hand sides), `pivot` a row of
/// scratch: the operations of [`eliminate`] on numbers, in the same order.
pub(super) fn gauss_jordan_rows(tab: &mut [f64], n: usize, width: usize, pivot: &mut [f64]) {
    for col in 0..n {
        let p = (col..n)
            .max_by(|&x, &y| {
                tab[x * width + col]
                    .abs()
                    .total_cmp(&tab[y * width + col].abs())
            })
            .expect("a column");
        if p != col {
            for k in 0..width {
                tab.swap(col * width + k, p * width + k);
            }
        }
        let inv = 1.0 / tab[col * width + col];
        tab[col * width..(col + 1) * width]
            .iter_mut()
            .for_each(|x| *x *= inv);
        pivot.copy_from_slice(&tab[col * width..(col + 1) * width]);
        for i in 0..n {
            let row = &mut tab[i * width..(i + 1) * width];
            if i == col || row[col] == 0.0 {
                continue;
            }
            let f = row[col];
            for (x, p) in row.iter_mut().zip(pivot.iter()) {
                *x -= f * p;
            }
        }
    }
}

/// Whether A (n×n, column-major) is proven regular in the language's sense
/// (σ_min > n ε σ_max) by X ≈ A⁻¹ (`x(i, j)`): with R = A X − I, ‖R‖_F ≤ 1/2 gives
/// σ_min(A) ≥ (1 − ‖R‖₂)/‖X‖₂ ≥ 0.49/‖X‖_F (rounding of R below 1e-5 under the next
/// bound), σ_max ≤ ‖A‖_F, and ‖A‖_F ‖X‖_F ≤ 1e10 then puts σ_min/σ_max ≥ 4.9e-11, far
/// above n ε for n ≤ 1000. False otherwise, non-finite values included.
pub(super) fn regular_by_inverse(a: &[f64], n: usize, x: impl Fn(usize, usize) -> f64) -> bool {
    let norm_a = a.iter().map(|v| v * v).sum::<f64>().sqrt();
    let norm_x = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .map(|(i, j)| x(i, j) * x(i, j))
        .sum::<f64>()
        .sqrt();
    let bound = norm_a * norm_x;
    if n > 1000 || bound.is_nan() || bound > 1e10 {
        return false;
    }
    let mut r2 = 0.0;
    for i in 0..n {
        for j in 0..n {
            let s: f64 = (0..n).map(|k| a[k * n + i] * x(k, j)).sum();
            let d = s - if i == j { 1.0 } else { 0.0 };
            r2 += d * d;
        }
    }
    r2 <= 0.25
}

/// Gauss–Jordan elimination of [A | B] with partial pivoting on the values: A⁻¹ B.
/// The caller checks that A is regular.
fn eliminate(a: &JMat, b: &JMat) -> JMat {
    let n = a.rows;
    let m = b.cols;
    let mut rows: Vec<Vec<Jet2>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| a.at(i, j).clone())
                .chain((0..m).map(|j| b.at(i, j).clone()))
                .collect()
        })
        .collect();
    for col in 0..n {
        let p = (col..n)
            .max_by(|&x, &y| rows[x][col].v.abs().total_cmp(&rows[y][col].v.abs()))
            .expect("a column");
        rows.swap(col, p);
        let inv = rows[col][col].recip();
        rows[col] = rows[col].iter().map(|x| x.mul(&inv)).collect();
        let pivot = rows[col].clone();
        for (i, row) in rows.iter_mut().enumerate() {
            if i == col || (row[col].v == 0.0 && row[col].is_constant()) {
                continue;
            }
            let f = row[col].clone();
            for (x, p) in row.iter_mut().zip(&pivot) {
                *x = x.sub(&f.mul(p));
            }
        }
    }
    JMat::from_fn(n, m, |i, j| rows[i][n + j].clone())
}

/// A⁻¹; an error naming σ_min when A is singular.
pub fn inv(a: &JMat, pos: usize) -> Result<JMat, Fail> {
    check_regular("inv()", a, pos)?;
    Ok(eliminate(a, &JMat::eye(a.rows)))
}

/// The solution X of A X = B.
pub fn solve(a: &JMat, b: &JMat, pos: usize) -> Result<JMat, Fail> {
    check_regular("solve(A, b)", a, pos)?;
    Ok(eliminate(a, b))
}

/// det A by LU with partial pivoting: the product of the pivots and the permutation's
/// sign.
pub fn det(a: &JMat) -> Jet2 {
    let n = a.rows;
    let mut m: Vec<Vec<Jet2>> = (0..n)
        .map(|i| (0..n).map(|j| a.at(i, j).clone()).collect())
        .collect();
    let mut d = Jet2::c(1.0);
    for col in 0..n {
        let p = (col..n)
            .max_by(|&x, &y| m[x][col].v.abs().total_cmp(&m[y][col].v.abs()))
            .expect("a column");
        if m[p][col].v == 0.0 {
            // A zero column of values: det = 0 with the derivative of the remaining
            // expansion, which the cofactor form gives exactly.
            return cofactor_det(a);
        }
        if p != col {
            m.swap(p, col);
            d = d.neg();
        }
        d = d.mul(&m[col][col]);
        let inv = m[col][col].recip();
        let pivot = m[col].clone();
        for row in m.iter_mut().skip(col + 1) {
            let f = row[col].mul(&inv);
            for (x, p) in row.iter_mut().zip(&pivot).skip(col) {
                *x = x.sub(&f.mul(p));
            }
        }
    }
    d
}

/// det A by cofactor expansion (exact derivatives where the values are singular; n! terms,
/// used only when LU meets a zero pivot).
fn cofactor_det(a: &JMat) -> Jet2 {
    let n = a.rows;
    if n == 1 {
        return a.at(0, 0).clone();
    }
    let mut s = Jet2::c(0.0);
    for j in 0..n {
        let minor = JMat::from_fn(n - 1, n - 1, |r, c| {
            a.at(r + 1, if c < j { c } else { c + 1 }).clone()
        });
        let t = a.at(0, j).mul(&cofactor_det(&minor));
        s = if j % 2 == 0 { s.add(&t) } else { s.sub(&t) };
    }
    s
}

/// trace A.
pub fn trace(a: &JMat) -> Jet2 {
    (0..a.rows).fold(Jet2::c(0.0), |s, i| s.add(a.at(i, i)))
}

fn sub(a: &JMat, rows: &[usize], cols: &[usize]) -> JMat {
    JMat::from_fn(rows.len(), cols.len(), |i, j| {
        a.at(rows[i], cols[j]).clone()
    })
}

/// Every k×k minor, in the order of [`super::xlinalg::minors`].
pub fn minors(a: &JMat, k: usize) -> JMat {
    let mut out = Vec::new();
    for r in subsets(a.rows, k) {
        for c in subsets(a.cols, k) {
            out.push(det(&sub(a, &r, &c)));
        }
    }
    JMat {
        rows: out.len(),
        cols: 1,
        data: out,
    }
}

/// The leading principal minors.
pub fn leading_minors(a: &JMat) -> JMat {
    let data = (1..=a.rows)
        .map(|k| {
            let idx: Vec<usize> = (0..k).collect();
            det(&sub(a, &idx, &idx))
        })
        .collect();
    JMat {
        rows: a.rows,
        cols: 1,
        data,
    }
}

/// A W⁻¹ Aᵀ-type products: `a · b`.
fn mm(a: &JMat, b: &JMat) -> JMat {
    a.matmul(b)
}

/// The pseudoinverse of a full-rank matrix with derivatives: Aᵀ (A Aᵀ)⁻¹ (full row
/// rank) or (Aᵀ A)⁻¹ Aᵀ (full column rank).
pub fn pinv_full_rank(a: &JMat, pos: usize) -> Result<JMat, Fail> {
    let at = a.transpose();
    let what = "pinv() (differentiated, so A must have full rank)";
    if a.rows <= a.cols {
        let g = mm(a, &at);
        check_regular(what, &g, pos)?;
        Ok(eliminate(&g, a).transpose())
    } else {
        let g = mm(&at, a);
        check_regular(what, &g, pos)?;
        Ok(eliminate(&g, &at))
    }
}

/// The weighted pseudoinverse W⁻¹ Aᵀ (A W⁻¹ Aᵀ)⁻¹ (full row rank A, regular W).
pub fn pinv_weighted(a: &JMat, w: &JMat, pos: usize) -> Result<JMat, Fail> {
    check_regular("pinv(A, W): the weight W", w, pos)?;
    let wi_at = eliminate(w, &a.transpose());
    let g = mm(a, &wi_at);
    check_regular("pinv(A, W): A W⁻¹ Aᵀ (A needs full row rank)", &g, pos)?;
    // X = W⁻¹Aᵀ G⁻¹ = (G⁻ᵀ (W⁻¹Aᵀ)ᵀ)ᵀ.
    Ok(eliminate(&g.transpose(), &wi_at.transpose()).transpose())
}

/// Damped least squares Aᵀ (A Aᵀ + λ² I)⁻¹.
pub fn dls(a: &JMat, lambda: &Jet2, pos: usize) -> Result<JMat, Fail> {
    let l2 = lambda.mul(lambda);
    let mut g = mm(a, &a.transpose());
    for i in 0..g.rows {
        let k = i * g.cols + i;
        g.data[k] = g.data[k].add(&l2);
    }
    check_regular("dls(A, λ): A Aᵀ + λ² I", &g, pos)?;
    // Aᵀ G⁻¹ = (G⁻¹ A)ᵀ since G is symmetric.
    Ok(eliminate(&g, a).transpose())
}

/// diag(v) or the diagonal of a square matrix.
pub fn diag(a: &JMat) -> JMat {
    if a.rows == 1 || a.cols == 1 {
        let n = a.data.len();
        JMat::from_fn(n, n, |i, j| {
            if i == j {
                a.data[i].clone()
            } else {
                Jet2::c(0.0)
            }
        })
    } else {
        JMat::from_fn(a.rows, 1, |i, _| a.at(i, i).clone())
    }
}

/// [v]×.
pub fn skew(a: &JMat) -> JMat {
    let v = &a.data;
    let z = || Jet2::c(0.0);
    let rows = [
        [z(), v[2].neg(), v[1].clone()],
        [v[2].clone(), z(), v[0].neg()],
        [v[1].neg(), v[0].clone(), z()],
    ];
    JMat::from_fn(3, 3, |i, j| rows[i][j].clone())
}

#[cfg(test)]
mod certificate_tests {
    use super::*;

    #[test]
    fn the_certificate_never_passes_what_the_svd_refuses() {
        // 1×1 to 6×6 matrices, from well conditioned to singular: the last row the sum
        // of the others plus 10^-k noise (k = 0 … 18, σ ratio down to about 1e-18),
        // zero, huge and tiny entries. check_regular (certificate, then SVD) gives the
        // SVD's own verdict and message on every one, and the certificate decides most
        // of the regular ones.
        let mut seed = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let (mut certified, mut regular, mut singular) = (0, 0, 0);
        for n in 1..=6 {
            for k in 0..=18 {
                for _ in 0..8 {
                    let mut m = DMatrix::from_fn(n, n, |_, _| next());
                    if n > 1 {
                        for j in 0..n {
                            let sum: f64 = (0..n - 1).map(|i| m[(i, j)]).sum();
                            m[(n - 1, j)] = sum + 10f64.powi(-k) * next();
                        }
                    }
                    if k == 18 {
                        m[(0, 0)] = [0.0, 1e300, -1e-300][n % 3];
                    }
                    let got = check_regular("inv()", &JMat::from_values(&m), 7);
                    let want = check_regular_by_svd("inv()", &m, 7);
                    assert_eq!(format!("{got:?}"), format!("{want:?}"), "{m}");
                    certified += usize::from(certainly_regular(&m));
                    regular += usize::from(want.is_ok());
                    singular += usize::from(want.is_err());
                }
            }
        }
        assert!(
            singular > 50 && certified * 10 > regular * 6,
            "{certified} of {regular}, {singular}"
        );
        assert!(check_regular("inv()", &JMat::from_values(&DMatrix::zeros(0, 0)), 0).is_err());
    }
}
