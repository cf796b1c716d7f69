//! The benches' per-frame runner, shared with `examples/frame_cost.rs` (a fixed number of
//! frames, for callgrind instruction counts).

use std::hint::black_box;

use handpose_kinematics::{HandModel, MarkerSet, Side};
use handpose_synth::{Motion, SynthParams, Synthetic, generate, random_scales, subject};
use handpose_tracking::{Tracker, TrackerParams};

const RATE: f64 = 100.0;

/// The benches' seeded synthetic recording of marker set `set` (2000 frames at 100 Hz,
/// `Motion::Mixed`) with `ghosts` distractors per frame.
pub fn recording(set: &str, ghosts: usize) -> Synthetic {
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
pub struct Runner {
    syn: Synthetic,
    tracker: Tracker,
    frame: usize,
    time: f64,
    unlabeled: bool,
}

impl Runner {
    /// A runner of `syn`, unlabeled or labeled, with the tracker's `config`.
    pub fn new(syn: Synthetic, unlabeled: bool, config: TrackerParams) -> Runner {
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

    /// Starts the recording again from its first frame.
    pub fn restart(&mut self) {
        self.tracker.reset();
        self.time += 1.0;
        self.tracker
            .push_labeled(self.time, self.syn.labeled.frame(0))
            .unwrap();
        self.frame = 1;
    }

    /// Tracks the next frame.
    pub fn step(&mut self) {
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
