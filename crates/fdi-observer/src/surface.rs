//! Effector position sensors and their residuals: each surface's measured deflection and
//! each engine's measured thrust against where the actuator model puts it for the command.
//!
//! Transport aircraft measure every surface's position (for the flight computer's own
//! monitoring) and each engine's thrust (N1, EPR). With those readings a residual per
//! effector is `r_i = y_i - p̂_i`, `p̂_i` the position a model of the effector's actuator
//! reaches from the commands sent to it: a first-order lag toward the clamped command,
//! rate-limited, never pushing past a stop (the plant's Table A.1 actuators; an engine is the
//! same lag without a rate limit, its command clamped to `[0, T_max]`). A fault that moves
//! the effector away from its command (jam, hard-over, runaway, floating surface, engine
//! failure) shows on that effector's residual and no other: the structure matrix is the
//! identity, and the stabilizer is told from the elevator although their `B0` columns are
//! nearly parallel. A loss of effectiveness leaves the surface where it is commanded (it is
//! the surface's aerodynamic effect that is lost, not its position) and does not show here;
//! Theorem 1's residuals keep that case.
//!
//! Each residual is filtered (first order, `r̄ += a (r - r̄)`, `a = 1 - e^{-dt/τ}`) and
//! compared with its effector's threshold; a crossing that holds for `persistence` is both
//! the detection and the isolation verdict of that effector, at most one per flight.

use crate::detection::{Detection, DetectorEvents, IsolationVerdict};
use crate::sensors::standard_normal;
use crate::FdiError;
use rand::Rng;

/// One effector's actuator: how its position follows its command (state units: rad for a
/// surface, N for an engine's thrust).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffectorDynamics {
    /// Index of the effector's position in the plant state.
    pub state: usize,
    /// State units per input unit (1 for a surface in rad; N per engine input unit).
    pub scale: f64,
    /// Lowest position (absolute, state units).
    pub min: f64,
    /// Highest position (absolute, state units).
    pub max: f64,
    /// Rate limit, state units per second (infinite: none).
    pub rate: f64,
    /// Time constant of the first-order lag, s (> 0).
    pub time_constant: f64,
    /// The position at the operating point (absolute, state units): the plant's state there.
    pub trim_position: f64,
    /// The command at the operating point (absolute, input units).
    pub trim_command: f64,
}

impl EffectorDynamics {
    /// The actuator's rate at `position` commanded to `command` (absolute, state units): the
    /// plant's law, a lag toward the clamped command, rate-limited, stopped at a stop.
    pub fn rate_toward(&self, position: f64, command: f64) -> f64 {
        let target = command.clamp(self.min, self.max);
        let rate = ((target - position) / self.time_constant).clamp(-self.rate, self.rate);
        if (position >= self.max && rate > 0.0) || (position <= self.min && rate < 0.0) {
            0.0
        } else {
            rate
        }
    }
}

/// The effectors measured, their sensors' noise and their residuals' thresholds.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceSensorDesign {
    /// Per plant input: its actuator when its position is measured (`None`: not measured).
    pub effectors: Vec<Option<EffectorDynamics>>,
    /// Per plant input: the standard deviation of its sensor's white noise (state units).
    pub noise_std: Vec<f64>,
    /// Per plant input: the level the filtered residual `|r̄|` must reach (state units).
    pub thresholds: Vec<f64>,
    /// How long the level must hold, s (>= 0).
    pub persistence: f64,
    /// The residual filter's time constant, s (> 0).
    pub filter_time_constant: f64,
}

impl SurfaceSensorDesign {
    /// The standard deviation of the filtered residual of a fault-free effector whose sensor
    /// has white noise of standard deviation `noise_std` sampled every `dt`: the model is
    /// exact, so the residual is the noise through `r̄ += a (r - r̄)`, whose stationary
    /// variance is `σ² a / (2 - a)`.
    pub fn filtered_noise_std(&self, noise_std: f64, dt: f64) -> f64 {
        let a = 1.0 - (-dt / self.filter_time_constant).exp();
        noise_std * (a / (2.0 - a)).sqrt()
    }
}

