//! The agent's Zenoh shell: trajectories and targets in, feedback and reports out.
//!
//! - `dmplab/robots/<id>/trajectory` (Policy): validated off the receive path and off the servo
//!   thread (`plan.rs`, bounded by the agent's `ValidationBounds`), several at once, then handed
//!   to the servo thread in arrival order, preempting the running execution (`intake.rs`: a
//!   policy validated after a later one was executed, or cancelled by it, gets a PREEMPTED
//!   report). A policy that does not decode or fails validation gets a REJECTED report with the
//!   typed error. So a policy that is slow to validate never delays a later one.
//! - `dmplab/robots/<id>/target` (TargetUpdate): the new query goes to the servo thread, which
//!   moves the goal through the policy's GPR goal model at the next tick (no round trip). When
//!   the query has moved far from the one the running weights were generalized for, the agent
//!   re-generalizes w itself from the task's model (the generalizer's model cache, embedded here:
//!   fetched once per library version) and swaps them in (Section III-C updates the goal only;
//!   re-generalizing the weights as well goes beyond it).
//! - `dmplab/robots/<id>/coaching` (CoachUpdate): the policy a coaching session is learning,
//!   executed while it changes (`service/coaching.rs`).
//! - `dmplab/robots/<id>/feedback` (ExecutionFeedback, ~50 Hz) and `.../report`
//!   (ExecutionReport, one per request), in the format the policy came in.

use crate::backend::{Backend, JointState, SimRobot};
use crate::intake::{Intake, Ticket};
use crate::plan::{self, Rejection, Robot};
use crate::robot::{AgentSettings, RobotKind};
use crate::servo::{Command, Event, Servo, Snapshot};
use dmplab_client::Client;
use dmplab_common::Limits;
use dmplab_common::limits::Payload;
use dmplab_common::payload;
use dmplab_common::wire;
use dmplab_generalizer::model::{ModelCache, follow_changes};
use dmplab_proto::codec::{Format, encode};
use dmplab_proto::keys;
use dmplab_proto::v1::{self, ExecutionStatus};
use dmplab_robots::Kinematics;
use dmplab_robots::nalgebra::Vector3;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;
use tracing::{info, warn};
use zenoh::Session;

mod coaching;
mod record;

/// Which robot to drive and how.
#[derive(Debug, Clone)]
pub struct AgentConfig {
    pub kind: RobotKind,
    /// The robot's id: its key chunk in `dmplab/robots/<id>/...`.
    pub id: String,
    pub settings: AgentSettings,
    /// Size limits on the policies and target updates the agent accepts.
    pub limits: Limits,
}

impl AgentConfig {
    pub fn new(kind: RobotKind, id: &str) -> Self {
        Self {
            kind,
            id: id.to_string(),
            settings: kind.settings(),
            limits: Limits::default(),
        }
    }
}

/// A running agent; dropping it stops the servo thread and the subscriptions.
pub struct AgentService {
    commands: std::sync::mpsc::Sender<Command>,
    servo: Option<std::thread::JoinHandle<()>>,
    tasks: Vec<tokio::task::JoinHandle<()>>,
    _token: zenoh::liveliness::LivelinessToken,
}

impl AgentService {
    /// Stops the agent: the running execution ends with an ABORTED report.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        let _ = self.commands.send(Command::Shutdown);
        if let Some(t) = self.servo.take() {
            let _ = t.join();
        }
        for t in &self.tasks {
            t.abort();
        }
    }
}

impl Drop for AgentService {
    fn drop(&mut self) {
        self.shutdown();
    }
}

struct Shared {
    config: AgentConfig,
    kinematics: Arc<dyn Kinematics>,
    limits: Vec<dmplab_robots::JointLimit>,
    dt: f64,
    commands: Mutex<std::sync::mpsc::Sender<Command>>,
    snapshot: Arc<Mutex<Snapshot>>,
    reports: tokio::sync::mpsc::UnboundedSender<Event>,
    /// The running plan's task and options, for re-generalization.
    running: Mutex<Option<(String, dmp::QueryOptions)>>,
    regeneralizing: AtomicBool,
    client: Client,
    models: ModelCache,
    intake: Intake,
    coaching: coaching::Coaching,
    recordings: record::Pending,
}

