//! One coaching session's learning, sample by sample (Section II-A, last paragraphs): input
//! checks that turn bad teacher samples into typed faults, the online learner (adaptive Fourier
//! oscillator, eq 4 targets with tau = 1 / Omega, RLS of eqs 8-9), the signals that decide when
//! the estimate is usable, and the record of recent samples that stop stores.
//!
//! Pure (no I/O, no clock): the service hands it samples and reads its state. After the
//! warm-up, [`Coaching::absorb`] does not allocate.

use crate::record::Record;
use crate::settings::Settings;
use dmp::{
    FiniteDifferences, OnlinePeriodicConfig, OnlinePeriodicLearner, PeriodicDmp, PeriodicShape,
    Weights, forcing_target,
};
use dmplab_common::wire::error;
use dmplab_proto::v1::{self, CoachState, ErrorCode, TeacherFaultKind};
use std::f64::consts::TAU as TWO_PI;

/// A teacher sample that was refused (or, for a gap, absorbed with a warning).
#[derive(Debug, Clone, PartialEq)]
pub struct Fault {
    pub kind: TeacherFaultKind,
    pub error: v1::Error,
    pub time: f64,
    pub seq: u64,
}

impl Fault {
    pub fn new(kind: TeacherFaultKind, message: String, field: &str, time: f64, seq: u64) -> Self {
        let code = match kind {
            TeacherFaultKind::Malformed => ErrorCode::Malformed,
            _ => ErrorCode::InvalidArgument,
        };
        Self {
            kind,
            error: error(code, message, field),
            time,
            seq,
        }
    }

    pub fn to_wire(&self) -> v1::TeacherFault {
        v1::TeacherFault {
            kind: self.kind as i32,
            error: Some(self.error.clone()),
            time: dmplab_common::finite::finite_for_wire(self.time),
            seq: self.seq,
        }
    }
}

/// What became of an accepted sample.
#[derive(Debug, Clone, PartialEq)]
pub enum Absorbed {
    /// Absorbed.
    Sample,
    /// Older than the newest sample, within the reorder window: dropped, counted as late.
    Late,
    /// Absorbed after a silence longer than `max_gap`: the oscillator steps over the gap as one
    /// nominal step, the record restarts and the estimate must become usable again.
    Gap(Fault),
}

/// The learner once the warm-up chose its lead DOF and coupling.
#[derive(Debug, Clone)]
struct Learner {
    learner: OnlinePeriodicLearner,
    differences: FiniteDifferences,
    /// Time of the previous sample pushed into `differences` and of the one before: the
    /// learner absorbs the middle sample of the stencil.
    previous: [f64; 2],
    /// Time of the sample the learner absorbed last (its phase is `learner.phase()`).
    learnt_time: f64,
    /// Nominal sample period (median of the warm-up), for the step over a gap.
    nominal_dt: f64,
    row: Vec<f64>,
    /// The learner sees `(y - center) / scale` (see [`Coaching::start_learner`]).
    center: Vec<f64>,
    scale: f64,
    scaled: Vec<f64>,
    target_mean: Vec<f64>,
    /// Exponential averages (time constant 1 s) of the squared a-posteriori RLS error and of
    /// the targets' squared deviation from their mean, summed over DOFs.
    error_power: f64,
    target_power: f64,
    cycles_at_reset: u64,
}

/// Omega samples every 50 ms over the last second and a bit, for its recent change.
#[derive(Debug, Clone)]
struct OmegaHistory {
    entries: [(f64, f64); 32],
    head: usize,
    len: usize,
}

impl OmegaHistory {
    const EVERY: f64 = 0.05;

    fn new() -> Self {
        Self {
            entries: [(0.0, 0.0); 32],
            head: 0,
            len: 0,
        }
    }

    fn push(&mut self, t: f64, omega: f64) {
        if self.len > 0 && t - self.entries[self.head].0 < Self::EVERY {
            return;
        }
        self.head = (self.head + 1) % self.entries.len();
        self.entries[self.head] = (t, omega);
        self.len = (self.len + 1).min(self.entries.len());
    }

