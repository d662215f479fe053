//! What every chart shares: the data box, the mapping from data to pixels, grid lines, tick labels,
//! axes, title and axis labels (the y label written upwards beside the axis), and the colour scale.
//! The line charts ([`super::plot`]), band charts ([`super::band`]), scatter plots
//! ([`super::scatter`]) and violin plots ([`super::violin`]) draw their marks inside it.

use super::font;
use super::raster::{Canvas, Rgb, rgb};

/// Text and axis colour.
pub(crate) const INK: [u8; 3] = [40, 40, 40];
/// Grid-line colour.
pub(crate) const GRID: [u8; 3] = [225, 225, 225];

/// Tick spacing: 1, 2 or 5 times a power of ten, giving about `target` intervals over `span`.
pub fn nice_step(span: f64, target: usize) -> f64 {
    let raw = (span / target.max(1) as f64).abs().max(f64::MIN_POSITIVE);
    let magnitude = 10f64.powf(raw.log10().floor());
    let mantissa = raw / magnitude;
    let nice = if mantissa <= 1.0 {
        1.0
    } else if mantissa <= 2.0 {
        2.0
    } else if mantissa <= 5.0 {
        5.0
    } else {
        10.0
    };
    nice * magnitude
}

/// The multiples of `step` in `[lo, hi]`, counted rather than summed: a step below the ulp of the
/// range's values (a range such as 10¹⁸ to 10¹⁸ + 256) gives a few ticks, never an endless loop.
pub fn ticks(lo: f64, hi: f64, step: f64) -> impl Iterator<Item = f64> {
    let first = (lo / step).ceil();
    let count =
        if first.is_finite() && hi.is_finite() { ((hi / step).floor() - first).clamp(-1.0, 100.0) } else { -1.0 };
    (0..=count as i64).map(move |k| (first + k as f64) * step).filter(move |&x| x <= hi)
}

/// A tick label: thousands as `k`, millions as `M`, and only the decimals the step needs.
pub(crate) fn tick_label(v: f64, step: f64) -> String {
    let (scaled, suffix, step) = if step >= 1e6 {
        (v / 1e6, "M", step / 1e6)
    } else if step >= 1e3 {
        (v / 1e3, "k", step / 1e3)
    } else {
        (v, "", step)
    };
    let decimals = if step >= 1.0 { 0 } else { (-step.log10().floor()) as usize };
    let text = format!("{scaled:.decimals$}{suffix}");
    if text.starts_with("-0") && scaled.abs() < 0.5 * step { text[1..].to_string() } else { text }
}

/// The range of `values` with 4 % margins, widened when flat.
pub(crate) fn axis_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    if hi - lo <= 1e-12 * hi.abs().max(1.0) {
        return (lo - 1.0, hi + 1.0);
    }
    let pad = 0.04 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Space around the data box, in pixels.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Margins {
    pub left: usize,
    pub right: usize,
    pub top: usize,
    pub bottom: usize,
}

/// How the x axis is labelled.
pub(crate) enum XTicks<'a> {
    /// Numbers at a nice step, with vertical grid lines.
    Numeric,
    /// The frame's x is log10 of the value: the values 1, 2, 5 × 10^k under their logarithms.
    Log10,
    /// One (possibly multi-line) name under each of x = 0, 1, …
    Categories(&'a [String]),
}

/// The data box of a chart and its data ranges.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Frame {
    pub left: f64,
    pub right: f64,
    pub top: f64,
    pub bottom: f64,
    pub x: (f64, f64),
    pub y: (f64, f64),
    pub height: usize,
}

impl Frame {
    pub fn new(width: usize, height: usize, m: Margins, x: (f64, f64), y: (f64, f64)) -> Self {
        Frame {
            left: m.left as f64,
            right: (width - m.right) as f64,
            top: m.top as f64,
            bottom: (height - m.bottom) as f64,
            x,
            y,
            height,
        }
    }

    /// The pixel column of data x.
    pub fn px(&self, x: f64) -> f64 {
        self.left + (x - self.x.0) / (self.x.1 - self.x.0) * (self.right - self.left)
    }

    /// The pixel row of data y.
    pub fn py(&self, y: f64) -> f64 {
        self.bottom - (y - self.y.0) / (self.y.1 - self.y.0) * (self.bottom - self.top)
    }

    /// The data y at pixel row `row` (its centre).
    pub fn y_at(&self, row: f64) -> f64 {
        self.y.0 + (self.bottom - row) / (self.bottom - self.top) * (self.y.1 - self.y.0)
    }

