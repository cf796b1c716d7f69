//! The placement itself: technical frame, per-finger centre and chain fits, the palm
//! frame from the fitted MCP centres, the thumb, and the model written from the fits.

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{Attachment, Digit, Digits, HandModel, MarkerSet, WristPose, fit_rigid};
use handpose_markers::MarkerSequence;
use rayon::prelude::*;

use crate::frames;
use crate::functional::{self, ChainFit, DigitObs, FitReport};

use super::circle::plane_circle;
use super::phalanges::{
    middle_moves, observed_phalanx_scale, phalanx_sum, phalanx_sum_model, posterior, rescaled,
    spread_reason,
};
use super::thumb::fit_thumb;
use super::write::write_model;
use super::zero::{palm_frame, zeros};
use super::{
    CentreFit, CentreShape, LENGTH_TOLERANCE, MIN_PLACEMENT_FRAMES, PRIOR_DIGIT_SD, PalmPlacement,
    Placed, START_FRAMES,
};

/// Distances of a finger's link marker from its MCP centre from which the chain fit is
/// started (besides the circle's own), mm.
const START_RADII_MM: [f64; 3] = [24.0, 36.0, 48.0];

pub(super) fn finger_opts(max_frames: usize, fix_lengths: bool) -> functional::FitOptions {
    functional::FitOptions {
        thumb_like: false,
        max_frames,
        fix_lengths,
        palm_zero: false,
        abduction_fixed: false,
        base_fixed: false,
    }
}

pub(super) fn thumb_opts(fix_lengths: bool) -> functional::FitOptions {
    functional::FitOptions {
        thumb_like: true,
        max_frames: functional::MAX_FIT_FRAMES,
        fix_lengths,
        palm_zero: false,
        abduction_fixed: false,
        base_fixed: false,
    }
}

/// A rejected digit and why.
pub(super) type Rejection = (Digit, String);

/// The link marker's circle: centre, radius, RMS, arc in degrees.
type Circle = (DVec3, f64, f64, f64);

/// What the placement needs of the recording: the sequence, its columns, the set, the start
/// model and the technical frame of every frame.
pub(super) struct Scene<'a> {
    pub(super) seq: &'a MarkerSequence,
    pub(super) columns: &'a [Option<usize>],
    pub(super) set: &'a MarkerSet,
    pub(super) model: &'a HandModel,
    pub(super) tech: Vec<Option<WristPose>>,
}

impl Scene<'_> {
    /// Digit `d`'s tip and link marker `link` in the technical frame (right-hand
    /// coordinates) per frame.
    pub(super) fn obs_of(&self, d: Digit, link: usize) -> DigitObs {
        let n = self.seq.frame_count();
        let side = self.model.side;
        let tip = self.set.tip_of(d).and_then(|t| self.columns[t]);
        let sample = |k: usize, c: Option<usize>| {
            let t = self.tech[k]?;
            frames::sample(self.seq, k, c).map(|w| side.mirror(t.to_palm(w)))
        };
        DigitObs {
            tip: (0..n).map(|k| sample(k, tip)).collect(),
            link: (0..n).map(|k| sample(k, self.columns[link])).collect(),
        }
    }
}

/// One finger's placement: its link marker, circle, chain fit and observations.
pub(super) struct FingerFit {
    pub(super) digit: Digit,
    pub(super) marker: usize,
    pub(super) circle: Circle,
    /// Frames with the link marker.
    pub(super) frames: usize,
    pub(super) report: FitReport,
    /// Relative standard error of the observed phalanx scale.
    pub(super) spread: f64,
    pub(super) obs: DigitObs,
    /// The MCP centre came from the frames within the chain's reach ([`fit_finger_chain`]):
    /// later refits keep it.
    pub(super) centre_within_reach: bool,
}

/// The recorded palm markers of the set.
fn recorded_palm(set: &MarkerSet, columns: &[Option<usize>]) -> Vec<usize> {
    set.palm_markers()
        .into_iter()
        .filter(|&i| columns[i].is_some())
        .collect()
}

/// The fingers with a recorded marker on the proximal phalanx (and that marker).
fn fingers_with_link(set: &MarkerSet, columns: &[Option<usize>]) -> Vec<(Digit, usize)> {
    [Digit::Index, Digit::Middle, Digit::Ring, Digit::Little]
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
        .collect()
}

/// Mean shape of the palm markers (generalised Procrustes over the complete frames): the
/// centred shape, its RMS and the number of complete frames. `None` with too few frames.
fn mean_palm_shape(
    seq: &MarkerSequence,
    columns: &[Option<usize>],
    palm: &[usize],
) -> Option<(Vec<DVec3>, f64, usize)> {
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
    Some((shape, shape_rms, full.len()))
}

