//! ML-II: the hyperparameters that maximize the log marginal likelihood of the training outputs
//! (Appendix C; Rasmussen & Williams Section 5.4.1), found from a few deterministic starts by
//! the box-constrained L-BFGS of [`crate::regression::optimize`].

use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{Mat, Side};

use super::data::{Outputs, QueryData};
use super::hyper::{HyperUncertainty, laplace_steps};
use super::kernel::{GpHyper, Kernel, KernelParams, covariance};
use super::trend::{Basis, Gls, MeanFunction};
use crate::error::{Error, Result};
use crate::regression::optimize::{Objective, minimize_in_box};

/// `ln(2 pi)`, for the normalising constant of the marginal likelihood.
pub(super) const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// Box of the log signal sd, in units of the output standard deviation. A prior amplitude above
/// a hundred times the observed spread only arises when ML-II trades amplitude against an
/// unidentifiably long length scale.
const SIGNAL_SD_BOUNDS: (f64, f64) = (1e-3, 1e2);
/// Box of each length scale, relative to the data range in that coordinate: far below it the GP
/// degenerates to spikes at the data; far above it the covariance matrix is numerically rank one.
const LENGTH_SCALE_BOUNDS: (f64, f64) = (1e-2, 1e2);
/// Upper end of the noise sd, relative to the output sd (all of the spread explained as noise).
const NOISE_SD_MAX: f64 = 1.0;

/// What the observation noise `sigma_n` of eq (35) models.
///
/// # Why a choice and not an estimate
/// Section II-A extracts the goals and durations from the demonstrations themselves
/// (`g = y_d(t_T)`, `tau = t_T`): they are exact, and a library asked at a training query
/// should return that example's goal. ML-II does not: with the squared-exponential kernel and
/// a constant mean, a smooth but non-stationary output (the elbow-up inverse kinematics of the
/// reaching study bends sharply near the arm's base) is fitted best by a longer length scale
/// plus "noise" that absorbs the misfit: 2.0e-3 rad on the reaching grid's first joint, so a
/// training goal comes back 0.19 deg off. That is the true ML-II optimum, not a search failure
/// (SciPy's L-BFGS-B from 75 starts finds the same, `crates/dmp/tests/gpr_ml2_reference.py`),
/// and it beats the interpolating fit by 12 nats. Lowering the noise bound changes nothing
/// (the optimum is interior), and no prior on the noise's size can tell misfit from real noise:
/// the same grid with 1e-3 rad of real noise added gets a fitted 1.7e-3 rad. Without repeated
/// demonstrations at one query the two are not identifiable from the data; the library's
/// author knows which it is. Hence [`NoiseModel::Exact`] for outputs measured exactly, and
/// [`NoiseModel::Fitted`] (the default, as before) for measured, noisy ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum NoiseModel {
    /// ML-II fits `sigma_n` inside `[min_noise_sd_rel, 1]` output sds with the other
    /// hyperparameters.
    #[default]
    Fitted,
    /// The outputs are exact: `sigma_n` is pinned at the floor `min_noise_sd_rel` output sds
    /// (only there to keep `K + sigma_n^2 I` well conditioned) and ML-II fits the signal sd
    /// and length scales. The GP then interpolates: a training query gets its own output back
    /// to about `min_noise_sd_rel` output sds.
    Exact,
}

/// How the predictive variances are scaled after the fit.
///
/// # Why
/// ML-II picks the hyperparameters that make the training outputs likely, not the ones whose
/// variances match the errors at new queries. On smooth noise-free outputs from a handful of
/// examples (the robots' 5 x 5 teaching grids) it picks long length scales and reports bands
/// that the actual error leaves at a third of the queries between the examples, and the fitted
/// noise of a noisy library is not part of the latent variance at all. The leave-one-out
/// residuals measure what the variance should be, from the examples alone: with
/// `r_i = y_i - mu_{-i}` and `s_i^2` the leave-one-out predictive variance of output i
/// (Rasmussen & Williams eqs 5.10-5.12, closed form), a calibrated model has
/// `mean(r_i^2 / s_i^2) = 1`. Scaling `sigma_f^2` and `sigma_n^2` together by that mean leaves
/// the posterior mean unchanged and multiplies every predictive variance by it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum VarianceCalibration {
    /// The variances of the ML-II hyperparameters as they are.
    #[default]
    Off,
    /// Every predictive variance multiplied by the mean squared leave-one-out z-score of the
    /// training outputs ([`Gp::variance_scale`](crate::Gp::variance_scale)).
    LeaveOneOut,
}

