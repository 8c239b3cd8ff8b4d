//! Fixed-step RK4 of ẋ = A x + c from rest, stopped at the first state that diverges.
//!
//! One driver ([`simulate`]) over two steppers that do the same floating operations in
//! the same order: a state of up to [`MAX_FIXED`] components in arrays whose size is
//! known at compile time (the loops unrolled, the state in registers), and any larger
//! state in nalgebra vectors. Both compute (A y)_i as nalgebra's `gemv` does, column by
//! column: ((a_i1 y_1 + a_i2 y_2) + a_i3 y_3) + …, then + c_i, so the response has the
//! same bits whichever stepper runs.

use nalgebra::{DMatrix, DVector};

/// The largest state run by the fixed-size stepper.
const MAX_FIXED: usize = 8;

/// The simulated response: stored times and states (finite), and where it diverged.
pub struct Response {
    pub t: Vec<f64>,
    pub x: Vec<DVector<f64>>,
    /// (time [s], |x|∞ or None when not finite) of the first state past the limit.
    pub diverged: Option<(f64, Option<f64>)>,
}

/// ẋ = A x + c: the state matrix and the constant input.
#[derive(Clone, Copy)]
pub struct System<'a> {
    pub a: &'a DMatrix<f64>,
    pub c: &'a DVector<f64>,
}

/// One RK4 step of ẋ = A x + c.
pub fn rk4_step(ss: System, x: &DVector<f64>, h: f64) -> DVector<f64> {
    let mut out = DVector::zeros(x.len());
    Dynamic::new(ss).step(x, h, &mut out);
    out
}

/// The response from rest at the origin over [0, duration] (at most ~2000 stored
/// samples); stops at the first state that is not finite or has |x|∞ > `limit`.
pub fn simulate(ss: System, duration: f64, h: f64, limit: f64) -> Response {
    macro_rules! fixed {
        ($($n:literal)*) => {
            match ss.a.nrows() {
                $($n => drive(Fixed::<$n>::new(ss), duration, h, limit),)*
                _ => drive(Dynamic::new(ss), duration, h, limit),
            }
        };
    }
    const _: () = assert!(MAX_FIXED == 8);
    fixed!(1 2 3 4 5 6 7 8)
}

/// An RK4 stepper of ẋ = A x + c and its state.
trait Stepper {
    type X: Clone;
    /// The origin.
    fn zero(&self) -> Self::X;
    /// The components of a state.
    fn view(x: &Self::X) -> &[f64];
    /// out = x + (k1 + 2 k2 + 2 k3 + k4) h/6 with k1 = f(x), k2 = f(x + k1 h/2),
    /// k3 = f(x + k2 h/2), k4 = f(x + k3 h), f(x) = A x + c.
    fn step(&mut self, x: &Self::X, h: f64, out: &mut Self::X);
}

/// |x|∞ as nalgebra's `amax` folds it (f64::max from |x_1|, so a NaN is passed over).
fn amax(x: &[f64]) -> f64 {
    let mut m = x[0].abs();
    for v in &x[1..] {
        m = m.max(v.abs());
    }
    m
}

/// Whether a step's state stops the response: |x|∞ (`norm`) not finite or beyond
/// `limit`, or a component not finite (a NaN, which [`amax`] passes over).
fn stops(v: &[f64], norm: f64, limit: f64) -> bool {
    let mut finite = norm.is_finite();
    for x in v {
        finite &= x.is_finite();
    }
    !finite || norm > limit
}

