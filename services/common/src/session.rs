//! Zenoh session flags shared by every `dmplab` service subcommand, named as in zenoh's own
//! examples (`-m/--mode`, `-e/--connect`, `-l/--listen`, `-c/--config`,
//! `--no-multicast-scouting`) so a Zenoh user feels at home.

use anyhow::{Context, Result};
use std::path::PathBuf;

/// Session flags.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct SessionArgs {
    /// Zenoh session mode: peer, client or router.
    #[arg(short = 'm', long, value_parser = ["peer", "client", "router"])]
    pub mode: Option<String>,
    /// Endpoints to connect to, e.g. tcp/192.0.2.10:7447 (repeatable).
    #[arg(short = 'e', long = "connect", value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Endpoints to listen on, e.g. tcp/0.0.0.0:7447 (repeatable).
    #[arg(short = 'l', long = "listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// A Zenoh configuration file (JSON5); the flags above override it.
    #[arg(short = 'c', long = "config", value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Disable multicast scouting (peers then find each other only through --connect).
    #[arg(long)]
    pub no_multicast_scouting: bool,
}

impl SessionArgs {
    /// The Zenoh configuration these flags describe.
    pub fn to_config(&self) -> Result<zenoh::Config> {
        let mut config = match &self.config {
            Some(path) => zenoh::Config::from_file(path)
                .map_err(|e| anyhow::anyhow!("{e}"))
                .with_context(|| format!("reading Zenoh config {}", path.display()))?,
            None => zenoh::Config::default(),
        };
        if let Some(mode) = &self.mode {
            insert(&mut config, "mode", &json(mode))?;
        }
        if !self.connect.is_empty() {
            insert(&mut config, "connect/endpoints", &json(&self.connect))?;
        }
        if !self.listen.is_empty() {
            insert(&mut config, "listen/endpoints", &json(&self.listen))?;
        }
        if self.no_multicast_scouting {
            insert(&mut config, "scouting/multicast/enabled", "false")?;
        }
        Ok(config)
    }
}

/// A peer on loopback for tests and single-machine use: explicit endpoints, multicast scouting
/// off and no scouting delay (otherwise about 40 % of opens wait 500 ms).
pub fn loopback_peer(listen: &[String], connect: &[String]) -> Result<zenoh::Config> {
    let mut config = zenoh::Config::default();
    insert(&mut config, "mode", "\"peer\"")?;
    insert(&mut config, "listen/endpoints", &json(&listen))?;
    insert(&mut config, "connect/endpoints", &json(&connect))?;
    insert(&mut config, "scouting/multicast/enabled", "false")?;
    insert(&mut config, "scouting/delay", "0")?;
    Ok(config)
}

/// The endpoints `config` listens on (`listen/endpoints`; when it lists them per mode, those of
/// its mode, peer by default), e.g. to tell users where to connect.
pub fn listen_endpoints(config: &zenoh::Config) -> Vec<String> {
    use serde_json::Value;
    let get = |key: &str| {
        config
            .get_json(key)
            .ok()
            .and_then(|j| serde_json::from_str::<Value>(&j).ok())
    };
    let mode = get("mode")
        .and_then(|m| m.as_str().map(str::to_string))
        .unwrap_or_else(|| "peer".into());
    let list = match get("listen/endpoints") {
        Some(Value::Object(per_mode)) => per_mode.get(&mode).cloned(),
        other => other,
    };
    match list {
        Some(Value::Array(items)) => items
            .iter()
            .filter_map(|v| v.as_str().map(str::to_string))
            .collect(),
        _ => Vec::new(),
    }
}

fn json<T: serde::Serialize + ?Sized>(value: &T) -> String {
    serde_json::to_string(value).unwrap_or_default()
}

fn insert(config: &mut zenoh::Config, key: &str, value: &str) -> Result<()> {
    config
        .insert_json5(key, value)
        .map_err(|e| anyhow::anyhow!("invalid Zenoh setting {key} = {value}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_become_config() {
        let args = SessionArgs {
            mode: Some("client".into()),
            connect: vec!["tcp/127.0.0.1:7447".into()],
            listen: vec![],
            config: None,
            no_multicast_scouting: true,
        };
        let c = args.to_config().unwrap();
        assert_eq!(c.get_json("mode").unwrap(), "\"client\"");
        assert!(
            c.get_json("connect/endpoints")
                .unwrap()
                .contains("tcp/127.0.0.1:7447")
        );
        assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "false");
    }

    #[test]
    fn listen_endpoints_are_the_flags_or_the_list_of_the_mode() {
        let args = SessionArgs {
            listen: vec!["tcp/127.0.0.1:17547".into(), "tcp/[::1]:17548".into()],
            ..SessionArgs::default()
        };
        assert_eq!(
            listen_endpoints(&args.to_config().unwrap()),
            ["tcp/127.0.0.1:17547", "tcp/[::1]:17548"]
        );
        // Per-mode lists: the one of the session's mode.
        let mut config = zenoh::Config::default();
        insert(
            &mut config,
            "listen/endpoints",
            r#"{ router: ["tcp/[::]:7447"], peer: ["tcp/[::]:0"], client: [] }"#,
        )
        .unwrap();
        assert_eq!(listen_endpoints(&config), ["tcp/[::]:0"]);
        insert(&mut config, "mode", "\"router\"").unwrap();
        assert_eq!(listen_endpoints(&config), ["tcp/[::]:7447"]);
    }
}
