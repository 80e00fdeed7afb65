//! Judging one flight: the stability characterization (5.4) with the bounds of Table 5.1,
//! the safety sets of Definition 5.1, and the trinary indicator of Table 5.2.
//!
//! A [`TrialJudge`] is fed the flight sample by sample and keeps only running extremes and
//! the derivative sums of the final averaging window, so a campaign never stores
//! trajectories. It also says when a flight has diverged, so the trial can stop early.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The thesis's ten states, in Appendix B's order.
pub const STATE_NAMES: [&str; 10] = [
    "p", "q", "r", "V_TAS", "alpha", "beta", "phi", "theta", "psi", "h",
];

/// The names of the margin's Table 5.1 terms, one per state.
const DERIVATIVE_TERMS: [&str; 10] = [
    "derivative_p",
    "derivative_q",
    "derivative_r",
    "derivative_V_TAS",
    "derivative_alpha",
    "derivative_beta",
    "derivative_phi",
    "derivative_theta",
    "derivative_psi",
    "derivative_h",
];

const DEG: f64 = std::f64::consts::PI / 180.0;

/// Table 5.1: bounds on the state derivatives averaged over the last seconds of a flight,
/// SI units (rad/s² for p, q, r; m/s² for V; rad/s for the angles; m/s for h).
///
/// The thesis prints deg/s² for the angles too; the derivative of an angle is an angular
/// rate, so the 0.05 is read as deg/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StabilityBounds {
    /// `|mean(xdot_i)| <= bound[i]` over the window, per state.
    pub derivative_bound: [f64; 10],
    /// Length of the averaging window at the end of the flight, seconds (thesis: 5).
    pub window: f64,
}

impl Default for StabilityBounds {
    fn default() -> Self {
        let a = 0.05 * DEG;
        Self {
            derivative_bound: [a, a, a, 0.5, a, a, a, a, a, 10.0],
            window: 5.0,
        }
    }
}

/// The safe set `X_s` of Definition 5.1: limits a passenger aircraft keeps in normal
/// operation. The thesis names the quantities but not their values; the defaults are
/// documented choices (radians, g, metres), every one configurable.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyLimits {
    /// `|phi| <=` this (default 35 deg: the bank-angle protection of transport fly-by-wire
    /// normal laws; 30 deg is the usual operational limit).
    pub max_bank: f64,
    /// `theta >=` this (default -15 deg).
    pub min_pitch: f64,
    /// `theta <=` this (default +25 deg).
    pub max_pitch: f64,
    /// `alpha <=` this (default 14 deg, below the 747's stall angle of attack).
    pub max_alpha: f64,
    /// Load factor `n_z` in g: at least this (default 0).
    pub min_load_factor: f64,
    /// ... and at most this (default 2.5, the FAR 25.337 limit manoeuvring load factor).
    pub max_load_factor: f64,
    /// Largest altitude loss below the initial altitude, metres (default 300).
    pub max_altitude_loss: f64,
}

impl Default for SafetyLimits {
    fn default() -> Self {
        Self {
            max_bank: 35.0 * DEG,
            min_pitch: -15.0 * DEG,
            max_pitch: 25.0 * DEG,
            max_alpha: 14.0 * DEG,
            min_load_factor: 0.0,
            max_load_factor: 2.5,
            max_altitude_loss: 300.0,
        }
    }
}

/// Far outside any flight the controllers were designed for: the trial is declared
/// unstable at once and stops (Remark 5.2: states blowing off to infinity).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DivergenceLimits {
    /// `|p|, |q|, |r| <=` this, rad/s (default 1.5, about 86 deg/s).
    pub max_rate: f64,
    /// `|alpha|, |beta| <=` this, rad (default 45 deg).
    pub max_aero_angle: f64,
    /// `|phi|, |theta| <=` this, rad (default 90 deg).
    pub max_attitude: f64,
    /// Airspeed range, m/s (default 60..400).
    pub min_speed: f64,
    /// Its upper end, m/s (default 400).
    pub max_speed: f64,
    /// Altitude below which the flight has hit the ground, m (default 0).
    pub min_altitude: f64,
}

impl Default for DivergenceLimits {
    fn default() -> Self {
        Self {
            max_rate: 1.5,
            max_aero_angle: 45.0 * DEG,
            max_attitude: 90.0 * DEG,
            min_speed: 60.0,
            max_speed: 400.0,
            min_altitude: 0.0,
        }
    }
}

