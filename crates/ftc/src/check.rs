//! `ftc check FILE` and the dispatch of `ftc run`: one scenario format, split into its
//! studies, each checked by exactly the code `ftc run` uses before it computes anything:
//! [`crate::study::check_study`] (`[identification]`, `[[designs]]`),
//! [`crate::simulation::check_scenario`] (`[simulation]` and its sections),
//! [`crate::campaign::check_campaign`] (`[campaign]`). A campaign check trims the aircraft
//! and designs the bank, as `ftc run` does before its first flight (that is where
//! `montecarlo` checks the spec), but flies nothing.
//!
//! `ftc run` then runs the studies in that order into one directory and writes one
//! `summary.json` (`ftc_report::summary::ScenarioSummary`) and an `index.html` for the whole scenario.

use crate::analyze;
use crate::campaign;
use crate::scenario::{self, Scenario, ScenarioParts};
use crate::simulation;
use crate::study;
use crate::FtcError;
pub use ftc_report::summary::{ScenarioSummary, Study};
use serde::Serialize;
use std::path::Path;

impl ScenarioParts {
    /// The studies present, in run order.
    pub fn studies(&self) -> Vec<Study> {
        let p = self;
        let study = p.study.as_ref();
        [
            (
                study.is_some_and(|s| s.identification.is_some()),
                Study::Identification,
            ),
            (study.is_some_and(|s| !s.designs.is_empty()), Study::Designs),
            (p.simulation.is_some(), Study::Simulation),
            (p.campaign.is_some(), Study::Campaign),
            (!p.analyses.is_empty(), Study::Analyses),
            (p.recoverability.is_some(), Study::Recoverability),
        ]
        .into_iter()
        .filter_map(|(present, s)| present.then_some(s))
        .collect()
    }
}

/// What `ftc check` says about a valid file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct CheckOutcome {
    /// `[scenario] name`.
    pub scenario: String,
    /// The studies the file holds, in run order.
    pub studies: Vec<Study>,
    /// What the campaign will fly, if the file has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub work: Option<montecarlo::flight::WorkEstimate>,
    /// The work of each `[[analyses]]` entry that is a closed loop of its own, by name.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub analysis_work: Vec<(String, lmi_synthesis::analysis::AnalysisWork)>,
}

impl CheckOutcome {
    /// `ok: <scenario name> (<studies>)`, and a campaign's work on a second line.
    pub fn to_text(&self) -> String {
        let studies: Vec<&str> = self.studies.iter().map(|s| s.as_str()).collect();
        let mut work = self
            .work
            .map(|w| format!("\n{}", w.line()))
            .unwrap_or_default();
        for (name, w) in &self.analysis_work {
            work.push('\n');
            work.push_str(&w.line(name));
        }
        format!("ok: {} ({}){work}", self.scenario, studies.join(", "))
    }
}

/// Parses scenario text: TOML syntax first, then every key, then which sections belong
/// together. `path`, if given, names the file in errors and is where model files are looked
/// up from.
pub fn parse_text(text: &str, path: Option<&Path>) -> Result<ScenarioParts, FtcError> {
    let mut s: Scenario = scenario::parse_toml(text, path).map_err(FtcError::Input)?;
    if let Some(p) = path {
        s.path = p.to_owned();
    }
    s.into_parts().map_err(|e| named(path, e))
}

/// Reads and parses a scenario file.
pub fn parse_file(path: &Path) -> Result<ScenarioParts, FtcError> {
    parse_text(&scenario::read_text(path)?, Some(path))
}

fn named(path: Option<&Path>, e: FtcError) -> FtcError {
    match path {
        Some(p) => simulation::in_file(p, e),
        None => e,
    }
}

/// A scenario's studies, each checked by the code that will run it.
struct CheckedParts {
    study: Option<study::CheckedStudy>,
    simulation: Option<simulation::CheckedScenario>,
    campaign: Option<(
        campaign::CampaignScenario,
        montecarlo::flight::SwitchingFlight,
    )>,
    analysis_work: Vec<(String, lmi_synthesis::analysis::AnalysisWork)>,
    recoverability: Option<b747_dynamics::recover_study::CheckedRecoverability>,
}

