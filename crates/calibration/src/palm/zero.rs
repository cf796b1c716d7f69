//! Each finger's zero posture from the palm frame: the average hand's MCP layout fit on the
//! fitted MCP centres (on the fingers' dorsal side, reweighted against a wrong centre), the
//! base flexion's zero in the palm's plane, and the abduction zero from the anatomy where
//! the data show the layout holds (issue #10; docs/model.md, "Zero posture").

use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::{Digit, HandModel, RigidFit, WristPose, fit_rigid};

use crate::functional;

use super::place::{FingerFit, finger_opts};
use super::{MIN_PLACEMENT_FRAMES, ZeroChoice};

/// The palm frame's placement steps after the fingers' chain fits: the base flexion's zero
/// in the palm's plane of the reweighted layout fit ([`zero_from_palm`]), then the abduction
/// zero ([`anatomical_zero`]); `full` is the palm frame's plain fit. Returns per finger the
/// abduction zero used and why, and the palm frame to place the thumb with where the layout
/// holds ([`thumb_frame`]; `None`: the plain fit's).
pub(super) fn zeros(
    found: &mut [FingerFit],
    model: &HandModel,
    sigma: f64,
    full: &RigidFit,
) -> (Vec<(Digit, ZeroChoice)>, Option<WristPose>) {
    let plane = palm_plane(found, model, sigma, full);
    zero_from_palm(found, model, plane.normal);
    let (choices, yaw) = anatomical_zero(found, model, &plane);
    let thumb = yaw.map(|yaw| thumb_frame(found, model, sigma, &plane, yaw));
    (choices, thumb)
}

/// The palm frame the thumb is placed with where the layout holds: [`palm_plane`]'s
/// reweighted layout fit turned about the palm's normal (through the fitted MCP centres'
/// centroid) by the yaw correction of [`anatomical_zero`] (`yaw`: the mean turn from the
/// passing fingers' open-hand directions to the layout's). The thumb's zero is the average
/// thumb's in this frame; its CMC is barely observed and its frame stays within 0.1 rad of
/// the placement, so the layout fit's yaw error (3–4° for every finger alike on synthetic
/// subjects) was the thumb's angle error: glove13 seeds 0–9 1.91 → 0.97° (true model
/// 0.83°; issue #10, session 8).
fn thumb_frame(
    found: &[FingerFit],
    model: &HandModel,
    sigma: f64,
    plane: &PalmPlane,
    yaw: f64,
) -> WristPose {
    let q = DQuat::from_axis_angle(plane.normal, -yaw);
    let (_, c) = layout_and_centres(found, model, sigma);
    let pivot = c.iter().copied().sum::<DVec3>() / c.len().max(1) as f64;
    let base = plane.fit.pose;
    WristPose {
        translation: pivot + q * (base.translation - pivot),
        rotation: q * base.rotation,
    }
}

/// The average hand's MCP centres at the hand's scale `sigma` and the fitted ones, finger
/// by finger (the two point sets of the palm frame's rigid fit).
fn layout_and_centres(
    found: &[FingerFit],
    model: &HandModel,
    sigma: f64,
) -> (Vec<DVec3>, Vec<DVec3>) {
    let m = found
        .iter()
        .map(|f| {
            let g = model.digits.get(f.digit);
            DVec3::new(g.base_mm.0, g.base_mm.1, g.base_mm.2) * sigma
        })
        .collect();
    let c = found.iter().map(|f| f.report.fit.base).collect();
    (m, c)
}

/// The palm frame: the average hand's MCP centres at the hand's scale `sigma` placed
/// rigidly on the fitted ones (the wrist is not observed: its place relative to the MCPs is
/// the average hand's at this scale). `None` when the rigid fit fails.
pub(super) fn palm_frame(found: &[FingerFit], model: &HandModel, sigma: f64) -> Option<RigidFit> {
    let (m, c) = layout_and_centres(found, model, sigma);
    fit_layout(&m, &c, None, dorsal_of(found)).ok()
}

/// The fingers' own dorsal side (technical frame): the sum of their chain fits' dorsal
/// normals.
fn dorsal_of(found: &[FingerFit]) -> DVec3 {
    found.iter().map(|f| f.report.fit.n).sum()
}

/// Distance of the dorsal pseudo-point of [`fit_layout`] from the centres' centroid, mm.
const DORSAL_POINT_MM: f64 = 30.0;

