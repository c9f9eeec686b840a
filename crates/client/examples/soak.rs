//! Soak test of a running system (`scripts/soak.sh` starts `dmplab up`, or the services as
//! separate processes, and runs this against it).
//!
//! Several clients, each on its own Zenoh session, mix for `--duration` seconds: valid queries
//! (by get, and by put with the answer on `dmplab/policies/...`), invalid ones (NaN, wrong
//! length, unknown task, bad bandwidth; each must get its typed error), stores and deletes in a
//! task of their own (bounded: example ids repeat), policies sent to the HOAP-3 agent (a request
//! on its execute key) and target updates to it. Every request id is counted: each get must see
//! exactly one reply, each put query one answer, each policy sent to the robot one execution
//! report (a PREEMPTED report counts: a later policy preempts an earlier one by design; the
//! reports are tallied by status). Each client starts only once its session knows where its
//! requests go (a fresh session sends a get nowhere and drops a put until the services'
//! declarations arrive). Every `--window` seconds it prints the operations, the p50/p99 latency
//! of the round trips (get: first reply; put: answer) and the resident memory (VmRSS, sampled
//! every second) of each `--pid`; at the end the growth of the median VmRSS from just after the
//! warm-up (`--warmup` fraction of the run) to the end. Exits non-zero on a lost, duplicated or
//! wrong reply, or on growth above `--max-growth`.

use anyhow::{Context, Result, bail};
use clap::Parser;
use dmplab_client::Client;
use dmplab_common::payload;
use dmplab_proto::codec::{Format, encode};
use dmplab_proto::keys;
use dmplab_proto::v1::{self, ErrorCode};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::Session;

#[derive(Parser)]
struct Args {
    /// Where the system listens.
    #[arg(short = 'e', long, default_value = "tcp/127.0.0.1:7447")]
    connect: String,
    /// Run time (s).
    #[arg(long, default_value_t = 600.0)]
    duration: f64,
    /// Concurrent clients, each with its own session.
    #[arg(long, default_value_t = 4)]
    clients: usize,
    /// Report window (s).
    #[arg(long, default_value_t = 10.0)]
    window: f64,
    /// Processes whose VmRSS is sampled, as NAME=PID (repeatable).
    #[arg(long = "pid", value_name = "NAME=PID")]
    pids: Vec<String>,
    /// Fraction of the run that is warm-up (memory growth is measured after it).
    #[arg(long, default_value_t = 0.3)]
    warmup: f64,
    /// Largest accepted growth of VmRSS after the warm-up (fraction).
    #[arg(long, default_value_t = 0.05)]
    max_growth: f64,
}

/// Kinds of operation, for counting and latencies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
enum Op {
    Query,
    QueryPut,
    BadQuery,
    Store,
    Delete,
    Policy,
    Target,
}

/// What the clients saw, shared.
#[derive(Default)]
struct Tally {
    /// Per window: (op, latency ms) of answered round trips.
    window: Vec<(Op, f64)>,
    ops: HashMap<Op, usize>,
    /// Wrong, lost or duplicated replies, described.
    faults: Vec<String>,
    /// Request id -> answers on the policy keys (put queries).
    put_answers: HashMap<String, usize>,
    put_sent: HashMap<String, Instant>,
    /// Request id -> execution reports (policies sent to the robot).
    reports: HashMap<String, usize>,
    /// Execution reports by status (a policy is preempted by a later one by design).
    statuses: HashMap<String, usize>,
    policies_sent: Vec<String>,
}

type Shared = Arc<Mutex<Tally>>;

fn lock(t: &Shared) -> std::sync::MutexGuard<'_, Tally> {
    t.lock().unwrap_or_else(|p| p.into_inner())
}

