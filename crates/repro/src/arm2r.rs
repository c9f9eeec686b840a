//! The planar two-link (2R) arm of the simulated studies (Sections III-A, III-D and III-F).
//!
//! Joint angles are `q = (q1, q2)`: `q1` is the angle of the first link against the x axis,
//! `q2` the angle of the second link relative to the first. The hand is at
//! `base + l1 (cos q1, sin q1) + l2 (cos(q1 + q2), sin(q1 + q2))`.
//!
//! Cartesian velocities and accelerations are mapped to joint space analytically (Section III-A:
//! "joint velocities and accelerations were computed analytically"): `qdot = J^-1 v` and
//! `qddot = J^-1 (a - Jdot qdot)`, from `v = J qdot` differentiated once more.

use crate::error::{ReproError, Result};

/// Which of the two inverse-kinematics solutions to take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Elbow {
    /// `q2 > 0` (the default of the studies).
    Up,
    /// `q2 < 0`.
    Down,
}

/// Joint positions, velocities and accelerations at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointState {
    pub q: [f64; 2],
    pub qd: [f64; 2],
    pub qdd: [f64; 2],
}

/// Position, velocity and acceleration of the hand in the plane at one instant: the
/// Cartesian movements of the studies (minimum-jerk reaches, figure-8s) before
/// [`Arm2R::to_joint`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cartesian {
    pub p: [f64; 2],
    pub v: [f64; 2],
    pub a: [f64; 2],
}

/// A planar 2R arm with link lengths `l1`, `l2` and its base at `base`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arm2R {
    pub l1: f64,
    pub l2: f64,
    pub base: [f64; 2],
}

/// `|det J| = l1 l2 |sin q2|` below this (relative to `l1 l2`) counts as singular.
const SINGULAR: f64 = 1e-9;

impl Arm2R {
    /// The paper's arm: `l1 = l2 = 0.6` m, base at the origin.
    pub const fn paper() -> Self {
        Self {
            l1: 0.6,
            l2: 0.6,
            base: [0.0, 0.0],
        }
    }

    /// The paper's links with the base moved to `base` (throwing: `(0, 1)` m).
    pub const fn with_base(base: [f64; 2]) -> Self {
        Self {
            base,
            ..Self::paper()
        }
    }

    /// Forward kinematics: the hand position.
    pub fn fk(&self, q: [f64; 2]) -> [f64; 2] {
        let (s1, c1) = q[0].sin_cos();
        let (s12, c12) = (q[0] + q[1]).sin_cos();
        [
            self.base[0] + self.l1 * c1 + self.l2 * c12,
            self.base[1] + self.l1 * s1 + self.l2 * s12,
        ]
    }

    /// The Jacobian `J = d fk / d q`, row-major.
    pub fn jacobian(&self, q: [f64; 2]) -> [[f64; 2]; 2] {
        let (s1, c1) = q[0].sin_cos();
        let (s12, c12) = (q[0] + q[1]).sin_cos();
        [
            [-self.l1 * s1 - self.l2 * s12, -self.l2 * s12],
            [self.l1 * c1 + self.l2 * c12, self.l2 * c12],
        ]
    }

    /// `dJ/dt` along the joint velocity `qd`.
    pub fn jacobian_dot(&self, q: [f64; 2], qd: [f64; 2]) -> [[f64; 2]; 2] {
        let (s1, c1) = q[0].sin_cos();
        let (s12, c12) = (q[0] + q[1]).sin_cos();
        let (w1, w12) = (qd[0], qd[0] + qd[1]);
        [
            [
                -self.l1 * c1 * w1 - self.l2 * c12 * w12,
                -self.l2 * c12 * w12,
            ],
            [
                -self.l1 * s1 * w1 - self.l2 * s12 * w12,
                -self.l2 * s12 * w12,
            ],
        ]
    }

    /// `J^-1`, or [`ReproError::Singular`] at a stretched or folded arm.
    pub fn jacobian_inverse(&self, q: [f64; 2]) -> Result<[[f64; 2]; 2]> {
        let j = self.jacobian(q);
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if det.abs() < SINGULAR * self.l1 * self.l2 {
            return Err(ReproError::Singular { q });
        }
        Ok([
            [j[1][1] / det, -j[0][1] / det],
            [-j[1][0] / det, j[0][0] / det],
        ])
    }

    /// Hand velocity `v = J qd`.
    pub fn hand_velocity(&self, q: [f64; 2], qd: [f64; 2]) -> [f64; 2] {
        mul(&self.jacobian(q), qd)
    }

    /// Analytic inverse kinematics of the hand position `p` on the chosen elbow branch.
    pub fn ik(&self, p: [f64; 2], elbow: Elbow) -> Result<[f64; 2]> {
        let (dx, dy) = (p[0] - self.base[0], p[1] - self.base[1]);
        let r2 = dx * dx + dy * dy;
        let c2 = (r2 - self.l1 * self.l1 - self.l2 * self.l2) / (2.0 * self.l1 * self.l2);
        if !(-1.0..=1.0).contains(&c2) {
            return Err(ReproError::Unreachable { p });
        }
        let s2 = match elbow {
            Elbow::Up => (1.0 - c2 * c2).sqrt(),
            Elbow::Down => -(1.0 - c2 * c2).sqrt(),
        };
        let q2 = s2.atan2(c2);
        let q1 = dy.atan2(dx) - (self.l2 * s2).atan2(self.l1 + self.l2 * c2);
        Ok([q1, q2])
    }

