//! The analysis in a few calls: what `handpose calibrate` and `handpose track` do.
//!
//! 1. [`load_markers`] reads a marker file (any format of [`io`](crate::io)) in mm;
//!    [`strip_prefixes`] turns Vicon-style `Subject:NAME` labels into `NAME`;
//!    [`resolve_markerset`] picks the marker set (a shipped name, a RON/JSON file, or the
//!    shipped set that best matches the labels).
//! 2. [`calibrate`] scales the average hand to the subject on a grasping sequence.
//! 3. [`track`] runs the [`Tracker`] over every frame, labeled or — with
//!    [`TrackOptions::unlabeled`] — as anonymous point sets after the first frame (every
//!    column of the file, hand or not, is a point: identification must find the hand's).
//! 4. [`report`] summarises a run (fit error, marker counts, identification, residuals);
//!    [`write_outputs`] writes `joints.csv`, `markers.csv`, `report.json`, `pose.bvh` and the
//!    plots into a directory, whole or not at all.
//!
//! Functions that take a sequence rather than a path return errors without a path; the
//! caller knows which file it was ([`PipelineError::path`] says whether one is included).

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use handpose_calibration::{
    Calibration, CalibrationError, CalibrationParams, Verdict, calibration_error,
};
use handpose_io::tables::{JointTable, MarkerEstimate as TableEstimate, MarkerTable};
use handpose_io::{IoError, LengthUnit, ReadOptions};
use handpose_kinematics::{
    DOF_NAMES, Digit, Digits, Hand, HandModel, KinematicsError, MarkerSet, Posture, Side,
};
use handpose_markers::{MarkerSequence, SequenceError};
use handpose_plot::{DigitBar, HandView};
use handpose_synth::Synthetic;
use handpose_tracking::{
    Event, IkMode, MarkerStatus, PoseEstimate, Tracker, TrackerConfig, TrackingError, WristSource,
};
use serde::Serialize;

/// Names of the shipped marker sets.
pub const SHIPPED_MARKER_SETS: [&str; 3] = ["lien7", "dorsum3-tips", "glove13"];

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
        "{spec}: not a shipped marker set (lien7, dorsum3-tips, glove13) nor a readable marker-set file ({why})"
    )]
    MarkerSet {
        /// The name or path given.
        spec: String,
        /// Why the file could not be used.
        why: String,
    },
    /// No shipped marker set has a name in common with the file's labels.
    #[error(
        "no marker of a shipped marker set (lien7, dorsum3-tips, glove13) among the labels {labels}; give --markerset"
    )]
    NoMarkerSet {
        /// The labels (shortened).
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

fn shorten(names: &[String]) -> String {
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

/// The part of a label after its last `:` (Vicon writes `Subject:NAME`).
pub fn base_label(label: &str) -> &str {
    label.rsplit(':').next().unwrap_or(label)
}

/// The sequence with every `Subject:NAME` label renamed `NAME`. Labels whose short form
/// would clash with another label's keep their full name.
pub fn strip_prefixes(seq: &MarkerSequence) -> MarkerSequence {
    let short: Vec<&str> = seq.names().iter().map(|n| base_label(n)).collect();
    if short.iter().zip(seq.names()).all(|(s, n)| *s == n.as_str()) {
        return seq.clone();
    }
    let names: Vec<String> = seq
        .names()
        .iter()
        .zip(&short)
        .map(|(n, s)| {
            let clash = short.iter().filter(|t| *t == s).count() > 1
                || (s.is_empty())
                || seq.names().iter().any(|m| m != n && m == s);
            if clash { n.clone() } else { (*s).to_string() }
        })
        .collect();
    match MarkerSequence::from_samples(names, seq.rate_hz(), seq.samples().to_vec()) {
        Ok(mut s) => {
            s.set_first_frame_in_file(seq.first_frame_in_file());
            s
        }
        Err(_) => seq.clone(),
    }
}

/// Reads a marker set from a RON file (or a JSON file of the same schema).
pub fn read_markerset(path: &Path) -> Result<MarkerSet, PipelineError> {
    let text = std::fs::read_to_string(path).map_err(|error| {
        PipelineError::Io(IoError::Io {
            path: path.to_path_buf(),
            error,
        })
    })?;
    let is_json = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let set = if is_json {
        let s: MarkerSet = serde_json::from_str(&text).map_err(|e| PipelineError::File {
            path: path.to_path_buf(),
            what: format!("not a marker set: {e}"),
        })?;
        s.validate().map(|_| s)
    } else {
        MarkerSet::from_ron(&text)
    };
    set.map_err(|e| PipelineError::File {
        path: path.to_path_buf(),
        what: e.to_string(),
    })
}

/// The marker set to use: `spec` is a shipped name or a file; without it, the shipped set
/// whose names best match `labels` (compared after their last `:`).
pub fn resolve_markerset(
    spec: Option<&str>,
    labels: &[String],
) -> Result<MarkerSet, PipelineError> {
    match spec {
        Some(name) if SHIPPED_MARKER_SETS.contains(&name) => Ok(MarkerSet::builtin(name)?),
        Some(file) => {
            let path = Path::new(file);
            if !path.is_file() {
                return Err(PipelineError::MarkerSet {
                    spec: file.to_string(),
                    why: "no such file".into(),
                });
            }
            read_markerset(path)
        }
        None => {
            let short: Vec<&str> = labels.iter().map(|l| base_label(l)).collect();
            MarkerSet::best_match(&short).ok_or_else(|| PipelineError::NoMarkerSet {
                labels: shorten(labels),
            })
        }
    }
}

/// How many of the set's markers the labels name (after their last `:`).
pub fn matching_markers(set: &MarkerSet, labels: &[String]) -> usize {
    set.markers
        .iter()
        .filter(|m| labels.iter().any(|l| base_label(l) == m.name))
        .count()
}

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
    /// `reidentified` or `suspect`.
    pub kind: &'static str,
    /// The marker's name.
    pub marker: String,
}

/// `report.json`'s events of `est`: every re-identification, and each run of consecutive
/// suspect frames of one marker as one interval.
fn report_events<'a>(
    frames: impl IntoIterator<Item = &'a [Event]>,
    names: &[String],
) -> Vec<ReportEvent> {
    let mut out = Vec::new();
    // Open suspect interval per marker: (first frame, last frame).
    let mut open: Vec<Option<(usize, usize)>> = vec![None; names.len()];
    let close = |out: &mut Vec<ReportEvent>, m: usize, (a, b): (usize, usize)| {
        out.push(ReportEvent {
            frame: a,
            end: (b > a).then_some(b),
            kind: "suspect",
            marker: names[m].clone(),
        });
    };
    for (k, events) in frames.into_iter().enumerate() {
        let mut suspect_now = vec![false; names.len()];
        for ev in events {
            match *ev {
                Event::Reidentified { marker } if marker < names.len() => {
                    out.push(ReportEvent {
                        frame: k,
                        end: None,
                        kind: "reidentified",
                        marker: names[marker].clone(),
                    });
                }
                Event::Suspect { marker } if marker < names.len() => {
                    suspect_now[marker] = true;
                }
                _ => {}
            }
        }
        for (m, now) in suspect_now.into_iter().enumerate() {
            match (open[m], now) {
                (Some((a, _)), true) => open[m] = Some((a, k)),
                (None, true) => open[m] = Some((k, k)),
                (Some(iv), false) => {
                    close(&mut out, m, iv);
                    open[m] = None;
                }
                (None, false) => {}
            }
        }
    }
    for (m, iv) in open.into_iter().enumerate() {
        if let Some(iv) = iv {
            close(&mut out, m, iv);
        }
    }
    out.sort_by_key(|e| e.frame);
    out
}

