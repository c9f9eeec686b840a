//! CB-i drumming (Section III-G, Figs. 15-17): ten periodic examples of the 7-DOF arm
//! ([`CbiArm`]) alternately hitting a drum and a cymbal; query = the cymbal's height.

use super::{check_trajectory, ik_path, periodic_ik};
use crate::error::Result;
use crate::ik::{self, IkOptions};
use crate::kinematics::Kinematics;
use crate::models::CbiArm;
use dmp::Trajectory;
use dmp::{Example, PeriodicTiming};
use nalgebra::Vector3;
use std::f64::consts::PI;

/// The ten cymbal heights of Section III-G (m): -0.177, -0.149, -0.091, -0.068, -0.049, -0.020,
/// 0.017, 0.054, 0.079, 0.117 (the paper prints "-0.049 - 0.020"; we read -0.049, -0.020 to get
/// ten). Heights are in the paper's drumming frame, see [`DRUM_FRAME_Z`].
pub const CYMBAL_HEIGHTS: [f64; 10] = [
    -0.177, -0.149, -0.091, -0.068, -0.049, -0.020, 0.017, 0.054, 0.079, 0.117,
];
/// The drum's height in the same frame (Section III-G: -0.162 m).
pub const DRUM_HEIGHT: f64 = -0.162;
/// The drumming frame's origin height in CB-i's base frame (our choice): the paper's heights
/// are measured from 0.15 m below the shoulders, which puts the drum 0.31 m below them and the
/// cymbals between 0.33 and 0.03 m below them.
pub const DRUM_FRAME_Z: f64 = -0.15;
/// Where the hand hits the drum, `(x, y)` in the base frame (m).
pub const DRUM_XY: [f64; 2] = [0.38, -0.18];
/// Where the hand hits the cymbal, `(x, y)` (m): to the right of the drum.
pub const CYMBAL_XY: [f64; 2] = [0.38, -0.42];
/// Height of each stroke's arc above the higher of drum and cymbal (m).
pub const STROKE_LIFT: f64 = 0.10;
/// Samples per second of the drumming examples (the paper recorded at 100 Hz).
pub const DRUM_TEACH_HZ: f64 = 100.0;
/// Periods per drumming example.
pub const DRUM_PERIODS: usize = 3;
/// CB-i's drumming rest posture (resolves the redundancy).
pub const DRUM_REST: [f64; 7] = [0.9, -0.1, 0.3, -1.2, 0.0, 0.0, 0.0];

/// The drumming frequency for a cymbal at `height` (Hz): `1.2 - 0.6 (height + 0.177)`, from
/// 1.2 Hz at the lowest to about 1.02 Hz at the highest cymbal (a longer stroke is slower).
pub fn drumming_frequency(height: f64) -> f64 {
    1.2 - 0.6 * (height - CYMBAL_HEIGHTS[0])
}

/// The hand's drumming path at phase `phi` for a cymbal at `height` (paper frame): the drum is
/// hit at `phi = 0` and the cymbal at `phi = pi`, each at the bottom of a downward stroke:
///
/// `p(phi) = drum + (cymbal - drum) (1 - cos phi) / 2 + lift sin^2(phi) z`,
///
/// with `lift = STROKE_LIFT + sqrt(dz^2 + 0.03^2) / 2` for the height difference `dz` between
/// cymbal and drum, so that between the hits the hand rises about [`STROKE_LIFT`] above the
/// higher instrument (a smooth function of the height: no kink where the cymbal passes the
/// drum).
pub fn drumming_hand_path(height: f64, phi: f64) -> Vector3<f64> {
    let drum = Vector3::new(DRUM_XY[0], DRUM_XY[1], DRUM_FRAME_Z + DRUM_HEIGHT);
    let cymbal = Vector3::new(CYMBAL_XY[0], CYMBAL_XY[1], DRUM_FRAME_Z + height);
    let dz = height - DRUM_HEIGHT;
    let lift = STROKE_LIFT + 0.5 * dz.hypot(0.03);
    let mut p = drum + (cymbal - drum) * (0.5 * (1.0 - phi.cos()));
    p.z += lift * phi.sin().powi(2);
    p
}

