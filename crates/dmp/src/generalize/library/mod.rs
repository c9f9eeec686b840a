//! A library of example movements for one task and its generalization to new queries
//! (Section II-B to II-D, Figs. 1 and 2).
//!
//! For a query `q`, [`TaskLibrary::generalize`] returns the complete DMP of eq (2):
//! - `g`, `tau` (or `Omega`) and any extra scalar outputs (e.g. a release time) by Gaussian
//!   process regression (Section II-D, [`crate::regression::gpr`]);
//! - the shape weights `w` by locally weighted regression, eq (12), for discrete movements, or
//!   by the recursive procedure of Fig. 1 in its exact batch form for periodic ones
//!   ([`crate::regression::lwr`], which explains why a query costs a solve of size N whatever
//!   the number of samples, and which goal and tau the targets use).
//!
//! The library validates the examples, builds the LWR statistics and fits the GPR once
//! ([`TaskLibrary::new`], Fig. 2 `CollectTrainingData`); [`TaskLibrary::reference_weights`] and
//! [`TaskLibrary::recursive_periodic_weights`] compute w the slow, literal way, for tests and
//! benchmarks to compare against.

use crate::error::{Error, Result, check_finite};
use crate::generalize::bandwidth::{
    AutoBandwidth, BandwidthMethod, BandwidthSelection, leave_one_out_curve,
};
use crate::generalize::hull::QueryHull;
use crate::motion::trajectory::Trajectory;
use crate::primitive::basis::{DiscreteBasis, PeriodicBasis};
use crate::primitive::dmp::{DiscreteDmp, PeriodicDmp, Policy};
use crate::primitive::fit::PeriodicShape;
use crate::primitive::gains::Gains;
use crate::regression::gpr::{GpFitOptions, MultiGp, Prediction};
use crate::regression::lwr::{GoalReading, LocalModel, LocalRegression, Metric, check_bandwidth};

mod reference;
#[cfg(test)]
mod tests;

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

/// What a library does with examples that share a query point (repeated demonstrations of
/// the same situation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum RepeatedQueries {
    /// Keep them all (the default): LWR weighs each like any example at that distance (eq 12
    /// then fits the shape to all of them), GPR treats them as repeated noisy observations of
    /// one function value ([`GpFitOptions::allow_repeated_queries`]), and leave-one-out
    /// bandwidth selection holds out all examples at a query together.
    #[default]
    Keep,
    /// Reject the library with [`Error::DuplicateQuery`].
    Reject,
}

/// How a library is built.
#[derive(Debug, Clone, PartialEq)]
pub struct LibraryConfig {
    pub gains: Gains,
    pub kind: LibraryKind,
    /// Default bandwidth `c` of eq (15); a query may override it. The paper's optimum is 2.2.
    /// With [`LibraryConfig::auto_bandwidth`] set, the library replaces it by the c it chose
    /// ([`TaskLibrary::config`] then reports the chosen c).
    pub bandwidth: f64,
    pub gp: GpFitOptions,
    /// `Some`: the library chooses its default c itself, by leave-one-out cross-validation over
    /// its own examples ([`leave_one_out_curve`]); `None` (the default): `bandwidth` as given.
    /// Either way an explicit [`QueryOptions::bandwidth`] wins for that query.
    pub auto_bandwidth: Option<AutoBandwidth>,
    /// Examples sharing a query point: kept (default) or rejected.
    pub repeated_queries: RepeatedQueries,
}

impl LibraryConfig {
    pub fn discrete(n_basis: usize) -> Self {
        Self {
            gains: Gains::default(),
            kind: LibraryKind::Discrete { n_basis },
            bandwidth: 2.2,
            gp: GpFitOptions::default(),
            auto_bandwidth: None,
            repeated_queries: RepeatedQueries::Keep,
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
            auto_bandwidth: None,
            repeated_queries: RepeatedQueries::Keep,
        }
    }

    /// The same configuration with the bandwidth chosen by the library
    /// ([`AutoBandwidth::default`]: leave-one-out over geometric candidates 0.4..5).
    #[must_use]
    pub fn with_auto_bandwidth(mut self) -> Self {
        self.auto_bandwidth = Some(AutoBandwidth::default());
        self
    }