/// A small deterministic generator (the load does not need a statistics-grade one).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Sends a put query and a policy to the HOAP-3 (ids `soak-probe-*`) until the answer and the
/// report reach `session`'s subscribers: then the services route to them.
async fn probe(session: &Session, tally: &Shared) -> Result<()> {
    let api = Client::new(session.clone()).with_retries(0);
    let snapshot = api
        .snapshot("hoap-reach")
        .await
        .map_err(|e| anyhow::anyhow!("hoap-reach: {}", e.message))?;
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut k = 0;
    while Instant::now() < deadline {
        let id = format!("soak-probe-{k}");
        k += 1;
        let mut r = request("reaching", &[0.4, -0.1], &id);
        session
            .put(
                keys::generalizer_query("reaching"),
                encode(Format::Protobuf, &r),
            )
            .encoding(payload::encoding(Format::Protobuf))
            .await
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        r.task = "hoap-reach".into();
        r.query = snapshot.demonstrations[0].query.clone();
        let _ = api.execute("hoap", &r).await;
        for _ in 0..50 {
            tokio::time::sleep(Duration::from_millis(100)).await;
            let t = lock(tally);
            if t.put_answers.contains_key(&id) && t.reports.contains_key(&id) {
                return Ok(());
            }
        }
    }
    bail!("the soak's subscriptions got no answer or no report within 20 s")
}

/// A get whose replies are all counted: `Ok(first reply)` only when exactly one came.
async fn get_once<M: prost::Message + serde::Serialize>(
    session: &Session,
    key: &str,
    message: &M,
) -> Result<(zenoh::sample::Sample, Duration), String> {
    let t0 = Instant::now();
    let replies = session
        .get(key)
        .payload(encode(Format::Protobuf, message))
        .encoding(payload::encoding(Format::Protobuf))
        .timeout(Duration::from_secs(10))
        .await
        .map_err(|e| format!("get {key}: {e}"))?;
    let first = replies.recv_async().await.map_err(|_| {
        format!(
            "{key}: no reply (lost), the get ended after {:.0} ms",
            t0.elapsed().as_secs_f64() * 1e3
        )
    })?;
    let latency = t0.elapsed();
    let mut extra = 0;
    while replies.recv_async().await.is_ok() {
        extra += 1;
    }
    if extra > 0 {
        return Err(format!("{key}: {extra} duplicate replies"));
    }
    let sample = first
        .into_result()
        .map_err(|e| format!("{key}: error reply {:?}", e.payload().to_bytes()))?;
    Ok((sample, latency))
}

fn generalize_result(sample: &zenoh::sample::Sample) -> Result<v1::Policy, v1::Error> {
    let reply: v1::GeneralizeReply = payload::decode_sample(sample).map_err(|e| v1::Error {
        code: ErrorCode::Malformed as i32,
        message: e.to_string(),
        ..Default::default()
    })?;
    match reply.result {
        Some(v1::generalize_reply::Result::Policy(p)) => Ok(p),
        Some(v1::generalize_reply::Result::Error(e)) => Err(e),
        None => Err(v1::Error::default()),
    }
}

fn store_result(sample: &zenoh::sample::Sample) -> Result<v1::StoreAck, v1::Error> {
    let reply: v1::StoreReply = payload::decode_sample(sample).map_err(|e| v1::Error {
        code: ErrorCode::Malformed as i32,
        message: e.to_string(),
        ..Default::default()
    })?;
    match reply.result {
        Some(v1::store_reply::Result::Ack(a)) => Ok(a),
        Some(v1::store_reply::Result::Error(e)) => Err(e),
        None => Err(v1::Error::default()),
    }
}

/// Query points of a task: midpoints of consecutive example queries (inside the support).
fn midpoints(snapshot: &v1::TaskSnapshot) -> Vec<Vec<f64>> {
    let q: Vec<&Vec<f64>> = snapshot.demonstrations.iter().map(|d| &d.query).collect();
    q.windows(2)
        .map(|w| w[0].iter().zip(w[1]).map(|(a, b)| 0.5 * (a + b)).collect())
        .collect()
}

struct Fixtures {
    reaching: Vec<Vec<f64>>,
    hoap: Vec<Vec<f64>>,
    demos: Vec<v1::Demonstration>,
    config: v1::TaskConfig,
}

