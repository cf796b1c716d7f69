//! Stage *predict hidden markers*: where each hidden digit marker is, in the palm frame of
//! the frame's wrist fit, from three sources:
//!
//! * **model** — the kinematic estimate: the forward kinematics of the digit angles fit to
//!   the digit's seen markers (the chain constraints; the prediction for what they do not
//!   determine) plus the marker's model offset (the calibrated placement);
//! * **own path** — the marker's last palm-frame observation continued by its damped
//!   palm-frame velocity;
//! * **subject** — the ridge regressions of the marker on the digit markers seen in this
//!   frame, learned online from this subject's frames ([`crate::subject`]), one per reach
//!   (its own digit only, ± 1 digit, … every digit), each plus its own error at the
//!   marker's last sighting (from the markers seen then), fading as `exp(−t / 1 s)` (the
//!   per-posture bias of the regression removed), and averaged ([`ensemble`]).
//!
//! The corrected regression carries the prediction whenever it exists (the regression has
//! learned enough and the marker's last sighting was in a frame with a fitted wrist): on
//! the real recording with injected gaps (seeds 0–9) it gave 0.76 mm at 100 Hz and 2.99 mm
//! at 10 Hz alone, and every inverse-variance blend with the other two sources tried was
//! worse (0.80–0.83 mm at 100 Hz). While it has learned from few frames it is shrunk
//! towards the blend of the other two ([`young_weight`]). Otherwise the sources are blended by inverse variance,
//! each source's nominal variance growing with the time the marker has been hidden `t` —
//! own path `σ_P² = P0 + σ_v² · τ(t)² + K_PATH · t³` (the noise of its velocity `σ_v²`
//! over the damped horizon `τ(t)`, and a random walk in acceleration), model
//! `σ_M² = M0 + K_MODEL · t`, subject `σ_R² = s²_R + R0` with `s²_R` the regression's
//! residual variance so far — times a scale learned from how right each source would have
//! been whenever a marker reappeared (the squared error over the nominal variance,
//! smoothed). The prediction then drives the digit fit as a pseudo-observation of the
//! hidden marker (the chain constraints from the digit's seen markers still hold) and is
//! the reported position.

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{ChainPlace, DigitAngles};

use crate::compiled::{Compiled, Kind};
use crate::digit::{MAX_DIGIT_MARKERS, UNUSED, fit_digit, marker};
use crate::fit::PARTIAL_PRIOR_MM;
use crate::state::{MarkerTrack, State};
use crate::subject::{ENSEMBLE, PRIMARY, SubjectCache};

/// Own path: variance growth, mm² / s³.
const K_PATH: f64 = 1.0e5;
/// Own path: variance floor, mm².
const P0: f64 = 0.05;
/// Model: variance at the start of a gap, mm².
const M0: f64 = 4.0;
/// Model: variance growth, mm² / s.
const K_MODEL: f64 = 20.0;
/// Subject regression: variance added to its residual variance, mm².
const R0: f64 = 0.5;
/// Subject regression corrected by its error at the last sighting: variance at the start
/// of a gap, mm².
const RO0: f64 = 0.1;

/// Time constant (s) of the fading of the subject regression's last-sighting error.
const SUBJECT_OFFSET_TAU_S: f64 = 1.0;

/// Time constant (s) of the decay of the own path's velocity.
const PATH_TAU_S: f64 = 0.15;

/// The sources, in the order of [`State::source_scale`]: own path, model, subject.
pub(crate) const SOURCES: usize = 3;

/// Gain of the per-source error scales (fraction of a new reappearance's ratio taken).
const SCALE_GAIN: f64 = 0.1;

/// Bounds of a source's error scale.
const SCALE_RANGE: (f64, f64) = (0.05, 100.0);

