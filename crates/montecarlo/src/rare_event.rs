//! Rare-event estimates: the probability that a flight's margin is negative when the
//! parameters are uniform on their box, by adaptive importance sampling with the
//! cross-entropy method.
//!
//! With 0 failures in N flights plain Monte Carlo only bounds the failure probability (the
//! Clopper-Pearson upper bound, about 3/N at 95 %). [`importance_sampling`] moves the
//! sampling towards the failures first: the proposals are a defensive mixture
//! `q = (1 - λ) U(S) + λ U(B)` of a uniform sub-box `S` and the nominal box `B`; each level
//! draws from `q`, takes the `ρ` share with the lowest margins, and fits `S` to them (for the
//! uniform-box family the cross-entropy fit, the maximum-likelihood box, is the elites'
//! bounding box; it is widened by 10 % of its own width and 0.1 % of the interval's so that it
//! never collapses). When at
//! least that share fails, a final sample from `q` gives the estimate
//! `p = mean(w · 1[margin < 0])` with the weights `w = p_nominal / q`, bounded by `1/λ`, so
//! the estimate is unbiased whatever `S` is, and its normal-theory interval.
//!
//! The box family fits one failure region: when there are several (a bank to either side),
//! the box spans them, and the estimate stays unbiased but gains less over plain Monte
//! Carlo; the levels may then run out before the threshold reaches 0 (`threshold` > 0 in
//! the estimate says so).
//!
//! The estimate is of the nominal distribution the objective's box stands for (uniform, as
//! the campaigns draw their initial deviations and detection delays); for a campaign cell it
//! is conditional on the draws the objective holds fixed (the stream of one trial).

use crate::campaign::{CampaignPlan, CampaignSummary};
use crate::flight::SwitchingFlight;
use crate::search::{search_space, CampaignSearchError, FlightObjective, Objective, SearchError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The estimator's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RareEventSettings {
    /// Flights per adaptive level (default 200).
    pub per_level: usize,
    /// Flights of the final estimate (default 1000); with a `budget`, the fewest it may have.
    pub final_flights: usize,
    /// The elite share of a level (default 0.1).
    pub rho: f64,
    /// The nominal box's weight in the proposal, `λ` (default 0.1).
    pub defensive: f64,
    /// Adaptive levels at most (default 10).
    pub max_levels: usize,
    /// Keys the proposals' random streams (one per level and one for the final sample).
    pub seed: u64,
    /// Two-sided confidence of the interval (default 0.95).
    pub confidence: f64,
    /// Flights in all, levels and final sample (default none: the final sample is
    /// `final_flights`). With a budget the levels stop when one more would leave fewer than
    /// `final_flights` for the final sample, and the final sample takes what is left, so the
    /// estimate spends exactly `budget` flights.
    pub budget: Option<u64>,
}

impl Default for RareEventSettings {
    fn default() -> Self {
        Self {
            per_level: 200,
            final_flights: 1000,
            rho: 0.1,
            defensive: 0.1,
            max_levels: 10,
            seed: 0,
            confidence: 0.95,
            budget: None,
        }
    }
}

/// How an estimate ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum RareEventStatus {
    /// The levels reached the failures (threshold 0) and the final sample holds failures:
    /// the normal-theory interval.
    Reached,
    /// The levels ran out before the threshold reached 0; the final sample holds failures.
    /// The estimate is unbiased, but rests on a proposal that did not reach the failure
    /// region: it can be far too low (docs/montecarlo.md, "Rare-event estimates").
    LevelsExhausted,
    /// The final sample holds no failure: the estimate is 0 and the interval is the bound
    /// `[0, u / λ]`, `u` the Clopper-Pearson upper bound of 0 failures in the final sample
    /// (the weights are at most `1 / λ`, so `p <= q(F) / λ`).
    NoFailure,
    /// The final sample cannot support the normal-theory interval: every flight of it
    /// failed, or its failures rest on fewer than [`MIN_EFFECTIVE_FAILURES`] effective
    /// flights (the weights collapsed onto a few). The interval is then the
    /// distribution-free bound of the weights' range ([`RareEventEstimate::interval`]),
    /// and no agreement with Monte Carlo is claimed.
    Degenerate,
}

