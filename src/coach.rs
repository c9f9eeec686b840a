//! `dmplab coach start|stop|abort|status` (a coaching session, docs/coaching.md) and
//! `dmplab coach-service` (the coaching service alone, for multi-machine labs).

use crate::serve::{default_instance, open, wait_for_ctrl_c};
use crate::wire_error;
use anyhow::Result;
use clap::{Args, Subcommand};
use dmplab_client::Client;
use dmplab_common::{Limits, SessionArgs};
use dmplab_proto::v1;

#[derive(Args)]
pub struct CoachArgs {
    #[command(subcommand)]
    pub command: CoachCommand,
}

#[derive(Subcommand)]
pub enum CoachCommand {
    /// Start a session: the teacher then puts TeacherSamples on dmplab/coach/<session>/teacher.
    Start(StartArgs),
    /// Stop a session and store its last periods as one demonstration.
    Stop(SessionOnly),
    /// End a session without storing anything.
    Abort(SessionOnly),
    /// Show a session's status; with --follow, every status until the session ends.
    Status(StatusArgs),
}

#[derive(Args)]
pub struct SessionOnly {
    #[command(flatten)]
    pub session: SessionArgs,
    /// The coaching session's id.
    pub id: String,
}

#[derive(Args)]
pub struct StatusArgs {
    #[command(flatten)]
    pub session: SessionArgs,
    pub id: String,
    /// Print the status stream live (10 Hz) until the session ends or Ctrl-C.
    #[arg(long, short)]
    pub follow: bool,
}

#[derive(Args)]
pub struct StartArgs {
    #[command(flatten)]
    pub session: SessionArgs,
    /// The coaching session's id.
    pub id: String,
    /// The task the demonstration is stored in (created periodic if new).
    #[arg(long)]
    pub task: String,
    /// The robot that executes the movement while it is learnt (none: learn only).
    #[arg(long, default_value = "")]
    pub robot: String,
    /// The query point of the movement being taught.
    #[arg(long, required = true, num_args = 1.., allow_negative_numbers = true)]
    pub query: Vec<f64>,
    /// The teacher's DOF names, in the order of its samples' positions.
    #[arg(long, required = true, value_delimiter = ',')]
    pub dofs: Vec<String>,
    /// The robot joint each teacher DOF drives (default: the DOF names).
    #[arg(long, value_delimiter = ',')]
    pub joints: Vec<String>,
    /// First guess of Omega (rad/s); default pi (0.5 Hz).
    #[arg(long, default_value_t = 0.0)]
    pub initial_omega: f64,
    /// Rate of the policy stream to the robot (Hz); default 50.
    #[arg(long, default_value_t = 0.0)]
    pub publish_hz: f64,
    /// Periods stored by stop; default 5.
    #[arg(long, default_value_t = 0)]
    pub store_periods: u32,
}

pub async fn coach(args: CoachArgs) -> Result<()> {
    match args.command {
        CoachCommand::Start(a) => {
            let start = v1::CoachStart {
                session: a.id.clone(),
                task: a.task,
                robot: a.robot,
                query: a.query,
                teacher_dofs: a.dofs,
                joints: a.joints,
                options: Some(v1::CoachOptions {
                    initial_omega: a.initial_omega,
                    publish_hz: a.publish_hz,
                    store_periods: a.store_periods,
                    ..Default::default()
                }),
                ..Default::default()
            };
            let (client, session) = connect(&a.session).await?;
            let r = client.coach_start(&a.id, &start).await;
            finish(session, r, &a.id).await
        }
        CoachCommand::Stop(a) => {
            let (client, session) = connect(&a.session).await?;
            let r = client.coach_stop(&a.id).await;
            finish(session, r, &a.id).await
        }
        CoachCommand::Abort(a) => {
            let (client, session) = connect(&a.session).await?;
            let r = client.coach_abort(&a.id).await;
            finish(session, r, &a.id).await
        }
        CoachCommand::Status(a) => {
            let (client, session) = connect(&a.session).await?;
            if !a.follow {
                let r = client.coach_status(&a.id).await;
                return finish(session, r, &a.id).await;
            }
            let (_sub, mut rx) = dmplab_client::coach::statuses(&session, &a.id).await?;
            println!("{}", header());
            loop {
                tokio::select! {
                    s = rx.recv() => {
                        let Some(s) = s else { break };
                        println!("{}", line(&s));
                        if s.state == v1::CoachState::Stored as i32
                            || s.state == v1::CoachState::Aborted as i32
                        {
                            break;
                        }
                    }
                    _ = tokio::signal::ctrl_c() => break,
                }
            }
            session.close().await.map_err(|e| anyhow::anyhow!("{e}"))
        }
    }
}

