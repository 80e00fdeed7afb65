//! The design study of a scenario: `[uncertainty]` and `[[designs]]` over one linear model
//! (LQR, Theorems 2/3, Corollary 1, Theorems 5/6 and Example 3's Lyapunov inequality).
//!
//! [`DesignStudy::check`] resolves every name, range and key of every entry against the
//! model before anything is computed (what `ftc check` stops at); [`DesignStudy::run`]
//! designs and verifies each entry through [`crate::designs`]. When `[uncertainty]` names an
//! identification as the source, the identified model and its linearizations come in as
//! [`Identified`]: the identification itself is `lft-uncertainty`'s study (or the envelope's
//! of `b747-dynamics`).

use crate::designs::{
    self, DesignError, DesignMethod, DesignReport, DesignRequest, LyapunovReport,
};
use crate::LmiError;
use faer::Mat;
use ftc_core::matrix::from_rows;
use ftc_core::text::{matrix_text, poles_text, short};
use ftc_core::values::in_range;
use ftc_core::WeightError;
use ftc_core::{diagonal_weight, LinearModel, MatrixError, ModelError, ValueError, Weight};
use lft_uncertainty::NormBoundedModel;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// `[uncertainty]`: which uncertainty the designs see.
///
/// `norm_bounded = "model"` (default: the model's `E1 F1 E2 F2`), `"identification"` (the
/// model identified by `[identification]` replaces `[model]` for the designs, with its
/// nominal `A0 B0`), or `"none"`. `polytope` gives the vertices `A_i` of Corollary 1 and
/// Example 3: `"identification"` (the identified linearizations themselves), `"delta_box"`
/// (the vertices of `A0 + E1 Δ1 F1`, the default), or inline `vertices`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UncertaintySpec {
    /// Where the norm-bounded factors come from: `model`, `identification` or `none`.
    pub norm_bounded: String,
    /// Where the polytope of `A` matrices comes from: `delta_box`, `identification`, or the
    /// inline `vertices`.
    pub polytope: String,
    /// Inline polytope vertices `A_i` (each `n x n`, as rows); used when given.
    pub vertices: Vec<Vec<Vec<f64>>>,
}

impl Default for UncertaintySpec {
    fn default() -> Self {
        Self {
            norm_bounded: "model".into(),
            polytope: "delta_box".into(),
            vertices: vec![],
        }
    }
}

/// `[[designs]]`: one controller design, verified, reported and (with `eigenvalue_map`)
/// drawn by the caller from its spectra.
///
/// `method = "lqr" | "reconfigurable" | "polytopic" | "reliable" | "guaranteed_cost" |
/// "lyapunov_inequality"`; the last one is Example 3's `A_i'P + PA_i ≺ bound·I` on the
/// polytope's vertices, with no controller.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignSpec {
    /// Name of the entry in reports and file names.
    pub name: String,
    /// The method (see above).
    pub method: String,
    #[serde(default)]
    /// Faulty actuators by input name (none for `lqr`).
    pub actuators: Vec<String>,
    #[serde(default)]
    /// Worst loss of effectiveness per actuator (or one for all), in `[0, 1]`.
    pub eps_max: Vec<f64>,
    #[serde(default)]
    /// Diagonal of `Q` (one for all states, or one per state).
    pub q_diag: Vec<f64>,
    #[serde(default)]
    /// Diagonal of `R` (one for all inputs, or one per input).
    pub r_diag: Vec<f64>,
    /// Initial state (Theorem 6 needs it; the other LMI designs bound `x0'Y⁻¹x0` with it).
    pub x0: Option<Vec<f64>>,
    /// Fault-grid points per actuator of the verification.
    #[serde(default = "default_design_grid")]
    pub grid: usize,
    /// `decoupled` (default), `condensed` or `as-written` (Theorems 5 and 6).
    pub formulation: Option<String>,
    /// Draw the closed-loop poles over the fault grid (thesis Figure 4.4).
    #[serde(default)]
    pub eigenvalue_map: bool,
    /// `lyapunov_inequality`: the right-hand side `bound·I` (thesis (2.16): 1).
    pub bound: Option<f64>,
    /// `lyapunov_inequality`: a printed solution to check against the same inequalities.
    #[serde(rename = "check_P")]
    pub check_p: Option<Vec<Vec<f64>>>,
    /// Also certify the gain's robust margin over the model's Δ box and the fault box.
    #[serde(default)]
    pub robust_margin: bool,
}

