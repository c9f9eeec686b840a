//! The simulated reaching study, Section III-A, Table I and Fig. 3.
//!
//! 45 Cartesian minimum-jerk reaches of the 2R arm from `P0 = (0.5, 0.5)` m to targets on a
//! 0.1 m grid over the rectangle (0.2, -0.5)-(0.6, 0.3) m, of duration
//! `T = 0.8 + 0.6 |target - P0|` s, sampled at about 0.01 s and converted to joint space by
//! analytic inverse kinematics (elbow up). The query is the target; GPR learns the joint goals
//! and tau, LWR the shape weights (N = 30). Generalized DMPs are evaluated on a 1 cm grid of
//! queries: the joint error along the trajectory (eqs 18-19, on the analytic trajectory's sample
//! grid) and the Cartesian error of the hand at `t = tau*`.

use super::Outcome;
use crate::Settings;
use crate::arm2r::{Arm2R, Elbow, distance};
use crate::error::{ReproError, Result};
use crate::eval::{AreaStat, DEG, Progress, integrate_to, par_map};
use crate::figures::{Figure, ReachingExamples};
use crate::grid::{Rect, time_grid};
use crate::paper::{ReachingTable, TABLE_I};
use crate::report::{Area, Cell, Report};
use crate::validation::{self, ValidationItem, trajectory_curve};
use dmp::minimum_jerk;
use dmp::{
    BandwidthCurve, DiscreteDmp, Example, Integrator, LibraryConfig, Policy, Primitive,
    QueryOptions, StartState, TaskLibrary, Trajectory, Variant, trajectory_error,
};
use serde_json::json;

/// The set-up of the reaching study.
#[derive(Debug, Clone, PartialEq)]
pub struct Reaching {
    pub arm: Arm2R,
    /// Common start of every reach (m).
    pub p0: [f64; 2],
    /// Training area (m).
    pub area: Rect,
    /// Training grid spacing (m).
    pub spacing: f64,
    /// Sampling interval (s).
    pub dt: f64,
    pub n_basis: usize,
}

impl Default for Reaching {
    fn default() -> Self {
        Self {
            arm: Arm2R::paper(),
            p0: [0.5, 0.5],
            area: Rect::new([0.2, -0.5], [0.6, 0.3]),
            spacing: 0.1,
            dt: 0.01,
            n_basis: 30,
        }
    }
}

/// Errors of one generalized reach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachError {
    /// Eq (18), degrees.
    pub joint_avg_deg: f64,
    /// Eq (19), degrees.
    pub joint_max_deg: f64,
    /// Hand position error at the end of the movement, cm.
    pub cart_cm: f64,
}

impl Reaching {
    /// `T = 0.8 + 0.6 |target - P0|` s.
    pub fn duration(&self, target: [f64; 2]) -> f64 {
        0.8 + 0.6 * distance(target, self.p0)
    }

    /// The analytic joint-space reach to `target`: the Cartesian minimum-jerk straight line
    /// from `P0` (ref. \[49\]; [`minimum_jerk`] in each coordinate, one profile for both)
    /// through the arm's inverse kinematics, sampled uniformly with a step as close to `dt` as
    /// lands exactly on `T`.
    pub fn trajectory(&self, target: [f64; 2]) -> Result<Trajectory> {
        let duration = self.duration(target);
        let (steps, h) = time_grid(duration, self.dt);
        let (mut t, mut p, mut v, mut a) = (vec![], vec![], vec![], vec![]);
        for j in 0..=steps {
            let time = j as f64 * h;
            let [x, y] = [0, 1].map(|i| minimum_jerk(self.p0[i], target[i], duration, time));
            let s = self
                .arm
                .to_joint([x.0, y.0], [x.1, y.1], [x.2, y.2], Elbow::Up)?;
            t.push(time);
            p.extend(s.q);
            v.extend(s.qd);
            a.extend(s.qdd);
        }
        Ok(Trajectory::new(t, 2, p, v, a)?)
    }

    pub fn targets(&self) -> Vec<[f64; 2]> {
        self.area.grid(self.spacing)
    }

    pub fn examples(&self) -> Result<Vec<Example>> {
        self.targets()
            .into_iter()
            .map(|q| {
                Ok(Example {
                    query: q.to_vec(),
                    trajectory: self.trajectory(q)?,
                    periodic: None,
                    extras: vec![],
                })
            })
            .collect()
    }

