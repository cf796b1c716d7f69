//! The back-of-hand frame of every frame: the rigid fit (Kabsch) of the palm markers to
//! their positions in a reference frame.

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{WristPose, fit_rigid};
use rayon::prelude::*;

/// Per frame, the pose of the back-of-hand frame, and for each frame the causal choice (the
/// latest frame at or before it that has one).
#[derive(Debug, Clone, PartialEq)]
pub struct HandFrames {
    own: Vec<Option<WristPose>>,
    causal: Vec<WristPose>,
    /// Whether there is a hand frame at all (three or more palm markers seen together);
    /// without one every pose is the identity and "hand frame" means the world.
    pub available: bool,
}

impl HandFrames {
    /// The frames of `samples[frame][marker]` from the markers `palm`: the model points are
    /// the palm markers in the first frame where all of them are seen (relative to their
    /// centroid); a frame with three or more of them seen gets the Kabsch fit (the frames
    /// in parallel, each on its own).
    pub fn from_palm(samples: &[Vec<Option<DVec3>>], palm: &[usize]) -> HandFrames {
        let reference = samples
            .iter()
            .find_map(|f| palm.iter().map(|&i| f[i]).collect::<Option<Vec<DVec3>>>());
        let own: Vec<Option<WristPose>> = match (&reference, palm.len() >= 3) {
            (Some(r), true) => {
                let c = r.iter().sum::<DVec3>() / r.len() as f64;
                let model: Vec<DVec3> = r.iter().map(|p| *p - c).collect();
                samples
                    .par_iter()
                    .map(|f| {
                        let (m, w): (Vec<DVec3>, Vec<DVec3>) = palm
                            .iter()
                            .zip(&model)
                            .filter_map(|(&i, m)| f[i].map(|w| (*m, w)))
                            .unzip();
                        (m.len() >= 3)
                            .then(|| fit_rigid(&m, &w, None).ok().map(|r| r.pose))
                            .flatten()
                    })
                    .collect()
            }
            _ => vec![None; samples.len()],
        };
        let available = own.iter().any(Option::is_some);
        let first = own.iter().flatten().next().copied().unwrap_or_default();
        let mut last = first;
        let causal = own
            .iter()
            .map(|p| {
                if let Some(p) = p {
                    last = *p;
                }
                last
            })
            .collect();
        HandFrames {
            own,
            causal,
            available,
        }
    }

    /// The frame's own pose, if its palm markers gave one.
    pub fn own(&self, frame: usize) -> Option<WristPose> {
        self.own[frame]
    }

    /// The pose of the latest frame at or before `frame` that has one (the first that has
    /// one, before it; the identity when no frame has one).
    pub fn causal(&self, frame: usize) -> WristPose {
        self.causal[frame]
    }

    /// `world` in the hand frame of `frame` (causal pose).
    pub fn to_hand(&self, frame: usize, world: DVec3) -> DVec3 {
        self.causal[frame].to_palm(world)
    }

    /// `hand` (hand-frame coordinates) in the world at `frame` (causal pose).
    pub fn to_world(&self, frame: usize, hand: DVec3) -> DVec3 {
        self.causal[frame].to_world(hand)
    }
}