fn default_design_grid() -> usize {
    11
}

/// Why a design study was refused or failed; every variant names the key it is about.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum StudyError {
    /// A key that does not fit the method, the model or the other sections; the message
    /// starts with the key path.
    #[error("{message}")]
    Invalid {
        /// The key path, e.g. ``designs[2] (`name`).eps_max``.
        key: String,
        /// The full message, key path first.
        message: String,
    },
    /// A number out of its range.
    #[error(transparent)]
    Value(#[from] ValueError),
    /// `q_diag` or `r_diag`.
    #[error(transparent)]
    Weight(#[from] WeightError),
    /// A matrix of the file (vertices, `check_P`).
    #[error("{key}{source}")]
    Matrix {
        /// A prefix naming the key (empty when the matrix error names it already).
        key: String,
        /// The shape or finiteness problem.
        #[source]
        source: Box<MatrixError>,
    },
    /// The identified model could not be named after the scenario's model.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The design of entry `key` failed (request, Riccati or LMI).
    #[error("{key}: {source}")]
    Design {
        /// The entry's key, e.g. ``designs[1] (`name`)``.
        key: String,
        /// Why the design failed.
        #[source]
        source: Box<DesignError>,
    },
    /// Example 3's inequality of entry `key` could not be solved or checked.
    #[error("{key}: {source}")]
    Lmi {
        /// The entry's key path.
        key: String,
        /// Why the solve or check failed.
        #[source]
        source: Box<LmiError>,
    },
}

impl StudyError {
    fn invalid(key: &str, message: String) -> Self {
        StudyError::Invalid {
            key: key.to_owned(),
            message,
        }
    }
}

/// What the designs know of `[identification]` before it has run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IdentificationFacts {
    /// The identified model will have an input matrix (listed models with `B`, or the
    /// envelope).
    pub has_b: bool,
}

/// An identification's results, handed to [`DesignStudy::run`].
#[derive(Debug, Clone, Copy)]
pub struct Identified<'a> {
    /// The identified norm-bounded model.
    pub model: &'a NormBoundedModel,
    /// The linearizations `(A_i, B_i)` it was identified from (the polytope's vertices when
    /// `polytope = "identification"`).
    pub linearizations: &'a [(Mat<f64>, Mat<f64>)],
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum NormBoundedSource {
    Model,
    Identification,
    None,
}

