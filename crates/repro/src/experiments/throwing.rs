//! The simulated ball-throwing study, Section III-D, Table III and Fig. 10.
//!
//! The 2R arm stands with its base at (0, 1) m (x forward, y up, gravity -9.81 m/s^2 in y).
//! Every example throw releases the ball at the fixed configuration `Q_rel = (3.0, -1.2)` rad
//! with the slowest velocity that carries it through the target (eq 20), `qdot_rel = J^-1 v`.
//! The release time is `t_r = 0.45 + 0.02 x_t + 0.02 y_t` s and the movement lasts
//! `T = t_r + 0.45` s: a quintic from rest at `Q_start = Q_rel + (0.8, 0.8)` rad to
//! `(Q_rel, qdot_rel, 0)` at `t_r`, then a quintic to rest at `g = Q_rel + 0.5 (T - t_r) qdot_rel`
//! at `T`, sampled at about 2 ms. Targets lie on grids of 50, 25, 12.5 and 6.25 cm over
//! (1.2, 0.1)-(5.2, 2.1) m. The library (N = 50) generalizes `g`, `tau` and, as an extra output,
//! the release time by GPR. A generalized throw integrates the DMP from `Q_start` to the
//! estimated release time, releases the ball with the hand's position and velocity (forward
//! kinematics and `J qdot`), and its error is the horizontal miss where the descending ball
//! crosses the target height. Targets on a 2 cm grid are evaluated with ABM and with Euler.

use super::Outcome;
use crate::Settings;
use crate::arm2r::Arm2R;
use crate::error::{ReproError, Result};
use crate::eval::{AreaStat, Progress, integrate_to, par_map};
use crate::figures::{Figure, ThrowingVelocities, Velocities};
use crate::grid::{Rect, time_grid};
use crate::paper::table_iii;
use crate::report::{Area, Cell, Method, Report};
use crate::validation::{self, ValidationItem, evaluation_options, trajectory_curve};
use dmp::{
    BandwidthCurve, Example, Generalized, Integrator, LibraryConfig, Policy, QueryOptions,
    StartState, TaskLibrary, Trajectory, Variant, rollout,
};
use dmplab_robots::ballistics;
use dmplab_robots::throw::{Swing, Throw};
use serde_json::json;
use std::time::Instant;

/// The set-up of the throwing study.
#[derive(Debug, Clone, PartialEq)]
pub struct Throwing {
    pub arm: Arm2R,
    /// Release configuration (rad).
    pub q_rel: [f64; 2],
    /// `Q_start - Q_rel` (rad).
    pub start_offset: [f64; 2],
    /// Target area (m).
    pub area: Rect,
    /// Sampling and integration step (s).
    pub dt: f64,
    pub n_basis: usize,
}

impl Default for Throwing {
    fn default() -> Self {
        Self {
            arm: Arm2R::with_base([0.0, 1.0]),
            q_rel: [3.0, -1.2],
            start_offset: [0.8, 0.8],
            area: Rect::new([1.2, 0.1], [5.2, 2.1]),
            dt: 0.002,
            n_basis: 50,
        }
    }
}

impl Throwing {
    pub fn q_start(&self) -> [f64; 2] {
        [
            self.q_rel[0] + self.start_offset[0],
            self.q_rel[1] + self.start_offset[1],
        ]
    }

    /// Where the hand releases the ball in every example.
    pub fn release_point(&self) -> [f64; 2] {
        self.arm.fk(self.q_rel)
    }

    /// The example throw to `target` (2 joints): released at `Q_rel` with the minimum-speed
    /// velocity, `t_r = 0.45 + 0.02 x_t + 0.02 y_t`, follow-through `T - t_r` with
    /// `T = t_r + 0.45`.
    pub fn throw(&self, target: [f64; 2]) -> Result<Throw<2>> {
        let v = ballistics::min_speed_velocity(self.release_point(), target);
        let qd = crate::arm2r::mul(&self.arm.jacobian_inverse(self.q_rel)?, v);
        let t_r = 0.45 + 0.02 * target[0] + 0.02 * target[1];
        let big_t = t_r + 0.45;
        let swing = Swing {
            start: self.q_start(),
            release: self.q_rel,
            release_velocity: qd,
            release_time: t_r,
            follow_through: big_t - t_r,
        };
        Ok(Throw::new(target, v, &swing)?)
    }

