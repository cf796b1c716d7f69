//! The palm member ([`Method::PalmRigid`](crate::Method::PalmRigid)): a back-of-hand marker
//! carried through its gap by the other back-of-hand markers seen throughout, as a rigid
//! body. The hand frame is the palm markers' own fit, so where one of three is hidden there
//! is no hand frame, and every hand-frame method would hold the marker where the frame was
//! last seen.
//!
//! From each end of the gap, the marker's sample there is carried to each hidden frame by
//! the motion of the other palm markers between the two frames: with three or more of them,
//! their rigid (Kabsch) fit; with two, the least rotation taking the line between them at
//! the end to its direction in the frame, about their midpoint. The two carried positions
//! are blended linearly across the gap. With two markers the turn about their line is not
//! fixed by them, so the blend turns the carried position about that line from the start's
//! angle to the end's, linearly in time, rather than averaging two points on a circle.

use std::ops::Range;

use handpose_kinematics::fit_rigid;
use handpose_kinematics::glam::{DQuat, DVec3};

use super::Filler;

impl Filler<'_> {
    /// [`Method::PalmRigid`](crate::Method::PalmRigid)'s prediction of `marker` in
    /// `hidden`: `None` unless `marker` is a palm marker, two or more other palm markers are
    /// seen in every hidden frame, and the marker and those markers are seen at one end at
    /// least (the frame just before `hidden` or just after).
    pub(super) fn palm_rigid(&self, marker: usize, hidden: &Range<usize>) -> Option<Vec<DVec3>> {
        if !self.palm.contains(&marker) || hidden.is_empty() {
            return None;
        }
        let s = self.rows.samples();
        let others: Vec<usize> = self
            .palm
            .iter()
            .copied()
            .filter(|&p| p != marker && hidden.clone().all(|k| s[k][p].is_some()))
            .collect();
        if others.len() < 2 {
            return None;
        }
        let at = |k: usize| -> Option<(DVec3, Vec<DVec3>)> {
            let m = s.get(k)?[marker].filter(|_| self.seen(k, marker, hidden))?;
            let o: Option<Vec<DVec3>> = others.iter().map(|&p| s[k][p]).collect();
            Some((m, o?))
        };
        let before = hidden.start.checked_sub(1).and_then(|k| Some((k, at(k)?)));
        let after = at(hidden.end).map(|e| (hidden.end, e));
        if before.is_none() && after.is_none() {
            return None;
        }
        let span = (hidden.len() + 1) as f64;
        hidden
            .clone()
            .map(|k| {
                let now: Vec<DVec3> = others.iter().map(|&p| s[k][p]).collect::<Option<_>>()?;
                let carry = |(m, o): &(DVec3, Vec<DVec3>)| carried(*m, o, &now);
                Some(match (&before, &after) {
                    (Some((_, b)), Some((_, a))) => {
                        let w = (k + 1 - hidden.start) as f64 / span;
                        blend(carry(b)?, carry(a)?, w, &now)
                    }
                    (Some((_, e)), None) | (None, Some((_, e))) => carry(e)?,
                    (None, None) => return None,
                })
            })
            .collect()
    }
}

/// `marker`, seen with the other palm markers at `then`, carried to where their motion to
/// `now` takes it (see the module documentation); `None` for a degenerate configuration.
fn carried(marker: DVec3, then: &[DVec3], now: &[DVec3]) -> Option<DVec3> {
    if then.len() >= 3 {
        let c = then.iter().sum::<DVec3>() / then.len() as f64;
        let model: Vec<DVec3> = then.iter().map(|p| *p - c).collect();
        let pose = fit_rigid(&model, now, None).ok()?.pose;
        return Some(pose.to_world(marker - c));
    }
    let (d0, d1) = (axis(then)?, axis(now)?);
    let turn = DQuat::from_rotation_arc(d0, d1);
    Some(mid(now) + turn * (marker - mid(then)))
}

