//! A coaching session's options (`CoachOptions` on the wire) with their defaults, and the
//! session's start request validated: ids, the query, the teacher's DOFs and the joints they
//! drive.

use dmplab_common::wire::error;
use dmplab_proto::keys;
use dmplab_proto::v1::{self, ErrorCode};
use std::f64::consts::PI;

/// The tuning of one session; [`Settings::from_wire`] fills a zero `CoachOptions` field with
/// the default named on the field.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// First guess of Omega (rad/s).
    pub initial_omega: f64,
    /// Basis functions N of eq (27).
    pub n_basis: usize,
    /// RLS memory (s): lambda = 1 - dt / memory per sample, dt the nominal sample period.
    pub memory: f64,
    /// Rate of the policy stream to the robot (Hz).
    pub publish_hz: f64,
    /// Periods K stored by stop.
    pub store_periods: usize,
    /// Longest silence (s) that is not a gap.
    pub max_gap: f64,
    /// How much older (s) than the newest a sample may be and still count as merely late.
    pub reorder_window: f64,
    /// Usable once Omega's relative change over the last second is below this ...
    pub usable_omega_change: f64,
    /// ... and the relative RLS residual over the last second is below this ...
    pub usable_residual: f64,
    /// ... after at least this many full cycles of the estimated phase.
    pub usable_cycles: u64,
    /// Coupling K and learning rate eta of the adaptive Fourier oscillator (eqs 31-33), for the
    /// signal the learner sees (unit amplitude, see `Coaching::start_learner`).
    pub coupling: f64,
    pub eta: f64,
    /// Least teacher time (s) collected before the learner starts (at least one period of
    /// `initial_omega` is, up to 5 s): it picks the lead DOF (the widest range) and the
    /// offset and scale the learner sees the signal in (`Coaching::start_learner`).
    pub warmup: f64,
}

impl Settings {
    pub const DEFAULT: Settings = Settings {
        initial_omega: PI,
        n_basis: 25,
        memory: 4.0,
        publish_hz: 50.0,
        store_periods: 5,
        max_gap: 1.0,
        reorder_window: 0.1,
        usable_omega_change: 0.01,
        usable_residual: 0.1,
        usable_cycles: 3,
        coupling: 2.5,
        eta: 1.5,
        warmup: 0.5,
    };

    /// The settings of wire options, zero fields at their defaults; a value out of range is
    /// INVALID_ARGUMENT naming `options.<field>`.
    pub fn from_wire(o: Option<&v1::CoachOptions>) -> Result<Self, v1::Error> {
        let d = Self::DEFAULT;
        let o = o.cloned().unwrap_or_default();
        let pick = |v: f64, default: f64, field: &str, max: f64| -> Result<f64, v1::Error> {
            if v == 0.0 {
                return Ok(default);
            }
            if v.is_finite() && v > 0.0 && v <= max {
                Ok(v)
            } else {
                Err(invalid(
                    format!("{field} = {v} must be positive and at most {max}"),
                    &format!("options.{field}"),
                ))
            }
        };
        let s = Settings {
            initial_omega: pick(o.initial_omega, d.initial_omega, "initial_omega", 1e3)?,
            n_basis: match o.n_basis {
                0 => d.n_basis,
                1 => return Err(invalid("n_basis must be at least 2", "options.n_basis")),
                n => n as usize,
            },
            memory: pick(o.memory, d.memory, "memory", 3600.0)?,
            publish_hz: pick(o.publish_hz, d.publish_hz, "publish_hz", 1000.0)?,
            store_periods: match o.store_periods {
                0 => d.store_periods,
                n if n <= 100 => n as usize,
                n => {
                    return Err(invalid(
                        format!("store_periods = {n} must be at most 100"),
                        "options.store_periods",
                    ));
                }
            },
            max_gap: pick(o.max_gap, d.max_gap, "max_gap", 60.0)?,
            reorder_window: pick(o.reorder_window, d.reorder_window, "reorder_window", 10.0)?,
            usable_omega_change: pick(
                o.usable_omega_change,
                d.usable_omega_change,
                "usable_omega_change",
                1.0,
            )?,
            usable_residual: pick(
                o.usable_residual,
                d.usable_residual,
                "usable_residual",
                10.0,
            )?,
            coupling: pick(o.coupling, d.coupling, "coupling", 1e4)?,
            eta: pick(o.eta, d.eta, "eta", 1e4)?,
            ..d
        };
        Ok(s)
    }
}

impl Default for Settings {
    fn default() -> Self {
        Self::DEFAULT
    }
}

fn invalid(message: impl Into<String>, field: &str) -> v1::Error {
    error(ErrorCode::InvalidArgument, message, field)
}

