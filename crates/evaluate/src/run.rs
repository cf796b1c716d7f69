//! The whole measurement: inject, track, score, compare.

use handpose_fill::FillParams;
use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{Attachment, Digit, HandModel, KinematicsError, MarkerSet};
use handpose_markers::{MarkerSequence, SequenceError};
use handpose_tracking::{TrackerParams, TrackingError};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::baselines::{BaselineParams, Baselines, Predictions};
use crate::inject::{Gap, apply_gaps, inject_gaps};
use crate::score::{
    GapErrors, Identification, MarkerKind, Summary, doubtful_labels, gap_errors, identification,
    joint_deviation, late_reappearances, wrong_runs,
};
pub(crate) use crate::track::{Run, Setup, track};

/// The random streams of a seed: one ChaCha8 stream per purpose, so that changing one
/// option leaves the other draws unchanged.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Stream {
    Gaps = 1,
    Shuffle = 2,
}

pub(crate) fn stream(seed: u64, which: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(which as u64);
    rng
}

/// Which digit markers may be hidden.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Kinds {
    /// Fingertip markers.
    pub tips: bool,
    /// Phalanx (link) markers.
    pub links: bool,
}

impl Kinds {
    fn allows(&self, k: MarkerKind) -> bool {
        match k {
            MarkerKind::Tip => self.tips,
            MarkerKind::Link => self.links,
        }
    }
}

/// What to measure.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalOptions {
    /// Gaps to inject.
    pub gaps: usize,
    /// Shortest gap, frames (of the decimated sequence).
    pub min_len: usize,
    /// Longest gap, frames (of the decimated sequence).
    pub max_len: usize,
    /// Seed of the gaps and of the shuffling of unlabeled points.
    pub seed: u64,
    /// Keep every `decimate`-th frame before injecting (1: all).
    pub decimate: usize,
    /// Track with the labels of the first frame only: every later frame is an anonymous,
    /// shuffled set of the hand markers' points.
    pub unlabeled: bool,
    /// With `unlabeled`: the points of the file's other markers (not in the marker set) are
    /// in every frame's anonymous set too, as distractors.
    pub distractors: bool,
    /// Which digit markers may be hidden.
    pub kinds: Kinds,
    /// Also score the two-sided baselines.
    pub offline_baselines: bool,
    /// The baselines' parameters.
    pub baselines: BaselineParams,
    /// The parameters of handpose's two-sided fill ([`crate::evaluate_offline`]).
    pub fill: FillParams,
    /// The tracker's parameters.
    pub tracker: TrackerParams,
}

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions {
            gaps: 50,
            min_len: 3,
            max_len: 30,
            seed: 0,
            decimate: 1,
            unlabeled: false,
            distractors: false,
            kinds: Kinds {
                tips: true,
                links: true,
            },
            offline_baselines: false,
            baselines: BaselineParams::default(),
            fill: FillParams::default(),
            tracker: TrackerParams::default(),
        }
    }
}

impl EvalOptions {
    /// A one-line error when an option is out of range (the gap lengths, the decimation,
    /// the marker kinds, the baselines' constants): what [`evaluate`] refuses before it reads
    /// the file, so that a caller can check it up front.
    pub fn check(&self) -> Result<(), EvalError> {
        if self.min_len == 0 || self.max_len < self.min_len {
            return Err(EvalError::Options(format!(
                "gap lengths must satisfy 1 <= min-len <= max-len, got {}..{}",
                self.min_len, self.max_len
            )));
        }
        if self.decimate == 0 {
            return Err(EvalError::Options("--decimate must be at least 1".into()));
        }
        if !(self.kinds.tips || self.kinds.links) {
            return Err(EvalError::Options(
                "no marker kind to hide (tips, links)".into(),
            ));
        }
        let b = &self.baselines;
        if !(b.velocity_time_constant_s > 0.0
            && b.velocity_time_constant_s.is_finite()
            && b.blend_time_constant_s > 0.0
            && b.offset_time_constant_s > 0.0
            && b.ridge_mm2 >= 0.0
            && b.ridge_mm2.is_finite())
        {
            return Err(EvalError::Options(
                "baseline time constants must be positive and finite, the ridge penalty >= 0"
                    .into(),
            ));
        }
        Ok(())
    }
}

