//! Curves over x: the generic line chart and the fit error e(j) over time
//! (the paper's Fig. 8).

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::PlotError;
use crate::output::{DrawResult, Figure, render};
use crate::style::{
    BLUE, DARK, TICKS, Ticked, VERMILLION, desc_font, extent, finite_runs, from_zero, grid,
    integer_ticks, padded, series_colour, shade, tick_font, tick_formatter, usable, with_title,
};
use crate::style::{draw_legend, draw_legend_at};

/// One named curve of a [`line_chart`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Legend text; an empty label keeps the curve out of the legend.
    pub label: String,
    /// `(x, y)` points in drawing order; a non-finite `y` (or `x`) breaks the
    /// line, an isolated finite point is drawn as a dot.
    pub points: Vec<(f64, f64)>,
}

impl Series {
    /// A series from a label and points.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
        }
    }
}

/// Draws curves over a shared x axis into `path` (`.png` or `.svg`,
/// 1000 × 600 px), with the x intervals in `shaded` (e.g. occlusions) filled
/// in light orange behind the curves.
///
/// Series take the Okabe–Ito colours in order; labelled series appear in a
/// legend. Non-finite values are skipped, empty input draws empty axes.
///
/// # Errors
///
/// [`PlotError::UnsupportedFormat`] for an extension other than `png`/`svg`,
/// [`PlotError::Io`] when the directory is missing or not writable,
/// [`PlotError::Draw`] when plotters fails. On error `path` is untouched.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    shaded: &[(f64, f64)],
) -> Result<(), PlotError> {
    render(
        path,
        &LineChart {
            title,
            x_label,
            y_label,
            series,
            shaded,
        },
    )
}

/// Draws the fit error e(j) over time into `path` (`.png` or `.svg`,
/// 1000 × 700 px), in the manner of the paper's Fig. 8.
///
/// The upper panel shows `fit_error` against `time_s` (`None` or NaN is a
/// frame without a fit: a gap in the line and a grey tick on the time axis);
/// intervals of frames with at least one predicted (occluded) marker are
/// shaded. The lower panel shows, per frame, how many markers were
/// predicted. `predicted_markers` may be empty when that count is unknown.
///
/// # Errors
///
/// [`PlotError::LengthMismatch`] when `fit_error` (or a non-empty
/// `predicted_markers`) has not one entry per time, otherwise as
/// [`line_chart`].
pub fn fit_error_plot(
    path: &Path,
    time_s: &[f64],
    fit_error: &[Option<f64>],
    predicted_markers: &[usize],
    title: &str,
) -> Result<(), PlotError> {
    let n = time_s.len();
    if fit_error.len() != n || !(predicted_markers.is_empty() || predicted_markers.len() == n) {
        return Err(PlotError::LengthMismatch {
            path: path.to_path_buf(),
            times: n,
            fit_errors: fit_error.len(),
            predicted_counts: predicted_markers.len(),
        });
    }
    render(
        path,
        &FitErrorFigure {
            time_s,
            fit_error,
            predicted_markers,
            title,
        },
    )
}

struct LineChart<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    series: &'a [Series],
    shaded: &'a [(f64, f64)],
}

/// Shaded intervals with finite, ordered ends.
fn clean_intervals(shaded: &[(f64, f64)]) -> Vec<(f64, f64)> {
    shaded
        .iter()
        .filter(|(a, b)| usable(*a) && usable(*b))
        .map(|&(a, b)| (a.min(b), a.max(b)))
        .collect()
}