/// The fewest effective failures (Kish's `(Σ w)² / Σ w²` over the failing flights of the
/// final sample) the normal-theory interval is trusted on.
pub const MIN_EFFECTIVE_FAILURES: f64 = 10.0;

/// An importance-sampling estimate of `P(margin < 0)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RareEventEstimate {
    /// The estimate `mean(w · 1[margin < 0])` over the final sample.
    pub probability: f64,
    /// Standard error of `probability`.
    pub standard_error: f64,
    /// `probability ± z · standard_error`, clipped to [0, 1]; for
    /// [`RareEventStatus::NoFailure`] and [`RareEventStatus::Degenerate`] the
    /// distribution-free bound: with `[L, U]` the Clopper-Pearson interval of the final
    /// sample's failure share under the proposal `q`, and every weight in `[w_min, 1/λ]`,
    /// `p = E_q[w 1_F]` lies in `[max(w_min L, 1 - (1 - L)/λ), min(U/λ, 1 - w_min (1 - U))]`.
    pub interval: [f64; 2],
    /// The interval's two-sided confidence.
    pub confidence: f64,
    /// How the estimate ended.
    pub status: RareEventStatus,
    /// Flights flown in all (levels and final sample).
    pub flights: u64,
    /// Adaptive levels flown.
    pub levels: usize,
    /// Failures in the final sample.
    pub failures: u64,
    /// Flights of the final sample.
    pub final_flights: u64,
    /// Kish's effective sample size `(Σ w)² / Σ w²` of the final sample's weights.
    pub effective_sample_size: f64,
    /// The same over its failing flights: how many equally weighted failures the estimate
    /// is worth (0 without failures). Below [`MIN_EFFECTIVE_FAILURES`] the estimate is
    /// [`RareEventStatus::Degenerate`].
    pub effective_failures: f64,
    /// The last level's threshold: 0 when the proposal reached the failures, above 0 when the
    /// levels ran out first (the estimate is then still unbiased, but rests on few failures).
    pub threshold: f64,
    /// Each level's threshold (its `ρ`-quantile of the margins, at least 0), in order.
    pub level_thresholds: Vec<f64>,
    /// The sub-box of the final proposal.
    pub proposal: Vec<[f64; 2]>,
}

/// The standard normal quantile (Acklam's rational approximation, relative error below
/// 1.2e-9).
fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383_577_518_672_69e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

fn check(s: &RareEventSettings) -> Result<(), SearchError> {
    let bad = |what, value: String, reason| {
        Err(SearchError::Invalid {
            what,
            value,
            reason,
        })
    };
    if s.per_level < 10 {
        return bad(
            "per_level",
            s.per_level.to_string(),
            "needs at least 10 flights",
        );
    }
    if s.final_flights < 2 {
        return bad(
            "final_flights",
            s.final_flights.to_string(),
            "needs at least 2 flights",
        );
    }
    if !(s.rho > 0.0 && s.rho < 0.5) {
        return bad("rho", s.rho.to_string(), "must be in (0, 0.5)");
    }
    if !(s.defensive > 0.0 && s.defensive < 1.0) {
        return bad("defensive", s.defensive.to_string(), "must be in (0, 1)");
    }
    if !(s.confidence > 0.0 && s.confidence < 1.0) {
        return bad("confidence", s.confidence.to_string(), "must be in (0, 1)");
    }
    if s.max_levels > 1000 {
        return bad(
            "max_levels",
            s.max_levels.to_string(),
            "at most 1000 levels",
        );
    }
    let most = crate::search::MAX_SEARCH_FLIGHTS;
    if s.per_level as u64 > most {
        return bad(
            "per_level",
            s.per_level.to_string(),
            "more flights than a campaign may plan (1000000)",
        );
    }
    if s.final_flights as u64 > most {
        return bad(
            "final_flights",
            s.final_flights.to_string(),
            "more flights than a campaign may plan (1000000)",
        );
    }
    // Without a budget every level and the final sample may fly: their sum is the work.
    let all = (s.max_levels as u64)
        .saturating_mul(s.per_level as u64)
        .saturating_add(s.final_flights as u64);
    if s.budget.is_none() && all > most {
        return bad(
            "per_level",
            s.per_level.to_string(),
            "max_levels x per_level + final_flights is more flights than a campaign may plan (1000000)",
        );
    }
    if let Some(b) = s.budget {
        if b < s.final_flights as u64 {
            return bad(
                "budget",
                b.to_string(),
                "fewer flights than the final sample needs (final_flights)",
            );
        }
        if b > crate::search::MAX_SEARCH_FLIGHTS {
            return bad(
                "budget",
                b.to_string(),
                "more flights than a campaign may plan (1000000)",
            );
        }
    }
    Ok(())
}

