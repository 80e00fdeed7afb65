//! One function per subcommand: inputs in, a report out. No numerics here.

use crate::inputs::{diagonal_weight, fault_set, load_care_problem, load_model};
use crate::report::{
    poles, rows, CareOutput, DesignOutput, FaultOutput, SweepOutput, VerificationOutput,
};
use crate::FtcError;
use ftc_core::LinearModel;
use riccati::{RiccatiError, SweepOptions};
use std::path::Path;

/// The design methods of `ftc design`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DesignMethod {
    /// LQR on the nominal model, thesis Section 4.1.
    Nominal,
    /// Worst-case ARE design, Theorem 2 (one actuator) or Theorem 3 (several).
    Reconfigurable,
    /// LMI (4.20) of Corollary 1 on a polytope of A matrices (`crate::lmi_design`).
    Polytopic,
    /// LMIs (4.23)-(4.24) of Theorem 5 (`crate::lmi_design`).
    Reliable,
    /// Theorem 6, min λ subject to (4.36)-(4.38) (`crate::lmi_design`).
    GuaranteedCost,
}

impl DesignMethod {
    /// The LMI designs, whose reports come from [`crate::lmi_design::design`].
    pub fn is_lmi(self) -> bool {
        matches!(
            self,
            Self::Polytopic | Self::Reliable | Self::GuaranteedCost
        )
    }
}

/// What `ftc design` was asked to do.
#[derive(Debug, Clone)]
pub struct DesignRequest<'a> {
    pub model: Option<&'a Path>,
    pub method: DesignMethod,
    pub actuators: Vec<String>,
    pub faults: Vec<f64>,
    pub q_diag: Vec<f64>,
    pub r_diag: Vec<f64>,
    pub x0: Option<Vec<f64>>,
    pub grid_points: usize,
    /// `--vertices FILE` (polytopic only).
    pub vertices: Option<&'a Path>,
    /// `--formulation NAME` (reliable and guaranteed-cost only).
    pub formulation: Option<String>,
}

/// `ftc care FILE`.
pub fn care(path: &Path) -> Result<CareOutput, FtcError> {
    let p = load_care_problem(path)?;
    let sol = riccati::lqr(p.a.as_ref(), p.b.as_ref(), p.q.as_ref(), p.r.as_ref())
        .map_err(|e| riccati_error(e, None))?;
    Ok(CareOutput {
        x: rows(sol.x.as_ref()),
        k: rows(sol.k.as_ref()),
        closed_loop_poles: poles(&sol.closed_loop_poles),
        relative_residual: sol.report.relative_residual,
        max_closed_loop_real_part: sol.report.max_closed_loop_real_part,
        method: sol.report.method.to_owned(),
        sign_iterations: sol.report.sign_iterations,
        newton_steps: sol.report.newton_steps,
    })
}

/// `ftc design`.
pub fn design(req: &DesignRequest<'_>) -> Result<DesignOutput, FtcError> {
    design_on(&load_model(req.model)?, req)
}

