//! Worst-case search: the cross-entropy method driving a flight's robustness margin down
//! over the random parameters of a campaign, and the pinned replay of what it finds.
//!
//! Monte Carlo says how often a cell fails at random; a search asks how bad a flight of the
//! cell can get. [`cross_entropy`] minimizes any [`Objective`] over a box: each generation
//! draws a population from a diagonal Gaussian (clamped to the box), flies it in parallel
//! (rayon), centres the next Gaussian on the best flight so far and refits its spread to the
//! best `elite` share (the elitist variant of the method). The candidates of a generation
//! are drawn in one thread from a ChaCha stream keyed by the seed and the generation, and the
//! elite is chosen by (margin, candidate number), so the result is the same for any thread
//! count. The first generation holds the seed points (the lowest-margin Monte Carlo trials).
//!
//! [`FlightObjective`] is the objective of a campaign cell: the parameters are the draws of
//! [`SwitchingFlight::fly`] that are continuous (the initial deviations with a non-zero
//! half-width, the detection delay when its interval is not a point, the δ's of an
//! all-scalar Δ of the linear uncertain plant); the rest of a flight (improper switching, a
//! Δ with full blocks) comes from the random stream of one trial, the cell's worst Monte
//! Carlo trial. A [`Replay`] pins the same values on the same stream, so the worst case flies
//! again to the same bits.
//!
//! A search that finds no failure is not a proof that there is none: the method is a local,
//! stochastic optimizer over a finite budget of flights (docs/montecarlo.md).

use crate::axes::AxisValue;
use crate::campaign::{trial_rng, CampaignPlan, Cell, TrialOutcome, TrialRecord};
use crate::flight::{FlightError, SwitchingFlight};
use crate::judge::Indicator;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use thiserror::Error;

/// `[campaign] search = { ... }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SearchSpec {
    /// Flights the search may fly (the Monte Carlo sample it starts from is not counted).
    pub budget: u64,
    /// `cem` (the cross-entropy method), the only one.
    #[serde(default = "default_method")]
    pub method: String,
    #[serde(default)]
    /// Seed of the search's own ChaCha stream (default 0); a search is deterministic for it.
    pub seed: u64,
    /// Candidates per generation (default 40).
    #[serde(default = "default_population")]
    pub population: usize,
    /// The share of a generation the next one is fitted to (default 0.2).
    #[serde(default = "default_elite")]
    pub elite: f64,
    /// The cell to search, by fault level and controller (default: the cell with the lowest
    /// Monte Carlo margin).
    #[serde(default)]
    pub fault: Option<f64>,
    #[serde(default)]
    /// The controller of that cell, by name; give both `fault` and `controller` or neither.
    pub controller: Option<String>,
    /// The cell's values of the other grid axes (`[[campaign.axes]]`), by path.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub axes: BTreeMap<String, AxisValue>,
    /// Search the recoverable flights only (default false): a candidate whose failed
    /// aircraft has no trim (`recoverable: false`, which no controller could save) is left
    /// out, and the search starts from the lowest-margin recoverable trials.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub recoverable_only: bool,
}

fn default_method() -> String {
    "cem".into()
}
fn default_population() -> usize {
    40
}
fn default_elite() -> f64 {
    0.2
}

/// `[campaign] replay = { ... }`: one flight of a cell on the random stream of trial
/// `stream`, with the draws `values` pinned.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Replay {
    /// The cell's fault level (loss of effectiveness, 0..1), which must be a cell of the campaign.
    pub fault: f64,
    /// The cell's controller, by name.
    pub controller: String,
    /// The cell's values of the other grid axes, by path.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub axes: BTreeMap<String, AxisValue>,
    /// 0-based index of the trial whose random stream [`trial_rng`]`(seed, stream)` (`seed` the
    /// campaign's) the flight draws the unpinned values from.
    pub stream: u64,
    /// The pinned continuous draws by name (each inside the campaign's interval for it); draws
    /// not named come from the stream.
    pub values: BTreeMap<String, f64>,
}

/// Why a search cannot run.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SearchError {
    #[error("search.{what} = {value}: {reason}")]
    /// A setting the method cannot use.
    Invalid {
        /// The setting, as `search.<what>` names it (`budget`, `population`, ...).
        what: &'static str,
        /// The value given.
        value: String,
        /// What it must be instead.
        reason: &'static str,
    },
    #[error("the search space has no dimension (every drawn value of the campaign is fixed)")]
    /// The objective has no parameter to search over.
    NoDimension,
    #[error("bound {index} of the search space is [{lo}, {hi}], not a finite interval")]
    /// A parameter's bounds are not finite or have `lo > hi`.
    BadBound {
        /// 0-based index of the parameter.
        index: usize,
        /// Its lower bound.
        lo: f64,
        /// Its upper bound.
        hi: f64,
    },
    #[error("seed point {index} has {found} values, the search space {dimension}")]
    /// A seed point has another length than the search space.
    SeedLength {
        /// 0-based index of the seed point.
        index: usize,
        /// Its number of values.
        found: usize,
        /// The number of parameters of the search space.
        dimension: usize,
    },
    #[error("candidate {candidate} of generation {generation} failed: {reason}")]
    /// The objective failed at a candidate (a flight that could not be flown).
    Evaluation {
        /// 0-based generation of the candidate.
        generation: usize,
        /// 0-based index of the candidate within its generation.
        candidate: usize,
        /// The objective's message.
        reason: String,
    },
    #[error("the candidate's margin is {margin}, not a finite number")]
    /// The objective returned a margin that is NaN or infinite.
    NotFinite {
        /// The margin returned.
        margin: f64,
    },
}

