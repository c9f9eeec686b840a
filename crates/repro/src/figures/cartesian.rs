//! The Cartesian study's figure: position and orientation error along the grasp (normalized
//! time) at every in-between query, for the library and for the one-DMP baseline.

use super::chart::{Frame, Style, canvas, colour, legend, line_key};
use crate::error::Result;
use plotters::prelude::*;
use std::path::Path;

/// Per in-between query, `(s, position error mm, orientation error deg)` along the movement.
#[derive(Debug, Clone, PartialEq)]
pub struct CartesianErrors {
    pub library: Vec<Vec<(f64, f64, f64)>>,
    pub baseline: Vec<Vec<(f64, f64, f64)>>,
}

pub(super) fn draw(dir: &Path, d: &CartesianErrors) -> Result<String> {
    canvas(dir, "cartesian_grasp_errors.png", (1400, 560), |root| {
        let (left, right) = root.split_horizontally(700);
        let all = || d.library.iter().chain(&d.baseline).flatten();
        let top_p = all().map(|c| c.1).fold(0.0, f64::max).max(1e-6) * 1.05;
        let top_o = all().map(|c| c.2).fold(0.0, f64::max).max(1e-6) * 1.05;
        for (area, title, y_desc, top, pick) in [
            (
                &left,
                "Position error at the 16 in-between grasps",
                "position error (mm)",
                top_p,
                (|c: &(f64, f64, f64)| c.1) as fn(&(f64, f64, f64)) -> f64,
            ),
            (
                &right,
                "Orientation error at the 16 in-between grasps",
                "orientation error (deg)",
                top_o,
                |c: &(f64, f64, f64)| c.2,
            ),
        ] {
            let mut chart = Frame {
                title,
                x: 0.0..1.0,
                y: 0.0..top,
                x_desc: "normalized time t / tau",
                y_desc,
                style: Style::PANEL,
            }
            .draw(area)?;
            for (i, (curves, name)) in [
                (&d.library, "library (eq 12 + GPR)"),
                (&d.baseline, "one DMP, goal changed"),
            ]
            .into_iter()
            .enumerate()
            {
                let col = colour(i);
                for (k, c) in curves.iter().enumerate() {
                    let drawn = chart.draw_series(LineSeries::new(
                        c.iter().map(|p| (p.0, pick(p))),
                        col.mix(0.7).stroke_width(2),
                    ))?;
                    if k == 0 {
                        drawn.label(name).legend(line_key(col.stroke_width(2)));
                    }
                }
            }
            legend(&mut chart, Some(SeriesLabelPosition::UpperLeft), 14, 0.85)?;
        }
        Ok(())
    })
}
