//! Linearizations over the thesis's flight envelope (Section 2.3): V_TAS in [230, 245] m/s,
//! gamma in [-10, +10] deg, h in [6000, 10000] m, on a configurable grid, and the
//! norm-bounded model identified from them ([`identify_envelope`], Section 2.3.1).

use crate::aircraft::Aircraft;
use crate::trim::{trim_and_linearize, Linearization, TrimError, TrimRequest};
use crate::{input, state};
use ftc_core::matrix::to_rows;
use lft_uncertainty::report::{parameter_reports, FactorsReport, ParameterReport};
use lft_uncertainty::{IdentifyOptions, LftError, NormBoundedModel};
use serde::Serialize;
use std::fmt::Write;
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
    /// True airspeed, m/s.
    pub speed: f64,
    /// Flight-path angle, rad.
    pub gamma: f64,
    /// Altitude, m.
    pub altitude: f64,
    /// The trim and the linearization `(A, B)` there.
    pub model: Linearization,
}

/// Why the sweep stopped.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum EnvelopeError {
    /// A grid point could not be trimmed.
    #[error("no trim at V = {speed} m/s, gamma = {gamma_deg:.2} deg, h = {altitude} m: {source}")]
    Trim {
        /// True airspeed of the point, m/s.
        speed: f64,
        /// Flight-path angle of the point, degrees.
        gamma_deg: f64,
        /// Altitude of the point, m.
        altitude: f64,
        /// Why the trim failed.
        source: TrimError,
    },
    /// An axis of the grid has no points: `(speed, gamma, altitude)` counts.
    #[error("the grid needs at least one point per axis, it has {0:?}")]
    EmptyGrid((usize, usize, usize)),
    /// Section 2.3.1 refused the grid's linearizations.
    #[error("identification of the envelope models: {0}")]
    Identification(#[source] LftError),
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

/// One grid model of the envelope report.
#[derive(Debug, Serialize)]
pub struct EnvelopeModelReport {
    /// True airspeed, m/s.
    pub speed: f64,
    /// Flight-path angle, degrees.
    pub gamma_deg: f64,
    /// Altitude, m.
    pub altitude: f64,
    /// The linearization's `A` (10 x 10), as rows.
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    /// The linearization's `B` (10 x 8), as rows.
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    /// Trim angle of attack, degrees.
    pub alpha_deg: f64,
    /// Trim thrust of one engine, N.
    pub thrust_per_engine_n: f64,
}

/// The grid: points per axis and the ranges.
#[derive(Debug, Serialize)]
pub struct EnvelopeParameters {
    /// Points along speed, flight-path angle and altitude.
    pub grid: [usize; 3],
    /// `[min, max]` true airspeed, m/s.
    pub speed_range: [f64; 2],
    /// `[min, max]` flight-path angle, degrees.
    pub gamma_deg_range: [f64; 2],
    /// `[min, max]` altitude, m.
    pub altitude_range: [f64; 2],
    /// Whether trims had to respect the engines' thrust limits (the sweep does not).
    pub thrust_limit_enforced: bool,
}

/// The linearized grid and its Section 2.3.1 identification (one δ per uncertain entry):
/// the JSON of `ftc envelope --json`.
#[derive(Debug, Serialize)]
pub struct EnvelopeReport {
    /// The grid swept.
    pub grid: EnvelopeParameters,
    /// The identified model's matrices.
    #[serde(flatten)]
    pub factors: FactorsReport,
    /// The δ parameters: which entries each moves and with which slope.
    pub parameters: Vec<ParameterReport>,
    /// Entries whose half-range over the grid is at most this count as certain (no δ).
    pub certainty_absolute: f64,
    /// Largest error reproducing a grid model from its fitted δ (A, B).
    pub max_reproduction_error: [f64; 2],
    /// Every grid point's trim and linearization.
    pub models: Vec<EnvelopeModelReport>,
    /// Element-wise spread over the grid: (max - min) / 2 of every entry of A and B.
    pub a_half_range: Vec<Vec<f64>>,
    /// The same for `B` (10 x 8), as rows.
    pub b_half_range: Vec<Vec<f64>>,
}

/// The envelope's identification: the report, the norm-bounded model and the
/// linearizations `(A_i, B_i)` it was identified from.
#[derive(Debug)]
pub struct EnvelopeIdentification {
    /// What `ftc envelope --json` prints.
    pub report: EnvelopeReport,
    /// The identified model `A0 + E1 Δ1 F1`, `B0 + E2 Δ2 F2` (Section 2.3.1).
    pub model: NormBoundedModel,
    /// The grid's `(A_i, B_i)` (10 x 10 and 10 x 8), in grid order.
    pub linearizations: Vec<(faer::Mat<f64>, faer::Mat<f64>)>,
}

/// Sweeps the thesis's envelope on a `(speeds, flight-path angles, altitudes)` grid and
/// identifies the norm-bounded model of its linearizations (Section 2.3.1).
pub fn identify_envelope(
    ac: &Aircraft,
    grid: (usize, usize, usize),
) -> Result<EnvelopeIdentification, EnvelopeError> {
    let g = EnvelopeGrid::thesis(grid.0, grid.1, grid.2);
    let points = sweep(ac, &g)?;
    let pairs: Vec<(faer::Mat<f64>, faer::Mat<f64>)> = points
        .iter()
        .map(|p| (p.model.a.clone(), p.model.b.clone()))
        .collect();
    // Differences leave ~1e-13 of noise in entries that are zero by symmetry; 1e-10 keeps
    // every physical variation (the engine columns move by ~1e-9) and drops the noise.
    let certainty_absolute = 1e-10;
    let options = IdentifyOptions {
        certainty_absolute,
        ..Default::default()
    };
    let id = lft_uncertainty::identify(&pairs, &options).map_err(EnvelopeError::Identification)?;
    let report = EnvelopeReport {
        grid: EnvelopeParameters {
            grid: [grid.0, grid.1, grid.2],
            speed_range: [g.speed.0, g.speed.1],
            gamma_deg_range: [g.gamma.0.to_degrees(), g.gamma.1.to_degrees()],
            altitude_range: [g.altitude.0, g.altitude.1],
            thrust_limit_enforced: false,
        },
        factors: FactorsReport::of(&id.model),
        parameters: parameter_reports(&id.parameters),
        certainty_absolute,
        max_reproduction_error: [id.verification.max_error_a, id.verification.max_error_b],
        models: points
            .iter()
            .map(|p| EnvelopeModelReport {
                speed: p.speed,
                gamma_deg: p.gamma.to_degrees(),
                altitude: p.altitude,
                a: to_rows(p.model.a.as_ref()),
                b: to_rows(p.model.b.as_ref()),
                alpha_deg: p.model.trim.alpha_deg(),
                thrust_per_engine_n: p.model.trim.u[input::ENGINE1] * ac.engines.thrust_unit,
            })
            .collect(),
        // The identification's slopes are the entrywise half-ranges (max - min)/2 over the
        // grid, taken before the certainty tolerance.
        a_half_range: to_rows(id.a_slope.as_ref()),
        b_half_range: to_rows(id.b_slope.as_ref()),
    };
    Ok(EnvelopeIdentification {
        report,
        model: id.model,
        linearizations: pairs,
    })
}

impl EnvelopeReport {
    /// The readable report of `ftc envelope`.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let p = &self.grid;
        let _ = writeln!(
            out,
            "B747 linearized on a {}x{}x{} grid: V in {:?} m/s, gamma in {:?} deg, h in {:?} m ({} models)",
            p.grid[0], p.grid[1], p.grid[2], p.speed_range, p.gamma_deg_range, p.altitude_range, self.models.len()
        );
        let n_a = self.parameters_in_a();
        let _ = writeln!(
            out,
            "identified (Section 2.3.1): {} parameters in A (E1 {}x{}), {} in B (E2 {}x{}); reproduction error {:.1e} (A), {:.1e} (B)",
            n_a,
            self.factors.e1.len(),
            self.factors.e1.first().map_or(0, Vec::len),
            self.parameters.len() - n_a,
            self.factors.e2.len(),
            self.factors.e2.first().map_or(0, Vec::len),
            self.max_reproduction_error[0],
            self.max_reproduction_error[1]
        );
        let _ = writeln!(out, "largest half-ranges of the A entries over the grid:");
        let mut entries: Vec<(f64, usize, usize)> = Vec::new();
        for (i, row) in self.a_half_range.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                entries.push((*v, i, j));
            }
        }
        entries.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (v, i, j) in entries.iter().take(12) {
            let _ = writeln!(
                out,
                "  A[{}, {}]: {v:.4e}",
                state::NAMES[*i],
                state::NAMES[*j]
            );
        }
        out
    }

    fn parameters_in_a(&self) -> usize {
        self.parameters.iter().filter(|q| q.matrix == "A").count()
    }

    /// The key numbers, one line (a scenario's summary and its pages).
    pub fn lines(&self) -> Vec<String> {
        use ftc_core::text::short;
        let n_a = self.parameters_in_a();
        vec![format!(
            "envelope identification from {} trimmed linearizations (grid {:?}): {} uncertain parameters in A (E1 {}x{}), {} in B (E2 {}x{}); reproduction error {} (A), {} (B)",
            self.models.len(),
            self.grid.grid,
            n_a,
            self.factors.e1.len(),
            self.factors.e1.first().map_or(0, Vec::len),
            self.parameters.len() - n_a,
            self.factors.e2.len(),
            self.factors.e2.first().map_or(0, Vec::len),
            short(self.max_reproduction_error[0]),
            short(self.max_reproduction_error[1])
        )]
    }
}
