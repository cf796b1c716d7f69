//! The streaming tracker: the compiled model, the state carried between frames and the
//! working memory, and the frame as a sequence of named stages.

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{Digit, DigitAngles, Hand, HandModel, MarkerSet, Posture, WristPose};

use crate::compiled::Compiled;
use crate::config::{TrackerConfig, TrackerParams};
use crate::error::TrackingError;
use crate::estimate::{Event, PoseEstimate, WristSource};
use crate::fit::{DigitsFit, fit_digits, fit_wrist, refit_hidden};
use crate::glitch::reject_glitches;
use crate::identify::{Pass, identify, refit_wrist};
use crate::jump::hold_jumps;
use crate::markers::{
    Support, estimate_markers, fit_error, model_digit_markers, model_markers, model_markers_at,
};
use crate::occlusion::{judge_sources, predict_hidden};
use crate::reacquire;
use crate::state::{FrameFit, State};
use crate::verify::{Frame, verify};

/// Most points accepted in one unlabeled frame.
pub const MAX_POINTS: usize = 10_000;

mod scratch;

use scratch::Input;
pub(crate) use scratch::Scratch;

/// A streaming hand tracker: push frames in time order, get one [`PoseEstimate`] per frame.
///
/// The first frame must be labeled ([`Tracker::push_labeled`]); later frames may be labeled
/// or unlabeled ([`Tracker::push_unlabeled`]). A frame that returns an error leaves the
/// tracker as it was.
#[derive(Debug, Clone)]
pub struct Tracker {
    compiled: Compiled,
    state: Option<State>,
    input: Input,
    scratch: Scratch,
}

impl Tracker {
    /// A tracker for a (calibrated) hand model and a marker set.
    ///
    /// # Errors
    /// [`TrackingError::Model`] for an invalid model or marker set,
    /// [`TrackingError::MarkerSet`] when the set has fewer than two palm markers (the wrist
    /// could never be fit), [`TrackingError::InvalidParameter`] / [`TrackingError::WristGa`] for bad
    /// parameters.
    pub fn new(
        model: HandModel,
        markerset: MarkerSet,
        params: TrackerParams,
    ) -> Result<Tracker, TrackingError> {
        Ok(Tracker {
            compiled: Compiled::new(model, markerset, params.validate()?)?,
            state: None,
            input: Input::default(),
            scratch: Scratch::default(),
        })
    }

    /// [`Tracker::new`] with the model already compiled ([`Hand::new`] of it): the same
    /// tracker, without fitting the model's digit tables again.
    ///
    /// # Errors
    /// As [`Tracker::new`] (but for the model's own errors, which `Hand::new` gave).
    pub fn with_hand(
        hand: Hand,
        markerset: MarkerSet,
        params: TrackerParams,
    ) -> Result<Tracker, TrackingError> {
        Ok(Tracker {
            compiled: Compiled::with_hand(hand, markerset, params.validate()?)?,
            state: None,
            input: Input::default(),
            scratch: Scratch::default(),
        })
    }

    /// The compiled hand.
    pub fn hand(&self) -> &Hand {
        &self.compiled.hand
    }

    /// The marker set.
    pub fn markerset(&self) -> &MarkerSet {
        &self.compiled.set
    }

    /// The checked configuration.
    pub fn config(&self) -> &TrackerConfig {
        &self.compiled.config
    }

    /// Number of frames tracked so far.
    pub fn frames(&self) -> usize {
        self.state.as_ref().map_or(0, |s| s.frame + 1)
    }

    /// The predicted world positions of every marker at `time_s` (after the last frame),
    /// as used for identification; `None` before the first frame or for a time that is not
    /// after the last frame.
    pub fn predict_markers(&self, time_s: f64) -> Option<Vec<[f64; 3]>> {
        let st = self.state.as_ref()?;
        if !(time_s.is_finite() && time_s > st.time) {
            return None;
        }
        let c = &self.compiled;
        let pred = st.predict(c, time_s - st.time);
        Some(
            (0..c.len())
                .map(|i| {
                    c.predicted_world(i, &pred.wrist, &pred.digits, st.markers[i].offset)
                        .to_array()
                })
                .collect(),
        )
    }

