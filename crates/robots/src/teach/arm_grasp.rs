//! PA-10 grasping on a table, taught in task space: the Cartesian (pose) library of issue 18.
//!
//! The arm ("arm", [`crate::models::Pa10`]) starts above the table with the hand pointing down
//! and grasps an object on the table at `(x, y)` (the query). The grasp pose depends on the
//! object's position twice:
//! - the approach axis (the flange's z axis) points away from the shoulder, 45 degrees down:
//!   `a = normalize(h - z)`, `h` the horizontal unit vector from the shoulder to the object;
//! - the wrist roll about that axis varies across the table,
//!   `roll = 0.5 y / 0.3 + 0.3 (x - 0.6) / 0.15` rad (up to about 40 degrees).
//!
//! The hand travels on a quadratic Bezier curve from the start through a pre-grasp point 0.15 m
//! back along the approach axis to the grasp point, so it arrives along the approach axis; the
//! orientation turns by the geodesic (slerp) from the start to the grasp orientation; both on
//! one minimum-jerk profile over `tau = 1 + 0.8 |g - p0|` s. The path's shape depends on the
//! query (the pre-grasp point moves with the approach axis), so changing only the goal of one
//! DMP does not reproduce it: the one-DMP baseline of the study.

use dmp::cartesian::{CartesianExample, PoseTrajectory, Vec3};
use dmp::{UnitQuaternion, minimum_jerk};
use nalgebra::{Unit, Vector3};

/// The start of every grasp: 0.35 m in front of the base, 0.55 m up, the hand pointing down.
pub const GRASP_START: Vec3 = [0.35, 0.0, 0.55];
/// Height of the grasp point (the objects' centre) above the floor (m).
pub const GRASP_HEIGHT: f64 = 0.25;
/// The object grid: x from 0.45 to 0.75 m, y from -0.3 to 0.3 m (5 x 5 = 25 grasps).
pub const GRASP_X: [f64; 2] = [0.45, 0.75];
pub const GRASP_Y: [f64; 2] = [-0.3, 0.3];
/// Distance of the pre-grasp point back along the approach axis (m).
pub const PRE_GRASP: f64 = 0.15;
/// Samples per second of a taught grasp.
pub const GRASP_TEACH_HZ: f64 = 200.0;

/// The hand's orientation at the start: the flange's z axis pointing down, x along the world's
/// x (flange x = world x, flange z = -world z: a half turn about the world x axis).
pub fn grasp_start_orientation() -> UnitQuaternion {
    UnitQuaternion::from_rotation_vector([std::f64::consts::PI, 0.0, 0.0])
}

fn to_dmp(q: &nalgebra::UnitQuaternion<f64>) -> UnitQuaternion {
    UnitQuaternion::new([q.w, q.i, q.j, q.k]).expect("a nalgebra unit quaternion")
}

fn to_nalgebra(q: &UnitQuaternion) -> nalgebra::UnitQuaternion<f64> {
    let [w, x, y, z] = q.wxyz();
    nalgebra::UnitQuaternion::new_normalize(nalgebra::Quaternion::new(w, x, y, z))
}

/// The approach axis for an object at `(x, y)`: away from the shoulder, 45 degrees down.
pub fn approach_axis(object: [f64; 2]) -> Vector3<f64> {
    let h = Vector3::new(object[0], object[1], 0.0).normalize();
    (h - Vector3::z()).normalize()
}

/// The wrist roll about the approach axis for an object at `(x, y)` (rad).
pub fn wrist_roll(object: [f64; 2]) -> f64 {
    0.5 * object[1] / 0.3 + 0.3 * (object[0] - 0.6) / 0.15
}

/// The grasp pose of an object at `(x, y)`: position and orientation.
pub fn grasp_pose(object: [f64; 2]) -> (Vec3, UnitQuaternion) {
    let a = approach_axis(object);
    let start = to_nalgebra(&grasp_start_orientation());
    let down = -Vector3::z();
    let align = nalgebra::UnitQuaternion::rotation_between(&down, &a)
        .unwrap_or_else(nalgebra::UnitQuaternion::identity);
    let roll =
        nalgebra::UnitQuaternion::from_axis_angle(&Unit::new_normalize(a), wrist_roll(object));
    let goal = roll * align * start;
    ([object[0], object[1], GRASP_HEIGHT], to_dmp(&goal))
}

