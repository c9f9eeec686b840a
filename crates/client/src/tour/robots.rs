//! The robot tour: queries between the training examples of every robot task, sent to the
//! robot's execute key (`dmplab/robots/<robot>/execute/<task>`), executed by the agents (ids `arm`, `hoap`, `humanoid`), and their
//! execution reports collected.

use super::generalize;
use crate::client::Client;
use crate::reports::ReportCollector;
use crate::vision::{self, VisionStream};
use anyhow::{Context, Result};
use dmplab_proto::v1::{self, ExecutionStatus};
use dmplab_robots::nalgebra::Vector3;
use dmplab_robots::vision::StereoVision;
use std::time::Duration;

/// One executed query.
#[derive(Debug, Clone)]
pub struct RobotRow {
    pub robot: &'static str,
    pub task: &'static str,
    pub query: String,
    /// The execution status, lower case (`completed`, `rejected`, ...).
    pub status: String,
    /// What the execution achieved, from its report.
    pub outcome: String,
    /// Round trip of the request (ms).
    pub answer_ms: f64,
}

/// Longest wait for a report (approach + movement + follow time, with margin).
const REPORT_TIMEOUT: Duration = Duration::from_secs(30);

/// Queries between training examples: for each of `count` examples spread over `queries`, the
/// midpoint between it and its nearest neighbour. `queries` needs two distinct points.
pub fn in_between(queries: &[&[f64]], count: usize) -> Vec<Vec<f64>> {
    let d2 = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>();
    let step = (queries.len() / count.max(1)).max(1);
    (0..count)
        .filter_map(|k| {
            let a = queries[(k * step + step / 2) % queries.len()];
            let b = queries
                .iter()
                .filter(|q| **q != a)
                .min_by(|p, q| d2(a, p).total_cmp(&d2(a, q)))?;
            Some(a.iter().zip(*b).map(|(x, y)| 0.5 * (x + y)).collect())
        })
        .collect()
}

/// [`in_between`] of the examples `task` holds in the library.
pub(super) async fn in_between_stored(
    client: &Client,
    task: &str,
    count: usize,
) -> Result<Vec<Vec<f64>>> {
    let snapshot = client
        .snapshot(task)
        .await
        .map_err(|e| anyhow::anyhow!("{task}: {}", e.message))?;
    let queries: Vec<&[f64]> = snapshot
        .demonstrations
        .iter()
        .map(|d| d.query.as_slice())
        .collect();
    let between = in_between(&queries, count);
    anyhow::ensure!(
        between.len() == count,
        "{task} has fewer than two distinct examples"
    );
    Ok(between)
}

pub(super) fn fmt_query(q: &[f64]) -> String {
    let parts: Vec<String> = q.iter().map(|v| format!("{v:.3}")).collect();
    format!("({})", parts.join(", "))
}

pub(super) fn status_name(r: &v1::ExecutionReport) -> String {
    ExecutionStatus::try_from(r.status)
        .map(|s| {
            s.as_str_name()
                .trim_start_matches("EXECUTION_STATUS_")
                .to_lowercase()
        })
        .unwrap_or_else(|_| "?".into())
}

/// Sends one request to `robot`'s execute key and waits for its execution report.
pub(super) async fn execute(
    client: &Client,
    reports: &ReportCollector,
    robot: &str,
    task: &str,
    query: &[f64],
    id: &str,
) -> Result<(v1::Policy, v1::ExecutionReport, f64)> {
    let (policy, answer_ms) = generalize(client, task, query, id, robot).await?;
    let report = reports
        .wait(id, REPORT_TIMEOUT)
        .await
        .with_context(|| format!("the {robot} did not report on {id}"))?;
    Ok((policy, report, answer_ms))
}