/// How many standard deviations of the filtered noise a threshold must clear
/// ([`SurfaceMonitor::new`] refuses less): at 5 σ a Gaussian residual crosses in about one
/// sample in 3.5 million, which over a 90 s flight at 100 Hz and eight effectors leaves a
/// false alarm in about 2 % of flights before the persistence; the persistence removes the
/// rest.
pub const MIN_THRESHOLD_SIGMAS: f64 = 5.0;

/// The position sensors and residuals of one flight ([`crate::ClosedLoop::with_surface_sensors`]).
#[derive(Debug, Clone)]
pub struct SurfaceMonitor {
    design: SurfaceSensorDesign,
    dt: f64,
    filter_gain: f64,
    /// The model's position of each effector (deviation from trim, state units).
    model: Vec<f64>,
    /// The latest reading (deviation from trim, state units).
    reading: Vec<f64>,
    filtered: Vec<f64>,
    /// Since when `|r̄|` has been above the threshold.
    above_since: Vec<Option<f64>>,
    isolated: Vec<bool>,
}

impl SurfaceMonitor {
    /// Checks the design: one entry per input in each list, at least one effector measured,
    /// lags, limits and scales that make sense, noise >= 0 and every threshold at least
    /// [`MIN_THRESHOLD_SIGMAS`] of its filtered noise (the error gives both numbers).
    pub fn new(design: SurfaceSensorDesign, dt: f64) -> Result<Self, FdiError> {
        let m = design.effectors.len();
        let bad = |name: String, value: f64, reason: String| FdiError::InvalidParameter {
            name,
            value,
            reason,
        };
        for (what, len) in [
            ("surface_sensors.noise_std", design.noise_std.len()),
            ("surface_sensors.thresholds", design.thresholds.len()),
        ] {
            if len != m {
                return Err(bad(
                    what.into(),
                    len as f64,
                    format!("needs one entry per input ({m})"),
                ));
            }
        }
        if design.effectors.iter().all(Option::is_none) {
            return Err(bad(
                "surface_sensors.effectors".into(),
                0.0,
                "no effector is measured".into(),
            ));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(bad("dt".into(), dt, "must be > 0 s".into()));
        }
        if !(design.filter_time_constant.is_finite() && design.filter_time_constant > 0.0) {
            return Err(bad(
                "surface_sensors.filter_time_constant".into(),
                design.filter_time_constant,
                "must be > 0 s".into(),
            ));
        }
        if !(design.persistence.is_finite() && design.persistence >= 0.0) {
            return Err(bad(
                "surface_sensors.persistence".into(),
                design.persistence,
                "must be >= 0 s".into(),
            ));
        }
        for (i, e) in design.effectors.iter().enumerate() {
            let Some(e) = e else { continue };
            let ok = e.scale.is_finite()
                && e.scale > 0.0
                && e.min.is_finite()
                && e.max.is_finite()
                && e.min < e.max
                && e.rate > 0.0
                && !e.rate.is_nan()
                && e.time_constant.is_finite()
                && e.time_constant > 0.0
                && e.trim_position.is_finite()
                && e.trim_command.is_finite();
            if !ok {
                return Err(bad(
                    format!("surface_sensors.effectors[{i}]"),
                    e.time_constant,
                    format!(
                        "needs scale > 0, finite min < max, rate > 0, time constant > 0 and a finite trim; got scale {}, limits ({}, {}), rate {}, time constant {}, trim position {}, trim command {}",
                        e.scale, e.min, e.max, e.rate, e.time_constant, e.trim_position, e.trim_command
                    ),
                ));
            }
            let s = design.noise_std[i];
            if !(s.is_finite() && s >= 0.0) {
                return Err(bad(
                    format!("surface_sensors.noise_std[{i}]"),
                    s,
                    "must be finite and >= 0".into(),
                ));
            }
            let t = design.thresholds[i];
            let floor = MIN_THRESHOLD_SIGMAS * design.filtered_noise_std(s, dt);
            if !(t.is_finite() && t > 0.0 && t >= floor) {
                return Err(bad(
                    format!("surface_sensors.thresholds[{i}]"),
                    t,
                    format!(
                        "must be > 0 and at least {MIN_THRESHOLD_SIGMAS} standard deviations of the filtered noise, {floor:e} (noise {s:e}, filter time constant {} s, dt {dt} s)",
                        design.filter_time_constant
                    ),
                ));
            }
        }
        let filter_gain = 1.0 - (-dt / design.filter_time_constant).exp();
        Ok(Self {
            dt,
            filter_gain,
            model: vec![0.0; m],
            reading: vec![0.0; m],
            filtered: vec![0.0; m],
            above_since: vec![None; m],
            isolated: vec![false; m],
            design,
        })
    }

