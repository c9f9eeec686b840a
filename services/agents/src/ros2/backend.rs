//! [`Ros2Backend`]: the [`Backend`] of a ROS 2 robot; what runs on the servo thread (copies
//! into and out of the workers' shared buffers, no network I/O) and the start-up checks.

use super::joint_map::{JointMap, JointMapError};
use super::workers::{
    self, Job, Latest, Outbox, Pending, Planner, SetPointPublishers, Shared, StateMapper, Wanted,
    lock,
};
use super::world::{self, Sources, WorldSubscribers};
use super::{Mode, Ros2Args};
use crate::backend::{
    Backend, JointState, LimitViolation, StateError, check_limits, wall_clock_tick,
};
use crate::evaluate::Outcome;
use crate::robot::RobotKind;
use crate::servo::Execution;
use dmplab_proto::v1;
use dmplab_robots::{JointLimit, Kinematics};
use dmplab_ros2::msg::{self, JointTrajectory};
use dmplab_ros2::{Node, NodeError, NodeOptions, Qos};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Most points of one JointTrajectory (at 500 Hz, 400 s of movement; the agent's validation
/// bounds keep executions far shorter).
const MAX_POINTS: usize = 200_000;
/// How long the joint trajectory controller takes to stop when the agent aborts.
const STOP_TIME: Duration = Duration::from_millis(100);

/// Why the backend could not start.
#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    #[error(transparent)]
    JointMap(#[from] JointMapError),
    #[error("ROS 2 node: {0}")]
    Node(#[from] NodeError),
    #[error("no JointState on {topic} within {waited:?}")]
    NoState { topic: String, waited: Duration },
    #[error(
        "the JointStates on {topic} lack joints {} (they name: {})",
        missing.join(", "),
        seen.join(", ")
    )]
    MissingJoints {
        topic: String,
        missing: Vec<String>,
        seen: Vec<String>,
    },
    #[error("no usable JointState on {topic} within {waited:?}: {problem}")]
    BadState {
        topic: String,
        waited: Duration,
        problem: String,
    },
    /// Nothing subscribes to the command topic: the controller the mode drives
    /// (forward_position_controller or joint_trajectory_controller) is not active, or listens
    /// elsewhere. Commands sent now would be lost while the robot reports its state.
    #[error(
        "nothing subscribes to {topic} within {waited:?} (is the controller active and listening there?)"
    )]
    NoController { topic: String, waited: Duration },
    #[error("starting a backend thread: {0}")]
    Thread(#[from] std::io::Error),
    #[error("--ros-lockstep needs --ros-mode stream (a lockstep world steps on each command)")]
    LockstepNeedsStream,
}

/// The ROS name of a subscription's topic (`/pa10/joint_states`), for messages a person
/// reads and the sources of the measured report fields.
fn ros_name<M: dmplab_ros2::Message>(s: &dmplab_ros2::Subscriber<M>) -> String {
    s.token()
        .topic
        .as_ref()
        .map_or_else(|| s.key_expr().to_string(), |t| t.topic.clone())
}

/// The ROS name of a publisher's topic, like [`ros_name`].
fn publisher_name<M: dmplab_ros2::Message>(p: &dmplab_ros2::Publisher<M>) -> String {
    p.token()
        .topic
        .as_ref()
        .map_or_else(|| p.key_expr().to_string(), |t| t.topic.clone())
}

