//! Cross-service tests of the agents' `ros2` backend: an agent driving a fake ros2_control
//! robot over rmw_zenoh keys, both in one process. The robot is built on `dmplab-ros2`'s node
//! (its own node token, publishers and subscriptions, every message with an attachment): it
//! publishes `JointState`s under joint names of its own, in an order of its own, applies each
//! `Float64MultiArray` it receives as its new state (stream mode) and follows the newest
//! `JointTrajectory` by its stamp (trajectory mode, sample and hold). Policies come from a
//! library and a generalizer seeded with the seed catalogue's robot tasks.
//!
//! The independent check of the wire (rosbags and eclipse-zenoh decoding what the real
//! `dmplab agent --backend ros2` sends) is the pytest suite in tests/ros2.

use dmplab_agents::plan::{self, Robot};
use dmplab_agents::ros2::{JointMap, Mode, Ros2Args, Ros2Backend, Ros2Error};
use dmplab_agents::servo::Execution;
use dmplab_agents::{AgentConfig, JointState, RobotKind};
use dmplab_client::Client;
use dmplab_client::seed;
use dmplab_client::vision::{self, VisionStream};
use dmplab_proto::codec::{Format, encode};
use dmplab_proto::keys;
use dmplab_proto::v1::{self, ExecutionStatus};
use dmplab_robots::nalgebra::Vector3;
use dmplab_robots::vision::StereoVision;
use dmplab_ros2::msg::{self, Float64MultiArray, JointTrajectory};
use dmplab_ros2::{Attachment, Node, NodeOptions, Qos};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use zenoh::Session;

mod common;
use common::robot_lab::{Lab, execute, lab};
use common::{endpoint, open, port, wait_alive};

const NAMESPACE: &str = "/pa10";

fn now_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_nanos() as i64
}

/// What the fake robot received and where it is.
#[derive(Default)]
struct Seen {
    /// Float64MultiArray commands, controller order.
    commands: Vec<(Attachment, Vec<f64>)>,
    trajectories: Vec<JointTrajectory>,
    planned: Vec<JointTrajectory>,
    commanded: usize,
    /// Joint name -> position.
    position: HashMap<String, f64>,
}

/// A ros2_control robot on rmw_zenoh keys: `controller` are its command joints in order;
/// it publishes the joint states of `published` names (a different order, and possibly not
/// all of them).
struct FakeRobot {
    seen: Arc<Mutex<Seen>>,
    publishing: Arc<AtomicBool>,
    /// Whether received commands and trajectories move the joints (false: a robot whose
    /// controller does not act, e.g. stuck or in a fault state; it still records them).
    following: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
    endpoint: String,
    _session: Session,
}

impl FakeRobot {
    /// Each test's robot has a ROS domain of its own, so robots and agents of tests running at
    /// once cannot hear each other (gossip connects the sessions of one process).
    async fn start(
        domain: u32,
        controller: Vec<String>,
        published: Vec<String>,
        start: Vec<f64>,
    ) -> Self {
        Self::start_with(domain, controller, published, start, Controllers::Both).await
    }

    async fn start_with(
        domain: u32,
        controller: Vec<String>,
        published: Vec<String>,
        start: Vec<f64>,
        controllers: Controllers,
    ) -> Self {
        let endpoint = endpoint(port());
        let session = open(std::slice::from_ref(&endpoint), &[]).await;
        let seen = Arc::new(Mutex::new(Seen {
            position: controller.iter().cloned().zip(start).collect(),
            ..Default::default()
        }));
        let publishing = Arc::new(AtomicBool::new(true));
        let following = Arc::new(AtomicBool::new(true));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let flags = Flags {
                publishing: publishing.clone(),
                following: following.clone(),
                stop: stop.clone(),
            };
            let (session, seen) = (session.clone(), seen.clone());
            std::thread::spawn(move || {
                run_robot(
                    &session,
                    domain,
                    &controller,
                    &published,
                    controllers,
                    &seen,
                    &flags,
                )
            })
        };
        Self {
            seen,
            publishing,
            following,
            stop,
            thread: Some(thread),
            endpoint,
            _session: session,
        }
    }

    fn seen(&self) -> std::sync::MutexGuard<'_, Seen> {
        self.seen.lock().unwrap()
    }
}

