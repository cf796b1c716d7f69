//! Calibrates the average hand with marker set glove13 to a real recording and prints, as
//! markdown, the calibrated model's residual per marker (mean and max over the frames the
//! marker was observed in), the per-digit scales, segment lengths and verdicts, the
//! functionally fit geometry and the calibration time.
//!
//! ```text
//! cargo run --release -p handpose-calibration --example real_recording [-- PATH]
//! ```
//!
//! Without `PATH`: the full Qualisys recording `../shared/data/hand_embodiment/recording.tsv`
//! when present, else the vendored excerpt `fixtures/hand_embodiment/recording_excerpt.tsv`.

use std::path::PathBuf;
use std::time::Instant;

use handpose_calibration::{CalibrationParams, Verdict, calibrate};
use handpose_kinematics::{Digit, HandModel, MarkerSet};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let path = match std::env::args().nth(1) {
        Some(p) => PathBuf::from(p),
        None => {
            let full = root.join("../../../shared/data/hand_embodiment/recording.tsv");
            if full.exists() {
                full
            } else {
                root.join("../../fixtures/hand_embodiment/recording_excerpt.tsv")
            }
        }
    };
    let seq = handpose_io::read_markers(&path)?;
    let set = MarkerSet::builtin("glove13")?;
    let start = HandModel::average_right();
    let t0 = Instant::now();
    let cal = calibrate(
        &seq,
        &start,
        &set,
        &CalibrationParams::default().validate()?,
    )?;
    let secs = t0.elapsed().as_secs_f64();

    println!("# Calibration of `{}`\n", path.display());
    println!(
        "{} frames at {} Hz, palm frame placed in {}; calibration took {secs:.2} s ({} threads).\n",
        seq.frame_count(),
        seq.rate_hz(),
        cal.palm_frames,
        rayon::current_num_threads()
    );
    println!("## Residuals of the calibrated model per marker\n");
    println!("| marker | mean (mm) | max (mm) | frames observed |\n|---|---|---|---|");
    for r in &cal.marker_residuals {
        println!(
            "| {} | {:.2} | {:.2} | {} |",
            r.name, r.mean_mm, r.max_mm, r.frames
        );
    }
    let worst = cal
        .marker_residuals
        .iter()
        .filter(|r| r.frames > 0)
        .max_by(|a, b| a.mean_mm.total_cmp(&b.mean_mm));
    if let Some(w) = worst {
        println!("\nWorst marker mean: {} {:.2} mm.", w.name, w.mean_mm);
    }
    println!("\n## Digits\n");
    println!(
        "| digit | s1 | s2 | segment 1 (mm) | segment 2 (mm) | E_fit | frames | flexion range base / middle (°) | verdict |\n|---|---|---|---|---|---|---|---|---|"
    );
    for d in Digit::ALL {
        let c = cal.digits.get(d);
        let verdict = match &c.verdict {
            Verdict::Determined => "determined".to_string(),
            Verdict::Undetermined(reason) => format!("undetermined: {reason}"),
        };
        println!(
            "| {} | {:.3} | {:.3} | {:.1} | {:.1} | {:.4} | {} | {:.0} / {:.0} | {verdict} |",
            d.name(),
            c.scales.s1,
            c.scales.s2,
            c.segment_lengths_mm.0,
            c.segment_lengths_mm.1,
            c.cost.fit,
            c.frames_used,
            c.flexion_range.0.to_degrees(),
            c.flexion_range.1.to_degrees(),
        );
    }
    if let Some(p) = &cal.palm {
        println!("\n## Functional geometry (palm frame, mm)\n");
        println!(
            "Palm markers {} (shape RMS {:.2} mm over {} frames); MCP placement RMS {:.2} mm.\n",
            p.palm_markers.join(", "),
            p.shape_rms_mm,
            p.shape_frames,
            p.placement_rms_mm
        );
        println!(
            "| digit | base | rest direction | links | tip (along, dorsal) | link marker (along, dorsal) | fit: tip / link mean |\n|---|---|---|---|---|---|---|"
        );
        for g in &p.geometry {
            let b = g.base_mm;
            let u = g.rest_direction;
            let l = g.links_mm;
            println!(
                "| {} | ({:.1}, {:.1}, {:.1}) | ({:.2}, {:.2}, {:.2}) | {:.1}, {:.1}, {:.1} | {:.1}, {:.1} | {:.1}, {:.1} | {:.2} / {:.2} |",
                g.digit.name(),
                b.x,
                b.y,
                b.z,
                u.x,
                u.y,
                u.z,
                l[0],
                l[1],
                l[2],
                g.tip_offset_mm.0,
                g.tip_offset_mm.1,
                g.link_marker_offset_mm.0,
                g.link_marker_offset_mm.1,
                g.tip_mean_mm,
                g.link_mean_mm
            );
        }
        for (d, why) in &p.rejected {
            println!("\nrejected {}: {why}", d.name());
        }
    }
    Ok(())
}
