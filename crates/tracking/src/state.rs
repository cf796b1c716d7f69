//! The per-frame state the tracker carries from one frame to the next: the last posture,
//! the velocities used for prediction, and per marker its track and model offset.

use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::{ChainPlace, Digit, DigitAngles, Posture, WristPose};

use crate::compiled::{Compiled, Kind};
use crate::estimate::WristSource;
use crate::occlusion::{SOURCES, update_scales};
use crate::subject::{ENSEMBLE, SubjectModel};

/// Smoothing of the per-marker model offsets (fraction of the new residual taken per frame).
const OFFSET_GAIN: f64 = 0.05;

/// Largest model offset of a marker, mm: a larger residual is a bad fit, not a placement.
const OFFSET_MAX_MM: f64 = 10.0;

/// Time constant (s) of the running mean of a marker's squared innovation.
const INNOVATION_SMOOTHING_S: f64 = 1.0;

/// Time constant (s) of the smoothing of a marker's palm-frame velocity.
const PALM_VEL_SMOOTHING_S: f64 = 0.05;

/// One marker's track.
#[derive(Debug, Clone)]
pub(crate) struct MarkerTrack {
    /// Observed in the last frame.
    pub(crate) seen: bool,
    /// Model offset (right-hand palm frame): observed − model, smoothed.
    pub(crate) offset: DVec3,
    offset_set: bool,
    /// Estimated world positions at the last two frames (`[k−1, k]`), `valid` of them valid.
    pub(crate) world: [DVec3; 2],
    pub(crate) valid: u8,
    /// Smoothed world velocity over consecutive observations, mm/s.
    pub(crate) vel: DVec3,
    /// Time of the last observation.
    pub(crate) last_seen: Option<f64>,
    /// Observed in the last two frames (the velocity is current).
    vel_set: bool,
    /// The last palm-frame observation (in a frame whose wrist was fit) and its time.
    pub(crate) palm_last: Option<(DVec3, f64)>,
    /// Smoothed palm-frame velocity at the last observation, mm/s.
    pub(crate) palm_vel: DVec3,
    /// Variance per axis of the smoothed palm-frame velocity, (mm/s)²: the smoothed squared
    /// innovation, scaled by the smoothing's noise gain `g / (2 − g)`.
    pub(crate) palm_vel_var: f64,
    /// The subject regression's error at the marker's last sighting (observed − regression
    /// from the other digit markers seen then), palm frame; set when the marker disappears.
    pub(crate) subject_offset: [Option<DVec3>; ENSEMBLE],
    /// Running mean of the squared innovation of the marker's palm-frame sample against
    /// its digit's predicted motion (mm², [`crate::jump`]), over [`INNOVATION_SMOOTHING_S`].
    pub(crate) innovation_var: f64,
    /// Times of the marker's last two samples that [`crate::jump`] held (fitted at their
    /// prediction), the latest first.
    pub(crate) jumped_at: [Option<f64>; 2],
}

impl MarkerTrack {
    const NEW: MarkerTrack = MarkerTrack {
        seen: false,
        offset: DVec3::ZERO,
        offset_set: false,
        world: [DVec3::ZERO; 2],
        valid: 0,
        vel: DVec3::ZERO,
        vel_set: false,
        last_seen: None,
        palm_last: None,
        palm_vel: DVec3::ZERO,
        palm_vel_var: 0.0,
        subject_offset: [None; ENSEMBLE],
        innovation_var: 0.0,
        jumped_at: [None; 2],
    };
}

/// What the tracker knows after a frame.
#[derive(Debug, Clone)]
pub(crate) struct State {
    pub(crate) frame: usize,
    pub(crate) time: f64,
    pub(crate) posture: Posture,
    /// World translation velocity (mm/s) and angular velocity (rad/s).
    wrist_vel: (DVec3, DVec3),
    wrist_vel_set: bool,
    /// Last time the wrist was fit from palm markers.
    pub(crate) wrist_fit_time: Option<f64>,
    /// Per digit: (abd, base, mid) velocity, rad/s.
    digit_vel: [[f64; 3]; 5],
    digit_vel_set: [bool; 5],
    /// Per digit and free angle (abd, base, middle): determined by observations in the
    /// last frame.
    dof_seen: [[bool; 3]; 5],
    /// Per digit: last time any of its markers was observed.
    pub(crate) digit_obs_time: [Option<f64>; 5],
    pub(crate) markers: Vec<MarkerTrack>,
    /// The online linear model of this subject's digit markers.
    pub(crate) subject: SubjectModel,
    /// Per source of the hidden-marker prediction (own path, model, subject): the learned
    /// scale of its nominal variance.
    pub(crate) source_scale: [f64; SOURCES],
    /// The last frame's digit and palm observations in its palm frame (all `None` when its
    /// wrist was not fit): the regression's inputs at a marker's last sighting.
    pub(crate) last_palm: Vec<Option<DVec3>>,
    /// `last_palm` with each jumped sample replaced by its prediction (the digit fit's input).
    pub(crate) last_fit_palm: Vec<Option<DVec3>>,
    /// The last frame's model markers at its fitted posture (palm frame, without offsets).
    pub(crate) last_model_palm: Vec<DVec3>,
    /// Per marker: its palm-frame velocity (mm/s) from the frame before the last to the
    /// last, when both frames' wrists were fit and both samples were fitted as observed
    /// (neither jumped): the marker's own path, which [`crate::jump`] extrapolates.
    pub(crate) path_vel: Vec<Option<DVec3>>,
}

