//! `dmplab library` and `dmplab generalizer`: one service per process, for multi-machine labs.

use anyhow::{Context, Result};
use clap::Args;
use dmplab_agents::{AgentConfig, RobotKind, ValidationBounds};
use dmplab_common::{Limits, SessionArgs};
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Args)]
pub struct LibraryArgs {
    #[command(flatten)]
    pub session: SessionArgs,
    /// Where the demonstration database lives.
    #[arg(long, value_name = "DIR", default_value_os_t = default_data_dir())]
    pub data: PathBuf,
    /// Instance name of the liveliness token dmplab/alive/library/<instance>.
    #[arg(long, default_value_t = default_instance("library"))]
    pub instance: String,
    #[command(flatten)]
    pub limits: Limits,
}

#[derive(Args)]
pub struct GeneralizerArgs {
    #[command(flatten)]
    pub session: SessionArgs,
    /// Instance name of the liveliness token dmplab/alive/generalizer/<instance>.
    #[arg(long, default_value_t = default_instance("generalizer"))]
    pub instance: String,
    #[command(flatten)]
    pub limits: Limits,
}

/// `$XDG_DATA_HOME/dmplab`, else `~/.local/share/dmplab`, else `./dmplab-data`.
pub fn default_data_dir() -> PathBuf {
    if let Some(x) = std::env::var_os("XDG_DATA_HOME").filter(|v| !v.is_empty()) {
        return PathBuf::from(x).join("dmplab");
    }
    if let Some(h) = std::env::var_os("HOME").filter(|v| !v.is_empty()) {
        return PathBuf::from(h).join(".local/share/dmplab");
    }
    PathBuf::from("dmplab-data")
}

/// `<service>-<host>-<pid>`: unique per process on a lab network.
pub fn default_instance(service: &str) -> String {
    let host = std::fs::read_to_string("/etc/hostname")
        .ok()
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "host".into());
    let host: String = host
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '-'
            }
        })
        .collect();
    format!("{service}-{host}-{}", std::process::id())
}

pub async fn open(session: &SessionArgs) -> Result<zenoh::Session> {
    let config = session.to_config()?;
    zenoh::open(config)
        .await
        .map_err(|e| anyhow::anyhow!("opening the Zenoh session: {e}"))
}

pub async fn wait_for_ctrl_c() -> Result<()> {
    tokio::signal::ctrl_c().await.context("waiting for Ctrl-C")
}

pub async fn library(args: LibraryArgs) -> Result<()> {
    let store = Arc::new(
        dmplab_library::Store::open(&args.data)
            .with_context(|| format!("opening the library at {}", args.data.display()))?
            .with_limits(args.limits),
    );
    let session = open(&args.session).await?;
    let _service = dmplab_library::serve(session.clone(), store, &args.instance).await?;
    eprintln!(
        "library serving {} as {} (Ctrl-C stops)",
        args.data.display(),
        args.instance
    );
    wait_for_ctrl_c().await?;
    drop(_service);
    session.close().await.map_err(|e| anyhow::anyhow!("{e}"))
}

pub async fn generalizer(args: GeneralizerArgs) -> Result<()> {
    let session = open(&args.session).await?;
    let _service =
        dmplab_generalizer::serve_with_limits(session.clone(), &args.instance, args.limits).await?;
    eprintln!("generalizer serving as {} (Ctrl-C stops)", args.instance);
    wait_for_ctrl_c().await?;
    drop(_service);
    session.close().await.map_err(|e| anyhow::anyhow!("{e}"))
}

#[derive(Args)]
pub struct AgentArgs {
    #[command(flatten)]
    pub session: SessionArgs,
    /// Which robot to drive (a simulated one: arm = PA-10-like, hoap = HOAP-3-like,
    /// humanoid = CB-i-like).
    #[arg(long, value_parser = ["arm", "hoap", "humanoid"])]
    pub robot: String,
    /// The robot's id: it listens on dmplab/robots/<id>/trajectory (default: the robot kind).
    #[arg(long)]
    pub id: Option<String>,
    #[command(flatten)]
    pub limits: Limits,
    /// Bounds on validating a received policy (tau, omega, ticks, wall time).
    #[command(flatten)]
    pub validation: ValidationBounds,
    /// The robot driver: sim (the simulated robot) or ros2 (a ROS 2 robot running
    /// ros2_control on rmw_zenoh, reached through this session; see docs/ros2.md).
    #[arg(long, value_parser = ["sim", "ros2"], default_value = "sim")]
    pub backend: String,
    /// Where the ROS 2 robot is and how to command it (--backend ros2).
    #[command(flatten)]
    pub ros2: Box<dmplab_agents::ros2::Ros2Args>,
}

