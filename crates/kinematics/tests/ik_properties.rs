//! Property suites: forward and inverse kinematics agree at every scale, for all five
//! digits, right and mirrored left hands, in exact and paper mode; no input panics.

use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::{Digit, DigitAngles, Hand, HandModel, IkMode, Side, WristPose};
use proptest::prelude::*;

const EXACT_MM: f64 = 1e-6;
const EXACT_RAD: f64 = 1e-6;
const DEG: f64 = std::f64::consts::PI / 180.0;

fn hand(side: Side, d: Digit, s1: f64, s2: f64) -> Hand {
    Hand::new(HandModel::average(side))
        .unwrap()
        .with_scale(d, s1, s2)
        .unwrap()
}

fn digit() -> impl Strategy<Value = Digit> {
    prop::sample::select(Digit::ALL.to_vec())
}

fn side() -> impl Strategy<Value = Side> {
    prop::sample::select(vec![Side::Right, Side::Left])
}

fn wrist() -> impl Strategy<Value = WristPose> {
    (
        prop::array::uniform3(-500.0f64..500.0),
        prop::array::uniform3(-1.0f64..1.0),
        -3.0f64..3.0,
    )
        .prop_map(|(t, axis, angle)| {
            let a = DVec3::from_array(axis);
            let axis = if a.length() < 1e-3 {
                DVec3::Z
            } else {
                a.normalize()
            };
            WristPose {
                translation: DVec3::from_array(t),
                rotation: DQuat::from_axis_angle(axis, angle),
            }
        })
}

/// Fractions in [0, 1] that pick angles inside the limits.
fn fractions() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(0.0f64..1.0)
}

/// Angles inside the limits with margins: abduction and base 1° inside, middle joint from
/// `mid_lo` (degrees above the solvable minimum) to 1° below the upper limit.
fn angles_in(h: &Hand, d: Digit, f: [f64; 3], margin: f64, mid_lo: f64) -> DigitAngles {
    let c = h.chain(d);
    let l = c.limits();
    let pick = |r: (f64, f64), m: f64, t: f64| r.0 + m + (r.1 - r.0 - 2.0 * m) * t;
    let lo = c.mid_solvable_min() + mid_lo * DEG;
    let mid = lo + (l.mid.max - DEG - lo) * f[2];
    DigitAngles::coupled(
        pick(l.abd.into(), margin, f[0]),
        pick(l.base.into(), margin, f[1]),
        mid,
        c.coupling(),
    )
}

fn tip(h: &Hand, w: &WristPose, d: Digit, a: &DigitAngles) -> DVec3 {
    h.palm_to_world(w, h.chain(d).tip_marker(a))
}

