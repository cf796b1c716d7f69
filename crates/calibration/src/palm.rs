//! Beyond the paper: the palm frame placed functionally, and each digit's geometry fit.
//!
//! A real recording gives no anatomical frame. With three or more rigid palm markers and a
//! link marker on the fingers, the palm markers' mean shape gives a technical frame in every
//! frame (Kabsch); in it each finger's flexion plane (the principal plane of its tip and
//! link marker paths) and MCP centre (the link marker's circle in that plane) start the
//! chain fit of [`crate::functional`]; the anatomical palm frame is the similarity that puts
//! the average hand's MCP centres on the fitted ones, and the thumb's fit starts from the
//! average thumb placed by it. See the crate docs.

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{
    Attachment, Digit, DigitChain, Digits, HandModel, MarkerSet, WristPose, fit_rigid,
};
use handpose_markers::MarkerSequence;
use handpose_tls::nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use crate::frames;
use crate::functional::{self, ChainFit, DigitObs};

/// Fewest frames for the mean shape and for a centre fit.
pub const MIN_PLACEMENT_FRAMES: usize = 10;
/// Smallest spread (principal standard deviation) of a phalanx marker's positions in the
/// technical frame for its centre to be fit, mm; also the out-of-plane spread above which a
/// sphere rather than a circle is fit.
pub const MIN_SPREAD_MM: f64 = 2.0;
/// Smallest arc the phalanx marker must sweep about the found centre, degrees.
pub const MIN_ARC_DEG: f64 = 20.0;
/// Largest RMS distance of the marker from the fitted sphere/circle, mm.
pub const MAX_CENTRE_RMS_MM: f64 = 3.0;

/// Distances of a finger's link marker from its MCP centre from which the chain fit is
/// started (besides the circle's own), mm.
const START_RADII_MM: [f64; 3] = [24.0, 36.0, 48.0];
/// Frames the starts of the chain fit use (evenly spaced).
const START_FRAMES: usize = 150;

/// Blocks of contiguous frames whose separate fits give a length's standard error.
pub const BLOCKS: usize = 4;
/// A length is determined when the data pin it within this fraction (twice its standard
/// error).
pub const LENGTH_TOLERANCE: f64 = 0.02;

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

fn spread_reason(rel: f64) -> String {
    format!(
        "the data pin the phalanges only to ±{:.1} % (twice the standard error over {BLOCKS} blocks of frames; need ±{:.0} %): combined with the average hand's at the hand's scale (sd {:.0} %) by their precisions",
        200.0 * rel,
        100.0 * LENGTH_TOLERANCE,
        100.0 * PRIOR_DIGIT_SD
    )
}

/// Standard deviation of a digit's phalanx scale about the hand's (the prior; adult hands,
/// as `handpose_synth::REALISTIC_SD_DIGIT`).
pub const PRIOR_DIGIT_SD: f64 = 0.03;

/// The observed scale `observed` (relative standard error `rel`) combined with the prior
/// `hand` (relative sd [`PRIOR_DIGIT_SD`]) by their precisions.
fn posterior(observed: f64, rel: f64, hand: f64) -> f64 {
    if !rel.is_finite() {
        return hand;
    }
    let wo = 1.0 / rel.max(1e-6).powi(2);
    let wp = 1.0 / PRIOR_DIGIT_SD.powi(2);
    (wo * observed + wp * hand) / (wo + wp)
}

/// Quantile of a finger's tip-to-link-marker distance taken as the chain's reach when its
/// middle joint moves.
const REACH_QUANTILE: f64 = 0.9;
/// Quantile of that distance taken as the straight digit's when the middle joint barely
/// moves.
const OPEN_QUANTILE: f64 = 0.8;
/// The middle joint moves when the tip-to-link-marker distance's 5–95 % range, relative to
/// its 95 % quantile, exceeds this fraction of the relative change of that distance over
/// the template chain's whole middle-joint range. Measured: synthetic grasps 0.46–0.84
/// (the little finger lowest), the real glove recording 0.02–0.31.
const MIDDLE_MOVES_FRACTION: f64 = 0.4;

