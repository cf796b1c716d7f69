//! The serde form of `MODEL.json`'s `model` and `markerset` sections (and of marker-set
//! JSON files), owned here and converted by hand to and from kinematics' `HandModel` and
//! `MarkerSet`: a field renamed in kinematics does not change a file. The field and variant
//! names are the file format (`docs/model-json.md`); the golden file
//! `tests/golden/model_average_right_lien7.json` pins them. The same types, in RON syntax,
//! are the model and marker-set RON files (io's `model_ron` and `markerset` modules). Each
//! type carries the kinematics name as its serde name: RON writes struct names
//! (`HandModel(...)`, `MarkerSet(...)`) and checks them, and error messages ("expected
//! struct Digits") read as they did when the files were kinematics' serde form.

use handpose_kinematics::markerset::Attachment;
use handpose_kinematics::model::{DigitLimits, RestPosture, TipMarker};
use handpose_kinematics::{
    Digit, DigitGeometry, Digits, HandModel, MarkerDef, MarkerSet, ScaleGroup, Side,
};
use serde::{Deserialize, Serialize};

/// Five values, one per digit, by name.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Digits", expecting = "struct Digits")]
pub(crate) struct PerDigit<T> {
    thumb: T,
    index: T,
    middle: T,
    ring: T,
    little: T,
}

impl<T> PerDigit<T> {
    pub(crate) fn from_fn(mut f: impl FnMut(Digit) -> T) -> Self {
        PerDigit {
            thumb: f(Digit::Thumb),
            index: f(Digit::Index),
            middle: f(Digit::Middle),
            ring: f(Digit::Ring),
            little: f(Digit::Little),
        }
    }

    pub(crate) fn from_digits<U>(d: &Digits<U>, f: impl Fn(&U) -> T) -> Self {
        PerDigit {
            thumb: f(&d.thumb),
            index: f(&d.index),
            middle: f(&d.middle),
            ring: f(&d.ring),
            little: f(&d.little),
        }
    }

