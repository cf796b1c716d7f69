//! Writes the seed corpora of the fuzz targets (`fuzz/`): small files of every
//! format made from `fixtures/`, the bad-input corpus, and every C3D processor
//! and point format.
//!
//! ```text
//! cargo run -p handpose-io --example fuzz_seeds -- fuzz/corpus
//! ```
//!
//! One folder per target: `c3d`, `tsv`, `trc`, `csv_long`, `model_json`,
//! `truth_json`, `markerset_ron`, `tables`, `round_trip` (the round-trip
//! target takes a format byte, then the file).

use std::path::{Path, PathBuf};

use handpose_io::c3d::{self, PointFormat, Processor, WriteOptions};
use handpose_io::tables::{JointTable, MarkerEstimate, MarkerTable};
use handpose_io::{csv_long, model_json, read_markers, trc, tsv};
use handpose_kinematics::{HandModel, MarkerSet, Posture};
use handpose_markers::MarkerSequence;

fn put(dir: &Path, target: &str, name: &str, bytes: &[u8]) {
    let d = dir.join(target);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join(name), bytes).unwrap();
}

fn main() {
    let out = PathBuf::from(std::env::args().nth(1).expect("usage: fuzz_seeds OUT_DIR"));
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    // A small piece of the real excerpt: 12 frames, 21 markers, with a computed sample.
    let excerpt =
        read_markers(&root.join("fixtures/hand_embodiment/recording_excerpt.tsv")).unwrap();
    let mut small = excerpt
        .slice(0..12)
        .unwrap()
        .select(&["hand_top", "thumb_tip", "index_tip"])
        .unwrap();
    small.set_sample(3, 1, None, false).unwrap();
    small.set_sample(4, 2, Some([1.0, 2.0, 3.0]), true).unwrap();
    let mut gaps = MarkerSequence::new(vec!["a".into(), "b".into()], 100.0).unwrap();
    gaps.push_frame(&[Some([0.0, 0.0, 0.0]), None]).unwrap();
    gaps.push_frame(&[None, Some([1.5, -2.0, 3e3])]).unwrap();
    for (stem, seq) in [("excerpt12", &small), ("gaps", &gaps)] {
        let mut b = Vec::new();
        tsv::write(&mut b, seq).unwrap();
        put(&out, "tsv", &format!("{stem}.tsv"), &b);
        let mut rt = vec![1u8];
        rt.extend_from_slice(&b);
        put(&out, "round_trip", &format!("{stem}.tsv"), &rt);
        let mut b = Vec::new();
        trc::write(&mut b, seq, "seed.trc").unwrap();
        put(&out, "trc", &format!("{stem}.trc"), &b);
        let mut rt = vec![2u8];
        rt.extend_from_slice(&b);
        put(&out, "round_trip", &format!("{stem}.trc"), &rt);
        let mut b = Vec::new();
        csv_long::write(&mut b, seq).unwrap();
        put(&out, "csv_long", &format!("{stem}.csv"), &b);
        let mut rt = vec![3u8];
        rt.extend_from_slice(&b);
        put(&out, "round_trip", &format!("{stem}.csv"), &rt);
        for p in Processor::ALL {
            for (fname, format) in [
                ("float", PointFormat::Float),
                ("int", PointFormat::Integer { scale: 0.1 }),
            ] {
                let b = c3d::encode(
                    seq,
                    &WriteOptions {
                        processor: p,
                        format,
                    },
                )
                .unwrap();
                let name = format!("{stem}-{p:?}-{fname}.c3d");
                put(&out, "c3d", &name, &b);
                let mut rt = vec![0u8];
                rt.extend_from_slice(&b);
                put(&out, "round_trip", &name, &rt);
            }
        }
    }
    // The bad-input corpus (small files only).
    for e in std::fs::read_dir(root.join("crates/io/tests/bad")).unwrap() {
        let p = e.unwrap().path();
        let b = std::fs::read(&p).unwrap();
        if b.len() > 20_000 {
            continue;
        }
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        let target = match p.extension().and_then(|x| x.to_str()) {
            Some("c3d") => "c3d",
            Some("tsv") => "tsv",
            Some("trc") => "trc",
            Some("csv") => "csv_long",
            _ => continue,
        };
        put(&out, target, &name, &b);
    }
    // MODEL.json, TRUTH.json, marker sets.
    let model = HandModel::average_right();
    let set = MarkerSet::builtin("glove13").unwrap();
    let json = model_json::to_json_string(&model, Some(&set), None).unwrap();
    put(&out, "model_json", "average_glove13.json", json.as_bytes());
    let json = model_json::to_json_string(&model, None, None).unwrap();
    put(&out, "model_json", "average.json", json.as_bytes());
    let truth =
        model_json::truth_to_json_string(&model, Some(&set), 100.0, &[Posture::default(); 2])
            .unwrap();
    put(&out, "truth_json", "two_frames.json", truth.as_bytes());
    for e in std::fs::read_dir(root.join("fixtures/markersets")).unwrap() {
        let p = e.unwrap().path();
        put(
            &out,
            "markerset_ron",
            &p.file_name().unwrap().to_string_lossy(),
            &std::fs::read(&p).unwrap(),
        );
    }
    // Result tables (first byte: 0 joints.csv, 1 markers.csv).
    let joints = JointTable {
        names: vec!["index_mcp_flex".into(), "thumb_cmc_abd".into()],
        rate_hz: 100.0,
        rows: vec![vec![1.5, f64::NAN], vec![2.0, -3.25]],
    };
    let mut b = vec![0u8];
    joints.write(&mut b).unwrap();
    put(&out, "tables", "joints.csv", &b);
    let markers = MarkerTable {
        names: vec!["tip".into(), "base".into()],
        rate_hz: 100.0,
        frames: vec![
            vec![
                MarkerEstimate::Observed([1.0, 2.0, 3.0]),
                MarkerEstimate::Missing,
            ],
            vec![
                MarkerEstimate::Predicted([1.0, 2.0, 3.5]),
                MarkerEstimate::Observed([4.0, 5.0, 6.0]),
            ],
        ],
    };
    let mut b = vec![1u8];
    markers.write(&mut b).unwrap();
    put(&out, "tables", "markers.csv", &b);
    println!("seeds in {}", out.display());
}
