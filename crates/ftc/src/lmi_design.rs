//! `ftc design --method polytopic|reliable|guaranteed-cost`: the LMI designs of
//! `lmi-synthesis` (Corollary 1, Theorems 5 and 6), their reports and text rendering.
//! No numerics here.

use crate::commands::{DesignMethod, DesignRequest};
use crate::inputs::{diagonal_weight, fault_set, load_model};
use crate::report::{poles, rows, FaultOutput};
use crate::FtcError;
use faer::Mat;
use ftc_core::matrix::from_rows;
use ftc_core::{ActuatorFault, LinearModel};
use lmi_synthesis::{
    guaranteed_cost_design, polytopic_design, reliable_design, DesignVerification, Formulation,
    GuaranteedCostOptions, PolytopicOptions, ReliableOptions, SolveReport,
};
use serde::{Deserialize, Serialize};
use std::fmt::Write;
use std::path::Path;

/// One LMI block of the verification.
#[derive(Debug, Serialize)]
pub struct LmiBlockOutput {
    pub name: String,
    pub size: usize,
    /// `-λ_max` for `⪯ 0` blocks, `λ_min` for `⪰ 0` blocks.
    pub margin: f64,
    pub tolerance: f64,
    pub strict: bool,
    pub holds: bool,
}

impl From<&lmi_synthesis::LmiBlockCheck> for LmiBlockOutput {
    fn from(b: &lmi_synthesis::LmiBlockCheck) -> Self {
        Self {
            name: b.name.clone(),
            size: b.size,
            margin: b.margin,
            tolerance: b.tolerance,
            strict: b.strict,
            holds: b.holds,
        }
    }
}

/// The closed-loop spectrum part of the verification.
#[derive(Debug, Serialize)]
pub struct SpectrumOutput {
    pub cases: usize,
    pub fault_grid_points: usize,
    /// Δ cases (`Δ = 0` and samples) or polytope vertices.
    pub model_cases: usize,
    pub worst_eps: Vec<f64>,
    pub worst_model_case: usize,
    /// Closed-loop poles `[re, im]` of the first model case (`Δ = 0`, or the first vertex) at
    /// each point of the fault grid (thesis Figure 4.4).
    pub first_model_spectra: Vec<SpectrumPoint>,
}

/// The poles at one point of the fault grid (the eigenvalue map's input).
pub use ftc_report::SpectrumPoint;

/// `verification` of an LMI design.
#[derive(Debug, Serialize)]
pub struct LmiVerificationOutput {
    /// Every LMI block holds with margin beyond roundoff, and the sampled closed loops are
    /// stable (and, for Theorem 6, every sampled cost is below λ).
    pub passed: bool,
    pub max_real_part: f64,
    pub lmi_holds: bool,
    pub lmi_min_margin: f64,
    /// Theorem 6: the optimal λ. Corollary 1 / Theorem 5: `x0'Y⁻¹x0`, or `λ_max(Y⁻¹)` without
    /// `--x0` (the certificate `X = Y⁻¹` bounds the LQ cost in every case the LMIs cover).
    pub cost_bound: f64,
    pub cost_bound_kind: &'static str,
    /// Theorem 6: the largest true cost `x0'P x0` over the sampled cases.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_true_cost: Option<f64>,
    pub proved: String,
    pub sampled: String,
    pub lmi_blocks: Vec<LmiBlockOutput>,
    pub spectrum: SpectrumOutput,
}

