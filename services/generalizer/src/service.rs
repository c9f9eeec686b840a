//! The generalizer's Zenoh shell: requests in (put and get on `dmplab/generalizer/<task>/query`),
//! policies out, answered from the task models of [`crate::model`] by the replica that
//! [`crate::replicas`] names; the liveliness tokens of the replicas and the answers of the others
//! watched to keep that view current.

use crate::model::{ModelCache, follow_changes};
use crate::replicas::{Replicas, payload_route_key, route_key};
use dmplab_client::Client;
use dmplab_common::Limits;
use dmplab_common::convert::{self, PolicyContext};
use dmplab_common::limits::Payload;
use dmplab_common::payload;
use dmplab_common::wire::error;
use dmplab_proto::codec::{Format, encode};
use dmplab_proto::keys;
use dmplab_proto::v1::{self, ErrorCode};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tracing::{info, warn};
use zenoh::Session;
use zenoh::qos::CongestionControl;
use zenoh::sample::{Sample, SampleKind};

/// A running generalizer; dropping it stops it.
pub struct GeneralizerService {
    tasks: Vec<tokio::task::JoinHandle<()>>,
    _token: zenoh::liveliness::LivelinessToken,
}

impl Drop for GeneralizerService {
    fn drop(&mut self) {
        for t in &self.tasks {
            t.abort();
        }
    }
}

struct Shared {
    session: Session,
    client: Client,
    cache: ModelCache,
    instance: String,
    replicas: Replicas,
    limits: Limits,
}

/// Starts a generalizer named `instance` on `session`, with the default [`Limits`]. Instance
/// names must be unique among the replicas (they are hashed to share the requests out).
pub async fn serve(session: Session, instance: &str) -> anyhow::Result<GeneralizerService> {
    serve_with_limits(session, instance, Limits::default()).await
}

/// [`serve`] with `limits` on the requests it accepts.
pub async fn serve_with_limits(
    session: Session,
    instance: &str,
    limits: Limits,
) -> anyhow::Result<GeneralizerService> {
    let shared = Arc::new(Shared {
        // Shorter than a client's default wait, so "library unavailable" reaches the client.
        client: Client::new(session.clone()).with_timeout(std::time::Duration::from_secs(5)),
        session: session.clone(),
        cache: ModelCache::new(limits.max_cached_models),
        instance: instance.to_string(),
        replicas: Replicas::new(instance),
        limits,
    });
    let z = |e: zenoh::Error| anyhow::anyhow!("{e}");
    let mut tasks = Vec::new();

    // Who is alive: first the watch (so no change is missed), then the current tokens.
    let alive = session
        .liveliness()
        .declare_subscriber(keys::alive("generalizer", "*"))
        .history(true)
        .await
        .map_err(z)?;
    {
        let shared = shared.clone();
        tasks.push(tokio::spawn(async move {
            while let Ok(sample) = alive.recv_async().await {
                let Some(name) = keys::chunk(sample.key_expr().as_str(), 3).map(str::to_string)
                else {
                    continue;
                };
                match sample.kind() {
                    SampleKind::Put => shared.replicas.joined(&name),
                    SampleKind::Delete => {
                        if shared.replicas.left(&name) {
                            let shared = shared.clone();
                            tokio::spawn(async move { shared.take_over(&name).await });
                        }
                    }
                }
            }
        }));
    }
    match session
        .liveliness()
        .get(keys::alive("generalizer", "*"))
        .timeout(Duration::from_secs(3))
        .await
    {
        Ok(replies) => {
            while let Ok(reply) = replies.recv_async().await {
                if let Ok(sample) = reply.result()
                    && let Some(name) = keys::chunk(sample.key_expr().as_str(), 3)
                {
                    shared.replicas.found(name);
                }
            }
        }
        Err(e) => warn!(error = %e, "liveliness query failed; starting with a partial view"),
    }

    {
        let shared = shared.clone();
        tasks.push(
            follow_changes(&session, move |event| shared.cache.on_change(&event))
                .await
                .map_err(z)?,
        );
    }

    // Answers to put requests, whoever sent them: they settle the requests this replica left to
    // another one.
    let answers = session
        .declare_subscriber(keys::policy("*", "*"))
        .await
        .map_err(z)?;
    {
        let shared = shared.clone();
        tasks.push(tokio::spawn(async move {
            while let Ok(sample) = answers.recv_async().await {
                let key = sample.key_expr().as_str();
                if let (Some(task), Some(id)) = (keys::chunk(key, 2), keys::chunk(key, 3)) {
                    shared.replicas.answered(&route_key(task, id));
                }
            }
        }));
    }

    let requests = session
        .declare_subscriber(keys::generalizer_query("*"))
        .await
        .map_err(z)?;
    {
        let shared = shared.clone();
        tasks.push(tokio::spawn(async move {
            while let Ok(sample) = requests.recv_async().await {
                let shared = shared.clone();
                tokio::spawn(async move { shared.on_put(sample, false).await });
            }
        }));
    }

    let queryable = session
        .declare_queryable(keys::generalizer_query("*"))
        .await
        .map_err(z)?;
    {
        let shared = shared.clone();
        tasks.push(tokio::spawn(async move {
            while let Ok(query) = queryable.recv_async().await {
                let shared = shared.clone();
                tokio::spawn(async move {
                    let key = query.key_expr().as_str().to_string();
                    let task = keys::chunk(&key, 2).unwrap_or_default().to_string();
                    let encoding = query.encoding().cloned().unwrap_or_default();
                    let (format, decoded) = payload::decode_within::<v1::GeneralizeRequest>(
                        &encoding,
                        query.payload(),
                        &shared.limits,
                        Payload::Query,
                    );
                    let route = match &decoded {
                        Ok(r) if !r.request_id.is_empty() => route_key(&task, &r.request_id),
                        _ => payload_route_key(
                            &key,
                            &query.payload().map(|p| p.to_bytes()).unwrap_or_default(),
                        ),
                    };
                    if !shared.replicas.wins(&route) {
                        // Another replica answers; dropping the query finalizes our part.
                        return;
                    }
                    let reply = match decoded {
                        Err(e) => failure(String::new(), e),
                        Ok(request) => {
                            let robot = request.robot.clone();
                            let reply = shared.answer(&task, request, false).await;
                            if let Some(v1::generalize_reply::Result::Policy(policy)) =
                                &reply.result
                                && !robot.is_empty()
                            {
                                shared.hand_to_robot(&robot, format, policy).await;
                            }
                            reply
                        }
                    };
                    if shared.session.is_closed() {
                        // Stopping: whatever went wrong is ours; the client asks again elsewhere.
                        return;
                    }
                    if let Err(e) = query
                        .reply(query.key_expr().clone(), encode(format, &reply))
                        .encoding(payload::encoding(format))
                        .await
                    {
                        warn!(key, error = %e, "reply failed");
                    }
                });
            }
        }));
    }

    let token = session
        .liveliness()
        .declare_token(keys::alive("generalizer", instance))
        .await
        .map_err(z)?;
    info!(
        instance,
        replicas = shared.replicas.count(),
        "generalizer ready"
    );
    Ok(GeneralizerService {
        tasks,
        _token: token,
    })
}

