//! Executing a coaching stream (`dmplab/robots/<robot>/coaching`, `CoachUpdate`): the policy a
//! coaching session is learning, executed *while it changes* (Section II-A: "the robot
//! simultaneously executes the movement using the currently estimated parameters").
//!
//! - The first update of a session starts an execution like any policy (validated in full,
//!   with the approach move onto its limit cycle), except that it runs until the session ends:
//!   request id = the session, no cycle count.
//! - Every later update is validated (`plan::validate_swap`: timing bounds, the same joints, its
//!   limit cycle inside every limit) off the servo thread and swapped into the running stepper
//!   at the next tick (`servo::Swap`): weights, Omega and goal change, position, velocity and
//!   phase run on. While one update is being validated, only the newest one that arrives
//!   meanwhile is kept.
//! - `finished`, or no update for [`STALL`], ends the execution (COMPLETED). A policy on the
//!   trajectory key preempts a coaching execution like any other; the session's later
//!   updates are then ignored (its robot was given to someone else).

use super::Shared;
use crate::plan::{self, Robot};
use crate::servo::Command;
use dmplab_common::limits::Payload;
use dmplab_common::payload;
use dmplab_proto::codec::Format;
use dmplab_proto::keys;
use dmplab_proto::v1;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// A coaching execution without an update for this long ends (the coach or the network died).
pub const STALL: Duration = Duration::from_secs(1);

#[derive(Debug, Default)]
struct State {
    /// The session being executed (or started) and when its start was sent.
    session: Option<String>,
    started: Option<Instant>,
    starting: bool,
    /// The joints of the running execution.
    joints: Vec<usize>,
    /// The session's execution ended or was preempted: ignore its updates.
    over: bool,
    /// A start that failed: the next start is tried after this.
    retry_after: Option<Instant>,
    validating: bool,
    pending: Option<v1::Policy>,
    last_update: Option<Instant>,
}

/// The coaching side of an agent.
#[derive(Debug, Default)]
pub(super) struct Coaching {
    state: Mutex<State>,
}

impl Coaching {
    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// Subscribes to the robot's coaching key; the task it returns runs the stream.
pub(super) async fn subscribe(
    session: &zenoh::Session,
    shared: Arc<Shared>,
) -> anyhow::Result<tokio::task::JoinHandle<()>> {
    let updates = session
        .declare_subscriber(keys::robot_coaching(&shared.config.id))
        .await
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(tokio::spawn(async move {
        loop {
            match tokio::time::timeout(STALL / 4, updates.recv_async()).await {
                Err(_) => shared.clone().check_stall(),
                Ok(Err(_)) => break,
                Ok(Ok(sample)) => {
                    let (format, decoded) = payload::decode_within::<v1::CoachUpdate>(
                        sample.encoding(),
                        Some(sample.payload()),
                        &shared.config.limits,
                        Payload::Policy,
                    );
                    match decoded {
                        Ok(u) => shared.clone().coaching_update(u, format),
                        Err(e) => warn!(error = e.message, "coaching update ignored"),
                    }
                    shared.clone().check_stall();
                }
            }
        }
    }))
}

impl Shared {
    fn end_coaching(&self, s: &mut State) {
        if let Some(session) = s.session.take() {
            self.send(Command::EndCoaching {
                request_id: session,
            });
        }
        *s = State {
            retry_after: s.retry_after,
            ..State::default()
        };
    }

    fn check_stall(self: Arc<Self>) {
        let mut s = self.coaching.lock();
        if s.session.is_some() && !s.over && s.last_update.is_some_and(|t| t.elapsed() > STALL) {
            warn!(
                session = s.session,
                "coaching stream stalled: execution ended"
            );
            self.end_coaching(&mut s);
        }
    }

