//! The robust-margin study: the file of `ftc analyze` and a scenario's `[[analyses]]`
//! entries. An [`AnalysisSpec`] is a closed loop of its own (`A`, `E`, `F`, with optional
//! `blocks`), a model with a gain `K` and fault boxes, or (in a scenario) a gain of the
//! scenario's bank by name, or the whole bank. This module checks the spec and builds the
//! [`RobustProblem`]; [`crate::analyze`] computes the margin.

use crate::{
    analyze, gain_margin, AnalyzeOptions, CertificateChoice, LmiCertificate, LmiError,
    MarginReport, MarginSummary,
};
use faer::Mat;
use ftc_core::matrix::from_rows;
use ftc_core::LinearModel;
use lft_uncertainty::{FaultParameter, RobustError, RobustProblem};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// One uncertain actuator loss `ε ∈ [eps_min, eps_max]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FaultBox {
    /// The failing actuator, by input name of the model.
    pub actuator: String,
    /// Smallest loss of effectiveness, in `[0, 1]` (default 0).
    #[serde(default)]
    pub eps_min: f64,
    /// Largest loss of effectiveness, in `[eps_min, 1]`.
    pub eps_max: f64,
}

/// The analysis file (and the `[[analyses]]` scenario section): either `A`, `E`, `F`
/// (with optional `blocks`), or a model (`builtin` / `model`) with a gain `K` and faults.
#[derive(Debug, Clone, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AnalysisSpec {
    #[serde(default)]
    /// Name of the analysis in reports (default: taken from the file or entry).
    pub name: Option<String>,
    /// The nominal `A` (`n x n`, Hurwitz), as rows, for the `A + E Δ F` form.
    #[serde(rename = "A", default)]
    pub a: Option<Vec<Vec<f64>>>,
    /// The left factor `E` (`n x Σ r_i`), as rows.
    #[serde(rename = "E", default)]
    pub e: Option<Vec<Vec<f64>>>,
    /// The right factor `F` (`Σ r_i x n`), as rows.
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
    /// The state-feedback gain `u = Kx` (`m x n`), as rows, closing the loop on the model.
    #[serde(rename = "K", default)]
    pub k: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    /// The uncertain actuator losses of the closed loop.
    pub faults: Vec<FaultBox>,
    /// `"auto"` (default), `"frequency"`, `"parameter_dependent"` or `"quadratic"`.
    #[serde(default)]
    pub certificate: Option<String>,
    /// `[[analyses]]` of a scenario: the gain of this name in the scenario's bank
    /// (`[controllers]` of a simulation, or a campaign's), over the model it was designed on,
    /// with the fault box it was designed for.
    #[serde(default)]
    pub gain: Option<String>,
    /// `[[analyses]]` of a scenario: every gain of the bank, one analysis each.
    #[serde(default)]
    pub bank: bool,
}

/// Where the model of a model-and-gain spec comes from (the caller loads it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelSource<'a> {
    /// The thesis's Appendix B model.
    AppendixB,
    /// A model file, relative to the analysis file.
    File(&'a str),
}

