//! Marker trajectories, the data every other handpose crate exchanges.
//!
//! A [`MarkerSequence`] holds the named 3-D samples of a recording at a fixed
//! rate, always in millimetres, with missing samples explicit (`None`). It is
//! what `handpose-io` reads from C3D, TSV, TRC and CSV files, what
//! `handpose-synth` makes, and what calibration and tracking consume. It knows
//! nothing of files, hand models or threads.
//!
//! Every present sample is either *measured* (seen by the capture system) or
//! *computed* (gap-filled, interpolated or predicted): [`MarkerSequence::set_sample`]
//! and [`MarkerSequence::push_frame_flagged`] store the flag,
//! [`MarkerSequence::is_computed`] reads it, and slicing, decimating, selecting
//! and renaming keep it. A sequence in which nothing was computed stores no
//! flags at all (the mask is allocated on the first computed sample).
//!
//! # Example
//!
//! ```
//! use handpose_markers::MarkerSequence;
//!
//! let mut seq = MarkerSequence::new(vec!["tip".into(), "base".into()], 100.0)?;
//! seq.push_frame(&[Some([0.0, 1.0, 2.0]), None])?;
//! seq.push_frame(&[Some([0.5, 1.0, 2.0]), Some([3.0, 3.0, 3.0])])?;
//! assert_eq!(seq.frame_count(), 2);
//! assert_eq!(seq.sample(1, 0), Some([0.5, 1.0, 2.0]));
//! assert_eq!(seq.gap_stats(1).missing_frames, 1);
//! assert_eq!(seq.time_s(1), 0.01);
//! # Ok::<(), handpose_markers::SequenceError>(())
//! ```

mod error;
mod gaps;
mod sequence;
mod unit;

pub use error::SequenceError;
pub use gaps::GapStats;
pub use sequence::{MarkerSequence, NAMES_IN_SUMMARY, summarize_names};
pub use unit::LengthUnit;

