//! Hand postures as three orthographic views per frame.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::PlotError;
use crate::output::{DrawResult, Figure, render};
use crate::style::{BLUE, DARK, VERMILLION, grid, left_centre, text, usable};

/// One frame's hand for [`posture_views`]; all coordinates in millimetres.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HandView {
    /// Bones of the fitted model skeleton, as `(start, end)` points.
    pub segments: Vec<([f64; 3], [f64; 3])>,
    /// Joint centres of the model, drawn as small dots.
    pub joints: Vec<[f64; 3]>,
    /// Measured marker positions, drawn as filled circles.
    pub observed: Vec<[f64; 3]>,
    /// Predicted positions of occluded markers, drawn as hollow squares.
    pub predicted: Vec<[f64; 3]>,
    /// Names of the occluded markers, listed under the row title; when there
    /// is exactly one per `predicted` point they also label the squares.
    pub missing_labels: Vec<String>,
    /// Row title, e.g. `"frame 42 (t = 4.2 s)"`.
    pub title: String,
}

/// Draws each [`HandView`] as a row of three orthographic views into `path`
/// (`.png` or `.svg`, 1200 × 400·rows px).
///
/// The views are front (x horizontal, y vertical), side (z horizontal,
/// y vertical, so it shares the front view's vertical axis) and top
/// (x horizontal, z vertical). Within a row all three views share one
/// millimetre-per-pixel scale with equal aspect. Skeleton bones are dark
/// lines, joints small dots, observed markers filled blue circles, predicted
/// markers hollow vermillion squares; each row carries a legend. Points with
/// a non-finite coordinate are skipped; no views draw a single notice.
///
/// # Errors
///
/// As [`line_chart`](crate::line_chart).
pub fn posture_views(path: &Path, views: &[HandView]) -> Result<(), PlotError> {
    render(path, &PostureFigure { views })
}

struct PostureFigure<'a> {
    views: &'a [HandView],
}

/// Height of one row in pixels.
const ROW_H: u32 = 400;
/// Height of a row's heading (title, legend, occluded markers).
const HEAD_H: u32 = 56;

/// One orthographic projection: which coordinates go right and up.
struct Projection {
    name: &'static str,
    right: usize,
    up: usize,
}

const PROJECTIONS: [Projection; 3] = [
    Projection {
        name: "front view (x–y)",
        right: 0,
        up: 1,
    },
    Projection {
        name: "side view (z–y)",
        right: 2,
        up: 1,
    },
    Projection {
        name: "top view (x–z)",
        right: 0,
        up: 2,
    },
];

const AXIS_NAMES: [&str; 3] = ["x (mm)", "y (mm)", "z (mm)"];

/// Whether a point can be drawn (every coordinate usable).
fn finite(p: &[f64; 3]) -> bool {
    p.iter().all(|v| usable(*v))
}

/// Centre and half-width (mm) of a cube holding every finite point.
fn bounding_cube(view: &HandView) -> ([f64; 3], f64) {
    let points = view
        .segments
        .iter()
        .flat_map(|(a, b)| [a, b])
        .chain(&view.joints)
        .chain(&view.observed)
        .chain(&view.predicted)
        .filter(|p| finite(p));
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if lo[0] > hi[0] {
        return ([0.0; 3], 50.0);
    }
    let centre = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
    let half = (0..3).map(|k| 0.5 * (hi[k] - lo[k])).fold(0.0, f64::max);
    // Room for marker symbols at the edges; at least ±10 mm.
    let half = (half * 1.08 + 4.0).max(10.0);
    (centre, half)
}

impl Figure for PostureFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, ROW_H * self.views.len().max(1) as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        if self.views.is_empty() {
            let (w, h) = root.dim_in_pixel();
            root.draw(&Text::new(
                "no hand views to show",
                (w as i32 / 2, h as i32 / 2),
                text(22).pos(Pos::new(HPos::Center, VPos::Center)),
            ))?;
            return Ok(());
        }
        let rows = root.split_evenly((self.views.len(), 1));
        for (row, view) in rows.iter().zip(self.views) {
            draw_row(row, view)?;
        }
        Ok(())
    }
}

fn draw_row<DB: DrawingBackend>(row: &DrawingArea<DB, Shift>, view: &HandView) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (head, body) = row.split_vertically(HEAD_H);
    draw_head(&head, view)?;
    let (centre, half) = bounding_cube(view);
    let panels = body.split_evenly((1, 3));
    for (panel, projection) in panels.iter().zip(&PROJECTIONS) {
        draw_panel(panel, view, projection, centre, half)?;
    }
    Ok(())
}

