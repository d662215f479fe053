//! Line charts with a shaded band: each series is a mean line over its x values with the band
//! mean ± std drawn under it (learning curves over seeds, the paper's Fig. 7).
//!
//! [`BandSeries::from_runs`] computes the mean and the (population) standard deviation at each x
//! over several curves; [`render_band_chart`] draws one or more series with a legend that names the
//! line and the band.

use std::path::{Path, PathBuf};

use nalgebra::Vector2;

use super::axes::{Frame, Margins, XTicks, axis_range, title_margin};
use super::font;
use super::gif::write_png;
use super::plot::{PlotError, series_color};
use super::raster::{Canvas, Shape2, rgb};
use super::render::RgbaImage;

/// A mean line and its ± std band, one value of each per x.
#[derive(Clone, Debug, PartialEq)]
pub struct BandSeries {
    /// Legend text of the line.
    pub label: String,
    pub x: Vec<f64>,
    pub mean: Vec<f64>,
    pub std: Vec<f64>,
}

impl BandSeries {
    /// Mean and population standard deviation at each x over `curves` (each a y per x, all as
    /// long as `x`).
    pub fn from_runs(label: &str, x: Vec<f64>, curves: &[Vec<f64>]) -> Result<Self, PlotError> {
        if curves.is_empty() || x.is_empty() {
            return Err(PlotError::NoData(format!("{label}: no curves to average")));
        }
        if let Some((k, c)) = curves.iter().enumerate().find(|(_, c)| c.len() != x.len()) {
            return Err(PlotError::BadData(format!(
                "{label}: curve {k} has {} values for {} x values",
                c.len(),
                x.len()
            )));
        }
        let n = curves.len() as f64;
        let mean: Vec<f64> = (0..x.len()).map(|i| curves.iter().map(|c| c[i]).sum::<f64>() / n).collect();
        let std =
            (0..x.len()).map(|i| (curves.iter().map(|c| (c[i] - mean[i]).powi(2)).sum::<f64>() / n).sqrt()).collect();
        Ok(Self { label: label.into(), x, mean, std })
    }

    /// mean − std at each x.
    pub fn lower(&self) -> Vec<f64> {
        self.mean.iter().zip(&self.std).map(|(m, s)| m - s).collect()
    }

    /// mean + std at each x.
    pub fn upper(&self) -> Vec<f64> {
        self.mean.iter().zip(&self.std).map(|(m, s)| m + s).collect()
    }

    fn check(&self) -> Result<(), PlotError> {
        let n = self.x.len();
        if n == 0 {
            return Err(PlotError::NoData(format!("{}: no points", self.label)));
        }
        if self.mean.len() != n || self.std.len() != n {
            return Err(PlotError::BadData(format!(
                "{}: {} x values, {} means, {} stds",
                self.label,
                n,
                self.mean.len(),
                self.std.len()
            )));
        }
        let finite = |v: &[f64]| v.iter().all(|v| v.is_finite());
        if !(finite(&self.x) && finite(&self.mean) && finite(&self.std)) || self.std.iter().any(|s| *s < 0.0) {
            return Err(PlotError::BadData(format!("{}: values must be finite and stds >= 0", self.label)));
        }
        if self.x.windows(2).any(|w| w[1] <= w[0]) {
            return Err(PlotError::BadData(format!("{}: x values must increase", self.label)));
        }
        Ok(())
    }
}

/// A chart of band series.
#[derive(Clone, Debug)]
pub struct BandChart {
    /// Title; may hold a line break.
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// Legend text of the shaded band (e.g. "+/- 1 std over 3 seeds").
    pub band_label: String,
    pub series: Vec<BandSeries>,
    pub width: usize,
    pub height: usize,
}

/// Opacity of a band over the white background.
const BAND_ALPHA: f32 = 0.28;

/// Draws `chart`: axes, each series' band (a light tint of its line colour) and its mean line over
/// it, and the legend in the top-right corner.
pub fn render_band_chart(chart: &BandChart) -> Result<RgbaImage, PlotError> {
    let (w, h) = (chart.width, chart.height);
    if w < 240 || h < 160 {
        return Err(PlotError::TooSmall { width: w, height: h });
    }
    if chart.series.is_empty() {
        return Err(PlotError::NoData(format!("{}: no series", chart.title)));
    }
    for s in &chart.series {
        s.check()?;
    }
    let xs = chart.series.iter().flat_map(|s| s.x.iter().copied());
    let ys = chart.series.iter().flat_map(|s| s.lower().into_iter().chain(s.upper()));
    let margins = Margins { left: 76, right: 16, top: title_margin(&chart.title), bottom: 40 };
    let frame = Frame::new(w, h, margins, axis_range(xs), axis_range(ys));
    let mut canvas = Canvas::new(w, h, [1.0; 3]);
    frame.draw(&mut canvas, &chart.title, &chart.x_label, &chart.y_label, XTicks::Numeric);
    for (k, s) in chart.series.iter().enumerate() {
        fill_band(&mut canvas, &frame, s, rgb(series_color(k)));
    }
    for (k, s) in chart.series.iter().enumerate() {
        let color = rgb(series_color(k));
        let pts: Vec<Vector2<f64>> =
            s.x.iter().zip(&s.mean).map(|(&x, &y)| Vector2::new(frame.px(x), frame.py(y))).collect();
        for pair in pts.windows(2) {
            canvas.fill_shape(&Shape2::Stadium { a: pair[0], b: pair[1], radius: 0.9 }, color, color, 1.0, 0.0);
        }
        if pts.len() == 1 {
            canvas.fill_shape(&Shape2::Stadium { a: pts[0], b: pts[0], radius: 2.5 }, color, color, 1.0, 0.0);
        }
    }
    // Legend: per series its line, then the band's swatch.
    let mut entries: Vec<(String, usize, bool)> = Vec::new();
    for (k, s) in chart.series.iter().enumerate() {
        entries.push((s.label.clone(), k, false));
        if !chart.band_label.is_empty() {
            entries.push((chart.band_label.clone(), k, true));
        }
    }
    let widest = entries.iter().map(|(t, ..)| font::text_size(t, 1).0).max().unwrap_or(0) as i64;
    let (lx, mut ly) = (frame.right as i64 - widest - 6, frame.top as i64 + 6);
    canvas.fill_rect(lx - 22, ly - 4, frame.right as i64 - 2, ly + 14 * entries.len() as i64, [1.0; 3], 0.85);
    for (text, k, band) in entries {
        let color = rgb(series_color(k));
        if band {
            canvas.fill_rect(lx - 18, ly - 1, lx - 4, ly + 9, color, BAND_ALPHA);
        } else {
            canvas.fill_rect(lx - 18, ly + 3, lx - 4, ly + 5, color, 1.0);
        }
        font::draw_text(&mut canvas, lx, ly, &text, 1, rgb(super::axes::INK));
        ly += 14;
    }
    Ok(RgbaImage { width: w as u32, height: h as u32, pixels: canvas.into_rgba() })
}

