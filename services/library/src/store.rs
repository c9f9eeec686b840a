//! Durable storage of demonstrations in redb (embedded, ACID, fsync on every commit).
//!
//! Tables: `demos` maps (task, id) to a protobuf `Demonstration`, `configs` maps a task to its
//! protobuf `TaskConfig`, `versions` maps a task to its version. The version increases with every
//! change and is never reused, even across deletion and re-creation of a task, so a generalizer
//! that caches by (task, version) cannot serve stale models. An in-memory index (DOFs, query
//! dimension, query points per task) is rebuilt on open and makes validation of a new example
//! O(1) in the size of its task.

use dmplab_common::Limits;
use dmplab_common::convert::{self, resolve_config};
use dmplab_common::wire::error;
use dmplab_proto::v1::{self, ErrorCode, MovementKind};
use prost::Message;
use redb::{Database, ReadableDatabase, ReadableTable, TableDefinition};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;
use std::sync::Mutex;

const DEMOS: TableDefinition<(&str, &str), &[u8]> = TableDefinition::new("demos");
const CONFIGS: TableDefinition<&str, &[u8]> = TableDefinition::new("configs");
const VERSIONS: TableDefinition<&str, u64> = TableDefinition::new("versions");

/// What validation needs to know about a task without reading its demonstrations.
#[derive(Debug, Clone, Default)]
struct TaskIndex {
    version: u64,
    config: Option<v1::TaskConfig>,
    shape: Option<Shape>,
    /// Query point (as bit patterns) -> the demonstrations at it (several when the task keeps
    /// repeated demonstrations).
    queries: HashMap<Vec<u64>, BTreeSet<String>>,
    /// Demonstration id -> its query point.
    ids: BTreeMap<String, Vec<u64>>,
}

impl TaskIndex {
    fn insert(&mut self, id: &str, q: Vec<u64>) {
        self.queries
            .entry(q.clone())
            .or_default()
            .insert(id.to_string());
        self.ids.insert(id.to_string(), q);
    }

    /// Forgets demonstration `id` (and its query point, if no other demonstration has it).
    fn remove(&mut self, id: &str) {
        if let Some(q) = self.ids.remove(id)
            && let Some(at) = self.queries.get_mut(&q)
        {
            at.remove(id);
            if at.is_empty() {
                self.queries.remove(&q);
            }
        }
    }
}

/// Dimensions every example of a task shares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Shape {
    dofs: usize,
    query_dim: usize,
    extras: usize,
}

fn bits(q: &[f64]) -> Vec<u64> {
    // +0.0 and -0.0 are the same query point.
    q.iter()
        .map(|v| if *v == 0.0 { 0 } else { v.to_bits() })
        .collect()
}

fn storage_error(e: impl std::fmt::Display) -> v1::Error {
    error(ErrorCode::Storage, format!("storage: {e}"), "")
}

/// The library's data.
pub struct Store {
    db: Database,
    index: Mutex<HashMap<String, TaskIndex>>,
    limits: Limits,
}