    fn coaching_update(self: Arc<Self>, update: v1::CoachUpdate, format: Format) {
        let mut s = self.coaching.lock();
        let same = s.session.as_deref() == Some(update.session.as_str());
        if update.finished {
            if same {
                info!(session = update.session, "coaching session ended");
                self.end_coaching(&mut s);
            }
            return;
        }
        let Some(mut policy) = update.policy else {
            return;
        };
        if keys::check_id("session", &update.session).is_err()
            || self.config.limits.check_policy(&policy).is_err()
        {
            warn!("coaching update with an invalid session or oversized policy ignored");
            return;
        }
        policy.request_id = update.session.clone();
        if !same {
            if s.retry_after.is_some_and(|t| Instant::now() < t) {
                return;
            }
            // A new session: start it (preempting whatever runs).
            *s = State {
                session: Some(update.session.clone()),
                started: Some(Instant::now()),
                starting: true,
                last_update: Some(Instant::now()),
                ..State::default()
            };
            drop(s);
            tokio::spawn(self.clone().start_coaching(policy, format));
            return;
        }
        s.last_update = Some(Instant::now());
        if s.over || s.starting {
            return;
        }
        // Preempted (or aborted on a limit) since it started: the robot is not ours any more.
        let running = {
            let snap = self.snapshot.lock().unwrap_or_else(|p| p.into_inner());
            snap.weights_query
                .as_ref()
                .is_some_and(|(id, _)| *id == update.session)
        };
        if !running
            && s.started
                .is_some_and(|t| t.elapsed() > Duration::from_millis(200))
        {
            s.over = true;
            return;
        }
        if s.validating {
            s.pending = Some(policy);
            return;
        }
        s.validating = true;
        let joints = s.joints.clone();
        drop(s);
        tokio::spawn(self.clone().swap_coaching(policy, joints));
    }

    /// Validates and starts the first update of a session as an execution that runs until
    /// the session ends.
    async fn start_coaching(self: Arc<Self>, policy: v1::Policy, format: Format) {
        let ticket = self.intake.admit();
        let this = self.clone();
        let cancelled = ticket.cancelled.clone();
        let received = Instant::now();
        let prepared = tokio::task::spawn_blocking(move || {
            let (state, busy) = {
                let s = this.snapshot.lock().unwrap_or_else(|p| p.into_inner());
                (s.state.clone(), s.busy)
            };
            let robot = this.robot();
            let plan = plan::prepare_cancellable(
                &policy, &robot, &state, busy, format, received, &cancelled,
            );
            (policy, plan)
        })
        .await;
        let mut s = self.coaching.lock();
        match prepared {
            Ok((policy, Ok(mut plan)))
                if s.session.as_deref() == Some(policy.request_id.as_str()) =>
            {
                plan.duration = f64::INFINITY;
                plan.outcome = crate::evaluate::Outcome::None;
                let joints = plan.joints.clone();
                let executed = self.intake.validated(&ticket, || {
                    *self.running.lock().unwrap_or_else(|p| p.into_inner()) =
                        Some((plan.task.clone(), plan.options));
                    self.send(Command::Execute(Box::new(plan)));
                });
                if executed {
                    info!(session = policy.request_id, "coaching execution started");
                    s.joints = joints;
                    s.starting = false;
                    s.started = Some(Instant::now());
                } else {
                    s.over = true;
                }
            }
            Ok((policy, Err(rejection))) => {
                self.intake.failed(&ticket);
                let r = *rejection;
                if !r.cancelled {
                    self.reject(&policy.request_id, &policy.task, format, r.error, r.limit);
                }
                *s = State {
                    retry_after: Some(Instant::now() + STALL),
                    ..State::default()
                };
            }
            // Superseded by another session while validating: that one's state stays.
            Ok(_) => self.intake.failed(&ticket),
            Err(_) => {
                self.intake.failed(&ticket);
                *s = State::default();
            }
        }
    }

    /// Validates updates of the running session one at a time (the newest that arrived
    /// meanwhile next) and sends each valid one to the servo thread.
    async fn swap_coaching(self: Arc<Self>, mut policy: v1::Policy, joints: Vec<usize>) {
        loop {
            let this = self.clone();
            let joints = joints.clone();
            let request_id = policy.request_id.clone();
            let checked = tokio::task::spawn_blocking(move || {
                let state = this
                    .snapshot
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .state
                    .clone();
                plan::validate_swap(&policy, &this.robot(), &joints, &state)
            })
            .await;
            match checked {
                Ok(Ok(swap)) => self.send(Command::Swap {
                    request_id,
                    swap: Box::new(swap),
                }),
                Ok(Err(r)) => warn!(
                    session = request_id,
                    error = r.error.message,
                    "coaching update refused; the robot keeps the previous one"
                ),
                Err(e) => warn!(error = %e, "validating a coaching update failed"),
            }
            let mut s = self.coaching.lock();
            match s.pending.take() {
                Some(next) if !s.over && s.session.as_deref() == Some(next.request_id.as_str()) => {
                    policy = next;
                }
                _ => {
                    s.validating = false;
                    return;
                }
            }
        }
    }

    fn robot(&self) -> Robot<'_> {
        Robot {
            kinematics: &*self.kinematics,
            limits: &self.limits,
            dt: self.dt,
            executes_periodic: self.config.kind.executes_periodic(),
            settings: &self.config.settings,
        }
    }
}
