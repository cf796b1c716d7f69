//! The vendored excerpt of the real recording (fixtures/hand_embodiment), which
//! end-to-end tests use without ../shared. Frames and gaps as its SOURCE.md says.

use std::path::Path;

use handpose_io::{Format, ReadOptions, read_markers, read_markers_from, write_markers};

const EXCERPT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../fixtures/hand_embodiment/recording_excerpt.tsv"
);

#[test]
fn excerpt_reads_with_expected_gaps() {
    let seq = read_markers(Path::new(EXCERPT)).unwrap();
    assert_eq!(seq.frame_count(), 800);
    assert_eq!(seq.marker_count(), 21);
    assert_eq!(seq.rate_hz(), 100.0);
    assert_eq!(seq.first_frame_in_file(), 3001);
    let gaps = |n: &str| seq.gap_intervals(seq.marker_index(n).unwrap());
    // QTM frames 3138-3155, 3421-3436, 3683-3704 (0-based in the excerpt: minus 3001).
    assert_eq!(gaps("thumb_tip"), vec![137..155, 420..436, 682..704]);
    assert_eq!(gaps("middle_tip"), vec![126..173]);
    assert_eq!(gaps("ring_tip"), vec![128..170]);
    for (i, n) in seq.names().iter().enumerate() {
        if !["thumb_tip", "middle_tip", "ring_tip"].contains(&n.as_str()) {
            assert!(seq.gap_intervals(i).is_empty(), "{n}");
        }
    }
    // First row of the excerpt (QTM frame 3001), hand_top.
    assert_eq!(seq.sample(0, 0).map(|p| p[0]), Some(147.414));
}

#[test]
fn excerpt_rows_match_the_full_recording() {
    let full = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/hand_embodiment/recording.tsv"
    ));
    if !full.exists() {
        println!("skipping: ../shared/data not present");
        return;
    }
    let full = read_markers(full).unwrap();
    let ex = read_markers(Path::new(EXCERPT)).unwrap();
    assert_eq!(full.slice(3000..3800).unwrap(), ex);
}

#[test]
fn excerpt_converts_through_every_format() {
    let seq = read_markers(Path::new(EXCERPT)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for ext in ["tsv", "trc", "csv", "c3d", "CSV"] {
        let p = dir.path().join(format!("x.{ext}"));
        write_markers(&p, &seq).unwrap();
        let back = read_markers(&p).unwrap();
        assert_eq!(back.names(), seq.names());
        assert_eq!(back.frame_count(), seq.frame_count());
        for (a, b) in back.samples().iter().zip(seq.samples()) {
            match (a, b) {
                (Some(a), Some(b)) => {
                    for k in 0..3 {
                        // C3D float form stores f32: relative 6e-8.
                        assert!((a[k] - b[k]).abs() <= 1e-4, "{ext}: {a:?} {b:?}");
                    }
                }
                (None, None) => {}
                _ => panic!("{ext}: missing differs"),
            }
        }
        if ext != "c3d" {
            assert_eq!(back.samples(), seq.samples(), "{ext} is lossless");
        }
    }
}

#[test]
fn units_override_applies_to_tsv() {
    let bytes = std::fs::read(EXCERPT).unwrap();
    let cm = read_markers_from(
        &bytes,
        Format::Tsv,
        &ReadOptions {
            units: Some(handpose_io::LengthUnit::Centimetre),
        },
    )
    .unwrap();
    let x = cm.sample(0, 0).unwrap()[0];
    assert!((x - 1474.14).abs() < 1e-9, "{x}");
}
