//! Stage *verify identification*: every frame's assignment checked against the model, so
//! that a wrong label cannot persist. For each digit with its tip and a link marker
//! identified, the chain residual — how far the link marker lies from where the tip's
//! inverse kinematics puts it (plus the tip's own IK residual, out of reach) — must stay
//! below [`SUSPECT_MM`]; a digit above it holds a swapped or stolen point, and the marker
//! whose loss costs less (the one that was hidden before, or the one farther from its
//! prediction) gives its point up — unless its tip would fit a point no marker took near
//! the tip's prediction, which it then takes instead (a tip that jumped to a neighbour's
//! reappearing point), or would hold its link markers with the tip hidden at its prediction
//! when the tip's point is more than [`TIP_JUMP_MM`] from it (a tip that took a
//! neighbour's point as its own went out of view); above [`STUCK_MM`] the reappearing
//! marker gives its point up before a tracked one. A reappearing marker whose chain does
//! not hold its point gives it to a hidden marker of another digit whose chain holds it
//! clearly better and whose prediction the point is no farther from, or to a marker of
//! another digit that was tracked in the last frame and lost its point to it; a tip tracked
//! in the last frame and left without a point takes back the point another digit's tip
//! holds when its own chain holds it clearly better. A reappearing
//! marker that is its digit's only marker with a point gives it to the hidden tip of a
//! digit whose chain holds it with its link markers; any marker alone on its digit with a
//! point is checked against its chain's reach ([`LONE_REACH_MM`], looser for a tracked one:
//! [`LONE_REACH_TRACKED_MM`]). Then each hidden marker of a digit with another marker
//! identified may take a point no marker took, within [`REACQUIRE_GATE_MM`] of its
//! prediction, if the chain residual with it is below [`CONSISTENT_MM`] (the point that
//! fits best): a marker whose prediction drifted while hidden is found again in the frame
//! it reappears; and the tip of a digit with no marker identified may take a free point new
//! in this frame that its chain reaches ([`LOST_TIP_REACH_MM`], [`ALREADY_THERE_MM`]).
//! A digit not in doubt — its markers all had their points in the last frame, each within
//! [`SETTLED_MM`] of where the predicted posture puts it — is held by the predicted
//! posture, so its chain residual is not computed for the first of these checks.

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{ChainPlace, Digit, DigitAngles, WristPose};

use crate::compiled::{Compiled, Kind};
use crate::digit::{MAX_DIGIT_MARKERS, UNUSED, marker, positions};
use crate::estimate::Event;
use crate::state::State;
use crate::tip::solve_tip;

mod lone;

/// Chain residual (mm) above which a reappearing marker's point is offered to the hidden
/// markers of other digits.
pub const SUSPECT_MM: f64 = 8.0;
/// Chain residual (mm) above which a reappearing marker's point is dropped when no other
/// marker takes it (the calibrated chain fits correct points within about 19 mm at worst
/// on the real recording, p99 4–10 mm).
pub const DROP_MM: f64 = 20.0;
/// Chain residual (mm) above which a digit gives up a point in any frame (correct points
/// reach 20.4 mm on the vendored excerpt of the real recording, calibrated on itself, where
/// its ring chain fits worst).
pub const STUCK_MM: f64 = 25.0;
/// Chain residual (mm) below which a point may be given to a hidden marker.
pub const CONSISTENT_MM: f64 = 6.0;
/// Distance (mm) from its prediction beyond which a tracked tip's point is questioned when
/// its digit's chain does not hold it.
pub const TIP_JUMP_MM: f64 = 15.0;
/// Largest distance (mm) of a tracked digit's points from where the predicted digit angles
/// put its markers for its chain check to be skipped ([`settled`]).
pub const SETTLED_MM: f64 = 4.0;
/// Largest distance (mm) from its prediction at which a hidden marker is found again.
pub const REACQUIRE_GATE_MM: f64 = 80.0;
/// Largest distance (mm) of a reappearing marker's point from everywhere its chain can put
/// it (within the joint limits) when no other marker of its digit has a point to check it
/// against (on the real recording at 10 Hz, seeds 0–29: correct points of the thumb's link
/// marker reach 9.2 mm, distractors taken by a hidden link marker 14.7 mm and more).
pub const LONE_REACH_MM: f64 = 12.0;
/// The same for a marker that had a point in the last frame (now alone on its digit): on
/// the real recording at 10 Hz, seeds 0–79, a tracked thumb tip's correct point reaches
/// 14.6 mm; pillow markers taken by a tracked marker whose digit's other marker went out of
/// view reach 14.2–25.3 mm in their first frame (15 and 18 mm: 105 and 106 wrong labels).
pub const LONE_REACH_TRACKED_MM: f64 = 18.0;
/// Largest distance (mm) of a free point from the reach of a lost digit's tip (a digit with
/// no marker identified) for the tip to take it: on the real recording at 10 Hz the ring
/// tip coming back alone after its whole digit was hidden for 2 s reaches 4.3 mm (dev seeds
/// 27, 68: 3 mm left it unidentified in that frame; 5 and 7 mm measure the same on seeds
/// 0–79).
pub const LOST_TIP_REACH_MM: f64 = 5.0;
/// Distance (mm) from a free point of the last frame (in the world, or in the hand frame)
/// within which a point counts as having been there already: a point of another object,
/// which a lost tip does not take (on the real recording at 10 Hz, seeds 0–29, 5 to 20 mm
/// make no difference; without it lost tips took distractors for 13–14 frames).
pub const ALREADY_THERE_MM: f64 = 15.0;

