//! The importance-sampling estimate of a campaign cell's failure probability agrees with
//! plain Monte Carlo where plain Monte Carlo can still count the failures: Figure 5.7's
//! 100 % elevator-loss cell flown by the nominal LQR, with the initial deviations widened
//! (`SCALE` times Figure 5.7's box) until a few percent of the flights dip below 0 g.
//!
//! Heavy (thousands of 120 s flights of the nonlinear B747):
//! `cargo test --release -p montecarlo --test integration rare_event:: -- --ignored` (`./run test` runs it).

use crate::common;

use common::{thesis_spec, Flights, FIG5_7_BOX};
use montecarlo::campaign::{run_campaign, Shard};
use montecarlo::flight::{SwitchingCampaignSpec, SwitchingFlight};
use montecarlo::rare_event::{estimate_campaign, RareEventSpec, RareEventStatus};

/// Figure 5.7's box of initial deviations (p q r, V, alpha beta phi theta psi, h).
/// How much wider than Figure 5.7's box the check case draws.
const SCALE: f64 = 1.8;

fn spec(scale: f64, trials: u64) -> SwitchingCampaignSpec {
    SwitchingCampaignSpec {
        initial_deviation: FIG5_7_BOX.map(|h| h * scale),
        ..thesis_spec(
            "elevator",
            &[1.0],
            &[1.0],
            trials,
            5007,
            Flights {
                duration: 120.0,
                dt: 0.01,
                fault_time: 0.0,
            },
        )
    }
}

#[test]
#[ignore = "heavy: 2000 Monte Carlo and 2000 importance-sampling flights of 120 s; run in release with --ignored"]
fn the_importance_sampling_estimate_agrees_with_plain_monte_carlo_on_a_b747_cell() {
    let scale = std::env::var("FTC_RARE_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(SCALE);
    let trials = std::env::var("FTC_RARE_TRIALS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2000);
    let flight = SwitchingFlight::new(spec(scale, trials)).unwrap();
    let mut plan = flight.plan("rare_event_check");
    // The nominal LQR's cell: the one with the lowest margins (docs/montecarlo.md).
    plan.cells.retain(|c| c.controller == "nominal");
    assert_eq!(plan.cells.len(), 1);
    let dir = std::env::temp_dir().join(format!("montecarlo-rare-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let summary = run_campaign(
        &plan,
        Shard::ALL,
        &dir,
        0.95,
        |_, cell, rng| flight.trial(cell, rng),
        &|_, _| {},
    )
    .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let cell = &summary.profile[0];
    let rare = RareEventSpec {
        budget: 2000,
        method: "cem_is".into(),
        seed: 3,
        per_level: 200,
        final_flights: 1000,
        max_levels: 10,
        rho: 0.1,
        defensive: 0.1,
        confidence: None,
        fault: Some(1.0),
        controller: Some("nominal".into()),
        axes: Default::default(),
    };
    let estimates = estimate_campaign(&flight, &plan, &summary, &rare).unwrap();
    let e = &estimates[0];
    let failures = cell.n - cell.stable_safe;
    eprintln!(
        "scale {scale}: Monte Carlo {failures} of {} failed, CI {:?}; IS {:?}",
        cell.n, e.monte_carlo_interval, e.estimate
    );
    // Plain Monte Carlo counts tens of failures: the check means something.
    assert!(failures >= 10, "{failures} failures in {}", cell.n);
    assert_eq!(e.monte_carlo_failures, failures);
    assert_eq!(e.estimate.flights, 2000);
    assert_eq!(
        e.estimate.status,
        RareEventStatus::Reached,
        "{:?}",
        e.estimate
    );
    // The two 95 % intervals overlap, and Monte Carlo's (the wider) holds the estimate.
    let [lo, hi] = e.estimate.interval;
    let [mlo, mhi] = e.monte_carlo_interval;
    assert_eq!(e.agrees_with_monte_carlo, Some(true));
    assert!(lo <= mhi && mlo <= hi);
    let p = e.estimate.probability;
    assert!(mlo <= p && p <= mhi, "MC [{mlo}, {mhi}] misses IS {p}");
}
