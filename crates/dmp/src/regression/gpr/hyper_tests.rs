//! Tests of the hyperparameters' posterior spread in the predictive variance (module `hyper`).

use super::*;
use faer::{Mat, Side};

/// Deterministic pseudo-random numbers (64-bit LCG; Box-Muller for normals).
struct Lcg(u64);
impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// Query points, one `Vec` each.
type Points = Vec<Vec<f64>>;

/// A 5 x 5 grid on the unit square, the in-between probes (cell centres and edge midpoints)
/// and the ring a quarter spacing outside it: the calibration study's probe layout.
fn layout() -> (Points, Points, Points) {
    let h = 0.25;
    let mut train = vec![];
    for i in 0..5 {
        for j in 0..5 {
            train.push(vec![i as f64 * h, j as f64 * h]);
        }
    }
    let mut between = vec![];
    for i in 0..9 {
        for j in 0..9 {
            if i % 2 == 1 || j % 2 == 1 {
                between.push(vec![i as f64 * h / 2.0, j as f64 * h / 2.0]);
            }
        }
    }
    let mut outside = vec![];
    let d = 0.25 * h;
    for k in 0..9 {
        let t = k as f64 * h / 2.0;
        outside.extend([vec![t, -d], vec![t, 1.0 + d], vec![-d, t], vec![1.0 + d, t]]);
    }
    outside.extend([
        vec![-d, -d],
        vec![1.0 + d, 1.0 + d],
        vec![-d, 1.0 + d],
        vec![1.0 + d, -d],
    ]);
    (train, between, outside)
}

fn target(q: &[f64]) -> f64 {
    (2.5 * q[0]).sin() * (1.0 + q[1]) + 0.5 * q[1] * q[1]
}

fn fit(q: &[Vec<f64>], y: &[f64], hyper: HyperUncertainty, mean: MeanFunction) -> Gp {
    let opts = GpFitOptions {
        noise: NoiseModel::Exact,
        mean,
        hyper_uncertainty: hyper,
        ..GpFitOptions::default()
    };
    Gp::fit(q, y, &opts).unwrap()
}

/// The posterior spread changes the variance only: the means, the hyperparameters and the
/// evidence are those of the point estimate, bit for bit, for both mean functions.
#[test]
fn laplace_leaves_the_mean_and_the_fit_unchanged() {
    let (train, between, outside) = layout();
    let y: Vec<f64> = train.iter().map(|q| target(q)).collect();
    for mean in [MeanFunction::Constant, MeanFunction::Linear] {
        let point = fit(&train, &y, HyperUncertainty::PointEstimate, mean);
        let laplace = fit(&train, &y, HyperUncertainty::Laplace, mean);
        assert_eq!(point.hyper_directions(), 0);
        assert!(laplace.hyper_directions() > 0, "{mean:?}");
        assert_eq!(point.hyper(), laplace.hyper());
        assert_eq!(
            point.log_marginal_likelihood(),
            laplace.log_marginal_likelihood()
        );
        for q in train.iter().chain(&between).chain(&outside) {
            let (a, b) = (point.predict(q).unwrap(), laplace.predict(q).unwrap());
            assert_eq!(a.mean, b.mean, "{mean:?} at {q:?}");
            assert!(b.variance >= a.variance, "{mean:?} at {q:?}");
        }
    }
}

/// On exact data the band at a training query is the point estimate's (the mean cannot move
/// there whatever the hyperparameters), and the added variance grows from the examples
/// outwards: larger at the ring outside than between the examples, on average.
#[test]
fn laplace_band_equals_the_point_band_at_the_examples_and_grows_outside() {
    let (train, between, outside) = layout();
    let y: Vec<f64> = train.iter().map(|q| target(q)).collect();
    let point = fit(
        &train,
        &y,
        HyperUncertainty::PointEstimate,
        MeanFunction::Constant,
    );
    let laplace = fit(
        &train,
        &y,
        HyperUncertainty::Laplace,
        MeanFunction::Constant,
    );
    let sd = point.hyper().log_signal_sd.exp();
    for q in &train {
        let (a, b) = (point.predict(q).unwrap(), laplace.predict(q).unwrap());
        // The floor noise (1e-6 output sds) lets the mean move by that much at most.
        assert!(
            (b.variance - a.variance).abs() <= 1e-10 * sd * sd,
            "at {q:?}: {} vs {}",
            b.variance,
            a.variance
        );
    }
    let mean_ratio = |probes: &[Vec<f64>]| {
        probes
            .iter()
            .map(|q| {
                let (a, b) = (point.predict(q).unwrap(), laplace.predict(q).unwrap());
                (b.variance / a.variance).sqrt()
            })
            .sum::<f64>()
            / probes.len() as f64
    };
    let (inner, outer) = (mean_ratio(&between), mean_ratio(&outside));
    eprintln!("band widening: in-between x{inner:.3}, outside x{outer:.3}");
    assert!(outer > inner && outer > 1.0, "{inner} {outer}");
}