impl Drop for FakeRobot {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Which command topics the fake robot's controllers subscribe to.
#[derive(Clone, Copy, PartialEq)]
enum Controllers {
    /// forward_position_controller and joint_trajectory_controller (every mode works).
    Both,
    /// Neither: a robot whose controllers are not active publishes only its state.
    None,
}

/// The fake robot's switches, shared with its test.
struct Flags {
    publishing: Arc<AtomicBool>,
    following: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
}

fn run_robot(
    session: &Session,
    domain: u32,
    controller: &[String],
    published: &[String],
    controllers: Controllers,
    seen: &Mutex<Seen>,
    flags: &Flags,
) {
    let (publishing, following, stop) = (&*flags.publishing, &*flags.following, &*flags.stop);
    let options = NodeOptions {
        domain_id: domain,
        ..NodeOptions::new(NAMESPACE, "controller_manager")
    };
    let node = Node::new(session, options).unwrap();
    let mut states = node
        .publisher::<msg::JointState>("joint_states", Qos::default())
        .unwrap();
    let deep = Qos::keep_last(10_000);
    let (command_topic, trajectory_topic) = match controllers {
        Controllers::Both => (
            "forward_position_controller/commands",
            "joint_trajectory_controller/joint_trajectory",
        ),
        Controllers::None => ("inactive/commands", "inactive/joint_trajectory"),
    };
    let commands = node
        .subscriber::<Float64MultiArray>(command_topic, deep)
        .unwrap();
    let trajectories = node
        .subscriber::<JointTrajectory>(trajectory_topic, deep)
        .unwrap();
    let planned = node
        .subscriber::<JointTrajectory>("dmplab/planned_trajectory", deep)
        .unwrap();
    let commanded = node
        .subscriber::<msg::JointState>("dmplab/commanded", deep)
        .unwrap();
    let mut active: Option<(i64, JointTrajectory)> = None;
    while !stop.load(Ordering::Relaxed) {
        {
            let mut s = seen.lock().unwrap();
            while let Ok(Some(r)) = commands.try_recv() {
                let r = r.expect("a valid command");
                if following.load(Ordering::Relaxed) {
                    for (name, &p) in controller.iter().zip(&r.message.data) {
                        s.position.insert(name.clone(), p);
                    }
                }
                s.commands.push((r.attachment, r.message.data));
            }
            while let Ok(Some(r)) = trajectories.try_recv() {
                let t = r.expect("a valid trajectory").message;
                let stamp = t.header.stamp.as_nanos();
                active = Some((if stamp == 0 { now_ns() } else { stamp }, t.clone()));
                s.trajectories.push(t);
            }
            while let Ok(Some(r)) = planned.try_recv() {
                s.planned
                    .push(r.expect("a valid planned trajectory").message);
            }
            while let Ok(Some(r)) = commanded.try_recv() {
                r.expect("a valid commanded state");
                s.commanded += 1;
            }
            if let Some((t0, t)) = active
                .as_ref()
                .filter(|_| following.load(Ordering::Relaxed))
            {
                let now = now_ns();
                let reached = t
                    .points
                    .iter()
                    .take_while(|p| {
                        let d = p.time_from_start;
                        t0 + i64::from(d.sec) * 1_000_000_000 + i64::from(d.nanosec) <= now
                    })
                    .last();
                if let Some(p) = reached {
                    for (name, &q) in t.joint_names.iter().zip(&p.positions) {
                        s.position.insert(name.clone(), q);
                    }
                }
            }
            if publishing.load(Ordering::Relaxed) {
                let position = published
                    .iter()
                    .map(|n| s.position.get(n).copied().unwrap_or(0.0))
                    .collect();
                let stamp = msg::Time::from_nanos(now_ns());
                states
                    .publish(&msg::JointState {
                        header: msg::Header {
                            stamp,
                            frame_id: String::new(),
                        },
                        name: published.to_vec(),
                        position,
                        velocity: vec![],
                        effort: vec![],
                    })
                    .unwrap();
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// The arm's controller: the seven PA-10 joints under the robot's own names, then a gripper
/// the model does not have.
fn arm_map() -> (JointMap, Vec<String>) {
    let model = RobotKind::Arm.kinematics();
    let mut text = String::new();
    let mut controller = Vec::new();
    for name in model.joint_names() {
        let robot = format!("pa10_{}", name.to_lowercase());
        text.push_str(&format!("{robot} = {name}\n"));
        controller.push(robot);
    }
    text.push_str("gripper\n");
    controller.push("gripper".into());
    (JointMap::parse(&text).unwrap(), controller)
}

/// Library + generalizer + a client, and the robot's session.
/// An agent with the ros2 backend on a session connected to the library and the robot.
async fn ros2_agent(
    lab: &Lab,
    robot: &FakeRobot,
    kind: RobotKind,
    id: &str,
    args: Ros2Args,
    map: JointMap,
) -> Result<(dmplab_agents::AgentService, Session), Ros2Error> {
    let session = open(&[], &[lab.library_endpoint.clone(), robot.endpoint.clone()]).await;
    let s = session.clone();
    let backend = tokio::task::spawn_blocking(move || Ros2Backend::connect(&s, &args, &map, kind))
        .await
        .unwrap()?;
    let agent = dmplab_agents::serve_with(
        session.clone(),
        AgentConfig::new(kind, id),
        Box::new(backend),
    )
    .await
    .unwrap();
    wait_alive(&lab.client, "agent", id).await;
    Ok((agent, session))
}

async fn policy(lab: &Lab, task: &str, query: &[f64], id: &str) -> v1::Policy {
    Client::new(lab.client.clone())
        .generalize(&v1::GeneralizeRequest {
            task: task.into(),
            query: query.to_vec(),
            request_id: id.into(),
            ..Default::default()
        })
        .await
        .unwrap()
}

fn status(r: &v1::ExecutionReport) -> ExecutionStatus {
    ExecutionStatus::try_from(r.status).unwrap()
}

/// Every command the agent will send for `p` on an idle `kind` robot at rest at `start`, as
/// the agent validates and executes it offline (the approach, then the DMP).
fn offline_commands(kind: RobotKind, p: &v1::Policy, start: &[f64]) -> Vec<(Vec<f64>, Vec<f64>)> {
    let kinematics = kind.kinematics();
    let settings = kind.settings();
    let robot = Robot {
        kinematics: &*kinematics,
        limits: kinematics.limits(),
        dt: kind.servo_period().as_secs_f64(),
        executes_periodic: kind.executes_periodic(),
        settings: &settings,
    };
    let state = JointState::at_rest(start.to_vec());
    let plan = plan::prepare(p, &robot, &state, false, Format::Protobuf, Instant::now()).unwrap();
    let e = Execution::start(Box::new(plan), &state, robot.dt)
        .map_err(|(_, m)| m)
        .unwrap();
    let mut out = Vec::new();
    e.rollout(robot.dt, &state, 1_000_000, |_, q, v| {
        out.push((q.to_vec(), v.to_vec()))
    });
    out
}

/// Controller order (model joints then the gripper) -> model order.
fn model_part(controller_values: &[f64], dof: usize) -> &[f64] {
    &controller_values[..dof]
}

fn assert_close(a: &[f64], b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= tol, "{what}[{i}]: {x} vs {y}");
    }
}

/// Test flags: the fake robot tracks exactly, so the report may wait for the state that equals
/// the last command (settle tolerance 1e-12, for up to 5 s: on a loaded machine the last
/// replacing trajectory can reach the robot seconds late); states may be up to 0.5 s old (the
/// stale-state test runs with the 50 ms default).
fn test_args(mode: Mode, domain: u32) -> Ros2Args {
    Ros2Args {
        settle_tolerance: 1e-12,
        settle_timeout: Duration::from_secs(5),
        max_state_age: Duration::from_millis(500),
        domain,
        ..Ros2Args::new(NAMESPACE, mode)
    }
}

async fn throw_policy(lab: &Lab, id: &str) -> v1::Policy {
    // An in-between landing point of the seed's throws.
    let seed = seed::arm_throw().unwrap();
    let (a, b) = (&seed.examples[0].query, &seed.examples[1].query);
    let q: Vec<f64> = a.iter().zip(b).map(|(x, y)| 0.5 * (x + y)).collect();
    policy(lab, "arm-throw", &q, id).await
}

/// Stream mode: the throw runs on the robot through the forward command controller; the
/// report is COMPLETED with the final joints of the offline execution to 1e-9 rad; every
/// command the robot got is the offline execution's command of some tick, in order, with
/// rising sequence numbers, the last one the final; the gripper (not a model joint) is held where it was; the planned rollout
/// and the commanded set-points are on the robot's dmplab topics.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn stream_mode_completes_with_the_offline_rollouts_final_joints() {
    let lab = lab("ros2-stream", &[seed::arm_throw]).await;
    let (map, controller) = arm_map();
    let home = RobotKind::Arm.kinematics().home();
    let mut start = home.clone();
    start.push(0.25); // the gripper
    let mut published = controller.clone();
    published.reverse();
    let robot = FakeRobot::start(11, controller, published, start).await;
    let (_agent, _s) = ros2_agent(
        &lab,
        &robot,
        RobotKind::Arm,
        "arm-stream",
        test_args(Mode::Stream, 11),
        map,
    )
    .await
    .unwrap();
    let p = throw_policy(&lab, "stream-1").await;
    let r = execute(&lab, "arm-stream", &p).await;
    assert_eq!(status(&r), ExecutionStatus::Completed, "{}", r.message);

    let offline = offline_commands(RobotKind::Arm, &p, &home);
    let (last, _) = offline.last().unwrap();
    assert_close(&r.final_joints, last, 1e-9, "final joints");
    let seen = robot.seen();
    assert!(!seen.commands.is_empty());
    let mut k = 0;
    let mut sequence = 0;
    for (i, (a, c)) in seen.commands.iter().enumerate() {
        // Stream commands are best effort (rmw_zenoh drops them under congestion, as the
        // next one supersedes them): the numbers rise, by one unless a command was dropped.
        assert!(
            a.sequence_number > sequence,
            "sequence numbers rise: {} after {sequence}",
            a.sequence_number
        );
        sequence = a.sequence_number;
        assert_eq!(c.len(), 8, "one value per controller joint");
        assert_eq!(c[7], 0.25, "the gripper is held");
        let found = offline[k..]
            .iter()
            .position(|(q, _)| model_part(c, 7) == q.as_slice())
            .unwrap_or_else(|| panic!("command {i} is not an offline command after tick {k}"));
        k += found + 1;
    }
    assert_eq!(
        model_part(&seen.commands.last().unwrap().1, 7),
        last.as_slice()
    );
    assert!(
        seen.commands.windows(2).all(|w| w[0].0.gid == w[1].0.gid),
        "one GID"
    );
    assert_eq!(
        seen.trajectories.len(),
        0,
        "stream mode sends no JointTrajectory"
    );
    // The planned rollout (sent once: no goal change) ends where the execution ended.
    let planned = seen.planned.last().expect("a planned trajectory");
    assert_eq!(planned.points.len(), offline.len());
    assert_close(
        model_part(&planned.points.last().unwrap().positions, 7),
        last,
        0.0,
        "planned end",
    );
    assert!(seen.commanded > 0, "commanded set-points published");
}

/// Trajectory mode: the joint trajectory controller gets one JointTrajectory whose points are
/// the offline execution's commands at their times ((k + 1) servo periods after the stamp),
/// and the report is COMPLETED at the trajectory's end.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn trajectory_mode_sends_the_validated_rollout() {
    let lab = lab("ros2-trajectory", &[seed::arm_throw]).await;
    let (map, controller) = arm_map();
    let home = RobotKind::Arm.kinematics().home();
    let mut start = home.clone();
    start.push(0.25);
    let robot = FakeRobot::start(12, controller.clone(), controller, start).await;
    let (_agent, _s) = ros2_agent(
        &lab,
        &robot,
        RobotKind::Arm,
        "arm-trajectory",
        test_args(Mode::Trajectory, 12),
        map,
    )
    .await
    .unwrap();
    let p = throw_policy(&lab, "trajectory-1").await;
    let sent_after = now_ns();
    let r = execute(&lab, "arm-trajectory", &p).await;
    assert_eq!(status(&r), ExecutionStatus::Completed, "{}", r.message);

    let offline = offline_commands(RobotKind::Arm, &p, &home);
    let seen = robot.seen();
    assert_eq!(
        seen.commands.len(),
        0,
        "trajectory mode sends no Float64MultiArray"
    );
    assert_eq!(
        seen.trajectories.len(),
        1,
        "no goal change: one trajectory ({} planned, {} set-points seen; report: {})",
        seen.planned.len(),
        seen.commanded,
        r.message
    );
    let t = &seen.trajectories[0];
    assert!(
        t.header.stamp.as_nanos() >= sent_after,
        "stamped when it starts"
    );
    assert_eq!(t.points.len(), offline.len());
    let dt_ns = RobotKind::Arm.servo_period().as_nanos() as i64;
    for (k, (point, (q, v))) in t.points.iter().zip(&offline).enumerate() {
        let at = i64::from(point.time_from_start.sec) * 1_000_000_000
            + i64::from(point.time_from_start.nanosec);
        assert_eq!(at, (k as i64 + 1) * dt_ns, "point {k} time");
        assert_close(model_part(&point.positions, 7), q, 1e-9, "positions");
        assert_close(model_part(&point.velocities, 7), v, 1e-9, "velocities");
        assert_eq!(point.positions[7], 0.25, "the gripper is held");
    }
    assert_close(
        &r.final_joints,
        &offline.last().unwrap().0,
        1e-9,
        "final joints",
    );
    assert_eq!(seen.planned.len(), 1);
    assert_eq!(
        &seen.planned[0], t,
        "the planned trajectory is the one executed"
    );
}

/// The humanoid follows a moving object in trajectory mode: every goal change re-sends the
/// rest of the rollout with a later stamp, so the controller replaces the running trajectory;
/// the last trajectory ends elsewhere than the first, and the report's final joints are its end.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_moving_goal_sends_replacing_trajectories() {
    let lab = lab("ros2-follow", &[seed::humanoid_reach]).await;
    let kind = RobotKind::Humanoid;
    let names: Vec<String> = kind
        .kinematics()
        .joint_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    let map = JointMap::identity(kind.kinematics().joint_names());
    let robot = FakeRobot::start(13, names.clone(), names, kind.kinematics().home()).await;
    let (_agent, _s) = ros2_agent(
        &lab,
        &robot,
        kind,
        "humanoid-follow",
        test_args(Mode::Trajectory, 13),
        map,
    )
    .await
    .unwrap();
    let vision_model = StereoVision::cbi();
    let examples = seed::humanoid_reach().unwrap().examples;
    let (qa, qb) = (&examples[0].query, &examples[1].query);
    let truth = |q: &[f64]| vision::true_position(&vision_model, &Vector3::new(q[0], q[1], q[2]));
    let (a, b) = (truth(qa), truth(qb));
    let _stream = VisionStream::start(
        lab.client.clone(),
        "humanoid-follow",
        vision::slide(a, b),
        30.0,
        Duration::from_secs(10),
    );
    let q: Vec<f64> = vision::estimate(&vision_model, &a)
        .iter()
        .copied()
        .collect();
    let p = policy(&lab, "humanoid-reach", &q, "follow-1").await;
    let r = execute(&lab, "humanoid-follow", &p).await;
    assert_eq!(status(&r), ExecutionStatus::Completed, "{}", r.message);
    let seen = robot.seen();
    let t = &seen.trajectories;
    assert!(
        t.len() >= 2,
        "{} trajectories: the goal change sent none",
        t.len()
    );
    assert!(
        t.windows(2)
            .all(|w| w[1].header.stamp.as_nanos() > w[0].header.stamp.as_nanos()),
        "each replacing trajectory starts later"
    );
    let end = |t: &JointTrajectory| t.points.last().unwrap().positions.clone();
    let moved = end(&t[0])
        .iter()
        .zip(end(t.last().unwrap()))
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(
        moved > 1e-3,
        "the goal moved the trajectory's end by only {moved} rad"
    );
    assert_close(
        &r.final_joints,
        &end(t.last().unwrap()),
        1e-9,
        "final joints",
    );
}

