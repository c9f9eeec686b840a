//! The simulated periodic-pattern study, Section III-F, Figs. 13 and 14.
//!
//! Ten figure-8s of the 2R arm's hand, `x = 0.3 + 0.2 cos(Omega t)`,
//! `y = 0.4 + A sin(2 Omega t)` m, with `A = 0.10, 0.15, ..., 0.55` m and
//! `Omega(A) = pi (1.2 - A)` rad/s, converted to joint space by analytic inverse kinematics
//! (elbow up, velocities and accelerations analytic) and sampled at 100 Hz over five periods
//! (the "last five periods" of a demonstration: the analytic movement is periodic, so any five
//! will do). The query is A; GPR learns Omega and the attractor g (the mean joint position); the
//! shape weights come from the recursive procedure of Fig. 1 with lambda = 0.999.
//!
//! # Phase alignment
//! Every example's phase is `Omega_k t` (phase offset 0), so phase 0 is the same point of every
//! figure-8 (the right-most point, moving up). A generalized DMP (phase 0 at t = 0) is started
//! from the analytic joint state of the query's figure-8 at `t = 0` and compared, at the same
//! times, with the analytic figure-8 of the true `Omega(A)`: an error of the generalized
//! frequency therefore shows up as a growing phase lag, as it would on a robot. The error of a
//! query is the mean hand-position distance over periods 6 to 10 (steady state), sampled at
//! 100 Hz; the DMP is integrated with ABM at 1 ms.
//!
//! # Number of basis functions
//! Chosen as Section II-A prescribes: "increasing N until the desired reconstruction accuracy on
//! all example trajectories was achieved" ([`Periodic::choose_n_basis`]): the smallest N of
//! 25, 30, 40, 50, 60, 80, 100 whose one-shot fit (eq 5) reproduces every example with an eq (18)
//! error of at most [`FIT_TOLERANCE`] rad. That is N = 60, not the 25 one might expect: the
//! largest figure-8 (A = 0.55 m) passes 0.22 m from the shoulder, where the arm is nearly folded
//! and q1 swings quickly, and N = 25 reproduces it only to 8e-3 rad (8e-2 rad at worst). With
//! N >= 50 the generalization error no longer depends on N.

use super::Outcome;
use crate::Settings;
use crate::arm2r::{Arm2R, Cartesian, Elbow, JointState, distance};
use crate::error::{ReproError, Result};
use crate::eval::{Progress, par_map};
use crate::figures::{ErrorCurve, Figure, Figure8Errors, Figure8Library};
use crate::report::{Area, Cell, Report};
use crate::validation::{self, ValidationItem};
use dmp::{
    BandwidthCurve, Example, Integrator, LibraryConfig, PeriodicTiming, Policy, QueryOptions,
    StartState, TaskLibrary, Trajectory, Variant, rollout,
};
use serde_json::json;
use std::f64::consts::PI;

/// Required one-shot reproduction accuracy (eq 18, rad) of every example when choosing N:
/// 2e-4 rad moves the hand of the 0.6 + 0.6 m arm by at most 0.24 mm.
pub const FIT_TOLERANCE: f64 = 2e-4;

/// Candidate numbers of basis functions, in increasing order.
pub const N_LADDER: [usize; 7] = [25, 30, 40, 50, 60, 80, 100];

/// The set-up of the figure-8 study.
#[derive(Debug, Clone, PartialEq)]
pub struct Periodic {
    pub arm: Arm2R,
    pub centre: [f64; 2],
    pub x_amplitude: f64,
    /// Training amplitudes A (m).
    pub amplitudes: Vec<f64>,
    /// Sampling interval (s).
    pub sample_dt: f64,
    pub periods: usize,
    pub n_basis: usize,
    pub forgetting: f64,
    /// Integration substeps per sample.
    pub substeps: usize,
}

impl Default for Periodic {
    fn default() -> Self {
        Self {
            arm: Arm2R::paper(),
            centre: [0.3, 0.4],
            x_amplitude: 0.2,
            amplitudes: (0..10).map(|k| 0.10 + 0.05 * k as f64).collect(),
            sample_dt: 0.01,
            periods: 5,
            n_basis: 60,
            forgetting: 0.999,
            substeps: 10,
        }
    }
}