/// The band of `s` as vertical pixel spans, one per column between its first and last x, the
/// bounds interpolated linearly at each column's centre and the end pixels partly covered.
fn fill_band(canvas: &mut Canvas, frame: &Frame, s: &BandSeries, color: [f32; 3]) {
    let (lo, hi) = (s.lower(), s.upper());
    let (c0, c1) = (frame.px(s.x[0]).floor() as i64, frame.px(s.x[s.x.len() - 1]).ceil() as i64);
    let mut seg = 0;
    for col in c0.max(0)..c1.min(canvas.width as i64) {
        let xc = col as f64 + 0.5;
        // Data x of the column centre, clamped into the series' range.
        let x = (frame.x.0 + (xc - frame.left) / (frame.right - frame.left) * (frame.x.1 - frame.x.0))
            .clamp(s.x[0], s.x[s.x.len() - 1]);
        while seg + 2 < s.x.len() && s.x[seg + 1] < x {
            seg += 1;
        }
        let (a, b) = if s.x.len() == 1 { (0, 0) } else { (seg, seg + 1) };
        let t = if a == b { 0.0 } else { ((x - s.x[a]) / (s.x[b] - s.x[a])).clamp(0.0, 1.0) };
        let (ylo, yhi) = (lo[a] + (lo[b] - lo[a]) * t, hi[a] + (hi[b] - hi[a]) * t);
        // Pixel rows: the upper bound is the smaller row.
        let (top, bottom) = (frame.py(yhi), frame.py(ylo));
        let (rt, rb) = (top.floor() as i64, bottom.floor() as i64);
        if rt == rb {
            canvas.fill_rect(col, rt, col + 1, rt + 1, color, BAND_ALPHA * (bottom - top).max(0.0) as f32);
            continue;
        }
        canvas.fill_rect(col, rt, col + 1, rt + 1, color, BAND_ALPHA * (rt as f64 + 1.0 - top) as f32);
        canvas.fill_rect(col, rt + 1, col + 1, rb, color, BAND_ALPHA);
        canvas.fill_rect(col, rb, col + 1, rb + 1, color, BAND_ALPHA * (bottom - rb as f64) as f32);
    }
}

/// Renders `chart` into the PNG file `out`.
pub fn write_band_chart(chart: &BandChart, out: &Path) -> Result<PathBuf, PlotError> {
    Ok(write_png(out, &render_band_chart(chart)?)?)
}

/// Trailing moving average: value i is the mean of values max(0, i − window + 1) ..= i (the first
/// `window − 1` values average what there is).
pub fn moving_average(values: &[f64], window: usize) -> Vec<f64> {
    let window = window.max(1);
    let mut out = Vec::with_capacity(values.len());
    let mut sum = 0.0;
    for i in 0..values.len() {
        sum += values[i];
        if i >= window {
            sum -= values[i - window];
        }
        out.push(sum / (i + 1).min(window) as f64);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_moving_average_is_trailing_and_partial_at_the_start() {
        assert_eq!(moving_average(&[2.0, 4.0, 6.0, 8.0], 2), vec![2.0, 3.0, 5.0, 7.0]);
        assert_eq!(moving_average(&[1.0, 2.0], 20), vec![1.0, 1.5]);
        assert_eq!(moving_average(&[], 3), Vec::<f64>::new());
    }

    #[test]
    fn from_runs_gives_the_mean_and_population_std() {
        let s = BandSeries::from_runs("a", vec![0.0, 1.0], &[vec![1.0, 0.0], vec![3.0, 0.0]]).unwrap();
        assert_eq!(s.mean, vec![2.0, 0.0]);
        assert_eq!(s.std, vec![1.0, 0.0]);
        assert!(matches!(BandSeries::from_runs("a", vec![0.0], &[vec![1.0, 2.0]]), Err(PlotError::BadData(_))));
        assert!(matches!(BandSeries::from_runs("a", vec![0.0], &[]), Err(PlotError::NoData(_))));
    }
}