/// Whether a finger's middle joint moves over the sequence (see [`MIDDLE_MOVES_FRACTION`]).
fn middle_moves(
    d: Digit,
    template: &handpose_kinematics::DigitGeometry,
    obs: &DigitObs,
    marker: (usize, f64, f64),
) -> bool {
    let Ok(c) = DigitChain::new(d, template, 1.0, 1.0) else {
        return false;
    };
    let (link, fraction, dorsal) = marker;
    let at = |mid: f64| {
        let a = handpose_kinematics::DigitAngles::coupled(0.0, 0.0, mid, c.coupling());
        let q = c.link_point(&a, link, fraction * c.links()[link.min(2)], dorsal);
        (c.tip_marker(&a) - q).length()
    };
    let (lo, hi) = c.limits().mid;
    let (mut dmin, mut dmax) = (f64::INFINITY, 0.0f64);
    for k in 0..=REACH_STEPS {
        let v = at(lo + (hi - lo) * k as f64 / REACH_STEPS as f64);
        dmin = dmin.min(v);
        dmax = dmax.max(v);
    }
    let expected = (dmax - dmin) / dmax;
    let mut dist: Vec<f64> = obs
        .tip
        .iter()
        .zip(&obs.link)
        .filter_map(|(t, l)| Some(((*t)? - (*l)?).length()))
        .collect();
    let p5 = quantile(&mut dist, 0.05);
    let p95 = quantile(&mut dist, 0.95);
    p95 - p5 > MIDDLE_MOVES_FRACTION * expected * p95
}

/// Steps over the middle joint's range when searching the chain's reach.
const REACH_STEPS: usize = 200;

/// The quantile `q` of `v` (sorted in place); NaN when empty.
fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// A finger's phalanx scale (relative to `template`) from the observed tip-to-link-marker
/// distance of the open hand ([`OPEN_QUANTILE`] over the frames with both markers): the
/// scale at which the template chain with its middle joint straight, the link marker at
/// `marker` (link, fraction of the link, dorsal mm), puts the two markers that far apart.
/// Also the relative standard error of that scale: the spread of the quantile over
/// [`BLOCKS`] contiguous blocks of the frames over √[`BLOCKS`]. `None` without frames.
fn observed_phalanx_scale(
    d: Digit,
    template: &handpose_kinematics::DigitGeometry,
    obs: &DigitObs,
    marker: (usize, f64, f64),
    moves: bool,
) -> Option<(f64, f64)> {
    let dist: Vec<f64> = obs
        .tip
        .iter()
        .zip(&obs.link)
        .filter_map(|(t, l)| Some(((*t)? - (*l)?).length()))
        .collect();
    if dist.len() < BLOCKS * MIN_PLACEMENT_FRAMES {
        return None;
    }
    // The chain's largest tip-to-link-marker distance over the middle joint's range (a
    // dorsal tip marker moves away from the link marker over the first degrees of flexion).
    //
    // Two cases ([`middle_moves`]): the middle joint moves through its range (`moves`: the
    // upper end of the distances, [`REACH_QUANTILE`], is the chain's reach), or it barely
    // moves and its angle is not observed (as on the real glove recording): the open
    // hand's distance, [`OPEN_QUANTILE`], is then the straight digit's (the zero posture).
    let q_used = if moves { REACH_QUANTILE } else { OPEN_QUANTILE };
    let model_distance = |s: f64| -> Option<f64> {
        let c = DigitChain::new(d, template, 1.0, s).ok()?;
        let (link, fraction, dorsal) = marker;
        let (lo, hi) = c.limits().mid;
        if !moves {
            let a = handpose_kinematics::DigitAngles::default();
            let q = c.link_point(&a, link, fraction * c.links()[link.min(2)], dorsal);
            return Some((c.tip_marker(&a) - q).length());
        }
        let mut best: f64 = 0.0;
        for k in 0..=REACH_STEPS {
            let mid = lo + (hi - lo) * k as f64 / REACH_STEPS as f64;
            let a = handpose_kinematics::DigitAngles::coupled(0.0, 0.0, mid, c.coupling());
            let q = c.link_point(&a, link, fraction * c.links()[link.min(2)], dorsal);
            best = best.max((c.tip_marker(&a) - q).length());
        }
        Some(best)
    };
    let scale_for = |target: f64| -> Option<f64> {
        // The distance grows with the scale (the dorsal offsets do not scale): bisection.
        let (mut lo, mut hi) = (0.5, 2.0);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if model_distance(mid)? < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(0.5 * (lo + hi))
    };
    let s = scale_for(quantile(&mut dist.clone(), q_used))?;
    let n = dist.len();
    let blocks: Vec<f64> = (0..BLOCKS)
        .filter_map(|b| {
            let mut part = dist[b * n / BLOCKS..(b + 1) * n / BLOCKS].to_vec();
            scale_for(quantile(&mut part, q_used))
        })
        .collect();
    let k = blocks.len() as f64;
    let mean = blocks.iter().sum::<f64>() / k;
    let var = blocks.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (k - 1.0);
    Some((s, (var / k).sqrt() / mean))
}

