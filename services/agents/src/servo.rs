//! The servo thread: one OS thread per agent that owns the backend and, once per servo period,
//! reads the robot, advances the running execution by one step and commands the joints.
//!
//! Nothing on this thread waits on the network. Plans arrive already validated (`plan.rs`);
//! target updates and re-generalized weights arrive on a channel drained at the start of each
//! tick; feedback and reports leave on channels to the async side, which publishes them. The
//! per-tick path (goal model, ABM step, command) does not allocate; feedback messages (50 Hz)
//! and reports do.

use crate::backend::{Backend, JointState, LimitViolation};
use crate::evaluate::{Outcome, landing};
use crate::plan::{INTEGRATOR, Plan};
use crate::record::Recorder;
use crate::tracking::Tracking;
use dmp::{PolicyStepper, StartState, Weights};
use dmplab_proto::codec::Format;
use dmplab_proto::v1::{self, ExecutionStatus};
use dmplab_robots::Kinematics;
use dmplab_robots::nalgebra::{DVector, Vector3};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// What the async side sends the servo thread.
#[derive(Debug)]
pub enum Command {
    /// Start a plan, preempting the running execution.
    Execute(Box<Plan>),
    /// A new value of the query (e.g. the object position from vision), with the ground truth
    /// when a simulation knows it.
    Target {
        query: Vec<f64>,
        truth: Option<Vector3<f64>>,
    },
    /// Re-generalized shape weights for the named request, and how long that took.
    Weights {
        request_id: String,
        query: Vec<f64>,
        weights: Weights,
        compute_us: f64,
    },
    /// A validated coaching update for the execution of `request_id`, swapped into its
    /// stepper at this tick (`service/coaching.rs`).
    Swap {
        request_id: String,
        swap: Box<Swap>,
    },
    /// The coaching session `request_id` ended: its execution completes.
    EndCoaching {
        request_id: String,
    },
    /// Record what the next execution of the recorder's request commands (discrete coaching,
    /// `service/record.rs`); sent just before its `Execute`.
    Record(Box<Recorder>),
    Shutdown,
}

/// New weights, Omega and goal for a running periodic execution (a coaching update). The
/// stepper keeps its state and phase, so the commanded position does not jump and the phase
/// runs on; z is rescaled with tau so the velocity stays continuous too
/// ([`dmp::Stepper::set_tau`]).
#[derive(Debug, Clone)]
pub struct Swap {
    pub weights: Weights,
    pub omega: f64,
    pub goal: Vec<f64>,
}

/// What the servo thread publishes, in the format of the policy it concerns.
#[derive(Debug, Clone)]
pub enum Event {
    Feedback(v1::ExecutionFeedback, Format),
    Report(Box<v1::ExecutionReport>, Format),
    /// A report whose execution recorded its commands: the async side stores them first.
    Recorded(Box<v1::ExecutionReport>, Format, Box<Recorder>),
}

/// The servo state the async side reads to validate a new plan.
#[derive(Debug, Clone)]
pub struct Snapshot {
    pub state: JointState,
    pub busy: bool,
    /// The query the running execution's weights were generalized for, and its request.
    pub weights_query: Option<(String, Vec<f64>)>,
}

/// Everything the servo thread owns.
pub struct Servo {
    pub robot: String,
    pub backend: Box<dyn Backend>,
    pub kinematics: Arc<dyn Kinematics>,
    pub feedback_hz: f64,
    pub commands: Receiver<Command>,
    pub feedback: tokio::sync::mpsc::Sender<Event>,
    pub reports: tokio::sync::mpsc::UnboundedSender<Event>,
    pub snapshot: Arc<Mutex<Snapshot>>,
}

#[derive(Clone)]
enum Stage {
    /// The move onto the DMP's start (`plan.approach`); `t` counts from its beginning.
    Approach {
        t: f64,
    },
    Moving(Box<PolicyStepper>),
    /// A Cartesian plan's validated joint path, at tick `k`.
    Playback {
        k: usize,
    },
}

