//! Unit tests of the C3D reader and writer on files built here.

use super::parameters::encode_parameters;
use super::*;
use crate::error::WriteError;

fn seq(names: &[&str], frames: &[Vec<Sample>], rate: f64) -> MarkerSequence {
    let mut s = MarkerSequence::new(names.iter().map(|s| s.to_string()).collect(), rate).unwrap();
    for f in frames {
        s.push_frame(f).unwrap();
    }
    s
}

fn small() -> MarkerSequence {
    seq(
        &["a", "b"],
        &[
            vec![Some([1.0, 2.0, 3.0]), None],
            vec![Some([1.5, -2.25, 3.0]), Some([100.0, 200.0, -300.0])],
            vec![None, Some([0.0, 0.0, 0.0])],
        ],
        120.0,
    )
}

/// Data offset of a parameter (entry start + name + next + type + dims).
fn data_offset(f: &C3dFile, g: &str, p: &str) -> usize {
    let prm = f.parameter(g, p).unwrap();
    prm.offset as usize + 2 + prm.name.len() + 2 + 2 + prm.dims.len()
}

/// A file of the given groups and no point data.
fn file_with_groups(groups: &[Group], p: Processor) -> Vec<u8> {
    let mut params = Vec::new();
    encode_parameters(groups, p, &mut params).unwrap();
    let mut h = [0u8; 512];
    h[0] = 2;
    h[1] = 0x50;
    let data_block = (2 + params.len() / 512) as i16;
    h[16..18].copy_from_slice(&p.i16_to(data_block));
    h[20..24].copy_from_slice(&p.f32_to(50.0).unwrap());
    let mut out = h.to_vec();
    out.extend_from_slice(&params);
    out
}

#[test]
fn parameters_of_every_type_and_shape_round_trip() {
    let mut locked = Parameter::new("LOCKED", vec![], ParameterData::Byte(vec![7]));
    locked.locked = true;
    locked.description = "a locked byte".into();
    let groups = vec![
        Group {
            id: 1,
            name: "POINT".into(),
            description: String::new(),
            locked: false,
            parameters: vec![Parameter::new(
                "RATE",
                vec![],
                ParameterData::Float(vec![50.0]),
            )],
        },
        Group {
            id: 5,
            name: "TEST".into(),
            description: "all types".into(),
            locked: true,
            parameters: vec![
                Parameter::new("CHARS", vec![3, 2], ParameterData::Char(b"ab cd ".to_vec())),
                Parameter::new("EMPTY", vec![32, 0], ParameterData::Char(vec![])),
                Parameter::new("ZERO", vec![0], ParameterData::Int16(vec![])),
                Parameter::new("BYTES", vec![3], ParameterData::Byte(vec![0, 128, 255])),
                Parameter::new(
                    "INTS",
                    vec![2, 2],
                    ParameterData::Int16(vec![-1, 0, 32767, -32768]),
                ),
                Parameter::new(
                    "FLOATS",
                    vec![3],
                    ParameterData::Float(vec![-0.5, 1.0e-3, 3.4e37]),
                ),
                locked,
            ],
        },
    ];
    for p in Processor::ALL {
        let f = read(&file_with_groups(&groups, p)).unwrap();
        assert_eq!(f.processor, p);
        let g = f.group("test").unwrap();
        assert!(g.locked);
        assert_eq!(g.description, "all types");
        for (a, b) in g.parameters.iter().zip(&groups[1].parameters) {
            assert_eq!(a.name, b.name);
            assert_eq!(a.dims, b.dims, "{}", a.name);
            assert_eq!(a.data, b.data, "{} {p:?}", a.name);
            assert_eq!(a.locked, b.locked);
            assert_eq!(a.description, b.description);
        }
        let chars = f.parameter("TEST", "CHARS").unwrap();
        assert_eq!(chars.as_strings(), vec!["ab", "cd"]);
        assert_eq!(
            f.parameter("TEST", "EMPTY").unwrap().as_strings(),
            Vec::<String>::new()
        );
        assert!(f.points.is_empty());
        assert_eq!(f.rate_hz, 50.0);
    }
}

