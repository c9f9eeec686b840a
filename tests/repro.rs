//! Reduced runs of every `dmplab repro` experiment (coarse evaluation grids, the 50 and 25 cm
//! throwing grids, a few amplitudes), asserting the accuracy targets of the reproduction so CI
//! guards them; plus the `--json` output contract of the binary.

use dmp::Variant;
use dmplab_repro::{Area, CellFilter, Experiment, Method, Report, Settings, Silent};
use std::process::Command;

fn settings() -> Settings {
    Settings {
        // cargo runs the tests of this file in parallel: one evaluation thread each.
        threads: 1,
        ..Settings::default()
    }
}

fn measured(r: &Report, metric: &str, f: CellFilter) -> f64 {
    r.find(metric, &f)
        .unwrap_or_else(|| panic!("no cell {metric} {f:?}"))
        .measured
}

fn own(area: Area) -> CellFilter {
    CellFilter {
        area: Some(area),
        variant: Some(Variant::OwnGoal),
        ..CellFilter::default()
    }
}

#[test]
fn reaching_meets_table_i_targets_and_draws_fig_3() {
    let dir = std::env::temp_dir().join(format!("dmplab-repro-test-{}", std::process::id()));
    let s = Settings {
        eval_step_cm: Some(3.0),
        out_dir: Some(dir.clone()),
        ..settings()
    };
    let r = Experiment::Reaching.run(&s, &Silent).unwrap();
    let joint = measured(&r, "joint_avg_deg", own(Area::Inner));
    let cart = measured(&r, "cart_avg_cm", own(Area::Inner));
    assert!(
        joint <= 0.19,
        "Table I inner joint average {joint} deg > 0.19"
    );
    assert!(
        cart <= 0.09,
        "Table I inner Cartesian average {cart} cm > 0.09"
    );
    // The bandwidth is reported, and the validation-set error chose it: it is an interior local
    // minimum of the validation curve, not an end of the candidate range (where the curve would
    // still be falling and the range, not the data, would have picked c).
    let c = r.settings["bandwidth_c"].as_f64().unwrap();
    let minima: Vec<f64> = r.settings["bandwidth_local_minima"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_f64().unwrap())
        .collect();
    let candidates = dmplab_repro::validation::candidates();
    assert!(
        minima.iter().any(|m| (m - c).abs() < 1e-12),
        "c = {c} is not a local minimum of the validation curve (minima {minima:?})"
    );
    assert!(c > candidates[0] && c < candidates[candidates.len() - 1]);
    // Every cell carries the paper's number.
    assert!(r.cells.iter().all(|c| c.paper.is_some()));
    assert_eq!(r.cells.len(), 3 * 8);
    let png = std::fs::read(&r.figures[0]).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_single_dmp_is_an_order_of_magnitude_worse_than_generalization() {
    let s = Settings {
        eval_step_cm: Some(5.0),
        ..settings()
    };
    let single = Experiment::SingleDmp.run(&s, &Silent).unwrap();
    let central = |area| CellFilter {
        area: Some(area),
        example: Some("central".into()),
        ..CellFilter::default()
    };
    // Table II against Table I's targets: the joint error along the trajectory is an order of
    // magnitude above 0.19 deg, the final hand error above Table I's 0.09 cm.
    let joint = measured(&single, "joint_avg_deg", central(Area::Inner));
    let cart = measured(&single, "cart_avg_cm", central(Area::Full));
    assert!(joint > 1.9, "single DMP joint error only {joint} deg");
    assert!(cart > 0.09, "single DMP Cartesian error only {cart} cm");
    let nearest = measured(
        &single,
        "joint_avg_deg",
        CellFilter {
            area: Some(Area::Inner),
            example: Some("nearest".into()),
            ..CellFilter::default()
        },
    );
    assert!(
        nearest < joint,
        "the nearest example should beat the central one"
    );
}

#[test]
fn throwing_on_the_50_and_25_cm_grids_meets_table_iii_targets() {
    let s = Settings {
        grids: vec![50.0, 25.0],
        eval_step_cm: Some(10.0),
        ..settings()
    };
    let r = Experiment::Throwing.run(&s, &Silent).unwrap();
    let get = |grid: f64, m: Method, area: Area| {
        measured(
            &r,
            "throw_avg_cm",
            CellFilter {
                grid_cm: Some(grid),
                integrator: Some(m),
                ..own(area)
            },
        )
    };
    for (grid, paper_full, paper_inner) in [(50.0, 2.66, 2.00), (25.0, 1.19, 0.41)] {
        let (full, inner) = (
            get(grid, Method::Abm, Area::Full),
            get(grid, Method::Abm, Area::Inner),
        );
        assert!(
            full <= 1.5 * paper_full,
            "{grid} cm ABM full {full} cm vs paper {paper_full}"
        );
        assert!(
            inner <= 2.0 * paper_inner,
            "{grid} cm ABM inner {inner} cm vs paper {paper_inner}"
        );
        // Euler integration is worse than ABM (Section III-D).
        assert!(get(grid, Method::Euler, Area::Full) > full);
    }
    // Finer training grids throw more accurately.
    for area in Area::BOTH {
        assert!(get(25.0, Method::Abm, area) < get(50.0, Method::Abm, area));
    }
}

/// At every amplitude of a 1 cm sweep, the ten training amplitudes (0.10, 0.15, ..., 0.55 m)
/// and the 36 between them, the figure-8 error is in the millimetre range. Between training
/// amplitudes it rises above the error at the interior training ones (the saw-tooth of
/// docs/reproduction.md); at the training amplitudes the library's ends (one-sided data) are
/// worse than the interior, the top end worst of all.
#[test]
fn periodic_error_is_millimetres_between_training_amplitudes_and_largest_at_the_ends() {
    let s = Settings {
        amplitude_step_cm: Some(1.0),
        ..settings()
    };
    let r = Experiment::Periodic.run(&s, &Silent).unwrap();
    let training: Vec<f64> = r.settings["training_amplitudes_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_f64().unwrap())
        .collect();
    assert_eq!(training.len(), 10);
    let per_a: Vec<(f64, f64)> = r
        .cells
        .iter()
        .filter(|c| c.metric == "periodic_mean_mm" && c.variant.as_deref() == Some("own-goal"))
        .map(|c| (c.a_m.unwrap(), c.measured))
        .collect();
    assert_eq!(per_a.len(), 46);
    for &(a, e) in &per_a {
        assert!(
            e > 0.0 && e < 5.0,
            "A = {a}: {e} mm is not in the millimetre range"
        );
    }
    let is_training = |a: f64| training.iter().any(|t| (t - a).abs() < 1e-9);
    let (at_training, between): (Vec<_>, Vec<_>) =
        per_a.iter().copied().partition(|(a, _)| is_training(*a));
    assert_eq!((at_training.len(), between.len()), (10, 36));
    let max = |v: &[(f64, f64)]| v.iter().map(|p| p.1).fold(0.0, f64::max);
    let interior = &at_training[1..at_training.len() - 1];
    let (bottom, top) = (at_training[0].1, at_training[at_training.len() - 1].1);
    assert!(
        max(&between) > max(interior),
        "between training amplitudes {} mm, at the interior ones {} mm",
        max(&between),
        max(interior)
    );
    assert!(
        bottom > max(interior) && top > bottom,
        "ends {bottom} and {top} mm, interior at most {} mm",
        max(interior)
    );
    assert_eq!(r.settings["n_basis"].as_u64(), Some(60));
}

#[test]
fn bandwidth_curves_have_similar_minima_for_both_criteria() {
    let s = Settings {
        candidates: Some(vec![0.9, 1.2, 1.5, 2.2, 3.0]),
        ..settings()
    };
    let r = Experiment::Bandwidth.run(&s, &Silent).unwrap();
    let best = |study: &str, criterion: &str| {
        r.cells
            .iter()
            .find(|c| {
                c.metric == "best_c"
                    && c.study.as_deref() == Some(study)
                    && c.criterion.as_deref() == Some(criterion)
            })
            .unwrap()
            .measured
    };
    let traj = best("throwing", "validation_joint_avg_deg");
    let throw = best("throwing", "validation_throw_avg_cm");
    assert!(
        (traj - throw).abs() <= 0.31,
        "trajectory-error c {traj} vs throwing-error c {throw}"
    );
    assert!(r.cells.iter().filter(|c| c.c.is_some()).count() == 3 * 5);
}

#[test]
fn json_output_contract() {
    let out = Command::new(env!("CARGO_BIN_EXE_dmplab"))
        .args([
            "repro",
            "single-dmp",
            "--json",
            "--no-figures",
            "--eval-step",
            "10",
            "--threads",
            "1",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["experiment"], "single-dmp");
    assert!(v["settings"].is_object());
    assert!(v["figures"].is_array());
    let cells = v["cells"].as_array().unwrap();
    assert!(!cells.is_empty());
    for c in cells {
        for key in [
            "metric",
            "area",
            "integrator",
            "grid_cm",
            "variant",
            "paper",
            "measured",
        ] {
            assert!(c.get(key).is_some(), "cell without {key}: {c}");
        }
        assert!(c["measured"].is_number());
        assert!(["full", "inner"].contains(&c["area"].as_str().unwrap()));
    }
    // The text form names the paper's table.
    let text = Command::new(env!("CARGO_BIN_EXE_dmplab"))
        .args([
            "repro",
            "single-dmp",
            "--no-figures",
            "--eval-step",
            "10",
            "--threads",
            "1",
        ])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&text.stdout).contains("TABLE II"));
    let bad = Command::new(env!("CARGO_BIN_EXE_dmplab"))
        .args(["repro", "nope"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
}
