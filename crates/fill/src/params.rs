//! The parameters of the filling and the names of its methods.

use std::sync::Arc;

use serde::Serialize;

use crate::model::FillModel;

/// How a gap was filled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// PCHIP of the marker's own path in the back-of-hand frame through
    /// [`FillParams::knots`] seen frames either side.
    Pchip,
    /// Ridge regression of the marker's hand-frame position on the digit markers seen
    /// throughout the gap, fit on the whole file, plus its residual at the two ends of the
    /// gap blended linearly across it (the prediction meets both observed ends).
    Ridge,
    /// The whole-file regression with each missing frame predicted from the digits seen in
    /// it (one fit per distinct set, each with its own end correction): more inputs where
    /// other markers are missing in part of the gap, at the price of steps between sets.
    RidgeFrames,
    /// The same regression fit on the frames near the gap only, weighted by a Gaussian of
    /// their time from it ([`FillParams::local_s`]), plus the same end correction.
    LocalRidge,
    /// The mean of [`Method::Ridge`] and [`Method::LocalRidge`].
    RidgeBlend,
    /// [`Method::LocalRidge`] with a wider time weight ([`FillParams::wide_local_s`]): the
    /// coupling of the minutes around the gap rather than of its seconds.
    WideLocalRidge,
    /// [`Method::Ridge`] with the marker in its digit frame (the frame of its digit's
    /// phalanx marker turning about the joint fitted to that marker's path,
    /// [`crate::digit`]): the regression and the end matching see only the motion beyond
    /// that phalanx.
    RidgeDigit,
    /// [`Method::Pchip`] in the digit frame.
    PchipDigit,
    /// The calibrated model's chain ([`FillParams::model`]): the digit's angles fitted to
    /// all its markers at the seen frames either side of the gap and to its markers still
    /// seen during it (held toward the PCHIP of the angles through both sides by
    /// [`FillParams::model_prior`], which alone sets what those markers do not pin), the
    /// marker placed by forward kinematics, its end residuals carried across as
    /// [`Method::Ridge`]'s are.
    ModelChain,
    /// The natural cubic spline of the marker's own path in the world (not the hand frame)
    /// through [`FillParams::knots`] seen frames either side: where the back of the hand
    /// turns under a fingertip held still, the tip's hand-frame path is a swing that every
    /// hand-frame method must bridge, its world path nearly a point.
    SplineWorld,
    /// [`Method::LocalRidge`] in the world: the marker's world position regressed (linear
    /// terms, time weight [`FillParams::world_local_s`]) on the other digit markers' and the
    /// palm markers' world positions near the gap, plus the same end correction: for the
    /// same reason as [`Method::SplineWorld`].
    LocalRidgeWorld,
    /// A palm (back-of-hand) marker carried through its gap as a rigid body by the other
    /// palm markers seen throughout (three or more: their rigid fit; two: the least
    /// rotation of the line between them, the turn about it going linearly from one end's
    /// to the other's), from both ends, blended linearly across the gap
    /// ([`crate::Filler`]'s palm member). Where one of three palm markers is hidden there is
    /// no hand frame, so [`Method::Pchip`] does not fill a palm marker there.
    PalmRigid,
    /// The mean of every method that could predict the gap and the stretches near it,
    /// weighted by the inverse of their error there (power [`FillParams::combine_power`]).
    Weighted,
}

impl Method {
    /// Every single method, in the order of preference when no stretch nearby tells them
    /// apart ([`Method::Weighted`] combines them).
    pub const ALL: [Method; 12] = [
        Method::RidgeBlend,
        Method::LocalRidge,
        Method::WideLocalRidge,
        Method::Ridge,
        Method::RidgeFrames,
        Method::RidgeDigit,
        Method::PalmRigid,
        Method::Pchip,
        Method::PchipDigit,
        Method::ModelChain,
        Method::SplineWorld,
        Method::LocalRidgeWorld,
    ];