/// The fixed-step loop: `steps` steps of duration / steps, every `steps / 2000`-th
/// state stored, stopped at the first state that is not finite or beyond `limit`.
fn drive<S: Stepper>(mut rk4: S, duration: f64, h: f64, limit: f64) -> Response {
    let steps = (duration / h).ceil().max(1.0) as usize;
    let h = duration / steps as f64;
    let every = (steps / 2000).max(1);
    let mut x = rk4.zero();
    let mut next = x.clone();
    let store = |x: &S::X| DVector::from_column_slice(S::view(x));
    let (mut t, mut xs) = (vec![0.0], vec![store(&x)]);
    // Steps left before the next stored state (`k % every == 0` without a division).
    let mut until_store = every;
    for k in 1..=steps {
        rk4.step(&x, h, &mut next);
        let v = S::view(&next);
        let norm = amax(v);
        if stops(v, norm, limit) {
            if t.last() != Some(&((k - 1) as f64 * h)) {
                t.push((k - 1) as f64 * h);
                xs.push(store(&x));
            }
            let diverged = Some((k as f64 * h, norm.is_finite().then_some(norm)));
            return Response { t, x: xs, diverged };
        }
        std::mem::swap(&mut x, &mut next);
        until_store -= 1;
        if until_store == 0 || k == steps {
            until_store = every;
            t.push(k as f64 * h);
            xs.push(store(&x));
        }
    }
    Response {
        t,
        x: xs,
        diverged: None,
    }
}

/// A state of N components: A by columns, c, in arrays.
struct Fixed<const N: usize> {
    cols: [[f64; N]; N],
    c: [f64; N],
}

impl<const N: usize> Fixed<N> {
    fn new(ss: System) -> Self {
        let mut cols = [[0.0; N]; N];
        for (j, col) in cols.iter_mut().enumerate() {
            col.copy_from_slice(ss.a.column(j).as_slice());
        }
        let mut c = [0.0; N];
        c.copy_from_slice(ss.c.as_slice());
        Fixed { cols, c }
    }

    /// A y + c, A y column by column as `gemv` sums it. Plain index loops over the
    /// constant N (no iterator adapters for the optimizer to see through, so the loops
    /// unroll in every build profile); the same products and sums in the same order.
    #[allow(clippy::needless_range_loop)]
    #[inline]
    fn f(&self, y: &[f64; N]) -> [f64; N] {
        let mut k = [0.0; N];
        for i in 0..N {
            k[i] = self.cols[0][i] * y[0];
        }
        for j in 1..N {
            let (col, yj) = (&self.cols[j], y[j]);
            for i in 0..N {
                k[i] += col[i] * yj;
            }
        }
        for i in 0..N {
            k[i] += self.c[i];
        }
        k
    }
}

impl<const N: usize> Stepper for Fixed<N> {
    type X = [f64; N];

    fn zero(&self) -> [f64; N] {
        [0.0; N]
    }

    fn view(x: &[f64; N]) -> &[f64] {
        x
    }

    fn step(&mut self, x: &[f64; N], h: f64, out: &mut [f64; N]) {
        let k1 = self.f(x);
        let k2 = self.f(&std::array::from_fn(|i| x[i] + k1[i] * (h / 2.0)));
        let k3 = self.f(&std::array::from_fn(|i| x[i] + k2[i] * (h / 2.0)));
        let k4 = self.f(&std::array::from_fn(|i| x[i] + k3[i] * h));
        for i in 0..N {
            let sum = k1[i] + k2[i] * 2.0 + k3[i] * 2.0 + k4[i];
            out[i] = x[i] + sum * (h / 6.0);
        }
    }
}

/// Any state: the stages kept between steps so that a response allocates nothing per
/// step; A y by nalgebra's `mul_to` (its `gemv`).
struct Dynamic<'a> {
    ss: System<'a>,
    k: [DVector<f64>; 4],
    y: DVector<f64>,
}

impl<'a> Dynamic<'a> {
    fn new(ss: System<'a>) -> Self {
        let z = || DVector::zeros(ss.a.nrows());
        Dynamic {
            ss,
            k: [z(), z(), z(), z()],
            y: z(),
        }
    }
}