/// The two carried positions `from_start` and `from_end` blended at `w` (0 at the start, 1
/// at the end): linearly with three or more other markers; with two, turned about the line
/// between them (`now`) from one's angle to the other's, its distance from and place along
/// that line blended linearly.
fn blend(from_start: DVec3, from_end: DVec3, w: f64, now: &[DVec3]) -> DVec3 {
    let straight = from_start.lerp(from_end, w);
    let (Some(d), 2) = (axis(now), now.len()) else {
        return straight;
    };
    let c = mid(now);
    let (a, b) = (from_start - c, from_end - c);
    let (pa, pb) = (a - a.dot(d) * d, b - b.dot(d) * d);
    let (ra, rb) = (pa.length(), pb.length());
    if ra < 1e-9 || rb < 1e-9 {
        return straight;
    }
    let angle = d.dot(pa.cross(pb)).atan2(pa.dot(pb));
    let perp = DQuat::from_axis_angle(d, w * angle) * pa * ((1.0 - w) + w * rb / ra);
    c + (a.dot(d) * (1.0 - w) + b.dot(d) * w) * d + perp
}

/// The unit direction from the first of two markers to the second (`None` when they
/// coincide or there are not two).
fn axis(two: &[DVec3]) -> Option<DVec3> {
    match two {
        [a, b, ..] => (*b - *a).try_normalize(),
        _ => None,
    }
}