    /// The name in reports (`gaps.csv`'s `method`).
    pub fn name(self) -> &'static str {
        match self {
            Method::Pchip => "pchip",
            Method::Ridge => "ridge",
            Method::RidgeFrames => "ridge-frames",
            Method::LocalRidge => "local-ridge",
            Method::WideLocalRidge => "wide-local-ridge",
            Method::RidgeBlend => "ridge-blend",
            Method::RidgeDigit => "ridge-digit",
            Method::PchipDigit => "pchip-digit",
            Method::SplineWorld => "spline-world",
            Method::LocalRidgeWorld => "local-ridge-world",
            Method::ModelChain => "model-chain",
            Method::PalmRigid => "palm-rigid",
            Method::Weighted => "weighted",
        }
    }
}

/// How the residual of a regression at the observed frames next to a gap is carried
/// across it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum EndCorrection {
    /// Linear between the residuals of the last frame before and the first after.
    Linear,
    /// PCHIP through the residuals of [`FillParams::knots`] frames either side.
    Pchip,
}

/// Which inputs of a regression also enter with their quadratic terms (the six products of
/// their hand-frame coordinates' departures from the mean).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Quadratic {
    /// None: a linear regression.
    Off,
    /// The other markers on the marker's digit (needs [`Filler::with_digits`](crate::Filler::with_digits)).
    SameDigit,
    /// Every input.
    All,
}