/// Every check of every study, before anything is computed (so a bad campaign key does not
/// surface after a long design); `path` names the file in errors.
fn check_studies(p: &ScenarioParts, path: Option<&Path>) -> Result<CheckedParts, FtcError> {
    let at = |e| named(path, e);
    let study = p
        .study
        .as_ref()
        .map(study::check_study)
        .transpose()
        .map_err(at)?;
    let simulation = p
        .simulation
        .clone()
        .map(simulation::check_scenario)
        .transpose()
        .map_err(at)?;
    let campaign = p
        .campaign
        .clone()
        .map(|c| campaign::check_campaign(&c).map(|f| (c, f)))
        .transpose()
        .map_err(at)?;
    let names = bank_names(
        simulation.as_ref().map(|s| &s.scenario),
        campaign.as_ref().map(|(_, f)| f),
    );
    let analysis_work =
        analyze::check_analyses(&p.analyses, &p.base_dir, names.as_deref()).map_err(at)?;
    let recoverability = p
        .recoverability
        .as_ref()
        .map(|r| r.check("recoverability"))
        .transpose()
        .map_err(|e| at(e.into()))?;
    Ok(CheckedParts {
        study,
        simulation,
        campaign,
        analysis_work,
        recoverability,
    })
}

impl CheckedParts {
    /// What `ftc check` says about the checked file.
    fn outcome(&self, p: &ScenarioParts) -> CheckOutcome {
        CheckOutcome {
            scenario: p.meta.name.clone(),
            studies: p.studies(),
            // The flight was built, so its spec's work estimate passed already.
            work: self
                .campaign
                .as_ref()
                .and_then(|(c, _)| montecarlo::flight::estimate_work(&c.campaign).ok()),
            analysis_work: self.analysis_work.clone(),
        }
    }
}

/// Everything `ftc run` does before it computes, and nothing after: the flags against the
/// scenario, every check of every study ([`check_studies`], what `ftc check` runs), and the
/// output directory (what [`crate::output::prepare`] and the campaign's resume would refuse),
/// without writing anything. `ftc run` and `ftc run --dry-run` both start here.
fn preflight(
    parts: &ScenarioParts,
    path: &Path,
    out: &Path,
    shard: Option<&str>,
) -> Result<(CheckedParts, Option<montecarlo::campaign::Shard>), FtcError> {
    let shard = shard
        .map(montecarlo::campaign::Shard::parse)
        .transpose()
        .map_err(|e| FtcError::Input(e.to_string()))?;
    if shard.is_some()
        && (parts.campaign.is_none() || parts.study.is_some() || parts.simulation.is_some())
    {
        return Err(FtcError::Input(format!(
            "{}: --shard splits a campaign: it applies to scenarios whose only study is [campaign] (with [[analyses]], which a shard skips)",
            path.display()
        )));
    }
    let checked = check_studies(parts, Some(path))?;
    crate::output::check(out)?;
    if let Some((c, flight)) = &checked.campaign {
        campaign::check_out(c, flight, out, shard)?;
    }
    Ok((checked, shard))
}

/// `ftc run FILE --out DIR --dry-run`: [`preflight`], then what `ftc check` prints.
pub fn dry_run_parsed(
    parts: &ScenarioParts,
    path: &Path,
    out: &Path,
    shard: Option<&str>,
) -> Result<CheckOutcome, FtcError> {
    let (checked, _) = preflight(parts, path, out, shard)?;
    Ok(checked.outcome(parts))
}

/// `ftc run FILE --out DIR --dry-run`.
pub fn dry_run_file(
    path: &Path,
    out: &Path,
    shard: Option<&str>,
) -> Result<CheckOutcome, FtcError> {
    dry_run_parsed(&parse_file(path)?, path, out, shard)
}

