//! [`track`]: the tracker over every frame of a sequence, labeled, unlabeled or offline.

use std::time::{Duration, Instant};

use handpose_fill::FillParams;
use handpose_kinematics::{Hand, HandModel, MarkerSet};
use handpose_markers::{MarkerSequence, Sample, SequenceError};
use handpose_tracking::{
    IkMode, MarkerStatus, PoseEstimate, Tracker, TrackerParams, TrackingError,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::PipelineError;
use super::stream::FrameStream;

/// Options of [`track`].
#[derive(Debug, Clone, Default)]
pub struct TrackOptions {
    /// Trust the labels of the first frame only; every later frame is the anonymous set of
    /// all its points (every column, hand marker or not), shuffled.
    pub unlabeled: bool,
    /// The tracker's parameters (IK mode, assignment, seed...).
    pub config: TrackerParams,
    /// Offline (two-sided) estimate: every gap of the set's markers is filled from both
    /// sides first ([`handpose_fill::fill`], default parameters), and the filled file is
    /// tracked labeled. Needs labels (not with `unlabeled`).
    pub offline: bool,
    /// With `offline`: the cut-off of a zero-phase low-pass of the finger joint angles, Hz
    /// ([`handpose_fill::smooth_joint_angles`]).
    pub smooth_hz: Option<f64>,
    /// With `offline`: the longest gap filled, s (`None`: [`FillParams`]' 1 s); a longer one
    /// is left to the tracker's causal prediction.
    pub max_gap_s: Option<f64>,
}

/// The result of [`track`].
#[derive(Debug, Clone)]
pub struct Tracked {
    /// The model tracked with, compiled for kinematics (its digit tables fitted once, for
    /// the report and the outputs: [`Hand::model`] is the model).
    pub hand: Hand,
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

impl Tracked {
    /// The set's markers as this unlabeled run identified them (what `handpose fill --unlabeled`
    /// fills): per frame, the observed point
    /// the tracker gave each marker (its source column's sample), under the set's names;
    /// then the input's (`seq`, the sequence tracked) columns not named as a marker of the set, untouched.
    pub fn identified_sequence(
        &self,
        seq: &MarkerSequence,
    ) -> Result<MarkerSequence, SequenceError> {
        let tracked = self;
        let set = &tracked.markerset;
        let others: Vec<usize> = (0..seq.marker_count())
            .filter(|&c| !set.markers.iter().any(|m| m.name == seq.names()[c]))
            .collect();
        let mut names: Vec<String> = set.markers.iter().map(|m| m.name.clone()).collect();
        names.extend(others.iter().map(|&c| seq.names()[c].clone()));
        let mut out = MarkerSequence::new(names, seq.rate_hz())?;
        out.set_first_frame_in_file(seq.first_frame_in_file());
        let sources = tracked.sources.as_deref();
        for (k, e) in tracked.estimates.iter().enumerate() {
            let frame = seq.frame(k);
            let mut row: Vec<Option<[f64; 3]>> = e
                .markers
                .iter()
                .enumerate()
                .map(|(i, m)| {
                    // Frame 0 is given labeled: its points are the set's own columns.
                    let col = match m.point {
                        Some(p) => *sources?.get(k)?.get(p)?,
                        None if k == 0 => tracked.columns[i]?,
                        None => return None,
                    };
                    (m.status == MarkerStatus::Observed)
                        .then(|| frame.get(col).copied().flatten())
                        .flatten()
                })
                .collect();
            row.extend(others.iter().map(|&c| frame[c]));
            out.push_frame(&row)?;
        }
        Ok(out)
    }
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
    if seq.frame_count() == 0 && !opts.offline {
        return Err(PipelineError::Empty);
    }
    let hand = Hand::new(model.clone()).map_err(TrackingError::from)?;
    track_compiled(seq, &hand, set, opts, &mut |done, _| progress(done))
}

/// [`track`] with the model already compiled (`hand`, [`Hand::new`] of the model: e.g.
/// while the marker file was being read). `on_frames` is called after each frame with the
/// number of frames done and the estimates final so far (in frame order): all of them, but
/// with [`TrackOptions::offline`] (whose estimates are changed after the tracking) none
/// until the last call, which has all of them.
pub fn track_compiled(
    seq: &MarkerSequence,
    hand: &Hand,
    set: &MarkerSet,
    opts: &TrackOptions,
    on_frames: &mut dyn FnMut(usize, &[PoseEstimate]),
) -> Result<Tracked, PipelineError> {
    if opts.offline {
        let n = seq.frame_count();
        let t = track_offline(seq, hand, set, opts, &mut |k| {
            if k < n {
                on_frames(k, &[]);
            }
        })?;
        on_frames(n, &t.estimates);
        return Ok(t);
    }
    if seq.frame_count() == 0 {
        return Err(PipelineError::Empty);
    }
    let mut frames = SequenceFrames { seq, next: 0 };
    track_source(
        &mut frames,
        seq,
        seq.frame_count(),
        hand,
        set,
        opts,
        on_frames,
    )
}

/// [`track_compiled`] of the frames of `stream`, a marker file's as it is read (the
/// sequence of its [`FrameStream::skeleton`]'s names and rate): the same run, started
/// before the file is read whole (the stream is dropped at its end). The run ends early when the stream does (a reading that
/// failed: its error is the reader's to give). With [`TrackOptions::offline`] (which needs
/// every frame first) the stream is read to its end first.
pub fn track_stream(
    mut stream: FrameStream<'_>,
    hand: &Hand,
    set: &MarkerSet,
    opts: &TrackOptions,
    on_frames: &mut dyn FnMut(usize, &[PoseEstimate]),
) -> Result<Tracked, PipelineError> {
    let skeleton = stream.skeleton().clone();
    if opts.offline {
        let seq = stream.collect()?;
        return track_compiled(&seq, hand, set, opts, on_frames);
    }
    let n = stream.frames();
    if n == 0 {
        return Err(PipelineError::Empty);
    }
    track_source(&mut stream, &skeleton, n, hand, set, opts, on_frames)
}

/// The frames a run tracks, in order.
pub(super) trait Frames {
    /// The next frame's samples (one per column), `None` after the last.
    fn next_frame(&mut self) -> Option<&[Sample]>;
}

/// The frames of a sequence.
struct SequenceFrames<'a> {
    seq: &'a MarkerSequence,
    next: usize,
}

impl Frames for SequenceFrames<'_> {
    fn next_frame(&mut self) -> Option<&[Sample]> {
        let k = self.next;
        self.next += 1;
        (k < self.seq.frame_count()).then(|| self.seq.frame(k))
    }
}

