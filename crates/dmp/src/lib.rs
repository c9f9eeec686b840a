//! Dynamic movement primitives and their task-specific generalization.
//!
//! This crate implements Ude, Gams, Asfour and Morimoto (2010), "Task-Specific Generalization of
//! Discrete and Periodic Dynamic Movement Primitives", IEEE T-RO 26(5). Module names follow the
//! paper's structure, and doc comments cite its equation numbers so code and paper can be read
//! side by side.
//!
//! Architecture invariant: this crate is pure computation. It performs no I/O, spawns no threads
//! and contains no async code; services wrap it.

pub mod afo;
pub mod bandwidth;
pub mod basis;
pub mod dmp;
pub mod error;
pub mod evaluate;
pub mod fit;
pub mod gains;
pub mod gpr;
pub mod hull;
pub mod integrate;
pub mod library;
pub mod lwr;
pub mod normal;
pub mod phase;
pub mod quintic;
pub mod rls;
pub mod trajectory;

pub use afo::{AdaptiveFourier, AdaptiveOscillators, OnlinePeriodicConfig, OnlinePeriodicLearner};
pub use bandwidth::{BandwidthCurve, BandwidthPoint, validation_curve};
pub use basis::{DiscreteBasis, PeriodicBasis};
pub use dmp::{DiscreteDmp, PeriodicDmp, Primitive, Weights};
pub use error::{Error, Result};
pub use evaluate::{TrajectoryError, trajectory_error};
pub use fit::{PeriodicShape, fit_discrete, fit_periodic};
pub use gains::Gains;
pub use integrate::{Integrator, Rollout, StartState, Stepper, rollout};
pub use library::{
    Example, Generalized, GoalReading, LibraryConfig, LibraryKind, LocalModel, PeriodicTiming,
    Policy, QueryOptions, TaskLibrary, Variant,
};
pub use rls::Rls;
pub use trajectory::Trajectory;
