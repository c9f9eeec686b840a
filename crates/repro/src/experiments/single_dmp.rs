//! Reaching with a single DMP, Section III-A, Table II.
//!
//! One DMP is fitted (eq 5, N = 30) to one example reach of the Table I library; for a query only
//! its attractor `g` is changed, to the GPR estimate of the library (Section II-D), while its
//! weights and tau stay those of the example; execution stops at that tau. The paper does not say
//! which example; we report two: the central example (target (0.4, -0.1) m) for every query, and
//! for each query the nearest example. The errors are those of Table I (eqs 18-19 on the analytic
//! trajectory's sample grid, hand error at the stop time). The three generalization variants do
//! not apply here: nothing is regressed by LWR.

use super::Outcome;
use super::reaching::{ReachError, Reaching, TableStats};
use crate::Settings;
use crate::arm2r::distance;
use crate::error::Result;
use crate::eval::{Progress, par_map};
use crate::paper::TABLE_II;
use crate::report::Report;
use dmp::{DiscreteDmp, Gains, Primitive, TaskLibrary, Variant, fit_discrete};
use serde_json::json;

/// The DMP of one example with its goal replaced by the GPR estimate for `target`, evaluated
/// against the analytic reach to `target` ([`Reaching::reach_error`]).
pub fn evaluate(
    setup: &Reaching,
    library: &TaskLibrary,
    single: &DiscreteDmp,
    target: [f64; 2],
) -> Result<ReachError> {
    let mut means = vec![0.0; library.gp().len()];
    library.gp().predict_mean_into(&target, &mut means)?;
    let mut dmp = single.clone();
    dmp.set_goal(&means[..2])?;
    setup.reach_error(dmp, target)
}

/// Index of the training target nearest to `q` (ties to the lower index).
fn nearest(targets: &[[f64; 2]], q: [f64; 2]) -> usize {
    let mut best = (f64::INFINITY, 0);
    for (k, t) in targets.iter().enumerate() {
        let d = distance(*t, q);
        if d < best.0 - 1e-12 {
            best = (d, k);
        }
    }
    best.1
}

pub fn run(settings: &Settings, progress: &dyn Progress) -> Result<Outcome> {
    let setup = Reaching::default();
    let library = setup.library()?;
    let targets = setup.targets();
    let fitted: Vec<DiscreteDmp> = targets
        .iter()
        .map(|&t| {
            Ok(fit_discrete(
                &setup.trajectory(t)?,
                setup.n_basis,
                Gains::default(),
            )?)
        })
        .collect::<Result<_>>()?;
    let centre = setup.area.centre();
    let central = nearest(&targets, centre);
    let (queries, step) = setup.evaluation_queries(settings);
    let inner = setup.inner();
    let results = par_map(
        &queries,
        settings.threads,
        "single DMP: 1 cm grid",
        progress,
        |&q| {
            Ok::<_, crate::ReproError>((
                evaluate(&setup, &library, &fitted[central], q)?,
                evaluate(&setup, &library, &fitted[nearest(&targets, q)], q)?,
            ))
        },
    );
    let (mut stats_c, mut stats_n) = (TableStats::default(), TableStats::default());
    for (q, r) in queries.iter().zip(results) {
        let (c, n) = r?;
        stats_c.add(&c, inner.contains(*q));
        stats_n.add(&n, inner.contains(*q));
    }
    let mut cells = vec![];
    for (name, s) in [("central", &stats_c), ("nearest", &stats_n)] {
        cells.extend(
            s.cells("single-dmp", &TABLE_II)
                .into_iter()
                .map(|c| c.variant(Variant::OwnGoal).example(name)),
        );
    }
    let report = Report {
        experiment: "single-dmp".into(),
        settings: json!({
            "n_basis": setup.n_basis,
            "central_example_m": targets[central],
            "goal": "GPR of the Table I library",
            "stop": "at the example's tau",
            "integrator": "abm",
            "eval_step_m": step,
            "eval_queries": queries.len(),
        }),
        cells,
        figures: vec![],
        notes: vec![format!(
            "'central' = the DMP of the example at ({:.2}, {:.2}) m for every query; 'nearest' = the DMP of the query's nearest example",
            targets[central][0], targets[central][1]
        )],
    };
    Ok(Outcome {
        report,
        figures: vec![],
    })
}
