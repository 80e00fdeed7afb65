//! The campaign study of a scenario (a `[campaign]` section), `--shard`, and `ftc merge`:
//! reads the file, hands the experiment to `montecarlo`, writes `summary.json`,
//! `trials.jsonl`, the robustness-profile heat map and the single-flight figures.

use crate::scenario::Meta;
use montecarlo::study::{RecordedFlight, ReportSpec};
use crate::FtcError;
use ftc_report::campaign::{render_flights, render_profile, FlightTrace};
use montecarlo::campaign::{merge_shards, run_campaign, trial_rng, CampaignSummary, Cell, Shard};
use montecarlo::flight::{SwitchingCampaignSpec, SwitchingFlight};
use montecarlo::search::{search_campaign, Replay};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// The campaign part of a scenario: `[campaign]`, `[report]` and `[[flights]]`
/// (split off by [`crate::scenario::Scenario::into_parts`]).
#[derive(Debug, Clone)]
pub struct CampaignScenario {
    pub scenario: Meta,
    pub campaign: SwitchingCampaignSpec,
    pub report: ReportSpec,
    /// Single flights to record and plot (Figures 5.5 and 5.6).
    pub flights: Vec<RecordedFlight>,
}

/// What `ftc run` reports for a campaign.
#[derive(Debug, Serialize)]
pub struct CampaignOutput {
    pub scenario: String,
    pub thesis: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub summary: Option<CampaignSummary>,
    pub flights: Vec<FlightOutput>,
    /// `[campaign] search`: the worst case found.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub search: Option<SearchOutput>,
    /// `[campaign] replay`: the replayed flight's margin.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub margin: Option<f64>,
    pub files: Vec<String>,
}

/// What a worst-case search reports.
#[derive(Debug, Serialize)]
pub struct SearchOutput {
    pub method: String,
    pub budget: u64,
    pub seed: u64,
    /// Flights the search flew.
    pub flights: u64,
    pub generations: usize,
    pub fault: f64,
    pub controller: String,
    /// The trial whose random stream every candidate flew on.
    pub stream: u64,
    /// The searched cell's lowest margin in the Monte Carlo sample.
    pub monte_carlo_worst_margin: f64,
    pub worst: WorstCase,
    /// After each generation: [flights so far, lowest margin so far].
    pub progress: Vec<[f64; 2]>,
    pub seconds: f64,
}

/// The worst case a search found.
#[derive(Debug, Serialize)]
pub struct WorstCase {
    pub margin: f64,
    pub margin_term: String,
    pub indicator: u8,
    /// Every drawn value of the flight (the searched ones and the stream's).
    pub parameters: BTreeMap<String, f64>,
    /// The standalone scenario that flies it again, relative to the output directory.
    pub scenario: String,
}

/// The file a search writes its worst case to.
pub const WORST_CASE_FILE: &str = "worst_case.toml";

/// The replay scenario of a worst case: this scenario's `[campaign]` with `replay` set and
/// no search.
fn worst_case_scenario(
    scenario: &CampaignScenario,
    replay: &Replay,
    margin: f64,
) -> Result<String, FtcError> {
    let bad = |e: &dyn std::fmt::Display| {
        FtcError::Input(format!("the worst case does not serialize: {e}"))
    };
    let mut campaign = scenario.campaign.clone();
    campaign.search = None;
    campaign.replay = Some(replay.clone());
    let mut meta = toml::Table::new();
    meta.insert(
        "name".into(),
        format!("{}_worst_case", scenario.scenario.name).into(),
    );
    meta.insert(
        "title".into(),
        format!("Worst case found in {}", scenario.scenario.name).into(),
    );
    meta.insert(
        "description".into(),
        format!(
            "The lowest-margin flight a worst-case search found (margin {margin:e}); ftc run flies it again."
        )
        .into(),
    );
    let mut report = toml::Table::new();
    report.insert("confidence".into(), scenario.report.confidence.into());
    let mut doc = toml::Table::new();
    doc.insert("scenario".into(), meta.into());
    doc.insert(
        "campaign".into(),
        toml::Value::try_from(&campaign).map_err(|e| bad(&e))?,
    );
    doc.insert("report".into(), report.into());
    toml::to_string(&doc).map_err(|e| bad(&e))
}

