//! Fuzzing of every service entry point: the library (store, demonstration put, delete,
//! config), the generalizer (query by get and by put, and the same requests on a robot's execute
//! key, for a robot without an agent) and an agent (policy to its trajectory
//! key, target update), each on its own Zenoh peer session in this process, fed payloads made
//! from valid messages by `dmplab_proto::mutate` (byte damage, JSON token damage, hostile values
//! in well-formed protobuf), under a named, a missing or a wrong encoding, on the fuzzed task
//! or an unknown one.
//!
//! One case at a time, each with a deadline. Every case must get its answer: a reply (get), a
//! rejection or a change event (demonstration put), a policy answer (query put), an execution
//! report (policy); each answer decodes and is a valid answer or a typed error other than
//! INTERNAL (which is what a panicking worker becomes). Target updates have no answer. After
//! every batch, valid requests to each service must succeed, the agent must have reported on
//! every fuzzed policy, and at the end no thread of the process may have panicked.
//!
//! `DMPLAB_FUZZ_CASES` sets the number of cases (default 1000, about 10 s on 2 busy cores);
//! `DMPLAB_FUZZ_SEED` the RNG seed (default fixed); `DMPLAB_FUZZ_ENTRIES` restricts the entry
//! points (e.g. `Store,QueryGet`). `scripts/fuzz.sh` runs 100 000.

use dmplab_agents::{AgentConfig, RobotKind};
use dmplab_client::{Client, seed};
use dmplab_common::payload;
use dmplab_proto::codec::{Format, decode, encode};
use dmplab_proto::v1::{self, ErrorCode, ExecutionStatus};
use dmplab_proto::{keys, mutate};
use proptest::prelude::*;
use proptest::strategy::{BoxedStrategy, ValueTree};
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::Session;
use zenoh::bytes::Encoding;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::qos::CongestionControl;
use zenoh::sample::Sample;

mod common;
use common::{
    open, reaching_batch, reaching_examples, request, start_library, tempdir, wait_alive,
};

/// The task the fuzzed requests are about (re-seeded after every batch).
const TASK: &str = "fz";
/// Key tasks of the fuzzed requests besides [`TASK`].
const OTHER_TASKS: [&str; 2] = ["unknown-task", "fz.other"];
const ROBOT: &str = "humanoid";
/// The robot's task (the seed catalogue's), whose model the humanoid re-generalizes from when a
/// target update moves its query far.
const ROBOT_TASK: &str = "humanoid-reach";
/// The robot of the fuzzed execute requests: no agent runs for it, so their policies (the
/// generalizer publishes them on its trajectory key) are executed by no one.
const AGENTLESS_ROBOT: &str = "fuzz-bot";
const CASE_TIMEOUT: Duration = Duration::from_secs(10);
const BATCH: usize = 100;

/// Panics anywhere in the process (service workers, the servo thread, this test).
static PANICS: AtomicUsize = AtomicUsize::new(0);

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Entry {
    Store,
    DemoPut,
    Delete,
    Config,
    QueryGet,
    QueryPut,
    ExecuteGet,
    ExecutePut,
    Policy,
    Target,
}

const ENTRIES: [Entry; 10] = [
    Entry::Store,
    Entry::DemoPut,
    Entry::Delete,
    Entry::Config,
    Entry::QueryGet,
    Entry::QueryPut,
    Entry::ExecuteGet,
    Entry::ExecutePut,
    Entry::Policy,
    Entry::Target,
];

/// One fuzz case: where it goes, its encoding label, its bytes.
#[derive(Debug, Clone)]
struct Case {
    entry: Entry,
    task: String,
    demo_id: String,
    encoding: Encoding,
    bytes: Vec<u8>,
}

impl Case {
    /// The format the service reads the payload in, hence answers in.
    fn format(&self) -> Format {
        payload::format_of(&self.encoding, &self.bytes)
    }

