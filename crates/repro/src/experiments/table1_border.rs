//! Why Table I's full-area joint maximum (eq 19) misses the paper's 0.97 deg with every
//! default: a sweep of the bandwidth c, the variant and the GPR noise model over the queries
//! that decide it, and a look inside the worst reach.
//!
//! The full area's maximum is the larger of the inner area's and that of the *border strip*
//! (the evaluation queries of Table I outside the inner area, one training spacing wide). The
//! strip's maximum is therefore a lower bound of the full-area maximum: where it exceeds 0.97 deg
//! for every c from 0.8 to 3.0 (steps of 0.1), both variants (own goal, locally linear) and both
//! noise models (exact, fitted), no choice of these defaults can meet the cell. For the best
//! configuration the worst reach is taken apart: when (t of T) and in which joint eq (19) peaks,
//! and how far the generalized goal and tau are from the true ones (GPR's share of the error).
//!
//! Printed by `dmplab repro table1-border`; the figures are in docs/reproduction.md ("Tables I
//! and III with the library defaults").

use super::Outcome;
use super::defaults;
use super::reaching::Reaching;
use crate::Settings;
use crate::arm2r::Elbow;
use crate::error::{ReproError, Result};
use crate::eval::{DEG, Progress, par_map};
use crate::paper::TABLE_I;
use crate::report::{Area, Cell, Report};
use dmp::{
    Integrator, LibraryConfig, NoiseModel, Policy, Primitive, QueryOptions, StartState,
    TaskLibrary, Variant, rollout,
};
use serde_json::json;

/// The variants compared (the literal-goal reading is worse everywhere, Table I).
pub const VARIANTS: [Variant; 2] = [Variant::OwnGoal, Variant::LocalLinear];

/// The noise models compared.
pub const NOISE: [NoiseModel; 2] = [NoiseModel::Exact, NoiseModel::Fitted];

/// Bandwidths swept: 0.8 to 3.0 in steps of 0.1.
pub fn candidates() -> Vec<f64> {
    (8..=30).map(|k| f64::from(k) / 10.0).collect()
}

/// The maximum of eq (19) over the strip for one configuration (infinite when some query of
/// the strip gets no answer: a singular locally linear fit).
#[derive(Debug, Clone, PartialEq)]
pub struct StripMax {
    pub noise: NoiseModel,
    pub variant: Variant,
    pub c: f64,
    pub max_deg: f64,
    /// The query where it occurs.
    pub at: [f64; 2],
}

/// Inside the worst reach of a configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct WorstReach {
    pub target: [f64; 2],
    /// Time of the largest joint-space distance and the movement's duration T (s).
    pub time: f64,
    pub duration: f64,
    /// The joint whose error is largest there (0 shoulder, 1 elbow) and its error (deg).
    pub joint: usize,
    pub joint_error_deg: f64,
    /// Eq (19) at that sample (deg).
    pub max_deg: f64,
    /// Largest |generalized goal - true goal| over the joints (deg) and |tau - T| (s).
    pub goal_error_deg: f64,
    pub tau_error_s: f64,
}

/// The border strip of Table I's evaluation grid: its queries outside the inner area.
pub fn strip(setup: &Reaching, settings: &Settings) -> Vec<[f64; 2]> {
    let inner = setup.inner();
    let (queries, _) = setup.evaluation_queries(settings);
    queries
        .into_iter()
        .filter(|q| !inner.contains(*q))
        .collect()
}

fn library(setup: &Reaching, noise: NoiseModel) -> Result<TaskLibrary> {
    let mut config = LibraryConfig::discrete(setup.n_basis);
    config.gp.noise = noise;
    Ok(TaskLibrary::new(setup.examples()?, config)?)
}

fn options(variant: Variant, c: f64) -> QueryOptions {
    QueryOptions {
        bandwidth: Some(c),
        variance: false,
        ..variant.options()
    }
}

