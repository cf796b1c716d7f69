//! Reader benchmarks: one per format, on real data where it is present.
//!
//! - `tsv`: the real 3.1 MB QTM recording (../shared/data), else the vendored
//!   800-frame excerpt;
//! - `c3d`: the Vicon sample (../shared/data, 2.2 MB: 51 points × 580 frames
//!   and 38 analog channels, kept since the C3D to C3D carry-through), when present;
//! - `trc`, `csv`: files written from the excerpt into a temporary directory.
//!
//! Run: `cargo bench -p handpose-io -- --warm-up-time 1 --measurement-time 3`.
//!
//! History (2 shared cores, median of criterion's estimate):
//! - 2026-12, first version: tsv real 6000 frames (3.1 MB) 18.5 ms from bytes,
//!   19.0 ms from the path; c3d Vicon 1.0 ms; excerpt (800 frames) trc 2.7 ms,
//!   csv 3.2 ms, c3d 0.49 ms.
//! - 2026-12-15, frame/time/plausibility checks, C3D analog kept: tsv real
//!   13.4 ms from bytes, 14.7 ms from the path; c3d Vicon 1.84 ms; excerpt
//!   trc 1.89 ms, csv 3.02 ms, c3d 0.36 ms.

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use handpose_io::{c3d, read_markers, tsv, write_markers};

const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data");
const EXCERPT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../fixtures/hand_embodiment/recording_excerpt.tsv"
);

fn tsv_input() -> (&'static str, PathBuf) {
    let real = Path::new(SHARED).join("hand_embodiment/recording.tsv");
    if real.exists() {
        ("real_6000_frames", real)
    } else {
        ("excerpt_800_frames", PathBuf::from(EXCERPT))
    }
}

fn readers(c: &mut Criterion) {
    let mut g = c.benchmark_group("read");

    let (label, path) = tsv_input();
    let bytes = std::fs::read(&path).unwrap();
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_with_input(BenchmarkId::new("tsv_bytes", label), &bytes, |b, bytes| {
        b.iter(|| tsv::from_bytes(black_box(bytes)).unwrap())
    });
    g.bench_with_input(BenchmarkId::new("tsv_path", label), &path, |b, p| {
        b.iter(|| read_markers(black_box(p)).unwrap())
    });

    let vicon = Path::new(SHARED).join("c3d-samples/Vicon.c3d");
    if vicon.exists() {
        let bytes = std::fs::read(&vicon).unwrap();
        g.throughput(Throughput::Bytes(bytes.len() as u64));
        g.bench_with_input(
            BenchmarkId::new("c3d_bytes", "vicon"),
            &bytes,
            |b, bytes| {
                b.iter(|| {
                    c3d::read(black_box(bytes))
                        .unwrap()
                        .to_sequence(None)
                        .unwrap()
                })
            },
        );
    } else {
        println!("skipping c3d: ../shared/data not present");
    }

    let seq = read_markers(Path::new(EXCERPT)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for ext in ["trc", "csv", "c3d"] {
        let p = dir.path().join(format!("excerpt.{ext}"));
        write_markers(&p, &seq).unwrap();
        let len = std::fs::metadata(&p).unwrap().len();
        g.throughput(Throughput::Bytes(len));
        g.bench_with_input(
            BenchmarkId::new(format!("{ext}_path"), "excerpt_800_frames"),
            &p,
            |b, p| b.iter(|| read_markers(black_box(p)).unwrap()),
        );
    }
    g.finish();
}

criterion_group!(benches, readers);
criterion_main!(benches);