/// Everything [`evaluate`] can refuse; one line each.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// An option out of range.
    #[error("{0}")]
    Options(String),
    /// The file has none of the marker set's digit markers of the kinds asked for.
    #[error("no {kinds} marker of the marker set {set} in the file (its markers: {names})")]
    NoCandidates {
        /// `tip`, `link` or `tip or link`.
        kinds: String,
        /// The marker set.
        set: String,
        /// The file's markers (shortened).
        names: String,
    },
    /// No gap of the asked lengths fits where the markers were observed.
    #[error(
        "no gap of {min_len}-{max_len} frames fits where a candidate marker is observed (with an observed frame either side) in {frames} frames"
    )]
    NoGaps {
        /// Shortest length.
        min_len: usize,
        /// Longest length.
        max_len: usize,
        /// Frames of the (decimated) sequence.
        frames: usize,
    },
    /// Decimation.
    #[error("{0}")]
    Sequence(#[from] SequenceError),
    /// The tracker refused the data or the model.
    #[error("tracking: {0}")]
    Tracking(#[from] TrackingError),
    /// The model or the marker set is invalid (the fill's model chains could not be made).
    #[error("model: {0}")]
    Model(#[from] KinematicsError),
    /// The fill refused the data (`evaluate --offline`'s joints, filled as `track --offline`
    /// fills).
    #[error("fill: {0}")]
    Fill(#[from] handpose_fill::FillError),
}

/// One injected gap in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GapReport {
    /// Marker name.
    pub marker: String,
    /// Tip or link.
    pub kind: MarkerKind,
    /// First hidden frame (of the decimated sequence).
    pub start: usize,
    /// Hidden frames.
    pub len: usize,
    /// The tracker's mean error over the gap's predicted frames, mm (`null`: none).
    pub tracker_mm: f64,
    /// Each causal baseline's mean error over the gap, mm, in the order of
    /// [`Evaluation::baselines`].
    pub baselines_mm: Vec<f64>,
}

/// How many wrong-label runs an [`Evaluation`] lists.
pub const WRONG_RUNS_LISTED: usize = 10;

/// A run of a wrong label in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WrongRunReport {
    /// The marker that carried the wrong point.
    pub marker: String,
    /// First frame.
    pub start: usize,
    /// Frames.
    pub len: usize,
    /// Whose point it took in its first frame (`null`: a distractor's).
    pub took: Option<String>,
}

/// How many late reappearances an [`Evaluation`] lists.
pub const LATE_LISTED: usize = 20;

/// A reappearance not identified in its first frame, in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LateReport {
    /// The marker.
    pub marker: String,
    /// The frame it reappeared in.
    pub frame: usize,
}

/// A predictor's name and its errors.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scored {
    /// The predictor.
    pub name: String,
    /// Its errors over the injected gaps.
    pub error_mm: GapErrors,
    /// Its error over the hidden frames the tracker predicted (the tracker's statistics are
    /// over those alone; they differ from `error_mm.all` when the tracker gave up on some).
    pub on_tracker_frames_mm: Summary,
}

