//! A small typed client of the dmplab services over Zenoh, used by the CLI, the tests and the
//! benches, and by the generalizer and the robot agents to fetch task snapshots from the library.
//! Any other Zenoh client can do the same with the keys of docs/keyspace.md.
//!
//! Reads and generalize requests are retried (same payload, so the same request id) when a get
//! ends without any reply, e.g. because the generalizer replica that was to answer died while
//! the query was in flight (see docs/ARCHITECTURE.md, "Replicas"). Writes (store, delete) are
//! not retried: a store whose library died mid-request may have been committed.

use dmplab_common::payload;
use dmplab_common::wire::{error, malformed};
use dmplab_proto::codec::{Format, encode};
use dmplab_proto::keys;
use dmplab_proto::v1::{self, ErrorCode};
use std::time::Duration;
use zenoh::Session;

/// Default time a request waits for its answer.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(10);

/// Default number of retries of an idempotent request whose get ended without a reply.
pub const DEFAULT_RETRIES: usize = 2;

/// Waits before the first, second, ... retry (the last one repeats).
const RETRY_BACKOFF: [Duration; 2] = [Duration::from_millis(100), Duration::from_millis(400)];

/// A request message: encodes to protobuf and to proto3 JSON.
pub trait Request: prost::Message + serde::Serialize {}
impl<T: prost::Message + serde::Serialize> Request for T {}

/// A reply message: decodes from protobuf and from proto3 JSON.
pub trait Reply: prost::Message + Default + serde::de::DeserializeOwned {}
impl<T: prost::Message + Default + serde::de::DeserializeOwned> Reply for T {}

/// A client on an open session.
#[derive(Clone)]
pub struct Client {
    session: Session,
    timeout: Duration,
    format: Format,
    retries: usize,
}

/// Why one attempt failed.
enum Failure {
    /// No reply at all (nobody answered, or the answering service went away): worth a retry.
    NoReply(v1::Error),
    /// Any other failure: final.
    Final(v1::Error),
}

/// Which replies of a get an attempt reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Replies {
    /// The first; the rest are dropped unread.
    First,
    /// All of them, until the get ends, to count them.
    All,
}

impl Failure {
    fn into_error(self) -> v1::Error {
        match self {
            Failure::NoReply(e) | Failure::Final(e) => e,
        }
    }
}

impl Client {
    pub fn new(session: Session) -> Self {
        Self {
            session,
            timeout: DEFAULT_TIMEOUT,
            format: Format::Protobuf,
            retries: DEFAULT_RETRIES,
        }
    }

    /// The whole time a request may take, retries included.
    pub fn with_timeout(mut self, timeout: Duration) -> Self {
        self.timeout = timeout;
        self
    }

    /// How often an idempotent request (reads, generalize) is sent again, with the same payload,
    /// when its get ends without any reply; 0 disables retries.
    pub fn with_retries(mut self, retries: usize) -> Self {
        self.retries = retries;
        self
    }

    /// Sends requests in this format (answers come back in it).
    pub fn with_format(mut self, format: Format) -> Self {
        self.format = format;
        self
    }

    pub fn session(&self) -> &Session {
        &self.session
    }

    /// One request/reply round trip: the first reply, decoded. Not retried.
    pub async fn request<Req: Request, Rep: Reply>(
        &self,
        key: &str,
        request: Option<&Req>,
    ) -> Result<Rep, v1::Error> {
        self.attempt(key, request, self.timeout, Replies::First)
            .await
            .map(|(reply, _)| reply)
            .map_err(Failure::into_error)
    }

    /// [`Client::request`] for idempotent requests: sent again (same payload, hence the same
    /// request id) up to `retries` times when a get ends without a reply, within the timeout.
    pub async fn request_idempotent<Req: Request, Rep: Reply>(
        &self,
        key: &str,
        request: Option<&Req>,
    ) -> Result<Rep, v1::Error> {
        self.idempotent(key, request, Replies::First)
            .await
            .map(|(reply, _)| reply)
    }

    /// [`Client::request_idempotent`] that reads every reply of the answered attempt until the
    /// get ends: the first reply, decoded, and how many replies came (more than one is a
    /// duplicate answer, e.g. from two generalizer replicas).
    pub async fn request_idempotent_counting<Req: Request, Rep: Reply>(
        &self,
        key: &str,
        request: Option<&Req>,
    ) -> Result<(Rep, usize), v1::Error> {
        self.idempotent(key, request, Replies::All).await
    }

    async fn idempotent<Req: Request, Rep: Reply>(
        &self,
        key: &str,
        request: Option<&Req>,
        replies: Replies,
    ) -> Result<(Rep, usize), v1::Error> {
        let deadline = tokio::time::Instant::now() + self.timeout;
        let mut retry = 0;
        loop {
            let left = deadline.saturating_duration_since(tokio::time::Instant::now());
            match self.attempt(key, request, left, replies).await {
                Ok(reply) => return Ok(reply),
                Err(Failure::NoReply(e)) if retry < self.retries => {
                    let pause = RETRY_BACKOFF[retry.min(RETRY_BACKOFF.len() - 1)];
                    let left = deadline.saturating_duration_since(tokio::time::Instant::now());
                    if left <= pause {
                        return Err(e);
                    }
                    tracing::debug!(key, retry, "no reply; sending the request again");
                    tokio::time::sleep(pause).await;
                    retry += 1;
                }
                Err(f) => return Err(f.into_error()),
            }
        }
    }

