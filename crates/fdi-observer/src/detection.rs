//! Threshold logic (3.8) with several levels and hysteresis, the fault-intensity estimate,
//! and the isolation verdicts they produce together.
//!
//! Per monitored actuator `i`:
//! 1. The residual `r_i` is low-passed (time constant `filter_time_constant`, to keep the
//!    measurement noise that `α B⁺ C⁺` amplifies below the thresholds); call it `r̄_i`.
//! 2. [`ThresholdLogic`]: level `j` is raised when `|r̄_i| >= T_ij` has held for
//!    `persistence` seconds, and released when `|r̄_i| < release_ratio * T_ij` (hysteresis).
//!    Each raise to a level higher than any reached before is a detection; the first one
//!    (or any before the actuator has an estimated verdict) starts an isolation.
//! 3. [`IntensityEstimator`]: for a loss of effectiveness `f_a = -ε u`, Theorem 1 gives
//!    `r = -ε ū` with `ū = α ∫ e^{-α(t-τ)} u(τ) dτ` the commanded input through the same
//!    `α` filter. `ε̂` is the least-squares fit of the raw `r` on `ū` over the last `window`
//!    seconds, using only samples where `|ū| >= min_input` (Remark 3.2: when `u` is small the
//!    residual says nothing about `ε`). Raw rather than filtered `r`: the fit averages the
//!    noise anyway, and the residual filter's slow response to the onset would bias it.
//! 4. The isolation verdict for a detection rests on samples taken after it: the estimator
//!    is cleared `settle_time` after the detection (the filters' response to the fault onset
//!    has then died out; `r = -ε ū` holds only once it has, since `ū` has been filtered all
//!    along and `r` only since the onset) and the verdict is issued one `window` later, or
//!    later if the input was too small, giving up `max_isolation_wait` after the detection. After a verdict, an estimate that stays more
//!    than `escalation_margin` above the last verdict's for a whole window is a new
//!    detection (a worsening fault, e.g. rudder 20 % then 80 %).
//! 5. [`AdaptiveThreshold`] (optional): the levels grow with the size of the signals the
//!    model mismatch scales with, `J_ij(t) = γ_i (T_ij + k_x s_x(t) + k_u s_u(t))`, `s_x`
//!    and `s_u` first-order filtered weighted norms of the measured state and the commanded
//!    input (deviations), `γ_i` a per-channel factor (1, or what a calibration set). The
//!    residual of a linear observer on a plant that is not the model is
//!    `α B_S⁺ C⁺ ∫ e^{-α(t-τ)} (Δf(x, u)) dτ`, and the mismatch `Δf` of a smooth plant about
//!    its trim is bounded by a multiple of `|x| + |u|` near it: a fixed level either alarms
//!    in every large transient or misses every fault in a quiet flight.

use crate::FdiError;
use serde::Serialize;
use std::collections::VecDeque;

/// The thresholds of one actuator.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ThresholdLevels {
    /// `T_i1 < T_i2 < ...`, in the residual's unit (the input's unit).
    pub levels: Vec<f64>,
    /// A raised level is released below `release_ratio * T` (in `(0, 1]`).
    pub release_ratio: f64,
    /// `|r̄| >= T` must hold this long (s) before the level is raised.
    pub persistence: f64,
}

/// Everything the detector needs besides the thresholds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DetectorSettings {
    /// Time constant (s) of the first-order residual filter; 0 = none.
    pub filter_time_constant: f64,
    /// Least-squares window (s) of the intensity estimate.
    pub window: f64,
    /// Samples with `|ū| < min_input` are ignored by the estimate.
    pub min_input: f64,
    /// Fraction of the window that must be informative for an estimate.
    pub min_informative_fraction: f64,
    /// Time (s) after a detection before the estimator starts collecting (let the filter
    /// transients of the onset die out: about `3 max(τ, 1/α)`).
    pub settle_time: f64,
    /// A verdict waits at most this long (s) after its detection for an estimate.
    pub max_isolation_wait: f64,
    /// Estimate rise above the last verdict that counts as a worsening fault.
    pub escalation_margin: f64,
}

impl Default for DetectorSettings {
    fn default() -> Self {
        Self {
            filter_time_constant: 0.2,
            window: 1.0,
            min_input: 1e-3,
            min_informative_fraction: 0.5,
            settle_time: 0.6,
            max_isolation_wait: 10.0,
            escalation_margin: 0.1,
        }
    }
}