/// What a search minimizes: a margin over a box of parameters.
pub trait Objective: Sync {
    /// What an evaluation gives besides its margin (a flight's verdict, say).
    type Outcome: Send;
    /// `[lo, hi]` of each parameter.
    fn bounds(&self) -> Vec<[f64; 2]>;
    /// The margin at `x` (inside the bounds) and its outcome; a pure function of `x`.
    fn evaluate(&self, x: &[f64]) -> Result<(f64, Self::Outcome), String>;
    /// The margin at `x` for the `draw`-th sample of an estimator: an objective whose
    /// flights hold random values besides `x` (the stream of a trial) draws them anew for
    /// each `draw`, so an estimate averages over them too; a pure function of `(x, draw)`.
    /// The default is [`Objective::evaluate`].
    fn evaluate_draw(&self, x: &[f64], draw: u64) -> Result<(f64, Self::Outcome), String> {
        let _ = draw;
        self.evaluate(x)
    }
    /// For an outcome that fails at the nominal end but not once its verdict settled (a
    /// flight flown on until it converged), the flight length that took, s. The default
    /// has no such outcome.
    fn vanished_failure(&self, outcome: &Self::Outcome) -> Option<f64> {
        let _ = outcome;
        None
    }
    /// Whether the search leaves `outcome` out (a flight no controller could have saved,
    /// when it searches the recoverable ones only): ranked after every counted candidate,
    /// never the best, and not among the confirmed failures. The default counts everything.
    fn excluded(&self, outcome: &Self::Outcome) -> bool {
        let _ = outcome;
        false
    }
}

/// A candidate whose failure at the nominal end vanished on the longer flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct VanishedFailure {
    /// Its place among the flights flown (0-based, see [`SearchResult::margins`]).
    pub flight: u64,
    /// Its settled margin (at least 0).
    pub margin: f64,
    /// The flight length its verdict needed, s.
    pub length: f64,
}

/// The cross-entropy method's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CemSettings {
    /// Evaluations (flights) the search may make in all, the seed points included; at least 1.
    pub budget: u64,
    /// Candidates per generation; at least 2.
    pub population: usize,
    /// The share of a generation the next Gaussian's spread is fitted to, in (0, 1).
    pub elite: f64,
    /// Weight of the new elite's spread against the old (1: no memory).
    pub smoothing: f64,
    /// The first generation's spread, as a share of each interval's width.
    pub initial_spread: f64,
    /// Seed of the ChaCha stream the candidates are drawn from.
    pub seed: u64,
}

impl CemSettings {
    /// The defaults for a budget and seed: 40 per generation, elite 20 %, smoothing 0.7,
    /// a first spread of a quarter of each interval.
    pub fn new(budget: u64, seed: u64) -> Self {
        Self {
            budget,
            population: 40,
            elite: 0.2,
            smoothing: 0.7,
            initial_spread: 0.25,
            seed,
        }
    }

    fn check(&self) -> Result<(), SearchError> {
        let bad = |what, value: String, reason| {
            Err(SearchError::Invalid {
                what,
                value,
                reason,
            })
        };
        if self.budget == 0 {
            return bad("budget", "0".into(), "a search needs at least one flight");
        }
        if self.population < 2 {
            return bad(
                "population",
                self.population.to_string(),
                "a generation needs at least 2 candidates",
            );
        }
        if !(self.elite > 0.0 && self.elite < 1.0) {
            return bad("elite", self.elite.to_string(), "must be in (0, 1)");
        }
        if !(self.smoothing > 0.0 && self.smoothing <= 1.0) {
            return bad("smoothing", self.smoothing.to_string(), "must be in (0, 1]");
        }
        if !(self.initial_spread > 0.0 && self.initial_spread.is_finite()) {
            return bad(
                "initial_spread",
                self.initial_spread.to_string(),
                "must be a positive number",
            );
        }
        Ok(())
    }
}

/// The lowest margin found, where, and how the search got there.
#[derive(Debug, Clone)]
pub struct SearchResult<O> {
    /// The parameters of the lowest margin found, one per dimension of the bounds.
    pub best_x: Vec<f64>,
    /// The lowest robustness margin found (dimensionless; below 0 exactly for a flight that is
    /// not stable and safe).
    pub best_margin: f64,
    /// The objective's outcome at `best_x` (for a flight, its verdict and draws).
    pub best_outcome: O,
    /// Flights flown.
    pub flights: u64,
    /// Generations flown.
    pub generations: usize,
    /// After each generation: (flights so far, lowest margin so far).
    pub progress: Vec<(u64, f64)>,
    /// Every flight's margin, in the order flown (generation by generation, candidates in
    /// their order).
    pub margins: Vec<f64>,
    /// The candidates whose failure at the nominal end vanished once their verdict settled
    /// ([`Objective::vanished_failure`]), in the order flown; the confirmed failures are
    /// the negative `margins`.
    pub vanished: Vec<VanishedFailure>,
    /// The flights [`Objective::excluded`] left out, by their place in `margins`.
    pub excluded: Vec<u64>,
}

