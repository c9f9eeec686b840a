//! `dmplab import`, `dmplab tasks`, `dmplab query`: one verb each, like zenoh's examples.

use crate::serve::open;
use anyhow::{Result, bail};
use clap::Args;
use dmplab_proto::codec::{Format, encode};
use dmplab_proto::v1;
use dmplab_service::client::Client;
use dmplab_service::{SessionArgs, import};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

#[derive(Args)]
pub struct ImportArgs {
    #[command(flatten)]
    pub session: SessionArgs,
    /// Demonstration files (.csv or .json; see docs/keyspace.md for the formats).
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// The task to store them in.
    #[arg(long)]
    pub task: String,
    /// Movement kind of a new task (discrete or periodic); default: from the files.
    #[arg(long, value_parser = ["discrete", "periodic"])]
    pub kind: Option<String>,
}

#[derive(Args)]
pub struct TasksArgs {
    #[command(flatten)]
    pub session: SessionArgs,
    /// Print the proto3 JSON of the task list.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct QueryArgs {
    #[command(flatten)]
    pub session: SessionArgs,
    pub task: String,
    /// The query point, e.g. `0.35 -0.05`.
    #[arg(required = true, allow_negative_numbers = true)]
    pub query: Vec<f64>,
    /// Print the whole policy as proto3 JSON.
    #[arg(long)]
    pub json: bool,
    /// own-goal (default), literal-goal or local-linear.
    #[arg(long, default_value = "own-goal", value_parser = ["own-goal", "literal-goal", "local-linear"])]
    pub variant: String,
    /// Also send the policy to this robot's trajectory key.
    #[arg(long)]
    pub robot: Option<String>,
    /// Benchmark: send the query this many times (request ids `<prefix>-<k>`) and print the
    /// end-to-end latency (p50, p99) and queries per second instead of the policy; exits
    /// non-zero if any request goes unanswered.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub repeat: usize,
    /// Benchmark: requests in flight at once.
    #[arg(long, default_value_t = 1, value_name = "C")]
    pub concurrency: usize,
    /// Benchmark: start at most this many requests per second (default: as fast as the
    /// concurrency allows).
    #[arg(long, value_name = "QPS")]
    pub rate: Option<f64>,
    /// Benchmark: send the requests by put and collect the answers on
    /// dmplab/policies/<task>/<id> (no client retries; duplicates are counted) instead of get.
    #[arg(long)]
    pub put: bool,
    /// Benchmark: prefix of the request ids (default: bench-<pid>).
    #[arg(long, value_name = "PREFIX")]
    pub id_prefix: Option<String>,
}

fn wire_error(e: v1::Error) -> anyhow::Error {
    let code = v1::ErrorCode::try_from(e.code)
        .map_or("UNKNOWN".to_string(), |c| c.as_str_name().to_string());
    if e.field.is_empty() {
        anyhow::anyhow!("{code}: {}", e.message)
    } else {
        anyhow::anyhow!("{code} ({}): {}", e.field, e.message)
    }
}

