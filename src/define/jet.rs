//! The numeric scalar: a truncated Taylor jet (value, gradient, Hessian) over the
//! differentiation variables, for forward-mode automatic differentiation through the
//! numeric evaluation. A plain number is a jet without derivatives (empty gradient),
//! so one evaluator serves f64 values, first and second order.
//!
//! Rules (a, b jets; f a scalar function):
//!   (a b)'  = a' b + a b',        (a b)'' = a'' b + a' ⊗ b' + b' ⊗ a' + a b'',
//!   f(a)'   = f'(a) a',           f(a)''  = f'(a) a'' + f''(a) a' ⊗ a'.

use nalgebra::DMatrix;

/// A number with its first (`g`, length n) and second (`h`, n×n row-major) derivatives;
/// empty vectors mean zero derivatives of that order (a constant has both empty; a
/// first-order jet has an empty `h`).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Jet2 {
    pub v: f64,
    pub g: Vec<f64>,
    pub h: Vec<f64>,
}

fn plus(a: &[f64], b: &[f64], sb: f64) -> Vec<f64> {
    match (a.is_empty(), b.is_empty()) {
        (_, true) => a.to_vec(),
        (true, false) => b.iter().map(|y| sb * y).collect(),
        _ => a.iter().zip(b).map(|(x, y)| x + sb * y).collect(),
    }
}

fn scaled(a: &[f64], s: f64) -> Vec<f64> {
    a.iter().map(|x| s * x).collect()
}

/// `*a = plus(a, b, 1.0)` in place (a sum over the common length, as the zip of
/// [`plus`]).
fn accumulate(a: &mut Vec<f64>, b: &[f64]) {
    if b.is_empty() {
        return;
    }
    if a.is_empty() {
        a.extend(b.iter().map(|y| 1.0 * y));
        return;
    }
    a.truncate(b.len());
    for (x, y) in a.iter_mut().zip(b) {
        *x += 1.0 * y;
    }
}

/// `plus(&scaled(a, sa), b, sb)` without the intermediate vector: the same products
/// and sums, so the same numbers.
fn scaled_plus(a: &[f64], sa: f64, b: &[f64], sb: f64) -> Vec<f64> {
    if a.is_empty() || b.is_empty() {
        return plus(&scaled(a, sa), b, sb);
    }
    a.iter().zip(b).map(|(x, y)| sa * x + sb * y).collect()
}

impl Jet2 {
    /// A constant.
    pub fn c(v: f64) -> Self {
        Jet2 {
            v,
            g: Vec::new(),
            h: Vec::new(),
        }
    }

    /// The variable number `i` of `n`, with derivatives up to `order`.
    pub fn var(v: f64, i: usize, n: usize, order: usize) -> Self {
        let mut g = vec![0.0; n];
        g[i] = 1.0;
        let h = if order >= 2 {
            vec![0.0; n * n]
        } else {
            Vec::new()
        };
        Jet2 { v, g, h }
    }

    /// No derivatives.
    pub fn is_constant(&self) -> bool {
        self.g.iter().all(|x| *x == 0.0) && self.h.iter().all(|x| *x == 0.0)
    }

    /// Every part finite.
    pub fn is_finite(&self) -> bool {
        self.v.is_finite()
            && self.g.iter().all(|x| x.is_finite())
            && self.h.iter().all(|x| x.is_finite())
    }

    pub fn add(&self, o: &Jet2) -> Jet2 {
        Jet2 {
            v: self.v + o.v,
            g: plus(&self.g, &o.g, 1.0),
            h: plus(&self.h, &o.h, 1.0),
        }
    }

    /// `*self = self.add(o)` in place: the same sums, without new vectors.
    pub fn add_assign(&mut self, o: &Jet2) {
        self.v += o.v;
        accumulate(&mut self.g, &o.g);
        accumulate(&mut self.h, &o.h);
    }

    pub fn sub(&self, o: &Jet2) -> Jet2 {
        Jet2 {
            v: self.v - o.v,
            g: plus(&self.g, &o.g, -1.0),
            h: plus(&self.h, &o.h, -1.0),
        }
    }

    pub fn neg(&self) -> Jet2 {
        self.scale(-1.0)
    }

    pub fn scale(&self, s: f64) -> Jet2 {
        Jet2 {
            v: s * self.v,
            g: scaled(&self.g, s),
            h: scaled(&self.h, s),
        }
    }

