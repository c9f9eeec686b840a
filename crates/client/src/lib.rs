//! The Rust client of the dmplab services, shared by the `dmplab` CLI, the cross-service tests
//! and the benches: the typed [`Client`] over Zenoh (the generalizer and the robot agents fetch
//! task snapshots with it too), reading demonstration files ([`import`]) and rosbag2 recordings
//! ([`rosbag`]), collecting execution reports ([`reports`]), coaching sessions ([`coach`]) and a
//! load generator ([`load`]).
//!
//! With the `sim` feature, the content made by simulation: the [`seed`] catalogue (the task
//! libraries of the paper's studies and of the robots' simulated teaching), the humanoid's
//! simulated [`vision`] target stream, and the [`tour`]s a running system is shown with. They
//! need `dmplab-repro` and `dmplab-robots`, which the services should not build.

pub mod client;
pub mod coach;
pub mod import;
pub mod load;
pub mod reports;
pub mod rosbag;
#[cfg(feature = "sim")]
pub mod seed;
#[cfg(feature = "sim")]
pub mod tour;
#[cfg(feature = "sim")]
pub mod vision;

pub use client::{Client, DEFAULT_RETRIES, DEFAULT_TIMEOUT};
