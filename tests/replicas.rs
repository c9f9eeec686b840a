//! Generalizer replicas (docs/ARCHITECTURE.md, "Replicas"): several generalizer sessions in one
//! process beside one library, clients on their own sessions (explicit loopback endpoints,
//! multicast scouting off, every peer listening on its own port, as in tests/services.rs).
//! Every request is answered once while the replicas agree on who is alive, and no request is
//! lost when one replica dies mid-stream.

use dmplab_client::Client;
use dmplab_generalizer::replicas::rendezvous_winner;
use dmplab_proto::codec::{Format, decode, encode};
use dmplab_proto::keys;
use dmplab_proto::v1;
use std::collections::HashMap;
use std::sync::Arc;
use std::time::Duration;
use zenoh::Session;

mod common;
use common::{
    all_replies, reaching_batch, reaching_examples, start_generalizer, start_library, tempdir,
};

/// A peer session listening on a port of its own (peers do not route for each other).
async fn open(connect: &[String]) -> Session {
    common::open(&[], connect).await
}

/// Waits until `count` liveliness tokens of `service` are visible from `session`.
async fn wait_alive(session: &Session, service: &str, count: usize) {
    common::wait_alive_count(session, &keys::alive(service, "*"), count).await;
}

/// A request without the goal model (the answers here are only counted).
fn request(task: &str, query: &[f64], id: &str) -> v1::GeneralizeRequest {
    v1::GeneralizeRequest {
        options: Some(v1::QueryOptions {
            omit_goal_model: true,
            ..Default::default()
        }),
        ..common::request(task, query, id)
    }
}

/// A query inside the reaching library's training area, different for every `k`.
fn query(k: usize) -> [f64; 2] {
    [
        0.22 + 0.002 * (k % 100) as f64,
        -0.3 + 0.004 * (k / 100) as f64,
    ]
}

struct Replica {
    name: String,
    service: dmplab_generalizer::GeneralizerService,
    session: Session,
}

/// A library with the reaching task, `replicas` generalizers, and a client session (whose
/// `Client` has retries).
struct Lab {
    client: Session,
    replicas: Vec<Replica>,
    _library: dmplab_library::LibraryService,
    _library_session: Session,
    library_endpoint: String,
}

async fn lab(name: &str, replicas: usize) -> Lab {
    let library = start_library(&tempdir(name), "replicas-library").await;
    let mut started = Vec::new();
    for r in 0..replicas {
        let name = format!("gen-{r}");
        let (service, session) = start_generalizer(&library.endpoint, &name).await;
        started.push(Replica {
            name,
            service,
            session,
        });
    }
    let client = open(std::slice::from_ref(&library.endpoint)).await;
    wait_alive(&client, "library", 1).await;
    wait_alive(&client, "generalizer", replicas).await;
    for r in &started {
        wait_alive(&r.session, "generalizer", replicas).await;
    }
    // The replicas' watches run a little behind their sessions' view.
    tokio::time::sleep(Duration::from_millis(300)).await;
    Client::new(client.clone())
        .store(&reaching_batch("reach", &reaching_examples()))
        .await
        .unwrap();
    Lab {
        client,
        replicas: started,
        _library: library.service,
        _library_session: library.session,
        library_endpoint: library.endpoint,
    }
}

/// Builds the reaching model on every replica (a few gets spread over the replicas' shares).
async fn warm_up(client: &Client) {
    for k in 0..6 {
        client
            .generalize(&request("reach", &query(k), &format!("warm-{k}")))
            .await
            .unwrap();
    }
}

/// Every answer arriving on `dmplab/policies/*/<prefix>*`, counted by request id, with the
/// replica that computed it.
struct Answers {
    got: Arc<std::sync::Mutex<HashMap<String, Vec<String>>>>,
    _task: tokio::task::JoinHandle<()>,
}