#[test]
fn float_points_round_trip_exactly_in_every_processor_format() {
    let s = small();
    for p in Processor::ALL {
        let opts = WriteOptions {
            processor: p,
            format: PointFormat::Float,
        };
        let bytes = encode(&s, &opts).unwrap();
        assert_eq!(bytes.len() % 512, 0);
        let f = read(&bytes).unwrap();
        assert_eq!(f.processor, p);
        assert_eq!(f.labels, ["a", "b"]);
        assert_eq!(f.units, "mm");
        assert_eq!(f.first_frame, 1);
        assert_eq!(f.invalid_count(), 2);
        let back = f.to_sequence(None).unwrap();
        assert_eq!(back.samples(), s.samples(), "{p:?}");
        assert_eq!(back.rate_hz(), 120.0);
    }
}

#[test]
fn integer_points_round_trip_within_half_a_step() {
    let s = small();
    for p in Processor::ALL {
        for scale in [0.1f32, 0.01, 1.0] {
            let opts = WriteOptions {
                processor: p,
                format: PointFormat::Integer { scale },
            };
            let f = read(&encode(&s, &opts).unwrap()).unwrap();
            assert!(f.scale > 0.0);
            let back = f.to_sequence(None).unwrap();
            for (a, b) in back.samples().iter().zip(s.samples()) {
                match (a, b) {
                    (Some(a), Some(b)) => {
                        for k in 0..3 {
                            assert!((a[k] - b[k]).abs() <= 0.5 * f64::from(scale) * 1.000_001);
                        }
                    }
                    (None, None) => {}
                    _ => panic!("missing differs"),
                }
            }
        }
    }
}

#[test]
fn integer_overflow_is_a_write_error() {
    let s = small();
    let opts = WriteOptions {
        processor: Processor::Intel,
        format: PointFormat::Integer { scale: 0.001 },
    };
    let e = encode(&s, &opts).unwrap_err();
    assert!(matches!(e, WriteError::OutOfRange { frame: 1, .. }), "{e}");
    let bad = WriteOptions {
        processor: Processor::Intel,
        format: PointFormat::Integer { scale: -1.0 },
    };
    assert!(matches!(encode(&s, &bad), Err(WriteError::BadOption(_))));
}

#[test]
fn many_labels_use_labels2_and_unique_names() {
    let names: Vec<String> = (0..300).map(|i| format!("m{i}")).collect();
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let s = seq(&refs, &[vec![Some([1.0; 3]); 300]], 100.0);
    let f = read(&encode(&s, &WriteOptions::default()).unwrap()).unwrap();
    assert!(f.parameter("POINT", "LABELS2").is_some());
    assert_eq!(f.labels, names);
    assert_eq!(
        unique_names(&["x".into(), "".into(), "x".into(), "x_2".into()]),
        // A label the file has keeps it; a repeat takes the first free suffix.
        ["x", "point2", "x_3", "x_2"]
    );
}

#[test]
fn more_than_65535_frames_use_long_frames() {
    let n = 70_000;
    let mut s = MarkerSequence::new(vec!["a".into()], 1000.0).unwrap();
    for i in 0..n {
        s.push_frame(&[Some([i as f64, 0.0, 0.0])]).unwrap();
    }
    let f = read(&encode(&s, &WriteOptions::default()).unwrap()).unwrap();
    assert_eq!(f.frame_count, n);
    assert_eq!(f.header.last_frame, 65535);
    assert_eq!(f.point(n - 1, 0), Some([(n - 1) as f64, 0.0, 0.0]));
}

#[test]
fn first_frame_is_kept() {
    let mut s = small();
    s.set_first_frame_in_file(705);
    let f = read(&encode(&s, &WriteOptions::default()).unwrap()).unwrap();
    assert_eq!(f.first_frame, 705);
    assert_eq!(f.to_sequence(None).unwrap().first_frame_in_file(), 705);
}

