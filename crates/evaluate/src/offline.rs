//! `handpose evaluate --offline`: the two-sided fill of `handpose fill` scored beside the
//! two-sided baselines on the same injected gaps (no tracking).

use std::fmt::{self, Display};

use handpose_fill::{
    FillParams, Member, Method, Prediction, digit_numbers, fill_for_tracking, fill_gaps,
    gaps_to_fill, set_samples, split_markers,
};
use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{Digit, HandModel, MarkerSet};
use handpose_markers::MarkerSequence;
use serde::Serialize;

use crate::baselines::{Baselines, Predictions};
use crate::inject::Gap;
use crate::run::{
    EvalError, EvalOptions, Prepared, Setup, Stream, gap_mean, prepare, run_dofs, stream, track,
};
use crate::score::{GapErrors, MarkerKind, Summary, gap_errors, joint_deviation};
use crate::table::{Protocol, header, row, used_buckets, write_protocol_header};
use crate::track::Run;

/// The name of handpose's own fill in the offline table.
pub const FILL_NAME: &str = "handpose fill";

/// A reconstruction step in the truth: the recorded distance between a marker and its
/// digit's other marker changing by more than this from one frame to the next, mm (a digit
/// flexing at its fastest changes it by a few tenths of a millimetre per 10 ms frame).
pub const TRUTH_STEP_MM: f64 = 1.5;

/// The least frame rate at which [`TRUTH_STEP_MM`] is looked for, Hz: between the samples
/// of a slower file the digit's own motion may change the distance as much.
pub const TRUTH_STEP_MIN_RATE_HZ: f64 = 50.0;

/// One injected gap in the offline report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OfflineGap {
    /// Marker name.
    pub marker: String,
    /// Tip or link.
    pub kind: MarkerKind,
    /// First hidden frame (of the decimated sequence).
    pub start: usize,
    /// Hidden frames.
    pub len: usize,
    /// The method the fill chose.
    pub method: Option<Method>,
    /// The fill's own error estimate ([`Prediction::estimated_error_mm`]), mm.
    pub estimated_error_mm: Option<f64>,
    /// The fill's mean error over the gap, mm.
    pub fill_mm: f64,
    /// Each two-sided baseline's mean error over the gap, mm, in the order of
    /// [`OfflineEvaluation::baselines`].
    pub baselines_mm: Vec<f64>,
    /// Whether the truth holds a reconstruction step in the gap or at its ends
    /// ([`TRUTH_STEP_MM`]; `None` below [`TRUTH_STEP_MIN_RATE_HZ`] or for a marker alone on
    /// its digit).
    pub truth_step: Option<bool>,
    /// The members of the fill's mix, each scored on the gap (empty when one method filled
    /// it; not in the JSON report).
    #[serde(skip)]
    pub members: Vec<OfflineMember>,
    /// The fill's position per hidden frame, in the world (`None` where it predicted none;
    /// not in the JSON report).
    #[serde(skip)]
    pub positions: Vec<Option<DVec3>>,
}

/// One member of the fill's mix on an injected gap, scored there.
#[derive(Debug, Clone, PartialEq)]
pub struct OfflineMember {
    /// The member, as the fill mixed it.
    pub member: Member,
    /// Its mean error over the gap, mm.
    pub fill_mm: f64,
}

/// A predictor's name and its errors over the injected gaps.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OfflineScored {
    /// The predictor.
    pub name: String,
    /// Its errors.
    pub error_mm: GapErrors,
}

/// The gaps whose truth holds no reconstruction step ([`OfflineGap::truth_step`] false),
/// scored on their own: how much of the error is the recording's own steps, which no
/// two-sided estimate can know.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CleanTruth {
    /// The gaps scored.
    pub gaps: usize,
    /// The share of the hidden frames left out (in gaps with a step).
    pub frames_left_out: f64,
    /// handpose's fill over them.
    pub fill_mm: Summary,
    /// Each two-sided baseline over them, in the order of [`OfflineEvaluation::baselines`].
    pub baselines_mm: Vec<Summary>,
}