/// The tip must not lie on the abduction axis through the base (abduction undetermined).
fn abduction_defined(h: &Hand, d: Digit, a: &DigitAngles) -> bool {
    let c = h.chain(d);
    let v = c.tip_marker(a) - c.base();
    let j = c.joint_positions(&DigitAngles {
        flex: [0.0; 3],
        ..*a
    });
    let n = (j[1] - j[0]).normalize().cross(DVec3::Z).length() > 0.0; // any frame vector
    let _ = n;
    // distance from the base's normal line: |v - (v·n)n| with n the dorsal normal
    let normal = c.joint_positions(&DigitAngles::coupled(
        a.abd,
        -std::f64::consts::FRAC_PI_2,
        0.0,
        0.0,
    ))[1]
        - c.base();
    let nn = normal.normalize();
    (v - nn * v.dot(nn)).length() > 5.0
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Exact mode: IK(FK(θ)) = θ within 1e-6 rad and FK(IK(p)) = p within 1e-6 mm.
    #[test]
    fn exact_mode_round_trips_at_every_scale(
        d in digit(), side in side(), s1 in 0.7f64..1.3, s2 in 0.7f64..1.3, f in fractions(), w in wrist()
    ) {
        let h = hand(side, d, s1, s2);
        let a = angles_in(&h, d, f, DEG, 2.0);
        prop_assume!(abduction_defined(&h, d, &a));
        let p = tip(&h, &w, d, &a);
        let sol = h.solve_digit(d, &w, p, IkMode::Exact, None).unwrap();
        prop_assert!(sol.residual_mm < EXACT_MM, "residual {} mm", sol.residual_mm);
        prop_assert!(!sol.clamped);
        for (x, y) in [(sol.angles.abd, a.abd), (sol.angles.flex[0], a.flex[0]), (sol.angles.flex[1], a.flex[1]), (sol.angles.flex[2], a.flex[2])] {
            prop_assert!((x - y).abs() < EXACT_RAD, "{d:?} {side:?}: {x} vs {y}");
        }
    }

    /// A base joint that slides with its flexion (`base_slide_mm` as calibration fits it:
    /// up to 10 mm proximal, 8 mm palmar, 5 mm along the flexion axis): exact mode still
    /// round-trips, with and without the posture as a hint — the tip IK's fixed point on
    /// the base flexion is the forward kinematics' inverse. The fingers only: calibration
    /// does not slide the thumb's CMC.
    #[test]
    fn exact_mode_round_trips_with_a_sliding_base_at_every_scale(
        d in prop::sample::select(Digit::ALL[1..].to_vec()), side in side(), s1 in 0.7f64..1.3, s2 in 0.7f64..1.3, f in fractions(),
        v in (-10.0f64..0.0, -5.0f64..5.0, -8.0f64..0.0), w in wrist(), hinted in any::<bool>()
    ) {
        let mut m = HandModel::average(side);
        m.digits.get_mut(d).base_slide_mm = v;
        let h = Hand::new(m).unwrap().with_scale(d, s1, s2).unwrap();
        let c = h.chain(d);
        prop_assume!(c.slides());
        let a = angles_in(&h, d, f, DEG, 2.0);
        // The rigid chain's own round trip must be defined at the moved base.
        let rigid = Hand::new(HandModel::average(side)).unwrap().with_scale(d, s1, s2).unwrap();
        prop_assume!(abduction_defined(&rigid, d, &a));
        let p = tip(&h, &w, d, &a);
        prop_assert!((h.chain(d).tip_marker(&a) - rigid.chain(d).tip_marker(&a) - c.base_shift(a.flex[0])).length() < 1e-9);
        let sol = h.solve_digit(d, &w, p, IkMode::Exact, hinted.then_some(&a)).unwrap();
        let back = tip(&h, &w, d, &sol.angles);
        // Within 10° of the flat top of `D` the sliding chain is nearly singular (Newton
        // converges linearly there): 0.1 µm there.
        let near_top = a.flex[1] <= c.mid_solvable_min() + 10.0 * DEG;
        let tol = if near_top { 1e-4 } else { EXACT_MM };
        prop_assert!((back - p).length() < tol, "{d:?} {side:?}: FK of the solution {} mm off", (back - p).length());
        prop_assert!(sol.residual_mm < tol, "residual {} mm", sol.residual_mm);
        prop_assert!(!sol.clamped);
        // Near the flat top of `D` (a nearly straight middle joint) the slide lets two
        // postures reach one tip within a µm; beyond it the angles are the ones.
        if !near_top {
            for (x, y) in [(sol.angles.abd, a.abd), (sol.angles.flex[0], a.flex[0]), (sol.angles.flex[1], a.flex[1])] {
                prop_assert!((x - y).abs() < EXACT_RAD, "{d:?} {side:?} v {v:?}: {x} vs {y}");
            }
        }
    }

    /// Exact mode with the previous posture as a hint also recovers nearly straight digits,
    /// where a dorsal tip marker makes the distance rise before it falls.
    #[test]
    fn exact_mode_with_hint_recovers_the_whole_range(
        d in digit(), s1 in 0.7f64..1.3, s2 in 0.7f64..1.3, f in fractions(), w in wrist()
    ) {
        let h = hand(Side::Right, d, s1, s2);
        let c = h.chain(d);
        let l = c.limits();
        let mid = l.mid.min + 0.5 * DEG + (l.mid.max - l.mid.min - 1.5 * DEG) * f[2];
        prop_assume!((mid - c.mid_solvable_min()).abs() > 0.5 * DEG);
        let a = DigitAngles::coupled(l.abd.min + DEG + (l.abd.max - l.abd.min - 2.0 * DEG) * f[0], l.base.min + DEG + (l.base.max - l.base.min - 2.0 * DEG) * f[1], mid, c.coupling());
        prop_assume!(abduction_defined(&h, d, &a));
        let p = tip(&h, &w, d, &a);
        let sol = h.solve_digit(d, &w, p, IkMode::Exact, Some(&a)).unwrap();
        prop_assert!(sol.residual_mm < EXACT_MM);
        prop_assert!((sol.angles.flex[1] - a.flex[1]).abs() < EXACT_RAD, "{} vs {}", sol.angles.flex[1], a.flex[1]);
        prop_assert!((sol.angles.flex[0] - a.flex[0]).abs() < EXACT_RAD);
    }

    /// Paper mode: the tip is reached within the bound recorded in the digit's table.
    #[test]
    fn paper_mode_is_within_the_recorded_bound(
        d in digit(), side in side(), s1 in 0.7f64..1.3, s2 in 0.7f64..1.3, f in fractions(), w in wrist()
    ) {
        let h = hand(side, d, s1, s2);
        let t = h.table(d);
        // Keep the true base angle inside its limits by more than the tables' recorded
        // middle-joint error: paper mode trades that error for one of the base angle (the
        // position stays within the bound), and a base pushed into its limit is clamped.
        // (Found by a random draw: the middle finger at s = 0.7 with the base at 98.8 % of its
        // range, 2.59 mm against the bound; `paper_mode_near_the_base_limits` below.)
        let mut a = angles_in(&h, d, f, 4.0 * DEG, 0.0);
        let l = h.chain(d).limits().base;
        let m = (t.error.angle_max_deg + 1.0) * DEG;
        a.flex[0] = l.min + m + (l.max - l.min - 2.0 * m) * f[1];
        a.flex[1] = a.flex[1].max(t.angle_range.min);
        a.flex[2] = h.chain(d).coupling() * a.flex[1];
        prop_assume!(abduction_defined(&h, d, &a));
        let p = tip(&h, &w, d, &a);
        let sol = h.solve_digit(d, &w, p, IkMode::Paper, None).unwrap();
        let bound = t.error.position_bound_mm();
        prop_assert!(sol.residual_mm <= bound, "{d:?}: {} mm > bound {} mm", sol.residual_mm, bound);
    }

    /// Any target, reachable or not: finite angles inside the limits, a finite residual,
    /// and FK of the result is the reported residual away from the target.
    #[test]
    fn unreachable_targets_are_clamped_not_nan(
        d in digit(), side in side(), p in prop::array::uniform3(-400.0f64..400.0), mode in prop::sample::select(vec![IkMode::Exact, IkMode::Paper])
    ) {
        let h = Hand::average(side);
        let w = WristPose::default();
        let target = DVec3::from_array(p);
        let sol = h.solve_digit(d, &w, target, mode, None).unwrap();
        prop_assert!(sol.angles.is_finite());
        prop_assert!(h.chain(d).within_limits(&sol.angles));
        prop_assert!(sol.residual_mm.is_finite());
        let reached = tip(&h, &w, d, &sol.angles);
        prop_assert!(((reached - target).length() - sol.residual_mm).abs() < 1e-9);
    }

    /// NaN and infinities anywhere give an error, never a panic or a NaN.
    #[test]
    fn non_finite_inputs_are_errors(
        d in digit(),
        p in prop::array::uniform3(prop::num::f64::ANY),
        q in prop::array::uniform4(prop::num::f64::ANY),
        t in prop::array::uniform3(prop::num::f64::ANY),
    ) {
        let h = Hand::average(Side::Right);
        let w = WristPose { translation: DVec3::from_array(t), rotation: DQuat::from_array(q) };
        for mode in [IkMode::Exact, IkMode::Paper] {
            if let Ok(sol) = h.solve_digit(d, &w, DVec3::from_array(p), mode, None) {
                prop_assert!(sol.angles.is_finite(), "{:?}", sol.angles);
                prop_assert!(sol.residual_mm.is_finite());
            }
        }
    }
}