    fn describe(&self) -> String {
        let shown = &self.bytes[..self.bytes.len().min(512)];
        format!(
            "{:?} task {:?} id {:?} encoding {} ({} bytes): {}{}",
            self.entry,
            self.task,
            self.demo_id,
            self.encoding,
            self.bytes.len(),
            String::from_utf8(shown.to_vec())
                .unwrap_or_else(|_| shown.iter().map(|b| format!("{b:02x}")).collect()),
            if shown.len() < self.bytes.len() {
                "..."
            } else {
                ""
            }
        )
    }
}

/// Payloads with the format they are in.
type Payloads = BoxedStrategy<(Format, Vec<u8>)>;

/// Payloads for one message type: the valid seeds themselves, byte-damaged protobuf and JSON,
/// token-damaged JSON, and hostile values as protobuf or JSON; paired with their format.
fn payloads<M>(seeds: Vec<M>) -> Payloads
where
    M: prost::Message
        + serde::Serialize
        + serde::de::DeserializeOwned
        + Default
        + Clone
        + std::fmt::Debug
        + 'static,
{
    let protobuf: Vec<Vec<u8>> = seeds.iter().map(|m| encode(Format::Protobuf, m)).collect();
    let json: Vec<String> = seeds
        .iter()
        .map(|m| String::from_utf8(encode(Format::Json, m)).unwrap())
        .collect();
    let valid = {
        let (p, j) = (protobuf.clone(), json.clone());
        (any::<bool>(), 0..p.len()).prop_map(move |(as_json, k)| {
            if as_json {
                (Format::Json, j[k].clone().into_bytes())
            } else {
                (Format::Protobuf, p[k].clone())
            }
        })
    };
    prop_oneof![
        1 => valid,
        4 => mutate::bytes(protobuf).prop_map(|b| (Format::Protobuf, b)),
        3 => mutate::json(json.clone()).prop_map(|b| (Format::Json, b)),
        1 => mutate::bytes(json.into_iter().map(String::into_bytes).collect())
            .prop_map(|b| (Format::Json, b)),
        2 => (mutate::hostile(seeds), any::<bool>()).prop_map(|(m, as_json)| {
            let format = if as_json { Format::Json } else { Format::Protobuf };
            (format, encode(format, &m))
        }),
    ]
    .boxed()
}

/// The label a payload travels under: its own, none (sniffed), the other format's, or unknown.
fn encoding() -> impl Strategy<Value = fn(Format) -> Encoding> {
    let own: fn(Format) -> Encoding = payload::encoding;
    let none: fn(Format) -> Encoding = |_| Encoding::default();
    let wrong: fn(Format) -> Encoding = |f| match f {
        Format::Protobuf => Encoding::APPLICATION_JSON,
        Format::Json => Encoding::APPLICATION_PROTOBUF,
    };
    let text: fn(Format) -> Encoding = |_| Encoding::TEXT_PLAIN;
    prop_oneof![6 => Just(own), 2 => Just(none), 1 => Just(wrong), 1 => Just(text)]
}

fn key_task() -> impl Strategy<Value = String> {
    prop_oneof![
        8 => Just(TASK.to_string()),
        1 => proptest::sample::select(OTHER_TASKS.to_vec()).prop_map(str::to_string),
    ]
}

/// Valid messages of every entry point, the seeds of the mutations.
struct Seeds {
    batches: Vec<v1::DemonstrationBatch>,
    demos: Vec<v1::Demonstration>,
    deletes: Vec<v1::DeleteRequest>,
    configs: Vec<v1::TaskConfig>,
    queries: Vec<v1::GeneralizeRequest>,
    policies: Vec<v1::Policy>,
    targets: Vec<v1::TargetUpdate>,
}

