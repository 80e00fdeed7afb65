//! Active diagnosis: a small, bounded excitation of one surface, added to its command after
//! the control law, so that a loss of effectiveness on a surface at rest becomes visible.
//!
//! Theorem 1's residual for `f_a = -ε u` is `r = -ε ū` (Remark 3.2): a surface the loop
//! leaves at trim shows no loss, however large. A probe moves the suspect surface by a known
//! signal `s(t)` for a short time; the loop flies `u = K x + s` (the gain rejects `s` as a
//! disturbance), and the observer and the detector are told the command with `s` in it, so a
//! healthy surface leaves the residual at the model mismatch and a lost one gives
//! `r = -ε s̄`. A probe starts on a suspicion (the surface's filtered residual above a
//! fraction of its lowest level) or at given times, at most `max_probes` times per flight,
//! never while another runs.

use crate::FdiError;
use serde::{Deserialize, Serialize};

/// How many harmonics a multisine sums.
pub const MULTISINE_HARMONICS: usize = 4;

/// The waveform of a probe, over one period `P`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExcitationShape {
    /// `+A` over the first half period, `-A` over the second: zero mean, peak `A`.
    Doublet,
    /// Harmonics `1..=4` of `1/P` with Schroeder phases (a low crest factor), scaled to
    /// peak `A`: zero mean over each period, smoother than a doublet (less actuator-lag
    /// mismatch at the edges).
    Multisine,
}

/// When a probe starts.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "trigger", rename_all = "snake_case")]
pub enum ProbeTrigger {
    /// When the probed surface's filtered residual reaches `fraction` of its lowest level
    /// (adaptive part included), after `cooldown` s since the last probe ended.
    Suspicion {
        /// In `(0, 1]`: 0.5 probes when the residual is half-way to a detection.
        fraction: f64,
        /// Quiet time after a probe before the next may start, s.
        cooldown: f64,
    },
    /// At each of these times, s (a probe still running delays none: a time inside it is
    /// skipped).
    Schedule {
        /// Start times, s, increasing.
        times: Vec<f64>,
    },
}

/// One probe's settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActiveDiagnosisConfig {
    /// The probed surface (input index).
    pub input: usize,
    /// The detector channel of that surface (what a suspicion reads).
    pub channel: usize,
    /// Its waveform.
    pub shape: ExcitationShape,
    /// Peak of the excitation, input units (rad), > 0.
    pub amplitude: f64,
    /// Period of the waveform, s, > 0.
    pub period: f64,
    /// Periods per probe, >= 1.
    pub cycles: usize,
    /// When a probe starts.
    pub trigger: ProbeTrigger,
    /// Probes per flight at most, >= 1.
    pub max_probes: usize,
}

impl ActiveDiagnosisConfig {
    /// Refuses a non-positive or non-finite amplitude or period, zero cycles or probes, a
    /// suspicion fraction outside `(0, 1]`, a negative cooldown and schedule times that are
    /// not finite, non-negative and increasing (the value and the range in the error).
    pub fn check(&self) -> Result<(), FdiError> {
        let bad = |name: &str, value: f64, reason: &str| {
            Err(FdiError::InvalidParameter {
                name: format!("active.{name}"),
                value,
                reason: reason.into(),
            })
        };
        if !(self.amplitude.is_finite() && self.amplitude > 0.0) {
            return bad("amplitude", self.amplitude, "must be finite and > 0");
        }
        if !(self.period.is_finite() && self.period > 0.0) {
            return bad("period", self.period, "must be finite and > 0 s");
        }
        if self.cycles == 0 {
            return bad("cycles", 0.0, "must be >= 1");
        }
        if self.max_probes == 0 {
            return bad("max_probes", 0.0, "must be >= 1");
        }
        match &self.trigger {
            ProbeTrigger::Suspicion { fraction, cooldown } => {
                if !(*fraction > 0.0 && *fraction <= 1.0) {
                    return bad("suspicion", *fraction, "must be in (0, 1]");
                }
                if !(cooldown.is_finite() && *cooldown >= 0.0) {
                    return bad("cooldown", *cooldown, "must be finite and >= 0 s");
                }
            }
            ProbeTrigger::Schedule { times } => {
                if times.is_empty() {
                    return bad(
                        "times",
                        0.0,
                        "trigger = \"schedule\" needs at least one time",
                    );
                }
                for (i, w) in times.iter().enumerate() {
                    if !(w.is_finite() && *w >= 0.0) {
                        return bad(&format!("times[{i}]"), *w, "must be finite and >= 0 s");
                    }
                    if i > 0 && *w <= times[i - 1] {
                        return bad(&format!("times[{i}]"), *w, "the times must increase");
                    }
                }
            }
        }
        Ok(())
    }

    /// Length of one probe, s.
    pub fn duration(&self) -> f64 {
        self.period * self.cycles as f64
    }
}

