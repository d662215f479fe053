//! Scatter plots coloured by a value: each point a disc whose colour is its value on the viridis
//! scale, with a colour bar naming the value (the paper's Fig. 8, a t-SNE map coloured by r^m).

use std::path::{Path, PathBuf};

use nalgebra::Vector2;

use super::axes::{Frame, Margins, XTicks, axis_range, draw_color_bar, title_margin, viridis};
use super::gif::write_png;
use super::plot::PlotError;
use super::raster::{Canvas, Shape2, darken, rgb};
use super::render::RgbaImage;

/// One point: its position and the value that colours it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScatterPoint {
    pub x: f64,
    pub y: f64,
    pub value: f64,
}

/// A scatter chart and its colour scale.
#[derive(Clone, Debug)]
pub struct ScatterChart {
    /// Title; may hold a line break.
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// What the colour shows, written beside the colour bar.
    pub color_label: String,
    pub points: Vec<ScatterPoint>,
    /// Disc radius in pixels.
    pub radius: f64,
    pub width: usize,
    pub height: usize,
}

/// Room right of the data box for the colour bar, its ticks and its label.
const BAR_SPACE: usize = 96;

/// The range the colours span: the values' minimum to maximum (widened when flat).
pub fn color_range(points: &[ScatterPoint]) -> (f64, f64) {
    let (lo, hi) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.value), b.max(p.value)));
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    if hi - lo <= 1e-12 * hi.abs().max(1.0) { (lo - 0.5, hi + 0.5) } else { (lo, hi) }
}

/// Draws `chart`: axes, the points (lowest values first, so the extremes of a dense cloud show),
/// each a disc with a darker rim, and the colour bar on the right.
pub fn render_scatter(chart: &ScatterChart) -> Result<RgbaImage, PlotError> {
    let (w, h) = (chart.width, chart.height);
    if w < 320 || h < 200 {
        return Err(PlotError::TooSmall { width: w, height: h });
    }
    if chart.points.is_empty() {
        return Err(PlotError::NoData(format!("{}: no points", chart.title)));
    }
    if let Some(p) = chart.points.iter().find(|p| !(p.x.is_finite() && p.y.is_finite() && p.value.is_finite())) {
        return Err(PlotError::BadData(format!("{}: point {p:?} is not finite", chart.title)));
    }
    if !(chart.radius.is_finite() && chart.radius > 0.0) {
        return Err(PlotError::BadData(format!("{}: radius {} must be > 0", chart.title, chart.radius)));
    }
    let margins = Margins { left: 64, right: BAR_SPACE, top: title_margin(&chart.title), bottom: 40 };
    let frame = Frame::new(
        w,
        h,
        margins,
        axis_range(chart.points.iter().map(|p| p.x)),
        axis_range(chart.points.iter().map(|p| p.y)),
    );
    let mut canvas = Canvas::new(w, h, [1.0; 3]);
    frame.draw(&mut canvas, &chart.title, &chart.x_label, &chart.y_label, XTicks::Numeric);
    let (lo, hi) = color_range(&chart.points);
    let mut order: Vec<&ScatterPoint> = chart.points.iter().collect();
    order.sort_by(|a, b| a.value.total_cmp(&b.value));
    for p in order {
        let c = Vector2::new(frame.px(p.x), frame.py(p.y));
        let color = rgb(viridis((p.value - lo) / (hi - lo)));
        canvas.fill_shape(&Shape2::Stadium { a: c, b: c, radius: chart.radius }, color, darken(color, 0.55), 1.0, 0.8);
    }
    draw_color_bar(&mut canvas, frame.right as i64 + 18, 14, frame.top, frame.bottom, (lo, hi), &chart.color_label);
    Ok(RgbaImage { width: w as u32, height: h as u32, pixels: canvas.into_rgba() })
}

/// Renders `chart` into the PNG file `out`.
pub fn write_scatter(chart: &ScatterChart, out: &Path) -> Result<PathBuf, PlotError> {
    Ok(write_png(out, &render_scatter(chart)?)?)
}