/// The outcome of a frame's fit that the state update needs.
pub(crate) struct FrameFit<'a> {
    pub(crate) time: f64,
    pub(crate) posture: Posture,
    pub(crate) source: WristSource,
    pub(crate) dof_seen: [[bool; 3]; 5],
    pub(crate) wrist_fit_time: Option<f64>,
    pub(crate) digit_obs_time: [Option<f64>; 5],
    /// Per marker: the observation (world, and in the frame's palm frame).
    pub(crate) obs: &'a [Option<DVec3>],
    pub(crate) obs_palm: &'a [Option<DVec3>],
    /// `obs_palm` with each jumped sample replaced by its prediction.
    pub(crate) fit_palm: &'a [Option<DVec3>],
    /// Per marker: its squared innovation (mm²) in this frame, when measured and not a jump.
    pub(crate) innovation_sq: &'a [Option<f64>],
    /// Per marker: the model at the fitted posture (palm frame, no offset).
    pub(crate) marker_palm: &'a [DVec3],
    /// Per marker: the reported world position (observed or predicted).
    pub(crate) estimated_world: &'a [DVec3],
    /// How right each source of the hidden-marker prediction would have been.
    pub(crate) judged: &'a [(usize, f64)],
    /// Per marker that disappeared in this frame: the subject regression's error at its
    /// last sighting.
    pub(crate) subject_offset: &'a [[Option<DVec3>; ENSEMBLE]],
}

/// The offset of marker `i` (zero before the first frame).
#[inline]
pub(crate) fn offset_of(st: Option<&State>, i: usize) -> DVec3 {
    st.map_or(DVec3::ZERO, |s| s.markers[i].offset)
}

/// Velocity kept after `dt` seconds without observations.
fn decay(c: &Compiled, dt: f64) -> f64 {
    if c.config.params.damping >= 1.0 {
        1.0
    } else {
        c.config.params.damping.powf(dt / 0.1)
    }
}

fn smoothing_gain(c: &Compiled, dt: f64) -> f64 {
    let tau = c.config.params.velocity_smoothing_s;
    if tau <= 0.0 {
        1.0
    } else {
        1.0 - (-dt / tau).exp()
    }
}

impl State {
    /// Stage *predict*: the posture at `dt` after the state — the wrist at constant
    /// velocity, the digits extrapolated from their angle velocity, clamped, and (while
    /// hidden) eased to rest. Reads the state's posture and velocities.
    pub(crate) fn predict(&self, c: &Compiled, dt: f64) -> Posture {
        let w = &self.posture.wrist;
        let wrist = WristPose {
            translation: w.translation + self.wrist_vel.0 * dt,
            rotation: (DQuat::from_scaled_axis(self.wrist_vel.1 * dt) * w.rotation).normalize(),
        };
        let ease = if c.config.params.rest_time_constant_s.is_finite() {
            (-dt / c.config.params.rest_time_constant_s).exp()
        } else {
            1.0
        };
        let digits = std::array::from_fn(|i| {
            let ch = c.hand.chain(Digit::ALL[i]);
            let a = &self.posture.digits[i];
            let v = self.digit_vel[i];
            let mut x = [
                a.abd + v[0] * dt,
                a.flex[0] + v[1] * dt,
                a.flex[1] + v[2] * dt,
            ];
            let r = ch.rest();
            let rx = [r.abd, r.flex[0], r.flex[1]];
            for k in 0..3 {
                if !self.dof_seen[i][k] {
                    x[k] = rx[k] + (x[k] - rx[k]) * ease;
                }
            }
            let mut p = DigitAngles::coupled(x[0], x[1], x[2], ch.coupling());
            p.mid_abd = a.mid_abd;
            ch.clamp(&p)
        });
        Posture { wrist, digits }
    }

