//! Per-frame cost of the tracker on seeded synthetic sequences (inputs made up front).
//!
//! `cargo bench -p handpose-tracking -- --warm-up-time 1 --measurement-time 3`
//!
//! Budgets: labeled glove13 (rigid wrist + five digits) ≤ 5 µs; unlabeled glove13 with up
//! to 20 points per frame ≤ 20 µs; labeled lien7 with the modGA wrist search ≤ 1 ms.

mod runner;

use criterion::{Criterion, criterion_group, criterion_main};
use handpose_tracking::TrackerParams;
use runner::{Runner, recording};

fn benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("tracker_per_frame");
    let d = TrackerParams::default;
    let mut labeled = Runner::new(recording("glove13", 0), false, d());
    g.bench_function("labeled_glove13_rigid", |b| b.iter(|| labeled.step()));
    let tip_only = TrackerParams {
        fit_link_markers: false,
        ..d()
    };
    let mut labeled = Runner::new(recording("glove13", 0), false, tip_only);
    g.bench_function("labeled_glove13_rigid_tip_only", |b| {
        b.iter(|| labeled.step())
    });
    let syn = recording("glove13", 7);
    let max_points = syn.unlabeled.iter().map(Vec::len).max().unwrap_or(0);
    let mut unlabeled = Runner::new(syn, true, d());
    g.bench_function(format!("unlabeled_glove13_upto{max_points}points"), |b| {
        b.iter(|| unlabeled.step())
    });
    let mut lien = Runner::new(recording("lien7", 0), false, d());
    g.bench_function("labeled_lien7_genetic_wrist", |b| b.iter(|| lien.step()));
    g.finish();
}

criterion_group!(tracking, benches);
criterion_main!(tracking);

// Results (2 cores shared with other builds, `--warm-up-time 1 --measurement-time 3`):
// labeled_glove13_rigid            4.25–4.9 µs (link-marker least squares, closed-form Jacobian,
//                                  in ~30 % of digit-frames; was 7.0–8.7 µs)
// labeled_glove13_rigid_tip_only   3.4–3.5 µs (the paper's tip-only fit; was 4.4–6.0 µs)
// unlabeled_glove13_upto20points  13.4–14.7 µs (was 16.3–18.9 µs)
// labeled_lien7_genetic_wrist      150 µs (was 156–166 µs)
