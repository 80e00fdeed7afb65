//! The campaign study of a scenario: `[campaign]` (the experiment, [`SwitchingCampaignSpec`])
//! with `[report]` and `[[flights]]`. [`CampaignStudy::check`] checks the three sections and
//! builds the [`SwitchingFlight`] (trim and bank) that every trial flies; the caller runs it
//! with [`crate::campaign::run_campaign`] and records the flights.

use crate::campaign::CampaignSummary;
use crate::flight::{FlightError, SwitchingCampaignSpec, SwitchingFlight};
use crate::rare_event::{CellEstimate, RareEventSpec};
use crate::search::{CampaignSearch, CampaignSearchError, SearchError, SearchSpec};
use ftc_core::values::in_range;
use ftc_core::ValueError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use thiserror::Error;

/// `[report]` of a campaign.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportSpec {
    /// Run the whole campaign (false: only the `[[flights]]`).
    pub run_campaign: bool,
    /// Confidence of the Clopper-Pearson intervals.
    pub confidence: f64,
}

impl Default for ReportSpec {
    fn default() -> Self {
        Self {
            run_campaign: true,
            confidence: 0.95,
        }
    }
}

/// `[[flights]]`: one recorded campaign flight: a cell and the trial index whose random
/// stream it uses.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordedFlight {
    /// Name of the flight, unique among the `[[flights]]`: its trace and figures carry it.
    pub label: String,
    /// The cell's fault level (loss of effectiveness, in [0, 1]).
    pub fault: f64,
    /// The gain of the bank that flies it, by name.
    pub controller: String,
    /// The trial index `i` (0-based, default 0): the flight draws from the stream
    /// [`trial_rng`](crate::campaign::trial_rng)`(campaign.seed, i)` of the campaign's trial `i`.
    #[serde(default)]
    pub trial: u64,
}

/// A campaign's sections.
#[derive(Debug, Clone)]
pub struct CampaignStudy {
    /// `[campaign]`: the aircraft, faults, bank, FDI, judge and the cells x trials plan.
    pub campaign: SwitchingCampaignSpec,
    /// `[report]`: whether to run the whole campaign, and the interval confidence.
    pub report: ReportSpec,
    /// Single flights to record and plot (Figures 5.5 and 5.6).
    pub flights: Vec<RecordedFlight>,
}

/// Why a campaign study was refused; the message starts with the key path.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum StudyError {
    /// A key that does not fit.
    #[error("{message}")]
    Invalid {
        /// The key path (`report.confidence`, `flights[2].controller`, ...).
        key: String,
        /// The whole message, starting with the key path.
        message: String,
    },
    /// A number out of its range.
    #[error(transparent)]
    Value(#[from] ValueError),
    /// `[campaign]` could not be turned into a flight (a value, the trim, the bank).
    #[error("{key}{source}")]
    Campaign {
        /// The prefix of the message: `campaign.` before a key that the flight error
        /// names, else `campaign: ` or `campaign.actuator: `.
        key: String,
        /// Why [`SwitchingFlight::new`] refused `[campaign]`.
        #[source]
        source: Box<FlightError>,
    },
}

fn invalid(key: String, message: String) -> StudyError {
    StudyError::Invalid { key, message }
}