/// Working memory of [`judge_sources`].
#[derive(Debug, Clone, Default)]
pub(crate) struct JudgeScratch {
    palm: Vec<Option<DVec3>>,
    subject: Vec<Option<(DVec3, f64)>>,
    /// Per ensemble member: its predictions and their training frames.
    members: [Vec<Option<(DVec3, f64)>>; ENSEMBLE],
    trained: [Vec<f64>; ENSEMBLE],
}

/// The three sources' predictions of hidden marker `i` with their nominal variances per
/// axis (before the learned scales), in [`SOURCES`] order.
fn sources(
    t: &MarkerTrack,
    gap: f64,
    last: DVec3,
    model: DVec3,
    subject: Option<(DVec3, f64)>,
    subject_offset: Option<DVec3>,
) -> [Option<(DVec3, f64)>; SOURCES] {
    let decay = PATH_TAU_S * (1.0 - (-gap / PATH_TAU_S).exp());
    let fade = (-gap / SUBJECT_OFFSET_TAU_S).exp();
    let subject = subject.map(|(p, var)| match subject_offset {
        Some(o) => (p + o * fade, RO0 + (var + R0) * (1.0 - fade * fade)),
        None => (p, var + R0),
    });
    [
        Some((
            last + t.palm_vel * decay,
            P0 + t.palm_vel_var * decay * decay + K_PATH * gap * gap * gap,
        )),
        Some((model + t.offset, M0 + K_MODEL * gap)),
        subject,
    ]
}

/// Training frames at which the corrected regression and the blend of the model and the
/// own path weigh equally (see [`young_weight`]). On the real recording with injected gaps
/// (seeds 0–9, labeled, the regression on the neighbouring digits) at 10 Hz: none 2.13 mm,
/// 5 frames 2.06, 10 2.05 (with every digit as input: 10 frames 2.32, 30 2.48); at 100 Hz
/// no change (the regression has its frames within 0.1 s).
const YOUNG_FRAMES: f64 = 10.0;

/// The weight of the corrected regression learned from `trained` frames against the blend
/// of the model and the own path, `n / (n + YOUNG_FRAMES)`: a regression fit to a few
/// frames is shrunk towards what the kinematics and the marker's path say.
fn young_weight(trained: f64) -> f64 {
    let n = trained.max(0.0);
    n / (n + YOUNG_FRAMES)
}

/// Index of the subject regression in [`SOURCES`] order.
const SUBJECT: usize = 2;

/// The inverse-variance mean of the sources, each variance times its learned scale.
fn blend(srcs: &[Option<(DVec3, f64)>; SOURCES], scale: &[f64; SOURCES]) -> DVec3 {
    let mut num = DVec3::ZERO;
    let mut den = 0.0;
    for (k, src) in srcs.iter().enumerate() {
        if let Some((p, var)) = *src {
            let w = 1.0 / (var * scale[k]).max(1e-6);
            num += w * p;
            den += w;
        }
    }
    num / den
}

