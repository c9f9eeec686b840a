//! The `ros2` backend: an agent driving a ROS 2 robot that runs ros2_control on rmw_zenoh,
//! through `dmplab-ros2`'s node (the rmw_zenoh keys, attachments and liveliness tokens), with
//! no bridge in between.
//!
//! - **State in**: `sensor_msgs/msg/JointState` on `--ros-state-topic` (default `joint_states`,
//!   resolved in `--ros-namespace`), mapped onto the model's joints by name. A message that
//!   lacks a joint the agent needs, or carries a non-finite value, is ignored.
//! - **Commands out**, `--ros-mode`:
//!   - `stream`: one `std_msgs/msg/Float64MultiArray` per servo tick to a
//!     `forward_command_controller` (`forward_position_controller/commands`), one value per
//!     controller joint in the order of the joint map (`joint_map`);
//!   - `trajectory`: a `trajectory_msgs/msg/JointTrajectory` to a `joint_trajectory_controller`
//!     (`joint_trajectory_controller/joint_trajectory`) carrying the validated rollout, one
//!     point per servo tick, stamped with the wall time of the tick it starts from; sent
//!     again, stamped anew, whenever the execution's future changes (the goal follows vision,
//!     the weights are re-generalized, a policy preempts), so the controller replaces the rest
//!     of the running trajectory from that time on.
//! - **What ROS tools see**: every rollout also on `dmplab/planned_trajectory`
//!   (JointTrajectory) and every commanded set-point on `dmplab/commanded` (JointState), both
//!   in the namespace, in controller order.
//!
//! - **Simulated time** (`--ros-clock-topic`): with a simulator's `rosgraph_msgs/Clock`, a
//!   state's age is the clock's time minus the state's header stamp (simulated seconds), so a
//!   simulator running slower or faster than real time is judged on its own clock; the wall
//!   clock's `--ros-state-timeout` still catches one that stopped.
//! - **Lockstep** (`--ros-lockstep`, stream mode; `Backend::wait_tick`): the world steps one
//!   control period per stream command and waits otherwise, so the servo ticks on each joint
//!   state with a newer stamp instead of on a timer and sends exactly one command per such
//!   state while it has work (an execution running, settling, or waiting for a ball to land);
//!   idle it sends nothing and the world's time stands still. A run is then the same every
//!   time, and as fast as the two processes can exchange a step.
//! - **Gripper**: at a throw's release time (policies with a release time only) `[1.0]` on
//!   `--ros-gripper-topic`, published just before the command of that tick.
//! - **World measurements** (`world.rs`): the ball's release and landing, drum strikes and the
//!   object's pose, from a simulator or a lab's motion capture, into the report's
//!   `measured_*` fields, each naming its topic (docs/physics.md).
//!
//! Safety: the agent starts only after a complete, fresh joint state (`--ros-state-timeout`)
//! and refuses to start if the robot lacks a model joint; no command leaves before a state has;
//! a state older than `--ros-max-state-age` (default 50 ms, measured on the agent's clock from
//! its arrival) ends the running execution as ABORTED with the age in the reason; the model's
//! limits are checked on every command and every trajectory point (a re-sent trajectory is cut
//! before its first point outside them). Joints of the controller that are not model joints
//! are commanded to stay where they were when the agent started.
//!
//! What the robot does when the agent stops (or dies): the `forward_command_controller` keeps
//! writing the last command it received to the hardware (its realtime buffer holds it until a
//! new one arrives), so the arm holds the last set-point. The `joint_trajectory_controller`
//! finishes the trajectory it has and holds its last point; when the agent aborts or stops
//! during a trajectory it sends an empty `JointTrajectory`, on which the controller drops the
//! rest of the trajectory and holds the position it has (its documented cancel). If the agent
//! dies without sending it, the controller runs the trajectory it has to its end, which the
//! agent validated, and holds there.
//!
//! Threads: the servo thread only copies into shared buffers; a state thread decodes the
//! subscription, a publisher thread sends the set-points (the newest one wins if it falls
//! behind), and a planner thread rolls executions out and sends the trajectories, so the servo
//! tick does no network I/O.

mod backend;
pub mod joint_map;
mod workers;
mod world;

pub use backend::{Ros2Backend, Ros2Error};
pub use joint_map::{JointMap, JointMapError};

use dmplab_ros2::Distro;
use std::path::PathBuf;
use std::time::Duration;

/// How the agent commands the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// A Float64MultiArray of positions per servo tick (forward_command_controller).
    Stream,
    /// The validated rollout as a JointTrajectory (joint_trajectory_controller).
    Trajectory,
}