#[test]
fn units_are_converted_and_overridable() {
    let s = small();
    let mut bytes = encode(&s, &WriteOptions::default()).unwrap();
    let f = read(&bytes).unwrap();
    let o = data_offset(&f, "POINT", "UNITS");
    bytes[o..o + 2].copy_from_slice(b"cm");
    let f = read(&bytes).unwrap();
    assert_eq!(
        f.to_sequence(None).unwrap().sample(0, 0),
        Some([10.0, 20.0, 30.0])
    );
    assert_eq!(
        f.to_sequence(Some(LengthUnit::Millimetre))
            .unwrap()
            .sample(0, 0),
        Some([1.0, 2.0, 3.0])
    );
    bytes[o..o + 2].copy_from_slice(b"zz");
    let e = read(&bytes).unwrap().to_sequence(None).unwrap_err();
    assert!(matches!(e.kind, C3dErrorKind::UnknownUnit(_)), "{e}");
}

// ---- bad input -------------------------------------------------------------

#[test]
fn header_errors_name_the_byte() {
    let good = encode(&small(), &WriteOptions::default()).unwrap();
    let e = read(&[]).unwrap_err();
    assert!(matches!(e.kind, C3dErrorKind::Truncated { .. }), "{e}");
    let e = read(&good[..100]).unwrap_err();
    assert!(matches!(e.kind, C3dErrorKind::Truncated { .. }), "{e}");
    let mut b = good.clone();
    b[1] = 0x51;
    let e = read(&b).unwrap_err();
    assert_eq!((e.offset, e.kind), (1, C3dErrorKind::NotC3d(0x51)));
    let mut b = good.clone();
    b[0] = 1;
    assert!(matches!(
        read(&b).unwrap_err().kind,
        C3dErrorKind::BadParameterBlock(1)
    ));
    let mut b = good.clone();
    b[512 + 3] = 99;
    let e = read(&b).unwrap_err();
    assert_eq!(e.offset, 515);
    assert!(matches!(e.kind, C3dErrorKind::BadProcessor(99)));
    let e = read(&good[..600]).unwrap_err();
    assert!(matches!(e.kind, C3dErrorKind::Truncated { .. }), "{e}");
    assert!(e.to_string().starts_with("byte "), "{e}");
}

#[test]
fn bad_parameters_are_errors() {
    let good = encode(&small(), &WriteOptions::default()).unwrap();
    let f = read(&good).unwrap();
    // Unknown type byte.
    let mut b = good.clone();
    let o = data_offset(&f, "POINT", "RATE");
    b[o - 2] = 3;
    let e = read(&b).unwrap_err();
    assert!(
        matches!(e.kind, C3dErrorKind::BadParameterType { found: 3, .. }),
        "{e}"
    );
    // Rate 0.
    let mut b = good.clone();
    b[o..o + 4].copy_from_slice(&0f32.to_le_bytes());
    let e = read(&b).unwrap_err();
    assert!(matches!(e.kind, C3dErrorKind::BadValue { .. }), "{e}");
    // Dimensions claiming 255^2 * 4 bytes of data in a small file.
    let mut b = good.clone();
    let prm = f.parameter("POINT", "RATE").unwrap();
    let ty = prm.offset as usize + 2 + prm.name.len() + 2;
    b[ty + 1] = 2;
    b[ty + 2] = 255;
    b[ty + 3] = 255;
    let b = [&b[..ty + 4], &b[ty + 4..]].concat();
    let e = read(&b).unwrap_err();
    assert!(matches!(e.kind, C3dErrorKind::Truncated { .. }), "{e}");
}

