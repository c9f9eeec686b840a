//! The humanoid's simulated stereo vision as a Zenoh publisher: it looks at an object moving
//! along a scripted path and publishes its position *estimates* (with the systematic error of
//! `dmplab_robots::vision`) on the robot's target key at a fixed rate, carrying the ground
//! truth for evaluation. A real vision pipeline publishes the same `TargetUpdate`s without it.

use dmplab_proto::codec::{Format, encode};
use dmplab_proto::keys;
use dmplab_proto::v1;
use dmplab_robots::nalgebra::Vector3;
use dmplab_robots::vision::StereoVision;
use dmplab_service::wire;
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
                    .encoding(wire::encoding(Format::Protobuf))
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
