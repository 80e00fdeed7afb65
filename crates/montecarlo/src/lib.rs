//! # montecarlo
//!
//! Monte Carlo robustness and safety analysis of the switching closed loop (thesis
//! Chapter 5): judging flights, running campaigns of them reproducibly and in parallel, and
//! the statistics that say what the counts mean.
//!
//! ## Brief overview
//! - [`judge`]: a [`TrialJudge`](judge::TrialJudge) watches one flight sample by sample and
//!   gives a [`TrialVerdict`](judge::TrialVerdict) with the indicator of Table 5.2 (1 stable
//!   and safe, 2 stable and unsafe, 3 unstable): stability by the averaged state derivatives
//!   of (5.4) against Table 5.1, safety by the safe set of Definition 5.1, and early
//!   divergence detection so a blown-up flight stops at once.
//! - [`campaign`]: a [`CampaignPlan`](campaign::CampaignPlan) (cells x trials) run by
//!   [`run_campaign`](campaign::run_campaign) with rayon; trial `i` draws from its own
//!   ChaCha stream [`trial_rng`](campaign::trial_rng)`(seed, i)`, so results are the same
//!   bytes for any thread count, shard or order. Records stream to `trials.jsonl`; a killed
//!   run resumes; [`merge_shards`](campaign::merge_shards) joins the shards of a cluster run.
//! - [`stats`]: Clopper-Pearson intervals and the Chernoff sample size.
//! - [`study`]: a scenario's campaign sections (`[campaign]`, `[report]`, `[[flights]]`)
//!   checked into the flight every trial flies.
//! - [`search`]: worst-case search, the cross-entropy method driving the judge's robustness
//!   margin down over a campaign's random draws (deterministic for a seed, parallel over
//!   candidates), and the pinned [`Replay`](search::Replay) of what it finds.
//! - [`rare_event`]: importance-sampling estimates of a failure probability too small for
//!   plain Monte Carlo to count (cross-entropy adapted proposals), with an interval.
//! - [`spectrum`]: the linearized closed loop of the flown aircraft with each gain of the
//!   bank at the trim point (eigenvalues, the slowest mode), which no finite flight can show.
//! - [`recovery`]: whether a flight could have been saved at all: the recoverability trim
//!   (`b747_dynamics::recover`) of the aircraft with the flight's faults at their final
//!   values, one per distinct fault set, which every record carries (`recoverable`,
//!   `authority_margin`) and every profile cell counts.
//! - [`allocated`]: the fault-tolerant servo loop flown beside the bank (`[campaign.allocated]`):
//!   an LQI on the straight-flight outputs asking for virtual controls, distributed over the
//!   eight effectors by `control_allocation`'s WLS, passive, told the fault (oracle), or
//!   told which effector failed with its offset estimated (estimated, [`offset`]).
//! - [`offset`]: the augmented-state observer of the offset a failed effector pushes with.
//! - [`calibration_store`]: calibration flights' peaks kept on disk, so that a check and a
//!   run, or studies that differ only in their faults, fly each calibration once.
//! - [`axes`]: campaigns over any flight: grid axes and per-flight random parameters by key
//!   path into `[campaign]`.
//! - [`flight`]: the switching flights of Section 5.5.1 on the nonlinear B747, each trial
//!   flown through `fdi_observer::ClosedLoop` with the judge as its `Recorder`: an oracle
//!   FDI (the thesis's drawn detection delay) or the observer (`FdiMode::Observer`, with
//!   per-trial detection, isolation and false-alarm records). This crate has no stepping
//!   loop of its own.
//!
//! ## Examples
//! - `cargo run --release -p montecarlo --example rudder_campaign`: a 2 x 2-cell switching
//!   campaign on the nonlinear B747 (rudder losses 0 and 90 %, the nominal LQR and the
//!   Theorem 2 gain for 90 %), its profile with Clopper-Pearson intervals (run by
//!   `cargo test`).
//!
//! The trial itself (which aircraft, which faults, which delays) is a closure the caller
//! passes in; the library never prints, and reports progress through a callback.
//!
//! ```
//! use montecarlo::campaign::{run_campaign, CampaignPlan, Cell, Shard, TrialOutcome};
//! use montecarlo::judge::{JudgeSettings, TrialJudge};
//! use rand::Rng;
//!
//! let cells = vec![Cell::new(0.0, "nominal")];
//! let plan = CampaignPlan::new("toy", 7, cells, 20);
//! // A "flight": a bank angle decaying from a random initial value.
//! let trial = |_: &_, _: &Cell, rng: &mut rand_chacha::ChaCha8Rng| {
//!     let phi0: f64 = rng.random_range(-0.8..0.8);
//!     let mut judge = TrialJudge::new(JudgeSettings::default(), 30.0).map_err(|e| e.to_string())?;
//!     for k in 0..=300 {
//!         let t = k as f64 * 0.1;
//!         let mut x = [0.0, 0.0, 0.0, 237.5, 0.03, 0.0, 0.0, 0.03, 0.0, 8000.0];
//!         let mut xdot = [0.0; 10];
//!         x[6] = phi0 * (-0.5 * t).exp();
//!         xdot[6] = -0.5 * x[6];
//!         judge.observe(t, &x, &xdot, 1.0).map_err(|e| e.to_string())?;
//!     }
//!     Ok(TrialOutcome { verdict: judge.verdict(), drawn: [("phi0".to_string(), phi0)].into(), fdi: None, recovery: None })
//! };
//! let dir = std::env::temp_dir().join(format!("montecarlo-doc-{}", std::process::id()));
//! let summary = run_campaign(&plan, Shard::ALL, &dir, 0.95, trial, &|_, _| {}).unwrap();
//! let cell = &summary.profile[0];
//! // Initial banks beyond 35 deg (0.61 rad) are unsafe; every flight is stable.
//! assert_eq!(cell.n, 20);
//! assert_eq!(cell.unstable, 0);
//! assert!(cell.interval.lower <= cell.stable_safe_rate && cell.stable_safe_rate <= cell.interval.upper);
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```

#![warn(missing_docs)]

pub mod allocated;
pub mod axes;
pub mod calibration_store;
pub mod campaign;
pub mod flight;
pub mod judge;
pub mod offset;
pub mod position_sensors;
pub mod rare_event;
pub mod recovery;
pub mod search;
pub mod spectrum;
pub mod stats;
pub mod study;
pub mod templates;
