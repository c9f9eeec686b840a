//! The coaching service's Zenoh shell: session control on `dmplab/coach/<session>/{start,stop,
//! abort,status}` (gets answered with `CoachReply`), teacher samples on
//! `dmplab/coach/<session>/teacher`, the status stream on `dmplab/coach/<session>/status` and
//! the policy stream on `dmplab/robots/<robot>/coaching`.
//!
//! Each sample is absorbed on arrival by the teacher subscriber's task (a few microseconds,
//! see `benches/update.rs`); a task per session publishes the current estimate at
//! `publish_hz` once it is usable, and the status at 10 Hz. Stop builds the demonstration of
//! the last periods and stores it through the library's store key like any client.

use crate::record::{self, Stored};
use crate::session::{Absorbed, Coaching, Fault};
use crate::settings::Start;
use dmplab_client::Client;
use dmplab_common::convert::{PolicyContext, periodic_dmp_to_wire};
use dmplab_common::limits::{Limits, Payload};
use dmplab_common::payload;
use dmplab_common::wire::error;
use dmplab_proto::codec::{Format, encode};
use dmplab_proto::keys;
use dmplab_proto::v1::{self, CoachState, ErrorCode, TeacherFaultKind};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tracing::{info, warn};
use zenoh::Session;

/// Most sessions one service runs at once.
pub const MAX_SESSIONS: usize = 64;
/// Faults kept for the next status message.
const RECENT_FAULTS: usize = 16;
/// Status stream rate.
const STATUS_PERIOD: Duration = Duration::from_millis(100);

/// The service's name on the network and the size limits of what it accepts.
#[derive(Debug, Clone)]
pub struct CoachConfig {
    pub instance: String,
    pub limits: Limits,
}

/// A running coaching service; dropping it stops every session (nothing is stored).
pub struct CoachService {
    tasks: Vec<tokio::task::JoinHandle<()>>,
    shared: Arc<Shared>,
    _token: zenoh::liveliness::LivelinessToken,
}

impl Drop for CoachService {
    fn drop(&mut self) {
        for t in &self.tasks {
            t.abort();
        }
        let sessions: Vec<_> = self.shared.lock().drain().collect();
        for (_, live) in sessions {
            lock(&live).publisher.abort();
        }
    }
}

struct Shared {
    session: Session,
    client: Client,
    config: CoachConfig,
    sessions: Mutex<HashMap<String, Arc<Mutex<Live>>>>,
}

impl Shared {
    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<String, Arc<Mutex<Live>>>> {
        self.sessions.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn live(&self, session: &str) -> Option<Arc<Mutex<Live>>> {
        self.lock().get(session).cloned()
    }
}

fn lock(live: &Mutex<Live>) -> std::sync::MutexGuard<'_, Live> {
    live.lock().unwrap_or_else(|p| p.into_inner())
}

/// One running session.
struct Live {
    start: Start,
    coaching: Coaching,
    format: Format,
    publisher: tokio::task::JoinHandle<()>,
    /// Policies published, and the sample count of the last one.
    policies: u64,
    published_samples: u64,
    /// Arrival of the oldest sample no published policy includes yet.
    unpublished_since: Option<Instant>,
    /// Delays (ms) from arrival to publication since the last status.
    delay_sum: f64,
    delay_count: u64,
    delay_max: f64,
    recent_faults: Vec<v1::TeacherFault>,
}

impl Live {
    fn fault(&mut self, f: &Fault) {
        if self.recent_faults.len() < RECENT_FAULTS {
            self.recent_faults.push(f.to_wire());
        }
    }

    /// The status of the stream, taking the faults and delays gathered since the previous one.
    fn status(&mut self, state: Option<CoachState>, message: Option<String>) -> v1::CoachStatus {
        let s = self.peek(state, message);
        self.recent_faults.clear();
        (self.delay_sum, self.delay_count, self.delay_max) = (0.0, 0, 0.0);
        s
    }

