//! The interval of a scalar x allowed by one two-sided bound on an affine expression:
//! lower ≤ a x + c ≤ upper.

/// The ends of {x : lower ≤ a x + c ≤ upper} for a ≠ 0, in order: ((lower − c)/a,
/// (upper − c)/a), swapped when a < 0. The caller decides when a counts as 0 (the set is
/// then empty or all of ℝ).
pub fn affine(a: f64, c: f64, lower: f64, upper: f64) -> (f64, f64) {
    let (l, u) = ((lower - c) / a, (upper - c) / a);
    if a < 0.0 {
        (u, l)
    } else {
        (l, u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ends_are_ordered_whatever_the_sign_of_a() {
        assert_eq!(affine(2.0, 1.0, -5.0, 5.0), (-3.0, 2.0));
        assert_eq!(affine(-2.0, 1.0, -5.0, 5.0), (-2.0, 3.0));
    }

    #[test]
    fn subtracting_a_negated_offset_is_bit_equal_to_adding_it() {
        // cooperative writes (−U/M + g)/u: the same bits as (−U/M − (−g))/u.
        let (u, m, g, d) = (100.0_f64, 7.3_f64, -9.81_f64, 0.6_f64);
        let (lo, hi) = affine(d, -g, -u / m, u / m);
        assert_eq!(lo.to_bits(), ((-u / m + g) / d).to_bits());
        assert_eq!(hi.to_bits(), ((u / m + g) / d).to_bits());
    }
}