/// Eq (19) over the strip for every variant and candidate c of one noise model, in the order
/// variant-major, c-minor.
fn sweep(
    setup: &Reaching,
    queries: &[[f64; 2]],
    noise: NoiseModel,
    cs: &[f64],
    settings: &Settings,
    progress: &dyn Progress,
) -> Result<Vec<StripMax>> {
    let library = library(setup, noise)?;
    let label = format!("table1-border: {} noise", noise_name(noise));
    let per_query = par_map(queries, settings.threads, &label, progress, |&q| {
        let mut out = Vec::with_capacity(VARIANTS.len() * cs.len());
        for v in VARIANTS {
            for &c in cs {
                // A locally linear fit with too few examples in the support (small c at the
                // corners) cannot answer: that configuration cannot serve the whole area.
                out.push(match setup.evaluate(&library, q, &options(v, c)) {
                    Ok(e) => e.joint_max_deg,
                    Err(ReproError::Dmp(dmp::Error::Singular { .. })) => f64::INFINITY,
                    Err(e) => return Err(e),
                });
            }
        }
        Ok::<_, ReproError>(out)
    });
    let mut best: Vec<StripMax> = VARIANTS
        .iter()
        .flat_map(|&variant| {
            cs.iter().map(move |&c| StripMax {
                noise,
                variant,
                c,
                max_deg: f64::NEG_INFINITY,
                at: [f64::NAN; 2],
            })
        })
        .collect();
    for (q, r) in queries.iter().zip(per_query) {
        for (b, e) in best.iter_mut().zip(r?) {
            if e > b.max_deg {
                b.max_deg = e;
                b.at = *q;
            }
        }
    }
    Ok(best)
}

