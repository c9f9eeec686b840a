//! A small Zenoh tool for the access-control checks of deploy/lab/run.sh. CONFIG is a Zenoh
//! JSON5 session config (a role's config of deploy/config/).
//!
//! - `dmplab-lab-probe put CONFIG KEY PAYLOAD`: puts one sample (exit 0 once it left the session);
//! - `dmplab-lab-probe sub CONFIG KEY SECONDS`: prints `subscribed`, then after SECONDS
//!   `received N`, the number of samples the subscription got;
//! - `dmplab-lab-probe get CONFIG SELECTOR SECONDS`: prints each reply's payload, one a line
//!   (exit 1 if none);
//! - `dmplab-lab-probe alive CONFIG KEY COUNT SECONDS`: waits until at least COUNT liveliness
//!   tokens match KEY (exit 1 if that does not happen within SECONDS).
//!
//! Exit code 3: the session could not be opened (e.g. refused credentials).

use std::time::Duration;
use tokio::time::{Instant, sleep, timeout_at};

fn usage() -> ! {
    eprintln!(
        "usage: dmplab-lab-probe put CONFIG KEY PAYLOAD | sub CONFIG KEY SECONDS | \
         get CONFIG SELECTOR SECONDS | alive CONFIG KEY COUNT SECONDS"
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
        Some("put" | "sub" | "get") => 4,
        Some("alive") => 5,
        _ => usage(),
    };
    if args.len() != arity {
        usage();
    }
    let config = zenoh::Config::from_file(&args[1])
        .unwrap_or_else(|e| fail(format!("config {}: {e}", args[1]), 2));
    let session = zenoh::open(config)
        .await
        .unwrap_or_else(|e| fail(format!("open: {e}"), 3));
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
    let _ = session.close().await;
    std::process::exit(code);
}