/// The `dmplab agent --backend ros2` flags: where the robot is and how to talk to it.
#[derive(clap::Args, Debug, Clone, PartialEq)]
pub struct Ros2Args {
    /// ROS_DOMAIN_ID of the robot.
    #[arg(long = "ros-domain", value_name = "ID", default_value_t = 0)]
    pub domain: u32,
    /// The robot's namespace; relative topic names resolve in it.
    #[arg(long = "ros-namespace", value_name = "NS", default_value = "/")]
    pub namespace: String,
    /// stream: a Float64MultiArray per servo tick; trajectory: JointTrajectory messages.
    #[arg(id = "ros_mode", long = "ros-mode", value_enum, default_value_t = Mode::Stream)]
    pub mode: Mode,
    /// The controller's joints in its order, one per line (`robot_name = model_name` where they
    /// differ; see the agents' `ros2::joint_map` docs). Required with --backend ros2.
    #[arg(long = "joint-map", value_name = "FILE")]
    pub joint_map: Option<PathBuf>,
    /// ROS 2 distribution of the robot (jazzy or kilted).
    #[arg(long = "ros-distro", value_name = "DISTRO", default_value = "jazzy", value_parser = parse_distro)]
    pub distro: Distro,
    /// The agent's ROS 2 node name.
    #[arg(
        long = "ros-node-name",
        value_name = "NAME",
        default_value = "dmplab_agent"
    )]
    pub node_name: String,
    /// JointState topic.
    #[arg(
        long = "ros-state-topic",
        value_name = "TOPIC",
        default_value = "joint_states"
    )]
    pub state_topic: String,
    /// Float64MultiArray topic of the forward command controller (stream mode).
    #[arg(
        long = "ros-command-topic",
        value_name = "TOPIC",
        default_value = "forward_position_controller/commands"
    )]
    pub command_topic: String,
    /// JointTrajectory topic of the joint trajectory controller (trajectory mode).
    #[arg(
        long = "ros-trajectory-topic",
        value_name = "TOPIC",
        default_value = "joint_trajectory_controller/joint_trajectory"
    )]
    pub trajectory_topic: String,
    /// Where each validated rollout is published (JointTrajectory).
    #[arg(
        long = "ros-planned-topic",
        value_name = "TOPIC",
        default_value = "dmplab/planned_trajectory"
    )]
    pub planned_topic: String,
    /// Where each commanded set-point is published (JointState).
    #[arg(
        long = "ros-commanded-topic",
        value_name = "TOPIC",
        default_value = "dmplab/commanded"
    )]
    pub commanded_topic: String,
    /// Oldest joint state an execution may run on (s); older aborts it. Default 0.05.
    #[arg(long = "ros-max-state-age", value_name = "SECONDS", default_value = "0.05",
          value_parser = positive_seconds)]
    pub max_state_age: Duration,
    /// How long the agent waits at start for a complete joint state (s).
    #[arg(long = "ros-state-timeout", value_name = "SECONDS", default_value = "5",
          value_parser = positive_seconds)]
    pub state_timeout: Duration,
    /// A completed execution reports the first state within this distance of its last command
    /// (rad)...
    #[arg(long = "ros-settle-tolerance", value_name = "RAD", default_value_t = 1e-6,
          value_parser = positive_finite)]
    pub settle_tolerance: f64,
    /// ...or, if none comes, the latest state after this long (s).
    #[arg(long = "ros-settle-timeout", value_name = "SECONDS", default_value = "0.2",
          value_parser = positive_seconds)]
    pub settle_timeout: Duration,
    /// An execution whose robot is, once the settle time is up, still farther than this from
    /// the last command on some joint (rad) did not follow it (no controller acting, a
    /// collision, a stuck joint): it ends ABORTED with the offset instead of COMPLETED.
    #[arg(long = "ros-reach-tolerance", value_name = "RAD", default_value_t = 0.05,
          value_parser = positive_finite)]
    pub reach_tolerance: f64,
    /// Follow simulated time on this rosgraph_msgs/Clock topic (e.g. `clock` in the namespace,
    /// or `/clock`): a state's age is then the clock's time minus the state's stamp, and the
    /// settle and measurement bounds are in simulated time. Wall-clock `--ros-state-timeout`
    /// still catches a simulator that stopped.
    #[arg(long = "ros-clock-topic", value_name = "TOPIC")]
    pub clock_topic: Option<String>,
    /// Lockstep with a simulator (stream mode): the servo ticks on each joint state with a
    /// newer stamp instead of a wall-clock timer, one command per such state while an
    /// execution runs, settles or waits for a world measurement; idle, nothing (the world
    /// waits). See docs/physics.md.
    #[arg(long = "ros-lockstep")]
    pub lockstep: bool,
    /// std_msgs/Float64MultiArray topic of the gripper: `[1.0]` opens it at a throw's release
    /// time (policies with a release time only).
    #[arg(
        long = "ros-gripper-topic",
        value_name = "TOPIC",
        default_value = "gripper_controller/commands"
    )]
    pub gripper_topic: String,
    /// Where the world publishes the thrown ball at its release (nav_msgs/Odometry).
    #[arg(
        long = "ros-release-topic",
        value_name = "TOPIC",
        default_value = "world/ball_release"
    )]
    pub release_topic: String,
    /// Where the world publishes the ball's landing (geometry_msgs/PointStamped).
    #[arg(
        long = "ros-landing-topic",
        value_name = "TOPIC",
        default_value = "world/ball_landing"
    )]
    pub landing_topic: String,
    /// Where the world publishes each drum strike's contact point (geometry_msgs/PointStamped).
    #[arg(
        long = "ros-strike-topic",
        value_name = "TOPIC",
        default_value = "world/strike"
    )]
    pub strike_topic: String,
    /// Where the world publishes the pose of the object to reach (geometry_msgs/PoseStamped).
    #[arg(
        long = "ros-object-topic",
        value_name = "TOPIC",
        default_value = "world/object"
    )]
    pub object_topic: String,
    /// How long after a throw's last command the agent waits for the ball's landing, once the
    /// world reported its release (s; world time with a clock or in lockstep).
    #[arg(long = "ros-measure-timeout", value_name = "SECONDS", default_value = "3",
          value_parser = positive_seconds)]
    pub measure_timeout: Duration,
}

