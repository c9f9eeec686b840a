//! Cartesian (pose) generalization: the PA-10's 25 grasps on a table
//! (`dmplab_robots::teach::arm_grasp`: the approach axis points away from the shoulder, the
//! wrist roll varies across the table), generalized to the 16 in-between objects (the centres
//! of the grid's cells) by the Cartesian library (eq 12 on the position and orientation shape
//! weights, GPR on tau, the goal position and the goal orientation in the tangent space at the
//! examples' mean), against a one-DMP baseline in the manner of Table II: the DMP of the central
//! example (object (0.6, 0) m) with only its goal changed, to the same GPR goal pose the library
//! answers (its weights and tau stay the example's).
//!
//! Both are integrated with ABM at the arm's 2 ms servo period from the common start at rest and
//! compared with the true grasp of the query object at the same *normalized* time `s = t / tau`
//! (the baseline keeps the central example's tau; comparing in normalized time does not charge
//! it for the duration, only for the shape). Errors: the distance of the hand position (mm) and
//! the angle of the rotation between the orientations (deg) at every servo tick `t_k = k dt`
//! of the rollout, against the truth at `s = t_k / tau`, mean and largest per query, and at the
//! end (the DMP stopped at its tau).

use super::Outcome;
use crate::Settings;
use crate::error::{ReproError, Result};
use crate::eval::{Progress, par_map};
use crate::figures::{CartesianErrors, Figure};
use crate::report::{Cell, Report};
use dmp::cartesian::{
    CartesianExample, CartesianLibraryConfig, CartesianQueryOptions, PoseStart, rollout_cartesian,
};
use dmp::{CartesianDmp, CartesianError, CartesianLibrary, Gains, Integrator, NoiseModel};
use dmplab_robots::teach::{self, GRASP_START};
use serde_json::json;

/// The arm's servo period (s), the step of every rollout.
pub const DT: f64 = 0.002;
/// Basis functions per DOF (position and orientation).
pub const N_BASIS: usize = 30;
/// The bandwidth of the robot tasks' 5 x 5 grids (`dmplab_client::seed::ROBOT_BANDWIDTH`).
pub const BANDWIDTH: f64 = 1.2;

fn cartesian(e: CartesianError) -> ReproError {
    match e {
        CartesianError::Dmp(e) => ReproError::Dmp(e),
        other => ReproError::Setup(other.to_string()),
    }
}

/// The library configuration of the study (exact goals: the grasps are analytic).
pub fn library_config() -> CartesianLibraryConfig {
    let mut c = CartesianLibraryConfig::new(N_BASIS);
    c.bandwidth = BANDWIDTH;
    c.gp.noise = NoiseModel::Exact;
    c
}

/// Errors of one rollout against the true grasp of one object.
#[derive(Debug, Clone, PartialEq)]
pub struct PathErrors {
    pub position_mean_mm: f64,
    pub position_max_mm: f64,
    pub orientation_mean_deg: f64,
    pub orientation_max_deg: f64,
    pub position_final_mm: f64,
    pub orientation_final_deg: f64,
    /// `(s, position error mm, orientation error deg)` at every compared point.
    pub curve: Vec<(f64, f64, f64)>,
}

/// Rolls `dmp` out from the grasps' start and compares it with the grasp of `object`.
pub fn path_errors(dmp: CartesianDmp, object: [f64; 2]) -> Result<PathErrors> {
    let tau = dmp.tau();
    let steps = (tau / DT).ceil() as usize;
    let start = PoseStart::at_rest(GRASP_START, teach::grasp_start_orientation());
    let out = rollout_cartesian(dmp, Integrator::Abm4, DT, steps, &start).map_err(cartesian)?;
    let truth_tau = teach::grasp_duration(object);
    let mut curve = Vec::with_capacity(steps + 1);
    for k in 0..=steps {
        // The rollout's own sample times, the truth at the same normalized time.
        let s = (out.times[k] / tau).min(1.0);
        let (p, q) = teach::grasp_sample(object, s * truth_tau);
        let e = &out.positions[k];
        let dp = (0..3).map(|i| (e[i] - p[i]).powi(2)).sum::<f64>().sqrt();
        let dq = out.orientations[k].angle_to(&q);
        curve.push((s, dp * 1e3, dq.to_degrees()));
    }
    let n = curve.len() as f64;
    let mean = |f: fn(&(f64, f64, f64)) -> f64| curve.iter().map(f).sum::<f64>() / n;
    let max = |f: fn(&(f64, f64, f64)) -> f64| curve.iter().map(f).fold(0.0, f64::max);
    let last = curve[curve.len() - 1];
    Ok(PathErrors {
        position_mean_mm: mean(|c| c.1),
        position_max_mm: max(|c| c.1),
        orientation_mean_deg: mean(|c| c.2),
        orientation_max_deg: max(|c| c.2),
        position_final_mm: last.1,
        orientation_final_deg: last.2,
        curve,
    })
}

