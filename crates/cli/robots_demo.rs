//! The robot part of `dmplab up`'s demo: queries between the training examples of every robot
//! task, sent over Zenoh with the robot named in the request, executed by the agents, and their
//! execution reports collected.

use anyhow::{Context, Result};
use dmplab_agents::reports::ReportCollector;
use dmplab_agents::vision::{self, VisionStream};
use dmplab_proto::v1::{self, ExecutionStatus};
use dmplab_robots::nalgebra::Vector3;
use dmplab_robots::vision::StereoVision;
use dmplab_service::client::Client;
use std::time::{Duration, Instant};

/// One executed demo query.
pub struct RobotRow {
    pub robot: &'static str,
    pub task: &'static str,
    pub query: String,
    pub status: String,
    pub outcome: String,
    pub answer_ms: f64,
}

/// Longest wait for a report (approach + movement + follow time, with margin).
const REPORT_TIMEOUT: Duration = Duration::from_secs(30);

/// Queries between the training examples of `task`: the midpoint of each of the first
/// `count` examples (in a spread order) and its nearest neighbour.
async fn in_between(client: &Client, task: &str, count: usize) -> Result<Vec<Vec<f64>>> {
    let snapshot = client
        .snapshot(task)
        .await
        .map_err(|e| anyhow::anyhow!("{task}: {}", e.message))?;
    let queries: Vec<&[f64]> = snapshot
        .demonstrations
        .iter()
        .map(|d| d.query.as_slice())
        .collect();
    anyhow::ensure!(queries.len() >= 2, "{task} has fewer than two examples");
    let d2 = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>();
    let step = (queries.len() / count.max(1)).max(1);
    Ok((0..count)
        .map(|k| {
            let a = queries[(k * step + step / 2) % queries.len()];
            let b = queries
                .iter()
                .filter(|q| **q != a)
                .min_by(|p, q| d2(a, p).total_cmp(&d2(a, q)))
                .expect("two examples");
            a.iter().zip(*b).map(|(x, y)| 0.5 * (x + y)).collect()
        })
        .collect())
}

fn fmt_query(q: &[f64]) -> String {
    let parts: Vec<String> = q.iter().map(|v| format!("{v:.3}")).collect();
    format!("({})", parts.join(", "))
}

fn status_name(r: &v1::ExecutionReport) -> String {
    ExecutionStatus::try_from(r.status)
        .map(|s| {
            s.as_str_name()
                .trim_start_matches("EXECUTION_STATUS_")
                .to_lowercase()
        })
        .unwrap_or_else(|_| "?".into())
}

/// Sends one request naming `robot` and waits for its execution report.
async fn execute(
    client: &Client,
    reports: &ReportCollector,
    robot: &str,
    task: &str,
    query: &[f64],
    id: &str,
) -> Result<(v1::Policy, v1::ExecutionReport, f64)> {
    let request = v1::GeneralizeRequest {
        task: task.into(),
        query: query.to_vec(),
        request_id: id.into(),
        robot: robot.into(),
        ..Default::default()
    };
    let started = Instant::now();
    let policy = client
        .generalize(&request)
        .await
        .map_err(|e| anyhow::anyhow!("{task} {query:?}: {}", e.message))?;
    let answer_ms = started.elapsed().as_secs_f64() * 1e3;
    let report = reports
        .wait(id, REPORT_TIMEOUT)
        .await
        .with_context(|| format!("the {robot} did not report on {id}"))?;
    Ok((policy, report, answer_ms))
}

/// The position whose vision estimate is `q` (the vision error is smooth and small, so a
/// fixed-point iteration converges in a few steps).
fn true_position(vision: &StereoVision, q: &Vector3<f64>) -> Vector3<f64> {
    let mut p = *q;
    for _ in 0..50 {
        p += q - vision::estimate(vision, &p);
    }
    p
}

pub async fn run(session: &zenoh::Session, client: &Client) -> Result<Vec<RobotRow>> {
    let reports = ReportCollector::start(session).await?;
    let mut rows = Vec::new();

    for (k, q) in in_between(client, "hoap-reach", 3)
        .await?
        .into_iter()
        .enumerate()
    {
        let id = format!("demo-hoap-{k}");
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

    for (k, q) in in_between(client, "arm-throw", 3)
        .await?
        .into_iter()
        .enumerate()
    {
        let id = format!("demo-arm-{k}");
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
    let estimates = in_between(client, "humanoid-reach", 2).await?;
    let vision_model = StereoVision::cbi();
    let [a, b] = [&estimates[0], &estimates[1]].map(|q| {
        true_position(
            &vision_model,
            &Vector3::new(q[0], q[1], q.get(2).copied().unwrap_or(0.0)),
        )
    });
    let path: vision::Path = Box::new(move |t: f64| {
        let s = ((t - 0.6) / 1.2).clamp(0.0, 1.0);
        let s = s * s * (3.0 - 2.0 * s);
        a + (b - a) * s
    });
    let start_estimate = vision::estimate(&vision_model, &a);
    let stream = VisionStream::start(
        session.clone(),
        "humanoid",
        path,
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
        "demo-humanoid-follow",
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

    for (k, q) in in_between(client, "humanoid-drum", 2)
        .await?
        .into_iter()
        .enumerate()
    {
        let id = format!("demo-drum-{k}");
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

pub fn print(rows: &[RobotRow]) {
    println!(
        "{:<8} {:<14} {:<26} {:<9} {:>11}  executed by the robot agents over Zenoh",
        "robot", "task", "query", "status", "answer (ms)"
    );
    for r in rows {
        println!(
            "{:<8} {:<14} {:<26} {:<9} {:>11.2}  {}",
            r.robot, r.task, r.query, r.status, r.answer_ms, r.outcome
        );
    }
    println!();
}

/// `dmplab seed`: store the seed libraries the library lacks (what `dmplab up` does on first
/// start), for a lab whose library runs on its own machine.
#[derive(clap::Args)]
pub struct SeedArgs {
    #[command(flatten)]
    pub session: dmplab_service::SessionArgs,
}

pub async fn seed(args: SeedArgs) -> Result<()> {
    let session = crate::serve::open(&args.session).await?;
    let seeded = crate::seed::seed_missing(&Client::new(session.clone())).await?;
    eprintln!("seeded {} task(s)", seeded.len());
    session.close().await.map_err(|e| anyhow::anyhow!("{e}"))
}

/// `dmplab robots-demo`: the robot demo of `dmplab up` against running services and agents
/// (ids arm, hoap, humanoid); exits non-zero unless every robot completes its queries.
#[derive(clap::Args)]
pub struct RobotsDemoArgs {
    #[command(flatten)]
    pub session: dmplab_service::SessionArgs,
}

pub async fn robots_demo(args: RobotsDemoArgs) -> Result<()> {
    let session = crate::serve::open(&args.session).await?;
    let rows = run(&session, &Client::new(session.clone())).await?;
    print(&rows);
    session.close().await.map_err(|e| anyhow::anyhow!("{e}"))?;
    check_completed(&rows)
}

/// An error naming every demo query that did not complete.
pub fn check_completed(rows: &[RobotRow]) -> Result<()> {
    let failed: Vec<String> = rows
        .iter()
        .filter(|r| r.status != "completed")
        .map(|r| format!("{} {} ({})", r.task, r.query, r.status))
        .collect();
    anyhow::ensure!(
        failed.is_empty(),
        "robot demo queries did not complete: {}",
        failed.join("; ")
    );
    Ok(())
}