/// Working memory of the verification.
#[derive(Debug, Clone, Default)]
pub(crate) struct VerifyScratch {
    taken: Vec<bool>,
    pts: Vec<(ChainPlace, DVec3)>,
}

/// The inputs of the verification.
pub(crate) struct Frame<'a> {
    /// The palm frame the points are judged in (the wrist re-fit to the identified palm
    /// markers, or the prediction).
    pub(crate) wrist: &'a WristPose,
    /// The predicted digit angles (IK hints).
    pub(crate) digits: &'a [DigitAngles; 5],
    /// Per marker: its predicted world position.
    pub(crate) predicted: &'a [DVec3],
    /// Per marker: the model at the predicted digit angles (right-hand palm frame, without
    /// offset).
    pub(crate) model: &'a [DVec3],
    pub(crate) points: &'a [[f64; 3]],
    /// The points of the last frame no marker took (world), when it was unlabeled.
    pub(crate) free_before: &'a [DVec3],
}

/// What every check of a frame reads: the model, the tracker's state and the frame.
struct Ctx<'a> {
    c: &'a Compiled,
    st: &'a State,
    f: &'a Frame<'a>,
}

impl Ctx<'_> {
    /// Point `j` in the right-hand palm frame of the frame's wrist.
    fn palm(&self, j: usize) -> DVec3 {
        self.c
            .hand
            .world_to_palm(self.f.wrist, DVec3::from_array(self.f.points[j]))
    }
}

/// Checks and repairs `point_of` (per marker, its point); pushes an
/// [`Event::Reidentified`] per marker whose point it changed and an [`Event::Suspect`] per
/// digit marker whose chain residual stays above [`SUSPECT_MM`].
pub(crate) fn verify(
    c: &Compiled,
    st: &State,
    f: &Frame<'_>,
    point_of: &mut [Option<usize>],
    s: &mut VerifyScratch,
    events: &mut Vec<Event>,
) {
    let x = Ctx { c, st, f };
    release_stuck_points(&x, point_of, s, events);
    // A marker that reappears with a point its digit's chain does not hold gives it to a
    // hidden marker of another digit whose chain holds it clearly better and whose
    // prediction it is no farther from, or drops it when no chain could hold it.
    for i in 0..c.len() {
        let (Some(j), Kind::Digit(ChainPlace { digit: d, .. })) = (point_of[i], c.kinds[i]) else {
            continue;
        };
        if st.markers[i].seen {
            continue;
        }
        let Some(r) = residual(&x, d, None, point_of, &mut s.pts) else {
            continue;
        };
        if r <= CONSISTENT_MM {
            continue;
        }
        let mut best: Option<(f64, usize)> = None;
        for (k, &kind) in c.kinds.iter().enumerate() {
            let Kind::Digit(ChainPlace { digit: e, .. }) = kind else {
                continue;
            };
            if e == d || (point_of[k].is_some() && st.markers[k].seen) {
                continue;
            }
            // ... and that is at least as close to its prediction: a chain that fits worse
            // than another (the ring chain of the real recording) keeps its own tip.
            // A marker tracked in the last frame that lost its point to this one may take
            // it back whatever the distances.
            let to = |m: usize| (DVec3::from_array(f.points[j]) - f.predicted[m]).length();
            if !st.markers[k].seen && to(k) > to(i) {
                continue;
            }
            if let Some(rk) = residual(&x, e, Some((k, j)), point_of, &mut s.pts)
                && rk < SUSPECT_MM
                && rk < 0.5 * r
                && best.is_none_or(|(b, _)| rk < b)
            {
                best = Some((rk, k));
            }
        }
        if let Some((_, k)) = best {
            point_of[i] = None;
            point_of[k] = Some(j);
            events.push(Event::Reidentified { marker: i });
            events.push(Event::Reidentified { marker: k });
        } else if r > DROP_MM {
            point_of[i] = None;
            events.push(Event::Reidentified { marker: i });
        }
    }
    lone::lone_and_hidden(&x, point_of, s, events);
}

