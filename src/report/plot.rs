//! Line charts of a run's metrics (learning curves) as PNG, drawn with the renderer's canvas and
//! font, so a run folder gets its plots with no plotting library.
//!
//! [`read_series`] takes columns out of a `metrics.csv` (empty cells — evaluations that did not run
//! that episode — are skipped), [`render_chart`] draws them, [`plot_csv`] does both and writes the PNG.

use crate::run::RunKind;
use std::path::{Path, PathBuf};

use nalgebra::Vector2;
use thiserror::Error;

pub use super::axes::nice_step;
#[cfg(test)]
use super::axes::tick_label;
use super::axes::{Frame, Margins, XTicks, axis_range};
use super::font;
use super::gif::{WriteError, write_png};
use super::raster::{Canvas, Shape2, darken, rgb};
use super::render::RgbaImage;

#[derive(Debug, Error)]
pub enum PlotError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: no column `{column}` (columns: {available})")]
    MissingColumn { path: PathBuf, column: String, available: String },
    #[error("{path}: line {line}, column `{column}`: `{value}` is not a number")]
    BadCell { path: PathBuf, line: usize, column: String, value: String },
    #[error("{path}: column `{column}` has no values to plot")]
    Empty { path: PathBuf, column: String },
    #[error("chart size {width}x{height} is too small (at least 160x120)")]
    TooSmall { width: usize, height: usize },
    #[error("nothing to plot: {0}")]
    NoData(String),
    #[error("chart data: {0}")]
    BadData(String),
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// One line of the chart.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

/// A chart: its series, axis labels and size in pixels.
#[derive(Clone, Debug)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub series: Vec<Series>,
    pub width: usize,
    pub height: usize,
    /// A logarithmic x axis (points with x ≤ 0 are left out).
    pub log_x: bool,
}

/// Line colours, in series order (then repeated).
const PALETTE: [[u8; 3]; 6] =
    [[31, 119, 180], [214, 39, 40], [44, 160, 44], [148, 103, 189], [255, 127, 14], [23, 190, 207]];

const LEFT: usize = 64;
const RIGHT: usize = 16;
const TOP: usize = 28;
const BOTTOM: usize = 40;

/// Columns `ys` of the CSV file at `path` against column `x`, one series per column; rows whose
/// cell in either column is empty are skipped, and a column with no values at all is an error.
pub fn read_series(path: &Path, x: &str, ys: &[&str]) -> Result<Vec<Series>, PlotError> {
    let (_, series) = read_columns(path, Some(x), ys)?;
    if let Some(s) = series.iter().find(|s| s.points.is_empty()) {
        return Err(PlotError::Empty { path: path.into(), column: s.label.clone() });
    }
    Ok(series)
}

/// [`read_series`] without the check for empty columns; `x` defaults to the first column, whose
/// name comes back with the series.
fn read_columns(path: &Path, x: Option<&str>, ys: &[&str]) -> Result<(String, Vec<Series>), PlotError> {
    let text = std::fs::read_to_string(path).map_err(|source| PlotError::Io { path: path.into(), source })?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let x = x.unwrap_or(header[0]);
    let index = |column: &str| {
        header.iter().position(|h| *h == column).ok_or_else(|| PlotError::MissingColumn {
            path: path.into(),
            column: column.into(),
            available: header.join(", "),
        })
    };
    let xi = index(x)?;
    let yis = ys.iter().map(|y| index(y)).collect::<Result<Vec<_>, _>>()?;
    let mut series: Vec<Series> = ys.iter().map(|y| Series { label: y.to_string(), points: Vec::new() }).collect();
    for (n, line) in lines.enumerate() {
        if line.is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(',').collect();
        let number = |i: usize| -> Result<Option<f64>, PlotError> {
            match cells.get(i).copied().unwrap_or("") {
                "" => Ok(None),
                v => v.parse::<f64>().map(Some).map_err(|_| PlotError::BadCell {
                    path: path.into(),
                    line: n + 2,
                    column: header[i].into(),
                    value: v.into(),
                }),
            }
        };
        let Some(xv) = number(xi)? else { continue };
        for (s, &yi) in series.iter_mut().zip(&yis) {
            if let Some(yv) = number(yi)?.filter(|y| y.is_finite() && xv.is_finite()) {
                s.points.push((xv, yv));
            }
        }
    }
    Ok((x.to_string(), series))
}

