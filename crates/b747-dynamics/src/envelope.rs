//! Linearizations over the thesis's flight envelope (Section 2.3): V_TAS in [230, 245] m/s,
//! gamma in [-10, +10] deg, h in [6000, 10000] m, on a configurable grid.

use crate::aircraft::Aircraft;
use crate::trim::{trim_and_linearize, Linearization, TrimError, TrimRequest};
use thiserror::Error;

/// The envelope box and the grid over it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvelopeGrid {
    /// (min, max, points) of V_TAS in m/s.
    pub speed: (f64, f64, usize),
    /// (min, max, points) of gamma in rad.
    pub gamma: (f64, f64, usize),
    /// (min, max, points) of h in m.
    pub altitude: (f64, f64, usize),
}

impl EnvelopeGrid {
    /// The thesis's envelope with `nv x ngamma x nh` points (`4x5x5` by default in the CLI).
    pub fn thesis(nv: usize, ngamma: usize, nh: usize) -> Self {
        Self {
            speed: (230.0, 245.0, nv),
            gamma: (-10f64.to_radians(), 10f64.to_radians(), ngamma),
            altitude: (6000.0, 10000.0, nh),
        }
    }

    fn axis((lo, hi, n): (f64, f64, usize)) -> Vec<f64> {
        match n {
            0 => vec![],
            1 => vec![0.5 * (lo + hi)],
            _ => (0..n)
                .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
                .collect(),
        }
    }

    /// Every grid point as (speed, gamma, altitude).
    pub fn points(&self) -> Vec<(f64, f64, f64)> {
        let mut out = Vec::new();
        for &v in &Self::axis(self.speed) {
            for &g in &Self::axis(self.gamma) {
                for &h in &Self::axis(self.altitude) {
                    out.push((v, g, h));
                }
            }
        }
        out
    }
}

/// One linearized grid point.
#[derive(Debug, Clone)]
pub struct EnvelopePoint {
    pub speed: f64,
    pub gamma: f64,
    pub altitude: f64,
    pub model: Linearization,
}

/// Why the sweep stopped.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum EnvelopeError {
    #[error("no trim at V = {speed} m/s, gamma = {gamma_deg:.2} deg, h = {altitude} m: {source}")]
    Trim {
        speed: f64,
        gamma_deg: f64,
        altitude: f64,
        source: TrimError,
    },
    #[error("the grid needs at least one point per axis, it has {0:?}")]
    EmptyGrid((usize, usize, usize)),
}

/// Trims and linearizes at every grid point. The thrust limits are NOT enforced: the thesis's
/// corner gamma = +10 deg needs more thrust than a 747-100 has at these altitudes and
/// gamma = -10 deg needs negative thrust (speed brakes), yet the thesis linearized there; the
/// surface limits are enforced.
pub fn sweep(ac: &Aircraft, grid: &EnvelopeGrid) -> Result<Vec<EnvelopePoint>, EnvelopeError> {
    let dims = (grid.speed.2, grid.gamma.2, grid.altitude.2);
    if dims.0 == 0 || dims.1 == 0 || dims.2 == 0 {
        return Err(EnvelopeError::EmptyGrid(dims));
    }
    grid.points()
        .into_iter()
        .map(|(speed, gamma, altitude)| {
            let req = TrimRequest {
                speed,
                altitude,
                gamma,
                stabilizer: ac.reference.stabilizer,
                enforce_thrust_limit: false,
            };
            trim_and_linearize(ac, &req)
                .map(|model| EnvelopePoint {
                    speed,
                    gamma,
                    altitude,
                    model,
                })
                .map_err(|source| EnvelopeError::Trim {
                    speed,
                    gamma_deg: gamma.to_degrees(),
                    altitude,
                    source,
                })
        })
        .collect()
}