#[derive(Debug, Clone)]
enum PolytopeSource {
    DeltaBox,
    Identification,
    Given(Vec<Mat<f64>>),
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum MethodKind {
    Design(DesignMethod),
    LyapunovInequality,
}

/// How a scenario gives a polytope instead of the Δ1 box.
const VERTICES_KEY: &str = "[uncertainty] vertices = [A_1, A_2, ...] (each an array of rows)";

/// `[uncertainty]` and `[[designs]]`, checked against the model.
#[derive(Debug, Clone)]
pub struct DesignStudy {
    base_model: LinearModel,
    identification: Option<IdentificationFacts>,
    norm_bounded: NormBoundedSource,
    polytope: PolytopeSource,
    designs: Vec<(DesignSpec, MethodKind)>,
}

/// One design's result, by kind.
#[derive(Debug, Serialize)]
#[serde(untagged)]
#[non_exhaustive]
pub enum DesignOutcome {
    /// A controller design ([`crate::designs`]).
    Design(DesignReport),
    /// Example 3's `P` and its check ([`crate::designs::LyapunovReport`]).
    LyapunovInequality(Box<LyapunovReport>),
}

/// A `[[designs]]` entry's result.
#[derive(Debug, Serialize)]
pub struct DesignResult {
    /// The entry's `name`.
    pub name: String,
    /// The method as the entry names it.
    pub method: String,
    /// The model the design saw (after `[uncertainty]`).
    pub model: String,
    /// The verification passed.
    pub passed: bool,
    /// What the design (or Example 3) produced, with its checks.
    pub report: DesignOutcome,
    /// Files drawn from this design by the caller (the eigenvalue map).
    pub files: Vec<String>,
    /// The entry asked for an eigenvalue map of its spectra.
    #[serde(skip)]
    pub eigenvalue_map: bool,
}

fn method_kind(key: &str, name: &str) -> Result<MethodKind, StudyError> {
    if name == "lyapunov_inequality" {
        return Ok(MethodKind::LyapunovInequality);
    }
    DesignMethod::from_name(name)
        .filter(|_| !name.contains('-'))
        .map(MethodKind::Design)
        .ok_or_else(|| {
            StudyError::invalid(
                &format!("{key}.method"),
                format!("{key}.method = \"{name}\": use lqr, reconfigurable, polytopic, reliable, guaranteed_cost or lyapunov_inequality"),
            )
        })
}

/// The vertices of `model`'s Δ1 box for design `key`, refused when too many to enumerate.
fn box_vertices(key: &str, model: &LinearModel) -> Result<Vec<Mat<f64>>, StudyError> {
    designs::delta1_vertices(model, VERTICES_KEY).map_err(|source| StudyError::Design {
        key: key.to_owned(),
        source: Box::new(source),
    })
}

fn matrices(key: &str, list: &[Vec<Vec<f64>>]) -> Result<Vec<Mat<f64>>, StudyError> {
    list.iter()
        .enumerate()
        .map(|(i, a)| {
            from_rows(&format!("{key}[{i}]"), a).map_err(|source| StudyError::Matrix {
                key: String::new(),
                source: Box::new(source),
            })
        })
        .collect()
}

/// `[uncertainty]`: which norm-bounded model and which polytope the designs see.
fn uncertainty_sources(
    u: &UncertaintySpec,
) -> Result<(NormBoundedSource, PolytopeSource), StudyError> {
    let norm_bounded = match u.norm_bounded.as_str() {
        "model" => NormBoundedSource::Model,
        "identification" => NormBoundedSource::Identification,
        "none" => NormBoundedSource::None,
        other => {
            return Err(StudyError::invalid(
                "uncertainty.norm_bounded",
                format!(
                    "uncertainty.norm_bounded = \"{other}\": use model, identification or none"
                ),
            ))
        }
    };
    if !u.vertices.is_empty() && u.polytope != "delta_box" && u.polytope != "given" {
        return Err(StudyError::invalid(
            "uncertainty.polytope",
            format!(
                "uncertainty: vertices are given, so polytope must be \"given\" (or left out), not \"{}\"",
                u.polytope
            ),
        ));
    }
    let polytope =
        if !u.vertices.is_empty() {
            PolytopeSource::Given(matrices("uncertainty.vertices", &u.vertices)?)
        } else {
            match u.polytope.as_str() {
                "delta_box" => PolytopeSource::DeltaBox,
                "identification" => PolytopeSource::Identification,
                "given" => return Err(StudyError::invalid(
                    "uncertainty.vertices",
                    "uncertainty.polytope = \"given\" needs uncertainty.vertices = [A_1, A_2, ...]"
                        .into(),
                )),
                other => {
                    return Err(StudyError::invalid(
                        "uncertainty.polytope",
                        format!(
                        "uncertainty.polytope = \"{other}\": use delta_box, identification or given"
                    ),
                    ))
                }
            }
        };
    Ok((norm_bounded, polytope))
}

/// The keys each controller method needs or refuses, so that the design functions (which
/// also serve `ftc design` and name its flags) meet no error of their own input.
fn check_method_keys(key: &str, d: &DesignSpec, method: DesignMethod) -> Result<(), StudyError> {
    let invalid = |message: String| Err(StudyError::invalid(key, message));
    if method == DesignMethod::Nominal {
        if !d.actuators.is_empty() || !d.eps_max.is_empty() {
            return invalid(format!(
                "{key}: method = \"{}\" is the nominal design; it takes no actuators or eps_max",
                d.method
            ));
        }
    } else {
        if d.actuators.is_empty() {
            return invalid(format!(
                "{key}: method = \"{}\" needs actuators and eps_max (the worst loss of effectiveness of each, in [0, 1])",
                d.method
            ));
        }
        if d.eps_max.len() != 1 && d.eps_max.len() != d.actuators.len() {
            return invalid(format!(
                "{key}.eps_max: {} values for {} actuators; give one for all or one each",
                d.eps_max.len(),
                d.actuators.len()
            ));
        }
    }
    if method == DesignMethod::GuaranteedCost && d.x0.is_none() {
        return invalid(format!(
            "{key}: method = \"guaranteed_cost\" needs x0 (the initial state of Theorem 6, one value per state)"
        ));
    }
    if let Some(f) = &d.formulation {
        if !matches!(
            method,
            DesignMethod::Reliable | DesignMethod::GuaranteedCost
        ) {
            return invalid(format!(
                "{key}.formulation belongs to the reliable and guaranteed_cost methods"
            ));
        }
        if !matches!(f.as_str(), "decoupled" | "condensed" | "as-written") {
            return invalid(format!(
                "{key}.formulation = \"{f}\": use decoupled, condensed or as-written"
            ));
        }
    }
    if d.eigenvalue_map && !method.is_lmi() {
        return invalid(format!(
            "{key}.eigenvalue_map: the map draws the fault-grid spectrum of the LMI methods (polytopic, reliable, guaranteed_cost)"
        ));
    }
    Ok(())
}

/// The keys of Example 3's inequality, which designs no controller.
fn check_lyapunov_keys(key: &str, d: &DesignSpec) -> Result<(), StudyError> {
    if d.robust_margin {
        return Err(StudyError::invalid(key, format!(
            "{key}: robust_margin certifies a controller gain; method = \"lyapunov_inequality\" designs none"
        )));
    }
    if !d.actuators.is_empty() || !d.eps_max.is_empty() || d.eigenvalue_map {
        return Err(StudyError::invalid(key, format!(
            "{key}: lyapunov_inequality designs no controller: actuators, eps_max and eigenvalue_map do not apply"
        )));
    }
    if let Some(b) = d.bound {
        in_range(&format!("{key}.bound"), b, -1e12, 1e12)?;
    }
    Ok(())
}

/// Weights, actuator names and `x0` against the model the design will see.
fn check_design_inputs(key: &str, d: &DesignSpec, model: &LinearModel) -> Result<(), StudyError> {
    let (n, m) = (model.n_states(), model.n_inputs());
    diagonal_weight(&format!("{key}.q_diag"), &d.q_diag, n, Weight::State)?;
    diagonal_weight(&format!("{key}.r_diag"), &d.r_diag, m, Weight::Input)?;
    for a in &d.actuators {
        if model.input_index(a).is_none() {
            return Err(StudyError::invalid(
                &format!("{key}.actuators"),
                format!(
                    "{key}.actuators: `{a}` is not an input of model `{}`; its inputs are {}",
                    model.name,
                    model.input_names().join(", ")
                ),
            ));
        }
    }
    if let Some(x0) = &d.x0 {
        if x0.len() != n {
            return Err(StudyError::invalid(
                &format!("{key}.x0"),
                format!(
                    "{key}.x0 has {} values; model `{}` has {n} states",
                    x0.len(),
                    model.name
                ),
            ));
        }
    }
    Ok(())
}

/// The key path of design `i`, as errors name it.
fn design_key(i: usize, d: &DesignSpec) -> String {
    format!("designs[{i}] (`{}`)", d.name)
}

impl DesignStudy {
    /// Checks `[uncertainty]` and every `[[designs]]` entry against `base_model` (the
    /// scenario's `[model]`); `identification` says whether `[identification]` is there and
    /// what it will give. Designs nothing.
    pub fn check(
        base_model: LinearModel,
        uncertainty: &UncertaintySpec,
        entries: &[DesignSpec],
        identification: Option<IdentificationFacts>,
    ) -> Result<Self, StudyError> {
        let (norm_bounded, polytope) = uncertainty_sources(uncertainty)?;
        let needs_identification = norm_bounded == NormBoundedSource::Identification
            || matches!(polytope, PolytopeSource::Identification);
        if needs_identification && identification.is_none() {
            return Err(StudyError::invalid(
                "uncertainty",
                "uncertainty: `identification` is named as a source, but the scenario has no [identification]".into(),
            ));
        }
        let mut study = DesignStudy {
            base_model,
            identification,
            norm_bounded,
            polytope,
            designs: Vec::with_capacity(entries.len()),
        };
        let known = (norm_bounded != NormBoundedSource::Identification)
            .then(|| study.design_model(None))
            .transpose()?;
        for (i, d) in entries.iter().enumerate() {
            let key = design_key(i, d);
            if entries[..i].iter().any(|o| o.name == d.name) {
                return Err(StudyError::invalid(
                    &format!("{key}.name"),
                    format!("{key}.name: used twice"),
                ));
            }
            let kind = method_kind(&key, &d.method)?;
            if d.grid < 2 {
                return Err(StudyError::invalid(
                    &format!("{key}.grid"),
                    format!(
                        "{key}.grid = {}: at least 2 (both ends of [0, eps_max])",
                        d.grid
                    ),
                ));
            }
            if kind != MethodKind::LyapunovInequality && (d.bound.is_some() || d.check_p.is_some())
            {
                return Err(StudyError::invalid(
                    &key,
                    format!("{key}: bound and check_P belong to method = \"lyapunov_inequality\""),
                ));
            }
            study.check_entry(&key, d, kind, known.as_ref())?;
            study.designs.push((d.clone(), kind));
        }
        Ok(study)
    }

