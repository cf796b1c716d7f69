//! A compiled hand: the model's five chains with their tables, forward kinematics of every
//! joint and marker in the world, and whole-hand inverse kinematics given the wrist pose.

use std::sync::Arc;

use glam::DVec3;

use crate::KinematicsError;
use crate::chain::DigitChain;
use crate::ik::{ChainPolys, DigitSolution, IkMode};
use crate::markerset::{Attachment, MarkerDef, MarkerSet};
use crate::model::{Digit, HandModel, Side};
use crate::place::MarkerPlace;
use crate::posture::{DigitAngles, Posture, WristPose};
use crate::tables::{DigitTable, TableSettings, embedded_table, table_for};

/// The five digits' tables of `model` ([`table_for`], in [`Digit::ALL`]'s order). Those
/// without a compiled-in table (e.g. a calibrated model's, ≈ 2–4 ms each) are fitted side by
/// side, each on a thread of its own (not a pool's: a caller may be on a pool's worker, which
/// must not block); the tables are the same as fitted one after the other, and so is the
/// first error (in digit order).
fn digit_tables(model: &HandModel) -> Result<Vec<Arc<DigitTable>>, KinematicsError> {
    let settings = &TableSettings::PAPER;
    let fitted = |d: Digit| embedded_table(d, model.digits.get(d), settings).is_none();
    let to_fit: Vec<Digit> = Digit::ALL.into_iter().filter(|&d| fitted(d)).collect();
    let table = |d: Digit| table_for(model, d, settings);
    if to_fit.len() < 2 {
        return Digit::ALL
            .into_iter()
            .map(|d| table(d).map(Arc::new))
            .collect();
    }
    std::thread::scope(|s| {
        // Every digit but the first to fit on a thread (where one cannot be started, here).
        let spawned: Vec<_> = to_fit[1..]
            .iter()
            .map(|&d| {
                let h = std::thread::Builder::new()
                    .name("tables".into())
                    .spawn_scoped(s, move || table(d));
                (d, h.ok())
            })
            .collect();
        let mut out: Vec<Option<Result<DigitTable, KinematicsError>>> =
            Digit::ALL.iter().map(|_| None).collect();
        out[to_fit[0].index()] = Some(table(to_fit[0]));
        for (d, h) in spawned {
            out[d.index()] = Some(match h {
                Some(h) => h
                    .join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic)),
                None => table(d),
            });
        }
        Digit::ALL
            .into_iter()
            .zip(out)
            .map(|(d, t)| t.unwrap_or_else(|| table(d)).map(Arc::new))
            .collect()
    })
}

/// Joint centres of a posture in the world, mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandJoints {
    /// The wrist joint centre (palm-frame origin).
    pub wrist: DVec3,
    /// Per digit: base joint, the two middle joints, the chain end (fingertip).
    pub digits: [[DVec3; 4]; 5],
}

/// Whole-hand inverse kinematics result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandSolution {
    /// The posture (wrist as given; digits without a target keep the previous or rest angles).
    pub posture: Posture,
    /// Per digit: the solution, or `None` when no target was given.
    pub digits: [Option<DigitSolution>; 5],
}

/// A hand model compiled for kinematics: validated, with chains and solution tables.
#[derive(Debug, Clone)]
pub struct Hand {
    model: HandModel,
    chains: [DigitChain; 5],
    polys: [ChainPolys; 5],
    tables: [Arc<DigitTable>; 5],
}

impl Hand {
    /// Compiles a model. Tables come from the compiled-in set when the geometry matches
    /// one of `fixtures/models/`; otherwise they are fit now (a few milliseconds per digit).
    pub fn new(model: HandModel) -> Result<Hand, KinematicsError> {
        model.validate()?;
        let tables = digit_tables(&model)?;
        let tables: [Arc<DigitTable>; 5] = tables
            .try_into()
            .map_err(|_| KinematicsError::Internal("table count"))?;
        Self::assemble(model, tables)
    }

    fn assemble(model: HandModel, tables: [Arc<DigitTable>; 5]) -> Result<Hand, KinematicsError> {
        let mut chains = Vec::with_capacity(5);
        let mut polys = Vec::with_capacity(5);
        for d in Digit::ALL {
            let (s1, s2) = model.scale(d);
            let c = DigitChain::new(d, model.digits.get(d), s1, s2)?;
            c.check_monotone()?;
            polys.push(ChainPolys::new(&tables[d.index()], &c));
            chains.push(c);
        }
        Ok(Hand {
            model,
            chains: chains
                .try_into()
                .map_err(|_| KinematicsError::Internal("chain count"))?,
            polys: polys
                .try_into()
                .map_err(|_| KinematicsError::Internal("poly count"))?,
            tables,
        })
    }

