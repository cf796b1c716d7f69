//! Which marker set a run uses: a shipped name, a marker-set file, or the shipped set that
//! best matches the file's labels; for `track`, also the set the model was calibrated for.

use std::path::Path;

use handpose_io::markerset::{base_label, matching_markers};
use handpose_io::report_json::{MarkerSetChoice, Placement};
use handpose_kinematics::{BuiltinMarkerSet, MarkerSet};

use super::PipelineError;

/// The marker set to use: `spec` is a shipped name or a file; without it, the shipped set
/// whose names best match `labels` (compared after their last `:`).
pub fn resolve_markerset(
    spec: Option<&str>,
    labels: &[String],
) -> Result<MarkerSet, PipelineError> {
    match spec {
        Some(name) if BuiltinMarkerSet::from_name(name).is_some() => Ok(MarkerSet::builtin(name)?),
        Some(file) => {
            let path = Path::new(file);
            if !path.is_file() {
                return Err(PipelineError::MarkerSet {
                    spec: file.to_string(),
                    why: "no such file".into(),
                });
            }
            Ok(handpose_io::markerset::read(path)?)
        }
        None => {
            let short: Vec<&str> = labels.iter().map(|l| base_label(l)).collect();
            MarkerSet::best_match(&short).ok_or_else(|| PipelineError::NoMarkerSet {
                labels: if labels.is_empty() {
                    String::new()
                } else {
                    handpose_markers::summarize_names(labels)
                },
            })
        }
    }
}

/// The marker set to track with and why (see [`choose_track_markerset`]).
#[derive(Debug, Clone)]
pub struct ChosenSet {
    /// The set.
    pub set: MarkerSet,
    /// Its name and placement, for `report.json`.
    pub choice: MarkerSetChoice,
    /// A warning for the user when the choice does not match the model (the model was
    /// calibrated for another set, or a file overrides the calibrated placement).
    pub warning: Option<String>,
}

/// The marker set `track` uses. `spec` is `--markerset` (a shipped name or a file),
/// `model_set` the set stored in MODEL.json, `labels` the file's marker names.
///
/// * Naming the set the model was calibrated for (or naming none, when the file has its
///   markers) uses the model's calibrated placement.
/// * Another shipped set uses its default placement, with a warning that the model was
///   calibrated for a different set.
/// * A file uses the file's placement, with a warning when the model has a calibrated one.
pub fn choose_track_markerset(
    spec: Option<&str>,
    model_set: Option<&MarkerSet>,
    labels: &[String],
) -> Result<ChosenSet, PipelineError> {
    let chosen = |set: MarkerSet, placement: Placement, warning: Option<String>| ChosenSet {
        choice: MarkerSetChoice {
            name: set.name.clone(),
            placement,
        },
        set,
        warning,
    };
    let other_set = |m: &MarkerSet, set: &MarkerSet| {
        format!(
            "the model was calibrated for marker set {}, not {}: tracking with {}'s default placement on the calibrated hand",
            m.name, set.name, set.name
        )
    };
    match (spec, model_set) {
        (Some(name), Some(m)) if name == m.name => {
            Ok(chosen(m.clone(), Placement::Calibrated, None))
        }
        (Some(name), m) if BuiltinMarkerSet::from_name(name).is_some() => {
            let set = MarkerSet::builtin(name)?;
            let warning = m.map(|m| other_set(m, &set));
            Ok(chosen(set, Placement::Default, warning))
        }
        (Some(file), m) => {
            let set = resolve_markerset(Some(file), labels)?;
            let warning = m.map(|m| {
                if m.name == set.name {
                    format!(
                        "{file}: its placement of {} replaces the one the model was calibrated with",
                        set.name
                    )
                } else {
                    format!(
                        "{file}: the model was calibrated for marker set {}, not {}: tracking with the file's placement",
                        m.name, set.name
                    )
                }
            });
            Ok(chosen(set, Placement::File, warning))
        }
        (None, Some(m)) => {
            let best = resolve_markerset(None, labels);
            match best {
                Ok(b) if matching_markers(&b, labels) > matching_markers(m, labels) => {
                    let warning = Some(other_set(m, &b));
                    Ok(chosen(b, Placement::Default, warning))
                }
                Err(_) if matching_markers(m, labels) == 0 => Err(best.unwrap_err()),
                _ => Ok(chosen(m.clone(), Placement::Calibrated, None)),
            }
        }
        (None, None) => Ok(chosen(
            resolve_markerset(None, labels)?,
            Placement::Default,
            None,
        )),
    }
}
