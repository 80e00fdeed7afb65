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
use ftc_core::matrix::{from_rows, to_rows};
use lft_uncertainty::{Grouping, IdentifyOptions, Matrix};
use serde::{Deserialize, Serialize};
use std::fmt::Write;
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

/// One entry moved by a δ (0-based row and column).
#[derive(Debug, Serialize)]
pub struct EntryOutput {
    pub row: usize,
    pub col: usize,
    pub slope: f64,
}

/// One uncertain parameter δ.
#[derive(Debug, Serialize)]
pub struct ParameterOutput {
    /// 1-based number of the δ, A's first (δ1, δ2, ... as in Example 2).
    pub delta: usize,
    /// `"A"` or `"B"`.
    pub matrix: &'static str,
    /// Size of its block `δ I_r` in Δ1 or Δ2.
    pub block_size: usize,
    pub entries: Vec<EntryOutput>,
}

/// How well the model reproduces its inputs.
#[derive(Debug, Serialize)]
pub struct IdentifyVerificationOutput {
    pub max_error_a: f64,
    pub max_error_b: f64,
    pub max_abs_delta: f64,
    pub scale: f64,
}

/// `ftc identify --json`.
#[derive(Debug, Serialize)]
pub struct IdentifyOutput {
    pub models: usize,
    pub grouping: &'static str,
    #[serde(rename = "A0")]
    pub a0: Vec<Vec<f64>>,
    #[serde(rename = "B0")]
    pub b0: Vec<Vec<f64>>,
    #[serde(rename = "E1")]
    pub e1: Vec<Vec<f64>>,
    #[serde(rename = "F1")]
    pub f1: Vec<Vec<f64>>,
    #[serde(rename = "E2")]
    pub e2: Vec<Vec<f64>>,
    #[serde(rename = "F2")]
    pub f2: Vec<Vec<f64>>,
    pub delta1_structure: String,
    pub delta2_structure: String,
    pub parameters: Vec<ParameterOutput>,
    #[serde(rename = "A_min")]
    pub a_min: Vec<Vec<f64>>,
    #[serde(rename = "A_max")]
    pub a_max: Vec<Vec<f64>>,
    #[serde(rename = "B_min")]
    pub b_min: Vec<Vec<f64>>,
    #[serde(rename = "B_max")]
    pub b_max: Vec<Vec<f64>>,
    /// Per input model, the δ of Δ1 then of Δ2 that reproduce it.
    pub input_deltas: Vec<Vec<f64>>,
    pub verification: IdentifyVerificationOutput,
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

fn grouping_name(g: Grouping) -> &'static str {
    match g {
        Grouping::PerEntry => "entry",
        Grouping::Column => "column",
        Grouping::Row => "row",
        Grouping::Any => "any",
    }
}

/// `ftc identify FILE`.
pub fn identify(path: &Path, options: &IdentifyOptions) -> Result<IdentifyOutput, FtcError> {
    let models = load_models(path)?;
    Ok(identify_models(&models, options, &path.display().to_string())?.0)
}

/// The δ parameters as reported: A's first, numbered from 1 as δ1, δ2, ... in Example 2.
pub fn parameter_outputs(parameters: &[lft_uncertainty::Parameter]) -> Vec<ParameterOutput> {
    parameters
        .iter()
        .enumerate()
        .map(|(k, p)| ParameterOutput {
            delta: k + 1,
            matrix: match p.matrix {
                Matrix::A => "A",
                Matrix::B => "B",
            },
            block_size: p.block_size,
            entries: p
                .entries
                .iter()
                .map(|e| EntryOutput {
                    row: e.row,
                    col: e.col,
                    slope: e.slope,
                })
                .collect(),
        })
        .collect()
}

