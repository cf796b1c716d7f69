//! Whether a file's numbers are in the unit it was read in: the back-of-hand markers sit
//! rigidly on the palm, so their distances in the file must be close to the marker set's
//! (the calibrated placement, or the shipped one). A file in metres read as millimetres
//! (a hand 1000× too small) tracks without error but fits nothing; [`units_warning`] says so.

use handpose_kinematics::MarkerSet;
use handpose_kinematics::glam::DVec3;
use handpose_markers::MarkerSequence;

/// Frames [`units_warning`] reads at most (spread over the file).
const UNITS_FRAMES: usize = 500;

/// Palm-marker distances the set places closer than this (mm) are not compared.
const MIN_PLACED_MM: f64 = 5.0;

/// The range of the file's distances over the set's, median over pairs and frames, that
/// passes: hands vary, but not by a factor of two from their own calibrated placement.
const PLAUSIBLE_RATIO: std::ops::RangeInclusive<f64> = 0.5..=2.0;

/// The file's median distance between back-of-hand markers over the marker set's
/// placement of them (median over the pairs seen in up to 500 frames spread over the file),
/// `None` when no pair is placed 5 mm apart or more, or none is seen.
#[must_use]
pub fn palm_size_ratio(seq: &MarkerSequence, set: &MarkerSet) -> Option<f64> {
    let palm: Vec<(usize, DVec3)> = set
        .palm_markers()
        .into_iter()
        .filter_map(|i| {
            let column = seq.marker_index(&set.markers[i].name)?;
            Some((column, set.palm_position(i)?))
        })
        .collect();
    let pairs: Vec<(usize, usize, f64)> = palm
        .iter()
        .enumerate()
        .flat_map(|(a, &(ca, pa))| {
            palm[a + 1..]
                .iter()
                .map(move |&(cb, pb)| (ca, cb, pa.distance(pb)))
        })
        .filter(|&(_, _, placed)| placed >= MIN_PLACED_MM)
        .collect();
    if pairs.is_empty() || seq.frame_count() == 0 {
        return None;
    }
    let step = seq.frame_count().div_ceil(UNITS_FRAMES).max(1);
    let mut ratios: Vec<f64> = (0..seq.frame_count())
        .step_by(step)
        .flat_map(|k| {
            let frame = seq.frame(k);
            pairs.iter().filter_map(move |&(a, b, placed)| {
                let (pa, pb) = (DVec3::from_array(frame[a]?), DVec3::from_array(frame[b]?));
                Some(pa.distance(pb) / placed)
            })
        })
        .filter(|r| r.is_finite())
        .collect();
    if ratios.is_empty() {
        return None;
    }
    let mid = ratios.len() / 2;
    let (_, median, _) = ratios.select_nth_unstable_by(mid, f64::total_cmp);
    Some(*median)
}

/// A warning when the file's back-of-hand markers are less than half or more than twice as
/// far apart as `set` places them ([`palm_size_ratio`]): the numbers are likely in another
/// unit than the one they were read in. It names the factor and, when the factor is near
/// one between two of the units `--units` takes, the override that would fix it.
#[must_use]
pub fn units_warning(seq: &MarkerSequence, set: &MarkerSet) -> Option<String> {
    let ratio = palm_size_ratio(seq, set)?;
    if PLAUSIBLE_RATIO.contains(&ratio) {
        return None;
    }
    // A factor near one between mm and another unit `--units` takes: the override.
    let hint = [("m", 1000.0), ("cm", 10.0), ("in", 25.4)]
        .into_iter()
        .find_map(|(unit, f): (&str, f64)| {
            if (ratio * f).ln().abs() < 0.4 {
                Some(format!(
                    ": numbers in {unit} read as mm? Try --units {unit}"
                ))
            } else if (ratio / f).ln().abs() < 0.4 {
                Some(format!(": numbers in mm read as {unit}? Try --units mm"))
            } else {
                None
            }
        })
        .unwrap_or_default();
    Some(format!(
        "the back-of-hand markers are {} as far apart as marker set {} places them (median over the file){hint}; the fit means nothing until the units are right",
        times(ratio),
        set.name
    ))
}

/// `ratio` as "0.001×" or "1000×", three significant digits.
fn times(ratio: f64) -> String {
    let r: f64 = format!("{ratio:.2e}").parse().unwrap_or(ratio);
    format!("{r}×")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A glove13 sequence whose palm markers sit at the set's placement scaled by `scale`.
    fn scaled(scale: f64) -> (MarkerSequence, MarkerSet) {
        let set = MarkerSet::builtin("glove13").unwrap();
        let names: Vec<String> = set.markers.iter().map(|m| m.name.clone()).collect();
        let mut seq = MarkerSequence::new(names, 100.0).unwrap();
        for k in 0..20 {
            let frame: Vec<Option<[f64; 3]>> = (0..set.markers.len())
                .map(|i| {
                    set.palm_position(i).map(|p| {
                        let p = p * scale + handpose_kinematics::glam::DVec3::splat(k as f64);
                        p.to_array()
                    })
                })
                .collect();
            seq.push_frame(&frame).unwrap();
        }
        (seq, set)
    }

    #[test]
    fn a_hand_at_its_size_passes_and_one_in_metres_is_named() {
        let (seq, set) = scaled(1.0);
        assert!((palm_size_ratio(&seq, &set).unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(units_warning(&seq, &set), None);
        assert_eq!(units_warning(&scaled(1.6).0, &set), None);
        let w = units_warning(&scaled(0.001).0, &set).unwrap();
        assert!(w.contains("0.001×") && w.contains("--units m"), "{w}");
        let w = units_warning(&scaled(0.1).0, &set).unwrap();
        assert!(w.contains("--units cm"), "{w}");
        let w = units_warning(&scaled(1.0 / 25.4).0, &set).unwrap();
        assert!(w.contains("--units in"), "{w}");
        let w = units_warning(&scaled(1000.0).0, &set).unwrap();
        assert!(w.contains("1000×") && w.contains("--units mm"), "{w}");
        // A factor no unit explains is still said, without a hint.
        let w = units_warning(&scaled(4.0).0, &set).unwrap();
        assert!(w.contains("4×") && !w.contains("Try"), "{w}");
    }

    #[test]
    fn no_palm_markers_seen_says_nothing() {
        let set = MarkerSet::builtin("glove13").unwrap();
        let seq = MarkerSequence::new(vec!["index_tip".into()], 100.0).unwrap();
        assert_eq!(palm_size_ratio(&seq, &set), None);
    }
}
