//! The display order of the terms of an expression: constant harmonic first, then by
//! frequency (cos before sin), then by monomial, variables compared by kind and name.
//! The printers ([`super::print`]) and the quotients ([`super::ratfun`]) both sort by it.

use std::cmp::Ordering;

use super::expr::{Freq, Harmonic, Key, Monomial, VarKind};

/// A monomial's variables by kind and name, with their powers.
fn display_key(m: &Monomial) -> Vec<(VarKind, u32)> {
    let mut f: Vec<_> = m.factors().iter().map(|&(v, e)| (v.kind(), e)).collect();
    f.sort();
    f
}

/// The sort key of a term's display order (see [`term_order`]); sorting by cached
/// keys avoids rebuilding them (and looking up variable names) at every comparison.
pub(crate) type TermKey = (bool, Option<Freq>, u8, Vec<(VarKind, u32)>);

/// The display sort key of a term.
pub(crate) fn term_key(k: &Key) -> TermKey {
    let (rank, freq) = match &k.1 {
        Harmonic::One => (0, None),
        Harmonic::Cos(f) => (1, Some(f.clone())),
        Harmonic::Sin(f) => (2, Some(f.clone())),
    };
    (rank > 0, freq, rank, display_key(&k.0))
}

/// Display order of terms: constant harmonic first, then by frequency (cos before
/// sin), then by monomial (variables compared by kind and name).
pub(crate) fn term_order(a: &Key, b: &Key) -> Ordering {
    term_key(a).cmp(&term_key(b))
}

/// The harmonic part of [`term_key`], borrowed.
pub(crate) fn harmonic_key(h: &Harmonic) -> (bool, Option<&Freq>, u8) {
    match h {
        Harmonic::One => (false, None, 0),
        Harmonic::Cos(f) => (true, Some(f), 1),
        Harmonic::Sin(f) => (true, Some(f), 2),
    }
}