impl CampaignStudy {
    /// Checks `[report]` and `[campaign]` (its judge, search and replay too), trims the
    /// aircraft and designs the bank, then checks every `[[flights]]` entry against that
    /// bank; `name` is the scenario's (the plan's name). Flies nothing.
    pub fn check(&self, name: &str) -> Result<SwitchingFlight, StudyError> {
        let c = self.report.confidence;
        if !(c > 0.0 && c < 1.0) {
            return Err(invalid(
                "report.confidence".into(),
                format!("report.confidence = {c}: must be in (0, 1)"),
            ));
        }
        if !self.report.run_campaign && self.flights.is_empty() {
            return Err(invalid(
                "report.run_campaign".into(),
                "report.run_campaign = false and no [[flights]]: there is nothing to run".into(),
            ));
        }
        let flight = SwitchingFlight::new(self.campaign.clone()).map_err(|e| {
            let key = match &e {
                FlightError::Invalid { .. } => "campaign.",
                FlightError::UnknownActuator(_) => "campaign.actuator: ",
                FlightError::Judge(_) => "campaign.judge: ",
                // These name their key below `campaign.` themselves.
                FlightError::KeyPath { .. }
                | FlightError::AxisValue { .. }
                | FlightError::AxisCheck { .. } => "",
                _ => "campaign: ",
            };
            StudyError::Campaign {
                key: key.into(),
                source: Box::new(e),
            }
        })?;
        // The judge's settings are checked here, not at the first flight.
        crate::judge::TrialJudge::new(self.campaign.judge, self.campaign.flight.duration)
            .map_err(|e| invalid("campaign.judge".into(), format!("campaign.judge: {e}")))?;
        let in_campaign =
            |e: &dyn std::fmt::Display| invalid("campaign".into(), format!("campaign: {e}"));
        let plan = || flight.plan(name);
        if let Some(search) = &self.campaign.search {
            search.check().map_err(|e| in_campaign(&e))?;
            if search.recoverable_only
                && self.campaign.plant != crate::flight::PlantKind::NonlinearB747
            {
                return Err(invalid(
                    "campaign.search.recoverable_only".into(),
                    format!(
                        "campaign.search.recoverable_only = true needs plant = \"nonlinear_b747\" (plant = {}: its flights say nothing of recoverability)",
                        serde_json::to_string(&self.campaign.plant).unwrap_or_default()
                    ),
                ));
            }
            search.cell(&plan()).map_err(|e| in_campaign(&e))?;
            if !self.report.run_campaign {
                return Err(invalid("campaign.search".into(),
                    "campaign.search starts from the Monte Carlo sample: report.run_campaign must be true".into(),
                ));
            }
            if self.campaign.replay.is_some() {
                return Err(invalid(
                    "campaign.search".into(),
                    "campaign: search and replay do not go together (a replay is one flight)"
                        .into(),
                ));
            }
        }
        if let Some(rare) = &self.campaign.rare_event {
            let key = |e: &dyn std::fmt::Display| {
                invalid(
                    "campaign.rare_event".into(),
                    format!("campaign.rare_event.{e}"),
                )
            };
            rare.settings(0, self.report.confidence)
                .map_err(|e| match e {
                    CampaignSearchError::Search(SearchError::Invalid {
                        what,
                        value,
                        reason,
                    }) => key(&format!("{what} = {value}: {reason}")),
                    e => in_campaign(&e),
                })?;
            rare.cell(&plan()).map_err(|e| in_campaign(&e))?;
            if !self.report.run_campaign {
                return Err(invalid("campaign.rare_event".into(),
                    "campaign.rare_event is checked against the Monte Carlo sample: report.run_campaign must be true".into(),
                ));
            }
            if self.campaign.replay.is_some() {
                return Err(invalid(
                    "campaign.rare_event".into(),
                    "campaign: rare_event and replay do not go together (a replay is one flight)"
                        .into(),
                ));
            }
        }
        if let Some(replay) = &self.campaign.replay {
            replay.plan(plan()).map_err(|e| in_campaign(&e))?;
        }
        for (i, f) in self.flights.iter().enumerate() {
            let key = format!("flights[{i}]");
            in_range(&format!("{key}.fault"), f.fault, 0.0, 1.0)?;
            if self.flights[..i].iter().any(|o| o.label == f.label) {
                return Err(invalid(
                    format!("{key}.label"),
                    format!("{key}.label: `{}` is used twice", f.label),
                ));
            }
            let names = flight.controller_names();
            if !names.contains(&f.controller) {
                return Err(invalid(
                    format!("{key}.controller"),
                    format!(
                        "{key}.controller: `{}` is not in the bank ({})",
                        f.controller,
                        names.join(", ")
                    ),
                ));
            }
        }
        Ok(flight)
    }
}