    /// Cartesian position, velocity and acceleration to joint space: IK, `qd = J^-1 v`,
    /// `qdd = J^-1 (a - Jdot qd)`.
    pub fn to_joint(
        &self,
        p: [f64; 2],
        v: [f64; 2],
        a: [f64; 2],
        elbow: Elbow,
    ) -> Result<JointState> {
        let q = self.ik(p, elbow)?;
        let inv = self.jacobian_inverse(q)?;
        let qd = mul(&inv, v);
        let jd = mul(&self.jacobian_dot(q, qd), qd);
        let qdd = mul(&inv, [a[0] - jd[0], a[1] - jd[1]]);
        Ok(JointState { q, qd, qdd })
    }
}

/// `m x` for a 2x2 matrix.
pub fn mul(m: &[[f64; 2]; 2], x: [f64; 2]) -> [f64; 2] {
    [
        m[0][0] * x[0] + m[0][1] * x[1],
        m[1][0] * x[0] + m[1][1] * x[1],
    ]
}

/// Euclidean distance of two points.
pub fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arms() -> [Arm2R; 2] {
        [Arm2R::paper(), Arm2R::with_base([0.0, 1.0])]
    }

    #[test]
    fn ik_inverts_fk_on_both_branches() {
        for arm in arms() {
            for &q in &[
                [0.3, 1.2],
                [-0.7, 0.4],
                [2.0, 2.5],
                [3.0, -1.2],
                [-1.0, -0.3],
            ] {
                let p = arm.fk(q);
                let elbow = if q[1] > 0.0 { Elbow::Up } else { Elbow::Down };
                let back = arm.ik(p, elbow).unwrap();
                let p2 = arm.fk(back);
                assert!(distance(p, p2) < 1e-12, "{q:?} -> {back:?}");
                assert!((back[1] - q[1]).abs() < 1e-12);
                let dq = (back[0] - q[0]).rem_euclid(std::f64::consts::TAU);
                assert!(dq.min(std::f64::consts::TAU - dq) < 1e-12);
            }
        }
        assert!(Arm2R::paper().ik([0.4, 0.2], Elbow::Up).unwrap()[1] > 0.0);
        assert!(matches!(
            Arm2R::paper().ik([1.3, 0.0], Elbow::Up),
            Err(ReproError::Unreachable { .. })
        ));
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let arm = Arm2R::with_base([0.0, 1.0]);
        let q = [0.7, 1.1];
        let h = 1e-6;
        let j = arm.jacobian(q);
        for col in 0..2 {
            let mut qp = q;
            let mut qm = q;
            qp[col] += h;
            qm[col] -= h;
            let (fp, fm) = (arm.fk(qp), arm.fk(qm));
            for row in 0..2 {
                let fd = (fp[row] - fm[row]) / (2.0 * h);
                assert!((fd - j[row][col]).abs() < 1e-8, "J[{row}][{col}]");
            }
        }
        // Jdot along qd: (J(q + h qd) - J(q - h qd)) / 2h.
        let qd = [0.8, -1.9];
        let jd = arm.jacobian_dot(q, qd);
        let jp = arm.jacobian([q[0] + h * qd[0], q[1] + h * qd[1]]);
        let jm = arm.jacobian([q[0] - h * qd[0], q[1] - h * qd[1]]);
        for r in 0..2 {
            for c in 0..2 {
                assert!(((jp[r][c] - jm[r][c]) / (2.0 * h) - jd[r][c]).abs() < 1e-7);
            }
        }
        let inv = arm.jacobian_inverse(q).unwrap();
        let id = [mul(&inv, [j[0][0], j[1][0]]), mul(&inv, [j[0][1], j[1][1]])];
        assert!((id[0][0] - 1.0).abs() < 1e-12 && id[0][1].abs() < 1e-12);
        assert!(id[1][0].abs() < 1e-12 && (id[1][1] - 1.0).abs() < 1e-12);
        assert!(arm.jacobian_inverse([0.3, 0.0]).is_err());
    }

    #[test]
    fn joint_derivatives_reproduce_the_cartesian_ones() {
        // A circle traced at constant speed: compare to_joint with differences of IK.
        let arm = Arm2R::paper();
        let path =
            |t: f64| -> [f64; 2] { [0.5 + 0.1 * (2.0 * t).cos(), 0.2 + 0.1 * (2.0 * t).sin()] };
        let (t, h) = (0.4, 1e-4);
        let p = path(t);
        let v = [-0.2 * (2.0 * t).sin(), 0.2 * (2.0 * t).cos()];
        let a = [-0.4 * (2.0 * t).cos(), -0.4 * (2.0 * t).sin()];
        let s = arm.to_joint(p, v, a, Elbow::Up).unwrap();
        let qm = arm.ik(path(t - h), Elbow::Up).unwrap();
        let qp = arm.ik(path(t + h), Elbow::Up).unwrap();
        for i in 0..2 {
            let vel = (qp[i] - qm[i]) / (2.0 * h);
            let acc = (qp[i] - 2.0 * s.q[i] + qm[i]) / (h * h);
            assert!(
                (vel - s.qd[i]).abs() < 1e-6,
                "qd[{i}]: {vel} vs {}",
                s.qd[i]
            );
            assert!(
                (acc - s.qdd[i]).abs() < 1e-4,
                "qdd[{i}]: {acc} vs {}",
                s.qdd[i]
            );
        }
        let back = arm.hand_velocity(s.q, s.qd);
        assert!(distance(back, v) < 1e-12);
    }
}