/// Options of the ML-II hyperparameter search ([`Gp::fit`](crate::Gp::fit)).
#[derive(Debug, Clone, PartialEq)]
pub struct GpFitOptions {
    /// Number of deterministic starting points of the optimizer (at least 1). Start `r` uses
    /// length scales `c_r * range_i` with `c = 1, 1/2, 2, 1/4, 4, ...` and a noise sd of
    /// `10^-(1 + r mod 3)` output sds (clamped to the noise box); the best optimum wins.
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
    /// Fitted or exact outputs ([`NoiseModel`]).
    pub noise: NoiseModel,
    /// Accept identical training queries as repeated observations of the same function value
    /// (repeated demonstrations); `false` (the default) rejects them with
    /// [`Error::DuplicateQuery`](crate::Error::DuplicateQuery). The GP is the exact one for
    /// repeated noisy observations: nothing is merged, the noise term keeps `K + sigma_n^2 I`
    /// positive definite, and the repeats' scatter is evidence ML-II fits the noise to. With
    /// [`NoiseModel::Exact`] the noise stays at the floor and the mean at a repeated query is
    /// the repeats' average (the small-noise limit).
    pub allow_repeated_queries: bool,
    /// Scaling of the predictive variances after the fit ([`VarianceCalibration`]).
    pub variance_calibration: VarianceCalibration,
    /// The covariance function; `None` (the default) follows the noise model: Matern 5/2 for
    /// [`NoiseModel::Exact`], the squared exponential of eq (37) for [`NoiseModel::Fitted`]
    /// ([`Kernel`] says why).
    pub kernel: Option<Kernel>,
    /// The mean function ([`MeanFunction`]; constant by default, as Appendix C).
    pub mean: MeanFunction,
    /// Whether the predictive variance accounts for the hyperparameters' uncertainty
    /// ([`HyperUncertainty`]; by default it does, by a Laplace approximation of their
    /// posterior).
    pub hyper_uncertainty: HyperUncertainty,
}

impl Default for GpFitOptions {
    fn default() -> Self {
        Self {
            restarts: 3,
            max_iterations: 60,
            max_fit_points: 400,
            min_noise_sd_rel: 1e-6,
            noise: NoiseModel::Fitted,
            allow_repeated_queries: false,
            variance_calibration: VarianceCalibration::Off,
            kernel: None,
            mean: MeanFunction::Constant,
            hyper_uncertainty: HyperUncertainty::Laplace,
        }
    }
}

impl GpFitOptions {
    /// The covariance function a fit with these options uses ([`GpFitOptions::kernel`]).
    #[must_use]
    pub fn kernel_in_force(&self) -> Kernel {
        self.kernel.unwrap_or(match self.noise {
            NoiseModel::Exact => Kernel::Matern52,
            NoiseModel::Fitted => Kernel::SquaredExponential,
        })
    }