/// Paper mode on a grid over the edges of the tables' scale range (where they are worst)
/// and the whole base range: within the recorded bound wherever the base keeps the recorded
/// middle-joint error away from its limits; nearer the limits the base may be clamped and the
/// tip missed by more, and then the solution says so (`clamped`). The middle finger at
/// s = 0.7 with the base near its upper limit (a random draw's failure) is on this grid.
#[test]
fn paper_mode_near_the_base_limits() {
    let w = WristPose::default();
    for d in Digit::ALL {
        for (s1, s2) in [(0.7, 0.7), (0.7, 1.3), (1.3, 0.7), (1.3, 1.3), (1.0, 0.7)] {
            let h = hand(Side::Right, d, s1, s2);
            let t = h.table(d);
            let c = h.chain(d);
            let (lb, la) = (c.limits().base, c.limits().abd);
            let bound = t.error.position_bound_mm();
            let inner = (t.error.angle_max_deg + 1.0) * DEG;
            let mut inside = 0;
            for i in 0..=40 {
                let mid = t.angle_range.min
                    + (t.angle_range.max - DEG - t.angle_range.min) * f64::from(i) / 40.0;
                for j in 0..=20 {
                    let base = lb.min + DEG + (lb.max - lb.min - 2.0 * DEG) * f64::from(j) / 20.0;
                    let abd = 0.5 * (la.min + la.max);
                    let a = DigitAngles::coupled(abd, base, mid, c.coupling());
                    if !abduction_defined(&h, d, &a) {
                        continue;
                    }
                    let sol = h
                        .solve_digit(d, &w, tip(&h, &w, d, &a), IkMode::Paper, None)
                        .unwrap();
                    let margin = (base - lb.min).min(lb.max - base);
                    if margin >= inner {
                        inside += 1;
                        assert!(
                            sol.residual_mm <= bound,
                            "{d:?} s {s1}/{s2} mid {mid} base {base}: {} mm > {bound} mm",
                            sol.residual_mm
                        );
                    } else if sol.residual_mm > bound {
                        assert!(
                            sol.clamped,
                            "{d:?} s {s1}/{s2} mid {mid} base {base}: {} mm > {bound} mm, not flagged",
                            sol.residual_mm
                        );
                    }
                }
            }
            assert!(inside > 100, "{d:?}: {inside} grid points inside");
        }
    }
}