    /// Forgets every frame: the next frame must be labeled again.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// Tracks one labeled frame: `samples` in marker-set order, `None` for a marker not seen.
    /// A sample that no posture can put where it is, given the others (a glitch, see
    /// [`GLITCH_MARGIN_MM`](crate::GLITCH_MARGIN_MM)), is not fitted: the marker is
    /// treated as not seen and the estimate has an [`Event::Rejected`]. After the first
    /// frame, a frame with no sample (the hand hidden) is predicted.
    ///
    /// # Errors
    /// [`TrackingError::SampleCount`], [`TrackingError::NonFiniteSample`],
    /// [`TrackingError::NonFiniteTime`], [`TrackingError::TimeNotIncreasing`], and on the
    /// first frame [`TrackingError::EmptyFrame`] and [`TrackingError::NoWrist`] when fewer
    /// than two palm markers are seen.
    pub fn push_labeled(
        &mut self,
        time_s: f64,
        samples: &[Option<[f64; 3]>],
    ) -> Result<PoseEstimate, TrackingError> {
        let frame = self.frames();
        let n = self.compiled.len();
        if samples.len() != n {
            return Err(TrackingError::SampleCount {
                frame,
                expected: n,
                got: samples.len(),
            });
        }
        self.check_time(frame, time_s)?;
        for (i, s) in samples.iter().enumerate() {
            if let Some(v) = s.iter().flatten().find(|v| !v.is_finite()) {
                return Err(TrackingError::NonFiniteSample {
                    frame,
                    marker: self.compiled.set.markers[i].name.clone(),
                    value: *v,
                });
            }
        }
        if self.state.is_none() && samples.iter().all(Option::is_none) {
            return Err(TrackingError::EmptyFrame { frame });
        }
        let obs = &mut self.input.obs;
        obs.clear();
        obs.extend(samples.iter().map(|s| s.map(DVec3::from_array)));
        let mut rejected = Vec::new();
        reject_glitches(&self.compiled, obs, &mut rejected);
        let pred = prediction(&self.compiled, self.state.as_ref(), time_s);
        let r = step(
            &self.compiled,
            self.state.as_ref(),
            time_s,
            &pred,
            false,
            &self.input.obs,
            None,
            &mut self.scratch,
        )?;
        let events = rejected
            .into_iter()
            .map(|marker| Event::Rejected { marker })
            .collect();
        self.input.free_before.clear();
        Ok(self.commit(r, events))
    }

    /// Tracks one unlabeled frame: an anonymous set of points, which may include points of
    /// other objects. The points are identified (see the crate docs), ghosts rejected. An
    /// empty set (the hand hidden) is predicted.
    ///
    /// # Errors
    /// [`TrackingError::FirstFrameUnlabeled`] before any labeled frame,
    /// [`TrackingError::TooManyPoints`],
    /// [`TrackingError::NonFinitePoint`], [`TrackingError::NonFiniteTime`],
    /// [`TrackingError::TimeNotIncreasing`].
    pub fn push_unlabeled(
        &mut self,
        time_s: f64,
        points: &[[f64; 3]],
    ) -> Result<PoseEstimate, TrackingError> {
        let frame = self.frames();
        if self.state.is_none() {
            return Err(TrackingError::FirstFrameUnlabeled);
        }
        if points.len() > MAX_POINTS {
            return Err(TrackingError::TooManyPoints {
                frame,
                got: points.len(),
                max: MAX_POINTS,
            });
        }
        for (j, p) in points.iter().enumerate() {
            if let Some(v) = p.iter().find(|v| !v.is_finite()) {
                return Err(TrackingError::NonFinitePoint {
                    frame,
                    point: j,
                    value: *v,
                });
            }
        }
        self.check_time(frame, time_s)?;
        let Some(st) = self.state.as_ref() else {
            return Err(TrackingError::FirstFrameUnlabeled);
        };
        let c = &self.compiled;
        let input = &mut self.input;
        let mut events = Vec::new();
        let pred = prediction(c, Some(st), time_s);
        identify_frame(
            c,
            st,
            time_s,
            &pred,
            points,
            &mut self.scratch,
            input,
            &mut events,
        );
        events.extend(
            input
                .taken
                .iter()
                .enumerate()
                .filter(|(_, t)| !**t)
                .map(|(j, _)| Event::GhostRejected { point: j }),
        );
        let r = step(
            c,
            Some(st),
            time_s,
            &pred,
            true,
            &input.obs,
            Some(&input.point_of),
            &mut self.scratch,
        )?;
        let input = &mut self.input;
        input.free_before.clear();
        input.free_before.extend(
            points
                .iter()
                .zip(&input.taken)
                .filter(|(_, t)| !**t)
                .map(|(p, _)| DVec3::from_array(*p)),
        );
        Ok(self.commit(r, events))
    }

    fn check_time(&self, frame: usize, time_s: f64) -> Result<(), TrackingError> {
        if !time_s.is_finite() {
            return Err(TrackingError::NonFiniteTime { frame, time_s });
        }
        if let Some(st) = &self.state
            && time_s <= st.time
        {
            return Err(TrackingError::TimeNotIncreasing {
                frame,
                time_s,
                previous_s: st.time,
            });
        }
        Ok(())
    }

