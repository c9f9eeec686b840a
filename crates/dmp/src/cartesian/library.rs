//! A task library of Cartesian demonstrations and its generalization to new queries (the 2010
//! paper's Section II, eq 2, for pose movements).
//!
//! For a query `q` the generalized Cartesian DMP takes
//! - the position part whole from the crate's [`TaskLibrary`] over the position trajectories:
//!   goal position and tau by GPR, shape weights by eq (12), kernel support, convex hull;
//! - the orientation shape weights by eq (12) too: they live in a vector space, and like the
//!   position weights they are learnt relative to each example's own goal and tau (the
//!   [`crate::GoalReading::OwnGoal`] reading), so each example's statistics `X_k^T X_k` and
//!   `X_k^T f_k` are computed once and a query sums them with the kernel weights of the position
//!   library (the same queries, metric and support) and solves the banded system;
//! - the goal orientation by GPR in the tangent space at a reference: the examples' mean goal
//!   orientation `q_ref` (Markley et al. 2007, [`super::mean_orientation`]). Each example's goal
//!   enters as its rotation vector `r_k = log(g_k * q_ref*)` (world frame, angle below pi), three
//!   GPR outputs are fitted, and the prediction maps back as `g* = exp(r*) * q_ref`; the
//!   predictive variances are those of `r*`, in rad^2.
//!
//! Only the own-goal reading and the locally constant model of eq (12) exist for orientations:
//! the literal reading would need the per-sample `log(g* q_j*)` at every query (no sufficient
//! statistics), and it moves the end point away from `g*` for positions already.

use super::average::mean_orientation;
use super::error::{CartesianError, Result};
use super::orientation::{OrientationDmp, orientation_statistics};
use super::path::PoseTrajectory;
use super::pose::CartesianDmp;
use super::quaternion::{UnitQuaternion, Vec3, norm3};
use crate::BandMatrix;
use crate::regression::normal::weights_from_basis_major;
use crate::{
    DiscreteBasis, Error, Example, Gains, LibraryConfig, LibraryKind, Policy, Primitive,
    QueryOptions, TaskLibrary, Weights,
};
use crate::{GpFitOptions, MultiGp, Prediction};

/// One example pose movement with its query point.
#[derive(Debug, Clone, PartialEq)]
pub struct CartesianExample {
    pub query: Vec<f64>,
    pub trajectory: PoseTrajectory,
}

/// How a Cartesian library is built.
#[derive(Debug, Clone, PartialEq)]
pub struct CartesianLibraryConfig {
    pub gains: Gains,
    pub n_basis: usize,
    /// Default bandwidth `c` of eq (15), as for [`LibraryConfig`].
    pub bandwidth: f64,
    pub gp: GpFitOptions,
    /// Largest angle (rad, below pi) between an example's goal orientation and the examples'
    /// mean. A tangent space represents rotations up to pi, but the farther the data the more the
    /// chart distorts distances (by `(t/2) / sin(t/2)`: 21 % at the default 2 pi / 3) and the
    /// closer a regressed goal comes to the half turn where the chart folds over.
    pub max_goal_spread: f64,
}

impl CartesianLibraryConfig {
    pub fn new(n_basis: usize) -> Self {
        let joint = LibraryConfig::discrete(n_basis);
        Self {
            gains: joint.gains,
            n_basis,
            bandwidth: joint.bandwidth,
            gp: joint.gp,
            max_goal_spread: 2.0 * std::f64::consts::FRAC_PI_3,
        }
    }
}

/// Per-query options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianQueryOptions {
    /// Overrides the library's bandwidth `c`.
    pub bandwidth: Option<f64>,
    /// Compute the GPR predictive variances (NaN otherwise), as [`QueryOptions::variance`].
    pub variance: bool,
}

impl Default for CartesianQueryOptions {
    fn default() -> Self {
        Self {
            bandwidth: None,
            variance: true,
        }
    }
}

/// The answer to a query: the Cartesian DMP and how it was obtained.
#[derive(Debug, Clone, PartialEq)]
pub struct GeneralizedPose {
    pub dmp: CartesianDmp,
    /// GPR predictive variances of the goal position (m^2 per axis).
    pub goal_position_variance: Vec3,
    /// GPR predictive variances of the goal orientation's tangent coordinates at
    /// [`CartesianLibrary::reference_orientation`] (rad^2 per axis).
    pub goal_orientation_variance: Vec3,
    pub tau_variance: f64,
    /// The angle (rad) of the generalized goal orientation from the reference.
    pub goal_orientation_offset: f64,
    /// Whether that angle is within the examples' own largest one
    /// ([`CartesianLibrary::goal_spread`]); `false` means GPR extrapolates the orientation
    /// beyond every example (compare `inside_hull` for the query itself).
    pub goal_orientation_within_spread: bool,
    /// Examples inside the kernel support and their kernel weights.
    pub used: Vec<(usize, f64)>,
    /// Whether the query lies in the convex hull of the example queries.
    pub inside_hull: bool,
}

