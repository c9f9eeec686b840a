//! Choosing the bandwidth c of eq (15): by the validation-set error (Section II-B, Fig. 11),
//! or by the library itself, leave-one-out over its own examples.
//!
//! The paper evaluates the error of generalized movements at validation queries that are not
//! part of the library (in-between queries) for a range of c and takes the minimiser; it reports
//! two local minima, with similar accuracy. [`validation_curve`] returns the whole curve so it
//! can be plotted, its local minima and the best c. It needs movements the library does not
//! have; [`leave_one_out_curve`] needs none: each example is predicted from the others, which is
//! what [`LibraryConfig::auto_bandwidth`](crate::LibraryConfig::auto_bandwidth) runs at build
//! time.

use crate::error::{Error, Result};
use crate::generalize::evaluate::trajectory_error;
use crate::generalize::library::{Generalized, QueryOptions, TaskLibrary};
use crate::motion::integrate::Integrator;
use crate::regression::lwr::{GoalReading, LocalModel};

/// One point of the curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandwidthPoint {
    pub c: f64,
    /// Mean validation error over the answered validation items (NaN if none was answered).
    pub error: f64,
    /// Validation items without an example in the kernel support at this c.
    pub unanswered: usize,
}

/// The validation-set error as a function of c.
#[derive(Debug, Clone, PartialEq)]
pub struct BandwidthCurve {
    pub points: Vec<BandwidthPoint>,
    /// The c with the lowest error among the points that answered every validation item.
    pub best: f64,
    /// Interior local minima of the error (candidates in increasing c).
    pub local_minima: Vec<f64>,
}

/// Evaluates `error(answer, item)` for every validation item at every candidate c.
///
/// `query(item)` gives the item's query point. Items outside the kernel support at a given c
/// are counted in [`BandwidthPoint::unanswered`]; a c that leaves any item unanswered cannot be
/// the best.
pub fn validation_curve<V>(
    library: &TaskLibrary,
    candidates: &[f64],
    validation: &[V],
    options: QueryOptions,
    query: impl Fn(&V) -> &[f64],
    error: impl Fn(&Generalized, &V) -> Result<f64>,
) -> Result<BandwidthCurve> {
    if candidates.is_empty() || validation.is_empty() {
        return Err(Error::Empty(
            "bandwidth selection needs candidates and validation items",
        ));
    }
    let mut points = Vec::with_capacity(candidates.len());
    for &c in candidates {
        let opts = QueryOptions {
            bandwidth: Some(c),
            ..options
        };
        let errors = validation
            .iter()
            .map(|item| match library.generalize(query(item), &opts) {
                Ok(answer) => error(&answer, item).map(Some),
                Err(Error::OutsideSupport { .. }) | Err(Error::Singular { .. }) => Ok(None),
                Err(e) => Err(e),
            });
        points.push(mean_point(c, errors)?);
    }
    curve_from_points(
        points,
        "no candidate bandwidth answered every validation query",
    )
}

/// The point of the curve at `c`: the mean of the answered items' errors (`Some`), the
/// unanswered ones (`None`) counted.
fn mean_point(c: f64, errors: impl Iterator<Item = Result<Option<f64>>>) -> Result<BandwidthPoint> {
    let (mut sum, mut answered, mut unanswered) = (0.0, 0usize, 0usize);
    for e in errors {
        match e? {
            Some(e) => {
                sum += e;
                answered += 1;
            }
            None => unanswered += 1,
        }
    }
    Ok(BandwidthPoint {
        c,
        error: if answered > 0 {
            sum / answered as f64
        } else {
            f64::NAN
        },
        unanswered,
    })
}

/// The best c and the local minima of a curve; `none_complete` is the error when no point
/// answered every item.
fn curve_from_points(
    points: Vec<BandwidthPoint>,
    none_complete: &'static str,
) -> Result<BandwidthCurve> {
    let best = points
        .iter()
        .filter(|p| p.unanswered == 0 && p.error.is_finite())
        .min_by(|a, b| a.error.total_cmp(&b.error))
        .map(|p| p.c)
        .ok_or(Error::Empty(none_complete))?;
    let complete: Vec<&BandwidthPoint> = points
        .iter()
        .filter(|p| p.unanswered == 0 && p.error.is_finite())
        .collect();
    let local_minima = complete
        .windows(3)
        .filter(|w| w[1].error < w[0].error && w[1].error <= w[2].error)
        .map(|w| w[1].c)
        .collect();
    Ok(BandwidthCurve {
        points,
        best,
        local_minima,
    })
}

/// `count` candidates from `lo` to `hi` (both included) in geometric progression: the error
/// curve of c is about equally sensitive to the same relative change anywhere.
pub fn geometric_candidates(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    match count {
        0 => vec![],
        1 => vec![lo],
        _ => {
            let ratio = (hi / lo).ln() / (count - 1) as f64;
            (0..count)
                .map(|i| {
                    if i + 1 == count {
                        hi
                    } else {
                        lo * (ratio * i as f64).exp()
                    }
                })
                .collect()
        }
    }
}

