//! The analysis in a few calls: what `handpose calibrate` and `handpose track` do.
//!
//! 1. [`load_markers`] reads a marker file (any format of [`io`](crate::io)) in mm;
//!    [`strip_prefixes`] turns Vicon-style `Subject:NAME` labels into `NAME` (and `INDEX_TIP`
//!    into the shipped sets' `index_tip`);
//!    [`resolve_markerset`] picks the marker set (a shipped name, a RON/JSON file, or the
//!    shipped set that best matches the labels).
//! 2. [`calibrate`] scales the average hand to the subject on a grasping sequence;
//!    [`write_calibration`] writes `MODEL.json` and its picture.
//! 3. [`track`] runs the [`Tracker`](handpose_tracking::Tracker) over every frame, labeled or — with
//!    [`TrackOptions::unlabeled`] — as anonymous point sets after the first frame (every
//!    column of the file, hand or not, is a point: identification must find the hand's).
//! 4. [`report`] summarises a run (fit error, marker counts, identification, residuals);
//!    [`write_outputs`] writes `joints.csv`, `markers.csv`, `report.json`, `pose.bvh` and the
//!    plots into a directory, whole or not at all.
//!
//! This module only orchestrates: file formats and schemas (`report.json`, `MODEL.json`,
//! marker-set files, staged writes) are [`handpose_io`]'s, the ghost columns of a synthetic
//! file are [`handpose_synth`]'s. Its submodules each do one job: `markerset` (which set a
//! run uses), `track` (the run itself), `report` (what a run did), `outputs` (the files of a run), `model_file`
//! (`MODEL.json`), `plots` (the pictures).
//!
//! Functions that take a sequence rather than a path return errors without a path; the
//! caller knows which file it was ([`PipelineError::path`] says whether one is included).

use std::path::{Path, PathBuf};

use handpose_calibration::{Calibration, CalibrationConfig, CalibrationError, CalibrationParams};
use handpose_io::{IoError, LengthUnit, ReadOptions};
use handpose_kinematics::{BuiltinMarkerSet, HandModel, KinematicsError, MarkerSet, Side};
use handpose_markers::{MarkerSequence, SequenceError};
use handpose_tracking::TrackingError;

mod markerset;
mod model_file;
mod outputs;
mod plots;
mod report;
mod rows;
mod stream;
mod track;
mod units;

pub use handpose_io::markerset::base_label;
pub use handpose_io::report_json::{
    FitErrorReport, Identification, MarkerReport, MarkerSetChoice, Placement, Report, ReportEvent,
    Stat, Timings, WristCounts,
};
pub use markerset::{
    ChosenSet, absent_markers_warning, choose_track_markerset, label_case_clash, matching_markers,
    resolve_markerset, set_spelling, spelled, strip_prefixes, without_prefixes,
};
pub use model_file::{
    calibration_plot_paths, calibration_section, segment_length_errors, write_calibration,
    write_calibration_files,
};
pub use outputs::{
    TRACK_FILES, TrackOutputs, filled_name, filled_sequence, joint_table, marker_table, mot_table,
    posture_frames, write_outputs, write_track_files, write_track_outputs,
    write_track_outputs_staged, write_track_outputs_with,
};
pub use plots::{calibration_plot, fit_error_plot, posture_views};
pub use report::{
    CHIRALITY_FRAMES, chirality_warning, chirality_warning_compiled, hand_warning,
    hand_warning_compiled, report,
};
pub use rows::{FilledInput, InputFile, RenderedRows, RowSink, render_while};
pub use stream::{FrameStream, STREAM_LINES};
pub use track::{TrackOptions, Tracked, track, track_compiled, track_stream, up_axis_of};
pub use units::{palm_size_ratio, units_warning};