/// The marker set a run used, as `report.json` records it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct MarkerSetChoice {
    /// The set's name.
    pub name: String,
    /// Where its placement came from.
    pub placement: Placement,
}

/// The marker set to track with and why (see [`choose_track_markerset`]).
#[derive(Debug, Clone)]
pub struct ChosenSet {
    /// The set.
    pub set: MarkerSet,
    /// Its name and placement, for `report.json`.
    pub choice: MarkerSetChoice,
    /// A warning for the user when the choice does not match the model (the model was
    /// calibrated for another set, or a file overrides the calibrated placement).
    pub warning: Option<String>,
}

/// The marker set `track` uses. `spec` is `--markerset` (a shipped name or a file),
/// `model_set` the set stored in MODEL.json, `labels` the file's marker names.
///
/// * Naming the set the model was calibrated for (or naming none, when the file has its
///   markers) uses the model's calibrated placement.
/// * Another shipped set uses its default placement, with a warning that the model was
///   calibrated for a different set.
/// * A file uses the file's placement, with a warning when the model has a calibrated one.
pub fn choose_track_markerset(
    spec: Option<&str>,
    model_set: Option<&MarkerSet>,
    labels: &[String],
) -> Result<ChosenSet, PipelineError> {
    let chosen = |set: MarkerSet, placement: Placement, warning: Option<String>| ChosenSet {
        choice: MarkerSetChoice {
            name: set.name.clone(),
            placement,
        },
        set,
        warning,
    };
    let other_set = |m: &MarkerSet, set: &MarkerSet| {
        format!(
            "the model was calibrated for marker set {}, not {}: tracking with {}'s default placement on the calibrated hand",
            m.name, set.name, set.name
        )
    };
    match (spec, model_set) {
        (Some(name), Some(m)) if name == m.name => {
            Ok(chosen(m.clone(), Placement::Calibrated, None))
        }
        (Some(name), m) if SHIPPED_MARKER_SETS.contains(&name) => {
            let set = MarkerSet::builtin(name)?;
            let warning = m.map(|m| other_set(m, &set));
            Ok(chosen(set, Placement::Default, warning))
        }
        (Some(file), m) => {
            let set = resolve_markerset(Some(file), labels)?;
            let warning = m.map(|m| {
                if m.name == set.name {
                    format!(
                        "{file}: its placement of {} replaces the one the model was calibrated with",
                        set.name
                    )
                } else {
                    format!(
                        "{file}: the model was calibrated for marker set {}, not {}: tracking with the file's placement",
                        m.name, set.name
                    )
                }
            });
            Ok(chosen(set, Placement::File, warning))
        }
        (None, Some(m)) => {
            let best = resolve_markerset(None, labels);
            match best {
                Ok(b) if matching_markers(&b, labels) > matching_markers(m, labels) => {
                    let warning = Some(other_set(m, &b));
                    Ok(chosen(b, Placement::Default, warning))
                }
                Err(_) if matching_markers(m, labels) == 0 => Err(best.unwrap_err()),
                _ => Ok(chosen(m.clone(), Placement::Calibrated, None)),
            }
        }
        (None, None) => Ok(chosen(
            resolve_markerset(None, labels)?,
            Placement::Default,
            None,
        )),
    }
}

