//! Linear aircraft models with named signals, and the norm-bounded uncertainty data of
//! thesis (2.6)-(2.7), loaded from TOML model files.
//!
//! File layout (see `configs/models/b747_appendix_b.toml`):
//! ```toml
//! name = "..."
//! states = [{ name = "p", unit = "rad/s", description = "roll rate" }, ...]
//! inputs = [{ name = "elevator", unit = "rad" }, ...]
//! [nominal]
//! A = [[...], ...]   # n x n
//! B = [[...], ...]   # n x m
//! [uncertainty]      # optional; E1/F1 and E2/F2 come in pairs
//! E1 = ...           # n x k1
//! F1 = ...           # k1 x n
//! E2 = ...           # n x k2
//! F2 = ...           # k2 x m
//! ```

use crate::matrix::{expect_shape, from_rows, MatrixError};
use faer::Mat;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A named state or input with its unit.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Signal {
    pub name: String,
    pub unit: String,
    #[serde(default)]
    pub description: String,
}

/// `A = A0 + E1 Δ1 F1`, `B = B0 + E2 Δ2 F2`: the factors of a norm-bounded model.
///
/// Either pair may be absent (no uncertainty in that matrix).
#[derive(Debug, Clone, PartialEq)]
pub struct NormBoundedData {
    pub e1: Option<Mat<f64>>,
    pub f1: Option<Mat<f64>>,
    pub e2: Option<Mat<f64>>,
    pub f2: Option<Mat<f64>>,
}

/// `xdot = A x + B u` with named states and inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    pub name: String,
    pub description: String,
    pub source: String,
    pub states: Vec<Signal>,
    pub inputs: Vec<Signal>,
    /// Nominal state matrix `A0`, `n x n`.
    pub a: Mat<f64>,
    /// Nominal input matrix `B0`, `n x m`.
    pub b: Mat<f64>,
    pub uncertainty: Option<NormBoundedData>,
}

