//! `dmplab up`: the whole system in one process on embedded defaults. A Zenoh peer listening on
//! tcp/127.0.0.1:7447 unless `-l` says otherwise (so outside clients can connect), the library
//! on a local data directory, the generalizer, the coach and the three robot agents (arm, hoap,
//! humanoid); seed libraries on first start; the tour (`dmplab tour`) over Zenoh and one
//! coaching episode, their results shown; then it keeps serving until Ctrl-C.
//!
//! With `--physics mujoco` the robots are the MuJoCo lab's (`crate::physics`): the simulator
//! starts as a child process, the agents drive it on the `ros2` backend in lockstep, and the
//! robot tour is the physics tour (`dmplab_client::tour::physics`) with its table measured in
//! physics; the coaching episode does not run (see `print_no_coaching`).

use crate::physics::{self, PhysicsArgs, SimCommand, Simulator};
use crate::serve::{agent_config, default_data_dir, default_instance, wait_for_ctrl_c};
use crate::tasks::print_seeded;
use crate::tour::{self, Part};
use anyhow::{Context, Result};
use clap::Args;
use dmplab_agents::ValidationBounds;
use dmplab_client::{Client, seed};
use dmplab_common::{Limits, SessionArgs, session};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// Where `dmplab up` listens without `-l`.
const DEFAULT_LISTEN: &str = "tcp/127.0.0.1:7447";

#[derive(Args)]
pub struct UpArgs {
    #[command(flatten)]
    pub session: SessionArgs,
    /// Where the demonstration database lives.
    #[arg(long, value_name = "DIR", default_value_os_t = default_data_dir())]
    pub data: PathBuf,
    /// Run the tour, print the results and exit (for scripts and CI). The old spelling
    /// `--exit-after-demo` still works.
    #[arg(long, alias = "exit-after-demo")]
    pub exit_after_tour: bool,
    /// Size limits of every service.
    #[command(flatten)]
    pub limits: Limits,
    /// Bounds on validating a received policy, the same for the three robot agents.
    #[command(flatten)]
    pub validation: ValidationBounds,
    #[command(flatten)]
    pub physics: PhysicsArgs,
}

pub async fn run(mut args: UpArgs) -> Result<()> {
    let started = Instant::now();
    // Before anything starts: a missing simulator fails at once.
    let sim = args.physics.sim_command()?;
    let agent_configs = dmplab_agents::RobotKind::ALL
        .into_iter()
        .map(|kind| agent_config(kind, kind.name(), &args.limits, &args.validation))
        .collect::<Result<Vec<_>>>()?;
    if args.session.listen.is_empty() {
        args.session.listen.push(DEFAULT_LISTEN.into());
    }
    if args.session.mode.is_none() {
        args.session.mode = Some("peer".into());
    }
    // One process on one machine: peers reach it through --connect or the listen endpoint.
    args.session.no_multicast_scouting = true;
    let mut config = args.session.to_config()?;
    config
        .insert_json5("scouting/delay", "0")
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    // Zenoh 1.10 tells a session's listening locators only through an unstable API, and leaves
    // loopback ones out: the configuration is what it listens on.
    let listening = session::listen_endpoints(&config);
    let store = Arc::new(
        dmplab_library::Store::open(&args.data)
            .with_context(|| format!("opening the library at {}", args.data.display()))?
            .with_limits(args.limits.clone()),
    );
    let session = zenoh::open(config)
        .await
        .map_err(|e| anyhow::anyhow!("opening the Zenoh session: {e}"))?;
    let _library =
        dmplab_library::serve(session.clone(), store, &default_instance("library")).await?;
    let _generalizer = dmplab_generalizer::serve_with_limits(
        session.clone(),
        &default_instance("generalizer"),
        args.limits.clone(),
    )
    .await?;
    let _coach = dmplab_coach::serve(
        session.clone(),
        dmplab_coach::CoachConfig {
            instance: default_instance("coach"),
            limits: args.limits.clone(),
        },
    )
    .await?;
    if let Some(sim) = sim {
        let result = run_physics(&args, &session, &listening, sim, started).await;
        drop((_library, _generalizer, _coach));
        session.close().await.map_err(|e| anyhow::anyhow!("{e}"))?;
        return result;
    }
    let mut agents = Vec::new();
    for config in agent_configs {
        agents.push(dmplab_agents::serve(session.clone(), config).await?);
    }
    eprintln!(
        "dmplab up: Zenoh peer listening on {}, library at {}",
        listening.join(", "),
        args.data.display()
    );

    let client = Client::new(session.clone());
    let started = Instant::now();
    let seeded = seed::seed_missing(&client).await?;
    print_seeded(&seeded);
    if !seeded.is_empty() {
        eprintln!(
            "seeded {} task(s) in {:.1} s",
            seeded.len(),
            started.elapsed().as_secs_f64()
        );
    }
    tour::run(&session, &client, Part::All).await?;
    tour::print_coaching(&dmplab_client::tour::coaching::run(&session, &client).await?);

    if !args.exit_after_tour {
        match listening.first().map(|e| connect_to(e)) {
            Some(e) => eprintln!(
                "serving; try `dmplab tasks -e {e}` or `dmplab query reaching 0.35 -0.05 -e {e}` (Ctrl-C stops)"
            ),
            None => eprintln!("serving (Ctrl-C stops)"),
        }
        wait_for_ctrl_c().await?;
    }
    for agent in agents {
        agent.stop();
    }
    drop((_library, _generalizer, _coach));
    session.close().await.map_err(|e| anyhow::anyhow!("{e}"))
}