/// Parses a frame range `A..B` (0-based, `B` exclusive; either end may be left out).
pub fn parse_frame_range(text: &str) -> Result<(Option<usize>, Option<usize>), String> {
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
pub fn select_frames(
    seq: &MarkerSequence,
    range: (Option<usize>, Option<usize>),
) -> Result<MarkerSequence, PipelineError> {
    let r: Range<usize> = range.0.unwrap_or(0)..range.1.unwrap_or(seq.frame_count());
    Ok(seq.slice(r)?)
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

/// A small deterministic generator for shuffling the anonymous points (SplitMix64).
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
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
    let mut rng = SplitMix(opts.config.seed ^ 0x5EED_0FA1_15E7);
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
                let j = rng.below(i + 1);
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

/// Frames [`chirality_warning`] tracks.
const CHIRALITY_FRAMES: usize = 200;

/// A warning when the markers fit the other hand much better: the first frames of `seq`
/// (up to 200) are tracked, labeled, with `model` and with its mirror image, and the
/// warning is given when the mirror's mean fit error e(j) is below half of the model's.
/// A left hand processed as right (or the reverse) shows this way: the palm markers'
/// chirality does not match the model's. `None` when the hands agree or either run fails.
pub fn chirality_warning(
    seq: &MarkerSequence,
    model: &HandModel,
    set: &MarkerSet,
    config: &TrackerConfig,
) -> Option<String> {
    let n = seq.frame_count().min(CHIRALITY_FRAMES);
    let head = seq.slice(0..n).ok()?;
    let opts = TrackOptions {
        config: config.clone(),
        ..TrackOptions::default()
    };
    let fit = |m: &HandModel| -> Option<f64> {
        let t = track(&head, m, set, &opts, &mut |_| {}).ok()?;
        let r = report(&t, &head);
        r.fit_error.mean.is_finite().then_some(r.fit_error.mean)
    };
    let mut mirrored = model.clone();
    mirrored.side = match model.side {
        Side::Right => Side::Left,
        Side::Left => Side::Right,
    };
    let (this, other) = (fit(model)?, fit(&mirrored)?);
    (other < 0.5 * this).then(|| {
        format!(
            "the markers fit a {} hand better than the model's {} hand (fit error e(j) {other:.4} vs {this:.4} over the first {n} frames): is this the other hand? (--hand {})",
            mirrored.side.name(),
            model.side.name(),
            mirrored.side.name()
        )
    })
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
    fn of(values: impl Iterator<Item = f64>) -> Stat {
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

/// Wrist sources: frames per [`WristSource`].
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

/// `report.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// The input file (set by the caller).
    pub input: Option<String>,
    /// The model file tracked with (set by the caller); `handpose view DIR` reads it.
    pub model: Option<String>,
    /// The marker set: its name and where its placement came from (set by the caller;
    /// [`report`] says `default`).
    pub markerset: MarkerSetChoice,
    /// Warnings about the inputs (printed on stderr too).
    pub warnings: Vec<String>,
    /// `right` or `left`.
    pub hand: String,
    /// IK mode: `exact` or `paper`.
    pub mode: String,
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
    /// Re-identifications and suspect intervals (an observed tip far from its fit), in
    /// frame order; what `handpose view` marks on its timeline.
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
    pub offline: Option<handpose_fill::OfflineInfo>,
}

/// Summarises a run of [`track`] on `seq`.
pub fn report(tracked: &Tracked, seq: &MarkerSequence) -> Report {
    let est = &tracked.estimates;
    let set = &tracked.markerset;
    let hand = Hand::new(tracked.model.clone()).ok();
    let mut fits: Vec<f64> = est.iter().filter_map(|e| e.fit_error).collect();
    let fit = Stat::of(fits.iter().copied());
    fits.sort_by(f64::total_cmp);
    let median = if fits.is_empty() {
        f64::NAN
    } else {
        fits[fits.len() / 2]
    };
    let mut counts = [0usize; 3];
    let mut per_marker: Vec<([usize; 3], Vec<f64>)> = vec![([0; 3], Vec::new()); set.markers.len()];
    let (mut ghosts, mut reappeared, mut disappeared) = (0, 0, 0);
    let mut wrist = WristCounts::default();
    for e in est {
        let model_markers = hand.as_ref().map(|h| h.markers(&e.posture, set));
        for (i, m) in e.markers.iter().enumerate() {
            let s = match m.status {
                MarkerStatus::Observed => 0,
                MarkerStatus::Predicted => 1,
                MarkerStatus::Missing => 2,
            };
            counts[s] += 1;
            per_marker[i].0[s] += 1;
            if let (MarkerStatus::Observed, Some(p), Some(mm)) =
                (m.status, m.position, model_markers.as_ref())
            {
                let d = mm[i] - handpose_kinematics::glam::DVec3::from_array(p);
                per_marker[i].1.push(d.length());
            }
        }
        for ev in &e.events {
            match ev {
                Event::GhostRejected { .. } => ghosts += 1,
                Event::Reappeared { .. } => reappeared += 1,
                Event::Disappeared { .. } => disappeared += 1,
                Event::Reidentified { .. } | Event::Suspect { .. } => {}
            }
        }
        match e.wrist {
            WristSource::Rigid => wrist.rigid += 1,
            WristSource::TwoMarkerPlane => wrist.two_marker_plane += 1,
            WristSource::Genetic => wrist.genetic += 1,
            WristSource::Predicted => wrist.predicted += 1,
        }
    }
    let markers = set
        .markers
        .iter()
        .zip(per_marker)
        .map(|(m, (c, r))| MarkerReport {
            name: m.name.clone(),
            observed: c[0],
            predicted: c[1],
            missing: c[2],
            residual_mm: Stat::of(r.into_iter()),
        })
        .collect();
    let identification = tracked
        .sources
        .as_ref()
        .map(|sources| identification(tracked, sources, seq));
    let frames = est.len();
    let track_s = tracked.elapsed.as_secs_f64();
    let names: Vec<String> = set.markers.iter().map(|m| m.name.clone()).collect();
    let events = report_events(est.iter().map(|e| e.events.as_slice()), &names);
    Report {
        input: None,
        model: None,
        reidentified: events.iter().filter(|e| e.kind == "reidentified").count(),
        events,
        markerset: MarkerSetChoice {
            name: set.name.clone(),
            placement: Placement::Default,
        },
        warnings: Vec::new(),
        hand: tracked.model.side.name().to_string(),
        mode: mode_name(tracked.mode).to_string(),
        unlabeled: tracked.sources.is_some(),
        frames,
        rate_hz: tracked.rate_hz,
        fit_error: FitErrorReport {
            mean: fit.mean,
            max: fit.max,
            median,
            frames: fit.count,
        },
        observed: counts[0],
        predicted: counts[1],
        missing: counts[2],
        ghosts_rejected: ghosts,
        reappeared,
        disappeared,
        identification,
        wrist,
        markers,
        timings: Timings {
            track_s,
            per_frame_us: if frames > 0 {
                track_s * 1e6 / frames as f64
            } else {
                0.0
            },
            ..Timings::default()
        },
        offline: tracked.offline.clone(),
    }
}

fn identification(
    tracked: &Tracked,
    sources: &[Vec<usize>],
    seq: &MarkerSequence,
) -> Identification {
    let hand_columns: Vec<usize> = tracked.columns.iter().flatten().copied().collect();
    let mut id = Identification {
        labeled_samples: 0,
        correct: 0,
        wrong: 0,
        missed: 0,
        other_points: 0,
        other_rejected: 0,
        accuracy: f64::NAN,
    };
    for (k, e) in tracked.estimates.iter().enumerate().skip(1) {
        let src = &sources[k];
        let frame = seq.frame(k);
        let mut taken = vec![false; src.len()];
        for (i, m) in e.markers.iter().enumerate() {
            let col = tracked.columns[i];
            let labeled = col.is_some_and(|c| frame[c].is_some());
            if labeled {
                id.labeled_samples += 1;
            }
            match m.point.filter(|&p| p < src.len()) {
                Some(p) => {
                    taken[p] = true;
                    if Some(src[p]) == col {
                        id.correct += 1;
                    } else {
                        id.wrong += 1;
                    }
                }
                None if labeled => id.missed += 1,
                None => {}
            }
        }
        for (p, &c) in src.iter().enumerate() {
            if !hand_columns.contains(&c) {
                id.other_points += 1;
                if !taken[p] {
                    id.other_rejected += 1;
                }
            }
        }
    }
    if id.labeled_samples > 0 {
        id.accuracy = id.correct as f64 / id.labeled_samples as f64;
    }
    id
}

/// The IK mode's name in reports.
pub fn mode_name(mode: IkMode) -> &'static str {
    match mode {
        IkMode::Exact => "exact",
        IkMode::Paper => "paper",
    }
}

/// The joint table (degrees, mm) of a run.
pub fn joint_table(tracked: &Tracked) -> JointTable {
    JointTable {
        names: DOF_NAMES.iter().map(|s| s.to_string()).collect(),
        rate_hz: tracked.rate_hz,
        rows: tracked
            .estimates
            .iter()
            .map(|e| e.posture.to_dof_degrees().to_vec())
            .collect(),
    }
}

/// The joint angles of a run as OpenSim coordinates (`joints.mot`): the 27 DOF of the
/// model `handpose model --osim` writes, in degrees, the wrist translation in m and the
/// wrist rotation as intrinsic X-Y-Z Euler angles ([`handpose_io::osim::coordinates`]).
pub fn mot_table(tracked: &Tracked) -> handpose_io::mot::MotTable {
    handpose_io::mot::MotTable {
        name: "joints".into(),
        names: DOF_NAMES.iter().map(|s| s.to_string()).collect(),
        in_degrees: true,
        times: (0..tracked.estimates.len())
            .map(|k| k as f64 / tracked.rate_hz)
            .collect(),
        rows: tracked
            .estimates
            .iter()
            .map(|e| handpose_io::osim::coordinates(&e.posture).to_vec())
            .collect(),
    }
}

/// The input with the gaps of the hand markers filled by the run's predictions, each
/// predicted sample marked as computed (C3D residual 0, QTM `Mixed`, CSV `filled`).
/// Measured samples and every other column are the input's own.
pub fn filled_sequence(
    tracked: &Tracked,
    seq: &MarkerSequence,
) -> Result<MarkerSequence, PipelineError> {
    let mut out = seq.clone();
    for (k, e) in tracked.estimates.iter().enumerate() {
        for (m, col) in e.markers.iter().zip(&tracked.columns) {
            if let (MarkerStatus::Predicted, Some(p), Some(c)) = (m.status, m.position, *col)
                && seq.frame(k)[c].is_none()
            {
                out.set_sample(k, c, Some(p), true)?;
            }
        }
    }
    Ok(out)
}

/// The marker table of a run.
pub fn marker_table(tracked: &Tracked) -> MarkerTable {
    MarkerTable {
        names: tracked
            .markerset
            .markers
            .iter()
            .map(|m| m.name.clone())
            .collect(),
        rate_hz: tracked.rate_hz,
        frames: tracked
            .estimates
            .iter()
            .map(|e| {
                e.markers
                    .iter()
                    .map(|m| match (m.status, m.position) {
                        (MarkerStatus::Observed, Some(p)) => TableEstimate::Observed(p),
                        (MarkerStatus::Predicted, Some(p)) => TableEstimate::Predicted(p),
                        _ => TableEstimate::Missing,
                    })
                    .collect()
            })
            .collect(),
    }
}

/// Frames shown in `posture.png`: the first, the one with the most markers not observed
/// (the earliest of those), and the last.
pub fn posture_frames(estimates: &[PoseEstimate]) -> Vec<usize> {
    let mut out = Vec::new();
    if estimates.is_empty() {
        return out;
    }
    out.push(0);
    let mut best = (0, 0);
    for (k, e) in estimates.iter().enumerate() {
        let u = e.unobserved_count();
        if u > best.1 {
            best = (k, u);
        }
    }
    if best.1 > 0 && !out.contains(&best.0) {
        out.push(best.0);
    }
    let last = estimates.len() - 1;
    if !out.contains(&last) {
        out.push(last);
    }
    out.sort_unstable();
    out
}

/// A synthetic recording as one marker file: the labeled markers, then `ghost_01`...
/// columns holding each frame's ghost points (so that tracking the file `--unlabeled` sees
/// the same point sets as [`Synthetic::unlabeled`]).
pub fn synthetic_sequence(rec: &Synthetic) -> Result<MarkerSequence, PipelineError> {
    let ghosts = rec
        .unlabeled_truth
        .iter()
        .map(|l| l.iter().filter(|x| x.is_none()).count())
        .max()
        .unwrap_or(0);
    if ghosts == 0 {
        return Ok(rec.labeled.clone());
    }
    let width = rec.labeled.marker_count() + ghosts;
    let mut names = rec.labeled.names().to_vec();
    let digits = ghosts.to_string().len().max(2);
    names.extend((1..=ghosts).map(|g| format!("ghost_{g:0digits$}")));
    let mut samples = Vec::with_capacity(rec.labeled.frame_count() * width);
    for k in 0..rec.labeled.frame_count() {
        samples.extend_from_slice(rec.labeled.frame(k));
        let mut g: Vec<Option<[f64; 3]>> = rec.unlabeled[k]
            .iter()
            .zip(&rec.unlabeled_truth[k])
            .filter(|(_, l)| l.is_none())
            .map(|(p, _)| Some(*p))
            .collect();
        g.resize(ghosts, None);
        samples.extend(g);
    }
    Ok(MarkerSequence::from_samples(
        names,
        rec.labeled.rate_hz(),
        samples,
    )?)
}

/// What [`write_outputs`] wrote.
#[derive(Debug, Clone, Default)]
pub struct Written {
    /// The files, in the order written.
    pub files: Vec<PathBuf>,
}

/// The files `track` writes into its output directory, always.
pub const TRACK_FILES: [&str; 9] = [
    "joints.csv",
    "joints.mot",
    "markers.csv",
    "report.json",
    "pose.bvh",
    "fit_error.png",
    "fit_error.svg",
    "posture.png",
    "posture.svg",
];

/// Writes `joints.csv`, `joints.mot`, `markers.csv`, `report.json`, `pose.bvh`,
/// `fit_error.png/.svg` and `posture.png/.svg` of a run into `dir` (created if needed). Everything is written into a
/// hidden staging directory inside `dir` first and moved into place only when all of it
/// succeeded: after a failure, `dir` holds none of the new files (and is removed again if
/// this call created it).
pub fn write_outputs(
    dir: &Path,
    tracked: &Tracked,
    report: &Report,
) -> Result<Written, PipelineError> {
    stage(dir, |stage| write_track_files(stage, tracked, report))
}

/// Runs `f` on a staging directory inside `dir`, then moves every file it made into `dir`.
pub fn stage(
    dir: &Path,
    f: impl FnOnce(&Path) -> Result<Vec<String>, PipelineError>,
) -> Result<Written, PipelineError> {
    let io_err = |path: &Path, error: std::io::Error| {
        PipelineError::Io(IoError::Io {
            path: path.to_path_buf(),
            error,
        })
    };
    if dir.exists() && !dir.is_dir() {
        return Err(PipelineError::File {
            path: dir.to_path_buf(),
            what:
                "exists and is not a directory; give a directory (new or existing) for the outputs"
                    .into(),
        });
    }
    let created = !dir.exists();
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    // Removed on every way out, and by [`remove_on_interrupt`] on Ctrl-C.
    let _created = created.then(|| Litter::register(dir.to_path_buf()));
    let staging = stage_dir(dir).map_err(|e| io_err(dir, e))?;
    let _staging = Litter::register(staging.clone());
    let names = f(&staging)?;
    let mut written = Written::default();
    for name in names {
        let to = dir.join(&name);
        std::fs::rename(staging.join(&name), &to).map_err(|e| io_err(&to, e))?;
        written.files.push(to);
    }
    if let Some(c) = _created {
        c.keep();
    }
    Ok(written)
}

/// Writes the one file `path` through a staging directory beside it ([`stage`]): `f`
/// receives the path to write. Nothing is left behind on failure or Ctrl-C.
pub fn write_file_staged(
    path: &Path,
    f: impl FnOnce(&Path) -> Result<(), PipelineError>,
) -> Result<(), PipelineError> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| PipelineError::File {
            path: path.to_path_buf(),
            what: "not a file name".into(),
        })?;
    stage(&dir, |st| {
        f(&st.join(&name))?;
        Ok(vec![name])
    })
    .map(|_| ())
}

