//! The placement itself: technical frame, per-finger centre and chain fits, the palm
//! frame from the fitted MCP centres, the thumb, and the model written from the fits.

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{
    Attachment, Digit, DigitChain, Digits, HandModel, MarkerSet, WristPose, fit_rigid,
};
use handpose_markers::MarkerSequence;
use rayon::prelude::*;

use crate::frames;
use crate::functional::{self, ChainFit, DigitObs};

use super::circle::plane_circle;
use super::phalanges::{
    block_spread, middle_moves, observed_phalanx_scale, phalanx_sum, phalanx_sum_model, posterior,
    rescaled, spread_reason,
};
use super::{
    CentreFit, CentreShape, GeometryFit, LENGTH_TOLERANCE, MIN_PLACEMENT_FRAMES, PalmPlacement,
    Placed, START_FRAMES,
};

/// Distances of a finger's link marker from its MCP centre from which the chain fit is
/// started (besides the circle's own), mm.
const START_RADII_MM: [f64; 3] = [24.0, 36.0, 48.0];

fn finger_opts(max_frames: usize, fix_lengths: bool) -> functional::FitOptions {
    functional::FitOptions {
        thumb_like: false,
        max_frames,
        fix_lengths,
    }
}

fn thumb_opts(fix_lengths: bool) -> functional::FitOptions {
    functional::FitOptions {
        thumb_like: true,
        max_frames: functional::MAX_FIT_FRAMES,
        fix_lengths,
    }
}