#[test]
fn absurd_counts_do_not_allocate() {
    let good = encode(&small(), &WriteOptions::default()).unwrap();
    let f = read(&good).unwrap();
    // 2^31 frames claimed through TRIAL (POINT:FRAMES = 65535), in a 2 KB file.
    let mut b = good.clone();
    let o = data_offset(&f, "POINT", "FRAMES");
    b[o..o + 2].copy_from_slice(&(-1i16).to_le_bytes());
    let o = data_offset(&f, "TRIAL", "ACTUAL_END_FIELD");
    b[o..o + 4].copy_from_slice(&[0xff, 0xff, 0xff, 0x7f]);
    assert!(b.len() <= 2048);
    let r = read(&b).unwrap();
    assert_eq!(r.frames_claimed, 0x7fff_ffff);
    // Reads the 3 frames present; the zero bytes padding the block are not frames.
    let data = (f.header.data_block as usize - 1) * 512;
    assert!((b.len() - data) / 32 > 3, "the padding holds whole frames");
    assert_eq!(r.frame_count, 3);
    assert_eq!(r.points.len(), r.frame_count * 2);
    assert_eq!(r.to_sequence(None).unwrap(), f.to_sequence(None).unwrap());
    assert_eq!(
        r.warnings(),
        ["truncated c3d: the data section holds 3 of the 2147483647 frames the file claims"]
    );
    // 65535 points: not one frame of them in the file, an error (not an empty take).
    let mut b = good.clone();
    let o = data_offset(&f, "POINT", "USED");
    b[o..o + 2].copy_from_slice(&(-1i16).to_le_bytes());
    let e = read(&b).unwrap_err();
    assert!(
        e.to_string()
            .contains("one of the 3 frames claimed (65535 points)"),
        "{e}"
    );
    // A float POINT:USED of 1e18.
    let used = f.parameter("POINT", "USED").unwrap();
    let ty = used.offset as usize + 2 + used.name.len() + 2;
    let mut b = good.clone();
    b[ty] = 4; // float; its 2 data bytes plus the description byte become the float.
    b[ty + 2..ty + 6].copy_from_slice(&1.0e18f32.to_le_bytes());
    if let Ok(r) = read(&b) {
        panic!("read {} labels", r.labels.len());
    }
    // Data block far beyond the end.
    let mut b = good.clone();
    b[16..18].copy_from_slice(&30000u16.to_le_bytes());
    let e = read(&b).unwrap_err();
    assert!(matches!(e.kind, C3dErrorKind::Truncated { .. }), "{e}");
}

#[test]
fn truncated_data_keeps_complete_frames() {
    let good = encode(&small(), &WriteOptions::default()).unwrap();
    let f = read(&good).unwrap();
    let data = (f.header.data_block as usize - 1) * 512;
    // Cut in the middle of the second frame (2 points x 16 bytes per frame).
    let r = read(&good[..data + 32 + 20]).unwrap();
    assert_eq!(r.frame_count, 1);
    assert_eq!(r.frames_claimed, 3);
    assert_eq!(r.point(0, 0), Some([1.0, 2.0, 3.0]));
}

#[test]
fn non_finite_coordinates() {
    let good = encode(&small(), &WriteOptions::default()).unwrap();
    let f = read(&good).unwrap();
    let data = (f.header.data_block as usize - 1) * 512;
    let mut b = good.clone();
    b[data + 4..data + 8].copy_from_slice(&f32::INFINITY.to_le_bytes());
    let e = read(&b).unwrap_err();
    assert_eq!(e.offset, data as u64);
    assert!(
        matches!(
            e.kind,
            C3dErrorKind::NonFinite {
                frame: 0,
                point: 0,
                ..
            }
        ),
        "{e}"
    );
    // NaN means missing.
    let mut b = good.clone();
    b[data + 4..data + 8].copy_from_slice(&f32::NAN.to_le_bytes());
    assert_eq!(read(&b).unwrap().point(0, 0), None);
}

