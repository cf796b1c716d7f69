//! Coefficient tables of the scalable solution functions (paper §2.2–2.3), fit by total
//! least squares over a grid of scales and joint angles.
//!
//! Per digit, in the digit's flexion plane:
//! * `distance`: `r = D(s, θ_mid)`, the base-joint → tip-marker distance;
//! * `elevation`: `α(s, θ_mid)`, the tip marker's angle below the first link, so that
//!   `θ_base = η − α` (the paper's Δθ step);
//! * `upper`/`lower`: the bounding surfaces `η = B1(s, r)` and `η = B2(s, r)` of the
//!   feasible elevation from the base-flexion limits.
//!
//! For fingers `s = s2` and `r` is in mm. For a digit whose first link scales with `s1`
//! (the thumb) `s = s2 / s1` and `r` is measured in units of `s1` mm.
//!
//! The default model's tables are generated offline by `cargo xtask tables` into
//! `generated.rs` and compiled in; [`fit_digit_table`] fits the same tables at run time.

use handpose_tls::FitOptions;
pub use handpose_tls::Method;
use handpose_tls::poly::BivariatePoly;

use crate::KinematicsError;
use crate::chain::DigitChain;
use crate::interval::Interval;
use crate::model::{Digit, DigitGeometry, HandModel, ScaleGroup};

/// The grid the tables are fit over.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableSettings {
    /// Polynomial degree (2 = the paper's quadratic).
    pub degree: u32,
    /// Range of each scale factor sampled (the paper's calibration range and more).
    pub scale_range: Interval,
    /// Number of scale values per scale factor.
    pub scale_steps: usize,
    /// Number of middle-joint angles sampled.
    pub angle_steps: usize,
    /// Regression method (the paper: total least squares).
    pub method: Method,
}

impl TableSettings {
    /// The paper's quadratic over s ∈ [0.7, 1.3].
    pub const PAPER: TableSettings = TableSettings {
        degree: 2,
        scale_range: Interval::new(0.7, 1.3),
        scale_steps: 13,
        angle_steps: 45,
        method: Method::Tls,
    };
    /// The same grid with another degree.
    #[must_use]
    pub fn with_degree(degree: u32) -> TableSettings {
        TableSettings {
            degree,
            ..TableSettings::PAPER
        }
    }
}

/// Fit errors of a table, measured on a check grid offset from the fit grid.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TableError {
    /// Worst error of `D`, mm (absolute, at the sample's scale).
    pub distance_max_mm: f64,
    /// RMS error of `D`, mm.
    pub distance_rms_mm: f64,
    /// Worst error of the elevation offset α, degrees.
    pub elevation_max_deg: f64,
    /// RMS error of α, degrees.
    pub elevation_rms_deg: f64,
    /// Worst error of the bounding surfaces B1 and B2, degrees.
    pub bounds_max_deg: f64,
    /// RMS error of B1 and B2, degrees.
    pub bounds_rms_deg: f64,
    /// Worst middle-joint angle error of the table inversion, degrees.
    pub angle_max_deg: f64,
    /// Worst tip-marker position error of paper-mode IK (table inversion), mm.
    pub position_max_mm: f64,
    /// RMS tip-marker position error of paper-mode IK, mm.
    pub position_rms_mm: f64,
}

impl TableError {
    /// The bound paper-mode IK is tested against: 1.25 × the measured worst position error
    /// plus 0.05 mm (the check grid is finite, random targets fall between its points).
    #[must_use]
    pub fn position_bound_mm(&self) -> f64 {
        1.25 * self.position_max_mm + 0.05
    }
}

/// The solution-function tables of one digit.
#[derive(Debug, Clone, PartialEq)]
pub struct DigitTable {
    /// The digit.
    pub digit: Digit,
    /// FNV-1a fingerprint of the geometry the table was fit for (see [`digit_fingerprint`]).
    pub fingerprint: u64,
    /// Whether `s = s2 / s1` and `r` is in units of `s1` (thumb) rather than `s = s2`, `r` in mm.
    pub ratio_scale: bool,
    /// Range of `s` the table was fit over.
    pub scale_range: Interval,
    /// Range of the middle-joint angle the table was fit over, radians.
    pub angle_range: Interval,
    /// `r = D(s, θ)`.
    pub distance: BivariatePoly,
    /// `α(s, θ)`, radians.
    pub elevation: BivariatePoly,
    /// `η = B1(s, r)`, radians.
    pub upper: BivariatePoly,
    /// `η = B2(s, r)`, radians.
    pub lower: BivariatePoly,
    /// Measured fit errors.
    pub error: TableError,
}

