//! The coaching episode of `dmplab up`'s tour (Section II-A's coaching, II-C's storing): a
//! simulated teacher drums at a cymbal height the humanoid's library does not hold, streamed
//! to the coach 4x faster than real time while the humanoid executes the estimate; stop stores
//! the last five periods in `humanoid-drum`, and a query at that height is answered with the
//! new example carrying the largest kernel weight.

use crate::client::Client;
use crate::coach::Teacher;
use anyhow::{Context, Result};
use dmplab_proto::v1;
use dmplab_robots::{Kinematics, models, teach};
use std::time::{Duration, Instant};

/// The new cymbal height (m, the drumming frame of `teach::cbi_drum`): between the examples
/// at -0.149 and -0.091.
pub const HEIGHT: f64 = -0.12;
/// The session (its stored demonstration is `coach-tour-drum`; a rerun replaces it).
pub const SESSION: &str = "tour-drum";
const TASK: &str = "humanoid-drum";
/// Teacher time streamed, and how much faster than real time.
const TEACH_SECONDS: f64 = 10.0;
const SCALE: f64 = 4.0;

/// What the episode did.
#[derive(Debug, Clone)]
pub struct CoachingRow {
    pub height: f64,
    /// Omega learnt (rad/s) and the teacher's.
    pub omega: f64,
    pub true_omega: f64,
    /// Teacher time at which the estimate became usable (s).
    pub usable_at: f64,
    pub policies: u64,
    pub examples_before: u32,
    pub examples_after: u32,
    pub version: u64,
    /// The coached example's kernel weight in the answer at its height, and the largest other.
    pub weight: f64,
    pub other_weight: f64,
    pub delay_ms: f64,
}

/// Runs the episode against running services (a coach, the library, a generalizer and the
/// humanoid's agent).
pub async fn run(session: &zenoh::Session, client: &Client) -> Result<CoachingRow> {
    let examples = |tasks: v1::TaskList| {
        tasks
            .tasks
            .iter()
            .find(|t| t.task == TASK)
            .map_or(0, |t| t.examples)
    };
    let wire = |e: v1::Error| anyhow::anyhow!("{}", e.message);
    let examples_before = examples(client.tasks().await.map_err(wire)?);
    let example = teach::drumming_example(HEIGHT).context("the drumming teacher")?;
    let timing = example.periodic.context("a periodic example")?;
    let tr = &example.trajectory;
    let per = tr.len() / teach::DRUM_PERIODS;
    let h = tr.times()[1];
    let names: Vec<String> = models::CbiArm::new()
        .joint_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    // The library's Omega at this height is the teacher's first guess, a little low (adaptive
    // oscillators converge from below).
    let prior = client
        .generalize(&v1::GeneralizeRequest {
            task: TASK.into(),
            query: vec![HEIGHT],
            request_id: "tour-drum-prior".into(),
            ..Default::default()
        })
        .await
        .map_err(wire)?
        .omega;
    let start = v1::CoachStart {
        task: TASK.into(),
        robot: "humanoid".into(),
        query: vec![HEIGHT],
        teacher_dofs: names.clone(),
        joints: names,
        options: Some(v1::CoachOptions {
            initial_omega: 0.97 * prior,
            ..Default::default()
        }),
        ..Default::default()
    };
    let _ = client.coach_abort(SESSION).await;
    client.coach_start(SESSION, &start).await.map_err(wire)?;
    let (_sub, mut statuses) = crate::coach::statuses(session, SESSION).await?;
    let mut teacher = Teacher::new(session, SESSION).await?;
    anyhow::ensure!(
        teacher.wait_for_coach(Duration::from_secs(5)).await,
        "no coach subscribes to the teacher key"
    );
    let started = tokio::time::Instant::now();
    let n = (TEACH_SECONDS / h) as usize;
    for j in 0..n {
        let t = j as f64 * h;
        tokio::time::sleep_until(started + Duration::from_secs_f64(t / SCALE)).await;
        teacher.send(t, tr.position(j % per)).await?;
    }
    let mut usable_at = f64::NAN;
    let mut delays = Vec::new();
    while let Ok(s) = statuses.try_recv() {
        if usable_at.is_nan() && s.state == v1::CoachState::Usable as i32 {
            usable_at = s.time;
        }
        if s.delay_ms_mean > 0.0 {
            delays.push(s.delay_ms_mean);
        }
    }
    let (status, ack) = client.coach_stop(SESSION).await.map_err(wire)?;
    let ack = ack.context("stop stored nothing")?;
    // The generalizer rebuilds the task's model in the background: wait for its version.
    let deadline = Instant::now() + Duration::from_secs(20);
    let policy = loop {
        let p = client
            .generalize(&v1::GeneralizeRequest {
                task: TASK.into(),
                query: vec![HEIGHT],
                request_id: "tour-drum-coached".into(),
                ..Default::default()
            })
            .await
            .map_err(wire)?;
        let version = p.provenance.as_ref().map_or(0, |v| v.library_version);
        if version >= ack.version || Instant::now() > deadline {
            break p;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    let id = ack.ids.first().cloned().unwrap_or_default();
    let used = policy.provenance.map(|p| p.used).unwrap_or_default();
    let weight = used.iter().find(|u| u.id == id).map_or(0.0, |u| u.weight);
    let other_weight = used
        .iter()
        .filter(|u| u.id != id)
        .map(|u| u.weight)
        .fold(0.0, f64::max);
    Ok(CoachingRow {
        height: HEIGHT,
        omega: status.omega,
        true_omega: timing.omega,
        usable_at,
        policies: status.policies,
        examples_before,
        examples_after: examples(client.tasks().await.map_err(wire)?),
        version: ack.version,
        weight,
        other_weight,
        delay_ms: delays.iter().sum::<f64>() / delays.len().max(1) as f64,
    })
}
