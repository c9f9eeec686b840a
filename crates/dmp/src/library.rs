//! A library of example movements for one task and its generalization to new queries
//! (Section II-B to II-D, Figs. 1 and 2).
//!
//! For a query `q`, [`TaskLibrary::generalize`] returns the complete DMP of eq (2):
//! - `g`, `tau` (or `Omega`) and any extra scalar outputs (e.g. a release time) by Gaussian
//!   process regression (Section II-D, [`crate::gpr`]);
//! - the shape weights `w` by locally weighted regression, eq (12), for discrete movements, or
//!   by the recursive procedure of Fig. 1 in its exact batch form for periodic ones.
//!
//! # Exact and fast: sufficient statistics
//! The targets of eq (4) are affine in the goal and polynomial in tau:
//! `F_k = tau^2 y''_k + alpha_z tau y'_k + alpha_z beta_z y_k - alpha_z beta_z g`.
//! So the normal equations of eq (12), `sum_k K_k X_k^T X_k w = sum_k K_k X_k^T f_k`, are
//! assembled from per-example statistics computed once when the library is built:
//! `X_k^T X_k` (shared by all DOFs) and `X_k^T y''`, `X_k^T y'`, `X_k^T y`, `X_k^T 1` per DOF.
//! A query costs O(K N^2 + N^3 + D N^2) for K examples in the kernel support, independent of the
//! number of samples. [`TaskLibrary::reference_weights`] builds the rows from the raw samples
//! instead; tests check that both agree to round-off.
//!
//! Two properties make the discrete query cheaper still, without changing the arithmetic
//! beyond round-off: with the default own-goal targets `X_k^T f_k` does not depend on the query
//! and is combined once per example at build time; and a row of eq (6) is a window of about
//! ten consecutive basis functions, so every `X_k^T X_k`, their kernel-weighted sum and its
//! Cholesky factor are band matrices (bandwidth = window - 1, [`crate::normal::BandMatrix`]):
//! the query costs O(K N b + N b^2 + D N b) for bandwidth b.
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
//! [`TaskLibrary::recursive_periodic_weights`] runs Fig. 1 literally; tests check agreement.

use crate::basis::{DiscreteBasis, PeriodicBasis};
use crate::dmp::{DiscreteDmp, PeriodicDmp, Weights};
use crate::error::{Error, Result, check_finite};
use crate::fit::{PeriodicShape, discrete_row_near, forcing_target};
use crate::gains::Gains;
use crate::gpr::{GpFitOptions, MultiGp};
use crate::hull::QueryHull;
use crate::lwr::{Metric, tricube};
use crate::normal::{BandMatrix, NormalEquations, solve_spd, weights_from_basis_major};
use crate::phase::{DiscretePhase, wrap_angle};
use crate::rls::Rls;
use crate::trajectory::Trajectory;
use faer::Mat;

/// One example movement with its query point (an element of the set Z of eq 1).
#[derive(Debug, Clone, PartialEq)]
pub struct Example {
    /// The query point `q_k` (e.g. the reached target, the cymbal height).
    pub query: Vec<f64>,
    pub trajectory: Trajectory,
    /// Periodic examples: their frequency `Omega_k` (rad/s) and phase offset, so that sample j
    /// has phase `phase_offset + Omega_k t_j`. `None` for discrete examples.
    pub periodic: Option<PeriodicTiming>,
    /// Extra scalar outputs generalized by GPR like tau (e.g. the release time of a throw).
    pub extras: Vec<f64>,
}

/// Frequency and phase of a periodic example.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicTiming {
    pub omega: f64,
    pub phase_offset: f64,
}

/// The movement kind of a library, with what each kind needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LibraryKind {
    Discrete {
        n_basis: usize,
    },
    Periodic {
        shape: PeriodicShape,
        /// Forgetting factor lambda of eqs (8)-(9) and Fig. 1, `0 < lambda <= 1`.
        forgetting: f64,
    },
}