/// `|B| / |S|`, as a product of per-dimension ratios (no overflow for boxes of any scale).
fn volume_ratio(bounds: &[[f64; 2]], sub: &[[f64; 2]]) -> f64 {
    bounds
        .iter()
        .zip(sub)
        .map(|([lo, hi], [a, b])| if hi > lo { (hi - lo) / (b - a) } else { 1.0 })
        .product()
}

/// Kish's effective sample size `(Σ w)² / Σ w²` (0 for no weight).
fn kish(weights: impl Iterator<Item = f64> + Clone) -> f64 {
    let s: f64 = weights.clone().sum();
    let s2: f64 = weights.map(|w| w * w).sum();
    if s2 > 0.0 {
        s * s / s2
    } else {
        0.0
    }
}

/// Draws `n` points from `q` (sub-box `sub` with weight `1 - λ`, else the box), in one
/// thread from the stream of (seed, level), each with its weight `p_nominal / q`.
fn draw(
    bounds: &[[f64; 2]],
    sub: &[[f64; 2]],
    lambda: f64,
    n: usize,
    seed: u64,
    level: u64,
) -> Vec<(Vec<f64>, f64)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(level);
    let ratio = volume_ratio(bounds, sub);
    (0..n)
        .map(|_| {
            let from_sub = rng.random::<f64>() >= lambda;
            let region = if from_sub { sub } else { bounds };
            let x: Vec<f64> = region
                .iter()
                .map(|[a, b]| a + (b - a) * rng.random::<f64>())
                .collect();
            let inside = x.iter().zip(sub).all(|(v, [a, b])| v >= a && v <= b);
            let q = if inside {
                (1.0 - lambda) * ratio + lambda
            } else {
                lambda
            };
            (x, 1.0 / q)
        })
        .collect()
}

/// The margins of `points`, point `k` as sample `first + k` of the estimator.
fn margins<O: Objective>(
    objective: &O,
    points: &[(Vec<f64>, f64)],
    level: usize,
    first: u64,
) -> Result<Vec<f64>, SearchError> {
    points
        .par_iter()
        .enumerate()
        .map(|(candidate, (x, _))| {
            let (m, _) = objective
                .evaluate_draw(x, first + candidate as u64)
                .map_err(|reason| SearchError::Evaluation {
                    generation: level,
                    candidate,
                    reason,
                })?;
            if m.is_finite() {
                Ok(m)
            } else {
                Err(SearchError::NotFinite { margin: m })
            }
        })
        .collect::<Vec<_>>()
        // In order: the error is the first failing sample's, whatever the threads did.
        .into_iter()
        .collect()
}

