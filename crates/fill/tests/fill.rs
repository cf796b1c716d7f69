//! `fill` on the vendored real excerpt (fixtures/hand_embodiment/recording_excerpt.tsv, 800
//! frames at 100 Hz, glove13 and 8 other markers) with gaps cut into it: observed samples
//! are never moved, short gaps never left NaN, long gaps left and listed, and a filled file
//! round-trips through every format with its computed flags.

use std::path::Path;
use std::sync::OnceLock;

use handpose_fill::{FillParams, fill};
use handpose_kinematics::MarkerSet;
use handpose_kinematics::glam::DVec3;
use handpose_markers::MarkerSequence;
use proptest::prelude::*;

fn excerpt() -> &'static MarkerSequence {
    static SEQ: OnceLock<MarkerSequence> = OnceLock::new();
    SEQ.get_or_init(|| {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fixtures/hand_embodiment/recording_excerpt.tsv");
        handpose_io::read_markers(&path).unwrap()
    })
}

fn set() -> MarkerSet {
    MarkerSet::builtin("glove13").unwrap()
}

/// `seq` with marker column `col` removed in `start..start + len` (clipped to the file).
fn cut(seq: &MarkerSequence, cuts: &[(usize, usize, usize)]) -> MarkerSequence {
    let mut out = seq.clone();
    for &(col, start, len) in cuts {
        for k in start..(start + len).min(seq.frame_count()) {
            out.set_sample(k, col, None, false).unwrap();
        }
    }
    out
}

/// Column indices of the set's markers in the excerpt.
fn set_columns(seq: &MarkerSequence) -> Vec<usize> {
    set()
        .markers
        .iter()
        .filter_map(|m| seq.marker_index(&m.name))
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    /// Observed samples are bit-identical after filling, every column outside the set is
    /// untouched, every filled sample is flagged computed and finite, and every gap no
    /// longer than the maximum is filled (none is left NaN).
    #[test]
    fn never_moves_an_observed_sample_and_fills_every_short_gap(
        cuts in prop::collection::vec((0usize..13, 0usize..800, 1usize..60), 1..8),
        max_gap_s in 0.1f64..1.0,
    ) {
        let seq = excerpt();
        let cols = set_columns(seq);
        let cuts: Vec<(usize, usize, usize)> =
            cuts.iter().map(|&(m, s, l)| (cols[m % cols.len()], s, l)).collect();
        let gapped = cut(seq, &cuts);
        let params = FillParams { max_gap_s, ..FillParams::default() };
        let filled = fill(&gapped, &set(), &params).unwrap();
        let out = &filled.sequence;
        prop_assert_eq!(out.names(), gapped.names());
        let max_len = (max_gap_s * seq.rate_hz()).round() as usize;
        for k in 0..gapped.frame_count() {
            for c in 0..gapped.marker_count() {
                let before = gapped.frame(k)[c];
                let after = out.frame(k)[c];
                match before {
                    Some(b) => {
                        let a = after.unwrap();
                        prop_assert!(
                            a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
                            "observed sample moved at frame {k} column {c}"
                        );
                        prop_assert!(!out.is_computed(k, c));
                    }
                    None if !cols.contains(&c) => prop_assert!(after.is_none()),
                    None => {
                        if let Some(a) = after {
                            prop_assert!(a.iter().all(|v| v.is_finite()));
                            prop_assert!(out.is_computed(k, c));
                        }
                    }
                }
            }
        }
        for g in &filled.gaps {
            let col = out.marker_index(&g.marker).unwrap();
            let seen = (0..gapped.frame_count()).any(|k| gapped.frame(k)[col].is_some());
            if g.len <= max_len && seen {
                prop_assert!(g.method.is_some(), "gap {g:?} not filled");
                for k in g.first_frame..g.first_frame + g.len {
                    prop_assert!(out.frame(k)[col].is_some(), "NaN left at {k} in {g:?}");
                }
            }
            if g.len > max_len {
                prop_assert!(g.method.is_none() && g.reason.is_some());
                for k in g.first_frame..g.first_frame + g.len {
                    prop_assert!(out.frame(k)[col].is_none());
                }
            }
        }
    }
}