/// Per digit marker hidden in this frame and seen before, its predicted palm-frame position
/// into `out` (`None` elsewhere): the sources weighted by the inverse of their nominal
/// variance times the state's learned scale. Reads the state's tracks, scales and subject
/// model, the frame's palm-frame observations `obs_palm` and the model's markers
/// `marker_palm` at the posture fit to the seen markers.
#[allow(clippy::too_many_arguments)]
pub(crate) fn predict_hidden(
    c: &Compiled,
    st: &State,
    cache: &mut SubjectCache,
    time_s: f64,
    obs_palm: &[Option<DVec3>],
    marker_palm: &[DVec3],
    tmp: &mut JudgeScratch,
    subject: &mut Vec<Option<(DVec3, f64)>>,
    offsets: &mut Vec<[Option<DVec3>; ENSEMBLE]>,
    out: &mut Vec<Option<DVec3>>,
) {
    let n = c.len();
    out.clear();
    out.resize(n, None);
    subject.clear();
    subject.resize(n, None);
    offsets.clear();
    offsets.resize(n, [None; ENSEMBLE]);
    if !obs_palm
        .iter()
        .zip(&c.kinds)
        .any(|(o, k)| o.is_none() && matches!(k, Kind::Digit(..)))
    {
        return;
    }
    for m in 0..ENSEMBLE {
        let pred = &mut tmp.members[m];
        pred.clear();
        pred.resize(n, None);
        st.subject.predict(cache, obs_palm, m, pred);
        tmp.trained[m].clear();
        tmp.trained[m].extend_from_slice(&cache.trained);
    }
    subject.copy_from_slice(&tmp.members[PRIMARY]);
    for i in 0..n {
        let (None, Kind::Digit(ChainPlace { digit: d, .. })) = (obs_palm[i], c.kinds[i]) else {
            continue;
        };
        let t = &st.markers[i];
        let Some((last, last_time)) = t.palm_last else {
            continue;
        };
        let gap = (time_s - last_time).max(0.0);
        let offset: [Option<DVec3>; ENSEMBLE] = if t.seen {
            std::array::from_fn(|m| last_sighting_offset(st, cache, i, m, tmp))
        } else {
            t.subject_offset
        };
        offsets[i] = offset;
        let srcs = sources(t, gap, last, marker_palm[i], subject[i], offset[PRIMARY]);
        let own_seen = c.digit_markers[d.index()]
            .iter()
            .any(|&k| obs_palm[k].is_some());
        let fade = (-gap / SUBJECT_OFFSET_TAU_S).exp();
        let p = match ensemble(tmp, i, &offset, fade, own_seen) {
            // The regressions corrected by their last-sighting errors carry the prediction
            // whenever they exist: on the real recording with injected gaps they beat every
            // blend with the other two sources (docs/results.md, issue #11), once they have
            // learned from more than a few frames.
            Some((p, rest_share)) => {
                let mut rest = srcs;
                rest[SUBJECT] = None;
                p + rest_share * blend(&rest, &st.source_scale)
            }
            None => blend(&srcs, &st.source_scale),
        };
        if p.is_finite() {
            out[i] = Some(p);
        }
    }
}

/// The ensemble's prediction of hidden marker `i` from the members' predictions in `tmp`
/// and their last-sighting errors `offset` (faded by `fade`): each member corrected by its
/// error, shrunk towards the blend of the model and the own path by its own training
/// frames ([`young_weight`]), and the members averaged; as `(the members' part, the
/// blend's share)`, `None` when no member predicts. Only the [`PRIMARY`] member when
/// none of the marker's digit is seen (`own_seen` false): the regressions on the other
/// digits alone then follow a neighbour (on the real recording at 10 Hz, seed 0 unlabeled,
/// the members on the ring digit put the hidden middle tip on the ring tip's point for 4
/// frames).
fn ensemble(
    tmp: &JudgeScratch,
    i: usize,
    offset: &[Option<DVec3>; ENSEMBLE],
    fade: f64,
    own_seen: bool,
) -> Option<(DVec3, f64)> {
    let (mut sum, mut weight, mut count) = (DVec3::ZERO, 0.0, 0.0);
    for (m, o) in offset.iter().enumerate() {
        if !own_seen && m != PRIMARY {
            continue;
        }
        if let (Some(o), Some((p, _))) = (*o, tmp.members[m][i]) {
            let a = young_weight(tmp.trained[m][i]);
            sum += a * (p + o * fade);
            weight += a;
            count += 1.0;
        }
    }
    (count > 0.0).then(|| (sum / count, (count - weight) / count))
}

/// A marker whose last two samples that [`crate::jump`] held both lie at most this long
/// (s) before its last sighting was flickering between reconstructions as it vanished: its
/// last sighting does not measure the regression's error (see [`last_sighting_offset`]).
/// One held sample is not enough: a marker that jumped once and stayed where it jumped to
/// has stepped (on the real recording `ring_tip` steps 10 mm at 317 and stays on its new
/// track; with an injected gap from 319, seed 106, the error carried is right: 0.51 mm,
/// 4.69 mm without it).
const JUMPED_BEFORE_S: f64 = 0.1;