/// Tables of all five digits of a model at one degree.
#[derive(Debug, Clone, PartialEq)]
pub struct HandTables {
    /// Polynomial degree.
    pub degree: u32,
    /// One table per digit, in [`Digit::ALL`] order.
    pub digits: Vec<DigitTable>,
}

impl HandTables {
    /// The table of one digit.
    #[must_use]
    pub fn digit(&self, d: Digit) -> &DigitTable {
        &self.digits[d.index()]
    }
}

/// FNV-1a over the numbers a digit's tables depend on (links, coupling, tip marker, flexion
/// limits, scale group) and the table settings. Base position and directions do not matter.
#[must_use]
pub fn digit_fingerprint(g: &DigitGeometry, settings: &TableSettings) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bits: u64| {
        for b in bits.to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for v in [
        g.links_mm.0,
        g.links_mm.1,
        g.links_mm.2,
        g.coupling,
        g.tip_marker.along_fraction,
        g.tip_marker.dorsal_mm,
        g.limits.base_flex_deg.min,
        g.limits.base_flex_deg.max,
        g.limits.mid_flex_deg.min,
        g.limits.mid_flex_deg.max,
        settings.scale_range.min,
        settings.scale_range.max,
    ] {
        eat(v.to_bits());
    }
    eat(u64::from(settings.degree));
    eat(settings.scale_steps as u64);
    eat(settings.angle_steps as u64);
    eat(settings.method as u64);
    eat(matches!(g.link0_scale, ScaleGroup::S1) as u64);
    h
}

/// The scale variable and length unit of a chain in table coordinates.
pub(crate) fn table_coords(ratio_scale: bool, scales: (f64, f64)) -> (f64, f64) {
    if ratio_scale {
        (scales.1 / scales.0, scales.0)
    } else {
        (scales.1, 1.0)
    }
}

fn lin(range: (f64, f64), steps: usize, i: usize) -> f64 {
    if steps <= 1 {
        return 0.5 * (range.0 + range.1);
    }
    range.0 + (range.1 - range.0) * i as f64 / (steps - 1) as f64
}

struct Sample {
    s: f64,
    unit: f64,
    theta: f64,
    r: f64,
    alpha: f64,
}

fn samples(
    digit: Digit,
    g: &DigitGeometry,
    settings: &TableSettings,
    offset: f64,
    theta_lo: Option<f64>,
) -> Result<(Vec<Sample>, f64), KinematicsError> {
    let ratio = matches!(g.link0_scale, ScaleGroup::S1);
    let n = settings.scale_steps.max(2);
    let shift = |i: usize| {
        let v = lin(settings.scale_range.into(), n, i)
            + offset * (settings.scale_range.max - settings.scale_range.min) / (n - 1) as f64;
        v.min(settings.scale_range.max)
    };
    let mut chains = Vec::new();
    let s1_steps = if ratio { n } else { 1 };
    for i1 in 0..s1_steps {
        for i2 in 0..n {
            let s1 = if ratio { shift(i1) } else { 1.0 };
            chains.push(DigitChain::new(digit, g, s1, shift(i2))?);
        }
    }
    // Common angle range: the monotone part of D for every sampled scale.
    let lo = theta_lo.unwrap_or_else(|| {
        chains
            .iter()
            .map(|c| c.mid_solvable_min())
            .fold(f64::MIN, f64::max)
    });
    let hi = chains[0].limits().mid.max;
    let m = settings.angle_steps.max(3);
    let mut out = Vec::with_capacity(chains.len() * m);
    for c in &chains {
        let (s, unit) = table_coords(ratio, c.scales());
        for j in 0..m {
            let t = lin((lo, hi), m, j) + offset * (hi - lo) / (m - 1) as f64;
            if t > hi {
                continue;
            }
            out.push(Sample {
                s,
                unit,
                theta: t,
                r: c.tip_distance(t) / unit,
                alpha: c.elevation_offset(t),
            });
        }
    }
    Ok((out, lo))
}

