//! Beyond the paper: the palm frame placed functionally.
//!
//! A real recording gives no anatomical frame. With three or more rigid palm markers and
//! markers on the fingers' proximal phalanges, the palm markers' mean shape gives a
//! technical frame in every frame (Kabsch), each proximal-phalanx marker moves on a sphere
//! (a circle when the abduction does not change) about its MCP centre in that frame, and
//! the anatomical palm frame is the pose that puts the model's MCP centres `s1_i · m_i` on
//! the found centres (rotation, translation and one `s1` per finger, least squares).

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{Attachment, Digit, Digits, HandModel, MarkerSet, WristPose, fit_rigid};
use handpose_markers::MarkerSequence;
use handpose_tls::nalgebra::{DMatrix, DVector, Matrix3, SymmetricEigen, Vector3};

use crate::frames;

/// Fewest frames for the mean shape and for a centre fit.
pub const MIN_PLACEMENT_FRAMES: usize = 10;
/// Smallest spread (principal standard deviation) of a phalanx marker's positions in the
/// technical frame for its centre to be fit, mm; also the out-of-plane spread above which a
/// sphere rather than a circle is fit.
pub const MIN_SPREAD_MM: f64 = 2.0;
/// Smallest arc the phalanx marker must sweep about the found centre, degrees.
pub const MIN_ARC_DEG: f64 = 20.0;
/// Largest RMS distance of the marker from the fitted sphere/circle, mm.
pub const MAX_CENTRE_RMS_MM: f64 = 3.0;

/// How a centre was fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CentreShape {
    /// The positions span three dimensions (the abduction changed): a sphere.
    Sphere,
    /// The positions lie in a plane (pure flexion): a circle in that plane, whose centre is
    /// the MCP centre because the marker sits in the flexion plane.
    Circle,
}

/// A finger's MCP centre found as the fixed point of its proximal-phalanx marker.
#[derive(Debug, Clone, PartialEq)]
pub struct CentreFit {
    /// The finger.
    pub digit: Digit,
    /// The phalanx marker.
    pub marker: String,
    /// The centre in the placed palm frame (right-hand coordinates), mm.
    pub centre_mm: DVec3,
    /// Distance of the marker from the centre, mm.
    pub radius_mm: f64,
    /// RMS distance of the positions from the fitted sphere/circle, mm.
    pub rms_mm: f64,
    /// Arc swept about the centre, degrees.
    pub arc_deg: f64,
    /// Frames used.
    pub frames: usize,
    /// Sphere or circle.
    pub shape: CentreShape,
}

/// The beyond-paper placement of the palm frame (see the module docs of the crate).
#[derive(Debug, Clone, PartialEq)]
pub struct PalmPlacement {
    /// The palm markers that defined the technical frame.
    pub palm_markers: Vec<String>,
    /// RMS of the palm markers about their mean shape over the frames, mm.
    pub shape_rms_mm: f64,
    /// Frames in which the whole palm shape was visible.
    pub shape_frames: usize,
    /// The found MCP centres.
    pub centres: Vec<CentreFit>,
    /// Fingers whose centre was not fit, with the reason.
    pub rejected: Vec<(Digit, String)>,
    /// The common `s1` of the fingers whose centre was found (the similarity's scale); it
    /// seeds their scale search.
    pub s1: Digits<Option<f64>>,
    /// RMS distance between the model's MCP centres and the found ones after placement, mm.
    pub placement_rms_mm: f64,
    /// The re-placed palm marker positions in the palm frame, mm, by name.
    pub palm_positions_mm: Vec<(String, DVec3)>,
}

pub(crate) struct Placed {
    pub(crate) markerset: MarkerSet,
    pub(crate) along_mm: Vec<(usize, f64)>,
    pub(crate) placement: PalmPlacement,
}

/// Least-squares solution of `A x = b` by SVD (`None` when it is not finite).
fn lsq(a: DMatrix<f64>, b: DVector<f64>) -> Option<DVector<f64>> {
    let svd = a.svd(true, true);
    let x = svd.solve(&b, 1e-12).ok()?;
    x.iter().all(|v| v.is_finite()).then_some(x)
}

fn na(v: DVec3) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}
fn gl(v: &Vector3<f64>) -> DVec3 {
    DVec3::new(v[0], v[1], v[2])
}

