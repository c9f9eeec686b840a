//! The coaching service (Section II-A, last paragraphs; Section II-C): a robot learns a
//! periodic movement while a teacher shows it.
//!
//! A session ([`session::Coaching`], pure and allocation-free per sample) absorbs every teacher
//! sample: the adaptive Fourier oscillator updates the phase and the frequency Omega (eqs
//! 31-33, `dmp::AdaptiveFourier`), the targets of eq (4) are formed with tau = 1 / Omega and
//! recursive least squares with forgetting (eqs 8-9) updates the weights
//! (`dmp::OnlinePeriodicLearner`). Once the estimate is usable ([`settings`] says when) the
//! service ([`service`], the Zenoh shell) publishes the current policy to the robot at a fixed
//! rate; the robot's agent swaps it into its running stepper. Stop turns the last K periods into
//! one demonstration ([`record`]) stored through the library's normal store path.
//!
//! Module map: `settings` (the session's options with their defaults, validated), `session`
//! (the per-sample learning, input faults and the sample record), `record` (the stored
//! demonstration), `service` (keys, sessions, publishing).

pub mod record;
pub mod service;
pub mod session;
pub mod settings;

pub use service::{CoachConfig, CoachService, serve};
pub use session::{Coaching, Fault};
pub use settings::Settings;
