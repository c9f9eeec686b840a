//! A throwing movement in joint space (Sections III-D and III-E): every joint moves on a quintic
//! from rest at its start posture to the release state `(q_rel, qd_rel, 0)` at the release time
//! `t_r`, then on a quintic to rest at `g = q_rel + qd_rel T_f / 2` after the follow-through
//! `T_f`. The ball leaves the hand at `t_r`.
//!
//! Both throwing studies build their examples this way: the PA-10 teacher
//! ([`crate::teach::throw`], 3 joints) and the 2R arm of `dmplab-repro` (2 joints); only the
//! postures, the release velocity and the timing differ. The segments are the core's
//! [`dmp::Quintic`].

use crate::error::Result;
use dmp::Trajectory;
use dmp::{Boundary, Quintic};

/// How the `N` joints of a throw move: from rest at `start` to `release` with velocities
/// `release_velocity` at `release_time`, then to rest after `follow_through` seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Swing<const N: usize> {
    pub start: [f64; N],
    pub release: [f64; N],
    /// Joint velocities at release (rad/s).
    pub release_velocity: [f64; N],
    /// Release time after the start of the movement (s).
    pub release_time: f64,
    /// Duration of the deceleration after the release (s).
    pub follow_through: f64,
}

/// The analytic throw at one target.
#[derive(Debug, Clone, PartialEq)]
pub struct Throw<const N: usize> {
    /// The target `[horizontal, vertical]` (m) in the plane of the throw.
    pub target: [f64; 2],
    /// Release time after the start of the movement (s).
    pub release_time: f64,
    /// `release_time + follow_through` (s).
    pub duration: f64,
    /// Hand velocity at release `[horizontal, vertical]` (m/s).
    pub release_velocity: [f64; 2],
    /// Joint velocities at release (rad/s).
    pub joint_release_velocity: [f64; N],
    /// Final (rest) posture.
    pub goal: [f64; N],
    /// Per joint: the acceleration to release (time from the start) and the deceleration to
    /// rest (time from the release).
    segments: [[Quintic; N]; 2],
}

impl<const N: usize> Throw<N> {
    /// The throw of `swing` at `target`, releasing the ball with hand velocity
    /// `release_velocity`. Errors if the release time or the follow-through is not positive.
    pub fn new(target: [f64; 2], release_velocity: [f64; 2], swing: &Swing<N>) -> Result<Self> {
        let (t_r, t_f) = (swing.release_time, swing.follow_through);
        let qd = swing.release_velocity;
        let goal: [f64; N] = std::array::from_fn(|i| swing.release[i] + 0.5 * t_f * qd[i]);
        let mut accel = Vec::with_capacity(N);
        let mut decel = Vec::with_capacity(N);
        for i in 0..N {
            let release = Boundary {
                p: swing.release[i],
                v: qd[i],
                a: 0.0,
            };
            accel.push(Quintic::new(
                0.0,
                t_r,
                Boundary::rest(swing.start[i]),
                release,
            )?);
            decel.push(Quintic::new(0.0, t_f, release, Boundary::rest(goal[i]))?);
        }
        let array = |v: Vec<Quintic>| -> [Quintic; N] {
            v.try_into()
                .unwrap_or_else(|_| unreachable!("one segment per joint"))
        };
        Ok(Self {
            target,
            release_time: t_r,
            duration: t_r + t_f,
            release_velocity,
            joint_release_velocity: qd,
            goal,
            segments: [array(accel), array(decel)],
        })
    }

    /// Joint positions, velocities and accelerations at `t`.
    pub fn at(&self, t: f64) -> [Boundary; N] {
        let (seg, u) = if t <= self.release_time {
            (0, t)
        } else {
            (1, t - self.release_time)
        };
        std::array::from_fn(|i| self.segments[seg][i].at(u))
    }

    /// The joint trajectory at the time stamps `times` (analytic derivatives).
    pub fn trajectory(&self, times: Vec<f64>) -> Result<Trajectory> {
        let n = times.len() * N;
        let (mut p, mut v, mut a) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for &t in &times {
            for b in self.at(t) {
                p.push(b.p);
                v.push(b.v);
                a.push(b.a);
            }
        }
        Ok(Trajectory::new(times, N, p, v, a)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_meet_at_release_and_end_at_rest() {
        let swing = Swing {
            start: [3.8, -0.4],
            release: [3.0, -1.2],
            release_velocity: [-7.9, 2.5],
            release_time: 0.51,
            follow_through: 0.45,
        };
        let th = Throw::new([2.0, 1.0], [4.0, 3.0], &swing).unwrap();
        assert!((th.duration - 0.96).abs() < 1e-15);
        let (start, rel, end) = (th.at(0.0), th.at(th.release_time), th.at(th.duration));
        for i in 0..2 {
            assert!((start[i].p - swing.start[i]).abs() < 1e-12 && start[i].v.abs() < 1e-12);
            assert!((rel[i].p - swing.release[i]).abs() < 1e-9);
            assert!((rel[i].v - swing.release_velocity[i]).abs() < 1e-9);
            // Continuity at release: the deceleration starts where the acceleration ends.
            let after = th.segments[1][i].at(0.0);
            assert!((after.p - rel[i].p).abs() < 1e-9 && (after.v - rel[i].v).abs() < 1e-9);
            assert!(after.a.abs() < 1e-9 && rel[i].a.abs() < 1e-9);
            let g = swing.release[i] + 0.5 * swing.follow_through * swing.release_velocity[i];
            assert!((th.goal[i] - g).abs() < 1e-15);
            assert!((end[i].p - g).abs() < 1e-9 && end[i].v.abs() < 1e-9);
        }
        let tr = th
            .trajectory(vec![0.0, 0.3, th.release_time, 0.7, th.duration])
            .unwrap();
        assert_eq!((tr.len(), tr.dofs()), (5, 2));
        assert_eq!(tr.velocity(2), &[rel[0].v, rel[1].v]);
        // A swing without time to accelerate is refused.
        let instant = Swing {
            release_time: 0.0,
            ..swing
        };
        assert!(Throw::new([2.0, 1.0], [4.0, 3.0], &instant).is_err());
    }
}
