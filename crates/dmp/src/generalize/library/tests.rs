use super::*;
use crate::generalize::bandwidth::AutoBandwidth;
use crate::motion::integrate::{Integrator, StartState, rollout};
use crate::motion::trajectory::minimum_jerk;
use crate::primitive::dmp::{Primitive, Weights};
use crate::regression::lwr::statistics::add_targets_rhs;
use std::f64::consts::PI;

/// A 2-DOF example reaching (q, q^2 - 0.3) over T = 0.5 + 0.5 q, sampled at dt.
fn reach_example(q: f64, dt: f64) -> Example {
    let big_t = 0.5 + 0.5 * q;
    let steps = (big_t / dt).round() as usize;
    let times: Vec<f64> = (0..=steps)
        .map(|j| j as f64 * big_t / steps as f64)
        .collect();
    let goals = [q, q * q - 0.3];
    let (mut p, mut v, mut a) = (vec![], vec![], vec![]);
    for &t in &times {
        for &g in &goals {
            let (pp, vv, aa) = minimum_jerk(0.1, g, big_t, t);
            p.push(pp);
            v.push(vv);
            a.push(aa);
        }
    }
    Example {
        query: vec![q],
        trajectory: Trajectory::new(times, 2, p, v, a).unwrap(),
        periodic: None,
        extras: vec![2.0 * q + 1.0],
    }
}

fn reach_library(config: LibraryConfig) -> TaskLibrary {
    let examples = (0..9)
        .map(|k| reach_example(0.2 + 0.1 * k as f64, 0.01))
        .collect();
    TaskLibrary::new(examples, config).unwrap()
}

fn max_diff(a: &Weights, b: &Weights) -> (f64, f64) {
    let diff = a
        .as_slice()
        .iter()
        .zip(b.as_slice())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    let scale = a.as_slice().iter().map(|x| x.abs()).fold(0.0, f64::max);
    (diff, scale)
}

fn discrete(policy: &Policy) -> &DiscreteDmp {
    match policy {
        Policy::Discrete(d) => d,
        Policy::Periodic(_) => panic!("expected a discrete policy"),
    }
}

#[test]
fn sufficient_statistics_equal_the_naive_regression() {
    let lib = reach_library(LibraryConfig::discrete(30));
    for q in [0.2, 0.43, 0.65, 1.0] {
        for goal in [GoalReading::OwnGoal, GoalReading::Literal] {
            let opts = QueryOptions {
                goal,
                ..QueryOptions::default()
            };
            let fast = lib.generalize(&[q], &opts).unwrap();
            let naive = lib.reference_weights(&[q], &opts).unwrap();
            let (diff, scale) = max_diff(discrete(&fast.policy).weights(), &naive);
            assert!(
                diff <= 1e-9 * scale,
                "q = {q}, {goal:?}: {diff:e} of {scale:e}"
            );
        }
    }
}

/// The fast path relies on band structure: discrete statistics are banded (rows of eq 6 are
/// windows), periodic ones full. The own-goal right-hand sides precomputed at build time are
/// those the statistics give (bit for bit), and their kernel-weighted sum (four at a time)
/// equals the sum term by term to round-off.
#[test]
fn statistics_are_banded_and_own_goal_rhs_is_precomputed_exactly() {
    let lib = reach_library(LibraryConfig::discrete(30));
    assert!(
        lib.lwr.band > 0 && lib.lwr.band < 15,
        "band {}",
        lib.lwr.band
    );
    for s in &lib.lwr.stats {
        assert_eq!(s.gram.band(), lib.lwr.band);
        for i in 0..30 {
            for j in 0..30 {
                assert_eq!(s.gram.get(i, j), s.normal.gram(i, j));
            }
        }
        let mut own = vec![0.0; 30 * 2];
        add_targets_rhs(&s.normal, &lib.config.gains, s.tau, &s.goal, 1.0, &mut own);
        assert_eq!(own, s.own_rhs);
    }
    let used: Vec<(usize, f64)> = (0..lib.len()).map(|k| (k, 0.1 + 0.1 * k as f64)).collect();
    let fast = lib
        .lwr
        .combined_rhs(&used, &[0.0; 2], 0.0, GoalReading::OwnGoal, &|k| k, |_| 1.0);
    let mut sequential = vec![0.0; 30 * 2];
    for &(k, kw) in &used {
        let s = &lib.lwr.stats[k];
        add_targets_rhs(
            &s.normal,
            &lib.config.gains,
            s.tau,
            &s.goal,
            kw,
            &mut sequential,
        );
    }
    let scale = sequential.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (a, b) in fast.iter().zip(&sequential) {
        assert!((a - b).abs() <= 1e-14 * scale, "{a} vs {b}");
    }
    let examples: Vec<Example> = (0..3)
        .map(|k| figure8_example(0.1 + 0.05 * k as f64))
        .collect();
    let periodic = TaskLibrary::new(examples, LibraryConfig::periodic(25, 0.999)).unwrap();
    assert_eq!(periodic.lwr.band, 24);
}