/// Estimates `P(margin < 0)` for parameters uniform on the objective's box. Sample `k` of
/// level `l` is [`Objective::evaluate_draw`]'s draw `l · per_level + k`, sample `k` of the
/// final sample its draw `max_levels · per_level + k`: distinct draws, the same for any
/// thread count.
pub fn importance_sampling<O: Objective>(
    objective: &O,
    settings: &RareEventSettings,
) -> Result<RareEventEstimate, SearchError> {
    check(settings)?;
    let bounds = objective.bounds();
    if bounds.is_empty() {
        return Err(SearchError::NoDimension);
    }
    for (index, &[lo, hi]) in bounds.iter().enumerate() {
        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
            return Err(SearchError::BadBound { index, lo, hi });
        }
    }
    let lambda = settings.defensive;
    let per_level = settings.per_level as u64;
    let mut sub = bounds.clone();
    let mut flights = 0u64;
    let mut levels = 0usize;
    let mut threshold = f64::INFINITY;
    let mut level_thresholds = vec![];
    let room = |flights: u64| {
        settings
            .budget
            .is_none_or(|b| flights + per_level + settings.final_flights as u64 <= b)
    };
    while levels < settings.max_levels && room(flights) {
        let points = draw(
            &bounds,
            &sub,
            lambda,
            settings.per_level,
            settings.seed,
            levels as u64,
        );
        let m = margins(objective, &points, levels, levels as u64 * per_level)?;
        flights += points.len() as u64;
        levels += 1;
        let mut order: Vec<usize> = (0..m.len()).collect();
        order.sort_by(|&a, &b| m[a].total_cmp(&m[b]).then(a.cmp(&b)));
        let elite = ((settings.rho * m.len() as f64).ceil() as usize).max(1);
        threshold = m[order[elite - 1]].max(0.0);
        level_thresholds.push(threshold);
        // The elites: the ρ share, or every failure when there are more.
        let chosen: Vec<usize> = if threshold == 0.0 {
            order.iter().copied().filter(|&i| m[i] < 0.0).collect()
        } else {
            order[..elite].to_vec()
        };
        for (j, ([lo, hi], s)) in bounds.iter().zip(sub.iter_mut()).enumerate() {
            let (mut a, mut b) =
                chosen
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &i| {
                        let v = points[i].0[j];
                        (a.min(v), b.max(v))
                    });
            let pad = 0.1 * (b - a) + 1e-3 * (hi - lo);
            a = (a - pad).max(*lo);
            b = (b + pad).min(*hi);
            *s = [a, b];
        }
        if threshold == 0.0 {
            break;
        }
    }
    let final_size = match settings.budget {
        Some(b) => (b - flights) as usize,
        None => settings.final_flights,
    };
    let points = draw(&bounds, &sub, lambda, final_size, settings.seed, u64::MAX);
    let m = margins(
        objective,
        &points,
        levels,
        settings.max_levels as u64 * per_level,
    )?;
    flights += points.len() as u64;
    let n = points.len() as f64;
    let terms: Vec<f64> = points
        .iter()
        .zip(&m)
        .map(|((_, w), m)| if *m < 0.0 { *w } else { 0.0 })
        .collect();
    let failures = m.iter().filter(|m| **m < 0.0).count() as u64;
    let total = points.len() as u64;
    let weights = points.iter().map(|(_, w)| *w);
    let effective_sample_size = kish(weights.clone());
    let failing = points.iter().zip(&m).filter(|(_, m)| **m < 0.0);
    let effective_failures = kish(failing.map(|((_, w), _)| *w));
    // Every flight failed: `1 - mean(w 1[not F])` estimates p as unbiasedly as the mean of
    // the failure terms (E_q[w] = 1) and is 1 here, where the other is 1/q's mean.
    let p = if failures == total {
        1.0 - points
            .iter()
            .zip(&m)
            .filter(|(_, m)| **m >= 0.0)
            .map(|((_, w), _)| *w)
            .sum::<f64>()
            / n
    } else {
        terms.iter().sum::<f64>() / n
    };
    let var = terms.iter().map(|t| (t - p).powi(2)).sum::<f64>() / (n - 1.0);
    let se = (var / n).sqrt();
    let z = normal_quantile(0.5 + 0.5 * settings.confidence);
    // The distribution-free bound: every weight is w_min inside the sub-box and 1/λ outside.
    let w_min = 1.0 / ((1.0 - lambda) * volume_ratio(&bounds, &sub) + lambda);
    // `check` keeps the counts and the confidence valid: the interval exists.
    let cp = crate::stats::clopper_pearson(failures, total, settings.confidence)
        .map_or([0.0, 1.0], |i| [i.lower, i.upper]);
    let bound = [
        (w_min * cp[0])
            .max(1.0 - (1.0 - cp[0]) / lambda)
            .clamp(0.0, 1.0),
        (cp[1] / lambda)
            .min(1.0 - w_min * (1.0 - cp[1]))
            .clamp(0.0, 1.0),
    ];
    let (status, interval) = if failures == 0 {
        (RareEventStatus::NoFailure, bound)
    } else if failures == total || effective_failures < MIN_EFFECTIVE_FAILURES {
        (RareEventStatus::Degenerate, bound)
    } else {
        let status = if threshold == 0.0 {
            RareEventStatus::Reached
        } else {
            RareEventStatus::LevelsExhausted
        };
        (status, [(p - z * se).max(0.0), (p + z * se).min(1.0)])
    };
    Ok(RareEventEstimate {
        probability: p,
        standard_error: se,
        interval,
        confidence: settings.confidence,
        status,
        flights,
        levels,
        failures,
        final_flights: points.len() as u64,
        effective_sample_size,
        effective_failures,
        threshold,
        level_thresholds,
        proposal: sub,
    })
}

