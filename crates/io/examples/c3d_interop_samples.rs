//! Writes the C3D files that `tests/python/check_c3d.py` loads in the `c3d`
//! Python package and ezc3d, each beside a long CSV (with `status`) of the
//! values it must hold.
//!
//! ```text
//! cargo run -p handpose-io --example c3d_interop_samples -- OUT_DIR
//! ```
//!
//! Files: `synthetic-float.c3d` and `synthetic-int.c3d` (gaps, a missing last
//! marker, computed samples), `excerpt.c3d` (the real-recording excerpt of
//! `fixtures/`), and, when `../shared/data/c3d-samples` is present, each
//! vendor file converted C3D to C3D with its analog data and parameter
//! groups (`vendor-<name>`, its source path in `vendor-<name>.source`).

use std::path::{Path, PathBuf};

use handpose_io::c3d::{self, PointFormat, WriteOptions};
use handpose_io::{read_markers, write_markers};
use handpose_markers::MarkerSequence;

fn synthetic() -> MarkerSequence {
    let names = ["thumb_tip", "index_tip", "middle_tip", "hand_top"];
    let mut s = MarkerSequence::new(names.iter().map(|n| n.to_string()).collect(), 120.0).unwrap();
    for f in 0..40 {
        let t = f as f64 / 120.0;
        let frame: Vec<_> = (0..names.len())
            .map(|m| {
                let v = [100.0 * m as f64 + t, -50.0 + 3.0 * t, 800.25 - t * m as f64];
                // Gaps, including the last marker of a row.
                let gap = (m == 3 && (10..15).contains(&f)) || (m == 1 && f % 9 == 4);
                (!gap).then_some(v)
            })
            .collect();
        s.push_frame(&frame).unwrap();
    }
    // Computed samples (gap-filled) in the gaps of marker 1.
    for f in [4, 13, 22] {
        s.set_sample(f, 1, Some([100.0, -50.0, 800.0]), true)
            .unwrap();
    }
    s
}

fn write_pair(dir: &Path, stem: &str, seq: &MarkerSequence, opts: &WriteOptions) {
    let c3d_path = dir.join(format!("{stem}.c3d"));
    let bytes = c3d::encode(seq, opts).unwrap();
    std::fs::write(&c3d_path, bytes).unwrap();
    // The expected values are what we read back (f32 / integer rounding included).
    let back = read_markers(&c3d_path).unwrap();
    write_markers(&dir.join(format!("{stem}.csv")), &back).unwrap();
    println!("{}", c3d_path.display());
}

fn main() {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .expect("usage: c3d_interop_samples OUT_DIR"),
    );
    std::fs::create_dir_all(&dir).unwrap();
    let s = synthetic();
    write_pair(&dir, "synthetic-float", &s, &WriteOptions::default());
    write_pair(
        &dir,
        "synthetic-int",
        &s,
        &WriteOptions {
            format: PointFormat::Integer { scale: 0.05 },
            ..WriteOptions::default()
        },
    );
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let excerpt =
        read_markers(&root.join("fixtures/hand_embodiment/recording_excerpt.tsv")).unwrap();
    write_pair(&dir, "excerpt", &excerpt, &WriteOptions::default());
    let vendor = root.join("../shared/data/c3d-samples");
    for name in ["Vicon.c3d", "Qualisys.c3d", "Optotrak.c3d"] {
        let src = vendor.join(name);
        if !src.is_file() {
            println!("skipping {name}: {} not present", src.display());
            continue;
        }
        let out = dir.join(format!("vendor-{name}"));
        // C3D to C3D with the source's groups and analog data.
        let file = handpose_io::read_marker_file(&src, &Default::default()).unwrap();
        let dropped = handpose_io::write_marker_file(
            &out,
            &file.sequence,
            &file.metadata,
            &WriteOptions::default(),
        )
        .unwrap();
        assert!(dropped.is_empty(), "{name}: {dropped:?}");
        std::fs::write(
            out.with_extension("source"),
            src.to_string_lossy().as_bytes(),
        )
        .unwrap();
        let back = read_markers(&out).unwrap();
        write_markers(&out.with_extension("csv"), &back).unwrap();
        println!("{}", out.display());
    }
}
