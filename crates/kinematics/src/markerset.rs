//! Marker sets: named markers attached to the palm or to a digit's link.

use glam::DVec3;

use crate::KinematicsError;
use crate::model::Digit;

/// Where a marker is attached.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Attachment {
    /// Rigidly on the palm, at a position in the palm frame (mm; right-hand coordinates).
    Palm {
        /// Position in the right-hand palm frame, mm.
        position_mm: (f64, f64, f64),
    },
    /// The digit's fingertip marker, at the model's `tip_marker` offset.
    Tip(Digit),
    /// On a link of a digit (0 = first link: finger proximal phalanx, thumb metacarpal).
    Link {
        /// The digit.
        digit: Digit,
        /// The link, 0..=2.
        link: usize,
        /// Distance from the link's proximal joint as a fraction of its scaled length.
        along_fraction: f64,
        /// Offset toward the nail side, mm (not scaled).
        dorsal_mm: f64,
    },
}

impl Attachment {
    /// The digit a marker moves with, or `None` for palm markers.
    #[must_use]
    pub fn digit(&self) -> Option<Digit> {
        match self {
            Attachment::Palm { .. } => None,
            Attachment::Tip(d) => Some(*d),
            Attachment::Link { digit, .. } => Some(*digit),
        }
    }
}

/// One named marker.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MarkerDef {
    /// Marker name as it appears in marker files.
    pub name: String,
    /// Where it sits.
    pub attach: Attachment,
}

/// A named set of markers.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MarkerSet {
    /// Name of the set (`lien7`, `dorsum3-tips`, `glove13`, ...).
    pub name: String,
    /// The markers, in output order.
    pub markers: Vec<MarkerDef>,
}

/// The shipped marker sets: the one place their names are spelled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BuiltinMarkerSet {
    /// `lien7`: the paper's seven markers (two on the palm, the five tips).
    Lien7,
    /// `dorsum3-tips`: three dorsum markers and the five tips.
    Dorsum3Tips,
    /// `glove13`: thirteen markers of a marker glove.
    Glove13,
}

impl BuiltinMarkerSet {
    /// Every shipped set, in the order the documentation lists them.
    pub const ALL: [BuiltinMarkerSet; 3] = [
        BuiltinMarkerSet::Lien7,
        BuiltinMarkerSet::Dorsum3Tips,
        BuiltinMarkerSet::Glove13,
    ];

    /// The set's name (`lien7`, `dorsum3-tips`, `glove13`).
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            BuiltinMarkerSet::Lien7 => "lien7",
            BuiltinMarkerSet::Dorsum3Tips => "dorsum3-tips",
            BuiltinMarkerSet::Glove13 => "glove13",
        }
    }

    /// The shipped set of this name, if there is one.
    #[must_use]
    pub fn from_name(name: &str) -> Option<BuiltinMarkerSet> {
        BuiltinMarkerSet::ALL.into_iter().find(|b| b.name() == name)
    }

    /// The names of every shipped set, comma-separated (for messages and help texts).
    #[must_use]
    pub fn names_list() -> String {
        BuiltinMarkerSet::ALL.map(BuiltinMarkerSet::name).join(", ")
    }

    /// The text of the set's file, `fixtures/markersets/NAME.ron`, with the comments that
    /// say where each number comes from (for printing; handpose-io parses such files).
    /// Compiled in by `cargo xtask tables`.
    #[cfg(feature = "embedded")]
    #[must_use]
    pub fn ron(self) -> &'static str {
        crate::generated::markerset_ron(self)
    }

    /// The set, compiled in as Rust by `cargo xtask tables` (a unit test checks that each
    /// validates).
    #[cfg(feature = "embedded")]
    #[must_use]
    pub fn load(self) -> MarkerSet {
        crate::generated::markerset(self)
    }
}

impl std::fmt::Display for BuiltinMarkerSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl MarkerSet {
    /// One of the shipped sets by name.
    #[cfg(feature = "embedded")]
    pub fn builtin(name: &str) -> Result<MarkerSet, KinematicsError> {
        BuiltinMarkerSet::from_name(name)
            .map(BuiltinMarkerSet::load)
            .ok_or_else(|| KinematicsError::UnknownMarkerSet(name.to_string()))
    }

    /// All shipped sets.
    #[cfg(feature = "embedded")]
    #[must_use]
    pub fn builtins() -> Vec<MarkerSet> {
        BuiltinMarkerSet::ALL.map(BuiltinMarkerSet::load).to_vec()
    }

    /// The shipped set whose names best match `labels` (most markers found; ties: the
    /// smaller set). `None` when no shipped set has a single name in common.
    #[cfg(feature = "embedded")]
    pub fn best_match<S: AsRef<str>>(labels: &[S]) -> Option<MarkerSet> {
        let mut best: Option<(usize, usize, MarkerSet)> = None;
        for set in MarkerSet::builtins() {
            let hits = set
                .markers
                .iter()
                .filter(|m| labels.iter().any(|l| l.as_ref() == m.name))
                .count();
            let better = match &best {
                None => hits > 0,
                Some((h, len, _)) => hits > *h || (hits == *h && set.markers.len() < *len),
            };
            if better {
                best = Some((hits, set.markers.len(), set));
            }
        }
        best.map(|(_, _, s)| s)
    }