impl Ros2Args {
    /// The defaults of the flags, for a robot in `namespace` commanded in `mode`.
    pub fn new(namespace: &str, mode: Mode) -> Self {
        Self {
            domain: 0,
            namespace: namespace.into(),
            mode,
            joint_map: None,
            distro: Distro::Jazzy,
            node_name: "dmplab_agent".into(),
            state_topic: "joint_states".into(),
            command_topic: "forward_position_controller/commands".into(),
            trajectory_topic: "joint_trajectory_controller/joint_trajectory".into(),
            planned_topic: "dmplab/planned_trajectory".into(),
            commanded_topic: "dmplab/commanded".into(),
            max_state_age: Duration::from_millis(50),
            state_timeout: Duration::from_secs(5),
            settle_tolerance: 1e-6,
            settle_timeout: Duration::from_millis(200),
            reach_tolerance: 0.05,
            clock_topic: None,
            lockstep: false,
            gripper_topic: "gripper_controller/commands".into(),
            release_topic: "world/ball_release".into(),
            landing_topic: "world/ball_landing".into(),
            strike_topic: "world/strike".into(),
            object_topic: "world/object".into(),
            measure_timeout: Duration::from_secs(3),
        }
    }
}

fn parse_distro(text: &str) -> Result<Distro, String> {
    text.parse()
}

fn positive_finite(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("{text:?} is not a positive number")),
    }
}

fn positive_seconds(text: &str) -> Result<Duration, String> {
    let s = positive_finite(text)?;
    Duration::try_from_secs_f64(s).map_err(|e| format!("{text:?}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        ros2: Ros2Args,
    }

    /// The flags' defaults are `Ros2Args::new`'s, so code and command line agree.
    #[test]
    fn flag_defaults_equal_the_constructor() {
        let cli = Cli::try_parse_from(["x", "--ros-namespace", "/pa10"]).unwrap();
        assert_eq!(cli.ros2, Ros2Args::new("/pa10", Mode::Stream));
        let cli = Cli::try_parse_from([
            "x",
            "--ros-mode",
            "trajectory",
            "--ros-max-state-age",
            "0.1",
            "--ros-distro",
            "kilted",
            "--ros-lockstep",
            "--ros-clock-topic",
            "clock",
        ])
        .unwrap();
        assert!(cli.ros2.lockstep);
        assert_eq!(cli.ros2.clock_topic.as_deref(), Some("clock"));
        assert_eq!(cli.ros2.mode, Mode::Trajectory);
        assert_eq!(cli.ros2.max_state_age, Duration::from_millis(100));
        assert_eq!(cli.ros2.distro, Distro::Kilted);
        for bad in [
            ["x", "--ros-max-state-age", "0"],
            ["x", "--ros-distro", "humble"],
            ["x", "--ros-mode", "torque"],
            ["x", "--ros-measure-timeout", "-1"],
        ] {
            assert!(Cli::try_parse_from(bad).is_err(), "{bad:?}");
        }
    }
}