/// The nominal or reconfigurable design on a model already loaded (`req.model` unused).
pub fn design_on(model: &LinearModel, req: &DesignRequest<'_>) -> Result<DesignOutput, FtcError> {
    let n = model.n_states();
    let m = model.n_inputs();
    let q = diagonal_weight("--q-diag", &req.q_diag, n, crate::inputs::Weight::State)?;
    let r = diagonal_weight("--r-diag", &req.r_diag, m, crate::inputs::Weight::Input)?;
    crate::inputs::check_x0("--x0", req.x0.as_deref(), n)?;
    let states: Vec<String> = model.states.iter().map(|s| s.name.clone()).collect();
    let inputs: Vec<String> = model.inputs.iter().map(|s| s.name.clone()).collect();
    let kind = if req.x0.is_some() {
        "x0'Xx0"
    } else {
        "lambda_max(X)"
    };
    if req.vertices.is_some() || req.formulation.is_some() {
        return Err(FtcError::Input(
            "--vertices and --formulation belong to the LMI methods (polytopic, reliable, guaranteed-cost)".into(),
        ));
    }
    match req.method {
        DesignMethod::Polytopic | DesignMethod::Reliable | DesignMethod::GuaranteedCost => Err(
            FtcError::Input("the LMI methods are served by ftc::lmi_design::design".into()),
        ),
        DesignMethod::Nominal => {
            if !req.actuators.is_empty() || !req.faults.is_empty() {
                return Err(FtcError::Input(
                    "--actuator and --fault belong to --method reconfigurable".into(),
                ));
            }
            let sol = riccati::lqr(model.a.as_ref(), model.b.as_ref(), q.as_ref(), r.as_ref())
                .map_err(|e| riccati_error(e, Some(model)))?;
            let cost_bound = sol
                .cost_bound(req.x0.as_deref())
                .map_err(|e| riccati_error(e, Some(model)))?;
            Ok(DesignOutput {
                model: model.name.clone(),
                method: "nominal".into(),
                states,
                inputs,
                faults: vec![],
                k: rows(sol.k.as_ref()),
                x: rows(sol.x.as_ref()),
                closed_loop_poles: poles(&sol.closed_loop_poles),
                relative_residual: sol.report.relative_residual,
                verification: VerificationOutput {
                    max_real_part: sol.report.max_closed_loop_real_part,
                    cost_bound,
                    cost_bound_kind: kind,
                    // A NaN anywhere fails: only a stable closed loop with a finite cost passes.
                    passed: sol.report.max_closed_loop_real_part < 0.0 && cost_bound.is_finite(),
                    sweep: None,
                },
            })
        }
        DesignMethod::Reconfigurable => {
            let faults = fault_set(model, &req.actuators, &req.faults)?;
            let options = SweepOptions {
                grid_points: req.grid_points,
                x0: req.x0.clone(),
                ..SweepOptions::default()
            };
            let d = riccati::reconfigurable_design(
                model.a.as_ref(),
                model.b.as_ref(),
                q.as_ref(),
                r.as_ref(),
                &faults,
                &options,
            )
            .map_err(|e| riccati_error(e, Some(model)))?;
            let v = &d.verification;
            Ok(DesignOutput {
                model: model.name.clone(),
                method: if faults.len() == 1 {
                    "reconfigurable (Theorem 2)".into()
                } else {
                    "reconfigurable (Theorem 3)".into()
                },
                faults: faults
                    .iter()
                    .map(|f| FaultOutput {
                        actuator: inputs[f.input].clone(),
                        input: f.input,
                        eps_max: f.eps_max,
                    })
                    .collect(),
                states,
                inputs,
                k: rows(d.k.as_ref()),
                x: rows(d.x.as_ref()),
                closed_loop_poles: poles(&d.closed_loop_poles),
                relative_residual: d.care.relative_residual,
                verification: VerificationOutput {
                    max_real_part: v.max_real_part,
                    cost_bound: v.cost_bound,
                    cost_bound_kind: kind,
                    passed: v.passed,
                    sweep: Some(SweepOutput {
                        grid_points_per_actuator: v.grid_points_per_actuator,
                        cases_checked: v.cases_checked,
                        worst_stability_eps: v.worst_stability_eps.clone(),
                        max_cost: v.max_cost,
                        worst_cost_eps: v.worst_cost_eps.clone(),
                        cost_tolerance: v.cost_tolerance,
                        x_consistency_gap: v.x_consistency_gap,
                        max_lemma2_eigenvalue: v.max_lemma2_eigenvalue,
                        lemma2_tolerance: v.lemma2_tolerance,
                        lemma2_holds_on_box: v.lemma2_holds_on_box,
                    }),
                },
            })
        }
    }
}

/// A solver error as one line, with state and input names where the model gives them.
fn riccati_error(e: RiccatiError, model: Option<&LinearModel>) -> FtcError {
    let name_of_state = |k: usize| {
        model
            .and_then(|m| m.states.get(k.wrapping_sub(1)))
            .map(|s| format!(" (state {k} is `{}`)", s.name))
            .unwrap_or_default()
    };
    let suffix = match &e {
        RiccatiError::NotStabilizable { dominant_state, .. }
        | RiccatiError::NotDetectable { dominant_state, .. } => name_of_state(*dominant_state),
        _ => String::new(),
    };
    FtcError::Riccati(format!("{e}{suffix}"))
}