/// The summed length of a digit's phalanges (segment 2) in a fit, mm.
fn phalanx_sum(f: &ChainFit, d: Digit) -> f64 {
    if d.is_thumb() {
        f.links[1] + f.links[2]
    } else {
        f.links.iter().sum()
    }
}

/// The same in the start model at its scales, mm.
fn phalanx_sum_model(model: &HandModel, d: Digit) -> f64 {
    model.segment_lengths_mm(d).1
}

/// The fit with its phalanges (and the markers' places along them) scaled to sum `target` mm.
fn rescaled(f: &ChainFit, d: Digit, target: f64) -> ChainFit {
    let k = target / phalanx_sum(f, d).max(1e-9);
    let first = if d.is_thumb() { 1.0 } else { k };
    let mut g = *f;
    g.links = [f.links[0] * first, f.links[1] * k, f.links[2] * k];
    g.tip.0 *= k;
    g.marker.1 *= if g.marker.0 == 0 { first } else { k };
    g
}

/// Relative standard error of the phalanges' summed length: the fit, from `fit`, on each
/// of [`BLOCKS`] contiguous blocks of the frames; the spread of the sums over √[`BLOCKS`]
/// and their mean. Infinite when a block fails.
fn block_spread(
    d: Digit,
    template: &handpose_kinematics::DigitGeometry,
    fit: &ChainFit,
    obs: &DigitObs,
    opts: functional::FitOptions,
) -> f64 {
    let n = obs.tip.len();
    let mut sums = Vec::with_capacity(BLOCKS);
    for b in 0..BLOCKS {
        let (lo, hi) = (b * n / BLOCKS, (b + 1) * n / BLOCKS);
        let keep = |v: &Vec<Option<DVec3>>| -> Vec<Option<DVec3>> {
            v.iter()
                .enumerate()
                .map(|(k, p)| if (lo..hi).contains(&k) { *p } else { None })
                .collect()
        };
        let part = DigitObs {
            tip: keep(&obs.tip),
            link: keep(&obs.link),
        };
        let o = functional::FitOptions {
            max_frames: START_FRAMES,
            ..opts
        };
        match functional::fit_chain(d, template, fit, &part, MIN_PLACEMENT_FRAMES, o) {
            Some(rep) => sums.push(phalanx_sum(&rep.fit, d)),
            None => return f64::INFINITY,
        }
    }
    let k = sums.len() as f64;
    let mean = sums.iter().sum::<f64>() / k;
    let var = sums.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (k - 1.0);
    (var / k).sqrt() / mean
}

/// How a centre was fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CentreShape {
    /// The positions span three dimensions (the abduction changed): a sphere (not used by
    /// the current placement, which fits the circle in the flexion plane and then the whole
    /// chain).
    Sphere,
    /// The positions lie in a plane (pure flexion): a circle in that plane, whose centre is
    /// the MCP centre because the marker sits in the flexion plane.
    Circle,
}

/// A finger's MCP centre found as the fixed point of its proximal-phalanx marker.
#[derive(Debug, Clone, PartialEq)]
pub struct CentreFit {
    /// The finger.
    pub digit: Digit,
    /// The phalanx marker.
    pub marker: String,
    /// The centre in the placed palm frame (right-hand coordinates), mm.
    pub centre_mm: DVec3,
    /// Distance of the marker from the centre, mm.
    pub radius_mm: f64,
    /// RMS distance of the positions from the fitted sphere/circle, mm.
    pub rms_mm: f64,
    /// Arc swept about the centre, degrees.
    pub arc_deg: f64,
    /// Frames used.
    pub frames: usize,
    /// Sphere or circle.
    pub shape: CentreShape,
}