    /// Stage *update state*, and the estimate with the extra events appended.
    fn commit(&mut self, step: Step, extra_events: Vec<Event>) -> PoseEstimate {
        let Step {
            mut estimate,
            dof_seen,
            wrist_fit_time,
            digit_obs_time,
        } = step;
        let s = &self.scratch;
        let fit = FrameFit {
            time: estimate.time_s,
            posture: estimate.posture,
            source: estimate.wrist,
            dof_seen,
            wrist_fit_time,
            digit_obs_time,
            obs: &self.input.obs,
            obs_palm: &s.obs_palm,
            fit_palm: &s.jumps.fit_palm,
            innovation_sq: &s.jumps.innovation_sq,
            marker_palm: &s.marker_palm,
            estimated_world: &s.estimated_world,
            judged: &s.judged,
            subject_offset: &s.subject_offset,
        };
        match &mut self.state {
            Some(st) => st.advance(&self.compiled, estimate.frame, &fit),
            None => self.state = Some(State::first(&self.compiled, estimate.frame, &fit)),
        }
        estimate.events.extend(extra_events);
        estimate
    }
}

/// Stage *identify*: the frame's points identified against the prediction (twice with
/// [`TrackerParams::second_pass`], the second time with the hidden markers predicted in the
/// wrist re-fit to the identified palm markers), then verified against the model
/// ([`verify`]). Writes `input`: per marker its point and observation, per point whether
/// it was taken; and the re-identification events.
#[allow(clippy::too_many_arguments)]
fn identify_frame(
    c: &Compiled,
    st: &State,
    time_s: f64,
    prediction: &Posture,
    points: &[[f64; 3]],
    scratch: &mut Scratch,
    input: &mut Input,
    events: &mut Vec<Event>,
) {
    let s = &mut scratch.identify;
    let mut pred = *prediction;
    // A lost palm is searched for by its shape (issue #14: a hand hidden for seconds).
    let lost = reacquire::palm_lost(c, st);
    let found = if lost {
        reacquire::reacquire(c, st, &pred, points)
    } else {
        None
    };
    if let Some(w) = found {
        pred.wrist = w;
    }
    let mut wrist = pred.wrist;
    let point_of = &mut input.point_of;
    // The model's markers at the predicted digits: the identification's and the
    // verification's, and the frame's jump check's and warm digit fits' ([`step`]).
    model_markers_at(
        c,
        &pred.digits,
        &mut scratch.pred_palm,
        &mut scratch.pred_trig,
    );
    let model = &scratch.pred_palm;
    identify(
        c,
        st,
        &pred.wrist,
        &pred.digits,
        model,
        time_s,
        points,
        Pass::First,
        s,
        point_of,
    );
    // Lost and not found: only markers on their own world track keep their points.
    let guessing = lost && found.is_none();
    if guessing {
        reacquire::keep_tracked(c, st, time_s, point_of);
    }
    if c.config.params.second_pass
        && let Some(w) = refit_wrist(c, &pred, points, point_of, s, &mut scratch.rigid)
    {
        wrist = w;
        identify(
            c,
            st,
            &w,
            &pred.digits,
            model,
            time_s,
            points,
            Pass::Again,
            s,
            point_of,
        );
    }
    let frame = Frame {
        wrist: &wrist,
        digits: &pred.digits,
        predicted: &s.pred_world,
        model,
        points,
        free_before: &input.free_before,
    };
    verify(c, st, &frame, point_of, &mut scratch.verify, events);
    if guessing {
        reacquire::keep_tracked(c, st, time_s, point_of);
    }
    reacquire::drop_unanchored(c, point_of);
    input.obs.clear();
    input.obs.resize(c.len(), None);
    input.taken.clear();
    input.taken.resize(points.len(), false);
    for (i, a) in point_of.iter().enumerate() {
        if let Some(j) = *a {
            input.obs[i] = Some(DVec3::from_array(points[j]));
            input.taken[j] = true;
        }
    }
}

/// The result of a frame's stages before the state update.
struct Step {
    estimate: PoseEstimate,
    dof_seen: [[bool; 3]; 5],
    wrist_fit_time: Option<f64>,
    digit_obs_time: [Option<f64>; 5],
}

/// Stage *predict*: the posture at `time_s` predicted from the state (the rest posture
/// before the first frame).
fn prediction(c: &Compiled, st: Option<&State>, time_s: f64) -> Posture {
    match st {
        Some(st) => st.predict(c, time_s - st.time),
        None => c.hand.rest_posture(WristPose::default()),
    }
}