/// The first check of [`verify`]: per digit not [`settled`], a chain residual above
/// [`SUSPECT_MM`] repairs or drops its tip, and above [`STUCK_MM`] its worst marker gives
/// its point up.
fn release_stuck_points(
    x: &Ctx<'_>,
    point_of: &mut [Option<usize>],
    s: &mut VerifyScratch,
    events: &mut Vec<Event>,
) {
    let (c, st, f) = (x.c, x.st, x.f);
    // A digit whose chain cannot hold its points at all (residual above `STUCK_MM`: a point
    // stolen from another object, followed by the marker's own track): the marker farther
    // from where the model puts it in the hand frame gives its point up.
    for d in Digit::ALL {
        if settled(x, d, point_of) {
            continue;
        }
        let Some(r) = residual(x, d, None, point_of, &mut s.pts) else {
            continue;
        };
        if r > SUSPECT_MM && repair_tip(x, d, r, point_of, s, events) {
            continue;
        }
        if r > SUSPECT_MM && drop_jumped_tip(x, d, r, point_of, s, events) {
            continue;
        }
        if r <= STUCK_MM {
            continue;
        }
        // A marker hidden in the last frame (the reappearing one) before a tracked one,
        // then the one farther from the model; a marker without a point never.
        let key = |i: usize| {
            point_of[i].map(|j| {
                let p = c.predicted_world(i, f.wrist, f.digits, st.markers[i].offset);
                (
                    !st.markers[i].seen,
                    (DVec3::from_array(f.points[j]) - p).length(),
                )
            })
        };
        let worst = c.digit_markers[d.index()]
            .iter()
            .copied()
            .filter_map(|i| key(i).map(|k| (k, i)))
            .max_by(|((ha, da), _), ((hb, db), _)| ha.cmp(hb).then(da.total_cmp(db)))
            .map(|(_, i)| i);
        if let Some(i) = worst
            && point_of[i].take().is_some()
        {
            events.push(Event::Reidentified { marker: i });
        }
    }
}

/// Whether digit `d`'s assignment is not in doubt: every marker of it with a point had one
/// in the last frame and its point lies within [`SETTLED_MM`] of where the predicted digit
/// angles put it (with its offset), and its tip's point is within [`TIP_JUMP_MM`] of its
/// prediction. The predicted posture then holds the points, so the chain does; its tip
/// IK is not solved.
fn settled(x: &Ctx<'_>, d: Digit, point_of: &[Option<usize>]) -> bool {
    let (c, st, f) = (x.c, x.st, x.f);
    let tip = c.tip[d.index()];
    c.digit_markers[d.index()]
        .iter()
        .all(|&i| match point_of[i] {
            None => true,
            Some(j) => {
                st.markers[i].seen
                    && (x.palm(j) - st.markers[i].offset - f.model[i]).length() <= SETTLED_MM
                    && (Some(i) != tip
                        || (DVec3::from_array(f.points[j]) - f.predicted[i]).length()
                            <= TIP_JUMP_MM)
            }
        })
}

/// Digit `d`'s chain does not hold its points (residual `r` above [`SUSPECT_MM`]) and its
/// tip took a point more than [`TIP_JUMP_MM`] from its prediction, while at its prediction
/// the chain would hold the link markers' points (residual below [`CONSISTENT_MM`] and half
/// of `r`): of the two hypotheses (the tip at the point, the tip hidden where predicted)
/// the model prefers the second — the tip took a neighbour's point as its own went out of
/// view — and the tip gives the point up. Returns whether it did.
fn drop_jumped_tip(
    x: &Ctx<'_>,
    d: Digit,
    r: f64,
    point_of: &mut [Option<usize>],
    s: &mut VerifyScratch,
    events: &mut Vec<Event>,
) -> bool {
    let (c, st, f) = (x.c, x.st, x.f);
    let Some(tip) = c.tip[d.index()] else {
        return false;
    };
    let Some(j) = point_of[tip] else { return false };
    if (DVec3::from_array(f.points[j]) - f.predicted[tip]).length() <= TIP_JUMP_MM {
        return false;
    }
    let at = c.hand.world_to_palm(f.wrist, f.predicted[tip]) - st.markers[tip].offset;
    let point = |i: usize| point_of[i];
    let held = residual_at(x, d, at, &point, &mut s.pts)
        .is_some_and(|rp| rp < CONSISTENT_MM && rp < 0.5 * r);
    if held {
        point_of[tip] = None;
        events.push(Event::Reidentified { marker: tip });
    }
    held
}