    pub(crate) fn into_digits<U>(self, f: impl Fn(T) -> U) -> Digits<U> {
        Digits {
            thumb: f(self.thumb),
            index: f(self.index),
            middle: f(self.middle),
            ring: f(self.ring),
            little: f(self.little),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Side", expecting = "enum Side")]
enum SideName {
    Right,
    Left,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Digit", expecting = "enum Digit")]
enum DigitName {
    Thumb,
    Index,
    Middle,
    Ring,
    Little,
}

impl From<Digit> for DigitName {
    fn from(d: Digit) -> Self {
        match d {
            Digit::Thumb => DigitName::Thumb,
            Digit::Index => DigitName::Index,
            Digit::Middle => DigitName::Middle,
            Digit::Ring => DigitName::Ring,
            Digit::Little => DigitName::Little,
        }
    }
}

impl From<DigitName> for Digit {
    fn from(d: DigitName) -> Self {
        match d {
            DigitName::Thumb => Digit::Thumb,
            DigitName::Index => Digit::Index,
            DigitName::Middle => Digit::Middle,
            DigitName::Ring => Digit::Ring,
            DigitName::Little => Digit::Little,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename = "ScaleGroup", expecting = "enum ScaleGroup")]
enum ScaleName {
    S1,
    S2,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename = "TipMarker", expecting = "struct TipMarker")]
struct TipMarkerSection {
    along_fraction: f64,
    dorsal_mm: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename = "DigitLimits", expecting = "struct DigitLimits")]
struct LimitsSection {
    abd_deg: (f64, f64),
    base_flex_deg: (f64, f64),
    mid_flex_deg: (f64, f64),
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename = "RestPosture", expecting = "struct RestPosture")]
struct RestSection {
    abd: f64,
    base_flex: f64,
    mid_flex: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename = "DigitGeometry", expecting = "struct DigitGeometry")]
struct GeometrySection {
    base_mm: (f64, f64, f64),
    rest_direction: (f64, f64, f64),
    dorsal_normal: (f64, f64, f64),
    links_mm: (f64, f64, f64),
    coupling: f64,
    tip_marker: TipMarkerSection,
    limits: LimitsSection,
    rest_deg: RestSection,
    link0_scale: ScaleName,
    /// Absent (and not written) when zero: files of the rigid model read and write as
    /// before the field existed.
    #[serde(default, skip_serializing_if = "is_zero3")]
    base_slide_mm: (f64, f64, f64),
}

/// Whether all three are zero (`base_slide_mm`'s default).
fn is_zero3(t: &(f64, f64, f64)) -> bool {
    *t == (0.0, 0.0, 0.0)
}

/// `model`: the whole hand model, enough to rebuild it exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename = "HandModel", expecting = "struct HandModel")]
pub(crate) struct ModelSection {
    name: String,
    side: SideName,
    hand_length_mm: f64,
    digits: PerDigit<GeometrySection>,
    scales: PerDigit<(f64, f64)>,
}

impl From<&DigitGeometry> for GeometrySection {
    fn from(g: &DigitGeometry) -> Self {
        GeometrySection {
            base_mm: g.base_mm,
            rest_direction: g.rest_direction,
            dorsal_normal: g.dorsal_normal,
            links_mm: g.links_mm,
            coupling: g.coupling,
            tip_marker: TipMarkerSection {
                along_fraction: g.tip_marker.along_fraction,
                dorsal_mm: g.tip_marker.dorsal_mm,
            },
            limits: LimitsSection {
                abd_deg: g.limits.abd_deg.into(),
                base_flex_deg: g.limits.base_flex_deg.into(),
                mid_flex_deg: g.limits.mid_flex_deg.into(),
            },
            rest_deg: RestSection {
                abd: g.rest_deg.abd,
                base_flex: g.rest_deg.base_flex,
                mid_flex: g.rest_deg.mid_flex,
            },
            link0_scale: match g.link0_scale {
                ScaleGroup::S1 => ScaleName::S1,
                ScaleGroup::S2 => ScaleName::S2,
            },
            base_slide_mm: g.base_slide_mm,
        }
    }
}

impl From<GeometrySection> for DigitGeometry {
    fn from(g: GeometrySection) -> Self {
        DigitGeometry {
            base_mm: g.base_mm,
            rest_direction: g.rest_direction,
            dorsal_normal: g.dorsal_normal,
            links_mm: g.links_mm,
            coupling: g.coupling,
            tip_marker: TipMarker {
                along_fraction: g.tip_marker.along_fraction,
                dorsal_mm: g.tip_marker.dorsal_mm,
            },
            limits: DigitLimits {
                abd_deg: g.limits.abd_deg.into(),
                base_flex_deg: g.limits.base_flex_deg.into(),
                mid_flex_deg: g.limits.mid_flex_deg.into(),
            },
            rest_deg: RestPosture {
                abd: g.rest_deg.abd,
                base_flex: g.rest_deg.base_flex,
                mid_flex: g.rest_deg.mid_flex,
            },
            link0_scale: match g.link0_scale {
                ScaleName::S1 => ScaleGroup::S1,
                ScaleName::S2 => ScaleGroup::S2,
            },
            base_slide_mm: g.base_slide_mm,
        }
    }
}

impl From<&HandModel> for ModelSection {
    fn from(m: &HandModel) -> Self {
        ModelSection {
            name: m.name.clone(),
            side: match m.side {
                Side::Right => SideName::Right,
                Side::Left => SideName::Left,
            },
            hand_length_mm: m.hand_length_mm,
            digits: PerDigit::from_digits(&m.digits, |g| GeometrySection::from(g)),
            scales: PerDigit::from_digits(&m.scales, |s| *s),
        }
    }
}

impl From<ModelSection> for HandModel {
    fn from(m: ModelSection) -> Self {
        HandModel {
            name: m.name,
            side: match m.side {
                SideName::Right => Side::Right,
                SideName::Left => Side::Left,
            },
            hand_length_mm: m.hand_length_mm,
            digits: m.digits.into_digits(DigitGeometry::from),
            scales: m.scales.into_digits(|s| s),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Attachment", expecting = "enum Attachment")]
enum AttachmentSection {
    Palm {
        position_mm: (f64, f64, f64),
    },
    Tip(DigitName),
    Link {
        digit: DigitName,
        link: usize,
        along_fraction: f64,
        dorsal_mm: f64,
    },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename = "MarkerDef", expecting = "struct MarkerDef")]
struct MarkerSection {
    name: String,
    attach: AttachmentSection,
}

/// `markerset`, and a marker-set JSON file: the set's name and its markers in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename = "MarkerSet", expecting = "struct MarkerSet")]
pub(crate) struct MarkerSetSection {
    name: String,
    markers: Vec<MarkerSection>,
}

impl From<&MarkerSet> for MarkerSetSection {
    fn from(s: &MarkerSet) -> Self {
        MarkerSetSection {
            name: s.name.clone(),
            markers: s
                .markers
                .iter()
                .map(|m| MarkerSection {
                    name: m.name.clone(),
                    attach: match m.attach {
                        Attachment::Palm { position_mm } => AttachmentSection::Palm { position_mm },
                        Attachment::Tip(d) => AttachmentSection::Tip(d.into()),
                        Attachment::Link {
                            digit,
                            link,
                            along_fraction,
                            dorsal_mm,
                        } => AttachmentSection::Link {
                            digit: digit.into(),
                            link,
                            along_fraction,
                            dorsal_mm,
                        },
                    },
                })
                .collect(),
        }
    }
}

impl From<MarkerSetSection> for MarkerSet {
    fn from(s: MarkerSetSection) -> Self {
        MarkerSet {
            name: s.name,
            markers: s
                .markers
                .into_iter()
                .map(|m| MarkerDef {
                    name: m.name,
                    attach: match m.attach {
                        AttachmentSection::Palm { position_mm } => Attachment::Palm { position_mm },
                        AttachmentSection::Tip(d) => Attachment::Tip(d.into()),
                        AttachmentSection::Link {
                            digit,
                            link,
                            along_fraction,
                            dorsal_mm,
                        } => Attachment::Link {
                            digit: digit.into(),
                            link,
                            along_fraction,
                            dorsal_mm,
                        },
                    },
                })
                .collect(),
        }
    }
}
