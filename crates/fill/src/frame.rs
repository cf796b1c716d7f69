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
        let tracks: Vec<Vec<Option<DVec3>>> = samples
            .iter()
            .map(|f| palm.iter().map(|&i| f[i]).collect())
            .collect();
        let reference = tracks
            .iter()
            .find_map(|f| f.iter().copied().collect::<Option<Vec<DVec3>>>());
        let own: Vec<Option<WristPose>> = match (&reference, palm.len() >= 3) {
            (Some(r), true) => {
                let c = r.iter().sum::<DVec3>() / r.len() as f64;
                let model: Vec<DVec3> = r.iter().map(|p| *p - c).collect();
                tracks
                    .par_iter()
                    .map(|f| {
                        let (m, w): (Vec<DVec3>, Vec<DVec3>) = f
                            .iter()
                            .zip(&model)
                            .filter_map(|(p, m)| p.map(|w| (*m, w)))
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Four palm markers of a hand turning slowly about z, each with ±0.05 mm alternating
    /// noise of its own.
    fn palm(n: usize) -> (Vec<Vec<Option<DVec3>>>, Vec<DVec3>) {
        let body = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(60.0, 0.0, 0.0),
            DVec3::new(0.0, 50.0, 0.0),
            DVec3::new(40.0, 40.0, 10.0),
        ];
        let turn = |k: usize| {
            let a = 0.2 * (k as f64 * 0.01).sin();
            handpose_kinematics::glam::DQuat::from_rotation_z(a)
        };
        let tip = DVec3::new(150.0, 60.0, 0.0);
        let samples = (0..n)
            .map(|k| {
                body.iter()
                    .enumerate()
                    .map(|(i, b)| {
                        let s = if (k + i) % 2 == 0 { 0.05 } else { -0.05 };
                        Some(turn(k) * *b + DVec3::new(s, -s, s) * (i as f64 + 1.0) / 2.0)
                    })
                    .collect()
            })
            .collect();
        (samples, (0..n).map(|k| turn(k) * tip).collect())
    }

    #[test]
    fn a_point_fixed_in_the_hand_turns_with_the_palm_and_a_missing_marker_keeps_the_pose() {
        let (s, tip) = palm(400);
        let f = HandFrames::from_palm(&s, &[0, 1, 2, 3]);
        let worst = (0..400)
            .map(|k| (f.to_world(k, f.to_hand(0, tip[0])) - tip[k]).length())
            .fold(0.0, f64::max);
        // Within the palm markers' ±0.05 mm noise times the lever to the tip (160 mm out
        // from a 60 mm palm, the first frame's noise in the model points too).
        assert!(worst < 1.0, "{worst} mm");
        // A frame missing a palm marker still gets its pose from the other three.
        let mut t = s.clone();
        t[200][3] = None;
        let g = HandFrames::from_palm(&t, &[0, 1, 2, 3]);
        assert!((0..400).all(|k| g.own(k).is_some()));
        assert!((g.to_world(200, g.to_hand(0, tip[0])) - tip[200]).length() < 1.0);
    }
}