    /// `known` is the model the designs will see, when it is known before the
    /// identification runs (every source but `identification`).
    fn check_entry(
        &self,
        key: &str,
        d: &DesignSpec,
        kind: MethodKind,
        known: Option<&LinearModel>,
    ) -> Result<(), StudyError> {
        let identified = self.norm_bounded == NormBoundedSource::Identification;
        let box_polytope = matches!(self.polytope, PolytopeSource::DeltaBox);
        match kind {
            MethodKind::LyapunovInequality => {
                check_lyapunov_keys(key, d)?;
                if let (true, Some(model)) = (box_polytope, known) {
                    box_vertices(key, model)?;
                }
                Ok(())
            }
            MethodKind::Design(method) => {
                if identified && self.identification.is_some_and(|f| !f.has_b) {
                    return Err(StudyError::invalid(key, format!(
                        "{key}: uncertainty.norm_bounded = \"identification\" needs identified models with B (a controller design needs an input matrix)"
                    )));
                }
                for (j, e) in d.eps_max.iter().enumerate() {
                    in_range(&format!("{key}.eps_max[{j}]"), *e, 0.0, 1.0)?;
                }
                check_method_keys(key, d, method)?;
                // Actuator names, weights and fault counts are checked against the model
                // the design will see; an identified model exists only after the
                // identification, so those checks happen in `run`.
                if let Some(model) = known {
                    check_design_inputs(key, d, model)?;
                    // The Δ box must be small enough to enumerate before the first design.
                    if method == DesignMethod::Polytopic && box_polytope {
                        box_vertices(key, model)?;
                    }
                }
                Ok(())
            }
        }
    }