/// The run of [`track_compiled`] over `frames`, `n` frames (fewer when `frames` ends
/// first) of the columns and rate of `names` (a sequence with those, frames or not).
fn track_source(
    frames: &mut dyn Frames,
    names: &MarkerSequence,
    n: usize,
    hand: &Hand,
    set: &MarkerSet,
    opts: &TrackOptions,
    on_frames: &mut dyn FnMut(usize, &[PoseEstimate]),
) -> Result<Tracked, PipelineError> {
    let columns = handpose_tracking::marker_columns(set, names)?;
    let start = Instant::now();
    let tracker = Tracker::with_hand(hand.clone(), set.clone(), opts.config.clone())?;
    let shuffle = opts.unlabeled.then_some(opts.config.seed);
    let rate = names.rate_hz();
    let (estimates, sources) =
        track_frames(tracker, frames, n, rate, &columns, shuffle, on_frames)?;
    Ok(Tracked {
        hand: hand.clone(),
        markerset: set.clone(),
        rate_hz: rate,
        estimates,
        columns,
        sources,
        mode: opts.config.mode,
        elapsed: start.elapsed(),
        up_axis: None,
        offline: None,
    })
}

/// The labeled run of `seq` by `hand` (as [`handpose_tracking::track_labeled`] with the
/// model compiled already).
pub(super) fn track_labeled_compiled(
    hand: &Hand,
    set: &MarkerSet,
    seq: &MarkerSequence,
    config: &TrackerParams,
) -> Result<Vec<PoseEstimate>, TrackingError> {
    let columns = handpose_tracking::marker_columns(set, seq)?;
    let tracker = Tracker::with_hand(hand.clone(), set.clone(), config.clone())?;
    let n = seq.frame_count();
    let mut frames = SequenceFrames { seq, next: 0 };
    let rate = seq.rate_hz();
    Ok(track_frames(
        tracker,
        &mut frames,
        n,
        rate,
        &columns,
        None,
        &mut |_, _| {},
    )?
    .0)
}

/// What [`track_frames`] returns: the estimates and, unlabeled, per frame the source
/// column of each point.
type Run = (Vec<PoseEstimate>, Option<Vec<Vec<usize>>>);

