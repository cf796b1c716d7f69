//! Stage *markers*: every marker's reported estimate (observed, predicted or missing),
//! the disappear/reappear events, and the paper's fit error `e(j)` (split out of
//! [`crate::tracker`], issue #15).

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{ChainPlace, Digit, DigitAngles, WristPose};

use crate::compiled::{Compiled, Kind};
use crate::digit::{MAX_DIGIT_MARKERS, Trig, positions, top_link};
use crate::estimate::{Event, MarkerEstimate, MarkerStatus};
use crate::fit::DigitsFit;
use crate::state::{State, offset_of};
use crate::tracker::Scratch;
use crate::verify::SUSPECT_MM;

/// Every marker of the set at the fitted posture (right-hand palm frame, no offsets) into
/// `out`: the predictions of the hidden markers, the fit error and the offsets use them.
pub(crate) fn model_markers(c: &Compiled, fit: &DigitsFit, out: &mut Vec<DVec3>) {
    out.clear();
    out.extend(c.kinds.iter().map(|&k| match k {
        Kind::Palm(p) => p,
        Kind::Digit(..) => DVec3::ZERO,
    }));
    for d in Digit::ALL {
        model_digit_markers(c, fit, d, out);
    }
}

/// Digit `d`'s markers at the fitted posture into `out` (as [`model_markers`], which wrote
/// the others).
pub(crate) fn model_digit_markers(c: &Compiled, fit: &DigitsFit, d: Digit, out: &mut [DVec3]) {
    let di = d.index();
    let pos = fit.final_pos[di].unwrap_or_else(|| {
        let mut pos = [DVec3::ZERO; MAX_DIGIT_MARKERS];
        positions(
            c.hand.chain(d),
            &fit.digits[di],
            &c.digit_points[di],
            &mut pos,
        );
        pos
    });
    for (&i, p) in c.digit_markers[di].iter().zip(&pos) {
        out[i] = *p;
    }
}

/// Every marker of the set at the digit angles `digits` (right-hand palm frame, no offsets;
/// [`Compiled::model_palm`] bit for bit) into `out`, and per digit the chain's trigonometry
/// there (`None` for a thumb with an MCP abduction, which takes the chain's own): the jump
/// check's model markers at the prediction, whose trigonometry starts the warm digit fits.
pub(crate) fn model_markers_at(
    c: &Compiled,
    digits: &[DigitAngles; 5],
    out: &mut Vec<DVec3>,
    trig: &mut [Option<Trig>; 5],
) {
    out.clear();
    out.extend(c.kinds.iter().map(|&k| match k {
        Kind::Palm(p) => p,
        Kind::Digit(..) => DVec3::ZERO,
    }));
    for d in Digit::ALL {
        let di = d.index();
        let (chain, a, points) = (c.hand.chain(d), &digits[di], &c.digit_points[di]);
        let mut pos = [DVec3::ZERO; MAX_DIGIT_MARKERS];
        trig[di] = None;
        if a.mid_abd == 0.0 && points.len() <= MAX_DIGIT_MARKERS {
            let t = Trig::new(&chain.links(), a, top_link(points));
            t.place(chain, points, &mut pos);
            trig[di] = Some(t);
        } else {
            positions(chain, a, points, &mut pos);
        }
        for (&i, p) in c.digit_markers[di].iter().zip(&pos) {
            out[i] = *p;
        }
    }
}

/// When a hidden marker is still reported: the wrist and (for a digit marker) its digit
/// observed within the last `limit` seconds.
pub(crate) struct Support {
    pub(crate) time_s: f64,
    pub(crate) limit: f64,
    pub(crate) wrist_fit_time: Option<f64>,
    pub(crate) digit_obs_time: [Option<f64>; 5],
}

impl Support {
    fn recent(&self, t: Option<f64>) -> bool {
        t.is_some_and(|t| self.time_s - t <= self.limit)
    }

    fn supports(&self, k: Kind) -> bool {
        match k {
            Kind::Palm(_) => self.recent(self.wrist_fit_time),
            Kind::Digit(ChainPlace { digit: d, .. }) => {
                self.recent(self.wrist_fit_time) && self.recent(self.digit_obs_time[d.index()])
            }
        }
    }
}

/// Stage *markers*: every marker's estimate (observed, predicted at the fitted posture plus
/// its offset, or missing) and the disappear/reappear events. Writes the reported world
/// positions into `s.estimated_world`.
pub(crate) fn estimate_markers(
    c: &Compiled,
    st: Option<&State>,
    wrist: &WristPose,
    obs: &[Option<DVec3>],
    point_of: Option<&[Option<usize>]>,
    support: &Support,
    s: &mut Scratch,
) -> (Vec<MarkerEstimate>, Vec<Event>) {
    let n = c.len();
    let mut markers = Vec::with_capacity(n);
    let mut events = Vec::new();
    s.estimated_world.clear();
    for i in 0..n {
        let point = point_of.and_then(|p| p[i]);
        let e = match obs[i] {
            Some(w) => {
                s.estimated_world.push(w);
                MarkerEstimate {
                    status: MarkerStatus::Observed,
                    position: Some(w.to_array()),
                    point,
                }
            }
            None => {
                let palm = s.hidden_palm[i].unwrap_or(s.marker_palm[i] + offset_of(st, i));
                let world_pred = c.hand.palm_to_world(wrist, palm);
                s.estimated_world.push(world_pred);
                if support.supports(c.kinds[i]) {
                    MarkerEstimate {
                        status: MarkerStatus::Predicted,
                        position: Some(world_pred.to_array()),
                        point,
                    }
                } else {
                    MarkerEstimate {
                        status: MarkerStatus::Missing,
                        position: None,
                        point,
                    }
                }
            }
        };
        if let Some(st) = st {
            let was = st.markers[i].seen;
            let is = obs[i].is_some();
            if was && !is {
                events.push(Event::Disappeared { marker: i });
            } else if !was && is {
                events.push(Event::Reappeared { marker: i });
            }
        }
        markers.push(e);
    }
    (markers, events)
}

/// The paper's fit error `e(j) = Σ d_i / Σ L_i` over the digits whose tip is observed; an
/// [`Event::Suspect`] per tip with `d_i` above [`SUSPECT_MM`].
pub(crate) fn fit_error(
    c: &Compiled,
    wrist: &WristPose,
    obs: &[Option<DVec3>],
    marker_palm: &[DVec3],
    events: &mut Vec<Event>,
) -> Option<f64> {
    let mut num = 0.0;
    let mut den = 0.0;
    for d in Digit::ALL {
        if let Some(i) = c.tip[d.index()]
            && let Some(w) = obs[i]
        {
            let model = c.hand.palm_to_world(wrist, marker_palm[i]);
            let dist = (model - w).length();
            if dist > SUSPECT_MM {
                events.push(Event::Suspect { marker: i });
            }
            num += dist;
            den += c.digit_length[d.index()];
        }
    }
    (den > 0.0).then(|| num / den)
}
