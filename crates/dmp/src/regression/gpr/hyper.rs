//! The hyperparameters' own uncertainty in the predictive variance: a Laplace approximation of
//! their posterior around the ML-II optimum and the spread of the predictive mean over it.
//!
//! # Why
//! ML-II (Rasmussen & Williams Section 5.4.1) plugs one point estimate `theta_hat` of the
//! log-hyperparameters into eq (36) as if it were known. The full Bayesian predictive
//! integrates over their posterior (R&W Section 5.2, eq 5.8's level-2 inference):
//! `p(f* | y) = int p(f* | y, theta) p(theta | y) dtheta`, whose variance is, by the law of
//! total variance, `E[V(theta)] + Var[mu(theta)]`. Between the examples the predictive mean
//! hardly depends on the length scales (the data pin it down); beyond the border examples it
//! does, because how far a trend is continued *is* the length scale. The plug-in band misses
//! exactly that second term, which is why ML-II bands are overconfident when extrapolating
//! (`dmplab repro calibration`: 87.5-89.4 % at a quarter spacing outside on noise-free
//! libraries).
//!
//! # What is computed
//! * **Posterior (fit time).** With a flat prior on the log-hyperparameters inside the search
//!   box, `p(theta | y) ~ p(y | theta)`; the Laplace approximation (R&W Section 3.4 applies it
//!   to latent functions, MacKay 1999 and Garnett, Osborne & Hennig 2014 to hyperparameters)
//!   is `N(theta_hat, H^{-1})`, `H` the Hessian of `-ln p(y | theta)` at the optimum. `H` is
//!   the central difference of the analytic gradient (eq 5.9) over the components the
//!   optimum leaves free: a component pinned by its box (the exact noise model's floor, or a
//!   length scale at a bound) is held fixed, as the constrained optimum holds it. With
//!   `H = V diag(lambda) V^T`, the posterior's principal standard deviations are the steps
//!   `s_j = v_j / sqrt(lambda_j)` (`sum_j s_j s_j^T = H^{-1}`). A direction in which the
//!   likelihood does not curve down (`lambda_j <= 0`, no maximum there) has no Gaussian
//!   approximation and is left out, as is one whose standard deviation `1 / sqrt(lambda_j)`
//!   exceeds the search box's width along it (the data do not determine it: a query
//!   coordinate that never varies has `lambda_j = 0` up to rounding).
//! * **Added variance (query time).** `Var[mu(theta)]` by the delta method: `sum_j (d mu* /
//!   d s_j)^2`, the directional derivatives of the predictive mean (eq 17) along the steps.
//!   With `z = K_y^{-1} (y - H beta)`:
//!   `d mu* = dk*^T z - k*^T K_y^{-1} dK_y z + R*^T d beta` (`R* = h* - H^T K_y^{-1} k*`,
//!   `d beta = -A^{-1} H^T K_y^{-1} dK_y z`; both trend terms vanish for the constant mean).
//!   The vectors `gamma_j = K_y^{-1} dK_y z + K_y^{-1} H d beta_j` and `d beta_j` are computed
//!   once at fit time (`O(M^2)` each); a query then costs one more pass over the training
//!   points (`O(M (n + J))`), against the `O(M^2)` of the latent variance.
//! * **Not included.** `E[V(theta)]` is taken as `V(theta_hat)` (first order), so the band at a
//!   training query of an exact library, where the mean cannot move (`d mu* = 0`), is the
//!   plug-in band; and the noise variance added for a new observation stays `sigma_n^2` of the
//!   optimum.

use faer::linalg::solvers::{Llt, Solve};
use faer::{Mat, Side};

use super::kernel::KernelParams;
use super::trend::{Basis, Gls};
use crate::regression::optimize::Objective;

/// Whether the reported variance accounts for the hyperparameters' uncertainty (module
/// `hyper`: Laplace approximation of their posterior, R&W Section 5.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum HyperUncertainty {
    /// The ML-II point estimate's variance, as if the hyperparameters were known (eq 36).
    PointEstimate,
    /// The point estimate's variance plus the variance of the predictive mean over the Laplace
    /// approximation of the hyperparameters' posterior: the default.
    #[default]
    Laplace,
}

/// Central-difference step of the Hessian, in log-hyperparameter units (0.1 % of a
/// parameter): small against the posterior's width (tenths), large against the gradient's
/// rounding.
const HESSIAN_STEP: f64 = 1e-3;

/// Components of `theta` closer than this to a bound of the box count as pinned by it.
const AT_BOUND: f64 = 1e-6;