    pub fn library(&self) -> Result<TaskLibrary> {
        Ok(TaskLibrary::new(
            self.examples()?,
            LibraryConfig::discrete(self.n_basis),
        )?)
    }

    /// The inner training area: one spacing in from the border (Fig. 3).
    pub fn inner(&self) -> Rect {
        self.area.inset(self.spacing)
    }

    /// Analytic reaches to the in-between queries ([`Rect::in_between`], thirds of the
    /// spacing: [`validation::REACHING_SUBDIVISIONS`]).
    pub fn validation(&self) -> Result<Vec<ValidationItem>> {
        self.area
            .in_between(self.spacing, validation::REACHING_SUBDIVISIONS)
            .into_iter()
            .map(|q| {
                Ok(ValidationItem {
                    query: q.to_vec(),
                    reference: self.trajectory(q)?,
                })
            })
            .collect()
    }

    /// The validation curve of eq (18) over `candidates` (Fig. 11 for this study).
    pub fn bandwidth_curve(
        &self,
        library: &TaskLibrary,
        candidates: &[f64],
    ) -> Result<BandwidthCurve> {
        trajectory_curve(library, &self.validation()?, candidates)
    }

    /// Generalizes to `target` and measures the errors against the analytic reach.
    pub fn evaluate(
        &self,
        library: &TaskLibrary,
        target: [f64; 2],
        opts: &QueryOptions,
    ) -> Result<ReachError> {
        let Policy::Discrete(dmp) = library.generalize(&target, opts)?.policy else {
            return Err(ReproError::Setup(
                "a reaching library generalizes to discrete DMPs".into(),
            ));
        };
        self.reach_error(dmp, target)
    }

    /// The errors of `dmp` against the analytic reach to `target`: eqs (18-19) on the reach's
    /// sample grid, and the hand's distance from the target at `t = tau` (ABM, from the
    /// reach's start state).
    pub fn reach_error(&self, dmp: DiscreteDmp, target: [f64; 2]) -> Result<ReachError> {
        let reference = self.trajectory(target)?;
        let joint = trajectory_error(&Policy::Discrete(dmp.clone()), &reference, Integrator::Abm4)?;
        let start = StartState {
            position: reference.position(0).to_vec(),
            velocity: reference.velocity(0).to_vec(),
        };
        let tau = dmp.tau();
        let end = integrate_to(dmp, Integrator::Abm4, self.dt, tau, &start)?;
        let hand = self.arm.fk([end.position[0], end.position[1]]);
        Ok(ReachError {
            joint_avg_deg: joint.average * DEG,
            joint_max_deg: joint.max * DEG,
            cart_cm: 100.0 * distance(hand, target),
        })
    }

    /// The evaluation queries of Tables I and II: a grid over the training area with the
    /// spacing of `settings` (1 cm by default), and that spacing (m).
    pub fn evaluation_queries(&self, settings: &Settings) -> (Vec<[f64; 2]>, f64) {
        let step = settings.eval_step_cm.unwrap_or(1.0) / 100.0;
        (self.area.grid(step), step)
    }

    /// What Fig. 3 shows: the examples in joint space and their targets.
    pub fn figure(&self) -> Result<ReachingExamples> {
        Ok(ReachingExamples {
            trajectories: self.examples()?.into_iter().map(|e| e.trajectory).collect(),
            targets: self.targets(),
            area: self.area,
            inner: self.inner(),
            start: self.p0,
        })
    }
}

/// Aggregated errors of one variant over the evaluation grid.
#[derive(Debug, Clone, Copy, Default)]
pub struct TableStats {
    pub joint_avg: AreaStat,
    pub joint_max: AreaStat,
    pub cart: AreaStat,
}

impl TableStats {
    pub fn add(&mut self, e: &ReachError, inner: bool) {
        self.joint_avg.add(e.joint_avg_deg, inner);
        self.joint_max.add(e.joint_max_deg, inner);
        self.cart.add(e.cart_cm, inner);
    }

