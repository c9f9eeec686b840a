//! Inverse kinematics of a full pose (position and orientation) by damped least squares, the
//! six-dimensional version of [`crate::ik`] that Cartesian (pose) policies need.
//!
//! Each iteration takes the step
//!
//! `dq = J_w^T (J_w J_w^T + lambda^2 I)^-1 e_w + k N (q_rest - q)`,
//!
//! with the 6 x n geometric Jacobian `J` ([`Kinematics::pose_and_jacobian`]) and the pose error
//! `e = (p* - p, log(R* R^T))` (position, then the rotation vector of the remaining rotation in
//! the base frame). Orientation rows are weighted by a length `L` (`J_w = diag(I, L I) J`,
//! `e_w = diag(I, L I) e`) so that metres and radians are comparable: with the default 0.2 m a
//! degree of orientation error weighs as much as 3.5 mm. `N = I - J^+ J` projects the step
//! towards a rest posture onto the null space of the task (7-DOF arms have one redundant
//! direction), which keeps a tracked path away from the joint limits; joints are clamped into
//! their limits, and joints at a limit that a step would push further out are locked, as in
//! [`crate::ik::solve`].
//!
//! Convergence is judged on the task alone (position and orientation tolerances), so a path
//! solved tick by tick with warm starts needs one or two iterations per tick; the null-space
//! term then acts like the secondary task of resolved-rate control.

use crate::error::{Error, Result, check_finite, check_len};
use crate::kinematics::{JointLimit, Kinematics};
use nalgebra::{DMatrix, DVector, Isometry3, Matrix6, Matrix6xX, Vector6};

/// Options of [`solve_pose`].
#[derive(Debug, Clone, PartialEq)]
pub struct PoseIkOptions {
    /// Damping lambda of the task step (m).
    pub damping: f64,
    pub max_iterations: usize,
    /// Convergence: position error below this (m) ...
    pub position_tolerance: f64,
    /// ... and orientation error below this (rad).
    pub orientation_tolerance: f64,
    /// Largest change of one joint per iteration (rad).
    pub max_step: f64,
    /// Weight length `L` of the orientation rows (m per rad).
    pub orientation_length: f64,
    /// Rest posture resolving the redundancy, and the gain of the null-space step towards it.
    pub rest: Option<Vec<f64>>,
    pub null_gain: f64,
}

impl Default for PoseIkOptions {
    fn default() -> Self {
        Self {
            damping: 1e-4,
            max_iterations: 200,
            position_tolerance: 1e-7,
            orientation_tolerance: 1e-6,
            max_step: 0.2,
            orientation_length: 0.2,
            rest: None,
            null_gain: 0.05,
        }
    }
}

/// A solution and how close it came.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseIkSolution {
    pub q: Vec<f64>,
    /// Remaining position error (m) and orientation error (rad).
    pub position_error: f64,
    pub orientation_error: f64,
    pub iterations: usize,
}

