//! The report of a robust margin analysis ([`crate::analyze`]): what `ftc analyze --json`
//! prints, with the parameters by name, and its text.

use crate::{Certificate, CertificateKind, RobustAnalysis};
use ftc_core::matrix::to_rows;
use lft_uncertainty::RobustProblem;
use serde::Serialize;
use std::fmt::Write;

/// `margin` of the report.
#[derive(Debug, Serialize, Clone, PartialEq)]
pub struct MarginBoundsReport {
    /// Certified lower bound on the stability margin `k*` (the largest box scale `|δ_i| <= k`
    /// that keeps `A + E Δ F` stable).
    pub lower: f64,
    /// `null`: no destabilizing Δ on any ray tried.
    pub upper: Option<f64>,
}

/// One parameter `δ_i` by name, with its value.
#[derive(Debug, Serialize, Clone, PartialEq)]
pub struct ParameterValue {
    /// The parameter's label.
    pub name: String,
    /// Its value `δ_i` (in the normalized box, `|δ| <= 1` is the model's).
    pub value: f64,
}

/// `complex` of the report: the small-gain bound for a full complex Δ.
#[derive(Debug, Serialize, Clone, PartialEq)]
pub struct ComplexReport {
    /// `‖F (sI - A)^-1 E‖∞` from below: a value attained at `peak_frequency`.
    pub hinf_lower: f64,
    /// `‖F (sI - A)^-1 E‖∞` from above (certified when `certified`).
    pub hinf_upper: f64,
    /// The frequency of `hinf_lower`, rad/s.
    pub peak_frequency: f64,
    /// The Hamiltonian at `hinf_upper` was checked to have no imaginary eigenvalue.
    pub certified: bool,
    /// `1 / hinf_upper`: the margin for a full complex Δ.
    pub margin: f64,
}

/// `worst_delta_check` of the report: the destabilizing Δ rechecked with eigenvalues.
#[derive(Debug, Serialize, Clone, PartialEq)]
pub struct DeltaCheckReport {
    /// `|Re λ|` of the eigenvalue of `A + E diag(worst_delta) F` on the axis.
    pub axis_residual: f64,
    /// Largest real part at `(1 - 1e-6)` times the worst Δ (< 0).
    pub abscissa_inside: f64,
    /// Both checks passed: on the axis at the Δ, stable just inside it.
    pub holds: bool,
}

/// A robust margin as `ftc analyze --json` shows it: bounds, the destabilizing Δ by
/// parameter name with its check, the certificate, the complex-block bound, and the closed
/// loop analysed.
#[derive(Debug, Serialize, Clone, PartialEq)]
pub struct MarginReport {
    /// Name of the analysis.
    pub name: String,
    /// States `n` of the closed loop.
    pub states: usize,
    /// Uncertain parameters `δ_i` (including the fault parameters).
    pub parameters: usize,
    /// The bounds on the margin `k*`.
    pub margin: MarginBoundsReport,
    /// One value per column of E: `A + E diag(worst_delta) F` has an eigenvalue on the axis.
    pub worst_delta: Option<Vec<f64>>,
    /// The same Δ by parameter name.
    pub worst_parameters: Option<Vec<ParameterValue>>,
    /// `|Im λ|` of that eigenvalue (rad/s).
    pub critical_frequency: Option<f64>,
    /// The eigenvalue check of `worst_delta`, when there is one.
    pub worst_delta_check: Option<DeltaCheckReport>,
    /// What proves `margin.lower`: its kind, the `γ` or LMI it rests on and its recheck.
    pub certificate: Certificate,
    /// The complex-block (small-gain) bound.
    pub complex: ComplexReport,
    /// `margin.lower >= 1`: stable for every Δ (and fault) of the model's box, certified.
    pub robust_over_box: bool,
    /// The closed loop analysed (`A`, `E`, `F`, with the fault-box centre inside `A`).
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    /// The left factor `E` (`n x q`), as rows.
    #[serde(rename = "E")]
    pub e: Vec<Vec<f64>>,
    /// The right factor `F` (`q x n`), as rows.
    #[serde(rename = "F")]
    pub f: Vec<Vec<f64>>,
    /// Wall time of the analysis, seconds.
    pub seconds: f64,
}

impl MarginReport {
    /// The report of `r`, the analysis of `problem` called `name`, which took `seconds`.
    pub fn new(name: &str, problem: &RobustProblem, r: &RobustAnalysis, seconds: f64) -> Self {
        let labels = problem.labels();
        MarginReport {
            name: name.to_owned(),
            states: r.states,
            parameters: r.parameters,
            margin: MarginBoundsReport {
                lower: r.margin.lower,
                upper: r.margin.upper,
            },
            worst_delta: r.destabilizing.as_ref().map(|d| problem.expand(&d.delta)),
            worst_parameters: r.destabilizing.as_ref().map(|d| {
                labels
                    .iter()
                    .zip(&d.delta)
                    .map(|(n, v)| ParameterValue {
                        name: n.clone(),
                        value: *v,
                    })
                    .collect()
            }),
            critical_frequency: r.critical_frequency(),
            worst_delta_check: r.destabilizing.as_ref().map(|d| DeltaCheckReport {
                axis_residual: d.verification.axis_residual,
                abscissa_inside: d.verification.abscissa_inside,
                holds: d.verification.holds,
            }),
            certificate: r.certificate.clone(),
            complex: ComplexReport {
                hinf_lower: r.complex.lower,
                hinf_upper: r.complex.upper,
                peak_frequency: r.complex.peak_frequency,
                certified: r.complex.certified,
                margin: r.complex_margin,
            },
            robust_over_box: r.margin.lower >= 1.0,
            a: to_rows(problem.a()),
            e: to_rows(problem.e()),
            f: to_rows(problem.f()),
            seconds,
        }
    }
}

