//! [`Ros2Backend`]: the [`Backend`] of a ROS 2 robot; what runs on the servo thread (copies
//! into and out of the workers' shared buffers, no network I/O) and the start-up checks.

use super::joint_map::{JointMap, JointMapError};
use super::workers::{
    self, Job, Latest, Outbox, Pending, Planner, SetPointPublishers, StateMapper, Wanted, lock,
};
use super::{Mode, Ros2Args};
use crate::backend::{Backend, JointState, LimitViolation, StateError, check_limits};
use crate::robot::RobotKind;
use crate::servo::Execution;
use dmplab_robots::JointLimit;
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
    #[error("starting a backend thread: {0}")]
    Thread(#[from] std::io::Error),
}

/// A robot running ros2_control on rmw_zenoh, commanded in `stream` or `trajectory` mode.
pub struct Ros2Backend {
    mode: Mode,
    limits: Vec<JointLimit>,
    period: Duration,
    max_age: Duration,
    settle_tolerance: f64,
    settle_timeout: Duration,
    state_topic: String,
    latest: Arc<Mutex<Latest>>,
    outbox: Arc<Outbox>,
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
        // The ROS name (`/pa10/joint_states`), for messages a person reads.
        let state_topic = subscriber
            .token()
            .topic
            .as_ref()
            .map_or_else(|| subscriber.key_expr().to_string(), |t| t.topic.clone());
        let planned = node.publisher::<JointTrajectory>(&args.planned_topic, Qos::default())?;
        let commanded = node.publisher::<msg::JointState>(&args.commanded_topic, Qos::default())?;
        let (command, controller) = match args.mode {
            Mode::Stream => (
                Some(
                    node.publisher::<msg::Float64MultiArray>(&args.command_topic, Qos::default())?,
                ),
                None,
            ),
            Mode::Trajectory => (
                None,
                Some(node.publisher::<JointTrajectory>(&args.trajectory_topic, Qos::default())?),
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
                        latest.received = 1;
                        break;
                    }
                    Err(problem) => seen = Some((r.message.name.clone(), problem)),
                },
            }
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
                stop: false,
            }),
            ready: Condvar::new(),
        });
        let last = (latest.position.clone(), vec![0.0; model.len()]);
        let latest = Arc::new(Mutex::new(latest));
        let stop = Arc::new(AtomicBool::new(false));
        let (jobs, job_rx) = std::sync::mpsc::channel();
        let limits = kinematics.limits().to_vec();
        let period = kind.servo_period();
        let mut threads = Vec::new();
        {
            let (latest, stop) = (latest.clone(), stop.clone());
            threads.push(
                std::thread::Builder::new()
                    .name("ros2-state".into())
                    .spawn(move || workers::state_thread(subscriber, mapper, latest, stop))?,
            );
        }
        {
            let outbox = outbox.clone();
            let out = SetPointPublishers {
                command,
                commanded,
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
            state_topic,
            latest,
            outbox,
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
        let stale = {
            let l = lock(&self.latest);
            match l.at {
                None => Some(None),
                Some(at) => {
                    let age = at.elapsed();
                    if age > self.max_age {
                        Some(Some(age))
                    } else {
                        state.position.copy_from_slice(&l.position);
                        state.velocity.copy_from_slice(&l.velocity);
                        None
                    }
                }
            }
        };
        match stale {
            None => Ok(()),
            Some(age) => {
                self.hold();
                Err(StateError(match age {
                    None => format!("no joint state on {} yet", self.state_topic),
                    Some(age) => format!(
                        "the joint state on {} is {:.1} ms old (bound {:.1} ms)",
                        self.state_topic,
                        age.as_secs_f64() * 1e3,
                        self.max_age.as_secs_f64() * 1e3
                    ),
                }))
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
        {
            let mut p = lock(&self.outbox.pending);
            for (i, m) in self.model_index.iter().enumerate() {
                if let Some(m) = *m {
                    p.position[i] = position[m];
                    p.velocity[i] = velocity[m];
                }
            }
            p.seq += 1;
        }
        self.outbox.ready.notify_one();
        Ok(())
    }

    fn settle(&mut self, commanded: &[f64], state: &mut JointState) -> Result<(), StateError> {
        self.trajectory_running = false;
        let deadline = Instant::now() + self.settle_timeout;
        loop {
            self.read(state)?;
            let off = state
                .position
                .iter()
                .zip(commanded)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            if off <= self.settle_tolerance || Instant::now() >= deadline {
                return Ok(());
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