/// Smallest eigenvalue over the trace of `Σ ν ν^T` for the flexion-plane normals
/// `ν_k = (q_k − c) × (t_k − c)`: zero when all the planes through `c`, the phalanx marker
/// and the tip marker share one direction (the abduction axis).
fn plane_spread(c: DVec3, pairs: &[(DVec3, DVec3)]) -> f64 {
    let mut m = Matrix3::<f64>::zeros();
    for (q, t) in pairs {
        let v = na((*q - c).cross(*t - c));
        m += v * v.transpose();
    }
    let tr = m.trace();
    if tr.is_nan() || tr <= 0.0 {
        return f64::INFINITY;
    }
    let e = SymmetricEigen::new(m).eigenvalues;
    e.min() / tr
}

/// Fits the fixed point of the phalanx marker's positions `q` (technical frame). `pairs`
/// holds (phalanx marker, tip marker) of the frames where both were seen: when the positions
/// lie in a plane (a circle, which is a plane section of the marker's sphere), the MCP
/// centre lies on the circle's axis, at the point from which the flexion planes through
/// both markers share the abduction axis. `Err(reason)` when rejected.
pub(crate) fn fit_centre(
    q: &[DVec3],
    pairs: &[(DVec3, DVec3)],
) -> Result<(DVec3, f64, f64, f64, CentreShape), String> {
    let m = q.len();
    if m < MIN_PLACEMENT_FRAMES {
        return Err(format!(
            "only {m} frame(s) with the marker and the palm shape (need {MIN_PLACEMENT_FRAMES})"
        ));
    }
    let mean = q.iter().copied().sum::<DVec3>() / m as f64;
    let mut cov = Matrix3::<f64>::zeros();
    for p in q {
        let d = na(*p - mean);
        cov += d * d.transpose();
    }
    cov /= m as f64;
    let eig = SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let sd: Vec<f64> = order
        .iter()
        .map(|&i| eig.eigenvalues[i].max(0.0).sqrt())
        .collect();
    if sd[0].is_nan() || sd[0] < MIN_SPREAD_MM {
        return Err(format!(
            "moves too little about the palm: spread {:.2} mm (need {MIN_SPREAD_MM} mm)",
            sd[0]
        ));
    }
    let e: Vec<DVec3> = order
        .iter()
        .map(|&i| gl(&eig.eigenvectors.column(i).into_owned()))
        .collect();
    // An arc (flexion with little abduction) leaves a sphere's centre undetermined along
    // the arc's axis: the circle is used unless the sphere fits markedly better (a patch of
    // the sphere, when the abduction changed independently of the flexion).
    let circle = {
        // Circle in the plane of the two main directions.
        let mut a = DMatrix::<f64>::zeros(m, 3);
        let mut b = DVector::<f64>::zeros(m);
        for (k, p) in q.iter().enumerate() {
            let d = *p - mean;
            let (x, y) = (d.dot(e[0]), d.dot(e[1]));
            a[(k, 0)] = 2.0 * x;
            a[(k, 1)] = 2.0 * y;
            a[(k, 2)] = 1.0;
            b[k] = x * x + y * y;
        }
        let x = lsq(a, b).ok_or("circle fit failed")?;
        let c0 = mean + e[0] * x[0] + e[1] * x[1];
        let mut c = c0;
        if pairs.len() >= MIN_PLACEMENT_FRAMES {
            // Along the axis: coarse grid, then golden-section refinement.
            let f = |h: f64| plane_spread(c0 + e[2] * h, pairs);
            let (mut best_h, mut best) = (0.0, f(0.0));
            let step = 0.25;
            for i in -60..=60 {
                let h = i as f64 * step;
                let v = f(h);
                if v < best {
                    best = v;
                    best_h = h;
                }
            }
            let (mut a, mut b) = (best_h - step, best_h + step);
            let g = 0.5 * (5f64.sqrt() - 1.0);
            for _ in 0..40 {
                let (x1, x2) = (b - g * (b - a), a + g * (b - a));
                if f(x1) < f(x2) {
                    b = x2;
                } else {
                    a = x1;
                }
            }
            c = c0 + e[2] * (0.5 * (a + b));
        }
        (c, CentreShape::Circle)
    };
    let sphere = {
        let mut a = DMatrix::<f64>::zeros(m, 4);
        let mut b = DVector::<f64>::zeros(m);
        for (k, p) in q.iter().enumerate() {
            let d = *p - mean;
            a[(k, 0)] = 2.0 * d.x;
            a[(k, 1)] = 2.0 * d.y;
            a[(k, 2)] = 2.0 * d.z;
            a[(k, 3)] = 1.0;
            b[k] = d.length_squared();
        }
        let x = lsq(a, b).ok_or("sphere fit failed")?;
        (mean + DVec3::new(x[0], x[1], x[2]), CentreShape::Sphere)
    };
    let spread = |c: DVec3| {
        let r = q.iter().map(|p| (*p - c).length()).sum::<f64>() / m as f64;
        q.iter()
            .map(|p| ((*p - c).length() - r).powi(2))
            .sum::<f64>()
    };
    let (centre, shape) = if spread(sphere.0) < 0.25 * spread(circle.0) {
        sphere
    } else {
        circle
    };
    let radius = q.iter().map(|p| (*p - centre).length()).sum::<f64>() / m as f64;
    let rms = (q
        .iter()
        .map(|p| ((*p - centre).length() - radius).powi(2))
        .sum::<f64>()
        / m as f64)
        .sqrt();
    let dir = q
        .iter()
        .map(|p| (*p - centre).normalize_or_zero())
        .sum::<DVec3>()
        .normalize_or_zero();
    let arc = 2.0
        * q.iter()
            .map(|p| {
                (*p - centre)
                    .normalize_or_zero()
                    .dot(dir)
                    .clamp(-1.0, 1.0)
                    .acos()
            })
            .fold(0.0, f64::max)
            .to_degrees();
    if !(centre.is_finite() && radius.is_finite()) {
        return Err("the centre fit is not finite".into());
    }
    if rms > MAX_CENTRE_RMS_MM {
        return Err(format!(
            "does not move about a fixed point: RMS {rms:.2} mm from the fitted {} (limit {MAX_CENTRE_RMS_MM} mm)",
            if shape == CentreShape::Circle {
                "circle"
            } else {
                "sphere"
            }
        ));
    }
    if arc < MIN_ARC_DEG {
        return Err(format!(
            "sweeps only {arc:.1}° about the found centre (need {MIN_ARC_DEG}°)"
        ));
    }
    Ok((centre, radius, rms, arc, shape))
}

