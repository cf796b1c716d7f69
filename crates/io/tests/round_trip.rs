//! Property tests: every writer's output reads back as what was written.
//!
//! Tolerances: text formats and C3D float are exact (C3D for values an `f32`
//! holds); C3D integer within half a `POINT:SCALE` step. TSV cannot hold an
//! exact (0, 0, 0) sample (older QTM exports use it for a gap), so those are
//! excluded there.

use handpose_io::{c3d, csv_long, trc, tsv};
use handpose_markers::{MarkerSequence, Sample};
use proptest::prelude::*;

fn sample(f32_values: bool) -> impl Strategy<Value = Sample> {
    let coord = if f32_values {
        (-1.0e6f32..1.0e6f32).prop_map(f64::from).boxed()
    } else {
        prop_oneof![
            -1.0e4f64..1.0e4,
            any::<f64>().prop_filter("finite", |v| v.is_finite())
        ]
        .boxed()
    };
    prop_oneof![
        1 => Just(None),
        4 => [coord.clone(), coord.clone(), coord].prop_map(Some),
    ]
}

fn sequence(f32_values: bool) -> impl Strategy<Value = MarkerSequence> {
    (
        1usize..5,
        0usize..25,
        prop::sample::select(vec![30.0, 100.0, 120.0, 200.0, 1000.0]),
    )
        .prop_flat_map(move |(m, n, rate)| {
            proptest::collection::vec(sample(f32_values), m * n).prop_map(move |samples| {
                let names = (0..m).map(|i| format!("marker_{i}")).collect();
                MarkerSequence::from_samples(names, rate, samples).unwrap()
            })
        })
}

fn no_zero_triples(s: &MarkerSequence) -> bool {
    s.samples().iter().flatten().all(|p| *p != [0.0; 3])
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn c3d_float_is_exact(s in sequence(true), p in prop::sample::select(c3d::Processor::ALL.to_vec())) {
        let opts = c3d::WriteOptions { processor: p, format: c3d::PointFormat::Float };
        let f = c3d::read(&c3d::encode(&s, &opts).unwrap()).unwrap();
        let back = f.to_sequence(None).unwrap();
        prop_assert_eq!(back.samples(), s.samples());
        prop_assert_eq!(back.names(), s.names());
        prop_assert_eq!(back.rate_hz(), s.rate_hz());
    }

    #[test]
    fn c3d_integer_is_within_half_a_step(
        s in sequence(true),
        p in prop::sample::select(c3d::Processor::ALL.to_vec()),
        scale in prop::sample::select(vec![0.1f32, 0.5, 1.0, 40.0]),
    ) {
        let opts = c3d::WriteOptions { processor: p, format: c3d::PointFormat::Integer { scale } };
        match c3d::encode(&s, &opts) {
            // Values beyond ±32767 steps are refused.
            Err(handpose_io::WriteError::OutOfRange { value, .. }) => {
                prop_assert!(value.abs() / f64::from(scale) > 32767.0);
            }
            Err(e) => prop_assert!(false, "{}", e),
            Ok(bytes) => {
                let back = c3d::read(&bytes).unwrap().to_sequence(None).unwrap();
                prop_assert_eq!(back.frame_count(), s.frame_count());
                for (a, b) in back.samples().iter().zip(s.samples()) {
                    match (a, b) {
                        (Some(a), Some(b)) => {
                            for k in 0..3 {
                                prop_assert!((a[k] - b[k]).abs() <= 0.5 * f64::from(scale) * (1.0 + 1e-6));
                            }
                        }
                        (None, None) => {}
                        _ => prop_assert!(false, "missing differs: {:?} {:?}", a, b),
                    }
                }
            }
        }
    }

    #[test]
    fn tsv_is_exact(s in sequence(false).prop_filter("no zero triple", no_zero_triples)) {
        let mut out = Vec::new();
        tsv::write(&mut out, &s).unwrap();
        let back = tsv::from_bytes(&out).unwrap();
        prop_assert_eq!(back.samples(), s.samples());
        prop_assert_eq!(back.rate_hz(), s.rate_hz());
    }

    #[test]
    fn trc_is_exact(s in sequence(false)) {
        let mut out = Vec::new();
        trc::write(&mut out, &s, "p.trc").unwrap();
        let back = trc::from_bytes(&out).unwrap();
        prop_assert_eq!(back.samples(), s.samples());
        prop_assert_eq!(back.names(), s.names());
        prop_assert_eq!(back.rate_hz(), s.rate_hz());
    }

    #[test]
    fn csv_is_exact(s in sequence(false)) {
        let mut out = Vec::new();
        csv_long::write(&mut out, &s).unwrap();
        let r = csv_long::from_bytes(&out);
        if s.frame_count() == 0 {
            // A header alone has no frames to name the markers.
            prop_assert!(r.is_err());
        } else {
            let back = r.unwrap();
            prop_assert_eq!(back.samples(), s.samples());
            if s.frame_count() > 1 {
                prop_assert_eq!(back.rate_hz(), s.rate_hz());
            }
        }
    }
}
