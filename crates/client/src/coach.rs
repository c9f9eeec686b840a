//! Coaching sessions from the client side (docs/coaching.md): start, stop, abort and status
//! requests, the status stream, and [`Teacher`], which puts teacher samples on a session's
//! teacher key.

use crate::client::Client;
use dmplab_common::payload;
use dmplab_proto::codec::{Format, decode, encode};
use dmplab_proto::keys;
use dmplab_proto::v1;
use zenoh::Session;

/// A coaching reply as a result: the status (and, for stop, the store's acknowledgement).
pub type CoachResult = Result<(v1::CoachStatus, Option<v1::StoreAck>), v1::Error>;

fn result(reply: Result<v1::CoachReply, v1::Error>) -> CoachResult {
    let reply = reply?;
    match reply.result {
        Some(v1::coach_reply::Result::Status(s)) => Ok((s, reply.stored)),
        Some(v1::coach_reply::Result::Error(e)) => Err(e),
        None => Err(dmplab_common::wire::error(
            v1::ErrorCode::Malformed,
            "a coach reply with neither status nor error",
            "",
        )),
    }
}

impl Client {
    /// Starts coaching session `session`.
    pub async fn coach_start(&self, session: &str, start: &v1::CoachStart) -> CoachResult {
        result(self.request(&keys::coach_start(session), Some(start)).await)
    }

    /// Stops `session`: its last periods become one demonstration (the ack says where).
    pub async fn coach_stop(&self, session: &str) -> CoachResult {
        result(
            self.request::<v1::CoachStart, _>(&keys::coach_stop(session), None)
                .await,
        )
    }

    /// Aborts `session`: nothing is stored.
    pub async fn coach_abort(&self, session: &str) -> CoachResult {
        result(
            self.request::<v1::CoachStart, _>(&keys::coach_abort(session), None)
                .await,
        )
    }

    /// The latest status of `session`.
    pub async fn coach_status(&self, session: &str) -> CoachResult {
        result(
            self.request_idempotent::<v1::CoachStart, _>(&keys::coach_status(session), None)
                .await,
        )
    }
}

/// Puts teacher samples of one session (protobuf), numbering them 1, 2, ...
pub struct Teacher {
    publisher: zenoh::pubsub::Publisher<'static>,
    seq: u64,
}

impl Teacher {
    pub async fn new(session: &Session, coaching: &str) -> anyhow::Result<Self> {
        let publisher = session
            .declare_publisher(keys::coach_teacher(coaching))
            .encoding(payload::encoding(Format::Protobuf))
            .await
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        Ok(Self { publisher, seq: 0 })
    }

    /// Waits until a coach subscribes to the session's teacher key (samples put before that
    /// are lost), at most `timeout`; whether one does.
    pub async fn wait_for_coach(&self, timeout: std::time::Duration) -> bool {
        let deadline = tokio::time::Instant::now() + timeout;
        loop {
            if self
                .publisher
                .matching_status()
                .await
                .is_ok_and(|m| m.matching())
            {
                return true;
            }
            if tokio::time::Instant::now() >= deadline {
                return false;
            }
            tokio::time::sleep(std::time::Duration::from_millis(20)).await;
        }
    }

    /// One sample at teacher time `time`, positions in the session's teacher-DOF order.
    pub async fn send(&mut self, time: f64, positions: &[f64]) -> anyhow::Result<()> {
        self.seq += 1;
        let sample = v1::TeacherSample {
            time,
            positions: positions.to_vec(),
            seq: self.seq,
            ..Default::default()
        };
        self.publisher
            .put(encode(Format::Protobuf, &sample))
            .await
            .map_err(|e| anyhow::anyhow!("{e}"))
    }
}

/// Subscribes to `session`'s status stream; each status goes to the returned channel.
pub async fn statuses(
    session: &Session,
    coaching: &str,
) -> anyhow::Result<(
    zenoh::pubsub::Subscriber<()>,
    tokio::sync::mpsc::UnboundedReceiver<v1::CoachStatus>,
)> {
    let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
    let subscriber = session
        .declare_subscriber(keys::coach_status(coaching))
        .callback(move |s| {
            let format = payload::format_of(s.encoding(), &s.payload().to_bytes());
            if let Ok(status) = decode::<v1::CoachStatus>(format, &s.payload().to_bytes()) {
                let _ = tx.send(status);
            }
        })
        .await
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok((subscriber, rx))
}
