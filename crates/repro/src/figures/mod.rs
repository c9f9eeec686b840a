//! PNG figures like the paper's Figs. 3, 10, 11, 13 and 14 (plotters, bitmap backend).
//!
//! The experiments hand over what a figure shows as data ([`Figure`]); this module draws it
//! through the one chart helper (`figures/chart.rs`) and is the crate's only writer of files.
//! It knows nothing of the experiments: a figure is a function of its data.

mod cartesian;
mod chart;

pub use cartesian::CartesianErrors;

use crate::error::Result;
use crate::eval::DEG;
use crate::grid::Rect;
use chart::{Drawn, Frame, Style, canvas, colour, legend, line_key, span};
use dmp::Trajectory;
use plotters::prelude::*;
use std::f64::consts::PI;
use std::path::Path;

/// What one figure shows.
#[derive(Debug, Clone, PartialEq)]
pub enum Figure {
    ReachingExamples(ReachingExamples),
    ThrowingVelocities(ThrowingVelocities),
    Validation(ValidationCurves),
    Figure8Library(Figure8Library),
    Figure8Errors(Figure8Errors),
    CartesianErrors(CartesianErrors),
}

impl Figure {
    /// Draws the figure into `dir`; returns the file's path.
    pub fn draw(&self, dir: &Path) -> Result<String> {
        match self {
            Figure::ReachingExamples(d) => fig3(dir, d),
            Figure::ThrowingVelocities(d) => fig10(dir, d),
            Figure::Validation(d) => fig11(dir, d),
            Figure::Figure8Library(d) => fig13(dir, d),
            Figure::Figure8Errors(d) => fig14(dir, d),
            Figure::CartesianErrors(d) => cartesian::draw(dir, d),
        }
    }
}

/// Fig. 3: the reaching library.
#[derive(Debug, Clone, PartialEq)]
pub struct ReachingExamples {
    /// The example reaches in joint space (2 joints).
    pub trajectories: Vec<Trajectory>,
    pub targets: Vec<[f64; 2]>,
    pub area: Rect,
    pub inner: Rect,
    /// The common start of every reach.
    pub start: [f64; 2],
}

/// Joint velocity profile of a 2-joint movement: time and both joint velocities.
pub type Velocities = Vec<(f64, [f64; 2])>;

/// Fig. 10: the throwing library's velocities and the generalized ones.
#[derive(Debug, Clone, PartialEq)]
pub struct ThrowingVelocities {
    /// Training throws up to their release.
    pub training: Vec<Velocities>,
    pub targets: Vec<[f64; 2]>,
    /// In-between queries (cell centres) and the generalized throws there, up to release.
    pub centres: Vec<[f64; 2]>,
    pub generalized: Vec<Velocities>,
    /// One query, its generalized throw, and the indices of the examples that made it.
    pub probe: [f64; 2],
    pub probe_velocities: Velocities,
    pub used: Vec<usize>,
}

/// A validation curve, error against the bandwidth c, in a reporting unit.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaledCurve {
    pub unit: &'static str,
    /// `(c, error)` of the answered, finite points.
    pub points: Vec<(f64, f64)>,
}

/// Fig. 11: the validation-set error of a library against the bandwidth.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidationCurves {
    pub file: &'static str,
    pub title: &'static str,
    /// The trajectory error of eq (18) (left axis).
    pub trajectory: ScaledCurve,
    /// The throwing error, where measured (right axis).
    pub throwing: Option<ScaledCurve>,
}

/// Fig. 13: the figure-8 library.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure8Library {
    /// Training amplitudes A (m), the base frequency Omega(A) (rad/s) of each, one period of
    /// each hand path, and each example in joint space.
    pub amplitudes: Vec<f64>,
    pub omegas: Vec<f64>,
    pub hand_paths: Vec<Vec<(f64, f64)>>,
    pub joints: Vec<Trajectory>,
}

/// One variant's error of the generalized figure-8 per amplitude.
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorCurve {
    pub name: &'static str,
    /// `(A, mean error in mm)`.
    pub points: Vec<(f64, f64)>,
}

/// Fig. 14: the error of the generalized figure-8s.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure8Errors {
    pub training_amplitudes: Vec<f64>,
    pub curves: Vec<ErrorCurve>,
    /// One steady-state period of the generalized hand path at every evaluated amplitude.
    pub hand_paths: Vec<Vec<[f64; 2]>>,
}

