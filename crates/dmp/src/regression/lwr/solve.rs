//! The kernel weights of a query and the weighted least-squares solve of eq (12) (or of
//! Fig. 1's batch form) from the per-example statistics.

use faer::Mat;

use super::metric::{Metric, tricube};
use super::statistics::{ExampleStats, add_targets_rhs, discrete_stats, periodic_stats};
use crate::error::{Error, Result};
use crate::generalize::library::Example;
use crate::primitive::basis::{DiscreteBasis, PeriodicBasis};
use crate::primitive::dmp::Weights;
use crate::primitive::gains::Gains;
use crate::regression::normal::{BandMatrix, add_weighted, solve_spd, weights_from_basis_major};

/// Which goal and tau the LWR targets f_k are built with (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum GoalReading {
    /// Each example's own g_k and tau_k (default): the movement ends at the generalized g*.
    #[default]
    OwnGoal,
    /// The generalized g* and tau* in every f_k, as Section II-B reads literally.
    Literal,
}

/// The local model of the weighted regression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum LocalModel {
    /// Eq (12): one w fitted to all examples in the kernel support (locally constant in q).
    #[default]
    Constant,
    /// Beyond the paper: `w(q_k) = w + sum_i (q_k - q)_i v_i` inside the kernel, which removes
    /// the first-order bias of a locally constant fit where the data lie on one side of the
    /// query (the border of the training area).
    Linear,
}

/// The locally weighted regression of the shape weights over a library's examples: their
/// queries and metric (eqs 13-15) and their sufficient statistics, built once; a query then
/// costs a solve of size N (see the module docs).
#[derive(Debug, Clone)]
pub(crate) struct LocalRegression {
    queries: Vec<Vec<f64>>,
    metric: Metric,
    pub(crate) stats: Vec<ExampleStats>,
    gains: Gains,
    n_basis: usize,
    dofs: usize,
    /// Upper bandwidth of every example's `X_k^T X_k` (the largest; rows of eq 6 are windows
    /// of about ten basis functions, those of eq 7 are full).
    pub(crate) band: usize,
    /// Periodic libraries: `lambda^T`, the ridge of Fig. 1's batch form (and their residuals
    /// weigh `K^2`). `None` for discrete libraries.
    periodic_ridge: Option<f64>,
}

impl LocalRegression {
    /// The statistics of discrete examples (rows of eq 6).
    pub(crate) fn discrete(
        queries: Vec<Vec<f64>>,
        metric: Metric,
        basis: &DiscreteBasis,
        gains: &Gains,
        examples: &[Example],
    ) -> Self {
        let stats = examples
            .iter()
            .map(|e| discrete_stats(basis, gains, &e.trajectory))
            .collect();
        Self::new(queries, metric, stats, gains, basis.len(), None)
    }

    /// The statistics of periodic examples (rows of eq 7) in the merged order of Fig. 1 with
    /// forgetting factor `lambda`.
    pub(crate) fn periodic(
        queries: Vec<Vec<f64>>,
        metric: Metric,
        basis: &PeriodicBasis,
        gains: &Gains,
        examples: &[Example],
        lambda: f64,
    ) -> Self {
        let (stats, total) = periodic_stats(basis, gains, examples, lambda);
        let ridge = lambda.powf(total as f64);
        Self::new(queries, metric, stats, gains, basis.len(), Some(ridge))
    }

    fn new(
        queries: Vec<Vec<f64>>,
        metric: Metric,
        mut stats: Vec<ExampleStats>,
        gains: &Gains,
        n_basis: usize,
        periodic_ridge: Option<f64>,
    ) -> Self {
        // One band layout for all examples: the widest band.
        let band = stats
            .iter()
            .map(|s: &ExampleStats| s.normal.band())
            .max()
            .unwrap_or(0);
        for s in stats.iter_mut().filter(|s| s.gram.band() != band) {
            s.gram = s.normal.gram_band(band);
        }
        let dofs = stats.first().map_or(0, |s| s.goal.len());
        Self {
            queries,
            metric,
            stats,
            gains: *gains,
            n_basis,
            dofs,
            band,
            periodic_ridge,
        }
    }

    /// The example queries `q_k`, in library order.
    pub(crate) fn queries(&self) -> &[Vec<f64>] {
        &self.queries
    }

    /// The metric of eqs (14)-(15) at the library's bandwidth.
    pub(crate) fn metric(&self) -> &Metric {
        &self.metric
    }

    /// Makes `c` the library's default bandwidth (the scales of eq 15 stay).
    pub(crate) fn set_bandwidth(&mut self, c: f64) -> Result<()> {
        self.metric = self.metric.with_bandwidth(c)?;
        Ok(())
    }

    /// Kernel weights (eq 13) of every example in the support of `q`, or the typed error naming
    /// the nearest example when there is none. `q` must have been checked.
    pub(crate) fn kernel_weights(
        &self,
        q: &[f64],
        bandwidth: Option<f64>,
    ) -> Result<Vec<(usize, f64)>> {
        let scaled;
        let metric = match bandwidth {
            Some(c) => {
                scaled = self.metric.with_bandwidth(c)?;
                &scaled
            }
            None => &self.metric,
        };
        let mut used = Vec::new();
        let mut nearest = (f64::INFINITY, 0);
        for (k, qk) in self.queries.iter().enumerate() {
            let d = metric.distance(q, qk);
            if d < nearest.0 {
                nearest = (d, k);
            }
            let w = tricube(d);
            if w > 0.0 {
                used.push((k, w));
            }
        }
        if used.is_empty() {
            return Err(Error::OutsideSupport {
                nearest_distance: nearest.0,
                nearest_index: nearest.1,
            });
        }
        Ok(used)
    }

