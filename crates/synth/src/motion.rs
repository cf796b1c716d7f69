//! The motions: the 27 DOF as smooth functions of continuous time.
//!
//! Every motion is built from a few key poses per digit (open hand, fist, spread, adducted,
//! the model's rest posture), each clamped into the chain's joint limits less a margin of
//! [`LIMIT_MARGIN_DEG`], and blended with weights in `[0, 1]` that are raised cosines of
//! time. A convex combination of poses inside the (box-shaped) limits stays inside them,
//! so every posture of every motion respects the limits whatever the model. The last joint
//! of each digit is coupled ([`DigitAngles::coupled`]); the thumb's MCP abduction is 0.
//!
//! The wrist moves about `wrist_start` by sums of sines shifted so that the pose at `t = 0`
//! is exactly `wrist_start`: translation in world axes, rotation about the palm axes.

use std::f64::consts::TAU;

use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::{DigitAngles, DigitChain, Hand, Posture, WristPose};

use crate::rng::{Stream, stream, uniform};

/// Every posture keeps this far (degrees) inside the chain's joint limits.
pub const LIMIT_MARGIN_DEG: f64 = 2.0;

/// A motion pattern of [`motion_posture`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motion {
    /// Open hand → fist → open, repeated (period [`MotionVariation::period_s`], about
    /// 2.5 s), every digit with a small phase offset, the PIP lagging the MCP slightly;
    /// wrist translation up to ±30 mm and rotation up to ±20° per axis. A calibration sequence.
    Grasp,
    /// One digit at a time flexes from the rest posture to the fist and back (thumb first);
    /// the others rest. The wrist drifts slightly (±5 mm, ±3°).
    Fingers,
    /// Spreading and closing the digits (abduction) with relaxed flexion; slight wrist drift.
    Abduction,
    /// Wrist translation (±50 mm) and rotation (±30° per axis) with the hand at rest.
    Wrist,
    /// A blend of all four, with slowly changing weights.
    Mixed,
}

impl Motion {
    /// All motions.
    pub const ALL: [Motion; 5] = [
        Motion::Grasp,
        Motion::Fingers,
        Motion::Abduction,
        Motion::Wrist,
        Motion::Mixed,
    ];

    /// Lower-case name as the CLI spells it (`grasp`, `fingers`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Motion::Grasp => "grasp",
            Motion::Fingers => "fingers",
            Motion::Abduction => "abduction",
            Motion::Wrist => "wrist",
            Motion::Mixed => "mixed",
        }
    }

    /// The motion with this lower-case name.
    pub fn from_name(name: &str) -> Option<Motion> {
        Motion::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// Per-subject variation of a motion: period, amplitudes and phases.
///
/// Fields outside their documented ranges (or NaN) are clamped (or replaced by the
/// default) when used, so any value gives postures inside the joint limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionVariation {
    /// Period of the grasp cycle, s, in [0.5, 20] (default 2.5). The other motions'
    /// periods are proportional to it.
    pub period_s: f64,
    /// Per digit ([`handpose_kinematics::Digit::ALL`] order): fraction in [0, 1] of the
    /// key poses' flexion and abduction range the digit uses.
    pub amplitude: [f64; 5],
    /// Per digit: delay of the digit's cycle, s (finite).
    pub phase_s: [f64; 5],
    /// Delay of the middle joint (PIP / thumb MCP) behind the base joint in a grasp, s, in [0, 0.5].
    pub pip_lag_s: f64,
    /// Fraction in [0, 1] of the wrist motion's amplitude.
    pub wrist_amplitude: f64,
    /// Phases of the three translation and three rotation sines of the wrist, radians (finite).
    pub wrist_phase: [f64; 6],
}

impl Default for MotionVariation {
    fn default() -> Self {
        MotionVariation {
            period_s: 2.5,
            amplitude: [0.95; 5],
            phase_s: [0.1, 0.0, 0.05, 0.1, 0.15],
            pip_lag_s: 0.05,
            wrist_amplitude: 1.0,
            wrist_phase: [0.0, 1.0, 2.0, 3.0, 4.0, 5.0],
        }
    }
}