/// The result of [`evaluate`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// Frames evaluated (after decimation).
    pub frames: usize,
    /// Their rate, Hz.
    pub rate_hz: f64,
    /// Decimation factor.
    pub decimate: usize,
    /// Seed.
    pub seed: u64,
    /// Unlabeled run.
    pub unlabeled: bool,
    /// Unlabeled with the file's other markers as distractors.
    pub distractors: bool,
    /// Distractor points per frame (the file's markers outside the set), when used.
    pub distractor_markers: usize,
    /// The marker set.
    pub markerset: String,
    /// Gaps asked for.
    pub gaps_requested: usize,
    /// The gaps injected.
    pub gaps: Vec<GapReport>,
    /// Whether the back-of-hand frame exists (three palm markers); without, the baselines'
    /// "hand frame" is the world.
    pub hand_frame: bool,
    /// Identification in the tracked run with gaps (frames after the first).
    pub identification: Identification,
    /// The longest runs of a wrong label (at most [`WRONG_RUNS_LISTED`]), longest first.
    pub wrong_runs: Vec<WrongRunReport>,
    /// The reappearances not identified in their first frame (at most [`LATE_LISTED`]), by
    /// frame.
    pub late_reappearances: Vec<LateReport>,
    /// The tracker's predicted positions of the hidden markers.
    pub tracker: GapErrors,
    /// Per hidden frame, the mean absolute deviation over the gapped digit's angles from the
    /// same file tracked without the injected gaps, degrees.
    pub joint_deviation_deg: Summary,
    /// The causal baselines on the same corrupted data.
    pub baselines: Vec<Scored>,
    /// The two-sided baselines (with [`EvalOptions::offline_baselines`]).
    pub offline_baselines: Vec<Scored>,
}

/// The kind of each marker of the set (`None`: palm marker).
pub fn marker_kinds(set: &MarkerSet) -> Vec<Option<MarkerKind>> {
    set.markers
        .iter()
        .map(|m| match m.attach {
            Attachment::Palm { .. } => None,
            Attachment::Tip(_) => Some(MarkerKind::Tip),
            Attachment::Link { .. } => Some(MarkerKind::Link),
        })
        .collect()
}

/// The data of one measurement: the (decimated) sequence in set order, the gaps and the
/// corrupted copy.
pub(crate) struct Prepared {
    pub(crate) seq: MarkerSequence,
    pub(crate) n: usize,
    pub(crate) rate: f64,
    pub(crate) columns: Vec<Option<usize>>,
    pub(crate) kinds: Vec<Option<MarkerKind>>,
    pub(crate) truth: Vec<Vec<Option<DVec3>>>,
    pub(crate) gaps: Vec<Gap>,
    pub(crate) corrupted: Vec<Vec<Option<DVec3>>>,
}

/// Checks the options, decimates, and injects the gaps (steps 1 and 2 of the protocol).
pub(crate) fn prepare(
    seq: &MarkerSequence,
    set: &MarkerSet,
    opts: &EvalOptions,
) -> Result<Prepared, EvalError> {
    opts.check()?;
    let seq = if opts.decimate > 1 {
        seq.decimate(opts.decimate)?
    } else {
        seq.clone()
    };
    let n = seq.frame_count();
    let rate = seq.rate_hz();
    let (columns, truth) = handpose_fill::set_samples(&seq, set);
    let kinds = marker_kinds(set);
    let candidates: Vec<usize> = (0..set.markers.len())
        .filter(|&i| columns[i].is_some() && kinds[i].is_some_and(|k| opts.kinds.allows(k)))
        .collect();
    if candidates.is_empty() {
        return Err(EvalError::NoCandidates {
            kinds: match (opts.kinds.tips, opts.kinds.links) {
                (true, true) => "tip or link",
                (true, false) => "tip",
                _ => "link",
            }
            .into(),
            set: set.name.clone(),
            names: seq.names_summary(),
        });
    }
    let gaps = inject_gaps(
        &truth,
        &candidates,
        opts.gaps,
        opts.min_len,
        opts.max_len,
        &mut stream(opts.seed, Stream::Gaps),
    );
    if gaps.is_empty() && opts.gaps > 0 {
        return Err(EvalError::NoGaps {
            min_len: opts.min_len,
            max_len: opts.max_len,
            frames: n,
        });
    }
    let corrupted = apply_gaps(&truth, &gaps);
    Ok(Prepared {
        seq,
        n,
        rate,
        columns,
        kinds,
        truth,
        gaps,
        corrupted,
    })
}