#[test]
fn a_filled_file_round_trips_through_every_format_with_its_computed_flags() {
    let seq = excerpt();
    let cols = set_columns(seq);
    let gapped = cut(
        seq,
        &[(cols[5], 100, 20), (cols[8], 300, 7), (cols[0], 500, 12)],
    );
    let filled = fill(&gapped, &set(), &FillParams::default()).unwrap();
    let out = &filled.sequence;
    assert_eq!(filled.filled(), filled.gaps.len());
    assert!(out.any_computed());
    let dir = tempfile::tempdir().unwrap();
    for ext in ["c3d", "trc", "tsv", "csv"] {
        let path = dir.path().join(format!("filled.{ext}"));
        handpose_io::write_markers(&path, out).unwrap();
        let file = handpose_io::read_marker_file(&path, &Default::default()).unwrap();
        let back = &file.sequence;
        assert_eq!(back.frame_count(), out.frame_count(), "{ext}");
        // Per sample in C3D (residual 0) and the long CSV (`status` `filled`); per marker in
        // QTM TSV (`TRAJECTORY_TYPES` `Mixed`); TRC has no field for it.
        let per_sample = matches!(ext, "c3d" | "csv");
        if ext == "tsv" {
            let handpose_io::Metadata::Tsv(header) = &file.metadata else {
                panic!("tsv without header")
            };
            let types = &header
                .iter()
                .find(|(k, _)| k == "TRAJECTORY_TYPES")
                .expect("TRAJECTORY_TYPES")
                .1;
            assert_eq!(types.len(), out.marker_count());
            for (c, t) in types.iter().enumerate() {
                let want = if out.computed_count(c) > 0 {
                    "Mixed"
                } else {
                    "Measured"
                };
                assert_eq!(t, want, "tsv: {}", out.names()[c]);
            }
        }
        for c in 0..out.marker_count() {
            let name = &out.names()[c];
            let b = back
                .marker_index(name)
                .unwrap_or_else(|| panic!("{ext}: {name} lost"));
            for k in 0..out.frame_count() {
                if per_sample {
                    assert_eq!(
                        back.is_computed(k, b),
                        out.is_computed(k, c),
                        "{ext}: computed flag of {name} at frame {k}"
                    );
                }
                match (out.frame(k)[c], back.frame(k)[b]) {
                    (Some(p), Some(q)) => {
                        let d = p
                            .iter()
                            .zip(&q)
                            .map(|(x, y)| (x - y).abs())
                            .fold(0.0, f64::max);
                        // TRC and TSV are written with finite decimals, C3D as f32.
                        assert!(d < 0.01, "{ext}: {name} at {k} moved by {d} mm");
                    }
                    (None, None) => {}
                    (p, q) => panic!("{ext}: {name} at {k}: {p:?} became {q:?}"),
                }
            }
        }
    }
}