/// The result of [`evaluate_offline`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OfflineEvaluation {
    /// Frames evaluated (after decimation).
    pub frames: usize,
    /// Their rate, Hz.
    pub rate_hz: f64,
    /// Decimation factor.
    pub decimate: usize,
    /// Seed of the gaps.
    pub seed: u64,
    /// The marker set.
    pub markerset: String,
    /// Gaps asked for.
    pub gaps_requested: usize,
    /// The gaps injected.
    pub gaps: Vec<OfflineGap>,
    /// Whether the back-of-hand frame exists.
    pub hand_frame: bool,
    /// handpose's two-sided fill ([`FILL_NAME`]).
    pub fill: OfflineScored,
    /// The two-sided baselines, in [`crate::Offline::ALL`] order.
    pub baselines: Vec<OfflineScored>,
    /// Per method the fill chose, how many gaps.
    pub methods: Vec<(Method, usize)>,
    /// Over the gaps, the mean of |estimated − actual| gap error, mm (how good the
    /// estimate in `FILLED.gaps.csv` is).
    pub estimate_error_mm: Summary,
    /// The scores on the gaps whose truth holds no reconstruction step (`None` below
    /// [`TRUTH_STEP_MIN_RATE_HZ`]).
    pub clean_truth: Option<CleanTruth>,
    /// With a model ([`evaluate_offline_tracked`]): per hidden frame, the mean absolute
    /// deviation over the gapped digit's angles of the filled file tracked labeled from the
    /// same file tracked without the injected gaps, degrees.
    pub joint_deviation_deg: Option<Summary>,
}

/// Injects gaps into `seq` exactly as [`crate::evaluate`] does (same seed, same gaps), and
/// scores handpose's two-sided fill ([`EvalOptions::fill`]; every gap filled whatever its
/// length) beside the two-sided baselines. The labels are read from the file (nothing is
/// tracked: [`OfflineEvaluation::joint_deviation_deg`] is `None`; see
/// [`evaluate_offline_tracked`]). Deterministic given the options.
pub fn evaluate_offline(
    seq: &MarkerSequence,
    set: &MarkerSet,
    opts: &EvalOptions,
) -> Result<OfflineEvaluation, EvalError> {
    offline(seq, None, set, opts)
}

/// [`evaluate_offline`], and also the joints: the filled data tracked labeled with `model`
/// (what `handpose track --offline` does) against the same file tracked without the
/// injected gaps, over the gapped digit's angles in the hidden frames
/// ([`OfflineEvaluation::joint_deviation_deg`]).
pub fn evaluate_offline_tracked(
    seq: &MarkerSequence,
    model: &HandModel,
    set: &MarkerSet,
    opts: &EvalOptions,
) -> Result<OfflineEvaluation, EvalError> {
    offline(seq, Some(model), set, opts)
}

/// The fill's parameters: `fill`, with `model`'s chains for `set` when it has none, made as
/// for `handpose fill --model` ([`FillParams::with_model`]; its error is the evaluation's).
fn fill_params(
    fill: &FillParams,
    model: Option<&HandModel>,
    set: &MarkerSet,
) -> Result<FillParams, EvalError> {
    Ok(match (&fill.model, model) {
        (None, Some(m)) => FillParams {
            model: FillParams::with_model(m, set)?.model,
            ..fill.clone()
        },
        _ => fill.clone(),
    })
}

/// The fills of the injected `gaps` of `corrupted` when it is filled as `handpose fill`
/// fills a file (with `params`): the recording's own gaps up to [`FillParams::max_gap_s`]
/// too, whose fills a later pass reads, and every injected gap whatever its length.
fn fill_as_handpose_fill(
    corrupted: &[Vec<Option<DVec3>>],
    rate: f64,
    columns: &[Option<usize>],
    (palm, fingers): (&[usize], &[usize]),
    set: &MarkerSet,
    params: &FillParams,
    gaps: &[Gap],
) -> Vec<Option<Prediction>> {
    let (_, short, _) = gaps_to_fill(corrupted, columns, rate, params);
    let mut every: Vec<Gap> = short.into_iter().chain(gaps.iter().copied()).collect();
    every.sort();
    every.dedup();
    let mut fills = fill_gaps(
        corrupted,
        rate,
        palm,
        fingers,
        &digit_numbers(set),
        params,
        &every,
    );
    gaps.iter()
        .map(|g| every.binary_search(g).ok().and_then(|i| fills[i].take()))
        .collect()
}

