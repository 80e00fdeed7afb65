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

use crate::FtcError;
use lft_uncertainty::report::IdentificationReport;
use lft_uncertainty::study::{
    grouping_named, identify_models, models_from_tables, Linearizations, ModelMatrices,
};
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

/// The models of an identification file, in file order, `B` with 0 columns when absent.
pub fn load_models(path: &Path) -> Result<Linearizations, FtcError> {
    let text = crate::scenario::read_text(path)?;
    let file: IdentifyFile = toml::from_str(&text)
        .map_err(|e| FtcError::Input(format!("{}: {}", path.display(), e.message())))?;
    Ok(models_from_tables(
        &file.model,
        &path.display().to_string(),
        "[[model]]",
    )?)
}

/// Parses a `--grouping` value.
pub fn parse_grouping(name: &str) -> Result<Grouping, FtcError> {
    grouping_named(name).ok_or_else(|| {
        FtcError::Input(format!(
            "--grouping {name}: expected entry, column, row or any"
        ))
    })
}

/// `ftc identify FILE`.
pub fn identify(path: &Path, options: &IdentifyOptions) -> Result<IdentificationReport, FtcError> {
    let models = load_models(path)?;
    Ok(identify_models(&models, options, &path.display().to_string())?.0)
}
