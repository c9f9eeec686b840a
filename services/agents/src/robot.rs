//! The three robots an agent can drive and what differs between them: the model, the servo
//! rate, the movement kinds it executes and how a task's outcome is measured.

use crate::plan::ValidationBounds;
use dmplab_robots::Kinematics;
use dmplab_robots::models::{CbiArm, Hoap3Reach, Pa10};
use std::sync::Arc;
use std::time::Duration;

/// Which robot an agent drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RobotKind {
    /// PA-10-like 7-DOF arm; throws with its S2, E1, W1 joints (Section III-E).
    Arm,
    /// HOAP-3-like small humanoid; reaches with its four shoulder and elbow joints (III-B).
    Hoap,
    /// CB-i-like humanoid arm: reaches and follows a vision-tracked target (III-C), drums (III-G).
    Humanoid,
}

impl RobotKind {
    pub const ALL: [RobotKind; 3] = [RobotKind::Arm, RobotKind::Hoap, RobotKind::Humanoid];

    pub fn name(self) -> &'static str {
        match self {
            RobotKind::Arm => "arm",
            RobotKind::Hoap => "hoap",
            RobotKind::Humanoid => "humanoid",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The kinematic model of the whole robot (every joint the backend drives).
    pub fn kinematics(self) -> Arc<dyn Kinematics> {
        match self {
            RobotKind::Arm => Arc::new(Pa10::new()),
            RobotKind::Hoap => Arc::new(Hoap3Reach::new()),
            RobotKind::Humanoid => Arc::new(CbiArm::new()),
        }
    }

    /// Servo period: HOAP-3 runs its joint servo at 1 kHz; the PA-10 and CB-i position loops
    /// are driven at 500 Hz here (their controllers accept joint set points at that rate).
    pub fn servo_period(self) -> Duration {
        match self {
            RobotKind::Hoap => Duration::from_millis(1),
            RobotKind::Arm | RobotKind::Humanoid => Duration::from_millis(2),
        }
    }

    /// Whether the robot executes periodic policies (the humanoid drums).
    pub fn executes_periodic(self) -> bool {
        matches!(self, RobotKind::Humanoid)
    }

    /// The default agent settings for this robot.
    pub fn settings(self) -> AgentSettings {
        AgentSettings {
            follow_seconds: match self {
                RobotKind::Humanoid => 1.5,
                _ => 0.0,
            },
            regeneralize_distance: match self {
                RobotKind::Humanoid => Some(0.05),
                _ => None,
            },
            periodic_cycles: 4.0,
            feedback_hz: 50.0,
            validation: ValidationBounds::default(),
        }
    }
}

/// What an agent does beyond executing the DMP as given.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentSettings {
    /// After a discrete policy's tau, keep integrating this long (s) so the arm follows a goal
    /// that vision keeps moving (the transformation system is a stable attractor to g).
    pub follow_seconds: f64,
    /// Re-generalize the shape weights w when the query has moved this far (query units, m for
    /// Cartesian targets) from the one the running weights were generalized for; `None` keeps w.
    pub regeneralize_distance: Option<f64>,
    /// How many periods a periodic policy runs before its report.
    pub periodic_cycles: f64,
    /// Rate of the feedback stream.
    pub feedback_hz: f64,
    /// What validation of a received policy accepts and how much work it may do.
    pub validation: ValidationBounds,
}
