//! Campaigns: many trials over a grid of cells, in parallel, reproducible bit for bit,
//! streamed to disk, resumable, and split into shards for a cluster.
//!
//! A campaign is a list of [`Cell`]s (a fault level and a controller of the bank, say) and a
//! number of trials per cell. Trial `i` is a pure function of `(plan, i)`: its random numbers
//! come from [`trial_rng`]`(seed, i)`, a ChaCha stream chosen by the trial's index alone, so
//! a trial gives the same record whatever the thread count, the shard or the order in which
//! trials run.
//!
//! On disk a run is a directory with `trials.jsonl` (one JSON record a line, appended as
//! trials finish, rewritten in index order when the run completes) and `campaign.json`.
//! A run that was killed resumes from the records already written; a torn last line is
//! discarded. Every record carries a checksum keyed by the plan's fingerprint (a hand edit
//! is refused on resume and merge), records without a `plan.json` are never adopted, and one
//! run at a time writes a directory ([`DirLock`]).

use crate::axes::AxisValue;
use crate::judge::{margin_agrees, Indicator, TrialVerdict};
use crate::stats::{chernoff_accuracy, chernoff_sample_size, clopper_pearson, Interval};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::{self, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use thiserror::Error;

/// The random stream of trial `index` in a campaign seeded with `seed`.
///
/// ChaCha8 keyed by the seed, with the trial index as its stream number: trials never share
/// random numbers and need no state from each other.
pub fn trial_rng(seed: u64, index: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    rng
}

/// One cell of a robustness profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Fault level of the flight (loss of effectiveness, 0..1).
    pub fault: f64,
    /// The controller of the bank that flies it, by name.
    pub controller: String,
    /// The values of the campaign's other grid axes in this cell, by key path
    /// (`[[campaign.axes]]`, [`crate::axes`]); empty (and left out of JSON, so that a
    /// profile without them keeps its bytes) without such axes.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub axes: BTreeMap<String, AxisValue>,
}

impl Cell {
    /// A cell of the two profile axes only.
    pub fn new(fault: f64, controller: impl Into<String>) -> Self {
        Self {
            fault,
            controller: controller.into(),
            axes: BTreeMap::new(),
        }
    }

    /// `fault 0.5, rudder_90` and the other axes' values (`, switching_delay = 2`).
    pub fn label(&self) -> String {
        let mut s = format!("fault {} with `{}`", self.fault, self.controller);
        for (k, v) in &self.axes {
            s.push_str(&format!(", {k} = {v}"));
        }
        s
    }
}

/// The most trials one campaign may plan. A run keeps a few tens of bytes per trial in
/// memory (its index, where its line is, its cell and class), so this bounds a run's memory
/// to well under 1 GB whatever the scenario says.
pub const MAX_TRIALS: u64 = 1_000_000;

/// The version of the record format of `trials.jsonl` and `plan.json`; part of the
/// fingerprint, so that records of another format are never resumed or merged.
pub const RECORD_FORMAT: u32 = 7;

/// The longest line a `trials.jsonl` may hold (a record is about a kilobyte).
const MAX_RECORD_BYTES: usize = 1 << 20;

/// What to run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignPlan {
    /// The campaign's name, from the scenario; part of the fingerprint and of every summary.
    pub name: String,
    /// Master seed: trial `i` draws from [`trial_rng`]`(seed, i)`, so the seed alone fixes
    /// every draw.
    pub seed: u64,
    /// The (fault level, controller) pairs flown, in profile order; a trial's `cell` is a
    /// 0-based index into it.
    pub cells: Vec<Cell>,
    /// Replicates flown in each cell, the N of the Chernoff bound; the campaign has
    /// `cells.len() * trials_per_cell` trials.
    pub trials_per_cell: u64,
    /// Everything else that decides a trial's outcome, fully resolved (every setting after
    /// defaults, the model data, the designed gains, the trim point), as the caller states
    /// it. Two plans with the same name, seed and cells but another experiment are different
    /// campaigns: their records never mix.
    #[serde(default)]
    pub experiment: serde_json::Value,
    /// The closed interval each value a trial draws must lie in, by the name it has in
    /// [`TrialOutcome::drawn`]. When it is not empty, a record read back must hold exactly
    /// these names, each finite and in its interval.
    #[serde(default)]
    pub drawn_ranges: BTreeMap<String, [f64; 2]>,
    /// The names of `drawn_ranges` a record may lack: those some trials draw and others do
    /// not (a grid axis over the plant or the FDI changes what a flight draws). Empty (and
    /// left out of JSON) when every trial draws every name.
    #[serde(default, skip_serializing_if = "std::collections::BTreeSet::is_empty")]
    pub optional_drawn: std::collections::BTreeSet<String>,
}

impl CampaignPlan {
    /// A plan with no experiment description and no drawn-value checks.
    pub fn new(name: impl Into<String>, seed: u64, cells: Vec<Cell>, trials_per_cell: u64) -> Self {
        Self {
            name: name.into(),
            seed,
            cells,
            trials_per_cell,
            experiment: serde_json::Value::Null,
            drawn_ranges: BTreeMap::new(),
            optional_drawn: std::collections::BTreeSet::new(),
        }
    }

    /// Total number of trials (saturating: [`CampaignPlan::check`] refuses an overflow).
    pub fn total_trials(&self) -> u64 {
        (self.cells.len() as u64).saturating_mul(self.trials_per_cell)
    }

    /// Refuses a plan with no trial or with more than [`MAX_TRIALS`] (an overflow of the
    /// count included), with the numbers.
    pub fn check(&self) -> Result<(), CampaignError> {
        check_trial_count(self.cells.len(), self.trials_per_cell).map(|_| ())
    }

    /// Trial `index` is replicate `index % trials_per_cell` of cell `index / trials_per_cell`.
    pub fn trial(&self, index: u64) -> TrialId {
        TrialId {
            index,
            cell: (index / self.trials_per_cell) as usize,
            replicate: index % self.trials_per_cell,
        }
    }

    /// A hash of everything that decides the records (the plan, the experiment and
    /// [`RECORD_FORMAT`]): FNV-1a over the plan's JSON, as 16 hex digits. It names a campaign
    /// in `plan.json` and `campaign.json`; equality of plans is still decided on the whole
    /// plan, not on the hash.
    pub fn fingerprint(&self) -> String {
        let text = serde_json::to_string(&(RECORD_FORMAT, self)).unwrap_or_default();
        format!("{:016x}", fnv1a(text.as_bytes()))
    }

    /// Why `record` cannot be a record of trial `record.index` of this plan (whose
    /// [`CampaignPlan::fingerprint`] is `fingerprint`), if it cannot.
    fn record_problem(&self, record: &TrialRecord, fingerprint: &str) -> Option<String> {
        // What is wrong with the content first (it says more), then whether it was edited.
        self.content_problem(record).or_else(|| {
        match (&record.checksum, record.checksum_for(fingerprint)) {
                (None, _) => {
                    return Some("it has no checksum (every record of this format carries one)".into())
                }
                (Some(found), Ok(expected)) if *found != expected => {
                    return Some(format!(
                        "its checksum {found} is not the {expected} its content gives under plan {fingerprint}: the record was edited after it was written"
                    ))
                }
                (Some(_), Err(e)) => return Some(format!("it does not serialize: {e}")),
                (Some(_), Ok(_)) => {}
            }
            None
        })
    }

    fn content_problem(&self, record: &TrialRecord) -> Option<String> {
        let total = self.total_trials();
        if record.index >= total {
            return Some(format!(
                "index {} is outside the plan's 0..{total}",
                record.index
            ));
        }
        let id = self.trial(record.index);
        if record.cell != id.cell || record.replicate != id.replicate {
            return Some(format!(
                "trial {} is replicate {} of cell {}, the record says replicate {} of cell {}",
                record.index, id.replicate, id.cell, record.replicate, record.cell
            ));
        }
        let cell = &self.cells[id.cell];
        let recorded = Cell {
            fault: record.fault,
            controller: record.controller.clone(),
            axes: record.axes.clone(),
        };
        if record.fault.to_bits() != cell.fault.to_bits()
            || record.controller != cell.controller
            || record.axes != cell.axes
        {
            return Some(format!(
                "cell {} is {}, the record says {}",
                id.cell,
                cell.label(),
                recorded.label()
            ));
        }
        if record.indicator != record.verdict.indicator.value() {
            return Some(format!(
                "indicator {} but a verdict of class {} (the indicator is 1, 2 or 3 and equals the verdict's)",
                record.indicator,
                record.verdict.indicator.value()
            ));
        }
        if !margin_agrees(record.verdict.margin, record.verdict.indicator) {
            return Some(format!(
                "margin {} with indicator {} (a margin is finite, >= 0 exactly for indicator 1)",
                record.verdict.margin, record.indicator
            ));
        }
        if self.drawn_ranges.is_empty() {
            return None;
        }
        if let Some(extra) = record
            .drawn
            .keys()
            .find(|k| !self.drawn_ranges.contains_key(*k))
        {
            return Some(format!(
                "drawn value `{extra}` is not one this campaign draws"
            ));
        }
        for (key, [lo, hi]) in &self.drawn_ranges {
            match record.drawn.get(key) {
                None if self.optional_drawn.contains(key) => {}
                None => return Some(format!("drawn value `{key}` is missing")),
                Some(v) if !(v >= lo && v <= hi) => {
                    return Some(format!(
                        "drawn value `{key}` = {v} is outside this campaign's [{lo}, {hi}]"
                    ))
                }
                Some(_) => {}
            }
        }
        None
    }
}