fn case_strategy(seeds: &Seeds) -> BoxedStrategy<Case> {
    let by_entry: Vec<(Entry, Payloads)> = vec![
        (Entry::Store, payloads(seeds.batches.clone())),
        (Entry::DemoPut, payloads(seeds.demos.clone())),
        (Entry::Delete, payloads(seeds.deletes.clone())),
        (
            Entry::Config,
            prop_oneof![
                1 => Just((Format::Protobuf, Vec::new())),
                9 => payloads(seeds.configs.clone()),
            ]
            .boxed(),
        ),
        (Entry::QueryGet, payloads(seeds.queries.clone())),
        (Entry::QueryPut, payloads(seeds.queries.clone())),
        (Entry::ExecuteGet, payloads(seeds.queries.clone())),
        (Entry::ExecutePut, payloads(seeds.queries.clone())),
        (Entry::Policy, payloads(seeds.policies.clone())),
        (Entry::Target, payloads(seeds.targets.clone())),
    ];
    let chosen = entries_chosen();
    let entries = proptest::strategy::Union::new(
        by_entry
            .into_iter()
            .filter(|(entry, _)| chosen.contains(entry))
            .map(|(entry, s)| s.prop_map(move |p| (entry, p)).boxed()),
    );
    (
        entries,
        encoding(),
        key_task(),
        proptest::sample::select(vec!["d040", "d041", "new-id"]),
    )
        .prop_map(|((entry, (format, bytes)), label, task, id)| Case {
            entry,
            task,
            demo_id: id.to_string(),
            encoding: label(format),
            bytes,
        })
        .boxed()
}

/// A reply's verdict: a valid answer, or a typed error that is not INTERNAL.
fn typed(e: &v1::Error) -> Result<&'static str, String> {
    match ErrorCode::try_from(e.code) {
        Ok(ErrorCode::Internal) => Err(format!("INTERNAL error: {e:?}")),
        Ok(ErrorCode::Unspecified) | Err(_) => Err(format!("untyped error: {e:?}")),
        Ok(code) => Ok(code.as_str_name()),
    }
}

/// Checks the answer to `case`; its outcome is "answered" or the error code.
fn answer<M, F>(sample: &Sample, case: &Case, verdict: F) -> Result<&'static str, String>
where
    M: prost::Message + Default + serde::de::DeserializeOwned,
    F: FnOnce(M) -> Result<&'static str, String>,
{
    let format = payload::format_of(sample.encoding(), &sample.payload().to_bytes());
    if !case.bytes.is_empty() && format != case.format() {
        return Err(format!(
            "answered in {format:?} to a {:?} request",
            case.format()
        ));
    }
    let message = payload::decode_sample::<M>(sample).map_err(|e| e.to_string())?;
    verdict(message)
}

/// The sessions, services and subscriptions of the fuzzed system.
struct Lab {
    client: Session,
    api: Client,
    answers: Subscriber<FifoChannelHandler<Sample>>,
    library_events: Subscriber<FifoChannelHandler<Sample>>,
    /// Reports received and expected, by request id.
    reports: Arc<Mutex<HashMap<String, usize>>>,
    expected: Mutex<HashMap<String, usize>>,
    bad_reports: Arc<Mutex<Vec<String>>>,
    /// Execution reports by status, or by error code for rejections.
    report_outcomes: Arc<Mutex<HashMap<&'static str, usize>>>,
    _report_sub: Subscriber<()>,
    _services: (
        dmplab_library::LibraryService,
        dmplab_generalizer::GeneralizerService,
        dmplab_agents::AgentService,
    ),
    _sessions: Vec<Session>,
}