    /// Solves eq (12) (or the batch form of Fig. 1) from the precomputed statistics, for the
    /// examples `used` with their kernel weights and the generalized `goal` and `tau`.
    pub(crate) fn solve(
        &self,
        q: &[f64],
        used: &[(usize, f64)],
        goal: &[f64],
        tau: f64,
        reading: GoalReading,
        local: LocalModel,
    ) -> Result<Weights> {
        let periodic = self.periodic_ridge.is_some();
        // Periodic rows and targets are scaled by K in Fig. 1: residuals weigh K^2.
        let weight = |k: f64| if periodic { k * k } else { k };
        let ridge = self.periodic_ridge.unwrap_or(0.0);
        match local {
            LocalModel::Constant => {
                let n = self.n_basis;
                // Eq (12): `sum_k K_k X_k^T X_k` (the Gram matrices only; the right-hand sides
                // of the chosen goal reading come from `combined_rhs`). Discrete Gram matrices
                // are banded (rows of eq 6 are windows), and so is their kernel-weighted sum:
                // contiguous sums of the compact bands (four examples per pass), then a band
                // Cholesky.
                let mut gram = BandMatrix::zeros(n, self.band);
                let terms: Vec<(&BandMatrix, f64)> = used
                    .iter()
                    .map(|&(k, kw)| (&self.stats[k].gram, weight(kw)))
                    .collect();
                gram.add_weighted(&terms);
                gram.add_ridge(ridge);
                let mut rhs = self.combined_rhs(used, goal, tau, reading, &weight, |_| 1.0);
                gram.solve_in_place(
                    &mut rhs,
                    self.dofs,
                    "the locally weighted regression (eq 12)",
                )?;
                weights_from_basis_major(&rhs, n, self.dofs)
            }
            LocalModel::Linear => {
                self.solve_local_linear(q, used, goal, tau, reading, &weight, ridge)
            }
        }
    }

    /// `sum_k s(K_k) delta_k X_k^T f_k` per DOF (basis-major `N x D`), with f_k per `reading`.
    pub(crate) fn combined_rhs(
        &self,
        used: &[(usize, f64)],
        goal: &[f64],
        tau: f64,
        reading: GoalReading,
        weight: &dyn Fn(f64) -> f64,
        delta: impl Fn(usize) -> f64,
    ) -> Vec<f64> {
        let mut rhs = vec![0.0; self.n_basis * self.dofs];
        match reading {
            GoalReading::OwnGoal => {
                // The precomputed `X_k^T f_k` of each example, weighted and summed.
                let terms = used
                    .iter()
                    .map(|&(k, kw)| (&self.stats[k].own_rhs[..], weight(kw) * delta(k)));
                add_weighted(&mut rhs, terms);
            }
            GoalReading::Literal => {
                for &(k, kw) in used {
                    let scale = weight(kw) * delta(k);
                    let s = &self.stats[k].normal;
                    add_targets_rhs(s, &self.gains, tau, goal, scale, &mut rhs);
                }
            }
        }
        rhs
    }

    #[allow(clippy::too_many_arguments)]
    fn solve_local_linear(
        &self,
        q: &[f64],
        used: &[(usize, f64)],
        goal: &[f64],
        tau: f64,
        reading: GoalReading,
        weight: &dyn Fn(f64) -> f64,
        ridge: f64,
    ) -> Result<Weights> {
        let n = self.n_basis;
        // Only dimensions with spacing take part; offsets are in units of the metric.
        let scales: Vec<(usize, f64)> = self
            .metric
            .scales()
            .iter()
            .enumerate()
            .filter_map(|(i, a)| a.map(|a| (i, a)))
            .collect();
        let blocks = 1 + scales.len();
        let delta = |k: usize, b: usize| -> f64 {
            if b == 0 {
                1.0
            } else {
                let (i, a) = scales[b - 1];
                (self.queries[k][i] - q[i]) / a
            }
        };
        let size = blocks * n;
        let mut gram = Mat::<f64>::zeros(size, size);
        for &(k, kw) in used {
            let s = &self.stats[k].normal;
            let wk = weight(kw);
            for a in 0..blocks {
                for b in a..blocks {
                    let c = wk * delta(k, a) * delta(k, b);
                    for i in 0..n {
                        for j in 0..n {
                            gram[(a * n + i, b * n + j)] += c * s.gram(i, j);
                        }
                    }
                }
            }
        }
        for a in 0..blocks {
            for b in 0..a {
                for i in 0..n {
                    for j in 0..n {
                        gram[(a * n + i, b * n + j)] = gram[(b * n + j, a * n + i)];
                    }
                }
            }
        }
        for i in 0..size {
            gram[(i, i)] += ridge;
        }
        let mut rhs = Mat::<f64>::zeros(size, self.dofs);
        for b in 0..blocks {
            let part = self.combined_rhs(used, goal, tau, reading, weight, |k| delta(k, b));
            for dof in 0..self.dofs {
                for i in 0..n {
                    rhs[(b * n + i, dof)] = part[i * self.dofs + dof];
                }
            }
        }
        let w = solve_spd(&gram, &rhs, "the locally linear regression")?;
        weights_from_mat(&w, 0, n, self.dofs)
    }
}

fn weights_from_mat(w: &Mat<f64>, block: usize, n: usize, dofs: usize) -> Result<Weights> {
    let mut data = Vec::with_capacity(n * dofs);
    for dof in 0..dofs {
        data.extend((0..n).map(|i| w[(block * n + i, dof)]));
    }
    Weights::from_dof_major(n, data)
}