fn offline(
    seq: &MarkerSequence,
    model: Option<&HandModel>,
    set: &MarkerSet,
    opts: &EvalOptions,
) -> Result<OfflineEvaluation, EvalError> {
    opts.fill.check().map_err(EvalError::Options)?;
    let Prepared {
        seq: sampled,
        n,
        rate,
        columns,
        kinds,
        truth,
        gaps,
        corrupted,
        ..
    } = prepare(seq, set, opts)?;
    let (palm, fingers) = split_markers(set);
    let fingers: Vec<usize> = fingers
        .into_iter()
        .filter(|&i| columns[i].is_some())
        .collect();
    let params = fill_params(&opts.fill, model, set)?;
    let fills = fill_as_handpose_fill(
        &corrupted,
        rate,
        &columns,
        (&palm, &fingers),
        set,
        &params,
        &gaps,
    );
    let ours: Predictions = gaps
        .iter()
        .zip(&fills)
        .map(|(g, f)| match f {
            Some(p) => p.positions.iter().copied().map(Some).collect(),
            None => vec![None; g.len],
        })
        .collect();
    let base = Baselines::new(&corrupted, rate, &palm, &fingers, opts.baselines.clone());
    let offline = base.offline(&gaps);
    let stepped =
        (rate >= TRUTH_STEP_MIN_RATE_HZ).then(|| truth_steps(&truth, &digit_numbers(set)));
    let reports: Vec<OfflineGap> = gaps
        .iter()
        .enumerate()
        .map(|(i, g)| OfflineGap {
            marker: set.markers[g.marker].name.clone(),
            kind: kinds[g.marker].unwrap_or(MarkerKind::Tip),
            start: g.start,
            len: g.len,
            method: fills[i].as_ref().map(|f| f.method),
            estimated_error_mm: fills[i].as_ref().and_then(|f| f.estimated_error_mm),
            fill_mm: gap_mean(&truth, g, &ours[i]),
            baselines_mm: offline
                .iter()
                .map(|(_, p)| gap_mean(&truth, g, &p[i]))
                .collect(),
            members: member_scores(&truth, g, fills[i].as_ref()),
            positions: ours[i].clone(),
            truth_step: stepped.as_ref().and_then(|s| holds_step(s, g)),
        })
        .collect();
    let joint_deviation_deg = match model {
        Some(model) => Some(filled_joint_deviation(
            model, set, opts, &params, &sampled, &columns, &gaps,
        )?),
        None => None,
    };
    Ok(OfflineEvaluation {
        frames: n,
        rate_hz: rate,
        decimate: opts.decimate,
        seed: opts.seed,
        markerset: set.name.clone(),
        gaps_requested: opts.gaps,
        estimate_error_mm: estimate_error(&reports),
        clean_truth: (stepped.is_some())
            .then(|| clean_truth(&gaps, &reports, &kinds, &truth, &ours, &offline)),
        gaps: reports,
        hand_frame: base.hand_frames().available,
        fill: OfflineScored {
            name: FILL_NAME.into(),
            error_mm: gap_errors(&gaps, &kinds, &truth, &ours),
        },
        baselines: offline
            .iter()
            .map(|(c, p)| OfflineScored {
                name: c.name().into(),
                error_mm: gap_errors(&gaps, &kinds, &truth, p),
            })
            .collect(),
        methods: method_counts(&fills),
        joint_deviation_deg,
    })
}

/// Whether `g`'s truth holds a step of `steps` ([`truth_steps`]) in it or at its ends
/// (`None`: its marker is alone on its digit).
fn holds_step(steps: &[Option<Vec<usize>>], g: &Gap) -> Option<bool> {
    let frames = steps[g.marker].as_ref()?;
    Some(frames.iter().any(|&k| k >= g.start && k <= g.end()))
}

