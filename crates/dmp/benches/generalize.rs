//! Generalization from a demonstration library (Section II-B to II-D).
//!
//! Discrete: 25 examples on a 5 x 5 grid of 2-D queries q in [0.2, 0.6] x [-0.2, 0.2] (spacing
//! 0.1), 7 DOF, 500 samples each, N = 30, default bandwidth c = 2.2. Example k is a minimum-jerk
//! reach to a goal g(q_k) over a duration T(q_k), plus a q-dependent bump per DOF, so shape,
//! goal and duration all vary smoothly with q. Queries are at an in-between point. The library
//! is `fixtures/grid_library.rs`, which the peer comparison (benches/compare) times too.
//!
//! Periodic: the 10-example figure-8 library of the reproduction (Section III-F), here in the
//! Cartesian plane (2 DOF): `x = 0.3 + 0.2 cos(Omega t)`, `y = 0.4 + A sin(2 Omega t)`,
//! A = 0.10, 0.15, ..., 0.55, `Omega(A) = pi (1.2 - A)`, five periods at 100 Hz,
//! `LibraryConfig::periodic(60, 0.999)`.
//!
//! Run with `cargo bench -p dmp --bench generalize`.

use std::f64::consts::PI;
use std::sync::LazyLock;

use divan::{AllocProfiler, Bencher, black_box};
use dmp::{BandMatrix, NormalEquations, add_weighted};
use dmp::{
    DiscreteBasis, Example, LibraryConfig, PeriodicTiming, QueryOptions, TaskLibrary, Trajectory,
};

#[global_allocator]
static ALLOC: AllocProfiler = AllocProfiler::system();

fn main() {
    divan::main();
}

#[path = "fixtures/grid_library.rs"]
mod grid_library;
use grid_library::{DOFS, N_BASIS as N_DISCRETE, QUERY, SAMPLES, discrete_examples};

static DISCRETE: LazyLock<TaskLibrary> = LazyLock::new(|| {
    TaskLibrary::new(discrete_examples(), LibraryConfig::discrete(N_DISCRETE))
        .expect("the discrete library builds")
});

fn figure8_example(a: f64) -> Example {
    let omega = PI * (1.2 - a);
    let period = 2.0 * PI / omega;
    let n = (5.0 * period / 0.01).floor() as usize;
    let times: Vec<f64> = (0..=n).map(|j| j as f64 * 0.01).collect();
    let (mut p, mut v, mut acc) = (vec![], vec![], vec![]);
    for &t in &times {
        let (s1, c1) = (omega * t).sin_cos();
        let (s2, c2) = (2.0 * omega * t).sin_cos();
        p.extend([0.3 + 0.2 * c1, 0.4 + a * s2]);
        v.extend([-0.2 * omega * s1, 2.0 * a * omega * c2]);
        acc.extend([-0.2 * omega * omega * c1, -4.0 * a * omega * omega * s2]);
    }
    Example {
        query: vec![a],
        trajectory: Trajectory::new(times, 2, p, v, acc).expect("valid figure-8"),
        periodic: Some(PeriodicTiming {
            omega,
            phase_offset: 0.0,
        }),
        extras: vec![],
    }
}

fn periodic_examples() -> Vec<Example> {
    (0..10)
        .map(|k| figure8_example(0.10 + 0.05 * k as f64))
        .collect()
}

static PERIODIC: LazyLock<TaskLibrary> = LazyLock::new(|| {
    TaskLibrary::new(periodic_examples(), LibraryConfig::periodic(60, 0.999))
        .expect("the periodic library builds")
});

/// An in-between amplitude.
const AMPLITUDE: [f64; 1] = [0.325];

fn no_variance() -> QueryOptions {
    QueryOptions {
        variance: false,
        ..QueryOptions::default()
    }
}

mod discrete {
    use super::*;

    /// `generalize` with GPR means and variances (the default answer).
    #[divan::bench]
    fn query_with_variance(bencher: Bencher) {
        let lib = &*DISCRETE;
        let opts = QueryOptions::default();
        bencher.bench(|| lib.generalize(black_box(&QUERY), &opts).unwrap());
    }

    /// `generalize` with GPR means only (`variance: false`).
    #[divan::bench]
    fn query_without_variance(bencher: Bencher) {
        let lib = &*DISCRETE;
        let opts = no_variance();
        bencher.bench(|| lib.generalize(black_box(&QUERY), &opts).unwrap());
    }

    /// The naive eq (12) from the raw samples of every example in the support.
    #[divan::bench]
    fn reference_weights(bencher: Bencher) {
        let lib = &*DISCRETE;
        let opts = QueryOptions::default();
        bencher.bench(|| lib.reference_weights(black_box(&QUERY), &opts).unwrap());
    }

