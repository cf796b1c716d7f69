//! From a marker sequence to palm-frame observations: column matching, the palm frame of
//! each frame (Kabsch for three or more palm markers; the paper's two markers plus the
//! middle fingertip otherwise), and each digit's markers in right-hand palm coordinates.

use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::{
    Attachment, Digit, HandModel, MarkerSet, Side, WristPose, fit_rigid, fit_two_markers_and_plane,
};
use handpose_markers::MarkerSequence;

use crate::CalibrationError;

/// Largest distance of a palm marker from the middle finger's flexion plane for the
/// two-marker palm frame, mm.
pub(crate) const PLANE_TOLERANCE_MM: f64 = 1.0;

/// The sequence's column of each marker of the set (`None`: not recorded).
pub(crate) fn match_columns(seq: &MarkerSequence, set: &MarkerSet) -> Vec<Option<usize>> {
    seq.marker_indices(set.markers.iter().map(|m| m.name.as_str()))
}

/// A sample as a vector, `None` when missing, not recorded or not finite.
#[inline]
pub(crate) fn sample(seq: &MarkerSequence, frame: usize, column: Option<usize>) -> Option<DVec3> {
    let c = column?;
    let p = seq.sample(frame, c)?;
    let v = DVec3::from_array(p);
    v.is_finite().then_some(v)
}

/// Checks the sequence: at least one frame, a finite positive rate, finite samples.
pub(crate) fn check_sequence(seq: &MarkerSequence) -> Result<(), CalibrationError> {
    if seq.frame_count() == 0 {
        return Err(CalibrationError::EmptySequence);
    }
    let rate = seq.rate_hz();
    if !(rate.is_finite() && rate > 0.0) {
        return Err(CalibrationError::BadRate(rate));
    }
    let n = seq.marker_count();
    for (i, s) in seq.samples().iter().enumerate() {
        if let Some(p) = s
            && let Some(v) = p.iter().find(|v| !v.is_finite())
        {
            return Err(CalibrationError::NonFinite {
                frame: i / n.max(1),
                marker: seq.names()[i % n.max(1)].clone(),
                value: *v,
            });
        }
    }
    Ok(())
}

/// The middle finger's flexion plane at zero abduction in right-hand palm coordinates:
/// unit normal and offset (`normal · p = offset`).
pub(crate) fn middle_plane(model: &HandModel) -> (DVec3, f64) {
    let g = model.digits.get(Digit::Middle);
    let (_, _, frame_w) = digit_axes(g);
    let base = DVec3::new(g.base_mm.0, g.base_mm.1, g.base_mm.2) * model.scale(Digit::Middle).0;
    (frame_w, frame_w.dot(base))
}

/// A digit's axes as the kinematics builds them: rest direction `u0`, dorsal normal `n`
/// (made orthogonal to `u0`) and the flexion-plane normal `w0 = n × u0`.
pub(crate) fn digit_axes(g: &handpose_kinematics::DigitGeometry) -> (DVec3, DVec3, DVec3) {
    let v = |t: (f64, f64, f64)| DVec3::new(t.0, t.1, t.2);
    let u0 = v(g.rest_direction).normalize();
    let n = v(g.dorsal_normal);
    let n = (n - u0 * n.dot(u0)).normalize();
    (u0, n, n.cross(u0))
}

/// How the palm frame is placed in each frame.
#[derive(Debug, Clone)]
pub(crate) enum PalmMethod {
    /// Three or more rigid palm markers: Kabsch on the visible ones (at least three).
    Rigid {
        /// Set indices and right-hand palm positions.
        markers: Vec<(usize, DVec3)>,
    },
    /// Exactly two palm markers plus the middle fingertip in the middle finger's plane.
    TwoAndTip {
        a: (usize, DVec3),
        b: (usize, DVec3),
        tip: usize,
        normal: DVec3,
    },
}

