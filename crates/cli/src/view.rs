//! `handpose view DIR` and `handpose track --view`: the interactive 3-D page of a tracked
//! recording (`view.html`, one self-contained file; see the `handpose-view` crate).

use std::path::{Path, PathBuf};

use anyhow::{Result, anyhow};
use clap::Args;
use handpose::io::IoError;
use handpose::io::tables::{JointTable, MarkerTable};
use handpose::kinematics::MarkerSet;
use handpose::markers::MarkerSequence;
use handpose::pipeline::{self, Report, Tracked};
use handpose_view::{Axis, EventKind, OtherPoints, ViewEvent, ViewInput};

use crate::ui::Ui;

/// The page's name in a tracked directory (`handpose view DIR`, `track --view`).
pub const VIEW_FILE: &str = "view.html";

/// `handpose view`'s arguments.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// The output directory of `handpose track` (joints.csv, markers.csv, report.json).
    #[arg(value_name = "DIR")]
    dir: PathBuf,
    /// The model tracked with (default: the `model` that DIR/report.json names).
    #[arg(long, value_name = "MODEL.json")]
    model: Option<PathBuf>,
    /// The marker file tracked, for its non-hand points (grey dots; default: the `input`
    /// that DIR/report.json names, when that file exists).
    #[arg(long, value_name = "MARKERS")]
    markers: Option<PathBuf>,
    /// Which axis points up (default: chosen from the data, z when unclear).
    #[arg(long, value_parser = ["x", "y", "z"], value_name = "AXIS")]
    up: Option<String>,
    /// The page to write (default: DIR/view.html).
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
}