/// The rigid fit of the layout `m` on the centres `c` (weights `w`) that keeps the palm's
/// dorsal side on the fingers' (`dorsal`). The centres lie nearly on an arc, which fixes
/// the roll about it weakly: when the plain fit's normal is the palmar one (synthetic
/// seed 304, issue #10: the thumb, placed with this frame, came out 23.75° off), the fit is
/// redone with one more pair of points, the layout's centroid 30 mm along its +z and the
/// centres' centroid as far along `dorsal`, weighted as all the centres together.
fn fit_layout(
    m: &[DVec3],
    c: &[DVec3],
    w: Option<&[f64]>,
    dorsal: DVec3,
) -> Result<RigidFit, handpose_kinematics::KinematicsError> {
    let plain = fit_rigid(m, c, w)?;
    if (plain.pose.rotation * DVec3::Z).dot(dorsal) >= 0.0 || dorsal.length() < 1e-9 {
        return Ok(plain);
    }
    let weights: Vec<f64> = w.map_or_else(|| vec![1.0; m.len()], <[f64]>::to_vec);
    let total: f64 = weights.iter().sum();
    let centroid = |p: &[DVec3]| {
        p.iter()
            .zip(&weights)
            .map(|(q, wi)| *q * *wi)
            .sum::<DVec3>()
            / total
    };
    let mut m2 = m.to_vec();
    let mut c2 = c.to_vec();
    let mut w2 = weights.clone();
    m2.push(centroid(m) + DVec3::Z * DORSAL_POINT_MM);
    c2.push(centroid(c) + dorsal.normalize() * DORSAL_POINT_MM);
    w2.push(total);
    fit_rigid(&m2, &c2, Some(&w2))
}

/// Scale of the Cauchy weights of [`palm_plane`]'s reweighted layout fit, mm: a fitted MCP
/// centre this far from the placed layout counts half. The average layout leaves 1.5–4.4 mm
/// rms on synthetic subjects (issue #10, session 5), a wrong centre 15–25 mm.
const PLANE_CAUCHY_MM: f64 = 5.0;

/// Iterations of [`palm_plane`]'s reweighted layout fit.
const PLANE_ITERATIONS: usize = 20;

/// The unit normal (technical frame, dorsal side) of the palm's plane for the base-flexion
/// zero, robust to one
/// wrongly fitted MCP centre: the average hand's MCP layout fit rigidly on the fitted
/// centres, reweighted (Cauchy, [`PLANE_CAUCHY_MM`]) from the plain fit `full` (on synthetic
/// seed 204 one centre is 16 mm off and tilts the plain fit's plane 38°, issue #10). The
/// normal's side is the dorsal side of the fingers' own chain fits (the sum of their dorsal
/// directions), not the layout fit's: the centres lie nearly on a line, which fixes that
/// side weakly (on seed 304 the plain fit's normal is the palmar one). A failed reweighted
/// fit leaves `full`'s plane.
fn palm_plane(found: &[FingerFit], model: &HandModel, sigma: f64, full: &RigidFit) -> PalmPlane {
    let (m, c) = layout_and_centres(found, model, sigma);
    let mut fit = *full;
    for _ in 0..PLANE_ITERATIONS {
        let w: Vec<f64> = (0..m.len())
            .map(|i| {
                let r = (fit.pose.to_world(m[i]) - c[i]).length() / PLANE_CAUCHY_MM;
                1.0 / (1.0 + r * r)
            })
            .collect();
        match fit_layout(&m, &c, Some(&w), dorsal_of(found)) {
            Ok(f) => fit = f,
            Err(_) => break,
        }
    }
    let normal = fit.pose.rotation * DVec3::Z;
    let dorsal: DVec3 = found.iter().map(|f| f.report.fit.n).sum();
    let residuals_mm = (0..m.len())
        .map(|i| own_length_residual(&fit, m[i], c[i]))
        .collect();
    PalmPlane {
        normal: if normal.dot(dorsal) < 0.0 {
            -normal
        } else {
            normal
        },
        flipped: normal.dot(dorsal) < 0.0,
        fit,
        residuals_mm,
    }
}