/// Fits the tables of one digit of a model at run time (what `cargo xtask tables` does offline).
pub fn fit_digit_table(
    model: &HandModel,
    digit: Digit,
    settings: &TableSettings,
) -> Result<DigitTable, KinematicsError> {
    let g = model.digits.get(digit);
    let ratio = matches!(g.link0_scale, ScaleGroup::S1);
    let (fit, lo) = samples(digit, g, settings, 0.0, None)?;
    let hi = g.limits.mid_flex_deg.max.to_radians();
    let base = (
        g.limits.base_flex_deg.min.to_radians(),
        g.limits.base_flex_deg.max.to_radians(),
    );
    let opts = FitOptions::default();
    let deg = settings.degree;
    let col = |f: &dyn Fn(&Sample) -> f64| fit.iter().map(f).collect::<Vec<f64>>();
    let ss = col(&|x| x.s);
    let th = col(&|x| x.theta);
    let rr = col(&|x| x.r);
    let tls = |xs: &[f64], ys: &[f64], zs: &[f64]| {
        BivariatePoly::fit(xs, ys, zs, deg, settings.method, &opts)
            .map(|(p, _)| p)
            .map_err(|source| KinematicsError::TableFit { digit, source })
    };
    let distance = tls(&ss, &th, &rr)?;
    let elevation = tls(&ss, &th, &col(&|x| x.alpha))?;
    let upper = tls(&ss, &rr, &col(&|x| base.1 + x.alpha))?;
    let lower = tls(&ss, &rr, &col(&|x| base.0 + x.alpha))?;
    let mut table = DigitTable {
        digit,
        fingerprint: digit_fingerprint(g, settings),
        ratio_scale: ratio,
        scale_range: if ratio {
            Interval::new(
                settings.scale_range.min / settings.scale_range.max,
                settings.scale_range.max / settings.scale_range.min,
            )
        } else {
            settings.scale_range
        },
        angle_range: Interval::new(lo, hi),
        distance,
        elevation,
        upper,
        lower,
        error: TableError::default(),
    };
    table.error = measure(&table, digit, g, settings)?;
    Ok(table)
}

/// Fits the tables of all digits.
pub fn fit_hand_tables(
    model: &HandModel,
    settings: &TableSettings,
) -> Result<HandTables, KinematicsError> {
    let digits = Digit::ALL
        .iter()
        .map(|&d| fit_digit_table(model, d, settings))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(HandTables {
        degree: settings.degree,
        digits,
    })
}