    /// The joint trajectory of a throw, sampled uniformly over `[0, T]`.
    pub fn trajectory(&self, throw: &Throw<2>) -> Result<Trajectory> {
        let (steps, h) = time_grid(throw.duration, self.dt);
        Ok(throw.trajectory((0..=steps).map(|j| j as f64 * h).collect())?)
    }

    /// The examples of a training grid with spacing `spacing` (m); the release time is the one
    /// extra output.
    pub fn examples(&self, spacing: f64) -> Result<Vec<Example>> {
        self.area
            .grid(spacing)
            .into_iter()
            .map(|q| {
                let throw = self.throw(q)?;
                Ok(Example {
                    query: q.to_vec(),
                    trajectory: self.trajectory(&throw)?,
                    periodic: None,
                    extras: vec![throw.release_time],
                })
            })
            .collect()
    }

    pub fn library(&self, spacing: f64) -> Result<TaskLibrary> {
        Ok(TaskLibrary::new(
            self.examples(spacing)?,
            LibraryConfig::discrete(self.n_basis),
        )?)
    }

    /// Analytic throws at the in-between queries of a training grid.
    pub fn validation(&self, spacing: f64) -> Result<Vec<ValidationItem>> {
        self.area
            .in_between(spacing, validation::SUBDIVISIONS)
            .into_iter()
            .map(|q| {
                Ok(ValidationItem {
                    query: q.to_vec(),
                    reference: self.trajectory(&self.throw(q)?)?,
                })
            })
            .collect()
    }

    /// The validation curve of eq (18) on a training grid.
    pub fn bandwidth_curve(
        &self,
        library: &TaskLibrary,
        spacing: f64,
        candidates: &[f64],
    ) -> Result<BandwidthCurve> {
        trajectory_curve(library, &self.validation(spacing)?, candidates)
    }

    /// Executes a generalized throw at `target`: integrates to the estimated release time,
    /// releases the ball, returns the miss (m).
    pub fn miss(&self, answer: &Generalized, target: [f64; 2], method: Method) -> dmp::Result<f64> {
        let (Policy::Discrete(dmp), Some(&t_release)) = (&answer.policy, answer.extras.first())
        else {
            return Err(dmp::Error::Empty(
                "a throwing library generalizes to discrete DMPs with a release time",
            ));
        };
        let start = StartState::at_rest(&self.q_start());
        let end = integrate_to(dmp.clone(), method.integrator(), self.dt, t_release, &start)?;
        let q = [end.position[0], end.position[1]];
        let qd = [end.velocity[0], end.velocity[1]];
        Ok(ballistics::miss(
            self.arm.fk(q),
            self.arm.hand_velocity(q, qd),
            target,
        ))
    }

    /// Generalizes to `target` and throws.
    pub fn evaluate(
        &self,
        library: &TaskLibrary,
        target: [f64; 2],
        opts: &QueryOptions,
        method: Method,
    ) -> Result<f64> {
        Ok(self.miss(&library.generalize(&target, opts)?, target, method)?)
    }

    /// Joint velocities of a generalized throw up to its estimated release time (ABM, own
    /// goal at bandwidth `c`).
    fn generalized_velocities(
        &self,
        library: &TaskLibrary,
        q: [f64; 2],
        c: f64,
    ) -> Result<Velocities> {
        let answer = library.generalize(&q, &evaluation_options(Variant::OwnGoal, c))?;
        let Policy::Discrete(dmp) = answer.policy else {
            return Err(ReproError::Setup("discrete policy expected".into()));
        };
        let t_r = answer.extras[0];
        let (steps, h) = time_grid(t_r, self.dt);
        let out = rollout(
            dmp,
            Integrator::Abm4,
            h,
            steps,
            &StartState::at_rest(&self.q_start()),
        )?;
        Ok((0..out.len())
            .map(|j| (out.times[j], [out.velocity(j)[0], out.velocity(j)[1]]))
            .collect())
    }

