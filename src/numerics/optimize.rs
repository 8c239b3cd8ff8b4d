//! One-dimensional minimization: golden-section search on a bracket.

/// Golden-section iterations: each shrinks the bracket by 0.618, so brackets of width
/// 1/samples (a time grid of `time_scaling`) shrink below 1e-13.
pub const GOLDEN_ITERATIONS: usize = 64;

/// Golden-section search for the minimum of `f` on [a, b] (ends included).
pub fn golden(a: f64, b: f64, f: &mut dyn FnMut(f64) -> f64) -> (f64, f64) {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let (mut lo, mut hi) = (a, b);
    let mut x1 = hi - r * (hi - lo);
    let mut x2 = lo + r * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..GOLDEN_ITERATIONS {
        if hi - lo <= 1e-13 {
            break;
        }
        if f1 <= f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - r * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + r * (hi - lo);
            f2 = f(x2);
        }
    }
    let mut best = if f1 <= f2 { (x1, f1) } else { (x2, f2) };
    for e in [a, b] {
        let fe = f(e);
        if fe < best.1 {
            best = (e, fe);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn golden_finds_an_interior_minimum_and_an_end() {
        let (x, v) = golden(0.0, 1.0, &mut |x| (x - 0.3) * (x - 0.3));
        assert!((x - 0.3).abs() < 1e-7 && v < 1e-14);
        let (x, _) = golden(0.0, 1.0, &mut |x| x);
        assert_eq!(x, 0.0);
    }
}
