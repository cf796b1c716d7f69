//! Offline gap filling of labeled hand markers: every gap of every marker of the marker set
//! filled from both sides, never moving an observed sample, the filled samples flagged
//! computed (what `handpose fill` and `handpose track --offline` run).
//!
//! # The methods
//!
//! Every marker is expressed in the back-of-hand frame (the rigid fit of the palm markers,
//! [`HandFrames`]). For a gap of a digit marker, the regression rows are the digit markers'
//! hand-frame coordinates per frame ([`HandRows`]), and the predictor set is the digits seen
//! in *every* frame of the gap (one fit for the whole gap, so the fill has no jumps):
//!
//! * [`Method::Ridge`]: ridge regression of the marker on those digits over every frame of
//!   the file in which all of them were seen (the subject's own coupling between markers),
//!   plus its residual (observed − predicted) at the last frame before and the first after
//!   the gap carried across it (the mean of an Ornstein–Uhlenbeck bridge between them,
//!   [`FillParams::end_decay_s`], at least [`FillParams::end_decay_min_frames`]): the fill
//!   meets both observed ends.
//! * [`Method::LocalRidge`]: the same regression fit on the frames near the gap, weighted by
//!   a Gaussian of their time from it (the coupling of this stretch of the motion), and
//!   [`Method::WideLocalRidge`] with a wider Gaussian ([`FillParams::wide_local_s`]).
//! * [`Method::RidgeBlend`]: their mean.
//! * [`Method::Pchip`]: PCHIP of the marker's own hand-frame path through the seen frames
//!   either side (palm markers, or digits with no predictor seen throughout the gap).
//! * [`Method::RidgeDigit`], [`Method::PchipDigit`]: the whole-file ridge and PCHIP with the
//!   marker in its *digit frame* ([`digit`]: the frame of its digit's other marker, turning
//!   about the joint fitted to that marker's path), when that marker is seen throughout.
//! * [`Method::ModelChain`], given the calibrated model's chains ([`FillParams::model`],
//!   [`FillModel`]): the digit's angles fitted to its markers either side of the gap and to
//!   those still seen during it, what they do not pin following PCHIP of the angles across
//!   it, the marker placed by forward kinematics with its end residuals carried across.
//! * [`Method::SplineWorld`]: the natural cubic spline of the marker's own path in the world
//!   through the seen frames either side, for gaps up to [`FillParams::world_max_s`]: where
//!   the back of the hand turns under a still fingertip, every method above moves it.
//! * [`Method::LocalRidgeWorld`]: [`Method::LocalRidge`] in the world, the palm markers among
//!   the inputs (linear terms, [`FillParams::world_local_s`]), for the same reason.
//! * [`Method::PalmRigid`], for a palm marker: carried rigidly by the other palm markers
//!   seen throughout its gap, from both ends (where one of three is hidden there is no hand
//!   frame, and [`Method::Pchip`] does not fill it).
//!
//! What every method reads is the recording with its own short steps taken out
//! ([`FillParams::despike`]: a marker's reconstruction jumping by millimetres for a few
//! frames and back, which would otherwise be carried into the fills regressed on it and into
//! the residuals at a gap's ends), and with the longer toggles that two markers make
//! together taken out of both and put back into the follower's fills ([`FillParams::toggle_frames`],
//! [`FillParams::co_toggle_r2`]); the filled file keeps every observed sample as it was.
//!
//! Per gap, each method is tried on up to [`FillParams::cv_windows`] observed stretches of
//! the same marker and length nearby, at least [`FillParams::cv_gap_s`] from the gap
//! (hidden one at a time, exactly as the gap is, with the gap's pattern of other missing
//! markers, and the local fits weighted about the gap as the gap's own are), and the
//! methods, with their frame-by-frame median as one more member
//! ([`FillParams::median_member`]), are mixed by the inverse square of their mean error
//! there, each error scaled by how well the method reproduces up to
//! [`FillParams::partner_max`] digit markers seen over the gap's own frames
//! ([`FillParams::partner_weight`]) ([`Method::Weighted`];
//! with [`FillParams::combine`] off the best one alone fills the gap); the mix's error there,
//! calibrated over the file ([`estimate`]), is the gap's [`FilledGap::estimated_error_mm`]. Then, [`FillParams::passes`] times over
//! ([`fill_gaps`]), every gap during which another marker was missing is filled again with
//! the previous pass's fills of the other gaps as the regressions' inputs (never as training
//! targets): a tip hidden while its digit's phalanx marker is too gets that marker's fill, and
//! so its digit frame and every input throughout. Gaps longer than [`FillParams::max_gap_s`] stay
//! missing and are listed; a gap at the start or end of the file is filled from its one
//! side.
//!
//! # Example
//!
//! ```
//! use handpose_fill::{FillParams, fill};
//! use handpose_kinematics::MarkerSet;
//! use handpose_markers::MarkerSequence;
//!
//! let set = MarkerSet::builtin("glove13")?;
//! let names: Vec<String> = set.markers.iter().map(|m| m.name.clone()).collect();
//! let mut seq = MarkerSequence::new(names, 100.0)?;
//! for k in 0..200 {
//!     let t = k as f64 * 0.01;
//!     let frame: Vec<Option<[f64; 3]>> = (0..set.markers.len())
//!         .map(|m| (m != 5 || !(80..90).contains(&k))
//!             .then(|| [m as f64 * 20.0 + t.sin(), (m % 3) as f64 * 15.0 + t, (m % 2) as f64 * 7.0]))
//!         .collect();
//!     seq.push_frame(&frame)?;
//! }
//! let filled = fill(&seq, &set, &FillParams::default())?;
//! assert_eq!(filled.gaps.len(), 1);
//! assert!(filled.gaps[0].method.is_some());
//! assert!(filled.sequence.is_computed(85, 5) && !filled.sequence.is_computed(79, 5));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