/// Takes the worst reach of `m` apart (see [`WorstReach`]).
pub fn worst_reach(setup: &Reaching, m: &StripMax) -> Result<WorstReach> {
    let library = library(setup, m.noise)?;
    let target = m.at;
    let Policy::Discrete(dmp) = library
        .generalize(&target, &options(m.variant, m.c))?
        .policy
    else {
        return Err(ReproError::Setup("reaching DMPs are discrete".into()));
    };
    let reference = setup.trajectory(target)?;
    let n = reference.len();
    let dt = reference.duration() / (n - 1) as f64;
    let start = StartState {
        position: reference.position(0).to_vec(),
        velocity: reference.velocity(0).to_vec(),
    };
    let truth = setup.arm.ik(target, Elbow::Up)?;
    let goal_error = dmp
        .goal()
        .iter()
        .zip(truth)
        .fold(0.0f64, |a, (g, t)| a.max((g - t).abs()));
    let tau_error = (dmp.tau() - setup.duration(target)).abs();
    let out = rollout(dmp, Integrator::Abm4, dt, n - 1, &start)?;
    let mut worst = (0.0, 0usize);
    for j in 0..n {
        let d: f64 = (0..2)
            .map(|i| (out.positions[2 * j + i] - reference.position(j)[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        if d > worst.0 {
            worst = (d, j);
        }
    }
    let j = worst.1;
    let per_joint: Vec<f64> = (0..2)
        .map(|i| (out.positions[2 * j + i] - reference.position(j)[i]).abs())
        .collect();
    let joint = usize::from(per_joint[1] > per_joint[0]);
    Ok(WorstReach {
        target,
        time: reference.times()[j],
        duration: reference.duration(),
        joint,
        joint_error_deg: per_joint[joint] * DEG,
        max_deg: worst.0 * DEG,
        goal_error_deg: goal_error * DEG,
        tau_error_s: tau_error,
    })
}

fn noise_name(n: NoiseModel) -> &'static str {
    match n {
        NoiseModel::Exact => "exact",
        NoiseModel::Fitted => "fitted",
    }
}

pub fn run(settings: &Settings, progress: &dyn Progress) -> Result<Outcome> {
    let setup = Reaching::default();
    let queries = strip(&setup, settings);
    let cs = candidates();
    let paper = TABLE_I.joint_max.get(Area::Full);
    let mut all = vec![];
    for noise in NOISE {
        all.extend(sweep(&setup, &queries, noise, &cs, settings, progress)?);
    }
    // The defaults' own configuration (c by leave-one-out), for reference.
    let defaults_library = defaults::library(setup.examples()?, setup.n_basis)?;
    let loo_c = defaults_library.bandwidth_selection().c;
    let opts = defaults::options();
    let at_loo = par_map(
        &queries,
        settings.threads,
        "table1-border: defaults",
        progress,
        |&q| setup.evaluate(&defaults_library, q, &opts),
    )
    .into_iter()
    .map(|r| r.map(|e| e.joint_max_deg))
    .collect::<Result<Vec<_>>>()?
    .into_iter()
    .fold(f64::NEG_INFINITY, f64::max);

    let mut cells = vec![];
    let mut notes = vec![format!(
        "eq (19) maximum over the border strip ({} queries of the {} cm evaluation grid outside the inner area), c = {:.1}..{:.1}; paper's full-area maximum {paper} deg",
        queries.len(),
        100.0 * setup.evaluation_queries(settings).1,
        cs[0],
        cs[cs.len() - 1]
    )];
    let mut overall: Option<&StripMax> = None;
    for noise in NOISE {
        for variant in VARIANTS {
            let rows: Vec<&StripMax> = all
                .iter()
                .filter(|m| m.noise == noise && m.variant == variant)
                .collect();
            for m in &rows {
                cells.push(
                    Cell::new(
                        "table1-border",
                        "strip_joint_max_deg",
                        Some(paper),
                        m.max_deg,
                    )
                    .variant(variant)
                    .bandwidth(m.c)
                    .criterion(noise_name(noise)),
                );
            }
            let best = rows
                .iter()
                .copied()
                .min_by(|a, b| a.max_deg.total_cmp(&b.max_deg))
                .expect("candidates are not empty");
            let at = |c: f64| {
                rows.iter()
                    .find(|m| (m.c - c).abs() < 1e-9)
                    .map_or(f64::NAN, |m| m.max_deg)
            };
            notes.push(format!(
                "{} noise, {}: best {:.3} deg at c = {:.1} (at ({:.2}, {:.2}) m); c = 1.5: {:.3}, c = 2.2: {:.3}, c = 3.0: {:.3} deg",
                noise_name(noise),
                variant.name(),
                best.max_deg,
                best.c,
                best.at[0],
                best.at[1],
                at(1.5),
                at(2.2),
                at(3.0)
            ));
            if overall.is_none_or(|o| best.max_deg < o.max_deg) {
                overall = Some(best);
            }
        }
    }
    let overall = overall.expect("configurations are not empty").clone();
    let worst = worst_reach(&setup, &overall)?;
    notes.push(format!(
        "lowest strip maximum of all: {:.3} deg ({} noise, {}, c = {:.1}), {} the paper's {paper} deg",
        overall.max_deg,
        noise_name(overall.noise),
        overall.variant.name(),
        overall.c,
        if overall.max_deg > paper {
            "above"
        } else {
            "at or below"
        }
    ));
    notes.push(format!(
        "its worst reach, target ({:.2}, {:.2}) m: eq (19) {:.3} deg at t = {:.2} s of T = {:.2} s, mostly the {} ({:.3} deg); generalized goal off by {:.4} deg, tau by {:.1e} s",
        worst.target[0],
        worst.target[1],
        worst.max_deg,
        worst.time,
        worst.duration,
        if worst.joint == 0 { "shoulder" } else { "elbow" },
        worst.joint_error_deg,
        worst.goal_error_deg,
        worst.tau_error_s
    ));
    notes.push(format!(
        "the defaults (c = {loo_c:.3} by leave-one-out, exact noise, {}): strip maximum {at_loo:.3} deg",
        defaults::VARIANT.name()
    ));
    cells.push(
        Cell::new(
            "table1-border",
            "defaults_strip_joint_max_deg",
            Some(paper),
            at_loo,
        )
        .variant(defaults::VARIANT)
        .bandwidth(loo_c),
    );
    let report = Report {
        experiment: "table1-border".into(),
        settings: json!({
            "strip": "Table I evaluation queries outside the inner area",
            "strip_queries": queries.len(),
            "candidates": cs,
            "variants": VARIANTS.iter().map(|v| v.name()).collect::<Vec<_>>(),
            "noise_models": NOISE.iter().map(|n| noise_name(*n)).collect::<Vec<_>>(),
            "lowest": {
                "max_deg": overall.max_deg,
                "noise": noise_name(overall.noise),
                "variant": overall.variant.name(),
                "c": overall.c,
                "at_m": overall.at,
            },
            "worst_reach": {
                "target_m": worst.target,
                "time_s": worst.time,
                "duration_s": worst.duration,
                "joint": worst.joint,
                "joint_error_deg": worst.joint_error_deg,
                "max_deg": worst.max_deg,
                "goal_error_deg": worst.goal_error_deg,
                "tau_error_s": worst.tau_error_s,
            },
            "defaults_c": loo_c,
        }),
        cells,
        figures: vec![],
        notes,
    };
    Ok(Outcome::without_figures(report))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::Silent;

    /// The strip holds the full grid's queries outside the inner area: at 5 cm, 9 x 17 points
    /// less the inner 5 x 13.
    #[test]
    fn the_strip_is_the_evaluation_grid_outside_the_inner_area() {
        let settings = Settings {
            eval_step_cm: Some(5.0),
            ..Settings::default()
        };
        let setup = Reaching::default();
        let strip = strip(&setup, &settings);
        assert_eq!(strip.len(), 9 * 17 - 5 * 13);
        assert!(strip.iter().all(|q| !setup.inner().contains(*q)));
    }

    /// The worst reach's analysis measures the same eq (19) as the evaluation that found it.
    #[test]
    fn the_worst_reach_reproduces_the_evaluated_maximum() {
        let setup = Reaching::default();
        let target = [0.2, -0.15];
        let m = StripMax {
            noise: NoiseModel::Exact,
            variant: Variant::LocalLinear,
            c: 1.2,
            max_deg: f64::NAN,
            at: target,
        };
        let library = library(&setup, m.noise).unwrap();
        let evaluated = setup
            .evaluate(&library, target, &options(m.variant, m.c))
            .unwrap()
            .joint_max_deg;
        let worst = worst_reach(&setup, &m).unwrap();
        assert!(
            (worst.max_deg - evaluated).abs() < 1e-9,
            "{} vs {evaluated}",
            worst.max_deg
        );
        assert!(worst.time > 0.0 && worst.time <= worst.duration);
        assert!(worst.joint_error_deg <= worst.max_deg + 1e-12);
    }

    /// A reduced sweep (5 cm evaluation steps) already shows the claim of docs/reproduction.md:
    /// no c in 0.8..3.0, variant or noise model brings the strip's maximum of eq (19), and so
    /// the full area's, down to the paper's 0.97 deg.
    #[test]
    fn no_configuration_brings_the_strip_maximum_under_the_paper() {
        let settings = Settings {
            eval_step_cm: Some(5.0),
            ..Settings::default()
        };
        let report = run(&settings, &Silent).unwrap().report;
        let lowest = report.settings["lowest"]["max_deg"].as_f64().unwrap();
        let swept = report
            .cells
            .iter()
            .filter(|c| c.metric == "strip_joint_max_deg")
            .count();
        assert_eq!(swept, NOISE.len() * VARIANTS.len() * candidates().len());
        assert!(lowest > TABLE_I.joint_max.get(Area::Full), "{lowest}");
    }
}