/// Draws `chart`: white background, axes with ticks and labels, one anti-aliased line per series,
/// a legend in the top-right corner.
pub fn render_chart(chart: &Chart) -> Result<RgbaImage, PlotError> {
    let (w, h) = (chart.width, chart.height);
    if w < 160 || h < 120 {
        return Err(PlotError::TooSmall { width: w, height: h });
    }
    let mut canvas = Canvas::new(w, h, [1.0; 3]);
    // On a log axis the frame's x is log10(x).
    let to_x = |x: f64| if chart.log_x { if x > 0.0 { x.log10() } else { f64::NAN } } else { x };
    let points = || chart.series.iter().flat_map(|s| s.points.iter());
    let margins = Margins { left: LEFT, right: RIGHT, top: TOP, bottom: BOTTOM };
    let frame =
        Frame::new(w, h, margins, axis_range(points().map(|p| to_x(p.0))), axis_range(points().map(|p| p.1)));
    let ticks = if chart.log_x { XTicks::Log10 } else { XTicks::Numeric };
    frame.draw(&mut canvas, &chart.title, &chart.x_label, "", ticks);
    let (px, py) = (|x: f64| frame.px(x), |y: f64| frame.py(y));
    let (right, top) = (frame.right, frame.top);

    // The lines, then the legend over them.
    for (k, s) in chart.series.iter().enumerate() {
        let color = rgb(PALETTE[k % PALETTE.len()]);
        let finite: Vec<Vector2<f64>> = s
            .points
            .iter()
            .map(|&(x, y)| (to_x(x), y))
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|(x, y)| Vector2::new(px(x), py(y)))
            .collect();
        for pair in finite.windows(2) {
            canvas.fill_shape(&Shape2::Stadium { a: pair[0], b: pair[1], radius: 0.9 }, color, color, 1.0, 0.0);
        }
        if finite.len() == 1 {
            canvas.fill_shape(&Shape2::Stadium { a: finite[0], b: finite[0], radius: 2.5 }, color, color, 1.0, 0.0);
        }
        let (lw, lh) = font::text_size(&s.label, 1);
        let (lx, ly) = (right as i64 - lw as i64 - 4, top as i64 + 4 + k as i64 * (lh as i64 + 4));
        canvas.fill_rect(lx - 14, ly - 1, lx + lw as i64 + 2, ly + lh as i64 + 1, [1.0; 3], 0.85);
        canvas.fill_rect(lx - 12, ly + lh as i64 / 2 - 1, lx - 3, ly + lh as i64 / 2 + 1, color, 1.0);
        font::draw_text(&mut canvas, lx, ly, &s.label, 1, darken(color, 0.8));
    }
    Ok(RgbaImage { width: w as u32, height: h as u32, pixels: canvas.into_rgba() })
}

/// Plots columns `ys` of `csv` against `x` (default: the first column) into the PNG file `out`.
pub fn plot_csv(csv: &Path, x: Option<&str>, ys: &[&str], title: &str, out: &Path) -> Result<PathBuf, PlotError> {
    let (x, series) = read_columns(csv, x, ys)?;
    if let Some(s) = series.iter().find(|s| s.points.is_empty()) {
        return Err(PlotError::Empty { path: csv.into(), column: s.label.clone() });
    }
    write_chart(series, title, &x, out)
}

/// Renders `series` as a 640 × 360 chart into the PNG file `out`.
fn write_chart(series: Vec<Series>, title: &str, x_label: &str, out: &Path) -> Result<PathBuf, PlotError> {
    let chart = Chart { title: title.into(), x_label: x_label.into(), series, width: 640, height: 360, log_x: false };
    Ok(write_png(out, &render_chart(&chart)?)?)
}

/// The charts every run folder gets, by the columns its `metrics.csv` has: for pre-training the
/// discriminator's accuracy and the three returns against the episode; for SAC and task training
/// the return and forward speed (training episodes and evaluations) against the step, and the
/// score when the run is a task run (`run.json` beside the metrics). Writes `<run>/<chart>.png`
/// and returns the files written.
pub fn plot_run(run: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let csv = run.join("metrics.csv");
    let text = std::fs::read_to_string(&csv).map_err(|source| PlotError::Io { path: csv.clone(), source })?;
    let header: Vec<&str> = text.lines().next().unwrap_or_default().split(',').collect();
    let has = |c: &str| header.contains(&c);
    let name = run.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    // `run.json` says what the run is; a folder from before it did is read by its columns.
    let kind = RunKind::of_folder(run).unwrap_or(if has("discriminator_accuracy") {
        RunKind::Pretrain
    } else if run.join("run.json").exists() {
        RunKind::Task
    } else {
        RunKind::TrainSac
    });
    let charts: Vec<(&str, &str, Vec<&str>)> = if kind == RunKind::Pretrain {
        vec![
            ("discriminator_accuracy", "episode", vec!["discriminator_accuracy"]),
            ("returns", "episode", vec!["fusion_return", "motor_return", "mi_return"]),
        ]
    } else {
        let mut charts = vec![
            ("return", "step", vec!["episode_return", "eval_mean_return"]),
            ("speed", "step", vec!["forward_velocity", "eval_forward_velocity"]),
        ];
        if kind == RunKind::Task {
            charts.push(("score", "step", vec!["score", "eval_mean_score"]));
        }
        charts
    };
    let mut written = Vec::new();
    for (chart, x, ys) in charts {
        let ys: Vec<&str> = ys.into_iter().filter(|y| has(y)).collect();
        let (x, mut series) = read_columns(&csv, Some(x), &ys)?;
        // A column with no values yet (no evaluation so far) is left out rather than failing.
        series.retain(|s| !s.points.is_empty());
        if !series.is_empty() {
            written.push(write_chart(series, &format!("{name}: {chart}"), &x, &run.join(format!("{chart}.png")))?);
        }
    }
    Ok(written)
}

