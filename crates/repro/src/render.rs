//! Tables for a person, in the paper's layout, with the paper's number beside ours in every cell
//! as `ours (paper)`. Built from a [`Report`]'s cells alone, so text and JSON cannot disagree.

use crate::report::{Area, Cell, CellFilter, Method, Report};
use dmp::Variant;
use std::fmt::Write;

fn num(v: f64) -> String {
    if !v.is_finite() {
        "-".into()
    } else if v.abs() >= 100.0 {
        format!("{v:.1}")
    } else if v.abs() >= 10.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

fn cell_text(c: Option<&Cell>) -> String {
    match c {
        None => "n/a".into(),
        Some(c) => match c.paper {
            Some(p) => format!("{} ({})", num(c.measured), num(p)),
            None => num(c.measured),
        },
    }
}

fn cells_of<'a>(report: &'a Report, experiment: &'a str) -> impl Iterator<Item = &'a Cell> + 'a {
    report
        .cells
        .iter()
        .filter(move |c| c.experiment == experiment)
}

fn find<'a>(report: &'a Report, metric: &str, f: CellFilter) -> Option<&'a Cell> {
    report.find(metric, &f)
}

/// The whole report as text.
pub fn human(report: &Report) -> String {
    let mut out = String::new();
    for exp in [
        "reaching",
        "single-dmp",
        "throwing",
        "bandwidth",
        "periodic",
        "one-shot",
        "defaults",
        "cartesian",
    ] {
        if cells_of(report, exp).next().is_none() {
            continue;
        }
        match exp {
            "reaching" => reaching(&mut out, report),
            "single-dmp" => single_dmp(&mut out, report),
            "throwing" => throwing(&mut out, report),
            "bandwidth" => bandwidth(&mut out, report),
            "periodic" => periodic(&mut out, report),
            "defaults" => defaults(&mut out, report),
            "cartesian" => cartesian(&mut out, report),
            _ => one_shot(&mut out, report),
        }
    }
    if !report.notes.is_empty() {
        let _ = writeln!(out, "Notes");
        for n in &report.notes {
            let _ = writeln!(out, "  - {n}");
        }
        let _ = writeln!(out);
    }
    if !report.figures.is_empty() {
        let _ = writeln!(out, "Figures");
        for f in &report.figures {
            let _ = writeln!(out, "  {f}");
        }
    }
    out
}

/// The Cartesian grasping study: library against the one-DMP baseline at the in-between grasps.
fn cartesian(out: &mut String, report: &Report) {
    let _ = writeln!(
        out,
        "CARTESIAN  PA-10 grasps on a table: errors at the 16 in-between objects (mean over queries; max = largest)"
    );
    let _ = writeln!(
        out,
        "{:<26}{:>12}{:>12}{:>12}{:>12}{:>12}{:>12}",
        "", "pos mean", "pos max", "ori mean", "ori max", "pos final", "ori final"
    );
    let _ = writeln!(
        out,
        "{:<26}{:>12}{:>12}{:>12}{:>12}{:>12}{:>12}",
        "", "(mm)", "(mm)", "(deg)", "(deg)", "(mm)", "(deg)"
    );
    for (label, example) in [
        ("library (eq 12 + GPR)", "library"),
        ("one DMP, goal changed", "one-dmp"),
    ] {
        let _ = write!(out, "{label:<26}");
        for metric in [
            "position_mean_mm",
            "position_max_mm",
            "orientation_mean_deg",
            "orientation_max_deg",
            "position_final_mm",
            "orientation_final_deg",
        ] {
            let c = cells_of(report, "cartesian")
                .find(|c| c.metric == metric && c.example.as_deref() == Some(example));
            let _ = write!(out, "{:>12}", cell_text(c));
        }
        let _ = writeln!(out);
    }
    let _ = writeln!(out);
}

/// Tables I and II: rows average/max, columns joint full/inner, Cartesian full/inner.
fn reaching_table(out: &mut String, report: &Report, experiment: &str, base: CellFilter) {
    let _ = writeln!(
        out,
        "{:<16}{:^34}{:^34}",
        "", "Joint space (deg, trajectory)", "Cartesian (cm, final position)"
    );
    let _ = writeln!(
        out,
        "{:<16}{:>17}{:>17}{:>17}{:>17}",
        "Training area", "Full", "Inner", "Full", "Inner"
    );
    for (label, joint, cart) in [
        ("Average error", "joint_avg_deg", "cart_avg_cm"),
        ("Max. error", "joint_max_deg", "cart_max_cm"),
    ] {
        let _ = write!(out, "{label:<16}");
        for metric in [joint, cart] {
            for area in Area::BOTH {
                let f = CellFilter {
                    experiment: Some(experiment.into()),
                    area: Some(area),
                    ..base.clone()
                };
                let _ = write!(out, "{:>17}", cell_text(find(report, metric, f)));
            }
        }
        let _ = writeln!(out);
    }
    let _ = writeln!(out);
}