/// One execution on the servo thread: the approach move, then the DMP. Public for the servo
/// benchmark and for backends that roll an execution out ahead of the servo
/// ([`Execution::rollout`]); agents drive it through [`Servo`].
#[derive(Clone)]
pub struct Execution {
    plan: Box<Plan>,
    stage: Stage,
    /// Time since the execution started (approach included).
    elapsed: f64,
    started: Instant,
    start_latency: f64,
    /// Latest query from the target stream, and whether it changed since the goal was set.
    query: Vec<f64>,
    query_changed: bool,
    truth: Option<Vector3<f64>>,
    goal: Vec<f64>,
    weights_query: Vec<f64>,
    released: Option<(Vector3<f64>, Vector3<f64>)>,
    /// The hand's (time, position, velocity) at the previous tick, to release a throw at its
    /// exact time by interpolating between the two ticks around it.
    previous_hand: Option<(f64, Vector3<f64>, Vector3<f64>)>,
    /// Drumming: the closest the hand came to the cymbal point during the last period (m).
    closest: f64,
    limit_events: Vec<v1::LimitEvent>,
    regeneralizations: u32,
    regeneralize_us: f64,
    /// Servo ticks executed.
    ticks: u64,
    /// Bumped whenever the future of the execution changes (goal moved, weights swapped);
    /// `announced` is the revision the backend was last told of.
    revision: u64,
    announced: u64,
    /// A coaching update that arrived during the approach, applied when the DMP starts.
    pending_swap: Option<Swap>,
    /// Records the commanded DMP ticks (discrete coaching).
    recorder: Option<Box<Recorder>>,
    /// Commanded against measured joint positions over the execution's ticks.
    tracking: Tracking,
}

impl Servo {
    /// Runs until [`Command::Shutdown`] or until the command channel closes.
    pub fn run(mut self) {
        let dt = self.backend.servo_period().as_secs_f64();
        let dof = self.backend.dof();
        let mut state = JointState::at_rest(vec![0.0; dof]);
        // The agent checked at start that the backend has a state; should it have gone since,
        // the first execution's first tick aborts on it.
        let _ = self.backend.read(&mut state);
        let mut command = state.position.clone();
        let mut velocity = vec![0.0; dof];
        let feedback_every = ((1.0 / self.feedback_hz.max(1e-3)) / dt).round().max(1.0) as u64;
        let mut active: Option<Execution> = None;
        let mut recorder: Option<Box<Recorder>> = None;
        let mut deadline = Instant::now();
        loop {
            loop {
                match self.commands.try_recv() {
                    Ok(Command::Shutdown) | Err(TryRecvError::Disconnected) => {
                        if let Some(e) = active.take() {
                            self.finish(e, &state, ExecutionStatus::Aborted, "agent stopped");
                        }
                        return;
                    }
                    Err(TryRecvError::Empty) => break,
                    Ok(Command::Execute(plan)) => {
                        if let Some(e) = active.take() {
                            let by = format!("preempted by request {}", plan.request_id);
                            self.finish(e, &state, ExecutionStatus::Preempted, &by);
                        }
                        match Execution::start(plan, &state, dt) {
                            Ok(mut e) => {
                                self.backend.execution_started();
                                if recorder
                                    .as_ref()
                                    .is_some_and(|r| r.request_id == e.plan.request_id)
                                {
                                    e.recorder = recorder.take();
                                }
                                active = Some(e)
                            }
                            Err((plan, message)) => self.reject(&plan, &state, &message),
                        }
                    }
                    Ok(Command::Swap { request_id, swap }) => {
                        if let Some(e) = active.as_mut()
                            && e.plan.request_id == request_id
                        {
                            e.swap(*swap);
                        }
                    }
                    Ok(Command::Record(r)) => recorder = Some(r),
                    Ok(Command::EndCoaching { request_id }) => {
                        if let Some(e) = active.take_if(|e| e.plan.request_id == request_id) {
                            self.finish(e, &state, ExecutionStatus::Completed, "coaching ended");
                        }
                    }
                    Ok(Command::Target { query, truth }) => {
                        if let Some(e) = active.as_mut() {
                            e.set_query(&query);
                            if truth.is_some() {
                                e.truth = truth;
                            }
                        }
                    }
                    Ok(Command::Weights {
                        request_id,
                        query,
                        weights,
                        compute_us,
                    }) => {
                        if let Some(e) = active.as_mut()
                            && e.plan.request_id == request_id
                            && let Stage::Moving(m) = &mut e.stage
                            && m.set_weights(weights).is_ok()
                        {
                            e.revision += 1;
                            e.weights_query = query;
                            e.regeneralizations += 1;
                            e.regeneralize_us += compute_us;
                        }
                    }
                }
            }

            let fresh = self.backend.read(&mut state);
            if let (Some(_), Err(reason)) = (&active, &fresh) {
                // No command from an old or missing state: the robot holds its last one.
                let e = active.take().expect("active execution");
                let message = format!("aborted: {reason}");
                self.finish(e, &state, ExecutionStatus::Aborted, &message);
            }
            if let Some(e) = active.as_mut() {
                // `command` still holds the previous tick's command of this execution.
                e.track(&state.position, &command);
                let done = e.advance(dt, &state, &mut command, &mut velocity);
                // Observed before it is commanded, so a release goes out with (just ahead
                // of) the command of its tick.
                if e.plan.outcome != Outcome::None
                    && e.observe(&*self.kinematics, &command, &velocity)
                {
                    self.backend.release();
                }
                if let Err(v) = self.backend.command(&command, &velocity) {
                    let e = active.take().expect("active execution");
                    self.abort_on_limit(e, &state, v);
                } else {
                    if e.announced != e.revision {
                        e.announced = e.revision;
                        self.backend.execution_changed(e, &state);
                    }
                    // Every execution's first tick is in the stream, so a subscriber sees
                    // where a preempting movement started.
                    if e.ticks == 1 || e.ticks.is_multiple_of(feedback_every) || done {
                        self.send_feedback(e, &command);
                    }
                    if done {
                        let e = active.take().expect("active execution");
                        match self.backend.settle(&command, &mut state) {
                            Ok(()) => self.finish(e, &state, ExecutionStatus::Completed, ""),
                            Err(reason) => {
                                let message = format!("aborted after the last command: {reason}");
                                self.finish(e, &state, ExecutionStatus::Aborted, &message);
                            }
                        }
                    }
                }
            }
            if let Ok(mut s) = self.snapshot.try_lock() {
                s.state.position.copy_from_slice(&state.position);
                s.state.velocity.copy_from_slice(&state.velocity);
                s.busy = active.is_some();
                match &active {
                    Some(e) => {
                        if s.weights_query
                            .as_ref()
                            .is_none_or(|(id, q)| id != &e.plan.request_id || q != &e.weights_query)
                        {
                            s.weights_query =
                                Some((e.plan.request_id.clone(), e.weights_query.clone()));
                        }
                    }
                    None => s.weights_query = None,
                }
            }
            self.backend.wait_tick(&mut deadline, active.is_some());
        }
    }

