//! The library's Zenoh shell: a subscriber for demonstration puts, one queryable per request
//! key, change events, a liveliness token. Storage work runs on tokio's blocking pool, never on
//! Zenoh's threads or the async workers. Payloads beyond the store's [`dmplab_common::Limits`]
//! are refused before they are decoded; the store checks the sizes of what they hold.

use crate::store::Store;
use dmplab_common::limits::Payload;
use dmplab_common::payload;
use dmplab_common::wire::error;
use dmplab_proto::codec::{Format, encode};
use dmplab_proto::keys;
use dmplab_proto::v1::{self, ErrorCode};
use std::sync::Arc;
use tracing::{info, warn};
use zenoh::Session;
use zenoh::query::Query;

/// A running library service; dropping it ends it, [`LibraryService::stop`] ends it and waits
/// until the database is closed.
pub struct LibraryService {
    tasks: Vec<tokio::task::JoinHandle<()>>,
    store: Arc<Store>,
    _token: zenoh::liveliness::LivelinessToken,
}

impl LibraryService {
    /// Stops serving and waits until every in-flight request has released the store, so the
    /// database is closed when this returns (it can be reopened at once, e.g. by a restart).
    pub async fn stop(mut self) {
        for t in std::mem::take(&mut self.tasks) {
            t.abort();
            let _ = t.await;
        }
        for _ in 0..500 {
            if Arc::strong_count(&self.store) == 1 {
                break;
            }
            tokio::time::sleep(std::time::Duration::from_millis(10)).await;
        }
    }
}

impl Drop for LibraryService {
    fn drop(&mut self) {
        for t in &self.tasks {
            t.abort();
        }
    }
}

/// Starts the library service on `session` with `store`; `instance` names its liveliness token.
pub async fn serve(
    session: Session,
    store: Arc<Store>,
    instance: &str,
) -> anyhow::Result<LibraryService> {
    let mut tasks = Vec::new();

    let demos = session
        .declare_subscriber(keys::library_demos_all())
        .await
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    {
        let (session, store) = (session.clone(), store.clone());
        tasks.push(tokio::spawn(async move {
            while let Ok(sample) = demos.recv_async().await {
                let key = sample.key_expr().as_str().to_string();
                let (task, id) = (
                    keys::chunk(&key, 2).unwrap_or_default().to_string(),
                    keys::chunk(&key, 4).unwrap_or_default().to_string(),
                );
                let (format, decoded) = payload::decode_within::<v1::Demonstration>(
                    sample.encoding(),
                    Some(sample.payload()),
                    store.limits(),
                    Payload::Demonstration,
                );
                let store = store.clone();
                let session = session.clone();
                tokio::spawn(async move {
                    let result = match decoded {
                        Err(e) => Err(e),
                        Ok(mut d) => {
                            if d.id.is_empty() {
                                d.id = id.clone();
                            }
                            if d.id != id {
                                Err(error(
                                    ErrorCode::InvalidArgument,
                                    format!(
                                        "the demonstration's id {:?} differs from its key's {id:?}",
                                        d.id
                                    ),
                                    "id",
                                ))
                            } else {
                                let batch = v1::DemonstrationBatch {
                                    task: task.clone(),
                                    demonstrations: vec![d],
                                    ..Default::default()
                                };
                                let t = task.clone();
                                blocking(move || store.store(&t, &batch)).await
                            }
                        }
                    };
                    match result {
                        Ok(ack) => publish_changed(&session, &task, ack.version, false).await,
                        Err(e) => {
                            warn!(task, id, error = %e.message, "rejected a demonstration put");
                            put(&session, &keys::library_rejected(&task, &id), format, &e).await;
                        }
                    }
                });
            }
        }));
    }

    for key in keys::library_requests_all()
        .into_iter()
        .chain([keys::library_tasks()])
    {
        let queryable = session
            .declare_queryable(&key)
            .await
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let (session, store) = (session.clone(), store.clone());
        tasks.push(tokio::spawn(async move {
            while let Ok(query) = queryable.recv_async().await {
                let (session, store) = (session.clone(), store.clone());
                tokio::spawn(async move { handle(&session, &store, query).await });
            }
        }));
    }

    let token = session
        .liveliness()
        .declare_token(keys::alive("library", instance))
        .await
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    info!(instance, "library service ready");
    Ok(LibraryService {
        tasks,
        store,
        _token: token,
    })
}

async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> Result<T, v1::Error> + Send + 'static,
) -> Result<T, v1::Error> {
    tokio::task::spawn_blocking(f).await.unwrap_or_else(|e| {
        Err(error(
            ErrorCode::Internal,
            format!("library worker failed: {e}"),
            "",
        ))
    })
}