/// Starts an agent on the simulated robot of `config.kind`.
pub async fn serve(session: Session, config: AgentConfig) -> anyhow::Result<AgentService> {
    let kinematics = config.kind.kinematics();
    let backend = SimRobot::new(
        kinematics.limits().to_vec(),
        config.kind.servo_period(),
        kinematics.home(),
    );
    serve_with(session, config, Box::new(backend)).await
}

/// Starts an agent driving `backend` (a real driver or [`SimRobot`]).
/// Refuses an invalid robot id and validation bounds that fail
/// [`ValidationBounds::check`](crate::plan::ValidationBounds::check) before it declares anything.
pub async fn serve_with(
    session: Session,
    config: AgentConfig,
    mut backend: Box<dyn Backend>,
) -> anyhow::Result<AgentService> {
    keys::check_id("robot id", &config.id)?;
    config.settings.validation.check()?;
    let kinematics = config.kind.kinematics();
    anyhow::ensure!(
        backend.dof() == kinematics.dof(),
        "the backend drives {} joints, the {} model has {}",
        backend.dof(),
        config.kind.name(),
        kinematics.dof()
    );
    let z = |e: zenoh::Error| anyhow::anyhow!("{e}");
    let mut state = JointState::at_rest(vec![0.0; backend.dof()]);
    backend
        .read(&mut state)
        .map_err(|e| anyhow::anyhow!("the robot's joint state: {e}"))?;
    let snapshot = Arc::new(Mutex::new(Snapshot {
        state,
        busy: false,
        weights_query: None,
    }));
    let (commands, command_rx) = std::sync::mpsc::channel();
    let (feedback_tx, mut feedback_rx) = tokio::sync::mpsc::channel(256);
    let (report_tx, mut report_rx) = tokio::sync::mpsc::unbounded_channel();
    let limits = backend.limits().to_vec();
    let dt = backend.servo_period().as_secs_f64();
    let servo = Servo {
        robot: config.id.clone(),
        backend,
        kinematics: kinematics.clone(),
        feedback_hz: config.settings.feedback_hz,
        commands: command_rx,
        feedback: feedback_tx,
        reports: report_tx.clone(),
        snapshot: snapshot.clone(),
    };
    let servo = std::thread::Builder::new()
        .name(format!("servo-{}", config.id))
        .spawn(move || servo.run())?;

    let shared = Arc::new(Shared {
        kinematics,
        limits,
        dt,
        client: Client::new(session.clone()),
        commands: Mutex::new(commands.clone()),
        snapshot,
        reports: report_tx,
        running: Mutex::new(None),
        regeneralizing: AtomicBool::new(false),
        models: ModelCache::new(config.limits.max_cached_models),
        intake: Intake::new(config.settings.validation.max_in_flight),
        coaching: Default::default(),
        recordings: Default::default(),
        config,
    });
    let id = shared.config.id.clone();
    let mut tasks = Vec::new();

    // Out: feedback and reports, each in its policy's format.
    {
        let session = session.clone();
        let shared = shared.clone();
        let (feedback_key, report_key) = (keys::robot_feedback(&id), keys::robot_report(&id));
        tasks.push(tokio::spawn(async move {
            loop {
                let event = tokio::select! {
                    biased;
                    Some(e) = report_rx.recv() => e,
                    Some(e) = feedback_rx.recv() => e,
                    else => break,
                };
                let (key, bytes, format) = match event {
                    Event::Feedback(mut m, f) => {
                        dmplab_common::finite::feedback_for_wire(&mut m);
                        (&feedback_key, encode(f, &m), f)
                    }
                    Event::Report(mut m, f) => {
                        dmplab_common::finite::report_for_wire(&mut m);
                        (&report_key, encode(f, m.as_ref()), f)
                    }
                    Event::Recorded(m, f, recorder) => {
                        // Store what it commanded first, then report (service/record.rs).
                        let (shared, session, key) =
                            (shared.clone(), session.clone(), report_key.clone());
                        tokio::spawn(async move {
                            let mut m = shared.store_recording(*m, recorder).await;
                            dmplab_common::finite::report_for_wire(&mut m);
                            let _ = session
                                .put(key, encode(f, &m))
                                .encoding(payload::encoding(f))
                                .await;
                        });
                        continue;
                    }
                };
                if let Err(e) = session
                    .put(key.as_str(), bytes)
                    .encoding(payload::encoding(format))
                    .await
                {
                    warn!(key, error = %e, "publish failed");
                }
            }
        }));
    }

    // In: trajectories, admitted in arrival order and validated off the receive path.
    let trajectories = session
        .declare_subscriber(keys::robot_trajectory(&id))
        .await
        .map_err(z)?;
    {
        let shared = shared.clone();
        tasks.push(tokio::spawn(async move {
            while let Ok(sample) = trajectories.recv_async().await {
                let received = Instant::now();
                let (format, decoded) = payload::decode_within::<v1::Policy>(
                    sample.encoding(),
                    Some(sample.payload()),
                    &shared.config.limits,
                    Payload::Policy,
                );
                match decoded {
                    Err(e) => shared.reject("", "", format, e, None),
                    Ok(policy) if let Err(e) = shared.config.limits.check_policy(&policy) => {
                        shared.reject(&policy.request_id, &policy.task, format, e, None)
                    }
                    Ok(policy) => {
                        let ticket = shared.intake.admit();
                        tokio::spawn(shared.clone().accept(policy, format, received, ticket));
                    }
                }
            }
        }));
    }

    // In: target updates (the query moving, e.g. from vision).
    let targets = session
        .declare_subscriber(keys::robot_target(&id))
        .await
        .map_err(z)?;
    {
        let shared = shared.clone();
        tasks.push(tokio::spawn(async move {
            while let Ok(sample) = targets.recv_async().await {
                let (_, decoded) = payload::decode_within::<v1::TargetUpdate>(
                    sample.encoding(),
                    Some(sample.payload()),
                    &shared.config.limits,
                    Payload::Target,
                );
                match decoded.and_then(|u| shared.config.limits.check_target(&u).map(|()| u)) {
                    Ok(update) => shared.clone().target(update),
                    Err(e) => warn!(error = e.message, "target update ignored"),
                }
            }
        }));
    }

    // In: coaching streams and record requests (service/coaching.rs, service/record.rs).
    tasks.push(coaching::subscribe(&session, shared.clone()).await?);
    tasks.push(record::subscribe(&session, shared.clone()).await?);

    // Library changes retire cached task models (used for re-generalization).
    {
        let shared = shared.clone();
        tasks.push(
            follow_changes(&session, move |event| {
                shared.models.on_change(&event, &shared.client)
            })
            .await
            .map_err(z)?,
        );
    }

    let token = session
        .liveliness()
        .declare_token(keys::alive("agent", &id))
        .await
        .map_err(z)?;
    info!(robot = id, kind = shared.config.kind.name(), "agent ready");
    Ok(AgentService {
        commands,
        servo: Some(servo),
        tasks,
        _token: token,
    })
}