    fn send_feedback(&self, e: &Execution, command: &[f64]) {
        let ee = self.kinematics.forward(command);
        let phase = match (&e.stage, &e.plan.cartesian) {
            (Stage::Approach { .. }, _) => 1.0,
            (Stage::Moving(m), _) => m.phase(),
            (Stage::Playback { k }, Some(path)) => {
                path.phases.get(k.saturating_sub(1)).copied().unwrap_or(0.0)
            }
            (Stage::Playback { .. }, None) => 1.0,
        };
        let message = v1::ExecutionFeedback {
            robot: self.robot.clone(),
            request_id: e.plan.request_id.clone(),
            time: e.elapsed,
            phase,
            joint_positions: command.to_vec(),
            end_effector: ee.iter().copied().collect(),
        };
        // A full feedback queue drops this sample: the stream is best effort, reports are not.
        let _ = self
            .feedback
            .try_send(Event::Feedback(message, e.plan.format));
    }

    fn report(&self, plan: &Plan, state: &JointState) -> v1::ExecutionReport {
        v1::ExecutionReport {
            robot: self.robot.clone(),
            request_id: plan.request_id.clone(),
            task: plan.task.clone(),
            final_joints: state.position.clone(),
            final_end_effector: self
                .kinematics
                .forward(&state.position)
                .iter()
                .copied()
                .collect(),
            ..Default::default()
        }
    }

    fn send_report(&self, report: v1::ExecutionReport, format: Format) {
        let _ = self.reports.send(Event::Report(Box::new(report), format));
    }

    fn reject(&self, plan: &Plan, state: &JointState, message: &str) {
        let mut r = self.report(plan, state);
        r.status = ExecutionStatus::Rejected as i32;
        r.message = message.to_string();
        r.error = Some(dmplab_common::wire::error(
            v1::ErrorCode::InvalidArgument,
            message,
            "policy",
        ));
        self.send_report(r, plan.format);
    }