fn reaching(out: &mut String, report: &Report) {
    for v in Variant::ALL {
        let _ = writeln!(
            out,
            "TABLE I  Errors in reaching movements synthesized by LWR and GPR, 10 x 10 cm grid - variant {}  [ours (paper)]",
            v.name()
        );
        reaching_table(
            out,
            report,
            "reaching",
            CellFilter {
                variant: Some(v),
                ..CellFilter::default()
            },
        );
    }
}

fn single_dmp(out: &mut String, report: &Report) {
    for example in ["central", "nearest"] {
        let _ = writeln!(
            out,
            "TABLE II  Errors in reaching movements generated by a single DMP ({example} example), only the goal modulated  [ours (paper)]"
        );
        reaching_table(
            out,
            report,
            "single-dmp",
            CellFilter {
                example: Some(example.into()),
                ..CellFilter::default()
            },
        );
    }
}

fn throwing(out: &mut String, report: &Report) {
    for v in Variant::ALL {
        let title = format!(
            "TABLE III  Errors in the synthesized ball throws (distance from the target, cm) - variant {}  [ours (paper)]",
            v.name()
        );
        throwing_table(out, report, "throwing", v, &title);
    }
}

/// Table III of `experiment`'s cells of variant `v`, every grid present.
fn throwing_table(out: &mut String, report: &Report, experiment: &str, v: Variant, title: &str) {
    let mut grids: Vec<f64> = cells_of(report, experiment)
        .filter(|c| c.metric.starts_with("throw_"))
        .filter_map(|c| c.grid_cm)
        .collect();
    grids.sort_by(|a, b| b.total_cmp(a));
    grids.dedup();
    let _ = writeln!(out, "{title}");
    let _ = writeln!(
        out,
        "{:<16}{:^34}{:^34}{:>12}",
        "", "Adams-Bashforth-Moulton", "Euler", "Grid (cm)"
    );
    let _ = writeln!(
        out,
        "{:<16}{:>17}{:>17}{:>17}{:>17}",
        "Training area", "Full", "Inner", "Full", "Inner"
    );
    for &g in &grids {
        for (label, metric) in [
            ("Average error", "throw_avg_cm"),
            ("Max. error", "throw_max_cm"),
        ] {
            let _ = write!(out, "{label:<16}");
            for m in [Method::Abm, Method::Euler] {
                for area in Area::BOTH {
                    let f = CellFilter {
                        experiment: Some(experiment.into()),
                        area: Some(area),
                        integrator: Some(m),
                        grid_cm: Some(g),
                        variant: Some(v),
                        ..CellFilter::default()
                    };
                    let _ = write!(out, "{:>17}", cell_text(find(report, metric, f)));
                }
            }
            let _ = writeln!(out, "{:>12}", format!("{g}x{g}"));
        }
    }
    let _ = writeln!(out);
}

/// Tables I and III of the library defaults (`dmplab repro defaults`).
fn defaults(out: &mut String, report: &Report) {
    let v = crate::experiments::defaults::VARIANT;
    let _ = writeln!(
        out,
        "TABLE I  Reaching, library defaults (c by leave-one-out, exact GPR noise, variant {})  [ours (paper)]",
        v.name()
    );
    reaching_table(
        out,
        report,
        "defaults",
        CellFilter {
            variant: Some(v),
            ..CellFilter::default()
        },
    );
    let title = format!(
        "TABLE III  Throwing, library defaults (c by leave-one-out per grid, exact GPR noise, variant {})  [ours (paper)]",
        v.name()
    );
    throwing_table(out, report, "defaults", v, &title);
}