/// `dmplab up --physics`: the simulator started on the scenes in `<data>/physics` (while the
/// libraries are seeded), the agents on it, the paper's queries and the physics tour, its
/// table; then serving until Ctrl-C unless `--exit-after-demo`. The simulator is watched
/// throughout and killed on every way out (its [`Simulator`] dropped).
async fn run_physics(
    args: &UpArgs,
    session: &zenoh::Session,
    listening: &[String],
    sim: SimCommand,
    started: Instant,
) -> Result<()> {
    let dir = args.data.join("physics");
    physics::write_scenes(&dir)?;
    let connect = listening
        .first()
        .map(|e| connect_to(e))
        .context("dmplab up listens on no endpoint the simulator could connect to")?;
    let mut simulator = Simulator::spawn(&sim, &dir, &connect)?;
    eprintln!(
        "dmplab up: Zenoh peer listening on {}, library at {}; MuJoCo lab `{}` starting on the scenes in {} (log {})",
        listening.join(", "),
        args.data.display(),
        sim.text,
        dir.display(),
        simulator.log().display()
    );
    let client = Client::new(session.clone());
    let seeding = async {
        let seeded = seed::seed_missing(&client).await?;
        print_seeded(&seeded);
        anyhow::Ok(())
    };
    let ready = async {
        let timeout = args.physics.sim_timeout;
        simulator
            .wait_ready(timeout)
            .await
            .map_err(anyhow::Error::from)
    };
    tokio::select! {
        r = async { tokio::try_join!(seeding, ready) } => { r?; }
        r = physics::interrupted() => { r?; anyhow::bail!("interrupted"); }
    }
    let demo = async {
        let agents = physics::serve_agents(session, &dir, &args.limits, &args.validation).await?;
        let demo_started = Instant::now();
        let mut worlds =
            tokio::task::block_in_place(|| dmplab_client::tour::physics::Worlds::open(session))?;
        let result = async {
            tour::run(session, &client, Part::Queries).await?;
            let rows = dmplab_client::tour::physics::run(session, &client, &mut worlds).await?;
            tour::print_physics(&rows);
            tour::print_no_coaching();
            let clocks = worlds.clocks(std::time::Duration::from_secs(5)).await?;
            tour::print_real_time_factor(&clocks, started.elapsed(), demo_started.elapsed());
            dmplab_client::tour::physics::check(&rows)
        }
        .await;
        anyhow::Ok((agents, worlds, result))
    };
    let (agents, _worlds, result) = tokio::select! {
        r = demo => r?,
        e = simulator.died() => return Err(e.into()),
        r = physics::interrupted() => { r?; anyhow::bail!("interrupted"); }
    };
    let result = match result {
        Ok(()) if !args.exit_after_tour => {
            eprintln!("serving on the MuJoCo lab; try `dmplab tasks -e {connect}` (Ctrl-C stops)");
            tokio::select! {
                e = simulator.died() => Err(e.into()),
                r = physics::interrupted() => r,
            }
        }
        r => r,
    };
    for agent in agents {
        agent.stop();
    }
    drop(simulator);
    result
}

/// The endpoint a client on this machine connects to for a listen endpoint: an unspecified
/// address (listening on every interface) is reached on loopback.
fn connect_to(listen: &str) -> String {
    listen
        .replacen("/0.0.0.0:", "/127.0.0.1:", 1)
        .replacen("/[::]:", "/[::1]:", 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clients_connect_to_a_wildcard_listener_on_loopback() {
        assert_eq!(connect_to("tcp/127.0.0.1:17547"), "tcp/127.0.0.1:17547");
        assert_eq!(connect_to("tcp/0.0.0.0:7447"), "tcp/127.0.0.1:7447");
        assert_eq!(connect_to("tcp/[::]:7447"), "tcp/[::1]:7447");
        assert_eq!(connect_to("tcp/192.0.2.10:7447"), "tcp/192.0.2.10:7447");
    }

    /// `dmplab up` takes the agents' validation flags (one set for the three agents).
    #[test]
    fn up_takes_the_validation_flags() {
        use clap::Parser;
        #[derive(Parser)]
        struct Cli {
            #[command(flatten)]
            up: UpArgs,
        }
        let cli = Cli::try_parse_from(["up", "--max-omega", "50", "--max-ticks", "1000"]).unwrap();
        assert_eq!(cli.up.validation.max_omega, 50.0);
        assert_eq!(cli.up.validation.max_ticks, 1000);
        let e = Cli::try_parse_from(["up", "--max-ticks", "0"])
            .err()
            .expect("0 ticks");
        assert_eq!(e.kind(), clap::error::ErrorKind::ValueValidation, "{e}");
    }
}