/// What a campaign study reports (`summary.json`'s `campaign`).
#[derive(Debug, Serialize)]
pub struct CampaignReport {
    /// The scenario's name.
    pub scenario: String,
    /// The scenario's thesis reference (`Figure 5.5`), or empty.
    pub thesis: String,
    /// The Monte Carlo campaign's counts, intervals and FDI statistics per cell (`None`
    /// when `report.run_campaign` is false).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub summary: Option<CampaignSummary>,
    /// The `[[flights]]`, in their order.
    pub flights: Vec<FlightReport>,
    /// `[campaign] search`: the worst case found.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub search: Option<SearchReport>,
    /// `[campaign] rare_event`: the importance-sampling estimates.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rare_event: Option<RareEventReport>,
    /// `[campaign] replay`: the replayed flight's margin.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub margin: Option<f64>,
    /// The linearized closed loop of the flown aircraft with each gain of the bank at trim
    /// ([`crate::spectrum`]), in bank order.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub bank: Vec<crate::spectrum::GainSpectrum>,
    /// `[campaign.observer] calibrate`: the thresholds set from fault-free flights.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub observer_calibration: Option<crate::flight::ObserverCalibration>,
    /// The servo loop's cells' thresholds, set from fault-free flights of the servo loop.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub servo_observer_calibration: Option<crate::flight::ObserverCalibration>,
    /// `[campaign.observer] sensor_isolation`: the residual bank's design figures.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub observer_design: Option<fdi_observer::IsolationReport>,
    /// The servo designs on the damaged aircraft the oracle and estimated variants switch
    /// to ([`crate::allocated::DamagedServo`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub damaged_servo: Vec<crate::allocated::DamagedServoReport>,
    /// The files written, relative to the output directory.
    pub files: Vec<String>,
}

/// A recorded flight's verdict.
#[derive(Debug, Serialize)]
pub struct FlightReport {
    /// [`RecordedFlight::label`].
    pub label: String,
    /// The fault level flown (loss of effectiveness, in [0, 1]).
    pub fault: f64,
    /// The gain of the bank it was flown with, by name.
    pub controller: String,
    /// The indicator of Table 5.2: 1 stable and safe, 2 stable and unsafe, 3 unstable.
    pub indicator: u8,
}

/// What a worst-case search reports.
#[derive(Debug, Serialize)]
pub struct SearchReport {
    /// The search method (`cem`, the cross-entropy method).
    pub method: String,
    /// Flights the search was allowed.
    pub budget: u64,
    /// The search's seed (keys the candidates' draws, not the trial stream).
    pub seed: u64,
    /// Flights the search flew.
    pub flights: u64,
    /// Generations of candidates flown.
    pub generations: usize,
    /// The searched cell's fault level (loss of effectiveness, in [0, 1]).
    pub fault: f64,
    /// The searched cell's gain, by name.
    pub controller: String,
    /// The trial whose random stream every candidate flew on.
    pub stream: u64,
    /// The searched cell's lowest margin in the Monte Carlo sample.
    pub monte_carlo_worst_margin: f64,
    /// The flight with the lowest margin.
    pub worst: WorstCase,
    /// After each generation: [flights so far, lowest margin so far].
    pub progress: Vec<[f64; 2]>,
    /// Candidates whose settled verdict fails (negative margin), the ones left out aside.
    pub confirmed_failures: u64,
    /// `recoverable_only`: candidates left out because their failed aircraft has no trim.
    #[serde(skip_serializing_if = "is_zero")]
    pub left_out_unrecoverable: u64,
    /// Candidates that fail at the nominal end (the thesis's reading) but not once their
    /// verdict settled, with the flight length that took.
    pub vanished_failures: Vec<crate::search::VanishedFailure>,
    /// Wall-clock seconds of the search.
    pub seconds: f64,
}

/// The worst case a search found.
#[derive(Debug, Serialize)]
pub struct WorstCase {
    /// Its robustness margin ([`crate::judge::TrialVerdict::margin`]): negative exactly
    /// when the flight is unsafe or unstable.
    pub margin: f64,
    /// The term of the margin that is smallest (`bank`, `min_pitch`, `growth`, ...).
    pub margin_term: String,
    /// Its indicator of Table 5.2 (1 stable and safe, 2 stable and unsafe, 3 unstable).
    pub indicator: u8,
    /// Every drawn value of the flight (the searched ones and the stream's).
    pub parameters: BTreeMap<String, f64>,
    /// The standalone scenario that flies it again, relative to the output directory.
    pub scenario: String,
}