impl Shared {
    fn send(&self, command: Command) {
        let tx = self.commands.lock().unwrap_or_else(|p| p.into_inner());
        let _ = tx.send(command);
    }

    async fn accept(
        self: Arc<Self>,
        policy: v1::Policy,
        format: Format,
        received: Instant,
        ticket: Ticket,
    ) {
        let (request_id, task) = (policy.request_id.clone(), policy.task.clone());
        let this = self.clone();
        let cancelled = ticket.cancelled.clone();
        let prepared = tokio::task::spawn_blocking(move || {
            let (state, busy) = {
                let s = this.snapshot.lock().unwrap_or_else(|p| p.into_inner());
                (s.state.clone(), s.busy)
            };
            let robot = Robot {
                kinematics: &*this.kinematics,
                limits: &this.limits,
                dt: this.dt,
                executes_periodic: this.config.kind.executes_periodic(),
                settings: &this.config.settings,
            };
            let plan = plan::prepare_cancellable(
                &policy, &robot, &state, busy, format, received, &cancelled,
            );
            (policy, plan)
        })
        .await;
        match prepared {
            Ok((policy, Ok(plan))) => {
                let executed = self.intake.validated(&ticket, || {
                    *self.running.lock().unwrap_or_else(|p| p.into_inner()) =
                        Some((plan.task.clone(), plan.options));
                    self.attach_recording(&plan);
                    self.send(Command::Execute(Box::new(plan)));
                });
                if !executed {
                    self.superseded(&policy, format);
                }
            }
            Ok((policy, Err(rejection))) => {
                self.intake.failed(&ticket);
                let Rejection {
                    error,
                    limit,
                    cancelled,
                } = *rejection;
                if cancelled {
                    self.superseded(&policy, format);
                } else {
                    self.reject(&policy.request_id, &policy.task, format, error, limit)
                }
            }
            Err(e) => {
                self.intake.failed(&ticket);
                self.reject(
                    &request_id,
                    &task,
                    format,
                    wire::error(
                        v1::ErrorCode::Internal,
                        format!("validating the policy failed: {e}"),
                        "",
                    ),
                    None,
                )
            }
        }
    }