    /// The design it flies.
    pub fn design(&self) -> &SurfaceSensorDesign {
        &self.design
    }

    /// Sample time, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Back to before the first sample.
    pub fn reset(&mut self) {
        self.model.iter_mut().for_each(|v| *v = 0.0);
        self.reading.iter_mut().for_each(|v| *v = 0.0);
        self.filtered.iter_mut().for_each(|v| *v = 0.0);
        self.above_since.iter_mut().for_each(|v| *v = None);
        self.isolated.iter_mut().for_each(|v| *v = false);
    }

    /// Reads the sensors at the first sample: the model starts where the effectors are.
    pub fn start<R: Rng + ?Sized>(&mut self, x: &[f64], rng: &mut R) {
        self.read(x, &[], rng);
        self.model.copy_from_slice(&self.reading);
        self.filtered.iter_mut().for_each(|v| *v = 0.0);
    }

    /// One sample: the model advances over the last step with `u_prev` (the commands held
    /// over it, deviation, input units), the sensors read `x` (the plant state, deviation),
    /// and the residuals and their threshold logic are updated; a detection and verdict go
    /// to `events`. `effectiveness_only[i]` (may be empty) says the effector's active fault
    /// is a loss of effectiveness: the surface sits where it is commanded, which the sensor
    /// reads, so its reading is the model's position (plus noise).
    pub fn update<R: Rng + ?Sized>(
        &mut self,
        t: f64,
        x: &[f64],
        u_prev: &[f64],
        effectiveness_only: &[bool],
        rng: &mut R,
        events: &mut DetectorEvents,
    ) {
        let h = self.dt;
        for (i, e) in self.design.effectors.iter().enumerate() {
            let Some(e) = e else { continue };
            let command = (e.trim_command + u_prev.get(i).copied().unwrap_or(0.0)) * e.scale;
            // RK4 with the command held, in deviation coordinates as the plant is stepped
            // (the plant's RK4 on its decoupled actuator state is this scalar RK4).
            let f = |p: f64| e.rate_toward(e.trim_position + p, command);
            let p = self.model[i];
            let k1 = f(p);
            let k2 = f(p + 0.5 * h * k1);
            let k3 = f(p + 0.5 * h * k2);
            let k4 = f(p + h * k3);
            self.model[i] = p + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        self.read(x, effectiveness_only, rng);
        for i in 0..self.model.len() {
            if self.design.effectors[i].is_none() {
                continue;
            }
            let r = self.reading[i] - self.model[i];
            self.filtered[i] += self.filter_gain * (r - self.filtered[i]);
            if self.isolated[i] {
                continue;
            }
            if self.filtered[i].abs() >= self.design.thresholds[i] {
                let since = *self.above_since[i].get_or_insert(t);
                if t - since >= self.design.persistence - crate::supervisor::TIME_TOLERANCE {
                    self.isolated[i] = true;
                    events.detections.push(Detection {
                        input: i,
                        time: since,
                        level: 1,
                        escalation: false,
                    });
                    events.verdicts.push(IsolationVerdict {
                        input: i,
                        detect_time: since,
                        time: t,
                        level: 1,
                        eps: None,
                    });
                }
            } else {
                self.above_since[i] = None;
            }
        }
    }

    fn read<R: Rng + ?Sized>(&mut self, x: &[f64], effectiveness_only: &[bool], rng: &mut R) {
        for (i, e) in self.design.effectors.iter().enumerate() {
            let Some(e) = e else { continue };
            let truth = if effectiveness_only.get(i).copied().unwrap_or(false) {
                self.model[i]
            } else {
                x.get(e.state).copied().unwrap_or(f64::NAN)
            };
            let s = self.design.noise_std[i];
            self.reading[i] = truth
                + if s > 0.0 {
                    s * standard_normal(rng)
                } else {
                    0.0
                };
        }
    }

    /// Whether any residual is above its threshold now or has isolated its effector: the
    /// position sensors are answering, so Theorem 1's verdicts (which cannot tell the
    /// elevator from the stabilizer, nor see an engine) are held from the supervisor.
    pub fn alarm(&self) -> bool {
        self.isolated.iter().any(|&b| b) || self.above_since.iter().any(Option::is_some)
    }

    /// The latest reading of effector `input` in its input units (deviation from trim): a
    /// surface in rad, an engine in its command units (`None` when it is not measured).
    pub fn measured_input(&self, input: usize) -> Option<f64> {
        let e = self.design.effectors.get(input)?.as_ref()?;
        Some(self.reading[input] / e.scale)
    }

    /// Every effector's latest reading in input units (NaN for one not measured).
    pub fn measured_inputs(&self, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.measured_input(i).unwrap_or(f64::NAN);
        }
    }