/// The growth test: a slowly growing mode keeps the averaged derivatives of Table 5.1 small
/// for hundreds of seconds (a heading mode doubling in 400 s passes them for about 2500 s), so
/// the judge also fits the growth rate of the weighted deviation from trim,
/// `ln ‖x - x_trim‖_W` against time by least squares, over the end of the flight. It runs
/// when the judge is given the trim and the weights ([`TrialJudge::with_reference`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GrowthTest {
    /// Length of the fitting window at the end of the flight, seconds (default 30; a shorter
    /// flight is fitted whole).
    pub window: f64,
    /// Unstable when the fitted rate exceeds this, 1/s (default 0: any growth).
    pub max_rate: f64,
    /// A deviation that has fallen below `floor` times the first sample's (or below `floor`
    /// itself, for a flight that starts at trim) has settled, whatever the sign of its (then
    /// roundoff) rate (default 1e-9).
    pub floor: f64,
}

impl Default for GrowthTest {
    fn default() -> Self {
        Self {
            window: 30.0,
            max_rate: 0.0,
            floor: 1e-9,
        }
    }
}

/// All the settings a judge needs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JudgeSettings {
    /// Table 5.1's bounds on the averaged derivatives (5.4).
    pub stability: StabilityBounds,
    /// The safe set of Definition 5.1.
    pub safety: SafetyLimits,
    /// Where a flight is declared diverged and stopped.
    pub divergence: DivergenceLimits,
    /// The growth-rate test of slowly unstable modes.
    pub growth: GrowthTest,
}

/// Table 5.2: the three classes of a flight (complete by definition, so not
/// `#[non_exhaustive]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Indicator {
    /// 1: stable by (5.4) and Table 5.1 (and the growth test), never outside the safe set.
    StableSafe = 1,
    /// 2: stable, but the safe set of Definition 5.1 was left at some time.
    StableUnsafe = 2,
    /// 3: unstable: a derivative beyond its bound, growth, divergence, or a flight that
    /// stopped before its averaging window.
    Unstable = 3,
}

impl Indicator {
    /// The value 1, 2 or 3 of Table 5.2.
    pub fn value(self) -> u8 {
        self as u8
    }
}

/// Why settings or a sample cannot be judged.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum JudgeError {
    /// The flight ends before the averaging window of (5.4) could start.
    #[error(
        "the flight lasts {final_time} s, shorter than the {window} s averaging window of (5.4)"
    )]
    FlightShorterThanWindow {
        /// The flight's length, s.
        final_time: f64,
        /// `stability.window`, s.
        window: f64,
    },
    /// A window, floor or Table 5.1 bound that must be positive and finite.
    #[error("{what} = {value} is not a positive finite number")]
    NotPositive {
        /// The setting (`"stability.window"`, `"derivative_q"`, `"growth.floor"`, ...).
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// `growth.max_rate` or a growth-test weight that is not finite (or a negative weight).
    #[error("{what} = {value} is not a finite number (a weight must be >= 0)")]
    NotFinite {
        /// `"growth.max_rate"`, or the state name of the weight.
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// A sample whose state or derivative vector is not the thesis's ten states.
    #[error("a sample has {found} states, the judge needs the thesis's 10 (p q r V alpha beta phi theta psi h)")]
    StateCount {
        /// The shorter of the two lengths given.
        found: usize,
    },
    /// A safety limit that is not finite or leaves a range without positive width.
    #[error("safety.{what} = {value}: the safe set needs finite limits with a positive scale (max_bank, max_alpha, max_altitude_loss > 0; min_pitch < max_pitch; min_load_factor < max_load_factor)")]
    BadLimit {
        /// The limit, or the half-width (`"max_pitch - min_pitch"`) that is not positive.
        what: &'static str,
        /// Its value (for a range, the half-width).
        value: f64,
    },
}

/// What a judge concluded about one flight; every number needed to recompute the verdict
/// with other limits is kept (extremes, window means).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialVerdict {
    /// Table 5.2's class of the flight.
    pub indicator: Indicator,
    /// Mean of each state derivative over the final window (SI units), Table 5.1 order;
    /// `None` when the flight stopped before the window.
    pub mean_derivative: Option<[f64; 10]>,
    /// Index into [`STATE_NAMES`] of the state furthest beyond its bound (relative), if any.
    pub worst_derivative_state: Option<usize>,
    /// First time the safe set was left, and which limit (e.g. "bank").
    pub first_unsafe: Option<(f64, String)>,
    /// Time the flight diverged and why; the flight stopped there.
    pub diverged: Option<(f64, String)>,
    /// Extremes over the flight up to divergence; `None` if no sample was judged.
    pub extremes: Option<Extremes>,
    /// Time of the last sample judged.
    pub end_time: f64,
    /// The fitted growth rate of the weighted deviation from trim over the growth window
    /// (1/s); `None` without a reference or before the window.
    pub growth_rate: Option<f64>,
    /// The deviation settled below the growth test's floor (its rate is then roundoff).
    pub settled: bool,
    /// The robustness margin ([`TrialJudge::verdict`]): at least 0 exactly when the indicator
    /// is 1 (0 only for a flight on a limit, which the judge counts as inside), negative for
    /// 2 and 3.
    pub margin: f64,
    /// The term of the margin that is smallest (`bank`, `min_pitch`, `derivative_h`,
    /// `growth`, `diverged`, ...).
    pub margin_term: String,
}