#[test]
fn dec_header_floats_are_converted() {
    let s = small();
    let opts = WriteOptions {
        processor: Processor::Dec,
        format: PointFormat::Float,
    };
    let b = encode(&s, &opts).unwrap();
    // Header rate 120.0 in VAX F: IEEE bits of 480.0, halves swapped.
    let ieee = 480.0f32.to_bits().to_le_bytes();
    assert_eq!(&b[20..24], &[ieee[2], ieee[3], ieee[0], ieee[1]]);
    assert_eq!(read(&b).unwrap().header.frame_rate, 120.0);
}

/// What the `c3d` Python package (0.6, `Reader._check_metadata`) and ezc3d
/// require of a file's header and parameters, and the residual convention.
#[test]
fn written_files_satisfy_the_c3d_package_and_ezc3d() {
    for p in [Processor::Intel, Processor::Dec] {
        for format in [PointFormat::Float, PointFormat::Integer { scale: 0.5 }] {
            let mut s = small();
            s.set_sample(0, 1, Some([4.0, 5.0, 6.0]), true).unwrap();
            let bytes = encode(
                &s,
                &WriteOptions {
                    processor: p,
                    format,
                },
            )
            .unwrap();
            let f = read(&bytes).unwrap();
            let h = f.header;
            assert_eq!(
                u64::from(h.point_count),
                f.parameter("POINT", "USED").unwrap().first_count().unwrap()
            );
            assert_eq!(h.scale, f.scale);
            assert_eq!(f64::from(h.frame_rate), f.rate_hz);
            let analog_rate = f.parameter("ANALOG", "RATE").unwrap().first_f64().unwrap();
            assert_eq!(
                f64::from(h.analog_samples_per_frame),
                analog_rate / f.rate_hz,
                "header word 10 must be ANALOG:RATE / POINT:RATE"
            );
            let used = f
                .parameter("ANALOG", "USED")
                .unwrap()
                .first_count()
                .unwrap();
            assert_eq!(
                u64::from(h.analog_per_frame),
                used * u64::from(h.analog_samples_per_frame)
            );
            assert_eq!(
                u64::from(h.data_block),
                f.parameter("POINT", "DATA_START")
                    .unwrap()
                    .first_count()
                    .unwrap()
            );
            let desc = f
                .parameter("POINT", "DESCRIPTIONS")
                .expect("POINT:DESCRIPTIONS");
            assert_eq!(desc.dims.get(1).copied(), Some(s.marker_count()));
            // Residuals: measured > 0, computed 0, missing -1.
            let r = &f.residuals;
            assert!(r[0] > 0.0 && r[2] > 0.0 && r[3] > 0.0, "{r:?}");
            assert_eq!((r[1], r[4]), (0.0, -1.0));
            // The measured residual word has both bytes set (ezc3d reads the high one).
            let word_off = usize::from(h.data_block - 1) * 512
                + if matches!(format, PointFormat::Float) {
                    12
                } else {
                    6
                };
            let word = if matches!(format, PointFormat::Float) {
                p.f32_from(bytes[word_off..word_off + 4].try_into().unwrap()) as i32
            } else {
                i32::from(p.i16_from(bytes[word_off..word_off + 2].try_into().unwrap()))
            };
            assert_eq!(word, 0x0101);
            let back = f.to_sequence(None).unwrap();
            assert!(back.is_computed(0, 1) && !back.is_computed(0, 0));
        }
    }
}