#[test]
fn time_scaled_copies_generalize_to_the_same_shape() {
    // Every example follows the same path in its own normalised time, at its own speed.
    let shape = |s: f64| {
        (
            minimum_jerk(0.0, 1.0, 1.0, s).0 + 0.3 * (PI * s).sin().powi(2),
            0.0,
        )
    };
    let examples: Vec<Example> = (0..6)
        .map(|k| {
            let big_t = 0.6 + 0.2 * k as f64;
            let n = 300;
            let times: Vec<f64> = (0..=n).map(|j| j as f64 * big_t / n as f64).collect();
            let pos: Vec<f64> = times.iter().map(|t| shape(t / big_t).0).collect();
            Example {
                query: vec![big_t],
                trajectory: Trajectory::from_positions(times, 1, pos).unwrap(),
                periodic: None,
                extras: vec![],
            }
        })
        .collect();
    let single =
        crate::primitive::fit::fit_discrete(&examples[0].trajectory, 25, Gains::default()).unwrap();
    let lib = TaskLibrary::new(examples, LibraryConfig::discrete(25)).unwrap();
    let out = lib.generalize(&[1.1], &QueryOptions::default()).unwrap();
    let dmp = discrete(&out.policy);
    let (diff, scale) = max_diff(dmp.weights(), single.weights());
    assert!(
        diff <= 1e-3 * scale,
        "weights differ by {diff:e} of {scale:e}"
    );
    assert!((dmp.tau() - 1.1).abs() < 1e-3, "tau* = {}", dmp.tau());
    // Rolled out with tau* the DMP traces the shape in the new time scale.
    let steps = 1100;
    let r = rollout(
        dmp.clone(),
        Integrator::Abm4,
        dmp.tau() / steps as f64,
        steps,
        &StartState::at_rest(&[0.0]),
    )
    .unwrap();
    let max_err = (0..=steps)
        .map(|j| (r.position(j)[0] - shape(j as f64 / steps as f64).0).abs())
        .fold(0.0, f64::max);
    assert!(max_err < 2e-3, "max error {max_err}");
}

#[test]
fn own_goal_ends_at_the_gpr_goal_and_literal_at_the_average() {
    let lib = reach_library(LibraryConfig::discrete(30));
    let q = 0.55;
    let run = |opts: QueryOptions| {
        let out = lib.generalize(&[q], &opts).unwrap();
        let dmp = discrete(&out.policy).clone();
        let steps = 2000;
        let r = rollout(
            dmp.clone(),
            Integrator::Abm4,
            dmp.tau() / 1000.0,
            steps,
            &StartState::at_rest(&[0.1, 0.1]),
        )
        .unwrap();
        (out, dmp, r.position(steps).to_vec())
    };
    let (out, dmp, end) = run(Variant::OwnGoal.options());
    assert!((dmp.goal()[0] - q).abs() < 1e-4 && (dmp.goal()[1] - (q * q - 0.3)).abs() < 1e-4);
    assert!((dmp.tau() - (0.5 + 0.5 * q)).abs() < 1e-4);
    assert!((out.extras[0] - (2.0 * q + 1.0)).abs() < 1e-4);
    eprintln!("end {end:?} goal {:?}", dmp.goal());
    assert!((end[0] - dmp.goal()[0]).abs() < 1e-3);
    assert!(out.inside_hull && out.used.len() >= 2);
    assert!(out.goal_variance.iter().all(|v| *v >= 0.0));

    // With g* in every f_k, the goal cancels: the end is pulled to the kernel-weighted average
    // of the example goals in the shape term, visibly away from g* for this curved goal map.
    let (literal, _, end_lit) = run(Variant::LiteralGoal.options());
    let own_err = (end[1] - (q * q - 0.3)).abs();
    let lit_err = (end_lit[1] - (q * q - 0.3)).abs();
    eprintln!(
        "own {own_err:e}, literal {lit_err:e} used {:?}",
        literal.used
    );
    assert!(
        own_err < 1e-3 && 3.0 * own_err < lit_err,
        "own {own_err:e}, literal {lit_err:e}"
    );
}

