//! What `handpose track` does besides the tracking, on the real recording (../shared/data,
//! 6000 frames) or, without it, the vendored 800-frame excerpt, tracked labeled with a model
//! calibrated on the file (a calibrated model's digit tables are fitted whenever a hand is
//! compiled from it, about as costly as tracking a thousand frames):
//!
//! - `report`: report.json's content (`pipeline::report`);
//! - `chirality`: the handedness check (the first 200 frames tracked with the model and
//!   its mirror image);
//! - `outputs`: every file of the run into a directory (`pipeline::write_track_outputs`:
//!   joints.csv, joints.mot, markers.csv, pose.bvh, report.json, the four pictures and
//!   markers_filled.tsv, staged and synced).
//!
//! Run: `cargo bench -p handpose --bench track_job -- --warm-up-time 1 --measurement-time 5`.
//! History: docs/benchmarks.md ("The whole job on the real recording").

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{Criterion, criterion_group, criterion_main};
use handpose::kinematics::Side;
use handpose::pipeline::{self, TrackOptions};

const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data");
const EXCERPT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../fixtures/hand_embodiment/recording_excerpt.tsv"
);

fn input() -> PathBuf {
    let real = Path::new(SHARED).join("hand_embodiment/recording.tsv");
    if real.exists() {
        real
    } else {
        PathBuf::from(EXCERPT)
    }
}

fn track_job(c: &mut Criterion) {
    let path = input();
    let file = pipeline::load_marker_file(&path, None).unwrap();
    let seq = pipeline::strip_prefixes(&file.sequence);
    let set = pipeline::resolve_markerset(None, seq.names()).unwrap();
    let cal = pipeline::calibrate(&seq, &set, Side::Right, 0).unwrap();
    let opts = TrackOptions::default();
    let tracked = pipeline::track(&seq, &cal.model, &cal.markerset, &opts, &mut |_| {}).unwrap();
    let report = pipeline::report(&tracked, &seq);
    let filled = pipeline::filled_sequence(&tracked, &seq)
        .and_then(|f| Ok(f.with_names(file.sequence.names().to_vec())?))
        .unwrap();
    let mut g = c.benchmark_group("track_job");
    g.sample_size(10);
    g.bench_function("report", |b| {
        b.iter(|| pipeline::report(black_box(&tracked), &seq))
    });
    g.bench_function("chirality", |b| {
        b.iter(|| {
            pipeline::chirality_warning(black_box(&seq), &cal.model, &cal.markerset, &opts.config)
        })
    });
    let dir = tempfile::tempdir().unwrap();
    g.bench_function("outputs", |b| {
        b.iter(|| {
            let mut r = report.clone();
            pipeline::write_track_outputs(
                &dir.path().join("out"),
                black_box(&tracked),
                &mut r,
                &filled,
                &file.metadata,
                handpose::io::Format::Tsv,
            )
            .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, track_job);
criterion_main!(benches);