impl Figure for LineChart<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 600)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let area = with_title(root, self.title)?;
        let shaded = clean_intervals(self.shaded);
        let points = || self.series.iter().flat_map(|s| s.points.iter());
        let xs = points()
            .filter(|p| usable(p.1))
            .map(|p| p.0)
            .chain(shaded.iter().flat_map(|&(a, b)| [a, b]));
        let (x0, x1) = padded(extent(xs), 0.0);
        let (y0, y1) = padded(extent(points().filter(|p| usable(p.0)).map(|p| p.1)), 0.08);

        let mut chart = ChartBuilder::on(&area)
            .margin(12)
            .margin_right(30)
            .x_label_area_size(55)
            .y_label_area_size(85)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        let (fx, fy) = (tick_formatter(x0, x1), tick_formatter(y0, y1));
        chart
            .configure_mesh()
            .x_labels(TICKS)
            .y_labels(TICKS)
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .x_desc(self.x_label)
            .y_desc(self.y_label)
            .label_style(tick_font())
            .axis_desc_style(desc_font())
            .bold_line_style(grid())
            .light_line_style(TRANSPARENT)
            .axis_style(DARK)
            .draw()?;

        chart.draw_series(
            shaded
                .iter()
                .map(|&(a, b)| Rectangle::new([(a, y0), (b, y1)], shade().filled())),
        )?;

        let mut any_label = false;
        for (k, s) in self.series.iter().enumerate() {
            let colour = series_colour(k);
            let line = colour.stroke_width(2);
            let runs = finite_runs(&s.points);
            // Isolated points would be invisible as lines: dots instead.
            chart.draw_series(
                runs.iter()
                    .filter(|r| r.len() == 1)
                    .map(|r| Circle::new(r[0], 4, colour.filled())),
            )?;
            let curve = chart.draw_series(
                runs.iter()
                    .filter(|r| r.len() >= 2)
                    .map(|r| PathElement::new(r.clone(), line)),
            )?;
            if !s.label.is_empty() {
                any_label = true;
                curve
                    .label(s.label.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], line));
            }
        }
        if any_label {
            draw_legend(&mut chart)?;
        }
        Ok(())
    }
}

/// Most samples drawn with a dot each in the fit-error plot.
const MAX_DOTS: usize = 300;

/// The upper corner of the fit-error plot away from its highest value: upper left when the
/// peak is in the right half of `[x0, x1]`, else upper right.
fn legend_corner(points: &[(f64, f64)], x0: f64, x1: f64) -> SeriesLabelPosition {
    let peak = points
        .iter()
        .filter(|p| usable(p.0) && usable(p.1))
        .max_by(|a, b| a.1.total_cmp(&b.1));
    match peak {
        Some(&(t, _)) if t > 0.5 * (x0 + x1) => SeriesLabelPosition::UpperLeft,
        _ => SeriesLabelPosition::UpperRight,
    }
}

struct FitErrorFigure<'a> {
    time_s: &'a [f64],
    fit_error: &'a [Option<f64>],
    predicted_markers: &'a [usize],
    title: &'a str,
}

/// Time span `[lo, hi]` each frame stands for: half way to its neighbours
/// (frames with non-finite times get `None`).
fn frame_spans(t: &[f64]) -> Vec<Option<(f64, f64)>> {
    let mut steps: Vec<f64> = t
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| usable(*d) && *d > 0.0)
        .collect();
    steps.sort_by(f64::total_cmp);
    // A lone frame stands for one frame period of the paper's 10 Hz.
    let typical = steps.get(steps.len() / 2).copied().unwrap_or(0.1);
    let half_gap = |a: Option<&f64>, b: f64| match a {
        Some(&a) if usable(a) && (b - a).abs() > 0.0 && (b - a).abs() < 10.0 * typical => {
            0.5 * (b - a).abs()
        }
        _ => 0.5 * typical,
    };
    (0..t.len())
        .map(|i| {
            let ti = t[i];
            if !usable(ti) {
                return None;
            }
            let before = half_gap(i.checked_sub(1).and_then(|j| t.get(j)), ti);
            let after = half_gap(t.get(i + 1), ti);
            Some((ti - before, ti + after))
        })
        .collect()
}

/// Merges the spans of consecutive flagged frames into intervals.
fn flagged_intervals(
    spans: &[Option<(f64, f64)>],
    flagged: impl Fn(usize) -> bool,
) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut open = false;
    for (i, span) in spans.iter().enumerate() {
        match span {
            Some((lo, hi)) if flagged(i) => {
                match out.last_mut() {
                    Some(last) if open => last.1 = *hi,
                    _ => out.push((*lo, *hi)),
                }
                open = true;
            }
            _ => open = false,
        }
    }
    out
}

impl Figure for FitErrorFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 700)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let area = with_title(root, self.title)?;
        let (upper, lower) = area.split_vertically(area.dim_in_pixel().1 * 68 / 100);
        let spans = frame_spans(self.time_s);
        let xs = spans.iter().flatten().flat_map(|&(lo, hi)| [lo, hi]);
        // A lone frame would fill the whole axis: show it with some context.
        let lone = spans.iter().flatten().count() < 2;
        let x = padded(extent(xs), if lone { 2.0 } else { 0.0 });
        self.draw_fit_error(&upper, &spans, x)?;
        self.draw_predicted_counts(&lower, &spans, x)
    }
}

