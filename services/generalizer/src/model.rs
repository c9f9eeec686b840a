//! A task's model: its examples validated into a `dmp::TaskLibrary` (sufficient statistics and
//! GPR fit) plus the wire facts that go with it. Built by the generalizer for every task version
//! it answers, and by the robot agents, which embed a [`ModelCache`] to re-generalize the shape
//! weights inside their control loop when the target moves (Section III-C). The cache fetches
//! a task's snapshot from the library, builds its model once per library version, and drops it
//! on the library's change event ([`follow_changes`]): the model of a changed task is rebuilt on
//! its next request, that of a deleted task is freed at once.
//!
//! Memory is bounded: the cache holds at most `capacity` tasks (least recently used evicted
//! first; default [`ModelCache::DEFAULT_CAPACITY`]), and a request for a task the library does
//! not know (or cannot build) leaves nothing behind, so requests naming random tasks cannot grow
//! it. Each model is bounded in turn by the library's [`dmplab_common::Limits`] (examples per
//! task, samples, DOFs, basis functions).

use dmp::{Generalized, TaskLibrary};
use dmplab_client::Client;
use dmplab_common::convert;
use dmplab_common::payload;
use dmplab_common::wire::error;
use dmplab_proto::v1::{self, ErrorCode};
use lru::LruCache;
use std::num::NonZeroUsize;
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
/// being built wait for the same build. A failed build removes its slot, so the next request
/// retries (the library may have been briefly unreachable) and unknown tasks take no room. An
/// evicted slot still being built finishes for the requests waiting on it, uncached.
pub struct ModelCache {
    slots: Mutex<LruCache<String, Slot>>,
}

impl Default for ModelCache {
    fn default() -> Self {
        Self::new(Self::DEFAULT_CAPACITY)
    }
}

impl ModelCache {
    /// Tasks cached by default ([`dmplab_common::Limits::max_cached_models`]): far more than a
    /// lab queries at once, a bounded amount of memory.
    pub const DEFAULT_CAPACITY: usize = dmplab_common::Limits::DEFAULT.max_cached_models;

    /// A cache of at most `capacity` (at least 1) task models.
    pub fn new(capacity: usize) -> Self {
        let capacity = NonZeroUsize::new(capacity).unwrap_or(NonZeroUsize::MIN);
        Self {
            slots: Mutex::new(LruCache::new(capacity)),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, LruCache<String, Slot>> {
        self.slots.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The slot of `task`, created (evicting the least recently used when full) if absent.
    fn slot(&self, task: &str) -> Slot {
        self.lock().get_or_insert_ref(task, Slot::default).clone()
    }

    /// Tasks with a slot (built, or being built).
    pub fn len(&self) -> usize {
        self.lock().len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether `task` has a built model in the cache (does not count as a use).
    pub fn contains(&self, task: &str) -> bool {
        self.lock().peek(task).is_some_and(|s| s.get().is_some())
    }

    /// The model of `task`, fetched and built on first use.
    pub async fn get(&self, client: &Client, task: &str) -> Result<Arc<TaskModel>, v1::Error> {
        let slot = self.slot(task);
        let result = self.build_into(&slot, client, task).await;
        if result.is_err() {
            let mut slots = self.lock();
            if slots
                .peek(task)
                .is_some_and(|s| Arc::ptr_eq(s, &slot) && s.get().is_none())
            {
                slots.pop(task);
            }
        }
        result
    }

    async fn build_into(
        &self,
        slot: &Slot,
        client: &Client,
        task: &str,
    ) -> Result<Arc<TaskModel>, v1::Error> {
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
        let mut slots = self.lock();
        let stale = slots
            .peek(task)
            .is_some_and(|slot| slot.get().is_none_or(|m| m.version < version));
        if stale {
            slots.pop(task);
        }
    }

    /// Frees the model of `task` whatever its version (the task was deleted).
    pub fn forget(&self, task: &str) {
        self.lock().pop(task);
    }

    /// Applies a library change event: a deleted task's model is freed, a changed task's model
    /// is dropped if older than the event.
    pub fn on_change(&self, event: &v1::TaskChanged) {
        if event.deleted {
            self.forget(&event.task);
        } else {
            self.invalidate(&event.task, event.version);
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

#[cfg(test)]
mod tests {
    use super::*;
    use dmp::{Example, LibraryConfig, Trajectory};

    /// A built model of `task` at `version`: three 1-DOF reaches over a 1-D query.
    fn model(task: &str, version: u64) -> Arc<TaskModel> {
        let examples = (0..3)
            .map(|k| {
                let g = 0.5 + 0.25 * k as f64;
                let times: Vec<f64> = (0..=20).map(|j| j as f64 * 0.05).collect();
                let positions = times
                    .iter()
                    .map(|&t| dmp::minimum_jerk(0.0, g, 1.0, t).0)
                    .collect();
                Example {
                    query: vec![g],
                    trajectory: Trajectory::from_positions(times, 1, positions).unwrap(),
                    periodic: None,
                    extras: vec![],
                }
            })
            .collect();
        let library = TaskLibrary::new(examples, LibraryConfig::discrete(5)).unwrap();
        let goal_model = convert::goal_model(&library);
        Arc::new(TaskModel {
            task: task.to_string(),
            version,
            config: v1::TaskConfig::default(),
            library,
            ids: vec!["a".into(), "b".into(), "c".into()],
            goal_model,
        })
    }

    fn put(cache: &ModelCache, task: &str, version: u64) {
        assert!(cache.slot(task).set(model(task, version)).is_ok());
    }

    /// Past its capacity the cache evicts the least recently used task, not the oldest one.
    #[test]
    fn a_full_cache_evicts_the_least_recently_used_task() {
        let cache = ModelCache::new(2);
        put(&cache, "a", 1);
        put(&cache, "b", 1);
        cache.slot("a"); // a request for a: b is now the least recently used
        put(&cache, "c", 1);
        assert_eq!(cache.len(), 2);
        assert!(cache.contains("a") && cache.contains("c"));
        assert!(!cache.contains("b"));
    }

    /// A delete event frees the task's model whatever its version; a change event drops only
    /// models older than it.
    #[test]
    fn deletes_free_the_model_and_changes_drop_only_older_models() {
        let cache = ModelCache::new(4);
        put(&cache, "kept", 5);
        put(&cache, "deleted", 5);
        let event = |task: &str, version, deleted| v1::TaskChanged {
            task: task.into(),
            version,
            deleted,
        };
        cache.on_change(&event("kept", 5, false));
        assert!(
            cache.contains("kept"),
            "an event of the cached version keeps it"
        );
        cache.on_change(&event("deleted", 0, true));
        assert!(!cache.contains("deleted"));
        assert_eq!(cache.len(), 1);
        cache.on_change(&event("kept", 6, false));
        assert!(cache.is_empty());
    }
}
