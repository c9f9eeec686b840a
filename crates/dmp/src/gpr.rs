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
//!   can evaluate it itself from [`Gp::queries`], [`Gp::weights`], [`Gp::output_mean`] and
//!   [`Gp::hyper`] with [`GpHyper::kernel`].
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

use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{Mat, Side};

use crate::error::{Error, Result, check_finite, check_len};

/// `ln(2 pi)`, for the normalising constant of the marginal likelihood.
const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// Relative jitter schedule for a covariance matrix that is numerically not positive definite:
/// `sigma_f^2 * 1e-10, 1e-9, ..., 1e-5` is added to the diagonal before giving up.
const JITTER_START: f64 = 1e-10;
const JITTER_TRIES: usize = 6;

/// Box of the log signal sd, in units of the output standard deviation. A prior amplitude above
/// a hundred times the observed spread only arises when ML-II trades amplitude against an
/// unidentifiably long length scale.
const SIGNAL_SD_BOUNDS: (f64, f64) = (1e-3, 1e2);
/// Box of each length scale, relative to the data range in that coordinate: far below it the GP
/// degenerates to spikes at the data; far above it the covariance matrix is numerically rank one.
const LENGTH_SCALE_BOUNDS: (f64, f64) = (1e-2, 1e2);
/// Upper end of the noise sd, relative to the output sd (all of the spread explained as noise).
const NOISE_SD_MAX: f64 = 1.0;

/// Hyperparameters of the covariance function, as natural logarithms.
///
/// Logs keep every parameter positive whatever the optimizer does, and make the search scale-free.
/// All values are in the units of the data: `exp(log_signal_sd)` and `exp(log_noise_sd)` in output
/// units, `exp(log_length_scales[i])` in units of query coordinate `i`.
#[derive(Debug, Clone, PartialEq)]
pub struct GpHyper {
    /// `ln sigma_f`: prior standard deviation of the latent function (eq 37).
    pub log_signal_sd: f64,
    /// `ln l_i`, one per query coordinate (eq 37).
    pub log_length_scales: Vec<f64>,
    /// `ln sigma_n`: standard deviation of the observation noise (eq 35).
    pub log_noise_sd: f64,
}

impl GpHyper {
    /// The covariance function `k(q, q')` of eq (37), in ARD product form:
    ///
    /// `k(q, q') = sigma_f^2 exp(-1/2 sum_i (q_i - q'_i)^2 / l_i^2)`.
    ///
    /// Eq (37) as printed reads `sigma_f^2 sum_i exp(-1/2 (q_i - q'_i)^2 / l_i^2)`, with the sum
    /// outside the exponential. We read that as a typo: a sum of one-dimensional kernels is an
    /// additive kernel, which models the output as `f_1(q_1) + f_2(q_2) + ...` and cannot represent
    /// any interaction between query coordinates, while the paper's reference \[42\] (Rasmussen &
    /// Williams, eq 5.1) and the phrase "infinite number of basis functions" describe the standard
    /// squared-exponential kernel with the sum inside the exponential.
    ///
    /// This is the function that [`Gp::predict_mean`] evaluates (there with `sigma_f^2` factored
    /// out of the sum, so results agree up to rounding), exposed so that a remote evaluator of
    /// eq (17) uses exactly the same kernel. It does not validate: both points must have
    /// `log_length_scales.len()` coordinates (longer slices are compared on that prefix).
    #[must_use]
    pub fn kernel(&self, a: &[f64], b: &[f64]) -> f64 {
        let inv_l2: Vec<f64> = self
            .log_length_scales
            .iter()
            .map(|l| (-2.0 * l).exp())
            .collect();
        (2.0 * self.log_signal_sd).exp() * (-0.5 * scaled_sq_dist(a, b, &inv_l2)).exp()
    }

    /// Checks the hyperparameters and turns them into the quantities the kernel uses.
    fn params(&self, dim: usize) -> Result<KernelParams> {
        check_len("log_length_scales", dim, self.log_length_scales.len())?;
        check_finite("log_signal_sd", &[self.log_signal_sd])?;
        check_finite("log_length_scales", &self.log_length_scales)?;
        check_finite("log_noise_sd", &[self.log_noise_sd])?;
        let signal_var = (2.0 * self.log_signal_sd).exp();
        if !(signal_var.is_finite() && signal_var > 0.0) {
            return Err(Error::InvalidParameter {
                name: "log_signal_sd",
                value: self.log_signal_sd,
                reason: "sigma_f^2 must be a positive finite number",
            });
        }
        let noise_var = (2.0 * self.log_noise_sd).exp();
        if !noise_var.is_finite() {
            return Err(Error::InvalidParameter {
                name: "log_noise_sd",
                value: self.log_noise_sd,
                reason: "sigma_n^2 overflows",
            });
        }
        let mut inv_l2 = Vec::with_capacity(dim);
        for &l in &self.log_length_scales {
            let w = (-2.0 * l).exp();
            // w = 0 would turn an infinite coordinate difference into inf * 0 = NaN.
            if !(w.is_finite() && w > 0.0) {
                return Err(Error::InvalidParameter {
                    name: "log_length_scales",
                    value: l,
                    reason: "1 / l^2 must be a positive finite number",
                });
            }
            inv_l2.push(w);
        }
        Ok(KernelParams {
            signal_var,
            inv_l2,
            noise_var,
        })
    }
}

/// The kernel in the form it is evaluated: `sigma_f^2`, `1 / l_i^2`, `sigma_n^2`.
#[derive(Debug, Clone)]
struct KernelParams {
    signal_var: f64,
    inv_l2: Vec<f64>,
    noise_var: f64,
}

/// `sum_i (a_i - b_i)^2 / l_i^2`, the exponent of eq (37) times -2.
#[inline]
fn scaled_sq_dist(a: &[f64], b: &[f64], inv_l2: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .zip(inv_l2)
        .map(|((x, y), w)| {
            let d = x - y;
            d * d * w
        })
        .sum()
}

/// Options of the ML-II hyperparameter search ([`Gp::fit`]).
#[derive(Debug, Clone, PartialEq)]
pub struct GpFitOptions {
    /// Number of deterministic starting points of the optimizer (at least 1). Start `r` uses
    /// length scales `c_r * range_i` with `c = 1, 1/2, 2, 1/4, 4, ...` and a noise sd of
    /// `10^-(1 + r mod 3)` output sds; the best optimum wins.
    pub restarts: usize,
    /// L-BFGS iterations per start.
    pub max_iterations: usize,
    /// Largest number of training points the likelihood is evaluated on. Each evaluation costs
    /// `O(m^3)`; above this, a deterministic evenly strided subset (points `floor(k M / m)`) is
    /// used for the hyperparameter search only (subset-of-data ML-II).
    pub max_fit_points: usize,
    /// Lower bound of `sigma_n` relative to the output standard deviation, in `(0, 1)`. Without it
    /// noise-free data drive `sigma_n` to zero and the covariance matrix to singularity.
    pub min_noise_sd_rel: f64,
}

impl Default for GpFitOptions {
    fn default() -> Self {
        Self {
            restarts: 3,
            max_iterations: 60,
            max_fit_points: 400,
            min_noise_sd_rel: 1e-6,
        }
    }
}

impl GpFitOptions {
    fn validate(&self) -> Result<()> {
        if self.restarts == 0 {
            return Err(Error::InvalidParameter {
                name: "restarts",
                value: 0.0,
                reason: "at least one optimizer start is needed",
            });
        }
        if self.max_fit_points == 0 {
            return Err(Error::InvalidParameter {
                name: "max_fit_points",
                value: 0.0,
                reason: "the likelihood needs at least one point",
            });
        }
        let r = self.min_noise_sd_rel;
        if !(r.is_finite() && r > 0.0 && r < NOISE_SD_MAX) {
            return Err(Error::InvalidParameter {
                name: "min_noise_sd_rel",
                value: r,
                reason: "must lie in (0, 1)",
            });
        }
        Ok(())
    }
}