impl Answers {
    async fn watch(session: &Session, prefix: &str) -> Self {
        let sub = session
            .declare_subscriber(keys::policy("*", &format!("{prefix}$*")))
            .await
            .unwrap();
        let got: Arc<std::sync::Mutex<HashMap<String, Vec<String>>>> = Arc::default();
        let sink = got.clone();
        let task = tokio::spawn(async move {
            while let Ok(s) = sub.recv_async().await {
                let reply: v1::GeneralizeReply =
                    decode(Format::Protobuf, &s.payload().to_bytes()).unwrap();
                let by = match &reply.result {
                    Some(v1::generalize_reply::Result::Policy(p)) => p
                        .provenance
                        .as_ref()
                        .map(|p| p.generalizer.clone())
                        .unwrap_or_default(),
                    other => panic!(
                        "{} was not answered with a policy: {other:?}",
                        reply.request_id
                    ),
                };
                sink.lock()
                    .unwrap()
                    .entry(reply.request_id)
                    .or_default()
                    .push(by);
            }
        });
        Self { got, _task: task }
    }

    fn snapshot(&self) -> HashMap<String, Vec<String>> {
        self.got.lock().unwrap().clone()
    }

    /// Waits until every id in `ids` has an answer (or `limit` passes).
    async fn wait_all(&self, ids: &[String], limit: Duration) -> HashMap<String, Vec<String>> {
        let deadline = tokio::time::Instant::now() + limit;
        loop {
            let got = self.snapshot();
            if ids.iter().all(|id| got.contains_key(id)) || tokio::time::Instant::now() > deadline {
                return got;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_request_is_answered_once_by_one_of_three_replicas() {
    let lab = lab("once", 3).await;
    let client = Client::new(lab.client.clone());
    warm_up(&client).await;

    let answers = Answers::watch(&lab.client, "once-").await;
    let publisher = lab
        .client
        .declare_publisher(keys::generalizer_query("reach"))
        .await
        .unwrap();
    let ids: Vec<String> = (0..90).map(|k| format!("once-p{k}")).collect();
    for (k, id) in ids.iter().enumerate() {
        publisher
            .put(encode(Format::Protobuf, &request("reach", &query(k), id)))
            .await
            .unwrap();
    }
    let got = answers.wait_all(&ids, Duration::from_secs(20)).await;
    // Late duplicates would arrive within this pause.
    tokio::time::sleep(Duration::from_millis(500)).await;
    let got_late = answers.snapshot();
    let mut per_replica = HashMap::<String, usize>::new();
    for id in &ids {
        let by = got_late
            .get(id)
            .unwrap_or_else(|| panic!("{id} was not answered"));
        assert_eq!(by.len(), 1, "{id} answered by {by:?}");
        *per_replica.entry(by[0].clone()).or_default() += 1;
    }
    assert_eq!(got.len(), got_late.len());
    for r in &lab.replicas {
        assert!(
            per_replica.get(&r.name).copied().unwrap_or(0) > 10,
            "the requests are shared out: {per_replica:?}"
        );
    }

    // Gets: exactly one reply each, from the replica the hash names.
    let names: Vec<&str> = lab.replicas.iter().map(|r| r.name.as_str()).collect();
    for k in 0..30 {
        let id = format!("once-g{k}");
        let replies = all_replies(&lab.client, &request("reach", &query(k), &id)).await;
        assert_eq!(replies.len(), 1, "{id}: {} replies", replies.len());
        let Some(v1::generalize_reply::Result::Policy(p)) = &replies[0].result else {
            panic!("{id}: {:?}", replies[0]);
        };
        assert_eq!(p.request_id, id);
        let expected = rendezvous_winner(names.iter().copied(), &format!("reach/{id}")).unwrap();
        assert_eq!(p.provenance.as_ref().unwrap().generalizer, expected);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn no_request_is_lost_when_a_replica_dies_mid_stream() {
    let mut lab = lab("dies", 3).await;
    let client = Client::new(lab.client.clone());
    warm_up(&client).await;
    // A task no replica has built a model of yet: requests on it wait for a snapshot and a GPR
    // fit, so the ones of the victim's share are still in flight when it dies.
    client
        .store(&reaching_batch("reach2", &reaching_examples()))
        .await
        .unwrap();
    let answers = Answers::watch(&lab.client, "dies-").await;
    let publisher = lab
        .client
        .declare_publisher(keys::generalizer_query("reach"))
        .await
        .unwrap();
    let publisher2 = lab
        .client
        .declare_publisher(keys::generalizer_query("reach2"))
        .await
        .unwrap();
    let names: Vec<String> = lab.replicas.iter().map(|r| r.name.clone()).collect();
    let victim_name = names[1].clone();
    let victims_share = |prefix: &str| -> Vec<String> {
        (0..)
            .map(|k| format!("{prefix}{k}"))
            .filter(|id| {
                rendezvous_winner(names.iter().map(String::as_str), &format!("reach2/{id}"))
                    == Some(victim_name.as_str())
            })
            .take(15)
            .collect()
    };

    let mut put_ids = Vec::new();
    let mut gets = Vec::new();
    for (k, id) in victims_share("dies-v").into_iter().enumerate() {
        publisher2
            .put(encode(Format::Protobuf, &request("reach2", &query(k), &id)))
            .await
            .unwrap();
        put_ids.push(id);
    }
    // Requests that command a robot are shared out and taken over by the same rule: their
    // route is the task and request id, whichever key they came on.
    let executes = lab
        .client
        .declare_publisher(keys::robot_execute("arm", "reach2"))
        .await
        .unwrap();
    for (k, id) in victims_share("dies-x").into_iter().enumerate() {
        executes
            .put(encode(
                Format::Protobuf,
                &request("reach2", &query(k + 3), &id),
            ))
            .await
            .unwrap();
        put_ids.push(id);
    }
    for (k, id) in victims_share("dies-w").into_iter().enumerate() {
        let c = client.clone();
        gets.push(tokio::spawn(async move {
            let p = c.generalize(&request("reach2", &query(k), &id)).await;
            (id, p)
        }));
    }
    tokio::time::sleep(Duration::from_millis(5)).await;
    // Dying: its session goes, and with it the answers it was computing.
    let victim = lab.replicas.remove(1);
    victim.session.close().await.unwrap();
    drop(victim.service);

    // The stream goes on: 100 puts and 100 gets, a few milliseconds apart.
    for k in 0..100 {
        let id = format!("dies-p{k}");
        publisher
            .put(encode(Format::Protobuf, &request("reach", &query(k), &id)))
            .await
            .unwrap();
        put_ids.push(id);
        let c = client.clone();
        gets.push(tokio::spawn(async move {
            let id = format!("dies-g{k}");
            let p = c.generalize(&request("reach", &query(k + 7), &id)).await;
            (id, p)
        }));
        tokio::time::sleep(Duration::from_millis(2)).await;
    }

    for g in gets {
        let (id, p) = g.await.unwrap();
        let p = p.unwrap_or_else(|e| panic!("get {id} failed: {e:?}"));
        assert_eq!(p.request_id, id);
    }
    let got = answers.wait_all(&put_ids, Duration::from_secs(20)).await;
    let missing: Vec<&String> = put_ids.iter().filter(|id| !got.contains_key(*id)).collect();
    assert!(missing.is_empty(), "unanswered puts: {missing:?}");
    let mut duplicates = 0;
    for (id, by) in &got {
        assert!(
            !by.contains(&victim_name),
            "{id} answered by the dead replica"
        );
        assert!(by.len() <= 2, "{id} answered by {by:?}");
        duplicates += by.len() - 1;
    }
    // A duplicate needs an answer that was still on its way when the take-over began.
    assert!(duplicates <= 3, "{duplicates} duplicate answers");

    // The survivors share the work; a new replica is taken in, and gets are answered once.
    let _newcomer = start_generalizer(&lab.library_endpoint, "gen-new").await;
    wait_alive(&lab.client, "generalizer", 3).await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    for k in 0..20 {
        let id = format!("after-g{k}");
        let replies = all_replies(&lab.client, &request("reach", &query(k), &id)).await;
        assert_eq!(replies.len(), 1, "{id}: {} replies", replies.len());
    }
}