fn bandwidth(out: &mut String, report: &Report) {
    let _ = writeln!(
        out,
        "FIG. 11  Validation-set error against the bandwidth c (in-between queries, own goal, ABM)"
    );
    let series = [
        ("throwing", "validation_joint_avg_deg", "throw: eq18 (deg)"),
        ("throwing", "validation_throw_avg_cm", "throw: miss (cm)"),
        ("reaching", "validation_joint_avg_deg", "reach: eq18 (deg)"),
    ];
    let _ = write!(out, "{:>6}", "c");
    for (_, _, label) in series {
        let _ = write!(out, "{label:>20}");
    }
    let _ = writeln!(out);
    let mut cs: Vec<f64> = cells_of(report, "bandwidth").filter_map(|c| c.c).collect();
    cs.sort_by(f64::total_cmp);
    cs.dedup();
    for c in cs {
        let _ = write!(out, "{c:>6.1}");
        for (study, metric, _) in series {
            let v = cells_of(report, "bandwidth")
                .find(|x| x.metric == metric && x.study.as_deref() == Some(study) && x.c == Some(c))
                .map_or(f64::NAN, |x| x.measured);
            let _ = write!(out, "{:>20}", num(v));
        }
        let _ = writeln!(out);
    }
    for (study, metric, label) in series {
        let best = cells_of(report, "bandwidth").find(|x| {
            x.metric == "best_c"
                && x.study.as_deref() == Some(study)
                && x.criterion.as_deref() == Some(metric)
        });
        let minima: Vec<String> = cells_of(report, "bandwidth")
            .filter(|x| {
                x.metric == "local_minimum_c"
                    && x.study.as_deref() == Some(study)
                    && x.criterion.as_deref() == Some(metric)
            })
            .map(|x| format!("{:.1}", x.measured))
            .collect();
        let _ = writeln!(
            out,
            "  {label}: best c = {}  local minima: {}",
            cell_text(best),
            if minima.is_empty() {
                "none".into()
            } else {
                minima.join(", ")
            }
        );
    }
    let _ = writeln!(out);
}

fn periodic(out: &mut String, report: &Report) {
    let _ = writeln!(
        out,
        "FIG. 14  Mean Cartesian error of the generalized figure-8 (mm); the paper gives no numbers (millimetre range, rising with A, largest at the library's ends)"
    );
    let _ = write!(out, "{:>8}", "A (m)");
    for v in Variant::ALL {
        let _ = write!(out, "{:>15}", v.name());
    }
    let _ = writeln!(out);
    let mut amps: Vec<f64> = cells_of(report, "periodic").filter_map(|c| c.a_m).collect();
    amps.sort_by(f64::total_cmp);
    amps.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    for a in amps {
        let _ = write!(out, "{a:>8.2}");
        for v in Variant::ALL {
            let c = cells_of(report, "periodic").find(|c| {
                c.metric == "periodic_mean_mm"
                    && c.variant.as_deref() == Some(v.name())
                    && c.a_m.is_some_and(|x| (x - a).abs() < 1e-9)
            });
            let _ = write!(out, "{:>15}", c.map_or("-".into(), |c| num(c.measured)));
        }
        let _ = writeln!(out);
    }
    for (label, metric) in [("average", "periodic_avg_mm"), ("max", "periodic_max_mm")] {
        for area in Area::BOTH {
            let _ = write!(out, "{:>8}", format!("{label} {}", area.name()));
            for v in Variant::ALL {
                let f = CellFilter {
                    experiment: Some("periodic".into()),
                    area: Some(area),
                    variant: Some(v),
                    ..CellFilter::default()
                };
                let _ = write!(out, "{:>15}", cell_text(find(report, metric, f)));
            }
            let _ = writeln!(out);
        }
    }
    let _ = writeln!(out);
}

fn one_shot(out: &mut String, report: &Report) {
    let _ = writeln!(
        out,
        "ONE-SHOT  A DMP fitted to one 7-DOF minimum-jerk demonstration and rolled out with every integrator (rad)"
    );
    let metrics = [
        ("mean error", "reproduction_avg_rad"),
        ("max error", "reproduction_max_rad"),
        ("|y(tau) - g|", "goal_error_rad"),
    ];
    let _ = write!(out, "{:<8}", "method");
    for (label, _) in metrics {
        let _ = write!(out, "{label:>15}");
    }
    let _ = writeln!(out);
    for m in [Method::Euler, Method::Rk4, Method::Abm] {
        let _ = write!(out, "{:<8}", m.name());
        for (_, metric) in metrics {
            let f = CellFilter {
                experiment: Some("one-shot".into()),
                integrator: Some(m),
                ..CellFilter::default()
            };
            let v = find(report, metric, f).map_or(f64::NAN, |c| c.measured);
            let _ = write!(out, "{:>15}", format!("{v:.3e}"));
        }
        let _ = writeln!(out);
    }
    let _ = writeln!(out);
}
