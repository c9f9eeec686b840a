//! The bandwidth study, Section III-D and Fig. 11: the validation-set error as a function of the
//! bandwidth c of eq (15), measured two ways on the 50 cm throwing grid (the trajectory error of
//! eq (18), which needs no new throws, and the throwing error, which would need the robot to
//! throw) and once on the reaching library. The validation items are the in-between queries of
//! [`crate::validation`]; the reading is the default one (own goal).

use super::Outcome;
use super::reaching::Reaching;
use super::throwing::Throwing;
use crate::Settings;
use crate::error::{ReproError, Result};
use crate::eval::{DEG, Progress};
use crate::figures::{Figure, ScaledCurve, ValidationCurves};
use crate::paper::OPTIMAL_C;
use crate::report::{Cell, Method, Report};
use crate::validation::selection_options;
use dmp::BandwidthCurve;
use serde_json::json;

/// A validation curve with a name and unit.
#[derive(Debug, Clone)]
pub struct NamedCurve {
    pub study: &'static str,
    pub metric: &'static str,
    pub unit: &'static str,
    /// Factor from the curve's unit (rad or m) to the reported unit.
    pub scale: f64,
    pub curve: BandwidthCurve,
}

impl NamedCurve {
    /// The answered, finite points in the reported unit, for Fig. 11.
    pub fn scaled(&self) -> ScaledCurve {
        ScaledCurve {
            unit: self.unit,
            points: self
                .curve
                .points
                .iter()
                .filter(|p| p.unanswered == 0 && p.error.is_finite())
                .map(|p| (p.c, p.error * self.scale))
                .collect(),
        }
    }
}

pub fn run(settings: &Settings, progress: &dyn Progress) -> Result<Outcome> {
    let cands = settings.candidates();
    let throwing = Throwing::default();
    let reaching = Reaching::default();
    progress.start("bandwidth: validation curves", 3);
    let (throw_lib, reach_lib) = (throwing.library(0.5)?, reaching.library()?);
    let validation = throwing.validation(0.5)?;
    let (traj, throw, reach) = std::thread::scope(|s| {
        let traj = s.spawn(|| {
            let r = throwing.bandwidth_curve(&throw_lib, 0.5, &cands);
            progress.inc(1);
            r
        });
        let throw = s.spawn(|| {
            let r = dmp::validation_curve(
                &throw_lib,
                &cands,
                &validation,
                selection_options(),
                |v| &v.query,
                |answer, v| throwing.miss(answer, [v.query[0], v.query[1]], Method::Abm),
            );
            progress.inc(1);
            r.map_err(ReproError::from)
        });
        let reach = reaching.bandwidth_curve(&reach_lib, &cands);
        progress.inc(1);
        (
            traj.join().expect("bandwidth thread panicked"),
            throw.join().expect("bandwidth thread panicked"),
            reach,
        )
    });
    progress.finish();
    let curves = vec![
        NamedCurve {
            study: "throwing",
            metric: "validation_joint_avg_deg",
            unit: "deg",
            scale: DEG,
            curve: traj?,
        },
        NamedCurve {
            study: "throwing",
            metric: "validation_throw_avg_cm",
            unit: "cm",
            scale: 100.0,
            curve: throw?,
        },
        NamedCurve {
            study: "reaching",
            metric: "validation_joint_avg_deg",
            unit: "deg",
            scale: DEG,
            curve: reach?,
        },
    ];
    let mut cells = vec![];
    let mut notes = vec![];
    for nc in &curves {
        let grid = if nc.study == "throwing" { 50.0 } else { 10.0 };
        for p in &nc.curve.points {
            cells.push(
                Cell::new("bandwidth", nc.metric, None, p.error * nc.scale)
                    .bandwidth(p.c)
                    .grid(grid)
                    .study(nc.study),
            );
        }
        cells.push(
            Cell::new("bandwidth", "best_c", Some(OPTIMAL_C), nc.curve.best)
                .grid(grid)
                .study(nc.study)
                .criterion(nc.metric),
        );
        for &m in &nc.curve.local_minima {
            cells.push(
                Cell::new("bandwidth", "local_minimum_c", None, m)
                    .grid(grid)
                    .study(nc.study)
                    .criterion(nc.metric),
            );
        }
        let at = |c: f64| {
            nc.curve
                .points
                .iter()
                .find(|p| (p.c - c).abs() < 1e-9)
                .map_or(f64::NAN, |p| p.error * nc.scale)
        };
        notes.push(format!(
            "{} ({}): best c = {:.1} ({:.4} {}), local minima at {:?}; at the paper's c = 2.2: {:.4} {}",
            nc.study,
            nc.metric,
            nc.curve.best,
            at(nc.curve.best),
            nc.unit,
            nc.curve.local_minima,
            at(OPTIMAL_C),
            nc.unit
        ));
    }
    let figures = if settings.figures() {
        vec![
            Figure::Validation(ValidationCurves {
                file: "fig11_throwing.png",
                title: "Throwing, 50 cm grid",
                trajectory: curves[0].scaled(),
                throwing: Some(curves[1].scaled()),
            }),
            Figure::Validation(ValidationCurves {
                file: "fig11_reaching.png",
                title: "Reaching, 10 cm grid",
                trajectory: curves[2].scaled(),
                throwing: None,
            }),
        ]
    } else {
        vec![]
    };
    let report = Report {
        experiment: "bandwidth".into(),
        settings: json!({
            "candidates": cands,
            "validation": "in-between queries: the training grid refined 4x, without its own points",
            "throwing_validation_items": validation.len(),
            "reaching_validation_items": reaching.validation()?.len(),
            "reading": "own-goal",
            "integrator": "abm",
        }),
        cells,
        figures: vec![],
        notes,
    };
    Ok(Outcome { report, figures })
}