/// Waits until `session` knows a queryable for every key of `gets` and a subscriber for every
/// key of `puts`. A session that has just opened has not yet received the declarations of the
/// services: a get sent then ends at once without a reply, and a put finds no subscriber and is
/// dropped. The soak measures the services, not that start-up window.
async fn wait_until_routed(session: &Session, gets: &[String], puts: &[String]) -> Result<()> {
    let deadline = Instant::now() + Duration::from_secs(10);
    let z = |e: zenoh::Error| anyhow::anyhow!("{e}");
    for key in gets {
        let querier = session.declare_querier(key.as_str()).await.map_err(z)?;
        while !querier.matching_status().await.map_err(z)?.matching() {
            if Instant::now() > deadline {
                bail!("no queryable for {key} after 10 s");
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
    for key in puts {
        let publisher = session.declare_publisher(key.as_str()).await.map_err(z)?;
        while !publisher.matching_status().await.map_err(z)?.matching() {
            if Instant::now() > deadline {
                bail!("no subscriber for {key} after 10 s");
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
    Ok(())
}

/// The keys a client sends to: by get (`.0`) and by put (`.1`).
fn client_keys(c: usize) -> (Vec<String>, Vec<String>) {
    let task = format!("soak-c{c}");
    (
        vec![
            keys::generalizer_query("reaching"),
            keys::generalizer_query("hoap-reach"),
            keys::generalizer_query("no-such-task"),
            keys::library_store(&task),
            keys::library_delete(&task),
        ],
        vec![
            keys::generalizer_query("reaching"),
            keys::robot_target("hoap"),
        ],
    )
}

/// One client's loop until `deadline`.
async fn client_loop(
    c: usize,
    session: Session,
    fixtures: Arc<Fixtures>,
    tally: Shared,
    started: Instant,
    deadline: Instant,
) {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ ((c as u64 + 1) * 0x1234_5678));
    let mut n = 0usize;
    let task = format!("soak-c{c}");
    let api = Client::new(session.clone()).with_retries(0);
    while Instant::now() < deadline {
        n += 1;
        let id = format!("soak-c{c}-{n}");
        let roll = rng.below(100);
        let (op, outcome): (Op, Result<Option<Duration>, String>) = match roll {
            0..=39 => {
                let q = &fixtures.reaching[rng.below(fixtures.reaching.len())];
                let mut r = request("reaching", q, &id);
                r.options = Some(v1::QueryOptions {
                    omit_goal_model: rng.below(2) == 0,
                    ..Default::default()
                });
                let res = get_once(&session, &keys::generalizer_query("reaching"), &r).await;
                (
                    Op::Query,
                    res.and_then(|(s, t)| match generalize_result(&s) {
                        Ok(p) if p.request_id == id => Ok(Some(t)),
                        Ok(p) => Err(format!("{id}: answered as {}", p.request_id)),
                        Err(e) => Err(format!("{id}: {e:?}")),
                    }),
                )
            }
            40..=49 => {
                let q = &fixtures.reaching[rng.below(fixtures.reaching.len())];
                lock(&tally).put_sent.insert(id.clone(), Instant::now());
                let sent = session
                    .put(
                        keys::generalizer_query("reaching"),
                        encode(Format::Protobuf, &request("reaching", q, &id)),
                    )
                    .encoding(payload::encoding(Format::Protobuf))
                    .await;
                (Op::QueryPut, sent.map(|_| None).map_err(|e| e.to_string()))
            }
            50..=59 => {
                let (r, expected) = match rng.below(4) {
                    0 => (
                        request("reaching", &[f64::NAN, 0.1], &id),
                        ErrorCode::InvalidArgument,
                    ),
                    1 => (request("reaching", &[0.3], &id), ErrorCode::InvalidArgument),
                    2 => (
                        request("no-such-task", &[0.3, 0.1], &id),
                        ErrorCode::UnknownTask,
                    ),
                    _ => {
                        let mut r = request("reaching", &fixtures.reaching[0], &id);
                        r.options = Some(v1::QueryOptions {
                            bandwidth: -1.0,
                            ..Default::default()
                        });
                        (r, ErrorCode::InvalidArgument)
                    }
                };
                let res = get_once(&session, &keys::generalizer_query(&r.task), &r).await;
                (
                    Op::BadQuery,
                    res.and_then(|(s, t)| match generalize_result(&s) {
                        Err(e) if e.code == expected as i32 => Ok(Some(t)),
                        other => Err(format!("{id}: expected {expected:?}, got {other:?}")),
                    }),
                )
            }
            60..=71 => {
                // Ids repeat (e0..e44 with their own queries): the task stays bounded.
                let k = rng.below(fixtures.demos.len());
                let mut d = fixtures.demos[k].clone();
                d.id = format!("e{k}");
                d.task = task.clone();
                let batch = v1::DemonstrationBatch {
                    task: task.clone(),
                    demonstrations: vec![d],
                    config: Some(fixtures.config.clone()),
                    replace_config: false,
                };
                let res = get_once(&session, &keys::library_store(&task), &batch).await;
                (
                    Op::Store,
                    res.and_then(|(s, t)| match store_result(&s) {
                        Ok(_) => Ok(Some(t)),
                        Err(e) => Err(format!("store {task}: {e:?}")),
                    }),
                )
            }
            72..=77 => {
                let del = v1::DeleteRequest {
                    task: task.clone(),
                    ids: vec![format!("e{}", rng.below(fixtures.demos.len()))],
                    all: rng.below(20) == 0,
                };
                let res = get_once(&session, &keys::library_delete(&task), &del).await;
                (
                    Op::Delete,
                    res.and_then(|(s, t)| match store_result(&s) {
                        // Deleting an id not stored (any more), or from an emptied (hence
                        // unknown) task, gets its typed error.
                        Ok(_) => Ok(Some(t)),
                        Err(e) if e.code == ErrorCode::UnknownTask as i32 => Ok(Some(t)),
                        Err(e)
                            if e.code == ErrorCode::InvalidArgument as i32
                                && e.field.starts_with("ids[") =>
                        {
                            Ok(Some(t))
                        }
                        Err(e) => Err(format!("delete {task}: {e:?}")),
                    }),
                )
            }
            78..=85 => {
                let q = &fixtures.hoap[rng.below(fixtures.hoap.len())];
                let r = request("hoap-reach", q, &id);
                lock(&tally).policies_sent.push(id.clone());
                let t0 = Instant::now();
                // Through the client API (no retry: a retried request would be executed
                // again); the execution report is counted by the subscriber in `main`.
                let res = api.execute("hoap", &r).await;
                (
                    Op::Policy,
                    match res {
                        Ok(p) if p.request_id == id => Ok(Some(t0.elapsed())),
                        Ok(p) => Err(format!("{id}: answered as {}", p.request_id)),
                        Err(e) => Err(format!("{id}: {e:?}")),
                    },
                )
            }
            _ => {
                let base = &fixtures.hoap[rng.below(fixtures.hoap.len())];
                let query: Vec<f64> = base.iter().map(|v| v + 0.01 * (rng.unit() - 0.5)).collect();
                let update = v1::TargetUpdate {
                    robot: "hoap".into(),
                    time: 0.0,
                    query,
                    true_position: vec![],
                };
                let sent = session
                    .put(
                        keys::robot_target("hoap"),
                        encode(Format::Protobuf, &update),
                    )
                    .encoding(payload::encoding(Format::Protobuf))
                    .await;
                (Op::Target, sent.map(|_| None).map_err(|e| e.to_string()))
            }
        };
        let mut t = lock(&tally);
        *t.ops.entry(op).or_default() += 1;
        match outcome {
            Ok(Some(latency)) => t.window.push((op, latency.as_secs_f64() * 1e3)),
            Ok(None) => {}
            Err(e) => t
                .faults
                .push(format!("t={:.1} s: {e}", started.elapsed().as_secs_f64())),
        }
    }
}

fn request(task: &str, query: &[f64], id: &str) -> v1::GeneralizeRequest {
    v1::GeneralizeRequest {
        task: task.into(),
        query: query.to_vec(),
        request_id: id.into(),
        ..Default::default()
    }
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1]
}

/// VmRSS of a process (kB), from /proc/<pid>/status.
fn rss_kb(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
}

async fn open(connect: &str) -> Result<Session> {
    let config = dmplab_common::session::loopback_peer(&[], &[connect.to_string()])?;
    zenoh::open(config)
        .await
        .map_err(|e| anyhow::anyhow!("{e}"))
}

#[tokio::main]
async fn main() -> Result<()> {
    let args = Args::parse();
    let pids: Vec<(String, u32)> = args
        .pids
        .iter()
        .map(|p| {
            let (name, pid) = p.split_once('=').context("--pid NAME=PID")?;
            Ok((name.to_string(), pid.parse()?))
        })
        .collect::<Result<_>>()?;
    let main_session = open(&args.connect).await?;
    let api = Client::new(main_session.clone());
    let reaching = api
        .snapshot("reaching")
        .await
        .map_err(|e| anyhow::anyhow!("reaching: {}", e.message))?;
    let hoap = api
        .snapshot("hoap-reach")
        .await
        .map_err(|e| anyhow::anyhow!("hoap-reach: {}", e.message))?;
    let fixtures = Arc::new(Fixtures {
        reaching: midpoints(&reaching),
        hoap: midpoints(&hoap),
        config: reaching.config.clone().unwrap_or_default(),
        demos: reaching.demonstrations.clone(),
    });
    let tally: Shared = Arc::default();
    // Answers of put queries and execution reports, counted by request id.
    let _answers = {
        let tally = tally.clone();
        main_session
            .declare_subscriber(keys::policy("reaching", "soak-$*"))
            .callback(move |s| {
                if let Ok(r) = payload::decode_sample::<v1::GeneralizeReply>(&s) {
                    let mut t = lock(&tally);
                    let sent = t.put_sent.get(&r.request_id).copied();
                    if let Some(t0) = sent {
                        t.window
                            .push((Op::QueryPut, t0.elapsed().as_secs_f64() * 1e3));
                    }
                    *t.put_answers.entry(r.request_id).or_default() += 1;
                }
            })
            .await
            .map_err(|e| anyhow::anyhow!("{e}"))?
    };
    let _reports = {
        let tally = tally.clone();
        main_session
            .declare_subscriber(keys::robot_report("hoap"))
            .callback(move |s| {
                if let Ok(r) = payload::decode_sample::<v1::ExecutionReport>(&s) {
                    let status = v1::ExecutionStatus::try_from(r.status).map_or_else(
                        |_| format!("status {}", r.status),
                        |s| s.as_str_name().to_string(),
                    );
                    let mut t = lock(&tally);
                    if !r.request_id.starts_with("soak-probe-") {
                        *t.statuses.entry(status).or_default() += 1;
                    }
                    *t.reports.entry(r.request_id).or_default() += 1;
                }
            })
            .await
            .map_err(|e| anyhow::anyhow!("{e}"))?
    };
    // The services must know these subscriptions before the first answer or report is due: a
    // put query and a policy, sent until answered and reported (not counted).
    probe(&main_session, &tally).await?;
    let mut sessions = Vec::new();
    for c in 0..args.clients {
        let session = open(&args.connect).await?;
        let (gets, puts) = client_keys(c);
        wait_until_routed(&session, &gets, &puts).await?;
        sessions.push(session);
    }

    let started = Instant::now();
    let deadline = started + Duration::from_secs_f64(args.duration);
    let mut handles = Vec::new();
    for (c, session) in sessions.into_iter().enumerate() {
        handles.push(tokio::spawn(client_loop(
            c,
            session,
            fixtures.clone(),
            tally.clone(),
            started,
            deadline,
        )));
    }
    println!(
        "soak: {} clients for {:.0} s against {}; windows of {:.0} s",
        args.clients, args.duration, args.connect, args.window
    );
    let names: Vec<String> = pids.iter().map(|(n, _)| format!("{n} RSS MB")).collect();
    println!("t (s)  ops   p50 ms  p99 ms  max ms  {}", names.join("  "));
    // VmRSS once a second (the memory check compares medians of windows of these), latencies
    // and operations per report window.
    let mut samples: Vec<(f64, Vec<u64>)> = Vec::new();
    let mut ops_before = 0usize;
    let mut window_p99 = Vec::new();
    let mut next_report = args.window;
    while Instant::now() < deadline {
        tokio::time::sleep(Duration::from_secs(1).min(deadline - Instant::now())).await;
        let t = started.elapsed().as_secs_f64();
        let rss: Vec<u64> = pids.iter().map(|(_, p)| rss_kb(*p).unwrap_or(0)).collect();
        samples.push((t, rss.clone()));
        if t + 1e-3 < next_report && Instant::now() < deadline {
            continue;
        }
        next_report += args.window;
        let (mut lat, ops) = {
            let mut tl = lock(&tally);
            let lat: Vec<f64> = std::mem::take(&mut tl.window)
                .into_iter()
                .map(|(_, l)| l)
                .collect();
            (lat, tl.ops.values().sum::<usize>())
        };
        lat.sort_by(f64::total_cmp);
        let p99 = quantile(&lat, 0.99);
        window_p99.push(p99);
        println!(
            "{t:5.0}  {:5}  {:6.2}  {:6.2}  {:6.2}  {}",
            ops - ops_before,
            quantile(&lat, 0.5),
            p99,
            lat.last().copied().unwrap_or(f64::NAN),
            rss.iter()
                .map(|r| format!("{:10.1}", *r as f64 / 1024.0))
                .collect::<Vec<_>>()
                .join("  ")
        );
        ops_before = ops;
    }
    for h in handles {
        h.await?;
    }
    // Late answers and reports: executions still running finish (or are preempted) first.
    let drain = Instant::now() + Duration::from_secs(30);
    loop {
        let done = {
            let t = lock(&tally);
            t.put_sent.keys().all(|id| t.put_answers.contains_key(id))
                && t.policies_sent.iter().all(|id| t.reports.contains_key(id))
        };
        if done || Instant::now() > drain {
            break;
        }
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    tokio::time::sleep(Duration::from_millis(500)).await;

    let t = lock(&tally);
    let mut faults = t.faults.clone();
    let lost_answers = t
        .put_sent
        .keys()
        .filter(|id| !t.put_answers.contains_key(*id))
        .count();
    let dup_answers = t.put_answers.values().filter(|n| **n > 1).count();
    let lost_reports = t
        .policies_sent
        .iter()
        .filter(|id| !t.reports.contains_key(*id))
        .count();
    let dup_reports = t
        .policies_sent
        .iter()
        .filter(|id| t.reports.get(*id).is_some_and(|n| *n > 1))
        .count();
    if lost_answers + dup_answers + lost_reports + dup_reports > 0 {
        faults.push(format!(
            "put answers: {lost_answers} lost, {dup_answers} duplicated; reports: {lost_reports} lost, {dup_reports} duplicated"
        ));
    }
    let mut ops: Vec<_> = t.ops.iter().collect();
    ops.sort();
    println!(
        "operations: {}",
        ops.iter()
            .map(|(op, n)| format!("{op:?} {n}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "request ids: {} put queries ({lost_answers} unanswered, {dup_answers} answered twice), {} policies to hoap ({lost_reports} without report, {dup_reports} reported twice); {} wrong or lost get replies",
        t.put_sent.len(),
        t.policies_sent.len(),
        t.faults.len()
    );
    let mut statuses: Vec<_> = t.statuses.iter().collect();
    statuses.sort();
    println!(
        "execution reports: {}",
        statuses
            .iter()
            .map(|(s, n)| format!("{s} {n}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let finite: Vec<f64> = window_p99
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    println!(
        "p99 per window: min {:.2} ms, max {:.2} ms",
        finite.iter().copied().fold(f64::INFINITY, f64::min),
        finite.iter().copied().fold(0.0, f64::max)
    );
    let warm = args.warmup * args.duration;
    // Medians over windows of `span` seconds (at most 10 s, a quarter of the time after the
    // warm-up), right after the warm-up and at the end: a leak shows as a steady rise between
    // them, while a single sample taken during a burst of allocations does not move a median.
    let span = (0.25 * (args.duration - warm)).min(10.0);
    for (i, (name, _)) in pids.iter().enumerate() {
        let median_in = |from: f64, to: f64| {
            let mut v: Vec<u64> = samples
                .iter()
                .filter(|(t, _)| *t >= from && *t <= to)
                .map(|(_, r)| r[i])
                .collect();
            v.sort_unstable();
            v.get(v.len() / 2).copied()
        };
        let (Some(first), Some(last)) = (
            median_in(warm, warm + span),
            median_in(args.duration - span, f64::INFINITY),
        ) else {
            continue;
        };
        let peak = samples
            .iter()
            .filter(|(t, _)| *t >= warm)
            .map(|(_, r)| r[i])
            .max()
            .unwrap_or(0);
        let growth = (last as f64 - first as f64) / first as f64;
        println!(
            "{name}: VmRSS after warm-up {:.1} MB, at the end {:.1} MB (medians of {span:.0} s; peak {:.1} MB): growth {:+.1} %",
            first as f64 / 1024.0,
            last as f64 / 1024.0,
            peak as f64 / 1024.0,
            growth * 100.0
        );
        if growth > args.max_growth {
            faults.push(format!(
                "{name} grew {:.1} % after the warm-up",
                growth * 100.0
            ));
        }
    }
    if !faults.is_empty() {
        for f in faults.iter().take(20) {
            eprintln!("fault: {f}");
        }
        bail!("{} faults", faults.len());
    }
    println!("soak passed");
    Ok(())
}
