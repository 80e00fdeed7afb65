//! `ftc analyze FILE`: the certified robust stability margin of a closed loop
//! (`lmi_synthesis::analyze`), from `A E F` or from a model, a gain and fault boxes; also
//! the margin every LMI design reports for its gain. No numerics here.

use crate::FtcError;
use faer::Mat;
use ftc_core::matrix::from_rows;
use ftc_core::matrix::to_rows as rows;
use ftc_core::LinearModel;
use lft_uncertainty::{FaultParameter, RobustProblem};
use lmi_synthesis::{analyze, AnalyzeOptions, CertificateChoice, RobustAnalysis};
use serde::{Deserialize, Serialize};
use std::fmt::Write;
use std::path::Path;

/// One uncertain actuator loss `ε ∈ [eps_min, eps_max]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FaultBox {
    pub actuator: String,
    #[serde(default)]
    pub eps_min: f64,
    pub eps_max: f64,
}

/// The analysis file (and the `[[analyses]]` scenario section): either `A`, `E`, `F`
/// (with optional `blocks`), or a model (`builtin` / `model`) with a gain `K` and faults.
#[derive(Debug, Clone, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AnalysisSpec {
    #[serde(default)]
    pub name: Option<String>,
    #[serde(rename = "A", default)]
    pub a: Option<Vec<Vec<f64>>>,
    #[serde(rename = "E", default)]
    pub e: Option<Vec<Vec<f64>>>,
    #[serde(rename = "F", default)]
    pub f: Option<Vec<Vec<f64>>>,
    /// Repetition of each δ (default: one scalar per column of E).
    #[serde(default)]
    pub blocks: Option<Vec<usize>>,
    /// `"appendix_b"`.
    #[serde(default)]
    pub builtin: Option<String>,
    /// A model file (relative to the analysis file).
    #[serde(default)]
    pub model: Option<String>,
    #[serde(rename = "K", default)]
    pub k: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    pub faults: Vec<FaultBox>,
    /// `"auto"` (default), `"parameter_dependent"` or `"quadratic"`.
    #[serde(default)]
    pub certificate: Option<String>,
}

/// `margin` of the report.
#[derive(Debug, Serialize, Clone, PartialEq)]
pub struct MarginOutput {
    pub lower: f64,
    /// `null`: no destabilizing Δ on any ray tried.
    pub upper: Option<f64>,
}

#[derive(Debug, Serialize, Clone, PartialEq)]
pub struct CertificateOutput {
    pub kind: &'static str,
    /// The box size it proves (= margin.lower).
    pub k: f64,
    /// Smallest margin of the rechecked LMI blocks relative to their norm.
    pub checked_margin: f64,
    pub safety: f64,
    pub blocks_checked: usize,
    pub tightest_block: String,
    pub solves: usize,
    pub solver_iterations: u32,
}

#[derive(Debug, Serialize, Clone, PartialEq)]
pub struct ParameterValue {
    pub name: String,
    pub value: f64,
}

#[derive(Debug, Serialize, Clone, PartialEq)]
pub struct ComplexOutput {
    pub hinf_lower: f64,
    pub hinf_upper: f64,
    pub peak_frequency: f64,
    pub certified: bool,
    /// `1 / hinf_upper`: the margin for a full complex Δ.
    pub margin: f64,
}

#[derive(Debug, Serialize, Clone, PartialEq)]
pub struct DeltaCheckOutput {
    /// `|Re λ|` of the eigenvalue of `A + E diag(worst_delta) F` on the axis.
    pub axis_residual: f64,
    /// Largest real part at `(1 - 1e-6)` times the worst Δ (< 0).
    pub abscissa_inside: f64,
    pub holds: bool,
}

