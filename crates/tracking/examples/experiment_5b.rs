//! The paper's experiment 5b (Lien §5b, Fig. 8): a 10 Hz sequence of the 7-marker set in
//! which markers are occluded for short intervals, fit with the paper's solution functions
//! (IK in paper mode) and the modGA wrist search; the fit error
//! `e(j) = Σ d_i / Σ L_i` over the observed fingertips, per frame.
//!
//! `cargo run --release -p handpose-tracking --example experiment_5b [out.csv]`
//!
//! Prints a summary and writes `frame,time_s,fit_error,occluded_count` (default
//! `experiment_5b.csv`), written whole or not at all.

use std::io::Write;

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{HandModel, IkMode, Interval, MarkerSet, Side};
use handpose_synth::{Motion, SynthParams, generate, random_scales, subject};
use handpose_tracking::{MarkerStatus, TrackerParams, track_labeled};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "experiment_5b.csv".into());
    let seed = 5;
    let model = subject(
        &HandModel::average(Side::Right),
        &random_scales(seed, handpose_synth::DEFAULT_SCALE_RANGE),
    )?;
    let set = MarkerSet::builtin("lien7")?;
    let params = SynthParams {
        seed,
        frames: 100,
        rate_hz: 10.0,
        motion: Motion::Grasp,
        noise_mm: 0.5,
        occlusions: 8,
        occlusion_s: Interval::new(0.1, 0.3),
        ..SynthParams::default()
    };
    let syn = generate(&model, &set, &params)?;
    let config = TrackerParams {
        mode: IkMode::Paper,
        seed,
        ..TrackerParams::default()
    };
    let est = track_labeled(&syn.model, &syn.markerset, &syn.labeled, &config)?;

    let mut csv = String::from("frame,time_s,fit_error,occluded_count\n");
    let (mut e_all, mut n_all) = (0.0, 0usize);
    let (mut e_occ, mut n_occ) = (0.0, 0usize);
    let mut e_max = 0.0f64;
    let (mut pred_err, mut n_pred) = (0.0, 0usize);
    for (k, e) in est.iter().enumerate() {
        let occluded = syn.occluded[k].iter().filter(|&&o| o).count();
        let fe = e.fit_error.unwrap_or(f64::NAN);
        csv += &format!("{k},{:.3},{fe:.6},{occluded}\n", e.time_s);
        if fe.is_finite() {
            e_all += fe;
            n_all += 1;
            e_max = e_max.max(fe);
            if occluded > 0 {
                e_occ += fe;
                n_occ += 1;
            }
        }
        for (i, m) in e.markers.iter().enumerate() {
            if m.status == MarkerStatus::Predicted
                && let Some(p) = m.position
            {
                pred_err += (DVec3::from_array(p) - syn.clean[k][i]).length();
                n_pred += 1;
            }
        }
    }
    let (angles, wrist) = {
        let mut s = 0.0;
        let mut w = 0.0;
        for (e, t) in est.iter().zip(&syn.truth) {
            let (a, b) = (e.posture.to_dof(), t.to_dof());
            s += (6..27)
                .filter(|&k| k != 9)
                .map(|k| (a[k] - b[k]).abs().to_degrees())
                .sum::<f64>()
                / 20.0;
            w += e
                .posture
                .wrist
                .rotation
                .angle_between(t.wrist.rotation)
                .to_degrees();
        }
        (s / est.len() as f64, w / est.len() as f64)
    };
    let tmp = format!("{out}.tmp");
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(csv.as_bytes())?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, &out)?;

    let occ_frames = syn.occluded.iter().filter(|r| r.iter().any(|&o| o)).count();
    println!(
        "Experiment 5b (Lien §5b): lien7, 10 Hz, {} frames, Motion::Grasp, 0.5 mm noise, IK paper mode, modGA wrist",
        est.len()
    );
    println!(
        "  occlusions: {} intervals of 0.1-0.3 s; {occ_frames} frames with a marker hidden",
        syn.occlusion_intervals.len()
    );
    println!(
        "  fit error e(j): mean {:.4}, max {e_max:.4}; mean over frames with occlusions {:.4}",
        e_all / n_all.max(1) as f64,
        e_occ / n_occ.max(1) as f64
    );
    println!(
        "  predicted markers: {n_pred}, mean error vs truth {:.2} mm",
        pred_err / n_pred.max(1) as f64
    );
    println!("  joint angles vs truth: digits {angles:.2}° mean, wrist rotation {wrist:.2}° mean");
    println!("  wrote {out}");
    Ok(())
}
