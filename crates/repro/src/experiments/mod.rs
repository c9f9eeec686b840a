//! The experiments of `dmplab repro`, one module each: the simulated studies of Section III and
//! one-shot learning (Section II-A). An experiment computes; it returns its [`Report`] and the
//! data of its figures ([`Outcome`]) and writes nothing: [`crate::Experiment::run`] hands the
//! data to [`crate::figures`].

pub mod auto_bandwidth;
pub mod bandwidth;
pub mod calibration;
pub mod cartesian;
pub mod defaults;
pub mod one_shot;
pub mod periodic;
pub mod reaching;
pub mod single_dmp;
pub mod table1_border;
pub mod throwing;

use crate::figures::Figure;
use crate::report::Report;

/// What an experiment produced: its report (with no figure paths yet) and, if the settings
/// asked for figures, what they show.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub report: Report,
    pub figures: Vec<Figure>,
}

impl Outcome {
    /// The outcome of an experiment that draws no figures.
    pub fn without_figures(report: Report) -> Self {
        Self {
            report,
            figures: vec![],
        }
    }
}
