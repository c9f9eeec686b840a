use super::data::{Outputs, QueryData};
use super::kernel::{covariance, factor_with_jitter, scaled_sq_dist};
use super::likelihood::{LN_2PI, NegLogMarginal};
use super::*;
use crate::error::Error;
use crate::regression::optimize::Objective;
use faer::Mat;
use faer::linalg::solvers::DenseSolveCore;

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

/// The analytic gradient of the negative log marginal likelihood agrees with central
/// differences, for both covariance functions.
#[test]
fn analytic_gradient_matches_central_differences() {
    for kernel in [Kernel::SquaredExponential, Kernel::Matern52] {
        gradient_matches_central_differences(kernel);
    }
}

fn gradient_matches_central_differences(kernel: Kernel) {
    let (q, y) = random_data(30, 7);
    let data = QueryData::new(&q, false).unwrap();
    let out = Outputs::new(&y, q.len()).unwrap();
    let scaled: Vec<f64> = out.centred.iter().map(|v| v / out.scale).collect();
    let mut obj = NegLogMarginal {
        flat: &data.flat,
        dim: 2,
        y: &scaled,
        kernel,
        basis: None,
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
                "{kernel:?} theta {theta:?} component {j}: analytic {} vs fd {fd}",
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
/// against faer's triangular solve with the same factor (the point estimate's variance: the
/// hyperparameters' posterior term has its own tests, `hyper_tests`).
#[test]
fn variance_equals_a_triangular_solve_with_the_factor() {
    let (q, y0) = random_data(25, 5);
    let y1: Vec<f64> = q.iter().map(|p| p[0] - 2.0 * p[1]).collect();
    let opts = GpFitOptions {
        hyper_uncertainty: HyperUncertainty::PointEstimate,
        ..GpFitOptions::default()
    };
    let m = MultiGp::fit(&q, &[&y0[..], &y1[..]], &opts).unwrap();
    let data = QueryData::new(&q, false).unwrap();
    for p in [[0.3, 0.4], [1.9, 0.9], [q[7][0], q[7][1]], [5.0, 5.0]] {
        let all = m.predict(&p).unwrap();
        for (gp, pr) in m.outputs().iter().zip(&all) {
            let params = gp.hyper().params(2, gp.kernel()).unwrap();
            let k = covariance(&data.flat, 2, &params);
            let (llt, jitter) = factor_with_jitter(k, params.signal_var).unwrap();
            assert_eq!(jitter, gp.jitter());
            let mut v = Mat::from_fn(q.len(), 1, |i, _| {
                params.signal_var
                    * params
                        .kernel
                        .correlation(scaled_sq_dist(&p, &q[i], &params.inv_l2))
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

/// The numbers a fit exports for one output, as a remote evaluator receives them.
fn exported(gp: &Gp) -> GpMeanOutput {
    GpMeanOutput {
        weights: gp.weights().to_vec(),
        log_length_scales: gp.hyper().log_length_scales.clone(),
        log_signal_sd: gp.hyper().log_signal_sd,
        output_mean: gp.output_mean(),
        kernel: gp.kernel(),
        mean_slopes: gp.mean_slopes().to_vec(),
    }
}

/// A remote evaluator built from the exported numbers computes eq (17) with the same code as
/// the fit, so it returns the same bits as `Gp::predict_mean`, including for outputs of very
/// different scales and far from the data, with either covariance function.
#[test]
fn gp_mean_from_exported_numbers_equals_predict_mean_bit_for_bit() {
    for noise in [NoiseModel::Fitted, NoiseModel::Exact] {
        for mean in [MeanFunction::Constant, MeanFunction::Linear] {
            let opts = GpFitOptions {
                noise,
                mean,
                ..GpFitOptions::default()
            };
            exported_mean_is_bit_for_bit(&opts);
        }
    }
}

fn exported_mean_is_bit_for_bit(opts: &GpFitOptions) {
    let (q, y0) = random_data(40, 13);
    let y1: Vec<f64> = q.iter().map(|p| 3.0 * p[0] - p[1]).collect();
    let y2: Vec<f64> = q.iter().map(|p| 1e3 * (p[0] * p[1]).cos()).collect();
    let m = MultiGp::fit(&q, &[&y0[..], &y1[..], &y2[..]], opts).unwrap();
    assert!(
        m.outputs()
            .iter()
            .all(|gp| gp.kernel() == opts.kernel_in_force())
    );
    let remote = GpMean::new(
        2,
        m.outputs()[0].queries().to_vec(),
        m.outputs().iter().map(exported).collect(),
    )
    .unwrap();
    assert_eq!((remote.len(), remote.query_dim()), (3, 2));
    let mut out = [0.0; 3];
    for p in [[0.3, 0.4], [1.9, 0.9], [q[5][0], q[5][1]], [5.0, -5.0]] {
        remote.predict_mean_into(&p, &mut out).unwrap();
        for (o, gp) in out.iter().zip(m.outputs()) {
            assert_eq!(
                o.to_bits(),
                gp.predict_mean(&p).unwrap().to_bits(),
                "at {p:?}"
            );
        }
    }
}

#[test]
fn gp_mean_rejects_bad_shapes_and_non_finite_values_with_typed_errors() {
    let output = GpMeanOutput {
        weights: vec![0.5, -0.5],
        log_length_scales: vec![0.0, 0.0],
        log_signal_sd: 0.0,
        output_mean: 1.0,
        kernel: Kernel::SquaredExponential,
        mean_slopes: vec![],
    };
    let queries = vec![0.0, 0.0, 1.0, 1.0];
    let build = |dim: usize, queries: Vec<f64>, o: GpMeanOutput| GpMean::new(dim, queries, vec![o]);
    assert!(matches!(
        build(0, queries.clone(), output.clone()),
        Err(Error::Empty(_))
    ));
    assert!(matches!(
        build(2, vec![], output.clone()),
        Err(Error::Empty(_))
    ));
    assert!(matches!(
        build(3, queries.clone(), output.clone()),
        Err(Error::LengthMismatch {
            field: "training_queries",
            ..
        })
    ));
    assert!(matches!(
        build(2, vec![0.0, f64::NAN, 1.0, 1.0], output.clone()),
        Err(Error::NonFinite {
            field: "training_queries",
            index: 1,
            ..
        })
    ));
    let short = GpMeanOutput {
        weights: vec![0.5],
        ..output.clone()
    };
    assert!(matches!(
        build(2, queries.clone(), short),
        Err(Error::LengthMismatch {
            field: "weights",
            ..
        })
    ));
    let scales = GpMeanOutput {
        log_length_scales: vec![0.0],
        ..output.clone()
    };
    assert!(matches!(
        build(2, queries.clone(), scales),
        Err(Error::LengthMismatch {
            field: "log_length_scales",
            ..
        })
    ));
    let nan = GpMeanOutput {
        log_signal_sd: f64::NAN,
        ..output.clone()
    };
    assert!(matches!(
        build(2, queries.clone(), nan),
        Err(Error::NonFinite {
            field: "log_signal_sd",
            ..
        })
    ));
    let inf = GpMeanOutput {
        output_mean: f64::INFINITY,
        ..output.clone()
    };
    assert!(matches!(
        build(2, queries.clone(), inf),
        Err(Error::NonFinite {
            field: "output_mean",
            ..
        })
    ));
    let one_slope = GpMeanOutput {
        mean_slopes: vec![1.0],
        ..output.clone()
    };
    assert!(matches!(
        build(2, queries.clone(), one_slope),
        Err(Error::LengthMismatch {
            field: "mean_slopes",
            ..
        })
    ));
    let nan_slope = GpMeanOutput {
        mean_slopes: vec![1.0, f64::NAN],
        ..output.clone()
    };
    assert!(matches!(
        build(2, queries.clone(), nan_slope),
        Err(Error::NonFinite {
            field: "mean_slopes",
            ..
        })
    ));

    let model = build(2, queries, output).unwrap();
    let mut out = [7.0];
    assert!(matches!(
        model.predict_mean_into(&[0.0, 0.0], &mut [0.0; 2]),
        Err(Error::LengthMismatch { field: "out", .. })
    ));
    assert!(matches!(
        model.predict_mean_into(&[0.0], &mut out),
        Err(Error::LengthMismatch { field: "query", .. })
    ));
    assert!(matches!(
        model.predict_mean_into(&[0.0, f64::NAN], &mut out),
        Err(Error::NonFinite { field: "query", .. })
    ));
    assert_eq!(out, [7.0], "a rejected query leaves the output untouched");
    // No outputs: nothing to evaluate, and nothing to reject.
    let none = GpMean::new(1, vec![0.0], vec![]).unwrap();
    assert!(none.is_empty());
    none.predict_mean_into(&[0.5], &mut []).unwrap();
}

/// Repeated observations at the same queries (every grid point twice, `f +- delta`) are
/// accepted when allowed, fitted with a noise of about `delta` (their scatter), and the mean
/// at a repeated query is close to f (the two observations average out); by default they are
/// rejected.
#[test]
fn repeated_queries_are_noisy_observations_of_one_value() {
    let q = grid(5, 5);
    let delta = 0.01;
    let twice: Vec<Vec<f64>> = q.iter().chain(&q).cloned().collect();
    let y: Vec<f64> = q
        .iter()
        .map(|p| smooth(p) + delta)
        .chain(q.iter().map(|p| smooth(p) - delta))
        .collect();
    assert!(matches!(
        Gp::fit(&twice, &y, &GpFitOptions::default()),
        Err(Error::DuplicateQuery { .. })
    ));
    let opts = GpFitOptions {
        allow_repeated_queries: true,
        ..GpFitOptions::default()
    };
    let gp = Gp::fit(&twice, &y, &opts).unwrap();
    let sd = gp.noise_variance().sqrt();
    assert!((0.5 * delta..2.0 * delta).contains(&sd), "noise sd {sd}");
    for p in &q {
        let m = gp.predict_mean(p).unwrap();
        assert!(
            (m - smooth(p)).abs() < 0.3 * delta,
            "{p:?}: {m} vs {}",
            smooth(p)
        );
    }
}

/// The leave-one-out variance scale is what it says: the mean over the training points of
/// `(y_i - mu_{-i})^2 / s_{-i}^2`, where `mu_{-i}` and `s_{-i}^2` (latent plus noise) come from
/// the GP rebuilt without point i under the same hyperparameters; every predictive variance is
/// multiplied by it and the means are those of the uncalibrated fit.
#[test]
fn leave_one_out_variance_scale_is_the_mean_squared_held_out_z_score() {
    let (q, y) = random_data(30, 5);
    let plain = Gp::fit(&q, &y, &GpFitOptions::default()).unwrap();
    let opts = GpFitOptions {
        variance_calibration: VarianceCalibration::LeaveOneOut,
        ..GpFitOptions::default()
    };
    let gp = Gp::fit(&q, &y, &opts).unwrap();
    assert_eq!(plain.variance_scale(), 1.0);
    let mut z2 = 0.0;
    for i in 0..q.len() {
        let (qs, ys): (Vec<Vec<f64>>, Vec<f64>) = q
            .iter()
            .zip(&y)
            .enumerate()
            .filter(|(k, _)| *k != i)
            .map(|(_, (a, b))| (a.clone(), *b))
            .unzip();
        let held = Gp::with_hyper(&qs, &ys, plain.hyper().clone()).unwrap();
        let p = held.predict(&q[i]).unwrap();
        z2 += (y[i] - p.mean).powi(2) / (p.variance + held.noise_variance());
    }
    let expected = z2 / q.len() as f64;
    let scale = gp.variance_scale();
    // The closed form keeps the output mean of all points (a negligible difference).
    assert!(
        (scale / expected - 1.0).abs() < 0.05,
        "scale {scale} vs refitted {expected}"
    );
    let probe = [0.33, -0.41];
    let (a, b) = (plain.predict(&probe).unwrap(), gp.predict(&probe).unwrap());
    assert_eq!(a.mean, b.mean);
    assert!((b.variance - scale * a.variance).abs() <= 1e-12 * b.variance.max(1e-300));
}
