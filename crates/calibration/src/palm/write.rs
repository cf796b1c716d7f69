//! The model written from the placement's fits: each digit's geometry and scales, and its
//! link marker's place.

use handpose_kinematics::{Attachment, Digit, DigitChain, DigitGeometry, HandModel, MarkerSet};

use crate::functional::{self, ChainFit, FitReport};

use super::place::Rejection;
use super::{GeometryFit, ZeroChoice};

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
    zeros: &[(Digit, ZeroChoice)],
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
        let Some((mut g, scales)) = functional::to_model(g0, &f) else {
            rejected.push(invalid());
            continue;
        };
        observed_lower_limits(&mut g, d, rep.observed_low);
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
            scales: scales.into(),
            phalanx_rel_se: spread,
            phalanges_from_prior: verdicts.iter().find(|v| v.0 == d).and_then(|v| v.1.clone()),
            zero: zeros.iter().find(|z| z.0 == d).map(|z| z.1.clone()),
        });
    }
    geometry.sort_by_key(|g| g.digit.index());
    (placed, along_mm, geometry)
}

/// Margin below the observed lower end of an angle at which the calibrated model's lower
/// limit is set, degrees.
const LIMIT_MARGIN_DEG: f64 = 3.0;

/// The calibrated lower limits of the thumb's CMC flexion and a finger's middle flexion:
/// the average hand's unless the fit observed the digit beyond them (see
/// [`functional::LOWER_SLACK_DEG`]).
fn observed_lower_limits(g: &mut DigitGeometry, d: Digit, observed_low: (f64, f64)) {
    let thumb = d.is_thumb();
    let slack = functional::LOWER_SLACK_DEG;
    let (observed, slack) = if thumb {
        (observed_low.0, slack.0)
    } else {
        (observed_low.1, slack.1)
    };
    let lim = functional::limit_mut(g, functional::relaxed_lower(thumb));
    let want = observed.to_degrees() - LIMIT_MARGIN_DEG;
    if want.is_finite() && want < lim.min {
        lim.min = want.max(lim.min - slack);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits(d: Digit, observed_low_deg: (f64, f64)) -> DigitGeometry {
        let mut g = *HandModel::average_right().digits.get(d);
        let low = (
            observed_low_deg.0.to_radians(),
            observed_low_deg.1.to_radians(),
        );
        observed_lower_limits(&mut g, d, low);
        g
    }

    #[test]
    fn a_finger_pip_limit_follows_the_observed_hyperextension_within_the_slack() {
        let avg = *HandModel::average_right().digits.get(Digit::Ring);
        // Observed within the average's range: unchanged.
        let g = limits(Digit::Ring, (-5.0, 4.0));
        assert_eq!(g.limits, avg.limits);
        // Observed 8° hyperextended: the limit 3° beyond it.
        let g = limits(Digit::Ring, (-5.0, -8.0));
        assert!((g.limits.mid_flex_deg.min - (-11.0)).abs() < 1e-9);
        assert_eq!(g.limits.base_flex_deg, avg.limits.base_flex_deg);
        // Far beyond: at most the slack below the average's.
        let g = limits(Digit::Ring, (-5.0, -60.0));
        let floor = avg.limits.mid_flex_deg.min - functional::LOWER_SLACK_DEG.1;
        assert!((g.limits.mid_flex_deg.min - floor).abs() < 1e-9);
    }

    #[test]
    fn the_thumb_cmc_limit_moves_only_within_its_slack() {
        let avg = *HandModel::average_right().digits.get(Digit::Thumb);
        let g = limits(Digit::Thumb, (-70.0, -30.0));
        let floor = avg.limits.base_flex_deg.min - functional::LOWER_SLACK_DEG.0;
        assert!(g.limits.base_flex_deg.min >= floor - 1e-9);
        assert_eq!(g.limits.mid_flex_deg, avg.limits.mid_flex_deg);
    }
}
