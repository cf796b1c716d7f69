//! The model written from the placement's fits: each digit's geometry and scales, and its
//! link marker's place.

use handpose_kinematics::{Attachment, Digit, DigitChain, HandModel, MarkerSet};

use crate::functional::{self, ChainFit, FitReport};

use super::GeometryFit;
use super::place::Rejection;

/// The functional model: per digit its fitted geometry (in the palm frame), with scales
/// relative to `model`; the link markers' offsets written into `markerset`. A digit whose
/// geometry the model refuses is added to `rejected`. Returns the model, the link markers'
/// places along their links (mm) and the geometry per digit (in digit order).
#[allow(clippy::type_complexity)]
pub(super) fn write_model(
    model: &HandModel,
    markerset: &mut MarkerSet,
    fits: Vec<(Digit, usize, ChainFit, FitReport, f64)>,
    verdicts: &[(Digit, Option<String>)],
    rejected: &mut Vec<Rejection>,
) -> (HandModel, Vec<(usize, f64)>, Vec<GeometryFit>) {
    let mut placed = model.clone();
    let mut along_mm = Vec::new();
    let mut geometry = Vec::new();
    for (d, i, f, rep, spread) in fits {
        let g0 = model.digits.get(d);
        let invalid = || {
            (
                d,
                format!(
                    "{}: the fitted geometry is invalid",
                    markerset.markers[i].name
                ),
            )
        };
        let Some((g, scales)) = functional::to_model(g0, &f) else {
            rejected.push(invalid());
            continue;
        };
        let mut trial = placed.clone();
        *trial.digits.get_mut(d) = g;
        *trial.scales.get_mut(d) = scales;
        if trial.validate().is_err()
            || DigitChain::new(d, &g, scales.0, scales.1)
                .and_then(|c| c.check_monotone())
                .is_err()
        {
            rejected.push(invalid());
            continue;
        }
        placed = trial;
        let (link, along, dorsal) = f.marker;
        if let Attachment::Link {
            along_fraction,
            dorsal_mm,
            link: l,
            ..
        } = &mut markerset.markers[i].attach
        {
            *l = link;
            *along_fraction = along / f.links[link];
            *dorsal_mm = dorsal;
        }
        along_mm.push((i, along));
        geometry.push(GeometryFit {
            digit: d,
            base_mm: f.base,
            rest_direction: f.u0,
            dorsal_normal: f.n,
            links_mm: f.links,
            tip_offset_mm: f.tip,
            link_marker_offset_mm: (f.marker.1, f.marker.2),
            link_mean_mm: rep.link_mean_mm,
            tip_mean_mm: rep.tip_mean_mm,
            frames: rep.frames,
            scales,
            phalanx_rel_se: spread,
            phalanges_from_prior: verdicts.iter().find(|v| v.0 == d).and_then(|v| v.1.clone()),
        });
    }
    geometry.sort_by_key(|g| g.digit.index());
    (placed, along_mm, geometry)
}