    /// Grid lines, tick labels, the two axes, the x label centred under the box, the y label
    /// (when not empty) written upwards at the left edge, and the title at the top left.
    pub fn draw(&self, canvas: &mut Canvas, title: &str, x_label: &str, y_label: &str, x_ticks: XTicks<'_>) {
        let ink = rgb(INK);
        let grid = rgb(GRID);
        let (left, right, top, bottom) = (self.left, self.right, self.top, self.bottom);
        match x_ticks {
            XTicks::Numeric => {
                let step = nice_step(self.x.1 - self.x.0, 6);
                for x in ticks(self.x.0, self.x.1, step) {
                    let p = self.px(x);
                    canvas.vline(p, 1.0, top as i64, bottom as i64, grid, 1.0);
                    let label = tick_label(x, step);
                    let (tw, _) = font::text_size(&label, 1);
                    font::draw_text(canvas, p.round() as i64 - tw as i64 / 2, bottom as i64 + 6, &label, 1, ink);
                }
            }
            XTicks::Log10 => {
                // x is log10 of the value: a tick at 1, 2 and 5 of every decade in the range.
                let first = self.x.0.floor() as i32;
                for decade in first..=self.x.1.ceil() as i32 {
                    for m in [1.0, 2.0, 5.0] {
                        let value = m * 10f64.powi(decade);
                        let x = value.log10();
                        if x < self.x.0 || x > self.x.1 {
                            continue;
                        }
                        let p = self.px(x);
                        canvas.vline(p, 1.0, top as i64, bottom as i64, grid, 1.0);
                        let label = tick_label(value, 10f64.powi(decade).max(1.0));
                        let (tw, _) = font::text_size(&label, 1);
                        font::draw_text(canvas, p.round() as i64 - tw as i64 / 2, bottom as i64 + 6, &label, 1, ink);
                    }
                }
            }
            XTicks::Categories(names) => {
                for (k, name) in names.iter().enumerate() {
                    let p = self.px(k as f64).round() as i64;
                    canvas.fill_rect(p, bottom as i64, p + 1, bottom as i64 + 4, ink, 1.0);
                    for (l, line) in name.split('\n').enumerate() {
                        let (tw, _) = font::text_size(line, 1);
                        font::draw_text(canvas, p - tw as i64 / 2, bottom as i64 + 8 + 11 * l as i64, line, 1, ink);
                    }
                }
            }
        }
        let step = nice_step(self.y.1 - self.y.0, 5);
        for y in ticks(self.y.0, self.y.1, step) {
            let p = self.py(y).round() as i64;
            canvas.fill_rect(left as i64, p, right as i64, p + 1, grid, 1.0);
            let label = tick_label(y, step);
            let (tw, th) = font::text_size(&label, 1);
            font::draw_text(canvas, left as i64 - 6 - tw as i64, p - th as i64 / 2, &label, 1, ink);
        }
        canvas.fill_rect(left as i64, bottom as i64, right as i64 + 1, bottom as i64 + 1, ink, 1.0);
        canvas.fill_rect(left as i64, top as i64, left as i64 + 1, bottom as i64 + 1, ink, 1.0);
        let (tw, _) = font::text_size(x_label, 1);
        font::draw_text(
            canvas,
            ((left + right) / 2.0) as i64 - tw as i64 / 2,
            self.height as i64 - 14,
            x_label,
            1,
            ink,
        );
        if !y_label.is_empty() {
            let (tw, _) = font::text_size(y_label, 1);
            font::draw_text_up(canvas, 8, ((top + bottom) / 2.0) as i64 + tw as i64 / 2, y_label, 1, ink);
        }
        font::draw_text(canvas, left as i64, 8, title, 1, ink);
    }
}

/// The top margin a (possibly multi-line) title needs above the data box.
pub(crate) fn title_margin(title: &str) -> usize {
    8 + font::text_size(title, 1).1 + 14
}

/// The perceptually uniform "viridis" colour scale at `t` in [0, 1] (clamped): dark purple for low
/// values through blue and green to yellow for high ones, readable in greyscale too.
pub fn viridis(t: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 9] = [
        [68.0, 1.0, 84.0],
        [71.0, 44.0, 122.0],
        [59.0, 81.0, 139.0],
        [44.0, 113.0, 142.0],
        [33.0, 144.0, 141.0],
        [39.0, 173.0, 129.0],
        [92.0, 200.0, 99.0],
        [170.0, 220.0, 50.0],
        [253.0, 231.0, 37.0],
    ];
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let f = t * (STOPS.len() - 1) as f64;
    let k = (f.floor() as usize).min(STOPS.len() - 2);
    let u = f - k as f64;
    let c = |i: usize| (STOPS[k][i] + (STOPS[k + 1][i] - STOPS[k][i]) * u).round() as u8;
    [c(0), c(1), c(2)]
}