/// Predictive distribution of one output at one query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// Predictive mean, eq (36), in output units.
    pub mean: f64,
    /// Predictive variance of the latent function (the formula under eq (36)), in squared output
    /// units. It does **not** include the observation noise; add [`Gp::noise_variance`] for the
    /// variance of a new noisy observation. Rounding can make the formula slightly negative at
    /// training points; such values are clamped to 0.
    pub variance: f64,
}

/// A Gaussian process for one scalar output (one `g_i`, or `tau`, or `Omega`).
///
/// Holds the training queries, the Cholesky factor of `K(Q, Q) + sigma_n^2 I` and the weights `z`
/// of eq (16). Memory is `O(M^2)` (the factor, packed, needed for the variance).
#[derive(Clone)]
pub struct Gp {
    dim: usize,
    /// Training queries, row-major `M x dim`.
    queries: Vec<f64>,
    /// `z = [K + sigma_n^2 I]^{-1} (y - mean)`, eq (16).
    z: Vec<f64>,
    /// Mean of the training outputs, subtracted before regression (Appendix C).
    mean: f64,
    hyper: GpHyper,
    params: KernelParams,
    /// Diagonal jitter that was needed on top of `sigma_n^2` to factor the matrix (usually 0).
    jitter: f64,
    /// The lower Cholesky factor `L` of `K + sigma_n^2 I` (eq 35, plus jitter), packed by
    /// columns: column j is `L[j..M, j]`, diagonal first, so the substitution `v = L^{-1} k*` of
    /// the variance reads it front to back. Half the memory of the square factor.
    l_cols: Vec<f64>,
    /// `1 / L[j, j]`: the substitution multiplies by it.
    l_inv_diag: Vec<f64>,
    lml: f64,
}

impl std::fmt::Debug for Gp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // The Cholesky factor has M^2 entries: summarize instead of printing it.
        f.debug_struct("Gp")
            .field("points", &self.len())
            .field("dim", &self.dim)
            .field("mean", &self.mean)
            .field("hyper", &self.hyper)
            .field("jitter", &self.jitter)
            .field("log_marginal_likelihood", &self.lml)
            .finish_non_exhaustive()
    }
}

impl Gp {
    /// Fits one output: ML-II hyperparameters (see [`GpFitOptions`]), then one Cholesky
    /// factorization of the covariance of all points.
    ///
    /// `queries[k]` is the query point `q_k` of example `k` and `y[k]` its output.
    ///
    /// # Errors
    /// [`Error::Empty`] without data, [`Error::LengthMismatch`] for ragged queries or a `y` of the
    /// wrong length, [`Error::NonFinite`] for NaN/inf (query indices are flat, row-major),
    /// [`Error::DuplicateQuery`] for two identical queries, [`Error::InvalidParameter`] for bad
    /// options, [`Error::Singular`] if the covariance cannot be factored even with jitter.
    pub fn fit<Q: AsRef<[f64]>>(queries: &[Q], y: &[f64], opts: &GpFitOptions) -> Result<Gp> {
        opts.validate()?;
        let data = QueryData::new(queries)?;
        Self::fit_validated(&data, y, opts)
    }

    /// Builds the GP with fixed hyperparameters (original units): one Cholesky factorization.
    ///
    /// # Errors
    /// As [`Gp::fit`]; in addition [`Error::LengthMismatch`] if the hyperparameters have the wrong
    /// number of length scales and [`Error::NonFinite`] / [`Error::InvalidParameter`] for
    /// unusable hyperparameters.
    pub fn with_hyper<Q: AsRef<[f64]>>(queries: &[Q], y: &[f64], hyper: GpHyper) -> Result<Gp> {
        let data = QueryData::new(queries)?;
        let out = Outputs::new(y, data.len())?;
        Self::build(&data, &out, hyper)
    }

    fn fit_validated(data: &QueryData, y: &[f64], opts: &GpFitOptions) -> Result<Gp> {
        let out = Outputs::new(y, data.len())?;
        let hyper = optimize_hyper(data, &out, opts)?;
        Self::build(data, &out, hyper)
    }

    /// Factors `K(Q, Q) + sigma_n^2 I` (with jitter if needed) and precomputes `z` of eq (16).
    fn build(data: &QueryData, out: &Outputs, hyper: GpHyper) -> Result<Gp> {
        let params = hyper.params(data.dim)?;
        let n = data.len();
        let k = covariance(&data.flat, data.dim, &params);
        let (llt, jitter) = factor_with_jitter(k, params.signal_var)?;
        let mut z = Mat::from_fn(n, 1, |i, _| out.centred[i]);
        llt.solve_in_place(z.as_mut());
        let z: Vec<f64> = z.col_as_slice(0).to_vec();
        let fit: f64 = out.centred.iter().zip(&z).map(|(a, b)| a * b).sum();
        let l = llt.L();
        let log_det_half: f64 = (0..n).map(|i| l[(i, i)].ln()).sum();
        let lml = -0.5 * fit - log_det_half - 0.5 * n as f64 * LN_2PI;
        let mut l_cols = Vec::with_capacity(n * (n + 1) / 2);
        for j in 0..n {
            l_cols.extend((j..n).map(|i| l[(i, j)]));
        }
        let l_inv_diag = (0..n).map(|j| 1.0 / l[(j, j)]).collect();
        Ok(Gp {
            dim: data.dim,
            queries: data.flat.clone(),
            z,
            mean: out.mean,
            hyper,
            params,
            jitter,
            l_cols,
            l_inv_diag,
            lml,
        })
    }

    fn check_query(&self, q: &[f64]) -> Result<()> {
        check_len("query", self.dim, q.len())?;
        check_finite("query", q)
    }

