//! Diagnostic (issue #10): where does a finger's link marker turn about? Calibrates a glove13
//! file, tracks it labeled (as `tests/real_angles.rs`), and fits the centre of the sphere
//! the finger's link marker (on the proximal phalanx) moves on in the palm frame, the centre
//! held at the model base joint's coordinate along the flexion axis (the direction the
//! markers do not determine). Prints the fitted centre's offset from the calibrated base
//! joint (mm, along the rest direction and the dorsal normal), the sphere's radius against
//! the model link marker's, and per 15° bin of the tracked base flexion the marker's mean
//! distance from both centres, the tracker's mean tip and link residuals (mm), and how far
//! the palm markers' pairwise distances are from their means over the frames (mm, the
//! largest pair: is the palm rigid there?). A centre that fits shows one distance in every
//! bin. With `FROM TO`, only those frames.
//!
//! ```text
//! cargo run --release -p handpose-calibration --example rotation_centre -- PATH DIGIT [FROM TO]
//! ```
use handpose_kinematics::glam::{DMat3, DVec3};
use handpose_kinematics::{Attachment, DigitAngles};

mod tracked;

/// One frame with the link marker seen: (the link marker in the palm frame, the tracked
/// base flexion in degrees, the tip residual when the tip is seen, the link residual, the
/// palm markers' pairwise distances when every one is seen).
type Row = (DVec3, f64, Option<f64>, f64, Option<Vec<f64>>);

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 3 && a.len() != 5 {
        return Err("usage: rotation_centre PATH DIGIT [FROM TO]".into());
    }
    let t = tracked::tracked(&a[1], &a[2])?;
    let (f0, f1): (usize, usize) = if a.len() == 5 {
        (a[3].parse()?, a[4].parse()?)
    } else {
        (0, t.est.len())
    };
    let (seq, ms, hand, est, d) = (&t.seq, &t.cal.markerset, &t.hand, &t.est, t.digit);
    let chain = hand.chain(d).clone();
    let [u0, w0, n0] = chain.frame();
    let base = chain.base();
    let palm_columns: Vec<usize> = ms
        .markers
        .iter()
        .filter(|m| matches!(m.attach, Attachment::Palm { .. }))
        .filter_map(|m| seq.marker_index(&m.name))
        .collect();
    let pairs: Vec<(usize, usize)> = (0..palm_columns.len())
        .flat_map(|i| (i + 1..palm_columns.len()).map(move |j| (i, j)))
        .collect();
    // Per frame, the palm markers' pairwise distances (None when one is missing).
    let palm_distances = |k: usize| -> Option<Vec<f64>> {
        pairs
            .iter()
            .map(|&(i, j)| {
                let (a, b) = (
                    seq.sample(k, palm_columns[i])?,
                    seq.sample(k, palm_columns[j])?,
                );
                Some((DVec3::from(a) - DVec3::from(b)).length())
            })
            .collect()
    };
    let mut rows: Vec<Row> = Vec::new();
    for (k, e) in est.iter().enumerate().take(f1).skip(f0) {
        let obs = |i: usize| {
            let c = seq.marker_index(&ms.markers[i].name)?;
            seq.sample(k, c)
                .map(|p| hand.world_to_palm(&e.posture.wrist, DVec3::from(p)))
        };
        let Some(link) = obs(t.link) else { continue };
        let g: DigitAngles = *e.posture.digit(d);
        let model_link = hand.marker_in_palm(&e.posture.digits, &ms.markers[t.link]);
        let tip_res = obs(t.tip).map(|p| (p - chain.tip_marker(&g)).length());
        rows.push((
            link,
            g.flex[0].to_degrees(),
            tip_res,
            (link - model_link).length(),
            palm_distances(k),
        ));
    }
    // |p - c|² = R²: with c = base + (p·w0 axial held) + x u0 + y n0, linear in (x, y, k).
    let q = |p: DVec3| p - base;
    let mut ata = DMat3::ZERO;
    let mut atb = DVec3::ZERO;
    for (p, ..) in &rows {
        let v = q(*p);
        let r = DVec3::new(2.0 * v.dot(u0), 2.0 * v.dot(n0), 1.0);
        ata += DMat3::from_cols(r * r.x, r * r.y, r * r.z);
        atb += r * v.length_squared();
    }
    if ata.determinant().abs() < 1e-9 {
        return Err("the link marker's positions do not determine a centre".into());
    }
    let sol = ata.inverse() * atb;
    let centre = base + u0 * sol[0] + n0 * sol[1];
    let radius = (sol[2] + sol[0] * sol[0] + sol[1] * sol[1]).sqrt();
    let rest = hand.marker_in_palm(
        &[DigitAngles::coupled(0.0, 0.0, 0.0, chain.coupling()); 5],
        &ms.markers[t.link],
    );
    println!(
        "{d:?}: {} frames; fitted centre {:+.1} mm along the rest direction, {:+.1} mm dorsal (axis {:.1}) of the base joint; radius {:.1} mm, the model link marker's {:.1} mm",
        rows.len(),
        sol[0],
        sol[1],
        (centre - base).dot(w0),
        radius,
        (rest - base).length()
    );
    let seen_palm: Vec<&Vec<f64>> = rows.iter().filter_map(|r| r.4.as_ref()).collect();
    let mean_palm: Vec<f64> = (0..pairs.len())
        .map(|p| seen_palm.iter().map(|v| v[p]).sum::<f64>() / seen_palm.len().max(1) as f64)
        .collect();
    println!(
        "bin | frames | distance from base / from fitted centre | tracker's tip / link residual | palm pairs off their means"
    );
    for lo in (-30..120).step_by(15) {
        let sel: Vec<_> = rows
            .iter()
            .filter(|r| r.1 >= lo as f64 && r.1 < lo as f64 + 15.0)
            .collect();
        if sel.len() < 5 {
            continue;
        }
        let m = sel.len() as f64;
        let tips: Vec<f64> = sel.iter().filter_map(|r| r.2).collect();
        let palms: Vec<&Vec<f64>> = sel.iter().filter_map(|r| r.4.as_ref()).collect();
        let palm_off = (0..pairs.len())
            .map(|p| {
                (palms.iter().map(|v| v[p]).sum::<f64>() / palms.len().max(1) as f64 - mean_palm[p])
                    .abs()
            })
            .fold(0.0, f64::max);
        println!(
            "{lo:4}..{:<4} | {:5} | {:.1} / {:.1} | {:.2} / {:.2} | {palm_off:.2}",
            lo + 15,
            sel.len(),
            sel.iter().map(|r| (r.0 - base).length()).sum::<f64>() / m,
            sel.iter().map(|r| (r.0 - centre).length()).sum::<f64>() / m,
            tips.iter().sum::<f64>() / tips.len().max(1) as f64,
            sel.iter().map(|r| r.3).sum::<f64>() / m,
        );
    }
    Ok(())
}