impl Stepper for Dynamic<'_> {
    type X = DVector<f64>;

    fn zero(&self) -> DVector<f64> {
        DVector::zeros(self.ss.a.nrows())
    }

    fn view(x: &DVector<f64>) -> &[f64] {
        x.as_slice()
    }

    fn step(&mut self, x: &DVector<f64>, h: f64, out: &mut DVector<f64>) {
        let ss = self.ss;
        let f = |y: &DVector<f64>, k: &mut DVector<f64>| {
            ss.a.mul_to(y, k);
            *k += ss.c;
        };
        let [k1, k2, k3, k4] = &mut self.k;
        f(x, k1);
        self.y
            .zip_zip_apply(x, k1, |y, x, k| *y = x + k * (h / 2.0));
        f(&self.y, k2);
        self.y
            .zip_zip_apply(x, k2, |y, x, k| *y = x + k * (h / 2.0));
        f(&self.y, k3);
        self.y.zip_zip_apply(x, k3, |y, x, k| *y = x + k * h);
        f(&self.y, k4);
        for i in 0..x.len() {
            let sum = k1[i] + k2[i] * 2.0 + k3[i] * 2.0 + k4[i];
            out[i] = x[i] + sum * (h / 6.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reproducible stream of numbers in [-1, 1) (xorshift).
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    fn random_ss(rng: &mut Rng, n: usize) -> (DMatrix<f64>, DVector<f64>) {
        // Damped: A − 2·n·I keeps most responses bounded, a few entries scaled up so
        // that some diverge.
        let a = DMatrix::from_fn(n, n, |i, j| {
            let scale = if rng.next() > 0.9 { 40.0 } else { 3.0 };
            rng.next() * scale - if i == j { 2.0 * n as f64 } else { 0.0 }
        });
        let c = DVector::from_fn(n, |_, _| rng.next() * 5.0);
        (a, c)
    }

    fn same_bits(a: &Response, b: &Response) -> bool {
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        a.t.len() == b.t.len()
            && bits(&a.t) == bits(&b.t)
            && a.x
                .iter()
                .zip(&b.x)
                .all(|(x, y)| bits(x.as_slice()) == bits(y.as_slice()))
            && a.diverged.map(|(t, n)| (t.to_bits(), n.map(f64::to_bits)))
                == b.diverged.map(|(t, n)| (t.to_bits(), n.map(f64::to_bits)))
    }

    #[test]
    fn the_fixed_stepper_has_the_bits_of_nalgebras_gemv() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let mut diverged = 0;
        for n in 1..=MAX_FIXED {
            for _ in 0..25 {
                let (a, c) = random_ss(&mut rng, n);
                let ss = System { a: &a, c: &c };
                let (duration, h) = (1.0 + 4.0 * rng.next().abs(), 1e-3 + 0.05 * rng.next().abs());
                let fast = simulate(ss, duration, h, 1e3);
                let slow = drive(Dynamic::new(ss), duration, h, 1e3);
                assert!(same_bits(&fast, &slow), "n = {n}");
                diverged += usize::from(fast.diverged.is_some());
            }
        }
        assert!(
            diverged > 10 && diverged < 150,
            "{diverged} of 200 diverged"
        );
    }

    #[test]
    fn a_state_past_the_fixed_size_runs_on_nalgebra() {
        let mut rng = Rng(7);
        let (a, c) = random_ss(&mut rng, MAX_FIXED + 2);
        let ss = System { a: &a, c: &c };
        let r = simulate(ss, 2.0, 1e-2, 1e6);
        let one = rk4_step(ss, &DVector::zeros(MAX_FIXED + 2), 2.0 / 200.0);
        assert_eq!(r.x[1].as_slice(), one.as_slice());
    }

    #[test]
    fn amax_folds_as_nalgebra_does() {
        for v in [
            vec![1.0, -3.0, 2.0],
            vec![f64::NAN, -3.0, 2.0],
            vec![1.0, f64::NAN, 2.0],
            vec![-0.0],
            vec![f64::NEG_INFINITY, 1.0],
        ] {
            let d = DVector::from_vec(v.clone());
            assert_eq!(amax(&v).to_bits(), d.amax().to_bits(), "{v:?}");
        }
    }
}