/// How a library is built.
#[derive(Debug, Clone, PartialEq)]
pub struct LibraryConfig {
    pub gains: Gains,
    pub kind: LibraryKind,
    /// Default bandwidth `c` of eq (15); a query may override it. The paper's optimum is 2.2.
    pub bandwidth: f64,
    pub gp: GpFitOptions,
}

impl LibraryConfig {
    pub fn discrete(n_basis: usize) -> Self {
        Self {
            gains: Gains::default(),
            kind: LibraryKind::Discrete { n_basis },
            bandwidth: 2.2,
            gp: GpFitOptions::default(),
        }
    }

    pub fn periodic(n_basis: usize, forgetting: f64) -> Self {
        Self {
            gains: Gains::default(),
            kind: LibraryKind::Periodic {
                shape: PeriodicShape::new(n_basis),
                forgetting,
            },
            bandwidth: 2.2,
            gp: GpFitOptions::default(),
        }
    }

    fn n_basis(&self) -> usize {
        match self.kind {
            LibraryKind::Discrete { n_basis } => n_basis,
            LibraryKind::Periodic { shape, .. } => shape.n_basis,
        }
    }
}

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

/// Per-query options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QueryOptions {
    pub goal: GoalReading,
    pub local: LocalModel,
    /// Overrides the library's bandwidth `c`.
    pub bandwidth: Option<f64>,
    /// Compute the GPR predictive variances (O(M^2) per output; the means are O(M)). Off for
    /// bulk evaluation, where only the policy matters; the variances are then reported as NaN.
    pub variance: bool,
}

impl Default for QueryOptions {
    fn default() -> Self {
        Self {
            goal: GoalReading::OwnGoal,
            local: LocalModel::Constant,
            bandwidth: None,
            variance: true,
        }
    }
}

/// The three named variants `dmplab repro` compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Variant {
    #[default]
    OwnGoal,
    LiteralGoal,
    LocalLinear,
}

impl Variant {
    pub const ALL: [Variant; 3] = [Variant::OwnGoal, Variant::LiteralGoal, Variant::LocalLinear];

    pub fn options(self) -> QueryOptions {
        let (goal, local) = match self {
            Variant::OwnGoal => (GoalReading::OwnGoal, LocalModel::Constant),
            Variant::LiteralGoal => (GoalReading::Literal, LocalModel::Constant),
            Variant::LocalLinear => (GoalReading::OwnGoal, LocalModel::Linear),
        };
        QueryOptions {
            goal,
            local,
            ..QueryOptions::default()
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Variant::OwnGoal => "own-goal",
            Variant::LiteralGoal => "literal-goal",
            Variant::LocalLinear => "local-linear",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|v| v.name() == name)
    }
}

/// A generalized movement primitive.
#[derive(Debug, Clone, PartialEq)]
pub enum Policy {
    Discrete(DiscreteDmp),
    Periodic(PeriodicDmp),
}

/// The answer to a query: the DMP and how it was obtained.
#[derive(Debug, Clone, PartialEq)]
pub struct Generalized {
    pub policy: Policy,
    /// GPR means of the extra outputs, in the order of the examples' `extras`.
    pub extras: Vec<f64>,
    /// GPR predictive variances: one per goal DOF.
    pub goal_variance: Vec<f64>,
    /// GPR predictive variance of tau (discrete) or Omega (periodic).
    pub timing_variance: f64,
    pub extras_variance: Vec<f64>,
    /// Examples inside the kernel support and their kernel weights K(d(q, q_k)).
    pub used: Vec<(usize, f64)>,
    /// Whether q lies in the convex hull of the example queries (interpolation).
    pub inside_hull: bool,
}