/// A standard normal draw (Box-Muller; one uniform pair per draw keeps the stream simple).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Minimizes `objective` with the cross-entropy method from the `seeds` (points inside the
/// bounds, best first; they are flown in the first generation and fix its mean), within
/// `settings.budget` evaluations.
pub fn cross_entropy<O: Objective>(
    objective: &O,
    seeds: &[Vec<f64>],
    settings: &CemSettings,
) -> Result<SearchResult<O::Outcome>, SearchError> {
    settings.check()?;
    let bounds = objective.bounds();
    let n = bounds.len();
    if n == 0 {
        return Err(SearchError::NoDimension);
    }
    for (index, &[lo, hi]) in bounds.iter().enumerate() {
        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
            return Err(SearchError::BadBound { index, lo, hi });
        }
    }
    for (index, s) in seeds.iter().enumerate() {
        if s.len() != n {
            return Err(SearchError::SeedLength {
                index,
                found: s.len(),
                dimension: n,
            });
        }
    }
    let clamp = |x: &mut [f64]| {
        for (v, [lo, hi]) in x.iter_mut().zip(&bounds) {
            *v = v.clamp(*lo, *hi);
        }
    };
    let width: Vec<f64> = bounds.iter().map(|[lo, hi]| hi - lo).collect();
    // The first mean is the seeds' (the middle of the box without seeds); the first spread a
    // share of the box, so the search looks around the seeds rather than only at them.
    let mut mean: Vec<f64> = if seeds.is_empty() {
        bounds.iter().map(|[lo, hi]| 0.5 * (lo + hi)).collect()
    } else {
        (0..n)
            .map(|j| seeds.iter().map(|s| s[j]).sum::<f64>() / seeds.len() as f64)
            .collect()
    };
    clamp(&mut mean);
    let mut spread: Vec<f64> = width.iter().map(|w| settings.initial_spread * w).collect();
    let elite = ((settings.population as f64 * settings.elite).ceil() as usize).max(1);
    let mut best: Option<(f64, Vec<f64>, O::Outcome)> = None;
    let mut flights = 0u64;
    let mut progress = vec![];
    let mut margins = Vec::with_capacity(settings.budget.min(1 << 20) as usize);
    let mut vanished = Vec::new();
    let mut excluded = Vec::new();
    let mut generation = 0usize;
    while flights < settings.budget {
        let size = (settings.budget - flights).min(settings.population as u64) as usize;
        let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
        rng.set_stream(generation as u64);
        let candidates: Vec<Vec<f64>> = (0..size)
            .map(|k| {
                let mut x = match seeds.get(k).filter(|_| generation == 0) {
                    Some(s) => s.clone(),
                    None => (0..n)
                        .map(|j| mean[j] + spread[j] * normal(&mut rng))
                        .collect(),
                };
                clamp(&mut x);
                x
            })
            .collect();
        let results: Vec<Result<(f64, O::Outcome), SearchError>> = candidates
            .par_iter()
            .enumerate()
            .map(|(candidate, x)| {
                let (m, o) = objective
                    .evaluate(x)
                    .map_err(|reason| SearchError::Evaluation {
                        generation,
                        candidate,
                        reason,
                    })?;
                if !m.is_finite() {
                    return Err(SearchError::NotFinite { margin: m });
                }
                Ok((m, o))
            })
            .collect();
        flights += size as u64;
        let mut scored = Vec::with_capacity(size);
        for (k, (r, x)) in results.into_iter().zip(candidates).enumerate() {
            let (m, o) = r?;
            let left_out = objective.excluded(&o);
            if left_out {
                excluded.push(margins.len() as u64);
            } else if let Some(length) = objective.vanished_failure(&o) {
                vanished.push(VanishedFailure {
                    flight: margins.len() as u64,
                    margin: m,
                    length,
                });
            }
            margins.push(m);
            scored.push((left_out, m, k, x, Some(o)));
        }
        // The counted candidates first, each group by margin (ties by candidate number).
        scored.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)).then(a.2.cmp(&b.2)));
        if !scored[0].0 && best.as_ref().is_none_or(|(m, _, _)| scored[0].1 < *m) {
            let first = &mut scored[0];
            best = first.4.take().map(|o| (first.1, first.3.clone(), o));
        }
        // Elitist update: the next generation is centred on the best flight so far, which
        // breaks the symmetry of a failure region with two mirror images (a bank to either
        // side) that the elite's mean would average away; its spread is the elite's RMS
        // distance from that centre.
        let top = &scored[..elite.min(scored.len())];
        let a = settings.smoothing;
        if let Some((_, centre, _)) = &best {
            for j in 0..n {
                let rms = (top
                    .iter()
                    .map(|c| (c.3[j] - centre[j]).powi(2))
                    .sum::<f64>()
                    / top.len() as f64)
                    .sqrt();
                mean[j] = centre[j];
                spread[j] = a * rms + (1.0 - a) * spread[j];
            }
        }
        generation += 1;
        progress.push((flights, best.as_ref().map_or(f64::NAN, |b| b.0)));
    }
    let (best_margin, best_x, best_outcome) = best.ok_or(SearchError::Invalid {
        what: "budget",
        value: settings.budget.to_string(),
        reason: if excluded.is_empty() {
            "no flight was flown"
        } else {
            "every flight flown was left out (none recoverable)"
        },
    })?;
    Ok(SearchResult {
        best_x,
        best_margin,
        best_outcome,
        flights,
        generations: generation,
        progress,
        margins,
        vanished,
        excluded,
    })
}