    /// Component of a query: the tricube weights of eq (13) over the 25 example queries.
    #[divan::bench]
    fn component_kernel_weights(bencher: Bencher) {
        let lib = &*DISCRETE;
        bencher.bench(|| lib.kernel_weights(black_box(&QUERY), None).unwrap());
    }

    /// Component of a query: GPR mean and variance of the 8 outputs (7 goals and tau).
    #[divan::bench]
    fn component_gp_predict_8_outputs(bencher: Bencher) {
        let lib = &*DISCRETE;
        bencher.bench(|| lib.gp().predict(black_box(&QUERY)).unwrap());
    }

    /// Component of a query: GPR means only of the 8 outputs (eq 17).
    #[divan::bench]
    fn component_gp_mean_8_outputs(bencher: Bencher) {
        let lib = &*DISCRETE;
        let mut out = [0.0; DOFS + 1];
        bencher.bench_local(|| {
            lib.gp()
                .predict_mean_into(black_box(&QUERY), &mut out)
                .unwrap()
        });
    }

    /// Statistics of the shape a discrete query sums, one per example in the support of
    /// `QUERY`: rows of eq (6) (N = 30 windows of about ten functions) at 500 phases, so
    /// `X^T X` has the library's bandwidth, with `targets` right-hand sides.
    fn support_stats(targets: usize) -> Vec<(NormalEquations, f64)> {
        let used = DISCRETE.kernel_weights(&QUERY, None).unwrap();
        let basis = DiscreteBasis::new(N_DISCRETE, 2.0).unwrap();
        let mut row = vec![0.0; N_DISCRETE];
        used.iter()
            .map(|&(k, w)| {
                let mut ne = NormalEquations::new(N_DISCRETE, targets);
                for j in 0..SAMPLES {
                    let x = (-2.0 * j as f64 / (SAMPLES - 1) as f64).exp();
                    let active = basis.active_row(x, &mut row);
                    let f: Vec<f64> = (0..targets)
                        .map(|m| (0.01 * (j + k) as f64 + m as f64).sin())
                        .collect();
                    ne.add_row(&row, active, &f, 1.0);
                }
                (ne, w)
            })
            .collect()
    }

    /// Replica of the Gram accumulation a discrete query does: the kernel-weighted sum of the
    /// compact band `X_k^T X_k` of the 14 examples in the support (bandwidth 10), four per pass.
    #[divan::bench]
    fn component_band_sum_support(bencher: Bencher) {
        let stats = support_stats(0);
        let band = stats[0].0.band();
        let bands: Vec<(BandMatrix, f64)> = stats
            .iter()
            .map(|(ne, w)| (ne.gram_band(band), *w))
            .collect();
        bencher.bench(|| {
            let mut sum = BandMatrix::zeros(N_DISCRETE, band);
            let terms: Vec<(&BandMatrix, f64)> =
                bands.iter().map(|(b, w)| (b, black_box(*w))).collect();
            sum.add_weighted(&terms);
            sum
        });
    }

    /// Replica of the right-hand-side accumulation (own-goal targets precomputed per example):
    /// `sum_k K_k X_k^T f_k`, N x 7 per example.
    #[divan::bench]
    fn component_rhs_sum_support(bencher: Bencher) {
        let stats = support_stats(DOFS);
        let rhs: Vec<(Vec<f64>, f64)> = stats
            .iter()
            .map(|(ne, w)| {
                let rows: Vec<f64> = (0..N_DISCRETE)
                    .flat_map(|i| ne.rhs_row(i).to_vec())
                    .collect();
                (rows, *w)
            })
            .collect();
        bencher.bench(|| {
            let mut sum = vec![0.0; N_DISCRETE * DOFS];
            add_weighted(&mut sum, rhs.iter().map(|(r, w)| (&r[..], black_box(*w))));
            sum
        });
    }

    /// `NormalEquations::solve` of one example's statistics, N = 30, 7 right-hand sides: band
    /// `U^T D U` factorisation of bandwidth 10 and two substitutions, as in a query (plus the
    /// copy into band storage and the `Weights` output).
    #[divan::bench]
    fn component_band_solve_n30_7_rhs(bencher: Bencher) {
        let (ne, _) = support_stats(DOFS).swap_remove(0);
        bencher.bench(|| black_box(&ne).solve("bench").unwrap());
    }