/// Every frame of `frames` (`n` of them, or fewer when it ends first; at `rate` Hz)
/// through `tracker`, calling `on_frames` with the number of frames
/// done and the estimates so far after each. Labeled (each marker's sample from its column) or, with `shuffle` (the
/// tracker's seed), frame 0 labeled and every later frame its points shuffled (seeded
/// from the seed), with per frame the source column of each point given.
fn track_frames(
    mut tracker: Tracker,
    frames: &mut dyn Frames,
    n: usize,
    rate: f64,
    columns: &[Option<usize>],
    shuffle: Option<u64>,
    on_frames: &mut dyn FnMut(usize, &[PoseEstimate]),
) -> Result<Run, TrackingError> {
    let mut estimates = Vec::with_capacity(n.min(1 << 20));
    let mut sources = shuffle.map(|_| Vec::with_capacity(n));
    let mut labeled = vec![None; columns.len()];
    let mut rng = ChaCha8Rng::seed_from_u64(shuffle.unwrap_or(0) ^ 0x5EED_0FA1_15E7);
    let mut points: Vec<[f64; 3]> = Vec::new();
    let mut src: Vec<usize> = Vec::new();
    for k in 0..n {
        let Some(frame) = frames.next_frame() else {
            break;
        };
        // (MarkerSequence::time_s.)
        let t = k as f64 / rate;
        let est = match sources.as_mut() {
            Some(sources) if k > 0 => {
                shuffled_points(frame, &mut rng, &mut points, &mut src);
                sources.push(src.clone());
                tracker.push_unlabeled(t, &points)?
            }
            _ => {
                for (s, c) in labeled.iter_mut().zip(columns) {
                    *s = c.and_then(|c| frame.get(c).copied().flatten());
                }
                if let Some(sources) = sources.as_mut() {
                    sources.push(columns.iter().map(|c| c.unwrap_or(usize::MAX)).collect());
                }
                tracker.push_labeled(t, &labeled)?
            }
        };
        estimates.push(est);
        on_frames(k + 1, &estimates);
    }
    Ok((estimates, sources))
}

/// [`track`] with [`TrackOptions::offline`]: fills the gaps from both sides, tracks the
/// filled file causally with the samples the fill's despike moved where it moved them
/// ([`handpose_fill::fill_for_tracking`]), marks the filled samples predicted, lists the
/// moved ones (kept observed at their recorded position) and smooths the joint angles if
/// asked.
fn track_offline(
    seq: &MarkerSequence,
    hand: &Hand,
    set: &MarkerSet,
    opts: &TrackOptions,
    progress: &mut dyn FnMut(usize),
) -> Result<Tracked, PipelineError> {
    let with_model = FillParams::with_model(hand.model(), set)?;
    let params = FillParams {
        max_gap_s: opts.max_gap_s.unwrap_or(with_model.max_gap_s),
        ..with_model
    };
    let input =
        handpose_fill::fill_for_tracking(seq, set, &params, opts.unlabeled, opts.smooth_hz)?;
    let causal = TrackOptions {
        offline: false,
        smooth_hz: None,
        max_gap_s: None,
        ..opts.clone()
    };
    let mut t = track_compiled(&input.sequence, hand, set, &causal, &mut |k, _| progress(k))?;
    for (k, e) in t.estimates.iter_mut().enumerate() {
        for (m, c) in e.markers.iter_mut().zip(&t.columns) {
            if c.is_some_and(|c| input.sequence.is_computed(k, c)) {
                m.status = MarkerStatus::Predicted;
            }
        }
    }
    // The samples fitted where the offline reading moved them stay observed, at their
    // recorded position (the markers.csv contract: an observed position is the input
    // point); report.json lists them as `corrected` events.
    let mut corrected = Vec::new();
    for &(k, c) in &input.corrected {
        let e = &mut t.estimates[k];
        for (i, m) in e.markers.iter_mut().enumerate() {
            if t.columns[i] == Some(c) && m.status == MarkerStatus::Observed {
                m.position = seq.sample(k, c);
                corrected.push((k, i));
            }
        }
    }
    if let Some(hz) = opts.smooth_hz {
        let postures = t.estimates.iter_mut().map(|e| &mut e.posture);
        handpose_fill::smooth_joint_angles(postures, seq.rate_hz(), hz)
            .map_err(handpose_fill::FillError::Params)?;
    }
    let mut info = handpose_fill::OfflineInfo::of(&input, opts.smooth_hz, params.max_gap_s);
    info.corrected = corrected;
    t.offline = Some(info);
    Ok(t)
}

/// The frame's present points in `points` and their columns in `src`, both in one random
/// order (Fisher–Yates): the order of the points says nothing.
fn shuffled_points(
    frame: &[Option<[f64; 3]>],
    rng: &mut ChaCha8Rng,
    points: &mut Vec<[f64; 3]>,
    src: &mut Vec<usize>,
) {
    points.clear();
    src.clear();
    for (c, s) in frame.iter().enumerate() {
        if let Some(p) = s {
            points.push(*p);
            src.push(c);
        }
    }
    for i in (1..points.len()).rev() {
        let j = rng.random_range(0..=i);
        points.swap(i, j);
        src.swap(i, j);
    }
}
