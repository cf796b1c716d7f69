//! Bad input gives errors, never a panic, and leaves the tracker usable.

use handpose_kinematics::{Hand, HandModel, MarkerSet, Side, WristPose};
use handpose_tracking::{CoherenceWeights, Tracker, TrackerParams, TrackingError, track_unlabeled};
use proptest::prelude::*;

fn setup(set: &str) -> (Tracker, Vec<Option<[f64; 3]>>) {
    let model = HandModel::average(Side::Right);
    let ms = MarkerSet::builtin(set).unwrap();
    let hand = Hand::new(model.clone()).unwrap();
    let mut p = hand.rest_posture(WristPose::default());
    p.wrist.translation.z = 300.0;
    let frame = hand
        .markers(&p, &ms)
        .iter()
        .map(|v| Some(v.to_array()))
        .collect();
    (
        Tracker::new(model, ms, TrackerParams::default()).unwrap(),
        frame,
    )
}

#[test]
fn bad_frames_are_errors() {
    let (mut t, frame) = setup("glove13");
    // unlabeled first frame
    assert_eq!(
        t.push_unlabeled(0.0, &[[0.0; 3]]),
        Err(TrackingError::FirstFrameUnlabeled)
    );
    // wrong sample count
    assert!(matches!(
        t.push_labeled(0.0, &frame[..5]),
        Err(TrackingError::SampleCount {
            frame: 0,
            expected: 13,
            got: 5
        })
    ));
    // NaN
    let mut nan = frame.clone();
    nan[4] = Some([1.0, f64::NAN, 0.0]);
    let e = t.push_labeled(0.0, &nan).unwrap_err();
    assert!(
        matches!(&e, TrackingError::NonFiniteSample { marker, .. } if marker == "thumb_middle"),
        "{e}"
    );
    assert!(e.to_string().contains("thumb_middle"));
    // empty
    assert_eq!(
        t.push_labeled(0.0, &[None; 13]),
        Err(TrackingError::EmptyFrame { frame: 0 })
    );
    // non-finite time
    assert!(matches!(
        t.push_labeled(f64::NAN, &frame),
        Err(TrackingError::NonFiniteTime { .. })
    ));
    // first frame without enough palm markers
    let mut nopalm = frame.clone();
    nopalm[0] = None;
    nopalm[1] = None;
    assert!(matches!(
        t.push_labeled(0.0, &nopalm),
        Err(TrackingError::NoWrist { frame: 0, .. })
    ));
    // coincident palm markers (issue #14 item 9): say so, not "at least two are needed"
    let mut same = frame.clone();
    same[1] = same[0];
    same[2] = same[0];
    let e = t.push_labeled(0.0, &same).unwrap_err();
    assert!(matches!(e, TrackingError::NoWrist { frame: 0, .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.starts_with("frame 0: cannot fit the wrist: the 3 palm markers seen are coincident"),
        "{msg}"
    );
    assert!(!msg.contains("at least two"), "{msg}");
    // a good frame, then time going backwards or standing still
    t.push_labeled(1.0, &frame).unwrap();
    assert!(matches!(
        t.push_labeled(0.5, &frame),
        Err(TrackingError::TimeNotIncreasing { frame: 1, .. })
    ));
    assert!(matches!(
        t.push_labeled(1.0, &frame),
        Err(TrackingError::TimeNotIncreasing { .. })
    ));
    // unlabeled: empty, NaN, too many points
    // an empty frame after the first is the hand hidden: predicted (issue #14)
    let hidden = t.clone().push_unlabeled(1.1, &[]).unwrap();
    assert_eq!(hidden.wrist, handpose_tracking::WristSource::Predicted);
    assert!(matches!(
        t.push_unlabeled(1.1, &[[0.0, 0.0, f64::INFINITY]]),
        Err(TrackingError::NonFinitePoint { point: 0, .. })
    ));
    let many = vec![[0.0; 3]; handpose_tracking::MAX_POINTS + 1];
    assert!(matches!(
        t.push_unlabeled(1.1, &many),
        Err(TrackingError::TooManyPoints { .. })
    ));
    // still usable
    let pts: Vec<[f64; 3]> = frame.iter().map(|p| p.unwrap()).collect();
    let e = t.push_unlabeled(1.1, &pts).unwrap();
    assert_eq!(e.frame, 1);
    assert!(
        e.markers
            .iter()
            .enumerate()
            .all(|(i, m)| m.point == Some(i))
    );
}

#[test]
fn bad_configuration_and_marker_sets() {
    let model = HandModel::average(Side::Right);
    let ms = MarkerSet::builtin("glove13").unwrap();
    for c in [
        TrackerParams {
            gate_mm: f64::NAN,
            ..TrackerParams::default()
        },
        TrackerParams {
            gate_mm: 0.0,
            ..TrackerParams::default()
        },
        TrackerParams {
            damping: 1.5,
            ..TrackerParams::default()
        },
        TrackerParams {
            coherence_weights: CoherenceWeights {
                direction: -1.0,
                speed: 0.5,
            },
            ..TrackerParams::default()
        },
        TrackerParams {
            rest_time_constant_s: 0.0,
            ..TrackerParams::default()
        },
        TrackerParams {
            ghost_cost_mm: f64::INFINITY,
            ..TrackerParams::default()
        },
    ] {
        let e = Tracker::new(model.clone(), ms.clone(), c.clone()).unwrap_err();
        assert!(matches!(e, TrackingError::InvalidParameter { .. }), "{e}");
        assert!(c.validate().is_err());
    }
    let mut ga = TrackerParams::default();
    ga.wrist_ga.population = 0;
    assert!(matches!(
        Tracker::new(model.clone(), ms.clone(), ga),
        Err(TrackingError::WristGa(_))
    ));
    let mut one_palm = ms.clone();
    one_palm
        .markers
        .retain(|m| m.name != "hand_left" && m.name != "hand_right");
    assert!(matches!(
        Tracker::new(model.clone(), one_palm, TrackerParams::default()),
        Err(TrackingError::MarkerSet { .. })
    ));
    assert!(matches!(
        track_unlabeled(
            &model,
            &ms,
            &[None; 13],
            &[],
            0.0,
            &TrackerParams::default()
        ),
        Err(TrackingError::BadRate(_))
    ));
}

fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -400.0f64..400.0,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(1e300),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
    #[test]
    fn random_frames_never_panic(
        set in prop_oneof![Just("glove13"), Just("lien7")],
        frames in prop::collection::vec(
            (any::<bool>(), -1.0f64..1.0, prop::collection::vec(prop::option::of(prop::array::uniform3(coord())), 0..16)),
            1..8,
        ),
    ) {
        let (mut t, first) = setup(set);
        let mut time = 0.0;
        let _ = t.push_labeled(time, &first);
        for (labeled, dt, pts) in frames {
            time += dt;
            if labeled {
                let mut s = pts.clone();
                s.resize(first.len(), None);
                let _ = t.push_labeled(time, &s);
            } else {
                let p: Vec<[f64; 3]> = pts.iter().flatten().copied().collect();
                if let Ok(e) = t.push_unlabeled(time, &p) {
                    prop_assert_eq!(e.markers.len(), first.len());
                    prop_assert!(e.posture.to_dof().iter().all(|v| v.is_finite()));
                }
            }
        }
    }
}