/// Places the palm frame when the set allows it (three or more recorded palm markers and at
/// least three fingers whose proximal-phalanx marker gives a centre). `None` otherwise.
pub(crate) fn place(
    seq: &MarkerSequence,
    columns: &[Option<usize>],
    set: &MarkerSet,
    model: &HandModel,
) -> Option<Placed> {
    let side = model.side;
    let palm: Vec<usize> = set
        .palm_markers()
        .into_iter()
        .filter(|&i| columns[i].is_some())
        .collect();
    if palm.len() < 3 {
        return None;
    }
    let fingers: Vec<(Digit, usize)> = [Digit::Index, Digit::Middle, Digit::Ring, Digit::Little]
        .into_iter()
        .filter_map(|d| {
            set.markers
                .iter()
                .enumerate()
                .find(|(i, m)| {
                    columns[*i].is_some()
                        && matches!(m.attach, Attachment::Link { digit, link: 0, .. } if digit == d)
                })
                .map(|(i, _)| (d, i))
        })
        .collect();
    if fingers.len() < 3 {
        return None;
    }
    // Mean shape of the palm markers (generalised Procrustes over the complete frames).
    let n = seq.frame_count();
    let full: Vec<Vec<DVec3>> = (0..n)
        .filter_map(|k| {
            palm.iter()
                .map(|&i| frames::sample(seq, k, columns[i]))
                .collect::<Option<Vec<_>>>()
        })
        .collect();
    if full.len() < MIN_PLACEMENT_FRAMES {
        return None;
    }
    let centroid = |p: &[DVec3]| p.iter().copied().sum::<DVec3>() / p.len() as f64;
    let c0 = centroid(&full[0]);
    let mut shape: Vec<DVec3> = full[0].iter().map(|p| *p - c0).collect();
    let mut shape_rms = 0.0;
    for _ in 0..4 {
        let mut sum = vec![DVec3::ZERO; palm.len()];
        let mut ss = 0.0;
        let mut used = 0usize;
        for f in &full {
            let Ok(fit) = fit_rigid(&shape, f, None) else {
                continue;
            };
            used += 1;
            ss += fit.rms_mm * fit.rms_mm;
            for (j, p) in f.iter().enumerate() {
                sum[j] += fit.pose.to_palm(*p);
            }
        }
        if used == 0 {
            return None;
        }
        let mean: Vec<DVec3> = sum.iter().map(|p| *p / used as f64).collect();
        let c = centroid(&mean);
        shape = mean.iter().map(|p| *p - c).collect();
        shape_rms = (ss / used as f64).sqrt();
    }
    // Technical frame per frame.
    let mut tech: Vec<Option<WristPose>> = Vec::with_capacity(n);
    let (mut mp, mut wp) = (Vec::new(), Vec::new());
    for k in 0..n {
        mp.clear();
        wp.clear();
        for (j, &i) in palm.iter().enumerate() {
            if let Some(w) = frames::sample(seq, k, columns[i]) {
                mp.push(shape[j]);
                wp.push(w);
            }
        }
        tech.push(if mp.len() >= 3 {
            fit_rigid(&mp, &wp, None).ok().map(|f| f.pose)
        } else {
            None
        });
    }
    // Per finger: the flexion plane and the MCP centre (circle of the link marker), then the
    // whole chain's geometry fit in the technical frame.
    let obs_of = |d: Digit, link: usize| -> DigitObs {
        let tip = set.tip_of(d).and_then(|t| columns[t]);
        let sample = |k: usize, c: Option<usize>| {
            let t = tech[k]?;
            frames::sample(seq, k, c).map(|w| side.mirror(t.to_palm(w)))
        };
        DigitObs {
            tip: (0..n).map(|k| sample(k, tip)).collect(),
            link: (0..n).map(|k| sample(k, columns[link])).collect(),
        }
    };
    // The fingers are independent: fit on rayon (in the fingers' order, bit-identically
    // for any thread count).
    let per_finger = |&(d, i): &(Digit, usize)| {
        let obs = obs_of(d, i);
        let q: Vec<DVec3> = obs.link.iter().flatten().copied().collect();
        let both: Vec<DVec3> = obs
            .tip
            .iter()
            .zip(&obs.link)
            .filter_map(|(t, l)| Some([(*t)?, (*l)?]))
            .flatten()
            .collect();
        if both.len() < 2 * MIN_PLACEMENT_FRAMES {
            return Err((
                d,
                format!(
                    "{}: only {} frame(s) show it with the tip and the palm shape (need {MIN_PLACEMENT_FRAMES})",
                    set.markers[i].name,
                    both.len() / 2
                ),
            ));
        }
        let (mean, _, axes) = functional::pca(&both);
        let circle = match plane_circle(&q, axes[2], mean) {
            Ok(c) => c,
            Err(why) => {
                return Err((d, format!("{}: {why}", set.markers[i].name)));
            }
        };
        let Some((_, link, fraction, dorsal)) = functional::link_marker(set, d) else {
            return Ok(None);
        };
        let template = model.digits.get(d);
        // The circle's centre is poorly pinned along its mean radius (a marker that does
        // not move on an exact circle, steps of a millimetre when the camera set changes):
        // the chain fit starts from the circle's centre and from centres at other radii
        // along that direction, on a subset of the frames, and the best start is refined on
        // all of them.
        // The phalanges' length from the tip-to-link-marker distance (see
        // `observed_phalanx_scale`), the link marker at the set's place on its link.
        let candidates: Vec<(f64, f64)> =
            [middle_moves(d, template, &obs, (link, fraction, dorsal))]
                .into_iter()
                .filter_map(|moves| {
                    observed_phalanx_scale(d, template, &obs, (link, fraction, dorsal), moves)
                })
                .collect();
        if candidates.is_empty() {
            return Err((
                d,
                format!("{}: no tip-to-marker distance", set.markers[i].name),
            ));
        }
        let mean_q = q.iter().copied().sum::<DVec3>() / q.len() as f64;
        let radial = mean_q - circle.0;
        let mut best: Option<(functional::FitReport, (f64, f64))> = None;
        for (r, observed) in START_RADII_MM
            .iter()
            .map(|r| Some(*r))
            .chain([None])
            .flat_map(|r| candidates.iter().map(move |c| (r, *c)))
        {
            let centre = match r {
                Some(r) if radial.length() > 1e-6 => mean_q - radial * (r / circle.1.max(1.0)),
                Some(_) => continue,
                None => circle.0,
            };
            let Some(init) =
                functional::init_finger(template, d, centre, &obs, (link, fraction, dorsal))
            else {
                continue;
            };
            let init = rescaled(&init, d, observed.0 * phalanx_sum_model(model, d));
            if let Some(rep) = functional::fit_chain(
                d,
                template,
                &init,
                &obs,
                MIN_PLACEMENT_FRAMES,
                finger_opts(START_FRAMES, true),
            ) && best
                .as_ref()
                .is_none_or(|b| rep.cost_per_frame < b.0.cost_per_frame)
            {
                best = Some((rep, observed));
            }
        }
        let Some((start, observed)) = best else {
            return Err((d, format!("{}: no initial geometry", set.markers[i].name)));
        };
        let opts = finger_opts(functional::MAX_FIT_FRAMES, true);
        match functional::fit_chain(d, template, &start.fit, &obs, MIN_PLACEMENT_FRAMES, opts) {
            Some(fit) => Ok(Some((d, i, circle, q.len(), fit, observed.1, obs))),
            None => Err((d, format!("{}: the chain fit failed", set.markers[i].name))),
        }
    };
    let mut found = Vec::new();
    let mut rejected = Vec::new();
    for r in fingers.par_iter().map(per_finger).collect::<Vec<_>>() {
        match r {
            Ok(Some(f)) => found.push(f),
            Ok(None) => {}
            Err(e) => rejected.push(e),
        }
    }
    if found.len() < 3 {
        return None;
    }
    let m: Vec<DVec3> = found
        .iter()
        .map(|(d, ..)| {
            let g = model.digits.get(*d);
            DVec3::new(g.base_mm.0, g.base_mm.1, g.base_mm.2)
        })
        .collect();
    // The hand's scale: the fingers' phalanx lengths relative to the average hand's, pooled
    // with the weights of their block uncertainties (what the markers observe best).
    let (mut num, mut den) = (0.0, 0.0);
    for f in &found {
        let w = 1.0 / f.5.max(0.005).powi(2);
        num += w * phalanx_sum(&f.4.fit, f.0) / phalanx_sum_model(model, f.0);
        den += w;
    }
    let range = handpose_kinematics::model::SCALE_RANGE;
    let sigma = num / den;
    if !(sigma.is_finite() && sigma > range.0 && sigma < range.1) {
        return None;
    }
    // Each finger's phalanges: the observed scale combined with the prior (the hand's scale,
    // a digit varying by [`PRIOR_DIGIT_SD`] about it) by their precisions; refit with the
    // combined lengths fixed when they differ from the observed. Determined when the data
    // alone pin them within the tolerance.
    let mut verdicts: Vec<(Digit, Option<String>)> = Vec::new();
    for f in found.iter_mut() {
        let (d, rel) = (f.0, f.5);
        let observed = phalanx_sum(&f.4.fit, d) / phalanx_sum_model(model, d);
        let combined = posterior(observed, rel, sigma);
        verdicts.push((
            d,
            (rel * 2.0 > LENGTH_TOLERANCE).then(|| spread_reason(rel)),
        ));
        if (combined / observed - 1.0).abs() < 1e-4 {
            continue;
        }
        let template = model.digits.get(d);
        let init = rescaled(&f.4.fit, d, combined * phalanx_sum_model(model, d));
        if let Some(rep) = functional::fit_chain(
            d,
            template,
            &init,
            &f.6,
            MIN_PLACEMENT_FRAMES,
            finger_opts(functional::MAX_FIT_FRAMES, true),
        ) {
            f.4 = rep;
        }
    }
    let c: Vec<DVec3> = found.iter().map(|f| f.4.fit.base).collect();
    // The palm frame: the average hand's MCP centres at the hand's scale placed rigidly on
    // the fitted ones (the wrist is not observed: its place relative to the MCPs is the
    // average hand's at this scale).
    let scaled: Vec<DVec3> = m.iter().map(|p| *p * sigma).collect();
    let rigid = fit_rigid(&scaled, &c, None).ok()?;
    let pose = rigid.pose;
    let rms = rigid.rms_mm;
    // Palm frame (right-hand coordinates) from the technical frame (mirrored for a left hand).
    let inv = pose.rotation.inverse();
    let to_palm = |p: DVec3| inv * (p - pose.translation);
    let to_palm_fit = |f: &ChainFit| f.transformed(inv, -(inv * pose.translation));

    // The thumb: the average thumb placed with the fingers' similarity, then fit.
    let mut fits: Vec<(Digit, usize, ChainFit, functional::FitReport, f64)> = Vec::new();
    if let Some((ti, link, frac, dorsal)) = functional::link_marker(set, Digit::Thumb)
        && columns[ti].is_some()
        && set.tip_of(Digit::Thumb).is_some()
    {
        let g = model.digits.get(Digit::Thumb);
        let v = |t: (f64, f64, f64)| DVec3::new(t.0, t.1, t.2);
        let u0 = pose.rotation * v(g.rest_direction).normalize();
        let n0 = v(g.dorsal_normal);
        let n0 = pose.rotation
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
        let obs = obs_of(Digit::Thumb, ti);
        let opts = thumb_opts(false);
        let fitted =
            functional::fit_chain(Digit::Thumb, g, &init, &obs, MIN_PLACEMENT_FRAMES, opts).map(
                |rep| {
                    let rel = block_spread(Digit::Thumb, g, &rep.fit, &obs, opts);
                    let why = (rel * 2.0 > LENGTH_TOLERANCE).then(|| spread_reason(rel));
                    let sum = phalanx_sum_model(model, Digit::Thumb);
                    let observed = phalanx_sum(&rep.fit, Digit::Thumb) / sum;
                    let combined = posterior(observed, rel, sigma);
                    if (combined / observed - 1.0).abs() < 1e-4 {
                        (rep, rel, why)
                    } else {
                        let start = rescaled(&rep.fit, Digit::Thumb, combined * sum);
                        let fixed = functional::fit_chain(
                            Digit::Thumb,
                            g,
                            &start,
                            &obs,
                            MIN_PLACEMENT_FRAMES,
                            thumb_opts(true),
                        );
                        (fixed.unwrap_or(rep), rel, why)
                    }
                },
            );
        match fitted {
            Some((rep, rel, why)) => {
                verdicts.push((Digit::Thumb, why));
                fits.push((Digit::Thumb, ti, to_palm_fit(&rep.fit), rep, rel));
            }
            None => rejected.push((
                Digit::Thumb,
                format!("{}: the chain fit failed", set.markers[ti].name),
            )),
        }
    }

    // Re-place the palm markers.
    let mut markerset = set.clone();
    let mut palm_positions = Vec::new();
    for (j, &i) in palm.iter().enumerate() {
        let p = to_palm(side.mirror(shape[j]));
        if let Attachment::Palm { position_mm } = &mut markerset.markers[i].attach {
            *position_mm = (p.x, p.y, p.z);
        }
        palm_positions.push((set.markers[i].name.clone(), p));
    }
    let mut s1 = Digits::default();
    let mut centres = Vec::new();
    for (d, i, (centre, radius, crms, arc), frames, rep, spread, _) in found {
        *s1.get_mut(d) = Some(sigma);
        centres.push(CentreFit {
            digit: d,
            marker: set.markers[i].name.clone(),
            centre_mm: to_palm(centre),
            radius_mm: radius,
            rms_mm: crms,
            arc_deg: arc,
            frames,
            shape: CentreShape::Circle,
        });
        let _ = spread;
        fits.push((d, i, to_palm_fit(&rep.fit), rep, spread));
    }
    // The functional model: per digit its fitted geometry, with scales relative to `model`.
    let mut placed = model.clone();
    let mut along_mm = Vec::new();
    let mut geometry = Vec::new();
    for (d, i, f, rep, spread) in fits {
        let g0 = model.digits.get(d);
        let Some((g, scales)) = functional::to_model(g0, &f) else {
            rejected.push((
                d,
                format!("{}: the fitted geometry is invalid", set.markers[i].name),
            ));
            continue;
        };
        let mut trial = placed.clone();
        *trial.digits.get_mut(d) = g;
        *trial.scales.get_mut(d) = scales;
        if trial.validate().is_err()
            || DigitChain::new(d, &g, scales.0, scales.1)
                .and_then(|c| c.check_monotone())
                .is_err()
        {
            rejected.push((
                d,
                format!("{}: the fitted geometry is invalid", set.markers[i].name),
            ));
            continue;
        }
        placed = trial;
        let (link, along, dorsal) = f.marker;
        if let Attachment::Link {
            along_fraction,
            dorsal_mm,
            link: l,
            ..
        } = &mut markerset.markers[i].attach
        {
            *l = link;
            *along_fraction = along / f.links[link];
            *dorsal_mm = dorsal;
        }
        along_mm.push((i, along));
        geometry.push(GeometryFit {
            digit: d,
            base_mm: f.base,
            rest_direction: f.u0,
            dorsal_normal: f.n,
            links_mm: f.links,
            tip_offset_mm: f.tip,
            link_marker_offset_mm: (f.marker.1, f.marker.2),
            link_mean_mm: rep.link_mean_mm,
            tip_mean_mm: rep.tip_mean_mm,
            frames: rep.frames,
            scales,
            phalanx_rel_se: spread,
            phalanges_from_prior: verdicts.iter().find(|v| v.0 == d).and_then(|v| v.1.clone()),
        });
    }
    geometry.sort_by_key(|g| g.digit.index());
    Some(Placed {
        markerset,
        along_mm,
        model: placed,
        placement: PalmPlacement {
            palm_markers: palm.iter().map(|&i| set.markers[i].name.clone()).collect(),
            shape_rms_mm: shape_rms,
            shape_frames: full.len(),
            centres,
            rejected,
            s1,
            hand_scale: sigma,
            placement_rms_mm: rms,
            palm_positions_mm: palm_positions,
            geometry,
        },
    })
}
