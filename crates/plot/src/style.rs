//! Shared look (palette, fonts, grid) and data hygiene (finite values, axis
//! ranges that are never empty).

use std::ops::Range;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::output::FAMILY;

/// Okabe–Ito colours (colour-blind safe), in the order series use them.
pub(crate) const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(230, 159, 0),   // orange
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(86, 180, 233),  // sky blue
    RGBColor(0, 0, 0),       // black
    RGBColor(240, 228, 66),  // yellow
];

/// Main data colour (Okabe–Ito blue).
pub(crate) const BLUE: RGBColor = PALETTE[0];
/// Highlight colour for predicted / occluded things (Okabe–Ito vermillion).
pub(crate) const VERMILLION: RGBColor = PALETTE[1];
/// Secondary colour (Okabe–Ito bluish green).
pub(crate) const GREEN: RGBColor = PALETTE[2];
/// Shading colour for intervals (Okabe–Ito orange, used very light).
pub(crate) const ORANGE: RGBColor = PALETTE[3];
/// Dark grey for skeleton lines and reference lines.
pub(crate) const DARK: RGBColor = RGBColor(60, 60, 60);

/// Colour of series number `k`.
pub(crate) fn series_colour(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

/// Fill of shaded x intervals (occlusions).
pub(crate) fn shade() -> RGBAColor {
    ORANGE.mix(0.22)
}

/// Grid line style.
pub(crate) fn grid() -> ShapeStyle {
    BLACK.mix(0.12).stroke_width(1)
}

/// Text style of `size` pixels in the embedded font.
pub(crate) fn text<'a>(size: u32) -> TextStyle<'a> {
    (FAMILY, size).into_font().color(&BLACK)
}

/// Figure titles.
pub(crate) fn title_font() -> TextStyle<'static> {
    text(26)
}

/// Axis descriptions ("time (s)").
pub(crate) fn desc_font() -> TextStyle<'static> {
    text(20)
}

/// Tick labels.
pub(crate) fn tick_font() -> TextStyle<'static> {
    text(16)
}

/// Legend entries.
pub(crate) fn legend_font() -> TextStyle<'static> {
    text(16)
}

/// Draws a chart's series legend in the one style every figure uses: upper right, in a
/// light box.
pub(crate) fn draw_legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> crate::output::DrawResult
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    CT: CoordTranslate,
{
    draw_legend_at(chart, SeriesLabelPosition::UpperRight)
}

/// [`draw_legend`] in a chosen corner.
pub(crate) fn draw_legend_at<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> crate::output::DrawResult
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(position)
        .margin(12)
        .label_font(legend_font())
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK.mix(0.35))
        .draw()?;
    Ok(())
}

/// Height of the strip holding a figure title.
const TITLE_H: u32 = 46;

/// Draws `title` centred in a strip at the top of `root` and returns the
/// area below it.
pub(crate) fn with_title<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    let (head, rest) = root.split_vertically(TITLE_H);
    let (w, h) = head.dim_in_pixel();
    head.draw(&Text::new(
        title.to_string(),
        (w as i32 / 2, h as i32 / 2 + 4),
        title_font().pos(Pos::new(HPos::Center, VPos::Center)),
    ))?;
    Ok(rest)
}

/// Number of tick labels asked for on numeric axes.
pub(crate) const TICKS: usize = 10;

/// A tick label formatter for the axis `lo..hi` with [`TICKS`] labels: as
/// many decimals as plotters' tick spacing needs, and no `-0`.
pub(crate) fn tick_formatter(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let ticks = RangedCoordf64::from(lo..hi).key_points(TICKS);
    let step = ticks
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .fold(f64::INFINITY, f64::min);
    let decimals = if step.is_finite() {
        (-step.log10() - 1e-9).ceil().clamp(0.0, 12.0) as usize
    } else {
        // A single tick: enough digits to tell it from its neighbours.
        let mag = lo.abs().max(hi.abs());
        if mag > 0.0 {
            (2.0 - mag.log10().floor()).clamp(0.0, 12.0) as usize
        } else {
            0
        }
    };
    move |v: &f64| {
        let s = format!("{v:.decimals$}");
        if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
            s[1..].to_string()
        } else {
            s
        }
    }
}