    async fn attempt<Req: Request, Rep: Reply>(
        &self,
        key: &str,
        request: Option<&Req>,
        timeout: Duration,
        read: Replies,
    ) -> Result<(Rep, usize), Failure> {
        let unavailable = |what: String| error(ErrorCode::Unavailable, what, "");
        let mut get = self.session.get(key).timeout(timeout);
        if let Some(r) = request {
            get = get
                .payload(encode(self.format, r))
                .encoding(payload::encoding(self.format));
        } else if self.format == Format::Json {
            get = self
                .session
                .get(format!("{key}?format=json"))
                .timeout(timeout);
        }
        let replies = get
            .await
            .map_err(|e| Failure::Final(unavailable(format!("get {key}: {e}"))))?;
        let reply = replies.recv_async().await.map_err(|_| {
            Failure::NoReply(unavailable(format!(
                "no service answered {key} within {:?} (none serves it, or the routers' \
                 access control refused the request)",
                self.timeout
            )))
        })?;
        let mut count = 1;
        if read == Replies::All {
            while replies.recv_async().await.is_ok() {
                count += 1;
            }
        }
        match reply.result() {
            Ok(sample) => payload::decode_sample(sample)
                .map(|r| (r, count))
                .map_err(|e| Failure::Final(malformed(&e))),
            Err(e) => Err(Failure::Final(error(
                ErrorCode::Internal,
                format!(
                    "{key} answered with an error: {}",
                    String::from_utf8_lossy(&e.payload().to_bytes())
                ),
                "",
            ))),
        }
    }

    /// Stores a batch atomically.
    pub async fn store(&self, batch: &v1::DemonstrationBatch) -> Result<v1::StoreAck, v1::Error> {
        let reply = self
            .request(&keys::library_store(&batch.task), Some(batch))
            .await?;
        ack(reply, "store")
    }

    /// Deletes examples (or the whole task) atomically.
    pub async fn delete(&self, request: &v1::DeleteRequest) -> Result<v1::StoreAck, v1::Error> {
        let reply = self
            .request(&keys::library_delete(&request.task), Some(request))
            .await?;
        ack(reply, "delete")
    }

    pub async fn tasks(&self) -> Result<v1::TaskList, v1::Error> {
        self.request_idempotent::<v1::TaskList, _>(&keys::library_tasks(), None)
            .await
    }

    pub async fn snapshot(&self, task: &str) -> Result<v1::TaskSnapshot, v1::Error> {
        let reply: v1::TaskSnapshotReply = self
            .request_idempotent::<v1::TaskList, _>(&keys::library_examples(task), None)
            .await?;
        match reply.result {
            Some(v1::task_snapshot_reply::Result::Snapshot(s)) => Ok(s),
            Some(v1::task_snapshot_reply::Result::Error(e)) => Err(e),
            None => Err(error(ErrorCode::Internal, "empty snapshot reply", "")),
        }
    }

    /// How the generalizer built a task's model: the bandwidth c in force and how it was
    /// chosen (with the leave-one-out curve), the GPR hyperparameters per output. Builds the
    /// model first if no generalizer has it yet.
    pub async fn model_info(&self, task: &str) -> Result<v1::ModelInfo, v1::Error> {
        let reply: v1::ModelInfoReply = self
            .request_idempotent::<v1::TaskList, _>(&keys::generalizer_model(task), None)
            .await?;
        match reply.result {
            Some(v1::model_info_reply::Result::Info(i)) => Ok(i),
            Some(v1::model_info_reply::Result::Error(e)) => Err(e),
            None => Err(error(ErrorCode::Internal, "empty model info reply", "")),
        }
    }

    /// Asks the generalizer for a policy by `get` on `dmplab/generalizer/<task>/query` (retried
    /// with the same request id when no replica answers, see [`Client::request_idempotent`]).
    /// A plain query: a request that names a robot is answered with `INVALID_ARGUMENT` (use
    /// [`Client::execute`]).
    pub async fn generalize(
        &self,
        request: &v1::GeneralizeRequest,
    ) -> Result<v1::Policy, v1::Error> {
        self.policy(&keys::generalizer_query(&request.task), request)
            .await
    }

    /// Asks for the policy of `request` and has `robot` execute it: a get on
    /// `dmplab/robots/<robot>/execute/<task>` (retried as [`Client::generalize`]); the generalizer
    /// also publishes the policy on the robot's trajectory key. The request's own `robot` field
    /// may be left empty. Only roles the routers allow to command that robot get through; a
    /// refused request gets no reply (`UNAVAILABLE`).
    pub async fn execute(
        &self,
        robot: &str,
        request: &v1::GeneralizeRequest,
    ) -> Result<v1::Policy, v1::Error> {
        self.policy(&keys::robot_execute(robot, &request.task), request)
            .await
    }

    async fn policy(
        &self,
        key: &str,
        request: &v1::GeneralizeRequest,
    ) -> Result<v1::Policy, v1::Error> {
        let reply: v1::GeneralizeReply = self.request_idempotent(key, Some(request)).await?;
        match reply.result {
            Some(v1::generalize_reply::Result::Policy(p)) => Ok(p),
            Some(v1::generalize_reply::Result::Error(e)) => Err(e),
            None => Err(error(ErrorCode::Internal, "empty generalize reply", "")),
        }
    }
}

/// The acknowledgement of a store or delete reply, or its error.
fn ack(reply: v1::StoreReply, what: &str) -> Result<v1::StoreAck, v1::Error> {
    match reply.result {
        Some(v1::store_reply::Result::Ack(a)) => Ok(a),
        Some(v1::store_reply::Result::Error(e)) => Err(e),
        None => Err(error(
            ErrorCode::Internal,
            format!("empty {what} reply"),
            "",
        )),
    }
}
