//! The fitted GP and its predictions: the weights of eq (16), the mean of eq (17), the
//! predictive variance under eq (36), one output at a time ([`Gp`]) or several on the same
//! queries ([`MultiGp`]).

use faer::Mat;
use faer::linalg::solvers::Solve;

use super::data::{Outputs, QueryData};
use super::hyper::{Fitted, HyperSpread};
use super::kernel::{
    GpHyper, Kernel, KernelParams, covariance, factor_with_jitter, posterior_mean, scaled_sq_dist,
};
use super::likelihood::{GpFitOptions, LN_2PI, VarianceCalibration, optimize_hyper};
use super::trend::{Basis, Gls, MeanFunction};
use crate::error::{Error, Result, check_finite, check_len};

/// Predictive distribution of one output at one query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// Predictive mean, eq (36), in output units.
    pub mean: f64,
    /// Predictive variance of the latent function (the formula under eq (36)), in squared output
    /// units. It does **not** include the observation noise; add [`Gp::noise_variance`] for the
    /// variance of a new noisy observation. Rounding can make the formula slightly negative at
    /// training points; such values are clamped to 0. With
    /// [`HyperUncertainty::Laplace`](crate::HyperUncertainty) (the default) it includes the
    /// variance of the mean over the hyperparameters' posterior ([`Gp::hyper_directions`]).
    /// Multiplied by [`Gp::variance_scale`].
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
    /// Mean of the training outputs, subtracted before regression (Appendix C); with a linear
    /// trend, the trend's intercept in original coordinates.
    mean: f64,
    /// The linear trend's slope per query coordinate (original units); empty for the constant
    /// mean.
    slopes: Vec<f64>,
    /// The linear trend's basis and least-squares pieces, for the variance (None: constant).
    trend: Option<Trend>,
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
    /// Factor on every predictive variance ([`VarianceCalibration`]; 1 when off).
    variance_scale: f64,
    /// The hyperparameters' posterior spread of the mean (module `hyper`; empty: the point
    /// estimate's variance).
    spread: HyperSpread,
}

