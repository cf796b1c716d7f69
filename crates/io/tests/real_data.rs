//! Tests against the real files in `../shared/data` (beside the clone).
//!
//! Reference values are what ezc3d 1.7.2 reads, per ../shared/data/README.md
//! and ../shared/data/c3d-samples/SOURCE.md; the TSV gap counts are those of
//! ../shared/data/README.md ("Real gaps"). The files are GPL-3.0 (C3D) and
//! BSD-3 (TSV): they are read from there, never copied here (except the
//! BSD-3 excerpt in fixtures/, see its SOURCE.md).

use std::path::{Path, PathBuf};

use handpose_io::c3d;
use handpose_io::{read_markers, write_markers};

fn data_dir() -> Option<PathBuf> {
    let p = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"));
    if p.is_dir() {
        Some(p.to_path_buf())
    } else {
        println!("skipping: ../shared/data not present");
        None
    }
}

fn c3d_file(name: &str) -> Option<c3d::C3dFile> {
    let dir = data_dir()?;
    let bytes = std::fs::read(dir.join("c3d-samples").join(name)).unwrap();
    Some(c3d::read(&bytes).unwrap())
}

fn assert_close(got: Option<[f64; 3]>, want: [f64; 3]) {
    let got = got.expect("sample present");
    for k in 0..3 {
        // ezc3d values are given to 3 decimals.
        assert!((got[k] - want[k]).abs() < 5e-4, "{got:?} vs {want:?}");
    }
}

#[test]
fn vicon_c3d_matches_ezc3d() {
    let Some(f) = c3d_file("Vicon.c3d") else {
        return;
    };
    // ezc3d 1.7.2, per ../shared/data/README.md: 51 points, 100 Hz, 580 frames, 305 invalid.
    assert_eq!(f.point_count(), 51);
    assert_eq!(f.rate_hz, 100.0);
    assert_eq!(f.frame_count, 580);
    assert_eq!(f.invalid_count(), 305);
    assert_eq!(f.analog_channels, 38);
    assert_eq!(f.analog_samples_per_frame, 20);
    assert_eq!(f.processor, c3d::Processor::Intel);
    // Zero-dimension parameter (EVENT:LABELS dims [32, 0]).
    let ev = f.parameter("EVENT", "LABELS").unwrap();
    assert_eq!(ev.dims, vec![32, 0]);
    assert!(ev.data.is_empty());
    assert!(f.labels.iter().all(|l| !l.is_empty()));
    let seq = f.to_sequence(None).unwrap();
    assert_eq!(seq.frame_count(), 580);
    assert_eq!(seq.marker_count(), 51);
    for name in ["Daphnee:WRIST", "Daphnee:INDEX"] {
        assert!(
            seq.marker_index(name).is_some(),
            "{name} in {:?}",
            seq.names()
        );
    }
}

#[test]
fn qualisys_c3d_matches_ezc3d() {
    let Some(f) = c3d_file("Qualisys.c3d") else {
        return;
    };
    // ezc3d 1.7.2, per ../shared/data/README.md: 55 points, 200 Hz, 340 frames, first frame 705.
    assert_eq!(f.point_count(), 55);
    assert_eq!(f.rate_hz, 200.0);
    assert_eq!(f.frame_count, 340);
    assert_eq!(f.first_frame, 705);
    assert_eq!(f.analog_channels, 69);
    let i = f.labels.iter().position(|l| l == "L_IAS").unwrap();
    // ezc3d 1.7.2: L_IAS at frame index 0 is (-220.123, 306.425, 846.336) mm.
    assert_close(f.point(0, i), [-220.123, 306.425, 846.336]);
    let seq = f.to_sequence(None).unwrap();
    assert_eq!(seq.first_frame_in_file(), 705);
    assert_close(seq.sample(0, i), [-220.123, 306.425, 846.336]);
}

#[test]
fn optotrak_c3d_matches_ezc3d() {
    let Some(f) = c3d_file("Optotrak.c3d") else {
        return;
    };
    // ezc3d 1.7.2, per ../shared/data/README.md: 54 points, 30 Hz, 29 frames, 59 invalid.
    // (The README says POINT:FRAMES is 29; in the file it is 1149 like the header's last
    // frame. The data section holds 29 frames, which is what ezc3d reads.)
    assert_eq!(f.header.last_frame, 1149);
    assert_eq!(
        f.parameter("POINT", "FRAMES").unwrap().first_count(),
        Some(1149)
    );
    assert_eq!(f.frames_claimed, 1149);
    assert_eq!(f.point_count(), 54);
    assert_eq!(f.rate_hz, 30.0);
    assert_eq!(f.frame_count, 29);
    assert_eq!(f.invalid_count(), 59);
    let i = f.labels.iter().position(|l| l == "Marker_1").unwrap();
    // ezc3d 1.7.2: Marker_1 at frame index 14 is (317.793, 339.352, -418.310) mm.
    assert_close(f.point(14, i), [317.793, 339.352, -418.310]);
}

