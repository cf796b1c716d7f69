//! The hand model as data: geometry, limits, couplings and scales (the files that store it
//! are handpose-io's: `io::model_ron`, `io::model_json`).

use glam::DVec3;

use crate::KinematicsError;
pub use crate::interval::Interval;

/// The five digits, in the order of the 27 DOF.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Digit {
    /// The thumb (CMC, MCP, IP joints).
    Thumb,
    /// The index finger.
    Index,
    /// The middle finger.
    Middle,
    /// The ring finger.
    Ring,
    /// The little finger.
    Little,
}

impl Digit {
    /// All digits in DOF order.
    pub const ALL: [Digit; 5] = [
        Digit::Thumb,
        Digit::Index,
        Digit::Middle,
        Digit::Ring,
        Digit::Little,
    ];

    /// Position in [`Digit::ALL`].
    #[must_use]
    pub fn index(self) -> usize {
        self as usize
    }

    /// Lower-case name as used in DOF and marker names (`thumb`, `index`, ...).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Digit::Thumb => "thumb",
            Digit::Index => "index",
            Digit::Middle => "middle",
            Digit::Ring => "ring",
            Digit::Little => "little",
        }
    }

    /// The digit with this lower-case name.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Digit> {
        Digit::ALL.into_iter().find(|d| d.name() == name)
    }

    /// Whether this is the thumb.
    #[must_use]
    pub fn is_thumb(self) -> bool {
        self == Digit::Thumb
    }
}

/// Which hand. Left hands use the right-hand geometry mirrored in x (palm frame).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Side {
    /// A right hand (the geometry as stored).
    #[default]
    Right,
    /// A left hand: the palm frame's x is mirrored.
    Left,
}

impl Side {
    /// `right` or `left`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Side::Right => "right",
            Side::Left => "left",
        }
    }
    /// Mirrors a palm-frame point of the right-hand geometry into this side's palm frame.
    #[must_use]
    pub fn mirror(self, p: DVec3) -> DVec3 {
        match self {
            Side::Right => p,
            Side::Left => DVec3::new(-p.x, p.y, p.z),
        }
    }
}

/// One value per digit, stored by name so RON and JSON files read naturally.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Digits<T> {
    /// The thumb's value.
    pub thumb: T,
    /// The index finger's value.
    pub index: T,
    /// The middle finger's value.
    pub middle: T,
    /// The ring finger's value.
    pub ring: T,
    /// The little finger's value.
    pub little: T,
}

impl<T> Digits<T> {
    /// The value of one digit.
    pub fn get(&self, d: Digit) -> &T {
        match d {
            Digit::Thumb => &self.thumb,
            Digit::Index => &self.index,
            Digit::Middle => &self.middle,
            Digit::Ring => &self.ring,
            Digit::Little => &self.little,
        }
    }
    /// The value of one digit, mutably.
    pub fn get_mut(&mut self, d: Digit) -> &mut T {
        match d {
            Digit::Thumb => &mut self.thumb,
            Digit::Index => &mut self.index,
            Digit::Middle => &mut self.middle,
            Digit::Ring => &mut self.ring,
            Digit::Little => &mut self.little,
        }
    }
    /// Builds one value per digit.
    pub fn from_fn(mut f: impl FnMut(Digit) -> T) -> Self {
        Digits {
            thumb: f(Digit::Thumb),
            index: f(Digit::Index),
            middle: f(Digit::Middle),
            ring: f(Digit::Ring),
            little: f(Digit::Little),
        }
    }
}

/// Which of the two scale factors scales a digit's first link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ScaleGroup {
    /// Scaled with the segment below the MP joint (the thumb's metacarpal).
    S1,
    /// Scaled with the phalanges above the MP joint (a finger's proximal phalanx).
    S2,
}

/// Where a digit's fingertip marker sits on its distal link.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TipMarker {
    /// Distance from the distal link's proximal joint, as a fraction of the (scaled) link length.
    pub along_fraction: f64,
    /// Offset toward the nail side, in mm (not scaled: marker radius plus nail).
    pub dorsal_mm: f64,
}

/// Joint limits of a digit, in degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct DigitLimits {
    /// Abduction range (finger MCP / thumb CMC).
    pub abd_deg: Interval,
    /// Flexion range of the base joint (finger MCP / thumb CMC).
    pub base_flex_deg: Interval,
    /// Flexion range of the middle joint (finger PIP / thumb MCP); the last joint follows by coupling.
    pub mid_flex_deg: Interval,
}

