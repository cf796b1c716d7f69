//! The calibrated model's residual per marker, each digit fit to all its seen markers.

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{
    Attachment, Digit, DigitAngles, DigitChain, HandModel, MarkerPlace, MarkerSet, WristPose,
};
use handpose_markers::MarkerSequence;

use crate::CalibrationError;
use crate::frames::{self};
use crate::functional::{ChainPoint, fit_posture, solve_frame};

use super::MarkerResidual;

/// Per marker: the calibrated model's fit over the frames with a palm frame. Each digit's
/// posture is the one that fits all its seen markers best (least squares, as a tracker
/// fitting every marker does), started from the tip's inverse kinematics when the tip is
/// seen and from the previous frame's posture otherwise.
pub(super) fn marker_residuals(
    seq: &MarkerSequence,
    columns: &[Option<usize>],
    set: &MarkerSet,
    model: &HandModel,
    poses: &[Option<WristPose>],
) -> Result<Vec<MarkerResidual>, CalibrationError> {
    let side = model.side;
    let mut chains = Vec::with_capacity(5);
    for d in Digit::ALL {
        let (s1, s2) = model.scale(d);
        chains.push(DigitChain::new(d, model.digits.get(d), s1, s2)?);
    }
    let mut acc: Vec<(f64, f64, usize)> = vec![(0.0, 0.0, 0); set.markers.len()];
    let tips: Vec<Option<usize>> = Digit::ALL.iter().map(|&d| set.tip_of(d)).collect();
    let links = link_points(set, &chains);
    let mut previous: [Option<DigitAngles>; 5] = [None; 5];
    let mut points = Vec::new();
    for (k, pose) in poses.iter().enumerate() {
        let Some(pose) = pose else {
            previous = [None; 5];
            continue;
        };
        let mut angles: [Option<DigitAngles>; 5] = [None; 5];
        for d in Digit::ALL {
            let tip = tips[d.index()]
                .and_then(|t| frames::sample(seq, k, columns[t]))
                .map(|w| frames::to_palm(side, pose, w));
            points.clear();
            for &(i, p) in &links[d.index()] {
                if let Some(w) = frames::sample(seq, k, columns[i]) {
                    points.push((p, frames::to_palm(side, pose, w)));
                }
            }
            angles[d.index()] =
                digit_posture(&chains[d.index()], &mut points, tip, previous[d.index()]);
        }
        previous = angles;
        for (i, m) in set.markers.iter().enumerate() {
            let Some(w) = frames::sample(seq, k, columns[i]) else {
                continue;
            };
            let e = marker_error(&m.attach, &chains, &angles, side, pose, w);
            if let Some(e) = e {
                let a = &mut acc[i];
                a.0 += e;
                a.1 = a.1.max(e);
                a.2 += 1;
            }
        }
    }
    Ok(set
        .markers
        .iter()
        .zip(acc)
        .map(|(m, (sum, max, n))| MarkerResidual {
            name: m.name.clone(),
            mean_mm: if n > 0 { sum / n as f64 } else { f64::NAN },
            max_mm: if n > 0 { max } else { f64::NAN },
            frames: n,
        })
        .collect())
}

/// Per digit: its link markers (set index, place on the chain).
fn link_points(set: &MarkerSet, chains: &[DigitChain]) -> Vec<Vec<(usize, ChainPoint)>> {
    chains.iter().map(|c| digit_link_points(set, c)).collect()
}

/// The link markers of `chain`'s digit (set index, place on the chain).
pub(super) fn digit_link_points(set: &MarkerSet, c: &DigitChain) -> Vec<(usize, ChainPoint)> {
    let d = c.digit();
    set.markers
        .iter()
        .enumerate()
        .filter(|(_, m)| m.attach.digit() == Some(d))
        .filter_map(|(i, m)| match m.attach.place(|_| c) {
            MarkerPlace::Chain(p) if !p.tip => {
                Some((i, ChainPoint::Link(p.link, p.along_mm, p.dorsal_mm)))
            }
            _ => None,
        })
        .collect()
}

/// A digit's posture in one frame from its seen link markers `points` and tip `tip` (palm
/// frame): the least-squares fit of all of them, started from the tip's inverse kinematics
/// when the tip is seen and from `previous` (else the rest posture) otherwise. `None` when
/// nothing is seen or the tip's inverse kinematics fails.
fn digit_posture(
    c: &DigitChain,
    points: &mut Vec<(ChainPoint, DVec3)>,
    tip: Option<DVec3>,
    previous: Option<DigitAngles>,
) -> Option<DigitAngles> {
    let start = match tip {
        Some(t) => {
            let first = points.first().map(|&(p, q)| (p, q));
            let marker = match first {
                Some((ChainPoint::Link(l, a, b), _)) => (l, a, b),
                _ => (0, 0.0, 0.0),
            };
            let (a, ..) = solve_frame(c, marker, t, first.map(|f| f.1))?;
            points.push((ChainPoint::Tip, t));
            a
        }
        None if points.is_empty() => return None,
        None => previous.unwrap_or_else(|| c.rest()),
    };
    Some(if points.len() > 1 || tip.is_none() {
        fit_posture(c, points, &start)
    } else {
        start
    })
}

/// Distance of a marker's observation `w` (world) from the model's marker at the frame's
/// palm pose and digit angles, mm; `None` when its digit has no posture.
fn marker_error(
    attach: &Attachment,
    chains: &[DigitChain],
    angles: &[Option<DigitAngles>; 5],
    side: handpose_kinematics::Side,
    pose: &WristPose,
    w: DVec3,
) -> Option<f64> {
    match attach.place(|d| &chains[d.index()]) {
        MarkerPlace::Palm(p) => Some((pose.to_world(side.mirror(p)) - w).length()),
        MarkerPlace::Chain(p) => angles[p.digit.index()].map(|a| {
            let q = p.position(&chains[p.digit.index()], &a);
            (q - frames::to_palm(side, pose, w)).length()
        }),
    }
}
