//! The identification study of a scenario: `[identification]`, Section 2.3.1 on listed
//! linearizations (inline tables or an `ftc identify` file) or on a flight envelope.
//!
//! This module checks the section ([`IdentificationSpec::source`],
//! [`IdentificationSpec::options`]), builds the linearizations from their tables
//! ([`models_from_tables`]) and identifies them ([`identify_models`]). Reading a file is
//! the caller's (this crate parses no TOML), and so is sweeping an envelope, which needs an
//! aircraft: `b747-dynamics` does it for the B747 and hands the linearizations back here.

use crate::report::IdentificationReport;
use crate::{identify, Grouping, IdentifyOptions, LftError, NormBoundedModel};
use faer::Mat;
use ftc_core::matrix::from_rows;
use ftc_core::values::in_range;
use ftc_core::{MatrixError, ValueError};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Largest envelope grid a scenario may ask for (each point is a trim and a linearization).
pub const MAX_ENVELOPE_POINTS: usize = 2000;

/// Linearized models `(A_i, B_i)` in the order given, `B` with 0 columns when absent.
pub type Linearizations = Vec<(Mat<f64>, Mat<f64>)>;

/// `[identification]`: Section 2.3.1 on a set of linearizations: inline
/// `[[identification.models]]`, an `ftc identify` `file`, or an aircraft's `envelope`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdentificationSpec {
    /// Inline linearizations (`[[identification.models]]`).
    #[serde(default)]
    pub models: Vec<ModelMatrices>,
    /// An `ftc identify` TOML file of `[[model]]` tables, relative to the scenario.
    pub file: Option<PathBuf>,
    /// Linearize the aircraft over an envelope grid instead.
    pub envelope: Option<EnvelopeSpec>,
    /// `entry` (default), `column`, `row` or `any`.
    pub grouping: Option<String>,
    /// [`crate::IdentifyOptions::certainty_absolute`] (default 0).
    pub certainty_absolute: Option<f64>,
    /// [`crate::IdentifyOptions::certainty_relative`] (default 0).
    pub certainty_relative: Option<f64>,
}

/// `[[identification.models]]` (and `[[model]]` of an `ftc identify` file): one
/// linearization, `B` in every model or in none.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelMatrices {
    /// The state matrix `A_i` (`n x n`), as rows.
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    /// The input matrix `B_i` (`n x m`), as rows.
    #[serde(rename = "B")]
    pub b: Option<Vec<Vec<f64>>>,
}

/// `[identification.envelope]`: points per axis of the envelope (speed x flight-path angle
/// x altitude).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvelopeSpec {
    /// Points along speed, flight-path angle and altitude.
    pub grid: [usize; 3],
}