    /// The report of a policy a later one preempted before it started.
    fn superseded(&self, policy: &v1::Policy, format: Format) {
        let report = v1::ExecutionReport {
            robot: self.config.id.clone(),
            request_id: policy.request_id.clone(),
            task: policy.task.clone(),
            status: ExecutionStatus::Preempted as i32,
            message: "preempted by a later policy before it started".into(),
            ..Default::default()
        };
        let _ = self.reports.send(Event::Report(Box::new(report), format));
    }

    fn reject(
        &self,
        request_id: &str,
        task: &str,
        format: Format,
        error: v1::Error,
        limit: Option<v1::LimitEvent>,
    ) {
        let report = v1::ExecutionReport {
            robot: self.config.id.clone(),
            request_id: request_id.to_string(),
            task: task.to_string(),
            status: ExecutionStatus::Rejected as i32,
            message: error.message.clone(),
            error: Some(error),
            limit_events: limit.into_iter().collect(),
            ..Default::default()
        };
        let _ = self.reports.send(Event::Report(Box::new(report), format));
    }

    fn target(self: Arc<Self>, update: v1::TargetUpdate) {
        if update.query.iter().any(|v| !v.is_finite()) {
            warn!("target update with a non-finite query ignored");
            return;
        }
        let truth = match update.true_position[..] {
            [x, y, z] if [x, y, z].iter().all(|v| v.is_finite()) => Some(Vector3::new(x, y, z)),
            _ => None,
        };
        self.send(Command::Target {
            query: update.query.clone(),
            truth,
        });
        let Some(threshold) = self.config.settings.regeneralize_distance else {
            return;
        };
        let weights_query = {
            let s = self.snapshot.lock().unwrap_or_else(|p| p.into_inner());
            s.weights_query.clone()
        };
        let Some((_, from)) = weights_query else {
            return;
        };
        let moved = from.len() == update.query.len()
            && from
                .iter()
                .zip(&update.query)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt()
                > threshold;
        if !moved || self.regeneralizing.swap(true, Ordering::AcqRel) {
            return;
        }
        let Some((task, options)) = self
            .running
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone()
        else {
            self.regeneralizing.store(false, Ordering::Release);
            return;
        };
        tokio::spawn(async move {
            let result = self.regeneralize(&task, &options, update.query).await;
            if let Err(e) = result {
                warn!(task, error = e.message, "re-generalization failed");
            }
            self.regeneralizing.store(false, Ordering::Release);
        });
    }

    /// New shape weights for `query` from the task's library, computed here (the task model is
    /// fetched once per library version), sent to the servo thread.
    async fn regeneralize(
        &self,
        task: &str,
        options: &dmp::QueryOptions,
        query: Vec<f64>,
    ) -> Result<(), v1::Error> {
        let model = self.models.get(&self.client, task).await?;
        let options = *options;
        let request_id = self
            .snapshot
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .weights_query
            .as_ref()
            .map(|(id, _)| id.clone());
        let Some(request_id) = request_id else {
            return Ok(());
        };
        let (weights, compute_us, query) = tokio::task::spawn_blocking(move || {
            let started = Instant::now();
            let g = model.generalize(&query, &options)?;
            let us = started.elapsed().as_secs_f64() * 1e6;
            let weights = match g.policy {
                dmp::Policy::Discrete(d) => d.weights().clone(),
                dmp::Policy::Periodic(p) => p.weights().clone(),
            };
            Ok::<_, v1::Error>((weights, us, query))
        })
        .await
        .map_err(|e| wire::error(v1::ErrorCode::Internal, e.to_string(), ""))??;
        self.send(Command::Weights {
            request_id,
            query,
            weights,
            compute_us,
        });
        Ok(())
    }
}