/// Parameters of the filling.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FillParams {
    /// Gaps longer than this stay missing (and are listed), s.
    pub max_gap_s: f64,
    /// Ridge penalty per unit of training weight on the centred normal equations at 10 Hz
    /// and below, mm²; at a higher frame rate it falls as the square root of the frame
    /// interval ([`FillParams::ridge_at`]: a second of recording holds more frames, each
    /// read with its own noise, so the fit's variance falls and it needs less shrinking).
    pub ridge_mm2: f64,
    /// A fit needs `3 · inputs + min_extra_rows` training rows.
    pub min_extra_rows: usize,
    /// Half-width of the quadratic Savitzky–Golay smoothing of every method's fill, s
    /// (rounded to frames; below 2 frames, as at 10 Hz: none): the per-frame noise a fill
    /// reads from the other markers averaged out, a quadratic motion kept (issue #12,
    /// session 17; docs/results.md).
    pub smooth_s: f64,
    /// A gap at least this long, s, gets the PCHIP members' knots each side replaced by
    /// their least-squares line, the end value and tangent denoised (0: never;
    /// [`FillParams::knot_line_span_s`]; the shorter gaps want the raw samples next to
    /// them; issue #12, session 17, docs/results.md).
    pub knot_line_s: f64,
    /// The knots the line of [`FillParams::knot_line_s`] is fitted to: those within this
    /// time of the gap, s (three or more; fewer: as recorded).
    pub knot_line_span_s: f64,
    /// The whole-file fits train on every k-th frame, k the smallest that leaves at most
    /// this many (speed; 100 Hz frames next to each other say nearly the same: 1000 rows
    /// pay for [`FillParams::partner_weight`]'s fits, docs/benchmarks.md, issue #12).
    pub max_rows: usize,
    /// Seen frames used each side of a gap by PCHIP and the PCHIP end correction.
    pub knots: usize,
    /// Standard deviation of the Gaussian time weight of [`Method::LocalRidge`], s (the
    /// frames within three of it train the fit).
    pub local_s: f64,
    /// The Gaussian's standard deviation is at least this many frames (at a low frame rate
    /// [`FillParams::local_s`] alone would leave too few rows).
    pub local_min_frames: f64,
    /// Standard deviation of the Gaussian time weight of [`Method::WideLocalRidge`], s (0:
    /// the method is not used).
    pub wide_local_s: f64,
    /// The wide Gaussian's standard deviation is at least this many frames.
    pub wide_local_min_frames: f64,
    /// How the regression's residual at the gap's ends is carried across it.
    pub end_correction: EndCorrection,
    /// With [`EndCorrection::Linear`]: the residual's correlation time, s (0: none, the
    /// straight line). Each end's residual then decays into the gap as the mean of an
    /// Ornstein–Uhlenbeck bridge, `r(t) = (r_a sinh((b − t)/τ) + r_b sinh((t − a)/τ)) /
    /// sinh((b − a)/τ)`: far from both ends the fill falls back to the regression.
    pub end_decay_s: f64,
    /// The decay time is at least this many frames: 0.2 s at 100 Hz (20 frames), 6 frames
    /// (0.6 s) at 10 Hz, where a knot's residual says more for longer (docs/results.md,
    /// issue #12, session 15).
    pub end_decay_min_frames: f64,
    /// The recording's own short steps taken out of what the fill reads: a run of frames
    /// that a marker's velocity jumps into and back out of by more than this many times its
    /// median change from one frame to the next (0: off).
    pub despike: f64,
    /// The longest such run, frames.
    pub despike_frames: usize,
    /// The longest toggle taken out of what the fill and `track --offline` read: a run found
    /// as [`FillParams::despike`]'s are but longer than [`FillParams::despike_frames`] (a
    /// reconstruction shifted for up to a second), taken out only where another marker
    /// toggles with it ([`FillParams::co_toggle_r2`]); the regressions would otherwise carry
    /// it into the markers that do not toggle with it.
    pub toggle_frames: usize,
    /// A marker's gap takes the toggles of the marker that toggles with it (the one whose
    /// toggles predict the marker's displacement at those frames best, leave-one-out R² at
    /// least this; above 1: off).
    pub co_toggle_r2: f64,
    /// Passes over the gaps (1–4): in each after the first, every gap during which another
    /// marker of the set was missing is filled again with the previous pass's fills of the
    /// other gaps as inputs
    /// ([`Filler::with_support`](crate::Filler::with_support)), so a digit hidden with its
    /// neighbour still has them.
    pub passes: usize,
    /// One method for every gap, or `None`: per gap the method that best reproduces
    /// [`FillParams::cv_windows`] observed stretches of the same length nearby.
    pub method: Option<Method>,
    /// Observed stretches per gap that the methods are tried on (0: no choice, the first of
    /// [`Method::ALL`] that can predict, and no error estimate).
    pub cv_windows: usize,
    /// The gaps' error estimates calibrated over the file's stretches by how the fill's
    /// error grows with the marker's move ([`crate::estimate`]); off: each gap's stretches'
    /// mean error alone.
    pub calibrate_estimates: bool,
    /// How far from the gap the stretches are looked for, s.
    pub cv_radius_s: f64,
    /// The stretches tried keep at least this far from the gap, s (a stretch right next to
    /// it would be tried with the gap's own hole beside it, which the gap's fill does not
    /// have).
    pub cv_gap_s: f64,
    /// Without [`FillParams::method`]: combine the methods ([`Method::Weighted`]) rather
    /// than keep the best alone.
    pub combine: bool,
    /// The power of the inverse error in the weights of [`Method::Weighted`].
    pub combine_power: f64,
    /// A method whose fill of the gap and of every stretch tried is exactly an earlier
    /// method's (in [`Method::ALL`] order) enters [`Method::Weighted`] once: e.g.
    /// [`Method::RidgeFrames`] is [`Method::Ridge`] when every input is seen throughout the
    /// gap, and would otherwise give the whole-file fit twice its weight.
    pub distinct_mix: bool,
    /// With [`FillParams::combine`] and three or more methods: their median (frame by
    /// frame and coordinate by coordinate, of the gap and of each stretch tried) enters
    /// [`Method::Weighted`] as one more member, weighted by its own error on the stretches
    /// like the others (a robust member where one method strays).
    pub median_member: bool,
    /// How much each method's weight also follows how well it reproduces, over the gap's own
    /// frames, the digit's other markers seen there (each hidden as the gap's marker is,
    /// the gap's marker not an input): the method's error on the nearby stretches times
    /// (its error there / the methods' geometric mean error there) to this power (0: the
    /// nearby stretches alone; the default 1 lowers the real recording's 100 Hz mean by
    /// about 1 %, docs/results.md, issue #12, sessions 10 and 11).
    pub partner_weight: f64,
    /// With [`FillParams::partner_weight`]: the other digits' markers seen throughout the
    /// gap and next to it are tried on the gap's frames too, each counted this much against
    /// the gap's digit's own other markers (0: those alone).
    pub partner_others: f64,
    /// At most this many partners per gap (0: every one): the gap's digit's own first,
    /// then the other digits' markers nearest the gap's marker.
    pub partner_max: usize,
    /// Which inputs of the regressions also enter with their quadratic terms (the joints'
    /// rotations make the coupling between markers curved).
    pub quadratic: Quadratic,
    /// A digit frame ([`Method::RidgeDigit`], [`Method::PchipDigit`]) is made from a
    /// phalanx marker whose path fits a sphere to this rms or better, mm (0: none).
    pub digit_frame_max_rms_mm: f64,
    /// Every regression of a marker with a digit frame fits it in that frame (not only
    /// [`Method::RidgeDigit`]).
    pub every_fit_in_digit_frame: bool,
    /// The calibrated model's chains ([`FillModel::new`]) for [`Method::ModelChain`]
    /// (`None`: the member is not used).
    #[serde(skip)]
    pub model: Option<Arc<FillModel>>,
    /// With [`FillParams::model`]: [`Method::ModelChain`] enters the mix.
    pub model_member: bool,
    /// [`Method::LocalRidgeWorld`] enters the mix.
    pub world_ridge: bool,
    /// Standard deviation of [`Method::LocalRidgeWorld`]'s Gaussian time weight, s (its
    /// inputs turn with the hand, so it wants more rows than the hand-frame fit's
    /// [`FillParams::local_s`]).
    pub world_local_s: f64,
    /// [`Method::LocalRidgeWorld`]'s Gaussian's standard deviation is at least this many
    /// frames: at 10 Hz, 5 s (its 14 inputs need rows; 100 Hz is unchanged, where 0.5 s is
    /// 50 frames; issue #12, session 18, docs/results.md).
    pub world_local_min_frames: f64,
    /// [`Method::SplineWorld`] enters the mix.
    pub world_spline: bool,
    /// [`Method::SplineWorld`] fills gaps up to this long only, s (a path in the world is
    /// a cubic over a short time only).
    pub world_max_s: f64,
    /// How strongly [`Method::ModelChain`]'s angles during a gap are held toward the PCHIP
    /// of the angles through both sides, mm² per rad² (against the squared distances of the
    /// digit's seen markers, mm²).
    pub model_prior: f64,
    /// [`Method::ModelChain`]'s angles during a gap stay within this of that PCHIP, rad
    /// (each angle): a fit to the seen markers that would leave it is taken for another
    /// branch of the chain, not the motion.
    pub model_reach: f64,
}