#[derive(Debug, Serialize)]
pub struct FlightOutput {
    pub label: String,
    pub fault: f64,
    pub controller: String,
    pub indicator: u8,
}

impl CampaignOutput {
    pub fn to_text(&self) -> String {
        let mut s = if self.thesis.is_empty() {
            format!("{}\n", self.scenario)
        } else {
            format!("{} ({})\n", self.scenario, self.thesis)
        };
        if let Some(sum) = &self.summary {
            s.push_str(&format!(
                "{} of {} flights in {:.1} s; per cell N = {}, which at {:.0} % confidence bounds the error of each rate by {:.3} (Chernoff); 5 % would need N = {}\n",
                sum.trials,
                sum.planned_trials,
                sum.seconds,
                sum.profile.first().map_or(0, |c| c.n),
                sum.confidence * 100.0,
                sum.chernoff_accuracy,
                sum.chernoff_trials_for_5_percent
            ));
            s.push_str(
                "fault  controller        n  safe  unsafe  unstable  P(stable & safe) [CI]\n",
            );
            for c in &sum.profile {
                s.push_str(&format!(
                    "{:>5.0}%  {:<16} {:>3}  {:>4}  {:>6}  {:>8}  {:.2} [{:.2}, {:.2}]\n",
                    c.fault * 100.0,
                    c.controller,
                    c.n,
                    c.stable_safe,
                    c.stable_unsafe,
                    c.unstable,
                    c.stable_safe_rate,
                    c.interval.lower,
                    c.interval.upper
                ));
            }
        }
        if let Some(m) = self.margin {
            s.push_str(&format!("replayed flight: margin {m:e}\n"));
        }
        if let Some(r) = &self.search {
            s.push_str(&format!(
                "worst-case search ({}, {} flights) on fault {:.0} %, {}: margin {:e} ({}, indicator {}), Monte Carlo's worst {:e}; replay: {}\n",
                r.method,
                r.flights,
                r.fault * 100.0,
                r.controller,
                r.worst.margin,
                r.worst.margin_term,
                r.worst.indicator,
                r.monte_carlo_worst_margin,
                r.worst.scenario
            ));
        }
        for f in &self.flights {
            s.push_str(&format!(
                "flight {}: fault {:.0} %, controller {}, indicator {}\n",
                f.label,
                f.fault * 100.0,
                f.controller,
                f.indicator
            ));
        }
        s.push_str(&format!("wrote {}\n", self.files.join(", ")));
        s
    }
}