/// The beyond-paper placement of the palm frame (see the module docs of the crate).
#[derive(Debug, Clone, PartialEq)]
pub struct PalmPlacement {
    /// The palm markers that defined the technical frame.
    pub palm_markers: Vec<String>,
    /// RMS of the palm markers about their mean shape over the frames, mm.
    pub shape_rms_mm: f64,
    /// Frames in which the whole palm shape was visible.
    pub shape_frames: usize,
    /// The found MCP centres.
    pub centres: Vec<CentreFit>,
    /// Fingers whose centre was not fit, with the reason.
    pub rejected: Vec<(Digit, String)>,
    /// The hand's scale for the fingers whose centre was found (their own `s1` is in
    /// [`GeometryFit::scales`]): [`PalmPlacement::hand_scale`].
    pub s1: Digits<Option<f64>>,
    /// The hand's scale relative to the average hand: the fingers' phalanx lengths over the
    /// average's, pooled with the weights of their standard errors. The wrist (the palm
    /// frame's origin) is placed at this scale: the average hand's MCP centres scaled by it
    /// are fit rigidly onto the fitted ones, so the wrist–MCP segments (not observed by a
    /// glove without a wrist marker) are the average hand's at this scale.
    pub hand_scale: f64,
    /// RMS distance between the model's MCP centres and the found ones after placement, mm.
    pub placement_rms_mm: f64,
    /// The re-placed palm marker positions in the palm frame, mm, by name.
    pub palm_positions_mm: Vec<(String, DVec3)>,
    /// The digits whose geometry was fit functionally (in digit order).
    pub geometry: Vec<GeometryFit>,
}

/// A digit's geometry fit functionally (see the crate docs), in the placed palm frame
/// (right-hand coordinates).
#[derive(Debug, Clone, PartialEq)]
pub struct GeometryFit {
    /// The digit.
    pub digit: Digit,
    /// The base joint centre (finger MCP, thumb CMC), mm.
    pub base_mm: DVec3,
    /// The straight digit's direction at zero abduction.
    pub rest_direction: DVec3,
    /// The nail-side normal of the flexion plane (the abduction axis).
    pub dorsal_normal: DVec3,
    /// The three link lengths, mm.
    pub links_mm: [f64; 3],
    /// The tip marker on the distal link: mm along it from its proximal joint, mm dorsal.
    pub tip_offset_mm: (f64, f64),
    /// The link marker on its link: mm along it, mm dorsal.
    pub link_marker_offset_mm: (f64, f64),
    /// Mean residual of the link marker at the tip's inverse kinematics over the fit's
    /// frames, mm.
    pub link_mean_mm: f64,
    /// Mean tip residual (unreachable tips) over the fit's frames, mm.
    pub tip_mean_mm: f64,
    /// Frames with both markers.
    pub frames: usize,
    /// The scales `(s1, s2)` of the fitted digit relative to the start model.
    pub scales: (f64, f64),
    /// Relative standard error of the phalanges' summed length (segment 2): the spread of
    /// the fits on [`BLOCKS`] contiguous blocks of the frames over √[`BLOCKS`].
    pub phalanx_rel_se: f64,
    /// `None` when the data pin the phalanges within [`LENGTH_TOLERANCE`] (twice the
    /// standard error); else why they were taken from the prior (the average hand's at the
    /// hand's scale, [`PalmPlacement::hand_scale`]).
    pub phalanges_from_prior: Option<String>,
}

pub(crate) struct Placed {
    pub(crate) markerset: MarkerSet,
    /// The start model with the functionally fit digits' geometry and scales.
    pub(crate) model: HandModel,
    pub(crate) along_mm: Vec<(usize, f64)>,
    pub(crate) placement: PalmPlacement,
}

