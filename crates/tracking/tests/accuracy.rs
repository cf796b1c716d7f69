//! The measured targets on seeded synthetic sequences with ground truth (the figures of
//! `examples/identification.rs`): identification at the SOMA stress level (about 5 % of
//! markers occluded, up to 3 ghosts per frame) and prediction through 300 ms gaps.

mod common;

use handpose_synth::Motion;
use handpose_tracking::{Assignment, TrackerParams};

fn accuracy(set: &str, rate: f64, seconds: f64, assignment: Assignment) -> f64 {
    let (mut c, mut t) = (0, 0);
    for seed in [1u64, 2, 3] {
        let syn = common::soma(set, rate, seconds, seed, Motion::Mixed);
        let config = TrackerParams {
            assignment,
            seed,
            ..TrackerParams::default()
        };
        let est = common::run_unlabeled(&syn, rate, &config);
        let (a, b) = common::identification(&syn, &est);
        c += a;
        t += b;
    }
    c as f64 / t as f64
}

#[test]
fn identification_targets() {
    for set in ["glove13", "lien7"] {
        let hi = accuracy(set, 100.0, 20.0, Assignment::Optimal);
        let lo = accuracy(set, 10.0, 60.0, Assignment::Optimal);
        let greedy_hi = accuracy(set, 100.0, 20.0, Assignment::Greedy);
        println!(
            "{set}: optimal {:.3} % at 100 Hz, {:.3} % at 10 Hz; greedy {:.3} % at 100 Hz",
            100.0 * hi,
            100.0 * lo,
            100.0 * greedy_hi
        );
        assert!(hi >= 0.999, "{set} at 100 Hz: {hi}");
        assert!(lo >= 0.99, "{set} at 10 Hz: {lo}");
        assert!(greedy_hi >= 0.99, "{set} greedy at 100 Hz: {greedy_hi}");
    }
}

#[test]
fn gap_prediction_beats_the_hand_frame_hold() {
    for (rate, seconds) in [(100.0, 20.0), (10.0, 60.0)] {
        let (mut p, mut h, mut n) = (0.0, 0.0, 0usize);
        for seed in [1u64, 2] {
            let syn = common::clean_sequence("glove13", rate, seconds, seed, Motion::Mixed);
            let gap = (0.3 * rate).round() as usize;
            let (samples, hidden) = common::with_tip_gaps(&syn, gap, (rate as usize).max(6));
            let est = common::run_labeled_samples(&syn, &samples, rate, &TrackerParams::default());
            let (ep, eh, c) = common::gap_errors(&syn, &hidden, &samples, &est);
            p += ep * c as f64;
            h += eh * c as f64;
            n += c;
        }
        let (p, h) = (p / n as f64, h / n as f64);
        println!(
            "{rate} Hz, 300 ms gaps: predicted {p:.2} mm, hand-frame hold {h:.2} mm ({n} samples)"
        );
        assert!(n > 100);
        assert!(p < h, "{rate} Hz: predicted {p} mm vs hold {h} mm");
    }
}
