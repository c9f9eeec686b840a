//! Tables I and III with the library's own choices instead of the reproduction's tuning: the
//! bandwidth c chosen by the library itself (leave-one-out, [`LibraryConfig::with_auto_bandwidth`]),
//! the noise model of the examples (exact goals and durations, [`NoiseModel::Exact`]) and the
//! locally linear variant, for which leave-one-out also ranks the candidates. No ground truth
//! and no validation movements are used: the library answers at its own c.
//!
//! The reaching and throwing experiments choose c by the validation-set error at in-between
//! movements (Fig. 11), which a library in service does not have; this experiment shows what a
//! library built with defaults and asked without options gives on the paper's tables.

use super::Outcome;
use super::reaching::{Reaching, TableStats};
use super::throwing::Throwing;
use crate::Settings;
use crate::error::{ReproError, Result};
use crate::eval::{AreaStat, Progress, par_map};
use crate::paper::{TABLE_I, table_iii};
use crate::report::{Area, Cell, Method, Report};
use dmp::{AutoBandwidth, Example, LibraryConfig, NoiseModel, QueryOptions, TaskLibrary, Variant};
use serde_json::json;

/// The variant both libraries answer with: locally linear, the more accurate reading on both
/// studies (docs/reproduction.md, Tables I and III).
pub const VARIANT: Variant = Variant::LocalLinear;

/// The configuration of a library built with the defaults of this experiment: c by
/// leave-one-out with the variant's local model, exact outputs.
pub fn config(n_basis: usize) -> LibraryConfig {
    let mut config = LibraryConfig::discrete(n_basis);
    config.gp.noise = NoiseModel::Exact;
    let options = VARIANT.options();
    config.auto_bandwidth = Some(AutoBandwidth {
        goal: options.goal,
        local: options.local,
        ..AutoBandwidth::default()
    });
    config
}

/// The library of `examples` with [`config`].
pub fn library(examples: Vec<Example>, n_basis: usize) -> Result<TaskLibrary> {
    Ok(TaskLibrary::new(examples, config(n_basis))?)
}

/// The query options: the variant at the library's own c, means only.
pub fn options() -> QueryOptions {
    QueryOptions {
        bandwidth: None,
        variance: false,
        ..VARIANT.options()
    }
}

const METHODS: [Method; 2] = [Method::Abm, Method::Euler];

fn cell(study: &str, metric: &str, paper: Option<f64>, measured: f64) -> Cell {
    Cell::new("defaults", metric, paper, measured)
        .study(study)
        .variant(VARIANT)
}

/// Table I with the defaults.
fn reaching(settings: &Settings, progress: &dyn Progress) -> Result<(Vec<Cell>, f64)> {
    let setup = Reaching::default();
    let library = library(setup.examples()?, setup.n_basis)?;
    let c = library.bandwidth_selection().c;
    let (queries, _) = setup.evaluation_queries(settings);
    let inner = setup.inner();
    let opts = options();
    let errors = par_map(
        &queries,
        settings.threads,
        "defaults: reaching",
        progress,
        |&q| setup.evaluate(&library, q, &opts),
    );
    let mut stats = TableStats::default();
    for (q, e) in queries.iter().zip(errors) {
        stats.add(&e?, inner.contains(*q));
    }
    let cells = stats
        .cells("defaults", &TABLE_I)
        .into_iter()
        .map(|mut c| {
            c.study = Some("reaching".into());
            c.variant = Some(VARIANT.name().into());
            c
        })
        .collect();
    Ok((cells, c))
}