/// Checks a parsed scenario with the validation `ftc run` does before it computes.
pub fn check_parsed(p: &ScenarioParts, path: Option<&Path>) -> Result<CheckOutcome, FtcError> {
    Ok(check_studies(p, path)?.outcome(p))
}

/// The gains `[[analyses]]` may name: the simulation's bank, else the campaign's (`None`:
/// the scenario has no bank).
fn bank_names(
    flight: Option<&scenario::SimulationScenario>,
    campaign: Option<&montecarlo::flight::SwitchingFlight>,
) -> Option<Vec<String>> {
    match (flight, campaign) {
        (Some(f), _) => Some(
            f.spec
                .controllers
                .bank
                .iter()
                .map(|g| g.name.clone())
                .collect(),
        ),
        (None, Some(c)) => Some(
            c.bank
                .iter()
                .map(|g| g.name.clone())
                .chain(c.servo.as_ref().map(|_| analyze::SERVO_GAIN.to_string()))
                .collect(),
        ),
        (None, None) => None,
    }
}

/// Parses and checks scenario text (what the fuzz test drives; no file is read unless the
/// scenario names a model file).
pub fn check_text(text: &str, path: Option<&Path>) -> Result<CheckOutcome, FtcError> {
    check_parsed(&parse_text(text, path)?, path)
}

/// What `ftc check` says about a valid file: a scenario, or an allocation file
/// (`ftc allocate`'s, recognized by [`crate::allocate::is_allocation_text`]).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(untagged)]
pub enum FileCheck {
    /// A scenario.
    Scenario(CheckOutcome),
    /// An allocation file, checked by `control_allocation::AllocationSpec::check` as
    /// `ftc allocate` checks it.
    Allocation(crate::allocate::AllocationCheck),
}

impl FileCheck {
    /// The line(s) `ftc check` prints.
    pub fn to_text(&self) -> String {
        match self {
            FileCheck::Scenario(o) => o.to_text(),
            FileCheck::Allocation(o) => o.to_text(),
        }
    }
}

/// `ftc check FILE`.
pub fn check_file(path: &Path) -> Result<FileCheck, FtcError> {
    let text = scenario::read_text(path)?;
    if crate::allocate::is_allocation_text(&text) {
        let checked = crate::allocate::check_text(&text, path)?;
        return Ok(FileCheck::Allocation(crate::allocate::AllocationCheck::of(
            &checked,
        )));
    }
    check_parsed(&parse_text(&text, Some(path))?, Some(path)).map(FileCheck::Scenario)
}

/// Checks and runs a parsed scenario into `out` (`shard`: campaigns only), the path of
/// `ftc run` and `ftc reproduce`; `path` names the file in errors. Writes `summary.json`
/// and `index.html`.
pub fn run_parsed(
    parts: ScenarioParts,
    path: &Path,
    out: &Path,
    shard: Option<&str>,
) -> Result<ScenarioSummary, FtcError> {
    run_parsed_with(parts, path, out, shard, &campaign::RunControl::default())
}

