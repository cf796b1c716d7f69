//! Stage *predict hidden markers*: where each hidden digit marker is, in the palm frame of
//! the frame's wrist fit, from three sources blended by how far each can be trusted:
//!
//! * **model** — the kinematic estimate: the forward kinematics of the digit angles fit to
//!   the digit's seen markers (the chain constraints; the prediction for what they do not
//!   determine) plus the marker's model offset (the calibrated placement);
//! * **own path** — the marker's last palm-frame observation continued by its damped
//!   palm-frame velocity;
//! * **subject** — the ridge regression of the marker on the digit markers seen in this
//!   frame, learned online from this subject's frames ([`crate::subject`]).
//!
//! The blend is the inverse-variance mean, each source's variance growing with the time
//! the marker has been hidden `t`: own path `σ_P² = K_PATH · t³` (a random walk in
//! acceleration), model `σ_M² = M0 + K_MODEL · t`, subject `σ_R² = s²_R + R0` with `s²_R`
//! the regression's residual variance so far. The blend then drives the digit fit as a
//! pseudo-observation of the hidden marker (the chain constraints from the digit's seen
//! markers still hold) and is the reported position.

use handpose_kinematics::glam::DVec3;

use crate::compiled::{Compiled, Kind};
use crate::state::State;
use crate::subject::SubjectCache;

/// Own path: variance growth, mm² / s³.
const K_PATH: f64 = 1.0e4;
/// Own path: variance floor, mm².
const P0: f64 = 0.05;
/// Model: variance at the start of a gap, mm².
const M0: f64 = 4.0;
/// Model: variance growth, mm² / s.
const K_MODEL: f64 = 20.0;
/// Subject regression: variance added to its residual variance, mm².
const R0: f64 = 0.5;

/// Time constant (s) of the decay of the own path's velocity.
const PATH_TAU_S: f64 = 0.15;

/// Per digit marker hidden in this frame and seen before, its predicted palm-frame position
/// into `out` (`None` elsewhere). Reads the state's tracks and subject model, the frame's
/// palm-frame observations `obs_palm` and the model's markers `marker_palm` at the posture
/// fit to the seen markers.
#[allow(clippy::too_many_arguments)]
pub(crate) fn predict_hidden(
    c: &Compiled,
    st: &State,
    cache: &mut SubjectCache,
    time_s: f64,
    obs_palm: &[Option<DVec3>],
    marker_palm: &[DVec3],
    subject: &mut Vec<Option<(DVec3, f64)>>,
    out: &mut Vec<Option<DVec3>>,
) {
    let n = c.len();
    out.clear();
    out.resize(n, None);
    subject.clear();
    subject.resize(n, None);
    if !obs_palm
        .iter()
        .zip(&c.kinds)
        .any(|(o, k)| o.is_none() && matches!(k, Kind::Digit(..)))
    {
        return;
    }
    st.subject.predict(cache, obs_palm, subject);
    for i in 0..n {
        if obs_palm[i].is_some() || !matches!(c.kinds[i], Kind::Digit(..)) {
            continue;
        }
        let t = &st.markers[i];
        let Some((last, last_time)) = t.palm_last else {
            continue;
        };
        let gap = (time_s - last_time).max(0.0);
        let mut num = DVec3::ZERO;
        let mut den = 0.0;
        let mut add = |p: DVec3, var: f64| {
            let w = 1.0 / var.max(1e-6);
            num += w * p;
            den += w;
        };
        let decay = PATH_TAU_S * (1.0 - (-gap / PATH_TAU_S).exp());
        add(last + t.palm_vel * decay, P0 + K_PATH * gap * gap * gap);
        let model = marker_palm[i] + t.offset;
        add(model, M0 + K_MODEL * gap);
        if let Some((p, var)) = subject[i] {
            add(p, var + R0);
        }
        let p = num / den;
        if p.is_finite() {
            out[i] = Some(p);
        }
    }
}
