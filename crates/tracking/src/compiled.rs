//! The compiled model: everything the tracker derives once from the hand model, the marker
//! set and the checked configuration, and never changes while tracking.

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{
    ChainPlace, Digit, DigitAngles, Hand, HandModel, MarkerPlace, MarkerSet, WristPose,
};

use crate::config::TrackerConfig;
use crate::digit::marker;
use crate::error::TrackingError;
use crate::tip::TwoSolutions;

/// Where a marker of the set sits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Kind {
    /// Palm marker at a right-hand palm-frame position.
    Palm(DVec3),
    /// A digit marker.
    Digit(ChainPlace),
}

/// The immutable setup of a tracker (read by every stage, written by none).
#[derive(Debug, Clone)]
pub(crate) struct Compiled {
    pub(crate) hand: Hand,
    pub(crate) set: MarkerSet,
    /// The checked configuration.
    pub(crate) config: TrackerConfig,
    /// Per marker of the set.
    pub(crate) kinds: Vec<Kind>,
    /// The palm markers, in set order.
    pub(crate) palm: Vec<usize>,
    /// Per digit: its markers, in set order.
    pub(crate) digit_markers: [Vec<usize>; 5],
    /// Where each of `digit_markers` sits on its digit.
    pub(crate) digit_points: [Vec<ChainPlace>; 5],
    /// Per digit: its tip marker.
    pub(crate) tip: [Option<usize>; 5],
    /// Per digit: the sum of its link lengths, mm.
    pub(crate) digit_length: [f64; 5],
    /// Per digit: the two-solution range of a nearly straight digit.
    pub(crate) two_solutions: [TwoSolutions; 5],
    /// Plane normal of the two-marker closed form (side's palm frame), when applicable.
    pub(crate) plane_normal: Option<DVec3>,
    /// Per marker: how far from the palm origin it can be, mm ([`crate::glitch`]).
    pub(crate) reach: Vec<f64>,
    /// Per marker: its lever on its digit, the scale of its jump floor ([`crate::jump::lever`]).
    pub(crate) lever: Vec<f64>,
}

impl Compiled {
    /// Checks the marker set and compiles them with the model.
    pub(crate) fn new(
        model: HandModel,
        markerset: MarkerSet,
        config: TrackerConfig,
    ) -> Result<Compiled, TrackingError> {
        markerset.validate()?;
        Compiled::with_hand(Hand::new(model)?, markerset, config)
    }

    /// [`Compiled::new`] with the hand already compiled (the same model's `Hand`).
    pub(crate) fn with_hand(
        hand: Hand,
        markerset: MarkerSet,
        config: TrackerConfig,
    ) -> Result<Compiled, TrackingError> {
        markerset.validate()?;
        let palm = markerset.palm_markers();
        if palm.len() < 2 {
            return Err(TrackingError::MarkerSet {
                set: markerset.name.clone(),
                why: format!(
                    "needs at least two palm markers to fit the wrist, has {}",
                    palm.len()
                ),
            });
        }
        let mut kinds = Vec::with_capacity(markerset.markers.len());
        let mut digit_markers: [Vec<usize>; 5] = Default::default();
        let mut digit_points: [Vec<ChainPlace>; 5] = Default::default();
        let mut tip = [None; 5];
        for (i, m) in markerset.markers.iter().enumerate() {
            let k = match hand.place(&m.attach) {
                MarkerPlace::Palm(p) => Kind::Palm(p),
                MarkerPlace::Chain(p) => {
                    if p.tip {
                        tip[p.digit.index()] = Some(i);
                    }
                    Kind::Digit(p)
                }
            };
            if let Kind::Digit(p) = k {
                digit_markers[p.digit.index()].push(i);
                digit_points[p.digit.index()].push(p);
            }
            kinds.push(k);
        }
        let digit_length = std::array::from_fn(|i| hand.chain(Digit::ALL[i]).links().iter().sum());
        let two_solutions =
            std::array::from_fn(|i| TwoSolutions::with_shortcut(hand.chain(Digit::ALL[i])));
        let plane_normal = two_marker_plane(&hand, &kinds, &palm);
        let mut compiled = Compiled {
            hand,
            set: markerset,
            config,
            kinds,
            palm,
            digit_markers,
            digit_points,
            tip,
            digit_length,
            two_solutions,
            plane_normal,
            reach: Vec::new(),
            lever: Vec::new(),
        };
        compiled.reach = (0..compiled.len())
            .map(|i| crate::glitch::reach(&compiled, i))
            .collect();
        compiled.lever = (0..compiled.len())
            .map(|i| crate::jump::lever(&compiled, i))
            .collect();
        Ok(compiled)
    }

    /// Number of markers in the set.
    #[inline]
    pub(crate) fn len(&self) -> usize {
        self.kinds.len()
    }

    /// A marker in the right-hand palm frame for digit angles, without offset.
    #[inline]
    pub(crate) fn model_palm(&self, k: Kind, digits: &[DigitAngles; 5]) -> DVec3 {
        match k {
            Kind::Palm(p) => p,
            Kind::Digit(p) => marker(self.hand.chain(p.digit), &digits[p.digit.index()], &p),
        }
    }

    /// A marker's predicted world position: the model at `digits` plus its `offset`.
    #[inline]
    pub(crate) fn predicted_world(
        &self,
        i: usize,
        wrist: &WristPose,
        digits: &[DigitAngles; 5],
        offset: DVec3,
    ) -> DVec3 {
        self.hand
            .palm_to_world(wrist, self.model_palm(self.kinds[i], digits) + offset)
    }

    /// The seen palm markers, in set order: their side's palm-frame model positions into
    /// `model` and their world positions (`seen(i)`) into `world`.
    pub(crate) fn palm_pairs(
        &self,
        seen: impl Fn(usize) -> Option<DVec3>,
        model: &mut Vec<DVec3>,
        world: &mut Vec<DVec3>,
    ) {
        let side = self.hand.side();
        model.clear();
        world.clear();
        for &i in &self.palm {
            if let (Kind::Palm(p), Some(w)) = (self.kinds[i], seen(i)) {
                model.push(side.mirror(p));
                world.push(w);
            }
        }
    }
}

/// The normal of the plane of the two-marker closed form, in the side's palm frame: the
/// middle finger's flexion plane at zero abduction, when it contains the first two palm
/// markers (within 1 mm), as in the paper's 7-marker set.
fn two_marker_plane(hand: &Hand, kinds: &[Kind], palm: &[usize]) -> Option<DVec3> {
    let c = hand.chain(Digit::Middle);
    let zero = DigitAngles::default();
    let u0 = (c.link_point(&zero, 0, 1.0, 0.0) - c.base()).normalize();
    let n = (c.link_point(&zero, 0, 0.0, 1.0) - c.base()).normalize();
    let w0 = n.cross(u0).normalize();
    let mut k = palm.iter().filter_map(|&i| match kinds[i] {
        Kind::Palm(p) => Some(p),
        _ => None,
    });
    let (a, b) = (k.next()?, k.next()?);
    let ok = |p: DVec3| (p - c.base()).dot(w0).abs() < 1.0;
    (palm.len() == 2 && ok(a) && ok(b) && w0.is_finite()).then(|| hand.side().mirror(w0))
}