/// [`run_parsed`] with a campaign's progress and stop in `control` (the Python module runs a
/// scenario in a thread of its own and stops it on Ctrl-C).
pub fn run_parsed_with(
    parts: ScenarioParts,
    path: &Path,
    out: &Path,
    shard: Option<&str>,
    control: &campaign::RunControl,
) -> Result<ScenarioSummary, FtcError> {
    let mut studies = parts.studies();
    let (checked, shard) = preflight(&parts, path, out, shard)?;
    crate::output::prepare(out)?;
    let mut bank: Option<analyze::GainSet> = None;
    let mut files = vec![];
    let (identification, designs) = match checked.study {
        Some(checked) => {
            let o = study::run_study(&checked, out).map_err(|e| simulation::in_file(path, e))?;
            files.extend(o.files.iter().cloned());
            (o.identification, o.designs)
        }
        None => (None, vec![]),
    };
    let simulation = match checked.simulation {
        Some(checked) => {
            let (o, gains) = simulation::run_checked(checked, path, out)?;
            files.extend(o.files.iter().cloned());
            bank = Some(gains);
            Some(o)
        }
        None => None,
    };
    let campaign = match checked.campaign {
        Some((c, flight)) => {
            let o = campaign::run_checked(c, &flight, out, shard, control)?;
            files.extend(o.files.iter().cloned());
            if bank.is_none() {
                let model = ftc_core::LinearModel::from_toml_str(flight.design_model().toml())?;
                let mut set = analyze::gain_set(&model, &flight.bank);
                if let Some(servo) = &flight.servo {
                    set.gains.push(analyze::servo_gain(&model, servo)?);
                }
                bank = Some(set);
            }
            Some(o)
        }
        None => None,
    };
    // A shard runs its share of the trials only; the analyses belong to the whole run.
    let analyses = if shard.is_some() {
        studies.retain(|s| *s != Study::Analyses);
        vec![]
    } else {
        analyze::run_analyses(&parts.analyses, &parts.base_dir, bank.as_ref())
            .map_err(|e| simulation::in_file(path, e))?
    };
    let recoverability = match (&checked.recoverability, shard) {
        // A shard flies its share of a campaign; the recoverability study is the whole run's.
        (Some(r), None) => {
            let report = r
                .run(&b747_dynamics::Aircraft::b747())
                .map_err(|e| simulation::in_file(path, e.into()))?;
            files.extend(ftc_report::recoverability::sweep_figure(
                out,
                &report,
                &parts.meta.title,
            )?);
            Some(report)
        }
        _ => {
            studies.retain(|s| *s != Study::Recoverability);
            None
        }
    };
    let summary = ScenarioSummary {
        identification,
        designs,
        simulation,
        campaign,
        analyses,
        recoverability,
        ..ScenarioSummary::empty(parts.meta, studies, files)
    };
    summary.write(out)?;
    Ok(summary)
}

/// `ftc run FILE --out DIR [--shard i/n] [--fresh]`: with `fresh`, what an earlier run wrote
/// into `out` is removed first (after the file is checked), records without a plan included.
pub fn run_file(
    path: &Path,
    out: &Path,
    shard: Option<&str>,
    fresh: bool,
) -> Result<ScenarioSummary, FtcError> {
    let parts = parse_scenario_to_run(path)?;
    if fresh {
        check_parsed(&parts, Some(path))?;
        crate::output::start_afresh(out)?;
    }
    run_parsed(parts, path, out, shard)
}

/// [`run_file`] with a campaign's progress and stop in `control`.
pub fn run_file_with(
    path: &Path,
    out: &Path,
    shard: Option<&str>,
    control: &campaign::RunControl,
) -> Result<ScenarioSummary, FtcError> {
    run_parsed_with(parse_scenario_to_run(path)?, path, out, shard, control)
}

/// The scenario of `path` for `ftc run`, which refuses an allocation file (`ftc allocate`
/// computes those).
fn parse_scenario_to_run(path: &Path) -> Result<ScenarioParts, FtcError> {
    let text = scenario::read_text(path)?;
    if crate::allocate::is_allocation_text(&text) {
        return Err(FtcError::Input(format!(
            "{}: an allocation file (a top-level v, no [scenario]): `ftc allocate` computes it, `ftc run` runs scenarios",
            path.display()
        )));
    }
    parse_text(&text, Some(path))
}

/// `ftc merge FILE --out DIR SHARD_DIR...`: the shards of a campaign into one directory,
/// with the same `summary.json` and `index.html` as an unsharded `ftc run`.
pub fn merge_file(
    path: &Path,
    out: &Path,
    shards: &[std::path::PathBuf],
) -> Result<ScenarioSummary, FtcError> {
    let parsed = parse_file(path)?;
    crate::output::prepare(out)?;
    let o = campaign::merge(path, out, shards)?;
    let files = o.files.clone();
    let summary = ScenarioSummary {
        campaign: Some(o),
        ..ScenarioSummary::empty(parsed.meta, vec![Study::Campaign], files)
    };
    summary.write(out)?;
    Ok(summary)
}