/// Extremes of the safety quantities over a flight (radians, g, metres).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Extremes {
    /// `max |phi|`, rad.
    pub max_abs_bank: f64,
    /// `min theta`, rad.
    pub min_pitch: f64,
    /// `max theta`, rad.
    pub max_pitch: f64,
    /// `max alpha`, rad.
    pub max_alpha: f64,
    /// Smallest load factor `n_z`, g.
    pub min_load_factor: f64,
    /// Largest load factor `n_z`, g.
    pub max_load_factor: f64,
    /// Largest drop below the first sample's altitude, m (0 if it never went below).
    pub max_altitude_loss: f64,
}

/// Whether a flight should go on after a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Continue {
    /// Not diverged: feed the next sample.
    Yes,
    /// Diverged: stop the simulation, the verdict is already [`Indicator::Unstable`].
    Stop,
}

/// A streaming judge for one flight of known length.
#[derive(Debug, Clone)]
pub struct TrialJudge {
    settings: JudgeSettings,
    window_start: f64,
    initial_altitude: Option<f64>,
    derivative_sum: [f64; 10],
    window_samples: u64,
    first_unsafe: Option<(f64, String)>,
    diverged: Option<(f64, String)>,
    max_abs_bank: f64,
    min_pitch: f64,
    max_pitch: f64,
    max_alpha: f64,
    min_load_factor: f64,
    max_load_factor: f64,
    max_altitude_loss: f64,
    end_time: f64,
    final_time: f64,
    scales: SafetyScales,
    growth: Option<GrowthFit>,
}

/// What each safety term of the margin is divided by: the one-sided limits by themselves,
/// the two-sided ones by their half-width (the distance from the middle of the range to
/// either end).
#[derive(Debug, Clone, Copy)]
struct SafetyScales {
    bank: f64,
    pitch: f64,
    alpha: f64,
    load_factor: f64,
    altitude_loss: f64,
}

impl SafetyScales {
    fn of(s: &SafetyLimits) -> Result<Self, JudgeError> {
        let positive = |what, value: f64| {
            if value > 0.0 && value.is_finite() {
                Ok(value)
            } else {
                Err(JudgeError::BadLimit { what, value })
            }
        };
        for (what, v) in [
            ("min_pitch", s.min_pitch),
            ("max_pitch", s.max_pitch),
            ("min_load_factor", s.min_load_factor),
            ("max_load_factor", s.max_load_factor),
        ] {
            if !v.is_finite() {
                return Err(JudgeError::BadLimit { what, value: v });
            }
        }
        Ok(Self {
            bank: positive("max_bank", s.max_bank)?,
            pitch: positive("max_pitch - min_pitch", 0.5 * (s.max_pitch - s.min_pitch))?,
            alpha: positive("max_alpha", s.max_alpha)?,
            load_factor: positive(
                "max_load_factor - min_load_factor",
                0.5 * (s.max_load_factor - s.min_load_factor),
            )?,
            altitude_loss: positive("max_altitude_loss", s.max_altitude_loss)?,
        })
    }
}

/// The reference of the growth test and its running least-squares sums.
#[derive(Debug, Clone)]
struct GrowthFit {
    reference: [f64; 10],
    weights: [f64; 10],
    start: f64,
    first: Option<f64>,
    last: f64,
    n: f64,
    st: f64,
    stt: f64,
    sy: f64,
    sty: f64,
}

impl GrowthFit {
    fn deviation(&self, x: &[f64]) -> f64 {
        x.iter()
            .zip(&self.reference)
            .zip(&self.weights)
            .map(|((x, r), w)| w * (x - r) * (x - r))
            .sum::<f64>()
            .sqrt()
    }

    fn add(&mut self, t: f64, x: &[f64]) {
        let d = self.deviation(x);
        self.first.get_or_insert(d);
        self.last = d;
        if t >= self.start {
            let y = d.max(f64::MIN_POSITIVE).ln();
            self.n += 1.0;
            self.st += t;
            self.stt += t * t;
            self.sy += y;
            self.sty += t * y;
        }
    }

    /// The least-squares slope of `ln d` against `t` (needs two samples).
    fn rate(&self) -> Option<f64> {
        let den = self.n * self.stt - self.st * self.st;
        (self.n >= 2.0 && den > 0.0).then(|| (self.n * self.sty - self.st * self.sy) / den)
    }
}