/// The reweighted layout fit of [`palm_plane`].
struct PalmPlane {
    /// The palm's plane's unit normal (technical frame, dorsal side).
    normal: DVec3,
    /// The layout fit's own normal is the palmar one (the fingers' chain fits say so).
    flipped: bool,
    /// The reweighted rigid fit (average layout at the hand's scale → technical frame).
    fit: RigidFit,
    /// Per finger of the placement (in its order): its fitted MCP centre's distance from
    /// the placed layout's, its metacarpal's own length allowed ([`own_length_residual`]),
    /// mm.
    residuals_mm: Vec<f64>,
}

/// Largest distance of a finger's fitted MCP centre from the average hand's layout placed
/// by [`palm_plane`]'s reweighted fit (its metacarpal's own length allowed,
/// [`own_length_residual`]) for its abduction zero to be the anatomical one, mm. Synthetic
/// subjects (the average hand scaled, each metacarpal its own length): 1.5–4.4 mm rms over
/// the four centres with the layout's lengths, 0.1–1.1 mm with their own; the real glove's
/// ring and little centres 15–25 mm off either way (issue #10, sessions 5–7, 10).
const ANATOMICAL_CENTRE_MM: f64 = 6.0;

/// Fewest fingers whose MCP centres fit the layout (within [`ANATOMICAL_CENTRE_MM`]) for
/// any finger's abduction zero to be the anatomical one: they fix the palm's yaw.
const ANATOMICAL_MIN_CENTRES: usize = 3;

/// How much larger a fraction of the frames may lie at the joint limits with the anatomical
/// abduction zero than with the open hand's for the anatomical one to be used.
const ANATOMICAL_LIMIT_EXTRA: f64 = 0.01;

/// Why finger `i` keeps the open hand's abduction zero for the layout's sake (`None`: the
/// layout holds for it): the fit turns the palm over, fewer than
/// [`ANATOMICAL_MIN_CENTRES`] of the `count` centres fit the layout (`passing` do), or its
/// own centre does not.
fn layout_refusal(plane: &PalmPlane, passing: usize, count: usize, i: usize) -> Option<String> {
    let residual = plane.residuals_mm[i];
    if plane.flipped {
        Some("the average hand's layout fit on the MCP centres turns the palm over (its normal is the palmar side of the fingers' own fits): the open hand's abduction is 0".into())
    } else if passing < ANATOMICAL_MIN_CENTRES {
        Some(format!(
            "only {passing} of the {count} MCP centres lie within {ANATOMICAL_CENTRE_MM:.0} mm of the average hand's layout (robust fit, each metacarpal its own length; this centre {residual:.1} mm): the palm's yaw needs {ANATOMICAL_MIN_CENTRES}, so the open hand's abduction is 0"
        ))
    } else if residual > ANATOMICAL_CENTRE_MM {
        Some(format!(
            "its MCP centre lies {residual:.1} mm from the average hand's layout (robust fit, its metacarpal its own length; the anatomical zero needs ≤ {ANATOMICAL_CENTRE_MM:.0} mm): the open hand's abduction is 0"
        ))
    } else {
        None
    }
}