/// The added variance is the delta method's `sum_j (d mu / d s_j)^2`: each directional
/// derivative of the mean (module `hyper`, analytic) agrees with the central difference of
/// the means of GPs rebuilt at `theta +- eps s_j`, for both kernels, both mean functions and
/// fitted noise (so that the noise direction takes part).
#[test]
fn added_variance_matches_finite_differences_of_the_mean() {
    let (train, between, outside) = layout();
    let mut rng = Lcg(3);
    let y: Vec<f64> = train
        .iter()
        .map(|q| target(q) + 0.05 * rng.normal())
        .collect();
    for kernel in [Kernel::SquaredExponential, Kernel::Matern52] {
        for mean in [MeanFunction::Constant, MeanFunction::Linear] {
            let opts = GpFitOptions {
                kernel: Some(kernel),
                mean,
                ..GpFitOptions::default()
            };
            let gp = Gp::fit(&train, &y, &opts).unwrap();
            let plain = Gp::fit(
                &train,
                &y,
                &GpFitOptions {
                    hyper_uncertainty: HyperUncertainty::PointEstimate,
                    ..opts.clone()
                },
            )
            .unwrap();
            let steps = gp.spread().steps();
            assert!(!steps.is_empty());
            let eps = 1e-4;
            let rebuilt = |sign: f64, s: &[f64]| {
                let h = gp.hyper();
                let dim = h.log_length_scales.len();
                let hyper = GpHyper {
                    log_signal_sd: h.log_signal_sd + sign * eps * s[0],
                    log_length_scales: (0..dim)
                        .map(|i| h.log_length_scales[i] + sign * eps * s[1 + i])
                        .collect(),
                    log_noise_sd: h.log_noise_sd + sign * eps * s[dim + 1],
                };
                Gp::with_hyper_kernel_and_mean(&train, &y, hyper, kernel, mean).unwrap()
            };
            for q in between.iter().chain(&outside).step_by(5) {
                let mut fd = 0.0;
                for s in &steps {
                    let (plus, minus) = (rebuilt(1.0, s), rebuilt(-1.0, s));
                    let d = (plus.predict_mean(q).unwrap() - minus.predict_mean(q).unwrap())
                        / (2.0 * eps);
                    fd += d * d;
                }
                let analytic = gp.predict(q).unwrap().variance - plain.predict(q).unwrap().variance;
                assert!(
                    (analytic - fd).abs() <= 1e-3 * fd.max(1e-12),
                    "{kernel:?} {mean:?} at {q:?}: analytic {analytic:e}, differences {fd:e}"
                );
            }
        }
    }
}

/// Sample functions of a known GP (Matern 5/2, length scale 0.6 of the unit square, 2D),
/// observed exactly on the 5 x 5 grid and fitted by ML-II with the same covariance function:
/// at the ring a quarter spacing outside, the Laplace band holds close to the nominal 95 % of
/// the errors (within 0.90-0.99), and more of them than the point estimate's.
#[test]
fn laplace_band_is_near_nominal_on_functions_drawn_from_a_gp() {
    let (train, between, outside) = layout();
    let all: Vec<&Vec<f64>> = train.iter().chain(&between).chain(&outside).collect();
    let n = all.len();
    let truth = GpHyper {
        log_signal_sd: 0.0,
        log_length_scales: vec![0.6_f64.ln(), 0.6_f64.ln()],
        log_noise_sd: -12.0,
    };
    let k = Mat::from_fn(n, n, |r, c| {
        truth.covariance(Kernel::Matern52, all[r], all[c]) + if r == c { 1e-10 } else { 0.0 }
    });
    let l = k.llt(Side::Lower).unwrap().L().to_owned();
    let mut rng = Lcg(11);
    let (mut point_in, mut laplace_in, mut count) = (0usize, 0usize, 0usize);
    let (mut between_in, mut between_count) = (0usize, 0usize);
    for _ in 0..60 {
        let w: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        let f: Vec<f64> = (0..n)
            .map(|r| (0..=r).map(|c| l[(r, c)] * w[c]).sum())
            .collect();
        let y = &f[..train.len()];
        let point = fit(
            &train,
            y,
            HyperUncertainty::PointEstimate,
            MeanFunction::Constant,
        );
        let laplace = fit(&train, y, HyperUncertainty::Laplace, MeanFunction::Constant);
        for (i, q) in outside.iter().enumerate() {
            let t = f[train.len() + between.len() + i];
            let (a, b) = (point.predict(q).unwrap(), laplace.predict(q).unwrap());
            count += 1;
            point_in += usize::from((a.mean - t).abs() <= 2.0 * a.variance.sqrt());
            laplace_in += usize::from((b.mean - t).abs() <= 2.0 * b.variance.sqrt());
        }
        for (i, q) in between.iter().enumerate() {
            let t = f[train.len() + i];
            let b = laplace.predict(q).unwrap();
            between_count += 1;
            between_in += usize::from((b.mean - t).abs() <= 2.0 * b.variance.sqrt());
        }
    }
    let (point, laplace) = (
        point_in as f64 / count as f64,
        laplace_in as f64 / count as f64,
    );
    let inner = between_in as f64 / between_count as f64;
    eprintln!(
        "outside: point estimate {point:.3}, Laplace {laplace:.3}; in-between Laplace {inner:.3}"
    );
    assert!((0.90..=0.99).contains(&laplace), "{laplace}");
    assert!((0.90..=0.99).contains(&inner), "{inner}");
    assert!(laplace > point, "{laplace} vs {point}");
}