/// How a library chooses its own bandwidth ([`leave_one_out_curve`]).
#[derive(Debug, Clone, PartialEq)]
pub struct AutoBandwidth {
    /// The c tried, in increasing order.
    pub candidates: Vec<f64>,
    /// The reading and local model the predictions use (those the library will answer with).
    pub goal: GoalReading,
    pub local: LocalModel,
    /// The integrator of the rollouts compared by eq (18).
    pub integrator: Integrator,
}

impl Default for AutoBandwidth {
    /// 49 geometric candidates from 0.4 to 5 (steps of 5.4 %), own goal, locally constant,
    /// ABM: the default query options.
    fn default() -> Self {
        Self {
            candidates: geometric_candidates(0.4, 5.0, 49),
            goal: GoalReading::OwnGoal,
            local: LocalModel::Constant,
            integrator: Integrator::Abm4,
        }
    }
}

/// How a library's default bandwidth came about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BandwidthMethod {
    /// Given in the configuration.
    Fixed,
    /// Leave-one-out cross-validation over the library's examples ([`leave_one_out_curve`]).
    LeaveOneOut,
}

/// The default bandwidth of a library, how it was chosen and, if chosen, the curve.
#[derive(Debug, Clone, PartialEq)]
pub struct BandwidthSelection {
    pub c: f64,
    pub method: BandwidthMethod,
    /// The leave-one-out curve (mean eq-18 error in the trajectories' units, radians for
    /// joints); `None` for a fixed c.
    pub curve: Option<BandwidthCurve>,
}

/// Leave-one-out cross-validation of c over the library's own examples: for each candidate c,
/// each example k is predicted from the others (the examples in the kernel support of `q_k` at
/// c without k itself; g and tau (or Omega) by GPR's closed-form leave-one-out means, Rasmussen
/// & Williams eq 5.12, with the library's hyperparameters), rolled out with `auto.integrator` on
/// k's own time grid and compared with k's trajectory by eq (18). The error of c is the mean
/// over the examples; an example with no other example in the support is unanswered, and a c
/// with an unanswered example cannot be the best (with the scales of
/// [`query_scales`](crate::query_scales) every c > 1 answers every example). Among candidates
/// whose errors tie (a plateau, as on every grid between c = 1 and sqrt 2), the one at the
/// plateau's geometric centre is chosen (the private `plateau_centre` says why).
///
/// Why leave-one-out and not the paper's validation set: the library has no movements besides
/// its examples, and "good answers without tuning" cannot ask for more. The paper notes that
/// on regular grids the validation set did better, as it samples the in-between queries: a
/// held-out grid example sees its neighbours one spacing away, an in-between query closer, and
/// leave-one-out cannot rank the c that keep the same neighbours (the plateau rule above). The
/// comparison with the best fixed c is measured in `dmplab_repro::experiments::auto_bandwidth`.
///
/// Deterministic (fixed candidates, no random numbers). Cost: `O(M^3)` per GPR output once for
/// the leave-one-out means, then per candidate and example one LWR solve (`O(K N b)` for K
/// examples in the support, band b) and one rollout of the example's T samples: `O(C M (K N b +
/// T N))` for C candidates, i.e. C M generalizations and rollouts (45 examples x 49 candidates
/// = 2205 rollouts for the reaching library).
pub fn leave_one_out_curve(library: &TaskLibrary, auto: &AutoBandwidth) -> Result<BandwidthCurve> {
    if auto.candidates.is_empty() {
        return Err(Error::Empty("bandwidth selection needs candidates"));
    }
    if library.len() < 2 {
        return Err(Error::Empty(
            "leave-one-out bandwidth selection needs at least two examples",
        ));
    }
    for &c in &auto.candidates {
        crate::regression::lwr::check_bandwidth(c)?;
    }
    let loo = library.gpr_leave_one_out()?;
    let opts = QueryOptions {
        goal: auto.goal,
        local: auto.local,
        bandwidth: None,
        variance: false,
    };
    let mut points = Vec::with_capacity(auto.candidates.len());
    for &c in &auto.candidates {
        let errors = library.examples().iter().enumerate().map(|(k, example)| {
            library
                .leave_one_out_policy(k, c, &loo, &opts)?
                .map(|policy| {
                    trajectory_error(&policy, &example.trajectory, auto.integrator)
                        .map(|e| e.average)
                })
                .transpose()
        });
        points.push(mean_point(c, errors)?);
    }
    let mut curve = curve_from_points(
        points,
        "no candidate bandwidth answered every held-out example",
    )?;
    curve.best = plateau_centre(&curve.points, curve.best);
    Ok(curve)
}

/// Relative difference under which two leave-one-out errors count as the same (a tie, not a
/// preference).
const PLATEAU_TOLERANCE: f64 = 1e-6;

