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

/// A TSV keeps a sample at exactly (0, 0, 0) when the file writes some gap as `nan`
/// (otherwise `0 0 0` reads as older QTM exports' gap code, and the writer says so).
fn tsv_keeps_zeros(s: &MarkerSequence) -> bool {
    no_zero_triples(s) || s.samples().iter().any(Option::is_none)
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
    fn tsv_is_exact(s in sequence(false).prop_filter("no zero triple, or a gap written as nan", tsv_keeps_zeros)) {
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

/// A sequence with some present samples flagged computed.
fn flagged(f32_values: bool) -> impl Strategy<Value = MarkerSequence> {
    sequence(f32_values).prop_flat_map(|s| {
        let n = s.samples().len();
        proptest::collection::vec(any::<bool>(), n).prop_map(move |flags| {
            MarkerSequence::from_samples_flagged(
                s.names().to_vec(),
                s.rate_hz(),
                s.samples().to_vec(),
                flags,
            )
            .unwrap()
        })
    })
}

fn flags(s: &MarkerSequence) -> Vec<bool> {
    (0..s.frame_count())
        .flat_map(|f| (0..s.marker_count()).map(move |m| (f, m)))
        .map(|(f, m)| s.is_computed(f, m))
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// C3D keeps every sample's provenance (residual 0 computed, > 0 measured).
    #[test]
    fn c3d_keeps_computed_flags(
        s in flagged(true),
        p in prop::sample::select(c3d::Processor::ALL.to_vec()),
        integer in any::<bool>(),
    ) {
        let format = if integer { c3d::PointFormat::Integer { scale: 40.0 } } else { c3d::PointFormat::Float };
        let f = c3d::read(&c3d::encode(&s, &c3d::WriteOptions { processor: p, format }).unwrap()).unwrap();
        for (i, (r, pt)) in f.residuals.iter().zip(&f.points).enumerate() {
            let computed = s.is_computed(i / s.marker_count(), i % s.marker_count());
            match pt {
                None => prop_assert_eq!(*r, -1.0),
                Some(_) if computed => prop_assert_eq!(*r, 0.0),
                Some(_) => prop_assert!(*r > 0.0, "measured sample with residual {}", r),
            }
        }
        let back = f.to_sequence(None).unwrap();
        prop_assert_eq!(flags(&back), flags(&s));
    }

    /// The long CSV keeps every sample's provenance (`status` column).
    #[test]
    fn csv_keeps_computed_flags(s in flagged(false).prop_filter("frames", |s| s.frame_count() > 1)) {
        let mut out = Vec::new();
        csv_long::write(&mut out, &s).unwrap();
        let back = csv_long::from_bytes(&out).unwrap();
        prop_assert_eq!(back.samples(), s.samples());
        prop_assert_eq!(flags(&back), flags(&s));
        prop_assert_eq!(&back, &s);
    }

    /// QTM TSV holds provenance per marker only: `Mixed` exactly for the
    /// markers with a computed sample. TRC holds none (OpenSim's format has
    /// no field for it): the samples survive, the flags do not.
    #[test]
    fn tsv_marks_mixed_trajectories_and_trc_keeps_samples(s in flagged(false).prop_filter("no zero triple, or a gap written as nan", tsv_keeps_zeros)) {
        let mut out = Vec::new();
        tsv::write(&mut out, &s).unwrap();
        let text = String::from_utf8(out).unwrap();
        let f = tsv::parse_file(&text, None).unwrap();
        let types: Vec<&str> = f.header_values("TRAJECTORY_TYPES").unwrap_or_default().iter().map(String::as_str).collect();
        let want: Vec<&str> = (0..s.marker_count())
            .map(|m| if s.computed_count(m) > 0 { "Mixed" } else { "Measured" })
            .collect();
        prop_assert_eq!(types, want);
        prop_assert_eq!(f.sequence.samples(), s.samples());
        let mut out = Vec::new();
        trc::write(&mut out, &s, "p.trc").unwrap();
        let back = trc::from_bytes(&out).unwrap();
        prop_assert_eq!(back.samples(), s.samples());
    }
}

/// `markers.csv` of `handpose track` reads as a marker file: predicted
/// samples come back computed, missing ones as gaps.
#[test]
fn track_markers_csv_is_a_marker_file() {
    use handpose_io::tables::{MarkerEstimate, MarkerTable};
    let table = MarkerTable {
        names: vec!["tip".into(), "base".into()],
        rate_hz: 50.0,
        frames: vec![
            vec![
                MarkerEstimate::Observed([1.0, 2.0, 3.0]),
                MarkerEstimate::Missing,
            ],
            vec![
                MarkerEstimate::Predicted([1.5, 2.0, 3.0]),
                MarkerEstimate::Observed([4.0, 5.0, 6.0]),
            ],
        ],
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("markers.csv");
    table.write_file(&path).unwrap();
    let s = handpose_io::read_markers(&path).unwrap();
    assert_eq!(s.names(), ["tip", "base"]);
    assert_eq!(s.rate_hz(), 50.0);
    assert_eq!(s.sample(0, 1), None);
    assert_eq!(s.sample(1, 0), Some([1.5, 2.0, 3.0]));
    assert!(s.is_computed(1, 0));
    assert!(!s.is_computed(0, 0) && !s.is_computed(1, 1));
    // And on to C3D with the flag as residual 0.
    let c3d_path = dir.path().join("filled.c3d");
    handpose_io::write_markers(&c3d_path, &s).unwrap();
    let back = handpose_io::read_markers(&c3d_path).unwrap();
    assert_eq!(flags(&back), flags(&s));
}

/// Issue #14: a marker at exactly (0, 0, 0) survives TSV when the file has a gap (written
/// `nan`), and where it cannot (a TSV without any gap, whose `0 0 0` readers take for older
/// QTM exports' gap code) both the writer and the reader say so.
#[test]
fn tsv_keeps_a_marker_at_the_origin_or_says_it_cannot() {
    use handpose_io::{Metadata, ReadOptions, read_marker_file, write_marker_file};
    let dir = tempfile::tempdir().unwrap();
    let names = vec!["origin".to_string(), "other".to_string()];
    let with_gap = MarkerSequence::from_samples(
        names.clone(),
        100.0,
        vec![Some([0.0; 3]), Some([1.0, 2.0, 3.0]), Some([0.0; 3]), None],
    )
    .unwrap();
    let p = dir.path().join("gap.tsv");
    let dropped = write_marker_file(
        &p,
        &with_gap,
        &Metadata::default(),
        &c3d::WriteOptions::default(),
    )
    .unwrap();
    assert!(dropped.is_empty(), "{dropped:?}");
    let back = read_marker_file(&p, &ReadOptions::default()).unwrap();
    assert_eq!(back.sequence.samples(), with_gap.samples());
    assert!(back.warnings.is_empty(), "{:?}", back.warnings);

    let no_gap = MarkerSequence::from_samples(
        names,
        100.0,
        vec![
            Some([0.0; 3]),
            Some([1.0, 2.0, 3.0]),
            Some([0.0; 3]),
            Some([1.0, 2.0, 3.0]),
        ],
    )
    .unwrap();
    let p = dir.path().join("nogap.tsv");
    let dropped = write_marker_file(
        &p,
        &no_gap,
        &Metadata::default(),
        &c3d::WriteOptions::default(),
    )
    .unwrap();
    assert!(
        dropped.len() == 1 && dropped[0].contains("2 samples at exactly (0, 0, 0)"),
        "{dropped:?}"
    );
    let back = read_marker_file(&p, &ReadOptions::default()).unwrap();
    assert_eq!(back.sequence.sample(0, 0), None);
    assert!(
        back.warnings.len() == 1 && back.warnings[0].contains("2 samples at exactly (0, 0, 0)"),
        "{:?}",
        back.warnings
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    /// Filled samples keep their provenance through every format a C3D
    /// file is converted to, with its metadata as `convert` passes it: C3D
    /// back to C3D (residual 0), long CSV (`status` `filled`), QTM TSV
    /// (`TRAJECTORY_TYPES` `Mixed` for exactly the markers with a filled
    /// sample); TRC keeps the samples (it has no field for provenance).
    #[test]
    fn filled_samples_keep_their_flag_through_every_format(
        s in flagged(true).prop_filter("frames, and no zero triple for TSV", |s| s.frame_count() > 1 && tsv_keeps_zeros(s)),
    ) {
        use handpose_io::{Format, Metadata, ReadOptions, read_marker_file_from};
        let opts = ReadOptions::default();
        let c3d_bytes = c3d::encode(&s, &c3d::WriteOptions::default()).unwrap();
        let first = read_marker_file_from(&c3d_bytes, Format::C3d, &opts).unwrap();
        prop_assert_eq!(flags(&first.sequence), flags(&s));
        let Metadata::C3d(extras) = &first.metadata else {
            panic!("a C3D read gives C3D metadata")
        };
        // C3D -> C3D with the source's groups.
        let (again, _) = c3d::encode_with(&first.sequence, &c3d::WriteOptions::default(), Some(extras)).unwrap();
        let again = read_marker_file_from(&again, Format::C3d, &opts).unwrap();
        prop_assert_eq!(again.sequence.samples(), s.samples());
        prop_assert_eq!(flags(&again.sequence), flags(&s));
        // C3D -> long CSV.
        let mut out = Vec::new();
        csv_long::write(&mut out, &first.sequence).unwrap();
        let csv = read_marker_file_from(&out, Format::Csv, &opts).unwrap();
        prop_assert_eq!(csv.sequence.samples(), s.samples());
        prop_assert_eq!(flags(&csv.sequence), flags(&s));
        // C3D -> TSV: Mixed exactly for the markers with a filled sample.
        let mut out = Vec::new();
        tsv::write_with_header(&mut out, &first.sequence, None).unwrap();
        let tsv_file = read_marker_file_from(&out, Format::Tsv, &opts).unwrap();
        prop_assert_eq!(tsv_file.sequence.samples(), s.samples());
        let Metadata::Tsv(header) = &tsv_file.metadata else {
            panic!("a TSV read gives its header")
        };
        let types: Vec<&str> = header
            .iter()
            .find(|(k, _)| k == "TRAJECTORY_TYPES")
            .map(|(_, v)| v.iter().map(String::as_str).collect())
            .unwrap_or_default();
        let want: Vec<&str> = (0..s.marker_count())
            .map(|m| if s.computed_count(m) > 0 { "Mixed" } else { "Measured" })
            .collect();
        prop_assert_eq!(types, want);
        // C3D -> TRC: the samples.
        let mut out = Vec::new();
        trc::write(&mut out, &first.sequence, "p.trc").unwrap();
        let trc_file = read_marker_file_from(&out, Format::Trc, &opts).unwrap();
        prop_assert_eq!(trc_file.sequence.samples(), s.samples());
    }
}

/// OpenSim's `TRCFileAdapter` writes `OrigDataStartFrame` 0 and numbers the rows from 1:
/// the file's own frame numbers are the `Frame#` column's (session 16, s16-newcomer).
#[test]
fn trc_frame_numbers_are_the_frame_column_not_orig_data_start_frame() {
    let opensim = "PathFileType\t4\t(X/Y/Z)\tw.trc\n\
        DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n\
        100\t100\t2\t1\tm\t100\t0\t2\n\
        Frame#\tTime\ttip\t\t\n\
        \t\tX1\tY1\tZ1\n\
        \n\
        1\t0\t0.001\t0.002\t0.003\n\
        2\t0.01\t0.001\t0.002\t0.003\n";
    assert_eq!(trc::parse(opensim).unwrap().first_frame_in_file(), 1);
    // No frame numbers in the rows: the header's start frame.
    let unnumbered = opensim
        .replace("\n1\t0\t", "\n\t0\t")
        .replace("\n2\t0.01", "\n\t0.01");
    assert_eq!(trc::parse(&unnumbered).unwrap().first_frame_in_file(), 0);
}