impl Periodic {
    /// `Omega(A) = pi (1.2 - A)` rad/s.
    pub fn omega(a: f64) -> f64 {
        PI * (1.2 - a)
    }

    /// The figure-8 of amplitude `a` at time `t`.
    pub fn cartesian(&self, a: f64, t: f64) -> Cartesian {
        let w = Self::omega(a);
        let (s1, c1) = (w * t).sin_cos();
        let (s2, c2) = (2.0 * w * t).sin_cos();
        let ax = self.x_amplitude;
        Cartesian {
            p: [self.centre[0] + ax * c1, self.centre[1] + a * s2],
            v: [-ax * w * s1, 2.0 * a * w * c2],
            a: [-ax * w * w * c1, -4.0 * a * w * w * s2],
        }
    }

    pub fn joint(&self, a: f64, t: f64) -> Result<JointState> {
        let c = self.cartesian(a, t);
        self.arm.to_joint(c.p, c.v, c.a, Elbow::Up)
    }

    /// Five periods of the joint-space figure-8 at 100 Hz.
    pub fn trajectory(&self, a: f64) -> Result<Trajectory> {
        let period = 2.0 * PI / Self::omega(a);
        let n = (self.periods as f64 * period / self.sample_dt).floor() as usize;
        let (mut t, mut p, mut v, mut acc) = (vec![], vec![], vec![], vec![]);
        for j in 0..=n {
            let time = j as f64 * self.sample_dt;
            let s = self.joint(a, time)?;
            t.push(time);
            p.extend(s.q);
            v.extend(s.qd);
            acc.extend(s.qdd);
        }
        Ok(Trajectory::new(t, 2, p, v, acc)?)
    }

    pub fn examples(&self) -> Result<Vec<Example>> {
        self.amplitudes
            .iter()
            .map(|&a| {
                Ok(Example {
                    query: vec![a],
                    trajectory: self.trajectory(a)?,
                    periodic: Some(PeriodicTiming {
                        omega: Self::omega(a),
                        phase_offset: 0.0,
                    }),
                    extras: vec![],
                })
            })
            .collect()
    }

    pub fn library(&self) -> Result<TaskLibrary> {
        Ok(TaskLibrary::new(
            self.examples()?,
            LibraryConfig::periodic(self.n_basis, self.forgetting),
        )?)
    }

    /// The worst one-shot reproduction error (eq 18, rad) over the examples with `n` basis
    /// functions.
    pub fn fit_error(&self, n: usize) -> Result<f64> {
        let mut worst: f64 = 0.0;
        for &a in &self.amplitudes {
            let tr = self.trajectory(a)?;
            let dmp = dmp::fit_periodic(
                &tr,
                dmp::PeriodicShape::new(n),
                Self::omega(a),
                0.0,
                dmp::Gains::default(),
            )?;
            worst = worst
                .max(dmp::trajectory_error(&Policy::Periodic(dmp), &tr, Integrator::Abm4)?.average);
        }
        Ok(worst)
    }

    /// The smallest N of [`N_LADDER`] that reproduces every example to [`FIT_TOLERANCE`]
    /// (Section II-A), with the errors seen on the way.
    pub fn choose_n_basis(&self) -> Result<(usize, Vec<(usize, f64)>)> {
        let mut tried = vec![];
        for n in N_LADDER {
            let e = self.fit_error(n)?;
            tried.push((n, e));
            if e <= FIT_TOLERANCE {
                return Ok((n, tried));
            }
        }
        Ok((N_LADDER[N_LADDER.len() - 1], tried))
    }

    /// The library's amplitude range.
    pub fn range(&self) -> (f64, f64) {
        (
            self.amplitudes[0],
            self.amplitudes[self.amplitudes.len() - 1],
        )
    }

    /// Validation items: the figure-8s at the quarter points between training amplitudes.
    pub fn validation(&self) -> Result<Vec<ValidationItem>> {
        let (lo, hi) = self.range();
        let step = self.amplitudes[1] - self.amplitudes[0];
        crate::grid::axis(lo, hi, step / validation::SUBDIVISIONS as f64)
            .into_iter()
            .filter(|a| {
                let u = (a - lo) / step;
                (u - u.round()).abs() > 1e-6
            })
            .map(|a| {
                Ok(ValidationItem {
                    query: vec![a],
                    reference: self.trajectory(a)?,
                })
            })
            .collect()
    }

