//! `ftc trim`, `ftc linearize` and `ftc envelope`: the nonlinear 747 of `b747-dynamics`.
//! Reports only; every number comes from `b747_dynamics` (and, for the envelope model,
//! `lft_uncertainty::identify`).

use crate::FtcError;
use b747_dynamics::envelope::{sweep, EnvelopeGrid};
use b747_dynamics::report::{LinearizationReport, TrimReport};
use b747_dynamics::{input, linearize, state, trim, Aircraft, TrimRequest};
use ftc_core::matrix::to_rows;
use serde::Serialize;
use std::fmt::Write;

/// The flight condition given on the command line.
#[derive(Debug, Clone, Copy)]
pub struct Condition {
    pub speed: f64,
    pub altitude: f64,
    pub gamma_deg: f64,
    /// Stabilizer setting held in trim, degrees (default: the data file's reference, 0).
    pub stabilizer_deg: Option<f64>,
}

fn request(ac: &Aircraft, c: &Condition) -> TrimRequest {
    let mut req = TrimRequest::new(ac, c.speed, c.altitude, c.gamma_deg.to_radians());
    if let Some(s) = c.stabilizer_deg {
        req.stabilizer = s.to_radians();
    }
    req
}

/// `ftc trim`.
pub fn trim_command(c: &Condition) -> Result<TrimReport, FtcError> {
    let ac = Aircraft::b747();
    let t = trim(&ac, &request(&ac, c)).map_err(|e| FtcError::Aircraft(e.to_string()))?;
    Ok(TrimReport::new(&ac, c.speed, c.altitude, c.gamma_deg, &t))
}

/// `ftc linearize`.
pub fn linearize_command(c: &Condition) -> Result<LinearizationReport, FtcError> {
    let ac = Aircraft::b747();
    let t = trim(&ac, &request(&ac, c)).map_err(|e| FtcError::Aircraft(e.to_string()))?;
    LinearizationReport::new(c.speed, c.altitude, c.gamma_deg, &linearize(&ac, &t))
        .map_err(|e| FtcError::Aircraft(e.to_string()))
}

/// The nonlinear B747 trimmed at (`speed` m/s, `altitude` m, `gamma_deg`) and linearized
/// there: a scenario's `[model] aircraft = "b747"`. The states and inputs are the thesis's
/// (the Appendix B model's names and units, which `b747-dynamics` uses in the same order);
/// the model carries no norm-bounded uncertainty.
pub fn linearized_b747(
    speed: f64,
    altitude: f64,
    gamma_deg: f64,
) -> Result<ftc_core::LinearModel, FtcError> {
    Ok(trimmed_b747(speed, altitude, gamma_deg)?.0)
}

/// The nonlinear B747 about its trim point, in deviation coordinates (state `x - x*`, input
/// `u - u*`, the coordinates of the linear model): what a simulation with
/// `plant = "nonlinear_b747"` flies. Surfaces are clamped to Table A.1 and thrust to the
/// engines' range.
pub type TrimmedB747 = b747_dynamics::DeviationPlant<Aircraft>;

/// [`linearized_b747`] and the nonlinear aircraft about the same trim point.
pub fn trimmed_b747(
    speed: f64,
    altitude: f64,
    gamma_deg: f64,
) -> Result<(ftc_core::LinearModel, TrimmedB747), FtcError> {
    let c = Condition {
        speed,
        altitude,
        gamma_deg,
        stabilizer_deg: None,
    };
    let ac = Aircraft::b747();
    let t =
        trim(&ac, &request(&ac, &c)).map_err(|e| FtcError::Aircraft(format!("model.trim: {e}")))?;
    let lin = linearize(&ac, &t);
    let plant = b747_dynamics::DeviationPlant::new(ac.clone(), t.x.to_vec(), t.u.to_vec())
        .map_err(|e| FtcError::Aircraft(e.to_string()))?;
    let model = lin
        .to_linear_model(
            format!("b747_linearized_V{speed}_h{altitude}_gamma{gamma_deg}"),
            format!(
                "the nonlinear B747 of b747-dynamics trimmed at V = {speed} m/s, h = {altitude} m, gamma = {gamma_deg} deg and linearized there"
            ),
        )?;
    Ok((model, plant))
}

/// The most points per axis of `ftc envelope --grid`.
pub const MAX_GRID_POINTS: usize = 50;

/// Parses `--grid 4x5x5` (speed x gamma x altitude points).
pub fn parse_grid(text: &str) -> Result<(usize, usize, usize), FtcError> {
    let parts: Vec<&str> = text.split('x').collect();
    let bad = || {
        FtcError::Input(format!(
            "--grid {text}: expected NVxNGxNH with each between 1 and {MAX_GRID_POINTS}, e.g. 4x5x5"
        ))
    };
    if parts.len() != 3 {
        return Err(bad());
    }
    let n: Vec<usize> = parts
        .iter()
        .map(|p| p.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad())?;
    if n.iter().any(|&k| k == 0 || k > MAX_GRID_POINTS) {
        return Err(bad());
    }
    Ok((n[0], n[1], n[2]))
}

