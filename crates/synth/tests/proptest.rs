//! Property test: `generate` never panics, whatever the parameters; invalid ones are errors.

use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::{HandModel, Interval, MarkerSet, Side, WristPose};
use handpose_synth::{Motion, SynthParams, generate};
use proptest::prelude::*;

/// Floats that are often absurd: NaN, infinities, huge, negative, or plausible.
fn wild(plausible: std::ops::Range<f64>) -> impl Strategy<Value = f64> {
    prop_oneof![
        60 => plausible,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(1e300),
        1 => Just(-1.0),
        1 => Just(0.0),
        1 => any::<f64>(),
    ]
}

fn count(plausible: std::ops::Range<usize>) -> impl Strategy<Value = usize> {
    prop_oneof![40 => plausible, 1 => Just(usize::MAX), 1 => Just(10_000_001), 1 => Just(0)]
}

fn params() -> impl Strategy<Value = SynthParams> {
    (
        any::<u64>(),
        count(1..25),
        wild(1.0..2000.0),
        0usize..5,
        wild(0.0..5.0),
        count(0..200),
        (wild(0.01..1.0), wild(0.0..1.0)),
        count(0..30),
        (
            wild(-500.0..500.0),
            wild(-1.0..1.0),
            wild(-1.0..1.0),
            prop::bool::weighted(0.9),
        ),
    )
        .prop_map(
            |(seed, frames, rate_hz, m, noise_mm, occlusions, occlusion_s, ghosts, w)| {
                let (t, a, b, unit) = w;
                // lo and a non-negative extra, so that most ranges are valid (NaN and inf stay).
                let occlusion_s = Interval::new(occlusion_s.0, occlusion_s.0 + occlusion_s.1);
                let q = DQuat::from_xyzw(a, b, 0.5, 0.5);
                SynthParams {
                    seed,
                    frames,
                    rate_hz,
                    motion: Motion::ALL[m],
                    noise_mm,
                    occlusions,
                    occlusion_s,
                    ghosts,
                    wrist_start: WristPose {
                        translation: DVec3::new(t, 0.0, 400.0),
                        rotation: if unit { q.normalize() } else { q },
                    },
                }
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]
    #[test]
    fn generate_never_panics(p in params(), set in 0usize..3, left in any::<bool>()) {
        let side = if left { Side::Left } else { Side::Right };
        let model = HandModel::average(side);
        let set = &MarkerSet::builtins()[set];
        match generate(&model, set, &p) {
            Ok(s) => {
                prop_assert!(p.validate().is_ok());
                prop_assert_eq!(&s, &generate(&model, set, &p).unwrap());
                prop_assert_eq!(s.truth.len(), p.frames);
                prop_assert_eq!(s.labeled.frame_count(), p.frames);
                prop_assert!(s.labeled.frame(0).iter().all(Option::is_some));
                for (k, pts) in s.unlabeled.iter().enumerate() {
                    prop_assert_eq!(pts.len(), s.unlabeled_truth[k].len());
                    prop_assert!(pts.iter().flatten().all(|x| x.is_finite()));
                    let ghosts = s.unlabeled_truth[k].iter().filter(|l| l.is_none()).count();
                    prop_assert!(ghosts <= p.ghosts);
                }
            }
            Err(e) => {
                prop_assert!(p.validate().is_err(), "valid params failed: {e}");
                prop_assert!(!e.to_string().is_empty());
            }
        }
    }
}
