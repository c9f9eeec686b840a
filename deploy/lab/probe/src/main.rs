//! A small Zenoh tool for the checks of deploy/lab/run.sh. CONFIG is a Zenoh JSON5 session
//! config (a role's config of deploy/config/, or one the lab writes).
//!
//! - `dmplab-lab-probe open CONFIG`: opens a session and prints `opened` (exit 0), or tells why
//!   not: exit 3 when the router accepted the connection and then refused the session (the
//!   handshake failed: refused credentials, a refused certificate), exit 4 when no router
//!   accepted a connection on any endpoint of CONFIG at all;
//! - `dmplab-lab-probe put CONFIG KEY PAYLOAD`: puts one sample (exit 0 once it left the session);
//! - `dmplab-lab-probe sub CONFIG KEY SECONDS`: prints `subscribed`, then after SECONDS
//!   `received N`, the number of samples the subscription got;
//! - `dmplab-lab-probe get CONFIG SELECTOR SECONDS`: prints each reply's payload, one a line
//!   (exit 1 if none);
//! - `dmplab-lab-probe alive CONFIG KEY COUNT SECONDS`: waits until at least COUNT liveliness
//!   tokens match KEY (exit 1 if that does not happen within SECONDS);
//! - `dmplab-lab-probe policies CONFIG TASK PREFIX COUNT SECONDS`: subscribes to the answers of
//!   the requests `PREFIX-0` .. `PREFIX-<COUNT-1>` on `dmplab/policies/TASK/...`, prints
//!   `subscribed`, and once each has an answer or SECONDS have passed prints how many requests
//!   got a policy; exit 0 only if every one got a policy (a decodable `GeneralizeReply` holding
//!   a policy for that task and request, with weights for every DOF) and no answer was an error
//!   or undecodable: an error reply is an answer, but not an answered request.
//! - `dmplab-lab-probe act ACTOR OBSERVER VERB KEY PAYLOAD ID SECONDS WATCH...`: one cell of the
//!   lab's role x action table. An OBSERVER session (one that may see everything: the lab uses
//!   a router login) subscribes to each WATCH key; then the ACTOR session sends PAYLOAD (JSON)
//!   by VERB (`get` or `put`) on KEY. Once the get's replies have ended (a get times out after
//!   SECONDS) and each WATCH has seen a sample containing ID, or SECONDS have passed, it prints
//!   `reply=R seen=N1,N2,...`: R is `policy`, `ack`, `error:<code>` (a decoded reply of
//!   each kind), `none` (the replies ended without one: a query the router refused ends so,
//!   its ingress interceptor sends the final response at once), `timeout` (Zenoh's timeout
//!   reply), `other` (any other error reply) or `-` for a put; N the samples each WATCH key
//!   got that contain ID (a request id, a task name).
//!
//! Other failures to open a session exit 3 or 4 as for `open` (for `act`: of the ACTOR's).
use dmplab_proto::codec::{Format, decode};
use dmplab_proto::v1;
use std::collections::HashSet;
use std::net::{TcpStream, ToSocketAddrs};
use std::time::Duration;
use tokio::time::{Instant, sleep, timeout_at};

fn usage() -> ! {
    eprintln!(
        "usage: dmplab-lab-probe open CONFIG | put CONFIG KEY PAYLOAD | sub CONFIG KEY SECONDS | \
         get CONFIG SELECTOR SECONDS | alive CONFIG KEY COUNT SECONDS | \
         policies CONFIG TASK PREFIX COUNT SECONDS | \
         act ACTOR OBSERVER get|put KEY PAYLOAD ID SECONDS WATCH..."
    );
    std::process::exit(2)
}

fn fail(what: String, code: i32) -> ! {
    eprintln!("{what}");
    std::process::exit(code)
}

fn seconds(s: &str) -> Duration {
    Duration::from_secs_f64(s.parse().unwrap_or_else(|_| usage()))
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arity = match args.first().map(String::as_str) {
        Some("open") => 2,
        Some("put" | "sub" | "get") => 4,
        Some("alive") => 5,
        Some("policies") => 6,
        Some("act") => args.len().max(8),
        _ => usage(),
    };
    if args.len() != arity {
        usage();
    }
    if args[0] == "act" {
        std::process::exit(act(&args[1..]).await);
    }
    let config = zenoh::Config::from_file(&args[1])
        .unwrap_or_else(|e| fail(format!("config {}: {e}", args[1]), 2));
    let endpoints = connect_addresses(&config);
    let session = match zenoh::open(config).await {
        Ok(session) => session,
        Err(e) => refused(&endpoints, &e.to_string()),
    };
    let mut code = 0;
    match args[0].as_str() {
        "open" => println!("opened"),
        "policies" => {
            let count: usize = args[4].parse().unwrap_or_else(|_| usage());
            code = policies(&session, &args[2], &args[3], count, seconds(&args[5])).await;
        }
        _ => code = probe(&session, &args).await,
    }
    let _ = session.close().await;
    std::process::exit(code);
}