/// A rest posture of a digit in degrees (used when predicting over long gaps).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RestPosture {
    /// Abduction.
    pub abd: f64,
    /// Base-joint flexion.
    pub base_flex: f64,
    /// Middle-joint flexion.
    pub mid_flex: f64,
}

/// Geometry of one digit of the unscaled model, in the right-hand palm frame.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct DigitGeometry {
    /// Base joint centre (finger MCP, thumb CMC) from the wrist centre, mm, unscaled (scaled by s1).
    pub base_mm: (f64, f64, f64),
    /// Direction of the straight digit at zero abduction (normalised on load).
    pub rest_direction: (f64, f64, f64),
    /// Nail-side normal of the digit's flexion plane (made orthogonal to `rest_direction` on load).
    pub dorsal_normal: (f64, f64, f64),
    /// Link lengths from the base joint outward, mm, unscaled.
    pub links_mm: (f64, f64, f64),
    /// Coupling κ of the last joint: θ_last = κ · θ_mid.
    pub coupling: f64,
    /// The fingertip marker's place on the distal link.
    pub tip_marker: TipMarker,
    /// Joint limits.
    pub limits: DigitLimits,
    /// Rest posture.
    pub rest_deg: RestPosture,
    /// Which scale factor scales the first link.
    pub link0_scale: ScaleGroup,
    /// The base joint's slide with its flexion, mm, in the digit's rest frame (along the
    /// rest direction, along the flexion axis `dorsal × rest`, dorsal), not scaled: at a
    /// base flexion θ the whole chain (its joints and markers) is moved by
    /// `v (1 − cos θ)` — the path a metacarpal head takes when the CMC flexes with the
    /// fist, or the back-of-hand markers' skin sliding over the knuckles. Zero (the
    /// default, and the paper's rigid model) leaves every position unchanged; so does any
    /// `v` at zero base flexion (the zero posture is the same).
    #[cfg_attr(feature = "serde", serde(default))]
    pub base_slide_mm: (f64, f64, f64),
}

/// A hand model: geometry of the average hand plus the subject's two scale factors per digit.
///
/// This is the schema of the RON model files under `fixtures/models/` and of the model
/// section of `MODEL.json`.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct HandModel {
    /// Name of the geometry (the coefficient tables are keyed by it and by its content).
    pub name: String,
    /// Right or left hand.
    pub side: Side,
    /// Hand length H of the unscaled geometry, mm (documentation and plausibility checks).
    pub hand_length_mm: f64,
    /// Per-digit geometry.
    pub digits: Digits<DigitGeometry>,
    /// Scale factors (s1 below the MP joint, s2 above it) per digit.
    pub scales: Digits<(f64, f64)>,
}

/// The text of the default right hand's model file, `fixtures/models/average_right.ron`,
/// with the comments that say where each number comes from (for printing; handpose-io
/// parses such files). Compiled in by `cargo xtask tables`.
#[cfg(feature = "embedded")]
pub const DEFAULT_MODEL_RON: &str = crate::generated::AVERAGE_RIGHT_RON;

/// Longest base-joint slide ([`DigitGeometry::base_slide_mm`]) a model accepts, mm.
pub const MAX_BASE_SLIDE_MM: f64 = 30.0;

/// Range of scale factors a model accepts.
pub const SCALE_RANGE: (f64, f64) = (0.5, 2.0);

pub(crate) fn v3(t: (f64, f64, f64)) -> DVec3 {
    DVec3::new(t.0, t.1, t.2)
}

impl HandModel {
    /// The default ("average") right hand: the model of [`DEFAULT_MODEL_RON`], compiled in
    /// as Rust by `cargo xtask tables` (a unit test checks that it validates).
    #[cfg(feature = "embedded")]
    #[must_use]
    pub fn average_right() -> HandModel {
        crate::generated::average_right()
    }

    /// The default hand of the given side.
    #[cfg(feature = "embedded")]
    #[must_use]
    pub fn average(side: Side) -> HandModel {
        let mut m = HandModel::average_right();
        m.side = side;
        m
    }

    /// The scale factors `(s1, s2)` of a digit.
    #[must_use]
    pub fn scale(&self, d: Digit) -> (f64, f64) {
        *self.scales.get(d)
    }