fn rect_path(r: &Rect) -> Vec<(f64, f64)> {
    vec![
        (r.lo[0], r.lo[1]),
        (r.hi[0], r.lo[1]),
        (r.hi[0], r.hi[1]),
        (r.lo[0], r.hi[1]),
        (r.lo[0], r.lo[1]),
    ]
}

/// Fig. 3: the example reaches in joint space (left) and their targets with the full and the
/// inner training area (right).
fn fig3(dir: &Path, d: &ReachingExamples) -> Result<String> {
    canvas(dir, "fig3_reaching_examples.png", (1300, 560), |root| {
        let (left, right) = root.split_horizontally(760);
        let t_max = d
            .trajectories
            .iter()
            .map(|t| t.duration())
            .fold(0.0, f64::max);
        let angles = span(
            d.trajectories
                .iter()
                .flat_map(|t| t.positions().iter().map(|q| q * DEG)),
        );
        let mut chart = Frame {
            title: "Example trajectories in joint space",
            x: 0.0..t_max,
            y: angles,
            x_desc: "t (s)",
            y_desc: "joint angle (deg)",
            style: Style::LARGE,
        }
        .draw(&left)?;
        for joint in 0..2 {
            for (k, tr) in d.trajectories.iter().enumerate() {
                let series = LineSeries::new(
                    (0..tr.len()).map(|j| (tr.times()[j], tr.position(j)[joint] * DEG)),
                    colour(joint).mix(0.7),
                );
                let drawn = chart.draw_series(series)?;
                if k == 0 {
                    drawn
                        .label(format!("q{}", joint + 1))
                        .legend(line_key(colour(joint).into()));
                }
            }
        }
        legend(&mut chart, None, 15, 0.8)?;
        let mut chart = Frame {
            title: "Query points (targets)",
            x: 0.1..0.7,
            y: -0.6..0.6,
            x_desc: "x (m)",
            y_desc: "y (m)",
            style: Style {
                y_label_area: 55,
                ..Style::LARGE
            },
        }
        .draw(&right)?;
        for (rect, style, label) in [
            (&d.area, BLACK.stroke_width(2), "full area"),
            (&d.inner, colour(1).stroke_width(2), "inner area"),
        ] {
            chart
                .draw_series(std::iter::once(PathElement::new(rect_path(rect), style)))?
                .label(label)
                .legend(line_key(style));
        }
        chart.draw_series(
            d.targets
                .iter()
                .map(|t| Cross::new((t[0], t[1]), 5, colour(0).stroke_width(2))),
        )?;
        chart
            .draw_series(std::iter::once(Circle::new(
                (d.start[0], d.start[1]),
                6,
                colour(2).filled(),
            )))?
            .label("P0 (start)")
            .legend(|(x, y)| Circle::new((x + 10, y), 5, colour(2).filled()));
        legend(&mut chart, Some(SeriesLabelPosition::UpperLeft), 15, 0.8)
    })
}

/// A profile to draw, its line width, and whether it is drawn in black.
type Styled<'v> = (&'v Velocities, u32, bool);

