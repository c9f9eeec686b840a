//! The crate's one error type: every fallible entry point returns [`Error`], with typed
//! variants so that a service can map them onto a wire error without parsing strings.

/// Errors of inverse kinematics, teaching and ballistics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A joint vector has the wrong number of entries.
    #[error("{field}: expected {expected} joint values, got {got}")]
    DofMismatch {
        field: &'static str,
        expected: usize,
        got: usize,
    },
    /// A target, joint vector or parameter is NaN or infinite.
    #[error("{field} is not finite")]
    NonFinite { field: &'static str },
    /// Damped least squares did not bring the end effector to the target (the target is out of
    /// reach, behind a joint limit, or the iteration budget is too small).
    #[error(
        "inverse kinematics did not converge: {residual:.3e} m from the target after {iterations} iterations"
    )]
    IkNotConverged { residual: f64, iterations: usize },
    /// Damped least squares did not bring the end effector to the target pose.
    #[error(
        "pose inverse kinematics did not converge: {position:.3e} m and {orientation:.3e} rad from the target after {iterations} iterations"
    )]
    PoseIkNotConverged {
        position: f64,
        orientation: f64,
        iterations: usize,
    },
    /// The kinematic model knows the hand's position only, not its orientation.
    #[error("the kinematic model has no end-effector orientation")]
    NoOrientation,
    /// A generated movement would exceed a joint's velocity limit.
    #[error("joint {joint}: |velocity| {velocity:.3} rad/s exceeds the limit {limit:.3} rad/s")]
    VelocityLimit {
        joint: &'static str,
        velocity: f64,
        limit: f64,
    },
    /// A generated movement would leave a joint's position range.
    #[error("joint {joint}: position {position:.4} rad outside [{lower:.4}, {upper:.4}]")]
    JointLimit {
        joint: &'static str,
        position: f64,
        lower: f64,
        upper: f64,
    },
    /// A planned movement violates its own design constraint (e.g. a path that would not clear
    /// the table, a throw that cannot reach its target).
    #[error("infeasible movement: {0}")]
    Infeasible(String),
    /// The movement-primitive crate rejected a generated trajectory or example.
    #[error(transparent)]
    Dmp(#[from] dmp::Error),
}

pub type Result<T> = std::result::Result<T, Error>;

pub(crate) fn check_len(field: &'static str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(Error::DofMismatch {
            field,
            expected,
            got,
        })
    }
}

pub(crate) fn check_finite(field: &'static str, values: &[f64]) -> Result<()> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Error::NonFinite { field })
    }
}