    /// Index of a marker by name.
    #[must_use]
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.markers.iter().position(|m| m.name == name)
    }

    /// Indices of the palm markers.
    #[must_use]
    pub fn palm_markers(&self) -> Vec<usize> {
        (0..self.markers.len())
            .filter(|&i| matches!(self.markers[i].attach, Attachment::Palm { .. }))
            .collect()
    }

    /// Index of the tip marker of a digit, if the set has one.
    #[must_use]
    pub fn tip_of(&self, d: Digit) -> Option<usize> {
        self.markers
            .iter()
            .position(|m| m.attach == Attachment::Tip(d))
    }

    /// Indices of all markers that move with a digit.
    #[must_use]
    pub fn markers_of(&self, d: Digit) -> Vec<usize> {
        (0..self.markers.len())
            .filter(|&i| self.markers[i].attach.digit() == Some(d))
            .collect()
    }

    /// Palm-frame position of a palm marker (right-hand coordinates).
    #[must_use]
    pub fn palm_position(&self, i: usize) -> Option<DVec3> {
        match self.markers.get(i)?.attach {
            Attachment::Palm { position_mm: p } => Some(DVec3::new(p.0, p.1, p.2)),
            _ => None,
        }
    }

    /// Checks names (non-empty, unique), numbers (finite) and links (0..=2; at most one tip per digit).
    pub fn validate(&self) -> Result<(), KinematicsError> {
        let bad = |marker: &str, why: String| KinematicsError::InvalidMarkerSet {
            set: self.name.clone(),
            marker: marker.to_string(),
            why,
        };
        let mut seen = std::collections::HashSet::new();
        for m in &self.markers {
            if m.name.trim().is_empty() {
                return Err(bad(&m.name, "empty name".into()));
            }
            if !seen.insert(m.name.as_str()) {
                return Err(bad(&m.name, "name appears twice".into()));
            }
            match m.attach {
                Attachment::Palm { position_mm: p } => {
                    if !(p.0.is_finite() && p.1.is_finite() && p.2.is_finite()) {
                        return Err(bad(&m.name, format!("position not finite: {p:?}")));
                    }
                }
                Attachment::Tip(_) => {}
                Attachment::Link {
                    link,
                    along_fraction,
                    dorsal_mm,
                    ..
                } => {
                    if link > 2 {
                        return Err(bad(&m.name, format!("link must be 0, 1 or 2, got {link}")));
                    }
                    if !(along_fraction.is_finite() && dorsal_mm.is_finite()) {
                        return Err(bad(&m.name, "offset not finite".into()));
                    }
                }
            }
        }
        for d in Digit::ALL {
            if self
                .markers
                .iter()
                .filter(|m| m.attach == Attachment::Tip(d))
                .count()
                > 1
            {
                return Err(bad(
                    d.name(),
                    "more than one tip marker for this digit".into(),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_loads_under_its_own_name() {
        for b in BuiltinMarkerSet::ALL {
            let set = b.load();
            assert_eq!(set.name, b.name());
            set.validate().unwrap();
            assert_eq!(BuiltinMarkerSet::from_name(b.name()), Some(b));
        }
        assert_eq!(BuiltinMarkerSet::from_name("nope"), None);
        assert_eq!(
            BuiltinMarkerSet::names_list(),
            "lien7, dorsum3-tips, glove13"
        );
    }

    #[test]
    fn builtins_parse() {
        let sets = MarkerSet::builtins();
        assert_eq!(sets.len(), 3);
        let lien = MarkerSet::builtin("lien7").unwrap();
        assert_eq!(lien.markers.len(), 7);
        assert_eq!(lien.palm_markers().len(), 2);
        let glove = MarkerSet::builtin("glove13").unwrap();
        assert_eq!(glove.markers.len(), 13);
        assert_eq!(glove.markers_of(Digit::Ring).len(), 2);
        assert!(MarkerSet::builtin("nope").is_err());
    }

    #[test]
    fn best_match_prefers_the_set_with_most_names() {
        let labels = [
            "hand_top",
            "hand_left",
            "hand_right",
            "index_tip",
            "pillow_top",
        ];
        assert_eq!(MarkerSet::best_match(&labels).unwrap().name, "glove13");
        assert_eq!(
            MarkerSet::best_match(&["wrist", "mcp3"]).unwrap().name,
            "lien7"
        );
        assert!(MarkerSet::best_match(&["x"]).is_none());
    }

    #[test]
    fn rejects_duplicates_and_bad_links() {
        let tip = |name: &str, d| MarkerDef {
            name: name.into(),
            attach: Attachment::Tip(d),
        };
        let set = |markers| MarkerSet {
            name: "x".into(),
            markers,
        };
        let dup = set(vec![tip("a", Digit::Index), tip("a", Digit::Ring)]);
        assert!(dup.validate().unwrap_err().to_string().contains("twice"));
        let two_tips = set(vec![tip("a", Digit::Index), tip("b", Digit::Index)]);
        assert!(two_tips.validate().is_err());
        let link = set(vec![MarkerDef {
            name: "a".into(),
            attach: Attachment::Link {
                digit: Digit::Index,
                link: 5,
                along_fraction: 0.5,
                dorsal_mm: 1.0,
            },
        }]);
        assert!(link.validate().unwrap_err().to_string().contains("link"));
    }
}