    /// The default right (or left) hand at scale 1.
    #[cfg(feature = "embedded")]
    #[must_use]
    pub fn average(side: Side) -> Hand {
        Hand::new(HandModel::average(side)).expect("default model compiles")
    }

    /// The same hand of the other `side`: [`Hand::new`] of the model with that side, made
    /// without fitting its tables again (a digit's table depends on its geometry only,
    /// which the side does not change: the tables are the ones `Hand::new` would fit).
    pub fn with_side(&self, side: Side) -> Result<Hand, KinematicsError> {
        let mut model = self.model.clone();
        model.side = side;
        model.validate()?;
        Self::assemble(model, self.tables.clone())
    }

    /// The same hand with other scales for one digit (tables are reused: they are scalable).
    pub fn with_scale(&self, d: Digit, s1: f64, s2: f64) -> Result<Hand, KinematicsError> {
        let mut h = self.clone();
        h.model.set_scale(d, s1, s2)?;
        let c = DigitChain::new(d, h.model.digits.get(d), s1, s2)?;
        h.polys[d.index()] = ChainPolys::new(&h.tables[d.index()], &c);
        h.chains[d.index()] = c;
        Ok(h)
    }

    /// The model data (with the scales this hand was built or rescaled with).
    #[must_use]
    pub fn model(&self) -> &HandModel {
        &self.model
    }

    /// Left or right.
    #[must_use]
    pub fn side(&self) -> Side {
        self.model.side
    }

    /// The chain of a digit.
    #[must_use]
    pub fn chain(&self, d: Digit) -> &DigitChain {
        &self.chains[d.index()]
    }

    /// The solution-function table (degree 2) of a digit.
    #[must_use]
    pub fn table(&self, d: Digit) -> &DigitTable {
        &self.tables[d.index()]
    }

    /// The chain's paper-mode tables (degree 2) evaluated at its scale.
    #[must_use]
    pub fn chain_polys(&self, d: Digit) -> &ChainPolys {
        &self.polys[d.index()]
    }

    /// A point of the right-hand palm geometry in the world, with mirroring for a left hand.
    #[must_use]
    pub fn palm_to_world(&self, wrist: &WristPose, p: DVec3) -> DVec3 {
        wrist.to_world(self.model.side.mirror(p))
    }

    /// A world point in right-hand palm coordinates (mirrored for a left hand).
    #[must_use]
    pub fn world_to_palm(&self, wrist: &WristPose, p: DVec3) -> DVec3 {
        self.model.side.mirror(wrist.to_palm(p))
    }

    /// Joint centres of a posture in the world.
    #[must_use]
    pub fn joints(&self, posture: &Posture) -> HandJoints {
        let w = &posture.wrist;
        let mut digits = [[DVec3::ZERO; 4]; 5];
        for d in Digit::ALL {
            let j = self.chains[d.index()].joint_positions(&posture.digits[d.index()]);
            for k in 0..4 {
                digits[d.index()][k] = self.palm_to_world(w, j[k]);
            }
        }
        HandJoints {
            wrist: w.translation,
            digits,
        }
    }

    /// Where a marker attached at `attach` sits on this hand ([`Attachment::place`] on its
    /// chains).
    #[must_use]
    pub fn place(&self, attach: &Attachment) -> MarkerPlace {
        attach.place(|d| self.chain(d))
    }

    /// A marker's position for a posture, in the right-hand palm frame.
    #[must_use]
    pub fn marker_in_palm(&self, digits: &[DigitAngles; 5], m: &MarkerDef) -> DVec3 {
        match self.place(&m.attach) {
            MarkerPlace::Palm(p) => p,
            MarkerPlace::Chain(p) => p.position(self.chain(p.digit), &digits[p.digit.index()]),
        }
    }

    /// A marker's position for a posture, in the world.
    #[must_use]
    pub fn marker(&self, posture: &Posture, m: &MarkerDef) -> DVec3 {
        self.palm_to_world(&posture.wrist, self.marker_in_palm(&posture.digits, m))
    }

    /// Every marker of a set for a posture, in the world, in the set's order.
    #[must_use]
    pub fn markers(&self, posture: &Posture, set: &MarkerSet) -> Vec<DVec3> {
        set.markers
            .iter()
            .map(|m| self.marker(posture, m))
            .collect()
    }

    /// Inverse kinematics of one digit for a tip-marker target in the world.
    pub fn solve_digit(
        &self,
        d: Digit,
        wrist: &WristPose,
        target: DVec3,
        mode: IkMode,
        hint: Option<&DigitAngles>,
    ) -> Result<DigitSolution, KinematicsError> {
        let inverse = Self::checked_inverse(wrist)?;
        self.solve_palm(d, self.palm_from(wrist, inverse, target), mode, hint)
    }

