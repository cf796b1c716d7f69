//! The thumb's placement: the average thumb placed with the fingers' palm frame, then fit.

use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::{Digit, WristPose};

use crate::functional::{self, ChainFit, FitReport};

use super::phalanges::{
    block_spread, phalanx_sum, phalanx_sum_model, posterior, rescaled, spread_reason,
};
use super::place::{Rejection, Scene, thumb_opts};
use super::{LENGTH_TOLERANCE, MIN_PLACEMENT_FRAMES};

/// The thumb: the average thumb placed with the palm frame `pose` (the layout fit's,
/// yaw-corrected where the layout holds: `zero::thumb_frame`) at the hand's scale `sigma`, then fit twice: once to measure its phalanges (combined with the prior as
/// the fingers'), then from the placement again with those lengths fixed and its base and
/// frame held near the placement (`functional` `THUMB_PRIOR`, issue #10). `None`
/// when the set has no recorded thumb link and tip marker; else its link marker, the fit,
/// the phalanges' relative standard error and why they are from the prior.
#[allow(clippy::type_complexity)]
pub(super) fn fit_thumb(
    scene: &Scene,
    pose: &WristPose,
    sigma: f64,
) -> Option<Result<(usize, FitReport, f64, Option<String>), Rejection>> {
    let (set, model) = (scene.set, scene.model);
    let (ti, link, frac, dorsal) = functional::link_marker(set, Digit::Thumb)?;
    if scene.columns[ti].is_none() || set.tip_of(Digit::Thumb).is_none() {
        return None;
    }
    let g = model.digits.get(Digit::Thumb);
    let v = |t: (f64, f64, f64)| DVec3::new(t.0, t.1, t.2);
    let rotation: DQuat = pose.rotation;
    let u0 = rotation * v(g.rest_direction).normalize();
    let n0 = v(g.dorsal_normal);
    let n0 = rotation
        * (n0 - v(g.rest_direction).normalize() * n0.dot(v(g.rest_direction).normalize()))
            .normalize();
    let l = g.links_mm;
    let links = [l.0 * sigma, l.1 * sigma, l.2 * sigma];
    let init = ChainFit {
        base: pose.to_world(v(g.base_mm) * sigma),
        u0,
        n: n0,
        links,
        tip: (
            g.tip_marker.along_fraction * links[2],
            g.tip_marker.dorsal_mm,
        ),
        marker: (link, frac * links[link], dorsal),
    };
    let obs = scene.obs_of(Digit::Thumb, ti);
    let opts = thumb_opts(false);
    let Some(rep) = functional::fit_chain(Digit::Thumb, g, &init, &obs, MIN_PLACEMENT_FRAMES, opts)
    else {
        return Some(Err((
            Digit::Thumb,
            format!("{}: the chain fit failed", set.markers[ti].name),
        )));
    };
    let rel = block_spread(Digit::Thumb, g, &rep.fit, &obs, opts);
    let why = (rel * 2.0 > LENGTH_TOLERANCE).then(|| spread_reason(rel));
    let sum = phalanx_sum_model(model, Digit::Thumb);
    let observed = phalanx_sum(&rep.fit, Digit::Thumb) / sum;
    let combined = posterior(observed, rel, sigma);
    let start = rescaled(&init, Digit::Thumb, combined * sum);
    let fixed = functional::fit_chain(
        Digit::Thumb,
        g,
        &start,
        &obs,
        MIN_PLACEMENT_FRAMES,
        thumb_opts(true),
    );
    Some(Ok((ti, fixed.unwrap_or(rep), rel, why)))
}