    /// The model the designs see: the scenario's model with its own uncertainty, none, or
    /// the identified model (its nominal `A0 B0` and factors `E1 F1 E2 F2`).
    fn design_model(
        &self,
        identified: Option<&NormBoundedModel>,
    ) -> Result<LinearModel, StudyError> {
        let base = &self.base_model;
        match (self.norm_bounded, identified) {
            (NormBoundedSource::Model, _) => Ok(base.clone()),
            (NormBoundedSource::None, _) => {
                let mut m = base.clone();
                m.uncertainty = None;
                Ok(m)
            }
            (NormBoundedSource::Identification, Some(id)) => {
                let mut model = id.to_linear_model(&base.states, &base.inputs)?;
                // Named after [model] only when it has the identified model's shape (the
                // envelope of that aircraft); a model of listed matrices is its own.
                let same_shape =
                    base.n_states() == id.n_states() && base.n_inputs() == id.n_inputs();
                model.name = if same_shape {
                    format!("{}_identified", base.name)
                } else {
                    "identified".into()
                };
                model.description =
                    "the norm-bounded model of [identification] (Section 2.3.1)".into();
                model.source = "ftc identification".into();
                Ok(model)
            }
            (NormBoundedSource::Identification, None) => Err(StudyError::invalid(
                "uncertainty.norm_bounded",
                "uncertainty.norm_bounded = \"identification\": the identification produced no model".into(),
            )),
        }
    }