impl TrialJudge {
    /// A judge for a flight ending at `final_time` seconds.
    pub fn new(settings: JudgeSettings, final_time: f64) -> Result<Self, JudgeError> {
        let window = settings.stability.window;
        if !(window > 0.0 && window.is_finite()) {
            return Err(JudgeError::NotPositive {
                what: "stability.window",
                value: window,
            });
        }
        if !(final_time.is_finite() && final_time >= window) {
            return Err(JudgeError::FlightShorterThanWindow { final_time, window });
        }
        if let Some((i, b)) = settings
            .stability
            .derivative_bound
            .iter()
            .enumerate()
            .find(|(_, b)| !(**b > 0.0 && b.is_finite()))
        {
            return Err(JudgeError::NotPositive {
                what: DERIVATIVE_TERMS[i],
                value: *b,
            });
        }
        let scales = SafetyScales::of(&settings.safety)?;
        Ok(Self {
            settings,
            window_start: final_time - window,
            initial_altitude: None,
            derivative_sum: [0.0; 10],
            window_samples: 0,
            first_unsafe: None,
            diverged: None,
            max_abs_bank: 0.0,
            min_pitch: f64::INFINITY,
            max_pitch: f64::NEG_INFINITY,
            max_alpha: f64::NEG_INFINITY,
            min_load_factor: f64::INFINITY,
            max_load_factor: f64::NEG_INFINITY,
            max_altitude_loss: 0.0,
            end_time: 0.0,
            final_time,
            scales,
            growth: None,
        })
    }

    /// Switches the growth test on: the deviation from `reference` (the trim, absolute
    /// states) weighted by `weights` (the LQR's `Q` diagonal), over the last
    /// `growth.window` seconds of a flight ending at `final_time` (the whole flight when it is
    /// shorter).
    pub fn with_reference(
        mut self,
        reference: [f64; 10],
        weights: [f64; 10],
        final_time: f64,
    ) -> Result<Self, JudgeError> {
        let g = self.settings.growth;
        if !(g.window > 0.0 && g.window.is_finite()) {
            return Err(JudgeError::NotPositive {
                what: "growth.window",
                value: g.window,
            });
        }
        if !(g.floor > 0.0 && g.floor.is_finite()) {
            return Err(JudgeError::NotPositive {
                what: "growth.floor",
                value: g.floor,
            });
        }
        if !g.max_rate.is_finite() {
            return Err(JudgeError::NotFinite {
                what: "growth.max_rate",
                value: g.max_rate,
            });
        }
        if let Some((i, w)) = weights
            .iter()
            .enumerate()
            .find(|(_, w)| !(**w >= 0.0 && w.is_finite()))
        {
            return Err(JudgeError::NotFinite {
                what: STATE_NAMES[i],
                value: *w,
            });
        }
        self.growth = Some(GrowthFit {
            reference,
            weights,
            // A flight shorter than the window is fitted whole.
            start: (final_time - g.window).max(0.0),
            first: None,
            last: 0.0,
            n: 0.0,
            st: 0.0,
            stt: 0.0,
            sy: 0.0,
            sty: 0.0,
        });
        Ok(self)
    }

    /// One sample: time, the ten thesis states `x`, their derivatives `xdot`, and the load
    /// factor `n_z` in g. The first sample's altitude is the reference for altitude loss.
    pub fn observe(
        &mut self,
        t: f64,
        x: &[f64],
        xdot: &[f64],
        load_factor: f64,
    ) -> Result<Continue, JudgeError> {
        if x.len() != 10 || xdot.len() != 10 {
            return Err(JudgeError::StateCount {
                found: x.len().min(xdot.len()),
            });
        }
        if self.diverged.is_some() {
            return Ok(Continue::Stop);
        }
        self.end_time = t;
        let (phi, theta, alpha, h) = (x[6], x[7], x[4], x[9]);
        let h0 = *self.initial_altitude.get_or_insert(h);
        if let Some(reason) = self.divergence(x, xdot, load_factor) {
            self.diverged = Some((t, reason.to_string()));
            return Ok(Continue::Stop);
        }
        self.max_abs_bank = self.max_abs_bank.max(phi.abs());
        self.min_pitch = self.min_pitch.min(theta);
        self.max_pitch = self.max_pitch.max(theta);
        self.max_alpha = self.max_alpha.max(alpha);
        self.min_load_factor = self.min_load_factor.min(load_factor);
        self.max_load_factor = self.max_load_factor.max(load_factor);
        self.max_altitude_loss = self.max_altitude_loss.max(h0 - h);
        if self.first_unsafe.is_none() {
            let s = &self.settings.safety;
            let violated = if phi.abs() > s.max_bank {
                Some("bank")
            } else if theta < s.min_pitch || theta > s.max_pitch {
                Some("pitch")
            } else if alpha > s.max_alpha {
                Some("angle_of_attack")
            } else if !(s.min_load_factor..=s.max_load_factor).contains(&load_factor) {
                Some("load_factor")
            } else if h0 - h > s.max_altitude_loss {
                Some("altitude_loss")
            } else {
                None
            };
            if let Some(what) = violated {
                self.first_unsafe = Some((t, what.to_string()));
            }
        }
        if let Some(g) = self.growth.as_mut() {
            g.add(t, x);
        }
        if t >= self.window_start {
            for (sum, d) in self.derivative_sum.iter_mut().zip(xdot) {
                *sum += d;
            }
            self.window_samples += 1;
        }
        Ok(Continue::Yes)
    }