impl Store {
    /// Opens (or creates) the database in `dir`.
    pub fn open(dir: &Path) -> anyhow::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let db = Database::create(dir.join("library.redb"))?;
        {
            let txn = db.begin_write()?;
            txn.open_table(DEMOS)?;
            txn.open_table(CONFIGS)?;
            txn.open_table(VERSIONS)?;
            txn.commit()?;
        }
        let store = Self {
            db,
            index: Mutex::new(HashMap::new()),
            limits: Limits::default(),
        };
        store.rebuild_index()?;
        Ok(store)
    }

    /// The store with `limits` on what it accepts (the defaults otherwise). Limits bound new
    /// input: what is stored already stays readable if they are lowered.
    pub fn with_limits(mut self, limits: Limits) -> Self {
        self.limits = limits;
        self
    }

    /// The limits on what the store (and the library service in front of it) accepts.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    fn rebuild_index(&self) -> anyhow::Result<()> {
        let txn = self.db.begin_read()?;
        let mut index: HashMap<String, TaskIndex> = HashMap::new();
        for entry in txn.open_table(VERSIONS)?.iter()? {
            let (task, version) = entry?;
            index.entry(task.value().to_string()).or_default().version = version.value();
        }
        for entry in txn.open_table(CONFIGS)?.iter()? {
            let (task, bytes) = entry?;
            index.entry(task.value().to_string()).or_default().config =
                Some(v1::TaskConfig::decode(bytes.value())?);
        }
        for entry in txn.open_table(DEMOS)?.iter()? {
            let (key, bytes) = entry?;
            let (task, id) = key.value();
            let demo = v1::Demonstration::decode(bytes.value())?;
            let t = index.entry(task.to_string()).or_default();
            let config = t.config.clone().unwrap_or_default();
            t.shape.get_or_insert(shape_of(&demo, &config));
            let q = bits(&demo.query);
            t.insert(id, q);
        }
        *self.index.lock().unwrap_or_else(|p| p.into_inner()) = index;
        Ok(())
    }

    /// Stores a batch atomically: every demonstration is validated first, then all are written
    /// in one transaction (fsync on commit), or none is.
    pub fn store(
        &self,
        task: &str,
        batch: &v1::DemonstrationBatch,
    ) -> Result<v1::StoreAck, v1::Error> {
        dmplab_proto::keys::check_id("task", task)
            .map_err(|e| error(ErrorCode::InvalidArgument, e.to_string(), "task"))?;
        if !batch.task.is_empty() && batch.task != task {
            return Err(error(
                ErrorCode::InvalidArgument,
                format!(
                    "the batch names task {:?} but was sent to task {task:?}",
                    batch.task
                ),
                "task",
            ));
        }
        if batch.demonstrations.is_empty() {
            return Err(error(
                ErrorCode::InvalidArgument,
                "the batch holds no demonstration",
                "demonstrations",
            ));
        }
        self.limits.check_batch(batch)?;
        let mut index = self.index.lock().unwrap_or_else(|p| p.into_inner());
        let current = index.get(task).cloned().unwrap_or_default();
        let exists = !current.ids.is_empty();
        let kind_hint = batch
            .demonstrations
            .iter()
            .map(|d| convert::kind(d.kind))
            .find(|k| *k != MovementKind::Unspecified)
            .unwrap_or(MovementKind::Discrete);
        let config = match (&current.config, batch.replace_config || !exists) {
            (Some(c), false) => c.clone(),
            (existing, _) => {
                resolve_config(batch.config.as_ref().or(existing.as_ref()), kind_hint)?
            }
        };
        let config_changed = current.config.as_ref() != Some(&config);
        // Replacing the configuration of a populated task re-validates what it holds.
        let mut next = current.clone();
        next.config = Some(config.clone());
        if config_changed && exists {
            let stored = self.demonstrations(task)?;
            next.shape = None;
            for (i, d) in stored.iter().enumerate() {
                validate_into(&mut next, d, &config, &format!("stored[{}]", d.id)).map_err(
                    |mut e| {
                        e.message = format!(
                            "the new configuration rejects stored example {}: {}",
                            stored[i].id, e.message
                        );
                        e
                    },
                )?;
            }
        }
        let mut encoded = Vec::with_capacity(batch.demonstrations.len());
        for (i, d) in batch.demonstrations.iter().enumerate() {
            let field = format!("demonstrations[{i}]");
            dmplab_proto::keys::check_id("id", &d.id).map_err(|e| {
                error(
                    ErrorCode::InvalidArgument,
                    e.to_string(),
                    format!("{field}.id"),
                )
            })?;
            if !d.task.is_empty() && d.task != task {
                return Err(error(
                    ErrorCode::InvalidArgument,
                    format!(
                        "demonstration {} names task {:?}, not {task:?}",
                        d.id, d.task
                    ),
                    format!("{field}.task"),
                ));
            }
            validate_into(&mut next, d, &config, &field)?;
            self.limits.check_examples(next.ids.len())?;
            let mut stored = d.clone();
            stored.task = task.to_string();
            encoded.push((d.id.clone(), stored.encode_to_vec()));
        }
        next.version = current.version + 1;
        let write = || -> Result<(), redb::Error> {
            let txn = self.db.begin_write()?;
            {
                let mut demos = txn.open_table(DEMOS)?;
                for (id, bytes) in &encoded {
                    demos.insert((task, id.as_str()), bytes.as_slice())?;
                }
                txn.open_table(CONFIGS)?
                    .insert(task, config.encode_to_vec().as_slice())?;
                txn.open_table(VERSIONS)?.insert(task, next.version)?;
            }
            txn.commit()?;
            Ok(())
        };
        write().map_err(storage_error)?;
        let ack = v1::StoreAck {
            task: task.to_string(),
            version: next.version,
            ids: encoded.into_iter().map(|(id, _)| id).collect(),
        };
        index.insert(task.to_string(), next);
        Ok(ack)
    }

    /// Deletes demonstrations (or the whole task); the version still increases.
    pub fn delete(
        &self,
        task: &str,
        request: &v1::DeleteRequest,
    ) -> Result<v1::StoreAck, v1::Error> {
        self.limits.check_delete(request)?;
        let mut index = self.index.lock().unwrap_or_else(|p| p.into_inner());
        let Some(current) = index
            .get(task)
            .cloned()
            .filter(|t| !t.ids.is_empty() || t.config.is_some())
        else {
            return Err(unknown_task(task));
        };
        let ids: Vec<String> = if request.all {
            current.ids.keys().cloned().collect()
        } else {
            for (i, id) in request.ids.iter().enumerate() {
                if !current.ids.contains_key(id) {
                    return Err(error(
                        ErrorCode::InvalidArgument,
                        format!("task {task:?} has no demonstration {id:?}"),
                        format!("ids[{i}]"),
                    ));
                }
            }
            request.ids.clone()
        };
        let mut next = current.clone();
        next.version += 1;
        for id in &ids {
            next.remove(id);
        }
        if request.all {
            next.config = None;
        }
        if next.ids.is_empty() {
            next.shape = None;
        }
        let write = || -> Result<(), redb::Error> {
            let txn = self.db.begin_write()?;
            {
                let mut demos = txn.open_table(DEMOS)?;
                for id in &ids {
                    demos.remove((task, id.as_str()))?;
                }
                if request.all {
                    txn.open_table(CONFIGS)?.remove(task)?;
                }
                txn.open_table(VERSIONS)?.insert(task, next.version)?;
            }
            txn.commit()?;
            Ok(())
        };
        write().map_err(storage_error)?;
        let ack = v1::StoreAck {
            task: task.to_string(),
            version: next.version,
            ids,
        };
        index.insert(task.to_string(), next);
        Ok(ack)
    }

    /// The task's configuration.
    pub fn config(&self, task: &str) -> Result<v1::TaskConfig, v1::Error> {
        let index = self.index.lock().unwrap_or_else(|p| p.into_inner());
        index
            .get(task)
            .and_then(|t| t.config.clone())
            .ok_or_else(|| unknown_task(task))
    }

    /// Sets a task's configuration (re-validating what it holds).
    pub fn set_config(
        &self,
        task: &str,
        config: &v1::TaskConfig,
    ) -> Result<v1::TaskConfig, v1::Error> {
        dmplab_proto::keys::check_id("task", task)
            .map_err(|e| error(ErrorCode::InvalidArgument, e.to_string(), "task"))?;
        self.limits.check_config(config)?;
        let mut index = self.index.lock().unwrap_or_else(|p| p.into_inner());
        let current = index.get(task).cloned().unwrap_or_default();
        let resolved = resolve_config(Some(config), MovementKind::Unspecified)?;
        let mut next = current.clone();
        next.config = Some(resolved.clone());
        next.shape = None;
        for d in self.demonstrations(task)? {
            validate_into(&mut next, &d, &resolved, &format!("stored[{}]", d.id))?;
        }
        next.version = current.version + 1;
        let write = || -> Result<(), redb::Error> {
            let txn = self.db.begin_write()?;
            txn.open_table(CONFIGS)?
                .insert(task, resolved.encode_to_vec().as_slice())?;
            txn.open_table(VERSIONS)?.insert(task, next.version)?;
            txn.commit()?;
            Ok(())
        };
        write().map_err(storage_error)?;
        index.insert(task.to_string(), next);
        Ok(resolved)
    }

    /// The current version of a task (0 if it never existed).
    pub fn version(&self, task: &str) -> u64 {
        let index = self.index.lock().unwrap_or_else(|p| p.into_inner());
        index.get(task).map_or(0, |t| t.version)
    }

    /// Every demonstration of a task, ordered by id.
    pub fn demonstrations(&self, task: &str) -> Result<Vec<v1::Demonstration>, v1::Error> {
        let read = || -> Result<Vec<v1::Demonstration>, anyhow::Error> {
            let txn = self.db.begin_read()?;
            let table = txn.open_table(DEMOS)?;
            let mut out = Vec::new();
            for entry in table.range((task, "")..)? {
                let (key, bytes) = entry?;
                if key.value().0 != task {
                    break;
                }
                out.push(v1::Demonstration::decode(bytes.value())?);
            }
            Ok(out)
        };
        read().map_err(storage_error)
    }

    /// What the generalizer needs: configuration, version and examples, read consistently.
    pub fn snapshot(&self, task: &str) -> Result<v1::TaskSnapshot, v1::Error> {
        // Holding the index lock keeps writers out between reading the version and the data.
        let index = self.index.lock().unwrap_or_else(|p| p.into_inner());
        let t = index
            .get(task)
            .filter(|t| !t.ids.is_empty())
            .ok_or_else(|| unknown_task(task))?;
        let (version, config) = (t.version, t.config.clone());
        let demonstrations = self.demonstrations(task)?;
        drop(index);
        Ok(v1::TaskSnapshot {
            task: task.to_string(),
            version,
            config,
            demonstrations,
        })
    }

    /// Every task with at least one demonstration.
    pub fn tasks(&self) -> v1::TaskList {
        let index = self.index.lock().unwrap_or_else(|p| p.into_inner());
        let mut tasks: Vec<v1::TaskSummary> = index
            .iter()
            .filter(|(_, t)| !t.ids.is_empty())
            .map(|(name, t)| v1::TaskSummary {
                task: name.clone(),
                version: t.version,
                examples: t.ids.len() as u32,
                kind: t.config.as_ref().map_or(0, |c| c.kind),
                dofs: t.shape.map_or(0, |s| s.dofs as u32),
                query_dim: t.shape.map_or(0, |s| s.query_dim as u32),
            })
            .collect();
        tasks.sort_by(|a, b| a.task.cmp(&b.task));
        v1::TaskList { tasks }
    }
}