async fn lab() -> Lab {
    let library = start_library(&tempdir("fuzz"), "fuzz-library").await;
    let (generalizer, gen_session) =
        common::start_generalizer(&library.endpoint, "fuzz-generalizer").await;
    let agent_session = open(&[], std::slice::from_ref(&library.endpoint)).await;
    let agent = dmplab_agents::serve(
        agent_session.clone(),
        AgentConfig::new(RobotKind::Humanoid, ROBOT),
    )
    .await
    .unwrap();
    let client = open(&[], std::slice::from_ref(&library.endpoint)).await;
    wait_alive(&client, "generalizer", "*").await;
    wait_alive(&client, "agent", ROBOT).await;
    let answers = client
        .declare_subscriber(keys::policy("*", "*"))
        .await
        .unwrap();
    let library_events = client
        .declare_subscriber("dmplab/library/**")
        .await
        .unwrap();
    let reports: Arc<Mutex<HashMap<String, usize>>> = Arc::default();
    let bad_reports: Arc<Mutex<Vec<String>>> = Arc::default();
    let report_outcomes: Arc<Mutex<HashMap<&'static str, usize>>> = Arc::default();
    let report_sub = {
        let (reports, bad, statuses) = (
            reports.clone(),
            bad_reports.clone(),
            report_outcomes.clone(),
        );
        client
            .declare_subscriber(keys::robot_report(ROBOT))
            .callback(
                move |s| match payload::decode_sample::<v1::ExecutionReport>(&s) {
                    Ok(r) => {
                        let status = ExecutionStatus::try_from(r.status);
                        let verdict = match (status, &r.error) {
                            (Ok(ExecutionStatus::Rejected), Some(e)) => typed(e),
                            (Ok(ExecutionStatus::Rejected), None) => {
                                Err("rejected without error".into())
                            }
                            (Ok(ExecutionStatus::Unspecified) | Err(_), _) => {
                                Err(format!("status {}", r.status))
                            }
                            (Ok(s), _) => Ok(s.as_str_name()),
                        };
                        match verdict {
                            Ok(outcome) => {
                                *statuses.lock().unwrap().entry(outcome).or_default() += 1
                            }
                            Err(e) => bad
                                .lock()
                                .unwrap()
                                .push(format!("report {}: {e}", r.request_id)),
                        }
                        *reports.lock().unwrap().entry(r.request_id).or_default() += 1;
                    }
                    Err(e) => bad.lock().unwrap().push(format!("undecodable report: {e}")),
                },
            )
            .await
            .unwrap()
    };
    let api = Client::new(client.clone()).with_timeout(CASE_TIMEOUT);
    Lab {
        client,
        api,
        answers,
        library_events,
        reports,
        expected: Mutex::default(),
        bad_reports,
        report_outcomes,
        _report_sub: report_sub,
        _services: (library.service, generalizer, agent),
        _sessions: vec![library.session, gen_session, agent_session],
    }
}

impl Lab {
    /// The fuzzed task holds exactly the seed examples again, with the seed configuration.
    async fn reseed(&self, batch: &v1::DemonstrationBatch) {
        let all = v1::DeleteRequest {
            task: TASK.into(),
            ids: vec![],
            all: true,
        };
        // Unknown when the fuzzing deleted it already.
        let _ = self.api.delete(&all).await;
        self.api
            .store(batch)
            .await
            .unwrap_or_else(|e| panic!("re-seeding failed: {e:?}"));
    }

    async fn get(&self, case: &Case, key: &str) -> Result<Sample, String> {
        let mut get = self.client.get(key).timeout(CASE_TIMEOUT);
        get = get
            .payload(case.bytes.clone())
            .encoding(case.encoding.clone());
        let replies = get.await.map_err(|e| e.to_string())?;
        let reply = replies
            .recv_async()
            .await
            .map_err(|_| "no reply before the deadline".to_string())?;
        reply
            .into_result()
            .map_err(|e| format!("error reply: {:?}", e.payload().to_bytes()))
    }

    async fn put(&self, case: &Case, key: &str) {
        self.client
            .put(key, case.bytes.clone())
            .encoding(case.encoding.clone())
            // The test's own inputs must arrive: Zenoh's default drops puts under congestion.
            .congestion_control(CongestionControl::Block)
            .await
            .unwrap();
    }

    /// Waits for the sample on `key` from `subscriber`, skipping others (stale answers of
    /// cases already settled by another route).
    async fn wait_for(
        subscriber: &Subscriber<FifoChannelHandler<Sample>>,
        matches: impl Fn(&str) -> bool,
    ) -> Result<Sample, String> {
        let deadline = tokio::time::Instant::now() + CASE_TIMEOUT;
        loop {
            match tokio::time::timeout_at(deadline, subscriber.recv_async()).await {
                Ok(Ok(s)) if matches(s.key_expr().as_str()) => return Ok(s),
                Ok(Ok(_)) => continue,
                _ => return Err("no answer before the deadline".into()),
            }
        }
    }