/// Paths that a run made and must not leave behind if it stops early: staging directories
/// and output directories it created. Dropping a [`Litter`] removes its path; `keep`
/// forgets it; [`remove_on_interrupt`] removes every registered path (from a signal handler).
static LITTER: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// A registered path that is removed when this guard drops (unless kept).
struct Litter(Option<PathBuf>);

impl Litter {
    fn register(path: PathBuf) -> Litter {
        if let Ok(mut l) = LITTER.lock() {
            l.push(path.clone());
        }
        Litter(Some(path))
    }

    fn forget(path: &Path) {
        if let Ok(mut l) = LITTER.lock()
            && let Some(i) = l.iter().rposition(|p| p == path)
        {
            l.remove(i);
        }
    }

    fn keep(mut self) {
        if let Some(p) = self.0.take() {
            Litter::forget(&p);
        }
    }
}

impl Drop for Litter {
    fn drop(&mut self) {
        if let Some(p) = self.0.take() {
            Litter::forget(&p);
            let _ = std::fs::remove_dir_all(&p);
        }
    }
}

/// Removes every staging directory and every output directory created by a [`stage`] that
/// has not finished, newest first, and returns how many. For a Ctrl-C handler: call it, then
/// exit. The registry stays locked afterwards, so a writer still running cannot register
/// anything new (it blocks until the process exits).
pub fn remove_on_interrupt() -> usize {
    let guard = match LITTER.lock() {
        Ok(g) => g,
        Err(p) => p.into_inner(),
    };
    let mut n = 0;
    for p in guard.iter().rev() {
        // A writer may still be creating files inside: try a few times.
        for _ in 0..5 {
            if std::fs::remove_dir_all(p).is_ok() || !p.exists() {
                n += 1;
                break;
            }
        }
    }
    std::mem::forget(guard);
    n
}

