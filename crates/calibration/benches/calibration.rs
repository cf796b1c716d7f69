//! Benchmarks of the calibration: all five digits of a 100-frame 10 Hz lien7 grasp
//! (0.5 mm noise, seed 1) on one core (`parallel: false`), and the measure of one digit.
//!
//! Budget: < 50 ms for the five digits (the paper: 81 s on a Pentium II 300 MHz).
//! Past results (`cargo bench -p handpose-calibration -- --warm-up-time 1 --measurement-time 5`,
//! 2 shared cores):
//! * 2025 first version, load average ~4.5 from parallel builds:
//!   calibrate/lien7/five_digits_one_core 43.0 ms [40.8, 45.4];
//!   calibrate/glove13/five_digits_one_core 59.1 ms (tip + phalanx marker per digit);
//!   digit_cost/index_100_frames Exact 28.4 µs, Paper 20.6 µs.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use handpose_calibration::{CalibrationParams, DigitProblem, calibrate, digit_cost};
use handpose_kinematics::{Digit, HandModel, IkMode, MarkerSet};
use handpose_synth::{DEFAULT_SCALE_RANGE, SynthParams, generate, random_scales, subject};

fn bench(c: &mut Criterion) {
    let base = HandModel::average_right();
    let truth = subject(&base, &random_scales(1, DEFAULT_SCALE_RANGE)).unwrap();
    let mut group = c.benchmark_group("calibrate");
    for set_name in ["lien7", "glove13"] {
        let set = MarkerSet::builtin(set_name).unwrap();
        let rec = generate(
            &truth,
            &set,
            &SynthParams {
                seed: 1,
                ..SynthParams::default()
            },
        )
        .unwrap();
        let params = CalibrationParams {
            parallel: false,
            ..CalibrationParams::default()
        }
        .validate()
        .unwrap();
        group.bench_with_input(
            BenchmarkId::new(set_name, "five_digits_one_core"),
            &rec.labeled,
            |b, seq| b.iter(|| calibrate(black_box(seq), &base, &set, &params).unwrap()),
        );
    }
    group.finish();

    let set = MarkerSet::builtin("lien7").unwrap();
    let rec = generate(
        &truth,
        &set,
        &SynthParams {
            seed: 1,
            ..SynthParams::default()
        },
    )
    .unwrap();
    let mut group = c.benchmark_group("digit_cost");
    for mode in [IkMode::Exact, IkMode::Paper] {
        let params = CalibrationParams {
            mode,
            ..CalibrationParams::default()
        }
        .validate()
        .unwrap();
        let problem = DigitProblem::new(&rec.labeled, &base, &set, Digit::Index, &params).unwrap();
        group.bench_function(
            BenchmarkId::new("index_100_frames", format!("{mode:?}")),
            |b| b.iter(|| digit_cost(black_box(&problem), black_box(1.02), black_box(0.98))),
        );
    }
    group.finish();
}

/// The real glove recording (6000 frames, glove13), calibrated as `handpose calibrate`
/// does (default parameters, both cores): the budget is 1 s (issue #10). Skipped when
/// `../shared` is absent.
fn real(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/hand_embodiment/recording.tsv");
    let Ok(seq) = handpose_io::read_markers(&path) else {
        eprintln!("skipping: {} not present", path.display());
        return;
    };
    let base = HandModel::average_right();
    let set = MarkerSet::builtin("glove13").unwrap();
    let params = CalibrationParams::default().validate().unwrap();
    let mut group = c.benchmark_group("real_recording");
    group.sample_size(10);
    group.bench_function("glove13_6000_frames", |b| {
        b.iter(|| calibrate(black_box(&seq), &base, &set, &params).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench, real);
criterion_main!(benches);
