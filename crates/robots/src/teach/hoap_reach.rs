//! HOAP-3 reaching (Section III-B, Fig. 5): 25 minimum-jerk reaches of the 4-DOF arm
//! ([`Hoap3Reach`]) from the start posture [`HOAP_START`] to targets on a vertical grid in front
//! of the shoulder; query = the target.

use super::{grid2, minimum_jerk_reach};
use crate::error::Result;
use crate::kinematics::Kinematics;
use crate::models::{HOAP_START, Hoap3Reach};
use dmp::Example;
use nalgebra::Vector3;

/// Teaching rate of the reaching and throwing examples (Hz): every 5th tick of HOAP-3's 1 kHz
/// servo loop.
pub const HOAP_TEACH_HZ: f64 = 200.0;
/// The targets' plane: 0.15 m in front of the shoulders (roughly the coronal plane, Fig. 5).
pub const HOAP_TARGET_X: f64 = 0.15;
/// Lateral range of the target grid (m, base frame; the right shoulder is at y = -0.111).
pub const HOAP_TARGET_Y: [f64; 2] = [-0.17, -0.05];
/// Vertical range of the target grid (m; the shoulder is at z = 0).
pub const HOAP_TARGET_Z: [f64; 2] = [-0.12, 0.0];

/// The 25 reaching targets: a 5 x 5 grid (3 cm spacing) in the vertical plane
/// x = [`HOAP_TARGET_X`], y in [`HOAP_TARGET_Y`], z in [`HOAP_TARGET_Z`], z varying fastest.
pub fn hoap_reaching_targets() -> Vec<Vector3<f64>> {
    grid2(HOAP_TARGET_Y, HOAP_TARGET_Z, 5, 5)
        .into_iter()
        .map(|[y, z]| Vector3::new(HOAP_TARGET_X, y, z))
        .collect()
}

/// Whether `p` lies inside the HOAP target rectangle (its plane within 1 mm).
pub fn hoap_target_inside(p: &Vector3<f64>) -> bool {
    (p.x - HOAP_TARGET_X).abs() < 1e-3
        && (HOAP_TARGET_Y[0]..=HOAP_TARGET_Y[1]).contains(&p.y)
        && (HOAP_TARGET_Z[0]..=HOAP_TARGET_Z[1]).contains(&p.z)
}

/// The duration of a HOAP reach over `distance` metres: `1.0 + 2.5 d` s (1.25-1.6 s here).
pub fn hoap_reach_duration(distance: f64) -> f64 {
    1.0 + 2.5 * distance
}

/// One reaching example to `target`: a minimum-jerk straight line from the hand position of the
/// start posture [`HOAP_START`] (P0) to `target`, sampled at [`HOAP_TEACH_HZ`], converted to
/// the 4 reaching joints ([`Hoap3Reach`]) by IK. Query = `target`.
pub fn hoap_reach_example(target: &Vector3<f64>) -> Result<Example> {
    let kin = Hoap3Reach::new();
    let start = HOAP_START;
    let p0 = kin.forward(&start);
    let duration = hoap_reach_duration((target - p0).norm());
    let trajectory = minimum_jerk_reach(&kin, &start, duration, HOAP_TEACH_HZ, |s| {
        p0 + (target - p0) * s
    })?;
    Ok(Example {
        query: target.iter().copied().collect(),
        trajectory,
        periodic: None,
        extras: vec![],
    })
}

/// The 25 HOAP-3 reaching examples of Section III-B on [`hoap_reaching_targets`].
pub fn hoap_reaching() -> Result<Vec<Example>> {
    hoap_reaching_targets()
        .iter()
        .map(hoap_reach_example)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::teach::tests::{
        assert_inside_limits, cell_centres, discrete, final_position, run, stats, with_bandwidth,
    };
    use dmp::Primitive;
    use dmp::{LibraryConfig, TaskLibrary};

    #[test]
    fn hoap_examples_reach_their_targets_inside_the_limits() {
        let kin = Hoap3Reach::new();
        let examples = hoap_reaching().unwrap();
        assert_eq!(examples.len(), 25);
        let targets = hoap_reaching_targets();
        for (ex, t) in examples.iter().zip(&targets) {
            assert_eq!(ex.query, t.iter().copied().collect::<Vec<_>>());
            assert!(hoap_target_inside(t));
            assert_eq!(ex.trajectory.dofs(), 4);
            assert!(ex.periodic.is_none() && ex.extras.is_empty());
            assert!((kin.forward(final_position(ex)) - t).norm() < 1e-8);
            assert_eq!(ex.trajectory.position(0), &HOAP_START);
            let n = ex.trajectory.len();
            assert!((250..=400).contains(&n), "{n} samples");
            // The hand follows the straight line: midway it is halfway.
            let p0 = kin.forward(&HOAP_START);
            let mid = kin.forward(ex.trajectory.position(n / 2));
            let along = (mid - p0).dot(&(t - p0)) / (t - p0).norm_squared();
            let off = ((mid - p0) - (t - p0) * along).norm();
            assert!((along - 0.5).abs() < 0.02 && off < 1e-8, "{along} {off}");
            assert_inside_limits(&kin, ex);
        }
        // Deterministic.
        assert_eq!(hoap_reaching().unwrap(), examples);
    }

    #[test]
    fn hoap_library_generalizes_to_in_between_targets() {
        let kin = Hoap3Reach::new();
        let lib = TaskLibrary::new(hoap_reaching().unwrap(), LibraryConfig::discrete(30)).unwrap();
        for c in [2.2, 1.2] {
            let mut errors = vec![];
            for [y, z] in cell_centres(HOAP_TARGET_Y, HOAP_TARGET_Z, 5, 5) {
                let target = Vector3::new(HOAP_TARGET_X, y, z);
                let out = lib
                    .generalize(target.as_slice(), &with_bandwidth(c))
                    .unwrap();
                let dmp = discrete(&out.policy);
                let (end, _, _) = run(dmp, &HOAP_START, dmp.tau(), 1.0 / Hoap3Reach::SERVO_HZ);
                errors.push((kin.forward(&end) - target).norm());
            }
            let (mean, max) = stats(&errors);
            eprintln!(
                "hoap reaching, c = {c}: final error at t = tau over 16 in-between targets: mean {:.3} mm, max {:.3} mm",
                mean * 1e3,
                max * 1e3
            );
            assert!(max < 0.01, "c = {c}: {max}");
        }
    }
}