/// A robot that stops publishing joint states mid-execution: the agent (50 ms default bound)
/// ends the execution as ABORTED naming the state's age, and sends no command after that.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_stale_joint_state_aborts_the_execution() {
    let lab = lab("ros2-stale", &[seed::arm_throw]).await;
    let (map, controller) = arm_map();
    let mut start = RobotKind::Arm.kinematics().home();
    start.push(0.25);
    let robot = FakeRobot::start(14, controller.clone(), controller, start).await;
    let (_agent, _s) = ros2_agent(
        &lab,
        &robot,
        RobotKind::Arm,
        "arm-stale",
        Ros2Args {
            domain: 14,
            ..Ros2Args::new(NAMESPACE, Mode::Stream)
        },
        map,
    )
    .await
    .unwrap();
    let p = throw_policy(&lab, "stale-1").await;
    let put = {
        let client = lab.client.clone();
        let p = p.clone();
        tokio::spawn(async move {
            client
                .put(
                    keys::robot_trajectory("arm-stale"),
                    encode(Format::Protobuf, &p),
                )
                .encoding(zenoh::bytes::Encoding::APPLICATION_PROTOBUF)
                .await
                .unwrap()
        })
    };
    put.await.unwrap();
    // Once the robot has moved a little, it goes silent.
    for _ in 0..2000 {
        if robot.seen().commands.len() >= 20 {
            break;
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    assert!(
        robot.seen().commands.len() >= 20,
        "the execution never started"
    );
    robot.publishing.store(false, Ordering::Relaxed);
    let r = lab
        .reports
        .wait("stale-1", Duration::from_secs(60))
        .await
        .expect("a report");
    assert_eq!(status(&r), ExecutionStatus::Aborted, "{}", r.message);
    assert!(
        r.message.contains("joint state") && r.message.contains("bound 50.0 ms"),
        "{}",
        r.message
    );
    // A set-point the publisher thread sent before the abort may land after the report; let
    // those arrive, then no more may come.
    tokio::time::sleep(Duration::from_millis(100)).await;
    let after = robot.seen().commands.len();
    tokio::time::sleep(Duration::from_millis(300)).await;
    assert_eq!(
        robot.seen().commands.len(),
        after,
        "commands after the abort"
    );
}

/// A robot whose joint states lack a model joint (E1): the backend refuses to start, naming
/// it; one that publishes nothing: no joint state within the wait.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_missing_joint_or_state_is_an_error_at_start() {
    let lab = lab("ros2-missing", &[]).await;
    let (map, controller) = arm_map();
    let mut start = RobotKind::Arm.kinematics().home();
    start.push(0.0);
    let published: Vec<String> = controller
        .iter()
        .filter(|n| *n != "pa10_e1")
        .cloned()
        .collect();
    let robot = FakeRobot::start(15, controller.clone(), published, start.clone()).await;
    let args = Ros2Args {
        state_timeout: Duration::from_secs(1),
        domain: 15,
        ..Ros2Args::new(NAMESPACE, Mode::Stream)
    };
    match ros2_agent(
        &lab,
        &robot,
        RobotKind::Arm,
        "arm-missing",
        args.clone(),
        map.clone(),
    )
    .await
    {
        Err(Ros2Error::MissingJoints { missing, .. }) => assert_eq!(missing, ["pa10_e1"]),
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("an agent started without joint E1"),
    }
    // Gone, or the agent would hear it through gossip.
    drop(robot);
    let silent = FakeRobot::start(15, controller.clone(), controller, start).await;
    silent.publishing.store(false, Ordering::Relaxed);
    match ros2_agent(&lab, &silent, RobotKind::Arm, "arm-missing", args, map).await {
        Err(Ros2Error::NoState { topic, .. }) => assert_eq!(topic, "/pa10/joint_states"),
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("an agent started without a joint state"),
    }
    assert!(
        silent.seen().commands.is_empty(),
        "no command without a state"
    );
}

