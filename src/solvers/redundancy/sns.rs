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

/// SNS for J x = b under lower ≤ x ≤ upper (lower ≤ 0 ≤ upper assumed by the caller).
pub fn sns(j: &DMatrix<f64>, b: &DVector<f64>, lower: &DVector<f64>, upper: &DVector<f64>) -> Sns {
    let n = j.ncols();
    let full_rank = pinv(j).1;
    let mut enabled = vec![true; n];
    let mut x_n = DVector::zeros(n);
    let mut s = 1.0;
    let mut best: (f64, Vec<bool>, DVector<f64>) = (0.0, enabled.clone(), x_n.clone());
    let mut steps = Vec::new();
    let mut saturated = Vec::new();
    let command = |enabled: &[bool], x_n: &DVector<f64>, s: f64| {
        let w = DMatrix::from_diagonal(&DVector::from_iterator(
            n,
            enabled.iter().map(|e| if *e { 1.0 } else { 0.0 }),
        ));
        let jw = j * w;
        let (p, rank) = pinv(&jw);
        let x = x_n + &p * (b * s - j * x_n);
        (x, p, rank)
    };
    loop {
        let (x, p, _) = command(&enabled, &x_n, s);
        let violated = outside(&x, lower, upper);
        if violated.is_empty() {
            steps.push(SnsStep {
                x: x.clone(),
                violated,
                saturated: None,
                scale: s,
            });
            return Sns {
                x,
                scale: s,
                saturated,
                steps,
            };
        }
        let a = &p * b;
        let c = &x - &a * s;
        let (factor, critical) = scaling_factor(&a, &c, lower, upper);
        let factor = factor.unwrap_or(0.0);
        if factor > best.0 {
            best = (factor, enabled.clone(), x_n.clone());
        }
        // Saturate the most critical joint at the bound it crosses.
        let jc = critical
            .filter(|i| violated.contains(i))
            .unwrap_or(violated[0]);
        let value = if x[jc] > upper[jc] {
            upper[jc]
        } else {
            lower[jc]
        };
        enabled[jc] = false;
        x_n[jc] = value;
        saturated.push((jc, value));
        steps.push(SnsStep {
            x,
            violated,
            saturated: Some((jc, value)),
            scale: factor,
        });
        let (_, _, rank) = command(&enabled, &x_n, s);
        if rank < full_rank {
            // The task cannot be realized: go back to the best scaled solution.
            s = best.0;
            enabled = best.1.clone();
            x_n = best.2.clone();
            saturated = (0..n)
                .filter(|i| !enabled[*i])
                .map(|i| (i, x_n[i]))
                .collect();
            let (x, _, _) = command(&enabled, &x_n, s);
            steps.push(SnsStep {
                x: x.clone(),
                violated: outside(&x, lower, upper),
                saturated: None,
                scale: s,
            });
            return Sns {
                x,
                scale: s,
                saturated,
                steps,
            };
        }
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
