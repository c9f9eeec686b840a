//! `dmplab rollout`: integrate a policy offline with the core's integrators, e.g. one saved with
//! `dmplab query --json`, to plot it or to compare another implementation against ours.
//! A Cartesian policy is integrated by the pose stepper from rest at its start pose (`--start`:
//! the start position x, y, z); one line per sample reads
//! `t phase x y z vx vy vz qw qx qy qz wx wy wz` (angular velocity in the world frame).

use anyhow::{Context, Result};
use clap::Args;
use dmp::{Integrator, Policy, StartState};
use dmplab_common::convert;
use dmplab_proto::codec::{Format, decode};
use dmplab_proto::v1;
use std::io::{Read, Write};
use std::path::PathBuf;

#[derive(Args)]
pub struct RolloutArgs {
    /// The policy: proto3 JSON or protobuf, a `Policy` or a `GeneralizeReply` (default: stdin).
    pub file: Option<PathBuf>,
    /// Step (s).
    #[arg(long, default_value_t = 0.001)]
    pub dt: f64,
    /// Number of steps (default: up to tau for discrete policies, two periods for periodic ones).
    #[arg(long)]
    pub steps: Option<usize>,
    #[arg(long, default_value = "abm4", value_parser = ["euler", "rk4", "abm4"])]
    pub integrator: String,
    /// Start position, one value per DOF (default: the policy's y0, or its goal when periodic).
    #[arg(long, num_args = 1.., allow_negative_numbers = true)]
    pub start: Vec<f64>,
    /// Start velocity, one value per DOF (default: at rest).
    #[arg(long, num_args = 1.., allow_negative_numbers = true)]
    pub start_velocity: Vec<f64>,
    /// Print one JSON object instead of one line per sample.
    #[arg(long)]
    pub json: bool,
}

fn integrator(name: &str) -> Integrator {
    match name {
        "euler" => Integrator::Euler,
        "rk4" => Integrator::Rk4,
        _ => Integrator::Abm4,
    }
}

/// The rollout of a Cartesian policy (module docs).
fn cartesian(wire: &v1::Policy, args: &RolloutArgs) -> Result<()> {
    let dmp = dmplab_common::cartesian::policy_from_wire(wire)
        .map_err(|e| anyhow::anyhow!("{}", e.message))?;
    let y0 = dmp.position().y0();
    let position = match args.start[..] {
        [] => [y0[0], y0[1], y0[2]],
        [x, y, z] => [x, y, z],
        _ => {
            anyhow::bail!("--start takes the three start coordinates x, y, z of a Cartesian policy")
        }
    };
    let start = dmp::cartesian::PoseStart::at_rest(position, dmp.orientation().start());
    let steps = args
        .steps
        .unwrap_or_else(|| (dmp.tau() / args.dt).round() as usize);
    let r = dmp::cartesian::rollout_cartesian(
        dmp,
        integrator(&args.integrator),
        args.dt,
        steps,
        &start,
    )
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    if args.json {
        let value = serde_json::json!({
            "times": r.times,
            "phases": r.phases,
            "positions": r.positions,
            "velocities": r.velocities,
            "orientations": r.orientations.iter().map(|q| q.wxyz()).collect::<Vec<_>>(),
            "angular_velocities": r.angular_velocities,
        });
        serde_json::to_writer(&mut out, &value)?;
        writeln!(out)?;
    } else {
        for j in 0..r.len() {
            write!(out, "{:?} {:?}", r.times[j], r.phases[j])?;
            let q = r.orientations[j].wxyz();
            for v in r.positions[j]
                .iter()
                .chain(&r.velocities[j])
                .chain(&q)
                .chain(&r.angular_velocities[j])
            {
                write!(out, " {v:?}")?;
            }
            writeln!(out)?;
        }
    }
    out.flush()?;
    Ok(())
}

fn read_policy(bytes: &[u8]) -> Result<v1::Policy> {
    let format = Format::detect("", bytes);
    if let Ok(reply) = decode::<v1::GeneralizeReply>(format, bytes) {
        match reply.result {
            Some(v1::generalize_reply::Result::Policy(p)) => return Ok(p),
            Some(v1::generalize_reply::Result::Error(e)) => {
                anyhow::bail!("the reply is an error: {}", e.message)
            }
            None => {}
        }
    }
    decode::<v1::Policy>(format, bytes).map_err(|e| anyhow::anyhow!("not a policy: {e}"))
}

pub fn run(args: RolloutArgs) -> Result<()> {
    let mut bytes = Vec::new();
    match &args.file {
        Some(path) => {
            bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?
        }
        None => {
            std::io::stdin().read_to_end(&mut bytes)?;
        }
    }
    let wire = read_policy(&bytes)?;
    if convert::kind(wire.kind) == v1::MovementKind::Cartesian {
        return cartesian(&wire, &args);
    }
    let policy = convert::policy_from_wire(&wire).map_err(|e| anyhow::anyhow!("{}", e.message))?;
    let integrator = integrator(&args.integrator);
    let (default_start, horizon) = match &policy {
        Policy::Discrete(d) => (d.y0().to_vec(), wire.tau),
        Policy::Periodic(p) => (
            dmp::Primitive::goal(p).to_vec(),
            2.0 * std::f64::consts::TAU / p.omega(),
        ),
    };
    let position = if args.start.is_empty() {
        default_start
    } else {
        args.start
    };
    let velocity = if args.start_velocity.is_empty() {
        vec![0.0; position.len()]
    } else {
        args.start_velocity
    };
    let steps = args
        .steps
        .unwrap_or_else(|| (horizon / args.dt).round() as usize);
    let start = StartState { position, velocity };
    let r = match policy {
        Policy::Discrete(d) => dmp::rollout(d, integrator, args.dt, steps, &start),
        Policy::Periodic(p) => dmp::rollout(p, integrator, args.dt, steps, &start),
    }
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    if args.json {
        let rows = |f: &dyn Fn(usize) -> Vec<f64>| (0..r.len()).map(f).collect::<Vec<_>>();
        let value = serde_json::json!({
            "times": r.times,
            "phases": r.phases,
            "positions": rows(&|j| r.position(j).to_vec()),
            "velocities": rows(&|j| r.velocity(j).to_vec()),
            "accelerations": rows(&|j| r.acceleration(j).to_vec()),
        });
        serde_json::to_writer(&mut out, &value)?;
        writeln!(out)?;
    } else {
        // `t phase y[0..D] yd[0..D] ydd[0..D]`, shortest round-trip formatting.
        for j in 0..r.len() {
            write!(out, "{:?} {:?}", r.times[j], r.phases[j])?;
            for v in r
                .position(j)
                .iter()
                .chain(r.velocity(j))
                .chain(r.acceleration(j))
            {
                write!(out, " {v:?}")?;
            }
            writeln!(out)?;
        }
    }
    out.flush()?;
    Ok(())
}