/// A robot whose controllers are not active publishes its state but subscribes to no command
/// topic: the backend refuses to start in either mode, naming the topic it would command, so
/// no execution is sent into the void.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_robot_without_an_active_controller_is_an_error_at_start() {
    let lab = lab("ros2-no-controller", &[]).await;
    let (map, controller) = arm_map();
    let mut start = RobotKind::Arm.kinematics().home();
    start.push(0.0);
    let robot =
        FakeRobot::start_with(16, controller.clone(), controller, start, Controllers::None).await;
    for (mode, topic) in [
        (Mode::Stream, "/pa10/forward_position_controller/commands"),
        (
            Mode::Trajectory,
            "/pa10/joint_trajectory_controller/joint_trajectory",
        ),
    ] {
        let args = Ros2Args {
            state_timeout: Duration::from_secs(1),
            domain: 16,
            ..Ros2Args::new(NAMESPACE, mode)
        };
        match ros2_agent(&lab, &robot, RobotKind::Arm, "arm-idle", args, map.clone()).await {
            Err(Ros2Error::NoController { topic: t, .. }) => assert_eq!(t, topic),
            Err(e) => panic!("{mode:?}: {e}"),
            Ok(_) => panic!("{mode:?}: an agent started with no controller listening"),
        }
    }
}

