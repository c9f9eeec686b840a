//! Dynamic movement primitives and their task-specific generalization.
//!
//! This crate implements Ude, Gams, Asfour and Morimoto (2010), "Task-Specific Generalization of
//! Discrete and Periodic Dynamic Movement Primitives", IEEE T-RO 26(5). Doc comments cite the
//! paper's equation numbers so code and paper can be read side by side.
//!
//! # Code map
//!
//! The modules are folders by concept; every public item is re-exported here, so callers write
//! `dmp::TaskLibrary`, `dmp::Gp`, `dmp::Quintic` and never a deep module path.
//!
//! * [`primitive`]: the DMP itself (Appendix A): gains, phase, basis functions, the discrete
//!   and periodic primitives, and one-shot learning from one demonstration (Section II-A,
//!   eqs 3-7).
//! * [`regression`]: the regressions the paper composes: Gaussian process regression of g, tau
//!   and Omega (Section II-D, Appendix C) with its box-constrained optimizer, locally weighted
//!   regression of the shape weights (eqs 12-15) with its sufficient statistics, the normal
//!   equations every least-squares fit shares, and recursive least squares (eqs 8-9).
//! * [`online`]: learning a periodic DMP while its frequency is being found (Section II-A,
//!   Appendix B): adaptive frequency oscillators, the adaptive Fourier series variant, and the
//!   online learner.
//! * [`generalize`]: the task library and its answer to a query (Section II-B to II-D, Figs. 1
//!   and 2), bandwidth selection (Fig. 11), reproduction errors (eqs 18-19) and the convex hull
//!   of the example queries.
//! * [`motion`]: movements in time: sampled trajectories, integration of a DMP (Table III) and
//!   the policy stepper a control loop runs, quintic segments.
//! * [`error`]: the crate's one error type.
//!
//! Architecture invariant: this crate is pure computation. It performs no I/O, spawns no threads
//! and contains no async code; services wrap it.

pub mod cartesian;
pub mod error;
pub mod generalize;
pub mod motion;
pub mod online;
pub mod primitive;
pub mod regression;

pub use error::{Error, Result, check_finite};

pub use primitive::basis::{DiscreteBasis, PeriodicBasis};
pub use primitive::dmp::{DiscreteDmp, PeriodicDmp, Policy, Primitive, Weights};
pub use primitive::fit::{PeriodicShape, fit_discrete, fit_periodic, forcing_target};
pub use primitive::gains::Gains;
pub use primitive::phase::{DiscretePhase, PeriodicPhase, wrap_angle};

pub use regression::gpr::{
    Gp, GpFitOptions, GpHyper, GpMean, GpMeanOutput, HyperUncertainty, Kernel, MeanFunction,
    MultiGp, NoiseModel, Prediction, VarianceCalibration,
};
pub use regression::lwr::{
    COORDINATE_TOLERANCE, GoalReading, LocalModel, Metric, coordinate_spacing, query_scales,
    tricube,
};
pub use regression::normal::{BandMatrix, NormalEquations, add_weighted};
pub use regression::rls::Rls;

pub use online::adaptive_fourier::AdaptiveFourier;
pub use online::finite_differences::{Differentiated, FiniteDifferences};
pub use online::frequency_estimator::{EstimatorConfig, FrequencyEstimator};
pub use online::oscillator_pool::AdaptiveOscillators;
pub use online::periodic_learner::{OnlinePeriodicConfig, OnlinePeriodicLearner};

pub use generalize::bandwidth::{
    AutoBandwidth, BandwidthCurve, BandwidthMethod, BandwidthPoint, BandwidthSelection,
    geometric_candidates, leave_one_out_curve, validation_curve,
};
pub use generalize::evaluate::{TrajectoryError, trajectory_error};
pub use generalize::evidence::{Outside, QueryGeometry, effective_examples, kernel_mass};
pub use generalize::hull::QueryHull;
pub use generalize::library::{
    Example, Generalized, LibraryConfig, LibraryKind, PeriodicTiming, QueryOptions,
    RepeatedQueries, TaskLibrary, Variant,
};

pub use motion::integrate::{Integrator, Rollout, StartState, Stepper, rollout};
pub use motion::policy_stepper::PolicyStepper;
pub use motion::quintic::{Boundary, Quintic};
pub use motion::trajectory::{Trajectory, differentiate, minimum_jerk};

pub use cartesian::{
    CartesianDmp, CartesianError, CartesianLibrary, CartesianStepper, OrientationDmp,
    PoseTrajectory, UnitQuaternion, fit_cartesian,
};