#[test]
fn local_linear_removes_the_border_bias() {
    // Weights are exactly linear in q here (goal linear, tau constant): the locally linear fit
    // reproduces the true weights even at the border, the locally constant one does not.
    let example = |q: f64| {
        let n = 200;
        let times: Vec<f64> = (0..=n).map(|j| j as f64 / n as f64).collect();
        let mut p = vec![];
        let mut v = vec![];
        let mut a = vec![];
        for &t in &times {
            let (pp, vv, aa) = minimum_jerk(0.0, q, 1.0, t);
            let wiggle = q * (2.0 * PI * t).sin() * t * (1.0 - t);
            p.push(pp + wiggle);
            v.push(
                vv + q
                    * (2.0 * PI * (2.0 * PI * t).cos() * t * (1.0 - t)
                        + (2.0 * PI * t).sin() * (1.0 - 2.0 * t)),
            );
            let s = (2.0 * PI * t).sin();
            let c = (2.0 * PI * t).cos();
            a.push(
                aa + q
                    * (-4.0 * PI * PI * s * t * (1.0 - t) + 4.0 * PI * c * (1.0 - 2.0 * t)
                        - 2.0 * s),
            );
        }
        Example {
            query: vec![q],
            trajectory: Trajectory::new(times, 1, p, v, a).unwrap(),
            periodic: None,
            extras: vec![],
        }
    };
    let lib = TaskLibrary::new(
        (0..6).map(|k| example(0.5 + 0.1 * k as f64)).collect(),
        LibraryConfig::discrete(20),
    )
    .unwrap();
    let q = 0.5; // the border
    let truth =
        crate::primitive::fit::fit_discrete(&example(q).trajectory, 20, Gains::default()).unwrap();
    let lin = lib
        .generalize(&[q], &Variant::LocalLinear.options())
        .unwrap();
    let con = lib.generalize(&[q], &Variant::OwnGoal.options()).unwrap();
    let (d_lin, scale) = max_diff(discrete(&lin.policy).weights(), truth.weights());
    let (d_con, _) = max_diff(discrete(&con.policy).weights(), truth.weights());
    assert!(d_lin < 1e-6 * scale, "local linear {d_lin:e} of {scale:e}");
    assert!(
        d_con > 1e3 * d_lin,
        "constant {d_con:e} vs linear {d_lin:e}"
    );
}

fn figure8_example(a: f64) -> Example {
    // y = 0.4 + A sin(2 Omega t) with Omega(A) = pi (1.2 - A); 3 periods at 100 Hz.
    let omega = PI * (1.2 - a);
    let n = (3.0 * 2.0 * PI / omega * 100.0) as usize;
    let times: Vec<f64> = (0..n).map(|j| j as f64 * 0.01).collect();
    let (mut p, mut v, mut acc) = (vec![], vec![], vec![]);
    for &t in &times {
        p.extend([
            0.3 + 0.2 * (omega * t).cos(),
            0.4 + a * (2.0 * omega * t).sin(),
        ]);
        v.extend([
            -0.2 * omega * (omega * t).sin(),
            2.0 * a * omega * (2.0 * omega * t).cos(),
        ]);
        acc.extend([
            -0.2 * omega * omega * (omega * t).cos(),
            -4.0 * a * omega * omega * (2.0 * omega * t).sin(),
        ]);
    }
    Example {
        query: vec![a],
        trajectory: Trajectory::new(times, 2, p, v, acc).unwrap(),
        periodic: Some(PeriodicTiming {
            omega,
            phase_offset: 0.0,
        }),
        extras: vec![],
    }
}