#[test]
fn singular_poses_do_not_give_nan() {
    let h = Hand::average(Side::Right);
    let w = WristPose::default();
    for d in Digit::ALL {
        let c = h.chain(d);
        // Target on the flexion-plane normal through the base: abduction undetermined.
        let normal = c.joint_positions(&DigitAngles::coupled(
            0.0,
            -std::f64::consts::FRAC_PI_2,
            0.0,
            0.0,
        ))[1]
            - c.base();
        for k in [-60.0, -1.0, 0.0, 1.0, 60.0] {
            let p = c.base() + normal.normalize() * k;
            for mode in [IkMode::Exact, IkMode::Paper] {
                let sol = h.solve_digit(d, &w, p, mode, None).unwrap();
                assert!(sol.angles.is_finite(), "{d:?} {k} {mode:?}");
                assert!(sol.residual_mm.is_finite());
            }
        }
        // Straight digit at rest direction: exactly the straight posture is reached.
        let a = DigitAngles::coupled(0.0, 0.0, 0.0, c.coupling());
        let p = c.tip_marker(&a);
        let sol = h.solve_digit(d, &w, p, IkMode::Exact, Some(&a)).unwrap();
        assert!(sol.residual_mm < 1e-6, "{d:?}: {}", sol.residual_mm);
    }
}

#[test]
fn whole_hand_solve_matches_per_digit_solves() {
    let h = Hand::average(Side::Left);
    let w = WristPose {
        translation: DVec3::new(10.0, -20.0, 300.0),
        rotation: DQuat::from_rotation_x(0.7),
    };
    let mut truth = h.rest_posture(w);
    for (i, d) in Digit::ALL.into_iter().enumerate() {
        let c = h.chain(d);
        truth.digits[i] = DigitAngles::coupled(
            0.05 * i as f64,
            0.3 + 0.05 * i as f64,
            0.5 + 0.1 * i as f64,
            c.coupling(),
        );
    }
    let tips: [Option<DVec3>; 5] =
        std::array::from_fn(|i| Some(tip(&h, &w, Digit::ALL[i], &truth.digits[i])));
    let sol = h.solve(&w, &tips, IkMode::Exact, None).unwrap();
    for i in 0..5 {
        let s = sol.digits[i].unwrap();
        assert!(s.residual_mm < 1e-6);
        for k in 0..3 {
            assert!((sol.posture.digits[i].flex[k] - truth.digits[i].flex[k]).abs() < 1e-6);
        }
    }
}
