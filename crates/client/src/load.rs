//! A load generator (`dmplab query ... --repeat N --concurrency C [--put]`): the same request
//! sent many times through whatever sits between the client and the generalizers (routers,
//! replicas), each answer's latency measured.

use crate::client::{Client, DEFAULT_TIMEOUT};
use anyhow::Result;
use dmplab_common::payload;
use dmplab_proto::codec::{Format, encode};
use dmplab_proto::{keys, v1};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::{Semaphore, oneshot};

/// How to send the requests.
#[derive(Debug, Clone, Copy)]
pub struct Load {
    /// Requests in all (request ids `<prefix>-<k>`).
    pub repeat: usize,
    /// Requests in flight at once.
    pub concurrency: usize,
    /// At most this many requests started per second (none: as fast as the concurrency allows).
    pub rate: Option<f64>,
    /// Send by put and collect the answers on `dmplab/policies/<task>/<id>` (no client retries)
    /// instead of by get (retried with the same request id when no reply came). Either way
    /// duplicate answers are counted.
    pub put: bool,
}

/// What a load run measured.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub load: Load,
    pub sent: usize,
    /// Requests without a policy: no answer in time, or an error answer (by get and by put).
    pub failed: usize,
    /// Answers to a request already answered: further answers on its policy key (put), further
    /// replies to its get (get).
    pub duplicates: usize,
    /// Latencies of the answered requests (ms), sorted.
    pub latencies_ms: Vec<f64>,
    pub elapsed: Duration,
    pub first_error: Option<String>,
}

impl Outcome {
    /// The `q` quantile of the latencies (ms; NaN without answers).
    pub fn latency_ms(&self, q: f64) -> f64 {
        let l = &self.latencies_ms;
        if l.is_empty() {
            f64::NAN
        } else {
            l[((q * l.len() as f64).ceil() as usize).clamp(1, l.len()) - 1]
        }
    }

    /// Requests per second over the whole run.
    pub fn queries_per_second(&self) -> f64 {
        self.sent as f64 / self.elapsed.as_secs_f64()
    }
}

/// The put requests of one run waiting for their answer, by request id; the answer is the
/// request's policy or its error. Bounded by the run: at most `repeat` entries (a request that
/// timed out leaves its entry), dropped when [`run`] returns.
type Waiters = Arc<Mutex<HashMap<String, oneshot::Sender<Result<(), String>>>>>;

/// What an answer says (on a policy key, or a get's reply): `Ok` only when it carries a policy;
/// an error answer, or one with neither, is a failed request.
fn policy_or_error(reply: &v1::GeneralizeReply) -> Result<(), String> {
    match &reply.result {
        Some(v1::generalize_reply::Result::Policy(_)) => Ok(()),
        Some(v1::generalize_reply::Result::Error(e)) => {
            Err(format!("{}: {}", reply.request_id, e.message))
        }
        None => Err(format!("{}: empty answer", reply.request_id)),
    }
}

