//! The tours of a running system (`dmplab tour`, and `dmplab up` after it seeded): requests sent
//! over Zenoh like any client's, their answers checked by executing them. Each tour returns one
//! row per request; the CLI prints them.
//!
//! - [`queries`]: the paper's studies (tasks `reaching`, `throwing`, `figure8`): policies asked
//!   of the generalizer and executed here, on the simulated 2R arm of the studies.
//! - [`robots`]: the robot tasks: requests sent to each robot's execute key, executed by the robot agents, their
//!   execution reports collected (the humanoid reaches for an object that moves while its
//!   vision streams estimates).
//! - [`physics`]: the robot tour's parts on the MuJoCo lab (`dmplab up --physics mujoco`),
//!   each row what the world measured (tracking, landing and miss, strikes, hand to object).
//! - [`coaching`]: a coaching episode (`dmplab up` only): a simulated teacher drums at a new
//!   height, the humanoid executes the estimate, stop stores it, a query at that height uses it.

pub mod coaching;
pub mod physics;
pub mod queries;
pub mod robots;

use crate::client::Client;
use anyhow::Result;
use dmplab_proto::v1;
use std::time::Instant;

/// Asks for the policy of `query` (request id `id`; a plain query if `robot` is empty, else sent
/// to the robot's execute key, so that `robot` executes it) and
/// measures the answer's round trip (ms).
async fn generalize(
    client: &Client,
    task: &str,
    query: &[f64],
    id: &str,
    robot: &str,
) -> Result<(v1::Policy, f64)> {
    let request = v1::GeneralizeRequest {
        task: task.into(),
        query: query.to_vec(),
        request_id: id.into(),
        ..Default::default()
    };
    let started = Instant::now();
    let answer = if robot.is_empty() {
        client.generalize(&request).await
    } else {
        client.execute(robot, &request).await
    };
    let policy = answer.map_err(|e| anyhow::anyhow!("{task} {query:?}: {}", e.message))?;
    Ok((policy, started.elapsed().as_secs_f64() * 1e3))
}

/// How many of the library's examples the answer used (those inside the kernel support).
fn examples_used(p: &v1::Policy) -> usize {
    p.provenance.as_ref().map_or(0, |v| v.used.len())
}
