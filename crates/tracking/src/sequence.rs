//! Whole sequences through one tracker.

use handpose_kinematics::{HandModel, MarkerSet};
use handpose_markers::MarkerSequence;

use crate::config::TrackerParams;
use crate::error::TrackingError;
use crate::estimate::PoseEstimate;
use crate::tracker::Tracker;

/// The sequence column of each marker of `markerset` (in set order; `None`: no column of
/// that name).
///
/// # Errors
/// [`TrackingError::NoMatchingMarkers`] when no column matches.
pub fn marker_columns(
    markerset: &MarkerSet,
    sequence: &MarkerSequence,
) -> Result<Vec<Option<usize>>, TrackingError> {
    let columns = sequence.marker_indices(markerset.markers.iter().map(|m| m.name.as_str()));
    if columns.iter().all(Option::is_none) {
        return Err(TrackingError::NoMatchingMarkers {
            set: markerset.name.clone(),
            names: sequence.names_summary(),
        });
    }
    Ok(columns)
}

/// Tracks a labeled sequence: the set's markers are taken from the sequence's columns of
/// the same name (other columns are ignored; a marker without a column is never seen).
///
/// # Errors
/// [`TrackingError::NoMatchingMarkers`] when no column matches, and the errors of
/// [`Tracker::new`] and [`Tracker::push_labeled`] (for the first frame that fails).
pub fn track_labeled(
    model: &HandModel,
    markerset: &MarkerSet,
    sequence: &MarkerSequence,
    config: &TrackerParams,
) -> Result<Vec<PoseEstimate>, TrackingError> {
    track_labeled_with_progress(model, markerset, sequence, config, &mut |_| {})
}

/// [`track_labeled`], calling `progress` with the number of frames done after each frame.
///
/// # Errors
/// As [`track_labeled`].
pub fn track_labeled_with_progress(
    model: &HandModel,
    markerset: &MarkerSet,
    sequence: &MarkerSequence,
    config: &TrackerParams,
    progress: &mut dyn FnMut(usize),
) -> Result<Vec<PoseEstimate>, TrackingError> {
    let columns = marker_columns(markerset, sequence)?;
    let mut tracker = Tracker::new(model.clone(), markerset.clone(), config.clone())?;
    let mut out = Vec::with_capacity(sequence.frame_count().min(1 << 20));
    let mut samples = vec![None; columns.len()];
    for k in 0..sequence.frame_count() {
        let frame = sequence.frame(k);
        for (s, c) in samples.iter_mut().zip(&columns) {
            *s = c.and_then(|c| frame.get(c).copied().flatten());
        }
        out.push(tracker.push_labeled(sequence.time_s(k), &samples)?);
        progress(k + 1);
    }
    Ok(out)
}

/// Tracks an unlabeled recording: `first` is frame 0, labeled in marker-set order (time 0);
/// `frames[k]` is the anonymous point set of frame `k + 1`, at time `(k + 1) / rate_hz`.
/// Returns `1 + frames.len()` estimates.
///
/// # Errors
/// [`TrackingError::BadRate`], and the errors of [`Tracker::new`], [`Tracker::push_labeled`]
/// and [`Tracker::push_unlabeled`].
pub fn track_unlabeled(
    model: &HandModel,
    markerset: &MarkerSet,
    first: &[Option<[f64; 3]>],
    frames: &[Vec<[f64; 3]>],
    rate_hz: f64,
    config: &TrackerParams,
) -> Result<Vec<PoseEstimate>, TrackingError> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(TrackingError::BadRate(rate_hz));
    }
    let mut tracker = Tracker::new(model.clone(), markerset.clone(), config.clone())?;
    let mut out = Vec::with_capacity(frames.len() + 1);
    out.push(tracker.push_labeled(0.0, first)?);
    for (k, pts) in frames.iter().enumerate() {
        out.push(tracker.push_unlabeled((k + 1) as f64 / rate_hz, pts)?);
    }
    Ok(out)
}
