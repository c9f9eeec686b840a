//! The covariance function of eq (37) and the matrix of eq (35): hyperparameters, their
//! validation, the kernel sum of the mean (eq 17) and the jittered Cholesky factorization.

use faer::{Mat, Side};

use crate::error::{Error, Result, check_finite, check_len};

/// Relative jitter schedule for a covariance matrix that is numerically not positive definite:
/// `sigma_f^2 * 1e-10, 1e-9, ..., 1e-5` is added to the diagonal before giving up.
const JITTER_START: f64 = 1e-10;
const JITTER_TRIES: usize = 6;

/// The covariance function's shape: how fast the correlation of two outputs falls with the
/// scaled distance `r = sqrt(sum_i (q_i - q'_i)^2 / l_i^2)` of their queries.
///
/// # Why two
/// Eq (37) is the squared exponential: infinitely differentiable sample functions. Fitted by
/// ML-II to a few noise-free values of a merely smooth function (joint goals from inverse
/// kinematics of a 5 x 5 teaching grid), it extrapolates the data's smoothness between the
/// examples and reports bands the actual error leaves at a third of the in-between queries
/// (`dmplab repro calibration`), and its covariance matrices are so ill conditioned that
/// noise-free interpolation needs jitter. The Matern 5/2 covariance (Rasmussen & Williams
/// eq 4.17) has twice-differentiable sample functions, a common prior for deterministic
/// computer outputs; its bands hold on every noise-free seeded library. It is a rule rather
/// than a per-output choice because neither the evidence nor leave-one-out picks the
/// calibrated kernel on every library. With fitted noise the two are not interchangeable: a
/// rougher kernel can explain scatter as roughness instead of noise, and on 25 noisy examples
/// ML-II then fits a noise far below the real one (docs/reproduction.md, calibration). Hence
/// [`GpFitOptions::kernel`](crate::GpFitOptions::kernel): by default Matern 5/2 for exact
/// outputs, the paper's squared exponential for fitted noise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Kernel {
    /// Eq (37): `sigma_f^2 exp(-r^2 / 2)`.
    #[default]
    SquaredExponential,
    /// `sigma_f^2 (1 + sqrt5 r + 5 r^2 / 3) exp(-sqrt5 r)` (Rasmussen & Williams eq 4.17).
    Matern52,
}

impl Kernel {
    /// `k / sigma_f^2` at the squared scaled distance `r2 = r^2`.
    #[inline]
    pub(super) fn correlation(self, r2: f64) -> f64 {
        match self {
            Kernel::SquaredExponential => (-0.5 * r2).exp(),
            Kernel::Matern52 => {
                let s = (5.0 * r2).sqrt();
                (1.0 + s + s * s / 3.0) * (-s).exp()
            }
        }
    }

    /// `(dk / d ln l_i) / (sigma_f^2 (q_i - q'_i)^2 / l_i^2)` at `r2`: the factor the gradient
    /// of the marginal likelihood needs per pair. Squared exponential: the correlation itself;
    /// Matern 5/2: `5/3 (1 + sqrt5 r) exp(-sqrt5 r)`.
    #[inline]
    pub(super) fn length_derivative(self, r2: f64) -> f64 {
        match self {
            Kernel::SquaredExponential => (-0.5 * r2).exp(),
            Kernel::Matern52 => {
                let s = (5.0 * r2).sqrt();
                5.0 / 3.0 * (1.0 + s) * (-s).exp()
            }
        }
    }

    /// `(correlation(r2), length_derivative(r2))` with one exponential.
    #[inline]
    pub(super) fn correlation_and_length_derivative(self, r2: f64) -> (f64, f64) {
        match self {
            Kernel::SquaredExponential => {
                let e = (-0.5 * r2).exp();
                (e, e)
            }
            Kernel::Matern52 => {
                let s = (5.0 * r2).sqrt();
                let e = (-s).exp();
                ((1.0 + s + s * s / 3.0) * e, 5.0 / 3.0 * (1.0 + s) * e)
            }
        }
    }

    /// `length_derivative(r2) / correlation(r2)` without an exponential: 1 for the squared
    /// exponential, `5/3 (1 + sqrt5 r) / (1 + sqrt5 r + 5 r^2 / 3)` for Matern 5/2. With a
    /// kernel vector at hand, its length derivative is this times the kernel value.
    #[inline]
    pub(super) fn length_over_correlation(self, r2: f64) -> f64 {
        match self {
            Kernel::SquaredExponential => 1.0,
            Kernel::Matern52 => {
                let s = (5.0 * r2).sqrt();
                5.0 / 3.0 * (1.0 + s) / (1.0 + s + s * s / 3.0)
            }
        }
    }