mod despike;
pub mod digit;
mod engine;
pub mod estimate;
pub mod frame;
mod gap;
pub mod interp;
pub mod model;
mod params;
pub mod ridge;
pub mod rows;
pub mod settle;
pub mod smooth;
mod toggle;
mod tracking;

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{Attachment, MarkerSet};
use handpose_markers::{MarkerSequence, SequenceError};
use rayon::prelude::*;
use serde::Serialize;

pub use engine::{Filler, Member, Prediction, StretchScore};
pub use frame::HandFrames;
pub use gap::{Gap, find_gaps};
pub use model::FillModel;
pub use params::{EndCorrection, FillParams, Method, Quadratic};
pub use rows::HandRows;
pub use tracking::{OfflineInfo, TrackingInput, fill_for_tracking};

/// Everything [`fill`] can refuse; one line each.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FillError {
    /// A parameter out of range.
    #[error("{0}")]
    Params(String),
    /// The file has no marker of the set.
    #[error("no marker of the marker set {0} in the file")]
    NoMarkers(String),
    /// Writing a filled sample.
    #[error("{0}")]
    Sequence(#[from] SequenceError),
}

/// One gap of the input in the report (`FILLED.gaps.csv`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FilledGap {
    /// Marker name.
    pub marker: String,
    /// First missing frame (0-based index in the sequence).
    pub first_frame: usize,
    /// Missing frames.
    pub len: usize,
    /// How it was filled (`None`: left missing, see `reason`).
    pub method: Option<Method>,
    /// The fill's expected mean error, mm ([`Prediction::estimated_error_mm`]).
    pub estimated_error_mm: Option<f64>,
    /// Why a gap was left missing (longer than the maximum, a marker never observed — listed
    /// as one gap over the whole file —, or nothing to fill it from).
    pub reason: Option<String>,
}

/// The result of [`fill`].
#[derive(Debug, Clone, PartialEq)]
pub struct Filled {
    /// The input with the filled samples set and flagged computed.
    pub sequence: MarkerSequence,
    /// Every gap of the set's markers, sorted by first frame, then set order.
    pub gaps: Vec<FilledGap>,
}