async fn connect(args: &SessionArgs) -> Result<(Client, zenoh::Session)> {
    let session = open(args).await?;
    Ok((Client::new(session.clone()), session))
}

async fn finish(
    session: zenoh::Session,
    r: dmplab_client::coach::CoachResult,
    id: &str,
) -> Result<()> {
    session.close().await.map_err(|e| anyhow::anyhow!("{e}"))?;
    let (status, stored) = r.map_err(wire_error)?;
    println!("session {id}");
    println!("{}", header());
    println!("{}", line(&status));
    if let Some(ack) = stored {
        println!(
            "stored {} in {} (version {})",
            ack.ids.join(", "),
            ack.task,
            ack.version
        );
    }
    Ok(())
}

fn header() -> String {
    format!(
        "{:<8} {:>8} {:>10} {:>9} {:>9} {:>8} {:>7} {:>5} {:>6} {:>8} {:>9}  message",
        "state",
        "time(s)",
        "Omega",
        "dOmega%",
        "residual",
        "samples",
        "dropped",
        "late",
        "faults",
        "policies",
        "delay(ms)"
    )
}

fn line(s: &v1::CoachStatus) -> String {
    let state = v1::CoachState::try_from(s.state)
        .map(|c| {
            c.as_str_name()
                .trim_start_matches("COACH_STATE_")
                .to_lowercase()
        })
        .unwrap_or_else(|_| "?".into());
    let mut out = format!(
        "{state:<8} {:>8.2} {:>10.5} {:>9.3} {:>9.4} {:>8} {:>7} {:>5} {:>6} {:>8} {:>9.2}  {}",
        s.time,
        s.omega,
        100.0 * s.omega_change,
        s.residual,
        s.samples,
        s.dropped,
        s.late,
        s.faults,
        s.policies,
        s.delay_ms_mean,
        s.message
    );
    for f in &s.recent_faults {
        let kind = v1::TeacherFaultKind::try_from(f.kind)
            .map(|k| {
                k.as_str_name()
                    .trim_start_matches("TEACHER_FAULT_KIND_")
                    .to_string()
            })
            .unwrap_or_default();
        let message = f.error.as_ref().map_or("", |e| e.message.as_str());
        out.push_str(&format!(
            "\n  fault {kind} at t = {:.3} s: {message}",
            f.time
        ));
    }
    out
}

#[derive(Args)]
pub struct CoachServiceArgs {
    #[command(flatten)]
    pub session: SessionArgs,
    /// Instance name of the liveliness token dmplab/alive/coach/<instance>.
    #[arg(long, default_value_t = default_instance("coach"))]
    pub instance: String,
    #[command(flatten)]
    pub limits: Limits,
}

pub async fn coach_service(args: CoachServiceArgs) -> Result<()> {
    let session = open(&args.session).await?;
    let service = dmplab_coach::serve(
        session.clone(),
        dmplab_coach::CoachConfig {
            instance: args.instance.clone(),
            limits: args.limits,
        },
    )
    .await?;
    eprintln!(
        "coach serving dmplab/coach/<session>/... as {} (Ctrl-C stops)",
        args.instance
    );
    wait_for_ctrl_c().await?;
    drop(service);
    session.close().await.map_err(|e| anyhow::anyhow!("{e}"))
}
