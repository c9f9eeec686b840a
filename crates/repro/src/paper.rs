//! The paper's published numbers (Ude, Gams, Asfour, Morimoto 2010, Section III), transcribed.
//!
//! These are facts to compare against, kept in the project so that `dmplab repro` reads nothing
//! outside its own tree at run time. Units as in the paper: joint errors in degrees, Cartesian
//! and throwing errors in centimetres.

use crate::report::Area;

/// A value for the full training area and one for the inner area (Fig. 3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FullInner {
    pub full: f64,
    pub inner: f64,
}

impl FullInner {
    /// The value for `area`.
    pub fn get(self, area: Area) -> f64 {
        match area {
            Area::Full => self.full,
            Area::Inner => self.inner,
        }
    }
}

/// The layout of Tables I and II: joint error along the trajectory (eqs 18-19, deg) and final
/// Cartesian position error (cm), average and maximum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachingTable {
    pub joint_avg: FullInner,
    pub joint_max: FullInner,
    pub cart_avg: FullInner,
    pub cart_max: FullInner,
}

const fn fi(full: f64, inner: f64) -> FullInner {
    FullInner { full, inner }
}

/// Table I: reaching movements synthesized by LWR and GPR (10 x 10 cm training grid).
pub const TABLE_I: ReachingTable = ReachingTable {
    joint_avg: fi(0.24, 0.19),
    joint_max: fi(0.97, 0.46),
    cart_avg: fi(0.12, 0.09),
    cart_max: fi(0.47, 0.30),
};

/// Table II: a single DMP trained on one example, only the attractor modulated, stopped at tau.
pub const TABLE_II: ReachingTable = ReachingTable {
    joint_avg: fi(8.85, 5.62),
    joint_max: fi(22.47, 13.88),
    cart_avg: fi(0.43, 0.32),
    cart_max: fi(0.97, 0.77),
};

/// One training grid of Table III: throwing error (cm) with ABM and Euler integration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrowingRow {
    pub grid_cm: f64,
    pub examples: usize,
    pub abm_avg: FullInner,
    pub abm_max: FullInner,
    pub euler_avg: FullInner,
    pub euler_max: FullInner,
}

/// Table III: errors of the synthesized ball throws (distance from the target, cm), evaluated on
/// a 2 cm grid of targets.
pub const TABLE_III: [ThrowingRow; 4] = [
    ThrowingRow {
        grid_cm: 50.0,
        examples: 45,
        abm_avg: fi(2.66, 2.00),
        abm_max: fi(16.5, 6.87),
        euler_avg: fi(4.58, 3.64),
        euler_max: fi(22.78, 7.21),
    },
    ThrowingRow {
        grid_cm: 25.0,
        examples: 153,
        abm_avg: fi(1.19, 0.41),
        abm_max: fi(14.15, 2.83),
        euler_avg: fi(3.91, 3.36),
        euler_max: fi(20.55, 6.34),
    },
    ThrowingRow {
        grid_cm: 12.5,
        examples: 561,
        abm_avg: fi(0.35, 0.13),
        abm_max: fi(6.05, 0.44),
        euler_avg: fi(3.28, 3.10),
        euler_max: fi(13.48, 6.11),
    },
    ThrowingRow {
        grid_cm: 6.25,
        examples: 2145,
        abm_avg: fi(0.19, 0.11),
        abm_max: fi(2.83, 0.27),
        euler_avg: fi(3.13, 3.04),
        euler_max: fi(9.78, 6.09),
    },
];

/// The row of Table III for a training grid, if the paper has one.
pub fn table_iii(grid_cm: f64) -> Option<&'static ThrowingRow> {
    TABLE_III
        .iter()
        .find(|r| (r.grid_cm - grid_cm).abs() < 1e-9)
}

/// Section II-B: "we obtained the optimal value c ~ 2.2"; with it about 4^n examples are active
/// for an n-dimensional query.
pub const OPTIMAL_C: f64 = 2.2;

/// What Fig. 11 shows (no numbers are printed in the paper).
pub const FIG_11: &str = "Validation-set error against the bandwidth c (eq 15) on the throwing \
study: the trajectory error (18) and the throwing error have similar minima; the criterion has \
two local minima, the larger c slightly more accurate, the smaller one nearly as good and faster.";

/// What Fig. 14 shows (no numbers are printed in the paper).
pub const FIG_14: &str = "Mean error of the generalized figure-8 over the library's scope, \
estimated in 1 cm steps of the amplitude A: larger at the edges of the library (examples on one \
side only) and slowly increasing with the amplitude.";

/// The figure-8 study of Section III-F: `x = 0.3 + 0.2 cos(Omega t)`, `y = 0.4 + A sin(2 Omega t)`
/// m, ten examples with A = 0.10 to 0.55 m in steps of 0.05 m, the last five periods kept.
pub const FIGURE_8_AMPLITUDES: (f64, f64, f64) = (0.10, 0.55, 0.05);
pub const PERIODS_KEPT: usize = 5;