    /// Runs one case: its outcome ("answered", "stored", "sent" or the error code), or what
    /// went wrong.
    async fn run(&self, case: &Case) -> Result<&'static str, String> {
        let task = case.task.as_str();
        match case.entry {
            Entry::Store | Entry::Delete => {
                let key = if case.entry == Entry::Store {
                    keys::library_store(task)
                } else {
                    keys::library_delete(task)
                };
                let s = self.get(case, &key).await?;
                answer::<v1::StoreReply, _>(&s, case, |r| match r.result {
                    Some(v1::store_reply::Result::Error(e)) => typed(&e),
                    Some(v1::store_reply::Result::Ack(_)) => Ok("answered"),
                    None => Err("empty StoreReply".into()),
                })
            }
            Entry::Config => {
                let s = self.get(case, &keys::library_config(task)).await?;
                answer::<v1::TaskConfigReply, _>(&s, case, |r| match r.result {
                    Some(v1::task_config_reply::Result::Error(e)) => typed(&e),
                    Some(v1::task_config_reply::Result::Config(_)) => Ok("answered"),
                    None => Err("empty TaskConfigReply".into()),
                })
            }
            Entry::QueryGet | Entry::ExecuteGet => {
                let key = if case.entry == Entry::QueryGet {
                    keys::generalizer_query(task)
                } else {
                    keys::robot_execute(AGENTLESS_ROBOT, task)
                };
                let s = self.get(case, &key).await?;
                answer::<v1::GeneralizeReply, _>(&s, case, generalize_verdict)
            }
            Entry::QueryPut | Entry::ExecutePut => {
                let id = match decode::<v1::GeneralizeRequest>(case.format(), &case.bytes) {
                    Ok(r) if keys::check_id("request_id", &r.request_id).is_ok() => r.request_id,
                    _ => "invalid-request-id".to_string(),
                };
                let expected = keys::policy(task, &id);
                let key = if case.entry == Entry::QueryPut {
                    keys::generalizer_query(task)
                } else {
                    keys::robot_execute(AGENTLESS_ROBOT, task)
                };
                self.put(case, &key).await;
                let s = Self::wait_for(&self.answers, |k| k == expected).await?;
                answer::<v1::GeneralizeReply, _>(&s, case, generalize_verdict)
            }
            Entry::DemoPut => {
                // Change events of earlier cases (they precede those cases' replies).
                while let Ok(Some(_)) = self.library_events.try_recv() {}
                let rejected = keys::library_rejected(task, &case.demo_id);
                let changed = keys::library_changed(task);
                self.put(case, &keys::library_demo(task, &case.demo_id))
                    .await;
                let s = Self::wait_for(&self.library_events, |k| k == rejected || k == changed)
                    .await
                    .map_err(|_| "neither stored nor rejected".to_string())?;
                if s.key_expr().as_str() == rejected {
                    answer::<v1::Error, _>(&s, case, |e| typed(&e))
                } else {
                    Ok("stored")
                }
            }
            Entry::Policy => {
                let id = decode::<v1::Policy>(case.format(), &case.bytes)
                    .map(|p| p.request_id)
                    .unwrap_or_default();
                *self.expected_reports().entry(id).or_default() += 1;
                self.put(case, &keys::robot_trajectory(ROBOT)).await;
                Ok("sent")
            }
            Entry::Target => {
                self.put(case, &keys::robot_target(ROBOT)).await;
                Ok("sent")
            }
        }
    }

    fn expected_reports(&self) -> std::sync::MutexGuard<'_, HashMap<String, usize>> {
        self.expected.lock().unwrap()
    }

    /// Valid requests to every service succeed; the agent has reported on every policy sent
    /// before the valid one sent here (which preempts any fuzzed execution), and at the `last`
    /// round on that one too.
    async fn healthy(&self, seeds: &Seeds, round: usize, last: bool) {
        self.reseed(&seeds.batches[0]).await;
        self.api.tasks().await.expect("the library lists its tasks");
        let mut q = seeds.queries[0].clone();
        q.request_id = format!("health-{round}");
        self.api
            .generalize(&q)
            .await
            .unwrap_or_else(|e| panic!("valid query after batch {round}: {e:?}"));
        // A valid policy preempts whatever fuzzed policy runs; its own report then follows.
        let mut p = seeds.policies[0].clone();
        p.request_id = format!("health-{round}");
        self.client
            .put(keys::robot_trajectory(ROBOT), encode(Format::Protobuf, &p))
            .encoding(Encoding::APPLICATION_PROTOBUF)
            .congestion_control(CongestionControl::Block)
            .await
            .unwrap();
        *self
            .expected_reports()
            .entry(p.request_id.clone())
            .or_default() += 1;
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let missing: Vec<(String, usize, usize)> = {
                let got = self.reports.lock().unwrap();
                self.expected_reports()
                    .iter()
                    .filter(|(id, _)| last || **id != p.request_id)
                    .filter_map(|(id, n)| {
                        let seen = got.get(id).copied().unwrap_or(0);
                        (seen < *n).then(|| (id.clone(), *n, seen))
                    })
                    .collect()
            };
            if missing.is_empty() {
                break;
            }
            assert!(
                Instant::now() < deadline,
                "after batch {round} the agent did not report on {missing:?} (id, sent, reports)"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        let bad = std::mem::take(&mut *self.bad_reports.lock().unwrap());
        assert!(bad.is_empty(), "bad reports in batch {round}: {bad:?}");
    }
}