fn measure(
    t: &DigitTable,
    digit: Digit,
    g: &DigitGeometry,
    settings: &TableSettings,
) -> Result<TableError, KinematicsError> {
    // A check grid half a step off the fit grid, so the figures are not fit residuals, and
    // the fit grid itself, whose edges (the smallest scale, the first angle) the offset grid
    // leaves out: the tables are worst there (the index at s = 0.7: 17° of middle-joint error).
    let (mut check, _) = samples(digit, g, settings, 0.5, Some(t.angle_range.min))?;
    check.extend(samples(digit, g, settings, 0.0, Some(t.angle_range.min))?.0);
    let base = (
        g.limits.base_flex_deg.min.to_radians(),
        g.limits.base_flex_deg.max.to_radians(),
    );
    let mut e = TableError::default();
    let (mut n, mut sd, mut sa, mut sb, mut sp) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut nb = 0.0;
    // The check samples come chain by chain: build each chain once.
    let mut cached: Option<((u64, u64), DigitChain)> = None;
    for x in &check {
        let dr = (t.distance.eval(x.s, x.theta) - x.r).abs() * x.unit;
        let da = (t.elevation.eval(x.s, x.theta) - x.alpha)
            .abs()
            .to_degrees();
        let db1 = (t.upper.eval(x.s, x.r) - (base.1 + x.alpha))
            .abs()
            .to_degrees();
        let db2 = (t.lower.eval(x.s, x.r) - (base.0 + x.alpha))
            .abs()
            .to_degrees();
        // Paper-mode inversion: θ from r, then the base angle from η = α (θ_base = 0).
        let th = invert_distance(&t.distance, x.s, x.r, t.angle_range);
        let alpha_hat = t.elevation.eval(x.s, th);
        let base_hat = x.alpha - alpha_hat;
        let (s1, s2) = if t.ratio_scale {
            (x.unit, x.s * x.unit)
        } else {
            (1.0, x.s)
        };
        let key = (s1.to_bits(), s2.to_bits());
        if cached.as_ref().is_none_or(|(k, _)| *k != key) {
            cached = Some((key, DigitChain::new(digit, g, s1, s2)?));
        }
        let Some((_, chain)) = cached.as_ref() else {
            return Err(KinematicsError::Internal("chain cache"));
        };
        let ([px, py], _) = chain.tip_in_link0(x.theta);
        let ([qx, qy], _) = chain.tip_in_link0(th);
        let (sn, cs) = (-base_hat).sin_cos();
        let (rx, ry) = (qx * cs - qy * sn, qx * sn + qy * cs);
        let dp = (rx - px).hypot(ry - py);
        e.distance_max_mm = e.distance_max_mm.max(dr);
        e.elevation_max_deg = e.elevation_max_deg.max(da);
        e.bounds_max_deg = e.bounds_max_deg.max(db1).max(db2);
        e.angle_max_deg = e.angle_max_deg.max((th - x.theta).abs().to_degrees());
        e.position_max_mm = e.position_max_mm.max(dp);
        sd += dr * dr;
        sa += da * da;
        sb += db1 * db1 + db2 * db2;
        sp += dp * dp;
        n += 1.0;
        nb += 2.0;
    }
    e.distance_rms_mm = (sd / n).sqrt();
    e.elevation_rms_deg = (sa / n).sqrt();
    e.bounds_rms_deg = (sb / nb).sqrt();
    e.position_rms_mm = (sp / n).sqrt();
    Ok(e)
}

/// Inverts `r = D(s, θ)` for θ inside `range`: the paper's closed-form quadratic root for
/// degree 2, a safeguarded Newton iteration on the polynomial otherwise. Targets outside
/// the table's reach are clamped to the nearer end of the range.
#[must_use]
pub fn invert_distance(d: &BivariatePoly, s: f64, r: f64, range: Interval) -> f64 {
    let mut c = [0.0; 9];
    d.coefficients_in_y(s, &mut c[..=d.degree as usize]);
    invert_poly(&c[..=d.degree as usize], r, range.into())
}

/// Root of `Σ c[k] θ^k = r` in `range` (see [`invert_distance`]).
pub(crate) fn invert_poly(c: &[f64], r: f64, range: (f64, f64)) -> f64 {
    let (lo, hi) = range;
    let f = |t: f64| c.iter().rev().fold(0.0, |acc, &k| acc * t + k) - r;
    let (flo, fhi) = (f(lo), f(hi));
    if !(flo.is_finite() && fhi.is_finite()) {
        return lo;
    }
    // D decreases on the range: r above D(lo) → lo, below D(hi) → hi.
    if flo <= 0.0 {
        return lo;
    }
    if fhi >= 0.0 {
        return hi;
    }
    if c.len() == 3 {
        let (a, b, k) = (c[2], c[1], c[0] - r);
        let disc = b * b - 4.0 * a * k;
        if a.abs() > 1e-300 && disc >= 0.0 {
            let sq = disc.sqrt();
            // numerically stable pair of roots
            let q = -0.5 * (b + b.signum() * sq);
            let r1 = q / a;
            let r2 = if q != 0.0 { k / q } else { r1 };
            for t in [r1, r2] {
                if t >= lo && t <= hi {
                    return t;
                }
            }
        } else if a.abs() <= 1e-300 && b != 0.0 {
            let t = -k / b;
            if t >= lo && t <= hi {
                return t;
            }
        }
    }
    // Safeguarded Newton on the bracket [lo, hi] where f changes sign.
    let (mut a, mut b) = (lo, hi);
    let mut t = lo + (hi - lo) * flo / (flo - fhi);
    for _ in 0..60 {
        let ft = f(t);
        if ft == 0.0 {
            return t;
        }
        if ft > 0.0 {
            a = t
        } else {
            b = t
        }
        let df = c
            .iter()
            .enumerate()
            .skip(1)
            .rev()
            .fold(0.0, |acc, (k, &ck)| acc * t + k as f64 * ck);
        let newton = t - ft / df;
        if newton == t {
            return t;
        }
        let next = if newton >= a && newton <= b {
            newton
        } else {
            0.5 * (a + b)
        };
        if (next - t).abs() < 1e-14 {
            return next;
        }
        t = next;
    }
    t
}