/// The orientation shape statistics of one example (see the module docs).
#[derive(Debug, Clone)]
struct OrientationStats {
    gram: BandMatrix,
    /// `X_k^T f_k`, basis-major `N x 3`.
    rhs: Vec<f64>,
    start: UnitQuaternion,
}

/// The examples of one Cartesian task with everything a query needs precomputed.
#[derive(Debug, Clone)]
pub struct CartesianLibrary {
    config: CartesianLibraryConfig,
    position: TaskLibrary,
    orientation: Vec<OrientationStats>,
    band: usize,
    basis: DiscreteBasis,
    reference: UnitQuaternion,
    /// Tangent coordinates `log(g_k * q_ref*)` of the example goals, and their largest norm.
    tangent_goals: Vec<Vec3>,
    spread: f64,
    goal_gp: MultiGp,
}

impl CartesianLibrary {
    /// Validates the examples, computes their statistics and fits the GPRs.
    ///
    /// # Errors
    /// Those of [`TaskLibrary::new`] for the positions and queries, those of the orientation fit
    /// for each example, [`CartesianError::ExampleOutsideSpread`] for an example goal orientation
    /// farther than `max_goal_spread` from the mean.
    pub fn new(
        examples: Vec<CartesianExample>,
        mut config: CartesianLibraryConfig,
    ) -> Result<Self> {
        // A kernel left unset is the squared exponential of eq (37) here, whatever the noise
        // model: the Matern 5/2 default for exact joint-space outputs (chosen for the
        // calibration of their reported variance, docs/reproduction.md) put the generalized
        // goal position of an in-between grasp of the seeded 25-grasp library 5.7 mm from the
        // true grasp (tests/cartesian.rs), while the squared exponential keeps it within
        // hundredths of a millimetre (docs/cartesian.md, `dmplab repro cartesian`).
        config
            .gp
            .kernel
            .get_or_insert(crate::Kernel::SquaredExponential);
        let limit = config.max_goal_spread;
        if !(limit.is_finite() && limit > 0.0 && limit < std::f64::consts::PI) {
            return Err(Error::InvalidParameter {
                name: "max_goal_spread",
                value: limit,
                reason: "the goal spread of a tangent space must lie in (0, pi)",
            }
            .into());
        }
        let position_examples = examples
            .iter()
            .map(|e| Example {
                query: e.query.clone(),
                trajectory: e.trajectory.position().clone(),
                periodic: None,
                extras: vec![],
            })
            .collect();
        let position = TaskLibrary::new(
            position_examples,
            LibraryConfig {
                gains: config.gains,
                kind: LibraryKind::Discrete {
                    n_basis: config.n_basis,
                },
                bandwidth: config.bandwidth,
                gp: config.gp.clone(),
                auto_bandwidth: None,
                repeated_queries: Default::default(),
            },
        )?;
        let basis = DiscreteBasis::new(config.n_basis, config.gains.alpha_x)?;
        let mut normals = Vec::with_capacity(examples.len());
        let mut goals = Vec::with_capacity(examples.len());
        for e in &examples {
            let o = e.trajectory.orientation();
            normals.push(orientation_statistics(o, &basis, &config.gains)?);
            goals.push(o.quaternion(o.len() - 1));
        }
        let band = normals.iter().map(|n| n.band()).max().unwrap_or(0);
        let orientation = normals
            .iter()
            .zip(&examples)
            .map(|(n, e)| OrientationStats {
                gram: n.gram_band(band),
                rhs: (0..n.n()).flat_map(|i| n.rhs_row(i).to_vec()).collect(),
                start: e.trajectory.orientation().quaternion(0),
            })
            .collect();
        let reference = mean_orientation(&goals, None)?;
        let tangent_goals: Vec<Vec3> = goals
            .iter()
            .map(|g| (*g * reference.conj()).rotation_vector())
            .collect();
        let mut spread = 0.0f64;
        for (index, r) in tangent_goals.iter().enumerate() {
            let angle = norm3(r);
            if angle > limit {
                return Err(CartesianError::ExampleOutsideSpread {
                    index,
                    angle,
                    limit,
                });
            }
            spread = spread.max(angle);
        }
        let queries: Vec<&[f64]> = examples.iter().map(|e| &e.query[..]).collect();
        let outputs: Vec<Vec<f64>> = (0..3)
            .map(|d| tangent_goals.iter().map(|r| r[d]).collect())
            .collect();
        let goal_gp = MultiGp::fit(&queries, &outputs, &config.gp)?;
        Ok(Self {
            config,
            position,
            orientation,
            band,
            basis,
            reference,
            tangent_goals,
            spread,
            goal_gp,
        })
    }