/// Each finger's abduction zero from the anatomy where the data show the average hand's
/// layout holds. The markers do not observe an abduction zero (an offset of every frame's
/// abduction and a rotation of the rest direction about the dorsal normal give the same
/// markers), so by default it is the calibration sequence's open hand. The anatomical zero
/// is the average hand's rest direction in the palm frame of [`palm_plane`]'s reweighted
/// layout fit, with one correction: that fit's yaw (about the palm's normal) is pinned only
/// by the centres' positions along their fingers, about 1 mm per degree, and came out 3–4°
/// off for all four fingers alike on synthetic subjects (issue #10, session 7); so the
/// yaw is the one at which the abduction that the grasps of the fingers that fit the
/// layout reach at full flexion ([`functional::FitReport::abduction_flexed`]: a finger's
/// abduction range closes as its MCP flexes) deviates from the average hand's zero by
/// zero on average, and the average hand's splay between the fingers sets each one's zero
/// about it. (Before session 10 it was their open hand's directions; an open hand splays —
/// the synthetic one by +8 / +2 / −5 / −10°, −1.25° on average — and that mean was every
/// finger's abduction error.) Where no such finger's base flexion spans enough to say, the
/// open hand's directions. A finger's rest direction is turned about its dorsal normal
/// onto that zero, back into the palm's plane about its flexion axis (the base flexion's
/// zero, [`zero_from_palm`]), and its chain refit with both zeros held. Used only when
/// (1) the layout fit keeps the palm's dorsal side, (2) at least
/// [`ANATOMICAL_MIN_CENTRES`] fitted MCP centres lie within [`ANATOMICAL_CENTRE_MM`] of the
/// placed layout, this finger's among them, and (3) with the anatomical zero the fitted
/// angles lie at a joint limit in at most [`ANATOMICAL_LIMIT_EXTRA`] more of the frames than
/// with the open hand's. Returns per finger the zero used and why, and the yaw correction
/// (the mean turn, rad) when conditions (1) and (2) hold for the palm.
fn anatomical_zero(
    found: &mut [FingerFit],
    model: &HandModel,
    plane: &PalmPlane,
) -> (Vec<(Digit, ZeroChoice)>, Option<f64>) {
    // Each finger's turn about its dorsal normal from the open hand's rest direction to the
    // average hand's in the layout fit's palm frame.
    let turns: Vec<Option<f64>> = found
        .iter()
        .map(|f| {
            let r = model.digits.get(f.digit).rest_direction;
            let target = plane.fit.pose.rotation * DVec3::new(r.0, r.1, r.2);
            let n = f.report.fit.n.normalize();
            let inplane = target - n * n.dot(target);
            let u = f.report.fit.u0;
            (inplane.length() > 1e-6).then(|| u.cross(inplane).dot(n).atan2(u.dot(inplane)))
        })
        .collect();
    let fits_layout = |i: usize| !plane.flipped && plane.residuals_mm[i] <= ANATOMICAL_CENTRE_MM;
    let passing: Vec<f64> = (0..found.len())
        .filter(|&i| fits_layout(i))
        .filter_map(|i| turns[i])
        .collect();
    let common = yaw_correction(found, &turns, &passing, fits_layout);
    let mut out = Vec::new();
    let count = found.len();
    for (i, f) in found.iter_mut().enumerate() {
        let residual = plane.residuals_mm[i];
        let open = |reason: String| ZeroChoice {
            anatomical: false,
            reason,
        };
        if let Some(why) = layout_refusal(plane, passing.len(), count, i) {
            out.push((f.digit, open(why)));
            continue;
        }
        let template = model.digits.get(f.digit);
        let mut fit = f.report.fit;
        let Some(turn) = turns[i] else {
            out.push((f.digit, open("no anatomical direction".into())));
            continue;
        };
        let turn = turn - common;
        fit.u0 = DQuat::from_axis_angle(fit.n.normalize(), turn) * fit.u0;
        // The base flexion's zero back in the palm's plane: the palm-zero refit
        // ([`zero_from_palm`]) let it move within its 3° prior, and this refit holds it
        // (held where that refit left it, the index and little fingers' zeros sat 1–2°
        // dorsal of the palm's plane on synthetic subjects, issue #10, session 10).
        into_plane(&mut fit, plane.normal);
        let mut opts = finger_opts(functional::MAX_FIT_FRAMES, true);
        opts.palm_zero = true;
        opts.abduction_fixed = true;
        let Some(rep) =
            functional::fit_chain(f.digit, template, &fit, &f.obs, MIN_PLACEMENT_FRAMES, opts)
        else {
            out.push((
                f.digit,
                open("the refit with the anatomical zero failed".into()),
            ));
            continue;
        };
        let (was, now) = (f.report.at_limit_fraction, rep.at_limit_fraction);
        if now > was + ANATOMICAL_LIMIT_EXTRA {
            out.push((
                f.digit,
                open(format!(
                    "the anatomical abduction zero ({:+.1}° from the open hand's) puts {:.1} % of the frames at a joint limit (the open hand's {:.1} %)",
                    turn.to_degrees(),
                    100.0 * now,
                    100.0 * was
                )),
            ));
            continue;
        }
        out.push((
            f.digit,
            ZeroChoice {
                anatomical: true,
                reason: format!(
                    "its MCP centre lies {residual:.1} mm from the average hand's layout and the anatomical abduction zero ({:+.1}° from the open hand's) keeps the angles off the limits ({:.1} % of the frames at one)",
                    turn.to_degrees(),
                    100.0 * now
                ),
            },
        ));
        f.report = rep;
    }
    let yaw = (!plane.flipped && passing.len() >= ANATOMICAL_MIN_CENTRES).then_some(common);
    (out, yaw)
}