/// Least-squares solution of `A x = b` by SVD (`None` when it is not finite).
fn lsq(a: DMatrix<f64>, b: DVector<f64>) -> Option<DVector<f64>> {
    let svd = a.svd(true, true);
    let x = svd.solve(&b, 1e-12).ok()?;
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// The circle of the link marker's positions `q` in the flexion plane (normal `w` through
/// `mean`, the principal plane of the digit's tip and link marker paths): a circle is a
/// plane section of the marker's sphere about the MCP centre, and the plane through the
/// digit's markers contains that centre. Returns (centre, radius, RMS, arc in degrees);
/// `Err(reason)` when rejected.
pub(crate) fn plane_circle(
    q: &[DVec3],
    w: DVec3,
    mean: DVec3,
) -> Result<(DVec3, f64, f64, f64), String> {
    let m = q.len();
    if m < MIN_PLACEMENT_FRAMES {
        return Err(format!(
            "only {m} frame(s) with the marker and the palm shape (need {MIN_PLACEMENT_FRAMES})"
        ));
    }
    let (_, sd, _) = functional::pca(q);
    if sd[0].is_nan() || sd[0] < MIN_SPREAD_MM {
        return Err(format!(
            "moves too little about the palm: spread {:.2} mm (need {MIN_SPREAD_MM} mm)",
            sd[0]
        ));
    }
    let e0 = w.any_orthonormal_vector();
    let e1 = w.cross(e0);
    let mut a = DMatrix::<f64>::zeros(m, 3);
    let mut b = DVector::<f64>::zeros(m);
    for (k, p) in q.iter().enumerate() {
        let d = *p - mean;
        let (x, y) = (d.dot(e0), d.dot(e1));
        a[(k, 0)] = 2.0 * x;
        a[(k, 1)] = 2.0 * y;
        a[(k, 2)] = 1.0;
        b[k] = x * x + y * y;
    }
    let x = lsq(a, b).ok_or("circle fit failed")?;
    let centre = mean + e0 * x[0] + e1 * x[1];
    let flat = |p: DVec3| {
        let d = p - centre;
        d - w * d.dot(w)
    };
    let radius = q.iter().map(|p| flat(*p).length()).sum::<f64>() / m as f64;
    let rms = (q
        .iter()
        .map(|p| (flat(*p).length() - radius).powi(2))
        .sum::<f64>()
        / m as f64)
        .sqrt();
    let dir = q
        .iter()
        .map(|p| flat(*p).normalize_or_zero())
        .sum::<DVec3>()
        .normalize_or_zero();
    let arc = 2.0
        * q.iter()
            .map(|p| {
                flat(*p)
                    .normalize_or_zero()
                    .dot(dir)
                    .clamp(-1.0, 1.0)
                    .acos()
            })
            .fold(0.0, f64::max)
            .to_degrees();
    if !(centre.is_finite() && radius.is_finite()) {
        return Err("the centre fit is not finite".into());
    }
    if rms > MAX_CENTRE_RMS_MM {
        return Err(format!(
            "does not move about a fixed point: RMS {rms:.2} mm from the fitted circle (limit {MAX_CENTRE_RMS_MM} mm)"
        ));
    }
    if arc < MIN_ARC_DEG {
        return Err(format!(
            "sweeps only {arc:.1}° about the found centre (need {MIN_ARC_DEG}°)"
        ));
    }
    Ok((centre, radius, rms, arc))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_centres_are_found_in_the_flexion_plane() {
        let c = DVec3::new(3.0, -40.0, 12.0);
        // A 90° arc of radius 28 in the plane x = 3.
        let arc: Vec<DVec3> = (0..40)
            .map(|i| {
                let a = (i as f64 / 39.0) * 90f64.to_radians();
                c + DVec3::new(0.0, 28.0 * a.cos(), -28.0 * a.sin())
            })
            .collect();
        let (got, r, rms, deg) = plane_circle(&arc, DVec3::X, c + DVec3::Y * 5.0).unwrap();
        assert!((got - c).length() < 1e-9 && (r - 28.0).abs() < 1e-9 && rms < 1e-9);
        assert!((deg - 90.0).abs() < 1e-6, "{deg}");
        // Too little motion; too short an arc.
        let still = vec![c; 20];
        let e = plane_circle(&still, DVec3::X, c).unwrap_err();
        assert!(e.contains("too little"), "{e}");
        let short: Vec<DVec3> = (0..40)
            .map(|i| {
                let a = (i as f64 / 39.0) * 15f64.to_radians();
                c + DVec3::new(0.0, 200.0 * a.cos(), -200.0 * a.sin())
            })
            .collect();
        let e = plane_circle(&short, DVec3::X, c).unwrap_err();
        assert!(e.contains("sweeps only"), "{e}");
    }
}