/// `[campaign] rare_event = { ... }`: importance-sampling estimates of a cell's failure
/// probability after the Monte Carlo.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RareEventSpec {
    /// Flights one cell's estimate flies (levels and final sample).
    pub budget: u64,
    /// `cem_is` (cross-entropy importance sampling), the only one.
    #[serde(default = "default_method")]
    pub method: String,
    /// Keys the proposals (cell `i` of the plan uses `seed + i`).
    #[serde(default)]
    pub seed: u64,
    /// Flights per adaptive level (default 200).
    #[serde(default = "default_per_level")]
    pub per_level: usize,
    /// The fewest flights of the final sample (default 1000).
    #[serde(default = "default_final_flights")]
    pub final_flights: usize,
    /// Adaptive levels at most (default 10).
    #[serde(default = "default_max_levels")]
    pub max_levels: usize,
    /// The elite share of a level (default 0.1).
    #[serde(default = "default_rho")]
    pub rho: f64,
    /// The nominal box's weight in the proposal (default 0.1).
    #[serde(default = "default_defensive")]
    pub defensive: f64,
    /// The interval's confidence (default: `[report] confidence`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confidence: Option<f64>,
    /// The cell to estimate, by fault level and controller (give both); default every cell
    /// whose Monte Carlo sample has no failure.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fault: Option<f64>,
    /// See `fault`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<String>,
    /// The cell's values of the other grid axes (`[[campaign.axes]]`), by path.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub axes: BTreeMap<String, crate::axes::AxisValue>,
}

fn default_method() -> String {
    "cem_is".into()
}
fn default_per_level() -> usize {
    200
}
fn default_final_flights() -> usize {
    1000
}
fn default_max_levels() -> usize {
    10
}
fn default_rho() -> f64 {
    0.1
}
fn default_defensive() -> f64 {
    0.1
}

impl RareEventSpec {
    /// The estimator's settings for cell `cell` at confidence `confidence` (the spec's own
    /// when it has one), after refusing an unknown method and settings the estimator
    /// cannot use, with the numbers.
    pub fn settings(
        &self,
        cell: usize,
        confidence: f64,
    ) -> Result<RareEventSettings, CampaignSearchError> {
        if self.method != "cem_is" {
            return Err(CampaignSearchError::Search(SearchError::Invalid {
                what: "method",
                value: self.method.clone(),
                reason: "the only method is `cem_is` (cross-entropy importance sampling)",
            }));
        }
        let settings = RareEventSettings {
            per_level: self.per_level,
            final_flights: self.final_flights,
            rho: self.rho,
            defensive: self.defensive,
            max_levels: self.max_levels,
            seed: self.seed.wrapping_add(cell as u64),
            confidence: self.confidence.unwrap_or(confidence),
            budget: Some(self.budget),
        };
        check(&settings)?;
        Ok(settings)
    }

    /// The cell this spec names in `plan`, if it names one (both keys, or neither).
    pub fn cell(&self, plan: &CampaignPlan) -> Result<Option<usize>, CampaignSearchError> {
        crate::search::named_cell(
            plan,
            self.fault,
            self.controller.as_deref(),
            &self.axes,
            "rare_event (give both fault and controller)",
        )
    }

    /// The most flights the estimates may fly in `plan`: `budget` for the named cell, or
    /// for every cell (which cells have no failure is known only after the Monte Carlo).
    pub fn most_flights(&self, plan: &CampaignPlan) -> u64 {
        match self.cell(plan) {
            Ok(Some(_)) => self.budget,
            _ => self.budget.saturating_mul(plan.cells.len() as u64),
        }
    }
}

