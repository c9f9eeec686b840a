//! Record requests (`dmplab/robots/<robot>/record`, `RecordRequest`): kept until the execution
//! they name is validated (at most [`MAX_PENDING`], for [`KEEP`]), then a [`Recorder`] sized for
//! that execution goes to the servo thread ahead of it; when it completes, the recorded
//! commands are stored through the library's store key and the report says how
//! (`ExecutionReport.recorded` or `.record_error`).

use super::Shared;
use crate::plan::Plan;
use crate::record::Recorder;
use crate::servo::Command;
use dmplab_common::limits::Payload;
use dmplab_common::{payload, wire};
use dmplab_proto::keys;
use dmplab_proto::v1::{self, ErrorCode};
use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tracing::warn;

/// Most record requests waiting for their execution.
pub const MAX_PENDING: usize = 16;
/// How long a record request waits for its execution.
pub const KEEP: Duration = Duration::from_secs(60);

#[derive(Debug, Default)]
pub(super) struct Pending {
    requests: Mutex<VecDeque<(Instant, v1::RecordRequest)>>,
}

impl Pending {
    fn take(&self, request_id: &str) -> Option<v1::RecordRequest> {
        let mut q = self.requests.lock().unwrap_or_else(|p| p.into_inner());
        q.retain(|(t, _)| t.elapsed() < KEEP);
        let i = q.iter().position(|(_, r)| r.request_id == request_id)?;
        q.remove(i).map(|(_, r)| r)
    }

    fn add(&self, request: v1::RecordRequest) {
        let mut q = self.requests.lock().unwrap_or_else(|p| p.into_inner());
        q.retain(|(_, r)| r.request_id != request.request_id);
        if q.len() >= MAX_PENDING {
            q.pop_front();
        }
        q.push_back((Instant::now(), request));
    }
}

/// Checks a record request: ids, a finite non-empty query within the limits.
fn check(r: &v1::RecordRequest, limits: &dmplab_common::Limits) -> Result<(), v1::Error> {
    let invalid = |m: String, f: &str| wire::error(ErrorCode::InvalidArgument, m, f);
    keys::check_id("request id", &r.request_id)
        .map_err(|e| invalid(e.to_string(), "request_id"))?;
    keys::check_id("task", &r.task).map_err(|e| invalid(e.to_string(), "task"))?;
    if !r.id.is_empty() {
        keys::check_id("id", &r.id).map_err(|e| invalid(e.to_string(), "id"))?;
    }
    if r.query.is_empty() || r.query.iter().any(|v| !v.is_finite()) {
        return Err(invalid(
            "the query must be non-empty and finite".into(),
            "query",
        ));
    }
    if r.query.len() > limits.max_query_dim {
        return Err(invalid(
            format!(
                "{} query values exceed max_query_dim = {}",
                r.query.len(),
                limits.max_query_dim
            ),
            "query",
        ));
    }
    Ok(())
}

/// Subscribes to the robot's record key.
pub(super) async fn subscribe(
    session: &zenoh::Session,
    shared: Arc<Shared>,
) -> anyhow::Result<tokio::task::JoinHandle<()>> {
    let requests = session
        .declare_subscriber(keys::robot_record(&shared.config.id))
        .await
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(tokio::spawn(async move {
        while let Ok(sample) = requests.recv_async().await {
            let (_, decoded) = payload::decode_within::<v1::RecordRequest>(
                sample.encoding(),
                Some(sample.payload()),
                &shared.config.limits,
                Payload::Target,
            );
            match decoded.and_then(|r| check(&r, &shared.config.limits).map(|()| r)) {
                Ok(r) => shared.recordings.add(r),
                Err(e) => warn!(error = e.message, "record request ignored"),
            }
        }
    }))
}

impl Shared {
    /// Before `plan` goes to the servo thread: if a record request names it, the recorder for
    /// it (discrete executions only: a periodic one has no end to store at).
    pub(super) fn attach_recording(&self, plan: &Plan) {
        let Some(request) = self.recordings.take(&plan.request_id) else {
            return;
        };
        if !matches!(plan.policy, dmp::Policy::Discrete(_)) {
            warn!(
                request_id = plan.request_id,
                "only discrete executions are recorded"
            );
            return;
        }
        let names = self.kinematics.joint_names();
        let dofs = plan.joints.iter().map(|&j| names[j].to_string()).collect();
        let ticks = (plan.duration / self.dt).ceil() as usize + 2;
        self.send(Command::Record(Box::new(Recorder::new(
            &request, dofs, ticks,
        ))));
    }

    /// Stores what an execution commanded, then publishes its report saying how.
    pub(super) async fn store_recording(
        self: Arc<Self>,
        mut report: v1::ExecutionReport,
        recorder: Box<Recorder>,
    ) -> v1::ExecutionReport {
        let demo = recorder.demonstration();
        let batch = v1::DemonstrationBatch {
            task: recorder.task.clone(),
            demonstrations: vec![demo],
            config: Some(v1::TaskConfig {
                kind: v1::MovementKind::Discrete as i32,
                dof_names: recorder.dof_names.clone(),
                ..Default::default()
            }),
            replace_config: false,
        };
        match self.client.store(&batch).await {
            Ok(ack) => report.recorded = Some(ack),
            Err(e) => report.record_error = Some(e),
        }
        report
    }
}