    /// The four metrics of Tables I/II, as (metric name, measured, paper) per area.
    pub fn cells(&self, experiment: &str, paper: &ReachingTable) -> Vec<Cell> {
        let mut out = vec![];
        for area in Area::BOTH {
            for (metric, value, p) in [
                (
                    "joint_avg_deg",
                    self.joint_avg.get(area).mean(),
                    paper.joint_avg,
                ),
                (
                    "joint_max_deg",
                    self.joint_max.get(area).max(),
                    paper.joint_max,
                ),
                ("cart_avg_cm", self.cart.get(area).mean(), paper.cart_avg),
                ("cart_max_cm", self.cart.get(area).max(), paper.cart_max),
            ] {
                out.push(Cell::new(experiment, metric, Some(p.get(area)), value).area(area));
            }
        }
        out
    }
}

/// Runs the study: chooses c, evaluates all three variants; the data of Fig. 3.
pub fn run(settings: &Settings, progress: &dyn Progress) -> Result<Outcome> {
    let setup = Reaching::default();
    let library = setup.library()?;
    let curve = setup.bandwidth_curve(&library, &settings.candidates())?;
    let c = curve.best;
    let (queries, step) = setup.evaluation_queries(settings);
    let inner = setup.inner();
    let per_query = par_map(
        &queries,
        settings.threads,
        "reaching: 1 cm grid",
        progress,
        |&q| {
            Variant::ALL
                .iter()
                .map(|v| setup.evaluate(&library, q, &validation::evaluation_options(*v, c)))
                .collect::<Result<Vec<_>>>()
        },
    );
    let mut stats = [TableStats::default(); 3];
    for (q, r) in queries.iter().zip(per_query) {
        for (s, e) in stats.iter_mut().zip(r?) {
            s.add(&e, inner.contains(*q));
        }
    }
    let mut cells = vec![];
    for (v, s) in Variant::ALL.iter().zip(&stats) {
        cells.extend(
            s.cells("reaching", &TABLE_I)
                .into_iter()
                .map(|cell| cell.variant(*v)),
        );
    }
    let figures = if settings.figures() {
        vec![Figure::ReachingExamples(setup.figure()?)]
    } else {
        vec![]
    };
    let report = Report {
        experiment: "reaching".into(),
        settings: json!({
            "examples": queries_len(&setup),
            "training_spacing_m": setup.spacing,
            "area_m": [setup.area.lo, setup.area.hi],
            "p0_m": setup.p0,
            "duration_s": "0.8 + 0.6 |target - P0|",
            "dt_s": setup.dt,
            "n_basis": setup.n_basis,
            "gains": {"alpha_z": 12.0, "beta_z": 3.0, "alpha_x": 2.0},
            "integrator": "abm",
            "elbow": "up (q2 > 0)",
            "eval_step_m": step,
            "eval_queries": queries.len(),
            "bandwidth_c": c,
            "bandwidth_local_minima": curve.local_minima,
        }),
        cells,
        figures: vec![],
        notes: vec![format!(
            "bandwidth c = {c:.1} chosen by the validation-set error (eq 18) at {} in-between queries (local minima at {:?}; the paper found c ~ 2.2)",
            setup
                .area
                .in_between(setup.spacing, validation::REACHING_SUBDIVISIONS)
                .len(),
            curve.local_minima
        )],
    };
    Ok(Outcome { report, figures })
}

fn queries_len(setup: &Reaching) -> usize {
    setup.targets().len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn examples_start_together_and_end_at_their_targets() {
        let s = Reaching::default();
        let targets = s.targets();
        assert_eq!(targets.len(), 45);
        let q0 = s.arm.ik(s.p0, Elbow::Up).unwrap();
        for &t in &[targets[0], targets[22], targets[44]] {
            let tr = s.trajectory(t).unwrap();
            assert!((tr.duration() - s.duration(t)).abs() < 1e-12);
            assert!(distance(s.arm.fk([tr.position(0)[0], tr.position(0)[1]]), s.p0) < 1e-12);
            assert!((tr.position(0)[0] - q0[0]).abs() < 1e-12);
            let last = tr.len() - 1;
            assert!(distance(s.arm.fk([tr.position(last)[0], tr.position(last)[1]]), t) < 1e-12);
            assert!(tr.velocity(last).iter().all(|v| v.abs() < 1e-12));
            assert!(tr.position(last)[1] > 0.0, "elbow up");
        }
    }
}