/// The number of trials of `cells` x `trials_per_cell`, refused when it is 0 or more than
/// [`MAX_TRIALS`] (an overflow of the count included), with the numbers.
pub fn check_trial_count(cells: usize, trials_per_cell: u64) -> Result<u64, CampaignError> {
    if cells == 0 || trials_per_cell == 0 {
        return Err(CampaignError::Empty {
            cells,
            trials_per_cell,
        });
    }
    match (cells as u64).checked_mul(trials_per_cell) {
        Some(total) if total <= MAX_TRIALS => Ok(total),
        total => Err(CampaignError::TooManyTrials {
            cells,
            trials_per_cell,
            total,
        }),
    }
}

/// The 16-hex-digit FNV-1a hash of `text`, for naming embedded data (a model file, the
/// aircraft data) in a plan's experiment without copying it there.
pub fn text_fingerprint(text: &str) -> String {
    format!("{:016x}", fnv1a(text.as_bytes()))
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

fn fnv1a(bytes: &[u8]) -> u64 {
    fnv1a_continue(FNV_OFFSET, bytes)
}

fn fnv1a_continue(h: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(h, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Which trial this is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrialId {
    /// 0-based index of the trial in the whole campaign, which also picks its random stream.
    pub index: u64,
    /// 0-based index into [`CampaignPlan::cells`]: `index / trials_per_cell`.
    pub cell: usize,
    /// 0-based replicate within its cell: `index % trials_per_cell`.
    pub replicate: u64,
}

/// A slice of a campaign: the trials with `index % count == index_of_shard`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 0-based.
    pub index: u64,
    /// How many shards the campaign is split into (at least 1).
    pub count: u64,
}

impl Shard {
    /// The whole campaign.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `"i/n"` with `1 <= i <= n` (1-based, as Slurm array task ids usually are).
    pub fn parse(text: &str) -> Result<Self, CampaignError> {
        let bad = || CampaignError::BadShard(text.to_string());
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let (i, n): (u64, u64) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if n == 0 || i == 0 || i > n {
            return Err(bad());
        }
        Ok(Shard {
            index: i - 1,
            count: n,
        })
    }

    fn contains(&self, index: u64) -> bool {
        index % self.count == self.index
    }

    /// How many of `total` trials this shard runs.
    fn size_of(&self, total: u64) -> u64 {
        if self.index >= total {
            0
        } else {
            (total - self.index).div_ceil(self.count)
        }
    }
}

/// What the trial function returns: the verdict, and the values it drew (delays, improper
/// switching, ...) by name so that a record says what that flight was.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialOutcome {
    /// The judge's verdict on the flight: indicator of Table 5.2, robustness margin, where it
    /// left the safe set.
    pub verdict: TrialVerdict,
    /// The random values this trial drew, by name (units as the flight states them, e.g. delays
    /// in s).
    pub drawn: BTreeMap<String, f64>,
    /// What the FDI did, for a campaign that flies one (none for the oracle).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fdi: Option<FdiRecord>,
    /// Whether the aircraft with this flight's faults at their final values could be trimmed
    /// at all ([`crate::recovery`]); none for a trial that does not say (the linear plant, a
    /// caller's own trial function).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recovery: Option<crate::recovery::FlightRecovery>,
}

/// What a flight's FDI did: detection, isolation, false alarm, the switch it led to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FdiRecord {
    /// The flight's fault kinds (`hard_over`, `sensor_freezing`, `+`-joined when several);
    /// none for a fault-free flight.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fault_kind: Option<String>,
    /// What failed, by the names an isolation gives: actuators by input name, sensors as
    /// `sensor_<state>` (`sensor_p`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub failed: Vec<String>,
    /// The first threshold crossing at or after the fault's onset, s (none: missed, or no
    /// fault).
    pub detect_time: Option<f64>,
    /// `detect_time` minus the onset, s.
    pub detection_delay: Option<f64>,
    /// The first isolation verdict at or after the onset, s.
    pub isolate_time: Option<f64>,
    /// The actuator it named, or the group it cannot be told apart from (`a+b`).
    pub isolated: Option<String>,
    /// With `sensor_isolation`: the sensor (state name) the bank excluded at or after the
    /// onset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub isolated_sensor: Option<String>,
    /// When that sensor was excluded, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor_isolate_time: Option<f64>,
    /// With `sensor_isolation`: a sensor excluded before the onset, or in a fault-free
    /// flight.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub sensor_false_alarm: bool,
    /// A threshold crossed before the onset, or in a fault-free flight.
    pub false_alarm: bool,
    /// When the first switch took effect, s (none: the nominal gain flew throughout).
    pub switch_time: Option<f64>,
    /// With `group_gains`: the gain the first switch put in the loop (a group's gain is
    /// named `elevator_30+stabilizer_30`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub switched_to: Option<String>,
    /// The first switch went to a group's gain.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub group_switch: bool,
    /// With `active`: when each probe of the surface started, s.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub probes: Vec<f64>,
    /// With `active` and `compare`: this flight's robustness margin (the verdict's), beside
    /// the next field.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin_with_probes: Option<f64>,
    /// With `active` and `compare`: the margin of the same draws flown without the probes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin_without_probes: Option<f64>,
    /// Which term set that margin.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin_term_without_probes: Option<String>,
}

/// One line of `trials.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrialRecord {
    /// 0-based trial index in the campaign (see [`TrialId`]).
    pub index: u64,
    /// 0-based cell index into the plan's cells.
    pub cell: usize,
    /// 0-based replicate within the cell.
    pub replicate: u64,
    /// The cell's fault level (loss of effectiveness, 0..1), copied so a line reads alone.
    pub fault: f64,
    /// The cell's controller, by name.
    pub controller: String,
    /// The cell's other grid axes (see [`Cell::axes`]).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub axes: BTreeMap<String, AxisValue>,
    /// 1, 2 or 3 (Table 5.2).
    pub indicator: u8,
    /// The judge's full verdict on the flight.
    pub verdict: TrialVerdict,
    /// The values the trial drew, by name (see [`TrialOutcome::drawn`]).
    pub drawn: BTreeMap<String, f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// What the FDI did in this flight (none for the oracle FDI).
    pub fdi: Option<FdiRecord>,
    /// Whether the aircraft with this flight's faults at their final values has a trim at the
    /// campaign's flight condition ([`crate::recovery::FlightRecovery::recoverable`]): could
    /// any controller have saved it. None when the trial does not say (the linear plant).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recoverable: Option<bool>,
    /// The smallest axis margin of the moment authority left at that trim, N m
    /// ([`crate::recovery::FlightRecovery::authority_margin`]); none without a trim.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub authority_margin: Option<f64>,
    /// [`TrialRecord::checksum_for`] of the record under its plan's fingerprint: a record
    /// edited by hand (a margin, a drawn value, still within its ranges) no longer matches
    /// and is refused on resume and merge. The last field, computed over the record's JSON
    /// without it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checksum: Option<String>,
}

impl TrialRecord {
    /// FNV-1a over the plan's fingerprint and this record's JSON without its checksum, as 16
    /// hex digits: what the record's `checksum` must be in a campaign of that fingerprint.
    pub fn checksum_for(&self, fingerprint: &str) -> Result<String, serde_json::Error> {
        let mut bare = self.clone();
        bare.checksum = None;
        let text = serde_json::to_string(&bare)?;
        let mut h = fnv1a_continue(FNV_OFFSET, fingerprint.as_bytes());
        h = fnv1a_continue(h, b"\n");
        Ok(format!("{:016x}", fnv1a_continue(h, text.as_bytes())))
    }
}

/// Counts and interval of one cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellSummary {
    /// The cell's fault level (loss of effectiveness, 0..1).
    pub fault: f64,
    /// The cell's controller, by name.
    pub controller: String,
    /// The cell's other grid axes (see [`Cell::axes`]).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub axes: BTreeMap<String, AxisValue>,
    /// Trials of the cell counted here.
    pub n: u64,
    /// Trials judged stable and safe (indicator 1 of Table 5.2).
    pub stable_safe: u64,
    /// Trials judged stable but unsafe (indicator 2 of Table 5.2).
    pub stable_unsafe: u64,
    /// Trials judged unstable (indicator 3 of Table 5.2).
    pub unstable: u64,
    /// Estimate of the robustness integral `Υ` for "stable and safe": `stable_safe / n`.
    pub stable_safe_rate: f64,
    /// Clopper-Pearson interval of that rate.
    pub interval: Interval,
    /// The same for "stable" (safe or not).
    pub stable_rate: f64,
    /// Clopper-Pearson interval of `stable_rate` at the summary's confidence.
    pub stable_interval: Interval,
    /// The smallest robustness margin of the cell's trials (`None` for a cell with none).
    pub worst_margin: Option<f64>,
    /// The index of the trial that has it (the first, on a tie).
    pub worst_margin_trial: Option<u64>,
    /// Trials the thesis's reading (Table 5.1 on the nominal window, no extension) judges
    /// stable and safe, beside `stable_safe`.
    pub thesis_stable_safe: u64,
    /// Trials whose failed aircraft has a trim (`recoverable` in the record): what any
    /// controller could at best save. None when no record of the cell says.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recoverable: Option<u64>,
    /// Trials both recoverable and judged stable and safe.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stable_safe_recoverable: Option<u64>,
}