/// Every predictor scored on the gaps whose truth holds no step (`reports[i].truth_step`
/// not `Some(true)`): `ours`, then each of `offline`'s.
fn clean_truth(
    gaps: &[Gap],
    reports: &[OfflineGap],
    kinds: &[Option<MarkerKind>],
    truth: &[Vec<Option<DVec3>>],
    ours: &Predictions,
    offline: &[(crate::Offline, Predictions)],
) -> CleanTruth {
    let keep: Vec<usize> = (0..gaps.len())
        .filter(|&i| reports[i].truth_step != Some(true))
        .collect();
    let kept: Vec<Gap> = keep.iter().map(|&i| gaps[i]).collect();
    let score = |p: &Predictions| {
        let p: Predictions = keep.iter().map(|&i| p[i].clone()).collect();
        gap_errors(&kept, kinds, truth, &p).all
    };
    let hidden: usize = gaps.iter().map(|g| g.len).sum();
    let frames: usize = kept.iter().map(|g| g.len).sum();
    CleanTruth {
        gaps: keep.len(),
        frames_left_out: 1.0 - frames as f64 / hidden.max(1) as f64,
        fill_mm: score(ours),
        baselines_mm: offline.iter().map(|(_, p)| score(p)).collect(),
    }
}

/// Per marker with another marker on its digit (`digit_of`, per marker its digit), the
/// frames `k` at which its distance from that marker in `truth` changed by more than
/// [`TRUTH_STEP_MM`] from frame `k − 1` (both seen in both); `None` for the others.
fn truth_steps(
    truth: &[Vec<Option<DVec3>>],
    digit_of: &[Option<usize>],
) -> Vec<Option<Vec<usize>>> {
    (0..digit_of.len())
        .map(|m| {
            let d = digit_of[m]?;
            let other = (0..digit_of.len()).find(|&o| o != m && digit_of[o] == Some(d))?;
            let dist = |k: usize| Some((truth[k].get(m).copied()?? - truth[k].get(other).copied()??).length());
            Some(
                (1..truth.len())
                    .filter(|&k| matches!((dist(k - 1), dist(k)), (Some(a), Some(b)) if (b - a).abs() > TRUTH_STEP_MM))
                    .collect(),
            )
        })
        .collect()
}

/// The members of `fill`'s mix on the gap `g`, each scored against `truth`.
fn member_scores(
    truth: &[Vec<Option<DVec3>>],
    g: &Gap,
    fill: Option<&Prediction>,
) -> Vec<OfflineMember> {
    fill.iter()
        .flat_map(|f| &f.members)
        .map(|m| {
            let p: Vec<Option<DVec3>> = m.positions.iter().copied().map(Some).collect();
            OfflineMember {
                member: m.clone(),
                fill_mm: gap_mean(truth, g, &p),
            }
        })
        .collect()
}

/// Per method chosen, how many gaps (in order of first use).
fn method_counts(fills: &[Option<Prediction>]) -> Vec<(Method, usize)> {
    let mut methods: Vec<(Method, usize)> = Vec::new();
    for f in fills.iter().flatten() {
        match methods.iter_mut().find(|(m, _)| *m == f.method) {
            Some(e) => e.1 += 1,
            None => methods.push((f.method, 1)),
        }
    }
    methods
}

/// Over the gaps with an estimate, |estimated − actual| gap error, mm.
fn estimate_error(reports: &[OfflineGap]) -> Summary {
    let e: Vec<f64> = reports
        .iter()
        .filter_map(|r| Some((r.estimated_error_mm? - r.fill_mm).abs()))
        .filter(|v| v.is_finite())
        .collect();
    Summary::of(&e)
}

/// The gapped digit's angle deviation in the hidden frames between `seq` with the
/// injected `gaps` and without them, each tracked as `track --offline` tracks a file:
/// filled with `params` and read with the fill's corrections ([`fill_for_tracking`]), then
/// tracked labeled with `model` and [`EvalOptions::tracker`]. An injected gap longer than
/// [`FillParams::max_gap_s`] (at 10 Hz, one of more than 10 frames) is filled too, as in the
/// fill's scores, where `track --offline` would leave it to the tracker.
fn filled_joint_deviation(
    model: &HandModel,
    set: &MarkerSet,
    opts: &EvalOptions,
    params: &FillParams,
    seq: &MarkerSequence,
    columns: &[Option<usize>],
    gaps: &[Gap],
) -> Result<Summary, EvalError> {
    let mut hidden = seq.clone();
    for g in gaps {
        if let Some(c) = columns[g.marker] {
            for k in g.frames() {
                hidden.set_sample(k, c, None, false)?;
            }
        }
    }
    let setup = Setup {
        model,
        set,
        config: &opts.tracker,
        rate_hz: seq.rate_hz(),
        unlabeled: false,
        others: None,
    };
    let longest_s = gaps.iter().map(|g| g.len).max().unwrap_or(0) as f64 / seq.rate_hz();
    let params = FillParams {
        max_gap_s: params.max_gap_s.max(longest_s),
        ..params.clone()
    };
    let offline = |s: &MarkerSequence| -> Result<Run, EvalError> {
        let input = set_samples(
            &fill_for_tracking(s, set, &params, false, None)?.sequence,
            set,
        )
        .1;
        Ok(track(
            &setup,
            &input,
            &mut stream(opts.seed, Stream::Shuffle),
        )?)
    };
    let (ours, clean) = (offline(&hidden)?, offline(seq)?);
    let digit_of: Vec<Option<Digit>> = set.markers.iter().map(|m| m.attach.digit()).collect();
    Ok(joint_deviation(
        gaps,
        &digit_of,
        &run_dofs(&ours),
        &run_dofs(&clean),
    ))
}

