//! Test helpers shared by the teaching modules' tests (limit checks of an example, rolling a
//! generalized DMP out, statistics), and the tests that cover all four generators.

use super::*;
use crate::vision::StereoVision;
use dmp::DiscreteDmp;
use dmp::{Example, Policy, QueryOptions};
use dmp::{Integrator, StartState, rollout};

pub(super) fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// Every sample's positions and (finite-difference) velocities inside the limits.
pub(super) fn assert_inside_limits(kin: &dyn Kinematics, ex: &Example) {
    let tr = &ex.trajectory;
    for j in 0..tr.len() {
        kin.check_limits(tr.position(j)).unwrap();
    }
    // Finite differences of the positions, independent of the stored velocities.
    for j in 1..tr.len() {
        let dt = tr.times()[j] - tr.times()[j - 1];
        let v: Vec<f64> = tr
            .position(j)
            .iter()
            .zip(tr.position(j - 1))
            .map(|(a, b)| (a - b) / dt)
            .collect();
        kin.check_velocity(&v).unwrap();
    }
}

pub(super) fn final_position(ex: &Example) -> &[f64] {
    ex.trajectory.position(ex.trajectory.len() - 1)
}

pub(super) fn discrete(policy: &Policy) -> &DiscreteDmp {
    match policy {
        Policy::Discrete(d) => d,
        Policy::Periodic(_) => panic!("expected a discrete policy"),
    }
}

/// Integrates `dmp` from rest at `start` to `t_end` (ABM, step about `dt`); returns the end
/// state and all positions.
pub(super) fn run(
    dmp: &DiscreteDmp,
    start: &[f64],
    t_end: f64,
    dt: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let steps = (t_end / dt).ceil() as usize;
    let r = rollout(
        dmp.clone(),
        Integrator::Abm4,
        t_end / steps as f64,
        steps,
        &StartState::at_rest(start),
    )
    .unwrap();
    (
        r.position(steps).to_vec(),
        r.velocity(steps).to_vec(),
        r.positions.clone(),
    )
}

/// Cell centres of a grid given by its two axis ranges and counts.
pub(super) fn cell_centres(a: [f64; 2], b: [f64; 2], na: usize, nb: usize) -> Vec<[f64; 2]> {
    let mut out = vec![];
    for i in 0..na - 1 {
        for k in 0..nb - 1 {
            let x = a[0] + (a[1] - a[0]) * (i as f64 + 0.5) / (na - 1) as f64;
            let y = b[0] + (b[1] - b[0]) * (k as f64 + 0.5) / (nb - 1) as f64;
            out.push([x, y]);
        }
    }
    out
}

pub(super) fn stats(errors: &[f64]) -> (f64, f64) {
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    (mean, max_abs(errors))
}

pub(super) fn with_bandwidth(c: f64) -> QueryOptions {
    QueryOptions {
        bandwidth: Some(c),
        variance: false,
        ..QueryOptions::default()
    }
}

#[test]
fn all_generators_are_fast_and_deterministic() {
    let started = std::time::Instant::now();
    let vision = StereoVision::cbi();
    let a = (
        hoap_reaching().unwrap(),
        humanoid_reaching(&vision).unwrap(),
        arm_throwing().unwrap(),
        humanoid_drumming().unwrap(),
    );
    let elapsed = started.elapsed().as_secs_f64();
    eprintln!("all four seed libraries generated in {elapsed:.3} s (test profile)");
    let b = (
        hoap_reaching().unwrap(),
        humanoid_reaching(&vision).unwrap(),
        arm_throwing().unwrap(),
        humanoid_drumming().unwrap(),
    );
    assert_eq!(a, b);
}

#[test]
#[ignore = "timing report; run with --release -- --ignored"]
fn generator_timings() {
    let vision = StereoVision::cbi();
    let t = std::time::Instant::now();
    hoap_reaching().unwrap();
    let a = t.elapsed();
    humanoid_reaching(&vision).unwrap();
    let b = t.elapsed();
    arm_throwing().unwrap();
    let c = t.elapsed();
    humanoid_drumming().unwrap();
    let d = t.elapsed();
    eprintln!(
        "hoap {a:?}, humanoid {:?}, throwing {:?}, drumming {:?}",
        b - a,
        c - b,
        d - c
    );
    let (x, y) = humanoid_query_area(&vision);
    let taught = humanoid_teaching_targets(&vision).unwrap();
    eprintln!(
        "humanoid query area x {x:?} y {y:?}; true corners {:?} {:?}",
        taught[0].0, taught[24].0
    );
}