/// Time given to answers already in flight from a replica whose token just disappeared.
const TAKE_OVER_GRACE: Duration = Duration::from_millis(250);

/// Libraries up to this many examples are generalized on the async worker that received the
/// request: their queries cost tens of microseconds (`compute_time_us` of every policy; about
/// 20 us for the 45-example reaching library in `cargo bench --bench query_latency`).
const INLINE_MAX_EXAMPLES: usize = 256;

fn failure(request_id: String, e: v1::Error) -> v1::GeneralizeReply {
    v1::GeneralizeReply {
        request_id,
        result: Some(v1::generalize_reply::Result::Error(e)),
    }
}

impl Shared {
    /// A put request: answered (policy key, and the robot's trajectory key) if this replica wins
    /// it or `take_over` is set; otherwise remembered until its answer is seen.
    async fn on_put(&self, sample: Sample, take_over: bool) {
        let key = sample.key_expr().as_str().to_string();
        let task = keys::chunk(&key, 2).unwrap_or_default().to_string();
        let (format, decoded) = payload::decode_within::<v1::GeneralizeRequest>(
            sample.encoding(),
            Some(sample.payload()),
            &self.limits,
            Payload::Query,
        );
        let id_ok =
            matches!(&decoded, Ok(r) if keys::check_id("request_id", &r.request_id).is_ok());
        let route = match &decoded {
            Ok(r) if id_ok => route_key(&task, &r.request_id),
            _ => payload_route_key(&key, &sample.payload().to_bytes()),
        };
        if !take_over {
            let winner = self.replicas.winner(&route);
            if winner != self.instance {
                // Requests without a usable id are answered on a shared key: not tracked.
                if id_ok {
                    self.replicas.defer(route, winner, sample);
                }
                return;
            }
        }
        let (request_id, robot, reply) = match decoded {
            Err(e) => (String::new(), String::new(), failure(String::new(), e)),
            Ok(request) => {
                let (id, robot) = (request.request_id.clone(), request.robot.clone());
                (id, robot, self.answer(&task, request, true).await)
            }
        };
        // An unusable request id cannot name a policy key: answer on a fixed one.
        let id_chunk = if id_ok {
            request_id.as_str()
        } else {
            "invalid-request-id"
        };
        self.publish(&keys::policy(&task, id_chunk), format, &reply)
            .await;
        if let Some(v1::generalize_reply::Result::Policy(policy)) = &reply.result
            && !robot.is_empty()
        {
            self.hand_to_robot(&robot, format, policy).await;
        }
    }

