//! `handpose inspect`: a marker file's frames, markers and gaps, as text or JSON.

use std::path::Path;

use anyhow::Result;
use handpose::markers::LengthUnit;
use handpose::pipeline::{self};
use serde::Serialize;

use crate::ui::out;

use super::load;

#[derive(Serialize)]
struct InspectJson {
    rate_hz: f64,
    frames: usize,
    units: &'static str,
    first_frame_in_file: u64,
    markers: Vec<MarkerGaps>,
}

#[derive(Serialize)]
struct MarkerGaps {
    name: String,
    missing_frames: usize,
    gaps: usize,
    longest_gap: usize,
}

/// `handpose inspect`.
pub fn inspect(input: &Path, json: bool, units: Option<LengthUnit>) -> Result<()> {
    let seq = load(input, units)?;
    let markers: Vec<MarkerGaps> = seq
        .names()
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let g = seq.gap_stats(i);
            MarkerGaps {
                name: name.clone(),
                missing_frames: g.missing_frames,
                gaps: g.gaps,
                longest_gap: g.longest_gap,
            }
        })
        .collect();
    let info = InspectJson {
        rate_hz: seq.rate_hz(),
        frames: seq.frame_count(),
        units: "mm",
        first_frame_in_file: seq.first_frame_in_file(),
        markers,
    };
    if json {
        out(&format!("{}\n", serde_json::to_string_pretty(&info)?));
        return Ok(());
    }
    let mut text = String::new();
    let mut line = |l: String| {
        text.push_str(&l);
        text.push('\n');
    };
    let duration = seq.frame_count() as f64 / seq.rate_hz();
    line(format!("file:                {}", input.display()));
    line(format!("rate_hz:             {}", info.rate_hz));
    line(format!(
        "frames:              {} ({duration:.3} s)",
        info.frames
    ));
    line("units:               mm".to_string());
    line(format!("first_frame_in_file: {}", info.first_frame_in_file));
    match pipeline::resolve_markerset(None, seq.names()) {
        Ok(s) => line(format!(
            "marker set:          {} ({} of its {} markers present)",
            s.name,
            pipeline::matching_markers(&s, seq.names()),
            s.markers.len()
        )),
        // Two labels that differ only by case: every other command stops with this.
        Err(e @ pipeline::PipelineError::LabelCase { .. }) => {
            line(format!("marker set:          none: {e}"));
        }
        Err(_) => line("marker set:          none of the shipped sets matches".to_string()),
    }
    let complete = seq
        .frames()
        .filter(|f| f.iter().all(Option::is_some))
        .count();
    line(format!(
        "markers:             {} ({} frames with every marker)",
        info.markers.len(),
        complete
    ));
    let width = info
        .markers
        .iter()
        .map(|m| m.name.len())
        .max()
        .unwrap_or(4)
        .max(6);
    line(format!(
        "  {:<width$}  {:>14}  {:>5}  {:>11}",
        "marker", "missing_frames", "gaps", "longest_gap"
    ));
    for m in &info.markers {
        line(format!(
            "  {:<width$}  {:>14}  {:>5}  {:>11}",
            m.name, m.missing_frames, m.gaps, m.longest_gap
        ));
    }
    out(&text);
    Ok(())
}