    fn abort_on_limit(&mut self, e: Execution, state: &JointState, v: LimitViolation) {
        let joint = self.kinematics.joint_names()[v.joint];
        let mut e = e;
        e.limit_events
            .push(crate::plan::limit_event(joint, &v, e.elapsed));
        let message = format!(
            "aborted: joint {joint} {} {:.4} beyond {:.4} at t = {:.3} s",
            v.kind.name(),
            v.value,
            v.bound,
            e.elapsed
        );
        self.finish(e, state, ExecutionStatus::Aborted, &message);
    }

    fn finish(
        &mut self,
        mut e: Execution,
        state: &JointState,
        status: ExecutionStatus,
        message: &str,
    ) {
        // What the world measured (a simulator or motion capture); it may step the world on
        // to the ball's landing, so the report's final state is the one after it.
        let mut measured = v1::ExecutionReport::default();
        let mut state = state.clone();
        let completed = status == ExecutionStatus::Completed;
        self.backend.measure(
            &e.plan.outcome,
            completed,
            &*self.kinematics,
            &mut state,
            &mut measured,
        );
        let state = &state;
        let mut r = self.report(&e.plan, state);
        r.measured_throw = measured.measured_throw.take();
        r.measured_strikes = measured.measured_strikes.take();
        r.measured_object = measured.measured_object.take();
        r.tracking = Some(e.tracking.report(self.kinematics.joint_names()));
        r.status = status as i32;
        r.message = message.to_string();
        r.duration = e.started.elapsed().as_secs_f64();
        r.start_latency = e.start_latency;
        r.limit_events = e.limit_events.clone();
        r.regeneralizations = e.regeneralizations;
        if e.regeneralizations > 0 {
            r.regeneralize_time_us = e.regeneralize_us / f64::from(e.regeneralizations);
        }
        if matches!(e.stage, Stage::Moving(_)) && matches!(e.plan.policy, dmp::Policy::Discrete(_))
        {
            r.joint_error = e
                .plan
                .joints
                .iter()
                .zip(&e.goal)
                .map(|(&j, g)| (state.position[j] - g).abs())
                .fold(0.0, f64::max);
        }
        if let Some(path) = &e.plan.cartesian {
            path.report(&mut r, &*self.kinematics, &state.position);
        }
        let hand = self.kinematics.forward(&state.position);
        match &e.plan.outcome {
            Outcome::None => {}
            Outcome::Reach { target } => {
                let target = e.truth.unwrap_or(*target);
                r.cartesian_error = (hand - target).norm();
                r.target = target.iter().copied().collect();
            }
            Outcome::Throw { target } => {
                r.target = target.iter().copied().collect();
                match e.released.and_then(|(p, v)| landing(p, v, target.z)) {
                    Some(p) => {
                        r.landing = p.iter().copied().collect();
                        r.miss = (p - target).norm();
                        r.cartesian_error = r.miss;
                    }
                    None if status == ExecutionStatus::Completed => {
                        r.message = "the ball never reached the target's height".into();
                        r.miss = f64::INFINITY;
                    }
                    None => {}
                }
            }
            Outcome::Drum { cymbal, .. } => {
                r.target = cymbal.iter().copied().collect();
                if e.closest.is_finite() {
                    r.cartesian_error = e.closest;
                }
            }
        }
        if !r.miss.is_finite() {
            r.miss = 0.0;
        }
        if status != ExecutionStatus::Preempted {
            // Idle from now on, and said so before the report leaves: a client that sends its
            // next policy on the report (a tour's next throw) must have it validated from the
            // final state with an approach onto its start, not as a preemption of a running
            // execution (busy) from a state of the last ticks. The tick's own snapshot update
            // below is a try_lock and comes after the report: on a loaded machine the next
            // policy overtook it and was rejected for a DMP started far from its y0.
            // (A preempted execution hands over to the next one, which stays busy.)
            let mut s = self.snapshot.lock().unwrap_or_else(|p| p.into_inner());
            s.state.position.copy_from_slice(&state.position);
            s.state.velocity.copy_from_slice(&state.velocity);
            s.busy = false;
            s.weights_query = None;
        }
        match e.recorder.take() {
            Some(rec) if status == ExecutionStatus::Completed && !rec.is_empty() => {
                let _ = self
                    .reports
                    .send(Event::Recorded(Box::new(r), e.plan.format, rec));
            }
            Some(_) => {
                r.record_error = Some(dmplab_common::wire::error(
                    v1::ErrorCode::InvalidArgument,
                    "the execution did not complete: nothing was recorded",
                    "request_id",
                ));
                self.send_report(r, e.plan.format);
            }
            None => self.send_report(r, e.plan.format),
        }
    }
}

