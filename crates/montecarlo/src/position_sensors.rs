//! `[campaign.sensors]`: the effector position sensors a campaign's aircraft carries (every
//! surface's deflection and every engine's thrust), their noise and the thresholds of their
//! residuals, built into `fdi-observer`'s [`SurfaceMonitor`] on the nonlinear B747's own
//! actuators and engines (Table A.1 lags, rate limits and travel; the engines' 1.5 s lag).

use b747_dynamics::{ActuatedB747, N_STATES};
use fdi_observer::surface::MIN_THRESHOLD_SIGMAS;
use fdi_observer::{EffectorDynamics, SurfaceMonitor, SurfaceSensorDesign};
use serde::{Deserialize, Serialize};

/// `[campaign.sensors]`, as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignSensors {
    /// Measure each surface's position and each engine's thrust, with a residual per
    /// effector against its actuator model (`fdi = "observer"` only).
    #[serde(default)]
    pub surface_positions: bool,
    /// Standard deviation of each surface position sensor's white noise, rad.
    #[serde(default = "default_surface_noise")]
    pub surface_noise: f64,
    /// Standard deviation of each engine thrust sensor's white noise, N.
    #[serde(default = "default_thrust_noise")]
    pub thrust_noise: f64,
    /// The level a surface's filtered position residual must reach, rad.
    #[serde(default = "default_surface_threshold")]
    pub surface_threshold: f64,
    /// The level an engine's filtered thrust residual must reach, N.
    #[serde(default = "default_thrust_threshold")]
    pub thrust_threshold: f64,
    /// How long a level must hold before the effector is named, s.
    #[serde(default = "default_persistence")]
    pub persistence: f64,
    /// Time constant of the residuals' first-order filter, s.
    #[serde(default = "default_filter_time_constant")]
    pub filter_time_constant: f64,
}

/// 0.1 deg: the accuracy of a surface position transducer (RVDT).
fn default_surface_noise() -> f64 {
    0.1f64.to_radians()
}
/// 1 kN, about 0.5 % of one engine's sea-level maximum.
fn default_thrust_noise() -> f64 {
    1000.0
}
/// 0.5 deg: 22 standard deviations of the default filtered noise, and a tenth of the
/// smallest jam the studies fly (2 deg from trim).
fn default_surface_threshold() -> f64 {
    0.5f64.to_radians()
}
/// 5 kN: 22 standard deviations of the default filtered noise, about a tenth of one
/// engine's thrust at the studies' trim.
fn default_thrust_threshold() -> f64 {
    5000.0
}
fn default_persistence() -> f64 {
    0.1
}
fn default_filter_time_constant() -> f64 {
    0.1
}

/// Why `[campaign.sensors]` was refused: the key, its value and the bound.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("campaign.sensors.{key} = {value}: {reason}")]
pub struct SensorsError {
    /// The key (`surface_threshold`, ...).
    pub key: &'static str,
    /// The value given.
    pub value: f64,
    /// What it must be, with the numbers.
    pub reason: String,
}

impl CampaignSensors {
    /// Checks every key against its range and each threshold against
    /// [`MIN_THRESHOLD_SIGMAS`] standard deviations of its filtered noise at `dt`.
    pub fn check(&self, dt: f64) -> Result<(), SensorsError> {
        let err = |key, value, reason: String| Err(SensorsError { key, value, reason });
        for (key, v) in [
            ("surface_noise", self.surface_noise),
            ("thrust_noise", self.thrust_noise),
            ("persistence", self.persistence),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return err(key, v, "must be finite and >= 0".into());
            }
        }
        if !(self.filter_time_constant.is_finite() && self.filter_time_constant > 0.0) {
            return err(
                "filter_time_constant",
                self.filter_time_constant,
                "must be > 0 s".into(),
            );
        }
        let design = SurfaceSensorDesign {
            effectors: Vec::new(),
            noise_std: Vec::new(),
            thresholds: Vec::new(),
            persistence: self.persistence,
            filter_time_constant: self.filter_time_constant,
        };
        for (key, t, noise, unit) in [
            (
                "surface_threshold",
                self.surface_threshold,
                self.surface_noise,
                "rad",
            ),
            (
                "thrust_threshold",
                self.thrust_threshold,
                self.thrust_noise,
                "N",
            ),
        ] {
            let floor = MIN_THRESHOLD_SIGMAS * design.filtered_noise_std(noise, dt);
            if !(t.is_finite() && t > 0.0 && t >= floor) {
                return err(
                    key,
                    t,
                    format!(
                        "must be > 0 and at least {MIN_THRESHOLD_SIGMAS} standard deviations of the filtered sensor noise: {floor:e} {unit} (noise {noise:e} {unit}, filter_time_constant {} s, dt {dt} s)",
                        self.filter_time_constant
                    ),
                );
            }
        }
        Ok(())
    }

    /// The monitor of every surface and engine of `plant` about its trim (`x_trim`: the
    /// plant's full trim state, surfaces and thrusts included; `u_trim`: the trim command),
    /// at trim altitude `altitude` (m) for the engines' maximum thrust. `None` when
    /// `surface_positions` is off.
    pub fn monitor(
        &self,
        plant: &ActuatedB747,
        x_trim: &[f64],
        u_trim: &[f64],
        altitude: f64,
        dt: f64,
    ) -> Result<Option<SurfaceMonitor>, fdi_observer::FdiError> {
        if !self.surface_positions {
            return Ok(None);
        }
        let ac = &plant.aircraft;
        let mut effectors = Vec::with_capacity(8);
        for (i, a) in ac.actuators.iter().enumerate() {
            effectors.push(Some(EffectorDynamics {
                state: N_STATES + i,
                scale: 1.0,
                min: a.min,
                max: a.max,
                rate: a.rate,
                time_constant: a.time_constant,
                trim_position: x_trim[N_STATES + i],
                trim_command: u_trim[i],
            }));
        }
        let e = &ac.engines;
        for i in 0..4 {
            effectors.push(Some(EffectorDynamics {
                state: N_STATES + 4 + i,
                scale: e.thrust_unit,
                min: 0.0,
                max: e.max_thrust(altitude),
                rate: f64::INFINITY,
                time_constant: e.time_constant,
                trim_position: x_trim[N_STATES + 4 + i],
                trim_command: u_trim[4 + i],
            }));
        }
        let (surfaces, engines) = (ac.actuators.len(), 4);
        let per = |s: f64, t: f64| {
            std::iter::repeat_n(s, surfaces)
                .chain(std::iter::repeat_n(t, engines))
                .collect::<Vec<_>>()
        };
        SurfaceMonitor::new(
            SurfaceSensorDesign {
                effectors,
                noise_std: per(self.surface_noise, self.thrust_noise),
                thresholds: per(self.surface_threshold, self.thrust_threshold),
                persistence: self.persistence,
                filter_time_constant: self.filter_time_constant,
            },
            dt,
        )
        .map(Some)
    }
}
