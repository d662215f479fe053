//! Distributions side by side as violins (the paper's Fig. 9): for each group a mirrored density
//! of its values (a Gaussian kernel density estimate, bandwidth by Silverman's rule, drawn over the
//! values' range only), every violin scaled to the same greatest width, with the quartile box and
//! the median marked on it.

use std::path::{Path, PathBuf};

use nalgebra::Vector2;

use super::axes::{Frame, Margins, XTicks, axis_range, title_margin};
use super::gif::write_png;
use super::plot::{PlotError, series_color};
use super::raster::{Canvas, Shape2, darken, lighten, rgb};
use super::render::RgbaImage;

/// One group: its name under the axis (may hold a line break) and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution {
    pub label: String,
    pub values: Vec<f64>,
}

#[derive(Clone, Debug)]
pub struct ViolinChart {
    /// Title; may hold a line break.
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub groups: Vec<Distribution>,
    pub width: usize,
    pub height: usize,
}

/// Order statistics of a sample (quantiles by linear interpolation, as numpy's default).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Summary {
    pub min: f64,
    pub q1: f64,
    pub median: f64,
    pub q3: f64,
    pub max: f64,
    pub mean: f64,
    pub std: f64,
}

/// The summary of `values`, `None` when there are none.
pub fn summary(values: &[f64]) -> Option<Summary> {
    if values.is_empty() {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let q = |f: f64| {
        let pos = f * (v.len() - 1) as f64;
        let (i, t) = (pos.floor() as usize, pos - pos.floor());
        if i + 1 < v.len() { v[i] + (v[i + 1] - v[i]) * t } else { v[i] }
    };
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let std = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    Some(Summary { min: v[0], q1: q(0.25), median: q(0.5), q3: q(0.75), max: v[v.len() - 1], mean, std })
}

/// Silverman's rule-of-thumb bandwidth 0.9 · min(σ, IQR / 1.34) · n^(−1/5) (σ alone when the IQR is
/// 0; 0 for a constant sample).
pub fn silverman_bandwidth(values: &[f64]) -> f64 {
    let Some(s) = summary(values) else { return 0.0 };
    let iqr = (s.q3 - s.q1) / 1.34;
    let spread = if iqr > 0.0 { s.std.min(iqr) } else { s.std };
    0.9 * spread * (values.len() as f64).powf(-0.2)
}

/// The Gaussian kernel density of `values` at each of `at`, with bandwidth `bandwidth` (> 0). The
/// values are first binned into 2048 bins over their range, so the cost does not grow with their
/// number.
pub fn density(values: &[f64], bandwidth: f64, at: &[f64]) -> Vec<f64> {
    let Some(s) = summary(values) else { return vec![0.0; at.len()] };
    const BINS: usize = 2048;
    let span = (s.max - s.min).max(f64::MIN_POSITIVE);
    let mut counts = vec![0usize; BINS];
    for &v in values {
        counts[(((v - s.min) / span * BINS as f64) as usize).min(BINS - 1)] += 1;
    }
    let norm = 1.0 / (values.len() as f64 * bandwidth * (2.0 * std::f64::consts::PI).sqrt());
    at.iter()
        .map(|&y| {
            counts
                .iter()
                .enumerate()
                .filter(|(_, c)| **c > 0)
                .map(|(b, &c)| {
                    let centre = s.min + (b as f64 + 0.5) / BINS as f64 * span;
                    let u = (y - centre) / bandwidth;
                    c as f64 * (-0.5 * u * u).exp()
                })
                .sum::<f64>()
                * norm
        })
        .collect()
}

/// Draws `chart`: one violin per group at x = 0, 1, … in its palette colour, with its interquartile
/// range as a dark bar and its median as a white dot.
pub fn render_violins(chart: &ViolinChart) -> Result<RgbaImage, PlotError> {
    let (w, h) = (chart.width, chart.height);
    if w < 240 || h < 200 {
        return Err(PlotError::TooSmall { width: w, height: h });
    }
    if chart.groups.is_empty() {
        return Err(PlotError::NoData(format!("{}: no groups", chart.title)));
    }
    for g in &chart.groups {
        if g.values.is_empty() {
            return Err(PlotError::NoData(format!("{}: group {:?} has no values", chart.title, g.label)));
        }
        if g.values.iter().any(|v| !v.is_finite()) {
            return Err(PlotError::BadData(format!(
                "{}: group {:?} has a value that is not finite",
                chart.title, g.label
            )));
        }
    }
    let k = chart.groups.len();
    let lines = chart.groups.iter().map(|g| g.label.split('\n').count()).max().unwrap_or(1);
    let margins = Margins { left: 76, right: 16, top: title_margin(&chart.title), bottom: 30 + 11 * lines };
    let ys = chart.groups.iter().flat_map(|g| g.values.iter().copied());
    let frame = Frame::new(w, h, margins, (-0.5, k as f64 - 0.5), axis_range(ys));
    let mut canvas = Canvas::new(w, h, [1.0; 3]);
    let names: Vec<String> = chart.groups.iter().map(|g| g.label.clone()).collect();
    frame.draw(&mut canvas, &chart.title, &chart.x_label, &chart.y_label, XTicks::Categories(&names));
    let half_width = 0.42 * (frame.px(1.0) - frame.px(0.0));
    for (i, g) in chart.groups.iter().enumerate() {
        let s = summary(&g.values).expect("checked non-empty");
        let color = rgb(series_color(i));
        let cx = frame.px(i as f64);
        let (row_top, row_bottom) = (frame.py(s.max), frame.py(s.min));
        let rows: Vec<f64> = (row_top.floor() as i64..=row_bottom.ceil() as i64).map(|r| r as f64 + 0.5).collect();
        let bw = silverman_bandwidth(&g.values);
        let widths: Vec<f64> = if bw > 0.0 && rows.len() > 1 {
            let d = density(&g.values, bw, &rows.iter().map(|&r| frame.y_at(r)).collect::<Vec<_>>());
            let peak = d.iter().cloned().fold(0.0, f64::max).max(f64::MIN_POSITIVE);
            d.iter().map(|v| v / peak * half_width).collect()
        } else {
            // A constant sample: a flat bar at its value.
            vec![half_width; rows.len()]
        };
        let fill = lighten(color, 0.35);
        let mut left_edge = Vec::new();
        let mut right_edge = Vec::new();
        for (&r, &hw) in rows.iter().zip(&widths) {
            // Rows outside the values' range are left empty: the violin stops at min and max.
            let y = r.floor() as i64;
            let (a, b) = (cx - hw, cx + hw);
            let (ca, cb) = (a.floor() as i64, b.floor() as i64);
            if ca == cb {
                canvas.fill_rect(ca, y, ca + 1, y + 1, fill, (b - a) as f32);
            } else {
                canvas.fill_rect(ca, y, ca + 1, y + 1, fill, (ca as f64 + 1.0 - a) as f32);
                canvas.fill_rect(ca + 1, y, cb, y + 1, fill, 1.0);
                canvas.fill_rect(cb, y, cb + 1, y + 1, fill, (b - cb as f64) as f32);
            }
            left_edge.push(Vector2::new(a, r));
            right_edge.push(Vector2::new(b, r));
        }
        let rim = darken(color, 0.75);
        for edge in [&left_edge, &right_edge] {
            for pair in edge.windows(2) {
                canvas.fill_shape(&Shape2::Stadium { a: pair[0], b: pair[1], radius: 0.5 }, rim, rim, 1.0, 0.0);
            }
        }
        let ink = rgb([40, 40, 40]);
        let (q1, q3) = (frame.py(s.q1), frame.py(s.q3));
        let bar = Shape2::Stadium { a: Vector2::new(cx, q3), b: Vector2::new(cx, q1), radius: 3.0 };
        canvas.fill_shape(&bar, ink, ink, 1.0, 0.0);
        let m = Vector2::new(cx, frame.py(s.median));
        canvas.fill_shape(&Shape2::Stadium { a: m, b: m, radius: 2.6 }, [1.0; 3], ink, 1.0, 0.6);
    }
    Ok(RgbaImage { width: w as u32, height: h as u32, pixels: canvas.into_rgba() })
}

/// Renders `chart` into the PNG file `out`.
pub fn write_violins(chart: &ViolinChart, out: &Path) -> Result<PathBuf, PlotError> {
    Ok(write_png(out, &render_violins(chart)?)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_quantiles_interpolate_like_numpy() {
        let s = summary(&[4.0, 1.0, 3.0, 2.0]).unwrap();
        assert_eq!((s.min, s.q1, s.median, s.q3, s.max), (1.0, 1.75, 2.5, 3.25, 4.0));
        assert_eq!(s.mean, 2.5);
        assert!(summary(&[]).is_none());
    }

    #[test]
    fn the_density_integrates_to_about_one_and_peaks_at_the_mode() {
        let values: Vec<f64> = (0..2000).map(|i| ((i as f64 * 0.618).fract() - 0.5) * 2.0).collect();
        let bw = silverman_bandwidth(&values);
        let grid: Vec<f64> = (0..400).map(|i| -3.0 + i as f64 * 0.015).collect();
        let d = density(&values, bw, &grid);
        let area: f64 = d.iter().sum::<f64>() * 0.015;
        assert!((area - 1.0).abs() < 0.02, "area {area}");
        let spike = density(&[1.0; 50], 0.1, &[1.0, 0.5]);
        assert!(spike[0] > 10.0 * spike[1]);
    }
}