#[test]
fn real_c3d_files_survive_write_and_read_in_every_processor_format() {
    let Some(f) = c3d_file("Qualisys.c3d") else {
        return;
    };
    let seq = f.to_sequence(None).unwrap();
    for p in c3d::Processor::ALL {
        let opts = c3d::WriteOptions {
            processor: p,
            format: c3d::PointFormat::Float,
        };
        let back = c3d::read(&c3d::encode(&seq, &opts).unwrap()).unwrap();
        assert_eq!(back.to_sequence(None).unwrap(), seq, "{p:?}");
    }
}

#[test]
fn real_tsv_has_documented_gaps() {
    let Some(dir) = data_dir() else { return };
    let path = dir.join("hand_embodiment/recording.tsv");
    let seq = read_markers(&path).unwrap();
    // ../shared/data/README.md: 100 Hz, 6000 frames, 21 markers; thumb_tip 17 gaps
    // (493 frames, longest 57), middle_tip 2 (47, 31), ring_tip 1 (42), others complete.
    assert_eq!(seq.rate_hz(), 100.0);
    assert_eq!(seq.frame_count(), 6000);
    assert_eq!(seq.marker_count(), 21);
    assert_eq!(seq.first_frame_in_file(), 1);
    let g = |n: &str| seq.gap_stats(seq.marker_index(n).unwrap());
    assert_eq!(g("thumb_tip").gaps, 17);
    assert_eq!(g("thumb_tip").missing_frames, 493);
    assert_eq!(g("thumb_tip").longest_gap, 57);
    assert_eq!(g("middle_tip").gaps, 2);
    assert_eq!(g("middle_tip").missing_frames, 47 + 31);
    assert_eq!(g("ring_tip").gaps, 1);
    assert_eq!(g("ring_tip").longest_gap, 42);
    for (i, n) in seq.names().iter().enumerate() {
        if !["thumb_tip", "middle_tip", "ring_tip"].contains(&n.as_str()) {
            assert_eq!(seq.gap_stats(i).gaps, 0, "{n}");
        }
    }
    assert_eq!(seq.sample(0, 0), Some([110.406, 135.075, 460.584]));
    // Every format carries it unchanged (C3D float: within f32 rounding).
    let tmp = tempfile::tempdir().unwrap();
    for ext in ["tsv", "trc", "csv"] {
        let p = tmp.path().join(format!("r.{ext}"));
        write_markers(&p, &seq).unwrap();
        let back = read_markers(&p).unwrap();
        assert_eq!(back.samples(), seq.samples(), "{ext}");
        assert_eq!(back.names(), seq.names(), "{ext}");
    }
}

/// #9 item 4: TSV to TSV keeps every QTM header field, `TRAJECTORY_TYPES`
/// included (a computed sample makes its marker `Mixed`).
#[test]
fn real_tsv_to_tsv_keeps_the_qtm_header() {
    let Some(dir) = data_dir() else { return };
    let src = dir.join("hand_embodiment/recording.tsv");
    let f = handpose_io::read_marker_file(&src, &Default::default()).unwrap();
    let handpose_io::Metadata::Tsv(header) = &f.metadata else {
        panic!("no TSV metadata");
    };
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("copy.tsv");
    let dropped =
        handpose_io::write_marker_file(&out, &f.sequence, &f.metadata, &Default::default())
            .unwrap();
    assert!(dropped.is_empty(), "{dropped:?}");
    let text_in = std::fs::read_to_string(&src).unwrap();
    let text_out = std::fs::read_to_string(&out).unwrap();
    let header_lines = |t: &str| -> Vec<String> {
        t.lines()
            .take(header.len())
            .map(|l| l.trim_end_matches(['\t', '\r']).to_string())
            .collect()
    };
    // Every header line, byte for byte (TIME_STAMP, NO_OF_CAMERAS, TRAJECTORY_TYPES...).
    assert_eq!(header_lines(&text_out), header_lines(&text_in));
    assert!(text_in.contains("NO_OF_CAMERAS\t7"));
    let back = read_markers(&out).unwrap();
    assert_eq!(back, f.sequence);
    // A gap-filled sample makes its marker Mixed; the others keep their types.
    let mut filled = f.sequence.clone();
    let m = filled.marker_index("thumb_tip").unwrap();
    let gap = filled.gap_intervals(m)[0].start;
    filled
        .set_sample(gap, m, Some([1.0, 2.0, 3.0]), true)
        .unwrap();
    handpose_io::write_marker_file(&out, &filled, &f.metadata, &Default::default()).unwrap();
    let g = handpose_io::tsv::parse_file(&std::fs::read_to_string(&out).unwrap(), None).unwrap();
    let types = g.header_values("TRAJECTORY_TYPES").unwrap();
    let old = f_types(header);
    for (i, t) in types.iter().enumerate() {
        if i == m {
            assert_eq!(t, "Mixed");
        } else {
            assert_eq!(t, &old[i]);
        }
    }
    // To another format: the fields that cannot go are named.
    let dropped = handpose_io::write_marker_file(
        &tmp.path().join("x.trc"),
        &f.sequence,
        &f.metadata,
        &Default::default(),
    )
    .unwrap();
    assert!(dropped[0].contains("TIME_STAMP"), "{dropped:?}");
}

