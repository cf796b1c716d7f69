//! The checks of markers alone on their digit and of hidden markers (stage *verify
//! identification*, after the chain checks of the digits with two or more points).

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{ChainPlace, Digit, DigitAngles};

use super::{
    ALREADY_THERE_MM, CONSISTENT_MM, Ctx, LONE_REACH_MM, LONE_REACH_TRACKED_MM, LOST_TIP_REACH_MM,
    REACQUIRE_GATE_MM, VerifyScratch, residual,
};
use crate::compiled::{Compiled, Kind};
use crate::digit::fit_digit;
use crate::estimate::Event;

/// The checks of markers alone on their digit and of hidden markers, in order: a lone
/// reappearing tip to a chain that holds its point, the lone markers' reach, the hidden
/// markers of seen digits, the tips of lost digits.
pub(super) fn lone_and_hidden(
    x: &Ctx<'_>,
    point_of: &mut [Option<usize>],
    s: &mut VerifyScratch,
    events: &mut Vec<Event>,
) {
    tip_back_to_tracked(x, point_of, s, events);
    lone_tip_to_chain(x, point_of, s, events);
    drop_unreachable(x, point_of, s, events);
    reacquire(x, point_of, s, events);
    reacquire_lost_tips(x, point_of, s, events);
}

/// A tip tracked in the last frame that has no point now, on a digit whose link markers
/// have points, takes the point another digit's tip holds when its own chain holds that
/// point clearly better (below [`CONSISTENT_MM`] and half the holder's chain residual):
/// the holder's tip went out of view and took its neighbour's point as its own.
fn tip_back_to_tracked(
    x: &Ctx<'_>,
    point_of: &mut [Option<usize>],
    s: &mut VerifyScratch,
    events: &mut Vec<Event>,
) {
    let c = x.c;
    for e in Digit::ALL {
        let Some(owner) = c.tip[e.index()] else {
            continue;
        };
        if point_of[owner].is_some() || !x.st.markers[owner].seen {
            continue;
        }
        let mut best: Option<(f64, usize)> = None;
        for d in Digit::ALL {
            let Some(holder) = c.tip[d.index()] else {
                continue;
            };
            let Some(j) = point_of[holder] else { continue };
            if d == e {
                continue;
            }
            let Some(rd) = residual(x, d, None, point_of, &mut s.pts) else {
                continue;
            };
            if let Some(re) = residual(x, e, Some((owner, j)), point_of, &mut s.pts)
                && re < CONSISTENT_MM
                && re < 0.5 * rd
                && best.is_none_or(|(b, _)| re < b)
            {
                best = Some((re, holder));
            }
        }
        if let Some((_, holder)) = best {
            point_of[owner] = point_of[holder].take();
            events.push(Event::Reidentified { marker: holder });
            events.push(Event::Reidentified { marker: owner });
        }
    }
}

/// A reappearing tip (hidden in the last frame) that is its digit's only marker with a
/// point has only its reach to check it; when another digit whose tip is hidden and whose
/// link markers have points would hold that point as its tip within [`CONSISTENT_MM`]
/// (the best such digit), the point goes to that digit's tip: a chain with link markers is
/// evidence, a lone tip is not (on the real recording at 10 Hz, dev seed 36: the middle
/// digit wholly hidden, its stale tip took the ring tip's point for 12 frames while the
/// ring's link marker was back).
fn lone_tip_to_chain(
    x: &Ctx<'_>,
    point_of: &mut [Option<usize>],
    s: &mut VerifyScratch,
    events: &mut Vec<Event>,
) {
    let c = x.c;
    for e in Digit::ALL {
        let WithPoint::One(lone, j) = with_point(c, e, point_of) else {
            continue;
        };
        if c.tip[e.index()] != Some(lone) || x.st.markers[lone].seen {
            continue;
        }
        let mut best: Option<(f64, usize)> = None;
        for d in Digit::ALL {
            let di = d.index();
            let Some(tip) = c.tip[di] else { continue };
            if d == e || point_of[tip].is_some() {
                continue;
            }
            if let Some(r) = residual(x, d, Some((tip, j)), point_of, &mut s.pts)
                && r < CONSISTENT_MM
                && best.is_none_or(|(b, _)| r < b)
            {
                best = Some((r, tip));
            }
        }
        if let Some((_, tip)) = best {
            point_of[lone] = None;
            point_of[tip] = Some(j);
            events.push(Event::Reidentified { marker: lone });
            events.push(Event::Reidentified { marker: tip });
        }
    }
}

/// A marker that is the only marker of its digit with a point has no chain to check it
/// against, only its reach: when its chain cannot put it within [`LONE_REACH_MM`] of its
/// point anywhere within the joint limits (from the predicted angles or the rest posture;
/// [`LONE_REACH_TRACKED_MM`] for a marker that had a point in the last frame), the point is
/// not the marker's (a hidden link marker that took a distractor while its whole digit was
/// out of view, or a tracked one that took a pillow marker as its own point and its digit's
/// other marker went out of view: dev seeds 31, 79) and it gives the point up.
fn drop_unreachable(
    x: &Ctx<'_>,
    point_of: &mut [Option<usize>],
    s: &mut VerifyScratch,
    events: &mut Vec<Event>,
) {
    let (c, st) = (x.c, x.st);
    for d in Digit::ALL {
        let WithPoint::One(i, j) = with_point(c, d, point_of) else {
            continue;
        };
        let limit = if st.markers[i].seen {
            LONE_REACH_TRACKED_MM
        } else {
            LONE_REACH_MM
        };
        if lone_reach(x, d, i, j, &mut s.pts) > limit {
            point_of[i] = None;
            events.push(Event::Reidentified { marker: i });
        }
    }
}