/// The stream of the first flight of cell `cell`'s estimate: past every trial of the plan,
/// 2^32 streams per cell, so no two estimates and no Monte Carlo trial share a stream.
pub fn first_stream(plan: &CampaignPlan, cell: usize) -> u64 {
    plan.total_trials().wrapping_add((cell as u64 + 1) << 32)
}

/// One cell's estimate beside its Monte Carlo sample.
#[derive(Debug, Clone, Serialize)]
pub struct CellEstimate {
    /// The cell's loss of effectiveness.
    pub fault: f64,
    /// The cell's controller.
    pub controller: String,
    /// The cell's other grid axes.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub axes: std::collections::BTreeMap<String, crate::axes::AxisValue>,
    /// The importance-sampling estimate of `P(margin < 0)`.
    pub estimate: RareEventEstimate,
    /// Monte Carlo flights of the cell.
    pub monte_carlo_flights: u64,
    /// Of them, not stable and safe (margin below 0).
    pub monte_carlo_failures: u64,
    /// The Clopper-Pearson interval of the failure rate of the Monte Carlo sample, at the
    /// estimate's confidence.
    pub monte_carlo_interval: [f64; 2],
    /// Whether the estimate's interval and the Monte Carlo interval overlap: a check of the
    /// estimate made outside it (with no failure in either, a weak one). `None` (null) for a
    /// [`RareEventStatus::Degenerate`] estimate, whose interval is only a bound: no
    /// agreement is claimed that the estimate cannot show.
    pub agrees_with_monte_carlo: Option<bool>,
    /// Wall-clock seconds of this estimate.
    pub seconds: f64,
}