impl SearchReport {
    /// The report of search `spec`, which found `found` in `seconds`; `scenario` is the
    /// file its replay was written to.
    pub fn new(spec: &SearchSpec, found: &CampaignSearch, scenario: &str, seconds: f64) -> Self {
        let v = &found.result.best_outcome.verdict;
        SearchReport {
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
                scenario: scenario.to_owned(),
            },
            progress: found
                .result
                .progress
                .iter()
                .map(|&(n, m)| [n as f64, m])
                .collect(),
            confirmed_failures: found
                .result
                .margins
                .iter()
                .enumerate()
                .filter(|(i, m)| **m < 0.0 && !found.result.excluded.contains(&(*i as u64)))
                .count() as u64,
            left_out_unrecoverable: found.result.excluded.len() as u64,
            vanished_failures: found.result.vanished.clone(),
            seconds,
        }
    }
}

/// What the rare-event estimates report.
#[derive(Debug, Serialize)]
pub struct RareEventReport {
    /// `cem_is`.
    pub method: String,
    /// Flights per estimated cell.
    pub budget: u64,
    /// The spec's seed (cell `i` uses `seed + i`).
    pub seed: u64,
    /// Flights of every estimate together.
    pub flights: u64,
    /// The estimated cells, in profile order (none when every cell has a failure and the
    /// spec names none).
    pub cells: Vec<CellEstimate>,
    /// Wall-clock seconds of all the estimates.
    pub seconds: f64,
}

impl RareEventReport {
    /// The report of `spec`'s estimates `cells`, made in `seconds`.
    pub fn new(spec: &RareEventSpec, cells: Vec<CellEstimate>, seconds: f64) -> Self {
        Self {
            method: spec.method.clone(),
            budget: spec.budget,
            seed: spec.seed,
            flights: cells.iter().map(|c| c.estimate.flights).sum(),
            cells,
            seconds,
        }
    }

    /// Estimates `spec`'s cells of the finished campaign `plan` (its `summary`) with
    /// [`crate::rare_event::estimate_campaign`], timed.
    pub fn estimate(
        flight: &SwitchingFlight,
        plan: &crate::campaign::CampaignPlan,
        summary: &CampaignSummary,
        spec: &RareEventSpec,
    ) -> Result<Self, CampaignSearchError> {
        let started = std::time::Instant::now();
        let cells = crate::rare_event::estimate_campaign(flight, plan, summary, spec)?;
        Ok(Self::new(spec, cells, started.elapsed().as_secs_f64()))
    }

    /// One line per cell: the estimate, its interval and status, beside Monte Carlo's.
    pub fn lines(&self) -> Vec<String> {
        if self.cells.is_empty() {
            return vec![
                "rare-event estimate: no cell without a Monte Carlo failure, none estimated".into(),
            ];
        }
        self.cells
            .iter()
            .map(|c| {
                let e = &c.estimate;
                format!(
                    "rare-event estimate ({}, {} flights) fault {:.0} %, {}: P(fail) = {:.3e} [{:.3e}, {:.3e}] at {:.0} % ({}, {} failures in the final {}); Monte Carlo {} of {} [{:.3e}, {:.3e}]{}",
                    self.method,
                    e.flights,
                    c.fault * 100.0,
                    c.controller,
                    e.probability,
                    e.interval[0],
                    e.interval[1],
                    e.confidence * 100.0,
                    status_text(e.status),
                    e.failures,
                    e.final_flights,
                    c.monte_carlo_failures,
                    c.monte_carlo_flights,
                    c.monte_carlo_interval[0],
                    c.monte_carlo_interval[1],
                    match c.agrees_with_monte_carlo {
                        Some(true) => "",
                        Some(false) => "; the intervals do not overlap",
                        None => "; not compared with Monte Carlo (a degenerate estimate)",
                    }
                )
            })
            .collect()
    }
}

