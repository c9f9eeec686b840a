//! The query tour: queries of every study task between its training examples, answered by the
//! generalizer and executed here on the simulated 2R arm of the studies (Section III).

use super::{examples_used, generalize};
use crate::client::Client;
use anyhow::Result;
use dmp::{Generalized, Policy};
use dmplab_common::convert;
use dmplab_proto::v1;
use dmplab_repro::arm2r::{Elbow, distance};
use dmplab_repro::{
    eval::integrate_to, periodic::Periodic, reaching::Reaching, report::Method, throwing::Throwing,
};

/// One answered and executed query.
#[derive(Debug, Clone)]
pub struct QueryRow {
    pub task: &'static str,
    pub query: String,
    /// What executing the answer achieved.
    pub outcome: String,
    /// Examples the answer used.
    pub examples: usize,
    /// Round trip of the request (ms).
    pub answer_ms: f64,
}

/// The DMP of a wire policy.
fn policy(p: &v1::Policy) -> Result<Policy> {
    convert::policy_from_wire(p).map_err(|e| anyhow::anyhow!("{}: {}", p.task, e.message))
}

/// What `Throwing::miss` reads of a generalization: the DMP and the release time (the first
/// extra). A wire policy has no kernel weights, and throwing needs no variances.
fn throw_of(p: &v1::Policy) -> Result<Generalized> {
    Ok(Generalized {
        policy: policy(p)?,
        extras: p.extras.clone(),
        goal_variance: vec![],
        timing_variance: f64::NAN,
        extras_variance: vec![],
        used: vec![],
        inside_hull: p.provenance.as_ref().is_some_and(|v| v.inside_hull),
    })
}

/// Runs the query tour against the seeded tasks `reaching`, `throwing` and `figure8`.
pub async fn run(client: &Client) -> Result<Vec<QueryRow>> {
    let mut rows = Vec::new();
    let reaching = Reaching::default();
    for (k, target) in [[0.35, -0.05], [0.25, 0.15], [0.55, -0.35]]
        .into_iter()
        .enumerate()
    {
        let id = format!("tour-reach-{k}");
        let (p, ms) = generalize(client, "reaching", &target, &id, "").await?;
        let Policy::Discrete(dmp) = policy(&p)? else {
            anyhow::bail!("reaching answered a periodic DMP")
        };
        let start = dmp::StartState::at_rest(&reaching.arm.ik(reaching.p0, Elbow::Up)?);
        let end = integrate_to(dmp, dmp::Integrator::Abm4, reaching.dt, p.tau, &start)?;
        let hand = reaching.arm.fk([end.position[0], end.position[1]]);
        rows.push(QueryRow {
            task: "reaching",
            query: format!("target ({:.2}, {:.2}) m", target[0], target[1]),
            outcome: format!(
                "hand ends {:.2} mm from target at tau* = {:.3} s",
                distance(hand, target) * 1e3,
                p.tau
            ),
            examples: examples_used(&p),
            answer_ms: ms,
        });
    }
    let throwing = Throwing::default();
    for (k, target) in [[2.1, 0.7], [3.35, 1.2], [4.6, 1.85]]
        .into_iter()
        .enumerate()
    {
        let id = format!("tour-throw-{k}");
        let (p, ms) = generalize(client, "throwing", &target, &id, "").await?;
        let miss = throwing.miss(&throw_of(&p)?, target, Method::Abm)?;
        rows.push(QueryRow {
            task: "throwing",
            query: format!("basket ({:.2}, {:.2}) m", target[0], target[1]),
            outcome: format!(
                "ball misses by {:.2} cm (release at {:.3} s)",
                miss * 100.0,
                p.extras.first().copied().unwrap_or(f64::NAN)
            ),
            examples: examples_used(&p),
            answer_ms: ms,
        });
    }
    let periodic = Periodic::default();
    for (k, a) in [0.225, 0.4].into_iter().enumerate() {
        let id = format!("tour-eight-{k}");
        let (p, ms) = generalize(client, "figure8", &[a], &id, "").await?;
        let Policy::Periodic(dmp) = policy(&p)? else {
            anyhow::bail!("figure8 answered a discrete DMP")
        };
        let (err, _) = periodic
            .evaluate_dmp(dmp, a)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        rows.push(QueryRow {
            task: "figure8",
            query: format!("amplitude A = {a:.3} m"),
            outcome: format!(
                "mean hand error {:.2} mm at Omega* = {:.3} rad/s",
                err * 1e3,
                p.omega
            ),
            examples: examples_used(&p),
            answer_ms: ms,
        });
    }
    Ok(rows)
}
