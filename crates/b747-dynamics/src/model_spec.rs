//! A scenario's `[model]`: the linear model its designs and simulation use. It is the
//! thesis's Appendix B model (the default, or `builtin = "appendix_b"`), a model `file`, or
//! this crate's nonlinear B747 (`aircraft = "b747"`) trimmed at `trim` and linearized there,
//! whose aircraft a simulation may then fly in deviation coordinates ([`TrimmedB747`]).

use crate::{linearize, trim, Aircraft, DeviationPlant, TrimError, TrimRequest};
use ftc_core::{LinearModel, ModelError};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// `[model]`: `builtin = "appendix_b"` (the default), `file = "path"` (relative to the
/// scenario file), or `aircraft = "b747"` with `trim = { speed, altitude, gamma_deg }`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// A model compiled into the crate: `appendix_b` (thesis Appendix B).
    pub builtin: Option<String>,
    /// A linear model TOML file, relative to the scenario file.
    pub file: Option<PathBuf>,
    /// The nonlinear aircraft to trim and linearize: `b747`.
    pub aircraft: Option<String>,
    /// Where to trim `aircraft` (required with it).
    pub trim: Option<TrimSpec>,
}

/// `[model.trim]`: a trim point of the nonlinear B747 (m/s, m, degrees).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrimSpec {
    /// True airspeed, m/s.
    pub speed: f64,
    /// Altitude, m.
    pub altitude: f64,
    /// Flight-path angle, degrees (default 0: level flight).
    #[serde(default)]
    pub gamma_deg: f64,
}

/// The nonlinear B747 about its trim point, in deviation coordinates (state `x - x*`, input
/// `u - u*`, the coordinates of the linear model). Surfaces are clamped to Table A.1 and
/// thrust to the engines' range.
pub type TrimmedB747 = DeviationPlant<Aircraft>;

/// Why `[model]` gives no model.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ModelSpecError {
    /// Keys that do not fit together; the message names them.
    #[error("{0}")]
    Invalid(String),
    /// The model file or the embedded model could not be read.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The aircraft has no trim at the point asked for.
    #[error("model.trim: {0}")]
    Trim(#[from] TrimError),
    /// The trim point does not fit the aircraft.
    #[error("model.trim: {0}")]
    Plant(#[from] crate::SimError),
}

impl ModelSpec {
    /// The trim point of `aircraft = "b747"` (`None` for a linear model), checked against
    /// the other keys.
    pub fn aircraft_trim(&self) -> Result<Option<TrimSpec>, ModelSpecError> {
        let given = [
            self.builtin.is_some(),
            self.file.is_some(),
            self.aircraft.is_some(),
        ];
        if given.iter().filter(|g| **g).count() > 1 {
            return Err(ModelSpecError::Invalid(
                "model: give one of `builtin`, `file` or `aircraft`".into(),
            ));
        }
        if self.trim.is_some() && self.aircraft.is_none() {
            return Err(ModelSpecError::Invalid(
                "model.trim: a trim point belongs to `aircraft = \"b747\"` (the nonlinear model); a linear model has none".into(),
            ));
        }
        let Some(a) = &self.aircraft else {
            return Ok(None);
        };
        if a != "b747" {
            return Err(ModelSpecError::Invalid(format!(
                "model.aircraft: `{a}` is not a nonlinear model of this tool; the only one is `b747`"
            )));
        }
        match self.trim {
            Some(t) => Ok(Some(t)),
            None => Err(ModelSpecError::Invalid(
                "model.aircraft = \"b747\" needs model.trim = { speed = .., altitude = .., gamma_deg = .. } (m/s, m, deg)".into(),
            )),
        }
    }

    /// The linear model this section names; `base` is the directory a `file` is relative
    /// to. The aircraft is trimmed and linearized.
    pub fn linear_model(&self, base: &Path) -> Result<LinearModel, ModelSpecError> {
        if let Some(t) = self.aircraft_trim()? {
            return Ok(trimmed_b747(t)?.0);
        }
        match (&self.builtin, &self.file) {
            (None, Some(f)) => Ok(LinearModel::from_file(base.join(f))?),
            (Some(b), None) if b != "appendix_b" => Err(ModelSpecError::Invalid(format!(
                "model.builtin: `{b}` is not a built-in model; the only one is `appendix_b`"
            ))),
            _ => Ok(LinearModel::from_toml_str(
                crate::calibration::APPENDIX_B_TOML,
            )?),
        }
    }
}

impl ModelSpec {
    /// The nonlinear B747 this section trims (`aircraft = "b747"` with `trim`), linearized
    /// there, and the aircraft about that trim ([`trimmed_b747`]), for a simulation that flies
    /// the aircraft itself; `flown_by` names that simulation in the error.
    pub fn flown_aircraft(
        &self,
        flown_by: &str,
    ) -> Result<(LinearModel, TrimmedB747), ModelSpecError> {
        match self.aircraft_trim()? {
            Some(t) => trimmed_b747(t),
            None => Err(ModelSpecError::Invalid(format!(
                "{flown_by} flies the aircraft of [model] aircraft = \"b747\" with trim = {{ speed, altitude, gamma_deg }}; give that [model]"
            ))),
        }
    }
}

/// The nonlinear B747 trimmed at `t` and linearized there (a model with the thesis's states
/// and inputs, in the Appendix B order and units, without norm-bounded uncertainty), and the
/// aircraft about the same trim point.
pub fn trimmed_b747(t: TrimSpec) -> Result<(LinearModel, TrimmedB747), ModelSpecError> {
    let TrimSpec {
        speed,
        altitude,
        gamma_deg,
    } = t;
    let ac = Aircraft::b747();
    let point = trim(
        &ac,
        &TrimRequest::new(&ac, speed, altitude, gamma_deg.to_radians()),
    )?;
    let lin = linearize(&ac, &point);
    let plant = DeviationPlant::new(ac.clone(), point.x.to_vec(), point.u.to_vec())?;
    let model = lin.to_linear_model(
        format!("b747_linearized_V{speed}_h{altitude}_gamma{gamma_deg}"),
        format!(
            "the nonlinear B747 of b747-dynamics trimmed at V = {speed} m/s, h = {altitude} m, gamma = {gamma_deg} deg and linearized there"
        ),
    )?;
    Ok((model, plant))
}