/// A robot running ros2_control on rmw_zenoh, commanded in `stream` or `trajectory` mode.
pub struct Ros2Backend {
    mode: Mode,
    limits: Vec<JointLimit>,
    period: Duration,
    max_age: Duration,
    settle_tolerance: f64,
    settle_timeout: Duration,
    reach_tolerance: f64,
    /// The model's joint names, for messages.
    joint_names: Vec<String>,
    state_topic: String,
    shared: Arc<Shared>,
    outbox: Arc<Outbox>,
    /// Simulated time: ages from the clock topic, settle and measurement bounds in world time.
    clock: bool,
    lockstep: bool,
    state_timeout: Duration,
    measure_timeout: Duration,
    /// The stamp (ns) of the state the servo last read, and of the state the last command
    /// answered (lockstep: one command per state).
    tick_stamp: i64,
    commanded_stamp: Option<i64>,
    /// Lockstep: no newer state came within the state timeout after a command.
    stalled: Option<Duration>,
    /// World time (ns) the running execution started at: its measurements are from then on.
    execution_start: i64,
    sources: Sources,
    /// Controller joint i is model joint `model_index[i]`, or held.
    model_index: Vec<Option<usize>>,
    jobs: Option<Sender<Job>>,
    /// The last command sent (model order), the first point of a re-sent trajectory.
    last: (Vec<f64>, Vec<f64>),
    /// A trajectory is (or may be) running on the controller.
    trajectory_running: bool,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
    _node: Node,
}