#[test]
fn bad_parameters_and_a_file_without_the_set_are_one_line_errors() {
    let seq = excerpt();
    let e = fill(
        seq,
        &set(),
        &FillParams {
            max_gap_s: -1.0,
            ..FillParams::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("longest gap"), "{e}");
    for (despike, decay_min) in [(f64::NAN, 6.0), (-1.0, 6.0), (15.0, f64::INFINITY)] {
        let e = fill(
            seq,
            &set(),
            &FillParams {
                despike,
                end_decay_min_frames: decay_min,
                ..FillParams::default()
            },
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("must be finite"), "{e}");
        assert!(!e.contains('\n'));
    }
    let e = fill(
        seq,
        &set(),
        &FillParams {
            co_toggle_r2: f64::NAN,
            ..FillParams::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("R²") && !e.contains('\n'), "{e}");
    let other = seq
        .with_names((0..seq.marker_count()).map(|i| format!("m{i}")).collect())
        .unwrap();
    let e = fill(&other, &set(), &FillParams::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("no marker of the marker set glove13"), "{e}");
    assert!(!e.contains('\n'));
}

/// The gaps of a pass are filled in parallel: on one thread, two and eight the filled file
/// and the report are the same, bit for bit (overlapping gaps, so every pass runs).
#[test]
fn the_fill_is_the_same_on_one_thread_and_on_several() {
    let seq = excerpt();
    let cols = set_columns(seq);
    let cuts: Vec<(usize, usize, usize)> = (0..18)
        .map(|i| {
            (
                cols[(5 * i + 3) % cols.len()],
                40 + 17 * i,
                6 + (7 * i) % 25,
            )
        })
        .collect();
    let gapped = cut(seq, &cuts);
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| fill(&gapped, &set(), &FillParams::default()).unwrap())
    };
    let one = on(1);
    assert!(one.filled() >= 15, "{} gaps filled", one.filled());
    let bits = |f: &handpose_fill::Filled, k: usize, c: usize| {
        f.sequence.frame(k)[c].map(|p| p.map(f64::to_bits))
    };
    for many in [on(2), on(8)] {
        assert_eq!(one.gaps, many.gaps);
        for k in 0..gapped.frame_count() {
            for c in 0..gapped.marker_count() {
                assert_eq!(bits(&one, k, c), bits(&many, k, c), "frame {k} column {c}");
                assert_eq!(
                    one.sequence.is_computed(k, c),
                    many.sequence.is_computed(k, c)
                );
            }
        }
    }
}

/// The full real recording beside the workspace (`../shared/data`), if it is there.
fn full_recording() -> Option<MarkerSequence> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/hand_embodiment/recording.tsv");
    p.exists().then(|| handpose_io::read_markers(&p).unwrap())
}

/// On the real recording the ring and middle tips toggle together (the reconstruction
/// ≈ 9 and 4–6 mm off for 59 frames at 2590–2648, docs/results.md, issue #12, session 19):
/// `track --offline` reads both moved back, the filled file keeps them as recorded, and
/// each is a corrected sample; before, only runs of at most 12 frames were moved.
#[test]
fn the_offline_reading_takes_out_the_toggles_the_ring_and_middle_tips_make_together() {
    let Some(seq) = full_recording() else {
        eprintln!("skipped: ../shared/data/hand_embodiment/recording.tsv is absent");
        return;
    };
    let model = handpose_kinematics::HandModel::average_right();
    let input = handpose_fill::fill_for_tracking(
        &seq,
        &set(),
        &FillParams::with_model(&model, &set()).unwrap(),
        false,
        None,
    )
    .unwrap();
    for (name, least_mm) in [("ring_tip", 6.0), ("middle_tip", 3.0)] {
        let c = seq.marker_index(name).unwrap();
        for k in [2600, 2620, 2640] {
            let raw = DVec3::from_array(seq.sample(k, c).unwrap());
            let read = DVec3::from_array(input.sequence.sample(k, c).unwrap());
            let kept = input.filled.sequence.sample(k, c).unwrap();
            assert!(
                (raw - read).length() > least_mm,
                "{name} {k}: {raw} read {read}"
            );
            assert_eq!(kept, raw.to_array(), "{name} {k}: the filled file keeps it");
            assert!(input.corrected.binary_search(&(k, c)).is_ok(), "{name} {k}");
        }
        // Outside the toggle: as recorded.
        let k = 2700;
        assert_eq!(input.sequence.sample(k, c), seq.sample(k, c), "{name} {k}");
    }
}