    /// `dead` left: answer the put requests it had not answered that now fall to this replica.
    async fn take_over(self: Arc<Self>, dead: &str) {
        // Answers `dead` sent just before it went may still be on their way.
        tokio::time::sleep(TAKE_OVER_GRACE).await;
        let inherited = self.replicas.inherit(dead);
        if !inherited.is_empty() {
            info!(
                replica = dead,
                requests = inherited.len(),
                "taking over unanswered requests"
            );
        }
        for sample in inherited {
            let shared = self.clone();
            tokio::spawn(async move { shared.on_put(sample, true).await });
        }
    }

    /// An answer on its policy key, with Zenoh's default congestion control for puts (Drop):
    /// the answer goes to whoever subscribed, and a subscriber that does not read must not
    /// stall the generalizer for every other client (Block would hold this task, and the
    /// worker thread under it, for up to Zenoh's `wait_before_close` of 5 s per answer); a
    /// subscriber that congests its own link loses answers on that link only.
    async fn publish<M: prost::Message + serde::Serialize>(
        &self,
        key: &str,
        format: Format,
        message: &M,
    ) {
        self.put(key, format, message, CongestionControl::Drop)
            .await;
    }

    /// A policy for `robot` on its trajectory key, with CongestionControl::Block: the agent
    /// reports every policy it receives (executed, preempted or rejected), but one dropped on a
    /// congested link would vanish without any report, after the requester was told it was
    /// generalized. The subscriber is the robot's agent, a service, not any client.
    async fn hand_to_robot(&self, robot: &str, format: Format, policy: &v1::Policy) {
        self.put(
            &keys::robot_trajectory(robot),
            format,
            policy,
            CongestionControl::Block,
        )
        .await;
    }

    async fn put<M: prost::Message + serde::Serialize>(
        &self,
        key: &str,
        format: Format,
        message: &M,
        congestion: CongestionControl,
    ) {
        if let Err(e) = self
            .session
            .put(key, encode(format, message))
            .encoding(payload::encoding(format))
            .congestion_control(congestion)
            .await
        {
            warn!(key, error = %e, "publish failed");
        }
    }

    /// Answers one request. `needs_id`: put requests must carry a usable request id.
    async fn answer(
        &self,
        task: &str,
        request: v1::GeneralizeRequest,
        needs_id: bool,
    ) -> v1::GeneralizeReply {
        let id = request.request_id.clone();
        match self.try_answer(task, request, needs_id).await {
            Ok(policy) => v1::GeneralizeReply {
                request_id: id,
                result: Some(v1::generalize_reply::Result::Policy(policy)),
            },
            Err(e) => failure(id, e),
        }
    }

    async fn try_answer(
        &self,
        task: &str,
        request: v1::GeneralizeRequest,
        needs_id: bool,
    ) -> Result<v1::Policy, v1::Error> {
        let invalid = |m: String, f: &str| error(ErrorCode::InvalidArgument, m, f);
        self.limits.check_request(&request)?;
        if !request.task.is_empty() && request.task != task {
            return Err(invalid(
                format!(
                    "the request names task {:?} but was sent to {task:?}",
                    request.task
                ),
                "task",
            ));
        }
        if needs_id || !request.request_id.is_empty() {
            keys::check_id("request_id", &request.request_id)
                .map_err(|e| invalid(e.to_string(), "request_id"))?;
        }
        if !request.robot.is_empty() {
            keys::check_id("robot", &request.robot).map_err(|e| invalid(e.to_string(), "robot"))?;
        }
        let options = convert::query_options(request.options.as_ref())?;
        let model = self.cache.get(&self.client, task).await?;
        let include_goal_model = !request.options.as_ref().is_some_and(|o| o.omit_goal_model);
        let instance = self.instance.clone();
        let task = task.to_string();
        let inline = model.ids.len() <= INLINE_MAX_EXAMPLES;
        let work = move || -> Result<v1::Policy, v1::Error> {
            let started = Instant::now();
            let generalized = model.generalize(&request.query, &options)?;
            let compute_time_us = started.elapsed().as_secs_f64() * 1e6;
            Ok(convert::policy_to_wire(
                &generalized,
                PolicyContext {
                    task: &task,
                    request_id: &request.request_id,
                    robot: &request.robot,
                    query: &request.query,
                    library_version: model.version,
                    example_ids: &model.ids,
                    dof_names: &model.config.dof_names,
                    extra_names: &model.config.extra_names,
                    variant: convert::variant(request.options.as_ref()),
                    bandwidth: options.bandwidth.unwrap_or(model.config.bandwidth),
                    compute_time_us,
                    generalizer: &instance,
                    goal_model: include_goal_model.then(|| model.goal_model.clone()),
                },
            ))
        };
        // A query of a small library costs tens of microseconds: answering it on the async
        // worker saves two thread hand-offs (a large share of the round trip on a busy host).
        // Large libraries go to the blocking pool, so they never hold up other requests.
        if inline {
            return work();
        }
        tokio::task::spawn_blocking(work)
            .await
            .map_err(|e| error(ErrorCode::Internal, format!("query worker failed: {e}"), ""))?
    }
}