impl Ros2Backend {
    /// Declares the agent's node, its subscription and publishers on `session`, waits for a
    /// complete joint state (every model joint and every held joint, finite) and starts the
    /// worker threads. Blocking: call it off the async workers (`spawn_blocking`).
    pub fn connect(
        session: &zenoh::Session,
        args: &Ros2Args,
        map: &JointMap,
        kind: RobotKind,
    ) -> Result<Self, Ros2Error> {
        if args.lockstep && args.mode != Mode::Stream {
            return Err(Ros2Error::LockstepNeedsStream);
        }
        let kinematics = kind.kinematics();
        let model: Vec<&str> = kinematics.joint_names().to_vec();
        let resolved = map.resolve(&model)?;
        let node = Node::new(
            session,
            NodeOptions {
                domain_id: args.domain,
                namespace: args.namespace.clone(),
                name: args.node_name.clone(),
                distro: args.distro,
                attachment: None,
            },
        )?;
        let subscriber = node.subscriber::<msg::JointState>(&args.state_topic, Qos::default())?;
        let state_topic = ros_name(&subscriber);
        // Drained at every joint state: the default depth (10) holds a step's measurements.
        let deep = Qos::default();
        let world_subs = WorldSubscribers {
            clock: match &args.clock_topic {
                Some(t) => Some(node.subscriber::<msg::Clock>(t, Qos::default())?),
                None => None,
            },
            release: node.subscriber::<msg::Odometry>(&args.release_topic, deep)?,
            landing: node.subscriber::<msg::PointStamped>(&args.landing_topic, deep)?,
            strike: node.subscriber::<msg::PointStamped>(&args.strike_topic, deep)?,
            object: node.subscriber::<msg::PoseStamped>(&args.object_topic, deep)?,
        };
        let sources = Sources {
            release: ros_name(&world_subs.release),
            landing: ros_name(&world_subs.landing),
            strike: ros_name(&world_subs.strike),
            object: ros_name(&world_subs.object),
        };
        // One-shot messages (a release, a whole rollout) are published keep-all: rmw_zenoh
        // then blocks rather than drops under congestion (reliable + keep-all = congestion
        // control Block), on the publisher and planner threads, never the servo's. Streams
        // (set-points, commanded states) are superseded by their next sample and stay
        // keep-last, except in lockstep: there the world steps only on a command it received,
        // and one dropped under congestion would freeze it until --ros-state-timeout.
        let once = Qos::keep_all();
        let commands_qos = if args.lockstep { once } else { Qos::default() };
        let gripper = node.publisher::<msg::Float64MultiArray>(&args.gripper_topic, once)?;
        let planned = node.publisher::<JointTrajectory>(&args.planned_topic, once)?;
        let commanded = node.publisher::<msg::JointState>(&args.commanded_topic, Qos::default())?;
        let (command, controller) = match args.mode {
            Mode::Stream => (
                Some(node.publisher::<msg::Float64MultiArray>(&args.command_topic, commands_qos)?),
                None,
            ),
            Mode::Trajectory => (
                None,
                Some(node.publisher::<JointTrajectory>(&args.trajectory_topic, once)?),
            ),
        };

        // The first complete state, on this thread; then the state thread takes over.
        let held_names: Vec<String> = resolved
            .controller
            .iter()
            .zip(&resolved.model_index)
            .filter(|(_, m)| m.is_none())
            .map(|(n, _)| n.clone())
            .collect();
        let mut names = resolved.robot_names.clone();
        names.extend(held_names.iter().cloned());
        let mut mapper = StateMapper::new(Wanted {
            names,
            model_dof: model.len(),
        });
        let mut latest = Latest::default();
        let deadline = Instant::now() + args.state_timeout;
        let mut seen: Option<(Vec<String>, String)> = None;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(match seen {
                    None => Ros2Error::NoState {
                        topic: state_topic,
                        waited: args.state_timeout,
                    },
                    Some((names, _)) if !mapper.missing().is_empty() => Ros2Error::MissingJoints {
                        topic: state_topic,
                        missing: mapper.missing().to_vec(),
                        seen: names,
                    },
                    Some((_, problem)) => Ros2Error::BadState {
                        topic: state_topic,
                        waited: args.state_timeout,
                        problem,
                    },
                });
            }
            match subscriber.recv_timeout(left)? {
                None => continue,
                Some(Err(e)) => seen = Some((Vec::new(), e.to_string())),
                Some(Ok(r)) => match mapper.apply(&r.message, &mut latest) {
                    Ok(()) => {
                        latest.at = Some(Instant::now());
                        latest.stamp_ns = r.message.header.stamp.as_nanos();
                        latest.received = 1;
                        break;
                    }
                    Err(problem) => seen = Some((r.message.name.clone(), problem)),
                },
            }
        }

        // The controller must listen before anything is commanded: a command published before
        // Zenoh matched its subscriber is lost, and a lost JointTrajectory is a whole execution
        // the robot never makes. Bounded by what is left of the state timeout.
        let listening = |p: &dyn Fn() -> Result<bool, NodeError>| -> Result<bool, Ros2Error> {
            loop {
                if p()? {
                    return Ok(true);
                }
                if Instant::now() >= deadline {
                    return Ok(false);
                }
                std::thread::sleep(Duration::from_millis(2));
            }
        };
        let (topic, matched) = match (&command, &controller) {
            (Some(c), _) => (publisher_name(c), listening(&|| c.has_subscribers())?),
            (_, Some(c)) => (publisher_name(c), listening(&|| c.has_subscribers())?),
            (None, None) => (String::new(), true),
        };
        if !matched {
            return Err(Ros2Error::NoController {
                topic,
                waited: args.state_timeout,
            });
        }

        // Held joints stay where they were now.
        let mut held = vec![0.0; resolved.controller.len()];
        let mut h = latest.held.iter();
        for (i, m) in resolved.model_index.iter().enumerate() {
            if m.is_none() {
                held[i] = *h.next().expect("one held value per held joint");
            }
        }
        let to_controller = |model_values: &[f64], held_value: &dyn Fn(usize) -> f64| {
            resolved
                .model_index
                .iter()
                .enumerate()
                .map(|(i, m)| m.map_or_else(|| held_value(i), |m| model_values[m]))
                .collect::<Vec<f64>>()
        };
        let outbox = Arc::new(Outbox {
            pending: Mutex::new(Pending {
                seq: 0,
                position: to_controller(&latest.position, &|i| held[i]),
                velocity: vec![0.0; resolved.controller.len()],
                release: false,
                stop: false,
            }),
            ready: Condvar::new(),
        });
        let last = (latest.position.clone(), vec![0.0; model.len()]);
        let tick_stamp = latest.stamp_ns;
        let shared = Arc::new(Shared {
            latest: Mutex::new(latest),
            fresh: Condvar::new(),
        });
        let stop = Arc::new(AtomicBool::new(false));
        let (jobs, job_rx) = std::sync::mpsc::channel();
        let limits = kinematics.limits().to_vec();
        let period = kind.servo_period();
        let mut threads = Vec::new();
        {
            let (shared, stop) = (shared.clone(), stop.clone());
            threads.push(
                std::thread::Builder::new()
                    .name("ros2-state".into())
                    .spawn(move || {
                        workers::state_thread(subscriber, world_subs, mapper, shared, stop)
                    })?,
            );
        }
        {
            let outbox = outbox.clone();
            let out = SetPointPublishers {
                command,
                commanded,
                gripper,
                names: resolved.controller.clone(),
            };
            threads.push(
                std::thread::Builder::new()
                    .name("ros2-publish".into())
                    .spawn(move || workers::publisher_thread(outbox, out))?,
            );
        }
        {
            let planner = Planner {
                planned,
                controller,
                names: resolved.controller.clone(),
                model_index: resolved.model_index.clone(),
                held,
                limits: limits.clone(),
                period_ns: i64::try_from(period.as_nanos()).unwrap_or(i64::MAX),
                max_points: MAX_POINTS,
                stop_time: STOP_TIME,
            };
            threads.push(
                std::thread::Builder::new()
                    .name("ros2-plan".into())
                    .spawn(move || workers::planner_thread(job_rx, planner))?,
            );
        }
        Ok(Self {
            mode: args.mode,
            limits,
            period,
            max_age: args.max_state_age,
            settle_tolerance: args.settle_tolerance,
            settle_timeout: args.settle_timeout,
            reach_tolerance: args.reach_tolerance,
            joint_names: model.iter().map(|n| n.to_string()).collect(),
            state_topic,
            shared,
            outbox,
            clock: args.clock_topic.is_some(),
            lockstep: args.lockstep,
            state_timeout: args.state_timeout,
            measure_timeout: args.measure_timeout,
            tick_stamp,
            commanded_stamp: None,
            stalled: None,
            execution_start: tick_stamp,
            sources,
            model_index: resolved.model_index,
            jobs: Some(jobs),
            last,
            trajectory_running: false,
            stop,
            threads,
            _node: node,
        })
    }

    /// Stops a running trajectory on the controller (trajectory mode): the arm decelerates to
    /// rest near the last command.
    fn hold(&mut self) {
        if self.mode == Mode::Trajectory
            && self.trajectory_running
            && let Some(jobs) = &self.jobs
        {
            self.trajectory_running = false;
            let _ = jobs.send(Job::Hold {
                last: self.last.clone(),
            });
        }
    }
}