/// The error of ensemble member `member`'s regression at marker `i`'s sighting in the
/// state's last frame (observed − the regression from the other markers seen then); `None`
/// when that frame's wrist was not fit or the regression cannot predict yet; zero (the
/// regression carries the gap uncorrected) when the marker was flickering as it vanished
/// ([`JUMPED_BEFORE_S`]). On the real recording the two reappearance jumps of issue #10
/// followed such gaps: `middle_tip` held in 3118–3120 and last seen at 3125 16.8 mm from
/// the regression (its residual sd 0.9 mm), `ring_tip` held at 3122, 3125 and 3126 and last
/// seen at 3127 21.5 mm off (sd 1.4 mm), where every other gap's error is ≤ 3.9 sd; carried
/// into the gap (faded over [`SUBJECT_OFFSET_TAU_S`]) it put the hidden tips 10 mm off where
/// they reappeared.
fn last_sighting_offset(
    st: &State,
    cache: &mut SubjectCache,
    i: usize,
    member: usize,
    tmp: &mut JudgeScratch,
) -> Option<DVec3> {
    let seen = st.last_palm.get(i).copied().flatten()?;
    let JudgeScratch { palm, subject, .. } = tmp;
    palm.clear();
    palm.extend_from_slice(&st.last_palm);
    palm[i] = None;
    subject.clear();
    subject.resize(palm.len(), None);
    st.subject.predict(cache, palm, member, subject);
    let o = subject[i]
        .map(|(p, _)| seen - p)
        .filter(|o| o.is_finite())?;
    let flicker = st.markers[i]
        .jumped_at
        .iter()
        .all(|t| t.is_some_and(|t| st.time - t <= JUMPED_BEFORE_S));
    Some(if flicker { DVec3::ZERO } else { o })
}

/// How right each source would have been for the digit markers that reappear in this
/// frame: per reappearance and source, `(source, squared error per axis / nominal
/// variance)` into `out`. The model is judged by the digit fit to its other seen markers
/// (started from the predicted angles `pred_digits`), the subject regression by the frame's
/// other markers.
#[allow(clippy::too_many_arguments)]
pub(crate) fn judge_sources(
    c: &Compiled,
    st: &State,
    cache: &mut SubjectCache,
    time_s: f64,
    obs_palm: &[Option<DVec3>],
    pred_digits: &[DigitAngles; 5],
    tmp: &mut JudgeScratch,
    out: &mut Vec<(usize, f64)>,
) {
    out.clear();
    for i in 0..c.len() {
        let t = &st.markers[i];
        let (Some(obs), Kind::Digit(..), false, Some((last, last_time))) =
            (obs_palm[i], c.kinds[i], t.seen, t.palm_last)
        else {
            continue;
        };
        let JudgeScratch { palm, subject, .. } = tmp;
        palm.clear();
        palm.extend_from_slice(obs_palm);
        palm[i] = None;
        subject.clear();
        subject.resize(c.len(), None);
        let gap = (time_s - last_time).max(0.0);
        subject.clear();
        subject.resize(c.len(), None);
        st.subject.predict(cache, palm, PRIMARY, subject);
        let model = model_without(c, st, i, obs_palm, pred_digits);
        for (k, src) in sources(t, gap, last, model, subject[i], t.subject_offset[PRIMARY])
            .into_iter()
            .enumerate()
        {
            if let Some((p, var)) = src {
                let ratio = (p - obs).length_squared() / 3.0 / var.max(1e-6);
                if ratio.is_finite() {
                    out.push((k, ratio));
                }
            }
        }
    }
}