/// The similarity `(R, t, σ)` minimising `Σ |t + R σ m_i − c_i|²` (Umeyama). Returns the
/// pose (model → technical frame), `σ` per point and the RMS. (A separate `s1` per finger
/// with the pose is too poorly conditioned: the MCP rays from the wrist spread by only about
/// 40°, so the wrist position along them trades against the scales.)
pub(crate) fn place_centres(
    model: &[DVec3],
    centres: &[DVec3],
) -> Option<(WristPose, Vec<f64>, f64)> {
    let n = model.len();
    if n < 3 || centres.len() != n {
        return None;
    }
    let mm = model.iter().copied().sum::<DVec3>() / n as f64;
    let cm = centres.iter().copied().sum::<DVec3>() / n as f64;
    let sm: f64 = model.iter().map(|p| (*p - mm).length_squared()).sum();
    let sc: f64 = centres.iter().map(|p| (*p - cm).length_squared()).sum();
    if !(sm > 0.0 && sc > 0.0) {
        return None;
    }
    let sigma0 = (sc / sm).sqrt();
    let scaled: Vec<DVec3> = model.iter().map(|p| *p * sigma0).collect();
    let fit = fit_rigid(&scaled, centres, None).ok()?;
    let rot = fit.pose.rotation;
    let sigma: f64 = model
        .iter()
        .zip(centres)
        .map(|(m, c)| (*c - cm).dot(rot * (*m - mm)))
        .sum::<f64>()
        / sm;
    let t = cm - rot * (mm * sigma);
    let s = vec![sigma; n];
    let resid = |rot: handpose_kinematics::glam::DQuat, t: DVec3, s: &[f64]| -> f64 {
        model
            .iter()
            .zip(centres)
            .zip(s)
            .map(|((m, c), si)| (t + rot * (*m * *si) - *c).length_squared())
            .sum::<f64>()
    };
    let rms = (resid(rot, t, &s) / n as f64).sqrt();
    Some((
        WristPose {
            translation: t,
            rotation: rot,
        },
        s,
        rms,
    ))
}

