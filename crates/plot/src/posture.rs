//! Hand postures as three orthographic views per frame.

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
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
    /// The data's vertical axis: 0 = x, 1 = y (OpenSim, the default), 2 = z (QTM, Vicon).
    /// The views are named and laid out from it.
    pub up_axis: Option<usize>,
}

/// Draws each [`HandView`] as a row of three orthographic views into `path`
/// (`.png` or `.svg`, 1200 × 400·rows px).
///
/// With the y axis up ([`HandView::up_axis`]), the views are front (x horizontal,
/// y vertical), side (z horizontal, y vertical, so it shares the front view's
/// vertical axis) and top (x horizontal, z vertical); with z up, front (x–z),
/// side (y–z) and top (x–y). Within a row all three views share one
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
    name: String,
    right: usize,
    up: usize,
}

const AXIS_NAMES: [&str; 3] = ["x (mm)", "y (mm)", "z (mm)"];
const AXES: [&str; 3] = ["x", "y", "z"];

/// Front, side and top views for data whose vertical axis is `up` (0, 1 or 2; other
/// values mean y): front (first horizontal axis, up), side (second horizontal axis, up),
/// top (first horizontal, second horizontal).
fn projections(up: usize) -> [Projection; 3] {
    let up = if up > 2 { 1 } else { up };
    let mut horizontal = (0..3).filter(|&a| a != up);
    let h1 = horizontal.next().unwrap_or(0);
    let h2 = horizontal.next().unwrap_or(2);
    let p = |kind: &str, right: usize, up: usize| Projection {
        name: format!("{kind} view ({}–{})", AXES[right], AXES[up]),
        right,
        up,
    };
    [p("front", h1, up), p("side", h2, up), p("top", h1, h2)]
}

/// Pixel offsets (from each anchor) for labels of `widths` × `height` px placed up and to
/// the right of their anchors, moved down in steps of `height` until no two overlap.
fn spread_labels(anchors: &[(i32, i32)], widths: &[i32], height: i32) -> Vec<(i32, i32)> {
    let mut placed: Vec<(i32, i32, i32)> = Vec::new(); // x, y (top), width
    let mut order: Vec<usize> = (0..anchors.len()).collect();
    order.sort_by_key(|&i| (anchors[i].1, anchors[i].0));
    let mut out = vec![(7, -6); anchors.len()];
    for i in order {
        let (ax, ay) = anchors[i];
        let w = widths.get(i).copied().unwrap_or(0);
        let mut dy = -6;
        for _ in 0..anchors.len() + 1 {
            let (x, y) = (ax + 7, ay + dy - height);
            let clash = placed.iter().any(|&(px, py, pw)| {
                x < px + pw && px < x + w && y < py + height && py < y + height
            });
            if !clash {
                break;
            }
            dy += height;
        }
        placed.push((ax + 7, ay + dy - height, w));
        out[i] = (7, dy);
    }
    out
}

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
    for (panel, projection) in panels.iter().zip(&projections(view.up_axis.unwrap_or(1))) {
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
    let area = panel.titled(&projection.name, text(17))?;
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
    draw_missing_labels(&area, &mut chart, view, projection)
}

/// The names of the predicted markers beside their squares, when the view has one per
/// square; labels of nearby squares are moved apart (issue #9: they overlapped).
fn draw_missing_labels<'a, DB: DrawingBackend + 'a>(
    area: &DrawingArea<DB, Shift>,
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    view: &HandView,
    projection: &Projection,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let project = |p: &[f64; 3]| (p[projection.right], p[projection.up]);
    if view.missing_labels.len() == view.predicted.len() {
        let font = text(12)
            .color(&VERMILLION)
            .pos(Pos::new(HPos::Left, VPos::Bottom));
        let shown: Vec<(&[f64; 3], &String)> = view
            .predicted
            .iter()
            .zip(&view.missing_labels)
            .filter(|(p, _)| finite(p))
            .collect();
        let anchors: Vec<(i32, i32)> = shown
            .iter()
            .map(|(p, _)| chart.backend_coord(&project(p)))
            .collect();
        let widths: Vec<i32> = shown
            .iter()
            .map(|(_, n)| {
                area.estimate_text_size(n, &font)
                    .map(|(w, _)| w as i32)
                    .unwrap_or(7 * n.len() as i32)
            })
            .collect();
        let offsets = spread_labels(&anchors, &widths, 14);
        chart.draw_series(shown.iter().zip(offsets).map(|((p, name), off)| {
            EmptyElement::at(project(p)) + Text::new((*name).clone(), off, font.clone())
        }))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn views_follow_the_up_axis() {
        let names = |up| projections(up).map(|p| p.name);
        assert_eq!(
            names(1),
            ["front view (x–y)", "side view (z–y)", "top view (x–z)"]
        );
        assert_eq!(
            names(2),
            ["front view (x–z)", "side view (y–z)", "top view (x–y)"]
        );
    }

    #[test]
    fn labels_of_close_markers_do_not_overlap() {
        let anchors = [(100, 100), (102, 101), (300, 100), (101, 99)];
        let widths = [60, 60, 60, 60];
        let off = spread_labels(&anchors, &widths, 14);
        let boxes: Vec<(i32, i32)> = anchors
            .iter()
            .zip(&off)
            .map(|(a, o)| (a.0 + o.0, a.1 + o.1 - 14))
            .collect();
        for i in 0..4 {
            for j in 0..i {
                let (a, b) = (boxes[i], boxes[j]);
                let overlap = a.0 < b.0 + 60 && b.0 < a.0 + 60 && a.1 < b.1 + 14 && b.1 < a.1 + 14;
                assert!(!overlap, "labels {i} and {j} overlap: {boxes:?}");
            }
        }
        // A label far from the others stays where it was.
        assert_eq!(off[2], (7, -6));
    }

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
