//! What `handpose track --offline` tracks: the fill, and the file as the offline estimate
//! reads it (the samples the fill's reading moved where it moved them, a settling
//! reappearance replaced by the gap's extended fill), with `report.json`'s summary of it.

use handpose_kinematics::MarkerSet;
use handpose_kinematics::glam::DVec3;
use handpose_markers::MarkerSequence;
use serde::Serialize;

use crate::{FillError, FillParams, Filled, SetReading, digit_numbers, fill_read, settle, toggle};

/// What made a track's joints, for `report.json`: the offline (two-sided) estimate of
/// `handpose track --offline`, which fills the markers and then tracks the filled file
/// with the samples the fill's reading moved where it moved them ([`fill_for_tracking`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OfflineInfo {
    /// Always `"offline"`: the gaps were filled from both sides before tracking.
    pub estimate: &'static str,
    /// Gaps filled.
    pub gaps_filled: usize,
    /// Samples filled.
    pub samples_filled: usize,
    /// Gaps left missing (longer than the maximum, or nothing to fill them from).
    pub gaps_left: usize,
    /// The cut-off of the zero-phase low-pass of the joint angles, Hz (`null`: none).
    pub smooth_hz: Option<f64>,
    /// The longest gap filled, s ([`FillParams::max_gap_s`]).
    pub max_gap_s: f64,
    /// The observed samples not trusted as recorded and fitted where the offline reading
    /// put them ([`TrackingInput::corrected`]), as (frame, marker of the set): `report.json`'s
    /// `corrected` events and `offline.samples_corrected` (filled in by the tracker's
    /// caller, which knows the set's columns).
    #[serde(skip)]
    pub corrected: Vec<(usize, usize)>,
}

impl OfflineInfo {
    /// The summary of `track --offline`'s fill, with the smoothing asked for and the
    /// longest gap filled (`corrected` left empty).
    pub fn of(input: &TrackingInput, smooth_hz: Option<f64>, max_gap_s: f64) -> OfflineInfo {
        let filled = &input.filled;
        OfflineInfo {
            estimate: "offline",
            gaps_filled: filled.filled(),
            samples_filled: filled.filled_samples(),
            gaps_left: filled.gaps.len() - filled.filled(),
            smooth_hz,
            max_gap_s,
            corrected: Vec::new(),
        }
    }
}

/// What `track --offline` tracks ([`fill_for_tracking`]): the fill, and the file as the
/// offline estimate reads it.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingInput {
    /// The fill of the set's gaps ([`fill`](crate::fill); its sequence keeps every observed sample).
    pub filled: Filled,
    /// What the offline tracker fits: `filled`'s sequence with the samples the fill's
    /// reading moved where it moved them ([`FillParams::despike`]: a reconstruction stepping
    /// by millimetres for a few frames and back; [`FillParams::toggle_frames`]: the longer
    /// toggles two markers make together, whose fills in the gaps are read without them
    /// too), and a reappearing marker's first samples
    /// that lie far off the gap's fill extended over them ([`settle`]: a reconstruction
    /// settling) replaced by that fill, the gap's own filled samples by the same fill. The
    /// filled samples are flagged computed, the observed ones moved or replaced not.
    pub sequence: MarkerSequence,
    /// The observed samples moved or replaced, (frame, column) in frame order, then column
    /// order.
    pub corrected: Vec<(usize, usize)>,
}

/// The fill of `track --offline`: [`fill`](crate::fill) with `params` (`track --offline`'s are
/// [`FillParams::with_model`]: the model's chains, as `handpose fill` fills, and its
/// `--max-gap-s`), the samples its reading moved put where it moved them and a settling
/// reappearance's first samples replaced by the gap's fill extended over them
/// ([`TrackingInput`]), refusing `unlabeled` (the two-sided fill reads the file's labels:
/// identify first with `handpose fill --unlabeled`) and a smoothing cut-off that is not
/// positive.
pub fn fill_for_tracking(
    seq: &MarkerSequence,
    set: &MarkerSet,
    params: &FillParams,
    unlabeled: bool,
    smooth_hz: Option<f64>,
) -> Result<TrackingInput, FillError> {
    if unlabeled {
        return Err(FillError::Params(
            "the offline estimate reads the file's labels: fill an unlabeled file first (handpose fill --unlabeled), then track the filled file --offline".into(),
        ));
    }
    if let Some(hz) = smooth_hz
        && !(hz > 0.0 && hz < seq.rate_hz() / 2.0)
    {
        return Err(FillError::Params(format!(
            "the smoothing cut-off must be above 0 and below half the frame rate ({} Hz), got {hz} Hz",
            seq.rate_hz() / 2.0
        )));
    }
    params.check().map_err(FillError::Params)?;
    let set_reading = SetReading::of(seq, set, params)?;
    let filled = fill_read(seq, set, params, &set_reading)?;
    let SetReading {
        columns,
        samples,
        palm,
        fingers,
        short,
        ..
    } = set_reading;
    let (read, toggles) = toggle::reading(&samples, params);
    let reading = settle::Reading {
        samples: &read,
        rate_hz: seq.rate_hz(),
        palm: &palm,
        fingers: &fingers,
        digit_of: &digit_numbers(set),
        params: &FillParams {
            despike: 0.0,
            ..params.clone()
        },
    };
    let settled = settle::settling(&reading, &short);
    let mut sequence = filled.sequence.clone();
    // The gaps' fills without the toggles put back: the tracker reads them taken out.
    for g in &short {
        let (Some(c), Some(back)) = (columns[g.marker], toggles.put_back(g)) else {
            continue;
        };
        for (k, b) in g.frames().zip(back) {
            if let Some(p) = sequence.sample(k, c) {
                let p = DVec3::from_array(p) - b;
                sequence.set_sample(k, c, Some(p.to_array()), true)?;
            }
        }
    }
    let mut corrected = Vec::new();
    for (k, (raw, read)) in samples.iter().zip(&read).enumerate() {
        for ((c, s), r) in columns.iter().zip(raw).zip(read) {
            if let (Some(c), Some(s), Some(r)) = (*c, s, r)
                && s != r
            {
                sequence.set_sample(k, c, Some(r.to_array()), false)?;
                corrected.push((k, c));
            }
        }
    }
    // A settling reappearance: the gap filled again extended over the samples not trusted.
    for (g, (_, f)) in short.iter().zip(settled) {
        let (Some(f), Some(c)) = (f, columns[g.marker]) else {
            continue;
        };
        for (k, p) in (g.start..).zip(&f.positions).filter(|(_, p)| p.is_finite()) {
            let seen = k >= g.end();
            sequence.set_sample(k, c, Some(p.to_array()), !seen)?;
            if seen {
                corrected.push((k, c));
            }
        }
    }
    corrected.sort_unstable();
    corrected.dedup();
    Ok(TrackingInput {
        filled,
        sequence,
        corrected,
    })
}
