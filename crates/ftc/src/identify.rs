//! `ftc identify FILE.toml`: the black-box identification of thesis Section 2.3.1 on a list
//! of linearized models. Reading the file and shaping the report only; the numerics are
//! `lft_uncertainty::identify`.
//!
//! File layout (see `configs/identify/example2.toml`):
//! ```toml
//! [[model]]
//! A = [[1.0, 2.0], [0.1, -0.2]]
//! B = [[1.0], [0.0]]      # optional, but then in every model
//! [[model]]
//! ...
//! ```

use crate::scenario::ModelMatrices;
use crate::FtcError;
use faer::Mat;
use ftc_core::matrix::from_rows;
use lft_uncertainty::report::IdentificationReport;
use lft_uncertainty::{Grouping, IdentifyOptions};
use serde::Deserialize;
use std::path::Path;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct IdentifyFile {
    // Read for the file's reader only; the report does not echo them.
    #[serde(default)]
    #[allow(dead_code)]
    name: String,
    #[serde(default)]
    #[allow(dead_code)]
    description: String,
    #[serde(default)]
    model: Vec<ModelMatrices>,
}

/// Linearized models `(A_i, B_i)`, in file order.
pub type Models = Vec<(Mat<f64>, Mat<f64>)>;

/// The models of an identification file, in file order, `B` with 0 columns when absent.
pub fn load_models(path: &Path) -> Result<Models, FtcError> {
    let text = crate::scenario::read_text(path)?;
    let file: IdentifyFile = toml::from_str(&text)
        .map_err(|e| FtcError::Input(format!("{}: {}", path.display(), e.message())))?;
    models_from_tables(&file.model, &path.display().to_string(), "[[model]]")
}

/// The models of a list of `A`/`B` tables; `origin` (a file or key) and `table` (how one
/// entry is called there) name them in errors.
pub fn models_from_tables(
    tables: &[ModelMatrices],
    origin: &str,
    table_name: &str,
) -> Result<Models, FtcError> {
    if tables.is_empty() {
        return Err(FtcError::Input(format!(
            "{origin}: no {table_name} tables (each needs A, and optionally B, as arrays of rows)"
        )));
    }
    let with_b = tables[0].b.is_some();
    let mut models = Vec::with_capacity(tables.len());
    for (i, table) in tables.iter().enumerate() {
        let at = |e: ftc_core::MatrixError| {
            FtcError::Input(format!("{origin}: {table_name} {}: {e}", i + 1))
        };
        let a = from_rows("A", &table.a).map_err(at)?;
        let b = match (&table.b, with_b) {
            (Some(b), true) => from_rows("B", b).map_err(at)?,
            (None, false) => Mat::zeros(a.nrows(), 0),
            (Some(_), false) | (None, true) => {
                return Err(FtcError::Input(format!(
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

/// Parses a `--grouping` value.
pub fn parse_grouping(name: &str) -> Result<Grouping, FtcError> {
    match name {
        "entry" | "per-entry" => Ok(Grouping::PerEntry),
        "column" => Ok(Grouping::Column),
        "row" => Ok(Grouping::Row),
        "any" => Ok(Grouping::Any),
        other => Err(FtcError::Input(format!(
            "--grouping {other}: expected entry, column, row or any"
        ))),
    }
}

/// `ftc identify FILE`.
pub fn identify(path: &Path, options: &IdentifyOptions) -> Result<IdentificationReport, FtcError> {
    let models = load_models(path)?;
    Ok(identify_models(&models, options, &path.display().to_string())?.0)
}

/// Section 2.3.1 on `models`, the report and the identified model; `origin` names the
/// models in errors.
pub fn identify_models(
    models: &Models,
    options: &IdentifyOptions,
    origin: &str,
) -> Result<(IdentificationReport, lft_uncertainty::NormBoundedModel), FtcError> {
    let id = lft_uncertainty::identify(models, options)
        .map_err(|e| FtcError::Input(format!("{origin}: {e}")))?;
    let report = IdentificationReport::new(&id, options.grouping);
    Ok((report, id.model))
}