/// Why a model file cannot be used.
#[derive(Debug, Error)]
pub enum ModelError {
    #[error("cannot read model file {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("model file: {0}")]
    Read(#[from] crate::files::InputFileError),
    #[error("model file {path}: {source}")]
    InFile {
        path: PathBuf,
        source: Box<ModelError>,
    },
    #[error("invalid TOML: {0}")]
    Toml(String),
    #[error(transparent)]
    Matrix(#[from] MatrixError),
    #[error("{what}: {count} names given but {matrix} has {dimension}")]
    NameCount {
        what: &'static str,
        count: usize,
        matrix: &'static str,
        dimension: String,
    },
    #[error("{what} name `{name}` is used twice")]
    DuplicateName { what: &'static str, name: String },
    #[error("[uncertainty] has {present} without {missing}; they come as a pair")]
    UnpairedFactor {
        present: &'static str,
        missing: &'static str,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default)]
    source: String,
    states: Vec<Signal>,
    inputs: Vec<Signal>,
    nominal: NominalSection,
    uncertainty: Option<UncertaintySection>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NominalSection {
    #[serde(rename = "A")]
    a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    b: Vec<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct UncertaintySection {
    #[serde(rename = "E1")]
    e1: Option<Vec<Vec<f64>>>,
    #[serde(rename = "F1")]
    f1: Option<Vec<Vec<f64>>>,
    #[serde(rename = "E2")]
    e2: Option<Vec<Vec<f64>>>,
    #[serde(rename = "F2")]
    f2: Option<Vec<Vec<f64>>>,
}

impl LinearModel {
    /// Loads and checks a model file; errors name the file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ModelError> {
        let path = path.as_ref();
        let text = crate::files::read_input(path)?;
        Self::from_toml_str(&text).map_err(|e| ModelError::InFile {
            path: path.to_owned(),
            source: Box::new(e),
        })
    }

    /// Parses and checks a model from TOML text.
    pub fn from_toml_str(text: &str) -> Result<Self, ModelError> {
        let file: ModelFile =
            toml::from_str(text).map_err(|e| ModelError::Toml(one_line(text, &e)))?;
        let a = from_rows("A", &file.nominal.a)?;
        let b = from_rows("B", &file.nominal.b)?;
        let n = a.nrows();
        if n == 0 {
            return Err(MatrixError::Empty { name: "A".into() }.into());
        }
        expect_shape("A", a.as_ref(), n, n, "A must be square")?;
        let m = b.ncols();
        expect_shape(
            "B",
            b.as_ref(),
            n,
            m,
            &format!("B needs one row per state, A is {n}x{n}"),
        )?;
        check_names("state", &file.states, "A", n, format!("{n}x{n}"))?;
        check_names("input", &file.inputs, "B", m, format!("{m} columns"))?;
        let uncertainty = match file.uncertainty {
            None => None,
            Some(section) => Some(uncertainty_from(section, n, m)?),
        };
        Ok(Self {
            name: file.name,
            description: file.description,
            source: file.source,
            states: file.states,
            inputs: file.inputs,
            a,
            b,
            uncertainty,
        })
    }

    pub fn n_states(&self) -> usize {
        self.a.nrows()
    }

    pub fn n_inputs(&self) -> usize {
        self.b.ncols()
    }

    /// Index of the input called `name` (exact match, case-insensitive).
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.inputs
            .iter()
            .position(|s| s.name.eq_ignore_ascii_case(name))
    }

    /// The input names, for error messages and reports.
    pub fn input_names(&self) -> Vec<&str> {
        self.inputs.iter().map(|s| s.name.as_str()).collect()
    }

    /// The state names, for error messages and reports.
    pub fn state_names(&self) -> Vec<&str> {
        self.states.iter().map(|s| s.name.as_str()).collect()
    }
}

fn check_names(
    what: &'static str,
    signals: &[Signal],
    matrix: &'static str,
    expected: usize,
    dimension: String,
) -> Result<(), ModelError> {
    if signals.len() != expected {
        return Err(ModelError::NameCount {
            what,
            count: signals.len(),
            matrix,
            dimension,
        });
    }
    for (k, s) in signals.iter().enumerate() {
        if signals[..k]
            .iter()
            .any(|t| t.name.eq_ignore_ascii_case(&s.name))
        {
            return Err(ModelError::DuplicateName {
                what,
                name: s.name.clone(),
            });
        }
    }
    Ok(())
}

/// `(E, F)` of one norm-bounded factorization, both present or both absent.
type FactorPair = (Option<Mat<f64>>, Option<Mat<f64>>);

fn uncertainty_from(
    section: UncertaintySection,
    n: usize,
    m: usize,
) -> Result<NormBoundedData, ModelError> {
    let pair = |e: Option<Vec<Vec<f64>>>,
                f: Option<Vec<Vec<f64>>>,
                e_name: &'static str,
                f_name: &'static str,
                f_cols: usize,
                f_why: String|
     -> Result<FactorPair, ModelError> {
        match (e, f) {
            (None, None) => Ok((None, None)),
            (Some(_), None) => Err(ModelError::UnpairedFactor {
                present: e_name,
                missing: f_name,
            }),
            (None, Some(_)) => Err(ModelError::UnpairedFactor {
                present: f_name,
                missing: e_name,
            }),
            (Some(e), Some(f)) => {
                let e = from_rows(e_name, &e)?;
                let f = from_rows(f_name, &f)?;
                let k = e.ncols();
                expect_shape(
                    e_name,
                    e.as_ref(),
                    n,
                    k,
                    &format!("{e_name} needs one row per state (A is {n}x{n})"),
                )?;
                expect_shape(
                    f_name,
                    f.as_ref(),
                    k,
                    f_cols,
                    &format!("{e_name} has {k} columns and {f_why}"),
                )?;
                Ok((Some(e), Some(f)))
            }
        }
    };
    let (e1, f1) = pair(
        section.e1,
        section.f1,
        "E1",
        "F1",
        n,
        format!("A is {n}x{n}"),
    )?;
    let (e2, f2) = pair(
        section.e2,
        section.f2,
        "E2",
        "F2",
        m,
        format!("B is {n}x{m}"),
    )?;
    Ok(NormBoundedData { e1, f1, e2, f2 })
}

/// A TOML error as one line: its message and where it is (the `toml` crate's own display
/// quotes the source over several lines).
fn one_line(text: &str, e: &toml::de::Error) -> String {
    let message = e.message().trim().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.len() - before.rfind('\n').map_or(0, |p| p + 1) + 1;
            format!("line {line}, column {column}: {message}")
        }
        None => message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = r#"
name = "t"
states = [{ name = "x", unit = "m" }, { name = "v", unit = "m/s" }]
inputs = [{ name = "f", unit = "N" }]
[nominal]
A = [[0.0, 1.0], [0.0, 0.0]]
B = [[0.0], [1.0]]
"#;

    #[test]
    fn a_wrong_b_shape_names_both_shapes() {
        let text = BASE.replace("B = [[0.0], [1.0]]", "B = [[0.0], [1.0], [2.0]]");
        let err = LinearModel::from_toml_str(&text).unwrap_err();
        assert_eq!(
            err.to_string(),
            "matrix `B` is 3x1 but must be 2x1: B needs one row per state, A is 2x2"
        );
    }

    #[test]
    fn name_count_must_match() {
        let text = BASE.replace(", { name = \"v\", unit = \"m/s\" }", "");
        let err = LinearModel::from_toml_str(&text).unwrap_err();
        assert_eq!(err.to_string(), "state: 1 names given but A has 2x2");
    }

    #[test]
    fn f1_shape_is_checked_against_e1_and_a() {
        let text = format!("{BASE}[uncertainty]\nE1 = [[1.0], [0.0]]\nF1 = [[1.0, 0.0, 0.0]]\n");
        let err = LinearModel::from_toml_str(&text).unwrap_err();
        assert_eq!(
            err.to_string(),
            "matrix `F1` is 1x3 but must be 1x2: E1 has 1 columns and A is 2x2"
        );
    }

    #[test]
    fn unpaired_factor_is_refused() {
        let text = format!("{BASE}[uncertainty]\nE2 = [[1.0], [0.0]]\n");
        let err = LinearModel::from_toml_str(&text).unwrap_err();
        assert!(matches!(
            err,
            ModelError::UnpairedFactor {
                present: "E2",
                missing: "F2"
            }
        ));
    }

    #[test]
    fn nan_in_toml_is_rejected() {
        let text = BASE.replace("[0.0, 1.0]", "[nan, 1.0]");
        let err = LinearModel::from_toml_str(&text).unwrap_err();
        assert_eq!(
            err.to_string(),
            "matrix `A` has a non-finite entry NaN at row 1, column 1"
        );
    }
}
