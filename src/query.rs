//! `dmplab query`: the DMP of a query point, printed; with `--repeat`, a load run through
//! whatever sits between the client and the generalizers.

use crate::serve::open;
use crate::wire_error;
use anyhow::Result;
use clap::Args;
use dmplab_client::Client;
use dmplab_client::load::{self, Load, Outcome};
use dmplab_common::SessionArgs;
use dmplab_proto::codec::{Format, encode};
use dmplab_proto::v1;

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
    /// Have this robot execute the policy: the request goes to
    /// dmplab/robots/<robot>/execute/<task> (a role the routers allow to command it, e.g.
    /// `operator`), and the generalizer also sends the policy to the robot's trajectory key.
    /// One request: not with --repeat or --put.
    #[arg(long)]
    pub robot: Option<String>,
    /// Benchmark: send the query this many times (request ids `<prefix>-<k>`) and print the
    /// end-to-end latency (p50, p99) and queries per second instead of the policy; exits
    /// non-zero if any request goes unanswered or is answered with an error instead of a policy,
    /// or (by get) if any get has more than one reply.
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
        // The robot is in the key (`Client::execute`), never in the payload.
        robot: String::new(),
        options: Some(v1::QueryOptions {
            variant: variant as i32,
            omit_goal_model: !args.json,
            ..Default::default()
        }),
    };
    if args.repeat > 1 || args.put {
        anyhow::ensure!(
            args.robot.is_none(),
            "--robot sends one request to the robot: it does not go with --repeat or --put"
        );
        let prefix = args
            .id_prefix
            .clone()
            .unwrap_or_else(|| format!("bench-{}", std::process::id()));
        let load = Load {
            repeat: args.repeat.max(1),
            concurrency: args.concurrency.max(1),
            rate: args.rate,
            put: args.put,
        };
        let outcome = load::run(&client, &request, &prefix, load).await?;
        print_outcome(&outcome);
        let _ = client.session().close().await;
        anyhow::ensure!(
            outcome.failed == 0,
            "{} of {} requests got no policy (no answer, or an error answer)",
            outcome.failed,
            outcome.sent
        );
        // A get is answered by one replica; by put a take-over may answer twice by design.
        anyhow::ensure!(
            load.put || outcome.duplicates == 0,
            "{} duplicate replies to gets (each get must be answered once)",
            outcome.duplicates
        );
        return Ok(());
    }
    let answer = match &args.robot {
        Some(robot) => client.execute(robot, &request).await,
        None => client.generalize(&request).await,
    };
    let p = answer.map_err(wire_error)?;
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

fn print_outcome(o: &Outcome) {
    println!(
        "{} requests by {}, {} in flight: {} answered with a policy, {} not (no answer or an error), {} duplicate answers",
        o.sent,
        if o.load.put { "put" } else { "get" },
        o.load.concurrency,
        o.sent - o.failed,
        o.failed,
        o.duplicates
    );
    println!(
        "latency p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms; {:.1} queries/s ({:.2} s)",
        o.latency_ms(0.50),
        o.latency_ms(0.99),
        o.latencies_ms.last().copied().unwrap_or(f64::NAN),
        o.queries_per_second(),
        o.elapsed.as_secs_f64()
    );
    if let Some(e) = &o.first_error {
        println!("first failure: {e}");
    }
}
