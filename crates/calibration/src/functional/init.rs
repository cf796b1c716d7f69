//! A finger's initial geometry from its flexion plane, MCP centre and most extended frames.

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{Digit, DigitChain, DigitGeometry};

use super::{ChainFit, DigitObs, pca};

/// A finger's initial geometry from the functional fits: the flexion plane (principal plane
/// of the tip and link marker paths), the MCP centre (circle of the link marker in that
/// plane), the rest direction (the most extended frame's link direction) and the dorsal
/// normal (away from the flexion), lengths from the average chain scaled to the tip's reach.
pub(crate) fn init_finger(
    template: &DigitGeometry,
    digit: Digit,
    centre: DVec3,
    obs: &DigitObs,
    marker: (usize, f64, f64),
) -> Option<ChainFit> {
    let pairs: Vec<(DVec3, DVec3)> = obs
        .tip
        .iter()
        .zip(&obs.link)
        .filter_map(|(t, l)| Some(((*t)?, (*l)?)))
        .collect();
    if pairs.len() < 10 {
        return None;
    }
    let all: Vec<DVec3> = pairs.iter().flat_map(|(t, l)| [*t, *l]).collect();
    let (mean, _, axes) = pca(&all);
    let w = axes[2];
    // The centre projected into the flexion plane.
    let c = centre - w * (centre - mean).dot(w);
    let flat = |v: DVec3| v - w * v.dot(w);
    // The tip lies palmar of the link marker's ray from the centre (the middle joints flex
    // toward the palm and the marker sits dorsally on its link): that fixes the sense of
    // flexion about the plane normal, `−n(a) = σ w × a`.
    let sense: f64 = pairs
        .iter()
        .map(|(t, l)| {
            let a = flat(*l - c).normalize_or_zero();
            flat(*t - c).dot(w.cross(a)).signum()
        })
        .sum();
    let axis = w * if sense >= 0.0 { 1.0 } else { -1.0 };
    let dorsal_of = |a: DVec3| -axis.cross(a);
    let a_ref = pairs
        .iter()
        .map(|(_, l)| flat(*l - c).normalize_or_zero())
        .sum::<DVec3>()
        .normalize_or_zero();
    if a_ref == DVec3::ZERO {
        return None;
    }
    // Flexion angle of the link marker about `axis`; the extended end has the smallest.
    let phi = |l: DVec3| {
        let v = flat(l - c);
        a_ref.cross(v).dot(axis).atan2(a_ref.dot(v))
    };
    let mut by_flexion: Vec<usize> = (0..pairs.len()).collect();
    by_flexion.sort_by(|&x, &y| phi(pairs[x].1).total_cmp(&phi(pairs[y].1)));
    let k = (pairs.len() / 50).max(1);
    let avg = |idx: &[usize], f: &dyn Fn(usize) -> DVec3| {
        idx.iter().map(|&i| f(i)).sum::<DVec3>() / idx.len() as f64
    };
    let ext_tip = avg(&by_flexion[..k], &|i| pairs[i].0);
    let ext_link = avg(&by_flexion[..k], &|i| pairs[i].1);
    let a = flat(ext_link - c).normalize_or_zero();
    let n_a = dorsal_of(a).normalize_or_zero();
    if a == DVec3::ZERO || n_a == DVec3::ZERO {
        return None;
    }
    let radius = (ext_link - c).length();
    let (link, fraction, dorsal0) = marker;
    let dorsal = dorsal0.min(0.8 * radius);
    let along = (radius * radius - dorsal * dorsal).max(1.0).sqrt();
    // The link direction: the marker direction turned palmar by the marker's dorsal angle.
    let beta = dorsal.atan2(along);
    let u0 = (a * beta.cos() - n_a * beta.sin()).normalize();
    let n = (n_a * beta.cos() + a * beta.sin()).normalize();
    // Lengths: the average chain scaled to the extended tip's reach.
    let chain = DigitChain::new(digit, template, 1.0, 1.0).ok()?;
    let reach = chain.tip_distance(chain.rest().flex[1]);
    let s = ((ext_tip - c).length() / reach).clamp(0.5, 2.0);
    let l = template.links_mm;
    let links = [l.0 * s, l.1 * s, l.2 * s];
    Some(ChainFit {
        base: c,
        u0,
        n,
        links,
        tip: (
            template.tip_marker.along_fraction * links[2],
            template.tip_marker.dorsal_mm,
        ),
        // The marker set's placement of the link marker on its link: the data pin the
        // marker's distance from the base joint only weakly (see `prior_sd`).
        marker: (link, fraction * links[link.min(2)], dorsal),
    })
}
