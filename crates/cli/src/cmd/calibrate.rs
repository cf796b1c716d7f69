//! `handpose calibrate`: a subject's scales from a grasping sequence, over a frame range.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use handpose::kinematics::{Digit, HandModel};
use handpose::markers::{LengthUnit, MarkerSequence};
use handpose::pipeline::{self, PipelineError};
use handpose::tracking::TrackerParams;

use crate::CalibrateArgs;
use crate::ui::{Ui, usage};

use super::{at, load, not_an_input, not_stdout};

fn prepared(path: &Path, units: Option<LengthUnit>) -> Result<MarkerSequence> {
    Ok(pipeline::strip_prefixes(&load(path, units)?))
}

/// Parses a frame range `A..B` (0-based, `B` exclusive; either end may be left out).
fn parse_frame_range(text: &str) -> Result<(Option<usize>, Option<usize>), String> {
    let (a, b) = text
        .split_once("..")
        .ok_or_else(|| format!("expected A..B (0-based, B exclusive), got {text:?}"))?;
    let num = |s: &str| -> Result<Option<usize>, String> {
        let s = s.trim();
        if s.is_empty() {
            Ok(None)
        } else {
            s.parse()
                .map(Some)
                .map_err(|_| format!("expected a frame number, got {s:?}"))
        }
    };
    let (a, b) = (num(a)?, num(b)?);
    if let (Some(a), Some(b)) = (a, b)
        && a >= b
    {
        return Err(format!("empty frame range {a}..{b}"));
    }
    Ok((a, b))
}

/// The frames `range` of `seq` (`None` ends: the sequence's own ends).
fn select_frames(
    seq: &MarkerSequence,
    range: (Option<usize>, Option<usize>),
) -> Result<MarkerSequence, PipelineError> {
    let r: std::ops::Range<usize> = range.0.unwrap_or(0)..range.1.unwrap_or(seq.frame_count());
    Ok(seq.slice(r)?)
}

/// `handpose calibrate`.
pub fn calibrate(a: &CalibrateArgs, ui: &Ui) -> Result<()> {
    let range = match &a.frames {
        Some(r) => Some(parse_frame_range(r).map_err(|e| usage(format!("--frames: {e}")))?),
        None => None,
    };
    not_stdout(&a.output, "-o")?;
    not_an_input(&a.output, &[&a.input])?;
    let seq = prepared(&a.input, a.read.unit())?;
    let set = pipeline::resolve_markerset(a.markerset.as_deref(), seq.names())
        .map_err(|e| at(&a.input, e))?;
    let seq = match range {
        Some(r) => select_frames(&seq, r).map_err(|e| at(&a.input, e))?,
        None => seq,
    };
    if let Some(w) = pipeline::hand_warning(
        &seq,
        &HandModel::average(a.hand.side()),
        &set,
        &TrackerParams::default(),
    ) {
        crate::ui::warn(&format!("{}: {w}", a.input.display()));
    }
    let spinner = ui.spinner("calibrating");
    spinner.set_message(format!(
        "{} frames, marker set {}",
        seq.frame_count(),
        set.name
    ));
    let t = Instant::now();
    let cal = pipeline::calibrate(&seq, &set, a.hand.side(), a.seed);
    spinner.finish_and_clear();
    let cal = cal.map_err(|e| at(&a.input, e))?;
    let elapsed = t.elapsed().as_secs_f64();
    let written =
        pipeline::write_calibration(&a.output, &cal, None).map_err(|e| at(&a.output, e))?;
    ui.say(&format!(
        "{}: calibrated on {} frames of {} (marker set {}) in {elapsed:.2} s",
        a.output.display(),
        seq.frame_count(),
        a.input.display(),
        set.name
    ));
    for d in Digit::ALL {
        let c = cal.digits.get(d);
        let verdict = match &c.verdict {
            // The digit was fit; say which of its two segments the data determined.
            handpose::calibration::Verdict::Determined => {
                match (c.segments[0].determined, c.segments[1].determined) {
                    (true, true) => "determined".to_string(),
                    (false, true) => "segment 2 determined, segment 1 from prior".to_string(),
                    (true, false) => "segment 1 determined, segment 2 from prior".to_string(),
                    (false, false) => "fitted, both segments from prior".to_string(),
                }
            }
            handpose::calibration::Verdict::Undetermined(reason) => {
                crate::ui::warn(&format!(
                    "{}: the {} is not determined by the data ({reason}): MODEL.json keeps the start model's scales for it",
                    a.input.display(),
                    d.name()
                ));
                format!("undetermined ({reason})")
            }
        };
        let (s1, s2) = cal.model.scale(d);
        let (l1, l2) = cal.model.segment_lengths_mm(d);
        ui.say(&format!(
            "  {:<6} s1 {s1:.3} s2 {s2:.3}  segments {l1:.1} / {l2:.1} mm  frames {:>5}  cost {:.4}  {verdict}",
            d.name(),
            c.frames_used,
            c.cost.total
        ));
        ui.say(&format!(
            "         segment 1: {}; segment 2: {}",
            c.segments[0].describe(),
            c.segments[1].describe()
        ));
        if let Some(slide) = &c.slide {
            ui.say(&format!("         base slide: {}", slide.describe()));
        }
        for line in c.range.iter().flat_map(|r| r.describe()) {
            ui.say(&format!("         range of motion: {line}"));
        }
        if let Some(z) = cal.zero(d) {
            ui.say(&format!(
                "         abduction zero: {} ({})",
                if z.anatomical {
                    "anatomical"
                } else {
                    "open hand"
                },
                z.reason
            ));
        }
    }
    let _ = written;
    for f in pipeline::calibration_plot_paths(&a.output) {
        ui.say(&format!("  plot: {}", f.display()));
    }
    Ok(())
}
