//! What a C3D file holds beyond its points ([`C3dExtras`]: parameter groups
//! and analog data), and how the writer merges it into its own groups.

use handpose_markers::MarkerSequence;

use super::options::{PointFormat, WriteOptions};
use super::parameters::{float_param, int_param};
use super::{C3dFile, Group, Parameter, labels::unique_names};

/// What a C3D file holds beyond its points, for writing it back
/// ([`encode_with`]): its parameter groups and its analog data.
#[derive(Debug, Clone, PartialEq)]
pub struct C3dExtras {
    /// The marker names the points were read as ([`C3dFile::to_sequence`]):
    /// parameters about the points are kept only for these same markers.
    pub labels: Vec<String>,
    /// 3-D frame rate of the source, in hertz.
    pub rate_hz: f64,
    /// Frames read from the source.
    pub frame_count: usize,
    /// Every parameter group of the source, in file order.
    pub groups: Vec<Group>,
    /// Analog channels.
    pub analog_channels: usize,
    /// Analog samples per 3-D frame and channel.
    pub analog_samples_per_frame: usize,
    /// The analog samples as stored (see [`C3dFile::analog`]).
    pub analog: Vec<f32>,
}

/// Groups the writer builds itself (their other parameters are carried).
const OWN_GROUPS: [&str; 3] = ["POINT", "ANALOG", "TRIAL"];

impl C3dExtras {
    /// One line per kind of content a format other than C3D cannot hold:
    /// analog channels, and parameter groups beyond POINT, ANALOG and TRIAL.
    pub fn contents(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.analog_channels > 0 {
            out.push(format!(
                "{} analog channels ({} samples each) not written",
                self.analog_channels,
                self.frame_count * self.analog_samples_per_frame
            ));
        }
        let names: Vec<&str> = self
            .groups
            .iter()
            .filter(|g| {
                !g.name.is_empty() && !OWN_GROUPS.iter().any(|o| g.name.eq_ignore_ascii_case(o))
            })
            .map(|g| g.name.as_str())
            .collect();
        if !names.is_empty() {
            out.push(format!(
                "c3d parameter groups not written: {}",
                names.join(", ")
            ));
        }
        out
    }
}

impl C3dFile {
    /// The groups and analog data of the file, for [`encode_with`], without copying them.
    pub fn into_extras(self) -> C3dExtras {
        let labels = unique_names(&self.labels);
        self.into_extras_named(labels)
    }

    /// [`into_extras`](Self::into_extras) with the marker names already made
    /// by [`to_sequence`](Self::to_sequence) (saves making them again).
    pub fn into_extras_named(self, labels: Vec<String>) -> C3dExtras {
        C3dExtras {
            labels,
            rate_hz: self.rate_hz,
            frame_count: self.frame_count,
            groups: self.groups,
            analog_channels: self.analog_channels,
            analog_samples_per_frame: self.analog_samples_per_frame,
            analog: self.analog,
        }
    }

    /// The groups and analog data of the file, for [`encode_with`].
    pub fn extras(&self) -> C3dExtras {
        C3dExtras {
            labels: unique_names(&self.labels),
            rate_hz: self.rate_hz,
            frame_count: self.frame_count,
            groups: self.groups.clone(),
            analog_channels: self.analog_channels,
            analog_samples_per_frame: self.analog_samples_per_frame,
            analog: self.analog.clone(),
        }
    }
}

/// Analog data to write after each frame's points.
pub(super) struct AnalogOut<'a> {
    /// Values per frame (channels x samples per frame).
    pub(super) per_frame: usize,
    pub(super) samples_per_frame: usize,
    pub(super) values: &'a [f32],
    pub(super) unsigned: bool,
}

/// Whether a parameter name is one the writer makes for POINT.
fn own_point_parameter(name: &str) -> bool {
    let n = name.to_ascii_uppercase();
    let numbered = |base: &str| {
        n.strip_prefix(base)
            .is_some_and(|rest| rest.chars().all(|c| c.is_ascii_digit()))
    };
    matches!(
        n.as_str(),
        "USED" | "SCALE" | "RATE" | "DATA_START" | "FRAMES" | "LONG_FRAMES" | "UNITS"
    ) || numbered("LABELS")
        || numbered("DESCRIPTIONS")
}

/// Adds what `extras` holds to the writer's own groups (POINT, ANALOG,
/// TRIAL, in this order); returns the analog data to write and what could
/// not be kept.
pub(super) fn merge_extras<'a>(
    groups: &mut Vec<Group>,
    seq: &MarkerSequence,
    extras: &'a C3dExtras,
    opts: &WriteOptions,
) -> (Option<AnalogOut<'a>>, Vec<String>) {
    let mut dropped = Vec::new();
    if let Some(src) = extras.group("POINT") {
        merge_point(
            &mut groups[0],
            src,
            extras.labels == seq.names(),
            &mut dropped,
        );
    }
    let analog = merge_analog(&mut groups[1], seq, extras, opts, &mut dropped);
    if let Some(src) = extras.group("TRIAL") {
        // Everything but the frame range, which is the sequence's.
        groups[2].parameters.extend(
            src.parameters
                .iter()
                .filter(|p| {
                    !p.name.eq_ignore_ascii_case("ACTUAL_START_FIELD")
                        && !p.name.eq_ignore_ascii_case("ACTUAL_END_FIELD")
                })
                .cloned(),
        );
    }
    append_other_groups(groups, extras, analog.is_some(), &mut dropped);
    (analog, dropped)
}