/// Row title and occluded-marker names on the left, legend on the right.
fn draw_head<DB: DrawingBackend>(head: &DrawingArea<DB, Shift>, view: &HandView) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (w, _) = head.dim_in_pixel();
    let w = w as i32;
    head.draw(&Text::new(
        view.title.as_str(),
        (14, 18),
        left_centre(text(20)),
    ))?;
    let (note, colour) = if !view.missing_labels.is_empty() {
        let names = view.missing_labels.join(", ");
        (format!("predicted (occluded): {names}"), VERMILLION)
    } else if !view.predicted.is_empty() {
        let n = view.predicted.len();
        (format!("{n} marker(s) predicted (occluded)"), VERMILLION)
    } else if !view.observed.is_empty() {
        ("all markers observed".to_string(), DARK)
    } else {
        ("no markers".to_string(), DARK)
    };
    head.draw(&Text::new(
        note,
        (14, 42),
        left_centre(text(15).color(&colour)),
    ))?;

    // Legend, laid out right to left on the first line.
    let font = left_centre(text(15));
    let y = 18;
    let mut x = w - 14;
    let items: [(&str, u8); 4] = [
        ("predicted marker", 3),
        ("observed marker", 2),
        ("joint", 1),
        ("bone", 0),
    ];
    for (label, kind) in items {
        let (tw, _) = head.estimate_text_size(label, &font)?;
        x -= tw as i32;
        head.draw(&Text::new(label, (x, y), font.clone()))?;
        x -= 8;
        let c = x - 12;
        match kind {
            0 => head.draw(&PathElement::new(
                vec![(c - 12, y), (c + 12, y)],
                DARK.stroke_width(2),
            ))?,
            1 => head.draw(&Circle::new((c, y), 3, BLACK.filled()))?,
            2 => head.draw(&Circle::new((c, y), 5, BLUE.filled()))?,
            _ => head.draw(&Rectangle::new(
                [(c - 5, y - 5), (c + 5, y + 5)],
                VERMILLION.stroke_width(2),
            ))?,
        }
        x -= 24 + 22;
    }
    head.draw(&PathElement::new(
        vec![(0, HEAD_H as i32 - 1), (w, HEAD_H as i32 - 1)],
        BLACK.mix(0.15),
    ))?;
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    panel: &DrawingArea<DB, Shift>,
    view: &HandView,
    projection: &Projection,
    centre: [f64; 3],
    half: f64,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let area = panel.titled(projection.name, text(17))?;
    let builder = || {
        let mut b = ChartBuilder::on(&area);
        b.margin(6)
            .margin_right(16)
            .x_label_area_size(44)
            .y_label_area_size(62);
        b
    };
    // Measure the plotting area first, then widen the longer axis so that a
    // millimetre is as many pixels horizontally as vertically.
    let (pw, ph) = builder()
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)?
        .plotting_area()
        .dim_in_pixel();
    let (pw, ph) = (f64::from(pw.max(1)), f64::from(ph.max(1)));
    let mm_per_px = 2.0 * half / pw.min(ph);
    let (cr, cu) = (centre[projection.right], centre[projection.up]);
    let (hr, hu) = (0.5 * pw * mm_per_px, 0.5 * ph * mm_per_px);
    let mut chart = builder().build_cartesian_2d(cr - hr..cr + hr, cu - hu..cu + hu)?;
    chart
        .configure_mesh()
        .x_desc(AXIS_NAMES[projection.right])
        .y_desc(AXIS_NAMES[projection.up])
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .label_style(text(13))
        .axis_desc_style(text(15))
        .bold_line_style(grid())
        .light_line_style(TRANSPARENT)
        .axis_style(DARK)
        .draw()?;

    let project = |p: &[f64; 3]| (p[projection.right], p[projection.up]);
    chart.draw_series(
        view.segments
            .iter()
            .filter(|(a, b)| finite(a) && finite(b))
            .map(|(a, b)| PathElement::new(vec![project(a), project(b)], DARK.stroke_width(2))),
    )?;
    chart.draw_series(
        view.observed
            .iter()
            .filter(|p| finite(p))
            .map(|p| Circle::new(project(p), 5, BLUE.mix(0.9).filled())),
    )?;
    let square = |c: (f64, f64)| {
        EmptyElement::at(c) + Rectangle::new([(-5, -5), (5, 5)], VERMILLION.stroke_width(2))
    };
    chart.draw_series(
        view.predicted
            .iter()
            .filter(|p| finite(p))
            .map(|p| square(project(p))),
    )?;
    // Joints last, so markers placed on them do not hide them.
    chart.draw_series(
        view.joints
            .iter()
            .filter(|p| finite(p))
            .map(|p| Circle::new(project(p), 3, BLACK.filled())),
    )?;
    if view.missing_labels.len() == view.predicted.len() {
        let font = text(12)
            .color(&VERMILLION)
            .pos(Pos::new(HPos::Left, VPos::Bottom));
        chart.draw_series(
            view.predicted
                .iter()
                .zip(&view.missing_labels)
                .filter(|(p, _)| finite(p))
                .map(|(p, name)| {
                    EmptyElement::at(project(p)) + Text::new(name.clone(), (7, -6), font.clone())
                }),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_of_nothing_is_a_default_box() {
        assert_eq!(bounding_cube(&HandView::default()), ([0.0; 3], 50.0));
    }

    #[test]
    fn cube_ignores_nan_and_covers_points() {
        let view = HandView {
            joints: vec![[0.0, 0.0, 0.0], [200.0, 100.0, 50.0], [f64::NAN, 1e9, 0.0]],
            ..HandView::default()
        };
        let (c, h) = bounding_cube(&view);
        assert_eq!(c, [100.0, 50.0, 25.0]);
        assert!(h >= 100.0);
    }
}