/// Checks the campaign part of a scenario (the one validation of `ftc run` and `ftc check`):
/// `montecarlo` checks the `[campaign]` numbers before it trims the aircraft and designs
/// the bank; then every `[[flights]]` entry is checked against that bank. Flies nothing.
pub fn check_campaign(scenario: &CampaignScenario) -> Result<SwitchingFlight, FtcError> {
    let c = scenario.report.confidence;
    if !(c > 0.0 && c < 1.0) {
        return Err(FtcError::Input(format!(
            "report.confidence = {c}: must be in (0, 1)"
        )));
    }
    if !scenario.report.run_campaign && scenario.flights.is_empty() {
        return Err(FtcError::Input(
            "report.run_campaign = false and no [[flights]]: there is nothing to run".into(),
        ));
    }
    let flight = SwitchingFlight::new(scenario.campaign.clone()).map_err(|e| match e {
        montecarlo::flight::FlightError::Invalid {
            what,
            value,
            reason,
        } => FtcError::Input(format!("campaign.{what} = {value}: {reason}")),
        montecarlo::flight::FlightError::UnknownActuator(_) => {
            FtcError::Input(format!("campaign.actuator: {e}"))
        }
        other => FtcError::Input(format!("campaign: {other}")),
    })?;
    // The judge's settings are checked here, not at the first flight.
    montecarlo::judge::TrialJudge::new(scenario.campaign.judge, scenario.campaign.flight.duration)
        .map_err(|e| FtcError::Input(format!("campaign.judge: {e}")))?;
    let plan = || flight.plan(&scenario.scenario.name);
    if let Some(search) = &scenario.campaign.search {
        search
            .check()
            .map_err(|e| FtcError::Input(format!("campaign: {e}")))?;
        search
            .cell(&plan())
            .map_err(|e| FtcError::Input(format!("campaign: {e}")))?;
        if !scenario.report.run_campaign {
            return Err(FtcError::Input(
                "campaign.search starts from the Monte Carlo sample: report.run_campaign must be true".into(),
            ));
        }
        if scenario.campaign.replay.is_some() {
            return Err(FtcError::Input(
                "campaign: search and replay do not go together (a replay is one flight)".into(),
            ));
        }
    }
    if let Some(replay) = &scenario.campaign.replay {
        replay
            .plan(plan())
            .map_err(|e| FtcError::Input(format!("campaign: {e}")))?;
    }
    for (i, f) in scenario.flights.iter().enumerate() {
        let key = format!("flights[{i}]");
        ftc_core::values::in_range(&format!("{key}.fault"), f.fault, 0.0, 1.0)?;
        if scenario.flights[..i].iter().any(|o| o.label == f.label) {
            return Err(FtcError::Input(format!(
                "{key}.label: `{}` is used twice",
                f.label
            )));
        }
        if !flight.bank.iter().any(|g| g.name == f.controller) {
            return Err(FtcError::Input(format!(
                "{key}.controller: `{}` is not in the bank ({})",
                f.controller,
                flight
                    .bank
                    .iter()
                    .map(|g| g.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
    }
    Ok(flight)
}

fn load(path: &Path) -> Result<(CampaignScenario, SwitchingFlight), FtcError> {
    let parts = crate::scenario::Scenario::from_file(path)?
        .into_parts()
        .map_err(|e| crate::simulation::in_file(path, e))?;
    let Some(scenario) = parts.campaign else {
        return Err(FtcError::Input(format!(
            "{}: no [campaign] section: merge combines the shards of a campaign",
            path.display()
        )));
    };
    let flight = check_campaign(&scenario).map_err(|e| crate::simulation::in_file(path, e))?;
    Ok((scenario, flight))
}

/// Runs a checked campaign ([`check_campaign`] made `flight`) into `out`.
pub fn run_checked(
    scenario: CampaignScenario,
    flight: &SwitchingFlight,
    out: &Path,
    shard: Option<Shard>,
) -> Result<CampaignOutput, FtcError> {
    std::fs::create_dir_all(out)
        .map_err(|e| FtcError::Input(format!("cannot create {}: {e}", out.display())))?;
    let mut files = vec![];
    let mut summary = None;
    let mut search = None;
    let mut margin = None;
    let mut traces = vec![];
    let replay = scenario.campaign.replay.as_ref();
    if scenario.report.run_campaign {
        let mut plan = flight.plan(&scenario.scenario.name);
        if let Some(r) = replay {
            plan = r.plan(plan).map_err(|e| FtcError::Input(e.to_string()))?;
        }
        let total = plan.total_trials();
        let bar = progress_bar(total);
        let progress = |done: u64, _total: u64| {
            if let Some(b) = &bar {
                b.set_position(done);
            }
        };
        let seed = scenario.campaign.seed;
        let s = run_campaign(
            &plan,
            shard.unwrap_or(Shard::ALL),
            out,
            scenario.report.confidence,
            |_, cell, rng| match replay {
                None => flight.trial(cell, rng),
                Some(r) => r.fly(flight, seed, &mut |_| {}).map_err(|e| e.to_string()),
            },
            &progress,
        )
        .map_err(|e| FtcError::Input(e.to_string()))?;
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        files.extend(["plan.json", "trials.jsonl", "campaign.json"].map(String::from));
        let whole = shard.is_none_or(|s| s.count == 1);
        if whole {
            files.extend(render_profile(&s, &scenario.scenario.title, out)?);
        }
        if let Some(r) = replay {
            margin = s.profile.first().and_then(|c| c.worst_margin);
            let mut trace = FlightTrace::new("worst_case");
            r.fly(flight, seed, &mut |x| trace.push(x))
                .map_err(|e| FtcError::Input(format!("replay: {e}")))?;
            traces.push(trace);
        }
        // A shard holds part of the sample: the search belongs to the whole run.
        if let (Some(spec), true) = (&scenario.campaign.search, whole) {
            let started = std::time::Instant::now();
            let worst: Vec<Option<f64>> = s.profile.iter().map(|c| c.worst_margin).collect();
            let found = search_campaign(flight, &plan, &out.join("trials.jsonl"), &worst, spec)
                .map_err(|e| FtcError::Input(format!("campaign.search: {e}")))?;
            let v = &found.result.best_outcome.verdict;
            let text = worst_case_scenario(&scenario, &found.replay, v.margin)?;
            let path = out.join(WORST_CASE_FILE);
            std::fs::write(&path, text)
                .map_err(|e| FtcError::Input(format!("cannot write {}: {e}", path.display())))?;
            files.push(WORST_CASE_FILE.into());
            search = Some(SearchOutput {
                method: spec.method.clone(),
                budget: spec.budget,
                seed: spec.seed,
                flights: found.result.flights,
                generations: found.result.generations,
                fault: found.cell.fault,
                controller: found.cell.controller.clone(),
                stream: found.stream,
                monte_carlo_worst_margin: found.monte_carlo_worst_margin,
                worst: WorstCase {
                    margin: v.margin,
                    margin_term: v.margin_term.clone(),
                    indicator: v.indicator.value(),
                    parameters: found.result.best_outcome.drawn.clone(),
                    scenario: WORST_CASE_FILE.into(),
                },
                progress: found
                    .result
                    .progress
                    .iter()
                    .map(|&(n, m)| [n as f64, m])
                    .collect(),
                seconds: started.elapsed().as_secs_f64(),
            });
        }
        summary = Some(s);
    }
    let mut flights = vec![];
    for f in &scenario.flights {
        let cell = Cell {
            fault: f.fault,
            controller: f.controller.clone(),
        };
        let mut rng = trial_rng(scenario.campaign.seed, f.trial);
        let mut trace = FlightTrace::new(&f.label);
        let outcome = flight
            .fly(&cell, &mut rng, &mut |s| trace.push(s))
            .map_err(|e| FtcError::Input(format!("flight {}: {e}", f.label)))?;
        flights.push(FlightOutput {
            label: f.label.clone(),
            fault: f.fault,
            controller: f.controller.clone(),
            indicator: outcome.verdict.indicator.value(),
        });
        traces.push(trace);
    }
    if !traces.is_empty() {
        files.extend(render_flights(
            &traces,
            &scenario.campaign.judge,
            &scenario.scenario.title,
            &scenario.scenario.name,
            out,
        )?);
    }
    Ok(CampaignOutput {
        scenario: scenario.scenario.name,
        thesis: scenario.scenario.thesis,
        summary,
        flights,
        search,
        margin,
        files,
    })
}

/// `ftc merge FILE --out DIR SHARD_DIR...`.
pub fn merge(path: &Path, out: &Path, shards: &[PathBuf]) -> Result<CampaignOutput, FtcError> {
    let (scenario, flight) = load(path)?;
    let plan = flight.plan(&scenario.scenario.name);
    let s = merge_shards(&plan, shards, out, scenario.report.confidence)
        .map_err(|e| FtcError::Input(e.to_string()))?;
    let mut files: Vec<String> = ["plan.json", "trials.jsonl", "campaign.json"]
        .map(String::from)
        .to_vec();
    files.extend(render_profile(&s, &scenario.scenario.title, out)?);
    Ok(CampaignOutput {
        scenario: scenario.scenario.name,
        thesis: scenario.scenario.thesis,
        summary: Some(s),
        flights: vec![],
        search: None,
        margin: None,
        files,
    })
}

/// A progress bar on a terminal; nothing when stderr is piped (CI logs, scripts).
fn progress_bar(total: u64) -> Option<indicatif::ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} flights, {per_sec}, eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    Some(bar)
}