    /// The status with the faults and delays gathered since the previous streamed one (a get
    /// leaves them to the stream).
    fn peek(&self, state: Option<CoachState>, message: Option<String>) -> v1::CoachStatus {
        let mut s = self.coaching.status();
        s.session = self.start.session.clone();
        s.task = self.start.task.clone();
        s.robot = self.start.robot.clone();
        if let Some(state) = state {
            s.state = state as i32;
        }
        if let Some(m) = message {
            s.message = m;
        }
        s.policies = self.policies;
        s.recent_faults = self.recent_faults.clone();
        if self.delay_count > 0 {
            s.delay_ms_mean = self.delay_sum / self.delay_count as f64;
            s.delay_ms_max = self.delay_max;
        }
        s
    }

    /// The next coaching update, when the estimate is usable and has news.
    fn update(&mut self, instance: &str) -> Option<v1::CoachUpdate> {
        if !self.coaching.usable() {
            // Nothing is published yet: the delay counts from samples of a usable estimate.
            self.unpublished_since = None;
            return None;
        }
        if self.coaching.samples() == self.published_samples {
            return None;
        }
        let started = Instant::now();
        let dmp = self.coaching.dmp()?;
        let policy = periodic_dmp_to_wire(
            &dmp,
            PolicyContext {
                task: &self.start.task,
                request_id: &self.start.session,
                robot: &self.start.robot,
                query: &self.start.query,
                dof_names: &self.start.joints,
                compute_time_us: started.elapsed().as_secs_f64() * 1e6,
                generalizer: instance,
                ..Default::default()
            },
        );
        let finite = policy
            .weights
            .iter()
            .chain(&policy.goal)
            .chain([&policy.omega, &policy.phi0]);
        if !finite.into_iter().all(|v| v.is_finite()) {
            return None;
        }
        self.policies += 1;
        self.published_samples = self.coaching.samples();
        if let Some(since) = self.unpublished_since.take() {
            let ms = since.elapsed().as_secs_f64() * 1e3;
            self.delay_sum += ms;
            self.delay_count += 1;
            self.delay_max = self.delay_max.max(ms);
        }
        Some(v1::CoachUpdate {
            session: self.start.session.clone(),
            seq: self.policies,
            policy: Some(policy),
            finished: false,
            teacher_time: self.coaching.phase().1,
        })
    }
}

/// Starts the coaching service on `session`.
pub async fn serve(session: Session, config: CoachConfig) -> anyhow::Result<CoachService> {
    keys::check_id("instance", &config.instance)?;
    let z = |e: zenoh::Error| anyhow::anyhow!("{e}");
    let shared = Arc::new(Shared {
        client: Client::new(session.clone()),
        session: session.clone(),
        sessions: Mutex::new(HashMap::new()),
        config,
    });
    let mut tasks = Vec::new();

    let control = session
        .declare_queryable(format!("{}/coach/*/*", keys::ROOT))
        .await
        .map_err(z)?;
    {
        let shared = shared.clone();
        tasks.push(tokio::spawn(async move {
            while let Ok(query) = control.recv_async().await {
                tokio::spawn(shared.clone().control(query));
            }
        }));
    }

    let teacher = session
        .declare_subscriber(keys::coach_teacher("*"))
        .await
        .map_err(z)?;
    {
        let shared = shared.clone();
        tasks.push(tokio::spawn(async move {
            while let Ok(sample) = teacher.recv_async().await {
                shared.teacher(&sample);
            }
        }));
    }

    let token = session
        .liveliness()
        .declare_token(keys::alive("coach", &shared.config.instance))
        .await
        .map_err(z)?;
    info!(instance = shared.config.instance, "coach ready");
    Ok(CoachService {
        tasks,
        shared,
        _token: token,
    })
}

