//! Whether the uncertainty a library reports can be believed: the GPR predictive variances of
//! the goals and of tau (Section II-D, the covariance under eq 36, [`dmp::Generalized`]) against
//! the actual errors, on the seeded libraries (2R reaching and throwing, HOAP-3 reaching, CB-i
//! reaching without and with random vision noise).
//!
//! For every library the probes are queries the library was not taught: *in-between* queries
//! (the training grid refined twice, without its own points: cell centres and edge midpoints)
//! and *slightly outside* queries (a ring [`OUTSIDE`] training spacings outside the training
//! area, i.e. at eq (15) distance `OUTSIDE / c` from the nearest border example). The truth at
//! a probe is the teaching model's own movement there (the goal `g = y(T)` and `tau = T` of
//! Section II-A). A probe's error is inside the band when `|g_hat_i - g_i| <= 2 sigma_i` per
//! DOF (and likewise for tau); for reaching libraries also the hand position, by forward
//! kinematics of the generalized goal, against the band mapped through the arm's Jacobian.
//!
//! Not a table of the paper: the paper reports no variances. The numbers are in
//! docs/reproduction.md ("Calibration of the reported variance"), printed by
//! `dmplab repro calibration`.

use super::Outcome;
use super::reaching::Reaching;
use super::throwing::Throwing;
use crate::Settings;
use crate::arm2r::{Arm2R, Elbow};
use crate::error::Result;
use crate::eval::{DEG, Progress};
use crate::grid::Rect;
use crate::report::{Cell, Report};
use dmp::{
    Example, HyperUncertainty, Kernel, LibraryConfig, MeanFunction, NoiseModel, QueryOptions,
    TaskLibrary, VarianceCalibration,
};
use dmplab_robots::nalgebra::Vector3;
use dmplab_robots::vision::{PixelNoise, StereoVision};
use dmplab_robots::{CbiArm, Hoap3Reach, Kinematics, teach};
use serde_json::json;

/// How far outside the training area the outside probes lie, in training spacings (eq 15
/// distance `OUTSIDE / c` beyond the border examples).
pub const OUTSIDE: f64 = 0.25;

/// A query with the teaching model's movement there.
#[derive(Debug, Clone, PartialEq)]
pub struct Probe {
    pub query: Vec<f64>,
    /// `y(T)` of the true movement.
    pub goal: Vec<f64>,
    /// `T` of the true movement.
    pub tau: f64,
    /// The hand position the true movement ends at (reaching libraries).
    pub hand: Option<[f64; 3]>,
    pub outside: bool,
}

/// Forward kinematics and its Jacobian (3 x DOF, row-major) of a reaching library's arm.
pub type Hand = Box<dyn Fn(&[f64]) -> ([f64; 3], Vec<f64>) + Sync>;

/// One library with its probes.
pub struct CalibrationSet {
    pub name: String,
    pub examples: Vec<Example>,
    pub probes: Vec<Probe>,
    pub hand: Option<Hand>,
    /// N of the library (the seed's).
    pub n_basis: usize,
    /// Whether the examples' goals and durations are exact (the noise model a library author
    /// would pick, [`NoiseModel`]).
    pub exact: bool,
}

/// Coverage and width of the 2-sigma band over a set of probes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Band {
    /// Errors (probe x component) counted.
    pub count: usize,
    /// Of those, inside the band.
    pub inside: usize,
    /// Mean |error|.
    pub mean_error: f64,
    /// Mean half-width 2 sigma.
    pub mean_half_width: f64,
    /// Root mean square of error / sigma (1 for a calibrated Gaussian).
    pub rms_z: f64,
}

impl Band {
    pub fn coverage(&self) -> f64 {
        self.inside as f64 / self.count.max(1) as f64
    }

    /// `mean 2 sigma / mean |error|`: 2.5 for a calibrated Gaussian (`E|e| = 0.80 sigma`).
    pub fn width_ratio(&self) -> f64 {
        self.mean_half_width / self.mean_error
    }
}