/// One grid model of `ftc envelope --json`.
#[derive(Debug, Serialize)]
pub struct EnvelopeModelOutput {
    pub speed: f64,
    pub gamma_deg: f64,
    pub altitude: f64,
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    pub alpha_deg: f64,
    pub thrust_per_engine_n: f64,
}

/// `ftc envelope --json`: the linearized grid and its Section 2.3.1 identification
/// (`lft_uncertainty::identify`, one δ per uncertain entry).
#[derive(Debug, Serialize)]
pub struct EnvelopeOutput {
    /// Grid: points per axis and the ranges.
    pub grid: EnvelopeParameters,
    /// The identified model's matrices.
    #[serde(flatten)]
    pub factors: lft_uncertainty::report::FactorsReport,
    /// The δ parameters: which entries each moves and with which slope.
    pub parameters: Vec<lft_uncertainty::report::ParameterReport>,
    /// Entries whose half-range over the grid is at most this count as certain (no δ).
    pub certainty_absolute: f64,
    /// Largest error reproducing a grid model from its fitted δ (A, B).
    pub max_reproduction_error: [f64; 2],
    pub models: Vec<EnvelopeModelOutput>,
    /// Element-wise spread over the grid: (max - min) / 2 of every entry of A and B.
    pub a_half_range: Vec<Vec<f64>>,
    pub b_half_range: Vec<Vec<f64>>,
}

#[derive(Debug, Serialize)]
pub struct EnvelopeParameters {
    pub grid: [usize; 3],
    pub speed_range: [f64; 2],
    pub gamma_deg_range: [f64; 2],
    pub altitude_range: [f64; 2],
    pub thrust_limit_enforced: bool,
}

impl EnvelopeOutput {
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let p = &self.grid;
        let _ = writeln!(
            out,
            "B747 linearized on a {}x{}x{} grid: V in {:?} m/s, gamma in {:?} deg, h in {:?} m ({} models)",
            p.grid[0], p.grid[1], p.grid[2], p.speed_range, p.gamma_deg_range, p.altitude_range, self.models.len()
        );
        let n_a = self.parameters.iter().filter(|q| q.matrix == "A").count();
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
}

/// `ftc envelope`.
pub fn envelope_command(grid: (usize, usize, usize)) -> Result<EnvelopeOutput, FtcError> {
    Ok(envelope_study(grid)?.0)
}

/// The envelope sweep and its identification: the report, the identified norm-bounded
/// model and the linearizations `(A_i, B_i)` it was identified from.
pub fn envelope_study(
    grid: (usize, usize, usize),
) -> Result<
    (
        EnvelopeOutput,
        lft_uncertainty::NormBoundedModel,
        crate::identify::Models,
    ),
    FtcError,
> {
    let ac = Aircraft::b747();
    let g = EnvelopeGrid::thesis(grid.0, grid.1, grid.2);
    let points = sweep(&ac, &g).map_err(|e| FtcError::Aircraft(e.to_string()))?;
    let pairs: Vec<(faer::Mat<f64>, faer::Mat<f64>)> = points
        .iter()
        .map(|p| (p.model.a.clone(), p.model.b.clone()))
        .collect();
    // Differences leave ~1e-13 of noise in entries that are zero by symmetry; 1e-10 keeps
    // every physical variation (the engine columns move by ~1e-9) and drops the noise.
    let certainty_absolute = 1e-10;
    let options = lft_uncertainty::IdentifyOptions {
        certainty_absolute,
        ..Default::default()
    };
    let id = lft_uncertainty::identify(&pairs, &options)
        .map_err(|e| FtcError::Aircraft(format!("identification of the envelope models: {e}")))?;
    let parameters = lft_uncertainty::report::parameter_reports(&id.parameters);
    // The identification's slopes are the entrywise half-ranges (max - min)/2 over the grid,
    // taken before the certainty tolerance.
    let a_half_range = to_rows(id.a_slope.as_ref());
    let b_half_range = to_rows(id.b_slope.as_ref());
    let m = &id.model;
    let report = EnvelopeOutput {
        grid: EnvelopeParameters {
            grid: [grid.0, grid.1, grid.2],
            speed_range: [g.speed.0, g.speed.1],
            gamma_deg_range: [g.gamma.0.to_degrees(), g.gamma.1.to_degrees()],
            altitude_range: [g.altitude.0, g.altitude.1],
            thrust_limit_enforced: false,
        },
        factors: lft_uncertainty::report::FactorsReport::of(m),
        parameters,
        certainty_absolute,
        max_reproduction_error: [id.verification.max_error_a, id.verification.max_error_b],
        models: points
            .iter()
            .map(|p| EnvelopeModelOutput {
                speed: p.speed,
                gamma_deg: p.gamma.to_degrees(),
                altitude: p.altitude,
                a: to_rows(p.model.a.as_ref()),
                b: to_rows(p.model.b.as_ref()),
                alpha_deg: p.model.trim.alpha_deg(),
                thrust_per_engine_n: p.model.trim.u[input::ENGINE1] * ac.engines.thrust_unit,
            })
            .collect(),
        a_half_range,
        b_half_range,
    };
    Ok((report, id.model, pairs))
}