fn stage_dir(dir: &Path) -> std::io::Result<PathBuf> {
    let pid = std::process::id();
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    for i in 0..100u32 {
        let p = dir.join(format!(".handpose-staging-{pid}-{nanos}-{i}"));
        match std::fs::create_dir(&p) {
            Ok(()) => return Ok(p),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
    Err(std::io::Error::other("cannot create a staging directory"))
}

/// Writes `report.json` (pretty, with a final newline).
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), PipelineError> {
    let mut text = serde_json::to_string_pretty(value).map_err(|e| PipelineError::File {
        path: path.to_path_buf(),
        what: format!("cannot serialise: {e}"),
    })?;
    text.push('\n');
    Ok(handpose_io::write_atomically(path, |w| {
        w.write_all(text.as_bytes())
    })?)
}

/// Writes the files of [`write_outputs`] into `dir` (each whole or not at all, but not the
/// set of them: use [`stage`] for that) and returns their names.
pub fn write_track_files(
    dir: &Path,
    tracked: &Tracked,
    report: &Report,
) -> Result<Vec<String>, PipelineError> {
    // The outputs are independent: write them concurrently (the pictures dominate).
    let hand = Hand::new(tracked.model.clone())?;
    let postures: Vec<Posture> = tracked.estimates.iter().map(|e| e.posture).collect();
    let title = match &report.input {
        Some(input) => format!("fit error e(j): {input}"),
        None => "fit error e(j)".to_string(),
    };
    let views = posture_views(&hand, tracked, &posture_frames(&tracked.estimates));
    let names = TRACK_FILES;
    let write = |name: &str| -> Result<(), PipelineError> {
        let path = dir.join(name);
        match name {
            "joints.csv" => Ok(joint_table(tracked).write_file(&path)?),
            "joints.mot" => Ok(mot_table(tracked).write_file(&path)?),
            "markers.csv" => Ok(marker_table(tracked).write_file(&path)?),
            "report.json" => write_json(&path, report),
            "pose.bvh" => Ok(handpose_io::bvh::write_bvh(
                &path,
                &hand,
                &postures,
                tracked.rate_hz,
            )?),
            "fit_error.png" | "fit_error.svg" => fit_error_plot(&path, tracked, &title),
            _ => handpose_plot::posture_views(&path, &views).map_err(plot_err),
        }
    };
    use rayon::prelude::*;
    // Errors are reported in file order, whichever thread met them first.
    let results: Vec<Result<(), PipelineError>> = names.par_iter().map(|n| write(n)).collect();
    results.into_iter().collect::<Result<(), _>>()?;
    let names: Vec<String> = names.iter().map(|n| n.to_string()).collect();
    Ok(names)
}

fn plot_err(e: handpose_plot::PlotError) -> PipelineError {
    PipelineError::Plot {
        path: e.path().to_path_buf(),
        why: e.to_string(),
    }
}

/// Draws the paper's Fig. 8 kind of plot of a run: `e(j)` over time, frames with predicted
/// markers shaded, the number of markers not observed below.
pub fn fit_error_plot(path: &Path, tracked: &Tracked, title: &str) -> Result<(), PipelineError> {
    let est = &tracked.estimates;
    let time: Vec<f64> = (0..est.len()).map(|k| k as f64 / tracked.rate_hz).collect();
    let fit: Vec<Option<f64>> = est.iter().map(|e| e.fit_error).collect();
    let unobserved: Vec<usize> = est.iter().map(PoseEstimate::unobserved_count).collect();
    handpose_plot::fit_error_plot(path, &time, &fit, &unobserved, title).map_err(plot_err)
}

/// The hand of each chosen frame for [`handpose_plot::posture_views`]: the fitted skeleton,
/// observed markers, predicted markers with their names.
pub fn posture_views(hand: &Hand, tracked: &Tracked, frames: &[usize]) -> Vec<HandView> {
    frames
        .iter()
        .filter_map(|&k| tracked.estimates.get(k).map(|e| (k, e)))
        .map(|(k, e)| {
            let j = hand.joints(&e.posture);
            let mut segments = Vec::new();
            let mut joints = vec![j.wrist.to_array()];
            for d in &j.digits {
                segments.push((j.wrist.to_array(), d[0].to_array()));
                for w in d.windows(2) {
                    segments.push((w[0].to_array(), w[1].to_array()));
                }
                joints.extend(d.iter().map(|p| p.to_array()));
            }
            // The knuckle line, so the palm reads as a palm.
            for w in j.digits[1..].windows(2) {
                segments.push((w[0][0].to_array(), w[1][0].to_array()));
            }
            let mut view = HandView {
                segments,
                joints,
                title: format!(
                    "frame {k} (t = {:.2} s), {} of {} markers observed",
                    k as f64 / tracked.rate_hz,
                    e.markers.len() - e.unobserved_count(),
                    e.markers.len()
                ),
                up_axis: tracked.up_axis,
                ..HandView::default()
            };
            for (m, def) in e.markers.iter().zip(&tracked.markerset.markers) {
                match (m.status, m.position) {
                    (MarkerStatus::Observed, Some(p)) => view.observed.push(p),
                    (MarkerStatus::Predicted, Some(p)) => {
                        view.predicted.push(p);
                        view.missing_labels.push(def.name.clone());
                    }
                    _ => {}
                }
            }
            view
        })
        .collect()
}

/// The `calibration` section of `MODEL.json`: per digit the scales, segment lengths, cost
/// terms, frames used, flexion ranges and verdict; per marker the calibrated fit's residuals;
/// and, when `truth` is given, the paper's calibration error E(i) per digit.
pub fn calibration_extra(cal: &Calibration, truth: Option<&HandModel>) -> serde_json::Value {
    use serde_json::{Value, json};
    let num = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
    let mut digits = serde_json::Map::new();
    for d in Digit::ALL {
        let c = cal.digits.get(d);
        let (verdict, reason) = match &c.verdict {
            Verdict::Determined => ("determined", Value::Null),
            Verdict::Undetermined { reason } => ("undetermined", json!(reason)),
        };
        let mut v = json!({
            "scales": [num(c.scales.0), num(c.scales.1)],
            "segment_lengths_mm": [num(c.segment_lengths_mm.0), num(c.segment_lengths_mm.1)],
            "cost": {
                "total": num(c.cost.total), "fit": num(c.cost.fit), "mov": num(c.cost.mov),
                "rat": num(c.cost.rat), "size": num(c.cost.size),
            },
            "frames_used": c.frames_used,
            "flexion_range_deg": [num(c.flexion_range.0.to_degrees()), num(c.flexion_range.1.to_degrees())],
            "cost_rise": num(c.cost_rise),
            "evaluations": c.evaluations,
            "verdict": verdict,
            "reason": reason,
            "segments": c.segments.iter().map(|v| json!({"determined": v.determined, "rel_se": v.rel_se.map_or(Value::Null, num), "reason": v.reason})).collect::<Vec<_>>(),
        });
        if let Some(t) = truth {
            v["calibration_error"] = num(calibration_error(&cal.model, t, d));
        }
        digits.insert(d.name().to_string(), v);
    }
    let residuals: Vec<Value> = cal
        .marker_residuals
        .iter()
        .map(|r| {
            json!({ "name": r.name, "mean_mm": num(r.mean_mm), "max_mm": num(r.max_mm), "frames": r.frames })
        })
        .collect();
    json!({
        "digits": digits,
        "marker_residuals": residuals,
        "palm_frames": cal.palm_frames,
        "palm_placed": cal.palm.is_some(),
        "palm_placement_rms_mm": cal.palm.as_ref().map(|p| num(p.placement_rms_mm)),
    })
}

/// The paper's calibration error `E(i)` of every digit of `calibrated` against `truth`.
pub fn calibration_errors(calibrated: &HandModel, truth: &HandModel) -> Digits<f64> {
    Digits::from_fn(|d| calibration_error(calibrated, truth, d))
}

/// The calibration picture's paths next to `model_path`: `NAME.calibration.png` and `.svg`.
pub fn calibration_plot_paths(model_path: &Path) -> [PathBuf; 2] {
    let stem = model_path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "model".into());
    ["png", "svg"].map(|ext| model_path.with_file_name(format!("{stem}.calibration.{ext}")))
}