/// The duration of the grasp of an object at `(x, y)` (s).
pub fn grasp_duration(object: [f64; 2]) -> f64 {
    let (g, _) = grasp_pose(object);
    let d: f64 = (0..3)
        .map(|i| (g[i] - GRASP_START[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    1.0 + 0.8 * d
}

/// Position and orientation at time `t` of the grasp of `object`.
pub fn grasp_sample(object: [f64; 2], t: f64) -> (Vec3, UnitQuaternion) {
    let tau = grasp_duration(object);
    let (s, _, _) = minimum_jerk(0.0, 1.0, tau, t.clamp(0.0, tau));
    let (g, goal) = grasp_pose(object);
    let a = approach_axis(object);
    let p0 = Vector3::from(GRASP_START);
    let p2 = Vector3::from(g);
    let p1 = p2 - a * PRE_GRASP;
    let p = p0 * (1.0 - s).powi(2) + p1 * (2.0 * s * (1.0 - s)) + p2 * (s * s);
    let q0 = grasp_start_orientation();
    let turn = (goal * q0.conj()).rotation_vector();
    let q = UnitQuaternion::from_rotation_vector(turn.map(|c| c * s)) * q0;
    ([p.x, p.y, p.z], q)
}

/// The taught grasp of `object` at [`GRASP_TEACH_HZ`] (velocities and angular velocities by
/// finite differences, as from a tracker).
pub fn grasp_trajectory(object: [f64; 2]) -> PoseTrajectory {
    let tau = grasp_duration(object);
    let n = (tau * GRASP_TEACH_HZ).round() as usize + 1;
    let times: Vec<f64> = (0..n).map(|j| tau * j as f64 / (n - 1) as f64).collect();
    let (positions, orientations): (Vec<Vec3>, Vec<[f64; 4]>) = times
        .iter()
        .map(|&t| {
            let (p, q) = grasp_sample(object, t);
            (p, q.wxyz())
        })
        .unzip();
    PoseTrajectory::from_samples(times, &positions, &orientations)
        .expect("the taught grasp is a valid pose path")
}

/// The object positions of the library: a 5 x 5 grid over the table.
pub fn grasp_objects() -> Vec<[f64; 2]> {
    let step = |r: [f64; 2], i: usize| r[0] + (r[1] - r[0]) * i as f64 / 4.0;
    (0..5)
        .flat_map(|i| (0..5).map(move |j| [step(GRASP_X, i), step(GRASP_Y, j)]))
        .collect()
}

/// The in-between objects: the 4 x 4 centres of the grid's cells.
pub fn grasp_between_objects() -> Vec<[f64; 2]> {
    let mid = |r: [f64; 2], i: usize| r[0] + (r[1] - r[0]) * (i as f64 + 0.5) / 4.0;
    (0..4)
        .flat_map(|i| (0..4).map(move |j| [mid(GRASP_X, i), mid(GRASP_Y, j)]))
        .collect()
}

/// The library: one taught grasp per object of [`grasp_objects`], queried by the object's
/// `(x, y)`.
pub fn arm_grasping() -> Vec<CartesianExample> {
    grasp_objects()
        .into_iter()
        .map(|o| CartesianExample {
            query: o.to_vec(),
            trajectory: grasp_trajectory(o),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::Kinematics;
    use crate::models::Pa10;
    use crate::pose_ik::{PoseIkOptions, solve_pose};

    /// The grasp ends at the object, arriving along the approach axis, in the grasp orientation,
    /// whose flange z axis is the approach axis.
    #[test]
    fn the_grasp_arrives_along_the_approach_axis() {
        for o in [[0.45, -0.3], [0.6, 0.0], [0.75, 0.3]] {
            let tau = grasp_duration(o);
            let (g, goal) = grasp_pose(o);
            let (p, q) = grasp_sample(o, tau);
            assert!((0..3).all(|i| (p[i] - g[i]).abs() < 1e-12));
            assert!(q.angle_to(&goal) < 1e-12);
            let (before, _) = grasp_sample(o, tau - 0.05);
            let d = Vector3::from(g) - Vector3::from(before);
            assert!(d.normalize().dot(&approach_axis(o)) > 0.999, "{o:?}");
            let z = to_nalgebra(&goal) * Vector3::z();
            assert!((z - approach_axis(o)).norm() < 1e-12);
        }
    }

    /// Every pose of every taught grasp is reachable by the PA-10 within its joint limits
    /// (IK along the path, warm started), so the library is one the arm can execute.
    #[test]
    fn every_taught_pose_is_reachable_by_the_arm() {
        let arm = Pa10::new();
        let start = {
            let q0 = to_nalgebra(&grasp_start_orientation());
            let target = nalgebra::Isometry3::from_parts(Vector3::from(GRASP_START).into(), q0);
            solve_pose(&arm, &target, &arm.home(), &PoseIkOptions::default())
                .unwrap()
                .q
        };
        for o in [
            [0.45, -0.3],
            [0.45, 0.3],
            [0.75, -0.3],
            [0.75, 0.3],
            [0.6, 0.0],
        ] {
            let tau = grasp_duration(o);
            let mut q = start.clone();
            let opts = PoseIkOptions {
                rest: Some(start.clone()),
                ..PoseIkOptions::default()
            };
            for k in 1..=50 {
                let (p, r) = grasp_sample(o, tau * k as f64 / 50.0);
                let target =
                    nalgebra::Isometry3::from_parts(Vector3::from(p).into(), to_nalgebra(&r));
                q = solve_pose(&arm, &target, &q, &opts)
                    .unwrap_or_else(|e| panic!("{o:?} at {k}: {e}"))
                    .q;
                arm.check_limits(&q).unwrap();
            }
        }
    }
}
