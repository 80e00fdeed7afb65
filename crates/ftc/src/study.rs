//! The identification and design studies of a scenario, wired: `[identification]` goes to
//! `lft_uncertainty::study` (listed linearizations) or `b747_dynamics::envelope` (the
//! nonlinear B747's envelope), `[uncertainty]` and `[[designs]]` to
//! `lmi_synthesis::study`; the eigenvalue maps the designs ask for are drawn by
//! `ftc-report`. This module reads the `file` an identification names and writes the files.

use crate::FtcError;
use b747_dynamics::envelope::identify_envelope;
use ftc_core::LinearModel;
pub use ftc_report::summary::IdentificationOutput;
use lft_uncertainty::study::{identify_models, IdentificationSpec, Linearizations, Source};
use lft_uncertainty::{IdentifyOptions, NormBoundedModel};
use lmi_synthesis::study::{
    DesignResult, DesignSpec, DesignStudy, IdentificationFacts, Identified, UncertaintySpec,
};
use std::path::{Path, PathBuf};

/// The identification and design part of a scenario.
#[derive(Debug, Clone)]
pub struct StudyScenario {
    /// `[model]`: the model the designs are checked against.
    pub model: b747_dynamics::model_spec::ModelSpec,
    /// `[uncertainty]`: the norm-bounded model of the robust designs.
    pub uncertainty: UncertaintySpec,
    /// `[identification]`, if any.
    pub identification: Option<IdentificationSpec>,
    /// `[[designs]]`.
    pub designs: Vec<DesignSpec>,
    /// The directory model and linearization files are relative to.
    pub base_dir: PathBuf,
}

/// What the study part of a scenario produced (its parts go into `summary.json`).
#[derive(Debug)]
pub struct StudyReport {
    /// What the identification found.
    pub identification: Option<IdentificationOutput>,
    /// Each design with its verification.
    pub designs: Vec<DesignResult>,
    /// The eigenvalue maps written, relative to the output directory.
    pub files: Vec<String>,
}

/// The identification to run, resolved.
#[derive(Debug, Clone)]
enum IdentificationPlan {
    Models {
        models: Linearizations,
        origin: String,
        options: IdentifyOptions,
    },
    Envelope {
        grid: [usize; 3],
    },
}

/// A study checked before anything is computed.
#[derive(Debug, Clone)]
pub struct CheckedStudy {
    identification: Option<IdentificationPlan>,
    designs: DesignStudy,
}

fn identification_plan(
    spec: &IdentificationSpec,
    base_dir: &Path,
) -> Result<IdentificationPlan, FtcError> {
    let options = spec.options()?;
    Ok(match spec.source()? {
        Source::Envelope(grid) => IdentificationPlan::Envelope { grid },
        Source::File(f) => {
            let path = base_dir.join(f);
            IdentificationPlan::Models {
                models: crate::identify::load_models(&path)?,
                origin: path.display().to_string(),
                options,
            }
        }
        Source::Tables(tables) => IdentificationPlan::Models {
            models: lft_uncertainty::study::models_from_tables(
                tables,
                "identification",
                "[[identification.models]]",
            )?,
            origin: "identification".into(),
            options,
        },
    })
}

/// Checks `[identification]`, `[uncertainty]` and every `[[designs]]` entry against the
/// model. Loads (or trims and linearizes) the model; identifies and designs nothing.
pub fn check_study(s: &StudyScenario) -> Result<CheckedStudy, FtcError> {
    let base_model: LinearModel = s.model.linear_model(&s.base_dir)?;
    let identification = s
        .identification
        .as_ref()
        .map(|spec| identification_plan(spec, &s.base_dir))
        .transpose()?;
    let facts = identification.as_ref().map(|plan| IdentificationFacts {
        has_b: match plan {
            IdentificationPlan::Models { models, .. } => {
                models.first().is_some_and(|(_, b)| b.ncols() > 0)
            }
            IdentificationPlan::Envelope { .. } => true,
        },
    });
    let designs = DesignStudy::check(base_model, &s.uncertainty, &s.designs, facts)?;
    Ok(CheckedStudy {
        identification,
        designs,
    })
}

/// Identifies and designs: every result verified; eigenvalue maps into `out`.
pub fn run_study(checked: &CheckedStudy, out: &Path) -> Result<StudyReport, FtcError> {
    let (identification, identified): (_, Option<(NormBoundedModel, Linearizations)>) =
        match &checked.identification {
            None => (None, None),
            Some(IdentificationPlan::Models {
                models,
                origin,
                options,
            }) => {
                let (report, model) = identify_models(models, options, origin)?;
                (
                    Some(IdentificationOutput::Models(Box::new(report))),
                    Some((model, models.clone())),
                )
            }
            Some(IdentificationPlan::Envelope { grid }) => {
                let ac = b747_dynamics::Aircraft::b747();
                let id = identify_envelope(&ac, (grid[0], grid[1], grid[2]))?;
                (
                    Some(IdentificationOutput::Envelope(Box::new(id.report))),
                    Some((id.model, id.linearizations)),
                )
            }
        };
    let mut designs =
        checked.designs.run(
            identified
                .as_ref()
                .map(|(model, linearizations)| Identified {
                    model,
                    linearizations,
                }),
        )?;
    let mut files = vec![];
    for d in &mut designs {
        if let Some((method, spectra)) = d.eigenvalue_map() {
            let stem = format!("{}_eigenvalues", ftc_core::names::slug(&d.name));
            let title = format!(
                "{}: closed-loop eigenvalues for every fault on the grid ({method}, Δ = 0)",
                d.name
            );
            crate::output::prepare(out)?;
            let drawn = ftc_report::eigenvalues::write_eigenvalue_map(spectra, &title, out, &stem)?;
            files.extend(drawn.iter().cloned());
            d.files = drawn;
        }
    }
    Ok(StudyReport {
        identification,
        designs,
        files,
    })
}
