//! The humanoid's simulated stereo vision as a Zenoh publisher: it looks at an object moving
//! along a scripted path and publishes its position *estimates* (with the systematic error of
//! `dmplab_robots::vision`) on the robot's target key at a fixed rate, carrying the ground
//! truth for evaluation. A real vision pipeline publishes the same `TargetUpdate`s without it.

use dmplab_common::payload;
use dmplab_proto::codec::{Format, encode};
use dmplab_proto::keys;
use dmplab_proto::v1;
use dmplab_robots::nalgebra::Vector3;
use dmplab_robots::vision::StereoVision;
use std::time::{Duration, Instant};
use zenoh::Session;

/// Object position (m, base frame) as a function of time since the stream started (s).
pub type Path = Box<dyn Fn(f64) -> Vector3<f64> + Send + Sync>;

/// A running vision stream; dropping it stops it.
pub struct VisionStream {
    task: tokio::task::JoinHandle<()>,
}

impl Drop for VisionStream {
    fn drop(&mut self) {
        self.task.abort();
    }
}

impl VisionStream {
    /// Publishes the vision estimate of `path` to `dmplab/robots/<robot>/target` at `rate_hz`
    /// (the CB-i's cameras run at 30 Hz), for `duration`.
    pub fn start(
        session: Session,
        robot: &str,
        path: Path,
        rate_hz: f64,
        duration: Duration,
    ) -> Self {
        let key = keys::robot_target(robot);
        let robot = robot.to_string();
        let task = tokio::spawn(async move {
            let vision = StereoVision::cbi();
            let started = Instant::now();
            let mut ticker = tokio::time::interval(Duration::from_secs_f64(1.0 / rate_hz));
            ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            while started.elapsed() < duration {
                ticker.tick().await;
                let t = started.elapsed().as_secs_f64();
                let truth = path(t);
                let update = v1::TargetUpdate {
                    robot: robot.clone(),
                    time: t,
                    query: estimate(&vision, &truth).iter().copied().collect(),
                    true_position: truth.iter().copied().collect(),
                };
                let _ = session
                    .put(&key, encode(Format::Protobuf, &update))
                    .encoding(payload::encoding(Format::Protobuf))
                    .await;
            }
        });
        Self { task }
    }
}

/// What the humanoid's vision reports for an object at `truth`: the head fixates it and the
/// stereo pair triangulates it.
pub fn estimate(vision: &StereoVision, truth: &Vector3<f64>) -> Vector3<f64> {
    vision.estimate(&vision.look_at(truth), truth)
}

/// The position whose vision estimate is `seen` (the vision error is smooth and small, so a
/// fixed-point iteration converges in a few steps): where to put an object for the vision to
/// report a chosen query.
pub fn true_position(vision: &StereoVision, seen: &Vector3<f64>) -> Vector3<f64> {
    let mut p = *seen;
    for _ in 0..50 {
        p += seen - estimate(vision, &p);
    }
    p
}

/// An object that rests at `a` for 0.6 s, slides to `b` over 1.2 s (smoothstep: it starts and
/// stops at rest) and stays there: a target that moves while a reach is under way.
pub fn slide(a: Vector3<f64>, b: Vector3<f64>) -> Path {
    Box::new(move |t: f64| {
        let s = ((t - 0.6) / 1.2).clamp(0.0, 1.0);
        a + (b - a) * (s * s * (3.0 - 2.0 * s))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn true_position_is_seen_where_asked() {
        let vision = StereoVision::cbi();
        let seen = Vector3::new(0.35, -0.1, 0.05);
        let truth = true_position(&vision, &seen);
        assert!((estimate(&vision, &truth) - seen).norm() < 1e-9);
        assert!(
            (truth - seen).norm() > 1e-3,
            "the vision has an error to undo"
        );
    }

    #[test]
    fn slide_rests_at_both_ends() {
        let (a, b) = (Vector3::new(0.0, 0.0, 0.0), Vector3::new(0.1, 0.0, 0.0));
        let path = slide(a, b);
        assert_eq!(path(0.0), a);
        assert_eq!(path(0.6), a);
        assert_eq!(path(1.8), b);
        assert_eq!(path(5.0), b);
        assert!((path(1.2) - (a + b) * 0.5).norm() < 1e-12);
    }
}
