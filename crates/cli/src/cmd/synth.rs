//! `handpose synth`: a synthetic recording of a scaled subject.

use std::path::Path;

use anyhow::{Result, anyhow, bail};
use handpose::io::Format;
use handpose::kinematics::HandModel;
use handpose::pipeline::{self};
use handpose::synth::{DEFAULT_SCALE_RANGE, Motion, SynthParams, generate, random_scales, subject};

use crate::ui::{Ui, usage};
use crate::{MotionArg, SynthArgs};

use super::{at, not_stdout};

fn motion(m: MotionArg) -> Motion {
    match m {
        MotionArg::Grasp => Motion::Grasp,
        MotionArg::Fingers => Motion::Fingers,
        MotionArg::Abduction => Motion::Abduction,
        MotionArg::Wrist => Motion::Wrist,
        MotionArg::Mixed => Motion::Mixed,
    }
}

/// `handpose synth`.
pub fn synth(a: &SynthArgs, ui: &Ui) -> Result<()> {
    not_stdout(&a.output, "-o")?;
    if Format::from_path(&a.output).is_none() {
        bail!(
            "{}: unknown marker file extension, expected .c3d, .tsv, .trc or .csv",
            a.output.display()
        );
    }
    if let Some(t) = &a.truth {
        not_stdout(t, "--truth")?;
        if t == &a.output {
            return Err(usage(format!(
                "{}: --truth and -o name the same file",
                t.display()
            )));
        }
    }
    let set = pipeline::resolve_markerset(Some(&a.markerset), &[]).map_err(|e| anyhow!(e))?;
    let side = a.hand.side();
    let scales = if a.scales == "random" {
        random_scales(a.seed, DEFAULT_SCALE_RANGE)
    } else {
        handpose::io::model_json::read_scales(Path::new(&a.scales))?.scales
    };
    let model =
        subject(&HandModel::average(side), &scales).map_err(|e| anyhow!("{}: {e}", a.scales))?;
    let params = SynthParams {
        seed: a.seed,
        frames: a.frames,
        rate_hz: a.rate,
        motion: motion(a.motion),
        noise_mm: a.noise_mm,
        occlusions: a.occlusions,
        ghosts: a.ghosts,
        ..SynthParams::default()
    };
    params.validate().map_err(|e| usage(e.to_string()))?;
    let rec = generate(&model, &set, &params)
        .map_err(|e| anyhow!("{}: cannot synthesise: {e}", a.output.display()))?;
    let seq = rec
        .with_ghost_columns()
        .map_err(|e| at(&a.output, e.into()))?;
    // Encode the truth before writing anything, so that a bad value writes no file.
    let truth_text = match &a.truth {
        Some(path) => Some((
            path,
            handpose::io::model_json::truth_to_json_string(
                &rec.model,
                Some(&rec.markerset),
                params.rate_hz,
                &rec.truth,
            )
            .map_err(|e| anyhow!("{}: {e}", path.display()))?,
        )),
        None => None,
    };
    handpose::io::atomic::write_file_staged(&a.output, |p| {
        Ok(handpose::io::write_markers(p, &seq)?)
    })
    .map_err(|e| at(&a.output, e))?;
    if let Some((path, text)) = truth_text
        && let Err(e) = handpose::io::atomic::write_file_staged(path, |p| {
            Ok(handpose::io::write_atomically(p, |w| {
                w.write_all(text.as_bytes())
            })?)
        })
    {
        let _ = std::fs::remove_file(&a.output);
        return Err(at(path, e));
    }
    let hidden: usize = rec.occlusion_intervals.iter().map(|o| o.frames.len()).sum();
    ui.say(&format!(
        "{}: {} markers ({}) + {} ghost columns, {} frames at {} Hz, {} occlusions ({} marker-frames hidden), motion {}",
        a.output.display(),
        set.markers.len(),
        set.name,
        seq.marker_count() - set.markers.len(),
        params.frames,
        params.rate_hz,
        rec.occlusion_intervals.len(),
        hidden,
        params.motion.name()
    ));
    if let Some(t) = &a.truth {
        ui.say(&format!(
            "{}: subject model and true joint angles",
            t.display()
        ));
    }
    Ok(())
}
