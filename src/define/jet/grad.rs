//! The gradient of a [`super::Jet2`]: a vector of f64 held inline up to [`INLINE`]
//! entries (no heap allocation for the jets of an `nsolve` over up to four unknowns or
//! a `jacobian` over up to four joints), on the heap beyond. It derefs to `[f64]`, so
//! every operation on it is the slice's: the numbers are those of a `Vec<f64>`.

use std::ops::{Deref, DerefMut};

/// The longest gradient kept inline.
pub const INLINE: usize = 4;

/// A gradient (length n ≥ 0); empty means zero derivatives.
#[derive(Clone)]
pub struct Grad(Repr);

#[derive(Clone)]
enum Repr {
    /// The first `len` entries of the array.
    Inline(u8, [f64; INLINE]),
    Heap(Vec<f64>),
}

impl Grad {
    /// The empty gradient.
    pub const fn new() -> Self {
        Grad(Repr::Inline(0, [0.0; INLINE]))
    }

    /// n zeros.
    pub fn zeros(n: usize) -> Self {
        if n <= INLINE {
            Grad(Repr::Inline(n as u8, [0.0; INLINE]))
        } else {
            Grad(Repr::Heap(vec![0.0; n]))
        }
    }

    /// The entries as a slice.
    pub fn as_slice(&self) -> &[f64] {
        match &self.0 {
            Repr::Inline(n, a) => &a[..*n as usize],
            Repr::Heap(v) => v,
        }
    }

    fn as_mut_slice(&mut self) -> &mut [f64] {
        match &mut self.0 {
            Repr::Inline(n, a) => &mut a[..*n as usize],
            Repr::Heap(v) => v,
        }
    }

    /// Keeps the first `n` entries (as `Vec::truncate`).
    pub fn truncate(&mut self, n: usize) {
        match &mut self.0 {
            Repr::Inline(len, _) => *len = (*len).min(n as u8),
            Repr::Heap(v) => v.truncate(n),
        }
    }

    /// Appends one entry (as `Vec::push`).
    pub fn push(&mut self, x: f64) {
        match &mut self.0 {
            Repr::Inline(len, a) if (*len as usize) < INLINE => {
                a[*len as usize] = x;
                *len += 1;
            }
            Repr::Inline(len, a) => {
                let mut v = Vec::with_capacity(2 * INLINE);
                v.extend_from_slice(&a[..*len as usize]);
                v.push(x);
                self.0 = Repr::Heap(v);
            }
            Repr::Heap(v) => v.push(x),
        }
    }
}

impl Default for Grad {
    fn default() -> Self {
        Grad::new()
    }
}

impl Deref for Grad {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        self.as_slice()
    }
}

impl DerefMut for Grad {
    fn deref_mut(&mut self) -> &mut [f64] {
        self.as_mut_slice()
    }
}

impl FromIterator<f64> for Grad {
    fn from_iter<I: IntoIterator<Item = f64>>(iter: I) -> Self {
        let mut g = Grad::new();
        g.extend(iter);
        g
    }
}

impl Extend<f64> for Grad {
    fn extend<I: IntoIterator<Item = f64>>(&mut self, iter: I) {
        for x in iter {
            self.push(x);
        }
    }
}

impl From<Vec<f64>> for Grad {
    fn from(v: Vec<f64>) -> Self {
        if v.len() <= INLINE {
            v.into_iter().collect()
        } else {
            Grad(Repr::Heap(v))
        }
    }
}

impl PartialEq for Grad {
    fn eq(&self, o: &Grad) -> bool {
        self.as_slice() == o.as_slice()
    }
}

impl std::fmt::Debug for Grad {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.as_slice().fmt(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gradient_behaves_as_the_vector_of_its_entries() {
        for n in 0..10 {
            let v: Vec<f64> = (0..n).map(|i| i as f64 * 0.5 - 1.0).collect();
            let g: Grad = v.iter().copied().collect();
            assert_eq!(g.as_slice(), &v[..]);
            assert_eq!(Grad::from(v.clone()).as_slice(), &v[..]);
            assert_eq!(Grad::zeros(n).as_slice(), &vec![0.0; n][..]);
            for k in 0..=n + 1 {
                let (mut a, mut b) = (g.clone(), v.clone());
                a.truncate(k);
                b.truncate(k);
                a.push(7.0);
                b.push(7.0);
                assert_eq!(a.as_slice(), &b[..]);
                assert_eq!(format!("{a:?}"), format!("{b:?}"));
            }
        }
    }
}