    /// Predictive mean, eq (17): `sum_k k(q, q_k) z_k + mean(y)`. `O(M n)`, no allocation: this is
    /// the path for control loops.
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] if `q` has the wrong dimension, [`Error::NonFinite`] for NaN/inf.
    pub fn predict_mean(&self, q: &[f64]) -> Result<f64> {
        self.check_query(q)?;
        Ok(self.mean_unchecked(q))
    }

    fn mean_unchecked(&self, q: &[f64]) -> f64 {
        let p = &self.params;
        let s: f64 = self
            .queries
            .chunks_exact(self.dim)
            .zip(&self.z)
            .map(|(qk, zk)| (-0.5 * scaled_sq_dist(q, qk, &p.inv_l2)).exp() * zk)
            .sum();
        p.signal_var * s + self.mean
    }

    /// Predictive mean (eq 36) and latent variance (the covariance formula under eq 36) at `q`.
    /// `O(M^2)` for the triangular solve `v = L^{-1} k*`.
    ///
    /// # Errors
    /// As [`Gp::predict_mean`].
    pub fn predict(&self, q: &[f64]) -> Result<Prediction> {
        self.check_query(q)?;
        let mut kstar = vec![0.0; self.len()];
        let mean = self.kernel_vector(q, &mut kstar);
        let vtv = latent_vtv(&[self], &mut kstar)[0];
        Ok(Prediction {
            mean,
            variance: (self.params.signal_var - vtv).max(0.0),
        })
    }

    /// Writes `k* = k(q, Q)` into `kstar` (M entries) and returns the mean of eq (17).
    ///
    /// One kernel evaluation per training point serves the mean and the variance; the mean is
    /// summed in the same order as the eq (17) path (`mean_unchecked`), so mean-only and full
    /// predictions agree bit for bit (z can be large for nearly noise-free data, so rounding
    /// order matters).
    fn kernel_vector(&self, q: &[f64], kstar: &mut [f64]) -> f64 {
        let p = &self.params;
        debug_assert_eq!(kstar.len(), self.len());
        let mut s = 0.0;
        for ((slot, qk), zk) in kstar
            .iter_mut()
            .zip(self.queries.chunks_exact(self.dim))
            .zip(&self.z)
        {
            let e = (-0.5 * scaled_sq_dist(q, qk, &p.inv_l2)).exp();
            s += e * zk;
            *slot = p.signal_var * e;
        }
        p.signal_var * s + self.mean
    }

    /// Hyperparameters in original units (fitted by ML-II or given to [`Gp::with_hyper`]).
    #[must_use]
    pub fn hyper(&self) -> &GpHyper {
        &self.hyper
    }

    /// Log marginal likelihood `ln p(y | Q, theta)` of all training data under [`Gp::hyper`]
    /// (Rasmussen & Williams eq 2.30), in original output units, including any jitter.
    #[must_use]
    pub fn log_marginal_likelihood(&self) -> f64 {
        self.lml
    }

    /// Number of training points `M`.
    #[must_use]
    pub fn len(&self) -> usize {
        self.z.len()
    }

    /// Always false: a GP has at least one training point.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.z.is_empty()
    }

    /// Dimension `n` of the query space.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Training queries `Q`, row-major `M x dim` (row `k` is `q_k`).
    #[must_use]
    pub fn queries(&self) -> &[f64] {
        &self.queries
    }

    /// Weights `z = [K(Q, Q) + sigma_n^2 I]^{-1} (y - mean(y))` of eq (16); with
    /// [`GpHyper::kernel`], [`Gp::queries`] and [`Gp::output_mean`] they are all a remote
    /// evaluator of eq (17) needs.
    #[must_use]
    pub fn weights(&self) -> &[f64] {
        &self.z
    }

    /// Mean of the training outputs, added back to every prediction.
    #[must_use]
    pub fn output_mean(&self) -> f64 {
        self.mean
    }

    /// `sigma_n^2`, the observation-noise variance (not included in [`Prediction::variance`]).
    #[must_use]
    pub fn noise_variance(&self) -> f64 {
        self.params.noise_var
    }

    /// Extra diagonal term that was needed to factor the covariance (0 unless the matrix was
    /// numerically not positive definite). The weights and variances include it: it acts as
    /// additional noise variance.
    #[must_use]
    pub fn jitter(&self) -> f64 {
        self.jitter
    }
}

/// Several outputs regressed on the same queries, each with its own hyperparameters: the `D`
/// attractor points and `tau` (or `Omega`) of Section II-D, plus any extra outputs.
#[derive(Debug, Clone)]
pub struct MultiGp {
    outputs: Vec<Gp>,
}

impl MultiGp {
    /// Fits every output independently (ML-II per output) on the same validated queries.
    ///
    /// # Errors
    /// As [`Gp::fit`]; [`Error::Empty`] if there are no outputs.
    pub fn fit<Q: AsRef<[f64]>, Y: AsRef<[f64]>>(
        queries: &[Q],
        outputs: &[Y],
        opts: &GpFitOptions,
    ) -> Result<MultiGp> {
        opts.validate()?;
        if outputs.is_empty() {
            return Err(Error::Empty("GPR needs at least one output"));
        }
        let data = QueryData::new(queries)?;
        let outputs = outputs
            .iter()
            .map(|y| Gp::fit_validated(&data, y.as_ref(), opts))
            .collect::<Result<Vec<_>>>()?;
        Ok(MultiGp { outputs })
    }

    /// Builds every output with fixed hyperparameters, `hypers[o]` for `outputs[o]`.
    ///
    /// # Errors
    /// As [`Gp::with_hyper`]; [`Error::LengthMismatch`] if `hypers` and `outputs` differ in
    /// length, [`Error::Empty`] if there are no outputs.
    pub fn with_hyper<Q: AsRef<[f64]>, Y: AsRef<[f64]>>(
        queries: &[Q],
        outputs: &[Y],
        hypers: Vec<GpHyper>,
    ) -> Result<MultiGp> {
        if outputs.is_empty() {
            return Err(Error::Empty("GPR needs at least one output"));
        }
        check_len("hypers", outputs.len(), hypers.len())?;
        let data = QueryData::new(queries)?;
        let outputs = outputs
            .iter()
            .zip(hypers)
            .map(|(y, h)| Gp::build(&data, &Outputs::new(y.as_ref(), data.len())?, h))
            .collect::<Result<Vec<_>>>()?;
        Ok(MultiGp { outputs })
    }

    /// Wraps already built GPs; they must share the query dimension.
    ///
    /// # Errors
    /// [`Error::Empty`] for no outputs, [`Error::LengthMismatch`] for differing dimensions.
    pub fn from_outputs(outputs: Vec<Gp>) -> Result<MultiGp> {
        let first = outputs
            .first()
            .ok_or(Error::Empty("GPR needs at least one output"))?;
        let dim = first.dim();
        for gp in &outputs {
            check_len("query dimension", dim, gp.dim())?;
        }
        Ok(MultiGp { outputs })
    }

    /// The per-output GPs, in the order the outputs were given.
    #[must_use]
    pub fn outputs(&self) -> &[Gp] {
        &self.outputs
    }

    /// Number of outputs.
    #[must_use]
    pub fn len(&self) -> usize {
        self.outputs.len()
    }

    /// Always false: construction requires at least one output.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.outputs.is_empty()
    }

    /// Dimension of the query space.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.outputs.first().map_or(0, Gp::dim)
    }

    /// Mean and latent variance of every output at `q`.
    ///
    /// # Errors
    /// As [`Gp::predict`].
    pub fn predict(&self, q: &[f64]) -> Result<Vec<Prediction>> {
        let Some(first) = self.outputs.first() else {
            return Ok(Vec::new());
        };
        first.check_query(q)?;
        let m = first.len();
        if self.outputs.iter().any(|gp| gp.len() != m) {
            // Outputs of `from_outputs` on different training sets: one at a time.
            return self.outputs.iter().map(|gp| gp.predict(q)).collect();
        }
        // All outputs share the training queries: their kernel vectors side by side, then the
        // substitutions in lockstep (`latent_vtv`).
        let mut kstar = vec![0.0; self.outputs.len() * m];
        let means: Vec<f64> = self
            .outputs
            .iter()
            .zip(kstar.chunks_exact_mut(m))
            .map(|(gp, k)| gp.kernel_vector(q, k))
            .collect();
        let gps: Vec<&Gp> = self.outputs.iter().collect();
        let vtv = latent_vtv(&gps, &mut kstar);
        Ok(self
            .outputs
            .iter()
            .zip(means.into_iter().zip(vtv))
            .map(|(gp, (mean, vtv))| Prediction {
                mean,
                variance: (gp.params.signal_var - vtv).max(0.0),
            })
            .collect())
    }

    /// Means of all outputs at `q` (eq 17) into `out`, without allocating.
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] if `out` does not have one slot per output or `q` has the wrong
    /// dimension, [`Error::NonFinite`] for a NaN/inf query.
    pub fn predict_mean_into(&self, q: &[f64], out: &mut [f64]) -> Result<()> {
        check_len("out", self.outputs.len(), out.len())?;
        if let Some(first) = self.outputs.first() {
            first.check_query(q)?;
        }
        for (o, gp) in out.iter_mut().zip(&self.outputs) {
            *o = gp.mean_unchecked(q);
        }
        Ok(())
    }
}

