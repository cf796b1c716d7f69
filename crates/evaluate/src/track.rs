//! Tracking one version of the data (with or without the injected gaps), labeled or
//! unlabeled with the file's other markers as distractors.

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{HandModel, MarkerSet};
use handpose_tracking::{MarkerStatus, PoseEstimate, Tracker, TrackerParams, TrackingError};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::score::Given;

/// The tracked run of one version of the data.
pub(crate) struct Run {
    pub(crate) estimates: Vec<PoseEstimate>,
    pub(crate) given: Vec<Vec<Given>>,
}

/// How both versions of the data are tracked.
pub(crate) struct Setup<'a> {
    pub(crate) model: &'a HandModel,
    pub(crate) set: &'a MarkerSet,
    pub(crate) config: &'a TrackerParams,
    pub(crate) rate_hz: f64,
    pub(crate) unlabeled: bool,
    /// Unlabeled with distractors: per frame, the file's other markers' points.
    pub(crate) others: Option<&'a [Vec<DVec3>]>,
}

/// Tracks `hand[frame][marker]` (set order) labeled, or unlabeled with the distractors as
/// extra anonymous points, shuffled by `rng`.
pub(crate) fn track(
    s: &Setup<'_>,
    hand: &[Vec<Option<DVec3>>],
    rng: &mut ChaCha8Rng,
) -> Result<Run, TrackingError> {
    let (model, set, config, rate_hz, unlabeled, others) =
        (s.model, s.set, s.config, s.rate_hz, s.unlabeled, s.others);
    let mut tracker = Tracker::new(model.clone(), set.clone(), config.clone())?;
    let mut estimates = Vec::with_capacity(hand.len());
    let mut given = Vec::with_capacity(hand.len());
    let mut labeled: Vec<Option<[f64; 3]>> = Vec::new();
    let mut points: Vec<[f64; 3]> = Vec::new();
    let mut source: Vec<Option<usize>> = Vec::new();
    for (k, frame) in hand.iter().enumerate() {
        let t = k as f64 / rate_hz;
        if k == 0 || !unlabeled {
            labeled.clear();
            labeled.extend(frame.iter().map(|p| p.map(|v| v.to_array())));
            let est = tracker.push_labeled(t, &labeled)?;
            given.push(
                est.markers
                    .iter()
                    .enumerate()
                    .map(|(i, m)| {
                        if m.status == MarkerStatus::Observed && frame[i].is_some() {
                            Given::Marker(i)
                        } else {
                            Given::Nothing
                        }
                    })
                    .collect(),
            );
            estimates.push(est);
            continue;
        }
        points.clear();
        source.clear();
        for (i, p) in frame.iter().enumerate() {
            if let Some(p) = p {
                points.push(p.to_array());
                source.push(Some(i));
            }
        }
        if let Some(others) = others {
            for p in &others[k] {
                points.push(p.to_array());
                source.push(None);
            }
        }
        // Fisher–Yates: the order of the points says nothing.
        for i in (1..points.len()).rev() {
            let j = rng.random_range(0..=i);
            points.swap(i, j);
            source.swap(i, j);
        }
        let est = tracker.push_unlabeled(t, &points)?;
        given.push(
            est.markers
                .iter()
                .map(|m| match m.point.and_then(|p| source.get(p)) {
                    None => Given::Nothing,
                    Some(Some(j)) => Given::Marker(*j),
                    Some(None) => Given::Distractor,
                })
                .collect(),
        );
        estimates.push(est);
    }
    Ok(Run { estimates, given })
}
