//! Linear aircraft models with named signals, and the norm-bounded uncertainty data of
//! thesis (2.6)-(2.7), built from matrices ([`LinearModel::new`]) or loaded from TOML model
//! files (feature `toml`, on by default).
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

#[cfg(feature = "toml")]
use crate::matrix::from_rows;
use crate::matrix::{expect_shape, MatrixError};
use faer::Mat;
use serde::Deserialize;
#[cfg(feature = "toml")]
use std::path::Path;
use std::path::PathBuf;
use thiserror::Error;

/// A named state or input with its unit.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Signal {
    /// Short name, unique among the states (or inputs), e.g. `u` or `elevator`.
    pub name: String,
    /// Its unit as written in reports, e.g. `m/s` or `rad` (empty: dimensionless).
    pub unit: String,
    /// Free text for reports (empty by default).
    #[serde(default)]
    pub description: String,
}

/// `A = A0 + E1 Δ1 F1`, `B = B0 + E2 Δ2 F2`: the factors of a norm-bounded model.
///
/// Either pair may be absent (no uncertainty in that matrix).
#[derive(Debug, Clone, PartialEq)]
pub struct NormBoundedData {
    /// Left factor of the `A` uncertainty, `n x p1` (thesis (2.6)'s `F`; Appendix B).
    pub e1: Option<Mat<f64>>,
    /// Right factor of the `A` uncertainty, `q1 x n` (thesis (2.6)'s `E1`).
    pub f1: Option<Mat<f64>>,
    /// Left factor of the `B` uncertainty, `n x p2`.
    pub e2: Option<Mat<f64>>,
    /// Right factor of the `B` uncertainty, `q2 x m` (thesis (2.6)'s `E2`).
    pub f2: Option<Mat<f64>>,
}

/// `xdot = A x + B u` with named states and inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    /// Short name of the model (the model file's `name`).
    pub name: String,
    /// Free text for reports.
    pub description: String,
    /// Where the numbers come from (e.g. a thesis appendix), free text.
    pub source: String,
    /// One signal per state, in the order of the rows of `A` (`n` of them).
    pub states: Vec<Signal>,
    /// One signal per input, in the order of the columns of `B` (`m` of them).
    pub inputs: Vec<Signal>,
    /// Nominal state matrix `A0`, `n x n`.
    pub a: Mat<f64>,
    /// Nominal input matrix `B0`, `n x m`.
    pub b: Mat<f64>,
    /// The norm-bounded factors around `(A0, B0)`, when the model has them.
    pub uncertainty: Option<NormBoundedData>,
}