impl Filled {
    /// Gaps filled.
    pub fn filled(&self) -> usize {
        self.gaps.iter().filter(|g| g.method.is_some()).count()
    }

    /// Samples filled.
    pub fn filled_samples(&self) -> usize {
        self.gaps
            .iter()
            .filter(|g| g.method.is_some())
            .map(|g| g.len)
            .sum()
    }
}

/// The digit markers and the palm markers of `set` (indices).
pub fn split_markers(set: &MarkerSet) -> (Vec<usize>, Vec<usize>) {
    let palm = set.palm_markers();
    let fingers = (0..set.markers.len())
        .filter(|&i| !matches!(set.markers[i].attach, Attachment::Palm { .. }))
        .collect();
    (palm, fingers)
}

/// Per marker of `set`, its digit as a number (`None`: palm), for [`Filler::with_digits`].
pub fn digit_numbers(set: &MarkerSet) -> Vec<Option<usize>> {
    set.markers
        .iter()
        .map(|m| m.attach.digit().map(|d| d as usize))
        .collect()
}

/// The sequence column of each of `set`'s markers (`None`: not in the file), and per frame
/// the samples of the set's markers in set order (`None`: missing or not in the file).
pub fn set_samples(
    seq: &MarkerSequence,
    set: &MarkerSet,
) -> (Vec<Option<usize>>, Vec<Vec<Option<DVec3>>>) {
    let columns = seq.marker_indices(set.markers.iter().map(|m| m.name.as_str()));
    let samples = (0..seq.frame_count())
        .map(|k| {
            let f = seq.frame(k);
            columns
                .iter()
                .map(|c| c.and_then(|c| f[c]).map(DVec3::from_array))
                .collect()
        })
        .collect();
    (columns, samples)
}

/// The fills of `gaps` of `samples[frame][marker]` (marker-set order) at `rate_hz`:
/// `palm` the palm markers, `fingers` the digit markers present, `digit_of` each marker's
/// digit ([`digit_numbers`]). One [`Filler`] per pass ([`FillParams::passes`]): each after
/// the first refills each gap during which another marker was missing, reading the previous
/// pass's fills of the other gaps as inputs (the gap's own marker stays hidden). `None`:
/// nothing could predict the gap. The gaps of a pass are independent and filled in parallel
/// (rayon; the fills are the same, bit for bit, on any number of threads).
pub fn fill_gaps(
    samples: &[Vec<Option<DVec3>>],
    rate_hz: f64,
    palm: &[usize],
    fingers: &[usize],
    digit_of: &[Option<usize>],
    params: &FillParams,
    gaps: &[Gap],
) -> Vec<Option<Prediction>> {
    let (reading, toggles) = toggle::reading(samples, params);
    let samples = &reading[..];
    let first = Filler::new(samples, rate_hz, palm, fingers, params.clone()).with_digits(digit_of);
    let mut fills: Vec<Option<Prediction>> = gaps.par_iter().map(|g| first.fill_gap(g)).collect();
    for _ in 1..params.passes {
        let mut support = samples.to_vec();
        for (g, f) in gaps.iter().zip(&fills) {
            for (k, p) in g.frames().zip(f.iter().flat_map(|f| &f.positions)) {
                if p.is_finite() {
                    support[k][g.marker] = Some(*p);
                }
            }
        }
        let crowded: Vec<bool> = gaps
            .par_iter()
            .map(|g| {
                g.frames().any(|k| {
                    (0..samples[k].len()).any(|m| m != g.marker && samples[k][m] != support[k][m])
                })
            })
            .collect();
        if !crowded.contains(&true) {
            break;
        }
        // The palm markers unchanged (no gap of theirs filled): the first pass's hand frames.
        let same_palm = gaps
            .iter()
            .zip(&fills)
            .all(|(g, f)| f.is_none() || !palm.contains(&g.marker));
        let next = if same_palm {
            Filler::with_support_like(&first, &support, params.clone())
        } else {
            Filler::with_support(samples, &support, rate_hz, palm, fingers, params.clone())
        }
        .with_digits(digit_of);
        let refilled: Vec<Option<Prediction>> = gaps
            .par_iter()
            .zip(&fills)
            .zip(&crowded)
            .map(|((g, f), &crowded)| match crowded {
                true => next.fill_gap(g).or_else(|| f.clone()),
                false => f.clone(),
            })
            .collect();
        fills = refilled;
    }
    for (g, f) in gaps.iter().zip(&mut fills) {
        if let (Some(f), Some(back)) = (f.as_mut(), toggles.put_back(g)) {
            f.shift(&back);
        }
    }
    estimate::calibrate(&mut fills, params);
    fills
}