    fn n_basis(&self) -> usize {
        match self.kind {
            LibraryKind::Discrete { n_basis } => n_basis,
            LibraryKind::Periodic { shape, .. } => shape.n_basis,
        }
    }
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

/// The answer to a query: the DMP and how it was obtained.
#[derive(Debug, Clone, PartialEq)]
pub struct Generalized {
    pub policy: Policy,
    /// GPR means of the extra outputs, in the order of the examples' `extras`.
    pub extras: Vec<f64>,
    /// GPR predictive variances of the goal a demonstration at q would have, one per goal
    /// DOF: the latent variance (the formula under eq 36, by default with the variance of the
    /// mean over the hyperparameters' posterior, [`crate::HyperUncertainty`]) plus the fitted
    /// noise variance `sigma_n^2` of eq (35), both times [`crate::Gp::variance_scale`]. With
    /// noisy examples (queries measured by vision, say) the noise is part of the error of a
    /// generalized goal, and a band without it is too narrow: `dmplab_repro`'s calibration study measures 61 %
    /// coverage of the 2-sigma band at in-between queries without it and 94 % with it. With
    /// [`crate::NoiseModel::Exact`] the noise term is at its floor. NaN when
    /// [`QueryOptions::variance`] is off.
    pub goal_variance: Vec<f64>,
    /// The same for tau (discrete) or Omega (periodic).
    pub timing_variance: f64,
    /// The same for the extra outputs.
    pub extras_variance: Vec<f64>,
    /// Examples inside the kernel support and their kernel weights K(d(q, q_k)).
    pub used: Vec<(usize, f64)>,
    /// Whether q lies in the convex hull of the example queries (interpolation).
    pub inside_hull: bool,
}

/// The examples of one task, validated, with everything a query needs precomputed.
#[derive(Debug, Clone)]
pub struct TaskLibrary {
    config: LibraryConfig,
    examples: Vec<Example>,
    dofs: usize,
    /// The shape weights' regression: metric, kernel weights and statistics of eq (12).
    lwr: LocalRegression,
    gp: MultiGp,
    hull: QueryHull,
    discrete_basis: Option<DiscreteBasis>,
    periodic_basis: Option<PeriodicBasis>,
    /// How the default c came about (given, or chosen with its curve).
    bandwidth_selection: BandwidthSelection,
}

impl TaskLibrary {
    /// Validates the examples, computes their statistics and fits the GPR (the expensive part:
    /// ML-II hyperparameters and one Cholesky factorisation, Fig. 2 `CollectTrainingData`).
    pub fn new(examples: Vec<Example>, config: LibraryConfig) -> Result<Self> {
        config.gains.validate()?;
        check_bandwidth(config.bandwidth)?;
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
        if config.repeated_queries == RepeatedQueries::Reject {
            check_duplicates(&queries)?;
        }
        let metric = Metric::new(&queries, config.bandwidth)?;
        let hull = QueryHull::new(&queries);

        let (lwr, discrete_basis, periodic_basis) = match config.kind {
            LibraryKind::Discrete { n_basis } => {
                let basis = DiscreteBasis::new(n_basis, config.gains.alpha_x)?;
                let lwr =
                    LocalRegression::discrete(queries, metric, &basis, &config.gains, &examples);
                (lwr, Some(basis), None)
            }
            LibraryKind::Periodic { shape, forgetting } => {
                check_forgetting(forgetting)?;
                let basis = shape.basis()?;
                let lwr = LocalRegression::periodic(
                    queries,
                    metric,
                    &basis,
                    &config.gains,
                    &examples,
                    forgetting,
                );
                (lwr, None, Some(basis))
            }
        };

        let outputs = gpr_outputs(&examples, &lwr, dofs);
        let gp_options = GpFitOptions {
            allow_repeated_queries: config.gp.allow_repeated_queries
                || config.repeated_queries == RepeatedQueries::Keep,
            ..config.gp.clone()
        };
        let gp = MultiGp::fit(lwr.queries(), &outputs, &gp_options)?;
        let bandwidth_selection = BandwidthSelection {
            c: config.bandwidth,
            method: BandwidthMethod::Fixed,
            curve: None,
        };
        let mut library = Self {
            config,
            examples,
            dofs,
            lwr,
            gp,
            hull,
            discrete_basis,
            periodic_basis,
            bandwidth_selection,
        };
        // Leave-one-out needs a second example to predict from; a single example keeps the
        // given c.
        if let Some(auto) = library.config.auto_bandwidth.clone()
            && library.len() >= 2
        {
            let curve = leave_one_out_curve(&library, &auto)?;
            library.lwr.set_bandwidth(curve.best)?;
            library.config.bandwidth = curve.best;
            library.bandwidth_selection = BandwidthSelection {
                c: curve.best,
                method: BandwidthMethod::LeaveOneOut,
                curve: Some(curve),
            };
        }
        Ok(library)
    }

    /// The default bandwidth c in force and how it was chosen.
    pub fn bandwidth_selection(&self) -> &BandwidthSelection {
        &self.bandwidth_selection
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
        self.examples[0].query.len()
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
        self.lwr.metric()
    }