    /// The same solve with a full band (dense rows, bandwidth 29), what a periodic basis gives.
    #[divan::bench]
    fn component_dense_solve_n30_7_rhs(bencher: Bencher) {
        let mut ne = NormalEquations::new(N_DISCRETE, DOFS);
        for j in 0..2 * N_DISCRETE {
            let row: Vec<f64> = (0..N_DISCRETE)
                .map(|i| 1.0 / (1.0 + (i as f64 - 0.5 * j as f64).abs()))
                .collect();
            let f: Vec<f64> = (0..DOFS).map(|m| (j + m) as f64).collect();
            ne.add_row(&row, 0..N_DISCRETE, &f, 1.0);
        }
        ne.add_ridge(1e-6);
        bencher.bench(|| black_box(&ne).solve("bench").unwrap());
    }

    /// `TaskLibrary::new`: validation, per-example statistics, GPR ML-II and Cholesky.
    #[divan::bench(sample_count = 20, sample_size = 1)]
    fn library_new_25_examples(bencher: Bencher) {
        let examples = discrete_examples();
        bencher
            .with_inputs(|| examples.clone())
            .bench_local_values(|ex| TaskLibrary::new(ex, LibraryConfig::discrete(N_DISCRETE)));
    }
}

mod periodic {
    use super::*;

    /// `generalize` on the figure-8 library with GPR means and variances.
    #[divan::bench]
    fn query_with_variance(bencher: Bencher) {
        let lib = &*PERIODIC;
        let opts = QueryOptions::default();
        bencher.bench(|| lib.generalize(black_box(&AMPLITUDE), &opts).unwrap());
    }

    /// `generalize` with GPR means only.
    #[divan::bench]
    fn query_without_variance(bencher: Bencher) {
        let lib = &*PERIODIC;
        let opts = no_variance();
        bencher.bench(|| lib.generalize(black_box(&AMPLITUDE), &opts).unwrap());
    }

    /// Fig. 1 run literally: RLS with forgetting over all samples of all ten examples.
    #[divan::bench(sample_count = 20, sample_size = 1)]
    fn recursive_periodic_weights(bencher: Bencher) {
        let lib = &*PERIODIC;
        let opts = QueryOptions::default();
        bencher.bench(|| {
            lib.recursive_periodic_weights(black_box(&AMPLITUDE), &opts)
                .unwrap()
        });
    }

    /// `TaskLibrary::new` of the figure-8 library (merged order, weighted statistics, GPR).
    #[divan::bench(sample_count = 10, sample_size = 1)]
    fn library_new_10_examples(bencher: Bencher) {
        let examples = periodic_examples();
        bencher
            .with_inputs(|| examples.clone())
            .bench_local_values(|ex| TaskLibrary::new(ex, LibraryConfig::periodic(60, 0.999)));
    }
}

/// How many examples each query uses, and that the fast and the reference answers agree on
/// these libraries (printed once, outside the timings).
#[divan::bench(sample_count = 1, sample_size = 1)]
fn zz_support_sizes_and_agreement() {
    use dmp::{Policy, Weights};
    let rel = |a: &Weights, b: &Weights| {
        let d = a
            .as_slice()
            .iter()
            .zip(b.as_slice())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        d / a.as_slice().iter().map(|x| x.abs()).fold(0.0, f64::max)
    };
    let opts = QueryOptions::default();
    let d = DISCRETE.generalize(&QUERY, &opts).expect("discrete query");
    let Policy::Discrete(dd) = &d.policy else {
        panic!("discrete policy expected")
    };
    let d_ref = DISCRETE.reference_weights(&QUERY, &opts).unwrap();
    let p = PERIODIC
        .generalize(&AMPLITUDE, &opts)
        .expect("periodic query");
    let Policy::Periodic(pd) = &p.policy else {
        panic!("periodic policy expected")
    };
    let p_ref = PERIODIC
        .recursive_periodic_weights(&AMPLITUDE, &opts)
        .unwrap();
    eprintln!(
        "discrete query {QUERY:?}: {} of 25 examples used, inside hull {}, max |w - w_ref| / max |w| = {:.1e}; \
periodic query {AMPLITUDE:?}: {} of 10 examples used, Omega* = {:.4} (true {:.4}), batch vs recursive {:.1e}; \
periodic samples in total: {}",
        d.used.len(),
        d.inside_hull,
        rel(dd.weights(), &d_ref),
        p.used.len(),
        pd.omega(),
        PI * (1.2 - AMPLITUDE[0]),
        rel(pd.weights(), &p_ref),
        PERIODIC
            .examples()
            .iter()
            .map(|e| e.trajectory.len())
            .sum::<usize>()
    );
}