impl MotionVariation {
    /// A seeded variation: period in [2.2, 2.8] s, amplitudes in [0.85, 1], digit delays in
    /// [0, 0.2] s, PIP lag in [0.02, 0.1] s, wrist amplitude in [0.7, 1], wrist phases in [0, 2π).
    pub fn from_seed(seed: u64) -> MotionVariation {
        let mut r = stream(seed, Stream::Variation);
        let period_s = uniform(&mut r, 2.2, 2.8);
        let amplitude = std::array::from_fn(|_| uniform(&mut r, 0.85, 1.0));
        let phase_s = std::array::from_fn(|_| uniform(&mut r, 0.0, 0.2));
        let pip_lag_s = uniform(&mut r, 0.02, 0.1);
        let wrist_amplitude = uniform(&mut r, 0.7, 1.0);
        let wrist_phase = std::array::from_fn(|_| uniform(&mut r, 0.0, TAU));
        MotionVariation {
            period_s,
            amplitude,
            phase_s,
            pip_lag_s,
            wrist_amplitude,
            wrist_phase,
        }
    }

    /// The variation with every field in its range (NaN → the default's value).
    fn sanitized(&self) -> MotionVariation {
        let d = MotionVariation::default();
        let fix = |v: f64, lo: f64, hi: f64, dflt: f64| {
            if v.is_nan() { dflt } else { v.clamp(lo, hi) }
        };
        let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
        MotionVariation {
            period_s: fix(self.period_s, 0.5, 20.0, d.period_s),
            amplitude: std::array::from_fn(|i| fix(self.amplitude[i], 0.0, 1.0, d.amplitude[i])),
            phase_s: std::array::from_fn(|i| finite(self.phase_s[i])),
            pip_lag_s: fix(self.pip_lag_s, 0.0, 0.5, d.pip_lag_s),
            wrist_amplitude: fix(self.wrist_amplitude, 0.0, 1.0, d.wrist_amplitude),
            wrist_phase: std::array::from_fn(|i| finite(self.wrist_phase[i])),
        }
    }
}

/// Key poses in degrees per digit (thumb, index, middle, ring, little):
/// `[abduction, base flexion, middle flexion]`. Positive abduction is toward the thumb side
/// for a finger (the model's convention; mirrored hands share it).
const OPEN_DEG: [[f64; 3]; 5] = [
    [30.0, 0.0, 5.0],
    [8.0, 3.0, 5.0],
    [2.0, 3.0, 5.0],
    [-5.0, 3.0, 5.0],
    [-10.0, 3.0, 5.0],
];
const FIST_DEG: [[f64; 3]; 5] = [
    [5.0, 40.0, 50.0],
    [0.0, 75.0, 100.0],
    [0.0, 80.0, 100.0],
    [0.0, 85.0, 100.0],
    [0.0, 85.0, 95.0],
];
const SPREAD_DEG: [[f64; 3]; 5] = [
    [38.0, 5.0, 5.0],
    [16.0, 5.0, 8.0],
    [3.0, 5.0, 8.0],
    [-12.0, 5.0, 8.0],
    [-17.0, 5.0, 8.0],
];
const ADDUCTED_DEG: [[f64; 3]; 5] = [
    [0.0, 10.0, 10.0],
    [-3.0, 8.0, 10.0],
    [0.0, 8.0, 10.0],
    [3.0, 8.0, 10.0],
    [4.0, 8.0, 10.0],
];

type Angles = [f64; 3];

/// The limits of a chain less the margin, as (lo, hi) per angle (a single point when the
/// range is narrower than twice the margin).
fn safe_box(chain: &DigitChain) -> [(f64, f64); 3] {
    let m = LIMIT_MARGIN_DEG.to_radians();
    let l = chain.limits();
    [l.abd, l.base, l.mid].map(|r| {
        let (lo, hi) = (r.min, r.max);
        if hi - lo > 2.0 * m {
            (lo + m, hi - m)
        } else {
            let c = 0.5 * (lo + hi);
            (c, c)
        }
    })
}

fn clamp_into(v: Angles, b: &[(f64, f64); 3]) -> Angles {
    std::array::from_fn(|i| v[i].clamp(b[i].0, b[i].1))
}

fn deg(v: Angles) -> Angles {
    v.map(f64::to_radians)
}

/// `a + w (b − a)` per angle, `w` in [0, 1] per angle.
fn lerp(a: Angles, b: Angles, w: Angles) -> Angles {
    std::array::from_fn(|i| a[i] + w[i] * (b[i] - a[i]))
}

/// The raised cosine `(1 − cos 2πx) / 2`: 0 at integers, 1 at half-integers, smooth.
fn cyc(x: f64) -> f64 {
    0.5 - 0.5 * (TAU * x).cos()
}

/// Digit angles and the wrist's offset from its start (world translation, palm-axis rotation vector).
#[derive(Debug, Clone, Copy)]
struct Pose {
    digits: [Angles; 5],
    translation: DVec3,
    rotation: DVec3,
}