/// The technical frame of every frame: the palm shape fit rigidly to the seen palm markers
/// (three or more), else `None`.
fn technical_frames(
    seq: &MarkerSequence,
    columns: &[Option<usize>],
    palm: &[usize],
    shape: &[DVec3],
) -> Vec<Option<WristPose>> {
    let n = seq.frame_count();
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
    tech
}

/// Places the palm frame when the set allows it (three or more recorded palm markers and at
/// least three fingers whose proximal-phalanx marker gives a centre). `None` otherwise.
pub(crate) fn place(
    seq: &MarkerSequence,
    columns: &[Option<usize>],
    set: &MarkerSet,
    model: &HandModel,
) -> Option<Placed> {
    let palm = recorded_palm(set, columns);
    if palm.len() < 3 {
        return None;
    }
    let fingers = fingers_with_link(set, columns);
    if fingers.len() < 3 {
        return None;
    }
    let (shape, shape_rms, shape_frames) = mean_palm_shape(seq, columns, &palm)?;
    let scene = Scene {
        seq,
        columns,
        set,
        model,
        tech: technical_frames(seq, columns, &palm, &shape),
    };
    // The fingers are independent: fit on rayon (in the fingers' order, bit-identically
    // for any thread count).
    let mut found = Vec::new();
    let mut rejected = Vec::new();
    for r in fingers
        .par_iter()
        .map(|&(d, i)| fit_finger(&scene, d, i))
        .collect::<Vec<_>>()
    {
        match r {
            Ok(Some(f)) => found.push(f),
            Ok(None) => {}
            Err(e) => rejected.push(e),
        }
    }
    if found.len() < 3 {
        return None;
    }
    let sigma = hand_scale(&found, model)?;
    let mut verdicts = apply_phalanx_prior(&mut found, model, sigma);
    let rigid = palm_frame(&found, model, sigma)?;
    let ((zeros, thumb_pose), pose) = (zeros(&mut found, model, sigma, &rigid), rigid.pose);
    // Palm frame (right-hand coordinates) from the technical frame (mirrored for a left hand).
    let inv = pose.rotation.inverse();
    let to_palm = |p: DVec3| inv * (p - pose.translation);

    let mut fits: Vec<(Digit, usize, ChainFit, FitReport, f64)> = Vec::new();
    match fit_thumb(&scene, &thumb_pose.unwrap_or(pose), sigma) {
        Some(Ok((ti, rep, rel, why))) => {
            verdicts.push((Digit::Thumb, why));
            fits.push((
                Digit::Thumb,
                ti,
                rep.fit.transformed(inv, -(inv * pose.translation)),
                rep,
                rel,
            ));
        }
        Some(Err(e)) => rejected.push(e),
        None => {}
    }

    let mut markerset = set.clone();
    let palm_positions = replace_palm_markers(&mut markerset, &palm, &shape, model.side, to_palm);
    let mut s1 = Digits::default();
    let mut centres = Vec::new();
    for f in found {
        *s1.get_mut(f.digit) = Some(sigma);
        centres.push(centre_fit(&f, set, to_palm));
        let palm_fit = f.report.fit.transformed(inv, -(inv * pose.translation));
        fits.push((f.digit, f.marker, palm_fit, f.report, f.spread));
    }
    let (placed, along_mm, geometry) = write_model(
        model,
        &mut markerset,
        fits,
        &verdicts,
        &zeros,
        &mut rejected,
    );
    Some(Placed {
        markerset,
        along_mm,
        model: placed,
        placement: PalmPlacement {
            palm_markers: palm.iter().map(|&i| set.markers[i].name.clone()).collect(),
            shape_rms_mm: shape_rms,
            shape_frames,
            centres,
            rejected,
            s1,
            hand_scale: sigma,
            placement_rms_mm: rigid.rms_mm,
            palm_positions_mm: palm_positions,
            geometry,
        },
    })
}