/// The part of the thresholds that follows the signals the model mismatch scales with:
/// every level `T_ij` of channel `i` becomes `γ_i (T_ij + k_x s_x(t) + k_u s_u(t))` with
/// `s_x = F[‖W_x x‖₂]`, `s_u = F[‖W_u u‖₂]`, `F` a first-order filter of time constant
/// `time_constant` started at its first input, `x` the measured state and `u` the command
/// held over the last step (deviations from the operating point).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AdaptiveThreshold {
    /// `k_x` (residual unit per unit of `‖W_x x‖`), `>= 0`.
    pub state_gain: f64,
    /// `k_u` (residual unit per unit of `‖W_u u‖`), `>= 0`.
    pub input_gain: f64,
    /// Time constant (s) of the filter on both norms, `> 0`.
    pub time_constant: f64,
    /// `W_x` (diagonal, one per state the loop measures; empty: all ones).
    pub state_weights: Vec<f64>,
    /// `W_u` (diagonal, one per input; empty: all ones).
    pub input_weights: Vec<f64>,
}

impl AdaptiveThreshold {
    /// Checks the gains (finite, `>= 0`), the time constant (`> 0`) and the weights
    /// (finite, `>= 0`).
    pub fn check(&self) -> Result<(), FdiError> {
        let bad = |name: String, value: f64, reason: &str| FdiError::InvalidParameter {
            name,
            value,
            reason: reason.into(),
        };
        for (name, v) in [
            ("adaptive.state_gain", self.state_gain),
            ("adaptive.input_gain", self.input_gain),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(name.into(), v, "must be finite and >= 0"));
            }
        }
        if !(self.time_constant.is_finite() && self.time_constant > 0.0) {
            return Err(bad(
                "adaptive.time_constant".into(),
                self.time_constant,
                "must be > 0 s",
            ));
        }
        for (what, w) in [
            ("state_weights", &self.state_weights),
            ("input_weights", &self.input_weights),
        ] {
            if let Some((k, &v)) = w
                .iter()
                .enumerate()
                .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
            {
                return Err(bad(
                    format!("adaptive.{what}[{k}]"),
                    v,
                    "must be finite and >= 0",
                ));
            }
        }
        Ok(())
    }

    /// `k_x ‖W_x x‖ + k_u ‖W_u u‖` of one sample (the allowance before the filter).
    pub fn instantaneous(&self, x: &[f64], u: &[f64]) -> f64 {
        self.state_gain * weighted_norm(&self.state_weights, x)
            + self.input_gain * weighted_norm(&self.input_weights, u)
    }
}

/// `‖W v‖₂` for a diagonal `W` (empty: the identity); entries of `v` beyond `W` are left
/// out, so a plant with more states than the weights name is weighed on the leading ones.
fn weighted_norm(w: &[f64], v: &[f64]) -> f64 {
    if w.is_empty() {
        v.iter().map(|a| a * a).sum::<f64>().sqrt()
    } else {
        w.iter()
            .zip(v)
            .map(|(w, a)| (w * a) * (w * a))
            .sum::<f64>()
            .sqrt()
    }
}

/// The filtered norms of an [`AdaptiveThreshold`] while a loop runs.
#[derive(Debug, Clone)]
struct AdaptiveState {
    cfg: AdaptiveThreshold,
    /// `e^{-h/τ}`: one sample of the norms' filter.
    decay: f64,
    s_x: f64,
    s_u: f64,
    started: bool,
}

impl AdaptiveState {
    fn allowance(&self) -> f64 {
        self.cfg.state_gain * self.s_x + self.cfg.input_gain * self.s_u
    }
}

