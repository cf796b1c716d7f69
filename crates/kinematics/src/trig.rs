//! A sine and cosine for the per-frame closed forms of the tracker (`sin_cos` of libm costs
//! about 110 instructions; this one about 40): the argument reduced by `π/2` in two parts
//! (Cody–Waite) and the minimax kernels of fdlibm's `__kernel_sin` / `__kernel_cos` on
//! `[−π/4, π/4]`. Within 2 ulp of the correctly rounded values for `|x| < 10⁵` (beyond that,
//! and for NaN and infinities, it is libm's). Pure arithmetic without fused multiply–adds: the
//! same bits on every x86-64 and aarch64 build. The chains of this crate keep libm's
//! (calibration and the tables depend on their bits); the tracker's digit fits use this one.

/// `(sin x, cos x)`: see the [module documentation](self).
#[inline]
#[must_use]
// fdlibm's constants as it prints them.
#[allow(clippy::excessive_precision, clippy::unreadable_literal)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() >= 1e5 {
        return x.sin_cos();
    }
    // 1.5 · 2⁵²: adding it rounds to an integer (round to nearest even), whose low bits are
    // the quadrant.
    const ROUND: f64 = 6_755_399_441_055_744.0;
    const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
    // π/2 = PIO2_1 + PIO2_1T; PIO2_1 has 33 significant bits, so k · PIO2_1 is exact.
    const PIO2_1: f64 = 1.570_796_326_734_125_614_17e0;
    const PIO2_1T: f64 = 6.077_100_506_506_192_249_32e-11;
    const S1: f64 = -1.666_666_666_666_663_243_48e-1;
    const S2: f64 = 8.333_333_333_322_489_461_24e-3;
    const S3: f64 = -1.984_126_982_985_794_931_34e-4;
    const S4: f64 = 2.755_731_370_707_006_767_89e-6;
    const S5: f64 = -2.505_076_025_340_686_341_95e-8;
    const S6: f64 = 1.589_690_995_211_550_102_21e-10;
    const C1: f64 = 4.166_666_666_666_660_190_37e-2;
    const C2: f64 = -1.388_888_888_887_410_957_49e-3;
    const C3: f64 = 2.480_158_728_947_672_941_78e-5;
    const C4: f64 = -2.755_731_435_139_066_330_35e-7;
    const C5: f64 = 2.087_572_321_298_174_827_90e-9;
    const C6: f64 = -1.135_964_755_778_819_482_65e-11;
    let t = x * FRAC_2_PI + ROUND;
    let q = t.to_bits() & 3;
    let k = t - ROUND;
    let r = (x - k * PIO2_1) - k * PIO2_1T;
    let z = r * r;
    let ps = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    let s = r + z * r * (S1 + z * ps);
    let pc = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let c = w + (((1.0 - w) - hz) + z * pc);
    match q {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> f64 {
        (a - b).abs() / (f64::EPSILON * b.abs().max(f64::MIN_POSITIVE))
    }

    #[test]
    fn within_two_ulp_of_libm_or_1e_16_absolute() {
        // The joint range and well beyond, on a grid that crosses every quadrant boundary.
        let n = 400_000;
        for i in 0..=n {
            let x = -20.0 + 40.0 * f64::from(i) / f64::from(n);
            let (s, c) = sin_cos(x);
            let (es, ec) = x.sin_cos();
            assert!(
                (s - es).abs() < 1.2e-16 || ulps(s, es) <= 2.0,
                "sin {x}: {s} {es}"
            );
            assert!(
                (c - ec).abs() < 1.2e-16 || ulps(c, ec) <= 2.0,
                "cos {x}: {c} {ec}"
            );
        }
        for x in [
            0.0,
            -0.0,
            1e-300,
            -1e-12,
            std::f64::consts::FRAC_PI_2,
            99_999.0,
        ] {
            let (s, c) = sin_cos(x);
            let (es, ec) = x.sin_cos();
            assert!((s - es).abs() <= 2.0 * f64::EPSILON && (c - ec).abs() <= 2.0 * f64::EPSILON);
        }
    }

    #[test]
    fn non_finite_and_huge_arguments_are_libms() {
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e6, -3e300] {
            let (s, c) = sin_cos(x);
            let (es, ec) = x.sin_cos();
            assert_eq!(s.to_bits(), es.to_bits());
            assert_eq!(c.to_bits(), ec.to_bits());
        }
    }
}