/// Section 2.3.1 on `models`, the report and the identified model; `origin` names the
/// models in errors.
pub fn identify_models(
    models: &Models,
    options: &IdentifyOptions,
    origin: &str,
) -> Result<(IdentifyOutput, lft_uncertainty::NormBoundedModel), FtcError> {
    let id = lft_uncertainty::identify(models, options)
        .map_err(|e| FtcError::Input(format!("{origin}: {e}")))?;
    let parameters = parameter_outputs(&id.parameters);
    let model = &id.model;
    let report = IdentifyOutput {
        models: models.len(),
        grouping: grouping_name(options.grouping),
        a0: to_rows(model.a0()),
        b0: to_rows(model.b0()),
        e1: to_rows(model.e1()),
        f1: to_rows(model.f1()),
        e2: to_rows(model.e2()),
        f2: to_rows(model.f2()),
        delta1_structure: model.delta1().to_string(),
        delta2_structure: model.delta2().to_string(),
        parameters,
        a_min: to_rows(id.a_min.as_ref()),
        a_max: to_rows(id.a_max.as_ref()),
        b_min: to_rows(id.b_min.as_ref()),
        b_max: to_rows(id.b_max.as_ref()),
        input_deltas: id
            .input_deltas
            .iter()
            .map(|d| d.delta1.iter().chain(&d.delta2).copied().collect())
            .collect(),
        verification: IdentifyVerificationOutput {
            max_error_a: id.verification.max_error_a,
            max_error_b: id.verification.max_error_b,
            max_abs_delta: id.verification.max_abs_delta,
            scale: id.verification.scale,
        },
    };
    Ok((report, id.model))
}

fn write_rows(out: &mut String, name: &str, m: &[Vec<f64>]) {
    let cols = m.first().map_or(0, Vec::len);
    let _ = writeln!(out, "{name} ({}x{cols}):", m.len());
    if cols == 0 {
        return;
    }
    for row in m {
        let _ = write!(out, " ");
        for &v in row {
            // Fixed point hides tiny slopes (B747 engine columns are 1e-8); switch to
            // scientific notation outside [1e-3, 1e6).
            if v == 0.0 || (1e-3..1e6).contains(&v.abs()) {
                let _ = write!(out, " {v:>12.6}");
            } else {
                let _ = write!(out, " {v:>12.4e}");
            }
        }
        let _ = writeln!(out);
    }
}

impl IdentifyOutput {
    /// The readable report.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let n_a = self.parameters.iter().filter(|p| p.matrix == "A").count();
        let _ = writeln!(
            out,
            "identified from {} models (grouping: {}): {} parameters in A, {} in B",
            self.models,
            self.grouping,
            n_a,
            self.parameters.len() - n_a
        );
        let _ = writeln!(out, "A = A0 + E1 Δ1 F1, Δ1 = {}", self.delta1_structure);
        let _ = writeln!(out, "B = B0 + E2 Δ2 F2, Δ2 = {}", self.delta2_structure);
        write_rows(&mut out, "A0", &self.a0);
        write_rows(&mut out, "B0", &self.b0);
        let _ = writeln!(out, "parameters (0-based row, col):");
        for p in &self.parameters {
            let entries: Vec<String> = p
                .entries
                .iter()
                .map(|e| format!("{}[{},{}] slope {:.6e}", p.matrix, e.row, e.col, e.slope))
                .collect();
            let block = if p.block_size > 1 {
                format!(" (block δI{})", p.block_size)
            } else {
                String::new()
            };
            let _ = writeln!(out, "  δ{}{}: {}", p.delta, block, entries.join(", "));
        }
        write_rows(&mut out, "E1", &self.e1);
        write_rows(&mut out, "F1", &self.f1);
        write_rows(&mut out, "E2", &self.e2);
        write_rows(&mut out, "F2", &self.f2);
        let v = &self.verification;
        let _ = writeln!(
            out,
            "reproduction of the inputs: max |A_i - (A0 + E1 Δ1_i F1)| = {:.3e}, max |B_i - ...| = {:.3e} (largest entry {:.3e}), max |δ| = {}",
            v.max_error_a, v.max_error_b, v.scale, v.max_abs_delta
        );
        out
    }
}