/// Colour of series `k` (tests and callers that draw matching legends).
pub fn series_color(k: usize) -> [u8; 3] {
    PALETTE[k % PALETTE.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps_are_one_two_or_five_times_a_power_of_ten() {
        assert_eq!(nice_step(300_000.0, 6), 50_000.0);
        assert_eq!(nice_step(7.0, 5), 2.0);
        assert_eq!(nice_step(0.9, 5), 0.2);
        assert_eq!(nice_step(10.0, 10), 1.0);
        assert_eq!(tick_label(150_000.0, 50_000.0), "150k");
        assert_eq!(tick_label(0.4, 0.2), "0.4");
        assert_eq!(tick_label(-0.0001, 0.2), "0.0");
        assert_eq!(tick_label(2_000_000.0, 1_000_000.0), "2M");
    }

    #[test]
    fn a_rising_line_is_drawn_from_the_lower_left_to_the_upper_right() {
        let series = vec![Series { label: "speed".into(), points: (0..=10).map(|i| (i as f64, i as f64)).collect() }];
        let chart = Chart { title: "t".into(), x_label: "step".into(), series, width: 320, height: 200, log_x: false };
        let image = render_chart(&chart).unwrap();
        let color = series_color(0);
        let is_line = |x: u32, y: u32| {
            let p = image.pixel(x, y).unwrap();
            (0..3).all(|c| (p[c] as i32 - color[c] as i32).abs() < 40)
        };
        // The data box: x from LEFT to width − RIGHT, y from TOP to height − BOTTOM, 4 % margins.
        let (l, r, t, b) = (LEFT as f64, (320 - RIGHT) as f64, TOP as f64, (200 - BOTTOM) as f64);
        let at = |f: f64| {
            let x = l + (0.04 + 0.92 * f) * (r - l);
            let y = b - (0.04 + 0.92 * f) * (b - t);
            (x as u32, y as u32)
        };
        let near = |(x, y): (u32, u32)| (x - 1..=x + 1).any(|xx| (y - 1..=y + 1).any(|yy| is_line(xx, yy)));
        assert!(near(at(0.25)) && near(at(0.5)), "the line passes through its points");
        // Far from the diagonal, towards the lower-right and upper-left corners, nothing is drawn.
        let (lower_right, upper_left) = ((at(0.9).0, at(0.1).1), (at(0.1).0, at(0.9).1));
        assert!(!near(lower_right) && !near(upper_left), "nothing drawn off the line");
    }

    #[test]
    fn csv_columns_skip_empty_cells_and_errors_name_file_column_and_value() {
        let dir = std::env::temp_dir().join(format!("cmsprl-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("metrics.csv");
        std::fs::write(&path, "step,ret,eval\n1,0.5,\n2,0.7,3\n3,0.9,\n").unwrap();
        let s = read_series(&path, "step", &["ret", "eval"]).unwrap();
        assert_eq!(s[0].points, vec![(1.0, 0.5), (2.0, 0.7), (3.0, 0.9)]);
        assert_eq!(s[1].points, vec![(2.0, 3.0)]);
        let err = read_series(&path, "step", &["speed"]).unwrap_err().to_string();
        assert!(err.contains("metrics.csv") && err.contains("speed") && err.contains("ret"), "{err}");
        std::fs::write(&path, "step,ret\n1,0.5\n2,abc\n").unwrap();
        let err = read_series(&path, "step", &["ret"]).unwrap_err().to_string();
        assert!(err.contains("line 3") && err.contains("abc") && err.contains("`ret`"), "{err}");
        std::fs::write(&path, "step,ret\n1,\n").unwrap();
        assert!(matches!(read_series(&path, "step", &["ret"]), Err(PlotError::Empty { .. })));
        let out = dir.join("plot.png");
        std::fs::write(&path, "step,ret\n1,0.5\n2,0.7\n").unwrap();
        plot_csv(&path, None, &["ret"], "a run", &out).unwrap();
        assert!(std::fs::metadata(&out).unwrap().len() > 100);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_run_folder_gets_its_charts_and_unevaluated_columns_are_left_out() {
        let dir = std::env::temp_dir().join(format!("cmsprl-plot-run-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = "step,episode_return,forward_velocity,eval_mean_return,eval_forward_velocity\n1,1,0.5,,\n2,2,0.7,,\n";
        std::fs::write(dir.join("metrics.csv"), csv).unwrap();
        let files = plot_run(&dir).unwrap();
        assert_eq!(files, vec![dir.join("return.png"), dir.join("speed.png")]);
        std::fs::write(
            dir.join("metrics.csv"),
            "episode,fusion_return,motor_return,mi_return,discriminator_accuracy\n1,1,2,3,0.1\n",
        )
        .unwrap();
        let files = plot_run(&dir).unwrap();
        assert_eq!(files, vec![dir.join("discriminator_accuracy.png"), dir.join("returns.png")]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