/// The principal standard-deviation steps `s_j` of the Laplace approximation of the
/// log-hyperparameters' posterior at the optimum `theta` of `objective` (a negative log
/// marginal likelihood), as full-length vectors (zero on pinned components). Empty when no
/// component is free or the Hessian cannot be evaluated there.
pub(super) fn laplace_steps<O: Objective>(
    objective: &mut O,
    theta: &[f64],
    lo: &[f64],
    hi: &[f64],
) -> Vec<Vec<f64>> {
    let n = theta.len();
    let free: Vec<usize> = (0..n)
        .filter(|&i| theta[i] > lo[i] + AT_BOUND && theta[i] < hi[i] - AT_BOUND)
        .collect();
    let p = free.len();
    if p == 0 {
        return Vec::new();
    }
    let mut grad_at = |x: &[f64]| -> Option<Vec<f64>> {
        let (_, state) = objective.value(x)?;
        let mut g = vec![0.0; n];
        objective.gradient(x, &state, &mut g);
        g.iter().all(|v| v.is_finite()).then_some(g)
    };
    let mut h = Mat::<f64>::zeros(p, p);
    for (a, &i) in free.iter().enumerate() {
        let mut plus = theta.to_vec();
        plus[i] += HESSIAN_STEP;
        let mut minus = theta.to_vec();
        minus[i] -= HESSIAN_STEP;
        let (Some(gp), Some(gm)) = (grad_at(&plus), grad_at(&minus)) else {
            return Vec::new();
        };
        for (b, &j) in free.iter().enumerate() {
            h[(a, b)] = (gp[j] - gm[j]) / (2.0 * HESSIAN_STEP);
        }
    }
    let sym = Mat::from_fn(p, p, |a, b| 0.5 * (h[(a, b)] + h[(b, a)]));
    let Ok(eig) = sym.self_adjoint_eigen(Side::Lower) else {
        return Vec::new();
    };
    let values = eig.S().column_vector();
    let vectors = eig.U();
    let mut steps = Vec::with_capacity(p);
    for j in 0..p {
        let lambda = values[j];
        // The box's width along v_j: a Gaussian wider than that is not an approximation of
        // the posterior (the data do not determine the direction: a query coordinate that
        // never varies, a ridge of the likelihood), and the linearization would not hold.
        let width: f64 = free
            .iter()
            .enumerate()
            .map(|(a, &i)| vectors[(a, j)].abs() * (hi[i] - lo[i]))
            .sum();
        if !(lambda.is_finite() && lambda > 0.0 && 1.0 / lambda.sqrt() <= width) {
            continue;
        }
        let mut s = vec![0.0; n];
        for (a, &i) in free.iter().enumerate() {
            s[i] = vectors[(a, j)] / lambda.sqrt();
        }
        steps.push(s);
    }
    steps
}

/// One principal direction of the hyperparameters' posterior, ready for queries.
#[derive(Debug, Clone)]
struct Direction {
    /// The step `s_j` itself (`[ln sigma_f, ln l_1..n, ln sigma_n]`).
    #[cfg(test)]
    step: Vec<f64>,
    /// Its `ln sigma_f` component.
    signal: f64,
    /// Its `ln l_i` components.
    lengths: Vec<f64>,
    /// `K_y^{-1} dK_y z + K_y^{-1} H d beta` (M entries).
    gamma: Vec<f64>,
    /// `d beta` of the linear trend (empty for the constant mean).
    d_beta: Vec<f64>,
}

/// The hyperparameters' contribution to the predictive variance (module `hyper`).
#[derive(Debug, Clone, Default)]
pub(super) struct HyperSpread {
    directions: Vec<Direction>,
}

/// What [`HyperSpread::new`] needs of the fitted GP.
pub(super) struct Fitted<'a> {
    pub(super) flat: &'a [f64],
    pub(super) dim: usize,
    pub(super) params: &'a KernelParams,
    pub(super) llt: &'a Llt<f64>,
    pub(super) z: &'a [f64],
    /// The linear trend's least-squares pieces.
    pub(super) trend: Option<&'a Gls>,
}