/// The robust margin of a gain in a few numbers: what a design report, a scenario's
/// `[[analyses]]` and `summary.json` carry (the whole analysis is `ftc analyze`).
#[derive(Debug, Serialize, Clone, PartialEq)]
pub struct MarginSummary {
    /// Name of the analysis.
    pub name: String,
    /// Uncertain parameters `δ_i`.
    pub parameters: usize,
    /// Certified lower bound on the margin `k*`.
    pub lower: f64,
    /// Size of the destabilizing Δ found (an upper bound on `k*`); `None`: none found.
    pub upper: Option<f64>,
    /// What proves `lower` (`frequency_d_scaled_mu`, `quadratic_d_scaled`, ...).
    pub certificate: CertificateKind,
    /// `lower >= 1`: stable for every Δ and fault of the box, certified.
    pub robust_over_box: bool,
    /// `|Im λ|` (rad/s) of the eigenvalue on the axis at the destabilizing Δ.
    pub critical_frequency: Option<f64>,
    /// Wall time of the analysis, seconds.
    pub seconds: f64,
}

impl From<&MarginReport> for MarginSummary {
    fn from(r: &MarginReport) -> Self {
        Self {
            name: r.name.clone(),
            parameters: r.parameters,
            lower: r.margin.lower,
            upper: r.margin.upper,
            certificate: r.certificate.kind,
            robust_over_box: r.robust_over_box,
            critical_frequency: r.critical_frequency,
            seconds: r.seconds,
        }
    }
}

impl MarginSummary {
    /// `robust margin: 1.0822 <= k* <= 1.0828 (frequency_d_scaled_mu; certified over the box)`.
    pub fn to_line(&self) -> String {
        let upper = self
            .upper
            .map(|u| format!("{u:.4}"))
            .unwrap_or_else(|| "(no destabilizing Δ found)".into());
        format!(
            "robust margin: {:.4} <= k* <= {upper} over {} parameters ({}; {})",
            self.lower,
            self.parameters,
            self.certificate,
            if self.robust_over_box {
                "certified over the box"
            } else {
                "NOT certified over the box"
            }
        )
    }
}

impl MarginReport {
    /// The report as the text of `ftc analyze`: bounds, worst Δ by name, certificate, complex
    /// bound.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "Robust stability margin of {} ({} states, {} parameters, |δ_i| <= k)",
            self.name, self.states, self.parameters
        );
        let upper = self
            .margin
            .upper
            .map(|u| format!("{u:.6}"))
            .unwrap_or_else(|| "none found".into());
        let _ = writeln!(
            out,
            "  margin: {:.6} <= k* <= {upper}   ({})",
            self.margin.lower,
            if self.robust_over_box {
                "certified stable over the whole box"
            } else {
                "NOT certified over the whole box (k = 1)"
            }
        );
        if self.certificate.kind == CertificateKind::FrequencyDScaledMu {
            let _ = writeln!(
                out,
                "  certificate: {} at k = {:.6}: {} ({} frequencies)",
                self.certificate.kind,
                self.certificate.k,
                self.certificate.tightest_block,
                self.certificate.blocks_checked
            );
        } else {
            let _ = writeln!(
                out,
                "  certificate: {} at k = {:.6}, rechecked: relative margin {:.3e} net of rounding over {} blocks (tightest: {})",
                self.certificate.kind,
                self.certificate.k,
                self.certificate.checked_margin,
                self.certificate.blocks_checked,
                self.certificate.tightest_block
            );
        }
        if let (Some(w), Some(p)) = (self.critical_frequency, &self.worst_parameters) {
            let _ = writeln!(
                out,
                "  destabilizing Δ: eigenvalue on the axis at ω = {w:.6} rad/s"
            );
            let mut sorted: Vec<&ParameterValue> = p.iter().collect();
            sorted.sort_by(|a, b| b.value.abs().total_cmp(&a.value.abs()));
            for v in sorted.iter().take(8) {
                let _ = writeln!(out, "    {:<28} {:>+12.6}", v.name, v.value);
            }
            if p.len() > 8 {
                let _ = writeln!(out, "    ... ({} more in --json)", p.len() - 8);
            }
        }
        let _ = writeln!(
            out,
            "  complex full block: ‖F(sI-A)⁻¹E‖∞ = {:.6} at ω = {:.4} rad/s, margin {:.6}",
            self.complex.hinf_lower, self.complex.peak_frequency, self.complex.margin
        );
        let _ = writeln!(out, "  {:.2} s", self.seconds);
        out
    }
}