/// Which of a digit's markers have a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum WithPoint {
    /// None of them.
    None,
    /// Exactly one: the marker and its point (the sole marker of the digit with a point).
    One(usize, usize),
    /// Two or more.
    Many,
}

/// Which markers of digit `d` have a point in `point_of`.
fn with_point(c: &Compiled, d: Digit, point_of: &[Option<usize>]) -> WithPoint {
    let mut seen = c.digit_markers[d.index()]
        .iter()
        .filter_map(|&i| Some((i, point_of[i]?)));
    match (seen.next(), seen.next()) {
        (None, _) => WithPoint::None,
        (Some((i, j)), None) => WithPoint::One(i, j),
        _ => WithPoint::Many,
    }
}

/// How far marker `i` of digit `d` at point `j`, alone, lies from everywhere its chain can
/// put it within the joint limits (mm; the better of fits from the predicted angles and
/// the rest posture).
fn lone_reach(
    x: &Ctx<'_>,
    d: Digit,
    i: usize,
    j: usize,
    pts: &mut Vec<(ChainPlace, DVec3)>,
) -> f64 {
    let Kind::Digit(p) = x.c.kinds[i] else {
        return f64::INFINITY;
    };
    pts.clear();
    pts.push((p, x.palm(j) - x.st.markers[i].offset));
    let chain = x.c.hand.chain(d);
    let reach = |start: &DigitAngles| fit_digit(chain, pts, start, start, 1e-3, 12).1;
    reach(&x.f.digits[d.index()]).min(reach(&chain.rest()))
}

/// The tip of a digit with no marker identified (the whole digit out of view, its
/// prediction stale: on the real recording at 10 Hz a tip hidden for 1.6 s with its link
/// marker hidden too is predicted 45 mm off, beyond the identification's gate) takes the
/// free point nearest its prediction within [`REACQUIRE_GATE_MM`] that its chain reaches
/// (within [`LOST_TIP_REACH_MM`]) and that was not there in the last frame (no free point
/// of the last frame within [`ALREADY_THERE_MM`], in the world or in the hand frame): a
/// point new in this frame is a marker reappearing, one that was there a point of another
/// object (or a marker missed before, which its link marker finds again).
fn reacquire_lost_tips(
    x: &Ctx<'_>,
    point_of: &mut [Option<usize>],
    s: &mut VerifyScratch,
    events: &mut Vec<Event>,
) {
    let (c, f) = (x.c, x.f);
    s.taken.clear();
    s.taken.resize(f.points.len(), false);
    for j in point_of.iter().flatten() {
        s.taken[*j] = true;
    }
    for d in Digit::ALL {
        let di = d.index();
        let Some(tip) = c.tip[di] else { continue };
        if with_point(c, d, point_of) != WithPoint::None {
            continue;
        }
        let mut best: Option<(f64, usize)> = None;
        for j in 0..f.points.len() {
            let dist = (DVec3::from_array(f.points[j]) - f.predicted[tip]).length();
            if s.taken[j] || dist > REACQUIRE_GATE_MM || best.is_some_and(|(b, _)| b <= dist) {
                continue;
            }
            let p = DVec3::from_array(f.points[j]);
            let pp = c.hand.world_to_palm(f.wrist, p);
            let there = f.free_before.iter().any(|&q| {
                (q - p).length() < ALREADY_THERE_MM
                    || (c.hand.world_to_palm(&x.st.posture.wrist, q) - pp).length()
                        < ALREADY_THERE_MM
            });
            if !there && lone_reach(x, d, tip, j, &mut s.pts) < LOST_TIP_REACH_MM {
                best = Some((dist, j));
            }
        }
        if let Some((_, j)) = best {
            point_of[tip] = Some(j);
            s.taken[j] = true;
            events.push(Event::Reidentified { marker: tip });
        }
    }
}

/// Gives the points no marker took to hidden markers whose digit's chain they fit.
fn reacquire(
    x: &Ctx<'_>,
    point_of: &mut [Option<usize>],
    s: &mut VerifyScratch,
    events: &mut Vec<Event>,
) {
    let (c, f) = (x.c, x.f);
    s.taken.clear();
    s.taken.resize(f.points.len(), false);
    for j in point_of.iter().flatten() {
        s.taken[*j] = true;
    }
    for d in Digit::ALL {
        let di = d.index();
        if with_point(c, d, point_of) == WithPoint::None {
            continue;
        }
        for k in 0..c.digit_markers[di].len() {
            let i = c.digit_markers[di][k];
            if point_of[i].is_some() {
                continue;
            }
            let mut best: Option<(f64, usize)> = None;
            for j in 0..f.points.len() {
                if s.taken[j]
                    || (DVec3::from_array(f.points[j]) - f.predicted[i]).length()
                        > REACQUIRE_GATE_MM
                {
                    continue;
                }
                if let Some(r) = residual(x, d, Some((i, j)), point_of, &mut s.pts)
                    && r < CONSISTENT_MM
                    && best.is_none_or(|(b, _)| r < b)
                {
                    best = Some((r, j));
                }
            }
            if let Some((_, j)) = best {
                point_of[i] = Some(j);
                s.taken[j] = true;
                events.push(Event::Reidentified { marker: i });
            }
        }
    }
}
