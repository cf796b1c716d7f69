//! `report.json`: the summary of one tracking run, as `handpose track` writes it
//! (`docs/cli.md` describes every field).
//!
//! These are the file's schema types: the facade's `pipeline::report` fills them from a
//! run, and a change to the tracker's types does not change the file. [`write`] writes one
//! (pretty, final newline, whole or not at all).

use std::path::Path;

use handpose_kinematics::{IkMode, Side};
use serde::{Serialize, Serializer};

use crate::atomic::write_atomically;
use crate::error::IoError;

/// Where the marker positions on the hand come from in a run of `track`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Placement {
    /// The placement stored in MODEL.json by `calibrate` (the subject's own).
    Calibrated,
    /// The shipped set's default placement on the average hand.
    Default,
    /// A marker-set file given with `--markerset FILE`.
    File,
}

/// One entry of `report.json`'s `events`: `{frame, end?, kind, marker}`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ReportEvent {
    /// First frame (0-based).
    pub frame: usize,
    /// Last frame of an interval (suspect), absent for a single-frame event.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub end: Option<usize>,
    /// `reidentified`, `suspect` or `rejected` (a labeled sample not fitted as a glitch).
    pub kind: &'static str,
    /// The marker's name.
    pub marker: String,
}

/// The marker set a run used, as `report.json` records it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct MarkerSetChoice {
    /// The set's name.
    pub name: String,
    /// Where its placement came from.
    pub placement: Placement,
}

/// Mean and largest value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stat {
    /// Mean (`null` in JSON when there is no value).
    pub mean: f64,
    /// Largest value.
    pub max: f64,
    /// Number of values.
    pub count: usize,
}

impl Stat {
    /// The mean, largest value and count of `values` (`NaN` mean and max when empty).
    pub fn of(values: impl Iterator<Item = f64>) -> Stat {
        let (mut sum, mut max, mut count) = (0.0, f64::NAN, 0usize);
        for v in values {
            sum += v;
            max = if max.is_nan() { v } else { max.max(v) };
            count += 1;
        }
        Stat {
            mean: if count > 0 {
                sum / count as f64
            } else {
                f64::NAN
            },
            max,
            count,
        }
    }
}

/// Per-marker summary of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MarkerReport {
    /// Marker name.
    pub name: String,
    /// Frames observed.
    pub observed: usize,
    /// Frames predicted.
    pub predicted: usize,
    /// Frames missing.
    pub missing: usize,
    /// Distance of the observed position from the fitted model's marker, mm.
    pub residual_mm: Stat,
}

/// Identification summary of an unlabeled run, checked against the file's labels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Identification {
    /// Hand-marker samples the file labels in the frames after the first.
    pub labeled_samples: usize,
    /// Of those, identified as the marker of the same label.
    pub correct: usize,
    /// Points identified as a marker the file labels differently (or as a non-hand column).
    pub wrong: usize,
    /// Labeled hand-marker samples the tracker did not identify.
    pub missed: usize,
    /// Points of columns that are not hand markers, and of those the ones rejected.
    pub other_points: usize,
    /// Non-hand points rejected (given to no marker).
    pub other_rejected: usize,
    /// `correct / labeled_samples`.
    pub accuracy: f64,
}

/// Wrist sources: frames per wrist source of the tracker.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct WristCounts {
    /// Rigid fit to three or more palm markers.
    pub rigid: usize,
    /// Two palm markers and the middle tip, closed form.
    pub two_marker_plane: usize,
    /// Two palm markers, modGA.
    pub genetic: usize,
    /// Predicted from previous frames.
    pub predicted: usize,
}

/// Timings of a run, s.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Timings {
    /// Reading the input.
    pub read_s: Option<f64>,
    /// Calibrating (demo).
    pub calibrate_s: Option<f64>,
    /// Tracking every frame.
    pub track_s: f64,
    /// Tracking time per frame, µs.
    pub per_frame_us: f64,
    /// Writing the outputs.
    pub write_s: Option<f64>,
}

/// Fit-error summary: `mean` and `max` of the paper's `e(j)` over the frames that have it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FitErrorReport {
    /// Mean over frames.
    pub mean: f64,
    /// Largest.
    pub max: f64,
    /// Median.
    pub median: f64,
    /// Frames with a value (a tip observed).
    pub frames: usize,
}

/// `report.json`'s `hand`: [`Side::name`], so the file does not follow kinematics' names.
fn side_name<S: Serializer>(side: &Side, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(side.name())
}

/// `report.json`'s `mode`: [`IkMode::name`].
fn mode_name<S: Serializer>(mode: &IkMode, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(mode.name())
}