    fn divergence(&self, x: &[f64], xdot: &[f64], load_factor: f64) -> Option<&'static str> {
        let d = &self.settings.divergence;
        if x.iter().chain(xdot).any(|v| !v.is_finite()) || !load_factor.is_finite() {
            return Some("non-finite state");
        }
        if x[..3].iter().any(|w| w.abs() > d.max_rate) {
            return Some("angular rate");
        }
        if x[4].abs() > d.max_aero_angle || x[5].abs() > d.max_aero_angle {
            return Some("aerodynamic angle");
        }
        if x[6].abs() > d.max_attitude || x[7].abs() > d.max_attitude {
            return Some("attitude");
        }
        if x[3] < d.min_speed || x[3] > d.max_speed {
            return Some("airspeed");
        }
        if x[9] < d.min_altitude {
            return Some("altitude");
        }
        None
    }

    /// The verdict. A flight that never reached its averaging window (it stopped early) is
    /// unstable.
    ///
    /// The margin is the smallest of these terms, each dimensionless, positive inside its
    /// limit, 0 on it and negative beyond (docs/montecarlo.md):
    /// - safety, over the whole flight: `(max_bank - max|phi|) / max_bank`,
    ///   `(min theta - min_pitch) / w_theta` and `(max_pitch - max theta) / w_theta`,
    ///   `(max_alpha - max alpha) / max_alpha`, the load factor like the pitch,
    ///   `(max_altitude_loss - loss) / max_altitude_loss` (`w` the half-width of a two-sided
    ///   range);
    /// - Table 5.1, for a flight that reached its window: `1 - |mean xdot_i| / bound_i`;
    /// - the growth test, when it ran and the deviation has not settled:
    ///   `(max_rate - rate) * T_fit`, the e-foldings the deviation may still grow over the
    ///   fitting window before the test fails;
    /// - a flight that diverged or stopped before its window: `-(T - t_end) / T`, the share
    ///   of the flight lost (at least 2^-52, so that it is negative).
    pub fn verdict(&self) -> TrialVerdict {
        let mut worst: Option<(usize, f64)> = None;
        let stable_window = self.window_samples > 0 && self.diverged.is_none();
        let mut margin = (f64::INFINITY, "none");
        let mut term = |value: f64, name: &'static str| {
            if value < margin.0 {
                margin = (value, name);
            }
        };
        let mean = (self.window_samples > 0).then(|| {
            let mut mean = [0.0; 10];
            for (i, m) in mean.iter_mut().enumerate() {
                *m = self.derivative_sum[i] / self.window_samples as f64;
                let ratio = m.abs() / self.settings.stability.derivative_bound[i];
                if ratio > 1.0 && worst.is_none_or(|(_, r)| ratio > r) {
                    worst = Some((i, ratio));
                }
                if stable_window {
                    term(1.0 - ratio, DERIVATIVE_TERMS[i]);
                }
            }
            mean
        });
        let growth_rate = self.growth.as_ref().and_then(GrowthFit::rate);
        let settled = self
            .growth
            .as_ref()
            .and_then(|g| {
                g.first
                    .map(|d0| g.last <= self.settings.growth.floor * d0.max(1.0))
            })
            .unwrap_or(false);
        let max_rate = self.settings.growth.max_rate;
        let growing = !settled && growth_rate.is_some_and(|r| r > max_rate);
        if let (false, Some(rate), Some(g)) = (settled, growth_rate, self.growth.as_ref()) {
            term((max_rate - rate) * (self.final_time - g.start), "growth");
        }
        if !stable_window {
            let lost = ((self.final_time - self.end_time) / self.final_time).max(f64::EPSILON);
            term(
                -lost,
                if self.diverged.is_some() {
                    "diverged"
                } else {
                    "incomplete"
                },
            );
        }
        let extremes = self.min_pitch.is_finite().then_some(Extremes {
            max_abs_bank: self.max_abs_bank,
            min_pitch: self.min_pitch,
            max_pitch: self.max_pitch,
            max_alpha: self.max_alpha,
            min_load_factor: self.min_load_factor,
            max_load_factor: self.max_load_factor,
            max_altitude_loss: self.max_altitude_loss,
        });
        if let Some(e) = &extremes {
            let (s, w) = (&self.settings.safety, &self.scales);
            term((s.max_bank - e.max_abs_bank) / w.bank, "bank");
            term((e.min_pitch - s.min_pitch) / w.pitch, "min_pitch");
            term((s.max_pitch - e.max_pitch) / w.pitch, "max_pitch");
            term((s.max_alpha - e.max_alpha) / w.alpha, "angle_of_attack");
            term(
                (e.min_load_factor - s.min_load_factor) / w.load_factor,
                "min_load_factor",
            );
            term(
                (s.max_load_factor - e.max_load_factor) / w.load_factor,
                "max_load_factor",
            );
            term(
                (s.max_altitude_loss - e.max_altitude_loss) / w.altitude_loss,
                "altitude_loss",
            );
        }
        let stable = stable_window && worst.is_none() && !growing;
        let indicator = if !stable {
            Indicator::Unstable
        } else if self.first_unsafe.is_some() {
            Indicator::StableUnsafe
        } else {
            Indicator::StableSafe
        };
        TrialVerdict {
            indicator,
            mean_derivative: mean,
            worst_derivative_state: worst.map(|(i, _)| i),
            first_unsafe: self.first_unsafe.clone(),
            diverged: self.diverged.clone(),
            extremes,
            end_time: self.end_time,
            growth_rate,
            settled,
            margin: margin.0,
            margin_term: margin.1.to_string(),
        }
    }
}