#[test]
fn periodic_batch_equals_the_recursive_procedure_of_fig_1() {
    let examples: Vec<Example> = (0..6)
        .map(|k| figure8_example(0.1 + 0.05 * k as f64))
        .collect();
    let lib = TaskLibrary::new(examples, LibraryConfig::periodic(25, 0.999)).unwrap();
    for q in [0.1, 0.17, 0.22, 0.35] {
        for goal in [GoalReading::OwnGoal, GoalReading::Literal] {
            let opts = QueryOptions {
                goal,
                ..QueryOptions::default()
            };
            let out = lib.generalize(&[q], &opts).unwrap();
            let batch = match &out.policy {
                Policy::Periodic(p) => p.weights().clone(),
                Policy::Discrete(_) => panic!("periodic expected"),
            };
            let recursive = lib.recursive_periodic_weights(&[q], &opts).unwrap();
            let (diff, scale) = max_diff(&batch, &recursive);
            assert!(
                diff <= 1e-7 * scale,
                "q = {q} {goal:?}: {diff:e} of {scale:e}"
            );
        }
    }
}

#[test]
fn periodic_generalization_reproduces_an_in_between_figure_8() {
    let examples: Vec<Example> = (0..6)
        .map(|k| figure8_example(0.1 + 0.05 * k as f64))
        .collect();
    let lib = TaskLibrary::new(examples, LibraryConfig::periodic(25, 0.999)).unwrap();
    let a = 0.225;
    let truth = figure8_example(a);
    let out = lib.generalize(&[a], &QueryOptions::default()).unwrap();
    let Policy::Periodic(dmp) = out.policy else {
        panic!()
    };
    assert!((dmp.omega() - PI * (1.2 - a)).abs() < 1e-3);
    let start = StartState {
        position: truth.trajectory.position(0).to_vec(),
        velocity: truth.trajectory.velocity(0).to_vec(),
    };
    let n = truth.trajectory.len();
    let r = rollout(dmp, Integrator::Abm4, 0.01, n - 1, &start).unwrap();
    let err = (0..n)
        .map(|j| {
            let (p, t) = (r.position(j), truth.trajectory.position(j));
            (p[0] - t[0]).hypot(p[1] - t[1])
        })
        .fold(0.0, f64::max);
    assert!(err < 5e-3, "max error {err}");
}