#[derive(Default)]
struct BandSum {
    count: usize,
    inside: usize,
    error: f64,
    width: f64,
    z2: f64,
}

impl BandSum {
    fn add(&mut self, error: f64, variance: f64) {
        let sd = variance.max(0.0).sqrt();
        self.count += 1;
        if error.abs() <= 2.0 * sd {
            self.inside += 1;
        }
        self.error += error.abs();
        self.width += 2.0 * sd;
        self.z2 += if sd > 0.0 {
            (error / sd).powi(2)
        } else if error == 0.0 {
            0.0
        } else {
            f64::INFINITY
        };
    }

    fn band(&self) -> Band {
        let n = self.count.max(1) as f64;
        Band {
            count: self.count,
            inside: self.inside,
            mean_error: self.error / n,
            mean_half_width: self.width / n,
            rms_z: (self.z2 / n).sqrt(),
        }
    }
}

/// How the library's GPR is fitted and which variance is compared.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setup {
    pub noise: NoiseModel,
    pub calibration: VarianceCalibration,
    /// Compare the latent variance only (the reported variance without its fitted-noise term,
    /// which [`dmp::Generalized::goal_variance`] includes): what the band was before the
    /// noise was part of it.
    pub latent_only: bool,
    /// The covariance function (`None`: the library's default for the noise model,
    /// [`dmp::GpFitOptions::kernel`]).
    pub kernel: Option<Kernel>,
    /// The GP's mean function ([`dmp::GpFitOptions::mean`]).
    pub mean: MeanFunction,
    /// Whether the band includes the hyperparameters' uncertainty
    /// ([`dmp::GpFitOptions::hyper_uncertainty`]).
    pub hyper: HyperUncertainty,
}

impl Setup {
    /// The library defaults for the noise model `noise`: its kernel, the constant mean, no
    /// leave-one-out scaling, the hyperparameters' uncertainty in the band.
    pub fn default_for(noise: NoiseModel) -> Setup {
        Setup {
            noise,
            calibration: VarianceCalibration::Off,
            latent_only: false,
            kernel: None,
            mean: MeanFunction::Constant,
            hyper: HyperUncertainty::default(),
        }
    }
}

impl Setup {
    pub fn name(&self) -> String {
        let kernel = dmp::GpFitOptions {
            noise: self.noise,
            kernel: self.kernel,
            ..dmp::GpFitOptions::default()
        }
        .kernel_in_force();
        format!(
            "{}, {}{}{}{}{}",
            noise_name(self.noise),
            kernel.name(),
            match self.mean {
                MeanFunction::Constant => "",
                MeanFunction::Linear => ", linear mean",
            },
            match self.calibration {
                VarianceCalibration::Off => "",
                VarianceCalibration::LeaveOneOut => ", LOO-scaled",
            },
            match self.hyper {
                HyperUncertainty::PointEstimate => ", point estimate",
                HyperUncertainty::Laplace => ", Laplace",
            },
            if self.latent_only {
                ", latent only"
            } else {
                ""
            }
        )
    }
}

/// The result for one library, set-up and probe kind.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    pub library: String,
    pub setup: Setup,
    pub outside: bool,
    /// Goals, all DOFs pooled (radians).
    pub goal: Band,
    /// tau (s).
    pub tau: Band,
    /// Hand position, all axes pooled (m), for reaching libraries.
    pub hand: Option<Band>,
    /// The evidence: the log marginal likelihood of the goal GPs, summed over the DOFs.
    pub goal_log_evidence: f64,
}