/// The search space of a campaign: the names of its continuous draws and their intervals,
/// in the order of `drawn_ranges` (alphabetical): the initial deviations, the detection
/// delay, the fault templates' drawn onsets and sizes that have a finite interval (a
/// normal draw has none and is left to the stream; the `level_parameter` is the cell axis
/// and is not searched, nor is a choice, whose values in between were not asked for), and
/// for `plant = "linear_uncertain"` with an all-scalar Δ every δ of Δ1 and Δ2
/// (`delta1_<k>`, `delta2_<k>`, each in `[-1, 1]`).
pub fn search_space(plan: &CampaignPlan) -> Vec<(String, [f64; 2])> {
    let spec = &plan.experiment["spec"];
    let level = spec["level_parameter"].as_str();
    let is_choice = |k: &str| {
        // `faults[0].position` -> spec.faults[0].position = { choice = [...] }.
        let Some((list, rest)) = k.split_once('[') else {
            return false;
        };
        let Some((index, key)) = rest.split_once("].") else {
            return false;
        };
        let index: usize = index.parse().unwrap_or(usize::MAX);
        spec[list][index][key].get("choice").is_some()
    };
    let random = |k: &str| {
        spec["random"]
            .as_array()
            .and_then(|r| r.iter().find(|e| e["path"] == k))
            .cloned()
    };
    plan.drawn_ranges
        .iter()
        .filter(|(k, [lo, hi])| {
            let delta =
                (k.starts_with("delta1_") || k.starts_with("delta2_")) && !k.ends_with("_max_abs");
            let template = k.starts_with("faults[") || k.starts_with("sensor_faults[");
            let drawn = random(k);
            let per_flight = [
                "switching_delay",
                "improper_switching_probability",
                "flight.fault_time",
            ]
            .contains(&k.as_str());
            // A random parameter drawn from a choice: the values between were not asked for.
            let choice = drawn.as_ref().is_some_and(|e| e.get("choice").is_some());
            (k.starts_with("x0_")
                || k.starts_with("x0.")
                || *k == "detection_delay"
                || per_flight
                || delta
                || (template && Some(k.as_str()) != level && !is_choice(k)))
                && !choice
                && hi > lo
                && (hi - lo).is_finite()
        })
        .map(|(k, r)| (k.clone(), *r))
        .collect()
}

/// One cell of a campaign as an [`Objective`]: the margin of its flight on the stream of
/// trial `stream` with the search space's draws pinned to the candidate.
pub struct FlightObjective<'a> {
    /// The flight every candidate flies.
    pub flight: &'a SwitchingFlight,
    /// The cell (fault level and controller) it flies.
    pub cell: Cell,
    /// The campaign's seed, which keys every trial stream.
    pub seed: u64,
    /// The trial stream [`Objective::evaluate`] flies on.
    pub stream: u64,
    /// The searched draws, by name, and their intervals.
    pub space: Vec<(String, [f64; 2])>,
    /// Where [`Objective::evaluate_draw`] takes its streams: draw `k` flies on stream
    /// `fresh_streams + k`, so the draws outside `space` (improper switching, the linear
    /// plant's Δ) follow the campaign's distribution; `None`: on `stream`, like `evaluate`.
    pub fresh_streams: Option<u64>,
    /// `search.recoverable_only`: leave out the flights whose failed aircraft has no trim.
    pub recoverable_only: bool,
}

impl FlightObjective<'_> {
    /// The candidate `x` as the pins of a flight.
    pub fn pins(&self, x: &[f64]) -> BTreeMap<String, f64> {
        self.space
            .iter()
            .zip(x)
            .map(|((k, _), v)| (k.clone(), *v))
            .collect()
    }

    /// Flies the candidate, showing every sample to `observe`.
    pub fn fly(
        &self,
        x: &[f64],
        observe: &mut dyn FnMut(&crate::flight::FlightSample<'_>),
    ) -> Result<TrialOutcome, FlightError> {
        let mut rng = trial_rng(self.seed, self.stream);
        self.flight
            .fly_pinned(&self.cell, &mut rng, &self.pins(x), observe)
    }
}