/// The palm markers of `set` and its digit markers in the file (`columns`, per marker its
/// sequence column).
fn present_markers(set: &MarkerSet, columns: &[Option<usize>]) -> (Vec<usize>, Vec<usize>) {
    let (palm, fingers) = split_markers(set);
    let present = fingers
        .into_iter()
        .filter(|&i| columns[i].is_some())
        .collect();
    (palm, present)
}

/// The gaps [`fill`] finds in `samples[frame][marker]` (set order; `columns` per marker its
/// sequence column, `None`: not in the file) at `rate_hz`: every gap of a marker in the
/// file, those of them it fills (up to [`FillParams::max_gap_s`] long), and that length in
/// frames.
pub fn gaps_to_fill(
    samples: &[Vec<Option<DVec3>>],
    columns: &[Option<usize>],
    rate_hz: f64,
    params: &FillParams,
) -> (Vec<Gap>, Vec<Gap>, f64) {
    let max_len = (params.max_gap_s * rate_hz).round();
    let all: Vec<Gap> = find_gaps(samples, columns.len())
        .into_iter()
        .filter(|g| columns[g.marker].is_some())
        .collect();
    let short = all
        .iter()
        .copied()
        .filter(|g| g.len as f64 <= max_len)
        .collect();
    (all, short, max_len)
}

/// What [`fill`] reads of a sequence: the set's samples and their gaps.
struct SetReading {
    /// Per marker of the set, its sequence column.
    columns: Vec<Option<usize>>,
    /// `samples[frame][marker]`, set order.
    samples: Vec<Vec<Option<DVec3>>>,
    /// The palm markers.
    palm: Vec<usize>,
    /// The digit markers in the file.
    fingers: Vec<usize>,
    /// Every gap of the markers in the file.
    all: Vec<Gap>,
    /// Those up to `max_len` frames long: the ones [`fill`] fills.
    short: Vec<Gap>,
    /// [`FillParams::max_gap_s`] in frames.
    max_len: f64,
}

impl SetReading {
    /// The set's samples of `seq` and their gaps; an error when no marker of `set` is in it.
    fn of(seq: &MarkerSequence, set: &MarkerSet, params: &FillParams) -> Result<Self, FillError> {
        let (columns, samples) = set_samples(seq, set);
        if columns.iter().all(Option::is_none) {
            return Err(FillError::NoMarkers(set.name.clone()));
        }
        let (palm, fingers) = present_markers(set, &columns);
        let (all, short, max_len) = gaps_to_fill(&samples, &columns, seq.rate_hz(), params);
        Ok(SetReading {
            columns,
            samples,
            palm,
            fingers,
            all,
            short,
            max_len,
        })
    }
}

/// Fills every gap of the markers of `set` in `seq` (matched by name) up to
/// [`FillParams::max_gap_s`], from both sides (see the crate documentation). Observed
/// samples and markers outside the set are untouched; every filled sample is flagged
/// computed. Deterministic.
pub fn fill(
    seq: &MarkerSequence,
    set: &MarkerSet,
    params: &FillParams,
) -> Result<Filled, FillError> {
    params.check().map_err(FillError::Params)?;
    fill_read(seq, set, params, &SetReading::of(seq, set, params)?)
}