/// The host:port of each tcp/ or tls/ endpoint in the config's `connect/endpoints`.
fn connect_addresses(config: &zenoh::Config) -> Vec<String> {
    let json = config.get_json("connect/endpoints").unwrap_or_default();
    let list: Vec<String> = json
        .trim_matches(|c| c == '[' || c == ']')
        .split(',')
        .map(|e| e.trim().trim_matches('"').to_string())
        .collect();
    list.iter()
        .filter_map(|e| e.strip_prefix("tcp/").or_else(|| e.strip_prefix("tls/")))
        .map(|a| a.split('#').next().unwrap_or(a).to_string())
        .collect()
}

/// A failed open: exit 3 if some endpoint accepted a TCP connection (so a router was there and
/// refused the session during the handshake), 4 if none did.
fn refused(endpoints: &[String], error: &str) -> ! {
    let listening = endpoints.iter().find(|a| {
        a.to_socket_addrs()
            .ok()
            .and_then(|mut s| s.next())
            .is_some_and(|s| TcpStream::connect_timeout(&s, Duration::from_secs(2)).is_ok())
    });
    match listening {
        Some(a) => fail(
            format!("refused: {a} accepted the connection and refused the session ({error})"),
            3,
        ),
        None => fail(
            format!("unreachable: no router accepted a connection on {endpoints:?} ({error})"),
            4,
        ),
    }
}

/// Opens a session with the config at `path`; exits 3 or 4 as `open` does when it cannot.
async fn session_of(path: &str) -> zenoh::Session {
    let config =
        zenoh::Config::from_file(path).unwrap_or_else(|e| fail(format!("config {path}: {e}"), 2));
    let endpoints = connect_addresses(&config);
    match zenoh::open(config).await {
        Ok(session) => session,
        Err(e) => refused(&endpoints, &e.to_string()),
    }
}

/// `act`: see the module documentation. `args`: ACTOR OBSERVER VERB KEY PAYLOAD ID SECONDS
/// WATCH...
async fn act(args: &[String]) -> i32 {
    let [actor, observer, verb, key, payload, id, within] = &args[..7] else {
        usage()
    };
    let within = seconds(within);
    let observer = session_of(observer).await;
    let mut watches = Vec::new();
    for watch in &args[7..] {
        let subscriber = observer
            .declare_subscriber(watch.as_str())
            .await
            .unwrap_or_else(|e| fail(format!("subscribe {watch}: {e}"), 1));
        watches.push(subscriber);
    }
    let actor = session_of(actor).await;
    // The observer's subscriptions reach every router before the action.
    sleep(Duration::from_millis(500)).await;
    let deadline = Instant::now() + within;
    let json = zenoh::bytes::Encoding::APPLICATION_JSON;
    let reply = match verb.as_str() {
        "get" => {
            let replies = actor
                .get(key.as_str())
                .payload(payload.clone())
                .encoding(json)
                .timeout(within)
                .await
                .unwrap_or_else(|e| fail(format!("get {key}: {e}"), 1));
            let mut class = "none".to_string();
            while let Ok(reply) = replies.recv_async().await {
                class = match reply.result() {
                    Ok(sample) => reply_class(&sample.payload().to_bytes()),
                    Err(e) if e.payload().to_bytes().as_ref() == b"Timeout" => "timeout".into(),
                    Err(_) => "other".into(),
                };
            }
            class
        }
        "put" => {
            if let Err(e) = actor
                .put(key.as_str(), payload.clone())
                .encoding(json)
                .await
            {
                fail(format!("put {key}: {e}"), 1);
            }
            "-".to_string()
        }
        _ => usage(),
    };
    let mut seen = vec![0usize; watches.len()];
    loop {
        for (n, watch) in seen.iter_mut().zip(&watches) {
            while let Ok(Some(sample)) = watch.try_recv() {
                let bytes = sample.payload().to_bytes();
                *n += usize::from(contains(&bytes, id.as_bytes()));
            }
        }
        if seen.iter().all(|&n| n > 0) || Instant::now() >= deadline {
            break;
        }
        sleep(Duration::from_millis(50)).await;
    }
    let seen: Vec<String> = seen.iter().map(usize::to_string).collect();
    println!("reply={reply} seen={}", seen.join(","));
    let _ = actor.close().await;
    let _ = observer.close().await;
    0
}

