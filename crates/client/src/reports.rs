//! Waiting for execution reports from the client side (the robot tour, tests, tools): one
//! subscriber to every robot's report key, reports kept by request id until someone asks for
//! them. Reports nobody asks for do not pile up: at most [`ReportCollector::KEPT`] are kept,
//! the oldest dropped first.

use dmplab_common::payload;
use dmplab_proto::{keys, v1};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::sync::Notify;
use zenoh::Session;

/// Reports by request id, with their arrival number (to drop the oldest).
type Kept = HashMap<String, (u64, v1::ExecutionReport)>;

/// Collects `ExecutionReport`s published on `dmplab/robots/*/report`.
pub struct ReportCollector {
    reports: Arc<(Mutex<Kept>, Notify)>,
    task: tokio::task::JoinHandle<()>,
}

impl Drop for ReportCollector {
    fn drop(&mut self) {
        self.task.abort();
    }
}

/// Keeps `r`, dropping the oldest report when more than `kept` are held.
fn keep(map: &mut Kept, seq: u64, r: v1::ExecutionReport, kept: usize) {
    map.insert(r.request_id.clone(), (seq, r));
    if map.len() > kept
        && let Some(oldest) = map
            .iter()
            .min_by_key(|(_, (s, _))| *s)
            .map(|(id, _)| id.clone())
    {
        map.remove(&oldest);
    }
}

impl ReportCollector {
    /// Most reports kept for requests nobody has waited for yet.
    pub const KEPT: usize = 4096;

    pub async fn start(session: &Session) -> anyhow::Result<Self> {
        let subscriber = session
            .declare_subscriber(keys::robot_report("*"))
            .await
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let reports: Arc<(Mutex<Kept>, Notify)> = Arc::default();
        let sink = reports.clone();
        let task = tokio::spawn(async move {
            let mut seq = 0;
            while let Ok(sample) = subscriber.recv_async().await {
                if let Ok(r) = payload::decode_sample::<v1::ExecutionReport>(&sample) {
                    seq += 1;
                    let mut map = sink.0.lock().unwrap_or_else(|p| p.into_inner());
                    keep(&mut map, seq, r, Self::KEPT);
                    sink.1.notify_waiters();
                }
            }
        });
        Ok(Self { reports, task })
    }

    /// The report of `request_id`, waiting up to `timeout` for it.
    pub async fn wait(&self, request_id: &str, timeout: Duration) -> Option<v1::ExecutionReport> {
        let deadline = tokio::time::Instant::now() + timeout;
        loop {
            let notified = self.reports.1.notified();
            if let Some(r) = self
                .reports
                .0
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .remove(request_id)
            {
                return Some(r.1);
            }
            if tokio::time::timeout_at(deadline, notified).await.is_err() {
                return None;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Past `kept` reports the oldest is dropped; the newer ones stay.
    #[test]
    fn the_oldest_report_is_dropped_past_the_bound() {
        let mut map = Kept::new();
        for (seq, id) in [(1, "a"), (2, "b"), (3, "c")] {
            let r = v1::ExecutionReport {
                request_id: id.into(),
                ..Default::default()
            };
            keep(&mut map, seq, r, 2);
        }
        let mut ids: Vec<&str> = map.keys().map(String::as_str).collect();
        ids.sort();
        assert_eq!(ids, ["b", "c"]);
    }
}
