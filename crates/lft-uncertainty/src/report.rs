//! The report of an identification: every matrix as rows, the δ parameters numbered as in
//! the thesis's Example 2, and the reproduction check (the JSON of `ftc identify --json` and
//! its text).

use crate::{Grouping, Identification, Matrix, Parameter};
use ftc_core::matrix::to_rows;
use serde::Serialize;
use std::fmt::Write;

/// One entry moved by a δ (0-based row and column).
#[derive(Debug, Serialize)]
pub struct EntryReport {
    /// 0-based row in A (or B).
    pub row: usize,
    /// 0-based column in A (or B).
    pub col: usize,
    /// `(max - min)/2` of the entry, signed as in [`crate::ParameterEntry::slope`].
    pub slope: f64,
}

/// One uncertain parameter δ.
#[derive(Debug, Serialize)]
pub struct ParameterReport {
    /// 1-based number of the δ, A's first (δ1, δ2, ... as in Example 2).
    pub delta: usize,
    /// `"A"` or `"B"`.
    pub matrix: &'static str,
    /// Size of its block `δ I_r` in Δ1 or Δ2.
    pub block_size: usize,
    /// The entries the δ moves, the group's reference entry first.
    pub entries: Vec<EntryReport>,
}

/// How well the model reproduces its inputs.
#[derive(Debug, Serialize)]
pub struct IdentificationCheck {
    /// Largest `|A_i - (A0 + E1 Δ1_i F1)|` over the input models and entries.
    pub max_error_a: f64,
    /// Largest `|B_i - (B0 + E2 Δ2_i F2)|` over the input models and entries.
    pub max_error_b: f64,
    /// Largest `|δ|` used to reproduce an input (at most 1).
    pub max_abs_delta: f64,
    /// Largest input entry magnitude, the scale to read the errors against.
    pub scale: f64,
}

/// An identification as `ftc identify --json` shows it: the model, its parameters and the
/// reproduction of the inputs.
#[derive(Debug, Serialize)]
pub struct IdentificationReport {
    /// Number of input models identified from.
    pub models: usize,
    /// The grouping option used (`entry`, `column`, `row` or `any`).
    pub grouping: &'static str,
    /// The identified model's matrices.
    #[serde(flatten)]
    pub factors: FactorsReport,
    /// Block structure of `Δ1`, displayed.
    pub delta1_structure: String,
    /// Block structure of `Δ2`, displayed.
    pub delta2_structure: String,
    /// The δ parameters, numbered as in Example 2 (A's first).
    pub parameters: Vec<ParameterReport>,
    /// Entrywise minimum of the input A matrices, as rows.
    #[serde(rename = "A_min")]
    pub a_min: Vec<Vec<f64>>,
    /// Entrywise maximum of the input A matrices, as rows.
    #[serde(rename = "A_max")]
    pub a_max: Vec<Vec<f64>>,
    /// Entrywise minimum of the input B matrices, as rows.
    #[serde(rename = "B_min")]
    pub b_min: Vec<Vec<f64>>,
    /// Entrywise maximum of the input B matrices, as rows.
    #[serde(rename = "B_max")]
    pub b_max: Vec<Vec<f64>>,
    /// Per input model, the δ of Δ1 then of Δ2 that reproduce it.
    pub input_deltas: Vec<Vec<f64>>,
    /// The reproduction check of every input model.
    pub verification: IdentificationCheck,
}

/// The matrices of a norm-bounded model `A0 + E1 Δ1 F1`, `B0 + E2 Δ2 F2`, as arrays of rows.
#[derive(Debug, Clone, Serialize)]
pub struct FactorsReport {
    /// Nominal `A0` (`n x n`), as rows.
    #[serde(rename = "A0")]
    pub a0: Vec<Vec<f64>>,
    /// Nominal `B0` (`n x m`), as rows.
    #[serde(rename = "B0")]
    pub b0: Vec<Vec<f64>>,
    /// Left factor `E1` of the A uncertainty (`n x p1`), as rows.
    #[serde(rename = "E1")]
    pub e1: Vec<Vec<f64>>,
    /// Right factor `F1` of the A uncertainty (`q1 x n`), as rows.
    #[serde(rename = "F1")]
    pub f1: Vec<Vec<f64>>,
    /// Left factor `E2` of the B uncertainty (`n x p2`), as rows.
    #[serde(rename = "E2")]
    pub e2: Vec<Vec<f64>>,
    /// Right factor `F2` of the B uncertainty (`q2 x m`), as rows.
    #[serde(rename = "F2")]
    pub f2: Vec<Vec<f64>>,
}