impl Default for FillParams {
    fn default() -> Self {
        FillParams {
            max_gap_s: 1.0,
            ridge_mm2: 0.02,
            min_extra_rows: 20,
            max_rows: 1000,
            smooth_s: 0.03,
            knot_line_s: 0.11,
            knot_line_span_s: 0.04,
            knots: 5,
            local_s: 0.3,
            local_min_frames: 0.0,
            wide_local_s: 1.5,
            wide_local_min_frames: 50.0,
            end_correction: EndCorrection::Linear,
            end_decay_s: 0.2,
            end_decay_min_frames: 6.0,
            despike: 15.0,
            despike_frames: 12,
            toggle_frames: 100,
            co_toggle_r2: 0.5,
            passes: 3,
            method: None,
            cv_windows: 4,
            calibrate_estimates: true,
            cv_radius_s: 10.0,
            cv_gap_s: 0.2,
            combine: true,
            combine_power: 3.0,
            distinct_mix: true,
            median_member: true,
            partner_weight: 1.0,
            partner_others: 1.0,
            partner_max: 3,
            quadratic: Quadratic::All,
            digit_frame_max_rms_mm: 3.0,
            every_fit_in_digit_frame: false,
            model: None,
            model_member: true,
            world_spline: true,
            world_ridge: true,
            world_local_s: 0.5,
            world_local_min_frames: 50.0,
            world_max_s: 0.35,
            model_prior: 300.0,
            model_reach: 0.25,
        }
    }
}

impl FillParams {
    /// The ridge penalty at `rate_hz`: [`FillParams::ridge_mm2`] · √(10 Hz / `rate_hz`),
    /// at most [`FillParams::ridge_mm2`] (0.0063 mm² at 100 Hz; issue #12, session 17,
    /// docs/results.md).
    pub fn ridge_at(&self, rate_hz: f64) -> f64 {
        self.ridge_mm2 * (10.0 / rate_hz).sqrt().min(1.0)
    }