/// A back-of-hand marker hidden while the other two are seen: with three palm markers there
/// is then no hand frame, and the fill carries the marker rigidly with the other two
/// (`palm-rigid`). Before, every member held it where the last hand frame put it, and the
/// fill jumped by tens of millimetres at the gap's end (20–56 mm off in 30 frames) while
/// `gaps.csv` said 0.26 mm. Scored beside the natural cubic spline of the marker's own path
/// through 5 seen frames either side (the best of the usual baselines on these gaps).
#[test]
fn a_back_of_hand_marker_is_carried_by_the_other_two_through_its_gap() {
    let seq = excerpt();
    let palm: Vec<usize> = ["hand_top", "hand_left", "hand_right"]
        .iter()
        .map(|n| seq.marker_index(n).unwrap())
        .collect();
    let cuts: Vec<(usize, usize, usize)> = vec![
        (palm[0], 60, 12),
        (palm[1], 150, 30),
        (palm[2], 260, 25),
        (palm[0], 380, 60),
        (palm[1], 520, 8),
        (palm[2], 640, 40),
    ];
    let gapped = cut(seq, &cuts);
    let filled = fill(&gapped, &set(), &FillParams::default()).unwrap();
    let at = |s: &MarkerSequence, k: usize, c: usize| s.frame(k)[c].map(DVec3::from_array);
    let (mut fill_err, mut spline_err, mut n) = (0.0, 0.0, 0usize);
    for &(c, start, len) in &cuts {
        let knots: Vec<usize> = (start - 5..start)
            .chain(start + len..start + len + 5)
            .collect();
        let ts: Vec<f64> = knots.iter().map(|&k| k as f64).collect();
        let ps: Vec<DVec3> = knots.iter().map(|&k| at(seq, k, c).unwrap()).collect();
        let spline = handpose_fill::interp::spline3(&ts, &ps).unwrap();
        for k in start..start + len {
            let truth = at(seq, k, c).unwrap();
            fill_err += (at(&filled.sequence, k, c).unwrap() - truth).length();
            spline_err += (spline.eval(k as f64) - truth).length();
            n += 1;
        }
        let g = filled
            .gaps
            .iter()
            .find(|g| g.first_frame == start && seq.marker_index(&g.marker) == Some(c))
            .unwrap();
        assert!(g.method.is_some(), "{g:?}");
    }
    let (fill_err, spline_err) = (fill_err / n as f64, spline_err / n as f64);
    eprintln!("palm gaps: fill {fill_err:.4} mm, cubic spline {spline_err:.4} mm");
    assert!(fill_err < 0.3, "{fill_err}");
    assert!(fill_err < 0.5 * spline_err, "{fill_err} vs {spline_err}");
}

/// A marker of the set in the file but never observed is listed as one gap over the whole
/// file, left missing with its reason (before, it was not in the report at all, and
/// `handpose fill` said "0 gaps left missing").
#[test]
fn a_marker_never_observed_is_listed_as_missing() {
    let seq = excerpt();
    let tip = seq.marker_index("ring_tip").unwrap();
    let n = seq.frame_count();
    let gapped = cut(seq, &[(tip, 0, n)]);
    let filled = fill(&gapped, &set(), &FillParams::default()).unwrap();
    let listed: Vec<_> = filled
        .gaps
        .iter()
        .filter(|g| g.marker == "ring_tip")
        .collect();
    assert_eq!(listed.len(), 1, "{listed:?}");
    let g = listed[0];
    assert_eq!((g.first_frame, g.len, g.method), (0, n, None));
    assert!(
        g.reason.as_deref().unwrap().starts_with("never observed"),
        "{g:?}"
    );
    assert!((0..n).all(|k| filled.sequence.frame(k)[tip].is_none()));
    // The listing stays sorted by first frame, then set order.
    let firsts: Vec<usize> = filled.gaps.iter().map(|g| g.first_frame).collect();
    assert!(firsts.windows(2).all(|w| w[0] <= w[1]), "{firsts:?}");
}