    /// Sets the scale factors of a digit (checked).
    pub fn set_scale(&mut self, d: Digit, s1: f64, s2: f64) -> Result<(), KinematicsError> {
        check_scale(d, s1, s2)?;
        *self.scales.get_mut(d) = (s1, s2);
        Ok(())
    }

    /// The lengths of the paper's two segments of a digit, mm, after scaling:
    /// below the MP joint (finger: wrist→MCP distance; thumb: CMC offset + metacarpal... the
    /// metacarpal) and above it (the phalanges, summed).
    #[must_use]
    pub fn segment_lengths_mm(&self, d: Digit) -> (f64, f64) {
        let g = self.digits.get(d);
        let (s1, s2) = self.scale(d);
        let l = g.links_mm;
        match g.link0_scale {
            ScaleGroup::S1 => (s1 * l.0, s2 * (l.1 + l.2)),
            ScaleGroup::S2 => (s1 * v3(g.base_mm).length(), s2 * (l.0 + l.1 + l.2)),
        }
    }

    /// Checks every number: finite, positive lengths, ordered limits, non-degenerate frames, scales in range.
    pub fn validate(&self) -> Result<(), KinematicsError> {
        if !(self.hand_length_mm.is_finite() && self.hand_length_mm > 0.0) {
            return Err(KinematicsError::InvalidModel {
                digit: None,
                field: "hand_length_mm".into(),
                why: format!("must be finite and positive, got {}", self.hand_length_mm),
            });
        }
        for d in Digit::ALL {
            let g = self.digits.get(d);
            check_frame(d, g)?;
            check_lengths(d, g)?;
            check_limits(d, g)?;
            let (s1, s2) = self.scale(d);
            check_scale(d, s1, s2)?;
        }
        Ok(())
    }
}

/// The [`KinematicsError::InvalidModel`] of digit `d`'s `field`.
fn invalid(d: Digit, field: &str, why: String) -> KinematicsError {
    KinematicsError::InvalidModel {
        digit: Some(d),
        field: field.to_string(),
        why,
    }
}

/// [`HandModel::validate`] of a digit's frame: a finite base, finite non-zero rest and dorsal
/// directions, not nearly parallel.
fn check_frame(d: Digit, g: &DigitGeometry) -> Result<(), KinematicsError> {
    let finite3 = |t: (f64, f64, f64)| t.0.is_finite() && t.1.is_finite() && t.2.is_finite();
    if !finite3(g.base_mm) {
        return Err(invalid(
            d,
            "base_mm",
            format!("not finite: {:?}", g.base_mm),
        ));
    }
    let u = v3(g.rest_direction);
    let n = v3(g.dorsal_normal);
    if !finite3(g.rest_direction) || u.length() < 1e-6 {
        return Err(invalid(
            d,
            "rest_direction",
            format!(
                "must be a finite non-zero vector, got {:?}",
                g.rest_direction
            ),
        ));
    }
    if !finite3(g.dorsal_normal) || n.length() < 1e-6 {
        return Err(invalid(
            d,
            "dorsal_normal",
            format!(
                "must be a finite non-zero vector, got {:?}",
                g.dorsal_normal
            ),
        ));
    }
    let slide = v3(g.base_slide_mm);
    if !(finite3(g.base_slide_mm) && slide.length() <= MAX_BASE_SLIDE_MM) {
        return Err(invalid(
            d,
            "base_slide_mm",
            format!(
                "must be finite and at most {MAX_BASE_SLIDE_MM} mm long, got {:?}",
                g.base_slide_mm
            ),
        ));
    }
    if u.normalize().cross(n.normalize()).length() < 0.5 {
        return Err(invalid(
            d,
            "dorsal_normal",
            "is nearly parallel to rest_direction (more than 60° off perpendicular)".into(),
        ));
    }
    Ok(())
}

