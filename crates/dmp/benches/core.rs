//! The DMP core: one-shot fit, whole rollouts and the servo-tick stepper.
//!
//! The demonstration is the one of the core tests (`fixtures/min_jerk_demo.rs`, which the peer
//! comparison in benches/compare times too): a 7-DOF minimum-jerk movement, 1000 samples over
//! 1 s with analytic velocities and accelerations, fitted with N = 50 (eqs 3-6). Rollouts
//! integrate that DMP on the sample grid (999 steps of 1/999 s would be the test; here exactly
//! 1000 steps of 1 ms) with each integrator. The servo step moves the goal at every tick, as
//! Section III-C does from vision. A counting allocator shows what allocates.
//!
//! Run with `cargo bench -p dmp --bench core`.

use divan::counter::ItemsCount;
use divan::{AllocProfiler, Bencher, black_box};
use dmp::{DiscreteDmp, Gains, Integrator, StartState, Stepper, fit_discrete, rollout};

#[global_allocator]
static ALLOC: AllocProfiler = AllocProfiler::system();

fn main() {
    divan::main();
}

#[path = "fixtures/min_jerk_demo.rs"]
mod min_jerk_demo;
use min_jerk_demo::{DOFS, SAMPLES, demonstration, goal, start};

const N_BASIS: usize = 50;
const STEPS: usize = 1000;
const DT: f64 = 0.001;
const INTEGRATORS: [Integrator; 3] = [Integrator::Abm4, Integrator::Rk4, Integrator::Euler];

fn fitted() -> DiscreteDmp {
    fit_discrete(&demonstration(), N_BASIS, Gains::default()).expect("the demonstration fits")
}

/// Eqs (3)-(6): targets of eq (4), sparse rows of eq (6) into the normal equations, Cholesky.
#[divan::bench]
fn fit_discrete_7dof_1000_samples_n50(bencher: Bencher) {
    let demo = demonstration();
    bencher.bench(|| fit_discrete(black_box(&demo), N_BASIS, Gains::default()).unwrap());
}

/// `rollout`: `Stepper::new`, 1000 steps and the five output vectors (1001 samples).
#[divan::bench(args = INTEGRATORS)]
fn rollout_7dof_1000_steps(bencher: Bencher, integrator: Integrator) {
    let dmp = fitted();
    let y0 = StartState::at_rest(&start());
    bencher
        .counter(ItemsCount::new(STEPS))
        .with_inputs(|| dmp.clone())
        .bench_local_values(|dmp| rollout(dmp, integrator, DT, STEPS, black_box(&y0)).unwrap());
}

/// A control loop: 1000 `Stepper::step` calls on a stepper built outside the timing.
#[divan::bench(args = INTEGRATORS)]
fn stepper_loop_7dof_1000_steps(bencher: Bencher, integrator: Integrator) {
    let stepper = Stepper::new(fitted(), integrator, DT, &StartState::at_rest(&start())).unwrap();
    bencher
        .counter(ItemsCount::new(STEPS))
        .with_inputs(|| stepper.clone())
        .bench_local_values(|mut s| {
            for _ in 0..STEPS {
                s.step();
            }
            black_box(s.position()[0]);
            s
        });
}

/// A goal that moves at every tick (Section III-C: the target tracked by vision).
fn moving_goals() -> Vec<[f64; DOFS]> {
    let g = goal();
    (0..STEPS)
        .map(|k| {
            let t = k as f64 * DT;
            std::array::from_fn(|d| g[d] + 0.02 * (3.0 * t + d as f64).sin())
        })
        .collect()
}

/// The agent's servo tick, 1000 times in a row on a hot stepper: `set_goal` then `step`.
/// Divide the time by 1000 for one tick (the throughput column gives ticks per second).
#[divan::bench(args = INTEGRATORS)]
fn servo_loop_set_goal_step_7dof_1000_ticks(bencher: Bencher, integrator: Integrator) {
    let stepper = Stepper::new(fitted(), integrator, DT, &StartState::at_rest(&start())).unwrap();
    let goals = moving_goals();
    bencher
        .counter(ItemsCount::new(STEPS))
        .with_inputs(|| stepper.clone())
        .bench_local_values(|mut s| {
            for g in &goals {
                s.set_goal(black_box(g)).unwrap();
                s.step();
            }
            black_box(s.position()[0]);
            s
        });
}

/// One servo tick, `set_goal` + `Stepper::step`, timed singly. The inputs are snapshots of the
/// stepper at every tick of the movement (ABM history full after the first three), so the
/// phase and the active basis functions sweep the whole movement.
#[divan::bench(args = INTEGRATORS)]
fn servo_tick_set_goal_step_7dof(bencher: Bencher, integrator: Integrator) {
    let goals = moving_goals();
    let mut s = Stepper::new(fitted(), integrator, DT, &StartState::at_rest(&start())).unwrap();
    let mut snapshots = Vec::with_capacity(STEPS);
    for g in &goals {
        snapshots.push(s.clone());
        s.set_goal(g).unwrap();
        s.step();
    }
    let mut next = 0;
    bencher
        .with_inputs(|| {
            let k = next;
            next = (next + 1) % STEPS;
            (snapshots[k].clone(), goals[k])
        })
        .bench_local_refs(|(s, g)| {
            s.set_goal(black_box(g)).unwrap();
            s.step();
        });
}