/// `v^T v` with `v = L^{-1} k*` for each GP in `gps` (all with the same M), `kstar` holding
/// their kernel vectors one after the other (`kstar[c * M..(c + 1) * M]` for GP c); the
/// kernel vectors are overwritten with the `v`s. The latent variance is then
/// `k(q, q) - v^T v` (the formula under eq 36).
///
/// Forward substitution by columns (Rasmussen & Williams Alg. 2.1, line 5): once `v_j` is
/// known, column j of L removes it from the rows below, and the squares are summed in index
/// order. Each substitution is a chain of M dependent steps, but the GPs' chains are
/// independent: running them in lockstep, column j of every GP before column j + 1, gives the
/// processor independent work to overlap (8 outputs for a 7-DOF arm: goals and tau).
fn latent_vtv(gps: &[&Gp], kstar: &mut [f64]) -> Vec<f64> {
    let m = gps.first().map_or(0, |gp| gp.len());
    debug_assert!(gps.iter().all(|gp| gp.len() == m));
    debug_assert_eq!(kstar.len(), gps.len() * m);
    let mut vtv = vec![0.0; gps.len()];
    // Per GP: the columns of L not yet used.
    let mut cols: Vec<&[f64]> = gps.iter().map(|gp| &gp.l_cols[..]).collect();
    for j in 0..m {
        for (c, gp) in gps.iter().enumerate() {
            let (col, rest) = cols[c].split_at(m - j);
            cols[c] = rest;
            let v = &mut kstar[c * m..(c + 1) * m];
            let vj = v[j] * gp.l_inv_diag[j];
            v[j] = vj;
            vtv[c] += vj * vj;
            for (r, l) in v[j + 1..].iter_mut().zip(&col[1..]) {
                *r -= l * vj;
            }
        }
    }
    vtv
}

/// Validated training queries, flattened row-major.
struct QueryData {
    dim: usize,
    flat: Vec<f64>,
    /// Per-coordinate spread `max - min`, or 1.0 where it is 0 (a single point, or a coordinate
    /// that never varies): the natural unit for length scales.
    ranges: Vec<f64>,
}

impl QueryData {
    fn new<Q: AsRef<[f64]>>(queries: &[Q]) -> Result<QueryData> {
        let first = queries
            .first()
            .ok_or(Error::Empty("GPR needs at least one training query"))?;
        let dim = first.as_ref().len();
        if dim == 0 {
            return Err(Error::Empty("query points have no coordinates"));
        }
        let mut flat = Vec::with_capacity(queries.len() * dim);
        for q in queries {
            let q = q.as_ref();
            check_len("queries", dim, q.len())?;
            if let Some(i) = q.iter().position(|v| !v.is_finite()) {
                return Err(Error::NonFinite {
                    field: "queries",
                    index: flat.len() + i,
                    value: q[i],
                });
            }
            flat.extend_from_slice(q);
        }
        check_duplicates(&flat, dim)?;
        let mut ranges = Vec::with_capacity(dim);
        for i in 0..dim {
            let (lo, hi) = flat
                .iter()
                .skip(i)
                .step_by(dim)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                });
            let r = hi - lo;
            if !r.is_finite() {
                return Err(Error::InvalidParameter {
                    name: "queries",
                    value: r,
                    reason: "the spread of a query coordinate overflows f64",
                });
            }
            ranges.push(if r > 0.0 { r } else { 1.0 });
        }
        Ok(QueryData { dim, flat, ranges })
    }

    fn len(&self) -> usize {
        self.flat.len() / self.dim
    }
}

/// Rejects exactly coincident queries, which make `K(Q, Q)` singular without noise and are a
/// library error (two examples for one situation). Sort-based, `O(M log M)`.
fn check_duplicates(flat: &[f64], dim: usize) -> Result<()> {
    let m = flat.len() / dim;
    let row = |k: usize| &flat[k * dim..(k + 1) * dim];
    let mut order: Vec<usize> = (0..m).collect();
    // `+ 0.0` maps -0.0 to +0.0 so that total_cmp agrees with `==` (distance 0).
    let cmp = |a: usize, b: usize| {
        row(a)
            .iter()
            .zip(row(b))
            .map(|(x, y)| (x + 0.0).total_cmp(&(y + 0.0)))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    };
    order.sort_by(|&a, &b| cmp(a, b));
    for w in order.windows(2) {
        if cmp(w[0], w[1]).is_eq() {
            return Err(Error::DuplicateQuery {
                first: w[0].min(w[1]),
                second: w[0].max(w[1]),
            });
        }
    }
    Ok(())
}

/// Validated outputs: mean, spread and centred values.
struct Outputs {
    mean: f64,
    /// Standard deviation, or 1.0 for constant outputs.
    scale: f64,
    centred: Vec<f64>,
}

impl Outputs {
    fn new(y: &[f64], m: usize) -> Result<Outputs> {
        check_len("y", m, y.len())?;
        check_finite("y", y)?;
        let n = m as f64;
        // Summing y/n cannot overflow even for values near f64::MAX.
        let mean: f64 = y.iter().map(|v| v / n).sum();
        let centred: Vec<f64> = y.iter().map(|v| v - mean).collect();
        let peak = centred.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        if !peak.is_finite() {
            return Err(Error::InvalidParameter {
                name: "y",
                value: peak,
                reason: "the spread of the outputs overflows f64",
            });
        }
        let sd = if peak > 0.0 {
            peak * (centred.iter().map(|v| (v / peak).powi(2)).sum::<f64>() / n).sqrt()
        } else {
            0.0
        };
        let scale = if sd.is_normal() { sd } else { 1.0 };
        Ok(Outputs {
            mean,
            scale,
            centred,
        })
    }
}

/// `K(Q, Q) + sigma_n^2 I` (eq 35), lower triangle only (all that Cholesky reads).
fn covariance(flat: &[f64], dim: usize, p: &KernelParams) -> Mat<f64> {
    let n = flat.len() / dim;
    let mut k = Mat::<f64>::zeros(n, n);
    for c in 0..n {
        let qc = &flat[c * dim..(c + 1) * dim];
        let col = k.col_as_slice_mut(c);
        col[c] = p.signal_var + p.noise_var;
        for (r, slot) in col.iter_mut().enumerate().skip(c + 1) {
            let qr = &flat[r * dim..(r + 1) * dim];
            *slot = p.signal_var * (-0.5 * scaled_sq_dist(qr, qc, &p.inv_l2)).exp();
        }
    }
    k
}

/// Cholesky of the covariance; on failure retries with growing diagonal jitter
/// (`sigma_f^2 * 1e-10 ... 1e-5`) before reporting [`Error::Singular`].
fn factor_with_jitter(
    mut k: Mat<f64>,
    signal_var: f64,
) -> Result<(faer::linalg::solvers::Llt<f64>, f64)> {
    if let Ok(llt) = k.llt(Side::Lower) {
        return Ok((llt, 0.0));
    }
    let n = k.nrows();
    let mut added = 0.0;
    let mut jitter = signal_var * JITTER_START;
    for _ in 0..JITTER_TRIES {
        for i in 0..n {
            k[(i, i)] += jitter - added;
        }
        added = jitter;
        if let Ok(llt) = k.llt(Side::Lower) {
            return Ok((llt, jitter));
        }
        jitter *= 10.0;
    }
    Err(Error::Singular {
        what: "GPR covariance",
    })
}

/// Negative log marginal likelihood of centred outputs scaled to unit sd, as a function of
/// `theta = [ln sigma_f, ln l_1, ..., ln l_n, ln sigma_n]` (Rasmussen & Williams eq 2.30):
///
/// `-ln p(y | Q, theta) = 1/2 y^T K_y^{-1} y + 1/2 ln |K_y| + M/2 ln 2 pi`, `K_y = K + sigma_n^2 I`.
struct NegLogMarginal<'a> {
    flat: &'a [f64],
    dim: usize,
    y: &'a [f64],
}

