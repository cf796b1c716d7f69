//! Marker-set files (RON, or JSON of the same schema) and the Vicon `Subject:NAME`
//! labelling convention.
//!
//! [`parse`] is path-less and returns a [`MarkerSetError`]; [`read`] adds the path
//! ([`IoError::MarkerSet`]). [`base_label`] and [`strip_prefixes`] ([`without_prefixes`]) turn Vicon-style labels
//! into the plain marker names the shipped sets use.

use std::borrow::Cow;
use std::path::Path;

use handpose_kinematics::MarkerSet;
use handpose_markers::MarkerSequence;

use crate::error::IoError;
pub use crate::error::MarkerSetError;

/// The syntax of a marker-set document.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Syntax {
    /// RON, as the shipped sets are written.
    Ron,
    /// JSON of the same schema.
    Json,
}

impl Syntax {
    /// JSON for a `.json` extension (any case), RON otherwise.
    #[must_use]
    pub fn of_path(path: &Path) -> Syntax {
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"))
        {
            Syntax::Json
        } else {
            Syntax::Ron
        }
    }
}

/// Parses and validates a marker set.
pub fn parse(text: &str, syntax: Syntax) -> Result<MarkerSet, MarkerSetError> {
    match syntax {
        Syntax::Json => {
            let set: MarkerSet = serde_json::from_str::<crate::model_json::MarkerSetJson>(text)
                .map_err(|e| MarkerSetError::Json(e.to_string()))?
                .into();
            set.validate()?;
            Ok(set)
        }
        Syntax::Ron => {
            let set: MarkerSet = ron::from_str::<crate::model_json::MarkerSetJson>(text)
                .map_err(|e| MarkerSetError::Ron(e.to_string()))?
                .into();
            set.validate()?;
            Ok(set)
        }
    }
}

/// The marker set as pretty JSON (the schema [`parse`] reads with [`Syntax::Json`]), with a
/// final newline.
#[must_use]
pub fn to_json_string(set: &MarkerSet) -> String {
    // Plain structs of strings and numbers always serialise; map the impossible anyway.
    let mut text = serde_json::to_string_pretty(&crate::model_json::MarkerSetJson::from(set))
        .unwrap_or_else(|e| format!("could not serialise: {e}"));
    text.push('\n');
    text
}

/// Reads a marker set from a RON file (or a `.json` file of the same schema).
pub fn read(path: &Path) -> Result<MarkerSet, IoError> {
    let text = std::fs::read_to_string(path).map_err(|error| IoError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    parse(&text, Syntax::of_path(path)).map_err(|error| IoError::MarkerSet {
        path: path.to_path_buf(),
        error,
    })
}

/// The part of a label after its last `:` (Vicon writes `Subject:NAME`).
#[must_use]
pub fn base_label(label: &str) -> &str {
    label.rsplit(':').next().unwrap_or(label)
}

/// The sequence with every `Subject:NAME` label renamed `NAME`. Labels whose short form
/// would clash with another label's keep their full name.
#[must_use]
pub fn strip_prefixes(seq: &MarkerSequence) -> MarkerSequence {
    without_prefixes(seq).into_owned()
}

/// [`strip_prefixes`] without a copy of the samples when no label has a prefix: `seq`
/// itself, borrowed.
#[must_use]
pub fn without_prefixes(seq: &MarkerSequence) -> Cow<'_, MarkerSequence> {
    let short: Vec<&str> = seq.names().iter().map(|n| base_label(n)).collect();
    if short.iter().zip(seq.names()).all(|(s, n)| *s == n.as_str()) {
        return Cow::Borrowed(seq);
    }
    let names: Vec<String> = seq
        .names()
        .iter()
        .zip(&short)
        .map(|(n, s)| {
            let clash = short.iter().filter(|t| *t == s).count() > 1
                || (s.is_empty())
                || seq.names().iter().any(|m| m != n && m == s);
            if clash { n.clone() } else { (*s).to_string() }
        })
        .collect();
    match MarkerSequence::from_samples(names, seq.rate_hz(), seq.samples().to_vec()) {
        Ok(mut s) => {
            s.set_first_frame_in_file(seq.first_frame_in_file());
            Cow::Owned(s)
        }
        Err(_) => Cow::Borrowed(seq),
    }
}

/// How many of the set's markers the labels name (after their last `:`).
#[must_use]
pub fn matching_markers(set: &MarkerSet, labels: &[String]) -> usize {
    set.markers
        .iter()
        .filter(|m| labels.iter().any(|l| base_label(l) == m.name))
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefixes_are_stripped_unless_the_short_names_clash() {
        let names = ["S1:a", "S1:b", "S2:b", "c"].map(String::from).to_vec();
        let mut seq = MarkerSequence::new(names, 100.0).unwrap();
        seq.push_frame(&[Some([1.0; 3]), None, None, None]).unwrap();
        let s = strip_prefixes(&seq);
        assert_eq!(s.names(), &["a", "S1:b", "S2:b", "c"]);
        assert_eq!(s.samples(), seq.samples());
        assert_eq!(base_label("x:y:z"), "z");
    }

    #[test]
    fn the_shipped_files_are_the_compiled_in_sets() {
        for b in handpose_kinematics::BuiltinMarkerSet::ALL {
            assert_eq!(parse(b.ron(), Syntax::Ron).unwrap(), b.load());
            let json = to_json_string(&b.load());
            assert_eq!(parse(&json, Syntax::Json).unwrap(), b.load());
        }
    }

    #[test]
    fn ron_that_is_not_a_valid_set_says_why() {
        let t = r#"MarkerSet(name: "x", markers: [(name: "a", attach: Tip(Index)), (name: "a", attach: Tip(Ring))])"#;
        assert!(
            parse(t, Syntax::Ron)
                .unwrap_err()
                .to_string()
                .contains("twice")
        );
        let t = r#"MarkerSet(name: "x", markers: [(name: "a", attach: Link(digit: Index, link: 5, along_fraction: 0.5, dorsal_mm: 1.0))])"#;
        assert!(
            parse(t, Syntax::Ron)
                .unwrap_err()
                .to_string()
                .contains("link")
        );
        let e = parse("MarkerSet(", Syntax::Ron).unwrap_err().to_string();
        assert!(e.starts_with("cannot parse marker set RON: "), "{e}");
    }

    #[test]
    fn json_that_is_not_a_marker_set_says_so() {
        let e = parse("{\"name\": 3}", Syntax::Json).unwrap_err();
        assert!(e.to_string().starts_with("not a marker set: "), "{e}");
        assert_eq!(Syntax::of_path(Path::new("a.JSON")), Syntax::Json);
        assert_eq!(Syntax::of_path(Path::new("a.ron")), Syntax::Ron);
    }
}
