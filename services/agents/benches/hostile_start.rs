//! How long a valid policy waits behind a hostile one: a HOAP agent on a loopback Zenoh session
//! receives a hostile policy and, right after it, a valid reach; the figure is the valid
//! reach's `start_latency` (its arrival to its first servo tick, from its execution report).
//!
//! Hostile policies: tau = 1e9 s (refused by the `max_tau` bound) and a 60 s reach with 2000
//! basis functions (inside every bound, a rollout of 60 000 expensive ticks that the valid
//! policy must not wait for). Target: under 200 ms.
//!
//! `cargo bench -p dmplab-agents --bench hostile_start`

use dmp::{Gains, Policy, Trajectory, fit_discrete, minimum_jerk};
use dmplab_agents::{AgentConfig, RobotKind};
use dmplab_common::convert::{self, PolicyContext};
use dmplab_common::session::loopback_peer;
use dmplab_proto::codec::{Format, decode, encode};
use dmplab_proto::keys;
use dmplab_proto::v1::{self, ExecutionStatus};
use dmplab_robots::Kinematics;
use dmplab_robots::models::{HOAP_START, Hoap3Reach};
use std::time::Duration;

const ROUNDS: usize = 5;

/// A minimum-jerk reach of HOAP's four joints from its start posture, lasting `tau`, fitted
/// with `n_basis` basis functions.
fn reach(tau: f64, n_basis: usize, id: &str) -> v1::Policy {
    let goal = [0.6, -0.3, 0.2, -1.0];
    let n = (n_basis * 4).max(301);
    let times: Vec<f64> = (0..n).map(|j| tau * j as f64 / (n - 1) as f64).collect();
    let mut positions = Vec::new();
    for &t in &times {
        for d in 0..4 {
            positions.push(minimum_jerk(HOAP_START[d], goal[d], tau, t).0);
        }
    }
    let traj = Trajectory::from_positions(times, 4, positions).unwrap();
    let dmp = fit_discrete(&traj, n_basis, Gains::default()).unwrap();
    let g = dmp::Generalized {
        policy: Policy::Discrete(dmp),
        extras: vec![],
        goal_variance: vec![],
        timing_variance: f64::NAN,
        extras_variance: vec![],
        used: vec![],
        inside_hull: true,
    };
    let names: Vec<String> = Hoap3Reach::new()
        .joint_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    convert::policy_to_wire(
        &g,
        PolicyContext {
            task: "bench",
            request_id: id,
            query: &[0.1, 0.2, 0.3],
            dof_names: &names,
            ..Default::default()
        },
    )
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    let port = 17000 + (std::process::id() % 1000) as u16;
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let agent_session = zenoh::open(loopback_peer(std::slice::from_ref(&endpoint), &[]).unwrap())
        .await
        .unwrap();
    let client = zenoh::open(loopback_peer(&[], std::slice::from_ref(&endpoint)).unwrap())
        .await
        .unwrap();
    let _agent = dmplab_agents::serve(agent_session, AgentConfig::new(RobotKind::Hoap, "hoap"))
        .await
        .unwrap();
    let reports = client
        .declare_subscriber(keys::robot_report("hoap"))
        .await
        .unwrap();
    tokio::time::sleep(Duration::from_millis(500)).await;

    let mut huge_tau = reach(1.5, 30, "");
    huge_tau.tau = 1e9;
    let expensive = reach(60.0, 1000, "");
    for (name, hostile) in [("tau = 1e9 s", huge_tau), ("60 s x 1000 basis", expensive)] {
        let mut latencies = Vec::new();
        for round in 0..ROUNDS {
            let hostile_id = format!("hostile-{round}");
            let valid_id = format!("valid-{round}");
            let hostile = v1::Policy {
                request_id: hostile_id.clone(),
                ..hostile.clone()
            };
            let valid = reach(1.5, 30, &valid_id);
            for p in [&hostile, &valid] {
                client
                    .put(keys::robot_trajectory("hoap"), encode(Format::Protobuf, p))
                    .encoding(zenoh::bytes::Encoding::APPLICATION_PROTOBUF)
                    .await
                    .unwrap();
            }
            let mut hostile_status = None;
            let mut valid_report = None;
            while valid_report.is_none() || hostile_status.is_none() {
                let sample = tokio::time::timeout(Duration::from_secs(30), reports.recv_async())
                    .await
                    .expect("a report within 30 s")
                    .unwrap();
                let r: v1::ExecutionReport =
                    decode(Format::Protobuf, &sample.payload().to_bytes()).unwrap();
                if r.request_id == hostile_id {
                    hostile_status = Some(ExecutionStatus::try_from(r.status).unwrap());
                } else if r.request_id == valid_id {
                    valid_report = Some(r);
                }
            }
            let r = valid_report.unwrap();
            assert_eq!(r.status, ExecutionStatus::Completed as i32, "{}", r.message);
            latencies.push(r.start_latency * 1e3);
            println!(
                "{name}: round {round}: hostile {:?}, valid start latency {:.2} ms",
                hostile_status.unwrap(),
                r.start_latency * 1e3
            );
        }
        latencies.sort_by(f64::total_cmp);
        println!(
            "{name}: hostile -> valid start delay over {ROUNDS} rounds: median {:.2} ms, max {:.2} ms",
            latencies[ROUNDS / 2],
            latencies[ROUNDS - 1]
        );
    }
}