/// Writes `MODEL.json` (the calibrated model and marker set, with [`calibration_extra`])
/// and the per-digit calibration plot next to it, all or nothing. With `truth`, the plot
/// shows the calibration error E(i) per digit against the paper's 0.05; otherwise the mean
/// and largest residual of each digit's markers after calibration.
pub fn write_calibration(
    model_path: &Path,
    cal: &Calibration,
    truth: Option<&HandModel>,
) -> Result<Written, PipelineError> {
    let dir = match model_path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = model_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| PipelineError::File {
            path: model_path.to_path_buf(),
            what: "not a file name".into(),
        })?;
    stage(&dir, |stage| {
        write_calibration_files(stage, &name, cal, truth)
    })
}

/// Writes `dir/name` (the model JSON) and its calibration plots into `dir`; returns the
/// file names (see [`write_calibration`]).
pub fn write_calibration_files(
    dir: &Path,
    name: &str,
    cal: &Calibration,
    truth: Option<&HandModel>,
) -> Result<Vec<String>, PipelineError> {
    let extra = calibration_extra(cal, truth);
    let model_path = dir.join(name);
    handpose_io::model_json::write_model(
        &model_path,
        &cal.model,
        Some(&cal.markerset),
        Some(&extra),
    )?;
    let mut names = vec![name.to_string()];
    for p in calibration_plot_paths(&model_path) {
        calibration_plot(&p, cal, truth)?;
        names.push(
            p.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
        );
    }
    Ok(names)
}