/// What the value computation leaves for the gradient: the factor, `alpha = K_y^{-1} y` and
/// `K_y` itself (whose off-diagonal entries are the noise-free kernel values).
struct NlmlState {
    llt: faer::linalg::solvers::Llt<f64>,
    alpha: Vec<f64>,
    k: Mat<f64>,
    params: KernelParams,
}

impl NegLogMarginal<'_> {
    fn params(&self, theta: &[f64]) -> KernelParams {
        KernelParams {
            signal_var: (2.0 * theta[0]).exp(),
            inv_l2: theta[1..=self.dim]
                .iter()
                .map(|l| (-2.0 * l).exp())
                .collect(),
            noise_var: (2.0 * theta[self.dim + 1]).exp(),
        }
    }
}

impl Objective for NegLogMarginal<'_> {
    type State = NlmlState;

    fn value(&mut self, theta: &[f64]) -> Option<(f64, NlmlState)> {
        let params = self.params(theta);
        let k = covariance(self.flat, self.dim, &params);
        // A failed factorization means the point is numerically infeasible: the line search
        // backtracks from it.
        let llt = k.llt(Side::Lower).ok()?;
        let n = self.y.len();
        let mut alpha = Mat::from_fn(n, 1, |i, _| self.y[i]);
        llt.solve_in_place(alpha.as_mut());
        let alpha = alpha.col_as_slice(0).to_vec();
        let fit: f64 = self.y.iter().zip(&alpha).map(|(a, b)| a * b).sum();
        let l = llt.L();
        let log_det_half: f64 = (0..n).map(|i| l[(i, i)].ln()).sum();
        let f = 0.5 * fit + log_det_half + 0.5 * n as f64 * LN_2PI;
        f.is_finite().then_some((
            f,
            NlmlState {
                llt,
                alpha,
                k,
                params,
            },
        ))
    }

    /// `d(-ln p)/d theta_j = -1/2 tr((alpha alpha^T - K_y^{-1}) dK_y/d theta_j)`
    /// (Rasmussen & Williams eq 5.9) with, for the log-parameters,
    /// `dK_y/d ln sigma_f = 2 K_f`, `dK_y/d ln l_i = K_f .* (q_i - q'_i)^2 / l_i^2`,
    /// `dK_y/d ln sigma_n = 2 sigma_n^2 I`. The symmetric trace is summed over the lower triangle.
    fn gradient(&mut self, _theta: &[f64], s: &NlmlState, g: &mut [f64]) {
        let n = self.y.len();
        let dim = self.dim;
        let kinv = s.llt.inverse();
        let a = &s.alpha;
        let mut d_sf = 0.0;
        let mut d_sn = 0.0;
        let mut d_l = vec![0.0; dim];
        let mut diffs = vec![0.0; dim];
        for c in 0..n {
            let qc = &self.flat[c * dim..(c + 1) * dim];
            let kcol = s.k.col_as_slice(c);
            let icol = kinv.col_as_slice(c);
            let w_diag = a[c] * a[c] - icol[c];
            d_sf += w_diag * s.params.signal_var;
            d_sn += w_diag * s.params.noise_var;
            for r in c + 1..n {
                let qr = &self.flat[r * dim..(r + 1) * dim];
                // Off-diagonal pairs appear twice in the trace.
                let wk = 2.0 * (a[r] * a[c] - icol[r]) * kcol[r];
                d_sf += wk;
                for ((d, x), y) in diffs.iter_mut().zip(qr).zip(qc) {
                    *d = (x - y) * (x - y);
                }
                for ((acc, d), w) in d_l.iter_mut().zip(&diffs).zip(&s.params.inv_l2) {
                    *acc += 0.5 * wk * d * w;
                }
            }
        }
        g[0] = -d_sf;
        for (gi, d) in g[1..=dim].iter_mut().zip(&d_l) {
            *gi = -d;
        }
        g[dim + 1] = -d_sn;
    }
}

/// ML-II: maximizes the (subset) marginal likelihood over the log-hyperparameters from a few
/// deterministic starts and returns the best, converted to original units.
fn optimize_hyper(data: &QueryData, out: &Outputs, opts: &GpFitOptions) -> Result<GpHyper> {
    let dim = data.dim;
    let m = data.len();
    let scaled: Vec<f64> = out.centred.iter().map(|v| v / out.scale).collect();
    let ln_scale = out.scale.ln();
    let log_ranges: Vec<f64> = data.ranges.iter().map(|r| r.ln()).collect();

    let noise_lo = opts.min_noise_sd_rel.ln();
    let mut lo = vec![SIGNAL_SD_BOUNDS.0.ln()];
    let mut hi = vec![SIGNAL_SD_BOUNDS.1.ln()];
    lo.extend(log_ranges.iter().map(|r| r + LENGTH_SCALE_BOUNDS.0.ln()));
    hi.extend(log_ranges.iter().map(|r| r + LENGTH_SCALE_BOUNDS.1.ln()));
    lo.push(noise_lo);
    hi.push(NOISE_SD_MAX.ln());

    let start = |r: usize| -> Vec<f64> {
        // Length-scale factors 1, 1/2, 2, 1/4, 4, ...; noise 0.1, 0.01, 0.001, 0.1, ...
        let e = r.div_ceil(2) as f64;
        let ln_factor = if r % 2 == 1 { -e } else { e } * std::f64::consts::LN_2;
        let mut theta = vec![0.0];
        theta.extend(log_ranges.iter().map(|l| l + ln_factor));
        theta.push(-((1 + r % 3) as f64) * std::f64::consts::LN_10);
        for ((t, l), h) in theta.iter_mut().zip(&lo).zip(&hi) {
            *t = t.clamp(*l, *h);
        }
        theta
    };

    let to_hyper = |theta: &[f64]| GpHyper {
        log_signal_sd: theta[0] + ln_scale,
        log_length_scales: theta[1..=dim].to_vec(),
        log_noise_sd: theta[dim + 1] + ln_scale,
    };

    // Constant outputs carry no information about the hyperparameters (and their likelihood is
    // maximized by a degenerate covariance): keep the first start.
    if m < 2 || scaled.iter().all(|v| *v == 0.0) {
        return Ok(to_hyper(&start(0)));
    }

    // Subset-of-data ML-II: an evenly strided subset when the library is large.
    let (sub_q, sub_y) = if m > opts.max_fit_points {
        let s = opts.max_fit_points;
        let mut q = Vec::with_capacity(s * dim);
        let mut y = Vec::with_capacity(s);
        for k in 0..s {
            let i = k * m / s;
            q.extend_from_slice(&data.flat[i * dim..(i + 1) * dim]);
            y.push(scaled[i]);
        }
        (q, y)
    } else {
        (data.flat.clone(), scaled)
    };
    let mut objective = NegLogMarginal {
        flat: &sub_q,
        dim,
        y: &sub_y,
    };
    let mut best: Option<(Vec<f64>, f64)> = None;
    for r in 0..opts.restarts {
        let Some((theta, f)) =
            minimize_in_box(&mut objective, &start(r), &lo, &hi, opts.max_iterations)
        else {
            continue;
        };
        if best.as_ref().is_none_or(|(_, fb)| f < *fb) {
            best = Some((theta, f));
        }
    }
    let (theta, _) = best.ok_or(Error::Singular {
        what: "GPR covariance",
    })?;
    Ok(to_hyper(&theta))
}