/// A robot that receives every command but does not move (its controller does not act): once
/// the settle time is up the joints are far beyond the reach tolerance from the last command,
/// so the report is ABORTED naming the joint and the offset, not COMPLETED.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_robot_that_does_not_follow_ends_the_execution_aborted() {
    let lab = lab("ros2-stuck", &[seed::arm_throw]).await;
    let (map, controller) = arm_map();
    let mut start = RobotKind::Arm.kinematics().home();
    start.push(0.25);
    let robot = FakeRobot::start(17, controller.clone(), controller, start).await;
    robot.following.store(false, Ordering::Relaxed);
    let (_agent, _s) = ros2_agent(
        &lab,
        &robot,
        RobotKind::Arm,
        "arm-stuck",
        Ros2Args {
            settle_timeout: Duration::from_millis(300),
            ..test_args(Mode::Stream, 17)
        },
        map,
    )
    .await
    .unwrap();
    let p = throw_policy(&lab, "stuck-1").await;
    let r = execute(&lab, "arm-stuck", &p).await;
    assert_eq!(status(&r), ExecutionStatus::Aborted, "{}", r.message);
    assert!(
        r.message.contains("did not reach the last command")
            && r.message.contains("reach tolerance 0.05 rad"),
        "{}",
        r.message
    );
    assert!(
        !robot.seen().commands.is_empty(),
        "the robot received the commands"
    );
}
