//! Saturation in the null space (SNS; Flacco, De Luca, Khatib), at any level: the
//! command x solving J x = s b within lower ≤ x ≤ upper, saturating one joint per
//! iteration (the most critical one) and scaling the task (s < 1) only when the task
//! cannot be realized within the bounds; and the task scaling factor of a command
//! split into a task part and a fixed part.
//!
//! Iteration: x = x_N + (J W)# (s b − J x_N), W = diag(enabled joints), x_N the
//! saturated values. See: Robotics 2, 29 Mar 2017, Ex. 3 (velocity level) and
//! 19 Apr 2023, Ex. 1 (acceleration level).

use crate::numerics::pinv::pinv;
use nalgebra::{DMatrix, DVector};

/// Slack on the bounds for rounding.
const EPS: f64 = 1e-9;

/// One iteration of SNS.
#[derive(Debug, Clone, PartialEq)]
pub struct SnsStep {
    /// The command computed in this iteration.
    pub x: DVector<f64>,
    /// The joints (0-based) outside their bounds.
    pub violated: Vec<usize>,
    /// The joint saturated at the end of the iteration and the value it takes.
    pub saturated: Option<(usize, f64)>,
    /// The largest task scaling factor that fits the bounds with this iteration's set.
    pub scale: f64,
}

/// The outcome of SNS.
#[derive(Debug, Clone, PartialEq)]
pub struct Sns {
    pub x: DVector<f64>,
    /// Task scaling s ∈ [0, 1] (1: the task is realized).
    pub scale: f64,
    /// The saturated joints and their values, in the order they were saturated.
    pub saturated: Vec<(usize, f64)>,
    pub steps: Vec<SnsStep>,
}

/// The largest s ≤ 1 with lower ≤ s a + c ≤ upper, and the most critical joint (the
/// one whose bound stops s); `None` when no s ≥ 0 fits (c alone violates a bound).
pub fn scaling_factor(
    a: &DVector<f64>,
    c: &DVector<f64>,
    lower: &DVector<f64>,
    upper: &DVector<f64>,
) -> (Option<f64>, Option<usize>) {
    let (mut smax, mut smin, mut critical) = (f64::INFINITY, f64::NEG_INFINITY, None);
    for i in 0..a.len() {
        if a[i].abs() <= 1e-12 {
            if c[i] < lower[i] - EPS || c[i] > upper[i] + EPS {
                return (None, Some(i));
            }
            continue;
        }
        let (lo, hi) = ((lower[i] - c[i]) / a[i], (upper[i] - c[i]) / a[i]);
        let (lo, hi) = if a[i] > 0.0 { (lo, hi) } else { (hi, lo) };
        if hi < smax {
            smax = hi;
            critical = Some(i);
        }
        smin = smin.max(lo);
    }
    if smin > smax + EPS || smax < -EPS {
        return (None, critical);
    }
    (Some(smax.clamp(0.0, 1.0)), critical)
}

fn outside(x: &DVector<f64>, lower: &DVector<f64>, upper: &DVector<f64>) -> Vec<usize> {
    (0..x.len())
        .filter(|&i| x[i] < lower[i] - EPS || x[i] > upper[i] + EPS)
        .collect()
}

/// The SNS iteration state: the enabled joints, the saturated values x_N and the task
/// scaling s, with the best scaled set seen so far (its factor, joints and x_N).
struct State {
    enabled: Vec<bool>,
    x_n: DVector<f64>,
    s: f64,
    best: (f64, Vec<bool>, DVector<f64>),
    saturated: Vec<(usize, f64)>,
    steps: Vec<SnsStep>,
}

/// The problem SNS solves: J x = s b within lower ≤ x ≤ upper.
struct Setup<'a> {
    j: &'a DMatrix<f64>,
    b: &'a DVector<f64>,
    lower: &'a DVector<f64>,
    upper: &'a DVector<f64>,
}

impl Setup<'_> {
    /// x = x_N + (J W)# (s b − J x_N), W = diag(enabled), with (J W)# and its rank.
    fn command(
        &self,
        enabled: &[bool],
        x_n: &DVector<f64>,
        s: f64,
    ) -> (DVector<f64>, DMatrix<f64>, usize) {
        let n = self.j.ncols();
        let w = DMatrix::from_diagonal(&DVector::from_iterator(
            n,
            enabled.iter().map(|e| if *e { 1.0 } else { 0.0 }),
        ));
        let (p, rank) = pinv(&(self.j * w));
        let x = x_n + &p * (self.b * s - self.j * x_n);
        (x, p, rank)
    }
}