impl CellSummary {
    /// `stable and safe: k of r recoverable (n flown)`, or none when the cell's records do
    /// not say whether their flights were recoverable.
    pub fn recoverable_line(&self) -> Option<String> {
        Some(format!(
            "stable and safe: {} of {} recoverable ({} flown)",
            self.stable_safe_recoverable?, self.recoverable?, self.n
        ))
    }
}

/// What the FDI did over the flights of one cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellFdi {
    /// The cell's fault level (loss of effectiveness, 0..1).
    pub fault: f64,
    /// The cell's controller, by name.
    pub controller: String,
    /// The cell's other grid axes (see [`Cell::axes`]).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub axes: BTreeMap<String, AxisValue>,
    /// Flights of the cell with an FDI record.
    pub flights: u64,
    /// Flights with a threshold crossing before the onset (or any, without a fault).
    pub false_alarms: u64,
    /// Faulty flights detected at or after the onset, and those never detected.
    pub detected: u64,
    /// Faulty flights never detected at or after the onset.
    pub missed: u64,
    /// Flights per actuator (or group) the first isolation after the onset named.
    pub isolated: BTreeMap<String, u64>,
    /// Detection delay over the detected flights, s.
    pub detection_delay: Option<DelayStats>,
}

/// What the FDI did over every flight of one fault kind and level (all controllers
/// together, per value of the grid's other axes): the false-alarm, detection and isolation
/// rates with their Clopper-Pearson intervals, the detection delays, the switches.
/// `campaign.summary.fdi` is a list of these.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KindFdi {
    /// The flights' fault kinds ([`FdiRecord::fault_kind`]; `fault_free` for none).
    pub kind: String,
    /// The cells' fault level (a loss of effectiveness, or the factor a template's
    /// `level_parameter` is multiplied by).
    pub level: f64,
    /// The cells' grid axes other than the controller (see [`Cell::axes`]).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub axes: BTreeMap<String, AxisValue>,
    /// Flights with an FDI record.
    pub flights: u64,
    /// Flights with a threshold crossing before the onset (or any, without a fault).
    pub false_alarms: u64,
    /// `false_alarms / flights`.
    pub false_alarm_rate: f64,
    /// Clopper-Pearson interval of that rate at the summary's confidence.
    pub false_alarm_interval: Interval,
    /// Faulty flights detected at or after the onset.
    pub detected: u64,
    /// Faulty flights never detected at or after the onset.
    pub missed: u64,
    /// `detected / flights` for faulty flights (none for fault-free ones).
    pub detection_rate: Option<f64>,
    /// Its Clopper-Pearson interval.
    pub detection_interval: Option<Interval>,
    /// Faulty flights whose first isolation after the onset named exactly one thing that
    /// failed (an actuator, or a sensor as `sensor_<state>`).
    pub isolated_correctly: u64,
    /// Faulty flights whose first isolation named a group (`a+b`) that holds one thing
    /// that failed: right, but not told apart from its neighbour.
    pub isolated_in_group: u64,
    /// `isolated_correctly / flights` for faulty flights.
    pub isolation_rate: Option<f64>,
    /// Its Clopper-Pearson interval.
    pub isolation_interval: Option<Interval>,
    /// `isolated_correctly / detected` (none without a detection).
    pub isolation_rate_of_detected: Option<f64>,
    /// Median detection delay over the detected flights, s.
    pub delay_median: Option<f64>,
    /// Detection delay over the detected flights, s.
    pub detection_delay: Option<DelayStats>,
    /// Flights whose supervisor switched gains at all (for a sensor fault, every one is a
    /// switch of actuator gains the fault did not call for).
    pub switched: u64,
    /// Flights whose first switch went to a group's gain (`group_gains`).
    pub group_switches: u64,
    /// With `[campaign.observer.active]`: the probes flown and what they cost the margin.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probes: Option<ProbeCost>,
}

/// What the probes of active diagnosis cost the robustness margin, over one kind's flights:
/// each flight's margin beside that of the same draws flown without the probes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProbeCost {
    /// Flights with at least one probe.
    pub probed: u64,
    /// Probes flown, all flights together.
    pub probes: u64,
    /// Flights flown again without the probes (`compare`).
    pub compared: u64,
    /// Median margin of those flights with the probes.
    pub margin_median: Option<f64>,
    /// Median margin of the same draws without them.
    pub margin_median_without: Option<f64>,
    /// Median of the per-flight loss (margin without minus margin with; > 0: the probes
    /// cost margin).
    pub margin_loss_median: Option<f64>,
    /// Largest per-flight loss.
    pub margin_loss_max: Option<f64>,
    /// Flights with a negative margin with the probes, and without them.
    pub negative_margin: [u64; 2],
}

/// Per (kind, level, other axes) counts while the entries are read.
#[derive(Default)]
struct KindCounts {
    flights: u64,
    false_alarms: u64,
    detected: u64,
    missed: u64,
    correct: u64,
    in_group: u64,
    switched: u64,
    group_switches: u64,
    delays: Vec<f64>,
    /// The probes' counts; none without active diagnosis.
    probes: Option<ProbeCounts>,
}

/// What [`KindCounts`] keeps of the probes while the entries are read.
#[derive(Debug, Default)]
struct ProbeCounts {
    /// Flights with at least one probe.
    probed: u64,
    /// Probes flown.
    probes: u64,
    /// `(with, without)` margins of the compared flights.
    pairs: Vec<(f64, f64)>,
}

impl KindCounts {
    fn add(&mut self, record: &FdiRecord) {
        let faulty = record.fault_kind.is_some();
        self.flights += 1;
        self.false_alarms += u64::from(record.false_alarm || record.sensor_false_alarm);
        self.switched += u64::from(record.switch_time.is_some());
        self.group_switches += u64::from(record.group_switch);
        if !record.probes.is_empty() || record.margin_without_probes.is_some() {
            let c = self.probes.get_or_insert_with(ProbeCounts::default);
            c.probed += u64::from(!record.probes.is_empty());
            c.probes += record.probes.len() as u64;
            if let (Some(with), Some(without)) =
                (record.margin_with_probes, record.margin_without_probes)
            {
                c.pairs.push((with, without));
            }
        }
        // A flight is detected when an actuator residual crossed its threshold or the
        // sensor bank excluded a sensor after the onset; the delay is the residual's.
        match record.detection_delay {
            Some(d) => {
                self.detected += 1;
                self.delays.push(d);
            }
            None if faulty && record.isolated_sensor.is_some() => self.detected += 1,
            None if faulty => self.missed += 1,
            None => {}
        }
        // What the FDI named first after the onset: the sensor the bank excluded, or the
        // actuator (or group) the residuals isolated, whichever came earlier.
        let sensor = record.isolated_sensor.as_ref().map(|s| {
            (
                format!("sensor_{s}"),
                record.sensor_isolate_time.unwrap_or(f64::INFINITY),
            )
        });
        let actuator = record
            .isolated
            .clone()
            .map(|a| (a, record.isolate_time.unwrap_or(f64::INFINITY)));
        let first = match (sensor, actuator) {
            (Some(s), Some(a)) => Some(if s.1 <= a.1 { s.0 } else { a.0 }),
            (s, a) => s.or(a).map(|(name, _)| name),
        };
        if let Some(name) = first.as_deref().filter(|_| faulty) {
            if record.failed.iter().any(|f| f == name) {
                self.correct += 1;
            } else if name.contains('+')
                && name
                    .split('+')
                    .any(|p| record.failed.iter().any(|f| f == p))
            {
                self.in_group += 1;
            }
        }
    }

    fn summary(
        self,
        kind: String,
        level: f64,
        axes: BTreeMap<String, AxisValue>,
        confidence: f64,
    ) -> KindFdi {
        let interval = |k: u64, n: u64| {
            clopper_pearson(k, n, confidence).unwrap_or(Interval {
                lower: 0.0,
                upper: 1.0,
                confidence,
            })
        };
        let faulty = kind != FAULT_FREE;
        let n = self.flights;
        let delay = DelayStats::of(&self.delays);
        KindFdi {
            kind,
            level,
            axes,
            flights: n,
            false_alarms: self.false_alarms,
            false_alarm_rate: self.false_alarms as f64 / n as f64,
            false_alarm_interval: interval(self.false_alarms, n),
            detected: self.detected,
            missed: self.missed,
            detection_rate: faulty.then(|| self.detected as f64 / n as f64),
            detection_interval: faulty.then(|| interval(self.detected, n)),
            isolated_correctly: self.correct,
            isolated_in_group: self.in_group,
            isolation_rate: faulty.then(|| self.correct as f64 / n as f64),
            isolation_interval: faulty.then(|| interval(self.correct, n)),
            isolation_rate_of_detected: (faulty && self.detected > 0)
                .then(|| self.correct as f64 / self.detected as f64),
            delay_median: delay.map(|d| d.median),
            detection_delay: delay,
            switched: self.switched,
            group_switches: self.group_switches,
            probes: self.probes.map(
                |ProbeCounts {
                     probed,
                     probes,
                     pairs,
                 }| {
                    let median = |mut v: Vec<f64>| {
                        v.sort_by(f64::total_cmp);
                        let n = v.len();
                        (n > 0).then(|| {
                            if n % 2 == 1 {
                                v[n / 2]
                            } else {
                                0.5 * (v[n / 2 - 1] + v[n / 2])
                            }
                        })
                    };
                    let loss: Vec<f64> = pairs.iter().map(|(w, wo)| wo - w).collect();
                    ProbeCost {
                        probed,
                        probes,
                        compared: pairs.len() as u64,
                        margin_median: median(pairs.iter().map(|p| p.0).collect()),
                        margin_median_without: median(pairs.iter().map(|p| p.1).collect()),
                        margin_loss_max: loss.iter().copied().reduce(f64::max),
                        margin_loss_median: median(loss),
                        negative_margin: [
                            pairs.iter().filter(|p| p.0 < 0.0).count() as u64,
                            pairs.iter().filter(|p| p.1 < 0.0).count() as u64,
                        ],
                    }
                },
            ),
        }
    }
}