/// [`fill`] of what it read of `seq` (`r`).
fn fill_read(
    seq: &MarkerSequence,
    set: &MarkerSet,
    params: &FillParams,
    r: &SetReading,
) -> Result<Filled, FillError> {
    let (columns, max_len) = (&r.columns, r.max_len);
    let fills = fill_gaps(
        &r.samples,
        seq.rate_hz(),
        &r.palm,
        &r.fingers,
        &digit_numbers(set),
        params,
        &r.short,
    );
    let mut fills = r.short.iter().zip(fills);
    let mut out = seq.clone();
    let mut gaps = Vec::new();
    // A marker of the file never seen is listed as one gap over the whole file.
    let never_seen = (0..columns.len())
        .filter(|&m| columns[m].is_some() && r.samples.iter().all(|f| f[m].is_none()))
        .map(|marker| Gap {
            start: 0,
            marker,
            len: r.samples.len(),
        });
    let mut listed: Vec<Gap> = r.all.iter().copied().chain(never_seen).collect();
    listed.sort();
    for gap in listed {
        let Some(col) = columns[gap.marker] else {
            continue;
        };
        let mut report = FilledGap {
            marker: set.markers[gap.marker].name.clone(),
            first_frame: gap.start,
            len: gap.len,
            method: None,
            estimated_error_mm: None,
            reason: None,
        };
        // `find_gaps` lists no gap of a marker never seen: a gap over the whole file is one.
        if gap.len == r.samples.len() {
            report.reason = Some("never observed in the file: nothing to fill it from".into());
        } else if gap.len as f64 > max_len {
            report.reason = Some(format!("longer than the maximum gap ({} frames)", max_len));
        } else {
            let fill = fills.next().and_then(|(g, f)| f.filter(|_| *g == gap));
            match fill {
                Some(p) => {
                    for (k, pos) in gap.frames().zip(&p.positions) {
                        if pos.is_finite() {
                            out.set_sample(k, col, Some(pos.to_array()), true)?;
                        }
                    }
                    report.method = Some(p.method);
                    report.estimated_error_mm = p.estimated_error_mm;
                }
                None => report.reason = Some("no method could predict it".into()),
            }
        }
        gaps.push(report);
    }
    Ok(Filled {
        sequence: out,
        gaps,
    })
}

/// Index of the first finger joint angle among the 27 DOF (the six before are the wrist
/// pose, which [`smooth_joint_angles`] leaves alone).
pub const FIRST_JOINT_DOF: usize = 6;

/// Low-passes every finger joint angle of `postures` (one per frame at `rate_hz`) zero-phase
/// ([`smooth::Biquad::filtfilt`]: second-order Butterworth forward and backward) with
/// cut-off `cutoff_hz`; the wrist pose is not filtered. A one-line reason when the cut-off
/// is not in `(0, rate_hz / 2)`.
pub fn smooth_joint_angles<'p>(
    postures: impl IntoIterator<Item = &'p mut handpose_kinematics::Posture>,
    rate_hz: f64,
    cutoff_hz: f64,
) -> Result<(), String> {
    let mut postures: Vec<&mut handpose_kinematics::Posture> = postures.into_iter().collect();
    let f = smooth::Biquad::butterworth_lowpass(cutoff_hz, rate_hz).ok_or_else(|| {
        format!(
            "the smoothing cut-off must be above 0 and below half the frame rate ({} Hz), got {cutoff_hz} Hz",
            rate_hz / 2.0
        )
    })?;
    let dofs: Vec<[f64; 27]> = postures.iter().map(|p| p.to_dof()).collect();
    let mut out = dofs.clone();
    for j in FIRST_JOINT_DOF..27 {
        let mut x: Vec<f64> = dofs.iter().map(|d| d[j]).collect();
        f.filtfilt(&mut x);
        for (o, v) in out.iter_mut().zip(x) {
            o[j] = v;
        }
    }
    for (p, d) in postures.iter_mut().zip(&out) {
        p.digits = handpose_kinematics::Posture::from_dof(d).digits;
    }
    Ok(())
}