/// Sends `template` `load.repeat` times, request ids `<prefix>-<k>`.
pub async fn run(
    client: &Client,
    template: &v1::GeneralizeRequest,
    prefix: &str,
    load: Load,
) -> Result<Outcome> {
    let Load {
        repeat,
        concurrency,
        rate,
        put,
    } = load;
    let session = client.session().clone();
    // Put mode: answers arrive on the policy keys; each wakes the request waiting for it.
    let waiters: Waiters = Arc::default();
    let duplicates = Arc::new(Mutex::new(0usize));
    let _answers = if put {
        let (w, d) = (waiters.clone(), duplicates.clone());
        Some(
            session
                .declare_subscriber(keys::policy(&template.task, &format!("{prefix}-$*")))
                .callback(move |sample| {
                    let Ok(reply) = payload::decode_sample::<v1::GeneralizeReply>(&sample) else {
                        return;
                    };
                    let waiter = w
                        .lock()
                        .unwrap_or_else(|p| p.into_inner())
                        .remove(&reply.request_id);
                    match waiter {
                        Some(tx) => {
                            let _ = tx.send(policy_or_error(&reply));
                        }
                        None => *d.lock().unwrap_or_else(|p| p.into_inner()) += 1,
                    }
                })
                .await
                .map_err(|e| anyhow::anyhow!("{e}"))?,
        )
    } else {
        None
    };
    if put {
        // Let the subscription reach the routers before the first answer can come back.
        tokio::time::sleep(Duration::from_millis(300)).await;
    }
    let gate = Arc::new(Semaphore::new(concurrency));
    let started = Instant::now();
    let mut handles = Vec::with_capacity(repeat);
    let period = rate
        .filter(|r| *r > 0.0)
        .map(|r| Duration::from_secs_f64(1.0 / r));
    for k in 0..repeat {
        if let Some(p) = period {
            tokio::time::sleep_until((started + p * k as u32).into()).await;
        }
        let permit = gate.clone().acquire_owned().await?;
        let mut request = template.clone();
        request.request_id = format!("{prefix}-{k}");
        let (client, session, waiters) = (client.clone(), session.clone(), waiters.clone());
        let duplicates_of_gets = duplicates.clone();
        handles.push(tokio::spawn(async move {
            let t0 = Instant::now();
            let result = if put {
                let (tx, rx) = oneshot::channel();
                waiters
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .insert(request.request_id.clone(), tx);
                match session
                    .put(
                        keys::generalizer_query(&request.task),
                        encode(Format::Protobuf, &request),
                    )
                    .encoding(payload::encoding(Format::Protobuf))
                    .await
                {
                    Err(e) => Err(format!("put: {e}")),
                    Ok(()) => match tokio::time::timeout(DEFAULT_TIMEOUT, rx).await {
                        Ok(Ok(answer)) => answer,
                        _ => Err(format!("{}: no answer", request.request_id)),
                    },
                }
            } else {
                // Every reply counted: more than one is a duplicate answer.
                match client
                    .request_idempotent_counting::<_, v1::GeneralizeReply>(
                        &keys::generalizer_query(&request.task),
                        Some(&request),
                    )
                    .await
                {
                    Ok((reply, replies)) => {
                        *duplicates_of_gets.lock().unwrap_or_else(|p| p.into_inner()) +=
                            replies - 1;
                        policy_or_error(&reply)
                    }
                    Err(e) => Err(format!("{}: {}", request.request_id, e.message)),
                }
            };
            drop(permit);
            (t0.elapsed(), result)
        }));
    }
    let mut outcome = Outcome {
        load,
        sent: repeat,
        failed: 0,
        duplicates: 0,
        latencies_ms: Vec::with_capacity(repeat),
        elapsed: Duration::ZERO,
        first_error: None,
    };
    for h in handles {
        match h.await? {
            (t, Ok(())) => outcome.latencies_ms.push(t.as_secs_f64() * 1e3),
            (_, Err(e)) => {
                outcome.failed += 1;
                outcome.first_error.get_or_insert(e);
            }
        }
    }
    outcome.elapsed = started.elapsed();
    outcome.latencies_ms.sort_by(f64::total_cmp);
    if put {
        // Late duplicates.
        tokio::time::sleep(Duration::from_millis(300)).await;
    }
    outcome.duplicates = *duplicates.lock().unwrap_or_else(|p| p.into_inner());
    Ok(outcome)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latency_quantiles_are_nearest_rank() {
        let outcome = Outcome {
            load: Load {
                repeat: 4,
                concurrency: 1,
                rate: None,
                put: false,
            },
            sent: 4,
            failed: 0,
            duplicates: 0,
            latencies_ms: vec![1.0, 2.0, 3.0, 4.0],
            elapsed: Duration::from_secs(2),
            first_error: None,
        };
        assert_eq!(outcome.latency_ms(0.5), 2.0);
        assert_eq!(outcome.latency_ms(0.99), 4.0);
        assert_eq!(outcome.latency_ms(0.0), 1.0);
        assert_eq!(outcome.queries_per_second(), 2.0);
    }

    /// A put request counts as answered only when its answer carries a policy: an error answer
    /// (e.g. an unknown task) is a failure with its message.
    #[test]
    fn an_answer_counts_only_with_a_policy() {
        let answer = |result| v1::GeneralizeReply {
            request_id: "bench-1".into(),
            result,
        };
        let policy = v1::generalize_reply::Result::Policy(v1::Policy::default());
        assert_eq!(policy_or_error(&answer(Some(policy))), Ok(()));
        let error = v1::generalize_reply::Result::Error(v1::Error {
            message: "unknown task".into(),
            ..Default::default()
        });
        assert_eq!(
            policy_or_error(&answer(Some(error))),
            Err("bench-1: unknown task".into())
        );
        assert!(policy_or_error(&answer(None)).is_err());
    }
}