    pub fn bandwidth_curve(
        &self,
        library: &TaskLibrary,
        candidates: &[f64],
    ) -> Result<BandwidthCurve> {
        validation::trajectory_curve(library, &self.validation()?, candidates)
    }

    /// Mean steady-state hand error (m) of the generalized figure-8 at amplitude `a`, and the
    /// generalized hand path over one steady-state period (for the figures).
    pub fn evaluate(
        &self,
        library: &TaskLibrary,
        a: f64,
        opts: &QueryOptions,
    ) -> Result<(f64, Vec<[f64; 2]>)> {
        let answer = library.generalize(&[a], opts)?;
        let Policy::Periodic(dmp) = answer.policy else {
            return Err(ReproError::Setup(
                "a periodic library generalizes to periodic DMPs".into(),
            ));
        };
        self.evaluate_dmp(dmp, a)
    }

    /// Mean steady-state hand error (m) of a periodic DMP against the analytic figure-8 of
    /// amplitude `a`, and its hand path over one steady-state period.
    pub fn evaluate_dmp(&self, dmp: dmp::PeriodicDmp, a: f64) -> Result<(f64, Vec<[f64; 2]>)> {
        let s0 = self.joint(a, 0.0)?;
        let start = StartState {
            position: s0.q.to_vec(),
            velocity: s0.qd.to_vec(),
        };
        let period = 2.0 * PI / Self::omega(a);
        let samples = (2.0 * self.periods as f64 * period / self.sample_dt).floor() as usize;
        let h = self.sample_dt / self.substeps as f64;
        let out = rollout(dmp, Integrator::Abm4, h, samples * self.substeps, &start)?;
        let first = (self.periods as f64 * period / self.sample_dt).ceil() as usize;
        let one_period = (period / self.sample_dt).ceil() as usize;
        let (mut sum, mut n, mut path) = (0.0, 0usize, vec![]);
        for j in first..=samples {
            let y = out.position(j * self.substeps);
            let hand = self.arm.fk([y[0], y[1]]);
            sum += distance(hand, self.cartesian(a, j as f64 * self.sample_dt).p);
            n += 1;
            if j - first <= one_period {
                path.push(hand);
            }
        }
        Ok((sum / n as f64, path))
    }

    /// What Fig. 13 shows: every example's hand path over one period (400 steps), its
    /// frequency, and the example in joint space.
    pub fn figure(&self) -> Result<Figure8Library> {
        let omegas: Vec<f64> = self.amplitudes.iter().map(|&a| Self::omega(a)).collect();
        let hand_paths = self
            .amplitudes
            .iter()
            .map(|&a| {
                let period = 2.0 * PI / Self::omega(a);
                (0..=400)
                    .map(|j| {
                        let p = self.cartesian(a, period * j as f64 / 400.0).p;
                        (p[0], p[1])
                    })
                    .collect()
            })
            .collect();
        let joints = self
            .amplitudes
            .iter()
            .map(|&a| self.trajectory(a))
            .collect::<Result<_>>()?;
        Ok(Figure8Library {
            amplitudes: self.amplitudes.clone(),
            omegas,
            hand_paths,
            joints,
        })
    }
}