fn read_table<T>(
    path: &Path,
    parse: fn(&[u8]) -> Result<T, handpose::io::ParseError>,
) -> Result<T> {
    let bytes = std::fs::read(path).map_err(|error| IoError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    Ok(parse(&bytes).map_err(|error| IoError::Parse {
        path: path.to_path_buf(),
        error,
    })?)
}

/// The columns of `seq` that are not hand markers, as grey points (`None` if there are none
/// or the frame counts differ).
fn other_points(seq: &MarkerSequence, hand: &[String], frames: usize) -> Option<OtherPoints> {
    let cols: Vec<usize> = (0..seq.marker_count())
        .filter(|&c| !hand.contains(&seq.names()[c]))
        .collect();
    if cols.is_empty() || seq.frame_count() != frames {
        return None;
    }
    Some(OtherPoints {
        names: cols.iter().map(|&c| seq.names()[c].clone()).collect(),
        frames: (0..frames)
            .map(|k| cols.iter().map(|&c| seq.frame(k)[c]).collect())
            .collect(),
    })
}

/// Events that `report.json` lists under `events` (`[{frame, end?, kind, marker?, note?}]`,
/// kind `reidentified`, `rejected`, `jumped` or `suspect`; disappearances and reappearances
/// come from markers.csv; kinds this viewer does not know are skipped, and a report without
/// a kind, e.g. one written before `rejected` and `jumped` existed, simply has none of it).
fn report_events(report: &serde_json::Value) -> Vec<ViewEvent> {
    let Some(list) = report.get("events").and_then(|e| e.as_array()) else {
        return Vec::new();
    };
    list.iter()
        .filter_map(|e| {
            let kind = EventKind::from_name(e.get("kind")?.as_str()?)?;
            if matches!(kind, EventKind::Disappeared | EventKind::Reappeared) {
                return None;
            }
            let text = |k: &str| e.get(k).and_then(|v| v.as_str()).map(str::to_string);
            Some(ViewEvent {
                frame: e.get("frame")?.as_u64()? as usize,
                end: e.get("end").and_then(|v| v.as_u64()).map(|v| v as usize),
                kind,
                marker: text("marker"),
                note: text("note"),
            })
        })
        .collect()
}

/// `handpose view`.
pub fn view(a: &ViewArgs, ui: &Ui) -> Result<()> {
    let dir = &a.dir;
    if !dir.is_dir() {
        return Err(anyhow!(
            "{}: not a directory (give the output directory of handpose track)",
            dir.display()
        ));
    }
    let joints = read_table(&dir.join("joints.csv"), JointTable::parse)?;
    let markers = read_table(&dir.join("markers.csv"), MarkerTable::parse)?;
    let report_path = dir.join("report.json");
    let report: serde_json::Value = match std::fs::read_to_string(&report_path) {
        Ok(text) => serde_json::from_str(&text)
            .map_err(|e| anyhow!("{}: not JSON: {e}", report_path.display()))?,
        Err(_) => serde_json::Value::Null,
    };
    let named = |key: &str| report.get(key).and_then(|v| v.as_str()).map(PathBuf::from);
    let model_path = a.model.clone().or_else(|| named("model")).ok_or_else(|| {
        anyhow!(
            "{}: report.json names no model; give --model MODEL.json (the model tracked with)",
            dir.display()
        )
    })?;
    let (model, model_set) = pipeline::load_model(&model_path).map_err(|e| {
        if e.path().is_some() {
            anyhow!(e)
        } else {
            anyhow!("{}: {e}", model_path.display())
        }
    })?;
    // The set tracked with: the model's calibrated one when it has markers.csv's markers,
    // else the set report.json names, else the shipped set that best matches the names.
    let set: Option<MarkerSet> = match model_set {
        Some(s) if s.markers.iter().map(|m| &m.name).eq(markers.names.iter()) => Some(s),
        _ => report
            .get("markerset")
            .and_then(|v| v.get("name").unwrap_or(v).as_str())
            .and_then(|n| pipeline::resolve_markerset(Some(n), &[]).ok())
            .filter(|s| pipeline::matching_markers(s, &markers.names) > 0)
            .or_else(|| pipeline::resolve_markerset(None, &markers.names).ok()),
    };
    // report.json's input as `track` was given it: relative to where it ran, or to DIR.
    let input = a.markers.clone().or_else(|| {
        named("input").map(|p| match p.is_file() || p.is_absolute() {
            true => p,
            false if dir.join(&p).is_file() => dir.join(p),
            false => p,
        })
    });
    let output = a.output.clone().unwrap_or_else(|| dir.join(VIEW_FILE));
    crate::cmd::not_stdout(&output, "-o")?;
    let (joints_path, markers_path) = (dir.join("joints.csv"), dir.join("markers.csv"));
    let mut read: Vec<&Path> = vec![&joints_path, &markers_path, &report_path, &model_path];
    read.extend(input.as_deref());
    crate::cmd::not_an_input(&output, &read)?;
    let others = match &input {
        Some(p) if a.markers.is_some() || p.is_file() => {
            let seq =
                pipeline::strip_prefixes(&pipeline::load_markers(p, None).map_err(|e| anyhow!(e))?);
            if a.markers.is_some() && seq.frame_count() != markers.frames.len() {
                return Err(anyhow!(
                    "{}: {} frames, but {} has {}: not the file tracked",
                    p.display(),
                    seq.frame_count(),
                    dir.join("markers.csv").display(),
                    markers.frames.len()
                ));
            }
            other_points(&seq, &markers.names, markers.frames.len())
        }
        _ => None,
    };
    let title = input
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_else(|| dir.display().to_string());
    let mut view = ViewInput::new(&title, &model, &joints, &markers)
        .with_events(report_events(&report))
        .with_up(a.up.as_deref().and_then(Axis::from_name));
    if let Some(s) = &set {
        view = view.with_markerset(s);
    }
    if let Some(o) = &others {
        view = view.with_others(o);
    }
    // Staged as every other output: the page's directory is created when missing.
    handpose::io::atomic::write_file_staged(&output, |p| handpose_view::write_html(p, &view))
        .map_err(|e| page_error(e, dir))?;
    say_written(ui, &output, markers.frames.len());
    Ok(())
}

/// A page error as one line naming a file: write errors name the page, data errors `dir`.
fn page_error(e: handpose_view::ViewError, dir: &Path) -> anyhow::Error {
    match e {
        handpose_view::ViewError::Io(e) => anyhow!(e),
        e => anyhow!("{}: {e}", dir.display()),
    }
}

fn say_written(ui: &Ui, path: &Path, frames: usize) {
    let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    ui.say(&format!(
        "{}: {frames} frames, {:.1} MB (open it in a browser)",
        path.display(),
        size as f64 / 1e6
    ));
}

/// `track --view`: writes `dir/view.html` of a run from memory (the tracker's own e(j);
/// the events of `report` as `view` reads them from report.json).
pub fn write_tracked(
    dir: &Path,
    tracked: &Tracked,
    seq: &MarkerSequence,
    report: &Report,
    ui: &Ui,
) -> Result<()> {
    let title = report
        .input
        .clone()
        .unwrap_or_else(|| dir.display().to_string());
    let events = serde_json::to_value(report)
        .map(|r| report_events(&r))
        .unwrap_or_default();
    let joints = pipeline::joint_table(tracked);
    let markers = pipeline::marker_table(tracked);
    let fit: Vec<Option<f64>> = tracked.estimates.iter().map(|e| e.fit_error).collect();
    let others = other_points(seq, &markers.names, markers.frames.len());
    let mut view = ViewInput::new(&title, tracked.hand.model(), &joints, &markers)
        .with_markerset(&tracked.markerset)
        .with_fit_error(&fit)
        .with_events(events);
    if let Some(o) = &others {
        view = view.with_others(o);
    }
    let path = dir.join(VIEW_FILE);
    handpose_view::write_html(&path, &view).map_err(|e| page_error(e, dir))?;
    say_written(ui, &path, markers.frames.len());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_reidentifications_rejections_jumps_and_suspect_intervals_from_report_json() {
        let report = serde_json::json!({ "events": [
            { "frame": 12, "kind": "reidentified", "marker": "index_tip", "note": "swap with middle_tip" },
            { "frame": 40, "end": 55, "kind": "suspect" },
            { "frame": 3, "kind": "disappeared", "marker": "index_tip" },
            { "frame": 7, "kind": "unknown" },
            { "kind": "suspect" },
            { "frame": 60, "kind": "rejected", "marker": "ring_tip" },
            { "frame": 61, "kind": "jumped", "marker": "middle_tip" },
        ]});
        let ev = report_events(&report);
        assert_eq!(ev.len(), 4, "{ev:?}");
        assert_eq!(
            (ev[2].frame, ev[2].kind, ev[2].marker.as_deref()),
            (60, EventKind::Rejected, Some("ring_tip"))
        );
        assert_eq!(
            (ev[3].frame, ev[3].kind, ev[3].marker.as_deref()),
            (61, EventKind::Jumped, Some("middle_tip"))
        );
        assert_eq!((ev[0].frame, ev[0].kind), (12, EventKind::Reidentified));
        assert_eq!(ev[0].marker.as_deref(), Some("index_tip"));
        assert_eq!(
            (ev[1].frame, ev[1].end, ev[1].kind),
            (40, Some(55), EventKind::Suspect)
        );
        assert!(report_events(&serde_json::json!({ "frames": 3 })).is_empty());
    }
}
