//! `dmplab library` and `dmplab generalizer`: one service per process, for multi-machine labs.

use anyhow::{Context, Result};
use clap::Args;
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
}

pub async fn agent(args: AgentArgs) -> Result<()> {
    let kind = dmplab_agents::RobotKind::from_name(&args.robot)
        .with_context(|| format!("unknown robot {}", args.robot))?;
    let id = args.id.unwrap_or_else(|| kind.name().to_string());
    let session = open(&args.session).await?;
    let config = dmplab_agents::AgentConfig {
        limits: args.limits,
        ..dmplab_agents::AgentConfig::new(kind, &id)
    };
    let agent = dmplab_agents::serve(session.clone(), config).await?;
    eprintln!(
        "{} agent {id} listening on dmplab/robots/{id}/trajectory (Ctrl-C stops)",
        kind.name()
    );
    wait_for_ctrl_c().await?;
    agent.stop();
    session.close().await.map_err(|e| anyhow::anyhow!("{e}"))
}