/// SNS for J x = b under lower ≤ x ≤ upper (lower ≤ 0 ≤ upper assumed by the caller).
pub fn sns(j: &DMatrix<f64>, b: &DVector<f64>, lower: &DVector<f64>, upper: &DVector<f64>) -> Sns {
    let n = j.ncols();
    let pb = Setup { j, b, lower, upper };
    let full_rank = pinv(j).1;
    let mut st = State {
        enabled: vec![true; n],
        x_n: DVector::zeros(n),
        s: 1.0,
        best: (0.0, vec![true; n], DVector::zeros(n)),
        saturated: Vec::new(),
        steps: Vec::new(),
    };
    loop {
        if let Some(x) = sns_step(&pb, &mut st) {
            return finish(st, x);
        }
        let (_, _, rank) = pb.command(&st.enabled, &st.x_n, st.s);
        if rank < full_rank {
            // The task cannot be realized: go back to the best scaled solution.
            st.s = st.best.0;
            st.enabled = st.best.1.clone();
            st.x_n = st.best.2.clone();
            st.saturated = (0..n)
                .filter(|i| !st.enabled[*i])
                .map(|i| (i, st.x_n[i]))
                .collect();
            let (x, _, _) = pb.command(&st.enabled, &st.x_n, st.s);
            st.steps.push(SnsStep {
                x: x.clone(),
                violated: outside(&x, lower, upper),
                saturated: None,
                scale: st.s,
            });
            return finish(st, x);
        }
    }
}

/// One SNS iteration: the command with the current set; `Some(x)` when it is within the
/// bounds, else the most critical joint is saturated at the bound it crosses (`None`).
fn sns_step(pb: &Setup, st: &mut State) -> Option<DVector<f64>> {
    let (x, p, _) = pb.command(&st.enabled, &st.x_n, st.s);
    let violated = outside(&x, pb.lower, pb.upper);
    if violated.is_empty() {
        st.steps.push(SnsStep {
            x: x.clone(),
            violated,
            saturated: None,
            scale: st.s,
        });
        return Some(x);
    }
    let a = &p * pb.b;
    let c = &x - &a * st.s;
    let (factor, critical) = scaling_factor(&a, &c, pb.lower, pb.upper);
    let factor = factor.unwrap_or(0.0);
    if factor > st.best.0 {
        st.best = (factor, st.enabled.clone(), st.x_n.clone());
    }
    let jc = critical
        .filter(|i| violated.contains(i))
        .unwrap_or(violated[0]);
    let value = if x[jc] > pb.upper[jc] {
        pb.upper[jc]
    } else {
        pb.lower[jc]
    };
    st.enabled[jc] = false;
    st.x_n[jc] = value;
    st.saturated.push((jc, value));
    st.steps.push(SnsStep {
        x,
        violated,
        saturated: Some((jc, value)),
        scale: factor,
    });
    None
}

fn finish(st: State, x: DVector<f64>) -> Sns {
    Sns {
        x,
        scale: st.s,
        saturated: st.saturated,
        steps: st.steps,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stretched_4r_saturates_joints_3_then_2() {
        // See: Robotics 2, 29 Mar 2017, Ex. 3 (J at q = 0, l = 0.5, v = (0, 10)).
        let j = DMatrix::from_row_slice(2, 4, &[0.0, 0.0, 0.0, 0.0, 2.0, 1.5, 1.0, 0.5]);
        let b = DVector::from_vec(vec![0.0, 10.0]);
        let v = DVector::from_vec(vec![4.0, 2.0, 1.0, 1.0]);
        let r = sns(&j, &b, &(-&v), &v);
        assert_eq!(r.scale, 1.0);
        assert_eq!(r.saturated, vec![(2, 1.0), (1, 2.0)]);
        let want = [2.8235, 2.0, 1.0, 0.7059];
        for (x, w) in r.x.iter().zip(want) {
            assert!((x - w).abs() < 1e-4);
        }
        assert!((&j * &r.x - &b).norm() < 1e-12);
    }

    #[test]
    fn an_infeasible_task_is_scaled_and_still_respects_every_bound() {
        let j = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
        let b = DVector::from_vec(vec![5.0]);
        let v = DVector::from_vec(vec![1.0, 2.0]);
        let r = sns(&j, &b, &(-&v), &v);
        assert!((r.scale - 0.6).abs() < 1e-12);
        assert!((&j * &r.x - &b * r.scale).norm() < 1e-12);
        assert!(r.x.iter().zip(v.iter()).all(|(x, v)| x.abs() <= v + 1e-12));
    }
}