impl C3dExtras {
    /// The first group of this name (case-insensitive).
    fn group(&self, name: &str) -> Option<&Group> {
        self.groups
            .iter()
            .find(|g| g.name.eq_ignore_ascii_case(name))
    }
}

/// POINT: the source's parameters about the points (descriptions
/// included), kept for the same points only.
fn merge_point(point: &mut Group, src: &Group, same_points: bool, dropped: &mut Vec<String>) {
    let extra: Vec<&Parameter> = src
        .parameters
        .iter()
        .filter(|p| !own_point_parameter(&p.name))
        .collect();
    if same_points {
        let descriptions: Vec<&Parameter> = src
            .parameters
            .iter()
            .filter(|p| p.name.to_ascii_uppercase().starts_with("DESCRIPTIONS"))
            .collect();
        if !descriptions.is_empty() {
            point
                .parameters
                .retain(|p| !p.name.starts_with("DESCRIPTIONS"));
            point.parameters.extend(descriptions.into_iter().cloned());
        }
        point.parameters.extend(extra.into_iter().cloned());
    } else if !extra.is_empty() {
        let names: Vec<&str> = extra.iter().map(|p| p.name.as_str()).collect();
        dropped.push(format!(
            "POINT parameters of the source's markers not written (the markers changed): {}",
            names.join(", ")
        ));
    }
}

/// ANALOG: the channels, carried when the frames are the source's frames
/// and their values fit the output's number format.
fn merge_analog<'a>(
    analog_group: &mut Group,
    seq: &MarkerSequence,
    extras: &'a C3dExtras,
    opts: &WriteOptions,
    dropped: &mut Vec<String>,
) -> Option<AnalogOut<'a>> {
    let ch = extras.analog_channels;
    let spf = extras.analog_samples_per_frame;
    if ch == 0 {
        return None;
    }
    let per_frame = ch * spf;
    let unsigned = extras
        .group("ANALOG")
        .and_then(|g| g.parameter("FORMAT"))
        .and_then(|p| p.as_strings().into_iter().next())
        .is_some_and(|f| f.eq_ignore_ascii_case("UNSIGNED"));
    let same_frames = extras.frame_count == seq.frame_count()
        && (extras.rate_hz as f32) == (seq.rate_hz() as f32)
        && extras.analog.len() == per_frame * seq.frame_count();
    let representable = match opts.format {
        PointFormat::Float => extras
            .analog
            .iter()
            .all(|&v| opts.processor.f32_to(v).is_some()),
        PointFormat::Integer { .. } => extras.analog.iter().all(|&v| {
            v.fract() == 0.0
                && if unsigned {
                    (0.0..=65535.0).contains(&v)
                } else {
                    (-32768.0..=32767.0).contains(&v)
                }
        }),
    };
    if !(same_frames && representable && spf <= 65535 && per_frame <= 65535) {
        dropped.push(format!(
            "{ch} analog channels ({} samples each) not written: {}",
            extras.frame_count * spf,
            if !same_frames {
                "the frames are not the source's frames"
            } else {
                "their values do not fit the output's number format"
            }
        ));
        return None;
    }
    let rate = (spf as f64 * seq.rate_hz()) as f32;
    // ANALOG:USED and RATE describe the data written after each
    // frame's points, whether or not the source had an ANALOG group
    // (its channels may come from header words 3 and 10 alone):
    // without them a reader takes USED = 0, and every frame after the
    // first starts inside the previous one's analog samples.
    let mut params = vec![
        int_param("USED", vec![ch as u16 as i16]),
        float_param("RATE", rate),
    ];
    if let Some(src) = extras.group("ANALOG") {
        params.extend(
            src.parameters
                .iter()
                .filter(|p| {
                    !p.name.eq_ignore_ascii_case("USED") && !p.name.eq_ignore_ascii_case("RATE")
                })
                .cloned(),
        );
        analog_group.description = src.description.clone();
    }
    analog_group.parameters = params;
    Some(AnalogOut {
        per_frame,
        samples_per_frame: spf,
        values: &extras.analog,
        unsigned,
    })
}

/// Every group other than POINT, ANALOG and TRIAL, verbatim (renumbered);
/// force plates only with their analog data.
fn append_other_groups(
    groups: &mut Vec<Group>,
    extras: &C3dExtras,
    analog_written: bool,
    dropped: &mut Vec<String>,
) {
    let mut id = 4u8;
    for g in &extras.groups {
        if g.name.is_empty() || OWN_GROUPS.iter().any(|o| g.name.eq_ignore_ascii_case(o)) {
            continue;
        }
        if g.name.eq_ignore_ascii_case("FORCE_PLATFORM")
            && !analog_written
            && extras.analog_channels > 0
        {
            dropped
                .push("c3d group FORCE_PLATFORM not written (its analog channels were not)".into());
            continue;
        }
        if id > 127 {
            dropped.push(format!(
                "c3d group {} not written (more than 127 groups)",
                g.name
            ));
            continue;
        }
        let mut g = g.clone();
        g.id = id;
        id += 1;
        groups.push(g);
    }
}
