//! Waiting for execution reports from the client side (the robot tour, tests, tools): one
//! subscriber to every robot's report key, reports kept by request id until someone asks for
//! them.

use dmplab_common::payload;
use dmplab_proto::{keys, v1};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::sync::Notify;
use zenoh::Session;

/// Collects `ExecutionReport`s published on `dmplab/robots/*/report`.
pub struct ReportCollector {
    reports: Arc<(Mutex<HashMap<String, v1::ExecutionReport>>, Notify)>,
    task: tokio::task::JoinHandle<()>,
}

impl Drop for ReportCollector {
    fn drop(&mut self) {
        self.task.abort();
    }
}

impl ReportCollector {
    pub async fn start(session: &Session) -> anyhow::Result<Self> {
        let subscriber = session
            .declare_subscriber(keys::robot_report("*"))
            .await
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let reports: Arc<(Mutex<HashMap<String, v1::ExecutionReport>>, Notify)> = Arc::default();
        let sink = reports.clone();
        let task = tokio::spawn(async move {
            while let Ok(sample) = subscriber.recv_async().await {
                if let Ok(r) = payload::decode_sample::<v1::ExecutionReport>(&sample) {
                    let mut map = sink.0.lock().unwrap_or_else(|p| p.into_inner());
                    map.insert(r.request_id.clone(), r);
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
                return Some(r);
            }
            if tokio::time::timeout_at(deadline, notified).await.is_err() {
                return None;
            }
        }
    }
}
