//! The dmplab side of the peer comparison (`benches/compare/run.sh`).
//!
//! Each subcommand runs one workload in-process, warms up, then times `--reps` single
//! iterations with `std::time::Instant` around the call (inputs are prepared outside the timed
//! region, results go through `black_box`) and prints the median, plus the reproduction errors
//! or the agreement checks of that workload:
//!
//! - `fit`: `fit_discrete` on the 7-DOF, 1000-sample, 1 s minimum-jerk demonstration with
//!   analytic derivatives (`crates/dmp/benches/fixtures/min_jerk_demo.rs`, the input of
//!   `crates/dmp/benches/core.rs`), N = 50; also the same fit from positions only
//!   (`Trajectory::from_positions` + `fit_discrete`, the input the peers get). Errors: fit +
//!   1000-step rollout against the analytic movement.
//! - `rollout`: `rollout` of that DMP, 1000 steps of 1 ms, with Abm4 and Rk4 (`Stepper::new`,
//!   the steps and the 1001-sample output; the DMP clone is made outside the timing).
//! - `generalize`: one query (0.37, 0.04) on the 25-example, 500-sample, N = 30, 7-DOF library
//!   of `crates/dmp/benches/generalize.rs` (`crates/dmp/benches/fixtures/grid_library.rs`): the
//!   whole `TaskLibrary::generalize` with default options (own-goal targets, GPR means and
//!   variances), the same without variances, and
//!   `reference_weights` (eq 12 from the raw samples). `--export PATH` writes the examples,
//!   basis, kernel weights and the resulting weights as JSON for `numpy_lwr.py`.
//!
//! - `cartesian`: `fit_cartesian` on the 1000-sample, 1 s pose demonstration of
//!   `crates/dmp/benches/cartesian.rs` (`crates/dmp/benches/fixtures/pose_demo.rs`), N = 50,
//!   and `rollout_cartesian` of the result, 1000 steps of 1 ms with Abm4 and Rk4; errors of the
//!   rollout against the analytic pose path at its own time stamps, position (mm, Euclidean)
//!   and orientation (deg, the rotation angle between the quaternions). `--export PATH` writes
//!   the demonstration and the reference samples as JSON for `peers.py`. See `cartesian.rs`.
//!
//! Output is one JSON object on stdout with `--json`, a short text summary otherwise.

use std::hint::black_box;
use std::time::{Duration, Instant};

use dmp::minimum_jerk;
use dmp::{
    DiscreteDmp, Gains, Integrator, LibraryConfig, Policy, Primitive, QueryOptions, Rollout,
    StartState, TaskLibrary, Trajectory, fit_discrete, rollout,
};
use serde_json::{Value, json};

// The inputs are the bench fixtures of crates/dmp, included from there so that both sides time
// the same data: the demonstration of `core.rs` and the library of `generalize.rs`. Each file
// has a few constants this program does not read.
#[allow(dead_code)]
#[path = "../../../../crates/dmp/benches/fixtures/grid_library.rs"]
mod grid_library;
#[allow(dead_code)]
#[path = "../../../../crates/dmp/benches/fixtures/min_jerk_demo.rs"]
mod min_jerk_demo;
#[allow(dead_code)]
#[path = "../../../../crates/dmp/benches/fixtures/pose_demo.rs"]
mod pose_demo;

mod cartesian;

use grid_library::{N_BASIS as LIB_N, QUERY, discrete_examples};
use min_jerk_demo::{DOFS, demonstration, goal, start};

const N_BASIS: usize = 50;
const STEPS: usize = 1000;
const DT: f64 = 0.001;

fn main() {
    if let Err(e) = run(std::env::args().skip(1).collect()) {
        eprintln!("dmplab-compare: {e}");
        eprintln!(
            "usage: dmplab-compare fit|rollout|generalize|cartesian [--reps R] [--json] [--export PATH]"
        );
        std::process::exit(2);
    }
}

struct Args {
    command: String,
    reps: Option<usize>,
    json: bool,
    export: Option<String>,
}