/// The phases a 1 s movement sweeps, sampled at 1 kHz: `x_k = exp(-alpha_x k / 1000)`.
fn phases() -> Vec<f64> {
    let alpha_x = Gains::default().alpha_x;
    (0..STEPS)
        .map(|k| (-alpha_x * k as f64 / STEPS as f64).exp())
        .collect()
}

/// Components of a step, to see what dominates it. `DiscreteBasis::active_row` at N = 50 (the
/// exponentials of eq 6), cycling through the phases of the movement.
#[divan::bench(sample_size = 1000)]
fn component_active_row_n50(bencher: Bencher) {
    let dmp = fitted();
    let basis = dmp.basis().clone();
    let xs = phases();
    let mut row = vec![0.0; N_BASIS];
    let mut k = 0;
    bencher.bench_local(|| {
        let r = basis.active_row(black_box(xs[k]), &mut row);
        k = (k + 1) % STEPS;
        black_box(r)
    });
}

/// `Primitive::forcing` of the 7-DOF DMP (eq 23): one `active_row` plus 7 dot products.
#[divan::bench(sample_size = 1000)]
fn component_forcing_7dof_n50(bencher: Bencher) {
    use dmp::Primitive;
    let dmp = fitted();
    let xs = phases();
    let mut scratch = vec![0.0; N_BASIS];
    let mut out = [0.0; DOFS];
    let mut k = 0;
    bencher.bench_local(|| {
        dmp.forcing(black_box(xs[k]), &mut scratch, &mut out);
        k = (k + 1) % STEPS;
        black_box(out[0])
    });
}

/// `Primitive::forcing_near`, what the stepper calls: the same forcing term, with the nearest
/// basis centre found from the previous phase's instead of by a search over all 50.
#[divan::bench(sample_size = 1000)]
fn component_forcing_near_7dof_n50(bencher: Bencher) {
    use dmp::Primitive;
    let dmp = fitted();
    let xs = phases();
    let mut scratch = vec![0.0; N_BASIS];
    let mut out = [0.0; DOFS];
    let (mut k, mut hint) = (0, 0);
    bencher.bench_local(|| {
        dmp.forcing_near(black_box(xs[k]), &mut hint, &mut scratch, &mut out);
        k = (k + 1) % STEPS;
        black_box(out[0])
    });
}

/// `Primitive::advance_phase`: one `exp(-alpha_x dt / tau)` per call.
#[divan::bench(sample_size = 1000)]
fn component_advance_phase(bencher: Bencher) {
    use dmp::Primitive;
    let dmp = fitted();
    let xs = phases();
    let mut k = 0;
    bencher.bench_local(|| {
        let x = dmp.advance_phase(black_box(xs[k]), black_box(DT), black_box(1.0));
        k = (k + 1) % STEPS;
        x
    });
}

/// How many of the 50 basis functions a row touches (printed once, outside the timings).
#[divan::bench(sample_count = 1, sample_size = 1)]
fn zz_active_row_width() {
    let dmp = fitted();
    let mut row = vec![0.0; N_BASIS];
    let widths: Vec<usize> = phases()
        .iter()
        .map(|&x| dmp.basis().active_row(x, &mut row).len())
        .collect();
    let mean = widths.iter().sum::<usize>() as f64 / widths.len() as f64;
    let (lo, hi) = (
        widths.iter().min().copied().unwrap_or(0),
        widths.iter().max().copied().unwrap_or(0),
    );
    eprintln!(
        "active_row over the movement: mean {mean:.2}, min {lo}, max {hi} of {N_BASIS} basis functions"
    );
}

/// The reproduction error of the fitted demonstration, rolled out on its own sample grid (999
/// steps of 1/999 s, as `dmplab repro one-shot` and the core test do): mean and max joint error over the
/// 7 DOFs and 1000 samples (printed once, outside the timings).
#[divan::bench(sample_count = 1, sample_size = 1)]
fn zz_reproduction_error() {
    let demo = demonstration();
    let dmp = fitted();
    for integrator in INTEGRATORS {
        let out = rollout(
            dmp.clone(),
            integrator,
            1.0 / (SAMPLES - 1) as f64,
            SAMPLES - 1,
            &StartState::at_rest(&start()),
        )
        .unwrap();
        let (mut sum, mut max) = (0.0, 0.0f64);
        for j in 0..demo.len() {
            for d in 0..DOFS {
                let e = (out.position(j)[d] - demo.position(j)[d]).abs();
                sum += e;
                max = max.max(e);
            }
        }
        let mean = sum / (DOFS * demo.len()) as f64;
        eprintln!(
            "reproduction, {integrator:?}: mean joint error {mean:.4e} rad, max {max:.4e} rad"
        );
    }
}