/// One drumming example for a cymbal at `height`: [`DRUM_PERIODS`] whole periods of
/// [`drumming_hand_path`] at [`drumming_frequency`], sampled about [`DRUM_TEACH_HZ`] (a whole
/// number of samples per period, the period's end not repeated), 7 joints by IK with the
/// redundancy resolved towards [`DRUM_REST`] (so the joint path is exactly periodic).
/// Velocities and accelerations by 4th-order periodic central differences. Query `[height]`,
/// `periodic = Some(omega = 2 pi f, phase_offset = 0)`: sample j has phase `omega t_j`.
pub fn drumming_example(height: f64) -> Result<Example> {
    let kin = CbiArm::new();
    let f = drumming_frequency(height);
    let per = (DRUM_TEACH_HZ / f).round() as usize;
    let omega = 2.0 * PI * f;
    let h = 1.0 / (f * per as f64);
    let opts = periodic_ik(&DRUM_REST);
    // One period, solved point by point; the first from the rest posture.
    let points: Vec<Vector3<f64>> = (0..per)
        .map(|j| drumming_hand_path(height, 2.0 * PI * j as f64 / per as f64))
        .collect();
    let first = ik::solve(
        &kin,
        &points[0],
        &DRUM_REST,
        &IkOptions {
            max_iterations: 5000,
            ..opts.clone()
        },
    )?;
    let one = ik_path(&kin, &first, &points, &opts)?;
    let d = kin.dof();
    let at = |j: isize, dof: usize| one[(j.rem_euclid(per as isize) as usize) * d + dof];
    let n = per * DRUM_PERIODS;
    let (mut p, mut v, mut a) = (
        Vec::with_capacity(n * d),
        Vec::with_capacity(n * d),
        Vec::with_capacity(n * d),
    );
    for j in 0..n as isize {
        for dof in 0..d {
            let (m2, m1, c, p1, p2) = (
                at(j - 2, dof),
                at(j - 1, dof),
                at(j, dof),
                at(j + 1, dof),
                at(j + 2, dof),
            );
            p.push(c);
            v.push((m2 - 8.0 * m1 + 8.0 * p1 - p2) / (12.0 * h));
            a.push((-m2 + 16.0 * m1 - 30.0 * c + 16.0 * p1 - p2) / (12.0 * h * h));
        }
    }
    let times: Vec<f64> = (0..n).map(|j| j as f64 * h).collect();
    let trajectory = Trajectory::new(times, d, p, v, a)?;
    check_trajectory(&kin, &trajectory)?;
    Ok(Example {
        query: vec![height],
        trajectory,
        periodic: Some(PeriodicTiming {
            omega,
            phase_offset: 0.0,
        }),
        extras: vec![],
    })
}