/// The key poses of one hand, clamped into its limits.
struct Keys {
    open: [Angles; 5],
    fist: [Angles; 5],
    spread: [Angles; 5],
    adducted: [Angles; 5],
    rest: [Angles; 5],
}

impl Keys {
    fn new(hand: &Hand) -> Keys {
        let boxes: [[(f64, f64); 3]; 5] =
            std::array::from_fn(|i| safe_box(hand.chain(handpose_kinematics::Digit::ALL[i])));
        let key = |k: &[[f64; 3]; 5]| -> [Angles; 5] {
            std::array::from_fn(|i| clamp_into(deg(k[i]), &boxes[i]))
        };
        let rest = std::array::from_fn(|i| {
            let r = hand.chain(handpose_kinematics::Digit::ALL[i]).rest();
            clamp_into([r.abd, r.flex[0], r.flex[1]], &boxes[i])
        });
        Keys {
            open: key(&OPEN_DEG),
            fist: key(&FIST_DEG),
            spread: key(&SPREAD_DEG),
            adducted: key(&ADDUCTED_DEG),
            rest,
        }
    }
}

/// Periods of the wrist's translation and rotation sines, in grasp periods.
const WRIST_PERIODS: [f64; 6] = [2.44, 2.92, 3.56, 2.12, 2.68, 3.16];

/// Wrist offsets with amplitude `mm` (translation) and `deg` (rotation) per axis, zero at t = 0.
fn wrist_wave(t: f64, v: &MotionVariation, mm: f64, deg: f64) -> (DVec3, DVec3) {
    let s = |i: usize| {
        let ph = v.wrist_phase[i];
        // (sin(ωt + φ) − sin φ) / 2 lies in [−1, 1] and is 0 at t = 0.
        0.5 * ((TAU * t / (WRIST_PERIODS[i] * v.period_s) + ph).sin() - ph.sin())
    };
    let a = v.wrist_amplitude;
    let tr = DVec3::new(s(0), s(1), s(2)) * (mm * a);
    let rot = DVec3::new(s(3), s(4), s(5)) * (deg.to_radians() * a);
    (tr, rot)
}

/// The pose of `digits` with the wrist offset `(translation, rotation)` of [`wrist_wave`].
fn posed(digits: [Angles; 5], (translation, rotation): (DVec3, DVec3)) -> Pose {
    Pose {
        digits,
        translation,
        rotation,
    }
}

fn grasp(k: &Keys, t: f64, v: &MotionVariation) -> Pose {
    let digits = std::array::from_fn(|i| {
        let wb = v.amplitude[i] * cyc((t - v.phase_s[i]) / v.period_s);
        let wm = v.amplitude[i] * cyc((t - v.phase_s[i] - v.pip_lag_s) / v.period_s);
        lerp(k.open[i], k.fist[i], [wb, wb, wm])
    });
    posed(digits, wrist_wave(t, v, 30.0, 20.0))
}

fn fingers(k: &Keys, t: f64, v: &MotionVariation) -> Pose {
    let slot_s = 0.8 * v.period_s;
    let x = t / slot_s;
    let active = x.floor().rem_euclid(5.0) as usize;
    let w = cyc(x - x.floor());
    let digits = std::array::from_fn(|i| {
        let wi = if i == active { v.amplitude[i] * w } else { 0.0 };
        lerp(k.rest[i], k.fist[i], [wi; 3])
    });
    posed(digits, wrist_wave(t, v, 5.0, 3.0))
}

fn abduction(k: &Keys, t: f64, v: &MotionVariation) -> Pose {
    let digits = std::array::from_fn(|i| {
        let w = v.amplitude[i] * cyc((t - v.phase_s[i]) / (0.8 * v.period_s));
        lerp(k.adducted[i], k.spread[i], [w; 3])
    });
    posed(digits, wrist_wave(t, v, 5.0, 3.0))
}

fn wrist(k: &Keys, t: f64, v: &MotionVariation) -> Pose {
    posed(k.rest, wrist_wave(t, v, 50.0, 30.0))
}

/// Periods of the blend weights of [`Motion::Mixed`], in grasp periods.
const MIX_PERIODS: [f64; 4] = [3.2, 3.6, 4.4, 5.2];