/// The file's other markers' points per frame (the distractors of an unlabeled run), and
/// how many markers they are.
fn distractor_points(seq: &MarkerSequence, columns: &[Option<usize>]) -> (Vec<Vec<DVec3>>, usize) {
    let cols: Vec<usize> = (0..seq.marker_count())
        .filter(|c| !columns.contains(&Some(*c)))
        .collect();
    let points = (0..seq.frame_count())
        .map(|k| {
            let f = seq.frame(k);
            cols.iter()
                .filter_map(|&c| f[c].map(DVec3::from_array))
                .collect()
        })
        .collect();
    (points, cols.len())
}

/// What a tracked run predicted for each hidden frame of each gap.
fn tracked_predictions(gaps: &[Gap], run: &Run) -> Predictions {
    gaps.iter()
        .map(|g| {
            g.frames()
                .map(|k| {
                    run.estimates[k].markers[g.marker]
                        .position
                        .map(DVec3::from_array)
                })
                .collect()
        })
        .collect()
}

/// The joint angles of every frame of a tracked run.
pub(crate) fn run_dofs(r: &Run) -> Vec<[f64; 27]> {
    r.estimates.iter().map(|e| e.posture.to_dof()).collect()
}

/// The mean error of one gap's predictions against `truth`, mm (NaN: none predicted).
pub(crate) fn gap_mean(truth: &[Vec<Option<DVec3>>], g: &Gap, p: &[Option<DVec3>]) -> f64 {
    let e: Vec<f64> = g
        .frames()
        .zip(p)
        .filter_map(|(k, p)| Some((p.as_ref()? - truth[k][g.marker]?).length()))
        .collect();
    Summary::of(&e).mean
}

/// Injects gaps into `seq` (the user's labeled recording; markers named as in `set`),
/// tracks it with `model`, and scores identification, the predicted hidden markers, the
/// joint angles against the same data tracked without the injected gaps, and the baselines
/// on the same corrupted data. Deterministic given the options.
pub fn evaluate(
    seq: &MarkerSequence,
    model: &HandModel,
    set: &MarkerSet,
    opts: &EvalOptions,
) -> Result<Evaluation, EvalError> {
    let Prepared {
        seq,
        n,
        rate,
        columns,
        kinds,
        truth,
        gaps,
        corrupted,
    } = prepare(seq, set, opts)?;
    let (others, distractor_markers) = if opts.unlabeled && opts.distractors {
        let (p, m) = distractor_points(&seq, &columns);
        (Some(p), m)
    } else {
        (None, 0)
    };
    let setup = Setup {
        model,
        set,
        config: &opts.tracker,
        rate_hz: rate,
        unlabeled: opts.unlabeled,
        others: others.as_deref(),
    };
    let gapped = track(&setup, &corrupted, &mut stream(opts.seed, Stream::Shuffle))?;
    let clean = track(&setup, &truth, &mut stream(opts.seed, Stream::Shuffle))?;

    let visible: Vec<Vec<bool>> = corrupted
        .iter()
        .map(|f| f.iter().map(Option::is_some).collect())
        .collect();
    let digit_of: Vec<Option<Digit>> = set.markers.iter().map(|m| m.attach.digit()).collect();
    let doubtful = doubtful_labels(&truth, &kinds, &digit_of);
    let identification = identification(&visible, &doubtful, &gapped.given, 1);
    let name = |i: usize| set.markers[i].name.clone();
    let wrong_runs = wrong_runs(&gapped.given, &doubtful, 1)
        .into_iter()
        .take(WRONG_RUNS_LISTED)
        .map(|r| WrongRunReport {
            marker: name(r.marker),
            start: r.start,
            len: r.len,
            took: r.took.map(name),
        })
        .collect();
    let late_reappearances = late_reappearances(&visible, &doubtful, &gapped.given, 1)
        .into_iter()
        .take(LATE_LISTED)
        .map(|(frame, i)| LateReport {
            marker: name(i),
            frame,
        })
        .collect();
    let predicted = tracked_predictions(&gaps, &gapped);
    let tracker = gap_errors(&gaps, &kinds, &truth, &predicted);
    let joint_deviation_deg =
        joint_deviation(&gaps, &digit_of, &run_dofs(&gapped), &run_dofs(&clean));
    let compared = compare_baselines(
        set,
        opts,
        &Scoring {
            rate,
            columns: &columns,
            kinds: &kinds,
            truth: &truth,
            gaps: &gaps,
            corrupted: &corrupted,
            predicted: &predicted,
        },
    );
    Ok(Evaluation {
        frames: n,
        rate_hz: rate,
        decimate: opts.decimate,
        seed: opts.seed,
        unlabeled: opts.unlabeled,
        distractors: opts.unlabeled && opts.distractors,
        distractor_markers,
        markerset: set.name.clone(),
        gaps_requested: opts.gaps,
        gaps: compared.gaps,
        hand_frame: compared.hand_frame,
        identification,
        wrong_runs,
        late_reappearances,
        tracker,
        joint_deviation_deg,
        baselines: compared.baselines,
        offline_baselines: compared.offline_baselines,
    })
}

