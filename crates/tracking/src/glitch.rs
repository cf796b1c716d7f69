//! Glitches in labeled frames (issue #14): a sample that no posture of the hand can put
//! where it is, given the frame's other samples. Every marker lies within a reach of the
//! palm origin — a palm marker at its place, a digit marker within the digit's base
//! distance plus its links and tip offset — plus [`GLITCH_MARGIN_MM`]; two markers
//! farther apart than the sum of their reaches cannot both be right. A sample in such an
//! impossible pair with more than half of the frame's other samples (and at least two
//! others to judge by) is rejected: the marker is treated as not seen, and the frame
//! reports [`Event::Rejected`](crate::Event::Rejected). A sample 1 m from the hand is
//! rejected; one 50 mm off is not (it is fitted and shows as
//! [`Event::Suspect`](crate::Event::Suspect) when it is a tip).

use handpose_kinematics::ChainPlace;
use handpose_kinematics::glam::DVec3;

use crate::compiled::{Compiled, Kind};

/// Slack (mm) added to each marker's reach from the palm origin (marker offsets, soft
/// tissue, a calibration a little off).
pub const GLITCH_MARGIN_MM: f64 = 50.0;

/// How far from the palm origin marker `i` can be (mm), with the margin (compiled once per
/// marker: [`Compiled::reach`]).
pub(crate) fn reach(c: &Compiled, i: usize) -> f64 {
    let r = match c.kinds[i] {
        Kind::Palm(p) => p.length(),
        Kind::Digit(ChainPlace { digit: d, .. }) => {
            let ch = c.hand.chain(d);
            let (along, dorsal) = ch.tip_offset();
            ch.base().length() + c.digit_length[d.index()] + along.abs() + dorsal.abs()
        }
    };
    r + GLITCH_MARGIN_MM
}

/// Removes the glitches from `obs` (see the module docs) and appends their markers to
/// `rejected`, in set order.
///
/// First a sufficient test that no pair is impossible: every sample within its reach of
/// the first one (less a margin for round-off), so that by the triangle inequality any two
/// are within the sum of their reaches — one distance per sample instead of one per pair.
pub(crate) fn reject_glitches(c: &Compiled, obs: &mut [Option<DVec3>], rejected: &mut Vec<usize>) {
    let seen = || {
        obs.iter()
            .zip(&c.reach)
            .enumerate()
            .filter_map(|(i, (o, &r))| o.map(|p| (i, p, r)))
    };
    let others = seen().count().saturating_sub(1);
    if others < 2 {
        return;
    }
    let Some((_, p0, _)) = seen().next() else {
        return;
    };
    let scale0 = p0.abs().max_element();
    let possible = seen().all(|(_, p, r)| {
        let margin = 1e-6 + 1e-9 * scale0.max(p.abs().max_element());
        (p - p0).length() + margin <= r
    });
    if possible {
        return;
    }
    let start = rejected.len();
    for (i, p, r) in seen() {
        let conflicts = seen()
            .filter(|&(j, q, s)| j != i && (p - q).length() > r + s)
            .count();
        if 2 * conflicts > others {
            rejected.push(i);
        }
    }
    for &i in &rejected[start..] {
        obs[i] = None;
    }
}