/// A start request, validated: who learns what, and how.
#[derive(Debug, Clone, PartialEq)]
pub struct Start {
    pub session: String,
    pub task: String,
    /// Empty: learn without a robot.
    pub robot: String,
    pub query: Vec<f64>,
    pub teacher_dofs: Vec<String>,
    /// The joint each teacher DOF drives (the policy's and the demonstration's DOF names).
    pub joints: Vec<String>,
    pub settings: Settings,
    /// The configuration a new task is created with.
    pub config: v1::TaskConfig,
}

impl Start {
    /// Validates `start` sent to `dmplab/coach/<session>/start`.
    pub fn from_wire(session: &str, start: &v1::CoachStart) -> Result<Self, v1::Error> {
        let id = |what: &'static str, v: &str, field: &str| {
            keys::check_id(what, v).map_err(|e| invalid(e.to_string(), field))
        };
        id("session", session, "session")?;
        if !start.session.is_empty() && start.session != session {
            return Err(invalid(
                format!(
                    "session {:?} differs from the key's {session:?}",
                    start.session
                ),
                "session",
            ));
        }
        id("task", &start.task, "task")?;
        if !start.robot.is_empty() {
            id("robot", &start.robot, "robot")?;
        }
        if start.query.is_empty() {
            return Err(invalid("the query point is empty", "query"));
        }
        if let Some((i, v)) = start.query.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(invalid(
                format!("query[{i}] = {v} is not a finite number"),
                "query",
            ));
        }
        if start.teacher_dofs.is_empty() {
            return Err(invalid("the teacher has no DOFs", "teacher_dofs"));
        }
        let joints = if start.joints.is_empty() {
            start.teacher_dofs.clone()
        } else {
            start.joints.clone()
        };
        if joints.len() != start.teacher_dofs.len() {
            return Err(invalid(
                format!(
                    "{} joints for {} teacher DOFs",
                    joints.len(),
                    start.teacher_dofs.len()
                ),
                "joints",
            ));
        }
        for (field, names) in [("teacher_dofs", &start.teacher_dofs), ("joints", &joints)] {
            for (i, n) in names.iter().enumerate() {
                if n.is_empty() || names[..i].contains(n) {
                    return Err(invalid(
                        format!("{field}[{i}] = {n:?} is empty or named twice"),
                        field,
                    ));
                }
            }
        }
        let settings = Settings::from_wire(start.options.as_ref())?;
        let mut config = start.config.clone().unwrap_or_default();
        config.kind = v1::MovementKind::Periodic as i32;
        if config.n_basis == 0 {
            config.n_basis = settings.n_basis as u32;
        }
        if config.dof_names.is_empty() {
            config.dof_names = joints.clone();
        }
        Ok(Start {
            session: session.to_string(),
            task: start.task.clone(),
            robot: start.robot.clone(),
            query: start.query.clone(),
            teacher_dofs: start.teacher_dofs.clone(),
            joints,
            settings,
            config,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn start() -> v1::CoachStart {
        v1::CoachStart {
            task: "drum".into(),
            robot: "humanoid".into(),
            query: vec![0.1],
            teacher_dofs: vec!["a".into(), "b".into()],
            joints: vec!["SFE".into(), "EB".into()],
            ..Default::default()
        }
    }

    #[test]
    fn zero_options_take_their_defaults() {
        let s = Start::from_wire("s1", &start()).unwrap();
        assert_eq!(s.settings, Settings::DEFAULT);
        assert_eq!(s.config.dof_names, ["SFE", "EB"]);
        assert_eq!(s.config.n_basis, 25);
    }

    /// Each bad field of a start request is INVALID_ARGUMENT naming that field.
    #[test]
    fn bad_start_requests_name_their_field() {
        let bad = |f: &dyn Fn(&mut v1::CoachStart), field: &str| {
            let mut s = start();
            f(&mut s);
            let e = Start::from_wire("s1", &s).unwrap_err();
            assert_eq!(e.code, ErrorCode::InvalidArgument as i32);
            assert_eq!(e.field, field, "{}", e.message);
        };
        bad(&|s| s.task = "a/b".into(), "task");
        bad(&|s| s.session = "other".into(), "session");
        bad(&|s| s.query = vec![f64::NAN], "query");
        bad(&|s| s.query.clear(), "query");
        bad(&|s| s.teacher_dofs.clear(), "teacher_dofs");
        bad(&|s| s.joints.pop().map(drop).unwrap_or(()), "joints");
        bad(&|s| s.joints = vec!["x".into(), "x".into()], "joints");
        bad(
            &|s| {
                s.options = Some(v1::CoachOptions {
                    publish_hz: -1.0,
                    ..Default::default()
                })
            },
            "options.publish_hz",
        );
        bad(
            &|s| {
                s.options = Some(v1::CoachOptions {
                    n_basis: 1,
                    ..Default::default()
                })
            },
            "options.n_basis",
        );
    }
}