impl FactorsReport {
    /// The matrices of `model`.
    pub fn of(model: &crate::NormBoundedModel) -> Self {
        Self {
            a0: to_rows(model.a0()),
            b0: to_rows(model.b0()),
            e1: to_rows(model.e1()),
            f1: to_rows(model.f1()),
            e2: to_rows(model.e2()),
            f2: to_rows(model.f2()),
        }
    }
}

/// The name `--grouping` and the scenario key use.
pub fn grouping_name(g: Grouping) -> &'static str {
    match g {
        Grouping::PerEntry => "entry",
        Grouping::Column => "column",
        Grouping::Row => "row",
        Grouping::Any => "any",
    }
}

/// The δ parameters as reported: A's first, numbered from 1 as δ1, δ2, ... in Example 2.
pub fn parameter_reports(parameters: &[Parameter]) -> Vec<ParameterReport> {
    parameters
        .iter()
        .enumerate()
        .map(|(k, p)| ParameterReport {
            delta: k + 1,
            matrix: match p.matrix {
                Matrix::A => "A",
                Matrix::B => "B",
            },
            block_size: p.block_size,
            entries: p
                .entries
                .iter()
                .map(|e| EntryReport {
                    row: e.row,
                    col: e.col,
                    slope: e.slope,
                })
                .collect(),
        })
        .collect()
}

impl IdentificationReport {
    /// The report of `id`, identified with `grouping`.
    pub fn new(id: &Identification, grouping: Grouping) -> Self {
        let parameters = parameter_reports(&id.parameters);
        let model = &id.model;
        IdentificationReport {
            models: id.input_deltas.len(),
            grouping: grouping_name(grouping),
            factors: FactorsReport::of(model),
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
            verification: IdentificationCheck {
                max_error_a: id.verification.max_error_a,
                max_error_b: id.verification.max_error_b,
                max_abs_delta: id.verification.max_abs_delta,
                scale: id.verification.scale,
            },
        }
    }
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

impl IdentificationReport {
    /// The key numbers, one line each (a scenario's summary and its pages).
    pub fn lines(&self) -> Vec<String> {
        use ftc_core::text::{matrix_text, short};
        let n_a = self.parameters.iter().filter(|p| p.matrix == "A").count();
        vec![
            format!(
                "identification of {} models: {} uncertain parameters in A (E1 {}x{}), {} in B; largest reproduction error {} (A), {} (B)",
                self.models,
                n_a,
                self.factors.e1.len(),
                self.factors.e1.first().map_or(0, Vec::len),
                self.parameters.len() - n_a,
                short(self.verification.max_error_a),
                short(self.verification.max_error_b)
            ),
            format!("A0 = {}", matrix_text(&self.factors.a0)),
            format!("E1 = {}", matrix_text(&self.factors.e1)),
            format!("F1 = {}", matrix_text(&self.factors.f1)),
        ]
    }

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
        write_rows(&mut out, "A0", &self.factors.a0);
        write_rows(&mut out, "B0", &self.factors.b0);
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
        write_rows(&mut out, "E1", &self.factors.e1);
        write_rows(&mut out, "F1", &self.factors.f1);
        write_rows(&mut out, "E2", &self.factors.e2);
        write_rows(&mut out, "F2", &self.factors.f2);
        let v = &self.verification;
        let _ = writeln!(
            out,
            "reproduction of the inputs: max |A_i - (A0 + E1 Δ1_i F1)| = {:.3e}, max |B_i - ...| = {:.3e} (largest entry {:.3e}), max |δ| = {}",
            v.max_error_a, v.max_error_b, v.scale, v.max_abs_delta
        );
        out
    }
}