/// The pose error `(p* - p, log(R* R^T))` of `pose` against `target`.
pub fn pose_error(target: &Isometry3<f64>, pose: &Isometry3<f64>) -> Vector6<f64> {
    let dp = target.translation.vector - pose.translation.vector;
    let dr = (target.rotation * pose.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

/// Joint angles that put the end effector of `kin` at the pose `target`, starting from `q0`.
///
/// Errors: [`Error::NoOrientation`] when `kin` has no pose model, [`Error::DofMismatch`] /
/// [`Error::NonFinite`] for bad input, [`Error::PoseIkNotConverged`] when the tolerances are not
/// reached within the iteration budget (out of reach, behind a joint limit). Never panics.
pub fn solve_pose(
    kin: &dyn Kinematics,
    target: &Isometry3<f64>,
    q0: &[f64],
    opts: &PoseIkOptions,
) -> Result<PoseIkSolution> {
    let n = kin.dof();
    check_len("q0", n, q0.len())?;
    check_finite("q0", q0)?;
    check_finite("target", target.translation.vector.as_slice())?;
    check_finite("target", target.rotation.coords.as_slice())?;
    if let Some(rest) = &opts.rest {
        check_len("rest", n, rest.len())?;
        check_finite("rest", rest)?;
    }
    let limits: &[JointLimit] = kin.limits();
    let mut q = q0.to_vec();
    for (v, l) in q.iter_mut().zip(limits) {
        *v = l.clamp(*v);
    }
    let l = opts.orientation_length;
    let weight = Vector6::new(1.0, 1.0, 1.0, l, l, l);
    let (mut dp, mut dr) = (f64::INFINITY, f64::INFINITY);
    for iteration in 0..=opts.max_iterations {
        let (pose, j) = kin.pose_and_jacobian(&q).ok_or(Error::NoOrientation)?;
        let e = pose_error(target, &pose);
        dp = e.fixed_rows::<3>(0).norm();
        dr = e.fixed_rows::<3>(3).norm();
        if dp < opts.position_tolerance && dr < opts.orientation_tolerance {
            return Ok(PoseIkSolution {
                q,
                position_error: dp,
                orientation_error: dr,
                iterations: iteration,
            });
        }
        if iteration == opts.max_iterations {
            break;
        }
        let mut jw = j;
        for r in 0..6 {
            jw.row_mut(r).scale_mut(weight[r]);
        }
        let ew = e.component_mul(&weight);
        let mut locked = vec![false; n];
        let mut dq = step(&jw, &ew, &q, &locked, opts);
        for _ in 0..n {
            let mut changed = false;
            for i in 0..n {
                let out = (q[i] <= limits[i].lower && dq[i] < 0.0)
                    || (q[i] >= limits[i].upper && dq[i] > 0.0);
                if !locked[i] && out {
                    locked[i] = true;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
            dq = step(&jw, &ew, &q, &locked, opts);
        }
        let largest = dq.amax();
        if !largest.is_finite() {
            break;
        }
        if largest > opts.max_step {
            dq *= opts.max_step / largest;
        }
        for ((v, d), lim) in q.iter_mut().zip(dq.iter()).zip(limits) {
            *v = lim.clamp(*v + d);
        }
    }
    Err(Error::PoseIkNotConverged {
        position: dp,
        orientation: dr,
        iterations: opts.max_iterations,
    })
}

/// One damped-least-squares step (task plus null space) with the `locked` joints' columns
/// removed.
fn step(
    jw: &Matrix6xX<f64>,
    ew: &Vector6<f64>,
    q: &[f64],
    locked: &[bool],
    opts: &PoseIkOptions,
) -> DVector<f64> {
    let n = q.len();
    let mut j = jw.clone();
    for (i, &l) in locked.iter().enumerate() {
        if l {
            j.column_mut(i).fill(0.0);
        }
    }
    let jjt: Matrix6<f64> = &j * j.transpose();
    let lambda2 = opts.damping * opts.damping;
    let inv = (jjt + Matrix6::identity() * lambda2)
        .try_inverse()
        .unwrap_or_else(Matrix6::zeros);
    let mut dq: DVector<f64> = j.transpose() * (inv * ew);
    if let Some(rest) = &opts.rest {
        let r = DVector::from_iterator(
            n,
            (0..n).map(|i| if locked[i] { 0.0 } else { rest[i] - q[i] }),
        );
        let proj: DMatrix<f64> = DMatrix::identity(n, n) - j.transpose() * inv * &j;
        dq += proj * r * opts.null_gain;
    }
    dq
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::Pa10;
    use nalgebra::{UnitQuaternion, Vector3};

    /// The pose Jacobian's columns are the pose's derivatives: linear rows against a central
    /// difference of the position, angular rows against the rotation vector of the rotation
    /// between the two differenced poses.
    #[test]
    fn pose_jacobian_matches_finite_differences() {
        let arm = Pa10::new();
        let q = [0.3, 0.5, -0.4, 1.1, 0.2, 0.7, -0.3];
        let (_, j) = arm.pose_and_jacobian(&q).unwrap();
        let h = 1e-6;
        for i in 0..7 {
            let (mut a, mut b) = (q, q);
            a[i] += h;
            b[i] -= h;
            let (pa, _) = arm.pose_and_jacobian(&a).unwrap();
            let (pb, _) = arm.pose_and_jacobian(&b).unwrap();
            let e = pose_error(&pa, &pb) / (2.0 * h);
            for r in 0..6 {
                assert!((e[r] - j[(r, i)]).abs() < 1e-6, "joint {i} row {r}");
            }
        }
    }

    /// A pose reached by some joint angles is found again from another start, to the tolerances;
    /// an unreachable one is a typed error.
    #[test]
    fn reachable_poses_are_solved_and_unreachable_ones_refused() {
        let arm = Pa10::new();
        let truth = [0.2, 0.6, 0.1, 1.2, -0.3, 0.8, 0.4];
        let (target, _) = arm.pose_and_jacobian(&truth).unwrap();
        let s = solve_pose(&arm, &target, &arm.home(), &PoseIkOptions::default()).unwrap();
        assert!(
            s.position_error < 1e-7 && s.orientation_error < 1e-6,
            "{s:?}"
        );
        let (pose, _) = arm.pose_and_jacobian(&s.q).unwrap();
        let e = pose_error(&target, &pose);
        assert!(e.norm() < 1e-6);
        let far = Isometry3::from_parts(
            Vector3::new(3.0, 0.0, 0.5).into(),
            UnitQuaternion::identity(),
        );
        assert!(matches!(
            solve_pose(&arm, &far, &arm.home(), &PoseIkOptions::default()),
            Err(Error::PoseIkNotConverged { .. })
        ));
        assert!(matches!(
            solve_pose(&arm, &target, &[0.0; 3], &PoseIkOptions::default()),
            Err(Error::DofMismatch { .. })
        ));
    }
}