/// Where the linearizations of an identification come from.
#[derive(Debug, Clone, Copy)]
pub enum Source<'a> {
    /// Inline tables.
    Tables(&'a [ModelMatrices]),
    /// An `ftc identify` file, relative to the scenario.
    File(&'a Path),
    /// The aircraft's envelope on this grid (checked: at least 2 x 1 x 2, at most
    /// [`MAX_ENVELOPE_POINTS`] points).
    Envelope([usize; 3]),
}

/// Why an identification was refused or failed.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum StudyError {
    /// A key that does not fit; the message starts with the key path.
    #[error("{message}")]
    Invalid {
        /// The key path, e.g. `identification.grouping`.
        key: String,
        /// The full message, key path first.
        message: String,
    },
    /// A number out of its range.
    #[error(transparent)]
    Value(#[from] ValueError),
    /// A matrix of table `index` (1-based) of `origin`.
    #[error("{origin}: {table} {index}: {source}")]
    Matrix {
        /// Where the tables come from (a file or key), as the caller named it.
        origin: String,
        /// What one table is called there (e.g. `model`).
        table: String,
        /// 1-based number of the table.
        index: usize,
        /// The shape or finiteness problem.
        #[source]
        source: Box<MatrixError>,
    },
    /// Section 2.3.1 refused the models of `origin`.
    #[error("{origin}: {source}")]
    Identify {
        /// Where the models come from.
        origin: String,
        /// Why the identification failed.
        #[source]
        source: Box<LftError>,
    },
}

fn invalid(key: &str, message: String) -> StudyError {
    StudyError::Invalid {
        key: key.to_owned(),
        message,
    }
}

/// The grouping named `entry` (or `per-entry`), `column`, `row` or `any`.
pub fn grouping_named(name: &str) -> Option<Grouping> {
    match name {
        "entry" | "per-entry" => Some(Grouping::PerEntry),
        "column" => Some(Grouping::Column),
        "row" => Some(Grouping::Row),
        "any" => Some(Grouping::Any),
        _ => None,
    }
}

impl IdentificationSpec {
    /// The one source the section names, checked.
    pub fn source(&self) -> Result<Source<'_>, StudyError> {
        let given = [
            !self.models.is_empty(),
            self.file.is_some(),
            self.envelope.is_some(),
        ];
        if given.iter().filter(|x| **x).count() != 1 {
            return Err(invalid(
                "identification",
                "identification: give exactly one of [[identification.models]], file or envelope"
                    .into(),
            ));
        }
        if let Some(env) = &self.envelope {
            let [a, b, c] = env.grid;
            let points = a.saturating_mul(b).saturating_mul(c);
            if a < 2 || b < 1 || c < 2 || points > MAX_ENVELOPE_POINTS {
                return Err(invalid("identification.envelope.grid", format!(
                    "identification.envelope.grid = [{a}, {b}, {c}]: need at least 2 speeds, 1 flight-path angle and 2 altitudes, and at most {MAX_ENVELOPE_POINTS} points"
                )));
            }
            if self.grouping.is_some() || self.certainty_absolute.is_some() {
                return Err(invalid("identification", 
                    "identification: grouping and certainty_absolute apply to listed models; the envelope uses one δ per entry that varies by more than 1e-10".into(),
                ));
            }
            return Ok(Source::Envelope(env.grid));
        }
        Ok(match &self.file {
            Some(f) => Source::File(f),
            None => Source::Tables(&self.models),
        })
    }

    /// The identification options the section sets (the rest default).
    pub fn options(&self) -> Result<IdentifyOptions, StudyError> {
        let mut options = IdentifyOptions::default();
        if let Some(g) = &self.grouping {
            options.grouping = grouping_named(g).ok_or_else(|| {
                invalid(
                    "identification.grouping",
                    format!("identification.grouping = \"{g}\": use entry, column, row or any"),
                )
            })?;
        }
        if let Some(c) = self.certainty_absolute {
            options.certainty_absolute =
                in_range("identification.certainty_absolute", c, 0.0, f64::MAX)?;
        }
        if let Some(c) = self.certainty_relative {
            options.certainty_relative =
                in_range("identification.certainty_relative", c, 0.0, 1.0)?;
        }
        Ok(options)
    }
}

/// The linearizations of a list of `A`/`B` tables; `origin` (a file or key) and
/// `table_name` (how one entry is called there) name them in errors.
pub fn models_from_tables(
    tables: &[ModelMatrices],
    origin: &str,
    table_name: &str,
) -> Result<Linearizations, StudyError> {
    if tables.is_empty() {
        return Err(invalid(
            origin,
            format!(
            "{origin}: no {table_name} tables (each needs A, and optionally B, as arrays of rows)"
        ),
        ));
    }
    let with_b = tables[0].b.is_some();
    let mut models = Vec::with_capacity(tables.len());
    for (i, table) in tables.iter().enumerate() {
        let at = |source| StudyError::Matrix {
            origin: origin.to_owned(),
            table: table_name.to_owned(),
            index: i + 1,
            source: Box::new(source),
        };
        let a = from_rows("A", &table.a).map_err(at)?;
        let b = match (&table.b, with_b) {
            (Some(b), true) => from_rows("B", b).map_err(at)?,
            (None, false) => Mat::zeros(a.nrows(), 0),
            (Some(_), false) | (None, true) => {
                return Err(invalid(origin, format!(
                    "{origin}: {table_name} {} {} B but {table_name} 1 {}; give B in every model or in none",
                    i + 1,
                    if table.b.is_some() { "has" } else { "has no" },
                    if with_b { "has one" } else { "has none" },
                )))
            }
        };
        models.push((a, b));
    }
    Ok(models)
}

/// Section 2.3.1 on `models`: the report and the identified model; `origin` names the
/// models in errors.
pub fn identify_models(
    models: &[(Mat<f64>, Mat<f64>)],
    options: &IdentifyOptions,
    origin: &str,
) -> Result<(IdentificationReport, NormBoundedModel), StudyError> {
    let id = identify(models, options).map_err(|source| StudyError::Identify {
        origin: origin.to_owned(),
        source: Box::new(source),
    })?;
    let report = IdentificationReport::new(&id, options.grouping);
    Ok((report, id.model))
}
