//! The analysis in a few calls: what `handpose calibrate` and `handpose track` do.
//!
//! 1. [`load_markers`] reads a marker file (any format of [`io`](crate::io)) in mm;
//!    [`strip_prefixes`] turns Vicon-style `Subject:NAME` labels into `NAME`;
//!    [`resolve_markerset`] picks the marker set (a shipped name, a RON/JSON file, or the
//!    shipped set that best matches the labels).
//! 2. [`calibrate`] scales the average hand to the subject on a grasping sequence;
//!    [`write_calibration`] writes `MODEL.json` and its picture.
//! 3. [`track`] runs the [`Tracker`] over every frame, labeled or — with
//!    [`TrackOptions::unlabeled`] — as anonymous point sets after the first frame (every
//!    column of the file, hand or not, is a point: identification must find the hand's).
//! 4. [`report`] summarises a run (fit error, marker counts, identification, residuals);
//!    [`write_outputs`] writes `joints.csv`, `markers.csv`, `report.json`, `pose.bvh` and the
//!    plots into a directory, whole or not at all.
//!
//! This module only orchestrates: file formats and schemas (`report.json`, `MODEL.json`,
//! marker-set files, staged writes) are [`handpose_io`]'s, the ghost columns of a synthetic
//! file are [`handpose_synth`]'s. Its submodules each do one job: `markerset` (which set a
//! run uses), `report` (what a run did), `outputs` (the files of a run), `model_file`
//! (`MODEL.json`), `plots` (the pictures).
//!
//! Functions that take a sequence rather than a path return errors without a path; the
//! caller knows which file it was ([`PipelineError::path`] says whether one is included).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use handpose_calibration::{Calibration, CalibrationError, CalibrationParams};
use handpose_io::{IoError, LengthUnit, ReadOptions};
use handpose_kinematics::{BuiltinMarkerSet, HandModel, KinematicsError, MarkerSet, Side};
use handpose_markers::{MarkerSequence, SequenceError};
use handpose_tracking::{
    IkMode, MarkerStatus, PoseEstimate, Tracker, TrackerConfig, TrackingError,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod markerset;
mod model_file;
mod outputs;
mod plots;
mod report;

pub use handpose_io::markerset::{base_label, matching_markers, strip_prefixes};
pub use handpose_io::report_json::{
    FitErrorReport, Identification, MarkerReport, MarkerSetChoice, Placement, Report, ReportEvent,
    Stat, Timings, WristCounts,
};
pub use markerset::{ChosenSet, choose_track_markerset, resolve_markerset};
pub use model_file::{
    calibration_errors, calibration_plot_paths, calibration_section, write_calibration,
    write_calibration_files,
};
pub use outputs::{
    TRACK_FILES, filled_sequence, joint_table, marker_table, mot_table, posture_frames,
    write_outputs, write_track_files,
};
pub use plots::{calibration_plot, fit_error_plot, posture_views};
pub use report::{chirality_warning, report};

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
    #[error("{}: {why}", path.display())]
    Plot {
        /// The picture's path.
        path: PathBuf,
        /// What failed.
        why: String,
    },
}