fn mixed(k: &Keys, t: f64, v: &MotionVariation) -> Pose {
    let parts = [
        grasp(k, t, v),
        fingers(k, t, v),
        abduction(k, t, v),
        wrist(k, t, v),
    ];
    // Weights in [0.05, 1.05], grasp first at t = 0; normalised to a convex combination.
    let w: [f64; 4] = std::array::from_fn(|j| {
        0.05 + cyc(t / (MIX_PERIODS[j] * v.period_s) + 0.5 - 0.25 * j as f64).powi(2)
    });
    let total: f64 = w.iter().sum();
    let mut out = Pose {
        digits: [[0.0; 3]; 5],
        translation: DVec3::ZERO,
        rotation: DVec3::ZERO,
    };
    for (p, wj) in parts.iter().zip(w) {
        let f = wj / total;
        for i in 0..5 {
            for a in 0..3 {
                out.digits[i][a] += f * p.digits[i][a];
            }
        }
        out.translation += p.translation * f;
        out.rotation += p.rotation * f;
    }
    // Round-off must not push an angle past a key pose's bound.
    for i in 0..5 {
        for a in 0..3 {
            let (lo, hi) = parts
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                    (lo.min(p.digits[i][a]), hi.max(p.digits[i][a]))
                });
            out.digits[i][a] = out.digits[i][a].clamp(lo, hi);
        }
    }
    out
}

/// The posture of a motion at time `t_s` (seconds from the start; a non-finite time counts
/// as 0), for a subject's compiled hand, starting from `wrist_start` (the wrist pose at
/// `t = 0`) with a subject's `variation`.
///
/// Defined in continuous time: sampling it at any rate gives the same posture at the same
/// time. Every digit stays [`LIMIT_MARGIN_DEG`] inside its joint limits, with the last
/// joint coupled and the thumb's MCP abduction 0.
pub fn motion_posture(
    hand: &Hand,
    motion: Motion,
    t_s: f64,
    wrist_start: &WristPose,
    variation: &MotionVariation,
) -> Posture {
    let t = if t_s.is_finite() { t_s } else { 0.0 };
    let v = variation.sanitized();
    let keys = Keys::new(hand);
    let pose = match motion {
        Motion::Grasp => grasp(&keys, t, &v),
        Motion::Fingers => fingers(&keys, t, &v),
        Motion::Abduction => abduction(&keys, t, &v),
        Motion::Wrist => wrist(&keys, t, &v),
        Motion::Mixed => mixed(&keys, t, &v),
    };
    let wrist = WristPose {
        translation: wrist_start.translation + pose.translation,
        rotation: (wrist_start.rotation * DQuat::from_scaled_axis(pose.rotation)).normalize(),
    };
    let digits = std::array::from_fn(|i| {
        let [abd, base, mid] = pose.digits[i];
        let coupling = hand.chain(handpose_kinematics::Digit::ALL[i]).coupling();
        DigitAngles::coupled(abd, base, mid, coupling)
    });
    Posture { wrist, digits }
}

#[cfg(test)]
mod tests {
    use super::*;
    use handpose_kinematics::Side;

    #[test]
    fn names_round_trip() {
        for m in Motion::ALL {
            assert_eq!(Motion::from_name(m.name()), Some(m));
        }
        assert_eq!(Motion::from_name("jump"), None);
    }

    #[test]
    fn every_motion_starts_at_the_wrist_start() {
        let hand = Hand::average(Side::Right);
        let start = WristPose::from_rotation_vector(
            DVec3::new(10.0, -20.0, 400.0),
            DVec3::new(0.1, 0.2, 0.3),
        );
        let v = MotionVariation::from_seed(3);
        for m in Motion::ALL {
            let p = motion_posture(&hand, m, 0.0, &start, &v);
            assert!((p.wrist.translation - start.translation).length() < 1e-9);
            assert!(p.wrist.rotation.angle_between(start.rotation) < 1e-9);
        }
    }

    #[test]
    fn absurd_variation_and_time_stay_inside_the_limits() {
        let hand = Hand::average(Side::Left);
        let v = MotionVariation {
            period_s: f64::NAN,
            amplitude: [7.0, -3.0, f64::INFINITY, f64::NAN, 1.0],
            phase_s: [f64::NAN; 5],
            pip_lag_s: 1e9,
            wrist_amplitude: f64::NEG_INFINITY,
            wrist_phase: [f64::INFINITY; 6],
        };
        for m in Motion::ALL {
            for t in [f64::NAN, -5.0, 0.0, 1.3, 1e6] {
                let p = motion_posture(&hand, m, t, &WristPose::default(), &v);
                for d in handpose_kinematics::Digit::ALL {
                    assert!(hand.chain(d).within_limits(p.digit(d)), "{m:?} {t} {d:?}");
                }
                assert!(p.wrist.translation.is_finite() && p.wrist.rotation.is_finite());
            }
        }
    }
}