    /// Stage *update state*, first frame: the state of a fit with no history.
    pub(crate) fn first(c: &Compiled, frame: usize, fit: &FrameFit<'_>) -> State {
        let mut markers = vec![MarkerTrack::NEW; c.len()];
        update_tracks(c, &mut markers, fit, 0.0, 1.0);
        let digit_markers = (0..c.len())
            .filter(|&i| matches!(c.kinds[i], Kind::Digit(..)))
            .collect();
        let digit_of = (0..c.len())
            .filter_map(|i| match c.kinds[i] {
                Kind::Digit(ChainPlace { digit: d, .. }) => Some(d.index()),
                Kind::Palm(_) => None,
            })
            .collect();
        let mut subject = SubjectModel::new(digit_markers, digit_of);
        if fit.source == WristSource::Rigid {
            subject.learn(fit.obs_palm);
        }
        State {
            frame,
            time: fit.time,
            posture: fit.posture,
            wrist_vel: (DVec3::ZERO, DVec3::ZERO),
            wrist_vel_set: false,
            wrist_fit_time: fit.wrist_fit_time,
            digit_vel: [[0.0; 3]; 5],
            digit_vel_set: [false; 5],
            dof_seen: fit.dof_seen,
            digit_obs_time: fit.digit_obs_time,
            markers,
            subject,
            source_scale: [1.0; SOURCES],
            last_palm: Vec::new(),
            last_fit_palm: Vec::new(),
            path_vel: Vec::new(),
            last_model_palm: Vec::new(),
        }
        .with_last_palm(fit)
    }

    /// Stage *update state*: the marker tracks and offsets, the wrist and digit velocities
    /// (smoothed over fitted frames, damped while unobserved), the posture and the times.
    pub(crate) fn advance(&mut self, c: &Compiled, frame: usize, fit: &FrameFit<'_>) {
        let dt = fit.time - self.time;
        let decay = decay(c, dt);
        let gain = smoothing_gain(c, dt);
        update_tracks(c, &mut self.markers, fit, dt, gain);
        if fit.source == WristSource::Rigid {
            self.subject.learn(fit.obs_palm);
        }
        update_scales(&mut self.source_scale, fit.judged);
        let wrist = fit.posture.wrist;
        let wrist_fit = fit.source != WristSource::Predicted;
        let (mut lin, mut ang) = self.wrist_vel;
        if wrist_fit && self.wrist_fit_time == Some(self.time) {
            let il = (wrist.translation - self.posture.wrist.translation) / dt;
            let mut dq = wrist.rotation * self.posture.wrist.rotation.inverse();
            if dq.w < 0.0 {
                dq = -dq;
            }
            let ia = dq.to_scaled_axis() / dt;
            let g = if self.wrist_vel_set { gain } else { 1.0 };
            lin += g * (il - lin);
            ang += g * (ia - ang);
            self.wrist_vel_set = true;
        } else if !wrist_fit {
            lin *= decay;
            ang *= decay;
        }
        self.wrist_vel = (lin, ang);
        for d in 0..5 {
            let a = &fit.posture.digits[d];
            let o = &self.posture.digits[d];
            let v = &mut self.digit_vel[d];
            let lim = c.hand.chain(Digit::ALL[d]).limits();
            let x = [a.abd, a.flex[0], a.flex[1]];
            let xo = [o.abd, o.flex[0], o.flex[1]];
            let r = [lim.abd, lim.base, lim.mid];
            let g = if self.digit_vel_set[d] { gain } else { 1.0 };
            let mut updated = false;
            for k in 0..3 {
                if fit.dof_seen[d][k] && self.dof_seen[d][k] {
                    v[k] += g * ((x[k] - xo[k]) / dt - v[k]);
                    updated = true;
                } else if !fit.dof_seen[d][k] {
                    v[k] *= decay;
                    if x[k] <= r[k].min || x[k] >= r[k].max {
                        v[k] = 0.0;
                    }
                }
            }
            self.digit_vel_set[d] |= updated;
        }
        self.frame = frame;
        self.time = fit.time;
        self.posture = fit.posture;
        self.wrist_fit_time = fit.wrist_fit_time;
        self.dof_seen = fit.dof_seen;
        self.digit_obs_time = fit.digit_obs_time;
        self.set_path_vel(fit, dt);
        self.set_last_palm(fit);
    }

    /// [`State::path_vel`] from the last frame's samples to `fit`'s, `dt` later.
    fn set_path_vel(&mut self, fit: &FrameFit<'_>, dt: f64) {
        self.path_vel.clear();
        let now = fit.fit_palm.iter().zip(fit.obs_palm);
        let last = self.last_fit_palm.iter().zip(&self.last_palm);
        let as_observed = |(f, o): (&Option<DVec3>, &Option<DVec3>)| f.filter(|f| *o == Some(*f));
        if fit.source == WristSource::Predicted
            || dt <= 0.0
            || self.last_palm.len() != fit.obs_palm.len()
        {
            self.path_vel.resize(fit.obs_palm.len(), None);
        } else {
            self.path_vel.extend(
                now.zip(last)
                    .map(|(n, l)| Some((as_observed(n)? - as_observed(l)?) / dt)),
            );
        }
    }