/// Per-example data kept for queries.
#[derive(Debug, Clone)]
struct ExampleStats {
    tau: f64,
    goal: Vec<f64>,
    start: Vec<f64>,
    /// Targets: [y'' (D), y' (D), y (D), 1].
    normal: NormalEquations,
    /// `X_k^T f_k` with the example's own goal and tau (the default [`GoalReading::OwnGoal`]),
    /// basis-major `N x D`: the combination of the columns of `normal` by `add_targets_rhs`,
    /// done once here because it does not depend on the query. A query then only adds `K_k`
    /// times it (the same products as combining at query time, summed four examples at a
    /// time: equal to round-off).
    own_rhs: Vec<f64>,
    /// `X_k^T X_k` in compact band storage with the library's common bandwidth
    /// (`TaskLibrary::band`), so that the kernel-weighted sum of a query is one contiguous
    /// loop per example.
    gram: BandMatrix,
}

impl ExampleStats {
    fn new(
        tau: f64,
        goal: Vec<f64>,
        start: Vec<f64>,
        normal: NormalEquations,
        gains: &Gains,
    ) -> Self {
        let mut own_rhs = vec![0.0; normal.n() * goal.len()];
        add_targets_rhs(&normal, gains, tau, &goal, 1.0, &mut own_rhs);
        Self {
            tau,
            goal,
            start,
            gram: normal.gram_band(normal.band()),
            normal,
            own_rhs,
        }
    }
}

/// Adds `scale * X_k^T f_k` to `out` (basis-major `N x D`), where `f_k` are the targets of
/// eq (4) for this example's samples built with `tau` and `goal`:
/// `f = tau^2 y'' + alpha_z tau y' + alpha_z beta_z y - alpha_z beta_z g`, so
/// `X_k^T f_k = tau^2 X_k^T y'' + alpha_z tau X_k^T y' + alpha_z beta_z X_k^T y
/// - alpha_z beta_z g X_k^T 1` from the columns of the sufficient statistics `normal`.
fn add_targets_rhs(
    normal: &NormalEquations,
    gains: &Gains,
    tau: f64,
    goal: &[f64],
    scale: f64,
    out: &mut [f64],
) {
    let d = goal.len();
    let (az, bz) = (gains.alpha_z, gains.beta_z);
    let (ca, cv, cp) = (tau * tau, az * tau, az * bz);
    for (i, o) in out.chunks_exact_mut(d).enumerate() {
        let r = normal.rhs_row(i);
        let (acc, vel, pos, one) = (&r[..d], &r[d..2 * d], &r[2 * d..3 * d], r[3 * d]);
        for dof in 0..d {
            let c1 = -az * bz * goal[dof];
            o[dof] += scale * (ca * acc[dof] + cv * vel[dof] + cp * pos[dof] + c1 * one);
        }
    }
}

/// The examples of one task, validated, with everything a query needs precomputed.
#[derive(Debug, Clone)]
pub struct TaskLibrary {
    config: LibraryConfig,
    examples: Vec<Example>,
    dofs: usize,
    queries: Vec<Vec<f64>>,
    stats: Vec<ExampleStats>,
    metric: Metric,
    gp: MultiGp,
    hull: QueryHull,
    discrete_basis: Option<DiscreteBasis>,
    periodic_basis: Option<PeriodicBasis>,
    /// lambda^T for the periodic ridge term.
    periodic_ridge: f64,
    /// Upper bandwidth of every example's `X_k^T X_k` (the largest; rows of eq 6 are windows
    /// of about ten basis functions, those of eq 7 are full).
    band: usize,
}