/// One finger: the flexion plane and the MCP centre (circle of the link marker `i`), then
/// the whole chain's geometry fit in the technical frame. `Ok(None)` when the set has no
/// link marker for the chain fit.
fn fit_finger(scene: &Scene, d: Digit, i: usize) -> Result<Option<FingerFit>, Rejection> {
    let (set, model) = (scene.set, scene.model);
    let obs = scene.obs_of(d, i);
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
    let Some(marker) = functional::link_marker(set, d).map(|(_, l, f, o)| (l, f, o)) else {
        return Ok(None);
    };
    let template = model.digits.get(d);
    // The phalanges' length from the tip-to-link-marker distance (see
    // `observed_phalanx_scale`), the link marker at the set's place on its link.
    let candidates: Vec<(f64, f64)> = [middle_moves(d, template, &obs, marker)]
        .into_iter()
        .filter_map(|moves| observed_phalanx_scale(d, template, &obs, marker, moves))
        .collect();
    if candidates.is_empty() {
        return Err((
            d,
            format!("{}: no tip-to-marker distance", set.markers[i].name),
        ));
    }
    let Some((start, observed)) = best_start(scene, d, &obs, &q, circle, marker, &candidates)
    else {
        return Err((d, format!("{}: no initial geometry", set.markers[i].name)));
    };
    match fit_finger_chain(d, template, &start.fit, &obs) {
        Some((report, centre_within_reach)) => Ok(Some(FingerFit {
            digit: d,
            marker: i,
            circle,
            frames: q.len(),
            report,
            spread: observed.1,
            obs,
            centre_within_reach,
        })),
        None => Err((d, format!("{}: the chain fit failed", set.markers[i].name))),
    }
}

/// How far a frame's tip-to-link-marker distance may exceed the chain's reach before
/// [`fit_finger_chain`] leaves it out of the MCP centre's fit, mm (the marker's noise and
/// the reach's own error are a few tenths of a millimetre).
const REACH_MARGIN_MM: f64 = 1.0;

/// A finger's chain fit (phalanx lengths fixed) on all its frames, or, when some frames
/// stretch the tip-to-link-marker distance beyond the fitted chain's reach by more than
/// [`REACH_MARGIN_MM`], refit without them: in a tight grasp the marker slides or the glove
/// stretches, and the chain fit answered by moving the MCP centre sideways, along its
/// flexion axis (the real recording's middle finger in window 0..1500 by about 3 mm,
/// issue #10, session 7). The centre found so is kept by the later refits, which use every
/// frame again ([`FingerFit::centre_within_reach`]; the palm-zero refit holds the base
/// anyway), so that all frames still set the zeros. Also whether the centre came from the
/// frames within reach. `None` when the fit fails.
fn fit_finger_chain(
    d: Digit,
    template: &handpose_kinematics::DigitGeometry,
    init: &ChainFit,
    obs: &DigitObs,
) -> Option<(FitReport, bool)> {
    let opts = finger_opts(functional::MAX_FIT_FRAMES, true);
    let full = functional::fit_chain(d, template, init, obs, MIN_PLACEMENT_FRAMES, opts)?;
    let Some(reach) = functional::marker_reach(d, template, &full.fit, false) else {
        return Some((full, false));
    };
    let beyond: Vec<bool> = obs
        .tip
        .iter()
        .zip(&obs.link)
        .map(|(t, l)| matches!((t, l), (Some(t), Some(l)) if (*t - *l).length() > reach + REACH_MARGIN_MM))
        .collect();
    if !beyond.iter().any(|b| *b) {
        return Some((full, false));
    }
    let keep = |v: &[Option<DVec3>]| -> Vec<Option<DVec3>> {
        v.iter()
            .zip(&beyond)
            .map(|(p, b)| if *b { None } else { *p })
            .collect()
    };
    let within = DigitObs {
        tip: keep(&obs.tip),
        link: keep(&obs.link),
    };
    Some(
        match functional::fit_chain(d, template, &full.fit, &within, MIN_PLACEMENT_FRAMES, opts) {
            Some(rep) => (rep, true),
            None => (full, false),
        },
    )
}

/// The best start of a finger's chain fit. The circle's centre is poorly pinned along its
/// mean radius (a marker that does not move on an exact circle, steps of a millimetre when
/// the camera set changes): the chain fit starts from the circle's centre and from centres
/// at other radii along that direction, on a subset of the frames; the best start (with its
/// observed phalanx scale) is refined on all of them by the caller.
fn best_start(
    scene: &Scene,
    d: Digit,
    obs: &DigitObs,
    q: &[DVec3],
    circle: Circle,
    marker: (usize, f64, f64),
    candidates: &[(f64, f64)],
) -> Option<(FitReport, (f64, f64))> {
    let model = scene.model;
    let template = model.digits.get(d);
    let mean_q = q.iter().copied().sum::<DVec3>() / q.len() as f64;
    let radial = mean_q - circle.0;
    let mut best: Option<(FitReport, (f64, f64))> = None;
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
        let Some(init) = functional::init_finger(template, d, centre, obs, marker) else {
            continue;
        };
        let init = rescaled(&init, d, observed.0 * phalanx_sum_model(model, d));
        if let Some(rep) = functional::fit_chain(
            d,
            template,
            &init,
            obs,
            MIN_PLACEMENT_FRAMES,
            finger_opts(START_FRAMES, true),
        ) && best
            .as_ref()
            .is_none_or(|b| rep.cost_per_frame < b.0.cost_per_frame)
        {
            best = Some((rep, observed));
        }
    }
    best
}