    pub fn config(&self) -> &CartesianLibraryConfig {
        &self.config
    }

    pub fn len(&self) -> usize {
        self.orientation.len()
    }

    pub fn is_empty(&self) -> bool {
        self.orientation.is_empty()
    }

    /// The library of the position part (its GPR, metric, kernel weights).
    pub fn position_library(&self) -> &TaskLibrary {
        &self.position
    }

    /// The tangent space reference: the Markley mean of the example goal orientations.
    pub fn reference_orientation(&self) -> UnitQuaternion {
        self.reference
    }

    /// The examples' goal orientations as tangent coordinates at the reference (rad).
    pub fn tangent_goals(&self) -> &[Vec3] {
        &self.tangent_goals
    }

    /// The largest angle between an example's goal orientation and the reference.
    pub fn goal_spread(&self) -> f64 {
        self.spread
    }

    /// The GPR of the goal orientation's tangent coordinates.
    pub fn goal_orientation_gp(&self) -> &MultiGp {
        &self.goal_gp
    }

    /// Generalizes to query `q`.
    ///
    /// # Errors
    /// Those of [`TaskLibrary::generalize`] (e.g. [`Error::OutsideSupport`] when no example lies
    /// inside the kernel support of `q`, as for joint-space libraries), and
    /// [`CartesianError::GoalOutsideSpread`] when the regressed goal orientation lies beyond
    /// `max_goal_spread` from the reference.
    pub fn generalize(&self, q: &[f64], opts: &CartesianQueryOptions) -> Result<GeneralizedPose> {
        let joint = self.position.generalize(
            q,
            &QueryOptions {
                bandwidth: opts.bandwidth,
                variance: opts.variance,
                ..QueryOptions::default()
            },
        )?;
        let position = match joint.policy {
            Policy::Discrete(dmp) => dmp,
            Policy::Periodic(_) => unreachable!("the position library is discrete"),
        };
        let predictions = self.predict_tangent(q, opts.variance)?;
        let r = [0, 1, 2].map(|d| predictions[d].mean);
        let offset = norm3(&r);
        if offset > self.config.max_goal_spread {
            return Err(CartesianError::GoalOutsideSpread {
                angle: offset,
                limit: self.config.max_goal_spread,
            });
        }
        let goal = UnitQuaternion::from_rotation_vector(r) * self.reference;
        let weights = self.orientation_weights(&joint.used)?;
        // The start: the kernel-weighted mean of the example starts, on the goal's sheet.
        let starts: Vec<UnitQuaternion> = joint
            .used
            .iter()
            .map(|&(k, _)| self.orientation[k].start)
            .collect();
        let kernel: Vec<f64> = joint.used.iter().map(|&(_, w)| w).collect();
        let start = mean_orientation(&starts, Some(&kernel))?.aligned_with(&goal);
        let orientation = OrientationDmp::new(
            self.config.gains,
            self.basis.clone(),
            weights,
            goal,
            position.tau(),
            start,
        )?;
        let g = joint.goal_variance;
        Ok(GeneralizedPose {
            dmp: CartesianDmp::new(position, orientation)?,
            goal_position_variance: [g[0], g[1], g[2]],
            goal_orientation_variance: [0, 1, 2].map(|d| predictions[d].variance),
            tau_variance: joint.timing_variance,
            goal_orientation_offset: offset,
            goal_orientation_within_spread: offset <= self.spread,
            used: joint.used,
            inside_hull: joint.inside_hull,
        })
    }

    fn predict_tangent(&self, q: &[f64], variance: bool) -> Result<Vec<Prediction>> {
        if variance {
            return Ok(self.goal_gp.predict(q)?);
        }
        let mut means = [0.0; 3];
        self.goal_gp.predict_mean_into(q, &mut means)?;
        Ok(means
            .into_iter()
            .map(|mean| Prediction {
                mean,
                variance: f64::NAN,
            })
            .collect())
    }

    /// Eq (12) for the orientation weights: `(sum_k K_k X_k^T X_k) w = sum_k K_k X_k^T f_k`.
    fn orientation_weights(&self, used: &[(usize, f64)]) -> Result<Weights> {
        let n = self.config.n_basis;
        let mut gram = BandMatrix::zeros(n, self.band);
        let terms: Vec<(&BandMatrix, f64)> = used
            .iter()
            .map(|&(k, w)| (&self.orientation[k].gram, w))
            .collect();
        gram.add_weighted(&terms);
        let mut rhs = vec![0.0; 3 * n];
        crate::add_weighted(
            &mut rhs,
            used.iter().map(|&(k, w)| (&self.orientation[k].rhs[..], w)),
        );
        gram.solve_in_place(&mut rhs, 3, "the orientation weights (eq 12)")?;
        Ok(weights_from_basis_major(&rhs, n, 3)?)
    }
}

#[cfg(test)]
#[path = "library_tests.rs"]
mod tests;
