//! Gaussian process regression of the task parameters g, tau and Omega (Section II-D, Appendix C).
//!
//! The attractor points `g_i`, the time constant `tau` (or the frequency `Omega`) of a generalized
//! movement are smooth functions of the query point `q`. Section II-D estimates them with Gaussian
//! process regression (GPR): the outputs of the `M` training examples are centred (Appendix C,
//! "subtracting the mean ... we can assume m(q) = 0"), modelled as a zero-mean GP with the
//! squared-exponential covariance of eq (37) plus observation noise `sigma_n^2 I` (eq 35), and
//! predicted with eq (36).
//!
//! # What is computed when
//!
//! * **Fit (off line, once).** The hyperparameters (`sigma_f`, one length scale per query
//!   coordinate, `sigma_n`) are chosen by maximizing the log marginal likelihood (ML-II) with its
//!   analytic gradient and a box-constrained L-BFGS; then `K(Q, Q) + sigma_n^2 I` is factored by
//!   Cholesky once (Fig. 2, `CollectTrainingData`) and the weights `z` of eq (16) are stored.
//! * **Mean (on line, cheap).** Eq (17): `mean(q*) = sum_k k(q*, q_k) z_k + mean(y)`, `O(M n)`
//!   and allocation-free ([`Gp::predict_mean`], [`MultiGp::predict_mean_into`]). A remote robot
//!   evaluates it itself with [`GpMean`], built from the numbers a fit exports ([`Gp::queries`],
//!   [`Gp::weights`], [`Gp::output_mean`], [`Gp::hyper`]) and computing the same sum as
//!   [`Gp::predict_mean`], bit for bit.
//! * **Variance (on line, `O(M^2)`).** The covariance formula under eq (36), evaluated as
//!   `k(q*, q*) - v^T v` with `v = L^{-1} k*` ([`Gp::predict`]): one kernel vector per output
//!   serves its mean and its variance, and the forward substitution runs on a packed copy of
//!   `L` (columns below the diagonal, stored once at fit time). [`MultiGp::predict`] runs the
//!   outputs' substitutions in lockstep, so that their independent dependency chains overlap.
//!
//! # Design decisions
//!
//! * Kernel: ARD squared exponential in **product** form (see [`GpHyper::kernel`] for why eq (37)
//!   is read as having a typo).
//! * The hyperparameter search works on outputs scaled to unit standard deviation, so that its
//!   starting points and boxes do not depend on the units of `g` or `tau`; [`GpHyper`] values are
//!   always reported and accepted in the original units.
//! * Large libraries use subset-of-data ML-II ([`GpFitOptions::max_fit_points`]); the final
//!   factorization and all predictions use every training point.
//! * Everything is deterministic: restarts use fixed starting points, no random numbers.
//! * The mean function is the outputs' average (Appendix C) by default; a linear trend in the
//!   query with its coefficients' uncertainty is an option ([`MeanFunction`], file `trend`).
//! * The noise `sigma_n` is fitted by default; outputs known to be exact pin it at the floor
//!   ([`NoiseModel`] says why the data cannot decide). The search reaches SciPy's L-BFGS-B
//!   optimum on the reaching datasets to within 1e-4 nats (`tests/gpr_ml2_reference.rs`).
//! * The reported variance accounts for the hyperparameters' own uncertainty by default: the
//!   variance of the mean over a Laplace approximation of their posterior at the ML-II
//!   optimum ([`HyperUncertainty`], file `hyper`), which ML-II's plug-in band misses beyond
//!   the border examples. The mean is unchanged.
//!
//! # Files
//!
//! The files split this one concept by job: `kernel` (eq 37, the covariance of eq 35 and the
//! kernel sum of eq 17), `data` (validated training queries and outputs), `likelihood` (the
//! ML-II objective and its search), `hyper` (the hyperparameters' posterior in the variance),
//! `model` ([`Gp`], [`MultiGp`]: factorization, mean and variance) and `mean` ([`GpMean`]).
//! Everything public is re-exported here and at the crate root.

mod data;
mod hyper;
#[cfg(test)]
mod hyper_tests;
mod kernel;
mod likelihood;
mod mean;
mod model;
#[cfg(test)]
mod tests;
mod trend;
#[cfg(test)]
mod trend_tests;

pub use hyper::HyperUncertainty;
pub use kernel::{GpHyper, Kernel};
pub use likelihood::{GpFitOptions, NoiseModel, VarianceCalibration};
pub use mean::{GpMean, GpMeanOutput};
pub use model::{Gp, MultiGp, Prediction};
pub use trend::MeanFunction;
