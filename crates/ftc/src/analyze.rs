//! `ftc analyze FILE` and a scenario's `[[analyses]]`: the certified robust stability margin
//! of a closed loop (`lmi_synthesis::analyze`), from `A E F`, from a model, a gain and fault
//! boxes, or of the gains of the scenario's bank (`lmi_synthesis::gain_margin`). No numerics
//! here.

use crate::FtcError;
use faer::Mat;
use ftc_core::LinearModel;
use lft_uncertainty::RobustProblem;
pub use lmi_synthesis::analysis::AnalysisSpec;
use lmi_synthesis::analysis::{analyze_problem, ModelSource};
use lmi_synthesis::{AnalyzeOptions, MarginReport, MarginSummary};
use std::path::Path;

/// A gain a scenario's study made, with the faults it was designed for (input index and
/// largest loss).
#[derive(Debug, Clone)]
pub struct NamedGain {
    pub name: String,
    pub k: Mat<f64>,
    pub faults: Vec<(usize, f64)>,
}

/// The bank of a simulation or a campaign, on the model its gains were designed on.
#[derive(Debug, Clone)]
pub struct GainSet {
    pub model: LinearModel,
    pub gains: Vec<NamedGain>,
}

impl GainSet {
    pub fn of_bank(model: &LinearModel, bank: &[fdi_observer::BankedGain]) -> Self {
        Self {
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
                })
                .collect(),
        }
    }
}

/// Checks `[[analyses]]` before anything runs: each entry is a closed loop of its own (`A E F`
/// or a model with `K`), or names a gain of the bank (`gain`), or asks for all of them
/// (`bank`); `bank_names` are the gains of the scenario's bank (`None`: it has none).
pub fn check_analyses(
    specs: &[AnalysisSpec],
    base: &Path,
    bank_names: Option<&[String]>,
) -> Result<(), FtcError> {
    for (i, spec) in specs.iter().enumerate() {
        let key = format!("analyses[{i}]");
        let at = |e: FtcError| input(format!("{key}: {e}"));
        spec.certificate_choice().map_err(|e| at(e.into()))?;
        if spec.by_bank() {
            spec.check_bank_entry(&key, bank_names)?;
        } else {
            spec_problem(spec, base).map_err(at)?;
        }
    }
    Ok(())
}

/// Runs `[[analyses]]`, the gains of the bank from `bank` (checked by [`check_analyses`]).
/// The bank's analyses run in parallel (each takes seconds on the B747).
pub fn run_analyses(
    specs: &[AnalysisSpec],
    base: &Path,
    bank: Option<&GainSet>,
) -> Result<Vec<MarginSummary>, FtcError> {
    use rayon::prelude::*;
    let mut jobs: Vec<(String, Job)> = vec![];
    for spec in specs {
        match (&spec.gain, spec.bank, bank) {
            (Some(g), _, Some(set)) => {
                let gain =
                    set.gains.iter().find(|x| &x.name == g).ok_or_else(|| {
                        input(format!("analyses: `{g}` is not a gain of the bank"))
                    })?;
                jobs.push((
                    spec.name.clone().unwrap_or_else(|| g.clone()),
                    Job::Gain(set, gain),
                ));
            }
            (None, true, Some(set)) => {
                for gain in &set.gains {
                    jobs.push((gain.name.clone(), Job::Gain(set, gain)));
                }
            }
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
                    let choice = spec.certificate_choice()?;
                    analyze_problem(name, &spec_problem(spec, base)?, choice)?
                }
                Job::Gain(set, gain) => lmi_synthesis::gain_margin(
                    name,
                    &set.model,
                    gain.k.as_ref(),
                    &gain.faults,
                    &AnalyzeOptions::default(),
                )
                .map_err(|source| FtcError::BankAnalysis {
                    name: name.clone(),
                    source: Box::new(source),
                })?,
            };
            Ok(MarginSummary::from(&report))
        })
        .collect()
}

enum Job<'a> {
    Spec(&'a AnalysisSpec),
    Gain(&'a GainSet, &'a NamedGain),
}

fn input(msg: impl Into<String>) -> FtcError {
    FtcError::Input(msg.into())
}

/// The problem a spec describes, its model loaded (`base`: the directory of relative model
/// paths).
pub fn spec_problem(spec: &AnalysisSpec, base: &Path) -> Result<RobustProblem, FtcError> {
    let model = match spec.model_source()? {
        None => None,
        Some(ModelSource::AppendixB) => Some(crate::inputs::load_model(None)?),
        Some(ModelSource::File(f)) => Some(LinearModel::from_file(base.join(f))?),
    };
    Ok(spec.problem(model.as_ref())?)
}

/// `ftc analyze FILE`.
pub fn analyze_file(path: &Path) -> Result<MarginReport, FtcError> {
    let text = crate::scenario::read_text(path)?;
    let spec: AnalysisSpec =
        toml::from_str(&text).map_err(|e| input(format!("{}: {}", path.display(), e.message())))?;
    analyze_spec(&spec, path.parent().unwrap_or(Path::new(".")))
}

/// One spec (a file or an `[[analyses]]` entry).
pub fn analyze_spec(spec: &AnalysisSpec, base: &Path) -> Result<MarginReport, FtcError> {
    let choice = spec.certificate_choice()?;
    let problem = spec_problem(spec, base)?;
    let name = spec.name.clone().unwrap_or_else(|| "analysis".into());
    Ok(analyze_problem(&name, &problem, choice)?)
}