/// Table III with the defaults: one library per grid, each choosing its own c.
fn throwing(settings: &Settings, progress: &dyn Progress) -> Result<(Vec<Cell>, Vec<f64>)> {
    let setup = Throwing::default();
    let step = settings.eval_step_cm.unwrap_or(2.0) / 100.0;
    let queries = setup.area.grid(step);
    let opts = options();
    let mut cells = vec![];
    let mut chosen = vec![];
    for &grid_cm in &settings.grids {
        let spacing = grid_cm / 100.0;
        let library = library(setup.examples(spacing)?, setup.n_basis)?;
        chosen.push(library.bandwidth_selection().c);
        let inner = setup.area.inset(spacing);
        let label = format!("defaults: throwing {grid_cm} cm");
        let results = par_map(&queries, settings.threads, &label, progress, |&q| {
            let answer = library.generalize(&q, &opts)?;
            let mut out = [0.0; 2];
            for (slot, m) in out.iter_mut().zip(METHODS) {
                *slot = setup.miss(&answer, q, m)?;
            }
            Ok::<_, ReproError>(out)
        });
        let mut stats = [AreaStat::default(); 2];
        for (q, r) in queries.iter().zip(results) {
            for (s, miss) in stats.iter_mut().zip(r?) {
                s.add(100.0 * miss, inner.contains(*q));
            }
        }
        let paper = table_iii(grid_cm);
        for (mi, m) in METHODS.iter().enumerate() {
            for area in Area::BOTH {
                let s = stats[mi].get(area);
                let (pa, pm) = match (paper, m) {
                    (Some(p), Method::Abm) => {
                        (Some(p.abm_avg.get(area)), Some(p.abm_max.get(area)))
                    }
                    (Some(p), _) => (Some(p.euler_avg.get(area)), Some(p.euler_max.get(area))),
                    _ => (None, None),
                };
                for (metric, paper, measured) in [
                    ("throw_avg_cm", pa, s.mean()),
                    ("throw_max_cm", pm, s.max()),
                ] {
                    cells.push(
                        cell("throwing", metric, paper, measured)
                            .area(area)
                            .integrator(*m)
                            .grid(grid_cm),
                    );
                }
            }
        }
    }
    Ok((cells, chosen))
}

pub fn run(settings: &Settings, progress: &dyn Progress) -> Result<Outcome> {
    let (mut cells, reaching_c) = reaching(settings, progress)?;
    let (throwing_cells, throwing_c) = throwing(settings, progress)?;
    cells.extend(throwing_cells);
    let misses: Vec<String> = cells
        .iter()
        .filter(|c| c.paper.is_some_and(|p| c.measured > p))
        .map(|c| {
            format!(
                "{} {} {} {}{}: {:.3} > paper {:.3}",
                c.study.as_deref().unwrap_or(""),
                c.metric,
                c.area.map_or("", Area::name),
                c.integrator
                    .map_or(String::new(), |m| format!("{} ", m.name())),
                c.grid_cm.map_or(String::new(), |g| format!("{g} cm")),
                c.measured,
                c.paper.unwrap_or(f64::NAN)
            )
        })
        .collect();
    let mut notes = vec![format!(
        "defaults: {} variant, c chosen by the library (leave-one-out): reaching c = {reaching_c:.3}, throwing c = {:?} for the grids {:?} cm; GPR noise model exact",
        VARIANT.name(),
        throwing_c
            .iter()
            .map(|c| (c * 1000.0).round() / 1000.0)
            .collect::<Vec<_>>(),
        settings.grids
    )];
    if misses.is_empty() {
        notes.push("every cell meets the paper".into());
    } else {
        notes.push(format!("cells above the paper's: {}", misses.join("; ")));
    }
    let report = Report {
        experiment: "defaults".into(),
        settings: json!({
            "variant": VARIANT.name(),
            "gpr_noise": "exact",
            "bandwidth": "leave-one-out over the examples (AutoBandwidth with the variant's local model)",
            "reaching_c": reaching_c,
            "throwing_grids_cm": settings.grids,
            "throwing_c": throwing_c,
            "local_model": format!("{:?}", VARIANT.options().local),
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

    /// A reduced run (5 cm evaluation steps, the 50 and 25 cm throwing grids): with the
    /// library's own c, exact noise and the locally linear variant, every cell of Tables I and
    /// III with a paper number meets it except Table I's joint maximum over the full area
    /// (docs/reproduction.md says why), and the libraries chose their c themselves.
    #[test]
    fn defaults_meet_every_paper_cell_but_the_full_area_joint_maximum() {
        let settings = Settings {
            grids: vec![50.0, 25.0],
            eval_step_cm: Some(5.0),
            ..Settings::default()
        };
        let report = run(&settings, &Silent).unwrap().report;
        let mut checked = 0;
        for c in &report.cells {
            let Some(paper) = c.paper else { continue };
            let exempt = c.metric == "joint_max_deg" && c.area == Some(Area::Full);
            if !exempt {
                assert!(c.measured <= paper, "{c:?}");
                checked += 1;
            }
        }
        // Table I: 8 cells less the exempt one; Table III: 8 per grid.
        assert_eq!(checked, 7 + 2 * 8);
        // The libraries' c come from leave-one-out's candidates, not the configured 2.2 (which
        // is not one of them).
        let candidates = AutoBandwidth::default().candidates;
        assert!(!candidates.contains(&2.2));
        let reaching_c = report.settings["reaching_c"].as_f64().unwrap();
        assert!(candidates.contains(&reaching_c), "reaching c {reaching_c}");
        for c in report.settings["throwing_c"].as_array().unwrap() {
            assert!(candidates.contains(&c.as_f64().unwrap()), "throwing c {c}");
        }
    }
}
