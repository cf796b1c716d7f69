//! Calibration results: per-digit bars and E(i) over runs (the paper's
//! Fig. 5).

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::PlotError;
use crate::output::{DrawResult, Figure, render};
use crate::style::draw_legend;
use crate::style::{
    BLUE, DARK, GREEN, TICKS, Ticked, VERMILLION, desc_font, extent, finite_runs, from_zero, grid,
    integer_ticks, legend_font, short, tick_font, tick_formatter, usable, with_title,
};

/// One digit's calibration error for [`calibration_plot`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DigitBar {
    /// Digit name on the x axis, e.g. `"thumb"` or `"index"`.
    pub digit: String,
    /// Mean error (bar height); NaN draws no bar.
    pub mean: f64,
    /// Largest error (whisker top); NaN draws no whisker.
    pub max: f64,
}

impl DigitBar {
    /// A bar from a digit name, mean and maximum.
    pub fn new(digit: impl Into<String>, mean: f64, max: f64) -> Self {
        Self {
            digit: digit.into(),
            mean,
            max,
        }
    }
}

/// Draws one bar per digit (height: mean error, whisker: maximum error) into
/// `path` (`.png` or `.svg`, 900 × 600 px).
///
/// Same as [`calibration_plot_with_reference`] without a reference line.
///
/// # Errors
///
/// As [`line_chart`](crate::line_chart).
pub fn calibration_plot(
    path: &Path,
    title: &str,
    y_label: &str,
    bars: &[DigitBar],
) -> Result<(), PlotError> {
    calibration_plot_with_reference(path, title, y_label, bars, None)
}

/// Draws one bar per digit (height: mean error, whisker: maximum error) into
/// `path` (`.png` or `.svg`, 900 × 600 px), with an optional dashed
/// horizontal `reference` line (e.g. the paper's bound 0.05).
///
/// The y axis starts at zero unless a value is negative; non-finite values
/// draw nothing.
///
/// # Errors
///
/// As [`line_chart`](crate::line_chart).
pub fn calibration_plot_with_reference(
    path: &Path,
    title: &str,
    y_label: &str,
    bars: &[DigitBar],
    reference: Option<f64>,
) -> Result<(), PlotError> {
    render(
        path,
        &BarsFigure {
            title,
            y_label,
            bars,
            reference: reference.filter(|r| usable(*r)),
        },
    )
}

/// Draws the calibration error E(i) of each run i = 1, 2, … into `path`
/// (`.png` or `.svg`, 900 × 600 px), in the manner of the paper's Fig. 5:
/// one marker per run joined by a thin line, a dotted line at the mean over
/// the finite runs and, if given, a dashed `reference` line (the paper
/// reports an average error below 0.05).
///
/// # Errors
///
/// As [`line_chart`](crate::line_chart).
pub fn calibration_runs_plot(
    path: &Path,
    title: &str,
    runs: &[f64],
    reference: Option<f64>,
) -> Result<(), PlotError> {
    render(
        path,
        &RunsFigure {
            title,
            runs,
            reference: reference.filter(|r| usable(*r)),
        },
    )
}

struct BarsFigure<'a> {
    title: &'a str,
    y_label: &'a str,
    bars: &'a [DigitBar],
    reference: Option<f64>,
}

/// Draws a horizontal reference line across `x0..x1` and registers its
/// legend entry.
fn reference_line<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<Ticked, RangedCoordf64>>,
    (x0, x1): (f64, f64),
    value: f64,
    label: String,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let style = VERMILLION.stroke_width(2);
    chart
        .draw_series(DashedLineSeries::new(
            [(x0, value), (x1, value)],
            10,
            6,
            style,
        ))?
        .label(label)
        .legend(move |(x, y)| {
            EmptyElement::at((x, y))
                + PathElement::new(vec![(0, 0), (9, 0)], style)
                + PathElement::new(vec![(15, 0), (24, 0)], style)
        });
    Ok(())
}

/// The bars (mean) with their whiskers (max) from `base`, and each mean printed above them.
fn draw_bars<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<Ticked, RangedCoordf64>>,
    bars: &[DigitBar],
    base: f64,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let half = 0.3;
    chart
        .draw_series(bars.iter().enumerate().filter_map(|(i, b)| {
            let x = i as f64;
            usable(b.mean).then(|| {
                Rectangle::new(
                    [(x - half, base), (x + half, b.mean)],
                    BLUE.mix(0.85).filled(),
                )
            })
        }))?
        .label("mean")
        .legend(|(x, y)| Rectangle::new([(x, y - 7), (x + 24, y + 7)], BLUE.mix(0.85).filled()));

    let whisker = DARK.stroke_width(2);
    chart
        .draw_series(bars.iter().enumerate().filter_map(|(i, b)| {
            let x = i as f64;
            let from = if usable(b.mean) { b.mean } else { base };
            usable(b.max).then(|| {
                PathElement::new(
                    vec![(x, from), (x, b.max), (x - 0.12, b.max), (x + 0.12, b.max)],
                    whisker,
                )
            })
        }))?
        .label("max")
        .legend(move |(x, y)| {
            EmptyElement::at((x, y))
                + PathElement::new(vec![(12, 7), (12, -7)], whisker)
                + PathElement::new(vec![(5, -7), (19, -7)], whisker)
        });

    // Mean value printed above each whisker (or bar).
    let above = legend_font().pos(Pos::new(HPos::Center, VPos::Bottom));
    chart.draw_series(bars.iter().enumerate().filter_map(|(i, b)| {
        let top = [b.max, b.mean]
            .into_iter()
            .filter(|v| usable(*v))
            .fold(f64::NAN, f64::max);
        (usable(b.mean) && top.is_finite()).then(|| {
            EmptyElement::at((i as f64, top))
                + Text::new(format!("mean {}", short(b.mean)), (0, -5), above.clone())
        })
    }))?;
    Ok(())
}