fn generalize_verdict(r: v1::GeneralizeReply) -> Result<&'static str, String> {
    match r.result {
        Some(v1::generalize_reply::Result::Error(e)) => typed(&e),
        Some(v1::generalize_reply::Result::Policy(_)) => Ok("answered"),
        None => Err("empty GeneralizeReply".into()),
    }
}

fn seeds(policy: v1::Policy, target: Vec<f64>) -> Seeds {
    let examples = reaching_examples();
    let mut demo = reaching_batch(TASK, &examples[40..41])
        .demonstrations
        .remove(0);
    demo.id = "d040".into();
    let mut with_config = reaching_batch(TASK, &examples[41..43]);
    with_config.replace_config = true;
    let config = with_config.config.clone().unwrap();
    let mut query = request(TASK, &[0.35, -0.1], "q1");
    query.options = Some(v1::QueryOptions {
        variant: v1::Variant::LocalLinear as i32,
        bandwidth: 2.0,
        skip_variance: false,
        omit_goal_model: false,
        ..Default::default()
    });
    Seeds {
        batches: vec![reaching_batch(TASK, &examples[..20]), with_config],
        demos: vec![demo],
        deletes: vec![
            v1::DeleteRequest {
                task: TASK.into(),
                ids: vec!["d001".into(), "d002".into()],
                all: false,
            },
            v1::DeleteRequest {
                task: TASK.into(),
                ids: vec!["d003".into()],
                all: false,
            },
        ],
        configs: vec![config],
        queries: vec![query, request(TASK, &[0.4, 0.2], "q2")],
        policies: vec![policy],
        targets: vec![v1::TargetUpdate {
            robot: ROBOT.into(),
            time: 0.1,
            true_position: target.clone(),
            query: target,
        }],
    }
}

/// The entry points fuzzed: `DMPLAB_FUZZ_ENTRIES` (comma-separated names of [`Entry`], e.g.
/// `Store,QueryGet`), all by default.
fn entries_chosen() -> Vec<Entry> {
    match std::env::var("DMPLAB_FUZZ_ENTRIES") {
        Ok(list) if !list.trim().is_empty() => {
            let chosen: Vec<Entry> = ENTRIES
                .into_iter()
                .filter(|e| list.split(',').any(|n| n.trim() == format!("{e:?}")))
                .collect();
            assert!(
                !chosen.is_empty(),
                "DMPLAB_FUZZ_ENTRIES={list} names no entry point"
            );
            chosen
        }
        _ => ENTRIES.to_vec(),
    }
}