/// The `q`-quantile (in `[0, 1]`) of `values` by linear interpolation between order
/// statistics (`numpy.quantile`'s default); `None` for no values or a NaN among them.
pub fn quantile(values: &[f64], q: f64) -> Option<f64> {
    if values.is_empty() || !(0.0..=1.0).contains(&q) || values.iter().any(|v| v.is_nan()) {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let pos = q * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    Some(v[lo] + (pos - lo as f64) * (v[hi] - v[lo]))
}

/// (3.8) for one actuator, with hysteresis and persistence.
#[derive(Debug, Clone)]
pub struct ThresholdLogic {
    cfg: ThresholdLevels,
    level: usize,
    /// Time since which `|r̄| >= T_j` has held, per level.
    above_since: Vec<Option<f64>>,
}

impl ThresholdLogic {
    /// Checks the levels (at least one, positive, strictly increasing), `release_ratio` in
    /// `(0, 1]` and `persistence >= 0` s; the logic starts at level 0 (no fault).
    pub fn new(cfg: ThresholdLevels) -> Result<Self, FdiError> {
        if cfg.levels.is_empty() {
            return Err(FdiError::InvalidParameter {
                name: "thresholds".into(),
                value: 0.0,
                reason: "give at least one threshold level".into(),
            });
        }
        for (k, &t) in cfg.levels.iter().enumerate() {
            if !(t.is_finite() && t > 0.0) || (k > 0 && t <= cfg.levels[k - 1]) {
                return Err(FdiError::InvalidParameter {
                    name: format!("thresholds[{k}]"),
                    value: t,
                    reason: "threshold levels must be positive and strictly increasing".into(),
                });
            }
        }
        if !(cfg.release_ratio > 0.0 && cfg.release_ratio <= 1.0) {
            return Err(FdiError::InvalidParameter {
                name: "release_ratio".into(),
                value: cfg.release_ratio,
                reason: "must be in (0, 1]".into(),
            });
        }
        if !(cfg.persistence.is_finite() && cfg.persistence >= 0.0) {
            return Err(FdiError::InvalidParameter {
                name: "persistence".into(),
                value: cfg.persistence,
                reason: "must be >= 0 s".into(),
            });
        }
        let n = cfg.levels.len();
        Ok(Self {
            cfg,
            level: 0,
            above_since: vec![None; n],
        })
    }

    /// Current level: 0 = no fault, `j` = threshold `T_j` (1-based) exceeded.
    pub fn level(&self) -> usize {
        self.level
    }

    /// Feeds `|r̄|` at time `t`; returns the new level.
    pub fn update(&mut self, t: f64, magnitude: f64) -> usize {
        for (j, &thr) in self.cfg.levels.iter().enumerate() {
            if magnitude >= thr {
                self.above_since[j].get_or_insert(t);
            } else {
                self.above_since[j] = None;
            }
        }
        // Raise to the highest level whose condition has persisted.
        let mut raised = self.level;
        for j in self.level..self.cfg.levels.len() {
            match self.above_since[j] {
                Some(since) if t - since >= self.cfg.persistence - 1e-12 => raised = j + 1,
                _ => break,
            }
        }
        self.level = raised;
        // Release (hysteresis): drop while below release_ratio * T of the current level.
        while self.level > 0 && magnitude < self.cfg.release_ratio * self.cfg.levels[self.level - 1]
        {
            self.level -= 1;
        }
        self.level
    }

    /// Back to level 0 with no pending crossing.
    pub fn reset(&mut self) {
        self.level = 0;
        self.above_since.iter_mut().for_each(|s| *s = None);
    }
}

/// Sliding least-squares estimate of `ε` in `r = -ε ū`.
#[derive(Debug, Clone)]
pub struct IntensityEstimator {
    capacity: usize,
    min_input: f64,
    min_count: usize,
    samples: VecDeque<(f64, f64)>,
    /// How many of `samples` have `|ū| >= min_input`: an estimate that cannot have enough
    /// of them is refused without summing the window.
    informative: usize,
}

impl IntensityEstimator {
    /// A window of `window_samples` samples (at least 1); an estimate needs at least
    /// `ceil(min_fraction * window_samples)` samples with `|ū| >= min_input`.
    pub fn new(window_samples: usize, min_input: f64, min_fraction: f64) -> Self {
        let capacity = window_samples.max(1);
        Self {
            capacity,
            min_input,
            min_count: ((min_fraction * capacity as f64).ceil() as usize).max(1),
            samples: VecDeque::with_capacity(capacity + 1),
            informative: 0,
        }
    }

    fn is_informative(&self, u_alpha: f64) -> bool {
        u_alpha.abs() >= self.min_input
    }

    /// Adds one sample: the raw residual `r` and the filtered input `ū` (both in the input's
    /// unit), dropping the oldest once the window is full.
    pub fn push(&mut self, residual: f64, u_alpha: f64) {
        if self.samples.len() == self.capacity {
            if let Some((_, u)) = self.samples.pop_front() {
                if self.is_informative(u) {
                    self.informative -= 1;
                }
            }
        }
        if self.is_informative(u_alpha) {
            self.informative += 1;
        }
        self.samples.push_back((residual, u_alpha));
    }

    /// `ε̂ = -Σ r ū / Σ ū²` over informative samples, if there are enough.
    pub fn estimate(&self) -> Option<f64> {
        if self.informative < self.min_count {
            return None;
        }
        let (mut num, mut den, mut count) = (0.0, 0.0, 0usize);
        for &(r, u) in &self.samples {
            if self.is_informative(u) {
                num += r * u;
                den += u * u;
                count += 1;
            }
        }
        (count >= self.min_count && den > 0.0).then(|| -num / den)
    }

    /// Empties the window (the estimate restarts from the next sample).
    pub fn clear(&mut self) {
        self.samples.clear();
        self.informative = 0;
    }
}

/// A threshold crossing (3.8): actuator `input` reached `level` at `time`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Detection {
    /// The actuator (input index, 0-based).
    pub input: usize,
    /// When, s: the sample at which the level was raised, or for an escalation the time
    /// since which the estimate has stayed above the last verdict's.
    pub time: f64,
    /// The threshold level `j` (1-based, `T_j` exceeded) reached; for an escalation, the
    /// level the threshold logic is at.
    pub level: usize,
    /// True when it came from the estimate rising (worsening fault), not a threshold.
    pub escalation: bool,
}

