//! Numerical methods that know nothing about robots or problem files (nalgebra only);
//! every solver and algorithm may use them.
//!
//! - [`svd`]: the one-sided Jacobi SVD, singular values, σ_min;
//! - [`pinv`]: pseudoinverses (rank-aware, weighted, damped);
//! - [`spd`]: symmetric positive definite tests, eigenvalue range, W^{-1/2};
//! - [`blocks`]: matrices and vectors stacked from blocks;
//! - [`ode`]: the Dormand–Prince 5(4) integrator with error control;
//! - [`jet`]: order-3 Taylor arithmetic (value and three time derivatives);
//! - [`roots`]: real roots of polynomials and of trigonometric polynomials;
//! - [`optimize`]: golden-section search;
//! - [`newton`]: Newton's method for square systems;
//! - [`boxqp`]: the weighted minimum-norm split of a load under box bounds;
//! - [`interval`]: the interval of x allowed by lower ≤ a x + c ≤ upper;
//! - [`lp`]: small dense linear programs (two-phase simplex, Bland's rule);
//! - [`fxhash`]: a small hasher for maps keyed by a few integers.

pub mod blocks;
pub mod boxqp;
pub mod fxhash;
pub mod interval;
pub mod jet;
pub mod lp;
pub mod newton;
pub mod ode;
pub mod optimize;
pub mod pinv;
pub mod roots;
pub mod spd;
pub mod svd;