    pub fn mul(&self, o: &Jet2) -> Jet2 {
        if self.g.is_empty() {
            return o.scale(self.v);
        }
        if o.g.is_empty() {
            return self.scale(o.v);
        }
        // a' b + a b' (in one pass: the products and sum of `plus(scaled(..))`).
        let g = scaled_plus(&self.g, o.v, &o.g, self.v);
        let h = if self.h.is_empty() && o.h.is_empty() {
            Vec::new()
        } else {
            let mut h = scaled_plus(&self.h, o.v, &o.h, self.v);
            if h.is_empty() {
                h = vec![0.0; g.len() * g.len()];
            }
            let n = g.len();
            for i in 0..n {
                for j in 0..n {
                    h[i * n + j] += self.g[i] * o.g[j] + o.g[i] * self.g[j];
                }
            }
            h
        };
        Jet2 {
            v: self.v * o.v,
            g,
            h,
        }
    }

    /// `f(self)` given f(v), f'(v) and f''(v) (the chain rule).
    pub fn lift(&self, f: f64, d1: f64, d2: f64) -> Jet2 {
        let g = scaled(&self.g, d1);
        let h = if self.h.is_empty() {
            Vec::new()
        } else {
            let n = self.g.len();
            let mut h = scaled(&self.h, d1);
            for i in 0..n {
                for j in 0..n {
                    h[i * n + j] += d2 * self.g[i] * self.g[j];
                }
            }
            h
        };
        Jet2 { v: f, g, h }
    }

    /// `f(self, o)` given f, its first partials (fx, fy) and second partials (fxx, fxy,
    /// fyy) at the values.
    pub fn lift2(&self, o: &Jet2, f: f64, d1: [f64; 2], d2: [f64; 3]) -> Jet2 {
        let a = self.lift(0.0, d1[0], d2[0]);
        let b = o.lift(0.0, d1[1], d2[2]);
        let mut out = a.add(&b);
        out.v = f;
        // The mixed term fxy (x' ⊗ y' + y' ⊗ x').
        let h_needed = !self.h.is_empty() || !o.h.is_empty();
        if h_needed && !self.g.is_empty() && !o.g.is_empty() {
            let n = self.g.len();
            if out.h.is_empty() {
                out.h = vec![0.0; n * n];
            }
            for i in 0..n {
                for j in 0..n {
                    out.h[i * n + j] += d2[1] * (self.g[i] * o.g[j] + o.g[i] * self.g[j]);
                }
            }
        }
        out
    }

    pub fn recip(&self) -> Jet2 {
        let v = self.v;
        self.lift(1.0 / v, -1.0 / (v * v), 2.0 / (v * v * v))
    }

    pub fn div(&self, o: &Jet2) -> Jet2 {
        if o.g.is_empty() {
            return self.scale(1.0 / o.v);
        }
        self.mul(&o.recip())
    }

    /// `self^n` for an integer n (repeated products keep it exact for negative bases).
    pub fn powi(&self, n: i32) -> Jet2 {
        let v = self.v;
        let f = v.powi(n);
        let d1 = n as f64 * v.powi(n - 1);
        let d2 = (n as f64) * (n as f64 - 1.0) * v.powi(n - 2);
        self.lift(
            f,
            if n == 0 { 0.0 } else { d1 },
            if n == 0 || n == 1 { 0.0 } else { d2 },
        )
    }

    pub fn sqrt(&self) -> Jet2 {
        let s = self.v.sqrt();
        self.lift(s, 0.5 / s, -0.25 / (s * self.v))
    }

    /// The derivative with respect to variable `i`, one order lower.
    pub fn derivative(&self, i: usize) -> Jet2 {
        let n = self.g.len();
        if n == 0 {
            return Jet2::c(0.0);
        }
        let g = if self.h.is_empty() {
            Vec::new()
        } else {
            self.h[i * n..(i + 1) * n].to_vec()
        };
        Jet2 {
            v: self.g[i],
            g,
            h: Vec::new(),
        }
    }

    /// Keeps the derivatives of the first `m` variables.
    pub fn project(&self, m: usize) -> Jet2 {
        let n = self.g.len();
        if n <= m {
            return self.clone();
        }
        let h = if self.h.is_empty() {
            Vec::new()
        } else {
            (0..m)
                .flat_map(|i| self.h[i * n..i * n + m].to_vec())
                .collect()
        };
        Jet2 {
            v: self.v,
            g: self.g[..m].to_vec(),
            h,
        }
    }
}

/// A matrix of jets, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct JMat {
    pub rows: usize,
    pub cols: usize,
    pub data: Vec<Jet2>,
}

impl JMat {
    pub fn from_fn(rows: usize, cols: usize, f: impl Fn(usize, usize) -> Jet2) -> Self {
        let mut data = Vec::with_capacity(rows * cols);
        for i in 0..rows {
            for j in 0..cols {
                data.push(f(i, j));
            }
        }
        JMat { rows, cols, data }
    }

    pub fn zeros(rows: usize, cols: usize) -> Self {
        JMat::from_fn(rows, cols, |_, _| Jet2::c(0.0))
    }

    pub fn eye(n: usize) -> Self {
        JMat::from_fn(n, n, |i, j| Jet2::c(if i == j { 1.0 } else { 0.0 }))
    }