/// [`HandModel::validate`] of a digit's lengths: positive links, the coupling in [0, 2] and
/// the tip marker's place.
fn check_lengths(d: Digit, g: &DigitGeometry) -> Result<(), KinematicsError> {
    let l = g.links_mm;
    for (i, len) in [l.0, l.1, l.2].into_iter().enumerate() {
        if !(len.is_finite() && len > 0.0) {
            return Err(invalid(
                d,
                "links_mm",
                format!("link {i} must be finite and positive, got {len}"),
            ));
        }
    }
    if !(g.coupling.is_finite() && (0.0..=2.0).contains(&g.coupling)) {
        return Err(invalid(
            d,
            "coupling",
            format!("must be in [0, 2], got {}", g.coupling),
        ));
    }
    let t = g.tip_marker;
    if !(t.along_fraction.is_finite() && (0.0..=1.5).contains(&t.along_fraction)) {
        return Err(invalid(
            d,
            "tip_marker.along_fraction",
            format!("must be in [0, 1.5], got {}", t.along_fraction),
        ));
    }
    if !(t.dorsal_mm.is_finite() && t.dorsal_mm.abs() <= 50.0) {
        return Err(invalid(
            d,
            "tip_marker.dorsal_mm",
            format!("must be finite and within ±50 mm, got {}", t.dorsal_mm),
        ));
    }
    Ok(())
}

/// [`HandModel::validate`] of a digit's joint limits (ordered, within ±180°, abduction inside
/// ±90°) and its finite rest posture.
fn check_limits(d: Digit, g: &DigitGeometry) -> Result<(), KinematicsError> {
    for (name, Interval { min: lo, max: hi }) in [
        ("limits.abd_deg", g.limits.abd_deg),
        ("limits.base_flex_deg", g.limits.base_flex_deg),
        ("limits.mid_flex_deg", g.limits.mid_flex_deg),
    ] {
        if !(lo.is_finite() && hi.is_finite() && lo < hi && lo >= -180.0 && hi <= 180.0) {
            return Err(invalid(
                d,
                name,
                format!("must be finite with lower < upper within ±180°, got ({lo}, {hi})"),
            ));
        }
    }
    if g.limits.abd_deg.min <= -90.0 || g.limits.abd_deg.max >= 90.0 {
        return Err(invalid(
            d,
            "limits.abd_deg",
            "must lie inside (-90°, 90°)".into(),
        ));
    }
    let r = g.rest_deg;
    if !(r.abd.is_finite() && r.base_flex.is_finite() && r.mid_flex.is_finite()) {
        return Err(invalid(d, "rest_deg", "not finite".into()));
    }
    Ok(())
}

/// Checks a digit's scale factors against [`SCALE_RANGE`] ([`KinematicsError::ScaleOutOfRange`]
/// names the first one outside).
pub fn check_scale(d: Digit, s1: f64, s2: f64) -> Result<(), KinematicsError> {
    for (which, s) in [("s1", s1), ("s2", s2)] {
        if !(s.is_finite() && s >= SCALE_RANGE.0 && s <= SCALE_RANGE.1) {
            return Err(KinematicsError::ScaleOutOfRange {
                digit: d,
                which,
                value: s,
                min: SCALE_RANGE.0,
                max: SCALE_RANGE.1,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_compiled_in_default_model_validates() {
        let m = HandModel::average_right();
        assert_eq!(m.name, "average-right");
        m.validate().unwrap();
        assert_eq!(HandModel::average(Side::Left).side, Side::Left);
    }

    #[test]
    fn segment_lengths_follow_buchholz() {
        let m = HandModel::average_right();
        let (mc, ph) = m.segment_lengths_mm(Digit::Thumb);
        assert!((mc - 0.251 * 185.0).abs() < 1e-9);
        assert!((ph - (0.196 + 0.158) * 185.0).abs() < 1e-9);
        let (_, ph) = m.segment_lengths_mm(Digit::Index);
        assert!((ph - (0.245 + 0.143 + 0.097) * 185.0).abs() < 1e-9);
    }

    #[test]
    fn invalid_models_are_rejected_with_the_field() {
        let mut m = HandModel::average_right();
        m.digits.ring.links_mm.1 = -3.0;
        let e = m.validate().unwrap_err().to_string();
        assert!(e.contains("ring") && e.contains("links_mm"), "{e}");
        let mut m = HandModel::average_right();
        m.digits.index.limits.mid_flex_deg = Interval::new(10.0, f64::NAN);
        assert!(m.validate().is_err());
        let mut m = HandModel::average_right();
        m.scales.little = (1.0, 7.0);
        assert!(matches!(
            m.validate(),
            Err(KinematicsError::ScaleOutOfRange { which: "s2", .. })
        ));
    }
}