/// The isolation verdict: actuator `input` is faulty, detected at `detect_time`, with
/// estimated intensity `eps` (None when the input never became large enough to tell).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IsolationVerdict {
    /// The faulty actuator (input index, 0-based).
    pub input: usize,
    /// Time of the detection the verdict answers, s.
    pub detect_time: f64,
    /// When the verdict was issued, s (the supervisor's delays count from it).
    pub time: f64,
    /// Highest threshold level reached while the verdict was pending (1-based).
    pub level: usize,
    /// `ε̂` of `f_a = -ε u`, the least-squares estimate over the window after the settle
    /// time; `None` when too few informative samples came before `max_isolation_wait`.
    pub eps: Option<f64>,
}

/// What the detector said at one sample.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DetectorEvents {
    /// Threshold crossings and escalations at this sample.
    pub detections: Vec<Detection>,
    /// Isolation verdicts issued at this sample.
    pub verdicts: Vec<IsolationVerdict>,
}

#[derive(Debug, Clone)]
struct Channel {
    input: usize,
    logic: ThresholdLogic,
    estimator: IntensityEstimator,
    r_filtered: f64,
    u_alpha: f64,
    max_level: usize,
    pending: Option<Detection>,
    /// The pending detection's estimator has been cleared (after the settle time).
    collecting: bool,
    last_verdict_eps: Option<f64>,
    escalating_since: Option<f64>,
    /// `γ_i`: multiplies this channel's levels and its adaptive allowance (1 unless a
    /// calibration scaled it).
    scale: f64,
    /// `max_t |r̄| / J_i1(t)` since the last reset: below 1 means no level-1 crossing.
    peak_ratio: f64,
}

/// Threshold logic and intensity estimate for every monitored actuator.
#[derive(Debug, Clone)]
pub struct FaultDetector {
    settings: DetectorSettings,
    /// `e^{-α h}`: one sample of the α filter of Theorem 1 (`h` is fixed per detector).
    a_alpha: f64,
    /// `e^{-h/τ}` of the residual filter, 0 without one.
    a_filter: f64,
    /// The sample time, s.
    h: f64,
    channels: Vec<Channel>,
    started: bool,
    adaptive: Option<AdaptiveState>,
}

impl FaultDetector {
    /// `inputs[k]` is the actuator of residual channel `k`, with `thresholds[k]`; `alpha` is
    /// the residual generator's, `h` the sample time.
    pub fn new(
        inputs: &[usize],
        thresholds: Vec<ThresholdLevels>,
        settings: DetectorSettings,
        alpha: f64,
        h: f64,
    ) -> Result<Self, FdiError> {
        if thresholds.len() != inputs.len() {
            return Err(FdiError::ThresholdCount {
                channels: inputs.len(),
                thresholds: thresholds.len(),
            });
        }
        let check = |name: &str, v: f64, ok: bool, reason: &str| {
            if ok {
                Ok(())
            } else {
                Err(FdiError::InvalidParameter {
                    name: name.into(),
                    value: v,
                    reason: reason.into(),
                })
            }
        };
        let s = &settings;
        check(
            "filter_time_constant",
            s.filter_time_constant,
            s.filter_time_constant >= 0.0 && s.filter_time_constant.is_finite(),
            "must be >= 0 s",
        )?;
        check(
            "window",
            s.window,
            s.window > 0.0 && s.window.is_finite(),
            "must be > 0 s",
        )?;
        check("min_input", s.min_input, s.min_input >= 0.0, "must be >= 0")?;
        check(
            "min_informative_fraction",
            s.min_informative_fraction,
            s.min_informative_fraction > 0.0 && s.min_informative_fraction <= 1.0,
            "must be in (0, 1]",
        )?;
        check(
            "settle_time",
            s.settle_time,
            s.settle_time >= 0.0 && s.settle_time.is_finite(),
            "must be >= 0 s",
        )?;
        check(
            "max_isolation_wait",
            s.max_isolation_wait,
            s.max_isolation_wait >= s.settle_time + s.window,
            "must be at least settle_time + window",
        )?;
        check(
            "escalation_margin",
            s.escalation_margin,
            s.escalation_margin > 0.0,
            "must be > 0",
        )?;
        check("dt", h, h > 0.0 && h.is_finite(), "must be > 0 s")?;
        let window_samples = (s.window / h).round() as usize;
        let channels = inputs
            .iter()
            .zip(thresholds)
            .map(|(&input, t)| {
                Ok(Channel {
                    input,
                    logic: ThresholdLogic::new(t)?,
                    estimator: IntensityEstimator::new(
                        window_samples,
                        s.min_input,
                        s.min_informative_fraction,
                    ),
                    r_filtered: 0.0,
                    u_alpha: 0.0,
                    max_level: 0,
                    pending: None,
                    collecting: false,
                    last_verdict_eps: None,
                    escalating_since: None,
                    scale: 1.0,
                    peak_ratio: 0.0,
                })
            })
            .collect::<Result<Vec<_>, FdiError>>()?;
        let tau = settings.filter_time_constant;
        Ok(Self {
            a_alpha: (-alpha * h).exp(),
            a_filter: if tau > 0.0 { (-h / tau).exp() } else { 0.0 },
            h,
            settings,
            channels,
            started: false,
            adaptive: None,
        })
    }