/// The ten drumming examples of Section III-G, one per [`CYMBAL_HEIGHTS`] entry.
pub fn humanoid_drumming() -> Result<Vec<Example>> {
    CYMBAL_HEIGHTS
        .iter()
        .map(|&h| drumming_example(h))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::teach::tests::{assert_inside_limits, stats, with_bandwidth};
    use dmp::{Integrator, StartState, rollout};
    use dmp::{LibraryConfig, Policy, TaskLibrary};

    /// The lowest hand height near phase `centre` (within a quarter period) in each period.
    fn stroke_bottoms(kin: &CbiArm, positions: &[f64], per: usize, centre: f64) -> Vec<f64> {
        let n = positions.len() / 7;
        (0..n / per)
            .map(|k| {
                (0..per)
                    .filter(|j| {
                        let phi = 2.0 * PI * *j as f64 / per as f64;
                        (phi - centre).abs() < PI / 2.0
                    })
                    .map(|j| {
                        kin.forward(&positions[(k * per + j) * 7..(k * per + j + 1) * 7])
                            .z
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .collect()
    }

    #[test]
    fn drumming_examples_hit_the_cymbal_and_the_drum() {
        let kin = CbiArm::new();
        let examples = humanoid_drumming().unwrap();
        assert_eq!(examples.len(), 10);
        for (ex, h) in examples.iter().zip(CYMBAL_HEIGHTS) {
            assert_eq!(ex.query, vec![h]);
            let timing = ex.periodic.unwrap();
            let f = drumming_frequency(h);
            assert!((timing.omega - 2.0 * PI * f).abs() < 1e-12 && timing.phase_offset == 0.0);
            let tr = &ex.trajectory;
            let per = (DRUM_TEACH_HZ / f).round() as usize;
            // Whole periods: the next sample after the last would be phase 2 pi * periods.
            assert_eq!(tr.len(), DRUM_PERIODS * per);
            let step = tr.times()[1];
            assert!(
                (timing.omega * step * tr.len() as f64 - 2.0 * PI * DRUM_PERIODS as f64).abs()
                    < 1e-9
            );
            // Exactly periodic joint path.
            for j in 0..per {
                let (a, b) = (tr.position(j), tr.position(j + per));
                assert!(a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12));
            }
            // The hand follows the taught path and hits both instruments at the stroke bottoms.
            for j in (0..per).step_by(7) {
                let phi = 2.0 * PI * j as f64 / per as f64;
                assert!((kin.forward(tr.position(j)) - drumming_hand_path(h, phi)).norm() < 1e-8);
            }
            let cymbal = stroke_bottoms(&kin, tr.positions(), per, PI);
            let drum = stroke_bottoms(&kin, tr.positions(), per, 0.0);
            for (c, d) in cymbal.iter().zip(&drum) {
                assert!((c - (DRUM_FRAME_Z + h)).abs() < 1e-3, "cymbal {c} vs {h}");
                assert!((d - (DRUM_FRAME_Z + DRUM_HEIGHT)).abs() < 1e-3, "drum {d}");
            }
            // Velocities: stored (4th-order differences) agree with first differences.
            for j in 1..tr.len() {
                for d in 0..7 {
                    let fd = (tr.position(j)[d] - tr.position(j - 1)[d]) / step;
                    let mid = 0.5 * (tr.velocity(j)[d] + tr.velocity(j - 1)[d]);
                    assert!((fd - mid).abs() < 0.05 * (1.0 + mid.abs()), "{fd} {mid}");
                }
            }
            assert_inside_limits(&kin, ex);
        }
    }

    #[test]
    fn drumming_library_hits_in_between_cymbal_heights() {
        let kin = CbiArm::new();
        let lib = TaskLibrary::new(
            humanoid_drumming().unwrap(),
            LibraryConfig::periodic(25, 0.999),
        )
        .unwrap();
        for c in [2.2, 1.2] {
            let mut hit_errors = vec![];
            let mut joint_errors = vec![];
            for w in CYMBAL_HEIGHTS.windows(2) {
                let h = 0.5 * (w[0] + w[1]);
                let truth = drumming_example(h).unwrap();
                let out = lib.generalize(&[h], &with_bandwidth(c)).unwrap();
                let Policy::Periodic(dmp) = out.policy else {
                    panic!("periodic expected")
                };
                assert!((dmp.omega() - 2.0 * PI * drumming_frequency(h)).abs() < 0.02);
                let tr = &truth.trajectory;
                let n = tr.len();
                let start = StartState {
                    position: tr.position(0).to_vec(),
                    velocity: tr.velocity(0).to_vec(),
                };
                let r = rollout(dmp, Integrator::Abm4, tr.times()[1], n - 1, &start).unwrap();
                let per = n / DRUM_PERIODS;
                let bottoms = stroke_bottoms(&kin, &r.positions, per, PI);
                hit_errors.push(bottoms.last().unwrap() - (DRUM_FRAME_Z + h));
                let err = (0..n)
                    .map(|j| {
                        r.position(j)
                            .iter()
                            .zip(tr.position(j))
                            .map(|(a, b)| (a - b) * (a - b))
                            .sum::<f64>()
                            .sqrt()
                    })
                    .sum::<f64>()
                    / n as f64;
                joint_errors.push(err);
            }
            let (hmean, hmax) = stats(&hit_errors.iter().map(|e| e.abs()).collect::<Vec<_>>());
            let (jmean, jmax) = stats(&joint_errors);
            eprintln!(
                "drumming, c = {c}: cymbal-hit height error over 9 in-between heights: mean {:.2} mm, max {:.2} mm; joint error (eq 18) mean {:.3} deg, max {:.3} deg",
                hmean * 1e3,
                hmax * 1e3,
                jmean.to_degrees(),
                jmax.to_degrees()
            );
            assert!(hmax < 0.01, "c = {c}: {hmax}");
        }
    }
}