/// [`KindFdi::kind`] of fault-free flights.
pub const FAULT_FREE: &str = "fault_free";

/// Detection against false alarm as one numeric grid axis (a threshold factor such as
/// `observer.calibrate.margin`) is swept: the receiver operating characteristic of the FDI.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Roc {
    /// The swept axis.
    pub axis: String,
    /// One curve per faulty kind and value of the other axes.
    pub curves: Vec<RocCurve>,
}

/// One faulty kind's points, in the order of the swept values.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RocCurve {
    /// The kind and the other axes' values.
    pub label: String,
    /// `(swept value, false-alarm rate of the fault-free flights there, detection rate)`.
    pub points: Vec<(f64, f64, f64)>,
}

/// The [`Roc`] of `campaign.summary.fdi`: the first numeric axis with at least two values
/// that fault-free entries carry; at each of its values the false-alarm rate pools every
/// fault-free flight there, and each faulty kind (per value of the other axes) gives its
/// detection rate. None without fault-free and faulty flights on such an axis.
pub fn roc(kinds: &[KindFdi]) -> Option<Roc> {
    let number = |v: &AxisValue| match v {
        AxisValue::Number(x) => Some(*x),
        _ => None,
    };
    let free: Vec<&KindFdi> = kinds.iter().filter(|k| k.kind == FAULT_FREE).collect();
    let axis = free.first()?.axes.iter().find_map(|(name, _)| {
        let mut values: Vec<f64> = free
            .iter()
            .filter_map(|k| k.axes.get(name).and_then(number))
            .collect();
        values.sort_by(f64::total_cmp);
        values.dedup();
        (values.len() >= 2).then(|| name.clone())
    })?;
    let false_alarm_at = |a: f64| {
        let (mut alarms, mut flights) = (0u64, 0u64);
        for k in &free {
            if k.axes.get(&axis).and_then(number) == Some(a) {
                alarms += k.false_alarms;
                flights += k.flights;
            }
        }
        (flights > 0).then(|| alarms as f64 / flights as f64)
    };
    let mut curves: Vec<RocCurve> = Vec::new();
    for k in kinds.iter().filter(|k| k.kind != FAULT_FREE) {
        let (Some(a), Some(detection)) = (k.axes.get(&axis).and_then(number), k.detection_rate)
        else {
            continue;
        };
        let Some(false_alarm) = false_alarm_at(a) else {
            continue;
        };
        let mut label = format!("{} at {}", k.kind, k.level);
        for (name, v) in k.axes.iter().filter(|(n, _)| **n != axis) {
            label.push_str(&format!(", {name} = {v}"));
        }
        match curves.iter_mut().find(|c| c.label == label) {
            Some(c) => c.points.push((a, false_alarm, detection)),
            None => curves.push(RocCurve {
                label,
                points: vec![(a, false_alarm, detection)],
            }),
        }
    }
    for c in &mut curves {
        c.points.sort_by(|x, y| x.0.total_cmp(&y.0));
    }
    (!curves.is_empty()).then_some(Roc { axis, curves })
}

/// A distribution of delays: its range, quartiles, 90th percentile and mean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DelayStats {
    /// Smallest value, s.
    pub min: f64,
    /// First quartile (25th percentile), s.
    pub q1: f64,
    /// Median (50th percentile), s.
    pub median: f64,
    /// Third quartile (75th percentile), s.
    pub q3: f64,
    /// 90th percentile, s.
    pub p90: f64,
    /// Largest value, s.
    pub max: f64,
    /// Arithmetic mean, s.
    pub mean: f64,
}

impl DelayStats {
    /// Quantiles by linear interpolation between order statistics; none for no values.
    pub fn of(values: &[f64]) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let q = |p: f64| {
            let pos = p * (v.len() - 1) as f64;
            let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
            v[lo] + (pos - lo as f64) * (v[hi] - v[lo])
        };
        Some(Self {
            min: v[0],
            q1: q(0.25),
            median: q(0.5),
            q3: q(0.75),
            p90: q(0.9),
            max: v[v.len() - 1],
            mean: v.iter().sum::<f64>() / v.len() as f64,
        })
    }
}

/// `campaign.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignSummary {
    /// The campaign's name (from the plan).
    pub name: String,
    /// The plan's master seed.
    pub seed: u64,
    /// [`CampaignPlan::fingerprint`] of the campaign these counts are of.
    pub fingerprint: String,
    /// Trials in this summary (a shard's, or the campaign's).
    pub trials: u64,
    /// Trials the whole plan has (cells x trials per cell), whatever this summary covers.
    pub planned_trials: u64,
    /// Confidence level of every interval in the summary, in (0, 1) (e.g. 0.95).
    pub confidence: f64,
    /// Accuracy the per-cell N buys at `confidence` (additive Chernoff bound).
    pub chernoff_accuracy: f64,
    /// Trials per cell that 5 % accuracy at `confidence` would need, printed next to N.
    pub chernoff_trials_for_5_percent: u64,
    /// One summary per cell, in the plan's cell order.
    pub profile: Vec<CellSummary>,
    /// What the FDI did per fault kind and level (every controller together), with the
    /// rates' intervals, for a campaign that flies one ([`KindFdi`]); sorted by kind,
    /// level, then the other axes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fdi: Option<Vec<KindFdi>>,
    /// The same cell by cell (the cells it has records of, in profile order).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fdi_cells: Option<Vec<CellFdi>>,
    /// How the verdicts were reached: flights flown on past their nominal end, and those
    /// the thesis's reading judges otherwise.
    pub verdicts: crate::judge::VerdictSummary,
    /// Per controller, how much of what could be saved it saved ([`Survival`]); none when
    /// no record says whether its flight was recoverable.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub survival: Option<Vec<Survival>>,
    /// Wall-clock seconds of this run (the only field that differs between identical runs).
    pub seconds: f64,
}

/// One controller's share of the recoverable flights it flew that it kept stable and safe,
/// over every cell it flies (`campaign.summary.survival`): the score against what was
/// physically possible, not against every flight drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Survival {
    /// The controller, as the cells name it.
    pub controller: String,
    /// Its flights whose records say whether they were recoverable.
    pub flown: u64,
    /// Those that were: the aircraft with the flight's faults had a trim.
    pub recoverable: u64,
    /// Those that were, and that it kept stable and safe.
    pub stable_safe_recoverable: u64,
    /// `stable_safe_recoverable / recoverable` (none without a recoverable flight).
    pub rate: Option<f64>,
    /// Its Clopper-Pearson interval at the summary's confidence.
    pub interval: Option<Interval>,
}

/// [`Survival`] per controller, in the order the profile first names them, over the cells
/// whose records say whether their flights were recoverable; none when no cell says.
pub fn survival(profile: &[CellSummary], confidence: f64) -> Option<Vec<Survival>> {
    let mut out: Vec<Survival> = Vec::new();
    for c in profile {
        let (Some(r), Some(k)) = (c.recoverable, c.stable_safe_recoverable) else {
            continue;
        };
        let i = match out.iter().position(|s| s.controller == c.controller) {
            Some(i) => i,
            None => {
                out.push(Survival {
                    controller: c.controller.clone(),
                    flown: 0,
                    recoverable: 0,
                    stable_safe_recoverable: 0,
                    rate: None,
                    interval: None,
                });
                out.len() - 1
            }
        };
        let s = &mut out[i];
        s.flown += c.n;
        s.recoverable += r;
        s.stable_safe_recoverable += k;
    }
    for s in &mut out {
        if s.recoverable > 0 {
            s.rate = Some(s.stable_safe_recoverable as f64 / s.recoverable as f64);
            s.interval = clopper_pearson(s.stable_safe_recoverable, s.recoverable, confidence).ok();
        }
    }
    (!out.is_empty()).then_some(out)
}

