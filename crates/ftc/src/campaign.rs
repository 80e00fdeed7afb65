//! The campaign study of a scenario (a `[campaign]` section), `--shard`, and `ftc merge`:
//! reads the file, hands the experiment to `montecarlo`, writes `summary.json`,
//! `trials.jsonl`, the robustness-profile heat map and the single-flight figures.

use crate::scenario::{FlightSpecEntry, Meta, ReportSpec};
use crate::FtcError;
use ftc_report::campaign::{render_flights, render_profile, FlightTrace};
use montecarlo::campaign::{merge_shards, run_campaign, trial_rng, CampaignSummary, Cell, Shard};
use montecarlo::flight::{SwitchingCampaignSpec, SwitchingFlight};
use serde::Serialize;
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
    pub flights: Vec<FlightSpecEntry>,
}

/// What `ftc run` reports for a campaign.
#[derive(Debug, Serialize)]
pub struct CampaignOutput {
    pub scenario: String,
    pub thesis: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub summary: Option<CampaignSummary>,
    pub flights: Vec<FlightOutput>,
    pub files: Vec<String>,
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
        if let Some(cells) = self.summary.as_ref().and_then(|sum| sum.fdi.as_ref()) {
            s.push_str("observer FDI: fault  controller        n  false alarms  detected  missed  delay median [min, max] s  isolated as\n");
            for c in cells {
                let delay = c.detection_delay.map_or("-".to_string(), |d| {
                    format!("{:.2} [{:.2}, {:.2}]", d.median, d.min, d.max)
                });
                let isolated: Vec<String> =
                    c.isolated.iter().map(|(k, v)| format!("{k} {v}")).collect();
                s.push_str(&format!(
                    "{:>5.0}%  {:<16} {:>3}  {:>12}  {:>8}  {:>6}  {:<26} {}\n",
                    c.fault * 100.0,
                    c.controller,
                    c.flights,
                    c.false_alarms,
                    c.detected,
                    c.missed,
                    delay,
                    isolated.join(", ")
                ));
            }
            s.push_str("(a name a+b is a group the residuals cannot tell apart: their B0 columns are nearly parallel)\n");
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
        .map_err(|e| crate::run::in_file(path, e))?;
    let Some(scenario) = parts.campaign else {
        return Err(FtcError::Input(format!(
            "{}: no [campaign] section: merge combines the shards of a campaign",
            path.display()
        )));
    };
    let flight = check_campaign(&scenario).map_err(|e| crate::run::in_file(path, e))?;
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
    if scenario.report.run_campaign {
        let plan = flight.plan(&scenario.scenario.name);
        let total = plan.total_trials();
        let bar = progress_bar(total);
        let progress = |done: u64, _total: u64| {
            if let Some(b) = &bar {
                b.set_position(done);
            }
        };
        let s = run_campaign(
            &plan,
            shard.unwrap_or(Shard::ALL),
            out,
            scenario.report.confidence,
            |_, cell, rng| flight.trial(cell, rng),
            &progress,
        )
        .map_err(|e| FtcError::Input(e.to_string()))?;
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        files.extend(["plan.json", "trials.jsonl", "campaign.json"].map(String::from));
        if shard.is_none_or(|s| s.count == 1) {
            files.extend(render_profile(&s, &scenario.scenario.title, out)?);
        }
        summary = Some(s);
    }
    let mut flights = vec![];
    let mut traces = vec![];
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