/// Measures `set` with the given noise model: builds the library, generalizes to every probe
/// and compares the errors with the reported variances ([`dmp::Generalized::goal_variance`],
/// [`dmp::Generalized::timing_variance`]).
pub fn measure(set: &CalibrationSet, setup: Setup) -> Result<[Calibration; 2]> {
    let library = build(set, setup)?;
    let opts = QueryOptions::default();
    let extra: Vec<f64> = library
        .gp()
        .outputs()
        .iter()
        .map(|gp| {
            if setup.latent_only {
                -gp.variance_scale() * (gp.noise_variance() + gp.jitter())
            } else {
                0.0
            }
        })
        .collect();
    let d = library.dofs();
    let goal_log_evidence: f64 = library.gp().outputs()[..d]
        .iter()
        .map(dmp::Gp::log_marginal_likelihood)
        .sum();
    let mut sums: [(BandSum, BandSum, BandSum); 2] = Default::default();
    for probe in &set.probes {
        let answer = library.generalize(&probe.query, &opts)?;
        let (goal, tau) = goal_and_timing(&answer);
        let (g, t, h) = &mut sums[usize::from(probe.outside)];
        let variance: Vec<f64> = answer
            .goal_variance
            .iter()
            .zip(&extra)
            .map(|(v, e)| v + e)
            .collect();
        for ((mean, truth), var) in goal.iter().zip(&probe.goal).zip(&variance) {
            g.add(mean - truth, *var);
        }
        t.add(tau - probe.tau, answer.timing_variance + extra[d]);
        if let (Some(hand), Some(truth)) = (&set.hand, probe.hand) {
            let (at, jac) = hand(&goal);
            let dof = goal.len();
            for a in 0..3 {
                let row = &jac[a * dof..(a + 1) * dof];
                let var: f64 = row.iter().zip(&variance).map(|(j, v)| j * j * v).sum();
                h.add(at[a] - truth[a], var);
            }
        }
    }
    let result = |outside: bool| {
        let (g, t, h) = &sums[usize::from(outside)];
        Calibration {
            library: set.name.clone(),
            setup,
            outside,
            goal: g.band(),
            tau: t.band(),
            hand: set.hand.as_ref().map(|_| h.band()),
            goal_log_evidence,
        }
    };
    Ok([result(false), result(true)])
}

/// The library of `set` with noise model `noise` (otherwise the default configuration).
pub fn build(set: &CalibrationSet, setup: Setup) -> Result<TaskLibrary> {
    let mut config = LibraryConfig::discrete(set.n_basis);
    config.gp.noise = setup.noise;
    config.gp.variance_calibration = setup.calibration;
    config.gp.kernel = setup.kernel;
    config.gp.mean = setup.mean;
    config.gp.hyper_uncertainty = setup.hyper;
    Ok(TaskLibrary::new(set.examples.clone(), config)?)
}

/// The generalized goal and tau (or Omega) of an answer: the GPR means the policy was built
/// with.
fn goal_and_timing(answer: &dmp::Generalized) -> (Vec<f64>, f64) {
    use dmp::Primitive;
    match &answer.policy {
        dmp::Policy::Discrete(d) => (d.goal().to_vec(), d.tau()),
        dmp::Policy::Periodic(p) => (p.goal().to_vec(), p.omega()),
    }
}

/// In-between probes of the grid `area` / `spacing` (refined twice, training points left out)
/// and the ring [`OUTSIDE`] spacings outside it (at the refined grid's positions along each
/// side, and the four corners), as `(point, outside)`.
pub fn probe_points(area: Rect, spacing: f64) -> Vec<([f64; 2], bool)> {
    let mut out: Vec<([f64; 2], bool)> = area
        .in_between(spacing, 2)
        .into_iter()
        .map(|p| (p, false))
        .collect();
    let d = OUTSIDE * spacing;
    let ring = Rect::new(
        [area.lo[0] - d, area.lo[1] - d],
        [area.hi[0] + d, area.hi[1] + d],
    );
    let half = spacing / 2.0;
    let along = |lo: f64, hi: f64| crate::grid::axis(lo, hi, half);
    for x in along(area.lo[0], area.hi[0]) {
        out.push(([x, ring.lo[1]], true));
        out.push(([x, ring.hi[1]], true));
    }
    for y in along(area.lo[1], area.hi[1]) {
        out.push(([ring.lo[0], y], true));
        out.push(([ring.hi[0], y], true));
    }
    for corner in [
        ring.lo,
        ring.hi,
        [ring.lo[0], ring.hi[1]],
        [ring.hi[0], ring.lo[1]],
    ] {
        out.push((corner, true));
    }
    out
}