/// Why a campaign cannot run or its results cannot be read.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum CampaignError {
    #[error("shard `{0}` is not of the form i/n with 1 <= i <= n")]
    /// A shard that is not `i/n` with `1 <= i <= n`: the text given to [`Shard::parse`], or the
    /// shard a merged directory's `plan.json` names; the field is that text.
    BadShard(String),
    #[error("the campaign has no trials: {cells} cells x {trials_per_cell} trials per cell")]
    /// The plan has no trials: no cells, or zero trials per cell.
    Empty {
        /// Cells in the plan.
        cells: usize,
        /// Trials per cell in the plan.
        trials_per_cell: u64,
    },
    #[error("{cells} cells x {trials_per_cell} trials per cell = {} trials; a campaign may plan at most {MAX_TRIALS} (split the study into several campaigns)", match total { Some(t) => t.to_string(), None => "more than 2^64".to_string() })]
    /// The plan has more than [`MAX_TRIALS`] trials.
    TooManyTrials {
        /// Cells in the plan.
        cells: usize,
        /// Trials per cell in the plan.
        trials_per_cell: u64,
        /// Their product (`None` when it overflows `u64`).
        total: Option<u64>,
    },
    #[error("{path}: {source}")]
    /// Reading or writing a campaign file failed.
    Io {
        /// The file or directory.
        path: PathBuf,
        #[source]
        /// The underlying I/O error.
        source: std::io::Error,
    },
    #[error("{path}, line {line}: not a trial record of this campaign: {reason}")]
    /// A line of `trials.jsonl` is not a record of this campaign (bad JSON, too long, out of
    /// range, or inconsistent with the plan), or a merged shard's `plan.json` cannot be read.
    BadRecord {
        /// The file read.
        path: PathBuf,
        /// 1-based line number in it (1 for a `plan.json`).
        line: u64,
        /// What is wrong with the line.
        reason: String,
    },
    #[error("{path}: this directory holds a different campaign: {difference}; use another --out (or delete it to start again)")]
    /// The output directory's `plan.json` is of another campaign, so the run will not resume
    /// into it.
    DifferentPlan {
        /// The `plan.json` found.
        path: PathBuf,
        /// The first key where it and this plan differ, with both values.
        difference: String,
    },
    #[error("{path}: shard {shard_index}/{shard_count} of a different campaign: {difference}")]
    /// A directory given to [`merge_shards`] holds a shard of another campaign than the plan
    /// being merged.
    ShardOfOtherCampaign {
        /// The shard's `plan.json`.
        path: PathBuf,
        /// Its shard number, 1-based (as `--shard i/n` gives it).
        shard_index: u64,
        /// Its shard count.
        shard_count: u64,
        /// The first key where its plan differs from the merged plan, with both values.
        difference: String,
    },
    #[error("trial {index} appears twice with different results ({first}, line {first_line}, and {second}, line {second_line})")]
    /// The same trial is recorded twice with different results (in two of the files merged, or twice in one).
    ConflictingRecords {
        /// 0-based index of the trial.
        index: u64,
        /// The file of the first record.
        first: PathBuf,
        /// 1-based line of the first record.
        first_line: u64,
        /// The file of the second record.
        second: PathBuf,
        /// 1-based line of the second record.
        second_line: u64,
    },
    #[error("merge is missing {missing} of {total} trials (first missing: {first_missing})")]
    /// A merge does not cover every trial of the plan.
    Incomplete {
        /// Trials with no record in any shard.
        missing: u64,
        /// Trials the plan has.
        total: u64,
        /// 0-based index of the lowest missing trial.
        first_missing: u64,
    },
    #[error("{path} holds {bytes} bytes of trial records but the directory has no plan.json, so nothing says which campaign they belong to; they are not adopted: remove them, choose another --out, or start afresh with `ftc run --fresh`")]
    /// The output directory holds a `trials.jsonl` but no `plan.json`.
    RecordsWithoutPlan {
        /// The `trials.jsonl` found.
        path: PathBuf,
        /// Its size.
        bytes: u64,
    },
    #[error("{path}: another run (pid {pid}) is writing into this directory; wait for it to finish or choose another --out")]
    /// Another process holds the directory's lock ([`DirLock`]).
    Locked {
        /// The lock file.
        path: PathBuf,
        /// The process id the lock file names (as it wrote it; `unknown` when unreadable).
        pid: String,
    },
    #[error("trial {index} failed: {reason}")]
    /// The trial function failed, or its record does not serialize and read back.
    Trial {
        /// 0-based index of the trial.
        index: u64,
        /// The trial function's message (or the serialization error).
        reason: String,
    },
}

/// The file [`DirLock`] locks in a campaign directory.
pub const LOCK_FILE: &str = "campaign.lock";

/// One run at a time per directory: an advisory lock (`flock`) on [`LOCK_FILE`], which
/// names the holder's process id. Released when dropped, and by the kernel when the process
/// ends, however it ends (a kill included), so a stale file never blocks a later run.
#[derive(Debug)]
pub struct DirLock {
    _file: fs::File,
}

impl DirLock {
    /// Takes the lock of `dir` or says which process holds it; never waits.
    pub fn acquire(dir: &Path) -> Result<Self, CampaignError> {
        use std::io::{Seek, SeekFrom};
        let path = dir.join(LOCK_FILE);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io_error(&path))?;
        Self::take(&file, &path)?;
        file.set_len(0).map_err(io_error(&path))?;
        file.seek(SeekFrom::Start(0)).map_err(io_error(&path))?;
        writeln!(file, "{}", std::process::id()).map_err(io_error(&path))?;
        file.flush().map_err(io_error(&path))?;
        Ok(Self { _file: file })
    }

    /// Whether another process holds the lock of `dir` (then the error names it), without
    /// creating or writing anything.
    pub fn probe(dir: &Path) -> Result<(), CampaignError> {
        let path = dir.join(LOCK_FILE);
        match fs::File::open(&path) {
            Ok(file) => Self::take(&file, &path),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(io_error(&path)(e)),
        }
    }

    /// `flock`s `file` (released with it), or names the holder the file records.
    fn take(file: &fs::File, path: &Path) -> Result<(), CampaignError> {
        use std::io::Read;
        match file.try_lock() {
            Ok(()) => Ok(()),
            Err(fs::TryLockError::WouldBlock) => {
                let mut text = String::new();
                let _ = file.take(64).read_to_string(&mut text);
                let pid = text.trim();
                Err(CampaignError::Locked {
                    path: path.to_path_buf(),
                    pid: if pid.is_empty() {
                        "unknown".into()
                    } else {
                        pid.to_string()
                    },
                })
            }
            Err(fs::TryLockError::Error(e)) => Err(io_error(path)(e)),
        }
    }
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> CampaignError + '_ {
    move |source| CampaignError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Runs the trials of `shard` that `out_dir` does not hold yet, calling `trial` for each