    /// The same detector with the levels following the signals of `adaptive` (checked);
    /// the loop then feeds them through [`Self::observe_signals`] before each update.
    pub fn with_adaptive(mut self, adaptive: AdaptiveThreshold) -> Result<Self, FdiError> {
        adaptive.check()?;
        self.adaptive = Some(AdaptiveState {
            decay: (-self.h / adaptive.time_constant).exp(),
            cfg: adaptive,
            s_x: 0.0,
            s_u: 0.0,
            started: false,
        });
        Ok(self)
    }

    /// The adaptive part of the thresholds, if any.
    pub fn adaptive(&self) -> Option<&AdaptiveThreshold> {
        self.adaptive.as_ref().map(|a| &a.cfg)
    }

    /// The actuator (input index) of each channel, in channel order.
    pub fn channel_inputs(&self) -> impl Iterator<Item = usize> + '_ {
        self.channels.iter().map(|c| c.input)
    }

    /// Multiplies channel `k`'s levels and adaptive allowance by `factor` (> 0, finite):
    /// what a calibration from fault-free flights sets. Out-of-range `k` is refused.
    pub fn scale_channel(&mut self, k: usize, factor: f64) -> Result<(), FdiError> {
        if !(factor.is_finite() && factor > 0.0) {
            return Err(FdiError::InvalidParameter {
                name: format!("threshold scale of channel {k}"),
                value: factor,
                reason: "must be finite and > 0".into(),
            });
        }
        let n = self.channels.len();
        let c = self.channels.get_mut(k).ok_or(FdiError::InvalidParameter {
            name: "channel".into(),
            value: k as f64,
            reason: format!("the detector has {n} channels"),
        })?;
        c.scale *= factor;
        for t in &mut c.logic.cfg.levels {
            *t *= factor;
        }
        Ok(())
    }

    /// `γ_i` of each channel (1 unless [`Self::scale_channel`] changed it).
    pub fn channel_scales(&self, out: &mut [f64]) {
        for (o, c) in out.iter_mut().zip(&self.channels) {
            *o = c.scale;
        }
    }

    /// Channel `k`'s levels as they stand (scaled), without the adaptive part.
    pub fn channel_levels(&self, k: usize) -> Option<&[f64]> {
        self.channels.get(k).map(|c| c.logic.cfg.levels.as_slice())
    }

    /// `max_t |r̄_i(t)| / J_i1(t)` per channel since the last reset: the largest fraction of
    /// its lowest (adaptive) level the filtered residual reached (persistence not counted).
    pub fn peak_ratios(&self, out: &mut [f64]) {
        for (o, c) in out.iter_mut().zip(&self.channels) {
            *o = c.peak_ratio;
        }
    }

    /// `|r̄_k| / J_k1` of channel `k` at the last update (the adaptive part included): how
    /// far its filtered residual is towards a level-1 crossing; 0 for an unknown channel.
    pub fn current_ratio(&self, k: usize) -> f64 {
        let a = self.adaptive.as_ref().map_or(0.0, AdaptiveState::allowance);
        self.channels.get(k).map_or(0.0, |c| {
            c.r_filtered.abs() / (c.logic.cfg.levels[0] + c.scale * a)
        })
    }

    /// The lowest level of each channel at the last update, adaptive part included.
    pub fn current_thresholds(&self, out: &mut [f64]) {
        let a = self.adaptive.as_ref().map_or(0.0, AdaptiveState::allowance);
        for (o, c) in out.iter_mut().zip(&self.channels) {
            *o = c.logic.cfg.levels[0] + c.scale * a;
        }
    }

    /// Feeds the adaptive thresholds' signals of the coming [`Self::update`]: `x` the
    /// measured state, `u` the command held over the step that ended there (deviations).
    /// Does nothing without [`Self::with_adaptive`]; allocation-free.
    pub fn observe_signals(&mut self, x: &[f64], u: &[f64]) {
        if let Some(a) = &mut self.adaptive {
            let nx = weighted_norm(&a.cfg.state_weights, x);
            let nu = weighted_norm(&a.cfg.input_weights, u);
            if a.started {
                let f = a.decay;
                a.s_x = f * a.s_x + (1.0 - f) * nx;
                a.s_u = f * a.s_u + (1.0 - f) * nu;
            } else {
                a.s_x = nx;
                a.s_u = nu;
                a.started = true;
            }
        }
    }

    /// Filtered residuals `r̄`, one per channel.
    pub fn filtered_residuals(&self, out: &mut [f64]) {
        for (o, c) in out.iter_mut().zip(&self.channels) {
            *o = c.r_filtered;
        }
    }

    /// Current estimates `ε̂` (NaN where not available).
    pub fn estimates(&self, out: &mut [f64]) {
        for (o, c) in out.iter_mut().zip(&self.channels) {
            *o = c.estimator.estimate().unwrap_or(f64::NAN);
        }
    }

    /// Threshold levels, one per channel.
    pub fn levels(&self) -> Vec<usize> {
        self.channels.iter().map(|c| c.logic.level()).collect()
    }

    /// One sample: `r` the raw residuals at `t`, `u_commanded` the full input vector that
    /// was held over the step that ended at `t` (the same one the observer used).
    pub fn update(&mut self, t: f64, r: &[f64], u_commanded: &[f64], events: &mut DetectorEvents) {
        events.detections.clear();
        events.verdicts.clear();
        let (a_alpha, a_filter) = (self.a_alpha, self.a_filter);
        let first = !self.started;
        self.started = true;
        let adaptive_allowance = self.adaptive.as_ref().map_or(0.0, AdaptiveState::allowance);
        for (k, c) in self.channels.iter_mut().enumerate() {
            let u = u_commanded.get(c.input).copied().unwrap_or(0.0);
            if first {
                c.r_filtered = r[k];
            } else {
                // ū: u through the α filter of Theorem 1 (exact for u held over the step).
                c.u_alpha = a_alpha * c.u_alpha + (1.0 - a_alpha) * u;
                c.r_filtered = a_filter * c.r_filtered + (1.0 - a_filter) * r[k];
            }
            c.estimator.push(r[k], c.u_alpha);
            // |r̄| >= γ (T_j + a) is |r̄| - γ a >= γ T_j: the logic sees the excess over the
            // mismatch allowance.
            let allowance = c.scale * adaptive_allowance;
            let magnitude = c.r_filtered.abs();
            c.peak_ratio = c
                .peak_ratio
                .max(magnitude / (c.logic.cfg.levels[0] + allowance));
            let level = c.logic.update(t, magnitude - allowance);
            if level > c.max_level {
                c.max_level = level;
                let d = Detection {
                    input: c.input,
                    time: t,
                    level,
                    escalation: false,
                };
                events.detections.push(d);
                // A higher level raised while a verdict is pending joins it (keeping the
                // earlier detection time). Once the actuator has a verdict with an
                // estimate, a higher level only says the residual grew (it scales with
                // u, Remark 3.2); a worse fault is found by the estimate (escalation).
                c.pending = match c.pending {
                    Some(p) => Some(Detection { level, ..p }),
                    None if c.last_verdict_eps.is_none() => Some(d),
                    None => None,
                };
            }
            // Worsening fault: the estimate stays above the last verdict by the margin. The
            // estimate is a sum over the whole window, so it is only formed when a verdict
            // exists to compare it with.
            if let (None, Some(last)) = (c.pending, c.last_verdict_eps) {
                if let Some(e) = c.estimator.estimate() {
                    if e > last + self.settings.escalation_margin {
                        let since = *c.escalating_since.get_or_insert(t);
                        if t - since >= self.settings.window - 1e-12 {
                            let d = Detection {
                                input: c.input,
                                time: since,
                                level: c.logic.level(),
                                escalation: true,
                            };
                            events.detections.push(d);
                            c.pending = Some(d);
                            c.escalating_since = None;
                        }
                    } else {
                        c.escalating_since = None;
                    }
                }
            }
            if let Some(p) = c.pending {
                let waited = t - p.time;
                if !c.collecting && waited >= self.settings.settle_time - 1e-12 {
                    c.estimator.clear();
                    c.collecting = true;
                }
                let collected = waited - self.settings.settle_time;
                let ready = c.collecting && collected >= self.settings.window - 1e-12;
                let timed_out = waited >= self.settings.max_isolation_wait;
                let estimate = if c.collecting && (ready || timed_out) {
                    c.estimator.estimate()
                } else {
                    None
                };
                if (ready && estimate.is_some()) || timed_out {
                    let v = IsolationVerdict {
                        input: c.input,
                        detect_time: p.time,
                        time: t,
                        level: p.level,
                        eps: estimate,
                    };
                    if let Some(e) = estimate {
                        c.last_verdict_eps = Some(c.last_verdict_eps.map_or(e, |l: f64| l.max(e)));
                    }
                    events.verdicts.push(v);
                    c.pending = None;
                    c.collecting = false;
                }
            }
        }
    }

    /// Forgets every level, filter state, estimate and pending verdict; the next
    /// [`Self::update`] starts the residual filters from its residual, as the first one did.
    pub fn reset(&mut self) {
        self.started = false;
        for c in &mut self.channels {
            c.logic.reset();
            c.estimator.clear();
            c.r_filtered = 0.0;
            c.u_alpha = 0.0;
            c.max_level = 0;
            c.pending = None;
            c.collecting = false;
            c.last_verdict_eps = None;
            c.escalating_since = None;
            c.peak_ratio = 0.0;
        }
        if let Some(a) = &mut self.adaptive {
            a.s_x = 0.0;
            a.s_u = 0.0;
            a.started = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threshold_levels_rise_with_persistence_and_release_with_hysteresis() {
        let mut t = ThresholdLogic::new(ThresholdLevels {
            levels: vec![1.0, 2.0],
            release_ratio: 0.5,
            persistence: 0.1,
        })
        .unwrap();
        assert_eq!(t.update(0.0, 1.5), 0);
        assert_eq!(t.update(0.05, 1.5), 0);
        assert_eq!(t.update(0.1, 1.5), 1);
        assert_eq!(t.update(0.2, 0.6), 1); // above 0.5 * 1.0: held
        assert_eq!(t.update(0.3, 0.4), 0); // released
        assert_eq!(t.update(0.4, 3.0), 0);
        assert_eq!(t.update(0.5, 3.0), 2); // both levels persisted
        assert_eq!(t.update(0.6, 1.5), 2); // 1.5 >= 0.5 * 2
        assert_eq!(t.update(0.7, 0.9), 1);
        assert!(ThresholdLogic::new(ThresholdLevels {
            levels: vec![2.0, 1.0],
            release_ratio: 0.5,
            persistence: 0.0
        })
        .is_err());
    }

    /// A residual ramp `r = ρ t` on one channel with `T = 0.01`, `k_x = 0.5`, `τ = 1 s`
    /// and a state norm stepping from 0 to 0.1: the first sample at or after the root of
    /// `ρ t = γ (T + k_x c (1 - e^{-t/τ}))` (scipy's brentq,
    /// `tests/data/adaptive_threshold.py`: 0.706760576225 s for γ = 1, 2.172130835586 s
    /// for γ = 2) is the detection.
    fn ramp_detection(gamma: f64) -> (f64, FaultDetector) {
        let h = 1e-3;
        let mut d = FaultDetector::new(
            &[0],
            vec![ThresholdLevels {
                levels: vec![0.01],
                release_ratio: 0.5,
                persistence: 0.0,
            }],
            DetectorSettings {
                filter_time_constant: 0.0,
                ..DetectorSettings::default()
            },
            10.0,
            h,
        )
        .unwrap()
        .with_adaptive(AdaptiveThreshold {
            state_gain: 0.5,
            input_gain: 0.0,
            time_constant: 1.0,
            state_weights: vec![],
            input_weights: vec![],
        })
        .unwrap();
        if gamma != 1.0 {
            d.scale_channel(0, gamma).unwrap();
        }
        let mut ev = DetectorEvents::default();
        for k in 0..10_000 {
            let t = k as f64 * h;
            // Norm 0.1 from the second sample on: (0.06, 0.08) has norm 0.1.
            let x = if k == 0 { [0.0, 0.0] } else { [0.06, 0.08] };
            d.observe_signals(&x, &[0.0]);
            d.update(t, &[0.05 * t], &[0.0], &mut ev);
            if let Some(det) = ev.detections.first() {
                return (det.time, d);
            }
        }
        panic!("no detection");
    }

    #[test]
    fn adaptive_threshold_delays_a_ramp_to_the_closed_form_crossing() {
        let (t, d) = ramp_detection(1.0);
        // First multiple of 1 ms at or after 0.706760576225 s.
        assert!((t - 0.707).abs() < 1e-9, "{t}");
        let mut thr = [0.0];
        d.current_thresholds(&mut thr);
        let expect = 0.01 + 0.5 * 0.1 * (1.0 - (-0.707f64).exp());
        assert!((thr[0] - expect).abs() < 1e-12, "{} vs {expect}", thr[0]);
        let mut peak = [0.0];
        d.peak_ratios(&mut peak);
        assert!(peak[0] >= 1.0 && peak[0] < 1.001, "{}", peak[0]);
        // A calibration factor scales levels and allowance together.
        let (t2, d2) = ramp_detection(2.0);
        assert!((t2 - 2.173).abs() < 1e-9, "{t2}");
        assert_eq!(d2.channel_levels(0), Some(&[0.02][..]));
        // Reset forgets the filtered norms: the run repeats.
        let mut d3 = d2.clone();
        d3.reset();
        let mut p = [1.0];
        d3.peak_ratios(&mut p);
        assert_eq!(p[0], 0.0);
    }

    #[test]
    fn adaptive_settings_are_checked() {
        let ok = AdaptiveThreshold {
            state_gain: 1.0,
            input_gain: 0.0,
            time_constant: 1.0,
            state_weights: vec![1.0, 0.5],
            input_weights: vec![],
        };
        assert!(ok.check().is_ok());
        // ‖diag(1, 0.5) (3, 8)‖ = 5.
        assert!((ok.instantaneous(&[3.0, 8.0], &[7.0]) - 5.0).abs() < 1e-15);
        for bad in [
            AdaptiveThreshold {
                state_gain: -1.0,
                ..ok.clone()
            },
            AdaptiveThreshold {
                time_constant: 0.0,
                ..ok.clone()
            },
            AdaptiveThreshold {
                state_weights: vec![f64::NAN],
                ..ok.clone()
            },
        ] {
            assert!(bad.check().is_err(), "{bad:?}");
        }
    }

    #[test]
    fn quantile_matches_numpy_on_a_known_sample() {
        // numpy.quantile (linear), tests/data/adaptive_threshold.py.
        let v = [
            0.31, 0.07, 0.92, 0.55, 0.18, 0.74, 0.44, 0.66, 0.29, 0.83, 0.12,
        ];
        for (q, want) in [
            (0.0, 0.07),
            (0.5, 0.44),
            (0.9, 0.83),
            (0.95, 0.875),
            (1.0, 0.92),
        ] {
            let got = quantile(&v, q).unwrap();
            assert!((got - want).abs() < 1e-15, "q{q}: {got} vs {want}");
        }
        assert_eq!(quantile(&[], 0.5), None);
        assert_eq!(quantile(&[1.0, f64::NAN], 0.5), None);
        assert_eq!(quantile(&[1.0], 1.5), None);
    }

    #[test]
    fn estimator_recovers_eps_and_ignores_small_inputs() {
        let mut e = IntensityEstimator::new(10, 0.1, 0.5);
        for k in 0..10 {
            let u = if k % 2 == 0 { 1.0 + k as f64 } else { 0.01 };
            // r = -0.3 u on informative samples; junk on the tiny ones.
            let r = if u > 0.1 { -0.3 * u } else { 5.0 };
            e.push(r, u);
        }
        assert!((e.estimate().unwrap() - 0.3).abs() < 1e-15);
        let mut e = IntensityEstimator::new(10, 0.1, 0.5);
        for _ in 0..10 {
            e.push(0.0, 0.01);
        }
        assert_eq!(e.estimate(), None);
        // Five informative samples of ten are enough; they leave the window one by one
        // (r = -0.5 u on them), and the count follows them out.
        for k in 0..5 {
            e.push(-0.5 * (k as f64 + 1.0), k as f64 + 1.0);
        }
        assert!((e.estimate().unwrap() - 0.5).abs() < 1e-15);
        // The next five pushes drop the tiny-input samples: still five informative ones.
        for _ in 0..5 {
            e.push(7.0, 0.0);
            assert!((e.estimate().unwrap() - 0.5).abs() < 1e-15);
        }
        // The sixth drops an informative one: four of the needed five are left.
        e.push(7.0, 0.0);
        assert_eq!(e.estimate(), None);
        e.clear();
        e.push(-0.2, 1.0);
        assert_eq!(e.estimate(), None);
    }
}
