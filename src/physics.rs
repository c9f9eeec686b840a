//! `dmplab up --physics mujoco`: the demo on the MuJoCo lab (docs/physics.md). The three
//! scenes are written by `dmplab_robots::mjcf` (the code behind `dmplab robots mjcf`) into
//! `<data>/physics/`, the simulator (`dmplab-sim run --lockstep`, the Python package of `sim/`)
//! runs as a child process connected to `dmplab up`'s Zenoh peer, and the three agents run
//! in-process on the `ros2` backend in lockstep on the worlds' clocks, with the options
//! tests/physics gives `dmplab agent`.
//!
//! The child never outlives `dmplab up`: [`Simulator`] kills it when dropped, which every exit
//! path does (an error, Ctrl-C or SIGTERM, the end of the demo), and `dmplab up` watches it
//! while the demo runs, so a simulator that dies ends the demo with an error naming its log.

use crate::serve::{agent_config, ros2_backend};
use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use dmplab_agents::ros2::{Mode, Ros2Args};
use dmplab_agents::{AgentService, RobotKind, ValidationBounds};
use dmplab_common::Limits;
use dmplab_robots::dynamics::Robot;
use dmplab_robots::mjcf::{self, SceneOptions};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// The simulator when neither `--sim-command` nor `DMPLAB_SIM_COMMAND` names one.
pub const DEFAULT_SIM: &str = "dmplab-sim";
/// The one command that installs it (from the dmplab checkout).
pub const INSTALL: &str = "pip install ./sim";
/// The environment variable `--sim-command` falls back to.
pub const SIM_COMMAND_ENV: &str = "DMPLAB_SIM_COMMAND";
/// The line the simulator prints once its worlds run (sim/dmplab_sim/cli.py).
const READY: &str = "dmplab-sim: ";
/// The agents wait this long (wall time) for a world's first joint state and, in lockstep,
/// for each next one (`--ros-state-timeout`, as tests/physics sets it).
const STATE_TIMEOUT: Duration = Duration::from_secs(30);

/// Which physics runs under the robots.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Physics {
    /// The MuJoCo lab of sim/ (`dmplab-sim`, installed with `pip install ./sim`).
    Mujoco,
}

/// `dmplab up`'s physics flags.
#[derive(Args, Debug, Clone)]
pub struct PhysicsArgs {
    /// Run the robots on physics: `mujoco` starts the MuJoCo lab (`dmplab-sim`, see
    /// docs/physics.md) and runs the demo on it, its table measured in physics. Without it the
    /// robots are the ideal simulated ones and no Python is needed.
    #[arg(long, value_enum)]
    pub physics: Option<Physics>,
    /// The simulator's command, split on whitespace (e.g. `python3 -m dmplab_sim.cli`);
    /// `run --lockstep ...` is appended. Default: $DMPLAB_SIM_COMMAND, else `dmplab-sim` on
    /// PATH.
    #[arg(long, value_name = "COMMAND", requires = "physics")]
    pub sim_command: Option<String>,
    /// How long the simulator may take to bring its worlds up (wall seconds).
    #[arg(long, value_name = "SECONDS", default_value = "60", value_parser = seconds,
          requires = "physics")]
    pub sim_timeout: Duration,
}

fn seconds(text: &str) -> Result<Duration, String> {
    match text.parse::<f64>() {
        Ok(s) if s.is_finite() && s > 0.0 => {
            Duration::try_from_secs_f64(s).map_err(|e| format!("{text:?}: {e}"))
        }
        _ => Err(format!("{text:?} is not a positive number of seconds")),
    }
}

/// Why the MuJoCo lab did not come up.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(
        "the MuJoCo simulator is not installed: `{command}` {why}. Install it with `{INSTALL}` \
         (in the dmplab checkout, into a Python >= 3.10 environment whose bin is on PATH), or \
         name it with --sim-command or {SIM_COMMAND_ENV}"
    )]
    NotInstalled { command: String, why: String },
    #[error("starting the simulator `{command}`: {source}")]
    Spawn {
        command: String,
        source: std::io::Error,
    },
    #[error("the simulator `{command}` exited ({status}){when}; its log: {log}")]
    Exited {
        command: String,
        status: std::process::ExitStatus,
        when: &'static str,
        log: PathBuf,
    },
    #[error(
        "the simulator `{command}` did not bring its worlds up within {secs} s (--sim-timeout); its log: {log}"
    )]
    Timeout {
        command: String,
        secs: f64,
        log: PathBuf,
    },
}

/// The simulator's program and leading arguments.
#[derive(Debug, Clone, PartialEq)]
pub struct SimCommand {
    pub program: PathBuf,
    pub args: Vec<String>,
    /// As given, for messages.
    pub text: String,
}