/// `policy`, `ack` or `error:<code>` for a generalizer's or library's JSON reply, else `other`.
fn reply_class(bytes: &[u8]) -> String {
    let error = |e: &v1::Error| {
        let code = v1::ErrorCode::try_from(e.code).map_or("?", |c| c.as_str_name());
        format!("error:{code}")
    };
    if let Ok(reply) = decode::<v1::GeneralizeReply>(Format::Json, bytes) {
        return match &reply.result {
            Some(v1::generalize_reply::Result::Policy(_)) => "policy".into(),
            Some(v1::generalize_reply::Result::Error(e)) => error(e),
            None => "other".into(),
        };
    }
    match decode::<v1::StoreReply>(Format::Json, bytes) {
        Ok(v1::StoreReply {
            result: Some(v1::store_reply::Result::Ack(_)),
        }) => "ack".into(),
        Ok(v1::StoreReply {
            result: Some(v1::store_reply::Result::Error(e)),
        }) => error(&e),
        _ => "other".into(),
    }
}

fn contains(haystack: &[u8], needle: &[u8]) -> bool {
    needle.is_empty() || haystack.windows(needle.len()).any(|w| w == needle)
}

/// `policies`: see the module documentation.
async fn policies(
    session: &zenoh::Session,
    task: &str,
    prefix: &str,
    count: usize,
    within: Duration,
) -> i32 {
    let subscriber = session
        .declare_subscriber(format!("dmplab/policies/{task}/{prefix}-$*"))
        .await
        .unwrap_or_else(|e| fail(format!("subscribe: {e}"), 1));
    println!("subscribed");
    let wanted: HashSet<String> = (0..count).map(|k| format!("{prefix}-{k}")).collect();
    let (mut answered, mut errors, mut undecodable) = (HashSet::new(), 0usize, 0usize);
    let mut first_problem = None;
    let deadline = Instant::now() + within;
    while answered.len() < wanted.len() {
        let Ok(Ok(sample)) = timeout_at(deadline, subscriber.recv_async()).await else {
            break;
        };
        let bytes = sample.payload().to_bytes();
        let format = Format::detect(&sample.encoding().to_string(), &bytes);
        match decode::<v1::GeneralizeReply>(format, &bytes) {
            Ok(reply) => match &reply.result {
                Some(v1::generalize_reply::Result::Policy(p)) if is_policy(p, task, &reply) => {
                    answered.insert(reply.request_id.clone());
                }
                other => {
                    errors += 1;
                    first_problem.get_or_insert(format!("{}: {other:?}", reply.request_id));
                }
            },
            Err(e) => {
                undecodable += 1;
                first_problem.get_or_insert(format!("{}: {e}", sample.key_expr()));
            }
        }
    }
    let missing = wanted.difference(&answered).count();
    println!(
        "{} of {count} requests answered with a policy, {missing} without, {errors} error answers, \
         {undecodable} undecodable",
        count - missing
    );
    if let Some(p) = first_problem {
        println!("first bad answer: {p}");
    }
    i32::from(missing > 0 || errors > 0 || undecodable > 0)
}

/// A policy for this task and request, with a weight per basis function and DOF.
fn is_policy(p: &v1::Policy, task: &str, reply: &v1::GeneralizeReply) -> bool {
    p.task == task
        && p.request_id == reply.request_id
        && !p.goal.is_empty()
        && !p.centers.is_empty()
        && p.weights.len() == p.goal.len() * p.centers.len()
}

/// put, sub, get, alive: see the module documentation.
async fn probe(session: &zenoh::Session, args: &[String]) -> i32 {
    let key = args[2].clone();
    let mut code = 0;
    match args[0].as_str() {
        "put" => {
            if let Err(e) = session.put(&key, args[3].clone()).await {
                fail(format!("put {key}: {e}"), 1);
            }
            // Let the sample leave before the session closes.
            sleep(Duration::from_millis(300)).await;
        }
        "sub" => {
            let subscriber = session
                .declare_subscriber(&key)
                .await
                .unwrap_or_else(|e| fail(format!("subscribe {key}: {e}"), 1));
            println!("subscribed");
            let deadline = Instant::now() + seconds(&args[3]);
            let mut received = 0usize;
            while let Ok(Ok(_)) = timeout_at(deadline, subscriber.recv_async()).await {
                received += 1;
            }
            println!("received {received}");
        }
        "get" => {
            let replies = session
                .get(&key)
                .timeout(seconds(&args[3]))
                .await
                .unwrap_or_else(|e| fail(format!("get {key}: {e}"), 1));
            code = 1;
            while let Ok(reply) = replies.recv_async().await {
                if let Ok(sample) = reply.result() {
                    println!("{}", String::from_utf8_lossy(&sample.payload().to_bytes()));
                    code = 0;
                }
            }
        }
        "alive" => {
            let count: usize = args[3].parse().unwrap_or_else(|_| usage());
            let deadline = Instant::now() + seconds(&args[4]);
            code = 1;
            while Instant::now() < deadline {
                let mut seen = 0;
                if let Ok(replies) = session.liveliness().get(&key).await {
                    while let Ok(reply) = replies.recv_async().await {
                        seen += usize::from(reply.result().is_ok());
                    }
                }
                if seen >= count {
                    code = 0;
                    break;
                }
                sleep(Duration::from_millis(100)).await;
            }
        }
        _ => usage(),
    }
    code
}
