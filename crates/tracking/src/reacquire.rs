//! Re-acquiring a lost hand (unlabeled frames, issue #14): after every palm marker has been
//! hidden, the prediction of the wrist drifts (a hand hidden for half a second moves
//! 50 mm on the real recording, beyond [`TrackerParams::gate_mm`](crate::TrackerParams));
//! identified against it, the reappearing points take wrong labels. So while the palm is
//! lost, the palm markers' rigid shape is searched among the points: each triple whose
//! pairwise distances match the first three palm markers' within [`SHAPE_TOLERANCE_MM`]
//! gives a wrist pose (Kabsch), and the pose is scored by how many of the digit markers,
//! predicted there, have a point within [`SUPPORT_MM`]. The best pose is used for the
//! identification when it is unambiguous (strictly better supported than every pose from
//! another triple). Otherwise only markers seen in the last frame (on their own world
//! track) keep a point, and the palm markers by the prediction while the palm has been lost
//! for at most [`LOST_AFTER_S`]: a digit marker predicted from a guessed wrist would take
//! any stray point near it, and a wrong label is worse than a marker left hidden for a
//! frame more. And a frame that identifies no palm marker and only one or two digit
//! markers ([`MIN_UNANCHORED`]) identifies none: when the hand vanishes, a stray point
//! near where a finger was is likelier than the finger alone staying in view.

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{Posture, WristPose, fit_rigid};

use crate::compiled::{Compiled, Kind};
use crate::state::State;

/// Largest difference (mm) between a pairwise distance of three points and that of the
/// palm markers for the points to be taken as the palm. The glove's back markers keep
/// their distances within 0.2 mm on the real recording; its torso triad differs by 4–8 mm.
pub const SHAPE_TOLERANCE_MM: f64 = 3.0;

/// A digit marker predicted at a candidate wrist supports it when a point lies within this
/// distance (mm).
pub const SUPPORT_MM: f64 = 30.0;

/// Time (s) after the last wrist fit from which, with the palm lost and not re-acquired,
/// palm markers hidden in the last frame are not given points (digit markers hidden in the
/// last frame never are while the palm is lost).
pub const LOST_AFTER_S: f64 = 0.2;

/// Frames with more points than this are not searched (the search is quadratic in the
/// points); the prediction is used as for a short occlusion.
pub const MAX_SEARCH_POINTS: usize = 512;

/// Most candidate poses examined in one frame: beyond, the frame is ambiguous (points
/// arranged so that many triples match) and the palm is not re-acquired from it.
pub const MAX_CANDIDATES: usize = 256;

/// Whether the palm is lost: the set has three or more palm markers and none was seen in
/// the last frame.
pub(crate) fn palm_lost(c: &Compiled, st: &State) -> bool {
    c.palm.len() >= 3 && c.palm.iter().all(|&i| !st.markers[i].seen)
}

/// Whether the palm has been lost for longer than [`LOST_AFTER_S`] at `now`.
pub(crate) fn lost_long(c: &Compiled, st: &State, now: f64) -> bool {
    palm_lost(c, st) && st.wrist_fit_time.is_none_or(|t| now - t > LOST_AFTER_S)
}

/// Fewest markers a frame must identify without any palm marker for them to stand.
pub const MIN_UNANCHORED: usize = 3;

/// A frame in which no palm marker was identified and fewer than [`MIN_UNANCHORED`]
/// digit markers were (the hand vanishing, one or two stray points near where its fingers
/// were): every point is taken back. Sets with fewer than three palm markers are left as
/// they are.
pub(crate) fn drop_unanchored(c: &Compiled, point_of: &mut [Option<usize>]) {
    if c.palm.len() < 3 || c.palm.iter().any(|&i| point_of[i].is_some()) {
        return;
    }
    if point_of.iter().filter(|a| a.is_some()).count() < MIN_UNANCHORED {
        point_of.iter_mut().for_each(|a| *a = None);
    }
}