impl TaskLibrary {
    /// Validates the examples, computes their statistics and fits the GPR (the expensive part:
    /// ML-II hyperparameters and one Cholesky factorisation, Fig. 2 `CollectTrainingData`).
    pub fn new(examples: Vec<Example>, config: LibraryConfig) -> Result<Self> {
        config.gains.validate()?;
        crate::lwr::check_bandwidth(config.bandwidth)?;
        let first = examples
            .first()
            .ok_or(Error::Empty("a task library needs at least one example"))?;
        let dofs = first.trajectory.dofs();
        let qdim = first.query.len();
        let n_extras = first.extras.len();
        let n = config.n_basis();
        if qdim == 0 {
            return Err(Error::Inconsistent {
                index: 0,
                reason: "the query point is empty".into(),
            });
        }
        for (index, ex) in examples.iter().enumerate() {
            check_finite("query", &ex.query)?;
            check_finite("extras", &ex.extras)?;
            let mismatch = |reason: String| Err(Error::Inconsistent { index, reason });
            if ex.query.len() != qdim {
                return mismatch(format!("query dimension {} != {qdim}", ex.query.len()));
            }
            if ex.trajectory.dofs() != dofs {
                return mismatch(format!("{} DOFs != {dofs}", ex.trajectory.dofs()));
            }
            if ex.extras.len() != n_extras {
                return mismatch(format!("{} extra outputs != {n_extras}", ex.extras.len()));
            }
            if ex.trajectory.len() < n {
                return Err(Error::TooFewSamples {
                    samples: ex.trajectory.len(),
                    basis: n,
                });
            }
            match (&config.kind, ex.periodic) {
                (LibraryKind::Discrete { .. }, Some(_)) => {
                    return mismatch("a periodic example in a discrete library".into());
                }
                (LibraryKind::Periodic { .. }, None) => {
                    return mismatch("a discrete example in a periodic library".into());
                }
                (LibraryKind::Periodic { .. }, Some(p)) => {
                    if !(p.omega.is_finite() && p.omega > 0.0) {
                        return Err(Error::InvalidParameter {
                            name: "omega",
                            value: p.omega,
                            reason: "the frequency of a periodic example must be positive",
                        });
                    }
                    check_finite("phase_offset", &[p.phase_offset])?;
                }
                _ => {}
            }
        }
        let queries: Vec<Vec<f64>> = examples.iter().map(|e| e.query.clone()).collect();
        check_duplicates(&queries)?;
        let metric = Metric::new(&queries, config.bandwidth)?;
        let hull = QueryHull::new(&queries);

        let (mut stats, discrete_basis, periodic_basis, periodic_ridge) = match config.kind {
            LibraryKind::Discrete { n_basis } => {
                let basis = DiscreteBasis::new(n_basis, config.gains.alpha_x)?;
                let stats = examples
                    .iter()
                    .map(|e| discrete_stats(&basis, &config.gains, &e.trajectory))
                    .collect();
                (stats, Some(basis), None, 0.0)
            }
            LibraryKind::Periodic { shape, forgetting } => {
                check_forgetting(forgetting)?;
                let basis = shape.basis()?;
                let (stats, total) = periodic_stats(&basis, &config.gains, &examples, forgetting);
                (stats, None, Some(basis), forgetting.powf(total as f64))
            }
        };

        // One band layout for all examples: the widest band.
        let band = stats
            .iter()
            .map(|s: &ExampleStats| s.normal.band())
            .max()
            .unwrap_or(0);
        for s in stats.iter_mut().filter(|s| s.gram.band() != band) {
            s.gram = s.normal.gram_band(band);
        }

        // GPR outputs: goals per DOF, then tau or Omega, then extras.
        let mut outputs: Vec<Vec<f64>> = (0..dofs)
            .map(|d| stats.iter().map(|s: &ExampleStats| s.goal[d]).collect())
            .collect();
        outputs.push(
            examples
                .iter()
                .zip(&stats)
                .map(|(e, s)| e.periodic.map_or(s.tau, |p| p.omega))
                .collect(),
        );
        for x in 0..n_extras {
            outputs.push(examples.iter().map(|e| e.extras[x]).collect());
        }
        let gp = MultiGp::fit(&queries, &outputs, &config.gp)?;
        Ok(Self {
            config,
            examples,
            dofs,
            queries,
            stats,
            metric,
            gp,
            hull,
            discrete_basis,
            periodic_basis,
            periodic_ridge,
            band,
        })
    }