impl std::fmt::Debug for Gp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // The Cholesky factor has M^2 entries: summarize instead of printing it.
        f.debug_struct("Gp")
            .field("points", &self.len())
            .field("dim", &self.dim)
            .field("mean", &self.mean)
            .field("slopes", &self.slopes)
            .field("hyper", &self.hyper)
            .field("jitter", &self.jitter)
            .field("log_marginal_likelihood", &self.lml)
            .field("variance_scale", &self.variance_scale)
            .field("hyper_directions", &self.spread.len())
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
    /// [`Error::DuplicateQuery`] for two identical queries (unless
    /// [`GpFitOptions::allow_repeated_queries`]), [`Error::InvalidParameter`] for bad
    /// options, [`Error::Singular`] if the covariance cannot be factored even with jitter.
    pub fn fit<Q: AsRef<[f64]>>(queries: &[Q], y: &[f64], opts: &GpFitOptions) -> Result<Gp> {
        opts.validate()?;
        let data = QueryData::new(queries, opts.allow_repeated_queries)?;
        Self::fit_validated(&data, y, opts)
    }

    /// Builds the GP with fixed hyperparameters (original units): one Cholesky factorization.
    ///
    /// # Errors
    /// As [`Gp::fit`]; in addition [`Error::LengthMismatch`] if the hyperparameters have the wrong
    /// number of length scales and [`Error::NonFinite`] / [`Error::InvalidParameter`] for
    /// unusable hyperparameters.
    pub fn with_hyper<Q: AsRef<[f64]>>(queries: &[Q], y: &[f64], hyper: GpHyper) -> Result<Gp> {
        let data = QueryData::new(queries, false)?;
        let out = Outputs::new(y, data.len())?;
        Self::build(
            &data,
            &out,
            hyper,
            Kernel::SquaredExponential,
            MeanFunction::Constant,
            &[],
        )
    }

    /// As [`Gp::with_hyper`] with the covariance function `kernel`.
    ///
    /// # Errors
    /// As [`Gp::with_hyper`].
    pub fn with_hyper_and_kernel<Q: AsRef<[f64]>>(
        queries: &[Q],
        y: &[f64],
        hyper: GpHyper,
        kernel: Kernel,
    ) -> Result<Gp> {
        Self::with_hyper_kernel_and_mean(queries, y, hyper, kernel, MeanFunction::Constant)
    }

    /// As [`Gp::with_hyper_and_kernel`] with the mean function `mean` (a linear trend's
    /// coefficients by generalized least squares; the constant mean where the trend cannot be
    /// estimated, [`MeanFunction`]).
    ///
    /// # Errors
    /// As [`Gp::with_hyper`].
    pub fn with_hyper_kernel_and_mean<Q: AsRef<[f64]>>(
        queries: &[Q],
        y: &[f64],
        hyper: GpHyper,
        kernel: Kernel,
        mean: MeanFunction,
    ) -> Result<Gp> {
        let data = QueryData::new(queries, false)?;
        let out = Outputs::new(y, data.len())?;
        Self::build(&data, &out, hyper, kernel, mean, &[])
    }

    fn fit_validated(data: &QueryData, y: &[f64], opts: &GpFitOptions) -> Result<Gp> {
        let out = Outputs::new(y, data.len())?;
        let kernel = opts.kernel_in_force();
        let fitted = optimize_hyper(data, &out, opts, kernel)
            .and_then(|fit| Self::build(data, &out, fit.hyper, kernel, opts.mean, &fit.steps));
        let mut gp = match fitted {
            // A trend the data cannot support (every start infeasible) falls back to the
            // constant mean rather than failing the library.
            Err(_) if opts.mean == MeanFunction::Linear => {
                let constant = GpFitOptions {
                    mean: MeanFunction::Constant,
                    ..opts.clone()
                };
                let fit = optimize_hyper(data, &out, &constant, kernel)?;
                Self::build(
                    data,
                    &out,
                    fit.hyper,
                    kernel,
                    MeanFunction::Constant,
                    &fit.steps,
                )?
            }
            other => other?,
        };
        if opts.variance_calibration == VarianceCalibration::LeaveOneOut {
            gp.variance_scale = gp.leave_one_out_mean_square_z();
        }
        Ok(gp)
    }

    /// `mean_i r_i^2 / s_i^2` over the training outputs, with the leave-one-out residual
    /// `r_i = z_i / [K_y^{-1}]_ii` and variance `s_i^2 = 1 / [K_y^{-1}]_ii` (Rasmussen &
    /// Williams eqs 5.10-5.12), i.e. `mean_i z_i^2 / [K_y^{-1}]_ii`. 1 for a single point (no
    /// residual to learn from) or when the result is not a positive finite number.
    fn leave_one_out_mean_square_z(&self) -> f64 {
        let m = self.len();
        if m < 2 {
            return 1.0;
        }
        let mut unit = vec![0.0; m];
        let mut sum = 0.0;
        for (i, zi) in self.z.iter().enumerate() {
            unit.iter_mut().for_each(|u| *u = 0.0);
            unit[i] = 1.0;
            let p_ii = latent_vtv(&[self], &mut unit)[0] - self.trend_diag(i);
            sum += zi * zi / p_ii;
        }
        let scale = sum / m as f64;
        if scale.is_finite() && scale > 0.0 {
            scale
        } else {
            1.0
        }
    }

    /// `[C]_ii` of the linear trend (module `trend`; 0 for the constant mean): subtracted from
    /// `[K_y^{-1}]_ii` it gives the projected `P_ii`.
    fn trend_diag(&self, i: usize) -> f64 {
        self.trend
            .as_ref()
            .map_or(0.0, |t| t.gls.correction_diag(i))
    }

    /// The variance the trend's coefficients add at `q` (`R^T A^{-1} R`, 0 for the constant
    /// mean), from the kernel vector `kstar` (before the substitution overwrites it).
    fn trend_variance(&self, q: &[f64], kstar: &[f64]) -> f64 {
        self.trend.as_ref().map_or(0.0, |t| {
            let mut h = vec![0.0; t.basis.len()];
            t.basis.eval(q, &mut h);
            t.gls.added_variance(&h, kstar).max(0.0)
        })
    }

    /// The variance of the mean over the hyperparameters' posterior at `q` (module `hyper`; 0
    /// without it), unscaled, from the kernel vector `kstar` (before the substitution
    /// overwrites it).
    fn hyper_variance(&self, q: &[f64], kstar: &[f64]) -> f64 {
        self.spread
            .variance(
                q,
                &self.queries,
                &self.z,
                &self.params,
                self.trend.as_ref().map(|t| &t.basis),
                kstar,
            )
            .max(0.0)
    }

    /// Factors `K(Q, Q) + sigma_n^2 I` (with jitter if needed) and precomputes `z` of eq (16);
    /// with a linear trend also its coefficients (module `trend`); with posterior `steps` of
    /// the hyperparameters (module `hyper`, empty: none) what their spread of the mean needs.
    fn build(
        data: &QueryData,
        out: &Outputs,
        hyper: GpHyper,
        kernel: Kernel,
        mean: MeanFunction,
        steps: &[Vec<f64>],
    ) -> Result<Gp> {
        let params = hyper.params(data.dim, kernel)?;
        let n = data.len();
        let k = covariance(&data.flat, data.dim, &params);
        let (llt, jitter) = factor_with_jitter(k, params.signal_var)?;
        let trend = match mean {
            MeanFunction::Linear => Basis::new(&data.flat, data.dim).and_then(|basis| {
                let h = basis.matrix(&data.flat, data.dim);
                Gls::new(&llt, &h, &out.centred).map(|gls| (basis, h, gls))
            }),
            MeanFunction::Constant => None,
        };
        let residual = match &trend {
            Some((_, h, gls)) => gls.residual(h, &out.centred),
            None => out.centred.clone(),
        };
        let mut z = Mat::from_fn(n, 1, |i, _| residual[i]);
        llt.solve_in_place(z.as_mut());
        let z: Vec<f64> = z.col_as_slice(0).to_vec();
        let fit: f64 = residual.iter().zip(&z).map(|(a, b)| a * b).sum();
        let l = llt.L();
        let log_det_half: f64 = (0..n).map(|i| l[(i, i)].ln()).sum();
        // R&W eq 2.30, or eq 2.45 with a trend.
        let (trend_det, free) = trend
            .as_ref()
            .map_or((0.0, n), |(_, _, g)| (g.log_det_a_half, n - g.beta.len()));
        let lml = -0.5 * fit - log_det_half - trend_det - 0.5 * free as f64 * LN_2PI;
        let (intercept, slopes) = match &trend {
            Some((basis, _, gls)) => basis.original_units(&gls.beta, data.dim, out.mean),
            None => (out.mean, Vec::new()),
        };
        let spread = if steps.is_empty() {
            HyperSpread::default()
        } else {
            HyperSpread::new(
                &Fitted {
                    flat: &data.flat,
                    dim: data.dim,
                    params: &params,
                    llt: &llt,
                    z: &z,
                    trend: trend.as_ref().map(|(_, _, gls)| gls),
                },
                steps,
            )
        };
        let trend = trend.map(|(basis, _, gls)| Trend { basis, gls });
        let mut l_cols = Vec::with_capacity(n * (n + 1) / 2);
        for j in 0..n {
            l_cols.extend((j..n).map(|i| l[(i, j)]));
        }
        let l_inv_diag = (0..n).map(|j| 1.0 / l[(j, j)]).collect();
        Ok(Gp {
            dim: data.dim,
            queries: data.flat.clone(),
            z,
            mean: intercept,
            slopes,
            trend,
            hyper,
            params,
            jitter,
            l_cols,
            l_inv_diag,
            lml,
            variance_scale: 1.0,
            spread,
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
        posterior_mean(
            q,
            &self.queries,
            self.dim,
            &self.z,
            p.kernel,
            p.signal_var,
            &p.inv_l2,
            self.mean,
            &self.slopes,
        )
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
        let added = self.trend_variance(q, &kstar) + self.hyper_variance(q, &kstar);
        let vtv = latent_vtv(&[self], &mut kstar)[0];
        Ok(Prediction {
            mean,
            variance: self.variance_scale * ((self.params.signal_var - vtv).max(0.0) + added),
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
            let e = p.kernel.correlation(scaled_sq_dist(q, qk, &p.inv_l2));
            s += e * zk;
            *slot = p.signal_var * e;
        }
        let trend = self
            .slopes
            .iter()
            .zip(q)
            .fold(self.mean, |acc, (b, x)| acc + b * x);
        p.signal_var * s + trend
    }

    /// Leave-one-out predictive means at the training queries with the hyperparameters fixed:
    /// `mu_{-i} = y_i - z_i / [K_y^{-1}]_ii` (Rasmussen & Williams eq 5.12), where `y` are the
    /// outputs the GP was built from (with a linear trend `P_ii` in place of `[K_y^{-1}]_ii`:
    /// the trend re-estimated without example i, module `trend`). What GPR would have predicted at `q_i` without example i,
    /// exactly for the Gaussian model and in `O(M^3)` for all i together instead of M refits
    /// (the output mean stays that of all M examples, a negligible difference).
    ///
    /// `[K_y^{-1}]_ii = ||L^{-1} e_i||^2`: one forward substitution per training point.
    pub(crate) fn leave_one_out_means(&self, y: &[f64]) -> Result<Vec<f64>> {
        let m = self.len();
        check_len("y", m, y.len())?;
        let mut unit = vec![0.0; m];
        let mut means = Vec::with_capacity(m);
        for (i, (yi, zi)) in y.iter().zip(&self.z).enumerate() {
            unit.iter_mut().for_each(|u| *u = 0.0);
            unit[i] = 1.0;
            let p_ii = latent_vtv(&[self], &mut unit)[0] - self.trend_diag(i);
            means.push(yi - zi / p_ii);
        }
        Ok(means)
    }

    /// The covariance function ([`GpFitOptions::kernel`]; squared exponential for
    /// [`Gp::with_hyper`]).
    #[must_use]
    pub fn kernel(&self) -> Kernel {
        self.params.kernel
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

    /// Mean of the training outputs, added back to every prediction; with a linear trend the
    /// trend's intercept (original coordinates; [`Gp::mean_slopes`] has its slopes).
    #[must_use]
    pub fn output_mean(&self) -> f64 {
        self.mean
    }

    /// The linear trend's slope per query coordinate, in output units per query unit (the
    /// mean function is `output_mean + sum_i slope_i q_i`); empty for the constant mean.
    #[must_use]
    pub fn mean_slopes(&self) -> &[f64] {
        &self.slopes
    }

    /// The mean function in force: [`MeanFunction::Linear`] only when the fit asked for it and
    /// the trend could be estimated ([`MeanFunction`]).
    #[must_use]
    pub fn mean_function(&self) -> MeanFunction {
        if self.trend.is_some() {
            MeanFunction::Linear
        } else {
            MeanFunction::Constant
        }
    }

    /// `sigma_n^2`, the observation-noise variance (not included in [`Prediction::variance`]).
    #[must_use]
    pub fn noise_variance(&self) -> f64 {
        self.params.noise_var
    }

    /// The factor on every predictive variance: the mean squared leave-one-out z-score of the
    /// training outputs with [`VarianceCalibration::LeaveOneOut`], 1 otherwise (and for GPs
    /// built with [`Gp::with_hyper`]). Equivalent to `sigma_f^2` and `sigma_n^2` multiplied by
    /// it ([`Gp::noise_variance`] reports the unscaled `sigma_n^2`); the mean is unaffected.
    #[must_use]
    pub fn variance_scale(&self) -> f64 {
        self.variance_scale
    }

    /// The hyperparameters' posterior spread (module `hyper`).
    #[cfg(test)]
    pub(super) fn spread(&self) -> &HyperSpread {
        &self.spread
    }

    /// Number of principal directions of the hyperparameters' posterior whose spread of the
    /// mean is part of [`Prediction::variance`] (0: the ML-II point estimate's variance, with
    /// [`HyperUncertainty::PointEstimate`](crate::HyperUncertainty), fixed hyperparameters, or
    /// when the optimum leaves no component free).
    #[must_use]
    pub fn hyper_directions(&self) -> usize {
        self.spread.len()
    }

    /// Extra diagonal term that was needed to factor the covariance (0 unless the matrix was
    /// numerically not positive definite). The weights and variances include it: it acts as
    /// additional noise variance.
    #[must_use]
    pub fn jitter(&self) -> f64 {
        self.jitter
    }
}

/// A fitted linear trend: its basis and least-squares pieces (module `trend`).
#[derive(Clone)]
struct Trend {
    basis: Basis,
    gls: Gls,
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
        let data = QueryData::new(queries, opts.allow_repeated_queries)?;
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
        let data = QueryData::new(queries, false)?;
        let outputs = outputs
            .iter()
            .zip(hypers)
            .map(|(y, h)| {
                Gp::build(
                    &data,
                    &Outputs::new(y.as_ref(), data.len())?,
                    h,
                    Kernel::SquaredExponential,
                    MeanFunction::Constant,
                    &[],
                )
            })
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
        let added: Vec<f64> = self
            .outputs
            .iter()
            .zip(kstar.chunks_exact(m))
            .map(|(gp, k)| gp.trend_variance(q, k) + gp.hyper_variance(q, k))
            .collect();
        let gps: Vec<&Gp> = self.outputs.iter().collect();
        let vtv = latent_vtv(&gps, &mut kstar);
        Ok(self
            .outputs
            .iter()
            .zip(means.into_iter().zip(vtv).zip(added))
            .map(|(gp, ((mean, vtv), added))| Prediction {
                mean,
                variance: gp.variance_scale * ((gp.params.signal_var - vtv).max(0.0) + added),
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