    pub fn scalar(x: Jet2) -> Self {
        JMat {
            rows: 1,
            cols: 1,
            data: vec![x],
        }
    }

    /// Constants from a matrix of numbers.
    pub fn from_values(m: &DMatrix<f64>) -> Self {
        JMat::from_fn(m.nrows(), m.ncols(), |i, j| Jet2::c(m[(i, j)]))
    }

    pub fn at(&self, i: usize, j: usize) -> &Jet2 {
        &self.data[i * self.cols + j]
    }

    /// The values (derivatives dropped).
    pub fn values(&self) -> DMatrix<f64> {
        DMatrix::from_fn(self.rows, self.cols, |i, j| self.at(i, j).v)
    }

    /// `∂/∂x_a` of every entry as a matrix of numbers.
    pub fn partial(&self, a: usize) -> DMatrix<f64> {
        DMatrix::from_fn(self.rows, self.cols, |i, j| {
            self.at(i, j).g.get(a).copied().unwrap_or(0.0)
        })
    }

    /// `∂²/∂x_a∂x_b` of every entry (n variables).
    pub fn partial2(&self, a: usize, b: usize, n: usize) -> DMatrix<f64> {
        DMatrix::from_fn(self.rows, self.cols, |i, j| {
            self.at(i, j).h.get(a * n + b).copied().unwrap_or(0.0)
        })
    }

    /// No entry has derivatives.
    pub fn is_constant(&self) -> bool {
        self.data.iter().all(Jet2::is_constant)
    }

    /// The number of variables and the order of the jets (0 for constants).
    pub fn order(&self) -> (usize, usize) {
        let n = self.data.iter().map(|x| x.g.len()).max().unwrap_or(0);
        let second = self.data.iter().any(|x| !x.h.is_empty());
        (
            n,
            if n == 0 {
                0
            } else if second {
                2
            } else {
                1
            },
        )
    }

    pub fn map(&self, f: impl Fn(&Jet2) -> Jet2) -> JMat {
        JMat {
            rows: self.rows,
            cols: self.cols,
            data: self.data.iter().map(f).collect(),
        }
    }

    pub fn transpose(&self) -> JMat {
        JMat::from_fn(self.cols, self.rows, |i, j| self.at(j, i).clone())
    }

    pub fn zip(&self, o: &JMat, f: impl Fn(&Jet2, &Jet2) -> Jet2) -> JMat {
        JMat {
            rows: self.rows,
            cols: self.cols,
            data: self
                .data
                .iter()
                .zip(&o.data)
                .map(|(a, b)| f(a, b))
                .collect(),
        }
    }

    /// The matrix product (sizes checked by the caller).
    pub fn matmul(&self, o: &JMat) -> JMat {
        JMat::from_fn(self.rows, o.cols, |i, j| {
            let mut s = Jet2::c(0.0);
            for k in 0..self.cols {
                let (a, b) = (self.at(i, k), o.at(k, j));
                if (a.v == 0.0 && a.g.is_empty()) || (b.v == 0.0 && b.g.is_empty()) {
                    continue;
                }
                s.add_assign(&a.mul(b));
            }
            s
        })
    }

    /// The rebuilt jet matrix with values `v` and derivatives from `parts` (first and
    /// second, in the layout of [`crate::define::Tangent`]).
    pub fn from_parts(v: &DMatrix<f64>, first: &[DMatrix<f64>], second: &[DMatrix<f64>]) -> JMat {
        let n = first.len();
        JMat::from_fn(v.nrows(), v.ncols(), |i, j| Jet2 {
            v: v[(i, j)],
            g: first.iter().map(|d| d[(i, j)]).collect(),
            h: if n > 0 {
                second.iter().map(|d| d[(i, j)]).collect()
            } else {
                Vec::new()
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn products_and_chain_rule_to_second_order() {
        // f(x, y) = sin(x y) at (0.3, 0.7): f_x = y cos, f_xy = cos − x y sin.
        let (x, y) = (Jet2::var(0.3, 0, 2, 2), Jet2::var(0.7, 1, 2, 2));
        let p = x.mul(&y);
        let f = p.lift(p.v.sin(), p.v.cos(), -p.v.sin());
        let (c, s) = (0.21f64.cos(), 0.21f64.sin());
        assert!((f.g[0] - 0.7 * c).abs() < 1e-15);
        assert!((f.h[1] - (c - 0.21 * s)).abs() < 1e-15);
        assert_eq!(f.h[1], f.h[2]);
        assert!((f.h[0] + 0.49 * s).abs() < 1e-15);
        let d = f.derivative(0);
        assert_eq!((d.v, d.g.len()), (f.g[0], 2));
        let q = x.div(&y);
        assert!((q.h[3] - 2.0 * 0.3 / 0.7f64.powi(3)).abs() < 1e-14);
    }
}