fn parse(args: Vec<String>) -> Result<Args, String> {
    let mut it = args.into_iter();
    let command = it.next().ok_or("missing command")?;
    let mut out = Args {
        command,
        reps: None,
        json: false,
        export: None,
    };
    while let Some(a) = it.next() {
        match a.as_str() {
            "--reps" => {
                let v = it.next().ok_or("--reps needs a value")?;
                let r: usize = v.parse().map_err(|_| format!("bad --reps {v}"))?;
                if r == 0 {
                    return Err("--reps must be at least 1".into());
                }
                out.reps = Some(r);
            }
            "--json" => out.json = true,
            "--export" => out.export = Some(it.next().ok_or("--export needs a path")?),
            other => return Err(format!("unknown argument {other}")),
        }
    }
    Ok(out)
}

fn run(args: Vec<String>) -> Result<(), String> {
    let args = parse(args)?;
    let value = match args.command.as_str() {
        "fit" => fit_workload(args.reps.unwrap_or(300)),
        "rollout" => rollout_workload(args.reps.unwrap_or(300)),
        "generalize" => generalize_workload(args.reps.unwrap_or(3000), args.export.as_deref())?,
        "cartesian" => cartesian::workload(args.reps.unwrap_or(300), args.export.as_deref())?,
        other => return Err(format!("unknown command {other}")),
    };
    if args.json {
        println!("{value}");
    } else {
        println!(
            "{}",
            serde_json::to_string_pretty(&value).map_err(|e| e.to_string())?
        );
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Timing

/// Summary of per-iteration times, in seconds.
#[derive(Debug, Clone, PartialEq)]
struct Timing {
    median: f64,
    min: f64,
    p10: f64,
    p90: f64,
    mean: f64,
    reps: usize,
}

impl Timing {
    fn from_samples(mut s: Vec<f64>) -> Self {
        assert!(!s.is_empty(), "at least one timed iteration");
        s.sort_by(f64::total_cmp);
        let q = |p: f64| s[((s.len() - 1) as f64 * p).round() as usize];
        Self {
            median: median_sorted(&s),
            min: s[0],
            p10: q(0.1),
            p90: q(0.9),
            mean: s.iter().sum::<f64>() / s.len() as f64,
            reps: s.len(),
        }
    }

    fn json(&self) -> Value {
        json!({
            "median_s": self.median,
            "min_s": self.min,
            "p10_s": self.p10,
            "p90_s": self.p90,
            "mean_s": self.mean,
            "reps": self.reps,
        })
    }
}

fn median_sorted(s: &[f64]) -> f64 {
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// Warm-up: at least 20 calls and at least 0.2 s.
fn warm_up<T>(f: &mut impl FnMut() -> T) {
    let start = Instant::now();
    let mut n = 0;
    while n < 20 || start.elapsed() < Duration::from_millis(200) {
        black_box(f());
        n += 1;
    }
}

/// Times `reps` single calls of `f` after a warm-up.
fn time_calls<T>(reps: usize, mut f: impl FnMut() -> T) -> Timing {
    warm_up(&mut f);
    let mut samples = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t = Instant::now();
        let out = f();
        samples.push(t.elapsed().as_secs_f64());
        drop(black_box(out));
    }
    Timing::from_samples(samples)
}

/// Times `reps` calls of `f` on inputs made by `make` outside the timed region (in batches, so
/// the inputs stay few and hot).
fn time_with_inputs<I, T>(
    reps: usize,
    mut make: impl FnMut() -> I,
    mut f: impl FnMut(I) -> T,
) -> Timing {
    warm_up(&mut || f(make()));
    const BATCH: usize = 16;
    let mut samples = Vec::with_capacity(reps);
    while samples.len() < reps {
        let inputs: Vec<I> = (0..BATCH.min(reps - samples.len()))
            .map(|_| make())
            .collect();
        for input in inputs {
            let input = black_box(input);
            let t = Instant::now();
            let out = f(input);
            samples.push(t.elapsed().as_secs_f64());
            drop(black_box(out));
        }
    }
    Timing::from_samples(samples)
}

// ---------------------------------------------------------------------------------------------
// Workloads 1-3: fit, rollout, reproduction error

fn fitted(demo: &Trajectory) -> DiscreteDmp {
    fit_discrete(demo, N_BASIS, Gains::default()).expect("the demonstration fits")
}

fn positions_only(demo: &Trajectory) -> Trajectory {
    Trajectory::from_positions(demo.times().to_vec(), DOFS, demo.positions().to_vec())
        .expect("valid positions")
}

/// Per-joint absolute position error of a rollout against the analytic minimum-jerk movement at
/// the rollout's own time stamps: (mean over samples and DOFs, max), rad.
fn reproduction_error(out: &Rollout) -> (f64, f64) {
    let (y0, g) = (start(), goal());
    let (mut sum, mut max, mut count) = (0.0, 0.0f64, 0usize);
    for j in 0..out.len() {
        let t = out.times[j];
        for d in 0..DOFS {
            let e = (out.position(j)[d] - minimum_jerk(y0[d], g[d], 1.0, t).0).abs();
            sum += e;
            max = max.max(e);
            count += 1;
        }
    }
    (sum / count as f64, max)
}

fn error_json(dmp: &DiscreteDmp, integrator: Integrator) -> Value {
    let out = rollout(
        dmp.clone(),
        integrator,
        DT,
        STEPS,
        &StartState::at_rest(&start()),
    )
    .expect("rollout");
    let (mean, max) = reproduction_error(&out);
    json!({
        "mean_rad": mean,
        "max_rad": max,
        "samples": out.len(),
        "t_first": out.times[0],
        "t_last": out.times[out.len() - 1],
    })
}

fn errors_json(demo: &Trajectory) -> Value {
    let dmp = fitted(demo);
    let from_pos = fitted(&positions_only(demo));
    json!({
        "abm4": error_json(&dmp, Integrator::Abm4),
        "rk4": error_json(&dmp, Integrator::Rk4),
        "positions_only_abm4": error_json(&from_pos, Integrator::Abm4),
        "positions_only_rk4": error_json(&from_pos, Integrator::Rk4),
    })
}

fn fit_workload(reps: usize) -> Value {
    let demo = demonstration();
    let analytic = time_calls(reps, || {
        fit_discrete(black_box(&demo), N_BASIS, Gains::default()).unwrap()
    });
    let times = demo.times().to_vec();
    let positions = demo.positions().to_vec();
    let from_positions = time_with_inputs(
        reps,
        || (times.clone(), positions.clone()),
        |(t, p)| {
            let traj = Trajectory::from_positions(t, DOFS, p).unwrap();
            fit_discrete(&traj, N_BASIS, Gains::default()).unwrap()
        },
    );
    json!({
        "workload": "fit",
        "what": "fit_discrete, 7 DOF, 1000 samples over 1 s, N = 50, default gains (alpha_z 12, beta_z 3, alpha_x 2)",
        "analytic": analytic.json(),
        "positions_only": from_positions.json(),
        "errors": errors_json(&demo),
    })
}

fn rollout_workload(reps: usize) -> Value {
    let demo = demonstration();
    let dmp = fitted(&demo);
    let y0 = StartState::at_rest(&start());
    let mut timings = serde_json::Map::new();
    for (name, integrator) in [("abm4", Integrator::Abm4), ("rk4", Integrator::Rk4)] {
        let t = time_with_inputs(
            reps,
            || dmp.clone(),
            |d| rollout(d, integrator, DT, STEPS, &y0).unwrap(),
        );
        timings.insert(name.into(), t.json());
    }
    json!({
        "workload": "rollout",
        "what": "rollout, 1000 steps of 1 ms from rest at y0, 1001 output samples",
        "timings": timings,
        "errors": errors_json(&demo),
    })
}

// ---------------------------------------------------------------------------------------------
// Workload 4: generalization (the library of crates/dmp/benches/generalize.rs)

fn max_rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let d = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    d / a.iter().map(|x| x.abs()).fold(0.0, f64::max)
}

fn generalize_workload(reps: usize, export: Option<&str>) -> Result<Value, String> {
    let lib = TaskLibrary::new(discrete_examples(), LibraryConfig::discrete(LIB_N))
        .map_err(|e| e.to_string())?;
    let default_opts = QueryOptions::default();
    let means_only = QueryOptions {
        variance: false,
        ..QueryOptions::default()
    };
    let with_variance = time_calls(reps, || {
        lib.generalize(black_box(&QUERY), &default_opts).unwrap()
    });
    let without_variance = time_calls(reps, || {
        lib.generalize(black_box(&QUERY), &means_only).unwrap()
    });
    let reference = time_calls((reps / 20).max(20), || {
        lib.reference_weights(black_box(&QUERY), &default_opts)
            .unwrap()
    });

    let answer = lib
        .generalize(&QUERY, &default_opts)
        .map_err(|e| e.to_string())?;
    let Policy::Discrete(dmp) = &answer.policy else {
        return Err("a discrete library answers with a discrete policy".into());
    };
    let reference_w = lib
        .reference_weights(&QUERY, &default_opts)
        .map_err(|e| e.to_string())?;
    let weights = dmp.weights().as_slice();
    let agreement = max_rel_diff(weights, reference_w.as_slice());

    if let Some(path) = export {
        let gains = lib.config().gains;
        let examples: Vec<Value> = lib
            .examples()
            .iter()
            .map(|e| {
                json!({
                    "query": e.query,
                    "times": e.trajectory.times(),
                    "positions": e.trajectory.positions(),
                    "velocities": e.trajectory.velocities(),
                    "accelerations": e.trajectory.accelerations(),
                })
            })
            .collect();
        let doc = json!({
            "layout": "trajectories sample-major (index j * dofs + d); weights DOF-major (index d * n_basis + i)",
            "goal_reading": "own-goal: f_k of eq (4) with example k's own g_k = y_k(t_T), tau_k = t_T - t_1, phase exp(-alpha_x (t - t_1) / tau_k)",
            "dofs": grid_library::DOFS,
            "n_basis": LIB_N,
            "gains": {"alpha_z": gains.alpha_z, "beta_z": gains.beta_z, "alpha_x": gains.alpha_x},
            "bandwidth": lib.config().bandwidth,
            "metric_scales": lib.metric().scales(),
            "basis": {"centers": dmp.basis().centers(), "widths": dmp.basis().widths()},
            "query": QUERY,
            "examples": examples,
            "kernel_weights": answer.used.iter().map(|&(k, w)| json!([k, w])).collect::<Vec<_>>(),
            "generalized_goal": dmp.goal(),
            "generalized_tau": dmp.tau(),
            "weights": weights,
            "reference_weights": reference_w.as_slice(),
        });
        std::fs::write(path, doc.to_string()).map_err(|e| format!("{path}: {e}"))?;
    }

    Ok(json!({
        "workload": "generalize",
        "what": "TaskLibrary::generalize, 25 examples x 500 samples, N = 30, 7 DOF, query (0.37, 0.04), own-goal targets",
        "query_with_variance": with_variance.json(),
        "query_means_only": without_variance.json(),
        "reference_weights": reference.json(),
        "examples_used": answer.used.len(),
        "inside_hull": answer.inside_hull,
        "weights_vs_reference_max_rel": agreement,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_quantiles() {
        let t = Timing::from_samples(vec![5.0, 1.0, 3.0, 2.0, 4.0]);
        assert_eq!((t.median, t.min, t.reps), (3.0, 1.0, 5));
        assert_eq!(Timing::from_samples(vec![4.0, 1.0, 2.0, 3.0]).median, 2.5);
    }

    #[test]
    fn arguments() {
        let a = parse(vec![
            "fit".into(),
            "--reps".into(),
            "7".into(),
            "--json".into(),
        ])
        .unwrap();
        assert_eq!((a.command.as_str(), a.reps, a.json), ("fit", Some(7), true));
        assert!(parse(vec!["fit".into(), "--reps".into(), "0".into()]).is_err());
        assert!(parse(vec!["fit".into(), "--bogus".into()]).is_err());
    }

    #[test]
    fn the_fit_reproduces_the_demonstration() {
        let demo = demonstration();
        let dmp = fitted(&demo);
        let out = rollout(
            dmp,
            Integrator::Abm4,
            DT,
            STEPS,
            &StartState::at_rest(&start()),
        )
        .unwrap();
        let (mean, max) = reproduction_error(&out);
        assert!(mean < 1e-5 && max < 1e-4, "mean {mean:e}, max {max:e}");
    }
}