/// The stages shared by labeled and unlabeled frames: fit wrist → fit digits → markers and
/// fit error, from the frame's prediction `pred` ([`prediction`]). Reads the state; writes
/// only the scratch (the state update is [`Tracker::commit`], so a frame that fails changes
/// nothing). `model_at_pred`: the scratch already holds the model's markers at
/// `pred.digits` ([`model_markers_at`], computed for the identification).
#[allow(clippy::too_many_arguments)]
fn step(
    c: &Compiled,
    st: Option<&State>,
    time_s: f64,
    pred: &Posture,
    model_at_pred: bool,
    obs: &[Option<DVec3>],
    point_of: Option<&[Option<usize>]>,
    s: &mut Scratch,
) -> Result<Step, TrackingError> {
    let frame = st.map_or(0, |s| s.frame + 1);
    let (wrist, source) = fit_wrist(c, st, frame, obs, pred, &mut s.fit, &mut s.rigid)?;
    s.obs_palm.clear();
    s.obs_palm.extend(
        obs.iter()
            .map(|o| o.map(|w| c.hand.world_to_palm(&wrist, w))),
    );
    if !model_at_pred {
        model_markers_at(c, &pred.digits, &mut s.pred_palm, &mut s.pred_trig);
    }
    hold_jumps(c, st, time_s, &s.pred_palm, &s.obs_palm, &mut s.jumps);
    let mut fit = fit_digits(
        c,
        st,
        &s.jumps.fit_palm,
        &pred.digits,
        &s.pred_trig,
        &mut s.fit,
    )?;
    model_markers(c, &fit, &mut s.marker_palm);
    predict_stage(c, st, time_s, &pred.digits, &mut fit, s);
    let posture = Posture {
        wrist,
        digits: fit.digits,
    };
    let wrist_fit_time = if source != WristSource::Predicted {
        Some(time_s)
    } else {
        st.and_then(|s| s.wrist_fit_time)
    };
    let mut digit_obs_time = st.map_or([None; 5], |s| s.digit_obs_time);
    for (t, seen) in digit_obs_time.iter_mut().zip(fit.seen) {
        if seen {
            *t = Some(time_s);
        }
    }
    let support = Support {
        time_s,
        limit: c.config.params.max_prediction_s,
        wrist_fit_time,
        digit_obs_time,
    };
    let (markers, mut events) = estimate_markers(c, st, &wrist, obs, point_of, &support, s);
    events.extend(s.jumps.held.iter().map(|&marker| Event::Jumped { marker }));
    Ok(Step {
        estimate: PoseEstimate {
            frame,
            time_s,
            posture,
            markers,
            fit_error: fit_error(c, &wrist, obs, &s.marker_palm, &mut events),
            wrist: source,
            events,
        },
        dof_seen: fit.dof_seen,
        wrist_fit_time,
        digit_obs_time,
    })
}

/// Stage *predict hidden markers* (with a state): the hidden digit markers predicted
/// ([`predict_hidden`]), the digits with a hidden tip re-fit to them ([`refit_hidden`]),
/// the model's markers at the re-fit posture, and the sources judged at this frame's
/// reappearances ([`judge_sources`]). Reads the state and the frame's palm-frame
/// observations; writes `fit` and the scratch's predictions and judgements.
fn predict_stage(
    c: &Compiled,
    st: Option<&State>,
    time_s: f64,
    pred_digits: &[DigitAngles; 5],
    fit: &mut DigitsFit,
    s: &mut Scratch,
) {
    match st {
        Some(st) => {
            predict_hidden(
                c,
                st,
                &mut s.subject_cache,
                time_s,
                &s.obs_palm,
                &s.marker_palm,
                &mut s.judge_tmp,
                &mut s.subject,
                &mut s.subject_offset,
                &mut s.hidden_palm,
            );
            let refit = refit_hidden(c, Some(st), &s.obs_palm, &s.hidden_palm, fit, &mut s.fit);
            // The other digits' markers are the first fit's, already in `marker_palm`.
            for d in Digit::ALL.into_iter().filter(|d| refit[d.index()]) {
                model_digit_markers(c, fit, d, &mut s.marker_palm);
            }
            judge_sources(
                c,
                st,
                &mut s.subject_cache,
                time_s,
                &s.obs_palm,
                pred_digits,
                &mut s.judge_tmp,
                &mut s.judged,
            );
        }
        None => {
            s.hidden_palm.clear();
            s.hidden_palm.resize(c.len(), None);
            s.judged.clear();
            s.subject_offset.clear();
        }
    }
}
