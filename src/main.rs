//! `dmplab`: the one binary. Each subcommand is a thin shell over a library crate: it parses its
//! flags, calls the crate, prints what comes back.
//!
//! Modules by verb group: `serve` (`library`, `generalizer`, `agent`: one service per process),
//! `up` (every service in one process), `tasks` (`tasks`, `import`, `seed`), `query`, `tour`,
//! `rollout`, `repro`, `robots` (`robots mjcf|fk`: the models for MuJoCo and other tools), `coach` (`coach start|stop|abort|status`, `coach-service`).

// The doc comments of the argument structs are clap's `--help` text, printed as plain text in a
// terminal: key expressions there are written as users type them (`dmplab/alive/library/<instance>`),
// not as Markdown, so rustdoc must not read their `<...>` placeholders as HTML tags.
#![allow(rustdoc::invalid_html_tags)]

use anyhow::Result;
use clap::{Parser, Subcommand};
use dmplab_proto::v1;

mod coach;
mod physics;
mod query;
mod repro;
mod robots;
mod rollout;
mod serve;
mod tasks;
mod tour;
mod up;

#[derive(Parser)]
#[command(
    name = "dmplab",
    version,
    about = "Teach robots by demonstration and generalize what they learned (Ude et al. 2010)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Integrate a policy (e.g. saved with `dmplab query --json`) and print its rollout.
    Rollout(rollout::RolloutArgs),
    /// The robot models for other tools: MuJoCo models (`mjcf`) and forward kinematics (`fk`).
    Robots(robots::RobotsArgs),
    /// Reproduce a simulated study of Section III: its table with the paper's numbers beside
    /// ours, and its figures.
    Repro(repro::ReproArgs),
    /// Run every service in one process on embedded defaults, seed the example libraries, run
    /// the tour (queries answered and executed) and show the results; then keep serving until
    /// Ctrl-C.
    Up(up::UpArgs),
    /// Run the library service (demonstrations in an embedded database).
    Library(serve::LibraryArgs),
    /// Run a generalizer (stateless; answers queries with DMPs).
    Generalizer(serve::GeneralizerArgs),
    /// Run a robot agent: executes the DMPs sent to its trajectory key on a simulated robot and
    /// publishes feedback and reports.
    Agent(serve::AgentArgs),
    /// Store the seed libraries (simulated studies and robot teaching) the library lacks.
    Seed(tasks::SeedArgs),
    /// Tour running services and agents: queries of the seeded tasks, answered and executed;
    /// fails unless every one completes.
    Tour(tour::TourArgs),
    /// Import demonstration files (CSV or JSON) into a task, atomically.
    Import(tasks::ImportArgs),
    /// List the library's tasks.
    Tasks(tasks::TasksArgs),
    /// Ask for the DMP of a query point.
    Query(query::QueryArgs),
    /// Coaching sessions: the robot learns a periodic movement while a teacher shows it
    /// (start, stop and store, abort, status).
    Coach(coach::CoachArgs),
    /// Run the coaching service (sessions on dmplab/coach/<session>/...).
    CoachService(coach::CoachServiceArgs),
}

fn main() -> Result<()> {
    let command = Cli::parse().command;
    match command {
        Command::Repro(args) => repro::run(args),
        Command::Rollout(args) => rollout::run(args),
        Command::Robots(args) => robots::run(args),
        networked => {
            init_logging();
            tokio::runtime::Builder::new_multi_thread()
                .enable_all()
                .build()?
                .block_on(async move {
                    match networked {
                        Command::Up(a) => up::run(a).await,
                        Command::Library(a) => serve::library(a).await,
                        Command::Generalizer(a) => serve::generalizer(a).await,
                        Command::Agent(a) => serve::agent(a).await,
                        Command::Seed(a) => tasks::seed(a).await,
                        Command::Tour(a) => tour::tour(a).await,
                        Command::Import(a) => tasks::import(a).await,
                        Command::Tasks(a) => tasks::tasks(a).await,
                        Command::Query(a) => query::query(a).await,
                        Command::Coach(a) => coach::coach(a).await,
                        Command::CoachService(a) => coach::coach_service(a).await,
                        Command::Repro(_) | Command::Rollout(_) | Command::Robots(_) => {
                            unreachable!("handled above")
                        }
                    }
                })
        }
    }
}

/// A wire error as a message: its code, the field it names, what it says.
fn wire_error(e: v1::Error) -> anyhow::Error {
    let code = v1::ErrorCode::try_from(e.code)
        .map_or("UNKNOWN".to_string(), |c| c.as_str_name().to_string());
    if e.field.is_empty() {
        anyhow::anyhow!("{code}: {}", e.message)
    } else {
        anyhow::anyhow!("{code} ({}): {}", e.field, e.message)
    }
}

/// Logs to stderr; `RUST_LOG` overrides (default: dmplab at info, Zenoh at warn).
fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        tracing_subscriber::EnvFilter::new(
            "warn,dmplab_library=info,dmplab_generalizer=info,dmplab_agents=info,dmplab_coach=info",
        )
    });
    use std::io::IsTerminal;
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
}