    /// Largest relative deviation of Omega over the last second from `omega` at `t`, and
    /// whether the history covers that second.
    fn change(&self, t: f64, omega: f64) -> (f64, bool) {
        let mut change = 0.0f64;
        let mut covered = false;
        for k in 0..self.len {
            let (ti, wi) = self.entries[(self.head + self.entries.len() - k) % self.entries.len()];
            if ti < t - 1.0 {
                covered = true;
                break;
            }
            change = change.max(((omega - wi) / omega).abs());
        }
        (change, covered)
    }

    fn clear(&mut self) {
        self.len = 0;
    }
}

/// One coaching session's learning state; see the module docs.
#[derive(Debug, Clone)]
pub struct Coaching {
    settings: Settings,
    teacher_dofs: Vec<String>,
    /// The sample's positions in teacher-DOF order.
    scratch: Vec<f64>,
    warmup: Vec<(f64, Vec<f64>)>,
    learner: Option<Learner>,
    record: Record,
    omega_history: OmegaHistory,
    last_time: Option<f64>,
    last_seq: u64,
    usable: bool,
    samples: u64,
    dropped: u64,
    late: u64,
    faults: u64,
}

impl Coaching {
    /// A session for a teacher with `teacher_dofs`, keeping at most `max_samples` samples.
    pub fn new(settings: Settings, teacher_dofs: Vec<String>, max_samples: usize) -> Self {
        let dofs = teacher_dofs.len();
        Self {
            record: Record::new(dofs, max_samples),
            scratch: vec![0.0; dofs],
            warmup: Vec::new(),
            learner: None,
            omega_history: OmegaHistory::new(),
            last_time: None,
            last_seq: 0,
            usable: false,
            samples: 0,
            dropped: 0,
            late: 0,
            faults: 0,
            settings,
            teacher_dofs,
        }
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    pub fn dofs(&self) -> usize {
        self.teacher_dofs.len()
    }

    /// Counts a sample the service refused before it got here (one that did not decode): a
    /// fault, and a dropped sample unless the teacher numbers its samples (then the gap in the
    /// numbers counts it, once).
    pub fn count_fault(&mut self) {
        self.faults += 1;
        if self.last_seq == 0 {
            self.dropped += 1;
        }
    }

    /// Checks and absorbs one teacher sample; a refused sample changes nothing but the counters.
    pub fn absorb(&mut self, sample: &v1::TeacherSample) -> Result<Absorbed, Box<Fault>> {
        let result = self.absorb_inner(sample);
        match &result {
            Err(_) => {
                self.faults += 1;
                self.dropped += 1;
                // Its number is not missing: it was dropped (counted here, once).
                self.last_seq = self.last_seq.max(sample.seq);
            }
            Ok(Absorbed::Gap(_)) => self.faults += 1,
            Ok(Absorbed::Late) => self.late += 1,
            Ok(Absorbed::Sample) => {}
        }
        result
    }

    fn absorb_inner(&mut self, s: &v1::TeacherSample) -> Result<Absorbed, Box<Fault>> {
        let (t, seq) = (s.time, s.seq);
        let fault =
            |kind, message: String, field: &str| Box::new(Fault::new(kind, message, field, t, seq));
        let dofs = self.dofs();
        if s.positions.len() != dofs {
            return Err(fault(
                TeacherFaultKind::DofCount,
                format!(
                    "{} positions for the session's {dofs} teacher DOFs",
                    s.positions.len()
                ),
                "positions",
            ));
        }
        if s.dof_names.is_empty() {
            self.scratch.copy_from_slice(&s.positions);
        } else {
            if s.dof_names.len() != dofs {
                return Err(fault(
                    TeacherFaultKind::DofCount,
                    format!("{} DOF names for {dofs} positions", s.dof_names.len()),
                    "dof_names",
                ));
            }
            for (name, &p) in s.dof_names.iter().zip(&s.positions) {
                match self.teacher_dofs.iter().position(|n| n == name) {
                    Some(i) => self.scratch[i] = p,
                    None => {
                        return Err(fault(
                            TeacherFaultKind::UnknownDof,
                            format!(
                                "the session has no teacher DOF {name:?} (DOFs: {})",
                                self.teacher_dofs.join(", ")
                            ),
                            "dof_names",
                        ));
                    }
                }
            }
        }
        if !t.is_finite() {
            return Err(fault(
                TeacherFaultKind::NonFinite,
                format!("time = {t} is not a finite number"),
                "time",
            ));
        }
        if let Some((i, v)) = s.positions.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(fault(
                TeacherFaultKind::NonFinite,
                format!("positions[{i}] = {v} is not a finite number"),
                "positions",
            ));
        }
        let mut gap = None;
        if let Some(last) = self.last_time {
            if t <= last {
                if last - t <= self.settings.reorder_window {
                    return Ok(Absorbed::Late);
                }
                return Err(fault(
                    TeacherFaultKind::TimeBackwards,
                    format!(
                        "time {t} s is {:.3} s before the newest sample's {last} s (more than the reorder window {} s)",
                        last - t,
                        self.settings.reorder_window
                    ),
                    "time",
                ));
            }
            if t - last > self.settings.max_gap {
                gap = Some(*fault(
                    TeacherFaultKind::Gap,
                    format!(
                        "{:.3} s without a sample (more than max_gap = {} s): the record restarts",
                        t - last,
                        self.settings.max_gap
                    ),
                    "time",
                ));
            }
        }
        // Accepted from here on.
        if seq > 0 {
            // Missing numbers count as dropped, those before the first received one too.
            if seq > self.last_seq + 1 {
                self.dropped += seq - self.last_seq - 1;
            }
            self.last_seq = self.last_seq.max(seq);
        }
        self.last_time = Some(t);
        self.samples += 1;
        self.feed(t, gap.is_some(), true);
        Ok(match gap {
            Some(f) => Absorbed::Gap(f),
            None => Absorbed::Sample,
        })
    }

