//! `ftc run FILE --out DIR` for the simulation study: the plant the scenario asks for, the
//! study checked and flown by `fdi_observer::simulation`, then one CSV per run, the plots and
//! the summary written. The Theorem 5 gains of the bank come from `lmi-synthesis`.

use crate::scenario::SimulationScenario;
use crate::FtcError;
use fdi_observer::simulation::spec::FlownPlant;
use fdi_observer::simulation::{
    check_simulation, CheckedSimulation, GainDesigner, SimulationResult,
};
use fdi_observer::{BankedGain, DesignedFor};
use ftc_core::{ActuatorFault, LinearModel};
pub use ftc_report::summary::SimulationSummary;
use std::path::Path;

/// A scenario's simulation checked against its model before anything is computed, with the
/// aircraft it flies when that is not the linear model.
pub struct CheckedScenario {
    /// The sections as read.
    pub scenario: SimulationScenario,
    /// The simulation checked against its model by `fdi_observer::simulation`.
    pub simulation: CheckedSimulation,
    /// `plant = "nonlinear_b747"`: the aircraft flown instead of the linear model.
    nonlinear: Option<b747_dynamics::model_spec::TrimmedB747>,
}

/// Checks a parsed scenario's simulation against its model (the one validation of `ftc run`
/// and `ftc check`). Reads the model file if the scenario names one; designs nothing.
pub fn check_scenario(scenario: SimulationScenario) -> Result<CheckedScenario, FtcError> {
    let (model, nonlinear) = match scenario.spec.simulation.plant {
        FlownPlant::Linear => (scenario.model.linear_model(&scenario.base_dir())?, None),
        FlownPlant::NonlinearB747 => {
            let (model, plant) = scenario
                .model
                .flown_aircraft("simulation.plant = \"nonlinear_b747\"")?;
            (model, Some(plant))
        }
    };
    let simulation = check_simulation(scenario.spec.clone(), model)?;
    ftc_report::simulation::check_plots(
        &scenario.plots,
        simulation.model(),
        simulation.channels(),
        simulation.tracked_state(),
        &simulation.run_labels(),
    )?;
    Ok(CheckedScenario {
        scenario,
        simulation,
        nonlinear,
    })
}

/// Theorem 5 (`lmi-synthesis`) for the `reliable` gains of a bank; a gain that fails its
/// verification is not put in the bank.
struct ReliableDesigner;

impl GainDesigner for ReliableDesigner {
    fn reliable(
        &self,
        name: &str,
        model: &LinearModel,
        q: faer::MatRef<'_, f64>,
        r: faer::MatRef<'_, f64>,
        faults: &[ActuatorFault],
        grid: usize,
    ) -> Result<BankedGain, Box<dyn std::error::Error + Send + Sync>> {
        let options = lmi_synthesis::ReliableOptions {
            fault_grid_points: grid,
            ..lmi_synthesis::ReliableOptions::default()
        };
        let d = lmi_synthesis::reliable_design(model, q, r, faults, &options)?;
        let v = &d.verification;
        if !v.passed {
            return Err(format!(
                "the Theorem 5 gain failed its verification (smallest LMI margin {:e}, worst sampled closed-loop real part {:e}); it is not put in the bank",
                v.lmi_min_margin, v.spectrum.max_real_part
            )
            .into());
        }
        let designed_for = faults
            .iter()
            .map(|f| DesignedFor {
                input: f.input,
                eps_max: f.eps_max,
            })
            .collect();
        let mut gain = BankedGain::new(
            name,
            d.k.as_ref(),
            designed_for,
            "lmi-synthesis Theorem 5 (reliable)",
        );
        gain.verified_max_real_part = Some(v.spectrum.max_real_part);
        Ok(gain)
    }
}

/// Designs the bank of a checked scenario and flies every run.
pub fn fly_checked(checked: CheckedScenario) -> Result<SimulationResult, FtcError> {
    let plant = checked
        .nonlinear
        .as_ref()
        .map(|p| p as &dyn ftc_core::Plant);
    Ok(checked.simulation.fly(&ReliableDesigner, plant)?)
}

/// An error about the scenario file `path` (its keys, or a study of it that failed), named
/// after it; errors of the model file and of the aircraft's trim name their own file or
/// point, and stay as they are.
pub(crate) fn in_file(path: &Path, e: FtcError) -> FtcError {
    match e {
        e @ (FtcError::Input(_)
        | FtcError::Simulation(_)
        | FtcError::Identification(_)
        | FtcError::Design(_)
        | FtcError::Analysis(_)
        | FtcError::Campaign(_)
        | FtcError::Value(_)
        | FtcError::Report(_)
        | FtcError::ModelSpec(b747_dynamics::model_spec::ModelSpecError::Invalid(_))) => {
            FtcError::InFile {
                path: path.to_owned(),
                source: Box::new(e),
            }
        }
        other => other,
    }
}

/// Designs, flies and reports a checked scenario into `out` (CSVs and plots; the caller
/// writes the summary); `path` names it in errors. Also returns the bank flown, on its
/// design model, for `[[analyses]]`.
pub fn run_checked(
    checked: CheckedScenario,
    path: &Path,
    out: &Path,
) -> Result<(SimulationSummary, crate::analyze::GainSet), FtcError> {
    let meta = checked.scenario.scenario.clone();
    let model = checked.simulation.model().clone();
    let plots = checked.scenario.plots.clone();
    let result = fly_checked(checked).map_err(|e| in_file(path, e))?;
    std::fs::create_dir_all(out).map_err(FtcError::io("create", out))?;
    let mut files = vec![];
    for run in &result.runs {
        let csv = format!("{}.csv", ftc_core::names::slug(&run.label));
        let file = out.join(&csv);
        std::fs::write(&file, result.csv(run)).map_err(FtcError::io("write", &file))?;
        files.push(csv);
    }
    let report = result.report(&files);
    files.extend(ftc_report::simulation::render(&plots, &result, out)?);
    let bank = crate::analyze::gain_set(&model, &result.bank);
    Ok((
        SimulationSummary {
            scenario: meta.name,
            title: meta.title,
            thesis: meta.thesis,
            report,
            files,
        },
        bank,
    ))
}
