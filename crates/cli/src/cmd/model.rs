//! `handpose model`: the hand model and marker set, as text, JSON or an OpenSim model.

use std::path::Path;

use anyhow::{Context, Result, anyhow};
use handpose::kinematics::{HandModel, MarkerSet, Side};
use handpose::pipeline::{self};

use crate::ui::{Ui, out};

use super::{at, not_an_input, not_stdout};

/// `handpose model`.
pub fn model(json: bool, markerset: Option<&str>, side: Side) -> Result<()> {
    if let Some(spec) = markerset {
        let set = pipeline::resolve_markerset(Some(spec), &[]).map_err(|e| anyhow!(e))?;
        if json {
            out(&handpose::io::markerset::to_json_string(&set));
        } else if let Some(b) = handpose::kinematics::BuiltinMarkerSet::from_name(spec) {
            // The shipped file, with the comments that say where each number comes from.
            out(b.ron());
        } else {
            // A marker-set file (already parsed and validated above): print it as it is.
            let text =
                std::fs::read_to_string(spec).with_context(|| format!("{spec}: cannot read"))?;
            out(&text);
        }
        return Ok(());
    }
    let model = HandModel::average(side);
    if json {
        let text = handpose::io::model_json::to_json_string(&model, None, None)
            .map_err(|e| anyhow!("default model: {e}"))?;
        out(&text);
    } else if side == Side::Right {
        out(handpose::kinematics::model::DEFAULT_MODEL_RON);
    } else {
        out(&format!("{}\n", handpose::io::model_ron::to_string(&model)));
    }
    Ok(())
}

/// `handpose model --osim`.
pub fn osim(
    out: &Path,
    model: Option<&Path>,
    markerset: Option<&str>,
    side: Side,
    ui: &Ui,
) -> Result<()> {
    not_stdout(out, "--osim")?;
    let (model, model_set) = match model {
        Some(p) => {
            not_an_input(out, &[p])?;
            let (m, s) = pipeline::load_model(p).map_err(|e| at(p, e))?;
            (m, s)
        }
        None => (HandModel::average(side), None),
    };
    let set = match (markerset, model_set) {
        (Some(spec), _) => pipeline::resolve_markerset(Some(spec), &[]).map_err(|e| anyhow!(e))?,
        (None, Some(s)) => s,
        (None, None) => MarkerSet::builtin("glove13")?,
    };
    let hand =
        handpose::kinematics::Hand::new(model).map_err(|e| anyhow!("{}: {e}", out.display()))?;
    handpose::io::atomic::write_file_staged(out, |p| {
        Ok(handpose::io::osim::write_osim(p, &hand, Some(&set))?)
    })
    .map_err(|e| at(out, e))?;
    ui.say(&format!(
        "{}: OpenSim model of the {} hand ({}), 27 coordinates, {} markers ({})",
        out.display(),
        hand.model().side.name(),
        hand.model().name,
        set.markers.len(),
        set.name
    ));
    Ok(())
}
