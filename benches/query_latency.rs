//! Query-to-policy latency over loopback Zenoh, and throughput with several clients.
//!
//! `cargo bench --bench query_latency` starts the library and a generalizer on their own Zenoh
//! peer sessions (loopback TCP, as two machines would talk), seeds the 45-example reaching
//! library, warms the model cache, then measures:
//! - latency: sequential `get` round trips from one client session (request encode, Zenoh,
//!   generalization, policy encode, Zenoh back, decode), p50 / p99 / max;
//! - throughput: several client sessions, each keeping a window of requests in flight.
//!
//! - the floor: a bare Zenoh `get` between the same two sessions, answered from the queryable's
//!   callback with a payload the size of a lean policy, so the cost of Zenoh and the loopback
//!   hops is split from ours.
//!
//! Not a test: it asserts nothing, it prints numbers. The request asks for the policy without
//! the GPR goal model (`omit_goal_model`) and without variances, as a robot's bulk queries would;
//! a second latency line shows the full answer.

use dmplab_client::{Client, seed};
use dmplab_common::session::loopback_peer;
use dmplab_proto::v1;
use std::sync::Arc;
use std::time::{Duration, Instant};

fn endpoint(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

async fn open(listen: u16, connect: &[u16]) -> zenoh::Session {
    let connect: Vec<String> = connect.iter().map(|p| endpoint(*p)).collect();
    zenoh::open(loopback_peer(&[endpoint(listen)], &connect).unwrap())
        .await
        .unwrap()
}

fn request(q: [f64; 2], id: &str, lean: bool) -> v1::GeneralizeRequest {
    v1::GeneralizeRequest {
        task: "reaching".into(),
        query: q.to_vec(),
        request_id: id.into(),
        robot: String::new(),
        options: Some(v1::QueryOptions {
            skip_variance: lean,
            omit_goal_model: lean,
            ..Default::default()
        }),
    }
}

fn query_point(k: usize) -> [f64; 2] {
    // In-between points across the training rectangle (0.2, -0.5)-(0.6, 0.3).
    let u = (k as f64 * 0.618_033_988_75).fract();
    let v = (k as f64 * 0.414_213_562_37).fract();
    [0.2 + 0.4 * u, -0.5 + 0.8 * v]
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

async fn latency(client: &Client, n: usize, lean: bool) -> Vec<f64> {
    let mut us = Vec::with_capacity(n);
    for k in 0..n {
        let r = request(query_point(k), &format!("l{k}"), lean);
        let t = Instant::now();
        client.generalize(&r).await.expect("answered");
        us.push(t.elapsed().as_secs_f64() * 1e6);
    }
    us.sort_by(f64::total_cmp);
    us
}

fn main() {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        // Below the ephemeral port range, so no outgoing connection holds them.
        let base = 30000 + (std::process::id() % 200) as u16 * 10;
        let dir = std::env::temp_dir().join(format!("dmplab-bench-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let lib_session = open(base, &[]).await;
        let store = Arc::new(dmplab_library::Store::open(&dir).unwrap());
        let _library = dmplab_library::serve(lib_session.clone(), store, "bench-library").await.unwrap();
        let gen_session = open(base + 1, &[base]).await;
        let _generalizer = dmplab_generalizer::serve(gen_session.clone(), "bench-generalizer").await.unwrap();
        let client = Client::new(open(base + 2, &[base]).await);
        tokio::time::sleep(Duration::from_millis(500)).await;

        client.store(&seed::reaching().unwrap().batch()).await.unwrap();
        // Warm up: builds the task model, fills connection buffers.
        latency(&client, 200, true).await;

        let n = 2000;
        let policy_bytes = dmplab_proto::codec::encode(
            dmplab_proto::codec::Format::Protobuf,
            &client.generalize(&request(query_point(1), "size", true)).await.unwrap(),
        );
        let echo = gen_session
            .declare_queryable("dmplab/bench/echo")
            .callback(move |q| {
                use zenoh::Wait;
                let _ = q.reply(q.key_expr().clone(), policy_bytes.clone()).wait();
            })
            .await
            .unwrap();
        tokio::time::sleep(Duration::from_millis(200)).await;
        let mut us = Vec::with_capacity(n);
        for _ in 0..n + 200 {
            let t = Instant::now();
            let replies = client
                .session()
                .get("dmplab/bench/echo")
                .consolidation(zenoh::query::ConsolidationMode::None)
                .await
                .unwrap();
            while replies.recv_async().await.is_ok() {}
            us.push(t.elapsed().as_secs_f64() * 1e6);
        }
        let mut us = us.split_off(200);
        us.sort_by(f64::total_cmp);
        println!(
            "floor: bare Zenoh get, reply from the callback, {n} sequential: p50 {:.0} us, p99 {:.0} us",
            percentile(&us, 0.5),
            percentile(&us, 0.99)
        );
        drop(echo);
        for (label, lean) in [("policy only", true), ("with variances + goal model", false)] {
            let us = latency(&client, n, lean).await;
            println!(
                "latency ({label}), {n} sequential gets: p50 {:.0} us, p99 {:.0} us, max {:.0} us",
                percentile(&us, 0.5),
                percentile(&us, 0.99),
                us[us.len() - 1]
            );
        }

        for clients in [1usize, 4] {
            let window = 32;
            let per_client = 2000;
            let mut sessions = Vec::new();
            for c in 0..clients {
                sessions.push(Client::new(open(base + 3 + c as u16, &[base]).await));
            }
            tokio::time::sleep(Duration::from_millis(300)).await;
            let started = Instant::now();
            let mut handles = Vec::new();
            for (c, client) in sessions.into_iter().enumerate() {
                handles.push(tokio::spawn(async move {
                    let sem = Arc::new(tokio::sync::Semaphore::new(window));
                    let mut inflight = Vec::with_capacity(per_client);
                    for k in 0..per_client {
                        let permit = sem.clone().acquire_owned().await.unwrap();
                        let client = client.clone();
                        inflight.push(tokio::spawn(async move {
                            let r = request(query_point(k + 7919 * c), &format!("t{c}-{k}"), true);
                            let ok = client.generalize(&r).await.is_ok();
                            drop(permit);
                            ok
                        }));
                    }
                    let mut ok = 0usize;
                    for h in inflight {
                        ok += h.await.unwrap() as usize;
                    }
                    ok
                }));
            }
            let mut ok = 0;
            for h in handles {
                ok += h.await.unwrap();
            }
            let secs = started.elapsed().as_secs_f64();
            println!(
                "throughput, {clients} client session(s) x {per_client} queries, {window} in flight each: {:.0} queries/s ({ok} answered)",
                ok as f64 / secs
            );
        }
        let _ = std::fs::remove_dir_all(&dir);
    });
}