/// A smooth function to minimize: the value may fail (infeasible point); the gradient reuses
/// what the value computed, so rejected line-search trials never pay for a gradient.
trait Objective {
    type State;
    fn value(&mut self, x: &[f64]) -> Option<(f64, Self::State)>;
    fn gradient(&mut self, x: &[f64], state: &Self::State, g: &mut [f64]);
}

/// Box-constrained limited-memory BFGS (projected quasi-Newton) with an Armijo backtracking line
/// search.
///
/// Each iteration: components at a bound whose gradient pushes outward are frozen (the active
/// set); the L-BFGS two-loop recursion (Nocedal & Wright, Alg. 7.4) turns the free gradient into a
/// direction; the step `x + t d` is projected onto the box and halved until
/// `f(x_new) <= f(x) + 1e-4 g^T (x_new - x)`. Curvature pairs with `s^T y <= 0` are skipped so the
/// inverse-Hessian model stays positive definite. Stops on a small projected gradient, a
/// negligible decrease, a failed line search or `max_iterations`.
///
/// Returns `None` if the starting point itself is infeasible.
fn minimize_in_box<O: Objective>(
    obj: &mut O,
    x0: &[f64],
    lo: &[f64],
    hi: &[f64],
    max_iterations: usize,
) -> Option<(Vec<f64>, f64)> {
    const MEMORY: usize = 8;
    const ARMIJO: f64 = 1e-4;
    const GTOL: f64 = 1e-6;
    const FTOL: f64 = 1e-10;
    let n = x0.len();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();

    let mut x = x0.to_vec();
    let (mut f, state) = obj.value(&x)?;
    let mut g = vec![0.0; n];
    obj.gradient(&x, &state, &mut g);
    let mut mem: std::collections::VecDeque<(Vec<f64>, Vec<f64>, f64)> =
        std::collections::VecDeque::with_capacity(MEMORY);
    let mut g_new = vec![0.0; n];

    for _ in 0..max_iterations {
        // Projected gradient: zero where the bound blocks the descent direction.
        let free: Vec<bool> = (0..n)
            .map(|i| !((x[i] <= lo[i] && g[i] > 0.0) || (x[i] >= hi[i] && g[i] < 0.0)))
            .collect();
        let pg: Vec<f64> = g
            .iter()
            .zip(&free)
            .map(|(gi, fr)| if *fr { *gi } else { 0.0 })
            .collect();
        let pg_norm = pg.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        if pg_norm <= GTOL * (1.0 + f.abs()) {
            break;
        }

        // Two-loop recursion on the free gradient.
        let mut d = pg.clone();
        let mut alphas = Vec::with_capacity(mem.len());
        for (s, y, rho) in mem.iter().rev() {
            let a = rho * dot(s, &d);
            d.iter_mut().zip(y).for_each(|(di, yi)| *di -= a * yi);
            alphas.push(a);
        }
        if let Some((s, y, _)) = mem.back() {
            let gamma = dot(s, y) / dot(y, y);
            d.iter_mut().for_each(|di| *di *= gamma);
        } else {
            // No curvature information yet: a unit step moves each log-parameter by at most 1.
            d.iter_mut().for_each(|di| *di /= pg_norm);
        }
        for ((s, y, rho), a) in mem.iter().zip(alphas.iter().rev()) {
            let b = rho * dot(y, &d);
            d.iter_mut().zip(s).for_each(|(di, si)| *di += (a - b) * si);
        }
        d.iter_mut()
            .zip(&free)
            .for_each(|(di, fr)| *di = if *fr { -*di } else { 0.0 });
        if dot(&d, &pg) >= 0.0 {
            // The model lost positive definiteness on the free subspace: restart from steepest
            // descent.
            mem.clear();
            d = pg.iter().map(|v| -v / pg_norm).collect();
        }

        // Projected Armijo backtracking.
        let mut t = 1.0;
        let mut accepted = None;
        for _ in 0..30 {
            let x_new: Vec<f64> = (0..n)
                .map(|i| (x[i] + t * d[i]).clamp(lo[i], hi[i]))
                .collect();
            let step: Vec<f64> = x_new.iter().zip(&x).map(|(a, b)| a - b).collect();
            if step.iter().all(|s| *s == 0.0) {
                break;
            }
            let decrease = dot(&g, &step).min(0.0);
            let trial = obj.value(&x_new).filter(|(f_new, _)| {
                *f_new < f + ARMIJO * decrease || (decrease == 0.0 && *f_new < f)
            });
            if let Some((f_new, st)) = trial {
                accepted = Some((x_new, step, f_new, st));
                break;
            }
            t *= 0.5;
        }
        let Some((x_new, s, f_new, st)) = accepted else {
            break;
        };
        obj.gradient(&x_new, &st, &mut g_new);
        let y: Vec<f64> = g_new.iter().zip(&g).map(|(a, b)| a - b).collect();
        let sy = dot(&s, &y);
        if sy > 1e-12 * dot(&s, &s).sqrt() * dot(&y, &y).sqrt() {
            if mem.len() == MEMORY {
                mem.pop_front();
            }
            mem.push_back((s, y, 1.0 / sy));
        }
        let converged = f - f_new <= FTOL * (1.0 + f.abs());
        x = x_new;
        f = f_new;
        std::mem::swap(&mut g, &mut g_new);
        if converged {
            break;
        }
    }
    Some((x, f))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic pseudo-random numbers in [0, 1) (64-bit LCG, high bits).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn smooth(q: &[f64]) -> f64 {
        (3.0 * q[0]).sin() + q[1] * q[1]
    }

    fn grid(n0: usize, n1: usize) -> Vec<Vec<f64>> {
        let mut g = Vec::new();
        for i in 0..n0 {
            for j in 0..n1 {
                g.push(vec![i as f64 / (n0 - 1) as f64, j as f64 / (n1 - 1) as f64]);
            }
        }
        g
    }

    fn random_data(m: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<f64>) {
        let mut rng = Lcg(seed);
        let q: Vec<Vec<f64>> = (0..m).map(|_| vec![2.0 * rng.next(), rng.next()]).collect();
        let y = q
            .iter()
            .map(|p| smooth(p) + 0.05 * (rng.next() - 0.5))
            .collect();
        (q, y)
    }

    #[test]
    fn analytic_gradient_matches_central_differences() {
        let (q, y) = random_data(30, 7);
        let data = QueryData::new(&q).unwrap();
        let out = Outputs::new(&y, q.len()).unwrap();
        let scaled: Vec<f64> = out.centred.iter().map(|v| v / out.scale).collect();
        let mut obj = NegLogMarginal {
            flat: &data.flat,
            dim: 2,
            y: &scaled,
        };
        let points = [
            [0.0, 0.0, -0.5, -2.0],
            [0.3, -1.0, 0.2, -1.0],
            [-0.4, 0.5, -1.5, -3.0],
        ];
        for theta in points {
            let (_, st) = obj.value(&theta).unwrap();
            let mut g = [0.0; 4];
            obj.gradient(&theta, &st, &mut g);
            for j in 0..4 {
                let h = 1e-5;
                let mut tp = theta;
                let mut tm = theta;
                tp[j] += h;
                tm[j] -= h;
                let fd = (obj.value(&tp).unwrap().0 - obj.value(&tm).unwrap().0) / (2.0 * h);
                let rel = (g[j] - fd).abs() / fd.abs().max(1.0);
                assert!(
                    rel < 1e-5,
                    "theta {theta:?} component {j}: analytic {} vs fd {fd}",
                    g[j]
                );
            }
        }
    }

    #[test]
    fn interpolates_noise_free_data_with_small_variance_at_training_points() {
        let q = grid(6, 6);
        let y: Vec<f64> = q.iter().map(|p| smooth(p)).collect();
        let gp = Gp::fit(&q, &y, &GpFitOptions::default()).unwrap();
        let mut max_train_var = 0.0_f64;
        for (p, yk) in q.iter().zip(&y) {
            let m = gp.predict_mean(p).unwrap();
            assert!((m - yk).abs() < 1e-4, "at {p:?}: {m} vs {yk}");
            let pr = gp.predict(p).unwrap();
            assert!((pr.mean - m).abs() < 1e-9);
            max_train_var = max_train_var.max(pr.variance);
        }
        let between = gp.predict(&[0.1, 0.1]).unwrap().variance;
        let far = gp.predict(&[100.0, -100.0]).unwrap().variance;
        assert!(
            max_train_var * 100.0 < between,
            "train {max_train_var} between {between}"
        );
        assert!(between * 100.0 < far, "between {between} far {far}");
        let sf2 = (2.0 * gp.hyper().log_signal_sd).exp();
        assert!((far - sf2).abs() <= 1e-6 * sf2, "far {far} sf2 {sf2}");
    }

    #[test]
    fn predicts_held_out_points_of_a_smooth_function() {
        let q = grid(8, 8);
        let y: Vec<f64> = q.iter().map(|p| smooth(p)).collect();
        let gp = Gp::fit(&q, &y, &GpFitOptions::default()).unwrap();
        let range = y.iter().fold(f64::NEG_INFINITY, |a, v| a.max(*v))
            - y.iter().fold(f64::INFINITY, |a, v| a.min(*v));
        for p in [[0.37, 0.52], [0.61, 0.23], [0.2, 0.9]] {
            let m = gp.predict_mean(&p).unwrap();
            let truth = smooth(&p);
            assert!((m - truth).abs() < 1e-3 * range, "at {p:?}: {m} vs {truth}");
        }
    }

    #[test]
    fn with_hyper_matches_dense_computation() {
        let (q, y) = random_data(15, 3);
        let hyper = GpHyper {
            log_signal_sd: 0.4,
            log_length_scales: vec![-0.3, -0.8],
            log_noise_sd: -2.5,
        };
        let gp = Gp::with_hyper(&q, &y, hyper.clone()).unwrap();
        assert_eq!(gp.jitter(), 0.0);
        let n = q.len();
        let mean_y = y.iter().sum::<f64>() / n as f64;
        let sn2 = (2.0 * hyper.log_noise_sd).exp();
        let k = Mat::from_fn(n, n, |i, j| {
            hyper.kernel(&q[i], &q[j]) + if i == j { sn2 } else { 0.0 }
        });
        let lu = k.partial_piv_lu();
        let kinv = lu.inverse();
        let yc = Mat::from_fn(n, 1, |i, _| y[i] - mean_y);
        let z = &kinv * &yc;
        for (a, b) in gp.weights().iter().zip(z.col_as_slice(0)) {
            assert!((a - b).abs() <= 1e-8 * b.abs().max(1.0));
        }
        // Log marginal likelihood with log-determinant from the LU factors.
        let fit = (yc.transpose() * &z)[(0, 0)];
        let u = lu.U();
        let log_det: f64 = (0..n).map(|i| u[(i, i)].abs().ln()).sum();
        let lml = -0.5 * fit - 0.5 * log_det - 0.5 * n as f64 * LN_2PI;
        assert!((gp.log_marginal_likelihood() - lml).abs() < 1e-8 * lml.abs());
        for p in [[0.5, 0.5], [1.7, 0.1], [q[3][0], q[3][1]], [3.0, 3.0]] {
            let ks = Mat::from_fn(n, 1, |i, _| hyper.kernel(&p, &q[i]));
            let mean = (ks.transpose() * &z)[(0, 0)] + mean_y;
            let var = hyper.kernel(&p, &p) - (ks.transpose() * &kinv * &ks)[(0, 0)];
            let pr = gp.predict(&p).unwrap();
            assert!((pr.mean - mean).abs() < 1e-9, "{} vs {mean}", pr.mean);
            assert!(
                (pr.variance - var.max(0.0)).abs() < 1e-9,
                "{} vs {var}",
                pr.variance
            );
            assert!((gp.predict_mean(&p).unwrap() - mean).abs() < 1e-9);
        }
    }

    /// The packed forward substitution of the variance (one GP, and several in lockstep)
    /// against faer's triangular solve with the same factor.
    #[test]
    fn variance_equals_a_triangular_solve_with_the_factor() {
        let (q, y0) = random_data(25, 5);
        let y1: Vec<f64> = q.iter().map(|p| p[0] - 2.0 * p[1]).collect();
        let m = MultiGp::fit(&q, &[&y0[..], &y1[..]], &GpFitOptions::default()).unwrap();
        let data = QueryData::new(&q).unwrap();
        for p in [[0.3, 0.4], [1.9, 0.9], [q[7][0], q[7][1]], [5.0, 5.0]] {
            let all = m.predict(&p).unwrap();
            for (gp, pr) in m.outputs().iter().zip(&all) {
                let params = gp.hyper().params(2).unwrap();
                let k = covariance(&data.flat, 2, &params);
                let (llt, jitter) = factor_with_jitter(k, params.signal_var).unwrap();
                assert_eq!(jitter, gp.jitter());
                let mut v = Mat::from_fn(q.len(), 1, |i, _| {
                    params.signal_var * (-0.5 * scaled_sq_dist(&p, &q[i], &params.inv_l2)).exp()
                });
                llt.L().solve_lower_triangular_in_place(v.as_mut());
                let vtv: f64 = v.col_as_slice(0).iter().map(|x| x * x).sum();
                let reference = (params.signal_var - vtv).max(0.0);
                assert!(
                    (pr.variance - reference).abs() <= 1e-12 * params.signal_var,
                    "{} vs {reference}",
                    pr.variance
                );
                assert_eq!(pr, &gp.predict(&p).unwrap());
            }
        }
    }

    #[test]
    fn bad_inputs_return_typed_errors() {
        let opts = GpFitOptions::default();
        let q = vec![vec![0.0, 0.0], vec![1.0, 0.0], vec![0.0, 1.0]];
        let y = vec![1.0, 2.0, 3.0];
        let empty: Vec<Vec<f64>> = Vec::new();
        assert!(matches!(Gp::fit(&empty, &[], &opts), Err(Error::Empty(_))));
        assert!(matches!(
            Gp::fit(&[Vec::<f64>::new()], &[1.0], &opts),
            Err(Error::Empty(_))
        ));
        let ragged = vec![vec![0.0, 0.0], vec![1.0]];
        assert_eq!(
            Gp::fit(&ragged, &[1.0, 2.0], &opts).unwrap_err(),
            Error::LengthMismatch {
                field: "queries",
                expected: 2,
                got: 1
            }
        );
        assert!(matches!(
            Gp::fit(&q, &[1.0, 2.0], &opts),
            Err(Error::LengthMismatch { field: "y", .. })
        ));
        let nan_q = vec![vec![0.0, 0.0], vec![1.0, f64::NAN]];
        assert!(matches!(
            Gp::fit(&nan_q, &[1.0, 2.0], &opts),
            Err(Error::NonFinite {
                field: "queries",
                index: 3,
                ..
            })
        ));
        assert!(matches!(
            Gp::fit(&q, &[1.0, f64::INFINITY, 0.0], &opts),
            Err(Error::NonFinite {
                field: "y",
                index: 1,
                ..
            })
        ));
        let dup = vec![vec![0.0, 1.0], vec![1.0, 0.0], vec![-0.0, 1.0]];
        assert_eq!(
            Gp::fit(&dup, &y, &opts).unwrap_err(),
            Error::DuplicateQuery {
                first: 0,
                second: 2
            }
        );
        for bad in [
            GpFitOptions {
                restarts: 0,
                ..opts.clone()
            },
            GpFitOptions {
                max_fit_points: 0,
                ..opts.clone()
            },
            GpFitOptions {
                min_noise_sd_rel: 0.0,
                ..opts.clone()
            },
            GpFitOptions {
                min_noise_sd_rel: f64::NAN,
                ..opts.clone()
            },
        ] {
            assert!(matches!(
                Gp::fit(&q, &y, &bad),
                Err(Error::InvalidParameter { .. })
            ));
        }
        let gp = Gp::fit(&q, &y, &opts).unwrap();
        assert!(matches!(
            gp.predict(&[0.0]),
            Err(Error::LengthMismatch { field: "query", .. })
        ));
        assert!(matches!(
            gp.predict_mean(&[0.0, 0.0, 0.0]),
            Err(Error::LengthMismatch { field: "query", .. })
        ));
        assert!(matches!(
            gp.predict(&[f64::NAN, 0.0]),
            Err(Error::NonFinite { field: "query", .. })
        ));
        assert!(matches!(
            gp.predict_mean(&[0.0, f64::NEG_INFINITY]),
            Err(Error::NonFinite { field: "query", .. })
        ));
        // Hyperparameters: wrong length, non-finite, out of range.
        let h = gp.hyper().clone();
        let short = GpHyper {
            log_length_scales: vec![0.0],
            ..h.clone()
        };
        assert!(matches!(
            Gp::with_hyper(&q, &y, short),
            Err(Error::LengthMismatch { .. })
        ));
        let nan = GpHyper {
            log_noise_sd: f64::NAN,
            ..h.clone()
        };
        assert!(matches!(
            Gp::with_hyper(&q, &y, nan),
            Err(Error::NonFinite { .. })
        ));
        let huge = GpHyper {
            log_signal_sd: 1e3,
            ..h.clone()
        };
        assert!(matches!(
            Gp::with_hyper(&q, &y, huge),
            Err(Error::InvalidParameter { .. })
        ));
        let tiny_l = GpHyper {
            log_length_scales: vec![-1e3, 0.0],
            ..h
        };
        assert!(matches!(
            Gp::with_hyper(&q, &y, tiny_l),
            Err(Error::InvalidParameter { .. })
        ));
        // Multi-output specifics.
        let no_outputs: Vec<Vec<f64>> = Vec::new();
        assert!(matches!(
            MultiGp::fit(&q, &no_outputs, &opts),
            Err(Error::Empty(_))
        ));
        let m = MultiGp::fit(&q, &[y.clone(), y.clone()], &opts).unwrap();
        let mut out = [0.0; 3];
        assert!(matches!(
            m.predict_mean_into(&[0.0, 0.0], &mut out),
            Err(Error::LengthMismatch { field: "out", .. })
        ));
        let mut out = [0.0; 2];
        assert!(matches!(
            m.predict_mean_into(&[0.0], &mut out),
            Err(Error::LengthMismatch { field: "query", .. })
        ));
        assert!(matches!(
            MultiGp::with_hyper(&q, std::slice::from_ref(&y), vec![]),
            Err(Error::LengthMismatch {
                field: "hypers",
                ..
            })
        ));
    }

    #[test]
    fn single_point_and_constant_outputs_work() {
        let opts = GpFitOptions::default();
        let gp = Gp::fit(&[[0.5, 2.0]], &[3.0], &opts).unwrap();
        assert_eq!(gp.hyper().log_length_scales, vec![0.0, 0.0]);
        assert!((gp.predict_mean(&[0.5, 2.0]).unwrap() - 3.0).abs() < 1e-12);
        assert!((gp.predict_mean(&[7.0, -1.0]).unwrap() - 3.0).abs() < 1e-12);
        let q = grid(3, 3);
        let gp = Gp::fit(&q, &[2.5; 9], &opts).unwrap();
        let p = gp.predict(&[0.3, 0.7]).unwrap();
        assert!((p.mean - 2.5).abs() < 1e-12);
        assert!(p.variance.is_finite());
    }

    #[test]
    fn subset_ml2_still_uses_every_point() {
        let q = grid(9, 9);
        let y: Vec<f64> = q.iter().map(|p| smooth(p)).collect();
        let opts = GpFitOptions {
            max_fit_points: 20,
            ..GpFitOptions::default()
        };
        let gp = Gp::fit(&q, &y, &opts).unwrap();
        assert_eq!(gp.len(), 81);
        for (p, yk) in q.iter().zip(&y) {
            assert!((gp.predict_mean(p).unwrap() - yk).abs() < 1e-3);
        }
    }

    #[test]
    fn ill_conditioned_covariance_gets_jitter() {
        let q: Vec<[f64; 1]> = (0..40).map(|i| [i as f64 * 1e-3]).collect();
        let y: Vec<f64> = q.iter().map(|p| p[0]).collect();
        let hyper = GpHyper {
            log_signal_sd: 0.0,
            log_length_scales: vec![2.0],
            log_noise_sd: -30.0,
        };
        let gp = Gp::with_hyper(&q, &y, hyper).unwrap();
        assert!(gp.jitter() > 0.0);
        assert!((gp.predict_mean(&[0.0205]).unwrap() - 0.0205).abs() < 1e-3);
    }

    #[test]
    fn multi_output_mean_into_equals_per_output_predict() {
        let (q, y0) = random_data(40, 11);
        let y1: Vec<f64> = q.iter().map(|p| 3.0 * p[0] - p[1]).collect();
        let y2: Vec<f64> = q.iter().map(|p| 1e3 * (p[0] * p[1]).cos()).collect();
        let m = MultiGp::fit(&q, &[&y0[..], &y1[..], &y2[..]], &GpFitOptions::default()).unwrap();
        assert_eq!(m.len(), 3);
        let mut out = [0.0; 3];
        for p in [[0.3, 0.4], [1.9, 0.9], [5.0, 5.0]] {
            m.predict_mean_into(&p, &mut out).unwrap();
            let full = m.predict(&p).unwrap();
            for ((o, gp), pr) in out.iter().zip(m.outputs()).zip(&full) {
                let single = gp.predict(&p).unwrap();
                assert_eq!(*o, gp.predict_mean(&p).unwrap());
                assert!((o - single.mean).abs() <= 1e-9 * single.mean.abs().max(1.0));
                assert_eq!(pr, &single);
            }
        }
    }

    #[test]
    fn box_lbfgs_minimizes_rosenbrock_with_an_active_bound() {
        struct Rosen;
        impl Objective for Rosen {
            type State = ();
            fn value(&mut self, x: &[f64]) -> Option<(f64, ())> {
                Some((
                    (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2),
                    (),
                ))
            }
            fn gradient(&mut self, x: &[f64], _: &(), g: &mut [f64]) {
                g[0] = -2.0 * (1.0 - x[0]) - 400.0 * x[0] * (x[1] - x[0] * x[0]);
                g[1] = 200.0 * (x[1] - x[0] * x[0]);
            }
        }
        let (x, f) =
            minimize_in_box(&mut Rosen, &[-1.2, 1.0], &[-5.0, -5.0], &[5.0, 5.0], 200).unwrap();
        assert!(
            (x[0] - 1.0).abs() < 1e-4 && (x[1] - 1.0).abs() < 1e-4,
            "{x:?} {f}"
        );
        // With x0 <= 0.5 the constrained minimum is at x0 = 0.5, x1 = 0.25.
        let (x, _) =
            minimize_in_box(&mut Rosen, &[-1.2, 1.0], &[-5.0, -5.0], &[0.5, 5.0], 200).unwrap();
        assert!(
            (x[0] - 0.5).abs() < 1e-9 && (x[1] - 0.25).abs() < 1e-4,
            "{x:?}"
        );
    }
}