/// The layout fit's yaw correction of [`anatomical_zero`] (rad): the mean over the fingers
/// that fit the layout (`fits`) of their turn (`turns`, open hand → layout) less the
/// abduction their grasps reach at full flexion, where a finger's abduction range closes;
/// where no such finger flexes enough to say, the mean of their open hand's turns
/// (`passing`: the open hand counted as unsplayed).
fn yaw_correction(
    found: &[FingerFit],
    turns: &[Option<f64>],
    passing: &[f64],
    fits: impl Fn(usize) -> bool,
) -> f64 {
    let flexed: Vec<f64> = (0..found.len())
        .filter(|&i| fits(i))
        .filter_map(|i| Some(turns[i]? - found[i].report.abduction_flexed?))
        .collect();
    if flexed.is_empty() {
        passing.iter().sum::<f64>() / passing.len().max(1) as f64
    } else {
        flexed.iter().sum::<f64>() / flexed.len() as f64
    }
}

/// Each finger's base-flexion zero from the palm frame: its rest direction turned about its
/// flexion axis into the palm's plane (where the average hand's rest directions lie; its
/// dorsal unit `normal` in the technical frame, [`palm_plane`]), then its chain refit
/// about that zero ([`functional::FitOptions::palm_zero`]): the abduction axis and the
/// abduction zero (the open hand's) are refit rather than turned with the rest direction,
/// the base stays. Turned without the refit, the abduction axis tilts with the zero and a
/// grasp's abduction leaves its range (issue #10, session 6). A finger whose refit fails
/// keeps the sequence's most extended posture as its zero.
fn zero_from_palm(found: &mut [FingerFit], model: &HandModel, normal: DVec3) {
    for f in found.iter_mut() {
        let mut fit = f.report.fit;
        into_plane(&mut fit, normal);
        let mut opts = finger_opts(functional::MAX_FIT_FRAMES, true);
        opts.palm_zero = true;
        let template = model.digits.get(f.digit);
        if let Some(rep) =
            functional::fit_chain(f.digit, template, &fit, &f.obs, MIN_PLACEMENT_FRAMES, opts)
        {
            f.report = rep;
        }
    }
}

/// Turns a finger's rest direction and dorsal normal about its flexion axis so that the
/// rest direction lies in the palm's plane (dorsal unit `normal`).
fn into_plane(fit: &mut functional::ChainFit, normal: DVec3) {
    let (u, n) = (fit.u0, fit.n);
    let z = u.dot(normal).atan2(n.dot(normal));
    let (sz, cz) = z.sin_cos();
    fit.u0 = (u * cz - n * sz).normalize();
    fit.n = (u * sz + n * cz).normalize();
}

/// Prior standard deviation of a finger's wrist→MCP length about the average hand's at the
/// hand's scale, relative (the metacarpals vary about the phalanges' scale; the synthetic
/// subjects' digit and `s1/s2` ratio spreads, 3 % and 5 %, give 6 %).
const METACARPAL_SD: f64 = 0.06;

/// Standard deviation of a fitted MCP centre for [`own_length_residual`], mm.
const CENTRE_SD_MM: f64 = 2.0;

/// The distance of a fitted MCP centre `c` from its layout point `m` placed by `fit`, the
/// layout point's distance from the wrist scaled by the finger's own factor (prior sd
/// [`METACARPAL_SD`] about 1, the centre's sd [`CENTRE_SD_MM`]; closed form): whether the
/// centre lies where the layout's shape puts it, allowing its metacarpal its own length.
/// A centre the fan's direction misses still counts in full (the real glove's ring and
/// little, 15–25 mm), one merely a few mm nearer the wrist does not (synthetic subjects'
/// fingers whose metacarpal is 6 % short, issue #10, session 10).
fn own_length_residual(fit: &RigidFit, m: DVec3, c: DVec3) -> f64 {
    let a = fit.pose.rotation * m;
    let d = c - fit.pose.translation;
    let (pc, pk) = (
        1.0 / (CENTRE_SD_MM * CENTRE_SD_MM),
        1.0 / (METACARPAL_SD * METACARPAL_SD),
    );
    let k = (a.dot(d) * pc + pk) / (a.length_squared() * pc + pk);
    (a * k - d).length()
}
