//! `dmplab up`: the whole system in one process on embedded defaults. A Zenoh peer listening on
//! tcp/127.0.0.1:7447 (so outside clients can connect), the library on a local data directory,
//! the generalizer and the three robot agents (arm, hoap, humanoid); seed libraries on first
//! start; demo queries sent over Zenoh, executed, and their results shown; then it keeps serving
//! until Ctrl-C.

use crate::serve::{default_data_dir, default_instance, wait_for_ctrl_c};
use crate::{robots_demo, seed};
use anyhow::{Context, Result};
use clap::Args;
use dmp::{Generalized, Policy};
use dmplab_proto::v1;
use dmplab_repro::{
    arm2r::distance, periodic::Periodic, reaching::Reaching, report::Method, throwing::Throwing,
};
use dmplab_service::client::Client;
use dmplab_service::{SessionArgs, convert};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

#[derive(Args)]
pub struct UpArgs {
    #[command(flatten)]
    pub session: SessionArgs,
    /// Where the demonstration database lives.
    #[arg(long, value_name = "DIR", default_value_os_t = default_data_dir())]
    pub data: PathBuf,
    /// Run the demo queries, print the results and exit (for scripts and CI).
    #[arg(long)]
    pub exit_after_demo: bool,
}

pub async fn run(mut args: UpArgs) -> Result<()> {
    if args.session.listen.is_empty() {
        args.session.listen.push("tcp/127.0.0.1:7447".into());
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
    let store = Arc::new(
        dmplab_library::Store::open(&args.data)
            .with_context(|| format!("opening the library at {}", args.data.display()))?,
    );
    let session = zenoh::open(config)
        .await
        .map_err(|e| anyhow::anyhow!("opening the Zenoh session: {e}"))?;
    let _library =
        dmplab_library::serve(session.clone(), store, &default_instance("library")).await?;
    let _generalizer =
        dmplab_generalizer::serve(session.clone(), &default_instance("generalizer")).await?;
    let mut agents = Vec::new();
    for kind in dmplab_agents::RobotKind::ALL {
        let config = dmplab_agents::AgentConfig::new(kind, kind.name());
        agents.push(dmplab_agents::serve(session.clone(), config).await?);
    }
    eprintln!(
        "dmplab up: Zenoh peer listening on {}, library at {}",
        args.session.listen.join(", "),
        args.data.display()
    );

    let client = Client::new(session.clone());
    let started = Instant::now();
    let seeded = seed::seed_missing(&client).await?;
    if !seeded.is_empty() {
        eprintln!(
            "seeded {} task(s) in {:.1} s",
            seeded.len(),
            started.elapsed().as_secs_f64()
        );
    }
    demo(&client).await?;
    let rows = robots_demo::run(&session, &client).await?;
    robots_demo::print(&rows);
    robots_demo::check_completed(&rows)?;

    if !args.exit_after_demo {
        eprintln!(
            "serving; try `dmplab tasks -e tcp/127.0.0.1:7447` or `dmplab query reaching 0.35 -0.05 -e tcp/127.0.0.1:7447` (Ctrl-C stops)"
        );
        wait_for_ctrl_c().await?;
    }
    for agent in agents {
        agent.stop();
    }
    drop((_library, _generalizer));
    session.close().await.map_err(|e| anyhow::anyhow!("{e}"))
}

/// The math-side view of a received policy, to execute it.
fn generalized(p: &v1::Policy) -> Result<Generalized> {
    Ok(Generalized {
        policy: convert::policy_from_wire(p).map_err(|e| anyhow::anyhow!("{}", e.message))?,
        extras: p.extras.clone(),
        goal_variance: vec![],
        timing_variance: f64::NAN,
        extras_variance: vec![],
        used: vec![],
        inside_hull: p.provenance.as_ref().is_some_and(|v| v.inside_hull),
    })
}

struct Row {
    task: &'static str,
    query: String,
    outcome: String,
    examples: usize,
    latency_ms: f64,
}

async fn ask(client: &Client, task: &str, query: &[f64], id: &str) -> Result<(v1::Policy, f64)> {
    let request = v1::GeneralizeRequest {
        task: task.into(),
        query: query.to_vec(),
        request_id: id.into(),
        ..Default::default()
    };
    let started = Instant::now();
    let policy = client
        .generalize(&request)
        .await
        .map_err(|e| anyhow::anyhow!("{task} {query:?}: {}", e.message))?;
    Ok((policy, started.elapsed().as_secs_f64() * 1e3))
}

/// Demo queries of every seeded task, executed on the simulated 2R arm of the studies.
async fn demo(client: &Client) -> Result<()> {
    let mut rows = Vec::new();
    let reaching = Reaching::default();
    for (k, target) in [[0.35, -0.05], [0.25, 0.15], [0.55, -0.35]]
        .into_iter()
        .enumerate()
    {
        let (p, ms) = ask(client, "reaching", &target, &format!("demo-reach-{k}")).await?;
        let g = generalized(&p)?;
        let Policy::Discrete(dmp) = &g.policy else {
            anyhow::bail!("reaching answered a periodic DMP")
        };
        let start = dmp::StartState::at_rest(
            &reaching
                .arm
                .ik(reaching.p0, dmplab_repro::arm2r::Elbow::Up)?,
        );
        let end = dmplab_repro::eval::integrate_to(
            dmp.clone(),
            dmp::Integrator::Abm4,
            reaching.dt,
            p.tau,
            &start,
        )?;
        let hand = reaching.arm.fk([end.position[0], end.position[1]]);
        rows.push(Row {
            task: "reaching",
            query: format!("target ({:.2}, {:.2}) m", target[0], target[1]),
            outcome: format!(
                "hand ends {:.2} mm from target at tau* = {:.3} s",
                distance(hand, target) * 1e3,
                p.tau
            ),
            examples: p.provenance.as_ref().map_or(0, |v| v.used.len()),
            latency_ms: ms,
        });
    }
    let throwing = Throwing::default();
    for (k, target) in [[2.1, 0.7], [3.35, 1.2], [4.6, 1.85]]
        .into_iter()
        .enumerate()
    {
        let (p, ms) = ask(client, "throwing", &target, &format!("demo-throw-{k}")).await?;
        let miss = throwing.miss(&generalized(&p)?, target, Method::Abm)?;
        rows.push(Row {
            task: "throwing",
            query: format!("basket ({:.2}, {:.2}) m", target[0], target[1]),
            outcome: format!(
                "ball misses by {:.2} cm (release at {:.3} s)",
                miss * 100.0,
                p.extras.first().copied().unwrap_or(f64::NAN)
            ),
            examples: p.provenance.as_ref().map_or(0, |v| v.used.len()),
            latency_ms: ms,
        });
    }
    let periodic = Periodic::default();
    let library_free_eval = |p: &v1::Policy, a: f64| -> Result<f64> {
        let Policy::Periodic(dmp) = generalized(p)?.policy else {
            anyhow::bail!("figure8 answered a discrete DMP")
        };
        periodic
            .evaluate_dmp(dmp, a)
            .map(|(e, _)| e)
            .map_err(|e| anyhow::anyhow!("{e}"))
    };
    for (k, a) in [0.225, 0.4].into_iter().enumerate() {
        let (p, ms) = ask(client, "figure8", &[a], &format!("demo-eight-{k}")).await?;
        let err = library_free_eval(&p, a)?;
        rows.push(Row {
            task: "figure8",
            query: format!("amplitude A = {a:.3} m"),
            outcome: format!(
                "mean hand error {:.2} mm at Omega* = {:.3} rad/s",
                err * 1e3,
                p.omega
            ),
            examples: p.provenance.as_ref().map_or(0, |v| v.used.len()),
            latency_ms: ms,
        });
    }
    println!();
    println!(
        "{:<9} {:<24} {:>8} {:>11}  paper studies, executed in-process on the simulated 2R arm",
        "task", "query", "examples", "answer (ms)"
    );
    for r in &rows {
        println!(
            "{:<9} {:<24} {:>8} {:>11.2}  {}",
            r.task, r.query, r.examples, r.latency_ms, r.outcome
        );
    }
    println!();
    Ok(())
}