    /// The filtered residuals, state units (0 for an effector not measured).
    pub fn filtered_residuals(&self) -> &[f64] {
        &self.filtered
    }

    /// The effector's model position, deviation, state units.
    pub fn model_position(&self, input: usize) -> Option<f64> {
        self.design.effectors.get(input)?.as_ref()?;
        Some(self.model[input])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn surface(state: usize) -> EffectorDynamics {
        EffectorDynamics {
            state,
            scale: 1.0,
            min: -0.4,
            max: 0.4,
            rate: 0.5,
            time_constant: 0.1,
            trim_position: 0.01,
            trim_command: 0.01,
        }
    }

    #[test]
    fn thresholds_below_five_sigma_of_the_filtered_noise_are_refused_with_the_numbers() {
        let design = SurfaceSensorDesign {
            effectors: vec![Some(surface(0))],
            noise_std: vec![1e-3],
            thresholds: vec![1e-4],
            persistence: 0.1,
            filter_time_constant: 0.1,
        };
        // a = 1 - e^{-0.1} = 0.0951626, sqrt(a / (2 - a)) = 0.2235 (closed form by hand).
        let sigma = design.filtered_noise_std(1e-3, 0.01);
        assert!((sigma - 2.2350e-4).abs() < 1e-7, "{sigma}");
        let e = SurfaceMonitor::new(design, 0.01).unwrap_err().to_string();
        assert!(e.contains("thresholds[0]") && e.contains("1.1175"), "{e}");
    }

    #[test]
    fn the_filtered_noise_has_the_closed_form_standard_deviation() {
        let design = SurfaceSensorDesign {
            effectors: vec![Some(surface(0))],
            noise_std: vec![1e-3],
            thresholds: vec![1.0],
            persistence: 0.1,
            filter_time_constant: 0.1,
        };
        let mut mon = SurfaceMonitor::new(design.clone(), 0.01).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let x = [0.0];
        mon.start(&x, &mut rng);
        let mut ev = DetectorEvents::default();
        let (mut s2, mut n) = (0.0, 0.0);
        for k in 1..200_000 {
            mon.update(k as f64 * 0.01, &x, &[0.0], &[], &mut rng, &mut ev);
            if k > 1000 {
                s2 += mon.filtered_residuals()[0].powi(2);
                n += 1.0;
            }
        }
        // The model starts at the first (noisy) reading and relaxes to 0 with the 0.1 s lag:
        // past 10 s the residual is the filtered noise alone.
        let measured = (s2 / n).sqrt();
        let expected = design.filtered_noise_std(1e-3, 0.01);
        assert!(
            (measured / expected - 1.0).abs() < 0.03,
            "{measured} vs {expected}"
        );
        assert!(ev.verdicts.is_empty());
    }
}
