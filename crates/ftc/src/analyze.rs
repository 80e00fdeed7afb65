//! `ftc analyze FILE` and a scenario's `[[analyses]]`: the certified robust stability margin
//! of a closed loop, from `A E F`, from a model, a gain and fault boxes, or of the gains of
//! the scenario's bank. The specs, their checks and the runs are `lmi_synthesis::analysis`'s;
//! this module loads the models they name and hands over the bank. No numerics here.

use crate::FtcError;
use ftc_core::LinearModel;
use lft_uncertainty::RobustProblem;
use lmi_synthesis::analysis::{analyze_problem, AnalysisError, ModelSource};
pub use lmi_synthesis::analysis::{AnalysisSpec, GainSet, NamedGain};
use lmi_synthesis::{MarginReport, MarginSummary};
use std::path::Path;

/// The bank of a simulation or a campaign as the gains `[[analyses]]` certify, on `model`.
pub fn gain_set(model: &LinearModel, bank: &[fdi_observer::BankedGain]) -> GainSet {
    GainSet {
        model: model.clone(),
        gains: bank
            .iter()
            .map(|g| NamedGain {
                name: g.name.clone(),
                k: g.k.clone(),
                faults: g
                    .designed_for
                    .iter()
                    .map(|f| (f.input, f.eps_max))
                    .collect(),
                model: None,
            })
            .collect(),
    }
}

/// The servo loop's gain (`[campaign.allocated]`) as `[[analyses]]` certify it, named `lqi`:
/// `u = P K [x; z]` on `model` augmented with the integrators the servo feeds back. No fault
/// box: its margin is over the model's uncertainty with every effector healthy (the
/// allocator, not the gain, answers a fault).
pub fn servo_gain(
    model: &LinearModel,
    servo: &montecarlo::allocated::ServoDesign,
) -> Result<NamedGain, FtcError> {
    Ok(NamedGain {
        name: SERVO_GAIN.into(),
        k: servo.effector_gain(),
        faults: vec![],
        model: Some(model.with_integrators(&montecarlo::allocated::INTEGRATED)?),
    })
}

/// The name `[[analyses]]` give the servo loop's gain.
pub const SERVO_GAIN: &str = "lqi";

/// Checks `[[analyses]]` before anything runs ([`lmi_synthesis::analysis::check_analyses`]);
/// model files are relative to `base`.
pub fn check_analyses(
    specs: &[AnalysisSpec],
    base: &Path,
    bank_names: Option<&[String]>,
) -> Result<Vec<(String, lmi_synthesis::analysis::AnalysisWork)>, FtcError> {
    let problem_of = |spec: &AnalysisSpec| spec_problem(spec, base);
    Ok(lmi_synthesis::analysis::check_analyses(
        specs, bank_names, problem_of,
    )?)
}

/// Runs `[[analyses]]`, the gains of the bank from `bank`, in parallel.
pub fn run_analyses(
    specs: &[AnalysisSpec],
    base: &Path,
    bank: Option<&GainSet>,
) -> Result<Vec<MarginSummary>, FtcError> {
    let problem_of = |spec: &AnalysisSpec| spec_problem(spec, base);
    Ok(lmi_synthesis::analysis::run_analyses(
        specs, bank, problem_of,
    )?)
}

/// The problem a spec describes, its model loaded (`base`: the directory of relative model
/// paths).
pub fn spec_problem(spec: &AnalysisSpec, base: &Path) -> Result<RobustProblem, AnalysisError> {
    let model = match spec.model_source()? {
        None => None,
        Some(ModelSource::AppendixB) => {
            Some(LinearModel::from_toml_str(crate::inputs::APPENDIX_B_MODEL)?)
        }
        Some(ModelSource::File(f)) => Some(LinearModel::from_file(base.join(f))?),
    };
    spec.problem(model.as_ref())
}

/// `ftc analyze FILE`.
pub fn analyze_file(path: &Path) -> Result<MarginReport, FtcError> {
    let text = crate::scenario::read_text(path)?;
    let spec: AnalysisSpec = toml::from_str(&text)
        .map_err(|e| FtcError::Input(format!("{}: {}", path.display(), e.message())))?;
    analyze_spec(&spec, path.parent().unwrap_or(Path::new(".")))
}

/// One spec (a file or an `[[analyses]]` entry).
pub fn analyze_spec(spec: &AnalysisSpec, base: &Path) -> Result<MarginReport, FtcError> {
    let choice = spec.certificate_choice()?;
    let problem = spec_problem(spec, base)?;
    let name = spec.name.clone().unwrap_or_else(|| "analysis".into());
    Ok(analyze_problem(&name, &problem, choice)?)
}