    /// The positions in `scratch` at time `t`, after a gap when `gap`; into the record too
    /// when `record` (not when the warm-up is replayed: it was recorded as it arrived).
    fn feed(&mut self, t: f64, gap: bool, record: bool) {
        if gap {
            self.usable = false;
            self.record.clear();
            self.omega_history.clear();
        }
        if record {
            self.record.push(t, &self.scratch);
        }
        if self.learner.is_none() {
            if gap {
                self.warmup.clear();
            }
            self.warmup.push((t, self.scratch.clone()));
            let span = t - self.warmup[0].0;
            let warmup = self
                .settings
                .warmup
                .max((TWO_PI / self.settings.initial_omega).min(5.0));
            if (span >= warmup && self.warmup.len() >= 8) || self.warmup.len() >= 10_000 {
                self.start_learner();
            }
            return;
        }
        let l = self.learner.as_mut().expect("checked above");
        if gap {
            l.differences = FiniteDifferences::new(self.scratch.len());
            l.cycles_at_reset = l.learner.cycles();
        }
        let dt = if gap || !l.previous[1].is_finite() || l.previous[1] >= t {
            l.nominal_dt
        } else {
            t - l.previous[1]
        };
        let middle = l.previous[1];
        l.previous = [l.previous[1], t];
        for ((u, y), c) in l.scaled.iter_mut().zip(&self.scratch).zip(&l.center) {
            *u = (y - c) / l.scale;
        }
        let Ok(Some(d)) = l.differences.push(dt, &l.scaled) else {
            return;
        };
        // Checked finite above; an RLS overflow leaves the weights as they were.
        if l.learner
            .update(d.dt, d.position, d.velocity, d.acceleration)
            .is_err()
        {
            return;
        }
        l.learnt_time = middle;
        let omega = l.learner.omega();
        // The a-posteriori error of eq (9) against the g-free targets the learner fits.
        let gains = l.learner.config().gains;
        let n = l.learner.basis().len();
        l.learner.basis().row(l.learner.phase(), &mut l.row);
        let w = l.learner.rls().weights_slice();
        let alpha = (d.dt / 1.0).min(1.0);
        let (mut e2, mut f2) = (0.0, 0.0);
        for k in 0..d.position.len() {
            let target = forcing_target(
                &gains,
                1.0 / omega,
                0.0,
                d.position[k],
                d.velocity[k],
                d.acceleration[k],
            );
            let predicted: f64 = l
                .row
                .iter()
                .zip(&w[k * n..(k + 1) * n])
                .map(|(x, w)| x * w)
                .sum();
            e2 += (target - predicted).powi(2);
            l.target_mean[k] += alpha * (target - l.target_mean[k]);
            f2 += (target - l.target_mean[k]).powi(2);
        }
        l.error_power += alpha * (e2 - l.error_power);
        l.target_power += alpha * (f2 - l.target_power);
        self.omega_history.push(middle, omega);
        self.record
            .trim(2.0 * self.settings.store_periods as f64 * TWO_PI / omega.max(0.1) + 1.0);
        if !self.usable && self.usable_now().is_ok() {
            self.usable = true;
        }
    }