impl PhysicsArgs {
    /// The simulator to run, if `--physics` asks for one: checked before anything starts, so
    /// a missing one fails at once with [`SimError::NotInstalled`].
    pub fn sim_command(&self) -> Result<Option<SimCommand>, SimError> {
        if self.physics.is_none() {
            return Ok(None);
        }
        let text = self
            .sim_command
            .clone()
            .or_else(|| std::env::var(SIM_COMMAND_ENV).ok())
            .filter(|t| !t.trim().is_empty())
            .unwrap_or_else(|| DEFAULT_SIM.into());
        let mut words = text.split_whitespace().map(String::from);
        let first = words.next().unwrap_or_default();
        let program = find_program(&first).map_err(|why| SimError::NotInstalled {
            command: text.clone(),
            why,
        })?;
        Ok(Some(SimCommand {
            program,
            args: words.collect(),
            text,
        }))
    }
}

/// `name` as a path if it has a `/`, else the first executable `name` on PATH.
fn find_program(name: &str) -> Result<PathBuf, String> {
    use std::os::unix::fs::PermissionsExt;
    let executable = |p: &Path| {
        p.metadata()
            .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
    };
    if name.contains('/') {
        let p = PathBuf::from(name);
        return if executable(&p) {
            Ok(p)
        } else {
            Err("is not an executable file".into())
        };
    }
    std::env::var_os("PATH")
        .iter()
        .flat_map(std::env::split_paths)
        .map(|dir| dir.join(name))
        .find(|p| executable(p))
        .ok_or_else(|| "is not on PATH".into())
}

/// Writes the three scenes and joint maps (`<robot>.xml`, `<robot>.joints`) into `dir`; the
/// humanoid's cymbal at the tour's drumming height.
pub fn write_scenes(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for robot in [Robot::Arm, Robot::Hoap, Robot::Humanoid] {
        let options = SceneOptions {
            cymbal_height: dmplab_client::tour::physics::CYMBAL_HEIGHT,
        };
        let xml = dir.join(format!("{}.xml", robot.name()));
        std::fs::write(&xml, mjcf::mjcf(robot, &options))
            .with_context(|| format!("writing {}", xml.display()))?;
        let map = joint_map(dir, robot.name());
        std::fs::write(&map, mjcf::joint_map(robot))
            .with_context(|| format!("writing {}", map.display()))?;
    }
    Ok(())
}

fn joint_map(dir: &Path, robot: &str) -> PathBuf {
    dir.join(format!("{robot}.joints"))
}

/// The simulator child process; killed when dropped.
pub struct Simulator {
    child: Child,
    command: String,
    log: PathBuf,
}

impl Drop for Simulator {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }
}

