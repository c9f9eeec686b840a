//! `dmplab tour`: the tours of `dmplab-client` against running services and agents, their rows
//! printed; `dmplab up` runs the same after it started everything.

use anyhow::Result;
use clap::{Args, ValueEnum};
use dmplab_client::Client;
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