/// The candidate nearest (in ratio) to the geometric centre of the run of consecutive complete
/// candidates around `best` whose errors equal best's within [`PLATEAU_TOLERANCE`].
///
/// Why: a held-out example's prediction only depends on c through the kernel weights of the
/// examples in its support, and when those are equidistant (every held-out example of a grid
/// sees its axis neighbours at exactly one spacing) every c between two support changes gives
/// the same weights relative to each other and the same error: on a grid the curve is flat from
/// c = 1 to c = sqrt 2. Leave-one-out cannot rank those c; queries between the examples can
/// (their distances are not equal), and for them the ends of the interval are the worst
/// choices (at the lower end the support barely reaches the nearest examples, at the upper end
/// the next ring enters). The centre is the choice farthest from both; on the reaching and
/// throwing grids it is c = 1.21, where the validation curve has its minimum (c = 1.2).
fn plateau_centre(points: &[BandwidthPoint], best: f64) -> f64 {
    let Some(at) = points.iter().position(|p| p.c == best) else {
        return best;
    };
    let level = points[at].error;
    let same = |p: &BandwidthPoint| {
        p.unanswered == 0
            && p.error.is_finite()
            && (p.error - level).abs() <= PLATEAU_TOLERANCE * level.abs()
    };
    let mut lo = at;
    while lo > 0 && same(&points[lo - 1]) {
        lo -= 1;
    }
    let mut hi = at;
    while hi + 1 < points.len() && same(&points[hi + 1]) {
        hi += 1;
    }
    let centre = (points[lo].c * points[hi].c).sqrt();
    points[lo..=hi]
        .iter()
        .map(|p| p.c)
        .min_by(|a, b| (a / centre).ln().abs().total_cmp(&(b / centre).ln().abs()))
        .unwrap_or(best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generalize::evaluate::trajectory_error;
    use crate::generalize::library::{Example, LibraryConfig};
    use crate::motion::integrate::Integrator;
    use crate::motion::trajectory::Trajectory;

    fn example(q: f64) -> Example {
        let big_t = 1.0;
        let n = 100;
        let times: Vec<f64> = (0..=n).map(|j| j as f64 * big_t / n as f64).collect();
        let pos: Vec<f64> = times
            .iter()
            .map(|t| {
                let s = t / big_t;
                let mj = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
                q * mj + 0.2 * (q * 3.0).sin() * (std::f64::consts::PI * s).sin().powi(2)
            })
            .collect();
        Example {
            query: vec![q],
            trajectory: Trajectory::from_positions(times, 1, pos).unwrap(),
            periodic: None,
            extras: vec![],
        }
    }

    #[test]
    fn a_tie_resolves_to_the_plateau_centre_and_a_strict_minimum_stays() {
        let point = |c: f64, error: f64| BandwidthPoint {
            c,
            error,
            unanswered: 0,
        };
        let c = geometric_candidates(1.0, 4.0, 5); // 1, 1.41, 2, 2.83, 4
        assert!((c[2] - 2.0).abs() < 1e-12 && c[4] == 4.0);
        let flat: Vec<BandwidthPoint> = c.iter().map(|&c| point(c, 0.5)).collect();
        // Plateau 1..4: centre 2, whichever of its points was the first minimum.
        assert_eq!(plateau_centre(&flat, c[0]), c[2]);
        assert_eq!(plateau_centre(&flat, c[4]), c[2]);
        // Plateau 1.41..2.83 (the ends rise): centre 2.
        let mut rising = flat.clone();
        rising[0].error = 0.9;
        rising[4].error = 0.7;
        assert_eq!(plateau_centre(&rising, c[3]), c[2]);
        let strict: Vec<BandwidthPoint> = c
            .iter()
            .zip([0.5, 0.4, 0.5, 0.5, 0.7])
            .map(|(&c, e)| point(c, e))
            .collect();
        assert_eq!(plateau_centre(&strict, c[1]), c[1]);
    }

    #[test]
    fn curve_has_a_finite_best_and_small_c_leaves_queries_unanswered() {
        let lib = TaskLibrary::new(
            (0..8).map(|k| example(0.1 * k as f64)).collect(),
            LibraryConfig::discrete(15),
        )
        .unwrap();
        let validation: Vec<Example> = (0..7).map(|k| example(0.05 + 0.1 * k as f64)).collect();
        let candidates: Vec<f64> = (1..=30).map(|i| 0.2 * i as f64).collect();
        let curve = validation_curve(
            &lib,
            &candidates,
            &validation,
            QueryOptions::default(),
            |v| &v.query,
            |answer, v| {
                Ok(trajectory_error(&answer.policy, &v.trajectory, Integrator::Abm4)?.average)
            },
        )
        .unwrap();
        assert_eq!(curve.points.len(), 30);
        // c = 0.2: support radius 0.02 < half the spacing: mid-points are unanswered.
        assert_eq!(curve.points[0].unanswered, 7);
        assert!(curve.points.iter().any(|p| p.unanswered == 0));
        let best = curve.points.iter().find(|p| p.c == curve.best).unwrap();
        assert!(
            curve
                .points
                .iter()
                .filter(|p| p.unanswered == 0)
                .all(|p| p.error >= best.error)
        );
        assert!(best.c > 0.5);
    }
}