/// `ftc design --method polytopic|reliable|guaranteed-cost --json`.
#[derive(Debug, Serialize)]
pub struct LmiDesignOutput {
    pub model: String,
    pub method: String,
    pub states: Vec<String>,
    pub inputs: Vec<String>,
    pub faults: Vec<FaultOutput>,
    #[serde(rename = "K")]
    pub k: Vec<Vec<f64>>,
    /// The certificate `Y` (`X = Y⁻¹`).
    #[serde(rename = "Y")]
    pub y: Vec<Vec<f64>>,
    /// Eigenvalues of `A0 + B0(I - E_εmax)K` (first vertex for polytopic).
    pub closed_loop_poles: Vec<[f64; 2]>,
    /// Clarabel's status (`"solved"`; anything else is an error, never a gain).
    pub status: String,
    pub iterations: u32,
    pub solve_seconds: f64,
    pub lmi_min_margin: f64,
    pub formulation: String,
    pub scaling: String,
    pub objective: String,
    /// The solver's margin `t` (or the fixed margin kept by Theorem 6).
    pub margin_t: f64,
    pub components: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    pub verification: LmiVerificationOutput,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct VerticesFile {
    /// The vertex matrices `A_i`, each an array of rows.
    vertices: Vec<Vec<Vec<f64>>>,
}

/// Reads `vertices = [ [[..], ..], .. ]` (the `A_i` of Corollary 1).
pub fn load_vertices(path: &Path) -> Result<Vec<Mat<f64>>, FtcError> {
    let text = crate::scenario::read_text(path)?;
    let file: VerticesFile = toml::from_str(&text)
        .map_err(|e| FtcError::Input(format!("{}: {}", path.display(), e.message())))?;
    file.vertices
        .iter()
        .enumerate()
        .map(|(i, a)| {
            from_rows(&format!("vertices[{}]", i + 1), a)
                .map_err(|e| FtcError::Input(format!("{}: {e}", path.display())))
        })
        .collect()
}

/// How `ftc design` is given a polytope instead of the Δ1 box.
const VERTICES_FLAG: &str = "--vertices FILE (vertices = [A_1, A_2, ...], each an array of rows)";

/// The vertices of the Δ1 box `A0 + E1 Δ1 F1`, `Δ1 = diag(±1)`, when there are few;
/// `remedy` says how the caller's user gives a polytope instead.
pub fn delta1_vertices(model: &LinearModel, remedy: &str) -> Result<Vec<Mat<f64>>, FtcError> {
    const MAX: usize = 64;
    let Some((e1, f1)) = model
        .uncertainty
        .as_ref()
        .and_then(|u| u.e1.as_ref().zip(u.f1.as_ref()))
    else {
        return Ok(vec![model.a.clone()]);
    };
    let k = e1.ncols();
    if k > 6 {
        return Err(FtcError::Input(format!(
            "the polytope: model `{}` has {k} uncertain entries in A, so its Δ1 box has 2^{k} vertices (more than {MAX}); give the polytope with {remedy}",
            model.name
        )));
    }
    Ok((0..1usize << k)
        .map(|mask| {
            let d = Mat::from_fn(k, k, |i, j| {
                if i != j {
                    0.0
                } else if mask >> i & 1 == 1 {
                    1.0
                } else {
                    -1.0
                }
            });
            &model.a + e1 * &d * f1
        })
        .collect())
}

fn lmi_error(e: lmi_synthesis::LmiError) -> FtcError {
    FtcError::Lmi(e.to_string())
}

fn formulation(name: Option<&str>) -> Result<Formulation, FtcError> {
    match name {
        None | Some("decoupled") => Ok(Formulation::Decoupled),
        Some("condensed") => Ok(Formulation::Condensed),
        Some("as-written") => Ok(Formulation::AsWritten),
        Some(other) => Err(FtcError::Input(format!(
            "--formulation {other}: use decoupled, condensed or as-written"
        ))),
    }
}

fn faults_of(
    model: &LinearModel,
    req: &DesignRequest<'_>,
    method: &str,
) -> Result<Vec<ActuatorFault>, FtcError> {
    if req.actuators.is_empty() || req.faults.is_empty() {
        return Err(FtcError::Input(format!(
            "--method {method} needs --actuator NAME[,NAME..] and --fault EPS[,EPS..] (worst loss of effectiveness in [0, 1]); the model's inputs are {}",
            model.input_names().join(", ")
        )));
    }
    fault_set(model, &req.actuators, &req.faults)
}

/// Bound from the certificate: `x0'Y⁻¹x0`, or `λ_max(Y⁻¹) = 1/λ_min(Y)`.
fn certificate_bound(y: &Mat<f64>, x0: Option<&[f64]>) -> Result<(f64, &'static str), FtcError> {
    use faer::linalg::solvers::DenseSolveCore;
    let n = y.nrows();
    match x0 {
        Some(x0) => {
            if x0.len() != n {
                return Err(FtcError::Input(format!(
                    "--x0 has {} values but the model has {n} states",
                    x0.len()
                )));
            }
            let yinv = y.partial_piv_lu().inverse();
            let v = (0..n)
                .map(|i| (0..n).map(|j| x0[i] * yinv[(i, j)] * x0[j]).sum::<f64>())
                .sum();
            Ok((v, "x0'Y^-1x0"))
        }
        None => {
            let ev = ftc_core::matrix::symmetrize(y.as_ref())
                .self_adjoint_eigenvalues(faer::Side::Lower)
                .map_err(|_| FtcError::Lmi("eigenvalues of Y failed".into()))?;
            Ok((1.0 / ev[0], "lambda_max(Y^-1)"))
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn output(
    model: &LinearModel,
    method: String,
    faults: &[ActuatorFault],
    k: &Mat<f64>,
    y: &Mat<f64>,
    closed_loop_poles: &[faer::c64],
    solve: &SolveReport,
    v: &DesignVerification,
    cost: (f64, &'static str),
    max_true_cost: Option<f64>,
) -> LmiDesignOutput {
    let inputs: Vec<String> = model.inputs.iter().map(|s| s.name.clone()).collect();
    LmiDesignOutput {
        model: model.name.clone(),
        method,
        states: model.states.iter().map(|s| s.name.clone()).collect(),
        faults: faults
            .iter()
            .map(|f| FaultOutput {
                actuator: inputs[f.input].clone(),
                input: f.input,
                eps_max: f.eps_max,
            })
            .collect(),
        inputs,
        k: rows(k.as_ref()),
        y: rows(y.as_ref()),
        closed_loop_poles: poles(closed_loop_poles),
        status: solve.status.as_str().to_owned(),
        iterations: solve.iterations,
        solve_seconds: solve.solve_seconds,
        lmi_min_margin: v.lmi_min_margin,
        formulation: solve.formulation.as_str().to_owned(),
        scaling: solve.scaling.kind.to_owned(),
        objective: solve.objective.to_owned(),
        margin_t: solve.margin,
        components: solve.components,
        note: solve.note.clone(),
        verification: LmiVerificationOutput {
            passed: v.passed,
            max_real_part: v.spectrum.max_real_part,
            lmi_holds: v.lmi_holds,
            lmi_min_margin: v.lmi_min_margin,
            cost_bound: cost.0,
            cost_bound_kind: cost.1,
            max_true_cost,
            proved: v.proved.clone(),
            sampled: v.sampled.clone(),
            lmi_blocks: v.lmi_blocks.iter().map(LmiBlockOutput::from).collect(),
            spectrum: SpectrumOutput {
                cases: v.spectrum.cases,
                fault_grid_points: v.spectrum.fault_grid_points,
                model_cases: v.spectrum.model_cases,
                worst_eps: v.spectrum.worst_eps.clone(),
                worst_model_case: v.spectrum.worst_model_case,
                first_model_spectra: v
                    .spectrum
                    .first_model_spectra
                    .iter()
                    .map(|(eps, ev)| SpectrumPoint {
                        eps: eps.clone(),
                        poles: ev.iter().map(|z| [z.re, z.im]).collect(),
                    })
                    .collect(),
            },
        },
    }
}

/// `ftc design` for the LMI methods.
pub fn design(req: &DesignRequest<'_>) -> Result<LmiDesignOutput, FtcError> {
    let vertices = req.vertices.map(load_vertices).transpose()?;
    let out = design_on(&load_model(req.model)?, req, vertices)?;
    let cost = out.verification.cost_bound;
    if !cost.is_finite() {
        return Err(FtcError::Lmi(format!(
            "the cost bound {cost} ({}) is not a finite number: x0 is too large for this design; scale it",
            out.verification.cost_bound_kind
        )));
    }
    Ok(out)
}

/// The LMI designs on a model already loaded; `vertices` are Corollary 1's `A_i` (default:
/// the vertices of the model's Δ1 box). `req.model` and `req.vertices` are unused.
pub fn design_on(
    model: &LinearModel,
    req: &DesignRequest<'_>,
    vertices: Option<Vec<Mat<f64>>>,
) -> Result<LmiDesignOutput, FtcError> {
    let (n, m) = (model.n_states(), model.n_inputs());
    let q = diagonal_weight("--q-diag", &req.q_diag, n, crate::inputs::Weight::State)?;
    let r = diagonal_weight("--r-diag", &req.r_diag, m, crate::inputs::Weight::Input)?;
    crate::inputs::check_x0("--x0", req.x0.as_deref(), n)?;
    let formulation = formulation(req.formulation.as_deref())?;
    if req.method != DesignMethod::Polytopic && (req.vertices.is_some() || vertices.is_some()) {
        return Err(FtcError::Input(
            "--vertices belongs to --method polytopic".into(),
        ));
    }
    match req.method {
        DesignMethod::Polytopic => {
            if req.formulation.is_some() {
                return Err(FtcError::Input(
                    "--formulation belongs to --method reliable and guaranteed-cost".into(),
                ));
            }
            let faults = faults_of(model, req, "polytopic")?;
            let vertices = match vertices {
                Some(v) => v,
                None => delta1_vertices(model, VERTICES_FLAG)?,
            };
            let options = PolytopicOptions {
                fault_grid_points: req.grid_points,
                ..PolytopicOptions::default()
            };
            let d = polytopic_design(
                &vertices,
                model.b.as_ref(),
                q.as_ref(),
                r.as_ref(),
                &faults,
                &options,
            )
            .map_err(lmi_error)?;
            let cost = certificate_bound(&d.y, req.x0.as_deref())?;
            Ok(output(
                model,
                format!("polytopic (Corollary 1, {} vertices)", vertices.len()),
                &faults,
                &d.k,
                &d.y,
                &d.closed_loop_poles,
                &d.solve,
                &d.verification,
                cost,
                None,
            ))
        }
        DesignMethod::Reliable => {
            let faults = faults_of(model, req, "reliable")?;
            let options = ReliableOptions {
                formulation,
                fault_grid_points: req.grid_points,
                ..ReliableOptions::default()
            };
            let d = reliable_design(model, q.as_ref(), r.as_ref(), &faults, &options)
                .map_err(lmi_error)?;
            let cost = certificate_bound(&d.y, req.x0.as_deref())?;
            Ok(output(
                model,
                "reliable (Theorem 5)".into(),
                &faults,
                &d.k,
                &d.y,
                &d.closed_loop_poles,
                &d.solve,
                &d.verification,
                cost,
                None,
            ))
        }
        DesignMethod::GuaranteedCost => {
            let faults = faults_of(model, req, "guaranteed-cost")?;
            let Some(x0) = req.x0.as_deref() else {
                return Err(FtcError::Input(format!(
                    "--method guaranteed-cost needs --x0 V1,V2,.. ({n} values, the initial state of Theorem 6)"
                )));
            };
            let mut options = GuaranteedCostOptions::default();
            options.reliable.formulation = formulation;
            options.reliable.fault_grid_points = req.grid_points;
            let g = guaranteed_cost_design(model, q.as_ref(), r.as_ref(), &faults, x0, &options)
                .map_err(lmi_error)?;
            let d = &g.design;
            Ok(output(
                model,
                "guaranteed cost (Theorem 6)".into(),
                &faults,
                &d.k,
                &d.y,
                &d.closed_loop_poles,
                &d.solve,
                &d.verification,
                (g.lambda, "lambda (Theorem 6)"),
                Some(g.max_true_cost),
            ))
        }
        DesignMethod::Nominal | DesignMethod::Reconfigurable => Err(FtcError::Input(
            "the nominal and reconfigurable designs are served by commands::design".into(),
        )),
    }
}

impl LmiDesignOutput {
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "model: {}", self.model);
        let _ = writeln!(out, "method: {}", self.method);
        let list: Vec<String> = self
            .faults
            .iter()
            .map(|f| format!("{} up to {:.0} % loss", f.actuator, 100.0 * f.eps_max))
            .collect();
        let _ = writeln!(out, "faults: {}", list.join(", "));
        let _ = writeln!(
            out,
            "solver: Clarabel `{}` in {} iterations, {:.3} s ({} formulation, {} scaling, {} objective, t = {:.3e}{})",
            self.status,
            self.iterations,
            self.solve_seconds,
            self.formulation,
            self.scaling,
            self.objective,
            self.margin_t,
            if self.components > 1 {
                format!(", {} independent components", self.components)
            } else {
                String::new()
            }
        );
        if let Some(note) = &self.note {
            let _ = writeln!(out, "note: {note}");
        }
        let _ = writeln!(out, "\ngain K (u = Kx):");
        let _ = write!(out, "  {:>12}", "");
        for s in &self.states {
            let _ = write!(out, " {s:>11}");
        }
        let _ = writeln!(out);
        for (row, name) in self.k.iter().zip(&self.inputs) {
            let _ = write!(out, "  {name:>12}");
            for v in row {
                let _ = write!(out, " {v:>11.4e}");
            }
            let _ = writeln!(out);
        }
        let _ = writeln!(out, "\nclosed-loop poles at the worst fault:");
        for p in &self.closed_loop_poles {
            if p[1] == 0.0 {
                let _ = writeln!(out, "  {:>12.6}", p[0]);
            } else if p[1] > 0.0 {
                let _ = writeln!(out, "  {:>12.6} ± {:<10.6}i", p[0], p[1]);
            }
        }
        let v = &self.verification;
        let _ = writeln!(
            out,
            "\nverification: {}",
            if v.passed { "PASSED" } else { "FAILED" }
        );
        let _ = writeln!(out, "  proved: {}", v.proved);
        for b in &v.lmi_blocks {
            let _ = writeln!(
                out,
                "    {:<28} {:>3}x{:<3} margin {:>10.3e} (allowance {:.1e}) {}",
                b.name,
                b.size,
                b.size,
                b.margin,
                b.tolerance,
                if b.holds { "holds" } else { "FAILS" }
            );
        }
        let _ = writeln!(out, "  sampled: {}", v.sampled);
        let _ = writeln!(
            out,
            "  cost bound {}: {:.6e}",
            v.cost_bound_kind, v.cost_bound
        );
        out
    }
}