impl Ros2Backend {
    /// Lockstep: waits (wall clock, at most the state timeout) until a state newer than the
    /// one the last command answered has arrived. False on timeout, which the next
    /// [`Backend::read`] reports.
    fn wait_newer(&mut self) -> bool {
        let Some(answered) = self.commanded_stamp else {
            return true;
        };
        let deadline = Instant::now() + self.state_timeout;
        let mut l = lock(&self.shared.latest);
        while l.stamp_ns <= answered {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                drop(l);
                self.stalled = Some(self.state_timeout);
                return false;
            }
            l = match self.shared.fresh.wait_timeout(l, left) {
                Ok((g, _)) => g,
                Err(e) => e.into_inner().0,
            };
        }
        true
    }

    /// Sends the last command again, at rest (lockstep: the world steps while the agent
    /// settles or waits for a measurement).
    fn send_last(&mut self) {
        if self.lockstep {
            self.commanded_stamp = Some(self.tick_stamp);
        }
        {
            let mut p = lock(&self.outbox.pending);
            p.velocity.iter_mut().for_each(|v| *v = 0.0);
            p.seq += 1;
        }
        self.outbox.ready.notify_one();
    }

    /// Why the newest state cannot be used, if it cannot.
    fn stale(&self, l: &Latest) -> Option<String> {
        let Some(at) = l.at else {
            return Some(format!("no joint state on {} yet", self.state_topic));
        };
        let wall = at.elapsed();
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        if !(self.clock || self.lockstep) {
            return (wall > self.max_age).then(|| {
                format!(
                    "the joint state on {} is {:.1} ms old (bound {:.1} ms)",
                    self.state_topic,
                    ms(wall),
                    ms(self.max_age)
                )
            });
        }
        if wall > self.state_timeout {
            return Some(format!(
                "no joint state on {} for {:.1} s of wall time (bound {:.1} s): has the simulator stopped?",
                self.state_topic,
                wall.as_secs_f64(),
                self.state_timeout.as_secs_f64()
            ));
        }
        // Simulated time: how far the world's clock has run past the state.
        let age_ns = l
            .clock_ns
            .map_or(0, |c| c.saturating_sub(l.stamp_ns))
            .max(0);
        let age = Duration::from_nanos(age_ns.unsigned_abs());
        (age > self.max_age).then(|| {
            format!(
                "the joint state on {} is {:.1} ms old in simulated time (bound {:.1} ms)",
                self.state_topic,
                ms(age),
                ms(self.max_age)
            )
        })
    }

    /// Lockstep: steps the world (the last command, once per state) while a ball released
    /// during this execution is in flight, at most the measurement timeout of world time.
    /// Free-running: waits for the landing, at most the timeout of wall time.
    fn await_landing(&mut self, state: &mut JointState) {
        let start = self.tick_stamp;
        let bound = i64::try_from(self.measure_timeout.as_nanos()).unwrap_or(i64::MAX);
        let wall_deadline = Instant::now() + self.measure_timeout;
        loop {
            if !lock(&self.shared.latest)
                .world
                .in_flight(self.execution_start)
            {
                return;
            }
            if self.lockstep {
                if self.tick_stamp.saturating_sub(start) >= bound {
                    return;
                }
                self.send_last();
                if !self.wait_newer() {
                    return;
                }
            } else {
                if Instant::now() >= wall_deadline {
                    return;
                }
                std::thread::sleep(Duration::from_millis(1));
            }
            if self.read(state).is_err() {
                return;
            }
        }
    }
}