async fn put<M: prost::Message + serde::Serialize>(
    session: &Session,
    key: &str,
    format: Format,
    message: &M,
) {
    if let Err(e) = session
        .put(key, encode(format, message))
        .encoding(payload::encoding(format))
        .await
    {
        warn!(key, error = %e, "publish failed");
    }
}

async fn publish_changed(session: &Session, task: &str, version: u64, deleted: bool) {
    let event = v1::TaskChanged {
        task: task.to_string(),
        version,
        deleted,
    };
    put(
        session,
        &keys::library_changed(task),
        Format::Protobuf,
        &event,
    )
    .await;
}

async fn reply<M: prost::Message + serde::Serialize>(query: &Query, format: Format, message: &M) {
    if let Err(e) = query
        .reply(query.key_expr().clone(), encode(format, message))
        .encoding(payload::encoding(format))
        .await
    {
        warn!(key = %query.key_expr(), error = %e, "reply failed");
    }
}

/// Answers one request; the reply's encoding is the request's.
async fn handle(session: &Session, store: &Arc<Store>, query: Query) {
    let key = query.key_expr().as_str().to_string();
    if key == keys::library_tasks() {
        let store = store.clone();
        let list = tokio::task::spawn_blocking(move || store.tasks())
            .await
            .unwrap_or_default();
        let format = payload::reply_format(&query);
        reply(&query, format, &list).await;
        return;
    }
    let task = keys::chunk(&key, 2).unwrap_or_default().to_string();
    let verb = keys::chunk(&key, 3).unwrap_or_default().to_string();
    let encoding = query.encoding().cloned().unwrap_or_default();
    match verb.as_str() {
        "store" => {
            let (format, decoded) = payload::decode_within::<v1::DemonstrationBatch>(
                &encoding,
                query.payload(),
                store.limits(),
                Payload::Store,
            );
            let result = match decoded {
                Err(e) => Err(e),
                Ok(batch) => {
                    let (store, t) = (store.clone(), task.clone());
                    blocking(move || store.store(&t, &batch)).await
                }
            };
            if let Ok(ack) = &result {
                publish_changed(session, &task, ack.version, false).await;
            }
            reply(&query, format, &store_reply(result)).await;
        }
        "delete" => {
            let (format, decoded) = payload::decode_within::<v1::DeleteRequest>(
                &encoding,
                query.payload(),
                store.limits(),
                Payload::Delete,
            );
            let whole_task = decoded.as_ref().is_ok_and(|r| r.all);
            let result = match decoded {
                Err(e) => Err(e),
                Ok(request) => {
                    let (store, t) = (store.clone(), task.clone());
                    blocking(move || store.delete(&t, &request)).await
                }
            };
            if let Ok(ack) = &result {
                publish_changed(session, &task, ack.version, whole_task).await;
            }
            reply(&query, format, &store_reply(result)).await;
        }
        "config" => {
            let (format, result) = if query.payload().is_none_or(|p| p.is_empty()) {
                let store = store.clone();
                let t = task.clone();
                (
                    payload::reply_format(&query),
                    blocking(move || store.config(&t)).await,
                )
            } else {
                let (format, decoded) = payload::decode_within::<v1::TaskConfig>(
                    &encoding,
                    query.payload(),
                    store.limits(),
                    Payload::Config,
                );
                let result = match decoded {
                    Err(e) => Err(e),
                    Ok(config) => {
                        let (writer, t) = (store.clone(), task.clone());
                        let r = blocking(move || writer.set_config(&t, &config)).await;
                        if r.is_ok() {
                            let version = store.version(&task);
                            publish_changed(session, &task, version, false).await;
                        }
                        r
                    }
                };
                (format, result)
            };
            let message = v1::TaskConfigReply {
                result: Some(match result {
                    Ok(c) => v1::task_config_reply::Result::Config(c),
                    Err(e) => v1::task_config_reply::Result::Error(e),
                }),
            };
            reply(&query, format, &message).await;
        }
        "examples" => {
            let format = payload::reply_format(&query);
            let (store, t) = (store.clone(), task.clone());
            let result = blocking(move || store.snapshot(&t)).await;
            let message = v1::TaskSnapshotReply {
                result: Some(match result {
                    Ok(s) => v1::task_snapshot_reply::Result::Snapshot(s),
                    Err(e) => v1::task_snapshot_reply::Result::Error(e),
                }),
            };
            reply(&query, format, &message).await;
        }
        _ => {
            let e = error(
                ErrorCode::InvalidArgument,
                format!("no library request at {key}"),
                "key",
            );
            reply(&query, Format::Protobuf, &store_reply(Err(e))).await;
        }
    }
}

fn store_reply(result: Result<v1::StoreAck, v1::Error>) -> v1::StoreReply {
    v1::StoreReply {
        result: Some(match result {
            Ok(a) => v1::store_reply::Result::Ack(a),
            Err(e) => v1::store_reply::Result::Error(e),
        }),
    }
}