/// Issue 14 item 6: above 2^24 frames `POINT:LONG_FRAMES` (a float) cannot
/// hold the count; the 32-bit TRIAL fields can and win.
#[test]
fn frame_counts_above_2_pow_24_come_from_the_trial_fields() {
    for n in [(1u32 << 24) + 1, (1 << 24) + 3, (1 << 25) + 1] {
        let pair = |v: u32| vec![(v & 0xffff) as u16 as i16, (v >> 16) as u16 as i16];
        let groups = [
            Group {
                id: 1,
                name: "POINT".into(),
                description: String::new(),
                locked: false,
                parameters: vec![
                    Parameter::new("USED", vec![], ParameterData::Int16(vec![0])),
                    Parameter::new("FRAMES", vec![], ParameterData::Int16(vec![-1])),
                    Parameter::new("LONG_FRAMES", vec![], ParameterData::Float(vec![n as f32])),
                    Parameter::new("RATE", vec![], ParameterData::Float(vec![100.0])),
                ],
            },
            Group {
                id: 3,
                name: "TRIAL".into(),
                description: String::new(),
                locked: false,
                parameters: vec![
                    Parameter::new("ACTUAL_START_FIELD", vec![2], ParameterData::Int16(pair(1))),
                    Parameter::new("ACTUAL_END_FIELD", vec![2], ParameterData::Int16(pair(n))),
                ],
            },
        ];
        assert_ne!(n as f32 as u32, n, "the float cannot hold {n}");
        let f = read(&file_with_groups(&groups, Processor::Intel)).unwrap();
        assert_eq!(f.frames_claimed, u64::from(n));
    }
}

/// The `round_trip` fuzz finding of session 3 (flags [true, true, false,
/// false] read back as others): a file whose analog channels are given by
/// header words 3 and 10 alone (no ANALOG group) was rewritten with its
/// analog samples after each frame's points but with the writer's default
/// ANALOG:USED = 0, so the next read took frames 16 bytes long instead of
/// 24 and read points out of the analog samples.
#[test]
fn analog_channels_of_the_header_alone_are_rewritten_with_analog_used() {
    let p = Processor::Intel;
    let groups = vec![Group {
        id: 1,
        name: "POINT".into(),
        description: String::new(),
        locked: false,
        parameters: vec![
            Parameter::new("USED", vec![], ParameterData::Int16(vec![1])),
            Parameter::new("SCALE", vec![], ParameterData::Float(vec![-1.0])),
            Parameter::new("RATE", vec![], ParameterData::Float(vec![50.0])),
        ],
    }];
    let mut b = file_with_groups(&groups, p);
    // Header: 1 point, 2 analog values per frame, 1 analog sample per
    // frame, frames 1 to 4, float.
    b[2..4].copy_from_slice(&p.i16_to(1));
    b[4..6].copy_from_slice(&p.i16_to(2));
    b[6..8].copy_from_slice(&p.i16_to(1));
    b[8..10].copy_from_slice(&p.i16_to(4));
    b[12..16].copy_from_slice(&p.f32_to(-1.0).unwrap());
    b[18..20].copy_from_slice(&p.i16_to(1));
    // Frames 0 and 1 computed (residual 0), 2 and 3 measured (0x0101).
    for (f, r) in [0.0f32, 0.0, 257.0, 257.0].into_iter().enumerate() {
        for v in [f as f32, 1.0, 2.0, r, 7.0, 8.0] {
            b.extend_from_slice(&p.f32_to(v).unwrap());
        }
    }
    let first = read(&b).unwrap();
    assert_eq!(
        (first.analog_channels, first.analog_samples_per_frame),
        (2, 1)
    );
    let s1 = first.to_sequence(None).unwrap();
    let flags = |s: &MarkerSequence| {
        (0..s.frame_count())
            .map(|f| s.is_computed(f, 0))
            .collect::<Vec<_>>()
    };
    assert_eq!(flags(&s1), [true, true, false, false]);
    let (bytes, dropped) =
        encode_with(&s1, &WriteOptions::default(), Some(&first.extras())).unwrap();
    assert!(dropped.is_empty(), "{dropped:?}");
    let second = read(&bytes).unwrap();
    assert_eq!(
        (second.analog_channels, second.analog_samples_per_frame),
        (2, 1)
    );
    assert_eq!(second.analog, first.analog);
    let s2 = second.to_sequence(None).unwrap();
    assert_eq!(s2.samples(), s1.samples());
    assert_eq!(flags(&s2), flags(&s1));
}