/// One panel of joint velocities against time.
fn velocity_panel(
    area: &chart::Area<'_>,
    title: &str,
    t_max: f64,
    vel: std::ops::Range<f64>,
    curves: &[Styled<'_>],
) -> Drawn {
    let mut chart = Frame {
        title,
        x: 0.0..t_max,
        y: vel,
        x_desc: "t (s)",
        y_desc: "joint velocity (rad/s)",
        style: Style::PANEL,
    }
    .draw(area)?;
    for (points, width, black) in curves {
        for joint in 0..2 {
            let style = if *black {
                BLACK.stroke_width(*width)
            } else {
                colour(joint).mix(0.8).stroke_width(*width)
            };
            chart.draw_series(LineSeries::new(
                points.iter().map(|p| (p.0, p.1[joint])),
                style,
            ))?;
        }
    }
    Ok(())
}

/// Fig. 10: training velocities up to release (top left), generalized velocities at the cell
/// centres (bottom left), training targets and in-between queries (top right), the generalized
/// velocities at the probe query with those of the examples that were used (bottom right).
fn fig10(dir: &Path, d: &ThrowingVelocities) -> Result<String> {
    let t_max = d.training.iter().flatten().map(|p| p.0).fold(0.0, f64::max);
    let vel = span(d.training.iter().flatten().flat_map(|p| p.1));
    canvas(dir, "fig10_throwing_velocities.png", (1400, 1000), |root| {
        let panels = root.split_evenly((2, 2));
        fn thin(v: &[Velocities]) -> Vec<Styled<'_>> {
            v.iter().map(|c| (c, 1, false)).collect()
        }
        velocity_panel(
            &panels[0],
            &format!(
                "Training velocities up to release ({} examples)",
                d.training.len()
            ),
            t_max,
            vel.clone(),
            &thin(&d.training),
        )?;
        velocity_panel(
            &panels[2],
            &format!(
                "Generalized velocities, {} in-between queries",
                d.generalized.len()
            ),
            t_max,
            vel.clone(),
            &thin(&d.generalized),
        )?;
        let mut near: Vec<Styled<'_>> =
            d.used.iter().map(|&k| (&d.training[k], 1, false)).collect();
        near.push((&d.probe_velocities, 3, true));
        velocity_panel(
            &panels[3],
            &format!(
                "q = ({:.2}, {:.2}) m: generalized (black), {} examples used",
                d.probe[0],
                d.probe[1],
                d.used.len()
            ),
            t_max,
            vel.clone(),
            &near,
        )?;
        let mut chart = Frame {
            title: "Training targets (x) and in-between queries (o)",
            x: 1.0..5.4,
            y: 0.0..2.2,
            x_desc: "x (m)",
            y_desc: "y (m)",
            style: Style::PANEL,
        }
        .draw(&panels[1])?;
        chart.draw_series(
            d.targets
                .iter()
                .map(|t| Cross::new((t[0], t[1]), 6, colour(1).stroke_width(2))),
        )?;
        chart.draw_series(
            d.centres
                .iter()
                .map(|q| Circle::new((q[0], q[1]), 5, colour(0).stroke_width(2))),
        )?;
        chart.draw_series(std::iter::once(Circle::new(
            (d.probe[0], d.probe[1]),
            7,
            BLACK.filled(),
        )))?;
        Ok(())
    })
}

/// Fig. 11: validation-set error against the bandwidth c; the throwing error on the right axis.
fn fig11(dir: &Path, d: &ValidationCurves) -> Result<String> {
    let a = &d.trajectory.points;
    let cs = span(a.iter().map(|p| p.0));
    canvas(dir, d.file, (1000, 650), |root| {
        let ya = 0.0..span(a.iter().map(|p| p.1)).end;
        let yb = 0.0..d
            .throwing
            .as_ref()
            .map_or(1.0, |b| span(b.points.iter().map(|p| p.1)).end);
        let title = format!("Validation-set error vs bandwidth c - {}", d.title);
        let y_desc = format!("trajectory error, eq 18 ({})", d.trajectory.unit);
        let mut chart = Frame {
            title: &title,
            x: cs,
            y: ya,
            x_desc: "bandwidth c (eq 15)",
            y_desc: &y_desc,
            style: Style {
                margin: 15,
                y_label_area: 70,
                ..Style::LARGE
            },
        }
        .draw_dual(root, if d.throwing.is_some() { 70 } else { 10 }, yb)?;
        let c0 = colour(0);
        chart
            .draw_series(LineSeries::new(a.clone(), c0.stroke_width(2)))?
            .label(format!("trajectory error ({})", d.trajectory.unit))
            .legend(line_key(c0.stroke_width(2)));
        chart.draw_series(a.iter().map(|p| Cross::new(*p, 4, c0)))?;
        if let Some(b) = &d.throwing {
            chart
                .configure_secondary_axes()
                .y_label_formatter(&chart::tick)
                .y_desc(format!("throwing error ({})", b.unit))
                .label_style((chart::FONT, 15))
                .draw()?;
            let c1 = colour(1);
            chart
                .draw_secondary_series(LineSeries::new(b.points.clone(), c1.stroke_width(2)))?
                .label(format!("throwing error ({}, right axis)", b.unit))
                .legend(line_key(c1.stroke_width(2)));
            chart.draw_secondary_series(b.points.iter().map(|p| Circle::new(*p, 3, c1)))?;
        }
        legend(&mut chart, Some(SeriesLabelPosition::UpperLeft), 15, 0.85)
    })
}