    fn with_last_palm(mut self, fit: &FrameFit<'_>) -> State {
        self.set_last_palm(fit);
        self
    }

    /// The frame's palm-frame observations when its wrist was fit, else none.
    fn set_last_palm(&mut self, fit: &FrameFit<'_>) {
        self.last_palm.clear();
        self.last_fit_palm.clear();
        self.last_model_palm.clear();
        self.last_model_palm.extend_from_slice(fit.marker_palm);
        if fit.source == WristSource::Predicted {
            self.last_palm.resize(fit.obs_palm.len(), None);
            self.last_fit_palm.resize(fit.obs_palm.len(), None);
        } else {
            self.last_palm.extend_from_slice(fit.obs_palm);
            self.last_fit_palm.extend_from_slice(fit.fit_palm);
        }
    }
}

/// The marker tracks: world velocity over consecutive observations, last seen time, the
/// model offsets (from reliable frames), the last two estimated positions.
fn update_tracks(c: &Compiled, tracks: &mut [MarkerTrack], fit: &FrameFit<'_>, dt: f64, gain: f64) {
    let wrist_fit = fit.source != WristSource::Predicted;
    // The palm-frame velocity's smoothing gain, per interval since the last observation
    // (one `exp` for the markers seen in the last frame, which share it).
    let mut palm_gain: Option<(f64, f64)> = None;
    let innovation_gain = 1.0 - (-dt / INNOVATION_SMOOTHING_S).exp();
    for (i, t) in tracks.iter_mut().enumerate() {
        let obs = fit.obs[i];
        match (t.seen, obs) {
            (true, Some(w)) if dt > 0.0 => {
                let inst = (w - t.world[1]) / dt;
                let g = if t.vel_set { gain } else { 1.0 };
                t.vel += g * (inst - t.vel);
                t.vel_set = true;
            }
            _ => {
                t.vel = DVec3::ZERO;
                t.vel_set = false;
            }
        }
        if obs.is_some() {
            t.last_seen = Some(fit.time);
        }
        if fit.obs_palm[i].is_some() && fit.fit_palm.get(i).is_some_and(|f| *f != fit.obs_palm[i]) {
            t.jumped_at = [Some(fit.time), t.jumped_at[0]];
        }
        if let Some(e2) = fit.innovation_sq.get(i).copied().flatten() {
            t.innovation_var += innovation_gain * (e2 - t.innovation_var);
        }
        // Offsets are learned from reliable frames only: a fitted wrist and, for a
        // digit marker, its digit's tip seen (the fit does not depend on the marker).
        let reliable = wrist_fit
            && match c.kinds[i] {
                Kind::Palm(_) => fit.source == WristSource::Rigid,
                Kind::Digit(ChainPlace { digit: d, .. }) => {
                    c.tip[d.index()].is_some_and(|t| fit.obs[t].is_some())
                }
            };
        if let Some(w) = fit.obs_palm[i].filter(|_| reliable) {
            let resid = w - fit.marker_palm[i];
            if resid.is_finite() {
                if t.offset_set {
                    t.offset += OFFSET_GAIN * (resid - t.offset);
                } else {
                    t.offset = resid;
                    t.offset_set = true;
                }
                t.offset = t.offset.clamp_length_max(OFFSET_MAX_MM);
            }
        }
        if let Some(p) = fit.obs_palm[i].filter(|_| wrist_fit) {
            match t.palm_last {
                Some((q, tq)) if t.seen && fit.time > tq => {
                    let interval = fit.time - tq;
                    let inst = (p - q) / interval;
                    let g = match palm_gain {
                        Some((h, g)) if h == interval => g,
                        _ => {
                            let g = 1.0 - (-interval / PALM_VEL_SMOOTHING_S).exp();
                            palm_gain = Some((interval, g));
                            g
                        }
                    };
                    let innovation = (inst - t.palm_vel).length_squared() / 3.0;
                    t.palm_vel += g * (inst - t.palm_vel);
                    t.palm_vel_var += g * (innovation * g / (2.0 - g) - t.palm_vel_var);
                }
                _ => t.palm_vel = DVec3::ZERO,
            }
            t.palm_last = Some((p, fit.time));
        }
        if obs.is_some() {
            t.subject_offset = [None; ENSEMBLE];
        } else if let Some(o) = fit
            .subject_offset
            .get(i)
            .filter(|o| o.iter().any(Option::is_some))
        {
            t.subject_offset = *o;
        }
        t.seen = obs.is_some();
        t.world = [t.world[1], fit.estimated_world[i]];
        t.valid = (t.valid + 1).min(2);
    }
}