    /// Designs and verifies every entry, in order.
    pub fn run(&self, identified: Option<Identified<'_>>) -> Result<Vec<DesignResult>, StudyError> {
        let model = self.design_model(identified.map(|i| i.model))?;
        let vertices = match &self.polytope {
            PolytopeSource::DeltaBox => None,
            PolytopeSource::Given(v) => Some(v.clone()),
            PolytopeSource::Identification => {
                identified.map(|i| i.linearizations.iter().map(|(a, _)| a.clone()).collect())
            }
        };
        let mut results = Vec::with_capacity(self.designs.len());
        for (i, (d, kind)) in self.designs.iter().enumerate() {
            let key = design_key(i, d);
            let result = match kind {
                MethodKind::LyapunovInequality => {
                    let v = match &vertices {
                        Some(v) => v.clone(),
                        None => box_vertices(&key, &model)?,
                    };
                    lyapunov_design(&key, d, &v)?
                }
                MethodKind::Design(method) => {
                    check_design_inputs(&key, d, &model)?;
                    let polytope = match (&vertices, *method == DesignMethod::Polytopic) {
                        (_, false) => None,
                        (Some(v), true) => Some(v.clone()),
                        (None, true) => Some(box_vertices(&key, &model)?),
                    };
                    let report = designs::design(&model, &request(d, *method), polytope).map_err(
                        |source| StudyError::Design {
                            key: key.clone(),
                            source: Box::new(source),
                        },
                    )?;
                    DesignResult {
                        name: d.name.clone(),
                        method: d.method.clone(),
                        model: model.name.clone(),
                        passed: report.passed(),
                        report: DesignOutcome::Design(report),
                        files: vec![],
                        eigenvalue_map: d.eigenvalue_map,
                    }
                }
            };
            results.push(result);
        }
        Ok(results)
    }
}

fn request(d: &DesignSpec, method: DesignMethod) -> DesignRequest {
    DesignRequest {
        method,
        actuators: d.actuators.clone(),
        faults: d.eps_max.clone(),
        q_diag: d.q_diag.clone(),
        r_diag: d.r_diag.clone(),
        x0: d.x0.clone(),
        grid_points: d.grid,
        formulation: d.formulation.clone(),
        robust_margin: d.robust_margin,
    }
}

fn lyapunov_design(
    key: &str,
    d: &DesignSpec,
    vertices: &[Mat<f64>],
) -> Result<DesignResult, StudyError> {
    let bound = d.bound.unwrap_or(1.0);
    let lmi = |source: LmiError| StudyError::Lmi {
        key: key.to_owned(),
        source: Box::new(source),
    };
    let solved = crate::lyapunov_inequality(vertices, bound, &crate::SolverOptions::default())
        .map_err(lmi)?;
    let given = match &d.check_p {
        None => None,
        Some(p) => {
            let p = from_rows("check_P", p).map_err(|source| StudyError::Matrix {
                key: format!("{key}."),
                source: Box::new(source),
            })?;
            let check = crate::check_lyapunov_inequality(vertices, bound, &p).map_err(lmi)?;
            Some((p, check))
        }
    };
    let report = LyapunovReport::new(
        &solved,
        vertices.len(),
        bound,
        given.as_ref().map(|(p, c)| (p, c)),
    );
    Ok(DesignResult {
        name: d.name.clone(),
        method: d.method.clone(),
        model: format!("polytope of {} vertices", vertices.len()),
        passed: report.verification.passed,
        report: DesignOutcome::LyapunovInequality(Box::new(report)),
        files: vec![],
        eigenvalue_map: false,
    })
}

impl DesignResult {
    /// The method and the spectra of the eigenvalue map this entry asked for (an LMI
    /// design with `eigenvalue_map = true`).
    pub fn eigenvalue_map(&self) -> Option<(&str, &[designs::SpectrumPoint])> {
        match (&self.report, self.eigenvalue_map) {
            (DesignOutcome::Design(DesignReport::Lmi(o)), true) => {
                Some((&o.method, &o.verification.spectrum.first_model_spectra))
            }
            _ => None,
        }
    }