/// Fig. 13: the figure-8 library in Cartesian space, its frequencies, and both joints.
fn fig13(dir: &Path, d: &Figure8Library) -> Result<String> {
    canvas(dir, "fig13_figure8_library.png", (1300, 950), |root| {
        let panels = root.split_evenly((2, 2));
        let mut chart = Frame {
            title: "Example figure-8s in Cartesian space",
            x: 0.0..0.6,
            y: -0.25..1.05,
            x_desc: "x (m)",
            y_desc: "y (m)",
            style: Style::PANEL,
        }
        .draw(&panels[0])?;
        for (k, path) in d.hand_paths.iter().enumerate() {
            chart.draw_series(LineSeries::new(path.iter().copied(), colour(k)))?;
        }
        let mut chart = Frame {
            title: "Frequencies of the examples",
            x: 0.05..0.6,
            y: 0.0..1.2,
            x_desc: "amplitude A (m)",
            y_desc: "frequency (Hz)",
            style: Style::PANEL,
        }
        .draw(&panels[1])?;
        let hz = |w: f64, m: f64| m * w / (2.0 * PI);
        for (m, label, i) in [(1.0, "x: Omega", 0), (2.0, "y: 2 Omega", 1)] {
            let c = colour(i);
            let points = || {
                d.amplitudes
                    .iter()
                    .zip(&d.omegas)
                    .map(move |(&a, &w)| (a, hz(w, m)))
            };
            chart
                .draw_series(LineSeries::new(points(), c))?
                .label(label)
                .legend(line_key(c.into()));
            chart.draw_series(points().map(|p| Circle::new(p, 4, c.filled())))?;
        }
        legend(&mut chart, Some(SeriesLabelPosition::LowerLeft), 14, 0.8)?;
        // One period of the slowest example, as in the paper's plot of the library.
        let slowest = d.omegas[d.omegas.len() - 1];
        let t_max = 2.0 * PI / slowest;
        for joint in 0..2 {
            let ys = span(
                d.joints
                    .iter()
                    .flat_map(|t| (0..t.len()).map(move |j| t.position(j)[joint] * DEG)),
            );
            let y_desc = format!("q{} (deg)", joint + 1);
            let title = format!("Joint {} of the 2R arm", joint + 1);
            let mut chart = Frame {
                title: &title,
                x: 0.0..t_max,
                y: ys,
                x_desc: "t (s)",
                y_desc: &y_desc,
                style: Style::PANEL,
            }
            .draw(&panels[2 + joint])?;
            for (k, t) in d.joints.iter().enumerate() {
                chart.draw_series(LineSeries::new(
                    (0..t.len())
                        .take_while(|&j| t.times()[j] <= t_max)
                        .map(|j| (t.times()[j], t.position(j)[joint] * DEG)),
                    colour(k),
                ))?;
            }
        }
        Ok(())
    })
}

/// Fig. 14: mean error of the generalized figure-8 against the amplitude, with the training
/// amplitudes marked; right: every fifth generalized hand path (own goal) over the library.
fn fig14(dir: &Path, d: &Figure8Errors) -> Result<String> {
    canvas(dir, "fig14_periodic_error.png", (1400, 600), |root| {
        let (left, right) = root.split_horizontally(900);
        let top = d
            .curves
            .iter()
            .flat_map(|c| c.points.iter().map(|p| p.1))
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        let mut chart = Frame {
            title: "Mean error of movement generalization",
            x: 0.08..0.57,
            y: 0.0..1.1 * top.max(1e-6),
            x_desc: "amplitude A (m), query",
            y_desc: "mean Cartesian error (mm)",
            style: Style::LARGE,
        }
        .draw(&left)?;
        for &a in &d.training_amplitudes {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(a, 0.0), (a, 1.1 * top)],
                RGBColor(200, 200, 200),
            )))?;
        }
        for (i, c) in d.curves.iter().enumerate() {
            let col = colour(i);
            chart
                .draw_series(LineSeries::new(c.points.clone(), col.stroke_width(2)))?
                .label(c.name)
                .legend(line_key(col.stroke_width(2)));
            chart.draw_series(c.points.iter().map(|p| Circle::new(*p, 3, col.filled())))?;
        }
        legend(&mut chart, Some(SeriesLabelPosition::UpperLeft), 15, 0.85)?;
        let mut chart = Frame {
            title: "Generalized hand paths (own goal)",
            x: 0.0..0.6,
            y: -0.25..1.05,
            x_desc: "x (m)",
            y_desc: "y (m)",
            style: Style {
                caption: 20,
                y_label_area: 55,
                labels: 14,
                ..Style::LARGE
            },
        }
        .draw(&right)?;
        for (k, p) in d.hand_paths.iter().enumerate().step_by(5) {
            chart.draw_series(LineSeries::new(
                p.iter().map(|h| (h[0], h[1])),
                colour(k / 5),
            ))?;
        }
        Ok(())
    })
}