/// The configuration of the agent `id` on a `kind` robot with the command line's size limits
/// and validation bounds; refuses bounds that fail [`ValidationBounds::check`] (an omega band
/// upside down), so a bad flag stops the command before it opens a session.
pub fn agent_config(
    kind: RobotKind,
    id: &str,
    limits: &Limits,
    validation: &ValidationBounds,
) -> Result<AgentConfig> {
    validation
        .check()
        .context("the agent's validation bounds (--max-tau, --min-omega, --max-omega, ...)")?;
    let mut config = AgentConfig {
        limits: limits.clone(),
        ..AgentConfig::new(kind, id)
    };
    config.settings.validation = validation.clone();
    Ok(config)
}

pub async fn agent(args: AgentArgs) -> Result<()> {
    let kind = RobotKind::from_name(&args.robot)
        .with_context(|| format!("unknown robot {}", args.robot))?;
    let id = args.id.unwrap_or_else(|| kind.name().to_string());
    let config = agent_config(kind, &id, &args.limits, &args.validation)?;
    let session = open(&args.session).await?;
    let agent = match args.backend.as_str() {
        "ros2" => {
            let backend = ros2_backend(&session, &args.ros2, kind).await?;
            dmplab_agents::serve_with(session.clone(), config, Box::new(backend)).await?
        }
        _ => dmplab_agents::serve(session.clone(), config).await?,
    };
    eprintln!(
        "{} agent {id} listening on dmplab/robots/{id}/trajectory (Ctrl-C stops)",
        kind.name()
    );
    wait_for_ctrl_c().await?;
    agent.stop();
    session.close().await.map_err(|e| anyhow::anyhow!("{e}"))
}

/// Connects to the ROS 2 robot (blocking: it waits for the first joint state).
pub(crate) async fn ros2_backend(
    session: &zenoh::Session,
    args: &dmplab_agents::ros2::Ros2Args,
    kind: RobotKind,
) -> Result<dmplab_agents::ros2::Ros2Backend> {
    use dmplab_agents::ros2::{JointMap, Ros2Backend};
    let path = args
        .joint_map
        .as_ref()
        .context("--backend ros2 needs --joint-map FILE: the controller's joints in its order")?;
    let map = JointMap::read(path)?;
    let (session, args) = (session.clone(), args.clone());
    tokio::task::spawn_blocking(move || Ros2Backend::connect(&session, &args, &map, kind))
        .await?
        .context("connecting to the ROS 2 robot")
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        agent: AgentArgs,
    }

    fn parse(args: &[&str]) -> Result<AgentArgs, clap::Error> {
        Cli::try_parse_from(
            ["agent", "--robot", "hoap"]
                .into_iter()
                .chain(args.iter().copied()),
        )
        .map(|c| c.agent)
    }

    /// `dmplab agent`'s validation flags reach the agent's settings; without them the agent
    /// runs on the default bounds.
    #[test]
    fn agent_validation_flags_fill_the_agent_settings() {
        let args = parse(&["--max-tau", "5", "--max-validations-in-flight", "1"]).unwrap();
        let config = agent_config(RobotKind::Hoap, "h1", &args.limits, &args.validation).unwrap();
        assert_eq!(
            config.settings.validation,
            ValidationBounds {
                max_tau: 5.0,
                max_in_flight: 1,
                ..ValidationBounds::DEFAULT
            }
        );
        assert_eq!(config.id, "h1");
        let args = parse(&[]).unwrap();
        let config = agent_config(RobotKind::Hoap, "h1", &args.limits, &args.validation).unwrap();
        assert_eq!(config.settings, RobotKind::Hoap.settings());
    }

    /// A non-positive bound is a clap error; an omega band upside down is refused by
    /// `agent_config`, before any session is opened.
    #[test]
    fn bad_agent_validation_flags_are_refused() {
        for bad in ["--max-tau=-1", "--validation-timeout=0"] {
            let e = parse(&[bad]).err().expect(bad);
            assert_eq!(e.kind(), clap::error::ErrorKind::ValueValidation, "{e}");
        }
        let args = parse(&["--min-omega", "300"]).unwrap();
        let e = agent_config(RobotKind::Hoap, "h1", &args.limits, &args.validation)
            .expect_err("min_omega 300 above the default max_omega 200");
        assert!(format!("{e:#}").contains("min_omega = 300"), "{e:#}");
    }
}