    /// What Fig. 10 shows for the 50 cm library at bandwidth `c`: the training velocities up
    /// to release, the generalized ones at the 32 cell centres and at q = (2.95, 1.35) m, with
    /// the examples that made the latter.
    pub fn figure(&self, library: &TaskLibrary, c: f64) -> Result<ThrowingVelocities> {
        let spacing = 0.5;
        let targets = self.area.grid(spacing);
        let training: Vec<Velocities> = targets
            .iter()
            .map(|&t| {
                let th = self.throw(t)?;
                let tr = self.trajectory(&th)?;
                Ok((0..tr.len())
                    .take_while(|&j| tr.times()[j] <= th.release_time + 1e-12)
                    .map(|j| (tr.times()[j], [tr.velocity(j)[0], tr.velocity(j)[1]]))
                    .collect())
            })
            .collect::<Result<_>>()?;
        let centres = self.area.cell_centres(spacing);
        let generalized: Vec<Velocities> = centres
            .iter()
            .map(|&q| self.generalized_velocities(library, q, c))
            .collect::<Result<_>>()?;
        let probe = [2.95, 1.35];
        let probe_velocities = self.generalized_velocities(library, probe, c)?;
        let used = library
            .generalize(&probe, &evaluation_options(Variant::OwnGoal, c))?
            .used
            .iter()
            .map(|&(k, _)| k)
            .collect();
        Ok(ThrowingVelocities {
            training,
            targets,
            centres,
            generalized,
            probe,
            probe_velocities,
            used,
        })
    }
}

/// The bandwidth of the throwing study: chosen on the 50 cm grid (Fig. 11) by eq (18).
pub fn choose_bandwidth(
    setup: &Throwing,
    candidates: &[f64],
) -> Result<(TaskLibrary, BandwidthCurve)> {
    let library = setup.library(0.5)?;
    let curve = setup.bandwidth_curve(&library, 0.5, candidates)?;
    Ok((library, curve))
}

const METHODS: [Method; 2] = [Method::Abm, Method::Euler];