#[test]
fn bad_input_gets_typed_errors() {
    let good = || reach_example(0.3, 0.01);
    let cfg = LibraryConfig::discrete(10);
    assert!(matches!(
        TaskLibrary::new(vec![], cfg.clone()),
        Err(Error::Empty(_))
    ));
    let mut nan = good();
    nan.query[0] = f64::NAN;
    assert!(matches!(
        TaskLibrary::new(vec![nan], cfg.clone()),
        Err(Error::NonFinite { field: "query", .. })
    ));
    let mut wrong_dim = reach_example(0.4, 0.01);
    wrong_dim.query.push(1.0);
    assert!(matches!(
        TaskLibrary::new(vec![good(), wrong_dim], cfg.clone()),
        Err(Error::Inconsistent { index: 1, .. })
    ));
    let rejecting = LibraryConfig {
        repeated_queries: RepeatedQueries::Reject,
        ..cfg.clone()
    };
    assert!(matches!(
        TaskLibrary::new(vec![good(), good()], rejecting),
        Err(Error::DuplicateQuery {
            first: 0,
            second: 1
        })
    ));
    assert!(matches!(
        TaskLibrary::new(vec![good(), figure8_example(0.2)], cfg.clone()),
        Err(Error::Inconsistent { index: 1, .. })
    ));
    assert!(matches!(
        TaskLibrary::new(vec![figure8_example(0.2)], cfg.clone()),
        Err(Error::Inconsistent { index: 0, .. })
    ));
    let mut extras = reach_example(0.5, 0.01);
    extras.extras.clear();
    assert!(matches!(
        TaskLibrary::new(vec![good(), extras], cfg.clone()),
        Err(Error::Inconsistent { index: 1, .. })
    ));
    assert!(matches!(
        TaskLibrary::new(vec![good()], LibraryConfig::periodic(10, 1.5)),
        Err(Error::Inconsistent { .. }) | Err(Error::InvalidParameter { .. })
    ));

    let lib = reach_library(LibraryConfig::discrete(30));
    let opts = QueryOptions::default();
    assert!(matches!(
        lib.generalize(&[f64::NAN], &opts),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        lib.generalize(&[0.5, 0.5], &opts),
        Err(Error::LengthMismatch { .. })
    ));
    match lib.generalize(&[3.0], &opts) {
        Err(Error::OutsideSupport {
            nearest_distance,
            nearest_index,
        }) => {
            assert_eq!(nearest_index, 8);
            assert!(nearest_distance > 1.0);
        }
        other => panic!("expected OutsideSupport, got {other:?}"),
    }
    // Just outside the hull but inside the support: answered, flagged as extrapolation.
    let out = lib.generalize(&[1.05], &opts).unwrap();
    assert!(!out.inside_hull);
    let bad_bw = QueryOptions {
        bandwidth: Some(-1.0),
        ..opts
    };
    assert!(matches!(
        lib.generalize(&[0.5], &bad_bw),
        Err(Error::InvalidParameter {
            name: "bandwidth",
            ..
        })
    ));
}

/// GPR's closed-form leave-one-out means (R&W eq 5.12) equal the Gaussian conditional at q_k
/// given the other examples (same hyperparameters and noise, prior mean = the mean of all M
/// outputs, which the closed form keeps), solved directly.
#[test]
fn gpr_leave_one_out_means_equal_the_conditional_without_the_example() {
    use faer::linalg::solvers::Solve;
    let lib = reach_library(LibraryConfig::discrete(20));
    let loo = lib.gpr_leave_one_out().unwrap();
    let outputs = gpr_outputs(&lib.examples, &lib.lwr, lib.dofs);
    let queries: Vec<&[f64]> = lib.examples().iter().map(|e| &e.query[..]).collect();
    for (o, gp) in lib.gp().outputs().iter().enumerate() {
        let y = &outputs[o];
        let mean = y.iter().sum::<f64>() / y.len() as f64;
        let noise = gp.noise_variance() + gp.jitter();
        let h = gp.hyper();
        for k in [0, 4, 8] {
            let rest: Vec<usize> = (0..lib.len()).filter(|&j| j != k).collect();
            let n = rest.len();
            let kmat = faer::Mat::from_fn(n, n, |a, b| {
                h.kernel(queries[rest[a]], queries[rest[b]]) + if a == b { noise } else { 0.0 }
            });
            let rhs = faer::Mat::from_fn(n, 1, |a, _| y[rest[a]] - mean);
            let alpha = kmat.llt(faer::Side::Lower).unwrap().solve(&rhs);
            let expected = mean
                + (0..n)
                    .map(|a| h.kernel(queries[k], queries[rest[a]]) * alpha[(a, 0)])
                    .sum::<f64>();
            let scale = y.iter().fold(0.0_f64, |a, v| a.max((v - mean).abs()));
            assert!(
                (loo[o][k] - expected).abs() <= 1e-6 * scale,
                "output {o}, example {k}: {} vs {expected}",
                loo[o][k]
            );
        }
    }
}