/// Digit `d`'s chain does not hold its points (residual `r` above [`SUSPECT_MM`]) but would
/// hold a point no marker took, near its tip's prediction, in place of its tip's point (a
/// tip that jumped to a neighbour's reappearing point while its own stayed free): the tip
/// takes that point (the best, below [`CONSISTENT_MM`] and half of `r`). Returns whether
/// it did.
fn repair_tip(
    x: &Ctx<'_>,
    d: Digit,
    r: f64,
    point_of: &mut [Option<usize>],
    s: &mut VerifyScratch,
    events: &mut Vec<Event>,
) -> bool {
    let (c, f) = (x.c, x.f);
    let Some(tip) = c.tip[d.index()] else {
        return false;
    };
    if point_of[tip].is_none() {
        return false;
    }
    s.taken.clear();
    s.taken.resize(f.points.len(), false);
    for j in point_of.iter().flatten() {
        s.taken[*j] = true;
    }
    let mut best: Option<(f64, usize)> = None;
    for j in 0..f.points.len() {
        if s.taken[j]
            || (DVec3::from_array(f.points[j]) - f.predicted[tip]).length() > REACQUIRE_GATE_MM
        {
            continue;
        }
        if let Some(rj) = residual(x, d, Some((tip, j)), point_of, &mut s.pts)
            && rj < CONSISTENT_MM
            && rj < 0.5 * r
            && best.is_none_or(|(b, _)| rj < b)
        {
            best = Some((rj, j));
        }
    }
    match best {
        Some((_, j)) => {
            point_of[tip] = Some(j);
            events.push(Event::Reidentified { marker: tip });
            true
        }
        None => false,
    }
}

/// The chain residual of digit `d` with its identified points (and `extra`: marker `i`
/// given point `j`): the largest distance of a link marker from the tip's IK solution,
/// combined with the tip's own residual. `None` when the tip or every link marker lacks a
/// point.
fn residual(
    x: &Ctx<'_>,
    d: Digit,
    extra: Option<(usize, usize)>,
    point_of: &[Option<usize>],
    pts: &mut Vec<(ChainPlace, DVec3)>,
) -> Option<f64> {
    let (c, st) = (x.c, x.st);
    let tip = c.tip[d.index()]?;
    let point = |i: usize| match extra {
        Some((e, j)) if e == i => Some(j),
        _ => point_of[i],
    };
    let tip_target = x.palm(point(tip)?) - st.markers[tip].offset;
    residual_at(x, d, tip_target, &point, pts)
}

/// The chain residual of digit `d` with its tip at `tip_target` (right-hand palm frame,
/// without offset) and its link markers at their points (`point`).
fn residual_at(
    x: &Ctx<'_>,
    d: Digit,
    tip_target: DVec3,
    point: &impl Fn(usize) -> Option<usize>,
    pts: &mut Vec<(ChainPlace, DVec3)>,
) -> Option<f64> {
    let (c, st, f) = (x.c, x.st, x.f);
    let di = d.index();
    let tip = c.tip[di]?;
    pts.clear();
    let Kind::Digit(tip_place) = c.kinds[tip] else {
        return None;
    };
    pts.push((tip_place, tip_target));
    for &i in &c.digit_markers[di] {
        if i != tip
            && let (Kind::Digit(p), Some(j)) = (c.kinds[i], point(i))
        {
            pts.push((p, x.palm(j) - st.markers[i].offset));
        }
    }
    if pts.len() < 2 {
        return None;
    }
    let chain = c.hand.chain(d);
    let hint = &f.digits[di];
    let a = solve_tip(
        chain,
        &c.two_solutions[di],
        tip_target,
        c.config.params.mode,
        Some(c.hand.chain_polys(d)),
        hint,
        pts,
    )
    .ok()?;
    // The digit's markers at `a` in one pass ([`positions`]: the chain's own points, bit
    // for bit, with one `sin_cos` per joint for all of them).
    let n = pts.len().min(MAX_DIGIT_MARKERS);
    let mut points = [UNUSED; MAX_DIGIT_MARKERS];
    for (q, (p, _)) in points.iter_mut().zip(&pts[..n]) {
        *q = *p;
    }
    let mut at = [DVec3::ZERO; MAX_DIGIT_MARKERS];
    positions(chain, &a, &points[..n], &mut at);
    let tip_res = (at[0] - tip_target).length();
    let link_res = pts[1..]
        .iter()
        .enumerate()
        .map(|(k, (p, t))| {
            let m = if k + 1 < n {
                at[k + 1]
            } else {
                marker(chain, &a, p)
            };
            (m - *t).length()
        })
        .fold(0.0, f64::max);
    Some(tip_res.hypot(link_res))
}