/// What the baselines are scored on: the injected gaps, the truth and the corrupted data
/// (set order), and the tracker's predictions of the hidden frames.
struct Scoring<'a> {
    rate: f64,
    columns: &'a [Option<usize>],
    kinds: &'a [Option<MarkerKind>],
    truth: &'a [Vec<Option<DVec3>>],
    gaps: &'a [Gap],
    corrupted: &'a [Vec<Option<DVec3>>],
    predicted: &'a Predictions,
}

/// The baselines' scores and the per-gap report.
struct Compared {
    gaps: Vec<GapReport>,
    hand_frame: bool,
    baselines: Vec<Scored>,
    offline_baselines: Vec<Scored>,
}

/// Scores the causal (and, with [`EvalOptions::offline_baselines`], the two-sided)
/// baselines on the same gaps, and reports each gap.
fn compare_baselines(set: &MarkerSet, opts: &EvalOptions, s: &Scoring<'_>) -> Compared {
    let palm = set.palm_markers();
    let fingers: Vec<usize> = (0..set.markers.len())
        .filter(|&i| s.kinds[i].is_some() && s.columns[i].is_some())
        .collect();
    let base = Baselines::new(s.corrupted, s.rate, &palm, &fingers, opts.baselines.clone());
    let score = |name: &str, p: &Predictions| {
        let masked: Predictions = p
            .iter()
            .zip(s.predicted)
            .map(|(b, t)| b.iter().zip(t).map(|(b, t)| t.and(*b)).collect())
            .collect();
        Scored {
            name: name.to_string(),
            error_mm: gap_errors(s.gaps, s.kinds, s.truth, p),
            on_tracker_frames_mm: gap_errors(s.gaps, s.kinds, s.truth, &masked).all,
        }
    };
    let causal = base.causal(s.gaps);
    let baselines = causal.iter().map(|(c, p)| score(c.name(), p)).collect();
    let offline_baselines = if opts.offline_baselines {
        base.offline(s.gaps)
            .iter()
            .map(|(c, p)| score(c.name(), p))
            .collect()
    } else {
        Vec::new()
    };
    let gaps = s
        .gaps
        .iter()
        .enumerate()
        .map(|(i, g)| GapReport {
            marker: set.markers[g.marker].name.clone(),
            kind: s.kinds[g.marker].unwrap_or(MarkerKind::Tip),
            start: g.start,
            len: g.len,
            tracker_mm: gap_mean(s.truth, g, &s.predicted[i]),
            baselines_mm: causal
                .iter()
                .map(|(_, p)| gap_mean(s.truth, g, &p[i]))
                .collect(),
        })
        .collect();
    Compared {
        gaps,
        hand_frame: base.hand_frames().available,
        baselines,
        offline_baselines,
    }
}