    /// The name used in reports and on the wire's documentation.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::SquaredExponential => "squared-exponential",
            Kernel::Matern52 => "matern-5/2",
        }
    }
}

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
    /// This is the function that [`Gp::predict_mean`](crate::Gp::predict_mean) evaluates (there
    /// with `sigma_f^2` factored out of the sum, so results agree up to rounding). A remote
    /// evaluator of eq (17) that must agree bit for bit uses [`GpMean`](crate::GpMean) instead.
    /// It does not validate: both points must have `log_length_scales.len()` coordinates (longer
    /// slices are compared on that prefix).
    #[must_use]
    pub fn kernel(&self, a: &[f64], b: &[f64]) -> f64 {
        self.covariance(Kernel::SquaredExponential, a, b)
    }

    /// `k(q, q')` of the covariance function `kernel` with these hyperparameters (for
    /// [`Kernel::SquaredExponential`], [`GpHyper::kernel`]). Does not validate either.
    #[must_use]
    pub fn covariance(&self, kernel: Kernel, a: &[f64], b: &[f64]) -> f64 {
        let inv_l2: Vec<f64> = self
            .log_length_scales
            .iter()
            .map(|l| (-2.0 * l).exp())
            .collect();
        (2.0 * self.log_signal_sd).exp() * kernel.correlation(scaled_sq_dist(a, b, &inv_l2))
    }

    /// Checks the hyperparameters and turns them into the quantities the kernel uses.
    pub(super) fn params(&self, dim: usize, kernel: Kernel) -> Result<KernelParams> {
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
            kernel,
            signal_var,
            inv_l2,
            noise_var,
        })
    }
}

/// The kernel in the form it is evaluated: `sigma_f^2`, `1 / l_i^2`, `sigma_n^2`.
#[derive(Debug, Clone)]
pub(super) struct KernelParams {
    pub(super) kernel: Kernel,
    pub(super) signal_var: f64,
    pub(super) inv_l2: Vec<f64>,
    pub(super) noise_var: f64,
}

/// `sum_i (a_i - b_i)^2 / l_i^2`, the exponent of eq (37) times -2.
#[inline]
pub(super) fn scaled_sq_dist(a: &[f64], b: &[f64], inv_l2: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .zip(inv_l2)
        .map(|((x, y), w)| {
            let d = x - y;
            d * d * w
        })
        .sum()
}

/// The mean of eq (17) at `q`, unchecked: `sigma_f^2 sum_k rho(q, q_k) z_k + m(q)` with the
/// kernel's correlation `rho` (eq 37: `exp(-1/2 sum_i (q_i - q_k,i)^2 / l_i^2)`), `sigma_f^2`
/// factored out of the sum, and the mean function `m(q) = mean + sum_i slopes_i q_i` (summed
/// in coordinate order after `mean`; no slopes: the constant `mean`).
///
/// The one implementation of eq (17): [`Gp::predict_mean`](crate::Gp::predict_mean) and the
/// remote evaluator [`GpMean`](crate::GpMean) both call it, so they agree bit for bit. `q` has
/// `dim` coordinates, `queries` holds `z.len()` rows of `dim`, `slopes` is empty or has `dim`
/// entries.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(super) fn posterior_mean(
    q: &[f64],
    queries: &[f64],
    dim: usize,
    z: &[f64],
    kernel: Kernel,
    signal_var: f64,
    inv_l2: &[f64],
    mean: f64,
    slopes: &[f64],
) -> f64 {
    let s: f64 = queries
        .chunks_exact(dim)
        .zip(z)
        .map(|(qk, zk)| kernel.correlation(scaled_sq_dist(q, qk, inv_l2)) * zk)
        .sum();
    let trend = slopes.iter().zip(q).fold(mean, |acc, (b, x)| acc + b * x);
    signal_var * s + trend
}

/// `K(Q, Q) + sigma_n^2 I` (eq 35), lower triangle only (all that Cholesky reads).
pub(super) fn covariance(flat: &[f64], dim: usize, p: &KernelParams) -> Mat<f64> {
    let n = flat.len() / dim;
    let mut k = Mat::<f64>::zeros(n, n);
    for c in 0..n {
        let qc = &flat[c * dim..(c + 1) * dim];
        let col = k.col_as_slice_mut(c);
        col[c] = p.signal_var + p.noise_var;
        for (r, slot) in col.iter_mut().enumerate().skip(c + 1) {
            let qr = &flat[r * dim..(r + 1) * dim];
            *slot = p.signal_var * p.kernel.correlation(scaled_sq_dist(qr, qc, &p.inv_l2));
        }
    }
    k
}

/// Cholesky of the covariance; on failure retries with growing diagonal jitter
/// (`sigma_f^2 * 1e-10 ... 1e-5`) before reporting [`Error::Singular`].
pub(super) fn factor_with_jitter(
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