    /// The inverse rotation of a wrist pose, after checking that the pose is finite and
    /// its rotation a unit quaternion.
    fn checked_inverse(wrist: &WristPose) -> Result<glam::DQuat, KinematicsError> {
        if !(wrist.translation.is_finite() && wrist.rotation.is_finite())
            || (wrist.rotation.length_squared() - 1.0).abs() > 2e-6
        {
            return Err(KinematicsError::InvalidWrist);
        }
        Ok(wrist.rotation.conjugate())
    }

    #[inline]
    fn palm_from(&self, wrist: &WristPose, inverse: glam::DQuat, p: DVec3) -> DVec3 {
        self.model.side.mirror(inverse * (p - wrist.translation))
    }

    /// Inverse kinematics of one digit for a tip-marker target in right-hand palm
    /// coordinates (mirrored already for a left hand), with the chain's tables.
    pub fn solve_palm(
        &self,
        d: Digit,
        p: DVec3,
        mode: IkMode,
        hint: Option<&DigitAngles>,
    ) -> Result<DigitSolution, KinematicsError> {
        self.chains[d.index()].solve(p, mode, Some(&self.polys[d.index()]), hint)
    }

    /// Whole-hand inverse kinematics given the wrist pose: each digit with a tip target is
    /// solved; the others keep `previous` (or the rest posture).
    pub fn solve(
        &self,
        wrist: &WristPose,
        tips: &[Option<DVec3>; 5],
        mode: IkMode,
        previous: Option<&Posture>,
    ) -> Result<HandSolution, KinematicsError> {
        let mut posture = Posture {
            wrist: *wrist,
            digits: std::array::from_fn(|i| {
                previous.map_or(self.chains[i].rest(), |p| p.digits[i])
            }),
        };
        let inverse = Self::checked_inverse(wrist)?;
        let mut digits = [None; 5];
        for d in Digit::ALL {
            if let Some(t) = tips[d.index()] {
                let hint = previous.map(|p| p.digits[d.index()]);
                let p = self.palm_from(wrist, inverse, t);
                let s = self.solve_palm(d, p, mode, hint.as_ref())?;
                posture.digits[d.index()] = s.angles;
                digits[d.index()] = Some(s);
            }
        }
        Ok(HandSolution { posture, digits })
    }

    /// The rest posture at a wrist pose.
    #[must_use]
    pub fn rest_posture(&self, wrist: WristPose) -> Posture {
        Posture {
            wrist,
            digits: std::array::from_fn(|i| self.chains[i].rest()),
        }
    }
}

#[cfg(test)]
mod construction_tests {
    use super::*;

    /// The average right hand with every digit's geometry changed a little, so that no
    /// compiled-in table matches and `Hand::new` fits all five.
    fn uncompiled() -> HandModel {
        let mut m = HandModel::average(Side::Right);
        for d in Digit::ALL {
            m.digits.get_mut(d).coupling *= 1.013;
        }
        m
    }

    #[test]
    fn tables_fitted_side_by_side_are_the_tables_fitted_one_after_the_other() {
        let m = uncompiled();
        for d in Digit::ALL {
            assert!(embedded_table(d, m.digits.get(d), &TableSettings::PAPER).is_none());
        }
        let hand = Hand::new(m.clone()).unwrap();
        let serial: Vec<DigitTable> = Digit::ALL
            .into_iter()
            .map(|d| table_for(&m, d, &TableSettings::PAPER).unwrap())
            .collect();
        for d in Digit::ALL {
            assert_eq!(
                format!("{:?}", hand.tables[d.index()]),
                format!("{:?}", serial[d.index()]),
                "{d:?}"
            );
        }
        // And the default model (compiled-in tables, nothing fitted) compiles as before.
        let average = Hand::new(HandModel::average(Side::Right)).unwrap();
        for d in Digit::ALL {
            let t = table_for(average.model(), d, &TableSettings::PAPER).unwrap();
            assert_eq!(format!("{:?}", average.tables[d.index()]), format!("{t:?}"));
        }
    }

    #[test]
    fn a_hand_of_the_other_side_is_the_hand_compiled_for_it() {
        for m in [uncompiled(), HandModel::average(Side::Right)] {
            let hand = Hand::new(m.clone()).unwrap();
            let mut left = m.clone();
            left.side = Side::Left;
            let compiled = Hand::new(left).unwrap();
            let mirrored = hand.with_side(Side::Left).unwrap();
            assert_eq!(format!("{mirrored:?}"), format!("{compiled:?}"));
            assert_eq!(mirrored.side(), Side::Left);
            // Back again: the hand it came from.
            let back = mirrored.with_side(Side::Right).unwrap();
            assert_eq!(format!("{back:?}"), format!("{hand:?}"));
        }
    }
}