    /// The key numbers of this design, one line each (text report and the HTML pages).
    pub fn lines(&self) -> Vec<String> {
        let mut v = vec![];
        let verdict = if self.passed {
            "verified"
        } else {
            "NOT verified"
        };
        let name = &self.name;
        match &self.report {
            DesignOutcome::Design(DesignReport::Riccati(o)) => v.push(format!(
                "design `{name}` ({}): {verdict}; worst closed-loop real part over the fault sweep {}, cost bound {} ({})",
                o.method,
                short(o.verification.max_real_part),
                short(o.verification.cost_bound),
                o.verification.cost_bound_kind
            )),
            DesignOutcome::Design(DesignReport::Lmi(o)) => {
                v.push(format!(
                    "design `{name}` ({}): Clarabel {}, {verdict}; smallest LMI margin {}, worst closed-loop real part {} over {} cases, {} = {}",
                    o.method,
                    o.status,
                    short(o.verification.lmi_min_margin),
                    short(o.verification.max_real_part),
                    o.verification.spectrum.cases,
                    o.verification.cost_bound_kind,
                    short(o.verification.cost_bound)
                ));
                v.push(format!(
                    "design `{name}`: closed-loop poles at the worst-case fault: {}",
                    poles_text(&o.closed_loop_poles)
                ));
            }
            DesignOutcome::LyapunovInequality(o) => {
                v.push(format!(
                    "`{name}`: A_i'P + PA_i < {} I on {} vertices: Clarabel {}, margin t* = {}, {verdict}; P = {}",
                    short(o.bound),
                    o.vertices,
                    o.status,
                    short(o.margin_t),
                    matrix_text(&o.p)
                ));
                if let Some(g) = &o.given_p {
                    v.push(format!(
                        "`{name}`: the given P = {} {} the same inequalities (smallest margin {})",
                        matrix_text(&g.p),
                        if g.check.passed { "satisfies" } else { "does NOT satisfy" },
                        short(g.check.min_margin)
                    ));
                }
            }
        }
        if let DesignOutcome::Design(r) = &self.report {
            if let Some(m) = r.robust_margin() {
                v.push(format!("design `{name}`: {}", m.to_line()));
            }
        }
        v
    }
}