/// Why a model file cannot be used.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ModelError {
    /// The model file could not be read.
    #[error("cannot read model file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The model file could not be read (missing, too large, not UTF-8).
    #[error("model file: {0}")]
    Read(#[from] crate::files::InputFileError),
    /// An error in the contents of a model file, with the file named.
    #[error("model file {path}: {source}")]
    InFile {
        /// The file.
        path: PathBuf,
        /// What is wrong in it.
        source: Box<ModelError>,
    },
    /// The text is not valid TOML for a model, with the line and key path in one line.
    #[error("invalid TOML: {0}")]
    Toml(String),
    /// A matrix of the model has a wrong shape or a non-finite entry.
    #[error(transparent)]
    Matrix(#[from] MatrixError),
    /// The state (or input) names do not match the matrix dimension.
    #[error("{what}: {count} names given but {matrix} has {dimension}")]
    NameCount {
        /// `state` or `input`.
        what: &'static str,
        /// Names given.
        count: usize,
        /// The matrix that fixes the count (`A` or `B`).
        matrix: &'static str,
        /// Its dimension, in words (e.g. `4x4` or `2 columns`).
        dimension: String,
    },
    /// Two states (or two inputs) share a name.
    #[error("{what} name `{name}` is used twice")]
    DuplicateName {
        /// `state` or `input`.
        what: &'static str,
        /// The repeated name.
        name: String,
    },
    /// The states to integrate of [`LinearModel::with_integrators`] are not states of the
    /// model, or one is given twice.
    #[error("{message}")]
    Invalid {
        /// Which index, and the model's size.
        message: String,
    },
    /// Only one of a factor pair (`E1`/`F1` or `E2`/`F2`) was given.
    #[error("[uncertainty] has {present} without {missing}; they come as a pair")]
    UnpairedFactor {
        /// The factor given.
        present: &'static str,
        /// Its missing partner.
        missing: &'static str,
    },
}

#[cfg(feature = "toml")]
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

#[cfg(feature = "toml")]
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NominalSection {
    #[serde(rename = "A")]
    a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    b: Vec<Vec<f64>>,
}

#[cfg(feature = "toml")]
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

impl From<&str> for Signal {
    /// A signal with a name and no unit.
    fn from(name: &str) -> Self {
        Signal::new(name, "")
    }
}

impl From<(&str, &str)> for Signal {
    /// `(name, unit)`.
    fn from((name, unit): (&str, &str)) -> Self {
        Signal::new(name, unit)
    }
}

impl Signal {
    /// A signal with a name and a unit, and no description.
    pub fn new(name: impl Into<String>, unit: impl Into<String>) -> Self {
        Signal {
            name: name.into(),
            unit: unit.into(),
            description: String::new(),
        }
    }
}

impl LinearModel {
    /// A model `xdot = A x + B u` from its state and input names (or [`Signal`]s with units)
    /// and matrices, checked as a model file is: `A` square and not empty, `B` with one row
    /// per state, every entry finite, one name per state and per input, no name twice (case
    /// does not count). Name, description and source are empty until set.
    ///
    /// ```
    /// use faer::mat;
    /// use ftc_core::{LinearModel, ModelError};
    /// let a = mat![[0.0, 1.0], [0.0, 0.0]];
    /// let b = mat![[0.0], [1.0]];
    /// let model = LinearModel::new([("x", "m"), ("v", "m/s")], ["force"], a.clone(), b).unwrap();
    /// assert_eq!(model.input_index("FORCE"), Some(0));
    /// let err = LinearModel::new(["x", "X"], ["force"], a, mat![[0.0], [1.0]]).unwrap_err();
    /// assert!(matches!(err, ModelError::DuplicateName { what: "state", .. }));
    /// ```
    pub fn new<S: Into<Signal>, I: Into<Signal>>(
        states: impl IntoIterator<Item = S>,
        inputs: impl IntoIterator<Item = I>,
        a: Mat<f64>,
        b: Mat<f64>,
    ) -> Result<Self, ModelError> {
        crate::matrix::expect_finite("A", a.as_ref())?;
        crate::matrix::expect_finite("B", b.as_ref())?;
        Self::checked(
            states.into_iter().map(Into::into).collect(),
            inputs.into_iter().map(Into::into).collect(),
            a,
            b,
        )
    }

    /// The model with a name.
    pub fn with_name(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    /// The model with the norm-bounded uncertainty `A0 + E1 Δ1 F1`, `B0 + E2 Δ2 F2`, checked
    /// as a model file's `[uncertainty]` is (pairs, shapes against `A` and `B`, finite).
    pub fn with_uncertainty(mut self, data: NormBoundedData) -> Result<Self, ModelError> {
        let (n, m) = (self.n_states(), self.n_inputs());
        let NormBoundedData { e1, f1, e2, f2 } = data;
        for (name, f) in [("E1", &e1), ("F1", &f1), ("E2", &e2), ("F2", &f2)] {
            if let Some(f) = f {
                crate::matrix::expect_finite(name, f.as_ref())?;
            }
        }
        let (e1, f1) = factor_pair((e1, f1), ["E1", "F1"], n, n, format!("A is {n}x{n}"))?;
        let (e2, f2) = factor_pair((e2, f2), ["E2", "F2"], n, m, format!("B is {n}x{m}"))?;
        self.uncertainty = Some(NormBoundedData { e1, f1, e2, f2 });
        Ok(self)
    }

    /// The model augmented with the integrals of some of its states, `ż_k = x_{outputs[k]}`:
    /// `A_a = [[A, 0], [C, 0]]`, `B_a = [B; 0]`, the norm-bounded factors padded with zero
    /// rows and columns for `z` (the integrators are exact: no uncertainty enters them). A
    /// servo loop's state feedback `u = K [x; z]` is a gain of this model. The new states are
    /// named `int_<state>`, unit `<unit> s`. Errors: an index that is not a state, or one
    /// given twice.
    pub fn with_integrators(&self, outputs: &[usize]) -> Result<Self, ModelError> {
        let (n, m, k) = (self.n_states(), self.n_inputs(), outputs.len());
        let mut states = self.states.clone();
        for (i, &o) in outputs.iter().enumerate() {
            let s = self.states.get(o).ok_or_else(|| ModelError::Invalid {
                message: format!(
                    "integrators: output {i} is state {o}, and the model has {n} states"
                ),
            })?;
            if outputs[..i].contains(&o) {
                return Err(ModelError::Invalid {
                    message: format!("integrators: state {o} ({}) is given twice", s.name),
                });
            }
            states.push(Signal::new(
                format!("int_{}", s.name),
                format!("{} s", s.unit),
            ));
        }
        let a = Mat::from_fn(n + k, n + k, |i, j| match (i < n, j < n) {
            (true, true) => self.a[(i, j)],
            (false, true) if outputs[i - n] == j => 1.0,
            _ => 0.0,
        });
        let b = Mat::from_fn(n + k, m, |i, j| if i < n { self.b[(i, j)] } else { 0.0 });
        let mut out = Self::checked(states, self.inputs.clone(), a, b)?;
        out.name = format!("{} with integrators", self.name);
        out.description = self.description.clone();
        out.source = self.source.clone();
        if let Some(u) = &self.uncertainty {
            let rows = |e: &Option<Mat<f64>>| {
                e.as_ref().map(|e| {
                    Mat::from_fn(n + k, e.ncols(), |i, j| if i < n { e[(i, j)] } else { 0.0 })
                })
            };
            let f1 = u.f1.as_ref().map(|f| {
                Mat::from_fn(f.nrows(), n + k, |i, j| if j < n { f[(i, j)] } else { 0.0 })
            });
            out = out.with_uncertainty(NormBoundedData {
                e1: rows(&u.e1),
                f1,
                e2: rows(&u.e2),
                f2: u.f2.clone(),
            })?;
        }
        Ok(out)
    }

    /// The checks [`LinearModel::new`] and the model files share (entries already finite).
    fn checked(
        states: Vec<Signal>,
        inputs: Vec<Signal>,
        a: Mat<f64>,
        b: Mat<f64>,
    ) -> Result<Self, ModelError> {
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
        check_names("state", &states, "A", n, format!("{n}x{n}"))?;
        check_names("input", &inputs, "B", m, format!("{m} columns"))?;
        Ok(Self {
            name: String::new(),
            description: String::new(),
            source: String::new(),
            states,
            inputs,
            a,
            b,
            uncertainty: None,
        })
    }

    /// Loads and checks a model file; errors name the file.
    #[cfg(feature = "toml")]
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ModelError> {
        let path = path.as_ref();
        let text = crate::files::read_input(path)?;
        Self::from_toml_str(&text).map_err(|e| ModelError::InFile {
            path: path.to_owned(),
            source: Box::new(e),
        })
    }

    /// Parses and checks a model from TOML text.
    #[cfg(feature = "toml")]
    pub fn from_toml_str(text: &str) -> Result<Self, ModelError> {
        let file: ModelFile =
            toml::from_str(text).map_err(|e| ModelError::Toml(one_line(text, &e)))?;
        let a = from_rows("A", &file.nominal.a)?;
        let b = from_rows("B", &file.nominal.b)?;
        let mut model = Self::checked(file.states, file.inputs, a, b)?;
        model.name = file.name;
        model.description = file.description;
        model.source = file.source;
        if let Some(section) = file.uncertainty {
            model = model.with_uncertainty(uncertainty_from(section)?)?;
        }
        Ok(model)
    }

    /// Number of states `n` (rows of `A`).
    pub fn n_states(&self) -> usize {
        self.a.nrows()
    }

    /// Number of inputs `m` (columns of `B`).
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

/// Checks one pair: both or neither, `E` with `n` rows, `F` with `E`'s column count of rows
/// and `f_cols` columns (`f_why` says whose).
fn factor_pair(
    pair: FactorPair,
    [e_name, f_name]: [&'static str; 2],
    n: usize,
    f_cols: usize,
    f_why: String,
) -> Result<FactorPair, ModelError> {
    match pair {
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
}

/// The `[uncertainty]` section's matrices (shapes are checked by
/// [`LinearModel::with_uncertainty`]).
#[cfg(feature = "toml")]
fn uncertainty_from(section: UncertaintySection) -> Result<NormBoundedData, ModelError> {
    let read = |name: &str, rows: Option<Vec<Vec<f64>>>| -> Result<Option<Mat<f64>>, ModelError> {
        Ok(rows.map(|r| from_rows(name, &r)).transpose()?)
    };
    Ok(NormBoundedData {
        e1: read("E1", section.e1)?,
        f1: read("F1", section.f1)?,
        e2: read("E2", section.e2)?,
        f2: read("F2", section.f2)?,
    })
}

#[cfg(all(test, feature = "toml"))]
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

/// A TOML error as one line: its message and where it is (the `toml` crate's own display
/// quotes the source over several lines).
#[cfg(feature = "toml")]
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
mod new_tests {
    use super::*;
    use faer::mat;

    fn model() -> LinearModel {
        LinearModel::new(
            [("x", "m"), ("v", "m/s")],
            [("f", "N")],
            mat![[0.0, 1.0], [0.0, 0.0]],
            mat![[0.0], [1.0]],
        )
        .unwrap()
        .with_name("t")
    }

    /// [`model`] with `E1 = [1; 0]`, `F1 = [0, 2]` (the model file of the test below).
    fn uncertain_model() -> LinearModel {
        model()
            .with_uncertainty(NormBoundedData {
                e1: Some(mat![[1.0], [0.0]]),
                f1: Some(mat![[0.0, 2.0]]),
                e2: None,
                f2: None,
            })
            .unwrap()
    }

    #[test]
    fn with_integrators_appends_the_integral_of_each_chosen_state() {
        let m = uncertain_model();
        let a = m.with_integrators(&[0]).unwrap();
        // The double integrator with the integral of x: a triple integrator, whose
        // controllability matrix [B, AB, A²B] is the anti-identity (full rank: LQI exists).
        assert_eq!(a.n_states(), 3);
        assert_eq!(a.states[2].name, "int_x");
        assert_eq!(a.states[2].unit, "m s");
        let expected_a = [[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        for (i, row) in expected_a.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                assert_eq!(a.a[(i, j)], *v, "A[{i}][{j}]");
            }
        }
        assert_eq!((a.b[(0, 0)], a.b[(1, 0)], a.b[(2, 0)]), (0.0, 1.0, 0.0));
        let u = a.uncertainty.as_ref().unwrap();
        let (e1, f1) = (u.e1.as_ref().unwrap(), u.f1.as_ref().unwrap());
        assert_eq!(
            (e1.nrows(), e1.ncols(), f1.nrows(), f1.ncols()),
            (3, 1, 1, 3)
        );
        assert_eq!(
            (e1[(0, 0)], e1[(2, 0)], f1[(0, 1)], f1[(0, 2)]),
            (1.0, 0.0, 2.0, 0.0)
        );
        let e = model().with_integrators(&[2]).unwrap_err().to_string();
        assert!(e.contains("state 2") && e.contains("2 states"), "{e}");
        let e = model().with_integrators(&[1, 1]).unwrap_err().to_string();
        assert!(e.contains("given twice") && e.contains("(v)"), "{e}");
    }

    #[cfg(feature = "toml")]
    #[test]
    fn new_builds_what_the_model_file_gives() {
        let text = r#"
name = "t"
states = [{ name = "x", unit = "m" }, { name = "v", unit = "m/s" }]
inputs = [{ name = "f", unit = "N" }]
[nominal]
A = [[0.0, 1.0], [0.0, 0.0]]
B = [[0.0], [1.0]]
[uncertainty]
E1 = [[1.0], [0.0]]
F1 = [[0.0, 2.0]]
"#;
        let from_file = LinearModel::from_toml_str(text).unwrap();
        let built = uncertain_model();
        assert_eq!(built, from_file);
    }

    #[test]
    fn new_checks_as_the_model_file_does() {
        let a = mat![[0.0, 1.0], [0.0, 0.0]];
        let err =
            LinearModel::new(["x", "v"], ["f"], a.clone(), mat![[0.0], [1.0], [2.0]]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "matrix `B` is 3x1 but must be 2x1: B needs one row per state, A is 2x2"
        );
        let err = LinearModel::new(["x"], ["f"], a.clone(), mat![[0.0], [1.0]]).unwrap_err();
        assert_eq!(err.to_string(), "state: 1 names given but A has 2x2");
        let err = LinearModel::new(
            ["x", "v"],
            ["f", "F"],
            a.clone(),
            mat![[0.0, 1.0], [1.0, 0.0]],
        )
        .unwrap_err();
        assert_eq!(err.to_string(), "input name `F` is used twice");
        let err = LinearModel::new(
            ["x", "v"],
            ["f"],
            mat![[f64::NAN, 1.0], [0.0, 0.0]],
            mat![[0.0], [1.0]],
        )
        .unwrap_err();
        assert_eq!(
            err.to_string(),
            "matrix `A` has a non-finite entry NaN at row 1, column 1"
        );
        let err = LinearModel::new(["x", "v"], ["f"], mat![[0.0, 1.0]], mat![[0.0]]).unwrap_err();
        assert!(
            matches!(err, ModelError::Matrix(MatrixError::Shape { .. })),
            "{err}"
        );
        let empty = LinearModel::new(
            Vec::<&str>::new(),
            Vec::<&str>::new(),
            Mat::zeros(0, 0),
            Mat::zeros(0, 0),
        )
        .unwrap_err();
        assert!(matches!(
            empty,
            ModelError::Matrix(MatrixError::Empty { .. })
        ));
    }

    #[test]
    fn with_uncertainty_checks_pairs_shapes_and_entries() {
        let data = |f1: Option<Mat<f64>>| NormBoundedData {
            e1: Some(mat![[1.0], [0.0]]),
            f1,
            e2: None,
            f2: None,
        };
        let err = model().with_uncertainty(data(None)).unwrap_err();
        assert!(matches!(
            err,
            ModelError::UnpairedFactor {
                present: "E1",
                missing: "F1"
            }
        ));
        let err = model()
            .with_uncertainty(data(Some(mat![[1.0, 0.0, 0.0]])))
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "matrix `F1` is 1x3 but must be 1x2: E1 has 1 columns and A is 2x2"
        );
        let err = model()
            .with_uncertainty(data(Some(mat![[f64::INFINITY, 0.0]])))
            .unwrap_err();
        assert!(
            err.to_string().contains("`F1` has a non-finite entry"),
            "{err}"
        );
    }
}