impl Ros2Backend {
    /// The end of a settle that ran out of time: the robot is `worst.1` rad from the last
    /// command on model joint `worst.0` (an index into the model's joints). Within the reach tolerance it is a servo's steady
    /// lag (gravity against a PD gain, friction) and the execution completed; beyond, the
    /// robot did not follow the commands and the report must not say COMPLETED.
    fn reached(&self, (joint, off): (usize, f64)) -> Result<(), StateError> {
        if off <= self.reach_tolerance {
            return Ok(());
        }
        Err(StateError(format!(
            "the robot did not reach the last command: {} stopped {off:.4} rad from it after \
             {:?} (reach tolerance {} rad, --ros-reach-tolerance)",
            self.joint_names
                .get(joint)
                .map_or("a joint", String::as_str),
            self.settle_timeout,
            self.reach_tolerance
        )))
    }
}

impl Backend for Ros2Backend {
    fn dof(&self) -> usize {
        self.limits.len()
    }

    fn limits(&self) -> &[JointLimit] {
        &self.limits
    }

    fn servo_period(&self) -> Duration {
        self.period
    }

    fn read(&mut self, state: &mut JointState) -> Result<(), StateError> {
        let problem = match self.stalled.take() {
            Some(waited) => Some(format!(
                "no joint state on {} newer than the last command within {:.1} s (lockstep): has the simulator stopped?",
                self.state_topic,
                waited.as_secs_f64()
            )),
            None => {
                let l = lock(&self.shared.latest);
                let problem = self.stale(&l);
                if problem.is_none() {
                    state.position.copy_from_slice(&l.position);
                    state.velocity.copy_from_slice(&l.velocity);
                    self.tick_stamp = l.stamp_ns;
                }
                problem
            }
        };
        match problem {
            None => Ok(()),
            Some(problem) => {
                self.hold();
                Err(StateError(problem))
            }
        }
    }