/// The axes of the fit-error panel.
type ErrorChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

impl FitErrorFigure<'_> {
    /// The upper panel: the fit error over time, the occluded intervals shaded, the frames
    /// without a fit ticked, and the legend.
    fn draw_fit_error<DB: DrawingBackend>(
        &self,
        upper: &DrawingArea<DB, Shift>,
        spans: &[Option<(f64, f64)>],
        (x0, x1): (f64, f64),
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let counts = self.predicted_markers;
        let occluded = flagged_intervals(spans, |i| counts.get(i).is_some_and(|&c| c > 0));
        let points: Vec<(f64, f64)> = self
            .time_s
            .iter()
            .enumerate()
            .map(|(i, &t)| (t, self.error(i).unwrap_or(f64::NAN)))
            .collect();
        // Headroom above the peak for the legend, which goes in the upper corner away from
        // the peak (issue #9: it covered the highest peak).
        let (y0, y1) = from_zero(extent(points.iter().map(|p| p.1)), 0.45);
        let legend_corner = legend_corner(&points, x0, x1);
        // Lines stay inside the plot (issue #9: they ran below 0).
        let points: Vec<(f64, f64)> = points
            .into_iter()
            .map(|(t, e)| (t, if e.is_nan() { e } else { e.clamp(y0, y1) }))
            .collect();

        let mut top = ChartBuilder::on(upper)
            .margin(12)
            .margin_right(30)
            .x_label_area_size(40)
            .y_label_area_size(85)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        let (fx, fy) = (tick_formatter(x0, x1), tick_formatter(y0, y1));
        top.configure_mesh()
            .x_labels(TICKS)
            .y_labels(TICKS)
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .y_desc("fit error e(j)")
            .label_style(tick_font())
            .axis_desc_style(desc_font())
            .bold_line_style(grid())
            .light_line_style(TRANSPARENT)
            .axis_style(DARK)
            .draw()?;

        let shading = top.draw_series(
            occluded
                .iter()
                .map(|&(a, b)| Rectangle::new([(a, y0), (b, y1)], shade().filled())),
        )?;
        if !occluded.is_empty() {
            shading
                .label("markers occluded (predicted)")
                .legend(|(x, y)| Rectangle::new([(x, y - 7), (x + 24, y + 7)], shade().filled()));
        }
        draw_error_curve(&mut top, &points)?;
        self.draw_no_fit_ticks(&mut top, points.len(), y0)?;
        draw_legend_at(&mut top, legend_corner)
    }

    /// The fit error of frame `i`, `None` when there is none or it is not finite.
    fn error(&self, i: usize) -> Option<f64> {
        self.fit_error[i].filter(|e| usable(*e))
    }

    /// A tick at the bottom of the panel for every frame (of the first `frames`) with a
    /// time but no fit error.
    fn draw_no_fit_ticks<'a, DB: DrawingBackend + 'a>(
        &self,
        top: &mut ErrorChart<'a, DB>,
        frames: usize,
        y0: f64,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let no_fit: Vec<f64> = (0..frames)
            .filter(|&i| self.error(i).is_none() && usable(self.time_s[i]))
            .map(|i| self.time_s[i])
            .collect();
        if !no_fit.is_empty() {
            let tick = |t: f64| {
                EmptyElement::at((t, y0))
                    + PathElement::new(vec![(0, -2), (0, -14)], DARK.mix(0.6).stroke_width(2))
            };
            top.draw_series(no_fit.iter().map(|&t| tick(t)))?
                .label("no fit")
                .legend(|(x, y)| {
                    PathElement::new(
                        vec![(x + 12, y - 7), (x + 12, y + 7)],
                        DARK.mix(0.6).stroke_width(2),
                    )
                });
        }
        Ok(())
    }

    /// The lower panel: how many markers were predicted in each frame.
    fn draw_predicted_counts<DB: DrawingBackend>(
        &self,
        lower: &DrawingArea<DB, Shift>,
        spans: &[Option<(f64, f64)>],
        (x0, x1): (f64, f64),
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let counts = self.predicted_markers;
        let fx = tick_formatter(x0, x1);
        let max_count = counts.iter().copied().max().unwrap_or(0).max(1);
        let ticks = integer_ticks(0, max_count as i64, 5);
        let mut bottom = ChartBuilder::on(lower)
            .margin(12)
            .margin_right(30)
            .margin_top(4)
            .x_label_area_size(55)
            .y_label_area_size(85)
            .build_cartesian_2d(x0..x1, Ticked::new(0.0..max_count as f64 * 1.15, ticks))?;
        bottom
            .configure_mesh()
            .x_labels(TICKS)
            .x_label_formatter(&fx)
            .x_desc("time (s)")
            .y_desc("markers predicted")
            .y_label_formatter(&|v| format!("{v:.0}"))
            .label_style(tick_font())
            .axis_desc_style(desc_font())
            .bold_line_style(grid())
            .light_line_style(TRANSPARENT)
            .axis_style(DARK)
            .draw()?;
        bottom.draw_series(spans.iter().zip(counts).filter_map(|(span, &c)| {
            let (lo, hi) = (*span)?;
            (c > 0)
                .then(|| Rectangle::new([(lo, 0.0), (hi, c as f64)], VERMILLION.mix(0.85).filled()))
        }))?;
        Ok(())
    }
}