    pub fn config(&self) -> &LibraryConfig {
        &self.config
    }

    pub fn examples(&self) -> &[Example] {
        &self.examples
    }

    pub fn len(&self) -> usize {
        self.examples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.examples.is_empty()
    }

    pub fn dofs(&self) -> usize {
        self.dofs
    }

    pub fn query_dim(&self) -> usize {
        self.queries[0].len()
    }

    pub fn n_extras(&self) -> usize {
        self.examples[0].extras.len()
    }

    /// The GPR of goals, timing and extras (its mean is what a robot evaluates to move its goal
    /// online, Section III-C).
    pub fn gp(&self) -> &MultiGp {
        &self.gp
    }

    pub fn metric(&self) -> &Metric {
        &self.metric
    }

    /// Kernel weights of every example in the support of `q`, or the typed error naming the
    /// nearest example when there is none.
    pub fn kernel_weights(&self, q: &[f64], bandwidth: Option<f64>) -> Result<Vec<(usize, f64)>> {
        self.check_query(q)?;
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

    fn check_query(&self, q: &[f64]) -> Result<()> {
        crate::error::check_len("query", self.query_dim(), q.len())?;
        check_finite("query", q)
    }

    /// Generalizes the library to query `q` (Fig. 2, `GeneralizeTrajectory`).
    pub fn generalize(&self, q: &[f64], opts: &QueryOptions) -> Result<Generalized> {
        let used = self.kernel_weights(q, opts.bandwidth)?;
        let predictions = self.predict_outputs(q, opts.variance)?;
        let d = self.dofs;
        let goal: Vec<f64> = predictions[..d].iter().map(|p| p.mean).collect();
        let timing = predictions[d].mean;
        if !(timing.is_finite() && timing > 0.0) {
            // GPR extrapolating far outside the data can predict a non-positive duration.
            return Err(Error::InvalidTau(timing));
        }
        let tau = match self.config.kind {
            LibraryKind::Discrete { .. } => timing,
            LibraryKind::Periodic { .. } => 1.0 / timing,
        };
        let weights = self.solve_weights(q, &used, &goal, tau, opts)?;
        let policy = match (&self.discrete_basis, &self.periodic_basis) {
            (Some(basis), _) => {
                let total: f64 = used.iter().map(|u| u.1).sum();
                let start = (0..d)
                    .map(|i| {
                        used.iter()
                            .map(|&(k, w)| w * self.stats[k].start[i])
                            .sum::<f64>()
                            / total
                    })
                    .collect();
                Policy::Discrete(DiscreteDmp::new(
                    self.config.gains,
                    basis.clone(),
                    weights,
                    goal,
                    tau,
                    start,
                )?)
            }
            (None, Some(basis)) => Policy::Periodic(PeriodicDmp::new(
                self.config.gains,
                basis.clone(),
                weights,
                goal,
                timing,
                0.0,
            )?),
            (None, None) => unreachable!("a library has one basis"),
        };
        Ok(Generalized {
            policy,
            extras: predictions[d + 1..].iter().map(|p| p.mean).collect(),
            goal_variance: predictions[..d].iter().map(|p| p.variance).collect(),
            timing_variance: predictions[d].variance,
            extras_variance: predictions[d + 1..].iter().map(|p| p.variance).collect(),
            used,
            inside_hull: self.hull.contains(q),
        })
    }

    /// GPR means (and variances, or NaN) of every output.
    fn predict_outputs(&self, q: &[f64], variance: bool) -> Result<Vec<crate::gpr::Prediction>> {
        if variance {
            return self.gp.predict(q);
        }
        let mut means = vec![0.0; self.gp.len()];
        self.gp.predict_mean_into(q, &mut means)?;
        Ok(means
            .into_iter()
            .map(|mean| crate::gpr::Prediction {
                mean,
                variance: f64::NAN,
            })
            .collect())
    }

    /// Solves eq (12) (or the batch form of Fig. 1) from the precomputed statistics.
    fn solve_weights(
        &self,
        q: &[f64],
        used: &[(usize, f64)],
        goal: &[f64],
        tau: f64,
        opts: &QueryOptions,
    ) -> Result<Weights> {
        let periodic = self.periodic_basis.is_some();
        // Periodic rows and targets are scaled by K in Fig. 1: residuals weigh K^2.
        let weight = |k: f64| if periodic { k * k } else { k };
        let ridge = if periodic { self.periodic_ridge } else { 0.0 };
        match opts.local {
            LocalModel::Constant => {
                let n = self.config.n_basis();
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
                let mut rhs = self.combined_rhs(used, goal, tau, opts.goal, &weight, |_| 1.0);
                gram.solve_in_place(
                    &mut rhs,
                    self.dofs,
                    "the locally weighted regression (eq 12)",
                )?;
                weights_from_basis_major(&rhs, n, self.dofs)
            }
            LocalModel::Linear => {
                self.solve_local_linear(q, used, goal, tau, opts.goal, &weight, ridge)
            }
        }
    }

    /// `sum_k s(K_k) delta_k X_k^T f_k` per DOF (basis-major `N x D`), with f_k per `reading`.
    fn combined_rhs(
        &self,
        used: &[(usize, f64)],
        goal: &[f64],
        tau: f64,
        reading: GoalReading,
        weight: &dyn Fn(f64) -> f64,
        delta: impl Fn(usize) -> f64,
    ) -> Vec<f64> {
        let mut rhs = vec![0.0; self.config.n_basis() * self.dofs];
        match reading {
            GoalReading::OwnGoal => {
                // The precomputed `X_k^T f_k` of each example, weighted and summed.
                let terms = used
                    .iter()
                    .map(|&(k, kw)| (&self.stats[k].own_rhs[..], weight(kw) * delta(k)));
                crate::normal::add_weighted(&mut rhs, terms);
            }
            GoalReading::Literal => {
                for &(k, kw) in used {
                    let scale = weight(kw) * delta(k);
                    let s = &self.stats[k].normal;
                    add_targets_rhs(s, &self.config.gains, tau, goal, scale, &mut rhs);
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
        let n = self.config.n_basis();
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

    /// Reference implementation of eq (12) from the raw samples (slow; for tests and benches):
    /// every row of every example in the support is rebuilt and weighted by K_k.
    pub fn reference_weights(&self, q: &[f64], opts: &QueryOptions) -> Result<Weights> {
        let basis = self.discrete_basis.as_ref().ok_or(Error::Inconsistent {
            index: 0,
            reason: "reference_weights is the discrete reference; use recursive_periodic_weights"
                .into(),
        })?;
        if opts.local != LocalModel::Constant {
            return Err(Error::InvalidParameter {
                name: "local",
                value: 1.0,
                reason: "the reference implementation covers the locally constant model of eq (12)",
            });
        }
        let used = self.kernel_weights(q, opts.bandwidth)?;
        let pred = self.gp.predict(q)?;
        let d = self.dofs;
        let (goal_star, tau_star) = (
            pred[..d].iter().map(|p| p.mean).collect::<Vec<_>>(),
            pred[d].mean,
        );
        let n = basis.len();
        let phase = DiscretePhase {
            alpha_x: self.config.gains.alpha_x,
        };
        let mut ne = NormalEquations::new(n, d);
        let mut row = vec![0.0; n];
        let mut f = vec![0.0; d];
        for &(k, kw) in &used {
            let traj = &self.examples[k].trajectory;
            let s = &self.stats[k];
            let t0 = traj.times()[0];
            for j in 0..traj.len() {
                let x = phase.at(traj.times()[j] - t0, s.tau);
                basis.row(x, &mut row);
                for dof in 0..d {
                    let (g, tau) = match opts.goal {
                        GoalReading::OwnGoal => (s.goal[dof], s.tau),
                        GoalReading::Literal => (goal_star[dof], tau_star),
                    };
                    f[dof] = forcing_target(
                        &self.config.gains,
                        tau,
                        g,
                        traj.position(j)[dof],
                        traj.velocity(j)[dof],
                        traj.acceleration(j)[dof],
                    );
                }
                ne.add_row(&row, 0..n, &f, kw);
            }
        }
        ne.solve("the reference locally weighted regression")
    }

    /// Fig. 1 run literally: RLS with forgetting over all samples of all examples in order of
    /// phase, rows and targets scaled by K (slow; for tests and benches).
    pub fn recursive_periodic_weights(&self, q: &[f64], opts: &QueryOptions) -> Result<Weights> {
        let (basis, forgetting) = match (&self.periodic_basis, self.config.kind) {
            (Some(b), LibraryKind::Periodic { forgetting, .. }) => (b, forgetting),
            _ => {
                return Err(Error::Inconsistent {
                    index: 0,
                    reason: "recursive_periodic_weights needs a periodic library".into(),
                });
            }
        };
        let used = self.kernel_weights(q, opts.bandwidth)?;
        let pred = self.gp.predict(q)?;
        let d = self.dofs;
        let goal_star: Vec<f64> = pred[..d].iter().map(|p| p.mean).collect();
        let tau_star = 1.0 / pred[d].mean;
        let mut kernel = vec![0.0; self.examples.len()];
        for &(k, w) in &used {
            kernel[k] = w;
        }
        let n = basis.len();
        let mut rls = Rls::new(n, d, forgetting)?;
        let mut row = vec![0.0; n];
        let mut f = vec![0.0; d];
        for (k, j) in merged_order(&self.examples) {
            let ex = &self.examples[k];
            let timing = ex.periodic.expect("validated");
            let s = &self.stats[k];
            basis.row(
                wrap_angle(timing.phase_offset + timing.omega * ex.trajectory.times()[j]),
                &mut row,
            );
            let kw = kernel[k];
            for dof in 0..d {
                let (g, tau) = match opts.goal {
                    GoalReading::OwnGoal => (s.goal[dof], s.tau),
                    GoalReading::Literal => (goal_star[dof], tau_star),
                };
                f[dof] = kw
                    * forcing_target(
                        &self.config.gains,
                        tau,
                        g,
                        ex.trajectory.position(j)[dof],
                        ex.trajectory.velocity(j)[dof],
                        ex.trajectory.acceleration(j)[dof],
                    );
            }
            row.iter_mut().for_each(|v| *v *= kw);
            rls.update(&row, &f)?;
        }
        Ok(rls.weights())
    }
}

fn weights_from_mat(w: &Mat<f64>, block: usize, n: usize, dofs: usize) -> Result<Weights> {
    let mut data = Vec::with_capacity(n * dofs);
    for dof in 0..dofs {
        data.extend((0..n).map(|i| w[(block * n + i, dof)]));
    }
    Weights::from_dof_major(n, data)
}

fn check_forgetting(lambda: f64) -> Result<()> {
    if lambda.is_finite() && lambda > 0.0 && lambda <= 1.0 {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name: "forgetting",
            value: lambda,
            reason: "the forgetting factor must lie in (0, 1]",
        })
    }
}

fn check_duplicates(queries: &[Vec<f64>]) -> Result<()> {
    let mut order: Vec<usize> = (0..queries.len()).collect();
    order.sort_by(|&a, &b| {
        queries[a]
            .iter()
            .zip(&queries[b])
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    for w in order.windows(2) {
        if queries[w[0]] == queries[w[1]] {
            return Err(Error::DuplicateQuery {
                first: w[0].min(w[1]),
                second: w[0].max(w[1]),
            });
        }
    }
    Ok(())
}

/// The four target columns [y'' (D), y' (D), y (D), 1] of one sample.
fn sample_targets(traj: &Trajectory, j: usize, out: &mut [f64]) {
    let d = traj.dofs();
    out[..d].copy_from_slice(traj.acceleration(j));
    out[d..2 * d].copy_from_slice(traj.velocity(j));
    out[2 * d..3 * d].copy_from_slice(traj.position(j));
    out[3 * d] = 1.0;
}

fn discrete_stats(basis: &DiscreteBasis, gains: &Gains, traj: &Trajectory) -> ExampleStats {
    let d = traj.dofs();
    let n = basis.len();
    let tau = traj.duration();
    let phase = DiscretePhase {
        alpha_x: gains.alpha_x,
    };
    let t0 = traj.times()[0];
    let mut normal = NormalEquations::new(n, 3 * d + 1);
    let mut row = vec![0.0; n];
    let mut targets = vec![0.0; 3 * d + 1];
    let mut hint = 0;
    for j in 0..traj.len() {
        let x = phase.at(traj.times()[j] - t0, tau);
        let active = discrete_row_near(basis, x, &mut hint, &mut row);
        sample_targets(traj, j, &mut targets);
        normal.add_row(&row, active, &targets, 1.0);
    }
    ExampleStats::new(
        tau,
        traj.position(traj.len() - 1).to_vec(),
        traj.position(0).to_vec(),
        normal,
        gains,
    )
}

/// The order in which Fig. 1 visits the samples: repeatedly the example whose next sample has
/// the smallest (unwrapped) phase, ties to the lower example index.
fn merged_order(examples: &[Example]) -> Vec<(usize, usize)> {
    let mut all: Vec<(f64, usize, usize)> = Vec::new();
    for (k, ex) in examples.iter().enumerate() {
        let p = ex.periodic.expect("validated");
        // Phases increase along each example (time stamps increase, Omega > 0), so a global
        // stable sort by phase is the same merge as Fig. 1's argmin over the next samples.
        all.extend(
            ex.trajectory
                .times()
                .iter()
                .enumerate()
                .map(|(j, &t)| (p.phase_offset + p.omega * t, k, j)),
        );
    }
    all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    all.into_iter().map(|(_, k, j)| (k, j)).collect()
}

/// Per-example statistics weighted by `lambda^(T - s)` for the merged position s (1-based).
fn periodic_stats(
    basis: &PeriodicBasis,
    gains: &Gains,
    examples: &[Example],
    lambda: f64,
) -> (Vec<ExampleStats>, usize) {
    let n = basis.len();
    let order = merged_order(examples);
    let total = order.len();
    let mut normals: Vec<NormalEquations> = examples
        .iter()
        .map(|e| NormalEquations::new(n, 3 * e.trajectory.dofs() + 1))
        .collect();
    let mut row = vec![0.0; n];
    let d = examples[0].trajectory.dofs();
    let mut targets = vec![0.0; 3 * d + 1];
    for (s, &(k, j)) in order.iter().enumerate() {
        let ex = &examples[k];
        let p = ex.periodic.expect("validated");
        basis.row(
            wrap_angle(p.phase_offset + p.omega * ex.trajectory.times()[j]),
            &mut row,
        );
        sample_targets(&ex.trajectory, j, &mut targets);
        let weight = lambda.powf((total - 1 - s) as f64);
        normals[k].add_row(&row, 0..n, &targets, weight);
    }
    let stats = examples
        .iter()
        .zip(normals)
        .map(|(e, normal)| {
            ExampleStats::new(
                1.0 / e.periodic.expect("validated").omega,
                e.trajectory.mean_position(),
                e.trajectory.position(0).to_vec(),
                normal,
                gains,
            )
        })
        .collect();
    (stats, total)
}

#[cfg(test)]
#[path = "library_tests.rs"]
mod tests;
