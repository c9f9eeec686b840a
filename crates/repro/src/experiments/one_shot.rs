//! One-shot learning and reproduction (Section II-A): one DMP fitted (eq 5, N = 50) to a single
//! 7-DOF demonstration and rolled out with every integrator.
//!
//! The demonstration is a minimum-jerk movement of every joint `d = 0..6` from
//! `y0_d = 0.1 d - 0.3` to `g_d = sin(0.7 d) + 0.5` rad in 1 s, sampled at 1000 points
//! (positions, velocities and accelerations analytic, [`minimum_jerk`]). The DMP is rolled out
//! from the demonstration's start at rest with the demonstration's own step, so every rollout
//! sample lies on a demonstration sample; the reproduction error is the mean and the maximum
//! absolute joint error over all samples and joints, and the goal error the largest
//! `|y(tau) - g|`. The run times of the fit and of each rollout are reported as settings and
//! notes (they depend on the machine, the errors do not).

use super::Outcome;
use crate::Settings;
use crate::error::Result;
use crate::eval::Progress;
use crate::report::{Cell, Method, Report};
use dmp::minimum_jerk;
use dmp::{DiscreteDmp, Gains, Primitive, StartState, Trajectory, fit_discrete, rollout};
use serde_json::json;
use std::time::Instant;

/// The integrators compared, in the order they are reported.
const METHODS: [Method; 3] = [Method::Euler, Method::Rk4, Method::Abm];

/// The set-up of the one-shot study.
#[derive(Debug, Clone, PartialEq)]
pub struct OneShot {
    pub dofs: usize,
    /// Samples of the demonstration over its 1 s.
    pub samples: usize,
    pub n_basis: usize,
}

impl Default for OneShot {
    fn default() -> Self {
        Self {
            dofs: 7,
            samples: 1000,
            n_basis: 50,
        }
    }
}

/// How closely one rollout reproduces the demonstration (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reproduction {
    /// Mean absolute joint error over every sample and joint.
    pub mean: f64,
    /// Largest absolute joint error.
    pub max: f64,
    /// Largest `|y(tau) - g|` over the joints.
    pub goal: f64,
}

impl OneShot {
    /// `y0_d = 0.1 d - 0.3` rad.
    pub fn start(&self) -> Vec<f64> {
        (0..self.dofs).map(|d| 0.1 * d as f64 - 0.3).collect()
    }

    /// `g_d = sin(0.7 d) + 0.5` rad.
    pub fn goal(&self) -> Vec<f64> {
        (0..self.dofs)
            .map(|d| (d as f64 * 0.7).sin() + 0.5)
            .collect()
    }

    /// The sampling step of the demonstration (s).
    pub fn step(&self) -> f64 {
        1.0 / (self.samples - 1) as f64
    }

    /// The minimum-jerk demonstration.
    pub fn demonstration(&self) -> Result<Trajectory> {
        let (y0, g) = (self.start(), self.goal());
        let times: Vec<f64> = (0..self.samples)
            .map(|j| j as f64 / (self.samples - 1) as f64)
            .collect();
        let n = self.samples * self.dofs;
        let (mut p, mut v, mut a) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for &t in &times {
            for d in 0..self.dofs {
                let (pd, vd, ad) = minimum_jerk(y0[d], g[d], 1.0, t);
                p.push(pd);
                v.push(vd);
                a.push(ad);
            }
        }
        Ok(Trajectory::new(times, self.dofs, p, v, a)?)
    }

    /// Rolls `dmp` out with `method` from the start at rest, one step per demonstration
    /// sample, and compares it with `demo`.
    pub fn reproduce(
        &self,
        dmp: &DiscreteDmp,
        demo: &Trajectory,
        method: Method,
    ) -> Result<Reproduction> {
        let out = rollout(
            dmp.clone(),
            method.integrator(),
            self.step(),
            self.samples - 1,
            &StartState::at_rest(&self.start()),
        )?;
        let (mut sum, mut max) = (0.0, 0.0f64);
        for j in 0..demo.len() {
            for d in 0..self.dofs {
                let e = (out.position(j)[d] - demo.position(j)[d]).abs();
                sum += e;
                max = max.max(e);
            }
        }
        let last = out.len() - 1;
        let goal = self
            .goal()
            .iter()
            .enumerate()
            .map(|(d, g)| (out.position(last)[d] - g).abs())
            .fold(0.0, f64::max);
        Ok(Reproduction {
            mean: sum / (self.dofs * demo.len()) as f64,
            max,
            goal,
        })
    }
}