impl Objective for FlightObjective<'_> {
    type Outcome = TrialOutcome;
    fn bounds(&self) -> Vec<[f64; 2]> {
        self.space.iter().map(|(_, r)| *r).collect()
    }
    fn evaluate(&self, x: &[f64]) -> Result<(f64, TrialOutcome), String> {
        let out = self.fly(x, &mut |_| {}).map_err(|e| e.to_string())?;
        Ok((out.verdict.margin, out))
    }
    fn evaluate_draw(&self, x: &[f64], draw: u64) -> Result<(f64, TrialOutcome), String> {
        let Some(base) = self.fresh_streams else {
            return self.evaluate(x);
        };
        let mut rng = trial_rng(self.seed, base.wrapping_add(draw));
        let out = self
            .flight
            .fly_pinned(&self.cell, &mut rng, &self.pins(x), &mut |_| {})
            .map_err(|e| e.to_string())?;
        Ok((out.verdict.margin, out))
    }
    fn vanished_failure(&self, out: &TrialOutcome) -> Option<f64> {
        let d = &out.verdict.decision;
        (d.thesis_indicator != Indicator::StableSafe
            && out.verdict.indicator == Indicator::StableSafe)
            .then_some(d.length)
    }
    fn excluded(&self, out: &TrialOutcome) -> bool {
        self.recoverable_only && out.recovery.as_ref().is_some_and(|r| !r.recoverable)
    }
}

