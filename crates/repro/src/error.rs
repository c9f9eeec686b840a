//! The crate's error type.

/// What can go wrong while reproducing an experiment.
#[derive(Debug, thiserror::Error)]
pub enum ReproError {
    /// The math crate refused an input (a bug in the set-up, or a failed generalization).
    #[error(transparent)]
    Dmp(#[from] dmp::Error),
    /// The robots crate refused a throw (a bug in the set-up: a non-positive duration).
    #[error(transparent)]
    Robots(#[from] dmplab_robots::Error),
    /// A Cartesian point outside the arm's reach.
    #[error("the point ({:.4}, {:.4}) m is out of the arm's reach", p[0], p[1])]
    Unreachable { p: [f64; 2] },
    /// The Jacobian is singular (arm stretched or folded).
    #[error("the arm is singular at q = ({:.4}, {:.4}) rad", q[0], q[1])]
    Singular { q: [f64; 2] },
    /// A boundary-value problem without a solution (e.g. a zero-length segment).
    #[error("invalid set-up: {0}")]
    Setup(String),
    /// Writing a figure failed.
    #[error("figure {path}: {message}")]
    Figure { path: String, message: String },
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

pub type Result<T, E = ReproError> = std::result::Result<T, E>;
