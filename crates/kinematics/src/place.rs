//! Where a marker sits on the hand in the chains' terms: the one reading of an
//! [`Attachment`] on the scaled digit chains, shared by the hand's forward kinematics
//! ([`crate::Hand::marker_in_palm`]), the tracker's compiled model, the fill's model chains,
//! the OpenSim writer and calibration's per-marker residuals.

use glam::DVec3;

use crate::chain::DigitChain;
use crate::markerset::Attachment;
use crate::model::Digit;
use crate::posture::DigitAngles;

/// Where a digit marker sits on its digit's scaled chain.
///
/// A tip marker ([`Attachment::Tip`]) is on the last link at the chain's
/// [`DigitChain::tip_offset`]; a link marker ([`Attachment::Link`]) is on its link (a link
/// beyond the last read as the last) at its `along_fraction` of that link's scaled length
/// and its `dorsal_mm` toward the nail (not scaled).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainPlace {
    /// The digit.
    pub digit: Digit,
    /// Whether it is the digit's tip marker.
    pub tip: bool,
    /// The link, 0..=2 (0 = first link: finger proximal phalanx, thumb metacarpal).
    pub link: usize,
    /// Distance along the link from its proximal joint, mm.
    pub along_mm: f64,
    /// Offset toward the nail side, mm.
    pub dorsal_mm: f64,
}

impl ChainPlace {
    /// The marker on its digit's chain posed at `angles` (that digit's), in the right-hand
    /// palm frame ([`DigitChain::link_point`]; `chain` is the digit's).
    #[inline]
    #[must_use]
    pub fn position(&self, chain: &DigitChain, angles: &DigitAngles) -> DVec3 {
        chain.link_point(angles, self.link, self.along_mm, self.dorsal_mm)
    }
}

/// Where a marker sits: on the palm, or on its digit's chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MarkerPlace {
    /// On the palm, at this position in the right-hand palm frame, mm.
    Palm(DVec3),
    /// On its digit's chain.
    Chain(ChainPlace),
}

impl MarkerPlace {
    /// The place on a chain, `None` for a palm marker.
    #[must_use]
    pub fn chain(self) -> Option<ChainPlace> {
        match self {
            MarkerPlace::Palm(_) => None,
            MarkerPlace::Chain(p) => Some(p),
        }
    }
}

impl Attachment {
    /// Where the marker sits, with `chain_of(d)` the scaled chain of digit `d` (called for
    /// a digit marker's digit only).
    #[must_use]
    pub fn place<'c>(&self, chain_of: impl FnOnce(Digit) -> &'c DigitChain) -> MarkerPlace {
        match *self {
            Attachment::Palm { position_mm: p } => MarkerPlace::Palm(DVec3::new(p.0, p.1, p.2)),
            Attachment::Tip(digit) => {
                let (along_mm, dorsal_mm) = chain_of(digit).tip_offset();
                MarkerPlace::Chain(ChainPlace {
                    digit,
                    tip: true,
                    link: 2,
                    along_mm,
                    dorsal_mm,
                })
            }
            Attachment::Link {
                digit,
                link,
                along_fraction,
                dorsal_mm,
            } => {
                let link = link.min(2);
                MarkerPlace::Chain(ChainPlace {
                    digit,
                    tip: false,
                    link,
                    along_mm: along_fraction * chain_of(digit).links()[link],
                    dorsal_mm,
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::HandModel;

    fn chain(d: Digit) -> DigitChain {
        let m = HandModel::average(crate::Side::Right);
        DigitChain::new(d, m.digits.get(d), 1.0, 1.1).unwrap()
    }

    #[test]
    fn a_tip_is_on_the_last_link_at_the_tip_offset() {
        let c = chain(Digit::Ring);
        let MarkerPlace::Chain(p) = Attachment::Tip(Digit::Ring).place(|_| &c) else {
            panic!("a tip is on its chain");
        };
        assert!(p.tip && p.digit == Digit::Ring && p.link == 2);
        assert_eq!((p.along_mm, p.dorsal_mm), c.tip_offset());
        let a = DigitAngles::coupled(0.1, 0.7, 0.9, 2.0 / 3.0);
        assert_eq!(p.position(&c, &a), c.tip_marker(&a));
    }

    #[test]
    fn a_link_marker_takes_its_fraction_of_the_scaled_link() {
        let c = chain(Digit::Thumb);
        let at = |link| Attachment::Link {
            digit: Digit::Thumb,
            link,
            along_fraction: 0.25,
            dorsal_mm: 6.0,
        };
        let p = at(1).place(|_| &c).chain().unwrap();
        assert!(!p.tip && p.link == 1 && p.dorsal_mm == 6.0);
        assert_eq!(p.along_mm, 0.25 * c.links()[1]);
        // A link beyond the last is the last.
        assert_eq!(at(7).place(|_| &c).chain().unwrap().link, 2);
        let palm = Attachment::Palm {
            position_mm: (1.0, 2.0, 3.0),
        };
        assert_eq!(
            palm.place(|_| unreachable!("a palm marker has no chain")),
            MarkerPlace::Palm(DVec3::new(1.0, 2.0, 3.0))
        );
    }
}