impl Shared {
    /// One teacher sample, absorbed at once.
    fn teacher(&self, sample: &zenoh::sample::Sample) {
        let key = sample.key_expr().as_str();
        let Some((session, "teacher")) = keys::coach_key(key) else {
            return;
        };
        let Some(live) = self.live(session) else {
            return;
        };
        let arrived = Instant::now();
        let (_, decoded) = payload::decode_within::<v1::TeacherSample>(
            sample.encoding(),
            Some(sample.payload()),
            &self.config.limits,
            Payload::Coach,
        );
        let mut live = lock(&live);
        let checked = decoded
            .map_err(|e| (TeacherFaultKind::Malformed, e))
            .and_then(|s| {
                self.config
                    .limits
                    .check_teacher_sample(&s)
                    .map(|()| s)
                    .map_err(|e| (TeacherFaultKind::DofCount, e))
            });
        let s = match checked {
            Ok(s) => s,
            Err((kind, e)) => {
                live.coaching.count_fault();
                let f = Fault::new(kind, e.message, &e.field, 0.0, 0);
                live.fault(&f);
                return;
            }
        };
        match live.coaching.absorb(&s) {
            Ok(Absorbed::Sample) => {
                live.unpublished_since.get_or_insert(arrived);
            }
            Ok(Absorbed::Late) => {}
            Ok(Absorbed::Gap(f)) => {
                live.unpublished_since.get_or_insert(arrived);
                live.fault(&f);
            }
            Err(f) => live.fault(&f),
        }
    }

    async fn control(self: Arc<Self>, query: zenoh::query::Query) {
        let format = payload::reply_format(&query);
        let key = query.key_expr().as_str().to_string();
        let reply = match keys::coach_key(&key) {
            Some((session, "start")) => self.start(session, &query).await,
            Some((session, "stop")) => self.stop(session).await,
            Some((session, "abort")) => self.abort(session).await,
            Some((session, "status")) => match self.live(session) {
                Some(live) => Ok(lock(&live).peek(None, None)),
                None => Err(unknown(session)),
            }
            .map(|s| reply(s, None)),
            _ => Err(error(
                ErrorCode::InvalidArgument,
                format!(
                    "{key}: the coach answers gets on .../start, .../stop, .../abort and .../status"
                ),
                "",
            )),
        };
        let reply = reply.unwrap_or_else(|e| v1::CoachReply {
            result: Some(v1::coach_reply::Result::Error(e)),
            stored: None,
        });
        if let Err(e) = query
            .reply(query.key_expr().clone(), encode(format, &reply))
            .encoding(payload::encoding(format))
            .await
        {
            warn!(key, error = %e, "reply failed");
        }
    }

    async fn start(
        self: &Arc<Self>,
        session: &str,
        query: &zenoh::query::Query,
    ) -> Result<v1::CoachReply, v1::Error> {
        let (format, decoded) = payload::decode_within::<v1::CoachStart>(
            query
                .encoding()
                .unwrap_or(&zenoh::bytes::Encoding::default()),
            query.payload(),
            &self.config.limits,
            Payload::Coach,
        );
        let wire = decoded?;
        self.config.limits.check_coach_start(&wire)?;
        let start = Start::from_wire(session, &wire)?;
        let mut sessions = self.lock();
        if sessions.contains_key(session) {
            return Err(error(
                ErrorCode::InvalidArgument,
                format!("session {session:?} is running already (stop or abort it first)"),
                "session",
            ));
        }
        if sessions.len() >= MAX_SESSIONS {
            return Err(error(
                ErrorCode::InvalidArgument,
                format!("{MAX_SESSIONS} sessions are running, the most one coach runs"),
                "session",
            ));
        }
        let coaching = Coaching::new(
            start.settings.clone(),
            start.teacher_dofs.clone(),
            self.config.limits.max_samples,
        );
        let publish = Duration::from_secs_f64(1.0 / start.settings.publish_hz);
        let live = Arc::new(Mutex::new(Live {
            start,
            coaching,
            format,
            publisher: tokio::spawn(async {}),
            policies: 0,
            published_samples: 0,
            unpublished_since: None,
            delay_sum: 0.0,
            delay_count: 0,
            delay_max: 0.0,
            recent_faults: Vec::new(),
        }));
        let publisher = tokio::spawn(self.clone().publish(live.clone(), publish));
        let status = {
            let mut l = lock(&live);
            l.publisher = publisher;
            l.status(None, None)
        };
        sessions.insert(session.to_string(), live);
        info!(session, "coaching session started");
        Ok(reply(status, None))
    }