/// Whether a margin and an indicator say the same thing: `margin >= 0` exactly for a flight
/// that is stable and safe.
pub fn margin_agrees(margin: f64, indicator: Indicator) -> bool {
    margin.is_finite() && ((margin >= 0.0) == (indicator == Indicator::StableSafe))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A trim-like state at 8000 m and 237.5 m/s.
    fn level() -> [f64; 10] {
        [0.0, 0.0, 0.0, 237.5, 0.03, 0.0, 0.0, 0.03, 0.0, 8000.0]
    }

    fn fly(judge: &mut TrialJudge, duration: f64, f: impl Fn(f64) -> ([f64; 10], [f64; 10], f64)) {
        let dt = 0.01;
        let steps = (duration / dt).round() as usize;
        for k in 0..=steps {
            let t = k as f64 * dt;
            let (x, xdot, nz) = f(t);
            if judge.observe(t, &x, &xdot, nz).unwrap() == Continue::Stop {
                break;
            }
        }
    }

    #[test]
    fn one_hand_made_flight_of_each_class() {
        let settings = JudgeSettings::default();
        // 1: a damped bank excursion of 10 deg that settles.
        let mut j = TrialJudge::new(settings, 60.0).unwrap();
        fly(&mut j, 60.0, |t| {
            let mut x = level();
            let mut xd = [0.0; 10];
            x[6] = 10.0 * DEG * (-0.2 * t).exp();
            xd[6] = -0.2 * x[6];
            (x, xd, 1.0)
        });
        let v = j.verdict();
        assert_eq!(v.indicator, Indicator::StableSafe, "{v:?}");
        assert!((v.extremes.unwrap().max_abs_bank - 10.0 * DEG).abs() < 1e-12);

        // 2: the same shape with a 50 deg bank excursion: settles, but leaves the safe set.
        let mut j = TrialJudge::new(settings, 60.0).unwrap();
        fly(&mut j, 60.0, |t| {
            let mut x = level();
            let mut xd = [0.0; 10];
            x[6] = 50.0 * DEG * (-0.2 * t).exp();
            xd[6] = -0.2 * x[6];
            (x, xd, 1.0)
        });
        let v = j.verdict();
        assert_eq!(v.indicator, Indicator::StableUnsafe);
        assert_eq!(v.first_unsafe, Some((0.0, "bank".to_string())));

        // 3: a slow steady climb of 15 m/s: bounded, safe, but hdot stays above 10 m/s.
        let mut j = TrialJudge::new(settings, 60.0).unwrap();
        fly(&mut j, 60.0, |t| {
            let mut x = level();
            let mut xd = [0.0; 10];
            x[9] += 15.0 * t;
            xd[9] = 15.0;
            (x, xd, 1.0)
        });
        let v = j.verdict();
        assert_eq!(v.indicator, Indicator::Unstable);
        assert_eq!(v.worst_derivative_state, Some(9));
        assert!((v.mean_derivative.unwrap()[9] - 15.0).abs() < 1e-12);

        // 3 by divergence: a roll rate growing without bound stops the flight early.
        let mut j = TrialJudge::new(settings, 60.0).unwrap();
        fly(&mut j, 60.0, |t| {
            let mut x = level();
            let mut xd = [0.0; 10];
            x[0] = 0.01 * (0.5 * t).exp();
            xd[0] = 0.5 * x[0];
            (x, xd, 1.0)
        });
        let v = j.verdict();
        assert_eq!(v.indicator, Indicator::Unstable);
        let (t, why) = v.diverged.unwrap();
        assert_eq!(why, "angular rate");
        // 0.01 e^{0.5 t} = 1.5 at t = 2 ln(150) = 10.02 s.
        assert!((t - 10.02).abs() < 0.011, "diverged at {t}");
        assert!(v.end_time < 10.1);
    }

    #[test]
    fn a_slowly_growing_heading_is_unstable_and_a_decaying_one_is_not() {
        let settings = JudgeSettings::default();
        let weights = [1.0; 10];
        // psi = 1e-3 e^{r t}: r = +0.0017 1/s (the heading mode of a gain designed on the
        // printed engine columns) passes Table 5.1 (psidot = 1.7e-6 e^{r t} rad/s) but not the
        // growth test; r = -0.04 passes both; r = +0.0017 of a deviation that has settled
        // below the floor is roundoff, not growth.
        for (rate, start, expect) in [
            (0.0017, 1e-3, Indicator::Unstable),
            (-0.04, 1e-3, Indicator::StableSafe),
            (0.0017, 1e-15, Indicator::StableSafe),
        ] {
            let mut j = TrialJudge::new(settings, 120.0)
                .unwrap()
                .with_reference(level(), weights, 120.0)
                .unwrap();
            fly(&mut j, 120.0, |t| {
                let mut x = level();
                let mut xd = [0.0; 10];
                // The settled case starts at 1 and falls to `start` at once.
                x[8] = if start < 1e-9 && t > 0.0 {
                    start * (rate * t).exp()
                } else if start < 1e-9 {
                    1.0
                } else {
                    start * (rate * t).exp()
                };
                xd[8] = rate * x[8];
                (x, xd, 1.0)
            });
            let v = j.verdict();
            assert_eq!(v.indicator, expect, "rate {rate}: {v:?}");
            if start >= 1e-9 {
                let fitted = v.growth_rate.unwrap();
                assert!((fitted - rate).abs() < 1e-9, "fitted {fitted} for {rate}");
            } else {
                assert!(v.settled);
            }
            assert!(
                v.worst_derivative_state.is_none(),
                "Table 5.1 passes: {v:?}"
            );
        }
        // Without a reference the growth test does not run.
        let mut j = TrialJudge::new(settings, 120.0).unwrap();
        fly(&mut j, 120.0, |t| {
            let mut x = level();
            x[8] = 1e-3 * (0.0017 * t).exp();
            (x, [0.0; 10], 1.0)
        });
        assert_eq!(j.verdict().growth_rate, None);
        assert!(TrialJudge::new(settings, 120.0)
            .unwrap()
            .with_reference(level(), [-1.0; 10], 120.0)
            .is_err());
    }

    #[test]
    fn bad_settings_and_samples_are_refused() {
        let e = TrialJudge::new(JudgeSettings::default(), 3.0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "the flight lasts 3 s, shorter than the 5 s averaging window of (5.4)"
        );
        let mut j = TrialJudge::new(JudgeSettings::default(), 10.0).unwrap();
        assert_eq!(
            j.observe(0.0, &[0.0; 9], &[0.0; 10], 1.0),
            Err(JudgeError::StateCount { found: 9 })
        );
    }

    /// Flies a damped excursion of one quantity and returns the verdict.
    fn excursion(
        settings: JudgeSettings,
        f: impl Fn(f64, &mut [f64; 10], &mut f64),
    ) -> TrialVerdict {
        let mut j = TrialJudge::new(settings, 60.0).unwrap();
        fly(&mut j, 60.0, |t| {
            let mut x = level();
            let mut nz = 1.0;
            f((-0.5 * t).exp(), &mut x, &mut nz);
            (x, [0.0; 10], nz)
        });
        j.verdict()
    }

    #[test]
    fn the_margin_of_flights_just_inside_and_just_outside_each_limit() {
        let settings = JudgeSettings::default();
        let s = settings.safety;
        let level_theta = level()[7];
        let level_alpha = level()[4];
        // (term, how far a unit push goes past trim, the push that reaches the limit, the
        // margin per unit of push beyond it); e = exp(-0.5 t) is 1 at t = 0.
        type Push = fn(f64, f64, &mut [f64; 10], &mut f64);
        let cases: [(&str, f64, f64, Push); 7] = [
            ("bank", s.max_bank, s.max_bank, |a, e, x, _| x[6] = a * e),
            (
                "min_pitch",
                level_theta - s.min_pitch,
                0.5 * (s.max_pitch - s.min_pitch),
                |a, e, x, _| x[7] -= a * e,
            ),
            (
                "max_pitch",
                s.max_pitch - level_theta,
                0.5 * (s.max_pitch - s.min_pitch),
                |a, e, x, _| x[7] += a * e,
            ),
            (
                "angle_of_attack",
                s.max_alpha - level_alpha,
                s.max_alpha,
                |a, e, x, _| x[4] += a * e,
            ),
            (
                "min_load_factor",
                1.0 - s.min_load_factor,
                1.25,
                |a, e, _, nz| *nz -= a * e,
            ),
            (
                "max_load_factor",
                s.max_load_factor - 1.0,
                1.25,
                |a, e, _, nz| *nz += a * e,
            ),
            (
                "altitude_loss",
                s.max_altitude_loss,
                s.max_altitude_loss,
                |a, e, x, _| x[9] -= a * (1.0 - e),
            ),
        ];
        for (name, reach, scale, push) in cases {
            for (factor, expect) in [
                (0.99, Indicator::StableSafe),
                (1.01, Indicator::StableUnsafe),
            ] {
                let a = reach * factor;
                let v = excursion(settings, |e, x, nz| push(a, e, x, nz));
                assert_eq!(v.indicator, expect, "{name} x {factor}: {v:?}");
                assert_eq!(v.margin_term, name, "{name} x {factor}: {v:?}");
                // The flight reaches `a` (at t = 0, or as t -> inf for the altitude, where
                // 1 - e^{-30} leaves 1e-13 of the push).
                let want = (reach - a) / scale;
                assert!(
                    (v.margin - want).abs() < 1e-9 * reach.max(1.0),
                    "{name} x {factor}: margin {} want {want}",
                    v.margin
                );
                assert!(margin_agrees(v.margin, v.indicator));
            }
        }
        // A flight at trim: the smallest distance is the load factor's (1 g is 0.8 of the
        // half-width 1.25 g from either end), then the pitch.
        let v = excursion(settings, |_, _, _| {});
        assert_eq!(v.indicator, Indicator::StableSafe);
        assert!((v.margin - 0.8).abs() < 1e-12, "{v:?}");
        assert_eq!(v.margin_term, "min_load_factor");
    }

    #[test]
    fn the_margin_of_the_stability_tests() {
        let settings = JudgeSettings::default();
        // Table 5.1: a steady climb at 9.9 and 10.1 m/s against the 10 m/s bound.
        for (climb, expect) in [(9.9, Indicator::StableSafe), (10.1, Indicator::Unstable)] {
            let mut j = TrialJudge::new(settings, 20.0).unwrap();
            fly(&mut j, 20.0, |t| {
                let mut x = level();
                let mut xd = [0.0; 10];
                x[9] += climb * t;
                xd[9] = climb;
                (x, xd, 1.0)
            });
            let v = j.verdict();
            assert_eq!(v.indicator, expect);
            assert_eq!(v.margin_term, "derivative_h");
            assert!((v.margin - (1.0 - climb / 10.0)).abs() < 1e-12, "{v:?}");
            assert!(margin_agrees(v.margin, v.indicator));
        }
        // The growth test: psi = 1e-3 e^{r t} over 120 s, fitted over the last 30 s, against
        // max_rate = 0.001: the margin is (0.001 - r) * 30.
        let growth = GrowthTest {
            max_rate: 0.001,
            ..GrowthTest::default()
        };
        let settings = JudgeSettings { growth, ..settings };
        for (rate, expect) in [
            (0.0009, Indicator::StableSafe),
            (0.0011, Indicator::Unstable),
        ] {
            let mut j = TrialJudge::new(settings, 120.0)
                .unwrap()
                .with_reference(level(), [1.0; 10], 120.0)
                .unwrap();
            fly(&mut j, 120.0, |t| {
                let mut x = level();
                x[8] = 1e-3 * (rate * t).exp();
                (x, [0.0; 10], 1.0)
            });
            let v = j.verdict();
            assert_eq!(v.indicator, expect, "{v:?}");
            assert_eq!(v.margin_term, "growth");
            assert!((v.margin - (0.001 - rate) * 30.0).abs() < 1e-9, "{v:?}");
            assert!(margin_agrees(v.margin, v.indicator));
        }
        // Divergence at t = 10.02 s of a 60 s flight: the margin is -(60 - t_div) / 60.
        let mut j = TrialJudge::new(JudgeSettings::default(), 60.0).unwrap();
        fly(&mut j, 60.0, |t| {
            let mut x = level();
            x[0] = 0.01 * (0.5 * t).exp();
            (x, [0.0; 10], 1.0)
        });
        let v = j.verdict();
        let (t_div, _) = v.diverged.clone().unwrap();
        assert_eq!(v.margin_term, "diverged");
        assert!((v.margin + (60.0 - t_div) / 60.0).abs() < 1e-12, "{v:?}");
        assert!(margin_agrees(v.margin, v.indicator));
        // A flight that stopped before its window, without diverging.
        let mut j = TrialJudge::new(JudgeSettings::default(), 60.0).unwrap();
        fly(&mut j, 30.0, |_| (level(), [0.0; 10], 1.0));
        let v = j.verdict();
        assert_eq!(
            (v.indicator, v.margin_term.as_str()),
            (Indicator::Unstable, "incomplete")
        );
        assert!((v.margin + 0.5).abs() < 1e-12);
        // Limits without a positive scale are refused.
        let mut bad = JudgeSettings::default();
        bad.safety.min_pitch = bad.safety.max_pitch;
        assert!(matches!(
            TrialJudge::new(bad, 60.0),
            Err(JudgeError::BadLimit {
                what: "max_pitch - min_pitch",
                ..
            })
        ));
    }
}