    /// Kernel weights of every example in the support of `q`, or the typed error naming the
    /// nearest example when there is none.
    pub fn kernel_weights(&self, q: &[f64], bandwidth: Option<f64>) -> Result<Vec<(usize, f64)>> {
        self.check_query(q)?;
        self.lwr.kernel_weights(q, bandwidth)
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
        let means: Vec<f64> = predictions[..=d].iter().map(|p| p.mean).collect();
        let policy = self.policy(q, &used, &means, opts)?;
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

    /// The policy example `k` gets from the other examples (leave-one-out): kernel weights at
    /// bandwidth `c` without k itself (nor examples at the same query), GPR means `loo` (per
    /// output, per example; see
    /// [`TaskLibrary::gpr_leave_one_out`]). `None` if no other example is in the support.
    pub(crate) fn leave_one_out_policy(
        &self,
        k: usize,
        c: f64,
        loo: &[Vec<f64>],
        opts: &QueryOptions,
    ) -> Result<Option<Policy>> {
        let q = &self.examples[k].query;
        // Repeated demonstrations of k's query are held out with it: otherwise k would be
        // predicted from its twin whatever c is.
        let used: Vec<(usize, f64)> = match self.lwr.kernel_weights(q, Some(c)) {
            Ok(used) => used
                .into_iter()
                .filter(|u| self.examples[u.0].query != *q)
                .collect(),
            Err(Error::OutsideSupport { .. }) => return Ok(None),
            Err(e) => return Err(e),
        };
        if used.is_empty() {
            return Ok(None);
        }
        let means: Vec<f64> = loo[..=self.dofs].iter().map(|o| o[k]).collect();
        match self.policy(q, &used, &means, opts) {
            Ok(policy) => Ok(Some(policy)),
            Err(Error::Singular { .. }) | Err(Error::InvalidTau(_)) => Ok(None),
            Err(e) => Err(e),
        }
    }

    /// GPR's leave-one-out means of every output at every example (goals, timing, extras;
    /// hyperparameters fixed, see [`crate::Gp`]'s closed form). Only the example itself is left
    /// out, also when it has repeats: these means are the same for every c, so they shift the
    /// leave-one-out curve without reordering it.
    pub(crate) fn gpr_leave_one_out(&self) -> Result<Vec<Vec<f64>>> {
        let outputs = gpr_outputs(&self.examples, &self.lwr, self.dofs);
        self.gp
            .outputs()
            .iter()
            .zip(&outputs)
            .map(|(gp, y)| gp.leave_one_out_means(y))
            .collect()
    }

    /// The DMP for query `q` from the examples `used` (with their kernel weights) and the GPR
    /// means `means` of the goals and the timing (tau or Omega).
    fn policy(
        &self,
        q: &[f64],
        used: &[(usize, f64)],
        means: &[f64],
        opts: &QueryOptions,
    ) -> Result<Policy> {
        let d = self.dofs;
        let goal: Vec<f64> = means[..d].to_vec();
        let timing = means[d];
        if !(timing.is_finite() && timing > 0.0) {
            // GPR extrapolating far outside the data can predict a non-positive duration.
            return Err(Error::InvalidTau(timing));
        }
        let tau = match self.config.kind {
            LibraryKind::Discrete { .. } => timing,
            LibraryKind::Periodic { .. } => 1.0 / timing,
        };
        let weights = self.lwr.solve(q, used, &goal, tau, opts.goal, opts.local)?;
        Ok(match (&self.discrete_basis, &self.periodic_basis) {
            (Some(basis), _) => {
                let total: f64 = used.iter().map(|u| u.1).sum();
                let start = (0..d)
                    .map(|i| {
                        used.iter()
                            .map(|&(k, w)| w * self.lwr.stats[k].start[i])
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
        })
    }

    /// GPR means (and variances of a new demonstration's outputs, latent plus noise, or NaN) of
    /// every output.
    fn predict_outputs(&self, q: &[f64], variance: bool) -> Result<Vec<Prediction>> {
        if variance {
            let mut predictions = self.gp.predict(q)?;
            for (p, gp) in predictions.iter_mut().zip(self.gp.outputs()) {
                p.variance += gp.variance_scale() * (gp.noise_variance() + gp.jitter());
            }
            return Ok(predictions);
        }
        let mut means = vec![0.0; self.gp.len()];
        self.gp.predict_mean_into(q, &mut means)?;
        Ok(means
            .into_iter()
            .map(|mean| Prediction {
                mean,
                variance: f64::NAN,
            })
            .collect())
    }
}

/// The outputs GPR regresses (Section II-D): goals per DOF, then tau or Omega, then extras.
fn gpr_outputs(examples: &[Example], lwr: &LocalRegression, dofs: usize) -> Vec<Vec<f64>> {
    let stats = &lwr.stats;
    let mut outputs: Vec<Vec<f64>> = (0..dofs)
        .map(|d| stats.iter().map(|s| s.goal[d]).collect())
        .collect();
    outputs.push(
        examples
            .iter()
            .zip(stats)
            .map(|(e, s)| e.periodic.map_or(s.tau, |p| p.omega))
            .collect(),
    );
    let n_extras = examples.first().map_or(0, |e| e.extras.len());
    for x in 0..n_extras {
        outputs.push(examples.iter().map(|e| e.extras[x]).collect());
    }
    outputs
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
