//! `dmplab repro <experiment>`: parse the options, run the `dmplab-repro` crate, print.

use anyhow::{Context, Result, bail};
use clap::Args;
use dmplab_repro::{Experiment, Progress, Settings};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::sync::Mutex;

#[derive(Args)]
pub struct ReproArgs {
    /// reaching | single-dmp | throwing | bandwidth | periodic | one-shot | defaults | calibration |
    /// auto-bandwidth | cartesian | table1-border | all
    experiment: String,
    /// Print one JSON object on stdout instead of the tables.
    #[arg(long)]
    json: bool,
    /// Where the PNG figures go.
    #[arg(long, default_value = "out/repro")]
    out: PathBuf,
    /// Draw no figures.
    #[arg(long)]
    no_figures: bool,
    /// Throwing training grid in cm: 50, 25, 12.5 or 6.25 (default: all four).
    #[arg(long)]
    grid: Vec<f64>,
    /// Spacing of the evaluation queries in cm (default: the paper's 1 cm reaching, 2 cm
    /// throwing); for quick, reduced runs.
    #[arg(long)]
    eval_step: Option<f64>,
    /// Step of the evaluated figure-8 amplitudes in cm (default 1).
    #[arg(long)]
    amplitude_step: Option<f64>,
    /// Evaluation threads.
    #[arg(long, default_value_t = 2)]
    threads: usize,
}

/// A progress bar on stderr per phase of work (hidden when stderr is not a terminal).
struct Bar(Mutex<Option<ProgressBar>>);

impl Progress for Bar {
    fn start(&self, label: &str, total: u64) {
        let bar = ProgressBar::new(total);
        bar.set_style(
            ProgressStyle::with_template(
                "{msg:40} [{bar:40}] {pos}/{len} {elapsed_precise} eta {eta}",
            )
            .expect("a valid template")
            .progress_chars("=> "),
        );
        bar.set_message(label.to_string());
        *self.0.lock().expect("progress lock") = Some(bar);
    }
    fn inc(&self, n: u64) {
        if let Some(b) = self.0.lock().expect("progress lock").as_ref() {
            b.inc(n);
        }
    }
    fn finish(&self) {
        if let Some(b) = self.0.lock().expect("progress lock").take() {
            b.finish_and_clear();
        }
    }
}

pub fn run(args: ReproArgs) -> Result<()> {
    let experiments = if args.experiment == "all" {
        Experiment::ALL.to_vec()
    } else {
        match Experiment::from_name(&args.experiment) {
            Some(e) => vec![e],
            None => bail!(
                "unknown experiment {:?}: {} or all",
                args.experiment,
                Experiment::ALL.map(Experiment::name).join(", ")
            ),
        }
    };
    let mut settings = Settings {
        out_dir: (!args.no_figures).then_some(args.out),
        eval_step_cm: args.eval_step,
        amplitude_step_cm: args.amplitude_step,
        threads: args.threads.max(1),
        ..Settings::default()
    };
    if !args.grid.is_empty() {
        for g in &args.grid {
            if dmplab_repro::paper::table_iii(*g).is_none() {
                bail!("--grid {g}: the paper's grids are 50, 25, 12.5 and 6.25 cm");
            }
        }
        settings.grids = args.grid;
    }
    let bar = Bar(Mutex::new(None));
    let report =
        dmplab_repro::run(&experiments, &settings, &bar).context("running the experiment")?;
    if args.json {
        println!("{}", report.to_json()?);
    } else {
        print!("{}", dmplab_repro::render::human(&report));
    }
    Ok(())
}
