//! One-sample jumps of a digit marker. Real recordings have them: a marker's
//! reconstruction jumps 5–10 mm for a frame (often when it passes close to another marker)
//! and comes back. Fitted, such a sample spikes the digit's joints.
//!
//! A digit marker's sample *jumped* when it moved, in the palm frame since the last frame,
//! more than the digit's predicted motion moves its model marker by over
//! [`JUMP_MM_AT_100HZ`] (scaled to the frame interval and by the marker's [`lever`]) and over [`JUMP_SIGMAS`] times its
//! usual innovation, while every other seen marker of the digit moved as predicted (within
//! half of its own limit), and it did not stay where it jumped to. The sample is kept as
//! observed — its label and reported position are unchanged — but the digit is fitted to
//! its predicted position instead (the marker's last trusted position moved by the model).
//!
//! The innovation is the smaller of two: against the digit's predicted motion, and against
//! the marker's own path extrapolated ([`State::path_vel`], when its last two samples were
//! fitted as observed). On the real glove the digit's prediction is often 1–2 mm off where
//! the marker's own path is within 0.1–0.4 mm (a flexing ring finger: `ring_tip` 2 mm every
//! frame against the prediction, 0.1–0.8 mm against its path), so a 3–4 mm one-frame jump
//! hid under a limit set by the prediction's error (`ring_middle` at frame 920, 3.4 mm
//! against a 4.6 mm limit; `little_middle` at 3730–3732); a sample is jumped only when
//! neither explains it, and the running rms is of that smaller innovation.

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{ChainPlace, Digit, DigitAngles};

use crate::compiled::{Compiled, Kind};
use crate::state::State;

/// Least innovation (mm) of a jumped digit sample at 100 Hz: a bound on a marker's
/// acceleration (40 m/s²), scaled by `(dt / 0.01 s)²` at other frame intervals.
pub const JUMP_MM_AT_100HZ: f64 = 4.0;

/// How far a digit marker is from its digit's base joint, as a fraction of how far the tip
/// marker is (1 for a palm marker), in the zero posture: the acceleration bound
/// [`JUMP_MM_AT_100HZ`] is the tip's, and a digit's fast motions are rotations about its base
/// joint, so a marker halfway along the digit moves half as far (on the real glove
/// `little_middle`, 0.5, flickers between two reconstructions 3.3 mm apart while the tip
/// holds still).
pub(crate) fn lever(c: &Compiled, i: usize) -> f64 {
    let Kind::Digit(ChainPlace { digit: d, .. }) = c.kinds[i] else {
        return 1.0;
    };
    let chain = c.hand.chain(d);
    let zero = [DigitAngles::coupled(0.0, 0.0, 0.0, chain.coupling()); 5];
    let tip = (chain.tip_marker(&zero[d.index()]) - chain.base()).length();
    let here = (c.model_palm(c.kinds[i], &zero) - chain.base()).length();
    if tip > 0.0 {
        (here / tip).min(1.0)
    } else {
        1.0
    }
}

/// A jumped sample's innovation is also over this many times the marker's usual
/// innovation (its running rms, [`crate::state::MarkerTrack::innovation_var`]).
pub const JUMP_SIGMAS: f64 = 5.0;

/// What [`hold_jumps`] found in a frame.
#[derive(Debug, Clone, Default)]
pub(crate) struct Jumps {
    /// The palm-frame samples the digits are fitted to: the observations, each jumped
    /// sample replaced by its predicted position.
    pub(crate) fit_palm: Vec<Option<DVec3>>,
    /// Per marker: its squared innovation (mm²) when it was seen in both frames and did not
    /// jump, clipped at the marker's jump limit: a sample that stayed where it jumped to (a
    /// step) counts as one at the limit, so a step does not open the limit for the next
    /// second (on the real recording a ring marker flickering between two reconstructions
    /// raised its limit from 5.4 to 7 mm and let a 4.9 mm flicker spike the digit).
    pub(crate) innovation_sq: Vec<Option<f64>>,
    /// The markers whose sample jumped.
    pub(crate) held: Vec<usize>,
}

/// Finds the jumped digit samples of the frame at `time_s` (see the module docs):
/// `obs_palm` are its palm-frame observations, `pred_palm` the model's markers at the
/// digits' predicted angles ([`crate::markers::model_markers_at`]). Without a state (the
/// first frame) nothing has jumped.
pub(crate) fn hold_jumps(
    c: &Compiled,
    st: Option<&State>,
    time_s: f64,
    pred_palm: &[DVec3],
    obs_palm: &[Option<DVec3>],
    out: &mut Jumps,
) {
    out.fit_palm.clear();
    out.fit_palm.extend_from_slice(obs_palm);
    out.innovation_sq.clear();
    out.innovation_sq.resize(obs_palm.len(), None);
    out.held.clear();
    let Some(st) = st else {
        return;
    };
    let dt = time_s - st.time;
    let floor = JUMP_MM_AT_100HZ * (dt / 0.01).powi(2);
    for d in Digit::ALL {
        let mut jumped: Option<(usize, DVec3)> = None;
        let mut several = false;
        let (mut seen, mut agree) = (0, 0);
        for &i in &c.digit_markers[d.index()] {
            let (Some(o), Some(raw), Some(last), Some(model_last)) = (
                obs_palm[i],
                st.last_palm.get(i).copied().flatten(),
                st.last_fit_palm.get(i).copied().flatten(),
                st.last_model_palm.get(i),
            ) else {
                continue;
            };
            seen += 1;
            let moved = pred_palm[i] - *model_last;
            let predicted = last + moved;
            // The marker's own path extrapolated (when its last two samples were fitted as
            // observed: then `last` is `raw`).
            let path = st
                .path_vel
                .get(i)
                .copied()
                .flatten()
                .map(|v| (o - last - v * dt).length());
            let e = path.map_or((o - predicted).length(), |p| {
                p.min((o - predicted).length())
            });
            let limit = (floor * c.lever[i]).max(JUMP_SIGMAS * st.markers[i].innovation_var.sqrt());
            // A sample that stays where it jumped to is where the marker is.
            let from_raw = (o - raw - moved).length();
            let steady = path.map_or(from_raw, |p| p.min(from_raw)) <= limit;
            if e > limit && !steady {
                several |= jumped.is_some();
                jumped = Some((i, predicted));
            } else {
                out.innovation_sq[i] = Some(e.min(limit).powi(2));
                if e < 0.5 * limit {
                    agree += 1;
                }
            }
        }
        if let Some((i, predicted)) = jumped
            && !several
            && seen >= 2
            && agree == seen - 1
        {
            out.fit_palm[i] = Some(predicted);
            out.held.push(i);
        }
    }
}
