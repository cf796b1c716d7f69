//! `handpose demo`: the embedded example end to end.

use std::path::Path;
use std::time::Instant;

use anyhow::{Result, anyhow};
use handpose::kinematics::{Digit, HandModel, MarkerSet, Side};
use handpose::pipeline::{self, Report, TrackOptions};
use handpose::synth::{
    DEFAULT_SCALE_RANGE, Motion, SynthParams, Synthetic, generate, random_scales, subject,
};
use handpose::tracking::TrackerParams;

use crate::ui::Ui;

use super::{at, not_stdout};

/// The embedded demo's settings.
const DEMO_SEED: u64 = 1;
const DEMO_FRAMES: usize = 600;
const DEMO_RATE_HZ: f64 = 100.0;
const DEMO_OCCLUSIONS: usize = 8;
const DEMO_GHOSTS: usize = 4;

/// `handpose demo`.
pub fn demo(dir: &Path, ui: &Ui) -> Result<()> {
    not_stdout(dir, "-o")?;
    let t0 = Instant::now();
    let set = MarkerSet::builtin("glove13")?;
    let truth = subject(
        &HandModel::average(Side::Right),
        &random_scales(DEMO_SEED, DEFAULT_SCALE_RANGE),
    )?;
    let params = SynthParams {
        seed: DEMO_SEED,
        frames: DEMO_FRAMES,
        rate_hz: DEMO_RATE_HZ,
        motion: Motion::Grasp,
        noise_mm: 0.5,
        occlusions: DEMO_OCCLUSIONS,
        ghosts: DEMO_GHOSTS,
        ..SynthParams::default()
    };
    let rec = generate(&truth, &set, &params)?;
    let seq = rec.with_ghost_columns().map_err(|e| at(dir, e.into()))?;

    let spinner = ui.spinner("calibrating");
    let t_cal = Instant::now();
    let cal = pipeline::calibrate(&seq, &set, Side::Right, DEMO_SEED);
    spinner.finish_and_clear();
    let cal = cal.map_err(|e| anyhow!("demo: {e}"))?;
    let calibrate_s = t_cal.elapsed().as_secs_f64();

    let bar = ui.bar(seq.frame_count() as u64, "tracking");
    let options = TrackOptions {
        unlabeled: true,
        config: TrackerParams::default(),
        ..TrackOptions::default()
    };
    let tracked = pipeline::track(&seq, &cal.model, &cal.markerset, &options, &mut |k| {
        bar.set_position(k as u64)
    });
    bar.finish_and_clear();
    let tracked = tracked.map_err(|e| anyhow!("demo: {e}"))?;
    let mut report = pipeline::report(&tracked, &seq);
    report.input = Some("input.csv".into());
    report.timings.calibrate_s = Some(calibrate_s);
    report.markerset.placement = pipeline::Placement::Calibrated;

    let written = handpose::io::atomic::write_dir_atomically(dir, |stage| {
        let mut names = pipeline::write_track_files(stage, &tracked, &report)?;
        names.extend(pipeline::write_calibration_files(
            stage,
            "MODEL.json",
            &cal,
            Some(&truth),
        )?);
        handpose::io::write_markers(&stage.join("input.csv"), &seq)?;
        names.push("input.csv".into());
        handpose::io::model_json::write_truth(
            &stage.join("truth.json"),
            &rec.model,
            Some(&rec.markerset),
            params.rate_hz,
            &rec.truth,
        )?;
        names.push("truth.json".into());
        Ok(names)
    })
    .map_err(|e| at(dir, e))?;

    say_input(ui, &params, &rec);
    say_calibration(ui, &cal.model, &truth);
    say_tracking(ui, &report);
    ui.say(&format!(
        "wrote {} files into {} in {:.2} s (calibration {:.2} s, tracking {:.2} s)",
        written.len(),
        dir.display(),
        t0.elapsed().as_secs_f64(),
        calibrate_s,
        report.timings.track_s
    ));
    Ok(())
}

/// The demo's input: the synthetic recording's settings.
fn say_input(ui: &Ui, params: &SynthParams, rec: &Synthetic) {
    ui.say(&format!(
        "handpose demo: synthetic subject (seed {DEMO_SEED}), glove13, {} frames at {} Hz of grasping, {} occlusions, up to {} ghost points per frame",
        params.frames,
        params.rate_hz,
        rec.occlusion_intervals.len(),
        params.ghosts
    ));
}

/// The calibration error E(i) of the calibrated model against the subject, per digit.
fn say_calibration(ui: &Ui, model: &HandModel, truth: &HandModel) {
    let errors = pipeline::segment_length_errors(model, truth);
    let mean_e = Digit::ALL.iter().map(|&d| *errors.get(d)).sum::<f64>() / 5.0;
    ui.say(&format!(
        "calibration error E(i) (paper: mean below 0.05): {}  mean {mean_e:.4}",
        Digit::ALL
            .iter()
            .map(|&d| format!("{} {:.4}", d.name(), errors.get(d)))
            .collect::<Vec<_>>()
            .join("  ")
    ));
}

/// The tracking run's fit error, identification and marker counts.
fn say_tracking(ui: &Ui, report: &Report) {
    ui.say(&format!(
        "fit error e(j): mean {:.4}, max {:.4} over {} frames",
        report.fit_error.mean, report.fit_error.max, report.fit_error.frames
    ));
    if let Some(id) = &report.identification {
        ui.say(&format!(
            "identification (unlabeled after frame 0): {:.3} % of {} marker samples correct, {} wrong, {} missed; {} of {} ghost points rejected",
            100.0 * id.accuracy,
            id.labeled_samples,
            id.wrong,
            id.missed,
            id.other_rejected,
            id.other_points
        ));
    }
    ui.say(&format!(
        "markers: observed {}, predicted {}, missing {}; reappeared {}",
        report.observed, report.predicted, report.missing, report.reappeared
    ));
}