/// `ftc analyze --json` (and the `robust_margin` of the design reports).
#[derive(Debug, Serialize, Clone, PartialEq)]
pub struct AnalyzeOutput {
    pub name: String,
    pub states: usize,
    pub parameters: usize,
    pub margin: MarginOutput,
    /// One value per column of E: `A + E diag(worst_delta) F` has an eigenvalue on the axis.
    pub worst_delta: Option<Vec<f64>>,
    /// The same Δ by parameter name.
    pub worst_parameters: Option<Vec<ParameterValue>>,
    /// `|Im λ|` of that eigenvalue (rad/s).
    pub critical_frequency: Option<f64>,
    pub worst_delta_check: Option<DeltaCheckOutput>,
    pub certificate: CertificateOutput,
    pub complex: ComplexOutput,
    /// `margin.lower >= 1`: stable for every Δ (and fault) of the model's box, certified.
    pub robust_over_box: bool,
    /// The closed loop analysed (`A`, `E`, `F`, with the fault-box centre inside `A`).
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    #[serde(rename = "E")]
    pub e: Vec<Vec<f64>>,
    #[serde(rename = "F")]
    pub f: Vec<Vec<f64>>,
    pub seconds: f64,
}

fn input(msg: impl Into<String>) -> FtcError {
    FtcError::Input(msg.into())
}

fn matrix(name: &str, rows: &Option<Vec<Vec<f64>>>) -> Result<Mat<f64>, FtcError> {
    let r = rows
        .as_ref()
        .ok_or_else(|| input(format!("analysis: `{name}` is missing")))?;
    from_rows(name, r).map_err(|e| input(format!("analysis: {e}")))
}

fn certificate_choice(spec: &AnalysisSpec) -> Result<CertificateChoice, FtcError> {
    match spec.certificate.as_deref() {
        None | Some("auto") => Ok(CertificateChoice::Auto),
        Some("parameter_dependent") => Ok(CertificateChoice::ParameterDependentLyapunov),
        Some("quadratic") => Ok(CertificateChoice::QuadraticDScaled),
        Some(other) => Err(input(format!(
            "analysis.certificate: `{other}` is not one of auto, parameter_dependent, quadratic"
        ))),
    }
}

/// The closed loop of a model with a gain and fault boxes (fault actuators by input name).
pub fn model_problem(
    model: &LinearModel,
    gain: &Mat<f64>,
    faults: &[FaultBox],
) -> Result<RobustProblem, FtcError> {
    let mut params = Vec::with_capacity(faults.len());
    for f in faults {
        let input_index = model.input_index(&f.actuator).ok_or_else(|| {
            input(format!(
                "analysis.faults: `{}` is not an input of {} (inputs: {})",
                f.actuator,
                model.name,
                model.input_names().join(", ")
            ))
        })?;
        params.push(FaultParameter {
            input: input_index,
            eps_min: f.eps_min,
            eps_max: f.eps_max,
        });
    }
    RobustProblem::closed_loop(model, gain.as_ref(), &params)
        .map_err(|e| input(format!("analysis: {e}")))
}

/// The problem a spec describes (`base`: the directory of relative model paths).
pub fn spec_problem(spec: &AnalysisSpec, base: &Path) -> Result<RobustProblem, FtcError> {
    let direct = spec.a.is_some() || spec.e.is_some() || spec.f.is_some();
    let modelled = spec.builtin.is_some() || spec.model.is_some() || spec.k.is_some();
    if direct && modelled {
        return Err(input(
            "analysis: give either A, E, F (the closed loop) or a model with K, not both",
        ));
    }
    if direct {
        if !spec.faults.is_empty() {
            return Err(input(
                "analysis.faults: fault boxes need a model and a gain (A, E, F already are the closed loop)",
            ));
        }
        let a = matrix("A", &spec.a)?;
        let e = matrix("E", &spec.e)?;
        let f = matrix("F", &spec.f)?;
        let blocks = spec.blocks.clone().unwrap_or_else(|| vec![1; e.ncols()]);
        return RobustProblem::new(a, e, f, blocks).map_err(|e| input(format!("analysis: {e}")));
    }
    let model = match (&spec.builtin, &spec.model) {
        (Some(_), Some(_)) => return Err(input("analysis: give `builtin` or `model`, not both")),
        (Some(b), None) if b != "appendix_b" => {
            return Err(input(format!(
                "analysis.builtin: `{b}` is not a built-in model; the only one is `appendix_b`"
            )))
        }
        (None, Some(f)) => LinearModel::from_file(base.join(f))?,
        _ => crate::inputs::load_model(None)?,
    };
    let gain = matrix("K", &spec.k)?;
    model_problem(&model, &gain, &spec.faults)
}