fn f_types(header: &[(String, Vec<String>)]) -> Vec<String> {
    header
        .iter()
        .find(|(k, _)| k == "TRAJECTORY_TYPES")
        .map(|(_, v)| v.clone())
        .unwrap()
}

/// #9 item 5: C3D to C3D carries analog channels and every parameter group.
#[test]
fn real_c3d_to_c3d_carries_analog_and_groups() {
    let Some(dir) = data_dir() else { return };
    let tmp = tempfile::tempdir().unwrap();
    for name in ["Vicon.c3d", "Qualisys.c3d", "Optotrak.c3d"] {
        let src = dir.join("c3d-samples").join(name);
        let f = handpose_io::read_marker_file(&src, &Default::default()).unwrap();
        let out = tmp.path().join(name);
        let dropped =
            handpose_io::write_marker_file(&out, &f.sequence, &f.metadata, &Default::default())
                .unwrap();
        assert!(dropped.is_empty(), "{name}: {dropped:?}");
        let a = c3d::read(&std::fs::read(&src).unwrap()).unwrap();
        let b = c3d::read(&std::fs::read(&out).unwrap()).unwrap();
        assert_eq!(b.analog_channels, a.analog_channels, "{name}");
        assert_eq!(
            b.analog_samples_per_frame, a.analog_samples_per_frame,
            "{name}"
        );
        assert_eq!(b.analog, a.analog, "{name}");
        assert_eq!(b.to_sequence(None).unwrap(), f.sequence, "{name}");
        for g in &a.groups {
            if g.name.is_empty() {
                continue;
            }
            let h = b
                .group(&g.name)
                .unwrap_or_else(|| panic!("{name}: group {} lost", g.name));
            let derived = [
                "USED",
                "RATE",
                "SCALE",
                "DATA_START",
                "FRAMES",
                "LONG_FRAMES",
                "UNITS",
                "ACTUAL_START_FIELD",
                "ACTUAL_END_FIELD",
            ];
            for p in &g.parameters {
                if derived.contains(&p.name.as_str()) || p.name.starts_with("LABELS") {
                    continue;
                }
                let q = h
                    .parameter(&p.name)
                    .unwrap_or_else(|| panic!("{name}: {}:{} lost", g.name, p.name));
                assert_eq!(q.data, p.data, "{name}: {}:{}", g.name, p.name);
            }
        }
    }
    // Vicon: 38 analog channels x 11 600 samples.
    let v = c3d::read(&std::fs::read(tmp.path().join("Vicon.c3d")).unwrap()).unwrap();
    assert_eq!(v.analog_channels, 38);
    assert_eq!(v.analog.len(), 38 * 11_600);
    // A sliced take cannot keep the analog data: it says so.
    let f = handpose_io::read_marker_file(&dir.join("c3d-samples/Vicon.c3d"), &Default::default())
        .unwrap();
    let part = f.sequence.slice(10..20).unwrap();
    let dropped = handpose_io::write_marker_file(
        &tmp.path().join("part.c3d"),
        &part,
        &f.metadata,
        &Default::default(),
    )
    .unwrap();
    assert!(
        dropped.iter().any(|d| d.starts_with("38 analog channels")),
        "{dropped:?}"
    );
    // Optotrak is truncated: the read says so.
    let o =
        handpose_io::read_marker_file(&dir.join("c3d-samples/Optotrak.c3d"), &Default::default())
            .unwrap();
    assert_eq!(
        o.warnings,
        ["truncated c3d: the data section holds 29 of the 1149 frames the file claims"]
    );
}