    /// A one-line reason when a parameter is out of range.
    pub fn check(&self) -> Result<(), String> {
        if self.max_gap_s.is_nan() || self.max_gap_s < 0.0 {
            return Err(format!(
                "the longest gap to fill must be >= 0 s, got {}",
                self.max_gap_s
            ));
        }
        if !(self.ridge_mm2 >= 0.0 && self.ridge_mm2.is_finite()) {
            return Err(format!(
                "the ridge penalty must be finite and >= 0, got {}",
                self.ridge_mm2
            ));
        }
        if !(self.local_min_frames >= 0.0 && self.local_min_frames.is_finite()) {
            return Err(format!(
                "the local fit's least width must be >= 0 frames, got {}",
                self.local_min_frames
            ));
        }
        let finite = |x: f64| x >= 0.0 && x.is_finite();
        if !(finite(self.wide_local_s) && finite(self.wide_local_min_frames)) {
            return Err(format!(
                "the wide local fit's time scale must be finite and >= 0, got {} s, {} frames",
                self.wide_local_s, self.wide_local_min_frames
            ));
        }
        if !(self.cv_gap_s >= 0.0 && self.cv_gap_s.is_finite()) {
            return Err(format!(
                "the stretches' distance from the gap must be finite and >= 0 s, got {}",
                self.cv_gap_s
            ));
        }
        if !(self.partner_weight >= 0.0
            && self.partner_weight.is_finite()
            && self.partner_others >= 0.0
            && self.partner_others.is_finite())
        {
            return Err(format!(
                "the weights of the partners' error must be finite and >= 0, got {} and {}",
                self.partner_weight, self.partner_others
            ));
        }
        if !(self.local_s > 0.0 && self.local_s.is_finite()) {
            return Err(format!(
                "the local fit's time scale must be positive, got {} s",
                self.local_s
            ));
        }
        if !(self.cv_radius_s >= 0.0 && self.cv_radius_s.is_finite()) {
            return Err(format!(
                "the cross-validation radius must be >= 0 s, got {}",
                self.cv_radius_s
            ));
        }
        if !(self.end_decay_s >= 0.0 && self.end_decay_s.is_finite()) {
            return Err(format!(
                "the end residual's decay time must be finite and >= 0 s, got {}",
                self.end_decay_s
            ));
        }
        if !(self.end_decay_min_frames >= 0.0 && self.end_decay_min_frames.is_finite()) {
            return Err(format!(
                "the end residual's least decay time must be finite and >= 0 frames, got {}",
                self.end_decay_min_frames
            ));
        }
        if !(self.despike >= 0.0 && self.despike.is_finite()) {
            return Err(format!(
                "the least step taken out must be finite and >= 0 times the median, got {}",
                self.despike
            ));
        }
        if self.co_toggle_r2.is_nan() {
            return Err("the least R² of a partner's toggles must be a number, got NaN".into());
        }
        if !(1..=4).contains(&self.passes) {
            return Err(format!(
                "the passes over the gaps must be 1 to 4, got {}",
                self.passes
            ));
        }
        if self.model_reach.is_nan() || self.model_reach < 0.0 {
            return Err(format!(
                "the model member's reach must be >= 0 rad, got {}",
                self.model_reach
            ));
        }
        if !(self.model_prior > 0.0 && self.model_prior.is_finite()) {
            return Err(format!(
                "the model member's prior weight must be positive and finite, got {}",
                self.model_prior
            ));
        }
        self.check_smoothing()?;
        if self.knots == 0 {
            return Err("at least one knot each side of a gap".into());
        }
        Ok(())
    }

    /// [`FillParams::check`] of [`FillParams::smooth_s`].
    fn check_smoothing(&self) -> Result<(), String> {
        if [self.smooth_s, self.knot_line_s, self.knot_line_span_s]
            .iter()
            .all(|s| *s >= 0.0 && s.is_finite())
        {
            return Ok(());
        }
        Err(format!(
            "the fill's smoothing times must be finite and >= 0 s, got {}, {} and {}",
            self.smooth_s, self.knot_line_s, self.knot_line_span_s
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ridge_penalty_falls_with_the_square_root_of_the_frame_interval_above_10_hz() {
        let p = FillParams::default();
        assert_eq!(p.ridge_at(10.0), p.ridge_mm2);
        assert_eq!(p.ridge_at(2.5), p.ridge_mm2);
        assert!((p.ridge_at(100.0) - p.ridge_mm2 / 10f64.sqrt()).abs() < 1e-15);
        assert!(p.ridge_at(250.0) < p.ridge_at(100.0));
    }
}