/// The excitation `s(τ)` of `shape`, peak `amplitude`, period `period`, at `τ` s into a probe
/// of `cycles` periods (0 outside `[0, cycles P)`). Never exceeds `amplitude` in magnitude.
pub fn excitation(
    shape: ExcitationShape,
    amplitude: f64,
    period: f64,
    cycles: usize,
    tau: f64,
) -> f64 {
    if !(tau >= 0.0 && tau < period * cycles as f64) || period <= 0.0 {
        return 0.0;
    }
    let phase = (tau / period).fract();
    match shape {
        ExcitationShape::Doublet => {
            if phase < 0.5 {
                amplitude
            } else {
                -amplitude
            }
        }
        ExcitationShape::Multisine => {
            (amplitude * multisine_unit(phase) / MULTISINE_PEAK).clamp(-amplitude, amplitude)
        }
    }
}

/// `Σ_k sin(2π k φ + φ_k)`, `φ_k = -π k (k - 1) / K` (Schroeder), `φ` the phase in a period.
fn multisine_unit(phase: f64) -> f64 {
    let k_total = MULTISINE_HARMONICS as f64;
    (1..=MULTISINE_HARMONICS)
        .map(|k| {
            let k = k as f64;
            let schroeder = -std::f64::consts::PI * k * (k - 1.0) / k_total;
            (std::f64::consts::TAU * k * phase + schroeder).sin()
        })
        .sum()
}

/// `max_φ |multisine_unit(φ)|` for the four Schroeder-phased harmonics, to 1e-12: found by
/// a 10^6-point scan refined by scipy's bounded `minimize_scalar` (the unit test below
/// rescans it).
const MULTISINE_PEAK: f64 = 2.698_481_369_973_518;

/// A probe that has started.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Probe {
    /// When it started, s.
    pub start: f64,
    /// When it ends, s.
    pub end: f64,
}

/// The probes of one flight: decides when one starts and gives the excitation to add.
#[derive(Debug, Clone)]
pub struct ActiveDiagnosis {
    cfg: ActiveDiagnosisConfig,
    probes: Vec<Probe>,
    next_scheduled: usize,
}

impl ActiveDiagnosis {
    /// Checks `cfg` ([`ActiveDiagnosisConfig::check`]).
    pub fn new(cfg: ActiveDiagnosisConfig) -> Result<Self, FdiError> {
        cfg.check()?;
        Ok(Self {
            cfg,
            probes: Vec::new(),
            next_scheduled: 0,
        })
    }

    /// The settings.
    pub fn config(&self) -> &ActiveDiagnosisConfig {
        &self.cfg
    }

    /// Back to before the first sample.
    pub fn reset(&mut self) {
        self.probes.clear();
        self.next_scheduled = 0;
    }

    /// The probes started so far, in time order.
    pub fn probes(&self) -> &[Probe] {
        &self.probes
    }

    /// At sample `t`, with `suspicion` the probed surface's `|r̄| / J` (the fraction of its
    /// lowest level its filtered residual reached): starts a probe if the trigger says so,
    /// and returns the excitation to add to the surface's command (0 outside a probe).
    pub fn excitation(&mut self, t: f64, suspicion: f64) -> f64 {
        let tol = 1e-9;
        let running = self.probes.last().filter(|p| t < p.end - tol).copied();
        if running.is_none() && self.probes.len() < self.cfg.max_probes {
            let start = match &self.cfg.trigger {
                ProbeTrigger::Schedule { times } => {
                    // A time that fell inside the last probe is skipped, not delayed.
                    while let Some(&w) = times.get(self.next_scheduled) {
                        if self.probes.last().is_some_and(|p| w < p.end - tol) {
                            self.next_scheduled += 1;
                        } else {
                            break;
                        }
                    }
                    match times.get(self.next_scheduled) {
                        Some(&w) if t >= w - tol => {
                            self.next_scheduled += 1;
                            true
                        }
                        _ => false,
                    }
                }
                ProbeTrigger::Suspicion { fraction, cooldown } => {
                    let quiet = self
                        .probes
                        .last()
                        .is_none_or(|p| t >= p.end + cooldown - tol);
                    quiet && suspicion >= *fraction
                }
            };
            if start {
                self.probes.push(Probe {
                    start: t,
                    end: t + self.cfg.duration(),
                });
            }
        }
        match self.probes.last() {
            Some(p) if t < p.end - tol => excitation(
                self.cfg.shape,
                self.cfg.amplitude,
                self.cfg.period,
                self.cfg.cycles,
                t - p.start,
            ),
            _ => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_multisine_peak_is_the_unit_sums_maximum() {
        // Independent of the constant: a scan of the sum, then a golden-section search of the
        // best sample's neighbourhood (the scan alone is within about 1e-8 of the peak).
        let n = 200_000;
        let f = |x: f64| multisine_unit(x).abs();
        let best = (0..n)
            .max_by(|&a, &b| f(a as f64 / n as f64).total_cmp(&f(b as f64 / n as f64)))
            .unwrap();
        let (mut lo, mut hi) = (
            (best as f64 - 1.0) / n as f64,
            (best as f64 + 1.0) / n as f64,
        );
        let g = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..100 {
            let (a, b) = (hi - g * (hi - lo), lo + g * (hi - lo));
            if f(a) > f(b) {
                hi = b;
            } else {
                lo = a;
            }
        }
        let peak = f(0.5 * (lo + hi));
        assert!((peak - MULTISINE_PEAK).abs() < 1e-12, "{peak}");
    }
}