pub fn run(settings: &Settings, progress: &dyn Progress) -> Result<Outcome> {
    let setup = Throwing::default();
    let (coarse, curve) = choose_bandwidth(&setup, &settings.candidates())?;
    let c = curve.best;
    let step = settings.eval_step_cm.unwrap_or(2.0) / 100.0;
    let queries = setup.area.grid(step);
    let mut cells = vec![];
    let mut timings = serde_json::Map::new();
    let mut notes = vec![format!(
        "bandwidth c = {c:.1} chosen by the validation-set error (eq 18) on the 50 cm grid at {} in-between queries (local minima at {:?}; the paper found c ~ 2.2); used for every grid",
        setup.area.in_between(0.5, validation::SUBDIVISIONS).len(),
        curve.local_minima
    )];
    for &grid_cm in &settings.grids {
        let spacing = grid_cm / 100.0;
        let started = Instant::now();
        let library = if (grid_cm - 50.0).abs() < 1e-9 {
            coarse.clone()
        } else {
            setup.library(spacing)?
        };
        let build_s = started.elapsed().as_secs_f64();
        let inner = setup.area.inset(spacing);
        let label = format!("throwing: {grid_cm} cm grid ({} examples)", library.len());
        let results = par_map(&queries, settings.threads, &label, progress, |&q| {
            let mut out = [[0.0; 2]; 3];
            for (vi, v) in Variant::ALL.iter().enumerate() {
                let answer = library.generalize(&q, &evaluation_options(*v, c))?;
                for (mi, m) in METHODS.iter().enumerate() {
                    out[vi][mi] = setup.miss(&answer, q, *m)?;
                }
            }
            Ok::<_, ReproError>(out)
        });
        let mut stats = [[AreaStat::default(); 2]; 3];
        for (q, r) in queries.iter().zip(results) {
            let r = r?;
            for vi in 0..3 {
                for mi in 0..2 {
                    stats[vi][mi].add(100.0 * r[vi][mi], inner.contains(*q));
                }
            }
        }
        // Sanity: the generalized throw at the training targets themselves.
        let train = setup.area.grid(spacing);
        let train_miss = par_map(
            &train,
            settings.threads,
            "throwing: training targets",
            progress,
            |&q| {
                setup.evaluate(
                    &library,
                    q,
                    &evaluation_options(Variant::OwnGoal, c),
                    Method::Abm,
                )
            },
        );
        let mut train_stat = crate::eval::Stat::default();
        for m in train_miss {
            train_stat.add(100.0 * m?);
        }
        let paper = table_iii(grid_cm);
        for (vi, v) in Variant::ALL.iter().enumerate() {
            for (mi, m) in METHODS.iter().enumerate() {
                for area in Area::BOTH {
                    let s = stats[vi][mi].get(area);
                    let (pa, pm) = match (paper, m) {
                        (Some(p), Method::Abm) => {
                            (Some(p.abm_avg.get(area)), Some(p.abm_max.get(area)))
                        }
                        (Some(p), Method::Euler) => {
                            (Some(p.euler_avg.get(area)), Some(p.euler_max.get(area)))
                        }
                        _ => (None, None),
                    };
                    for (metric, paper, measured) in [
                        ("throw_avg_cm", pa, s.mean()),
                        ("throw_max_cm", pm, s.max()),
                    ] {
                        cells.push(
                            Cell::new("throwing", metric, paper, measured)
                                .area(area)
                                .integrator(*m)
                                .grid(grid_cm)
                                .variant(*v),
                        );
                    }
                }
            }
        }
        cells.push(
            Cell::new("throwing", "throw_train_max_cm", None, train_stat.max())
                .integrator(Method::Abm)
                .grid(grid_cm)
                .variant(Variant::OwnGoal),
        );
        let eval_s = started.elapsed().as_secs_f64() - build_s;
        timings.insert(
            format!("{grid_cm}"),
            json!({"examples": library.len(), "library_s": build_s, "evaluation_s": eval_s}),
        );
        notes.push(format!(
            "{grid_cm} cm grid: {} examples, library built in {build_s:.1} s, {} queries evaluated in {eval_s:.1} s; own-goal ABM miss at the training targets: max {:.3} cm",
            library.len(),
            queries.len(),
            train_stat.max()
        ));
    }
    let figures = if settings.figures() {
        vec![Figure::ThrowingVelocities(setup.figure(&coarse, c)?)]
    } else {
        vec![]
    };
    let report = Report {
        experiment: "throwing".into(),
        settings: json!({
            "base_m": setup.arm.base,
            "q_release_rad": setup.q_rel,
            "q_start_rad": setup.q_start(),
            "release_point_m": setup.release_point(),
            "release_time_s": "0.45 + 0.02 x_t + 0.02 y_t",
            "duration_s": "t_r + 0.45",
            "area_m": [setup.area.lo, setup.area.hi],
            "grids_cm": settings.grids,
            "dt_s": setup.dt,
            "n_basis": setup.n_basis,
            "gravity": ballistics::GRAVITY,
            "eval_step_m": step,
            "eval_queries": queries.len(),
            "bandwidth_c": c,
            "bandwidth_local_minima": curve.local_minima,
            "timings": timings,
        }),
        cells,
        figures: vec![],
        notes,
    };
    Ok(Outcome { report, figures })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn example_throws_meet_their_boundary_conditions_and_hit() {
        let s = Throwing::default();
        let release = s.release_point();
        for target in [[1.2, 0.1], [3.2, 1.1], [5.2, 2.1]] {
            let th = s.throw(target).unwrap();
            let start = th.at(0.0);
            let rel = th.at(th.release_time);
            let end = th.at(th.duration);
            for i in 0..2 {
                assert!((start[i].p - s.q_start()[i]).abs() < 1e-12 && start[i].v.abs() < 1e-12);
                assert!((rel[i].p - s.q_rel[i]).abs() < 1e-9);
                assert!((rel[i].v - th.joint_release_velocity[i]).abs() < 1e-9);
                assert!((end[i].p - th.goal[i]).abs() < 1e-9 && end[i].v.abs() < 1e-9);
            }
            let v = s
                .arm
                .hand_velocity([rel[0].p, rel[1].p], [rel[0].v, rel[1].v]);
            assert!(ballistics::miss(release, v, target) < 1e-9);
            let tr = s.trajectory(&th).unwrap();
            assert!((tr.duration() - th.duration).abs() < 1e-12);
        }
    }
}
