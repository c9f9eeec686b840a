//! How well a library chooses its own bandwidth: the c of leave-one-out cross-validation over
//! the library's examples ([`dmp::leave_one_out_curve`], what `LibraryConfig::auto_bandwidth`
//! runs) against the best fixed c of the ground-truth validation curve (eq 18 at in-between
//! queries, [`crate::validation`]), on the seeded reaching and throwing grids and on a
//! scattered reaching library.
//!
//! It reproduces nothing of the paper (which chose c by the validation set only): `dmplab repro
//! auto-bandwidth` prints the table of docs/reproduction.md ("Automatic bandwidth"), and the
//! test below asserts the 10 % bound.

use super::Outcome;
use super::reaching::Reaching;
use super::throwing::Throwing;
use crate::Settings;
use crate::error::Result;
use crate::eval::{DEG, Progress};
use crate::report::{Cell, Report};
use crate::validation::{ValidationItem, trajectory_curve};
use dmp::{AutoBandwidth, Example, LibraryConfig, QueryHull, TaskLibrary, leave_one_out_curve};

/// One library: the automatic c and the best fixed c, with their in-between errors (eq 18,
/// radians).
#[derive(Debug, Clone, PartialEq)]
pub struct AutoVsFixed {
    pub library: String,
    pub examples: usize,
    pub validation_items: usize,
    /// The c leave-one-out chose and the validation error at it.
    pub auto_c: f64,
    pub auto_error: f64,
    /// The minimiser of the validation curve over `candidates` and its error.
    pub best_c: f64,
    pub best_error: f64,
}

impl AutoVsFixed {
    /// `auto_error / best_error`: 1 is as good as the best fixed c.
    pub fn ratio(&self) -> f64 {
        self.auto_error / self.best_error
    }
}

/// Compares the automatic c of `library` with the best of `candidates` on `validation`
/// (items outside the convex hull of the example queries are dropped: extrapolation is not what
/// c is chosen for).
pub fn compare(
    name: &str,
    library: &TaskLibrary,
    validation: &[ValidationItem],
    candidates: &[f64],
    auto: &AutoBandwidth,
) -> Result<AutoVsFixed> {
    let queries: Vec<Vec<f64>> = library.examples().iter().map(|e| e.query.clone()).collect();
    let hull = QueryHull::new(&queries);
    let inside: Vec<ValidationItem> = validation
        .iter()
        .filter(|v| hull.contains(&v.query))
        .cloned()
        .collect();
    let loo = leave_one_out_curve(library, auto)?;
    let ground_truth = trajectory_curve(library, &inside, candidates)?;
    let at_auto = trajectory_curve(library, &inside, &[loo.best])?;
    let best = ground_truth
        .points
        .iter()
        .find(|p| p.c == ground_truth.best)
        .map_or(f64::NAN, |p| p.error);
    Ok(AutoVsFixed {
        library: name.into(),
        examples: library.len(),
        validation_items: inside.len(),
        auto_c: loo.best,
        auto_error: at_auto.points[0].error,
        best_c: ground_truth.best,
        best_error: best,
    })
}

/// A reaching library with `count` targets drawn uniformly (deterministically) over the
/// training area of [`Reaching`], and the in-between queries of its 10 cm grid as validation.
pub fn scattered_reaching(setup: &Reaching, count: usize, seed: u64) -> Result<TaskLibrary> {
    let mut state = seed;
    let examples = (0..count)
        .map(|_| {
            let target = [0, 1].map(|i| {
                setup.area.lo[i] + (setup.area.hi[i] - setup.area.lo[i]) * uniform(&mut state)
            });
            Ok(Example {
                query: target.to_vec(),
                trajectory: setup.trajectory(target)?,
                periodic: None,
                extras: vec![],
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(TaskLibrary::new(
        examples,
        LibraryConfig::discrete(setup.n_basis),
    )?)
}

/// Deterministic uniform numbers in [0, 1) (a 64-bit LCG, Knuth's MMIX constants).
fn uniform(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

/// The comparison on the seeded libraries: reaching (10 cm grid), throwing (50 cm and 25 cm
/// grids) and 45 scattered reaching targets, against the candidates `candidates`.
pub fn seeded_comparison(candidates: &[f64]) -> Result<Vec<AutoVsFixed>> {
    let auto = AutoBandwidth::default();
    let reaching = Reaching::default();
    let throwing = Throwing::default();
    let mut rows = vec![compare(
        "reaching, 10 cm grid",
        &reaching.library()?,
        &reaching.validation()?,
        candidates,
        &auto,
    )?];
    for spacing in [0.5, 0.25] {
        rows.push(compare(
            &format!("throwing, {} cm grid", spacing * 100.0),
            &throwing.library(spacing)?,
            &throwing.validation(spacing)?,
            candidates,
            &auto,
        )?);
    }
    rows.push(compare(
        "reaching, 45 scattered targets",
        &scattered_reaching(&reaching, 45, 7)?,
        &reaching.validation()?,
        candidates,
        &auto,
    )?);
    Ok(rows)
}

/// Runs the comparison over the settings' candidates ([`Settings::candidates`]).
pub fn run(settings: &Settings, progress: &dyn Progress) -> Result<Outcome> {
    progress.start("auto-bandwidth", 1);
    let rows = seeded_comparison(&settings.candidates())?;
    progress.finish();
    let mut cells = vec![];
    for r in &rows {
        for (metric, value) in [
            ("examples", r.examples as f64),
            ("validation_items", r.validation_items as f64),
            ("auto_c", r.auto_c),
            ("auto_error_deg", r.auto_error * DEG),
            ("best_c", r.best_c),
            ("best_error_deg", r.best_error * DEG),
            ("ratio", r.ratio()),
        ] {
            cells.push(Cell::new("auto-bandwidth", metric, None, value).study(&r.library));
        }
    }
    let report = Report {
        experiment: "auto-bandwidth".into(),
        settings: serde_json::json!({
            "auto": "leave-one-out over the examples, 49 geometric candidates 0.4..5 (AutoBandwidth::default)",
            "fixed_candidates": settings.candidates(),
            "error": "eq 18 (deg) at the in-between queries inside the hull of the example queries, own goal, ABM",
        }),
        cells,
        figures: vec![],
        notes: rows.iter().map(describe).collect(),
    };
    Ok(Outcome::without_figures(report))
}

/// One line per library.
pub fn describe(r: &AutoVsFixed) -> String {
    format!(
        "{}: M = {}, {} in-between items; auto c = {:.3} -> {:.4} deg; best fixed c = {:.2} -> {:.4} deg; ratio {:.3}",
        r.library,
        r.examples,
        r.validation_items,
        r.auto_c,
        r.auto_error * DEG,
        r.best_c,
        r.best_error * DEG,
        r.ratio()
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validation::candidates;

    /// The c a library picks from its own examples generalizes to in-between queries within
    /// 10 % of the best fixed c (the ground truth the library cannot see), on every seeded
    /// library: reaching and throwing grids and scattered reaching targets.
    #[test]
    fn automatic_bandwidth_is_within_ten_percent_of_the_best_fixed_one() {
        let rows = seeded_comparison(&candidates()).unwrap();
        for r in &rows {
            eprintln!("{}", describe(r));
        }
        for r in &rows {
            assert!(r.ratio() <= 1.1, "{r:?}");
        }
    }
}
