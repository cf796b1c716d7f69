//! Property test: random small sequences (any names, gaps, wild coordinates, rates) give a
//! result or an error, never a panic.

use handpose_calibration::{CalibrationParams, calibrate};
use handpose_genetic::{GaParams, RefineParams};
use handpose_kinematics::{HandModel, MarkerSet};
use handpose_markers::MarkerSequence;
use proptest::prelude::*;

const NAMES: [&str; 10] = [
    "wrist",
    "mcp3",
    "middle_tip",
    "index_tip",
    "thumb_tip",
    "dorsum_radial",
    "dorsum_ulnar",
    "dorsum_proximal",
    "hand_top",
    "other",
];

fn params() -> CalibrationParams {
    CalibrationParams {
        ga: GaParams {
            population: 4,
            replaced: 2,
            max_generations: 2,
            ..handpose_calibration::default_ga()
        },
        refine: RefineParams {
            max_evaluations: 5,
            ..handpose_calibration::default_refine()
        },
        min_frames: 1,
        parallel: false,
        ..CalibrationParams::default()
    }
}

fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        -300.0f64..300.0,
        Just(0.0),
        Just(1e300),
        Just(-1e300),
        Just(f64::MIN_POSITIVE),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
    #[test]
    fn random_sequences_never_panic(
        pick in prop::collection::btree_set(0usize..NAMES.len(), 0..NAMES.len()),
        frames in 0usize..5,
        rate in prop_oneof![Just(10.0f64), 1e-300f64..1e300],
        samples in prop::collection::vec(prop::option::weighted(0.8, prop::array::uniform3(coordinate())), 50),
        set in prop::sample::select(vec!["lien7", "dorsum3-tips", "glove13"]),
        place_palm in any::<bool>(),
    ) {
        let names: Vec<String> = pick.iter().map(|&i| NAMES[i].to_string()).collect();
        let n = names.len();
        let Ok(mut seq) = MarkerSequence::new(names, rate) else { return Ok(()) };
        for k in 0..frames {
            let row: Vec<_> = (0..n).map(|j| samples[(k * n + j) % samples.len()]).collect();
            prop_assume!(seq.push_frame(&row).is_ok());
        }
        let set = MarkerSet::builtin(set).unwrap();
        let p = CalibrationParams { place_palm, ..params() };
        match calibrate(&seq, &HandModel::average_right(), &set, &p.validate().unwrap()) {
            Ok(cal) => {
                for d in handpose_kinematics::Digit::ALL {
                    let c = cal.digits.get(d);
                    prop_assert!(c.scales.s1.is_finite() && c.scales.s2.is_finite());
                }
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]
    #[test]
    fn corrupted_recordings_never_panic(
        seed in 0u64..1000,
        drop in prop::collection::vec(any::<bool>(), 140),
        jump in prop::collection::vec(prop_oneof![Just(0.0f64), -1e6f64..1e6], 140),
        set in prop::sample::select(vec!["lien7", "dorsum3-tips", "glove13"]),
    ) {
        let truth = handpose_synth::subject(
            &HandModel::average_right(),
            &handpose_synth::random_scales(seed, handpose_synth::DEFAULT_SCALE_RANGE),
        ).unwrap();
        let set = MarkerSet::builtin(set).unwrap();
        let rec = handpose_synth::generate(&truth, &set, &handpose_synth::SynthParams {
            seed, frames: 20, ..handpose_synth::SynthParams::default()
        }).unwrap();
        let src = &rec.labeled;
        let n = src.marker_count();
        let mut seq = MarkerSequence::new(src.names().to_vec(), src.rate_hz()).unwrap();
        for k in 0..src.frame_count() {
            let row: Vec<_> = (0..n).map(|j| {
                let i = (k * n + j) % drop.len();
                if drop[i] { None } else { src.sample(k, j).map(|p| [p[0] + jump[i], p[1], p[2]]) }
            }).collect();
            seq.push_frame(&row).unwrap();
        }
        let _ = calibrate(&seq, &HandModel::average_right(), &set, &params().validate().unwrap());
    }
}