/// A library asked to choose its bandwidth does so deterministically, reports the choice and
/// the curve, makes it the default (config and metric), and an explicit per-query c still wins.
#[test]
fn auto_bandwidth_is_chosen_reported_and_overridable() {
    let fixed = reach_library(LibraryConfig::discrete(20));
    assert_eq!(fixed.bandwidth_selection().method, BandwidthMethod::Fixed);
    assert_eq!(fixed.bandwidth_selection().c, 2.2);
    let auto = reach_library(LibraryConfig::discrete(20).with_auto_bandwidth());
    let again = reach_library(LibraryConfig::discrete(20).with_auto_bandwidth());
    let sel = auto.bandwidth_selection();
    assert_eq!(sel.method, BandwidthMethod::LeaveOneOut);
    assert_eq!(sel.c, again.bandwidth_selection().c);
    let curve = sel.curve.as_ref().unwrap();
    assert_eq!(curve.best, sel.c);
    assert_eq!(
        curve.points.len(),
        AutoBandwidth::default().candidates.len()
    );
    assert_eq!(auto.config().bandwidth, sel.c);
    assert_eq!(auto.metric().bandwidth(), sel.c);
    // A 1-D grid: below one spacing no held-out example has a neighbour in its support.
    assert!(
        curve
            .points
            .iter()
            .filter(|p| p.c < 1.0)
            .all(|p| p.unanswered == 9)
    );
    assert!(sel.c > 1.0 && sel.c < 5.0, "{}", sel.c);
    let q = [0.43];
    let explicit = QueryOptions {
        bandwidth: Some(2.2),
        ..QueryOptions::default()
    };
    assert_eq!(
        auto.generalize(&q, &explicit).unwrap(),
        fixed.generalize(&q, &explicit).unwrap()
    );
    assert_ne!(
        auto.generalize(&q, &QueryOptions::default()).unwrap().used,
        fixed.generalize(&q, &QueryOptions::default()).unwrap().used
    );
}

/// A library whose goals are declared exact (`NoiseModel::Exact`) answers a training query with
/// that example's own goal and duration (to 0.01 deg and 1e-4 s), since its GPR interpolates.
#[test]
fn exact_noise_model_returns_the_training_goals() {
    let mut config = LibraryConfig::discrete(20);
    config.gp.noise = crate::regression::gpr::NoiseModel::Exact;
    let lib = reach_library(config);
    for e in lib.examples() {
        let answer = lib.generalize(&e.query, &QueryOptions::default()).unwrap();
        let dmp = discrete(&answer.policy);
        let last = e.trajectory.position(e.trajectory.len() - 1);
        for (g, y) in dmp.goal().iter().zip(last) {
            assert!(
                (g - y).abs() < 0.01_f64.to_radians(),
                "q = {:?}: {g} vs {y}",
                e.query
            );
        }
        assert!((dmp.tau() - e.trajectory.duration()).abs() < 1e-4);
    }
}

/// Two demonstrations at the same query (the second reaching 0.02 further on both DOFs) do not
/// break the library: LWR weighs both equally at that query, GPR treats them as repeated noisy
/// observations (its mean there lies between the two goals, its noise is fitted to their
/// scatter), automatic bandwidth selection still answers, and `Reject` refuses them.
#[test]
fn repeated_demonstrations_are_weighed_and_averaged() {
    let shifted = |q: f64| {
        let mut e = reach_example(q, 0.01);
        let dofs = e.trajectory.dofs();
        let times = e.trajectory.times().to_vec();
        let big_t = e.trajectory.duration();
        let (mut p, mut v, mut a) = (vec![], vec![], vec![]);
        for (j, &t) in times.iter().enumerate() {
            let (dp, dv, da) = minimum_jerk(0.0, 0.02, big_t, t);
            for d in 0..dofs {
                p.push(e.trajectory.position(j)[d] + dp);
                v.push(e.trajectory.velocity(j)[d] + dv);
                a.push(e.trajectory.acceleration(j)[d] + da);
            }
        }
        e.trajectory = Trajectory::new(times, dofs, p, v, a).unwrap();
        e
    };
    let mut examples: Vec<Example> = (0..9)
        .map(|k| reach_example(0.2 + 0.1 * k as f64, 0.01))
        .collect();
    examples.push(shifted(0.5));
    let config = LibraryConfig::discrete(20);
    let lib = TaskLibrary::new(examples.clone(), config.clone()).unwrap();
    let twin = 9;
    let original = 3; // q = 0.5
    let answer = lib.generalize(&[0.5], &QueryOptions::default()).unwrap();
    let weight = |k: usize| answer.used.iter().find(|u| u.0 == k).map(|u| u.1);
    assert_eq!(weight(original), Some(1.0));
    assert_eq!(weight(twin), Some(1.0));
    let goal = discrete(&answer.policy).goal().to_vec();
    for (d, g) in goal.iter().enumerate() {
        let lo = examples[original]
            .trajectory
            .position(examples[original].trajectory.len() - 1)[d];
        assert!(
            *g > lo && *g < lo + 0.02,
            "DOF {d}: {g} not between {lo} and {}",
            lo + 0.02
        );
    }
    // The scatter between the repeats (0.01 from their mean) is what the noise is fitted to.
    let noise = lib.gp().outputs()[0].noise_variance().sqrt();
    assert!(noise > 1e-3, "goal noise sd {noise}");
    let auto = TaskLibrary::new(examples.clone(), config.clone().with_auto_bandwidth()).unwrap();
    assert_eq!(
        auto.bandwidth_selection().method,
        BandwidthMethod::LeaveOneOut
    );
    let rejecting = LibraryConfig {
        repeated_queries: RepeatedQueries::Reject,
        ..config
    };
    assert!(matches!(
        TaskLibrary::new(examples, rejecting),
        Err(Error::DuplicateQuery {
            first: 3,
            second: 9
        })
    ));
}