impl PipelineError {
    /// The file the message names, if it names one.
    pub fn path(&self) -> Option<&Path> {
        match self {
            PipelineError::Io(e) => Some(e.path()),
            PipelineError::File { path, .. } | PipelineError::Plot { path, .. } => Some(path),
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

/// The first 12 names, comma-separated, with the count when there are more; `none` for
/// no names.
fn shorten(names: &[String]) -> String {
    if names.is_empty() {
        return "none".into();
    }
    let mut s = names
        .iter()
        .take(12)
        .cloned()
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > 12 {
        s.push_str(&format!(", ... ({} in all)", names.len()));
    }
    s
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

/// Reads a marker file with its header metadata (to write the same format back) and the
/// reader's warnings (e.g. a truncated C3D: frames present of frames declared).
pub fn load_marker_file(
    path: &Path,
    units: Option<LengthUnit>,
) -> Result<handpose_io::MarkerFile, PipelineError> {
    Ok(handpose_io::read_marker_file(path, &ReadOptions { units })?)
}

/// Reads a `MODEL.json` (as `calibrate` or `synth --truth` writes it): the model and, when
/// present, the calibrated marker set.
pub fn load_model(path: &Path) -> Result<(HandModel, Option<MarkerSet>), PipelineError> {
    let f = handpose_io::model_json::read_model(path)?;
    Ok((f.model, f.markerset))
}

/// Calibrates the average hand of `side` to `seq` with the default parameters and `seed`.
pub fn calibrate(
    seq: &MarkerSequence,
    set: &MarkerSet,
    side: Side,
    seed: u64,
) -> Result<Calibration, PipelineError> {
    let params = CalibrationParams {
        seed,
        ..CalibrationParams::default()
    };
    calibrate_with(seq, &HandModel::average(side), set, &params)
}

/// Calibrates `start` to `seq` with explicit parameters.
pub fn calibrate_with(
    seq: &MarkerSequence,
    start: &HandModel,
    set: &MarkerSet,
    params: &CalibrationParams,
) -> Result<Calibration, PipelineError> {
    if seq.frame_count() == 0 {
        return Err(PipelineError::Empty);
    }
    Ok(handpose_calibration::calibrate(seq, start, set, params)?)
}

/// Options of [`track`].
#[derive(Debug, Clone, Default)]
pub struct TrackOptions {
    /// Trust the labels of the first frame only; every later frame is the anonymous set of
    /// all its points (every column, hand marker or not), shuffled.
    pub unlabeled: bool,
    /// The tracker's parameters (IK mode, assignment, seed...).
    pub config: TrackerConfig,
    /// Offline (two-sided) estimate: every gap of the set's markers is filled from both
    /// sides first ([`handpose_fill::fill`], default parameters), and the filled file is
    /// tracked labeled. Needs labels (not with `unlabeled`).
    pub offline: bool,
    /// With `offline`: the cut-off of a zero-phase low-pass of the finger joint angles, Hz
    /// ([`handpose_fill::smooth_joint_angles`]).
    pub smooth_hz: Option<f64>,
}

/// The result of [`track`].
#[derive(Debug, Clone)]
pub struct Tracked {
    /// The model tracked with.
    pub model: HandModel,
    /// The marker set tracked with.
    pub markerset: MarkerSet,
    /// Frame rate, Hz.
    pub rate_hz: f64,
    /// One estimate per frame.
    pub estimates: Vec<PoseEstimate>,
    /// Per marker of the set: the sequence column of the same name.
    pub columns: Vec<Option<usize>>,
    /// Unlabeled mode: per frame, per point given to the tracker, the sequence column it
    /// came from (frame 0: the set's markers in order).
    pub sources: Option<Vec<Vec<usize>>>,
    /// IK mode used.
    pub mode: IkMode,
    /// Wall time of the tracking.
    pub elapsed: Duration,
    /// The data's vertical axis (0 x, 1 y, 2 z) for naming the posture views; `None`: y.
    /// [`track`] leaves it `None`; [`up_axis_of`] gives a format's usual one.
    pub up_axis: Option<usize>,
    /// Set when the joints are the offline estimate ([`TrackOptions::offline`]).
    pub offline: Option<handpose_fill::OfflineInfo>,
}

/// The usual vertical axis of a marker format's data: z for QTM TSV and C3D (Qualisys,
/// Vicon), y for OpenSim's TRC, unknown (`None`) for the long CSV.
pub fn up_axis_of(format: handpose_io::Format) -> Option<usize> {
    match format {
        handpose_io::Format::Tsv | handpose_io::Format::C3d => Some(2),
        handpose_io::Format::Trc => Some(1),
        _ => None,
    }
}

/// Tracks every frame of `seq` (see [`TrackOptions`]). `progress` is called with the
/// number of frames done.
pub fn track(
    seq: &MarkerSequence,
    model: &HandModel,
    set: &MarkerSet,
    opts: &TrackOptions,
    progress: &mut dyn FnMut(usize),
) -> Result<Tracked, PipelineError> {
    if opts.offline {
        // Fill from both sides, then track the filled file; the filled samples stay
        // "predicted" in the outputs.
        let filled = handpose_fill::fill_for_tracking(seq, set, opts.unlabeled, opts.smooth_hz)?;
        let causal = TrackOptions {
            offline: false,
            smooth_hz: None,
            ..opts.clone()
        };
        let mut t = track(&filled.sequence, model, set, &causal, progress)?;
        for (k, e) in t.estimates.iter_mut().enumerate() {
            for (m, c) in e.markers.iter_mut().zip(&t.columns) {
                if c.is_some_and(|c| filled.sequence.is_computed(k, c)) {
                    m.status = MarkerStatus::Predicted;
                }
            }
        }
        if let Some(hz) = opts.smooth_hz {
            let postures = t.estimates.iter_mut().map(|e| &mut e.posture);
            handpose_fill::smooth_joint_angles(postures, seq.rate_hz(), hz)
                .map_err(handpose_fill::FillError::Params)?;
        }
        t.offline = Some(handpose_fill::OfflineInfo::of(&filled, opts.smooth_hz));
        return Ok(t);
    }
    let n = seq.frame_count();
    if n == 0 {
        return Err(PipelineError::Empty);
    }
    let columns: Vec<Option<usize>> = set
        .markers
        .iter()
        .map(|m| seq.marker_index(&m.name))
        .collect();
    if columns.iter().all(Option::is_none) {
        return Err(TrackingError::NoMatchingMarkers {
            set: set.name.clone(),
            names: shorten(seq.names()),
        }
        .into());
    }
    let start = Instant::now();
    let mut tracker = Tracker::new(model.clone(), set.clone(), opts.config.clone())?;
    let mut estimates = Vec::with_capacity(n);
    let mut labeled = vec![None; columns.len()];
    let mut sources = opts.unlabeled.then(|| Vec::with_capacity(n));
    let mut rng = ChaCha8Rng::seed_from_u64(opts.config.seed ^ 0x5EED_0FA1_15E7);
    let mut points: Vec<[f64; 3]> = Vec::new();
    let mut src: Vec<usize> = Vec::new();
    for k in 0..n {
        let frame = seq.frame(k);
        let t = seq.time_s(k);
        let est = if k == 0 || !opts.unlabeled {
            for (s, c) in labeled.iter_mut().zip(&columns) {
                *s = c.and_then(|c| frame[c]);
            }
            if let Some(sources) = &mut sources {
                sources.push(columns.iter().map(|c| c.unwrap_or(usize::MAX)).collect());
            }
            tracker.push_labeled(t, &labeled)?
        } else {
            points.clear();
            src.clear();
            for (c, s) in frame.iter().enumerate() {
                if let Some(p) = s {
                    points.push(*p);
                    src.push(c);
                }
            }
            // Fisher–Yates: the order of the points says nothing.
            for i in (1..points.len()).rev() {
                let j = rng.random_range(0..=i);
                points.swap(i, j);
                src.swap(i, j);
            }
            if let Some(sources) = &mut sources {
                sources.push(src.clone());
            }
            tracker.push_unlabeled(t, &points)?
        };
        estimates.push(est);
        progress(k + 1);
    }
    Ok(Tracked {
        model: model.clone(),
        markerset: set.clone(),
        rate_hz: seq.rate_hz(),
        estimates,
        columns,
        sources,
        mode: opts.config.mode,
        elapsed: start.elapsed(),
        up_axis: None,
        offline: None,
    })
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
        assert_eq!(shorten(&[]), "none");
        let e = resolve_markerset(None, &["x".to_string()]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "no marker of a shipped marker set (lien7, dorsum3-tips, glove13) among the labels x; give --markerset"
        );
    }
}