/// Runs the analysis and builds the report (the one place that times it).
pub fn analyze_problem(
    name: &str,
    problem: &RobustProblem,
    choice: CertificateChoice,
) -> Result<AnalyzeOutput, FtcError> {
    let started = std::time::Instant::now();
    let options = AnalyzeOptions {
        certificate: choice,
        ..AnalyzeOptions::default()
    };
    let r: RobustAnalysis = analyze(problem, &options).map_err(|e| FtcError::Lmi(e.to_string()))?;
    let seconds = started.elapsed().as_secs_f64();
    let labels = problem.labels();
    Ok(AnalyzeOutput {
        name: name.to_owned(),
        states: r.states,
        parameters: r.parameters,
        margin: MarginOutput {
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
        worst_delta_check: r.destabilizing.as_ref().map(|d| DeltaCheckOutput {
            axis_residual: d.verification.axis_residual,
            abscissa_inside: d.verification.abscissa_inside,
            holds: d.verification.holds,
        }),
        certificate: CertificateOutput {
            kind: r.certificate.kind.as_str(),
            k: r.certificate.k,
            checked_margin: r.certificate.checked_margin,
            safety: r.certificate.safety,
            blocks_checked: r.certificate.blocks_checked,
            tightest_block: r.certificate.tightest_block.clone(),
            solves: r.certificate.solves,
            solver_iterations: r.certificate.solver_iterations,
        },
        complex: ComplexOutput {
            hinf_lower: r.complex.lower,
            hinf_upper: r.complex.upper,
            peak_frequency: r.complex.peak_frequency,
            certified: r.complex.certified,
            margin: r.complex_margin,
        },
        robust_over_box: r.margin.lower >= 1.0,
        a: rows(problem.a()),
        e: rows(problem.e()),
        f: rows(problem.f()),
        seconds,
    })
}

/// `ftc analyze FILE`.
pub fn analyze_file(path: &Path) -> Result<AnalyzeOutput, FtcError> {
    let text = crate::scenario::read_text(path)?;
    let spec: AnalysisSpec =
        toml::from_str(&text).map_err(|e| input(format!("{}: {}", path.display(), e.message())))?;
    analyze_spec(&spec, path.parent().unwrap_or(Path::new(".")))
}

/// One spec (a file or an `[[analyses]]` entry).
pub fn analyze_spec(spec: &AnalysisSpec, base: &Path) -> Result<AnalyzeOutput, FtcError> {
    let choice = certificate_choice(spec)?;
    let problem = spec_problem(spec, base)?;
    let name = spec.name.clone().unwrap_or_else(|| "analysis".into());
    analyze_problem(&name, &problem, choice)
}

/// The margin of a design's gain on its model, with the design's fault box
/// (`actuators` by input index, `eps_max` each).
pub fn design_margin(
    model: &LinearModel,
    gain: &Mat<f64>,
    faults: &[(usize, f64)],
) -> Result<AnalyzeOutput, FtcError> {
    let boxes: Vec<FaultBox> = faults
        .iter()
        .filter_map(|&(i, eps)| {
            model.inputs.get(i).map(|s| FaultBox {
                actuator: s.name.clone(),
                eps_min: 0.0,
                eps_max: eps,
            })
        })
        .collect();
    let problem = model_problem(model, gain, &boxes)?;
    analyze_problem("design gain", &problem, CertificateChoice::Auto)
}

impl AnalyzeOutput {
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
        let _ = writeln!(
            out,
            "  certificate: {} at k = {:.6}, rechecked: relative margin {:.3e} > safety {:.1e} over {} blocks (tightest: {})",
            self.certificate.kind,
            self.certificate.k,
            self.certificate.checked_margin,
            self.certificate.safety,
            self.certificate.blocks_checked,
            self.certificate.tightest_block
        );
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