/// `report.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// The input file (set by the caller).
    pub input: Option<String>,
    /// The model file tracked with (set by the caller); `handpose view DIR` reads it.
    pub model: Option<String>,
    /// The marker set: its name and where its placement came from (set by the caller;
    /// the facade's `report` says `default`).
    pub markerset: MarkerSetChoice,
    /// Warnings about the inputs (printed on stderr too).
    pub warnings: Vec<String>,
    /// The hand, `right` or `left` in the file.
    #[serde(serialize_with = "side_name")]
    pub hand: Side,
    /// The IK mode, `exact` or `paper` in the file.
    #[serde(serialize_with = "mode_name")]
    pub mode: IkMode,
    /// Whether the run was unlabeled.
    pub unlabeled: bool,
    /// Frames tracked.
    pub frames: usize,
    /// Rate, Hz.
    pub rate_hz: f64,
    /// The paper's fit error e(j) = Σ d_i / Σ L_i.
    pub fit_error: FitErrorReport,
    /// Marker-frames observed.
    pub observed: usize,
    /// Marker-frames predicted.
    pub predicted: usize,
    /// Marker-frames missing.
    pub missing: usize,
    /// Points given to no marker.
    pub ghosts_rejected: usize,
    /// Markers re-identified after a gap.
    pub reappeared: usize,
    /// Markers lost.
    pub disappeared: usize,
    /// Points re-identified by the check of the labels against the model (unlabeled).
    pub reidentified: usize,
    /// Labeled samples rejected as glitches (not fitted; events of kind `rejected`).
    pub rejected: usize,
    /// Re-identifications, suspect intervals (an observed tip far from its fit) and
    /// rejected glitches, in frame order; what `handpose view` marks on its timeline.
    pub events: Vec<ReportEvent>,
    /// Unlabeled mode: identification checked against the file's labels.
    pub identification: Option<Identification>,
    /// Frames per wrist source.
    pub wrist: WristCounts,
    /// Per marker.
    pub markers: Vec<MarkerReport>,
    /// Timings.
    pub timings: Timings,
    /// `null`: the causal estimate (each frame from the frames up to it); else the offline
    /// one of `track --offline` (gaps filled from both sides, optional smoothing).
    pub offline: Option<OfflineEstimate>,
}

/// `report.json`'s `offline`: how `track --offline` made the joints.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OfflineEstimate {
    /// Always `"offline"`: the gaps were filled from both sides before tracking.
    pub estimate: &'static str,
    /// Gaps filled.
    pub gaps_filled: usize,
    /// Samples filled.
    pub samples_filled: usize,
    /// Gaps left missing (longer than the maximum, or nothing to fill them from).
    pub gaps_left: usize,
    /// Observed samples fitted where the offline reading moved them (each an `events` entry
    /// of kind `corrected`; observed in `markers.csv`, at the recorded position, and
    /// counted in `observed`).
    pub samples_corrected: usize,
    /// The cut-off of the zero-phase low-pass of the joint angles, Hz (`null`: none).
    pub smooth_hz: Option<f64>,
    /// The longest gap filled, s (`--max-gap-s`; a longer one is among `gaps_left`).
    pub max_gap_s: f64,
}

/// Writes `value` as pretty JSON with a final newline, whole or not at all.
pub fn write<T: Serialize>(path: &Path, value: &T) -> Result<(), IoError> {
    let mut text = serde_json::to_string_pretty(value).map_err(|e| IoError::Io {
        path: path.to_path_buf(),
        error: std::io::Error::other(format!("cannot serialise: {e}")),
    })?;
    text.push('\n');
    write_atomically(path, |w| w.write_all(text.as_bytes()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stat_of_nothing_is_nan_and_of_values_is_mean_and_max() {
        let s = Stat::of(std::iter::empty());
        assert!(s.mean.is_nan() && s.max.is_nan());
        assert_eq!(s.count, 0);
        let s = Stat::of([1.0, 4.0, 1.0].into_iter());
        assert_eq!((s.mean, s.max, s.count), (2.0, 4.0, 3));
    }

    #[test]
    fn hand_and_mode_are_written_by_name() {
        let text = |f: &dyn Fn(&mut serde_json::Serializer<&mut Vec<u8>>)| {
            let mut buf = Vec::new();
            f(&mut serde_json::Serializer::new(&mut buf));
            String::from_utf8(buf).unwrap()
        };
        assert_eq!(text(&|s| side_name(&Side::Left, s).unwrap()), r#""left""#);
        assert_eq!(text(&|s| side_name(&Side::Right, s).unwrap()), r#""right""#);
        assert_eq!(
            text(&|s| mode_name(&IkMode::Paper, s).unwrap()),
            r#""paper""#
        );
        assert_eq!(
            text(&|s| mode_name(&IkMode::Exact, s).unwrap()),
            r#""exact""#
        );
    }

    #[test]
    fn events_and_placement_serialise_as_the_file_says() {
        let e = ReportEvent {
            frame: 3,
            end: None,
            kind: "reidentified",
            marker: "a".into(),
        };
        assert_eq!(
            serde_json::to_string(&e).unwrap(),
            r#"{"frame":3,"kind":"reidentified","marker":"a"}"#
        );
        let c = MarkerSetChoice {
            name: "lien7".into(),
            placement: Placement::Calibrated,
        };
        assert_eq!(
            serde_json::to_string(&c).unwrap(),
            r#"{"name":"lien7","placement":"calibrated"}"#
        );
    }
}