/// The midpoint of the first two markers.
fn mid(two: &[DVec3]) -> DVec3 {
    (two[0] + two[1]) * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FillParams;
    use crate::params::Method;

    /// A rigid palm of `palm` markers (the first three of a fixed shape, a fourth if asked)
    /// turning and moving, one digit marker beside it: every marker seen.
    fn rigid_hand(n: usize, palm: usize) -> Vec<Vec<Option<DVec3>>> {
        let shape = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(60.0, 5.0, 0.0),
            DVec3::new(10.0, 45.0, 3.0),
            DVec3::new(40.0, 40.0, -8.0),
        ];
        (0..n)
            .map(|k| {
                let t = k as f64 * 0.01;
                let q = DQuat::from_euler(
                    handpose_kinematics::glam::EulerRot::XYZ,
                    0.9 * (1.1 * t).sin(),
                    0.6 * (0.7 * t).cos(),
                    1.2 * t,
                );
                let o = DVec3::new(100.0 * t.sin(), 50.0 * t, 30.0 * (2.0 * t).cos());
                let mut f: Vec<Option<DVec3>> =
                    shape[..palm].iter().map(|p| Some(o + q * *p)).collect();
                f.push(Some(
                    o + q * DVec3::new(90.0, 20.0 + 10.0 * (3.0 * t).sin(), 0.0),
                ));
                f
            })
            .collect()
    }

    fn filler(s: &[Vec<Option<DVec3>>], palm: usize) -> Filler<'_> {
        let palm: Vec<usize> = (0..palm).collect();
        let params = FillParams {
            smooth_s: 0.0,
            ..FillParams::default()
        };
        Filler::new(s, 100.0, &palm, &[palm.len()], params)
    }

    fn hide(s: &mut [Vec<Option<DVec3>>], marker: usize, frames: Range<usize>) {
        for f in &mut s[frames] {
            f[marker] = None;
        }
    }

    fn farthest(
        truth: &[Vec<Option<DVec3>>],
        marker: usize,
        hidden: Range<usize>,
        p: &[DVec3],
    ) -> f64 {
        hidden
            .zip(p)
            .map(|(k, p)| (truth[k][marker].unwrap() - *p).length())
            .fold(0.0, f64::max)
    }

    #[test]
    fn a_rigid_palm_marker_is_carried_exactly_by_three_others() {
        let truth = rigid_hand(400, 4);
        let mut s = truth.clone();
        hide(&mut s, 1, 150..210);
        let f = filler(&s, 4);
        let p = f
            .predict(Method::PalmRigid, 1, 150..210, &[u128::MAX; 60])
            .unwrap();
        assert!(farthest(&truth, 1, 150..210, &p) < 1e-9);
    }

    /// Two markers leave the turn about their line free: the fill turns linearly between the
    /// ends' angles, so it is exact when the body turns about that line at a steady rate and
    /// meets both ends whatever it does.
    #[test]
    fn with_two_others_the_turn_about_their_line_goes_from_one_end_to_the_other() {
        let shape = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(60.0, 0.0, 0.0),
            DVec3::new(20.0, 40.0, 5.0),
        ];
        let truth: Vec<Vec<Option<DVec3>>> = (0..300)
            .map(|k| {
                let t = k as f64 * 0.01;
                // Moving, turning about the line at 0.8 rad/s.
                let q = DQuat::from_axis_angle(DVec3::X, 0.8 * t);
                let o = DVec3::new(40.0 * t, 10.0 * t.sin(), 0.0);
                let mut f: Vec<Option<DVec3>> = shape.iter().map(|p| Some(o + q * *p)).collect();
                f.push(Some(o + q * DVec3::new(90.0, 20.0, 0.0)));
                f
            })
            .collect();
        let mut s = truth.clone();
        hide(&mut s, 2, 100..160);
        let f = filler(&s, 3);
        let p = f
            .predict(Method::PalmRigid, 2, 100..160, &[u128::MAX; 60])
            .unwrap();
        assert!(
            farthest(&truth, 2, 100..160, &p) < 1e-9,
            "{}",
            farthest(&truth, 2, 100..160, &p)
        );
        // A rigid motion that turns unevenly about the line: still both ends met, the middle
        // within the turn's unevenness.
        let truth = rigid_hand(400, 3);
        let mut s = truth.clone();
        hide(&mut s, 2, 150..170);
        let f = filler(&s, 3);
        let p = f
            .predict(Method::PalmRigid, 2, 150..170, &[u128::MAX; 20])
            .unwrap();
        assert!(
            farthest(&truth, 2, 150..170, &p) < 0.5,
            "{}",
            farthest(&truth, 2, 150..170, &p)
        );
    }

    #[test]
    fn nothing_for_a_digit_marker_too_few_palm_markers_or_no_seen_end() {
        let truth = rigid_hand(300, 3);
        let mut s = truth.clone();
        hide(&mut s, 3, 100..120);
        let f = filler(&s, 3);
        assert!(
            f.predict(Method::PalmRigid, 3, 100..120, &[u128::MAX; 20])
                .is_none()
        );
        // Two palm markers hidden at once: one left.
        let mut s = truth.clone();
        hide(&mut s, 0, 100..120);
        hide(&mut s, 1, 110..130);
        let f = filler(&s, 3);
        assert!(
            f.predict(Method::PalmRigid, 0, 100..120, &[u128::MAX; 20])
                .is_none()
        );
        // The marker unseen before and after (the whole file).
        let mut s = truth.clone();
        hide(&mut s, 1, 0..300);
        let f = filler(&s, 3);
        assert!(
            f.predict(Method::PalmRigid, 1, 0..300, &[u128::MAX; 300])
                .is_none()
        );
    }

    /// With one of three palm markers hidden the hand frame is the last one made, so the
    /// hand-frame PCHIP would hold the marker there: it does not fill it. With four, the
    /// other three still fit the frame, and it does.
    #[test]
    fn the_hand_frame_pchip_leaves_a_palm_marker_whose_frame_is_lost() {
        for (palm, fills) in [(3, false), (4, true)] {
            let mut s = rigid_hand(300, palm);
            hide(&mut s, 1, 100..130);
            let f = filler(&s, palm);
            let p = f.predict(Method::Pchip, 1, 100..130, &[u128::MAX; 30]);
            assert_eq!(p.is_some(), fills, "{palm} palm markers");
        }
    }

    #[test]
    fn a_gap_at_the_file_start_is_carried_from_its_one_side() {
        let truth = rigid_hand(300, 4);
        let mut s = truth.clone();
        hide(&mut s, 2, 0..40);
        let f = filler(&s, 4);
        let p = f
            .predict(Method::PalmRigid, 2, 0..40, &[u128::MAX; 40])
            .unwrap();
        assert!(farthest(&truth, 2, 0..40, &p) < 1e-9);
    }
}