impl Figure for BarsFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (900, 600)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let area = with_title(root, self.title)?;
        let n = self.bars.len();
        let (x0, x1) = (-0.5, n.max(1) as f64 - 0.5);
        let values = self
            .bars
            .iter()
            .flat_map(|b| [b.mean, b.max])
            .chain(self.reference);
        let (y0, y1) = from_zero(extent(values), 0.15);
        let names: Vec<String> = self.bars.iter().map(|b| b.digit.clone()).collect();
        let keys: Vec<f64> = (0..n).map(|i| i as f64).collect();

        let mut chart = ChartBuilder::on(&area)
            .margin(12)
            .margin_right(30)
            .x_label_area_size(55)
            .y_label_area_size(85)
            .build_cartesian_2d(Ticked::new(x0..x1, keys), y0..y1)?;
        let fy = tick_formatter(y0, y1);
        let label_of = |v: &f64| {
            let i = v.round();
            if i >= 0.0 && (i as usize) < names.len() && (v - i).abs() < 1e-9 {
                names[i as usize].clone()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_x_mesh()
            .y_labels(TICKS)
            .y_label_formatter(&fy)
            .x_desc("digit")
            .y_desc(self.y_label)
            .x_label_formatter(&label_of)
            .label_style(tick_font())
            .axis_desc_style(desc_font())
            .bold_line_style(grid())
            .light_line_style(TRANSPARENT)
            .axis_style(DARK)
            .draw()?;

        draw_bars(&mut chart, self.bars, 0.0f64.clamp(y0, y1))?;
        if let Some(r) = self.reference {
            reference_line(&mut chart, (x0, x1), r, format!("reference {}", short(r)))?;
        }
        draw_legend(&mut chart)?;
        Ok(())
    }
}

struct RunsFigure<'a> {
    title: &'a str,
    runs: &'a [f64],
    reference: Option<f64>,
}

impl Figure for RunsFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (900, 600)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let area = with_title(root, self.title)?;
        let n = self.runs.len();
        let (x0, x1) = (0.5, n.max(1) as f64 + 0.5);
        let (y0, y1) = from_zero(extent(self.runs.iter().copied().chain(self.reference)), 0.2);
        let keys = integer_ticks(1, n as i64, 20);
        let fy = tick_formatter(y0, y1);

        let mut chart = ChartBuilder::on(&area)
            .margin(12)
            .margin_right(30)
            .x_label_area_size(55)
            .y_label_area_size(85)
            .build_cartesian_2d(Ticked::new(x0..x1, keys), y0..y1)?;
        chart
            .configure_mesh()
            .x_desc("calibration run i")
            .y_desc("calibration error E(i)")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_labels(TICKS)
            .y_label_formatter(&fy)
            .label_style(tick_font())
            .axis_desc_style(desc_font())
            .bold_line_style(grid())
            .light_line_style(TRANSPARENT)
            .axis_style(DARK)
            .draw()?;

        let points: Vec<(f64, f64)> = self
            .runs
            .iter()
            .enumerate()
            .map(|(i, &e)| ((i + 1) as f64, e))
            .collect();
        let runs = finite_runs(&points);
        chart.draw_series(
            runs.iter()
                .filter(|r| r.len() >= 2)
                .map(|r| PathElement::new(r.clone(), BLUE.mix(0.6).stroke_width(1))),
        )?;
        chart
            .draw_series(
                runs.iter()
                    .flatten()
                    .map(|&p| Circle::new(p, 5, BLUE.filled())),
            )?
            .label("E(i) of run i")
            .legend(|(x, y)| Circle::new((x + 12, y), 5, BLUE.filled()));

        let finite: Vec<f64> = self.runs.iter().copied().filter(|e| usable(*e)).collect();
        if !finite.is_empty() {
            let mean = finite.iter().sum::<f64>() / finite.len() as f64;
            let style = GREEN.stroke_width(2);
            chart
                .draw_series(DottedLineSeries::new(
                    [(x0, mean), (x1, mean)],
                    0,
                    7,
                    move |c| Circle::new(c, 1, style.filled()),
                ))?
                .label(format!("mean {}", short(mean)))
                .legend(move |(x, y)| {
                    EmptyElement::at((x, y))
                        + Circle::new((2, 0), 1, style.filled())
                        + Circle::new((9, 0), 1, style.filled())
                        + Circle::new((16, 0), 1, style.filled())
                        + Circle::new((23, 0), 1, style.filled())
                });
        }
        if let Some(r) = self.reference {
            reference_line(&mut chart, (x0, x1), r, format!("reference {}", short(r)))?;
        }
        draw_legend(&mut chart)?;
        Ok(())
    }
}