/// Runs the robot tour against the seeded robot tasks and the agents `arm`, `hoap` and
/// `humanoid` on `session`.
pub async fn run(session: &zenoh::Session, client: &Client) -> Result<Vec<RobotRow>> {
    let reports = ReportCollector::start(session).await?;
    let mut rows = Vec::new();

    for (k, q) in in_between_stored(client, "hoap-reach", 3)
        .await?
        .into_iter()
        .enumerate()
    {
        let id = format!("tour-hoap-{k}");
        let (_, r, ms) = execute(client, &reports, "hoap", "hoap-reach", &q, &id).await?;
        rows.push(RobotRow {
            robot: "hoap",
            task: "hoap-reach",
            query: fmt_query(&q),
            status: status_name(&r),
            outcome: format!(
                "hand ends {:.2} mm from the target",
                r.cartesian_error * 1e3
            ),
            answer_ms: ms,
        });
    }

    for (k, q) in in_between_stored(client, "arm-throw", 3)
        .await?
        .into_iter()
        .enumerate()
    {
        let id = format!("tour-arm-{k}");
        let (p, r, ms) = execute(client, &reports, "arm", "arm-throw", &q, &id).await?;
        rows.push(RobotRow {
            robot: "arm",
            task: "arm-throw",
            query: fmt_query(&q),
            status: status_name(&r),
            outcome: format!(
                "ball lands {:.2} cm from the target (released at {:.3} s)",
                r.miss * 100.0,
                p.extras.first().copied().unwrap_or(f64::NAN)
            ),
            answer_ms: ms,
        });
    }

    // Reach and follow: the object slides between two in-between positions while the
    // humanoid's vision streams its estimates; the goal follows through the GPR goal model.
    let estimates = in_between_stored(client, "humanoid-reach", 2).await?;
    let vision_model = StereoVision::cbi();
    let [a, b] = [&estimates[0], &estimates[1]].map(|q| {
        vision::true_position(
            &vision_model,
            &Vector3::new(q[0], q[1], q.get(2).copied().unwrap_or(0.0)),
        )
    });
    let start_estimate = vision::estimate(&vision_model, &a);
    let stream = VisionStream::start(
        session.clone(),
        "humanoid",
        vision::slide(a, b),
        30.0,
        Duration::from_secs(8),
    );
    let q: Vec<f64> = start_estimate.iter().copied().collect();
    let (_, r, ms) = execute(
        client,
        &reports,
        "humanoid",
        "humanoid-reach",
        &q,
        "tour-humanoid-follow",
    )
    .await?;
    drop(stream);
    let offset = (start_estimate - a).norm();
    rows.push(RobotRow {
        robot: "humanoid",
        task: "humanoid-reach",
        query: format!("object moving {:.0} mm", (b - a).norm() * 1e3),
        status: status_name(&r),
        outcome: format!(
            "hand ends {:.1} mm from the true object (vision error {:.1} mm; w re-generalized {}x, {:.0} us each)",
            r.cartesian_error * 1e3,
            offset * 1e3,
            r.regeneralizations,
            r.regeneralize_time_us
        ),
        answer_ms: ms,
    });

    for (k, q) in in_between_stored(client, "humanoid-drum", 2)
        .await?
        .into_iter()
        .enumerate()
    {
        let id = format!("tour-drum-{k}");
        let (_, r, ms) = execute(client, &reports, "humanoid", "humanoid-drum", &q, &id).await?;
        rows.push(RobotRow {
            robot: "humanoid",
            task: "humanoid-drum",
            query: format!("cymbal at {:.3} m", q[0]),
            status: status_name(&r),
            outcome: format!(
                "strokes pass {:.2} mm from the cymbal point",
                r.cartesian_error * 1e3
            ),
            answer_ms: ms,
        });
    }
    Ok(rows)
}

/// An error naming every query of `rows` that did not complete.
pub fn check_completed(rows: &[RobotRow]) -> Result<()> {
    let failed: Vec<String> = rows
        .iter()
        .filter(|r| r.status != "completed")
        .map(|r| format!("{} {} ({})", r.task, r.query, r.status))
        .collect();
    anyhow::ensure!(
        failed.is_empty(),
        "robot tour queries did not complete: {}",
        failed.join("; ")
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn in_between_takes_midpoints_to_the_nearest_neighbour() {
        let grid: Vec<[f64; 2]> = (0..4).map(|i| [i as f64, 0.0]).collect();
        let queries: Vec<&[f64]> = grid.iter().map(|q| q.as_slice()).collect();
        // Spread over four examples, two picks: examples 1 and 3.
        assert_eq!(
            in_between(&queries, 2),
            vec![vec![0.5, 0.0], vec![2.5, 0.0]]
        );
    }

    #[test]
    fn in_between_needs_two_distinct_examples() {
        let same = [0.3, 0.1];
        assert!(in_between(&[&same, &same], 1).is_empty());
    }
}