/// The per-kind-and-level FDI table of the text report.
fn fdi_kind_table(kinds: &[crate::campaign::KindFdi]) -> String {
    let mut s = String::from(
        "observer FDI per fault kind and level: flights  false alarms [CI]   detected [CI]         isolated right [CI] (in a group)  delay median [q1, q3] p90 max s  switched\n",
    );
    let rate = |k: u64, r: Option<f64>, i: Option<crate::stats::Interval>| match (r, i) {
        (Some(r), Some(i)) => format!("{k} {r:.3} [{:.3}, {:.3}]", i.lower, i.upper),
        _ => "-".into(),
    };
    for l in kinds {
        let delay = l.detection_delay.map_or("-".to_string(), |d| {
            format!(
                "{:.2} [{:.2}, {:.2}] {:.2} {:.2}",
                d.median, d.q1, d.q3, d.p90, d.max
            )
        });
        let isolated = if l.isolation_rate.is_some() {
            format!(
                "{} ({})",
                rate(l.isolated_correctly, l.isolation_rate, l.isolation_interval),
                l.isolated_in_group
            )
        } else {
            "-".into()
        };
        s.push_str(&format!(
            "  {} at {}{}: {:>5}  {:>3} {:.3} [{:.3}, {:.3}]  {:<21} {:<31} {:<30} {}\n",
            l.kind,
            level_text(l.level),
            axes_suffix(&l.axes),
            l.flights,
            l.false_alarms,
            l.false_alarm_rate,
            l.false_alarm_interval.lower,
            l.false_alarm_interval.upper,
            rate(l.detected, l.detection_rate, l.detection_interval),
            isolated,
            delay,
            l.switched
        ));
        // Active diagnosis: what the probes cost, on the line below the kind they probed.
        if let Some(p) = &l.probes {
            s.push_str(&format!("    {} probes in {} flights", p.probes, p.probed));
            if let (Some(w), Some(wo), Some(lm), Some(lx)) = (
                p.margin_median,
                p.margin_median_without,
                p.margin_loss_median,
                p.margin_loss_max,
            ) {
                s.push_str(&format!(
                    "; {} compared: margin median {w:.4} with them, {wo:.4} without on the same draws, loss median {lm:.4}, max {lx:.4}; negative margin in {} with, {} without",
                    p.compared, p.negative_margin[0], p.negative_margin[1]
                ));
            }
            s.push('\n');
        }
    }
    s
}

/// A cell's fault level as a percentage, to the precision it has.
fn level_text(level: f64) -> String {
    let pct = level * 100.0;
    if (pct - pct.round()).abs() < 1e-9 {
        format!("{pct:.0} %")
    } else {
        format!("{pct} %")
    }
}

/// The per-kind-and-level FDI numbers, one line each.
fn fdi_kind_lines(kinds: &[crate::campaign::KindFdi]) -> Vec<String> {
    kinds
        .iter()
        .map(|l| {
            let conf = l.false_alarm_interval.confidence * 100.0;
            let mut line = format!(
                "FDI, {} at {}{}: {} flights, false alarms {} ({:.3}, {conf:.0} % CI [{:.3}, {:.3}])",
                l.kind,
                level_text(l.level),
                axes_suffix(&l.axes),
                l.flights,
                l.false_alarms,
                l.false_alarm_rate,
                l.false_alarm_interval.lower,
                l.false_alarm_interval.upper
            );
            if let (Some(r), Some(i)) = (l.detection_rate, l.detection_interval) {
                line.push_str(&format!(
                    ", detected {} ({r:.3} [{:.3}, {:.3}]), missed {}",
                    l.detected, i.lower, i.upper, l.missed
                ));
            }
            if let (Some(r), Some(i)) = (l.isolation_rate, l.isolation_interval) {
                line.push_str(&format!(
                    ", isolated right {} ({r:.3} [{:.3}, {:.3}]; {} in a group)",
                    l.isolated_correctly, i.lower, i.upper, l.isolated_in_group
                ));
            }
            if let Some(d) = l.detection_delay {
                line.push_str(&format!(
                    ", delay median {:.2} s [{:.2}, {:.2}]",
                    d.median, d.min, d.max
                ));
            }
            if l.switched > 0 {
                line.push_str(&format!(", {} flights switched gains", l.switched));
            }
            if l.group_switches > 0 {
                line.push_str(&format!(", {} switches to a group's gain", l.group_switches));
            }
            if let Some(p) = &l.probes {
                line.push_str(&format!(", {} probes in {} flights", p.probes, p.probed));
                if let (Some(w), Some(wo), Some(lm), Some(lx)) = (
                    p.margin_median,
                    p.margin_median_without,
                    p.margin_loss_median,
                    p.margin_loss_max,
                ) {
                    line.push_str(&format!(
                        "; margin median {w:.4} with them, {wo:.4} without on the same draws (loss median {lm:.4}, max {lx:.4}; negative {} with, {} without)",
                        p.negative_margin[0], p.negative_margin[1]
                    ));
                }
            }
            line
        })
        .collect()
}