/// Takes the points of the markers that were hidden in the last frame away, except (while
/// the palm has been lost for at most [`LOST_AFTER_S`]) those of the palm markers.
pub(crate) fn keep_tracked(c: &Compiled, st: &State, now: f64, point_of: &mut [Option<usize>]) {
    let long = lost_long(c, st, now);
    for (i, (a, t)) in point_of.iter_mut().zip(&st.markers).enumerate() {
        let palm = matches!(c.kinds[i], Kind::Palm(_));
        if !t.seen && (long || !palm) {
            *a = None;
        }
    }
}

/// The wrist pose of the palm found among `points` (see the module docs), or `None` when
/// no triple matches or the best match is ambiguous.
pub(crate) fn reacquire(
    c: &Compiled,
    st: &State,
    pred: &Posture,
    points: &[[f64; 3]],
) -> Option<WristPose> {
    if points.len() > MAX_SEARCH_POINTS || c.palm.len() < 3 {
        return None;
    }
    let side = c.hand.side();
    let model: Vec<DVec3> = c.palm[..3]
        .iter()
        .filter_map(|&i| match c.kinds[i] {
            Kind::Palm(p) => Some(side.mirror(p)),
            Kind::Digit(..) => None,
        })
        .collect();
    if model.len() < 3 {
        return None;
    }
    let d01 = (model[0] - model[1]).length();
    let d02 = (model[0] - model[2]).length();
    let d12 = (model[1] - model[2]).length();
    let pts: Vec<DVec3> = points.iter().map(|p| DVec3::from_array(*p)).collect();
    let near =
        |a: usize, b: usize, d: f64| ((pts[a] - pts[b]).length() - d).abs() <= SHAPE_TOLERANCE_MM;
    let mut candidates: Vec<(usize, WristPose)> = Vec::new();
    for a in 0..pts.len() {
        for b in 0..pts.len() {
            if b == a || !near(a, b, d01) {
                continue;
            }
            for k in 0..pts.len() {
                if k == a || k == b || !near(a, k, d02) || !near(b, k, d12) {
                    continue;
                }
                let world = [pts[a], pts[b], pts[k]];
                if candidates.len() == MAX_CANDIDATES {
                    return None;
                }
                if let Ok(fit) = fit_rigid(&model, &world, None) {
                    let n = support(c, st, &fit.pose, pred, &pts, [a, b, k]);
                    candidates.push((n, fit.pose));
                }
            }
        }
    }
    let &(n, pose) = candidates.iter().max_by_key(|(n, _)| *n)?;
    // Another pose (not a copy of the same points) as well supported makes it ambiguous.
    let rival = candidates
        .iter()
        .any(|(m, p)| *m >= n && !same_pose(p, &pose));
    (n >= 1 && !rival).then_some(pose)
}

/// Two poses within 5 mm and 5° (duplicated points give the same pose twice).
fn same_pose(a: &WristPose, b: &WristPose) -> bool {
    (a.translation - b.translation).length() <= 5.0
        && a.rotation.angle_between(b.rotation) <= 5f64.to_radians()
}

/// Number of digit markers predicted at `wrist` (with the predicted digit angles and the
/// markers' offsets) that have a point other than `palm` within [`SUPPORT_MM`].
fn support(
    c: &Compiled,
    st: &State,
    wrist: &WristPose,
    pred: &Posture,
    pts: &[DVec3],
    palm: [usize; 3],
) -> usize {
    (0..c.len())
        .filter(|&i| matches!(c.kinds[i], Kind::Digit(..)))
        .filter(|&i| {
            let p = c.predicted_world(i, wrist, &pred.digits, st.markers[i].offset);
            pts.iter()
                .enumerate()
                .any(|(j, q)| !palm.contains(&j) && (*q - p).length() <= SUPPORT_MM)
        })
        .count()
}
