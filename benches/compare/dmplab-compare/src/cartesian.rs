//! Workload 5: the Cartesian DMP (position + unit quaternion), against movement_primitives'
//! `CartesianDMP` in `peers.py`.
//!
//! Fit: `fit_cartesian` on the pose demonstration of `crates/dmp/benches/cartesian.rs` (1000
//! samples over 1 s with analytic derivatives), N = 50, default gains. Rollout:
//! `rollout_cartesian`, 1000 steps of 1 ms from the demonstration's start at rest, with Abm4
//! and Rk4 (the DMP clone is made outside the timing). Errors: each rollout sample against the
//! analytic pose path at the sample's own time: position as the Euclidean distance (mm),
//! orientation as the rotation angle between the quaternions, `2 acos |<q, q_ref>|` (deg); mean
//! over samples and max.

use std::hint::black_box;

use dmp::cartesian::{CartesianRollout, rollout_cartesian};
use dmp::{CartesianDmp, Gains, Integrator, UnitQuaternion, fit_cartesian};
use serde_json::{Value, json};

use super::pose_demo::{SAMPLES, demonstration, samples, start};
use super::{DT, N_BASIS, STEPS, time_calls, time_with_inputs};

fn fitted() -> CartesianDmp {
    fit_cartesian(&demonstration(), N_BASIS, Gains::default()).expect("the demonstration fits")
}

/// Position (mm) and orientation (deg) errors of a rollout against the analytic pose path at
/// its own time stamps: (position mean, position max, angle mean, angle max).
fn pose_errors(out: &CartesianRollout) -> (f64, f64, f64, f64) {
    let (p, _, _, q, _, _) = samples(&out.times);
    let (mut pos_sum, mut pos_max, mut ang_sum, mut ang_max) = (0.0, 0.0f64, 0.0, 0.0f64);
    for j in 0..out.len() {
        let dp = (0..3)
            .map(|d| (out.positions[j][d] - p[3 * j + d]).powi(2))
            .sum::<f64>()
            .sqrt()
            * 1e3;
        let reference = UnitQuaternion::new(q[j]).expect("unit quaternion");
        let da = out.orientations[j].angle_to(&reference).to_degrees();
        pos_sum += dp;
        pos_max = pos_max.max(dp);
        ang_sum += da;
        ang_max = ang_max.max(da);
    }
    let n = out.len() as f64;
    (pos_sum / n, pos_max, ang_sum / n, ang_max)
}

fn error_json(dmp: &CartesianDmp, integrator: Integrator) -> Value {
    let out = rollout_cartesian(dmp.clone(), integrator, DT, STEPS, &start()).expect("rollout");
    let (pm, px, am, ax) = pose_errors(&out);
    json!({
        "position_mean_mm": pm,
        "position_max_mm": px,
        "angle_mean_deg": am,
        "angle_max_deg": ax,
        "samples": out.len(),
        "t_first": out.times[0],
        "t_last": out.times[out.len() - 1],
    })
}

/// The demonstration (what the peer fits) and the analytic pose path at the rollout's time
/// stamps t = i dt, i = 0..=STEPS (what its rollout is compared with), as JSON.
fn export_json() -> Value {
    let demo_times: Vec<f64> = (0..SAMPLES)
        .map(|j| j as f64 / (SAMPLES - 1) as f64)
        .collect();
    let (p, _, _, q, _, _) = samples(&demo_times);
    let ref_times: Vec<f64> = (0..=STEPS).map(|i| i as f64 * DT).collect();
    let (rp, _, _, rq, _, _) = samples(&ref_times);
    json!({
        "layout": "positions sample-major [x, y, z] (m); quaternions [w, x, y, z]",
        "n_basis": N_BASIS,
        "dt": DT,
        "steps": STEPS,
        "gains": {"alpha_z": Gains::default().alpha_z, "beta_z": Gains::default().beta_z},
        "demonstration": {"times": demo_times, "positions": p, "quaternions": q},
        "reference": {"times": ref_times, "positions": rp, "quaternions": rq},
    })
}

pub(crate) fn workload(reps: usize, export: Option<&str>) -> Result<Value, String> {
    if let Some(path) = export {
        std::fs::write(path, export_json().to_string()).map_err(|e| format!("{path}: {e}"))?;
    }
    let demo = demonstration();
    let fit = time_calls(reps, || {
        fit_cartesian(black_box(&demo), N_BASIS, Gains::default()).unwrap()
    });
    let dmp = fitted();
    let s = start();
    let mut timings = serde_json::Map::new();
    let mut errors = serde_json::Map::new();
    for (name, integrator) in [("abm4", Integrator::Abm4), ("rk4", Integrator::Rk4)] {
        let t = time_with_inputs(
            reps,
            || dmp.clone(),
            |d| rollout_cartesian(d, integrator, DT, STEPS, &s).unwrap(),
        );
        timings.insert(name.into(), t.json());
        errors.insert(name.into(), error_json(&dmp, integrator));
    }
    Ok(json!({
        "workload": "cartesian",
        "what": "fit_cartesian, 1000 pose samples over 1 s, N = 50, default gains (alpha_z 12, beta_z 3, alpha_x 2); rollout_cartesian, 1000 steps of 1 ms from rest at the start pose",
        "fit": fit.json(),
        "rollout": timings,
        "errors": errors,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cartesian_fit_reproduces_the_demonstration() {
        let out = rollout_cartesian(fitted(), Integrator::Abm4, DT, STEPS, &start()).unwrap();
        let (pm, px, am, ax) = pose_errors(&out);
        assert!(px < 0.5 && ax < 0.5, "{pm} / {px} mm, {am} / {ax} deg");
    }

    #[test]
    fn a_rotated_rollout_shows_its_angle() {
        let mut out = rollout_cartesian(fitted(), Integrator::Abm4, DT, STEPS, &start()).unwrap();
        let turn = UnitQuaternion::from_rotation_vector([0.0, 0.0, 10f64.to_radians()]);
        for q in &mut out.orientations {
            *q = turn * *q;
        }
        let (_, _, am, ax) = pose_errors(&out);
        assert!(am > 9.0 && ax < 11.0, "{am} / {ax} deg");
    }
}