impl PalmMethod {
    /// Chooses the method for a set whose palm markers are recorded in `columns`.
    pub(crate) fn choose(
        seq: &MarkerSequence,
        set: &MarkerSet,
        model: &HandModel,
        columns: &[Option<usize>],
    ) -> Result<PalmMethod, CalibrationError> {
        let palm = set.palm_markers();
        if palm.len() < 2 {
            return Err(CalibrationError::TooFewPalmMarkersInSet {
                set: set.name.clone(),
                count: palm.len(),
            });
        }
        let recorded: Vec<(usize, DVec3)> = palm
            .iter()
            .filter(|&&i| columns[i].is_some())
            .filter_map(|&i| set.palm_position(i).map(|p| (i, p)))
            .collect();
        let names = || {
            palm.iter()
                .map(|&i| set.markers[i].name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let needed = if palm.len() >= 3 { 3 } else { 2 };
        if recorded.len() >= 3 {
            return Ok(PalmMethod::Rigid { markers: recorded });
        }
        if recorded.len() < needed || recorded.len() < 2 {
            let mut cols: Vec<&str> = seq.names().iter().map(String::as_str).take(20).collect();
            if seq.names().len() > 20 {
                cols.push("...");
            }
            return Err(CalibrationError::NoPalmMarkers {
                set: set.name.clone(),
                markers: names(),
                found: recorded.len(),
                needed,
                columns: cols.join(", "),
            });
        }
        // Exactly two palm markers recorded (and the set has two): the paper's construction.
        let (a, b) = (recorded[0], recorded[1]);
        let err = |why: String| CalibrationError::TwoMarkerFrame {
            set: set.name.clone(),
            a: set.markers[a.0].name.clone(),
            b: set.markers[b.0].name.clone(),
            why,
        };
        let Some(tip) = set.tip_of(Digit::Middle) else {
            return Err(err("the set has no middle fingertip marker".into()));
        };
        if columns[tip].is_none() {
            return Err(err(format!(
                "the sequence has no column {:?}",
                set.markers[tip].name
            )));
        }
        let (normal, offset) = middle_plane(model);
        for (i, p) in [a, b] {
            let off = normal.dot(p) - offset;
            if off.abs() > PLANE_TOLERANCE_MM {
                return Err(err(format!(
                    "marker {:?} is {off:.1} mm from the middle finger's plane (tolerance {PLANE_TOLERANCE_MM} mm)",
                    set.markers[i].name
                )));
            }
        }
        if (b.1 - a.1).length() < 1.0 {
            return Err(err("the two palm markers coincide in the set".into()));
        }
        Ok(PalmMethod::TwoAndTip { a, b, tip, normal })
    }

    /// What a frame needs, for messages.
    pub(crate) fn needs(&self, set: &MarkerSet) -> String {
        match self {
            PalmMethod::Rigid { markers } => format!("3 of the {} palm markers", markers.len()),
            PalmMethod::TwoAndTip { a, b, tip, .. } => format!(
                "palm markers {:?}, {:?} and the middle fingertip {:?}",
                set.markers[a.0].name, set.markers[b.0].name, set.markers[*tip].name
            ),
        }
    }

    /// Names of the palm markers used.
    pub(crate) fn marker_names(&self, set: &MarkerSet) -> String {
        let idx: Vec<usize> = match self {
            PalmMethod::Rigid { markers } => markers.iter().map(|m| m.0).collect(),
            PalmMethod::TwoAndTip { a, b, .. } => vec![a.0, b.0],
        };
        idx.iter()
            .map(|&i| set.markers[i].name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The palm pose of every frame (world ← palm frame of the model's side), `None` where the
/// frame does not show enough markers. Also returns the number of frames where the palm
/// markers themselves were visible.
pub(crate) fn palm_poses(
    seq: &MarkerSequence,
    columns: &[Option<usize>],
    method: &PalmMethod,
    side: Side,
) -> (Vec<Option<WristPose>>, usize) {
    let n = seq.frame_count();
    let mut out = Vec::with_capacity(n);
    let mut palm_frames = 0;
    let mut previous: Option<DQuat> = None;
    let mut model = Vec::new();
    let mut world = Vec::new();
    for k in 0..n {
        let pose = match method {
            PalmMethod::Rigid { markers } => {
                model.clear();
                world.clear();
                for &(i, p) in markers {
                    if let Some(w) = sample(seq, k, columns[i]) {
                        model.push(side.mirror(p));
                        world.push(w);
                    }
                }
                if model.len() >= 3 {
                    palm_frames += 1;
                    fit_rigid(&model, &world, None).ok().map(|f| f.pose)
                } else {
                    None
                }
            }
            PalmMethod::TwoAndTip { a, b, tip, normal } => {
                let wa = sample(seq, k, columns[a.0]);
                let wb = sample(seq, k, columns[b.0]);
                let wc = sample(seq, k, columns[*tip]);
                match (wa, wb, wc) {
                    (Some(wa), Some(wb), wc) => {
                        palm_frames += 1;
                        wc.and_then(|wc| {
                            fit_two_markers_and_plane(
                                side.mirror(a.1),
                                side.mirror(b.1),
                                side.mirror(*normal),
                                [wa, wb, wc],
                                previous,
                            )
                            .ok()
                        })
                    }
                    _ => None,
                }
            }
        };
        // The previous frame's rotation resolves the two-marker frame's mirror ambiguity;
        // after a gap the palmar-tip rule of the kinematics decides again.
        previous = pose.map(|p| p.rotation);
        out.push(pose);
    }
    (out, palm_frames)
}

/// A world point in right-hand palm coordinates.
#[inline]
pub(crate) fn to_palm(side: Side, pose: &WristPose, p: DVec3) -> DVec3 {
    side.mirror(pose.to_palm(p))
}

/// The markers of one digit in one used frame, right-hand palm coordinates.
pub(crate) fn digit_columns(set: &MarkerSet, d: Digit) -> (Option<usize>, Vec<usize>) {
    let tip = set.tip_of(d);
    let links = set
        .markers_of(d)
        .into_iter()
        .filter(|&i| matches!(set.markers[i].attach, Attachment::Link { .. }))
        .collect();
    (tip, links)
}