impl Execution {
    /// Starts `plan` from `state`; the plan back with the reason when its stepper cannot be
    /// built.
    pub fn start(
        plan: Box<Plan>,
        state: &JointState,
        dt: f64,
    ) -> Result<Self, (Box<Plan>, String)> {
        let goal = match &plan.policy {
            dmp::Policy::Discrete(d) => dmp::Primitive::goal(d).to_vec(),
            dmp::Policy::Periodic(p) => dmp::Primitive::goal(p).to_vec(),
        };
        let stage = match plan.approach {
            Some(_) => Stage::Approach { t: 0.0 },
            None if plan.cartesian.is_some() => Stage::Playback { k: 0 },
            None => {
                let start = StartState {
                    position: plan.joints.iter().map(|&j| state.position[j]).collect(),
                    velocity: plan.joints.iter().map(|&j| state.velocity[j]).collect(),
                };
                match PolicyStepper::new(&plan.policy, INTEGRATOR, dt, &start) {
                    Ok(m) => Stage::Moving(Box::new(m)),
                    Err(e) => return Err((plan, e.to_string())),
                }
            }
        };
        Ok(Self {
            start_latency: plan.received.elapsed().as_secs_f64(),
            query: plan.query.clone(),
            weights_query: plan.query.clone(),
            query_changed: false,
            truth: None,
            goal,
            stage,
            elapsed: 0.0,
            started: Instant::now(),
            released: None,
            previous_hand: None,
            closest: f64::INFINITY,
            limit_events: Vec::new(),
            regeneralizations: 0,
            regeneralize_us: 0.0,
            ticks: 0,
            revision: 1,
            announced: 0,
            pending_swap: None,
            recorder: None,
            tracking: Tracking::default(),
            plan,
        })
    }

    /// Swaps a coaching update into the running stepper (at once) or, during the approach,
    /// when the DMP starts. A swap the stepper refuses (it was validated, so it cannot be
    /// malformed) is dropped.
    pub fn swap(&mut self, swap: Swap) {
        match &mut self.stage {
            Stage::Moving(m) => {
                let _ = m.set_weights(swap.weights);
                let _ = m.set_tau(1.0 / swap.omega);
                let _ = m.set_goal(&swap.goal);
                // The execution's future changed: a trajectory-sending backend re-sends it.
                self.revision += 1;
            }
            Stage::Approach { .. } => self.pending_swap = Some(swap),
            // A coaching stream drives periodic joint-space policies only; a Cartesian
            // playback runs the path it validated.
            Stage::Playback { .. } => {}
        }
    }

    /// A new query from the target stream: the goal follows at the next tick.
    pub fn set_query(&mut self, query: &[f64]) {
        if query.len() == self.query.len() {
            self.query.copy_from_slice(query);
            self.query_changed = true;
        }
    }

