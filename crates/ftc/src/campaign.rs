//! The campaign study of a scenario (a `[campaign]` section), `--shard`, and `ftc merge`:
//! reads the file, hands the experiment to `montecarlo`, writes `summary.json`,
//! `trials.jsonl`, the robustness-profile heat map and the single-flight figures.

use crate::scenario::Meta;
use crate::FtcError;
use ftc_report::campaign::{
    render_flights, render_profile, render_profile_margins, render_search_progress,
    search_history_csv, FlightTrace,
};
use ftc_report::rare_event::render_rare_events;
use montecarlo::campaign::CampaignSummary;
use montecarlo::campaign::{merge_shards, run_campaign, trial_rng, Cell, Shard};
use montecarlo::flight::{SwitchingCampaignSpec, SwitchingFlight};
use montecarlo::search::{margins_by_cell, search_campaign, Replay};
pub use montecarlo::study::{CampaignReport, FlightReport};
use montecarlo::study::{CampaignStudy, RareEventReport, RecordedFlight, ReportSpec, SearchReport};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// How a caller that runs a scenario in its own thread watches a campaign's flights and stops
/// it (the Python module's progress and Ctrl-C): the flights done so far, and a stop flag the
/// trials read before each flight. A stopped campaign keeps the records it wrote; running it
/// again into the same directory resumes it, as after an interrupted `ftc run`.
#[derive(Debug, Default)]
pub struct RunControl {
    stop: AtomicBool,
    done: AtomicU64,
    total: AtomicU64,
    watched: bool,
}

impl RunControl {
    /// A control whose caller shows the progress itself: no progress bar is drawn.
    pub fn watched() -> Self {
        Self {
            watched: true,
            ..Self::default()
        }
    }
    /// Asks the campaign to stop: no new flight starts, the flights under way finish.
    pub fn stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }
    /// [`RunControl::stop`] was called.
    pub fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
    /// The campaign's flights done (resumed ones included) and its total, `(0, 0)` before
    /// it starts.
    pub fn progress(&self) -> (u64, u64) {
        (
            self.done.load(Ordering::Relaxed),
            self.total.load(Ordering::Relaxed),
        )
    }
}