/// Goals measured with noise: the reported goal variance is that of a new demonstration (the
/// latent variance plus the fitted noise), so at a training query the band is at least the
/// noise wide, while the latent variance alone is far smaller there; with the leave-one-out
/// calibration every variance is scaled by the GP's reported factor and the mean is unchanged.
#[test]
fn reported_goal_variance_includes_the_fitted_noise() {
    // Goals of DOF 0 off by +-0.01 alternately: scatter the smooth map cannot explain.
    let examples: Vec<Example> = (0..9)
        .map(|k| {
            let mut e = reach_example(0.2 + 0.1 * k as f64, 0.01);
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            let dofs = e.trajectory.dofs();
            let times = e.trajectory.times().to_vec();
            let (mut p, mut v, mut a) = (vec![], vec![], vec![]);
            for j in 0..times.len() {
                let s = minimum_jerk(0.0, 0.01 * sign, e.trajectory.duration(), times[j]);
                for d in 0..dofs {
                    let (dp, dv, da) = if d == 0 { s } else { (0.0, 0.0, 0.0) };
                    p.push(e.trajectory.position(j)[d] + dp);
                    v.push(e.trajectory.velocity(j)[d] + dv);
                    a.push(e.trajectory.acceleration(j)[d] + da);
                }
            }
            e.trajectory = Trajectory::new(times, dofs, p, v, a).unwrap();
            e
        })
        .collect();
    let lib = TaskLibrary::new(examples.clone(), LibraryConfig::discrete(20)).unwrap();
    let q = examples[4].query.clone();
    let answer = lib.generalize(&q, &QueryOptions::default()).unwrap();
    let gp = &lib.gp().outputs()[0];
    let noise = gp.noise_variance();
    let latent = gp.predict(&q).unwrap().variance;
    assert!(noise.sqrt() > 3e-3, "fitted noise sd {}", noise.sqrt());
    assert!(latent < noise, "latent {latent} vs noise {noise}");
    assert!(
        (answer.goal_variance[0] - (latent + noise + gp.jitter())).abs() <= 1e-12 * noise,
        "{} vs {latent} + {noise}",
        answer.goal_variance[0]
    );

    let mut config = LibraryConfig::discrete(20);
    config.gp.variance_calibration = crate::regression::gpr::VarianceCalibration::LeaveOneOut;
    let calibrated = TaskLibrary::new(examples, config).unwrap();
    let scaled = calibrated.generalize(&q, &QueryOptions::default()).unwrap();
    let scale = calibrated.gp().outputs()[0].variance_scale();
    assert!(
        scale.is_finite() && scale > 0.0 && scale != 1.0,
        "scale {scale}"
    );
    assert!(
        (scaled.goal_variance[0] - scale * answer.goal_variance[0]).abs() <= 1e-9 * scale * noise
    );
    assert_eq!(
        discrete(&scaled.policy).goal(),
        discrete(&answer.policy).goal()
    );
}