fn status_text(s: crate::rare_event::RareEventStatus) -> &'static str {
    use crate::rare_event::RareEventStatus as S;
    match s {
        S::Reached => "reached",
        S::LevelsExhausted => "levels exhausted: the proposal did not reach the failures",
        S::NoFailure => "no failure in the final sample: a bound",
        S::Degenerate => {
            "degenerate: every final flight failed or the weights collapsed; a bound, not an estimate"
        }
    }
}

impl SearchReport {
    /// The search's key numbers in one line.
    pub fn line(&self) -> String {
        format!(
            "worst-case search ({}, {} flights) on fault {:.0} %, {}: margin {:e} ({}, indicator {}), Monte Carlo's worst {:e}; {} confirmed failures, {} failures at the nominal end that vanished on the longer flight{}{}; replay: {}",
            self.method,
            self.flights,
            self.fault * 100.0,
            self.controller,
            self.worst.margin,
            self.worst.margin_term,
            self.worst.indicator,
            self.monte_carlo_worst_margin,
            self.confirmed_failures,
            self.vanished_failures.len(),
            match self
                .vanished_failures
                .iter()
                .map(|v| v.length)
                .fold(None, |m: Option<f64>, l| Some(m.map_or(l, |m| m.max(l))))
            {
                Some(l) => format!(" (settled within {l:.0} s)"),
                None => String::new(),
            },
            if self.left_out_unrecoverable > 0 {
                format!(
                    ", {} unrecoverable flights left out",
                    self.left_out_unrecoverable
                )
            } else {
                String::new()
            },
            self.worst.scenario
        )
    }
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// `  (switching_delay = 2)` after a row of a cell with other grid axes, else nothing.
/// The most cells whose recoverability [`CampaignReport::lines`] lists one by one (a page
/// of key numbers, not a table); a larger profile gets the campaign's total alone.
const MAX_RECOVERABLE_CELL_LINES: usize = 20;

/// `stable and safe: k of r recoverable (n flown)`: over every cell whose records say, then
/// per cell when the profile has at most `max_cells` cells; nothing when no record says.
fn recoverable_lines(sum: &crate::campaign::CampaignSummary, max_cells: usize) -> Vec<String> {
    let known: Vec<&crate::campaign::CellSummary> = sum
        .profile
        .iter()
        .filter(|c| c.recoverable.is_some())
        .collect();
    if known.is_empty() {
        return Vec::new();
    }
    let total =
        |f: fn(&crate::campaign::CellSummary) -> u64| -> u64 { known.iter().map(|c| f(c)).sum() };
    let mut v = vec![format!(
        "recoverability, every cell: stable and safe: {} of {} recoverable ({} flown)",
        total(|c| c.stable_safe_recoverable.unwrap_or(0)),
        total(|c| c.recoverable.unwrap_or(0)),
        total(|c| c.n)
    )];
    for sv in sum.survival.iter().flatten() {
        if let (Some(rate), Some(ci)) = (sv.rate, sv.interval) {
            v.push(format!(
                "survival, {}: {} of {} recoverable flights stable and safe, {:.2} [{:.2}, {:.2}] ({} flown)",
                sv.controller,
                sv.stable_safe_recoverable,
                sv.recoverable,
                rate,
                ci.lower,
                ci.upper,
                sv.flown
            ));
        }
    }
    if known.len() <= max_cells {
        for c in &known {
            if let Some(line) = c.recoverable_line() {
                v.push(format!(
                    "{:>5.0}%  {:<16} {}{}",
                    c.fault * 100.0,
                    c.controller,
                    line,
                    axes_suffix(&c.axes)
                ));
            }
        }
    }
    v
}

fn axes_suffix(axes: &BTreeMap<String, crate::axes::AxisValue>) -> String {
    if axes.is_empty() {
        String::new()
    } else {
        format!("  ({})", crate::axes::label(axes))
    }
}

impl CampaignReport {
    /// The readable report: the profile table, the replay, the search, the flights.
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
                    "{:>5.0}%  {:<16} {:>3}  {:>4}  {:>6}  {:>8}  {:.2} [{:.2}, {:.2}]{}\n",
                    c.fault * 100.0,
                    c.controller,
                    c.n,
                    c.stable_safe,
                    c.stable_unsafe,
                    c.unstable,
                    c.stable_safe_rate,
                    c.interval.lower,
                    c.interval.upper,
                    axes_suffix(&c.axes)
                ));
            }
            for line in recoverable_lines(sum, usize::MAX) {
                s.push_str(&line);
                s.push('\n');
            }
        }
        if let Some(cells) = self.summary.as_ref().and_then(|sum| sum.fdi_cells.as_ref()) {
            s.push_str("observer FDI: fault  controller        n  false alarms  detected  missed  delay median [min, max] s  isolated as\n");
            for c in cells {
                let delay = c.detection_delay.map_or("-".to_string(), |d| {
                    format!("{:.2} [{:.2}, {:.2}]", d.median, d.min, d.max)
                });
                let isolated: Vec<String> =
                    c.isolated.iter().map(|(k, v)| format!("{k} {v}")).collect();
                s.push_str(&format!(
                    "{:>5.0}%  {:<16} {:>3}  {:>12}  {:>8}  {:>6}  {:<26} {}{}\n",
                    c.fault * 100.0,
                    c.controller,
                    c.flights,
                    c.false_alarms,
                    c.detected,
                    c.missed,
                    delay,
                    isolated.join(", "),
                    axes_suffix(&c.axes)
                ));
            }
            s.push_str("(a name a+b is a group the residuals cannot tell apart: their B0 columns are nearly parallel)\n");
        }
        if let Some(levels) = self.summary.as_ref().and_then(|sum| sum.fdi.as_ref()) {
            s.push_str(&fdi_kind_table(levels));
        }
        for c in [&self.observer_calibration, &self.servo_observer_calibration]
            .into_iter()
            .flatten()
        {
            for l in c.lines() {
                s.push_str(&l);
                s.push('\n');
            }
        }
        if let Some(d) = &self.observer_design {
            for l in d.lines() {
                s.push_str(&l);
                s.push('\n');
            }
        }
        if let Some(sum) = &self.summary {
            s.push_str(&sum.verdicts.line());
            s.push('\n');
        }
        if let Some(m) = self.margin {
            s.push_str(&format!("replayed flight: margin {m:e}\n"));
        }
        if let Some(r) = &self.search {
            s.push_str(&r.line());
            s.push('\n');
        }
        if let Some(r) = &self.rare_event {
            for l in r.lines() {
                s.push_str(&l);
                s.push('\n');
            }
        }
        for g in &self.bank {
            s.push_str(&g.line());
            s.push('\n');
        }
        for l in self.damaged_servo.iter().flat_map(|d| d.lines()) {
            s.push_str(&l);
            s.push('\n');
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

    /// The key numbers, one line each (a scenario's summary and its pages).
    pub fn lines(&self) -> Vec<String> {
        let mut v = vec![];
        if let Some(s) = &self.summary {
            let sum = |f: fn(&crate::campaign::CellSummary) -> u64| -> u64 {
                s.profile.iter().map(f).sum()
            };
            v.push(format!(
                "{} of {} flights, {} cells: stable and safe {}, stable but unsafe {}, unstable {}",
                s.trials,
                s.planned_trials,
                s.profile.len(),
                sum(|c| c.stable_safe),
                sum(|c| c.stable_unsafe),
                sum(|c| c.unstable)
            ));
            v.extend(recoverable_lines(s, MAX_RECOVERABLE_CELL_LINES));
            v.push(s.verdicts.line());
        }
        if let Some(line) = crate::spectrum::bank_line(&self.bank) {
            v.push(line);
        }
        v.extend(self.damaged_servo.iter().flat_map(|d| d.lines()));
        if let Some(levels) = self.summary.as_ref().and_then(|sum| sum.fdi.as_ref()) {
            v.extend(fdi_kind_lines(levels));
        }
        for c in [&self.observer_calibration, &self.servo_observer_calibration]
            .into_iter()
            .flatten()
        {
            v.extend(c.lines());
        }
        if let Some(d) = &self.observer_design {
            v.extend(d.lines());
        }
        if let Some(r) = &self.search {
            v.push(r.line());
        }
        if let Some(r) = &self.rare_event {
            v.extend(r.lines());
        }
        for f in &self.flights {
            v.push(format!(
                "flight `{}`: fault {}, controller `{}`, indicator {} (1 stable and safe, 2 stable but unsafe, 3 unstable)",
                f.label, f.fault, f.controller, f.indicator
            ));
        }
        v
    }
}
