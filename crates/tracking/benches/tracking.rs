//! Per-frame cost of the tracker on seeded synthetic sequences (inputs made up front).
//!
//! `cargo bench -p handpose-tracking -- --warm-up-time 1 --measurement-time 3`
//!
//! Budgets: labeled glove13 (rigid wrist + five digits) ≤ 5 µs; unlabeled glove13 with up
//! to 20 points per frame ≤ 20 µs; labeled lien7 with the modGA wrist search ≤ 1 ms.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use handpose_kinematics::{HandModel, MarkerSet, Side};
use handpose_synth::{Motion, SynthParams, Synthetic, generate, random_scales, subject};
use handpose_tracking::{Tracker, TrackerParams};

const RATE: f64 = 100.0;

fn recording(set: &str, ghosts: usize) -> Synthetic {
    let model = subject(
        &HandModel::average(Side::Right),
        &random_scales(1, handpose_synth::DEFAULT_SCALE_RANGE),
    )
    .unwrap();
    let ms = MarkerSet::builtin(set).unwrap();
    let params = SynthParams {
        seed: 1,
        frames: 2000,
        rate_hz: RATE,
        motion: Motion::Mixed,
        ghosts,
        ..SynthParams::default()
    };
    generate(&model, &ms, &params).unwrap()
}

/// A tracker that runs through the recording frame after frame, restarting at its end.
struct Runner {
    syn: Synthetic,
    tracker: Tracker,
    frame: usize,
    time: f64,
    unlabeled: bool,
}

impl Runner {
    fn new(syn: Synthetic, unlabeled: bool, config: TrackerParams) -> Runner {
        let tracker = Tracker::new(syn.model.clone(), syn.markerset.clone(), config).unwrap();
        let mut r = Runner {
            syn,
            tracker,
            frame: 0,
            time: 0.0,
            unlabeled,
        };
        r.restart();
        r
    }

    fn restart(&mut self) {
        self.tracker.reset();
        self.time += 1.0;
        self.tracker
            .push_labeled(self.time, self.syn.labeled.frame(0))
            .unwrap();
        self.frame = 1;
    }

    fn step(&mut self) {
        if self.frame == self.syn.labeled.frame_count() {
            self.restart();
        }
        self.time += 1.0 / RATE;
        let k = self.frame;
        let e = if self.unlabeled {
            self.tracker
                .push_unlabeled(self.time, &self.syn.unlabeled[k])
                .unwrap()
        } else {
            self.tracker
                .push_labeled(self.time, self.syn.labeled.frame(k))
                .unwrap()
        };
        black_box(e);
        self.frame += 1;
    }
}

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