    /// Publishes the session's estimate every `every` and its status every 100 ms, until the
    /// session ends (the task is aborted).
    async fn publish(self: Arc<Self>, live: Arc<Mutex<Live>>, every: Duration) {
        let mut ticks = tokio::time::interval(every);
        ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let mut last_status = Instant::now();
        loop {
            ticks.tick().await;
            let (update, status, robot, format) = {
                let mut l = lock(&live);
                let update = l.update(&self.config.instance);
                let status = (last_status.elapsed() >= STATUS_PERIOD).then(|| l.status(None, None));
                (update, status, l.start.robot.clone(), l.format)
            };
            if let Some(u) = update
                && !robot.is_empty()
            {
                self.put(&keys::robot_coaching(&robot), &u, format).await;
            }
            if let Some(s) = status {
                last_status = Instant::now();
                self.put(&keys::coach_status(&s.session), &s, format).await;
            }
        }
    }

    async fn put<M: prost::Message + serde::Serialize>(&self, key: &str, m: &M, format: Format) {
        if let Err(e) = self
            .session
            .put(key, encode(format, m))
            .encoding(payload::encoding(format))
            .await
        {
            warn!(key, error = %e, "publish failed");
        }
    }

    /// Ends `session`: no more policies, the robot told to finish, a final status.
    async fn end(
        &self,
        live: &Arc<Mutex<Live>>,
        state: CoachState,
        message: String,
    ) -> v1::CoachStatus {
        let (status, robot, session, format, seq) = {
            let mut l = lock(live);
            l.publisher.abort();
            l.policies += 1;
            let seq = l.policies;
            (
                l.status(Some(state), Some(message)),
                l.start.robot.clone(),
                l.start.session.clone(),
                l.format,
                seq,
            )
        };
        self.lock().remove(&session);
        if !robot.is_empty() {
            let end = v1::CoachUpdate {
                session: session.clone(),
                seq,
                finished: true,
                ..Default::default()
            };
            self.put(&keys::robot_coaching(&robot), &end, format).await;
        }
        self.put(&keys::coach_status(&session), &status, format)
            .await;
        status
    }

    async fn stop(&self, session: &str) -> Result<v1::CoachReply, v1::Error> {
        let live = self.live(session).ok_or_else(|| unknown(session))?;
        let (batch, periods) = {
            let l = lock(&live);
            let (phase, phase_time) = l.coaching.phase();
            let id = format!("coach-{session}");
            let periods = l.start.settings.store_periods;
            let demo = record::demonstration(
                l.coaching.record(),
                &Stored {
                    task: &l.start.task,
                    id: &id,
                    query: &l.start.query,
                    joints: &l.start.joints,
                    periods,
                    omega: l.coaching.omega(),
                    phase,
                    phase_time,
                },
            )?;
            (
                v1::DemonstrationBatch {
                    task: l.start.task.clone(),
                    demonstrations: vec![demo],
                    config: Some(l.start.config.clone()),
                    replace_config: false,
                },
                periods,
            )
        };
        // The session runs on while the library validates and stores (a refused store leaves
        // it running, so the teacher can go on and stop again).
        let ack = self.client.store(&batch).await?;
        let message = format!(
            "stored the last {periods} periods as {} in {} (version {})",
            ack.ids.join(", "),
            ack.task,
            ack.version
        );
        info!(session, message, "coaching session stopped");
        let status = self.end(&live, CoachState::Stored, message).await;
        Ok(reply(status, Some(ack)))
    }

    async fn abort(&self, session: &str) -> Result<v1::CoachReply, v1::Error> {
        let live = self.live(session).ok_or_else(|| unknown(session))?;
        let status = self
            .end(&live, CoachState::Aborted, "aborted: nothing stored".into())
            .await;
        info!(session, "coaching session aborted");
        Ok(reply(status, None))
    }
}

fn reply(status: v1::CoachStatus, stored: Option<v1::StoreAck>) -> v1::CoachReply {
    v1::CoachReply {
        result: Some(v1::coach_reply::Result::Status(status)),
        stored,
    }
}

fn unknown(session: &str) -> v1::Error {
    error(
        ErrorCode::InvalidArgument,
        format!("no coaching session {session:?} is running"),
        "session",
    )
}