/// The records of `cell` in a campaign's `trials.jsonl` with the `k` lowest margins, lowest
/// first (ties by trial index); with `recoverable_only`, of the records not marked
/// `recoverable: false`.
pub fn lowest_margin_records(
    trials: &std::path::Path,
    cell: usize,
    k: usize,
    recoverable_only: bool,
) -> Result<Vec<TrialRecord>, CampaignSearchError> {
    use std::io::BufRead;
    let io = |source| CampaignSearchError::Io {
        path: trials.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(trials).map_err(io)?;
    // `k` comes from a scenario: the vector grows with the records, not with `k`.
    let mut kept: Vec<TrialRecord> = Vec::with_capacity(k.min(1024) + 1);
    for (n, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.map_err(io)?;
        if line.trim().is_empty() {
            continue;
        }
        let r: TrialRecord =
            serde_json::from_str(&line).map_err(|e| CampaignSearchError::BadRecord {
                path: trials.to_path_buf(),
                line: n as u64 + 1,
                reason: e.to_string(),
            })?;
        if r.cell != cell || (recoverable_only && r.recoverable == Some(false)) {
            continue;
        }
        kept.push(r);
        kept.sort_by(|a, b| {
            a.verdict
                .margin
                .total_cmp(&b.verdict.margin)
                .then(a.index.cmp(&b.index))
        });
        kept.truncate(k);
    }
    Ok(kept)
}

/// Every flight's margin in a campaign's `trials.jsonl`, per cell (`cells` of them), in
/// the order of the file.
pub fn margins_by_cell(
    trials: &std::path::Path,
    cells: usize,
) -> Result<Vec<Vec<f64>>, CampaignSearchError> {
    use std::io::BufRead;
    let io = |source| CampaignSearchError::Io {
        path: trials.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(trials).map_err(io)?;
    let mut out = vec![vec![]; cells];
    for (n, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.map_err(io)?;
        if line.trim().is_empty() {
            continue;
        }
        let r: TrialRecord =
            serde_json::from_str(&line).map_err(|e| CampaignSearchError::BadRecord {
                path: trials.to_path_buf(),
                line: n as u64 + 1,
                reason: e.to_string(),
            })?;
        if let Some(v) = out.get_mut(r.cell) {
            v.push(r.verdict.margin);
        }
    }
    Ok(out)
}

/// Why a campaign's search or replay cannot run.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum CampaignSearchError {
    #[error("{path}: {source}")]
    /// Reading the campaign's `trials.jsonl` failed.
    Io {
        /// The file.
        path: std::path::PathBuf,
        #[source]
        /// The underlying I/O error.
        source: std::io::Error,
    },
    #[error("{path}, line {line}: not a trial record: {reason}")]
    /// A line of `trials.jsonl` is not a trial record.
    BadRecord {
        /// The file.
        path: std::path::PathBuf,
        /// 1-based line number in it.
        line: u64,
        /// The JSON error.
        reason: String,
    },
    #[error("search.method = `{0}`: the only method is `cem` (the cross-entropy method)")]
    /// `search.method` is not `cem`; the field is the method given.
    UnknownMethod(String),
    #[error("{what}: {cell} is not a cell of this campaign")]
    /// A search or replay names a (fault, controller, other axes) cell that is not a cell of
    /// the campaign.
    NoSuchCell {
        /// Which section names it (`search ...` or `replay`).
        what: &'static str,
        /// The cell named (`fault 0.5 with `rudder_90``; a fault NaN when only a controller
        /// was given, an empty controller when only a fault).
        cell: String,
    },
    #[error("replay.values.{name}: not a continuous draw of this campaign ({known})")]
    /// A replay pins a value that is not a continuous draw of the campaign.
    UnknownValue {
        /// The name given under `replay.values`.
        name: String,
        /// The names of the campaign's continuous draws, comma-separated.
        known: String,
    },
    #[error("replay.values.{name} = {value} is outside this campaign's [{lo}, {hi}]")]
    /// A replay pins a value outside the campaign's interval for that draw.
    OutOfRange {
        /// The draw's name.
        name: String,
        /// The value pinned.
        value: f64,
        /// Lower end of the campaign's interval for it.
        lo: f64,
        /// Upper end of the campaign's interval for it.
        hi: f64,
    },
    #[error("the Monte Carlo sample holds no trial of the searched cell")]
    /// The finished campaign holds no trial of the cell to search, so there is no stream or
    /// seed point to start from.
    NoSample,
    #[error(transparent)]
    /// The search itself refused to run or failed.
    Search(#[from] SearchError),
}

/// The most flights a search may fly (the most trials of one campaign).
pub const MAX_SEARCH_FLIGHTS: u64 = crate::campaign::MAX_TRIALS;

/// The largest generation a search may have: its candidates and the elite records it is
/// seeded with are held in memory at once.
pub const MAX_SEARCH_POPULATION: usize = 10_000;

impl SearchSpec {
    /// Refuses an unknown method and settings the method cannot use, with the numbers.
    pub fn check(&self) -> Result<CemSettings, CampaignSearchError> {
        if self.method != "cem" {
            return Err(CampaignSearchError::UnknownMethod(self.method.clone()));
        }
        if self.budget > MAX_SEARCH_FLIGHTS {
            return Err(SearchError::Invalid {
                what: "budget",
                value: self.budget.to_string(),
                reason: "more flights than a campaign may plan (1000000)",
            }
            .into());
        }
        if self.population > MAX_SEARCH_POPULATION {
            return Err(SearchError::Invalid {
                what: "population",
                value: self.population.to_string(),
                reason: "more candidates per generation than a search may hold (10000)",
            }
            .into());
        }
        let settings = CemSettings {
            population: self.population,
            elite: self.elite,
            ..CemSettings::new(self.budget, self.seed)
        };
        settings.check()?;
        Ok(settings)
    }

    /// The cell this spec names in `plan`, if it names one (both keys, or neither).
    pub fn cell(&self, plan: &CampaignPlan) -> Result<Option<usize>, CampaignSearchError> {
        named_cell(
            plan,
            self.fault,
            self.controller.as_deref(),
            &self.axes,
            "search (give both fault and controller)",
        )
    }
}

/// The cell of `plan` that `fault` and `controller` name (`None` when neither is given);
/// `what` names the key they belong to in the error.
pub(crate) fn named_cell(
    plan: &CampaignPlan,
    fault: Option<f64>,
    controller: Option<&str>,
    axes: &BTreeMap<String, AxisValue>,
    what: &'static str,
) -> Result<Option<usize>, CampaignSearchError> {
    if fault.is_none() && controller.is_none() && axes.is_empty() {
        return Ok(None);
    }
    let fault = fault.unwrap_or(f64::NAN);
    let controller = controller.unwrap_or_default().to_owned();
    plan.cells
        .iter()
        .position(|c| {
            c.fault.to_bits() == fault.to_bits() && c.controller == controller && c.axes == *axes
        })
        .map(Some)
        .ok_or(CampaignSearchError::NoSuchCell {
            what,
            cell: Cell {
                fault,
                controller,
                axes: axes.clone(),
            }
            .label(),
        })
}

/// What a campaign's search found.
#[derive(Debug, Clone)]
pub struct CampaignSearch {
    /// The cell searched.
    pub cell: Cell,
    /// The trial whose random stream every candidate flies on (the cell's worst Monte Carlo
    /// trial).
    pub stream: u64,
    /// The cell's lowest Monte Carlo margin.
    pub monte_carlo_worst_margin: f64,
    /// The search: best point, margin and outcome, flights flown, progress.
    pub result: SearchResult<TrialOutcome>,
    /// The worst case as a replay: its cell, stream and pinned values.
    pub replay: Replay,
}

/// Searches one cell of a finished campaign (`trials` its `trials.jsonl`): `cell` (default:
/// the cell whose worst margin is lowest, `worst_margins[i]` each cell's), seeded with the
/// cell's `population * elite` lowest-margin trials.
pub fn search_campaign(
    flight: &SwitchingFlight,
    plan: &CampaignPlan,
    trials: &std::path::Path,
    worst_margins: &[Option<f64>],
    spec: &SearchSpec,
) -> Result<CampaignSearch, CampaignSearchError> {
    let settings = spec.check()?;
    let cell_index = match spec.cell(plan)? {
        Some(i) => i,
        None => worst_margins
            .iter()
            .enumerate()
            .filter_map(|(i, m)| m.map(|m| (i, m)))
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
            .map(|(i, _)| i)
            .ok_or(CampaignSearchError::NoSample)?,
    };
    let elite = ((settings.population as f64 * settings.elite).ceil() as usize).max(1);
    let best = lowest_margin_records(trials, cell_index, elite, spec.recoverable_only)?;
    let first = best.first().ok_or(CampaignSearchError::NoSample)?;
    let space = search_space(plan);
    let seeds: Vec<Vec<f64>> = best
        .iter()
        .map(|r| {
            space
                .iter()
                .map(|(k, _)| r.drawn.get(k).copied().unwrap_or(0.0))
                .collect()
        })
        .collect();
    let objective = FlightObjective {
        flight,
        cell: plan.cells[cell_index].clone(),
        seed: plan.seed,
        stream: first.index,
        space,
        fresh_streams: None,
        recoverable_only: spec.recoverable_only,
    };
    let result = cross_entropy(&objective, &seeds, &settings)?;
    let replay = Replay {
        fault: objective.cell.fault,
        controller: objective.cell.controller.clone(),
        axes: objective.cell.axes.clone(),
        stream: objective.stream,
        values: objective.pins(&result.best_x),
    };
    Ok(CampaignSearch {
        cell: objective.cell,
        stream: objective.stream,
        monte_carlo_worst_margin: first.verdict.margin,
        result,
        replay,
    })
}

impl Replay {
    /// The replayed cell.
    pub fn cell(&self) -> Cell {
        Cell {
            fault: self.fault,
            controller: self.controller.clone(),
            axes: self.axes.clone(),
        }
    }

    /// The one-trial plan of this replay within the campaign's `plan`, after checking that
    /// its cell is one of the plan's and its values are continuous draws in their intervals.
    pub fn plan(&self, mut plan: CampaignPlan) -> Result<CampaignPlan, CampaignSearchError> {
        let wanted = self.cell();
        let cell = plan
            .cells
            .iter()
            .find(|c| {
                c.fault.to_bits() == self.fault.to_bits()
                    && c.controller == self.controller
                    && c.axes == self.axes
            })
            .cloned()
            .ok_or(CampaignSearchError::NoSuchCell {
                what: "replay",
                cell: wanted.label(),
            })?;
        let space = search_space(&plan);
        for (name, &value) in &self.values {
            let Some((_, [lo, hi])) = space.iter().find(|(k, _)| k == name) else {
                return Err(CampaignSearchError::UnknownValue {
                    name: name.clone(),
                    known: space
                        .iter()
                        .map(|(k, _)| k.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            };
            if !(value >= *lo && value <= *hi) {
                return Err(CampaignSearchError::OutOfRange {
                    name: name.clone(),
                    value,
                    lo: *lo,
                    hi: *hi,
                });
            }
        }
        plan.cells = vec![cell];
        plan.trials_per_cell = 1;
        Ok(plan)
    }

    /// Flies the replay (its stream of `seed`, its pins).
    pub fn fly(
        &self,
        flight: &SwitchingFlight,
        seed: u64,
        observe: &mut dyn FnMut(&crate::flight::FlightSample<'_>),
    ) -> Result<TrialOutcome, FlightError> {
        flight.fly_pinned(
            &self.cell(),
            &mut trial_rng(seed, self.stream),
            &self.values,
            observe,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::judge::{JudgeSettings, TrialJudge};

    /// A quadratic bowl with a rotated, badly scaled minimum inside the box: margin
    /// `(x - c)' H (x - c) - 0.1`, minimum -0.1 at `c`.
    struct Bowl;
    const C: [f64; 4] = [0.3, -0.45, 0.8, 0.05];
    impl Objective for Bowl {
        type Outcome = ();
        fn bounds(&self) -> Vec<[f64; 2]> {
            vec![[-1.0, 1.0]; 4]
        }
        fn evaluate(&self, x: &[f64]) -> Result<(f64, ()), String> {
            let d: Vec<f64> = x.iter().zip(C).map(|(x, c)| x - c).collect();
            // H = L L' with L lower-triangular ones and a 10:1 scale: positive definite.
            let mut q = 0.0;
            for i in 0..4 {
                let li: f64 = (0..=i).map(|j| d[j]).sum::<f64>() * if i == 0 { 3.0 } else { 1.0 };
                q += li * li;
            }
            Ok((q - 0.1, ()))
        }
    }

    #[test]
    fn the_search_finds_the_minimum_of_a_rotated_bowl_and_is_deterministic() {
        let settings = CemSettings::new(2000, 3);
        let seeds = vec![vec![-0.5, 0.5, -0.5, 0.5]];
        let r = cross_entropy(&Bowl, &seeds, &settings).unwrap();
        assert_eq!(r.flights, 2000);
        assert!(
            (r.best_margin + 0.1).abs() < 1e-6,
            "margin {}",
            r.best_margin
        );
        for (x, c) in r.best_x.iter().zip(C) {
            assert!((x - c).abs() < 2e-3, "{:?}", r.best_x);
        }
        // The progress only goes down, and ends at the best.
        assert!(r.progress.windows(2).all(|w| w[1].1 <= w[0].1));
        assert_eq!(r.progress.last().unwrap().1, r.best_margin);
        // The same seed on one thread gives the same bits.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let again = pool.install(|| cross_entropy(&Bowl, &seeds, &settings).unwrap());
        assert_eq!(again.best_x, r.best_x);
        assert_eq!(again.best_margin.to_bits(), r.best_margin.to_bits());
    }

    /// The bowl with its minimum region left out (as an unrecoverable flight would be):
    /// every candidate within 0.3 of `C` in the first coordinate is excluded.
    struct BowlWithoutItsCentre;
    impl Objective for BowlWithoutItsCentre {
        type Outcome = f64;
        fn bounds(&self) -> Vec<[f64; 2]> {
            Bowl.bounds()
        }
        fn evaluate(&self, x: &[f64]) -> Result<(f64, f64), String> {
            Bowl.evaluate(x).map(|(m, ())| (m, x[0]))
        }
        fn excluded(&self, x0: &f64) -> bool {
            (x0 - C[0]).abs() < 0.3
        }
    }

    // The best is the lowest counted candidate: on the boundary of the excluded band, above
    // the bowl's minimum; every excluded candidate is listed and none is the best.
    #[test]
    fn the_search_leaves_out_what_the_objective_excludes() {
        let settings = CemSettings::new(1200, 3);
        let seeds = vec![vec![-0.5, 0.5, -0.5, 0.5]];
        let r = cross_entropy(&BowlWithoutItsCentre, &seeds, &settings).unwrap();
        assert!((r.best_x[0] - C[0]).abs() >= 0.3, "{:?}", r.best_x);
        // On the band's edge the bowl is at least 9 * 0.3^2 - 0.1 = 0.71 (the first
        // coordinate's row of L is scaled by 3): the search gets close to that floor.
        assert!(r.best_margin >= 0.71 - 1e-12, "{}", r.best_margin);
        assert!(r.best_margin < 0.75, "{}", r.best_margin);
        // It flew into the band, and found lower margins there that it did not count.
        assert!(r
            .excluded
            .iter()
            .any(|&i| r.margins[i as usize] < r.best_margin));
        // The plain bowl finds the excluded minimum: the exclusion is what moved the best.
        let plain = cross_entropy(&Bowl, &seeds, &settings).unwrap();
        assert!(plain.best_margin < 0.0 && plain.excluded.is_empty());
    }

    /// A judged toy flight with a closed-form worst case: the bank grows as
    /// `phi0 e^{0.4 t}` until the "detection" at `d`, then decays; the pitch holds `theta0`.
    /// The bank's margin `1 - |phi0| e^{0.4 d} / max_bank` is lowest at `|phi0| = 0.3`,
    /// `d = 2`: `1 - 0.3 e^{0.8} / (35 deg)` = -0.0932.
    struct ToyFlight;
    impl Objective for ToyFlight {
        type Outcome = crate::judge::TrialVerdict;
        fn bounds(&self) -> Vec<[f64; 2]> {
            vec![[-0.3, 0.3], [0.0, 2.0], [-0.05, 0.05]]
        }
        fn evaluate(&self, p: &[f64]) -> Result<(f64, Self::Outcome), String> {
            let (phi0, d, theta0) = (p[0], p[1], p[2]);
            let mut judge =
                TrialJudge::new(JudgeSettings::default(), 30.0).map_err(|e| e.to_string())?;
            for k in 0..=3000 {
                let t = k as f64 * 0.01;
                let mut x = [
                    0.0,
                    0.0,
                    0.0,
                    237.5,
                    0.03,
                    0.0,
                    0.0,
                    0.03 + theta0,
                    0.0,
                    8000.0,
                ];
                let peak = phi0 * (0.4 * d).exp();
                x[6] = if t <= d {
                    phi0 * (0.4 * t).exp()
                } else {
                    peak * (-(t - d)).exp()
                };
                judge
                    .observe(t, &x, &[0.0; 10], 1.0)
                    .map_err(|e| e.to_string())?;
            }
            let v = judge.verdict();
            Ok((v.margin, v))
        }
    }

    #[test]
    fn the_search_finds_the_closed_form_worst_case_of_a_judged_toy_flight() {
        let worst = 1.0 - 0.3 * 0.8f64.exp() / (35.0f64.to_radians());
        // Seeds from a "Monte Carlo" that missed the corner.
        let seeds = vec![vec![0.1, 1.0, 0.0], vec![-0.15, 0.5, 0.02]];
        let r = cross_entropy(&ToyFlight, &seeds, &CemSettings::new(400, 1)).unwrap();
        // The flight is sampled every 0.01 s: the peak at d = 2 is a sample.
        assert!(
            (r.best_margin - worst).abs() < 1e-6,
            "{} vs {worst}",
            r.best_margin
        );
        assert_eq!(r.best_outcome.margin_term, "bank");
        assert_eq!(
            r.best_outcome.indicator,
            crate::judge::Indicator::StableUnsafe
        );
        assert!((r.best_x[0].abs() - 0.3).abs() < 1e-9 && (r.best_x[1] - 2.0).abs() < 1e-9);
    }

    #[test]
    fn bad_settings_are_refused() {
        let mut s = CemSettings::new(10, 0);
        s.elite = 1.0;
        assert!(matches!(
            cross_entropy(&Bowl, &[], &s),
            Err(SearchError::Invalid { what: "elite", .. })
        ));
        let s = CemSettings::new(0, 0);
        assert!(cross_entropy(&Bowl, &[], &s).is_err());
        assert!(matches!(
            cross_entropy(&Bowl, &[vec![0.0]], &CemSettings::new(10, 0)),
            Err(SearchError::SeedLength { .. })
        ));
    }
}