/// Fits the DMP, rolls it out with Euler, RK4 and ABM, reports errors and run times.
pub fn run(_settings: &Settings, progress: &dyn Progress) -> Result<Outcome> {
    let setup = OneShot::default();
    let demo = setup.demonstration()?;
    let started = Instant::now();
    let dmp = fit_discrete(&demo, setup.n_basis, Gains::default())?;
    let fit_ms = 1e3 * started.elapsed().as_secs_f64();
    progress.start("one-shot: rollouts", METHODS.len() as u64);
    let mut cells = vec![];
    let mut rollout_ms = vec![];
    for m in METHODS {
        let started = Instant::now();
        let r = setup.reproduce(&dmp, &demo, m)?;
        rollout_ms.push((m.name(), 1e3 * started.elapsed().as_secs_f64()));
        for (metric, value) in [
            ("reproduction_avg_rad", r.mean),
            ("reproduction_max_rad", r.max),
            ("goal_error_rad", r.goal),
        ] {
            cells.push(Cell::new("one-shot", metric, None, value).integrator(m));
        }
        progress.inc(1);
    }
    progress.finish();
    let timings: Vec<String> = rollout_ms
        .iter()
        .map(|(name, ms)| format!("{name} {ms:.3} ms"))
        .collect();
    let rollout_ms: serde_json::Map<String, serde_json::Value> = rollout_ms
        .into_iter()
        .map(|(name, ms)| (name.to_string(), json!(ms)))
        .collect();
    let report = Report {
        experiment: "one-shot".into(),
        settings: json!({
            "dofs": setup.dofs,
            "samples": setup.samples,
            "duration_s": 1.0,
            "start_rad": "0.1 d - 0.3",
            "goal_rad": "sin(0.7 d) + 0.5",
            "n_basis": setup.n_basis,
            "tau_s": dmp.tau(),
            "step_s": setup.step(),
            "timings": {"fit_ms": fit_ms, "rollout_ms": rollout_ms},
        }),
        cells,
        figures: vec![],
        notes: vec![format!(
            "fitted a {}-DOF DMP with N = {} to {} samples in {fit_ms:.3} ms (tau = {:.3} s); rollouts: {}",
            setup.dofs,
            setup.n_basis,
            setup.samples,
            dmp.tau(),
            timings.join(", ")
        )],
    };
    Ok(Outcome {
        report,
        figures: vec![],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_demonstration_is_reproduced_and_reaches_its_goal() {
        let s = OneShot::default();
        let demo = s.demonstration().unwrap();
        assert_eq!((demo.len(), demo.dofs()), (1000, 7));
        assert_eq!(demo.position(0), s.start().as_slice());
        let dmp = fit_discrete(&demo, s.n_basis, Gains::default()).unwrap();
        let [euler, rk4, abm] = METHODS.map(|m| s.reproduce(&dmp, &demo, m).unwrap());
        for r in [euler, rk4, abm] {
            assert!(r.mean <= r.max);
        }
        // The movement spans up to 1.1 rad. The higher-order integrators reproduce it and
        // reach the goal to a few microradians; first-order Euler to about a milliradian.
        for r in [rk4, abm] {
            assert!(r.max < 1e-5 && r.goal < 1e-5, "{r:?}");
        }
        assert!(euler.max < 2e-3 && euler.goal < 2e-3, "{euler:?}");
        assert!(euler.mean > 100.0 * rk4.mean.max(abm.mean), "{euler:?}");
    }
}