/// A vertical colour bar for values in `range` at pixel box [x0, x0 + w) × [top, bottom]: the
/// gradient, a frame, ticks and labels to its right, and `label` written upwards right of those.
pub(crate) fn draw_color_bar(
    canvas: &mut Canvas,
    x0: i64,
    w: i64,
    top: f64,
    bottom: f64,
    range: (f64, f64),
    label: &str,
) {
    let ink: Rgb = rgb(INK);
    let (t, b) = (top.round() as i64, bottom.round() as i64);
    for row in t..b {
        let f = (bottom - (row as f64 + 0.5)) / (bottom - top);
        canvas.fill_rect(x0, row, x0 + w, row + 1, rgb(viridis(f)), 1.0);
    }
    canvas.fill_rect(x0, t, x0 + w, t + 1, ink, 1.0);
    canvas.fill_rect(x0, b, x0 + w, b + 1, ink, 1.0);
    canvas.fill_rect(x0, t, x0 + 1, b + 1, ink, 1.0);
    canvas.fill_rect(x0 + w, t, x0 + w + 1, b + 1, ink, 1.0);
    let (lo, hi) = range;
    let step = nice_step(hi - lo, 5);
    let mut widest = 0;
    for v in ticks(lo, hi + 1e-9 * step, step) {
        let p = (bottom - (v - lo) / (hi - lo) * (bottom - top)).round() as i64;
        canvas.fill_rect(x0 + w, p, x0 + w + 4, p + 1, ink, 1.0);
        let text = tick_label(v, step);
        let (tw, th) = font::text_size(&text, 1);
        widest = widest.max(tw as i64);
        font::draw_text(canvas, x0 + w + 6, p - th as i64 / 2, &text, 1, ink);
    }
    let (tw, _) = font::text_size(label, 1);
    font::draw_text_up(canvas, x0 + w + 12 + widest, ((top + bottom) / 2.0) as i64 + tw as i64 / 2, label, 1, ink);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_runs_from_dark_purple_to_yellow() {
        assert_eq!(viridis(0.0), [68, 1, 84]);
        assert_eq!(viridis(1.0), [253, 231, 37]);
        assert_eq!(viridis(-3.0), viridis(0.0));
        let lum = |c: [u8; 3]| 0.3 * c[0] as f64 + 0.59 * c[1] as f64 + 0.11 * c[2] as f64;
        let l: Vec<f64> = (0..=10).map(|i| lum(viridis(i as f64 / 10.0))).collect();
        assert!(l.windows(2).all(|w| w[1] > w[0]), "brightness rises along the scale: {l:?}");
    }

    #[test]
    fn ticks_are_the_steps_multiples_in_range_even_below_the_ulp() {
        let t: Vec<f64> = ticks(-0.3, 1.0, 0.5).collect();
        assert_eq!(t, vec![0.0, 0.5, 1.0]);
        // 10¹⁸ + 50 is 10¹⁸ in f64: adding the step never advanced, so the old loop did not end.
        let (lo, hi) = (1.0e18, 1.0e18 + 256.0);
        let step = nice_step(hi - lo, 6);
        let t: Vec<f64> = ticks(lo, hi, step).collect();
        assert!(!t.is_empty() && t.len() <= 101 && t.iter().all(|&x| (lo..=hi).contains(&x)), "{t:?}");
        assert_eq!(ticks(0.0, f64::NAN, 1.0).count(), 0);
    }

    #[test]
    fn the_frame_maps_data_to_pixels_and_back() {
        let m = Margins { left: 50, right: 10, top: 20, bottom: 30 };
        let f = Frame::new(260, 150, m, (0.0, 10.0), (-1.0, 1.0));
        assert_eq!(f.px(0.0), 50.0);
        assert_eq!(f.px(10.0), 250.0);
        assert_eq!(f.py(-1.0), 120.0);
        assert_eq!(f.py(1.0), 20.0);
        assert!((f.y_at(f.py(0.3)) - 0.3).abs() < 1e-12);
    }
}