/// (in parallel on rayon's pool) and `progress(done, total)` as they finish; then writes the
/// sorted `trials.jsonl` and `campaign.json` and returns the summary.
///
/// `out_dir` remembers its plan (`plan.json`): a directory that holds another campaign (any
/// difference in the plan, its experiment included) is refused, naming the first key that
/// differs; every record read back is checked against the plan. Nothing proportional to the
/// number of trials is allocated but a bit per trial and a small entry per finished one.
///
/// `trial` must be a pure function of its arguments for the campaign to be reproducible.
pub fn run_campaign<F>(
    plan: &CampaignPlan,
    shard: Shard,
    out_dir: &Path,
    confidence: f64,
    trial: F,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<CampaignSummary, CampaignError>
where
    F: Fn(&TrialId, &Cell, &mut ChaCha8Rng) -> Result<TrialOutcome, String> + Sync,
{
    let started = std::time::Instant::now();
    plan.check()?;
    fs::create_dir_all(out_dir).map_err(io_error(out_dir))?;
    // Held until this function returns (the kernel releases it if the process dies).
    let _lock = DirLock::acquire(out_dir)?;
    check_plan(plan, shard, out_dir)?;
    let fingerprint = plan.fingerprint();
    let trials_path = out_dir.join("trials.jsonl");
    let total_planned = plan.total_trials();
    let sources = [trials_path.clone()];
    let earlier = dedup(
        scan_records(&trials_path, plan, Some(shard), Scan::Resume)?,
        &sources,
    )?;
    let mut done = vec![0u64; total_planned.div_ceil(64) as usize];
    for e in &earlier {
        done[(e.index / 64) as usize] |= 1 << (e.index % 64);
    }
    let is_done = |i: u64| done[(i / 64) as usize] & (1 << (i % 64)) != 0;
    let total = shard.size_of(total_planned);
    let file = OpenOptions::new()
        .create(true)
        .append(true)
        .open(&trials_path)
        .map_err(io_error(&trials_path))?;
    // Appends land at the end, so each new line's place is known as it is written: the file
    // need not be read again after the run.
    let end = fs::metadata(&trials_path)
        .map_err(io_error(&trials_path))?
        .len();
    let lines = earlier.iter().map(|e| e.line).max().unwrap_or(0);
    let finished = AtomicU64::new(earlier.len() as u64);
    let writer = Mutex::new((file, end, lines, earlier));
    progress(finished.load(Ordering::Relaxed), total);
    let first_failure = AtomicU64::new(u64::MAX);
    let failures: Mutex<BTreeMap<u64, CampaignError>> = Mutex::new(BTreeMap::new());
    let fly_one = |index: u64| -> Result<(), CampaignError> {
        let id = plan.trial(index);
        let cell = &plan.cells[id.cell];
        let mut rng = trial_rng(plan.seed, index);
        let outcome =
            trial(&id, cell, &mut rng).map_err(|reason| CampaignError::Trial { index, reason })?;
        let mut record = TrialRecord {
            index,
            cell: id.cell,
            replicate: id.replicate,
            fault: cell.fault,
            controller: cell.controller.clone(),
            axes: cell.axes.clone(),
            indicator: outcome.verdict.indicator.value(),
            verdict: outcome.verdict,
            drawn: outcome.drawn,
            fdi: outcome.fdi,
            recoverable: outcome.recovery.map(|r| r.recoverable),
            authority_margin: outcome.recovery.and_then(|r| r.authority_margin),
            checksum: None,
        };
        record.checksum =
            Some(
                record
                    .checksum_for(&fingerprint)
                    .map_err(|e| CampaignError::Trial {
                        index,
                        reason: format!("its record does not serialize: {e}"),
                    })?,
            );
        // A record that could not be read back (a NaN is written as null) is refused
        // here rather than found on the next resume.
        if let Some(reason) = plan.record_problem(&record, &fingerprint) {
            return Err(CampaignError::Trial { index, reason });
        }
        let mut line = serde_json::to_string(&record).map_err(|e| CampaignError::Trial {
            index,
            reason: format!("its record does not serialize: {e}"),
        })?;
        line.push('\n');
        if serde_json::from_str::<TrialRecord>(&line).is_err() {
            return Err(CampaignError::Trial {
                index,
                reason: "its record holds a non-finite number, which JSON cannot keep".to_string(),
            });
        }
        {
            // One write per line: a kill loses at most the line in flight.
            let mut guard = writer.lock().unwrap_or_else(|p| p.into_inner());
            let (file, end, lines, entries) = &mut *guard;
            file.write_all(line.as_bytes())
                .map_err(io_error(&trials_path))?;
            *lines += 1;
            entries.push(Entry {
                index,
                source: 0,
                offset: *end,
                len: line.len() as u32,
                line: *lines,
                cell: id.cell as u32,
                indicator: record.verdict.indicator,
                margin: record.verdict.margin,
                decision: record.verdict.decision,
                hash: fnv1a(line.as_bytes()),
                fdi: record.fdi.map(Box::new),
                recoverable: record.recoverable,
            });
            *end += line.len() as u64;
        }
        let n = finished.fetch_add(1, Ordering::Relaxed) + 1;
        progress(n, total);
        Ok(())
    };
    // `check` bounds the plan to MAX_TRIALS, so the indices fit a usize.
    (shard.index as usize..total_planned as usize)
        .into_par_iter()
        .step_by(shard.count.min(total_planned) as usize)
        .map(|i| i as u64)
        .filter(|&i| !is_done(i))
        .for_each(|index| {
            // After a failure only the trials before it still fly: the error reported is
            // that of the lowest failing index, the same whatever the threads did.
            if index > first_failure.load(Ordering::Relaxed) {
                return;
            }
            if let Err(e) = fly_one(index) {
                first_failure.fetch_min(index, Ordering::Relaxed);
                let mut f = failures.lock().unwrap_or_else(|p| p.into_inner());
                f.insert(index, e);
            }
        });
    if let Some((_, e)) = failures
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
        .into_iter()
        .next()
    {
        return Err(e);
    }
    let (file, _, _, entries) = writer.into_inner().unwrap_or_else(|p| p.into_inner());
    drop(file);
    let entries = dedup(entries, &sources)?;
    write_sorted(&trials_path, &entries, &sources)?;
    let summary = summarize(plan, &entries, confidence, started.elapsed().as_secs_f64());
    write_json(&out_dir.join("campaign.json"), &summary)?;
    Ok(summary)
}

/// Joins the `trials.jsonl` of several shard directories into `out_dir`: the result is
/// byte for byte what the unsharded run writes (except `seconds` in `campaign.json`).
///
/// Each shard directory must hold a `plan.json` of this very plan (its shard may be any);
/// each of its records must be a record of that shard; a trial that two shards hold with
/// different content is refused.
pub fn merge_shards(
    plan: &CampaignPlan,
    shard_dirs: &[PathBuf],
    out_dir: &Path,
    confidence: f64,
) -> Result<CampaignSummary, CampaignError> {
    let started = std::time::Instant::now();
    plan.check()?;
    fs::create_dir_all(out_dir).map_err(io_error(out_dir))?;
    let _lock = DirLock::acquire(out_dir)?;
    let mut entries = vec![];
    let mut sources = vec![];
    for dir in shard_dirs {
        let shard = shard_of(plan, dir)?;
        let path = dir.join("trials.jsonl");
        let mut found = scan_records(&path, plan, Some(shard), Scan::Strict)?;
        for e in &mut found {
            e.source = sources.len();
        }
        sources.push(path);
        entries.extend(found);
    }
    let entries = dedup(entries, &sources)?;
    let total = plan.total_trials();
    if entries.len() as u64 != total {
        // Sorted and unique: the first index that is not its position is the first gap.
        let first_missing = entries
            .iter()
            .enumerate()
            .find(|(k, e)| e.index != *k as u64)
            .map_or(entries.len() as u64, |(k, _)| k as u64);
        return Err(CampaignError::Incomplete {
            missing: total - entries.len() as u64,
            total,
            first_missing,
        });
    }
    fs::create_dir_all(out_dir).map_err(io_error(out_dir))?;
    write_json(&out_dir.join("plan.json"), &PlanFile::new(plan, Shard::ALL))?;
    write_sorted(&out_dir.join("trials.jsonl"), &entries, &sources)?;
    let summary = summarize(plan, &entries, confidence, started.elapsed().as_secs_f64());
    write_json(&out_dir.join("campaign.json"), &summary)?;
    Ok(summary)
}

/// `plan.json`: the plan a directory's records belong to.
#[derive(Serialize, Deserialize, PartialEq)]
struct PlanFile {
    format: u32,
    fingerprint: String,
    shard: Shard,
    plan: CampaignPlan,
}

impl PlanFile {
    fn new(plan: &CampaignPlan, shard: Shard) -> Self {
        Self {
            format: RECORD_FORMAT,
            fingerprint: plan.fingerprint(),
            shard,
            plan: plan.clone(),
        }
    }
}

/// The first place where two JSON documents differ, as `key.path: was X, now Y`.
fn first_difference(
    old: &serde_json::Value,
    new: &serde_json::Value,
    path: &str,
) -> Option<String> {
    use serde_json::Value;
    let show = |v: Option<&Value>| {
        let s = v.map_or("(absent)".to_string(), |v| v.to_string());
        if s.chars().count() > 60 {
            format!("{}...", s.chars().take(57).collect::<String>())
        } else {
            s
        }
    };
    let at = |key: &str| {
        if path.is_empty() {
            key.to_string()
        } else if key.starts_with('[') {
            format!("{path}{key}")
        } else {
            format!("{path}.{key}")
        }
    };
    match (old, new) {
        (Value::Object(a), Value::Object(b)) => {
            let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
            keys.into_iter().find_map(|k| match (a.get(k), b.get(k)) {
                (Some(x), Some(y)) => first_difference(x, y, &at(k)),
                (x, y) => Some(format!("{}: was {}, now {}", at(k), show(x), show(y))),
            })
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => a
            .iter()
            .zip(b)
            .enumerate()
            .find_map(|(i, (x, y))| first_difference(x, y, &at(&format!("[{i}]")))),
        _ if old == new => None,
        _ => Some(format!(
            "{}: was {}, now {}",
            if path.is_empty() {
                "(the whole file)"
            } else {
                path
            },
            show(Some(old)),
            show(Some(new))
        )),
    }
}

/// How the `plan.json` text `old` differs from `this`, if it does.
fn plan_difference(old: &str, this: &PlanFile) -> Option<String> {
    let old: serde_json::Value = match serde_json::from_str(old) {
        Ok(v) => v,
        Err(e) => return Some(format!("its plan.json is not JSON ({e})")),
    };
    let new = serde_json::to_value(this).unwrap_or_default();
    if old == new {
        return None;
    }
    // The hash follows from the rest: name the setting that differs, not the hash.
    let without_hash = |v: &serde_json::Value| {
        let mut v = v.clone();
        if let Some(map) = v.as_object_mut() {
            map.remove("fingerprint");
        }
        v
    };
    // The experiment is what a person changed; the drawn ranges follow from it.
    let experiment = |v: &serde_json::Value| v["plan"]["experiment"].clone();
    Some(
        first_difference(&experiment(&old), &experiment(&new), "plan.experiment")
            .or_else(|| first_difference(&without_hash(&old), &without_hash(&new), ""))
            .or_else(|| first_difference(&old, &new, ""))
            .unwrap_or_else(|| "plan.json differs".to_string()),
    )
}

fn read_small(path: &Path) -> Result<String, CampaignError> {
    use std::io::Read;
    let file = fs::File::open(path).map_err(io_error(path))?;
    let mut text = String::new();
    file.take(64 << 20)
        .read_to_string(&mut text)
        .map_err(io_error(path))?;
    Ok(text)
}

/// A directory belongs to one plan and shard: resuming someone else's run would mix
/// campaigns.
fn check_plan(plan: &CampaignPlan, shard: Shard, out_dir: &Path) -> Result<(), CampaignError> {
    let this = PlanFile::new(plan, shard);
    if !holds_plan(&this, out_dir)? {
        write_json(&out_dir.join("plan.json"), &this)?;
    }
    Ok(())
}

/// Whether `out_dir` holds `this` plan's `plan.json` (`false`: no plan and no records yet),
/// or why it may not take `this` plan's records: a `plan.json` of another campaign or
/// shard, or records without the plan they belong to (they cannot be told apart from
/// another campaign's, so they are never adopted).
fn holds_plan(this: &PlanFile, out_dir: &Path) -> Result<bool, CampaignError> {
    let path = out_dir.join("plan.json");
    if path.exists() {
        return match plan_difference(&read_small(&path)?, this) {
            None => Ok(true),
            Some(difference) => Err(CampaignError::DifferentPlan { path, difference }),
        };
    }
    let trials = out_dir.join("trials.jsonl");
    let held = fs::metadata(&trials).map_or(0, |m| m.len());
    if held > 0 {
        return Err(CampaignError::RecordsWithoutPlan {
            path: trials,
            bytes: held,
        });
    }
    Ok(false)
}

/// What [`run_campaign`] would refuse about `out_dir` before its first trial, found without
/// writing anything (`ftc run --dry-run`): a `plan.json` of another campaign or shard,
/// records without a plan, another run holding the directory. A missing directory is fine.
pub fn check_out_dir(
    plan: &CampaignPlan,
    shard: Shard,
    out_dir: &Path,
) -> Result<(), CampaignError> {
    plan.check()?;
    if !out_dir.is_dir() {
        return Ok(());
    }
    DirLock::probe(out_dir)?;
    holds_plan(&PlanFile::new(plan, shard), out_dir).map(|_| ())
}

/// The shard a directory to merge holds; its plan must be `plan`.
fn shard_of(plan: &CampaignPlan, dir: &Path) -> Result<Shard, CampaignError> {
    let path = dir.join("plan.json");
    let text = read_small(&path)?;
    let file: PlanFile = serde_json::from_str(&text).map_err(|e| CampaignError::BadRecord {
        path: path.clone(),
        line: 1,
        reason: format!("not a plan.json of record format {RECORD_FORMAT}: {e}"),
    })?;
    let shard = file.shard;
    if shard.count == 0 || shard.index >= shard.count {
        return Err(CampaignError::BadShard(format!(
            "{}/{}",
            shard.index + 1,
            shard.count
        )));
    }
    match plan_difference(&text, &PlanFile::new(plan, shard)) {
        None => Ok(shard),
        Some(difference) => Err(CampaignError::ShardOfOtherCampaign {
            path,
            shard_index: shard.index + 1,
            shard_count: shard.count,
            difference,
        }),
    }
}

/// Where one record is: which file, the byte range of its line, and what the summary needs.
#[derive(Debug, Clone)]
struct Entry {
    index: u64,
    source: usize,
    offset: u64,
    len: u32,
    line: u64,
    cell: u32,
    indicator: Indicator,
    margin: f64,
    decision: crate::judge::Decision,
    hash: u64,
    fdi: Option<Box<FdiRecord>>,
    recoverable: Option<bool>,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Scan {
    /// A torn last line (a kill during a write) is cut off the file.
    Resume,
    /// A torn last line is an error.
    Strict,
}

/// Reads and checks every record of `path` against `plan` (and `shard`): each complete line
/// must be a record of this campaign. A missing file holds no record when resuming.
fn scan_records(
    path: &Path,
    plan: &CampaignPlan,
    shard: Option<Shard>,
    mode: Scan,
) -> Result<Vec<Entry>, CampaignError> {
    use std::io::{BufRead, Read};
    let fingerprint = plan.fingerprint();
    let file = match fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound && mode == Scan::Resume => {
            return Ok(vec![])
        }
        Err(e) => return Err(io_error(path)(e)),
    };
    let mut reader = std::io::BufReader::new(file);
    let mut entries = vec![];
    let mut offset = 0u64;
    let mut line_no = 0u64;
    let mut buf = Vec::new();
    let bad = |line: u64, reason: String| CampaignError::BadRecord {
        path: path.to_path_buf(),
        line,
        reason,
    };
    loop {
        buf.clear();
        let n = (&mut reader)
            .take(MAX_RECORD_BYTES as u64 + 1)
            .read_until(b'\n', &mut buf)
            .map_err(io_error(path))?;
        if n == 0 {
            break;
        }
        line_no += 1;
        if buf.last() != Some(&b'\n') {
            if n > MAX_RECORD_BYTES {
                return Err(bad(
                    line_no,
                    format!("longer than {MAX_RECORD_BYTES} bytes"),
                ));
            }
            // The file ends inside this line: a run was killed while writing it.
            if mode == Scan::Strict {
                return Err(bad(
                    line_no,
                    "the file ends inside this line (an interrupted run: resume it first)"
                        .to_string(),
                ));
            }
            let f = OpenOptions::new()
                .write(true)
                .open(path)
                .map_err(io_error(path))?;
            f.set_len(offset).map_err(io_error(path))?;
            break;
        }
        let len = buf.len();
        let text = &buf[..len - 1];
        if !text.iter().all(|b| b.is_ascii_whitespace()) {
            let record: TrialRecord =
                serde_json::from_slice(text).map_err(|e| bad(line_no, e.to_string()))?;
            if let Some(reason) = plan.record_problem(&record, &fingerprint) {
                return Err(bad(line_no, reason));
            }
            if let Some(s) = shard {
                if !s.contains(record.index) {
                    return Err(bad(
                        line_no,
                        format!(
                            "trial {} is not in shard {}/{} of this directory",
                            record.index,
                            s.index + 1,
                            s.count
                        ),
                    ));
                }
            }
            entries.push(Entry {
                index: record.index,
                source: 0,
                offset,
                len: len as u32,
                line: line_no,
                cell: record.cell as u32,
                indicator: record.verdict.indicator,
                margin: record.verdict.margin,
                decision: record.verdict.decision,
                hash: fnv1a(&buf),
                fdi: record.fdi.map(Box::new),
                recoverable: record.recoverable,
            });
        }
        offset += len as u64;
    }
    Ok(entries)
}

/// Sorts by trial index and keeps one of identical duplicates (a shard directory given
/// twice); two different records of one trial are an error.
fn dedup(mut entries: Vec<Entry>, sources: &[PathBuf]) -> Result<Vec<Entry>, CampaignError> {
    entries.sort_by_key(|e| (e.index, e.source, e.offset));
    let mut out: Vec<Entry> = Vec::with_capacity(entries.len());
    for e in entries {
        if let Some(last) = out.last() {
            if last.index == e.index {
                if last.hash != e.hash || last.len != e.len {
                    return Err(CampaignError::ConflictingRecords {
                        index: e.index,
                        first: sources[last.source].clone(),
                        first_line: last.line,
                        second: sources[e.source].clone(),
                        second_line: e.line,
                    });
                }
                continue;
            }
        }
        out.push(e);
    }
    Ok(out)
}

/// Writes the lines of `entries` (sorted by index) into `path`, copying each from its
/// source file, through a temporary file and a rename.
fn write_sorted(path: &Path, entries: &[Entry], sources: &[PathBuf]) -> Result<(), CampaignError> {
    use std::io::{Read, Seek, SeekFrom};
    let tmp = path.with_extension("jsonl.tmp");
    let out = fs::File::create(&tmp).map_err(io_error(&tmp))?;
    let mut out = std::io::BufWriter::new(out);
    let mut readers = sources
        .iter()
        .map(|p| {
            fs::File::open(p)
                .map(std::io::BufReader::new)
                .map_err(io_error(p))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut buf = vec![];
    for e in entries {
        let (reader, source) = (&mut readers[e.source], &sources[e.source]);
        reader
            .seek(SeekFrom::Start(e.offset))
            .map_err(io_error(source))?;
        buf.resize(e.len as usize, 0);
        reader.read_exact(&mut buf).map_err(io_error(source))?;
        out.write_all(&buf).map_err(io_error(&tmp))?;
    }
    out.flush().map_err(io_error(&tmp))?;
    drop(out);
    fs::rename(&tmp, path).map_err(io_error(path))
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), CampaignError> {
    let mut text = serde_json::to_string_pretty(value).unwrap_or_default();
    text.push('\n');
    fs::write(path, text).map_err(io_error(path))
}

/// The robustness profile of a set of records.
fn summarize(
    plan: &CampaignPlan,
    entries: &[Entry],
    confidence: f64,
    seconds: f64,
) -> CampaignSummary {
    let mut counts = vec![[0u64; 3]; plan.cells.len()];
    let mut thesis = vec![0u64; plan.cells.len()];
    // Per cell: (recoverable, recoverable and stable and safe), none until a record says.
    let mut recoverable: Vec<Option<[u64; 2]>> = vec![None; plan.cells.len()];
    let mut verdicts = crate::judge::VerdictSummary::default();
    let mut worst: Vec<Option<(f64, u64)>> = vec![None; plan.cells.len()];
    let mut fdi: Vec<Option<CellFdi>> = vec![None; plan.cells.len()];
    let mut delays: Vec<Vec<f64>> = vec![Vec::new(); plan.cells.len()];
    // Per (kind, level, other axes), in the order the entries first name them.
    type KindKey = (String, f64, BTreeMap<String, AxisValue>);
    let mut kinds: Vec<(KindKey, KindCounts)> = Vec::new();
    // Entries are sorted by index, so the strict `<` keeps the first trial of a tie.
    for e in entries {
        if let Some(w) = worst.get_mut(e.cell as usize) {
            if w.is_none_or(|(m, _)| e.margin < m) {
                *w = Some((e.margin, e.index));
            }
        }
        if let (Some(record), Some(cell)) = (&e.fdi, fdi.get_mut(e.cell as usize)) {
            let c = cell.get_or_insert_with(|| CellFdi {
                fault: plan.cells[e.cell as usize].fault,
                controller: plan.cells[e.cell as usize].controller.clone(),
                axes: plan.cells[e.cell as usize].axes.clone(),
                flights: 0,
                false_alarms: 0,
                detected: 0,
                missed: 0,
                isolated: BTreeMap::new(),
                detection_delay: None,
            });
            c.flights += 1;
            c.false_alarms += u64::from(record.false_alarm);
            let cell = &plan.cells[e.cell as usize];
            let faulty = record.fault_kind.is_some();
            let key: KindKey = (
                record
                    .fault_kind
                    .clone()
                    .unwrap_or_else(|| FAULT_FREE.to_string()),
                cell.fault,
                cell.axes.clone(),
            );
            match kinds.iter_mut().find(|(k, _)| *k == key) {
                Some((_, counts)) => counts.add(record),
                None => {
                    let mut counts = KindCounts::default();
                    counts.add(record);
                    kinds.push((key, counts));
                }
            }
            match record.detection_delay {
                Some(d) => {
                    c.detected += 1;
                    delays[e.cell as usize].push(d);
                }
                None if faulty => c.missed += 1,
                None => {}
            }
            if let Some(name) = &record.isolated {
                *c.isolated.entry(name.clone()).or_insert(0) += 1;
            }
        }
        verdicts.add(e.indicator, &e.decision);
        if let Some(t) = thesis.get_mut(e.cell as usize) {
            *t += u64::from(e.decision.thesis_indicator == Indicator::StableSafe);
        }
        if let (Some(known), Some(r)) = (e.recoverable, recoverable.get_mut(e.cell as usize)) {
            let r = r.get_or_insert([0, 0]);
            r[0] += u64::from(known);
            r[1] += u64::from(known && e.indicator == Indicator::StableSafe);
        }
        if let Some(c) = counts.get_mut(e.cell as usize) {
            let k = match e.indicator {
                Indicator::StableSafe => 0,
                Indicator::StableUnsafe => 1,
                Indicator::Unstable => 2,
            };
            c[k] += 1;
        }
    }
    for (cell, d) in fdi.iter_mut().zip(&delays) {
        if let Some(cell) = cell {
            cell.detection_delay = DelayStats::of(d);
        }
    }
    let profile = plan
        .cells
        .iter()
        .zip(&counts)
        .zip(&worst)
        .zip(&thesis)
        .zip(&recoverable)
        .map(|((((cell, c), w), t), r)| {
            let n = c.iter().sum::<u64>();
            let rate = |k: u64| {
                if n == 0 {
                    f64::NAN
                } else {
                    k as f64 / n as f64
                }
            };
            // A cell this shard flew no trial of says nothing: the whole [0, 1].
            let interval = |k: u64| {
                clopper_pearson(k, n, confidence).unwrap_or(Interval {
                    lower: 0.0,
                    upper: 1.0,
                    confidence,
                })
            };
            CellSummary {
                fault: cell.fault,
                controller: cell.controller.clone(),
                axes: cell.axes.clone(),
                n,
                stable_safe: c[0],
                stable_unsafe: c[1],
                unstable: c[2],
                stable_safe_rate: rate(c[0]),
                interval: interval(c[0]),
                stable_rate: rate(c[0] + c[1]),
                stable_interval: interval(c[0] + c[1]),
                worst_margin: w.map(|(m, _)| m),
                worst_margin_trial: w.map(|(_, i)| i),
                thesis_stable_safe: *t,
                recoverable: r.map(|r| r[0]),
                stable_safe_recoverable: r.map(|r| r[1]),
            }
        })
        .collect::<Vec<CellSummary>>();
    CampaignSummary {
        survival: survival(&profile, confidence),
        name: plan.name.clone(),
        seed: plan.seed,
        fingerprint: plan.fingerprint(),
        trials: entries.len() as u64,
        planned_trials: plan.total_trials(),
        confidence,
        chernoff_accuracy: chernoff_accuracy(plan.trials_per_cell.max(1), confidence)
            .unwrap_or(f64::NAN),
        chernoff_trials_for_5_percent: chernoff_sample_size(0.05, confidence).unwrap_or(0),
        profile,
        fdi_cells: {
            let cells: Vec<CellFdi> = fdi.into_iter().flatten().collect();
            (!cells.is_empty()).then_some(cells)
        },
        fdi: {
            kinds.sort_by(|(a, _), (b, _)| {
                a.0.cmp(&b.0)
                    .then(a.1.total_cmp(&b.1))
                    .then_with(|| format!("{:?}", a.2).cmp(&format!("{:?}", b.2)))
            });
            let v: Vec<KindFdi> = kinds
                .into_iter()
                .map(|((kind, level, axes), counts)| counts.summary(kind, level, axes, confidence))
                .collect();
            (!v.is_empty()).then_some(v)
        },
        verdicts,
        seconds,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(kind: Option<&str>, failed: &[&str], isolated: Option<&str>) -> FdiRecord {
        FdiRecord {
            fault_kind: kind.map(str::to_string),
            failed: failed.iter().map(|s| s.to_string()).collect(),
            detect_time: isolated.map(|_| 12.0),
            detection_delay: isolated.map(|_| 2.0),
            isolate_time: isolated.map(|_| 13.0),
            isolated: isolated.map(str::to_string),
            false_alarm: false,
            switch_time: None,
            switched_to: None,
            group_switch: false,
            probes: Vec::new(),
            margin_with_probes: None,
            margin_without_probes: None,
            margin_term_without_probes: None,
            isolated_sensor: None,
            sensor_isolate_time: None,
            sensor_false_alarm: false,
        }
    }

    /// A flight counts as isolated right only when its first isolation names what failed;
    /// a group holding it counts apart, another effector or a miss not at all.
    #[test]
    fn isolation_counts_only_the_failed_effector() {
        let mut c = KindCounts::default();
        c.add(&record(Some("hard_over"), &["rudder"], Some("rudder")));
        c.add(&record(Some("hard_over"), &["rudder"], Some("aileron")));
        c.add(&record(
            Some("hard_over"),
            &["elevator"],
            Some("elevator+stabilizer"),
        ));
        c.add(&record(Some("hard_over"), &["rudder"], None));
        // The sensor bank named p before the residuals named the aileron.
        let mut switched = record(Some("sensor_bias"), &["sensor_p"], Some("aileron"));
        switched.isolated_sensor = Some("p".into());
        switched.sensor_isolate_time = Some(12.5);
        switched.switch_time = Some(14.0);
        switched.false_alarm = true;
        c.add(&switched);
        let k = c.summary("hard_over".into(), 1.0, BTreeMap::new(), 0.95);
        assert_eq!((k.flights, k.detected, k.missed), (5, 4, 1));
        assert_eq!((k.isolated_correctly, k.isolated_in_group), (2, 1));
        assert_eq!(k.isolation_rate, Some(0.4));
        assert_eq!(k.isolation_rate_of_detected, Some(0.5));
        assert_eq!((k.false_alarms, k.switched), (1, 1));
        assert_eq!(k.delay_median, Some(2.0));
        let ci = k.isolation_interval.unwrap();
        assert_eq!(ci, clopper_pearson(2, 5, 0.95).unwrap());
    }

    /// The ROC pools the fault-free flights at each swept value and pairs them with each
    /// faulty kind's detection rate there.
    #[test]
    fn the_roc_pairs_false_alarms_and_detections_at_each_swept_value() {
        let entry = |kind: &str, margin: f64, flights: u64, alarms: u64, detected: u64| {
            let mut c = KindCounts::default();
            for i in 0..flights {
                let faulty = kind != FAULT_FREE;
                let mut r = record(
                    faulty.then_some(kind),
                    if faulty { &["rudder"] } else { &[] },
                    (faulty && i < detected).then_some("rudder"),
                );
                r.false_alarm = i < alarms;
                c.add(&r);
            }
            let axes = BTreeMap::from([
                (
                    "observer.calibrate.margin".to_string(),
                    AxisValue::Number(margin),
                ),
                ("faults[0]".to_string(), AxisValue::Text(kind.to_string())),
            ]);
            c.summary(kind.into(), 1.0, axes, 0.95)
        };
        let kinds = vec![
            entry(FAULT_FREE, 0.5, 10, 0, 0),
            entry(FAULT_FREE, 0.0, 10, 2, 0),
            entry("hard_over", 0.0, 4, 0, 4),
            entry("hard_over", 0.5, 4, 0, 3),
        ];
        let roc = roc(&kinds).unwrap();
        assert_eq!(roc.axis, "observer.calibrate.margin");
        assert_eq!(roc.curves.len(), 1);
        assert_eq!(roc.curves[0].label, "hard_over at 1, faults[0] = hard_over");
        assert_eq!(
            roc.curves[0].points,
            vec![(0.0, 0.2, 1.0), (0.5, 0.0, 0.75)]
        );
        // Without a sweep there is no curve.
        assert!(super::roc(&kinds[..1]).is_none());
    }

    /// Fault-free flights have a false-alarm rate and no detection or isolation rate.
    #[test]
    fn a_fault_free_flight_has_only_a_false_alarm_rate() {
        let mut c = KindCounts::default();
        let mut alarm = record(None, &[], None);
        alarm.false_alarm = true;
        c.add(&alarm);
        c.add(&record(None, &[], None));
        let k = c.summary(FAULT_FREE.into(), 0.0, BTreeMap::new(), 0.95);
        assert_eq!((k.flights, k.false_alarms, k.missed), (2, 1, 0));
        assert_eq!(k.false_alarm_rate, 0.5);
        assert_eq!(k.detection_rate, None);
        assert_eq!(k.isolation_rate, None);
    }
}
