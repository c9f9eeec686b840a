//! ML-II finds the optimum: the log marginal likelihood `dmp::Gp::fit` reaches on fixed datasets
//! is within 0.1 nats of SciPy's L-BFGS-B optimum from 75 starts (or better), with the noise
//! fitted and pinned ([`dmp::NoiseModel`]); exact outputs are interpolated.
//!
//! The reference numbers come from `gpr_ml2_reference.py` beside this file, which defines the
//! same datasets and model; regenerate them with
//!
//! ```sh
//! pip install scipy numpy
//! python3 crates/dmp/tests/gpr_ml2_reference.py
//! ```
//!
//! Datasets: the elbow-up inverse kinematics (joint 1, joint 2) of the paper's 2R arm
//! (l1 = l2 = 0.6 m) at the 45 targets of the reaching grid (0.1 m over (0.2, -0.5)-(0.6, 0.3) m)
//! and at 45 scattered targets over the same area (a 64-bit LCG, seed 7).

use dmp::{Gp, GpFitOptions, Kernel, NoiseModel};

const L: f64 = 0.6;

fn ik(x: f64, y: f64) -> [f64; 2] {
    let c2 = (x * x + y * y - L * L - L * L) / (2.0 * L * L);
    let s2 = (1.0 - c2 * c2).sqrt();
    let q2 = s2.atan2(c2);
    let q1 = y.atan2(x) - (L * s2).atan2(L + L * c2);
    [q1, q2]
}

fn grid_targets() -> Vec<Vec<f64>> {
    (0..5)
        .flat_map(|i| (0..9).map(move |j| vec![0.2 + 0.1 * i as f64, -0.5 + 0.1 * j as f64]))
        .collect()
}

fn scattered_targets() -> Vec<Vec<f64>> {
    let mut state: u64 = 7;
    let mut uniform = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..45)
        .map(|_| {
            let x = 0.2 + 0.4 * uniform();
            let y = -0.5 + 0.8 * uniform();
            vec![x, y]
        })
        .collect()
}

fn outputs(targets: &[Vec<f64>], joint: usize) -> Vec<f64> {
    targets.iter().map(|t| ik(t[0], t[1])[joint]).collect()
}

/// The reference (`gpr_ml2_reference.py`) fits the squared exponential of eq (37), so the
/// kernel is pinned to it: left unset, exact outputs now get Matern 5/2 (the calibration
/// default, docs/reproduction.md), whose optimum is a different number.
fn options(noise: NoiseModel) -> GpFitOptions {
    GpFitOptions {
        noise,
        kernel: Some(Kernel::SquaredExponential),
        ..GpFitOptions::default()
    }
}

/// SciPy's optimum (`gpr_ml2_reference.py`): (dataset, noise model, joint, log marginal
/// likelihood in nats).
const REFERENCE: [(&str, NoiseModel, usize, f64); 8] = [
    ("grid", NoiseModel::Fitted, 0, 101.923567),
    ("grid", NoiseModel::Fitted, 1, 163.983906),
    ("grid", NoiseModel::Exact, 0, 90.014805),
    ("grid", NoiseModel::Exact, 1, 132.670939),
    ("scattered", NoiseModel::Fitted, 0, 162.401767),
    ("scattered", NoiseModel::Fitted, 1, 218.547279),
    ("scattered", NoiseModel::Exact, 0, 150.413128),
    ("scattered", NoiseModel::Exact, 1, 216.861019),
];

#[test]
fn ml2_reaches_the_scipy_optimum_within_a_tenth_of_a_nat() {
    let mut failures = vec![];
    for (name, noise, joint, reference) in REFERENCE {
        let targets = if name == "grid" {
            grid_targets()
        } else {
            scattered_targets()
        };
        let gp = Gp::fit(&targets, &outputs(&targets, joint), &options(noise)).unwrap();
        let lml = gp.log_marginal_likelihood();
        eprintln!(
            "{name} {noise:?} q{}: ours {lml:.6} scipy {reference:.6}",
            joint + 1
        );
        if lml < reference - 0.1 {
            failures.push(format!(
                "{name} {noise:?} q{}: {lml} < {reference}",
                joint + 1
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// With exact outputs pinned as such, every training goal comes back to 0.01 deg (ML-II with
/// the noise fitted leaves 0.19 deg on the grid's first joint).
#[test]
fn exact_outputs_are_reproduced_at_the_training_queries() {
    let tolerance = 0.01_f64.to_radians();
    for targets in [grid_targets(), scattered_targets()] {
        for joint in 0..2 {
            let y = outputs(&targets, joint);
            let gp = Gp::fit(&targets, &y, &options(NoiseModel::Exact)).unwrap();
            let worst = targets
                .iter()
                .zip(&y)
                .map(|(q, y)| (gp.predict_mean(q).unwrap() - y).abs())
                .fold(0.0_f64, f64::max);
            assert!(
                worst < tolerance,
                "joint {joint}: {:.4} deg",
                worst.to_degrees()
            );
        }
    }
}

/// Noisy outputs still get a fitted noise: 0.01 rad of deterministic pseudo-noise on the grid's
/// first joint is estimated within a factor of two.
#[test]
fn noisy_outputs_get_a_fitted_noise() {
    let targets = grid_targets();
    let mut state: u64 = 11;
    let y: Vec<f64> = outputs(&targets, 0)
        .into_iter()
        .map(|v| {
            // Sum of 12 uniforms minus 6: unit variance, nearly Gaussian.
            let mut s = -6.0;
            for _ in 0..12 {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                s += (state >> 11) as f64 / (1u64 << 53) as f64;
            }
            v + 0.01 * s
        })
        .collect();
    let gp = Gp::fit(&targets, &y, &GpFitOptions::default()).unwrap();
    let sd = gp.noise_variance().sqrt();
    assert!((0.005..0.02).contains(&sd), "fitted noise sd {sd}");
}