pub fn run(settings: &Settings, progress: &dyn Progress) -> Result<Outcome> {
    let mut setup = Periodic::default();
    let (n_basis, tried) = setup.choose_n_basis()?;
    setup.n_basis = n_basis;
    let library = setup.library()?;
    let curve = setup.bandwidth_curve(&library, &settings.candidates())?;
    let c = curve.best;
    let (lo, hi) = setup.range();
    let step = settings.amplitude_step_cm.unwrap_or(1.0) / 100.0;
    let amplitudes = crate::grid::axis(lo, hi, step);
    let spacing = setup.amplitudes[1] - setup.amplitudes[0];
    let results = par_map(
        &amplitudes,
        settings.threads,
        "periodic: amplitudes",
        progress,
        |&a| {
            Variant::ALL
                .iter()
                .map(|v| setup.evaluate(&library, a, &validation::evaluation_options(*v, c)))
                .collect::<Result<Vec<_>>>()
        },
    );
    let results: Vec<Vec<(f64, Vec<[f64; 2]>)>> = results.into_iter().collect::<Result<_>>()?;
    let mut cells = vec![];
    let mut curves = vec![];
    for (vi, v) in Variant::ALL.iter().enumerate() {
        let errors_mm: Vec<f64> = results.iter().map(|r| 1000.0 * r[vi].0).collect();
        let (mut full, mut inner) = (crate::eval::Stat::default(), crate::eval::Stat::default());
        for (a, e) in amplitudes.iter().zip(&errors_mm) {
            cells.push(
                Cell::new("periodic", "periodic_mean_mm", None, *e)
                    .amplitude(*a)
                    .variant(*v),
            );
            full.add(*e);
            if *a >= lo + spacing - 1e-9 && *a <= hi - spacing + 1e-9 {
                inner.add(*e);
            }
        }
        for (area, s) in [(Area::Full, full), (Area::Inner, inner)] {
            cells.push(
                Cell::new("periodic", "periodic_avg_mm", None, s.mean())
                    .area(area)
                    .variant(*v),
            );
            cells.push(
                Cell::new("periodic", "periodic_max_mm", None, s.max())
                    .area(area)
                    .variant(*v),
            );
        }
        curves.push(ErrorCurve {
            name: v.name(),
            points: amplitudes.iter().copied().zip(errors_mm).collect(),
        });
    }
    let figures = if settings.figures() {
        vec![
            Figure::Figure8Library(setup.figure()?),
            Figure::Figure8Errors(Figure8Errors {
                training_amplitudes: setup.amplitudes.clone(),
                curves,
                hand_paths: results.iter().map(|r| r[0].1.clone()).collect(),
            }),
        ]
    } else {
        vec![]
    };
    let report = Report {
        experiment: "periodic".into(),
        settings: json!({
            "x_m": "0.3 + 0.2 cos(Omega t)",
            "y_m": "0.4 + A sin(2 Omega t)",
            "omega_rad_s": "pi (1.2 - A)",
            "training_amplitudes_m": setup.amplitudes,
            "sample_dt_s": setup.sample_dt,
            "periods": setup.periods,
            "n_basis": setup.n_basis,
            "n_basis_rule": format!("smallest N of {N_LADDER:?} with one-shot eq-18 error <= {FIT_TOLERANCE} rad on every example"),
            "n_basis_fit_errors_rad": tried,
            "forgetting": setup.forgetting,
            "integrator": "abm",
            "integration_dt_s": setup.sample_dt / setup.substeps as f64,
            "phase_alignment": "rollout from the analytic state at t = 0 (phase 0); compared with the analytic figure-8 of the true Omega(A) over periods 6-10",
            "amplitude_step_m": step,
            "bandwidth_c": c,
            "bandwidth_local_minima": curve.local_minima,
        }),
        cells,
        figures: vec![],
        notes: vec![format!(
            "bandwidth c = {c:.1} chosen by the validation-set error (eq 18) at {} in-between amplitudes (local minima at {:?}); inner = A in [{:.2}, {:.2}] m",
            setup.validation()?.len(),
            curve.local_minima,
            lo + spacing,
            hi - spacing
        )],
    };
    Ok(Outcome { report, figures })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figure_8_in_joint_space_is_consistent_and_n_60_fits_it() {
        let s = Periodic::default();
        for &a in &[0.10, 0.55] {
            // Periodic: back to the start after one period.
            let period = 2.0 * PI / Periodic::omega(a);
            let (j0, j1) = (s.joint(a, 0.0).unwrap(), s.joint(a, period).unwrap());
            assert!((j0.q[0] - j1.q[0]).abs() < 1e-9 && (j0.qd[1] - j1.qd[1]).abs() < 1e-9);
            let c = s.cartesian(a, 0.3);
            assert!(distance(s.arm.fk(s.joint(a, 0.3).unwrap().q), c.p) < 1e-12);
        }
        // N = 25 cannot represent the largest figure-8; the chosen N can.
        assert!(s.fit_error(25).unwrap() > 10.0 * FIT_TOLERANCE);
        assert!(s.fit_error(s.n_basis).unwrap() <= FIT_TOLERANCE);
    }
}