fn planar_hand(arm: Arm2R) -> Hand {
    Box::new(move |q: &[f64]| {
        let p = arm.fk([q[0], q[1]]);
        let j = arm.jacobian([q[0], q[1]]);
        (
            [p[0], p[1], 0.0],
            vec![j[0][0], j[0][1], j[1][0], j[1][1], 0.0, 0.0],
        )
    })
}

fn robot_hand<K: Kinematics + Sync + 'static>(kin: K) -> Hand {
    Box::new(move |q: &[f64]| {
        let (p, j) = kin.forward_and_jacobian(q);
        let dof = q.len();
        let mut rows = Vec::with_capacity(3 * dof);
        for a in 0..3 {
            rows.extend((0..dof).map(|k| j[(a, k)]));
        }
        ([p.x, p.y, p.z], rows)
    })
}

fn last_position(t: &dmp::Trajectory) -> Vec<f64> {
    t.position(t.len() - 1).to_vec()
}

/// The 2R reaching library of Section III-A (the `reaching` seed).
pub fn reaching() -> Result<CalibrationSet> {
    let setup = Reaching::default();
    let probes = probe_points(setup.area, setup.spacing)
        .into_iter()
        .map(|(p, outside)| {
            Ok(Probe {
                query: p.to_vec(),
                goal: setup.arm.ik(p, Elbow::Up)?.to_vec(),
                tau: setup.duration(p),
                hand: Some([p[0], p[1], 0.0]),
                outside,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(CalibrationSet {
        name: "reaching (2R, 10 cm grid)".into(),
        examples: setup.examples()?,
        probes,
        hand: Some(planar_hand(setup.arm)),
        n_basis: setup.n_basis,
        exact: true,
    })
}

/// Training grid of the `throwing` seed (m): Table III's 25 cm grid.
pub const THROWING_SPACING: f64 = 0.25;

/// The 2R throwing library of Section III-D on the 25 cm grid (the `throwing` seed).
pub fn throwing() -> Result<CalibrationSet> {
    let setup = Throwing::default();
    let probes = probe_points(setup.area, THROWING_SPACING)
        .into_iter()
        .map(|(p, outside)| {
            let throw = setup.throw(p)?;
            Ok(Probe {
                query: p.to_vec(),
                goal: throw.goal.to_vec(),
                tau: throw.duration,
                hand: None,
                outside,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(CalibrationSet {
        name: "throwing (2R, 25 cm grid)".into(),
        examples: setup.examples(THROWING_SPACING)?,
        probes,
        hand: None,
        n_basis: setup.n_basis,
        exact: true,
    })
}

/// The HOAP-3 reaching library of Section III-B (the `hoap-reach` seed): a 5 x 5 grid of 3 cm
/// in the plane x = 0.15 m.
pub fn hoap() -> Result<CalibrationSet> {
    let area = Rect::new(
        [teach::HOAP_TARGET_Y[0], teach::HOAP_TARGET_Z[0]],
        [teach::HOAP_TARGET_Y[1], teach::HOAP_TARGET_Z[1]],
    );
    let spacing = (area.hi[0] - area.lo[0]) / 4.0;
    let probes = probe_points(area, spacing)
        .into_iter()
        .map(|([y, z], outside)| {
            let target = Vector3::new(teach::HOAP_TARGET_X, y, z);
            let example = teach::hoap_reach_example(&target)?;
            Ok(Probe {
                query: example.query.clone(),
                goal: last_position(&example.trajectory),
                tau: example.trajectory.duration(),
                hand: Some([target.x, target.y, target.z]),
                outside,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(CalibrationSet {
        name: "HOAP-3 reaching (3 cm grid)".into(),
        examples: teach::hoap_reaching()?,
        probes,
        hand: Some(robot_hand(Hoap3Reach::new())),
        n_basis: 30,
        exact: true,
    })
}

/// The CB-i reaching library of Section III-C (the `humanoid-reach` seed): queries are what the
/// stereo vision sees. With `noisy` the vision also has its random error, the cameras' pixel
/// noise ([`PixelNoise::cbi`] seeded by `seed`; the seed library's, with
/// [`teach::HUMANOID_NOISE_SEED`]): every query, teaching and probe, is one noisy estimate, so
/// the examples are no longer on a grid and their goals are noisy functions of their queries
/// (the truth at a probe stays the reach to the object itself).
pub fn humanoid(noisy: bool, seed: u64) -> Result<CalibrationSet> {
    let vision = StereoVision::cbi();
    let (x, y) = teach::humanoid_query_area(&vision);
    let area = Rect::new([x[0], y[0]], [x[1], y[1]]);
    let spacing = [(x[1] - x[0]) / 4.0, (y[1] - y[0]) / 4.0];
    // The probe grid in "seen" space, per axis spacing: probe_points on the unit square.
    let unit = Rect::new([0.0, 0.0], [4.0, 4.0]);
    let mut noise = PixelNoise::cbi(seed);
    let seen = |target: &Vector3<f64>, noise: &mut PixelNoise| -> Vec<f64> {
        let estimate = if noisy {
            vision.estimate_noisy(&vision.look_at(target), target, noise)
        } else {
            teach::humanoid_query(&vision, target)
        };
        estimate.iter().copied().collect()
    };
    let probes = probe_points(unit, 1.0)
        .into_iter()
        .map(|([u, v], outside)| {
            let at = [area.lo[0] + u * spacing[0], area.lo[1] + v * spacing[1]];
            let target = teach::humanoid_target_seen_at(&vision, at)?;
            let trajectory = teach::humanoid_reach_trajectory(&target)?;
            Ok(Probe {
                query: seen(&target, &mut PixelNoise::new(0.0, 1.0, 0)),
                goal: last_position(&trajectory),
                tau: trajectory.duration(),
                hand: Some([target.x, target.y, target.z]),
                outside,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    // The seed library's teaching (the pixel noise's first draws), then the probes' draws.
    let examples = if noisy {
        teach::humanoid_reaching_noisy(&vision, &mut noise)?
    } else {
        teach::humanoid_reaching(&vision)?
    };
    let probes = probes
        .into_iter()
        .map(|p| Probe {
            query: seen(
                &Vector3::from_column_slice(&p.hand.expect("reach")),
                &mut noise,
            ),
            ..p
        })
        .collect();
    Ok(CalibrationSet {
        name: if noisy {
            format!("CB-i reaching, pixel noise {} px", PixelNoise::CBI_SD_PX)
        } else {
            "CB-i reaching, systematic vision error only".into()
        },
        examples,
        probes,
        hand: Some(robot_hand(CbiArm::new())),
        n_basis: 30,
        exact: !noisy,
    })
}

/// Every seeded library of the calibration study.
pub fn sets() -> Result<Vec<CalibrationSet>> {
    Ok(vec![
        reaching()?,
        throwing()?,
        hoap()?,
        humanoid(false, 0)?,
        humanoid(true, teach::HUMANOID_NOISE_SEED)?,
    ])
}

/// Runs the study: every library with the fitted noise model and, for the exact ones, with
/// [`NoiseModel::Exact`]; each with both covariance functions ([`Kernel`]) and the reported
/// variance (latent plus noise) with and without the leave-one-out calibration
/// ([`VarianceCalibration::LeaveOneOut`]), and the goal GPs' evidence of each fit.
pub fn run(_settings: &Settings, progress: &dyn Progress) -> Result<Outcome> {
    let sets = sets()?;
    progress.start("calibration", sets.len() as u64);
    let mut cells = vec![];
    let mut rows = vec![];
    for set in &sets {
        let models: &[NoiseModel] = if set.exact {
            &[NoiseModel::Fitted, NoiseModel::Exact]
        } else {
            &[NoiseModel::Fitted]
        };
        for &noise in models {
            for kernel in [Some(Kernel::SquaredExponential), Some(Kernel::Matern52)] {
                // The leave-one-out scaling with the constant mean only (it stays opt-in);
                // each with and without the hyperparameters' uncertainty.
                for (mean, calibration, hyper) in [
                    (
                        MeanFunction::Constant,
                        VarianceCalibration::Off,
                        HyperUncertainty::PointEstimate,
                    ),
                    (
                        MeanFunction::Constant,
                        VarianceCalibration::Off,
                        HyperUncertainty::Laplace,
                    ),
                    (
                        MeanFunction::Constant,
                        VarianceCalibration::LeaveOneOut,
                        HyperUncertainty::PointEstimate,
                    ),
                    (
                        MeanFunction::Linear,
                        VarianceCalibration::Off,
                        HyperUncertainty::PointEstimate,
                    ),
                    (
                        MeanFunction::Linear,
                        VarianceCalibration::Off,
                        HyperUncertainty::Laplace,
                    ),
                ] {
                    let setup = Setup {
                        noise,
                        calibration,
                        latent_only: false,
                        kernel,
                        mean,
                        hyper,
                    };
                    for c in measure(set, setup)? {
                        cells.extend(calibration_cells(&c));
                        rows.push(c);
                    }
                }
            }
        }
        progress.inc(1);
    }
    progress.finish();
    let report = Report {
        experiment: "calibration".into(),
        settings: json!({
            "band": "2 sigma of the GPR predictive variance (Generalized::goal_variance, timing_variance)",
            "in_between": "training grid refined twice, training points left out",
            "outside_spacings": OUTSIDE,
            "vision_pixel_noise_sd_px": PixelNoise::CBI_SD_PX,
            "vision_focal_px": PixelNoise::CBI_FOCAL_PX,
            "libraries": sets.iter().map(|s| json!({"name": s.name, "examples": s.examples.len(), "probes": s.probes.len()})).collect::<Vec<_>>(),
        }),
        cells,
        figures: vec![],
        notes: rows.iter().map(describe).collect(),
    };
    Ok(Outcome::without_figures(report))
}

fn noise_name(n: NoiseModel) -> &'static str {
    match n {
        NoiseModel::Fitted => "fitted",
        NoiseModel::Exact => "exact",
    }
}

fn calibration_cells(c: &Calibration) -> Vec<Cell> {
    let mut out = vec![];
    let mut push = |what: &str, b: &Band, scale: f64| {
        for (metric, value) in [
            ("coverage", b.coverage()),
            ("mean_error", b.mean_error * scale),
            ("mean_half_width", b.mean_half_width * scale),
        ] {
            let mut cell = Cell::new("calibration", &format!("{what}_{metric}"), None, value)
                .study(&c.library)
                .criterion(&c.setup.name());
            cell.example = Some(if c.outside { "outside" } else { "in-between" }.into());
            out.push(cell);
        }
    };
    push("goal_deg", &c.goal, DEG);
    push("tau_s", &c.tau, 1.0);
    if let Some(h) = &c.hand {
        push("hand_mm", h, 1000.0);
    }
    out
}

/// One line per row: coverage and widths.
pub fn describe(c: &Calibration) -> String {
    let band = |b: &Band, scale: f64, unit: &str| {
        format!(
            "{:5.1} % inside, |e| {:.3} {unit}, 2 sd {:.3} {unit} (x{:.1}), rms z {:.2}",
            100.0 * b.coverage(),
            b.mean_error * scale,
            b.mean_half_width * scale,
            b.width_ratio(),
            b.rms_z
        )
    };
    let mut s = format!(
        "{} [{}] {}: goal {}; tau {}; goal evidence {:.1}",
        c.library,
        c.setup.name(),
        if c.outside { "outside" } else { "in-between" },
        band(&c.goal, DEG, "deg"),
        band(&c.tau, 1000.0, "ms"),
        c.goal_log_evidence,
    );
    if let Some(h) = &c.hand {
        s.push_str(&format!("; hand {}", band(h, 1000.0, "mm")));
    }
    s
}

/// The goal and tau noise the CB-i pixel noise causes in the seed library: the vision's
/// estimate `q = s(t) + e` of an object at `t` on the table is off by `e ~ N(0, S_k)` (the pixel
/// noise through the triangulation, linearized: `S_k = sd^2 D D^T` with `D` the estimate's
/// derivatives with respect to the four image errors, central differences), while the goal is
/// `g(t)`. The least a library can be off by is the error of the best (generalized least
/// squares) estimate of `t` from `q`, covariance `(J^T S_k^-1 J)^-1` with `J = ds/dt` (3 x 2):
/// an output's noise variance is `grad g (J^T S^-1 J)^-1 grad g^T` at each teaching target.
/// Per output (goals, then tau) the root mean over the targets: the homoscedastic noise a GP
/// should fit. Derivatives by central differences (1 mm on the table, 1e-6 rad in the image).
pub fn humanoid_output_noise() -> Result<Vec<f64>> {
    use dmplab_robots::nalgebra::{Matrix2, Matrix3, SMatrix};
    let vision = StereoVision::cbi();
    let sd = PixelNoise::cbi(0).sd_rad();
    let targets = teach::humanoid_teaching_targets(&vision)?;
    let outputs = |t: &Vector3<f64>| -> Result<Vec<f64>> {
        let trajectory = teach::humanoid_reach_trajectory(t)?;
        let mut out = last_position(&trajectory);
        out.push(trajectory.duration());
        Ok(out)
    };
    let (h, a) = (1e-3, 1e-6);
    let mut sum: Vec<f64> = vec![];
    for (target, _) in &targets {
        let head = vision.look_at(target);
        let mut d = SMatrix::<f64, 3, 4>::zeros();
        for k in 0..4 {
            let mut plus = [[0.0; 2]; 2];
            plus[k / 2][k % 2] = a;
            let mut minus = plus;
            minus[k / 2][k % 2] = -a;
            let diff = vision.estimate_with_errors(&head, target, plus)
                - vision.estimate_with_errors(&head, target, minus);
            d.set_column(k, &(diff / (2.0 * a)));
        }
        let cov: Matrix3<f64> = d * d.transpose() * (sd * sd);
        let mut j = SMatrix::<f64, 3, 2>::zeros();
        let mut grads: Vec<[f64; 2]> = vec![];
        for (col, axis) in [Vector3::x(), Vector3::y()].into_iter().enumerate() {
            let (p, m) = (target + axis * h, target - axis * h);
            let ds = teach::humanoid_query(&vision, &p) - teach::humanoid_query(&vision, &m);
            j.set_column(col, &(ds / (2.0 * h)));
            let (gp, gm) = (outputs(&p)?, outputs(&m)?);
            grads.resize(gp.len(), [0.0; 2]);
            for (g, (x, y)) in grads.iter_mut().zip(gp.iter().zip(&gm)) {
                g[col] = (x - y) / (2.0 * h);
            }
        }
        let info: Matrix2<f64> = j.transpose()
            * cov
                .try_inverse()
                .ok_or_else(|| crate::error::ReproError::Setup("singular vision noise".into()))?
            * j;
        let t_cov = info
            .try_inverse()
            .ok_or_else(|| crate::error::ReproError::Setup("singular vision information".into()))?;
        sum.resize(grads.len(), 0.0);
        for (s, g) in sum.iter_mut().zip(&grads) {
            let g = dmplab_robots::nalgebra::Vector2::new(g[0], g[1]);
            *s += (g.transpose() * t_cov * g)[(0, 0)];
        }
    }
    Ok(sum
        .iter()
        .map(|s| (s / targets.len() as f64).sqrt())
        .collect())
}

#[cfg(test)]
#[path = "calibration_tests.rs"]
mod tests;