/// Marker `i` (palm frame, no offset) at its digit's angles fit to the digit's other seen
/// markers, as [`crate::fit`] does with the marker hidden (the prediction where none is).
fn model_without(
    c: &Compiled,
    st: &State,
    i: usize,
    obs_palm: &[Option<DVec3>],
    pred_digits: &[DigitAngles; 5],
) -> DVec3 {
    let Kind::Digit(point) = c.kinds[i] else {
        return c.model_palm(c.kinds[i], pred_digits);
    };
    let d = point.digit;
    let di = d.index();
    let chain = c.hand.chain(d);
    let mut pts = [(UNUSED, DVec3::ZERO); MAX_DIGIT_MARKERS];
    let mut n = 0;
    for &k in &c.digit_markers[di] {
        if k != i
            && n < MAX_DIGIT_MARKERS
            && let (Kind::Digit(p), Some(w)) = (c.kinds[k], obs_palm[k])
        {
            pts[n] = (p, w - st.markers[k].offset);
            n += 1;
        }
    }
    let hint = &pred_digits[di];
    let a = if n == 0 {
        *hint
    } else {
        fit_digit(chain, &pts[..n], hint, hint, PARTIAL_PRIOR_MM, 8).0
    };
    marker(chain, &a, &point)
}

/// The learned scales after this frame's judgements.
pub(crate) fn update_scales(scale: &mut [f64; SOURCES], judged: &[(usize, f64)]) {
    for &(k, ratio) in judged {
        scale[k] = (scale[k] + SCALE_GAIN * (ratio - scale[k])).clamp(SCALE_RANGE.0, SCALE_RANGE.1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ensemble_averages_corrected_members_and_shrinks_young_ones() {
        let mut tmp = JudgeScratch::default();
        for (m, pred) in tmp.members.iter_mut().enumerate() {
            *pred = vec![None, Some((DVec3::new(m as f64, 0.0, 0.0), 1.0))];
        }
        for t in &mut tmp.trained {
            *t = vec![0.0, 1e9];
        }
        let offset = [Some(DVec3::new(0.0, 2.0, 0.0)); ENSEMBLE];
        // Every member trained: the mean of the corrected members (x 0..4 → 2), the blend's
        // share nil; the correction faded by `fade`.
        let (p, rest) = ensemble(&tmp, 1, &offset, 0.5, true).expect("members predict");
        assert!((p - DVec3::new(2.0, 1.0, 0.0)).length() < 1e-6, "{p}");
        assert!(rest < 1e-6);
        // The own digit unseen: the primary member alone.
        let (p, _) = ensemble(&tmp, 1, &offset, 1.0, false).expect("the primary predicts");
        assert!(
            (p - DVec3::new(PRIMARY as f64, 2.0, 0.0)).length() < 1e-6,
            "{p}"
        );
        // A member learned from YOUNG_FRAMES frames counts half and leaves half to the blend;
        // a member without its last-sighting error does not count.
        tmp.trained[0][1] = YOUNG_FRAMES;
        let mut partial = offset;
        partial[4] = None;
        let (p, rest) = ensemble(&tmp, 1, &partial, 1.0, true).expect("members predict");
        assert!((rest - 0.5 / 4.0).abs() < 1e-6, "{rest}");
        let want = (DVec3::new(0.0, 2.0, 0.0) * 0.5 + DVec3::new(6.0, 6.0, 0.0)) / 4.0;
        assert!((p - want).length() < 1e-6, "{p} vs {want}");
        assert!(ensemble(&tmp, 0, &offset, 1.0, true).is_none());
    }

    #[test]
    fn a_young_regression_is_shrunk_and_a_trained_one_carries() {
        assert_eq!(young_weight(0.0), 0.0);
        assert!((young_weight(YOUNG_FRAMES) - 0.5).abs() < 1e-12);
        assert!(young_weight(100.0 * YOUNG_FRAMES) > 0.99);
        let w: Vec<f64> = (0..50).map(|k| young_weight(f64::from(k))).collect();
        assert!(w.windows(2).all(|p| p[0] < p[1] && p[1] < 1.0));
    }
}