/// Everything the pipeline can refuse. Messages are one line, lowercase, and say what was
/// wrong; [`PipelineError::path`] tells whether the message already names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// Reading or writing a file (the message starts with the path).
    #[error("{0}")]
    Io(#[from] IoError),
    /// A file that is readable but wrong for its purpose (the message starts with the path).
    #[error("{}: {what}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What was wrong.
        what: String,
    },
    /// `--markerset` names neither a shipped set nor a readable marker-set file.
    #[error(
        "{spec}: not a shipped marker set ({}) nor a readable marker-set file ({why})",
        BuiltinMarkerSet::names_list()
    )]
    MarkerSet {
        /// The name or path given.
        spec: String,
        /// Why the file could not be used.
        why: String,
    },
    /// No shipped marker set has a name in common with the file's labels.
    #[error("{}", no_marker_set(labels))]
    NoMarkerSet {
        /// The labels (shortened; empty when the file has none).
        labels: String,
    },
    /// Two labels of the file differ only by case.
    #[error(
        "labels {} and {} differ only by case (marker names are matched ignoring case): rename one",
        labels[0], labels[1]
    )]
    LabelCase {
        /// The two labels, in the file's order.
        labels: [String; 2],
    },
    /// The sequence has no frames.
    #[error("the sequence has no frames")]
    Empty,
    /// A frame range outside the sequence.
    #[error("{0}")]
    Sequence(#[from] SequenceError),
    /// The model or a marker set is invalid.
    #[error("{0}")]
    Kinematics(#[from] KinematicsError),
    /// Calibration refused its input.
    #[error("calibration: {0}")]
    Calibration(#[from] CalibrationError),
    /// Tracking refused its input.
    #[error("tracking: {0}")]
    Tracking(#[from] TrackingError),
    /// Offline filling (`track --offline`) refused its input or options.
    #[error("offline filling: {0}")]
    Fill(#[from] handpose_fill::FillError),
    /// A plot could not be drawn (the message starts with the path).
    #[error("{path}: {0}", path = .0.path().display())]
    Plot(#[from] handpose_plot::PlotError),
}

impl PipelineError {
    /// The file the message names, if it names one.
    pub fn path(&self) -> Option<&Path> {
        match self {
            PipelineError::Io(e) => Some(e.path()),
            PipelineError::File { path, .. } => Some(path),
            PipelineError::Plot(e) => Some(e.path()),
            _ => None,
        }
    }
}

/// [`PipelineError::NoMarkerSet`]'s message: the labels, or that there are none.
fn no_marker_set(labels: &str) -> String {
    let sets = BuiltinMarkerSet::names_list();
    if labels.is_empty() {
        format!(
            "the file has no marker labels to match a shipped marker set ({sets}) against; give --markerset"
        )
    } else {
        format!(
            "no marker of a shipped marker set ({sets}) among the labels {labels}; give --markerset"
        )
    }
}

/// Reads a marker file (format from the extension) in mm; `units` overrides the file's unit.
pub fn load_markers(
    path: &Path,
    units: Option<LengthUnit>,
) -> Result<MarkerSequence, PipelineError> {
    Ok(handpose_io::read_markers_with(
        path,
        &ReadOptions { units },
    )?)
}

/// [`load_marker_file`], handing the frames over as they are read
/// ([`handpose_io::read_marker_file_streamed`]: `on_head` first, then `on_rows` with the
/// next frames' samples, about [`STREAM_LINES`] lines at a time).
pub fn load_marker_file_streamed(
    path: &Path,
    units: Option<LengthUnit>,
    on_head: impl FnOnce(handpose_io::StreamHead),
    on_rows: impl FnMut(&[handpose_markers::Sample]),
) -> Result<handpose_io::MarkerFile, PipelineError> {
    Ok(handpose_io::read_marker_file_streamed(
        path,
        &ReadOptions { units },
        STREAM_LINES,
        on_head,
        on_rows,
    )?)
}

/// Reads a marker file with its header metadata (to write the same format back) and the
/// reader's warnings (e.g. a truncated C3D: frames present of frames declared).
pub fn load_marker_file(
    path: &Path,
    units: Option<LengthUnit>,
) -> Result<handpose_io::MarkerFile, PipelineError> {
    Ok(handpose_io::read_marker_file(path, &ReadOptions { units })?)
}

/// Reads a `MODEL.json` (as `calibrate` or `synth --truth` writes it): the model and, when
/// present, the calibrated marker set (its names spelled as labels are: [`spelled`]).
pub fn load_model(path: &Path) -> Result<(HandModel, Option<MarkerSet>), PipelineError> {
    let f = read_model_file(path)?;
    Ok((f.model, f.markerset))
}

/// Reads a whole `MODEL.json` as every command reads it: the model, the calibrated marker
/// set (its names spelled as labels are: [`spelled`]) and the free-form `calibration`
/// section ([`load_model`] without the section; Python's `Model.load`).
pub fn read_model_file(path: &Path) -> Result<handpose_io::model_json::ModelFile, IoError> {
    let mut f = handpose_io::model_json::read_model(path)?;
    f.markerset = f.markerset.map(markerset::spelled);
    Ok(f)
}

/// Calibrates the average hand of `side` to `seq` with the default parameters and `seed`.
pub fn calibrate(
    seq: &MarkerSequence,
    set: &MarkerSet,
    side: Side,
    seed: u64,
) -> Result<Calibration, PipelineError> {
    let config = CalibrationParams {
        seed,
        ..CalibrationParams::default()
    }
    .validate()?;
    calibrate_with(seq, &HandModel::average(side), set, &config)
}

/// Calibrates `start` to `seq` with an explicit checked configuration.
pub fn calibrate_with(
    seq: &MarkerSequence,
    start: &HandModel,
    set: &MarkerSet,
    config: &CalibrationConfig,
) -> Result<Calibration, PipelineError> {
    if seq.frame_count() == 0 {
        return Err(PipelineError::Empty);
    }
    Ok(handpose_calibration::calibrate(seq, start, set, config)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_label_list_reads_as_none() {
        let e = PipelineError::NoMarkerSet {
            labels: String::new(),
        };
        assert_eq!(
            e.to_string(),
            "the file has no marker labels to match a shipped marker set (lien7, dorsum3-tips, glove13) against; give --markerset"
        );
        let e = resolve_markerset(None, &[]).unwrap_err();
        assert!(!e.to_string().contains("labels ;"), "{e}");
        assert_eq!(handpose_markers::summarize_names(&[]), "none");
        let e = resolve_markerset(None, &["x".to_string()]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "no marker of a shipped marker set (lien7, dorsum3-tips, glove13) among the labels x; give --markerset"
        );
    }
}
