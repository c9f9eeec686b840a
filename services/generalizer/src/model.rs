//! A task's model: its examples validated into a `dmp::TaskLibrary` (sufficient statistics and
//! GPR fit) plus the wire facts that go with it. Built by the generalizer for every task version
//! it answers, and by the robot agents, which embed a [`ModelCache`] to re-generalize the shape
//! weights inside their control loop when the target moves (Section III-C). The cache fetches
//! a task's snapshot from the library, builds its model once per library version, and drops it
//! on the library's change event ([`follow_changes`]).

use dmp::{Generalized, TaskLibrary};
use dmplab_client::Client;
use dmplab_common::convert;
use dmplab_common::payload;
use dmplab_common::wire::error;
use dmplab_proto::v1::{self, ErrorCode};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use tokio::sync::OnceCell;

/// Everything needed to answer queries of one task version.
pub struct TaskModel {
    pub task: String,
    pub version: u64,
    pub config: v1::TaskConfig,
    pub library: TaskLibrary,
    /// Demonstration ids by library index.
    pub ids: Vec<String>,
    pub goal_model: v1::GoalModel,
}

impl TaskModel {
    /// Builds the model of a snapshot (validation, sufficient statistics, GPR fit).
    pub fn build(snapshot: v1::TaskSnapshot) -> Result<Self, v1::Error> {
        let config = snapshot.config.clone().ok_or_else(|| {
            error(
                ErrorCode::Internal,
                format!("task {} has no configuration", snapshot.task),
                "",
            )
        })?;
        let ids: Vec<String> = snapshot
            .demonstrations
            .iter()
            .map(|d| d.id.clone())
            .collect();
        let examples = snapshot
            .demonstrations
            .iter()
            .map(|d| convert::example_from_wire(d, &config))
            .collect::<Result<Vec<_>, _>>()?;
        let library = TaskLibrary::new(examples, convert::library_config(&config)?)
            .map_err(|e| convert::from_dmp(&e, "", &ids))?;
        let goal_model = convert::goal_model(&library);
        Ok(Self {
            task: snapshot.task,
            version: snapshot.version,
            config,
            library,
            ids,
            goal_model,
        })
    }

    /// Generalizes to `query`; errors name examples by id.
    pub fn generalize(
        &self,
        query: &[f64],
        options: &dmp::QueryOptions,
    ) -> Result<Generalized, v1::Error> {
        self.library
            .generalize(query, options)
            .map_err(|e| convert::from_dmp(&e, "", &self.ids))
    }
}

type Slot = Arc<OnceCell<Arc<TaskModel>>>;

/// The cache. A model is built at most once per slot; concurrent requests for a task that is
/// being built wait for the same build. A failed build leaves the slot empty, so the next request
/// retries (the library may have been briefly unreachable).
#[derive(Default)]
pub struct ModelCache {
    slots: Mutex<HashMap<String, Slot>>,
}

impl ModelCache {
    /// The model of `task`, fetched and built on first use.
    pub async fn get(&self, client: &Client, task: &str) -> Result<Arc<TaskModel>, v1::Error> {
        let slot = {
            let mut slots = self.slots.lock().unwrap_or_else(|p| p.into_inner());
            slots.entry(task.to_string()).or_default().clone()
        };
        slot.get_or_try_init(|| async {
            let snapshot = client.snapshot(task).await.map_err(|mut e| {
                if e.code == ErrorCode::Unavailable as i32 {
                    e.code = ErrorCode::LibraryUnavailable as i32;
                    e.message = format!("the library did not answer: {}", e.message);
                }
                e
            })?;
            let model = tokio::task::spawn_blocking(move || TaskModel::build(snapshot))
                .await
                .map_err(|e| {
                    error(ErrorCode::Internal, format!("model build failed: {e}"), "")
                })??;
            tracing::info!(
                task = model.task,
                version = model.version,
                examples = model.ids.len(),
                "built task model"
            );
            Ok(Arc::new(model))
        })
        .await
        .cloned()
    }

    /// Drops the cached model of `task` if it is older than `version` (a change event).
    pub fn invalidate(&self, task: &str, version: u64) {
        let mut slots = self.slots.lock().unwrap_or_else(|p| p.into_inner());
        let stale = slots
            .get(task)
            .is_some_and(|slot| slot.get().is_none_or(|m| m.version < version));
        if stale {
            slots.remove(task);
        }
    }
}

/// Calls `on_change` with every change event of the library (`dmplab/library/*/changed`), e.g.
/// to retire cached task models; the returned task runs until aborted.
pub async fn follow_changes(
    session: &zenoh::Session,
    on_change: impl Fn(v1::TaskChanged) + Send + 'static,
) -> Result<tokio::task::JoinHandle<()>, zenoh::Error> {
    let changes = session
        .declare_subscriber(dmplab_proto::keys::library_changed("*"))
        .await?;
    Ok(tokio::spawn(async move {
        while let Ok(sample) = changes.recv_async().await {
            match payload::decode_sample::<v1::TaskChanged>(&sample) {
                Ok(event) => on_change(event),
                Err(e) => tracing::warn!(error = %e, "undecodable change event"),
            }
        }
    }))
}