/// Raw table data as compiled into the crate by `cargo xtask tables`.
#[doc(hidden)]
#[allow(missing_docs)]
#[derive(Debug)]
pub struct RawDigitTable {
    pub digit: Digit,
    pub fingerprint: u64,
    pub degree: u32,
    pub ratio_scale: bool,
    pub scale_range: Interval,
    pub angle_range: Interval,
    pub distance: &'static [f64],
    pub elevation: &'static [f64],
    pub upper: &'static [f64],
    pub lower: &'static [f64],
    pub error: TableError,
}

impl RawDigitTable {
    fn to_table(&self) -> Option<DigitTable> {
        let p = |c: &[f64]| BivariatePoly::new(self.degree, c.to_vec()).ok();
        Some(DigitTable {
            digit: self.digit,
            fingerprint: self.fingerprint,
            ratio_scale: self.ratio_scale,
            scale_range: self.scale_range,
            angle_range: self.angle_range,
            distance: p(self.distance)?,
            elevation: p(self.elevation)?,
            upper: p(self.upper)?,
            lower: p(self.lower)?,
            error: self.error,
        })
    }
}

/// Embedded tables of one model file.
#[doc(hidden)]
#[allow(missing_docs)]
#[derive(Debug)]
pub struct RawModelTables {
    pub model: &'static str,
    pub degree: u32,
    pub digits: [RawDigitTable; 5],
}

fn embedded_all() -> &'static [(u32, DigitTable)] {
    static CELL: std::sync::OnceLock<Vec<(u32, DigitTable)>> = std::sync::OnceLock::new();
    CELL.get_or_init(|| {
        #[cfg(feature = "embedded")]
        let embedded: &[RawModelTables] = &crate::generated::EMBEDDED;
        // Without the feature (what `cargo xtask tables` builds, so that it never needs
        // the file it regenerates), every table is fit at run time.
        #[cfg(not(feature = "embedded"))]
        let embedded: &[RawModelTables] = &[];
        embedded
            .iter()
            .flat_map(|m| {
                m.digits
                    .iter()
                    .filter_map(|d| d.to_table().map(|t| (m.degree, t)))
            })
            .collect()
    })
}

/// The compiled-in table for a digit geometry at these settings, if `cargo xtask tables` made one.
#[must_use]
pub fn embedded_table(
    digit: Digit,
    g: &DigitGeometry,
    settings: &TableSettings,
) -> Option<&'static DigitTable> {
    let fp = digit_fingerprint(g, settings);
    embedded_all()
        .iter()
        .find(|(deg, t)| *deg == settings.degree && t.digit == digit && t.fingerprint == fp)
        .map(|(_, t)| t)
}

/// The table of a digit: compiled in when available, else fit now.
pub fn table_for(
    model: &HandModel,
    digit: Digit,
    settings: &TableSettings,
) -> Result<DigitTable, KinematicsError> {
    match embedded_table(digit, model.digits.get(digit), settings) {
        Some(t) => Ok(t.clone()),
        None => fit_digit_table(model, digit, settings),
    }
}

/// The tables `cargo xtask tables` generates: the paper's quadratic by TLS (paper mode;
/// exact mode needs no table, it starts from each chain's own inverse of `D`).
pub const GENERATED_SETTINGS: [TableSettings; 1] = [TableSettings::PAPER];