/// Why an analysis spec was refused or its analysis failed.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum AnalysisError {
    /// A key that does not fit; the message says which.
    #[error("{0}")]
    Invalid(String),
    /// A matrix of the spec.
    #[error("analysis: {0}")]
    Matrix(#[from] ftc_core::MatrixError),
    /// The closed loop is not one the analysis accepts (not Hurwitz, shapes, ...).
    #[error("analysis: {0}")]
    Problem(#[from] RobustError),
    /// The analysis itself failed.
    #[error("{0}")]
    Analysis(#[from] LmiError),
    /// The model file of a model-and-gain spec could not be read.
    #[error("{0}")]
    Model(#[from] ftc_core::ModelError),
    /// Entry `key` (`analyses[i]`) of a scenario was refused.
    #[error("{key}: {source}")]
    Entry {
        /// Where the entry is: `analyses[i]`.
        key: String,
        /// Why it was refused.
        #[source]
        source: Box<AnalysisError>,
    },
    /// The margin of gain `name` of a scenario's bank could not be computed.
    #[error("analysis of `{name}`: {source}")]
    Gain {
        /// The gain's name in the bank.
        name: String,
        /// What the margin computation reported.
        #[source]
        source: Box<LmiError>,
    },
}

fn invalid(message: impl Into<String>) -> AnalysisError {
    AnalysisError::Invalid(message.into())
}

fn matrix(name: &str, rows: &Option<Vec<Vec<f64>>>) -> Result<Mat<f64>, AnalysisError> {
    let r = rows
        .as_ref()
        .ok_or_else(|| invalid(format!("analysis: `{name}` is missing")))?;
    Ok(from_rows(name, r)?)
}

impl AnalysisSpec {
    /// The certificate the spec asks for.
    pub fn certificate_choice(&self) -> Result<CertificateChoice, AnalysisError> {
        match self.certificate.as_deref() {
            None | Some("auto") => Ok(CertificateChoice::Auto),
            Some("frequency") => Ok(CertificateChoice::FrequencyMu),
            Some("parameter_dependent") => Ok(CertificateChoice::Lmi(
                LmiCertificate::ParameterDependentLyapunov,
            )),
            Some("quadratic") => Ok(CertificateChoice::Lmi(LmiCertificate::QuadraticDScaled)),
            Some(other) => Err(invalid(format!(
                "analysis.certificate: `{other}` is not one of auto, frequency, parameter_dependent, quadratic"
            ))),
        }
    }

    /// The analysis names a gain of a scenario's bank (`gain` or `bank`) instead of a
    /// closed loop of its own.
    pub fn by_bank(&self) -> bool {
        self.gain.is_some() || self.bank
    }

    /// Checks a `gain`/`bank` entry against the bank's gain names (`None`: the scenario has
    /// no bank); `key` names the entry in errors.
    pub fn check_bank_entry(
        &self,
        key: &str,
        bank_names: Option<&[String]>,
    ) -> Result<(), AnalysisError> {
        let own = self.a.is_some()
            || self.e.is_some()
            || self.f.is_some()
            || self.builtin.is_some()
            || self.model.is_some()
            || self.k.is_some()
            || !self.faults.is_empty()
            || self.blocks.is_some();
        if own || (self.gain.is_some() && self.bank) {
            return Err(invalid(format!(
                "{key}: `gain` or `bank` analyses a gain of the scenario's bank on its own model; give either one of them or a closed loop (A, E, F, or a model with K), not both"
            )));
        }
        let Some(names) = bank_names else {
            return Err(invalid(format!(
                "{key}: `gain`/`bank` need a bank of controllers ([controllers] of a [simulation], or a [campaign]); this scenario has none"
            )));
        };
        if let Some(g) = &self.gain {
            if !names.contains(g) {
                return Err(invalid(format!(
                    "{key}.gain: `{g}` is not a gain of the bank (its gains: {})",
                    names.join(", ")
                )));
            }
        }
        Ok(())
    }

    /// The model a model-and-gain spec needs (`None` for `A`, `E`, `F`), checked against the
    /// other keys.
    pub fn model_source(&self) -> Result<Option<ModelSource<'_>>, AnalysisError> {
        let direct = self.a.is_some() || self.e.is_some() || self.f.is_some();
        let modelled = self.builtin.is_some() || self.model.is_some() || self.k.is_some();
        if direct && modelled {
            return Err(invalid(
                "analysis: give either A, E, F (the closed loop) or a model with K, not both",
            ));
        }
        if direct {
            if !self.faults.is_empty() {
                return Err(invalid(
                    "analysis.faults: fault boxes need a model and a gain (A, E, F already are the closed loop)",
                ));
            }
            return Ok(None);
        }
        match (&self.builtin, &self.model) {
            (Some(_), Some(_)) => Err(invalid("analysis: give `builtin` or `model`, not both")),
            (Some(b), None) if b != "appendix_b" => Err(invalid(format!(
                "analysis.builtin: `{b}` is not a built-in model; the only one is `appendix_b`"
            ))),
            (None, Some(f)) => Ok(Some(ModelSource::File(f))),
            _ => Ok(Some(ModelSource::AppendixB)),
        }
    }

    /// The problem the spec describes; `model` is the one [`AnalysisSpec::model_source`]
    /// named (ignored for `A`, `E`, `F`).
    pub fn problem(&self, model: Option<&LinearModel>) -> Result<RobustProblem, AnalysisError> {
        match (self.model_source()?, model) {
            (None, _) => {
                let a = matrix("A", &self.a)?;
                let e = matrix("E", &self.e)?;
                let f = matrix("F", &self.f)?;
                let blocks = self.blocks.clone().unwrap_or_else(|| vec![1; e.ncols()]);
                Ok(RobustProblem::new(a, e, f, blocks)?)
            }
            (Some(_), Some(model)) => {
                let gain = matrix("K", &self.k)?;
                model_problem(model, &gain, &self.faults)
            }
            (Some(_), None) => Err(invalid("analysis: the model of the closed loop is missing")),
        }
    }
}

/// The closed loop of a model with a gain and fault boxes (fault actuators by input name).
pub fn model_problem(
    model: &LinearModel,
    gain: &Mat<f64>,
    faults: &[FaultBox],
) -> Result<RobustProblem, AnalysisError> {
    let mut params = Vec::with_capacity(faults.len());
    for f in faults {
        let input = model.input_index(&f.actuator).ok_or_else(|| {
            invalid(format!(
                "analysis.faults: `{}` is not an input of {} (inputs: {})",
                f.actuator,
                model.name,
                model.input_names().join(", ")
            ))
        })?;
        params.push(FaultParameter {
            input,
            eps_min: f.eps_min,
            eps_max: f.eps_max,
        });
    }
    Ok(RobustProblem::closed_loop(model, gain.as_ref(), &params)?)
}

/// The most states a margin analysis may have: each ray of its destabilizing-Δ search solves
/// an eigenproblem of the bialternate sum, `n (n - 1) / 2` square.
pub const MAX_ANALYSIS_STATES: usize = 40;

/// The most uncertain parameters `δ_i` a margin analysis may have: its destabilizing-Δ
/// search refines every coordinate, and its certificate scales every block.
pub const MAX_ANALYSIS_PARAMETERS: usize = 64;

/// The work of one margin analysis, estimated from its sizes before it starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct AnalysisWork {
    /// States `n` of `A`.
    pub states: usize,
    /// Uncertain parameters `q`.
    pub parameters: usize,
    /// Rays the destabilizing-Δ search solves with the default options: every vertex
    /// direction (`2^(q-1)`, `q <= 12`) or `q + 512` sampled ones, and its coordinate
    /// refinement (2 passes over the 3 best directions, about 21 rays a coordinate).
    pub rays: u64,
    /// The order `n (n - 1) / 2` of the eigenproblem each ray solves.
    pub ray_order: usize,
}

impl AnalysisWork {
    /// `analysis <name>: n states, q parameters, R rays of order m`.
    pub fn line(&self, name: &str) -> String {
        format!(
            "analysis {name}: {} states, {} parameters, about {} rays of an order-{} eigenproblem",
            self.states, self.parameters, self.rays, self.ray_order
        )
    }
}

/// Estimates the work of analyzing `problem` and refuses one beyond
/// [`MAX_ANALYSIS_STATES`] or [`MAX_ANALYSIS_PARAMETERS`], or whose nominal `A` is not
/// Hurwitz (its margin would be 0: an error the analysis would find only after the rest of
/// a scenario ran). `ftc check`, `ftc run` and `ftc analyze` all call it first.
pub fn estimate_analysis(problem: &RobustProblem) -> Result<AnalysisWork, AnalysisError> {
    let (n, q) = (problem.n_states(), problem.n_parameters());
    if n > MAX_ANALYSIS_STATES || q > MAX_ANALYSIS_PARAMETERS {
        return Err(invalid(format!(
            "analysis: {n} states and {q} uncertain parameters; an analysis may have at most {MAX_ANALYSIS_STATES} states and {MAX_ANALYSIS_PARAMETERS} parameters (each ray of its search solves an order n(n-1)/2 eigenproblem, and it refines every parameter)"
        )));
    }
    let alpha = lft_uncertainty::robust::spectral_abscissa(problem.a())?;
    if alpha.is_nan() || alpha >= 0.0 {
        return Err(RobustError::NotHurwitz {
            max_real_part: alpha,
        }
        .into());
    }
    let base = if (1..=12).contains(&q) {
        1u64 << (q - 1)
    } else {
        q as u64 + 512
    };
    Ok(AnalysisWork {
        states: n,
        parameters: q,
        rays: base + 2 * 3 * 21 * q as u64,
        ray_order: n * n.saturating_sub(1) / 2,
    })
}

/// Analyzes `problem` with `choice` and builds the report (the one place that times it).
/// Refuses what [`estimate_analysis`] refuses, before any work.
pub fn analyze_problem(
    name: &str,
    problem: &RobustProblem,
    choice: CertificateChoice,
) -> Result<MarginReport, AnalysisError> {
    estimate_analysis(problem)?;
    let started = std::time::Instant::now();
    let options = AnalyzeOptions {
        certificate: choice,
        ..AnalyzeOptions::default()
    };
    let r = analyze(problem, &options)?;
    Ok(MarginReport::new(
        name,
        problem,
        &r,
        started.elapsed().as_secs_f64(),
    ))
}

/// A gain of a scenario's bank, with the faults it was designed for (input index and largest
/// loss of effectiveness): the fault box its margin is certified over.
#[derive(Debug, Clone)]
pub struct NamedGain {
    /// Its name in the bank (what `gain = "..."` refers to).
    pub name: String,
    /// The state feedback `u = K x`, inputs x states of the set's model.
    pub k: Mat<f64>,
    /// `(input, eps_max)` of each actuator it was designed to lose.
    pub faults: Vec<(usize, f64)>,
    /// The model the gain closes the loop on when it is not the set's: a servo's gain feeds
    /// back integrators too, so its model is the set's augmented with them
    /// ([`LinearModel::with_integrators`]). `None`: the set's model.
    pub model: Option<LinearModel>,
}

/// The bank of a simulation or a campaign, on the model its gains were designed on.
#[derive(Debug, Clone)]
pub struct GainSet {
    /// The design model (its Δ box is the uncertainty the margins are certified over).
    pub model: LinearModel,
    /// The gains, in bank order.
    pub gains: Vec<NamedGain>,
}

/// Checks a scenario's `[[analyses]]` before anything runs: each entry is a closed loop of its
/// own (`A E F` or a model with `K`, built by `problem_of`, which loads the model), or names a
/// gain of the bank (`gain`), or asks for all of them (`bank`); `bank_names` are the gains of
/// the scenario's bank (`None`: it has none). Errors carry the entry's key `analyses[i]`.
///
/// Returns the work of each entry that is a closed loop of its own, with its name
/// ([`estimate_analysis`], which also refuses a nominal `A` that is not Hurwitz); the bank's
/// entries are sized when the bank is designed.
pub fn check_analyses(
    specs: &[AnalysisSpec],
    bank_names: Option<&[String]>,
    problem_of: impl Fn(&AnalysisSpec) -> Result<RobustProblem, AnalysisError>,
) -> Result<Vec<(String, AnalysisWork)>, AnalysisError> {
    let mut work = vec![];
    for (i, spec) in specs.iter().enumerate() {
        let key = format!("analyses[{i}]");
        let at = |source| AnalysisError::Entry {
            key: key.clone(),
            source: Box::new(source),
        };
        spec.certificate_choice().map_err(at)?;
        if spec.by_bank() {
            // Its errors name the entry already.
            spec.check_bank_entry(&key, bank_names)?;
        } else {
            let problem = problem_of(spec).map_err(at)?;
            let name = spec.name.clone().unwrap_or_else(|| key.clone());
            work.push((name, estimate_analysis(&problem).map_err(at)?));
        }
    }
    Ok(work)
}

/// One margin to compute.
enum Job<'a> {
    Spec(&'a AnalysisSpec),
    Gain(&'a LinearModel, &'a NamedGain),
}

/// Runs `[[analyses]]` (checked by [`check_analyses`]), the gains of the bank from `bank`,
/// in parallel with rayon: each takes seconds on the B747. Returns one summary per margin, in
/// the order of the entries (a `bank = true` entry gives one per gain, in bank order).
pub fn run_analyses(
    specs: &[AnalysisSpec],
    bank: Option<&GainSet>,
    problem_of: impl Fn(&AnalysisSpec) -> Result<RobustProblem, AnalysisError> + Sync,
) -> Result<Vec<MarginSummary>, AnalysisError> {
    use rayon::prelude::*;
    let mut jobs: Vec<(String, Job)> = vec![];
    for spec in specs {
        match (&spec.gain, spec.bank, bank) {
            (Some(g), _, Some(set)) => {
                let gain =
                    set.gains.iter().find(|x| &x.name == g).ok_or_else(|| {
                        invalid(format!("analyses: `{g}` is not a gain of the bank"))
                    })?;
                let name = spec.name.clone().unwrap_or_else(|| g.clone());
                jobs.push((
                    name,
                    Job::Gain(gain.model.as_ref().unwrap_or(&set.model), gain),
                ));
            }
            (None, true, Some(set)) => jobs.extend(set.gains.iter().map(|gain| {
                let model = gain.model.as_ref().unwrap_or(&set.model);
                (gain.name.clone(), Job::Gain(model, gain))
            })),
            _ => jobs.push((
                spec.name.clone().unwrap_or_else(|| "analysis".into()),
                Job::Spec(spec),
            )),
        }
    }
    jobs.par_iter()
        .map(|(name, job)| {
            let report = match job {
                Job::Spec(spec) => {
                    analyze_problem(name, &problem_of(spec)?, spec.certificate_choice()?)?
                }
                Job::Gain(model, gain) => gain_margin(
                    name,
                    model,
                    gain.k.as_ref(),
                    &gain.faults,
                    &AnalyzeOptions::default(),
                )
                .map_err(|source| AnalysisError::Gain {
                    name: name.clone(),
                    source: Box::new(source),
                })?,
            };
            Ok(MarginSummary::from(&report))
        })
        .collect::<Vec<_>>()
        // In entry order: the error is the first failing entry's, whatever the threads did.
        .into_iter()
        .collect()
}
