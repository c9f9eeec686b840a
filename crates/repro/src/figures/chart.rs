//! The one chart helper of the figures: a PNG canvas, a framed chart (caption, axes, mesh,
//! tick labels) built from a [`Frame`], legends, and the shared colours and number formats.
//!
//! Text is drawn with DejaVu Sans from the `dejavu` crate, registered with plotters' `ab_glyph`
//! font table, so no system font library is needed.

use crate::error::{ReproError, Result};
use plotters::chart::DualCoordChartContext;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Once;

pub(super) const FONT: &str = "sans-serif";

/// A drawing area of the canvas.
pub(super) type Area<'b> = DrawingArea<BitMapBackend<'b>, Shift>;

/// A chart with linear axes on `f64`.
pub(super) type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A chart with a second y axis on the right.
pub(super) type DualChart<'a, 'b> = DualCoordChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<RangedCoordf64, RangedCoordf64>,
    Cartesian2d<RangedCoordf64, RangedCoordf64>,
>;

/// What a drawing step returns: plotters' errors, turned into [`ReproError::Figure`] with the
/// file's path by [`canvas`].
pub(super) type Drawn = std::result::Result<(), Box<dyn std::error::Error + Send + Sync>>;

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bundled font is a valid TTF; if registration failed, text would be missing but
        // every line would still be drawn.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
    });
}

/// Creates `dir`, hands a white canvas of `size` to `draw` and writes it to `dir/name` as an
/// RGB PNG at the best compression (plotters' own encoder compresses less). Returns the path.
pub(super) fn canvas(
    dir: &Path,
    name: &str,
    size: (u32, u32),
    draw: impl FnOnce(&Area<'_>) -> Drawn,
) -> Result<String> {
    register_font();
    std::fs::create_dir_all(dir)?;
    let path: PathBuf = dir.join(name);
    let fail = |e: &dyn std::fmt::Debug| ReproError::Figure {
        path: path.display().to_string(),
        message: format!("{e:?}"),
    };
    let mut pixels = vec![0u8; 3 * size.0 as usize * size.1 as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        draw(&root).map_err(|e| fail(&e))?;
        root.present().map_err(|e| fail(&e))?;
    }
    let file = std::io::BufWriter::new(std::fs::File::create(&path)?);
    let mut encoder = png::Encoder::new(file, size.0, size.1);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Best);
    encoder.set_filter(png::FilterType::Paeth);
    encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    let mut writer = encoder.write_header().map_err(|e| fail(&e))?;
    writer.write_image_data(&pixels).map_err(|e| fail(&e))?;
    writer.finish().map_err(|e| fail(&e))?;
    Ok(path.display().to_string())
}

/// The sizes of a chart's frame (pixels and font sizes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Style {
    pub caption: u32,
    pub margin: u32,
    pub x_label_area: u32,
    pub y_label_area: u32,
    pub labels: u32,
}

impl Style {
    /// A chart that fills half a figure or more.
    pub const LARGE: Style = Style {
        caption: 22,
        margin: 12,
        x_label_area: 45,
        y_label_area: 60,
        labels: 15,
    };
    /// One panel of a 2 x 2 figure.
    pub const PANEL: Style = Style {
        caption: 20,
        margin: 10,
        x_label_area: 40,
        y_label_area: 55,
        labels: 14,
    };
}

/// A chart's caption, axis ranges and axis descriptions, drawn in `style`.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Frame<'t> {
    pub title: &'t str,
    pub x: Range<f64>,
    pub y: Range<f64>,
    pub x_desc: &'t str,
    pub y_desc: &'t str,
    pub style: Style,
}

impl Frame<'_> {
    fn builder<'a, 'b>(&self, area: &'a Area<'b>) -> ChartBuilder<'a, 'b, BitMapBackend<'b>> {
        let mut b = ChartBuilder::on(area);
        b.caption(self.title, (FONT, self.style.caption))
            .margin(self.style.margin)
            .x_label_area_size(self.style.x_label_area)
            .y_label_area_size(self.style.y_label_area);
        b
    }

    fn mesh(&self, chart: &mut Chart<'_, '_>) -> Drawn {
        chart
            .configure_mesh()
            .light_line_style(TRANSPARENT)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .x_desc(self.x_desc)
            .y_desc(self.y_desc)
            .label_style((FONT, self.style.labels))
            .draw()?;
        Ok(())
    }

    /// The chart on `area`, its mesh drawn.
    pub fn draw<'a, 'b>(
        &self,
        area: &'a Area<'b>,
    ) -> std::result::Result<Chart<'a, 'b>, Box<dyn std::error::Error + Send + Sync>> {
        let mut chart = self
            .builder(area)
            .build_cartesian_2d(self.x.clone(), self.y.clone())?;
        self.mesh(&mut chart)?;
        Ok(chart)
    }

    /// The chart on `area` with a second y axis over `secondary_y`, `right_label_area` pixels
    /// wide; the primary mesh drawn, the secondary axis left to the caller.
    pub fn draw_dual<'a, 'b>(
        &self,
        area: &'a Area<'b>,
        right_label_area: u32,
        secondary_y: Range<f64>,
    ) -> std::result::Result<DualChart<'a, 'b>, Box<dyn std::error::Error + Send + Sync>> {
        let mut chart = self
            .builder(area)
            .right_y_label_area_size(right_label_area)
            .build_cartesian_2d(self.x.clone(), self.y.clone())?
            .set_secondary_coord(self.x.clone(), secondary_y);
        self.mesh(&mut chart)?;
        Ok(chart)
    }
}

/// Draws the legend of `chart` at `position` (plotters' default where `None`) over a white
/// background of opacity `opacity`.
pub(super) fn legend<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    position: Option<SeriesLabelPosition>,
    font: u32,
    opacity: f64,
) -> Drawn {
    let mut labels = chart.configure_series_labels();
    if let Some(p) = position {
        labels.position(p);
    }
    labels
        .label_font((FONT, font))
        .background_style(WHITE.mix(opacity))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// A legend entry drawn as a short line in `style`.
pub(super) fn line_key(
    style: ShapeStyle,
) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> + 'static {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style)
}

/// Axis tick label: as few decimals as the value needs, and never "-0".
pub(super) fn tick(v: &f64) -> String {
    let v = if v.abs() < 1e-12 { 0.0 } else { *v };
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// The `i`-th colour of the figures' palette (cycling).
pub(super) fn colour(i: usize) -> RGBColor {
    const C: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(23, 190, 207),
    ];
    C[i % C.len()]
}

/// Range of the finite values with a 5 % margin (`0..1` if there are none).
pub(super) fn span(values: impl IntoIterator<Item = f64>) -> Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let pad = 0.05 * (hi - lo).max(1e-9);
    (lo - pad)..(hi + pad)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_and_spans() {
        assert_eq!(tick(&-1e-13), "0");
        assert_eq!(tick(&2.5), "2.5");
        assert_eq!(tick(&-0.0004), "0");
        assert_eq!(tick(&1.0), "1");
        let s = span([1.0, f64::NAN, 3.0]);
        assert!((s.start - 0.9).abs() < 1e-12 && (s.end - 3.1).abs() < 1e-12);
        assert_eq!(span([f64::NAN]), 0.0..1.0);
    }
}
