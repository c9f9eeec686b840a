//! `dmplab tour`: the tours of `dmplab-client` against running services and agents, their rows
//! printed; `dmplab up` runs the same after it started everything.

use anyhow::Result;
use clap::{Args, ValueEnum};
use dmplab_client::Client;
use dmplab_client::tour::physics::{Measured, PhysicsRow};
use dmplab_client::tour::{self, queries::QueryRow, robots::RobotRow};
use dmplab_common::SessionArgs;

/// Which tours to run.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// Both, the queries first.
    All,
    /// The paper's studies (tasks reaching, throwing, figure8), executed here on the simulated
    /// 2R arm.
    Queries,
    /// The robot tasks, executed by the agents arm, hoap and humanoid.
    Robots,
}

/// `dmplab tour`: exits non-zero unless every query is answered and every robot completes its
/// executions.
#[derive(Args)]
pub struct TourArgs {
    #[command(flatten)]
    pub session: SessionArgs,
    /// Which tour to run.
    #[arg(long, value_enum, default_value_t = Part::All)]
    pub part: Part,
}

pub async fn tour(args: TourArgs) -> Result<()> {
    let session = crate::serve::open(&args.session).await?;
    let result = run(&session, &Client::new(session.clone()), args.part).await;
    session.close().await.map_err(|e| anyhow::anyhow!("{e}"))?;
    result
}

/// Runs `part` of the tour on `session`, printing each tour's rows when it is done.
pub async fn run(session: &zenoh::Session, client: &Client, part: Part) -> Result<()> {
    if part != Part::Robots {
        print_queries(&tour::queries::run(client).await?);
    }
    if part != Part::Queries {
        let rows = tour::robots::run(session, client).await?;
        print_robots(&rows);
        tour::robots::check_completed(&rows)?;
    }
    Ok(())
}

fn print_queries(rows: &[QueryRow]) {
    println!();
    println!(
        "{:<9} {:<24} {:>8} {:>11}  paper studies, executed in-process on the simulated 2R arm",
        "task", "query", "examples", "answer (ms)"
    );
    for r in rows {
        println!(
            "{:<9} {:<24} {:>8} {:>11.2}  {}",
            r.task, r.query, r.examples, r.answer_ms, r.outcome
        );
    }
    println!();
}

fn print_robots(rows: &[RobotRow]) {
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

/// The coaching episode of `dmplab up` (`dmplab_client::tour::coaching`).
pub fn print_coaching(r: &dmplab_client::tour::coaching::CoachingRow) {
    println!(
        "coaching: a simulated teacher drums at a new cymbal height {:.3} m, streamed 4x faster than real time, the humanoid executing the estimate",
        r.height
    );
    println!(
        "  Omega {:.4} rad/s learnt (teacher {:.4}, {:+.3} %), usable after {:.1} s of teaching, {} policies streamed, {:.2} ms mean delay sample -> policy",
        r.omega,
        r.true_omega,
        100.0 * (r.omega / r.true_omega - 1.0),
        r.usable_at,
        r.policies,
        r.delay_ms
    );
    println!(
        "  stored the last 5 periods: humanoid-drum {} -> {} examples (version {}); a query at {:.3} m weighs the coached example {:.3} (next largest {:.3})",
        r.examples_before, r.examples_after, r.version, r.height, r.weight, r.other_weight
    );
    println!();
}

/// The demo table of `dmplab up --physics mujoco`: every figure from what the world measured
/// (the reports' `tracking` and `measured_*` fields). tests/physics/test_up_physics.py parses
/// these rows: keep the measured column's wording in step with it.
pub fn print_physics(rows: &[PhysicsRow]) {
    println!(
        "{:<8} {:<14} {:<26} {:<9} {:>17}  measured in MuJoCo (dmplab-sim, lockstep)",
        "robot", "task", "query", "status", "tracking rms/max"
    );
    for r in rows {
        let tracking = r.tracking.as_ref().map_or("-".to_string(), |t| {
            format!("{:.2}/{:.2} mrad", t.rms * 1e3, t.worst * 1e3)
        });
        let measured = match &r.measured {
            Measured::Reach { cartesian_error } => {
                format!("hand {:.2} mm from the target", cartesian_error * 1e3)
            }
            Measured::Throw { landing, miss } => format!(
                "ball landed at ({:.3}, {:.3}, {:.3}) m, miss {:.2} cm at the target's height",
                landing[0],
                landing[1],
                landing[2],
                miss * 100.0
            ),
            Measured::Strikes {
                count,
                worst,
                mean,
                cymbal_height,
            } => format!(
                "{count} strikes, worst {:.3} mm (mean {:.3} mm) from the cymbal height {cymbal_height:.4} m",
                worst * 1e3,
                mean * 1e3
            ),
            Measured::Object {
                hand_distance,
                moved,
            } => format!(
                "hand {:.2} mm from the moved object (object {:.2} mm from where it was moved)",
                hand_distance * 1e3,
                moved * 1e3
            ),
            Measured::Missing(what) => format!("no {what} in the report"),
        };
        println!(
            "{:<8} {:<14} {:<26} {:<9} {:>17}  {measured}",
            r.robot, r.task, r.query, r.status, tracking
        );
    }
    println!();
}

/// Why `dmplab up --physics` runs no coaching episode.
pub fn print_no_coaching() {
    println!(
        "coaching: not run on physics (the simulated teacher streams in wall time, 4x faster than real time, while a lockstep world's time follows the agent; run `dmplab up` without --physics for the episode)"
    );
    println!();
}

/// Simulated seconds (the sum of the worlds' clocks, each from 0, its settling included) over
/// wall seconds: since `dmplab up` started (`total`) and since the agents were up (`demo`).
pub fn print_real_time_factor(
    clocks: &[(&'static str, f64)],
    total: std::time::Duration,
    demo: std::time::Duration,
) {
    let simulated: f64 = clocks.iter().map(|(_, t)| t).sum();
    let each: Vec<String> = clocks
        .iter()
        .map(|(w, t)| format!("{w} {t:.3} s"))
        .collect();
    println!(
        "real-time factor: {simulated:.3} simulated s ({}) in {:.3} wall s since dmplab up started: {:.3} (tours alone: {:.3} wall s, {:.3})",
        each.join(", "),
        total.as_secs_f64(),
        simulated / total.as_secs_f64(),
        demo.as_secs_f64(),
        simulated / demo.as_secs_f64()
    );
}