/// The hand's scale: the fingers' phalanx lengths relative to the average hand's, pooled
/// as a random-effects mean: a finger's ratio scatters about the hand's by its own
/// measurement error (`spread`) and by the digit's own deviation from the hand
/// ([`PRIOR_DIGIT_SD`], the prior's), so each weighs `1 / (spread² + sd²)`. With the
/// measurement error alone (floored at 0.5 %) the weights swung with which fingers the
/// data happened to pin: the real excerpt's halves gave 0.977 and 0.955 because the
/// ring (ratio 0.90–0.92 against the others' 0.95–1.02) counted 0.16 in one half and 1 in
/// the other, and every wrist→MCP length (the layout at this scale) moved with it
/// (issue #10, session 11). `None` outside the model's scale range.
fn hand_scale(found: &[FingerFit], model: &HandModel) -> Option<f64> {
    let (mut num, mut den) = (0.0, 0.0);
    for f in found {
        let w = 1.0 / (f.spread.powi(2) + PRIOR_DIGIT_SD.powi(2));
        num += w * phalanx_sum(&f.report.fit, f.digit) / phalanx_sum_model(model, f.digit);
        den += w;
    }
    let range = handpose_kinematics::model::SCALE_RANGE;
    let sigma = num / den;
    (sigma.is_finite() && sigma > range.0 && sigma < range.1).then_some(sigma)
}

/// Each finger's phalanges: the observed scale combined with the prior (the hand's scale
/// `sigma`, a digit varying by [`super::PRIOR_DIGIT_SD`] about it) by their precisions;
/// refit with the combined lengths fixed when they differ from the observed. Returns per
/// finger why its phalanges are from the prior (`None`: the data alone pin them within the
/// tolerance).
fn apply_phalanx_prior(
    found: &mut [FingerFit],
    model: &HandModel,
    sigma: f64,
) -> Vec<(Digit, Option<String>)> {
    let mut verdicts = Vec::new();
    for f in found.iter_mut() {
        let (d, rel) = (f.digit, f.spread);
        let observed = phalanx_sum(&f.report.fit, d) / phalanx_sum_model(model, d);
        let combined = posterior(observed, rel, sigma);
        verdicts.push((
            d,
            (rel * 2.0 > LENGTH_TOLERANCE).then(|| spread_reason(rel)),
        ));
        if (combined / observed - 1.0).abs() < 1e-4 {
            continue;
        }
        let template = model.digits.get(d);
        let init = rescaled(&f.report.fit, d, combined * phalanx_sum_model(model, d));
        let opts = functional::FitOptions {
            base_fixed: f.centre_within_reach,
            ..finger_opts(functional::MAX_FIT_FRAMES, true)
        };
        if let Some(rep) =
            functional::fit_chain(d, template, &init, &f.obs, MIN_PLACEMENT_FRAMES, opts)
        {
            f.report = rep;
        }
    }
    verdicts
}

/// Re-places the palm markers `palm` of `markerset` at their mean shape `shape` (technical
/// frame) in the palm frame (`to_palm`); returns their positions by name.
fn replace_palm_markers(
    markerset: &mut MarkerSet,
    palm: &[usize],
    shape: &[DVec3],
    side: handpose_kinematics::Side,
    to_palm: impl Fn(DVec3) -> DVec3,
) -> Vec<(String, DVec3)> {
    let mut palm_positions = Vec::new();
    for (j, &i) in palm.iter().enumerate() {
        let p = to_palm(side.mirror(shape[j]));
        if let Attachment::Palm { position_mm } = &mut markerset.markers[i].attach {
            *position_mm = (p.x, p.y, p.z);
        }
        palm_positions.push((markerset.markers[i].name.clone(), p));
    }
    palm_positions
}

/// A finger's MCP centre (its link marker's circle) in the palm frame (`to_palm`).
fn centre_fit(f: &FingerFit, set: &MarkerSet, to_palm: impl Fn(DVec3) -> DVec3) -> CentreFit {
    let (centre, radius, crms, arc) = f.circle;
    CentreFit {
        digit: f.digit,
        marker: set.markers[f.marker].name.clone(),
        centre_mm: to_palm(centre),
        radius_mm: radius,
        rms_mm: crms,
        arc_deg: arc,
        frames: f.frames,
        shape: CentreShape::Circle,
    }
}
