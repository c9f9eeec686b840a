//! Validation-set selection of the bandwidth `c` of eq (15) (Section II-B, Fig. 11), and the
//! query options every experiment uses at the chosen `c`.
//!
//! Validation items are analytic movements at in-between queries, which are not in the library:
//! the training grid refined four times (three times for reaching, see
//! [`REACHING_SUBDIVISIONS`]), without its own points. The cell centres alone would
//! not do: at a centre the four corner examples are equidistant, so for every c between 0.71 and
//! 1.58 (in grid spacings) exactly those four are in the kernel support with equal weights and
//! the validation error does not depend on c at all.
//! For every candidate `c` the library is generalized to each validation query with the default
//! reading ([`dmp::Variant::OwnGoal`]) and the average trajectory error of eq (18) is taken; the
//! `c` with the lowest mean is used for the whole experiment (every variant, area, integrator and
//! training grid), never per cell. The curve itself is [`dmp::validation_curve`].

use crate::error::Result;
use dmp::{
    BandwidthCurve, Integrator, QueryOptions, TaskLibrary, Trajectory, Variant, trajectory_error,
};

/// Subdivisions of the training spacing for the in-between queries
/// ([`crate::grid::Rect::in_between`]).
pub const SUBDIVISIONS: usize = 4;

/// Subdivisions for the reaching study: thirds of its 10 cm spacing. Every in-between query
/// then has a coordinate 3.33 or 6.67 cm past a training line, never a whole number of
/// centimetres, so c is chosen on points that are not in the 1 cm evaluation grid of Table I
/// (quarters, at 2.5 cm steps, put 108 of their 516 points on it).
pub const REACHING_SUBDIVISIONS: usize = 3;

/// An in-between query and its analytic movement.
#[derive(Debug, Clone)]
pub struct ValidationItem {
    pub query: Vec<f64>,
    pub reference: Trajectory,
}

/// The candidate bandwidths: `c = 0.8, 0.9, ..., 5.0`. Below about 0.71 a cell centre of a 2-D
/// grid has no example inside the kernel support; above 5 nearly every example is active.
pub fn candidates() -> Vec<f64> {
    (8..=50).map(|i| i as f64 / 10.0).collect()
}

/// The options used to choose `c`: the default reading, means only.
pub fn selection_options() -> QueryOptions {
    QueryOptions {
        variance: false,
        ..Variant::OwnGoal.options()
    }
}

/// The options of a variant at the chosen bandwidth `c` for bulk evaluation: means only.
pub fn evaluation_options(v: Variant, c: f64) -> QueryOptions {
    QueryOptions {
        bandwidth: Some(c),
        variance: false,
        ..v.options()
    }
}

/// The validation curve of the trajectory error (eq 18, radians), integrated with ABM.
pub fn trajectory_curve(
    library: &TaskLibrary,
    items: &[ValidationItem],
    candidates: &[f64],
) -> Result<BandwidthCurve> {
    Ok(dmp::validation_curve(
        library,
        candidates,
        items,
        selection_options(),
        |v| &v.query,
        |answer, v| Ok(trajectory_error(&answer.policy, &v.reference, Integrator::Abm4)?.average),
    )?)
}

#[cfg(test)]
mod tests {
    use crate::Settings;
    use crate::experiments::reaching::Reaching;

    /// The reaching validation queries and the evaluation grid of Table I (1 cm, the default
    /// `--eval-step`) have no point in common, and the validation set still samples every cell.
    #[test]
    fn reaching_validation_queries_are_not_evaluation_queries() {
        let setup = Reaching::default();
        let (evaluation, step) = setup.evaluation_queries(&Settings::default());
        assert!((step - 0.01).abs() < 1e-12);
        let validation = setup.validation().unwrap();
        let near =
            |a: &[f64], b: &[f64; 2]| (a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6;
        let shared = validation
            .iter()
            .filter(|v| evaluation.iter().any(|e| near(&v.query, e)))
            .count();
        assert_eq!(
            shared, 0,
            "{shared} validation queries are evaluation queries"
        );
        // 13 x 25 points at thirds of the 10 cm spacing, without the 45 training points: 4
        // inside each of the 32 cells and 152 on their edges.
        assert_eq!(validation.len(), 13 * 25 - 45);
    }

    #[test]
    fn candidates_span_the_paper_value() {
        let c = super::candidates();
        assert!(c.first().unwrap() < &1.0 && c.last().unwrap() >= &5.0);
        assert!(
            c.iter()
                .any(|&x| (x - crate::paper::OPTIMAL_C).abs() < 1e-12)
        );
    }
}