impl Simulator {
    /// Starts `command run --lockstep --mjcf-dir <dir> -e <connect> --no-multicast-scouting`,
    /// its output in `<dir>/sim.log`.
    pub fn spawn(command: &SimCommand, dir: &Path, connect: &str) -> Result<Self, SimError> {
        let log = dir.join("sim.log");
        let spawn_error = |source| SimError::Spawn {
            command: command.text.clone(),
            source,
        };
        let out = std::fs::File::create(&log).map_err(spawn_error)?;
        let err = out.try_clone().map_err(spawn_error)?;
        let child = Command::new(&command.program)
            .args(&command.args)
            .args(["run", "--lockstep", "--mjcf-dir"])
            .arg(dir)
            .args(["-e", connect, "--no-multicast-scouting"])
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err)
            .spawn()
            .map_err(spawn_error)?;
        Ok(Self {
            child,
            command: command.text.clone(),
            log,
        })
    }

    /// Where its output goes.
    pub fn log(&self) -> &Path {
        &self.log
    }

    fn exited(&mut self, when: &'static str) -> Option<SimError> {
        match self.child.try_wait() {
            Ok(Some(status)) => Some(SimError::Exited {
                command: self.command.clone(),
                status,
                when,
                log: self.log.clone(),
            }),
            _ => None,
        }
    }

    /// Waits until the simulator says its worlds run, at most `timeout`.
    pub async fn wait_ready(&mut self, timeout: Duration) -> Result<(), SimError> {
        let deadline = tokio::time::Instant::now() + timeout;
        loop {
            if let Some(e) = self.exited(" before its worlds came up") {
                return Err(e);
            }
            let text = std::fs::read_to_string(&self.log).unwrap_or_default();
            if text.lines().any(|l| l.starts_with(READY)) {
                return Ok(());
            }
            if tokio::time::Instant::now() >= deadline {
                return Err(SimError::Timeout {
                    command: self.command.clone(),
                    secs: timeout.as_secs_f64(),
                    log: self.log.clone(),
                });
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    /// Resolves when the simulator exits (it should not while `dmplab up` runs).
    pub async fn died(&mut self) -> SimError {
        loop {
            if let Some(e) = self.exited(" while the demo ran") {
                return e;
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }
}

/// The `--backend ros2` options of an agent on `robot`'s world: lockstep on the world's
/// clock (`--ros-lockstep --ros-clock-topic clock --ros-namespace /<robot> --joint-map FILE
/// --ros-state-timeout 30`, what tests/physics passes).
pub fn ros2_args(robot: &str, dir: &Path) -> Ros2Args {
    Ros2Args {
        joint_map: Some(joint_map(dir, robot)),
        clock_topic: Some("clock".into()),
        lockstep: true,
        state_timeout: STATE_TIMEOUT,
        ..Ros2Args::new(&format!("/{robot}"), Mode::Stream)
    }
}

/// The three agents on the worlds of `dir`'s scenes, connected in parallel (each waits for its
/// world's first joint state).
pub async fn serve_agents(
    session: &zenoh::Session,
    dir: &Path,
    limits: &Limits,
    validation: &ValidationBounds,
) -> Result<Vec<AgentService>> {
    let connect = |kind: RobotKind| {
        let args = ros2_args(kind.name(), dir);
        async move {
            ros2_backend(session, &args, kind)
                .await
                .with_context(|| format!("the {} agent", kind.name()))
        }
    };
    let (arm, hoap, humanoid) = tokio::try_join!(
        connect(RobotKind::Arm),
        connect(RobotKind::Hoap),
        connect(RobotKind::Humanoid)
    )?;
    let mut agents = Vec::new();
    for (kind, backend) in [
        (RobotKind::Arm, arm),
        (RobotKind::Hoap, hoap),
        (RobotKind::Humanoid, humanoid),
    ] {
        let config = agent_config(kind, kind.name(), limits, validation)?;
        agents.push(dmplab_agents::serve_with(session.clone(), config, Box::new(backend)).await?);
    }
    Ok(agents)
}

/// Resolves on Ctrl-C or SIGTERM, so the caller's error path (and the simulator's drop) runs.
pub async fn interrupted() -> Result<()> {
    let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        .context("installing the SIGTERM handler")?;
    tokio::select! {
        r = tokio::signal::ctrl_c() => r.context("waiting for Ctrl-C")?,
        _ = term.recv() => {}
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(command: Option<&str>) -> PhysicsArgs {
        PhysicsArgs {
            physics: Some(Physics::Mujoco),
            sim_command: command.map(String::from),
            sim_timeout: Duration::from_secs(1),
        }
    }

    /// No `--physics`, no simulator looked for.
    #[test]
    fn without_physics_no_simulator_is_needed() {
        let none = PhysicsArgs {
            physics: None,
            ..args(Some("/nonexistent"))
        };
        assert_eq!(none.sim_command().unwrap(), None);
    }

    /// A simulator that is not there is the typed error with the install command.
    #[test]
    fn a_missing_simulator_names_the_install_command() {
        for missing in ["/nonexistent/dmplab-sim", "no-such-dmplab-sim-on-path"] {
            let e = args(Some(missing)).sim_command().unwrap_err();
            assert!(matches!(e, SimError::NotInstalled { .. }), "{e}");
            assert!(e.to_string().contains(INSTALL), "{e}");
        }
    }

    /// The command is split on whitespace; the program is found on PATH.
    #[test]
    fn the_sim_command_splits_into_program_and_arguments() {
        let c = args(Some("sh -m dmplab_sim.cli"))
            .sim_command()
            .unwrap()
            .unwrap();
        assert!(
            c.program.ends_with("sh") && c.program.is_absolute(),
            "{c:?}"
        );
        assert_eq!(c.args, ["-m", "dmplab_sim.cli"]);
    }

    /// The simulator's flags mean nothing without `--physics`: refused, not ignored.
    #[test]
    fn the_sim_flags_need_physics() {
        use clap::Parser;
        #[derive(Parser)]
        struct Cli {
            #[command(flatten)]
            physics: PhysicsArgs,
        }
        for flags in [["--sim-command", "dmplab-sim"], ["--sim-timeout", "5"]] {
            let e = Cli::try_parse_from(["up", flags[0], flags[1]])
                .err()
                .expect("refused");
            assert_eq!(
                e.kind(),
                clap::error::ErrorKind::MissingRequiredArgument,
                "{e}"
            );
            let ok = Cli::try_parse_from(["up", "--physics", "mujoco", flags[0], flags[1]]);
            assert!(ok.is_ok());
        }
    }

    /// The agents' options are what tests/physics passes on the command line.
    #[test]
    fn the_agents_run_in_lockstep_on_the_worlds_clocks() {
        use clap::Parser;
        #[derive(Parser)]
        struct Cli {
            #[command(flatten)]
            ros2: Ros2Args,
        }
        let dir = Path::new("/tmp/scenes");
        let cli = Cli::try_parse_from([
            "agent",
            "--ros-lockstep",
            "--ros-clock-topic",
            "clock",
            "--ros-namespace",
            "/arm",
            "--joint-map",
            "/tmp/scenes/arm.joints",
            "--ros-state-timeout",
            "30",
        ])
        .unwrap();
        assert_eq!(ros2_args("arm", dir), cli.ros2);
    }
}