    pub(super) fn validate(&self) -> Result<()> {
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

/// Negative log marginal likelihood of centred outputs scaled to unit sd, as a function of
/// `theta = [ln sigma_f, ln l_1, ..., ln l_n, ln sigma_n]` (Rasmussen & Williams eq 2.30):
///
/// `-ln p(y | Q, theta) = 1/2 y^T K_y^{-1} y + 1/2 ln |K_y| + M/2 ln 2 pi`, `K_y = K + sigma_n^2 I`.
///
/// With a linear trend (`basis`, the `M x p` matrix `H`) the restricted likelihood of R&W
/// eq 2.45 instead: `1/2 r^T K_y^{-1} r + 1/2 ln |K_y| + 1/2 ln |A| + (M - p)/2 ln 2 pi`
/// (module `trend`).
pub(super) struct NegLogMarginal<'a> {
    pub(super) flat: &'a [f64],
    pub(super) dim: usize,
    pub(super) y: &'a [f64],
    pub(super) kernel: Kernel,
    pub(super) basis: Option<Mat<f64>>,
}

/// What the value computation leaves for the gradient: the factor, `alpha = K_y^{-1} y` and
/// `K_y` itself (whose off-diagonal entries are the noise-free kernel values).
pub(super) struct NlmlState {
    llt: faer::linalg::solvers::Llt<f64>,
    alpha: Vec<f64>,
    k: Mat<f64>,
    params: KernelParams,
    /// Linear trend: `C = K_y^{-1} H A^{-1} H^T K_y^{-1}` (the gradient uses `K_y^{-1} - C`).
    correction: Option<Mat<f64>>,
}

impl NegLogMarginal<'_> {
    fn params(&self, theta: &[f64]) -> KernelParams {
        KernelParams {
            kernel: self.kernel,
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
        // The trend's coefficients for this kernel, and the residual it leaves.
        let (r, gls) = match &self.basis {
            Some(h) => {
                let gls = Gls::new(&llt, h, self.y)?;
                (gls.residual(h, self.y), Some(gls))
            }
            None => (self.y.to_vec(), None),
        };
        let mut alpha = Mat::from_fn(n, 1, |i, _| r[i]);
        llt.solve_in_place(alpha.as_mut());
        let alpha = alpha.col_as_slice(0).to_vec();
        let fit: f64 = r.iter().zip(&alpha).map(|(a, b)| a * b).sum();
        let l = llt.L();
        let log_det_half: f64 = (0..n).map(|i| l[(i, i)].ln()).sum();
        let (trend_det, free) = gls
            .as_ref()
            .map_or((0.0, n), |g| (g.log_det_a_half, n - g.beta.len()));
        let f = 0.5 * fit + log_det_half + trend_det + 0.5 * free as f64 * LN_2PI;
        f.is_finite().then_some((
            f,
            NlmlState {
                llt,
                alpha,
                k,
                params,
                correction: gls.map(|g| g.correction()),
            },
        ))
    }

    /// `d(-ln p)/d theta_j = -1/2 tr((alpha alpha^T - K_y^{-1}) dK_y/d theta_j)`
    /// (Rasmussen & Williams eq 5.9) with, for the log-parameters,
    /// `dK_y/d ln sigma_f = 2 K_f`, `dK_y/d ln l_i = K_f .* (q_i - q'_i)^2 / l_i^2`,
    /// `dK_y/d ln sigma_n = 2 sigma_n^2 I`. The symmetric trace is summed over the lower triangle.
    /// For Matern 5/2, `dK_y/d ln l_i = sigma_f^2 5/3 (1 + sqrt5 r) exp(-sqrt5 r) (q_i - q'_i)^2 /
    /// l_i^2` ([`Kernel`]'s length derivative in place of the correlation).
    fn gradient(&mut self, _theta: &[f64], s: &NlmlState, g: &mut [f64]) {
        let n = self.y.len();
        let dim = self.dim;
        let mut kinv = s.llt.inverse();
        // Linear trend: the projected inverse P = K_y^{-1} - C in place of K_y^{-1} (R&W
        // eq 2.45 differentiated; `alpha` is already P y).
        if let Some(c) = &s.correction {
            kinv -= c;
        }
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
                let pair = 2.0 * (a[r] * a[c] - icol[r]);
                d_sf += pair * kcol[r];
                for ((d, x), y) in diffs.iter_mut().zip(qr).zip(qc) {
                    *d = (x - y) * (x - y);
                }
                let length = match s.params.kernel {
                    Kernel::SquaredExponential => kcol[r],
                    kernel => {
                        let r2: f64 = diffs.iter().zip(&s.params.inv_l2).map(|(d, w)| d * w).sum();
                        s.params.signal_var * kernel.length_derivative(r2)
                    }
                };
                for ((acc, d), w) in d_l.iter_mut().zip(&diffs).zip(&s.params.inv_l2) {
                    *acc += 0.5 * pair * length * d * w;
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

/// The outcome of ML-II: the optimum and, with [`HyperUncertainty::Laplace`], the principal
/// standard-deviation steps of the Laplace approximation of the posterior around it (log
/// units, `[ln sigma_f, ln l_1..n, ln sigma_n]`, module `hyper`).
pub(super) struct HyperFit {
    pub(super) hyper: GpHyper,
    pub(super) steps: Vec<Vec<f64>>,
}

/// ML-II: maximizes the (subset) marginal likelihood over the log-hyperparameters from a few
/// deterministic starts and returns the best, converted to original units, with the
/// posterior's steps at it when asked for ([`HyperFit`]; the Hessian is that of the subset's
/// likelihood, which overstates the posterior's width when the subset is smaller than the
/// library).
pub(super) fn optimize_hyper(
    data: &QueryData,
    out: &Outputs,
    opts: &GpFitOptions,
    kernel: Kernel,
) -> Result<HyperFit> {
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
    hi.push(match opts.noise {
        NoiseModel::Fitted => NOISE_SD_MAX.ln(),
        // A zero-width box: the optimizer keeps the component frozen at the floor.
        NoiseModel::Exact => noise_lo,
    });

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
        return Ok(HyperFit {
            hyper: to_hyper(&start(0)),
            steps: Vec::new(),
        });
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
    let basis = match opts.mean {
        MeanFunction::Linear => Basis::new(&data.flat, dim).map(|b| b.matrix(&sub_q, dim)),
        MeanFunction::Constant => None,
    };
    let mut objective = NegLogMarginal {
        flat: &sub_q,
        dim,
        y: &sub_y,
        kernel,
        basis,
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
    let steps = match opts.hyper_uncertainty {
        HyperUncertainty::Laplace => laplace_steps(&mut objective, &theta, &lo, &hi),
        HyperUncertainty::PointEstimate => Vec::new(),
    };
    Ok(HyperFit {
        hyper: to_hyper(&theta),
        steps,
    })
}
