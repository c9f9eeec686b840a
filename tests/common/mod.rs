//! What the cross-service tests share: loopback ports, peer sessions, waiting for services.
//!
//! Every peer listens on its own port: peers do not route for each other, and gossip can only
//! tell peers how to reach one another directly if they listen. Ports are below the kernel's
//! ephemeral range (32768 and up), so no outgoing connection of another session can hold one,
//! and unique per test process (each test file is its own process).

#![allow(dead_code)] // each test file uses a different subset

use dmplab_proto::keys;
use dmplab_service::session::loopback_peer;
use std::sync::atomic::{AtomicU16, Ordering};
use std::time::Duration;
use zenoh::Session;

static NEXT_PORT: AtomicU16 = AtomicU16::new(0);

/// A loopback port unique to this test process.
pub fn port() -> u16 {
    let base = 10000 + (std::process::id() % 300) as u16 * 64;
    let n = NEXT_PORT.fetch_add(1, Ordering::SeqCst);
    assert!(n < 64, "a test process uses at most 64 ports");
    base + n
}

pub fn endpoint(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

/// A fresh temporary directory for `name`, unique to this process and call.
pub fn tempdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!(
        "dmplab-test-{name}-{}-{}",
        std::process::id(),
        port()
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A peer session listening on `listen` (a fresh port when empty) and connecting to `connect`.
pub async fn open(listen: &[String], connect: &[String]) -> Session {
    let listen = if listen.is_empty() {
        vec![endpoint(port())]
    } else {
        listen.to_vec()
    };
    zenoh::open(loopback_peer(&listen, connect).unwrap())
        .await
        .unwrap()
}

/// Waits until a liveliness token `dmplab/alive/<service>/<instance>` is visible (`instance`
/// may be `*`): the service's declarations have reached this session.
pub async fn wait_alive(session: &Session, service: &str, instance: &str) {
    for _ in 0..400 {
        let replies = session
            .liveliness()
            .get(keys::alive(service, instance))
            .await
            .unwrap();
        if replies.recv_async().await.is_ok() {
            return;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("{service}/{instance} never became visible");
}