/// One 3-D sample in millimetres; `None` when the marker was not seen.
pub type Sample = Option<[f64; 3]>;

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn seq3() -> MarkerSequence {
        let mut s = MarkerSequence::new(vec!["a".into(), "b".into()], 10.0).unwrap();
        s.push_frame(&[Some([0.0; 3]), None]).unwrap();
        s.push_frame(&[None, None]).unwrap();
        s.push_frame(&[Some([1.0; 3]), Some([2.0; 3])]).unwrap();
        s.push_frame(&[None, Some([2.0; 3])]).unwrap();
        s
    }

    #[test]
    fn gaps_are_maximal_runs() {
        let s = seq3();
        assert_eq!(s.gap_intervals(0), vec![1..2, 3..4]);
        assert_eq!(s.gap_intervals(1), vec![0..2]);
        assert_eq!(
            s.gap_stats(0),
            GapStats {
                missing_frames: 2,
                gaps: 2,
                longest_gap: 1
            }
        );
        assert_eq!(s.gap_stats(1).longest_gap, 2);
    }

    #[test]
    fn rejects_bad_input_with_where() {
        assert!(matches!(
            MarkerSequence::new(vec![], f64::NAN),
            Err(SequenceError::BadRate(_))
        ));
        assert!(matches!(
            MarkerSequence::new(vec!["a".into(), "a".into()], 1.0),
            Err(SequenceError::DuplicateName(_))
        ));
        let mut s = MarkerSequence::new(vec!["a".into()], 1.0).unwrap();
        assert!(matches!(
            s.push_frame(&[Some([0.0, f64::INFINITY, 0.0])]),
            Err(SequenceError::NonFinite { frame: 0, .. })
        ));
        assert!(matches!(
            s.push_frame(&[None, None]),
            Err(SequenceError::FrameWidth {
                expected: 1,
                got: 2,
                ..
            })
        ));
        assert_eq!(s.frame_count(), 0);
    }

    #[test]
    fn slice_decimate_select() {
        let s = seq3();
        let d = s.decimate(2).unwrap();
        assert_eq!(d.frame_count(), 2);
        assert_eq!(d.rate_hz(), 5.0);
        assert_eq!(d.sample(1, 1), Some([2.0; 3]));
        let sl = s.slice(1..3).unwrap();
        assert_eq!(sl.first_frame_in_file(), 1);
        assert_eq!(sl.frame_count(), 2);
        assert!(s.slice(2..9).is_err());
        let b = s.select(&["b"]).unwrap();
        assert_eq!(b.marker_count(), 1);
        assert_eq!(b.sample(2, 0), Some([2.0; 3]));
        assert!(s.select(&["zz"]).is_err());
        assert!(s.decimate(0).is_err());
    }

    #[test]
    fn computed_flags_survive_reshaping() {
        let mut s = seq3();
        assert_eq!(s.computed_mask(), None);
        assert!(!s.any_computed());
        // Fill the gap of "a" at frame 1 and of "b" at frame 0.
        s.set_sample(1, 0, Some([0.5; 3]), true).unwrap();
        s.set_sample(0, 1, Some([2.0; 3]), true).unwrap();
        assert!(s.is_computed(1, 0) && s.is_computed(0, 1));
        assert!(!s.is_computed(0, 0) && !s.is_computed(3, 1) && !s.is_computed(9, 9));
        assert_eq!((s.computed_count(0), s.computed_count(1)), (1, 1));
        // A frame pushed later is measured.
        s.push_frame(&[Some([3.0; 3]), Some([3.0; 3])]).unwrap();
        assert!(!s.is_computed(4, 0));
        let sl = s.slice(1..3).unwrap();
        assert!(sl.is_computed(0, 0) && !sl.is_computed(1, 0));
        assert_eq!(sl.computed_count(1), 0);
        let d = s.decimate(2).unwrap();
        assert_eq!((d.computed_count(0), d.computed_count(1)), (0, 1));
        assert!(d.is_computed(0, 1));
        let b = s.select(&["b", "a"]).unwrap();
        assert!(b.is_computed(0, 0) && b.is_computed(1, 1));
        let r = s.with_names(vec!["x".into(), "y".into()]).unwrap();
        assert!(r.is_computed(1, 0));
        // Overwriting with a measured sample or a gap clears the flag.
        s.set_sample(1, 0, Some([0.5; 3]), false).unwrap();
        s.set_sample(0, 1, None, true).unwrap();
        assert!(!s.any_computed());
        assert_eq!(s.computed_count(1), 0);
        // Equal to a sequence that never had a mask.
        let mut t = seq3();
        t.set_sample(1, 0, Some([0.5; 3]), false).unwrap();
        t.push_frame(&[Some([3.0; 3]), Some([3.0; 3])]).unwrap();
        assert_eq!(s, t);
    }

    #[test]
    fn set_sample_checks_like_push_frame() {
        let mut s = seq3();
        let before = s.clone();
        assert!(matches!(
            s.set_sample(4, 0, Some([0.0; 3]), true),
            Err(SequenceError::BadIndex { frame: 4, .. })
        ));
        assert!(matches!(
            s.set_sample(0, 2, None, false),
            Err(SequenceError::BadIndex { marker: 2, .. })
        ));
        assert!(matches!(
            s.set_sample(0, 0, Some([f64::NAN, 0.0, 0.0]), true),
            Err(SequenceError::NonFinite { frame: 0, .. })
        ));
        assert_eq!(s, before);
        assert_eq!(s.computed_mask(), None);
        assert!(matches!(
            s.push_frame_flagged(&[None, None], &[true]),
            Err(SequenceError::FlagCount { .. })
        ));
        s.push_frame_flagged(&[None, Some([1.0; 3])], &[true, true])
            .unwrap();
        assert!(!s.is_computed(4, 0) && s.is_computed(4, 1));
        let f = MarkerSequence::from_samples_flagged(
            vec!["a".into()],
            1.0,
            vec![Some([0.0; 3]), None],
            vec![true, true],
        )
        .unwrap();
        assert_eq!(f.computed_count(0), 1);
        assert!(!f.is_computed(1, 0));
    }

    #[test]
    fn units() {
        assert_eq!(
            LengthUnit::from_label(" MM\0\0"),
            Some(LengthUnit::Millimetre)
        );
        assert_eq!(LengthUnit::from_label("m").map(|u| u.to_mm()), Some(1000.0));
        assert_eq!(LengthUnit::from_label("furlong"), None);
    }

    proptest! {
        #[test]
        fn gap_stats_count_missing(mask in proptest::collection::vec(any::<bool>(), 0..200)) {
            let samples: Vec<Sample> = mask.iter().map(|&m| if m { None } else { Some([1.0; 3]) }).collect();
            let s = MarkerSequence::from_samples(vec!["a".into()], 100.0, samples).unwrap();
            let g = s.gap_stats(0);
            prop_assert_eq!(g.missing_frames, mask.iter().filter(|&&m| m).count());
            let runs = s.gap_intervals(0);
            prop_assert!(runs.windows(2).all(|w| w[0].end < w[1].start));
            prop_assert_eq!(g.gaps, runs.len());
        }
    }
}
