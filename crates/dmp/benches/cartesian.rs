//! Cartesian DMPs: the one-shot fit of a pose demonstration and whole rollouts.
//!
//! The demonstration is a 1000-sample, 1 s pose path with analytic derivatives: a minimum-jerk
//! move of 0.36 m with a sideways bump, and a 130 degree minimum-jerk turn about a fixed axis
//! composed with a tilt about another that comes back, fitted with N = 50 (position by eqs 3-6,
//! orientation by the quaternion form of eq 4). Rollouts integrate 1000 steps of 1 ms with each
//! integrator on the manifold; the servo step moves a filtered goal target at every tick.
//!
//! Run with `cargo bench -p dmp --bench cartesian`.

use divan::counter::ItemsCount;
use divan::{AllocProfiler, Bencher, black_box};
use dmp::cartesian::{GoalFilter, rollout_cartesian};
use dmp::{CartesianDmp, CartesianStepper, Gains, Integrator, UnitQuaternion, fit_cartesian};

// The demonstration, shared with the peer comparison (benches/compare/dmplab-compare).
#[path = "fixtures/pose_demo.rs"]
mod pose_demo;
use pose_demo::{demonstration, start};

#[global_allocator]
static ALLOC: AllocProfiler = AllocProfiler::system();

fn main() {
    divan::main();
}

const N_BASIS: usize = 50;
const STEPS: usize = 1000;
const DT: f64 = 0.001;
const INTEGRATORS: [Integrator; 3] = [Integrator::Abm4, Integrator::Rk4, Integrator::Euler];

fn fitted() -> CartesianDmp {
    fit_cartesian(&demonstration(), N_BASIS, Gains::default()).expect("the demonstration fits")
}

/// Eqs (3)-(6) for the position and the quaternion targets for the orientation, each a banded
/// least-squares solve over the 1000 samples.
#[divan::bench]
fn fit_cartesian_1000_samples_n50(bencher: Bencher) {
    let demo = demonstration();
    bencher.bench(|| fit_cartesian(black_box(&demo), N_BASIS, Gains::default()).unwrap());
}

/// 1000 steps of 1 ms from rest, all samples collected.
#[divan::bench(args = INTEGRATORS)]
fn rollout_1000_steps(bencher: Bencher, integrator: Integrator) {
    let dmp = fitted();
    bencher.counter(ItemsCount::new(STEPS)).bench(|| {
        rollout_cartesian(black_box(dmp.clone()), integrator, DT, STEPS, &start()).unwrap()
    });
}

/// One servo tick with a filtered goal target moved at every tick.
#[divan::bench(args = INTEGRATORS)]
fn servo_step_with_filtered_goal(bencher: Bencher, integrator: Integrator) {
    let mut s = CartesianStepper::new(fitted(), integrator, DT, &start()).unwrap();
    s.set_goal_filter(Some(GoalFilter::new(5.0).unwrap()));
    let goal = s.goal_orientation();
    let mut k = 0u64;
    bencher.bench_local(|| {
        k += 1;
        let wobble =
            UnitQuaternion::from_rotation_vector([0.0, 0.0, 0.02 * (k as f64 * 1e-3).sin()]);
        s.set_goal_target([0.7, 0.2, 0.5], wobble * goal).unwrap();
        s.step();
        black_box(s.orientation());
    });
}