/// Left-aligned, vertically centred text.
pub(crate) fn left_centre(style: TextStyle<'_>) -> TextStyle<'_> {
    style.pos(Pos::new(HPos::Left, VPos::Center))
}

/// Largest magnitude drawn; beyond it plotters' pixel arithmetic overflows.
pub(crate) const LIMIT: f64 = 1e300;

/// Whether a value can be drawn: finite and at most [`LIMIT`] in magnitude.
/// Everything else is skipped like NaN.
pub(crate) fn usable(v: f64) -> bool {
    v.is_finite() && v.abs() <= LIMIT
}

/// Smallest and largest usable value, if any.
pub(crate) fn extent(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| usable(*v))
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// An axis range with `frac` of its width added on each side; never empty
/// (no data gives `0..1`, one value `v` gives `v ± 10 %`, or `± 1` at zero),
/// never infinite.
pub(crate) fn padded(ext: Option<(f64, f64)>, frac: f64) -> (f64, f64) {
    let Some((lo, hi)) = ext else {
        return (0.0, 1.0);
    };
    let (lo, hi) = (lo.clamp(-LIMIT, LIMIT), hi.clamp(-LIMIT, LIMIT));
    let width = hi - lo;
    // Differences below 1e-9 of the values would only give identical labels.
    if width <= 1e-9 * lo.abs().max(hi.abs()) || width == 0.0 {
        let mid = 0.5 * (lo + hi);
        let pad = if mid == 0.0 { 1.0 } else { 0.1 * mid.abs() };
        return (mid - pad, mid + pad);
    }
    (lo - frac * width, hi + frac * width)
}

/// A range for non-negative quantities such as errors: starts at zero
/// unless some value is negative, and leaves `top` of headroom.
pub(crate) fn from_zero(ext: Option<(f64, f64)>, top: f64) -> (f64, f64) {
    match ext {
        None => (0.0, 1.0),
        Some((lo, hi)) => {
            let lo = lo.min(0.0);
            let hi = hi.max(0.0);
            let (plo, phi) = padded(Some((lo, hi)), top);
            (if lo == 0.0 { 0.0 } else { plo }, phi)
        }
    }
}

/// Splits a polyline into runs of usable points (an unusable coordinate,
/// e.g. NaN, is a gap).
pub(crate) fn finite_runs(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut run = Vec::new();
    for &(x, y) in points {
        if usable(x) && usable(y) {
            run.push((x, y));
        } else if !run.is_empty() {
            runs.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        runs.push(run);
    }
    runs
}

/// At most about `max` evenly spaced integer ticks in `first..=last`.
pub(crate) fn integer_ticks(first: i64, last: i64, max: i64) -> Vec<f64> {
    if last < first {
        return Vec::new();
    }
    let count = last - first + 1;
    let step = ((count + max - 1) / max.max(1)).max(1);
    (first..=last)
        .step_by(step as usize)
        .map(|v| v as f64)
        .collect()
}

/// An `f64` axis whose ticks are exactly the given values (e.g. one per
/// digit or run). Unlike plotters' `WithKeyPoints` it accepts a label
/// formatter.
pub(crate) struct Ticked {
    inner: RangedCoordf64,
    ticks: Vec<f64>,
}

impl Ticked {
    /// The axis `range` with ticks at `ticks`.
    pub(crate) fn new(range: Range<f64>, ticks: Vec<f64>) -> Self {
        Self {
            inner: range.into(),
            ticks,
        }
    }
}

impl Ranged for Ticked {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        self.inner.range()
    }
}

/// Formats a value for a legend or annotation: 3 significant digits,
/// trailing zeros dropped.
pub(crate) fn short(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    if (-4..6).contains(&mag) {
        let decimals = (2 - mag).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.2e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn padded_handles_degenerate_ranges() {
        assert_eq!(padded(None, 0.1), (0.0, 1.0));
        assert_eq!(padded(Some((0.0, 0.0)), 0.1), (-1.0, 1.0));
        let (lo, hi) = padded(Some((2.0, 2.0)), 0.1);
        assert!((lo - 1.8).abs() < 1e-12 && (hi - 2.2).abs() < 1e-12);
        let (lo, hi) = padded(Some((-f64::MAX, f64::MAX)), 0.1);
        assert!(lo.is_finite() && hi.is_finite() && lo < hi);
        assert_eq!(extent([f64::MAX, 1.0, f64::NAN, -2.0]), Some((-2.0, 1.0)));
        let (lo, hi) = padded(Some((1.0, 1.0 + 1e-12)), 0.1);
        assert!(lo < 0.95 && hi > 1.05);
    }

    #[test]
    fn from_zero_starts_at_zero_for_positive_data() {
        let (lo, hi) = from_zero(Some((0.01, 0.05)), 0.1);
        assert_eq!(lo, 0.0);
        assert!(hi > 0.05);
        assert_eq!(from_zero(Some((0.0, 0.0)), 0.1), (0.0, 1.0));
    }

    #[test]
    fn runs_split_at_nan() {
        let runs = finite_runs(&[(0.0, 1.0), (1.0, f64::NAN), (2.0, 2.0), (3.0, 3.0)]);
        assert_eq!(runs, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
    }

    #[test]
    fn ticks_are_thinned() {
        assert_eq!(integer_ticks(1, 3, 20), vec![1.0, 2.0, 3.0]);
        assert_eq!(integer_ticks(1, 100, 10).len(), 10);
        assert!(integer_ticks(1, 0, 10).is_empty());
    }

    #[test]
    fn tick_labels_use_the_decimals_the_spacing_needs() {
        let f = tick_formatter(0.0, 0.045);
        assert_eq!(f(&0.005), "0.005");
        assert_eq!(f(&0.01), "0.010");
        let f = tick_formatter(-20.0, 60.0);
        assert_eq!(f(&40.0), "40");
        assert_eq!(f(&-0.0001), "0");
        let f = tick_formatter(0.0, 9.9);
        assert_eq!(f(&3.0), "3");
    }

    #[test]
    fn short_numbers() {
        assert_eq!(short(0.05), "0.05");
        assert_eq!(short(0.0123456), "0.0123");
        assert_eq!(short(0.0213), "0.0213");
        assert_eq!(short(12.345), "12.3");
        assert_eq!(short(0.0), "0");
    }
}