fn cases() -> usize {
    std::env::var("DMPLAB_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000)
}

fn rng_seed() -> [u8; 32] {
    let n: u64 = std::env::var("DMPLAB_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20100503);
    let mut seed = [0u8; 32];
    seed[..8].copy_from_slice(&n.to_le_bytes());
    seed
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_entry_point_answers_mutated_payloads_and_keeps_serving() {
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        PANICS.fetch_add(1, Ordering::SeqCst);
        default_hook(info);
    }));
    let lab = lab().await;
    let examples = reaching_examples();
    lab.api
        .store(&reaching_batch(TASK, &examples[..20]))
        .await
        .unwrap();
    // The agent's seed: a policy of its task.
    let robot_seed = seed::humanoid_reach().unwrap();
    lab.api.store(&robot_seed.batch()).await.unwrap();
    // The centroid of the taught targets: far from the joint limits.
    let taught: Vec<&Vec<f64>> = robot_seed.examples.iter().map(|e| &e.query).collect();
    let centroid: Vec<f64> = (0..taught[0].len())
        .map(|i| taught.iter().map(|q| q[i]).sum::<f64>() / taught.len() as f64)
        .collect();
    let ask = request(ROBOT_TASK, &centroid, "seed");
    let policy = lab.api.execute(ROBOT, &ask).await.unwrap();
    let seeds = seeds(policy, taught[1].clone());
    let strategy = case_strategy(&seeds);
    let mut runner = TestRunner::new_with_rng(
        Config::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &rng_seed()),
    );
    let total = cases();
    let started = Instant::now();
    let mut outcomes: HashMap<(Entry, &'static str), usize> = HashMap::new();
    for k in 0..total {
        let case = strategy.new_tree(&mut runner).unwrap().current();
        let outcome = lab.run(&case).await;
        if let Err(e) = outcome {
            let dump = std::env::temp_dir().join(format!("dmplab-fuzz-case-{k}.bin"));
            let _ = std::fs::write(&dump, &case.bytes);
            panic!(
                "case {k}: {e}\n{}\n(payload in {})",
                case.describe(),
                dump.display()
            );
        }
        if let Ok(o) = outcome {
            *outcomes.entry((case.entry, o)).or_default() += 1;
        }
        if (k + 1) % BATCH == 0 || k + 1 == total {
            lab.healthy(&seeds, k / BATCH, k + 1 == total).await;
        }
        if (k + 1) % 10_000 == 0 {
            eprintln!(
                "fuzz: {} cases, {:.0} s",
                k + 1,
                started.elapsed().as_secs_f64()
            );
        }
    }
    let panics = PANICS.load(Ordering::SeqCst);
    eprintln!(
        "fuzz: {total} cases in {:.1} s, {panics} panics; outcomes:",
        started.elapsed().as_secs_f64()
    );
    for entry in ENTRIES {
        let mut of_entry: Vec<(&str, usize)> = outcomes
            .iter()
            .filter(|((e, _), _)| *e == entry)
            .map(|((_, o), n)| (*o, *n))
            .collect();
        of_entry.sort_by_key(|o| std::cmp::Reverse(o.1));
        let text: Vec<String> = of_entry.iter().map(|(o, n)| format!("{o} {n}")).collect();
        eprintln!("  {entry:?}: {}", text.join(", "));
    }
    let mut reports: Vec<(&str, usize)> = lab
        .report_outcomes
        .lock()
        .unwrap()
        .iter()
        .map(|(o, n)| (*o, *n))
        .collect();
    reports.sort_by_key(|o| std::cmp::Reverse(o.1));
    let text: Vec<String> = reports.iter().map(|(o, n)| format!("{o} {n}")).collect();
    eprintln!("  agent reports: {}", text.join(", "));
    assert_eq!(panics, 0, "threads panicked while fuzzing");
}