impl Display for OfflineEvaluation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_protocol_header(
            f,
            &Protocol {
                frames: self.frames,
                rate_hz: self.rate_hz,
                decimate: self.decimate,
                markerset: &self.markerset,
                mode: "offline (two-sided, labels from the file)",
                seed: self.seed,
                gap_lens: self.gaps.iter().map(|g| g.len).collect(),
                requested: self.gaps_requested,
            },
        )?;
        let used = used_buckets(&self.fill.error_mm);
        writeln!(f, "{}", header(&used))?;
        writeln!(f, "{}", row(&self.fill.name, &self.fill.error_mm, &used))?;
        for b in &self.baselines {
            writeln!(f, "{}", row(&b.name, &b.error_mm, &used))?;
        }
        let methods: Vec<String> = self
            .methods
            .iter()
            .map(|(m, c)| format!("{} {c}", m.name()))
            .collect();
        write!(
            f,
            "methods chosen: {}; estimated vs actual gap error: mean |difference| {} mm over {} gaps",
            methods.join(", "),
            crate::table::mm(self.estimate_error_mm.mean),
            self.estimate_error_mm.count
        )?;
        if let Some(c) = &self.clean_truth {
            let base: Vec<String> = self
                .baselines
                .iter()
                .zip(&c.baselines_mm)
                .map(|(b, s)| format!("{} {}", b.name, crate::table::mm(s.mean)))
                .collect();
            write!(
                f,
                "\non the {} gaps whose truth holds no reconstruction step (a one-frame change > {TRUTH_STEP_MM} mm of the marker's recorded distance from its digit's other marker; {:.1} % of the hidden frames left out): {} {} mm; {} mm",
                c.gaps,
                100.0 * c.frames_left_out,
                self.fill.name,
                crate::table::mm(c.fill_mm.mean),
                base.join(", ")
            )?;
        }
        if let Some(j) = &self.joint_deviation_deg {
            write!(
                f,
                "\njoint deviation of the gapped digit, filled then tracked, from the run without injected gaps: {}",
                crate::table::deg(j)
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two markers of digit 0 and one alone on digit 1; the first marker's distance from
    /// the second grows 0.3 mm a frame (a digit flexing fast) and jumps 2 mm at frame 5.
    fn truth() -> Vec<Vec<Option<DVec3>>> {
        (0..10)
            .map(|k| {
                let d = 50.0 + 0.3 * k as f64 + if k >= 5 { 2.0 } else { 0.0 };
                vec![
                    Some(DVec3::new(d, 0.0, 0.0)),
                    Some(DVec3::ZERO),
                    Some(DVec3::new(0.0, 9.0, 0.0)),
                ]
            })
            .collect()
    }

    #[test]
    fn a_one_frame_jump_of_a_digits_marker_distance_is_a_step_and_motion_is_not() {
        let steps = truth_steps(&truth(), &[Some(0), Some(0), Some(1)]);
        assert_eq!(steps[0].as_deref(), Some(&[5][..]));
        assert_eq!(steps[1].as_deref(), Some(&[5][..]));
        assert_eq!(
            steps[2], None,
            "alone on its digit: nothing to measure against"
        );
    }

    #[test]
    fn an_unseen_frame_is_no_step() {
        let mut t = truth();
        t[5][1] = None;
        let steps = truth_steps(&t, &[Some(0), Some(0), Some(1)]);
        assert_eq!(steps[0].as_deref(), Some(&[][..]));
    }
}