/// The per-digit calibration plot (see [`write_calibration`]).
pub fn calibration_plot(
    path: &Path,
    cal: &Calibration,
    truth: Option<&HandModel>,
) -> Result<(), PipelineError> {
    let r = match truth {
        Some(t) => {
            let bars: Vec<DigitBar> = Digit::ALL
                .iter()
                .map(|&d| {
                    let e = calibration_error(&cal.model, t, d);
                    DigitBar::new(d.name(), e, e)
                })
                .collect();
            handpose_plot::calibration_plot_with_reference(
                path,
                "calibration error E(i) = ½ Σ |l' − l| / l per digit",
                "E(i)",
                &bars,
                Some(0.05),
            )
        }
        None => {
            let bars: Vec<DigitBar> = Digit::ALL
                .iter()
                .map(|&d| {
                    let idx = cal.markerset.markers_of(d);
                    let rs: Vec<_> = idx
                        .iter()
                        .filter_map(|&i| cal.marker_residuals.get(i))
                        .filter(|r| r.frames > 0)
                        .collect();
                    let frames: usize = rs.iter().map(|r| r.frames).sum();
                    let mean = if frames > 0 {
                        rs.iter().map(|r| r.mean_mm * r.frames as f64).sum::<f64>() / frames as f64
                    } else {
                        f64::NAN
                    };
                    let max = rs.iter().map(|r| r.max_mm).fold(f64::NAN, f64::max);
                    DigitBar::new(d.name(), mean, max)
                })
                .collect();
            handpose_plot::calibration_plot(
                path,
                "calibrated model: marker residuals per digit (bar: mean, whisker: max)",
                "residual (mm)",
                &bars,
            )
        }
    };
    r.map_err(plot_err)
}

/// Reads a `MODEL.json` (as `calibrate` or `synth --truth` writes it): the model and, when
/// present, the calibrated marker set.
pub fn load_model(path: &Path) -> Result<(HandModel, Option<MarkerSet>), PipelineError> {
    let f = handpose_io::model_json::read_model(path)?;
    Ok((f.model, f.markerset))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suspect_frames_merge_into_intervals_and_reidentifications_stay_single() {
        let names = vec!["a".to_string(), "b".to_string()];
        let s = |marker| Event::Suspect { marker };
        let frames: Vec<Vec<Event>> = vec![
            vec![s(0)],
            vec![s(0), Event::Reidentified { marker: 1 }],
            vec![s(1)],
            vec![],
            vec![s(0), s(7)], // an index outside the set is ignored
        ];
        let ev = report_events(frames.iter().map(Vec::as_slice), &names);
        let got: Vec<_> = ev
            .iter()
            .map(|e| (e.frame, e.end, e.kind, e.marker.as_str()))
            .collect();
        assert_eq!(
            got,
            vec![
                (0, Some(1), "suspect", "a"),
                (1, None, "reidentified", "b"),
                (2, None, "suspect", "b"),
                (4, None, "suspect", "a"),
            ]
        );
    }
}