    /// Chooses the lead DOF (widest range in the warm-up), sets lambda from the memory and the
    /// median sample period, then replays the warm-up.
    ///
    /// The learner is fed `u = (y - c) / A`, with c the warm-up mean of each DOF and A the lead
    /// DOF's half range: the adaptive oscillator's gains (`EstimatorConfig::fourier`) are tuned
    /// for a signal of unit amplitude around zero, and its coupling sees `K e`, which scales
    /// with the signal and its offset. This is exact for the DMP: the targets of eq (4) and
    /// the RLS solution are linear in y, and the goal shift of the weights cancels an offset
    /// (`w0 - alpha_z beta_z g / r` is the same for y and y - c), so the DMP of y has the
    /// weights `A w_u` and the goal `A g_u + c` ([`Coaching::dmp`]).
    fn start_learner(&mut self) {
        let dofs = self.dofs();
        let mut lo = vec![f64::INFINITY; dofs];
        let mut hi = vec![f64::NEG_INFINITY; dofs];
        for (_, y) in &self.warmup {
            for d in 0..dofs {
                lo[d] = lo[d].min(y[d]);
                hi[d] = hi[d].max(y[d]);
            }
        }
        let (lead, range) = (0..dofs)
            .map(|d| (d, hi[d] - lo[d]))
            .fold((0, 0.0), |best, c| if c.1 > best.1 { c } else { best });
        let amplitude = (0.5 * range).max(1e-9);
        let center: Vec<f64> = (0..dofs)
            .map(|d| self.warmup.iter().map(|(_, y)| y[d]).sum::<f64>() / self.warmup.len() as f64)
            .collect();
        let mut steps: Vec<f64> = self.warmup.windows(2).map(|w| w[1].0 - w[0].0).collect();
        steps.sort_by(f64::total_cmp);
        let nominal_dt = steps
            .get(steps.len() / 2)
            .copied()
            .unwrap_or(0.01)
            .max(1e-6);
        let mut config = OnlinePeriodicConfig::new(dofs, self.settings.initial_omega);
        config.lead_dof = lead;
        config.shape = PeriodicShape::new(self.settings.n_basis);
        config.lambda = (1.0 - nominal_dt / self.settings.memory).clamp(0.5, 1.0);
        if let dmp::EstimatorConfig::Fourier { coupling, eta, .. } = &mut config.estimator {
            *coupling = self.settings.coupling;
            *eta = self.settings.eta;
        }
        let learner = match OnlinePeriodicLearner::new(config) {
            Ok(l) => l,
            Err(_) => return,
        };
        let n = learner.basis().len();
        self.learner = Some(Learner {
            learner,
            differences: FiniteDifferences::new(dofs),
            previous: [f64::NEG_INFINITY; 2],
            learnt_time: f64::NAN,
            nominal_dt,
            row: vec![0.0; n],
            center,
            scale: amplitude,
            scaled: vec![0.0; dofs],
            target_mean: vec![0.0; dofs],
            error_power: 0.0,
            target_power: 0.0,
            cycles_at_reset: 0,
        });
        let warmup = std::mem::take(&mut self.warmup);
        // The record holds the warm-up samples already.
        for (t, y) in &warmup {
            self.scratch.copy_from_slice(y);
            self.feed(*t, false, false);
        }
    }