    fn command(&mut self, position: &[f64], velocity: &[f64]) -> Result<(), LimitViolation> {
        if let Some(v) = check_limits(&self.limits, position, velocity) {
            self.hold();
            return Err(v);
        }
        self.last.0.copy_from_slice(position);
        self.last.1.copy_from_slice(velocity);
        let send = if self.lockstep {
            // One command per state: a second one for the same state would be taken for the
            // next step's.
            let fresh = self.commanded_stamp != Some(self.tick_stamp);
            self.commanded_stamp = Some(self.tick_stamp);
            fresh
        } else {
            true
        };
        {
            let mut p = lock(&self.outbox.pending);
            for (i, m) in self.model_index.iter().enumerate() {
                if let Some(m) = *m {
                    p.position[i] = position[m];
                    p.velocity[i] = velocity[m];
                }
            }
            if send {
                p.seq += 1;
            }
        }
        if send {
            self.outbox.ready.notify_one();
        }
        Ok(())
    }

    fn settle(&mut self, commanded: &[f64], state: &mut JointState) -> Result<(), StateError> {
        self.trajectory_running = false;
        let off = |state: &JointState| {
            state
                .position
                .iter()
                .zip(commanded)
                .map(|(a, b)| (a - b).abs())
                .enumerate()
                .fold(
                    (0, 0.0),
                    |worst, (j, d)| if d > worst.1 { (j, d) } else { worst },
                )
        };
        if self.lockstep {
            // The world steps only on commands: the last one again for each state, until a
            // state is close enough or the settle time has passed in world time.
            let start = self.tick_stamp;
            let bound = i64::try_from(self.settle_timeout.as_nanos()).unwrap_or(i64::MAX);
            loop {
                self.wait_newer();
                self.read(state)?;
                if off(state).1 <= self.settle_tolerance {
                    return Ok(());
                }
                if self.tick_stamp.saturating_sub(start) >= bound {
                    return self.reached(off(state));
                }
                self.send_last();
            }
        }
        let deadline = Instant::now() + self.settle_timeout;
        loop {
            self.read(state)?;
            if off(state).1 <= self.settle_tolerance {
                return Ok(());
            }
            if Instant::now() >= deadline {
                return self.reached(off(state));
            }
            std::thread::sleep(Duration::from_micros(500));
        }
    }

    fn execution_changed(&mut self, execution: &Execution, state: &JointState) {
        let Some(jobs) = &self.jobs else { return };
        self.trajectory_running = self.mode == Mode::Trajectory;
        let _ = jobs.send(Job::Plan {
            execution: Box::new(execution.clone()),
            state: state.clone(),
            first: self.last.clone(),
            stamp_ns: workers::now_ns(),
        });
    }

    fn wait_tick(&mut self, deadline: &mut Instant, busy: bool) {
        if self.lockstep && busy {
            // The world's next state is the next tick.
            self.wait_newer();
            *deadline = Instant::now();
        } else {
            wall_clock_tick(deadline, self.period);
        }
    }

    fn execution_started(&mut self) {
        self.execution_start = self.tick_stamp;
    }

    fn release(&mut self) {
        lock(&self.outbox.pending).release = true;
    }

    fn measure(
        &mut self,
        outcome: &Outcome,
        completed: bool,
        kinematics: &dyn Kinematics,
        state: &mut JointState,
        report: &mut v1::ExecutionReport,
    ) {
        if completed && matches!(outcome, Outcome::Throw { .. }) {
            self.await_landing(state);
        }
        let l = lock(&self.shared.latest);
        let since = self.execution_start;
        match outcome {
            Outcome::Throw { target } => {
                report.measured_throw = world::throw(&l.world, since, target, &self.sources);
            }
            Outcome::Drum { cymbal, .. } => {
                report.measured_strikes =
                    world::strikes(&l.world, since, l.stamp_ns, cymbal, &self.sources);
            }
            Outcome::Reach { .. } => {
                let hand = kinematics.forward(&state.position);
                report.measured_object = world::object(&l.world, &hand, &self.sources);
            }
            Outcome::None => {}
        }
    }
}

impl Drop for Ros2Backend {
    fn drop(&mut self) {
        self.hold();
        // Closing the job channel ends the planner after the jobs queued (a hold included).
        self.jobs = None;
        lock(&self.outbox.pending).stop = true;
        self.outbox.ready.notify_all();
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}