pub async fn import(args: ImportArgs) -> Result<()> {
    let bar = ProgressBar::new(args.files.len() as u64).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} files {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let (mut demos, mut origin, mut failures) = (Vec::new(), Vec::new(), Vec::new());
    for file in &args.files {
        bar.set_message(file.display().to_string());
        match import::read_file(file) {
            Ok(ds) => {
                origin.extend(std::iter::repeat_n(file.clone(), ds.len()));
                demos.extend(ds);
            }
            Err(e) => failures.push(format!("{}: {e}", file.display())),
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    if !failures.is_empty() {
        for f in &failures {
            eprintln!("error: {f}");
        }
        bail!(
            "{} of {} files could not be read; nothing was imported",
            failures.len(),
            args.files.len()
        );
    }
    let kind = match args.kind.as_deref() {
        Some("periodic") => v1::MovementKind::Periodic,
        Some(_) => v1::MovementKind::Discrete,
        None => v1::MovementKind::Unspecified,
    };
    let batch = v1::DemonstrationBatch {
        task: args.task.clone(),
        demonstrations: demos,
        config: Some(v1::TaskConfig {
            kind: kind as i32,
            ..Default::default()
        }),
        replace_config: false,
    };
    let client = Client::new(open(&args.session).await?);
    match client.store(&batch).await {
        Ok(ack) => {
            println!(
                "imported {} demonstrations into {} (version {})",
                ack.ids.len(),
                ack.task,
                ack.version
            );
            Ok(())
        }
        Err(e) => {
            // Name the file of the offending demonstration (fields read demonstrations[i]...).
            let file = e
                .field
                .strip_prefix("demonstrations[")
                .and_then(|r| r.split(']').next())
                .and_then(|i| i.parse::<usize>().ok())
                .and_then(|i| origin.get(i));
            if let Some(f) = file {
                eprintln!("error in {}:", f.display());
            }
            Err(wire_error(e).context("nothing was imported"))
        }
    }
}

pub async fn tasks(args: TasksArgs) -> Result<()> {
    let client = Client::new(open(&args.session).await?);
    let list = client.tasks().await.map_err(wire_error)?;
    if args.json {
        println!("{}", String::from_utf8_lossy(&encode(Format::Json, &list)));
        return Ok(());
    }
    println!(
        "{:<20} {:>8} {:>9} {:>5} {:>6} {:>8}",
        "task", "kind", "examples", "dofs", "query", "version"
    );
    for t in list.tasks {
        let kind = match v1::MovementKind::try_from(t.kind) {
            Ok(v1::MovementKind::Periodic) => "periodic",
            Ok(v1::MovementKind::Discrete) => "discrete",
            _ => "?",
        };
        println!(
            "{:<20} {:>8} {:>9} {:>5} {:>6} {:>8}",
            t.task, kind, t.examples, t.dofs, t.query_dim, t.version
        );
    }
    Ok(())
}

pub async fn query(args: QueryArgs) -> Result<()> {
    let client = Client::new(open(&args.session).await?);
    let variant = match args.variant.as_str() {
        "literal-goal" => v1::Variant::LiteralGoal,
        "local-linear" => v1::Variant::LocalLinear,
        _ => v1::Variant::OwnGoal,
    };
    let request = v1::GeneralizeRequest {
        task: args.task.clone(),
        query: args.query.clone(),
        request_id: format!("cli-{}", std::process::id()),
        robot: args.robot.clone().unwrap_or_default(),
        options: Some(v1::QueryOptions {
            variant: variant as i32,
            omit_goal_model: !args.json,
            ..Default::default()
        }),
    };
    if args.repeat > 1 || args.put {
        let prefix = args
            .id_prefix
            .clone()
            .unwrap_or_else(|| format!("bench-{}", std::process::id()));
        let outcome = bench::run(
            &client,
            &request,
            &prefix,
            args.repeat.max(1),
            args.concurrency.max(1),
            args.rate,
            args.put,
        )
        .await?;
        println!("{outcome}");
        let _ = client.session().close().await;
        anyhow::ensure!(
            outcome.failed == 0,
            "{} of {} requests went unanswered",
            outcome.failed,
            outcome.sent
        );
        return Ok(());
    }
    let p = client.generalize(&request).await.map_err(wire_error)?;
    if args.json {
        println!("{}", String::from_utf8_lossy(&encode(Format::Json, &p)));
        return Ok(());
    }
    let prov = p.provenance.clone().unwrap_or_default();
    let kind = if p.kind == v1::MovementKind::Periodic as i32 {
        "periodic"
    } else {
        "discrete"
    };
    println!(
        "task {} query {:?}: {kind} DMP, {} DOFs x {} basis functions",
        p.task,
        p.query,
        p.goal.len(),
        p.centers.len()
    );
    println!("  goal g*      {:?}", p.goal);
    if kind == "periodic" {
        println!("  Omega*       {:.4} rad/s", p.omega);
    } else {
        println!("  tau*         {:.4} s", p.tau);
    }
    for (name, v) in p.extra_names.iter().zip(&p.extras) {
        println!("  {name:<12} {v:.4}");
    }
    println!(
        "  GPR variance goal {:?}, timing {:.3e}",
        prov.goal_variance, prov.timing_variance
    );
    println!(
        "  {} examples in the kernel support ({}), {} the hull of the data; computed in {:.1} us (library version {})",
        prov.used.len(),
        prov.used
            .iter()
            .map(|u| format!("{} {:.2}", u.id, u.weight))
            .collect::<Vec<_>>()
            .join(", "),
        if prov.inside_hull {
            "inside"
        } else {
            "OUTSIDE"
        },
        prov.compute_time_us,
        prov.library_version
    );
    Ok(())
}

/// `dmplab query ... --repeat N --concurrency C [--put]`: a load generator through whatever sits
/// between the client and the generalizers (routers, replicas).
mod bench {
    use anyhow::Result;
    use dmplab_proto::codec::{Format, decode, encode};
    use dmplab_proto::{keys, v1};
    use dmplab_service::client::{Client, DEFAULT_TIMEOUT};
    use dmplab_service::wire;
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex};
    use std::time::{Duration, Instant};
    use tokio::sync::{Semaphore, oneshot};

    pub struct Outcome {
        pub sent: usize,
        pub failed: usize,
        duplicates: usize,
        concurrency: usize,
        put: bool,
        latencies_ms: Vec<f64>,
        elapsed: Duration,
        first_error: Option<String>,
    }

    impl std::fmt::Display for Outcome {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            let mut l = self.latencies_ms.clone();
            l.sort_by(f64::total_cmp);
            let pct = |q: f64| -> f64 {
                if l.is_empty() {
                    f64::NAN
                } else {
                    l[((q * l.len() as f64).ceil() as usize).clamp(1, l.len()) - 1]
                }
            };
            writeln!(
                f,
                "{} requests by {}, {} in flight: {} answered, {} unanswered, {} duplicate answers",
                self.sent,
                if self.put { "put" } else { "get" },
                self.concurrency,
                self.sent - self.failed,
                self.failed,
                self.duplicates
            )?;
            write!(
                f,
                "latency p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms; {:.1} queries/s ({:.2} s)",
                pct(0.50),
                pct(0.99),
                l.last().copied().unwrap_or(f64::NAN),
                self.sent as f64 / self.elapsed.as_secs_f64(),
                self.elapsed.as_secs_f64()
            )?;
            if let Some(e) = &self.first_error {
                write!(f, "\nfirst failure: {e}")?;
            }
            Ok(())
        }
    }

    type Waiters = Arc<Mutex<HashMap<String, oneshot::Sender<()>>>>;

    pub async fn run(
        client: &Client,
        template: &v1::GeneralizeRequest,
        prefix: &str,
        repeat: usize,
        concurrency: usize,
        rate: Option<f64>,
        put: bool,
    ) -> Result<Outcome> {
        let session = client.session().clone();
        // Put mode: answers arrive on the policy keys; each wakes the request waiting for it.
        let waiters: Waiters = Arc::default();
        let duplicates = Arc::new(Mutex::new(0usize));
        let _answers = if put {
            let (w, d) = (waiters.clone(), duplicates.clone());
            Some(
                session
                    .declare_subscriber(keys::policy(&template.task, &format!("{prefix}-$*")))
                    .callback(move |sample| {
                        let bytes = sample.payload().to_bytes();
                        let format = wire::format_of(sample.encoding(), &bytes);
                        let Ok(reply) = decode::<v1::GeneralizeReply>(format, &bytes) else {
                            return;
                        };
                        let waiter = w
                            .lock()
                            .unwrap_or_else(|p| p.into_inner())
                            .remove(&reply.request_id);
                        match waiter {
                            Some(tx) => {
                                let _ = tx.send(());
                            }
                            None => *d.lock().unwrap_or_else(|p| p.into_inner()) += 1,
                        }
                    })
                    .await
                    .map_err(|e| anyhow::anyhow!("{e}"))?,
            )
        } else {
            None
        };
        if put {
            // Let the subscription reach the routers before the first answer can come back.
            tokio::time::sleep(Duration::from_millis(300)).await;
        }
        let gate = Arc::new(Semaphore::new(concurrency));
        let started = Instant::now();
        let mut handles = Vec::with_capacity(repeat);
        let period = rate
            .filter(|r| *r > 0.0)
            .map(|r| Duration::from_secs_f64(1.0 / r));
        for k in 0..repeat {
            if let Some(p) = period {
                tokio::time::sleep_until((started + p * k as u32).into()).await;
            }
            let permit = gate.clone().acquire_owned().await?;
            let mut request = template.clone();
            request.request_id = format!("{prefix}-{k}");
            let (client, session, waiters) = (client.clone(), session.clone(), waiters.clone());
            handles.push(tokio::spawn(async move {
                let t0 = Instant::now();
                let result = if put {
                    let (tx, rx) = oneshot::channel();
                    waiters
                        .lock()
                        .unwrap_or_else(|p| p.into_inner())
                        .insert(request.request_id.clone(), tx);
                    match session
                        .put(
                            keys::generalizer_query(&request.task),
                            encode(Format::Protobuf, &request),
                        )
                        .encoding(wire::encoding(Format::Protobuf))
                        .await
                    {
                        Err(e) => Err(format!("put: {e}")),
                        Ok(()) => match tokio::time::timeout(DEFAULT_TIMEOUT, rx).await {
                            Ok(Ok(())) => Ok(()),
                            _ => Err(format!("{}: no answer", request.request_id)),
                        },
                    }
                } else {
                    client
                        .generalize(&request)
                        .await
                        .map(|_| ())
                        .map_err(|e| format!("{}: {}", request.request_id, e.message))
                };
                drop(permit);
                (t0.elapsed(), result)
            }));
        }
        let mut outcome = Outcome {
            sent: repeat,
            failed: 0,
            duplicates: 0,
            concurrency,
            put,
            latencies_ms: Vec::with_capacity(repeat),
            elapsed: Duration::ZERO,
            first_error: None,
        };
        for h in handles {
            match h.await? {
                (t, Ok(())) => outcome.latencies_ms.push(t.as_secs_f64() * 1e3),
                (_, Err(e)) => {
                    outcome.failed += 1;
                    outcome.first_error.get_or_insert(e);
                }
            }
        }
        outcome.elapsed = started.elapsed();
        if put {
            // Late duplicates.
            tokio::time::sleep(Duration::from_millis(300)).await;
            outcome.duplicates = *duplicates.lock().unwrap_or_else(|p| p.into_inner());
        }
        Ok(outcome)
    }
}
