//! Writer benchmarks: the text outputs of `handpose track` and `handpose fill`, rendered into
//! memory (no file system), on the real recording where it is present (../shared/data, 6000
//! frames × 21 markers), else on the vendored 800-frame excerpt.
//!
//! - `tsv`, `trc`, `csv`: the recording's markers written back (QTM TSV, OpenSim TRC, long
//!   CSV): measured samples with three decimals;
//! - `markers_csv`: `markers.csv` of the same samples, every one observed;
//! - `joints_csv`: `joints.csv` of 27 full-precision (17-digit) angles per frame, from a
//!   fixed-seed generator — the joint tables' and the BVH's kind of number.
//!
//! Run: `cargo bench -p handpose-io --bench writers -- --warm-up-time 1 --measurement-time 3`.
//! History: docs/benchmarks.md ("The whole job on the real recording").

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use handpose_io::tables::{JointTable, MarkerEstimate, MarkerTable};
use handpose_io::{csv_long, read_markers, trc, tsv};

const SHARED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data");
const EXCERPT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../fixtures/hand_embodiment/recording_excerpt.tsv"
);

fn input() -> (&'static str, PathBuf) {
    let real = Path::new(SHARED).join("hand_embodiment/recording.tsv");
    if real.exists() {
        ("real_6000_frames", real)
    } else {
        ("excerpt_800_frames", PathBuf::from(EXCERPT))
    }
}

fn writers(c: &mut Criterion) {
    let (label, path) = input();
    let seq = read_markers(&path).unwrap();
    let mut g = c.benchmark_group("write");
    g.throughput(Throughput::Elements(seq.frame_count() as u64));
    let mut buf: Vec<u8> = Vec::with_capacity(8 << 20);
    g.bench_with_input(BenchmarkId::new("tsv", label), &seq, |b, s| {
        b.iter(|| {
            buf.clear();
            tsv::write(&mut buf, black_box(s)).unwrap();
        })
    });
    g.bench_with_input(BenchmarkId::new("trc", label), &seq, |b, s| {
        b.iter(|| {
            buf.clear();
            trc::write(&mut buf, black_box(s), "x.trc").unwrap();
        })
    });
    g.bench_with_input(BenchmarkId::new("csv", label), &seq, |b, s| {
        b.iter(|| {
            buf.clear();
            csv_long::write(&mut buf, black_box(s)).unwrap();
        })
    });
    let markers = MarkerTable {
        names: seq.names().to_vec(),
        rate_hz: seq.rate_hz(),
        frames: seq
            .frames()
            .map(|f| {
                f.iter()
                    .map(|s| s.map_or(MarkerEstimate::Missing, MarkerEstimate::Observed))
                    .collect()
            })
            .collect(),
    };
    g.bench_with_input(BenchmarkId::new("markers_csv", label), &markers, |b, t| {
        b.iter(|| {
            buf.clear();
            black_box(t).write(&mut buf).unwrap();
        })
    });
    // Angles in degrees with all 17 digits (a 64-bit LCG, fixed seed).
    let mut state: u64 = 0x5EED;
    let mut next = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64 * 180.0 - 90.0
    };
    let joints = JointTable {
        names: (0..27).map(|i| format!("dof{i}")).collect(),
        rate_hz: seq.rate_hz(),
        rows: (0..seq.frame_count())
            .map(|_| (0..27).map(|_| next()).collect())
            .collect(),
    };
    g.bench_with_input(BenchmarkId::new("joints_csv", label), &joints, |b, t| {
        b.iter(|| {
            buf.clear();
            black_box(t).write(&mut buf).unwrap();
        })
    });
    g.finish();
}

criterion_group!(benches, writers);
criterion_main!(benches);
