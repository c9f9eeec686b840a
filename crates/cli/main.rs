//! `dmplab`: the one binary. Each subcommand is a thin shell over a library crate.

use anyhow::Result;
use clap::{Parser, Subcommand};

mod client;
mod repro;
mod robots_demo;
mod rollout;
mod seed;
mod serve;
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
    /// Reproduce a simulated study of Section III: its table with the paper's numbers beside
    /// ours, and its figures.
    Repro(repro::ReproArgs),
    /// Run every service in one process on embedded defaults, seed the example libraries, send
    /// demo queries and show what was executed; then keep serving until Ctrl-C.
    Up(up::UpArgs),
    /// Run the library service (demonstrations in an embedded database).
    Library(serve::LibraryArgs),
    /// Run a generalizer (stateless; answers queries with DMPs).
    Generalizer(serve::GeneralizerArgs),
    /// Run a robot agent: executes the DMPs sent to its trajectory key on a simulated robot and
    /// publishes feedback and reports.
    Agent(serve::AgentArgs),
    /// Store the seed libraries (simulated studies and robot teaching) the library lacks.
    Seed(robots_demo::SeedArgs),
    /// Run the robot demo against running services and agents; fails unless all complete.
    RobotsDemo(robots_demo::RobotsDemoArgs),
    /// Import demonstration files (CSV or JSON) into a task, atomically.
    Import(client::ImportArgs),
    /// List the library's tasks.
    Tasks(client::TasksArgs),
    /// Ask for the DMP of a query point.
    Query(client::QueryArgs),
}

fn main() -> Result<()> {
    let command = Cli::parse().command;
    match command {
        Command::Repro(args) => repro::run(args),
        Command::Rollout(args) => rollout::run(args),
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
                        Command::Seed(a) => robots_demo::seed(a).await,
                        Command::RobotsDemo(a) => robots_demo::robots_demo(a).await,
                        Command::Import(a) => client::import(a).await,
                        Command::Tasks(a) => client::tasks(a).await,
                        Command::Query(a) => client::query(a).await,
                        Command::Repro(_) | Command::Rollout(_) => {
                            unreachable!("handled above")
                        }
                    }
                })
        }
    }
}

/// Logs to stderr; `RUST_LOG` overrides (default: dmplab at info, Zenoh at warn).
fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        tracing_subscriber::EnvFilter::new(
            "warn,dmplab_library=info,dmplab_generalizer=info,dmplab_agents=info",
        )
    });
    use std::io::IsTerminal;
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
}