impl HyperSpread {
    /// Precomputes `gamma_j` and `d beta_j` for every step `s_j` of [`laplace_steps`]
    /// (`[ln sigma_f, ln l_1..n, ln sigma_n]`): `u_j = dK_y z` along `s_j` for all steps in one
    /// pass over the pairs of training points (`O(M^2 (n + J))`), then one solve per step.
    pub(super) fn new(fit: &Fitted, steps: &[Vec<f64>]) -> HyperSpread {
        let dim = fit.dim;
        let m = fit.z.len();
        let p = fit.params;
        let steps: Vec<&Vec<f64>> = steps.iter().filter(|s| s.len() == dim + 2).collect();
        let mut u = vec![vec![0.0; m]; steps.len()];
        for (uj, s) in u.iter_mut().zip(&steps) {
            let diag = 2.0 * s[0] * p.signal_var + 2.0 * s[dim + 1] * p.noise_var;
            for (ui, zi) in uj.iter_mut().zip(fit.z) {
                *ui = diag * zi;
            }
        }
        let mut d2 = vec![0.0; dim];
        for c in 0..m {
            let qc = &fit.flat[c * dim..(c + 1) * dim];
            for r in c + 1..m {
                let qr = &fit.flat[r * dim..(r + 1) * dim];
                let r2 = scaled_terms(qr, qc, &p.inv_l2, &mut d2);
                let (rho, length) = p.kernel.correlation_and_length_derivative(r2);
                for (uj, s) in u.iter_mut().zip(&steps) {
                    let along: f64 = d2.iter().zip(&s[1..=dim]).map(|(d, l)| d * l).sum();
                    let dk = p.signal_var * (2.0 * s[0] * rho + length * along);
                    uj[r] += dk * fit.z[c];
                    uj[c] += dk * fit.z[r];
                }
            }
        }
        let directions = steps
            .iter()
            .zip(u)
            .map(|(s, u)| {
                let mut solved = Mat::from_fn(m, 1, |i, _| u[i]);
                fit.llt.solve_in_place(solved.as_mut());
                let mut gamma: Vec<f64> = solved.col_as_slice(0).to_vec();
                let d_beta = match fit.trend {
                    Some(gls) => {
                        // d beta = -A^{-1} G^T u, G = K_y^{-1} H; gamma += G d beta.
                        let k = gls.beta.len();
                        let mut db = Mat::from_fn(k, 1, |j, _| {
                            -(0..m).map(|i| gls.g[(i, j)] * u[i]).sum::<f64>()
                        });
                        gls.a.solve_in_place(db.as_mut());
                        let db: Vec<f64> = db.col_as_slice(0).to_vec();
                        for (i, g) in gamma.iter_mut().enumerate() {
                            *g += (0..k).map(|j| gls.g[(i, j)] * db[j]).sum::<f64>();
                        }
                        db
                    }
                    None => Vec::new(),
                };
                Direction {
                    #[cfg(test)]
                    step: s.to_vec(),
                    signal: s[0],
                    lengths: s[1..=dim].to_vec(),
                    gamma,
                    d_beta,
                }
            })
            .filter(|d| d.gamma.iter().chain(&d.d_beta).all(|v| v.is_finite()))
            .collect();
        HyperSpread { directions }
    }

    /// Number of posterior directions accounted for (0: the point estimate's band).
    pub(super) fn len(&self) -> usize {
        self.directions.len()
    }

    /// The steps `s_j` accounted for.
    #[cfg(test)]
    pub(super) fn steps(&self) -> Vec<&[f64]> {
        self.directions.iter().map(|d| &d.step[..]).collect()
    }

    /// `sum_j (d mu* / d s_j)^2` at `q` (module `hyper`) from the kernel vector `kstar =
    /// k(q, Q)` the mean was computed with (no exponential evaluated again); 0 without
    /// directions.
    pub(super) fn variance(
        &self,
        q: &[f64],
        flat: &[f64],
        z: &[f64],
        params: &KernelParams,
        basis: Option<&Basis>,
        kstar: &[f64],
    ) -> f64 {
        if self.directions.is_empty() {
            return 0.0;
        }
        let dim = q.len();
        let mut d_mu = vec![0.0; self.directions.len()];
        let mut d2 = vec![0.0; dim];
        for (k, ((qk, zk), &kstar)) in flat.chunks_exact(dim).zip(z).zip(kstar).enumerate() {
            let r2 = scaled_terms(q, qk, &params.inv_l2, &mut d2);
            let length = kstar * params.kernel.length_over_correlation(r2);
            for (acc, dir) in d_mu.iter_mut().zip(&self.directions) {
                let along: f64 = d2.iter().zip(&dir.lengths).map(|(d, s)| d * s).sum();
                let dk = 2.0 * dir.signal * kstar + length * along;
                *acc += dk * zk - kstar * dir.gamma[k];
            }
        }
        if let Some(basis) = basis {
            let mut h = vec![0.0; basis.len()];
            basis.eval(q, &mut h);
            for (acc, dir) in d_mu.iter_mut().zip(&self.directions) {
                *acc += h.iter().zip(&dir.d_beta).map(|(a, b)| a * b).sum::<f64>();
            }
        }
        d_mu.iter().map(|d| d * d).sum()
    }
}

/// The terms `(a_i - b_i)^2 / l_i^2` into `out`, and their sum (the squared scaled distance of
/// `scaled_sq_dist`).
fn scaled_terms(a: &[f64], b: &[f64], inv_l2: &[f64], out: &mut [f64]) -> f64 {
    let mut sum = 0.0;
    for ((o, (x, y)), w) in out.iter_mut().zip(a.iter().zip(b)).zip(inv_l2) {
        *o = (x - y) * (x - y) * w;
        sum += *o;
    }
    sum
}
