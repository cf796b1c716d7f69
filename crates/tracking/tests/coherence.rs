//! Path coherence (paper eq. 6): degenerate cases and invariances.

use approx::assert_relative_eq;
use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_tracking::{CoherenceWeights, path_coherence};

const DIRECTION_ONLY: CoherenceWeights = CoherenceWeights {
    direction: 1.0,
    speed: 0.0,
};
const SPEED_ONLY: CoherenceWeights = CoherenceWeights {
    direction: 0.0,
    speed: 1.0,
};
use proptest::prelude::*;

const W: CoherenceWeights = CoherenceWeights::SETHI_JAIN;

fn v(a: [f64; 3]) -> DVec3 {
    DVec3::from_array(a)
}

#[test]
fn degenerate_cases() {
    let p = [10.0, -3.0, 400.0];
    let q = [11.0, -3.0, 400.0];
    // at rest: coherent
    assert_eq!(path_coherence(p, p, p, W), 0.0);
    // starting or stopping: direction uninformative (1), speed change maximal (1)
    assert_relative_eq!(path_coherence(p, p, q, W), W.sum());
    assert_relative_eq!(path_coherence(p, q, q, W), W.sum());
    assert_relative_eq!(path_coherence(p, p, q, DIRECTION_ONLY), 1.0);
    assert_relative_eq!(path_coherence(p, p, q, SPEED_ONLY), 1.0);
    // non-finite input
    assert!(path_coherence(p, q, [f64::INFINITY, 0.0, 0.0], W).is_nan());
}

#[test]
fn right_angle_and_reversal() {
    let a = [0.0, 0.0, 0.0];
    let b = [1.0, 0.0, 0.0];
    assert_relative_eq!(path_coherence(a, b, [1.0, 1.0, 0.0], DIRECTION_ONLY), 1.0);
    assert_relative_eq!(path_coherence(a, b, a, DIRECTION_ONLY), 2.0);
    assert_relative_eq!(path_coherence(a, b, a, SPEED_ONLY), 0.0, epsilon = 1e-15);
}

fn pt() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(-500.0f64..500.0)
}

proptest! {
    #[test]
    fn nonnegative_and_bounded(a in pt(), b in pt(), c in pt(), w1 in 0.0f64..2.0, w2 in 0.0f64..2.0) {
        let psi = path_coherence(a, b, c, CoherenceWeights { direction: w1, speed: w2 });
        prop_assert!(psi >= 0.0);
        prop_assert!(psi <= 2.0 * w1 + w2 + 1e-12);
    }

    #[test]
    fn invariant_to_rigid_motion_and_scale(
        a in pt(), b in pt(), c in pt(),
        axis in prop::array::uniform3(-1.0f64..1.0), angle in -3.0f64..3.0,
        t in pt(), s in 0.01f64..100.0,
    ) {
        prop_assume!(v(axis).length() > 1e-3);
        let q = DQuat::from_axis_angle(v(axis).normalize(), angle);
        let f = |p: [f64; 3]| (q * v(p) * s + v(t)).to_array();
        let psi = path_coherence(a, b, c, W);
        let moved = path_coherence(f(a), f(b), f(c), W);
        prop_assert!((psi - moved).abs() < 1e-7, "{psi} vs {moved}");
    }

    #[test]
    fn straight_constant_speed_is_zero(a in pt(), d in pt()) {
        prop_assume!(v(d).length() > 1e-3);
        let b = (v(a) + v(d)).to_array();
        let c = (v(a) + 2.0 * v(d)).to_array();
        prop_assert!(path_coherence(a, b, c, W).abs() < 1e-9);
    }
}