    /// One servo tick: writes the joint command; true when the execution is complete.
    pub fn advance(
        &mut self,
        dt: f64,
        state: &JointState,
        command: &mut [f64],
        velocity: &mut [f64],
    ) -> bool {
        command.copy_from_slice(&state.position);
        velocity.iter_mut().for_each(|v| *v = 0.0);
        self.elapsed += dt;
        self.ticks += 1;
        if let (Stage::Approach { t }, Some(approach)) = (&mut self.stage, &self.plan.approach) {
            *t = (*t + dt).min(approach.duration);
            for (segment, &j) in approach.segments.iter().zip(&self.plan.joints) {
                let b = segment.at(*t);
                command[j] = b.p;
                velocity[j] = b.v;
            }
            if *t >= approach.duration && self.plan.cartesian.is_some() {
                self.stage = Stage::Playback { k: 0 };
            } else if *t >= approach.duration {
                // The plan was validated from this very start, so the stepper builds.
                match PolicyStepper::new(&self.plan.policy, INTEGRATOR, dt, &approach.start) {
                    Ok(m) => self.stage = Stage::Moving(Box::new(m)),
                    Err(_) => return true,
                }
                if let Some(swap) = self.pending_swap.take() {
                    self.swap(swap);
                }
            }
            return false;
        }
        if let (Stage::Playback { k }, Some(path)) = (&mut self.stage, &self.plan.cartesian) {
            let done = path.play(*k, command, velocity);
            *k += 1;
            return done;
        }
        let Stage::Moving(motion) = &mut self.stage else {
            return true;
        };
        if self.query_changed {
            self.query_changed = false;
            if let Some(model) = &self.plan.goal_model
                && model.predict_mean_into(&self.query, &mut self.goal).is_ok()
                && motion.set_goal(&self.goal).is_ok()
            {
                self.revision += 1;
            }
        }
        motion.step();
        if let Some(r) = self.recorder.as_mut() {
            r.push(
                motion.time(),
                motion.position(),
                motion.velocity(),
                motion.acceleration(),
            );
        }
        for (d, &j) in self.plan.joints.iter().enumerate() {
            command[j] = motion.position()[d];
            velocity[j] = motion.velocity()[d];
        }
        motion.time() >= self.plan.duration - 0.5 * dt
    }

    /// The request this execution runs.
    pub fn request_id(&self) -> &str {
        &self.plan.request_id
    }

    /// The robot joints the policy drives (the others hold their position).
    pub fn joints(&self) -> &[usize] {
        &self.plan.joints
    }

    /// Rolls the rest of this execution out as the servo will run it if nothing changes (no
    /// new goal, no new weights), from `state` (the joints the policy does not drive hold
    /// their positions there): `visit(k, position, velocity)` for the commands of the next
    /// ticks, k = 1, 2, ..., up to the end of the movement or `max_ticks`. Returns the number of
    /// ticks visited. Allocates: call it off the servo thread, on a clone.
    pub fn rollout(
        mut self,
        dt: f64,
        state: &JointState,
        max_ticks: usize,
        mut visit: impl FnMut(usize, &[f64], &[f64]),
    ) -> usize {
        let mut command = state.position.clone();
        let mut velocity = vec![0.0; command.len()];
        for k in 1..=max_ticks {
            let done = self.advance(dt, state, &mut command, &mut velocity);
            visit(k, &command, &velocity);
            if done {
                return k;
            }
        }
        max_ticks
    }

    /// Adds this tick's measured joint positions against the previous tick's command to the
    /// execution's tracking error (nothing at its first tick: no command of its own yet).
    pub fn track(&mut self, measured: &[f64], previous_command: &[f64]) {
        if self.ticks > 0 {
            self.tracking.add(measured, previous_command);
        }
    }

    /// Task measurements that need the state of every tick: the release of a throw, the lowest
    /// point of the last drum stroke. True at the tick a throw releases the ball.
    fn observe(&mut self, kin: &dyn Kinematics, command: &[f64], velocity: &[f64]) -> bool {
        let Stage::Moving(motion) = &self.stage else {
            return false;
        };
        let t = motion.time();
        match &self.plan.outcome {
            Outcome::Throw { .. } => {
                let Some(release) = self.plan.release_time else {
                    return false;
                };
                if self.released.is_some() {
                    return false;
                }
                let p = kin.forward(command);
                let v = kin.jacobian(command) * DVector::from_column_slice(velocity);
                let v = Vector3::new(v[0], v[1], v[2]);
                if t >= release - 1e-12 {
                    self.released = Some(match self.previous_hand {
                        Some((t0, p0, v0)) if t > t0 => {
                            let a = ((release - t0) / (t - t0)).clamp(0.0, 1.0);
                            (p0 + (p - p0) * a, v0 + (v - v0) * a)
                        }
                        _ => (p, v),
                    });
                    return true;
                }
                self.previous_hand = Some((t, p, v));
            }
            Outcome::Drum { cymbal, .. } => {
                if let dmp::Policy::Periodic(p) = &self.plan.policy {
                    let period = std::f64::consts::TAU / p.omega();
                    if t >= self.plan.duration - period {
                        self.closest = self.closest.min((kin.forward(command) - cymbal).norm());
                    }
                }
            }
            _ => {}
        }
        false
    }
}

#[cfg(test)]
#[path = "servo_tests.rs"]
mod tests;