fn unknown_task(task: &str) -> v1::Error {
    error(
        ErrorCode::UnknownTask,
        format!("the library has no task {task:?}"),
        "task",
    )
}

fn shape_of(d: &v1::Demonstration, config: &v1::TaskConfig) -> Shape {
    let dofs = if !d.dof_names.is_empty() {
        d.dof_names.len()
    } else if !config.dof_names.is_empty() {
        config.dof_names.len()
    } else {
        d.positions.len() / d.times.len().max(1)
    };
    Shape {
        dofs,
        query_dim: d.query.len(),
        extras: d.extras.len(),
    }
}

/// Validates one demonstration (math checks, task consistency, duplicate query points) and
/// records it in `index`.
fn validate_into(
    index: &mut TaskIndex,
    d: &v1::Demonstration,
    config: &v1::TaskConfig,
    field: &str,
) -> Result<(), v1::Error> {
    let qualify = |mut e: v1::Error| {
        e.field = if e.field.is_empty() {
            field.to_string()
        } else {
            format!("{field}.{}", e.field)
        };
        e
    };
    // Cartesian demonstrations pass the pose checks too (quaternions, jumps, the turn).
    let (shape, query) = if dmplab_common::cartesian::is_cartesian(config) {
        let example = dmplab_common::cartesian::example_from_wire(d, config).map_err(qualify)?;
        let shape = Shape {
            dofs: example.trajectory.position().dofs(),
            query_dim: example.query.len(),
            extras: 0,
        };
        (shape, example.query)
    } else {
        let example = convert::example_from_wire(d, config).map_err(qualify)?;
        let shape = Shape {
            dofs: example.trajectory.dofs(),
            query_dim: example.query.len(),
            extras: example.extras.len(),
        };
        (shape, example.query)
    };
    // Replacing a demonstration frees its query point.
    index.remove(&d.id);
    let inconsistent = |what: &str, expected: usize, got: usize, f: &str| {
        error(
            ErrorCode::Inconsistent,
            format!(
                "demonstration {} has {got} {what}, the task has {expected}",
                d.id
            ),
            format!("{field}.{f}"),
        )
    };
    if let Some(s) = index.shape.filter(|_| !index.ids.is_empty()) {
        let checks = [
            ("degrees of freedom", s.dofs, shape.dofs, "positions"),
            ("query coordinates", s.query_dim, shape.query_dim, "query"),
            ("extra outputs", s.extras, shape.extras, "extras"),
        ];
        if let Some(&(what, expected, got, f)) = checks.iter().find(|c| c.1 != c.2) {
            return Err(inconsistent(what, expected, got, f));
        }
    }
    let q = bits(&query);
    let reject_repeats =
        dmplab_common::generalization::repeated_queries(config) == dmp::RepeatedQueries::Reject;
    if reject_repeats && let Some(other) = index.queries.get(&q).and_then(|s| s.first()) {
        return Err(error(
            ErrorCode::DuplicateQuery,
            format!(
                "demonstration {} has the same query point as {other} (the task rejects repeated demonstrations)",
                d.id
            ),
            format!("{field}.query"),
        ));
    }
    index.shape = Some(shape);
    index.insert(&d.id, q);
    Ok(())
}