/// Estimates the failure probability of the cells of a finished campaign (`summary` its
/// profile): the cell `spec` names, or every cell with no failure in the sample, one after
/// the other, each estimate's flights in parallel. Cell `i` flies on the streams from
/// [`first_stream`]`(plan, i)`, its proposals keyed by `spec.seed + i`.
pub fn estimate_campaign(
    flight: &SwitchingFlight,
    plan: &CampaignPlan,
    summary: &CampaignSummary,
    spec: &RareEventSpec,
) -> Result<Vec<CellEstimate>, CampaignSearchError> {
    let cells: Vec<usize> = match spec.cell(plan)? {
        Some(i) => vec![i],
        None => summary
            .profile
            .iter()
            .enumerate()
            .filter(|(_, c)| c.n > 0 && c.stable_safe == c.n)
            .map(|(i, _)| i)
            .collect(),
    };
    let space = search_space(plan);
    let mut out = vec![];
    for i in cells {
        let started = std::time::Instant::now();
        let c = summary
            .profile
            .get(i)
            .filter(|c| c.n > 0)
            .ok_or(CampaignSearchError::NoSample)?;
        let settings = spec.settings(i, summary.confidence)?;
        let objective = FlightObjective {
            flight,
            cell: plan.cells[i].clone(),
            seed: plan.seed,
            stream: first_stream(plan, i),
            space: space.clone(),
            recoverable_only: false,
            fresh_streams: Some(first_stream(plan, i)),
        };
        let estimate = importance_sampling(&objective, &settings)?;
        let failures = c.n - c.stable_safe;
        let mc = crate::stats::clopper_pearson(failures, c.n, settings.confidence)
            .map_err(|_| CampaignSearchError::NoSample)?;
        let [lo, hi] = estimate.interval;
        out.push(CellEstimate {
            fault: c.fault,
            controller: c.controller.clone(),
            axes: c.axes.clone(),
            monte_carlo_flights: c.n,
            monte_carlo_failures: failures,
            monte_carlo_interval: [mc.lower, mc.upper],
            agrees_with_monte_carlo: (estimate.status != RareEventStatus::Degenerate)
                .then_some(lo <= mc.upper && mc.lower <= hi),
            estimate,
            seconds: started.elapsed().as_secs_f64(),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::judge::{JudgeSettings, TrialJudge};

    /// The judged toy flight of the search tests: the bank grows as `phi0 e^{0.4 t}` until
    /// `d`, then decays; it fails when `phi0 e^{0.4 d} > max_bank`. One-sided (`phi0 >= 0`):
    /// the box family fits one failure region (module doc).
    struct ToyFlight {
        max_bank: f64,
    }
    impl Objective for ToyFlight {
        type Outcome = ();
        fn bounds(&self) -> Vec<[f64; 2]> {
            vec![[0.0, 0.3], [0.0, 2.0]]
        }
        fn evaluate(&self, p: &[f64]) -> Result<(f64, ()), String> {
            let (phi0, d) = (p[0], p[1]);
            let mut settings = JudgeSettings::default();
            settings.safety.max_bank = self.max_bank;
            let mut judge = TrialJudge::new(settings, 10.0).map_err(|e| e.to_string())?;
            // Samples at d itself and every 0.05 s: the peak is a sample.
            let mut times: Vec<f64> = (0..=200).map(|k| k as f64 * 0.05).collect();
            times.push(d);
            times.sort_by(f64::total_cmp);
            for t in times {
                let mut x = [0.0, 0.0, 0.0, 237.5, 0.03, 0.0, 0.0, 0.03, 0.0, 8000.0];
                x[6] = if t <= d {
                    phi0 * (0.4 * t).exp()
                } else {
                    phi0 * (0.4 * d).exp() * (-(t - d)).exp()
                };
                judge
                    .observe(t, &x, &[0.0; 10], 1.0)
                    .map_err(|e| e.to_string())?;
            }
            Ok((judge.verdict().margin, ()))
        }
    }

    /// `P(phi0 e^{0.4 d} > c)` for `phi0 ~ U(0, 0.3)`, `d ~ U(0, 2)`:
    /// `(1/2) ∫ (1 - c e^{-0.4 d} / 0.3) dd` over `d` from `ln(c / 0.3) / 0.4` to 2.
    fn exact(c: f64) -> f64 {
        let d0 = ((c / 0.3).ln() / 0.4).max(0.0);
        if d0 >= 2.0 {
            return 0.0;
        }
        let integral = (2.0 - d0) - c / 0.3 * ((-0.4 * d0).exp() - (-0.8f64).exp()) / 0.4;
        0.5 * integral
    }

    #[test]
    fn the_estimate_agrees_with_plain_monte_carlo_and_the_closed_form() {
        // 35 deg: p = 0.0048, which 20000 plain flights count (about 96 failures).
        let toy = ToyFlight {
            max_bank: 35f64.to_radians(),
        };
        let p = exact(toy.max_bank);
        assert!((p - 0.004797).abs() < 1e-6, "{p}");
        let n = 20000;
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut failures = 0u64;
        for _ in 0..n {
            let x = [rng.random_range(0.0..0.3), rng.random_range(0.0..2.0)];
            if toy.evaluate(&x).unwrap().0 < 0.0 {
                failures += 1;
            }
        }
        let mc = crate::stats::clopper_pearson(failures, n, 0.99).unwrap();
        let est = importance_sampling(
            &toy,
            &RareEventSettings {
                seed: 4,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(mc.lower <= p && p <= mc.upper, "MC {mc:?} misses {p}");
        let [lo, hi] = est.interval;
        assert!(lo <= p && p <= hi, "IS {est:?} misses {p}");
        // The two intervals overlap, and IS needed fewer flights than MC.
        assert!(lo <= mc.upper && mc.lower <= hi);
        assert!(est.flights < n / 5, "{}", est.flights);
    }

    #[test]
    fn a_failure_too_rare_for_the_same_budget_of_plain_monte_carlo() {
        // 37.9 deg: p = 5e-5, 0 or 1 failure expected in the 3000 flights IS takes.
        let toy = ToyFlight {
            max_bank: 37.9f64.to_radians(),
        };
        let p = exact(toy.max_bank);
        assert!(p > 1e-5 && p < 1e-4, "{p}");
        let est = importance_sampling(
            &toy,
            &RareEventSettings {
                seed: 1,
                ..Default::default()
            },
        )
        .unwrap();
        let [lo, hi] = est.interval;
        assert!(lo <= p && p <= hi, "IS {est:?} misses {p}");
        assert!(est.failures > 10 && est.threshold == 0.0, "{est:?}");
        assert!(hi < 10.0 * p && lo > 0.0, "{est:?}");
    }

    /// A one-dimensional box `[0, 1]` failing on `x < below` and on `x > above`.
    struct Regions {
        below: f64,
        above: f64,
    }
    impl Objective for Regions {
        type Outcome = ();
        fn bounds(&self) -> Vec<[f64; 2]> {
            vec![[0.0, 1.0]]
        }
        fn evaluate(&self, p: &[f64]) -> Result<(f64, ()), String> {
            let x = p[0];
            // Negative inside a failure region, and decreasing towards `above` elsewhere so
            // that the levels move there.
            let m = if x < self.below || x > self.above {
                -1.0
            } else {
                self.above - x
            };
            Ok((m, ()))
        }
    }

    #[test]
    fn every_final_flight_failing_is_degenerate_with_the_bound_of_the_weights() {
        // Issue 31: all failed, and the estimate said 0.883 with a zero-width interval.
        let all = Regions {
            below: 2.0,
            above: -1.0,
        };
        let est = importance_sampling(&all, &RareEventSettings::default()).unwrap();
        assert_eq!(est.status, RareEventStatus::Degenerate, "{est:?}");
        assert_eq!(est.failures, est.final_flights);
        assert_eq!(est.probability, 1.0, "{est:?}");
        // Clopper-Pearson's lower end for n of n is (α/2)^(1/n) in closed form; the
        // weights are at least w_min and at most 1/λ (the bound in RareEventEstimate's doc).
        let n = est.final_flights as f64;
        let lower_cp = 0.025f64.powf(1.0 / n);
        let lambda = 0.1;
        let ratio: f64 = 1.0 / (est.proposal[0][1] - est.proposal[0][0]);
        let w_min = 1.0 / ((1.0 - lambda) * ratio + lambda);
        let lower = (w_min * lower_cp).max(1.0 - (1.0 - lower_cp) / lambda);
        assert!((est.interval[0] - lower).abs() < 1e-9, "{est:?} vs {lower}");
        assert_eq!(est.interval[1], 1.0);
        assert!(est.interval[0] > 0.9, "{est:?}");
    }

    /// [`Regions`] whose region below `below` fails only from draw `hidden_from` on (the
    /// final sample's draws): the levels never see it, so only the defensive draws of the
    /// final sample reach it, each with weight 1/λ.
    struct Hidden {
        regions: Regions,
        hidden_from: u64,
    }
    impl Objective for Hidden {
        type Outcome = ();
        fn bounds(&self) -> Vec<[f64; 2]> {
            self.regions.bounds()
        }
        fn evaluate(&self, p: &[f64]) -> Result<(f64, ()), String> {
            self.evaluate_draw(p, 0)
        }
        fn evaluate_draw(&self, p: &[f64], draw: u64) -> Result<(f64, ()), String> {
            if draw < self.hidden_from && p[0] < self.regions.below {
                return Ok((self.regions.above - p[0], ()));
            }
            self.regions.evaluate(p)
        }
    }

    #[test]
    fn collapsed_weights_are_degenerate_and_their_bound_holds_the_truth() {
        let settings = RareEventSettings {
            seed: 3,
            ..Default::default()
        };
        let hidden = Hidden {
            regions: Regions {
                below: 0.05,
                above: 0.995,
            },
            hidden_from: settings.max_levels as u64 * settings.per_level as u64,
        };
        // The final sample's failure probability under the nominal box.
        let truth = 0.05 + 0.005;
        let est = importance_sampling(&hidden, &settings).unwrap();
        assert_eq!(est.status, RareEventStatus::Degenerate, "{est:?}");
        assert!(est.effective_failures < MIN_EFFECTIVE_FAILURES, "{est:?}");
        assert!(est.failures as f64 > est.effective_failures, "{est:?}");
        let [lo, hi] = est.interval;
        assert!(lo <= truth && truth <= hi, "{est:?} misses {truth}");
        // The normal-theory interval would have claimed far less.
        assert!(hi - lo > 4.0 * est.standard_error, "{est:?}");
    }

    #[test]
    fn the_normal_quantile_matches_its_table() {
        // scipy.stats.norm.ppf(0.975), ppf(0.995), ppf(0.01).
        for (p, z) in [
            (0.975, 1.959963984540054),
            (0.995, 2.5758293035489004),
            (0.01, -2.3263478740408408),
        ] {
            assert!((normal_quantile(p) - z).abs() < 1e-8, "{p}");
        }
    }
}