/// The campaign part of a scenario: `[campaign]`, `[report]` and `[[flights]]`
/// (split off by [`crate::scenario::Scenario::into_parts`]).
#[derive(Debug, Clone)]
pub struct CampaignScenario {
    /// `[scenario]`.
    pub scenario: Meta,
    /// `[campaign]`: the experiment, checked and flown by `montecarlo`.
    pub campaign: SwitchingCampaignSpec,
    /// `[report]`: the confidence level of the profile's bounds.
    pub report: ReportSpec,
    /// Single flights to record and plot (Figures 5.5 and 5.6).
    pub flights: Vec<RecordedFlight>,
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
    campaign.rare_event = None;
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

/// Checks the campaign part of a scenario (the one validation of `ftc run` and `ftc check`):
/// `montecarlo` checks the `[campaign]` numbers before it trims the aircraft and designs
/// the bank; then every `[[flights]]` entry is checked against that bank. Flies nothing.
pub fn check_campaign(scenario: &CampaignScenario) -> Result<SwitchingFlight, FtcError> {
    let study = CampaignStudy {
        campaign: scenario.campaign.clone(),
        report: scenario.report.clone(),
        flights: scenario.flights.clone(),
    };
    Ok(study.check(&scenario.scenario.name)?)
}

/// What resuming into `out` would refuse before the first trial
/// ([`montecarlo::campaign::check_out_dir`]), for `ftc run --dry-run`; writes nothing.
pub fn check_out(
    scenario: &CampaignScenario,
    flight: &SwitchingFlight,
    out: &Path,
    shard: Option<Shard>,
) -> Result<(), FtcError> {
    if !scenario.report.run_campaign {
        return Ok(());
    }
    let mut plan = flight.plan(&scenario.scenario.name);
    if let Some(r) = &scenario.campaign.replay {
        plan = r.plan(plan).map_err(|e| FtcError::Input(e.to_string()))?;
    }
    montecarlo::campaign::check_out_dir(&plan, shard.unwrap_or(Shard::ALL), out)
        .map_err(|e| FtcError::Input(e.to_string()))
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

/// Runs a checked campaign ([`check_campaign`] made `flight`) into `out`; `control` shows
/// its progress and can stop it.
pub fn run_checked(
    scenario: CampaignScenario,
    flight: &SwitchingFlight,
    out: &Path,
    shard: Option<Shard>,
    control: &RunControl,
) -> Result<CampaignReport, FtcError> {
    std::fs::create_dir_all(out).map_err(FtcError::io("create", out))?;
    let mut files = vec![];
    let mut summary = None;
    let mut search = None;
    let mut rare_event = None;
    let mut margin = None;
    let mut traces = vec![];
    let replay = scenario.campaign.replay.as_ref();
    if scenario.report.run_campaign {
        let mut plan = flight.plan(&scenario.scenario.name);
        if let Some(r) = replay {
            plan = r.plan(plan).map_err(|e| FtcError::Input(e.to_string()))?;
        }
        let total = plan.total_trials();
        let bar = if control.watched {
            None
        } else {
            progress_bar(total)
        };
        let progress = |done: u64, total: u64| {
            control.done.store(done, Ordering::Relaxed);
            control.total.store(total, Ordering::Relaxed);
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
            |_, cell, rng| {
                if control.stopped() {
                    return Err(STOPPED.into());
                }
                match replay {
                    None => flight.trial(cell, rng),
                    Some(r) => r.fly(flight, seed, &mut |_| {}).map_err(|e| e.to_string()),
                }
            },
            &progress,
        )
        .map_err(|e| {
            if control.stopped() {
                let (done, total) = control.progress();
                FtcError::Interrupted { done, total }
            } else {
                FtcError::Input(e.to_string())
            }
        })?;
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        files.extend(["plan.json", "trials.jsonl", "campaign.json"].map(String::from));
        let whole = shard.is_none_or(|s| s.count == 1);
        if whole {
            let axis = flight.spec.fault_axis();
            files.extend(render_profile(&s, &scenario.scenario.title, &axis, out)?);
            files.extend(margin_figure(&s, &scenario.scenario.title, &axis, out)?);
            files.extend(roc_figure(&s, &scenario.scenario.title, out)?);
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
            search = Some(run_search(
                &scenario, spec, flight, &plan, &s, out, &mut files,
            )?);
        }
        if let (Some(spec), true) = (&scenario.campaign.rare_event, whole) {
            let report = RareEventReport::estimate(flight, &plan, &s, spec)
                .map_err(|e| FtcError::Input(format!("campaign.rare_event: {e}")))?;
            let title = &scenario.scenario.title;
            files.extend(render_rare_events(&report.cells, title, out)?);
            rare_event = Some(report);
        }
        summary = Some(s);
    }
    let flights = fly_recorded(&scenario, flight, &mut traces)?;
    if !traces.is_empty() {
        files.extend(render_flights(
            &traces,
            &scenario.campaign.judge,
            &scenario.scenario.title,
            &scenario.scenario.name,
            out,
        )?);
    }
    Ok(CampaignReport {
        scenario: scenario.scenario.name,
        thesis: scenario.scenario.thesis,
        summary,
        flights,
        search,
        rare_event,
        margin,
        bank: flight.spectra.clone(),
        observer_calibration: flight.calibration.clone(),
        servo_observer_calibration: flight.servo_calibration.clone(),
        observer_design: flight.observer_design(),
        damaged_servo: flight.damaged_servo_reports(),
        files,
    })
}

/// The worst-case search after the Monte Carlo sample `s`: writes the worst case's replay
/// scenario, the search's history and its figures, and the worst case flown once more.
fn run_search(
    scenario: &CampaignScenario,
    spec: &montecarlo::search::SearchSpec,
    flight: &SwitchingFlight,
    plan: &montecarlo::campaign::CampaignPlan,
    s: &CampaignSummary,
    out: &Path,
    files: &mut Vec<String>,
) -> Result<SearchReport, FtcError> {
    let started = std::time::Instant::now();
    let worst: Vec<Option<f64>> = s.profile.iter().map(|c| c.worst_margin).collect();
    let found = search_campaign(flight, plan, &out.join("trials.jsonl"), &worst, spec)
        .map_err(|e| FtcError::Input(format!("campaign.search: {e}")))?;
    let margin = found.result.best_outcome.verdict.margin;
    let write = |name: &str, text: String| {
        let path = out.join(name);
        std::fs::write(&path, text).map_err(FtcError::io("write", &path))
    };
    write(
        WORST_CASE_FILE,
        worst_case_scenario(scenario, &found.replay, margin)?,
    )?;
    files.push(WORST_CASE_FILE.into());
    let seconds = started.elapsed().as_secs_f64();
    write(
        SEARCH_HISTORY_FILE,
        search_history_csv(&found.result.margins),
    )?;
    files.push(SEARCH_HISTORY_FILE.into());
    let title = &scenario.scenario.title;
    files.extend(render_search_progress(
        &found.result.margins,
        found.monte_carlo_worst_margin,
        title,
        out,
    )?);
    // The worst case's time histories: flown once more (the same bits as in the search),
    // drawn apart from the [[flights]].
    let mut trace = FlightTrace::new(&format!("worst case, margin {margin:.4}"));
    found
        .replay
        .fly(flight, scenario.campaign.seed, &mut |x| trace.push(x))
        .map_err(|e| FtcError::Input(format!("campaign.search: the worst case: {e}")))?;
    files.extend(render_flights(
        &[trace],
        &scenario.campaign.judge,
        &format!("{title}, worst case found"),
        &format!("{}_worst_case", scenario.scenario.name),
        out,
    )?);
    Ok(SearchReport::new(spec, &found, WORST_CASE_FILE, seconds))
}

/// The `[[flights]]`, each flown from its trial's stream; their traces go to `traces`.
fn fly_recorded(
    scenario: &CampaignScenario,
    flight: &SwitchingFlight,
    traces: &mut Vec<FlightTrace>,
) -> Result<Vec<FlightReport>, FtcError> {
    scenario
        .flights
        .iter()
        .map(|f| {
            let cell = Cell::new(f.fault, f.controller.clone());
            let mut rng = trial_rng(scenario.campaign.seed, f.trial);
            let mut trace = FlightTrace::new(&f.label);
            let outcome = flight
                .fly(&cell, &mut rng, &mut |s| trace.push(s))
                .map_err(|e| FtcError::Input(format!("flight {}: {e}", f.label)))?;
            traces.push(trace);
            Ok(FlightReport {
                label: f.label.clone(),
                fault: f.fault,
                controller: f.controller.clone(),
                indicator: outcome.verdict.indicator.value(),
            })
        })
        .collect()
}

/// The reason a trial gives when [`RunControl::stop`] stopped the campaign before it.
const STOPPED: &str = "the campaign was stopped";

/// The file of a search's history: every flight's margin in the order flown.
pub const SEARCH_HISTORY_FILE: &str = "search_history.csv";

/// `margins.svg/png`: every flight's margin per cell, read back from `trials.jsonl`.
fn margin_figure(
    s: &CampaignSummary,
    title: &str,
    fault_axis: &str,
    out: &Path,
) -> Result<Vec<String>, FtcError> {
    let margins = margins_by_cell(&out.join("trials.jsonl"), s.profile.len())
        .map_err(|e| FtcError::Input(format!("the margin figure: {e}")))?;
    Ok(render_profile_margins(s, &margins, title, fault_axis, out)?)
}

/// `fdi_roc.svg/png`, for a campaign whose FDI summary sweeps a threshold axis over
/// fault-free and faulty flights (none otherwise).
fn roc_figure(s: &CampaignSummary, title: &str, out: &Path) -> Result<Vec<String>, FtcError> {
    match s.fdi.as_deref().and_then(montecarlo::campaign::roc) {
        Some(roc) => Ok(ftc_report::campaign::render_fdi_roc(&roc, title, out)?),
        None => Ok(Vec::new()),
    }
}

/// `ftc merge FILE --out DIR SHARD_DIR...`.
pub fn merge(path: &Path, out: &Path, shards: &[PathBuf]) -> Result<CampaignReport, FtcError> {
    let (scenario, flight) = load(path)?;
    let plan = flight.plan(&scenario.scenario.name);
    let s = merge_shards(&plan, shards, out, scenario.report.confidence)
        .map_err(|e| FtcError::Input(e.to_string()))?;
    let mut files: Vec<String> = ["plan.json", "trials.jsonl", "campaign.json"]
        .map(String::from)
        .to_vec();
    let axis = flight.spec.fault_axis();
    files.extend(render_profile(&s, &scenario.scenario.title, &axis, out)?);
    files.extend(margin_figure(&s, &scenario.scenario.title, &axis, out)?);
    files.extend(roc_figure(&s, &scenario.scenario.title, out)?);
    Ok(CampaignReport {
        scenario: scenario.scenario.name,
        thesis: scenario.scenario.thesis,
        summary: Some(s),
        flights: vec![],
        search: None,
        rare_event: None,
        margin: None,
        bank: flight.spectra.clone(),
        observer_calibration: flight.calibration.clone(),
        servo_observer_calibration: flight.servo_calibration.clone(),
        observer_design: flight.observer_design(),
        damaged_servo: flight.damaged_servo_reports(),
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