/// Places the palm frame when the set allows it (three or more recorded palm markers and at
/// least three fingers whose proximal-phalanx marker gives a centre). `None` otherwise.
pub(crate) fn place(
    seq: &MarkerSequence,
    columns: &[Option<usize>],
    set: &MarkerSet,
    model: &HandModel,
) -> Option<Placed> {
    let side = model.side;
    let palm: Vec<usize> = set
        .palm_markers()
        .into_iter()
        .filter(|&i| columns[i].is_some())
        .collect();
    if palm.len() < 3 {
        return None;
    }
    let fingers: Vec<(Digit, usize)> = [Digit::Index, Digit::Middle, Digit::Ring, Digit::Little]
        .into_iter()
        .filter_map(|d| {
            set.markers
                .iter()
                .enumerate()
                .find(|(i, m)| {
                    columns[*i].is_some()
                        && matches!(m.attach, Attachment::Link { digit, link: 0, .. } if digit == d)
                })
                .map(|(i, _)| (d, i))
        })
        .collect();
    if fingers.len() < 3 {
        return None;
    }
    // Mean shape of the palm markers (generalised Procrustes over the complete frames).
    let n = seq.frame_count();
    let full: Vec<Vec<DVec3>> = (0..n)
        .filter_map(|k| {
            palm.iter()
                .map(|&i| frames::sample(seq, k, columns[i]))
                .collect::<Option<Vec<_>>>()
        })
        .collect();
    if full.len() < MIN_PLACEMENT_FRAMES {
        return None;
    }
    let centroid = |p: &[DVec3]| p.iter().copied().sum::<DVec3>() / p.len() as f64;
    let c0 = centroid(&full[0]);
    let mut shape: Vec<DVec3> = full[0].iter().map(|p| *p - c0).collect();
    let mut shape_rms = 0.0;
    for _ in 0..4 {
        let mut sum = vec![DVec3::ZERO; palm.len()];
        let mut ss = 0.0;
        let mut used = 0usize;
        for f in &full {
            let Ok(fit) = fit_rigid(&shape, f, None) else {
                continue;
            };
            used += 1;
            ss += fit.rms_mm * fit.rms_mm;
            for (j, p) in f.iter().enumerate() {
                sum[j] += fit.pose.to_palm(*p);
            }
        }
        if used == 0 {
            return None;
        }
        let mean: Vec<DVec3> = sum.iter().map(|p| *p / used as f64).collect();
        let c = centroid(&mean);
        shape = mean.iter().map(|p| *p - c).collect();
        shape_rms = (ss / used as f64).sqrt();
    }
    // Technical frame per frame.
    let mut tech: Vec<Option<WristPose>> = Vec::with_capacity(n);
    let (mut mp, mut wp) = (Vec::new(), Vec::new());
    for k in 0..n {
        mp.clear();
        wp.clear();
        for (j, &i) in palm.iter().enumerate() {
            if let Some(w) = frames::sample(seq, k, columns[i]) {
                mp.push(shape[j]);
                wp.push(w);
            }
        }
        tech.push(if mp.len() >= 3 {
            fit_rigid(&mp, &wp, None).ok().map(|f| f.pose)
        } else {
            None
        });
    }
    // Centres.
    let mut found = Vec::new();
    let mut rejected = Vec::new();
    for &(d, i) in &fingers {
        let q: Vec<DVec3> = (0..n)
            .filter_map(|k| {
                let t = tech[k]?;
                frames::sample(seq, k, columns[i]).map(|w| t.to_palm(w))
            })
            .collect();
        let tip = set.tip_of(d).and_then(|t| columns[t]);
        let pairs: Vec<(DVec3, DVec3)> = (0..n)
            .filter_map(|k| {
                let t = tech[k]?;
                let p = frames::sample(seq, k, columns[i])?;
                let w = frames::sample(seq, k, tip)?;
                Some((t.to_palm(p), t.to_palm(w)))
            })
            .collect();
        match fit_centre(&q, &pairs) {
            Ok(c) => found.push((d, i, c, q.len())),
            Err(why) => rejected.push((d, format!("{}: {why}", set.markers[i].name))),
        }
    }
    if found.len() < 3 {
        return None;
    }
    let m: Vec<DVec3> = found
        .iter()
        .map(|(d, ..)| {
            let g = model.digits.get(*d);
            side.mirror(DVec3::new(g.base_mm.0, g.base_mm.1, g.base_mm.2))
        })
        .collect();
    let c: Vec<DVec3> = found.iter().map(|(_, _, c, _)| c.0).collect();
    let (pose, s, rms) = place_centres(&m, &c)?;
    let range = handpose_kinematics::model::SCALE_RANGE;
    if s.iter()
        .any(|v| !(v.is_finite() && *v > range.0 && *v < range.1))
    {
        return None;
    }
    // Re-place the palm markers and the link markers.
    let mut markerset = set.clone();
    let mut palm_positions = Vec::new();
    for (j, &i) in palm.iter().enumerate() {
        let p = side.mirror(pose.to_palm(shape[j]));
        if let Attachment::Palm { position_mm } = &mut markerset.markers[i].attach {
            *position_mm = (p.x, p.y, p.z);
        }
        palm_positions.push((set.markers[i].name.clone(), p));
    }
    let mut along_mm = Vec::new();
    let mut s1 = Digits::default();
    let mut centres = Vec::new();
    for (k, (d, i, (centre, radius, crms, arc, shape), frames)) in found.into_iter().enumerate() {
        *s1.get_mut(d) = Some(s[k]);
        if let Attachment::Link { dorsal_mm, .. } = set.markers[i].attach {
            along_mm.push((i, (radius * radius - dorsal_mm * dorsal_mm).max(0.0).sqrt()));
        }
        centres.push(CentreFit {
            digit: d,
            marker: set.markers[i].name.clone(),
            centre_mm: side.mirror(pose.to_palm(centre)),
            radius_mm: radius,
            rms_mm: crms,
            arc_deg: arc,
            frames,
            shape,
        });
    }
    Some(Placed {
        markerset,
        along_mm,
        placement: PalmPlacement {
            palm_markers: palm.iter().map(|&i| set.markers[i].name.clone()).collect(),
            shape_rms_mm: shape_rms,
            shape_frames: full.len(),
            centres,
            rejected,
            s1,
            placement_rms_mm: rms,
            palm_positions_mm: palm_positions,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use handpose_kinematics::glam::DQuat;

    #[test]
    fn circle_and_sphere_centres_are_found() {
        let c = DVec3::new(3.0, -40.0, 12.0);
        // A 90° arc of radius 28 (a circle), and a patch of a sphere.
        let arc: Vec<DVec3> = (0..40)
            .map(|i| {
                let a = (i as f64 / 39.0) * 90f64.to_radians();
                c + DVec3::new(0.0, 28.0 * a.cos(), -28.0 * a.sin())
            })
            .collect();
        let (got, r, rms, deg, shape) = fit_centre(&arc, &[]).unwrap();
        assert_eq!(shape, CentreShape::Circle);
        assert!((got - c).length() < 1e-9 && (r - 28.0).abs() < 1e-9 && rms < 1e-9);
        assert!((deg - 90.0).abs() < 1e-6, "{deg}");
        let patch: Vec<DVec3> = (0..100)
            .map(|i| {
                let (a, b) = ((i % 10) as f64 * 0.1, (i / 10) as f64 * 0.1);
                c + DVec3::new(a.sin() * b.cos(), a.cos() * b.cos(), b.sin()) * 30.0
            })
            .collect();
        let (got, r, ..) = fit_centre(&patch, &[]).unwrap();
        assert!((got - c).length() < 1e-6 && (r - 30.0).abs() < 1e-6);
        // Too little motion.
        let still = vec![c; 20];
        assert!(fit_centre(&still, &[]).unwrap_err().contains("too little"));
    }

    #[test]
    fn similarity_is_recovered() {
        let model = [
            DVec3::new(-20.0, 82.0, 0.0),
            DVec3::new(0.0, 84.0, 0.0),
            DVec3::new(19.0, 75.0, 0.0),
            DVec3::new(33.0, 61.0, 0.0),
        ];
        let rot = DQuat::from_euler(handpose_kinematics::glam::EulerRot::XYZ, 0.3, -0.2, 1.0);
        let t = DVec3::new(5.0, -7.0, 30.0);
        let c: Vec<DVec3> = model.iter().map(|m| t + rot * (*m * 1.1)).collect();
        let (pose, s, rms) = place_centres(&model, &c).unwrap();
        assert!(rms < 1e-9 && s.iter().all(|v| (v - 1.1).abs() < 1e-9));
        assert!(pose.rotation.angle_between(rot) < 1e-9 && (pose.translation - t).length() < 1e-9);
    }
}
