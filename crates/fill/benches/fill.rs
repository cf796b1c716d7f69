//! `handpose fill` on the real 6000-frame recording (../shared/data/hand_embodiment/
//! recording.tsv, glove13): the fill alone, and end to end (read the TSV, fill, write a
//! TRC, as the command does); and the zero-phase smoothing of the joint angles per frame.
//! Recorded in docs/benchmarks.md ("Offline filling (issue #12)").
//!
//! ```text
//! cargo bench -p handpose-fill --bench fill
//! ```

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use handpose_fill::{FillParams, fill, smooth_joint_angles};
use handpose_kinematics::{MarkerSet, Posture};

fn recording() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/hand_embodiment/recording.tsv"
    ))
}

fn bench(c: &mut Criterion) {
    let path = recording();
    let Ok(seq) = handpose_io::read_markers(&path) else {
        eprintln!("{}: not found; nothing to bench", path.display());
        return;
    };
    let set = MarkerSet::builtin("glove13").unwrap();
    let params = FillParams::default();
    let mut g = c.benchmark_group("fill");
    g.sample_size(10);
    g.bench_function("fill real recording (6000 frames)", |b| {
        b.iter(|| black_box(fill(&seq, &set, &params).unwrap()))
    });
    let one_pass = FillParams {
        passes: 1,
        ..FillParams::default()
    };
    g.bench_function("fill real recording (6000 frames), one pass", |b| {
        b.iter(|| black_box(fill(&seq, &set, &one_pass).unwrap()))
    });
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("filled.trc");
    g.bench_function("read tsv + fill + write trc (6000 frames)", |b| {
        b.iter(|| {
            let s = handpose_io::read_markers(&path).unwrap();
            let f = fill(&s, &set, &params).unwrap();
            handpose_io::write_markers(&out, &f.sequence).unwrap();
        })
    });
    g.finish();
    let mut g = c.benchmark_group("smooth");
    let postures: Vec<Posture> = (0..6000)
        .map(|k| {
            let mut d = [0.0; 27];
            for (j, v) in d.iter_mut().enumerate().skip(6) {
                *v = (k as f64 * 0.01 * (1.0 + j as f64 * 0.1)).sin() * 0.5;
            }
            Posture::from_dof(&d)
        })
        .collect();
    g.throughput(Throughput::Elements(postures.len() as u64));
    g.bench_function(
        "zero-phase Butterworth of 21 joint angles, per frame",
        |b| {
            b.iter(|| {
                let mut p = postures.clone();
                smooth_joint_angles(p.iter_mut(), 100.0, 6.0).unwrap();
                black_box(p)
            })
        },
    );
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
