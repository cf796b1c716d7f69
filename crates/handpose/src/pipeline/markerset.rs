//! Which marker set a run uses: a shipped name, a marker-set file, or the shipped set that
//! best matches the file's labels; for `track`, also the set the model was calibrated for.
//! Labels are matched to marker names after their last `:` and ignoring ASCII case
//! ([`set_spelling`]); [`without_prefixes`] renames a sequence's labels so.

use std::borrow::Cow;
use std::path::Path;
use std::sync::OnceLock;

use handpose_io::markerset::base_label;
use handpose_io::report_json::{MarkerSetChoice, Placement};
use handpose_kinematics::{BuiltinMarkerSet, Digit, MarkerSet};
use handpose_markers::MarkerSequence;

use super::PipelineError;

/// Every marker name of the shipped sets.
fn shipped_names() -> &'static [String] {
    static NAMES: OnceLock<Vec<String>> = OnceLock::new();
    NAMES.get_or_init(|| {
        let mut names: Vec<String> = MarkerSet::builtins()
            .into_iter()
            .flat_map(|s| s.markers.into_iter().map(|m| m.name))
            .collect();
        names.sort();
        names.dedup();
        names
    })
}

/// The labels as the shipped sets spell them: each after its last `:`, and one equal to a
/// shipped marker name but for ASCII case (`INDEX_TIP`) spelled as that name, unless
/// another label also equals it ignoring case ([`label_case_clash`] refuses those).
#[must_use]
pub fn set_spelling(labels: &[String]) -> Vec<String> {
    let short: Vec<&str> = labels.iter().map(|l| base_label(l)).collect();
    short
        .iter()
        .map(|l| {
            let shipped = shipped_names().iter().find(|n| n.eq_ignore_ascii_case(l));
            match shipped {
                Some(n) if short.iter().filter(|s| s.eq_ignore_ascii_case(n)).count() == 1 => {
                    n.clone()
                }
                _ => (*l).to_string(),
            }
        })
        .collect()
}

/// An error when two labels (after their last `:`) differ only by ASCII case: which one is
/// the marker would be a guess.
pub fn label_case_clash(labels: &[String]) -> Result<(), PipelineError> {
    let short: Vec<&str> = labels.iter().map(|l| base_label(l)).collect();
    for (i, a) in short.iter().enumerate() {
        if let Some(b) = short[i + 1..]
            .iter()
            .find(|b| *b != a && b.eq_ignore_ascii_case(a))
        {
            return Err(PipelineError::LabelCase {
                labels: [(*a).to_string(), (*b).to_string()],
            });
        }
    }
    Ok(())
}

/// A marker set (of a file or a model) with its names as [`set_spelling`] spells labels,
/// so that they meet the labels so renamed (`HAND_TOP` is `hand_top`).
#[must_use]
pub fn spelled(mut set: MarkerSet) -> MarkerSet {
    let names: Vec<String> = set.markers.iter().map(|m| m.name.clone()).collect();
    for (m, n) in set.markers.iter_mut().zip(set_spelling(&names)) {
        m.name = n;
    }
    set
}

/// How many of the set's markers the labels name (compared as [`set_spelling`] spells them).
#[must_use]
pub fn matching_markers(set: &MarkerSet, labels: &[String]) -> usize {
    handpose_io::markerset::matching_markers(set, &set_spelling(labels))
}

/// The sequence with its labels renamed as the sets spell them: `Subject:NAME` as `NAME`
/// ([`handpose_io::markerset::without_prefixes`]), then [`set_spelling`]'s case. `seq`
/// itself, borrowed, when no label changes.
#[must_use]
pub fn without_prefixes(seq: &MarkerSequence) -> Cow<'_, MarkerSequence> {
    let stripped = handpose_io::markerset::without_prefixes(seq);
    let names = set_spelling(stripped.names());
    if names == stripped.names() {
        return stripped;
    }
    let samples = stripped.samples().to_vec();
    let renamed = match stripped.computed_mask() {
        Some(flags) => {
            MarkerSequence::from_samples_flagged(names, seq.rate_hz(), samples, flags.to_vec())
        }
        None => MarkerSequence::from_samples(names, seq.rate_hz(), samples),
    };
    match renamed {
        Ok(mut s) => {
            s.set_first_frame_in_file(seq.first_frame_in_file());
            Cow::Owned(s)
        }
        Err(_) => stripped,
    }
}

/// [`without_prefixes`], always a copy.
#[must_use]
pub fn strip_prefixes(seq: &MarkerSequence) -> MarkerSequence {
    without_prefixes(seq).into_owned()
}

/// The marker set to use: `spec` is a shipped name or a file; without it, the shipped set
/// whose names best match `labels` (compared as [`set_spelling`] spells them). Two labels
/// that differ only by case are an error ([`label_case_clash`]).
pub fn resolve_markerset(
    spec: Option<&str>,
    labels: &[String],
) -> Result<MarkerSet, PipelineError> {
    label_case_clash(labels)?;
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
            Ok(spelled(handpose_io::markerset::read(path)?))
        }
        None => {
            MarkerSet::best_match(&set_spelling(labels)).ok_or_else(|| PipelineError::NoMarkerSet {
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
    /// Warnings for the user: the choice does not match the model (the model was calibrated
    /// for another set, or a file overrides the calibrated placement), and markers of the
    /// set that the file does not have ([`absent_markers_warning`]).
    pub warnings: Vec<String>,
}

/// A warning when some of `set`'s markers are not among the file's `labels` (compared as
/// [`set_spelling`] spells them): which, and that a joint no marker measures keeps its rest
/// angle in every frame (joints.csv has no gap for it), naming the digits left without any
/// marker. `None` when the file has every marker (or none: that is an error elsewhere).
#[must_use]
pub fn absent_markers_warning(set: &MarkerSet, labels: &[String]) -> Option<String> {
    let spelled = set_spelling(labels);
    let present = |name: &str| spelled.iter().any(|l| l == name);
    let absent: Vec<&str> = set
        .markers
        .iter()
        .map(|m| m.name.as_str())
        .filter(|n| !present(n))
        .collect();
    if absent.is_empty() || absent.len() == set.markers.len() {
        return None;
    }
    let bare: Vec<&str> = Digit::ALL
        .into_iter()
        .filter(|&d| {
            let mut of = set.markers.iter().filter(|m| m.attach.digit() == Some(d));
            of.clone().next().is_some() && of.all(|m| !present(&m.name))
        })
        .map(Digit::name)
        .collect();
    let mut w = format!(
        "{} of marker set {}'s {} markers are not in the file ({}): a joint that no marker measures keeps its rest angle in every frame of joints.csv",
        absent.len(),
        set.name,
        set.markers.len(),
        absent.join(", ")
    );
    if !bare.is_empty() {
        w.push_str(&format!(" (every one of {}'s)", bare.join("'s and ")));
    }
    Some(w)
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
    label_case_clash(labels)?;
    let chosen = |set: MarkerSet, placement: Placement, warning: Option<String>| ChosenSet {
        choice: MarkerSetChoice {
            name: set.name.clone(),
            placement,
        },
        warnings: warning
            .into_iter()
            .chain(absent_markers_warning(&set, labels))
            .collect(),
        set,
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