/// The fit error as lines through its finite runs, with a dot per sample when there are few
/// (issue #9: one on each of 6000 samples); a lone sample between gaps is always a dot.
fn draw_error_curve<'a, DB: DrawingBackend + 'a>(
    top: &mut ErrorChart<'a, DB>,
    points: &[(f64, f64)],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let runs = finite_runs(points);
    let dots = points.len() <= MAX_DOTS;
    top.draw_series(
        runs.iter()
            .filter(|r| r.len() >= 2)
            .map(|r| PathElement::new(r.clone(), BLUE.stroke_width(2))),
    )?
    .label("fit error e(j)")
    .legend(move |(x, y)| {
        let dot = if dots { 3 } else { 0 };
        EmptyElement::at((x, y))
            + PathElement::new(vec![(0, 0), (24, 0)], BLUE.stroke_width(2))
            + Circle::new((12, 0), dot, BLUE.filled())
    });
    top.draw_series(
        runs.iter()
            .filter(|r| dots || r.len() == 1)
            .flatten()
            .map(|&p| Circle::new(p, 3, BLUE.filled())),
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_meet_half_way() {
        let spans = frame_spans(&[0.0, 0.1, 0.2]);
        let s: Vec<(f64, f64)> = spans.into_iter().map(Option::unwrap).collect();
        assert!((s[0].0 + 0.05).abs() < 1e-12);
        assert!((s[0].1 - 0.05).abs() < 1e-12);
        assert!((s[1].1 - 0.15).abs() < 1e-12);
        assert!((s[2].1 - 0.25).abs() < 1e-12);
    }

    #[test]
    fn flagged_frames_merge() {
        let spans = frame_spans(&[0.0, 1.0, 2.0, 3.0, 4.0]);
        let iv = flagged_intervals(&spans, |i| i == 1 || i == 2 || i == 4);
        assert_eq!(iv, vec![(0.5, 2.5), (3.5, 4.5)]);
    }

    #[test]
    fn legend_goes_away_from_the_peak() {
        let late = [(0.0, 0.1), (9.0, 0.5), (10.0, 0.2)];
        assert!(matches!(
            legend_corner(&late, 0.0, 10.0),
            SeriesLabelPosition::UpperLeft
        ));
        let early = [(1.0, 0.9), (9.0, 0.5), (f64::NAN, 9.0)];
        assert!(matches!(
            legend_corner(&early, 0.0, 10.0),
            SeriesLabelPosition::UpperRight
        ));
    }

    #[test]
    fn long_runs_get_no_dot_per_sample() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.svg");
        let n = 6000;
        let t: Vec<f64> = (0..n).map(|k| k as f64 / 100.0).collect();
        let e: Vec<Option<f64>> = (0..n)
            .map(|k| Some(0.01 + 0.001 * (k % 7) as f64))
            .collect();
        fit_error_plot(&path, &t, &e, &vec![0; n], "t").unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert!(svg.matches("<circle").count() < 10, "a dot on every sample");
    }

    #[test]
    fn lone_frame_gets_a_default_span() {
        let (lo, hi) = frame_spans(&[3.0])[0].unwrap();
        assert!((lo - 2.95).abs() < 1e-12 && (hi - 3.05).abs() < 1e-12);
        assert_eq!(frame_spans(&[f64::NAN]), vec![None]);
    }
}
