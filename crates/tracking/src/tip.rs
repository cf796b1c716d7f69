//! The tip inverse kinematics of a digit with the branch chosen: near a straight digit the
//! dorsal marker offset gives two solutions, chosen between by
//! [`solve_branches`](handpose_kinematics::branches::solve_branches) (shared with the
//! calibration).

use handpose_kinematics::branches::{Branches, solve_branches};
use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{ChainPolys, DigitAngles, DigitChain, IkMode};

use crate::digit::marker;
use crate::error::TrackingError;
use handpose_kinematics::ChainPlace;

/// Where a digit's tip IK has two solutions (the kinematics' one criterion, built with its
/// shortcut once per chain).
pub(crate) type TwoSolutions = Branches;

/// Weight of the closeness to the prediction when choosing between the two IK branches of a
/// nearly straight digit, mm per radian.
const BRANCH_PRIOR_MM: f64 = 20.0;

/// The tip IK of a digit, with the branch chosen: near a straight digit the dorsal marker
/// offset gives two solutions (the tip distance first rises with the middle joint, then
/// falls); both are solved and the one that best fits the digit's seen link markers and
/// stays closest to the prediction `hint` is kept.
///
/// The other branch is only solved when it can win: its score is at least its prior term
/// on the abduction and the middle joint, `BRANCH_PRIOR_MM² · ((θ_abd − hint_abd)² +
/// (θ_mid − hint_mid)²)`, where its abduction is the first solution's (the target's
/// direction, or the hint's) and its middle angle lies on the other side of the turning
/// point (or it equals the first solution, which then is kept anyway).
pub(crate) fn solve_tip(
    chain: &DigitChain,
    two: &TwoSolutions,
    target: DVec3,
    mode: IkMode,
    polys: Option<&ChainPolys>,
    hint: &DigitAngles,
    pts: &[(ChainPlace, DVec3)],
) -> Result<DigitAngles, TrackingError> {
    let misfit = |a: &DigitAngles| {
        pts.iter()
            .filter(|(p, _)| !p.tip)
            .map(|(p, t)| (marker(chain, a, p) - *t).length_squared())
            .sum::<f64>()
    };
    let sol = solve_branches(
        chain,
        two,
        target,
        mode,
        polys,
        Some(hint),
        BRANCH_PRIOR_MM,
        misfit,
    )?;
    Ok(sol.angles)
}
