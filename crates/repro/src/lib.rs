//! `dmplab repro`: the simulated studies of Ude, Gams, Asfour and Morimoto (2010), Section III,
//! and one-shot learning (Section II-A).
//!
//! - [`experiments`]: one module per experiment; each computes its [`Report`] and the data of
//!   its figures. Also re-exported at the crate root under their names
//!   (`dmplab_repro::reaching`, ...), where the set-ups are used by the services' tests, the
//!   benchmarks and `dmplab seed`.
//! - [`figures`]: draws the figures from that data (the only writer of files).
//! - [`validation`]: validation-set selection of the bandwidth c and the query options at c.
//! - [`arm2r`], [`grid`], [`eval`]: the 2R arm, query grids, evaluation machinery.
//! - [`paper`]: the paper's published numbers; [`report`]: the `--json` contract;
//!   [`render`]: the text tables.
//!
//! The ball's flight (eq 20) and the throwing movement come from `dmplab_robots`
//! ([`dmplab_robots::ballistics`], [`dmplab_robots::throw`]), quintics and minimum jerk from
//! `dmp`: one copy of each formula in the workspace.

pub mod arm2r;
pub mod error;
pub mod eval;
pub mod experiments;
pub mod figures;
pub mod grid;
pub mod paper;
pub mod render;
pub mod report;
pub mod validation;

pub use error::{ReproError, Result};
pub use eval::{Progress, Silent};
pub use experiments::{
    auto_bandwidth, bandwidth, calibration, cartesian, defaults, one_shot, periodic, reaching,
    single_dmp, table1_border, throwing,
};
pub use report::{Area, Cell, CellFilter, Method, Report};

use std::path::PathBuf;

/// How an experiment is run.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Where figures are written; `None` draws none.
    pub out_dir: Option<PathBuf>,
    /// Training grids of the throwing study (cm).
    pub grids: Vec<f64>,
    /// Spacing of the evaluation queries (cm) instead of the paper's (1 cm reaching, 2 cm
    /// throwing); for quick, reduced runs.
    pub eval_step_cm: Option<f64>,
    /// Step of the figure-8 amplitudes evaluated (cm) instead of 1 cm.
    pub amplitude_step_cm: Option<f64>,
    /// Evaluation threads.
    pub threads: usize,
    /// Candidate bandwidths for the validation-set choice of c, instead of
    /// [`validation::candidates`]; for quick, reduced runs.
    pub candidates: Option<Vec<f64>>,
}

impl Settings {
    /// The candidate bandwidths in force.
    pub fn candidates(&self) -> Vec<f64> {
        self.candidates
            .clone()
            .unwrap_or_else(validation::candidates)
    }

    /// Whether figures are drawn (the experiments then compute their data).
    pub fn figures(&self) -> bool {
        self.out_dir.is_some()
    }
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            out_dir: None,
            grids: vec![50.0, 25.0, 12.5, 6.25],
            eval_step_cm: None,
            amplitude_step_cm: None,
            threads: 2,
            candidates: None,
        }
    }
}

/// The experiments of `dmplab repro`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Experiment {
    Reaching,
    SingleDmp,
    Throwing,
    Bandwidth,
    Periodic,
    OneShot,
    Defaults,
    Calibration,
    AutoBandwidth,
    Cartesian,
    Table1Border,
}

impl Experiment {
    /// Every experiment, in the order of `dmplab repro all`.
    pub const ALL: [Experiment; 11] = [
        Experiment::Reaching,
        Experiment::SingleDmp,
        Experiment::Throwing,
        Experiment::Bandwidth,
        Experiment::Periodic,
        Experiment::OneShot,
        Experiment::Defaults,
        Experiment::Calibration,
        Experiment::AutoBandwidth,
        Experiment::Cartesian,
        Experiment::Table1Border,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Experiment::Reaching => "reaching",
            Experiment::SingleDmp => "single-dmp",
            Experiment::Throwing => "throwing",
            Experiment::Bandwidth => "bandwidth",
            Experiment::Periodic => "periodic",
            Experiment::OneShot => "one-shot",
            Experiment::Defaults => "defaults",
            Experiment::Calibration => "calibration",
            Experiment::AutoBandwidth => "auto-bandwidth",
            Experiment::Cartesian => "cartesian",
            Experiment::Table1Border => "table1-border",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|e| e.name() == name)
    }

    /// Runs the experiment and draws its figures into [`Settings::out_dir`], if set.
    pub fn run(self, settings: &Settings, progress: &dyn Progress) -> Result<Report> {
        let outcome = match self {
            Experiment::Reaching => reaching::run(settings, progress),
            Experiment::SingleDmp => single_dmp::run(settings, progress),
            Experiment::Throwing => throwing::run(settings, progress),
            Experiment::Bandwidth => bandwidth::run(settings, progress),
            Experiment::Periodic => periodic::run(settings, progress),
            Experiment::OneShot => one_shot::run(settings, progress),
            Experiment::Defaults => defaults::run(settings, progress),
            Experiment::Calibration => calibration::run(settings, progress),
            Experiment::AutoBandwidth => auto_bandwidth::run(settings, progress),
            Experiment::Cartesian => cartesian::run(settings, progress),
            Experiment::Table1Border => table1_border::run(settings, progress),
        }?;
        let mut report = outcome.report;
        if let Some(dir) = &settings.out_dir {
            for figure in &outcome.figures {
                report.figures.push(figure.draw(dir)?);
            }
        }
        Ok(report)
    }
}

/// Runs every experiment (or one) and records its run time in the settings.
pub fn run(
    experiments: &[Experiment],
    settings: &Settings,
    progress: &dyn Progress,
) -> Result<Report> {
    let mut reports = vec![];
    for e in experiments {
        let started = std::time::Instant::now();
        let mut r = e.run(settings, progress)?;
        if let serde_json::Value::Object(m) = &mut r.settings {
            m.insert(
                "run_time_s".into(),
                serde_json::json!(started.elapsed().as_secs_f64()),
            );
        }
        reports.push(r);
    }
    Ok(if reports.len() == 1 {
        reports.remove(0)
    } else {
        Report::merge(reports)
    })
}