/// The library's and the baseline's errors at `object`.
pub fn evaluate(
    library: &CartesianLibrary,
    single: &CartesianDmp,
    object: [f64; 2],
) -> Result<(PathErrors, PathErrors)> {
    let g = library
        .generalize(&object, &CartesianQueryOptions::default())
        .map_err(cartesian)?;
    let mut baseline = single.clone();
    baseline
        .set_goal(g.dmp.goal_position(), g.dmp.goal_orientation())
        .map_err(cartesian)?;
    Ok((path_errors(g.dmp, object)?, path_errors(baseline, object)?))
}

/// Means (and the largest maxima) over the in-between queries.
fn summary(errors: &[&PathErrors]) -> [(&'static str, f64); 6] {
    let n = errors.len() as f64;
    let mean = |f: fn(&PathErrors) -> f64| errors.iter().map(|e| f(e)).sum::<f64>() / n;
    let max = |f: fn(&PathErrors) -> f64| errors.iter().map(|e| f(e)).fold(0.0, f64::max);
    [
        ("position_mean_mm", mean(|e| e.position_mean_mm)),
        ("position_max_mm", max(|e| e.position_max_mm)),
        ("orientation_mean_deg", mean(|e| e.orientation_mean_deg)),
        ("orientation_max_deg", max(|e| e.orientation_max_deg)),
        ("position_final_mm", mean(|e| e.position_final_mm)),
        ("orientation_final_deg", mean(|e| e.orientation_final_deg)),
    ]
}

pub fn run(settings: &Settings, progress: &dyn Progress) -> Result<Outcome> {
    let examples: Vec<CartesianExample> = teach::arm_grasping();
    let objects = teach::grasp_objects();
    let central = objects
        .iter()
        .position(|o| (o[0] - 0.6).abs() < 1e-12 && o[1].abs() < 1e-12)
        .ok_or_else(|| ReproError::Setup("no central object".into()))?;
    let single = dmp::fit_cartesian(&examples[central].trajectory, N_BASIS, Gains::default())
        .map_err(cartesian)?;
    let library = CartesianLibrary::new(examples, library_config()).map_err(cartesian)?;
    let between = teach::grasp_between_objects();
    let results = par_map(
        &between,
        settings.threads,
        "cartesian: in-between grasps",
        progress,
        |&o| evaluate(&library, &single, o),
    );
    let results: Vec<(PathErrors, PathErrors)> = results.into_iter().collect::<Result<_>>()?;
    let mut cells = vec![];
    for (name, pick) in [("library", 0usize), ("one-dmp", 1usize)] {
        let errors: Vec<&PathErrors> = results
            .iter()
            .map(|r| if pick == 0 { &r.0 } else { &r.1 })
            .collect();
        for (metric, value) in summary(&errors) {
            cells.push(Cell::new("cartesian", metric, None, value).example(name));
        }
    }
    let figures = if settings.figures() {
        vec![Figure::CartesianErrors(CartesianErrors {
            library: results.iter().map(|r| r.0.curve.clone()).collect(),
            baseline: results.iter().map(|r| r.1.curve.clone()).collect(),
        })]
    } else {
        vec![]
    };
    let report = Report {
        experiment: "cartesian".into(),
        settings: json!({
            "robot": "arm (PA-10, 7 DOF)",
            "examples": objects.len(),
            "in_between_queries": between.len(),
            "n_basis": N_BASIS,
            "bandwidth": BANDWIDTH,
            "integrator": "abm",
            "dt_s": DT,
            "baseline": "DMP of the central example (0.6, 0) m, goal pose set to the library's GPR goal, its own weights and tau",
            "compared": "at every 2 ms tick t_k, against the true grasp at the same normalized time t_k / tau",
        }),
        cells,
        figures: vec![],
        notes: vec![format!(
            "reference (mean goal orientation) {:?}, examples' spread {:.1} deg",
            library.reference_orientation().wxyz(),
            library.goal_spread().to_degrees()
        )],
    };
    Ok(Outcome { report, figures })
}
