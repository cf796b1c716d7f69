//! What the page shows that the tables do not hold: events, postures, the fit error, the up
//! axis and the skeleton's bones.

use handpose_io::tables::{JointTable, MarkerEstimate, MarkerTable};
use handpose_kinematics::{DOF_NAMES, Digit, Hand, MarkerSet, Posture};

use crate::{Axis, EventKind, ViewError, ViewEvent};

/// The disappearances and reappearances of a marker table: a marker observed in frame
/// `k - 1` and not in `k` disappeared at `k`; one not observed in `k - 1` and observed in
/// `k` reappeared at `k` (the tracker's definition of its events).
pub fn marker_events(table: &MarkerTable) -> Vec<ViewEvent> {
    let mut out = Vec::new();
    for (k, w) in table.frames.windows(2).enumerate() {
        for (i, (a, b)) in w[0].iter().zip(&w[1]).enumerate() {
            let was = matches!(a, MarkerEstimate::Observed(_));
            let is = matches!(b, MarkerEstimate::Observed(_));
            let kind = match (was, is) {
                (true, false) => EventKind::Disappeared,
                (false, true) => EventKind::Reappeared,
                _ => continue,
            };
            out.push(ViewEvent {
                frame: k + 1,
                end: None,
                kind,
                marker: table.names.get(i).cloned(),
                note: None,
            });
        }
    }
    out
}

/// The postures of a joint table (columns found by name, degrees and mm).
pub fn postures(joints: &JointTable) -> Result<Vec<Posture>, ViewError> {
    let cols = DOF_NAMES
        .iter()
        .map(|n| {
            joints
                .names
                .iter()
                .position(|c| c == n)
                .ok_or_else(|| ViewError::MissingDof(n.to_string()))
        })
        .collect::<Result<Vec<usize>, _>>()?;
    Ok(joints
        .rows
        .iter()
        .map(|row| {
            let v: [f64; 27] =
                std::array::from_fn(|i| row.get(cols[i]).copied().unwrap_or(f64::NAN));
            Posture::from_dof_degrees(&v)
        })
        .collect())
}

/// The paper's fit error `e(j) = Σ d_i / Σ L_i` per frame, recomputed from the tables as the
/// tracker computes it: over the digits whose tip marker is observed, `d_i` the distance of
/// the model's tip marker from the observed one and `L_i` the digit's length (the sum of its
/// links); `None` in frames where no tip is observed. Markers are matched to the set by name.
pub fn fit_errors(
    hand: &Hand,
    set: &MarkerSet,
    postures: &[Posture],
    markers: &MarkerTable,
) -> Vec<Option<f64>> {
    let tips: Vec<(usize, usize, f64)> = Digit::ALL
        .iter()
        .filter_map(|&d| {
            let i = set.tip_of(d)?;
            let col = markers
                .names
                .iter()
                .position(|n| *n == set.markers[i].name)?;
            let length: f64 = hand.chain(d).links().iter().sum();
            Some((i, col, length))
        })
        .collect();
    postures
        .iter()
        .zip(&markers.frames)
        .map(|(p, row)| {
            let (mut num, mut den) = (0.0, 0.0);
            for &(i, col, length) in &tips {
                if let Some(MarkerEstimate::Observed(o)) = row.get(col) {
                    let m = hand.marker(p, &set.markers[i]);
                    num += (m - handpose_kinematics::glam::DVec3::from_array(*o)).length();
                    den += length;
                }
            }
            (den > 0.0).then(|| num / den)
        })
        .collect()
}

/// The up axis of the data: the axis along which the observed markers lie clearly highest
/// on average (a lab's origin is on the floor, the hand above it: more than 100 mm and more
/// than 1.5 times any other axis's mean); otherwise z, the convention of Qualisys, Vicon and
/// most C3D files.
pub fn guess_up(markers: &MarkerTable) -> Axis {
    let (mut sum, mut n) = ([0.0f64; 3], 0usize);
    for row in &markers.frames {
        for m in row {
            if let MarkerEstimate::Observed(p) = m
                && p.iter().all(|v| v.is_finite())
            {
                for a in 0..3 {
                    sum[a] += p[a];
                }
                n += 1;
            }
        }
    }
    if n == 0 {
        return Axis::Z;
    }
    let mean = sum.map(|s| s / n as f64);
    let best = (0..3)
        .max_by(|&a, &b| mean[a].total_cmp(&mean[b]))
        .unwrap_or(2);
    let second = (0..3)
        .filter(|&a| a != best)
        .map(|a| mean[a].abs())
        .fold(0.0, f64::max);
    if mean[best] > 100.0 && mean[best] > 1.5 * second {
        [Axis::X, Axis::Y, Axis::Z][best]
    } else {
        Axis::Z
    }
}

/// The bones of the skeleton as pairs of joint indices (see [`JOINTS_PER_FRAME`](crate::JOINTS_PER_FRAME)): wrist to
/// each digit's first joint, along each digit, and the knuckle line of the four fingers.
pub fn bones() -> Vec<[u8; 2]> {
    let j = |d: usize, k: usize| (1 + 4 * d + k) as u8;
    let mut b = Vec::new();
    for d in 0..5 {
        b.push([0, j(d, 0)]);
        for k in 0..3 {
            b.push([j(d, k), j(d, k + 1)]);
        }
    }
    for d in 1..4 {
        b.push([j(d, 0), j(d + 1, 0)]);
    }
    b
}