    /// Why the estimate is not usable yet, or Ok: at least `usable_cycles` full cycles of the
    /// estimated phase since the start (or the last gap), Omega's relative change over the
    /// last second below `usable_omega_change` (with a second of history), and the relative RLS
    /// residual below `usable_residual`.
    pub fn usable_now(&self) -> Result<(), String> {
        let Some(l) = &self.learner else {
            return Err("warming up (choosing the lead DOF)".into());
        };
        let cycles = l.learner.cycles() - l.cycles_at_reset;
        if cycles < self.settings.usable_cycles {
            return Err(format!(
                "{cycles} of {} cycles seen",
                self.settings.usable_cycles
            ));
        }
        let (change, covered) = self.omega_history.change(l.learnt_time, l.learner.omega());
        if !covered || change >= self.settings.usable_omega_change {
            return Err(format!(
                "Omega still changing ({:.2} % over the last second)",
                100.0 * change
            ));
        }
        let residual = self.residual();
        if residual.is_nan() || residual >= self.settings.usable_residual {
            return Err(format!("RLS residual {residual:.3} too large"));
        }
        Ok(())
    }

    /// Whether the estimate is usable (latched until a gap; see [`Coaching::usable_now`]).
    pub fn usable(&self) -> bool {
        self.usable
    }

    /// Relative RLS residual (see `CoachStatus.residual`); NaN before the learner runs.
    pub fn residual(&self) -> f64 {
        match &self.learner {
            Some(l) if l.target_power > 0.0 => (l.error_power / l.target_power).sqrt(),
            _ => f64::NAN,
        }
    }

    /// The current estimate (eq 2: w, Omega, g, phase of the newest absorbed sample), in the
    /// teacher's units (the learner sees them centred and scaled, see `Coaching::start_learner`).
    pub fn dmp(&self) -> Option<PeriodicDmp> {
        let l = self.learner.as_ref()?;
        let u = l.learner.dmp().ok()?;
        let n = u.basis().len();
        let weights: Vec<f64> = u.weights().as_slice().iter().map(|w| w * l.scale).collect();
        let goal: Vec<f64> = dmp::Primitive::goal(&u)
            .iter()
            .zip(&l.center)
            .map(|(g, c)| g * l.scale + c)
            .collect();
        PeriodicDmp::new(
            *dmp::Primitive::gains(&u),
            u.basis().clone(),
            Weights::from_dof_major(n, weights).ok()?,
            goal,
            u.omega(),
            u.phi0(),
        )
        .ok()
    }

    pub fn omega(&self) -> f64 {
        self.learner
            .as_ref()
            .map_or(self.settings.initial_omega, |l| l.learner.omega())
    }

    /// Phase of the newest absorbed sample and that sample's time.
    pub fn phase(&self) -> (f64, f64) {
        self.learner
            .as_ref()
            .map_or((0.0, f64::NAN), |l| (l.learner.phase(), l.learnt_time))
    }

    /// The lead DOF the warm-up chose.
    pub fn lead_dof(&self) -> Option<usize> {
        self.learner.as_ref().map(|l| l.learner.config().lead_dof)
    }

    pub fn record(&self) -> &Record {
        &self.record
    }

    /// Teacher time of the newest accepted sample.
    pub fn time(&self) -> Option<f64> {
        self.last_time
    }

    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// The status message of this session (counters, estimate, state); the service adds the
    /// session's names, publishing counters and delays.
    pub fn status(&self) -> v1::CoachStatus {
        let finite = dmplab_common::finite::finite_for_wire;
        let (omega, (phase, t)) = (self.omega(), self.phase());
        let (change, _) = if self.learner.is_some() {
            self.omega_history.change(t, omega)
        } else {
            (0.0, false)
        };
        let residual = self.residual();
        v1::CoachStatus {
            state: if self.usable {
                CoachState::Usable
            } else {
                CoachState::Learning
            } as i32,
            time: finite(self.last_time.unwrap_or(0.0)),
            omega: finite(omega),
            omega_change: finite(change),
            residual: if residual.is_finite() { residual } else { 0.0 },
            samples: self.samples,
            dropped: self.dropped,
            late: self.late,
            faults: self.faults,
            phase: finite(phase),
            cycles: self
                .learner
                .as_ref()
                .map_or(0, |l| l.learner.cycles() - l.cycles_at_reset),
            message: match self.usable_now() {
                Ok(()) => String::new(),
                Err(why) if !self.usable => why,
                Err(_) => String::new(),
            },
            ..Default::default()
        }
    }
}

#[cfg(test)]
mod tests;
