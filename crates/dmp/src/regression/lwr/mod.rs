//! Locally weighted regression of the shape weights w (Sections II-B and II-C, eqs 12-15,
//! Fig. 1).
//!
//! For a query `q`, every example `k` inside the kernel support gets the weight
//! `K_k = K(d(q, q_k))` of eq (13) with the metric of eqs (14)-(15) ([`Metric`], [`tricube`]),
//! and w solves the weighted least-squares problem of eq (12) over the rows of all those
//! examples. This module holds the kernel and metric, the per-example sufficient statistics
//! and the solve; [`crate::TaskLibrary`] composes it with GPR.
//!
//! # Exact and fast: sufficient statistics
//! The targets of eq (4) are affine in the goal and polynomial in tau:
//! `F_k = tau^2 y''_k + alpha_z tau y'_k + alpha_z beta_z y_k - alpha_z beta_z g`.
//! So the normal equations of eq (12), `sum_k K_k X_k^T X_k w = sum_k K_k X_k^T f_k`, are
//! assembled from per-example statistics computed once when the library is built:
//! `X_k^T X_k` (shared by all DOFs) and `X_k^T y''`, `X_k^T y'`, `X_k^T y`, `X_k^T 1` per DOF.
//! A query costs O(K N^2 + N^3 + D N^2) for K examples in the kernel support, independent of the
//! number of samples. [`TaskLibrary::reference_weights`](crate::TaskLibrary::reference_weights)
//! builds the rows from the raw samples instead; tests check that both agree to round-off.
//!
//! Two properties make the discrete query cheaper still, without changing the arithmetic
//! beyond round-off: with the default own-goal targets `X_k^T f_k` does not depend on the query
//! and is combined once per example at build time; and a row of eq (6) is a window of about
//! ten consecutive basis functions, so every `X_k^T X_k`, their kernel-weighted sum and its
//! Cholesky factor are band matrices (bandwidth = window - 1,
//! [`BandMatrix`](crate::regression::normal::BandMatrix)): the query costs
//! O(K N b + N b^2 + D N b) for bandwidth b.
//!
//! # Which tau and g go into the targets f_k
//! Section II-B says f_k "can be computed as in (4) but using the generalized tau and g". Read
//! literally ([`GoalReading::Literal`]) the generalized goal g* enters every f_k as the same
//! constant, cancels against the g* the DMP is run with, and the movement ends at the
//! kernel-weighted average of the example goals instead of at g*. The default
//! ([`GoalReading::OwnGoal`]) builds each f_k with its own example's g_k and tau_k, in that
//! example's own normalised time (phase `exp(-alpha_x t / tau_k)`): the shape is then learnt
//! relative to each example's goal and the generalized DMP, run with g* and tau*, ends at g*.
//! Both readings use each example's own phase, so the statistics stay exact. `dmplab repro`
//! compares them.
//!
//! # Periodic movements: Fig. 1 as a batch solve
//! Fig. 1 runs recursive least squares with forgetting factor lambda (eqs 8-9, P0 = I, w0 = 0)
//! over ALL samples of ALL examples, merged in order of their phase, with rows and targets scaled
//! by K_k. After the T merged samples its result minimises
//! `sum_s lambda^(T-s) K_{k(s)}^2 (x_s^T w - f_s)^2 + lambda^T ||w||^2`,
//! whose normal equations again add up per example:
//! `(sum_k K_k^2 A_k + lambda^T I) w = sum_k K_k^2 b_k`, with `A_k`, `b_k` accumulated with the
//! weights `lambda^(T - position)` of the example's samples in the merged order. That order
//! depends on the phases alone, not on the query, so the statistics are computed once.
//! [`TaskLibrary::recursive_periodic_weights`](crate::TaskLibrary::recursive_periodic_weights)
//! runs Fig. 1 literally; tests check agreement.

mod axis_neighbours;
mod metric;
mod solve;
pub(crate) mod statistics;

pub(crate) use metric::check_bandwidth;
pub use metric::{COORDINATE_TOLERANCE, Metric, coordinate_spacing, query_scales, tricube};
pub(crate) use solve::LocalRegression;
pub use solve::{GoalReading, LocalModel};
