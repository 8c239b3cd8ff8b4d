//! The jets as they were before [`super::Grad`] (gradients in `Vec<f64>`), kept for
//! the test that the inline gradients give the same numbers bit for bit.

#![allow(dead_code)]

use super::Jet2;

#[derive(Clone, Debug, PartialEq, Default)]
pub struct OldJet {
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

impl OldJet {
    /// A constant.
    pub fn c(v: f64) -> Self {
        OldJet {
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
        OldJet { v, g, h }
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

    pub fn add(&self, o: &OldJet) -> OldJet {
        OldJet {
            v: self.v + o.v,
            g: plus(&self.g, &o.g, 1.0),
            h: plus(&self.h, &o.h, 1.0),
        }
    }

    /// `*self = self.add(o)` in place: the same sums, without new vectors.
    pub fn add_assign(&mut self, o: &OldJet) {
        self.v += o.v;
        accumulate(&mut self.g, &o.g);
        accumulate(&mut self.h, &o.h);
    }

    pub fn sub(&self, o: &OldJet) -> OldJet {
        OldJet {
            v: self.v - o.v,
            g: plus(&self.g, &o.g, -1.0),
            h: plus(&self.h, &o.h, -1.0),
        }
    }

    pub fn neg(&self) -> OldJet {
        self.scale(-1.0)
    }

    pub fn scale(&self, s: f64) -> OldJet {
        OldJet {
            v: s * self.v,
            g: scaled(&self.g, s),
            h: scaled(&self.h, s),
        }
    }

    pub fn mul(&self, o: &OldJet) -> OldJet {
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
        OldJet {
            v: self.v * o.v,
            g,
            h,
        }
    }

    /// `f(self)` given f(v), f'(v) and f''(v) (the chain rule).
    pub fn lift(&self, f: f64, d1: f64, d2: f64) -> OldJet {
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
        OldJet { v: f, g, h }
    }

    /// `f(self, o)` given f, its first partials (fx, fy) and second partials (fxx, fxy,
    /// fyy) at the values.
    pub fn lift2(&self, o: &OldJet, f: f64, d1: [f64; 2], d2: [f64; 3]) -> OldJet {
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

    pub fn recip(&self) -> OldJet {
        let v = self.v;
        self.lift(1.0 / v, -1.0 / (v * v), 2.0 / (v * v * v))
    }

    pub fn div(&self, o: &OldJet) -> OldJet {
        if o.g.is_empty() {
            return self.scale(1.0 / o.v);
        }
        self.mul(&o.recip())
    }

    /// `self^n` for an integer n (repeated products keep it exact for negative bases).
    pub fn powi(&self, n: i32) -> OldJet {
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

    pub fn sqrt(&self) -> OldJet {
        let s = self.v.sqrt();
        self.lift(s, 0.5 / s, -0.25 / (s * self.v))
    }

    /// The derivative with respect to variable `i`, one order lower.
    pub fn derivative(&self, i: usize) -> OldJet {
        let n = self.g.len();
        if n == 0 {
            return OldJet::c(0.0);
        }
        let g = if self.h.is_empty() {
            Vec::new()
        } else {
            self.h[i * n..(i + 1) * n].to_vec()
        };
        OldJet {
            v: self.g[i],
            g,
            h: Vec::new(),
        }
    }

    /// Keeps the derivatives of the first `m` variables.
    pub fn project(&self, m: usize) -> OldJet {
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
        OldJet {
            v: self.v,
            g: self.g[..m].to_vec(),
            h,
        }
    }
}

/// A small deterministic generator (xorshift64*) for the random jets of the test.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn real(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
    }
}

/// A random jet over n variables (order 0, 1 or 2) in both representations.
fn random_pair(r: &mut Rng, n: usize) -> (Jet2, OldJet) {
    let v = r.real();
    let order = if n == 0 { 0 } else { r.below(3) };
    let g: Vec<f64> = if order >= 1 {
        (0..n).map(|_| r.real()).collect()
    } else {
        Vec::new()
    };
    let h: Vec<f64> = if order >= 2 {
        (0..n * n).map(|_| r.real()).collect()
    } else {
        Vec::new()
    };
    let new = Jet2 {
        v,
        g: g.iter().copied().collect(),
        h: h.clone(),
    };
    (new, OldJet { v, g, h })
}

fn same(a: &Jet2, b: &OldJet) -> bool {
    let bits = |x: &[f64]| x.iter().map(|y| y.to_bits()).collect::<Vec<_>>();
    a.v.to_bits() == b.v.to_bits() && bits(&a.g) == bits(&b.g) && bits(&a.h) == bits(&b.h)
}

/// One random operation on (x, y) in both representations.
fn step(r: &mut Rng, x: &(Jet2, OldJet), y: &(Jet2, OldJet)) -> (Jet2, OldJet) {
    let ((a, oa), (b, ob)) = (x, y);
    let s = r.real();
    match r.below(13) {
        0 => (a.add(b), oa.add(ob)),
        1 => (a.sub(b), oa.sub(ob)),
        2 => (a.mul(b), oa.mul(ob)),
        3 => (a.scale(s), oa.scale(s)),
        4 => (a.neg(), oa.neg()),
        5 => (a.lift(s, 0.5 * s, -s), oa.lift(s, 0.5 * s, -s)),
        6 => (
            a.lift2(b, s, [s, 1.5], [0.3, s, -0.7]),
            oa.lift2(ob, s, [s, 1.5], [0.3, s, -0.7]),
        ),
        7 => (a.div(b), oa.div(ob)),
        8 => (a.powi(3), oa.powi(3)),
        9 => (a.abs_sqrt(), oa.abs_sqrt()),
        10 => {
            let (mut c, mut oc) = (a.clone(), oa.clone());
            c.add_assign(b);
            oc.add_assign(ob);
            (c, oc)
        }
        11 => {
            let i = r.below(a.g.len().max(1));
            (a.derivative(i), oa.derivative(i))
        }
        _ => {
            let m = r.below(a.g.len() + 1);
            (a.project(m), oa.project(m))
        }
    }
}

impl Jet2 {
    fn abs_sqrt(&self) -> Jet2 {
        Jet2 {
            v: self.v.abs() + 0.5,
            ..self.clone()
        }
        .sqrt()
    }
}

impl OldJet {
    fn abs_sqrt(&self) -> OldJet {
        OldJet {
            v: self.v.abs() + 0.5,
            ..self.clone()
        }
        .sqrt()
    }
}

#[test]
fn inline_gradients_give_the_vector_jets_numbers_bit_for_bit() {
    let mut r = Rng(0x9e37_79b9_7f4a_7c15);
    let mut checked = 0;
    for _ in 0..2000 {
        let n = r.below(8);
        let mut pool: Vec<(Jet2, OldJet)> = (0..4).map(|_| random_pair(&mut r, n)).collect();
        // Constants mixed with jets: the empty-gradient branches of every rule.
        pool.push(random_pair(&mut r, 0));
        for _ in 0..12 {
            let (i, j) = (r.below(pool.len()), r.below(pool.len()));
            let out = step(&mut r, &pool[i], &pool[j]);
            assert!(same(&out.0, &out.1), "{:?} vs {:?}", out.0, out.1);
            checked += 1;
            // A projection has fewer variables: checked, never mixed with the others.
            if out.0.g.is_empty() || out.0.g.len() == n {
                pool.push(out);
            }
        }
    }
    assert!(checked >= 20_000);
}
